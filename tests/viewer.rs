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
