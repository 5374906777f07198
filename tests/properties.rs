//! The laws of each stage as property tests (proptest), with shared bounded strategies.
//! Every tolerance states its reason.

use dvrlab::classification::{Classify, ControlPoint, TransferFunction, lut_l1_error};
use dvrlab::compositing::{Accumulator, back_to_front, opacity_correction};
use dvrlab::integral::{
    LinearAbsorption, LinearEmission, Medium, PiecewiseConstant, Rule, closed_sum, integrate,
    quadrature, segments, transparency,
};
use dvrlab::reconstruction::{Filter, trilinear};
use dvrlab::volume::ScalarField;
use glam::Vec3;
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

/// Failing cases are saved under `tests/proptest-regressions/` (committed) and replayed first.
fn config() -> ProptestConfig {
    ProptestConfig {
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "tests/proptest-regressions/properties.txt",
        ))),
        ..ProptestConfig::default()
    }
}

// ---- Strategies -------------------------------------------------------------------------

/// Smooth media with k, q and lengths of order one, so that errors at n ≈ 10³ sit far above
/// f64 rounding (≈1e-15) and far below the pre-asymptotic regime.
fn linear_absorption() -> impl Strategy<Value = LinearAbsorption> {
    (0.5f64..3.0, 0.0f64..0.8, 0.1f64..1.0, 0.5f64..3.0).prop_map(|(k0, f, q, length)| {
        LinearAbsorption {
            k0,
            k1: k0 * f,
            q,
            length,
        }
    })
}

fn linear_emission() -> impl Strategy<Value = LinearEmission> {
    (0.2f64..3.0, 0.0f64..1.0, 0.0f64..1.0, 0.5f64..3.0)
        .prop_map(|(k, q0, q1, length)| LinearEmission { k, q0, q1, length })
}

fn piecewise() -> impl Strategy<Value = PiecewiseConstant> {
    prop::collection::vec((0.05f64..1.0, 0.0f64..3.0, 0.0f64..1.0), 1..5).prop_map(|pieces| {
        let mut breaks = vec![0.0];
        for (len, _, _) in &pieces {
            breaks.push(breaks.last().unwrap() + len);
        }
        let k = pieces.iter().map(|p| p.1).collect();
        let q = pieces.iter().map(|p| p.2).collect();
        PiecewiseConstant::new(breaks, k, q).unwrap()
    })
}

/// Valid transfer functions: 1–8 points with sorted s (steps included) and colours in [0,1].
fn transfer_function() -> impl Strategy<Value = TransferFunction> {
    prop::collection::vec((0.0f32..=1.0, prop::array::uniform4(0.0f32..=1.0)), 1..8)
        .prop_flat_map(|mut pts| {
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            // Make about one point in four a step by repeating the previous s.
            (
                Just(pts.clone()),
                prop::collection::vec(any::<bool>(), pts.len()),
            )
        })
        .prop_map(|(mut pts, dup)| {
            for i in 1..pts.len() {
                if dup[i] && i % 4 == 0 {
                    pts[i].0 = pts[i - 1].0;
                }
            }
            let points = pts
                .into_iter()
                .map(|(s, rgba)| ControlPoint { s, rgba })
                .collect();
            TransferFunction::new(points).unwrap()
        })
}

/// Samples along a ray: (rgb, α) with α in [0, 1).
fn samples() -> impl Strategy<Value = Vec<([f32; 3], f32)>> {
    prop::collection::vec((prop::array::uniform3(0.0f32..=1.0), 0.0f32..0.99), 0..40)
}

/// Checks that each rule's error ratio on doubling n matches its order p.
///
/// At n = 2048 the next term of the error expansion, B·Δ^(p+1), shifts the measured order by
/// about (B/A)·Δ/ln 2 where A is the leading coefficient. Where A is cancelled (the local
/// error terms q′ − k′I ∓ kq change sign along the ray and integrate to nearly zero) the
/// leading term says nothing about the order, so rules with n^p·error below 2 % of the
/// problem's scale are skipped; elsewhere the shift stays under 0.05, and ±0.1 is a band a
/// wrong order (off by 1) cannot pass.
fn check_orders(m: &dyn Medium, i0: f64, scale: f64) -> Result<(), TestCaseError> {
    let n = 2048usize;
    let exact = m.exact(i0);
    for rule in Rule::ALL {
        let p = rule.order() as i32;
        let e1 = (integrate(m, i0, n, rule) - exact).abs();
        let e2 = (integrate(m, i0, 2 * n, rule) - exact).abs();
        if e1 * (n as f64).powi(p) < 0.02 * scale {
            continue;
        }
        let measured = (e1 / e2).log2();
        prop_assert!(
            (measured - p as f64).abs() < 0.1,
            "{}: measured {measured}",
            rule.name()
        );
    }
    Ok(())
}

// ---- Lesson 1: the integral ---------------------------------------------------------------

