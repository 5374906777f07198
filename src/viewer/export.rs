//! The export panel: the current view as a PNG, a turntable, and the command that
//! reproduces them.

use super::EXPORT_PNG;
use crate::view::{FULL_SIZE, ViewState};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The export panel's settings, and the export under way.
pub struct ExportPanel {
    /// The scale of exported PNGs (× the full frame's side).
    pub scale: u32,
    /// Frames in an exported turntable.
    pub turntable_frames: u32,
    /// Views written so far, of how many.
    pub(super) progress: Option<(Arc<AtomicUsize>, usize)>,
}

impl Default for ExportPanel {
    fn default() -> ExportPanel {
        ExportPanel {
            scale: 1,
            turntable_frames: 36,
            progress: None,
        }
    }
}

impl ExportPanel {
    /// Export: the current view as a PNG (at 1, 2 or 4 times the frame's side), a turntable
    /// of numbered PNGs, and the `dvrlab render` command that reproduces the PNG.
    pub(super) fn ui(
        &mut self,
        ui: &mut egui::Ui,
        state: &ViewState,
        status: Option<&str>,
    ) -> Option<ExportAsked> {
        let mut asked = None;
        let size = FULL_SIZE * self.scale;
        let command = format!(
            "dvrlab render {}",
            state.command_line(EXPORT_PNG, size).join(" ")
        );
        ui.horizontal(|ui| {
            egui::ComboBox::from_label("size")
                .selected_text(format!("{size}²"))
                .show_ui(ui, |ui| {
                    for k in [1, 2, 4] {
                        let px = FULL_SIZE * k;
                        ui.selectable_value(&mut self.scale, k, format!("{px}²"));
                    }
                });
            if ui.button("Save PNG").clicked() {
                asked = Some(ExportAsked::Png);
            }
            if ui.button("Copy command").clicked() {
                ui.ctx().copy_text(command.clone());
            }
        });
        ui.horizontal(|ui| {
            ui.add(egui::Slider::new(&mut self.turntable_frames, 4..=120).text("frames"));
            if ui.button("Turntable").clicked() {
                asked = Some(ExportAsked::Turntable);
            }
        });
        if let Some((done, n)) = &self.progress {
            ui.label(format!("exporting {}/{n}…", done.load(Ordering::Relaxed)));
        }
        if let Some(status) = status {
            ui.small(status);
        }
        ui.add(egui::Label::new(egui::RichText::new(&command).monospace().small()).wrap());
        asked
    }
}

/// What the export panel asks for.
pub(super) enum ExportAsked {
    /// The current view as a PNG.
    Png,
    /// A turntable of PNGs.
    Turntable,
}
