//! The viewer: one window where every lesson of the registry is a panel of toggles over a
//! live CPU rendering (each book chapter's "Try it" names its lesson's toggles). Without a
//! display it writes the lesson gallery instead, so `cargo run --release` is never a dead end.

use crate::camera::{AxisView, Camera};
use crate::classification::{TransferFunction, Window};
use crate::io::{self, LoadOptions, VolumeSpec};
use crate::lessons::{LESSONS, write_figures};
use crate::panel::{LessonPanel, PanelView};
use crate::preintegration::Classifier;
use crate::render::{
    Classification, Image, ProbeSample, RaySampling, RenderSettings, RenderStats, probe_ray,
    render_sampled,
};
use crate::slicing::Slicing;
use crate::traversal::{Mode, jitter_offset};
use crate::volume::ScalarField;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::Instant;

pub use crate::view::{Backend, COARSE_FACTOR, FULL_SIZE, FrameSource, Sampling, ViewState};

/// The synthetic volumes the Volume row and the File menu offer.
pub const SYNTHETIC: [&str; 3] = ["marschner-lobb:41", "marschner-lobb:81", "sphere:64"];

/// Where Save PNG writes (in the current folder); the turntable goes to [`EXPORT_TURNTABLE`].
pub const EXPORT_PNG: &str = "dvrlab-view.png";
/// The turntable's folder.
pub const EXPORT_TURNTABLE: &str = "dvrlab-turntable";

/// The A/B compare mode's difference image shows |A − B| times this gain.
pub const DIFF_GAIN: f32 = 4.0;

/// A loaded volume and its one-line summary.
pub struct Loaded {
    /// The normalised field.
    pub field: Arc<ScalarField>,
    /// Dims, type, spacing, value range, NaN count.
    pub summary: String,
    /// Counts of s in 64 equal bins over [0, 1], for the TF editor.
    pub histogram: Vec<usize>,
}

/// Loads a `--volume` spec for the viewer.
pub fn load(spec: &str) -> Result<Loaded, String> {
    let parsed = VolumeSpec::parse(spec).map_err(|e| e.to_string())?;
    let (volume, _) = io::load(&parsed, &LoadOptions::default()).map_err(|e| e.to_string())?;
    let g = *volume.grid();
    let st = volume.stats();
    let field = volume.normalized(None).map_err(|e| e.to_string())?;
    let [nx, ny, nz] = g.dims();
    let sp = g.spacing();
    let summary = format!(
        "{nx}×{ny}×{nz} {}, spacing {} {} {}, range {:.4} … {:.4}, NaN/inf {}",
        volume.voxel_type().name(),
        sp.x,
        sp.y,
        sp.z,
        st.min,
        st.max,
        st.non_finite
    );
    let mut histogram = vec![0usize; 64];
    for &s in field.values().iter().filter(|s| !s.is_nan()) {
        histogram[((s * 64.0) as usize).min(63)] += 1;
    }
    Ok(Loaded {
        field: Arc::new(field),
        summary,
        histogram,
    })
}

/// One image of a frame: its volume (quantized if the state asks), settings, classifier and
/// rays per pixel and, when the GPU slicer draws it, the slicing (else why a GPU state is
/// drawn on the CPU).
#[derive(Clone)]
struct Pass {
    field: Arc<ScalarField>,
    settings: RenderSettings,
    tf: Arc<Classifier>,
    rays: RaySampling,
    gpu: Option<Result<Slicing, String>>,
    /// The GPU slicer's plane count (read only where the `gpu` feature builds the slicer).
    #[cfg_attr(not(feature = "gpu"), allow(dead_code))]
    slices: u32,
    /// What draws the frame in place of the renderers, if anything.
    source: Option<Arc<dyn FrameSource>>,
    /// The fast path may draw it (the acceleration lesson's toggle).
    fast: bool,
}

/// A frame to draw: the current state's pass and, in the A/B compare mode, A's.
struct Job {
    generation: u64,
    camera: Camera,
    coarse: bool,
    main: Pass,
    a: Option<Pass>,
}

/// Full-quality images to write: one view, or a turntable's views, each with its command.
struct Export {
    views: Vec<(Camera, Pass, PathBuf, String)>,
    progress: Arc<AtomicUsize>,
}

enum Task {
    Frame(Box<Job>),
    Export(Export),
    /// Destroy the worker's GPU device ([`Viewer::lose_gpu_device`]).
    LoseGpu,
}

/// What comes back to the UI thread.
enum Reply {
    Frame(Box<Frame>),
    Exported(Result<String, String>),
    Loaded(String, Result<Loaded, String>),
    Picked(Option<PathBuf>),
}

/// The A/B compare mode's images: A, and the current state B against it.
pub struct Compare {
    /// A's image, same camera.
    pub a: Image,
    /// |A − B| · [`DIFF_GAIN`].
    pub difference: Image,
    /// PSNR of B against A in dB (infinite when equal).
    pub psnr: f64,
}

/// What [`Viewer::measure_motion`] measured.
#[derive(Clone, Copy, Debug)]
pub struct MotionMeasure {
    /// New frames shown per second while the camera moved.
    pub frames_per_s: f64,
    /// The median render time of those (coarse) frames, ms.
    pub coarse_ms: f64,
    /// From stopping to the full-quality frame of the final view being shown, ms.
    pub full_after_ms: f64,
    /// That full frame's render time, ms.
    pub full_ms: f64,
}

