//! The render worker, off the UI thread: what a frame is drawn from ([`Pass`]), the tasks
//! it takes and the replies it sends, and the link the viewer holds to it.

use super::compare::Compare;
use super::{Loaded, ViewState};
use crate::camera::Camera;
use crate::preintegration::Classifier;
#[cfg(feature = "gpu")]
use crate::render::Classification;
use crate::render::{Image, RaySampling, RenderSettings, RenderStats, render_sampled};
#[cfg(feature = "gpu")]
use crate::slicing::Slicing;
use crate::tf2d::GradientClassifier;
use crate::view::{FrameSource, GpuDraw};
use crate::volume::ScalarField;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::Instant;

/// One image of a frame: its volume (quantized if the state asks), settings, classifier and
/// rays per pixel and, when the GPU draws it, the slicer's planes or the ray caster (else why
/// a GPU state is drawn on the CPU).
#[derive(Clone)]
pub(super) struct Pass {
    pub(super) field: Arc<ScalarField>,
    pub(super) settings: RenderSettings,
    pub(super) tf: Arc<Classifier>,
    /// The 2-D TF that classifies in place of `tf`, bound to the volume, if one is on.
    pub(super) tf2d: Option<Arc<GradientClassifier>>,
    pub(super) rays: RaySampling,
    pub(super) gpu: Option<Result<GpuDraw, String>>,
    /// The GPU slicer's plane count (read only where the `gpu` feature builds the slicer).
    #[cfg_attr(not(feature = "gpu"), allow(dead_code))]
    pub(super) slices: u32,
    /// What draws the frame in place of the renderers, if anything.
    pub(super) source: Option<Arc<dyn FrameSource>>,
    /// The fast path may draw it (the acceleration lesson's toggle).
    pub(super) fast: bool,
}

/// A frame to draw: the current state's pass and, in the A/B compare mode, A's.
pub(super) struct Job {
    pub(super) generation: u64,
    pub(super) camera: Camera,
    pub(super) coarse: bool,
    pub(super) main: Pass,
    pub(super) a: Option<Pass>,
}

/// Full-quality images to write: one view, or a turntable's views, each with its command.
pub(super) struct Export {
    pub(super) views: Vec<(Camera, Pass, PathBuf, String)>,
    pub(super) progress: Arc<AtomicUsize>,
}

pub(super) enum Task {
    Frame(Box<Job>),
    Export(Export),
    /// Destroy the worker's GPU device ([`super::Viewer::lose_gpu_device`]).
    LoseGpu,
}

/// What comes back to the UI thread.
pub(super) enum Reply {
    Frame(Box<Frame>),
    Exported(Result<String, String>),
    Loaded(String, Result<Loaded, String>),
    Picked(Option<PathBuf>),
}

/// A finished frame.
pub struct Frame {
    pub(super) generation: u64,
    /// The image.
    pub image: Image,
    /// What it took (the GPU counts no samples).
    pub stats: RenderStats,
    /// Milliseconds.
    pub ms: f64,
    /// Whether it was a coarse frame.
    pub coarse: bool,
    /// Which renderer drew it: "CPU", the GPU adapter and slice count, or why the GPU state
    /// was drawn on the CPU.
    pub renderer: String,
    /// The A/B compare mode's A and difference.
    pub compare: Option<Compare>,
}

/// The render worker: the CPU renderer, and the GPU slicer opened on first use.
#[derive(Default)]
pub(super) struct Worker {
    #[cfg(feature = "gpu")]
    gpu: GpuSlot,
    /// The min–max blocks of the last volume the fast path drew.
    blocks: Option<(Arc<ScalarField>, Arc<crate::fast::Blocks>)>,
    /// The light volume of the last frame with shadows, and what it was swept for.
    light: Option<(LightKey, Arc<crate::shadows::LightVolume>)>,
}

/// What a light volume depends on: the volume, the classifiers, what classifies a sample
/// (classification, filter, gradient for a 2-D TF) and the light's direction.
#[derive(Clone)]
struct LightKey {
    field: Arc<ScalarField>,
    tf: Arc<Classifier>,
    tf2d: Option<Arc<GradientClassifier>>,
    classification: crate::render::Classification,
    filter: crate::reconstruction::Filter,
    gradient: crate::gradient::GradientSettings,
    to_light: glam::Vec3,
}

