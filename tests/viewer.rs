//! The viewer driven headlessly with egui_kittest: its lesson panel comes from the registry,
//! toggles change the image, a rejected file keeps the previous volume, and a snapshot of the
//! window on Mesa's lavapipe (the renderer the snapshot was recorded on; other GPUs' text
//! rasterisation differs, so the snapshot is compared only where lavapipe is the adapter).
#![cfg(all(feature = "viewer", feature = "gpu"))]

use dvrlab::lessons::LESSONS;
use dvrlab::viewer::Viewer;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use std::path::Path;

mod support;

fn harness(viewer: Viewer) -> Harness<'static, Viewer> {
    Harness::builder()
        .with_size(egui::vec2(1100.0, 760.0))
        .build_ui_state(|ui, v: &mut Viewer| v.ui(ui), viewer)
}

/// Whether a GPU adapter opens; without one the GPU tests say why and skip, unless
/// DVRLAB_REQUIRE_GPU=1 (CI), which makes that a failure.
fn gpu_available() -> bool {
    support::gpu().is_some()
}

fn viewer() -> Viewer {
    // Inline rendering: every frame is ready when `run` returns; no timings in the window.
    let mut v = Viewer::new("marschner-lobb:21", false, None).unwrap();
    v.show_timing = false;
    v
}

#[test]
fn the_panel_lists_every_lesson_of_the_registry() {
    let h = harness(viewer());
    for l in LESSONS {
        let title = format!("{}. {}", l.number, l.title);
        assert!(
            h.query_by_label(&title).is_some(),
            "{title} missing from the panel"
        );
    }
}

#[test]
fn toggling_shading_changes_the_image() {
    let mut h = harness(viewer());
    h.run();
    let before = h.state().frame.as_ref().unwrap().image.pixels.clone();
    h.get_by_label("5. Phong illumination").click();
    h.run();
    h.get_by_label("Phong shading").click();
    h.run();
    assert!(h.state().state.settings.shading.is_some());
    let after = &h.state().frame.as_ref().unwrap().image.pixels;
    let changed = before
        .iter()
        .zip(after)
        .filter(|(a, b)| (**a - **b).abs().max_element() > 0.02)
        .count();
    assert!(changed > 1000, "only {changed} pixels changed");
}

#[test]
fn a_rejected_file_keeps_the_volume_and_shows_the_error() {
    let mut v = viewer();
    let before = v.summary().to_string();
    v.open("/no/such/volume.nrrd");
    let mut h = harness(v);
    h.run();
    assert_eq!(h.state().summary(), before);
    assert!(
        h.query_by_label_contains("/no/such/volume.nrrd").is_some(),
        "the loader's message is not shown"
    );
}

/// The main window as recorded on lavapipe; `UPDATE_SNAPSHOTS=1` rewrites it. Skipped (with
/// the reason) where the adapter is not lavapipe, unless DVRLAB_REQUIRE_GPU=1 demands one.
#[test]
fn snapshot_of_the_main_window() {
    if !lavapipe_or_skip() {
        return;
    }
    let mut h = Harness::builder()
        .with_size(egui::vec2(1100.0, 760.0))
        .wgpu()
        .build_ui_state(|ui, v: &mut Viewer| v.ui(ui), viewer());
    h.run();
    h.snapshot_options("viewer-main", &snapshot_options());
    // The A/B compare mode with a 16× coarser B, and the ray probe of a click on B.
    h.state_mut().capture_a();
    h.state_mut().state.settings.step = 8.0;
    h.run();
    h.get_by_label("rendered view").click();
    h.run();
    h.snapshot_options("viewer-compare-probe", &snapshot_options());
}

/// The snapshots were recorded on Mesa's lavapipe (llvmpipe, Vulkan) and are compared only
/// there: per pixel, kittest's YIQ distance threshold 0.6 (its default, which absorbs
/// anti-aliasing differences between Mesa builds), and no failing pixel allowed.
fn snapshot_options() -> egui_kittest::SnapshotOptions {
    egui_kittest::SnapshotOptions::new()
        .threshold(0.6)
        .max_failed_pixels(0)
}

/// Whether the adapter is lavapipe, the renderer the snapshots were recorded on; prints why
/// not and returns false, or panics where DVRLAB_REQUIRE_GPU=1 demands lavapipe.
fn lavapipe_or_skip() -> bool {
    match support::gpu() {
        Some(g) if g.info.contains("llvmpipe") => true,
        Some(g) => support::skip(format!(
            "snapshots are recorded on lavapipe, not {}",
            g.info
        ))
        .unwrap_or(false),
        None => false,
    }
}

/// A malformed file (a NRRD header that lies about its size) shows the loader's message in
/// the window and keeps the previous volume.
#[test]
fn a_malformed_file_keeps_the_volume_and_shows_the_error() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.nrrd");
    std::fs::write(
        &bad,
        "NRRD0004\ntype: float\ndimension: 3\nsizes: 64 64 64\nencoding: raw\nendian: little\n\n0123",
    )
    .unwrap();
    let mut v = viewer();
    let before = v.summary().to_string();
    v.open(bad.to_str().unwrap());
    let error = v.error.clone().expect("an error");
    let mut h = harness(v);
    h.run();
    assert_eq!(h.state().summary(), before);
    assert!(
        h.query_by_label_contains(&error).is_some(),
        "the loader's message {error:?} is not shown"
    );
}

