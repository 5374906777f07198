//! The lessons registry: every lesson once, in the lecture's order, with its stage, program,
//! figures and viewer toggles. The lesson programs, the figure writer, the tests (and later
//! the viewer's panel and the book) all read this list.

use crate::camera::View;
use crate::camera::{Camera, Projection};
use crate::classification::{self, DEFAULT_PRESET, PRESETS, TransferFunction, preset};
use crate::gradient::{Estimator, GradientSettings};
use crate::illumination::{Light, Phong};
use crate::integral::{self, ConvergenceStudy, PiecewiseConstant, Rule};
use crate::plot::{self, PALETTE, Series};
pub use crate::plot::{Figure, Unavailable};
use crate::reconstruction::Filter;
use crate::render::{Classification, ScalarColour, Shading};
use crate::render::{RenderSettings, render};
use crate::slicing::{SlicePlanes, Slicing};
use crate::synthetic;
use crate::traversal::Mode;
use crate::volume::ScalarField;
use glam::Vec3;
use std::path::{Path, PathBuf};

/// The pipeline stage a lesson teaches.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stage {
    /// The volume rendering integral and its Riemann sum (`integral`, `compositing`).
    Integral,
    /// Transfer functions (`classification`).
    Classification,
    /// Filters between grid nodes (`reconstruction`).
    Reconstruction,
    /// Gradients and normals with the zero-gradient guard (`gradient`).
    Normals,
    /// Phong shading (`illumination`).
    Illumination,
    /// Traversal modes and compositing order (`traversal`, `compositing`).
    Traversal,
    /// GPU texture slicing (`slicing`, `gpu`).
    Hardware,
    /// Sources of error: sampling, rays, classification, quantization, jitter (`demos`,
    /// `preintegration`).
    Errors,
    /// The same images faster: empty-space skipping, a corrected lookup table, bricks and
    /// precomputed gradients (`fast`).
    Acceleration,
}

/// What [`write_figures`] wrote, and what it could not.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Written {
    /// The figures written, in the registry's order.
    pub paths: Vec<PathBuf>,
    /// The figures not written, with why.
    pub skipped: Vec<Unavailable>,
}

impl Written {
    /// The paths, or an error naming every figure not written: for a caller that asked for
    /// these figures (a lesson program, `dvrlab figures`), where a missing one is a failure.
    pub fn all(self) -> anyhow::Result<Vec<PathBuf>> {
        if self.skipped.is_empty() {
            return Ok(self.paths);
        }
        let lines: Vec<String> = self.skipped.iter().map(|u| u.to_string()).collect();
        anyhow::bail!(
            "{} of {} figures not written:\n  {}",
            self.skipped.len(),
            self.paths.len() + self.skipped.len(),
            lines.join("\n  ")
        )
    }
}

/// A viewer control of a lesson and the CLI flag that does the same.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Toggle {
    /// The label in the viewer's lesson panel.
    pub label: &'static str,
    /// The `dvrlab render` flag.
    pub flag: &'static str,
}

/// One lesson.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lesson {
    /// Lesson number, in the lecture's order.
    pub number: u32,
    /// Title.
    pub title: &'static str,
    /// The stage it teaches.
    pub stage: Stage,
    /// The `src/` modules holding the stage.
    pub modules: &'static [&'static str],
    /// The example program (`cargo run --release --example NAME`), at `lessons/NAME.rs`.
    pub program: &'static str,
    /// Figures the program writes.
    pub figures: &'static [Figure],
    /// Viewer toggles.
    pub toggles: &'static [Toggle],
}

