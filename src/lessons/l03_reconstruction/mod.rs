//! Reconstruction of the field between grid nodes with convolution filters: box, tent
//! (trilinear), cubic and windowed-sinc kernels (lesson 3; book chapter "Reconstruction";
//! viewer panel "Reconstruction").

pub mod figures;
pub mod lab;
#[cfg(feature = "viewer")]
pub mod panel;
#[cfg(test)]
mod properties;
pub mod study;

use crate::lesson::{Figure, Lesson, Stage, Toggle};
use crate::volume::ScalarField;
use glam::Vec3;

/// Lesson 3's entry in the registry (`lessons::LESSONS`).
pub const LESSON: Lesson = Lesson {
    number: 3,
    title: "Reconstruction",
    stage: Stage::Reconstruction,
    modules: &["reconstruction"],
    folder: "l03_reconstruction",
    chapters: &["03-reconstruction.md"],
    program: "lesson03_reconstruction",
    figures: &[
        Figure {
            file: "reconstruction-slices.png",
            caption: "the mid-z slice of Marschner–Lobb 41³ upsampled 4× by each filter, beside the analytic function",
        },
        Figure {
            file: "reconstruction-renders.png",
            caption: "Marschner–Lobb 41³ rendered with each filter",
        },
    ],
    toggles: &[FILTER, SINC_RADIUS],
};

/// The reconstruction filter.
pub const FILTER: Toggle = Toggle {
    label: "filter",
    flags: &["--filter"],
};

/// The windowed sinc's taps on each side.
pub const SINC_RADIUS: Toggle = Toggle {
    label: "sinc radius (taps each side)",
    flags: &["--sinc-radius"],
};

/// A reconstruction filter. Positions are voxel coordinates (world / spacing); outside the
/// grid, node indices clamp to the nearest face (clamp-to-edge addressing).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Filter {
    /// Box filter: the nearest node's value (piecewise constant, interpolating).
    Nearest,
    /// Tent filter: trilinear interpolation, seven linear interpolations per cell.
    Trilinear,
    /// Tricubic Catmull–Rom: interpolating, C¹, exact for quadratics.
    CatmullRom,
    /// Tricubic uniform B-spline: smoothing, C², does not pass through the data.
    BSpline,
    /// The lecture's ideal filter, sinc, windowed by Lanczos: `radius` taps on each side per
    /// axis ((2·radius)³ in all), each axis's weights normalised to sum to 1; interpolating.
    /// A radius outside [`SINC_RADII`] is taken as the nearest one inside.
    Sinc {
        /// Taps on each side, in [`SINC_RADII`].
        radius: u8,
    },
}

/// The sinc filter's radii accepted (`--sinc-radius`).
pub const SINC_RADII: std::ops::RangeInclusive<u8> = 2..=8;

/// The sinc filter's radius when none is given: Lanczos-3, the usual choice.
pub const DEFAULT_SINC_RADIUS: u8 = 3;

impl Filter {
    /// Every filter, from cheapest to widest (the sinc at its default radius).
    pub const ALL: [Filter; 5] = [
        Filter::Nearest,
        Filter::Trilinear,
        Filter::CatmullRom,
        Filter::BSpline,
        Filter::Sinc {
            radius: DEFAULT_SINC_RADIUS,
        },
    ];

    /// The `--filter` names.
    pub const NAMES: [&'static str; 5] =
        ["nearest", "trilinear", "catmull-rom", "b-spline", "sinc"];

    /// The name used by `--filter` and in tables.
    pub fn name(self) -> &'static str {
        match self {
            Filter::Nearest => "nearest",
            Filter::Trilinear => "trilinear",
            Filter::CatmullRom => "catmull-rom",
            Filter::BSpline => "b-spline",
            Filter::Sinc { .. } => "sinc",
        }
    }

    /// Parses a `--filter` name (`sinc` at its default radius).
    pub fn from_name(name: &str) -> Option<Filter> {
        Filter::ALL.into_iter().find(|f| f.name() == name)
    }

    /// Whether the filter returns the data exactly at grid nodes.
    pub fn is_interpolating(self) -> bool {
        !matches!(self, Filter::BSpline)
    }

    /// Reconstructs s at voxel coordinates `p`. NaN (empty) nodes under the kernel make the
    /// result NaN, so the renderer treats the sample as empty.
    #[inline]
    pub fn sample(self, field: &ScalarField, p: Vec3) -> f32 {
        match self {
            Filter::Nearest => nearest(field, p),
            Filter::Trilinear => trilinear_at(field, p),
            Filter::CatmullRom => cubic_at(field, p, catmull_rom_weights),
            Filter::BSpline => cubic_at(field, p, bspline_weights),
            Filter::Sinc { radius } => sinc_at(field, p, radius),
        }
    }
}

/// Linear interpolation a + t·(b − a).
#[inline]
pub fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a + t * (b - a)
}

