//! Cameras and rays: orbit and axis views, orthographic and perspective projection, and the
//! ray–box slab test (every lesson; book chapter "Conventions"; viewer panel "Camera").

use crate::volume::Grid;
use glam::Vec3;

/// A coordinate axis with a sign: the side of the volume the camera looks from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AxisView {
    /// From +x: right = +y, up = +z.
    PosX,
    /// From −x: right = −y, up = +z.
    NegX,
    /// From +y: right = −x, up = +z.
    PosY,
    /// From −y: right = +x, up = +z.
    NegY,
    /// From +z: right = +x, up = +y.
    PosZ,
    /// From −z: right = −x, up = +y.
    NegZ,
}

impl AxisView {
    /// Every axis view.
    pub const ALL: [AxisView; 6] = [
        AxisView::PosX,
        AxisView::NegX,
        AxisView::PosY,
        AxisView::NegY,
        AxisView::PosZ,
        AxisView::NegZ,
    ];

    /// The `--view` name: `+x`, `-x`, ….
    pub fn name(self) -> &'static str {
        match self {
            AxisView::PosX => "+x",
            AxisView::NegX => "-x",
            AxisView::PosY => "+y",
            AxisView::NegY => "-y",
            AxisView::PosZ => "+z",
            AxisView::NegZ => "-z",
        }
    }

    /// Parses a `--view` name.
    pub fn from_name(name: &str) -> Option<AxisView> {
        AxisView::ALL.into_iter().find(|v| v.name() == name)
    }

    /// The image's right and up directions and the viewing direction, never mirrored
    /// (right × up = −forward).
    pub fn basis(self) -> (Vec3, Vec3, Vec3) {
        let (right, up) = match self {
            AxisView::PosX => (Vec3::Y, Vec3::Z),
            AxisView::NegX => (Vec3::NEG_Y, Vec3::Z),
            AxisView::PosY => (Vec3::NEG_X, Vec3::Z),
            AxisView::NegY => (Vec3::X, Vec3::Z),
            AxisView::PosZ => (Vec3::X, Vec3::Y),
            AxisView::NegZ => (Vec3::NEG_X, Vec3::Y),
        };
        (right, up, up.cross(right))
    }

    /// Index (0, 1, 2) of the axis the camera looks along.
    pub fn axis(self) -> usize {
        match self {
            AxisView::PosX | AxisView::NegX => 0,
            AxisView::PosY | AxisView::NegY => 1,
            AxisView::PosZ | AxisView::NegZ => 2,
        }
    }
}

/// Where the camera stands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum View {
    /// Around the box centre: azimuth from +x toward +y, elevation toward +z, in degrees.
    Orbit {
        /// Degrees from +x toward +y.
        azimuth: f32,
        /// Degrees toward +z, in [−90, 90].
        elevation: f32,
    },
    /// Along an axis, looking at the box centre.
    Axis(AxisView),
}

/// The default view: azimuth 30°, elevation 20°.
pub const DEFAULT_VIEW: View = View::Orbit {
    azimuth: 30.0,
    elevation: 20.0,
};

/// Parallel or converging rays.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Projection {
    /// Parallel rays (the default for axis views).
    Orthographic,
    /// Rays from one eye point (the default for orbit views).
    Perspective,
}

/// The vertical field of view of perspective cameras, in degrees.
pub const FOV_Y_DEG: f32 = 30.0;

/// A ray `origin + t·dir` with a unit direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Start point (world).
    pub origin: Vec3,
    /// Unit direction (world).
    pub dir: Vec3,
}

impl Ray {
    /// The parameter interval [t_entry, t_exit] inside the box [lo, hi] with t_entry ≥ 0, or
    /// `None` if the ray misses: [`slab_interval`] from t = 0 on.
    pub fn box_interval(&self, lo: Vec3, hi: Vec3) -> Option<(f32, f32)> {
        slab_interval(self, lo, hi, 0.0, f32::INFINITY)
    }
}

