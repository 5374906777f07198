//! Clipping: an axis-aligned crop box (six planes, as VTK's cropping region or VAPOR's
//! extents) and one arbitrarily oriented plane, which cut the volume open to show its inside
//! (book chapter "Compositing and traversal", section "Cutting the volume open"; the viewer's
//! compositing panel; `--crop`, `--clip-plane`, `--cap`).
//!
//! The CPU ray caster clips each ray's interval analytically — the crop box is one more slab
//! test, the plane one more half-line — so samples start on the cut exactly, rather than
//! being taken and thrown away. The GPU slicers discard the fragments outside (see
//! `shaders/slicing.wgsl`). With a *cap*, a ray that enters the kept region through the
//! clipping plane first meets the cut face, painted opaque with the transfer function's
//! colour of s there, so a cut through an opaque region reads as a slice of the data.

use crate::camera::{Ray, slab_interval};
use crate::volume::Grid;
use glam::Vec3;
use thiserror::Error;

/// Why a crop box or plane was refused.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum ClipError {
    /// A crop box whose low index exceeds its high one along an axis.
    #[error("crop box: {axis} {lo} > {hi} (need X0 ≤ X1, Y0 ≤ Y1, Z0 ≤ Z1)")]
    Inverted {
        /// "x", "y" or "z".
        axis: &'static str,
        /// The low index.
        lo: usize,
        /// The high index.
        hi: usize,
    },
    /// A crop box that lies outside the grid along an axis.
    #[error("crop box: {axis} {lo}…{hi} lies outside the volume's nodes 0…{last}")]
    Outside {
        /// "x", "y" or "z".
        axis: &'static str,
        /// The low index.
        lo: usize,
        /// The high index.
        hi: usize,
        /// The last node index along the axis.
        last: usize,
    },
    /// A plane normal of zero length (or not finite).
    #[error("clip plane: the normal ({0}, {1}, {2}) has no direction")]
    ZeroNormal(f32, f32, f32),
    /// A plane offset that is not finite.
    #[error("clip plane: the offset D = {0} is not a finite number")]
    BadOffset(f32),
}

/// An axis-aligned crop box in voxel indices, inclusive: nodes `lo[a]..=hi[a]` are kept.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CropBox {
    /// The first kept node per axis.
    pub lo: [usize; 3],
    /// The last kept node per axis.
    pub hi: [usize; 3],
}

const AXES: [&str; 3] = ["x", "y", "z"];

impl CropBox {
    /// Checks `lo ≤ hi` per axis and clamps `hi` to the grid (a crop box reaching past the
    /// volume keeps what is there); a box wholly outside is an error.
    pub fn new(lo: [usize; 3], hi: [usize; 3], dims: [usize; 3]) -> Result<CropBox, ClipError> {
        let mut hi_c = hi;
        for a in 0..3 {
            if lo[a] > hi[a] {
                return Err(ClipError::Inverted {
                    axis: AXES[a],
                    lo: lo[a],
                    hi: hi[a],
                });
            }
            let last = dims[a] - 1;
            if lo[a] > last {
                return Err(ClipError::Outside {
                    axis: AXES[a],
                    lo: lo[a],
                    hi: hi[a],
                    last,
                });
            }
            hi_c[a] = hi[a].min(last);
        }
        Ok(CropBox { lo, hi: hi_c })
    }

    /// The whole grid.
    pub fn full(dims: [usize; 3]) -> CropBox {
        CropBox {
            lo: [0; 3],
            hi: dims.map(|n| n - 1),
        }
    }

    /// The box in world coordinates: node index × spacing.
    pub fn world(&self, grid: &Grid) -> (Vec3, Vec3) {
        let s = grid.spacing();
        let v = |i: [usize; 3]| Vec3::new(i[0] as f32, i[1] as f32, i[2] as f32) * s;
        (v(self.lo), v(self.hi))
    }
}

/// The half-space N·x ≤ D (world coordinates) that is kept.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipPlane {
    /// The unit normal N, pointing out of the kept side.
    pub normal: Vec3,
    /// The offset D along N (world units).
    pub d: f32,
}

