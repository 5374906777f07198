//! Lesson 6's laws as property tests (proptest); every tolerance states its reason.

use crate::camera::{AxisView, Camera, Projection, View};
use crate::classification::preset;
use crate::classification::{ControlPoint, TransferFunction};
use crate::integral::Emission;
use crate::lessons::l01_integral::study::{renderer_convergence, renderer_convergence_steps};
use crate::lessons::strategies::*;
use crate::reconstruction::Filter;
use crate::render::{Image, RenderSettings, ScalarColour, render};
use crate::traversal::{Mode, Order};
use crate::volume::ScalarField;
use glam::Vec3;
use proptest::prelude::*;

fn axis_render(field: &ScalarField, settings: &RenderSettings) -> Image {
    let g = field.grid();
    let cam = Camera::voxel_columns(AxisView::PosZ, g.dims(), g.spacing());
    render(field, &preset("ramp").unwrap(), &cam, settings, &|_| {}).0
}

fn orbit_render(field: &ScalarField, settings: &RenderSettings) -> Image {
    let g = field.grid();
    let cam = Camera::fit(
        View::Orbit {
            azimuth: 37.0,
            elevation: 23.0,
        },
        Projection::Perspective,
        g.box_max(),
        g.spacing(),
        9,
        7,
    );
    render(field, &preset("spectrum").unwrap(), &cam, settings, &|_| {}).0
}

fn mode(m: Mode) -> RenderSettings {
    RenderSettings {
        mode: m,
        early_termination: 1.0,
        ..RenderSettings::default()
    }
}

