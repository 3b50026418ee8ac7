//! The CSV trace reader of `stlc eval` on arbitrary bytes (the first byte picks fleet size and period).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| stlc_tests::entry::trace(data));
