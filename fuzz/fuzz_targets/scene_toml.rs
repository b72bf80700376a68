#![no_main]
//! `swarmcam_fuzz::scene_toml` under libFuzzer (`scripts/fuzz`).

libfuzzer_sys::fuzz_target!(|data: &[u8]| swarmcam_fuzz::scene_toml(data));
