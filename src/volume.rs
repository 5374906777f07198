//! The volume model: a node-centred scalar grid and its normalisation to s ∈ [0, 1]
//! (every lesson; book chapter "Conventions"; viewer panel "Volume").

use glam::Vec3;
use thiserror::Error;

/// The element type a volume was stored with, as read from its source.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum VoxelType {
    /// Signed 8-bit integer.
    I8,
    /// Unsigned 8-bit integer.
    U8,
    /// Signed 16-bit integer.
    I16,
    /// Unsigned 16-bit integer.
    U16,
    /// Signed 32-bit integer.
    I32,
    /// Unsigned 32-bit integer.
    U32,
    /// 32-bit IEEE float.
    F32,
    /// 64-bit IEEE float (kept as f32 in memory).
    F64,
}

impl VoxelType {
    /// Every type, in the order `--help` lists them.
    pub const ALL: [VoxelType; 8] = [
        VoxelType::I8,
        VoxelType::U8,
        VoxelType::I16,
        VoxelType::U16,
        VoxelType::I32,
        VoxelType::U32,
        VoxelType::F32,
        VoxelType::F64,
    ];

    /// Whether the type holds whole numbers: its stored values are one unit apart.
    pub fn is_integer(self) -> bool {
        !matches!(self, VoxelType::F32 | VoxelType::F64)
    }

    /// Bytes one element occupies in a file.
    pub fn size(self) -> usize {
        match self {
            VoxelType::I8 | VoxelType::U8 => 1,
            VoxelType::I16 | VoxelType::U16 => 2,
            VoxelType::I32 | VoxelType::U32 | VoxelType::F32 => 4,
            VoxelType::F64 => 8,
        }
    }

    /// The name used by the CLI (`--type`) and by `dvrlab info`.
    pub fn name(self) -> &'static str {
        match self {
            VoxelType::I8 => "int8",
            VoxelType::U8 => "uint8",
            VoxelType::I16 => "int16",
            VoxelType::U16 => "uint16",
            VoxelType::I32 => "int32",
            VoxelType::U32 => "uint32",
            VoxelType::F32 => "float32",
            VoxelType::F64 => "float64",
        }
    }

    /// Parses a CLI name (`uint8`, `float32`, …; the short forms `u8`, `f32`, … too).
    pub fn from_name(name: &str) -> Option<VoxelType> {
        let t = match name.to_ascii_lowercase().as_str() {
            "int8" | "i8" => VoxelType::I8,
            "uint8" | "u8" => VoxelType::U8,
            "int16" | "i16" => VoxelType::I16,
            "uint16" | "u16" => VoxelType::U16,
            "int32" | "i32" => VoxelType::I32,
            "uint32" | "u32" => VoxelType::U32,
            "float32" | "f32" | "float" => VoxelType::F32,
            "float64" | "f64" | "double" => VoxelType::F64,
            _ => return None,
        };
        Some(t)
    }
}

/// A node-centred grid: voxel (i,j,k) sits at the world point (i·sx, j·sy, k·sz).
///
/// Storage index is `i + nx·(j + ny·k)`. The volume's box is
/// [0, (nx−1)sx]×[0, (ny−1)sy]×[0, (nz−1)sz]. Construct with [`Grid::new`], which rejects zero
/// dims, overflowing voxel counts and non-positive or non-finite spacing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    dims: [usize; 3],
    spacing: Vec3,
}

impl Grid {
    /// A grid of `dims` nodes with `spacing` between neighbours; `None` for a zero dim, a
    /// voxel count that overflows `usize`, or a spacing that is not finite and positive.
    pub fn new(dims: [usize; 3], spacing: Vec3) -> Option<Grid> {
        let spacing_ok = spacing.is_finite() && spacing.min_element() > 0.0;
        let count = dims.iter().try_fold(1usize, |acc, &n| acc.checked_mul(n));
        (dims.iter().all(|&n| n > 0) && spacing_ok && count.is_some())
            .then_some(Grid { dims, spacing })
    }

