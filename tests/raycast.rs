//! The GPU ray caster against the CPU reference (`render::render`) on whatever adapter is
//! present (Mesa's lavapipe in CI): the same rays, segments and samples, so the images agree
//! to rounding. Without an adapter the tests say why and skip, unless DVRLAB_REQUIRE_GPU=1
//! (set by .ci/run), which makes a missing adapter a failure.
#![cfg(feature = "gpu")]

use dvrlab::camera::{AxisView, Camera, DEFAULT_VIEW, Projection, View};
use dvrlab::classification::{Lut, preset};
use dvrlab::gpu::raycast::RayCaster;
use dvrlab::gpu::{Gpu, GpuError};
use dvrlab::gradient::{Estimator, GradientSettings};
use dvrlab::illumination::{Light, Phong};
use dvrlab::integral::Rule;
use dvrlab::preintegration::Classifier;
use dvrlab::reconstruction::Filter;
use dvrlab::render::{
    Classification, GUARD_WARNING, Image, RaySampling, RenderSettings, ScalarColour, Shading,
    render, render_sampled,
};
use dvrlab::synthetic::marschner_lobb_field;
use dvrlab::tf2d::{ClassifyGradient, GradientClassifier, Shape, Tf2d, Widget};
use dvrlab::traversal::{Mode, Order};
use dvrlab::volume::ScalarField;
use glam::Vec3;
use std::path::Path;

mod support;

/// The image side: the parity size.
const SIDE: u32 = 256;

fn load(spec: &str) -> ScalarField {
    let spec = dvrlab::io::VolumeSpec::parse(spec).unwrap();
    let (volume, _) = dvrlab::io::load(&spec, &dvrlab::io::LoadOptions::default()).unwrap();
    volume.normalized(None).unwrap()
}

fn engine() -> ScalarField {
    load(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("data/engine.nrrd")
            .to_str()
            .unwrap(),
    )
}

fn head() -> ScalarField {
    load("data:vtk_headsq.nrrd")
}

/// An orbit from the default view (perspective or orthographic), or an axis view.
fn camera(field: &ScalarField, view: View, projection: Projection) -> Camera {
    let g = field.grid();
    Camera::fit(view, projection, g.box_max(), g.spacing(), SIDE, SIDE)
}

fn lut(name: &str) -> Lut {
    preset(name).unwrap().lut(1024)
}

/// On mismatch, writes NAME-gpu.png, NAME-cpu.png and NAME-difference.png (×16) under
/// target/raycast-parity/, for a look at where they differ.
fn save_mismatch(name: &str, gpu: &Image, cpu: &Image) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/raycast-parity");
    std::fs::create_dir_all(&dir).unwrap();
    gpu.save_png(&dir.join(format!("{name}-gpu.png"))).unwrap();
    cpu.save_png(&dir.join(format!("{name}-cpu.png"))).unwrap();
    let difference = gpu.difference(cpu, 16.0).unwrap();
    difference
        .save_png(&dir.join(format!("{name}-difference.png")))
        .unwrap();
}

/// Draws `settings` on both sides and holds the GPU to the CPU reference. Tolerances, per
/// channel in 1/255 (the issue's): mean ≤ 0.25 and p99 ≤ 1. Both sides compute the same
/// rays, segment boundaries, taps, LUT lerp and 1 − (1 − α)^(Δ/Δ₀) in f32; they differ by
/// the GPU's pow (exp2·log2, a few ulps), its normalize, and fused multiply–adds the shader
/// compiler may form. Those change a pixel by far less than 1/255, except where a ray's
/// segment count or a sample's cell flips on a rounding (a grazing ray, a sample on a cell
/// face): such pixels are few, below the 99th percentile.
fn check(
    gpu: &Gpu,
    name: &str,
    field: &ScalarField,
    lut: &Lut,
    cam: &Camera,
    settings: &RenderSettings,
) {
    check_classified(
        gpu,
        name,
        field,
        &Classifier::new(lut.clone()),
        cam,
        settings,
    );
}

