//! Normal estimation: gradients of the reconstructed field by central, forward or Sobel
//! differences, and the zero-gradient guard (lesson 4; book chapter "Normals"; viewer panel
//! "Normals").
//!
//! The lecture asks what happens when the gradient's magnitude is zero: N = ∇f/‖∇f‖ is 0/0.
//! Here [`normal`] returns `None` at or below the field's guard ([`zero_gradient`]), and
//! shading then leaves the sample's colour as classified.

pub mod figures;
pub mod lab;
#[cfg(feature = "viewer")]
pub mod panel;
#[cfg(test)]
mod properties;
pub mod study;

use crate::lesson::{Figure, Lesson, Stage, Toggle};
use crate::reconstruction::Filter;
use crate::volume::ScalarField;
use glam::Vec3;

/// Lesson 4's entry in the registry (`lessons::LESSONS`).
pub const LESSON: Lesson = Lesson {
    number: 4,
    title: "Normal estimation",
    stage: Stage::Normals,
    modules: &["gradient"],
    folder: "l04_normals",
    chapters: &["04-normals.md"],
    program: "lesson04_normals",
    figures: &[
        Figure {
            file: "normals-estimators.png",
            caption: "the s = 0.5 surface of Marschner–Lobb 41³ lit with normals from each estimator",
        },
        Figure {
            file: "normals-guard.png",
            caption: "a quantized sphere, shaded: the zero-gradient guard on, and off with the pixels it saves in magenta",
        },
    ],
    toggles: &[GRADIENT, GRADIENT_STEP, GUARD, HIGHLIGHT],
};

/// The gradient estimator.
pub const GRADIENT: Toggle = Toggle {
    label: "gradient",
    flags: &["--gradient"],
};

/// The difference step h.
pub const GRADIENT_STEP: Toggle = Toggle {
    label: "step h (voxels)",
    flags: &["--gradient-step"],
};

/// The zero-gradient guard.
pub const GUARD: Toggle = Toggle {
    label: "zero-gradient guard (off: magenta where no normal)",
    flags: &["--no-gradient-guard"],
};

/// Marks the pixels the guard saved.
pub const HIGHLIGHT: Toggle = Toggle {
    label: "highlight the pixels the guard saved",
    flags: &["--highlight-guarded"],
};

// ANCHOR: zero_gradient
/// The zero-gradient guard of a float or synthetic field, in s per reference length Δ₀ (so
/// independent of the spacing's units): at or below it a sample has no normal. It sits well
/// above the gradient's own rounding noise: s ∈ [0, 1] is reconstructed to a few f32 ulps
/// (~10⁻⁷), so a gradient near 10⁻⁶ per Δ₀ points wherever rounding sends it — one ulp of
/// sample position turned such a normal by 2° and moved a shaded pixel by 5/255 (found by
/// the render fuzzer). At this guard that noise turns a normal by under 0.1°.
pub const ZERO_GRADIENT: f32 = 1e-4;

/// The lowest guard, in s per Δ₀, whatever the data: twenty times the rounding noise of a
/// reconstructed gradient (~2·10⁻⁷ per Δ₀), so noise never has a normal.
pub const ZERO_GRADIENT_FLOOR: f32 = 4e-6;

/// The zero-gradient guard of `field`, in s per world unit: [`normal`] gives no normal to a
/// gradient at or below it.
///
/// Integer data store values one step q = [`ScalarField::step`] apart, and one step across a
/// central difference along the widest spacing h_max is the faintest real gradient, q/(2h_max).
/// The guard is half of that, so such a step always has a normal, but never more than
/// [`ZERO_GRADIENT`] per Δ₀ (which 8-bit data on a unit grid meet: their step's half is ten
/// times larger) nor less than [`ZERO_GRADIENT_FLOOR`] per Δ₀ (which only steps finer than
/// f32 resolves reach). Float and synthetic fields, whose step is f32's own, take
/// [`ZERO_GRADIENT`] per Δ₀.
pub fn zero_gradient(field: &ScalarField) -> f32 {
    let grid = field.grid();
    let widest = (0..3)
        .filter(|&a| grid.dims()[a] > 1)
        .map(|a| grid.spacing()[a])
        .reduce(f32::max)
        .unwrap_or(grid.delta0());
    guard(widest, grid.delta0(), field.step())
}

/// The guard of [`zero_gradient`] in s per world unit, for data whose widest spacing is
/// `widest`, reference length `delta0` and stored-value step `step` (`None` for floats).
fn guard(widest: f32, delta0: f32, step: Option<f32>) -> f32 {
    let per_delta0 = match step {
        Some(q) => {
            (0.5 * q / (2.0 * widest) * delta0).clamp(ZERO_GRADIENT_FLOOR, ZERO_GRADIENT)
        }
        None => ZERO_GRADIENT,
    };
    per_delta0 / delta0
}
// ANCHOR_END: zero_gradient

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

