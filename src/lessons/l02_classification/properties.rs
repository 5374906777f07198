//! Lesson 2's laws as property tests (proptest); every tolerance states its reason.

use crate::classification::{Classify, lut_l1_error};
use crate::lessons::strategies::*;
use proptest::prelude::*;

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
