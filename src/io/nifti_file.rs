//! NIfTI-1 files (`.nii`, `.nii.gz`): the header is parsed by the `nifti` crate; the data is
//! read here after the dims are checked against the voxel budget and the file's size.

use super::{
    Endian, GZIP_MAX_RATIO, LoadError, SourceInfo, check_dims, decode_samples, ensure_consumed,
    file_len, is_gzip, read_exact_bytes,
};
use crate::volume::{Volume, VoxelType};
use glam::Vec3;
use nifti::{NiftiHeader, NiftiType};
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

/// Size of a NIfTI-1 header.
const HEADER_LEN: u64 = 348;
/// The largest gap between header and data accepted (extensions), 16 MiB.
const MAX_EXTENSIONS: u64 = 1 << 24;

fn voxel_type(t: NiftiType) -> Option<VoxelType> {
    Some(match t {
        NiftiType::Uint8 => VoxelType::U8,
        NiftiType::Int8 => VoxelType::I8,
        NiftiType::Int16 => VoxelType::I16,
        NiftiType::Uint16 => VoxelType::U16,
        NiftiType::Int32 => VoxelType::I32,
        NiftiType::Uint32 => VoxelType::U32,
        NiftiType::Float32 => VoxelType::F32,
        NiftiType::Float64 => VoxelType::F64,
        _ => return None,
    })
}

