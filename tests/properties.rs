//! The laws of each stage as property tests (proptest), with shared bounded strategies.
//! Every tolerance states its reason. The laws of the labs' core functions (lessons 1–6) are
//! `dvrlab::labs`' checks, run on the crate's implementation in tests/labs.rs and on a
//! student's in an exported lab: one source for both.

use dvrlab::classification::{Classify, ControlPoint, TransferFunction, lut_l1_error};
use dvrlab::compositing::{Accumulator, opacity_correction};
use dvrlab::integral::{
    Emission, LinearAbsorption, LinearEmission, Medium, PiecewiseConstant, Rule, integrate,
    quadrature, transparency,
};
use dvrlab::lessons::{renderer_convergence, renderer_convergence_steps};
use dvrlab::reconstruction::{Filter, SINC_RADII};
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

/// Checks that each scheme's error ratio on doubling n matches its order p, and counts in
/// `checked` (by scheme, in [`schemes`]' order) the schemes it did not skip.
///
/// At n = 2048 the next term of the error expansion, B·Δ^(p+1), shifts the measured order by
/// about (B/A)·Δ/ln 2 where A is the leading coefficient. Where A is cancelled (the local
/// error terms q′ − k′I ∓ kq change sign along the ray and integrate to nearly zero) the
/// leading term says nothing about the order, so rules with n^p·error below 2 % of the
/// problem's scale are skipped; elsewhere the shift stays under 0.05, and ±0.1 is a band a
/// wrong order (off by 1) cannot pass.
fn check_orders(
    m: &dyn Medium,
    i0: f64,
    scale: f64,
    checked: &std::cell::Cell<[usize; 6]>,
) -> Result<(), TestCaseError> {
    let n = 2048usize;
    let exact = m.exact(i0);
    for (r, (rule, emission)) in schemes().into_iter().enumerate() {
        let p = rule.order(emission) as i32;
        let e1 = (integrate(m, i0, n, rule, emission) - exact).abs();
        let e2 = (integrate(m, i0, 2 * n, rule, emission) - exact).abs();
        if e1 * (n as f64).powi(p) < 0.02 * scale {
            continue;
        }
        let measured = (e1 / e2).log2();
        prop_assert!(
            (measured - p as f64).abs() < 0.1,
            "{}, {}: measured {measured}",
            rule.name(),
            emission.name()
        );
        let mut c = checked.get();
        c[r] += 1;
        checked.set(c);
    }
    Ok(())
}

/// Runs [`check_orders`] over the media that `media` draws (with I₀), `scale` giving each
/// problem's scale, and asserts that every rule was checked — not skipped as cancelled — in
/// at least 40 % of the cases: a property whose cases are all skipped checks nothing. The
/// second-order scheme's leading term (the midpoint with the segment form) cancels most
/// often; it is checked in about 55 % of the linear-emission cases and 77 % of the
/// linear-absorption ones, so 40 % of 256 cases lies five binomial standard deviations below
/// the rarer.
fn orders_hold<M: Medium + std::fmt::Debug>(
    media: impl Strategy<Value = (M, f64)>,
    scale: impl Fn(&M, f64) -> f64,
) {
    let config = config();
    let cases = config.cases as usize;
    let checked = std::cell::Cell::new([0usize; 6]);
    let mut runner = proptest::test_runner::TestRunner::new(config);
    if let Err(e) = runner.run(&media, |(m, i0)| {
        check_orders(&m, i0, scale(&m, i0), &checked)
    }) {
        panic!("{e}");
    }
    println!("cases checked per scheme (of {cases}): {:?}", checked.get());
    for ((rule, emission), n) in schemes().into_iter().zip(checked.get()) {
        assert!(
            5 * n >= 2 * cases,
            "{}, {}: only {n} of {cases} cases checked",
            rule.name(),
            emission.name()
        );
    }
}

/// Every rule with each emission term.
fn schemes() -> Vec<(Rule, Emission)> {
    Emission::ALL
        .into_iter()
        .flat_map(|e| Rule::ALL.map(|r| (r, e)))
        .collect()
}

// ---- Lesson 1: the integral ---------------------------------------------------------------

/// On smooth media each rule's error ratio on doubling n matches its order (see
/// `check_orders` for the band and the skipped cancellations).
#[test]
fn error_ratio_matches_order_linear_absorption() {
    orders_hold((linear_absorption(), 0.0f64..1.0), |m, i0| {
        m.exact(i0) + m.q * m.length
    });
}

#[test]
fn error_ratio_matches_order_linear_emission() {
    orders_hold((linear_emission(), 0.0f64..1.0), |m, i0| {
        m.exact(i0) + m.q0.max(m.q1) * m.length
    });
}

