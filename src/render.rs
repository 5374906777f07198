//! The CPU ray caster: rays through pixels, segments along each ray, reconstruction,
//! classification, shading and compositing or another traversal, parallel over image tiles
//! (lessons 1–6; book chapter "Ray casting"; viewer panel "Integral").

use crate::camera::{Camera, Ray};
use crate::compositing::{Accumulator, back_to_front, opacity_correction};
use crate::gradient::{GradientSettings, gradient, normal};
use crate::illumination::{Light, Phong};
use crate::integral::Rule;
use crate::reconstruction::{Filter, cell_corners, trilinear};
use crate::shadows::{self, LightVolume};
use crate::slicing::{FACE_MARGIN, SlicePlanes};
use crate::tf2d::ClassifyGradient;
use crate::traversal::{Mode, Order, Segments, jitter_offset};
use crate::volume::ScalarField;
use glam::{Vec3, Vec4};
use rayon::prelude::*;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Side of the square image tiles rendered as one parallel task.
pub const TILE: u32 = 32;

/// How samples are shaded: Phong with a light and a gradient estimator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shading {
    /// The Phong coefficients.
    pub phong: Phong,
    /// The light.
    pub light: Light,
}

/// How scalar modes (mip, minip, average, additive) colour their result v.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ScalarColour {
    /// Grey round(255·v).
    Grey,
    /// The transfer function's colour (rgb) at v.
    Tf,
}

/// The colour of pixels whose ray met a zero gradient with the guard off (magenta).
pub const GUARD_WARNING: Vec3 = Vec3::new(1.0, 0.0, 1.0);

/// How each ray is sampled and turned into a pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// Segment length Δ in units of Δ₀ (the smallest voxel spacing), > 0.
    pub step: f32,
    /// Reconstruction filter.
    pub filter: Filter,
    /// Where each segment is sampled: its start (the lecture's left Riemann sum), middle or end.
    pub rule: Rule,
    /// Background radiance I₀, linear RGB in [0, 1].
    pub background: Vec3,
    /// What the ray computes.
    pub mode: Mode,
    /// Segment order of composite mode (and of the scalar modes, whose result it must not
    /// change).
    pub order: Order,
    /// Front-to-back composite stops once A ≥ A_max; 1 turns early termination off.
    pub early_termination: f32,
    /// Seed of the stochastic jitter of the first segment boundary; `None` for none.
    pub jitter: Option<u64>,
    /// Phong shading, or `None` for the classified colour as is.
    pub shading: Option<Shading>,
    /// Gradient estimation for shading, gradient-opacity modulation and threshold normals.
    pub gradient: GradientSettings,
    /// The zero-gradient guard: without a normal, a sample keeps its unshaded colour. Off, the
    /// sample is dropped and its pixel painted [`GUARD_WARNING`] (never NaN).
    pub gradient_guard: bool,
    /// With the guard on, tint the pixels it saved (a sample met a zero gradient and kept its
    /// unshaded colour) halfway to [`GUARD_WARNING`], to show where it acted.
    pub highlight_guarded: bool,
    /// Gradient-magnitude opacity modulation: α ← α·min(1, ‖∇s‖·Δ₀/G) with this G; `None` off.
    pub gradient_opacity: Option<f32>,
    /// Colouring of the scalar modes.
    pub scalar_colour: ScalarColour,
    /// Bisection steps refining a threshold crossing between its two bracketing samples
    /// (0: the first sample that meets the threshold).
    pub bisections: u32,
    /// Classify after reconstruction (post) or before it, at the nodes (pre).
    pub classification: Classification,
    /// Correct each sample's opacity for its segment length (α_Δ = 1 − (1 − α)^(Δ/Δ₀)); off,
    /// α is used as is whatever the step, so the image changes with the step (lesson 8).
    pub opacity_correction: bool,
    /// The compositing buffer's precision (composite mode).
    pub buffer: Buffer,
    /// Composite mode only: sample where the ray crosses these planes (the texture slicer's
    /// proxy geometry) instead of at segments; each sample stands for the plane spacing along
    /// the ray.
    pub planes: Option<SlicePlanes>,
    /// The crop box and clipping plane, and whether the plane's cut is capped
    /// ([`crate::clipping`]); `Clip::default()` cuts nothing.
    pub clip: crate::clipping::Clip,
    /// Volumetric shadows (with shading): diffuse and specular scaled by the transmittance
    /// toward the light ([`crate::shadows`]).
    pub shadows: bool,
}

/// When the transfer function is applied.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Classification {
    /// Reconstruct s, then classify (the default).
    Post,
    /// Classify every node, then reconstruct the premultiplied (α·rgb, α); nearest and
    /// trilinear only (cubic filters reconstruct trilinearly here).
    Pre,
    /// Composite mode: each segment's colour and opacity from the classifier's
    /// pre-integration table at (s_front, s_back), the reconstructed s at the segment's two
    /// ends ([`crate::preintegration`]). A classifier without a table classifies as `Post`.
    PreIntegrated,
}

impl Classification {
    /// The CLI names, in order: post, pre, preintegrated.
    pub const NAMES: [&'static str; 3] = ["post", "pre", "preintegrated"];

    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Classification::Post => "post",
            Classification::Pre => "pre",
            Classification::PreIntegrated => "preintegrated",
        }
    }

    /// Parses a CLI name.
    pub fn from_name(name: &str) -> Option<Classification> {
        match name {
            "post" => Some(Classification::Post),
            "pre" => Some(Classification::Pre),
            "preintegrated" => Some(Classification::PreIntegrated),
            _ => None,
        }
    }
}

/// The precision of the compositing buffer (C and A between composite steps).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Buffer {
    /// f32: no rounding between steps.
    F32,
    /// 8 bits per channel: C and A are rounded to multiples of 1/255 after every step, as an
    /// Rgba8Unorm framebuffer does, so low opacities accumulate error (lesson 8).
    U8,
}

/// Rounds to the nearest multiple of 1/255 (an 8-bit channel), clamped to [0, 1].
#[inline]
pub fn round_u8(v: f32) -> f32 {
    (v.clamp(0.0, 1.0) * 255.0).round() / 255.0
}

/// Early termination's default A_max: a pixel then differs from the full integral by at most
/// 0.01 per channel.
pub const DEFAULT_EARLY_TERMINATION: f32 = 0.99;

/// The smallest step, in units of Δ₀. A smaller one — zero, negative or NaN included — is
/// raised to it ([`RenderSettings::step_len`]), so that every ray ends; the CLI refuses steps
/// below it. A huge step (∞ included) is allowed: each ray is then one segment.
pub const MIN_STEP: f32 = 1e-3;

