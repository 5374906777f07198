//! The rendering in the window's middle: the newest frame (and, in the A/B compare mode, A
//! and the difference), the box and axes drawn over it, and the pointer's gestures on it.

use super::compare::DIFF_GAIN;
use super::worker::Frame;
use crate::camera::box_corners;
use crate::view::{FULL_SIZE, ViewState};
use crate::volume::ScalarField;

/// The rendering's state: the frame's textures and whether the camera is moving.
#[derive(Default)]
pub(super) struct Canvas {
    /// The shown frame's images as textures, made on first draw.
    textures: Vec<egui::TextureHandle>,
    /// The camera is moving (a drag): frames are coarse until it stops.
    pub(super) moving: bool,
}

impl Canvas {
    /// Drops the textures of the frame shown until now.
    pub(super) fn forget(&mut self) {
        self.textures.clear();
    }

    /// `frame` (B) with its overlay, and in the A/B compare mode A beside it and the
    /// difference below, with the PSNR; `probe` marks the probed pixel. A drag orbits
    /// `state`'s camera (coarse frames while moving), a right-drag sets a window and level,
    /// the wheel zooms. Returns the full-frame pixel a click asks to probe.
    pub(super) fn ui(
        &mut self,
        ui: &mut egui::Ui,
        frame: &Frame,
        state: &mut ViewState,
        field: &ScalarField,
        probe: Option<(u32, u32)>,
        show_timing: bool,
    ) -> Option<(u32, u32)> {
        if self.textures.is_empty() {
            let mut images = vec![&frame.image];
            if let Some(c) = &frame.compare {
                images.extend([&c.a, &c.difference]);
            }
            self.textures = images
                .iter()
                .enumerate()
                .map(|(i, image)| {
                    let rgb = image.to_rgb8();
                    let img = egui::ColorImage::from_rgb(
                        [rgb.width() as usize, rgb.height() as usize],
                        rgb.as_raw(),
                    );
                    ui.ctx().load_texture(
                        format!("render-{i}"),
                        img,
                        egui::TextureOptions::LINEAR,
                    )
                })
                .collect();
        }
        // The frame's line: its kind, time and speed, and its renderer.
        let kind = if frame.coarse { "coarse" } else { "full" };
        let gpu = frame.renderer.starts_with("GPU");
        let speed = if gpu {
            "the GPU counts no samples".to_string()
        } else if !show_timing {
            format!("{} samples", frame.stats.samples)
        } else {
            let per_s = frame.stats.samples as f64 / (frame.ms / 1e3).max(1e-9);
            format!("{per_s:.2e} samples/s")
        };
        if show_timing {
            ui.label(format!("{kind} frame: {:.0} ms, {speed}", frame.ms));
        } else {
            ui.label(format!("{kind} frame: {speed}"));
        }
        ui.small(format!("renderer: {}", frame.renderer));
        let compare = frame.compare.as_ref().map(|c| c.psnr);
        if let Some(psnr) = compare {
            ui.label(format!(
                "PSNR of B against A: {psnr:.2} dB; difference ×{DIFF_GAIN}"
            ));
        }
        // The images: B alone, or B and A side by side over the difference.
        let ids: Vec<egui::TextureId> = self.textures.iter().map(|t| t.id()).collect();
        let avail = ui.available_size();
        let response = if compare.is_some() {
            let side = (avail.x / 2.0 - 8.0).min(avail.y / 2.0 - 16.0).max(48.0);
            let size = egui::vec2(side, side);
            let b = ui
                .horizontal(|ui| {
                    let b = ui.vertical(|ui| {
                        ui.label("B (current)");
                        ui.add(
                            egui::Image::new((ids[0], size))
                                .sense(egui::Sense::click_and_drag()),
                        )
                    });
                    ui.vertical(|ui| {
                        ui.label("A (captured)");
                        ui.add(egui::Image::new((ids[1], size)));
                    });
                    b.inner
                })
                .inner;
            ui.label(format!("|A − B| × {DIFF_GAIN}"));
            ui.add(egui::Image::new((ids[2], size * 0.75)));
            b
        } else {
            let side = avail.x.min(avail.y).max(64.0);
            ui.add(
                egui::Image::new((ids[0], egui::vec2(side, side)))
                    .sense(egui::Sense::click_and_drag()),
            )
        };
        response.widget_info(|| {
            egui::WidgetInfo::labeled(egui::Role::Image, true, "rendered view")
        });
        let rect = response.rect;
        overlay(ui, rect, state, field);
        // Drag orbits (a coarse frame while moving), a right-drag sets the window and level
        // of a window/level TF as clinical viewers do, the wheel zooms, a click probes.
        self.moving = response.dragged();
        if response.dragged_by(egui::PointerButton::Secondary) {
            let d = response.drag_delta();
            state.drag_window(d.x / rect.width(), d.y / rect.height());
        } else if response.dragged() {
            let d = response.drag_delta();
            state.axis = None;
            state.azimuth = (state.azimuth - d.x * 0.4 + 180.0).rem_euclid(360.0) - 180.0;
            state.elevation = (state.elevation + d.y * 0.4).clamp(-90.0, 90.0);
        }
        let mut clicked = None;
        if response.clicked()
            && let Some(pos) = response.interact_pointer_pos()
        {
            let to_px = |v: f32| (v * FULL_SIZE as f32).clamp(0.0, FULL_SIZE as f32 - 1.0);
            let x = to_px((pos.x - rect.left()) / rect.width());
            let y = to_px((pos.y - rect.top()) / rect.height());
            clicked = Some((x as u32, y as u32));
        }
        if let Some((x, y)) = probe {
            let scale = rect.width() / FULL_SIZE as f32;
            let p = rect.min + egui::vec2((x as f32 + 0.5) * scale, (y as f32 + 0.5) * scale);
            let stroke = egui::Stroke::new(1.5, egui::Color32::from_rgb(255, 200, 0));
            ui.painter().circle_stroke(p, 5.0, stroke);
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                state.zoom = (state.zoom * (1.0 + scroll * 0.002)).clamp(1.0, 8.0);
            }
        }
        clicked
    }
}

