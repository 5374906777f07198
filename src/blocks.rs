//! The min–max blocks: the grid's cells grouped into blocks of [`BLOCK`]³, each with the
//! min and max of s over its nodes, what a transfer function makes of them (visible or not,
//! and the clearance to the nearest visible block), MIP's groups, and the bricked copy of
//! the field and its node gradients the fast path reads. An engine that skips empty space
//! starts here.

use crate::classification::Lut;
use crate::volume::ScalarField;
use glam::Vec4;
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
    pub(crate) bricks: Vec<f32>,
    /// Bricks per axis.
    pub(crate) brick_counts: [usize; 3],
    /// The gradient ∇s at every node by central differences, (∂s/∂x, ∂s/∂y, ∂s/∂z, 0) in
    /// world units, bricked like `bricks`: built on the first shaded frame. Costs 16 bytes ×
    /// (5/4)³ ≈ 31 bytes per node (525 MB for 256³, 262 MB for the engine's 256²×128).
    pub(crate) gradients: OnceLock<Vec<Vec4>>,
    /// Per block, its max and its group's (MIP's two skipping levels), built on the first
    /// MIP frame.
    pub(crate) tops: OnceLock<Vec<(f32, f32)>>,
    /// The visibility of the blocks under the last transfer function drawn with.
    pub(crate) visibility: Cache<Visibility>,
}

/// What a transfer function makes of the block grid: which blocks may be seen and each one's
/// clearance. It depends only on which LUT entries have α > 0, so it is kept for the last
/// such pattern and rebuilt only when that changes (a camera move keeps it).
#[derive(Debug)]
pub(crate) struct Visibility {
    /// Per LUT entry, whether α > 0 (the key).
    pub(crate) seen: Vec<bool>,
    /// Per block, whether any s in its range has α > 0.
    pub(crate) visible: Vec<bool>,
    /// Per block, [`clearance`].
    pub(crate) clear: Vec<u8>,
}

/// The last value built, shared (a clone of the holder starts with the same value).
#[derive(Debug)]
pub(crate) struct Cache<T>(std::sync::Mutex<Option<std::sync::Arc<T>>>);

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
    pub(crate) fn get(&self) -> Option<std::sync::Arc<T>> {
        self.0.lock().ok().and_then(|v| v.clone())
    }

    /// Holds `value` from now on.
    pub(crate) fn set(&self, value: std::sync::Arc<T>) {
        if let Ok(mut v) = self.0.lock() {
            *v = Some(value);
        }
    }
}

/// Cells per brick edge of the bricked layout.
pub const BRICK: usize = 4;
/// Nodes per brick edge (the far faces included).
pub(crate) const BRICK_NODES: usize = BRICK + 1;

impl Blocks {
    /// The block grid of `field` ([`ranges`]) and its bricked copy.
    pub fn new(field: &ScalarField) -> Blocks {
        let dims = field.grid().dims();
        let cells = dims.map(|n| n.saturating_sub(1).max(1));
        let (counts, range) = ranges(field);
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
    pub(crate) fn visibility(&self, lut: &Lut) -> std::sync::Arc<Visibility> {
        let entries = lut.entries();
        let seen: Vec<bool> = entries.iter().map(|v| v.w > 0.0).collect();
        if let Some(v) = self.visibility.get().filter(|v| v.seen == seen) {
            return v;
        }
        let visible = visible(&self.range, lut);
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
    pub(crate) fn gradients(&self, field: &ScalarField) -> &[Vec4] {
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
    pub(crate) fn tops(&self) -> &[(f32, f32)] {
        self.tops.get_or_init(|| self.build_tops())
    }

    pub(crate) fn build_tops(&self) -> Vec<(f32, f32)> {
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

/// The min–max block grid of `field`: the blocks per axis and, per block (x fastest), the min
/// and max of s over its nodes. Block b along an axis covers cells [b·B, b·B + B), i.e.
/// nodes b·B to b·B + B clamped to the grid (B = [`BLOCK`]); NaN nodes are ignored, so an
/// all-NaN block has min > max.
pub fn ranges(field: &ScalarField) -> ([usize; 3], Vec<(f32, f32)>) {
    let dims = field.grid().dims();
    let cells = dims.map(|n| n.saturating_sub(1).max(1));
    let counts = cells.map(|c| c.div_ceil(BLOCK));
    let mut range = vec![(f32::INFINITY, f32::NEG_INFINITY); counts.iter().product()];
    for (bk, plane) in range.chunks_mut(counts[0] * counts[1]).enumerate() {
        for (bj, row) in plane.chunks_mut(counts[0]).enumerate() {
            for (bi, r) in row.iter_mut().enumerate() {
                let span =
                    |b: usize, n: usize| (b * BLOCK).min(n - 1)..=((b + 1) * BLOCK).min(n - 1);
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
    (counts, range)
}

/// Per block of `range` ([`ranges`]), whether `lut` may show any of it: whether an entry of
/// its s-range, or the next (which the last interval interpolates toward), has α > 0. A
/// count of such entries up to each one answers that in two lookups.
pub fn visible(range: &[(f32, f32)], lut: &Lut) -> Vec<bool> {
    let entries = lut.entries();
    let n = entries.len();
    let mut upto = vec![0u32; n + 1];
    for (k, v) in entries.iter().enumerate() {
        upto[k + 1] = upto[k] + u32::from(v.w > 0.0);
    }
    let entry = |s: f32| (s.clamp(0.0, 1.0) * (n - 1) as f32) as usize;
    range
        .par_iter()
        .map(|&(lo, hi)| lo <= hi && upto[(entry(hi) + 2).min(n)] > upto[entry(lo)])
        .collect()
}

/// Blocks per group edge of MIP's second skipping level (32³ voxels).
pub(crate) const GROUP: usize = 8;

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
