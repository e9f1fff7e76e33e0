#![no_main]
//! `cargo fuzz run tif`: lawine_io::fuzz::tif (docs/reliability.md).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = lawine_io::fuzz::tif(data);
});
