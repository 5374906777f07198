//! The GPU texture slicers against the CPU renderer sampling the same planes, on whatever
//! adapter is present (Mesa's lavapipe in CI). Without an adapter the tests say why and skip,
//! unless DVRLAB_REQUIRE_GPU=1 (set by .ci/run), which makes a missing adapter a failure.
#![cfg(feature = "gpu")]

use dvrlab::camera::{Camera, DEFAULT_VIEW, Projection, View};
use dvrlab::classification::{DEFAULT_PRESET, preset};
use dvrlab::gpu::{Gpu, SliceSettings, render_slices};
use dvrlab::reconstruction::Filter;
use dvrlab::render::{Classification, Image, RenderSettings, render};
use dvrlab::slicing::{SlicePlanes, Slicing};
use dvrlab::synthetic::marschner_lobb_field;
use dvrlab::traversal::Order;
use dvrlab::volume::ScalarField;
use glam::Vec3;
use std::path::Path;

mod support;

fn gpu() -> Option<Gpu> {
    support::gpu()
}

fn ml() -> ScalarField {
    marschner_lobb_field(41)
}

fn camera(field: &ScalarField, projection: Projection) -> Camera {
    let g = field.grid();
    Camera::fit(DEFAULT_VIEW, projection, g.box_max(), g.spacing(), 96, 96)
}

/// The CPU renderer sampling exactly the slicer's planes.
fn cpu_planes(field: &ScalarField, cam: &Camera, s: &SliceSettings) -> Image {
    let g = field.grid();
    let settings = RenderSettings {
        filter: s.filter,
        classification: s.classification,
        order: s.order,
        background: s.background,
        early_termination: 1.0,
        planes: Some(SlicePlanes::new(
            s.slicing,
            cam,
            g.box_max(),
            g.dims(),
            s.slices,
        )),
        ..RenderSettings::default()
    };
    render(
        field,
        &preset(DEFAULT_PRESET).unwrap().lut(1024),
        cam,
        &settings,
        &|_| {},
    )
    .0
}

fn gpu_image(gpu: &Gpu, field: &ScalarField, cam: &Camera, s: &SliceSettings) -> Image {
    render_slices(
        gpu,
        field,
        &preset(DEFAULT_PRESET).unwrap().lut(1024),
        cam,
        s,
    )
    .unwrap()
    .0
}

/// Mean and 99th-percentile absolute per-channel difference (in units of 1/255).
fn error_stats(a: &Image, b: &Image) -> (f32, f32) {
    let d = a.difference_stats(b).expect("images of one size");
    (d.mean, d.p99)
}

/// Holds `actual` to `reference` within a mean of `mean_max` and a p99 of `p99_max` per
/// channel (in 1/255), printing both, and saves the images where it fails
/// ([`save_mismatch`]); a reference with 300 pixels above 0.2 or fewer proves nothing.
fn assert_parity(
    name: &str,
    actual: &Image,
    reference: &Image,
    (mean_max, p99_max): (f32, f32),
) {
    let (mean, p99) = error_stats(actual, reference);
    println!("{name}: mean {mean:.4}/255, p99 {p99:.3}/255");
    if mean > mean_max || p99 > p99_max {
        save_mismatch(name, actual, reference);
        panic!("{name}: mean {mean}/255, p99 {p99}/255");
    }
    let lit = reference
        .pixels
        .iter()
        .filter(|p| p.max_element() > 0.2)
        .count();
    assert!(
        lit > 300,
        "{name}: a blank image proves nothing ({lit} lit pixels)"
    );
}

