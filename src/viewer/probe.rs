//! The ray probe: one pixel's samples along its ray, plotted, to read the integral the
//! image shows.

use crate::render::ProbeSample;
use crate::traversal::Mode;
use crate::view::ViewState;

/// The ray probe: a pixel's samples along its ray, plotted in a window of their own.
#[derive(Clone, Debug)]
pub struct RayProbe {
    /// The pixel, in full-frame pixels.
    pub pixel: (u32, u32),
    /// Its ray's samples, composited front to back.
    pub samples: Vec<ProbeSample>,
}

impl RayProbe {
    /// The ray probe: s(t), each sample's opacity α_Δ, and the accumulated colour C and opacity
    /// A along the clicked pixel's ray, drawn over `state`'s settings. Returns whether the
    /// window stays open.
    pub(super) fn ui(&self, ctx: &egui::Context, state: &ViewState) -> bool {
        use egui_plot::{Legend, Line, Plot, PlotPoints};
        let ((x, y), samples) = (self.pixel, &self.samples);
        let mut open = true;
        let background = state.settings.background;
        // Bottom right, over the slice views' corner, clear of the panel and the image's centre.
        let corner = ctx.content_rect().right_bottom() - egui::vec2(12.0, 12.0);
        egui::Window::new("ray probe")
            .open(&mut open)
            .pivot(egui::Align2::RIGHT_BOTTOM)
            .default_pos(corner)
            .default_width(460.0)
            .show(ctx, |ui| {
                ui.label(format!(
                    "pixel ({x}, {y}): {} samples, composited front to back without early termination",
                    samples.len()
                ));
                if state.settings.mode != Mode::Composite {
                    ui.small(format!(
                        "(the view shows {}; the probe plots the composite integral)",
                        state.settings.mode.name()
                    ));
                }
                let line = |name: &str, f: fn(&ProbeSample) -> f32, colour: egui::Color32| {
                    let points: PlotPoints = samples
                        .iter()
                        .filter(|p| f(p).is_finite())
                        .map(|p| [p.t as f64, f(p) as f64])
                        .collect();
                    Line::new(name.to_string(), points).color(colour)
                };
                Plot::new("ray probe plot")
                    .height(220.0)
                    .legend(Legend::default())
                    .x_axis_label("t (world units)")
                    .show(ui, |plot| {
                        let grey = egui::Color32::from_gray(200);
                        plot.line(line("s(t)", |p| p.s, grey));
                        let orange = egui::Color32::from_rgb(240, 150, 40);
                        plot.line(line("sample α_Δ", |p| p.alpha, orange));
                        plot.line(line("accumulated A", |p| p.opacity, egui::Color32::WHITE));
                        let (r, g, b) = (
                            egui::Color32::from_rgb(230, 70, 70),
                            egui::Color32::from_rgb(70, 200, 70),
                            egui::Color32::from_rgb(80, 120, 240),
                        );
                        plot.line(line("accumulated C (r)", |p| p.colour.x, r));
                        plot.line(line("accumulated C (g)", |p| p.colour.y, g));
                        plot.line(line("accumulated C (b)", |p| p.colour.z, b));
                    });
                if let Some(last) = samples.last() {
                    let c = last.colour + (1.0 - last.opacity) * background;
                    ui.label(format!(
                        "C + (1 − A)·I₀ = ({:.3}, {:.3}, {:.3}), A = {:.3}",
                        c.x, c.y, c.z, last.opacity
                    ));
                }
                let dropped = samples.iter().filter(|p| p.no_normal).count();
                if dropped > 0 {
                    ui.small(format!(
                        "{dropped} samples had no normal (the zero-gradient guard is off)"
                    ));
                }
            });
        open
    }
}
