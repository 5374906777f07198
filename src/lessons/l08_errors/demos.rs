//! Lesson 8: sources of error made visible (the lecture's "understanding and avoiding sources
//! of error"; book chapter "Sources of error"). Each demo is a list of figures; each figure a
//! row of panels of one view — each panel a [`ViewState`], so a `dvrlab render` command
//! reproduces it — beside a converged reference, with the difference images and PSNRs. The
//! viewer's lesson 8 panel loads each demo's artifact and remedy into its A/B compare mode;
//! `dvrlab demo NAME --out DIR` writes the figures, the panels and their commands.

use crate::classification::{ControlPoint, TransferFunction, preset};
use crate::illumination::{Light, Phong};
use crate::io::{self, LoadOptions, VolumeSpec};
use crate::lesson::Unavailable;
use crate::plot;
use crate::preintegration::{Integration, PreIntegrated};
use crate::render::{Buffer, Classification, Image, RaySampling, Shading};
use crate::slicing::Slicing;
use crate::view::{Backend, Sampling, ViewState};
use crate::volume::ScalarField;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// The side of a demo panel in pixels when none is given.
pub const SIZE: u32 = 256;

/// The difference images show |panel − reference| times this.
pub const GAIN: f32 = 4.0;

/// The real volume of the demos: VTK's CT head, compiled in ([`crate::data::HEAD_BYTES`]
/// gives its source and licence), so the demos draw it from any folder.
pub const REAL_VOLUME: &str = crate::data::HEAD_SPEC;

/// The caption of figure `file` in [`super::FIGURES`] (every demo figure is listed there).
fn caption(file: &str) -> String {
    super::FIGURES
        .iter()
        .find(|f| f.file == file)
        .map(|f| f.caption.to_string())
        .unwrap_or_else(|| panic!("{file} is missing from the lesson's FIGURES"))
}

/// Every figure of every demo at `size`² per panel, in [`super::FIGURES`]' order (the lesson 8
/// figures); a figure whose input cannot be had is [`Unavailable`].
pub fn figure_images(size: u32) -> Vec<Result<image::RgbImage, Unavailable>> {
    let mut session = Session::new();
    let all: Vec<Figure> = DEMOS.iter().flat_map(|d| figures(d.name)).collect();
    super::FIGURES
        .iter()
        .map(|f| {
            let figure = all.iter().find(|g| g.file() == f.file).expect("listed");
            session.render(figure, size, None).map(|r| r.image)
        })
        .collect()
}

/// One demo of lesson 8.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Demo {
    /// `dvrlab demo NAME`.
    pub name: &'static str,
    /// Title.
    pub title: &'static str,
    /// What it shows and what the remedy is.
    pub about: &'static str,
    /// The viewer's A/B preset: indices of the artifact (A) and remedy (B) panels in the
    /// demo's first figure.
    pub ab: (usize, usize),
}

/// Every demo, in the lecture's order.
pub const DEMOS: [Demo; 6] = [
    Demo {
        name: "sampling",
        title: "Insufficient sampling along the ray",
        about: "the lecture's 1/20x, 1/10x and 1x sampling rates, 64 against 640 samples per ray, and a coarse step without opacity correction: too few samples alias, and uncorrected opacity changes the image with the step",
        ab: (1, 2),
    },
    Demo {
        name: "rays",
        title: "Insufficient number of rays",
        about: "half as many rays as pixels, one per pixel, and k x k supersampling (box-filtered): too few rays alias in the image plane",
        ab: (0, 3),
    },
    Demo {
        name: "classification",
        title: "Classification: a high-frequency transfer function",
        about: "a narrow opacity peak with 128 slices pre-classified, 128 and 284 post-classified, and 128 pre-integrated, on the CPU and the GPU 3-D slicer: the TF adds frequencies the grid's sampling rate cannot carry",
        ab: (1, 3),
    },
    Demo {
        name: "preintegration",
        title: "Pre-integrated classification",
        about: "the 2-D table over (s_front, s_back), by the full attenuation integral and by the fast approximation, its build time, and the render with a coarse and a fine table",
        ab: (0, 1),
    },
    Demo {
        name: "quantization",
        title: "Quantization",
        about: "the volume at 16, 8, 6 and 4 bits (shaded: gradients from quantized data), the TF's lookup table at a few lengths, an 8-bit compositing buffer with low opacities, and a high-dynamic-range field where 8 bits fail",
        ab: (2, 0),
    },
    Demo {
        name: "jitter",
        title: "Jitter: wood grain into noise",
        about: "a thin shell (a narrow peak on a distance field) at a coarse step bands into wood grain; jittering each ray's first sample turns the banding into noise, and supersampling averages the noise",
        ab: (0, 1),
    },
];