/// Every lesson, in the lecture's order.
pub const LESSONS: &[Lesson] = &[
    Lesson {
        number: 1,
        title: "The volume rendering integral and its Riemann sum",
        stage: Stage::Integral,
        modules: &["integral", "compositing", "render"],
        program: "lesson01_integral",
        figures: &[
            Figure {
                file: "integral-convergence.png",
                caption: "error against n for every rule with each emission term on a smooth medium: only the midpoint with the segment form is second order",
            },
            Figure {
                file: "integral-piecewise.png",
                caption: "mean error against n over piecewise-constant media whose breaks fall everywhere in a segment: first order for every scheme",
            },
            Figure {
                file: "renderer-convergence.png",
                caption: "the renderer's own order: the largest pixel error of a ray-cast slab whose opacity grows along the view, against the step, for each rule",
            },
        ],
        toggles: &[
            Toggle {
                label: "Step size Δ/Δ₀",
                flag: "--step",
            },
            Toggle {
                label: "Sample rule",
                flag: "--rule",
            },
        ],
    },
    Lesson {
        number: 2,
        title: "Classification",
        stage: Stage::Classification,
        modules: &["classification"],
        program: "lesson02_classification",
        figures: &[
            Figure {
                file: "tf-spectrum.png",
                caption: "the default transfer function: colour bar and opacity",
            },
            Figure {
                file: "classification-presets.png",
                caption: "Marschner–Lobb under each preset",
            },
        ],
        toggles: &[
            Toggle {
                label: "Transfer function",
                flag: "--tf",
            },
            Toggle {
                label: "Window/level",
                flag: "--window",
            },
            Toggle {
                label: "CT window preset",
                flag: "--window-preset",
            },
        ],
    },
    Lesson {
        number: 3,
        title: "Reconstruction",
        stage: Stage::Reconstruction,
        modules: &["reconstruction", "synthetic"],
        program: "lesson03_reconstruction",
        figures: &[
            Figure {
                file: "reconstruction-slices.png",
                caption: "the mid-z slice of Marschner–Lobb 41³ upsampled 4× by each filter, beside the analytic function",
            },
            Figure {
                file: "reconstruction-renders.png",
                caption: "Marschner–Lobb 41³ rendered with each filter",
            },
        ],
        toggles: &[Toggle {
            label: "Filter",
            flag: "--filter",
        }],
    },
    Lesson {
        number: 4,
        title: "Normal estimation",
        stage: Stage::Normals,
        modules: &["gradient", "synthetic"],
        program: "lesson04_normals",
        figures: &[
            Figure {
                file: "normals-estimators.png",
                caption: "the s = 0.5 surface of Marschner–Lobb 41³ lit with normals from each estimator",
            },
            Figure {
                file: "normals-guard.png",
                caption: "a quantized sphere, shaded: the zero-gradient guard on, and off with the pixels it saves in magenta",
            },
        ],
        toggles: &[
            Toggle {
                label: "Gradient estimator",
                flag: "--gradient",
            },
            Toggle {
                label: "Gradient step h",
                flag: "--gradient-step",
            },
            Toggle {
                label: "Zero-gradient guard",
                flag: "--no-gradient-guard",
            },
            Toggle {
                label: "Highlight the pixels the guard saved",
                flag: "--highlight-guarded",
            },
        ],
    },
    Lesson {
        number: 5,
        title: "Phong illumination",
        stage: Stage::Illumination,
        modules: &["illumination"],
        program: "lesson05_illumination",
        figures: &[
            Figure {
                file: "phong-terms.png",
                caption: "unshaded, ambient, + diffuse, + specular on the s = 0.5 surface",
            },
            Figure {
                file: "phong-colour-shift.png",
                caption: "the same TF unshaded and lit: highlights whiten and shadows darken its hues",
            },
            Figure {
                file: "two-sided.png",
                caption: "two-sided lighting on the CT head, Phong with the CT preset: a light straight behind leaves the visible faces the ambient term alone; a headlight lights them two-sided, and one-sided it leaves them dark, since a bright object's gradient points into it, away from the eye",
            },
            Figure {
                file: "gradient-opacity.png",
                caption: "gradient-magnitude opacity on the CT head (CT preset, unshaded): off, then α scaled by min(1, ‖∇s‖·Δ₀/G) for G = 0.1 and 0.03: homogeneous tissue fades and its boundaries stay",
            },
        ],
        toggles: &[
            Toggle {
                label: "Shading",
                flag: "--shading",
            },
            Toggle {
                label: "Ambient I_a",
                flag: "--ambient",
            },
            Toggle {
                label: "Diffuse k_d",
                flag: "--diffuse",
            },
            Toggle {
                label: "Specular k_s",
                flag: "--specular",
            },
            Toggle {
                label: "Shininess n",
                flag: "--shininess",
            },
            Toggle {
                label: "Light",
                flag: "--light",
            },
            Toggle {
                label: "Gradient opacity",
                flag: "--gradient-opacity",
            },
        ],
    },
    Lesson {
        number: 6,
        title: "Compositing and ray traversal",
        stage: Stage::Traversal,
        modules: &["traversal", "compositing", "render", "clipping"],
        program: "lesson06_traversal",
        figures: &[
            Figure {
                file: "traversal-modes.png",
                caption: "Marschner–Lobb 41³ under each traversal mode",
            },
            Figure {
                file: "optical-models.png",
                caption: "Max's optical models on the CT head seen from the front, through one faint white ramp (α from 0 to 0.05 per Δ₀): absorption only (a radiograph, I₀ white), emission–absorption, and the additive line integral of s",
            },
            Figure {
                file: "jitter.png",
                caption: "a narrow opacity peak at a coarse step (2 Δ₀): wood-grain banding, the noise jitter trades it for, and a fine-step reference",
            },
            Figure {
                file: "clipping.png",
                caption: "cutting Marschner–Lobb 41³ open: a crop box, a clipping plane, the plane with its cap, and a window/level transfer function",
            },
        ],
        toggles: &[
            Toggle {
                label: "Traversal mode",
                flag: "--mode",
            },
            Toggle {
                label: "Isovalue",
                flag: "--iso",
            },
            Toggle {
                label: "Early termination A_max",
                flag: "--early-termination",
            },
            Toggle {
                label: "Jitter",
                flag: "--jitter",
            },
            Toggle {
                label: "Order",
                flag: "--order",
            },
            Toggle {
                label: "Crop box",
                flag: "--crop",
            },
            Toggle {
                label: "Clipping plane",
                flag: "--clip-plane",
            },
            Toggle {
                label: "Cap",
                flag: "--cap",
            },
        ],
    },
    Lesson {
        number: 7,
        title: "Hardware volume rendering by texture slicing",
        stage: Stage::Hardware,
        modules: &["slicing", "gpu"],
        program: "lesson07_hardware",
        figures: &[
            Figure {
                file: "slicing-backends.png",
                caption: "the CPU ray caster, GPU 3-D slicing and GPU 2-D slicing of the same view, with the 2-D stack popping as the view crosses the diagonal",
            },
            Figure {
                file: "slicing-classification.png",
                caption: "pre- against post-classification on the 3-D slicer, and the slice count",
            },
        ],
        toggles: &[
            Toggle {
                label: "Backend",
                flag: "--backend",
            },
            Toggle {
                label: "Slices",
                flag: "--slices",
            },
            Toggle {
                label: "Classification",
                flag: "--classification",
            },
            Toggle {
                label: "CPU sampling",
                flag: "--sampling",
            },
        ],
    },
    Lesson {
        number: 8,
        title: "Sources of error",
        stage: Stage::Errors,
        modules: &["demos", "preintegration"],
        program: "lesson08_errors",
        figures: crate::demos::FIGURES,
        toggles: &[
            Toggle {
                label: "Pre-integrated classification",
                flag: "--classification",
            },
            Toggle {
                label: "Pre-integration table",
                flag: "--table",
            },
            Toggle {
                label: "Volume bits",
                flag: "--quantize",
            },
            Toggle {
                label: "LUT length",
                flag: "--lut",
            },
            Toggle {
                label: "Compositing buffer",
                flag: "--buffer",
            },
            Toggle {
                label: "Opacity correction",
                flag: "--no-opacity-correction",
            },
            Toggle {
                label: "Supersampling",
                flag: "--supersample",
            },
            Toggle {
                label: "Rays per pixel below 1",
                flag: "--image-scale",
            },
        ],
    },
    Lesson {
        number: 9,
        title: "Acceleration",
        stage: Stage::Acceleration,
        modules: &["fast"],
        program: "lesson09_acceleration",
        figures: &[Figure {
            file: "acceleration.png",
            caption: "where the samples go: Marschner–Lobb 41³ through the narrow peak TF, and the samples each ray takes on the reference path and on the fast path (grey on one scale: white is the reference's most)",
        }],
        toggles: &[Toggle {
            label: "Fast path (off: the lessons' renderer)",
            flag: "--reference",
        }],
    },
];

