//! Loading volumes: the `--volume` spec, NRRD, NIfTI-1 and headerless raw files, with a voxel
//! budget checked before any allocation (every lesson; book appendix "Data sets"; viewer menu
//! File → Open).

mod nifti_file;
mod nrrd;
mod raw;

pub use raw::RawLayout;

use crate::synthetic;
use crate::volume::{Volume, VolumeError, VoxelType};
use std::io::Read;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Default voxel budget: 2³⁰ voxels (4 GiB as f32). `--max-voxels` overrides it.
pub const DEFAULT_MAX_VOXELS: u64 = 1 << 30;

/// Byte order of multi-byte samples in a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Endian {
    /// Least significant byte first.
    Little,
    /// Most significant byte first.
    Big,
}

impl Endian {
    /// Parses `little` or `big`.
    pub fn from_name(name: &str) -> Option<Endian> {
        match name {
            "little" => Some(Endian::Little),
            "big" => Some(Endian::Big),
            _ => None,
        }
    }
}

/// Why a volume could not be loaded. Every variant names the file.
#[derive(Debug, Error)]
pub enum LoadError {
    /// The OS could not open or read the file.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        error: std::io::Error,
    },
    /// A header that cannot be parsed or breaks its format's rules.
    #[error("{path}: {message}")]
    Header {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the header line where known.
        message: String,
    },
    /// The file holds fewer bytes than its header or flags say.
    #[error(
        "{path}: truncated: the header needs {expected} bytes of data but the file has {found}"
    )]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Bytes the dims and type need.
        expected: u64,
        /// Bytes present.
        found: u64,
    },
    /// The dims and type do not match the data's size.
    #[error(
        "{path}: dims {dims:?} of {type_name} need {expected} bytes but the data has {found}"
    )]
    SizeMismatch {
        /// The file.
        path: PathBuf,
        /// The dims.
        dims: [usize; 3],
        /// The type's name.
        type_name: &'static str,
        /// Bytes the dims and type need.
        expected: u64,
        /// Bytes present.
        found: u64,
    },
    /// A compressed stream ended before the data did.
    #[error("{path}: the gzip stream ends early: {found} of {expected} data bytes")]
    GzipEnded {
        /// The file.
        path: PathBuf,
        /// Bytes the header needs.
        expected: u64,
        /// Bytes the stream gave.
        found: u64,
    },
    /// More voxels than the budget allows.
    #[error(
        "{path}: {voxels} voxels exceed the voxel budget of {budget} (raise it with --max-voxels)"
    )]
    Budget {
        /// The file or spec.
        path: PathBuf,
        /// Voxels the header claims.
        voxels: u64,
        /// The budget.
        budget: u64,
    },
    /// A `--volume` spec that is not a known form.
    #[error("{0}")]
    Spec(String),
    /// A `data:NAME` file that is in no data folder; it says where it looked.
    #[error("{0}")]
    Missing(crate::data::Missing),
    /// The loaded parts do not form a volume.
    #[error("{path}: {error}")]
    Volume {
        /// The file.
        path: PathBuf,
        /// Why.
        error: VolumeError,
    },
}

impl LoadError {
    /// The same error about the detached data file of the NRRD header `header`: its path
    /// becomes "DATA (the data file of HEADER)", so the message names both files.
    pub fn in_data_file_of(self, header: &Path) -> LoadError {
        let relabel = |data: PathBuf| {
            PathBuf::from(format!(
                "{} (the data file of {})",
                data.display(),
                header.display()
            ))
        };
        match self {
            LoadError::Io { path, error } => LoadError::Io {
                path: relabel(path),
                error,
            },
            LoadError::Header { path, message } => LoadError::Header {
                path: relabel(path),
                message,
            },
            LoadError::Truncated {
                path,
                expected,
                found,
            } => LoadError::Truncated {
                path: relabel(path),
                expected,
                found,
            },
            LoadError::SizeMismatch {
                path,
                dims,
                type_name,
                expected,
                found,
            } => LoadError::SizeMismatch {
                path: relabel(path),
                dims,
                type_name,
                expected,
                found,
            },
            LoadError::GzipEnded {
                path,
                expected,
                found,
            } => LoadError::GzipEnded {
                path: relabel(path),
                expected,
                found,
            },
            LoadError::Budget {
                path,
                voxels,
                budget,
            } => LoadError::Budget {
                path: relabel(path),
                voxels,
                budget,
            },
            LoadError::Volume { path, error } => LoadError::Volume {
                path: relabel(path),
                error,
            },
            LoadError::Spec(message) => LoadError::Spec(message),
            LoadError::Missing(missing) => LoadError::Missing(missing),
        }
    }
}

