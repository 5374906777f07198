//! Ray traversal: how samples along a ray become a pixel — accumulation (composite),
//! absorption only, maximum and minimum intensity projection, average, additive, and
//! thresholds — plus the segment
//! layout with jitter (lesson 6; book chapter "Traversal and compositing"; viewer panel
//! "Compositing").

pub mod clipping;
pub mod compositing;
pub mod figures;
pub mod lab;
pub mod lab_crop;
#[cfg(feature = "viewer")]
pub mod panel;
#[cfg(test)]
mod properties;

use crate::lesson::{Figure, Lesson, Stage, Toggle};

/// Lesson 6's entry in the registry (`lessons::LESSONS`).
pub const LESSON: Lesson = Lesson {
    number: 6,
    title: "Compositing and ray traversal",
    stage: Stage::Traversal,
    modules: &["traversal", "compositing", "clipping"],
    folder: "l06_traversal",
    chapters: &["06-traversal.md"],
    program: "lesson06_traversal",
    figures: &[
        Figure {
            file: "traversal-modes.png",
            caption: "Marschner–Lobb 41³ under each traversal mode",
        },
        Figure {
            file: "optical-models.png",
            caption: "Max's optical models on the CT head seen from the front, through one faint white ramp (α from 0 to 0.05 per Δ₀): absorption only (a radiograph, I₀ white), emission–absorption, and the additive line integral of s",
        },
        Figure {
            file: "jitter.png",
            caption: "a narrow opacity peak at a coarse step (2 Δ₀): wood-grain banding, the noise jitter trades it for, and a fine-step reference",
        },
        Figure {
            file: "clipping.png",
            caption: "cutting Marschner–Lobb 41³ open: a crop box, a clipping plane, the plane with its cap, and a window/level transfer function",
        },
    ],
    toggles: &[
        MODE,
        ISO,
        EARLY_TERMINATION,
        JITTER,
        SCALAR_COLOUR,
        ORDER,
        CROP,
        CLIP_PLANE,
        CAP,
    ],
};

/// The traversal mode.
pub const MODE: Toggle = Toggle {
    label: "mode",
    flags: &["--mode"],
};

/// The threshold modes' isovalue S.
pub const ISO: Toggle = Toggle {
    label: "isovalue S",
    flags: &["--iso"],
};

/// The opacity at which a ray stops.
pub const EARLY_TERMINATION: Toggle = Toggle {
    label: "early termination A_max",
    flags: &["--early-termination"],
};

/// Jittered segment starts.
pub const JITTER: Toggle = Toggle {
    label: "jitter",
    flags: &["--jitter"],
};

/// Colours the scalar modes by the transfer function (the CLI does when `--tf` is given).
pub const SCALAR_COLOUR: Toggle = Toggle {
    label: "colour mip/minip/average/additive/threshold by the TF",
    flags: &["--tf"],
};

/// The compositing order.
pub const ORDER: Toggle = Toggle {
    label: "back to front",
    flags: &["--order"],
};

/// The crop box.
pub const CROP: Toggle = Toggle {
    label: "crop box (voxel indices)",
    flags: &["--crop"],
};

/// The clipping plane.
pub const CLIP_PLANE: Toggle = Toggle {
    label: "clipping plane (keeps N·x ≤ D)",
    flags: &["--clip-plane"],
};

/// The cap on the plane's cut.
pub const CAP: Toggle = Toggle {
    label: "cap the cut (show the data on it)",
    flags: &["--cap"],
};

