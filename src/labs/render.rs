//! Rendering with a student's stages swapped in: the labs' renderer ([`render_with`]), and
//! each lab's `cargo run` ([`run_lab`]), whose picture shows the lab's own stage at work.

use crate::camera::{self, Camera};
use crate::classification::{Classify, Lut};
use crate::clipping::CropBox;
use crate::compositing::{self, Accumulator, opacity_correction};
use crate::gradient::{self, GridSpacing};
use crate::illumination::{Phong, phong_terms};
use crate::integral::{Emission, Medium, Rule};
use crate::labs::registry::{LABS, lab};
use crate::lessons::l01_integral::lab::RiemannSum;
use crate::lessons::l02_classification::lab::TfLookup;
use crate::lessons::l03_reconstruction::lab::Trilinear;
use crate::lessons::l04_normals::lab::CentralNormal;
use crate::lessons::l05_illumination::lab::PhongShading;
use crate::lessons::l06_traversal::lab::FrontToBack;
use crate::lessons::l06_traversal::lab_crop::CropRay;
use crate::lessons::l10_raycasting::lab::MarchLoop;
use crate::lessons::l11_tf2d_shadows::lab::Tf2dLookup;
use crate::reconstruction::{self, cell_corners};
use crate::render::Image;
use crate::volume::ScalarField;
use glam::Vec3;
use std::sync::Arc;

/// A student's implementations, stage by stage; `None` uses the crate's.
#[derive(Clone, Default)]
pub struct Stages {
    /// Lab 1: the integral along each ray (per colour channel, from the classified samples).
    pub integral: Option<Arc<dyn RiemannSum + Send + Sync>>,
    /// Lab 2: the TF lookup.
    pub lookup: Option<Arc<dyn TfLookup + Send + Sync>>,
    /// Lab 3: reconstruction.
    pub trilinear: Option<Arc<dyn Trilinear + Send + Sync>>,
    /// Lab 4: normals.
    pub normal: Option<Arc<dyn CentralNormal + Send + Sync>>,
    /// Lab 5: shading.
    pub phong: Option<Arc<dyn PhongShading + Send + Sync>>,
    /// Lab 6: compositing.
    pub compositing: Option<Arc<dyn FrontToBack + Send + Sync>>,
    /// Lab 6's bonus: the crop box (used where the view has one).
    pub crop: Option<Arc<dyn CropRay + Send + Sync>>,
    /// Lab 10: the GPU ray caster's march loop (where it is given, frames are drawn on the
    /// GPU with it, the other stages aside).
    pub march: Option<Arc<dyn MarchLoop + Send + Sync>>,
    /// Lab 11: the 2-D transfer function's lookup (its picture; the labs' renderer classifies
    /// with a 1-D TF).
    pub lookup_2d: Option<Arc<dyn Tf2dLookup + Send + Sync>>,
}

impl Stages {
    /// The crate names of the labs whose stage is swapped in, e.g. "lab03_trilinear".
    pub fn names(&self) -> Vec<&'static str> {
        let on = [
            self.integral.is_some(),
            self.lookup.is_some(),
            self.trilinear.is_some(),
            self.normal.is_some(),
            self.phong.is_some(),
            self.compositing.is_some(),
            self.crop.is_some(),
            self.march.is_some(),
            self.lookup_2d.is_some(),
        ];
        LABS.iter()
            .zip(on)
            .filter(|(_, on)| *on)
            .map(|(l, _)| l.crate_name)
            .collect()
    }
}

/// What the lab renderer draws: composite mode along ⌈L/Δ⌉ equal segments of about
/// `step`·Δ₀, each sampled at its middle, with Phong shading from a headlight when `shaded`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LabView {
    /// Segment length in units of Δ₀.
    pub step: f32,
    /// Phong shading (headlight) on.
    pub shaded: bool,
    /// Background I₀.
    pub background: Vec3,
    /// A crop box (voxel indices): each ray's interval is clipped to it.
    pub crop: Option<CropBox>,
}