/// What `--volume` names.
#[derive(Clone, Debug, PartialEq)]
pub enum VolumeSpec {
    /// `sphere:N`: distance from the centre of [−1, 1]³ on N³ nodes.
    Sphere(usize),
    /// `marschner-lobb:N` (N = 41 when omitted): the Marschner–Lobb signal on N³ nodes.
    MarschnerLobb(usize),
    /// `hdr:N`: the Marschner–Lobb signal on a logarithmic scale over four decades
    /// ([`synthetic::hdr_volume`]), on N³ nodes.
    Hdr(usize),
    /// A `.nrrd`/`.nhdr`, `.nii`/`.nii.gz`, or a headerless raw file (with [`RawLayout`]).
    File(PathBuf),
    /// `data:NAME`: the file NAME of the data folder ([`crate::data`]), or the compiled-in
    /// copy where NAME is [`crate::data::HEAD`].
    Data(String),
}

impl VolumeSpec {
    /// Parses `sphere:N`, `marschner-lobb[:N]`, `hdr:N`, `data:NAME` (a plain file name) or
    /// a path.
    pub fn parse(spec: &str) -> Result<VolumeSpec, LoadError> {
        let size = |text: &str| -> Result<usize, LoadError> {
            match text.parse::<usize>() {
                Ok(n) if n >= 2 => Ok(n),
                _ => Err(LoadError::Spec(format!(
                    "volume spec {spec:?}: N must be a whole number ≥ 2"
                ))),
            }
        };
        if let Some(n) = spec.strip_prefix("sphere:") {
            return Ok(VolumeSpec::Sphere(size(n)?));
        }
        if spec == "marschner-lobb" {
            return Ok(VolumeSpec::MarschnerLobb(synthetic::ML_DEFAULT_N));
        }
        if let Some(n) = spec.strip_prefix("marschner-lobb:") {
            return Ok(VolumeSpec::MarschnerLobb(size(n)?));
        }
        if let Some(n) = spec.strip_prefix("hdr:") {
            return Ok(VolumeSpec::Hdr(size(n)?));
        }
        if let Some(name) = spec.strip_prefix(crate::data::PREFIX) {
            if name.is_empty() || name.contains(['/', '\\']) || name == "." || name == ".." {
                return Err(LoadError::Spec(format!(
                    "volume spec {spec:?}: data:NAME takes a file name of the data folder, \
                     such as data:engine.nrrd"
                )));
            }
            return Ok(VolumeSpec::Data(name.to_string()));
        }
        if spec.is_empty() {
            return Err(LoadError::Spec("empty volume spec".into()));
        }
        Ok(VolumeSpec::File(PathBuf::from(spec)))
    }
}

/// Options that shape loading.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadOptions {
    /// Largest voxel count accepted; checked before any allocation.
    pub max_voxels: u64,
    /// The layout of a headerless raw file; required for files that are not NRRD or NIfTI.
    pub raw: Option<RawLayout>,
}

impl Default for LoadOptions {
    fn default() -> LoadOptions {
        LoadOptions {
            max_voxels: DEFAULT_MAX_VOXELS,
            raw: None,
        }
    }
}

/// Facts about the file a volume came from, for `dvrlab info`.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SourceInfo {
    /// Format and encoding, e.g. "NRRD, gzip, little-endian".
    pub format: String,
    /// Header facts reported but not applied (NIfTI's sform/qform, NRRD's space).
    pub notes: Vec<String>,
}

