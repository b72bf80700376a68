#![no_main]
//! `swarmcam_fuzz::require_expr` under libFuzzer (`scripts/fuzz`).

libfuzzer_sys::fuzz_target!(|data: &[u8]| swarmcam_fuzz::require_expr(data));