/// The lesson with this number.
pub fn lesson(number: u32) -> Option<&'static Lesson> {
    LESSONS.iter().find(|l| l.number == number)
}

/// Renders Marschner–Lobb 41³ at `size`² from the default view with `settings`.
fn ml_render_with(
    tf: &TransferFunction,
    settings: &RenderSettings,
    size: u32,
) -> image::RgbImage {
    let field = synthetic::marschner_lobb_field(synthetic::ML_DEFAULT_N);
    field_render(&field, tf, settings, size)
}

fn field_render(
    field: &ScalarField,
    tf: &TransferFunction,
    settings: &RenderSettings,
    size: u32,
) -> image::RgbImage {
    let g = field.grid();
    let cam = Camera::default_view(g, size, size);
    render(field, &tf.lut(1024), &cam, settings, &|_| {})
        .0
        .to_rgb8()
}

/// VTK's CT head from its compiled-in copy (a unit test holds its bytes to data/'s file).
fn head_field() -> ScalarField {
    let spec = crate::io::VolumeSpec::Data(crate::data::HEAD.into());
    let (volume, _) = crate::io::load(&spec, &crate::io::LoadOptions::default())
        .expect("the compiled-in head loads");
    volume.normalized(None).expect("the head has a value range")
}

/// Renders Marschner–Lobb 41³ at `size`² from the default view.
fn ml_render(tf: &TransferFunction, filter: Filter, size: u32) -> image::RgbImage {
    ml_render_with(
        tf,
        &RenderSettings {
            filter,
            ..RenderSettings::default()
        },
        size,
    )
}

/// Lesson 9's figure: Marschner–Lobb 41³ through the narrow `peak` TF (most blocks
/// invisible), drawn by the fast path, beside the samples each ray takes on the reference
/// path and on the fast path, as grey levels on one scale (white: the reference's most),
/// with the totals.
fn acceleration_figure(size: u32) -> image::RgbImage {
    let field = synthetic::marschner_lobb_field(synthetic::ML_DEFAULT_N);
    let lut = preset("peak").expect("exists").lut(1024);
    let cam = Camera::default_view(field.grid(), size, size);
    let settings = RenderSettings::default();
    let blocks = crate::fast::Blocks::new(&field);
    let (image, _, fast) = crate::fast::render_counted(&field, &lut, &blocks, &cam, &settings)
        .expect("the default settings are the fast path's");
    let reference: Vec<u32> = (0..size)
        .flat_map(|y| (0..size).map(move |x| (x, y)))
        .map(|(x, y)| {
            crate::render::cast_ray(&field, &lut, &cam.ray(x, y), &settings, 1.0).samples
        })
        .collect();
    let top = reference.iter().copied().max().unwrap_or(1).max(1) as f32;
    let heat = |counts: &[u32]| {
        image::RgbImage::from_fn(size, size, |x, y| {
            let v = counts[(y * size + x) as usize] as f32 / top;
            image::Rgb([(v.min(1.0) * 255.0).round() as u8; 3])
        })
    };
    let total = |counts: &[u32]| counts.iter().map(|&c| c as u64).sum::<u64>();
    plot::panels(&[
        ("fast path".into(), image.to_rgb8()),
        (
            format!("reference: {}k samples", total(&reference) / 1000),
            heat(&reference),
        ),
        (
            format!("fast: {}k samples", total(&fast) / 1000),
            heat(&fast),
        ),
    ])
}