/// On mismatch, writes NAME-actual.png, NAME-reference.png and NAME-difference.png
/// (×16) under target/gpu-parity/.
fn save_mismatch(name: &str, actual: &Image, reference: &Image) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/gpu-parity");
    std::fs::create_dir_all(&dir).unwrap();
    actual
        .save_png(&dir.join(format!("{name}-actual.png")))
        .unwrap();
    reference
        .save_png(&dir.join(format!("{name}-reference.png")))
        .unwrap();
    let diff = Image {
        width: actual.width,
        height: actual.height,
        pixels: actual
            .pixels
            .iter()
            .zip(&reference.pixels)
            .map(|(a, b)| (*a - *b).abs() * 16.0)
            .collect(),
    };
    diff.save_png(&dir.join(format!("{name}-difference.png")))
        .unwrap();
}

fn settings(slicing: Slicing, slices: u32) -> SliceSettings {
    SliceSettings {
        slicing,
        slices,
        filter: Filter::Trilinear,
        classification: Classification::Post,
        order: Order::FrontToBack,
        background: Vec3::new(0.1, 0.1, 0.2),
        target: dvrlab::gpu::Target::Float,
        clip: dvrlab::clipping::Clip::default(),
        shading: None,
        gradient: Default::default(),
        shadows: false,
    }
}

/// GPU 3-D slicing matches the CPU renderer on the same planes. Tolerances, per channel in
/// 1/255: mean ≤ 0.25 — both sides compute the same trilinear taps, LUT lerp and
/// 1 − (1 − α)^(Δ/Δ₀) in f32, and differ by the GPU's pow (exp2·log2, a few ulps) and by
/// the blender's rounding in the float target; p99 ≤ 1.5 — where a slice polygon's edge
/// (its cut with a box face) passes within rounding of a pixel centre, the rasterizer's
/// top-left rule keeps or drops the fragment while the CPU's crossing test may decide the
/// other way: such pixels are few (well under 1 %) but can differ by tens of 1/255.
/// Measured on lavapipe: mean ≈ 0.002/255, p99 = 0.
#[test]
fn slicing_3d_matches_cpu_planes() {
    let Some(gpu) = gpu() else { return };
    let field = ml();
    for (projection, classification, filter) in [
        (
            Projection::Orthographic,
            Classification::Post,
            Filter::Trilinear,
        ),
        (
            Projection::Perspective,
            Classification::Post,
            Filter::Trilinear,
        ),
        (
            Projection::Orthographic,
            Classification::Pre,
            Filter::Trilinear,
        ),
        (
            Projection::Orthographic,
            Classification::Post,
            Filter::Nearest,
        ),
    ] {
        let cam = camera(&field, projection);
        let s = SliceSettings {
            classification,
            filter,
            ..settings(Slicing::ViewAligned, 90)
        };
        let (g, c) = (
            gpu_image(&gpu, &field, &cam, &s),
            cpu_planes(&field, &cam, &s),
        );
        assert_parity(
            &format!("3d-{projection:?}-{classification:?}-{}", filter.name()),
            &g,
            &c,
            (0.25, 1.5),
        );
    }
}

/// GPU 2-D slicing (axis-aligned stack, bilinear in the slice) matches the CPU on the same
/// planes, with the tolerances of the 3-D test for the same reasons.
#[test]
fn slicing_2d_matches_cpu_planes() {
    let Some(gpu) = gpu() else { return };
    let field = ml();
    // 41 planes on the 41 data slices, and 60 or 81 planes (several on one slice).
    for (projection, slices) in [
        (Projection::Orthographic, 41),
        (Projection::Perspective, 41),
        (Projection::Perspective, 60),
        (Projection::Orthographic, 81),
    ] {
        let cam = camera(&field, projection);
        let s = settings(Slicing::AxisAligned, slices);
        let (g, c) = (
            gpu_image(&gpu, &field, &cam, &s),
            cpu_planes(&field, &cam, &s),
        );
        assert_parity(&format!("2d-{projection:?}-{slices}"), &g, &c, (0.25, 1.5));
    }
}

