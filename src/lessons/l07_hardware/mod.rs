//! Texture-slicing geometry: the stack of planes a slicer draws and the proxy polygons where
//! they cut the volume's box (lesson 7; book chapter "Hardware volume rendering"; viewer
//! panel "Hardware"). The CPU renderer samples the same planes for exact parity.

pub mod figures;
#[cfg(feature = "viewer")]
pub mod panel;

use crate::camera::{Camera, box_corners};
use crate::lesson::{Figure, Lesson, Stage, Toggle};
use glam::Vec3;

/// Lesson 7's entry in the registry (`lessons::LESSONS`).
pub const LESSON: Lesson = Lesson {
    number: 7,
    title: "Hardware volume rendering by texture slicing",
    stage: Stage::Hardware,
    modules: &["slicing", "gpu"],
    folder: "l07_hardware",
    chapters: &["07-hardware.md"],
    program: "lesson07_hardware",
    figures: &[
        Figure {
            file: "slicing-backends.png",
            caption: "the CPU ray caster, GPU 3-D slicing and GPU 2-D slicing of the same view, with the 2-D stack popping as the view crosses the diagonal",
        },
        Figure {
            file: "slicing-classification.png",
            caption: "pre- against post-classification on the 3-D slicer, and the slice count",
        },
    ],
    toggles: &[SAMPLING, SLICES, BACKEND],
};

/// Samples along rays, or on view- or axis-aligned planes.
pub const SAMPLING: Toggle = Toggle {
    label: "Sampling",
    flags: &["--sampling"],
};

/// The number of planes.
pub const SLICES: Toggle = Toggle {
    label: "slices",
    flags: &["--slices"],
};

/// The CPU renderer or the wgpu slicer.
pub const BACKEND: Toggle = Toggle {
    label: "Renderer",
    flags: &["--backend"],
};

/// The proxy polygons are cut from the box grown by this fraction of Δ₀ on every side, so that
/// pixel centres exactly on a face (axis views at one pixel per node) are covered despite the
/// rasterizer's top-left rule; samples there clamp to the face. The CPU's plane sampling uses
/// the same grown box, so both renderers see the same crossings.
pub const FACE_MARGIN: f32 = 0.01;

/// How the slice planes are oriented.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Slicing {
    /// View-aligned planes through a 3-D texture (trilinear).
    ViewAligned,
    /// Axis-aligned planes on the data slices of the stack whose axis is most parallel to the
    /// view (2-D textures, bilinear in the slice); the stack switches — pops — as the view
    /// crosses a diagonal.
    AxisAligned,
}

/// A stack of parallel planes n·x = dₖ, dₖ = `first` + k·`spacing` for k < `count`, listed in
/// front-to-back order for the camera that made them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlicePlanes {
    /// Unit normal, pointing away from the eye (n·forward > 0).
    pub normal: Vec3,
    /// Offset of the frontmost plane.
    pub first: f32,
    /// Distance between neighbouring planes along the normal, > 0.
    pub spacing: f32,
    /// Number of planes.
    pub count: u32,
    /// For axis-aligned slicing: the stack's axis (samples snap to its nearest data slice).
    pub snap_axis: Option<usize>,
    /// For axis-aligned slicing: the node spacing along the stack's axis; each plane is moved
    /// onto its nearest data slice, so both renderers sample exactly there.
    pub node_spacing: f32,
}

/// Projects the box corners on `n`: the interval of n·x over [0, box_max].
fn extent_along(n: Vec3, box_max: Vec3) -> (f32, f32) {
    let mut lo = f32::INFINITY;
    let mut hi = f32::NEG_INFINITY;
    for corner in box_corners(Vec3::ZERO, box_max) {
        let d = n.dot(corner);
        (lo, hi) = (lo.min(d), hi.max(d));
    }
    (lo, hi)
}

impl SlicePlanes {
    /// The planes for `camera` over the box [0, `box_max`] with voxel `spacing` and `dims`.
    ///
    /// View-aligned: `count` planes perpendicular to the view direction across the box's
    /// extent along it, at the centres of `count` equal slabs. Axis-aligned: the stack of the
    /// axis most parallel to the view, `count` planes spread evenly from the first data slice
    /// to the last (with `count` = the axis's node count, exactly the data slices), the two
    /// end planes at half weight ([`SlicePlanes::weight`]). `count` is raised to at least 1
    /// (2 for axis-aligned).
    pub fn new(
        slicing: Slicing,
        camera: &Camera,
        box_max: Vec3,
        dims: [usize; 3],
        count: u32,
    ) -> SlicePlanes {
        match slicing {
            Slicing::ViewAligned => SlicePlanes::across(camera.forward, box_max, count),
            Slicing::AxisAligned => {
                let count = count.max(2);
                let axis = camera.forward.abs().max_position();
                let sign = camera.forward[axis].signum();
                let mut normal = Vec3::ZERO;
                normal[axis] = sign;
                let extent = box_max[axis];
                let spacing = (extent / (count - 1) as f32).max(f32::MIN_POSITIVE);
                // Front to back: from the face nearest the eye.
                let first = if sign > 0.0 { 0.0 } else { -extent };
                let count = if dims[axis] == 1 { 1 } else { count };
                let node_spacing = if dims[axis] > 1 {
                    extent / (dims[axis] - 1) as f32
                } else {
                    1.0
                };
                SlicePlanes {
                    normal,
                    first,
                    spacing,
                    count,
                    snap_axis: Some(axis),
                    node_spacing,
                }
            }
        }
    }