/// The exported command line reproduces the viewer's full frame exactly (±1/255 for the PNG
/// round trip, which is exact here: the same code renders both).
#[test]
fn exported_command_line_reproduces_the_frame() {
    use dvrlab::classification::preset;
    use dvrlab::illumination::{Light, Phong};
    use dvrlab::render::{ScalarColour, Shading};
    use dvrlab::traversal::Mode;
    use dvrlab::viewer::Sampling;
    let dir = tempfile::tempdir().unwrap();
    let mut states = Vec::new();
    let mut v = viewer();
    states.push(v.state.clone());
    v.state.azimuth = -50.0;
    v.state.zoom = 1.7;
    v.state.tf_name = "ct".into();
    v.state.settings.shading = Some(Shading {
        phong: Phong {
            k_s: 0.7,
            two_sided: false,
            ..Phong::default()
        },
        light: Light::Directional(glam::Vec3::new(1.0, 0.0, 1.0)),
    });
    v.state.settings.filter = dvrlab::reconstruction::Filter::CatmullRom;
    v.state.settings.highlight_guarded = true;
    states.push(v.state.clone());
    v.state.settings.mode = Mode::Threshold { iso: 0.45 };
    v.state.settings.scalar_colour = ScalarColour::Tf;
    v.state.perspective = false;
    states.push(v.state.clone());
    v.state.settings.mode = Mode::Mip;
    v.state.settings.scalar_colour = ScalarColour::Grey;
    v.state.axis = Some(dvrlab::camera::AxisView::NegY);
    states.push(v.state.clone());
    v.state.settings.mode = Mode::Composite;
    v.state.settings.shading = None;
    v.state.settings.jitter = Some(1);
    v.state.settings.early_termination = 0.9;
    v.state.sampling = Sampling::Planes(dvrlab::slicing::Slicing::ViewAligned);
    v.state.slices = 60;
    states.push(v.state.clone());
    for (i, state) in states.into_iter().enumerate() {
        let mut v = viewer();
        v.state = state;
        let tf = v.state.tf_name.clone();
        assert!(preset(&tf).is_some());
        v.select_tf(&tf);
        v.update_frames();
        let frame = v.frame.as_ref().unwrap().image.to_rgb8();
        let out = dir.path().join(format!("cli{i}.png"));
        eprintln!("state {i}");
        assert_cli_reproduces(&v.state, &frame, out.to_str().unwrap());
    }
}

/// Runs `dvrlab render` with `state`'s exported command into `out`, and holds its image to
/// the viewer's `frame` within 1/255 per channel (the same renderer, rounded to 8 bits once on
/// each side). Returns the command's arguments.
fn assert_cli_reproduces(
    state: &dvrlab::viewer::ViewState,
    frame: &image::RgbImage,
    out: &str,
) -> Vec<String> {
    let mut args = vec!["render".to_string(), "--quiet".to_string()];
    args.extend(state.command_line(out, dvrlab::viewer::FULL_SIZE));
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_dvrlab"))
        .args(&args)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    let cli = image::open(out).unwrap().to_rgb8();
    assert_eq!(cli.dimensions(), frame.dimensions());
    let worst = cli
        .pixels()
        .zip(frame.pixels())
        .flat_map(|(a, b)| (0..3).map(move |c| a[c].abs_diff(b[c])))
        .max()
        .unwrap();
    assert!(worst <= 1, "{worst}/255 apart; {args:?}");
    args
}

/// The TF editor: a click off the points adds a control point there and makes the TF
/// "custom" (so the exported command writes it to a file); a right-click on it deletes it.
#[test]
fn the_tf_editor_adds_and_deletes_points() {
    let mut h = harness(viewer());
    h.run();
    h.get_by_label("2. Classification").click();
    h.run();
    let before = h.state().state.tf.points().len();
    // A click in the middle: a new point at s = 0.5, α = 0.5.
    h.get_by_label("transfer function editor").click();
    h.run();
    let tf = &h.state().state.tf;
    assert_eq!(tf.points().len(), before + 1, "no point added");
    assert!(
        (tf.eval(0.5).w - 0.5).abs() < 0.05,
        "α at 0.5 is {}",
        tf.eval(0.5).w
    );
    assert_eq!(h.state().state.tf_name, "custom");
    assert!(h.state().state.tf_export("x.png").is_some());
    // A right-click on it removes it again.
    h.get_by_label("transfer function editor").click_secondary();
    h.run();
    assert_eq!(
        h.state().state.tf.points().len(),
        before,
        "the point was not deleted"
    );
}