/// Axis views at one pixel per node put the outer pixel centres exactly on the box's faces:
/// the slicer's grown proxy polygons cover them as the CPU's grazing rays do (same
/// tolerances as above; measured max 1/255).
#[test]
fn faces_are_covered_in_voxel_views() {
    let Some(gpu) = gpu() else { return };
    let field = ml();
    let g = field.grid();
    for axis in [
        dvrlab::camera::AxisView::PosX,
        dvrlab::camera::AxisView::NegY,
        dvrlab::camera::AxisView::PosZ,
    ] {
        let cam = Camera::voxel_columns(axis, g.dims(), g.spacing());
        for slicing in [Slicing::ViewAligned, Slicing::AxisAligned] {
            let s = settings(slicing, 41);
            let (gi, c) = (
                gpu_image(&gpu, &field, &cam, &s),
                cpu_planes(&field, &cam, &s),
            );
            let worst = gi.max_difference(&c).unwrap();
            assert!(
                worst * 255.0 <= 1.5,
                "{} {slicing:?}: {}/255",
                axis.name(),
                worst * 255.0
            );
        }
    }
}

/// Front-to-back and back-to-front blending agree within the float target's precision
/// (Rgba32Float: sums of ≤ 100 terms, 1e-4; Rgba16Float: 11-bit mantissa, 4e-3).
#[test]
fn blending_orders_agree() {
    let Some(gpu) = gpu() else { return };
    let field = ml();
    let cam = camera(&field, Projection::Perspective);
    let ftb = gpu_image(&gpu, &field, &cam, &settings(Slicing::ViewAligned, 80));
    let btf = gpu_image(
        &gpu,
        &field,
        &cam,
        &SliceSettings {
            order: Order::BackToFront,
            ..settings(Slicing::ViewAligned, 80)
        },
    );
    let tol = if gpu.target_format == wgpu::TextureFormat::Rgba32Float {
        1e-4
    } else {
        4e-3
    };
    let worst = ftb.max_difference(&btf).unwrap();
    assert!(worst < tol, "{worst} ≥ {tol}");
}

/// More slices converge toward the CPU ray caster's fine-step reference: the mean error falls
/// as the slice count grows 16 → 64 → 256.
#[test]
fn more_slices_converge() {
    let Some(gpu) = gpu() else { return };
    let field = ml();
    let cam = camera(&field, Projection::Orthographic);
    let reference = render(
        &field,
        &preset(DEFAULT_PRESET).unwrap().lut(1024),
        &cam,
        &RenderSettings {
            step: 0.05,
            early_termination: 1.0,
            background: Vec3::new(0.1, 0.1, 0.2),
            ..RenderSettings::default()
        },
        &|_| {},
    )
    .0;
    let errors: Vec<f32> = [16, 64, 256]
        .iter()
        .map(|&n| {
            error_stats(
                &gpu_image(&gpu, &field, &cam, &settings(Slicing::ViewAligned, n)),
                &reference,
            )
            .0
        })
        .collect();
    println!("mean error against the reference: {errors:?} (1/255)");
    assert!(errors[0] > errors[1] && errors[1] > errors[2], "{errors:?}");
}

/// A volume beyond the device's 3-D texture limit is refused with both sizes named, before
/// anything is allocated on the device.
#[test]
fn oversized_volumes_are_refused() {
    let Some(gpu) = gpu() else { return };
    let limit = gpu.device.limits().max_texture_dimension_3d as usize;
    // A 1-voxel-thick slab one texel wider than the limit: small in memory.
    let field = ScalarField::from_fn([limit + 1, 1, 2], Vec3::ONE, |_, _, _| 0.5).unwrap();
    let cam = Camera::fit(
        View::Orbit {
            azimuth: 0.0,
            elevation: 0.0,
        },
        Projection::Orthographic,
        field.grid().box_max(),
        Vec3::ONE,
        8,
        8,
    );
    let err = render_slices(
        &gpu,
        &field,
        &preset(DEFAULT_PRESET).unwrap().lut(64),
        &cam,
        &settings(Slicing::ViewAligned, 4),
    )
    .unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains(&(limit + 1).to_string()) && msg.contains(&limit.to_string()),
        "{msg}"
    );
}

