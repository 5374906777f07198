//! The CPU ray caster against closed forms, its conventions (axis views, grazing rays, voxel
//! centres), the NaN policy, golden images and the real data sets.

use dvrlab::camera::{AxisView, Camera, DEFAULT_VIEW, Projection, View};
use dvrlab::classification::{ControlPoint, DEFAULT_PRESET, TransferFunction, preset};
use dvrlab::io::{self, Endian, LoadOptions, RawLayout, VolumeSpec};
use dvrlab::reconstruction::Filter;
use dvrlab::render::{Image, RenderSettings, render};
use dvrlab::volume::{ScalarField, VoxelType};
use glam::Vec3;
use std::path::{Path, PathBuf};

fn constant_tf(rgb: [f32; 3], alpha: f32) -> TransferFunction {
    TransferFunction::new(vec![ControlPoint {
        s: 0.0,
        rgba: [rgb[0], rgb[1], rgb[2], alpha],
    }])
    .unwrap()
}

fn axis_camera(field: &ScalarField, axis: AxisView) -> Camera {
    Camera::voxel_columns(axis, field.grid().dims(), field.grid().spacing())
}

fn draw(
    field: &ScalarField,
    tf: &TransferFunction,
    cam: &Camera,
    settings: &RenderSettings,
) -> Image {
    render(field, tf, cam, settings, &|_| {}).0
}

/// A homogeneous slab integrates exactly at any step, including steps that do not divide
/// the slab (the last segment is shorter and corrected for its own length): the pixel is
/// rgb·(1 − (1−α)^(L/Δ₀)) + (1−α)^(L/Δ₀)·I₀. Tolerance 1e-5: f32 powf over ≤ 60 segments.
#[test]
fn homogeneous_slab_matches_closed_form() {
    let spacing = Vec3::new(1.0, 1.0, 0.5);
    let field = ScalarField::from_fn([4, 5, 9], spacing, |_, _, _| 0.5).unwrap();
    let (rgb, alpha, i0) = ([0.9, 0.5, 0.2], 0.3, Vec3::new(0.1, 0.2, 0.3));
    let tf = constant_tf(rgb, alpha);
    let length = 8.0 * 0.5; // (nz − 1)·sz, looking along z
    let t = (1.0f32 - alpha).powf(length / 0.5);
    let expected = Vec3::from_array(rgb) * (1.0 - t) + t * i0;
    for step in [0.5, 0.7, 1.0, 3.0, 10.0] {
        for rule in dvrlab::integral::Rule::ALL {
            let settings = RenderSettings {
                step,
                background: i0,
                rule,
                ..RenderSettings::default()
            };
            let img = draw(&field, &tf, &axis_camera(&field, AxisView::PosZ), &settings);
            for p in &img.pixels {
                assert!(
                    (*p - expected).abs().max_element() < 1e-5,
                    "step {step}: {p} vs {expected}"
                );
            }
        }
    }
}

/// Grazing rays (the outermost pixel columns of an axis view lie on the box faces) are
/// inside, and nothing is NaN: every pixel of a constant volume is the same.
#[test]
fn grazing_rays_are_inside() {
    let field =
        ScalarField::from_fn([6, 7, 8], Vec3::new(1.0, 2.0, 0.5), |_, _, _| 0.5).unwrap();
    let tf = constant_tf([1.0, 1.0, 1.0], 0.2);
    for axis in AxisView::ALL {
        let img = draw(
            &field,
            &tf,
            &axis_camera(&field, axis),
            &RenderSettings::default(),
        );
        let first = img.pixels[0];
        assert!(
            first.x > 0.1,
            "{}: the corner pixel missed the box",
            axis.name()
        );
        for p in &img.pixels {
            assert!(
                p.is_finite() && (*p - first).abs().max_element() < 1e-5,
                "{}",
                axis.name()
            );
        }
    }
}

