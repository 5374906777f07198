//! Normal estimation: gradients of the reconstructed field by central, forward or Sobel
//! differences, and the zero-gradient guard (lesson 4; book chapter "Normals"; viewer panel
//! "Normals").
//!
//! The lecture asks what happens when the gradient's magnitude is zero: N = ∇f/‖∇f‖ is 0/0.
//! Here [`normal`] returns `None` below [`ZERO_GRADIENT`], and shading then leaves the
//! sample's colour as classified.

use crate::reconstruction::Filter;
use crate::volume::ScalarField;
use glam::Vec3;

/// Below this gradient magnitude, in s per reference length Δ₀ (so independent of the
/// spacing's units), a sample has no normal. An 8-bit plateau has exactly zero gradient; the
/// smallest non-zero 8-bit step, 1/255 over one voxel (a central difference of 2·10⁻³), is
/// far above it. It is set well above the gradient's own rounding noise: s ∈ [0, 1] is
/// reconstructed to a few f32 ulps (~10⁻⁷), so a gradient near 10⁻⁶ per Δ₀ points wherever
/// rounding sends it — one ulp of sample position turned such a normal by 2° and moved a
/// shaded pixel by 5/255 (found by the render fuzzer). At 10⁻⁴ that noise turns a normal by
/// under 0.1°.
pub const ZERO_GRADIENT: f32 = 1e-4;

/// How the gradient is estimated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Estimator {
    /// (f(x+h) − f(x−h)) / 2h per axis: second order, the lecture's choice.
    Central,
    /// (f(x+h) − f(x)) / h per axis: first order, the cheap contrast.
    Forward,
    /// Central differences smoothed by [1, 2,1]/4 along the two other axes (3×3×3 Sobel):
    /// second order, less sensitive to noise.
    Sobel,
}

impl Estimator {
    /// Every estimator.
    pub const ALL: [Estimator; 3] = [Estimator::Central, Estimator::Forward, Estimator::Sobel];

    /// The `--gradient` name.
    pub fn name(self) -> &'static str {
        match self {
            Estimator::Central => "central",
            Estimator::Forward => "forward",
            Estimator::Sobel => "sobel",
        }
    }

    /// Parses a `--gradient` name.
    pub fn from_name(name: &str) -> Option<Estimator> {
        Estimator::ALL.into_iter().find(|e| e.name() == name)
    }

    /// The expected order of the estimate's error in h on smooth fields.
    pub fn order(self) -> u32 {
        match self {
            Estimator::Forward => 1,
            Estimator::Central | Estimator::Sobel => 2,
        }
    }
}

/// How gradients are taken: the estimator, its step h in voxels along each axis, and the
/// filter that reconstructs the field at the offset points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GradientSettings {
    /// The difference scheme.
    pub estimator: Estimator,
    /// Step in voxels (h along axis a is `h · spacing[a]` in world units), > 0.
    pub h: f32,
    /// The reconstruction filter used at the offset points.
    pub filter: Filter,
}

impl Default for GradientSettings {
    /// Central differences, h = 1 voxel, trilinear.
    fn default() -> GradientSettings {
        GradientSettings {
            estimator: Estimator::Central,
            h: 1.0,
            filter: Filter::Trilinear,
        }
    }
}

// ANCHOR: derivative
/// One axis's difference quotient at voxel position `p` with offsets `lo` ≤ `p` ≤ `hi` (voxel
/// coordinates along `axis`; `world_h` = voxel → world scale of that axis). Where the offsets
/// were clipped at a face the quotient is one-sided, still exact for linear fields.
fn difference(
    field: &ScalarField,
    filter: Filter,
    p: Vec3,
    axis: usize,
    (lo, hi): (f32, f32),
    world_per_voxel: f32,
) -> f32 {
    let mut a = p;
    let mut b = p;
    a[axis] = lo;
    b[axis] = hi;
    let dx = (hi - lo) * world_per_voxel;
    if dx <= 0.0 {
        return 0.0; // a one-node axis has no extent to differentiate along
    }
    (filter.sample(field, b) - filter.sample(field, a)) / dx
}
// ANCHOR_END: derivative

/// The offsets along one axis of `n` nodes: x ± h clipped to the box [0, n−1].
fn offsets(x: f32, h: f32, n: usize, forward: bool) -> (f32, f32) {
    let top = (n - 1) as f32;
    let x = x.clamp(0.0, top);
    if forward {
        // Forward differences; backward at the far face; the whole axis where it is shorter
        // than h (never a sliver span whose quotient would be all rounding).
        if x + h <= top {
            (x, x + h)
        } else if x - h >= 0.0 {
            (x - h, x)
        } else {
            (0.0, top)
        }
    } else {
        ((x - h).max(0.0), (x + h).min(top))
    }
}