proptest! {
    #![proptest_config(config())]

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
            for (rule, emission) in schemes() {
                let err = (integrate(&m, i0, n, rule, emission) - exact).abs();
                prop_assert!(err <= c / n as f64, "{}, {} n={n}: {err} > {}", rule.name(), emission.name(), c / n as f64);
            }
        }
    }

    /// On a medium of two pieces every rule is first order: the mean error over 256 break
    /// positions halves when n doubles. One medium's ratio says little, since the error of
    /// the segment that holds the break depends on where in it the break falls (it vanishes
    /// at a node); over positions spread by the golden ratio that dependence averages out.
    /// log₂ of the ratio within ±0.2 of 1 (measured within 0.06 over 256 media; a
    /// second-order rule gives 2).
    #[test]
    fn piecewise_error_ratio_is_first_order(
        k in prop::array::uniform2(0.2f64..3.0),
        q in prop::array::uniform2(0.0f64..1.0),
        i0 in 0.0f64..1.0,
    ) {
        prop_assume!((k[0] - k[1]).abs() > 0.3);
        let golden = 0.5 * (5f64.sqrt() - 1.0);
        let mean_error = |n: usize, rule: Rule, emission: Emission| {
            (1..=256)
                .map(|j| {
                    let b = 0.2 + 0.6 * (j as f64 * golden).fract();
                    let m = PiecewiseConstant::new(vec![0.0, b, 1.0], k.to_vec(), q.to_vec()).unwrap();
                    (integrate(&m, i0, n, rule, emission) - m.exact(i0)).abs()
                })
                .sum::<f64>()
                / 256.0
        };
        for (rule, emission) in schemes() {
            let ratio = mean_error(128, rule, emission) / mean_error(256, rule, emission);
            let measured = ratio.log2();
            prop_assert!((measured - 1.0).abs() < 0.2, "{}, {}: measured order {measured}", rule.name(), emission.name());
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

    /// The windowed sinc, at every radius, returns the data at the nodes (every tap but the
    /// centre's has weight 0 there: 1e-6) and reproduces a constant anywhere, faces included
    /// (its weights are normalised per axis: 1e-5 for up to 16³ f32 products and sums).
    #[test]
    fn sinc_interpolates_and_keeps_constants(f in small_field(), pick in prop::array::uniform3(0.0f32..1.0), at in prop::array::uniform3(-1.0f32..7.0), c in 0.0f32..=1.0) {
        let [nx, ny, nz] = f.grid().dims();
        let (i, j, k) = ((pick[0] * nx as f32) as usize, (pick[1] * ny as f32) as usize, (pick[2] * nz as f32) as usize);
        let node = Vec3::new(i as f32, j as f32, k as f32);
        let constant = ScalarField::from_fn(f.grid().dims(), f.grid().spacing(), |_, _, _| c).unwrap();
        for radius in SINC_RADII {
            let sinc = Filter::Sinc { radius };
            prop_assert!((sinc.sample(&f, node) - f.at(i, j, k)).abs() < 1e-6, "radius {radius}");
            let v = sinc.sample(&constant, Vec3::from_array(at));
            prop_assert!((v - c).abs() < 1e-5, "radius {radius}: {v} vs {c}");
        }
    }

    /// Trilinear reconstruction reproduces any trilinear function exactly (1e-5: f32 lerps),
    /// on any spacing (the filter works in node coordinates, so spacing must not enter). The
    /// function is written out as the sum over the box's eight corners of the corner value
    /// times its three hat weights, independent of the crate's `trilinear`, which keeps it
    /// in [0,1] so the field stores it unclamped.
    #[test]
    fn trilinear_reproduces_trilinear_functions(
        dims in prop::array::uniform3(2usize..7),
        spacing in prop::array::uniform3(0.25f32..4.0),
        corners in prop::array::uniform8(0.0f32..=1.0),
        at in prop::array::uniform3(0.0f32..=1.0),
    ) {
        let n = Vec3::new(dims[0] as f32 - 1.0, dims[1] as f32 - 1.0, dims[2] as f32 - 1.0);
        let f = |p: Vec3| {
            let u = (p / n).to_array();
            (0..8usize)
                .map(|c| {
                    let hat = |axis: usize| if c >> axis & 1 == 1 { u[axis] } else { 1.0 - u[axis] };
                    corners[c] * hat(0) * hat(1) * hat(2)
                })
                .sum::<f32>()
        };
        let field = ScalarField::from_fn(dims, Vec3::from_array(spacing), |i, j, k| f(Vec3::new(i as f32, j as f32, k as f32))).unwrap();
        let p = Vec3::from_array(at) * n;
        prop_assert!((Filter::Trilinear.sample(&field, p) - f(p)).abs() < 1e-5);
    }
}

/// On Marschner–Lobb 41³ the RMS errors are ordered box > tent > Catmull–Rom, and the
/// windowed sinc beats the tent at every radius (the measured gaps are 10 % and more, far
/// beyond the 1e-7 jitter of the lattice sums).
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
    for radius in SINC_RADII {
        let sinc = e(Filter::Sinc { radius });
        println!("sinc radius {radius}: RMS {sinc:.5} (trilinear {tent:.5})");
        assert!(
            sinc < 0.9 * tent,
            "radius {radius}: {sinc} vs trilinear {tent}"
        );
    }
}