/// An axis view at `--size voxels` and step 1 along the axis of smallest spacing samples node
/// centres exactly, so nearest and trilinear give the same image (1e-5: f32 positions).
#[test]
fn axis_view_at_step_one_samples_nodes() {
    let field = ScalarField::from_fn([5, 6, 7], Vec3::new(1.0, 1.5, 1.0), |i, j, k| {
        ((i * 7 + j * 3 + k * 5) % 11) as f32 / 10.0
    })
    .unwrap();
    let tf = preset("ramp").unwrap();
    for axis in [
        AxisView::PosZ,
        AxisView::NegZ,
        AxisView::PosX,
        AxisView::NegX,
    ] {
        let cam = axis_camera(&field, axis);
        let s = |filter| RenderSettings {
            step: 1.0,
            filter,
            ..RenderSettings::default()
        };
        let a = draw(&field, &tf, &cam, &s(Filter::Nearest));
        let b = draw(&field, &tf, &cam, &s(Filter::Trilinear));
        let max = a.max_difference(&b).unwrap();
        assert!(max < 1e-5, "{}: {max}", axis.name());
        assert!(
            a.pixels.iter().any(|p| p.x > 0.05),
            "a blank image proves nothing"
        );
    }
}

/// Axis views are never mirrored: a bright corner at high x, y, z shows in the quadrant the
/// conventions name (from +z right = +x, up = +y; from −z right = −x; …).
#[test]
fn axis_views_put_the_corner_where_the_conventions_say() {
    let n = 8;
    let field = ScalarField::from_fn([n, n, n], Vec3::ONE, |i, j, k| {
        if i >= 6 && j >= 6 && k >= 6 { 1.0 } else { 0.0 }
    })
    .unwrap();
    let tf = TransferFunction::new(vec![
        ControlPoint {
            s: 0.5,
            rgba: [0.0; 4],
        },
        ControlPoint {
            s: 0.5,
            rgba: [1.0, 1.0, 1.0, 1.0],
        },
    ])
    .unwrap();
    // (view, corner appears on the right?, corner appears at the top?)
    let cases = [
        (AxisView::PosZ, true, true),
        (AxisView::NegZ, false, true),
        (AxisView::PosX, true, true),
        (AxisView::NegX, false, true),
        (AxisView::PosY, false, true),
        (AxisView::NegY, true, true),
    ];
    for (axis, right, top) in cases {
        let img = draw(
            &field,
            &tf,
            &axis_camera(&field, axis),
            &RenderSettings::default(),
        );
        let (w, h) = (img.width, img.height);
        let x = if right { w - 1 } else { 0 };
        let y = if top { 0 } else { h - 1 };
        assert!(
            img.get(x, y).x > 0.5,
            "{}: corner not at ({x},{y})",
            axis.name()
        );
        assert!(
            img.get(w - 1 - x, h - 1 - y).x < 0.01,
            "{}: opposite corner lit",
            axis.name()
        );
    }
}

/// NaN and infinite voxels are empty: the image stays finite, and a ray through NaN voxels
/// only (nearest filter) shows the background.
#[test]
fn nan_voxels_are_empty() {
    let field = ScalarField::from_fn([4, 4, 4], Vec3::ONE, |i, j, _| {
        if i == 0 && j == 0 { f32::NAN } else { 0.5 }
    })
    .unwrap();
    let tf = constant_tf([1.0, 0.0, 0.0], 0.5);
    let i0 = Vec3::new(0.0, 0.0, 1.0);
    let settings = RenderSettings {
        filter: Filter::Nearest,
        background: i0,
        ..RenderSettings::default()
    };
    let img = draw(&field, &tf, &axis_camera(&field, AxisView::PosZ), &settings);
    assert!(img.pixels.iter().all(|p| p.is_finite()));
    // Pixel (0, bottom row) looks down the column i = 0, j = 0.
    assert_eq!(img.get(0, 3), i0);
    // Elsewhere three unit lengths of α = 0.5: 1 − 0.5³ = 0.875 of red (f32: 1e-5).
    assert!(
        (img.get(3, 0) - Vec3::new(0.875, 0.0, 0.125))
            .abs()
            .max_element()
            < 1e-5
    );
}