/// A finished frame.
pub struct Frame {
    generation: u64,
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
struct Worker {
    #[cfg(feature = "gpu")]
    gpu: GpuSlot,
    /// The min–max blocks of the last volume the fast path drew.
    blocks: Option<(Arc<ScalarField>, Arc<crate::fast::Blocks>)>,
}

/// The GPU device and the slicers of the last two (volume, LUT, classification) uploads.
#[cfg(feature = "gpu")]
#[derive(Default)]
struct GpuSlot {
    /// Opened on first use. Leaked, so that the cached slicers can borrow it for the worker's
    /// life (one device per viewer).
    gpu: Option<Result<&'static crate::gpu::Gpu, String>>,
    slicers: Vec<(
        Arc<ScalarField>,
        Arc<Classifier>,
        Classification,
        crate::gpu::SliceRenderer<'static>,
    )>,
}

#[cfg(feature = "gpu")]
impl GpuSlot {
    fn draw(
        &mut self,
        camera: &Camera,
        pass: &Pass,
        slicing: Slicing,
    ) -> Result<(Image, String), String> {
        let field = &pass.field;
        use crate::gpu::{Gpu, SliceRenderer, SliceSettings, Target};
        let gpu = *self
            .gpu
            .get_or_insert_with(|| {
                Gpu::new()
                    .map(|g| &*Box::leak(Box::new(g)))
                    .map_err(|e| e.to_string())
            })
            .as_ref()
            .map_err(|e| e.clone())?;
        let s = &pass.settings;
        let index = self.slicers.iter().position(|(f, l, c, _)| {
            Arc::ptr_eq(f, field) && Arc::ptr_eq(l, &pass.tf) && *c == s.classification
        });
        let index = match index {
            Some(i) => i,
            None => {
                let slicer = match &pass.tf.table {
                    Some(table) => SliceRenderer::preintegrated(gpu, field, table),
                    None => SliceRenderer::new(gpu, field, &pass.tf.lut, s.classification),
                }
                .map_err(|e| self.failed(gpu, e))?;
                if self.slicers.len() == 2 {
                    self.slicers.remove(0);
                }
                self.slicers
                    .push((field.clone(), pass.tf.clone(), s.classification, slicer));
                self.slicers.len() - 1
            }
        };
        let settings = SliceSettings {
            slicing,
            slices: pass.slices,
            filter: s.filter,
            classification: s.classification,
            order: s.order,
            background: s.background,
            target: Target::Float,
            clip: s.clip,
        };
        match self.slicers[index]
            .3
            .render(&pass.rays.ray_camera(camera), &settings)
        {
            Ok((image, count)) => Ok((
                pass.rays.resolve(&image, camera.width, camera.height),
                format!("GPU: {count} slices on {}", gpu.info),
            )),
            Err(e) => Err(self.failed(gpu, e)),
        }
    }

    /// After a GPU error: drop the slicers so the next frame uploads anew, and where the
    /// device is lost, the device too, so the next frame opens a new one. The message for
    /// the frame drawn on the CPU instead.
    fn failed(&mut self, gpu: &crate::gpu::Gpu, e: crate::gpu::GpuError) -> String {
        self.slicers.clear();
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
            Some(Ok(slicing)) => match self.gpu.draw(camera, pass, *slicing) {
                Ok((image, note)) => {
                    let rays = camera.width as u64 * camera.height as u64;
                    return (image, RenderStats { rays, samples: 0 }, note);
                }
                Err(e) => renderer = format!("CPU (the GPU failed: {e})"),
            },
            Some(Err(why)) => renderer = format!("CPU ({why})"),
            _ => {}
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
        let (image, stats) = render_sampled(
            &pass.field,
            pass.tf.as_ref(),
            camera,
            &pass.settings,
            pass.rays,
            &|_| {},
        );
        (image, stats, renderer)
    }

