//! The fuzz targets' checks, one function per target, shared with tests/fuzz_regressions.rs
//! (which replays every saved input through them on each `cargo test`). Each check must not
//! panic on any input; its asserts are the oracles.
#![allow(dead_code)]

use dvrlab::camera::{Camera, Projection, View};
use dvrlab::classification::{Classify, PRESETS, TransferFunction, preset};
use dvrlab::clipping::{Clip, ClipPlane, CropBox};
use dvrlab::illumination::{Light, Phong};
use dvrlab::integral::Rule;
use dvrlab::io::{self, Endian, LoadOptions, RawLayout, VolumeSpec};
use dvrlab::reconstruction::Filter;
use dvrlab::render::{Classification, RenderSettings, Shading};
use dvrlab::traversal::Mode;
use dvrlab::volume::{Volume, VoxelType};
use glam::Vec3;
use std::path::{Path, PathBuf};

/// A voxel budget small enough that every accepted input loads in microseconds: bigger
/// headers must be refused before anything is allocated.
pub const MAX_VOXELS: u64 = 1 << 12;

/// Writes `bytes` to this process's scratch file with extension `ext` and returns its path.
pub fn scratch(bytes: &[u8], ext: &str) -> PathBuf {
    let thread: String = format!("{:?}", std::thread::current().id())
        .chars()
        .filter(char::is_ascii_digit)
        .collect();
    let name = format!("dvrlab-fuzz-{}-{thread}.{ext}", std::process::id());
    let path = std::env::temp_dir().join(name);
    std::fs::write(&path, bytes).expect("the scratch file is writable");
    path
}

/// Loads `path` with `options`; an error must name the file, a volume must fill its grid and
/// survive normalisation, statistics and the fast path's block grid.
fn load_and_check(path: &Path, options: &LoadOptions) {
    let spec = VolumeSpec::File(path.to_path_buf());
    match io::load(&spec, options) {
        Err(e) => {
            let message = e.to_string();
            assert!(
                message.contains(&*path.to_string_lossy()),
                "the error names the file: {message}"
            );
        }
        Ok((volume, _)) => {
            let dims = volume.grid().dims();
            assert!(dims.iter().product::<usize>() as u64 <= options.max_voxels);
            assert_eq!(volume.values().len(), dims.iter().product::<usize>());
            let _ = volume.stats();
            if let Ok(field) = volume.normalized(None) {
                assert!(
                    field
                        .values()
                        .iter()
                        .all(|s| s.is_nan() || (0.0..=1.0).contains(s))
                );
                let _ = dvrlab::fast::Blocks::new(&field);
            }
        }
    }
}

/// NRRD headers and data (raw, gzip, detached files, skips) from arbitrary bytes.
pub fn nrrd(data: &[u8]) {
    let path = scratch(data, "nrrd");
    let options = LoadOptions {
        max_voxels: MAX_VOXELS,
        raw: None,
    };
    load_and_check(&path, &options);
}

/// NIfTI-1 files from arbitrary bytes; inputs that start with the gzip magic go through the
/// `.nii.gz` path.
pub fn nifti(data: &[u8]) {
    let ext = if data.starts_with(&[0x1f, 0x8b]) {
        "nii.gz"
    } else {
        "nii"
    };
    let path = scratch(data, ext);
    let options = LoadOptions {
        max_voxels: MAX_VOXELS,
        raw: None,
    };
    load_and_check(&path, &options);
}

const TYPES: [&str; 10] = [
    "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "float", "double",
];

/// Headerless raw files: the first bytes choose the layout (dims, type, byte order, spacing,
/// header bytes), the rest is the file.
pub fn raw(data: &[u8]) {
    let Some((head, body)) = data.split_first_chunk::<8>() else {
        return;
    };
    let Some(voxel_type) = VoxelType::from_name(TYPES[head[3] as usize % TYPES.len()]) else {
        return;
    };
    // Dims 0..=32 (a zero must be refused), spacings from 0 and −1 to 255 (bad ones refused).
    let spacing = |b: u8| if b == 255 { -1.0 } else { f32::from(b) / 16.0 };
    let layout = RawLayout {
        dims: [
            head[0] as usize % 33,
            head[1] as usize % 33,
            head[2] as usize % 33,
        ],
        voxel_type,
        endian: if head[4] & 1 == 0 {
            Endian::Little
        } else {
            Endian::Big
        },
        spacing: Vec3::new(spacing(head[5]), spacing(head[6]), 1.0),
        header_bytes: u64::from(head[7] % 16),
    };
    let path = scratch(body, "raw");
    let options = LoadOptions {
        max_voxels: MAX_VOXELS,
        raw: Some(layout),
    };
    load_and_check(&path, &options);
}

