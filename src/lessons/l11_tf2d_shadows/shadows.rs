//! Volumetric shadows: the light that reaches a sample is attenuated by the medium between it
//! and the light (Max 1995, single scattering with shadows; Kniss et al. 2003; *Real-Time
//! Volume Graphics* ch. 6). The lecture's illumination lets light reach every point whole.
//!
//! With shadows, Phong's light-dependent terms, diffuse and specular, are scaled by the
//! transmittance toward the light, T_L(x) = exp(−∫ k(x + t·L) dt) over the ray from x to the
//! light, k = −ln(1 − α)/Δ₀ the extinction the TF gives (α per Δ₀). The ambient term, the
//! lecture's emission, is not shadowed.
//!
//! The reference computes T_L at every node once per frame by sweeping slices from the light
//! ([`LightVolume::sweep`]; the viewer keeps it while only the camera moves, since it depends
//! only on the light, the TF and the volume), and reads it trilinearly at the samples. The
//! exact shadow ray ([`exact_transmittance`]) is the oracle the sweep is tested against.

use crate::camera::Camera;
use crate::illumination::Phong;
use crate::reconstruction::Filter;
use crate::slicing::SlicePlanes;
use crate::traversal::Order;
use crate::volume::{Grid, ScalarField};
use glam::Vec3;
use rayon::prelude::*;

/// The extinction coefficient k of opacity `alpha` per reference length `delta0`:
/// −ln(1 − α)/Δ₀; 0 for α ≤ 0 or NaN (empty), infinite for α ≥ 1 (opaque).
pub fn extinction(alpha: f32, delta0: f32) -> f32 {
    if alpha.is_nan() || alpha <= 0.0 {
        0.0
    } else if alpha >= 1.0 {
        f32::INFINITY
    } else {
        -(1.0 - alpha).ln() / delta0
    }
}

// ANCHOR: shade
/// Phong with shadows: rgb·(ambient + T_L·diffuse) + T_L·specular, clamped to [0, 1], for
/// the light transmittance `t_light` ∈ [0, 1] (1: the unshadowed [`Phong::shade`]).
pub fn shade(
    phong: &Phong,
    rgb: Vec3,
    normal: Vec3,
    to_light: Vec3,
    to_eye: Vec3,
    t_light: f32,
) -> Vec3 {
    let t = phong.terms(normal, to_light, to_eye);
    (rgb * (t.ambient + t_light * t.diffuse) + Vec3::splat(t_light * t.specular))
        .clamp(Vec3::ZERO, Vec3::ONE)
}
// ANCHOR_END: shade

/// Points per step at which [`LightVolume::sweep`] classifies the field: the midpoint rule's
/// error falls as their square, and four keep it below the bilinear blur's.
pub const SWEEP_SUBSTEPS: usize = 4;

/// T_L at every node of a grid for one light direction, read trilinearly between them.
#[derive(Clone, Debug)]
pub struct LightVolume {
    /// T_L per node, storage order, as a field so that lesson 3's trilinear filter reads it.
    t: ScalarField,
    /// The unit direction toward the light it was swept for (world).
    to_light: Vec3,
}

