//! What a view is: the volume, transfer function, camera and every stage's settings as plain
//! data ([`ViewState`]), how it renders (CPU, or the GPU slicer), and the `dvrlab render`
//! command line that reproduces it. The viewer edits one; the lesson 8 demos are lists of
//! them; the tests check that each command reproduces its image.

use crate::camera::{AxisView, Camera, Projection, View};
use crate::classification::{DEFAULT_PRESET, TransferFunction, Window, preset};
use crate::illumination::Light;
use crate::preintegration::{self, Classifier};
use crate::reconstruction::Filter;
use crate::render::{
    Buffer, Classification, Image, RaySampling, RenderSettings, RenderStats, ScalarColour,
    render_sampled,
};
use crate::slicing::Slicing;
use crate::tf2d::{GradientClassifier, Tf2d};
use crate::traversal::{Mode, Order};
use crate::volume::ScalarField;
use std::borrow::Cow;
use std::path::{Path, PathBuf};

/// The image side of a full-quality viewer frame, and of an exported view at scale 1.
pub const FULL_SIZE: u32 = 512;
/// Coarse frames (while the camera moves) are this many times smaller, with this many times
/// the step.
pub const COARSE_FACTOR: u32 = 4;

/// The LUT length when none is given (`--lut`).
pub const DEFAULT_LUT: usize = 1024;

/// How the CPU renderer samples: segments along rays, or a slicer's planes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampling {
    /// Segments along each ray (the ray caster).
    Segments,
    /// The planes a slicer draws.
    Planes(Slicing),
}

/// Which renderer draws the frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// The CPU renderer, sampling as [`ViewState::sampling`] says.
    Cpu,
    /// wgpu texture slicing of the sampling's planes (view-aligned: a 3-D texture;
    /// axis-aligned: 2-D stacks). What the slicer cannot draw, and any GPU failure, falls back
    /// to the CPU, and the frame says so ([`ViewState::gpu_slicing`]).
    Gpu,
    /// wgpu ray casting (lesson 10): the CPU reference's segments in a compute shader. What the
    /// ray caster cannot draw, and any GPU failure, falls back to the CPU, and the frame says
    /// so ([`ViewState::gpu_draw`]).
    GpuRaycast,
}

/// What the GPU draws a state with ([`ViewState::gpu_draw`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GpuDraw {
    /// The slicer, with these planes.
    Slices(Slicing),
    /// The ray caster.
    Rays,
}

/// Everything the panels edit: plain data, so tests can drive it.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewState {
    /// The `--volume` spec of the loaded volume.
    pub volume_spec: String,
    /// The transfer function's preset name, or "custom" once edited.
    pub tf_name: String,
    /// The transfer function.
    pub tf: TransferFunction,
    /// Sampling, classification, shading and traversal.
    pub settings: RenderSettings,
    /// Orbit azimuth in degrees (when no axis view).
    pub azimuth: f32,
    /// Orbit elevation in degrees.
    pub elevation: f32,
    /// An axis preset, or `None` for the orbit.
    pub axis: Option<AxisView>,
    /// Perspective (true) or orthographic projection.
    pub perspective: bool,
    /// Zoom factor ≥ 1 narrows the view.
    pub zoom: f32,
    /// CPU sampling and the slice count for plane sampling.
    pub sampling: Sampling,
    /// Slices for plane sampling.
    pub slices: u32,
    /// The CPU, or the GPU slicer for plane sampling.
    pub backend: Backend,
    /// Quantize the volume to this many bits before rendering (`--quantize`), or not.
    pub quantize: Option<u32>,
    /// LUT entries (`--lut`).
    pub lut_len: usize,
    /// Pre-integration table side (`--table`).
    pub table: usize,
    /// Rays per pixel (`--supersample`, `--image-scale`).
    pub rays: RaySampling,
    /// Draw with the fast path where it makes the same image (off: `--reference`).
    pub fast_path: bool,
    /// The 2-D transfer function that classifies in place of `tf` (`--tf2d`), or `None`.
    pub tf2d: Option<Tf2d>,
}

