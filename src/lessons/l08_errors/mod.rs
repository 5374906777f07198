//! Pre-integrated classification (lesson 8; Engel, Kraus and Ertl 2001, Röttger et al. 2000;
//! book chapter "Sources of error"). A transfer function can hold frequencies far above the
//! data's, so sampling it at the grid's rate aliases. Pre-integration splits the integral in
//! two: the ray samples s at the rate the grid asks for, at both ends of each segment, and a
//! table holds the segment's colour and opacity for every pair (s_front, s_back), integrated
//! once over the TF at the TF's own resolution.
//!
//! The table is for one segment length d (in units of Δ₀, the length the TF's α is for).
//! Segments of another length ℓ — the ray caster's last, shorter segment, and the slicer's
//! plane spacing along oblique and perspective rays — are corrected as opacity correction
//! corrects a sample: α' = 1 − (1 − α)^(ℓ/d), C' = C·α'/α. That is exact where s is constant
//! along the segment (the table's diagonal) and an approximation elsewhere: a 3-D table over
//! (s_front, s_back, ℓ) would be exact, at n times the memory and build time.

pub mod demos;
pub mod figures;
#[cfg(feature = "viewer")]
pub mod panel;
#[cfg(test)]
mod properties;

use crate::classification::{Classify, Lut, TransferFunction};
use crate::lesson::{Figure, Lesson, Stage, Toggle};
use glam::{Vec3, Vec4};

/// Lesson 8's entry in the registry (`lessons::LESSONS`).
pub const LESSON: Lesson = Lesson {
    number: 8,
    title: "Sources of error",
    stage: Stage::Errors,
    modules: &["preintegration", "demos"],
    folder: "l08_errors",
    chapters: &["08-errors.md"],
    program: "lesson08_errors",
    figures: FIGURES,
    toggles: &[TABLE, QUANTIZE, LUT, BUFFER, OPACITY_CORRECTION, RAYS],
};

/// The pre-integration table's side.
pub const TABLE: Toggle = Toggle {
    label: "pre-integration table side",
    flags: &["--table"],
};

/// The bits the volume is quantized to.
pub const QUANTIZE: Toggle = Toggle {
    label: "volume precision",
    flags: &["--quantize"],
};

/// The lookup table's length.
pub const LUT: Toggle = Toggle {
    label: "LUT entries",
    flags: &["--lut"],
};

/// An 8-bit compositing buffer.
pub const BUFFER: Toggle = Toggle {
    label: "8-bit compositing buffer",
    flags: &["--buffer"],
};

/// Opacity correction for the step.
pub const OPACITY_CORRECTION: Toggle = Toggle {
    label: "opacity correction",
    flags: &["--no-opacity-correction"],
};

/// Rays per pixel: supersampled, or fewer rays scaled up.
pub const RAYS: Toggle = Toggle {
    label: "rays",
    flags: &["--supersample", "--image-scale"],
};