    fn run(&mut self, task: Task, reply: &mut dyn FnMut(Reply)) {
        match task {
            Task::Frame(job) => {
                let start = Instant::now();
                let (image, stats, renderer) = self.draw(&job.camera, &job.main);
                let ms = start.elapsed().as_secs_f64() * 1e3;
                let compare = job.a.map(|a| {
                    let (a, _, _) = self.draw(&job.camera, &a);
                    Compare {
                        difference: image.difference(&a, DIFF_GAIN).expect("same camera"),
                        psnr: image.psnr(&a).expect("same camera"),
                        a,
                    }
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

/// The data menu's volumes as `--volume` specs, sorted: every volume file of the data folder
/// ([`crate::data::dir`]) where one is found, and the compiled-in head always.
pub fn data_sets() -> Vec<String> {
    let mut names = crate::data::files();
    if !names.iter().any(|n| n == crate::data::HEAD) {
        names.push(crate::data::HEAD.to_string());
        names.sort();
    }
    names
        .into_iter()
        .map(|n| format!("{}{n}", crate::data::PREFIX))
        .collect()
}

/// The three orthogonal slice views of the loaded volume: each slice's node index and
/// texture, and what the cursor is over.
pub struct SliceViews {
    /// Node index of each slice (x, y, z).
    pub index: [usize; 3],
    textures: [Option<(usize, egui::TextureHandle)>; 3],
    /// What the cursor is over in a slice view: the node and its s and data value.
    pub probe: Option<String>,
}

impl SliceViews {
    /// The middle slices of a grid of `dims`.
    fn new(dims: [usize; 3]) -> SliceViews {
        SliceViews {
            index: dims.map(|n| n / 2),
            textures: [None, None, None],
            probe: None,
        }
    }

    /// Three orthogonal slices through the nodes with a crosshair at the other slices, and
    /// the value under the cursor (s and data units), to relate the rendering to the data.
    fn ui(&mut self, ui: &mut egui::Ui, field: &ScalarField) {
        let dims = field.grid().dims();
        let (lo, hi) = field.range();
        for (index, n) in self.index.iter_mut().zip(dims) {
            *index = (*index).min(n - 1);
        }
        // For the slice normal to `a`: the image's right and up axes.
        let axes = [(1, 2), (0, 2), (0, 1)];
        for (a, name) in ["x", "y", "z"].iter().enumerate() {
            let (r, u) = axes[a];
            let k = self.index[a];
            let stale = self.textures[a]
                .as_ref()
                .is_none_or(|(index, _)| *index != k);
            if stale {
                let mut img =
                    egui::ColorImage::filled([dims[r], dims[u]], egui::Color32::BLACK);
                for y in 0..dims[u] {
                    for x in 0..dims[r] {
                        let mut node = [0usize; 3];
                        node[a] = k;
                        node[r] = x;
                        node[u] = dims[u] - 1 - y;
                        let s = field.at(node[0], node[1], node[2]);
                        img.pixels[y * dims[r] + x] = if s.is_nan() {
                            egui::Color32::from_rgb(200, 0, 0)
                        } else {
                            egui::Color32::from_gray((s * 255.0).round() as u8)
                        };
                    }
                }
                let tex = ui.ctx().load_texture(
                    format!("slice-{name}"),
                    img,
                    egui::TextureOptions::NEAREST,
                );
                self.textures[a] = Some((k, tex));
            }
            ui.add(
                egui::Slider::new(&mut self.index[a], 0..=dims[a] - 1)
                    .text(format!("{name} slice")),
            );
            let Some((_, tex)) = &self.textures[a] else {
                continue;
            };
            let side = 180.0;
            let aspect = dims[u] as f32 / dims[r] as f32;
            let size = if aspect > 1.0 {
                egui::vec2(side / aspect, side)
            } else {
                egui::vec2(side, side * aspect)
            };
            let response =
                ui.add(egui::Image::new((tex.id(), size)).sense(egui::Sense::hover()));
            let rect = response.rect;
            // The crosshair: where the other two slices cut this one.
            let px = |i: usize, n: usize| (i as f32 + 0.5) / n as f32;
            let cx = rect.left() + px(self.index[r], dims[r]) * rect.width();
            let cy = rect.bottom() - px(self.index[u], dims[u]) * rect.height();
            let stroke = egui::Stroke::new(1.0, egui::Color32::from_rgb(255, 200, 0));
            ui.painter().line_segment(
                [egui::pos2(cx, rect.top()), egui::pos2(cx, rect.bottom())],
                stroke,
            );
            ui.painter().line_segment(
                [egui::pos2(rect.left(), cy), egui::pos2(rect.right(), cy)],
                stroke,
            );
            if let Some(pos) = response.hover_pos() {
                let fx = ((pos.x - rect.left()) / rect.width() * dims[r] as f32) as usize;
                let fy = ((rect.bottom() - pos.y) / rect.height() * dims[u] as f32) as usize;
                let mut node = [0usize; 3];
                node[a] = k;
                node[r] = fx.min(dims[r] - 1);
                node[u] = fy.min(dims[u] - 1);
                let s = field.at(node[0], node[1], node[2]);
                let value = lo + s as f64 * (hi - lo);
                self.probe = Some(format!("node {node:?}: s = {s:.4}, value {value:.5}"));
            }
        }
        if let Some(p) = &self.probe {
            ui.small(p.clone());
        }
    }
}

/// The export panel's settings, and the export under way.
pub struct ExportPanel {
    /// The scale of exported PNGs (× the full frame's side).
    pub scale: u32,
    /// Frames in an exported turntable.
    pub turntable_frames: u32,
    /// Views written so far, of how many.
    progress: Option<(Arc<AtomicUsize>, usize)>,
}

impl Default for ExportPanel {
    fn default() -> ExportPanel {
        ExportPanel {
            scale: 1,
            turntable_frames: 36,
            progress: None,
        }
    }
}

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
    fn ui(&self, ctx: &egui::Context, state: &ViewState) -> bool {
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

impl ExportPanel {
    /// Export: the current view as a PNG (at 1, 2 or 4 times the frame's side), a turntable
    /// of numbered PNGs, and the `dvrlab render` command that reproduces the PNG.
    fn ui(
        &mut self,
        ui: &mut egui::Ui,
        state: &ViewState,
        status: Option<&str>,
    ) -> Option<ExportAsked> {
        let mut asked = None;
        let size = FULL_SIZE * self.scale;
        let command = format!(
            "dvrlab render {}",
            state.command_line(EXPORT_PNG, size).join(" ")
        );
        ui.horizontal(|ui| {
            egui::ComboBox::from_label("size")
                .selected_text(format!("{size}²"))
                .show_ui(ui, |ui| {
                    for k in [1, 2, 4] {
                        let px = FULL_SIZE * k;
                        ui.selectable_value(&mut self.scale, k, format!("{px}²"));
                    }
                });
            if ui.button("Save PNG").clicked() {
                asked = Some(ExportAsked::Png);
            }
            if ui.button("Copy command").clicked() {
                ui.ctx().copy_text(command.clone());
            }
        });
        ui.horizontal(|ui| {
            ui.add(egui::Slider::new(&mut self.turntable_frames, 4..=120).text("frames"));
            if ui.button("Turntable").clicked() {
                asked = Some(ExportAsked::Turntable);
            }
        });
        if let Some((done, n)) = &self.progress {
            ui.label(format!("exporting {}/{n}…", done.load(Ordering::Relaxed)));
        }
        if let Some(status) = status {
            ui.small(status);
        }
        ui.add(egui::Label::new(egui::RichText::new(&command).monospace().small()).wrap());
        asked
    }
}

/// What the export panel asks for.
enum ExportAsked {
    /// The current view as a PNG.
    Png,
    /// A turntable of PNGs.
    Turntable,
}

/// The viewer's state and its render worker.
pub struct Viewer {
    /// What the panels edit.
    pub state: ViewState,
    loaded: Loaded,
    /// Classifiers of recent frames, keyed by what they were built from (a table takes tens
    /// of milliseconds, so it is built once per TF, length and side).
    classifiers: Vec<(ClassifierKey, Arc<Classifier>)>,
    /// The loaded volume quantized to some bits, for states that ask.
    quantized: Option<(u32, Arc<ScalarField>)>,
    /// What the last pre-integration table took to build (it is rebuilt when the TF, the
    /// LUT, the table side or the segment length changes).
    pub table_build: Option<String>,
    /// Each lesson's panel, in the registry's order.
    panels: Vec<Box<dyn LessonPanel>>,
    /// The last error (a rejected file, a failed write), shown in the window.
    pub error: Option<String>,
    /// The last export's or load's outcome, shown in the window.
    pub status: Option<String>,
    path_input: String,
    /// The volume being loaded off the UI thread.
    pub loading: Option<String>,
    /// The newest frame shown.
    pub frame: Option<Frame>,
    textures: Vec<egui::TextureHandle>,
    /// The slice views beside the rendering.
    pub slices: SliceViews,
    /// The A/B compare mode: A's state (its camera follows the current one), or `None`.
    pub compare: Option<ViewState>,
    /// The ray probe, once a pixel was clicked.
    pub ray_probe: Option<RayProbe>,
    /// The export panel's settings and the export under way.
    pub export: ExportPanel,
    generation: u64,
    requested: Option<(ViewState, Option<ViewState>, bool)>,
    tasks: Option<Sender<Task>>,
    replies: Option<(Sender<Reply>, Receiver<Reply>)>,
    inline: Worker,
    repaint: Option<egui::Context>,
    dragging: bool,
    /// Show the frame time and samples per second (off for reproducible snapshots).
    pub show_timing: bool,
    /// What draws the frames in place of the renderers (a lab's student stages), if
    /// anything ([`run_with_source`]).
    pub source: Option<Arc<dyn FrameSource>>,
}

impl Viewer {
    /// A viewer on `spec`; `threaded` renders and loads off the UI thread (false does both
    /// inline, for tests).
    pub fn new(
        spec: &str,
        threaded: bool,
        repaint: Option<egui::Context>,
    ) -> Result<Viewer, String> {
        let loaded = load(spec)?;
        let slices = SliceViews::new(loaded.field.grid().dims());
        let state = ViewState {
            volume_spec: spec.to_string(),
            ..ViewState::default()
        };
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
        Ok(Viewer {
            state,
            loaded,
            classifiers: Vec::new(),
            quantized: None,
            table_build: None,
            panels: crate::lessons::panels(),
            error: None,
            status: None,
            path_input: String::new(),
            loading: None,
            frame: None,
            textures: Vec::new(),
            slices,
            compare: None,
            ray_probe: None,
            export: ExportPanel::default(),
            generation: 0,
            requested: None,
            tasks,
            replies,
            inline: Worker::default(),
            repaint,
            dragging: false,
            show_timing: true,
            source: None,
        })
    }

    /// The loaded volume's summary line.
    pub fn summary(&self) -> &str {
        &self.loaded.summary
    }

    /// Loads another volume (off the UI thread when threaded); on failure the previous one
    /// stays and the loader's message is shown.
    pub fn open(&mut self, spec: &str) {
        match &self.replies {
            Some((tx, _)) => {
                let (tx, spec) = (tx.clone(), spec.to_string());
                let ctx = self.repaint.clone();
                self.loading = Some(spec.clone());
                std::thread::spawn(move || {
                    let loaded = load(&spec);
                    let _ = tx.send(Reply::Loaded(spec, loaded));
                    if let Some(ctx) = ctx {
                        ctx.request_repaint();
                    }
                });
            }
            None => {
                let loaded = load(spec);
                self.take(Reply::Loaded(spec.to_string(), loaded));
            }
        }
    }

    /// Asks for a file with the system's dialog (off the UI thread), then opens it.
    fn pick_file(&mut self) {
        let Some((tx, _)) = &self.replies else {
            return;
        };
        let tx = tx.clone();
        let ctx = self.repaint.clone();
        std::thread::spawn(move || {
            let picked = rfd::FileDialog::new()
                .set_title("Open a volume")
                .add_filter("volumes", &["nrrd", "nhdr", "nii", "gz"])
                .pick_file();
            let _ = tx.send(Reply::Picked(picked));
            if let Some(ctx) = ctx {
                ctx.request_repaint();
            }
        });
    }

    /// Takes in one reply from the worker or a loader.
    fn take(&mut self, reply: Reply) {
        match reply {
            Reply::Frame(f) => {
                if self
                    .frame
                    .as_ref()
                    .is_none_or(|old| f.generation >= old.generation)
                {
                    self.frame = Some(*f);
                    self.textures.clear();
                }
            }
            Reply::Exported(result) => {
                self.export.progress = None;
                match result {
                    Ok(message) => self.status = Some(message),
                    Err(e) => self.error = Some(e),
                }
            }
            Reply::Loaded(spec, result) => {
                if self.loading.as_ref() == Some(&spec) {
                    self.loading = None;
                }
                match result {
                    Ok(l) => {
                        self.loaded = l;
                        self.slices = SliceViews::new(self.loaded.field.grid().dims());
                        self.ray_probe = None;
                        self.state.volume_spec = spec;
                        self.error = None;
                    }
                    Err(e) => self.error = Some(e),
                }
            }
            Reply::Picked(Some(path)) => self.open(&path.display().to_string()),
            Reply::Picked(None) => {
                self.status = Some(
                    "no file chosen (where no dialog appears, type the path under Volume)"
                        .into(),
                )
            }
        }
    }

    /// Runs a task on the worker, or inline when not threaded.
    fn submit(&mut self, task: Task) {
        match &self.tasks {
            Some(tx) => {
                let _ = tx.send(task);
            }
            None => {
                let mut replies = Vec::new();
                self.inline.run(task, &mut |r| replies.push(r));
                for r in replies {
                    self.take(r);
                }
            }
        }
    }

    /// Destroys the render worker's GPU device, as a driver reset or an unplugged GPU would:
    /// the next GPU frame is drawn on the CPU with the reason under the image, and the one
    /// after opens a new device. (The lost-device test uses it; it also demonstrates the
    /// fallback.)
    pub fn lose_gpu_device(&mut self) {
        self.submit(Task::LoseGpu);
    }

    /// A right-drag by (`dx`, `dy`) image widths/heights on a window/level TF: right moves
    /// the level (the window's centre) up by dx, down narrows the window by a factor e^dy.
    /// Another TF first becomes the window/level TF of its full range.
    pub fn drag_window(&mut self, dx: f32, dy: f32) {
        let w = self.state.tf.window_of().unwrap_or(Window::FULL);
        let (c, wd) = (Window::CENTRES, Window::WIDTHS);
        self.set_window(Window {
            centre: (w.centre + dx).clamp(*c.start(), *c.end()),
            width: (w.width * (-dy).exp()).clamp(*wd.start(), *wd.end()),
        });
    }

    /// Makes the TF the window/level TF of `w` (the classification panel's sliders and the
    /// right-drag); a window that is not valid changes nothing.
    pub fn set_window(&mut self, w: Window) {
        self.state.set_window(w);
    }

    /// Selects a transfer-function preset (what the classification panel does); unknown names
    /// change nothing.
    pub fn select_tf(&mut self, name: &str) {
        self.state.select_tf(name);
    }

    /// Starts the A/B compare mode with A = the current settings (the camera stays shared).
    pub fn capture_a(&mut self) {
        self.compare = Some(self.state.clone());
    }

    /// The volume a state renders: the loaded one, or it quantized (cached per bit depth).
    fn field_for(&mut self, state: &ViewState) -> Arc<ScalarField> {
        let Some(bits) = state.quantize else {
            return self.loaded.field.clone();
        };
        match &self.quantized {
            Some((b, f)) if *b == bits => f.clone(),
            _ => {
                let f = Arc::new(state.volume(&self.loaded.field).into_owned());
                self.quantized = Some((bits, f.clone()));
                f
            }
        }
    }

    /// A state's pass for `camera`: its volume, settings (coarse or not), classifier, rays
    /// per pixel and GPU choice. Classifiers are cached (the last four).
    fn pass(&mut self, state: &ViewState, camera: &Camera, coarse: bool) -> Pass {
        let field = self.field_for(state);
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
            gpu: state.gpu_slicing(),
            slices: settings.planes.map_or(state.slices, |p| p.count),
            source: self.source.clone(),
            fast: state.fast_path,
        }
    }

    /// A's state with the current camera and volume.
    fn a_state(&self) -> Option<ViewState> {
        self.compare.as_ref().map(|a| ViewState {
            volume_spec: self.state.volume_spec.clone(),
            azimuth: self.state.azimuth,
            elevation: self.state.elevation,
            axis: self.state.axis,
            perspective: self.state.perspective,
            zoom: self.state.zoom,
            ..a.clone()
        })
    }

    /// The loaded volume (before any state's quantization or crop).
    pub fn field(&self) -> &ScalarField {
        &self.loaded.field
    }

    /// Marks the camera as moving (as a drag does): frames are then coarse until it stops.
    pub fn set_moving(&mut self, moving: bool) {
        self.dragging = moving;
    }

    /// Measures what the viewer shows while the camera moves and after it stops, without a
    /// window: a UI at `ui_hz` turns the camera by one degree per tick for `seconds` (frames
    /// coarse), then stops. Counts the frames taken in per second of motion and the time from
    /// stopping to the full-quality frame of the final view. A threaded viewer measures the
    /// worker as it runs; an inline one renders each frame inside its tick.
    pub fn measure_motion(&mut self, ui_hz: f64, seconds: f64) -> MotionMeasure {
        let tick = std::time::Duration::from_secs_f64(1.0 / ui_hz);
        let generation = |v: &Viewer| v.frame.as_ref().map(|f| (f.generation, f.coarse));
        // Motion: a drag turning the camera one degree per tick.
        self.set_moving(true);
        let (start, mut shown, mut last) = (Instant::now(), 0u32, generation(self));
        let mut coarse_ms = Vec::new();
        while start.elapsed().as_secs_f64() < seconds {
            let t = Instant::now();
            self.state.azimuth = (self.state.azimuth + 1.0) % 360.0;
            self.update_frames();
            let now = generation(self);
            if now != last {
                shown += 1;
                coarse_ms.extend(self.frame.as_ref().map(|f| f.ms));
                last = now;
            }
            std::thread::sleep(tick.saturating_sub(t.elapsed()));
        }
        let moving_s = start.elapsed().as_secs_f64();
        // Stop: ticks until the full frame of the final view arrives (at most 10 s).
        self.set_moving(false);
        let stopped = Instant::now();
        loop {
            self.update_frames();
            let full = self
                .frame
                .as_ref()
                .is_some_and(|f| !f.coarse && f.generation == self.generation);
            if full || stopped.elapsed().as_secs_f64() > 10.0 {
                break;
            }
            std::thread::sleep(tick);
        }
        MotionMeasure {
            frames_per_s: f64::from(shown) / moving_s,
            coarse_ms: crate::bench::median(&mut coarse_ms),
            full_after_ms: stopped.elapsed().as_secs_f64() * 1e3,
            full_ms: self.frame.as_ref().map_or(f64::NAN, |f| f.ms),
        }
    }

    /// Requests a frame if the state changed (coarse while the camera moves), and takes in
    /// finished frames, loads and exports.
    pub fn update_frames(&mut self) {
        self.state.normalize();
        let a_state = self.a_state();
        let coarse = self.dragging;
        let key = (self.state.clone(), a_state.clone(), coarse);
        if self.requested.as_ref() != Some(&key) {
            self.generation += 1;
            let size = if coarse {
                FULL_SIZE / COARSE_FACTOR
            } else {
                FULL_SIZE
            };
            let camera = self.state.camera(&self.loaded.field, size);
            let state = self.state.clone();
            let main = self.pass(&state, &camera, coarse);
            let a = a_state.as_ref().map(|a| self.pass(a, &camera, coarse));
            let job = Job {
                generation: self.generation,
                camera,
                coarse,
                main,
                a,
            };
            self.submit(Task::Frame(Box::new(job)));
            self.requested = Some(key);
        }
        let replies: Vec<Reply> = match &self.replies {
            Some((_, rx)) => rx.try_iter().collect(),
            None => Vec::new(),
        };
        for r in replies {
            self.take(r);
        }
        // The ray probe follows the state: one ray, cheap enough for every update.
        if let Some(RayProbe { pixel: (x, y), .. }) = self.ray_probe.take() {
            let samples = self.probe_samples(x, y);
            self.ray_probe = Some(RayProbe {
                pixel: (x, y),
                samples,
            });
        }
    }

    /// The samples along the full frame's ray through pixel (x, y).
    fn probe_samples(&mut self, x: u32, y: u32) -> Vec<ProbeSample> {
        let camera = self.state.camera(&self.loaded.field, FULL_SIZE);
        let state = self.state.clone();
        let pass = self.pass(&state, &camera, false);
        let s = &pass.settings;
        let offset = s.jitter.map_or(1.0, |seed| jitter_offset(seed, x, y));
        probe_ray(&pass.field, pass.tf.as_ref(), &camera.ray(x, y), s, offset)
    }

    /// Probes the ray through full-frame pixel (x, y) (what a click on the image does).
    pub fn probe_pixel(&mut self, x: u32, y: u32) {
        let (x, y) = (x.min(FULL_SIZE - 1), y.min(FULL_SIZE - 1));
        let samples = self.probe_samples(x, y);
        self.ray_probe = Some(RayProbe {
            pixel: (x, y),
            samples,
        });
    }

    /// Writes the current view at `export.scale` × the full frame's side to `out`, with the
    /// TF file an edited TF needs and the command that reproduces it (`out` with `.txt`).
    pub fn export_png(&mut self, out: &str) {
        let size = FULL_SIZE * self.export.scale.max(1);
        let state = self.state.clone();
        self.write_views(vec![(state, PathBuf::from(out))], size);
    }

    /// Writes a turntable: `export.turntable_frames` views orbiting the azimuth from the current
    /// one, as `dir/frame_000.png`, … with a command per frame.
    pub fn export_turntable(&mut self, dir: &str) {
        if let Err(e) = std::fs::create_dir_all(dir) {
            self.error = Some(format!("cannot create {dir}: {e}"));
            return;
        }
        let n = self.export.turntable_frames.max(1);
        let views = (0..n)
            .map(|i| {
                let mut state = self.state.clone();
                state.axis = None;
                state.azimuth = (self.state.azimuth + 360.0 * i as f32 / n as f32 + 180.0)
                    .rem_euclid(360.0)
                    - 180.0;
                (state, Path::new(dir).join(format!("frame_{i:03}.png")))
            })
            .collect();
        self.write_views(views, FULL_SIZE * self.export.scale.max(1));
    }

    fn write_views(&mut self, states: Vec<(ViewState, PathBuf)>, size: u32) {
        let field = self.loaded.field.clone();
        let mut views = Vec::new();
        for (state, path) in states {
            let out = path.display().to_string();
            if let Some((tf_path, text)) = state.tf_export(&out)
                && let Err(e) = std::fs::write(&tf_path, text)
            {
                self.error = Some(format!("cannot write {}: {e}", tf_path.display()));
                return;
            }
            let camera = state.camera(&field, size);
            let pass = self.pass(&state, &camera, false);
            let command = format!("dvrlab render {}", state.command_line(&out, size).join(" "));
            views.push((camera, pass, path, command));
        }
        let progress = Arc::new(AtomicUsize::new(0));
        self.export.progress = Some((progress.clone(), views.len()));
        self.status = None;
        self.submit(Task::Export(Export { views, progress }));
    }

    /// The whole window: the lesson panel on the left, the rendering in the middle.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        self.update_frames();
        egui::Panel::top("menu").show(ui, |ui| self.menu(ui));
        egui::Panel::left("lessons")
            .resizable(true)
            .default_size(340.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.panel(ui));
            });
        egui::Panel::right("slices")
            .resizable(false)
            .default_size(200.0)
            .show(ui, |ui| self.slices.ui(ui, &self.loaded.field));
        egui::CentralPanel::default().show(ui, |ui| self.view(ui));
        let ctx = ui.ctx().clone();
        if let Some(probe) = &self.ray_probe
            && !probe.ui(&ctx, &self.state)
        {
            self.ray_probe = None;
        }
    }

    /// The menu bar: File → Open… (the system's dialog), the course's data sets, the
    /// synthetic volumes, Save PNG and Quit; a spinner while a volume loads.
    fn menu(&mut self, ui: &mut egui::Ui) {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                if ui.button("Open…").clicked() {
                    self.pick_file();
                    ui.close();
                }
                ui.menu_button("Data sets", |ui| {
                    match crate::data::dir() {
                        Some(dir) => ui.label(format!("in {}", dir.display())),
                        None => ui.label(format!(
                            "no data folder (set {}); the CT head is compiled in",
                            crate::data::ENV
                        )),
                    };
                    for spec in data_sets() {
                        if ui.button(&spec).clicked() {
                            self.open(&spec);
                            ui.close();
                        }
                    }
                });
                ui.menu_button("Synthetic", |ui| {
                    for spec in SYNTHETIC {
                        if ui.button(spec).clicked() {
                            self.open(spec);
                            ui.close();
                        }
                    }
                });
                ui.separator();
                if ui.button("Save PNG").clicked() {
                    self.export_png(EXPORT_PNG);
                    ui.close();
                }
                if ui.button("Quit").clicked() {
                    ui.send_viewport_cmd(egui::ViewportCommand::Close);
                }
            });
            if let Some(spec) = &self.loading {
                ui.spinner();
                ui.label(format!("loading {spec}…"));
            }
        });
    }

