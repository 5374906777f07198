//! Lab 5: Phong's three terms.

use crate::illumination::{Phong, PhongTerms, direction, phong, phong_terms};
use crate::labs::check::{Lab, Property, Reference, call, cases, fail, num, vec3};
use glam::Vec3;

/// Lab 5: Phong's three terms (f32 by design, as the renderer's shading is).
pub trait PhongShading {
    /// Ambient I_a·k_d, diffuse I_p·k_d·(N·L) and specular I_p·k_s·(R·V)ⁿ of `p` (vectors of
    /// any length; two-sided flips N toward the eye).
    fn phong_terms(&self, p: &Phong, normal: Vec3, to_light: Vec3, to_eye: Vec3) -> PhongTerms;
}

impl PhongShading for Reference {
    fn phong_terms(&self, p: &Phong, normal: Vec3, to_light: Vec3, to_eye: Vec3) -> PhongTerms {
        phong_terms(p, normal, to_light, to_eye)
    }
}

/// The lab.
pub const LAB: Lab = Lab {
    number: 5,
    bonus: false,
    crate_name: "lab05_phong",
    title: "Phong illumination",
    task: "Write `phong_terms`: the ambient, diffuse and specular intensities of one sample lit \
           by one light, for the normal N, the direction L toward the light and V toward the \
           eye, none of them necessarily unit length (a zero vector leaves ambient only). With \
           `p.two_sided` a normal facing away from the eye is turned toward it first. f32 by \
           design, as the renderer's shading is.",
    maths: "Ambient is I_a·k_d; diffuse is I_p·k_d·(N·L); specular is I_p·k_s·(R·V)ⁿ, with R the \
            direction of L mirrored about N. The dot products are cosines only for unit \
            vectors. Work out R from N and L, and what the terms must be when the light is \
            behind the surface (N·L ≤ 0).",
    chapter: "05-illumination.md",
    picture: "Marschner–Lobb shaded with your terms beside the crate's (a headlight), with the \
              PSNR between them: 60 dB or more counts as the same image.",
    trait_path: "dvrlab::labs::PhongShading",
    method: "phong_terms",
    imports: "use dvrlab::illumination::{Phong, PhongTerms};\nuse glam::Vec3;",
    solution_imports: "",
    source: ("src/lessons/l05_illumination/mod.rs", "lab_phong"),
    stage: "phong",
    checks: "phong_properties",
    shader: None,
};

/// Coefficients whose products all differ, so that a term names its factors.
fn probe() -> Phong {
    Phong::new(0.3, 0.8, 0.6, 0.45, 8.0, false).expect("valid coefficients")
}

fn terms(t: &PhongTerms) -> String {
    format!(
        "ambient {}, diffuse {}, specular {}",
        num(t.ambient as f64),
        num(t.diffuse as f64),
        num(t.specular as f64)
    )
}

fn near(a: f32, b: f32) -> bool {
    (a - b).abs() < 1e-4 * (1.0 + b.abs())
}