/// The 8-bit target quantizes every blend to 1/255: its image strays from the float target's
/// by far more than float rounding (mean > 0.5/255 with 120 faint slices: each blend rounds
/// by up to ½/255, and 120 of them drift), yet stays the same picture: mean < 24/255, a
/// tenth of the range, where a blank or garbled target would be off by about 100/255
/// (the image's own mean level).
#[test]
fn eight_bit_target_quantizes() {
    let Some(gpu) = gpu() else { return };
    let field = ml();
    let cam = camera(&field, Projection::Orthographic);
    let float = gpu_image(&gpu, &field, &cam, &settings(Slicing::ViewAligned, 120));
    let s8 = SliceSettings {
        target: dvrlab::gpu::Target::Unorm8,
        ..settings(Slicing::ViewAligned, 120)
    };
    let eight = gpu_image(&gpu, &field, &cam, &s8);
    let (mean, _) = error_stats(&eight, &float);
    println!("8-bit vs float target: mean {mean:.2}/255");
    assert!(mean > 0.5 && mean < 24.0, "{mean}");
}

/// Pre-integrated classification on the GPU's 3-D slicer matches the CPU's plane sampling
/// with the same table (the peak TF, 128 slices, orthographic and perspective — whose
/// varying segment length is corrected alike on both). Tolerances as for
/// `slicing_3d_matches_cpu_planes`, with the same reasons: the same table taps and length
/// correction in f32 on both sides.
#[test]
fn preintegrated_slicing_matches_cpu_planes() {
    use dvrlab::gpu::SliceRenderer;
    use dvrlab::preintegration::Classifier;
    let Some(gpu) = gpu() else { return };
    let field = ml();
    let g = field.grid();
    for projection in [Projection::Orthographic, Projection::Perspective] {
        let cam = camera(&field, projection);
        let s = SliceSettings {
            classification: Classification::PreIntegrated,
            background: Vec3::ZERO,
            ..settings(Slicing::ViewAligned, 128)
        };
        let planes = SlicePlanes::new(s.slicing, &cam, g.box_max(), g.dims(), s.slices);
        let tf = Classifier::preintegrated(
            preset("peak").unwrap().lut(1024),
            256,
            planes.spacing / g.delta0(),
        )
        .unwrap();
        let gpu_img = SliceRenderer::preintegrated(&gpu, &field, tf.table.as_ref().unwrap())
            .unwrap()
            .render(&cam, &s)
            .unwrap()
            .0;
        let cpu = RenderSettings {
            classification: Classification::PreIntegrated,
            early_termination: 1.0,
            planes: Some(planes),
            ..RenderSettings::default()
        };
        let cpu_img = render(&field, &tf, &cam, &cpu, &|_| {}).0;
        let (mean, p99) = error_stats(&gpu_img, &cpu_img);
        let name = format!("preintegrated-{projection:?}");
        println!(
            "{name}: mean {mean:.3}/255, p99 {p99:.3}/255 on {}",
            gpu.info
        );
        if mean > 0.25 || p99 > 1.5 {
            save_mismatch(&name, &gpu_img, &cpu_img);
            panic!("{name}: mean {mean}/255, p99 {p99}/255");
        }
        let lit = cpu_img
            .pixels
            .iter()
            .filter(|p| p.max_element() > 0.2)
            .count();
        assert!(lit > 300, "a blank image proves nothing ({lit} lit pixels)");
    }
    // The 2-D slicer refuses pre-integration with a reason.
    let tf = Classifier::preintegrated(preset("peak").unwrap().lut(64), 16, 1.0).unwrap();
    let r = SliceRenderer::preintegrated(&gpu, &field, tf.table.as_ref().unwrap()).unwrap();
    let s = SliceSettings {
        classification: Classification::PreIntegrated,
        ..settings(Slicing::AxisAligned, 41)
    };
    let err = r
        .render(&camera(&field, Projection::Orthographic), &s)
        .unwrap_err();
    assert!(err.to_string().contains("2-D slicer"), "{err}");
}

