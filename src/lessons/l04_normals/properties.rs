//! Lesson 4's laws as property tests (proptest); every tolerance states its reason.

use crate::camera::{Camera, Projection, View};
use crate::classification::preset;
use crate::gradient::{Estimator, GradientSettings, gradient, normal, zero_gradient};
use crate::illumination::{Light, Phong};
use crate::lessons::strategies::*;
use crate::render::{GUARD_WARNING, RenderSettings, Shading, render};
use crate::traversal::Mode;
use crate::volume::ScalarField;
use glam::Vec3;
use proptest::prelude::*;

/// A linear field s = 0.5 + w·(p − box centre) on a random grid (dims ≥ 2), with w scaled so
/// s stays in [0.1, 0.9]; returns the field and its exact gradient w.
fn linear_field() -> impl Strategy<Value = (ScalarField, Vec3)> {
    (
        prop::array::uniform3(2usize..7),
        prop::array::uniform3(0.3f32..3.0),
        prop::array::uniform3(-1.0f32..1.0),
    )
        .prop_map(|(dims, sp, dir)| {
            let spacing = Vec3::from_array(sp);
            let half = (Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32) - Vec3::ONE)
                * spacing
                / 2.0;
            // |w·(p − c)| ≤ Σ|wᵢ|·halfᵢ = 0.4.
            let w = Vec3::from_array(dir) * 0.4
                / (Vec3::from_array(dir).abs() * half).element_sum().max(1e-3);
            let field = ScalarField::from_fn(dims, spacing, |i, j, k| {
                let p = Vec3::new(i as f32, j as f32, k as f32) * spacing;
                0.5 + w.dot(p - half)
            })
            .unwrap();
            (field, w)
        })
}

/// Random volumes on small grids: uniform values, 8-bit-quantized values (plateaus), a
/// constant, and a sprinkle of NaN voxels.
fn any_volume() -> impl Strategy<Value = ScalarField> {
    (prop::array::uniform3(1usize..6), 0u8..4, any::<u64>()).prop_map(|(dims, kind, seed)| {
        let mut state = seed | 1;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        ScalarField::from_fn(dims, Vec3::new(1.0, 0.7, 1.3), |_, _, _| match kind {
            0 => next(),
            1 => (next() * 4.0).floor() / 255.0 + 0.5,
            2 => 0.6,
            _ if next() < 0.2 => f32::NAN,
            _ => next(),
        })
        .unwrap()
    })
}

proptest! {
    #![proptest_config(config())]

    /// Every estimator is exact on linear fields, faces and corners included (one-sided at
    /// the faces). Tolerance: f32 values near 0.5 carry ~1e-7 rounding, divided by the
    /// smallest difference step (≥ 0.3 world units), and by more for Sobel's 9 terms: 2e-5.
    #[test]
    fn gradients_are_exact_on_linear_fields((field, w) in linear_field(), at in prop::array::uniform3(-0.2f32..1.2)) {
        let d = field.grid().dims();
        let top = Vec3::new(d[0] as f32, d[1] as f32, d[2] as f32) - Vec3::ONE;
        // Positions beyond [0,1] clamp onto the faces, so faces are hit often.
        let p = (Vec3::from_array(at) * top).clamp(Vec3::ZERO, top);
        for estimator in Estimator::ALL {
            let g = gradient(&field, p, &GradientSettings { estimator, ..GradientSettings::default() });
            prop_assert!((g - w).abs().max_element() < 2e-5, "{}: {g} vs {w} at {p}", estimator.name());
        }
    }

    /// No NaN or infinity reaches an image for any volume — random, 8-bit plateaus, constant,
    /// NaN voxels — in any mode, shaded, with the guard on or off.
    #[test]
    fn images_are_always_finite(field in any_volume(), guard in any::<bool>(), m in 0usize..6) {
        let g = field.grid();
        let cam = Camera::fit(View::Orbit { azimuth: 30.0, elevation: 20.0 }, Projection::Perspective, g.box_max(), g.spacing(), 6, 5);
        let mode = [Mode::Composite, Mode::Mip, Mode::Minip, Mode::Average, Mode::Additive, Mode::Threshold { iso: 0.55 }][m];
        let settings = RenderSettings {
            mode,
            shading: Some(Shading { phong: Phong::default(), light: Light::Headlight }),
            gradient_guard: guard,
            gradient_opacity: Some(0.1),
            ..RenderSettings::default()
        };
        let img = render(&field, &preset("ramp").unwrap(), &cam, &settings, &|_| {}).0;
        prop_assert!(img.pixels.iter().all(|p| p.is_finite()));
        if guard {
            prop_assert!(img.pixels.iter().all(|p| *p != GUARD_WARNING));
        }
        for p in [Vec3::ZERO, g.box_max(), 0.5 * g.box_max()] {
            let n = normal(gradient(&field, g.voxel_from_world(p), &GradientSettings::default()), zero_gradient(&field));
            prop_assert!(n.is_none_or(|n| n.is_finite() && (n.length() - 1.0).abs() < 1e-5));
        }
    }
}

/// Central differences (and Sobel) converge at O(h²), forward at O(h), as the grid is refined
/// with h = 1 voxel. The measured order over 33 → 65 → 129 must lie within 0.2 of the
/// expected one (the O(h) term of the next order shifts it by ~0.05 at these sizes).
#[test]
fn gradient_estimators_converge_at_their_order() {
    use crate::lessons::l04_normals::study::gradient_rms;
    for e in Estimator::ALL {
        let errs: Vec<f64> = [33, 65, 129]
            .iter()
            .map(|&n| gradient_rms(n, e, 6))
            .collect();
        let order = (errs[1] / errs[2]).ln() / (128.0f64 / 64.0).ln();
        println!("{}: errors {errs:?}, measured order {order:.3}", e.name());
        assert!(
            (order - e.order() as f64).abs() < 0.2,
            "{}: order {order}",
            e.name()
        );
        assert!(errs[0] > errs[1] && errs[1] > errs[2]);
    }
}
