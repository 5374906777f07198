//! Lesson 3's laws as property tests (proptest); every tolerance states its reason.

use crate::lessons::strategies::*;
use crate::reconstruction::{Filter, SINC_RADII};
use crate::volume::ScalarField;
use glam::Vec3;
use proptest::prelude::*;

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
    use crate::lessons::l03_reconstruction::study::marschner_lobb_rms;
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