/// The part of `ray`'s interval [`t0`, `t1`] inside the axis-aligned box [`lo`, `hi`], by the
/// slab test, or `None` where nothing is left: each axis keeps the t between the ray's
/// crossings of its two faces, and the interval is what all three keep. The volume's box and
/// the crop box are clipped by it (the bonus of lab 6). A ray parallel to a face and lying
/// on it (within 1e-5 of the box's size) is inside; the test never divides by a zero
/// direction component, so it makes no NaN.
pub fn slab_interval(ray: &Ray, lo: Vec3, hi: Vec3, t0: f32, t1: f32) -> Option<(f32, f32)> {
    // ANCHOR: lab_crop
    let (mut t0, mut t1) = (t0, t1);
    for a in 0..3 {
        let (o, d) = (ray.origin[a], ray.dir[a]);
        if d == 0.0 {
            // Parallel to this slab: inside if on or between its faces, with a tolerance of
            // 1e-5 of the box's size so that an origin rounded off a face still counts.
            let tol = 1e-5 * (hi[a] - lo[a]).abs().max(1.0);
            if o < lo[a] - tol || o > hi[a] + tol {
                return None;
            }
            continue;
        }
        // Where the ray crosses the two faces, nearer first.
        let (mut ta, mut tb) = ((lo[a] - o) / d, (hi[a] - o) / d);
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
        }
        t0 = t0.max(ta);
        t1 = t1.min(tb);
    }
    (t0 <= t1).then_some((t0, t1))
    // ANCHOR_END: lab_crop
}

/// A pinhole or parallel camera over an image of `width`×`height` pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye point (perspective) or centre of the image plane (orthographic), world.
    pub eye: Vec3,
    /// Image right, unit.
    pub right: Vec3,
    /// Image up, unit.
    pub up: Vec3,
    /// Viewing direction, unit.
    pub forward: Vec3,
    /// Half the image plane's width and height: world units (orthographic) or tan of the
    /// half-angles (perspective).
    pub half_extent: (f32, f32),
    /// Projection.
    pub projection: Projection,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// For [`Camera::voxel_columns`]: the node spacing along the image's right and up axes;
    /// ray origins are then node index × spacing exactly (no rounding off the faces).
    pub columns: Option<(f32, f32)>,
}

impl Camera {
    /// A camera that fits the box [0, `box_max`] into a `width`×`height` image from `view`.
    ///
    /// Axis views frame the voxel footprint [−s/2, (n − ½)s] of both image axes with square
    /// pixels (see [`Camera::voxel_columns`] for one pixel per voxel column). Orbit views fit
    /// the box's bounding sphere. `spacing` is the voxel spacing.
    pub fn fit(
        view: View,
        projection: Projection,
        box_max: Vec3,
        spacing: Vec3,
        width: u32,
        height: u32,
    ) -> Camera {
        let centre = 0.5 * box_max;
        let aspect = width as f32 / height as f32;
        let (right, up, forward, half_w, half_h, radius) = match view {
            View::Axis(axis) => {
                let (right, up, forward) = axis.basis();
                let footprint = box_max.abs() + spacing;
                let w = (right * footprint).abs().max_element() / 2.0;
                let h = (up * footprint).abs().max_element() / 2.0;
                // Keep square pixels: widen whichever extent is short for this aspect.
                let (w, h) = if w / h > aspect {
                    (w, w / aspect)
                } else {
                    (h * aspect, h)
                };
                (right, up, forward, w, h, (box_max + spacing).length() / 2.0)
            }
            View::Orbit { azimuth, elevation } => {
                let (az, el) = (
                    azimuth.to_radians(),
                    elevation.clamp(-90.0, 90.0).to_radians(),
                );
                let to_eye = Vec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
                let forward = -to_eye;
                // At the poles world up is parallel to the view: use the azimuth's direction.
                let right = forward
                    .cross(Vec3::Z)
                    .try_normalize()
                    .unwrap_or_else(|| Vec3::new(-az.sin(), az.cos(), 0.0));
                let up = right.cross(forward);
                let r = box_max.length() / 2.0;
                let (w, h) = if aspect >= 1.0 {
                    (r * aspect, r)
                } else {
                    (r, r / aspect)
                };
                (right, up, forward, w, h, r)
            }
        };
        let (eye, half_extent) = match projection {
            Projection::Orthographic => (centre - forward * (radius + 1.0), (half_w, half_h)),
            Projection::Perspective => {
                let half_fov = FOV_Y_DEG.to_radians() / 2.0;
                let tan = half_fov.tan();
                // The distance at which the bounding sphere just fills the narrower field of
                // view (the eye is then outside it, so outside the box).
                let narrow = if aspect >= 1.0 {
                    half_fov
                } else {
                    (tan * aspect).atan()
                };
                let dist = radius / narrow.sin();
                (centre - forward * dist, (tan * aspect, tan))
            }
        };
        Camera {
            eye,
            right,
            up,
            forward,
            half_extent,
            projection,
            width,
            height,
            columns: None,
        }
    }