/// Settings for the shaded s = 0.5 surface of the lesson figures.
fn surface(phong: Phong, gradient: GradientSettings) -> RenderSettings {
    RenderSettings {
        mode: Mode::Threshold { iso: 0.5 },
        shading: Some(Shading {
            phong,
            light: Light::Headlight,
        }),
        scalar_colour: ScalarColour::Tf,
        gradient,
        ..RenderSettings::default()
    }
}

/// The renderer's convergence ([`renderer_convergence`]) as a log–log plot of error against
/// step, with each rule's measured slope.
fn renderer_plot() -> image::RgbImage {
    let study = renderer_convergence((0.05, 0.6), renderer_convergence_steps);
    let series: Vec<Series> = study
        .iter()
        .enumerate()
        .map(|(r, (rule, rows))| {
            let (first, last) = (rows[0], rows[rows.len() - 1]);
            let slope =
                (first.error / last.error).ln() / (first.step as f64 / last.step as f64).ln();
            let (cr, cg, cb) = PALETTE[r];
            Series {
                name: format!(
                    "{}: measured {slope:.2}, expected {}",
                    rule.name(),
                    rule.order(integral::Emission::Segment)
                ),
                color: plot::rgb(cr, cg, cb),
                points: rows.iter().map(|r| (r.step as f64, r.error)).collect(),
            }
        })
        .collect();
    plot::loglog(
        "Ray caster, slab with alpha rising along the view",
        "step (voxels)",
        "max pixel error",
        &series,
    )
}

fn study_plot(title: &str, study: &ConvergenceStudy) -> image::RgbImage {
    let series: Vec<Series> = study
        .schemes
        .iter()
        .enumerate()
        .map(|(r, &scheme)| {
            let (cr, cg, cb) = PALETTE[r];
            Series {
                name: format!(
                    "{}: measured {:.2}, expected {}",
                    ConvergenceStudy::label(scheme),
                    study.measured_orders()[r],
                    study.expected_order(scheme)
                ),
                color: plot::rgb(cr, cg, cb),
                points: study
                    .rows
                    .iter()
                    .map(|row| (row.n as f64, row.errors[r]))
                    .collect(),
            }
        })
        .collect();
    plot::loglog(title, "segments n", "|I_n - I(D)|", &series)
}

/// Lesson 1 through the renderer: the largest pixel error of [`render`] (f32 image, early
/// termination off) against the closed form, on an 8-voxel slab seen along z whose s rises
/// linearly with z through a white TF whose α rises linearly with s from `alpha.0` to
/// `alpha.1`, over a black background. Along a ray k(z) = −ln(1 − α(z)) per Δ₀ and q = k,
/// so I = 1 − e^(−τ) with τ = ∫k dz in closed form; the renderer's composite is
/// 1 − e^(−Σkᵢ·Δ), a Riemann sum of τ at the rule's samples. Returns, for each rule, its
/// [`StepError`] at the four `steps(rule)`, each half the last.
pub fn renderer_convergence(
    alpha: (f64, f64),
    steps: impl Fn(Rule) -> [f32; 4],
) -> Vec<(Rule, Vec<StepError>)> {
    let length = 8usize;
    let field = ScalarField::from_fn([3, 3, length + 1], Vec3::ONE, |_, _, k| {
        k as f32 / length as f32
    })
    .expect("a valid grid");
    let (a0, a1) = alpha;
    let tf = TransferFunction::new(vec![
        classification::ControlPoint {
            s: 0.0,
            rgba: [1.0, 1.0, 1.0, a0 as f32],
        },
        classification::ControlPoint {
            s: 1.0,
            rgba: [1.0, 1.0, 1.0, a1 as f32],
        },
    ])
    .expect("valid points")
    .lut(1024);
    // τ = L/(a1 − a0)·[F(α)] from a0 to a1, F(α) = (1 − α)·ln(1 − α) − (1 − α), F' = −ln(1 − α).
    let f = |a: f64| (1.0 - a) * (1.0 - a).ln() - (1.0 - a);
    let tau = length as f64 / (a1 - a0) * (f(a1) - f(a0));
    let exact = 1.0 - (-tau).exp();
    let cam =
        Camera::voxel_columns(crate::camera::AxisView::PosZ, [3, 3, length + 1], Vec3::ONE);
    Rule::ALL
        .into_iter()
        .map(|rule| {
            let rows = steps(rule)
                .into_iter()
                .map(|step| {
                    let settings = RenderSettings {
                        step,
                        rule,
                        early_termination: 1.0,
                        ..RenderSettings::default()
                    };
                    let img = render(&field, &tf, &cam, &settings, &|_| {}).0;
                    let error = img
                        .pixels
                        .iter()
                        .map(|p| (p.x as f64 - exact).abs())
                        .fold(0.0, f64::max);
                    StepError {
                        step,
                        error,
                        samples: (length as f32 / step).ceil() as u32,
                    }
                })
                .collect();
            (rule, rows)
        })
        .collect()
}

/// One render of [`renderer_convergence`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepError {
    /// The step, in Δ₀.
    pub step: f32,
    /// The largest pixel error against the closed form.
    pub error: f64,
    /// Samples along each ray.
    pub samples: u32,
}