impl Default for RenderSettings {
    /// Step 0.5, trilinear, left rule, black background, composite front to back with early
    /// termination at 0.99, no jitter, no shading (central differences, guard on when shading
    /// is turned on), no gradient opacity, grey scalar modes, 12 bisections per crossing.
    fn default() -> RenderSettings {
        RenderSettings {
            step: 0.5,
            filter: Filter::Trilinear,
            rule: Rule::Left,
            background: Vec3::ZERO,
            mode: Mode::Composite,
            order: Order::FrontToBack,
            early_termination: DEFAULT_EARLY_TERMINATION,
            jitter: None,
            shading: None,
            gradient: GradientSettings::default(),
            gradient_guard: true,
            highlight_guarded: false,
            gradient_opacity: None,
            scalar_colour: ScalarColour::Grey,
            bisections: 12,
            classification: Classification::Post,
            opacity_correction: true,
            buffer: Buffer::F32,
            planes: None,
            clip: crate::clipping::Clip::default(),
            shadows: false,
        }
    }
}

impl RenderSettings {
    /// The segment length Δ in world units for a grid whose smallest spacing is `delta0`:
    /// `step`·Δ₀ with the step raised to at least [`MIN_STEP`].
    pub fn step_len(&self, delta0: f32) -> f32 {
        self.step.max(MIN_STEP) * delta0
    }

    /// Why the GPU texture slicer (lesson 7) cannot draw these settings on `slicing`'s planes,
    /// or `None` if it can: it composites only, without jitter or gradient opacity, through
    /// the nearest or trilinear filter; the 3-D slicer also shades post-classified samples
    /// (Phong with the guard on, central or forward differences through the render's filter)
    /// and, with shadows, slices half-angle planes (lesson 11).
    pub fn slicer_limitation(&self, slicing: crate::slicing::Slicing) -> Option<&'static str> {
        use crate::gradient::Estimator;
        if self.mode != Mode::Composite
            || self.jitter.is_some()
            || self.gradient_opacity.is_some()
        {
            Some("renders composite mode only, without jitter or gradient opacity")
        } else if self.buffer != Buffer::F32 || !self.opacity_correction {
            Some(
                "composites with opacity correction into a float target (its 8-bit target is --gpu-target 8bit)",
            )
        } else if !matches!(self.filter, Filter::Nearest | Filter::Trilinear) {
            Some("reconstructs with the nearest or trilinear filter only")
        } else if self.clip.cap {
            Some("clips but draws no cap (the CPU draws capped slices)")
        } else if self.shading.is_none() {
            None
        } else if slicing == crate::slicing::Slicing::AxisAligned {
            Some("does not shade: --shading phong (and --shadows) slice 3-D textures (gpu-3d)")
        } else if self.classification != Classification::Post {
            Some("shades post-classified slices only (--classification post)")
        } else if self.gradient.estimator == Estimator::Sobel {
            Some("shades with central or forward differences, not --gradient sobel")
        } else if self.gradient.filter != self.filter {
            Some("shades with gradients reconstructed by the render's own filter only")
        } else if !self.gradient_guard || self.highlight_guarded {
            Some("shades with the zero-gradient guard on, unhighlighted")
        } else {
            None
        }
    }

    /// The flag that names what the GPU ray caster (`--backend gpu-raycast`,
    /// `gpu::raycast`) does not draw in these settings, or `None` where it draws them all.
    /// It is here, beside [`RenderSettings::slicer_limitation`], so that a build without
    /// the GPU refuses the same flags with the same words.
    pub fn raycaster_limitation(&self) -> Option<&'static str> {
        let cubic = |f: Filter| !matches!(f, Filter::Nearest | Filter::Trilinear);
        let gradients = self.shading.is_some() || self.gradient_opacity.is_some();
        if cubic(self.filter) {
            Some("--filter other than nearest and trilinear")
        } else if gradients && cubic(self.gradient.filter) {
            Some("a gradient filter other than nearest and trilinear")
        } else if self.buffer != Buffer::F32 {
            Some("--buffer u8")
        } else if self.planes.is_some() {
            Some("--sampling view-planes or axis-planes")
        } else if self.shadows && self.shading.is_some() {
            Some("--shadows")
        } else {
            None
        }
    }
}

/// A linear-RGB image; row 0 is the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major pixels, linear RGB (not clamped).
    pub pixels: Vec<Vec3>,
}

impl Image {
    /// The pixel at column x, row y.
    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        self.pixels[(y * self.width + x) as usize]
    }

    /// 8-bit RGB: round(255·clamp(C, 0, 1)) per channel, no gamma.
    pub fn to_rgb8(&self) -> image::RgbImage {
        let mut out = image::RgbImage::new(self.width, self.height);
        for (p, c) in out.pixels_mut().zip(&self.pixels) {
            let q = |v: f32| (255.0 * v.clamp(0.0, 1.0)).round() as u8;
            *p = image::Rgb([q(c.x), q(c.y), q(c.z)]);
        }
        out
    }

    /// Writes the image as an RGB PNG (see [`Image::to_rgb8`]).
    pub fn save_png(&self, path: &Path) -> Result<(), image::ImageError> {
        self.to_rgb8()
            .save_with_format(path, image::ImageFormat::Png)
    }

    /// A 64-bit FNV-1a hash of the 8-bit RGB image (what the PNG stores): equal images hash
    /// equally, so a benchmark row can show that two runs drew the same thing.
    pub fn checksum(&self) -> u64 {
        self.to_rgb8()
            .as_raw()
            .iter()
            .fold(0xcbf29ce484222325u64, |h, &b| {
                (h ^ b as u64).wrapping_mul(0x100000001b3)
            })
    }

    /// The mean squared error against `reference` over the RGB channels, each clamped to
    /// [0, 1] as the PNG shows them; `None` if the sizes differ or the image is empty.
    pub fn mse(&self, reference: &Image) -> Option<f64> {
        if (self.width, self.height) != (reference.width, reference.height)
            || self.pixels.is_empty()
        {
            return None;
        }
        let sum: f64 = self
            .pixels
            .iter()
            .zip(&reference.pixels)
            .map(|(a, b)| {
                let d = a.clamp(Vec3::ZERO, Vec3::ONE) - b.clamp(Vec3::ZERO, Vec3::ONE);
                d.length_squared() as f64
            })
            .sum();
        Some(sum / (3 * self.pixels.len()) as f64)
    }

    /// The peak signal-to-noise ratio against `reference` in dB, peak 1:
    /// PSNR = 10·log₁₀(1 / MSE) ([`Image::mse`]); infinite for identical images, `None` if
    /// the sizes differ.
    pub fn psnr(&self, reference: &Image) -> Option<f64> {
        self.mse(reference).map(|mse| -10.0 * mse.log10())
    }

    /// The largest |self − other| of any channel of any pixel (unclamped: what the renderer
    /// computed, not what the PNG shows); `None` if the sizes differ.
    pub fn max_difference(&self, other: &Image) -> Option<f32> {
        ((self.width, self.height) == (other.width, other.height)).then(|| {
            self.pixels
                .iter()
                .zip(&other.pixels)
                .map(|(a, b)| (*a - *b).abs().max_element())
                .fold(0.0, f32::max)
        })
    }

    /// The per-channel |self − other| of every pixel, in units of 1/255 (unclamped): their
    /// mean, 99th percentile and maximum, the statistics the CPU/GPU parity tolerances are
    /// stated in; `None` if the sizes differ or the images are empty.
    pub fn difference_stats(&self, other: &Image) -> Option<DifferenceStats> {
        if (self.width, self.height) != (other.width, other.height) || self.pixels.is_empty() {
            return None;
        }
        let mut d: Vec<f32> = self
            .pixels
            .iter()
            .zip(&other.pixels)
            .flat_map(|(a, b)| (*a - *b).abs().to_array())
            .map(|v| v * 255.0)
            .collect();
        let mean = d.iter().sum::<f32>() / d.len() as f32;
        d.sort_by(f32::total_cmp);
        Some(DifferenceStats {
            mean,
            p99: d[d.len() * 99 / 100],
            max: d[d.len() - 1],
        })
    }

    /// |self − other| per channel times `gain` (so small differences show), clamped to
    /// [0, 1]; `None` if the sizes differ.
    pub fn difference(&self, other: &Image, gain: f32) -> Option<Image> {
        if (self.width, self.height) != (other.width, other.height) {
            return None;
        }
        let pixels = self
            .pixels
            .iter()
            .zip(&other.pixels)
            .map(|(a, b)| {
                let d = a.clamp(Vec3::ZERO, Vec3::ONE) - b.clamp(Vec3::ZERO, Vec3::ONE);
                (d.abs() * gain).min(Vec3::ONE)
            })
            .collect();
        Some(Image {
            width: self.width,
            height: self.height,
            pixels,
        })
    }
}

