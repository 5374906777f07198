//! Half-angle slicing (Kniss, Premože, Hansen and Ebert 2002; Kniss et al. 2003; *Real-Time
//! Volume Graphics* ch. 6): volumetric shadows on the slicer. One stack of planes halfway
//! between the view and the light ([`crate::shadows::half_angle`]) is drawn in order from the
//! light; each plane is drawn twice, first into the eye buffer, its fragments shaded with the
//! light that the light buffer says reaches them, then into the light buffer, seen from the
//! light, where its opacity over the light's path through its slab attenuates the light for
//! the planes after it. Shaders: `fs_main` and `fs_light` in `shaders/slicing.wgsl`.

use glam::{Mat4, Vec3, Vec4};

/// The light buffer's texel size in units of Δ₀: half a voxel, so that its bilinear lookup
/// blurs the shadow's edge less than the reference's light volume on the nodes does.
pub const LIGHT_TEXEL: f32 = 0.5;

/// The light buffer's largest side in texels.
pub const MAX_LIGHT_SIDE: u32 = 2048;

/// The light buffer's view of the box: an orthographic projection along the light's
/// direction of travel, and the texel coordinates of a world point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightFrame {
    /// Clip space of the light pass (x, y across the buffer, depth along the light).
    pub clip_from_world: Mat4,
    /// Texel coordinate along the width: `u.xyz · x + u.w` (texel centres at whole numbers).
    pub u: Vec4,
    /// Texel coordinate along the height, as `u`.
    pub v: Vec4,
    /// The buffer's width and height in texels.
    pub size: (u32, u32),
}

impl LightFrame {
    /// The light buffer of the box [lo, hi] for a light toward `to_light` (unit), its texels
    /// [`LIGHT_TEXEL`]·`delta0` wide where they fit in `max_side` per side (else wider).
    pub fn new(to_light: Vec3, lo: Vec3, hi: Vec3, delta0: f32, max_side: u32) -> LightFrame {
        let travel = -to_light;
        let r = travel.any_orthonormal_vector();
        let up = travel.cross(r);
        let (mut min, mut max) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        for corner in crate::camera::box_corners(lo, hi) {
            let q = Vec3::new(r.dot(corner), up.dot(corner), travel.dot(corner));
            (min, max) = (min.min(q), max.max(q));
        }
        let texel = LIGHT_TEXEL * delta0;
        let side = |extent: f32| ((extent / texel).ceil() as u32).clamp(1, max_side.max(1));
        let size = (side(max.x - min.x), side(max.y - min.y));
        let centre = 0.5 * (min + max);
        let half = (0.5 * (max - min)).max(Vec3::splat(1e-6));
        // Depth over the box along the light, with a margin, to [0, 1].
        let (near, far) = (min.z - 1.0, max.z + 1.0);
        let row = |v: Vec3, w: f32| Vec4::new(v.x, v.y, v.z, w);
        let clip_from_world = Mat4::from_cols(
            row(r / half.x, -centre.x / half.x),
            row(up / half.y, -centre.y / half.y),
            row(travel / (far - near), -near / (far - near)),
            Vec4::W,
        )
        .transpose();
        // Clip x = −1 is the left edge of texel 0 and y = +1 the top of row 0.
        let (w, h) = (size.0 as f32, size.1 as f32);
        let u = row(
            r * (0.5 * w / half.x),
            (1.0 - centre.x / half.x) * 0.5 * w - 0.5,
        );
        let v = row(
            -up * (0.5 * h / half.y),
            (1.0 + centre.y / half.y) * 0.5 * h - 0.5,
        );
        LightFrame {
            clip_from_world,
            u,
            v,
            size,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The texel coordinates agree with the light pass's rasterisation: a point at clip
    /// (x, y) lies in texel ((x + 1)/2·W − ½, (1 − y)/2·H − ½), and the box lies inside the
    /// buffer, at depths in [0, 1].
    #[test]
    fn texel_coordinates_match_the_light_clip_space() {
        let (lo, hi) = (Vec3::ZERO, Vec3::new(40.0, 30.0, 20.0));
        for to_light in [Vec3::Z, Vec3::new(1.0, -0.4, 0.8).normalize(), -Vec3::X] {
            let f = LightFrame::new(to_light, lo, hi, 1.0, MAX_LIGHT_SIDE);
            let (w, h) = (f.size.0 as f32, f.size.1 as f32);
            for p in crate::camera::box_corners(lo, hi)
                .into_iter()
                .chain([Vec3::new(13.0, 7.0, 5.0)])
            {
                let c = f.clip_from_world * p.extend(1.0);
                let (u, v) = (f.u.truncate().dot(p) + f.u.w, f.v.truncate().dot(p) + f.v.w);
                assert!(
                    (u - ((c.x + 1.0) * 0.5 * w - 0.5)).abs() < 1e-3,
                    "{to_light} {p}"
                );
                assert!(
                    (v - ((1.0 - c.y) * 0.5 * h - 0.5)).abs() < 1e-3,
                    "{to_light} {p}"
                );
                assert!(c.x.abs() <= 1.0 + 1e-5 && c.y.abs() <= 1.0 + 1e-5, "{c}");
                assert!((0.0..=1.0).contains(&c.z) && c.w == 1.0, "{c}");
            }
        }
    }

    /// Texels are half a voxel wide until the side limit widens them.
    #[test]
    fn texels_are_half_a_voxel_until_the_limit() {
        let f = LightFrame::new(Vec3::Z, Vec3::ZERO, Vec3::new(40.0, 30.0, 20.0), 1.0, 2048);
        assert_eq!((f.size.0.max(f.size.1), f.size.0.min(f.size.1)), (80, 60));
        let f = LightFrame::new(Vec3::Z, Vec3::ZERO, Vec3::new(40.0, 30.0, 20.0), 1.0, 50);
        assert_eq!(f.size, (50, 50));
    }
}
