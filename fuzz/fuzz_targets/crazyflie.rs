//! The Crazyflie decoders (commands, setpoints, memory writes, trajectory images) on arbitrary bytes.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| stlc_tests::entry::crazyflie(data));
