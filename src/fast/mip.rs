//! MIP rays: seeded with the neighbouring ray's maximum, then block by block past every
//! block (and group) that cannot beat it.

use super::*;

/// What MIP's rays of a tile pass on to their neighbours: per column of the tile, where the
/// last ray traced there found its maximum (voxel coordinates), if it found one.
#[derive(Default)]
pub(super) struct Maxima {
    pub(super) at: [Option<Vec3>; crate::render::TILE as usize],
}

/// A MIP ray: a seed for the maximum, then block by block past every block (and group)
/// that cannot beat it, and the exit point; the colour and the samples taken.
///
/// Long because the seed and the walk keep one running maximum, and where it lies, in
/// registers: split in two, they went through memory and the frame was slower.
#[inline(always)]
pub(super) fn trace_mip(f: &Frame, m: &March, seen: &mut Maxima, x: u32) -> (Vec3, u64) {
    let Frame {
        lut,
        blocks,
        settings,
        taps,
        tops,
        lanes,
        step_len,
        inv_step,
        ..
    } = *f;
    let March {
        entry_v,
        dir_v,
        n,
        ref positions,
        ref segments,
        t_last,
        ..
    } = *m;
    // The march's own methods, as closures over locals (see above).
    let start = |i: u32| positions.start(i);
    let after = after!(positions, n, inv_step, start);
    let mut taken = 0u64;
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
    let stride = ((BLOCK as f32 / (dir_v.length() * step_len)).max(1.0) as u32).min(n);
    // The largest of the first `count` lanes of four located samples (f32::max
    // ignores a NaN sample, and so does this).
    let lanes_max = |at: &Located4, count: u32| {
        let s = taps.at_lanes(at);
        let valid = Vec4::new(0.0, 1.0, 2.0, 3.0).cmplt(Vec4::splat(count as f32)) & s.cmpeq(s);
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
            let hi = [0, 1, 2].map(|a| (lo[a] + GROUP - 1).min(blocks.counts[a] - 1));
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