impl Default for ViewState {
    /// Marschner–Lobb 41³ with the CLI's defaults.
    fn default() -> ViewState {
        ViewState {
            volume_spec: "marschner-lobb:41".into(),
            tf_name: DEFAULT_PRESET.into(),
            tf: preset(DEFAULT_PRESET).expect("the default preset exists"),
            settings: RenderSettings::default(),
            azimuth: 30.0,
            elevation: 20.0,
            axis: None,
            perspective: true,
            zoom: 1.0,
            sampling: Sampling::Segments,
            slices: 128,
            backend: Backend::Cpu,
            quantize: None,
            lut_len: DEFAULT_LUT,
            table: preintegration::DEFAULT_SIDE,
            rays: RaySampling::PerPixel,
            fast_path: true,
            tf2d: None,
        }
    }
}

impl ViewState {
    /// Selects a transfer-function preset (what the classification panel does); unknown names
    /// change nothing.
    pub fn select_tf(&mut self, name: &str) {
        if let Some(tf) = preset(name) {
            self.tf_name = name.to_string();
            self.tf = tf;
        }
    }

    /// Sets a window/level transfer function (a window it cannot build changes nothing).
    pub fn set_window(&mut self, w: Window) {
        if let Ok(tf) = TransferFunction::window(w) {
            self.tf = tf;
            self.tf_name = "window".into();
        }
    }

    /// A right-drag by (`dx`, `dy`) image widths/heights on a window/level TF: right moves
    /// the level (the window's centre) up by dx, down narrows the window by a factor e^dy.
    /// Another TF first becomes the window/level TF of its full range.
    pub fn drag_window(&mut self, dx: f32, dy: f32) {
        let w = self.tf.window_of().unwrap_or(Window::FULL);
        let (c, wd) = (Window::CENTRES, Window::WIDTHS);
        self.set_window(Window {
            centre: (w.centre + dx).clamp(*c.start(), *c.end()),
            width: (w.width * (-dy).exp()).clamp(*wd.start(), *wd.end()),
        });
    }

    /// The camera for an image of `size`².
    pub fn camera(&self, field: &ScalarField, size: u32) -> Camera {
        let g = field.grid();
        let view = match self.axis {
            Some(a) => View::Axis(a),
            None => View::Orbit {
                azimuth: self.azimuth,
                elevation: self.elevation,
            },
        };
        let projection = if self.perspective {
            Projection::Perspective
        } else {
            Projection::Orthographic
        };
        Camera::fit(view, projection, g.box_max(), g.spacing(), size, size).zoomed(self.zoom)
    }

    /// Whether the GPU slicer draws this state: `None` on the CPU backend, the slicing when
    /// the GPU draws it, or why it falls back to the CPU.
    pub fn gpu_slicing(&self) -> Option<Result<Slicing, String>> {
        if self.backend != Backend::Gpu {
            return None;
        }
        if !cfg!(feature = "gpu") {
            return Some(Err("this build has no GPU support".into()));
        }
        let slicing = match self.sampling {
            Sampling::Planes(slicing) => slicing,
            Sampling::Segments => Slicing::ViewAligned,
        };
        Some(
            match (self.sampling, self.settings.slicer_limitation(slicing)) {
                (_, Some(limit)) => Err(format!("the GPU slicer {limit}")),
                (Sampling::Segments, None) => Err(
                    "the GPU slicer draws planes: choose view- or axis-aligned planes".into(),
                ),
                (Sampling::Planes(Slicing::AxisAligned), None)
                    if self.settings.classification == Classification::PreIntegrated =>
                {
                    Err("the GPU pre-integrates on view-aligned (3-D) slices only".into())
                }
                (Sampling::Planes(Slicing::AxisAligned), None)
                    if self.active_tf2d().is_some() =>
                {
                    Err("the GPU reads a 2-D TF on view-aligned (3-D) slices only".into())
                }
                (Sampling::Planes(_), None)
                    if self.active_tf2d().is_some()
                        && self.settings.classification == Classification::Pre =>
                {
                    Err("the GPU slicer reads a 2-D TF with post-classification only".into())
                }
                (Sampling::Planes(slicing), None) => Ok(slicing),
            },
        )
    }