// ANCHOR: trilinear
/// Trilinear interpolation in one cell as the lecture's seven linear interpolations:
/// four along x, two along y, one along z. `c[dx + 2·dy + 4·dz]` is the corner value and
/// `f` ∈ [0, 1]³ the position inside the cell. Lab 3's solution.
#[inline]
pub fn trilinear(c: &[f32; 8], f: Vec3) -> f32 {
    // ANCHOR: lab_trilinear
    let c00 = lerp(c[0], c[1], f.x);
    let c10 = lerp(c[2], c[3], f.x);
    let c01 = lerp(c[4], c[5], f.x);
    let c11 = lerp(c[6], c[7], f.x);
    let c0 = lerp(c00, c10, f.y);
    let c1 = lerp(c01, c11, f.y);
    lerp(c0, c1, f.z)
    // ANCHOR_END: lab_trilinear
}
// ANCHOR_END: trilinear

/// Catmull–Rom weights of the four taps at offsets −1, 0, 1, 2 for a position t ∈ [0,1).
#[inline]
pub fn catmull_rom_weights(t: f32) -> [f32; 4] {
    let t2 = t * t;
    let t3 = t2 * t;
    [
        0.5 * (-t3 + 2.0 * t2 - t),
        0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
        0.5 * (-3.0 * t3 + 4.0 * t2 + t),
        0.5 * (t3 - t2),
    ]
}

