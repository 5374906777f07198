//! Clipping (crop box, plane, cap) and window/level, on the reference ray caster, the fast
//! path and the GPU slicer (issue "Clipping planes and window/level").

use dvrlab::camera::{AxisView, Camera};
use dvrlab::classification::{ControlPoint, Lut, TransferFunction, Window, preset};
use dvrlab::clipping::{Clip, ClipPlane, CropBox};
use dvrlab::fast::{Blocks, render as fast_render};
use dvrlab::reconstruction::Filter;
use dvrlab::render::{Image, RenderSettings, render};
use dvrlab::traversal::Mode;
use dvrlab::volume::ScalarField;
use glam::Vec3;

mod support;

fn draw(field: &ScalarField, lut: &Lut, cam: &Camera, s: &RenderSettings) -> Image {
    render(field, lut, cam, s, &|_| {}).0
}

fn fast(field: &ScalarField, lut: &Lut, cam: &Camera, s: &RenderSettings) -> Image {
    fast_render(field, lut, &Blocks::new(field), cam, s)
        .expect("the fast path draws these settings")
        .0
}

fn max_diff(a: &Image, b: &Image) -> f32 {
    a.max_difference(b).expect("same size")
}

fn ml() -> ScalarField {
    dvrlab::synthetic::marschner_lobb_field(21)
}

/// A crop box equal to the volume changes nothing, bit for bit, on both CPU paths and in
/// every mode.
#[test]
fn a_crop_box_equal_to_the_volume_changes_nothing() {
    let field = ml();
    let lut = preset("spectrum").unwrap().lut(1024);
    let cam = Camera::default_view(field.grid(), 40, 40);
    for mode in [Mode::Composite, Mode::Mip, Mode::Average] {
        let plain = RenderSettings {
            mode,
            ..RenderSettings::default()
        };
        let cropped = RenderSettings {
            clip: Clip {
                crop: Some(CropBox::full(field.grid().dims())),
                ..Clip::default()
            },
            ..plain
        };
        let a = draw(&field, &lut, &cam, &plain);
        assert!(
            a.pixels.iter().any(|p| p.max_element() > 0.1),
            "a dark image"
        );
        assert_eq!(
            a.pixels,
            draw(&field, &lut, &cam, &cropped).pixels,
            "{mode:?}"
        );
        if mode != Mode::Average {
            assert_eq!(
                fast(&field, &lut, &cam, &plain).pixels,
                fast(&field, &lut, &cam, &cropped).pixels,
                "fast {mode:?}"
            );
        }
    }
}

/// Cropping is the same as making the TF transparent outside the box: in a homogeneous
/// volume with a constant TF every ray integrates exactly (opacity correction is exact for
/// constant media at any step), so a cropped pixel is the closed form over the part of the
/// ray inside the box, rgb·(1 − (1 − α)^(L_box/Δ₀)), and 0 where the ray misses it — for the
/// nearest and trilinear filters, unshaded, on both paths. Tolerance 1e-5: f32 powers.
#[test]
fn cropping_is_a_transparent_tf_outside_the_box() {
    let field =
        ScalarField::from_fn([12, 10, 9], Vec3::new(1.0, 0.5, 1.5), |_, _, _| 0.5).unwrap();
    let (rgb, alpha) = ([0.8, 0.4, 0.2], 0.15);
    let lut = TransferFunction::new(vec![ControlPoint {
        s: 0.0,
        rgba: [rgb[0], rgb[1], rgb[2], alpha],
    }])
    .unwrap()
    .lut(64);
    let crop = CropBox::new([2, 1, 3], [9, 7, 6], field.grid().dims()).unwrap();
    let (lo, hi) = crop.world(field.grid());
    let cam = Camera::default_view(field.grid(), 32, 32);
    for filter in [Filter::Nearest, Filter::Trilinear] {
        let s = RenderSettings {
            filter,
            early_termination: 1.0,
            clip: Clip {
                crop: Some(crop),
                ..Clip::default()
            },
            ..RenderSettings::default()
        };
        let mut images = vec![draw(&field, &lut, &cam, &s)];
        if filter == Filter::Trilinear {
            images.push(fast(&field, &lut, &cam, &s));
        }
        for img in images {
            let mut inside = 0;
            for y in 0..cam.height {
                for x in 0..cam.width {
                    let expected = match cam.ray(x, y).box_interval(lo, hi) {
                        Some((t0, t1)) => {
                            inside += 1;
                            let t = (1.0f32 - alpha).powf((t1 - t0) / field.grid().delta0());
                            Vec3::from_array(rgb) * (1.0 - t)
                        }
                        None => Vec3::ZERO,
                    };
                    let got = img.get(x, y);
                    assert!(
                        (got - expected).abs().max_element() < 1e-5,
                        "{filter:?} ({x}, {y}): {got} vs {expected}"
                    );
                }
            }
            assert!(inside > 100, "{inside} rays meet the box");
        }
    }
}