/// Orbit views fit the box: a fully opaque volume leaves the image border at the background
/// and covers the centre, for perspective and orthographic projections alike.
#[test]
fn orbit_views_fit_the_box() {
    let field =
        ScalarField::from_fn([10, 20, 5], Vec3::new(1.0, 1.0, 2.0), |_, _, _| 0.5).unwrap();
    let tf = constant_tf([1.0, 1.0, 1.0], 1.0);
    let g = field.grid();
    for projection in [Projection::Perspective, Projection::Orthographic] {
        for (az, el) in [(30.0, 20.0), (0.0, 0.0), (135.0, -60.0), (10.0, 90.0)] {
            let cam = Camera::fit(
                View::Orbit {
                    azimuth: az,
                    elevation: el,
                },
                projection,
                g.box_max(),
                g.spacing(),
                48,
                32,
            );
            let img = draw(&field, &tf, &cam, &RenderSettings::default());
            for x in 0..48 {
                assert_eq!(img.get(x, 0), Vec3::ZERO, "{projection:?} {az} {el}");
                assert_eq!(img.get(x, 31), Vec3::ZERO, "{projection:?} {az} {el}");
            }
            assert!(img.get(24, 16).x > 0.99);
        }
    }
}

// ---- Golden images ---------------------------------------------------------------------

/// Compares against `tests/images/core/NAME.png` within ±1 of 255 per channel (f32 exp and
/// powf differ across platforms by an ulp or two, which can flip one rounding). With
/// UPDATE_GOLDENS=1 the golden is (re)written; on failure NAME.new.png and NAME.diff.png
/// are written beside it (git-ignored).
fn assert_golden(name: &str, img: &Image) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/images/core");
    let path = dir.join(format!("{name}.png"));
    let actual = img.to_rgb8();
    // An image that is nearly one flat black would pass against a broken golden.
    let lit = actual
        .pixels()
        .filter(|p| p.0.iter().any(|&c| c > 16))
        .count();
    assert!(
        lit > (actual.width() * actual.height() / 20) as usize,
        "{name}: the image is nearly black"
    );
    if std::env::var_os("UPDATE_GOLDENS").is_some() {
        std::fs::create_dir_all(&dir).unwrap();
        actual.save(&path).unwrap();
        return;
    }
    let golden = image::open(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (UPDATE_GOLDENS=1 writes it)", path.display()))
        .to_rgb8();
    assert_eq!(golden.dimensions(), actual.dimensions(), "{name}: size");
    let mut worst = 0u8;
    let diff = image::RgbImage::from_fn(actual.width(), actual.height(), |x, y| {
        let (a, g) = (actual.get_pixel(x, y), golden.get_pixel(x, y));
        let d = image::Rgb([0, 1, 2].map(|c| a[c].abs_diff(g[c])));
        worst = worst.max(d[0]).max(d[1]).max(d[2]);
        image::Rgb(d.0.map(|v| v.saturating_mul(32)))
    });
    if worst > 1 {
        actual.save(dir.join(format!("{name}.new.png"))).unwrap();
        diff.save(dir.join(format!("{name}.diff.png"))).unwrap();
        panic!(
            "{name}: a channel differs by {worst}/255 from the golden (see {name}.diff.png)"
        );
    }
}

fn ml_field() -> ScalarField {
    let (v, _) = io::load(&VolumeSpec::MarschnerLobb(41), &LoadOptions::default()).unwrap();
    v.normalized(None).unwrap()
}

#[test]
fn golden_marschner_lobb_default_view() {
    let field = ml_field();
    let g = field.grid();
    let cam = Camera::default_view(g, 128, 128);
    let tf = preset(DEFAULT_PRESET).unwrap().lut(1024);
    let img = render(&field, &tf, &cam, &RenderSettings::default(), &|_| {}).0;
    assert_golden("marschner-lobb-default", &img);
}

#[test]
fn golden_marschner_lobb_plus_z_catmull_rom_peak() {
    let field = ml_field();
    let tf = preset("peak").unwrap().lut(1024);
    let settings = RenderSettings {
        filter: Filter::CatmullRom,
        step: 0.25,
        ..RenderSettings::default()
    };
    let g = field.grid();
    let cam = Camera::fit(
        View::Axis(AxisView::PosZ),
        Projection::Orthographic,
        g.box_max(),
        g.spacing(),
        128,
        128,
    );
    let img = render(&field, &tf, &cam, &settings, &|_| {}).0;
    assert_golden("marschner-lobb-plus-z-catmull-rom-peak", &img);
}