proptest! {
    #![proptest_config(config())]

    /// MIP does not depend on traversal order, bit for bit (max is exact).
    #[test]
    fn mip_ignores_order(field in small_field()) {
        let a = orbit_render(&field, &mode(Mode::Mip));
        let b = orbit_render(&field, &RenderSettings { order: Order::BackToFront, ..mode(Mode::Mip) });
        prop_assert_eq!(a.pixels, b.pixels);
    }

    /// MIP never decreases under nested refinement: halving the step keeps every sample
    /// position (bit for bit: halving is exact in floating point) and adds new ones.
    #[test]
    fn mip_never_decreases_when_refined(field in small_field(), filter in prop::sample::select(vec![Filter::Nearest, Filter::Trilinear])) {
        let at = |step| orbit_render(&field, &RenderSettings { step, filter, ..mode(Mode::Mip) });
        let (coarse, fine, finer) = (at(1.0), at(0.5), at(0.25));
        for i in 0..coarse.pixels.len() {
            prop_assert!(fine.pixels[i].x >= coarse.pixels[i].x && finer.pixels[i].x >= fine.pixels[i].x);
        }
    }

    /// With nearest or trilinear filtering MIP never exceeds the largest node value
    /// (convex combinations; 1e-6 for the lerp's rounding).
    #[test]
    fn mip_is_bounded_by_the_data(field in small_field(), filter in prop::sample::select(vec![Filter::Nearest, Filter::Trilinear]), step in 0.1f32..2.0) {
        let max = field.values().iter().cloned().fold(0.0, f32::max);
        let img = orbit_render(&field, &RenderSettings { step, filter, ..mode(Mode::Mip) });
        prop_assert!(img.pixels.iter().all(|p| p.x <= max + 1e-6));
    }

    /// Seen along z (the smallest spacing) with one pixel per voxel column and a step of 1/m
    /// voxel, MIP equals each column's maximum. Tolerance 1e-5: sample positions k·Δ/m round
    /// by an ulp of z (≈ 1e-7·z), a fraction ≲ 1e-6 of a cell here, times node jumps ≤ 1.
    #[test]
    fn axis_mip_is_the_column_maximum(dims in prop::array::uniform3(2usize..6), m in 1u32..5, values in prop::collection::vec(0.0f32..=1.0, 125), sxy in prop::array::uniform2(1.0f32..40.0), sz in 0.05f32..20.0) {
        // z has the smallest spacing (Δ₀), x and y any larger one that rounds inexactly.
        let spacing = Vec3::new(sxy[0] * sz, sxy[1] * sz, sz);
        let field = ScalarField::from_fn(dims, spacing, |i, j, k| values[i + 5 * (j + 5 * k)]).unwrap();
        let img = axis_render(&field, &RenderSettings { step: 1.0 / m as f32, ..mode(Mode::Mip) });
        for i in 0..dims[0] {
            for j in 0..dims[1] {
                let col = (0..dims[2]).map(|k| field.at(i, j, k)).fold(0.0, f32::max);
                let px = img.get(i as u32, (dims[1] - 1 - j) as u32).x;
                prop_assert!((px - col).abs() < 1e-5, "column ({i},{j}): {px} vs {col}");
            }
        }
    }

    /// MinIP ≤ average ≤ MIP per pixel (1e-6: the average's f32 sums).
    #[test]
    fn minip_average_mip_are_ordered(field in small_field(), step in 0.2f32..2.0) {
        let [lo, mean, hi] = [Mode::Minip, Mode::Average, Mode::Mip].map(|m| orbit_render(&field, &RenderSettings { step, ..mode(m) }));
        for i in 0..lo.pixels.len() {
            prop_assert!(lo.pixels[i].x <= mean.pixels[i].x + 1e-6 && mean.pixels[i].x <= hi.pixels[i].x + 1e-6);
        }
    }

    /// Average and additive are linear in the data: scaling s by c scales the pixel by c
    /// (1e-5: f32 sums of up to a few dozen terms).
    #[test]
    fn average_and_additive_are_linear(field in small_field(), c in 0.0f32..=1.0) {
        let scaled = ScalarField::from_fn(field.grid().dims(), field.grid().spacing(), |i, j, k| c * field.at(i, j, k)).unwrap();
        for m in [Mode::Average, Mode::Additive] {
            let (a, b) = (orbit_render(&field, &mode(m)), orbit_render(&scaled, &mode(m)));
            for i in 0..a.pixels.len() {
                prop_assert!((a.pixels[i] * c - b.pixels[i]).abs().max_element() < 1e-5, "{}", m.name());
            }
        }
    }

    /// Front to back equals back to front without early termination (1e-5: f32 sums).
    #[test]
    fn composite_orders_agree(field in small_field(), i0 in prop::array::uniform3(0.0f32..=1.0)) {
        let background = Vec3::from_array(i0);
        let ftb = orbit_render(&field, &RenderSettings { background, ..mode(Mode::Composite) });
        let btf = orbit_render(&field, &RenderSettings { background, order: Order::BackToFront, ..mode(Mode::Composite) });
        for i in 0..ftb.pixels.len() {
            prop_assert!((ftb.pixels[i] - btf.pixels[i]).abs().max_element() < 1e-5);
        }
    }

    /// Absorption only is I₀·(1 − A), A being composite's accumulated opacity for the same TF
    /// and step: composite's C + (1 − A)·I₀ with I₀ = 1 and with I₀ = 0 differ by 1 − A.
    /// Early termination on in both (it stops both at the same sample). 1e-6: f32 sums.
    #[test]
    fn absorption_is_what_composite_lets_through(field in small_field(), step in 0.2f32..2.0, i0 in prop::array::uniform3(0.0f32..=1.0), a_max in 0.5f32..=1.0) {
        let i0 = Vec3::from_array(i0);
        let settings = |m, background| RenderSettings { step, background, early_termination: a_max, ..mode(m) };
        let white = orbit_render(&field, &settings(Mode::Composite, Vec3::ONE));
        let black = orbit_render(&field, &settings(Mode::Composite, Vec3::ZERO));
        let absorbed = orbit_render(&field, &settings(Mode::Absorption, i0));
        for i in 0..absorbed.pixels.len() {
            let through = white.pixels[i].x - black.pixels[i].x;
            prop_assert!((absorbed.pixels[i] - i0 * through).abs().max_element() < 1e-6, "{} vs {}", absorbed.pixels[i], i0 * through);
        }
    }

    /// A homogeneous slab L long, seen along z, lets through e^(−kL) of I₀, with the
    /// extinction k = −ln(1 − α)/Δ₀ of the TF's α, for any step (opacity correction makes the
    /// product exact); 1e-4 for up to ~900 f32 powers and products.
    #[test]
    fn absorption_of_a_slab_is_exponential(alpha in 0.01f32..0.6, nz in 2usize..30, sz in 0.2f32..3.0, step in 0.1f32..2.0) {
        let field = ScalarField::from_fn([3, 3, nz], Vec3::new(1.0, 1.0, sz), |_, _, _| 0.5).unwrap();
        let g = field.grid();
        let tf = TransferFunction::new(vec![
            ControlPoint { s: 0.0, rgba: [0.3, 0.6, 0.9, alpha] },
            ControlPoint { s: 1.0, rgba: [0.3, 0.6, 0.9, alpha] },
        ]).unwrap();
        let cam = Camera::voxel_columns(AxisView::PosZ, g.dims(), g.spacing());
        let img = render(&field, &tf.lut(1024), &cam, &RenderSettings { step, background: Vec3::ONE, ..mode(Mode::Absorption) }, &|_| {}).0;
        let (length, delta0) = ((nz - 1) as f32 * sz, g.delta0());
        let k = -(1.0 - alpha as f64).ln() / delta0 as f64;
        let expected = (-k * length as f64).exp();
        let px = img.get(1, 1);
        prop_assert!((px - Vec3::splat(expected as f32)).abs().max_element() < 1e-4, "{px} vs {expected}");
    }

    /// The renderer itself converges at its rules' orders: on a slab whose opacity grows
    /// along the view ([`renderer_convergence`], a closed form along every ray), the largest
    /// pixel error halves per halved step for the end-point rules and quarters for the
    /// midpoint (the renderer's emission is the segment form). Each measured order, from
    /// successive errors, within ±0.15 of theory; every error is at least ten times the f32
    /// rounding floor of the ray's sum (its samples × ε), or the ratio would measure rounding.
    #[test]
    fn renderer_converges_at_the_rules_order(a0 in 0.02f64..0.1, a1 in 0.5f64..0.65) {
        for (rule, rows) in renderer_convergence((a0, a1), renderer_convergence_steps) {
            let want = rule.order(Emission::Segment) as f64;
            for pair in rows.windows(2) {
                let (e0, e1, step) = (pair[0].error, pair[1].error, pair[1].step);
                let floor = pair[1].samples as f64 * f32::EPSILON as f64;
                prop_assert!(e1 >= 10.0 * floor, "{} at step {step}: error {e1} vs floor {floor}", rule.name());
                let measured = (e0 / e1).log2();
                prop_assert!((measured - want).abs() <= 0.15, "{} at step {step}: measured order {measured}", rule.name());
            }
        }
    }

    /// Early ray termination at A_max changes the image by at most 1 − A_max per channel for
    /// colours and background in [0,1] (what is left behind is attenuated by 1 − A ≤ 1 − A_max),
    /// plus 1e-6 for f32, and by at most that plus one step in 8 bits.
    #[test]
    fn early_termination_error_is_bounded(field in small_field(), a_max in 0.3f32..1.0, i0 in prop::array::uniform3(0.0f32..=1.0)) {
        let background = Vec3::from_array(i0);
        let full = orbit_render(&field, &RenderSettings { background, ..mode(Mode::Composite) });
        let cut = orbit_render(&field, &RenderSettings { background, early_termination: a_max, ..mode(Mode::Composite) });
        for i in 0..full.pixels.len() {
            prop_assert!((full.pixels[i] - cut.pixels[i]).abs().max_element() <= 1.0 - a_max + 1e-6);
        }
        let (a, b) = (full.to_rgb8(), cut.to_rgb8());
        let bound = (255.0 * (1.0 - a_max)).ceil() as u8 + 1;
        prop_assert!(a.pixels().zip(b.pixels()).all(|(p, q)| (0..3).all(|c| p[c].abs_diff(q[c]) <= bound)));
    }
}

