//! Lesson 9's viewer panel: the fast path on or off, for the same image.

use super::FAST_PATH;
use crate::panel::{LessonPanel, PanelView};

/// Lesson 9's controls.
#[derive(Default)]
pub struct Panel;

impl LessonPanel for Panel {
    fn ui(&mut self, ui: &mut egui::Ui, view: &mut PanelView<'_>) {
        ui.checkbox(&mut view.state.fast_path, FAST_PATH.label);
        ui.label(
            "The same image either way (within 2/255); compare the frame time and \
             samples per second in the status line.",
        );
    }
}