/// Every figure of the demos, in the order `demo all` writes them: the lesson registry's
/// figure list for lesson 8, and the source of each figure's title.
pub const FIGURES: &[Figure] = &[
    fig(
        "sampling-ml.png",
        "Sampling along the ray, Marschner-Lobb 41^3: 1/20x, 1/10x, 1x, 64 and 640 samples per ray, 1/10x without opacity correction",
    ),
    fig(
        "sampling-head.png",
        "Sampling along the ray, CT head (vtk_headsq): 1/20x, 1/10x, 1x, 1/10x without opacity correction",
    ),
    fig(
        "rays-ml.png",
        "Number of rays, Marschner-Lobb 41^3 (zoom 1.5): 1/2x rays, one per pixel, 2x2 and 3x3 supersampled",
    ),
    fig(
        "classification-ml.png",
        "A narrow opacity peak, CPU slices, Marschner-Lobb 41^3: 128 pre, 128 post, 284 post, 128 pre-integrated",
    ),
    fig(
        "classification-head.png",
        "A narrow opacity peak, CPU slices, CT head: 128 pre, 128 post, 284 post, 128 pre-integrated",
    ),
    fig(
        "classification-gpu.png",
        "A narrow opacity peak, GPU 3-D slicer, Marschner-Lobb 41^3: 128 pre, 128 post, 284 post, 128 pre-integrated",
    ),
    fig(
        "preintegration-render.png",
        "Pre-integrated with 128 slices: a 16^2 against a 256^2 table",
    ),
    fig(
        "preintegration-tables.png",
        "Pre-integration tables (peak and spectrum TFs): full attenuation integral against the fast approximation",
    ),
    fig(
        "quantization-volume.png",
        "Volume quantization: a distance field at 16, 8, 6 and 4 bits, shaded (normals from quantized data)",
    ),
    fig(
        "quantization-lut.png",
        "TF lookup table length: 16, 64 and 256 entries (narrow peak, step 0.1)",
    ),
    fig(
        "quantization-buffer.png",
        "An 8-bit compositing buffer with low opacities (alpha <= 0.02), at two steps, against float",
    ),
    fig(
        "quantization-hdr.png",
        "A high-dynamic-range field (four decades) at 16 and 8 bits",
    ),
    fig(
        "jitter-sphere.png",
        "Jitter: a thin spherical shell at step 2 - wood grain, jittered into noise, supersampled",
    ),
];

const fn fig(file: &'static str, caption: &'static str) -> Figure {
    Figure { file, caption }
}

/// The largest table side accepted (4096² entries of 16 bytes: 256 MiB).
pub const MAX_SIDE: usize = 4096;

/// How a table entry integrates the TF over the segment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Integration {
    /// The full attenuation integral: the segment is cut into one sub-segment per table step
    /// (1/(n−1) in s) that s crosses, each with the TF's colour and extinction read (by its
    /// `classify`, a filtered LUT lookup for a [`Lut`]) at its midpoint, composited front to
    /// back with exact exponential attenuation inside each. That is one sub-segment per TF
    /// entry only where the LUT has n entries: with the renderer's defaults (a 256² table
    /// over the 1024-entry LUT) each sub-segment spans about four LUT entries and reads the
    /// LUT once, a midpoint rule over s at the table's resolution. Costs O(n³) for n².
    Full,
    /// Engel et al.'s fast approximation: α from the integral of the extinction and C from
    /// the integral of the emission, both read from 1-D prefix integrals in O(n²), with no
    /// attenuation inside the segment (the colour is too bright where α is large).
    NoSelfAttenuation,
}

impl Integration {
    /// Both methods.
    pub const ALL: [Integration; 2] = [Integration::Full, Integration::NoSelfAttenuation];

    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Integration::Full => "full",
            Integration::NoSelfAttenuation => "no-self-attenuation",
        }
    }
}

/// A 2-D pre-integration table: for s_front = i/(n−1) and s_back = j/(n−1), the premultiplied
/// colour C and opacity α of a segment of length d along which s runs linearly from s_front
/// to s_back.
#[derive(Clone, Debug, PartialEq)]
pub struct PreIntegrated {
    side: usize,
    length: f32,
    method: Integration,
    /// Row j (s_back), column i (s_front): `entries[j·n + i]` = (C, α).
    entries: Vec<Vec4>,
}

/// The TF at n equally spaced s, colour and opacity per Δ₀.
fn tabulate(tf: &impl Classify, n: usize) -> Vec<Vec4> {
    (0..n)
        .map(|i| tf.classify(i as f32 / (n - 1) as f32))
        .collect()
}

