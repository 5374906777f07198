//! What a state's frames are drawn from, cached on the UI thread: its volume (quantized
//! where the state asks) and its classifier (a pre-integration table takes tens of
//! milliseconds, so each is built once per TF, length and side).

use super::worker::Pass;
use crate::camera::Camera;
use crate::classification::TransferFunction;
use crate::gradient::GradientSettings;
use crate::preintegration::Classifier;
use crate::render::{Classification, RaySampling, RenderSettings};
use crate::tf2d::{GradientClassifier, Tf2d, gradient_scale};
use crate::view::{FrameSource, ViewState};
use crate::volume::ScalarField;
use std::sync::Arc;
use std::time::Instant;

/// The caches a frame's [`Pass`] is made from.
#[derive(Default)]
pub(super) struct Passes {
    /// Classifiers of recent frames, keyed by what they were built from (the last four).
    classifiers: Vec<(ClassifierKey, Arc<Classifier>)>,
    /// 2-D TFs of recent frames, tabulated and bound to the volume (the last four).
    tf2d: Vec<(Tf2d, GradientSettings, Arc<GradientClassifier>)>,
    /// The volume's g₉₉.₅ under each gradient estimator asked for: a pass over every node,
    /// once per volume, not once per edit of the 2-D TF.
    scales: Vec<(GradientSettings, Option<f32>)>,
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
        let tf2d = state
            .active_tf2d()
            .map(|tf2d| self.gradient_classifier(&field, tf2d, &settings.gradient));
        Pass {
            field,
            settings,
            tf,
            tf2d,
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

impl Passes {
    /// `tf2d` tabulated and bound to `field` under `gradient`, cached.
    fn gradient_classifier(
        &mut self,
        field: &ScalarField,
        tf2d: &Tf2d,
        gradient: &GradientSettings,
    ) -> Arc<GradientClassifier> {
        if let Some((_, _, c)) = self
            .tf2d
            .iter()
            .find(|(t, g, _)| t == tf2d && g == gradient)
        {
            return c.clone();
        }
        let scale = match self.scales.iter().find(|(g, _)| g == gradient) {
            Some((_, scale)) => *scale,
            None => {
                let scale = gradient_scale(field, gradient);
                self.scales.push((*gradient, scale));
                scale
            }
        };
        let (n_s, n_g) = crate::tf2d::DEFAULT_TABLE;
        let classifier = Arc::new(GradientClassifier {
            lut: tf2d.lut(n_s, n_g),
            scale,
        });
        if self.tf2d.len() == 4 {
            self.tf2d.remove(0);
        }
        self.tf2d
            .push((tf2d.clone(), *gradient, classifier.clone()));
        classifier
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