/// A lost device is an error, never a panic: once the device is destroyed (as a driver reset
/// would), drawing with a slicer made before and making a new one both answer
/// `GpuError::Lost`, and a new `Gpu` works again.
#[test]
fn a_lost_device_is_an_error() {
    use dvrlab::gpu::{GpuError, SliceRenderer};
    let Some(gpu) = gpu() else { return };
    let field = ml();
    let lut = preset(DEFAULT_PRESET).unwrap().lut(256);
    let cam = camera(&field, Projection::Perspective);
    let s = settings(Slicing::ViewAligned, 32);
    let slicer = SliceRenderer::new(&gpu, &field, &lut, Classification::Post).unwrap();
    let before = slicer.render(&cam, &s).unwrap().0;
    assert!(gpu.lost().is_none());
    gpu.lose_device();
    assert!(
        matches!(slicer.render(&cam, &s), Err(GpuError::Lost(_))),
        "drawing on a destroyed device"
    );
    assert!(matches!(
        SliceRenderer::new(&gpu, &field, &lut, Classification::Post),
        Err(GpuError::Lost(_))
    ));
    let again = Gpu::new().unwrap();
    let after = SliceRenderer::new(&again, &field, &lut, Classification::Post)
        .unwrap()
        .render(&cam, &s)
        .unwrap()
        .0;
    let (mean, p99) = error_stats(&before, &after);
    assert!(
        p99 <= 1.0 && before.pixels.iter().any(|p| p.x > 0.2),
        "a new device draws the same image: mean {mean}, p99 {p99} (1/255)"
    );
}

/// The GPU slicers count the slab they cross, as the CPU's planes do: a homogeneous slab of
/// 41 nodes seen along z, white at α = 0.05 per Δ₀ over black, shows 1 − e^(−kL) within
/// 10⁻³ on the 2-D stack (its end planes at half weight; whole ones give +2.5 % of optical
/// depth, 1.6·10⁻² here) and on 3-D slices. 10⁻³: the GPU's pow and the blender in float.
#[test]
fn gpu_slicers_cross_a_slab_as_deep_as_it_is() {
    let Some(gpu) = gpu() else { return };
    let nz = 41;
    let field = ScalarField::from_fn([3, 3, nz], Vec3::ONE, |_, _, _| 0.5).unwrap();
    let alpha = 0.05f32;
    let white = |s| dvrlab::classification::ControlPoint {
        s,
        rgba: [1.0, 1.0, 1.0, alpha],
    };
    let lut = dvrlab::classification::TransferFunction::new(vec![white(0.0), white(1.0)])
        .unwrap()
        .lut(1024);
    let g = field.grid();
    let cam = Camera::voxel_columns(dvrlab::camera::AxisView::PosZ, g.dims(), g.spacing());
    let exact = 1.0 - (1.0 - alpha as f64).powi(nz as i32 - 1);
    for (slicing, slices) in [
        (Slicing::AxisAligned, nz as u32),
        (Slicing::ViewAligned, 40),
    ] {
        let s = SliceSettings {
            background: Vec3::ZERO,
            ..settings(slicing, slices)
        };
        let img = render_slices(&gpu, &field, &lut, &cam, &s).unwrap().0;
        let v = img.get(1, 1).x as f64;
        assert!((v - exact).abs() < 1e-3, "{slicing:?}: {v} vs {exact}");
    }
}