/// Counts of what a render did, for `--help`'s promise of samples per second.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RenderStats {
    /// Rays cast (pixels).
    pub rays: u64,
    /// Samples taken along all rays.
    pub samples: u64,
}

/// What one ray produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayResult {
    /// The pixel colour, background included, linear RGB.
    pub colour: Vec3,
    /// Samples taken (reconstructions of s along the ray, refinements excluded).
    pub samples: u32,
    /// Threshold modes: the distance from the ray's origin to the first crossing.
    pub hit: Option<f32>,
}

/// Where a shaded sample's light transmittance T_L comes from ([`crate::shadows`]).
#[derive(Clone, Copy)]
enum Shadow<'a> {
    /// No shadows: T_L = 1.
    Off,
    /// The light volume swept once for the frame.
    Volume(&'a LightVolume),
    /// An exact shadow ray per sample (one ray alone has no frame to sweep for).
    Exact,
}

/// What classifies a frame's samples: the field, the classifier and the settings (shared
/// across threads, where a [`Sampler`] is one ray's).
struct Classifying<'a, C: ClassifyGradient> {
    field: &'a ScalarField,
    tf: &'a C,
    settings: &'a RenderSettings,
}

impl<C: ClassifyGradient> Classifying<'_, C> {
    /// Voxel coordinates of a sample; plane sampling of an axis-aligned stack snaps onto the
    /// nearest data slice.
    #[inline]
    fn voxel(&self, p_world: Vec3) -> Vec3 {
        let mut p = self.field.grid().voxel_from_world(p_world);
        if let Some(axis) = self.settings.planes.and_then(|planes| planes.snap_axis) {
            p[axis] = (p[axis] + 0.5).floor();
        }
        p
    }

    /// The classifier's RGBA for s at voxel position `p`: by s alone, or for a 2-D TF by s
    /// and the gradient magnitude there.
    #[inline]
    fn classify(&self, s: f32, p: Vec3) -> Vec4 {
        match self.tf.by_gradient() {
            Some(tf2d) => tf2d.classify_gradient(
                s,
                crate::tf2d::gradient_per_delta0(self.field, p, &self.settings.gradient),
            ),
            None => self.tf.classify(s),
        }
    }

    /// Non-premultiplied RGBA at a sample at world point `p_world`, post- or pre-classified.
    #[inline]
    fn rgba(&self, p_world: Vec3) -> Vec4 {
        self.rgba_at(self.voxel(p_world))
    }

    /// [`Classifying::rgba`] at voxel position `p`, which no plane sampling moves.
    #[inline]
    fn rgba_at(&self, p: Vec3) -> Vec4 {
        match (self.settings.classification, self.settings.filter) {
            (Classification::Post | Classification::PreIntegrated, filter) => {
                self.classify(filter.sample(self.field, p), p)
            }
            (Classification::Pre, Filter::Nearest) => {
                let node = (p + Vec3::splat(0.5)).floor();
                self.classify(Filter::Nearest.sample(self.field, p), node)
            }
            (Classification::Pre, _) => {
                // Classify the cell's corners (a 2-D TF with each node's own gradient),
                // premultiply, interpolate each channel.
                let (c, f) = cell_corners(self.field, p);
                let nodes = crate::reconstruction::cell_nodes(self.field, p);
                let pre: [Vec4; 8] = std::array::from_fn(|k| {
                    let v = self.classify(c[k], nodes[k]);
                    (v.truncate() * v.w).extend(v.w)
                });
                let ch = |i: usize| trilinear(&pre.map(|v| v[i]), f);
                let (r, g, b, a) = (ch(0), ch(1), ch(2), ch(3));
                if a > 0.0 {
                    Vec4::new(r / a, g / a, b / a, a)
                } else {
                    Vec4::ZERO
                }
            }
        }
    }
}

/// The per-sample context shared by the modes.
struct Sampler<'a, C: ClassifyGradient> {
    field: &'a ScalarField,
    tf: &'a C,
    settings: &'a RenderSettings,
    to_eye: Vec3,
    delta0: f32,
    /// The field's zero-gradient guard ([`crate::gradient::zero_gradient`]).
    zero_gradient: f32,
    /// Set when the zero-gradient guard kept a sample's unshaded colour.
    guarded: std::cell::Cell<bool>,
    /// The light transmittance's source.
    shadow: Shadow<'a>,
}

