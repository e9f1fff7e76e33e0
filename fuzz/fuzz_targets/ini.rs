#![no_main]
//! `cargo fuzz run ini`: lawine_io::fuzz::ini (docs/reliability.md).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = lawine_io::fuzz::ini(data);
});