/// A 2-D TF on the 3-D slicer matches the CPU sampling the same planes with the same TF, to
/// the 3-D test's tolerances for the same reasons (g from the same central differences on
/// both sides, the table lerped in the same order): Marschner–Lobb in both projections and
/// with the nearest filter. The 2-D slicer refuses it, naming it.
#[test]
fn a_2d_tf_on_the_3d_slicer_matches_cpu_planes() {
    use dvrlab::gpu::SliceRenderer;
    use dvrlab::gradient::GradientSettings;
    use dvrlab::tf2d::{GradientClassifier, Shape, Tf2d, Widget};
    let Some(gpu) = gpu() else { return };
    let field = ml();
    let tf = Tf2d::new(vec![Widget {
        shape: Shape::Triangle {
            s: 0.5,
            width: 0.6,
            g: [0.3, 1.0],
        },
        rgba: [1.0, 0.7, 0.3, 0.6],
        soft: 0.5,
    }])
    .unwrap();
    for (projection, filter) in [
        (Projection::Orthographic, Filter::Trilinear),
        (Projection::Perspective, Filter::Trilinear),
        (Projection::Perspective, Filter::Nearest),
    ] {
        let gradient = GradientSettings {
            filter,
            ..GradientSettings::default()
        };
        let classifier = GradientClassifier::new(&tf, &field, &gradient);
        let cam = camera(&field, projection);
        let s = SliceSettings {
            filter,
            ..settings(Slicing::ViewAligned, 90)
        };
        let renderer = SliceRenderer::tf2d(&gpu, &field, &classifier, &gradient).unwrap();
        let g = renderer.render(&cam, &s).unwrap().0;
        let planes = SlicePlanes::new(
            s.slicing,
            &cam,
            field.grid().box_max(),
            field.grid().dims(),
            s.slices,
        );
        let cpu = RenderSettings {
            filter,
            gradient,
            background: s.background,
            early_termination: 1.0,
            planes: Some(planes),
            ..RenderSettings::default()
        };
        let c = render(&field, &classifier, &cam, &cpu, &|_| {}).0;
        assert_parity(
            &format!("tf2d-3d-{projection:?}-{}", filter.name()),
            &g,
            &c,
            (0.25, 1.5),
        );
    }
    let renderer = SliceRenderer::tf2d(
        &gpu,
        &field,
        &GradientClassifier::new(&tf, &field, &GradientSettings::default()),
        &GradientSettings::default(),
    )
    .unwrap();
    let cam = camera(&field, Projection::Orthographic);
    let refused = renderer
        .render(&cam, &settings(Slicing::AxisAligned, 41))
        .unwrap_err();
    assert!(
        refused.to_string().contains("a 2-D TF on the 2-D slicer"),
        "{refused}"
    );
}

/// The lighting of the slicer's tests: Phong with the default coefficients, `light`.
fn phong(light: dvrlab::illumination::Light) -> dvrlab::render::Shading {
    dvrlab::render::Shading {
        phong: dvrlab::illumination::Phong::default(),
        light,
    }
}

/// Phong on the 3-D slicer matches the CPU sampling the same planes: the same central
/// differences, guard and Phong terms on both sides, so the tolerances of the unshaded test
/// hold for its reasons (measured below them by far). Directional light and headlight, both
/// projections, and the headlight seen from behind (two-sided lighting flips N).
#[test]
fn phong_on_the_3d_slicer_matches_cpu_planes() {
    use dvrlab::illumination::Light;
    let Some(gpu) = gpu() else { return };
    let field = ml();
    for (projection, light) in [
        (Projection::Orthographic, Light::Headlight),
        (Projection::Perspective, Light::Headlight),
        (
            Projection::Perspective,
            Light::Directional(Vec3::new(1.0, -0.4, 0.8)),
        ),
    ] {
        let cam = camera(&field, projection);
        let s = SliceSettings {
            shading: Some(phong(light)),
            ..settings(Slicing::ViewAligned, 90)
        };
        let g = gpu_image(&gpu, &field, &cam, &s);
        let cpu = RenderSettings {
            shading: s.shading,
            background: s.background,
            early_termination: 1.0,
            planes: Some(SlicePlanes::new(
                s.slicing,
                &cam,
                field.grid().box_max(),
                field.grid().dims(),
                s.slices,
            )),
            ..RenderSettings::default()
        };
        let c = render(
            &field,
            &preset(DEFAULT_PRESET).unwrap().lut(1024),
            &cam,
            &cpu,
            &|_| {},
        )
        .0;
        assert_parity(
            &format!("phong-3d-{projection:?}-{light:?}"),
            &g,
            &c,
            (0.25, 1.5),
        );
    }
}