/// The steps [`renderer_convergence`] takes per rule: the end-point rules' first-order error
/// is large, so they start finer (½ Δ₀) than the midpoint (4 Δ₀); each error stays at least
/// ten times the f32 rounding of the samples' sum and clear of the pre-asymptotic regime.
pub fn renderer_convergence_steps(rule: Rule) -> [f32; 4] {
    let first = if rule == Rule::Midpoint { 4.0 } else { 0.5 };
    [first, first / 2.0, first / 4.0, first / 8.0]
}

/// The piecewise-constant media lesson 1 averages over: three pieces (k 0.5, 3, 1; q 0.2,
/// 1, 0.4) over a ray of length 2, their two inner breaks near 0.23 and 1.3 each moved by
/// up to ±0.1, 512 times, by two independent low-discrepancy sequences (the golden ratio's
/// and √2's), so that each break falls everywhere within a segment independently of the
/// other: moved together, the two breaks' errors would cancel in a pattern that changes
/// with n.
pub fn lesson_piecewise_media() -> Vec<PiecewiseConstant> {
    let golden = 0.5 * (5f64.sqrt() - 1.0);
    let root2 = 2f64.sqrt();
    (0..512)
        .map(|j| {
            let shift = |step: f64| 0.2 * ((j as f64 * step).fract() - 0.5);
            PiecewiseConstant::new(
                vec![0.0, 0.7 / 3.0 + shift(golden), 1.3 + shift(root2), 2.0],
                vec![0.5, 3.0, 1.0],
                vec![0.2, 1.0, 0.4],
            )
            .expect("valid pieces")
        })
        .collect()
}

/// Lesson 1's convergence study on [`lesson_piecewise_media`], errors averaged over them.
pub fn piecewise_study(i0: f64) -> ConvergenceStudy {
    let media = lesson_piecewise_media();
    let refs: Vec<&dyn integral::Medium> =
        media.iter().map(|m| m as &dyn integral::Medium).collect();
    ConvergenceStudy::run_over(&refs, i0, 4, 11)
}

