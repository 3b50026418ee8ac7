//! The starts-file reader of `stlc plan --starts` on arbitrary bytes.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| stlc_tests::entry::starts(data));