    /// What draws this state on the GPU: `None` on the CPU backend, the slicer's planes or the
    /// ray caster when the GPU draws it, or why it falls back to the CPU.
    pub fn gpu_draw(&self) -> Option<Result<GpuDraw, String>> {
        match self.backend {
            Backend::Cpu => None,
            Backend::Gpu => self.gpu_slicing().map(|r| r.map(GpuDraw::Slices)),
            Backend::GpuRaycast => Some(if !cfg!(feature = "gpu") {
                Err("this build has no GPU support".into())
            } else if let Sampling::Planes(_) = self.sampling {
                Err("the GPU ray caster samples segments: choose segment sampling".into())
            } else if let Some(limit) = self.settings.raycaster_limitation() {
                Err(format!("the GPU ray caster does not draw {limit}"))
            } else {
                Ok(GpuDraw::Rays)
            }),
        }
    }

    /// The 2-D TF where it classifies: it is on, and the frame composites (or absorbs) with
    /// post- or pre-classification, as `--tf2d` requires; else the 1-D TF classifies.
    pub fn active_tf2d(&self) -> Option<&Tf2d> {
        let composites = matches!(self.settings.mode, Mode::Composite | Mode::Absorption);
        let tabled = self.settings.classification == Classification::PreIntegrated;
        self.tf2d.as_ref().filter(|_| composites && !tabled)
    }