/// The demo named `name`.
pub fn demo(name: &str) -> Option<&'static Demo> {
    DEMOS.iter().find(|d| d.name == name)
}

/// A panel: a label and the view it renders.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// The label above it (ASCII: the figure font has basic Latin only).
    pub label: String,
    /// What it renders.
    pub state: ViewState,
}

/// A figure of a demo.
#[derive(Clone, Debug, PartialEq)]
pub enum Figure {
    /// Panels of one view beside a converged reference, with difference images and PSNRs.
    Panels {
        /// File name (PNG) in the output folder.
        file: String,
        /// Title line.
        title: String,
        /// The panels.
        panels: Vec<Panel>,
        /// The converged reference.
        reference: Box<Panel>,
    },
    /// Pictures of pre-integration tables with their build times.
    Tables {
        /// File name (PNG) in the output folder.
        file: String,
    },
}

impl Figure {
    /// The file name.
    pub fn file(&self) -> &str {
        match self {
            Figure::Panels { file, .. } | Figure::Tables { file } => file,
        }
    }
}

fn panel(label: &str, state: ViewState) -> Panel {
    Panel {
        label: label.into(),
        state,
    }
}

/// Marschner–Lobb 41³ from the default view with the TF preset `tf`.
fn ml(tf: &str) -> ViewState {
    with_tf(ViewState::default(), tf)
}

/// The demos' real volume (CT head) with the TF preset `tf`.
fn head(tf: &str) -> ViewState {
    with_tf(
        ViewState {
            volume_spec: REAL_VOLUME.into(),
            ..ViewState::default()
        },
        tf,
    )
}

fn with_tf(state: ViewState, tf: &str) -> ViewState {
    ViewState {
        tf_name: tf.into(),
        tf: preset(tf).expect("a preset"),
        ..state
    }
}

/// `state` with `f` applied to its settings.
fn set(state: &ViewState, f: impl FnOnce(&mut ViewState)) -> ViewState {
    let mut s = state.clone();
    f(&mut s);
    s
}

fn step(state: &ViewState, step: f32) -> ViewState {
    set(state, |s| s.settings.step = step)
}

/// View-aligned planes, `n` of them, classified as `c`, on the CPU or the GPU.
fn slices(state: &ViewState, n: u32, c: Classification, backend: Backend) -> ViewState {
    set(state, |s| {
        s.sampling = Sampling::Planes(Slicing::ViewAligned);
        s.slices = n;
        s.settings.classification = c;
        s.backend = backend;
    })
}

/// A custom TF (written beside each panel as OUT.tf.json by its command).
fn custom_tf(state: &ViewState, points: &[(f32, [f32; 4])]) -> ViewState {
    let tf = TransferFunction::new(
        points
            .iter()
            .map(|&(s, rgba)| ControlPoint { s, rgba })
            .collect(),
    )
    .expect("valid points");
    set(state, |s| {
        s.tf = tf;
        s.tf_name = "custom".into();
    })
}