    /// `count` planes (at least 1) perpendicular to the unit `normal` across the box's extent
    /// along it, at the centres of `count` equal slabs, listed along `normal`: view-aligned
    /// slicing's planes for `normal` = the view direction, half-angle slicing's
    /// ([`crate::shadows::half_angle_planes`]) for the half-way vector.
    pub fn across(normal: Vec3, box_max: Vec3, count: u32) -> SlicePlanes {
        let count = count.max(1);
        let (lo, hi) = extent_along(normal, box_max);
        let spacing = ((hi - lo) / count as f32).max(f32::MIN_POSITIVE);
        SlicePlanes {
            normal,
            first: lo + 0.5 * spacing,
            spacing,
            count,
            snap_axis: None,
            node_spacing: 0.0,
        }
    }

    /// The box's extent along the unit `normal`: the depth [`SlicePlanes::across`] divides.
    pub fn depth_along(normal: Vec3, box_max: Vec3) -> f32 {
        let (lo, hi) = extent_along(normal, box_max);
        hi - lo
    }

    /// The number of planes that spaces them `step_len` apart across the box for this view.
    pub fn count_for_step(
        slicing: Slicing,
        camera: &Camera,
        box_max: Vec3,
        step_len: f32,
    ) -> u32 {
        let extent = match slicing {
            Slicing::ViewAligned => SlicePlanes::depth_along(camera.forward, box_max),
            Slicing::AxisAligned => box_max[camera.forward.abs().max_position()],
        };
        match slicing {
            Slicing::ViewAligned => ((extent / step_len).ceil() as u32).max(1),
            Slicing::AxisAligned => ((extent / step_len).round() as u32 + 1).max(2),
        }
    }

    // ANCHOR: plane_weight
    /// The share of the plane spacing that plane k stands for. View-aligned planes sit at the
    /// centres of equal slabs, so each stands for a whole one. An axis-aligned stack puts its
    /// end planes on the box's faces: with whole weights a ray along the axis would cross
    /// (count − 1) + 1 spacings, one more than the box is deep, so the end planes take half
    /// (the trapezoid rule) and the stack's depth is the box's.
    pub fn weight(&self, k: u32) -> f32 {
        let end = k == 0 || k + 1 == self.count;
        if self.snap_axis.is_some() && self.count > 1 && end {
            0.5
        } else {
            1.0
        }
    }
    // ANCHOR_END: plane_weight

    /// Offset dₖ of plane k (for an axis-aligned stack, moved onto the nearest data slice).
    #[inline]
    pub fn offset(&self, k: u32) -> f32 {
        let d = self.first + k as f32 * self.spacing;
        match self.snap_axis {
            Some(axis) => {
                let sign = self.normal[axis];
                sign * ((sign * d) / self.node_spacing).round() * self.node_spacing
            }
            None => d,
        }
    }

    /// The proxy polygon of plane k: its intersection with the box [0, `box_max`], 3 to 6
    /// vertices in order around the polygon, or none if the plane misses the box.
    pub fn polygon(&self, k: u32, box_max: Vec3) -> Vec<Vec3> {
        self.polygon_in(k, Vec3::ZERO, box_max)
    }

