#![no_main]
//! `swarmcam_fuzz::odometry` under libFuzzer (`scripts/fuzz`).

libfuzzer_sys::fuzz_target!(|data: &[u8]| swarmcam_fuzz::odometry(data));
