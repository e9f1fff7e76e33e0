//! Fuzz targets: one function per reader, each taking arbitrary bytes
//! (docs/reliability.md, "Fuzzing").
//!
//! The same functions are driven by libFuzzer (`fuzz/`, `cargo fuzz run
//! <target>`) and by the seeded mutation harness of `cargo test`
//! (`crates/io/tests/fuzz_harness.rs`). Each writes its input to files in a
//! scratch folder of its own thread (the readers take paths, as lawine uses
//! them) and calls the reader with the panic catch of the third-party
//! decoders switched off, so that any panic is seen. A target returns
//! whether the input was accepted; it never panics on any input — that is
//! what fuzzing checks.

use crate::avadir::{build_scenario, read_terrain, AvaDir};
use crate::config::ConfigBuilder;
use crate::error::CATCH_PANICS;
use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Separator of the parts of a multi-file input (shapefile, avalanche directory).
pub const SEP: &[u8] = b"@@LAWINE@@";

/// The names of the targets, as `cargo fuzz run NAME` and the corpus folders `fuzz/corpus/NAME` call them.
pub const TARGETS: [&str; 6] = ["asc", "tif", "shp", "toml", "ini", "avadir"];

/// Runs target `name` on `data` (a name of [`TARGETS`]); `None` for an unknown name.
pub fn run(name: &str, data: &[u8]) -> Option<bool> {
    Some(match name {
        "asc" => asc(data),
        "tif" => tif(data),
        "shp" => shp(data),
        "toml" => toml(data),
        "ini" => ini(data),
        "avadir" => avadir(data),
        _ => return None,
    })
}

/// A folder that is removed with everything in it when the value is dropped (a thread's
/// scratch folder at the thread's end), so that test runs leave nothing in `/dev/shm` or the
/// temporary folder.
#[derive(Debug)]
pub struct RemovedOnDrop(pub PathBuf);