impl PreIntegrated {
    /// Integrates `tf` into an n×n table for segments of length `d` (units of Δ₀). `None`
    /// unless 2 ≤ n ≤ [`MAX_SIDE`] and d is finite and positive (checked before anything is
    /// allocated). The TF is read once per sub-segment of 1/(n−1) in s (see
    /// [`Integration::Full`]): at the TF's own resolution where n is the LUT's length, at the
    /// table's, coarser, where the LUT is longer, as with the defaults.
    // ANCHOR: preintegrate
    pub fn new(
        tf: &impl Classify,
        n: usize,
        d: f32,
        method: Integration,
    ) -> Option<PreIntegrated> {
        if !((2..=MAX_SIDE).contains(&n) && d.is_finite() && d > 0.0) {
            return None;
        }
        let tf_at = |s: f32| tf.classify(s.clamp(0.0, 1.0));
        let mut entries = vec![Vec4::ZERO; n * n];
        let step = 1.0 / (n - 1) as f32;
        match method {
            Integration::Full => {
                for j in 0..n {
                    for i in 0..n {
                        let (s_f, s_b) = (i as f32 * step, j as f32 * step);
                        // One sub-segment per table step crossed (at least one).
                        let m = i.abs_diff(j).max(1);
                        let h = d / m as f32;
                        let (mut c, mut t) = (Vec3::ZERO, 1.0f32);
                        for k in 0..m {
                            let s = s_f + (s_b - s_f) * (k as f32 + 0.5) / m as f32;
                            let v = tf_at(s);
                            // α is the opacity of one Δ₀: the extinction is τ = −ln(1 − α) per
                            // Δ₀, so a length h keeps (1 − α)^h (α = 1 is opaque: τ = ∞).
                            let a = 1.0 - (1.0 - v.w.clamp(0.0, 1.0)).powf(h);
                            c += t * a * v.truncate();
                            t *= 1.0 - a;
                        }
                        entries[j * n + i] = c.extend(1.0 - t);
                    }
                }
            }
            Integration::NoSelfAttenuation => {
                // Prefix integrals over s of the extinction τ(s) and the emission τ(s)·rgb(s).
                let tau = |v: Vec4| -(1.0 - v.w.clamp(0.0, 1.0 - 1e-6)).ln();
                let samples = tabulate(tf, n);
                let mut big_t = vec![0.0f32; n];
                let mut big_k = vec![Vec3::ZERO; n];
                for i in 1..n {
                    let (a, b) = (samples[i - 1], samples[i]);
                    big_t[i] = big_t[i - 1] + 0.5 * step * (tau(a) + tau(b));
                    big_k[i] = big_k[i - 1]
                        + 0.5 * step * (tau(a) * a.truncate() + tau(b) * b.truncate());
                }
                for j in 0..n {
                    for i in 0..n {
                        let (tau_d, emission) = if i == j {
                            let v = samples[i];
                            (tau(v) * d, tau(v) * v.truncate() * d)
                        } else {
                            let ds = (j as f32 - i as f32) * step;
                            (
                                d * (big_t[j] - big_t[i]) / ds,
                                d * (big_k[j] - big_k[i]) / ds,
                            )
                        };
                        let alpha = 1.0 - (-tau_d).exp();
                        // Without attenuation inside the segment C may exceed α·max(rgb):
                        // clamp it to α so a pixel stays a possible colour.
                        entries[j * n + i] = emission.min(Vec3::splat(alpha)).extend(alpha);
                    }
                }
            }
        }
        Some(PreIntegrated {
            side: n,
            length: d,
            method,
            entries,
        })
    }
    // ANCHOR_END: preintegrate

    /// The table's side n.
    pub fn side(&self) -> usize {
        self.side
    }

    /// The segment length d the table is for, in units of Δ₀.
    pub fn length(&self) -> f32 {
        self.length
    }

    /// How it was integrated.
    pub fn method(&self) -> Integration {
        self.method
    }

    /// The entries, row j = s_back, column i = s_front: `entries()[j·n + i]` = (C, α).
    pub fn entries(&self) -> &[Vec4] {
        &self.entries
    }

    /// The entry at exactly (i, j).
    pub fn entry(&self, i: usize, j: usize) -> Vec4 {
        self.entries[j * self.side + i]
    }