/// The figures of `lesson`, in the order of its registry entry; a figure whose input cannot
/// be had is [`Unavailable`].
pub fn figures(lesson: &Lesson) -> Vec<Result<image::RgbImage, Unavailable>> {
    // Every lesson's inputs but lesson 8's are built in, so its figures are always drawn.
    let drawn = match lesson.stage {
        Stage::Integral => vec![
            study_plot(
                "Smooth medium: k falls 2 -> 0.5, q = 0.8, I0 = 0.5",
                &ConvergenceStudy::run(&integral::lesson_medium(), 0.5, 4, 11),
            ),
            study_plot(
                "Piecewise-constant media, mean over 512, I0 = 0.5",
                &piecewise_study(0.5),
            ),
            renderer_plot(),
        ],
        Stage::Classification => {
            let default =
                classification::preset(classification::DEFAULT_PRESET).expect("exists");
            let renders = PRESETS
                .iter()
                .map(|p| {
                    let tf = classification::preset(p.name).expect("exists");
                    (p.name.to_string(), ml_render(&tf, Filter::Trilinear, 160))
                })
                .collect::<Vec<_>>();
            vec![
                plot::tf_picture(&default, "spectrum (default preset)"),
                plot::panels(&renders),
            ]
        }
        Stage::Reconstruction => {
            let n = synthetic::ML_DEFAULT_N;
            let field = synthetic::marschner_lobb_volume(n)
                .normalized(Some((0.0, 1.0)))
                .expect("valid");
            let up = 4u32;
            let side = (n as u32 - 1) * up + 1;
            let z = (n / 2) as f32;
            let slice = |f: &dyn Fn(Vec3) -> f32| {
                image::RgbImage::from_fn(side, side, |x, y| {
                    let p =
                        Vec3::new(x as f32 / up as f32, (side - 1 - y) as f32 / up as f32, z);
                    let v = (f(p).clamp(0.0, 1.0) * 255.0).round() as u8;
                    image::Rgb([v, v, v])
                })
            };
            let mut slices = vec![(
                "analytic".to_string(),
                slice(&|p| {
                    synthetic::marschner_lobb(synthetic::unit_cube_from_voxel(n, p)) as f32
                }),
            )];
            let mut renders = Vec::new();
            let tf = classification::preset(classification::DEFAULT_PRESET).expect("exists");
            for filter in Filter::ALL {
                slices.push((
                    filter.name().to_string(),
                    slice(&|p| filter.sample(&field, p)),
                ));
                renders.push((filter.name().to_string(), ml_render(&tf, filter, 160)));
            }
            vec![plot::panels(&slices), plot::panels(&renders)]
        }
        Stage::Normals => {
            let tf = preset("peak").expect("exists");
            let estimators = Estimator::ALL
                .iter()
                .map(|&estimator| {
                    let g = GradientSettings {
                        estimator,
                        ..GradientSettings::default()
                    };
                    (
                        estimator.name().to_string(),
                        ml_render_with(&tf, &surface(Phong::default(), g), 200),
                    )
                })
                .collect::<Vec<_>>();
            // A ball that saturates at s = 1 inside r < 3/8, quantized to 24 levels as 8-bit
            // data is: the saturated core is a plateau of exactly zero gradient.
            let n = 49;
            let quantized = ScalarField::from_fn([n, n, n], Vec3::ONE, |i, j, k| {
                let p =
                    synthetic::unit_cube_from_voxel(n, Vec3::new(i as f32, j as f32, k as f32));
                ((1.6 * (1.0 - p.length() as f32)).clamp(0.0, 1.0) * 24.0).floor() / 24.0
            })
            .expect("valid grid");
            let shaded = |guard: bool| RenderSettings {
                shading: Some(Shading {
                    phong: Phong::default(),
                    light: Light::Headlight,
                }),
                gradient_guard: guard,
                ..RenderSettings::default()
            };
            let spectrum = preset(DEFAULT_PRESET).expect("exists");
            let guard = vec![
                (
                    "guard on".to_string(),
                    field_render(&quantized, &spectrum, &shaded(true), 200),
                ),
                (
                    "guard off (magenta: no normal)".to_string(),
                    field_render(&quantized, &spectrum, &shaded(false), 200),
                ),
            ];
            vec![plot::panels(&estimators), plot::panels(&guard)]
        }
        Stage::Illumination => {
            let tf = preset("peak").expect("exists");
            let g = GradientSettings::default();
            let unshaded = RenderSettings {
                shading: None,
                ..surface(Phong::default(), g)
            };
            let ambient = Phong {
                i_p: 0.0,
                ..Phong::default()
            };
            let diffuse = Phong {
                k_s: 0.0,
                ..Phong::default()
            };
            let terms = vec![
                ("unshaded".to_string(), ml_render_with(&tf, &unshaded, 180)),
                (
                    "ambient".to_string(),
                    ml_render_with(&tf, &surface(ambient, g), 180),
                ),
                (
                    "+ diffuse".to_string(),
                    ml_render_with(&tf, &surface(diffuse, g), 180),
                ),
                (
                    "+ specular".to_string(),
                    ml_render_with(&tf, &surface(Phong::default(), g), 180),
                ),
            ];
            let spectrum = preset(DEFAULT_PRESET).expect("exists");
            let glossy = Phong {
                i_a: 0.1,
                i_p: 0.9,
                k_s: 0.8,
                n: 10.0,
                ..Phong::default()
            };
            let lit = RenderSettings {
                shading: Some(Shading {
                    phong: glossy,
                    light: Light::Directional(Vec3::new(1.0, -0.5, 1.0)),
                }),
                ..RenderSettings::default()
            };
            let shift = vec![
                (
                    "unshaded".to_string(),
                    ml_render_with(&spectrum, &RenderSettings::default(), 240),
                ),
                (
                    "Phong, side light".to_string(),
                    ml_render_with(&spectrum, &lit, 240),
                ),
            ];
            // The head's bone under a light from behind, a headlight, and a one-sided headlight.
            let head = head_field();
            let ct = preset("ct").expect("exists").lut(1024);
            let view = Camera::default_view(head.grid(), 200, 200);
            let lit_by = |light: Light, two_sided: bool| {
                let settings = RenderSettings {
                    shading: Some(Shading {
                        phong: Phong {
                            two_sided,
                            ..Phong::default()
                        },
                        light,
                    }),
                    ..RenderSettings::default()
                };
                render(&head, &ct, &view, &settings, &|_| {}).0.to_rgb8()
            };
            // A light straight behind the head, as the eye sees it: along the view direction.
            let sides = vec![
                (
                    "two-sided, light behind".to_string(),
                    lit_by(Light::Directional(view.forward), true),
                ),
                (
                    "two-sided, headlight".to_string(),
                    lit_by(Light::Headlight, true),
                ),
                (
                    "one-sided, headlight".to_string(),
                    lit_by(Light::Headlight, false),
                ),
            ];
            let faded = |g: Option<f32>| {
                let settings = RenderSettings {
                    gradient_opacity: g,
                    ..RenderSettings::default()
                };
                field_render(&head, &preset("ct").expect("exists"), &settings, 200)
            };
            let opacity = vec![
                ("no gradient opacity".to_string(), faded(None)),
                ("G = 0.1".to_string(), faded(Some(0.1))),
                ("G = 0.03".to_string(), faded(Some(0.03))),
            ];
            vec![
                plot::panels(&terms),
                plot::panels(&shift),
                plot::panels(&sides),
                plot::panels(&opacity),
            ]
        }
        Stage::Hardware => hardware_figures(),
        Stage::Errors => return crate::demos::figure_images(crate::demos::SIZE),
        Stage::Acceleration => vec![acceleration_figure(200)],
        Stage::Traversal => {
            let spectrum = preset(DEFAULT_PRESET).expect("exists");
            let modes = [
                Mode::Composite,
                Mode::Mip,
                Mode::Minip,
                Mode::Average,
                Mode::Additive,
                Mode::Threshold { iso: 0.5 },
            ];
            let panels = modes
                .iter()
                .map(|&mode| {
                    let settings = match mode {
                        Mode::Threshold { .. } => {
                            surface(Phong::default(), GradientSettings::default())
                        }
                        _ => RenderSettings {
                            mode,
                            ..RenderSettings::default()
                        },
                    };
                    let tf = if mode.is_threshold() {
                        preset("peak").expect("exists")
                    } else {
                        spectrum.clone()
                    };
                    (mode.name().to_string(), ml_render_with(&tf, &settings, 160))
                })
                .collect::<Vec<_>>();
            // Max's models side by side on the head, the same TF and step for all three.
            let head = head_field();
            let front = Camera::fit(
                View::Axis(crate::camera::AxisView::NegY),
                Projection::Orthographic,
                head.grid().box_max(),
                head.grid().spacing(),
                200,
                200,
            );
            // A faint ramp (α from 0 to 0.05 per Δ₀, white) lets light through the whole head.
            let faint = TransferFunction::new(vec![
                classification::ControlPoint {
                    s: 0.0,
                    rgba: [1.0, 1.0, 1.0, 0.0],
                },
                classification::ControlPoint {
                    s: 1.0,
                    rgba: [1.0, 1.0, 1.0, 0.05],
                },
            ])
            .expect("valid points")
            .lut(1024);
            let model = |mode: Mode| {
                let settings = RenderSettings {
                    mode,
                    background: mode.default_background(),
                    ..RenderSettings::default()
                };
                render(&head, &faint, &front, &settings, &|_| {})
                    .0
                    .to_rgb8()
            };
            let models = vec![
                ("absorption only".to_string(), model(Mode::Absorption)),
                ("emission-absorption".to_string(), model(Mode::Composite)),
                ("additive".to_string(), model(Mode::Additive)),
            ];
            // A narrow opacity peak at a coarse step: each ray meets the thin layer at a few
            // samples whose positions line up across pixels into contours (wood grain).
            let peak = preset("peak").expect("exists");
            let coarse = RenderSettings {
                step: 2.0,
                ..RenderSettings::default()
            };
            let jitter = vec![
                ("step 2".to_string(), ml_render_with(&peak, &coarse, 240)),
                (
                    "step 2, jittered".to_string(),
                    ml_render_with(
                        &peak,
                        &RenderSettings {
                            jitter: Some(1),
                            ..coarse
                        },
                        240,
                    ),
                ),
                (
                    "step 0.1 (reference)".to_string(),
                    ml_render_with(
                        &peak,
                        &RenderSettings {
                            step: 0.1,
                            ..coarse
                        },
                        240,
                    ),
                ),
            ];
            // Cutting the volume open (Marschner–Lobb 41³, nodes 0…40, world = index).
            let n = synthetic::ML_DEFAULT_N;
            let dims = [n; 3];
            let crop = crate::clipping::CropBox::new([0, 0, 0], [40, 20, 40], dims)
                .expect("inside the grid");
            let plane = crate::clipping::ClipPlane::new(glam::Vec3::new(1.0, 1.0, 0.0), 30.0)
                .expect("a direction");
            let cut = |clip: crate::clipping::Clip| RenderSettings {
                clip,
                ..RenderSettings::default()
            };
            let none = crate::clipping::Clip::default();
            let window = TransferFunction::window(crate::classification::Window {
                centre: 0.6,
                width: 0.3,
            })
            .expect("a valid window");
            let clipping = vec![
                (
                    "whole".to_string(),
                    ml_render_with(&spectrum, &cut(none), 200),
                ),
                (
                    "crop y <= 20".to_string(),
                    ml_render_with(
                        &spectrum,
                        &cut(crate::clipping::Clip {
                            crop: Some(crop),
                            ..none
                        }),
                        200,
                    ),
                ),
                (
                    "plane x + y <= 30".to_string(),
                    ml_render_with(
                        &spectrum,
                        &cut(crate::clipping::Clip {
                            plane: Some(plane),
                            ..none
                        }),
                        200,
                    ),
                ),
                (
                    "plane, capped".to_string(),
                    ml_render_with(
                        &spectrum,
                        &cut(crate::clipping::Clip {
                            plane: Some(plane),
                            cap: true,
                            ..none
                        }),
                        200,
                    ),
                ),
                (
                    "window C 0.6, W 0.3".to_string(),
                    ml_render_with(&window, &cut(none), 200),
                ),
            ];
            vec![
                plot::panels(&panels),
                plot::panels(&models),
                plot::panels(&jitter),
                plot::panels(&clipping),
            ]
        }
    };
    drawn.into_iter().map(Ok).collect()
}