    /// The default view of a grid's box: [`DEFAULT_VIEW`], perspective, fitted to a
    /// `width`×`height` image (what `dvrlab render` shows without view flags).
    pub fn default_view(grid: &Grid, width: u32, height: u32) -> Camera {
        Camera::fit(
            DEFAULT_VIEW,
            Projection::Perspective,
            grid.box_max(),
            grid.spacing(),
            width,
            height,
        )
    }

    /// An orthographic axis view with one pixel per voxel column (`--size voxels`): the image
    /// is as many pixels wide and high as the grid has nodes along the view's right and up
    /// axes, and each pixel centre lies on a node column. Pixels are not square where the two
    /// spacings differ.
    pub fn voxel_columns(axis: AxisView, dims: [usize; 3], spacing: Vec3) -> Camera {
        let (right, up, forward) = axis.basis();
        let (ra, ua) = (right.abs().max_position(), up.abs().max_position());
        let n = Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32);
        let box_max = (n - Vec3::ONE) * spacing;
        let footprint = n * spacing;
        let centre = 0.5 * box_max;
        let radius = footprint.length() / 2.0;
        Camera {
            eye: centre - forward * (radius + 1.0),
            right,
            up,
            forward,
            half_extent: (footprint[ra] / 2.0, footprint[ua] / 2.0),
            projection: Projection::Orthographic,
            width: dims[ra] as u32,
            height: dims[ua] as u32,
            columns: Some((spacing[ra], spacing[ua])),
        }
    }

    /// The same camera magnified `zoom` times about the image centre (the image plane's half
    /// extents divided by `zoom`; > 1 narrows the view). Drops the voxel-column layout.
    pub fn zoomed(mut self, zoom: f32) -> Camera {
        self.half_extent = (self.half_extent.0 / zoom, self.half_extent.1 / zoom);
        self.columns = None;
        self
    }

    /// The same view with `width`×`height` pixels over the same image plane (more or fewer
    /// rays per pixel, lesson 8); voxel-column cameras become ordinary ones. `None` for a zero
    /// size.
    pub fn with_resolution(mut self, width: u32, height: u32) -> Option<Camera> {
        if width == 0 || height == 0 {
            return None;
        }
        // A voxel-column camera's image plane spans the node footprint, so the ordinary
        // mapping over the same half extents keeps the view.
        self.columns = None;
        self.width = width;
        self.height = height;
        Some(self)
    }

    /// The image position (x right, y down, in pixels; pixel centres at k + ½) where the world
    /// point `p` appears, or `None` behind a perspective eye. The inverse of [`Camera::ray`]:
    /// a point on the ray through pixel (px, py) projects to (px + ½, py + ½).
    pub fn project(&self, p: Vec3) -> Option<(f32, f32)> {
        let d = p - self.eye;
        let (hw, hh) = self.half_extent;
        let (u, v) = match self.projection {
            Projection::Orthographic => (d.dot(self.right) / hw, d.dot(self.up) / hh),
            Projection::Perspective => {
                let depth = d.dot(self.forward);
                if depth <= 1e-6 {
                    return None;
                }
                (
                    d.dot(self.right) / (depth * hw),
                    d.dot(self.up) / (depth * hh),
                )
            }
        };
        Some((
            (u + 1.0) * 0.5 * self.width as f32,
            (1.0 - v) * 0.5 * self.height as f32,
        ))
    }

    /// The ray through the centre of pixel (px, py); py = 0 is the top row.
    #[inline]
    pub fn ray(&self, px: u32, py: u32) -> Ray {
        if let Some((sr, su)) = self.columns {
            // Pixel (px, py) looks down node column (px, height − 1 − py) of the image axes;
            // along a negative image axis, index 0 sits at the far end of the box.
            let (ra, ua) = (
                self.right.abs().max_position(),
                self.up.abs().max_position(),
            );
            let along = |index: u32, dir: f32, n: u32, s: f32| {
                if dir > 0.0 {
                    index as f32 * s
                } else {
                    (n - 1 - index) as f32 * s
                }
            };
            let mut origin = self.eye;
            origin[ra] = along(px, self.right[ra], self.width, sr);
            origin[ua] = along(self.height - 1 - py, self.up[ua], self.height, su);
            return Ray {
                origin,
                dir: self.forward,
            };
        }
        let u = ((px as f32 + 0.5) / self.width as f32) * 2.0 - 1.0;
        let v = 1.0 - ((py as f32 + 0.5) / self.height as f32) * 2.0;
        let (hw, hh) = self.half_extent;
        match self.projection {
            Projection::Orthographic => Ray {
                origin: self.eye + self.right * (u * hw) + self.up * (v * hh),
                dir: self.forward,
            },
            Projection::Perspective => Ray {
                origin: self.eye,
                dir: (self.forward + self.right * (u * hw) + self.up * (v * hh)).normalize(),
            },
        }
    }
}

