//! Lesson 9 — acceleration: the same images faster, by empty-space skipping over min–max
//! blocks, a lookup table corrected for the skipped samples, bricked memory and four-lane
//! runs of rays. The engine is [`crate::fast`], on the engines' floor beside the reference
//! ray caster it must match; this folder holds the lesson's entry, figure and panel.

pub mod figures;
#[cfg(feature = "viewer")]
pub mod panel;

use crate::lesson::{Figure, Lesson, Stage, Toggle};

/// Lesson 9's entry in the registry (`lessons::LESSONS`).
pub const LESSON: Lesson = Lesson {
    number: 9,
    title: "Acceleration",
    stage: Stage::Acceleration,
    modules: &["fast"],
    folder: "l09_acceleration",
    chapters: &["09-acceleration.md"],
    program: "lesson09_acceleration",
    figures: &[Figure {
        file: "acceleration.png",
        caption: "where the samples go: Marschner–Lobb 41³ through the narrow peak TF, and the samples each ray takes on the reference path and on the fast path (grey on one scale: white is the reference's most)",
    }],
    toggles: &[FAST_PATH],
};

/// The fast path (`--reference` turns it off).
pub const FAST_PATH: Toggle = Toggle {
    label: "fast path (empty-space skipping, corrected table, bricks)",
    flags: &["--reference"],
};