impl LightKey {
    fn of(pass: &Pass, to_light: glam::Vec3) -> LightKey {
        let s = &pass.settings;
        LightKey {
            field: pass.field.clone(),
            tf: pass.tf.clone(),
            tf2d: pass.tf2d.clone(),
            classification: s.classification,
            filter: s.filter,
            gradient: s.gradient,
            to_light,
        }
    }
}

impl PartialEq for LightKey {
    /// The same volume and classifiers (the very same allocations) and equal settings.
    fn eq(&self, other: &LightKey) -> bool {
        let same_tf2d = match (&self.tf2d, &other.tf2d) {
            (Some(a), Some(b)) => Arc::ptr_eq(a, b),
            (None, None) => true,
            _ => false,
        };
        Arc::ptr_eq(&self.field, &other.field)
            && Arc::ptr_eq(&self.tf, &other.tf)
            && same_tf2d
            && self.classification == other.classification
            && self.filter == other.filter
            && self.gradient == other.gradient
            && self.to_light == other.to_light
    }
}

/// The GPU device, the slicers of the last two (volume, LUT, classification) uploads and the
/// ray caster of the last volume (a new TF replaces its LUT and clearances only).
#[cfg(feature = "gpu")]
#[derive(Default)]
struct GpuSlot {
    /// Opened on first use. Leaked, so that the cached slicers can borrow it for the worker's
    /// life (one device per viewer).
    gpu: Option<Result<&'static crate::gpu::Gpu, String>>,
    slicers: Vec<(
        Arc<ScalarField>,
        CasterTf,
        Classification,
        crate::gpu::SliceRenderer<'static>,
    )>,
    caster: Option<(
        Arc<ScalarField>,
        CasterTf,
        crate::gpu::raycast::RayCaster<'static>,
    )>,
}

/// The classifiers a cached ray caster or slicer holds: the 1-D TF's, and the 2-D TF's if
/// one is on.
#[cfg(feature = "gpu")]
type CasterTf = (Arc<Classifier>, Option<Arc<GradientClassifier>>);

/// Whether `tf` holds the very classifiers of `pass`.
#[cfg(feature = "gpu")]
fn same_tf((tf, tf2d): &CasterTf, pass: &Pass) -> bool {
    Arc::ptr_eq(tf, &pass.tf)
        && match (tf2d, &pass.tf2d) {
            (Some(a), Some(b)) => Arc::ptr_eq(a, b),
            (None, None) => true,
            _ => false,
        }
}

