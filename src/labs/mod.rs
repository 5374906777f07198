//! The course labs (book page "The labs"): for each of lessons 1–6 the student implements
//! the stage's core function — the Riemann sum with its emission term, the TF lookup,
//! trilinear interpolation, central differences with the zero-gradient guard, Phong's terms,
//! the front-to-back step, and as lesson 6's bonus the crop box's slab test — behind a
//! trait, and the checks here hold it to the laws the crate's own implementation obeys
//! ([`Reference`] is the crate's). Lesson 10's lab is written in WGSL: the GPU ray caster's
//! march loop, drawn on the GPU and held to the CPU reference; lesson 11's is the 2-D
//! transfer function's table lookup.
//!
//! A check does not stop at "wrong": where it fails it says what it saw, labelled *yours*
//! and *expected*, and names the typical mistake that produces what it saw (each lesson's
//! `lab.rs` feeds its lab's typical mistakes and holds every diagnosis to naming its own).
//! [`LABS`] lists the labs; `dvrlab lab export DIR` writes a standalone student crate per lab
//! ([`export`]), `dvrlab lab grade DIR` marks a student's export ([`grade`]), and
//! [`render_with`] draws a volume with any student's stages swapped in (the lab's
//! `cargo run`, and the viewer).

pub(crate) mod check;
mod export;
mod grade;
#[cfg(test)]
pub(crate) mod mistakes;
mod registry;
mod render;

pub use crate::lessons::l01_integral::lab::{RiemannSum, integral_properties};
pub use crate::lessons::l02_classification::lab::{TfLookup, lookup_properties};
pub use crate::lessons::l03_reconstruction::lab::{Trilinear, trilinear_properties};
pub use crate::lessons::l04_normals::lab::{CentralNormal, normal_properties};
pub use crate::lessons::l05_illumination::lab::{PhongShading, phong_properties};
pub use crate::lessons::l06_traversal::lab::{FrontToBack, compositing_properties};
pub use crate::lessons::l06_traversal::lab_crop::{CropRay, crop_properties};
pub use crate::lessons::l10_raycasting::lab::{MarchLoop, march_properties};
pub use crate::lessons::l11_tf2d_shadows::lab::{Tf2dLookup, lookup_2d_properties};
pub use check::{
    CheckResult, Lab, Outcome, Property, Reference, Shader, check_all, check_one,
    student_shader,
};

pub use export::export;
pub use grade::{Grade, GradeRow, grade, grade_table, parse_checks};
pub use registry::{LABS, lab, property_names, run_checks, solution};
pub use render::{
    LAB_CROP, LabRender, LabView, PASS_PSNR, Stages, render_lab, render_with, run_lab,
};