/// The figures of demo `name` (empty for an unknown name). Figures on the GPU are included
/// whether or not an adapter opens; [`Session::render`] says when one cannot be drawn.
///
/// Long because it is the demos' list, one figure per entry.
pub fn figures(name: &str) -> Vec<Figure> {
    let figure = |file: &str, panels: Vec<Panel>, reference: Panel| Figure::Panels {
        file: file.into(),
        title: caption(file),
        panels,
        reference: Box::new(reference),
    };
    match name {
        "sampling" => {
            // The 1x rate is two samples per voxel (step 0.5); the box diagonal of
            // Marschner-Lobb 41^3 is 40*sqrt(3) voxels, so 64 and 640 samples per ray along it
            // are steps of 1.08 and 0.108.
            let diagonal = 40.0 * 3f32.sqrt();
            let base = ml("spectrum");
            let no_correction =
                set(&step(&base, 5.0), |s| s.settings.opacity_correction = false);
            let head_base = head("ct");
            vec![
                figure(
                    "sampling-ml.png",
                    vec![
                        panel("1/20x (step 10)", step(&base, 10.0)),
                        panel("1/10x (step 5)", step(&base, 5.0)),
                        panel("1x (step 0.5)", step(&base, 0.5)),
                        panel("64 samples/ray", step(&base, diagonal / 64.0)),
                        panel("640 samples/ray", step(&base, diagonal / 640.0)),
                        panel("1/10x, no opacity corr.", no_correction),
                    ],
                    panel("reference (step 0.05)", step(&base, 0.05)),
                ),
                figure(
                    "sampling-head.png",
                    vec![
                        panel("1/20x (step 10)", step(&head_base, 10.0)),
                        panel("1/10x (step 5)", step(&head_base, 5.0)),
                        panel("1x (step 0.5)", step(&head_base, 0.5)),
                        panel(
                            "1/10x, no opacity corr.",
                            set(&step(&head_base, 5.0), |s| {
                                s.settings.opacity_correction = false
                            }),
                        ),
                    ],
                    panel("reference (step 0.05)", step(&head_base, 0.05)),
                ),
            ]
        }
        "rays" => {
            let base = set(&ml("spectrum"), |s| s.zoom = 1.5);
            let rays = |r| set(&base, |s| s.rays = r);
            vec![figure(
                "rays-ml.png",
                vec![
                    panel("1/2x rays", rays(RaySampling::Scale(0.5))),
                    panel("1 ray per pixel", base.clone()),
                    panel("2x2 supersampled", rays(RaySampling::Supersample(2))),
                    panel("3x3 supersampled", rays(RaySampling::Supersample(3))),
                ],
                panel("reference (5x5)", rays(RaySampling::Supersample(5))),
            )]
        }
        "classification" => {
            let rows = |base: &ViewState, backend: Backend| {
                vec![
                    panel(
                        "128 slices, pre",
                        slices(base, 128, Classification::Pre, backend),
                    ),
                    panel(
                        "128 slices, post",
                        slices(base, 128, Classification::Post, backend),
                    ),
                    panel(
                        "284 slices, post",
                        slices(base, 284, Classification::Post, backend),
                    ),
                    panel(
                        "128, pre-integrated",
                        slices(base, 128, Classification::PreIntegrated, backend),
                    ),
                ]
            };
            let reference = |base: &ViewState| {
                panel(
                    "reference (1024, post)",
                    slices(base, 1024, Classification::Post, Backend::Cpu),
                )
            };
            let (m, h) = (ml("peak"), head("peak"));
            vec![
                figure(
                    "classification-ml.png",
                    rows(&m, Backend::Cpu),
                    reference(&m),
                ),
                figure(
                    "classification-head.png",
                    rows(&h, Backend::Cpu),
                    reference(&h),
                ),
                figure(
                    "classification-gpu.png",
                    rows(&m, Backend::Gpu),
                    reference(&m),
                ),
            ]
        }
        "preintegration" => {
            let base = slices(
                &ml("peak"),
                128,
                Classification::PreIntegrated,
                Backend::Cpu,
            );
            vec![
                figure(
                    "preintegration-render.png",
                    vec![
                        panel("table 16^2", set(&base, |s| s.table = 16)),
                        panel("table 256^2", base.clone()),
                    ],
                    panel(
                        "reference (1024, post)",
                        slices(&ml("peak"), 1024, Classification::Post, Backend::Cpu),
                    ),
                ),
                Figure::Tables {
                    file: "preintegration-tables.png".into(),
                },
            ]
        }
        "quantization" => {
            // A smooth field with small gradients (the distance from the centre, shaded): a
            // few quantization levels per voxel, so the normals of quantized data terrace.
            let shaded = set(&ml("ramp"), |s| {
                s.volume_spec = "sphere:64".into();
                s.zoom = 1.5;
                s.settings.shading = Some(Shading {
                    phong: Phong::default(),
                    light: Light::Headlight,
                });
            });
            let bits = |b| set(&shaded, |s| s.quantize = Some(b));
            let peak = step(&ml("peak"), 0.1);
            let lut = |n| set(&peak, |s| s.lut_len = n);
            // Low opacities (at most 0.02 per voxel): each 8-bit blend rounds away much of
            // what one sample adds.
            let faint = step(
                &custom_tf(
                    &ml("spectrum"),
                    &[
                        (0.0, [0.0, 0.0, 1.0, 0.0]),
                        (0.5, [0.0, 1.0, 0.3, 0.01]),
                        (1.0, [1.0, 0.3, 0.0, 0.02]),
                    ],
                ),
                0.25,
            );
            let buffer = |st: f32| {
                set(&faint, |s| {
                    s.settings.buffer = Buffer::U8;
                    s.settings.step = st;
                })
            };
            // The HDR field: structure over four decades; the TF spends its opacity below
            // s = 0.02 (two of the four decades lie under 1/255).
            let hdr = custom_tf(
                &set(&ml("spectrum"), |s| s.volume_spec = "hdr:41".into()),
                &[
                    (0.0, [0.0, 0.0, 0.0, 0.0]),
                    (0.0005, [0.1, 0.2, 1.0, 0.03]),
                    (0.003, [0.1, 1.0, 0.4, 0.08]),
                    (0.02, [1.0, 0.8, 0.1, 0.2]),
                    (1.0, [1.0, 0.1, 0.1, 0.4]),
                ],
            );
            let hdr_bits = |b| set(&hdr, |s| s.quantize = Some(b));
            vec![
                figure(
                    "quantization-volume.png",
                    vec![
                        panel("16 bits", bits(16)),
                        panel("8 bits", bits(8)),
                        panel("6 bits", bits(6)),
                        panel("4 bits", bits(4)),
                    ],
                    panel("reference (float)", shaded.clone()),
                ),
                figure(
                    "quantization-lut.png",
                    vec![
                        panel("LUT 16", lut(16)),
                        panel("LUT 64", lut(64)),
                        panel("LUT 256", lut(256)),
                    ],
                    panel("reference (LUT 4096)", lut(4096)),
                ),
                figure(
                    "quantization-buffer.png",
                    vec![
                        panel("u8 buffer, step 0.25", buffer(0.25)),
                        panel("u8 buffer, step 0.1", buffer(0.1)),
                        panel("f32 buffer, step 0.1", step(&faint, 0.1)),
                    ],
                    panel("reference (f32, step 0.25)", faint.clone()),
                ),
                figure(
                    "quantization-hdr.png",
                    vec![panel("16 bits", hdr_bits(16)), panel("8 bits", hdr_bits(8))],
                    panel("reference (float)", hdr.clone()),
                ),
            ]
        }
        "jitter" => {
            // A thin spherical shell (the peak TF on the distance field): at step 2 the
            // samples' depths line up across pixels into rings.
            let sphere = set(&ml("peak"), |s| {
                s.volume_spec = "sphere:64".into();
                s.zoom = 1.6;
            });
            let coarse = step(&sphere, 2.0);
            let jittered = set(&coarse, |s| s.settings.jitter = Some(1));
            vec![figure(
                "jitter-sphere.png",
                vec![
                    panel("step 2", coarse.clone()),
                    panel("step 2, jittered", jittered.clone()),
                    panel(
                        "jittered, 3x3 supersampled",
                        set(&jittered, |s| s.rays = RaySampling::Supersample(3)),
                    ),
                ],
                panel("reference (step 0.1)", step(&coarse, 0.1)),
            )]
        }
        _ => Vec::new(),
    }
}

