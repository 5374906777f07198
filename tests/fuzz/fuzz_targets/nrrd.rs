//! NRRD headers and data (raw, gzip, detached files, skips) from arbitrary bytes.
#![no_main]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::nrrd(data));