/// Renders with the GPU slicer when an adapter is present, else with the CPU renderer on the
/// same planes (the same method; the label says which ran).
fn slice_render(
    field: &ScalarField,
    tf: &TransferFunction,
    cam: &Camera,
    slicing: Slicing,
    slices: u32,
    classification: Classification,
) -> (image::RgbImage, &'static str) {
    #[cfg(feature = "gpu")]
    if let Some(gpu) = gpu_device() {
        let settings = crate::gpu::SliceSettings {
            slicing,
            slices,
            filter: Filter::Trilinear,
            classification,
            order: crate::traversal::Order::FrontToBack,
            background: Vec3::ZERO,
            target: crate::gpu::Target::Float,
            clip: crate::clipping::Clip::default(),
        };
        if let Ok((img, _)) =
            crate::gpu::render_slices(gpu, field, &tf.lut(1024), cam, &settings)
        {
            return (img.to_rgb8(), "GPU");
        }
    }
    let g = field.grid();
    let settings = RenderSettings {
        classification,
        early_termination: 1.0,
        planes: Some(SlicePlanes::new(
            slicing,
            cam,
            g.box_max(),
            g.dims(),
            slices,
        )),
        ..RenderSettings::default()
    };
    (
        render(field, &tf.lut(1024), cam, &settings, &|_| {})
            .0
            .to_rgb8(),
        "CPU planes",
    )
}