impl LightVolume {
    // ANCHOR: sweep
    /// Sweeps the light through `grid` from the side it comes from, along −`to_light`: the
    /// data slices across the dominant axis a of the light's direction (in voxels) are
    /// visited in order from the light. A node of the first slice is lit (T = 1); every
    /// other node x looks back along the light to where its ray crosses the previous slice,
    /// q = x + ℓ·L (ℓ the distance between the slices along L), takes T there by bilinear
    /// interpolation on that slice, and attenuates it over the step:
    /// T(x) = T(q)·exp(−∫ k), the integral by the midpoint rule on [`SWEEP_SUBSTEPS`] points of
    /// the step, `k_at` the extinction at a voxel position (the TF at the reconstructed s).
    /// Where q falls outside the slice, the light entered the box through a side face within
    /// the step, and only the part of the step inside the box attenuates it. `None` for a zero
    /// direction.
    pub fn sweep(
        grid: &Grid,
        to_light: Vec3,
        k_at: impl Fn(Vec3) -> f32 + Sync,
    ) -> Option<LightVolume> {
        let to_light = to_light.try_normalize()?;
        let dims = grid.dims();
        let spacing = grid.spacing();
        let len = dims[0] * dims[1] * dims[2];
        let index = |i: [usize; 3]| i[0] + dims[0] * (i[1] + dims[1] * i[2]);
        // The light's direction of travel in voxels, its dominant axis a and the two others.
        let travel = -to_light / spacing;
        let a = (0..3)
            .max_by(|&x, &y| travel[x].abs().total_cmp(&travel[y].abs()))
            .expect("three axes");
        let (b, c) = ((a + 1) % 3, (a + 2) % 3);
        let mut t = vec![1.0f32; len];
        let field =
            |t: Vec<f32>| ScalarField::from_s(dims, spacing, t).expect("the grid's dims");
        if travel[a] == 0.0 || dims[a] < 2 {
            return Some(LightVolume {
                t: field(t),
                to_light,
            });
        }
        // One slice back toward the light, in voxels, and its length in world units.
        let back = -travel / travel[a].abs();
        let ell = 1.0 / travel[a].abs();
        let slices: Vec<usize> = if travel[a] > 0.0 {
            (0..dims[a]).collect()
        } else {
            (0..dims[a]).rev().collect()
        };
        let (nb, nc) = (dims[b], dims[c]);
        let (top_b, top_c) = ((nb - 1) as f32, (nc - 1) as f32);
        for w in slices.windows(2) {
            let (prev, here) = (w[0], w[1]);
            let node = |u: usize, v: usize, s: usize| {
                let mut i = [0; 3];
                (i[a], i[b], i[c]) = (s, u, v);
                index(i)
            };
            // T on the previous slice, bilinear at in-slice coordinates (u, v).
            let bilinear = |u: f32, v: f32| {
                let u0 = (u.floor() as usize).min(nb.saturating_sub(2));
                let v0 = (v.floor() as usize).min(nc.saturating_sub(2));
                let (u1, v1) = ((u0 + 1).min(nb - 1), (v0 + 1).min(nc - 1));
                let (fu, fv) = (
                    (u - u0 as f32).clamp(0.0, 1.0),
                    (v - v0 as f32).clamp(0.0, 1.0),
                );
                let at = |u: usize, v: usize| t[node(u, v, prev)];
                let low = at(u0, v0) + fu * (at(u1, v0) - at(u0, v0));
                let high = at(u0, v1) + fu * (at(u1, v1) - at(u0, v1));
                low + fv * (high - low)
            };
            let row: Vec<f32> = (0..nb * nc)
                .into_par_iter()
                .map(|n| {
                    let (u, v) = (n % nb, n / nb);
                    let mut x = Vec3::ZERO;
                    (x[a], x[b], x[c]) = (here as f32, u as f32, v as f32);
                    let (qu, qv) = (u as f32 + back[b], v as f32 + back[c]);
                    // The fraction of the step inside the box, along each other axis.
                    let inside = |x: f32, step: f32, top: f32| {
                        if step > 0.0 {
                            ((top - x) / step).clamp(0.0, 1.0)
                        } else if step < 0.0 {
                            (x / -step).clamp(0.0, 1.0)
                        } else {
                            1.0
                        }
                    };
                    let within = (0.0..=top_b).contains(&qu) && (0.0..=top_c).contains(&qv);
                    let (t_q, f) = if within {
                        (bilinear(qu, qv), 1.0)
                    } else {
                        (
                            1.0,
                            inside(u as f32, back[b], top_b)
                                .min(inside(v as f32, back[c], top_c)),
                        )
                    };
                    let m = SWEEP_SUBSTEPS;
                    let k_sum: f32 = (0..m)
                        .map(|i| k_at(x + back * (f * (i as f32 + 0.5) / m as f32)))
                        .sum();
                    let tau = f * ell * k_sum / m as f32;
                    if tau > 0.0 { t_q * (-tau).exp() } else { t_q }
                })
                .collect();
            for (n, value) in row.into_iter().enumerate() {
                t[node(n % nb, n / nb, here)] = value;
            }
        }
        Some(LightVolume {
            t: field(t),
            to_light,
        })
    }
    // ANCHOR_END: sweep