    // ANCHOR: lookup
    /// (C, α) of a segment of length d from `s_front` to `s_back`, bilinear between the
    /// entries (along s_front first, as the GPU slicer does); empty (zero) if either end is
    /// NaN.
    pub fn lookup(&self, s_front: f32, s_back: f32) -> Vec4 {
        if s_front.is_nan() || s_back.is_nan() {
            return Vec4::ZERO;
        }
        let n = self.side;
        let at = |s: f32| {
            let x = s.clamp(0.0, 1.0) * (n - 1) as f32;
            let i = (x as usize).min(n - 2);
            (i, x - i as f32)
        };
        let ((i, fx), (j, fy)) = (at(s_front), at(s_back));
        let row = |j: usize| self.entry(i, j).lerp(self.entry(i + 1, j), fx);
        row(j).lerp(row(j + 1), fy)
    }

    /// The segment from `s_front` to `s_back` of length `len` (units of Δ₀): the table entry
    /// corrected from d to `len` (exact for constant s, see the module notes). Returns the
    /// premultiplied colour and the opacity.
    pub fn segment(&self, s_front: f32, s_back: f32, len: f32) -> (Vec3, f32) {
        let v = self.lookup(s_front, s_back);
        if v.w <= 0.0 {
            return (Vec3::ZERO, 0.0);
        }
        if len == self.length {
            return (v.truncate(), v.w);
        }
        let alpha = 1.0 - (1.0 - v.w.min(1.0)).powf(len / self.length);
        (v.truncate() * (alpha / v.w), alpha)
    }
    // ANCHOR_END: lookup

    /// A picture of the table: s_front to the right, s_back upwards; colour C/α where α > 0
    /// times α (what the segment adds over black), with a side of `side` pixels.
    pub fn picture(&self, side: u32) -> image::RgbImage {
        let mut img = image::RgbImage::new(side, side);
        for (x, y, p) in img.enumerate_pixels_mut() {
            let s_f = (x as f32 + 0.5) / side as f32;
            let s_b = 1.0 - (y as f32 + 0.5) / side as f32;
            let c = self.lookup(s_f, s_b).truncate();
            let q = |v: f32| (255.0 * v.clamp(0.0, 1.0)).round() as u8;
            *p = image::Rgb([q(c.x), q(c.y), q(c.z)]);
        }
        img
    }
}

/// The side of the pre-integration table when none is given (`--table`): 256² entries
/// integrate in tens of milliseconds, fast enough to rebuild while a TF is edited.
pub const DEFAULT_SIDE: usize = 256;

/// What the renderers classify with: a LUT and, for pre-integrated classification, the table
/// integrated from it.
#[derive(Clone, Debug, PartialEq)]
pub struct Classifier {
    /// The post-classification lookup (every mode that classifies single values uses it).
    pub lut: Lut,
    /// The pre-integration table, read under
    /// [`crate::render::Classification::PreIntegrated`].
    pub table: Option<PreIntegrated>,
}

impl Classifier {
    /// The LUT alone.
    pub fn new(lut: Lut) -> Classifier {
        Classifier { lut, table: None }
    }

    /// The LUT with a `side`² table integrated from it (the full attenuation integral) for
    /// segments of length `d` (units of Δ₀); `None` for a side or length
    /// [`PreIntegrated::new`] refuses.
    pub fn preintegrated(lut: Lut, side: usize, d: f32) -> Option<Classifier> {
        let table = PreIntegrated::new(&lut, side, d, Integration::Full)?;
        Some(Classifier {
            lut,
            table: Some(table),
        })
    }
}

impl Classify for Classifier {
    #[inline]
    fn classify(&self, s: f32) -> Vec4 {
        self.lut.classify(s)
    }
}

/// What the renderers classify with: lesson 2's [`Classify`], and the table that
/// pre-integrated classification reads where the classifier carries one (lesson 2's
/// contract knows nothing of lesson 8: this trait adds it).
pub trait ClassifyPreIntegrated: Classify {
    /// The pre-integration table, if any; `None` by default.
    fn preintegrated(&self) -> Option<&PreIntegrated> {
        None
    }
}

