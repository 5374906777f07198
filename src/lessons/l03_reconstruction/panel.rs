//! Lesson 3's viewer panel: the reconstruction filter, and the sinc's radius.

use super::{FILTER, Filter, SINC_RADII, SINC_RADIUS};
use crate::panel::{LessonPanel, PanelView, slider};

/// Lesson 3's controls.
#[derive(Default)]
pub struct Panel;

impl LessonPanel for Panel {
    fn ui(&mut self, ui: &mut egui::Ui, view: &mut PanelView<'_>) {
        let s = &mut view.state.settings;
        egui::ComboBox::from_label(FILTER.label)
            .selected_text(s.filter.name())
            .show_ui(ui, |ui| {
                for f in Filter::ALL {
                    // The sinc keeps its radius when picked again.
                    let same = f.name() == s.filter.name();
                    if ui.selectable_label(same, f.name()).clicked() && !same {
                        s.filter = f;
                    }
                }
            });
        if let Filter::Sinc { radius } = &mut s.filter {
            ui.add(slider(radius, SINC_RADII, &SINC_RADIUS));
        }
    }
}