impl ClipPlane {
    /// Normalises `normal` (and scales `d` with it, so the same half-space is kept); a zero
    /// or non-finite normal, or a non-finite `d`, is an error.
    pub fn new(normal: Vec3, d: f32) -> Result<ClipPlane, ClipError> {
        let len = normal.length();
        if !(len.is_finite() && len > 0.0) {
            return Err(ClipError::ZeroNormal(normal.x, normal.y, normal.z));
        }
        if !d.is_finite() {
            return Err(ClipError::BadOffset(d));
        }
        Ok(ClipPlane {
            normal: normal / len,
            d: d / len,
        })
    }

    /// Whether the world point `p` is kept.
    pub fn keeps(&self, p: Vec3) -> bool {
        self.normal.dot(p) <= self.d
    }
}

/// What is cut away: an optional crop box, an optional plane, and whether the plane's cut
/// face is capped.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Clip {
    /// The crop box (`None`: the whole volume).
    pub crop: Option<CropBox>,
    /// The clipping plane (`None`: none).
    pub plane: Option<ClipPlane>,
    /// Paint the plane's cut face with the TF's colour of s there, opaque where the TF is
    /// not transparent (a capped slice).
    pub cap: bool,
}

/// A ray's interval after clipping, and whether it enters through the clipping plane (where
/// a cap is drawn).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clipped {
    /// The first kept parameter.
    pub t_entry: f32,
    /// The last kept parameter.
    pub t_exit: f32,
    /// The ray enters the kept region through the plane (not a face of a box).
    pub through_plane: bool,
}

impl Clip {
    // ANCHOR: clip_interval
    /// Clips a ray's interval [t_entry, t_exit] inside the volume's box to the crop box (grown
    /// by `margin` world units on every side) and the kept half-space, analytically: the crop
    /// box is one more slab test, the plane cuts the line at t* = (D − N·o)/(N·d) and keeps
    /// the side where N·x ≤ D. `None` where nothing is left. Plane sampling passes the
    /// slicer's face margin, so a slice lying exactly on a crop face is kept, as the slicer
    /// keeps it.
    pub fn interval(
        &self,
        grid: &Grid,
        ray: &Ray,
        (t_entry, t_exit): (f32, f32),
        margin: f32,
    ) -> Option<Clipped> {
        let (mut t0, mut t1) = (t_entry, t_exit);
        if let Some(crop) = &self.crop {
            let (lo, hi) = crop.world(grid);
            let (lo, hi) = (lo - Vec3::splat(margin), hi + Vec3::splat(margin));
            (t0, t1) = slab_interval(ray, lo, hi, t0, t1)?;
        }
        let mut through_plane = false;
        if let Some(plane) = &self.plane {
            let n_dot_d = plane.normal.dot(ray.dir);
            let n_dot_o = plane.normal.dot(ray.origin);
            if n_dot_d == 0.0 {
                // Parallel: all kept or all cut.
                if n_dot_o > plane.d {
                    return None;
                }
            } else {
                let t_star = (plane.d - n_dot_o) / n_dot_d;
                if n_dot_d > 0.0 {
                    // Heading out of the kept side: keep up to t*.
                    t1 = t1.min(t_star);
                } else if t_star > t0 {
                    // Heading into the kept side: it starts at t*.
                    t0 = t_star;
                    through_plane = true;
                }
            }
        }
        (t0 <= t1).then_some(Clipped {
            t_entry: t0,
            t_exit: t1,
            through_plane,
        })
    }
    // ANCHOR_END: clip_interval
}

/// Parses `X0,X1,Y0,Y1,Z0,Z1` (what `--crop` takes).
pub fn parse_crop(text: &str, dims: [usize; 3]) -> Result<CropBox, String> {
    let v: Vec<usize> = text
        .split(',')
        .map(|w| w.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| {
            format!("--crop {text:?}: expected six whole numbers X0,X1,Y0,Y1,Z0,Z1")
        })?;
    let [x0, x1, y0, y1, z0, z1] = v[..] else {
        return Err(format!(
            "--crop {text:?}: expected six whole numbers X0,X1,Y0,Y1,Z0,Z1"
        ));
    };
    CropBox::new([x0, y0, z0], [x1, y1, z1], dims).map_err(|e| format!("--crop: {e}"))
}

