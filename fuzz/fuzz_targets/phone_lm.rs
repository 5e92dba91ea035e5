#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| mouthpiece_fuzz::phone_lm(data));
