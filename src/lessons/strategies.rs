//! The bounded strategies the lessons' property tests share: smooth and piecewise media,
//! transfer functions, small fields, and the order checks of the convergence studies.

use crate::classification::{ControlPoint, TransferFunction};
use crate::integral::{
    Emission, LinearAbsorption, LinearEmission, Medium, PiecewiseConstant, Rule, integrate,
};
use crate::volume::ScalarField;
use glam::Vec3;
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

/// Failing cases are saved under `tests/proptest-regressions/` (committed) and replayed first.
pub(crate) fn config() -> ProptestConfig {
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
pub(crate) fn linear_absorption() -> impl Strategy<Value = LinearAbsorption> {
    (0.5f64..3.0, 0.0f64..0.8, 0.1f64..1.0, 0.5f64..3.0).prop_map(|(k0, f, q, length)| {
        LinearAbsorption {
            k0,
            k1: k0 * f,
            q,
            length,
        }
    })
}

pub(crate) fn linear_emission() -> impl Strategy<Value = LinearEmission> {
    (0.2f64..3.0, 0.0f64..1.0, 0.0f64..1.0, 0.5f64..3.0)
        .prop_map(|(k, q0, q1, length)| LinearEmission { k, q0, q1, length })
}

pub(crate) fn piecewise() -> impl Strategy<Value = PiecewiseConstant> {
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
pub(crate) fn transfer_function() -> impl Strategy<Value = TransferFunction> {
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
pub(crate) fn check_orders(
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
pub(crate) fn orders_hold<M: Medium + std::fmt::Debug>(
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
pub(crate) fn schemes() -> Vec<(Rule, Emission)> {
    Emission::ALL
        .into_iter()
        .flat_map(|e| Rule::ALL.map(|r| (r, e)))
        .collect()
}

pub(crate) fn small_field() -> impl Strategy<Value = ScalarField> {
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