// ---- Real data -------------------------------------------------------------------------

/// A file of the repository's `data/`.
fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join(name)
}

/// Every file in data/ loads with the dims, type and value range its README gives, and
/// renders to an image that is neither blank nor saturated.
#[test]
fn data_files_load_and_render() {
    let raw = RawLayout {
        dims: [100, 100, 50],
        voxel_type: VoxelType::F32,
        endian: Endian::Big,
        spacing: Vec3::splat(20.0),
        header_bytes: 0,
    };
    // (file, raw layout, dims, type, (min, max) from the README, TF)
    type Case = (
        &'static str,
        Option<RawLayout>,
        [usize; 3],
        VoxelType,
        (f64, f64),
        &'static str,
    );
    let cases: [Case; 5] = [
        (
            "engine.nrrd",
            None,
            [256, 256, 128],
            VoxelType::U8,
            (0.0, 255.0),
            "ct",
        ),
        (
            "vtk_headsq.nrrd",
            None,
            [64, 64, 93],
            VoxelType::U16,
            (0.0, 3926.0),
            "ct",
        ),
        (
            "itk_t1_head.nii.gz",
            None,
            [128, 128, 62],
            VoxelType::I16,
            (0.0, 255.0),
            "ct",
        ),
        (
            "mitgcm_global_ocean_theta.nrrd",
            None,
            [90, 40, 15],
            VoxelType::F32,
            (-2.64, 30.44),
            "spectrum",
        ),
        (
            "mitgcm_deep_convection_T_100x100x50_float32_be.bin",
            Some(raw),
            [100, 100, 50],
            VoxelType::F32,
            (19.934, 20.007),
            "spectrum",
        ),
    ];
    for (file, raw, dims, ty, (lo, hi), tf) in cases {
        let path = data(file);
        let (v, _) = io::load(
            &VolumeSpec::File(path.clone()),
            &LoadOptions {
                raw,
                ..LoadOptions::default()
            },
        )
        .unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(v.grid().dims(), dims, "{file}");
        assert_eq!(v.voxel_type(), ty, "{file}");
        let st = v.stats();
        // The README rounds to the shown digits: half a unit of the last digit.
        let tol = if hi - lo < 1.0 { 5e-4 } else { 5e-3 };
        assert!(
            st.min >= lo - tol
                && st.min <= lo + tol.max(1.0)
                && (st.max - hi).abs() <= tol.max((hi - lo) * 1e-3),
            "{file}: {st:?}"
        );
        let field = v.normalized(None).unwrap();
        let g = field.grid();
        let cam = Camera::default_view(g, 64, 64);
        let img = render(
            &field,
            &preset(tf).unwrap().lut(1024),
            &cam,
            &RenderSettings::default(),
            &|_| {},
        )
        .0;
        let lit = img.pixels.iter().filter(|p| p.max_element() > 0.05).count();
        assert!(
            lit > 64 * 64 / 20 && lit < 64 * 64,
            "{file}: {lit} lit pixels"
        );
    }
}

/// `data:NAME` loads the file of data/ — the head from its compiled-in copy — with the same
/// values as the file itself.
#[test]
fn data_specs_load_the_files_of_data() {
    for name in ["vtk_headsq.nrrd", "mitgcm_global_ocean_theta.nrrd"] {
        let options = LoadOptions::default();
        let (by_path, _) = io::load(&VolumeSpec::File(data(name)), &options).unwrap();
        let spec = VolumeSpec::parse(&format!("data:{name}")).unwrap();
        let (by_name, info) = io::load(&spec, &options).unwrap();
        assert_eq!(by_name.grid().dims(), by_path.grid().dims(), "{name}");
        assert!(by_name.values() == by_path.values(), "{name}");
        let compiled_in = info.format.contains("compiled in");
        assert_eq!(
            compiled_in,
            name == dvrlab::data::HEAD,
            "{name}: {}",
            info.format
        );
    }
}

