//! The acceleration lesson: the same images as [`crate::render::render`] for the common
//! settings, faster (issue "Performance"; book chapter "Acceleration"). Three ideas, each
//! exact or nearly so:
//!
//! - **Empty-space skipping.** The grid's cells are grouped into blocks of [`BLOCK`]³; each
//!   block keeps the min and max of s over its nodes (borders included, so every trilinear
//!   tap of a sample inside it is covered). For a transfer function, a block whose s-range
//!   maps to zero opacity everywhere is invisible: rays jump over it, and since every sample
//!   there would contribute exactly nothing, the image does not change. MIP skips a block
//!   whose max cannot beat the ray's current maximum, also exactly. A ray walks the block
//!   grid (`BlockWalk`), so it knows where it leaves each block instead of testing each
//!   sample, and along a visible stretch takes four samples at once in SIMD lanes, on
//!   through the blocks until one that is not visible.
//! - **A corrected, premultiplied lookup table.** The reference corrects each sample's α for
//!   the step with a `powf` and premultiplies its colour; here the table holds
//!   (α_Δ·rgb, α_Δ) for the nominal step, so a sample is one lerp. Interpolating corrected
//!   entries differs from correcting the interpolated α; [`corrected_table`] refines the
//!   table (m entries per LUT interval) until at most one interval in 64 misses
//!   [`TABLE_TOLERANCE`] (1/255 per Δ₀ of ray) at ¼, ½ and ¾ of it, and lookups in the intervals that still
//!   miss — an abrupt TF, or the singularity of the correction's (1 − α)^k at α = 1 for a
//!   step below Δ₀ — correct exactly, as the reference does. The ray's last segment, and a
//!   jittered first one — both shorter — are corrected exactly.
//! - **Direct trilinear taps**: one flat index and three strides instead of eight clamped
//!   lookups.
//!
//! With NaN (empty) voxels the two paths can differ at a sample that lies within rounding of
//! a NaN cell's face: positions here are stepped in voxel coordinates, the reference's in
//! world ones, and the NaN policy (any NaN tap makes the sample empty) is discontinuous there.
//!
//! Early ray termination is the reference's. [`render`] returns `None` where a setting is
//! outside the fast path (the caller then renders the reference way).

use crate::camera::Camera;
use crate::classification::{Classify, Lut};
use crate::compositing::{Accumulator, opacity_correction};
use crate::gradient::{gradient, normal, normal_length};
use crate::illumination::{Light, Prepared};
use crate::integral::Rule;
use crate::reconstruction::Filter;
use crate::render::{Buffer, Classification, Image, RenderSettings, RenderStats, ScalarColour};
use crate::traversal::{Mode, Order, Segments, jitter_offset};
use crate::volume::ScalarField;
use glam::{Mat4, Vec3, Vec4};
use rayon::prelude::*;
use std::sync::OnceLock;

/// Cells per block edge of the min–max grid.
pub const BLOCK: usize = 4;

/// The min–max block grid of a field (empty-space skipping). Its memory is two f32 per block:
/// 8 bytes per 64 voxels.
#[derive(Clone, Debug)]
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
    /// The gradient ∇s at every node by central differences, (∂s/∂x, ∂s/∂y, ∂s/∂z, 0) in
    /// world units, bricked like `bricks`: built on the first shaded frame. Costs 16 bytes ×
    /// (5/4)³ ≈ 31 bytes per node (525 MB for 256³, 262 MB for the engine's 256²×128).
    gradients: OnceLock<Vec<Vec4>>,
    /// Per block, its max and its group's (MIP's two skipping levels), built on the first
    /// MIP frame.
    tops: OnceLock<Vec<(f32, f32)>>,
    /// The visibility of the blocks under the last transfer function drawn with.
    visibility: Cache<Visibility>,
}

/// What a transfer function makes of the block grid: which blocks may be seen and each one's
/// clearance. It depends only on which LUT entries have α > 0, so it is kept for the last
/// such pattern and rebuilt only when that changes (a camera move keeps it).
#[derive(Debug)]
struct Visibility {
    /// Per LUT entry, whether α > 0 (the key).
    seen: Vec<bool>,
    /// Per block, whether any s in its range has α > 0.
    visible: Vec<bool>,
    /// Per block, [`clearance`].
    clear: Vec<u8>,
}

/// The last value built, shared (a clone of the holder starts with the same value).
#[derive(Debug)]
struct Cache<T>(std::sync::Mutex<Option<std::sync::Arc<T>>>);

impl<T> Default for Cache<T> {
    fn default() -> Cache<T> {
        Cache(std::sync::Mutex::new(None))
    }
}

impl<T> Clone for Cache<T> {
    fn clone(&self) -> Cache<T> {
        Cache(std::sync::Mutex::new(self.get()))
    }
}

impl<T> Cache<T> {
    /// The value held, if any (a poisoned lock holds none).
    fn get(&self) -> Option<std::sync::Arc<T>> {
        self.0.lock().ok().and_then(|v| v.clone())
    }

    /// Holds `value` from now on.
    fn set(&self, value: std::sync::Arc<T>) {
        if let Ok(mut v) = self.0.lock() {
            *v = Some(value);
        }
    }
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
            gradients: OnceLock::new(),
            tops: OnceLock::new(),
            visibility: Cache::default(),
        }
    }

    /// Which blocks `lut` may show and their clearances: the cached ones if the LUT's α > 0
    /// pattern is the last one's, else built (in parallel) and cached.
    fn visibility(&self, lut: &Lut) -> std::sync::Arc<Visibility> {
        let entries = lut.entries();
        let seen: Vec<bool> = entries.iter().map(|v| v.w > 0.0).collect();
        if let Some(v) = self.visibility.get().filter(|v| v.seen == seen) {
            return v;
        }
        // A block is visible if an entry of its s-range, or the next (which the last
        // interval interpolates toward), has α > 0: a count of such entries up to each one
        // answers that in two lookups.
        let n = entries.len();
        let mut upto = vec![0u32; n + 1];
        for (k, &v) in seen.iter().enumerate() {
            upto[k + 1] = upto[k] + u32::from(v);
        }
        let entry = |s: f32| (s.clamp(0.0, 1.0) * (n - 1) as f32) as usize;
        let visible: Vec<bool> = self
            .range
            .par_iter()
            .map(|&(lo, hi)| lo <= hi && upto[(entry(hi) + 2).min(n)] > upto[entry(lo)])
            .collect();
        let clear = clearance(&visible, self.counts);
        let v = std::sync::Arc::new(Visibility {
            seen,
            visible,
            clear,
        });
        self.visibility.set(v.clone());
        v
    }

    /// The bricked node gradients of `field` (the field these blocks were built from),
    /// built on first use. At node n along an axis of spacing h_w: (s[n+1] − s[n−1]) / 2h_w,
    /// the neighbours clamped to the grid at its faces.
    fn gradients(&self, field: &ScalarField) -> &[Vec4] {
        self.gradients.get_or_init(|| {
            let dims = field.grid().dims();
            let spacing = field.grid().spacing();
            let per = BRICK_NODES.pow(3);
            let counts = self.brick_counts;
            let mut out = vec![Vec4::ZERO; counts.iter().product::<usize>() * per];
            out.par_chunks_mut(per).enumerate().for_each(|(n, brick)| {
                let (bx, by, bz) = (
                    n % counts[0],
                    (n / counts[0]) % counts[1],
                    n / (counts[0] * counts[1]),
                );
                let node = |b: usize, l: usize, n: usize| (b * BRICK + l).min(n - 1);
                for w in 0..BRICK_NODES {
                    for v in 0..BRICK_NODES {
                        for u in 0..BRICK_NODES {
                            let (i, j, k) = (
                                node(bx, u, dims[0]),
                                node(by, v, dims[1]),
                                node(bz, w, dims[2]),
                            );
                            let d = |lo: f32, hi: f32, h: f32| (hi - lo) / (2.0 * h);
                            let (xm, xp) = (i.saturating_sub(1), (i + 1).min(dims[0] - 1));
                            let (ym, yp) = (j.saturating_sub(1), (j + 1).min(dims[1] - 1));
                            let (zm, zp) = (k.saturating_sub(1), (k + 1).min(dims[2] - 1));
                            brick[u + BRICK_NODES * (v + BRICK_NODES * w)] = Vec4::new(
                                d(field.at(xm, j, k), field.at(xp, j, k), spacing.x),
                                d(field.at(i, ym, k), field.at(i, yp, k), spacing.y),
                                d(field.at(i, j, zm), field.at(i, j, zp), spacing.z),
                                0.0,
                            );
                        }
                    }
                }
            });
            out
        })
    }

    /// Per block, the largest s of its nodes and the largest of its group of [`GROUP`]³
    /// blocks (MIP's two skipping levels, read together in one step of the walk); built
    /// once.
    fn tops(&self) -> &[(f32, f32)] {
        self.tops.get_or_init(|| self.build_tops())
    }

    fn build_tops(&self) -> Vec<(f32, f32)> {
        let g = self.counts.map(|c| c.div_ceil(GROUP));
        let group = |n: usize| {
            let (i, j, k) = (
                n % self.counts[0],
                (n / self.counts[0]) % self.counts[1],
                n / (self.counts[0] * self.counts[1]),
            );
            i / GROUP + g[0] * (j / GROUP + g[1] * (k / GROUP))
        };
        let mut max = vec![f32::NEG_INFINITY; g.iter().product()];
        for (n, &(_, hi)) in self.range.iter().enumerate() {
            let q = group(n);
            max[q] = max[q].max(hi);
        }
        self.range
            .iter()
            .enumerate()
            .map(|(n, &(_, hi))| (hi, max[group(n)]))
            .collect()
    }
}

/// Blocks per group edge of MIP's second skipping level (32³ voxels).
const GROUP: usize = 8;

/// Per block, its Chebyshev (chessboard) distance, in blocks, to the nearest visible block:
/// 0 for a visible block, at most 255. Every block closer than that to an invisible block is
/// invisible too, so a ray may jump out of the whole cube of them at once. Two raster passes
/// with the 3×3×3 neighbourhood give the exact chessboard distance (Rosenfeld and Pfaltz,
/// 1966).
pub fn clearance(visible: &[bool], counts: [usize; 3]) -> Vec<u8> {
    let [nx, ny, nz] = counts;
    let mut d: Vec<u8> = visible
        .iter()
        .map(|&v| if v { 0 } else { u8::MAX })
        .collect();
    // The 13 neighbours before a block in raster order; the backward pass mirrors them.
    let before: Vec<[isize; 3]> = (-1..=1)
        .flat_map(|k| (-1..=1).flat_map(move |j| (-1..=1).map(move |i| [i, j, k])))
        .filter(|&[i, j, k]| (k, j, i) < (0, 0, 0))
        .collect();
    let pass = |d: &mut Vec<u8>, sign: isize, order: &mut dyn Iterator<Item = usize>| {
        for n in order {
            let (i, j, k) = (n % nx, (n / nx) % ny, n / (nx * ny));
            let mut m = d[n];
            for &[di, dj, dk] in &before {
                let (a, b, c) = (
                    i as isize + sign * di,
                    j as isize + sign * dj,
                    k as isize + sign * dk,
                );
                if (0..nx as isize).contains(&a)
                    && (0..ny as isize).contains(&b)
                    && (0..nz as isize).contains(&c)
                {
                    let q = a as usize + nx * (b as usize + ny * c as usize);
                    m = m.min(d[q].saturating_add(1));
                }
            }
            d[n] = m;
        }
    };
    let len = d.len();
    pass(&mut d, 1, &mut (0..len));
    pass(&mut d, -1, &mut (0..len).rev());
    d
}

