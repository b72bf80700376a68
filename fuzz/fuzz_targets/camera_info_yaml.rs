#![no_main]
//! `swarmcam_fuzz::camera_info_yaml` under libFuzzer (`scripts/fuzz`).

libfuzzer_sys::fuzz_target!(|data: &[u8]| swarmcam_fuzz::camera_info_yaml(data));
