//! Numerical edge cases and the documented policy for each, on the reference ray caster and
//! on the fast path alike (issue "Reliability"): NaN and infinite voxels, a constant volume,
//! one-voxel-thick volumes, extreme spacings, a camera inside the volume, zero-area images,
//! zero and huge steps, transfer functions with all-zero or all-one opacity. Every case also
//! asserts that the image is finite and in [0, 1].

use dvrlab::camera::{AxisView, Camera, Projection, View};
use dvrlab::classification::{ControlPoint, Lut, TransferFunction, preset};
use dvrlab::fast::{Blocks, render as fast_render, supports};
use dvrlab::illumination::{Light, Phong};
use dvrlab::render::{Image, RenderSettings, Shading, render};
use dvrlab::traversal::Mode;
use dvrlab::volume::{ScalarField, Volume, VoxelType};
use glam::Vec3;

fn constant_tf(rgb: [f32; 3], alpha: f32) -> Lut {
    TransferFunction::new(vec![ControlPoint {
        s: 0.0,
        rgba: [rgb[0], rgb[1], rgb[2], alpha],
    }])
    .unwrap()
    .lut(256)
}

fn phong() -> Option<Shading> {
    Some(Shading {
        phong: Phong::default(),
        light: Light::Headlight,
    })
}

/// The image from both paths (the fast one only where it applies), each checked finite and
/// in [0, 1]; the fast image is held to the reference within its stated tolerance: 2/255
/// for composite (the corrected table's interpolation, see tests/fast.rs), 1e-6 for MIP (the
/// same samples, but the fast path steps in voxel coordinates where the reference steps in
/// world ones, which at spacings of 1e±6 rounds a position differently by an ulp).
fn both(field: &ScalarField, lut: &Lut, cam: &Camera, s: &RenderSettings) -> Image {
    let (reference, _) = render(field, lut, cam, s, &|_| {});
    let in_range = |img: &Image, what: &str| {
        for p in &img.pixels {
            assert!(
                p.is_finite() && p.cmpge(Vec3::ZERO).all() && p.cmple(Vec3::ONE).all(),
                "{what}: pixel {p}"
            );
        }
    };
    in_range(&reference, "reference");
    // Where `supports` holds, the fast path always draws (its table never declines).
    if supports(s) {
        let (fast, _) = fast_render(field, lut, &Blocks::new(field), cam, s)
            .expect("the fast path draws what `supports` accepts");
        in_range(&fast, "fast");
        let tol = if s.mode == Mode::Mip {
            1e-6
        } else {
            2.0 / 255.0
        };
        let d = fast.max_difference(&reference).unwrap();
        assert!(d <= tol, "fast and reference differ by {d}");
    }
    reference
}

fn modes() -> [RenderSettings; 3] {
    let base = RenderSettings {
        early_termination: 1.0,
        ..RenderSettings::default()
    };
    [
        base,
        RenderSettings {
            shading: phong(),
            ..base
        },
        RenderSettings {
            mode: Mode::Mip,
            ..base
        },
    ]
}

/// Policy: NaN and ±∞ voxels are empty (normalisation maps them to NaN, which classifies to
/// zero and which MIP ignores). A volume of nothing else shows the background exactly, on
/// every mode and both paths.
#[test]
fn non_finite_voxels_are_empty() {
    let values: Vec<f32> = (0..60)
        .map(|n| match n % 3 {
            0 => f32::NAN,
            1 => f32::INFINITY,
            _ => f32::NEG_INFINITY,
        })
        .collect();
    let volume = Volume::new([5, 4, 3], Vec3::ONE, values, VoxelType::F32).unwrap();
    let field = volume.normalized(None).unwrap();
    assert_eq!(field.non_finite(), field.values().len());
    let i0 = Vec3::new(0.1, 0.2, 0.3);
    let lut = constant_tf([1.0, 0.5, 0.0], 0.7);
    let cam = Camera::default_view(field.grid(), 16, 16);
    for s in modes() {
        let s = RenderSettings {
            background: i0,
            ..s
        };
        let img = both(&field, &lut, &cam, &s);
        assert!(img.pixels.iter().all(|&p| p == i0), "{:?}", s.mode);
    }
}

