//! Lesson 8: each demo's artifact is measured against its converged reference — large for
//! the artifact, below a stated bound with the remedy — and each panel's printed command
//! reproduces it. Panels are 96² here (the PSNRs at 96² and at the demos' 256² agree within
//! 0.5 dB, measured; the bounds leave at least 2 dB of margin on the values measured at 96²,
//! which are quoted beside each bound). The real volume is VTK's CT head, compiled in
//! (`data:vtk_headsq.nrrd`).

use dvrlab::demos::{DEMOS, Figure, Rendered, Session, figures};
use dvrlab::lessons::Unavailable;
use std::path::Path;

mod support;

const SIZE: u32 = 96;

fn render(name: &str) -> Vec<Result<Rendered, Unavailable>> {
    let mut session = Session::new();
    let out: Vec<Result<Rendered, Unavailable>> = figures(name)
        .iter()
        .map(|f| session.render(f, SIZE, None))
        .collect();
    for r in out.iter().flatten() {
        for n in &r.notes {
            println!("{}: {n}", r.file);
        }
    }
    out
}

/// The figure `file`, drawn or not.
fn drawn<'a>(
    rendered: &'a [Result<Rendered, Unavailable>],
    file: &str,
) -> &'a Result<Rendered, Unavailable> {
    rendered
        .iter()
        .find(|r| match r {
            Ok(r) => r.file == file,
            Err(u) => u.file == file,
        })
        .expect(file)
}

/// The figure `file`; panics with the reason if it could not be drawn.
fn figure<'a>(rendered: &'a [Result<Rendered, Unavailable>], file: &str) -> &'a Rendered {
    match drawn(rendered, file) {
        Ok(r) => r,
        Err(u) => panic!("{u}"),
    }
}

/// The PSNR of the panel labelled `label`; panics (with the skip notes) if it was skipped.
fn psnr(r: &Rendered, label: &str) -> f64 {
    match r.panel(label) {
        Some(p) => p.psnr,
        None => panic!("{}: no panel {label:?}; notes {:?}", r.file, r.notes),
    }
}

/// Too few samples along the ray alias; two per voxel converge; an uncorrected coarse step
/// changes the image far more than the coarse step itself.
#[test]
fn sampling_along_the_ray() {
    let r = render("sampling");
    for (file, coarse_max) in [("sampling-ml.png", 29.5), ("sampling-head.png", 25.5)] {
        let f = figure(&r, file);
        let (c20, c10, one) = (
            psnr(f, "1/20x (step 10)"),
            psnr(f, "1/10x (step 5)"),
            psnr(f, "1x (step 0.5)"),
        );
        let uncorrected = psnr(f, "1/10x, no opacity corr.");
        // Measured at 96²: ML 27.2 / 30.9 / 52.9 / 18.3; head 23.3 / 27.9 / 52.5 / 16.3 dB.
        assert!(
            c20 < coarse_max && c20 < c10 && c10 < one,
            "{file}: {c20} {c10} {one}"
        );
        assert!(one > 48.0, "{file}: 1x at {one} dB");
        assert!(
            uncorrected < c10 - 8.0,
            "{file}: uncorrected {uncorrected} vs {c10}"
        );
    }
    let f = figure(&r, "sampling-ml.png");
    let (s64, s640) = (psnr(f, "64 samples/ray"), psnr(f, "640 samples/ray"));
    // Measured 45.5 and 70.7 dB.
    assert!(s64 < 48.0 && s640 > 65.0, "{s64} {s640}");
}

/// Fewer rays than pixels alias in the image plane; supersampling converges.
#[test]
fn number_of_rays() {
    let r = render("rays");
    let f = figure(&r, "rays-ml.png");
    let v: Vec<f64> = [
        "1/2x rays",
        "1 ray per pixel",
        "2x2 supersampled",
        "3x3 supersampled",
    ]
    .iter()
    .map(|l| psnr(f, l))
    .collect();
    // Measured 36.9, 56.3, 68.8, 75.1 dB.
    assert!(v.windows(2).all(|w| w[0] + 5.0 < w[1]), "{v:?}");
    assert!(v[0] < 40.0 && v[3] > 70.0, "{v:?}");
}

