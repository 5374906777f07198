//! Lesson 5's laws as property tests (proptest); every tolerance states its reason.

use crate::illumination::Phong;
use crate::illumination::{direction, phong};
use crate::lessons::strategies::*;
use glam::Vec3;
use proptest::prelude::*;

proptest! {
    #![proptest_config(config())]

    /// The shaded colour lies in [0,1]. (The laws of the terms themselves — bounded, no
    /// light from behind, the mirror-direction peak, independence of vector lengths — are lab
    /// 5's checks, run on the crate's implementation in `tests/labs.rs`.)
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