impl<C: ClassifyGradient> Sampler<'_, C> {
    #[inline]
    fn s(&self, p_world: Vec3) -> f32 {
        let g = self.field.grid();
        self.settings
            .filter
            .sample(self.field, g.voxel_from_world(p_world))
    }

    /// The classification of this sampler's frame.
    #[inline]
    fn classifying(&self) -> Classifying<'_, C> {
        Classifying {
            field: self.field,
            tf: self.tf,
            settings: self.settings,
        }
    }

    /// Voxel coordinates of a sample ([`Classifying::voxel`]).
    #[inline]
    fn voxel(&self, p_world: Vec3) -> Vec3 {
        self.classifying().voxel(p_world)
    }

    /// The classifier's RGBA for s at voxel position `p` ([`Classifying::classify`]).
    #[inline]
    fn classify(&self, s: f32, p: Vec3) -> Vec4 {
        self.classifying().classify(s, p)
    }

    /// Non-premultiplied RGBA at a sample ([`Classifying::rgba`]).
    #[inline]
    fn rgba(&self, p_world: Vec3) -> Vec4 {
        self.classifying().rgba(p_world)
    }

    /// Shades `rgb` at `p_world` if shading is on. `Err(())` marks a zero gradient met with
    /// the guard off.
    #[inline]
    fn shade(&self, rgb: Vec3, p_world: Vec3) -> Result<Vec3, ()> {
        let Some(shading) = &self.settings.shading else {
            return Ok(rgb);
        };
        let g = self.field.grid();
        let grad = gradient(
            self.field,
            g.voxel_from_world(p_world),
            &self.settings.gradient,
        );
        let to_light = shading.light.to_light(self.to_eye);
        match normal(grad, self.zero_gradient) {
            Some(n) => Ok(match self.light_transmittance(p_world, to_light) {
                None => shading.phong.shade(rgb, n, to_light, self.to_eye),
                Some(t) => shadows::shade(&shading.phong, rgb, n, to_light, self.to_eye, t),
            }),
            None if self.settings.gradient_guard => {
                self.guarded.set(true);
                Ok(rgb)
            }
            None => Err(()),
        }
    }

    /// T_L at `p_world` for a light along `to_light`, or `None` without shadows.
    fn light_transmittance(&self, p_world: Vec3, to_light: Vec3) -> Option<f32> {
        match self.shadow {
            Shadow::Off => None,
            Shadow::Volume(v) => {
                Some(v.transmittance(self.field.grid().voxel_from_world(p_world)))
            }
            Shadow::Exact => {
                let grid = self.field.grid();
                // The light's path is classified where it runs, as the sweep classifies it.
                let classifying = self.classifying();
                let k_at = |q: Vec3| {
                    let alpha = classifying.rgba_at(grid.voxel_from_world(q)).w;
                    shadows::extinction(alpha, self.delta0)
                };
                Some(shadows::exact_transmittance(
                    grid,
                    p_world,
                    to_light,
                    EXACT_SHADOW_STEP * self.delta0,
                    k_at,
                ))
            }
        }
    }

    /// The classified, shaded, opacity-corrected sample of a segment: (c = α_Δ·rgb, α_Δ).
    #[inline]
    fn segment(&self, p_world: Vec3, seg_len: f32) -> Result<Option<(Vec3, f32)>, ()> {
        let rgba = self.rgba(p_world);
        let mut alpha = rgba.w;
        if alpha <= 0.0 {
            return Ok(None);
        }
        // ANCHOR: gradient_opacity
        // Levoy's boundary emphasis: α scaled by the gradient's magnitude per Δ₀ over G.
        if let Some(g_ref) = self.settings.gradient_opacity {
            let g = self.field.grid();
            let grad = gradient(
                self.field,
                g.voxel_from_world(p_world),
                &self.settings.gradient,
            );
            alpha *= (grad.length() * self.delta0 / g_ref).min(1.0);
        }
        // ANCHOR_END: gradient_opacity
        let rgb = self.shade(rgba.truncate(), p_world)?;
        let alpha = if self.settings.opacity_correction {
            opacity_correction(alpha, seg_len, self.delta0)
        } else {
            alpha
        };
        Ok(Some((rgb * alpha, alpha)))
    }

    /// The pre-integrated segment from `front` to `back` (world points, `seg_len` apart):
    /// the table's (C, α) at the reconstructed s of both ends, corrected for the length
    /// (unless opacity correction is off); shading, if on, shades C/α with the normal at the
    /// segment's middle. `Err(())` as for [`Sampler::shade`].
    #[inline]
    fn preintegrated(
        &self,
        table: &crate::preintegration::PreIntegrated,
        front: Vec3,
        back: Vec3,
        seg_len: f32,
    ) -> Result<Option<(Vec3, f32)>, ()> {
        let len = if self.settings.opacity_correction {
            seg_len / self.delta0
        } else {
            table.length()
        };
        let s_at = |p: Vec3| self.settings.filter.sample(self.field, self.voxel(p));
        let (c, alpha) = table.segment(s_at(front), s_at(back), len);
        if alpha <= 0.0 {
            return Ok(None);
        }
        if self.settings.shading.is_none() {
            return Ok(Some((c, alpha)));
        }
        let rgb = self.shade(c / alpha, 0.5 * (front + back))?;
        Ok(Some((rgb * alpha, alpha)))
    }

    /// The composite sample of the segment starting `start` from `entry` along `dir`, `len`
    /// long: pre-integrated over the whole segment when a table is given, else one sample
    /// where the rule says.
    #[inline]
    fn composite_segment(
        &self,
        table: Option<&crate::preintegration::PreIntegrated>,
        entry: Vec3,
        dir: Vec3,
        start: f32,
        len: f32,
    ) -> Result<Option<(Vec3, f32)>, ()> {
        match table {
            Some(t) => {
                self.preintegrated(t, entry + dir * start, entry + dir * (start + len), len)
            }
            None => self.segment(
                entry + dir * (start + self.settings.rule.offset() as f32 * len),
                len,
            ),
        }
    }

    /// One front-to-back step into `acc`, rounded to 8 bits if the buffer is.
    #[inline]
    fn blend(&self, acc: &mut Accumulator, c: Vec3, alpha: f32) {
        acc.front_to_back(c, alpha);
        if self.settings.buffer == Buffer::U8 {
            acc.c = acc.c.map(round_u8);
            acc.a = round_u8(acc.a);
        }
    }

    /// One back-to-front step over `behind`, rounded to 8 bits if the buffer is.
    #[inline]
    fn blend_over(&self, behind: Vec3, c: Vec3, alpha: f32) -> Vec3 {
        let out = back_to_front(behind, c, alpha);
        match self.settings.buffer {
            Buffer::U8 => out.map(round_u8),
            Buffer::F32 => out,
        }
    }
}