/// A ray's classified samples as a medium for lab 1: k = −ln(1 − α)/Δ and q = k·rgb\[channel\]
/// per segment (piecewise constant).
struct RayMedium {
    len: f64,
    dx: f64,
    k: Vec<f64>,
    q: Vec<f64>,
}

impl Medium for RayMedium {
    fn length(&self) -> f64 {
        self.len
    }
    fn k(&self, s: f64) -> f64 {
        self.k[((s / self.dx) as usize).min(self.k.len() - 1)]
    }
    fn q(&self, s: f64) -> f64 {
        self.q[((s / self.dx) as usize).min(self.q.len() - 1)]
    }
    fn tau(&self, a: f64, b: f64) -> f64 {
        // Piecewise constant: a fine midpoint sum (only the checks call it, not the renderer).
        let steps = 64;
        let h = (b - a) / steps as f64;
        (0..steps)
            .map(|i| self.k(a + (i as f64 + 0.5) * h) * h)
            .sum()
    }
    fn exact(&self, i0: f64) -> f64 {
        i0
    }
}

/// A lab render: the image, and per pixel whether the student's normals and the crate's
/// disagree, on any sample of its ray, on whether there is a normal at all (the guard's
/// pixels; all `false` unless a student's normal stage is swapped in and the view is shaded).
pub struct LabRender {
    /// The image.
    pub image: Image,
    /// The guard's pixels, row-major.
    pub guard_disagrees: Vec<bool>,
}

/// Renders `field` through `camera` with the stages of `stages` swapped in (the others the
/// crate's): the labs' renderer — segments along each ray, reconstruction, classification,
/// optional shading, compositing, or lab 1's integral per channel — each ray's interval
/// first clipped to the view's crop box, if any. Plainer than [`crate::render::render`]
/// (composite only, equal segments), so each stage's part shows.
pub fn render_with(
    field: &ScalarField,
    lut: &Lut,
    camera: &Camera,
    view: &LabView,
    stages: &Stages,
) -> Image {
    render_lab(field, lut, camera, view, stages).image
}

