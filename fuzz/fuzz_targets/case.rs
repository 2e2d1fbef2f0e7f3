#![no_main]
#[path = "../../crates/meshless/tests/suite/fuzz_harness/mod.rs"]
mod harness;
libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::case(data));