    /// The unit direction toward the light it was swept for.
    pub fn to_light(&self) -> Vec3 {
        self.to_light
    }

    /// T_L at node (i, j, k).
    pub fn at(&self, i: usize, j: usize, k: usize) -> f32 {
        self.t.at(i, j, k)
    }

    /// T_L at voxel position `p`, trilinear between the nodes (clamped to the grid).
    pub fn transmittance(&self, p: Vec3) -> f32 {
        Filter::Trilinear.sample(&self.t, p)
    }
}

// ANCHOR: half_angle
/// Half-angle slicing's plane normal and the eye's blending order (Kniss et al. 2003) for a
/// view along `forward` and a light toward `to_light`. The planes are perpendicular to the
/// half-way vector between the light's direction of travel P = −`to_light` and the view
/// direction V when the light is behind the viewer (V·P ≥ 0), else between P and the
/// reversed view −V: one stack, at most 45° from both the eye's rays and the light's, serves
/// the eye and the light at once. The planes are always drawn in order from the light, so
/// that each reads the light that the ones before it let through; for the eye that is front
/// to back in the first case and back to front in the second. The normal is unit and faces
/// away from the eye (n·V > 0), as [`SlicePlanes`] lists planes front to back; `None` for a
/// zero or non-finite direction.
pub fn half_angle(forward: Vec3, to_light: Vec3) -> Option<(Vec3, Order)> {
    let v = forward.try_normalize()?;
    let p = -to_light.try_normalize()?;
    Some(if v.dot(p) >= 0.0 {
        ((v + p).normalize(), Order::FrontToBack)
    } else {
        (-(p - v).normalize(), Order::BackToFront)
    })
}
// ANCHOR_END: half_angle

/// Half-angle slicing's `count` planes for `camera` and a light toward `to_light` across the
/// box [0, `box_max`] ([`half_angle`], [`SlicePlanes::across`]), with the order the eye
/// composites them in; `None` where [`half_angle`] has none.
pub fn half_angle_planes(
    camera: &Camera,
    to_light: Vec3,
    box_max: Vec3,
    count: u32,
) -> Option<(SlicePlanes, Order)> {
    let (normal, order) = half_angle(camera.forward, to_light)?;
    Some((SlicePlanes::across(normal, box_max, count), order))
}

/// The number of half-angle planes whose crossings along the view direction are `step_len`
/// apart: the planes tilt from the view by up to 45°, so they are spaced `step_len`·(n·V),
/// lest the eye's sampling thin out by up to √2. 1 where [`half_angle`] has no planes.
pub fn half_angle_count(camera: &Camera, to_light: Vec3, box_max: Vec3, step_len: f32) -> u32 {
    half_angle(camera.forward, to_light).map_or(1, |(normal, _)| {
        let spacing = step_len * normal.dot(camera.forward);
        ((SlicePlanes::depth_along(normal, box_max) / spacing).ceil() as u32).max(1)
    })
}

/// The exact shadow ray, the sweep's oracle: T_L = exp(−∫ k dt) from world point `p` along
/// `to_light` to where the ray leaves the box, by the midpoint rule with steps of at most
/// `step` (world units), `k_at` the extinction at a world point.
pub fn exact_transmittance(
    grid: &Grid,
    p: Vec3,
    to_light: Vec3,
    step: f32,
    k_at: impl Fn(Vec3) -> f32,
) -> f32 {
    let Some(dir) = to_light.try_normalize() else {
        return 1.0;
    };
    let ray = crate::camera::Ray { origin: p, dir };
    // A point on the face the light enters through has no medium before it (and no step to
    // weigh an opaque k by).
    let Some((_, t_exit)) = ray
        .box_interval(Vec3::ZERO, grid.box_max())
        .filter(|&(_, t)| t > 0.0)
    else {
        return 1.0;
    };
    let n = (t_exit / step).ceil().max(1.0) as usize;
    let h = t_exit / n as f32;
    let tau: f32 = (0..n)
        .map(|i| k_at(p + dir * ((i as f32 + 0.5) * h)) * h)
        .sum();
    (-tau).exp()
}