// ---- Lesson 4: normals ------------------------------------------------------------------

use dvrlab::camera::{AxisView, Camera, Projection, View};
use dvrlab::classification::preset;
use dvrlab::gradient::{Estimator, GradientSettings, gradient, normal, zero_gradient};
use dvrlab::illumination::{Light, Phong};
use dvrlab::render::{GUARD_WARNING, Image, RenderSettings, ScalarColour, Shading, render};
use dvrlab::traversal::{Mode, Order};

/// A linear field s = 0.5 + w·(p − box centre) on a random grid (dims ≥ 2), with w scaled so
/// s stays in [0.1, 0.9]; returns the field and its exact gradient w.
fn linear_field() -> impl Strategy<Value = (ScalarField, Vec3)> {
    (
        prop::array::uniform3(2usize..7),
        prop::array::uniform3(0.3f32..3.0),
        prop::array::uniform3(-1.0f32..1.0),
    )
        .prop_map(|(dims, sp, dir)| {
            let spacing = Vec3::from_array(sp);
            let half = (Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32) - Vec3::ONE)
                * spacing
                / 2.0;
            // |w·(p − c)| ≤ Σ|wᵢ|·halfᵢ = 0.4.
            let w = Vec3::from_array(dir) * 0.4
                / (Vec3::from_array(dir).abs() * half).element_sum().max(1e-3);
            let field = ScalarField::from_fn(dims, spacing, |i, j, k| {
                let p = Vec3::new(i as f32, j as f32, k as f32) * spacing;
                0.5 + w.dot(p - half)
            })
            .unwrap();
            (field, w)
        })
}

/// Random volumes on small grids: uniform values, 8-bit-quantized values (plateaus), a
/// constant, and a sprinkle of NaN voxels.
fn any_volume() -> impl Strategy<Value = ScalarField> {
    (prop::array::uniform3(1usize..6), 0u8..4, any::<u64>()).prop_map(|(dims, kind, seed)| {
        let mut state = seed | 1;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        ScalarField::from_fn(dims, Vec3::new(1.0, 0.7, 1.3), |_, _, _| match kind {
            0 => next(),
            1 => (next() * 4.0).floor() / 255.0 + 0.5,
            2 => 0.6,
            _ if next() < 0.2 => f32::NAN,
            _ => next(),
        })
        .unwrap()
    })
}

proptest! {
    #![proptest_config(config())]

    /// Every estimator is exact on linear fields, faces and corners included (one-sided at
    /// the faces). Tolerance: f32 values near 0.5 carry ~1e-7 rounding, divided by the
    /// smallest difference step (≥ 0.3 world units), and by more for Sobel's 9 terms: 2e-5.
    #[test]
    fn gradients_are_exact_on_linear_fields((field, w) in linear_field(), at in prop::array::uniform3(-0.2f32..1.2)) {
        let d = field.grid().dims();
        let top = Vec3::new(d[0] as f32, d[1] as f32, d[2] as f32) - Vec3::ONE;
        // Positions beyond [0,1] clamp onto the faces, so faces are hit often.
        let p = (Vec3::from_array(at) * top).clamp(Vec3::ZERO, top);
        for estimator in Estimator::ALL {
            let g = gradient(&field, p, &GradientSettings { estimator, ..GradientSettings::default() });
            prop_assert!((g - w).abs().max_element() < 2e-5, "{}: {g} vs {w} at {p}", estimator.name());
        }
    }

    /// No NaN or infinity reaches an image for any volume — random, 8-bit plateaus, constant,
    /// NaN voxels — in any mode, shaded, with the guard on or off.
    #[test]
    fn images_are_always_finite(field in any_volume(), guard in any::<bool>(), m in 0usize..6) {
        let g = field.grid();
        let cam = Camera::fit(View::Orbit { azimuth: 30.0, elevation: 20.0 }, Projection::Perspective, g.box_max(), g.spacing(), 6, 5);
        let mode = [Mode::Composite, Mode::Mip, Mode::Minip, Mode::Average, Mode::Additive, Mode::Threshold { iso: 0.55 }][m];
        let settings = RenderSettings {
            mode,
            shading: Some(Shading { phong: Phong::default(), light: Light::Headlight }),
            gradient_guard: guard,
            gradient_opacity: Some(0.1),
            ..RenderSettings::default()
        };
        let img = render(&field, &preset("ramp").unwrap(), &cam, &settings, &|_| {}).0;
        prop_assert!(img.pixels.iter().all(|p| p.is_finite()));
        if guard {
            prop_assert!(img.pixels.iter().all(|p| *p != GUARD_WARNING));
        }
        for p in [Vec3::ZERO, g.box_max(), 0.5 * g.box_max()] {
            let n = normal(gradient(&field, g.voxel_from_world(p), &GradientSettings::default()), zero_gradient(&field));
            prop_assert!(n.is_none_or(|n| n.is_finite() && (n.length() - 1.0).abs() < 1e-5));
        }
    }
}