/// What a ray computes from its samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode {
    /// The emission–absorption integral: classify, correct opacity, composite.
    Composite,
    /// Max's absorption-only model, a radiograph: I = I₀·e^(−∫k) in grey, the extinction
    /// k = −ln(1 − α)/Δ₀ from the TF's α and I₀ the background (white by default in this
    /// mode). The same segments and opacities as [`Mode::Composite`], so the image is
    /// I₀·(1 − A) for composite's accumulated opacity A; the colours take no part.
    Absorption,
    /// Maximum intensity projection: the largest s along the ray, over the rule's samples
    /// and every segment boundary (the exit included).
    Mip,
    /// Minimum intensity projection: the smallest s, over the same samples as [`Mode::Mip`].
    Minip,
    /// The length-weighted mean of s along the ray.
    Average,
    /// Σ s·Δ over the ray divided by the box diagonal: an X-ray-like projection that stays in
    /// [0, 1] and is linear in the data.
    Additive,
    /// The first crossing of the isovalue `iso` (s units), refined between the two bracketing
    /// samples; an opaque surface.
    Threshold {
        /// The isovalue S ∈ [0, 1].
        iso: f32,
    },
    /// Every crossing of `iso`, each composited front to back with the TF's colour and opacity
    /// at S (no length correction: a crossing is a surface, not a segment).
    ThresholdAccumulate {
        /// The isovalue S ∈ [0, 1].
        iso: f32,
    },
}

impl Mode {
    /// The modes lesson 6 shows side by side (its figure, its program): one of each kind,
    /// the threshold at s = 0.5.
    pub const SHOWN: [Mode; 6] = [
        Mode::Composite,
        Mode::Mip,
        Mode::Minip,
        Mode::Average,
        Mode::Additive,
        Mode::Threshold { iso: 0.5 },
    ];

    /// The `--mode` names.
    pub const NAMES: [&'static str; 8] = [
        "composite",
        "absorption",
        "mip",
        "minip",
        "average",
        "additive",
        "threshold",
        "threshold-accumulate",
    ];

    /// Parses a `--mode` name; the threshold modes take `iso`.
    pub fn from_name(name: &str, iso: Option<f32>) -> Option<Mode> {
        Some(match (name, iso) {
            ("composite", _) => Mode::Composite,
            ("absorption", _) => Mode::Absorption,
            ("mip", _) => Mode::Mip,
            ("minip", _) => Mode::Minip,
            ("average", _) => Mode::Average,
            ("additive", _) => Mode::Additive,
            ("threshold", Some(iso)) => Mode::Threshold { iso },
            ("threshold-accumulate", Some(iso)) => Mode::ThresholdAccumulate { iso },
            _ => return None,
        })
    }

    /// The `--mode` name.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Composite => "composite",
            Mode::Absorption => "absorption",
            Mode::Mip => "mip",
            Mode::Minip => "minip",
            Mode::Average => "average",
            Mode::Additive => "additive",
            Mode::Threshold { .. } => "threshold",
            Mode::ThresholdAccumulate { .. } => "threshold-accumulate",
        }
    }

    /// The background radiance I₀ when none is given: white for [`Mode::Absorption`] (a
    /// radiograph shows the light that gets through), black otherwise.
    pub fn default_background(self) -> glam::Vec3 {
        match self {
            Mode::Absorption => glam::Vec3::ONE,
            _ => glam::Vec3::ZERO,
        }
    }

    /// Whether the mode looks for crossings of an isovalue.
    pub fn is_threshold(self) -> bool {
        matches!(
            self,
            Mode::Threshold { .. } | Mode::ThresholdAccumulate { .. }
        )
    }

    /// Whether the mode reduces the samples to one scalar (mip, minip, average, additive).
    pub fn is_scalar(self) -> bool {
        matches!(
            self,
            Mode::Mip | Mode::Minip | Mode::Average | Mode::Additive
        )
    }
}

/// The order in which composite mode visits the segments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Order {
    /// Eye to back: C ← C + (1 − A)·c; allows early termination.
    FrontToBack,
    /// Back to eye, "over": C ← c + (1 − α)·C starting from I₀.
    BackToFront,
}

