#![no_main]
//! `swarmcam_fuzz::detections_jsonl` under libFuzzer (`scripts/fuzz`).

libfuzzer_sys::fuzz_target!(|data: &[u8]| swarmcam_fuzz::detections_jsonl(data));