/// A homogeneous slab whose every node is `s` = 0.5, under a white TF of constant α.
fn slab(dims: [usize; 3], alpha: f32) -> (ScalarField, dvrlab::classification::Lut) {
    let field = ScalarField::from_fn(dims, Vec3::ONE, |_, _, _| 0.5).unwrap();
    let point = |s| ControlPoint {
        s,
        rgba: [1.0, 1.0, 1.0, alpha],
    };
    let tf = TransferFunction::new(vec![point(0.0), point(1.0)]).unwrap();
    (field, tf.lut(1024))
}

/// The transmittance image of `field` (absorption only on white, early termination off).
fn transmittance(
    field: &ScalarField,
    lut: &dvrlab::classification::Lut,
    cam: &Camera,
    planes: Option<dvrlab::slicing::SlicePlanes>,
) -> Image {
    let settings = RenderSettings {
        mode: dvrlab::traversal::Mode::Absorption,
        background: Vec3::ONE,
        early_termination: 1.0,
        planes,
        ..RenderSettings::default()
    };
    render(field, lut, cam, &settings, &|_| {}).0
}

/// Slicing counts the slab it crosses, no more: a homogeneous slab L deep seen along z lets
/// through e^(−kL), k = −ln(1 − α)/Δ₀, within 10⁻³ (f32 powers over up to 82 planes), on
/// the axis-aligned stack (its end planes at half weight: a stack of whole planes crosses one
/// spacing more, +2.5 % of optical depth at 41 nodes) with as many planes as slices and with
/// twice as many, on view-aligned planes, and on the ray caster's segments.
#[test]
fn slicing_crosses_a_slab_as_deep_as_it_is() {
    use dvrlab::slicing::{SlicePlanes, Slicing};
    for (nz, alpha) in [(5usize, 0.3f32), (41, 0.05), (12, 0.6)] {
        let (field, lut) = slab([3, 3, nz], alpha);
        let g = field.grid();
        let cam = axis_camera(&field, AxisView::PosZ);
        let exact = (1.0 - alpha as f64).powi(nz as i32 - 1);
        let planes = |slicing, count| {
            Some(SlicePlanes::new(
                slicing,
                &cam,
                g.box_max(),
                g.dims(),
                count,
            ))
        };
        let cases = [
            ("segments", None),
            ("axis planes", planes(Slicing::AxisAligned, nz as u32)),
            (
                "axis planes, twice as many",
                planes(Slicing::AxisAligned, 2 * nz as u32),
            ),
            ("view planes", planes(Slicing::ViewAligned, nz as u32 - 1)),
        ];
        for (name, planes) in cases {
            let t = transmittance(&field, &lut, &cam, planes).get(1, 1).x as f64;
            assert!(
                (t - exact).abs() < 1e-3,
                "{name}, {nz} nodes, α {alpha}: {t} vs {exact}"
            );
        }
    }
}

/// View-aligned planes cross a whole number of slabs: an oblique or perspective ray through
/// a homogeneous box meets m planes and counts m·Δ/|cos θ| of path where its path is ℓ, so
/// its optical depth errs by less than one plane's segment, k·Δ/|cos θ|. The planes are cut
/// from the box grown by the face margin (0.01 Δ₀ a side), which lengthens a crossing most
/// where the ray grazes a face: 5 % more allowed. Measured on the default orbit view of a
/// 21³ box at 41 planes: the largest error is 0.91 of one plane orthographic and 1.03 in
/// perspective, and the mean over the pixels 0.3, as m rounds ℓ both ways.
#[test]
fn view_planes_err_by_less_than_one_plane() {
    use dvrlab::slicing::{SlicePlanes, Slicing};
    let alpha = 0.05f32;
    let k = -(1.0 - alpha as f64).ln();
    let (field, lut) = slab([21, 21, 21], alpha);
    let g = field.grid();
    for projection in [Projection::Orthographic, Projection::Perspective] {
        let cam = Camera::fit(DEFAULT_VIEW, projection, g.box_max(), g.spacing(), 48, 48);
        let planes = SlicePlanes::new(Slicing::ViewAligned, &cam, g.box_max(), g.dims(), 41);
        let img = transmittance(&field, &lut, &cam, Some(planes));
        let (mut worst, mut sum, mut count) = (0.0f64, 0.0f64, 0usize);
        for py in 0..cam.height {
            for px in 0..cam.width {
                let ray = cam.ray(px, py);
                let Some((t0, t1)) = ray.box_interval(Vec3::ZERO, g.box_max()) else {
                    continue;
                };
                let path = (t1 - t0) as f64;
                if path < 1.0 {
                    continue; // corners: a ray that barely clips the box
                }
                let segment = planes.spacing as f64 / ray.dir.dot(planes.normal).abs() as f64;
                let tau = -(img.get(px, py).x as f64).ln();
                let error = (tau - k * path).abs() / (k * segment);
                worst = worst.max(error);
                (sum, count) = (sum + error, count + 1);
            }
        }
        let mean = sum / count as f64;
        println!("{projection:?}: worst {worst:.3}, mean {mean:.3} of one plane's depth");
        assert!(
            worst <= 1.05 && mean < 0.5,
            "{projection:?}: worst {worst}, mean {mean}"
        );
    }
}

