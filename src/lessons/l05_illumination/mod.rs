//! Phong illumination of classified samples: ambient (emission), diffuse and specular
//! (scattering), with a headlight or a fixed directional light (lesson 5; book chapter
//! "Illumination"; viewer panel "Illumination").

pub mod figures;
pub mod lab;
#[cfg(feature = "viewer")]
pub mod panel;
#[cfg(test)]
mod properties;

use crate::lesson::{Figure, Lesson, Stage, Toggle};
use glam::{Vec3, Vec4};
use proptest::prelude::{Strategy, any, prop};

/// Lesson 5's entry in the registry (`lessons::LESSONS`).
pub const LESSON: Lesson = Lesson {
    number: 5,
    title: "Phong illumination",
    stage: Stage::Illumination,
    modules: &["illumination"],
    folder: "l05_illumination",
    chapters: &["05-illumination.md"],
    program: "lesson05_illumination",
    figures: &[
        Figure {
            file: "phong-terms.png",
            caption: "unshaded, ambient, + diffuse, + specular on the s = 0.5 surface",
        },
        Figure {
            file: "phong-colour-shift.png",
            caption: "the same TF unshaded and lit: highlights whiten and shadows darken its hues",
        },
        Figure {
            file: "two-sided.png",
            caption: "two-sided lighting on the CT head, Phong with the CT preset: a light straight behind leaves the visible faces the ambient term alone; a headlight lights them two-sided, and one-sided it leaves them dark, since a bright object's gradient points into it, away from the eye",
        },
        Figure {
            file: "gradient-opacity.png",
            caption: "gradient-magnitude opacity on the CT head (CT preset, unshaded): off, then α scaled by min(1, ‖∇s‖·Δ₀/G) for G = 0.1 and 0.03: homogeneous tissue fades and its boundaries stay",
        },
    ],
    toggles: &[
        SHADING,
        AMBIENT,
        DIFFUSE,
        SPECULAR,
        SHININESS,
        TWO_SIDED,
        LIGHT,
        GRADIENT_OPACITY,
    ],
};

/// Phong shading on or off.
pub const SHADING: Toggle = Toggle {
    label: "Phong shading",
    flags: &["--shading"],
};

/// The ambient intensity I_a (the light's I_p is 1 − I_a).
pub const AMBIENT: Toggle = Toggle {
    label: "ambient I_a",
    flags: &["--ambient"],
};

/// The diffuse coefficient k_d.
pub const DIFFUSE: Toggle = Toggle {
    label: "diffuse k_d",
    flags: &["--diffuse"],
};

/// The specular coefficient k_s.
pub const SPECULAR: Toggle = Toggle {
    label: "specular k_s",
    flags: &["--specular"],
};

/// The specular exponent n.
pub const SHININESS: Toggle = Toggle {
    label: "shininess n",
    flags: &["--shininess"],
};

/// Two-sided lighting (`--one-sided` turns it off).
pub const TWO_SIDED: Toggle = Toggle {
    label: "two-sided",
    flags: &["--one-sided"],
};

/// The light: a headlight or a fixed direction.
pub const LIGHT: Toggle = Toggle {
    label: "headlight (off: from +x+z)",
    flags: &["--light"],
};

/// Opacity scaled by the gradient magnitude, min(1, ‖∇s‖·Δ₀/G).
pub const GRADIENT_OPACITY: Toggle = Toggle {
    label: "gradient-magnitude opacity",
    flags: &["--gradient-opacity"],
};

/// Phong coefficients: I = I_a·k_d + I_p·k_d·max(0, N·L) + I_p·k_s·max(0, R·V)^n.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Phong {
    /// Ambient intensity I_a ∈ [0, 1].
    pub i_a: f32,
    /// Light intensity I_p ∈ [0, 1].
    pub i_p: f32,
    /// Diffuse reflectance k_d ∈ [0, 1] (also scales the ambient term).
    pub k_d: f32,
    /// Specular reflectance k_s ∈ [0, 1].
    pub k_s: f32,
    /// Shininess n ≥ 1.
    pub n: f32,
    /// Two-sided lighting: a volume's gradient sign is arbitrary (it points toward higher s),
    /// so N is flipped to face the viewer before lighting. One-sided uses N as given.
    pub two_sided: bool,
}

impl Default for Phong {
    /// I_a = 0.3, I_p = 0.7, k_d = 1, k_s = 0.4, n = 20, two-sided.
    fn default() -> Phong {
        Phong {
            i_a: 0.3,
            i_p: 0.7,
            k_d: 1.0,
            k_s: 0.4,
            n: 20.0,
            two_sided: true,
        }
    }
}

