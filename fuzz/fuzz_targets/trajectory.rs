#![no_main]
//! `swarmcam_fuzz::trajectory` under libFuzzer (`scripts/fuzz`).

libfuzzer_sys::fuzz_target!(|data: &[u8]| swarmcam_fuzz::trajectory(data));