/// A wrong image of the troubleshooting gallery (book appendix): the bug that makes it and
/// the view with the bug, beside the same view fixed.
#[derive(Clone, Debug, PartialEq)]
pub struct Symptom {
    /// File name (PNG).
    pub file: &'static str,
    /// The bug, as the image's name.
    pub bug: &'static str,
    /// The view with the bug.
    pub broken: ViewState,
    /// The same view fixed.
    pub fixed: ViewState,
}

/// The troubleshooting gallery: each wrong image named after the bug that makes it.
pub fn troubleshooting() -> Vec<Symptom> {
    let spectrum = ml("spectrum");
    let shaded = set(&with_tf(ViewState::default(), "ramp"), |s| {
        s.volume_spec = "sphere:64".into();
        s.zoom = 1.5;
        s.quantize = Some(8);
        s.settings.shading = Some(Shading {
            phong: Phong::default(),
            light: Light::Headlight,
        });
    });
    let peak_sphere = set(&ml("peak"), |s| {
        s.volume_spec = "sphere:64".into();
        s.zoom = 1.6;
    });
    vec![
        Symptom {
            file: "no-opacity-correction.png",
            bug: "opacity not corrected for the step",
            broken: set(&step(&spectrum, 4.0), |s| {
                s.settings.opacity_correction = false
            }),
            fixed: step(&spectrum, 4.0),
        },
        Symptom {
            file: "no-zero-gradient-guard.png",
            bug: "no zero-gradient guard (0/0 normals)",
            broken: set(&shaded, |s| s.settings.gradient_guard = false),
            fixed: shaded.clone(),
        },
        Symptom {
            file: "wood-grain.png",
            bug: "step too coarse for a thin feature",
            broken: step(&peak_sphere, 2.0),
            fixed: step(&peak_sphere, 0.25),
        },
        Symptom {
            file: "short-lut.png",
            bug: "lookup table too short for the TF",
            broken: set(&step(&ml("peak"), 0.25), |s| s.lut_len = 16),
            fixed: step(&ml("peak"), 0.25),
        },
        Symptom {
            file: "pre-classified-peak.png",
            bug: "pre-classification of a narrow peak",
            broken: slices(&ml("peak"), 128, Classification::Pre, Backend::Cpu),
            fixed: slices(
                &ml("peak"),
                128,
                Classification::PreIntegrated,
                Backend::Cpu,
            ),
        },
        Symptom {
            file: "nearest-filter.png",
            bug: "nearest-neighbour reconstruction",
            broken: set(&spectrum, |s| {
                s.settings.filter = crate::reconstruction::Filter::Nearest
            }),
            fixed: spectrum.clone(),
        },
        Symptom {
            file: "too-few-rays.png",
            bug: "fewer rays than pixels",
            broken: set(&spectrum, |s| s.rays = RaySampling::Scale(0.25)),
            fixed: spectrum.clone(),
        },
    ]
}