/// A ray's pixel from its composited `colour`: [`GUARD_WARNING`] where the guard was off and
/// a sample needed it (`guard_hit`), halfway to it where the guard acted and `highlight` asks
/// to show it ([`RenderSettings::highlight_guarded`]), else the colour. The reference and
/// the fast path both end their rays here.
#[inline]
pub(crate) fn guard_pixel(colour: Vec3, guard_hit: bool, highlight: bool) -> Vec3 {
    if guard_hit {
        GUARD_WARNING
    } else if highlight {
        colour.lerp(GUARD_WARNING, 0.5)
    } else {
        colour
    }
}

/// The step of an exact shadow ray, in units of Δ₀ (a quarter: the midpoint rule's error is
/// then far below the light volume's, which the tests compare it with).
pub const EXACT_SHADOW_STEP: f32 = 0.25;

/// Integrates one ray through the field, as [`render`] does for each pixel; with shadows,
/// each shaded sample's light transmittance comes from an exact shadow ray (one ray has no
/// frame to sweep a light volume for).
pub fn cast_ray(
    field: &ScalarField,
    tf: &impl ClassifyGradient,
    ray: &Ray,
    settings: &RenderSettings,
    offset: f32,
) -> RayResult {
    trace(field, tf, ray, settings, offset, exact_shadows(settings))
}

/// Exact shadow rays where shadows are on (with shading), else none.
fn exact_shadows(settings: &RenderSettings) -> Shadow<'static> {
    if settings.shadows && settings.shading.is_some() {
        Shadow::Exact
    } else {
        Shadow::Off
    }
}

// ANCHOR: cast_ray
/// Integrates one ray through the field. The interval inside the box is cut into segments
/// ([`Segments`]: length Δ, the first ending at `offset`·Δ, the last shorter), each sampled
/// once where the rule says; composite mode classifies, shades, corrects each sample's opacity
/// for its own length and composites it; the other modes reduce the samples as [`Mode`] says.
///
/// Long because every mode shares the one walk over the segments: side by side, the modes
/// differ only in what they do with a sample.
fn trace(
    field: &ScalarField,
    tf: &impl ClassifyGradient,
    ray: &Ray,
    settings: &RenderSettings,
    offset: f32,
    shadow: Shadow,
) -> RayResult {
    let grid = field.grid();
    let (lo, hi) = (Vec3::ZERO, grid.box_max());
    let background = settings.background;
    // Plane sampling sees the box grown as the slicer's proxy polygons are.
    let grow = if settings.planes.is_some() {
        Vec3::splat(FACE_MARGIN * grid.delta0())
    } else {
        Vec3::ZERO
    };
    let Some((t_entry, t_exit)) = ray.box_interval(lo - grow, hi + grow) else {
        return RayResult {
            colour: background,
            samples: 0,
            hit: None,
        };
    };
    // Clipping (the crop box, the plane) cuts the interval analytically (no clip keeps it).
    let Some(kept) = settings.clip.interval(grid, ray, (t_entry, t_exit), grow.x) else {
        return RayResult {
            colour: background,
            samples: 0,
            hit: None,
        };
    };
    let (t_entry, t_exit) = (kept.t_entry, kept.t_exit);
    let cap = kept.through_plane && settings.clip.cap;
    let delta0 = grid.delta0();
    let segments = Segments::new(t_exit - t_entry, settings.step_len(delta0), offset);
    // Clamp the entry point onto the box so that rays along an axis start exactly on a face.
    let entry = (ray.origin + ray.dir * t_entry).clamp(lo, hi);
    let sampler = Sampler {
        field,
        tf,
        settings,
        to_eye: -ray.dir,
        delta0,
        zero_gradient: crate::gradient::zero_gradient(field),
        guarded: Default::default(),
        shadow,
    };
    // The cap: a ray entering through the clipping plane meets the cut face first, painted
    // opaque with the TF's colour of s there wherever the TF is not transparent.
    if cap && settings.mode == Mode::Composite {
        let rgba = sampler.classify(sampler.s(entry), grid.voxel_from_world(entry));
        if rgba.w > 0.0 {
            return RayResult {
                colour: rgba.truncate(),
                samples: 1,
                hit: None,
            };
        }
    }
    let pixel = |colour: Vec3, guard_hit: bool| {
        guard_pixel(
            colour,
            guard_hit,
            settings.highlight_guarded && sampler.guarded.get(),
        )
    };
    let at = |i: u32| {
        let (start, len) = segments.get(i);
        (
            entry + ray.dir * (start + settings.rule.offset() as f32 * len),
            len,
        )
    };
    let n = segments.len();
    let mut taken = n;
    let mut guard_hit = false;
    let table = tf
        .preintegrated()
        .filter(|_| settings.classification == Classification::PreIntegrated);
    // Absorption multiplies transmittances, which commute: it always runs front to back, with
    // composite's accumulator, and keeps only the accumulated opacity.
    let absorption = settings.mode == Mode::Absorption;
    let order = if absorption {
        Order::FrontToBack
    } else {
        settings.order
    };
    let finish = |acc: &Accumulator| {
        if absorption {
            background * (1.0 - acc.a)
        } else {
            acc.finish(background)
        }
    };
    let colour = match settings.mode {
        Mode::Composite | Mode::Absorption if settings.planes.is_some() => {
            let planes = settings.planes.expect("checked");
            let denom = ray.dir.dot(planes.normal);
            // The ray's crossings with the planes inside the box, front to back.
            let mut hits = Vec::new();
            if denom.abs() > 1e-6 {
                let seg_len = planes.spacing / denom.abs();
                for k in 0..planes.count {
                    let t = (planes.offset(k) - ray.origin.dot(planes.normal)) / denom;
                    if t >= t_entry - 1e-5 && t <= t_exit + 1e-5 {
                        hits.push((ray.origin + ray.dir * t, seg_len * planes.weight(k)));
                    }
                }
            }
            if order == Order::BackToFront {
                hits.reverse();
            }
            taken = hits.len() as u32;
            let mut acc = Accumulator::default();
            let mut c_dst = background;
            for (p, seg_len) in hits {
                // Pre-integrated: the slab from this plane to the next along the ray.
                match sampler.composite_segment(table, p, ray.dir, 0.0, seg_len) {
                    Ok(Some((c, alpha))) => match order {
                        Order::FrontToBack => sampler.blend(&mut acc, c, alpha),
                        Order::BackToFront => c_dst = sampler.blend_over(c_dst, c, alpha),
                    },
                    Ok(None) => {}
                    Err(()) => guard_hit = true,
                }
            }
            match order {
                Order::FrontToBack => finish(&acc),
                Order::BackToFront => c_dst,
            }
        }
        Mode::Composite | Mode::Absorption => match order {
            Order::FrontToBack => {
                let mut acc = Accumulator::default();
                for i in 0..n {
                    let (start, len) = segments.get(i);
                    match sampler.composite_segment(table, entry, ray.dir, start, len) {
                        Ok(Some((c, alpha))) => sampler.blend(&mut acc, c, alpha),
                        Ok(None) => {}
                        Err(()) => guard_hit = true,
                    }
                    if acc.a >= settings.early_termination {
                        taken = i + 1;
                        break;
                    }
                }
                finish(&acc)
            }
            Order::BackToFront => {
                let mut c_dst = background;
                for i in (0..n).rev() {
                    let (start, len) = segments.get(i);
                    match sampler.composite_segment(table, entry, ray.dir, start, len) {
                        Ok(Some((c, alpha))) => c_dst = sampler.blend_over(c_dst, c, alpha),
                        Ok(None) => {}
                        Err(()) => guard_hit = true,
                    }
                }
                c_dst
            }
        },
        Mode::Mip | Mode::Minip | Mode::Average | Mode::Additive => {
            let (mut max, mut min, mut sum, mut weight) =
                (f32::NEG_INFINITY, f32::INFINITY, 0.0, 0.0);
            let visit: Box<dyn Iterator<Item = u32>> = match settings.order {
                Order::FrontToBack => Box::new(0..n),
                Order::BackToFront => Box::new((0..n).rev()),
            };
            let mut extreme = |s: f32| {
                if !s.is_nan() {
                    (max, min) = (max.max(s), min.min(s));
                }
            };
            for i in visit {
                let (p, len) = at(i);
                let s = sampler.s(p);
                // MIP and MinIP also see every segment boundary, the exit included, so that
                // the extremes of nodes on the ray are never missed and the samples of
                // average and additive are a subset of theirs.
                if settings.rule != Rule::Left {
                    extreme(sampler.s(entry + ray.dir * segments.get(i).0));
                    taken += 1;
                }
                if i + 1 == n && settings.rule != Rule::Right {
                    extreme(sampler.s(entry + ray.dir * segments.length));
                    taken += 1;
                }
                if s.is_nan() {
                    continue; // empty voxels take no part
                }
                extreme(s);
                (sum, weight) = (sum + s * len, weight + len);
            }
            if max == f32::NEG_INFINITY {
                background
            } else {
                let v = match settings.mode {
                    Mode::Mip => max,
                    Mode::Minip => min,
                    Mode::Average if weight > 0.0 => sum / weight,
                    Mode::Average => max, // a ray of zero length: its one sample
                    _ => sum / hi.length().max(f32::MIN_POSITIVE),
                };
                // A cubic filter's lobes (and an interpolation's last rounding) can take s a
                // little outside [0, 1]; a grey pixel is clamped onto the displayable range.
                match settings.scalar_colour {
                    ScalarColour::Grey => Vec3::splat(v.clamp(0.0, 1.0)),
                    ScalarColour::Tf => tf.classify(v).truncate(),
                }
            }
        }
        Mode::Threshold { iso } | Mode::ThresholdAccumulate { iso } => {
            let accumulate = matches!(settings.mode, Mode::ThresholdAccumulate { .. });
            let rgba = match settings.scalar_colour {
                ScalarColour::Tf => tf.classify(iso),
                ScalarColour::Grey => Vec4::ONE,
            };
            let mut acc = Accumulator::default();
            let mut prev: Option<(f32, f32)> = None; // (distance from entry, s)
            let mut first_hit = None;
            taken = 0;
            for i in 0..n {
                taken = i + 1;
                let (p, _) = at(i);
                let d = (p - entry).length();
                let s = sampler.s(p);
                if s.is_nan() {
                    prev = None;
                    continue;
                }
                if let Some((d0, s0)) = prev
                    && (s0 < iso) != (s < iso)
                {
                    let s_at = |d| sampler.s(entry + ray.dir * d);
                    let d_hit =
                        refine_crossing(s_at, iso, (d0, s0), (d, s), settings.bisections);
                    let p_hit = entry + ray.dir * d_hit;
                    first_hit.get_or_insert(t_entry + d_hit);
                    let rgb = match sampler.shade(rgba.truncate(), p_hit) {
                        Ok(rgb) => rgb,
                        Err(()) => {
                            guard_hit = true;
                            rgba.truncate()
                        }
                    };
                    let alpha = if accumulate { rgba.w } else { 1.0 };
                    acc.front_to_back(rgb * alpha, alpha);
                    if !accumulate || acc.a >= settings.early_termination {
                        break;
                    }
                }
                prev = Some((d, s));
            }
            return RayResult {
                colour: pixel(acc.finish(background), guard_hit),
                samples: taken,
                hit: first_hit,
            };
        }
    };
    RayResult {
        colour: pixel(colour, guard_hit),
        samples: taken,
        hit: None,
    }
}
// ANCHOR_END: cast_ray