/// Central differences (and Sobel) converge at O(h²), forward at O(h), as the grid is refined
/// with h = 1 voxel. The measured order over 33 → 65 → 129 must lie within 0.2 of the
/// expected one (the O(h) term of the next order shifts it by ~0.05 at these sizes).
#[test]
fn gradient_estimators_converge_at_their_order() {
    use dvrlab::synthetic::gradient_rms;
    for e in Estimator::ALL {
        let errs: Vec<f64> = [33, 65, 129]
            .iter()
            .map(|&n| gradient_rms(n, e, 6))
            .collect();
        let order = (errs[1] / errs[2]).ln() / (128.0f64 / 64.0).ln();
        println!("{}: errors {errs:?}, measured order {order:.3}", e.name());
        assert!(
            (order - e.order() as f64).abs() < 0.2,
            "{}: order {order}",
            e.name()
        );
        assert!(errs[0] > errs[1] && errs[1] > errs[2]);
    }
}

// ---- Lesson 5: Phong ----------------------------------------------------------------------

use dvrlab::illumination::{direction, phong};

proptest! {
    #![proptest_config(config())]

    /// The shaded colour lies in [0,1]. (The laws of the terms themselves — bounded, no
    /// light from behind, the mirror-direction peak, independence of vector lengths — are lab
    /// 5's checks, run on the crate's implementation in tests/labs.rs.)
    #[test]
    fn shaded_colour_is_bounded(p in phong(), n in direction(), l in direction(), v in direction(), rgb in prop::array::uniform3(0.0f32..=1.0)) {
        let c = p.shade(Vec3::from_array(rgb), n, l, v);
        prop_assert!(c.min_element() >= 0.0 && c.max_element() <= 1.0);
    }

    /// With k_d = 1, k_s = 0, I_a + I_p = 1 and the light along N the colour is unchanged
    /// (1e-6: one f32 multiply-add).
    #[test]
    fn full_light_along_the_normal_keeps_the_colour(i_a in 0.0f32..=1.0, n in direction(), rgb in prop::array::uniform3(0.0f32..=1.0), two in any::<bool>()) {
        let p = Phong::new(i_a, 1.0 - i_a, 1.0, 0.0, 10.0, two).unwrap();
        let rgb = Vec3::from_array(rgb);
        prop_assert!((p.shade(rgb, n, n, n) - rgb).abs().max_element() < 1e-6);
    }

}

// ---- Lesson 6: traversal -------------------------------------------------------------------

fn axis_render(field: &ScalarField, settings: &RenderSettings) -> Image {
    let g = field.grid();
    let cam = Camera::voxel_columns(AxisView::PosZ, g.dims(), g.spacing());
    render(field, &preset("ramp").unwrap(), &cam, settings, &|_| {}).0
}

fn orbit_render(field: &ScalarField, settings: &RenderSettings) -> Image {
    let g = field.grid();
    let cam = Camera::fit(
        View::Orbit {
            azimuth: 37.0,
            elevation: 23.0,
        },
        Projection::Perspective,
        g.box_max(),
        g.spacing(),
        9,
        7,
    );
    render(field, &preset("spectrum").unwrap(), &cam, settings, &|_| {}).0
}

fn mode(m: Mode) -> RenderSettings {
    RenderSettings {
        mode: m,
        early_termination: 1.0,
        ..RenderSettings::default()
    }
}

