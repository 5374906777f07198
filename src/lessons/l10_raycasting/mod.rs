//! Lesson 10 — GPU ray casting, beyond the lecture: the renderer VTK, ParaView and game
//! engines ship, one compute invocation per pixel marching its ray through the volume, with
//! early ray termination and empty-space skipping on the GPU. It draws the CPU reference's
//! image, not an approximation of it. The engine is [`crate::gpu::raycast`] (its shader
//! `shaders/raycast.wgsl`), on the engines' floor; this folder holds the lesson's entry,
//! figure and panel.

pub mod figures;
pub mod lab;
#[cfg(feature = "viewer")]
pub mod panel;

use crate::lesson::{Figure, Lesson, Stage, Toggle};

/// Lesson 10's entry in the registry (`lessons::LESSONS`).
pub const LESSON: Lesson = Lesson {
    number: 10,
    title: "GPU ray casting",
    stage: Stage::RayCasting,
    modules: &["gpu"],
    folder: "l10_raycasting",
    chapters: &["10-raycasting.md"],
    program: "lesson10_raycasting",
    figures: &[Figure {
        file: "raycasting.png",
        caption: "the same view by the CPU reference, GPU 3-D slicing and GPU ray casting, with each GPU image's difference from the reference (×16) and its PSNR",
    }],
    toggles: &[RAYCAST],
};

/// The GPU ray caster (`--backend gpu-raycast`).
pub const RAYCAST: Toggle = Toggle {
    label: "GPU ray casting (compute shader)",
    flags: &["--backend"],
};

/// The gain of the figure's difference images: a difference of 1/255 shows as 16/255.
pub const DIFFERENCE_GAIN: f32 = 16.0;