/// Lab 5's properties.
///
/// Long because it is a list: one check per law, in the order a student meets them.
pub fn phong_properties() -> Vec<Property<dyn PhongShading>> {
    vec![
        Property {
            name: "one_lit_point",
            law: "N = ẑ, L at 45° and V in the mirror direction: ambient I_a·k_d, diffuse I_p·k_d·cos 45°, specular I_p·k_s",
            run: |imp| {
                let p = probe();
                let (n, l) = (Vec3::Z, Vec3::new(1.0, 0.0, 1.0).normalize());
                let v = Vec3::new(-1.0, 0.0, 1.0).normalize();
                let yours = call(|| imp.phong_terms(&p, n, l, v))?;
                let expected = phong_terms(&p, n, l, v);
                let seen = format!(
                    "I_a = 0.3, I_p = 0.8, k_d = 0.6, k_s = 0.45, n = 8, N = ẑ, L = {}, V = {} (the mirror direction): yours {}, expected {}",
                    vec3(l),
                    vec3(v),
                    terms(&yours),
                    terms(&expected)
                );
                let named = if !near(yours.ambient, expected.ambient) {
                    match yours.ambient {
                        a if near(a, p.i_a) => "your ambient is I_a alone: it is I_a·k_d",
                        a if near(a, p.i_a * p.k_s) => "your ambient uses k_s: it is I_a·k_d",
                        a if near(a, p.i_p * p.k_d) => {
                            "your ambient uses I_p: it is I_a·k_d, with the ambient light's intensity"
                        }
                        _ => "ambient is I_a·k_d",
                    }
                } else if !near(yours.diffuse, expected.diffuse) {
                    match yours.diffuse {
                        d if near(d, p.k_d * 0.70710677) => {
                            "your diffuse term lacks I_p: it is I_p·k_d·(N·L)"
                        }
                        d if near(d, p.i_p * p.k_s * 0.70710677) => {
                            "your diffuse term uses k_s: it is I_p·k_d·(N·L)"
                        }
                        d if near(d, p.i_p * p.k_d) => {
                            "your diffuse term lacks N·L, the cosine of the light's angle"
                        }
                        _ => "diffuse is I_p·k_d·(N·L) with unit N and L",
                    }
                } else if !near(yours.specular, expected.specular) {
                    match yours.specular {
                        s if near(s, p.i_p * p.k_d) => {
                            "your highlight uses k_d: the specular term is I_p·k_s·(R·V)ⁿ"
                        }
                        s if near(s, 0.0) => {
                            "no highlight where V is the mirror direction: R is L mirrored about N, 2(N·L)N − L (is yours L − 2(N·L)N, pointing away?)"
                        }
                        s if near(s, p.k_s) => "your highlight lacks I_p: it is I_p·k_s·(R·V)ⁿ",
                        _ => "specular is I_p·k_s·(R·V)ⁿ, with R = 2(N·L)N − L",
                    }
                } else {
                    return Ok(());
                };
                Err(format!("{seen}\n{named}"))
            },
        },
        Property {
            name: "no_light_from_behind",
            law: "one-sided, N·L ≤ 0 gives no diffuse and no specular light",
            run: |imp| {
                let p = probe();
                // The light 45° behind the surface, the eye where its mirror image would be.
                let (n, l) = (Vec3::Z, Vec3::new(1.0, 0.0, -1.0).normalize());
                let v = 2.0 * n.dot(l) * n - l;
                let yours = call(|| imp.phong_terms(&p, n, l, v))?;
                let seen = format!(
                    "one-sided, N = ẑ, L = {} (N·L < 0), V = {}: yours {}, expected diffuse 0 and specular 0",
                    vec3(l),
                    vec3(v),
                    terms(&yours)
                );
                if yours.diffuse != 0.0 {
                    let named = if yours.diffuse < 0.0 {
                        "your diffuse term is negative: a light behind the surface adds nothing, so clamp N·L at 0"
                    } else {
                        "a light behind the surface lights nothing: N·L ≤ 0 gives no diffuse term"
                    };
                    return Err(format!("{seen}\n{named}"));
                }
                if yours.specular != 0.0 {
                    return Err(format!(
                        "{seen}\nyour highlight shines from behind: where N·L ≤ 0 there is no specular term either, even where R·V > 0"
                    ));
                }
                cases(
                    (phong(), direction(), direction(), direction()),
                    |(p, n, l, v)| {
                        let p = Phong {
                            two_sided: false,
                            ..p
                        };
                        if n.dot(l) > 0.0 {
                            return Ok(());
                        }
                        let t = call(|| imp.phong_terms(&p, n, l, v)).map_err(fail)?;
                        if (t.diffuse, t.specular) == (0.0, 0.0) {
                            return Ok(());
                        }
                        Err(fail(format!(
                            "one-sided, N = {}, L = {} (N·L ≤ 0), V = {}: yours {}, expected diffuse 0 and specular 0\nwhere N·L ≤ 0 only ambient is left",
                            vec3(n),
                            vec3(l),
                            vec3(v),
                            terms(&t)
                        )))
                    },
                )
            },
        },
        Property {
            name: "terms_are_bounded",
            law: "0 ≤ ambient ≤ I_a·k_d, 0 ≤ diffuse ≤ I_p·k_d, 0 ≤ specular ≤ I_p·k_s, all finite",
            run: |imp| {
                cases(
                    (phong(), direction(), direction(), direction()),
                    |(p, n, l, v)| {
                        let t = call(|| imp.phong_terms(&p, n, l, v)).map_err(fail)?;
                        let ok = t.ambient.is_finite()
                            && t.diffuse.is_finite()
                            && t.specular.is_finite()
                            && (0.0..=p.i_a * p.k_d + 1e-6).contains(&t.ambient)
                            && (0.0..=p.i_p * p.k_d + 1e-6).contains(&t.diffuse)
                            && (0.0..=p.i_p * p.k_s + 1e-6).contains(&t.specular);
                        if ok {
                            return Ok(());
                        }
                        let named = if !t.specular.is_finite() {
                            "your specular term is not finite: (R·V)ⁿ of a negative R·V is NaN for a fractional n, so clamp R·V at 0 before the power"
                        } else if t.diffuse < 0.0 {
                            "your diffuse term is negative: clamp N·L at 0"
                        } else if t.diffuse > p.i_p * p.k_d + 1e-6
                            || t.specular > p.i_p * p.k_s + 1e-6
                        {
                            "a term exceeds its coefficients: N·L and R·V are cosines only for unit vectors, so normalise N, L and V first"
                        } else {
                            "each term lies between 0 and its coefficients"
                        };
                        Err(fail(format!(
                            "I_a = {}, I_p = {}, k_d = {}, k_s = {}, n = {}, N = {}, L = {}, V = {}: yours {}\n{named}",
                            num(p.i_a as f64),
                            num(p.i_p as f64),
                            num(p.k_d as f64),
                            num(p.k_s as f64),
                            num(p.n as f64),
                            vec3(n),
                            vec3(l),
                            vec3(v),
                            terms(&t)
                        )))
                    },
                )
            },
        },
        Property {
            name: "ignores_vector_lengths",
            law: "scaling N, L or V by a positive factor changes nothing",
            run: |imp| {
                let p = probe();
                let (n, l) = (Vec3::Z, Vec3::new(1.0, 0.0, 1.0).normalize());
                let v = Vec3::new(-1.0, 0.2, 1.0).normalize();
                let unit = call(|| imp.phong_terms(&p, n, l, v))?;
                let long = call(|| imp.phong_terms(&p, 3.0 * n, 2.0 * l, 5.0 * v))?;
                if near(unit.diffuse, long.diffuse) && near(unit.specular, long.specular) {
                    return Ok(());
                }
                Err(format!(
                    "N = ẑ, L = {l}, V = {v} give {}; 3N, 2L and 5V give {}: yours changed, expected the same\nN·L and R·V are cosines only for unit vectors: normalise N, L and V before the dot products",
                    terms(&unit),
                    terms(&long),
                    l = vec3(l),
                    v = vec3(v)
                ))
            },
        },
        Property {
            name: "two_sided_faces_the_eye",
            law: "two-sided, a normal facing away from the eye is flipped toward it before lighting",
            run: |imp| {
                let p = Phong {
                    two_sided: true,
                    ..probe()
                };
                // The eye and the light on the +z side, the normal pointing to −z.
                let (n, l, v) = (-Vec3::Z, Vec3::new(0.3, 0.0, 1.0), Vec3::Z);
                let yours = call(|| imp.phong_terms(&p, n, l, v))?;
                let expected = phong_terms(&p, n, l, v);
                if near(yours.diffuse, expected.diffuse)
                    && near(yours.specular, expected.specular)
                {
                    return Ok(());
                }
                Err(format!(
                    "two-sided, N = −ẑ, L = {}, V = ẑ: yours {}, expected {}\ntwo-sided lighting flips N toward the eye (N ← −N where N·V < 0) before N·L is taken",
                    vec3(l),
                    terms(&yours),
                    terms(&expected)
                ))
            },
        },
    ]
}

