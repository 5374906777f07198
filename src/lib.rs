//! dvrlab: a teaching direct volume renderer that follows J. Clyne's lecture *Scalar Data
//! Visualization for Volumetric (3D) Fields* (NCAR, 2008), one stage per module.
//!
//! The pipeline, in the lecture's order: [`integral`] (the emission–absorption integral and
//! its Riemann sum), [`classification`] (transfer functions), [`reconstruction`] (filters),
//! [`gradient`] (normals), [`illumination`] (Phong), [`compositing`] and [`traversal`], and
//! the CPU ray caster in [`render`] that composes them. [`volume`], [`io`], [`data`] (the
//! real volumes), [`synthetic`] and [`camera`] supply the data and the view; [`lessons`]
//! lists the lessons every program, figure and test reads.

#![warn(missing_docs)]

pub mod bench;
pub mod camera;
pub mod classification;
pub mod clipping;
pub mod compositing;
pub mod data;
pub mod demos;
pub mod fast;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod gradient;
pub mod illumination;
pub mod info;
pub mod integral;
pub mod io;
pub mod labs;
pub mod lessons;
pub mod plot;
pub mod preintegration;
pub mod reconstruction;
pub mod render;
pub mod slicing;
pub mod synthetic;
pub mod traversal;
pub mod view;
#[cfg(feature = "viewer")]
pub mod viewer;
pub mod volume;
