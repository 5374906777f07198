//! Lesson 1's studies: the piecewise-constant media its convergence study averages over, and
//! the renderer's own order of convergence on a slab with a closed form.

use crate::camera::Camera;
use crate::classification::{self, TransferFunction};
use crate::integral::{self, ConvergenceStudy, PiecewiseConstant, Rule};
use crate::render::{RenderSettings, render};
use crate::volume::ScalarField;
use glam::Vec3;

/// Lesson 1 through the renderer: the largest pixel error of [`render`] (f32 image, early
/// termination off) against the closed form, on an 8-voxel slab seen along z whose s rises
/// linearly with z through a white TF whose α rises linearly with s from `alpha.0` to
/// `alpha.1`, over a black background. Along a ray k(z) = −ln(1 − α(z)) per Δ₀ and q = k,
/// so I = 1 − e^(−τ) with τ = ∫k dz in closed form; the renderer's composite is
/// 1 − e^(−Σkᵢ·Δ), a Riemann sum of τ at the rule's samples. Returns, for each rule, its
/// [`StepError`] at the four `steps(rule)`, each half the last.
pub fn renderer_convergence(
    alpha: (f64, f64),
    steps: impl Fn(Rule) -> [f32; 4],
) -> Vec<(Rule, Vec<StepError>)> {
    let length = 8usize;
    let field = ScalarField::from_fn([3, 3, length + 1], Vec3::ONE, |_, _, k| {
        k as f32 / length as f32
    })
    .expect("a valid grid");
    let (a0, a1) = alpha;
    let tf = TransferFunction::new(vec![
        classification::ControlPoint {
            s: 0.0,
            rgba: [1.0, 1.0, 1.0, a0 as f32],
        },
        classification::ControlPoint {
            s: 1.0,
            rgba: [1.0, 1.0, 1.0, a1 as f32],
        },
    ])
    .expect("valid points")
    .lut(1024);
    // τ = L/(a1 − a0)·[F(α)] from a0 to a1, F(α) = (1 − α)·ln(1 − α) − (1 − α), F' = −ln(1 − α).
    let f = |a: f64| (1.0 - a) * (1.0 - a).ln() - (1.0 - a);
    let tau = length as f64 / (a1 - a0) * (f(a1) - f(a0));
    let exact = 1.0 - (-tau).exp();
    let cam =
        Camera::voxel_columns(crate::camera::AxisView::PosZ, [3, 3, length + 1], Vec3::ONE);
    Rule::ALL
        .into_iter()
        .map(|rule| {
            let rows = steps(rule)
                .into_iter()
                .map(|step| {
                    let settings = RenderSettings {
                        step,
                        rule,
                        early_termination: 1.0,
                        ..RenderSettings::default()
                    };
                    let img = render(&field, &tf, &cam, &settings, &|_| {}).0;
                    let error = img
                        .pixels
                        .iter()
                        .map(|p| (p.x as f64 - exact).abs())
                        .fold(0.0, f64::max);
                    StepError {
                        step,
                        error,
                        samples: (length as f32 / step).ceil() as u32,
                    }
                })
                .collect();
            (rule, rows)
        })
        .collect()
}

/// One render of [`renderer_convergence`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepError {
    /// The step, in Δ₀.
    pub step: f32,
    /// The largest pixel error against the closed form.
    pub error: f64,
    /// Samples along each ray.
    pub samples: u32,
}

/// The steps [`renderer_convergence`] takes per rule: the end-point rules' first-order error
/// is large, so they start finer (½ Δ₀) than the midpoint (4 Δ₀); each error stays at least
/// ten times the f32 rounding of the samples' sum and clear of the pre-asymptotic regime.
pub fn renderer_convergence_steps(rule: Rule) -> [f32; 4] {
    let first = if rule == Rule::Midpoint { 4.0 } else { 0.5 };
    [first, first / 2.0, first / 4.0, first / 8.0]
}

/// The piecewise-constant media lesson 1 averages over: three pieces (k 0.5, 3, 1; q 0.2,
/// 1, 0.4) over a ray of length 2, their two inner breaks near 0.23 and 1.3 each moved by
/// up to ±0.1, 512 times, by two independent low-discrepancy sequences (the golden ratio's
/// and √2's), so that each break falls everywhere within a segment independently of the
/// other: moved together, the two breaks' errors would cancel in a pattern that changes
/// with n.
pub fn lesson_piecewise_media() -> Vec<PiecewiseConstant> {
    let golden = 0.5 * (5f64.sqrt() - 1.0);
    let root2 = 2f64.sqrt();
    (0..512)
        .map(|j| {
            let shift = |step: f64| 0.2 * ((j as f64 * step).fract() - 0.5);
            PiecewiseConstant::new(
                vec![0.0, 0.7 / 3.0 + shift(golden), 1.3 + shift(root2), 2.0],
                vec![0.5, 3.0, 1.0],
                vec![0.2, 1.0, 0.4],
            )
            .expect("valid pieces")
        })
        .collect()
}

/// Lesson 1's convergence study on [`lesson_piecewise_media`], errors averaged over them.
pub fn piecewise_study(i0: f64) -> ConvergenceStudy {
    let media = lesson_piecewise_media();
    let refs: Vec<&dyn integral::Medium> =
        media.iter().map(|m| m as &dyn integral::Medium).collect();
    ConvergenceStudy::run_over(&refs, i0, 4, 11)
}
