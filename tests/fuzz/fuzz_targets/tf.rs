//! Transfer-function files (JSON) from arbitrary text: parsed or refused with a located
//! message; a parsed TF evaluates to colours and opacities in [0, 1] everywhere, NaN included,
//! and its lookup table agrees with it at the table's nodes and survives a round trip.
#![no_main]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::tf(data));