/// One sample of [`probe_ray`]: what the ray saw there and what it had accumulated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbeSample {
    /// Distance t from the ray's origin, world units.
    pub t: f32,
    /// The reconstructed scalar s (NaN in empty voxels).
    pub s: f32,
    /// The sample's opacity α_Δ, classified and corrected for its segment's length (0 where
    /// the sample was dropped).
    pub alpha: f32,
    /// The accumulated colour C after this sample (premultiplied, background excluded).
    pub colour: Vec3,
    /// The accumulated opacity A after this sample.
    pub opacity: f32,
    /// Shading found no normal here and the zero-gradient guard is off.
    pub no_normal: bool,
}

/// The composite integral of one ray, sample by sample, for the viewer's ray probe: the
/// segments of [`cast_ray`] (same rule, offset, classification and shading) composited front
/// to back without early termination, so the plot shows the whole ray. Its last sample's
/// C + (1 − A)·I₀ is `cast_ray`'s colour with early termination off. Plane sampling is
/// ignored (the probe walks segments); an empty list means the ray misses the box.
pub fn probe_ray(
    field: &ScalarField,
    tf: &impl ClassifyGradient,
    ray: &Ray,
    settings: &RenderSettings,
    offset: f32,
) -> Vec<ProbeSample> {
    let grid = field.grid();
    let (lo, hi) = (Vec3::ZERO, grid.box_max());
    let Some((t_entry, t_exit)) = ray.box_interval(lo, hi) else {
        return Vec::new();
    };
    let Some(kept) = settings.clip.interval(grid, ray, (t_entry, t_exit), 0.0) else {
        return Vec::new();
    };
    let (t_entry, t_exit) = (kept.t_entry, kept.t_exit);
    let delta0 = grid.delta0();
    let segments = Segments::new(t_exit - t_entry, settings.step_len(delta0), offset);
    let entry = (ray.origin + ray.dir * t_entry).clamp(lo, hi);
    let settings = RenderSettings {
        planes: None,
        ..*settings
    };
    let sampler = Sampler {
        field,
        tf,
        settings: &settings,
        to_eye: -ray.dir,
        delta0,
        zero_gradient: crate::gradient::zero_gradient(field),
        guarded: Default::default(),
        shadow: exact_shadows(&settings),
    };
    let table = tf
        .preintegrated()
        .filter(|_| settings.classification == Classification::PreIntegrated);
    let mut acc = Accumulator::default();
    (0..segments.len())
        .map(|i| {
            let (start, len) = segments.get(i);
            let d = start + settings.rule.offset() as f32 * len;
            let p = entry + ray.dir * d;
            let (alpha, no_normal) =
                match sampler.composite_segment(table, entry, ray.dir, start, len) {
                    Ok(Some((c, alpha))) => {
                        sampler.blend(&mut acc, c, alpha);
                        (alpha, false)
                    }
                    Ok(None) => (0.0, false),
                    Err(()) => (0.0, true),
                };
            ProbeSample {
                t: t_entry + d,
                s: sampler.s(p),
                alpha,
                colour: acc.c,
                opacity: acc.a,
                no_normal,
            }
        })
        .collect()
}