    fn panel(&mut self, ui: &mut egui::Ui) {
        ui.heading("dvrlab");
        ui.label("Volume");
        ui.horizontal(|ui| {
            for spec in SYNTHETIC {
                if ui
                    .selectable_label(self.state.volume_spec == spec, spec)
                    .clicked()
                {
                    self.open(spec);
                }
            }
        });
        ui.horizontal(|ui| {
            ui.add(
                egui::TextEdit::singleline(&mut self.path_input)
                    .hint_text(".nrrd / .nii(.gz) path")
                    .desired_width(220.0),
            );
            if ui.button("Open").clicked() {
                let path = self.path_input.clone();
                self.open(&path);
            }
        });
        ui.small(self.loaded.summary.clone());
        if let Some(e) = &self.error {
            ui.colored_label(egui::Color32::from_rgb(220, 60, 60), e);
        }
        ui.separator();
        ui.label("Camera");
        let s = &mut self.state;
        ui.add(egui::Slider::new(&mut s.azimuth, -180.0..=180.0).text("azimuth°"));
        ui.add(egui::Slider::new(&mut s.elevation, -90.0..=90.0).text("elevation°"));
        ui.add(egui::Slider::new(&mut s.zoom, 1.0..=8.0).text("zoom"));
        ui.horizontal_wrapped(|ui| {
            if ui.selectable_label(s.axis.is_none(), "orbit").clicked() {
                s.axis = None;
            }
            for a in AxisView::ALL {
                if ui.selectable_label(s.axis == Some(a), a.name()).clicked() {
                    s.axis = Some(a);
                    s.perspective = false;
                }
            }
        });
        ui.horizontal(|ui| {
            ui.checkbox(&mut s.perspective, "perspective");
            if ui.button("reset").clicked() {
                let spec = s.volume_spec.clone();
                *s = ViewState {
                    volume_spec: spec,
                    tf_name: s.tf_name.clone(),
                    tf: s.tf.clone(),
                    ..ViewState::default()
                };
            }
        });
        ui.separator();
        self.compare_panel(ui);
        ui.separator();
        match self.export.ui(ui, &self.state, self.status.as_deref()) {
            Some(ExportAsked::Png) => self.export_png(EXPORT_PNG),
            Some(ExportAsked::Turntable) => self.export_turntable(EXPORT_TURNTABLE),
            None => {}
        }
        ui.separator();
        let mut demo = None;
        for (lesson, panel) in LESSONS.iter().zip(&mut self.panels) {
            let title = format!("{}. {}", lesson.number, lesson.title);
            egui::CollapsingHeader::new(title)
                .default_open(lesson.number == 1)
                .show(ui, |ui| {
                    let mut view = PanelView {
                        state: &mut self.state,
                        field: &self.loaded.field,
                        histogram: &self.loaded.histogram,
                        table_build: self.table_build.as_deref(),
                        error: &mut self.error,
                        demo: None,
                    };
                    panel.ui(ui, &mut view);
                    demo = demo.or(view.demo);
                    ui.small(format!("CLI: {}", lesson.cli_flags().join(" ")));
                });
        }
        if let Some(name) = demo {
            self.load_demo(name);
        }
    }