/// [`render_with`], with the guard's pixels.
///
/// Long because it is the labs' one ray loop, with each student stage in the place the crate's
/// own stands.
pub fn render_lab(
    field: &ScalarField,
    lut: &Lut,
    camera: &Camera,
    view: &LabView,
    stages: &Stages,
) -> LabRender {
    use rayon::prelude::*;
    let g = field.grid();
    let delta0 = g.delta0();
    let spacing = GridSpacing::of(field);
    let phong = Phong::default();
    let reconstruct = |p_voxel: Vec3| -> f32 {
        let (c, f) = cell_corners(field, p_voxel);
        match &stages.trilinear {
            Some(t) => t.trilinear(&c, f),
            None => reconstruction::trilinear(&c, f),
        }
    };
    let classify = |s: f32| match &stages.lookup {
        Some(l) => l.lut_lookup(lut.entries(), s),
        None => lut.classify(s),
    };
    let pixels: Vec<(Vec3, bool)> = (0..camera.height)
        .into_par_iter()
        .flat_map_iter(|y| (0..camera.width).map(move |x| (x, y)))
        .map(|(x, y)| {
            let ray = camera.ray(x, y);
            let background = (view.background, false);
            let Some((t0, t1)) = ray.box_interval(Vec3::ZERO, g.box_max()) else {
                return background;
            };
            // The crop box clips the interval (lab 6's bonus).
            let (t0, t1) = match &view.crop {
                None => (t0, t1),
                Some(crop) => {
                    let (lo, hi) = crop.world(g);
                    let kept = match &stages.crop {
                        Some(c) => c.crop_interval(&ray, lo, hi, t0, t1),
                        None => camera::slab_interval(&ray, lo, hi, t0, t1),
                    };
                    // A student's answer is trusted only within the ray's own interval, so a
                    // wild one cannot make a wild number of segments.
                    match kept {
                        Some((a, b)) if a.is_finite() && b.is_finite() => {
                            let (a, b) = (a.max(t0), b.min(t1));
                            if a > b {
                                return background;
                            }
                            (a, b)
                        }
                        _ => return background,
                    }
                }
            };
            // n = ⌈L/Δ⌉ equal segments, each sampled at its middle.
            let n = ((t1 - t0) / (view.step.max(crate::render::MIN_STEP) * delta0))
                .ceil()
                .max(1.0) as u32;
            let len = (t1 - t0) / n as f32;
            let entry = ray.origin + ray.dir * t0;
            // Each segment's (premultiplied colour, opacity).
            let mut samples = Vec::with_capacity(n as usize);
            let mut guard_disagrees = false;
            for i in 0..n {
                let p = entry + ray.dir * ((i as f32 + 0.5) * len);
                let pv = g.voxel_from_world(p);
                let s = reconstruct(pv);
                let rgba = classify(s);
                if rgba.w <= 0.0 || s.is_nan() {
                    samples.push((Vec3::ZERO, 0.0, len));
                    continue;
                }
                let mut rgb = rgba.truncate();
                if view.shaded {
                    // The real spacing and Δ₀, one voxel either side.
                    let crates = || gradient::central_normal(&reconstruct, pv, 1.0, &spacing);
                    let n = match &stages.normal {
                        Some(nm) => {
                            let n = nm.central_normal(&reconstruct, pv, 1.0, &spacing);
                            guard_disagrees |= n.is_some() != crates().is_some();
                            n
                        }
                        None => crates(),
                    };
                    if let Some(n) = n {
                        let v = -ray.dir;
                        let t = match &stages.phong {
                            Some(ph) => ph.phong_terms(&phong, n, v, v),
                            None => phong_terms(&phong, n, v, v),
                        };
                        rgb = (rgb * (t.ambient + t.diffuse) + Vec3::splat(t.specular))
                            .clamp(Vec3::ZERO, Vec3::ONE);
                    }
                }
                let a = opacity_correction(rgba.w, len, delta0);
                samples.push((rgb * a, a, len));
            }
            if let Some(integral) = &stages.integral {
                // Lab 1: the integral per channel over the piecewise-constant medium the
                // samples make (k from α over the segment, q = k·rgb), by the midpoint rule
                // with the segment form, exact on constant pieces — T = e^(−kΔ) and
                // c = q(1 − e^(−kΔ))/k = α·rgb — so the image is the compositing one.
                let len = (t1 - t0) as f64;
                let channel = |ch: usize| {
                    let (mut k, mut q) = (Vec::with_capacity(n as usize), Vec::new());
                    // The integral runs from s₀, where the background light enters — the far
                    // end of the ray — toward the eye at D: the samples in reverse.
                    for (c, a, seg) in samples.iter().rev() {
                        let kk = -(1.0 - (*a as f64).min(1.0 - 1e-9)).ln() / *seg as f64;
                        let rgb = if *a > 0.0 {
                            c[ch] as f64 / *a as f64
                        } else {
                            0.0
                        };
                        k.push(kk);
                        q.push(kk * rgb);
                    }
                    if k.is_empty() {
                        return view.background[ch];
                    }
                    let m = RayMedium {
                        len,
                        dx: len / k.len() as f64,
                        k,
                        q,
                    };
                    integral.integrate(
                        &m,
                        view.background[ch] as f64,
                        m.k.len(),
                        Rule::Midpoint,
                        Emission::Segment,
                    ) as f32
                };
                return (Vec3::new(channel(0), channel(1), channel(2)), false);
            }
            let mut acc = Accumulator::default();
            for (c, a, _) in samples {
                match &stages.compositing {
                    Some(f) => f.front_to_back(&mut acc, c, a),
                    None => compositing::front_to_back(&mut acc, c, a),
                }
            }
            (acc.finish(view.background), guard_disagrees)
        })
        .collect();
    let (pixels, guard_disagrees) = pixels.into_iter().unzip();
    LabRender {
        image: Image {
            width: camera.width,
            height: camera.height,
            pixels,
        },
        guard_disagrees,
    }
}

/// The PSNR at or above which a lab's picture counts as the crate's: 60 dB is an RMS error of
/// 1/1000, a quarter of one 8-bit level, so the two images agree in every displayed pixel.
pub const PASS_PSNR: f64 = 60.0;