/// Dragging a control point moves it: the first point (s = 0, α = 0, the editor's
/// bottom-left corner) dragged up by about half the editor's height gets α near 0.5 (within
/// 0.15: the drag is detected a few pixels after the press, and the accessible rect the test
/// aims with need not match the painted one to the pixel) and stays at s ≈ 0.
#[test]
fn the_tf_editor_moves_points() {
    let mut h = harness(viewer());
    h.run();
    h.get_by_label("2. Classification").click();
    h.run();
    let rect = h.get_by_label("transfer function editor").rect();
    let corner = egui::pos2(rect.left() + 1.0, rect.bottom() - 1.0);
    h.hover_at(corner);
    h.run();
    h.drag_at(corner);
    h.run();
    for k in 1..=6 {
        h.hover_at(corner - egui::vec2(0.0, rect.height() / 2.0 * k as f32 / 6.0));
        h.run();
    }
    h.drop_at(corner - egui::vec2(0.0, rect.height() / 2.0));
    h.run();
    let first = h.state().state.tf.points()[0];
    assert!(
        (first.rgba[3] - 0.5).abs() < 0.15,
        "the first point's α is {}",
        first.rgba[3]
    );
    assert!(first.s < 0.01, "s = {}", first.s);
    assert_eq!(h.state().state.tf_name, "custom");
}

/// Each lesson's panel opened in the window, as recorded on lavapipe (see
/// `snapshot_of_the_main_window`); each snapshot is its lesson folder's `panel.png`, beside
/// the panel's code.
#[test]
fn snapshots_of_each_lesson_panel() {
    if !lavapipe_or_skip() {
        return;
    }
    let mut results = egui_kittest::SnapshotResults::new();
    for l in LESSONS {
        let mut h = Harness::builder()
            .with_size(egui::vec2(1100.0, 900.0))
            .wgpu()
            .build_ui_state(|ui, v: &mut Viewer| v.ui(ui), viewer());
        h.run();
        if l.number != 1 {
            // Lesson 1 starts open; close it so that the lesson shown has the room.
            let first = &LESSONS[0];
            h.get_by_label(&format!("{}. {}", first.number, first.title))
                .click();
            h.run();
            h.get_by_label(&format!("{}. {}", l.number, l.title))
                .click();
            h.run();
        }
        let folder = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("src/lessons")
            .join(l.folder);
        h.snapshot_options("panel", &snapshot_options().output_path(folder));
        results.extend_harness(&mut h);
    }
    results.unwrap();
}

/// The A/B compare mode: identical settings are infinitely close; a 20× coarser step in B
/// lowers the PSNR to a finite value and lights the difference image; swapping exchanges the
/// settings.
#[test]
fn compare_mode_shows_the_difference_and_psnr() {
    let mut v = viewer();
    v.capture_a();
    v.update_frames();
    let c = v
        .frame
        .as_ref()
        .unwrap()
        .compare
        .as_ref()
        .expect("compare frame");
    assert_eq!(c.psnr, f64::INFINITY);
    assert!(c.difference.pixels.iter().all(|p| *p == glam::Vec3::ZERO));
    v.state.settings.step = 8.0;
    v.update_frames();
    let c = v.frame.as_ref().unwrap().compare.as_ref().unwrap();
    assert!(c.psnr.is_finite() && c.psnr < 40.0, "PSNR {}", c.psnr);
    let lit = c
        .difference
        .pixels
        .iter()
        .filter(|p| p.max_element() > 0.05)
        .count();
    assert!(lit > 500, "{lit} difference pixels");
    v.swap_ab();
    assert_eq!(v.state.settings.step, 0.5);
    assert_eq!(v.compare.a.as_ref().unwrap().settings.step, 8.0);
    let mut h = harness(v);
    h.run();
    assert!(h.query_by_label_contains("PSNR of B against A").is_some());
}

/// A click on the rendered view probes the ray through that pixel and opens the plot window;
/// its last sample composes to the pixel the frame shows (the frame uses early termination at
/// 0.99, so within 0.01 + 1/255 per channel).
#[test]
fn clicking_the_view_probes_the_ray() {
    let mut h = harness(viewer());
    h.run();
    h.get_by_label("rendered view").click();
    h.run();
    let dvrlab::viewer::RayProbe {
        pixel: (x, y),
        samples,
    } = h.state().ray_probe.clone().expect("a probe");
    assert!(samples.len() > 10, "{} samples", samples.len());
    assert!(h.query_by_label("ray probe").is_some(), "no probe window");
    let last = samples.last().unwrap();
    let pixel = h.state().frame.as_ref().unwrap().image.get(x, y);
    let c = last.colour; // black background
    assert!(
        (c - pixel).abs().max_element() < 0.01 + 1.0 / 255.0,
        "{c} vs {pixel}"
    );
    assert!(
        last.opacity > 0.1,
        "the centre ray sees the volume (A = {})",
        last.opacity
    );
}

