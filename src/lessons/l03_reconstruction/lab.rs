//! Lab 3: trilinear interpolation in a cell.

use crate::labs::check::{Lab, Property, Reference, call, cases, fail, num, vec3};
use crate::reconstruction;
use glam::Vec3;
use proptest::prelude::*;

/// Lab 3: trilinear interpolation in a cell (f32 by design: the volume's samples are f32).
pub trait Trilinear {
    /// The value at `f` ∈ [0, 1]³ inside a cell with corner values `c[dx + 2·dy + 4·dz]`.
    fn trilinear(&self, c: &[f32; 8], f: Vec3) -> f32;
}

impl Trilinear for Reference {
    fn trilinear(&self, c: &[f32; 8], f: Vec3) -> f32 {
        reconstruction::trilinear(c, f)
    }
}

/// The lab.
pub const LAB: Lab = Lab {
    number: 3,
    bonus: false,
    crate_name: "lab03_trilinear",
    title: "Trilinear interpolation",
    task: "Write `trilinear`: the value at the position `f` ∈ [0, 1]³ inside one cell of the \
           grid, from the values at the cell's eight corners, as the lecture builds it from \
           linear interpolations. Corner (dx, dy, dz), each 0 or 1, is `c[dx + 2*dy + 4*dz]`: x \
           varies fastest. f32 by design: the volume's samples are f32.",
    maths: "Linear interpolation between a at t = 0 and b at t = 1 is a + t·(b − a). The lecture \
            reconstructs a cell by seven of them: first along x on each of the four edges that \
            run along x, then along y between those results, then once along z. Which corners \
            pair up on each edge, and which fraction of f weights each step?",
    chapter: "03-reconstruction.md",
    picture: "A zoomed slice through Marschner–Lobb 41³ reconstructed by your trilinear \
              beside the crate's (grey stretched over the slice's range) and their difference \
              magnified 16 times, with the PSNR between them: 60 dB or more counts as the \
              same image. A wrong weight shows as blocks or seams at the cell edges.",
    trait_path: "dvrlab::labs::Trilinear",
    method: "trilinear",
    imports: "use glam::Vec3;",
    solution_imports: "use dvrlab::reconstruction::lerp;",
    source: ("src/lessons/l03_reconstruction/mod.rs", "lab_trilinear"),
    stage: "trilinear",
    checks: "trilinear_properties",
    shader: None,
};

fn corner(i: usize) -> Vec3 {
    crate::camera::box_corners(Vec3::ZERO, Vec3::ONE)[i]
}

fn corner_name(i: usize) -> String {
    format!("({}, {}, {})", i & 1, (i >> 1) & 1, (i >> 2) & 1)
}

/// Corner values that all differ, so that a value names its corner.
const PROBE: [f32; 8] = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8];

/// What reading corner i as corner `map[i]` says about the student's code.
fn permutation_diagnosis(map: &[usize; 8]) -> &'static str {
    let xor = map[0];
    if map.iter().enumerate().all(|(i, &j)| j == i ^ xor) {
        return match xor {
            7 => {
                "every corner reads the opposite corner: your weights are 1 − f where they should be f"
            }
            1 => "your x weight is 1 − f.x where it should be f.x",
            2 => "your y weight is 1 − f.y where it should be f.y",
            4 => "your z weight is 1 − f.z where it should be f.z",
            _ => "some of your weights are 1 − f where they should be f",
        };
    }
    // An exchange of two axes: corner bits moved, none flipped.
    let bit = |i: usize| map[i].trailing_zeros();
    if map[0] == 0 && [1, 2, 4].iter().all(|&i| map[i].is_power_of_two()) {
        let moved: Vec<usize> = [1usize, 2, 4]
            .iter()
            .enumerate()
            .filter(|(a, i)| bit(**i) != *a as u32)
            .map(|(a, _)| a)
            .collect();
        return match moved.as_slice() {
            [0, 1] => {
                "your x and y are swapped: corner (dx, dy, dz) is c[dx + 2·dy + 4·dz], x varying fastest"
            }
            [1, 2] => {
                "your y and z are swapped: corner (dx, dy, dz) is c[dx + 2·dy + 4·dz], x varying fastest"
            }
            [0, 2] => {
                "your x and z are swapped: corner (dx, dy, dz) is c[dx + 2·dy + 4·dz], x varying fastest"
            }
            _ => {
                "your axes are permuted: corner (dx, dy, dz) is c[dx + 2·dy + 4·dz], x varying fastest"
            }
        };
    }
    "your corners pair up wrongly: along x the pairs are c0–c1, c2–c3, c4–c5, c6–c7 (corner (dx, dy, dz) is c[dx + 2·dy + 4·dz])"
}

