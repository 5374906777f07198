//! The acceleration lesson: the same images as [`crate::render::render`] for the common
//! settings, faster (issue "Performance"; book chapter "Acceleration"). Three ideas, each
//! exact or nearly so:
//!
//! - **Empty-space skipping.** The grid's cells are grouped into blocks of [`BLOCK`]³; each
//!   block keeps the min and max of s over its nodes (borders included, so every trilinear
//!   tap of a sample inside it is covered). For a transfer function, a block whose s-range
//!   maps to zero opacity everywhere is invisible: rays jump over it, and since every sample
//!   there would contribute exactly nothing, the image does not change. MIP skips a block
//!   whose max cannot beat the ray's current maximum, also exactly.
//! - **A corrected, premultiplied lookup table.** The reference corrects each sample's α for
//!   the step with a `powf` and premultiplies its colour; here the table holds
//!   (α_Δ·rgb, α_Δ) for the nominal step, so a sample is one lerp. Interpolating corrected
//!   entries differs from correcting the interpolated α by O(δα²) between entries (δα: the
//!   change of α over one of the 1024 entries), below 1/255 in practice; the ray's last
//!   segment, and a jittered first one — both shorter — are corrected exactly.
//! - **Direct trilinear taps**: one flat index and three strides instead of eight clamped
//!   lookups.
//!
//! Early ray termination is the reference's. [`render`] returns `None` where a setting is
//! outside the fast path (the caller then renders the reference way).

use crate::camera::Camera;
use crate::classification::{Classify, Lut};
use crate::compositing::{Accumulator, opacity_correction};
use crate::gradient::{gradient, normal};
use crate::integral::Rule;
use crate::reconstruction::Filter;
use crate::render::{
    Buffer, Classification, GUARD_WARNING, Image, RenderSettings, RenderStats, ScalarColour,
};
use crate::traversal::{Mode, Order, Segments, jitter_offset};
use crate::volume::ScalarField;
use glam::{Vec3, Vec4};
use rayon::prelude::*;

/// Cells per block edge of the min–max grid.
pub const BLOCK: usize = 8;

/// The min–max block grid of a field (empty-space skipping). Its memory is two f32 per block:
/// 8 bytes per 512 voxels.
#[derive(Clone, Debug, PartialEq)]
pub struct Blocks {
    /// Blocks per axis.
    pub counts: [usize; 3],
    /// Per block, the min and max of s over its nodes (NaN nodes ignored; an all-NaN block
    /// has min > max).
    pub range: Vec<(f32, f32)>,
    /// The field in bricks of [`BRICK`]³ cells, each stored with its far faces — (BRICK + 1)³
    /// nodes — so a cell's eight taps lie within a few dozen floats (one or two cache lines)
    /// and a ray's consecutive samples mostly in the same brick. Costs (5/4)³ ≈ 2× the field's
    /// memory (131 MB beside 67 MB for 256³).
    bricks: Vec<f32>,
    /// Bricks per axis.
    brick_counts: [usize; 3],
}

/// Cells per brick edge of the bricked layout.
pub const BRICK: usize = 4;
/// Nodes per brick edge (the far faces included).
const BRICK_NODES: usize = BRICK + 1;

impl Blocks {
    /// The block grid of `field`: block b along an axis covers cells [b·8, b·8 + 8), i.e. nodes
    /// b·8 to b·8 + 8 (clamped to the grid).
    pub fn new(field: &ScalarField) -> Blocks {
        let dims = field.grid().dims();
        let cells = dims.map(|n| n.saturating_sub(1).max(1));
        let counts = cells.map(|c| c.div_ceil(BLOCK));
        let mut range = vec![(f32::INFINITY, f32::NEG_INFINITY); counts.iter().product()];
        for (bk, plane) in range.chunks_mut(counts[0] * counts[1]).enumerate() {
            for (bj, row) in plane.chunks_mut(counts[0]).enumerate() {
                for (bi, r) in row.iter_mut().enumerate() {
                    let span = |b: usize, n: usize| {
                        (b * BLOCK).min(n - 1)..=((b + 1) * BLOCK).min(n - 1)
                    };
                    for k in span(bk, dims[2]) {
                        for j in span(bj, dims[1]) {
                            for i in span(bi, dims[0]) {
                                let s = field.at(i, j, k);
                                if !s.is_nan() {
                                    *r = (r.0.min(s), r.1.max(s));
                                }
                            }
                        }
                    }
                }
            }
        }
        // The bricked copy: brick (bx, by, bz), local node (u, v, w) ∈ [0, BRICK]³ holds node
        // (bx·BRICK + u, …), clamped to the grid.
        let brick_counts = cells.map(|c| c.div_ceil(BRICK));
        let per = BRICK_NODES.pow(3);
        let mut bricks = vec![0.0f32; brick_counts.iter().product::<usize>() * per];
        for (n, brick) in bricks.chunks_mut(per).enumerate() {
            let (bx, by, bz) = (
                n % brick_counts[0],
                (n / brick_counts[0]) % brick_counts[1],
                n / (brick_counts[0] * brick_counts[1]),
            );
            for w in 0..BRICK_NODES {
                for v in 0..BRICK_NODES {
                    for u in 0..BRICK_NODES {
                        let node = |b: usize, l: usize, n: usize| (b * BRICK + l).min(n - 1);
                        brick[u + BRICK_NODES * (v + BRICK_NODES * w)] = field.at(
                            node(bx, u, dims[0]),
                            node(by, v, dims[1]),
                            node(bz, w, dims[2]),
                        );
                    }
                }
            }
        }
        Blocks {
            counts,
            range,
            bricks,
            brick_counts,
        }
    }