/// Loads what `spec` names, checking the voxel budget before allocating.
pub fn load(
    spec: &VolumeSpec,
    options: &LoadOptions,
) -> Result<(Volume, SourceInfo), LoadError> {
    match spec {
        VolumeSpec::Sphere(n) | VolumeSpec::MarschnerLobb(n) | VolumeSpec::Hdr(n) => {
            let voxels = (*n as u64).saturating_pow(3);
            check_budget(Path::new("synthetic volume"), voxels, options.max_voxels)?;
            let (volume, name) = match spec {
                VolumeSpec::Sphere(_) => (synthetic::sphere_volume(*n), "sphere"),
                VolumeSpec::Hdr(_) => (synthetic::hdr_volume(*n), "high-dynamic-range"),
                _ => (synthetic::marschner_lobb_volume(*n), "Marschner–Lobb"),
            };
            Ok((
                volume,
                SourceInfo {
                    format: format!("built-in {name} {n}³"),
                    notes: vec![],
                },
            ))
        }
        VolumeSpec::File(path) => load_file(path, options),
        VolumeSpec::Data(name) => match crate::data::embedded(name) {
            Some(bytes) => {
                let label = PathBuf::from(format!("{}{name}", crate::data::PREFIX));
                let (volume, mut info) = nrrd::load_bytes(&label, bytes, options.max_voxels)?;
                info.format += ", compiled in";
                Ok((volume, info))
            }
            None => {
                let path = crate::data::find(name).map_err(LoadError::Missing)?;
                load_file(&path, options)
            }
        },
    }
}