/// The volume's bounding box and an x/y/z axis triad at its origin, drawn over the image in
/// `rect` with the frame's own camera, so orientation is never a guess.
fn overlay(ui: &egui::Ui, rect: egui::Rect, state: &ViewState, field: &ScalarField) {
    let cam = state.camera(field, FULL_SIZE);
    let scale = rect.width() / FULL_SIZE as f32;
    let to_screen = |p: glam::Vec3| {
        cam.project(p)
            .map(|(x, y)| rect.min + egui::vec2(x * scale, y * scale))
    };
    let b = field.grid().box_max();
    let corners = box_corners(glam::Vec3::ZERO, b);
    let painter = ui.painter_at(rect);
    let edge = egui::Stroke::new(1.0, egui::Color32::from_gray(150));
    for a in 0..8usize {
        for bit in [1usize, 2, 4] {
            if a & bit == 0
                && let (Some(p), Some(q)) = (to_screen(corners[a]), to_screen(corners[a | bit]))
            {
                painter.line_segment([p, q], edge);
            }
        }
    }
    let len = 0.25 * b.max_element().max(1.0);
    for (axis, colour, name) in [
        (glam::Vec3::X, egui::Color32::from_rgb(230, 70, 70), "x"),
        (glam::Vec3::Y, egui::Color32::from_rgb(70, 200, 70), "y"),
        (glam::Vec3::Z, egui::Color32::from_rgb(80, 120, 240), "z"),
    ] {
        if let (Some(o), Some(t)) = (to_screen(glam::Vec3::ZERO), to_screen(axis * len)) {
            painter.line_segment([o, t], egui::Stroke::new(2.5, colour));
            painter.text(
                t,
                egui::Align2::CENTER_CENTER,
                name,
                egui::FontId::proportional(14.0),
                colour,
            );
        }
    }
}
