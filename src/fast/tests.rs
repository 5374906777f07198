//! The fast path's own laws: the walk, the taps, the table and the shading agree with the
//! reference's definitions.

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
        phong: Prepared::new(&Phong::default()),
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
