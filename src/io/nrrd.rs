//! NRRD files (`.nrrd` with attached data, `.nhdr` with a detached data file): raw, gzip and
//! ASCII encodings, both byte orders, 3-D scalar volumes.

use super::{
    Endian, GZIP_MAX_RATIO, LoadError, SourceInfo, check_dims, decode_samples, ensure_consumed,
    file_len, read_exact_bytes,
};
use crate::volume::{Volume, VoxelType};
use glam::Vec3;
use std::fs::File;
use std::io::{BufRead, BufReader, Cursor, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// The longest header accepted (bytes), so a file with no blank line is not read whole.
const MAX_HEADER: u64 = 1 << 20;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Encoding {
    Raw,
    Gzip,
    Ascii,
}

struct Header {
    voxel_type: VoxelType,
    dims: [usize; 3],
    spacing: Vec3,
    encoding: Encoding,
    endian: Option<Endian>,
    data_file: Option<PathBuf>,
    byte_skip: i64,
    line_skip: u64,
    /// Where attached data starts.
    data_offset: u64,
    notes: Vec<String>,
}

fn nrrd_type(name: &str) -> Option<VoxelType> {
    let t = match name {
        "signed char" | "int8" | "int8_t" => VoxelType::I8,
        "uchar" | "unsigned char" | "uint8" | "uint8_t" => VoxelType::U8,
        "short" | "short int" | "signed short" | "signed short int" | "int16" | "int16_t" => {
            VoxelType::I16
        }
        "ushort" | "unsigned short" | "unsigned short int" | "uint16" | "uint16_t" => {
            VoxelType::U16
        }
        "int" | "signed int" | "int32" | "int32_t" => VoxelType::I32,
        "uint" | "unsigned int" | "uint32" | "uint32_t" => VoxelType::U32,
        "float" => VoxelType::F32,
        "double" => VoxelType::F64,
        _ => return None,
    };
    Some(t)
}

/// Long because it is one pass over the header's lines, one arm per field NRRD defines.
fn parse_header(path: &Path, reader: &mut impl BufRead) -> Result<Header, LoadError> {
    let err = |line: usize, message: String| LoadError::Header {
        path: path.to_path_buf(),
        message: if line > 0 {
            format!("header line {line}: {message}")
        } else {
            message
        },
    };
    let mut voxel_type = None;
    let mut dimension = None;
    let mut sizes: Option<Vec<usize>> = None;
    let mut spacing: Option<Vec3> = None;
    let mut encoding = None;
    let mut endian = None;
    let mut data_file = None;
    let mut byte_skip = 0i64;
    let mut line_skip = 0u64;
    let mut notes = Vec::new();
    let mut offset = 0u64;
    let mut limited = reader.take(MAX_HEADER);
    let mut raw_line = Vec::new();
    for number in 1.. {
        raw_line.clear();
        let n = limited
            .read_until(b'\n', &mut raw_line)
            .map_err(|source| LoadError::Io {
                path: path.to_path_buf(),
                error: source,
            })?;
        if n == 0 {
            if limited.limit() == 0 {
                return Err(err(
                    0,
                    format!("no end of header within {MAX_HEADER} bytes"),
                ));
            }
            break; // end of a detached header
        }
        offset += n as u64;
        let line = String::from_utf8_lossy(&raw_line);
        let line = line.trim_end_matches(['\n', '\r']);
        if number == 1 {
            if !(line.starts_with("NRRD000") && line.len() == 8) {
                return Err(err(1, format!("not a NRRD file (magic {line:?})")));
            }
            continue;
        }
        if line.is_empty() {
            break; // attached data follows
        }
        if line.starts_with('#') || line.contains(":=") {
            continue; // comments and key/value pairs
        }
        let Some((key, value)) = line.split_once(": ") else {
            return Err(err(
                number,
                format!("expected \"field: value\", found {line:?}"),
            ));
        };
        let value = value.trim();
        let numbers = |what: &str| -> Result<Vec<f64>, LoadError> {
            value
                .split_whitespace()
                .map(|v| {
                    v.parse::<f64>()
                        .map_err(|_| err(number, format!("bad {what} {v:?}")))
                })
                .collect()
        };
        match key {
            "type" => {
                voxel_type = Some(
                    nrrd_type(value)
                        .ok_or_else(|| err(number, format!("unsupported type {value:?}")))?,
                );
            }
            "dimension" => {
                dimension = Some(
                    value
                        .parse::<usize>()
                        .map_err(|_| err(number, "bad dimension".into()))?,
                );
            }
            "sizes" => {
                let v = value
                    .split_whitespace()
                    .map(|v| {
                        v.parse::<usize>()
                            .map_err(|_| err(number, format!("bad size {v:?}")))
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                sizes = Some(v);
            }
            "spacings" => {
                let v = numbers("spacing")?;
                if v.len() != 3 {
                    return Err(err(number, format!("{} spacings for 3 axes", v.len())));
                }
                spacing = Some(Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32));
            }
            "space directions" => {
                // "(a,b,c) (d,e,f) (g,h,i)": the spacing is each vector's length.
                let lens = value
                    .split(')')
                    .filter(|v| !v.trim().is_empty())
                    .map(|v| {
                        let v = v.trim().trim_start_matches('(');
                        let c: Result<Vec<f64>, _> =
                            v.split(',').map(|c| c.trim().parse::<f64>()).collect();
                        c.map(|c| c.iter().map(|x| x * x).sum::<f64>().sqrt() as f32)
                            .map_err(|_| err(number, format!("bad space direction ({v})")))
                    })
                    .collect::<Result<Vec<f32>, _>>()?;
                if lens.len() != 3 {
                    return Err(err(number, "space directions must give 3 vectors".into()));
                }
                notes.push(
                    "space directions: their lengths are the spacing; orientation not applied"
                        .into(),
                );
                spacing.get_or_insert(Vec3::new(lens[0], lens[1], lens[2]));
            }
            "encoding" => {
                encoding = Some(match value {
                    "raw" => Encoding::Raw,
                    "gzip" | "gz" => Encoding::Gzip,
                    "ascii" | "text" | "txt" => Encoding::Ascii,
                    other => {
                        return Err(err(number, format!("unsupported encoding {other:?}")));
                    }
                });
            }
            "endian" => {
                endian = Some(
                    Endian::from_name(value)
                        .ok_or_else(|| err(number, format!("bad endian {value:?}")))?,
                );
            }
            "data file" | "datafile" => {
                if value.starts_with("LIST") || value.split_whitespace().count() > 1 {
                    return Err(err(
                        number,
                        "multi-file data (LIST or format) is not supported".into(),
                    ));
                }
                data_file = Some(PathBuf::from(value));
            }
            "byte skip" | "byteskip" => {
                byte_skip = value
                    .parse()
                    .map_err(|_| err(number, "bad byte skip".into()))?;
                if byte_skip < -1 {
                    return Err(err(
                        number,
                        format!(
                            "byte skip {byte_skip}: must be ≥ 0, or -1 for the end of the file"
                        ),
                    ));
                }
            }
            "line skip" | "lineskip" => {
                line_skip = value
                    .parse()
                    .map_err(|_| err(number, "bad line skip".into()))?;
            }
            "space" | "space origin" | "space dimension" => {
                notes.push(format!("{key}: {value} (not applied)"))
            }
            _ => {} // fields that do not affect a scalar volume (kinds, units, labels, …)
        }
    }
    let voxel_type = voxel_type.ok_or_else(|| err(0, "the header has no type field".into()))?;
    let sizes = sizes.ok_or_else(|| err(0, "the header has no sizes field".into()))?;
    if dimension != Some(3) || sizes.len() != 3 {
        return Err(err(
            0,
            format!(
                "only 3-D scalar volumes are supported (dimension {}, sizes {sizes:?})",
                dimension.map(|d| d.to_string()).unwrap_or("missing".into())
            ),
        ));
    }
    let encoding = encoding.ok_or_else(|| err(0, "the header has no encoding field".into()))?;
    if endian.is_none() && voxel_type.size() > 1 && encoding != Encoding::Ascii {
        return Err(err(
            0,
            "the header has no endian field for a multi-byte type".into(),
        ));
    }
    Ok(Header {
        voxel_type,
        dims: [sizes[0], sizes[1], sizes[2]],
        spacing: spacing.unwrap_or(Vec3::ONE),
        encoding,
        endian,
        data_file,
        byte_skip,
        line_skip,
        data_offset: offset,
        notes,
    })
}

/// Loads a NRRD volume.
pub(super) fn load(path: &Path, max_voxels: u64) -> Result<(Volume, SourceInfo), LoadError> {
    let io = |source| LoadError::Io {
        path: path.to_path_buf(),
        error: source,
    };
    let file = File::open(path).map_err(io)?;
    let len = file.metadata().map_err(io)?.len();
    load_from(path, BufReader::new(file), len, max_voxels)
}

/// Loads a NRRD volume held in memory (the compiled-in data); `label` names it in errors,
/// and a detached data file is looked for beside it.
pub(super) fn load_bytes(
    label: &Path,
    bytes: &[u8],
    max_voxels: u64,
) -> Result<(Volume, SourceInfo), LoadError> {
    load_from(label, Cursor::new(bytes), bytes.len() as u64, max_voxels)
}

/// Loads a NRRD volume from `reader`, which holds `len` bytes and is named `path`.
fn load_from(
    path: &Path,
    mut reader: impl BufRead + Seek,
    len: u64,
    max_voxels: u64,
) -> Result<(Volume, SourceInfo), LoadError> {
    let header = parse_header(path, &mut reader)?;
    let voxels = check_dims(path, header.dims, max_voxels)?;
    let bytes_needed = voxels * header.voxel_type.size() as u64;
    let endian = header.endian.unwrap_or(Endian::Little);

    // The data: attached after the blank line, or in the detached file.
    let (encoding_name, values) = match &header.data_file {
        Some(f) => {
            let data_path = path.parent().unwrap_or(Path::new(".")).join(f);
            let open = || {
                let data_len = file_len(&data_path)?;
                let file = File::open(&data_path).map_err(|source| LoadError::Io {
                    path: data_path.clone(),
                    error: source,
                })?;
                Ok((data_len, BufReader::new(file)))
            };
            // A detached file's errors name both files.
            open()
                .and_then(|(data_len, mut data)| {
                    read_data(
                        &header,
                        &data_path,
                        &mut data,
                        data_len,
                        0,
                        voxels,
                        bytes_needed,
                        endian,
                    )
                })
                .map_err(|e| e.in_data_file_of(path))?
        }
        None => read_data(
            &header,
            path,
            &mut reader,
            len,
            header.data_offset,
            voxels,
            bytes_needed,
            endian,
        )?,
    };
    let volume = Volume::new(header.dims, header.spacing, values, header.voxel_type).map_err(
        |source| LoadError::Volume {
            path: path.to_path_buf(),
            error: source,
        },
    )?;
    let endian_name = match endian {
        Endian::Little => "little-endian",
        Endian::Big => "big-endian",
    };
    let format = format!("NRRD, {encoding_name}, {endian_name}");
    Ok((
        volume,
        SourceInfo {
            format,
            notes: header.notes,
        },
    ))
}

/// Reads and decodes the data of `header` from `data` (the file `data_path`, `data_len`
/// bytes long), starting at byte `start` (the end of an attached header, 0 for a detached
/// file).
#[allow(clippy::too_many_arguments)]
fn read_data(
    header: &Header,
    data_path: &Path,
    data: &mut (impl BufRead + Seek),
    data_len: u64,
    start: u64,
    voxels: u64,
    bytes_needed: u64,
    endian: Endian,
) -> Result<(&'static str, Vec<f32>), LoadError> {
    let data_path = data_path.to_path_buf();
    let dio = |source| LoadError::Io {
        path: data_path.clone(),
        error: source,
    };
    Ok(match header.encoding {
        Encoding::Raw => {
            // Line skip first, then byte skip (NRRD's order); byte skip −1 means the data
            // is the last bytes of the file.
            let offset = if header.byte_skip == -1 {
                data_len
                    .checked_sub(bytes_needed)
                    .ok_or(LoadError::Truncated {
                        path: data_path.clone(),
                        expected: bytes_needed,
                        found: data_len,
                    })?
            } else {
                data.seek(SeekFrom::Start(start)).map_err(dio)?;
                skip_lines(&data_path, data, header.line_skip)?;
                data.stream_position()
                    .map_err(dio)?
                    .saturating_add(header.byte_skip as u64)
            };
            let available = data_len.saturating_sub(offset);
            if available < bytes_needed {
                return Err(LoadError::Truncated {
                    path: data_path,
                    expected: bytes_needed,
                    found: available,
                });
            }
            if available > bytes_needed && header.data_file.is_none() {
                return Err(LoadError::SizeMismatch {
                    path: data_path,
                    dims: header.dims,
                    type_name: header.voxel_type.name(),
                    expected: bytes_needed,
                    found: available,
                });
            }
            data.seek(SeekFrom::Start(offset)).map_err(dio)?;
            let bytes = read_exact_bytes(&data_path, data, bytes_needed, false)?;
            ("raw", decode_samples(&bytes, header.voxel_type, endian))
        }
        Encoding::Gzip => {
            let compressed = data_len.saturating_sub(start);
            if bytes_needed > compressed.saturating_mul(GZIP_MAX_RATIO) {
                return Err(LoadError::Header {
                    path: data_path,
                    message: format!(
                        "the header's dims need {bytes_needed} bytes, more than a gzip stream \
                         of {compressed} bytes can hold"
                    ),
                });
            }
            data.seek(SeekFrom::Start(start)).map_err(dio)?;
            skip_lines(&data_path, data, header.line_skip)?;
            let mut gz = flate2::bufread::MultiGzDecoder::new(data);
            // A byte skip inside a compressed stream skips decompressed bytes.
            if header.byte_skip > 0 {
                std::io::copy(
                    &mut (&mut gz).take(header.byte_skip as u64),
                    &mut std::io::sink(),
                )
                .map_err(dio)?;
            }
            let bytes = read_exact_bytes(&data_path, &mut gz, bytes_needed, true)?;
            if header.data_file.is_none() {
                ensure_consumed(
                    &data_path,
                    &mut gz,
                    header.dims,
                    header.voxel_type,
                    bytes_needed,
                )?;
            }
            ("gzip", decode_samples(&bytes, header.voxel_type, endian))
        }
        Encoding::Ascii => {
            // Each value takes at least two bytes ("0 "), so the file bounds the count.
            if data_len.saturating_sub(start) < voxels {
                return Err(LoadError::Truncated {
                    path: data_path,
                    expected: voxels,
                    found: data_len,
                });
            }
            data.seek(SeekFrom::Start(start)).map_err(dio)?;
            skip_lines(&data_path, data, header.line_skip)?;
            let mut text = String::new();
            data.by_ref()
                .take(MAX_ASCII_BYTES)
                .read_to_string(&mut text)
                .map_err(dio)?;
            let mut values = Vec::with_capacity(voxels as usize);
            for word in text
                .split(|c: char| c.is_whitespace() || c == ',')
                .filter(|w| !w.is_empty())
            {
                let v: f64 = word.parse().map_err(|_| LoadError::Header {
                    path: data_path.clone(),
                    message: format!("ASCII data: {word:?} is not a number"),
                })?;
                values.push(v as f32);
                if values.len() as u64 > voxels {
                    break;
                }
            }
            if values.len() as u64 != voxels {
                return Err(LoadError::SizeMismatch {
                    path: data_path,
                    dims: header.dims,
                    type_name: header.voxel_type.name(),
                    expected: voxels,
                    found: values.len() as u64,
                });
            }
            ("ascii", values)
        }
    })
}

/// ASCII data is read up to this many bytes (256 MiB).
const MAX_ASCII_BYTES: u64 = 1 << 28;

fn skip_lines(path: &Path, reader: &mut impl BufRead, lines: u64) -> Result<(), LoadError> {
    let mut buf = Vec::new();
    for _ in 0..lines {
        buf.clear();
        let n = reader
            .take(MAX_HEADER)
            .read_until(b'\n', &mut buf)
            .map_err(|source| LoadError::Io {
                path: path.to_path_buf(),
                error: source,
            })?;
        if n == 0 {
            return Err(LoadError::Header {
                path: path.to_path_buf(),
                message: "line skip runs past the end".into(),
            });
        }
    }
    Ok(())
}