impl ClassifyPreIntegrated for Lut {}

impl ClassifyPreIntegrated for TransferFunction {}

impl ClassifyPreIntegrated for Classifier {
    fn preintegrated(&self) -> Option<&PreIntegrated> {
        self.table.as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classification::{ControlPoint, TransferFunction};

    fn constant(rgb: [f32; 3], alpha: f32) -> TransferFunction {
        TransferFunction::new(vec![ControlPoint {
            s: 0.5,
            rgba: [rgb[0], rgb[1], rgb[2], alpha],
        }])
        .unwrap()
    }

    /// A constant TF integrates in closed form: α = 1 − (1 − α₀)^d and C = rgb·α for every
    /// (s_front, s_back) (1e-5: f32 powers). The fast approximation gets α right too (ln/exp
    /// round trips, 1e-5) but, with no attenuation inside the segment, C = min(τ·d·rgb, α)
    /// with τ = −ln(1 − α₀): brighter than the closed form, and equal to it to first order
    /// as τ·d → 0 (within (τd)²/2·max rgb).
    #[test]
    fn constant_tf_is_the_closed_form() {
        let rgb = Vec3::new(0.2, 0.6, 1.0);
        for method in Integration::ALL {
            for (alpha, d) in [(0.3f32, 1.0f32), (0.05, 2.5), (0.9, 0.4), (0.001, 1.0)] {
                let table = PreIntegrated::new(&constant(rgb.to_array(), alpha), 17, d, method)
                    .unwrap();
                let a = 1.0 - (1.0 - alpha).powf(d);
                let tau_d = -(1.0 - alpha).ln() * d;
                for v in table.entries() {
                    assert!((v.w - a).abs() < 1e-5, "{method:?}: α {} vs {a}", v.w);
                    let c = match method {
                        Integration::Full => rgb * a,
                        Integration::NoSelfAttenuation => (rgb * tau_d).min(Vec3::splat(a)),
                    };
                    assert!((v.truncate() - c).abs().max_element() < 1e-5, "{method:?}");
                    assert!(v.truncate().cmpge(rgb * a - 1e-6).all());
                    let second_order = 0.5 * tau_d * tau_d + 1e-6;
                    assert!((v.truncate() - rgb * a).abs().max_element() <= second_order);
                }
            }
        }
    }

    /// Bad sizes and lengths are refused before anything is allocated.
    #[test]
    fn bad_parameters_are_refused() {
        let tf = constant([1.0; 3], 0.5);
        assert!(PreIntegrated::new(&tf, 1, 1.0, Integration::Full).is_none());
        assert!(PreIntegrated::new(&tf, MAX_SIDE + 1, 1.0, Integration::Full).is_none());
        assert!(PreIntegrated::new(&tf, 8, 0.0, Integration::Full).is_none());
        assert!(PreIntegrated::new(&tf, 8, f32::NAN, Integration::Full).is_none());
    }

    /// Length correction is opacity correction on the diagonal: a segment of length ℓ at
    /// constant s has α = 1 − (1 − α_d)^(ℓ/d) (1e-6: one powf).
    #[test]
    fn segment_length_is_corrected() {
        let tf = constant([1.0, 0.5, 0.25], 0.4);
        let table = PreIntegrated::new(&tf, 9, 1.0, Integration::Full).unwrap();
        let (c, a) = table.segment(0.3, 0.3, 0.25);
        let want = 1.0 - 0.6f32.powf(0.25);
        assert!((a - want).abs() < 1e-6);
        assert!((c - Vec3::new(1.0, 0.5, 0.25) * want).abs().max_element() < 1e-6);
        assert_eq!(table.segment(f32::NAN, 0.3, 1.0), (Vec3::ZERO, 0.0));
    }
}