/// Export writes the PNG at 1× and 2× the frame's side, with the command that reproduces it;
/// a turntable writes numbered frames that differ.
#[test]
fn export_writes_pngs_commands_and_turntables() {
    let dir = tempfile::tempdir().unwrap();
    let mut v = viewer();
    v.export.scale = 2;
    let out = dir.path().join("view.png");
    v.export_png(out.to_str().unwrap());
    assert_eq!(v.error, None);
    let png = image::open(&out).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (1024, 1024));
    let command = std::fs::read_to_string(dir.path().join("view.txt")).unwrap();
    assert!(command.contains("--size 1024x1024"), "{command}");
    v.export.turntable_frames = 4;
    let tt = dir.path().join("turntable");
    v.export_turntable(tt.to_str().unwrap());
    assert_eq!(v.error, None, "{:?}", v.status);
    let frames: Vec<_> = (0..4)
        .map(|i| {
            image::open(tt.join(format!("frame_{i:03}.png")))
                .unwrap()
                .to_rgb8()
        })
        .collect();
    assert!(frames[0] != frames[1] && frames[1] != frames[2]);
    assert!(tt.join("frame_003.txt").exists());
}

/// The threaded viewer loads off the UI thread: `open` returns at once with the load pending,
/// and the volume arrives through the worker's replies (polled here for up to a minute).
#[test]
fn loads_run_off_the_ui_thread() {
    let mut v = Viewer::new("marschner-lobb:21", true, None).unwrap();
    v.open("sphere:64");
    assert_eq!(v.loading.as_deref(), Some("sphere:64"));
    let start = std::time::Instant::now();
    while v.loading.is_some() && start.elapsed().as_secs() < 60 {
        v.update_frames();
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert_eq!(v.state.volume_spec, "sphere:64");
    assert!(v.summary().starts_with("64×64×64"), "{}", v.summary());
}

/// Progressive refinement, as `dvrlab bench --viewer` measures it: while the camera turns,
/// the threaded viewer shows coarse frames (a quarter of the side); once it stops, the frame
/// shown is the full-quality one of the final view, the same image the CPU renders for that
/// state (±1/255: one renderer, one state). No timing is asserted (speed lives in the
/// benchmark), only that frames arrive during motion and the last one is right.
#[test]
fn moving_shows_coarse_frames_then_the_full_one() {
    let mut v = Viewer::new("marschner-lobb:21", true, None).unwrap();
    // The first full frame before the camera moves (as the benchmark does), and motion long
    // enough for coarse frames to arrive while the other tests load both cores.
    v.measure_motion(60.0, 0.0);
    let m = v.measure_motion(60.0, 2.0);
    assert!(m.frames_per_s > 0.0, "{m:?}");
    assert!(
        m.full_after_ms < 10_000.0,
        "no full frame after stopping: {m:?}"
    );
    let frame = v.frame.as_ref().expect("a frame");
    assert!(!frame.coarse);
    assert_eq!(frame.image.width, dvrlab::view::FULL_SIZE);
    let (expected, _) = v.state.render_cpu(v.field(), dvrlab::view::FULL_SIZE);
    let d = frame
        .image
        .max_difference(&expected)
        .expect("the same size");
    assert!(d <= 1.0 / 255.0, "{d}");
}

/// The frame of the viewer's current state, drawn now, and the line naming its renderer.
fn frame_of(v: &mut Viewer) -> (image::RgbImage, String) {
    v.update_frames();
    let f = v.frame.as_ref().unwrap();
    (f.image.to_rgb8(), f.renderer.clone())
}

/// A GPU frame against the CPU's, 8-bit per channel: mean ≤ 0.25 and p99 ≤ 1 levels (the
/// parity tests' bounds, the same float paths), and not black.
fn assert_gpu_frame_matches(gpu: &image::RgbImage, cpu: &image::RgbImage) {
    assert_gpu_frame_within(gpu, cpu, (0.25, 1));
}

/// A GPU frame against the CPU's, 8-bit per channel, within a mean of `mean_max` and a p99 of
/// `p99_max` levels, and not black.
fn assert_gpu_frame_within(
    gpu: &image::RgbImage,
    cpu: &image::RgbImage,
    (mean_max, p99_max): (f64, u8),
) {
    let mut d: Vec<u8> = gpu
        .pixels()
        .zip(cpu.pixels())
        .flat_map(|(p, q)| (0..3).map(move |c| p[c].abs_diff(q[c])))
        .collect();
    let mean = d.iter().map(|&x| x as f64).sum::<f64>() / d.len() as f64;
    d.sort_unstable();
    let p99 = d[d.len() * 99 / 100];
    assert!(mean <= mean_max && p99 <= p99_max, "mean {mean}, p99 {p99}");
    assert!(cpu.pixels().any(|p| p[0] > 32), "a black frame");
}

/// The GPU backend in the viewer: a view-aligned state drawn by the slicer matches the CPU's
/// plane sampling of the same planes (mean ≤ 0.25/255 and p99 ≤ 1.5/255: tests/gpu.rs's
/// bounds, the same float paths), unshaded and with Phong; with shadows, the half-angle
/// slices match the CPU on the same planes; a state the slicer cannot draw (gradient
/// opacity) falls back to the CPU and says why. Skipped without an adapter unless
/// DVRLAB_REQUIRE_GPU=1.
#[test]
fn gpu_backend_in_the_viewer() {
    use dvrlab::viewer::{Backend, Sampling};
    if !gpu_available() {
        return;
    }
    let mut v = viewer();
    v.state.sampling = Sampling::Planes(dvrlab::slicing::Slicing::ViewAligned);
    v.state.slices = 64;
    v.update_frames();
    let cpu = v.frame.as_ref().unwrap().image.to_rgb8();
    assert_eq!(v.frame.as_ref().unwrap().renderer, "CPU");
    v.state.backend = Backend::Gpu;
    v.update_frames();
    let frame = v.frame.as_ref().unwrap();
    assert!(
        frame.renderer.starts_with("GPU: 64 slices"),
        "{}",
        frame.renderer
    );
    assert_gpu_frame_matches(&frame.image.to_rgb8(), &cpu);
    let command = v.state.command_line("x.png", 512).join(" ");
    assert!(
        command.contains("--backend gpu-3d --slices 64"),
        "{command}"
    );
    // Phong: the 3-D slicer shades as the CPU does on the same planes.
    v.state.settings.shading = Some(dvrlab::render::Shading {
        phong: dvrlab::illumination::Phong::default(),
        light: dvrlab::illumination::Light::Directional(
            dvrlab::lessons::l11_tf2d_shadows::figures::OBLIQUE_LIGHT,
        ),
    });
    let both = |v: &mut Viewer| {
        v.state.backend = Backend::Cpu;
        let (cpu, _) = frame_of(v);
        v.state.backend = Backend::Gpu;
        let (gpu, renderer) = frame_of(v);
        (cpu, gpu, renderer)
    };
    let (cpu, gpu, renderer) = both(&mut v);
    assert!(renderer.starts_with("GPU: 64 slices"), "{renderer}");
    assert_gpu_frame_matches(&gpu, &cpu);
    // Shadows: half-angle slices, which the CPU samples with its light volume. 8-bit frames
    // against tests/gpu.rs's bounds on the same planes (mean 0.5/255, p99 6/255, the two
    // light schemes), each raised by a level of rounding.
    v.state.settings.shadows = true;
    let (cpu, gpu, renderer) = both(&mut v);
    assert!(
        renderer.starts_with("GPU: 64 half-angle slices"),
        "{renderer}"
    );
    assert_gpu_frame_within(&gpu, &cpu, (1.5, 7));
    // What the slicer does not draw falls back to the CPU and says why.
    v.state.settings.gradient_opacity = Some(0.5);
    let (_, renderer) = frame_of(&mut v);
    assert!(
        renderer.starts_with("CPU (the GPU slicer renders composite"),
        "{renderer}"
    );
}

/// The GPU ray caster in the viewer (lesson 10): the full frame matches the CPU's (mean ≤
/// 0.25/255, p99 ≤ 1/255: tests/raycast.rs's bounds, on 8-bit frames), the line under the
/// image names it and the command line carries `--backend gpu-raycast`; a new TF draws the
/// new TF's image; a setting it does not draw (an 8-bit buffer) falls back to the CPU and
/// says why. Skipped without an adapter unless DVRLAB_REQUIRE_GPU=1.
#[test]
fn gpu_raycasting_in_the_viewer() {
    use dvrlab::viewer::Backend;
    if !gpu_available() {
        return;
    }
    let mut v = viewer();
    let (cpu, renderer) = frame_of(&mut v);
    assert!(renderer.starts_with("CPU"), "{renderer}");
    v.state.backend = Backend::GpuRaycast;
    let (gpu, renderer) = frame_of(&mut v);
    assert!(renderer.starts_with("GPU ray casting on "), "{renderer}");
    assert_gpu_frame_matches(&gpu, &cpu);
    let command = v.state.command_line("x.png", 512).join(" ");
    assert!(command.contains("--backend gpu-raycast"), "{command}");
    // Another TF: the ray caster's LUT is replaced, and the frame is that TF's.
    v.state.select_tf("peak");
    let (gpu, _) = frame_of(&mut v);
    v.state.backend = Backend::Cpu;
    let (cpu, _) = frame_of(&mut v);
    assert_gpu_frame_matches(&gpu, &cpu);
    v.state.backend = Backend::GpuRaycast;
    v.state.settings.buffer = dvrlab::render::Buffer::U8;
    let (_, renderer) = frame_of(&mut v);
    assert!(
        renderer.starts_with("CPU (the GPU ray caster does not draw --buffer u8"),
        "{renderer}"
    );
}

/// A lost GPU device (destroyed as a driver reset would) never takes the viewer down: the
/// next frame is drawn on the CPU with the reason under the image — the same image the CPU
/// draws — and the frame after that opens a new device and is the GPU's again.
#[test]
fn lost_gpu_device_falls_back_and_recovers() {
    use dvrlab::viewer::{Backend, Sampling};
    if !gpu_available() {
        return;
    }
    // A frame is drawn when the state changes; 64 and 65 slices alternate to ask for one.
    let mut v = viewer();
    v.state.sampling = Sampling::Planes(dvrlab::slicing::Slicing::ViewAligned);
    v.state.slices = 65;
    v.update_frames();
    let cpu = v.frame.as_ref().unwrap().image.clone();
    v.state.backend = Backend::Gpu;
    v.state.slices = 64;
    v.update_frames();
    let renderer = v.frame.as_ref().unwrap().renderer.clone();
    assert!(renderer.starts_with("GPU: 64 slices"), "{renderer}");
    v.lose_gpu_device();
    v.state.slices = 65;
    v.update_frames();
    let frame = v.frame.as_ref().unwrap();
    assert!(
        frame
            .renderer
            .starts_with("CPU (the GPU failed: the GPU device was lost (Destroyed)")
            && frame
                .renderer
                .contains("a new device opens on the next frame"),
        "{}",
        frame.renderer
    );
    assert_eq!(
        frame.image.pixels, cpu.pixels,
        "the fallback is the CPU's image"
    );
    v.state.slices = 64;
    v.update_frames();
    let renderer = &v.frame.as_ref().unwrap().renderer;
    assert!(
        renderer.starts_with("GPU: 64 slices"),
        "recovered: {renderer}"
    );
}

/// Lesson 8's presets load the demo's artifact as A and its remedy as B: for the
/// classification demo, post-classified against pre-integrated, 128 view-aligned slices; the
/// frame then carries A's image and a finite PSNR, and B's command names pre-integration.
#[test]
fn demo_presets_load_into_the_compare_mode() {
    use dvrlab::render::Classification;
    let mut v = Viewer::new("marschner-lobb:41", false, None).unwrap();
    v.load_demo("classification");
    let a = v.compare.a.clone().expect("A is set");
    assert_eq!(a.settings.classification, Classification::Post);
    assert_eq!(
        v.state.settings.classification,
        Classification::PreIntegrated
    );
    assert_eq!(v.state.tf_name, "peak");
    v.update_frames();
    let frame = v.frame.as_ref().unwrap();
    let c = frame.compare.as_ref().expect("a compare frame");
    assert!(c.psnr.is_finite() && c.psnr > 20.0, "PSNR {}", c.psnr);
    let command = v.state.command_line("x.png", 512).join(" ");
    assert!(
        command.contains("--classification preintegrated"),
        "{command}"
    );
    assert!(
        command.contains("--sampling view-planes --slices 128"),
        "{command}"
    );
    // A demo on another volume loads it (inline here) and keeps its settings.
    v.load_demo("jitter");
    assert_eq!(v.state.volume_spec, "sphere:64");
    assert_eq!(v.state.settings.jitter, Some(1));
    assert_eq!(v.compare.a.as_ref().unwrap().settings.jitter, None);
}

/// A student's stages swap into the viewer's frames: with the crate's own trilinear as the
/// "student's", the labs' renderer draws the frame (and says so), and a broken stage changes
/// it.
#[test]
fn a_students_stage_renders_in_the_viewer() {
    use dvrlab::labs::{Reference, Stages, Trilinear};
    use std::sync::Arc;
    struct Broken;
    impl Trilinear for Broken {
        fn trilinear(&self, c: &[f32; 8], _: glam::Vec3) -> f32 {
            c[0]
        }
    }
    let mut v = viewer();
    v.source = Some(Arc::new(Stages {
        trilinear: Some(Arc::new(Reference)),
        ..Default::default()
    }));
    v.update_frames();
    let frame = v.frame.as_ref().unwrap();
    assert!(
        frame.renderer.contains("labs' renderer"),
        "{}",
        frame.renderer
    );
    assert!(
        frame.renderer.contains("lab03_trilinear"),
        "{}",
        frame.renderer
    );
    let good = frame.image.clone();
    assert!(
        good.pixels.iter().any(|p| p.max_element() > 0.2),
        "a black frame"
    );
    let mut v = viewer();
    v.source = Some(Arc::new(Stages {
        trilinear: Some(Arc::new(Broken)),
        ..Default::default()
    }));
    v.update_frames();
    assert_ne!(v.frame.as_ref().unwrap().image, good);
}

/// Window/level and the cut in the viewer: a right-drag makes and moves a window/level TF
/// (right raises the level, down narrows the window), the cut's settings reach the frame, and
/// the export command reproduces both (`--crop`, `--clip-plane`, `--cap`, and a TF file that
/// records the window).
#[test]
fn window_level_and_the_cut() {
    use dvrlab::classification::Window;
    use dvrlab::clipping::{Clip, ClipPlane, CropBox};
    let mut v = viewer();
    v.update_frames();
    let plain = v.frame.as_ref().unwrap().image.clone();
    v.drag_window(0.0, 0.0);
    assert_eq!(
        v.state.tf.window_of(),
        Some(Window {
            centre: 0.5,
            width: 1.0
        }),
        "a right-drag starts from the full range"
    );
    v.drag_window(0.1, 0.5);
    let w = v.state.tf.window_of().unwrap();
    assert!((w.centre - 0.6).abs() < 1e-6 && (w.width - (-0.5f32).exp()).abs() < 1e-6);
    v.update_frames();
    let windowed = v.frame.as_ref().unwrap().image.clone();
    assert!(
        windowed.psnr(&plain).unwrap() < 40.0,
        "the window changes the image"
    );
    let dims = [21, 21, 21];
    v.state.settings.clip = Clip {
        crop: Some(CropBox::new([0, 0, 0], [20, 10, 20], dims).unwrap()),
        plane: Some(ClipPlane::new(glam::Vec3::new(1.0, 0.0, 0.0), 12.0).unwrap()),
        cap: true,
    };
    v.update_frames();
    let cut = v.frame.as_ref().unwrap().image.clone();
    assert!(
        cut.psnr(&windowed).unwrap() < 40.0,
        "the cut changes the image"
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.png");
    let out = out.to_str().unwrap();
    let command = v.state.command_line(out, 64).join(" ");
    assert!(
        command.contains("--crop 0,20,0,10,0,20")
            && command.contains("--clip-plane 1,0,0,12 --cap"),
        "{command}"
    );
    let (tf_path, tf_json) = v.state.tf_export(out).expect("a window TF is exported");
    assert!(tf_json.contains("\"window\""), "{tf_json}");
    assert!(command.contains(&*tf_path.to_string_lossy()), "{command}");
}

/// Lesson 9's toggle: the fast path draws the frame until it is switched off, then the
/// lessons' renderer does, with no fewer samples and the same image (within the fast path's
/// 2/255, so a PSNR above 40 dB), and the command line says `--reference`.
#[test]
fn the_fast_path_toggle() {
    let mut v = viewer();
    let draw = |v: &mut dvrlab::viewer::Viewer| {
        v.update_frames();
        let f = v.frame.as_ref().unwrap();
        (f.renderer.clone(), f.stats.samples, f.image.clone())
    };
    let (fast, fast_samples, fast_image) = draw(&mut v);
    assert!(fast.contains("fast path"), "{fast}");
    v.state.fast_path = false;
    let (reference, samples, image) = draw(&mut v);
    assert!(!reference.contains("fast path"), "{reference}");
    // The default TF has opacity nearly everywhere here: few blocks to skip.
    assert!(samples >= fast_samples, "{samples} against {fast_samples}");
    let psnr = image.psnr(&fast_image).unwrap();
    assert!(psnr > 40.0, "PSNR {psnr}");
    assert!(
        v.state
            .command_line("x.png", 64)
            .contains(&"--reference".to_string())
    );
}

/// A volume opened while the state quantizes is drawn from its own quantized copy, not the
/// previous volume's (the caches a frame is made from are dropped with the volume).
#[test]
fn a_new_volume_is_quantized_afresh() {
    let quantized = |spec: &str| {
        let mut v = Viewer::new(spec, false, None).unwrap();
        v.state.quantize = Some(3);
        v.update_frames();
        v
    };
    let mut v = quantized("marschner-lobb:21");
    v.open("sphere:24");
    v.update_frames();
    let fresh = quantized("sphere:24");
    let image = |v: &Viewer| v.frame.as_ref().expect("a frame").image.pixels.clone();
    assert_eq!(v.state.volume_spec, "sphere:24");
    assert!(
        image(&v) == image(&fresh),
        "the frame after opening sphere:24 differs from a fresh viewer's on it"
    );
}

/// Lesson 11's editor: the toggle turns the 2-D TF on (drawn on the reference path, the line
/// under the image says so); dragging the triangle's body by a tenth of the editor's width
/// moves its apex by 0.1 in s (within 0.03: the drag is detected a few pixels after the
/// press); the exported command writes the TF file beside the image and reproduces the frame
/// to 1/255.
#[test]
fn the_2d_tf_editor_moves_widgets_and_exports_them() {
    use dvrlab::lessons::l11_tf2d_shadows::TF2D;
    use dvrlab::tf2d::Shape;
    // Tall enough that the editor, low in the side panel, is inside the window.
    let mut h = Harness::builder()
        .with_size(egui::vec2(1100.0, 1200.0))
        .build_ui_state(|ui, v: &mut Viewer| v.ui(ui), viewer());
    h.run();
    h.get_by_label(&format!("{}. {}", LESSONS[0].number, LESSONS[0].title))
        .click();
    h.run();
    h.get_by_label(&format!("{}. {}", LESSONS[10].number, LESSONS[10].title))
        .click();
    h.run();
    h.get_by_label(TF2D.label).click();
    h.run();
    let apex = |h: &Harness<'static, Viewer>| match h
        .state()
        .state
        .tf2d
        .as_ref()
        .unwrap()
        .widgets()[0]
        .shape
    {
        Shape::Triangle { s, .. } => s,
        Shape::Box { .. } => panic!("the default widget is a triangle"),
    };
    let before = apex(&h);
    let rect = h.get_by_label("2-D transfer function editor").rect();
    let inside = egui::pos2(
        rect.left() + before * rect.width(),
        rect.bottom() - 0.65 * rect.height(),
    );
    h.hover_at(inside);
    h.run();
    h.drag_at(inside);
    h.run();
    for k in 1..=6 {
        h.hover_at(inside + egui::vec2(0.1 * rect.width() * k as f32 / 6.0, 0.0));
        h.run();
    }
    h.drop_at(inside + egui::vec2(0.1 * rect.width(), 0.0));
    h.run();
    let after = apex(&h);
    assert!(
        (after - before - 0.1).abs() < 0.03,
        "the apex moved from {before} to {after}"
    );

    let mut v = viewer();
    v.state = h.state().state.clone();
    v.update_frames();
    let frame = v.frame.as_ref().unwrap();
    assert!(frame.renderer.contains("2-D TF"), "{}", frame.renderer);
    let frame = frame.image.to_rgb8();
    assert!(
        frame.pixels().any(|p| p.0.iter().any(|&c| c > 32)),
        "the 2-D TF's frame is black"
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tf2d.png");
    let out = out.to_str().unwrap();
    let (file, text) = v.state.tf_export(out).expect("a 2-D TF is always written");
    assert!(
        file.to_str().unwrap().ends_with(".tf2d.json"),
        "{}",
        file.display()
    );
    std::fs::write(&file, text).unwrap();
    let args = assert_cli_reproduces(&v.state, &frame, out);
    assert!(args.iter().any(|a| a == "--tf2d"), "{args:?}");
}

/// A 2-D TF on the viewer's GPU ray caster and 3-D slicer: each frame is the CPU's (to the
/// parity bounds of `assert_gpu_frame_matches`), an edit of the TF reaches the cached ray
/// caster, and the 2-D slicer falls back to the CPU and says why.
#[test]
fn a_2d_tf_on_the_gpu_ray_caster_in_the_viewer() {
    use dvrlab::viewer::{Backend, Sampling};
    if !gpu_available() {
        return;
    }
    let mut v = viewer();
    v.state.tf2d = Some(dvrlab::lessons::l11_tf2d_shadows::figures::engine_boundaries());
    for edit in 0..2 {
        v.state.backend = Backend::Cpu;
        let (cpu, renderer) = frame_of(&mut v);
        assert!(renderer.contains("2-D TF"), "{renderer}");
        v.state.backend = Backend::GpuRaycast;
        let (gpu, renderer) = frame_of(&mut v);
        assert!(renderer.starts_with("GPU ray casting on "), "{renderer}");
        assert_gpu_frame_matches(&gpu, &cpu);
        if edit == 0 {
            let tf = v.state.tf2d.as_mut().unwrap();
            let mut w = tf.widgets()[1];
            w.rgba = [0.2, 1.0, 0.4, 0.5];
            tf.replace(1, w).unwrap();
        }
    }
    // The 3-D slicer draws it as the CPU samples the same planes; the 2-D slicer falls back.
    v.state.sampling = Sampling::Planes(dvrlab::slicing::Slicing::ViewAligned);
    v.state.backend = Backend::Cpu;
    let (cpu, _) = frame_of(&mut v);
    v.state.backend = Backend::Gpu;
    let (gpu, renderer) = frame_of(&mut v);
    assert!(renderer.starts_with("GPU: "), "{renderer}");
    assert_gpu_frame_matches(&gpu, &cpu);
    v.state.sampling = Sampling::Planes(dvrlab::slicing::Slicing::AxisAligned);
    let (_, renderer) = frame_of(&mut v);
    assert!(
        renderer.starts_with("CPU (the GPU reads a 2-D TF on view-aligned (3-D) slices only"),
        "{renderer}"
    );
}

/// Shadows in the viewer: the frame is darker than without them, and after the camera turns
/// (the light volume kept, a directional light's does not move with the camera) the frame is
/// still the one `Copy command` reproduces on the CLI, to 1/255.
#[test]
fn shadows_in_the_viewer_keep_their_light_volume() {
    use dvrlab::illumination::{Light, Phong};
    use dvrlab::render::Shading;
    let mut v = viewer();
    v.state.settings.shading = Some(Shading {
        phong: Phong::default(),
        light: Light::Directional(dvrlab::lessons::l11_tf2d_shadows::figures::OBLIQUE_LIGHT),
    });
    v.update_frames();
    let lit = v.frame.as_ref().unwrap().image.to_rgb8();
    v.state.settings.shadows = true;
    v.update_frames();
    let dark = v.frame.as_ref().unwrap().image.to_rgb8();
    let sum = |img: &image::RgbImage| {
        img.pixels()
            .map(|p| p.0.iter().map(|&c| c as u64).sum::<u64>())
            .sum::<u64>()
    };
    assert!(
        sum(&dark) * 20 < sum(&lit) * 19,
        "shadows darkened the frame by less than 5 %"
    );
    v.state.azimuth += 40.0;
    v.update_frames();
    let frame = v.frame.as_ref().unwrap().image.to_rgb8();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("shadows.png");
    let args = assert_cli_reproduces(&v.state, &frame, out.to_str().unwrap());
    assert!(args.iter().any(|a| a == "--shadows"), "{args:?}");
}