/// [`check`] with a classifier: its LUT, and its pre-integration table where it has one.
fn check_classified(
    gpu: &Gpu,
    name: &str,
    field: &ScalarField,
    classifier: &Classifier,
    cam: &Camera,
    settings: &RenderSettings,
) {
    let mut caster = RayCaster::new(gpu, field, &classifier.lut).expect("uploads");
    if let Some(table) = &classifier.table {
        caster.set_table(table).expect("uploads the table");
    }
    hold_to_cpu(name, &caster, field, classifier, cam, settings);
}

/// `caster` against the CPU reference with `classifier` (the same TF), to [`check`]'s
/// tolerances.
fn hold_to_cpu(
    name: &str,
    caster: &RayCaster,
    field: &ScalarField,
    classifier: &impl ClassifyGradient,
    cam: &Camera,
    settings: &RenderSettings,
) {
    let start = std::time::Instant::now();
    let on_gpu = caster.render(cam, settings).expect("draws");
    let gpu_s = start.elapsed().as_secs_f64();
    let (on_cpu, stats) = render_sampled(
        field,
        classifier,
        cam,
        settings,
        RaySampling::PerPixel,
        &|_| {},
    );
    eprintln!(
        "{name}: gpu {gpu_s:.2} s, cpu {:.2} s",
        start.elapsed().as_secs_f64() - gpu_s
    );
    assert!(stats.samples > 0, "{name}: the CPU took no samples");
    // A test that passes on a black image is a bug in the test: the view must show something.
    let lit = on_cpu
        .pixels
        .iter()
        .filter(|p| (**p - settings.background).abs().max_element() > 8.0 / 255.0)
        .count();
    assert!(
        lit > on_cpu.pixels.len() / 20,
        "{name}: only {lit} pixels differ from the background"
    );
    let d = on_gpu.difference_stats(&on_cpu).expect("one size");
    let (mean, p99) = (d.mean, d.p99);
    eprintln!(
        "{name}: mean {mean:.5}/255, p99 {p99:.4}/255, max {:.3}/255",
        d.max
    );
    if mean > 0.25 || p99 > 1.0 {
        save_mismatch(name, &on_gpu, &on_cpu);
    }
    assert!(
        mean <= 0.25 && p99 <= 1.0,
        "{name}: mean {mean:.4}/255, p99 {p99:.3}/255, max {:.2}/255 against the CPU (images in target/raycast-parity/)",
        d.max
    );
}

