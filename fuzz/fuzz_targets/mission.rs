//! The mission front end (parse, check, elaborate, passes, evaluation) on arbitrary bytes.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| stlc_tests::entry::mission(data));
