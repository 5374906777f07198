//! The CPU ray caster: rays through pixels, segments along each ray, reconstruction,
//! classification and front-to-back compositing, parallel over image tiles (lessons 1–3;
//! book chapter "Ray casting"; viewer panel "Integral").

use crate::camera::{Camera, Ray};
use crate::classification::Classify;
use crate::compositing::{Accumulator, opacity_correction};
use crate::integral::Rule;
use crate::reconstruction::Filter;
use crate::volume::ScalarField;
use glam::Vec3;
use rayon::prelude::*;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Side of the square image tiles rendered as one parallel task.
pub const TILE: u32 = 32;

/// How each ray is sampled and composited.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// Segment length Δ in units of Δ₀ (the smallest voxel spacing), > 0.
    pub step: f32,
    /// Reconstruction filter.
    pub filter: Filter,
    /// Where each segment is sampled: its start (the lecture's left Riemann sum), middle or end.
    pub rule: Rule,
    /// Background radiance I₀, linear RGB.
    pub background: Vec3,
}

impl Default for RenderSettings {
    /// Step 0.5, trilinear, left rule, black background.
    fn default() -> RenderSettings {
        RenderSettings {
            step: 0.5,
            filter: Filter::Trilinear,
            rule: Rule::Left,
            background: Vec3::ZERO,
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
}

/// Counts of what a render did, for `--help`'s promise of samples per second.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RenderStats {
    /// Rays cast (pixels).
    pub rays: u64,
    /// Samples taken along all rays.
    pub samples: u64,
}

// ANCHOR: cast_ray
/// Integrates one ray through the field: the interval inside the box is cut into
/// n = ⌈L/Δ⌉ segments of length Δ (the last one shorter), each sampled once where `rule`
/// says, classified, corrected for its own length and composited front to back. Returns the
/// pixel colour (background included) and the number of samples taken.
pub fn cast_ray(
    field: &ScalarField,
    tf: &impl Classify,
    ray: &Ray,
    settings: &RenderSettings,
) -> (Vec3, u32) {
    let grid = field.grid();
    let (lo, hi) = (Vec3::ZERO, grid.box_max());
    let Some((t_entry, t_exit)) = ray.box_interval(lo, hi) else {
        return (settings.background, 0);
    };
    let delta0 = grid.delta0();
    let step_len = settings.step * delta0;
    let length = t_exit - t_entry;
    // A tolerance of 1e-4 Δ keeps rounding from adding a sliver segment.
    let n = ((length / step_len) - 1e-4).ceil().max(1.0) as u32;
    // Clamp the entry point onto the box so that rays along an axis start exactly on a face.
    let entry = (ray.origin + ray.dir * t_entry).clamp(lo, hi);
    let mut acc = Accumulator::default();
    for i in 0..n {
        // Segment i covers [iΔ, min((i+1)Δ, L)] from the entry point.
        let start = i as f32 * step_len;
        let seg_len = if i + 1 == n { length - start } else { step_len };
        let p_world = entry + ray.dir * (start + settings.rule.offset() * seg_len);
        let s = settings
            .filter
            .sample(field, grid.voxel_from_world(p_world));
        let rgba = tf.classify(s);
        if rgba.w > 0.0 {
            let alpha = opacity_correction(rgba.w, seg_len, delta0);
            acc.front_to_back(rgba.truncate() * alpha, alpha);
        }
    }
    (acc.finish(settings.background), n)
}
// ANCHOR_END: cast_ray

/// Renders the field through `camera`, in parallel over [`TILE`]² tiles. `progress` is called
/// with the number of finished pixels after each tile (from worker threads).
pub fn render(
    field: &ScalarField,
    tf: &impl Classify,
    camera: &Camera,
    settings: &RenderSettings,
    progress: &(dyn Fn(u64) + Sync),
) -> (Image, RenderStats) {
    let (w, h) = (camera.width, camera.height);
    let tiles_x = w.div_ceil(TILE);
    let tiles: Vec<(u32, u32)> = (0..h.div_ceil(TILE))
        .flat_map(|ty| (0..tiles_x).map(move |tx| (tx, ty)))
        .collect();
    let done = AtomicUsize::new(0);
    let rendered: Vec<(u32, u32, Vec<Vec3>, u64)> = tiles
        .par_iter()
        .map(|&(tx, ty)| {
            let (x0, y0) = (tx * TILE, ty * TILE);
            let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
            let mut pixels = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
            let mut samples = 0u64;
            for y in y0..y1 {
                for x in x0..x1 {
                    let (c, n) = cast_ray(field, tf, &camera.ray(x, y), settings);
                    pixels.push(c);
                    samples += n as u64;
                }
            }
            let finished = done.fetch_add(pixels.len(), Ordering::Relaxed) + pixels.len();
            progress(finished as u64);
            (tx, ty, pixels, samples)
        })
        .collect();
    // Assemble the tiles into one row-major image.
    let mut image = Image {
        width: w,
        height: h,
        pixels: vec![Vec3::ZERO; (w * h) as usize],
    };
    let mut stats = RenderStats {
        rays: (w as u64) * (h as u64),
        samples: 0,
    };
    for (tx, ty, pixels, samples) in rendered {
        let (x0, y0) = (tx * TILE, ty * TILE);
        let tile_w = (x0 + TILE).min(w) - x0;
        for (n, c) in pixels.into_iter().enumerate() {
            let (x, y) = (x0 + n as u32 % tile_w, y0 + n as u32 / tile_w);
            image.pixels[(y * w + x) as usize] = c;
        }
        stats.samples += samples;
    }
    (image, stats)
}