/// Policy: a constant volume normalises to s = 0 (its range is one value), and has no
/// gradient, so Phong shading with the guard leaves samples unshaded: the shaded image equals
/// the unshaded one. Composite equals the closed form rgb·(1 − (1 − α)^(L/Δ₀)) along each
/// ray (L its length in the box). Tolerance 1e-5: f32 powers over a few dozen segments.
#[test]
fn constant_volume() {
    let volume = Volume::new(
        [6, 5, 4],
        Vec3::new(1.0, 1.0, 2.0),
        vec![42.0; 120],
        VoxelType::U8,
    )
    .unwrap();
    let field = volume.normalized(None).unwrap();
    assert!(field.values().iter().all(|&s| s == 0.0));
    let (rgb, alpha) = ([0.9, 0.6, 0.3], 0.2);
    let lut = constant_tf(rgb, alpha);
    let cam = Camera::default_view(field.grid(), 24, 24);
    let [plain, shaded, _] = modes();
    let a = both(&field, &lut, &cam, &plain);
    let b = both(&field, &lut, &cam, &shaded);
    assert_eq!(a.pixels, b.pixels, "the guard leaves a plateau unshaded");
    let delta0 = field.grid().delta0();
    let mut lit = 0;
    for y in 0..cam.height {
        for x in 0..cam.width {
            let Some((t0, t1)) = cam
                .ray(x, y)
                .box_interval(Vec3::ZERO, field.grid().box_max())
            else {
                continue;
            };
            let t = (1.0f32 - alpha).powf((t1 - t0) / delta0);
            let expected = Vec3::from_array(rgb) * (1.0 - t);
            let got = a.get(x, y);
            assert!(
                (got - expected).abs().max_element() < 1e-5,
                "({x}, {y}): {got} vs {expected}"
            );
            lit += usize::from(t1 - t0 > 0.5);
        }
    }
    assert!(lit > 100, "the closed form was checked on {lit} long rays");
}

/// Policy: a volume one node thick along an axis is a flat box; a ray crossing it has zero
/// length, so composite absorbs nothing (the background shows) and MIP sees the values on
/// the plane. A single node is a box of zero size that every mode shows as the background
/// or its one value. Looking down the thin axis, MIP's image is the slice itself.
#[test]
fn one_voxel_thick_volumes() {
    let slice = ScalarField::from_fn([4, 3, 1], Vec3::ONE, |i, j, _| (i + 4 * j) as f32 / 11.0)
        .unwrap();
    let cam = Camera::voxel_columns(AxisView::PosZ, [4, 3, 1], Vec3::ONE);
    let lut = preset("ramp").unwrap().lut(256);
    let [plain, shaded, mip] = modes();
    let i0 = Vec3::new(0.0, 0.0, 0.5);
    for s in [plain, shaded] {
        let img = both(
            &slice,
            &lut,
            &cam,
            &RenderSettings {
                background: i0,
                ..s
            },
        );
        assert!(
            img.pixels.iter().all(|&p| p == i0),
            "zero length absorbs nothing"
        );
    }
    let img = both(&slice, &lut, &cam, &mip);
    for j in 0..3 {
        for i in 0..4 {
            // Pixel row 0 is the top of the image: node row j = 2.
            let got = img.get(i, 2 - j).x;
            let expected = slice.at(i as usize, j as usize, 0);
            assert!(
                (got - expected).abs() < 1e-6,
                "({i}, {j}): {got} vs {expected}"
            );
        }
    }
    // Thin along x and along y too, from an orbit view: finite, in range, fast = reference.
    for dims in [[1, 5, 4], [5, 1, 4], [1, 1, 1], [1, 1, 6]] {
        let field =
            ScalarField::from_fn(dims, Vec3::ONE, |i, j, k| ((i + j + k) % 3) as f32 / 2.0)
                .unwrap();
        let cam = Camera::default_view(field.grid(), 12, 12);
        for s in modes() {
            both(&field, &lut, &cam, &s);
        }
    }
}

/// Policy: the step is in units of Δ₀ and the camera fits the box, so scaling every spacing
/// by the same factor leaves the image unchanged — from 1e-6 to 1e6 — and so does a strongly
/// anisotropic grid scaled as a whole. Tolerance 1/255: f32 rounding of positions at the
/// extreme scales (measured ≤ 1e-4).
#[test]
fn extreme_spacings() {
    let ml = dvrlab::synthetic::marschner_lobb_field(17);
    let lut = preset("ramp").unwrap().lut(256);
    for base in [Vec3::ONE, Vec3::new(1.0, 30.0, 0.02)] {
        let at = |scale: f32| {
            let field =
                ScalarField::from_s(ml.grid().dims(), base * scale, ml.values().to_vec())
                    .unwrap();
            let cam = Camera::default_view(field.grid(), 24, 24);
            modes().map(|s| both(&field, &lut, &cam, &s))
        };
        let unit = at(1.0);
        assert!(
            unit[0].pixels.iter().any(|p| p.max_element() > 0.1),
            "a dark image proves nothing"
        );
        for scale in [1e-6, 1e-3, 1e3, 1e6] {
            for (a, b) in at(scale).iter().zip(&unit) {
                let d = a.max_difference(b).unwrap();
                assert!(d <= 1.0 / 255.0, "spacing {base} × {scale}: differs by {d}");
            }
        }
    }
}

