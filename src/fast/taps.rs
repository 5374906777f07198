//! Direct trilinear taps: a sample located in its brick by one flat index and three strides,
//! one at a time or four in SIMD lanes, and the face samples' one-sided differences.

use super::*;

/// Trilinear taps from the bricked copy.
#[derive(Clone, Copy)]
pub(super) struct Taps<'b> {
    pub(super) bricks: &'b [f32],
    /// Bricks per axis.
    pub(super) counts: [usize; 3],
    /// Bricks along x and y, as f32 (exact: at most 2²⁴ bricks where the lanes use them).
    pub(super) row: f32,
    pub(super) plane_rows: f32,
    /// The last cell's index per axis, as f32 (n − 2, or 0 on a one-node axis).
    pub(super) last: Vec3,
}

/// Where a sample lies: its cell's first tap in the bricked copy, its fractional position in
/// the cell, and the min–max block holding the cell.
#[derive(Clone, Copy)]
pub(super) struct Located {
    pub(super) base: usize,
    pub(super) f: Vec3,
    pub(super) block: usize,
}

/// `x` truncated to an index, for x ∈ [0, 2³¹) (clamped positions and table coordinates).
/// On x86-64 this is one instruction; `as` adds NaN and overflow checks that these inputs
/// never need (outside the range the result is a huge index, which the bounds check
/// catches).
#[inline(always)]
pub(super) fn trunc(x: f32) -> usize {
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
pub(super) const DX: usize = 1;
pub(super) const DY: usize = BRICK_NODES;
pub(super) const DZ: usize = BRICK_NODES * BRICK_NODES;

const _: () = assert!(BLOCK == BRICK, "a block is a brick");

impl<'b> Taps<'b> {
    pub(super) fn new(blocks: &'b Blocks, dims: [usize; 3]) -> Taps<'b> {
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
    pub(super) fn locate(&self, p: Vec3) -> Located {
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
    pub(super) fn at(&self, at: Located) -> f32 {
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
    pub(super) fn at4(&self, nodes: &[Vec4], at: Located) -> Vec4 {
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
    pub(super) fn sample(&self, p: Vec3) -> f32 {
        self.at(self.locate(p))
    }
}

/// The lanes of `v` truncated to whole numbers, for lanes in [0, 2³¹): two instructions on
/// x86-64 (glam's `Vec4::trunc` handles every f32, in about eight).
#[inline(always)]
pub(super) fn floor4(v: Vec4) -> Vec4 {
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
pub(super) fn pair_lanes<const N: usize>(a: &[f32; N], b: &[f32; N], o: usize) -> Vec4 {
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
pub(super) fn prefetch_cell<T>(nodes: &[T], base: usize) {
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
pub(super) fn evens(a: Vec4, b: Vec4) -> Vec4 {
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
pub(super) fn odds(a: Vec4, b: Vec4) -> Vec4 {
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
pub(super) fn trunc4(v: Vec4) -> [i32; 4] {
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
pub(super) fn bases4(brick: Vec4, local: Vec4) -> ([u32; 4], [u32; 4]) {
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
pub(super) struct Located4 {
    pub(super) base: [u32; 4],
    pub(super) f: [Vec4; 3],
    pub(super) block: [u32; 4],
}

impl Located4 {
    /// Lane k as [`Taps::locate`] places it.
    #[inline(always)]
    pub(super) fn lane(&self, k: usize) -> Located {
        Located {
            base: self.base[k] as usize,
            f: Vec3::new(self.f[0][k], self.f[1][k], self.f[2][k]),
            block: self.block[k] as usize,
        }
    }

    /// The block of lane 0.
    #[inline(always)]
    pub(super) fn block0(&self) -> usize {
        self.block[0] as usize
    }
}

impl Taps<'_> {
    /// [`Taps::locate`] for four voxel positions (x, y, z lanes), lane by lane the same
    /// operations, so the same cells and fractions to the bit. The brick numbers are formed
    /// in f32, exact while there are at most 2²⁴ bricks ([`Taps::lanes`] says whether).
    #[inline(always)]
    pub(super) fn locate4(&self, [x, y, z]: [Vec4; 3]) -> Located4 {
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
    pub(super) fn cell(&self, base: usize) -> &[f32; DX + DY + DZ + 1] {
        match self.bricks.get(base..base + DX + DY + DZ + 1) {
            Some(c) => c.try_into().unwrap_or_else(|_| unreachable!()),
            None => panic!("a cell's taps lie in one brick"),
        }
    }

    /// Whether [`Taps::locate4`]'s f32 brick numbers are exact for this grid (and its u32
    /// first taps, below 2²⁴·(BRICK + 1)³ < 2³¹, too).
    pub(super) fn lanes(&self) -> bool {
        self.counts.iter().product::<usize>() <= 1 << 24
    }

    /// Trilinear reconstruction at four located samples: each lane's eight taps gathered
    /// into eight vectors and the seven lerps done once for all four — the values of
    /// [`Taps::at`] lane by lane.
    #[inline(always)]
    pub(super) fn at_lanes(&self, at: &Located4) -> Vec4 {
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

/// A sample near the grid's faces, where the reference's central differences have their
/// offsets clipped to the box.
pub(super) struct FaceSample<'a, 'b> {
    pub(super) taps: &'a Taps<'b>,
    /// The node gradients' interpolant at the sample, if there are node gradients.
    pub(super) nodes: Option<Vec3>,
    /// The sample's voxel position, the offset h and the grid's last node per axis.
    pub(super) pv: Vec3,
    pub(super) h: f32,
    pub(super) top: Vec3,
    pub(super) spacing: Vec3,
}

impl FaceSample<'_, '_> {
    /// ∂s/∂x_A as the reference forms it: the node gradients' central difference where the
    /// sample lies at least h inside along A, else the one-sided quotient of the clipped
    /// offsets (0 where they coincide). One function per axis, so that A is a constant: a
    /// loop over the axes would index the vectors with a branch each time.
    #[inline(always)]
    pub(super) fn axis<const A: usize>(&self) -> f32 {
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