/// Renders `field` cropped to `lo`–`hi` on an axis view (one ray per node column) with `s`,
/// checks that the pixels over the box are the image of the cropped data alone, within `tol`,
/// and the rest the background, and returns the cropped settings, camera and image.
fn cropped_is_the_cropped_data(
    field: &ScalarField,
    lut: &Lut,
    (lo, hi): ([usize; 3], [usize; 3]),
    s: &RenderSettings,
    tol: f32,
) -> (RenderSettings, Camera, Image) {
    let dims = field.grid().dims();
    let crop = CropBox::new(lo, hi, dims).unwrap();
    let sub_dims = [hi[0] - lo[0] + 1, hi[1] - lo[1] + 1, hi[2] - lo[2] + 1];
    let sub = ScalarField::from_fn(sub_dims, field.grid().spacing(), |i, j, k| {
        field.at(i + lo[0], j + lo[1], k + lo[2])
    })
    .unwrap();
    let cropped = RenderSettings {
        clip: Clip {
            crop: Some(crop),
            ..Clip::default()
        },
        ..*s
    };
    let cam = Camera::voxel_columns(AxisView::PosZ, dims, field.grid().spacing());
    let sub_cam = Camera::voxel_columns(AxisView::PosZ, sub_dims, sub.grid().spacing());
    let whole = draw(field, lut, &cam, &cropped);
    let part = draw(&sub, lut, &sub_cam, s);
    assert!(
        part.pixels
            .iter()
            .any(|p| (*p - s.background).max_element() > 0.1),
        "a blank image of the cropped data proves nothing"
    );
    let (h, sub_h) = (dims[1] as u32, sub_dims[1] as u32);
    let mut checked = 0;
    for j in 0..dims[1] {
        for i in 0..dims[0] {
            // Row 0 is the top: node row j is pixel row h − 1 − j.
            let got = whole.get(i as u32, h - 1 - j as u32);
            let inside = (lo[0]..=hi[0]).contains(&i) && (lo[1]..=hi[1]).contains(&j);
            let expected = if inside {
                part.get((i - lo[0]) as u32, sub_h - 1 - (j - lo[1]) as u32)
            } else {
                s.background
            };
            assert!(
                (got - expected).abs().max_element() < tol,
                "{:?} {:?}, column ({i}, {j}): {got} vs {expected}",
                s.mode,
                s.filter
            );
            checked += usize::from(inside);
        }
    }
    assert_eq!(checked, sub_dims[0] * sub_dims[1]);
    (cropped, cam, whole)
}

/// The MIP of a cropped volume equals the MIP of the cropped data, on an axis view: the
/// pixels over the box are the sub-volume's image, the rest the background. Tolerance 1e-6:
/// the same samples, positions offset by the box's corner.
#[test]
fn mip_of_a_cropped_volume_is_the_mip_of_the_cropped_data() {
    let field = ml();
    let lut = preset("ramp").unwrap().lut(256);
    let s = RenderSettings {
        mode: Mode::Mip,
        background: Vec3::new(0.0, 0.0, 0.3),
        ..RenderSettings::default()
    };
    let (cropped, cam, whole) =
        cropped_is_the_cropped_data(&field, &lut, ([3, 2, 4], [14, 12, 17]), &s, 1e-6);
    assert_eq!(
        fast(&field, &lut, &cam, &cropped).pixels,
        whole.pixels,
        "the fast path's MIP is exact"
    );
}

/// Cropping a varying volume composites what the cropped data alone composites, on an axis
/// view, for the nearest and trilinear filters, unshaded, on the reference and (trilinear)
/// the fast path: the interval is clipped before sampling, so the samples are the cropped
/// data's. The step of 0.4 Δ₀ puts no sample halfway between nodes, where the nearest filter
/// would round either way. Tolerances: 1e-5 for the reference (positions offset by the box's
/// corner round differently in f32), 2/255 for the fast path (its corrected table,
/// tests/fast.rs).
#[test]
fn composite_of_a_cropped_volume_is_the_composite_of_the_cropped_data() {
    let field = ml();
    let lut = preset("spectrum").unwrap().lut(1024);
    for filter in [Filter::Nearest, Filter::Trilinear] {
        let s = RenderSettings {
            filter,
            step: 0.4,
            background: Vec3::new(0.0, 0.0, 0.3),
            ..RenderSettings::default()
        };
        let (cropped, cam, whole) =
            cropped_is_the_cropped_data(&field, &lut, ([3, 2, 4], [14, 12, 17]), &s, 1e-5);
        if filter == Filter::Trilinear {
            let d = max_diff(&fast(&field, &lut, &cam, &cropped), &whole);
            assert!(d <= 2.0 / 255.0, "fast path: {d}");
        }
    }
}