#[cfg(feature = "gpu")]
impl GpuSlot {
    /// The device, opened on first use.
    fn device(&mut self) -> Result<&'static crate::gpu::Gpu, String> {
        self.gpu
            .get_or_insert_with(|| {
                crate::gpu::Gpu::new()
                    .map(|g| &*Box::leak(Box::new(g)))
                    .map_err(|e| e.to_string())
            })
            .clone()
    }

    fn draw(
        &mut self,
        camera: &Camera,
        pass: &Pass,
        draw: GpuDraw,
    ) -> Result<(Image, String), String> {
        match draw {
            GpuDraw::Slices(slicing) => self.slice(camera, pass, slicing),
            GpuDraw::Rays => self.cast(camera, pass),
        }
    }

    /// Ray casting: the volume uploaded once, the TF's tables and clearances again when the
    /// TF (1-D or 2-D) changes.
    fn cast(&mut self, camera: &Camera, pass: &Pass) -> Result<(Image, String), String> {
        use crate::gpu::raycast::RayCaster;
        let gpu = self.device()?;
        let field = &pass.field;

        let classify = |caster: &mut RayCaster| {
            caster.set_lut(&pass.tf.lut)?;
            if let Some(table) = &pass.tf.table {
                caster.set_table(table)?;
            }
            match &pass.tf2d {
                Some(tf2d) => caster.set_tf2d(tf2d),
                None => Ok(()),
            }
        };
        let key = (pass.tf.clone(), pass.tf2d.clone());
        match &mut self.caster {
            Some((f, tf, caster)) if Arc::ptr_eq(f, field) => {
                if !same_tf(tf, pass) {
                    if let Err(e) = classify(caster) {
                        return Err(self.failed(gpu, e));
                    }
                    *tf = key;
                }
            }
            _ => {
                self.caster = None;
                let mut caster = RayCaster::new(gpu, field, &pass.tf.lut)
                    .map_err(|e| self.failed(gpu, e))?;
                classify(&mut caster).map_err(|e| self.failed(gpu, e))?;
                self.caster = Some((field.clone(), key, caster));
            }
        }
        let Some((_, _, caster)) = &self.caster else {
            return Err("no ray caster".into());
        };
        match caster.render(&pass.rays.ray_camera(camera), &pass.settings) {
            Ok(image) => Ok((
                pass.rays.resolve(&image, camera.width, camera.height),
                format!("GPU ray casting on {}", gpu.info),
            )),
            Err(e) => Err(self.failed(gpu, e)),
        }
    }

    fn slice(
        &mut self,
        camera: &Camera,
        pass: &Pass,
        slicing: Slicing,
    ) -> Result<(Image, String), String> {
        let field = &pass.field;
        use crate::gpu::{SliceRenderer, SliceSettings};
        let gpu = self.device()?;
        let s = &pass.settings;
        let index = self.slicers.iter().position(|(f, tf, c, _)| {
            Arc::ptr_eq(f, field) && same_tf(tf, pass) && *c == s.classification
        });
        let index = match index {
            Some(i) => i,
            None => {
                let slicer = match (&pass.tf.table, &pass.tf2d) {
                    (_, Some(tf2d)) => SliceRenderer::tf2d(gpu, field, tf2d, &s.gradient),
                    (Some(table), None) => SliceRenderer::preintegrated(gpu, field, table),
                    (None, None) => {
                        SliceRenderer::new(gpu, field, &pass.tf.lut, s.classification)
                    }
                }
                .map_err(|e| self.failed(gpu, e))?;
                if self.slicers.len() == 2 {
                    self.slicers.remove(0);
                }
                let tf = (pass.tf.clone(), pass.tf2d.clone());
                self.slicers
                    .push((field.clone(), tf, s.classification, slicer));
                self.slicers.len() - 1
            }
        };
        let settings = SliceSettings::of(s, slicing, pass.slices);
        match self.slicers[index]
            .3
            .render(&pass.rays.ray_camera(camera), &settings)
        {
            Ok((image, count)) => Ok((
                pass.rays.resolve(&image, camera.width, camera.height),
                format!(
                    "GPU: {count} {}slices on {}",
                    if settings.shadows && settings.shading.is_some() {
                        "half-angle "
                    } else {
                        ""
                    },
                    gpu.info
                ),
            )),
            Err(e) => Err(self.failed(gpu, e)),
        }
    }

    /// After a GPU error: drop the slicers and the ray caster so the next frame uploads anew, and where the
    /// device is lost, the device too, so the next frame opens a new one. The message for
    /// the frame drawn on the CPU instead.
    fn failed(&mut self, gpu: &crate::gpu::Gpu, e: crate::gpu::GpuError) -> String {
        self.slicers.clear();
        self.caster = None;
        if gpu.lost().is_some() {
            self.gpu = None;
            format!("{e}; a new device opens on the next frame")
        } else {
            e.to_string()
        }
    }

    /// Destroys the device, if one is open.
    fn lose(&mut self) {
        if let Some(Ok(gpu)) = &self.gpu {
            gpu.lose_device();
        }
    }
}

