//! Lesson 8's viewer panel: the demos as A/B presets, and the toggles that make each
//! artifact — the pre-integration table, the volume's precision, the LUT's length, an 8-bit
//! buffer, opacity correction and the rays per pixel.

use super::demos::DEMOS;
use super::{BUFFER, LUT, OPACITY_CORRECTION, QUANTIZE, RAYS, TABLE};
use crate::classification::CLASSIFY;
use crate::panel::{LessonPanel, PanelView, combo, slider};
use crate::render::{Buffer, Classification, RaySampling};

/// Lesson 8's controls.
#[derive(Default)]
pub struct Panel;

impl LessonPanel for Panel {
    fn ui(&mut self, ui: &mut egui::Ui, view: &mut PanelView<'_>) {
        ui.label("Demos: A = the artifact, B = the remedy (A/B compare)");
        for d in DEMOS {
            if ui.button(d.title).on_hover_text(d.about).clicked() {
                view.demo = Some(d.name);
            }
        }
        ui.separator();
        let state = &mut *view.state;
        if state.settings.classification == Classification::PreIntegrated {
            ui.add(slider(&mut state.table, 2..=1024, &TABLE).logarithmic(true));
            if let Some(t) = view.table_build {
                ui.small(t);
            }
        } else {
            ui.small(format!(
                "pre-integrated classification: lesson 2's {} toggle",
                CLASSIFY.label
            ));
        }
        let bits = |b: &Option<u32>| b.map_or("float".to_string(), |b| format!("{b} bits"));
        combo(
            ui,
            &QUANTIZE,
            &mut state.quantize,
            [None, Some(16), Some(12), Some(8), Some(6), Some(4)],
            bits,
        );
        combo(
            ui,
            &LUT,
            &mut state.lut_len,
            [16, 64, 256, 1024, 4096],
            |n| format!("{n}"),
        );
        let mut u8_buffer = state.settings.buffer == Buffer::U8;
        ui.checkbox(&mut u8_buffer, BUFFER.label);
        state.settings.buffer = if u8_buffer { Buffer::U8 } else { Buffer::F32 };
        ui.checkbox(
            &mut state.settings.opacity_correction,
            OPACITY_CORRECTION.label,
        );
        let name = |r: &RaySampling| match r {
            RaySampling::PerPixel => "1 ray per pixel".to_string(),
            RaySampling::Supersample(k) => format!("{k}×{k} rays per pixel"),
            RaySampling::Scale(f) => format!("{f}× rays (blocks)"),
        };
        combo(
            ui,
            &RAYS,
            &mut state.rays,
            [
                RaySampling::Scale(0.25),
                RaySampling::Scale(0.5),
                RaySampling::PerPixel,
                RaySampling::Supersample(2),
                RaySampling::Supersample(3),
            ],
            name,
        );
    }
}