proptest! {
    #![proptest_config(config())]

    /// MIP does not depend on traversal order, bit for bit (max is exact).
    #[test]
    fn mip_ignores_order(field in small_field()) {
        let a = orbit_render(&field, &mode(Mode::Mip));
        let b = orbit_render(&field, &RenderSettings { order: Order::BackToFront, ..mode(Mode::Mip) });
        prop_assert_eq!(a.pixels, b.pixels);
    }

    /// MIP never decreases under nested refinement: halving the step keeps every sample
    /// position (bit for bit: halving is exact in floating point) and adds new ones.
    #[test]
    fn mip_never_decreases_when_refined(field in small_field(), filter in prop::sample::select(vec![Filter::Nearest, Filter::Trilinear])) {
        let at = |step| orbit_render(&field, &RenderSettings { step, filter, ..mode(Mode::Mip) });
        let (coarse, fine, finer) = (at(1.0), at(0.5), at(0.25));
        for i in 0..coarse.pixels.len() {
            prop_assert!(fine.pixels[i].x >= coarse.pixels[i].x && finer.pixels[i].x >= fine.pixels[i].x);
        }
    }

    /// With nearest or trilinear filtering MIP never exceeds the largest node value
    /// (convex combinations; 1e-6 for the lerp's rounding).
    #[test]
    fn mip_is_bounded_by_the_data(field in small_field(), filter in prop::sample::select(vec![Filter::Nearest, Filter::Trilinear]), step in 0.1f32..2.0) {
        let max = field.values().iter().cloned().fold(0.0, f32::max);
        let img = orbit_render(&field, &RenderSettings { step, filter, ..mode(Mode::Mip) });
        prop_assert!(img.pixels.iter().all(|p| p.x <= max + 1e-6));
    }

    /// Seen along z (the smallest spacing) with one pixel per voxel column and a step of 1/m
    /// voxel, MIP equals each column's maximum. Tolerance 1e-5: sample positions k·Δ/m round
    /// by an ulp of z (≈ 1e-7·z), a fraction ≲ 1e-6 of a cell here, times node jumps ≤ 1.
    #[test]
    fn axis_mip_is_the_column_maximum(dims in prop::array::uniform3(2usize..6), m in 1u32..5, values in prop::collection::vec(0.0f32..=1.0, 125), sxy in prop::array::uniform2(1.0f32..40.0), sz in 0.05f32..20.0) {
        // z has the smallest spacing (Δ₀), x and y any larger one that rounds inexactly.
        let spacing = Vec3::new(sxy[0] * sz, sxy[1] * sz, sz);
        let field = ScalarField::from_fn(dims, spacing, |i, j, k| values[i + 5 * (j + 5 * k)]).unwrap();
        let img = axis_render(&field, &RenderSettings { step: 1.0 / m as f32, ..mode(Mode::Mip) });
        for i in 0..dims[0] {
            for j in 0..dims[1] {
                let col = (0..dims[2]).map(|k| field.at(i, j, k)).fold(0.0, f32::max);
                let px = img.get(i as u32, (dims[1] - 1 - j) as u32).x;
                prop_assert!((px - col).abs() < 1e-5, "column ({i},{j}): {px} vs {col}");
            }
        }
    }

    /// MinIP ≤ average ≤ MIP per pixel (1e-6: the average's f32 sums).
    #[test]
    fn minip_average_mip_are_ordered(field in small_field(), step in 0.2f32..2.0) {
        let [lo, mean, hi] = [Mode::Minip, Mode::Average, Mode::Mip].map(|m| orbit_render(&field, &RenderSettings { step, ..mode(m) }));
        for i in 0..lo.pixels.len() {
            prop_assert!(lo.pixels[i].x <= mean.pixels[i].x + 1e-6 && mean.pixels[i].x <= hi.pixels[i].x + 1e-6);
        }
    }

    /// Average and additive are linear in the data: scaling s by c scales the pixel by c
    /// (1e-5: f32 sums of up to a few dozen terms).
    #[test]
    fn average_and_additive_are_linear(field in small_field(), c in 0.0f32..=1.0) {
        let scaled = ScalarField::from_fn(field.grid().dims(), field.grid().spacing(), |i, j, k| c * field.at(i, j, k)).unwrap();
        for m in [Mode::Average, Mode::Additive] {
            let (a, b) = (orbit_render(&field, &mode(m)), orbit_render(&scaled, &mode(m)));
            for i in 0..a.pixels.len() {
                prop_assert!((a.pixels[i] * c - b.pixels[i]).abs().max_element() < 1e-5, "{}", m.name());
            }
        }
    }

    /// Front to back equals back to front without early termination (1e-5: f32 sums).
    #[test]
    fn composite_orders_agree(field in small_field(), i0 in prop::array::uniform3(0.0f32..=1.0)) {
        let background = Vec3::from_array(i0);
        let ftb = orbit_render(&field, &RenderSettings { background, ..mode(Mode::Composite) });
        let btf = orbit_render(&field, &RenderSettings { background, order: Order::BackToFront, ..mode(Mode::Composite) });
        for i in 0..ftb.pixels.len() {
            prop_assert!((ftb.pixels[i] - btf.pixels[i]).abs().max_element() < 1e-5);
        }
    }

    /// Absorption only is I₀·(1 − A), A being composite's accumulated opacity for the same TF
    /// and step: composite's C + (1 − A)·I₀ with I₀ = 1 and with I₀ = 0 differ by 1 − A.
    /// Early termination on in both (it stops both at the same sample). 1e-6: f32 sums.
    #[test]
    fn absorption_is_what_composite_lets_through(field in small_field(), step in 0.2f32..2.0, i0 in prop::array::uniform3(0.0f32..=1.0), a_max in 0.5f32..=1.0) {
        let i0 = Vec3::from_array(i0);
        let settings = |m, background| RenderSettings { step, background, early_termination: a_max, ..mode(m) };
        let white = orbit_render(&field, &settings(Mode::Composite, Vec3::ONE));
        let black = orbit_render(&field, &settings(Mode::Composite, Vec3::ZERO));
        let absorbed = orbit_render(&field, &settings(Mode::Absorption, i0));
        for i in 0..absorbed.pixels.len() {
            let through = white.pixels[i].x - black.pixels[i].x;
            prop_assert!((absorbed.pixels[i] - i0 * through).abs().max_element() < 1e-6, "{} vs {}", absorbed.pixels[i], i0 * through);
        }
    }

    /// A homogeneous slab L long, seen along z, lets through e^(−kL) of I₀, with the
    /// extinction k = −ln(1 − α)/Δ₀ of the TF's α, for any step (opacity correction makes the
    /// product exact); 1e-4 for up to ~900 f32 powers and products.
    #[test]
    fn absorption_of_a_slab_is_exponential(alpha in 0.01f32..0.6, nz in 2usize..30, sz in 0.2f32..3.0, step in 0.1f32..2.0) {
        let field = ScalarField::from_fn([3, 3, nz], Vec3::new(1.0, 1.0, sz), |_, _, _| 0.5).unwrap();
        let g = field.grid();
        let tf = TransferFunction::new(vec![
            ControlPoint { s: 0.0, rgba: [0.3, 0.6, 0.9, alpha] },
            ControlPoint { s: 1.0, rgba: [0.3, 0.6, 0.9, alpha] },
        ]).unwrap();
        let cam = Camera::voxel_columns(AxisView::PosZ, g.dims(), g.spacing());
        let img = render(&field, &tf.lut(1024), &cam, &RenderSettings { step, background: Vec3::ONE, ..mode(Mode::Absorption) }, &|_| {}).0;
        let (length, delta0) = ((nz - 1) as f32 * sz, g.delta0());
        let k = -(1.0 - alpha as f64).ln() / delta0 as f64;
        let expected = (-k * length as f64).exp();
        let px = img.get(1, 1);
        prop_assert!((px - Vec3::splat(expected as f32)).abs().max_element() < 1e-4, "{px} vs {expected}");
    }

    /// The renderer itself converges at its rules' orders: on a slab whose opacity grows
    /// along the view ([`renderer_convergence`], a closed form along every ray), the largest
    /// pixel error halves per halved step for the end-point rules and quarters for the
    /// midpoint (the renderer's emission is the segment form). Each measured order, from
    /// successive errors, within ±0.15 of theory; every error is at least ten times the f32
    /// rounding floor of the ray's sum (its samples × ε), or the ratio would measure rounding.
    #[test]
    fn renderer_converges_at_the_rules_order(a0 in 0.02f64..0.1, a1 in 0.5f64..0.65) {
        for (rule, rows) in renderer_convergence((a0, a1), renderer_convergence_steps) {
            let want = rule.order(Emission::Segment) as f64;
            for pair in rows.windows(2) {
                let (e0, e1, step) = (pair[0].error, pair[1].error, pair[1].step);
                let floor = pair[1].samples as f64 * f32::EPSILON as f64;
                prop_assert!(e1 >= 10.0 * floor, "{} at step {step}: error {e1} vs floor {floor}", rule.name());
                let measured = (e0 / e1).log2();
                prop_assert!((measured - want).abs() <= 0.15, "{} at step {step}: measured order {measured}", rule.name());
            }
        }
    }

    /// Early ray termination at A_max changes the image by at most 1 − A_max per channel for
    /// colours and background in [0,1] (what is left behind is attenuated by 1 − A ≤ 1 − A_max),
    /// plus 1e-6 for f32, and by at most that plus one step in 8 bits.
    #[test]
    fn early_termination_error_is_bounded(field in small_field(), a_max in 0.3f32..1.0, i0 in prop::array::uniform3(0.0f32..=1.0)) {
        let background = Vec3::from_array(i0);
        let full = orbit_render(&field, &RenderSettings { background, ..mode(Mode::Composite) });
        let cut = orbit_render(&field, &RenderSettings { background, early_termination: a_max, ..mode(Mode::Composite) });
        for i in 0..full.pixels.len() {
            prop_assert!((full.pixels[i] - cut.pixels[i]).abs().max_element() <= 1.0 - a_max + 1e-6);
        }
        let (a, b) = (full.to_rgb8(), cut.to_rgb8());
        let bound = (255.0 * (1.0 - a_max)).ceil() as u8 + 1;
        prop_assert!(a.pixels().zip(b.pixels()).all(|(p, q)| (0..3).all(|c| p[c].abs_diff(q[c]) <= bound)));
    }
}