/// The high-frequency TF: pre-classification is worst; pre-integration at 128 slices is
/// closer to the converged image than post-classification at 128 and within a bound of
/// post-classification at 284 (on the real head within 1.5 dB; on Marschner–Lobb, whose
/// s oscillates within a segment — which a table over the segment's ends cannot see — within
/// 7 dB); the GPU 3-D slicer's panels measure as the CPU's (within 0.5 dB).
#[test]
fn classification_aliasing_and_preintegration() {
    let r = render("classification");
    for (file, gain, to_284) in [
        ("classification-ml.png", 2.5, 7.0),
        ("classification-head.png", 3.0, 1.5),
    ] {
        let f = figure(&r, file);
        let pre = psnr(f, "128 slices, pre");
        let post = psnr(f, "128 slices, post");
        let post284 = psnr(f, "284 slices, post");
        let pi = psnr(f, "128, pre-integrated");
        // Measured: ML 23.5 / 30.3 / 40.0 / 34.2; head 21.2 / 22.9 / 27.9 / 27.6 dB.
        println!("{file}: pre {pre:.2}, post {post:.2}, post284 {post284:.2}, pi {pi:.2}");
        assert!(pre < post && post < post284, "{file}");
        assert!(
            pi > post + gain,
            "{file}: pre-integrated {pi} vs post {post}"
        );
        assert!(
            pi > post284 - to_284,
            "{file}: pre-integrated {pi} vs 284 {post284}"
        );
    }
    let gpu = match drawn(&r, "classification-gpu.png") {
        Ok(gpu) if gpu.panels.len() == 5 => gpu,
        other => {
            let why = match other {
                Ok(gpu) => format!("{:?}", gpu.notes),
                Err(u) => u.to_string(),
            };
            support::skip::<()>(format!("the GPU panels: {why}"));
            return;
        }
    };
    let cpu = figure(&r, "classification-ml.png");
    for p in &gpu.panels[1..] {
        assert!(p.renderer.starts_with("GPU"), "{}", p.renderer);
        let c = psnr(cpu, &p.label);
        assert!(
            (p.psnr - c).abs() < 0.5,
            "{}: GPU {} vs CPU {c}",
            p.label,
            p.psnr
        );
    }
}

/// A coarse table loses the peak (measured 26.2 against 34.2 dB for 256²).
#[test]
fn preintegration_table_resolution() {
    let r = render("preintegration");
    let f = figure(&r, "preintegration-render.png");
    let (coarse, fine) = (psnr(f, "table 16^2"), psnr(f, "table 256^2"));
    assert!(coarse + 5.0 < fine, "{coarse} {fine}");
    let tables = figure(&r, "preintegration-tables.png");
    assert_eq!(tables.notes.len(), 4, "{:?}", tables.notes);
    assert!(tables.image.width() > 500 && tables.image.height() > 400);
}

/// Quantization: each bit removed from the volume costs PSNR (normals of quantized data); a
/// short LUT loses the narrow peak; an 8-bit compositing buffer loses low opacities, more so
/// with more steps; 8 bits cannot hold four decades.
#[test]
fn quantization() {
    let r = render("quantization");
    let v = figure(&r, "quantization-volume.png");
    let bits: Vec<f64> = ["16 bits", "8 bits", "6 bits", "4 bits"]
        .iter()
        .map(|l| psnr(v, l))
        .collect();
    // Measured 84.2, 36.1, 25.1, 14.8 dB.
    assert!(bits.windows(2).all(|w| w[0] > w[1] + 5.0), "{bits:?}");
    assert!(bits[0] > 70.0 && bits[1] < 40.0, "{bits:?}");
    let l = figure(&r, "quantization-lut.png");
    let luts: Vec<f64> = ["LUT 16", "LUT 64", "LUT 256"]
        .iter()
        .map(|x| psnr(l, x))
        .collect();
    // Measured 14.1, 36.5, 54.2 dB.
    assert!(luts.windows(2).all(|w| w[0] + 10.0 < w[1]), "{luts:?}");
    let b = figure(&r, "quantization-buffer.png");
    let (u8_coarse, u8_fine, f32_fine) = (
        psnr(b, "u8 buffer, step 0.25"),
        psnr(b, "u8 buffer, step 0.1"),
        psnr(b, "f32 buffer, step 0.1"),
    );
    // Measured 26.3, 21.0, 75.4 dB.
    assert!(u8_fine < u8_coarse && u8_coarse < 30.0 && f32_fine > 60.0);
    let h = figure(&r, "quantization-hdr.png");
    let (h16, h8) = (psnr(h, "16 bits"), psnr(h, "8 bits"));
    // Measured 83.3 and 28.0 dB.
    assert!(h16 > 70.0 && h8 < 32.0, "{h16} {h8}");
}