    /// The block holding voxel position `p`.
    #[inline]
    fn index(&self, p: Vec3) -> usize {
        let b = |x: f32, n: usize| ((x.max(0.0) as usize) / BLOCK).min(n - 1);
        let [nx, ny, nz] = self.counts;
        b(p.x, nx) + nx * (b(p.y, ny) + ny * b(p.z, nz))
    }

    /// The world-space box of the block holding voxel position `p`.
    #[inline]
    fn bounds(&self, p: Vec3, spacing: Vec3) -> (Vec3, Vec3) {
        let b = |x: f32, n: usize| ((x.max(0.0) as usize) / BLOCK).min(n - 1) as f32;
        let lo = Vec3::new(
            b(p.x, self.counts[0]),
            b(p.y, self.counts[1]),
            b(p.z, self.counts[2]),
        ) * BLOCK as f32;
        (lo * spacing, (lo + Vec3::splat(BLOCK as f32)) * spacing)
    }
}

/// Whether the fast path draws these settings exactly as the reference would (up to the
/// documented table tolerance).
pub fn supports(settings: &RenderSettings) -> bool {
    let s = settings;
    matches!(s.mode, Mode::Composite | Mode::Mip)
        && s.filter == Filter::Trilinear
        && s.classification == Classification::Post
        && s.planes.is_none()
        && s.rule == Rule::Left
        && s.order == Order::FrontToBack
        && s.gradient_opacity.is_none()
        && s.buffer == Buffer::F32
        && s.opacity_correction
        && !s.highlight_guarded
        && (s.mode == Mode::Composite || s.shading.is_none())
}

/// Trilinear taps from the bricked copy.
#[derive(Clone, Copy)]
struct Taps<'b> {
    bricks: &'b [f32],
    counts: [usize; 3],
    /// Offsets of the +1 neighbour along x, y, z inside a brick (0 on a one-node axis).
    stride: [usize; 3],
    /// The last cell's index per axis, as f32 (n − 2, or 0 on a one-node axis).
    last: Vec3,
}