proptest! {
    #![proptest_config(config())]

    /// On smooth media each rule's error ratio on doubling n matches its order (see
    /// `check_orders` for the band and the skipped cancellations).
    #[test]
    fn error_ratio_matches_order_linear_absorption(m in linear_absorption(), i0 in 0.0f64..1.0) {
        check_orders(&m, i0, m.exact(i0) + m.q * m.length)?;
    }

    #[test]
    fn error_ratio_matches_order_linear_emission(m in linear_emission(), i0 in 0.0f64..1.0) {
        check_orders(&m, i0, m.exact(i0) + m.q0.max(m.q1) * m.length)?;
    }

    /// The closed forms agree with an independent Gauss–Legendre oracle (5 points, 64 panels:
    /// error ≈ h¹⁰ ≪ 1e-10 for these smooth integrands).
    #[test]
    fn closed_forms_match_quadrature(a in linear_absorption(), e in linear_emission(), i0 in 0.0f64..1.0) {
        prop_assert!((a.exact(i0) - quadrature(&a, i0, 64)).abs() < 1e-10);
        prop_assert!((e.exact(i0) - quadrature(&e, i0, 64)).abs() < 1e-10);
    }

    /// On piecewise-constant media every rule's error is at most C/n with
    /// C = L·(L·q·k/2 + J·(I_max·k + q)): each segment off a break errs by at most q·k·Δ²/2,
    /// each of the J segments holding a break by at most (I_max·k + q)·Δ, and errors are only
    /// attenuated downstream (k, q the largest pieces' values, I_max ≤ I₀ + q·L).
    #[test]
    fn piecewise_error_is_first_order(m in piecewise(), i0 in 0.0f64..1.0) {
        let (k, q, breaks) = m.bounds();
        let l = m.length();
        let i_max = i0 + q * l;
        let c = l * (l * q * k / 2.0 + breaks as f64 * (i_max * k + q)) + 1e-12;
        let exact = m.exact(i0);
        for n in [3usize, 8, 33, 128, 1000] {
            for rule in Rule::ALL {
                let err = (integrate(&m, i0, n, rule) - exact).abs();
                prop_assert!(err <= c / n as f64, "{} n={n}: {err} > {}", rule.name(), c / n as f64);
            }
        }
    }

    /// T(a,c) = T(a,b)·T(b,c) and 0 ≤ T ≤ 1 (relative 1e-12: exp of sums in f64).
    #[test]
    fn transparency_multiplies(m in piecewise(), fa in 0.0f64..1.0, fb in 0.0f64..1.0, fc in 0.0f64..1.0) {
        let mut v = [fa * m.length(), fb * m.length(), fc * m.length()];
        v.sort_by(f64::total_cmp);
        let [a, b, c] = v;
        let tac = transparency(&m, a, c);
        prop_assert!((tac - transparency(&m, a, b) * transparency(&m, b, c)).abs() <= 1e-12 * tac.max(1e-300) + 1e-300);
        prop_assert!((0.0..=1.0).contains(&tac));
    }

    /// The recursion I(sᵢ) = I(sᵢ₋₁)Tᵢ + cᵢ and the closed sum Σ cᵢ Π Tⱼ are the same number
    /// (1e-12: O(n) f64 roundings of terms below 10).
    #[test]
    fn recursion_equals_closed_sum(m in linear_absorption(), i0 in 0.0f64..1.0, n in 1usize..200) {
        for rule in Rule::ALL {
            let terms = segments(&m, n, rule);
            prop_assert!((integrate(&m, i0, n, rule) - closed_sum(i0, &terms)).abs() < 1e-12);
        }
    }

    /// Opacity correction composes: two segments of Δ through the same sample equal one of 2Δ
    /// (f32: powf and two compositing steps, 1e-5 absolute).
    #[test]
    fn opacity_correction_composes(rgb in prop::array::uniform3(0.0f32..=1.0), alpha in 0.0f32..1.0, dx in 0.01f32..4.0) {
        let rgb = Vec3::from_array(rgb);
        let a1 = opacity_correction(alpha, dx, 1.0);
        let mut two = Accumulator::default();
        two.front_to_back(rgb * a1, a1);
        two.front_to_back(rgb * a1, a1);
        let a2 = opacity_correction(alpha, 2.0 * dx, 1.0);
        let mut one = Accumulator::default();
        one.front_to_back(rgb * a2, a2);
        prop_assert!((two.a - one.a).abs() < 1e-5);
        prop_assert!((two.c - one.c).abs().max_element() < 1e-5);
    }

    /// Front to back (with the background added once at the end) equals back to front from the
    /// background, without early termination (f32, ≤ 40 steps: 1e-5 absolute).
    #[test]
    fn front_to_back_equals_back_to_front(s in samples(), i0 in prop::array::uniform3(0.0f32..=1.0)) {
        let i0 = Vec3::from_array(i0);
        let mut acc = Accumulator::default();
        for (rgb, a) in &s {
            acc.front_to_back(Vec3::from_array(*rgb) * *a, *a);
        }
        let mut btf = i0;
        for (rgb, a) in s.iter().rev() {
            btf = back_to_front(btf, Vec3::from_array(*rgb) * *a, *a);
        }
        prop_assert!((acc.finish(i0) - btf).abs().max_element() < 1e-5);
    }
}