proptest! {
    #![proptest_config(config())]

    /// The viewer's ray probe walks the ray caster's segments: its last sample's
    /// C + (1 − A)·I₀ is `cast_ray`'s colour without early termination (1e-6: the same f32
    /// operations in the same order, so only the final sum's rounding may differ), A never
    /// decreases and stays in [0, 1], and every α_Δ lies in [0, 1].
    #[test]
    fn ray_probe_ends_in_the_pixel(field in small_field(), i0 in prop::array::uniform3(0.0f32..=1.0), step in 0.1f32..2.0, px in 0u32..9, py in 0u32..7) {
        use dvrlab::render::{cast_ray, probe_ray};
        let g = field.grid();
        let cam = Camera::fit(
            View::Orbit { azimuth: 37.0, elevation: 23.0 },
            Projection::Perspective,
            g.box_max(),
            g.spacing(),
            9,
            7,
        );
        let settings = RenderSettings { background: Vec3::from_array(i0), step, ..mode(Mode::Composite) };
        let tf = preset("spectrum").unwrap();
        let ray = cam.ray(px, py);
        let samples = probe_ray(&field, &tf, &ray, &settings, 1.0);
        let pixel = cast_ray(&field, &tf, &ray, &settings, 1.0);
        match samples.last() {
            None => prop_assert_eq!(pixel.colour, settings.background),
            Some(last) => {
                let c = last.colour + (1.0 - last.opacity) * settings.background;
                prop_assert!((c - pixel.colour).abs().max_element() < 1e-6, "{c} vs {}", pixel.colour);
                prop_assert_eq!(samples.len() as u32, pixel.samples);
            }
        }
        let mut a = 0.0;
        for p in &samples {
            prop_assert!(p.opacity >= a && p.opacity <= 1.0 && (0.0..=1.0).contains(&p.alpha));
            a = p.opacity;
        }
    }
}