/// Policy: a camera inside the volume starts its rays at the eye (t = 0). In a homogeneous
/// volume each ray then integrates from the eye to the face it leaves by: the closed form
/// with L = t_exit. Tolerance 1e-5 as for the constant volume.
#[test]
fn camera_inside_the_volume() {
    let field = ScalarField::from_fn([9, 9, 9], Vec3::ONE, |_, _, _| 0.5).unwrap();
    let (rgb, alpha) = ([0.2, 0.9, 0.4], 0.1);
    let lut = constant_tf(rgb, alpha);
    let outside = Camera::fit(
        View::Orbit {
            azimuth: 20.0,
            elevation: 10.0,
        },
        Projection::Perspective,
        field.grid().box_max(),
        field.grid().spacing(),
        20,
        20,
    );
    let cam = Camera {
        eye: Vec3::new(3.0, 4.5, 4.0),
        ..outside
    };
    for s in modes() {
        let img = both(&field, &lut, &cam, &s);
        if s.mode != Mode::Composite {
            continue;
        }
        for y in 0..cam.height {
            for x in 0..cam.width {
                let ray = cam.ray(x, y);
                let (t0, t1) = ray
                    .box_interval(Vec3::ZERO, field.grid().box_max())
                    .unwrap();
                assert_eq!(t0, 0.0, "the eye is inside");
                let t = (1.0f32 - alpha).powf(t1);
                let expected = Vec3::from_array(rgb) * (1.0 - t);
                let got = img.get(x, y);
                assert!(
                    (got - expected).abs().max_element() < 1e-5,
                    "({x}, {y}): {got} vs {expected}"
                );
            }
        }
    }
}

/// Policy: an image of zero area is an empty image (no pixels, no samples), not a panic;
/// `Camera::with_resolution` refuses it up front.
#[test]
fn zero_area_images() {
    let field = dvrlab::synthetic::marschner_lobb_field(9);
    let lut = preset("ramp").unwrap().lut(256);
    for (w, h) in [(0, 0), (0, 7), (7, 0)] {
        let cam = Camera {
            width: w,
            height: h,
            ..Camera::default_view(field.grid(), 8, 8)
        };
        assert!(
            Camera::default_view(field.grid(), 8, 8)
                .with_resolution(w, h)
                .is_none()
        );
        for s in modes() {
            let (img, stats) = render(&field, &lut, &cam, &s, &|_| {});
            assert!(img.pixels.is_empty() && stats.samples == 0);
            if let Some((img, stats)) = supports(&s)
                .then(|| fast_render(&field, &lut, &Blocks::new(&field), &cam, &s))
                .flatten()
            {
                assert!(img.pixels.is_empty() && stats.samples == 0);
            }
        }
    }
}

/// Policy: a step below [`dvrlab::render::MIN_STEP`] (zero, negative or NaN included) is
/// raised to it, so a ray always ends; a huge step (∞ included) gives one segment per ray,
/// which opacity correction makes exact on a homogeneous volume (tolerance 1e-5 as above).
#[test]
fn zero_and_huge_steps() {
    use dvrlab::render::MIN_STEP;
    let ml = dvrlab::synthetic::marschner_lobb_field(5);
    let lut = preset("ramp").unwrap().lut(256);
    let cam = Camera::default_view(ml.grid(), 6, 6);
    for s in modes() {
        let floor = both(
            &ml,
            &lut,
            &cam,
            &RenderSettings {
                step: MIN_STEP,
                ..s
            },
        );
        for step in [0.0, -1.0, f32::NAN, MIN_STEP / 10.0] {
            let img = both(&ml, &lut, &cam, &RenderSettings { step, ..s });
            assert_eq!(img.pixels, floor.pixels, "step {step}");
        }
    }
    let field = ScalarField::from_fn([5, 6, 7], Vec3::ONE, |_, _, _| 0.5).unwrap();
    let (rgb, alpha) = ([1.0, 0.5, 0.25], 0.3);
    let lut = constant_tf(rgb, alpha);
    let cam = Camera::default_view(field.grid(), 12, 12);
    for step in [1e6, 1e30, f32::INFINITY] {
        let s = RenderSettings {
            step,
            early_termination: 1.0,
            ..RenderSettings::default()
        };
        let (img, stats) = render(&field, &lut, &cam, &s, &|_| {});
        both(&field, &lut, &cam, &s);
        let mut hits = 0;
        for y in 0..cam.height {
            for x in 0..cam.width {
                if let Some((t0, t1)) = cam
                    .ray(x, y)
                    .box_interval(Vec3::ZERO, field.grid().box_max())
                {
                    hits += 1;
                    let t = (1.0f32 - alpha).powf(t1 - t0);
                    let expected = Vec3::from_array(rgb) * (1.0 - t);
                    assert!((img.get(x, y) - expected).abs().max_element() < 1e-5);
                }
            }
        }
        assert_eq!(stats.samples, hits, "one sample per ray at step {step}");
    }
}