    /// A/B compare: capture the current settings as A, change them (B), and see both with
    /// the difference image and the PSNR; the camera is shared.
    fn compare_panel(&mut self, ui: &mut egui::Ui) {
        ui.label("A/B compare");
        ui.horizontal(|ui| {
            let mut on = self.compare.is_some();
            if ui.checkbox(&mut on, "compare A/B").changed() {
                if on {
                    self.capture_a();
                } else {
                    self.compare = None;
                }
            }
            if self.compare.is_some() {
                if ui.button("set A to current").clicked() {
                    self.capture_a();
                }
                if ui.button("swap A/B").clicked() {
                    self.swap_ab();
                }
            }
        });
        if self.compare.is_some() {
            ui.small("A: the captured settings; B: the current ones; one camera.");
        }
    }

    /// Exchanges A and B's settings (the camera stays).
    pub fn swap_ab(&mut self) {
        if let Some(a) = self.a_state() {
            self.compare = Some(self.state.clone());
            self.state = a;
        }
    }

    /// Loads demo `name`'s A/B preset: its first figure's artifact panel as A and remedy
    /// panel as B (the demo's camera and volume; the volume loads if it is another one).
    pub fn load_demo(&mut self, name: &str) {
        let Some(d) = crate::demos::demo(name) else {
            return;
        };
        let figures = crate::demos::figures(name);
        let Some(crate::demos::Figure::Panels { panels, .. }) = figures.first() else {
            return;
        };
        let (a, b) = (panels[d.ab.0].state.clone(), panels[d.ab.1].state.clone());
        let spec = b.volume_spec.clone();
        self.state = ViewState {
            volume_spec: self.state.volume_spec.clone(),
            ..b
        };
        self.compare = Some(a);
        if spec != self.state.volume_spec {
            self.open(&spec);
        }
    }