    /// Nodes along x, y and z.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Distance between neighbouring nodes along x, y and z (world units).
    pub fn spacing(&self) -> Vec3 {
        self.spacing
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    /// Always false: a grid has at least one node.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Storage index of node (i,j,k); the caller keeps each index below its dim.
    #[inline]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }

    /// The far corner of the volume's box, ((nx−1)sx, (ny−1)sy, (nz−1)sz); the near corner is 0.
    pub fn box_max(&self) -> Vec3 {
        let n = Vec3::new(
            self.dims[0] as f32,
            self.dims[1] as f32,
            self.dims[2] as f32,
        );
        (n - Vec3::ONE) * self.spacing
    }

    /// The reference length Δ₀ = the smallest voxel spacing: a transfer function's alpha is
    /// the opacity of one segment of this length. Only axes with two or more nodes count
    /// (the spacing of a one-node axis spans nothing); with none, the smallest of all.
    pub fn delta0(&self) -> f32 {
        (0..3)
            .filter(|&a| self.dims[a] > 1)
            .map(|a| self.spacing[a])
            .reduce(f32::min)
            .unwrap_or_else(|| self.spacing.min_element())
    }

    /// Voxel-index coordinates of a world point (world / spacing; no bounds applied).
    #[inline]
    pub fn voxel_from_world(&self, p_world: Vec3) -> Vec3 {
        p_world / self.spacing
    }
}

/// Why a volume could not be built from its parts.
#[derive(Debug, Error, PartialEq)]
pub enum VolumeError {
    /// A zero dim, an overflowing voxel count, or a bad spacing.
    #[error(
        "invalid grid: dims {dims:?}, spacing {spacing:?} (dims must be ≥ 1, spacing finite and > 0)"
    )]
    BadGrid {
        /// The dims given.
        dims: [usize; 3],
        /// The spacing given.
        spacing: [f32; 3],
    },
    /// The value count does not match the dims.
    #[error("{values} values do not fill a {dims:?} grid ({expected} voxels)")]
    Length {
        /// The dims given.
        dims: [usize; 3],
        /// Voxels the dims need.
        expected: usize,
        /// Values supplied.
        values: usize,
    },
    /// A `--range LO,HI` that is not finite with LO < HI.
    #[error("range {lo},{hi} must be finite with LO < HI")]
    BadRange {
        /// Low end, data units.
        lo: f64,
        /// High end, data units.
        hi: f64,
    },
}

/// Summary statistics of a volume's values in data units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stats {
    /// Smallest finite value (0 if none is finite).
    pub min: f64,
    /// Largest finite value (0 if none is finite).
    pub max: f64,
    /// Count of NaN and infinite voxels.
    pub non_finite: usize,
}

/// A scalar volume in data units, as loaded: a [`Grid`], its values and the stored type.
#[derive(Clone, Debug)]
pub struct Volume {
    grid: Grid,
    values: Vec<f32>,
    voxel_type: VoxelType,
}

impl Volume {
    /// Builds a volume; errors if the grid is invalid or `values` does not fill it.
    pub fn new(
        dims: [usize; 3],
        spacing: Vec3,
        values: Vec<f32>,
        voxel_type: VoxelType,
    ) -> Result<Volume, VolumeError> {
        let grid = Grid::new(dims, spacing).ok_or(VolumeError::BadGrid {
            dims,
            spacing: spacing.to_array(),
        })?;
        if values.len() != grid.len() {
            return Err(VolumeError::Length {
                dims,
                expected: grid.len(),
                values: values.len(),
            });
        }
        Ok(Volume {
            grid,
            values,
            voxel_type,
        })
    }

    /// The grid the values sit on.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Values in data units, in storage order.
    pub fn values(&self) -> &[f32] {
        &self.values
    }

    /// The element type of the source.
    pub fn voxel_type(&self) -> VoxelType {
        self.voxel_type
    }

