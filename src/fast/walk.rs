//! The block walk (Amanatides–Woo over the block grid) and the positions of a ray's samples
//! in voxel coordinates, one or four at a time.

use super::*;

// ANCHOR: walk
/// A walk through the min–max block grid along a ray, one block at a time in the order the
/// ray crosses them (Amanatides and Woo's grid traversal, 1987): per block, the t at which
/// the ray leaves it, so the samples inside are known without testing each one. The ray is
/// p(t) = origin + dir·t in voxel coordinates; block b covers [b·BLOCK, (b + 1)·BLOCK) along
/// each axis, clamped to the grid.
pub(super) struct BlockWalk {
    /// The current block's coordinates.
    pub(super) block: [usize; 3],
    /// Per axis, whether the walk moves up (+1) or down the grid (it never moves along an
    /// axis the ray is parallel to).
    pub(super) up: [bool; 3],
    /// Per axis, the t at which the ray crosses the current block's next face.
    pub(super) t_next: Vec3,
    /// Per axis, 1/dir (infinite along an axis the ray is parallel to).
    pub(super) inv_dir: Vec3,
    pub(super) origin: Vec3,
    pub(super) dir: Vec3,
    /// Blocks per axis.
    pub(super) counts: [usize; 3],
    /// The current block's index in the block grid, and how far a step along each axis
    /// moves it (1, counts x, counts x·y).
    pub(super) index: usize,
    pub(super) strides: [usize; 3],
    /// Set once the walk would leave the grid: the last block then lasts to the ray's end.
    pub(super) last: bool,
}

impl BlockWalk {
    /// The walk from the block holding p(t).
    #[inline]
    pub(super) fn new(origin: Vec3, dir: Vec3, t: f32, counts: [usize; 3]) -> BlockWalk {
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
    pub(super) fn restart(&self, t: f32) -> BlockWalk {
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
    pub(super) fn index_of_block(&self) -> usize {
        let [x, y, z] = self.block;
        x + self.counts[0] * (y + self.counts[1] * z)
    }

    /// The t at which the ray crosses the current block's next face along `axis`.
    #[inline(always)]
    pub(super) fn face(&self, axis: usize) -> f32 {
        self.crossing(axis, self.block[axis] + usize::from(self.up[axis]))
    }

    /// The t at which the ray crosses the plane between blocks b − 1 and b along `axis`.
    #[inline(always)]
    pub(super) fn crossing(&self, axis: usize, b: usize) -> f32 {
        ((b * BLOCK) as f32 - self.origin[axis]) * self.inv_dir[axis]
    }

    /// The current block's index in the block grid.
    #[inline(always)]
    pub(super) fn index(&self) -> usize {
        self.index
    }

    /// The t at which the ray leaves the current block (∞ for the last).
    #[inline(always)]
    pub(super) fn exit(&self) -> f32 {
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
    pub(super) fn advance(&mut self) -> f32 {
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
    pub(super) fn step<const A: usize>(&mut self) {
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
    pub(super) fn leave(&mut self, lo: [usize; 3], hi: [usize; 3]) -> f32 {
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

/// The ray's samples in voxel coordinates, four at a time: sample i at
/// `entry + dir·((i − 1 + offset)·step)` for i ≥ 1 and sample 0 at `entry`, in the lanes of one
/// vector per axis — the same operations in the same order as one sample at a time, so the
/// same positions to the bit.
#[derive(Clone, Copy)]
pub(super) struct Positions {
    pub(super) offset: f32,
    pub(super) step: f32,
    /// The entry and the direction per axis, in all four lanes.
    pub(super) entry4: [Vec4; 3],
    pub(super) dir4: [Vec4; 3],
}

impl Positions {
    pub(super) fn new(entry: Vec3, dir: Vec3, offset: f32, step: f32) -> Positions {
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
    pub(super) fn start(&self, i: u32) -> f32 {
        if i == 0 {
            0.0
        } else {
            (i as f32 - 1.0 + self.offset) * self.step
        }
    }

    /// Samples i, i + stride, i + 2·stride and i + 3·stride: (x, y, z) lanes, as
    /// [`Positions::start`] places them (sample 0 at the entry).
    #[inline(always)]
    pub(super) fn strided(&self, i: u32, stride: u32) -> [Vec4; 3] {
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
    pub(super) fn four(&self, i: u32) -> [Vec4; 3] {
        self.strided(i, 1)
    }
}
