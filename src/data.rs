//! The real volumes: where the binary finds the files of `data/`, and the one it carries
//! (every lesson that uses real data; book appendix "Data sets"; viewer menu File → Data
//! sets). `--volume data:NAME` names a file of the data folder: the folder in
//! `$DVRLAB_DATA` if set, then the `data/` of the source tree the binary was built from, if
//! that still exists. VTK's CT head, which lesson 8's demos and the figures need, is compiled
//! in, so they draw the same images from any folder and after `cargo install`.

use std::fmt;
use std::path::{Path, PathBuf};

/// The variable that names a data folder, looked in before the source tree's `data/`.
pub const ENV: &str = "DVRLAB_DATA";

/// The `--volume` prefix of a file in the data folder: `data:engine.nrrd`.
pub const PREFIX: &str = "data:";

/// The file name of the compiled-in volume: VTK's quarter-resolution CT head (64 × 64 × 93,
/// uint16, spacing 3.2 × 3.2 × 1.5), the demos' real volume.
pub const HEAD: &str = "vtk_headsq.nrrd";

/// The `--volume` spec of the compiled-in head.
pub const HEAD_SPEC: &str = "data:vtk_headsq.nrrd";

/// The bytes of `data/vtk_headsq.nrrd`, compiled in. From Kitware's vtk-js
/// (`Data/volume/headsq.vti`, converted to NRRD with its values untouched), under this
/// licence:
///
/// Copyright (c) 2016, Kitware Inc. All rights reserved.
///
/// Redistribution and use in source and binary forms, with or without modification, are
/// permitted provided that the following conditions are met:
/// * Redistributions of source code must retain the above copyright notice, this list of
///   conditions and the following disclaimer.
/// * Redistributions in binary form must reproduce the above copyright notice, this list of
///   conditions and the following disclaimer in the documentation and/or other materials
///   provided with the distribution.
/// * Neither the name of the \<organization\> nor the names of its contributors may be used
///   to endorse or promote products derived from this software without specific prior
///   written permission.
///
/// THIS SOFTWARE IS PROVIDED BY THE COPYRIGHT HOLDERS AND CONTRIBUTORS "AS IS" AND ANY
/// EXPRESS OR IMPLIED WARRANTIES, INCLUDING, BUT NOT LIMITED TO, THE IMPLIED WARRANTIES OF
/// MERCHANTABILITY AND FITNESS FOR A PARTICULAR PURPOSE ARE DISCLAIMED. IN NO EVENT SHALL
/// \<COPYRIGHT HOLDER\> BE LIABLE FOR ANY DIRECT, INDIRECT, INCIDENTAL, SPECIAL, EXEMPLARY,
/// OR CONSEQUENTIAL DAMAGES (INCLUDING, BUT NOT LIMITED TO, PROCUREMENT OF SUBSTITUTE GOODS
/// OR SERVICES; LOSS OF USE, DATA, OR PROFITS; OR BUSINESS INTERRUPTION) HOWEVER CAUSED AND
/// ON ANY THEORY OF LIABILITY, WHETHER IN CONTRACT, STRICT LIABILITY, OR TORT (INCLUDING
/// NEGLIGENCE OR OTHERWISE) ARISING IN ANY WAY OUT OF THE USE OF THIS SOFTWARE, EVEN IF
/// ADVISED OF THE POSSIBILITY OF SUCH DAMAGE.
pub static HEAD_BYTES: &[u8] = include_bytes!("../data/vtk_headsq.nrrd");

/// The compiled-in bytes of the data file `name`, if it is the one carried.
pub fn embedded(name: &str) -> Option<&'static [u8]> {
    (name == HEAD).then_some(HEAD_BYTES)
}

/// The folders looked in for data files, in order, each with where it came from:
/// `$DVRLAB_DATA` when set and not empty, then the source tree's `data/`.
pub fn search_dirs() -> Vec<(PathBuf, &'static str)> {
    let mut dirs = Vec::new();
    if let Some(dir) = std::env::var_os(ENV).filter(|d| !d.is_empty()) {
        dirs.push((PathBuf::from(dir), "$DVRLAB_DATA"));
    }
    dirs.push((
        Path::new(env!("CARGO_MANIFEST_DIR")).join("data"),
        "the source tree's data/",
    ));
    dirs
}

/// The first data folder of [`search_dirs`] that exists.
pub fn dir() -> Option<PathBuf> {
    search_dirs()
        .into_iter()
        .map(|(d, _)| d)
        .find(|d| d.is_dir())
}

/// A data file that is in none of the folders looked in.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Missing {
    /// The file name asked for.
    pub name: String,
    /// The paths tried, in order, each with where its folder came from.
    pub looked: Vec<(PathBuf, &'static str)>,
}

impl fmt::Display for Missing {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "data file {} not found; looked in", self.name)?;
        for (k, (path, from)) in self.looked.iter().enumerate() {
            let sep = if k == 0 { "" } else { "," };
            write!(f, "{sep} {} ({from})", path.display())?;
        }
        if std::env::var_os(ENV).is_none_or(|d| d.is_empty()) {
            write!(f, "; ${ENV} is not set")?;
        }
        write!(
            f,
            ". Set {ENV} to a folder holding the project's data/ files (see data/README.md)"
        )
    }
}

impl std::error::Error for Missing {}

/// The path of the data file `name` (a plain file name, such as `engine.nrrd`): the first of
/// [`search_dirs`] that holds it.
pub fn find(name: &str) -> Result<PathBuf, Missing> {
    let looked: Vec<(PathBuf, &'static str)> = search_dirs()
        .into_iter()
        .map(|(dir, from)| (dir.join(name), from))
        .collect();
    match looked.iter().find(|(path, _)| path.is_file()) {
        Some((path, _)) => Ok(path.clone()),
        None => Err(Missing {
            name: name.to_string(),
            looked,
        }),
    }
}

/// The volume files of the data folder ([`dir`]), sorted by name; empty without one.
pub fn files() -> Vec<String> {
    let Some(entries) = dir().and_then(|d| std::fs::read_dir(d).ok()) else {
        return Vec::new();
    };
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| {
            let n = n.to_lowercase();
            [".nrrd", ".nhdr", ".nii", ".nii.gz"]
                .iter()
                .any(|ext| n.ends_with(ext))
        })
        .collect();
    names.sort();
    names
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_compiled_in_head_is_the_data_file() {
        let on_disk = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("data")
            .join(HEAD);
        // The packaged crate carries the head alone; where the tree's copy exists it must be
        // the same bytes.
        if let Ok(bytes) = std::fs::read(on_disk) {
            assert!(
                bytes == HEAD_BYTES,
                "data/{HEAD} differs from the compiled-in copy"
            );
        }
        assert_eq!(embedded(HEAD), Some(HEAD_BYTES));
        assert_eq!(embedded("engine.nrrd"), None);
        assert_eq!(HEAD_SPEC.strip_prefix(PREFIX), Some(HEAD));
    }

    #[test]
    fn a_missing_file_says_where_it_looked() {
        let e = find("no-such-volume.nrrd").unwrap_err();
        let text = e.to_string();
        let tree = Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
        assert!(text.contains("no-such-volume.nrrd"), "{text}");
        assert!(
            text.contains(&tree.join("no-such-volume.nrrd").display().to_string()),
            "{text}"
        );
        assert!(text.contains(ENV), "{text}");
    }
}
