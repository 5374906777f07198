//! Headerless raw files: the dims, type, byte order and spacing come from the command line.

use super::{
    Endian, LoadError, SourceInfo, check_dims, decode_samples, file_len, read_exact_bytes,
};
use crate::volume::{Volume, VoxelType};
use glam::Vec3;
use std::fs::File;
use std::io::{BufReader, Seek, SeekFrom};
use std::path::Path;

/// The layout of a headerless raw file (`--dims`, `--type`, `--endian`, `--spacing`,
/// `--header-bytes`).
#[derive(Clone, Debug, PartialEq)]
pub struct RawLayout {
    /// Nodes along x, y, z (x fastest in the file).
    pub dims: [usize; 3],
    /// Element type.
    pub voxel_type: VoxelType,
    /// Byte order.
    pub endian: Endian,
    /// Voxel spacing.
    pub spacing: Vec3,
    /// Bytes to skip before the data.
    pub header_bytes: u64,
}

/// Loads a raw file whose size must be exactly `header_bytes` + voxels × type size.
pub(super) fn load(
    path: &Path,
    layout: &RawLayout,
    max_voxels: u64,
) -> Result<(Volume, SourceInfo), LoadError> {
    let voxels = check_dims(path, layout.dims, max_voxels)?;
    let expected = voxels * layout.voxel_type.size() as u64;
    let found = file_len(path)?.saturating_sub(layout.header_bytes);
    if found < expected {
        return Err(LoadError::Truncated {
            path: path.to_path_buf(),
            expected,
            found,
        });
    }
    if found > expected {
        return Err(LoadError::SizeMismatch {
            path: path.to_path_buf(),
            dims: layout.dims,
            type_name: layout.voxel_type.name(),
            expected,
            found,
        });
    }
    let io = |source| LoadError::Io {
        path: path.to_path_buf(),
        error: source,
    };
    let mut file = BufReader::new(File::open(path).map_err(io)?);
    file.seek(SeekFrom::Start(layout.header_bytes))
        .map_err(io)?;
    let bytes = read_exact_bytes(path, &mut file, expected, false)?;
    let values = decode_samples(&bytes, layout.voxel_type, layout.endian);
    let volume = Volume::new(layout.dims, layout.spacing, values, layout.voxel_type).map_err(
        |source| LoadError::Volume {
            path: path.to_path_buf(),
            error: source,
        },
    )?;
    let endian = if layout.endian == Endian::Big {
        "big-endian"
    } else {
        "little-endian"
    };
    Ok((
        volume,
        SourceInfo {
            format: format!("raw, {endian}"),
            notes: vec![],
        },
    ))
}
