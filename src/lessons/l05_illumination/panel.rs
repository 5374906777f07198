//! Lesson 5's viewer panel: Phong's terms, the light, and gradient-magnitude opacity.

use super::{
    AMBIENT, DIFFUSE, GRADIENT_OPACITY, LIGHT, Light, Phong, SHADING, SHININESS, SPECULAR,
    TWO_SIDED,
};
use crate::panel::{LessonPanel, PanelView, slider};
use crate::render::Shading;

/// Lesson 5's controls.
#[derive(Default)]
pub struct Panel;

impl LessonPanel for Panel {
    fn ui(&mut self, ui: &mut egui::Ui, view: &mut PanelView<'_>) {
        let s = &mut view.state.settings;
        let mut on = s.shading.is_some();
        ui.checkbox(&mut on, SHADING.label);
        match (on, s.shading.as_mut()) {
            (true, Some(sh)) => {
                let p = &mut sh.phong;
                ui.add(slider(&mut p.i_a, 0.0..=1.0, &AMBIENT));
                p.i_p = 1.0 - p.i_a;
                ui.add(slider(&mut p.k_d, 0.0..=1.0, &DIFFUSE));
                ui.add(slider(&mut p.k_s, 0.0..=1.0, &SPECULAR));
                ui.add(slider(&mut p.n, 1.0..=100.0, &SHININESS));
                ui.checkbox(&mut p.two_sided, TWO_SIDED.label);
                let mut head = sh.light == Light::Headlight;
                ui.checkbox(&mut head, LIGHT.label);
                sh.light = if head {
                    Light::Headlight
                } else {
                    Light::Directional(glam::Vec3::new(1.0, 0.0, 1.0))
                };
            }
            (true, None) => {
                s.shading = Some(Shading {
                    phong: Phong::default(),
                    light: Light::Headlight,
                })
            }
            (false, _) => s.shading = None,
        }
        // α·min(1, ‖∇s‖·Δ₀/G): homogeneous regions fade, boundaries stay.
        let mut faded = s.gradient_opacity.is_some();
        ui.checkbox(&mut faded, GRADIENT_OPACITY.label);
        match (faded, s.gradient_opacity.as_mut()) {
            (true, Some(g)) => {
                ui.add(
                    egui::Slider::new(g, 0.005..=1.0)
                        .logarithmic(true)
                        .text("G (‖∇s‖·Δ₀ at full opacity)"),
                );
            }
            (true, None) => s.gradient_opacity = Some(0.1),
            (false, _) => s.gradient_opacity = None,
        }
    }
}
