//! The A/B compare mode: capture the current settings as A, change them (B), and see both
//! with the difference image and the PSNR; the camera and the volume are shared.

use crate::render::Image;
use crate::view::ViewState;

/// The A/B compare mode's difference image shows |A − B| times this gain.
pub const DIFF_GAIN: f32 = 4.0;

/// The A/B compare mode's images: A, and the current state B against it.
pub struct Compare {
    /// A's image, same camera.
    pub a: Image,
    /// |A − B| · [`DIFF_GAIN`].
    pub difference: Image,
    /// PSNR of B against A in dB (infinite when equal).
    pub psnr: f64,
}

impl Compare {
    /// B's `image` against A's `a`, drawn with the same camera.
    pub(super) fn of(image: &Image, a: Image) -> Compare {
        Compare {
            difference: image.difference(&a, DIFF_GAIN).expect("same camera"),
            psnr: image.psnr(&a).expect("same camera"),
            a,
        }
    }
}

/// The A/B compare mode's state: A's settings while it is on.
#[derive(Clone, Debug, Default)]
pub struct AbCompare {
    /// A's settings as captured (its camera and volume follow B's), or `None` when off.
    pub a: Option<ViewState>,
}

impl AbCompare {
    /// Starts the mode, or restarts it, with A = `b`'s settings.
    pub fn capture(&mut self, b: &ViewState) {
        self.a = Some(b.clone());
    }

    /// A's state with `b`'s camera and volume, while the mode is on.
    pub fn a_state(&self, b: &ViewState) -> Option<ViewState> {
        self.a.as_ref().map(|a| ViewState {
            volume_spec: b.volume_spec.clone(),
            azimuth: b.azimuth,
            elevation: b.elevation,
            axis: b.axis,
            perspective: b.perspective,
            zoom: b.zoom,
            ..a.clone()
        })
    }

    /// Exchanges A's and `b`'s settings (the camera stays).
    pub fn swap(&mut self, b: &mut ViewState) {
        if let Some(a) = self.a_state(b) {
            self.a = Some(std::mem::replace(b, a));
        }
    }

    /// The mode's row: on/off, "set A to current" and "swap A/B".
    pub(super) fn ui(&mut self, ui: &mut egui::Ui, b: &mut ViewState) {
        ui.label("A/B compare");
        ui.horizontal(|ui| {
            let mut on = self.a.is_some();
            if ui.checkbox(&mut on, "compare A/B").changed() {
                if on {
                    self.capture(b);
                } else {
                    self.a = None;
                }
            }
            if self.a.is_some() {
                if ui.button("set A to current").clicked() {
                    self.capture(b);
                }
                if ui.button("swap A/B").clicked() {
                    self.swap(b);
                }
            }
        });
        if self.a.is_some() {
            ui.small("A: the captured settings; B: the current ones; one camera.");
        }
    }
}
