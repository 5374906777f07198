//! The corrected, premultiplied lookup table: (α_Δ·rgb, α_Δ) for the nominal step, refined
//! until interpolating it stays within [`TABLE_TOLERANCE`] of correcting exactly.

use super::*;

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
    pub(super) lut: Vec<Vec4>,
    /// x = s·`scale` in table entries.
    pub(super) scale: f32,
    pub(super) step_len: f32,
    pub(super) delta0: f32,
}

/// The reference's classified sample for a segment of `step_len`: the LUT's `raw` (rgb, α)
/// with α corrected for the step, premultiplied: (α_Δ·rgb, α_Δ).
#[inline]
pub(super) fn corrected(raw: Vec4, step_len: f32, delta0: f32) -> Vec4 {
    let a = opacity_correction(raw.w, step_len, delta0);
    (raw.truncate() * a).extend(a)
}

impl CorrectedTable {
    /// (α_Δ·rgb, α_Δ) at s: interpolated between the two entries around x = s·(n − 1)·m, or
    /// exact in an interval marked [`CorrectedTable::exact`]. A NaN sample is empty.
    #[inline(always)]
    pub(super) fn lookup(&self, s: f32) -> Vec4 {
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
    pub(super) fn lookup4(&self, s: Vec4) -> [Vec4; 4] {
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
    pub(super) fn interpolate(&self, e: usize, f: f32, s: f32) -> Vec4 {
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
    pub(super) fn exact_at(&self, s: f32) -> Vec4 {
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