/// The crop box the crop lab's `cargo run` cuts Marschner–Lobb 41³ open with: the upper half
/// (z > 20) removed, so the rings inside show on the cut face.
pub const LAB_CROP: CropBox = CropBox {
    lo: [0, 0, 0],
    hi: [40, 40, 20],
};

/// The slice lab 3's picture zooms into: 8 × 8 voxels of Marschner–Lobb 41³ near its edge,
/// where the rings are a few voxels apart, between two planes of nodes (z = 20.3), so every
/// pixel is interpolated in 3-D and the cells' borders show as kinks in the shading.
fn zoomed_slice(field: &ScalarField, stages: &Stages, size: u32) -> Image {
    let (x0, y0, z, extent) = (2.0f32, 16.0f32, 20.3f32, 8.0f32);
    let pixels = (0..size * size)
        .map(|i| {
            let (x, y) = ((i % size) as f32 + 0.5, (i / size) as f32 + 0.5);
            let p = Vec3::new(
                x0 + extent * x / size as f32,
                y0 + extent * y / size as f32,
                z,
            );
            let (c, f) = cell_corners(field, p);
            let s = match &stages.trilinear {
                Some(t) => t.trilinear(&c, f),
                None => reconstruction::trilinear(&c, f),
            };
            Vec3::splat(if s.is_finite() { s } else { 1.0 })
        })
        .collect();
    Image {
        width: size,
        height: size,
        pixels,
    }
}

/// Lab 4's volume: an 8-bit ball (s = 1 inside r < 0.4 of the unit cube's half-width, 0
/// outside r > 0.9, linear between), whose flat core and flat surroundings have no gradient
/// and whose shell is steps of one stored value where it is shallow.
fn ball_8bit(n: usize) -> ScalarField {
    let c = (n - 1) as f32 / 2.0;
    ScalarField::from_fn([n, n, n], Vec3::ONE, |i, j, k| {
        let r = Vec3::new(i as f32 - c, j as f32 - c, k as f32 - c).length() / c;
        (2.0 * (0.9 - r)).clamp(0.0, 1.0)
    })
    .and_then(|f| f.quantized(8))
    .expect("a valid grid and bit depth")
}

/// The guard map: the crate's image dimmed, with the pixels where the student's guard and
/// the crate's disagree in red.
fn guard_map(theirs: &Image, disagrees: &[bool]) -> Image {
    let pixels = theirs
        .pixels
        .iter()
        .zip(disagrees)
        .map(|(c, d)| {
            if *d {
                Vec3::new(1.0, 0.0, 0.0)
            } else {
                *c * 0.4
            }
        })
        .collect();
    Image {
        width: theirs.width,
        height: theirs.height,
        pixels,
    }
}

fn psnr(a: &Image, b: &Image) -> f64 {
    a.psnr(b).unwrap_or(0.0)
}

