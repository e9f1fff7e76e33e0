#![no_main]
//! `cargo fuzz run avadir`: lawine_io::fuzz::avadir (docs/reliability.md).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = lawine_io::fuzz::avadir(data);
});
