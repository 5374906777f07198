//! Lesson 4's study: each gradient estimator's RMS error on a smooth field with an analytic
//! gradient, and its measured order as the grid is refined.

use crate::gradient::{Estimator, GradientSettings, gradient};
use crate::synthetic::{sample_unit_cube, smooth, smooth_gradient};
use glam::DVec3;

/// The RMS error of `estimator`'s gradient (h = 1 voxel, trilinear) on [`smooth`] sampled at
/// n³ nodes over [−1, 1]³, against [`smooth_gradient`], at `count`³ fixed points of
/// [−0.8, 0.8]³ (the same world points for every n, so errors at different n compare).
pub fn gradient_rms(n: usize, estimator: Estimator, count: usize) -> f64 {
    let field = sample_unit_cube(n, smooth)
        .normalized(Some((0.0, 1.0)))
        .expect("valid range");
    let settings = GradientSettings {
        estimator,
        ..GradientSettings::default()
    };
    // Voxel → [−1,1]³ scales coordinates by 2/(n−1); gradients scale by the inverse.
    let to_unit = (n - 1) as f64 / 2.0;
    let mut sum = 0.0;
    for k in 0..count {
        for j in 0..count {
            for i in 0..count {
                let u = |a: usize, o: f64| -0.8 + 1.6 * (a as f64 + o) / count as f64;
                let p = DVec3::new(u(i, 0.31), u(j, 0.53), u(k, 0.77));
                let voxel = ((p + DVec3::ONE) * to_unit).as_vec3();
                let g = gradient(&field, voxel, &settings).as_dvec3() * to_unit;
                sum += (g - smooth_gradient(p)).length_squared();
            }
        }
    }
    (sum / (count * count * count) as f64).sqrt()
}

/// A text table of [`gradient_rms`] for each estimator as n doubles, with the measured order
/// (the slope of log₂ error over the last two doublings).
pub fn gradient_table(sizes: &[usize], count: usize) -> String {
    let mut out = format!("{:>6}", "n");
    for e in Estimator::ALL {
        out += &format!("  {:>12}", e.name());
    }
    out.push('\n');
    let rows: Vec<Vec<f64>> = sizes
        .iter()
        .map(|&n| {
            Estimator::ALL
                .iter()
                .map(|&e| gradient_rms(n, e, count))
                .collect()
        })
        .collect();
    for (n, row) in sizes.iter().zip(&rows) {
        out += &format!("{n:>6}");
        for e in row {
            out += &format!("  {e:>12.3e}");
        }
        out.push('\n');
    }
    out += &format!("{:>6}", "order");
    if rows.len() >= 2 {
        let (a, b) = (&rows[rows.len() - 2], &rows[rows.len() - 1]);
        let ratio = (sizes[sizes.len() - 1] - 1) as f64 / (sizes[sizes.len() - 2] - 1) as f64;
        for (e, (ea, eb)) in Estimator::ALL.iter().zip(a.iter().zip(b)) {
            out += &format!(
                "  {:>12}",
                format!("{:.2} (exp {})", (ea / eb).ln() / ratio.ln(), e.order())
            );
        }
    }
    out.push('\n');
    out
}
