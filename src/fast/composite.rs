//! Composite (and Phong-shaded composite) rays: visible blocks sampled, invisible ones
//! leapt over with their clearance.

use super::*;

/// The unshaded compositing loop's inputs, copied out of the settings so that they stay in
/// registers.
pub(super) struct Unshaded<'a> {
    pub(super) taps: Taps<'a>,
    /// The corrected table.
    pub(super) table: &'a CorrectedTable,
    /// The early-termination opacity.
    pub(super) until: f32,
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
    pub(super) fn run(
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

/// A composite ray, shaded or not: each visible block's samples composited front to back
/// (unshaded runs in the tight loop, shaded ones four at a time), each invisible block
/// leapt over with its clearance; the colour and the samples taken.
#[inline(always)]
pub(super) fn trace_composite(f: &Frame, m: &March, ray: &Ray) -> (Vec3, u64) {
    let Frame {
        lut,
        blocks,
        settings,
        table,
        taps,
        visible,
        clear,
        lanes,
        delta0,
        ..
    } = *f;
    let lighting = f.lighting;
    let unshaded = f.unshaded.as_ref();
    let March {
        entry_v,
        dir_v,
        n,
        ref positions,
        ref segments,
        offset,
        t_last,
        ..
    } = *m;
    // The march's own methods, as closures over locals: the loops below keep what they
    // read in registers.
    let inv_step = m.inv_step;
    let start = |i: u32| positions.start(i);
    let after = after!(positions, n, inv_step, start);
    let grad = |pv: Vec3, at: Located| f.grad(pv, at);
    let lookup = |s: f32| table.lookup(s);
    let mut taken = 0u64;
    // (The frame's fields are copied into locals above, so that the loops below do not read
    // them through a reference each group.)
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
                let hi = [0, 1, 2].map(|a| (walk.block[a] + r - 1).min(blocks.counts[a] - 1));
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
                let (next, run_taken) = u.run(&mut acc, (i, n - 1), positions, clear);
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
                i = shaded_lanes(f, m, &mut state, &mut acc, i);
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

/// Shaded, full-length segments from `i` on, composited into `acc`: located and
/// reconstructed four at a time, on through the blocks until one with clearance (where a
/// jump pays), and lit where visible — four at once under a headlight. Returns the index
/// after the last sample taken (`i` itself where the first group's block is clear).
#[inline(always)]
fn shaded_lanes(
    f: &Frame,
    m: &March,
    state: &mut RayShading,
    acc: &mut Accumulator,
    mut i: u32,
) -> u32 {
    let Frame {
        table,
        taps,
        clear,
        node_gradients,
        headlight4,
        h,
        interior_hi,
        ..
    } = *f;
    let lighting = f.lighting.as_ref();
    let until = f.settings.early_termination;
    let (n, positions) = (m.n, &m.positions);
    let grad = |pv: Vec3, at: Located| f.grad(pv, at);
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
        if v[0].w <= 0.0 && v[1].w <= 0.0 && v[2].w <= 0.0 && v[3].w <= 0.0 {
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
                let within =
                    |q: Vec4, hi: f32| q.cmpge(Vec4::splat(h)) & q.cmple(Vec4::splat(hi));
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
            Some(nodes) if inside & (1 << k) != 0 => taps.at4(nodes, at.lane(k)),
            _ => gradient_out_of_line(&grad, Vec3::new(p[0][k], p[1][k], p[2][k]), at.lane(k))
                .extend(0.0),
        };
        let g = [gradient(0), gradient(1), gradient(2), gradient(3)];
        if let Some(light) = &headlight4 {
            let (shaded, has_normal) = headlight_colours4(light, g, v, state.to_eye);
            // The group at once ([`over4`]), where none of its
            // visible samples meets the guard (the invisible ones
            // add nothing). A group that takes A to the
            // early-termination opacity is composited again one
            // sample at a time, so the ray ends where the
            // reference's does.
            let alphas = Vec4::new(v[0].w, v[1].w, v[2].w, v[3].w);
            let lit = alphas.cmpgt(Vec4::ZERO).bitmask() & ((1 << count) - 1);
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
                && let Some(c) = lit_colour(lighting, g[k].truncate(), v[k], state)
            {
                ca += (1.0 - ca.w) * c.extend(v[k].w);
                if ca.w >= until {
                    break 'lanes;
                }
            }
        }
    }
    *acc = Accumulator {
        c: ca.truncate(),
        a: ca.w,
    };
    i
}