    /// Finite min and max and the count of non-finite voxels.
    pub fn stats(&self) -> Stats {
        let mut min = f64::INFINITY;
        let mut max = f64::NEG_INFINITY;
        let mut non_finite = 0;
        for &v in &self.values {
            if v.is_finite() {
                min = min.min(v as f64);
                max = max.max(v as f64);
            } else {
                non_finite += 1;
            }
        }
        if min > max {
            (min, max) = (0.0, 0.0);
        }
        Stats {
            min,
            max,
            non_finite,
        }
    }

    /// Counts of finite values in `bins` equal bins over [lo, hi]; values outside are ignored.
    /// Returns an empty vector for `bins == 0`.
    pub fn histogram(&self, lo: f64, hi: f64, bins: usize) -> Vec<usize> {
        let mut counts = vec![0usize; bins];
        if bins == 0 {
            return counts;
        }
        let width = (hi - lo).max(f64::MIN_POSITIVE);
        for &v in &self.values {
            let v = v as f64;
            if v.is_finite() && v >= lo && v <= hi {
                let b = (((v - lo) / width) * bins as f64) as usize;
                counts[b.min(bins - 1)] += 1;
            }
        }
        counts
    }

    /// Normalises to s ∈ [0, 1] over `range` (data units) or, if `None`, the data's own finite
    /// min and max. Values outside the range clamp; a constant volume maps to s = 0; NaN and
    /// infinite voxels become NaN, which classification treats as empty.
    pub fn normalized(&self, range: Option<(f64, f64)>) -> Result<ScalarField, VolumeError> {
        let stats = self.stats();
        let (lo, hi) = match range {
            Some((lo, hi)) if !(lo.is_finite() && hi.is_finite() && lo < hi) => {
                return Err(VolumeError::BadRange { lo, hi });
            }
            Some(r) => r,
            None => (stats.min, stats.max),
        };
        let width = hi - lo;
        let s = self
            .values
            .iter()
            .map(|&v| {
                if !v.is_finite() {
                    f32::NAN
                } else if width > 0.0 {
                    ((v as f64 - lo) / width).clamp(0.0, 1.0) as f32
                } else {
                    0.0
                }
            })
            .collect();
        Ok(ScalarField {
            grid: self.grid,
            s,
            range: (lo, hi),
            non_finite: stats.non_finite,
            step: (self.voxel_type.is_integer() && width > 0.0).then(|| (1.0 / width) as f32),
        })
    }
}

/// Normalised scalars s ∈ [0, 1] (NaN marks an empty voxel) on a [`Grid`]: what the stages
/// reconstruct, classify and composite.
#[derive(Clone, Debug)]
pub struct ScalarField {
    grid: Grid,
    s: Vec<f32>,
    range: (f64, f64),
    non_finite: usize,
    step: Option<f32>,
}

impl ScalarField {
    /// A field from s values already in [0, 1] (values outside clamp; NaN stays empty). `None`
    /// if the grid is invalid or the count is wrong. The range is recorded as (0, 1); the
    /// values have no stored step (as float data).
    pub fn from_s(dims: [usize; 3], spacing: Vec3, s: Vec<f32>) -> Option<ScalarField> {
        let grid = Grid::new(dims, spacing)?;
        if s.len() != grid.len() {
            return None;
        }
        let non_finite = s.iter().filter(|v| !v.is_finite()).count();
        let s = s.into_iter().map(|v| {
            if v.is_finite() {
                v.clamp(0.0, 1.0)
            } else {
                f32::NAN
            }
        });
        Some(ScalarField {
            grid,
            s: s.collect(),
            range: (0.0, 1.0),
            non_finite,
            step: None,
        })
    }

