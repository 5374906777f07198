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
use glam::Vec3;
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
/// (a proptest strategy, shared by this stage's tests, the lab's checks and the lesson's
/// properties).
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