// ---- Lessons 4–6 through the renderer ----------------------------------------------------

use dvrlab::illumination::{Light, Phong};
use dvrlab::integral::{Medium, PiecewiseConstant};
use dvrlab::render::{GUARD_WARNING, Shading, cast_ray};
use dvrlab::traversal::Mode;

/// Composite mode through a homogeneous slab is lesson 1's closed form: a TF opacity α over
/// Δ₀ is the absorption k = −ln(1 − α)/Δ₀ with emission q = k·rgb, and the exact
/// I(D) = I₀e^(−kL) + q(1 − e^(−kL))/k follows for each channel (1e-5: f32 against f64).
#[test]
fn composite_slab_equals_the_integral_closed_form() {
    let field = ScalarField::from_fn([3, 3, 11], Vec3::ONE, |_, _, _| 0.5).unwrap();
    let (rgb, alpha, i0) = ([0.2f32, 0.6, 0.9], 0.15f32, [0.5f32, 0.25, 0.0]);
    let tf = constant_tf(rgb, alpha);
    let k = -(1.0 - alpha as f64).ln();
    for step in [0.3, 1.0, 2.5] {
        let settings = RenderSettings {
            step,
            background: Vec3::from_array(i0),
            early_termination: 1.0,
            ..RenderSettings::default()
        };
        let img = draw(&field, &tf, &axis_camera(&field, AxisView::NegZ), &settings);
        for c in 0..3 {
            let medium =
                PiecewiseConstant::new(vec![0.0, 10.0], vec![k], vec![k * rgb[c] as f64])
                    .unwrap();
            let exact = medium.exact(i0[c] as f64);
            assert!(
                (img.get(1, 1)[c] as f64 - exact).abs() < 1e-5,
                "step {step}, channel {c}"
            );
        }
    }
}

/// The guard: on a constant volume no sample has a normal. Guard on, shading leaves the
/// classified colour, exactly as unshaded; guard off, the pixels are the warning colour,
/// never NaN.
#[test]
fn zero_gradient_guard() {
    let field = ScalarField::from_fn([5, 5, 5], Vec3::ONE, |_, _, _| 0.7).unwrap();
    let tf = preset(DEFAULT_PRESET).unwrap();
    let cam = axis_camera(&field, AxisView::PosX);
    let shaded = |guard| RenderSettings {
        shading: Some(Shading {
            phong: Phong::default(),
            light: Light::Headlight,
        }),
        gradient_guard: guard,
        ..RenderSettings::default()
    };
    let plain = draw(&field, &tf, &cam, &RenderSettings::default());
    assert_eq!(draw(&field, &tf, &cam, &shaded(true)).pixels, plain.pixels);
    let off = draw(&field, &tf, &cam, &shaded(false));
    assert!(off.pixels.iter().all(|p| *p == GUARD_WARNING));
}

