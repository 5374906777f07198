//! Lesson 6's viewer panel: the traversal mode, early termination, jitter, the compositing
//! order, and the cut (crop box, clipping plane, cap).

use super::clipping::{ClipPlane, CropBox};
use super::{
    CAP, CLIP_PLANE, CROP, EARLY_TERMINATION, ISO, JITTER, MODE, Mode, ORDER, Order,
    SCALAR_COLOUR,
};
use crate::panel::{LessonPanel, PanelView, slider};
use crate::render::ScalarColour;

/// Lesson 6's controls.
#[derive(Default)]
pub struct Panel;

impl LessonPanel for Panel {
    fn ui(&mut self, ui: &mut egui::Ui, view: &mut PanelView<'_>) {
        let s = &mut view.state.settings;
        let mut name = s.mode.name();
        egui::ComboBox::from_label(MODE.label)
            .selected_text(name)
            .show_ui(ui, |ui| {
                for m in Mode::NAMES {
                    ui.selectable_value(&mut name, m, m);
                }
            });
        let iso = match s.mode {
            Mode::Threshold { iso } | Mode::ThresholdAccumulate { iso } => iso,
            _ => 0.5,
        };
        let mode = Mode::from_name(name, Some(iso)).expect("listed names parse");
        // A background left at the old mode's default follows the new mode's.
        if s.background == s.mode.default_background() {
            s.background = mode.default_background();
        }
        s.mode = mode;
        if let Mode::Threshold { iso } | Mode::ThresholdAccumulate { iso } = &mut s.mode {
            ui.add(slider(iso, 0.0..=1.0, &ISO));
        }
        ui.add(slider(
            &mut s.early_termination,
            0.5..=1.0,
            &EARLY_TERMINATION,
        ));
        let mut jitter = s.jitter.is_some();
        ui.checkbox(&mut jitter, JITTER.label);
        s.jitter = jitter.then_some(1);
        let mut tf_colour = s.scalar_colour == ScalarColour::Tf;
        ui.checkbox(&mut tf_colour, SCALAR_COLOUR.label);
        s.scalar_colour = if tf_colour {
            ScalarColour::Tf
        } else {
            ScalarColour::Grey
        };
        let mut btf = s.order == Order::BackToFront;
        ui.checkbox(&mut btf, ORDER.label);
        s.order = if btf {
            Order::BackToFront
        } else {
            Order::FrontToBack
        };
        cut(ui, view);
    }
}

/// The compositing lesson's cut: a crop box (a low and a high node per axis), a clipping
/// plane (its normal's direction and its offset from the box centre) and its cap.
fn cut(ui: &mut egui::Ui, view: &mut PanelView<'_>) {
    let grid = *view.field.grid();
    let dims = grid.dims();
    let clip = &mut view.state.settings.clip;
    ui.separator();
    ui.label("Cut the volume open");
    let mut crop_on = clip.crop.is_some();
    ui.checkbox(&mut crop_on, CROP.label);
    if crop_on {
        let mut c = clip.crop.unwrap_or(CropBox::full(dims));
        for (a, name) in ["x", "y", "z"].into_iter().enumerate() {
            let last = dims[a] - 1;
            ui.horizontal(|ui| {
                ui.add(egui::Slider::new(&mut c.lo[a], 0..=last).text(format!("{name}₀")));
                ui.add(egui::Slider::new(&mut c.hi[a], 0..=last).text(format!("{name}₁")));
            });
            c.hi[a] = c.hi[a].max(c.lo[a]);
        }
        clip.crop = CropBox::new(c.lo, c.hi, dims).ok();
    } else {
        clip.crop = None;
    }
    let mut plane_on = clip.plane.is_some();
    ui.checkbox(&mut plane_on, CLIP_PLANE.label);
    if plane_on {
        let centre = 0.5 * grid.box_max();
        let radius = (0.5 * grid.box_max().length()).max(f32::MIN_POSITIVE);
        let p = clip.plane.unwrap_or(ClipPlane {
            normal: glam::Vec3::X,
            d: glam::Vec3::X.dot(centre),
        });
        let mut azimuth = p.normal.y.atan2(p.normal.x).to_degrees();
        let mut elevation = p.normal.z.clamp(-1.0, 1.0).asin().to_degrees();
        let mut offset = (p.d - p.normal.dot(centre)) / radius;
        ui.add(egui::Slider::new(&mut azimuth, -180.0..=180.0).text("normal azimuth °"));
        ui.add(egui::Slider::new(&mut elevation, -90.0..=90.0).text("normal elevation °"));
        ui.add(egui::Slider::new(&mut offset, -1.0..=1.0).text("offset from the centre"));
        let (az, el) = (azimuth.to_radians(), elevation.to_radians());
        let n = glam::Vec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
        clip.plane = ClipPlane::new(n, n.dot(centre) + offset * radius).ok();
        ui.checkbox(&mut clip.cap, CAP.label);
    } else {
        clip.plane = None;
        clip.cap = false;
    }
}