/// The lag-1 correlation of the error image (summed channels) along rows, over pixel pairs
/// where either error is non-zero: near 1 for coherent banding (neighbours err alike), near 0
/// for noise.
fn error_correlation(img: &dvrlab::render::Image, reference: &dvrlab::render::Image) -> f64 {
    let w = img.width as usize;
    let e: Vec<f64> = img
        .pixels
        .iter()
        .zip(&reference.pixels)
        .map(|(a, b)| (*a - *b).element_sum() as f64)
        .collect();
    let pairs: Vec<(f64, f64)> = e
        .chunks(w)
        .flat_map(|row| row.windows(2).map(|p| (p[0], p[1])))
        .filter(|(a, b)| *a != 0.0 || *b != 0.0)
        .collect();
    let n = pairs.len() as f64;
    let (ma, mb) = (
        pairs.iter().map(|p| p.0).sum::<f64>() / n,
        pairs.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let cov = pairs.iter().map(|p| (p.0 - ma) * (p.1 - mb)).sum::<f64>();
    let va = pairs.iter().map(|p| (p.0 - ma).powi(2)).sum::<f64>();
    let vb = pairs.iter().map(|p| (p.1 - mb).powi(2)).sum::<f64>();
    cov / (va * vb).sqrt()
}

/// Jitter trades banding for noise: PSNR barely moves (both keep the coarse step's bias), but
/// the banded error is coherent — neighbouring pixels err alike along the rings, lag-1
/// correlation measured 0.85 — and the jittered error is noise (measured 0.18). At 256²:
/// at 96² the rings are finer than two pixels and both measure near 0.3.
#[test]
fn jitter_turns_banding_into_noise() {
    let mut session = Session::new();
    let f = session.render(&figures("jitter")[0], 256, None).unwrap();
    let reference = &f.panels[0].image;
    let banded = error_correlation(&f.panel("step 2").unwrap().image, reference);
    let jittered = error_correlation(&f.panel("step 2, jittered").unwrap().image, reference);
    println!("lag-1 error correlation: banded {banded:.3}, jittered {jittered:.3}");
    assert!(banded > 0.65 && jittered < 0.35, "{banded} {jittered}");
    let ss = psnr(&f, "jittered, 3x3 supersampled");
    assert!(ss > psnr(&f, "step 2, jittered") + 2.0, "{ss}");
}

/// Every demo's A/B panels (the viewer's preset) reproduce from their printed commands,
/// within 1/255 (the same code renders both; the PNG round trip is exact).
#[test]
fn printed_commands_reproduce_the_panels() {
    let dir = tempfile::tempdir().unwrap();
    let mut session = Session::new();
    for demo in DEMOS {
        let figure = figures(demo.name)
            .into_iter()
            .find(|f| matches!(f, Figure::Panels { .. }))
            .unwrap();
        let r = session.render(&figure, 48, Some(dir.path())).unwrap();
        let (a, b) = demo.ab;
        for shown in [&r.panels[a + 1], &r.panels[b + 1]] {
            let args = shell_words(&shown.command);
            assert_eq!(args[0], "dvrlab");
            let out_at = args.iter().position(|a| a == "--out").unwrap() + 1;
            let original = image::open(&args[out_at]).unwrap().to_rgb8();
            let again = dir.path().join("again.png");
            let mut run_args: Vec<String> = args[1..].to_vec();
            run_args[out_at - 1] = again.display().to_string();
            run_args.push("--quiet".into());
            // From a folder outside the repository: the commands name the compiled-in head.
            let run = std::process::Command::new(env!("CARGO_BIN_EXE_dvrlab"))
                .args(&run_args)
                .current_dir(dir.path())
                .output()
                .unwrap();
            assert!(
                run.status.success(),
                "{}: {}",
                shown.command,
                String::from_utf8_lossy(&run.stderr)
            );
            let cli = image::open(&again).unwrap().to_rgb8();
            let worst = cli
                .pixels()
                .zip(original.pixels())
                .flat_map(|(p, q)| (0..3).map(move |c| p[c].abs_diff(q[c])))
                .max()
                .unwrap();
            assert!(worst <= 1, "{}: {worst}/255 apart", shown.command);
        }
    }
    assert!(Path::new(dir.path()).read_dir().unwrap().count() > 10);
}

/// The commands hold no quoting (paths without spaces): split on whitespace.
fn shell_words(command: &str) -> Vec<String> {
    command.split_whitespace().map(String::from).collect()
}