proptest! {
    #![proptest_config(config())]

    /// The viewer's ray probe walks the ray caster's segments: its last sample's
    /// C + (1 − A)·I₀ is `cast_ray`'s colour without early termination (1e-6: the same f32
    /// operations in the same order, so only the final sum's rounding may differ), A never
    /// decreases and stays in [0, 1], and every α_Δ lies in [0, 1].
    #[test]
    fn ray_probe_ends_in_the_pixel(field in small_field(), i0 in prop::array::uniform3(0.0f32..=1.0), step in 0.1f32..2.0, px in 0u32..9, py in 0u32..7) {
        use crate::render::{cast_ray, probe_ray};
        let g = field.grid();
        let cam = Camera::fit(
            View::Orbit { azimuth: 37.0, elevation: 23.0 },
            Projection::Perspective,
            g.box_max(),
            g.spacing(),
            9,
            7,
        );
        let settings = RenderSettings { background: Vec3::from_array(i0), step, ..mode(Mode::Composite) };
        let tf = preset("spectrum").unwrap();
        let ray = cam.ray(px, py);
        let samples = probe_ray(&field, &tf, &ray, &settings, 1.0);
        let pixel = cast_ray(&field, &tf, &ray, &settings, 1.0);
        match samples.last() {
            None => prop_assert_eq!(pixel.colour, settings.background),
            Some(last) => {
                let c = last.colour + (1.0 - last.opacity) * settings.background;
                prop_assert!((c - pixel.colour).abs().max_element() < 1e-6, "{c} vs {}", pixel.colour);
                prop_assert_eq!(samples.len() as u32, pixel.samples);
            }
        }
        let mut a = 0.0;
        for p in &samples {
            prop_assert!(p.opacity >= a && p.opacity <= 1.0 && (0.0..=1.0).contains(&p.alpha));
            a = p.opacity;
        }
    }
}

/// Turning the scalar modes' TF colouring on shows the TF's colour at the result.
#[test]
fn scalar_modes_colour_by_tf_when_asked() {
    let field = ScalarField::from_fn([3, 3, 3], Vec3::ONE, |_, _, _| 0.6).unwrap();
    let tf = preset("spectrum").unwrap();
    let g = field.grid();
    let cam = Camera::voxel_columns(AxisView::PosZ, g.dims(), g.spacing());
    let s = RenderSettings {
        scalar_colour: ScalarColour::Tf,
        ..mode(Mode::Mip)
    };
    let img = render(&field, &tf, &cam, &s, &|_| {}).0;
    assert!(
        (img.get(1, 1) - tf.eval(0.6).truncate())
            .abs()
            .max_element()
            < 1e-6
    );
    let grey = render(&field, &tf, &cam, &mode(Mode::Mip), &|_| {}).0;
    assert!((grey.get(1, 1) - Vec3::splat(0.6)).abs().max_element() < 1e-6);
}
