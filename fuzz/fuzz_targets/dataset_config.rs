#![no_main]
//! `swarmcam_fuzz::dataset_config` under libFuzzer (`scripts/fuzz`).

libfuzzer_sys::fuzz_target!(|data: &[u8]| swarmcam_fuzz::dataset_config(data));