/// Highlighting shows exactly where the guard acted: on a sphere quantized to 4 levels, whose
/// plateaus have zero gradients, the pixels the highlight changes are exactly the pixels the
/// guard-off render paints magenta (before a ray's first zero-gradient sample both renders do
/// the same work, so they reach it alike), and each is tinted halfway to magenta.
#[test]
fn highlight_marks_the_pixels_the_guard_saved() {
    let n = 24;
    let c = (n - 1) as f32 / 2.0;
    let field = ScalarField::from_fn([n, n, n], Vec3::ONE, |i, j, k| {
        let d = (Vec3::new(i as f32, j as f32, k as f32) - Vec3::splat(c)).length() / c;
        ((1.0 - d).clamp(0.0, 1.0) * 3.0).round() / 3.0
    })
    .unwrap();
    let tf = preset(DEFAULT_PRESET).unwrap();
    let cam = Camera::default_view(field.grid(), 64, 64);
    let shaded = |guard, highlight_guarded| RenderSettings {
        shading: Some(Shading {
            phong: Phong::default(),
            light: Light::Headlight,
        }),
        gradient_guard: guard,
        highlight_guarded,
        ..RenderSettings::default()
    };
    let on = draw(&field, &tf, &cam, &shaded(true, false));
    let lit = draw(&field, &tf, &cam, &shaded(true, true));
    let off = draw(&field, &tf, &cam, &shaded(false, false));
    let mut saved = 0;
    for i in 0..on.pixels.len() {
        let changed = lit.pixels[i] != on.pixels[i];
        assert_eq!(changed, off.pixels[i] == GUARD_WARNING, "pixel {i}");
        if changed {
            saved += 1;
            let want = on.pixels[i].lerp(GUARD_WARNING, 0.5);
            assert!((lit.pixels[i] - want).abs().max_element() < 1e-6);
        }
    }
    assert!(
        saved > 20 && saved < on.pixels.len() / 2,
        "{saved} pixels saved"
    );
}

/// A distance field s = |p − c|/(n − 1) and its iso-sphere of radius S·(n − 1): the error of
/// the first hit along the +z rays of one voxel column each, averaged over the hits.
fn first_hit_error(n: usize, step: f32, bisections: u32) -> f64 {
    let c = (n - 1) as f32 / 2.0;
    let field = ScalarField::from_fn([n, n, n], Vec3::ONE, |i, j, k| {
        (Vec3::new(i as f32, j as f32, k as f32) - Vec3::splat(c)).length() / (n - 1) as f32
    })
    .unwrap();
    let iso = 0.3f32;
    let r = iso * (n - 1) as f32;
    let cam = Camera::voxel_columns(AxisView::PosZ, field.grid().dims(), Vec3::ONE);
    let settings = RenderSettings {
        mode: Mode::Threshold { iso },
        step,
        bisections,
        ..RenderSettings::default()
    };
    let tf = constant_tf([1.0; 3], 1.0);
    let (mut sum, mut count) = (0.0, 0);
    for y in 0..cam.height {
        for x in 0..cam.width {
            let ray = cam.ray(x, y);
            let d2 = r * r - (ray.origin.x - c).powi(2) - (ray.origin.y - c).powi(2);
            // Rays near the silhouette graze the sphere; keep those well inside it.
            if d2 < (0.5 * r).powi(2) {
                continue;
            }
            let exact_z = c + d2.sqrt();
            let hit = cast_ray(&field, &tf, &ray, &settings, 1.0)
                .hit
                .expect("the ray crosses the sphere");
            let z = ray.origin.z - hit;
            // In units of the box size, so grids of different n compare.
            sum += ((z - exact_z) / (n - 1) as f32).abs() as f64;
            count += 1;
        }
    }
    sum / count as f64
}

/// The first-hit position error shrinks with the step (unrefined: the first sample past the
/// threshold, error O(Δ): at least halved from step 2 to 0.5), refining the crossing between
/// the bracketing samples shrinks it far more (to the reconstruction's error), and refining
/// the grid shrinks that further (trilinear error of a distance field ∝ h²/r).
#[test]
fn first_hit_error_shrinks() {
    let coarse = first_hit_error(17, 2.0, 0);
    let fine = first_hit_error(17, 0.5, 0);
    let refined = first_hit_error(17, 2.0, 12);
    let finer_grid = first_hit_error(33, 2.0, 12);
    println!(
        "step 2: {coarse:.2e}, step 0.5: {fine:.2e}, refined: {refined:.2e}, 33³: {finer_grid:.2e}"
    );
    assert!(fine < 0.5 * coarse, "{fine} vs {coarse}");
    assert!(refined < 0.5 * fine, "{refined} vs {fine}");
    assert!(finer_grid < 0.5 * refined, "{finer_grid} vs {refined}");
}