/// The views of every parity test: an orbit in perspective and orthographic, and an axis
/// view.
fn views(field: &ScalarField) -> [(&'static str, Camera); 3] {
    [
        (
            "orbit-perspective",
            camera(field, DEFAULT_VIEW, Projection::Perspective),
        ),
        (
            "orbit-orthographic",
            camera(field, DEFAULT_VIEW, Projection::Orthographic),
        ),
        (
            "axis-pos-z",
            camera(field, View::Axis(AxisView::PosZ), Projection::Orthographic),
        ),
    ]
}

/// The defaults over a blue-grey background (so that a pixel's background term shows).
fn base() -> RenderSettings {
    RenderSettings {
        background: Vec3::new(0.1, 0.1, 0.2),
        ..RenderSettings::default()
    }
}

/// `settings` on Marschner–Lobb, the engine and the head (each with its TF), in every view.
fn on_three_volumes(gpu: &Gpu, name: &str, settings: &RenderSettings) {
    for (volume, field, tf) in [
        ("ml", marschner_lobb_field(41), "spectrum"),
        ("engine", engine(), "ramp"),
        ("head", head(), "ct"),
    ] {
        for (view, cam) in views(&field) {
            let name = format!("{name}-{volume}-{view}");
            check(gpu, &name, &field, &lut(tf), &cam, settings);
        }
    }
}

/// Composite (front to back, early termination at its default) on the three volumes in
/// every view.
#[test]
fn composite_matches_the_cpu_on_three_volumes() {
    let Some(gpu) = support::gpu() else { return };
    on_three_volumes(&gpu, "composite", &base());
}

/// MIP on the three volumes, in every view.
#[test]
fn mip_matches_the_cpu_on_three_volumes() {
    let Some(gpu) = support::gpu() else { return };
    let settings = RenderSettings {
        mode: Mode::Mip,
        ..RenderSettings::default()
    };
    on_three_volumes(&gpu, "mip", &settings);
}

/// Every mode and variant beyond the default composite, over [`base`]: MinIP, average,
/// additive and absorption; back to front; the midpoint rule (at two steps) and the right
/// rule (which add MIP's boundary samples); the nearest filter; jitter; no opacity
/// correction at a long step; early termination off; the TF's colour for a scalar mode.
fn variants() -> [(&'static str, RenderSettings); 13] {
    let base = base();
    [
        (
            "minip",
            RenderSettings {
                mode: Mode::Minip,
                ..base
            },
        ),
        (
            "average",
            RenderSettings {
                mode: Mode::Average,
                ..base
            },
        ),
        (
            "additive",
            RenderSettings {
                mode: Mode::Additive,
                ..base
            },
        ),
        (
            "absorption",
            RenderSettings {
                mode: Mode::Absorption,
                background: Vec3::ONE,
                ..base
            },
        ),
        (
            "back-to-front",
            RenderSettings {
                order: Order::BackToFront,
                ..base
            },
        ),
        (
            "midpoint",
            RenderSettings {
                rule: Rule::Midpoint,
                ..base
            },
        ),
        (
            "midpoint-fine",
            RenderSettings {
                rule: Rule::Midpoint,
                step: 0.2,
                ..base
            },
        ),
        (
            "mip-right-rule",
            RenderSettings {
                mode: Mode::Mip,
                rule: Rule::Right,
                ..base
            },
        ),
        (
            "nearest",
            RenderSettings {
                filter: Filter::Nearest,
                ..base
            },
        ),
        (
            "jitter",
            RenderSettings {
                jitter: Some(7),
                step: 2.0,
                ..base
            },
        ),
        (
            "no-opacity-correction",
            RenderSettings {
                opacity_correction: false,
                step: 3.0,
                ..base
            },
        ),
        (
            "no-early-termination",
            RenderSettings {
                early_termination: 1.0,
                ..base
            },
        ),
        (
            "average-tf-colour",
            RenderSettings {
                mode: Mode::Average,
                scalar_colour: ScalarColour::Tf,
                ..base
            },
        ),
    ]
}

/// Every other mode and variant it draws ([`variants`]), on Marschner–Lobb.
#[test]
fn every_mode_and_variant_matches_the_cpu() {
    let Some(gpu) = support::gpu() else { return };
    let field = marschner_lobb_field(41);
    let cam = camera(&field, DEFAULT_VIEW, Projection::Perspective);
    for (name, settings) in variants() {
        check(&gpu, name, &field, &lut("spectrum"), &cam, &settings);
    }
}

/// Halving the step converges on the GPU as on the CPU: the image at Δ against the image
/// at Δ/16 shrinks as Δ does (the Riemann sum's first order), by at least a factor 1.5 per
/// halving (first order would give 2; the factor leaves room for the plateau of rounding).
#[test]
fn the_gpu_image_converges_with_the_step() {
    let Some(gpu) = support::gpu() else { return };
    let field = marschner_lobb_field(41);
    let cam = camera(&field, DEFAULT_VIEW, Projection::Perspective);
    let lut = lut("spectrum");
    let caster = RayCaster::new(&gpu, &field, &lut).unwrap();
    let at = |step: f32| {
        let settings = RenderSettings {
            step,
            early_termination: 1.0,
            ..RenderSettings::default()
        };
        caster.render(&cam, &settings).unwrap()
    };
    let fine = at(1.0 / 16.0);
    let errors: Vec<f64> = [2.0, 1.0, 0.5]
        .iter()
        .map(|&step| at(step).mse(&fine).unwrap().sqrt())
        .collect();
    for pair in errors.windows(2) {
        assert!(
            pair[0] > 1.5 * pair[1],
            "RMS error against step 1/16 did not shrink with the step: {errors:?}"
        );
    }
}

/// Phong under a headlight (central differences, the guard on), on the three volumes in
/// every view.
#[test]
fn phong_matches_the_cpu_on_three_volumes() {
    let Some(gpu) = support::gpu() else { return };
    on_three_volumes(&gpu, "phong", &shaded(Light::Headlight));
}

fn shaded(light: Light) -> RenderSettings {
    RenderSettings {
        shading: Some(Shading {
            phong: Phong::default(),
            light,
        }),
        ..base()
    }
}

/// A sphere whose inside is a plateau (s = 0.4 exactly, a zero gradient; α = 0.25 under the
/// ramp TF, so rays reach it) inside a linear fall-off: the shaded samples there need the
/// zero-gradient guard.
fn plateau() -> ScalarField {
    ScalarField::from_fn([24, 24, 24], Vec3::ONE, |i, j, k| {
        let r = (Vec3::new(i as f32, j as f32, k as f32) - Vec3::splat(11.5)).length();
        (0.4 - (r - 6.0).max(0.0) * 0.1).max(0.0)
    })
    .expect("a valid grid")
}

/// Shading's variants: a directional light, one-sided lighting, forward and Sobel
/// differences, a wider gradient step, gradient-magnitude opacity unshaded and shaded; the
/// zero-gradient guard on, shown, and off (the sample dropped and the pixel magenta); the
/// threshold modes, shaded, with their bisection.
#[test]
fn shading_variants_and_thresholds_match_the_cpu() {
    let Some(gpu) = support::gpu() else { return };
    let field = marschner_lobb_field(41);
    let cam = camera(&field, DEFAULT_VIEW, Projection::Perspective);
    let base = shaded(Light::Headlight);
    let directional = shaded(Light::Directional(Vec3::new(1.0, -0.5, 2.0)));
    let one_sided = RenderSettings {
        shading: Some(Shading {
            phong: Phong {
                two_sided: false,
                ..Phong::default()
            },
            light: Light::Headlight,
        }),
        ..base
    };
    let with = |estimator: Estimator, h: f32| RenderSettings {
        gradient: GradientSettings {
            estimator,
            h,
            ..GradientSettings::default()
        },
        ..base
    };
    let cases: [(&str, RenderSettings); 10] = [
        ("directional", directional),
        ("one-sided", one_sided),
        ("forward", with(Estimator::Forward, 1.0)),
        ("sobel", with(Estimator::Sobel, 1.0)),
        ("wide-step", with(Estimator::Central, 2.5)),
        (
            "gradient-opacity",
            RenderSettings {
                gradient_opacity: Some(0.05),
                shading: None,
                ..base
            },
        ),
        (
            "gradient-opacity-phong",
            RenderSettings {
                gradient_opacity: Some(0.05),
                ..base
            },
        ),
        (
            "threshold",
            RenderSettings {
                mode: Mode::Threshold { iso: 0.5 },
                ..base
            },
        ),
        (
            "threshold-accumulate",
            RenderSettings {
                mode: Mode::ThresholdAccumulate { iso: 0.5 },
                scalar_colour: ScalarColour::Tf,
                ..base
            },
        ),
        (
            "threshold-unrefined",
            RenderSettings {
                mode: Mode::Threshold { iso: 0.5 },
                bisections: 0,
                ..base
            },
        ),
    ];
    for (name, settings) in cases {
        check(&gpu, name, &field, &lut("spectrum"), &cam, &settings);
    }
    let field = plateau();
    let cam = camera(&field, DEFAULT_VIEW, Projection::Perspective);
    // The plateau needs the guard: with it off, the CPU paints pixels magenta.
    let off = RenderSettings {
        gradient_guard: false,
        ..base
    };
    let (image, _) = render(&field, &lut("ramp"), &cam, &off, &|_| {});
    let magenta = image.pixels.iter().filter(|p| **p == GUARD_WARNING).count();
    assert!(magenta > 100, "only {magenta} pixels met a zero gradient");
    for (name, settings) in [
        ("guard-on", base),
        (
            "guard-shown",
            RenderSettings {
                highlight_guarded: true,
                ..base
            },
        ),
        (
            "guard-off",
            RenderSettings {
                gradient_guard: false,
                ..base
            },
        ),
    ] {
        check(&gpu, name, &field, &lut("ramp"), &cam, &settings);
    }
}

/// Clipping as the CPU clips: a crop box, a plane (the far half kept, and the near half),
/// the plane's cut capped, and a crop with a plane under Phong, on Marschner–Lobb
/// and the engine.
#[test]
fn clipping_matches_the_cpu() {
    use dvrlab::clipping::{Clip, ClipPlane, CropBox};
    let Some(gpu) = support::gpu() else { return };
    for (volume, field, tf) in [
        ("ml", marschner_lobb_field(41), "spectrum"),
        ("engine", engine(), "ramp"),
    ] {
        let g = *field.grid();
        let [nx, ny, nz] = g.dims();
        let crop = CropBox::new([nx / 5, 0, ny / 4], [nx - 1, ny * 3 / 4, nz - 1], g.dims())
            .expect("a valid crop");
        // A plane through `at` keeping the side N points away from: `cut` faces the eye, so
        // rays enter through it (and its cap shows); `near` keeps the half toward the eye.
        let cam = camera(&field, DEFAULT_VIEW, Projection::Perspective);
        let plane = |n: Vec3, at: Vec3| ClipPlane::new(n, n.dot(at)).expect("a plane");
        let to_eye = cam.eye - 0.5 * g.box_max();
        let cut = plane(to_eye, 0.5 * g.box_max());
        let near = plane(-to_eye, 0.4 * g.box_max());
        let base = base();
        let cases = [
            (
                "crop",
                Clip {
                    crop: Some(crop),
                    ..Clip::default()
                },
                base,
            ),
            (
                "plane",
                Clip {
                    plane: Some(cut),
                    ..Clip::default()
                },
                base,
            ),
            (
                "plane-near-half",
                Clip {
                    plane: Some(near),
                    ..Clip::default()
                },
                base,
            ),
            (
                "plane-capped",
                Clip {
                    plane: Some(cut),
                    cap: true,
                    ..Clip::default()
                },
                base,
            ),
            (
                "crop-plane-phong",
                Clip {
                    crop: Some(crop),
                    plane: Some(cut),
                    cap: false,
                },
                shaded(Light::Headlight),
            ),
        ];
        // The cap must show in this view, or its case would test nothing.
        let draw = |clip: Clip| {
            render(
                &field,
                &lut(tf),
                &cam,
                &RenderSettings { clip, ..base },
                &|_| {},
            )
            .0
        };
        let (open, capped) = (draw(cases[1].1), draw(cases[3].1));
        let shown = pixels_differ(&open, &capped);
        assert!(shown > 500, "{volume}: the cap changes only {shown} pixels");
        for (name, clip, settings) in cases {
            let settings = RenderSettings { clip, ..settings };
            check(
                &gpu,
                &format!("{name}-{volume}"),
                &field,
                &lut(tf),
                &cam,
                &settings,
            );
        }
    }
}

/// How many pixels of `a` and `b` differ at all.
fn pixels_differ(a: &Image, b: &Image) -> usize {
    a.pixels
        .iter()
        .zip(&b.pixels)
        .filter(|(p, q)| p != q)
        .count()
}

/// What the bit-identity tests draw: composite, Phong, pre-classification and every variant.
fn every_case() -> Vec<(&'static str, RenderSettings)> {
    let mut cases = vec![
        ("composite", base()),
        ("phong", shaded(Light::Headlight)),
        (
            "pre-classified",
            RenderSettings {
                classification: Classification::Pre,
                ..base()
            },
        ),
    ];
    cases.extend(variants());
    cases
}

/// `a` and `b`, ray casters of `field`, draw the same bits for every case in every view.
fn same_bits(a: &RayCaster, b: &RayCaster, volume: &str, field: &ScalarField) {
    for (view, cam) in views(field) {
        for (name, settings) in &every_case() {
            let p = a.render(&cam, settings).unwrap();
            let q = b.render(&cam, settings).unwrap();
            let differ = pixels_differ(&p, &q);
            assert_eq!(differ, 0, "{volume} {view} {name}: {differ} pixels changed");
        }
    }
}

/// Empty-space skipping never changes the image: with it on and off, the GPU draws the
/// same bits (a skipped sample is one the TF makes transparent, which composites to
/// nothing) for composite, Phong and every variant, on Marschner–Lobb and the engine, whose
/// air the ramp TF hides.
#[test]
fn skipping_empty_space_changes_no_pixel() {
    let Some(gpu) = support::gpu() else { return };
    for (volume, field) in [("ml", marschner_lobb_field(41)), ("engine", engine())] {
        let ramp = lut("ramp");
        let (counts, range) = dvrlab::blocks::ranges(&field);
        let hidden = dvrlab::blocks::visible(&range, &ramp)
            .iter()
            .filter(|v| !**v)
            .count();
        assert!(
            hidden * 10 > counts.iter().product::<usize>(),
            "{volume}: the ramp TF hides only {hidden} blocks, too few to test skipping"
        );
        let skipping = RayCaster::new(&gpu, &field, &ramp).unwrap();
        let every = RayCaster::new(&gpu, &field, &ramp)
            .unwrap()
            .without_skipping();
        same_bits(&skipping, &every, volume, &field);
    }
}

/// What it does not draw is refused with the flag's name, never drawn another way.
#[test]
fn what_it_does_not_draw_is_named() {
    let pre = RenderSettings {
        buffer: dvrlab::render::Buffer::U8,
        ..RenderSettings::default()
    };
    let cubic = RenderSettings {
        filter: Filter::CatmullRom,
        ..RenderSettings::default()
    };
    assert_eq!(
        cubic.raycaster_limitation(),
        Some("--filter other than nearest and trilinear")
    );
    assert_eq!(pre.raycaster_limitation(), Some("--buffer u8"));
    assert_eq!(RenderSettings::default().raycaster_limitation(), None);
    let Some(gpu) = support::gpu() else { return };
    let field = marschner_lobb_field(9);
    let caster = RayCaster::new(&gpu, &field, &lut("ramp")).unwrap();
    let cam = camera(&field, DEFAULT_VIEW, Projection::Perspective);
    match caster.render(&cam, &pre) {
        Err(GpuError::Unsupported(why)) => assert!(why.contains("--buffer u8"), "{why}"),
        other => panic!("an 8-bit buffer was not refused: {:?}", other.map(|_| ())),
    }
    // Pre-integration needs its table.
    let preintegrated = RenderSettings {
        classification: Classification::PreIntegrated,
        ..RenderSettings::default()
    };
    match caster.render(&cam, &preintegrated) {
        Err(GpuError::Unsupported(why)) => assert!(why.contains("table"), "{why}"),
        other => panic!(
            "pre-integration without a table was not refused: {:?}",
            other.map(|_| ())
        ),
    }
}

/// The volume bricked (the default) or x fastest (where the bricked copy does not fit the
/// device) draws the same image to the bit, every variant on Marschner–Lobb (with a size
/// that is not a multiple of the brick) and the engine.
#[test]
fn the_bricked_volume_draws_what_the_flat_one_draws() {
    let Some(gpu) = support::gpu() else { return };
    for (volume, field) in [("ml", marschner_lobb_field(43)), ("engine", engine())] {
        let ramp = lut("ramp");
        let bricked = RayCaster::new(&gpu, &field, &ramp).unwrap();
        let flat = RayCaster::unbricked(&gpu, &field, &ramp).unwrap();
        assert!(bricked.is_bricked() && !flat.is_bricked());
        same_bits(&bricked, &flat, volume, &field);
    }
}

/// A new TF on a ray caster (its LUT and the blocks' clearances rebuilt, the volume kept)
/// draws what a ray caster made with that TF draws, to the bit; and differs from the old TF's
/// image, so the LUT did change.
#[test]
fn a_new_tf_draws_as_a_fresh_upload() {
    let Some(gpu) = support::gpu() else { return };
    let field = marschner_lobb_field(41);
    let cam = camera(&field, DEFAULT_VIEW, Projection::Perspective);
    let settings = base();
    let mut caster = RayCaster::new(&gpu, &field, &lut("ramp")).unwrap();
    let before = caster.render(&cam, &settings).unwrap();
    caster.set_lut(&lut("peak")).unwrap();
    let after = caster.render(&cam, &settings).unwrap();
    let fresh = RayCaster::new(&gpu, &field, &lut("peak"))
        .unwrap()
        .render(&cam, &settings)
        .unwrap();
    assert_eq!(
        after, fresh,
        "the new TF's image differs from a fresh upload's"
    );
    let changed = pixels_differ(&before, &after);
    assert!(changed > 1000, "only {changed} pixels changed with the TF");
}

/// Pre-classification (trilinear and nearest) and pre-integrated classification (front to
/// back, back to front, without opacity correction, shaded, on a table for another step)
/// match the CPU's on Marschner–Lobb and the engine in every view, within [`check`]'s
/// bounds. Pre-integration also differs from post-classification there (on Marschner–Lobb
/// through the narrow `peak` TF), so the table is in use.
#[test]
fn pre_and_preintegrated_classification_match_the_cpu() {
    let Some(gpu) = support::gpu() else { return };
    let pre = |filter| RenderSettings {
        classification: Classification::Pre,
        filter,
        ..base()
    };
    let integrated = RenderSettings {
        classification: Classification::PreIntegrated,
        ..base()
    };
    let cases = [
        ("pre-trilinear", pre(Filter::Trilinear)),
        ("pre-nearest", pre(Filter::Nearest)),
        ("preintegrated", integrated),
        (
            "preintegrated-back-to-front",
            RenderSettings {
                order: Order::BackToFront,
                ..integrated
            },
        ),
        (
            "preintegrated-uncorrected",
            RenderSettings {
                opacity_correction: false,
                ..integrated
            },
        ),
        (
            "preintegrated-phong",
            RenderSettings {
                shading: shaded(Light::Headlight).shading,
                ..integrated
            },
        ),
    ];
    for (volume, field, tf) in [
        ("ml", marschner_lobb_field(41), "peak"),
        ("engine", engine(), "ramp"),
    ] {
        for (name, settings) in &cases {
            // The table is built for the step, except in one case: for twice the step, so
            // that the length correction is at work.
            let length = if *name == "preintegrated" {
                2.0 * settings.step
            } else {
                settings.step
            };
            let classifier = match settings.classification {
                Classification::PreIntegrated => {
                    Classifier::preintegrated(lut(tf), 128, length).expect("a table")
                }
                _ => Classifier::new(lut(tf)),
            };
            for (view, cam) in views(&field) {
                let name = format!("{name}-{volume}-{view}");
                check_classified(&gpu, &name, &field, &classifier, &cam, settings);
            }
        }
    }
    let field = marschner_lobb_field(41);
    let cam = camera(&field, DEFAULT_VIEW, Projection::Perspective);
    let classifier = Classifier::preintegrated(lut("peak"), 128, 0.5).unwrap();
    let mut caster = RayCaster::new(&gpu, &field, &classifier.lut).unwrap();
    caster
        .set_table(classifier.table.as_ref().unwrap())
        .unwrap();
    let post = caster.render(&cam, &base()).unwrap();
    let integrated = caster.render(&cam, &integrated).unwrap();
    let d = integrated.difference_stats(&post).unwrap();
    assert!(
        d.mean > 1.0,
        "pre-integration changed the image by a mean of {}/255 only",
        d.mean
    );
}

/// A 2-D TF for Marschner–Lobb: a soft triangle over its high gradients in the middle of the
/// s range and a faint box over its flat parts, so that both ends of g classify.
fn ml_tf2d() -> Tf2d {
    Tf2d::new(vec![
        Widget {
            shape: Shape::Box {
                s: [0.6, 1.0],
                g: [0.0, 0.3],
            },
            rgba: [0.3, 0.5, 1.0, 0.05],
            soft: 0.3,
        },
        Widget {
            shape: Shape::Triangle {
                s: 0.5,
                width: 0.6,
                g: [0.3, 1.0],
            },
            rgba: [1.0, 0.7, 0.3, 0.4],
            soft: 0.5,
        },
    ])
    .unwrap()
}

/// 2-D transfer functions on the GPU ray caster against the CPU reference, to the parity
/// tolerances of [`check`] (the same table, lerped in the same order; g from the same
/// gradient, so g differs from the CPU's by the gradient's rounding): Marschner–Lobb and the
/// engine (the figure's TF) in every view, and on Marschner–Lobb post- and
/// pre-classification, trilinear and nearest, Phong, back to front and absorption.
#[test]
fn two_dimensional_tfs_match_the_cpu() {
    let Some(gpu) = support::gpu() else { return };
    let gradient = GradientSettings::default();
    let ml = marschner_lobb_field(41);
    let engine_tf = dvrlab::lessons::l11_tf2d_shadows::figures::engine_boundaries();
    for (volume, field, tf) in [("ml", &ml, ml_tf2d()), ("engine", &engine(), engine_tf)] {
        let classifier = GradientClassifier::new(&tf, field, &gradient);
        let mut caster = RayCaster::new(&gpu, field, &lut("ramp")).unwrap();
        caster.set_tf2d(&classifier).unwrap();
        for (view, cam) in views(field) {
            let name = format!("tf2d-{volume}-{view}");
            hold_to_cpu(&name, &caster, field, &classifier, &cam, &base());
        }
    }
    let classifier = GradientClassifier::new(&ml_tf2d(), &ml, &gradient);
    let mut caster = RayCaster::new(&gpu, &ml, &lut("ramp")).unwrap();
    caster.set_tf2d(&classifier).unwrap();
    let cam = camera(&ml, DEFAULT_VIEW, Projection::Perspective);
    let pre = RenderSettings {
        classification: Classification::Pre,
        ..base()
    };
    let nearest = |s: RenderSettings| RenderSettings {
        filter: Filter::Nearest,
        gradient: GradientSettings {
            filter: Filter::Nearest,
            ..s.gradient
        },
        ..s
    };
    for (name, settings) in [
        ("pre", pre),
        ("nearest", nearest(base())),
        ("pre-nearest", nearest(pre)),
        ("phong", shaded(Light::Headlight)),
        (
            "back-to-front",
            RenderSettings {
                order: Order::BackToFront,
                ..base()
            },
        ),
        (
            "absorption",
            RenderSettings {
                mode: Mode::Absorption,
                ..base()
            },
        ),
    ] {
        hold_to_cpu(
            &format!("tf2d-ml-{name}"),
            &caster,
            &ml,
            &classifier,
            &cam,
            &settings,
        );
    }
}

/// Skipping under a 2-D TF changes no pixel: the blocks are classified by the largest α over
/// g of each s, so a block it hides holds only samples the table makes transparent. The
/// engine's air is hidden at every g by the figure's TF.
#[test]
fn skipping_under_a_2d_tf_changes_no_pixel() {
    let Some(gpu) = support::gpu() else { return };
    let field = engine();
    let tf = dvrlab::lessons::l11_tf2d_shadows::figures::engine_boundaries();
    let classifier = GradientClassifier::new(&tf, &field, &GradientSettings::default());
    let (counts, range) = dvrlab::blocks::ranges(&field);
    let hidden = dvrlab::blocks::visible(&range, &classifier.lut.largest_alpha())
        .iter()
        .filter(|v| !**v)
        .count();
    assert!(
        hidden * 10 > counts.iter().product::<usize>(),
        "the 2-D TF hides only {hidden} blocks, too few to test skipping"
    );
    let mut skipping = RayCaster::new(&gpu, &field, &lut("ramp")).unwrap();
    skipping.set_tf2d(&classifier).unwrap();
    let mut every = RayCaster::new(&gpu, &field, &lut("ramp"))
        .unwrap()
        .without_skipping();
    every.set_tf2d(&classifier).unwrap();
    for (view, cam) in views(&field) {
        for (name, settings) in [("composite", base()), ("phong", shaded(Light::Headlight))] {
            let p = skipping.render(&cam, &settings).unwrap();
            let q = every.render(&cam, &settings).unwrap();
            let differ = pixels_differ(&p, &q);
            assert_eq!(differ, 0, "{view} {name}: {differ} pixels changed");
        }
    }
}
