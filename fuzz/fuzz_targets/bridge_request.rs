#![no_main]
//! `swarmcam_fuzz::bridge_request` under libFuzzer (`scripts/fuzz`).

libfuzzer_sys::fuzz_target!(|data: &[u8]| swarmcam_fuzz::bridge_request(data));
