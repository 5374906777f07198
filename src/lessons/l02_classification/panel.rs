//! Lesson 2's viewer panel: the preset, the classification order, window/level with CT
//! presets, and the transfer-function editor over the data's histogram.

use super::{
    CLASSIFY, CT_WINDOW, DEFAULT_PRESET, PRESETS, TF, TransferFunction, WINDOW, WINDOW_PRESETS,
    Window,
};
use crate::panel::{LessonPanel, PanelView};
use crate::render::Classification;
use std::path::Path;

/// Lesson 2's controls, with the editor's own state.
#[derive(Default)]
pub struct Panel {
    editor: TfEditor,
}

impl LessonPanel for Panel {
    fn ui(&mut self, ui: &mut egui::Ui, view: &mut PanelView<'_>) {
        let tf_name = view.state.tf_name.clone();
        let s = &mut view.state.settings;
        let mut chosen = tf_name.clone();
        egui::ComboBox::from_label(TF.label)
            .selected_text(&chosen)
            .show_ui(ui, |ui| {
                for p in PRESETS {
                    ui.selectable_value(&mut chosen, p.name.to_string(), p.name)
                        .on_hover_text(p.description);
                }
            });
        ui.horizontal(|ui| {
            ui.label(CLASSIFY.label);
            ui.radio_value(&mut s.classification, Classification::Post, "post");
            ui.radio_value(&mut s.classification, Classification::Pre, "pre");
            ui.radio_value(
                &mut s.classification,
                Classification::PreIntegrated,
                "pre-integrated",
            );
        });
        if s.classification == Classification::PreIntegrated
            && let Some(t) = view.table_build
        {
            ui.small(t);
        }
        if chosen != tf_name {
            view.state.select_tf(&chosen);
        }
        // Window/level: a linear grey and opacity ramp over a window of s.
        let current = view.state.tf.window_of();
        let mut on = current.is_some();
        ui.checkbox(&mut on, WINDOW.label)
            .on_hover_text("grey and opacity rise linearly across the window");
        match (on, current) {
            (true, Some(mut w)) => {
                ui.add(egui::Slider::new(&mut w.centre, Window::CENTRES).text("level C"));
                ui.add(
                    egui::Slider::new(&mut w.width, Window::WIDTHS)
                        .logarithmic(true)
                        .text("window W"),
                );
                let range = view.field.range();
                egui::ComboBox::from_label(CT_WINDOW.label)
                    .selected_text("preset…")
                    .show_ui(ui, |ui| {
                        for &(name, c, width) in WINDOW_PRESETS {
                            if ui.button(format!("{name} ({c}, {width})")).clicked() {
                                w = Window::from_data_units(c, width, range);
                            }
                        }
                    });
                if Some(w) != current {
                    view.state.set_window(w);
                }
            }
            (true, None) => view.state.set_window(Window::FULL),
            (false, Some(_)) => view.state.select_tf(DEFAULT_PRESET),
            (false, None) => {}
        }
        self.editor.ui(ui, view);
    }
}

/// The editor's state between frames: the selected and the dragged point, the histogram's
/// scale and the TF file's path.
struct TfEditor {
    selected: usize,
    dragging: Option<usize>,
    log: bool,
    path: String,
}

impl Default for TfEditor {
    fn default() -> TfEditor {
        TfEditor {
            selected: 0,
            dragging: None,
            log: true,
            path: "transfer-function.json".into(),
        }
    }
}