/// The plane keeps N·x ≤ D: with the plane through the middle of the box, the half of the
/// image looking at the cut-away half shows less, and a ray wholly on the cut side is the
/// background. With a cap, a ray entering through the plane into the opaque constant volume
/// shows the TF's colour there, exactly.
#[test]
fn the_plane_and_its_cap() {
    let field = ScalarField::from_fn([9, 9, 9], Vec3::ONE, |_, _, _| 0.5).unwrap();
    let rgb = [0.2, 0.6, 0.9];
    let lut = TransferFunction::new(vec![ControlPoint {
        s: 0.0,
        rgba: [rgb[0], rgb[1], rgb[2], 0.3],
    }])
    .unwrap()
    .lut(64);
    // Rays along +z; keep z ≥ 5 (−z ≤ −5) of the box's 0…8: rays cross 3 units, not 8, and
    // enter through the plane.
    let cam = Camera::voxel_columns(AxisView::NegZ, [9, 9, 9], Vec3::ONE);
    assert_eq!(cam.forward, Vec3::Z);
    let plane = ClipPlane::new(-Vec3::Z, -5.0).unwrap();
    let s = RenderSettings {
        early_termination: 1.0,
        clip: Clip {
            plane: Some(plane),
            ..Clip::default()
        },
        ..RenderSettings::default()
    };
    let img = draw(&field, &lut, &cam, &s);
    let t = 0.7f32.powf(3.0);
    for p in &img.pixels {
        assert!(
            (*p - Vec3::from_array(rgb) * (1.0 - t)).abs().max_element() < 1e-5,
            "{p}"
        );
    }
    assert_eq!(fast(&field, &lut, &cam, &s).pixels.len(), img.pixels.len());
    assert!(max_diff(&fast(&field, &lut, &cam, &s), &img) < 1e-5);
    // The cap: every ray enters through the plane (z = 5), so every pixel is the TF colour.
    let capped = RenderSettings {
        clip: Clip {
            cap: true,
            ..s.clip
        },
        ..s
    };
    for img in [
        draw(&field, &lut, &cam, &capped),
        fast(&field, &lut, &cam, &capped),
    ] {
        for p in &img.pixels {
            assert!(
                (*p - Vec3::from_array(rgb)).abs().max_element() < 1e-6,
                "{p}"
            );
        }
    }
    // Everything cut: the background.
    let gone = RenderSettings {
        clip: Clip {
            plane: Some(ClipPlane::new(-Vec3::Z, -9.0).unwrap()),
            ..Clip::default()
        },
        ..s
    };
    assert!(
        draw(&field, &lut, &cam, &gone)
            .pixels
            .iter()
            .all(|&p| p == Vec3::ZERO)
    );
}

/// The window/level TF equals the equivalent piecewise-linear TF — grey and opacity 0 up to
/// C − W/2, rising linearly to 1 at C + W/2 — at every s (tolerance 1e-6, f32) and in a
/// render (the same LUT entries, so the same image); its file records the window and reads
/// back the same TF.
#[test]
fn window_level_is_the_equivalent_piecewise_linear_tf() {
    for (c, w) in [(0.5, 0.2), (0.1, 0.5), (0.9, 0.6), (0.5, 3.0), (0.3, 1e-3)] {
        let tf = TransferFunction::window(Window {
            centre: c,
            width: w,
        })
        .unwrap();
        let (lo, hi) = (c - w / 2.0, c + w / 2.0);
        let v = |s: f32| ((s - lo) / (hi - lo)).clamp(0.0, 1.0);
        let mut points = vec![ControlPoint {
            s: 0.0,
            rgba: [v(0.0); 4],
        }];
        for s in [lo, hi] {
            if s > 0.0 && s < 1.0 {
                points.push(ControlPoint { s, rgba: [v(s); 4] });
            }
        }
        points.push(ControlPoint {
            s: 1.0,
            rgba: [v(1.0); 4],
        });
        let by_hand = TransferFunction::new(points).unwrap();
        // The ramp's slope is 1/W: an f32 rounding of s or of the window's ends moves v by
        // its size over W, so the tolerance scales with 1/W.
        let tol = 1e-6 * (1.0 / w).max(1.0);
        for i in 0..=1000 {
            let s = i as f32 / 1000.0;
            use dvrlab::classification::Classify;
            let (a, b) = (tf.classify(s), by_hand.classify(s));
            assert!(
                (a - b).abs().max_element() <= tol,
                "C {c}, W {w}, s {s}: {a} vs {b}"
            );
            // The closed form, all four channels: grey = opacity = v(s).
            assert!(
                (a - glam::Vec4::splat(v(s))).abs().max_element() <= 10.0 * tol,
                "C {c}, W {w}, s {s}: {a}, not grey = opacity = {}",
                v(s)
            );
        }
        let field = ml();
        let cam = Camera::default_view(field.grid(), 24, 24);
        let s = RenderSettings::default();
        // The same TF up to the rounding of its control points' values.
        let d = max_diff(
            &draw(&field, &tf.lut(1024), &cam, &s),
            &draw(&field, &by_hand.lut(1024), &cam, &s),
        );
        assert!(d <= 10.0 * tol, "C {c}, W {w}: the renders differ by {d}");
        let json = tf.to_json();
        assert!(
            json.contains("\"window\"") && !json.contains("\"points\""),
            "{json}"
        );
        let again = TransferFunction::from_json(&json, None).unwrap();
        assert_eq!(again, tf);
        // An edited window TF is a plain one: its file records the edit.
        let mut edited = tf.clone();
        edited.move_point(0, 0.0, 0.5);
        assert_eq!(edited.window_of(), None);
        let json = edited.to_json();
        assert!(
            json.contains("\"points\"") && !json.contains("\"window\""),
            "{json}"
        );
        assert_eq!(TransferFunction::from_json(&json, None).unwrap(), edited);
    }
    for (c, w) in [
        (0.5, 0.0),
        (0.5, -1.0),
        (f32::NAN, 0.2),
        (0.5, f32::INFINITY),
    ] {
        assert!(
            TransferFunction::window(Window {
                centre: c,
                width: w,
            })
            .is_err(),
            "C {c}, W {w}"
        );
    }
}