/// Transfer-function files (JSON) from arbitrary text: parsed or refused with a located
/// message; a parsed TF evaluates to colours and opacities in [0, 1] everywhere, NaN included,
/// and its lookup table agrees with it at the table's nodes and survives a round trip.
pub fn tf(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let tf = match TransferFunction::from_json(text, Some("fuzz.json")) {
        Ok(tf) => tf,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            return;
        }
    };
    let unit = |v: glam::Vec4| {
        v.is_finite() && v.cmpge(glam::Vec4::ZERO).all() && v.cmple(glam::Vec4::ONE).all()
    };
    for s in [f32::NAN, -1.0, 0.0, 0.25, 0.5, 1.0, 2.0, f32::INFINITY] {
        assert!(unit(tf.classify(s)), "{s}: {}", tf.classify(s));
    }
    let lut = tf.lut(17);
    for (i, v) in lut.entries().iter().enumerate() {
        assert!(unit(*v));
        let s = i as f32 / 16.0;
        assert!(
            (*v - tf.classify(s)).abs().max_element() < 1e-6,
            "entry {i}"
        );
    }
    let again = TransferFunction::from_json(&tf.to_json(), None).expect("its own file parses");
    assert_eq!(again.to_json(), tf.to_json());
}

/// The volume → image path on tiny random volumes: any voxel bits (NaN, ±∞, huge), any grid
/// of up to 5³ nodes with spacings from 1e-3 to 1e3, every mode, filter, rule and a range of
/// steps, views (the eye inside the box too), image sizes and clips (a crop box, a plane,
/// the cap; from the header bytes' spare high bits). The image must be finite and in
/// [0, 1]; where the fast path applies it must match the reference within its documented
/// bound (for composite the corrected table's interpolation: 4/255, or its 1/255 per Δ₀
/// over the box's diagonal where that is more; 1e-6 for MIP: positions rounded in voxel
/// rather than world coordinates).
pub fn render(data: &[u8]) {
    let Some((h, body)) = data.split_first_chunk::<14>() else {
        return;
    };
    // The grid and its values.
    let dims = [
        1 + h[0] as usize % 5,
        1 + h[1] as usize % 5,
        1 + h[2] as usize % 5,
    ];
    // Spacings 1/4 to 4 apart, at a scale from 1e-3 to 1e3 (larger anisotropy and tiny steps
    // are tests/edge_cases.rs's: they only make rays long, up to traversal::MAX_SEGMENTS).
    let ratios = [0.25, 1.0, 4.0];
    let scale = [1e-3, 1.0, 1e3][h[8] as usize % 3];
    let spacing = Vec3::new(
        ratios[h[3] as usize % 3],
        ratios[h[3] as usize / 3 % 3],
        ratios[h[3] as usize / 9 % 3],
    ) * scale;
    let n: usize = dims.iter().product();
    let values: Vec<f32> = (0..n)
        .map(|i| {
            body.get(4 * i..4 * i + 4)
                .map_or(0.0, |b| f32::from_le_bytes(b.try_into().unwrap()))
        })
        .collect();
    let Ok(volume) = Volume::new(dims, spacing, values, VoxelType::F32) else {
        return;
    };
    let Ok(field) = volume.normalized(None) else {
        return;
    };
    // The settings.
    let modes = [
        Mode::Composite,
        Mode::Composite,
        Mode::Mip,
        Mode::Minip,
        Mode::Average,
        Mode::Additive,
        Mode::Threshold { iso: 0.5 },
        Mode::ThresholdAccumulate { iso: 0.3 },
    ];
    let mode = modes[h[4] as usize % modes.len()];
    let steps = [0.05, 0.5, 1.0, 1.7, 3.0, 1e6, f32::INFINITY, 0.25];
    let flags = h[5];
    let settings = RenderSettings {
        step: steps[h[6] as usize % steps.len()],
        filter: Filter::ALL[h[7] as usize % 4],
        rule: Rule::ALL[h[7] as usize / 4 % 3],
        mode,
        shading: (flags & 1 != 0).then(|| Shading {
            phong: Phong::default(),
            light: Light::Headlight,
        }),
        gradient_guard: flags & 2 == 0,
        jitter: (flags & 4 != 0).then_some(u64::from(h[8])),
        background: if flags & 8 != 0 {
            Vec3::new(0.2, 0.4, 0.6)
        } else {
            Vec3::ZERO
        },
        early_termination: if flags & 16 != 0 { 1.0 } else { 0.99 },
        classification: if flags & 32 != 0 {
            Classification::Pre
        } else {
            Classification::Post
        },
        clip: clip(h[13] >> 3, h[10] >> 3, dims, field.grid().box_max()),
        ..RenderSettings::default()
    };
    let Some(tf) = preset(PRESETS[h[9] as usize % PRESETS.len()].name) else {
        return;
    };
    let lut = tf.lut(64 << (h[9] as usize / 16 % 5));
    // The camera: an orbit view, the eye moved inside the box on request.
    let size = 1 + u32::from(h[10] % 8);
    let mut camera = Camera::fit(
        View::Orbit {
            azimuth: f32::from(h[11]) * 360.0 / 256.0,
            elevation: f32::from(h[12]) * 180.0 / 256.0 - 90.0,
        },
        if flags & 64 != 0 {
            Projection::Orthographic
        } else {
            Projection::Perspective
        },
        field.grid().box_max(),
        spacing,
        size,
        1 + u32::from(h[13] % 8),
    );
    if flags & 128 != 0 {
        camera.eye = field.grid().box_max() * 0.37;
    }
    // The checks.
    let (reference, _) = dvrlab::render::render(&field, &lut, &camera, &settings, &|_| {});
    for p in &reference.pixels {
        assert!(
            p.is_finite() && p.cmpge(Vec3::ZERO).all() && p.cmple(Vec3::ONE).all(),
            "{p} from {dims:?} {spacing} {:?} {settings:?} {camera:?}",
            field.values()
        );
    }
    // The fast path is held to the reference on finite fields. With NaN (empty) voxels the
    // image is discontinuous in the sample positions — a sample within rounding of a NaN
    // cell's face is empty on one side and not on the other — and the fast path steps in
    // voxel coordinates where the reference steps in world ones (found by this fuzzer).
    if dvrlab::fast::supports(&settings) && field.non_finite() == 0 {
        let blocks = dvrlab::fast::Blocks::new(&field);
        let (fast, _) = dvrlab::fast::render(&field, &lut, &blocks, &camera, &settings)
            .expect("the fast path draws what `supports` accepts");
        // The corrected table's contract is TABLE_TOLERANCE per Δ₀ of ray, and a ray through
        // a homogeneous medium at the table's worst s adds it up over its whole length (found
        // by this fuzzer: 5.9/255 over a ray 64 Δ₀ long on spacings 1:4:16).
        let diagonal = field.grid().box_max().length() / field.grid().delta0();
        let table = dvrlab::fast::TABLE_TOLERANCE * diagonal;
        let tol = if mode == Mode::Mip {
            1e-6
        } else {
            (4.0 / 255.0f32).max(table)
        };
        let d = fast.max_difference(&reference).expect("one size");
        if d > tol && settings.shading.is_some() {
            guard_flip(
                &field, &lut, &blocks, &camera, &settings, &fast, &reference, tol,
            );
        } else {
            assert!(
                d <= tol,
                "fast and reference differ by {d} from {dims:?} {spacing} {:?} {settings:?} \
                 {camera:?}",
                field.values()
            );
        }
    }
}