/// What lab 4's stage knows of the grid it differentiates: the spacing (world units per
/// voxel along x, y, z), the reference length Δ₀ and the step between stored values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridSpacing {
    /// World units per voxel along each axis.
    pub spacing: Vec3,
    /// The reference length Δ₀ (world units) that the guard is measured per.
    pub delta0: f32,
    /// The step q between neighbouring stored values, in s, for integer data; `None` for
    /// float and synthetic data.
    pub step: Option<f32>,
}

impl GridSpacing {
    /// The grid of `field`.
    pub fn of(field: &ScalarField) -> GridSpacing {
        let grid = field.grid();
        GridSpacing {
            spacing: grid.spacing(),
            delta0: grid.delta0(),
            step: field.step(),
        }
    }

    /// The zero-gradient guard of this grid, in s per world unit: the rule of
    /// [`zero_gradient`] with the widest of the three spacings. Not public: lab 4 asks the
    /// student to derive it.
    pub(crate) fn guard(&self) -> f32 {
        guard(self.spacing.max_element(), self.delta0, self.step)
    }
}

// ANCHOR: central_normal
/// The lesson's estimator in its plain form (lab 4's solution): central differences of
/// `sample` (the reconstructed field, in voxel coordinates) at voxel position `p` with a step
/// of `h` voxels, divided by each axis's world length so that ∇s is in s per world unit,
/// normalised, with the grid's zero-gradient guard (the rule of [`zero_gradient`]): `None` where
/// ‖∇s‖ is at or below it or not finite. [`gradient`] generalises it (faces, estimators,
/// filters).
pub fn central_normal(
    sample: &dyn Fn(Vec3) -> f32,
    p: Vec3,
    h: f32,
    grid: &GridSpacing,
) -> Option<Vec3> {
    // ANCHOR: lab_normal
    // ∂s/∂xₐ ≈ (s(p + h·eₐ) − s(p − h·eₐ)) / 2h, over the axis's world length.
    let d = |a: usize| {
        let mut e = Vec3::ZERO;
        e[a] = h;
        (sample(p + e) - sample(p - e)) / (2.0 * h * grid.spacing[a])
    };
    let g = Vec3::new(d(0), d(1), d(2));
    let len = g.length();
    // The guard in s per Δ₀: ZERO_GRADIENT for float data; for integer data half of one
    // stored step across a central difference along the widest spacing, kept within
    // [ZERO_GRADIENT_FLOOR, ZERO_GRADIENT]. The rule of `guard`, written out because this
    // body is what a solved lab copies; the lab's checks hold it to `GridSpacing::guard`.
    let per_delta0 = match grid.step {
        Some(q) => (0.5 * q / (2.0 * grid.spacing.max_element()) * grid.delta0)
            .clamp(ZERO_GRADIENT_FLOOR, ZERO_GRADIENT),
        None => ZERO_GRADIENT,
    };
    // No gradient, no normal (and a NaN gradient, whose comparisons are all false, is none).
    if !(len.is_finite() && len * grid.delta0 > per_delta0) {
        return None;
    }
    Some(g / len)
    // ANCHOR_END: lab_normal
}
// ANCHOR_END: central_normal

// ANCHOR: normal
/// The unit normal N = ∇s/‖∇s‖, or `None` where ‖∇s‖ is at or below `guard` (the field's
/// [`zero_gradient`], s per world unit) or not finite: a zero gradient has no direction.
#[inline]
pub fn normal(g: Vec3, guard: f32) -> Option<Vec3> {
    normal_length(g, guard).map(|len| g / len)
}
// ANCHOR_END: normal

