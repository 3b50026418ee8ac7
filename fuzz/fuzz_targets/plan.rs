//! The plan-file reader of `stlc export` and `stlc fly` on arbitrary bytes, with the scripts built from what it accepts.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| stlc_tests::entry::plan(data));
