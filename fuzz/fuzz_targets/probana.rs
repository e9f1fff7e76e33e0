#![no_main]
//! `cargo fuzz run probana`: lawine::fuzz::probana (docs/reliability.md).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = lawine::fuzz::probana(data);
});