impl<'b> Taps<'b> {
    fn new(blocks: &'b Blocks, dims: [usize; 3]) -> Taps<'b> {
        let one = |n: usize| usize::from(n > 1);
        Taps {
            bricks: &blocks.bricks,
            counts: blocks.brick_counts,
            stride: [
                one(dims[0]),
                BRICK_NODES * one(dims[1]),
                BRICK_NODES * BRICK_NODES * one(dims[2]),
            ],
            last: Vec3::new(
                dims[0].saturating_sub(2) as f32,
                dims[1].saturating_sub(2) as f32,
                dims[2].saturating_sub(2) as f32,
            ),
        }
    }

    /// Trilinear reconstruction at voxel position `p` (taps clamped to the grid as the
    /// reference's are).
    #[inline(always)]
    fn sample(&self, p: Vec3) -> f32 {
        // Truncation is floor for p ≥ 0 (and avoids a libm call where the CPU baseline has no
        // rounding instruction); p below 0 clamps to the first cell, as the reference.
        let cell = p.max(Vec3::ZERO).min(self.last);
        let (i, j, k) = (cell.x as usize, cell.y as usize, cell.z as usize);
        let f = (p - Vec3::new(i as f32, j as f32, k as f32)).clamp(Vec3::ZERO, Vec3::ONE);
        let [dx, dy, dz] = self.stride;
        let brick = i / BRICK + self.counts[0] * (j / BRICK + self.counts[1] * (k / BRICK));
        let local = i % BRICK + BRICK_NODES * (j % BRICK + BRICK_NODES * (k % BRICK));
        let b = brick * BRICK_NODES.pow(3) + local;
        let c = &self.bricks[b..=b + dx + dy + dz];
        let l = |a: f32, c: f32, t: f32| a + t * (c - a);
        let c00 = l(c[0], c[dx], f.x);
        let c10 = l(c[dy], c[dy + dx], f.x);
        let c01 = l(c[dz], c[dz + dx], f.x);
        let c11 = l(c[dz + dy], c[dz + dy + dx], f.x);
        l(l(c00, c10, f.y), l(c01, c11, f.y), f.z)
    }
}

/// The premultiplied table (α_Δ·rgb, α_Δ) for segments of `step_len` (world units).
fn corrected_table(lut: &Lut, step_len: f32, delta0: f32) -> Vec<Vec4> {
    lut.entries()
        .iter()
        .map(|v| {
            let a = opacity_correction(v.w, step_len, delta0);
            (v.truncate() * a).extend(a)
        })
        .collect()
}

/// Renders like [`crate::render::render`], faster, where [`supports`] says so; `None`
/// otherwise. `blocks` is the field's [`Blocks`] (build it once per volume).
pub fn render(
    field: &ScalarField,
    lut: &Lut,
    blocks: &Blocks,
    camera: &Camera,
    settings: &RenderSettings,
) -> Option<(Image, RenderStats)> {
    if !supports(settings) {
        return None;
    }
    let grid = field.grid();
    let dims = grid.dims();
    let spacing = grid.spacing();
    let box_max = grid.box_max();
    let delta0 = grid.delta0();
    let step_len = settings.step * delta0;
    let table = corrected_table(lut, step_len, delta0);
    let n_table = table.len();
    let taps = Taps::new(blocks, dims);
    // Per block: may it be seen (composite: any opacity over its s-range).
    let entry = |s: f32| (s.clamp(0.0, 1.0) * (n_table - 1) as f32) as usize;
    let visible: Vec<bool> = blocks
        .range
        .iter()
        .map(|&(lo, hi)| {
            lo <= hi
                && lut.entries()[entry(lo)..=(entry(hi) + 1).min(n_table - 1)]
                    .iter()
                    .any(|v| v.w > 0.0)
        })
        .collect();
    let lookup = |s: f32| -> Vec4 {
        if s.is_nan() {
            return Vec4::ZERO;
        }
        let x = s.clamp(0.0, 1.0) * (n_table - 1) as f32;
        let i = (x as usize).min(n_table - 2);
        table[i].lerp(table[i + 1], x - i as f32)
    };
    let inv_spacing = spacing.recip();
    let central = settings.gradient.estimator == crate::gradient::Estimator::Central
        && settings.gradient.filter == Filter::Trilinear;
    let h = settings.gradient.h;
    let top = Vec3::new(
        (dims[0] - 1) as f32,
        (dims[1] - 1) as f32,
        (dims[2] - 1) as f32,
    );
    // ∇s by central differences; inside the grid the direct taps, at the faces the
    // reference (whose offsets are clipped there).
    let grad = |pv: Vec3| -> Vec3 {
        if central && pv.cmpge(Vec3::splat(h)).all() && pv.cmple(top - h).all() {
            let d = |axis: Vec3, sp: f32| {
                (taps.sample(pv + axis * h) - taps.sample(pv - axis * h)) / (2.0 * h * sp)
            };
            Vec3::new(
                d(Vec3::X, spacing.x),
                d(Vec3::Y, spacing.y),
                d(Vec3::Z, spacing.z),
            )
        } else {
            gradient(field, pv, &settings.gradient)
        }
    };
    let trace = |x: u32, y: u32| -> (Vec3, u64) {
        let ray = camera.ray(x, y);
        let Some((t_entry, t_exit)) = ray.box_interval(Vec3::ZERO, box_max) else {
            return (settings.background, 0);
        };
        let offset = settings
            .jitter
            .map_or(1.0, |seed| jitter_offset(seed, x, y));
        let segments = Segments::new(t_exit - t_entry, step_len, offset);
        let entry = (ray.origin + ray.dir * t_entry).clamp(Vec3::ZERO, box_max);
        // The ray in voxel coordinates: sample i at entry_v + dir_v·start(i).
        let (entry_v, dir_v) = (entry * inv_spacing, ray.dir * inv_spacing);
        let n = segments.len();
        let start = |i: u32| {
            if i == 0 {
                0.0
            } else {
                (i as f32 - 1.0 + offset.clamp(1e-4, 1.0)) * step_len
            }
        };
        // ANCHOR: skip
        // The first segment index after `from` whose start lies at or beyond the exit of the
        // block holding voxel position `pv`.
        let skip = |pv: Vec3, from: u32| {
            let (lo, hi) = blocks.bounds(pv, spacing);
            let inv = ray.dir.recip();
            let (t0, t1) = ((lo - entry) * inv, (hi - entry) * inv);
            let far = t0.max(t1);
            let m = |v: f32| if v.is_nan() { f32::INFINITY } else { v };
            let d = m(far.x).min(m(far.y)).min(m(far.z));
            let mut i = from + 1;
            if d.is_finite() {
                // Jump close, then step to the first start at or past d.
                let guess = ((d / step_len + 1.0 - offset).max(0.0) as u32).saturating_sub(1);
                i = i.max(guess);
                while i < n && start(i) < d {
                    i += 1;
                }
            } else {
                i = n;
            }
            i
        };
        // ANCHOR_END: skip
        let mut taken = 0u64;
        match settings.mode {
            Mode::Mip => {
                let mut max = f32::NEG_INFINITY;
                let mut i = 0;
                while i < n {
                    let pv = entry_v + dir_v * start(i);
                    if blocks.range[blocks.index(pv)].1 <= max {
                        i = skip(pv, i);
                        continue;
                    }
                    let s = taps.sample(pv);
                    taken += 1;
                    if !s.is_nan() {
                        max = max.max(s);
                    }
                    i += 1;
                }
                // The exit point, as the reference's left rule also visits.
                let s = taps.sample(entry_v + dir_v * segments.length);
                taken += 1;
                if !s.is_nan() {
                    max = max.max(s);
                }
                let colour = if max == f32::NEG_INFINITY {
                    settings.background
                } else {
                    match settings.scalar_colour {
                        ScalarColour::Grey => Vec3::splat(max),
                        ScalarColour::Tf => lut.classify(max).truncate(),
                    }
                };
                (colour, taken)
            }
            _ => {
                let mut acc = Accumulator::default();
                let mut guard_hit = false;
                let mut i = 0;
                while i < n {
                    let pv = entry_v + dir_v * start(i);
                    if !visible[blocks.index(pv)] {
                        i = skip(pv, i);
                        continue;
                    }
                    taken += 1;
                    let s = taps.sample(pv);
                    let mut v = lookup(s);
                    if settings.shading.is_none() && i + 1 < n && (i > 0 || offset >= 1.0) {
                        // Unshaded, full-length segment: composite without branching on α
                        // (an empty sample adds (1 − A)·0), which keeps the loop predictable.
                        acc.front_to_back(v.truncate(), v.w);
                        if acc.a >= settings.early_termination {
                            break;
                        }
                        i += 1;
                        continue;
                    }
                    if v.w > 0.0 {
                        if i + 1 == n || (i == 0 && offset < 1.0) {
                            // The last segment, and a jittered first one, are shorter:
                            // corrected exactly.
                            let (_, len) = segments.get(i);
                            let raw = lut.classify(s);
                            let a = opacity_correction(raw.w, len, delta0);
                            v = (raw.truncate() * a).extend(a);
                        }
                        let mut c = v.truncate();
                        if let Some(sh) = &settings.shading {
                            match normal(grad(pv), delta0) {
                                Some(nrm) => {
                                    let to_eye = -ray.dir;
                                    let l = sh.light.to_light(to_eye);
                                    c = sh.phong.shade(c / v.w, nrm, l, to_eye) * v.w;
                                }
                                None if settings.gradient_guard => {}
                                None => {
                                    guard_hit = true;
                                    i += 1;
                                    continue;
                                }
                            }
                        }
                        acc.front_to_back(c, v.w);
                        if acc.a >= settings.early_termination {
                            break;
                        }
                    }
                    i += 1;
                }
                let colour = if guard_hit {
                    GUARD_WARNING
                } else {
                    acc.finish(settings.background)
                };
                (colour, taken)
            }
        }
    };
    // Rows in parallel: neighbouring rays in a row touch the same cache lines.
    let pixels: Vec<(Vec3, u64)> = (0..camera.height)
        .into_par_iter()
        .flat_map_iter(|y| (0..camera.width).map(move |x| trace(x, y)))
        .collect();
    let stats = RenderStats {
        rays: camera.width as u64 * camera.height as u64,
        samples: pixels.iter().map(|p| p.1).sum(),
    };
    Some((
        Image {
            width: camera.width,
            height: camera.height,
            pixels: pixels.into_iter().map(|p| p.0).collect(),
        },
        stats,
    ))
}
