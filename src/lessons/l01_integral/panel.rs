//! Lesson 1's viewer panel: the step between samples and where in its segment each falls.

use super::{RULE, Rule, STEP};
use crate::panel::{LessonPanel, PanelView, combo, slider};

/// Lesson 1's controls.
#[derive(Default)]
pub struct Panel;

impl LessonPanel for Panel {
    fn ui(&mut self, ui: &mut egui::Ui, view: &mut PanelView<'_>) {
        let s = &mut view.state.settings;
        ui.add(slider(&mut s.step, 0.05..=8.0, &STEP).logarithmic(true));
        combo(ui, &RULE, &mut s.rule, Rule::ALL, |r| r.name().to_string());
    }
}