/// The GPU slicer discards the fragments the CPU clips: with a crop box and a plane, the 3-D
/// slicer and the CPU sampling the same planes agree within the slicer's parity tolerance
/// (mean ≤ 0.25/255, p99 ≤ 1.5/255; see tests/gpu.rs for why), and the clipped image differs
/// from the unclipped one (the clip is not a no-op).
#[cfg(feature = "gpu")]
#[test]
fn cpu_and_gpu_clip_the_same_pixels() {
    use dvrlab::gpu::{SliceSettings, Target, render_slices};
    use dvrlab::render::Classification;
    use dvrlab::slicing::{SlicePlanes, Slicing};
    use dvrlab::traversal::Order;
    let Some(gpu) = support::gpu() else {
        return;
    };
    let field = dvrlab::synthetic::marschner_lobb_field(41);
    let g = field.grid();
    let lut = preset("spectrum").unwrap().lut(1024);
    let cam = Camera::default_view(g, 96, 96);
    let clip = Clip {
        crop: Some(CropBox::new([4, 0, 6], [36, 30, 40], g.dims()).unwrap()),
        plane: Some(ClipPlane::new(Vec3::new(1.0, 1.0, 0.5), 45.0).unwrap()),
        cap: false,
    };
    let slices = 90;
    // Both slicers share the fragment shader's discard: the 3-D (view-aligned) and the 2-D
    // (axis-aligned stacks) one.
    for slicing in [Slicing::ViewAligned, Slicing::AxisAligned] {
        let settings = |clip: Clip| SliceSettings {
            slicing,
            slices,
            filter: Filter::Trilinear,
            classification: Classification::Post,
            order: Order::FrontToBack,
            background: Vec3::new(0.1, 0.1, 0.2),
            target: Target::Float,
            clip,
            shading: None,
            gradient: Default::default(),
            shadows: false,
        };
        let cpu = |clip: Clip| {
            let s = RenderSettings {
                background: Vec3::new(0.1, 0.1, 0.2),
                early_termination: 1.0,
                planes: Some(SlicePlanes::new(
                    slicing,
                    &cam,
                    g.box_max(),
                    g.dims(),
                    slices,
                )),
                clip,
                ..RenderSettings::default()
            };
            draw(&field, &lut, &cam, &s)
        };
        let (gpu_img, _) = render_slices(&gpu, &field, &lut, &cam, &settings(clip)).unwrap();
        let cpu_img = cpu(clip);
        let d = gpu_img.difference_stats(&cpu_img).unwrap();
        let (mean, p99) = (d.mean, d.p99);
        println!(
            "{slicing:?}, clipped, GPU vs CPU planes: mean {mean:.3}/255, p99 {p99:.3}/255"
        );
        assert!(
            mean <= 0.25 && p99 <= 1.5,
            "{slicing:?}: mean {mean}, p99 {p99}"
        );
        let unclipped = cpu(Clip::default());
        assert!(
            max_diff(&unclipped, &cpu_img) > 0.1,
            "{slicing:?}: the clip must change the image"
        );
    }
}