/// The diagnosis of `yours` at an inside point `f` of a cell with corners `c`.
fn inside_diagnosis(c: &[f32; 8], f: Vec3, yours: f32) -> Option<String> {
    let expected = reconstruction::trilinear(c, f);
    if (yours - expected).abs() < 1e-5 {
        return None;
    }
    let seen = format!(
        "corners {:?} at f = {}: yours {}, expected {}",
        c,
        vec3(f),
        num(yours as f64),
        num(expected as f64)
    );
    let nearest =
        c[(f.x.round() as usize) + 2 * (f.y.round() as usize) + 4 * (f.z.round() as usize)];
    let mean = c.iter().sum::<f32>() / 8.0;
    let named = if (yours - nearest).abs() < 1e-6 {
        "yours is the nearest corner's value: that is nearest-neighbour reconstruction, not interpolation".into()
    } else if (yours - mean).abs() < 1e-6 {
        "yours is the mean of the corners: each corner's weight depends on f".into()
    } else if let Some(i) = (0..8).find(|&i| (yours - c[i]).abs() < 1e-7) {
        format!(
            "yours is corner {}'s value unweighted: every step is a linear interpolation a + t·(b − a)",
            corner_name(i)
        )
    } else {
        "a + bx + cy + dz + exy + fyz + gxz + hxyz is what seven linear interpolations reproduce exactly: check each step's pair of values and its weight".into()
    };
    Some(format!("{seen}\n{named}"))
}

/// Lab 3's properties.
pub fn trilinear_properties() -> Vec<Property<dyn Trilinear>> {
    vec![
        Property {
            name: "hits_the_corners",
            law: "at a cell corner the value is that corner's",
            run: |imp| {
                let mut map = [0usize; 8];
                let mut wrong = None;
                for i in 0..8 {
                    let yours = call(|| imp.trilinear(&PROBE, corner(i)))
                        .map_err(|e| format!("at corner {}: {e}", corner_name(i)))?;
                    match PROBE.iter().position(|&v| (v - yours).abs() < 1e-6) {
                        Some(j) => map[i] = j,
                        None => {
                            return Err(format!(
                                "corners {PROBE:?} at corner f = {}: yours {}, expected c[{i}] = {}, and yours is no corner's value\nat a corner every weight is 0 or 1: your weights do not reach the corners",
                                corner_name(i),
                                num(yours as f64),
                                num(PROBE[i] as f64)
                            ));
                        }
                    }
                    if map[i] != i && wrong.is_none() {
                        wrong = Some(i);
                    }
                }
                match wrong {
                    None => Ok(()),
                    Some(i) => Err(format!(
                        "corners {PROBE:?} at corner f = {}: yours {} (= c[{}]), expected {} (= c[{i}])\n{}",
                        corner_name(i),
                        num(PROBE[map[i]] as f64),
                        map[i],
                        num(PROBE[i] as f64),
                        permutation_diagnosis(&map)
                    )),
                }
            },
        },
        Property {
            name: "reproduces_multilinear_functions",
            law: "a + bx + cy + dz + exy + fyz + gxz + hxyz is reproduced exactly anywhere in the cell",
            run: |imp| {
                cases(
                    (
                        prop::array::uniform8(-1.0f32..1.0),
                        prop::array::uniform3(0.0f32..=1.0),
                    ),
                    |(k, f)| {
                        let v = |p: Vec3| {
                            k[0] + k[1] * p.x
                                + k[2] * p.y
                                + k[3] * p.z
                                + k[4] * p.x * p.y
                                + k[5] * p.y * p.z
                                + k[6] * p.x * p.z
                                + k[7] * p.x * p.y * p.z
                        };
                        let c: [f32; 8] = std::array::from_fn(|i| v(corner(i)));
                        let f = Vec3::from_array(f);
                        let yours = call(|| imp.trilinear(&c, f)).map_err(fail)?;
                        match inside_diagnosis(&c, f, yours) {
                            Some(why) => Err(fail(why)),
                            None => Ok(()),
                        }
                    },
                )
            },
        },
        Property {
            name: "stays_within_the_corners",
            law: "inside the cell the value lies between the smallest and the largest corner",
            run: |imp| {
                cases(
                    (
                        prop::array::uniform8(0.0f32..=1.0),
                        prop::array::uniform3(0.0f32..=1.0),
                    ),
                    |(c, f)| {
                        let f = Vec3::from_array(f);
                        let yours = call(|| imp.trilinear(&c, f)).map_err(fail)?;
                        let lo = c.iter().copied().fold(f32::INFINITY, f32::min);
                        let hi = c.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                        if yours >= lo - 1e-6 && yours <= hi + 1e-6 {
                            return Ok(());
                        }
                        Err(fail(format!(
                            "corners {c:?} at f = {}: yours {}, outside the corners' range [{}, {}]\nyours extrapolates: a weight outside [0, 1], or weights that do not sum to 1",
                            vec3(f),
                            num(yours as f64),
                            num(lo as f64),
                            num(hi as f64)
                        )))
                    },
                )
            },
        },
    ]
}