/// The eight corners of the box [lo, hi]: corner c takes hi on the axes whose bit is set in c
/// (bit 0 x, bit 1 y, bit 2 z), so corners differing in one bit share an edge.
pub fn box_corners(lo: Vec3, hi: Vec3) -> [Vec3; 8] {
    std::array::from_fn(|c| {
        Vec3::new(
            if c & 1 == 1 { hi.x } else { lo.x },
            if c & 2 == 2 { hi.y } else { lo.y },
            if c & 4 == 4 { hi.z } else { lo.z },
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_views_are_not_mirrored() {
        for v in AxisView::ALL {
            let (right, up, forward) = v.basis();
            assert_eq!(right.cross(up), -forward, "{}", v.name());
            // The camera looks from the named side toward the centre.
            let sign = if v.name().starts_with('+') { -1.0 } else { 1.0 };
            assert_eq!(forward[v.axis()], sign);
        }
    }

    #[test]
    fn project_inverts_ray() {
        let box_max = Vec3::new(4.0, 3.0, 2.0);
        for projection in [Projection::Perspective, Projection::Orthographic] {
            let cam = Camera::fit(
                View::Orbit {
                    azimuth: 40.0,
                    elevation: 25.0,
                },
                projection,
                box_max,
                Vec3::ONE,
                30,
                20,
            );
            for (px, py) in [(0, 0), (7, 13), (29, 19)] {
                let r = cam.ray(px, py);
                let (x, y) = cam.project(r.origin + r.dir * 10.0).unwrap();
                assert!(
                    (x - px as f32 - 0.5).abs() < 1e-3 && (y - py as f32 - 0.5).abs() < 1e-3
                );
            }
        }
    }

    #[test]
    fn slab_test_keeps_grazing_rays() {
        let ray = Ray {
            origin: Vec3::new(0.0, 5.0, 2.0),
            dir: Vec3::NEG_Y,
        };
        assert_eq!(
            ray.box_interval(Vec3::ZERO, Vec3::splat(2.0)),
            Some((3.0, 5.0))
        );
        let miss = Ray {
            origin: Vec3::new(-0.001, 5.0, 1.0),
            dir: Vec3::NEG_Y,
        };
        assert_eq!(miss.box_interval(Vec3::ZERO, Vec3::splat(2.0)), None);
    }

    #[test]
    fn voxel_size_pixels_sit_on_node_columns() {
        let spacing = Vec3::new(1.0, 2.0, 1.0);
        let box_max = Vec3::new(4.0, 6.0, 9.0);
        assert_eq!(box_max, Vec3::new(4.0, 6.0, 9.0));
        let cam = Camera::voxel_columns(AxisView::PosZ, [5, 4, 10], spacing);
        assert_eq!((cam.width, cam.height), (5, 4));
        for px in 0..5 {
            let r = cam.ray(px, 0);
            assert!((r.origin.x - px as f32).abs() < 1e-5);
        }
        // Top row is the largest y.
        assert!((cam.ray(0, 0).origin.y - 6.0).abs() < 1e-5);
        assert!((cam.ray(0, 3).origin.y - 0.0).abs() < 1e-5);
    }
}
