#![no_main]
//! `cargo fuzz run shp`: lawine_io::fuzz::shp (docs/reliability.md).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = lawine_io::fuzz::shp(data);
});