impl Phong {
    /// Checks the ranges (k's and intensities in [0, 1], n ≥ 1); `None` outside them.
    pub fn new(
        i_a: f32,
        i_p: f32,
        k_d: f32,
        k_s: f32,
        n: f32,
        two_sided: bool,
    ) -> Option<Phong> {
        let unit = |v: f32| (0.0..=1.0).contains(&v);
        (unit(i_a) && unit(i_p) && unit(k_d) && unit(k_s) && n >= 1.0 && n.is_finite())
            .then_some(Phong {
                i_a,
                i_p,
                k_d,
                k_s,
                n,
                two_sided,
            })
    }

    /// The three Phong terms for a normal, a direction toward the light and a direction
    /// toward the eye ([`phong_terms`]).
    pub fn terms(&self, normal: Vec3, to_light: Vec3, to_eye: Vec3) -> PhongTerms {
        phong_terms(self, normal, to_light, to_eye)
    }

    /// Shades a sample's colour: rgb·(ambient + diffuse) + specular (white light), clamped to
    /// [0, 1] before compositing.
    pub fn shade(&self, rgb: Vec3, normal: Vec3, to_light: Vec3, to_eye: Vec3) -> Vec3 {
        let t = self.terms(normal, to_light, to_eye);
        (rgb * (t.ambient + t.diffuse) + Vec3::splat(t.specular)).clamp(Vec3::ZERO, Vec3::ONE)
    }

    /// [`Phong::shade`] for directions already normalised — `normal` unit, `to_light` and
    /// `to_eye` unit or zero (none) — as the fast path calls it once per sample with the
    /// ray's directions normalised once; a whole-number shininess up to 64 is raised by
    /// multiplication. Agrees with `shade` to 1e-5 for n up to 25, 4e-7·n beyond (tested).
    #[inline]
    pub fn shade_unit(&self, rgb: Vec3, normal: Vec3, to_light: Vec3, to_eye: Vec3) -> Vec3 {
        self.prepare().shade_unit(rgb, normal, to_light, to_eye)
    }

    /// [`Phong::shade_unit`] under a headlight (L = V), from `cos` = N·V alone (N and V
    /// unit). With L = V the reflection R = 2(N·L)N − L gives R·V = 2(N·V)² − 1, so neither
    /// R nor a second dot product is needed. Agrees with `shade_unit(rgb, n, v, v)` to 1e-5
    /// for n up to 25, 4e-7·n beyond (tested).
    #[inline]
    pub fn shade_headlight(&self, rgb: Vec3, cos: f32) -> Vec3 {
        self.prepare().shade_headlight(rgb, cos)
    }

    /// The coefficients' products and the kind of shininess, formed once for many samples
    /// (the fast path prepares them once per frame).
    #[inline]
    pub fn prepare(&self) -> Prepared {
        // Whole: the round trip through i32 keeps n (NaN and huge n do not round-trip).
        let whole = self.n as i32;
        Prepared {
            ambient: self.i_a * self.k_d,
            diffuse: self.i_p * self.k_d,
            specular: self.i_p * self.k_s,
            whole: (whole as f32 == self.n && self.n <= 64.0).then_some(whole),
            n: self.n,
            two_sided: self.two_sided,
        }
    }
}

/// A [`Phong`] prepared for shading many samples ([`Phong::prepare`]): the same values, to
/// the bit, as shading with the `Phong` itself.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prepared {
    /// I_a·k_d.
    ambient: f32,
    /// I_p·k_d.
    diffuse: f32,
    /// I_p·k_s.
    specular: f32,
    /// The shininess, where it is a whole number up to 64 (raised by multiplication).
    whole: Option<i32>,
    /// The shininess n.
    n: f32,
    two_sided: bool,
}

impl Prepared {
    /// [`Phong::shade_unit`].
    #[inline]
    pub fn shade_unit(&self, rgb: Vec3, normal: Vec3, to_light: Vec3, to_eye: Vec3) -> Vec3 {
        let n = if self.two_sided && normal.dot(to_eye) < 0.0 {
            -normal
        } else {
            normal
        };
        let n_dot_l = n.dot(to_light);
        let (diffuse, specular) = if n_dot_l <= 0.0 || to_eye == Vec3::ZERO {
            (0.0, 0.0)
        } else {
            let r = 2.0 * n_dot_l * n - to_light;
            self.lit(n_dot_l, r.dot(to_eye))
        };
        (rgb * (self.ambient + diffuse) + Vec3::splat(specular)).clamp(Vec3::ZERO, Vec3::ONE)
    }

