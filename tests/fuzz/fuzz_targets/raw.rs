//! Headerless raw files: the first bytes choose the layout (dims, type, byte order, spacing,
//! header bytes), the rest is the file.
#![no_main]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::raw(data));