/// Policy: a TF with zero opacity everywhere shows exactly the background (and the fast path
/// takes no samples at all: every block is skipped); with opacity 1 everywhere the first
/// sample hides everything behind it, so a constant-colour TF paints every ray that meets
/// the box that colour, exactly.
#[test]
fn all_zero_and_all_one_opacity() {
    let ml = dvrlab::synthetic::marschner_lobb_field(17);
    let cam = Camera::default_view(ml.grid(), 24, 24);
    let i0 = Vec3::new(0.3, 0.2, 0.1);
    let [plain, shaded, _] = modes();
    let clear = constant_tf([1.0, 1.0, 1.0], 0.0);
    for s in [plain, shaded] {
        let s = RenderSettings {
            background: i0,
            ..s
        };
        let img = both(&ml, &clear, &cam, &s);
        assert!(img.pixels.iter().all(|&p| p == i0));
        let (_, stats) = fast_render(&ml, &clear, &Blocks::new(&ml), &cam, &s).unwrap();
        assert_eq!(stats.samples, 0, "every block is invisible");
    }
    let rgb = [0.25, 0.5, 1.0];
    let opaque = constant_tf(rgb, 1.0);
    let img = both(
        &ml,
        &opaque,
        &cam,
        &RenderSettings {
            background: i0,
            ..plain
        },
    );
    let mut hits = 0;
    for y in 0..cam.height {
        for x in 0..cam.width {
            let hit = cam
                .ray(x, y)
                .box_interval(Vec3::ZERO, ml.grid().box_max())
                .is_some();
            let expected = if hit { Vec3::from_array(rgb) } else { i0 };
            assert!((img.get(x, y) - expected).abs().max_element() < 1e-6);
            hits += usize::from(hit);
        }
    }
    assert!(hits > 100);
}

/// Policy: Δ₀ is the smallest spacing along axes with two or more nodes (a one-node axis
/// spans nothing), and a ray is cut into at most `traversal::MAX_SEGMENTS` segments — a
/// longer one takes a longer step — so a render ends in bounded time whatever the spacings
/// and the step: here 3·10³ world units at the smallest step would be 3·10⁹ segments.
#[test]
fn degenerate_grids_end_in_bounded_time() {
    use dvrlab::traversal::MAX_SEGMENTS;
    let thin = dvrlab::volume::Grid::new([4, 1, 1], Vec3::new(1e3, 1e3, 1e-3)).unwrap();
    assert_eq!(
        thin.delta0(),
        1e3,
        "the one-node axes' spacings do not count"
    );
    let field = ScalarField::from_fn([4, 3, 3], Vec3::new(1e3, 1e-3, 1e-3), |i, _, _| {
        i as f32 / 3.0
    })
    .unwrap();
    // A faint TF: A never reaches the termination opacity, so every segment is sampled.
    let lut = constant_tf([1.0, 1.0, 1.0], 1e-7);
    let cam = Camera::voxel_columns(AxisView::PosX, [4, 3, 3], field.grid().spacing());
    let s = RenderSettings {
        step: 0.0,
        early_termination: 1.0,
        ..RenderSettings::default()
    };
    for s in [
        s,
        RenderSettings {
            mode: Mode::Mip,
            ..s
        },
    ] {
        let (img, stats) = render(&field, &lut, &cam, &s, &|_| {});
        let rays = u64::from(cam.width * cam.height);
        assert!(
            stats.samples <= rays * (u64::from(MAX_SEGMENTS) + 2),
            "{} samples for {rays} rays",
            stats.samples
        );
        assert!(stats.samples >= rays * u64::from(MAX_SEGMENTS) / 2);
        both(&field, &lut, &cam, &s);
        assert!(img.pixels.iter().all(|p| p.is_finite()));
    }
}