// ---- Lesson 2: classification -------------------------------------------------------------

proptest! {
    #![proptest_config(config())]

    /// The TF passes through its control points (the last of an equal-s run, which applies
    /// from s on) exactly, up to the lerp's f32 rounding (1e-6).
    #[test]
    fn tf_passes_through_control_points(tf in transfer_function()) {
        let p = tf.points();
        for (i, c) in p.iter().enumerate() {
            if i + 1 < p.len() && p[i + 1].s == c.s {
                continue;
            }
            let v = tf.eval(c.s);
            prop_assert!((v - glam::Vec4::from_array(c.rgba)).abs().max_element() < 1e-6, "at s = {}", c.s);
        }
    }

    /// Outside [0,1] the TF clamps: eval(s < 0) = eval(0), eval(s > 1) = eval(1), exactly.
    #[test]
    fn tf_clamps(tf in transfer_function(), below in -10.0f32..0.0, above in 1.0f32..10.0) {
        prop_assert_eq!(tf.eval(below), tf.eval(0.0));
        prop_assert_eq!(tf.eval(above), tf.eval(1.0));
        prop_assert_eq!(tf.classify(f32::NAN), glam::Vec4::ZERO);
    }

    /// The LUT converges to the exact TF in L1: only cells holding a control point differ,
    /// each by at most 1 per channel over a width h = 1/(n−1), two cells per point, four
    /// channels: L1 ≤ 8·m·h (m points), plus 1e-4 for the 2¹⁶-point midpoint estimate.
    #[test]
    fn lut_converges_in_l1(tf in transfer_function()) {
        let m = tf.points().len() as f64;
        let mut last = f64::INFINITY;
        for n in [16usize, 256, 4096] {
            let err = lut_l1_error(&tf, n, 1 << 16);
            prop_assert!(err <= 8.0 * m / (n - 1) as f64 + 1e-4, "n = {n}: {err}");
            prop_assert!(err <= last + 1e-4);
            last = err;
        }
    }
}

// ---- Lesson 3: reconstruction -------------------------------------------------------------

fn small_field() -> impl Strategy<Value = ScalarField> {
    (
        2usize..6,
        2usize..6,
        2usize..6,
        0.2f32..3.0,
        0.2f32..3.0,
        0.2f32..3.0,
    )
        .prop_flat_map(|(nx, ny, nz, sx, sy, sz)| {
            prop::collection::vec(0.0f32..=1.0, nx * ny * nz).prop_map(move |s| {
                ScalarField::from_s([nx, ny, nz], Vec3::new(sx, sy, sz), s).unwrap()
            })
        })
}

proptest! {
    #![proptest_config(config())]

    /// Interpolating filters return the data at grid nodes (f32 weights that sum to one:
    /// 1e-5).
    #[test]
    fn interpolating_filters_hit_the_nodes(f in small_field(), pick in prop::array::uniform3(0.0f32..1.0)) {
        let [nx, ny, nz] = f.grid().dims();
        let (i, j, k) = ((pick[0] * nx as f32) as usize, (pick[1] * ny as f32) as usize, (pick[2] * nz as f32) as usize);
        let p = Vec3::new(i as f32, j as f32, k as f32);
        for filter in Filter::ALL.into_iter().filter(|f| f.is_interpolating()) {
            prop_assert!((filter.sample(&f, p) - f.at(i, j, k)).abs() < 1e-5, "{}", filter.name());
        }
    }

    /// Trilinear reconstruction reproduces any trilinear function exactly (1e-5: f32 lerps).
    /// The function is the trilinear blend of eight corner values over the whole box, which
    /// keeps it in [0,1] so the field stores it unclamped.
    #[test]
    fn trilinear_reproduces_trilinear_functions(
        dims in prop::array::uniform3(2usize..7),
        corners in prop::array::uniform8(0.0f32..=1.0),
        at in prop::array::uniform3(0.0f32..=1.0),
    ) {
        let n = Vec3::new(dims[0] as f32 - 1.0, dims[1] as f32 - 1.0, dims[2] as f32 - 1.0);
        let f = |p: Vec3| trilinear(&corners, p / n);
        let field = ScalarField::from_fn(dims, Vec3::ONE, |i, j, k| f(Vec3::new(i as f32, j as f32, k as f32))).unwrap();
        let p = Vec3::from_array(at) * n;
        prop_assert!((Filter::Trilinear.sample(&field, p) - f(p)).abs() < 1e-5);
    }
}

/// On Marschner–Lobb 41³ the RMS errors are ordered box > tent > Catmull–Rom (the measured
/// gaps are 30 % and more, far beyond the 1e-7 jitter of the lattice sums).
#[test]
fn marschner_lobb_errors_are_ordered() {
    use dvrlab::synthetic::marschner_lobb_rms;
    let e = |f| marschner_lobb_rms(41, f, 16);
    let (nearest, tent, cubic) = (
        e(Filter::Nearest),
        e(Filter::Trilinear),
        e(Filter::CatmullRom),
    );
    assert!(nearest > tent && tent > cubic, "{nearest} {tent} {cubic}");
}
