//! Lesson 7's viewer panel: rays or planes, the slice count, and the CPU or the GPU slicer.

use super::{BACKEND, SAMPLING, SLICES, Slicing};
use crate::panel::{LessonPanel, PanelView, slider};
use crate::view::{Backend, Sampling};

/// Lesson 7's controls.
#[derive(Default)]
pub struct Panel;

impl LessonPanel for Panel {
    fn ui(&mut self, ui: &mut egui::Ui, view: &mut PanelView<'_>) {
        let state = &mut *view.state;
        let sampling = &mut state.sampling;
        ui.label(SAMPLING.label);
        ui.radio_value(sampling, Sampling::Segments, "segments along rays");
        ui.radio_value(
            sampling,
            Sampling::Planes(Slicing::ViewAligned),
            "view-aligned planes (as 3-D slicing)",
        );
        ui.radio_value(
            sampling,
            Sampling::Planes(Slicing::AxisAligned),
            "axis-aligned planes (as 2-D slicing)",
        );
        ui.add(slider(&mut state.slices, 2..=1024, &SLICES));
        ui.label(BACKEND.label);
        ui.horizontal(|ui| {
            ui.radio_value(&mut state.backend, Backend::Cpu, "CPU");
            ui.radio_value(&mut state.backend, Backend::Gpu, "GPU (wgpu slicing)");
        });
        if let Some(Err(why)) = state.gpu_slicing() {
            ui.colored_label(
                egui::Color32::from_rgb(230, 160, 40),
                format!("drawn on the CPU: {why}"),
            );
        }
    }
}
