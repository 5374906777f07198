//! Two-dimensional transfer functions end to end: the reference renderer reads g where it
//! samples, `dvrlab render --tf2d` renders on the CPU, and refuses what it does not draw with
//! one line naming the flag.

use dvrlab::camera::{AxisView, Camera, Projection, View};
use dvrlab::gradient::GradientSettings;
use dvrlab::render::{RenderSettings, render};
use dvrlab::tf2d::{GradientClassifier, Shape, Tf2d, Widget};
use dvrlab::volume::ScalarField;
use std::process::{Command, Output};

fn white_box(g: [f32; 2]) -> Tf2d {
    Tf2d::new(vec![Widget {
        shape: Shape::Box { s: [0.0, 1.0], g },
        rgba: [1.0, 1.0, 1.0, 0.05],
        soft: 0.0,
    }])
    .unwrap()
}

/// The orthographic +z image's row through the centre, as grey levels.
fn centre_row(field: &ScalarField, tf: &Tf2d) -> Vec<f32> {
    let g = field.grid();
    let view = View::Axis(AxisView::PosZ);
    let cam = Camera::fit(
        view,
        Projection::Orthographic,
        g.box_max(),
        g.spacing(),
        33,
        33,
    );
    let classifier = GradientClassifier::new(tf, field, &GradientSettings::default());
    let image = render(
        field,
        &classifier,
        &cam,
        &RenderSettings::default(),
        &|_| {},
    )
    .0;
    (0..33).map(|x| image.pixels[16 * 33 + x].x).collect()
}

/// The renderer classifies by the g where it samples: a box over high g draws the sphere as a
/// shell, bright at its rim (rays graze the shell) and dimmer through the middle (two thin
/// crossings), nothing beyond it; a box over low g draws the filled ball and the empty space
/// around it, both of which have g ≈ 0, so the pixels that see only air are as bright as the
/// ball's middle. Either box ignoring g would draw the other's image.
#[test]
fn the_renderer_reads_the_gradient_where_it_samples() {
    let field = dvrlab::synthetic::blurred_sphere(33, 9.0, 1.5).unwrap();
    let shell = centre_row(&field, &white_box([0.5, 1.0]));
    let (rim, middle, outside) = (
        shell.iter().copied().fold(0.0, f32::max),
        shell[16],
        shell[1],
    );
    assert!(middle > 0.1, "the shell's middle is dark: {shell:?}");
    assert!(
        rim > 1.5 * middle,
        "the shell's rim is no brighter than its middle: {shell:?}"
    );
    assert_eq!(outside, 0.0, "the shell shows beyond itself: {shell:?}");
    let plateaus = centre_row(&field, &white_box([0.0, 0.1]));
    assert!(
        plateaus[1] > 0.5 && plateaus[16] > 0.5,
        "low g: {plateaus:?}"
    );
}

fn dvrlab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dvrlab"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// `dvrlab render --tf2d` renders a lit image on the CPU, times it on the reference path, and
/// refuses combinations it does not draw, and malformed files, with one line and exit code 1.
#[test]
fn the_cli_renders_and_refuses_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let tf = dir.path().join("tf.json");
    std::fs::write(
        &tf,
        r#"{"widgets": [{"shape": "triangle", "s": 0.5, "width": 0.6, "g": [0.2, 1], "rgba": [1, 0.8, 0.5, 0.8], "soft": 0.3}]}"#,
    )
    .unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(
        &bad,
        r#"{"widgets": [{"shape": "box", "s": [0.6, 0.4], "g": [0, 1], "rgba": [1, 1, 1, 1]}]}"#,
    )
    .unwrap();
    let out = dir.path().join("out.png");
    let (tf, bad, out) = (
        tf.to_str().unwrap(),
        bad.to_str().unwrap(),
        out.to_str().unwrap(),
    );
    let base = [
        "render",
        "--volume",
        "marschner-lobb:21",
        "--size",
        "48x48",
        "--quiet",
        "--out",
        out,
    ];
    let run = |extra: &[&str]| dvrlab(&[&base[..], extra].concat());

    let ok = run(&["--tf2d", tf]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let img = image::open(out).unwrap().to_rgb8();
    assert!(img.pixels().any(|p| p.0.iter().any(|&c| c > 64)), "black");
    let timed = run(&["--tf2d", tf, "--frames", "1"]);
    let stdout = String::from_utf8_lossy(&timed.stdout);
    assert!(stdout.contains("reference path"), "{stdout}");

    for (extra, needle) in [
        (
            &["--tf2d", bad][..],
            "widget 1 (box): s = [0.6, 0.4]: s0 exceeds s1",
        ),
        (
            &["--tf2d", "/nonexistent.json"],
            "cannot read 2-D transfer function",
        ),
        (
            &["--tf2d", tf, "--tf", "ramp"],
            "--tf2d is the transfer function",
        ),
        (
            &["--tf2d", tf, "--mode", "mip"],
            "--tf2d classifies --mode composite and absorption",
        ),
        (
            &["--tf2d", tf, "--classification", "preintegrated"],
            "--tf2d classifies --classification post or pre",
        ),
        (
            &["--tf2d", tf, "--backend", "gpu-2d"],
            "does not read a 2-D transfer function (--tf2d)",
        ),
        (
            &[
                "--tf2d",
                tf,
                "--backend",
                "gpu-3d",
                "--classification",
                "pre",
            ],
            "--tf2d on --backend gpu-3d classifies --classification post only",
        ),
    ] {
        let o = run(extra);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{extra:?}: {stderr}");
        assert!(stderr.contains(needle), "{extra:?}: {stderr}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{extra:?}: {stderr}");
    }
}