#[test]
fn golden_marschner_lobb_threshold_phong() {
    let field = ml_field();
    let g = field.grid();
    let cam = Camera::default_view(g, 128, 128);
    let settings = RenderSettings {
        mode: Mode::Threshold { iso: 0.5 },
        shading: Some(Shading {
            phong: Phong::default(),
            light: Light::Headlight,
        }),
        ..RenderSettings::default()
    };
    let img = render(
        &field,
        &preset("peak").unwrap().lut(1024),
        &cam,
        &settings,
        &|_| {},
    )
    .0;
    assert_golden("marschner-lobb-threshold-phong", &img);
}

#[test]
fn golden_marschner_lobb_mip_jittered() {
    let field = ml_field();
    let g = field.grid();
    let cam = Camera::fit(
        DEFAULT_VIEW,
        Projection::Orthographic,
        g.box_max(),
        g.spacing(),
        128,
        128,
    );
    let settings = RenderSettings {
        mode: Mode::Mip,
        step: 1.5,
        jitter: Some(7),
        ..RenderSettings::default()
    };
    let img = render(
        &field,
        &preset(DEFAULT_PRESET).unwrap().lut(1024),
        &cam,
        &settings,
        &|_| {},
    )
    .0;
    assert_golden("marschner-lobb-mip-jittered", &img);
}

/// PSNR's closed forms: identical images are infinitely close, a constant offset of 0.1 in
/// every channel has MSE 0.01 and so 20 dB (1e-5: 0.35 − 0.25 is 0.1 only to f32 precision), values
/// are clamped to [0, 1] as the PNG shows them, and mismatched sizes are `None`; the largest
/// difference is the one pixel's.
#[test]
fn psnr_and_difference_images() {
    let grey = |v: f32, w: u32| Image {
        width: w,
        height: 2,
        pixels: vec![Vec3::splat(v); (w * 2) as usize],
    };
    let (a, b) = (grey(0.25, 3), grey(0.35, 3));
    assert_eq!(a.psnr(&a), Some(f64::INFINITY));
    let psnr = a.psnr(&b).unwrap();
    assert!((psnr - 20.0).abs() < 1e-5, "{psnr}");
    assert_eq!(grey(1.0, 3).psnr(&grey(7.0, 3)), Some(f64::INFINITY));
    assert_eq!(a.psnr(&grey(0.25, 4)), None);
    let d = a.difference(&b, 4.0).unwrap();
    assert!(
        d.pixels
            .iter()
            .all(|p| (*p - Vec3::splat(0.4)).abs().max_element() < 1e-6)
    );
    assert!(
        a.difference(&grey(0.0, 3), 10.0)
            .unwrap()
            .pixels
            .iter()
            .all(|p| *p == Vec3::ONE)
    );
    // The largest channel difference is unclamped (7 − 1 = 6), and only one pixel decides it.
    let mut c = grey(1.0, 3);
    c.pixels[4] = Vec3::new(1.0, 7.0, 1.0);
    assert_eq!(grey(1.0, 3).max_difference(&c), Some(6.0));
    assert_eq!(a.max_difference(&grey(0.25, 4)), None);
    // The statistics in 1/255: one channel of one pixel off by 6 among 18 values (so the
    // 99th percentile, the 18th value in order, is that one too).
    let d = grey(1.0, 3).difference_stats(&c).unwrap();
    assert_eq!((d.max, d.p99), (6.0 * 255.0, 6.0 * 255.0));
    assert!((d.mean - 6.0 * 255.0 / 18.0).abs() < 1e-3, "{d:?}");
    assert_eq!(a.difference_stats(&grey(0.25, 4)), None);
}