/// Refines a crossing of `iso` between two bracketing samples (distance, s) by `bisections`
/// bisection steps on the reconstructed field (each halves the bracket), then interpolates
/// linearly inside the last bracket. With 0 there is no refinement: the crossing is the first
/// sample that meets the threshold, `b` (the lecture's plain threshold).
pub fn refine_crossing(
    s_at: impl Fn(f32) -> f32,
    iso: f32,
    a: (f32, f32),
    b: (f32, f32),
    bisections: u32,
) -> f32 {
    if bisections == 0 {
        return b.0;
    }
    let (mut a, mut b) = (a, b);
    for _ in 0..bisections {
        let m = 0.5 * (a.0 + b.0);
        let sm = s_at(m);
        if sm.is_nan() {
            break;
        }
        if (a.1 < iso) != (sm < iso) {
            b = (m, sm)
        } else {
            a = (m, sm)
        }
    }
    let t = if b.1 != a.1 {
        ((iso - a.1) / (b.1 - a.1)).clamp(0.0, 1.0)
    } else {
        0.5
    };
    a.0 + t * (b.0 - a.0)
}

/// How many rays an image takes per pixel (lesson 8, "insufficient number of rays").
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RaySampling {
    /// One ray through each pixel centre.
    PerPixel,
    /// k×k rays per pixel (k ≥ 2) at the sub-pixel centres, averaged (a box filter):
    /// supersampling.
    Supersample(u32),
    /// Fewer rays than pixels: a ray grid `scale` ∈ (0, 1) times the image's (at least 1×1),
    /// each pixel showing its nearest ray, so the missing rays show as blocks.
    Scale(f32),
}

impl RaySampling {
    /// From the CLI's `--supersample K` and `--image-scale F`; `None` if both change the
    /// sampling, K is 0, or F is outside (0, 1].
    pub fn from_flags(supersample: u32, image_scale: f32) -> Option<RaySampling> {
        match (supersample, image_scale) {
            (0, _) => None,
            (_, f) if !(f > 0.0 && f <= 1.0) => None,
            (1, 1.0) => Some(RaySampling::PerPixel),
            (1, f) => Some(RaySampling::Scale(f)),
            (k, 1.0) => Some(RaySampling::Supersample(k)),
            _ => None,
        }
    }
}

impl RaySampling {
    /// The camera of the rays for the image of `camera`: the same view with k× the pixels
    /// (supersampling) or `scale`× (rounded, at least one).
    pub fn ray_camera(self, camera: &Camera) -> Camera {
        let (w, h) = (camera.width, camera.height);
        let (rw, rh) = match self {
            RaySampling::PerPixel | RaySampling::Supersample(0 | 1) => (w, h),
            RaySampling::Supersample(k) => (w * k, h * k),
            RaySampling::Scale(f) => (
                ((w as f32 * f).round() as u32).max(1),
                ((h as f32 * f).round() as u32).max(1),
            ),
        };
        camera.with_resolution(rw, rh).expect("a non-empty image")
    }

    /// The `width`×`height` image from the rays' image `rays` (made with
    /// [`RaySampling::ray_camera`]): k×k blocks averaged (a box filter), or each pixel the
    /// ray whose coarse pixel covers its centre.
    pub fn resolve(self, rays: &Image, width: u32, height: u32) -> Image {
        let (rw, rh) = (rays.width, rays.height);
        let mut pixels = Vec::with_capacity((width * height) as usize);
        for y in 0..height {
            for x in 0..width {
                pixels.push(match self {
                    RaySampling::Supersample(k) if k > 1 => {
                        let mut sum = Vec3::ZERO;
                        for dy in 0..k {
                            for dx in 0..k {
                                sum += rays.get(x * k + dx, y * k + dy);
                            }
                        }
                        sum / (k * k) as f32
                    }
                    _ => {
                        let cx =
                            (((x as f32 + 0.5) * rw as f32 / width as f32) as u32).min(rw - 1);
                        let cy =
                            (((y as f32 + 0.5) * rh as f32 / height as f32) as u32).min(rh - 1);
                        rays.get(cx, cy)
                    }
                });
            }
        }
        Image {
            width,
            height,
            pixels,
        }
    }
}

/// Renders with `rays` rays per pixel ([`RaySampling`]) into `camera`'s image: the rays'
/// camera has the same view at another resolution, and its image is box-filtered down or
/// shown by nearest ray. Stats count the rays actually cast.
pub fn render_sampled(
    field: &ScalarField,
    tf: &impl ClassifyGradient,
    camera: &Camera,
    settings: &RenderSettings,
    rays: RaySampling,
    progress: &(dyn Fn(u64) + Sync),
) -> (Image, RenderStats) {
    if rays == RaySampling::PerPixel {
        return render(field, tf, camera, settings, progress);
    }
    let ray_camera = rays.ray_camera(camera);
    let (img, stats) = render(field, tf, &ray_camera, settings, progress);
    (rays.resolve(&img, camera.width, camera.height), stats)
}

/// [`Image::difference_stats`]: per-channel absolute differences in units of 1/255.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DifferenceStats {
    /// The mean.
    pub mean: f32,
    /// The 99th percentile.
    pub p99: f32,
    /// The largest.
    pub max: f32,
}

/// Renders the field through `camera`, in parallel over [`TILE`]² tiles. `progress` is called
/// with the number of finished pixels after each tile (from worker threads).
pub fn render(
    field: &ScalarField,
    tf: &impl ClassifyGradient,
    camera: &Camera,
    settings: &RenderSettings,
    progress: &(dyn Fn(u64) + Sync),
) -> (Image, RenderStats) {
    let light = light_volume(field, tf, camera, settings);
    render_lit(field, tf, camera, settings, light.as_ref(), progress)
}