/// Each symptom's figure at `size`² per panel: the broken view beside the fixed one,
/// labelled, with the PSNR of the broken one against the fixed one.
pub fn troubleshooting_images(size: u32) -> Vec<(&'static str, image::RgbImage)> {
    let mut session = Session::new();
    troubleshooting()
        .into_iter()
        .map(|t| {
            let draw = |session: &mut Session, state: &ViewState| {
                session
                    .draw(state, size)
                    .map(|(img, _)| img)
                    .unwrap_or_else(|e| panic!("{}: {e}", t.file))
            };
            let (broken, fixed) = (draw(&mut session, &t.broken), draw(&mut session, &t.fixed));
            let psnr = broken.psnr(&fixed).expect("same size");
            let image = plot::stack(&[
                plot::title(t.bug),
                plot::panels(&[
                    (format!("the bug ({psnr:.1} dB)"), broken.to_rgb8()),
                    ("fixed".into(), fixed.to_rgb8()),
                ]),
            ]);
            (t.file, image)
        })
        .collect()
}

/// A rendered panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Shown {
    /// Its label.
    pub label: String,
    /// The image (linear RGB).
    pub image: Image,
    /// PSNR against the figure's reference, dB (infinite for the reference itself).
    pub psnr: f64,
    /// The `dvrlab render` command that reproduces it (its `--out` is where it was written).
    pub command: String,
    /// Which renderer drew it.
    pub renderer: String,
}