impl Drop for RemovedOnDrop {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

thread_local! {
    static SCRATCH: RefCell<Option<RemovedOnDrop>> = const { RefCell::new(None) };
}

/// A folder name of this process and thread under `base`: `base/PREFIX-PID-ThreadIdN`.
pub fn thread_folder(base: &Path, prefix: &str) -> PathBuf {
    base.join(format!("{prefix}-{}-{:?}", std::process::id(), std::thread::current().id()).replace(['(', ')'], ""))
}

/// An empty scratch folder of this thread (made once, emptied on each call, removed when the
/// thread ends; under `/dev/shm` where it exists), with the decoders' panic catch switched off
/// for this thread.
pub fn scratch() -> PathBuf {
    CATCH_PANICS.with(|c| c.set(false));
    let d = SCRATCH.with(|s| {
        s.borrow_mut()
            .get_or_insert_with(|| {
                let base = if Path::new("/dev/shm").is_dir() {
                    PathBuf::from("/dev/shm")
                } else {
                    std::env::temp_dir()
                };
                RemovedOnDrop(thread_folder(&base, "lawine-fuzz"))
            })
            .0
            .clone()
    });
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("cannot create the fuzz scratch folder");
    d
}

/// The parts of `data` between [`SEP`]s; missing parts are empty.
pub fn split_parts(data: &[u8], n: usize) -> Vec<&[u8]> {
    let mut out = Vec::with_capacity(n);
    let mut rest = data;
    while out.len() + 1 < n {
        match rest.windows(SEP.len()).position(|w| w == SEP) {
            Some(i) => {
                out.push(&rest[..i]);
                rest = &rest[i + SEP.len()..];
            }
            None => break,
        }
    }
    out.push(rest);
    while out.len() < n {
        out.push(&[]);
    }
    out
}

/// Joins parts with [`SEP`] (to build seeds of the multi-file targets).
pub fn join_parts(parts: &[&[u8]]) -> Vec<u8> {
    let mut v = vec![];
    for (k, p) in parts.iter().enumerate() {
        if k > 0 {
            v.extend_from_slice(SEP);
        }
        v.extend_from_slice(p);
    }
    v
}

fn put(path: &Path, data: &[u8]) {
    std::fs::write(path, data).expect("cannot write a fuzz input file");
}

/// ESRI ASCII grid: [`crate::read_asc`] on `data` as `dem.asc`.
pub fn asc(data: &[u8]) -> bool {
    let d = scratch();
    let p = d.join("dem.asc");
    put(&p, data);
    crate::read_asc(&p).is_ok()
}

/// GeoTIFF: [`crate::read_tif`] on `data` as `dem.tif`.
pub fn tif(data: &[u8]) -> bool {
    let d = scratch();
    let p = d.join("dem.tif");
    put(&p, data);
    crate::read_tif(&p).is_ok()
}

/// Shapefile: `data` is `shp SEP shx SEP dbf SEP prj` (an empty part: no such
/// file); read as polygons, lines and points.
pub fn shp(data: &[u8]) -> bool {
    let d = scratch();
    let parts = split_parts(data, 4);
    let p = d.join("rel.shp");
    put(&p, parts[0]);
    for (ext, part) in [("shx", parts[1]), ("dbf", parts[2]), ("prj", parts[3])] {
        if !part.is_empty() {
            put(&p.with_extension(ext), part);
        }
    }
    let a = crate::read_polygons(&p).is_ok();
    let b = crate::read_lines(&p).is_ok();
    let c = crate::read_points(&p).is_ok();
    a || b || c
}

/// TOML configuration: `data` as `lawine.toml` merged and built, then its
/// lines as `--set KEY=VALUE`s up to the first refused one (8 at most), built.
pub fn toml(data: &[u8]) -> bool {
    let d = scratch();
    let p = d.join("lawine.toml");
    put(&p, data);
    let ok = ConfigBuilder::new().toml_file(&p).and_then(|b| b.build()).is_ok();
    let text = String::from_utf8_lossy(data);
    let mut b = Some(ConfigBuilder::new());
    for line in text.lines().take(8) {
        b = b.and_then(|b| b.set(line).ok());
    }
    if let Some(b) = b {
        let _ = b.build();
    }
    ok
}

/// com1DFA `.ini` overrides: `data` as `x_com1DFACfg.ini`, merged and built.
pub fn ini(data: &[u8]) -> bool {
    let d = scratch();
    let p = d.join("x_com1DFACfg.ini");
    put(&p, data);
    ConfigBuilder::new().ini_file(&p).and_then(|b| b.build()).is_ok()
}

/// A whole avalanche directory: `data` is `dem SEP shp SEP shx SEP dbf SEP prj
/// SEP lawine.toml` (the DEM is a GeoTIFF when it starts with `II` or `MM`,
/// else an ESRI ASCII grid; an empty part: no such file). Goes the way of
/// `lawine run` up to the assembled scenario: the configuration, the
/// directory, the DEM onto the computational grid, each release.
pub fn avadir(data: &[u8]) -> bool {
    let d = scratch();
    let parts = split_parts(data, 6);
    let inputs = d.join("Inputs");
    std::fs::create_dir_all(inputs.join("REL")).expect("cannot create the fuzz Inputs folder");
    let dem_name = if parts[0].starts_with(b"II") || parts[0].starts_with(b"MM") {
        "dem.tif"
    } else {
        "dem.asc"
    };
    if !parts[0].is_empty() {
        put(&inputs.join(dem_name), parts[0]);
    }
    let rel = inputs.join("REL/rel.shp");
    if !parts[1].is_empty() {
        put(&rel, parts[1]);
    }
    for (ext, part) in [("shx", parts[2]), ("dbf", parts[3]), ("prj", parts[4])] {
        if !part.is_empty() {
            put(&rel.with_extension(ext), part);
        }
    }
    let mut b = ConfigBuilder::new();
    if !parts[5].is_empty() {
        let t = d.join("lawine.toml");
        put(&t, parts[5]);
        b = match b.toml_file(&t) {
            Ok(b) => b,
            Err(_) => return false,
        };
    }
    let Ok(cfg) = b.build() else { return false };
    let Ok(ava) = AvaDir::discover(&d) else { return false };
    let Ok(terrain) = read_terrain(&ava.dem, &cfg.params) else {
        return false;
    };
    let Ok(rels) = ava.releases(&cfg.release_scenarios) else {
        return false;
    };
    let mut ok = true;
    for r in &rels {
        ok &= build_scenario(&ava.dem, &terrain, r, &cfg.params).is_ok();
        ok &= crate::avadir::release_slope_warnings(r, &terrain, &cfg.params).is_ok();
    }
    ok
}

// ---- the seeded mutation harness of `cargo test` ----

/// The seeds of a corpus folder, sorted by name.
fn seeds(corpus: &Path, target: &str) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(corpus)
        .unwrap_or_else(|e| panic!("fuzz/corpus/{target}: {e}"))
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.is_file())
        .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap()))
        .collect();
    v.sort();
    assert!(!v.is_empty(), "fuzz/corpus/{target} is empty");
    v
}

