#![no_main]
//! `cargo fuzz run toml`: lawine_io::fuzz::toml (docs/reliability.md).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = lawine_io::fuzz::toml(data);
});
