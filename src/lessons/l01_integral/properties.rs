//! Lesson 1's laws as property tests (proptest); every tolerance states its reason.

use crate::compositing::{Accumulator, opacity_correction};
use crate::integral::{
    Emission, Medium, PiecewiseConstant, Rule, integrate, quadrature, transparency,
};
use crate::lessons::strategies::*;
use glam::Vec3;
use proptest::prelude::*;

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
