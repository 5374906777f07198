//! NIfTI-1 files from arbitrary bytes; inputs that start with the gzip magic go through the
//! `.nii.gz` path.
#![no_main]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::nifti(data));