/// A lab's `cargo run` (the lab's crate name says which; with the `viewer` feature and a
/// display the lab's main opens the viewer instead): a picture of the lab's stage at work, the student's beside the crate's, written to `labNN.png` ([`crate::labs::Lab::image_stem`])
/// with the PSNR between them and the pass level ([`PASS_PSNR`]) printed:
/// lab 1 at a coarse step beside the crate's and the converged image, lab 3 a zoomed slice
/// (contrast-stretched, and the difference magnified),
/// lab 4 the 8-bit ball with the guard's pixels, lab 11 a 2-D TF over the (s, g) square,
/// the others Marschner–Lobb 41³ (shaded for lab 5, cut by [`LAB_CROP`] for the crop box).
pub fn run_lab(crate_name: &str, stages: Stages) -> anyhow::Result<()> {
    let lab = lab(crate_name).ok_or_else(|| anyhow::anyhow!("no lab {crate_name:?}"))?;
    let lut = crate::classification::preset(crate::classification::DEFAULT_PRESET)
        .expect("the default preset")
        .lut(1024);
    let crates = Stages::default();
    let view = LabView {
        step: 0.5,
        shaded: lab.stage == "phong",
        background: Vec3::ZERO,
        crop: (lab.stage == "crop").then_some(LAB_CROP),
    };
    let field = crate::synthetic::marschner_lobb_field(41);
    let camera = Camera::default_view(field.grid(), 256, 256);
    let rgb = |i: &Image| i.to_rgb8();
    let (panels, report) = match lab.stage {
        "integral" => {
            let coarse = LabView { step: 4.0, ..view };
            let fine = LabView { step: 0.25, ..view };
            let yours = render_with(&field, &lut, &camera, &coarse, &stages);
            let theirs = render_with(&field, &lut, &camera, &coarse, &crates);
            let converged = render_with(&field, &lut, &camera, &fine, &crates);
            let report = format!(
                "yours at 4 voxels per segment against the crate's at the same step: PSNR {:.1} dB (a pass is {PASS_PSNR} dB or more); \
                 against the converged image (¼ voxel): yours {:.1} dB, the crate's {:.1} dB",
                psnr(&yours, &theirs),
                psnr(&yours, &converged),
                psnr(&theirs, &converged)
            );
            let panels = vec![
                ("yours, step 4".to_string(), rgb(&yours)),
                ("the crate's, step 4".to_string(), rgb(&theirs)),
                ("converged, step 1/4".to_string(), rgb(&converged)),
            ];
            (panels, report)
        }
        "trilinear" => {
            let yours = zoomed_slice(&field, &stages, 256);
            let theirs = zoomed_slice(&field, &crates, 256);
            let report = format!(
                "the slice z = 20.3, voxels 2–10 in x and 16–24 in y, zoomed 32×: PSNR {:.1} dB against the crate's (a pass is {PASS_PSNR} dB or more)",
                psnr(&yours, &theirs)
            );
            // Grey stretched over the crate's range, so the rings' few hundredths of s show; the
            // difference magnified 16 times.
            let (lo, hi) = theirs
                .pixels
                .iter()
                .fold((f32::MAX, f32::MIN), |(lo, hi), p| {
                    (lo.min(p.x), hi.max(p.x))
                });
            let stretch = |i: &Image| Image {
                width: i.width,
                height: i.height,
                pixels: i
                    .pixels
                    .iter()
                    .map(|p| (*p - Vec3::splat(lo)) / (hi - lo).max(1e-6))
                    .collect(),
            };
            let difference = Image {
                width: yours.width,
                height: yours.height,
                pixels: yours
                    .pixels
                    .iter()
                    .zip(&theirs.pixels)
                    .map(|(a, b)| (*a - *b).abs() * 16.0)
                    .collect(),
            };
            let panels = vec![
                ("yours, zoomed slice".to_string(), rgb(&stretch(&yours))),
                ("the crate's".to_string(), rgb(&stretch(&theirs))),
                ("difference, 16 times".to_string(), rgb(&difference)),
            ];
            (panels, report)
        }
        "normal" => {
            let ball = ball_8bit(41);
            let camera = Camera::default_view(ball.grid(), 256, 256).zoomed(1.6);
            let shaded = LabView {
                shaded: true,
                ..view
            };
            let yours = render_lab(&ball, &lut, &camera, &shaded, &stages);
            let theirs = render_with(&ball, &lut, &camera, &shaded, &crates);
            let count = yours.guard_disagrees.iter().filter(|d| **d).count();
            let report = format!(
                "the 8-bit ball, shaded: PSNR {:.1} dB against the crate's (a pass is {PASS_PSNR} dB or more); \
                 {count} pixels where your guard and the crate's disagree (red in the third panel; a pass is none)",
                psnr(&yours.image, &theirs)
            );
            let map = guard_map(&theirs, &yours.guard_disagrees);
            let panels = vec![
                ("yours, 8-bit ball".to_string(), rgb(&yours.image)),
                ("the crate's".to_string(), rgb(&theirs)),
                ("guard disagrees (red)".to_string(), rgb(&map)),
            ];
            (panels, report)
        }
        "march" => march_picture(&field, &lut, &camera, &stages)?,
        "lookup_2d" => {
            let yours = tf2d_square(&stages, 256);
            let theirs = tf2d_square(&crates, 256);
            let report = format!(
                "the chapter's 2-D TF read over the (s, g) square from a 33 × 17 table: PSNR {:.1} dB against the crate's (a pass is {PASS_PSNR} dB or more)",
                psnr(&yours, &theirs)
            );
            let panels = vec![
                ("yours, (s, g) square".to_string(), rgb(&yours)),
                ("the crate's".to_string(), rgb(&theirs)),
            ];
            (panels, report)
        }
        _ => {
            let yours = render_with(&field, &lut, &camera, &view, &stages);
            let theirs = render_with(&field, &lut, &camera, &view, &crates);
            let report = format!(
                "PSNR {:.1} dB against the crate's (a pass is {PASS_PSNR} dB or more)",
                psnr(&yours, &theirs)
            );
            let panels = vec![
                ("yours".to_string(), rgb(&yours)),
                ("the crate's".to_string(), rgb(&theirs)),
            ];
            (panels, report)
        }
    };
    let image = crate::plot::panels(&panels);
    let out = format!("{}.png", lab.image_stem());
    image.save_with_format(&out, image::ImageFormat::Png)?;
    println!("wrote {out}: {report}");
    Ok(())
}