#[cfg(test)]
mod tests {
    //! The typical mistakes of this lab: each fails some check, and its diagnosis names it.

    use super::*;

    use crate::illumination::{Phong, PhongTerms};

    use glam::Vec3;

    use crate::labs::mistakes::{all_caught, mistake};

    struct Shade(fn(&Phong, Vec3, Vec3, Vec3) -> PhongTerms);
    impl PhongShading for Shade {
        fn phong_terms(&self, p: &Phong, n: Vec3, l: Vec3, v: Vec3) -> PhongTerms {
            (self.0)(p, n, l, v)
        }
    }

    /// Phong with a student's choices: `ambient`, the reflection `r` of L about N, whether N·L
    /// is clamped (`clamp`), whether the specular term is dropped where N·L ≤ 0 (`gate`),
    /// whether vectors are normalised and two-sided honoured.
    struct Choices {
        ambient: fn(&Phong) -> f32,
        reflect: fn(Vec3, Vec3) -> Vec3,
        diffuse_has_cos: bool,
        clamp: bool,
        gate: bool,
        normalise: bool,
        two_sided: bool,
    }

    const RIGHT: Choices = Choices {
        ambient: |p| p.i_a * p.k_d,
        reflect: |n, l| 2.0 * n.dot(l) * n - l,
        diffuse_has_cos: true,
        clamp: true,
        gate: true,
        normalise: true,
        two_sided: true,
    };