    /// [`Phong::shade_headlight`].
    #[inline]
    pub fn shade_headlight(&self, rgb: Vec3, cos: f32) -> Vec3 {
        // Two-sided lighting flips N to face the viewer: N·V becomes |N·V|.
        let d = if self.two_sided { cos.abs() } else { cos };
        let (diffuse, specular) = if d <= 0.0 {
            (0.0, 0.0)
        } else {
            self.lit(d, 2.0 * d * d - 1.0)
        };
        (rgb * (self.ambient + diffuse) + Vec3::splat(specular)).clamp(Vec3::ZERO, Vec3::ONE)
    }

    /// Whether [`Prepared::shade_headlight4`] shades (a whole shininess up to 64).
    pub fn has_lanes(&self) -> bool {
        self.whole.is_some()
    }

    /// [`Prepared::shade_headlight`] for a colour premultiplied by its opacity, as the fast
    /// path composites it: α·rgb in, α·(lit rgb) out, that is clamp(c·(ambient + diffuse) +
    /// α·specular, 0, α) for c = α·rgb — no division by α and none by it multiplied back.
    /// Equal to α·shade_headlight(c/α, cos) but for rounding (within 2e-6, tested).
    #[inline(always)]
    pub fn shade_headlight_premultiplied(&self, c: Vec3, alpha: f32, cos: f32) -> Vec3 {
        let d = if self.two_sided { cos.abs() } else { cos };
        let (diffuse, specular) = if d <= 0.0 {
            (0.0, 0.0)
        } else {
            self.lit(d, 2.0 * d * d - 1.0)
        };
        (c * (self.ambient + diffuse) + Vec3::splat(alpha * specular))
            .clamp(Vec3::ZERO, Vec3::splat(alpha))
    }

    /// [`Prepared::shade_headlight_premultiplied`] for four samples at once, one per lane:
    /// the premultiplied channels `c`, the opacities `alpha` and N·V `cos` in lanes, the lit
    /// channels returned in lanes — the same operations lane by lane, so the same values to
    /// the bit. Only for a whole shininess up to 64 (`None` otherwise: its `powf` has no lane
    /// form here).
    #[inline(always)]
    pub fn shade_headlight4(
        &self,
        [r, g, b]: [Vec4; 3],
        alpha: Vec4,
        cos: Vec4,
    ) -> Option<[Vec4; 3]> {
        let k = self.whole?;
        let d = if self.two_sided { cos.abs() } else { cos };
        // R·V = 2(N·V)² − 1, and max(0, R·V) as f32::max takes it (a NaN gives 0).
        let base = (2.0 * d * d - 1.0).max(Vec4::ZERO);
        // Raised as one lane is: the same multiplications in the same order.
        let power = powi(base, k, Vec4::ONE);
        // Where N·V ≤ 0 neither term lights.
        let dark = d.cmple(Vec4::ZERO);
        let diffuse = Vec4::select(dark, Vec4::ZERO, Vec4::splat(self.diffuse) * d);
        let specular =
            alpha * Vec4::select(dark, Vec4::ZERO, Vec4::splat(self.specular) * power);
        let shade = |c: Vec4| {
            (c * (Vec4::splat(self.ambient) + diffuse) + specular).clamp(Vec4::ZERO, alpha)
        };
        Some([shade(r), shade(g), shade(b)])
    }

    /// The diffuse and specular intensities for N·L > 0 and R·V: I_p·k_d·(N·L) and
    /// I_p·k_s·max(0, R·V)^n.
    #[inline(always)]
    fn lit(&self, n_dot_l: f32, r_dot_v: f32) -> (f32, f32) {
        let base = r_dot_v.max(0.0);
        let power = match self.whole {
            Some(k) => powi(base, k, 1.0),
            None => base.powf(self.n),
        };
        (self.diffuse * n_dot_l, self.specular * power)
    }
}

/// `x` raised to the whole power `k` by repeated squaring: the algorithm of the runtime
/// routine behind `f32::powi` (`__powisf2`), so the same value to the bit, but inlined —
/// the call made every shaded sample of the fast path spill its vector registers. For an
/// f32 (`one` = 1) or four lanes at once (`one` = `Vec4::ONE`).
#[inline(always)]
fn powi<T: Copy + std::ops::MulAssign + std::ops::Div<Output = T>>(
    mut x: T,
    k: i32,
    one: T,
) -> T {
    let mut left = k.unsigned_abs();
    let mut r = one;
    loop {
        if left & 1 == 1 {
            r *= x;
        }
        left >>= 1;
        if left == 0 {
            break;
        }
        x *= x;
    }
    if k < 0 { one / r } else { r }
}