/// Whether the fast path draws these settings exactly as the reference would (up to the
/// documented table tolerance). Its lanes are built around trilinear's eight taps from one
/// brick, so the cubic and sinc filters (64 and up to 4096 taps) stay on the reference.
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
        && (s.mode == Mode::Composite || s.shading.is_none())
}

/// Trilinear taps from the bricked copy.
#[derive(Clone, Copy)]
struct Taps<'b> {
    bricks: &'b [f32],
    /// Bricks per axis.
    counts: [usize; 3],
    /// Bricks along x and y, as f32 (exact: at most 2²⁴ bricks where the lanes use them).
    row: f32,
    plane_rows: f32,
    /// The last cell's index per axis, as f32 (n − 2, or 0 on a one-node axis).
    last: Vec3,
}

/// Where a sample lies: its cell's first tap in the bricked copy, its fractional position in
/// the cell, and the min–max block holding the cell.
#[derive(Clone, Copy)]
struct Located {
    base: usize,
    f: Vec3,
    block: usize,
}

/// `x` truncated to an index, for x ∈ [0, 2³¹) (clamped positions and table coordinates).
/// On x86-64 this is one instruction; `as` adds NaN and overflow checks that these inputs
/// never need (outside the range the result is a huge index, which the bounds check
/// catches).
#[inline(always)]
fn trunc(x: f32) -> usize {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_cvtt_ss2si, _mm_set_ss};
        // SAFETY: SSE is part of the x86-64 baseline, so these instructions always exist.
        unsafe { _mm_cvtt_ss2si(_mm_set_ss(x)) as usize }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        x as usize
    }
}

/// Offsets of a cell's +x, +y and +z neighbours inside a brick. A one-node axis needs no
/// special case: its bricks repeat the node, so the "neighbour" holds the same value.
const DX: usize = 1;
const DY: usize = BRICK_NODES;
const DZ: usize = BRICK_NODES * BRICK_NODES;

const _: () = assert!(BLOCK == BRICK, "a block is a brick");

impl<'b> Taps<'b> {
    fn new(blocks: &'b Blocks, dims: [usize; 3]) -> Taps<'b> {
        Taps {
            bricks: &blocks.bricks,
            counts: blocks.brick_counts,
            row: blocks.brick_counts[0] as f32,
            plane_rows: blocks.brick_counts[1] as f32,
            last: Vec3::new(
                dims[0].saturating_sub(2) as f32,
                dims[1].saturating_sub(2) as f32,
                dims[2].saturating_sub(2) as f32,
            ),
        }
    }

    /// The cell of voxel position `p` (taps clamped to the grid as the reference's are).
    #[inline(always)]
    fn locate(&self, p: Vec3) -> Located {
        // Truncation is floor for p ≥ 0 (and avoids a libm call where the CPU baseline has no
        // rounding instruction); p below 0 clamps to the first cell, as the reference.
        let cell = p.max(Vec3::ZERO).min(self.last);
        let (i, j, k) = (trunc(cell.x), trunc(cell.y), trunc(cell.z));
        let f = (p - Vec3::new(i as f32, j as f32, k as f32)).clamp(Vec3::ZERO, Vec3::ONE);
        let (bi, bj, bk) = (i / BRICK, j / BRICK, k / BRICK);
        let brick = bi + self.counts[0] * (bj + self.counts[1] * bk);
        let local = i % BRICK + BRICK_NODES * (j % BRICK + BRICK_NODES * (k % BRICK));
        Located {
            base: brick * BRICK_NODES.pow(3) + local,
            f,
            block: brick,
        }
    }

    /// Trilinear reconstruction at a located sample.
    #[inline(always)]
    fn at(&self, at: Located) -> f32 {
        // One bounds check for all eight taps: the farthest is DX + DY + DZ past the first.
        let c: &[f32; DX + DY + DZ + 1] = self.bricks[at.base..at.base + DX + DY + DZ + 1]
            .try_into()
            .expect("a cell's taps lie in one brick");
        let f = at.f;
        let l = |a: f32, c: f32, t: f32| a + t * (c - a);
        let c00 = l(c[0], c[DX], f.x);
        let c10 = l(c[DY], c[DY + DX], f.x);
        let c01 = l(c[DZ], c[DZ + DX], f.x);
        let c11 = l(c[DZ + DY], c[DZ + DY + DX], f.x);
        l(l(c00, c10, f.y), l(c01, c11, f.y), f.z)
    }

    /// Trilinear reconstruction of a bricked per-node vector (the gradients) at a located
    /// sample: the same weights as [`Taps::at`], four lanes at once.
    #[inline(always)]
    fn at4(&self, nodes: &[Vec4], at: Located) -> Vec4 {
        let c: &[Vec4; DX + DY + DZ + 1] = nodes[at.base..at.base + DX + DY + DZ + 1]
            .try_into()
            .expect("a cell's taps lie in one brick");
        let f = at.f;
        let c00 = c[0].lerp(c[DX], f.x);
        let c10 = c[DY].lerp(c[DY + DX], f.x);
        let c01 = c[DZ].lerp(c[DZ + DX], f.x);
        let c11 = c[DZ + DY].lerp(c[DZ + DY + DX], f.x);
        c00.lerp(c10, f.y).lerp(c01.lerp(c11, f.y), f.z)
    }

    /// Trilinear reconstruction at voxel position `p`.
    #[inline(always)]
    fn sample(&self, p: Vec3) -> f32 {
        self.at(self.locate(p))
    }
}

// ANCHOR: walk
/// A walk through the min–max block grid along a ray, one block at a time in the order the
/// ray crosses them (Amanatides and Woo's grid traversal, 1987): per block, the t at which
/// the ray leaves it, so the samples inside are known without testing each one. The ray is
/// p(t) = origin + dir·t in voxel coordinates; block b covers [b·BLOCK, (b + 1)·BLOCK) along
/// each axis, clamped to the grid.
struct BlockWalk {
    /// The current block's coordinates.
    block: [usize; 3],
    /// Per axis, whether the walk moves up (+1) or down the grid (it never moves along an
    /// axis the ray is parallel to).
    up: [bool; 3],
    /// Per axis, the t at which the ray crosses the current block's next face.
    t_next: Vec3,
    /// Per axis, 1/dir (infinite along an axis the ray is parallel to).
    inv_dir: Vec3,
    origin: Vec3,
    dir: Vec3,
    /// Blocks per axis.
    counts: [usize; 3],
    /// The current block's index in the block grid, and how far a step along each axis
    /// moves it (1, counts x, counts x·y).
    index: usize,
    strides: [usize; 3],
    /// Set once the walk would leave the grid: the last block then lasts to the ray's end.
    last: bool,
}

impl BlockWalk {
    /// The walk from the block holding p(t).
    #[inline]
    fn new(origin: Vec3, dir: Vec3, t: f32, counts: [usize; 3]) -> BlockWalk {
        let p = origin + dir * t;
        let mut walk = BlockWalk {
            block: [0; 3],
            up: [false; 3],
            t_next: Vec3::INFINITY,
            inv_dir: dir.recip(),
            origin,
            dir,
            counts,
            index: 0,
            strides: [1, counts[0], counts[0] * counts[1]],
            last: false,
        };
        for a in 0..3 {
            walk.block[a] = (trunc(p[a].max(0.0)) / BLOCK).min(counts[a] - 1);
            walk.up[a] = dir[a] > 0.0;
            if dir[a] != 0.0 {
                walk.t_next[a] = walk.face(a);
            }
        }
        walk.index = walk.index_of_block();
        walk
    }

    /// The same ray's walk from the block holding p(t): [`BlockWalk::new`] without forming
    /// 1/dir again.
    #[inline(always)]
    fn restart(&self, t: f32) -> BlockWalk {
        let p = self.origin + self.dir * t;
        let mut walk = BlockWalk {
            t_next: Vec3::INFINITY,
            last: false,
            ..*self
        };
        for a in 0..3 {
            walk.block[a] = (trunc(p[a].max(0.0)) / BLOCK).min(self.counts[a] - 1);
            if self.dir[a] != 0.0 {
                walk.t_next[a] = walk.face(a);
            }
        }
        walk.index = walk.index_of_block();
        walk
    }

    /// The current block's index, formed from its coordinates.
    #[inline(always)]
    fn index_of_block(&self) -> usize {
        let [x, y, z] = self.block;
        x + self.counts[0] * (y + self.counts[1] * z)
    }

    /// The t at which the ray crosses the current block's next face along `axis`.
    #[inline(always)]
    fn face(&self, axis: usize) -> f32 {
        self.crossing(axis, self.block[axis] + usize::from(self.up[axis]))
    }

    /// The t at which the ray crosses the plane between blocks b − 1 and b along `axis`.
    #[inline(always)]
    fn crossing(&self, axis: usize, b: usize) -> f32 {
        ((b * BLOCK) as f32 - self.origin[axis]) * self.inv_dir[axis]
    }

    /// The current block's index in the block grid.
    #[inline(always)]
    fn index(&self) -> usize {
        self.index
    }

    /// The t at which the ray leaves the current block (∞ for the last).
    #[inline(always)]
    fn exit(&self) -> f32 {
        if self.last {
            f32::INFINITY
        } else {
            self.t_next.min_element()
        }
    }

    /// On to the next block: across the face the ray meets first. Returns the t at which it
    /// crosses it ([`BlockWalk::exit`] before the step, for a walk not yet at its last
    /// block).
    #[inline(always)]
    fn advance(&mut self) -> f32 {
        // One step written out per axis, so that each field access has a constant axis: with
        // the axis a variable, `Vec3`'s indexing branches on it at every access.
        let t = self.t_next;
        if t.x <= t.y && t.x <= t.z {
            self.step::<0>();
            t.x
        } else if t.y <= t.z {
            self.step::<1>();
            t.y
        } else {
            self.step::<2>();
            t.z
        }
    }

    /// One block on along axis `A` (or the last block, if that leaves the grid).
    #[inline(always)]
    fn step<const A: usize>(&mut self) {
        let b = self.block[A];
        if self.up[A] && b + 1 < self.counts[A] {
            self.block[A] = b + 1;
            self.index += self.strides[A];
        } else if !self.up[A] && b > 0 {
            self.block[A] = b - 1;
            self.index -= self.strides[A];
        } else {
            self.last = true;
            return;
        }
        self.t_next[A] = self.face(A);
    }

    /// Leaves the box of blocks `lo`–`hi` (inclusive; it holds the current block), on to
    /// the block the ray enters next. Returns the t at which the ray leaves the box (∞ if it
    /// ends inside). One jump — a new walk from the point where the ray leaves the box — if
    /// that walk's block ends past the current one (at a corner of two boxes rounding can
    /// land a jump back in the box just left, and two jumps then loop forever: found with a
    /// MIP seed at the ray's maximum), else from the current block; then block by block
    /// while rounding leaves the walk in the box.
    fn leave(&mut self, lo: [usize; 3], hi: [usize; 3]) -> f32 {
        let inside = |w: &BlockWalk| (0..3).all(|a| lo[a] <= w.block[a] && w.block[a] <= hi[a]);
        let mut d = f32::INFINITY;
        for a in 0..3 {
            if self.dir[a] != 0.0 {
                d = d.min(self.crossing(a, if self.up[a] { hi[a] + 1 } else { lo[a] }));
            }
        }
        let jump = self.restart(d);
        let mut t = self.exit();
        if d.is_finite() && jump.exit() > t {
            *self = jump;
            t = d;
        }
        while inside(self) {
            if self.last {
                return f32::INFINITY;
            }
            t = self.advance();
        }
        t
    }
}
// ANCHOR_END: walk

/// The unshaded compositing loop's inputs, copied out of the settings so that they stay in
/// registers.
struct Unshaded<'a> {
    taps: Taps<'a>,
    /// The corrected table.
    table: &'a CorrectedTable,
    /// The early-termination opacity.
    until: f32,
}

