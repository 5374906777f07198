//! `dvrlab` end to end: bad input gets a one-line error and exit code 1 (input) or 2 (usage),
//! never a panic; good input renders and reports.

use flate2::Compression;
use flate2::write::GzEncoder;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod support;

fn dvrlab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dvrlab"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// The environment that leaves wgpu no adapter: Vulkan only, pointed at no driver.
#[cfg(feature = "gpu")]
const NO_ADAPTER: [(&str, &str); 3] = [
    ("WGPU_BACKEND", "vulkan"),
    ("VK_ICD_FILENAMES", "/nonexistent.json"),
    ("VK_DRIVER_FILES", "/nonexistent.json"),
];

/// Runs `args`, expects exit code `code` and a stderr line containing `needle`, and no panic.
fn fails_with(args: &[&str], code: i32, needle: &str) {
    let out = dvrlab(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{args:?}: {stderr}");
    assert!(
        stderr.contains(needle),
        "{args:?}: expected {needle:?} in {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
    if code == 1 {
        assert_eq!(
            stderr.trim_end().lines().count(),
            1,
            "{args:?}: not one line: {stderr}"
        );
    }
}

/// Renders Marschner–Lobb 21³ at `size` with `extra` flags into `dir/out.png`, and checks
/// that it succeeded and is not black.
fn renders_lit(dir: &Path, size: &str, extra: &[&str]) {
    let mut args = vec!["--size", size];
    args.extend_from_slice(extra);
    let out = render_to(dir, "marschner-lobb:21", &args);
    assert!(
        out.status.success(),
        "{extra:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(dir.join("out.png")).unwrap().to_rgb8();
    assert!(
        img.pixels().any(|p| p.0.iter().any(|&c| c > 32)),
        "{extra:?}: black"
    );
}

fn temp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> String {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path.to_str().unwrap().to_string()
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut e = GzEncoder::new(Vec::new(), Compression::default());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

fn nrrd(header_fields: &str, data: &[u8]) -> Vec<u8> {
    let mut v = format!("NRRD0004\n{header_fields}\n").into_bytes();
    v.extend_from_slice(data);
    v
}

fn render_to(dir: &Path, volume: &str, extra: &[&str]) -> Output {
    let out = dir.join("out.png");
    let mut args = vec![
        "render",
        "--volume",
        volume,
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    dvrlab(&args)
}

#[test]
fn missing_file() {
    fails_with(
        &[
            "render",
            "--volume",
            "/no/such/file.nrrd",
            "--out",
            "/tmp/x.png",
        ],
        1,
        "/no/such/file.nrrd",
    );
    fails_with(&["info", "/no/such/file.nii.gz"], 1, "No such file");
}

#[test]
fn bad_nrrd_headers() {
    let d = temp();
    let cases: [(&str, Vec<u8>, &str); 9] = [
        (
            "neg.nrrd",
            nrrd(
                "type: uint8\ndimension: 3\nsizes: -4 4 4\nencoding: raw\n",
                b"",
            ),
            "bad size \"-4\"",
        ),
        ("magic.nrrd", b"PNG\n".to_vec(), "not a NRRD file"),
        (
            "type.nrrd",
            nrrd(
                "type: complex\ndimension: 3\nsizes: 1 1 1\nencoding: raw\n",
                b"x",
            ),
            "unsupported type",
        ),
        (
            "enc.nrrd",
            nrrd(
                "type: uint8\ndimension: 3\nsizes: 1 1 1\nencoding: bzip2\n",
                b"x",
            ),
            "unsupported encoding",
        ),
        (
            "zero.nrrd",
            nrrd(
                "type: uint8\ndimension: 3\nsizes: 0 4 4\nencoding: raw\n",
                b"",
            ),
            "include a zero",
        ),
        (
            "absurd.nrrd",
            nrrd(
                "type: uint8\ndimension: 3\nsizes: 100000 100000 100000\nencoding: raw\n",
                b"x",
            ),
            "voxel budget",
        ),
        (
            "short.nrrd",
            nrrd(
                "type: uint16\ndimension: 3\nsizes: 4 4 4\nendian: little\nencoding: raw\n",
                &[0u8; 100],
            ),
            "truncated",
        ),
        (
            "long.nrrd",
            nrrd(
                "type: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n",
                &[0u8; 9],
            ),
            "need 8 bytes but the data has 9",
        ),
        (
            "dim2.nrrd",
            nrrd(
                "type: uint8\ndimension: 2\nsizes: 2 2\nencoding: raw\n",
                &[0u8; 4],
            ),
            "only 3-D",
        ),
    ];
    for (name, bytes, needle) in cases {
        let path = write(d.path(), name, &bytes);
        fails_with(&["info", &path], 1, needle);
    }
}

#[test]
fn gzip_that_ends_early() {
    let d = temp();
    let data: Vec<u8> = (0..4096u32).map(|i| (i * 7 % 251) as u8).collect();
    let gz = gzip(&data);
    let cut = &gz[..gz.len() / 2];
    let path = write(
        d.path(),
        "cut.nrrd",
        &nrrd(
            "type: uint8\ndimension: 3\nsizes: 16 16 16\nencoding: gzip\n",
            cut,
        ),
    );
    fails_with(&["info", &path], 1, "gzip stream ends early");
    // A small file whose header claims far more than deflate can expand to is refused before
    // anything is allocated.
    let path = write(
        d.path(),
        "bomb.nrrd",
        &nrrd(
            "type: float\ndimension: 3\nsizes: 1000 1000 100\nendian: little\nencoding: gzip\n",
            &gz,
        ),
    );
    fails_with(&["info", &path], 1, "more than a gzip stream");
    // A gzip stream longer than the dims say: the header disagrees with the data.
    let path = write(
        d.path(),
        "long.nrrd",
        &nrrd(
            "type: uint8\ndimension: 3\nsizes: 8 8 8\nencoding: gzip\n",
            &gz,
        ),
    );
    fails_with(&["info", &path], 1, "need 512 bytes but the data has 4096");
}

#[test]
fn nrrd_skips() {
    let d = temp();
    let data = [7u8; 8];
    // Line skip over one text line inside the attached data, then the 8 voxels.
    let mut body = b"comment line\n".to_vec();
    body.extend_from_slice(&data);
    let path = write(
        d.path(),
        "ls.nrrd",
        &nrrd(
            "type: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\nline skip: 1\n",
            &body,
        ),
    );
    let out = dvrlab(&["info", &path]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let path = write(
        d.path(),
        "bs.nrrd",
        &nrrd(
            "type: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\nbyte skip: -2\n",
            &data,
        ),
    );
    fails_with(&["info", &path], 1, "byte skip -2");
}

#[test]
fn nrrd_round_trips_both_endians_and_encodings() {
    let d = temp();
    let values: Vec<f32> = (0..24).map(|i| i as f32 * 0.5 - 3.0).collect();
    let le: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    let be: Vec<u8> = values.iter().flat_map(|v| v.to_be_bytes()).collect();
    for (name, bytes) in [
        (
            "le.nrrd",
            nrrd(
                "type: float\ndimension: 3\nsizes: 2 3 4\nendian: little\nencoding: raw\n",
                &le,
            ),
        ),
        (
            "be.nrrd",
            nrrd(
                "type: float\ndimension: 3\nsizes: 2 3 4\nendian: big\nencoding: raw\n",
                &be,
            ),
        ),
        (
            "gz.nrrd",
            nrrd(
                "type: float\ndimension: 3\nsizes: 2 3 4\nendian: big\nencoding: gzip\n",
                &gzip(&be),
            ),
        ),
    ] {
        let path = write(d.path(), name, &bytes);
        let out = dvrlab(&["info", &path]);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            text.contains("2 × 3 × 4") && text.contains("-3 … 8.5"),
            "{name}: {text}"
        );
    }
    // A detached header (.nhdr) with its data file beside it.
    write(d.path(), "data.raw", &le);
    let path = write(d.path(), "det.nhdr", b"NRRD0004\ntype: float\ndimension: 3\nsizes: 2 3 4\nendian: little\nencoding: raw\ndata file: data.raw\n");
    let out = dvrlab(&["info", &path]);
    assert!(out.status.success() && String::from_utf8_lossy(&out.stdout).contains("-3 … 8.5"));
    // A detached header whose data file is missing or short: the message names both files
    // (found by fuzzing: it used to name the data file only).
    let path = write(d.path(), "gone.nhdr", b"NRRD0004\ntype: float\ndimension: 3\nsizes: 2 3 4\nendian: little\nencoding: raw\ndata file: missing.raw\n");
    fails_with(&["info", &path], 1, "missing.raw (the data file of ");
    fails_with(&["info", &path], 1, "gone.nhdr): ");
    write(d.path(), "short.raw", &le[..10]);
    let path = write(d.path(), "short.nhdr", b"NRRD0004\ntype: float\ndimension: 3\nsizes: 2 3 4\nendian: little\nencoding: raw\ndata file: short.raw\n");
    fails_with(&["info", &path], 1, "short.nhdr): truncated");
}

#[test]
fn raw_files_need_the_right_size() {
    let d = temp();
    let path = write(d.path(), "v.bin", &[0u8; 100]);
    fails_with(
        &["info", &path, "--dims", "5,5,5", "--type", "uint8"],
        1,
        "truncated",
    );
    fails_with(
        &["info", &path, "--dims", "3,3,3", "--type", "uint8"],
        1,
        "need 27 bytes but the data has 100",
    );
    fails_with(
        &["info", &path, "--dims", "5,5,4", "--type", "cplx"],
        2,
        "unknown type",
    );
    fails_with(
        &["info", &path, "--dims", "5,0,4", "--type", "uint8"],
        2,
        "dims must be ≥ 1",
    );
    fails_with(&["info", &path, "--dims", "5,5,4"], 1, "needs both --dims");
    fails_with(&["info", &path], 1, "headerless raw");
    let out = dvrlab(&["info", &path, "--dims", "5,5,4", "--type", "uint8"]);
    assert!(out.status.success());
}

#[test]
fn bad_nifti() {
    let d = temp();
    let path = write(d.path(), "short.nii", &[0u8; 100]);
    fails_with(&["info", &path], 1, "NIfTI header");
    // The real file, cut in half: a gzip stream that ends early.
    let real = std::fs::read(data("itk_t1_head.nii.gz")).unwrap();
    let path = write(d.path(), "cut.nii.gz", &real[..real.len() / 2]);
    fails_with(&["info", &path], 1, "gzip stream ends early");
    // Edits of the real header: a negative dim, a vox_offset inside the header.
    let mut raw = Vec::new();
    flate2::read::GzDecoder::new(&real[..])
        .read_to_end(&mut raw)
        .unwrap();
    let mut neg = raw.clone();
    neg[44..46].copy_from_slice(&(-5i16).to_le_bytes()); // dim[2]
    let path = write(d.path(), "neg.nii", &neg);
    fails_with(&["info", &path], 1, "not a positive size");
    let mut off = raw.clone();
    off[108..112].copy_from_slice(&100f32.to_le_bytes()); // vox_offset
    let path = write(d.path(), "off.nii", &off);
    fails_with(&["info", &path], 1, "vox_offset 100");
    let mut long = raw;
    long.extend_from_slice(&[0u8; 10]);
    let path = write(d.path(), "long.nii", &long);
    fails_with(&["info", &path], 1, "but the data has");
}

#[test]
fn bad_transfer_functions_and_flags() {
    let d = temp();
    let tf = write(d.path(), "bad.json", b"{\"points\": [\n  {\"s\": 0.5, \"rgba\": [0, 0, 0, 0]},\n  {\"s\": 0.1, \"rgba\": [1, 1, 1, 1]}\n]}");
    let out = render_to(d.path(), "sphere:8", &["--tf", &tf]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr.contains("line 3") && stderr.contains("non-decreasing"),
        "{stderr}"
    );
    let missing = d.path().join("nope.json");
    let out = render_to(d.path(), "sphere:8", &["--tf", missing.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read transfer function"));
    fails_with(
        &["render", "--tf", "nonesuch"],
        1,
        "unknown transfer function preset",
    );
    fails_with(&["render", "--step", "0"], 1, "--step");
    fails_with(&["render", "--step", "-1"], 1, "--step");
    fails_with(&["render", "--size", "0x10"], 1, "--size");
    fails_with(&["render", "--size", "voxels"], 1, "axis view");
    fails_with(&["render", "--range", "5,1"], 2, "LO < HI");
    fails_with(&["render", "--filter", "gaussian"], 2, "invalid value");
    for radius in ["1", "9", "300"] {
        fails_with(
            &["render", "--filter", "sinc", "--sinc-radius", radius],
            1,
            "--sinc-radius must be 2 to 8",
        );
    }
    fails_with(&["render", "--sinc-radius", "4"], 1, "needs --filter sinc");
    fails_with(&["render", "--volume", "sphere:1"], 1, "N must be");
    fails_with(&["render", "--volume", "sphere:100000"], 1, "voxel budget");
    fails_with(&["render", "--elevation", "100"], 1, "--elevation");
}

/// A file of the repository's `data/`.
fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join(name)
}

#[test]
fn info_reports_the_real_data() {
    let out = dvrlab(&["info", data("vtk_headsq.nrrd").to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    for needle in [
        "64 × 64 × 93",
        "uint16",
        "3.2 3.2 1.5",
        "0 … 3926",
        "NaN/inf:   0",
        "histogram",
    ] {
        assert!(text.contains(needle), "{needle:?} missing from {text}");
    }
    let out = dvrlab(&["info", data("itk_t1_head.nii.gz").to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("128 × 128 × 62")
            && text.contains("2 2 3")
            && text.contains("sform_code"),
        "{text}"
    );
}

/// `data:NAME` looks in `$DVRLAB_DATA`, then in the source tree's data/, and a file in
/// neither is a one-line error that names both places.
#[test]
fn data_specs_look_in_dvrlab_data_then_the_tree() {
    let d = temp();
    std::fs::copy(
        data("mitgcm_global_ocean_theta.nrrd"),
        d.path().join("ocean.nrrd"),
    )
    .unwrap();
    let info = |dir: &Path, spec: &str| {
        Command::new(env!("CARGO_BIN_EXE_dvrlab"))
            .args(["info", spec])
            .env("DVRLAB_DATA", dir)
            .output()
            .unwrap()
    };
    // In $DVRLAB_DATA only.
    let out = info(d.path(), "data:ocean.nrrd");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("90 × 40 × 15"));
    // In the tree only.
    let out = info(d.path(), "data:engine.nrrd");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // In neither: both places named, in one line.
    let out = info(d.path(), "data:nowhere.nrrd");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    for place in [d.path().join("nowhere.nrrd"), data("nowhere.nrrd")] {
        assert!(stderr.contains(&place.display().to_string()), "{stderr}");
    }
    fails_with(&["info", "data:../engine.nrrd"], 1, "takes a file name");
}

/// The demos' CT head is compiled in: run from a folder outside the repository, the demo
/// that needs it writes its head figure with every panel (the reference and four panels, each
/// `size` wide, side by side).
#[test]
fn demos_run_from_any_folder() {
    let d = temp();
    let run = Command::new(env!("CARGO_BIN_EXE_dvrlab"))
        .args(["demo", "sampling", "--size", "16", "--out", "demos"])
        .current_dir(d.path())
        .env("DVRLAB_DATA", d.path())
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let head = image::open(d.path().join("demos/sampling-head.png")).unwrap();
    assert!(head.width() >= 5 * 16, "{} pixels wide", head.width());
    let text = std::fs::read_to_string(d.path().join("demos/sampling.txt")).unwrap();
    assert!(text.contains("--volume data:vtk_headsq.nrrd"), "{text}");
}

/// A figure whose input cannot be had is not written: with no GPU adapter the GPU figure of
/// the classification demo is missing, the command says which and why, and exits 1; the
/// demo's other figures are written.
#[cfg(feature = "gpu")]
#[test]
fn a_figure_that_cannot_be_drawn_is_not_written() {
    let d = temp();
    let run = Command::new(env!("CARGO_BIN_EXE_dvrlab"))
        .args(["demo", "classification", "--size", "16", "--out", "demos"])
        .current_dir(d.path())
        .envs(NO_ADAPTER)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("classification-gpu.png: not written")
            && stderr.contains("no GPU adapter found"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    let demos = d.path().join("demos");
    assert!(!demos.join("classification-gpu.png").exists());
    for file in ["classification-ml.png", "classification-head.png"] {
        let img = image::open(demos.join(file)).unwrap();
        assert!(img.width() >= 5 * 16, "{file}: {} pixels wide", img.width());
    }
}

#[test]
fn renders_write_pngs() {
    let d = temp();
    let out = render_to(
        d.path(),
        "marschner-lobb:21",
        &["--view", "+z", "--filter", "catmull-rom", "--size", "16x16"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(d.path().join("out.png")).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (16, 16));
    assert!(
        img.pixels().any(|p| p.0.iter().any(|&c| c > 32)),
        "the render is black"
    );
    // --size voxels gives one pixel per voxel column.
    let out = render_to(d.path(), "sphere:12", &["--view", "-y", "--size", "voxels"]);
    assert!(out.status.success());
    assert_eq!(
        image::open(d.path().join("out.png"))
            .unwrap()
            .to_rgb8()
            .dimensions(),
        (12, 12)
    );
    let out = dvrlab(&[
        "render",
        "--volume",
        "sphere:8",
        "--size",
        "8x8",
        "--quiet",
        "--out",
        "/no/such/dir/x.png",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot write"));
}

#[test]
fn lesson_four_to_six_flags_are_checked() {
    fails_with(&["render", "--mode", "threshold"], 1, "needs --iso");
    fails_with(
        &["render", "--mode", "threshold", "--iso", "1.5"],
        1,
        "--iso must lie in [0,1]",
    );
    fails_with(&["render", "--iso", "0.5"], 1, "--iso applies to");
    fails_with(&["render", "--mode", "xray"], 2, "invalid value");
    fails_with(
        &["render", "--shading", "phong", "--diffuse", "1.5"],
        1,
        "out of range",
    );
    fails_with(
        &["render", "--shading", "phong", "--ambient", "-0.1"],
        1,
        "out of range",
    );
    fails_with(
        &["render", "--shading", "phong", "--shininess", "0.5"],
        1,
        "out of range",
    );
    fails_with(&["render", "--specular", "0.5"], 1, "need --shading phong");
    fails_with(
        &["render", "--shading", "phong", "--light", "0,0,0"],
        1,
        "non-zero",
    );
    fails_with(
        &["render", "--shading", "phong", "--light", "up"],
        1,
        "light direction",
    );
    fails_with(&["render", "--early-termination", "0"], 1, "(0,1]");
    fails_with(&["render", "--early-termination", "1.5"], 1, "(0,1]");
    fails_with(
        &[
            "render",
            "--order",
            "back-to-front",
            "--early-termination",
            "0.5",
        ],
        1,
        "front-to-back",
    );
    fails_with(
        &[
            "render",
            "--mode",
            "threshold",
            "--iso",
            "0.5",
            "--jitter",
            "3",
        ],
        1,
        "--jitter",
    );
    fails_with(&["render", "--background", "1,2,0"], 2, "[0,1]");
    fails_with(&["render", "--no-gradient-guard"], 1, "--shading phong");
    fails_with(&["render", "--gradient-opacity", "0"], 1, "> 0");
    fails_with(&["render", "--gradient-step", "0"], 1, "--gradient-step");
    fails_with(
        &["render", "--view", "+z", "--azimuth", "10"],
        1,
        "give one",
    );
    fails_with(
        &["render", "--mode", "mip", "--shading", "phong"],
        1,
        "apply to composite",
    );
    fails_with(
        &[
            "render",
            "--mode",
            "threshold",
            "--iso",
            "0.5",
            "--order",
            "back-to-front",
        ],
        1,
        "--order applies",
    );
    fails_with(
        &[
            "render",
            "--mode",
            "threshold",
            "--iso",
            "0.5",
            "--early-termination",
            "0.9",
        ],
        1,
        "--early-termination applies",
    );
    fails_with(
        &[
            "render",
            "--order",
            "back-to-front",
            "--early-termination",
            "0.99",
        ],
        1,
        "front-to-back",
    );
    fails_with(&["render", "--step", "1e-30"], 1, "--step must lie");
    fails_with(&["render", "--background", "nan,0,0"], 2, "[0,1]");
}

#[test]
fn every_mode_renders_from_the_command_line() {
    let d = temp();
    for extra in [
        &["--mode", "mip"][..],
        &["--mode", "minip", "--tf", "spectrum"],
        &["--mode", "average", "--order", "back-to-front"],
        &["--mode", "additive"],
        &[
            "--mode",
            "threshold",
            "--iso",
            "0.5",
            "--shading",
            "phong",
            "--light",
            "1,-1,2",
        ],
        &[
            "--mode",
            "threshold-accumulate",
            "--iso",
            "0.5",
            "--tf",
            "peak",
            "--shading",
            "phong",
            "--gradient",
            "sobel",
        ],
        &[
            "--shading",
            "phong",
            "--ambient",
            "0.2",
            "--diffuse",
            "0.9",
            "--specular",
            "0.6",
            "--shininess",
            "40",
            "--one-sided",
        ],
        &[
            "--jitter",
            "42",
            "--step",
            "2",
            "--background",
            "0.1,0.2,0.3",
            "--early-termination",
            "0.95",
        ],
        &[
            "--shading",
            "phong",
            "--no-gradient-guard",
            "--gradient",
            "forward",
            "--gradient-opacity",
            "0.05",
        ],
    ] {
        renders_lit(d.path(), "24x24", extra);
    }
}

/// Absorption only is a radiograph on white by default: a corner ray that misses the volume
/// shows I₀ = 1, and the volume darkens what it crosses; `--background` sets I₀, and the
/// flags that only colour or order samples are refused.
#[test]
fn absorption_mode_from_the_command_line() {
    let d = temp();
    let out = d.path().join("out.png");
    let render = |extra: &[&str]| {
        let mut args = vec!["render", "--mode", "absorption", "--size", "24x24", "--out"];
        args.push(out.to_str().unwrap());
        args.extend_from_slice(extra);
        let run = dvrlab(&args);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        image::open(&out).unwrap().to_rgb8()
    };
    let white = render(&[]);
    assert_eq!(white.get_pixel(0, 0).0, [255; 3]);
    let centre = white.get_pixel(12, 12).0;
    assert!(
        centre[0] < 250 && centre[0] == centre[1] && centre[1] == centre[2],
        "{centre:?}"
    );
    let tinted = render(&["--background", "0,0.5,1"]);
    assert_eq!(tinted.get_pixel(0, 0).0, [0, 128, 255]);
    fails_with(
        &["render", "--mode", "absorption", "--order", "back-to-front"],
        1,
        "--order",
    );
    fails_with(
        &["render", "--mode", "absorption", "--shading", "phong"],
        1,
        "--shading",
    );
}

/// With no adapter (Vulkan pointed at no driver) a GPU backend says so in one line and fails;
/// it never falls back to the CPU silently.
#[cfg(feature = "gpu")]
#[test]
fn gpu_backend_without_an_adapter_is_an_error() {
    let d = temp();
    let out = d.path().join("out.png");
    let run = Command::new(env!("CARGO_BIN_EXE_dvrlab"))
        .args([
            "render",
            "--backend",
            "gpu-3d",
            "--size",
            "8x8",
            "--out",
            out.to_str().unwrap(),
        ])
        .envs(NO_ADAPTER)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("no GPU adapter found"), "{stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(!out.exists(), "no silent CPU fallback");
}

#[test]
fn slicing_flags_are_checked() {
    fails_with(&["render", "--slices", "10"], 1, "--slices applies to");
    fails_with(
        &["render", "--sampling", "view-planes", "--slices", "0"],
        1,
        "at least 1",
    );
    fails_with(
        &["render", "--sampling", "view-planes", "--mode", "mip"],
        1,
        "--mode composite",
    );
    fails_with(
        &[
            "render",
            "--classification",
            "pre",
            "--filter",
            "catmull-rom",
        ],
        1,
        "nearest or trilinear",
    );
    fails_with(
        &["render", "--backend", "gpu-3d", "--sampling", "axis-planes"],
        1,
        "--sampling applies to",
    );
    // What the GPU ray caster does not draw is refused with its flag, before any GPU opens.
    for (extra, needle) in [
        (&["--filter", "b-spline"][..], "does not support --filter"),
        (&["--buffer", "u8"], "does not support --buffer u8"),
        (
            &["--sampling", "view-planes"],
            "--sampling applies to --backend cpu",
        ),
        (&["--gpu-target", "8bit"], "--gpu-target applies to"),
    ] {
        let mut args = vec!["render", "--backend", "gpu-raycast"];
        args.extend_from_slice(extra);
        fails_with(&args, 1, needle);
    }
    fails_with(
        &["render", "--backend", "gpu-2d", "--mode", "mip"],
        1,
        "composite mode only",
    );
    let d = temp();
    for extra in [
        &["--sampling", "view-planes", "--slices", "50"][..],
        &["--sampling", "axis-planes", "--classification", "pre"],
    ] {
        let mut args = vec!["--size", "16x16"];
        args.extend_from_slice(extra);
        let out = render_to(d.path(), "marschner-lobb:21", &args);
        assert!(
            out.status.success(),
            "{extra:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// Each GPU backend and target renders a PNG from the command line (where an adapter is).
#[cfg(feature = "gpu")]
#[test]
fn gpu_backends_render_from_the_command_line() {
    if support::gpu().is_none() {
        return;
    }
    let d = temp();
    for extra in [
        &["--backend", "gpu-3d"][..],
        &["--backend", "gpu-2d", "--slices", "30"],
        &[
            "--backend",
            "gpu-3d",
            "--gpu-target",
            "8bit",
            "--classification",
            "pre",
        ],
        &["--backend", "gpu-raycast"],
        &[
            "--backend",
            "gpu-raycast",
            "--shading",
            "phong",
            "--crop",
            "2,18,0,20,0,20",
        ],
        &[
            "--backend",
            "gpu-raycast",
            "--mode",
            "threshold",
            "--iso",
            "0.5",
        ],
        &["--backend", "gpu-raycast", "--classification", "pre"],
        &[
            "--backend",
            "gpu-raycast",
            "--classification",
            "preintegrated",
            "--table",
            "64",
        ],
    ] {
        renders_lit(d.path(), "16x16", extra);
    }
    // --frames times the ray caster and the slicers as it times the CPU: upload once, then
    // each frame.
    for (backend, path) in [
        ("gpu-raycast", "gpu-raycast on"),
        ("gpu-3d", "gpu-3d with "),
        ("gpu-2d", "gpu-2d with "),
    ] {
        let out = render_to(
            d.path(),
            "marschner-lobb:21",
            &["--size", "16x16", "--backend", backend, "--frames", "2"],
        );
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success() && stdout.starts_with("median ") && stdout.contains(path),
            "{backend}: {stdout}"
        );
    }
    fails_with(
        &["render", "--backend", "gpu-3d", "--gradient-opacity", "0.1"],
        1,
        "composite mode only",
    );
    fails_with(
        &["render", "--sampling", "view-planes", "--jitter", "2"],
        1,
        "do not apply",
    );
    fails_with(
        &["render", "--backend", "gpu-3d", "--size", "16384x16384"],
        1,
        "bytes",
    );
}

/// Lesson 8's flags: bad values and contradictions are one-line errors, and each flag
/// renders (and changes the image where it should).
#[test]
fn lesson_eight_flags_are_checked() {
    for (args, needle) in [
        (
            &["render", "--quantize", "0"][..],
            "--quantize must be 1 to 16",
        ),
        (
            &["render", "--quantize", "17"],
            "--quantize must be 1 to 16",
        ),
        (&["render", "--supersample", "0"], "--supersample K needs"),
        (&["render", "--image-scale", "1.5"], "--image-scale F needs"),
        (&["render", "--image-scale", "0"], "--image-scale F needs"),
        (
            &["render", "--supersample", "2", "--image-scale", "0.5"],
            "not both",
        ),
        (
            &["render", "--supersample", "4", "--size", "8192x8192"],
            "exceed 16384",
        ),
        (&["render", "--table", "64"], "--table applies to"),
        (
            &[
                "render",
                "--classification",
                "preintegrated",
                "--table",
                "1",
            ],
            "--table must be 2 to",
        ),
        (
            &[
                "render",
                "--classification",
                "preintegrated",
                "--mode",
                "mip",
            ],
            "needs --mode composite",
        ),
        (
            &[
                "render",
                "--classification",
                "preintegrated",
                "--backend",
                "gpu-2d",
            ],
            "gpu-3d or the CPU",
        ),
        (
            &["render", "--backend", "gpu-3d", "--buffer", "u8"],
            "float target",
        ),
        (
            &["render", "--backend", "gpu-3d", "--no-opacity-correction"],
            "float target",
        ),
        (
            &["demo", "nosuch"],
            "unknown demo \"nosuch\"; demos: sampling",
        ),
        (&["demo", "all", "--size", "8"], "--size must be 16 to 2048"),
    ] {
        fails_with(args, 1, needle);
    }
    fails_with(&["render", "--buffer", "u16"], 2, "invalid value");
    let d = temp();
    let render = |extra: &[&str]| {
        let out = d.path().join("out.png");
        let mut args = vec!["--size", "24x24", "--step", "2"];
        args.extend_from_slice(extra);
        let run = render_to(d.path(), "marschner-lobb:17", &args);
        assert!(
            run.status.success(),
            "{extra:?}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        image::open(out).unwrap().to_rgb8()
    };
    let plain = render(&[]);
    assert!(
        plain.pixels().any(|p| p[0] > 32),
        "a black image proves nothing"
    );
    for extra in [
        &["--classification", "preintegrated"][..],
        &["--classification", "preintegrated", "--table", "16"],
        &["--quantize", "3"],
        &["--lut", "4"],
        &["--buffer", "u8"],
        &["--no-opacity-correction"],
        &["--supersample", "3"],
        &["--image-scale", "0.25"],
    ] {
        assert_ne!(render(extra), plain, "{extra:?} changed nothing");
    }
    assert_eq!(
        render(&["--quantize", "16", "--lut", "1024"]).dimensions(),
        (24, 24)
    );
}

/// `--frames N` times the render and prints `median <float> ms` (with the path and a
/// checksum that matches across paths' equal images); `volume` writes the raw scalars the VTK
/// peer reads; `compare` reports the PSNR.
#[test]
fn frames_volume_and_compare() {
    let d = temp();
    let out = d.path().join("f.png");
    let run = dvrlab(&[
        "render",
        "--volume",
        "marschner-lobb:17",
        "--size",
        "32x32",
        "--frames",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = String::from_utf8_lossy(&run.stdout);
    let ms: f64 = text
        .strip_prefix("median ")
        .and_then(|t| t.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no median line in {text:?}"));
    assert!(ms > 0.0 && text.contains("fast path"), "{text}");
    fails_with(
        &["render", "--frames", "0"],
        1,
        "--frames must be at least 1",
    );
    let reference = d.path().join("r.png");
    let run = dvrlab(&[
        "render",
        "--volume",
        "marschner-lobb:17",
        "--size",
        "32x32",
        "--reference",
        "--out",
        reference.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(run.status.success());
    let cmp = dvrlab(&[
        "compare",
        out.to_str().unwrap(),
        reference.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&cmp.stdout);
    let psnr: f64 = text
        .strip_prefix("PSNR ")
        .and_then(|t| t.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{text:?}"));
    assert!(psnr > 45.0, "fast and reference paths {psnr} dB apart");
    let raw = d.path().join("v.raw");
    let run = dvrlab(&[
        "volume",
        "--volume",
        "marschner-lobb:9",
        "--out",
        raw.to_str().unwrap(),
    ]);
    assert_eq!(
        String::from_utf8_lossy(&run.stdout).trim(),
        "dims 9,9,9 spacing 1,1,1"
    );
    assert_eq!(std::fs::metadata(&raw).unwrap().len(), 9 * 9 * 9 * 4);
}

/// The same inputs give bit-identical images for any thread count (`--threads` and
/// `RAYON_NUM_THREADS`), on the fast path and the reference path: every pixel is one ray's
/// own computation, written to its own place.
#[test]
fn images_are_identical_for_any_thread_count() {
    let d = temp();
    let mut images = Vec::new();
    for (threads, env, path) in [
        ("1", None, "--reference"),
        ("2", None, "--reference"),
        ("3", None, "--reference"),
        ("1", None, "--step=0.5"),
        ("2", None, "--step=0.5"),
        ("5", Some("3"), "--step=0.5"),
    ] {
        let out = d.path().join(format!("t{}.png", images.len()));
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_dvrlab"));
        cmd.args([
            "--threads",
            threads,
            "render",
            "--volume",
            "marschner-lobb:21",
            "--size",
            "40x40",
            "--shading",
            "phong",
            "--jitter",
            "7",
            "--out",
            out.to_str().unwrap(),
            path,
            "--quiet",
        ]);
        if let Some(e) = env {
            cmd.env("RAYON_NUM_THREADS", e);
        }
        let run = cmd.output().unwrap();
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        images.push(std::fs::read(&out).unwrap());
    }
    assert_eq!(images[0], images[1]);
    assert_eq!(images[0], images[2]);
    assert_eq!(images[3], images[4]);
    assert_eq!(images[3], images[5]);
    fails_with(
        &["--threads", "0", "render"],
        1,
        "--threads must be 1 to 1024",
    );
}

/// Clipping and window/level from the command line: each renders a lit image, and a crop box
/// equal to the volume writes the same PNG as none; every bad input is one clear line.
#[test]
fn clipping_and_window_flags() {
    let d = temp();
    for extra in [
        &["--crop", "2,18,0,20,5,15"][..],
        &["--clip-plane", "1,1,0,20"],
        &["--clip-plane", "-1,0,0,-8", "--cap"],
        &["--window", "0.5,0.4"],
        &[
            "--window",
            "0.6,0.3",
            "--crop",
            "0,20,0,10,0,20",
            "--mode",
            "mip",
        ],
    ] {
        renders_lit(d.path(), "48x48", extra);
    }
    let png = |extra: &[&str]| {
        let mut args = vec!["--size", "40x40"];
        args.extend_from_slice(extra);
        assert!(
            render_to(d.path(), "marschner-lobb:21", &args)
                .status
                .success()
        );
        std::fs::read(d.path().join("out.png")).unwrap()
    };
    assert_eq!(
        png(&[]),
        png(&["--crop", "0,20,0,20,0,20"]),
        "a whole-volume crop"
    );
    assert_ne!(png(&[]), png(&["--crop", "0,10,0,20,0,20"]), "a real crop");
    // The window preset maps Hounsfield units through the data range.
    renders_lit(
        d.path(),
        "48x48",
        &["--window-preset", "bone", "--range", "-1024,3071"],
    );
    for (args, needle) in [
        (&["--crop", "5,4,0,9,0,9"][..], "crop box: x 5 > 4"),
        (&["--crop", "1,2,3"], "six whole numbers"),
        (
            &["--crop", "0,5,0,5,30,40"],
            "lies outside the volume's nodes 0…20",
        ),
        (&["--clip-plane", "0,0,0,1"], "has no direction"),
        (&["--clip-plane", "1,0,0"], "four numbers"),
        (&["--cap"], "--cap needs --clip-plane"),
        (&["--window", "0.5,0"], "window width 0"),
        (&["--window", "0.5,-2"], "must be a finite number > 0"),
        (&["--window", "0.5"], "two numbers C,W"),
        (&["--window", "0.5,0.2", "--tf", "ramp"], "drop --tf"),
        (&["--window-preset", "liver"], "unknown --window-preset"),
    ] {
        let mut all = vec!["render", "--volume", "marschner-lobb:21", "--size", "8x8"];
        all.extend_from_slice(args);
        fails_with(&all, 1, needle);
    }
}

/// `dvrlab bench --machine` says what a benchmark runs on: the CPU's model, the fast path's
/// SIMD and the render threads, which `--threads` sets; it times nothing.
#[test]
fn bench_names_the_machine() {
    let out = dvrlab(&["--threads", "3", "bench", "--machine"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(stdout.lines().count(), 1, "{stdout}");
    assert!(stdout.trim_end().ends_with(", 3 threads"), "{stdout}");
    let simd = if cfg!(target_arch = "x86_64") {
        "SSE2, 4 lanes along one ray"
    } else {
        "scalar"
    };
    assert!(stdout.contains(simd), "{stdout}");
    if let Ok(info) = std::fs::read_to_string("/proc/cpuinfo")
        && let Some(model) = info.lines().find(|l| l.starts_with("model name"))
    {
        let model = model.split_once(':').unwrap().1.trim();
        assert!(stdout.starts_with(model), "{stdout} names not {model}");
    }
}