/// A rendered figure.
#[derive(Clone, Debug, PartialEq)]
pub struct Rendered {
    /// File name.
    pub file: String,
    /// Title.
    pub title: String,
    /// The reference, then the panels that could be drawn.
    pub panels: Vec<Shown>,
    /// What was skipped and why, and other remarks (build times).
    pub notes: Vec<String>,
    /// The composed figure.
    pub image: image::RgbImage,
}

impl Rendered {
    /// The panel labelled `label`.
    pub fn panel(&self, label: &str) -> Option<&Shown> {
        self.panels.iter().find(|p| p.label == label)
    }
}

/// Renders figures, loading each volume once and each distinct reference once.
#[derive(Default)]
pub struct Session {
    fields: HashMap<String, Result<Arc<ScalarField>, String>>,
    references: HashMap<(String, u32), Image>,
}

impl Session {
    /// A session with nothing loaded yet.
    pub fn new() -> Session {
        Session::default()
    }

    /// The normalised field of a `--volume` spec, loaded once.
    pub fn field(&mut self, spec: &str) -> Result<Arc<ScalarField>, String> {
        self.fields
            .entry(spec.to_string())
            .or_insert_with(|| {
                let parsed = VolumeSpec::parse(spec).map_err(|e| e.to_string())?;
                let (volume, _) =
                    io::load(&parsed, &LoadOptions::default()).map_err(|e| e.to_string())?;
                volume
                    .normalized(None)
                    .map(Arc::new)
                    .map_err(|e| e.to_string())
            })
            .clone()
    }

    /// Renders one view at `size`² (the GPU for GPU states, where an adapter opens).
    fn draw(&mut self, state: &ViewState, size: u32) -> Result<(Image, String), String> {
        let field = self.field(&state.volume_spec)?;
        match state.backend {
            Backend::Cpu => Ok((state.render_cpu(&field, size).0, "CPU".into())),
            Backend::Gpu | Backend::GpuRaycast => {
                #[cfg(feature = "gpu")]
                {
                    let gpu = crate::gpu::Gpu::shared_or_why().map_err(|e| e.to_string())?;
                    let image = state
                        .render_gpu(gpu, &field, size)
                        .map_err(|e| e.to_string())?;
                    Ok((image, format!("GPU ({})", gpu.info)))
                }
                #[cfg(not(feature = "gpu"))]
                Err("this build has no GPU support".into())
            }
        }
    }