/// ‖∇s‖ where [`normal`] gives a normal (the guard's test), `None` where it does not: what
/// N·V = (∇s·V)/‖∇s‖ needs without forming N.
#[inline]
pub fn normal_length(g: Vec3, guard: f32) -> Option<f32> {
    let len = g.length();
    (len.is_finite() && len > guard).then_some(len)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lab's grid description gives the field's own guard on 3-D grids (every axis has
    /// more than one node, so the widest spacing is the same), for float, 8-bit and 16-bit
    /// data on anisotropic spacings.
    #[test]
    fn the_grid_spacing_guard_is_the_fields() {
        let base = ScalarField::from_fn([3, 4, 5], Vec3::new(0.7, 1.0, 2.5), |i, j, k| {
            (i + j + k) as f32 / 9.0
        })
        .unwrap();
        for f in [
            base.clone(),
            base.quantized(8).unwrap(),
            base.quantized(16).unwrap(),
        ] {
            assert_eq!(GridSpacing::of(&f).guard(), zero_gradient(&f));
        }
    }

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
            assert_eq!(normal(g, zero_gradient(&f)), None);
        }
        assert_eq!(normal(Vec3::new(f32::NAN, 0.0, 0.0), ZERO_GRADIENT), None);
        assert_eq!(
            normal(Vec3::new(0.0, 2.0, 0.0), ZERO_GRADIENT),
            Some(Vec3::Y)
        );
    }

    /// On integer data one stored step across a central difference has a normal, along the
    /// widest spacing too, and rounding noise has none. The volume is VTK's CT head's kind:
    /// uint16 over 0–3926, spacing 3.2 × 3.2 × 1.5, where one step across x is 6·10⁻⁵ per Δ₀
    /// (below a fixed guard of 10⁻⁴ per Δ₀, which took such gradients for zero).
    #[test]
    fn integer_data_keep_a_one_step_gradient() {
        use crate::volume::{Volume, VoxelType};
        let (dims, spacing) = ([6, 6, 6], Vec3::new(3.2, 3.2, 1.5));
        let values = (0..216)
            .map(|n| 1000.0 + (n % 6 >= 3) as u8 as f32)
            .collect();
        let volume = Volume::new(dims, spacing, values, VoxelType::U16).unwrap();
        let field = volume.normalized(Some((0.0, 3926.0))).unwrap();
        let guard = zero_gradient(&field);
        // The step between x = 2 and 3: the central difference at x = 2 spans it.
        let g = gradient(
            &field,
            Vec3::new(2.0, 2.0, 2.0),
            &GradientSettings::default(),
        );
        let one_step = 1.0 / 3926.0 / (2.0 * 3.2);
        assert!(
            (g.x - one_step).abs() < 1e-3 * one_step && g.y == 0.0,
            "{g}"
        );
        assert_eq!(normal(g, guard), Some(Vec3::X));
        assert!(
            g.length() * field.grid().delta0() < ZERO_GRADIENT,
            "the old guard's case"
        );
        // Inside the plateau, and f32 noise: 8 ulps of s near 1 across the narrowest spacing.
        let g = gradient(
            &field,
            Vec3::new(0.5, 2.0, 2.0),
            &GradientSettings::default(),
        );
        assert_eq!(normal(g, guard), None, "{g}");
        let noise = 8.0 * f32::EPSILON / (2.0 * 1.5);
        assert_eq!(normal(Vec3::new(0.0, 0.0, noise), guard), None);
        assert!(guard > 10.0 * noise && guard < 0.6 * one_step, "{guard}");
        // 8-bit data on a unit grid keep the float guard; quantizing sets a step.
        let byte = Volume::new(dims, Vec3::ONE, vec![7.0; 216], VoxelType::U8).unwrap();
        let byte = byte.normalized(Some((0.0, 255.0))).unwrap();
        assert_eq!(zero_gradient(&byte), ZERO_GRADIENT);
        assert_eq!(field.quantized(4).unwrap().step(), Some(1.0 / 15.0));
    }

    /// On float data the guard is [`ZERO_GRADIENT`] per Δ₀, on both sides: a ramp whose
    /// gradient is twice it has a normal, one at half has none, and neither has a field whose
    /// nodes differ by two f32 ulps (rounding noise).
    #[test]
    fn float_data_guard_on_both_sides() {
        let spacing = Vec3::new(2.0, 0.5, 1.0); // Δ₀ = 0.5
        let ramp = |per_delta0: f32| {
            ScalarField::from_fn([5, 5, 5], spacing, move |i, _, _| {
                0.5 + per_delta0 / 0.5 * 2.0 * i as f32
            })
            .unwrap()
        };
        let at = Vec3::new(2.0, 2.0, 2.0);
        for (per_delta0, has) in [(2.0 * ZERO_GRADIENT, true), (0.5 * ZERO_GRADIENT, false)] {
            let f = ramp(per_delta0);
            let g = gradient(&f, at, &GradientSettings::default());
            assert_eq!(
                normal(g, zero_gradient(&f)).is_some(),
                has,
                "{per_delta0}: {g}"
            );
        }
        let ulp = ScalarField::from_fn([5, 5, 5], spacing, |i, _, _| {
            if i < 2 { 0.75 } else { 0.75 + f32::EPSILON }
        })
        .unwrap();
        let g = gradient(&ulp, at, &GradientSettings::default());
        assert!(g.x > 0.0);
        assert_eq!(normal(g, zero_gradient(&ulp)), None, "{g}");
    }

    #[test]
    fn one_node_axes_give_zero_not_nan() {
        let f =
            ScalarField::from_fn([3, 1, 2], Vec3::ONE, |i, _, k| (i + k) as f32 / 4.0).unwrap();
        let g = gradient(&f, Vec3::new(1.0, 0.0, 0.5), &GradientSettings::default());
        assert!(g.is_finite() && g.y == 0.0);
    }
}