/// Loads the file at `path` by its name's extension, or as raw with `options.raw`.
fn load_file(path: &Path, options: &LoadOptions) -> Result<(Volume, SourceInfo), LoadError> {
    if let Some(layout) = &options.raw {
        return raw::load(path, layout, options.max_voxels);
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    if name.ends_with(".nrrd") || name.ends_with(".nhdr") {
        nrrd::load(path, options.max_voxels)
    } else if name.ends_with(".nii") || name.ends_with(".nii.gz") {
        nifti_file::load(path, options.max_voxels)
    } else {
        Err(LoadError::Spec(format!(
            "{}: not a .nrrd, .nhdr, .nii or .nii.gz file; for a headerless raw file give \
             --dims X,Y,Z --type T (and --endian, --spacing)",
            path.display()
        )))
    }
}

/// The product of `dims` as a voxel count, refused if it overflows or exceeds `max_voxels`.
pub(crate) fn check_dims(
    path: &Path,
    dims: [usize; 3],
    max_voxels: u64,
) -> Result<u64, LoadError> {
    if dims.contains(&0) {
        return Err(LoadError::Header {
            path: path.to_path_buf(),
            message: format!("dims {dims:?} include a zero"),
        });
    }
    let voxels = dims
        .iter()
        .try_fold(1u64, |acc, &n| acc.checked_mul(n as u64))
        .unwrap_or(u64::MAX);
    check_budget(path, voxels, max_voxels)?;
    Ok(voxels)
}

fn check_budget(path: &Path, voxels: u64, budget: u64) -> Result<(), LoadError> {
    if voxels > budget {
        return Err(LoadError::Budget {
            path: path.to_path_buf(),
            voxels,
            budget,
        });
    }
    Ok(())
}

/// The size of a file, as an error naming it if it cannot be read.
pub(crate) fn file_len(path: &Path) -> Result<u64, LoadError> {
    std::fs::metadata(path)
        .map(|m| m.len())
        .map_err(|source| LoadError::Io {
            path: path.to_path_buf(),
            error: source,
        })
}

/// Reads exactly `len` bytes (already checked against the budget) from `reader`; a short
/// stream is [`LoadError::GzipEnded`] when `gzip`, else [`LoadError::Truncated`].
pub(crate) fn read_exact_bytes(
    path: &Path,
    reader: &mut impl Read,
    len: u64,
    gzip: bool,
) -> Result<Vec<u8>, LoadError> {
    let mut bytes = Vec::new();
    bytes
        .try_reserve_exact(len as usize)
        .map_err(|_| LoadError::Io {
            path: path.to_path_buf(),
            error: std::io::Error::new(
                std::io::ErrorKind::OutOfMemory,
                format!("cannot allocate {len} bytes for the data"),
            ),
        })?;
    let read = reader.take(len).read_to_end(&mut bytes);
    match read {
        Ok(n) if n as u64 == len => Ok(bytes),
        Ok(n) if gzip => Err(LoadError::GzipEnded {
            path: path.to_path_buf(),
            expected: len,
            found: n as u64,
        }),
        Ok(n) => Err(LoadError::Truncated {
            path: path.to_path_buf(),
            expected: len,
            found: n as u64,
        }),
        Err(e) if gzip && e.kind() == std::io::ErrorKind::UnexpectedEof => {
            Err(LoadError::GzipEnded {
                path: path.to_path_buf(),
                expected: len,
                found: bytes.len() as u64,
            })
        }
        Err(source) => Err(LoadError::Io {
            path: path.to_path_buf(),
            error: source,
        }),
    }
}

/// Checks that `reader` holds nothing after the data: more would mean the header's dims
/// disagree with the data's size.
pub(crate) fn ensure_consumed(
    path: &Path,
    reader: &mut impl Read,
    dims: [usize; 3],
    voxel_type: VoxelType,
    expected: u64,
) -> Result<(), LoadError> {
    let mut extra = [0u8; 4096];
    let mut found = expected;
    loop {
        match reader.read(&mut extra) {
            Ok(0) => break,
            Ok(n) => found += n as u64,
            // A damaged tail after complete data: the data itself was read in full.
            Err(_) => break,
        }
        if found > expected + (1 << 20) {
            break; // enough to say it is too long
        }
    }
    if found > expected {
        return Err(LoadError::SizeMismatch {
            path: path.to_path_buf(),
            dims,
            type_name: voxel_type.name(),
            expected,
            found,
        });
    }
    Ok(())
}

/// Decodes samples of `voxel_type` in byte order `endian` to f32 (data units).
pub fn decode_samples(bytes: &[u8], voxel_type: VoxelType, endian: Endian) -> Vec<f32> {
    macro_rules! decode {
        ($t:ty) => {
            bytes
                .chunks_exact(std::mem::size_of::<$t>())
                .map(|b| {
                    let b = b.try_into().expect("chunks_exact gives whole elements");
                    (match endian {
                        Endian::Little => <$t>::from_le_bytes(b),
                        Endian::Big => <$t>::from_be_bytes(b),
                    }) as f32
                })
                .collect()
        };
    }
    match voxel_type {
        VoxelType::I8 => decode!(i8),
        VoxelType::U8 => decode!(u8),
        VoxelType::I16 => decode!(i16),
        VoxelType::U16 => decode!(u16),
        VoxelType::I32 => decode!(i32),
        VoxelType::U32 => decode!(u32),
        VoxelType::F32 => decode!(f32),
        VoxelType::F64 => decode!(f64),
    }
}

/// Whether the file starts with the gzip magic bytes.
pub(crate) fn is_gzip(path: &Path) -> Result<bool, LoadError> {
    let mut magic = [0u8; 2];
    let mut file = std::fs::File::open(path).map_err(|source| LoadError::Io {
        path: path.to_path_buf(),
        error: source,
    })?;
    let n = file.read(&mut magic).map_err(|source| LoadError::Io {
        path: path.to_path_buf(),
        error: source,
    })?;
    Ok(n == 2 && magic == [0x1f, 0x8b])
}

/// Deflate cannot expand data by more than about 1032:1; a header that claims more data than
/// that from its compressed bytes is wrong, and is refused before allocating.
pub(crate) const GZIP_MAX_RATIO: u64 = 1100;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse() {
        assert_eq!(
            VolumeSpec::parse("sphere:16").unwrap(),
            VolumeSpec::Sphere(16)
        );
        assert_eq!(
            VolumeSpec::parse("marschner-lobb").unwrap(),
            VolumeSpec::MarschnerLobb(41)
        );
        assert!(VolumeSpec::parse("sphere:1").is_err());
        assert!(VolumeSpec::parse("sphere:x").is_err());
        assert_eq!(
            VolumeSpec::parse("a.nrrd").unwrap(),
            VolumeSpec::File("a.nrrd".into())
        );
    }

    #[test]
    fn decoding_honours_byte_order() {
        let be = 1.5f32.to_be_bytes();
        assert_eq!(decode_samples(&be, VoxelType::F32, Endian::Big), vec![1.5]);
        assert_eq!(
            decode_samples(&[0x01, 0x02], VoxelType::U16, Endian::Little),
            vec![513.0]
        );
        assert_eq!(
            decode_samples(&[0xff], VoxelType::I8, Endian::Little),
            vec![-1.0]
        );
    }

    #[test]
    fn budget_is_checked() {
        let opts = LoadOptions {
            max_voxels: 1000,
            raw: None,
        };
        assert!(matches!(
            load(&VolumeSpec::Sphere(11), &opts),
            Err(LoadError::Budget { .. })
        ));
        assert!(load(&VolumeSpec::Sphere(10), &opts).is_ok());
    }
}