/// Uniform cubic B-spline weights of the taps at offsets −1, 0, 1, 2 for t ∈ [0,1).
#[inline]
pub fn bspline_weights(t: f32) -> [f32; 4] {
    let s = 1.0 - t;
    let t2 = t * t;
    let t3 = t2 * t;
    [
        s * s * s / 6.0,
        (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0,
        (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0,
        t3 / 6.0,
    ]
}

// ANCHOR: lanczos
/// Lanczos-windowed sinc weights of the 2r taps at offsets −r+1 … r for a position
/// t ∈ [0, 1): w(x) = sinc(x)·sinc(x/r) at x = offset − t, sinc(x) = sin(πx)/(πx), divided
/// by their sum so that a constant is reproduced. At t = 0 every tap but the centre's sits
/// on a zero of sinc, so the filter interpolates. `None` unless r ∈ [`SINC_RADII`].
pub fn lanczos_weights(t: f32, r: u8) -> Option<[f32; 16]> {
    if !SINC_RADII.contains(&r) {
        return None;
    }
    let sinc = |x: f64| {
        if x == 0.0 {
            1.0
        } else if x.fract() == 0.0 {
            0.0 // sin(πx) at a whole x, exactly
        } else {
            (std::f64::consts::PI * x).sin() / (std::f64::consts::PI * x)
        }
    };
    let r64 = r as f64;
    let mut w = [0.0f64; 16];
    for (k, w) in w.iter_mut().take(2 * r as usize).enumerate() {
        let x = (k as f64 - r64 + 1.0) - t as f64;
        *w = sinc(x) * sinc(x / r64);
    }
    let sum: f64 = w.iter().sum();
    Some(w.map(|w| (w / sum) as f32))
}
// ANCHOR_END: lanczos

/// Index of the node nearest to coordinate `x` on an axis of `n` nodes (clamped).
#[inline]
fn clamp_index(x: f32, n: usize) -> usize {
    if x <= 0.0 { 0 } else { (x as usize).min(n - 1) }
}

/// Splits a coordinate into a cell index i ∈ [0, n−2] (0 when n = 1) and a fraction in [0, 1].
#[inline]
fn cell(x: f32, n: usize) -> (usize, usize, f32) {
    if n == 1 {
        return (0, 0, 0.0);
    }
    let i = clamp_index(x.floor(), n - 1).min(n - 2);
    let f = (x - i as f32).clamp(0.0, 1.0);
    (i, i + 1, f)
}

fn nearest(field: &ScalarField, p: Vec3) -> f32 {
    let [nx, ny, nz] = field.grid().dims();
    let q = p + Vec3::splat(0.5);
    field.at(
        clamp_index(q.x.floor(), nx),
        clamp_index(q.y.floor(), ny),
        clamp_index(q.z.floor(), nz),
    )
}

/// The nodes of the cell [`cell_corners`] reads at voxel position `p`, in its order
/// (`dx + 2·dy + 4·dz`), as voxel positions.
pub fn cell_nodes(field: &ScalarField, p: Vec3) -> [Vec3; 8] {
    let [nx, ny, nz] = field.grid().dims();
    let (i0, i1, _) = cell(p.x, nx);
    let (j0, j1, _) = cell(p.y, ny);
    let (k0, k1, _) = cell(p.z, nz);
    std::array::from_fn(|c| {
        let pick = |bit: usize, a: usize, b: usize| if c & bit == 0 { a } else { b } as f32;
        Vec3::new(pick(1, i0, i1), pick(2, j0, j1), pick(4, k0, k1))
    })
}

/// The eight corner values of the cell holding voxel position `p` (clamped to the grid),
/// ordered `dx + 2·dy + 4·dz`, and the position inside the cell.
pub fn cell_corners(field: &ScalarField, p: Vec3) -> ([f32; 8], Vec3) {
    let [nx, ny, nz] = field.grid().dims();
    let (i0, i1, fx) = cell(p.x, nx);
    let (j0, j1, fy) = cell(p.y, ny);
    let (k0, k1, fz) = cell(p.z, nz);
    let c = [
        field.at(i0, j0, k0),
        field.at(i1, j0, k0),
        field.at(i0, j1, k0),
        field.at(i1, j1, k0),
        field.at(i0, j0, k1),
        field.at(i1, j0, k1),
        field.at(i0, j1, k1),
        field.at(i1, j1, k1),
    ];
    (c, Vec3::new(fx, fy, fz))
}

fn trilinear_at(field: &ScalarField, p: Vec3) -> f32 {
    let (c, f) = cell_corners(field, p);
    trilinear(&c, f)
}

/// Separable 4×4×4 cubic reconstruction with clamp-to-edge taps.
fn cubic_at(field: &ScalarField, p: Vec3, weights: fn(f32) -> [f32; 4]) -> f32 {
    let t = p - p.floor();
    separable_at(field, p, -1, &weights(t.x), &weights(t.y), &weights(t.z))
}

/// Separable windowed-sinc reconstruction, (2r)³ clamp-to-edge taps (r clamped into
/// [`SINC_RADII`]).
fn sinc_at(field: &ScalarField, p: Vec3, r: u8) -> f32 {
    let r = r.clamp(*SINC_RADII.start(), *SINC_RADII.end());
    let t = p - p.floor();
    let taps = 2 * r as usize;
    let w = |t: f32| lanczos_weights(t, r).expect("Filter::Sinc holds a valid radius");
    let (wx, wy, wz) = (w(t.x), w(t.y), w(t.z));
    separable_at(
        field,
        p,
        1 - r as i64,
        &wx[..taps],
        &wy[..taps],
        &wz[..taps],
    )
}

/// Σ wx·wy·wz·s over the taps at offsets `first`, `first` + 1, … from the node at or below
/// `p` on each axis, indices clamped to the grid.
fn separable_at(
    field: &ScalarField,
    p: Vec3,
    first: i64,
    wx: &[f32],
    wy: &[f32],
    wz: &[f32],
) -> f32 {
    let dims = field.grid().dims();
    let base = p.floor();
    let tap =
        |b: f32, o: i64, n: usize| -> usize { (b as i64 + o).clamp(0, n as i64 - 1) as usize };
    let mut sum = 0.0;
    for (dz, wz) in wz.iter().enumerate() {
        let k = tap(base.z, first + dz as i64, dims[2]);
        let mut plane = 0.0;
        for (dy, wy) in wy.iter().enumerate() {
            let j = tap(base.y, first + dy as i64, dims[1]);
            let mut row = 0.0;
            for (dx, wx) in wx.iter().enumerate() {
                row += wx * field.at(tap(base.x, first + dx as i64, dims[0]), j, k);
            }
            plane += wy * row;
        }
        sum += wz * plane;
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_sum_to_one() {
        for t in [0.0, 0.25, 0.5, 0.9] {
            for w in [catmull_rom_weights(t), bspline_weights(t)] {
                assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-6);
            }
        }
        // Catmull–Rom interpolates: at t = 0 all weight is on the centre tap.
        assert_eq!(catmull_rom_weights(0.0), [0.0, 1.0, 0.0, 0.0]);
        for r in SINC_RADII {
            for t in [0.0, 0.25, 0.5, 0.9] {
                let w = lanczos_weights(t, r).unwrap();
                assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-6, "r {r}, t {t}");
                assert!(w[2 * r as usize..].iter().all(|&w| w == 0.0));
            }
            let at_node = lanczos_weights(0.0, r).unwrap();
            assert_eq!(at_node[r as usize - 1], 1.0, "r {r}: the centre tap");
            assert_eq!(at_node.iter().filter(|&&w| w != 0.0).count(), 1);
        }
        assert_eq!(lanczos_weights(0.5, 1), None);
        assert_eq!(lanczos_weights(0.5, 9), None);
    }

    #[test]
    fn one_node_axes_do_not_panic() {
        let f = ScalarField::from_s([1, 1, 1], Vec3::ONE, vec![0.5]).unwrap();
        for filter in Filter::ALL {
            assert!((filter.sample(&f, Vec3::new(0.3, -2.0, 5.0)) - 0.5).abs() < 1e-6);
        }
    }

    #[test]
    fn nearest_rounds_half_up() {
        let f = ScalarField::from_s([2, 1, 1], Vec3::ONE, vec![0.0, 1.0]).unwrap();
        assert_eq!(Filter::Nearest.sample(&f, Vec3::new(0.49, 0.0, 0.0)), 0.0);
        assert_eq!(Filter::Nearest.sample(&f, Vec3::new(0.5, 0.0, 0.0)), 1.0);
    }
}