#[cfg(test)]
pub(crate) mod tests {
    //! The typical mistakes of this lab: each fails some check, and its diagnosis names it.

    use super::*;

    use glam::Vec3;

    use crate::labs::mistakes::{all_caught, mistake};

    pub(crate) struct Tri(pub(crate) fn(&[f32; 8], Vec3) -> f32);
    impl Trilinear for Tri {
        fn trilinear(&self, c: &[f32; 8], f: Vec3) -> f32 {
            (self.0)(c, f)
        }
    }

    pub(crate) fn tri(c: &[f32; 8], f: Vec3) -> f32 {
        crate::reconstruction::trilinear(c, f)
    }

    #[test]
    fn lab3_catches_the_typical_mistakes() {
        all_caught(
            trilinear_properties(),
            vec![
                mistake(
                    "y and z weights swapped",
                    &["y and z are swapped"],
                    Box::new(Tri(|c, f| tri(c, Vec3::new(f.x, f.z, f.y)))),
                ),
                mistake(
                    "every weight 1 − f",
                    &["opposite corner"],
                    Box::new(Tri(|c, f| tri(c, Vec3::ONE - f))),
                ),
                mistake(
                    "the x weight 1 − f.x",
                    &["x weight is 1 − f.x"],
                    Box::new(Tri(|c, f| tri(c, Vec3::new(1.0 - f.x, f.y, f.z)))),
                ),
                mistake(
                    "the nearest corner",
                    &["nearest-neighbour"],
                    Box::new(Tri(|c, f| tri(c, f.round()))),
                ),
                mistake(
                    "the mean of the corners away from them",
                    &["mean of the corners"],
                    Box::new(Tri(|c, f| {
                        if f.cmpeq(f.round()).all() {
                            tri(c, f)
                        } else {
                            c.iter().sum::<f32>() / 8.0
                        }
                    })),
                ),
                mistake(
                    "weights that do not sum to 1 (a + t·b)",
                    &["extrapolates"],
                    Box::new(Tri(|c, f| {
                        let l = |a: f32, b: f32, t: f32| a + t * b;
                        let x0 = l(c[0], c[1], f.x);
                        let x1 = l(c[2], c[3], f.x);
                        let x2 = l(c[4], c[5], f.x);
                        let x3 = l(c[6], c[7], f.x);
                        l(l(x0, x1, f.y), l(x2, x3, f.y), f.z)
                    })),
                ),
            ],
        );
    }
}