/// The ray's samples in voxel coordinates, four at a time: sample i at
/// `entry + dir·((i − 1 + offset)·step)` for i ≥ 1 and sample 0 at `entry`, in the lanes of one
/// vector per axis — the same operations in the same order as one sample at a time, so the
/// same positions to the bit.
#[derive(Clone, Copy)]
struct Positions {
    offset: f32,
    step: f32,
    /// The entry and the direction per axis, in all four lanes.
    entry4: [Vec4; 3],
    dir4: [Vec4; 3],
}

impl Positions {
    fn new(entry: Vec3, dir: Vec3, offset: f32, step: f32) -> Positions {
        let splat = |v: Vec3| [Vec4::splat(v.x), Vec4::splat(v.y), Vec4::splat(v.z)];
        Positions {
            offset,
            step,
            entry4: splat(entry),
            dir4: splat(dir),
        }
    }

    /// Where segment i starts, in world units along the ray from its entry.
    #[inline(always)]
    fn start(&self, i: u32) -> f32 {
        if i == 0 {
            0.0
        } else {
            (i as f32 - 1.0 + self.offset) * self.step
        }
    }

    /// Samples i, i + stride, i + 2·stride and i + 3·stride: (x, y, z) lanes, as
    /// [`Positions::start`] places them (sample 0 at the entry).
    #[inline(always)]
    fn strided(&self, i: u32, stride: u32) -> [Vec4; 3] {
        // Whole numbers below 2²⁴ (i + 3·stride is at most a few MAX_SEGMENTS), so the sum in
        // f32 is each index converted exactly.
        let s = stride as f32;
        let k = Vec4::splat(i as f32) + Vec4::new(0.0, s, 2.0 * s, 3.0 * s);
        let t = Vec4::select(
            k.cmpeq(Vec4::ZERO),
            Vec4::ZERO,
            (k - 1.0 + self.offset) * self.step,
        );
        let [ex, ey, ez] = self.entry4;
        let [dx, dy, dz] = self.dir4;
        [ex + dx * t, ey + dy * t, ez + dz * t]
    }

    /// Samples i, i + 1, i + 2 and i + 3: (x, y, z) lanes, as [`Positions::start`] places
    /// them — sample 0 at the entry itself, whatever the step (an infinite step made
    /// 0·∞ = NaN there: found by the render fuzzer).
    #[inline(always)]
    fn four(&self, i: u32) -> [Vec4; 3] {
        self.strided(i, 1)
    }
}

/// The lanes of `v` truncated to whole numbers, for lanes in [0, 2³¹): two instructions on
/// x86-64 (glam's `Vec4::trunc` handles every f32, in about eight).
#[inline(always)]
fn floor4(v: Vec4) -> Vec4 {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_cvtepi32_ps, _mm_cvttps_epi32};
        // SAFETY: SSE2 is part of the x86-64 baseline.
        unsafe { _mm_cvtepi32_ps(_mm_cvttps_epi32(v.into())).into() }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        v.trunc()
    }
}

/// Floats o and o + 1 of `a`, then of `b`, in two loads of two floats each.
#[inline(always)]
fn pair_lanes<const N: usize>(a: &[f32; N], b: &[f32; N], o: usize) -> Vec4 {
    assert!(o + 1 < N, "a pair lies in the cell's taps");
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{
            __m128i, _mm_castsi128_ps, _mm_loadl_epi64, _mm_unpacklo_epi64,
        };
        // SAFETY: SSE2 is part of the x86-64 baseline; each load reads the 8 bytes of floats
        // o and o + 1, inside the array (checked above), unaligned.
        unsafe {
            let lo = _mm_loadl_epi64(a.as_ptr().add(o).cast::<__m128i>());
            let hi = _mm_loadl_epi64(b.as_ptr().add(o).cast::<__m128i>());
            _mm_castsi128_ps(_mm_unpacklo_epi64(lo, hi)).into()
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        Vec4::new(a[o], a[o + 1], b[o], b[o + 1])
    }
}

/// Asks the CPU to start loading the cache lines of the cell whose first tap is `base` in
/// `nodes` (bricked per-node vectors: the taps at 0, DX, DY, DZ, … lie on four lines at
/// most), ahead of its use. A hint: it never faults, whatever the address.
#[inline(always)]
fn prefetch_cell<T>(nodes: &[T], base: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        // The lines of the taps' rows: for floats (32 of them, 128 bytes) three suffice.
        let rows: &[usize] = if size_of::<T>() <= 4 {
            &[0, DZ, DZ + DY + DX]
        } else {
            &[0, DY + DX, DZ, DZ + DY + DX]
        };
        for &o in rows {
            let p = nodes.as_ptr().wrapping_add(base + o).cast::<i8>();
            // SAFETY: SSE is part of the x86-64 baseline; a prefetch reads nothing and never
            // faults, so any address is sound.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (nodes, base);
    }
}

/// Lanes 0 and 2 of `a`, then of `b`.
#[inline(always)]
fn evens(a: Vec4, b: Vec4) -> Vec4 {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::_mm_shuffle_ps;
        // SAFETY: SSE is part of the x86-64 baseline.
        unsafe { _mm_shuffle_ps::<0b10_00_10_00>(a.into(), b.into()).into() }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        Vec4::new(a.x, a.z, b.x, b.z)
    }
}

/// Lanes 1 and 3 of `a`, then of `b`.
#[inline(always)]
fn odds(a: Vec4, b: Vec4) -> Vec4 {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::_mm_shuffle_ps;
        // SAFETY: SSE is part of the x86-64 baseline.
        unsafe { _mm_shuffle_ps::<0b11_01_11_01>(a.into(), b.into()).into() }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        Vec4::new(a.y, a.w, b.y, b.w)
    }
}

/// The lanes of `v` truncated to integers, for lanes in [0, 2³¹).
#[inline(always)]
fn trunc4(v: Vec4) -> [i32; 4] {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{__m128i, _mm_cvttps_epi32};
        // SAFETY: SSE2 is part of the x86-64 baseline; __m128i and [i32; 4] are both 16
        // plain bytes.
        unsafe { std::mem::transmute::<__m128i, [i32; 4]>(_mm_cvttps_epi32(v.into())) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        v.to_array().map(|x| x as i32)
    }
}

/// Per lane, from whole-number brick numbers below 2²⁴ and local tap offsets below
/// (BRICK + 1)³: the first tap brick·(BRICK + 1)³ + local, and the brick, as u32 (both below
/// 2³¹). On x86-64 in integer lanes: ·125 is ·128 − ·2 − ·1, three shifts and subtractions
/// for all four.
#[inline(always)]
fn bases4(brick: Vec4, local: Vec4) -> ([u32; 4], [u32; 4]) {
    const _: () = assert!(
        BRICK_NODES.pow(3) == 125,
        "the shifts below multiply by 125"
    );
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{
            __m128i, _mm_add_epi32, _mm_cvttps_epi32, _mm_slli_epi32, _mm_sub_epi32,
        };
        // SAFETY: SSE2 is part of the x86-64 baseline; __m128i and [u32; 4] are both 16
        // plain bytes.
        unsafe {
            let b = _mm_cvttps_epi32(brick.into());
            let b125 = _mm_sub_epi32(
                _mm_sub_epi32(_mm_slli_epi32::<7>(b), _mm_slli_epi32::<1>(b)),
                b,
            );
            let base = _mm_add_epi32(b125, _mm_cvttps_epi32(local.into()));
            (
                std::mem::transmute::<__m128i, [u32; 4]>(base),
                std::mem::transmute::<__m128i, [u32; 4]>(b),
            )
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let (b, l) = (brick.to_array(), local.to_array());
        (
            [0, 1, 2, 3].map(|k| b[k] as u32 * 125 + l[k] as u32),
            b.map(|x| x as u32),
        )
    }
}

/// Four samples located at once: per lane, the cell's first tap in the bricked copy, the
/// fractional position in the cell (x, y, z lanes), and the brick (= block) holding the cell.
#[derive(Clone, Copy)]
struct Located4 {
    base: [u32; 4],
    f: [Vec4; 3],
    block: [u32; 4],
}

impl Located4 {
    /// Lane k as [`Taps::locate`] places it.
    #[inline(always)]
    fn lane(&self, k: usize) -> Located {
        Located {
            base: self.base[k] as usize,
            f: Vec3::new(self.f[0][k], self.f[1][k], self.f[2][k]),
            block: self.block[k] as usize,
        }
    }

    /// The block of lane 0.
    #[inline(always)]
    fn block0(&self) -> usize {
        self.block[0] as usize
    }
}

/// Shading's inputs for a frame, copied out of the settings and prepared once.
#[derive(Clone, Copy)]
struct Lighting {
    phong: Prepared,
    light: Light,
    /// The field's zero-gradient guard ([`crate::gradient::zero_gradient`]).
    zero_gradient: f32,
    /// Whether a zero gradient's sample keeps its unlit colour (else the ray is flagged).
    guard: bool,
}

/// What shading knows and has met along one ray.
struct RayShading {
    /// The ray's unit light and eye directions (zero for none).
    to_light: Vec3,
    to_eye: Vec3,
    /// Whether a sample met the guard off (the pixel is then GUARD_WARNING).
    guard_hit: bool,
    /// Whether a sample met the guard on.
    guarded: bool,
}

impl RayShading {
    /// Along a ray of direction `dir` under `light`.
    fn new(dir: Vec3, light: Light) -> RayShading {
        let to_eye = -dir;
        RayShading {
            to_light: light.to_light(to_eye).normalize_or_zero(),
            to_eye: to_eye.normalize_or_zero(),
            guard_hit: false,
            guarded: false,
        }
    }
}

/// The colour α_Δ·rgb a visible sample v = (α_Δ·rgb, α_Δ) with gradient `g` adds: lit where
/// there is `lighting`, `None` where the guard is off and the gradient is zero (the sample
/// is then left out).
#[inline(always)]
fn lit_colour(
    lighting: Option<&Lighting>,
    g: Vec3,
    v: Vec4,
    ray: &mut RayShading,
) -> Option<Vec3> {
    let c = v.truncate();
    let Some(lighting) = lighting else {
        return Some(c);
    };
    let lit = match lighting.light {
        // Under a headlight N·V alone shades: (∇s·V)/‖∇s‖, N itself never formed, and the
        // colour shaded premultiplied.
        Light::Headlight => normal_length(g, lighting.zero_gradient).map(|len| {
            let cos = g.dot(ray.to_eye) / len;
            lighting.phong.shade_headlight_premultiplied(c, v.w, cos)
        }),
        Light::Directional(_) => normal(g, lighting.zero_gradient).map(|n| {
            lighting
                .phong
                .shade_unit(c / v.w, n, ray.to_light, ray.to_eye)
                * v.w
        }),
    };
    match lit {
        Some(c) => Some(c),
        None if lighting.guard => {
            ray.guarded = true;
            Some(c)
        }
        None => {
            ray.guard_hit = true;
            None
        }
    }
}