impl Worker {
    /// Draws one pass: on the GPU if it asks for it and that works, else on the CPU.
    fn draw(&mut self, camera: &Camera, pass: &Pass) -> (Image, RenderStats, String) {
        if let Some(source) = &pass.source {
            let (image, note) = source.draw(&pass.field, &pass.tf.lut, camera, &pass.settings);
            let rays = camera.width as u64 * camera.height as u64;
            return (image, RenderStats { rays, samples: 0 }, note);
        }
        let mut renderer = "CPU".to_string();
        match &pass.gpu {
            #[cfg(feature = "gpu")]
            Some(Ok(draw)) => match self.gpu.draw(camera, pass, *draw) {
                Ok((image, note)) => {
                    let rays = camera.width as u64 * camera.height as u64;
                    return (image, RenderStats { rays, samples: 0 }, note);
                }
                Err(e) => renderer = format!("CPU (the GPU failed: {e})"),
            },
            Some(Err(why)) => renderer = format!("CPU ({why})"),
            _ => {}
        }
        if let Some(tf2d) = &pass.tf2d {
            // The fast path's corrected table is one-dimensional: the reference draws it.
            let tf2d = tf2d.clone();
            let (image, stats) = self.reference(camera, pass, tf2d.as_ref());
            return (
                image,
                stats,
                format!("{renderer}, 2-D TF on the reference path"),
            );
        }
        // The fast path where it draws the same image (the acceleration lesson).
        if pass.fast
            && pass.rays == RaySampling::PerPixel
            && pass.tf.table.is_none()
            && crate::fast::supports(&pass.settings)
        {
            let blocks = match &self.blocks {
                Some((f, b)) if Arc::ptr_eq(f, &pass.field) => b.clone(),
                _ => {
                    let b = Arc::new(crate::fast::Blocks::new(&pass.field));
                    self.blocks = Some((pass.field.clone(), b.clone()));
                    b
                }
            };
            if let Some((image, stats)) =
                crate::fast::render(&pass.field, &pass.tf.lut, &blocks, camera, &pass.settings)
            {
                return (image, stats, format!("{renderer}, fast path"));
            }
        }
        let tf = pass.tf.clone();
        let (image, stats) = self.reference(camera, pass, tf.as_ref());
        (image, stats, renderer)
    }

    /// The reference's frame of `pass` classified by `tf`; with shadows and one ray per
    /// pixel, the light volume is kept while only the camera moves (a directional light's
    /// does not change with it).
    fn reference(
        &mut self,
        camera: &Camera,
        pass: &Pass,
        tf: &impl crate::tf2d::ClassifyGradient,
    ) -> (Image, RenderStats) {
        let settings = &pass.settings;
        let sampled = || render_sampled(&pass.field, tf, camera, settings, pass.rays, &|_| {});
        let Some(to_light) = crate::render::shadow_light(camera, settings)
            .filter(|_| pass.rays == RaySampling::PerPixel)
        else {
            return sampled();
        };
        let key = LightKey::of(pass, to_light);
        let light = match &self.light {
            Some((k, light)) if *k == key => light.clone(),
            _ => match crate::render::light_volume(&pass.field, tf, camera, settings) {
                Some(light) => {
                    let light = Arc::new(light);
                    self.light = Some((key, light.clone()));
                    light
                }
                None => return sampled(),
            },
        };
        crate::render::render_lit(&pass.field, tf, camera, settings, Some(&light), &|_| {})
    }

    /// Runs one task, handing each reply to `reply`.
    pub(super) fn run(&mut self, task: Task, reply: &mut dyn FnMut(Reply)) {
        match task {
            Task::Frame(job) => {
                let start = Instant::now();
                let (image, stats, renderer) = self.draw(&job.camera, &job.main);
                let ms = start.elapsed().as_secs_f64() * 1e3;
                let compare = job.a.map(|a| {
                    let (a, _, _) = self.draw(&job.camera, &a);
                    Compare::of(&image, a)
                });
                reply(Reply::Frame(Box::new(Frame {
                    generation: job.generation,
                    image,
                    stats,
                    ms,
                    coarse: job.coarse,
                    renderer,
                    compare,
                })));
            }
            Task::LoseGpu => {
                #[cfg(feature = "gpu")]
                self.gpu.lose();
            }
            Task::Export(export) => {
                let n = export.views.len();
                let mut result = Ok(());
                for (camera, pass, path, command) in &export.views {
                    let (image, _, _) = self.draw(camera, pass);
                    result = image
                        .save_png(path)
                        .map_err(|e| format!("cannot write {}: {e}", path.display()))
                        .and_then(|()| {
                            let text = format!("{command}\n");
                            std::fs::write(path.with_extension("txt"), text)
                                .map_err(|e| format!("cannot write {}: {e}", path.display()))
                        });
                    if result.is_err() {
                        break;
                    }
                    export.progress.fetch_add(1, Ordering::Relaxed);
                }
                let first = export.views.first().map(|v| v.2.display().to_string());
                reply(Reply::Exported(result.map(|()| match n {
                    1 => format!("wrote {} and its command (.txt)", first.unwrap_or_default()),
                    _ => format!(
                        "wrote {n} turntable frames from {}, each with its command (.txt)",
                        first.unwrap_or_default()
                    ),
                })));
            }
        }
    }
}