// ANCHOR: phong_terms
/// The three Phong terms of `p` for a normal, a direction toward the light and a direction
/// toward the eye (none needs to be unit length; a zero vector gives ambient only). Lab 5's
/// solution.
pub fn phong_terms(p: &Phong, normal: Vec3, to_light: Vec3, to_eye: Vec3) -> PhongTerms {
    // ANCHOR: lab_phong
    let ambient = p.i_a * p.k_d;
    let (Some(mut n), Some(l), Some(v)) = (
        normal.try_normalize(),
        to_light.try_normalize(),
        to_eye.try_normalize(),
    ) else {
        return PhongTerms {
            ambient,
            diffuse: 0.0,
            specular: 0.0,
        };
    };
    if p.two_sided && n.dot(v) < 0.0 {
        n = -n;
    }
    let n_dot_l = n.dot(l);
    if n_dot_l <= 0.0 {
        return PhongTerms {
            ambient,
            diffuse: 0.0,
            specular: 0.0,
        };
    }
    // R is L mirrored about N.
    let r = 2.0 * n_dot_l * n - l;
    let diffuse = p.i_p * p.k_d * n_dot_l;
    let specular = p.i_p * p.k_s * r.dot(v).max(0.0).powf(p.n);
    PhongTerms {
        ambient,
        diffuse,
        specular,
    }
    // ANCHOR_END: lab_phong
}
// ANCHOR_END: phong_terms

/// The ambient, diffuse and specular intensities of one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhongTerms {
    /// I_a·k_d (emission).
    pub ambient: f32,
    /// I_p·k_d·max(0, N·L) (scattering).
    pub diffuse: f32,
    /// I_p·k_s·max(0, R·V)^n (scattering).
    pub specular: f32,
}

/// Where the light comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// At the eye: L = V for every sample.
    Headlight,
    /// A fixed direction toward the light, in world space (need not be unit length).
    Directional(Vec3),
}

impl Light {
    /// The direction toward the light for a sample seen along `to_eye`.
    #[inline]
    pub fn to_light(self, to_eye: Vec3) -> Vec3 {
        match self {
            Light::Headlight => to_eye,
            Light::Directional(d) => d,
        }
    }
}

/// Valid Phong coefficients: I_a, I_p, k_d, k_s in [0, 1], n in [1, 100), either sidedness
/// (a proptest strategy, shared by this stage's tests, the lab's checks and
/// `tests/properties.rs`).
pub fn phong() -> impl Strategy<Value = Phong> {
    (
        0.0f32..=1.0,
        0.0f32..=1.0,
        0.0f32..=1.0,
        0.0f32..=1.0,
        1.0f32..100.0,
        any::<bool>(),
    )
        .prop_map(|(i_a, i_p, k_d, k_s, n, two)| {
            Phong::new(i_a, i_p, k_d, k_s, n, two).unwrap()
        })
}

/// Directions of length ≥ 0.1 (not unit: the laws hold for any length).
pub fn direction() -> impl Strategy<Value = Vec3> {
    prop::array::uniform3(-1.0f32..1.0)
        .prop_filter("non-zero", |v| Vec3::from_array(*v).length() > 0.1)
        .prop_map(Vec3::from_array)
}

#[cfg(test)]
mod tests {
    use super::*;
    use super::{direction, phong};
    use proptest::prelude::*;

    /// How far two ways of forming R·V may shade apart: R·V differs by a few ulp (some
    /// 10⁻⁷ relative) between them, and raising it to the n-th power multiplies that relative
    /// error by n — 1e-5 holds to n ≈ 25 (found by proptest: 1.6e-5 at n = 97.5), so the
    /// bound grows as 4e-7·n beyond.
    fn power_tolerance(n: f32) -> f32 {
        1e-5f32.max(4e-7 * n)
    }

