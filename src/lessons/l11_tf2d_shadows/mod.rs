//! Lesson 11 — beyond the lecture's classification and light: two-dimensional transfer
//! functions, which classify by the value and the gradient magnitude so that a boundary
//! between materials can be told from the materials it separates ([`tf2d`]), and volumetric
//! shadows, light attenuated on its way to each sample ([`shadows`]).

pub mod figures;
pub mod lab;
#[cfg(feature = "viewer")]
pub mod panel;
#[cfg(test)]
mod properties;
pub mod shadows;
pub mod tf2d;

use crate::lesson::{Figure, Lesson, Stage, Toggle};

/// Lesson 11's entry in the registry (`lessons::LESSONS`).
pub const LESSON: Lesson = Lesson {
    number: 11,
    title: "Two-dimensional transfer functions and shadows",
    stage: Stage::Tf2dShadows,
    modules: &["tf2d"],
    folder: "l11_tf2d_shadows",
    chapters: &["11-tf2d.md"],
    program: "lesson11_tf2d",
    figures: &[
        Figure {
            file: "tf2d-boundaries.png",
            caption: "the engine CT with a 1-D TF and with a 2-D TF whose two triangles sit on the tops of the (s, g) histogram's arches: the boundaries, not the materials",
        },
        Figure {
            file: "shadows.png",
            caption: "Marschner–Lobb and the engine, Phong-shaded under an oblique light, without and with volumetric shadows",
        },
    ],
    toggles: &[TF2D, SHADOWS],
};

/// Volumetric shadows (`--shadows`) and the light's direction (`--light`).
pub const SHADOWS: Toggle = Toggle {
    label: "volumetric shadows",
    flags: &["--shadows", "--light"],
};

/// The 2-D transfer function (`--tf2d`).
pub const TF2D: Toggle = Toggle {
    label: "2-D transfer function (value × gradient magnitude)",
    flags: &["--tf2d"],
};
