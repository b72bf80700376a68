#![no_main]
//! `swarmcam_fuzz::labels_json` under libFuzzer (`scripts/fuzz`).

libfuzzer_sys::fuzz_target!(|data: &[u8]| swarmcam_fuzz::labels_json(data));
