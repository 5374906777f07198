//! The volume → image path on tiny random volumes: any voxel bits (NaN, ±∞, huge), any grid
//! of up to 5³ nodes with spacings from 1e-3 to 1e3, every mode, filter, rule and a range of
//! steps, views (the eye inside the box too) and image sizes. The image must be finite and in
//! [0, 1]; where the fast path applies it must match the reference within its documented
//! bound (4/255 for composite: the corrected table's interpolation; 1e-6 for MIP: positions
//! rounded in voxel rather than world coordinates).
#![no_main]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::render(data));