    /// As [`SlicePlanes::polygon`] for the box [lo, hi].
    pub fn polygon_in(&self, k: u32, lo: Vec3, hi: Vec3) -> Vec<Vec3> {
        let (n, d) = (self.normal, self.offset(k));
        let corners = box_corners(lo, hi);
        let corner = |c: usize| corners[c];
        // The 12 edges join corners that differ in one bit.
        let mut points: Vec<Vec3> = Vec::with_capacity(6);
        for a in 0..8usize {
            for bit in [1usize, 2, 4] {
                let b = a | bit;
                if b == a {
                    continue;
                }
                let (pa, pb) = (corner(a), corner(b));
                let (da, db) = (n.dot(pa) - d, n.dot(pb) - d);
                if (da <= 0.0 && db >= 0.0 || da >= 0.0 && db <= 0.0) && da != db {
                    let p = pa + (pb - pa) * (da / (da - db));
                    if !points.iter().any(|q| (*q - p).length_squared() < 1e-12) {
                        points.push(p);
                    }
                }
            }
        }
        if points.len() < 3 {
            return Vec::new();
        }
        // Order the points by angle around their centroid within the plane.
        let centre = points.iter().copied().sum::<Vec3>() / points.len() as f32;
        let u = (points[0] - centre).normalize_or_zero();
        let v = n.cross(u);
        points.sort_by(|a, b| {
            let (pa, pb) = (*a - centre, *b - centre);
            pa.dot(v)
                .atan2(pa.dot(u))
                .total_cmp(&pb.dot(v).atan2(pb.dot(u)))
        });
        points
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{AxisView, Projection, View};

    #[test]
    fn polygons_have_three_to_six_vertices_on_the_plane() {
        // Looking along a cube's space diagonal, the middle planes cut regular hexagons.
        let box_max = Vec3::splat(4.0);
        let cam = Camera::fit(
            View::Orbit {
                azimuth: 45.0,
                elevation: 35.264,
            },
            Projection::Perspective,
            box_max,
            Vec3::ONE,
            8,
            8,
        );
        let planes = SlicePlanes::new(Slicing::ViewAligned, &cam, box_max, [5, 5, 5], 40);
        let mut max_vertices = 0;
        for k in 0..planes.count {
            let poly = planes.polygon(k, box_max);
            assert!((3..=6).contains(&poly.len()), "plane {k}: {}", poly.len());
            max_vertices = max_vertices.max(poly.len());
            for p in poly {
                assert!((planes.normal.dot(p) - planes.offset(k)).abs() < 1e-4);
            }
        }
        assert_eq!(max_vertices, 6, "a diagonal view cuts hexagons");
        // Each polygon lies on the box's surface, and its vertices run around it in order:
        // consecutive edges turn the same way about the normal (a convex polygon).
        for k in 0..planes.count {
            let poly = planes.polygon(k, box_max);
            for p in &poly {
                let on_face =
                    (0..3).any(|a| p[a].abs() < 1e-4 || (p[a] - box_max[a]).abs() < 1e-4);
                let inside = p.cmpge(Vec3::splat(-1e-4)).all() && p.cmple(box_max + 1e-4).all();
                assert!(on_face && inside);
            }
            let turns: Vec<f32> = (0..poly.len())
                .map(|i| {
                    let (a, b, c) = (
                        poly[i],
                        poly[(i + 1) % poly.len()],
                        poly[(i + 2) % poly.len()],
                    );
                    (b - a).cross(c - b).dot(planes.normal)
                })
                .collect();
            assert!(
                turns.iter().all(|t| *t > 0.0) || turns.iter().all(|t| *t < 0.0),
                "plane {k}"
            );
        }
        // Front to back: offsets grow along the view direction.
        assert!(planes.normal.dot(cam.forward) > 0.0);
    }

    #[test]
    fn the_two_d_stack_switches_at_the_diagonal() {
        let box_max = Vec3::splat(40.0);
        let stack = |azimuth| {
            let view = View::Orbit {
                azimuth,
                elevation: 20.0,
            };
            let cam = Camera::fit(view, Projection::Perspective, box_max, Vec3::ONE, 8, 8);
            SlicePlanes::new(Slicing::AxisAligned, &cam, box_max, [41, 41, 41], 41).snap_axis
        };
        assert_eq!(stack(44.0), Some(0));
        assert_eq!(stack(46.0), Some(1));
    }

    #[test]
    fn axis_aligned_planes_snap_onto_data_slices() {
        let box_max = Vec3::new(4.0, 3.0, 2.0);
        let view = View::Axis(AxisView::PosX);
        let cam = Camera::fit(view, Projection::Orthographic, box_max, Vec3::ONE, 8, 8);
        // 7 planes across 5 nodes: each one lands on a node, some twice.
        let planes = SlicePlanes::new(Slicing::AxisAligned, &cam, box_max, [5, 4, 3], 7);
        for k in 0..planes.count {
            let x = -planes.offset(k);
            assert_eq!(x, x.round(), "plane {k} at x = {x}");
        }
    }

    #[test]
    fn axis_aligned_stack_sits_on_data_slices() {
        let box_max = Vec3::new(4.0, 3.0, 2.0);
        let cam = Camera::fit(
            View::Axis(AxisView::PosZ),
            Projection::Orthographic,
            box_max,
            Vec3::ONE,
            8,
            8,
        );
        let planes = SlicePlanes::new(Slicing::AxisAligned, &cam, box_max, [5, 4, 3], 3);
        assert_eq!(planes.snap_axis, Some(2));
        assert_eq!(
            (planes.normal, planes.first, planes.spacing),
            (Vec3::NEG_Z, -2.0, 1.0)
        );
        assert_eq!(planes.polygon(0, box_max).len(), 4);
    }
}
