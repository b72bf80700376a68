#![no_main]
//! `swarmcam_fuzz::rover_commands` under libFuzzer (`scripts/fuzz`).

libfuzzer_sys::fuzz_target!(|data: &[u8]| swarmcam_fuzz::rover_commands(data));