/// What a frame is asked for with: the current state, A's state in the A/B compare mode, and
/// whether it is coarse (the camera moving).
type Request = (ViewState, Option<ViewState>, bool);

/// The viewer's end of the render worker: where tasks go and replies come back, and which
/// frame is the newest asked for. Not threaded (for tests), it runs tasks inline.
pub(super) struct WorkerLink {
    tasks: Option<Sender<Task>>,
    replies: Option<(Sender<Reply>, Receiver<Reply>)>,
    /// The worker tasks run on when not threaded.
    inline: Worker,
    /// Asked to repaint when a reply arrives (none in tests).
    repaint: Option<egui::Context>,
    /// The newest frame's number: a frame older than the one shown is dropped.
    pub(super) generation: u64,
    /// What the newest frame was asked for with.
    requested: Option<Request>,
}

impl WorkerLink {
    /// A link to a worker thread it starts, or (`threaded` false) to an inline worker.
    pub(super) fn new(threaded: bool, repaint: Option<egui::Context>) -> WorkerLink {
        let (tasks, replies) = if threaded {
            let (task_tx, task_rx) = channel::<Task>();
            let (reply_tx, reply_rx) = channel::<Reply>();
            let to_ui = reply_tx.clone();
            let ctx = repaint.clone();
            std::thread::spawn(move || {
                let mut worker = Worker::default();
                while let Ok(first) = task_rx.recv() {
                    // Exports run in order; of the frames only the newest matters.
                    let mut frame = None;
                    let mut exports = Vec::new();
                    for task in std::iter::once(first).chain(task_rx.try_iter()) {
                        match task {
                            Task::Frame(job) => frame = Some(job),
                            export => exports.push(export),
                        }
                    }
                    for task in exports.into_iter().chain(frame.map(Task::Frame)) {
                        worker.run(task, &mut |r| {
                            let _ = to_ui.send(r);
                        });
                        if let Some(ctx) = &ctx {
                            ctx.request_repaint();
                        }
                    }
                }
            });
            (Some(task_tx), Some((reply_tx, reply_rx)))
        } else {
            (None, None)
        };
        WorkerLink {
            tasks,
            replies,
            inline: Worker::default(),
            repaint,
            generation: 0,
            requested: None,
        }
    }

    /// Whether tasks and loads run off the UI thread.
    pub(super) fn threaded(&self) -> bool {
        self.tasks.is_some()
    }

    /// Sends `task` to the worker; returns the replies of a task run inline.
    pub(super) fn submit(&mut self, task: Task) -> Vec<Reply> {
        let mut replies = Vec::new();
        match &self.tasks {
            Some(tx) => {
                let _ = tx.send(task);
            }
            None => self.inline.run(task, &mut |r| replies.push(r)),
        }
        replies
    }

    /// The replies that came in since the last call.
    pub(super) fn replies(&self) -> Vec<Reply> {
        match &self.replies {
            Some((_, rx)) => rx.try_iter().collect(),
            None => Vec::new(),
        }
    }

    /// Runs `job` (a load, a file dialog) on a thread of its own, its reply to come back with
    /// the worker's; not threaded, runs it now and returns its reply.
    pub(super) fn spawn(&self, job: impl FnOnce() -> Reply + Send + 'static) -> Option<Reply> {
        let Some((tx, _)) = &self.replies else {
            return Some(job());
        };
        let (tx, ctx) = (tx.clone(), self.repaint.clone());
        std::thread::spawn(move || {
            let _ = tx.send(job());
            if let Some(ctx) = ctx {
                ctx.request_repaint();
            }
        });
        None
    }

    /// A new frame's number if `request` differs from the newest frame's, else `None`.
    pub(super) fn ask(&mut self, request: Request) -> Option<u64> {
        if self.requested.as_ref() == Some(&request) {
            return None;
        }
        self.requested = Some(request);
        self.generation += 1;
        Some(self.generation)
    }
}
