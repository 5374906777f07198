//! Two-dimensional transfer functions end to end: the reference renderer reads g where it
//! samples, `dvrlab render --tf2d` renders on the CPU, and refuses what it does not draw with
//! one line naming the flag.

use dvrlab::camera::{AxisView, Camera, Projection, View};
use dvrlab::gradient::GradientSettings;
use dvrlab::render::{RenderSettings, render};
use dvrlab::tf2d::{GradientClassifier, Shape, Tf2d, Widget};
use dvrlab::volume::ScalarField;
use glam::Vec3;
use std::process::{Command, Output};

/// A sphere's indicator blurred across its surface: s = ½·erfc((ρ − r)/(√2·σ)) on an `n`³
/// grid, s ≈ 1 inside, 0 outside, and ‖∇s‖ large only within about σ of the surface.
fn blurred_sphere(n: usize, r: f64, sigma: f64) -> ScalarField {
    let c = 0.5 * (n - 1) as f64;
    ScalarField::from_fn([n, n, n], Vec3::ONE, |i, j, k| {
        let rho =
            ((i as f64 - c).powi(2) + (j as f64 - c).powi(2) + (k as f64 - c).powi(2)).sqrt();
        (0.5 * libm::erfc((rho - r) / (std::f64::consts::SQRT_2 * sigma))) as f32
    })
    .unwrap()
}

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
    let field = blurred_sphere(33, 9.0, 1.5);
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
            &["--tf2d", tf, "--backend", "gpu-raycast"],
            "does not read a 2-D transfer function (--tf2d)",
        ),
    ] {
        let o = run(extra);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{extra:?}: {stderr}");
        assert!(stderr.contains(needle), "{extra:?}: {stderr}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{extra:?}: {stderr}");
    }
}
