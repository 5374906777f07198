//! The viewer driven headlessly with egui_kittest: its lesson panel comes from the registry,
//! toggles change the image, a rejected file keeps the previous volume, and a snapshot of the
//! window on Mesa's lavapipe (the renderer the snapshot was recorded on; other GPUs' text
//! rasterisation differs, so the snapshot is compared only where lavapipe is the adapter).
#![cfg(feature = "viewer")]

use dvrlab::lessons::LESSONS;
use dvrlab::viewer::Viewer;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

fn harness(viewer: Viewer) -> Harness<'static, Viewer> {
    Harness::builder()
        .with_size(egui::vec2(1100.0, 760.0))
        .build_ui_state(|ui, v: &mut Viewer| v.ui(ui), viewer)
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
    let gpu = dvrlab::gpu::Gpu::new();
    let require = std::env::var_os("DVRLAB_REQUIRE_GPU").is_some_and(|v| v == "1");
    match &gpu {
        Ok(g) if g.info.contains("llvmpipe") => {}
        Ok(g) if !require => {
            return eprintln!(
                "skipped: snapshots are recorded on lavapipe, not {}",
                g.info
            );
        }
        Err(e) if !require => return eprintln!("skipped: {e}"),
        Ok(g) => panic!(
            "DVRLAB_REQUIRE_GPU=1 but the adapter is {}, not lavapipe",
            g.info
        ),
        Err(e) => panic!("DVRLAB_REQUIRE_GPU=1 but {e}"),
    }
    let mut h = Harness::builder()
        .with_size(egui::vec2(1100.0, 760.0))
        .wgpu()
        .build_ui_state(|ui, v: &mut Viewer| v.ui(ui), viewer());
    h.run();
    h.snapshot("viewer-main");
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
        let mut args = vec!["render".to_string(), "--quiet".to_string()];
        args.extend(v.state.command_line(out.to_str().unwrap()));
        let run = std::process::Command::new(env!("CARGO_BIN_EXE_dvrlab"))
            .args(&args)
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        let cli = image::open(&out).unwrap().to_rgb8();
        assert_eq!(cli.dimensions(), frame.dimensions());
        let worst = cli
            .pixels()
            .zip(frame.pixels())
            .flat_map(|(a, b)| (0..3).map(move |c| a[c].abs_diff(b[c])))
            .max()
            .unwrap();
        assert!(worst <= 1, "state {i}: {worst}/255 apart; {args:?}");
    }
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