    /// The volume's bounding box and an x/y/z axis triad at its origin, drawn over the image
    /// with the frame's own camera, so orientation is never a guess.
    fn overlay(&self, ui: &egui::Ui, rect: egui::Rect) {
        let field = &self.loaded.field;
        let cam = self.state.camera(field, FULL_SIZE);
        let scale = rect.width() / FULL_SIZE as f32;
        let to_screen = |p: glam::Vec3| {
            cam.project(p)
                .map(|(x, y)| rect.min + egui::vec2(x * scale, y * scale))
        };
        let b = field.grid().box_max();
        let corner = |c: usize| {
            glam::Vec3::new(
                if c & 1 == 1 { b.x } else { 0.0 },
                if c & 2 == 2 { b.y } else { 0.0 },
                if c & 4 == 4 { b.z } else { 0.0 },
            )
        };
        let painter = ui.painter_at(rect);
        let edge = egui::Stroke::new(1.0, egui::Color32::from_gray(150));
        for a in 0..8usize {
            for bit in [1usize, 2, 4] {
                if a & bit == 0
                    && let (Some(p), Some(q)) =
                        (to_screen(corner(a)), to_screen(corner(a | bit)))
                {
                    painter.line_segment([p, q], edge);
                }
            }
        }
        let len = 0.25 * b.max_element().max(1.0);
        for (axis, colour, name) in [
            (glam::Vec3::X, egui::Color32::from_rgb(230, 70, 70), "x"),
            (glam::Vec3::Y, egui::Color32::from_rgb(70, 200, 70), "y"),
            (glam::Vec3::Z, egui::Color32::from_rgb(80, 120, 240), "z"),
        ] {
            if let (Some(o), Some(t)) = (to_screen(glam::Vec3::ZERO), to_screen(axis * len)) {
                painter.line_segment([o, t], egui::Stroke::new(2.5, colour));
                painter.text(
                    t,
                    egui::Align2::CENTER_CENTER,
                    name,
                    egui::FontId::proportional(14.0),
                    colour,
                );
            }
        }
    }