impl TfEditor {
    /// The transfer-function editor: the opacity curve and control points over the data's
    /// histogram. Drag a point to move it, click elsewhere to add one, right-click to delete one;
    /// the selected point's colour below; a colour legend with ticks in data units; save and
    /// load the TF file format.
    ///
    /// Long because egui draws and edits in one pass: the histogram, the curve, the points and
    /// their dragging, the legend and the file row.
    fn ui(&mut self, ui: &mut egui::Ui, view: &mut PanelView<'_>) {
        let size = egui::vec2(300.0, 120.0);
        let (rect, response) = ui.allocate_exact_size(size, egui::Sense::click_and_drag());
        response.widget_info(|| {
            egui::WidgetInfo::labeled(egui::Role::Canvas, true, "transfer function editor")
        });
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 0.0, egui::Color32::from_gray(24));
        let hist = view.histogram;
        let max = hist.iter().copied().max().unwrap_or(1).max(1) as f32;
        let bar_w = size.x / hist.len() as f32;
        for (i, &c) in hist.iter().enumerate() {
            let f = if self.log {
                (c as f32).ln_1p() / max.ln_1p()
            } else {
                c as f32 / max
            };
            let x = rect.left() + i as f32 * bar_w;
            let bar = egui::Rect::from_min_max(
                egui::pos2(x, rect.bottom() - f * size.y),
                egui::pos2(x + bar_w, rect.bottom()),
            );
            painter.rect_filled(bar, 0.0, egui::Color32::from_gray(70));
        }
        let to_screen =
            |s: f32, a: f32| egui::pos2(rect.left() + s * size.x, rect.bottom() - a * size.y);
        let from_screen =
            |p: egui::Pos2| ((p.x - rect.left()) / size.x, (rect.bottom() - p.y) / size.y);
        let tf = &view.state.tf;
        let curve: Vec<egui::Pos2> = (0..=200)
            .map(|i| i as f32 / 200.0)
            .map(|s| to_screen(s, tf.eval(s).w))
            .collect();
        painter.add(egui::Shape::line(
            curve,
            egui::Stroke::new(2.0, egui::Color32::from_rgb(230, 120, 60)),
        ));
        for (i, c) in tf.points().iter().enumerate() {
            let q = |v: f32| (v * 255.0).round() as u8;
            let fill = egui::Color32::from_rgb(q(c.rgba[0]), q(c.rgba[1]), q(c.rgba[2]));
            let stroke = if i == self.selected {
                egui::Color32::WHITE
            } else {
                egui::Color32::GRAY
            };
            painter.circle(
                to_screen(c.s, c.rgba[3]),
                5.0,
                fill,
                egui::Stroke::new(1.5, stroke),
            );
        }
        // The point under the pointer, if any (within 8 pixels), on this frame's points.
        let points = tf.points().to_vec();
        let nearest = |pos: egui::Pos2| {
            points
                .iter()
                .enumerate()
                .map(|(i, c)| (i, to_screen(c.s, c.rgba[3]).distance(pos)))
                .filter(|(_, d)| *d < 8.0)
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(i, _)| i)
        };
        let pointer = response.interact_pointer_pos().or(response.hover_pos());
        let mut edited = false;
        if response.drag_started() {
            // The point under the press, not under the pointer once the drag is detected.
            let origin = ui.input(|i| i.pointer.press_origin()).or(pointer);
            self.dragging = origin.and_then(nearest);
        }
        if let (Some(i), Some(pos)) = (self.dragging, pointer)
            && response.dragged()
        {
            let (s, a) = from_screen(pos);
            view.state.tf.move_point(i, s, a);
            self.selected = i;
            edited = true;
        }
        if response.drag_stopped() {
            self.dragging = None;
        }
        if let Some(pos) = pointer {
            if response.secondary_clicked() {
                if let Some(i) = nearest(pos) {
                    view.state.tf.remove_point(i);
                    self.selected = 0;
                    edited = true;
                }
            } else if response.clicked() {
                // A click on a point selects it; elsewhere it adds one there.
                match nearest(pos) {
                    Some(i) => self.selected = i,
                    None => {
                        let (s, a) = from_screen(pos);
                        self.selected = view.state.tf.add_point(s, a);
                        edited = true;
                    }
                }
            }
        }
        ui.horizontal(|ui| {
            if let Some(c) = view.state.tf.points().get(self.selected) {
                let mut rgb = [c.rgba[0], c.rgba[1], c.rgba[2]];
                ui.label(format!(
                    "point {} (s = {:.3}, α = {:.3})",
                    self.selected, c.s, c.rgba[3]
                ));
                if ui.color_edit_button_rgb(&mut rgb).changed() {
                    view.state.tf.set_colour(self.selected, rgb);
                    edited = true;
                }
            }
            ui.checkbox(&mut self.log, "log histogram");
        });
        if edited {
            view.state.tf_name = "custom".into();
        }
        // The colour legend, with ticks in data units.
        let (bar, _) = ui.allocate_exact_size(egui::vec2(size.x, 14.0), egui::Sense::hover());
        for x in 0..size.x as usize {
            let v = view.state.tf.eval(x as f32 / (size.x - 1.0));
            let q = |c: f32| (c.clamp(0.0, 1.0) * 255.0).round() as u8;
            let px = egui::Rect::from_min_size(
                egui::pos2(bar.left() + x as f32, bar.top()),
                egui::vec2(1.0, bar.height()),
            );
            ui.painter()
                .rect_filled(px, 0.0, egui::Color32::from_rgb(q(v.x), q(v.y), q(v.z)));
        }
        let (lo, hi) = view.field.range();
        ui.horizontal(|ui| {
            for t in [0.0, 0.25, 0.5, 0.75, 1.0] {
                ui.small(format!("{:.4}", lo + t * (hi - lo)));
            }
        });
        ui.horizontal(|ui| {
            ui.add(
                egui::TextEdit::singleline(&mut self.path)
                    .hint_text("TF file")
                    .desired_width(160.0),
            );
            if ui.button("Save TF").clicked() {
                *view.error = std::fs::write(&self.path, view.state.tf.to_json())
                    .err()
                    .map(|e| format!("cannot write {}: {e}", self.path));
            }
            if ui.button("Load TF").clicked() {
                match TransferFunction::load(Path::new(&self.path)) {
                    Ok(tf) => {
                        view.state.tf = tf;
                        view.state.tf_name = "custom".into();
                        self.selected = 0;
                        *view.error = None;
                    }
                    Err(e) => *view.error = Some(e.to_string()),
                }
            }
        });
    }
}