    /// Renders `figure` at `size`² per panel; panel PNGs (and the TF files their commands
    /// name) go under `panel_dir` when given, and the commands name those paths. A panel
    /// that cannot be drawn is left out with a note; a figure whose reference or every panel
    /// cannot be drawn is [`Unavailable`], and nothing of it is written.
    pub fn render(
        &mut self,
        figure: &Figure,
        size: u32,
        panel_dir: Option<&Path>,
    ) -> Result<Rendered, Unavailable> {
        let file = figure.file().to_string();
        let stem = file.trim_end_matches(".png").to_string();
        let (title, panels, reference) = match figure {
            Figure::Tables { .. } => return Ok(table_figure(file)),
            Figure::Panels {
                title,
                panels,
                reference,
                ..
            } => (title.clone(), panels, reference),
        };
        let out = |k: usize| match panel_dir {
            Some(dir) => dir.join(format!("{stem}-{k}.png")),
            None => PathBuf::from(format!("{stem}-{k}.png")),
        };
        let command = |state: &ViewState, path: &Path| {
            let out = path.display().to_string();
            format!("dvrlab render {}", state.command_line(&out, size).join(" "))
        };
        let unavailable = |reason: String| Unavailable {
            file: file.clone(),
            reason,
        };
        // The reference, once per session.
        let key = (command(&reference.state, Path::new("-")), size);
        let reference_image = match self.references.get(&key) {
            Some(img) => img.clone(),
            None => match self.draw(&reference.state, size) {
                Ok((img, _)) => {
                    self.references.insert(key, img.clone());
                    img
                }
                Err(e) => return Err(unavailable(format!("its reference: {e}"))),
            },
        };
        let mut shown = vec![Shown {
            label: reference.label.clone(),
            image: reference_image.clone(),
            psnr: f64::INFINITY,
            command: command(&reference.state, &out(0)),
            renderer: "CPU".into(),
        }];
        let mut notes = Vec::new();
        let mut reasons = Vec::new();
        for (k, p) in panels.iter().enumerate() {
            match self.draw(&p.state, size) {
                Ok((image, renderer)) => shown.push(Shown {
                    label: p.label.clone(),
                    psnr: image.psnr(&reference_image).expect("same size"),
                    image,
                    command: command(&p.state, &out(k + 1)),
                    renderer,
                }),
                Err(e) => {
                    notes.push(format!("{}: skipped ({e})", p.label));
                    if !reasons.contains(&e) {
                        reasons.push(e);
                    }
                }
            }
        }
        if shown.len() == 1 && !panels.is_empty() {
            return Err(unavailable(format!(
                "none of its panels could be drawn: {}",
                reasons.join("; ")
            )));
        }
        if panel_dir.is_some() {
            let states =
                std::iter::once(&reference.state).chain(panels.iter().map(|p| &p.state));
            for (k, state) in states.enumerate() {
                let path = out(k).display().to_string();
                if let Some((tf_path, text)) = state.tf_export(&path)
                    && let Err(e) = std::fs::write(&tf_path, text)
                {
                    notes.push(format!("cannot write {}: {e}", tf_path.display()));
                }
            }
            for (k, s) in shown.iter().enumerate() {
                if let Err(e) = s.image.save_png(&out(k)) {
                    notes.push(format!("cannot write {}: {e}", out(k).display()));
                }
            }
        }
        let image = compose(&title, &shown);
        Ok(Rendered {
            file,
            title,
            panels: shown,
            notes,
            image,
        })
    }
}

/// The figure: the title, the panels with their PSNRs, and below each panel its difference
/// from the reference (the reference's slot shows the table of labels' renderers).
fn compose(title: &str, shown: &[Shown]) -> image::RgbImage {
    let row: Vec<(String, image::RgbImage)> = shown
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let label = if k == 0 {
                s.label.clone()
            } else {
                format!("{} {:.1} dB", s.label, s.psnr)
            };
            (label, s.image.to_rgb8())
        })
        .collect();
    let diffs: Vec<(String, image::RgbImage)> = shown
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let label = if k == 0 {
                format!("|panel - reference| x{GAIN}")
            } else {
                String::new()
            };
            let d = s
                .image
                .difference(&shown[0].image, GAIN)
                .expect("same size");
            (label, d.to_rgb8())
        })
        .collect();
    plot::stack(&[plot::title(title), plot::panels(&row), plot::panels(&diffs)])
}