/// Turning the scalar modes' TF colouring on shows the TF's colour at the result.
#[test]
fn scalar_modes_colour_by_tf_when_asked() {
    let field = ScalarField::from_fn([3, 3, 3], Vec3::ONE, |_, _, _| 0.6).unwrap();
    let tf = preset("spectrum").unwrap();
    let g = field.grid();
    let cam = Camera::voxel_columns(AxisView::PosZ, g.dims(), g.spacing());
    let s = RenderSettings {
        scalar_colour: ScalarColour::Tf,
        ..mode(Mode::Mip)
    };
    let img = render(&field, &tf, &cam, &s, &|_| {}).0;
    assert!(
        (img.get(1, 1) - tf.eval(0.6).truncate())
            .abs()
            .max_element()
            < 1e-6
    );
    let grey = render(&field, &tf, &cam, &mode(Mode::Mip), &|_| {}).0;
    assert!((grey.get(1, 1) - Vec3::splat(0.6)).abs().max_element() < 1e-6);
}

// ---- Lesson 8: pre-integrated classification -----------------------------------------------

proptest! {
    #![proptest_config(config())]

    /// A table's diagonal (s_front = s_back) is post-classification at that value, opacity
    /// corrected for the table's length d: α = 1 − (1 − α(s))^d and C = rgb(s)·α (1e-5: one
    /// powf and a product in f32), for any TF and d.
    #[test]
    fn table_diagonal_is_post_classification(tf in transfer_function(), d in 0.05f32..4.0) {
        use dvrlab::preintegration::{Integration, PreIntegrated};
        let lut = tf.lut(33);
        let table = PreIntegrated::new(&lut, 33, d, Integration::Full).unwrap();
        for i in 0..33 {
            let s = i as f32 / 32.0;
            let v = lut.classify(s);
            let a = 1.0 - (1.0 - v.w).powf(d);
            let e = table.entry(i, i);
            prop_assert!((e.w - a).abs() < 1e-5, "α {} vs {a} at s = {s}", e.w);
            prop_assert!((e.truncate() - v.truncate() * a).abs().max_element() < 1e-5);
        }
    }

    /// Every entry is a possible segment: 0 ≤ α ≤ 1 and 0 ≤ C ≤ α·max(rgb) ≤ α, for both
    /// integrations (1e-6: f32 sums).
    #[test]
    fn table_entries_are_bounded(tf in transfer_function(), d in 0.05f32..4.0) {
        use dvrlab::preintegration::{Integration, PreIntegrated};
        for method in Integration::ALL {
            let table = PreIntegrated::new(&tf.lut(17), 17, d, method).unwrap();
            for e in table.entries() {
                prop_assert!((0.0..=1.0 + 1e-6).contains(&e.w));
                prop_assert!(e.truncate().cmpge(Vec3::ZERO).all());
                prop_assert!(e.truncate().max_element() <= e.w + 1e-6);
            }
        }
    }
}

