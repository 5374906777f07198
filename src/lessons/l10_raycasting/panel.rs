//! Lesson 10's viewer panel: the CPU reference or the GPU ray caster, for the same image.

use super::RAYCAST;
use crate::panel::{LessonPanel, PanelView};
use crate::view::Backend;

/// Lesson 10's controls.
#[derive(Default)]
pub struct Panel;

impl LessonPanel for Panel {
    fn ui(&mut self, ui: &mut egui::Ui, view: &mut PanelView<'_>) {
        let state = &mut *view.state;
        let mut on = state.backend == Backend::GpuRaycast;
        if ui.checkbox(&mut on, RAYCAST.label).changed() {
            state.backend = if on {
                Backend::GpuRaycast
            } else {
                Backend::Cpu
            };
        }
        ui.label(
            "The CPU reference's rays, segments and sample positions in a compute shader: \
             the same image, and while the camera moves, full-resolution frames where the \
             GPU keeps up.",
        );
        if state.backend == Backend::GpuRaycast
            && let Some(Err(why)) = state.gpu_draw()
        {
            ui.colored_label(
                egui::Color32::from_rgb(230, 160, 40),
                format!("drawn on the CPU: {why}"),
            );
        }
    }
}