    /// The rendering: B (the current state) with its overlay, and in the A/B compare mode A
    /// beside it and the difference below, with the PSNR. Drag orbits (coarse frames while
    /// moving), the wheel zooms, a click probes the ray through the pixel.
    fn view(&mut self, ui: &mut egui::Ui) {
        let Some(frame) = &self.frame else {
            ui.label("rendering…");
            return;
        };
        if self.textures.is_empty() {
            let mut images = vec![&frame.image];
            if let Some(c) = &frame.compare {
                images.extend([&c.a, &c.difference]);
            }
            self.textures = images
                .iter()
                .enumerate()
                .map(|(i, image)| {
                    let rgb = image.to_rgb8();
                    let img = egui::ColorImage::from_rgb(
                        [rgb.width() as usize, rgb.height() as usize],
                        rgb.as_raw(),
                    );
                    ui.ctx().load_texture(
                        format!("render-{i}"),
                        img,
                        egui::TextureOptions::LINEAR,
                    )
                })
                .collect();
        }
        let kind = if frame.coarse { "coarse" } else { "full" };
        let gpu = frame.renderer.starts_with("GPU");
        let speed = if gpu {
            "the GPU counts no samples".to_string()
        } else if !self.show_timing {
            format!("{} samples", frame.stats.samples)
        } else {
            let per_s = frame.stats.samples as f64 / (frame.ms / 1e3).max(1e-9);
            format!("{per_s:.2e} samples/s")
        };
        if self.show_timing {
            ui.label(format!("{kind} frame: {:.0} ms, {speed}", frame.ms));
        } else {
            ui.label(format!("{kind} frame: {speed}"));
        }
        ui.small(format!("renderer: {}", frame.renderer));
        let compare = frame.compare.as_ref().map(|c| c.psnr);
        if let Some(psnr) = compare {
            ui.label(format!(
                "PSNR of B against A: {psnr:.2} dB; difference ×{DIFF_GAIN}"
            ));
        }
        let ids: Vec<egui::TextureId> = self.textures.iter().map(|t| t.id()).collect();
        let avail = ui.available_size();
        let response = if compare.is_some() {
            let side = (avail.x / 2.0 - 8.0).min(avail.y / 2.0 - 16.0).max(48.0);
            let size = egui::vec2(side, side);
            let b = ui
                .horizontal(|ui| {
                    let b = ui.vertical(|ui| {
                        ui.label("B (current)");
                        ui.add(
                            egui::Image::new((ids[0], size))
                                .sense(egui::Sense::click_and_drag()),
                        )
                    });
                    ui.vertical(|ui| {
                        ui.label("A (captured)");
                        ui.add(egui::Image::new((ids[1], size)));
                    });
                    b.inner
                })
                .inner;
            ui.label(format!("|A − B| × {DIFF_GAIN}"));
            ui.add(egui::Image::new((ids[2], size * 0.75)));
            b
        } else {
            let side = avail.x.min(avail.y).max(64.0);
            ui.add(
                egui::Image::new((ids[0], egui::vec2(side, side)))
                    .sense(egui::Sense::click_and_drag()),
            )
        };
        response.widget_info(|| {
            egui::WidgetInfo::labeled(egui::Role::Image, true, "rendered view")
        });
        let rect = response.rect;
        self.overlay(ui, rect);
        // Drag orbits (a coarse frame while moving), a right-drag sets the window and level
        // of a window/level TF as clinical viewers do, the wheel zooms, a click probes.
        self.dragging = response.dragged();
        if response.dragged_by(egui::PointerButton::Secondary) {
            let d = response.drag_delta();
            self.drag_window(d.x / rect.width(), d.y / rect.height());
        } else if response.dragged() {
            let d = response.drag_delta();
            self.state.axis = None;
            self.state.azimuth =
                (self.state.azimuth - d.x * 0.4 + 180.0).rem_euclid(360.0) - 180.0;
            self.state.elevation = (self.state.elevation + d.y * 0.4).clamp(-90.0, 90.0);
        }
        if response.clicked()
            && let Some(pos) = response.interact_pointer_pos()
        {
            let to_px = |v: f32| (v * FULL_SIZE as f32).clamp(0.0, FULL_SIZE as f32 - 1.0);
            let x = to_px((pos.x - rect.left()) / rect.width());
            let y = to_px((pos.y - rect.top()) / rect.height());
            self.probe_pixel(x as u32, y as u32);
        }
        if let Some(RayProbe { pixel: (x, y), .. }) = &self.ray_probe {
            let scale = rect.width() / FULL_SIZE as f32;
            let p = rect.min + egui::vec2((*x as f32 + 0.5) * scale, (*y as f32 + 0.5) * scale);
            let stroke = egui::Stroke::new(1.5, egui::Color32::from_rgb(255, 200, 0));
            ui.painter().circle_stroke(p, 5.0, stroke);
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.state.zoom = (self.state.zoom * (1.0 + scroll * 0.002)).clamp(1.0, 8.0);
            }
        }
    }
}