/// xorshift64*: deterministic, no dependency.
struct Rng(u64);
impl Rng {
    fn new(seed: &str) -> Self {
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        for b in seed.bytes() {
            h = (h ^ b as u64).wrapping_mul(0x100_0000_01b3);
        }
        Rng(h | 1)
    }
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

const INTERESTING: &[&[u8]] = &[
    b"0",
    b"-1",
    b"1e30",
    b"-1e308",
    b"nan",
    b"inf",
    b"99999999999",
    b"\xff\xff\xff\xff",
    b"\x00\x00\x00\x00",
    b"\x7f\xff\xff\xff",
    b"\x80\x00\x00\x00",
    b"=",
    b"[",
    b"]",
    b"\"",
    b"\n",
    b" ",
    b".",
    b"@@LAWINE@@",
];

/// One to four stacked mutations of `data` (bit flip, byte set, insert,
/// delete, duplicate, interesting token, splice with another seed, truncate).
fn mutate(rng: &mut Rng, data: &[u8], other: &[u8]) -> Vec<u8> {
    let mut v = data.to_vec();
    for _ in 0..1 + rng.below(4) {
        let n = v.len();
        match rng.below(8) {
            0 if n > 0 => {
                let i = rng.below(n);
                v[i] ^= 1 << rng.below(8);
            }
            1 if n > 0 => {
                let i = rng.below(n);
                v[i] = rng.next() as u8;
            }
            2 => {
                let i = rng.below(n + 1);
                let k = 1 + rng.below(8);
                for _ in 0..k {
                    v.insert(i, rng.next() as u8);
                }
            }
            3 if n > 0 => {
                let i = rng.below(n);
                let k = 1 + rng.below((n - i).min(64));
                v.drain(i..i + k);
            }
            4 if n > 0 => {
                let i = rng.below(n);
                let k = 1 + rng.below((n - i).min(256));
                let chunk = v[i..i + k].to_vec();
                let at = rng.below(v.len() + 1);
                v.splice(at..at, chunk);
            }
            5 => {
                let t = INTERESTING[rng.below(INTERESTING.len())];
                let i = rng.below(n + 1);
                let k = rng.below((n - i).min(t.len()) + 1);
                v.splice(i..i + k, t.iter().copied());
            }
            6 if !other.is_empty() => {
                let i = rng.below(n + 1);
                let j = rng.below(other.len());
                v.truncate(i);
                v.extend_from_slice(&other[j..]);
            }
            7 if n > 0 => v.truncate(rng.below(n)),
            _ => {}
        }
        v.truncate(65536);
    }
    v
}

/// The short fuzz run of `cargo test`: `n` deterministic seeded mutations (one to four
/// stacked bit flips, byte sets, inserts, deletes, duplicated chunks, interesting tokens,
/// splices of two seeds, truncations; at most 64 kB) of the seeds in the folder `corpus`,
/// each given to `run`. Panics (for the test to fail) when `run` panics, naming the seed and
/// the mutation and leaving the input in the temporary folder, when an input takes 1 s or
/// more, or when a seed named `seed_ok_*` is not accepted (`run` returns false).
pub fn mutation_harness(corpus: &Path, target: &str, n: usize, run: &dyn Fn(&[u8]) -> bool) {
    let seeds = seeds(corpus, target);
    for (name, s) in &seeds {
        let ok = run(s);
        if name.starts_with("seed_ok_") {
            assert!(ok, "fuzz/corpus/{target}/{name} is a valid input and must be accepted");
        }
    }
    let mut rng = Rng::new(target);
    let t0 = Instant::now();
    let mut slowest = (Duration::ZERO, 0);
    for k in 0..n {
        let a = rng.below(seeds.len());
        let b = rng.below(seeds.len());
        let input = mutate(&mut rng, &seeds[a].1, &seeds[b].1);
        let t = Instant::now();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run(&input)));
        if r.is_err() {
            let dump = std::env::temp_dir().join(format!("lawine-fuzz-{target}-crash-{k}"));
            let _ = std::fs::write(&dump, &input);
            panic!(
                "target {target} panicked on mutation {k} of {} (input in {})",
                seeds[a].0,
                dump.display()
            );
        }
        slowest = slowest.max((t.elapsed(), k));
    }
    eprintln!(
        "fuzz harness {target}: {n} mutations of {} seeds in {:.2} s, slowest {:.1} ms (mutation {})",
        seeds.len(),
        t0.elapsed().as_secs_f64(),
        slowest.0.as_secs_f64() * 1e3,
        slowest.1
    );
    assert!(
        slowest.0 < Duration::from_secs(1),
        "target {target}: mutation {} took {:?}",
        slowest.1,
        slowest.0
    );
}