/// The table converges as its resolution grows: against a 512² table, the largest error of
/// the bilinear lookup over a 101×101 grid of (s_front, s_back) falls by at least 1.4× with
/// every doubling of the side from 16 to 128 (first order: the lookup's error sits on the
/// peak's edges, measured ≈ 2× per doubling), and is below 0.075 at 128 (measured 0.059; the peak TF:
/// opacity rises from 0 to 0.8 over 0.02 in s, the hardest case among the presets).
#[test]
fn preintegration_table_converges_with_resolution() {
    use dvrlab::preintegration::{Integration, PreIntegrated};
    let lut = preset("peak").unwrap().lut(4096);
    let reference = PreIntegrated::new(&lut, 512, 1.0, Integration::Full).unwrap();
    let mut errors = Vec::new();
    for n in [16, 32, 64, 128] {
        let table = PreIntegrated::new(&lut, n, 1.0, Integration::Full).unwrap();
        let mut worst = 0.0f32;
        for i in 0..=100 {
            for j in 0..=100 {
                let (f, b) = (i as f32 / 100.0, j as f32 / 100.0);
                let d = (table.lookup(f, b) - reference.lookup(f, b))
                    .abs()
                    .max_element();
                worst = worst.max(d);
            }
        }
        errors.push((n, worst));
    }
    println!("table side and max error: {errors:?}");
    for w in errors.windows(2) {
        assert!(w[1].1 * 1.4 < w[0].1, "no convergence: {errors:?}");
    }
    assert!(errors.last().unwrap().1 < 0.075, "{errors:?}");
}

/// Where s is linear along the rays, pre-integration is exact at any step: on a linear ramp
/// with the peak TF, pre-integrated segments 4 voxels long match a post-classified reference
/// at step 0.01 (mean ≤ 0.5/255 and max ≤ 3/255: the reference's own error at its step and
/// the table's bilinear lookup), while post-classification at step 4 misses the peak (mean
/// error ≥ 5× larger).
#[test]
fn preintegration_is_exact_on_linear_fields() {
    use dvrlab::preintegration::Classifier;
    let n = 33;
    let field = ScalarField::from_fn([n, n, n], Vec3::ONE, |i, j, _| {
        (i as f32 + 0.3 * j as f32) / (1.3 * (n - 1) as f32)
    })
    .unwrap();
    let g = field.grid();
    let cam = Camera::fit(
        View::Orbit {
            azimuth: 10.0,
            elevation: 10.0,
        },
        Projection::Perspective,
        g.box_max(),
        g.spacing(),
        48,
        48,
    );
    let peak = preset("peak").unwrap();
    let post = |step| RenderSettings {
        step,
        early_termination: 1.0,
        ..RenderSettings::default()
    };
    let reference = render(&field, &peak.lut(4096), &cam, &post(0.01), &|_| {}).0;
    let pi = RenderSettings {
        classification: dvrlab::render::Classification::PreIntegrated,
        ..post(4.0)
    };
    let tf = Classifier::preintegrated(peak.lut(4096), 256, 4.0).unwrap();
    let fast = render(&field, &tf, &cam, &pi, &|_| {}).0;
    let coarse = render(&field, &peak.lut(4096), &cam, &post(4.0), &|_| {}).0;
    let stats = |img: &Image| {
        let d = img.difference_stats(&reference).unwrap();
        (d.mean, d.max)
    };
    let ((pi_mean, pi_max), (post_mean, _)) = (stats(&fast), stats(&coarse));
    println!(
        "pre-integrated: mean {pi_mean}/255, max {pi_max}/255; post: mean {post_mean}/255"
    );
    assert!(pi_mean <= 0.5 && pi_max <= 3.0, "{pi_mean} {pi_max}");
    assert!(post_mean >= 5.0 * pi_mean.max(0.1), "{post_mean}");
    assert!(
        reference
            .pixels
            .iter()
            .filter(|p| p.max_element() > 0.2)
            .count()
            > 200
    );
}