    /// The `dvrlab render` arguments (after `render`) that reproduce the full frame of this
    /// state at `size`² pixels, every toggle included.
    ///
    /// Long because it is one flag per setting, in the order `dvrlab render --help` lists them.
    pub fn command_line(&self, out: &str, size: u32) -> Vec<String> {
        let s = &self.settings;
        let mut a: Vec<String> = vec![
            "--volume".into(),
            self.volume_spec.clone(),
            "--out".into(),
            out.into(),
        ];
        let mut push = |flag: &str, value: String| {
            a.push(flag.into());
            a.push(value);
        };
        if self.active_tf2d().is_some() {
            if let Some((path, _)) = self.tf_export(out) {
                push("--tf2d", path.display().to_string());
            }
        } else if s.mode == Mode::Composite || s.scalar_colour == ScalarColour::Tf {
            match self.tf_export(out) {
                Some((path, _)) => push("--tf", path.display().to_string()),
                None => push("--tf", self.tf_name.clone()),
            }
        }
        match self.axis {
            Some(axis) => push("--view", axis.name().into()),
            None => {
                push("--azimuth", format!("{}", self.azimuth));
                push("--elevation", format!("{}", self.elevation));
            }
        }
        push(
            "--projection",
            if self.perspective {
                "perspective"
            } else {
                "ortho"
            }
            .into(),
        );
        push("--size", format!("{size}x{size}"));
        if self.zoom != 1.0 {
            push("--zoom", format!("{}", self.zoom));
        }
        push("--step", format!("{}", s.step));
        push("--filter", s.filter.name().into());
        if let crate::reconstruction::Filter::Sinc { radius } = s.filter
            && radius != crate::reconstruction::DEFAULT_SINC_RADIUS
        {
            push("--sinc-radius", radius.to_string());
        }
        // Plane sampling has no segments: no rule, jitter or early termination.
        let planes = matches!(self.sampling, Sampling::Planes(_)) && s.mode == Mode::Composite;
        if !planes {
            push("--rule", s.rule.name().into());
        }
        push("--mode", s.mode.name().into());
        if let Mode::Threshold { iso } | Mode::ThresholdAccumulate { iso } = s.mode {
            push("--iso", format!("{iso}"));
        } else if s.order == Order::BackToFront {
            push("--order", "back-to-front".into());
        }
        let early =
            !planes && matches!(s.mode, Mode::Composite | Mode::ThresholdAccumulate { .. });
        if early
            && s.order == Order::FrontToBack
            && s.early_termination != crate::render::DEFAULT_EARLY_TERMINATION
        {
            push("--early-termination", format!("{}", s.early_termination));
        }
        if let Some(seed) = s.jitter.filter(|_| !s.mode.is_threshold() && !planes) {
            push("--jitter", format!("{seed}"));
        }
        if s.background != s.mode.default_background() {
            let b = s.background;
            push("--background", format!("{},{},{}", b.x, b.y, b.z));
        }
        let shaded = !s.mode.is_scalar();
        if let Some(sh) = s.shading.filter(|_| shaded) {
            let p = sh.phong;
            push("--shading", "phong".into());
            push("--ambient", format!("{}", p.i_a));
            push("--diffuse", format!("{}", p.k_d));
            push("--specular", format!("{}", p.k_s));
            push("--shininess", format!("{}", p.n));
            push(
                "--light",
                match sh.light {
                    Light::Headlight => "head".into(),
                    Light::Directional(d) => format!("{},{},{}", d.x, d.y, d.z),
                },
            );
            if !p.two_sided {
                a.push("--one-sided".into());
            }
            if !s.gradient_guard {
                a.push("--no-gradient-guard".into());
            } else if s.highlight_guarded {
                a.push("--highlight-guarded".into());
            }
            if s.shadows && s.mode == Mode::Composite {
                a.push("--shadows".into());
            }
        }
        if shaded {
            let mut push = |flag: &str, value: String| {
                a.push(flag.into());
                a.push(value);
            };
            push("--gradient", s.gradient.estimator.name().into());
            push("--gradient-step", format!("{}", s.gradient.h));
            if let Some(g) = s.gradient_opacity.filter(|_| s.mode != Mode::Absorption) {
                push("--gradient-opacity", format!("{g}"));
            }
        }
        if s.classification != Classification::Post {
            a.push("--classification".into());
            a.push(s.classification.name().into());
        }
        if s.classification == Classification::PreIntegrated
            && self.table != preintegration::DEFAULT_SIDE
        {
            a.push("--table".into());
            a.push(format!("{}", self.table));
        }
        if let Some(bits) = self.quantize {
            a.push("--quantize".into());
            a.push(format!("{bits}"));
        }
        if self.lut_len != DEFAULT_LUT {
            a.push("--lut".into());
            a.push(format!("{}", self.lut_len));
        }
        if s.buffer == Buffer::U8 && s.mode == Mode::Composite {
            a.push("--buffer".into());
            a.push("u8".into());
        }
        if !s.opacity_correction && s.mode == Mode::Composite {
            a.push("--no-opacity-correction".into());
        }
        if !self.fast_path {
            a.push("--reference".into());
        }
        if let Some(c) = s.clip.crop {
            a.push("--crop".into());
            a.push(format!(
                "{},{},{},{},{},{}",
                c.lo[0], c.hi[0], c.lo[1], c.hi[1], c.lo[2], c.hi[2]
            ));
        }
        if let Some(p) = s.clip.plane {
            a.push("--clip-plane".into());
            let n = p.normal;
            a.push(format!("{},{},{},{}", n.x, n.y, n.z, p.d));
            if s.clip.cap && s.mode == Mode::Composite {
                a.push("--cap".into());
            }
        }
        match self.rays {
            RaySampling::PerPixel | RaySampling::Supersample(0 | 1) => {}
            RaySampling::Supersample(k) => {
                a.push("--supersample".into());
                a.push(format!("{k}"));
            }
            RaySampling::Scale(f) => {
                a.push("--image-scale".into());
                a.push(format!("{f}"));
            }
        }
        if let Some(Ok(GpuDraw::Rays)) = self.gpu_draw() {
            a.push("--backend".into());
            a.push("gpu-raycast".into());
        } else if let Some(Ok(slicing)) = self.gpu_slicing() {
            a.push("--backend".into());
            a.push(
                if slicing == Slicing::ViewAligned {
                    "gpu-3d"
                } else {
                    "gpu-2d"
                }
                .into(),
            );
            a.push("--slices".into());
            a.push(format!("{}", self.slices));
        } else if let Sampling::Planes(slicing) = self.sampling
            && s.mode == Mode::Composite
        {
            a.push("--sampling".into());
            a.push(
                if slicing == Slicing::ViewAligned {
                    "view-planes"
                } else {
                    "axis-planes"
                }
                .into(),
            );
            a.push("--slices".into());
            a.push(format!("{}", self.slices));
        }
        a
    }

