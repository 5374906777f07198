//! What a state's frames are drawn from, cached on the UI thread: its volume (quantized
//! where the state asks) and its classifier (a pre-integration table takes tens of
//! milliseconds, so each is built once per TF, length and side).

use super::worker::Pass;
use crate::camera::Camera;
use crate::classification::TransferFunction;
use crate::preintegration::Classifier;
use crate::render::{Classification, RaySampling, RenderSettings};
use crate::view::{FrameSource, ViewState};
use crate::volume::ScalarField;
use std::sync::Arc;
use std::time::Instant;

/// The caches a frame's [`Pass`] is made from.
#[derive(Default)]
pub(super) struct Passes {
    /// Classifiers of recent frames, keyed by what they were built from (the last four).
    classifiers: Vec<(ClassifierKey, Arc<Classifier>)>,
    /// The loaded volume quantized to some bits, for states that ask.
    quantized: Option<(u32, Arc<ScalarField>)>,
    /// What the last pre-integration table took to build (it is rebuilt when the TF, the
    /// LUT, the table side or the segment length changes).
    pub(super) table_build: Option<String>,
}

impl Passes {
    /// Drops what was made from the previous volume (another one is loaded).
    pub(super) fn forget(&mut self) {
        *self = Passes::default();
    }

    /// The volume `state` renders: `loaded`, or it quantized (cached per bit depth).
    fn field_for(&mut self, loaded: &Arc<ScalarField>, state: &ViewState) -> Arc<ScalarField> {
        let Some(bits) = state.quantize else {
            return loaded.clone();
        };
        match &self.quantized {
            Some((b, f)) if *b == bits => f.clone(),
            _ => {
                let f = Arc::new(state.volume(loaded).into_owned());
                self.quantized = Some((bits, f.clone()));
                f
            }
        }
    }

    /// `state`'s pass over `loaded` for `camera`: its volume, settings (coarse or not),
    /// classifier, rays per pixel and GPU choice; drawn by `source` where one is given.
    pub(super) fn pass(
        &mut self,
        loaded: &Arc<ScalarField>,
        state: &ViewState,
        camera: &Camera,
        coarse: bool,
        source: Option<&Arc<dyn FrameSource>>,
    ) -> Pass {
        let field = self.field_for(loaded, state);
        let settings = state.frame_settings(&field, camera, coarse);
        let key = ClassifierKey::of(state, &settings);
        let tf = match self.classifiers.iter().find(|(k, _)| *k == key) {
            Some((_, tf)) => tf.clone(),
            None => {
                let start = Instant::now();
                let tf = Arc::new(state.classifier(&field, &settings));
                if let Some(t) = &tf.table {
                    self.table_build = Some(format!(
                        "pre-integration table {0}×{0} for segments of {1:.3} Δ₀ built in {2:.1} ms",
                        t.side(),
                        t.length(),
                        start.elapsed().as_secs_f64() * 1e3
                    ));
                }
                if self.classifiers.len() == 4 {
                    self.classifiers.remove(0);
                }
                self.classifiers.push((key, tf.clone()));
                tf
            }
        };
        Pass {
            field,
            settings,
            tf,
            rays: if coarse {
                RaySampling::PerPixel
            } else {
                state.rays
            },
            gpu: state.gpu_draw(),
            slices: settings.planes.map_or(state.slices, |p| p.count),
            source: source.cloned(),
            fast: state.fast_path,
        }
    }
}

/// What a cached classifier was built from.
#[derive(Clone, Debug, PartialEq)]
struct ClassifierKey {
    tf: TransferFunction,
    lut_len: usize,
    /// For pre-integrated classification: the table side and segment length (bits of f32).
    table: Option<(usize, u32)>,
}

impl ClassifierKey {
    fn of(state: &ViewState, settings: &RenderSettings) -> ClassifierKey {
        let preintegrated = settings.classification == Classification::PreIntegrated;
        ClassifierKey {
            tf: state.tf.clone(),
            lut_len: state.lut_len,
            table: preintegrated.then(|| {
                let d = settings.planes.map_or(settings.step, |p| p.spacing);
                (state.table, d.to_bits())
            }),
        }
    }
}