    proptest! {
        /// The inlined power is `f32::powi` to the bit (the same multiplications in the same
        /// order), for any base and whole exponent up to ±64.
        #[test]
        fn inlined_powi_is_powi(x in -4.0f32..4.0, k in -64i32..=64) {
            prop_assert_eq!(powi(x, k, 1.0).to_bits(), x.powi(k).to_bits(), "{}^{}", x, k);
        }

        /// The fast path's `shade_unit` is `shade` for unit directions (tolerance
        /// [`power_tolerance`]: powi against powf, and one normalisation fewer), a zero light
        /// or eye included.
        #[test]
        fn shade_unit_is_shade(
            p in phong(),
            n in direction(),
            l in direction(),
            v in direction(),
            rgb in prop::array::uniform3(0.0f32..=1.0),
            none in 0u8..4,
        ) {
            let (n, rgb) = (n.normalize(), Vec3::from_array(rgb));
            let l = if none == 1 { Vec3::ZERO } else { l.normalize() };
            let v = if none == 2 { Vec3::ZERO } else { v.normalize() };
            let (a, b) = (p.shade(rgb, n, l, v), p.shade_unit(rgb, n, l, v));
            prop_assert!((a - b).abs().max_element() < power_tolerance(p.n), "{a} vs {b}");
        }

        /// `shade_headlight` is `shade_unit` with the light at the eye (tolerance
        /// [`power_tolerance`]: R·V from 2(N·V)² − 1 instead of from R).
        #[test]
        fn shade_headlight_is_shade_unit(
            p in phong(),
            n in direction(),
            v in direction(),
            rgb in prop::array::uniform3(0.0f32..=1.0),
        ) {
            let (n, v, rgb) = (n.normalize(), v.normalize(), Vec3::from_array(rgb));
            let (a, b) = (p.shade_unit(rgb, n, v, v), p.shade_headlight(rgb, n.dot(v)));
            prop_assert!((a - b).abs().max_element() < power_tolerance(p.n), "{a} vs {b}");
        }
    }

    proptest! {
        /// Four lanes under a headlight are four `shade_headlight_premultiplied`s, to the
        /// bit (any coefficients with a whole shininess, either side, N·V in [−1, 1]).
        #[test]
        fn four_lanes_are_four_headlights(
            p in phong(),
            k in 1i32..=64,
            cos in prop::array::uniform4(-1.0f32..=1.0),
            rgb in prop::array::uniform4(prop::array::uniform3(0.0f32..=1.0)),
            alpha in prop::array::uniform4(0.0f32..=1.0),
        ) {
            let p = Phong { n: k as f32, ..p }.prepare();
            let c = |l: usize| Vec3::from_array(rgb[l]) * alpha[l];
            let lanes = |a: usize| Vec4::from_array([0, 1, 2, 3].map(|l| c(l)[a]));
            let four = p
                .shade_headlight4([lanes(0), lanes(1), lanes(2)], Vec4::from_array(alpha), Vec4::from_array(cos))
                .expect("a whole shininess");
            for l in 0..4 {
                let one = p.shade_headlight_premultiplied(c(l), alpha[l], cos[l]);
                for a in 0..3 {
                    prop_assert_eq!(four[a][l].to_bits(), one[a].to_bits(), "lane {} channel {}", l, a);
                }
            }
        }

        /// Shading the premultiplied colour is premultiplying the shaded colour: within 2e-6,
        /// a few ulps of a value in [0, 1] from the division and multiplication it leaves out
        /// and the clamp at α instead of at 1 (both sides raise the same power).
        #[test]
        fn premultiplied_shading_is_shading_premultiplied(
            p in phong(),
            cos in -1.0f32..=1.0,
            rgb in prop::array::uniform3(0.0f32..=1.0),
            alpha in 1e-3f32..=1.0,
        ) {
            let c = Vec3::from_array(rgb) * alpha;
            let a = p.prepare().shade_headlight_premultiplied(c, alpha, cos);
            let b = p.shade_headlight(c / alpha, cos) * alpha;
            prop_assert!((a - b).abs().max_element() < 2e-6, "{a} vs {b}");
        }
    }

    #[test]
    fn headlight_on_a_facing_surface_is_full_diffuse() {
        let p = Phong {
            k_s: 0.0,
            ..Phong::default()
        };
        let t = p.terms(Vec3::Z, Vec3::Z, Vec3::Z);
        assert!((t.ambient + t.diffuse - 1.0).abs() < 1e-6);
        // Two-sided: the flipped normal lights the same.
        let back = p.terms(-Vec3::Z, Vec3::Z, Vec3::Z);
        assert_eq!(t, back);
        let one = Phong {
            two_sided: false,
            ..p
        };
        assert_eq!(one.terms(-Vec3::Z, Vec3::Z, Vec3::Z).diffuse, 0.0);
        assert!(Phong::new(0.3, 0.7, 1.2, 0.0, 10.0, true).is_none());
        assert!(Phong::new(0.3, 0.7, 1.0, 0.0, 0.5, true).is_none());
    }
}