/// [`lit_colour`] under a headlight for four samples at once (gradients `g` as (∇s, 0),
/// values `v`, unit `to_eye`), for a [`Lighting`] whose shininess has lanes: per lane, the
/// colour with its α, (α_Δ·rgb lit, α_Δ), and, as a bit mask, which lanes have a normal
/// (those without are `lit_colour`'s guard cases, for the caller). Normals, N·V and Phong
/// in lanes, with the same operations as `lit_colour`, so the same colours to the bit.
#[inline(always)]
fn headlight_colours4(
    lighting: &Lighting,
    g: [Vec4; 4],
    v: [Vec4; 4],
    to_eye: Vec3,
) -> (Mat4, u32) {
    let lanes = |a: [Vec4; 4]| Mat4::from_cols(a[0], a[1], a[2], a[3]).transpose();
    let gm = lanes(g);
    let (gx, gy, gz) = (gm.x_axis, gm.y_axis, gm.z_axis);
    // `normal_length`: ‖g‖ finite and above the zero-gradient threshold; then N·V as
    // (g·V)/‖g‖.
    let len = (gx * gx + gy * gy + gz * gz).sqrt();
    let has_normal =
        (len.cmplt(Vec4::INFINITY) & len.cmpgt(Vec4::splat(lighting.zero_gradient))).bitmask();
    let e = to_eye;
    let cos = (gx * e.x + gy * e.y + gz * e.z) / len;
    let vm = lanes(v);
    let w = vm.w_axis;
    let [r, gr, b] = lighting
        .phong
        .shade_headlight4([vm.x_axis, vm.y_axis, vm.z_axis], w, cos)
        .unwrap_or_else(|| unreachable!("a whole shininess"));
    (lanes([r, gr, b, w]), has_normal)
}

/// `grad(p, at)`, out of line: the gradient at a sample the node gradients do not give (near
/// the grid's faces, or another estimator), which is rare enough that the loops calling it
/// are better off without its code.
#[cold]
#[inline(never)]
fn gradient_out_of_line(grad: &dyn Fn(Vec3, Located) -> Vec3, p: Vec3, at: Located) -> Vec3 {
    grad(p, at)
}

impl Taps<'_> {
    /// [`Taps::locate`] for four voxel positions (x, y, z lanes), lane by lane the same
    /// operations, so the same cells and fractions to the bit. The brick numbers are formed
    /// in f32, exact while there are at most 2²⁴ bricks ([`Taps::lanes`] says whether).
    #[inline(always)]
    fn locate4(&self, [x, y, z]: [Vec4; 3]) -> Located4 {
        // (Written out per axis and lane: `array::map` is not always inlined.)
        let cell = |p: Vec4, last: f32| floor4(p.max(Vec4::ZERO).min(Vec4::splat(last)));
        let (cx, cy, cz) = (
            cell(x, self.last.x),
            cell(y, self.last.y),
            cell(z, self.last.z),
        );
        let frac = |p: Vec4, c: Vec4| (p - c).clamp(Vec4::ZERO, Vec4::ONE);
        let f = [frac(x, cx), frac(y, cy), frac(z, cz)];
        let brick_of = |c: Vec4| floor4(c * (1.0 / BRICK as f32));
        let (bx, by, bz) = (brick_of(cx), brick_of(cy), brick_of(cz));
        let brick = bx + Vec4::splat(self.row) * (by + Vec4::splat(self.plane_rows) * bz);
        let local = (cx - bx * BRICK as f32)
            + (cy - by * BRICK as f32) * BRICK_NODES as f32
            + (cz - bz * BRICK as f32) * (BRICK_NODES * BRICK_NODES) as f32;
        let (base, block) = bases4(brick, local);
        Located4 { base, f, block }
    }

    /// The taps of the cell whose first tap is `base`: one bounds check for all eight (the
    /// farthest is DX + DY + DZ past the first).
    #[inline(always)]
    fn cell(&self, base: usize) -> &[f32; DX + DY + DZ + 1] {
        match self.bricks.get(base..base + DX + DY + DZ + 1) {
            Some(c) => c.try_into().unwrap_or_else(|_| unreachable!()),
            None => panic!("a cell's taps lie in one brick"),
        }
    }

    /// Whether [`Taps::locate4`]'s f32 brick numbers are exact for this grid (and its u32
    /// first taps, below 2²⁴·(BRICK + 1)³ < 2³¹, too).
    fn lanes(&self) -> bool {
        self.counts.iter().product::<usize>() <= 1 << 24
    }

    /// Trilinear reconstruction at four located samples: each lane's eight taps gathered
    /// into eight vectors and the seven lerps done once for all four — the values of
    /// [`Taps::at`] lane by lane.
    #[inline(always)]
    fn at_lanes(&self, at: &Located4) -> Vec4 {
        let (t0, t1, t2, t3) = (
            self.cell(at.base[0] as usize),
            self.cell(at.base[1] as usize),
            self.cell(at.base[2] as usize),
            self.cell(at.base[3] as usize),
        );
        // Per tap offset o, the neighbouring taps o and o + DX of the four cells, read in
        // pairs (two adjacent floats per load) and split into the o's and the o + DX's.
        let pairs = |o: usize| {
            let (a, b) = (pair_lanes(t0, t1, o), pair_lanes(t2, t3, o));
            (evens(a, b), odds(a, b))
        };
        let [fx, fy, fz] = at.f;
        let l = |a: Vec4, c: Vec4, t: Vec4| a + t * (c - a);
        let lx = |o: usize| {
            let (a, c) = pairs(o);
            l(a, c, fx)
        };
        let (c00, c10, c01, c11) = (lx(0), lx(DY), lx(DZ), lx(DZ + DY));
        l(l(c00, c10, fy), l(c01, c11, fy), fz)
    }
}

/// Four premultiplied samples (α·rgb, α), front to back, composited over the ray's (C, A):
/// among themselves first, as a tree — (c₀ over c₁) over (c₂ over c₃), where a over b = a +
/// (1 − α_a)·b — and then over (C, A). "Over" is associative, so this is compositing them
/// one after another up to rounding, but the ray's chain of dependent sums takes one step
/// instead of four: the sums within the group do not wait for the ray's.
#[inline(always)]
fn over4(ca: Vec4, [c0, c1, c2, c3]: [Vec4; 4]) -> Vec4 {
    let over = |front: Vec4, back: Vec4| front + (1.0 - front.w) * back;
    over(ca, over(over(c0, c1), over(c2, c3)))
}

impl Unshaded<'_> {
    /// Composites the full-length segments from `i` on (up to `end`) front to back, four
    /// reconstructed at once ([`Taps::at_lanes`]) and composited one after another, on
    /// through the blocks until A reaches the early-termination opacity or a group of four
    /// starts in a block that is not visible (`clear` > 0), where the walk takes over (and
    /// jumps where the clearance allows). Returns the first index not composited and the
    /// samples taken. No branch on α: an empty sample adds (1 − A)·0, which keeps the loop
    /// predictable.
    #[inline(always)]
    fn run(
        &self,
        acc: &mut Accumulator,
        (mut i, end): (u32, u32),
        positions: &Positions,
        clear: &[u8],
    ) -> (u32, u64) {
        // (C, A) in the lanes of one vector: one multiply-add per sample.
        let mut ca = acc.c.extend(acc.a);
        let start = i;
        let done = |ca: Vec4, acc: &mut Accumulator, i: u32| {
            *acc = Accumulator {
                c: ca.truncate(),
                a: ca.w,
            };
            (i, (i - start) as u64)
        };
        let mut next = self.taps.locate4(positions.four(i));
        while i < end {
            // The next four's cells, located a group ahead and fetched while these are
            // composited.
            let at = next;
            next = self.taps.locate4(positions.four(i + 4));
            for base in next.base {
                prefetch_cell(self.taps.bricks, base as usize);
            }
            if clear[at.block0()] > 0 {
                break;
            }
            // The last group's lanes past `end` are reconstructed and left out.
            let s = self.taps.at_lanes(&at);
            let v = self.table.lookup4(s);
            if v.iter().all(|v| v.cmpeq(Vec4::ZERO).all()) {
                // Four empty samples add nothing, (1 − A)·0 each: on to the next four.
                i = (i + 4).min(end);
                continue;
            }
            for v in v.into_iter().take((end - i) as usize) {
                ca += (1.0 - ca.w) * v;
                i += 1;
                if ca.w >= self.until {
                    return done(ca, acc, i);
                }
            }
        }
        done(ca, acc, i)
    }
}

/// The largest error the corrected table may make against correcting the interpolated
/// entry, per channel and per Δ₀ of ray, checked at three points in every table interval: a
/// step of k < 1 Δ₀ is held to TABLE_TOLERANCE·k per sample, since 1/k of its samples make
/// up one Δ₀ and their errors add up (found by the fuzzer: 1/255 per sample at k = 0.05 made
/// 5.6/255 over a ray).
pub const TABLE_TOLERANCE: f32 = 1.0 / 255.0;

/// The most table entries per LUT interval that [`corrected_table`] will use.
pub const MAX_REFINE: usize = 64;

/// The premultiplied, step-corrected lookup table of the fast path.
#[derive(Clone, Debug)]
pub struct CorrectedTable {
    /// (α_Δ·rgb, α_Δ) at x = j / `refine` LUT entries, j = 0 ..= (n − 1)·`refine`, the last
    /// repeated once so that a lookup's upper neighbour always exists.
    pub entries: Vec<Vec4>,
    /// Entries per LUT interval (m).
    pub refine: usize,
    /// Per table interval ((n − 1)·m + 1 of them, the last — to the repeated entry — never
    /// marked): whether a lookup there corrects the interpolated LUT entry exactly (with the
    /// reference's `powf`) instead of interpolating `entries`, because interpolating misses
    /// [`TABLE_TOLERANCE`] there.
    pub exact: Vec<bool>,
    /// The LUT, for the exact lookups.
    lut: Vec<Vec4>,
    /// x = s·`scale` in table entries.
    scale: f32,
    step_len: f32,
    delta0: f32,
}

/// The reference's classified sample for a segment of `step_len`: the LUT's `raw` (rgb, α)
/// with α corrected for the step, premultiplied: (α_Δ·rgb, α_Δ).
#[inline]
fn corrected(raw: Vec4, step_len: f32, delta0: f32) -> Vec4 {
    let a = opacity_correction(raw.w, step_len, delta0);
    (raw.truncate() * a).extend(a)
}

impl CorrectedTable {
    /// (α_Δ·rgb, α_Δ) at s: interpolated between the two entries around x = s·(n − 1)·m, or
    /// exact in an interval marked [`CorrectedTable::exact`]. A NaN sample is empty.
    #[inline(always)]
    fn lookup(&self, s: f32) -> Vec4 {
        // `max` maps a NaN to 0 (`clamp` would keep it and make a wild index); the lookup
        // there is replaced below.
        #[allow(clippy::manual_clamp)]
        let x = s.max(0.0).min(1.0) * self.scale;
        let e = trunc(x);
        let v = self.interpolate(e, x - e as f32, s);
        if s.is_nan() { Vec4::ZERO } else { v }
    }

