#![no_main]
//! `cargo fuzz run asc`: lawine_io::fuzz::asc (docs/reliability.md).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = lawine_io::fuzz::asc(data);
});