    /// A field sampled from `f(i, j, k)` at every node, called in storage order (values clamp
    /// to [0, 1]).
    pub fn from_fn(
        dims: [usize; 3],
        spacing: Vec3,
        mut f: impl FnMut(usize, usize, usize) -> f32,
    ) -> Option<ScalarField> {
        let grid = Grid::new(dims, spacing)?;
        let mut s = Vec::with_capacity(grid.len());
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    s.push(f(i, j, k));
                }
            }
        }
        ScalarField::from_s(dims, spacing, s)
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// All s values in storage order.
    pub fn values(&self) -> &[f32] {
        &self.s
    }

    /// s at node (i,j,k); indices must be in range.
    #[inline]
    pub fn at(&self, i: usize, j: usize, k: usize) -> f32 {
        self.s[self.grid.index(i, j, k)]
    }

    /// The field as a texture of `bits` bits stores it (lesson 8): every s rounded to the
    /// nearest of 2^bits equally spaced levels, round(s·(2^bits − 1))/(2^bits − 1); NaN stays
    /// empty. Its [`step`](ScalarField::step) is the coarser of the levels' and the field's.
    /// `None` unless 1 ≤ bits ≤ 24 (f32 holds 24 bits exactly).
    pub fn quantized(&self, bits: u32) -> Option<ScalarField> {
        if !(1..=24).contains(&bits) {
            return None;
        }
        let levels = ((1u32 << bits) - 1) as f32;
        let s = self
            .s
            .iter()
            .map(|&v| (v * levels).round() / levels)
            .collect();
        let step = (1.0 / levels).max(self.step.unwrap_or(0.0));
        Some(ScalarField {
            s,
            step: Some(step),
            ..self.clone()
        })
    }

    /// The step between stored values in s: 1/(hi − lo) for integer data normalised over
    /// (lo, hi) (one data unit), 1/(2^bits − 1) once quantized; `None` for float and
    /// synthetic fields, whose values are as fine as f32 itself.
    pub fn step(&self) -> Option<f32> {
        self.step
    }

    /// The data-unit range that maps to s ∈ [0, 1].
    pub fn range(&self) -> (f64, f64) {
        self.range
    }

    /// Count of NaN and infinite voxels, rendered as empty.
    pub fn non_finite(&self) -> usize {
        self.non_finite
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_rejects_bad_input() {
        assert!(Grid::new([0, 1, 1], Vec3::ONE).is_none());
        assert!(Grid::new([1, 1, 1], Vec3::new(1.0, 0.0, 1.0)).is_none());
        assert!(Grid::new([1, 1, 1], Vec3::new(1.0, f32::NAN, 1.0)).is_none());
        assert!(Grid::new([usize::MAX, 2, 1], Vec3::ONE).is_none());
        let g = Grid::new([3, 4, 5], Vec3::new(1.0, 2.0, 0.5)).unwrap();
        assert_eq!(g.box_max(), Vec3::new(2.0, 6.0, 2.0));
        assert_eq!(g.delta0(), 0.5);
        assert_eq!(g.index(1, 2, 3), 1 + 3 * (2 + 4 * 3));
    }

    #[test]
    fn normalisation_policy() {
        let v = Volume::new(
            [4, 1, 1],
            Vec3::ONE,
            vec![2.0, f32::NAN, 4.0, f32::INFINITY],
            VoxelType::F32,
        )
        .unwrap();
        let f = v.normalized(None).unwrap();
        assert_eq!(f.range(), (2.0, 4.0));
        assert_eq!(f.values()[0], 0.0);
        assert!(f.values()[1].is_nan());
        assert_eq!(f.values()[2], 1.0);
        assert!(f.values()[3].is_nan());
        assert_eq!(f.non_finite(), 2);
        // A user range clamps values outside it.
        let f = v.normalized(Some((3.0, 3.5))).unwrap();
        assert_eq!(f.values()[0], 0.0);
        assert_eq!(f.values()[2], 1.0);
        assert!(v.normalized(Some((1.0, 1.0))).is_err());
        // A constant volume maps to s = 0.
        let c = Volume::new([2, 1, 1], Vec3::ONE, vec![7.0, 7.0], VoxelType::F32).unwrap();
        assert_eq!(c.normalized(None).unwrap().values(), &[0.0, 0.0]);
    }

    #[test]
    fn type_names_round_trip() {
        for t in VoxelType::ALL {
            assert_eq!(VoxelType::from_name(t.name()), Some(t));
        }
        assert_eq!(VoxelType::from_name("f32"), Some(VoxelType::F32));
        assert_eq!(VoxelType::from_name("u16"), Some(VoxelType::U16));
        assert_eq!(VoxelType::from_name("complex"), None);
    }
}