    fn shade(c: &Choices, p: &Phong, n: Vec3, l: Vec3, v: Vec3) -> PhongTerms {
        let ambient = (c.ambient)(p);
        let unit = |x: Vec3| {
            if c.normalise {
                x.normalize_or_zero()
            } else {
                x
            }
        };
        let (mut n, l, v) = (unit(n), unit(l), unit(v));
        if c.two_sided && p.two_sided && n.dot(v) < 0.0 {
            n = -n;
        }
        let mut cos = n.dot(l);
        if c.clamp {
            cos = cos.max(0.0);
        }
        if c.gate && cos <= 0.0 {
            return PhongTerms {
                ambient,
                diffuse: 0.0,
                specular: 0.0,
            };
        }
        let r = (c.reflect)(n, l);
        PhongTerms {
            ambient,
            diffuse: p.i_p * p.k_d * if c.diffuse_has_cos { cos } else { 1.0 },
            specular: p.i_p * p.k_s * r.dot(v).max(0.0).powf(p.n),
        }
    }

    #[test]
    fn lab5_catches_the_typical_mistakes() {
        all_caught(
            phong_properties(),
            vec![
                mistake(
                    "ambient I_a alone",
                    &["I_a alone"],
                    Box::new(Shade(|p, n, l, v| {
                        shade(
                            &Choices {
                                ambient: |p| p.i_a,
                                ..RIGHT
                            },
                            p,
                            n,
                            l,
                            v,
                        )
                    })),
                ),
                mistake(
                    "diffuse without N·L",
                    &["lacks N·L"],
                    Box::new(Shade(|p, n, l, v| {
                        shade(
                            &Choices {
                                diffuse_has_cos: false,
                                ..RIGHT
                            },
                            p,
                            n,
                            l,
                            v,
                        )
                    })),
                ),
                mistake(
                    "R = L − 2(N·L)N",
                    &["L − 2(N·L)N"],
                    Box::new(Shade(|p, n, l, v| {
                        shade(
                            &Choices {
                                reflect: |n, l| l - 2.0 * n.dot(l) * n,
                                ..RIGHT
                            },
                            p,
                            n,
                            l,
                            v,
                        )
                    })),
                ),
                mistake(
                    "N·L not clamped",
                    &["negative"],
                    Box::new(Shade(|p, n, l, v| {
                        shade(
                            &Choices {
                                clamp: false,
                                gate: false,
                                ..RIGHT
                            },
                            p,
                            n,
                            l,
                            v,
                        )
                    })),
                ),
                mistake(
                    "a highlight from behind",
                    &["from behind"],
                    Box::new(Shade(|p, n, l, v| {
                        shade(
                            &Choices {
                                gate: false,
                                ..RIGHT
                            },
                            p,
                            n,
                            l,
                            v,
                        )
                    })),
                ),
                mistake(
                    "vectors not normalised",
                    &["normalise"],
                    Box::new(Shade(|p, n, l, v| {
                        shade(
                            &Choices {
                                normalise: false,
                                ..RIGHT
                            },
                            p,
                            n,
                            l,
                            v,
                        )
                    })),
                ),
                mistake(
                    "two-sided ignored",
                    &["two-sided"],
                    Box::new(Shade(|p, n, l, v| {
                        shade(
                            &Choices {
                                two_sided: false,
                                ..RIGHT
                            },
                            p,
                            n,
                            l,
                            v,
                        )
                    })),
                ),
            ],
        );
    }
}
