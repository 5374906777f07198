//! Built-in test volumes with analytic definitions: the Marschner–Lobb signal and a
//! distance field (lessons 2–3; book chapter "Reconstruction"; viewer panel "Volume").

use crate::reconstruction::Filter;
use crate::volume::{Volume, VoxelType};
use glam::{DVec3, Vec3};
use std::f64::consts::PI;

/// Marschner–Lobb frequency f_M (Marschner & Lobb 1994).
pub const ML_FM: f64 = 6.0;
/// Marschner–Lobb modulation α.
pub const ML_ALPHA: f64 = 0.25;
/// Default Marschner–Lobb resolution: 41³ samples over [−1,1]³.
pub const ML_DEFAULT_N: usize = 41;

/// The analytic Marschner–Lobb function ρ(x,y,z) on [−1,1]³, with values in [0,1]:
/// ρ = (1 − sin(πz/2) + α(1 + ρ_r(√(x²+y²)))) / (2(1 + α)), ρ_r(r) = cos(2π f_M cos(πr/2)).
pub fn marschner_lobb(p: DVec3) -> f64 {
    let r = (p.x * p.x + p.y * p.y).sqrt();
    let rho_r = (2.0 * PI * ML_FM * (PI * r / 2.0).cos()).cos();
    (1.0 - (PI * p.z / 2.0).sin() + ML_ALPHA * (1.0 + rho_r)) / (2.0 * (1.0 + ML_ALPHA))
}

/// The point of [−1,1]³ that voxel coordinates `p_voxel` of an n³ grid stand for.
pub fn unit_cube_from_voxel(n: usize, p_voxel: Vec3) -> DVec3 {
    let scale = 2.0 / (n.max(2) - 1) as f64;
    p_voxel.as_dvec3() * scale - DVec3::ONE
}

/// Samples `f` on an n³ grid over [−1,1]³ with unit spacing (world = voxel index).
fn sample_unit_cube(n: usize, f: impl Fn(DVec3) -> f64) -> Volume {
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

/// The Marschner–Lobb test signal sampled at n³ points over [−1,1]³ (f_M = 6, α = 0.25),
/// voxel spacing 1. `n` must be ≥ 2 (the CLI checks it).
pub fn marschner_lobb_volume(n: usize) -> Volume {
    sample_unit_cube(n, marschner_lobb)
}

/// The distance from the centre of [−1,1]³, sampled at n³ points (0 at the centre, √3 at the
/// corners), voxel spacing 1. `n` must be ≥ 2 (the CLI checks it).
pub fn sphere_volume(n: usize) -> Volume {
    sample_unit_cube(n, |p| p.length())
}

/// The RMS error of `filter` reconstructing the n³ Marschner–Lobb samples against the analytic
/// function, over `count`³ interior points (a fixed, irrational-offset lattice inside
/// [1, n−2]³ voxel coordinates, where no cubic tap needs clamping).
pub fn marschner_lobb_rms(n: usize, filter: Filter, count: usize) -> f64 {
    let volume = marschner_lobb_volume(n);
    // ρ already lies in [0,1]: normalise over exactly that range so s = ρ.
    let field = volume
        .normalized(Some((0.0, 1.0)))
        .expect("(0, 1) is a valid range");
    let span = (n - 3) as f64;
    let mut sum = 0.0;
    for k in 0..count {
        for j in 0..count {
            for i in 0..count {
                let frac =
                    |a: usize, offset: f64| 1.0 + span * ((a as f64 + offset) / count as f64);
                let p = Vec3::new(
                    frac(i, 0.3137) as f32,
                    frac(j, 0.541) as f32,
                    frac(k, 0.779) as f32,
                );
                let e = filter.sample(&field, p) as f64
                    - marschner_lobb(unit_cube_from_voxel(n, p));
                sum += e * e;
            }
        }
    }
    (sum / (count * count * count) as f64).sqrt()
}

/// A text table of [`marschner_lobb_rms`] for every filter.
pub fn reconstruction_table(n: usize, count: usize) -> String {
    let mut out = format!(
        "Marschner–Lobb {n}³, RMS error at {} interior points\n",
        count * count * count
    );
    out += &format!("{:>12}  {:>10}  {}\n", "filter", "RMS", "interpolating");
    for f in Filter::ALL {
        out += &format!(
            "{:>12}  {:>10.5}  {}\n",
            f.name(),
            marschner_lobb_rms(n, f, count),
            if f.is_interpolating() { "yes" } else { "no" }
        );
    }
    out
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
    fn sphere_is_a_distance() {
        let v = sphere_volume(3);
        assert_eq!(v.values()[v.grid().index(1, 1, 1)], 0.0);
        assert!((v.values()[0] - 3f32.sqrt()).abs() < 1e-6);
    }
}
