//! The lessons registry's types. Each lesson's folder fills one [`Lesson`] with its number,
//! title, stage, program, figures and viewer toggles; `lessons::LESSONS` lists them, and the
//! lesson programs, the figure writer, the viewer's panels, the book test and the labs read
//! that one list.

/// A figure a lesson writes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Figure {
    /// File name inside the output folder.
    pub file: &'static str,
    /// What it shows.
    pub caption: &'static str,
}

/// A figure that is not written because its input cannot be had (a data file, a GPU
/// adapter): an empty image in its place would pass for a result.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{file}: not written: {reason}")]
pub struct Unavailable {
    /// The figure's file name.
    pub file: String,
    /// What is missing, and where it was looked for.
    pub reason: String,
}

/// The pipeline stage a lesson teaches.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stage {
    /// The volume rendering integral and its Riemann sum (`integral`, `compositing`).
    Integral,
    /// Transfer functions (`classification`).
    Classification,
    /// Filters between grid nodes (`reconstruction`).
    Reconstruction,
    /// Gradients and normals with the zero-gradient guard (`gradient`).
    Normals,
    /// Phong shading (`illumination`).
    Illumination,
    /// Traversal modes and compositing order (`traversal`, `compositing`).
    Traversal,
    /// GPU texture slicing (`slicing`, `gpu`).
    Hardware,
    /// Sources of error: sampling, rays, classification, quantization, jitter (`demos`,
    /// `preintegration`).
    Errors,
    /// The same images faster: empty-space skipping, a corrected lookup table, bricks and
    /// precomputed gradients (`fast`).
    Acceleration,
    /// GPU ray casting, beyond the lecture: the reference's rays in a compute shader, with
    /// early termination and empty-space skipping on the GPU (`gpu::raycast`).
    RayCasting,
    /// Beyond the lecture's classification and light: 2-D transfer functions over value and
    /// gradient magnitude (`tf2d`), volumetric shadows (`shadows`).
    Tf2dShadows,
}

/// A viewer control of a lesson and the CLI flag that does the same.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Toggle {
    /// The label in the viewer's lesson panel.
    pub label: &'static str,
    /// The `dvrlab render` flags that do the same.
    pub flags: &'static [&'static str],
}

/// One lesson.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lesson {
    /// Lesson number, in the lecture's order.
    pub number: u32,
    /// Title.
    pub title: &'static str,
    /// The stage it teaches.
    pub stage: Stage,
    /// The crate-root modules holding the stage (see the table in the crate's docs).
    pub modules: &'static [&'static str],
    /// Its folder under `src/lessons/`, holding the stage, lab, figures, panel and tests.
    pub folder: &'static str,
    /// Its book chapters, files of `book/src/` (lesson 1 spans two).
    pub chapters: &'static [&'static str],
    /// The example program (`cargo run --release --example NAME`), at `lessons/NAME.rs`.
    pub program: &'static str,
    /// Figures the program writes.
    pub figures: &'static [Figure],
    /// Viewer toggles.
    pub toggles: &'static [Toggle],
}

impl Lesson {
    /// The `dvrlab render` flags of its toggles, each once, in the toggles' order.
    pub fn cli_flags(&self) -> Vec<&'static str> {
        let mut flags: Vec<&'static str> = Vec::new();
        for f in self.toggles.iter().flat_map(|t| t.flags) {
            if !flags.contains(f) {
                flags.push(f);
            }
        }
        flags
    }
}
