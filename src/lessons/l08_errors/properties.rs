//! Lesson 8's laws as property tests (proptest); every tolerance states its reason.

use crate::camera::{Camera, Projection, View};
use crate::classification::Classify;
use crate::classification::preset;
use crate::lessons::strategies::*;
use crate::render::{Image, RenderSettings, render};
use crate::volume::ScalarField;
use glam::Vec3;
use proptest::prelude::*;

proptest! {
    #![proptest_config(config())]

    /// A table's diagonal (s_front = s_back) is post-classification at that value, opacity
    /// corrected for the table's length d: α = 1 − (1 − α(s))^d and C = rgb(s)·α (1e-5: one
    /// powf and a product in f32), for any TF and d.
    #[test]
    fn table_diagonal_is_post_classification(tf in transfer_function(), d in 0.05f32..4.0) {
        use crate::preintegration::{Integration, PreIntegrated};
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
        use crate::preintegration::{Integration, PreIntegrated};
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
    use crate::preintegration::{Integration, PreIntegrated};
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
    use crate::preintegration::Classifier;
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
        classification: crate::render::Classification::PreIntegrated,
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