    /// [`CorrectedTable::lookup`] for the four lanes of `s`: the table coordinates in the
    /// lanes of one vector (the same operations, so the same values), the entries read lane
    /// by lane.
    #[inline(always)]
    fn lookup4(&self, s: Vec4) -> [Vec4; 4] {
        // `Vec4::max` maps a NaN lane to 0, as f32::max does.
        let x = s.max(Vec4::ZERO).min(Vec4::ONE) * self.scale;
        let (e, f) = (trunc4(x), x - floor4(x));
        let at = |k: usize| self.interpolate(e[k] as usize, f[k], s[k]);
        let mut v = [at(0), at(1), at(2), at(3)];
        if s.is_nan_mask().any() {
            for (v, s) in v.iter_mut().zip(s.to_array()) {
                if s.is_nan() {
                    *v = Vec4::ZERO;
                }
            }
        }
        v
    }

    /// Table interval `e` at fraction `f` (the sample s for an exact interval). Its ends are
    /// read from `entries` itself — 16 bytes an entry, 32 KB for a 1024-entry LUT at m = 2,
    /// which stays in the L1 cache, where a copy of each interval with its flag would take
    /// 48 bytes an entry.
    #[inline(always)]
    fn interpolate(&self, e: usize, f: f32, s: f32) -> Vec4 {
        if self.exact[e] {
            return self.exact_at(s);
        }
        match self.entries.get(e..e + 2) {
            Some(&[lo, hi]) => lo.lerp(hi, f),
            _ => unreachable!("an interval has two ends"),
        }
    }

    /// What the reference computes at s: the interpolated LUT entry, corrected for the step
    /// (zero for NaN, as the LUT lookup is).
    #[cold]
    #[inline(never)]
    fn exact_at(&self, s: f32) -> Vec4 {
        let raw = crate::classification::lut_lookup(&self.lut, s);
        corrected(raw, self.step_len, self.delta0)
    }
}

/// The corrected table for segments of `step_len` (world units), m entries per interval of
/// the LUT. Its linear interpolation is checked against what the reference computes —
/// correct the interpolated LUT entry — at ¼, ½ and ¾ of every interval. The error of the
/// plain table (m = 1) is O(δα²·k(k − 1)) for a change δα across an entry and k = Δ/Δ₀,
/// large for an abrupt TF and long steps, and falls as 1/m²; near α = 1 with k < 1 the
/// correction (1 − α)^k has a singularity, and there it falls only as m^−k. So m is the
/// first of 1, the smooth estimate, and its doublings at which at most one interval in 64
/// misses [`TABLE_TOLERANCE`]·min(1, k) (or m = [`MAX_REFINE`]), and the intervals that
/// still miss are marked [`CorrectedTable::exact`]: lookups there correct exactly, as the reference does.
/// The table stays small, and every lookup is within the tolerance at the checked points.
pub fn corrected_table(lut: &Lut, step_len: f32, delta0: f32) -> CorrectedTable {
    let e = lut.entries();
    let n = e.len();
    // Per sample: the tolerance per Δ₀ of ray shared among the samples of one Δ₀.
    let tolerance = TABLE_TOLERANCE * (step_len / delta0).min(1.0);
    // What the reference computes at x ∈ [0, n − 1] (LUT-entry units).
    let exact = |x: f32| {
        let i = (x as usize).min(n - 2);
        corrected(e[i].lerp(e[i + 1], x - i as f32), step_len, delta0)
    };
    let build = |m: usize| -> Vec<Vec4> {
        let mut table: Vec<Vec4> = (0..=(n - 1) * m)
            .map(|j| exact(j as f32 / m as f32))
            .collect();
        table.push(table[table.len() - 1]);
        table
    };
    // The largest error of interpolating table interval j, at ¼, ½ and ¾ of it.
    let error = |table: &[Vec4], m: usize, j: usize| -> f32 {
        [0.25f32, 0.5, 0.75]
            .into_iter()
            .map(|t| {
                let x = (j as f32 + t) / m as f32;
                (table[j].lerp(table[j + 1], t) - exact(x))
                    .abs()
                    .max_element()
            })
            .fold(0.0, f32::max)
    };
    // Per table interval, whether it misses the tolerance; the last one (to the repeated
    // entry) is a constant and never does.
    let misses = |table: &[Vec4], m: usize| -> Vec<bool> {
        let mut out: Vec<bool> = (0..(n - 1) * m)
            .map(|j| error(table, m, j) > tolerance)
            .collect();
        out.push(false);
        out
    };
    let done = |entries: Vec<Vec4>, refine: usize, exact: Vec<bool>| CorrectedTable {
        entries,
        refine,
        exact,
        lut: e.to_vec(),
        scale: ((n - 1) * refine) as f32,
        step_len,
        delta0,
    };
    let plain = build(1);
    let missed = misses(&plain, 1);
    if !missed.contains(&true) {
        return done(plain, 1, missed);
    }
    // Where the TF is smooth the error falls as 1/m²: start from that estimate, and double.
    let e1 = (0..n - 1).map(|j| error(&plain, 1, j)).fold(0.0, f32::max);
    let mut m = ((e1 / tolerance).sqrt().ceil() as usize).clamp(2, MAX_REFINE);
    loop {
        let table = build(m);
        let missed = misses(&table, m);
        let count = missed.iter().filter(|&&x| x).count();
        if count * 64 <= (n - 1) * m || m == MAX_REFINE {
            return done(table, m, missed);
        }
        m = (2 * m).min(MAX_REFINE);
    }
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
    render_counted(field, lut, blocks, camera, settings).map(|(image, stats, _)| (image, stats))
}

/// What MIP's rays of a tile pass on to their neighbours: per column of the tile, where the
/// last ray traced there found its maximum (voxel coordinates), if it found one.
#[derive(Default)]
struct Maxima {
    at: [Option<Vec3>; crate::render::TILE as usize],
}

/// A sample near the grid's faces, where the reference's central differences have their
/// offsets clipped to the box.
struct FaceSample<'a, 'b> {
    taps: &'a Taps<'b>,
    /// The node gradients' interpolant at the sample, if there are node gradients.
    nodes: Option<Vec3>,
    /// The sample's voxel position, the offset h and the grid's last node per axis.
    pv: Vec3,
    h: f32,
    top: Vec3,
    spacing: Vec3,
}

impl FaceSample<'_, '_> {
    /// ∂s/∂x_A as the reference forms it: the node gradients' central difference where the
    /// sample lies at least h inside along A, else the one-sided quotient of the clipped
    /// offsets (0 where they coincide). One function per axis, so that A is a constant: a
    /// loop over the axes would index the vectors with a branch each time.
    #[inline(always)]
    fn axis<const A: usize>(&self) -> f32 {
        let (pv, h, top) = (self.pv, self.h, self.top[A]);
        if let Some(n) = self.nodes
            && pv[A] >= h
            && pv[A] <= top - h
        {
            return n[A];
        }
        let x = pv[A].clamp(0.0, top);
        let (lo, hi) = ((x - h).max(0.0), (x + h).min(top));
        let dx = (hi - lo) * self.spacing[A];
        if dx > 0.0 {
            let (mut a, mut b) = (pv, pv);
            a[A] = lo;
            b[A] = hi;
            (self.taps.sample(b) - self.taps.sample(a)) / dx
        } else {
            0.0
        }
    }
}