/// [`render`] with the frame's light volume given (a viewer keeps it while only the camera
/// moves): `light` must be [`light_volume`]'s for these arguments, or `None` without
/// shadows.
pub fn render_lit(
    field: &ScalarField,
    tf: &impl ClassifyGradient,
    camera: &Camera,
    settings: &RenderSettings,
    light: Option<&LightVolume>,
    progress: &(dyn Fn(u64) + Sync),
) -> (Image, RenderStats) {
    let shadow = light.map_or(Shadow::Off, Shadow::Volume);
    let traced = per_pixel_tiled(
        camera.width,
        camera.height,
        TILE,
        progress,
        |_: &mut (), x, y| {
            let offset = settings
                .jitter
                .map_or(1.0, |seed| jitter_offset(seed, x, y));
            let r = trace(field, tf, &camera.ray(x, y), settings, offset, shadow);
            (r.colour, r.samples)
        },
    );
    let stats = RenderStats {
        rays: camera.width as u64 * camera.height as u64,
        samples: traced.iter().map(|&(_, n)| n as u64).sum(),
    };
    let image = Image {
        width: camera.width,
        height: camera.height,
        pixels: traced.into_iter().map(|(c, _)| c).collect(),
    };
    (image, stats)
}

/// The direction toward the light that a frame's light volume is swept for
/// ([`light_volume`]), or `None` without shadows.
pub fn shadow_light(camera: &Camera, settings: &RenderSettings) -> Option<Vec3> {
    let shading = settings.shading.filter(|_| settings.shadows)?;
    Some(shading.shadow_light(camera))
}

/// The planes a slicer draws for a frame of `settings`: `count` of `slicing`'s for `camera`
/// ([`SlicePlanes::new`]), or with shadows on view-aligned slicing half-angle planes
/// ([`crate::shadows::half_angle_planes`]), which the GPU slicer draws in order from the
/// light. The CPU sampling these planes ([`RenderSettings::planes`]) samples what the GPU
/// does.
pub fn slicer_planes(
    settings: &RenderSettings,
    slicing: crate::slicing::Slicing,
    camera: &Camera,
    grid: &crate::volume::Grid,
    count: u32,
) -> SlicePlanes {
    let box_max = grid.box_max();
    shadow_light(camera, settings)
        .filter(|_| slicing == crate::slicing::Slicing::ViewAligned)
        .and_then(|l| shadows::half_angle_planes(camera, l, box_max, count))
        .map_or_else(
            || SlicePlanes::new(slicing, camera, box_max, grid.dims(), count),
            |(planes, _)| planes,
        )
}

/// The number of [`slicer_planes`] that spaces them the step of `settings` apart along the
/// view ([`SlicePlanes::count_for_step`], [`crate::shadows::half_angle_count`]).
pub fn slicer_plane_count(
    settings: &RenderSettings,
    slicing: crate::slicing::Slicing,
    camera: &Camera,
    grid: &crate::volume::Grid,
) -> u32 {
    let (box_max, step_len) = (grid.box_max(), settings.step_len(grid.delta0()));
    match shadow_light(camera, settings) {
        Some(l) if slicing == crate::slicing::Slicing::ViewAligned => {
            shadows::half_angle_count(camera, l, box_max, step_len)
        }
        _ => SlicePlanes::count_for_step(slicing, camera, box_max, step_len),
    }
}

impl Shading {
    /// The direction toward the light that shadows are cast from in a view by `camera`: a
    /// directional light's own, the headlight's along the view direction (a light at infinity
    /// behind the eye).
    pub fn shadow_light(&self, camera: &Camera) -> Vec3 {
        match self.light {
            crate::illumination::Light::Directional(d) => d,
            crate::illumination::Light::Headlight => -camera.forward,
        }
    }
}

/// The light volume of a frame with shadows ([`LightVolume::sweep`]): for a directional
/// light along its direction, for the headlight along the view direction (a light at
/// infinity behind the eye: exact for orthographic views, and in perspective the direction
/// of the central ray); `None` without shadows.
pub fn light_volume(
    field: &ScalarField,
    tf: &impl ClassifyGradient,
    camera: &Camera,
    settings: &RenderSettings,
) -> Option<LightVolume> {
    let to_light = shadow_light(camera, settings)?;
    let classifying = Classifying {
        field,
        tf,
        settings,
    };
    let delta0 = field.grid().delta0();
    LightVolume::sweep(field.grid(), to_light, |p| {
        shadows::extinction(classifying.rgba_at(p).w, delta0)
    })
}

/// `trace(state, x, y)` for every pixel of a `w`×`h` image, row-major, computed in parallel
/// over `tile`×`tile` tiles: the rays of a tile pass through the same part of the volume,
/// which stays in the core's cache from one ray to the next. Each tile starts a fresh
/// `state` and traces its rows in order, left to right, so a ray may read what its
/// neighbours to the left and above left there. `progress` is called with the number of
/// finished pixels after each tile (from worker threads).
pub(crate) fn per_pixel_tiled<S: Default, T: Copy + Default + Send>(
    w: u32,
    h: u32,
    tile: u32,
    progress: &(dyn Fn(u64) + Sync),
    trace: impl Fn(&mut S, u32, u32) -> T + Sync,
) -> Vec<T> {
    let tiles_x = w.div_ceil(tile);
    let tiles = tiles_x * h.div_ceil(tile);
    let done = AtomicUsize::new(0);
    let traced: Vec<Vec<T>> = (0..tiles)
        .into_par_iter()
        .map(|t| {
            let (x0, y0) = ((t % tiles_x) * tile, (t / tiles_x) * tile);
            let (x1, y1) = ((x0 + tile).min(w), (y0 + tile).min(h));
            let mut out = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
            let mut state = S::default();
            for y in y0..y1 {
                for x in x0..x1 {
                    out.push(trace(&mut state, x, y));
                }
            }
            let finished = done.fetch_add(out.len(), Ordering::Relaxed) + out.len();
            progress(finished as u64);
            out
        })
        .collect();
    // Assemble the tiles into one row-major image.
    let mut pixels = vec![T::default(); (w * h) as usize];
    for (t, values) in traced.into_iter().enumerate() {
        let t = t as u32;
        let (x0, y0) = ((t % tiles_x) * tile, (t / tiles_x) * tile);
        let tile_w = (x0 + tile).min(w) - x0;
        for (n, v) in values.into_iter().enumerate() {
            let (x, y) = (x0 + n as u32 % tile_w, y0 + n as u32 / tile_w);
            pixels[(y * w + x) as usize] = v;
        }
    }
    pixels
}
