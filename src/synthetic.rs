//! Built-in test volumes with analytic definitions: the Marschner–Lobb signal and a
//! distance field (lessons 2–3; book chapter "Reconstruction"; viewer panel "Volume").

use crate::volume::{Volume, VoxelType};
use glam::{DVec3, Vec3};
use std::f64::consts::PI;

/// Marschner–Lobb frequency f_M (Marschner & Lobb 1994).
pub const ML_FM: f64 = 6.0;
/// Marschner–Lobb modulation α.
pub const ML_ALPHA: f64 = 0.25;
/// Default Marschner–Lobb resolution: 41³ samples over [−1, 1]³.
pub const ML_DEFAULT_N: usize = 41;

/// The analytic Marschner–Lobb function ρ(x,y,z) on [−1, 1]³, with values in [0, 1]:
/// ρ = (1 − sin(πz/2) + α(1 + ρ_r(√(x²+y²)))) / (2(1 + α)), ρ_r(r) = cos(2π f_M cos(πr/2)).
pub fn marschner_lobb(p: DVec3) -> f64 {
    let r = (p.x * p.x + p.y * p.y).sqrt();
    let rho_r = (2.0 * PI * ML_FM * (PI * r / 2.0).cos()).cos();
    (1.0 - (PI * p.z / 2.0).sin() + ML_ALPHA * (1.0 + rho_r)) / (2.0 * (1.0 + ML_ALPHA))
}

/// The analytic gradient of [`marschner_lobb`] in [−1, 1]³ coordinates.
pub fn marschner_lobb_gradient(p: DVec3) -> DVec3 {
    let r = (p.x * p.x + p.y * p.y).sqrt();
    let scale = 1.0 / (2.0 * (1.0 + ML_ALPHA));
    // dρ_r/dr = π² f_M sin(πr/2) sin(2π f_M cos(πr/2)).
    let drho_r = PI
        * PI
        * ML_FM
        * (PI * r / 2.0).sin()
        * (2.0 * PI * ML_FM * (PI * r / 2.0).cos()).sin();
    let radial = if r > 0.0 {
        scale * ML_ALPHA * drho_r / r
    } else {
        0.0
    };
    DVec3::new(
        radial * p.x,
        radial * p.y,
        -scale * (PI / 2.0) * (PI * p.z / 2.0).cos(),
    )
}

/// A smooth test field on [−1, 1]³ with values in [0.1, 0.9]:
/// 0.5 + 0.2·sin(1.3x + 0.4)·cos(0.9y − 0.2) + 0.2·sin(1.1z + 0.3)·cos(0.7x).
/// Lesson 4 measures the gradient estimators' order on it.
pub fn smooth(p: DVec3) -> f64 {
    0.5 + 0.2 * (1.3 * p.x + 0.4).sin() * (0.9 * p.y - 0.2).cos()
        + 0.2 * (1.1 * p.z + 0.3).sin() * (0.7 * p.x).cos()
}

/// The analytic gradient of [`smooth`] in [−1, 1]³ coordinates.
pub fn smooth_gradient(p: DVec3) -> DVec3 {
    let (a, b) = (1.3 * p.x + 0.4, 0.9 * p.y - 0.2);
    let (c, d) = (1.1 * p.z + 0.3, 0.7 * p.x);
    DVec3::new(
        0.2 * 1.3 * a.cos() * b.cos() - 0.2 * 0.7 * c.sin() * d.sin(),
        -0.2 * 0.9 * a.sin() * b.sin(),
        0.2 * 1.1 * c.cos() * d.cos(),
    )
}

/// The point of [−1, 1]³ that voxel coordinates `p_voxel` of an n³ grid stand for.
pub fn unit_cube_from_voxel(n: usize, p_voxel: Vec3) -> DVec3 {
    let scale = 2.0 / (n.max(2) - 1) as f64;
    p_voxel.as_dvec3() * scale - DVec3::ONE
}

/// Samples `f` on an n³ grid over [−1, 1]³ with unit spacing (world = voxel index).
pub fn sample_unit_cube(n: usize, f: impl Fn(DVec3) -> f64) -> Volume {
    let mut values = Vec::with_capacity(n * n * n);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let p = unit_cube_from_voxel(n, Vec3::new(i as f32, j as f32, k as f32));
                values.push(f(p) as f32);
            }
        }
    }
    Volume::new([n, n, n], Vec3::ONE, values, VoxelType::F32)
        .expect("n ≥ 1 was checked by the caller, and n³ values fill an n³ grid")
}

