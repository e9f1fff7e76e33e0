#![no_main]
//! `cargo fuzz run check`: lawine::fuzz::check (docs/reliability.md).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = lawine::fuzz::check(data);
});
