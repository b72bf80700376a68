#![no_main]
//! `swarmcam_fuzz::detect_image` under libFuzzer (`scripts/fuzz`).

libfuzzer_sys::fuzz_target!(|data: &[u8]| swarmcam_fuzz::detect_image(data));
