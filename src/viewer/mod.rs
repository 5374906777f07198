//! The viewer: one window where every lesson of the registry is a panel of toggles over a
//! live CPU rendering (each book chapter's "Try it" names its lesson's toggles). Without a
//! display it writes the lesson gallery instead, so `cargo run --release` is never a dead end.

mod canvas;
mod compare;
mod export;
mod passes;
mod probe;
mod slices;
mod worker;

pub use compare::{AbCompare, Compare, DIFF_GAIN};
pub use export::ExportPanel;
pub use probe::RayProbe;
pub use slices::SliceViews;
pub use worker::Frame;

use crate::camera::AxisView;
use crate::classification::Window;
use crate::io::{self, LoadOptions, VolumeSpec};
use crate::lessons::{LESSONS, write_figures};
use crate::panel::{LessonPanel, PanelView};
use crate::render::{ProbeSample, probe_ray};
use crate::traversal::jitter_offset;
use crate::volume::ScalarField;
use canvas::Canvas;
use export::ExportAsked;
use passes::Passes;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicUsize;
use std::time::Instant;
use worker::{Export, Job, Reply, Task, WorkerLink};

pub use crate::view::{Backend, COARSE_FACTOR, FULL_SIZE, FrameSource, Sampling, ViewState};

/// The synthetic volumes the Volume row and the File menu offer.
pub const SYNTHETIC: [&str; 3] = ["marschner-lobb:41", "marschner-lobb:81", "sphere:64"];

/// Where Save PNG writes (in the current folder); the turntable goes to [`EXPORT_TURNTABLE`].
pub const EXPORT_PNG: &str = "dvrlab-view.png";
/// The turntable's folder.
pub const EXPORT_TURNTABLE: &str = "dvrlab-turntable";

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

