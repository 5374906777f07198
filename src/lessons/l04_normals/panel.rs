//! Lesson 4's viewer panel: the gradient estimator, its step, and the zero-gradient guard.

use super::{Estimator, GRADIENT, GRADIENT_STEP, GUARD, HIGHLIGHT};
use crate::panel::{LessonPanel, PanelView, combo, slider};

/// Lesson 4's controls.
#[derive(Default)]
pub struct Panel;

impl LessonPanel for Panel {
    fn ui(&mut self, ui: &mut egui::Ui, view: &mut PanelView<'_>) {
        let s = &mut view.state.settings;
        combo(
            ui,
            &GRADIENT,
            &mut s.gradient.estimator,
            Estimator::ALL,
            |e| e.name().to_string(),
        );
        ui.add(slider(&mut s.gradient.h, 0.25..=3.0, &GRADIENT_STEP));
        ui.checkbox(&mut s.gradient_guard, GUARD.label);
        ui.add_enabled(
            s.gradient_guard,
            egui::Checkbox::new(&mut s.highlight_guarded, HIGHLIGHT.label),
        );
        if s.shading.is_none() {
            ui.small("(normals matter once Phong shading is on, lesson 5)");
        }
    }
}
