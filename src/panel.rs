//! What a lesson's viewer panel is: egui's demo pattern, one type per lesson behind one
//! trait ([`LessonPanel`]), each in its lesson's folder (`lessons::lNN_name::panel`) beside
//! the stage it drives. A panel edits the view's plain data ([`ViewState`]) through a
//! [`PanelView`] and names each control by its registry [`Toggle`], so a label exists once.

use crate::lesson::Toggle;
use crate::view::ViewState;
use crate::volume::ScalarField;

/// One lesson's controls in the viewer's side panel.
pub trait LessonPanel {
    /// Draws the controls into `ui`, editing `view.state`.
    fn ui(&mut self, ui: &mut egui::Ui, view: &mut PanelView<'_>);
}

/// What a panel edits and what it may read of the loaded volume.
pub struct PanelView<'a> {
    /// The view every panel edits.
    pub state: &'a mut ViewState,
    /// The loaded volume, normalised (its grid for the cut, its range for data units).
    pub field: &'a ScalarField,
    /// Counts of s in equal bins over [0, 1] (the TF editor's histogram).
    pub histogram: &'a [usize],
    /// What the last pre-integration table took to build, once one was.
    pub table_build: Option<&'a str>,
    /// The viewer's error line: a panel's failed file operation reports here.
    pub error: &'a mut Option<String>,
    /// A lesson-8 demo the panel asks the viewer to load (its A/B preset).
    pub demo: Option<&'static str>,
}

/// A combo box labelled by `toggle` choosing `value` among `options`, each shown by `name`.
pub fn combo<T: PartialEq + Clone>(
    ui: &mut egui::Ui,
    toggle: &Toggle,
    value: &mut T,
    options: impl IntoIterator<Item = T>,
    name: impl Fn(&T) -> String,
) {
    egui::ComboBox::from_label(toggle.label)
        .selected_text(name(value))
        .show_ui(ui, |ui| {
            for option in options {
                let text = name(&option);
                ui.selectable_value(value, option, text);
            }
        });
}

/// A slider labelled by `toggle`.
pub fn slider<'a, N: egui::emath::Numeric>(
    value: &'a mut N,
    range: std::ops::RangeInclusive<N>,
    toggle: &Toggle,
) -> egui::Slider<'a> {
    egui::Slider::new(value, range).text(toggle.label)
}