/// The viewer's state: what the panels edit, the loaded volume, and its sub-states (the
/// rendering, the slice views, the A/B compare mode, the ray probe, the export panel, the
/// caches frames are made from and the link to the render worker), each with its own `ui`.
pub struct Viewer {
    /// What the panels edit.
    pub state: ViewState,
    loaded: Loaded,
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
    canvas: Canvas,
    /// The slice views beside the rendering.
    pub slices: SliceViews,
    /// The A/B compare mode.
    pub compare: AbCompare,
    /// The ray probe, once a pixel was clicked.
    pub ray_probe: Option<RayProbe>,
    /// The export panel's settings and the export under way.
    pub export: ExportPanel,
    passes: Passes,
    link: WorkerLink,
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
        Ok(Viewer {
            state,
            loaded,
            panels: crate::lessons::panels(),
            error: None,
            status: None,
            path_input: String::new(),
            loading: None,
            frame: None,
            canvas: Canvas::default(),
            slices,
            compare: AbCompare::default(),
            ray_probe: None,
            export: ExportPanel::default(),
            passes: Passes::default(),
            link: WorkerLink::new(threaded, repaint),
            show_timing: true,
            source: None,
        })
    }

    /// Draws with the GPU ray caster where the default adapter is a hardware GPU (a
    /// software one, such as lavapipe, is slower than the CPU renderer, which stays the
    /// default there). The frame's line names the renderer, and why a frame fell back.
    pub fn prefer_hardware_gpu(&mut self) {
        #[cfg(feature = "gpu")]
        if crate::gpu::Gpu::hardware_adapter().is_some() {
            self.state.backend = Backend::GpuRaycast;
        }
    }

    /// The loaded volume's summary line.
    pub fn summary(&self) -> &str {
        &self.loaded.summary
    }

    /// Loads another volume (off the UI thread when threaded); on failure the previous one
    /// stays and the loader's message is shown.
    pub fn open(&mut self, spec: &str) {
        let owned = spec.to_string();
        match self.link.spawn(move || {
            let loaded = load(&owned);
            Reply::Loaded(owned, loaded)
        }) {
            Some(reply) => self.take(reply),
            None => self.loading = Some(spec.to_string()),
        }
    }

    /// Asks for a file with the system's dialog (off the UI thread), then opens it.
    fn pick_file(&mut self) {
        if !self.link.threaded() {
            return;
        }
        self.link.spawn(|| {
            let picked = rfd::FileDialog::new()
                .set_title("Open a volume")
                .add_filter("volumes", &["nrrd", "nhdr", "nii", "gz"])
                .pick_file();
            Reply::Picked(picked)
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
                    self.canvas.forget();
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
                        self.passes.forget();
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

    /// Runs a task on the worker (inline when not threaded, its replies taken in at once).
    fn submit(&mut self, task: Task) {
        for reply in self.link.submit(task) {
            self.take(reply);
        }
    }

    /// Destroys the render worker's GPU device, as a driver reset or an unplugged GPU would:
    /// the next GPU frame is drawn on the CPU with the reason under the image, and the one
    /// after opens a new device. (The lost-device test uses it; it also demonstrates the
    /// fallback.)
    pub fn lose_gpu_device(&mut self) {
        self.submit(Task::LoseGpu);
    }

    /// A right-drag by (`dx`, `dy`) image widths/heights ([`ViewState::drag_window`]).
    pub fn drag_window(&mut self, dx: f32, dy: f32) {
        self.state.drag_window(dx, dy);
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
        self.compare.capture(&self.state);
    }

    /// Exchanges A and B's settings (the camera stays).
    pub fn swap_ab(&mut self) {
        self.compare.swap(&mut self.state);
    }

    /// The loaded volume (before any state's quantization or crop).
    pub fn field(&self) -> &ScalarField {
        &self.loaded.field
    }

    /// Marks the camera as moving (as a drag does): frames are then coarse until it stops.
    pub fn set_moving(&mut self, moving: bool) {
        self.canvas.moving = moving;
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
                .is_some_and(|f| !f.coarse && f.generation == self.link.generation);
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
        let a_state = self.compare.a_state(&self.state);
        let coarse = self.canvas.moving && !keeps_up(self.frame.as_ref());
        if let Some(generation) = self.link.ask((self.state.clone(), a_state.clone(), coarse)) {
            let size = if coarse {
                FULL_SIZE / COARSE_FACTOR
            } else {
                FULL_SIZE
            };
            let (field, source) = (&self.loaded.field, self.source.as_ref());
            let camera = self.state.camera(field, size);
            let main = self
                .passes
                .pass(field, &self.state, &camera, coarse, source);
            let a = a_state.map(|a| self.passes.pass(field, &a, &camera, coarse, source));
            let job = Job {
                generation,
                camera,
                coarse,
                main,
                a,
            };
            self.submit(Task::Frame(Box::new(job)));
        }
        for reply in self.link.replies() {
            self.take(reply);
        }
        // The ray probe follows the state: one ray, cheap enough for every update.
        if let Some(RayProbe { pixel: (x, y), .. }) = self.ray_probe.take() {
            self.probe_pixel(x, y);
        }
    }

    /// The samples along the full frame's ray through pixel (x, y).
    fn probe_samples(&mut self, x: u32, y: u32) -> Vec<ProbeSample> {
        let field = &self.loaded.field;
        let camera = self.state.camera(field, FULL_SIZE);
        let pass = self.passes.pass(field, &self.state, &camera, false, None);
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
            let source = self.source.as_ref();
            let pass = self.passes.pass(&field, &state, &camera, false, source);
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
        camera_panel(ui, &mut self.state);
        ui.separator();
        self.compare.ui(ui, &mut self.state);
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
                        table_build: self.passes.table_build.as_deref(),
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
        self.compare.a = Some(a);
        if spec != self.state.volume_spec {
            self.open(&spec);
        }
    }

    /// The rendering ([`Canvas`]), and the probe of the pixel a click asks for.
    fn view(&mut self, ui: &mut egui::Ui) {
        let Some(frame) = &self.frame else {
            ui.label("rendering…");
            return;
        };
        let probe = self.ray_probe.as_ref().map(|p| p.pixel);
        let (state, field) = (&mut self.state, &self.loaded.field);
        let clicked = self
            .canvas
            .ui(ui, frame, state, field, probe, self.show_timing);
        if let Some((x, y)) = clicked {
            self.probe_pixel(x, y);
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
                } else {
                    viewer.prefer_hardware_gpu();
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

/// A full frame the GPU draws in at most this many ms keeps up with a moving camera (30
/// frames a second).
pub const KEEP_UP_MS: f64 = 33.0;

/// Whether a moving camera gets full frames: the last frame was a full one, drawn on the GPU
/// in at most [`KEEP_UP_MS`]. Once a frame is slower the camera moves on coarse frames (CPU
/// ones too), until it stops.
fn keeps_up(last: Option<&Frame>) -> bool {
    last.is_some_and(|f| !f.coarse && f.renderer.starts_with("GPU") && f.ms <= KEEP_UP_MS)
}

/// The camera's controls: orbit angles, zoom, the axis views, perspective and reset.
fn camera_panel(ui: &mut egui::Ui, s: &mut ViewState) {
    ui.label("Camera");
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
}

#[cfg(test)]
mod tests {
    use super::{Frame, KEEP_UP_MS, keeps_up};
    use crate::render::{Image, RenderStats};

    fn frame(renderer: &str, ms: f64, coarse: bool) -> Frame {
        Frame {
            generation: 1,
            image: Image {
                width: 1,
                height: 1,
                pixels: vec![glam::Vec3::ZERO],
            },
            stats: RenderStats::default(),
            ms,
            coarse,
            renderer: renderer.into(),
            compare: None,
        }
    }

    /// A moving camera gets full frames only after a full GPU frame within the budget.
    #[test]
    fn a_moving_camera_is_drawn_full_where_the_gpu_keeps_up() {
        let gpu = "GPU ray casting on a test adapter";
        assert!(keeps_up(Some(&frame(gpu, KEEP_UP_MS, false))));
        assert!(!keeps_up(Some(&frame(gpu, KEEP_UP_MS + 1.0, false))));
        assert!(
            !keeps_up(Some(&frame(gpu, 1.0, true))),
            "after a coarse frame"
        );
        assert!(!keeps_up(Some(&frame("CPU", 1.0, false))), "on the CPU");
        assert!(!keeps_up(None), "before the first frame");
    }
}