/// Loads a NIfTI-1 volume; dims beyond the third must be 1.
///
/// Long because it checks the header field by field before anything is allocated.
pub(super) fn load(path: &Path, max_voxels: u64) -> Result<(Volume, SourceInfo), LoadError> {
    let io = |source| LoadError::Io {
        path: path.to_path_buf(),
        error: source,
    };
    let header_err = |message: String| LoadError::Header {
        path: path.to_path_buf(),
        message,
    };
    let gzip = is_gzip(path)?;
    let file_size = file_len(path)?;
    let open = || -> Result<Box<dyn Read>, LoadError> {
        let file = BufReader::new(File::open(path).map_err(io)?);
        Ok(if gzip {
            Box::new(flate2::bufread::MultiGzDecoder::new(file))
        } else {
            Box::new(file)
        })
    };

    // Header: parsed by the nifti crate (byte order detected from sizeof_hdr).
    let mut reader = open()?;
    let header = NiftiHeader::from_reader(&mut reader).map_err(|e| match e {
        nifti::NiftiError::Io(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
            header_err(format!(
                "the file ends inside the {HEADER_LEN}-byte NIfTI header"
            ))
        }
        e => header_err(format!("not a readable NIfTI-1 header: {e}")),
    })?;
    let dim = header.dim;
    let rank = dim[0] as usize;
    if !(1..=7).contains(&rank) {
        return Err(header_err(format!(
            "dim[0] = {} is not a rank in 1..7",
            dim[0]
        )));
    }
    // dim[] is signed in the format: a value above i16::MAX is a negative dim.
    if let Some(d) = dim[1..=rank].iter().find(|&&d| d as i16 <= 0) {
        return Err(header_err(format!(
            "dim {} is not a positive size (dims {:?})",
            *d as i16,
            dim[1..=rank].iter().map(|&d| d as i16).collect::<Vec<_>>()
        )));
    }
    let mut dims = [1usize; 3];
    for (a, d) in dims.iter_mut().enumerate().take(rank.min(3)) {
        *d = dim[a + 1] as usize;
    }
    if dim[4..=rank.max(3)].iter().any(|&d| d > 1) {
        return Err(header_err(format!(
            "a {rank}-D image with dims {:?}: only 3-D volumes are supported",
            &dim[1..=rank]
        )));
    }
    let datatype = header
        .data_type()
        .ok()
        .and_then(voxel_type)
        .ok_or_else(|| {
            header_err(format!(
                "unsupported NIfTI datatype code {}",
                header.datatype
            ))
        })?;
    let voxels = check_dims(path, dims, max_voxels)?;
    let bytes_needed = voxels * datatype.size() as u64;
    let pix = header.pixdim;
    // pixdim[1..=3] is the spacing; an unusable one falls back to 1 on its axis alone.
    let mut spacing = Vec3::ONE;
    let mut bad_pixdim = Vec::new();
    for a in 0..3 {
        let p = pix[a + 1].abs();
        if p.is_finite() && p > 0.0 {
            spacing[a] = p;
        } else {
            bad_pixdim.push(format!(
                "pixdim[{}] = {} is not a spacing: 1 used",
                a + 1,
                pix[a + 1]
            ));
        }
    }

    // Data: after vox_offset (extensions skipped), exactly bytes_needed bytes.
    let vox_offset = header.vox_offset;
    if !(vox_offset.is_finite() && vox_offset >= 0.0) {
        return Err(header_err(format!(
            "vox_offset {vox_offset} is not a byte offset"
        )));
    }
    // A single-file .nii has its data at 352 or later (the header plus 4 extension bytes).
    if (vox_offset as u64) < HEADER_LEN + 4 {
        return Err(header_err(format!(
            "vox_offset {vox_offset} lies inside the header (a .nii file needs ≥ 352)"
        )));
    }
    let skip = (vox_offset as u64).saturating_sub(HEADER_LEN);
    if skip > MAX_EXTENSIONS {
        return Err(header_err(format!(
            "vox_offset {vox_offset} leaves {skip} bytes of extensions"
        )));
    }
    if gzip {
        if bytes_needed > file_size.saturating_mul(GZIP_MAX_RATIO) {
            return Err(header_err(format!(
                "the header's dims need {bytes_needed} bytes, more than a gzip stream of \
                 {file_size} bytes can hold"
            )));
        }
    } else {
        let found = file_size.saturating_sub(HEADER_LEN + skip);
        if found < bytes_needed {
            return Err(LoadError::Truncated {
                path: path.to_path_buf(),
                expected: bytes_needed,
                found,
            });
        }
        if found > bytes_needed {
            return Err(LoadError::SizeMismatch {
                path: path.to_path_buf(),
                dims,
                type_name: datatype.name(),
                expected: bytes_needed,
                found,
            });
        }
    }
    let skipped =
        std::io::copy(&mut (&mut reader).take(skip), &mut std::io::sink()).map_err(io)?;
    if skipped < skip {
        return Err(LoadError::Truncated {
            path: path.to_path_buf(),
            expected: bytes_needed,
            found: 0,
        });
    }
    let bytes = read_exact_bytes(path, &mut reader, bytes_needed, gzip)?;
    if gzip {
        ensure_consumed(path, &mut reader, dims, datatype, bytes_needed)?;
    }
    let endian = if header.endianness == nifti::Endianness::Big {
        Endian::Big
    } else {
        Endian::Little
    };
    let mut values = decode_samples(&bytes, datatype, endian);
    // Scaling: value = scl_slope·stored + scl_inter when scl_slope ≠ 0.
    let (slope, inter) = (header.scl_slope, header.scl_inter);
    if slope != 0.0 && slope.is_finite() && inter.is_finite() && (slope != 1.0 || inter != 0.0)
    {
        values.iter_mut().for_each(|v| *v = slope * *v + inter);
    }
    let volume =
        Volume::new(dims, spacing, values, datatype).map_err(|source| LoadError::Volume {
            path: path.to_path_buf(),
            error: source,
        })?;
    let mut notes = vec![
        format!(
            "sform_code {}, qform_code {}: orientation reported, not applied (index space is world space up to spacing)",
            header.sform_code, header.qform_code
        ),
        format!("scl_slope {slope}, scl_inter {inter}"),
    ];
    notes.extend(bad_pixdim);
    let e = if endian == Endian::Big {
        "big-endian"
    } else {
        "little-endian"
    };
    let format = format!(
        "NIfTI-1, {}, {e}",
        if gzip { "gzip" } else { "uncompressed" }
    );
    Ok((volume, SourceInfo { format, notes }))
}