/// Parses `NX,NY,NZ,D` (what `--clip-plane` takes).
pub fn parse_plane(text: &str) -> Result<ClipPlane, String> {
    let v: Vec<f32> = text
        .split(',')
        .map(|w| w.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("--clip-plane {text:?}: expected four numbers NX,NY,NZ,D"))?;
    let [nx, ny, nz, d] = v[..] else {
        return Err(format!(
            "--clip-plane {text:?}: expected four numbers NX,NY,NZ,D"
        ));
    };
    ClipPlane::new(Vec3::new(nx, ny, nz), d).map_err(|e| format!("--clip-plane: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(o: [f32; 3], d: [f32; 3]) -> Ray {
        Ray {
            origin: Vec3::from_array(o),
            dir: Vec3::from_array(d).normalize(),
        }
    }

    /// The plane keeps N·x ≤ D: a ray along +x through x = 0…10 with the plane x ≤ 4 keeps
    /// t ≤ 4; the plane −x ≤ −4 (x ≥ 4) keeps t ≥ 4 and enters through the plane.
    #[test]
    fn plane_cuts_the_interval() {
        let grid = Grid::new([11, 2, 2], Vec3::ONE).unwrap();
        let r = ray([0.0, 0.5, 0.5], [1.0, 0.0, 0.0]);
        let keep_low = Clip {
            plane: Some(ClipPlane::new(Vec3::X, 4.0).unwrap()),
            ..Clip::default()
        };
        let c = keep_low.interval(&grid, &r, (0.0, 10.0), 0.0).unwrap();
        assert_eq!((c.t_entry, c.t_exit, c.through_plane), (0.0, 4.0, false));
        let keep_high = Clip {
            plane: Some(ClipPlane::new(-2.0 * Vec3::X, -8.0).unwrap()),
            ..Clip::default()
        };
        let c = keep_high.interval(&grid, &r, (0.0, 10.0), 0.0).unwrap();
        assert_eq!((c.t_entry, c.t_exit, c.through_plane), (4.0, 10.0, true));
        // Parallel to the plane: all or nothing.
        let side = Clip {
            plane: Some(ClipPlane::new(Vec3::Y, 0.25).unwrap()),
            ..Clip::default()
        };
        assert!(side.interval(&grid, &r, (0.0, 10.0), 0.0).is_none());
    }

    /// The crop box is a slab test in world units (indices × spacing).
    #[test]
    fn crop_box_is_a_slab_test() {
        let grid = Grid::new([11, 5, 5], Vec3::new(0.5, 1.0, 1.0)).unwrap();
        let crop = CropBox::new([2, 0, 0], [6, 4, 4], grid.dims()).unwrap();
        let clip = Clip {
            crop: Some(crop),
            ..Clip::default()
        };
        let r = ray([-1.0, 2.0, 2.0], [1.0, 0.0, 0.0]);
        let c = clip.interval(&grid, &r, (1.0, 6.0), 0.0).unwrap();
        assert!((c.t_entry - 2.0).abs() < 1e-6 && (c.t_exit - 4.0).abs() < 1e-6);
    }

    /// Bad input is refused with a message naming it.
    #[test]
    fn bad_boxes_and_planes() {
        let dims = [10, 10, 10];
        assert!(matches!(
            CropBox::new([5, 0, 0], [4, 9, 9], dims),
            Err(ClipError::Inverted { axis: "x", .. })
        ));
        assert!(matches!(
            CropBox::new([0, 0, 12], [9, 9, 14], dims),
            Err(ClipError::Outside { axis: "z", .. })
        ));
        assert_eq!(
            CropBox::new([0; 3], [99; 3], dims).unwrap(),
            CropBox::full(dims)
        );
        assert!(ClipPlane::new(Vec3::ZERO, 1.0).is_err());
        assert!(ClipPlane::new(Vec3::X, f32::NAN).is_err());
        assert!(
            parse_crop("1,2,3", dims)
                .unwrap_err()
                .contains("six whole numbers")
        );
        assert!(parse_plane("0,0,0,1").unwrap_err().contains("no direction"));
    }
}