/// The one way a shaded fast-path image may leave the reference's bound: the zero-gradient
/// guard is a threshold on ‖∇s‖·Δ₀, and a sample within rounding of it has a normal on one
/// path and none on the other (found by this fuzzer: s = 2·10⁻⁶ beside s = 1 at a spacing of
/// 2.5·10⁻⁴, where positions one ulp apart put ‖∇s‖·Δ₀ at 0.98·10⁻⁶ and 1.01·10⁻⁶ — 5/255
/// with the guard on; with it off, a whole ray painted the warning on one path only). Held
/// instead, on both paths with the guard on: (a) with a Phong in which the normal plays no
/// part (I_a = 1, I_p = 0, so a sample with a normal and one without have the same colour)
/// they agree within `tol` — positions, tables and compositing are all still checked — and
/// (b) every pixel beyond `tol` is one where the guard acted on one of the two paths (shown
/// by `highlight_guarded`).
#[allow(clippy::too_many_arguments)]
fn guard_flip(
    field: &dvrlab::volume::ScalarField,
    lut: &dvrlab::classification::Lut,
    blocks: &dvrlab::fast::Blocks,
    camera: &Camera,
    settings: &RenderSettings,
    fast: &dvrlab::render::Image,
    reference: &dvrlab::render::Image,
    tol: f32,
) {
    let both = |s: &RenderSettings| {
        let (reference, _) = dvrlab::render::render(field, lut, camera, s, &|_| {});
        let (fast, _) = dvrlab::fast::render(field, lut, blocks, camera, s)
            .expect("the fast path draws what `supports` accepts");
        (fast, reference)
    };
    let guarded = RenderSettings {
        gradient_guard: true,
        ..*settings
    };
    let flat = RenderSettings {
        shading: settings.shading.map(|sh| Shading {
            phong: Phong {
                i_a: 1.0,
                i_p: 0.0,
                k_d: 1.0,
                k_s: 0.0,
                ..sh.phong
            },
            ..sh
        }),
        ..guarded
    };
    let (flat_fast, flat_reference) = both(&flat);
    let d = flat_fast.max_difference(&flat_reference).expect("one size");
    assert!(
        d <= tol,
        "with the normal playing no part, fast and reference differ by {d} ({settings:?} \
         {camera:?})"
    );
    // Where the guard acted: the highlighted image differs from the plain one.
    let (plain_fast, plain_reference) = both(&guarded);
    let (marked_fast, marked_reference) = both(&RenderSettings {
        highlight_guarded: true,
        ..guarded
    });
    for i in 0..fast.pixels.len() {
        let (f, r) = (fast.pixels[i], reference.pixels[i]);
        let acted = marked_fast.pixels[i] != plain_fast.pixels[i]
            || marked_reference.pixels[i] != plain_reference.pixels[i];
        assert!(
            (f - r).abs().max_element() <= tol || acted,
            "fast {f} and reference {r} differ where the guard did not act ({settings:?} \
             {camera:?})"
        );
    }
}

/// The render target's clip from two spare 5-bit fields: `what` bit 0 a crop box, bit 1 a
/// plane, bit 2 the cap, bits 3–4 the plane's normal (x, y, z or the diagonal, through the
/// box's centre); `corner` bits 0–2 raise the crop box's lower corner by a node per axis,
/// bit 3 lowers its upper one.
fn clip(what: u8, corner: u8, dims: [usize; 3], box_max: Vec3) -> Clip {
    let crop = (what & 1 != 0)
        .then(|| {
            let lo = [0, 1, 2].map(|a| usize::from(corner >> a & 1).min(dims[a] - 1));
            let hi = [0, 1, 2].map(|a| (dims[a] - 1 - usize::from(corner >> 3 & 1)).max(lo[a]));
            CropBox::new(lo, hi, dims).ok()
        })
        .flatten();
    let plane = (what & 2 != 0)
        .then(|| {
            let n = [Vec3::X, Vec3::Y, Vec3::Z, Vec3::ONE][usize::from(what >> 3 & 3)];
            ClipPlane::new(n, n.normalize().dot(box_max * 0.5)).ok()
        })
        .flatten();
    Clip {
        crop,
        plane,
        cap: what & 4 != 0,
    }
}