impl eframe::App for Viewer {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        Viewer::ui(self, ui);
    }
}

/// Writes every lesson's figures under `dir/lesson<NN>/` and a default render of
/// Marschner–Lobb as `dir/marschner-lobb.png`; returns `dir`. A figure whose input cannot be
/// had is left out, and the reason printed.
pub fn gallery(dir: &Path) -> anyhow::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    for lesson in LESSONS {
        let written = write_figures(lesson, &dir.join(format!("lesson{:02}", lesson.number)))?;
        for unavailable in written.skipped {
            eprintln!("gallery: lesson {}: {unavailable}", lesson.number);
        }
    }
    let viewer = Viewer::new("marschner-lobb:41", false, None).map_err(anyhow::Error::msg)?;
    let mut viewer = viewer;
    viewer.update_frames();
    if let Some(frame) = &viewer.frame {
        frame.image.save_png(&dir.join("marschner-lobb.png"))?;
    }
    Ok(dir.to_path_buf())
}

/// Opens the viewer on `spec`. Without a display (no DISPLAY or WAYLAND_DISPLAY), or when the
/// window cannot open, says so in one line, writes the gallery to `dvrlab-gallery/` and
/// prints its path.
pub fn run(spec: &str) -> anyhow::Result<()> {
    run_with_source(spec, None)
}

/// Whether a window can open: `DISPLAY` or `WAYLAND_DISPLAY` is set.
pub fn has_display() -> bool {
    std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some()
}

/// [`run`], with the frames drawn by `source` (a lab's `cargo run --features viewer` hands it
/// the student's stages), which also sets up the view it opens on.
pub fn run_with_source(spec: &str, source: Option<Arc<dyn FrameSource>>) -> anyhow::Result<()> {
    if has_display() {
        let spec = spec.to_string();
        let options = eframe::NativeOptions {
            viewport: egui::ViewportBuilder::default()
                .with_inner_size([1280.0, 800.0])
                .with_title("dvrlab"),
            ..Default::default()
        };
        let result = eframe::run_native(
            "dvrlab",
            options,
            Box::new(move |cc| {
                let mut viewer = Viewer::new(&spec, true, Some(cc.egui_ctx.clone()))?;
                if let Some(source) = &source {
                    source.open(&mut viewer.state);
                }
                viewer.source = source;
                Ok(Box::new(viewer) as Box<dyn eframe::App>)
            }),
        );
        match result {
            Ok(()) => return Ok(()),
            Err(e) => eprintln!(
                "the viewer window could not open ({e}); writing the lesson gallery instead"
            ),
        }
    } else {
        eprintln!(
            "no display (DISPLAY and WAYLAND_DISPLAY are unset): writing the lesson gallery instead"
        );
    }
    let dir = gallery(Path::new("dvrlab-gallery"))?;
    println!("{}", dir.canonicalize().unwrap_or(dir).display());
    Ok(())
}
