//! Lesson 3's study: how far each filter's reconstruction of Marschner–Lobb lies from the
//! analytic function (the table lesson 3's program prints and its chapter includes).

use crate::reconstruction::Filter;
use crate::synthetic::{marschner_lobb, marschner_lobb_volume, unit_cube_from_voxel};
use glam::Vec3;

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

/// A Markdown table of [`marschner_lobb_rms`] for every filter (the sinc at each radius):
/// what lesson 3's program prints and the book's reconstruction chapter includes.
pub fn reconstruction_table(n: usize, count: usize) -> String {
    let mut out = format!(
        "Marschner–Lobb {n}³, RMS error against the analytic function at {} interior points:\n\n",
        count * count * count
    );
    out += "| filter | RMS | interpolating |\n|---|---|---|\n";
    let sincs = crate::reconstruction::SINC_RADII.map(|radius| Filter::Sinc { radius });
    for f in Filter::ALL
        .into_iter()
        .filter(|f| !matches!(f, Filter::Sinc { .. }))
        .chain(sincs)
    {
        let name = match f {
            Filter::Sinc { radius } => format!("sinc, radius {radius}"),
            f => f.name().to_string(),
        };
        out += &format!(
            "| {name} | {:.5} | {} |\n",
            marschner_lobb_rms(n, f, count),
            if f.is_interpolating() { "yes" } else { "no" }
        );
    }
    out
}