    /// Where the TF goes beside the exported image `out` and its file text: a 2-D TF always
    /// (`OUT.tf2d.json`), an edited 1-D one (`OUT.tf.json`); `None` while the TF is an
    /// unedited preset, which `--tf NAME` names.
    pub fn tf_export(&self, out: &str) -> Option<(PathBuf, String)> {
        if let Some(tf2d) = self.active_tf2d() {
            return Some((Path::new(out).with_extension("tf2d.json"), tf2d.to_json()));
        }
        if preset(&self.tf_name).is_some_and(|p| p == self.tf) {
            return None;
        }
        let path = Path::new(out).with_extension("tf.json");
        Some((path, self.tf.to_json()))
    }

    /// Makes the settings agree with the CLI's rules: gradients use the render's filter, and
    /// pre-classification reconstructs trilinearly unless the filter is nearest.
    pub fn normalize(&mut self) {
        let s = &mut self.settings;
        if s.classification == Classification::Pre
            && !matches!(s.filter, Filter::Nearest | Filter::Trilinear)
        {
            s.filter = Filter::Trilinear;
        }
        s.gradient.filter = s.filter;
    }

    /// The volume this state renders: `field`, quantized if asked.
    pub fn volume<'f>(&self, field: &'f ScalarField) -> Cow<'f, ScalarField> {
        match self.quantize.and_then(|bits| field.quantized(bits)) {
            Some(q) => Cow::Owned(q),
            None => Cow::Borrowed(field),
        }
    }

    /// The classifier of a frame with `settings` (from [`ViewState::frame_settings`]): the
    /// LUT, and for pre-integrated classification the table for the frame's segment length
    /// (the plane spacing for plane sampling, else the step, in units of Δ₀).
    pub fn classifier(&self, field: &ScalarField, settings: &RenderSettings) -> Classifier {
        let lut = self.tf.lut(self.lut_len.clamp(2, 1 << 20));
        if settings.classification != Classification::PreIntegrated {
            return Classifier::new(lut);
        }
        let d = settings
            .planes
            .map_or(settings.step, |p| p.spacing / field.grid().delta0());
        let side = self.table.clamp(2, preintegration::MAX_SIDE);
        Classifier::preintegrated(lut.clone(), side, d).unwrap_or_else(|| Classifier::new(lut))
    }

    /// Renders the full-quality frame of this state at `size`² on the CPU (plane sampling
    /// included; a GPU backend's planes are drawn by the CPU's plane sampling), as
    /// `dvrlab render` does with [`ViewState::command_line`]'s flags on the CPU: by the fast
    /// path where it applies, as the CLI does.
    pub fn render_cpu(&self, field: &ScalarField, size: u32) -> (Image, RenderStats) {
        let field = self.volume(field);
        let camera = self.camera(&field, size);
        let settings = self.frame_settings(&field, &camera, false);
        if let Some(tf2d) = self.active_tf2d() {
            let classifier = GradientClassifier::new(tf2d, &field, &settings.gradient);
            return render_sampled(&field, &classifier, &camera, &settings, self.rays, &|_| {});
        }
        let classifier = self.classifier(&field, &settings);
        if self.fast_path
            && self.rays == RaySampling::PerPixel
            && classifier.table.is_none()
            && crate::fast::supports(&settings)
        {
            let blocks = crate::fast::Blocks::new(&field);
            if let Some(out) =
                crate::fast::render(&field, &classifier.lut, &blocks, &camera, &settings)
            {
                return out;
            }
        }
        render_sampled(&field, &classifier, &camera, &settings, self.rays, &|_| {})
    }

    /// Renders the full-quality frame at `size`² on `gpu` with the slicer or the ray caster
    /// (the state must be one [`ViewState::gpu_draw`] accepts), as `dvrlab render --backend
    /// gpu-*` does.
    #[cfg(feature = "gpu")]
    pub fn render_gpu(
        &self,
        gpu: &crate::gpu::Gpu,
        field: &ScalarField,
        size: u32,
    ) -> Result<Image, crate::gpu::GpuError> {
        use crate::gpu::{GpuError, SliceRenderer, SliceSettings};
        let draw = match self.gpu_draw() {
            Some(Ok(draw)) => draw,
            Some(Err(why)) => return Err(GpuError::Unsupported(why)),
            None => return Err(GpuError::Unsupported("the CPU backend".into())),
        };
        let field = self.volume(field);
        let camera = self.camera(&field, size);
        let settings = self.frame_settings(&field, &camera, false);
        let classifier = self.classifier(&field, &settings);
        let slicing = match draw {
            GpuDraw::Slices(slicing) => slicing,
            GpuDraw::Rays => {
                let mut caster =
                    crate::gpu::raycast::RayCaster::new(gpu, &field, &classifier.lut)?;
                if let Some(table) = &classifier.table {
                    caster.set_table(table)?;
                }
                if let Some(tf2d) = self.active_tf2d() {
                    caster.set_tf2d(&GradientClassifier::new(
                        tf2d,
                        &field,
                        &settings.gradient,
                    ))?;
                }
                let image = caster.render(&self.rays.ray_camera(&camera), &settings)?;
                return Ok(self.rays.resolve(&image, camera.width, camera.height));
            }
        };
        let tf2d = self
            .active_tf2d()
            .map(|tf2d| GradientClassifier::new(tf2d, &field, &settings.gradient));
        let renderer = match (&classifier.table, &tf2d) {
            (_, Some(tf2d)) => SliceRenderer::tf2d(gpu, &field, tf2d, &settings.gradient)?,
            (Some(table), None) => SliceRenderer::preintegrated(gpu, &field, table)?,
            (None, None) => {
                SliceRenderer::new(gpu, &field, &classifier.lut, settings.classification)?
            }
        };
        let s = SliceSettings::of(&settings, slicing, self.slices);
        let (image, _) = renderer.render(&self.rays.ray_camera(&camera), &s)?;
        Ok(self.rays.resolve(&image, camera.width, camera.height))
    }

    /// The settings of a frame: coarse frames take `COARSE_FACTOR` times the step.
    pub fn frame_settings(
        &self,
        field: &ScalarField,
        cam: &Camera,
        coarse: bool,
    ) -> RenderSettings {
        let mut s = self.settings;
        if coarse {
            s.step *= COARSE_FACTOR as f32;
        }
        if let Sampling::Planes(slicing) = self.sampling
            && s.mode == Mode::Composite
        {
            let g = field.grid();
            let slices = if coarse {
                (self.slices / COARSE_FACTOR).max(2)
            } else {
                self.slices
            };
            s.planes = Some(crate::render::slicer_planes(&s, slicing, cam, g, slices));
        }
        s
    }
}

/// What draws a view's frames in place of the crate's renderers — a lab's student stages, in
/// the viewer a lab's `cargo run --features viewer` opens. The viewer is handed one and asks
/// it for each frame; it knows nothing of what is behind it.
pub trait FrameSource: Send + Sync {
    /// The frame of `settings` over `field`, classified by `lut`, seen by `camera`, and a
    /// note naming what drew it (shown under the image).
    fn draw(
        &self,
        field: &ScalarField,
        lut: &crate::classification::Lut,
        camera: &Camera,
        settings: &RenderSettings,
    ) -> (Image, String);

    /// Sets up the view it opens on (by default, the view is left as it is).
    fn open(&self, _state: &mut ViewState) {}
}
