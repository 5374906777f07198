//! What the integration tests share: the rule for tests that need a GPU adapter. Where none
//! opens they say why and skip, so `cargo test` passes on a machine without one, unless
//! `DVRLAB_REQUIRE_GPU=1` (set by `.ci/run`) makes a missing GPU path a failure.

// Each test crate compiles this module and uses a part of it.
#![allow(dead_code)]

/// Whether `DVRLAB_REQUIRE_GPU=1` demands the GPU paths (never in a build without the `gpu`
/// feature, which has none to demand).
pub fn gpu_required() -> bool {
    cfg!(feature = "gpu") && std::env::var_os("DVRLAB_REQUIRE_GPU").is_some_and(|v| v == "1")
}

/// A GPU path that cannot run, for `why`: skipped with a line saying so, or a failure where
/// [`gpu_required`].
pub fn skip<T>(why: impl std::fmt::Display) -> Option<T> {
    assert!(!gpu_required(), "DVRLAB_REQUIRE_GPU=1 but {why}");
    eprintln!("skipped: {why}");
    None
}

/// The GPU, or `None` after saying why there is none ([`skip`]).
#[cfg(feature = "gpu")]
pub fn gpu() -> Option<dvrlab::gpu::Gpu> {
    dvrlab::gpu::Gpu::new().map_or_else(skip, Some)
}