/// The Marschner–Lobb test signal sampled at n³ points over [−1, 1]³ (f_M = 6, α = 0.25),
/// voxel spacing 1. `n` must be ≥ 2 (the CLI checks it).
pub fn marschner_lobb_volume(n: usize) -> Volume {
    sample_unit_cube(n, marschner_lobb)
}

/// [`marschner_lobb_volume`] normalised over its own range, ready to render.
pub fn marschner_lobb_field(n: usize) -> crate::volume::ScalarField {
    marschner_lobb_volume(n)
        .normalized(None)
        .expect("a sampled volume's own range is valid")
}

/// The decades a [`hdr_volume`] spans.
pub const HDR_DECADES: f64 = 4.0;

/// A high-dynamic-range field (lesson 8): 10^(4·(ρ_ML − 1)), the Marschner–Lobb signal
/// (range [0, 1]) on a logarithmic scale, so values span four decades, 10⁻⁴ to 1, and most
/// of the structure lies below 1/255 of the maximum, where 8 bits keep nothing of it.
/// Voxel spacing 1; `n` must be ≥ 2.
pub fn hdr_volume(n: usize) -> Volume {
    sample_unit_cube(n, |p| 10f64.powf(HDR_DECADES * (marschner_lobb(p) - 1.0)))
}

/// The distance from the centre of [−1, 1]³, sampled at n³ points (0 at the centre, √3 at the
/// corners), voxel spacing 1. `n` must be ≥ 2 (the CLI checks it).
pub fn sphere_volume(n: usize) -> Volume {
    sample_unit_cube(n, |p| p.length())
}

/// A sphere's indicator blurred across its surface: s = ½·erfc((ρ − r)/(√2·σ)) on an `n`³
/// grid of unit spacing, ρ the distance from the grid's centre (voxels), so s ≈ 1 inside,
/// 0 outside, and ‖∇s‖ = exp(−(ρ − r)²/(2σ²))/(σ·√(2π)), largest on the surface: the test
/// field of 2-D transfer functions. `None` for n = 0.
pub fn blurred_sphere(n: usize, r: f64, sigma: f64) -> Option<crate::volume::ScalarField> {
    let c = 0.5 * n.saturating_sub(1) as f64;
    crate::volume::ScalarField::from_fn([n, n, n], Vec3::ONE, |i, j, k| {
        let rho = DVec3::new(i as f64 - c, j as f64 - c, k as f64 - c).length();
        (0.5 * libm::erfc((rho - r) / (std::f64::consts::SQRT_2 * sigma))) as f32
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marschner_lobb_range_and_known_values() {
        // At the origin: r = 0, ρ_r = cos(2π·6·1) = 1, so ρ = (1 − 0 + 0.25·2)/(2.5) = 0.6.
        assert!((marschner_lobb(DVec3::ZERO) - 0.6).abs() < 1e-12);
        // On the axis at z = 1: (1 − 1 + 0.5)/2.5 = 0.2.
        assert!((marschner_lobb(DVec3::new(0.0, 0.0, 1.0)) - 0.2).abs() < 1e-12);
        let v = marschner_lobb_volume(21);
        let st = v.stats();
        assert!(st.min >= 0.0 && st.max <= 1.0);
        assert_eq!(v.grid().dims(), [21, 21, 21]);
    }

    #[test]
    fn analytic_gradients_match_finite_differences() {
        let h = 1e-6;
        for p in [DVec3::new(0.3, -0.2, 0.5), DVec3::new(-0.7, 0.1, -0.4)] {
            for (f, g) in [
                (
                    marschner_lobb as fn(DVec3) -> f64,
                    marschner_lobb_gradient as fn(DVec3) -> DVec3,
                ),
                (smooth, smooth_gradient),
            ] {
                let fd = DVec3::new(
                    f(p + DVec3::X * h) - f(p - DVec3::X * h),
                    f(p + DVec3::Y * h) - f(p - DVec3::Y * h),
                    f(p + DVec3::Z * h) - f(p - DVec3::Z * h),
                ) / (2.0 * h);
                // Central differences at h = 1e-6: error ≈ h²·f‴ + 1e-16/h ≈ 1e-9.
                assert!((fd - g(p)).length() < 1e-6, "{fd} vs {}", g(p));
            }
        }
    }

    #[test]
    fn sphere_is_a_distance() {
        let v = sphere_volume(3);
        assert_eq!(v.values()[v.grid().index(1, 1, 1)], 0.0);
        assert!((v.values()[0] - 3f32.sqrt()).abs() < 1e-6);
    }
}