/// Lab 11's picture: the engine figure's 2-D TF ([`engine_boundaries`]) tabulated at 33 × 17
/// entries (coarse, so that reading between them shows), read at every pixel of a `side`²
/// picture of the (s, g) square (s right, g up) by `stages`' lookup: the colour, dimmed
/// where α is low, black where the TF is transparent.
///
/// [`engine_boundaries`]: crate::lessons::l11_tf2d_shadows::figures::engine_boundaries
fn tf2d_square(stages: &Stages, side: u32) -> Image {
    use crate::lessons::l11_tf2d_shadows::figures::engine_boundaries;
    let (n_s, n_g) = (33, 17);
    let lut = engine_boundaries().lut(n_s, n_g);
    let read = |s: f32, g: f32| match &stages.lookup_2d {
        Some(l) => l.lookup_2d(lut.entries(), n_s, n_g, s, g),
        None => lut.lookup(s, g),
    };
    let pixels = (0..side * side)
        .map(|n| {
            let (x, y) = (n % side, n / side);
            let s = (x as f32 + 0.5) / side as f32;
            let g = 1.0 - (y as f32 + 0.5) / side as f32;
            let v = read(s, g);
            if v.w > 0.0 {
                v.truncate() * (0.35 + 0.65 * v.w)
            } else {
                Vec3::ZERO
            }
        })
        .collect();
    Image {
        width: side,
        height: side,
        pixels,
    }
}

/// Lab 10's picture: the student's march loop on the GPU, the CPU reference and their
/// difference ×16, with the PSNR and where they differ.
#[cfg(feature = "gpu")]
fn march_picture(
    field: &ScalarField,
    lut: &Lut,
    camera: &Camera,
    stages: &Stages,
) -> anyhow::Result<(Vec<(String, image::RgbImage)>, String)> {
    use crate::lessons::l10_raycasting::lab::gpu::{where_they_differ, yours};
    let source = match &stages.march {
        Some(m) => m.march_wgsl(),
        None => crate::lessons::l10_raycasting::lab::SOLUTION_WGSL.into(),
    };
    let settings = crate::render::RenderSettings::default();
    let yours = yours(&source, field, lut, camera, &settings).map_err(anyhow::Error::msg)?;
    let theirs = crate::render::render(field, lut, camera, &settings, &|_| {}).0;
    let difference = yours.difference(&theirs, 16.0).expect("the same size");
    let report = format!(
        "PSNR {:.1} dB against the CPU reference (a pass is {PASS_PSNR} dB or more); {}",
        psnr(&yours, &theirs),
        where_they_differ(&yours, &theirs)
    );
    let panels = vec![
        ("yours, on the GPU".to_string(), yours.to_rgb8()),
        ("the CPU reference".to_string(), theirs.to_rgb8()),
        ("difference, 16 times".to_string(), difference.to_rgb8()),
    ];
    Ok((panels, report))
}