// ANCHOR: gradient
/// The gradient ∇s of the reconstructed field at voxel position `p`, in s per world unit
/// (anisotropic spacing respected). Offsets that would leave the box are clipped to it, making
/// the difference one-sided at the faces. Never NaN for finite field values.
pub fn gradient(field: &ScalarField, p: Vec3, settings: &GradientSettings) -> Vec3 {
    let grid = field.grid();
    let dims = grid.dims();
    let spacing = grid.spacing();
    let h = settings.h;
    let mut g = Vec3::ZERO;
    for axis in 0..3 {
        let forward = settings.estimator == Estimator::Forward;
        let range = offsets(p[axis], h, dims[axis], forward);
        g[axis] = match settings.estimator {
            Estimator::Central | Estimator::Forward => {
                difference(field, settings.filter, p, axis, range, spacing[axis])
            }
            Estimator::Sobel => {
                // Smooth the central difference by [1,2,1]/4 along each other axis.
                let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                let mut sum = 0.0;
                for (du, wu) in [(-1.0, 1.0), (0.0, 2.0), (1.0, 1.0)] {
                    for (dv, wv) in [(-1.0, 1.0), (0.0, 2.0), (1.0, 1.0)] {
                        let mut q = p;
                        q[u] = (p[u] + du * h).clamp(0.0, (dims[u] - 1) as f32);
                        q[v] = (p[v] + dv * h).clamp(0.0, (dims[v] - 1) as f32);
                        sum += wu
                            * wv
                            * difference(field, settings.filter, q, axis, range, spacing[axis]);
                    }
                }
                sum / 16.0
            }
        };
    }
    g
}
// ANCHOR_END: gradient

// ANCHOR: central_normal
/// The lesson's estimator in its plain form (lab 4's solution): central differences of
/// `sample` (a reconstructed field in voxel coordinates, unit spacing) at `p` with step `h`,
/// normalised, with the zero-gradient guard — `None` where ‖∇s‖·Δ₀ ≤ [`ZERO_GRADIENT`] or
/// the gradient is not finite. [`gradient`] generalises it (spacing, faces, estimators).
pub fn central_normal(
    sample: &dyn Fn(Vec3) -> f32,
    p: Vec3,
    h: f32,
    delta0: f32,
) -> Option<Vec3> {
    // ANCHOR: lab_normal
    let d = |axis: Vec3| (sample(p + axis * h) - sample(p - axis * h)) / (2.0 * h);
    let g = Vec3::new(d(Vec3::X), d(Vec3::Y), d(Vec3::Z));
    let len = g.length();
    // The zero-gradient guard: no gradient, no normal.
    if !(len.is_finite() && len * delta0 > ZERO_GRADIENT) {
        return None;
    }
    Some(g / len)
    // ANCHOR_END: lab_normal
}
// ANCHOR_END: central_normal

// ANCHOR: normal
/// The unit normal N = ∇s/‖∇s‖, or `None` where ‖∇s‖·Δ₀ is below [`ZERO_GRADIENT`] (or not
/// finite): a zero gradient has no direction.
#[inline]
pub fn normal(g: Vec3, delta0: f32) -> Option<Vec3> {
    normal_length(g, delta0).map(|len| g / len)
}

/// ‖∇s‖ where [`normal`] gives a normal (the guard's test), `None` where it does not: what
/// N·V = (∇s·V)/‖∇s‖ needs without forming N.
#[inline]
pub fn normal_length(g: Vec3, delta0: f32) -> Option<f32> {
    let len = g.length();
    (len.is_finite() && len * delta0 > ZERO_GRADIENT).then_some(len)
}
// ANCHOR_END: normal

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plateaus_have_no_normal() {
        let f = ScalarField::from_fn([4, 4, 4], Vec3::ONE, |_, _, _| 0.5).unwrap();
        for e in Estimator::ALL {
            let s = GradientSettings {
                estimator: e,
                ..GradientSettings::default()
            };
            let g = gradient(&f, Vec3::new(0.0, 1.5, 3.0), &s);
            assert_eq!(g, Vec3::ZERO);
            assert_eq!(normal(g, 1.0), None);
        }
        assert_eq!(normal(Vec3::new(f32::NAN, 0.0, 0.0), 1.0), None);
        assert_eq!(normal(Vec3::new(0.0, 2.0, 0.0), 1.0), Some(Vec3::Y));
    }

    #[test]
    fn one_node_axes_give_zero_not_nan() {
        let f =
            ScalarField::from_fn([3, 1, 2], Vec3::ONE, |i, _, k| (i + k) as f32 / 4.0).unwrap();
        let g = gradient(&f, Vec3::new(1.0, 0.0, 0.5), &GradientSettings::default());
        assert!(g.is_finite() && g.y == 0.0);
    }
}