/// The most segments a ray is cut into (2²⁰): far beyond any sane step (a 4096³ volume's
/// diagonal at a step of 0.01 voxel is 7·10⁵), so it only bounds degenerate requests.
pub const MAX_SEGMENTS: u32 = 1 << 20;

/// The segments of one ray: [0, L] (distances from the entry point) cut at `first`,
/// `first + Δ`, `first + 2Δ`, …; `first` = Δ without jitter, u·Δ with a jitter offset u.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segments {
    /// Length of the ray inside the box.
    pub length: f32,
    /// The step Δ (world units).
    pub step_len: f32,
    offset: f32,
    count: u32,
}

impl Segments {
    /// Segments of `step_len` over `length`, the first ending at `offset`·Δ (offset ∈ (0,1];
    /// 1 means no jitter). n = 1 + ⌈(L − u·Δ)/Δ⌉, with a 10⁻⁴Δ tolerance so rounding adds no
    /// sliver segment. A ray never has more than about [`MAX_SEGMENTS`]: where `step_len`
    /// would give more, Δ is raised to L / `MAX_SEGMENTS` (so every ray ends in bounded time,
    /// whatever the grid's spacings and the step).
    pub fn new(length: f32, step_len: f32, offset: f32) -> Segments {
        // At most MAX_SEGMENTS: a longer ray takes a proportionally longer step.
        let step_len = step_len.max(length / MAX_SEGMENTS as f32);
        let offset = offset.clamp(1e-4, 1.0);
        let rest = ((length - offset * step_len) / step_len - 1e-4)
            .ceil()
            .max(0.0);
        Segments {
            length,
            step_len,
            offset,
            // `as` saturates; the add must too (a tiny step asks for more than u32::MAX).
            count: (rest as u32).saturating_add(1),
        }
    }

    /// Number of segments.
    pub fn len(&self) -> u32 {
        self.count
    }

    /// Always false: a ray inside the box has at least one segment.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Segment `i`: its start and its length (the last one ends at L). Boundary i ≥ 1 sits at
    /// (i − 1 + u)·Δ, computed as one product so that, without jitter (u = 1), halving Δ keeps
    /// every boundary bit for bit (nested refinement).
    #[inline]
    pub fn get(&self, i: u32) -> (f32, f32) {
        let boundary = |i: u32| {
            if i == 0 {
                0.0
            } else {
                (i as f32 - 1.0 + self.offset) * self.step_len
            }
        };
        let start = boundary(i);
        let end = if i + 1 == self.count {
            self.length
        } else {
            boundary(i + 1)
        };
        (start, (end - start).max(0.0))
    }
}

/// A deterministic jitter offset in (0,1] for pixel (x, y) and `seed` (SplitMix64), the same
/// for any thread count and run.
pub fn jitter_offset(seed: u64, x: u32, y: u32) -> f32 {
    let mut z = seed ^ ((x as u64) << 32 | y as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    // 24 random bits → (0, 1].
    ((z >> 40) as f32 + 1.0) / (1u64 << 24) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_cover_the_ray() {
        for (l, d, o) in [
            (10.0, 1.0, 1.0),
            (10.0, 3.0, 1.0),
            (10.0, 3.0, 0.25),
            (0.5, 2.0, 1.0),
            (2.0, 0.5, 0.001),
        ] {
            let s = Segments::new(l, d, o);
            let total: f32 = (0..s.len()).map(|i| s.get(i).1).sum();
            assert!((total - l).abs() < 1e-5, "{l} {d} {o}");
            for i in 0..s.len() {
                assert!(s.get(i).1 <= d * 1.0001 && s.get(i).1 >= 0.0);
            }
        }
        assert_eq!(Segments::new(10.0, 1.0, 1.0).len(), 10);
        let j = jitter_offset(7, 3, 4);
        assert!(
            j > 0.0 && j <= 1.0 && j == jitter_offset(7, 3, 4) && j != jitter_offset(8, 3, 4)
        );
    }
}