#[cfg(not(feature = "gpu"))]
fn march_picture(
    _: &ScalarField,
    _: &Lut,
    _: &Camera,
    _: &Stages,
) -> anyhow::Result<(Vec<(String, image::RgbImage)>, String)> {
    anyhow::bail!("lab 10 draws on the GPU: this build of dvrlab has no GPU support")
}

/// The labs' renderer as the viewer's frame source: the frame drawn with the student's
/// stages swapped in.
impl crate::view::FrameSource for Stages {
    fn draw(
        &self,
        field: &ScalarField,
        lut: &Lut,
        camera: &Camera,
        settings: &crate::render::RenderSettings,
    ) -> (Image, String) {
        #[cfg(feature = "gpu")]
        if let Some(march) = &self.march {
            use crate::lessons::l10_raycasting::lab::gpu::yours;
            match yours(&march.march_wgsl(), field, lut, camera, settings) {
                Ok(image) => return (image, "GPU, your march loop (lab 10)".into()),
                Err(why) => {
                    let image = crate::render::render(field, lut, camera, settings, &|_| {}).0;
                    let first = why.lines().next().unwrap_or_default().to_string();
                    return (
                        image,
                        format!("CPU reference: your march loop did not draw ({first})"),
                    );
                }
            }
        }
        let view = LabView {
            step: settings.step,
            shaded: settings.shading.is_some(),
            background: settings.background,
            crop: settings.clip.crop,
        };
        let image = render_with(field, lut, camera, &view, self);
        let names = self.names().join(", ");
        (
            image,
            format!("CPU, the labs' renderer with your stage ({names})"),
        )
    }

    /// The crop lab opens cut open, so the student's stage is in the frame.
    fn open(&self, state: &mut crate::view::ViewState) {
        if self.crop.is_some() {
            state.settings.clip.crop = Some(LAB_CROP);
        }
    }
}

#[cfg(test)]
mod tests {
    //! The labs' renderer and reports with mistaken stages from several labs.

    use super::*;
    use crate::labs::check::{Reference, check_one};
    use crate::labs::registry::{property_names, solution};
    use crate::lessons::l02_classification::lab::lookup_properties;
    use crate::lessons::l02_classification::lab::tests::Lookup;
    use crate::lessons::l03_reconstruction::lab::tests::{Tri, tri};
    use crate::lessons::l04_normals::lab::tests::{Normal, central, per_delta0};
    use crate::lessons::l06_traversal::lab::compositing_properties;
    use crate::lessons::l06_traversal::lab::tests::Step;
    use crate::lessons::l06_traversal::lab_crop::tests::{Crop, unordered};

    /// A failure is one block: the check's line, the student's file and function, the diagnosis
    /// with *yours* and *expected*; a panic in the student's code is part of it, not a crash.
    #[test]
    fn a_failure_is_one_block_naming_the_students_code() {
        let r = check_one(
            &compositing_properties()[0],
            &Step(|acc, c, _| acc.c += c) as &dyn FrontToBack,
        );
        let report = r.report(Some("src/lib.rs, Student::front_to_back"));
        let lines: Vec<&str> = report.lines().collect();
        assert!(
            lines[0].starts_with("FAILED: one_step_from_half_opacity — "),
            "{report}"
        );
        assert_eq!(lines[1], "  in src/lib.rs, Student::front_to_back");
        assert!(
            report.contains("yours") && report.contains("expected"),
            "{report}"
        );
        assert_eq!(report.matches("FAILED").count(), 1, "{report}");
        let panics = Lookup(|t, s| t[(s * 100.0) as usize]);
        let r = check_one(&lookup_properties()[0], &panics as &dyn TfLookup);
        let why = r.diagnosis().expect("a failure");
        assert!(
            why.contains("your code panicked: index out of bounds"),
            "{why}"
        );
        assert!(!why.contains("RUST_BACKTRACE"), "{why}");
    }