/// `dvrlab render --shadows` darkens a Phong-shaded image under an oblique light and
/// never brightens it, and is refused without shading, outside composite mode, on the GPU ray
/// caster and the 2-D slicer, with one line naming the flag.
#[test]
fn the_cli_draws_shadows_and_refuses_them_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let base = |out: &str| {
        vec![
            "render".to_string(),
            "--volume".into(),
            "marschner-lobb:33".into(),
            "--tf".into(),
            "ramp".into(),
            "--size".into(),
            "48x48".into(),
            "--quiet".into(),
            "--out".into(),
            out.to_string(),
            "--shading".into(),
            "phong".into(),
            "--light".into(),
            "1,0.2,0.8".into(),
        ]
    };
    let run = |args: Vec<String>| {
        Command::new(env!("CARGO_BIN_EXE_dvrlab"))
            .args(&args)
            .output()
            .expect("the binary runs")
    };
    let (lit, dark) = (path("lit.png"), path("dark.png"));
    assert!(run(base(&lit)).status.success());
    let mut shadowed = base(&dark);
    shadowed.push("--shadows".into());
    let out = run(shadowed);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (a, b) = (
        image::open(&lit).unwrap().to_rgb8(),
        image::open(&dark).unwrap().to_rgb8(),
    );
    let darker = a
        .pixels()
        .zip(b.pixels())
        .filter(|(p, q)| {
            q.0.iter().map(|&c| c as u32).sum::<u32>()
                < p.0.iter().map(|&c| c as u32).sum::<u32>()
        })
        .count();
    // Rounding to 8 bits may lift a channel by 1/255 where the light volume's T_L is 1.
    let brighter = a
        .pixels()
        .zip(b.pixels())
        .flat_map(|(p, q)| (0..3).map(move |c| q[c] as i32 - p[c] as i32))
        .max()
        .unwrap();
    assert!(darker > 200, "only {darker} pixels darkened");
    assert!(brighter <= 1, "a channel brightened by {brighter}/255");
    for (extra, needle) in [
        (vec!["--shadows"], "--shadows needs --shading phong"),
        (
            vec!["--shadows", "--mode", "threshold", "--iso", "0.5"],
            "--shadows needs --shading phong in composite mode",
        ),
        (vec!["--shadows", "--backend", "gpu-raycast"], "--shadows"),
        (
            vec!["--shadows", "--backend", "gpu-2d"],
            "--backend gpu-2d does not shade",
        ),
        (
            vec!["--shadows", "--backend", "gpu-3d", "--gradient", "sobel"],
            "--backend gpu-3d shades with central or forward differences",
        ),
    ] {
        let mut args = base(&path("x.png"));
        if extra.len() == 1 {
            // Without shading: drop --shading phong --light DX,DY,DZ.
            args.truncate(args.len() - 4);
        }
        args.extend(extra.iter().map(|s| s.to_string()));
        let o = run(args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{extra:?}: {stderr}");
        assert!(stderr.contains(needle), "{extra:?}: {stderr}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{extra:?}: {stderr}");
    }
}

/// `--backend gpu-3d --shadows` draws half-angle slices, and `--sampling view-planes` on the
/// CPU samples the same planes: the two images agree to the half-angle test's bound on the
/// same planes (tests/gpu.rs: mean ≤ 0.5/255, the two light-transport schemes), with one more
/// 1/255 of rounding to 8 bits, and the CPU's early termination at 0.99, which the slicer
/// does not do, within it. Needs an adapter (skips without one unless DVRLAB_REQUIRE_GPU=1).
#[cfg(feature = "gpu")]
#[test]
fn the_cli_draws_half_angle_shadows_on_the_3d_slicer() {
    #[path = "support/mod.rs"]
    mod support;
    if support::gpu().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let draw = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let o = Command::new(env!("CARGO_BIN_EXE_dvrlab"))
            .args([
                "render",
                "--volume",
                "marschner-lobb:33",
                "--size",
                "64x64",
                "--quiet",
                "--shading",
                "phong",
                "--light",
                "-1,0.4,-0.8",
                "--shadows",
                "--out",
                out.to_str().unwrap(),
            ])
            .args(extra)
            .output()
            .expect("the binary runs");
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{extra:?}: {stderr}");
        image::open(&out).unwrap().to_rgb8()
    };
    let gpu = draw("gpu.png", &["--backend", "gpu-3d"]);
    let cpu = draw("cpu.png", &["--sampling", "view-planes"]);
    let diffs: Vec<f64> = gpu
        .pixels()
        .zip(cpu.pixels())
        .flat_map(|(a, b)| (0..3).map(move |c| (a[c] as f64 - b[c] as f64).abs()))
        .collect();
    let mean = diffs.iter().sum::<f64>() / diffs.len() as f64;
    println!("gpu-3d against view-planes: mean {mean:.3}/255");
    assert!(mean <= 1.5, "mean {mean}/255");
    assert!(
        cpu.pixels().filter(|p| p.0.iter().any(|&c| c > 64)).count() > 500,
        "a blank image proves nothing"
    );
}