/// [`render`], with the samples each ray took, row by row (the acceleration lesson's
/// figure).
pub fn render_counted(
    field: &ScalarField,
    lut: &Lut,
    blocks: &Blocks,
    camera: &Camera,
    settings: &RenderSettings,
) -> Option<(Image, RenderStats, Vec<u32>)> {
    if !supports(settings) {
        return None;
    }
    let grid = field.grid();
    let dims = grid.dims();
    let spacing = grid.spacing();
    let box_max = grid.box_max();
    let delta0 = grid.delta0();
    let step_len = settings.step_len(delta0);
    let table = corrected_table(lut, step_len, delta0);
    let taps = Taps::new(blocks, dims);
    // Per block: may it be seen (composite: any opacity over its s-range), and how far to
    // the nearest that may; MIP's groups.
    let visibility = (settings.mode != Mode::Mip).then(|| blocks.visibility(lut));
    let (visible, clear) = visibility
        .as_deref()
        .map_or((&[][..], &[][..]), |v| (&v.visible[..], &v.clear[..]));
    let tops = match settings.mode {
        Mode::Mip => blocks.tops(),
        _ => &[],
    };
    let lookup = |s: f32| table.lookup(s);
    let inv_spacing = spacing.recip();
    let inv_step = step_len.recip();
    let central = settings.gradient.estimator == crate::gradient::Estimator::Central
        && settings.gradient.filter == Filter::Trilinear;
    let h = settings.gradient.h;
    let top = Vec3::new(
        (dims[0] - 1) as f32,
        (dims[1] - 1) as f32,
        (dims[2] - 1) as f32,
    );
    // ∇s by central differences; inside the grid the direct taps, at the faces the
    // reference (whose offsets are clipped there). With offsets of one voxel (the default),
    // the central difference of the trilinear interpolant, (s(p + e) − s(p − e)) / 2h_w, is
    // the trilinear interpolant of the nodes' central differences — shifting the taps by a
    // node commutes with interpolating them — so inside the grid it is read from the
    // precomputed node gradients: one interpolation of a vector instead of six of s.
    let node_gradients =
        (settings.shading.is_some() && central && h == 1.0).then(|| blocks.gradients(field));
    let interior_hi = top - h;
    let lighting = settings.shading.as_ref().map(|sh| Lighting {
        phong: sh.phong.prepare(),
        light: sh.light,
        zero_gradient: crate::gradient::zero_gradient(field),
        guard: settings.gradient_guard,
    });
    // Where the four lanes of a group are lit at once: a headlight and a whole shininess.
    let headlight4 = lighting
        .as_ref()
        .filter(|l| l.light == Light::Headlight && l.phong.has_lanes());
    let grad = |pv: Vec3, at: Located| -> Vec3 {
        if central && pv.cmpge(Vec3::splat(h)).all() && pv.cmple(top - h).all() {
            if let Some(nodes) = node_gradients {
                return taps.at4(nodes, at).truncate();
            }
            let d = |axis: Vec3, sp: f32| {
                (taps.sample(pv + axis * h) - taps.sample(pv - axis * h)) / (2.0 * h * sp)
            };
            Vec3::new(
                d(Vec3::X, spacing.x),
                d(Vec3::Y, spacing.y),
                d(Vec3::Z, spacing.z),
            )
        } else if central {
            // At the faces the reference's offsets x ± h are clipped to the box, making the
            // difference one-sided; the same quotients from the direct taps. Along an axis
            // on which the sample is still inside, the difference is a central one, which
            // the node gradients give as inside the grid (∂s/∂x of a node does not depend on
            // its y and z lying on a face).
            let nodes = node_gradients.map(|nodes| taps.at4(nodes, at).truncate());
            let face = FaceSample {
                taps: &taps,
                nodes,
                pv,
                h,
                top,
                spacing,
            };
            Vec3::new(face.axis::<0>(), face.axis::<1>(), face.axis::<2>())
        } else {
            gradient(field, pv, &settings.gradient)
        }
    };
    // Whether four samples may be located at once (a grid of at most 2²⁴ bricks).
    let lanes = taps.lanes();
    let unshaded = (settings.shading.is_none() && lanes).then_some(Unshaded {
        taps,
        table: &table,
        until: settings.early_termination,
    });
    let trace = |seen: &mut Maxima, x: u32, y: u32| -> (Vec3, u64) {
        let ray = camera.ray(x, y);
        let Some((t_entry, t_exit)) = ray.box_interval(Vec3::ZERO, box_max) else {
            return (settings.background, 0);
        };
        let offset = settings
            .jitter
            .map_or(1.0, |seed| jitter_offset(seed, x, y));
        // Clipping as the reference clips (no clip keeps the interval); a ray whose composite
        // the cap starts is the reference's.
        let (t_entry, t_exit) = match settings.clip.interval(grid, &ray, (t_entry, t_exit), 0.0)
        {
            None => return (settings.background, 0),
            Some(c) if c.through_plane && settings.clip.cap && settings.mode != Mode::Mip => {
                let r = crate::render::cast_ray(field, lut, &ray, settings, offset);
                return (r.colour, r.samples as u64);
            }
            Some(c) => (c.t_entry, c.t_exit),
        };
        let segments = Segments::new(t_exit - t_entry, step_len, offset);
        if segments.step_len > step_len {
            // A ray so long that its step was raised (traversal::MAX_SEGMENTS): the table is
            // for the nominal step, so this ray is the reference's.
            let r = crate::render::cast_ray(field, lut, &ray, settings, offset);
            return (r.colour, r.samples as u64);
        }
        let entry = (ray.origin + ray.dir * t_entry).clamp(Vec3::ZERO, box_max);
        // The ray in voxel coordinates: sample i at entry_v + dir_v·start(i).
        let (entry_v, dir_v) = (entry * inv_spacing, ray.dir * inv_spacing);
        let n = segments.len();
        let positions = Positions::new(entry_v, dir_v, offset.clamp(1e-4, 1.0), step_len);
        let start = |i: u32| positions.start(i);
        // ANCHOR: skip
        // The first segment index from `from` on whose start lies at or beyond t = d.
        let after = |d: f32, from: u32| {
            if !d.is_finite() {
                return n;
            }
            // Jump close (never past the answer), then step to the first start at or past d.
            let guess =
                ((d * inv_step + 1.0 - positions.offset).max(0.0) as u32).saturating_sub(1);
            let mut i = from.max(guess).min(n);
            while i < n && start(i) < d {
                i += 1;
            }
            i
        };
        // The start of the last segment: a block entered past it holds no sample.
        let t_last = start(n - 1);
        // ANCHOR_END: skip
        let mut taken = 0u64;
        match settings.mode {
            Mode::Mip => {
                // A seed for the maximum: the four samples nearest where the ray to the left
                // (or, first in its row of the tile, the ray above) found its maximum —
                // neighbouring rays mostly peak in the same feature — or, where there is no
                // such ray, probes once per block's length and the samples around the block
                // with the largest max. The order of a maximum does not matter, and every
                // seed value is one of the ray's own samples, so the front-to-back pass that
                // follows still finds exactly the ray's maximum — it just skips more blocks
                // (those not above the seed).
                // (At most n: probes past the ray are never taken, and i + 3·stride stays
                // far below 2²⁴.)
                let stride =
                    ((BLOCK as f32 / (dir_v.length() * step_len)).max(1.0) as u32).min(n);
                // The largest of the first `count` lanes of four located samples (f32::max
                // ignores a NaN sample, and so does this).
                let lanes_max = |at: &Located4, count: u32| {
                    let s = taps.at_lanes(at);
                    let valid = Vec4::new(0.0, 1.0, 2.0, 3.0).cmplt(Vec4::splat(count as f32))
                        & s.cmpeq(s);
                    Vec4::select(valid, s, Vec4::NEG_INFINITY).max_element()
                };
                let column = (x % crate::render::TILE) as usize;
                let mut max = f32::NEG_INFINITY;
                // Where `max` was found: sample `arg` or one of the three after it.
                let mut arg = None;
                let neighbour = column.checked_sub(1).or(Some(column));
                if let Some(p) = neighbour.and_then(|c| seen.at[c]).filter(|_| lanes) {
                    // The sample nearest p's projection on the ray, and its neighbours.
                    let t = (p - entry_v).dot(dir_v) / dir_v.length_squared();
                    let j = ((t * inv_step + 1.0 - positions.offset).max(0.0) as u32)
                        .saturating_sub(1)
                        .min(n - 1);
                    let m = lanes_max(&taps.locate4(positions.four(j)), n - j);
                    taken += u64::from((n - j).min(4));
                    if m > max {
                        (max, arg) = (m, Some(j));
                    }
                }
                // Probes four at a time, the first largest kept (as one at a time would).
                let mut best = (f32::NEG_INFINITY, 0u32);
                let mut j = if arg.is_none() { 0 } else { n };
                while j < n {
                    let probes = if lanes {
                        taps.locate4(positions.strided(j, stride))
                            .block
                            .map(|b| b as usize)
                    } else {
                        let one = |k: u32| taps.locate(entry_v + dir_v * start(j + k * stride));
                        [one(0).block, one(1).block, one(2).block, one(3).block]
                    };
                    for (k, &block) in probes.iter().enumerate() {
                        let probe = j + k as u32 * stride;
                        if probe >= n {
                            break;
                        }
                        let top = tops[block].0;
                        if top > best.0 {
                            best = (top, probe);
                        }
                    }
                    j += 4 * stride;
                }
                if best.0 > max && lanes {
                    // The samples around the best probe, four at a time.
                    let (from, to) = (best.1.saturating_sub(stride), (best.1 + stride).min(n));
                    let mut j = from;
                    while j < to {
                        let m = lanes_max(&taps.locate4(positions.four(j)), to - j);
                        if m > max {
                            (max, arg) = (m, Some(j));
                        }
                        j = (j + 4).min(to);
                    }
                    taken += u64::from(to - from);
                } else if best.0 > max {
                    let from = best.1.saturating_sub(stride);
                    for j in from..(best.1 + stride).min(n) {
                        max = max.max(taps.sample(entry_v + dir_v * start(j)));
                        taken += 1;
                    }
                }
                // Block by block (t_in: where the ray enters the walk's block): one that
                // cannot beat the maximum is passed — its whole group if that cannot either
                // — and the samples of one that can are taken.
                let mut walk = BlockWalk::new(entry_v, dir_v, 0.0, blocks.counts);
                let (mut t_in, mut i) = (0.0, 0);
                while t_in <= t_last {
                    let (top, group_top) = tops[walk.index()];
                    if top > max {
                        let exit = walk.exit();
                        i = after(t_in, i);
                        if lanes {
                            // Four at a time, on through the blocks while they can beat
                            // the maximum; the walk resumes from where that stops.
                            let from = i;
                            let mut next = taps.locate4(positions.four(i));
                            while i < n {
                                // The next four located a group ahead, their taps fetched.
                                let at = next;
                                next = taps.locate4(positions.four(i + 4));
                                for base in next.base {
                                    prefetch_cell(taps.bricks, base as usize);
                                }
                                if tops[at.block0()].0 <= max {
                                    break;
                                }
                                // Lanes past the ray's last sample, and NaN ones, left out.
                                let m = lanes_max(&at, n - i);
                                if m > max {
                                    (max, arg) = (m, Some(i));
                                }
                                i = (i + 4).min(n);
                            }
                            taken += u64::from(i - from);
                            if i > from {
                                if i == n {
                                    break;
                                }
                                t_in = start(i);
                                walk = walk.restart(t_in);
                                continue;
                            }
                        }
                        let end = after(exit, i);
                        while i < end {
                            // A NaN sample is never larger.
                            let s = taps.sample(entry_v + dir_v * start(i));
                            if s > max {
                                (max, arg) = (s, Some(i));
                            }
                            taken += 1;
                            i += 1;
                        }
                        if walk.last {
                            break;
                        }
                        t_in = exit;
                        walk.advance();
                    } else if group_top <= max {
                        let lo = walk.block.map(|b| b / GROUP * GROUP);
                        let hi =
                            [0, 1, 2].map(|a| (lo[a] + GROUP - 1).min(blocks.counts[a] - 1));
                        t_in = walk.leave(lo, hi);
                    } else if walk.last {
                        break;
                    } else {
                        t_in = walk.advance();
                    }
                }
                // The exit point, as the reference's left rule also visits — where its
                // block's max can beat the maximum (a trilinear sample never exceeds its
                // cell's nodes, so elsewhere it cannot).
                let exit_v = entry_v + dir_v * segments.length;
                let at = taps.locate(exit_v);
                let mut at_exit = false;
                if tops[at.block].0 > max {
                    let s = taps.at(at);
                    taken += 1;
                    if s > max {
                        (max, at_exit) = (s, true);
                    }
                }
                if at_exit {
                    seen.at[column] = Some(exit_v);
                } else if let Some(i) = arg {
                    seen.at[column] = Some(entry_v + dir_v * start(i));
                }
                let colour = if max == f32::NEG_INFINITY {
                    settings.background
                } else {
                    match settings.scalar_colour {
                        ScalarColour::Grey => Vec3::splat(max.clamp(0.0, 1.0)),
                        ScalarColour::Tf => lut.classify(max).truncate(),
                    }
                };
                (colour, taken)
            }
            _ => {
                // Copies of what the loops below read every group, so that they are not
                // read through the closure's references each time.
                let (h, interior_hi, delta0) = (h, interior_hi, delta0);
                let (taps, node_gradients, clear, visible) =
                    (taps, node_gradients, clear, visible);
                let headlight4 = headlight4.copied();
                let until = settings.early_termination;
                let mut acc = Accumulator::default();
                let lighting = lighting.as_ref();
                let mut state = RayShading::new(
                    ray.dir,
                    settings
                        .shading
                        .as_ref()
                        .map_or(Light::Headlight, |sh| sh.light),
                );
                // Block by block (t_in: where the ray enters the walk's block): an invisible
                // one is passed — with its clearance r, the whole cube of blocks within r − 1
                // of it — and a visible one's samples (those starting from t_in until the ray
                // leaves it) are composited.
                let mut walk = BlockWalk::new(entry_v, dir_v, 0.0, blocks.counts);
                let (mut t_in, mut i) = (0.0, 0);
                // Whether i is already the first sample from t_in (the last block visible).
                let mut synced = true;
                'ray: while t_in <= t_last {
                    let b = walk.index();
                    if !visible[b] {
                        let r = usize::from(clear[b]);
                        if r > 1 {
                            let lo = walk.block.map(|x| x.saturating_sub(r - 1));
                            let hi = [0, 1, 2]
                                .map(|a| (walk.block[a] + r - 1).min(blocks.counts[a] - 1));
                            t_in = walk.leave(lo, hi);
                        } else if walk.last {
                            break;
                        } else {
                            t_in = walk.advance();
                        }
                        synced = false;
                        continue;
                    }
                    let exit = walk.exit();
                    if !synced {
                        i = after(t_in, i);
                        synced = true;
                    }
                    let end = after(exit, i);
                    while i < end {
                        if let Some(u) = unshaded
                            .as_ref()
                            .filter(|_| i + 1 < n && (i > 0 || offset >= 1.0))
                        {
                            // Unshaded, full-length segments: the tight loop, on through
                            // the blocks until a jump pays; the walk resumes from where it
                            // stopped.
                            let (next, run_taken) =
                                u.run(&mut acc, (i, n - 1), &positions, clear);
                            taken += run_taken;
                            if acc.a >= settings.early_termination {
                                break 'ray;
                            }
                            if next > i {
                                i = next;
                                t_in = start(i);
                                walk = walk.restart(t_in);
                                continue 'ray;
                            }
                        } else if lanes && i + 1 < n && (i > 0 || offset >= 1.0) {
                            // Shaded, full-length segments: located and reconstructed four
                            // at a time, on through the blocks until a jump pays, and lit
                            // where visible (four at once under a headlight).
                            let from = i;
                            let mut p_next = positions.four(i);
                            let mut next = taps.locate4(p_next);
                            let mut s_next = taps.at_lanes(&next);
                            // (C, A) in the lanes of one vector.
                            let mut ca = acc.c.extend(acc.a);
                            'lanes: while i + 1 < n {
                                let (p, at, s) = (p_next, next, s_next);
                                // The next four's cells, located a group ahead so that their
                                // node gradients can be fetched while these are lit.
                                p_next = positions.four(i + 4);
                                next = taps.locate4(p_next);
                                if let Some(nodes) = node_gradients {
                                    for base in next.base {
                                        prefetch_cell(nodes, base as usize);
                                    }
                                }
                                if clear[at.block0()] > 0 {
                                    break;
                                }
                                // The next four reconstructed a group ahead too, so that
                                // their scalar taps' loads complete while these are lit.
                                s_next = taps.at_lanes(&next);
                                let v = table.lookup4(s);
                                let count = (n - 1 - i).min(4);
                                if v[0].w <= 0.0
                                    && v[1].w <= 0.0
                                    && v[2].w <= 0.0
                                    && v[3].w <= 0.0
                                {
                                    // Four empty samples: nothing to light or add.
                                    i += count;
                                    continue;
                                }
                                // The visible lanes' gradients first, so that their loads
                                // (from a large array) overlap. The lanes inside the
                                // interior, whose ∇s the node gradients give (as `grad` tests
                                // it, lane by lane):
                                let inside = match node_gradients {
                                    Some(_) => {
                                        let within = |q: Vec4, hi: f32| {
                                            q.cmpge(Vec4::splat(h)) & q.cmple(Vec4::splat(hi))
                                        };
                                        (within(p[0], interior_hi.x)
                                            & within(p[1], interior_hi.y)
                                            & within(p[2], interior_hi.z))
                                        .bitmask()
                                    }
                                    None => 0,
                                };
                                // (As (∂s/∂x, ∂s/∂y, ∂s/∂z, 0): four of them stay in vector
                                // registers where four Vec3 went through the stack.)
                                let gradient = |k: usize| match node_gradients {
                                    _ if v[k].w <= 0.0 => Vec4::ZERO,
                                    Some(nodes) if inside & (1 << k) != 0 => {
                                        taps.at4(nodes, at.lane(k))
                                    }
                                    _ => gradient_out_of_line(
                                        &grad,
                                        Vec3::new(p[0][k], p[1][k], p[2][k]),
                                        at.lane(k),
                                    )
                                    .extend(0.0),
                                };
                                let g = [gradient(0), gradient(1), gradient(2), gradient(3)];
                                if let Some(light) = &headlight4 {
                                    let (shaded, has_normal) =
                                        headlight_colours4(light, g, v, state.to_eye);
                                    // The group at once ([`over4`]), where none of its
                                    // visible samples meets the guard (the invisible ones
                                    // add nothing). A group that takes A to the
                                    // early-termination opacity is composited again one
                                    // sample at a time, so the ray ends where the
                                    // reference's does.
                                    let alphas = Vec4::new(v[0].w, v[1].w, v[2].w, v[3].w);
                                    let lit =
                                        alphas.cmpgt(Vec4::ZERO).bitmask() & ((1 << count) - 1);
                                    if lit & !has_normal == 0 {
                                        let col = |k: usize| {
                                            if lit & (1 << k) != 0 {
                                                shaded.col(k)
                                            } else {
                                                Vec4::ZERO
                                            }
                                        };
                                        let next = over4(ca, [col(0), col(1), col(2), col(3)]);
                                        if next.w < until {
                                            ca = next;
                                            i += count;
                                            continue;
                                        }
                                    }
                                    // Indexed: k also picks the lane's bit in the masks and its shaded colour.
                                    #[allow(clippy::needless_range_loop)]
                                    for k in 0..count as usize {
                                        i += 1;
                                        if v[k].w > 0.0 {
                                            let c = if has_normal & (1 << k) != 0 {
                                                shaded.col(k)
                                            } else if light.guard {
                                                state.guarded = true;
                                                v[k]
                                            } else {
                                                state.guard_hit = true;
                                                continue;
                                            };
                                            ca += (1.0 - ca.w) * c;
                                            if ca.w >= until {
                                                break 'lanes;
                                            }
                                        }
                                    }
                                    continue;
                                }
                                for k in 0..count as usize {
                                    i += 1;
                                    if v[k].w > 0.0
                                        && let Some(c) = lit_colour(
                                            lighting,
                                            g[k].truncate(),
                                            v[k],
                                            &mut state,
                                        )
                                    {
                                        ca += (1.0 - ca.w) * c.extend(v[k].w);
                                        if ca.w >= until {
                                            break 'lanes;
                                        }
                                    }
                                }
                            }
                            acc = Accumulator {
                                c: ca.truncate(),
                                a: ca.w,
                            };
                            taken += u64::from(i - from);
                            if acc.a >= settings.early_termination {
                                break 'ray;
                            }
                            if i > from {
                                t_in = start(i);
                                walk = walk.restart(t_in);
                                continue 'ray;
                            }
                        }
                        let pv = entry_v + dir_v * start(i);
                        let at = taps.locate(pv);
                        taken += 1;
                        let s = taps.at(at);
                        let mut v = lookup(s);
                        if v.w > 0.0 {
                            if i + 1 == n || (i == 0 && offset < 1.0) {
                                // The last segment, and a jittered first one, are shorter:
                                // corrected exactly.
                                let (_, len) = segments.get(i);
                                v = corrected(lut.classify(s), len, delta0);
                            }
                            let g = if settings.shading.is_some() {
                                grad(pv, at)
                            } else {
                                Vec3::ZERO
                            };
                            if let Some(c) = lit_colour(lighting, g, v, &mut state) {
                                acc.front_to_back(c, v.w);
                                if acc.a >= settings.early_termination {
                                    break 'ray;
                                }
                            }
                        }
                        i += 1;
                    }
                    if walk.last {
                        break;
                    }
                    t_in = exit;
                    walk.advance();
                }
                let colour = crate::render::guard_pixel(
                    acc.finish(settings.background),
                    state.guard_hit,
                    settings.highlight_guarded && state.guarded,
                );
                (colour, taken)
            }
        }
    };
    // Tiles in parallel: the rays of a tile pass through the same few bricks, which then stay
    // in the core's cache from one ray to the next (a whole row of rays sweeps a sheet of
    // bricks larger than the cache).
    let traced = crate::render::per_pixel_tiled(
        camera.width,
        camera.height,
        crate::render::TILE,
        &|_| {},
        trace,
    );
    let samples = traced.iter().map(|&(_, n)| n).sum();
    let counts = traced
        .iter()
        .map(|&(_, n)| n.min(u32::MAX as u64) as u32)
        .collect();
    let pixels = traced.into_iter().map(|(c, _)| c).collect();
    let stats = RenderStats {
        rays: camera.width as u64 * camera.height as u64,
        samples,
    };
    Some((
        Image {
            width: camera.width,
            height: camera.height,
            pixels,
        },
        stats,
        counts,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The block walk visits, in order, exactly the blocks a ray crosses: each block's
        /// exit t is where the ray leaves it, the next block shares a face with it, and the
        /// walk ends in the block holding the ray's end (rays from any point of a 16³-block
        /// grid, any direction).
        #[test]
        fn the_walk_crosses_the_blocks_in_order(
            o in prop::array::uniform3(0.0f32..64.0),
            d in prop::array::uniform3(-1.0f32..1.0),
        ) {
            let (origin, dir) = (Vec3::from_array(o), Vec3::from_array(d));
            prop_assume!(dir.length() > 1e-3);
            let counts = [16; 3];
            let mut walk = BlockWalk::new(origin, dir, 0.0, counts);
            let mut t_in = 0.0f32;
            let mut steps = 0;
            while !walk.last {
                let exit = walk.exit();
                prop_assert!(exit >= t_in);
                // The middle of the block's stretch of ray lies in the block.
                let mid = origin + dir * ((t_in + exit) / 2.0);
                for a in 0..3 {
                    let b = walk.block[a] as f32 * BLOCK as f32;
                    prop_assert!(mid[a] >= b - 1e-3 && mid[a] <= b + BLOCK as f32 + 1e-3);
                }
                // The index kept step by step is the block's.
                prop_assert_eq!(walk.index(), walk.index_of_block());
                let before = walk.block;
                // A step crosses where the block's stretch ends.
                prop_assert_eq!(walk.advance(), exit);
                if !walk.last {
                    let moved: usize = (0..3).map(|a| before[a].abs_diff(walk.block[a])).sum();
                    prop_assert_eq!(moved, 1);
                }
                t_in = exit;
                steps += 1;
                prop_assert!(steps <= 3 * 16);
            }
        }

        /// A walk restarted at t is the walk begun there: the same block, faces and
        /// directions (rays from any point of a 16³-block grid, any direction, any t).
        #[test]
        fn a_restarted_walk_is_a_new_one(
            o in prop::array::uniform3(0.0f32..64.0),
            d in prop::array::uniform3(-1.0f32..1.0),
            t in 0.0f32..80.0,
        ) {
            let (origin, dir) = (Vec3::from_array(o), Vec3::from_array(d));
            // (A grid of unequal counts, so that the index's strides are told apart.)
            let counts = [16, 11, 7];
            let (one, mut two) = (
                BlockWalk::new(origin, dir, t, counts),
                BlockWalk::new(origin, dir, 0.0, counts).restart(t),
            );
            prop_assert_eq!((one.block, one.up, one.last), (two.block, two.up, two.last));
            prop_assert_eq!(one.t_next.to_array().map(f32::to_bits), two.t_next.to_array().map(f32::to_bits));
            // The index kept step by step stays the block's.
            while !two.last {
                prop_assert_eq!(two.index(), two.index_of_block());
                two.advance();
            }
        }

        /// Leaving boxes of blocks always moves on: for a ray through a corner shared by
        /// several boxes (where rounding can put the jump's landing point back in the box
        /// just left), each `leave` lands outside its box with t no earlier than before, and
        /// a walk that leaves box after box ends in a bounded number of leaves.
        #[test]
        fn leaving_boxes_always_moves_on(
            corner in prop::array::uniform3(1usize..15),
            d in prop::array::uniform3(-1.0f32..1.0),
            back in 1.0f32..60.0,
            size in 1usize..4,
        ) {
            let dir = Vec3::from_array(d);
            prop_assume!(dir.length() > 1e-3);
            let c = Vec3::new(corner[0] as f32, corner[1] as f32, corner[2] as f32) * BLOCK as f32;
            let origin = c - dir * back;
            let counts = [16; 3];
            let mut walk = BlockWalk::new(origin, dir, 0.0, counts);
            let mut t = 0.0f32;
            let mut leaves = 0;
            while !walk.last {
                let lo = walk.block.map(|b| b / size * size);
                let hi = lo.map(|l| (l + size - 1).min(15));
                let next = walk.leave(lo, hi);
                prop_assert!(next >= t, "{next} after {t}");
                if !next.is_finite() {
                    break;
                }
                let inside = (0..3).all(|a| lo[a] <= walk.block[a] && walk.block[a] <= hi[a]);
                prop_assert!(!inside || walk.last);
                t = next;
                leaves += 1;
                prop_assert!(leaves <= 3 * 16);
            }
        }

        /// A group of four composited as a tree over the ray's (C, A) is the four composited
        /// one after another, to 1e-6 (a few ulps of values in [0, 1]: "over" is
        /// associative, only the rounding differs), for any premultiplied samples.
        #[test]
        fn four_over_at_once_is_four_in_order(
            front in (0.0f32..=1.0, prop::array::uniform3(0.0f32..=1.0)),
            samples in prop::array::uniform4((0.0f32..=1.0, prop::array::uniform3(0.0f32..=1.0))),
        ) {
            let premultiplied = |(a, rgb): (f32, [f32; 3])| (Vec3::from_array(rgb) * a).extend(a);
            let (ca, c) = (premultiplied(front), samples.map(premultiplied));
            let mut one_by_one = ca;
            for c in c {
                one_by_one += (1.0 - one_by_one.w) * c;
            }
            let tree = over4(ca, c);
            prop_assert!((tree - one_by_one).abs().max_element() < 1e-6, "{tree} vs {one_by_one}");
        }

        /// Four samples located and reconstructed at once are the scalar path's, lane by
        /// lane and to the bit: the same cell, fractions, block and value, for positions
        /// anywhere in (and a little outside) a grid of uneven size; and the table's four-lane
        /// lookup is its scalar one, NaN included.
        #[test]
        fn four_lanes_are_four_scalar_samples(
            dims in prop::array::uniform3(2usize..19),
            p in prop::collection::vec(prop::array::uniform3(-1.5f32..20.0), 4),
            nan in prop::option::of(0usize..4),
        ) {
            let field = ScalarField::from_fn(dims, Vec3::ONE, |i, j, k| {
                ((i * 7 + j * 3 + k * 5) % 11) as f32 / 10.0
            })
            .unwrap();
            let blocks = Blocks::new(&field);
            let taps = Taps::new(&blocks, dims);
            prop_assert!(taps.lanes());
            let axis = |a: usize| Vec4::new(p[0][a], p[1][a], p[2][a], p[3][a]);
            let at = taps.locate4([axis(0), axis(1), axis(2)]);
            let s = taps.at_lanes(&at);
            // The ramp at a quarter step has exact intervals (near α = 1) beside interpolated ones.
            let lut = crate::classification::preset("ramp").unwrap().lut(1024);
            let table = corrected_table(&lut, 0.25, 1.0);
            prop_assert!(table.exact.contains(&true));
            let mut samples = s;
            if let Some(k) = nan {
                samples[k] = f32::NAN;
            }
            let looked = table.lookup4(samples);
            for k in 0..4 {
                let one = taps.locate(Vec3::from_array(p[k]));
                let two = at.lane(k);
                prop_assert_eq!((one.base, one.block), (two.base, two.block));
                prop_assert_eq!(one.f.to_array().map(f32::to_bits), two.f.to_array().map(f32::to_bits));
                prop_assert_eq!(taps.at(one).to_bits(), s[k].to_bits());
                let scalar = table.lookup(samples[k]);
                prop_assert_eq!(scalar.to_array().map(f32::to_bits), looked[k].to_array().map(f32::to_bits));
            }
        }

        /// The two-pass clearance is the chessboard distance to the nearest visible block,
        /// checked against the brute-force minimum over all visible blocks.
        #[test]
        fn clearance_is_the_chessboard_distance(
            counts in prop::array::uniform3(1usize..7),
            cells in prop::collection::vec(prop::bool::weighted(0.15), 216),
        ) {
            let len = counts.iter().product::<usize>();
            let visible = &cells[..len];
            let d = clearance(visible, counts);
            let xyz = |n: usize| {
                [n % counts[0], (n / counts[0]) % counts[1], n / (counts[0] * counts[1])]
            };
            for (n, &dn) in d.iter().enumerate() {
                let p = xyz(n);
                let brute = (0..len)
                    .filter(|&m| visible[m])
                    .map(|m| {
                        let q = xyz(m);
                        (0..3).map(|a| p[a].abs_diff(q[a])).max().unwrap()
                    })
                    .min()
                    .map_or(u8::MAX, |v| v.min(255) as u8);
                prop_assert_eq!(dn, brute, "block {:?}", p);
            }
        }
    }

    /// Four samples lit at once under a headlight are four `lit_colour`s, to the bit: the
    /// colour where a lane has a normal, and no normal exactly where `lit_colour` meets the
    /// guard (zero, tiny, huge and NaN gradients included).
    #[test]
    fn four_lit_lanes_are_four_lit_samples() {
        use crate::illumination::Phong;
        let lighting = Lighting {
            phong: Phong::default().prepare(),
            light: Light::Headlight,
            zero_gradient: crate::gradient::ZERO_GRADIENT / 0.5,
            guard: true,
        };
        let mut rng = 0x2545_f491_u32;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 17;
            rng ^= rng << 5;
            rng as f32 / u32::MAX as f32
        };
        let special = [
            Vec3::ZERO,
            Vec3::splat(1e-5),
            Vec3::splat(f32::MAX),
            Vec3::NAN,
        ];
        for round in 0..500 {
            let to_eye = Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5).normalize();
            let g: [Vec3; 4] = std::array::from_fn(|k| match (round + k) % 7 {
                0..4 if round % 3 == 0 => special[(round + k) % 4],
                _ => Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5) * 4.0,
            });
            let v: [Vec4; 4] = std::array::from_fn(|_| {
                let a = next().max(1e-3);
                Vec4::new(next() * a, next() * a, next() * a, a)
            });
            let (four, has_normal) =
                headlight_colours4(&lighting, g.map(|g| g.extend(0.0)), v, to_eye);
            for k in 0..4 {
                let mut ray = RayShading {
                    to_light: to_eye,
                    to_eye,
                    guard_hit: false,
                    guarded: false,
                };
                let one = lit_colour(Some(&lighting), g[k], v[k], &mut ray).unwrap();
                assert_eq!(
                    has_normal & (1 << k) == 0,
                    ray.guarded,
                    "lane {k}: {:?}",
                    g[k]
                );
                if !ray.guarded {
                    let lane = four.col(k);
                    assert_eq!(
                        lane.truncate().to_array().map(f32::to_bits),
                        one.to_array().map(f32::to_bits),
                        "lane {k}: {:?}",
                        g[k]
                    );
                    assert_eq!(lane.w.to_bits(), v[k].w.to_bits());
                }
            }
        }
    }

    /// Four positions at once are the scalar starts', lane by lane and to the bit (or both
    /// NaN), for any sample index, jitter offset and step — an infinite one included, where
    /// sample 0 must still lie at the entry (0·∞ is NaN: found by the render fuzzer).
    #[test]
    fn four_positions_are_the_scalar_ones() {
        for step in [0.5, 3.0, f32::INFINITY] {
            for offset in [1e-4, 0.3, 1.0] {
                let (entry, dir) = (Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.5, 0.0, -0.25));
                let p = Positions::new(entry, dir, offset, step);
                for (i, stride) in [(0, 1), (1, 1), (5, 1), (0, 3), (2, 7)] {
                    let lanes = p.strided(i, stride);
                    for k in 0..4 {
                        let one = entry + dir * p.start(i + k * stride);
                        for a in 0..3 {
                            let (x, y) = (one[a], lanes[a][k as usize]);
                            assert!(
                                x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()),
                                "step {step}, offset {offset}, sample {}: {x} vs {y}",
                                i + k * stride
                            );
                        }
                    }
                    if stride == 1 {
                        assert_eq!(
                            p.four(i).map(|v| v.to_array().map(f32::to_bits)),
                            lanes.map(|v| v.to_array().map(f32::to_bits))
                        );
                    }
                }
                assert_eq!(p.four(0).map(|v| v.x), entry.to_array());
            }
        }
    }

    /// The corrected table holds its tolerance against what the reference computes, checked
    /// here at 31 points per interval (the table itself checks three): within 1.5× the
    /// tolerance (the slack covers the points between the checked ones). A smooth TF at a
    /// short step needs little or no refinement; an abrupt one at a long step needs more; a
    /// ramp to α = 1 at a short step (the (1 − α)^k singularity) has a few exact intervals,
    /// at most one in 64.
    #[test]
    fn corrected_table_holds_its_tolerance() {
        use crate::classification::preset;
        let abrupt = crate::classification::TransferFunction::new(vec![
            crate::classification::ControlPoint {
                s: 0.5,
                rgba: [0.0, 0.0, 0.0, 0.0],
            },
            crate::classification::ControlPoint {
                s: 0.52,
                rgba: [1.0, 0.5, 0.2, 1.0],
            },
        ])
        .unwrap();
        let mut found = Vec::new();
        for (tf, n, k) in [
            (preset("ramp").unwrap(), 1024, 0.5),
            (preset("spectrum").unwrap(), 256, 1.0),
            (preset("peak").unwrap(), 1024, 0.5),
            (abrupt.clone(), 64, 0.25),
            (abrupt, 64, 8.0),
            (preset("ramp").unwrap(), 1024, 0.25),
        ] {
            let lut = tf.lut(n);
            let table = corrected_table(&lut, k, 1.0);
            let exact_intervals = table.exact.iter().filter(|&&x| x).count();
            found.push((table.refine, exact_intervals));
            assert!(exact_intervals * 64 <= (n - 1) * table.refine, "{found:?}");
            for q in 0..=(n - 1) * 31 {
                let s = q as f32 / ((n - 1) * 31) as f32;
                let exact = corrected(lut.classify(s), k, 1.0);
                let got = table.lookup(s);
                assert!(
                    (got - exact).abs().max_element() <= 1.5 * TABLE_TOLERANCE * k.min(1.0),
                    "n {n}, k {k}, s {s}: {got} vs {exact}"
                );
            }
            assert_eq!(table.lookup(f32::NAN), Vec4::ZERO);
        }
        println!("(refinement, exact intervals): {found:?}");
        assert_eq!(found[1], (1, 0), "a smooth TF needs no refinement");
        assert!(
            found[4].0 > 1,
            "an abrupt TF at a long step is refined: {found:?}"
        );
        assert!(
            found[5].1 > 0,
            "the singular ramp has exact intervals: {found:?}"
        );
    }

    /// Interpolating the nodes' central differences equals the central difference (offsets
    /// of one voxel) of the interpolant, inside the grid, with anisotropic spacing. Tolerance
    /// 1e-5 s per world unit: the two orders of the same linear operations round differently
    /// (values of order 1).
    #[test]
    fn node_gradients_are_the_interpolants_central_differences() {
        let spacing = Vec3::new(1.0, 0.5, 2.0);
        let field = ScalarField::from_fn([9, 7, 11], spacing, |i, j, k| {
            (i as f32 * 0.7).sin() * (j as f32 * 1.3).cos() + 0.01 * (k * k) as f32
        })
        .unwrap();
        let blocks = Blocks::new(&field);
        let taps = Taps::new(&blocks, field.grid().dims());
        let nodes = blocks.gradients(&field);
        let settings = crate::gradient::GradientSettings::default();
        let mut checked = 0;
        for k in 0..20 {
            for j in 0..20 {
                for i in 0..20 {
                    let p = Vec3::new(
                        1.0 + i as f32 * 6.0 / 19.0,
                        1.0 + j as f32 * 4.0 / 19.0,
                        1.0 + k as f32 * 8.0 / 19.0,
                    );
                    let fast = taps.at4(nodes, taps.locate(p)).truncate();
                    let reference = gradient(&field, p, &settings);
                    assert!(
                        (fast - reference).abs().max_element() < 1e-5,
                        "at {p}: {fast} vs {reference}"
                    );
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 8000);
    }
}