/// Half-angle slicing (lesson 11) against the CPU reference's shadows, under an oblique
/// light behind the viewer (the eye buffer front to back), the same light facing the viewer
/// (back to front) and the headlight, in both projections. Per channel, in 1/255:
/// - against the CPU on the same half-angle planes with its light volume, mean ≤ 0.5 and
///   p99 ≤ 6: the two take T_L by different first-order schemes, the light buffer
///   accumulating each plane's opacity over the light's path through its slab on half-voxel
///   texels, the light volume sweeping the data slices on the nodes (its bilinear
///   back-projection blurs); they differ most along shadow edges and in a thin rim where the
///   light enters. Measured on lavapipe: mean 0.09–0.25, p99 1.4–4.0;
/// - against the reference on its own segments, mean ≤ 1 and p99 ≤ 16: that adds the
///   difference of planes from segments, which the CPU itself shows between its two
///   samplings of this high-frequency field (lesson 7). Measured: mean 0.33–0.80, p99
///   6.5–10.9.
///
/// The shadows darken the image by a mean of 1.5–6/255 (each case checks more than 1), so
/// a light buffer that let all the light through would fail the first bound.
#[test]
fn half_angle_shadows_match_the_cpu_reference() {
    use dvrlab::illumination::Light;
    let Some(gpu) = gpu() else { return };
    let field = ml();
    let g = field.grid();
    let lut = preset(DEFAULT_PRESET).unwrap().lut(1024);
    let oblique = Vec3::new(1.0, -0.4, 0.8);
    for (projection, light) in [
        (Projection::Orthographic, Light::Directional(oblique)),
        (Projection::Perspective, Light::Directional(oblique)),
        (Projection::Perspective, Light::Directional(-oblique)),
        (Projection::Orthographic, Light::Headlight),
    ] {
        let cam = camera(&field, projection);
        let lighting = phong(light);
        let to_light = lighting.shadow_light(&cam);
        let shading = Some(lighting);
        let step = 0.5;
        let n =
            dvrlab::shadows::half_angle_count(&cam, to_light, g.box_max(), step * g.delta0());
        let (planes, order) =
            dvrlab::shadows::half_angle_planes(&cam, to_light, g.box_max(), n).unwrap();
        let s = SliceSettings {
            shading,
            shadows: true,
            ..settings(Slicing::ViewAligned, n)
        };
        let gi = gpu_image(&gpu, &field, &cam, &s);
        let reference = RenderSettings {
            shading,
            shadows: true,
            background: s.background,
            early_termination: 1.0,
            step,
            ..RenderSettings::default()
        };
        let on_planes = RenderSettings {
            planes: Some(planes),
            order,
            ..reference
        };
        let draw = |settings: &RenderSettings| render(&field, &lut, &cam, settings, &|_| {}).0;
        let c_planes = draw(&on_planes);
        let c_ref = draw(&reference);
        let unshadowed = draw(&RenderSettings {
            shadows: false,
            ..reference
        });
        let name = format!("half-angle-{projection:?}-{light:?}");
        let (effect, _) = error_stats(&unshadowed, &c_ref);
        assert!(effect > 1.0, "{name}: the shadows change only {effect}/255");
        for (what, cpu, bounds) in [
            ("planes", &c_planes, (0.5, 6.0)),
            ("reference", &c_ref, (1.0, 16.0)),
        ] {
            assert_parity(&format!("{name}-{n}-{order:?}-{what}"), &gi, cpu, bounds);
        }
    }
}