/// One device for all the figures of a run (None without an adapter).
#[cfg(feature = "gpu")]
fn gpu_device() -> Option<&'static crate::gpu::Gpu> {
    crate::gpu::Gpu::shared()
}

fn hardware_figures() -> Vec<image::RgbImage> {
    let field = synthetic::marschner_lobb_field(synthetic::ML_DEFAULT_N);
    let g = field.grid();
    let tf = preset(DEFAULT_PRESET).expect("exists");
    let view = |azimuth| View::Orbit {
        azimuth,
        elevation: 20.0,
    };
    let cam = |azimuth| {
        Camera::fit(
            view(azimuth),
            Projection::Perspective,
            g.box_max(),
            g.spacing(),
            200,
            200,
        )
    };
    let post = Classification::Post;
    let (v3, by3) = slice_render(&field, &tf, &cam(30.0), Slicing::ViewAligned, 120, post);
    let (v2, by2) = slice_render(&field, &tf, &cam(30.0), Slicing::AxisAligned, 41, post);
    // Across the x = y diagonal the 2-D slicer switches from the x stack to the y stack.
    let (a44, by44) = slice_render(&field, &tf, &cam(44.0), Slicing::AxisAligned, 41, post);
    let (a46, by46) = slice_render(&field, &tf, &cam(46.0), Slicing::AxisAligned, 41, post);
    let backends = vec![
        (
            "CPU ray caster".to_string(),
            field_render(&field, &tf, &RenderSettings::default(), 200),
        ),
        (format!("3-D slices ({by3})"), v3),
        (format!("2-D slices ({by2})"), v2),
        (format!("2-D, azimuth 44 ({by44})"), a44),
        (format!("2-D, azimuth 46 ({by46})"), a46),
    ];
    let peak = preset("peak").expect("exists");
    let mut classification = Vec::new();
    for (label, c, n) in [
        ("pre, 128 slices", Classification::Pre, 128),
        ("post, 128 slices", post, 128),
        ("post, 284 slices", post, 284),
    ] {
        let (img, by) = slice_render(&field, &peak, &cam(30.0), Slicing::ViewAligned, n, c);
        classification.push((format!("{label} ({by})"), img));
    }
    vec![plot::panels(&backends), plot::panels(&classification)]
}

/// Writes the figures of `lesson` into `dir` (created if missing). A figure that cannot be
/// drawn is not written (a stale file of that name is removed) and is listed in
/// [`Written::skipped`].
pub fn write_figures(lesson: &Lesson, dir: &Path) -> anyhow::Result<Written> {
    std::fs::create_dir_all(dir)?;
    let images = figures(lesson);
    anyhow::ensure!(
        images.len() == lesson.figures.len(),
        "lesson {} makes {} figures but lists {}",
        lesson.number,
        images.len(),
        lesson.figures.len()
    );
    let mut written = Written::default();
    for (fig, img) in lesson.figures.iter().zip(images) {
        let path = dir.join(fig.file);
        match img {
            Ok(img) => {
                img.save_with_format(&path, image::ImageFormat::Png)?;
                written.paths.push(path);
            }
            Err(unavailable) => {
                if path.exists() {
                    std::fs::remove_file(&path)?;
                }
                written.skipped.push(unavailable);
            }
        }
    }
    Ok(written)
}

/// The tables the book includes, each a path under the figures folder and its Markdown:
/// measured by the crate, like the figures, so no number is typed into a chapter.
pub fn book_tables() -> Vec<(&'static str, String)> {
    vec![(
        "lesson03/reconstruction-rms.md",
        synthetic::reconstruction_table(synthetic::ML_DEFAULT_N, 24),
    )]
}

/// Writes every figure the book shows into `dir`: each lesson's under `dir/lessonNN/`, the
/// troubleshooting gallery under `dir/appendix/`, and the [`book_tables`]. Deterministic on
/// the CPU (the GPU panels depend on the driver).
pub fn write_book_figures(dir: &Path) -> anyhow::Result<Written> {
    let mut all = Written::default();
    for lesson in LESSONS {
        let w = write_figures(lesson, &dir.join(format!("lesson{:02}", lesson.number)))?;
        all.paths.extend(w.paths);
        all.skipped.extend(w.skipped);
    }
    let appendix = dir.join("appendix");
    std::fs::create_dir_all(&appendix)?;
    for (file, img) in crate::demos::troubleshooting_images(200) {
        let path = appendix.join(file);
        img.save_with_format(&path, image::ImageFormat::Png)?;
        all.paths.push(path);
    }
    for (file, text) in book_tables() {
        let path = dir.join(file);
        std::fs::write(&path, text)?;
        all.paths.push(path);
    }
    Ok(all)
}

/// The output folder of a lesson program: its first argument, else `dvrlab-out/<program>`.
pub fn output_dir(lesson: &Lesson) -> PathBuf {
    std::env::args_os()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new("dvrlab-out").join(lesson.program))
}