/// The pre-integration tables of the peak and spectrum TFs by both integrations (s_front to
/// the right, s_back up), their difference, and how long each took.
fn table_figure(file: String) -> Rendered {
    let side = 256;
    let mut notes = Vec::new();
    let mut items = Vec::new();
    for tf_name in ["peak", "spectrum"] {
        let lut = preset(tf_name).expect("a preset").lut(1024);
        let mut tables = Vec::new();
        for method in Integration::ALL {
            let start = Instant::now();
            let t = PreIntegrated::new(&lut, side, 1.0, method).expect("valid size");
            let ms = start.elapsed().as_secs_f64() * 1e3;
            notes.push(format!(
                "{tf_name}: {side}^2 table, {}: built in {ms:.1} ms",
                method.name()
            ));
            items.push((format!("{tf_name}, {}", method.name()), t.picture(200)));
            tables.push(t);
        }
        // |full - approximation| x GAIN, as a picture.
        let mut diff = image::RgbImage::new(200, 200);
        for (x, y, p) in diff.enumerate_pixels_mut() {
            let (f, b) = ((x as f32 + 0.5) / 200.0, 1.0 - (y as f32 + 0.5) / 200.0);
            let d = (tables[0].lookup(f, b) - tables[1].lookup(f, b)).abs() * GAIN;
            let q = |v: f32| (255.0 * v.clamp(0.0, 1.0)).round() as u8;
            *p = image::Rgb([q(d.x), q(d.y), q(d.z)]);
        }
        items.push((format!("{tf_name}, |difference| x{GAIN}"), diff));
    }
    let image = plot::stack(&[
        plot::title("Pre-integration tables: s_front to the right, s_back up (segment d = 1)"),
        plot::panels(&items[..3]),
        plot::panels(&items[3..]),
    ]);
    Rendered {
        file,
        title: "Pre-integration tables".into(),
        panels: Vec::new(),
        notes,
        image,
    }
}

/// What [`run`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// The figures' paths.
    pub figures: Vec<PathBuf>,
    /// The figures not written, with why.
    pub skipped: Vec<Unavailable>,
    /// The text of the `NAME.txt` files, concatenated: every panel's PSNR and command.
    pub text: String,
}

/// Runs demo `name` (or every demo for "all") at `size`² per panel: writes each figure as
/// `dir/FILE`, its panels under `dir/NAME/` and `dir/NAME.txt` with every panel's PSNR and
/// command. A figure that cannot be drawn is not written (a stale file of that name is
/// removed) and is listed in [`Report::skipped`]. Unknown names list the demos in the error.
pub fn run(name: &str, dir: &Path, size: u32) -> anyhow::Result<Report> {
    let names: Vec<&str> = match name {
        "all" => DEMOS.iter().map(|d| d.name).collect(),
        n if demo(n).is_some() => vec![n],
        n => {
            let names: Vec<&str> = DEMOS.iter().map(|d| d.name).collect();
            anyhow::bail!("unknown demo {n:?}; demos: {}, all", names.join(", "))
        }
    };
    std::fs::create_dir_all(dir)?;
    let mut session = Session::new();
    let mut written = Vec::new();
    let mut skipped = Vec::new();
    let mut all_text = String::new();
    for name in names {
        let d = demo(name).expect("listed");
        let panel_dir = dir.join(name);
        std::fs::create_dir_all(&panel_dir)?;
        let mut text = format!("{}: {}\n{}\n\n", d.name, d.title, d.about);
        for figure in figures(name) {
            let start = Instant::now();
            let path = dir.join(figure.file());
            let r = match session.render(&figure, size, Some(&panel_dir)) {
                Ok(r) => r,
                Err(unavailable) => {
                    if path.exists() {
                        std::fs::remove_file(&path)?;
                    }
                    text += &format!("{unavailable}\n\n");
                    skipped.push(unavailable);
                    continue;
                }
            };
            r.image.save_with_format(&path, image::ImageFormat::Png)?;
            text += &format!(
                "{} ({}, {:.1} s)\n",
                r.title,
                r.file,
                start.elapsed().as_secs_f64()
            );
            for p in &r.panels {
                text += &format!(
                    "  {}: PSNR {:.2} dB, {}\n    {}\n",
                    p.label, p.psnr, p.renderer, p.command
                );
            }
            for n in &r.notes {
                text += &format!("  {n}\n");
            }
            text += "\n";
            written.push(path);
        }
        std::fs::write(dir.join(format!("{name}.txt")), &text)?;
        all_text += &text;
    }
    Ok(Report {
        figures: written,
        skipped,
        text: all_text,
    })
}