    /// Every lab's solution is the crate's own code: its anchored body exists, and the labs'
    /// renderer with every stage swapped for the reference is the crate's assembly exactly (the
    /// same functions, in the same order); a broken stage changes the image.
    #[test]
    fn solutions_and_the_labs_renderer() {
        for lab in &LABS {
            let s = solution(lab).unwrap_or_else(|| panic!("{}: no solution", lab.crate_name));
            assert!(s.lines().count() >= 3, "{}: {s}", lab.crate_name);
            assert!(!property_names(lab).is_empty(), "{}", lab.crate_name);
        }
        let field = crate::synthetic::marschner_lobb_field(17);
        let lut = crate::classification::preset("spectrum").unwrap().lut(256);
        let cam = crate::camera::Camera::default_view(field.grid(), 32, 32);
        let view = LabView {
            step: 0.5,
            shaded: true,
            background: Vec3::ZERO,
            crop: None,
        };
        let reference = Stages {
            lookup: Some(Arc::new(Reference)),
            trilinear: Some(Arc::new(Reference)),
            normal: Some(Arc::new(Reference)),
            phong: Some(Arc::new(Reference)),
            compositing: Some(Arc::new(Reference)),
            ..Default::default()
        };
        let plain = render_with(&field, &lut, &cam, &view, &Stages::default());
        let by_reference = render_lab(&field, &lut, &cam, &view, &reference);
        assert_eq!(by_reference.image, plain);
        assert!(by_reference.guard_disagrees.iter().all(|d| !d));
        assert!(
            plain.pixels.iter().any(|p| p.max_element() > 0.2),
            "a black image"
        );
        // A guard 400 times too high disagrees with the crate's on some pixels.
        let high = Stages {
            normal: Some(Arc::new(Normal(|s, p, h, g| {
                let v = central(s, p, h, g);
                (v.length() * g.delta0 > 1e4 * per_delta0(g)).then(|| v.normalize())
            }))),
            ..Default::default()
        };
        let by_high = render_lab(&field, &lut, &cam, &view, &high);
        assert!(by_high.guard_disagrees.iter().any(|d| *d));
        // Lab 1's integral per channel is compositing: the midpoint terms of a constant piece are
        // the exact segment, α·rgb and 1 − α (1e-4: f64 sums against f32 compositing, and α
        // clamped below 1 by 1e-9 for the logarithm).
        let integral = Stages {
            integral: Some(Arc::new(Reference)),
            ..Default::default()
        };
        let by_integral = render_with(&field, &lut, &cam, &view, &integral);
        let worst = by_integral.max_difference(&plain).unwrap();
        assert!(worst < 1e-4, "lab 1's renderer differs by {worst}");
        let broken = Stages {
            trilinear: Some(Arc::new(Tri(|c, f| tri(c, Vec3::new(f.x, f.z, f.y))))),
            ..Default::default()
        };
        assert_ne!(render_with(&field, &lut, &cam, &view, &broken), plain);
        // The crop box: one as large as the volume changes nothing; a smaller one cuts, the same
        // with the crate's stage passed in as with none, and a broken stage cuts differently.
        let crop = |hi: [usize; 3]| LabView {
            crop: Some(crate::clipping::CropBox { lo: [0, 0, 0], hi }),
            ..view
        };
        assert_eq!(
            render_with(&field, &lut, &cam, &crop([16, 16, 16]), &Stages::default()),
            plain
        );
        let cut = render_with(&field, &lut, &cam, &crop([16, 16, 8]), &Stages::default());
        assert_ne!(cut, plain);
        let with = |c: Arc<dyn CropRay + Send + Sync>| Stages {
            crop: Some(c),
            ..Default::default()
        };
        let cut_by_reference = render_with(
            &field,
            &lut,
            &cam,
            &crop([16, 16, 8]),
            &with(Arc::new(Reference)),
        );
        assert_eq!(cut_by_reference, cut);
        let cut_unordered = render_with(
            &field,
            &lut,
            &cam,
            &crop([16, 16, 8]),
            &with(Arc::new(Crop(unordered))),
        );
        assert_ne!(cut_unordered, cut);
    }
}
