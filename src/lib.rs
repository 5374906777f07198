//! dvrlab: a teaching direct volume renderer that follows J. Clyne's lecture *Scalar Data
//! Visualization for Volumetric (3D) Fields* (NCAR, 2008), one lesson per folder.
//!
//! Each lesson lives in one folder of [`lessons`]: its stage (the maths), its registry entry,
//! its lab, its figures, its viewer panel and its tests. The stages keep their lecture names
//! at the crate root, so `dvrlab::reconstruction::Filter` is lesson 3's filter:
//!
//! | lesson | folder | stage modules | chapter |
//! |---|---|---|---|
//! | 1 | [`lessons::l01_integral`] | [`integral`] | `book/src/01-optical-model.md`, `01-riemann-sum.md` |
//! | 2 | [`lessons::l02_classification`] | [`classification`] | `02-classification.md` |
//! | 3 | [`lessons::l03_reconstruction`] | [`reconstruction`] | `03-reconstruction.md` |
//! | 4 | [`lessons::l04_normals`] | [`gradient`] | `04-normals.md` |
//! | 5 | [`lessons::l05_illumination`] | [`illumination`] | `05-illumination.md` |
//! | 6 | [`lessons::l06_traversal`] | [`traversal`], [`compositing`], [`clipping`] | `06-traversal.md` |
//! | 7 | [`lessons::l07_hardware`] | [`slicing`] (the engine: `gpu`) | `07-hardware.md` |
//! | 8 | [`lessons::l08_errors`] | [`preintegration`], [`demos`] | `08-errors.md` |
//! | 9 | [`lessons::l09_acceleration`] | (the engine: [`fast`]) | `09-acceleration.md` |
//! | 10 | [`lessons::l10_raycasting`] | (the engine: `gpu::raycast`) | `10-raycasting.md` |
//!
//! Beneath the lessons sit the core — [`volume`], [`data`] (the real volumes), [`camera`] and
//! the registry's types in [`lesson`] — and the fields, files and plots they are drawn from
//! ([`synthetic`], [`io`], [`plot`]). Above them stand the engines that compose the stages
//! ([`render`], the reference ray caster; [`fast`]; `gpu`, the wgpu slicer and ray caster), the labs'
//! runner ([`labs`]) and the application (`dvrlab`'s CLI, [`mod@bench`], [`info`], `viewer`).
//! `tests/architecture.rs` holds every import to that order.

#![warn(missing_docs)]

pub mod bench;
pub mod blocks;
pub mod book;
pub mod camera;
pub mod data;
pub mod fast;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod info;
pub mod io;
pub mod labs;
pub mod lesson;
pub mod lessons;
#[cfg(feature = "viewer")]
pub mod panel;
pub mod plot;
pub mod render;
pub mod synthetic;
pub mod view;
#[cfg(feature = "viewer")]
pub mod viewer;
pub mod volume;

pub use lessons::l01_integral as integral;
pub use lessons::l02_classification as classification;
pub use lessons::l03_reconstruction as reconstruction;
pub use lessons::l04_normals as gradient;
pub use lessons::l05_illumination as illumination;
pub use lessons::l06_traversal as traversal;
pub use lessons::l06_traversal::clipping;
pub use lessons::l06_traversal::compositing;
pub use lessons::l07_hardware as slicing;
pub use lessons::l08_errors as preintegration;
pub use lessons::l08_errors::demos;
pub use lessons::l11_tf2d_shadows::shadows;
pub use lessons::l11_tf2d_shadows::tf2d;
