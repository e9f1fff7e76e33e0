//! Fuzz targets of the command line's readers (docs/reliability.md, "Fuzzing"): the probAna
//! `.ini` of `lawine ensemble --probana` and a whole avalanche directory through
//! `lawine run --check`. The readers of `lawine-io` have theirs in [`lawine_io::fuzz`]; these
//! live here because they call the cli crate. As there, each target writes its input to files
//! in a scratch folder of its thread ([`lawine_io::fuzz::scratch`]), runs with the panic catch
//! of the third-party decoders off, returns whether the input was accepted and never panics
//! on any input — that is what fuzzing checks. libFuzzer drives them from `fuzz/`
//! (`cargo fuzz run probana`, `check`), the seeded mutation harness of `cargo test` from
//! `crates/cli/tests/fuzz_harness.rs`.

use crate::ensemble::ProbAna;
use crate::RunOpts;
use lawine_dfa::Simulation;
use lawine_io::avadir::{build_scenario, read_terrain, AvaDir, Terrain};
use lawine_io::config::{ConfigBuilder, RunConfig};
use lawine_io::fuzz::{scratch, split_parts, thread_folder, RemovedOnDrop};
use lawine_io::AttrValue;
use std::cell::RefCell;
use std::path::Path;

/// The names of the targets, as `cargo fuzz run NAME` and the corpus folders `fuzz/corpus/NAME` call them.
pub const TARGETS: [&str; 2] = ["probana", "check"];

/// Runs target `name` on `data` (a name of [`TARGETS`]); `None` for an unknown name.
pub fn run(name: &str, data: &[u8]) -> Option<bool> {
    Some(match name {
        "probana" => probana(data),
        "check" => check(data),
        _ => return None,
    })
}

/// Members of a parsed probAna put through the simulation set-up (the rest are only built):
/// the first ones and the last (few, to keep the target fast: the set-up is fuzzed through the
/// `check` target too).
const MEMBERS_SET_UP: usize = 1;

/// The largest ensemble whose members the target builds (a valid larger one is only validated).
const MEMBERS_BUILT: usize = 1000;

/// The generated avalanche directory the probAna members are set up on: an inclined plane
/// of 5 m cells (100 x 60 m), a release square of 1 m with `ci95` 0.3 m and an entrainment
/// square of 0.5 m with `ci95` 0.2 m.
struct Ava {
    /// removed when the thread ends
    _dir: RemovedOnDrop,
    ava: AvaDir,
    terrain: Terrain,
    cfg: RunConfig,
}

thread_local! {
    static AVA: RefCell<Option<Ava>> = const { RefCell::new(None) };
}

fn square(x0: f64, y0: f64, s: f64) -> geo::Polygon<f64> {
    let c = |x, y| geo::Coord { x, y };
    geo::Polygon::new(
        geo::LineString(vec![c(x0, y0), c(x0 + s, y0), c(x0 + s, y0 + s), c(x0, y0 + s), c(x0, y0)]),
        vec![],
    )
}

fn make_ava() -> Ava {
    let dir = thread_folder(&std::env::temp_dir(), "lawine-fuzz-ava");
    let _ = std::fs::remove_dir_all(&dir);
    for sub in ["Inputs/REL", "Inputs/ENT"] {
        std::fs::create_dir_all(dir.join(sub)).expect("cannot create the fuzz avalanche directory");
    }
    let dem = lawine_terrain::topo::inclined(100.0, 60.0, 5.0, 30.0);
    let none = lawine_terrain::Crs::default();
    lawine_io::write_asc(&dir.join("Inputs/dem.asc"), &dem, &none).expect("cannot write the fuzz DEM");
    let attrs = |th: f64, ci: f64| {
        vec![
            ("thickness".to_string(), AttrValue::Number(th)),
            ("ci95".to_string(), AttrValue::Number(ci)),
        ]
    };
    lawine_io::write_polygons(
        &dir.join("Inputs/REL/rel.shp"),
        &[(square(15.0, 20.0, 20.0), attrs(1.0, 0.3))],
        None,
    )
    .expect("cannot write the fuzz release");
    lawine_io::write_polygons(
        &dir.join("Inputs/ENT/ent.shp"),
        &[(square(50.0, 15.0, 30.0), attrs(0.5, 0.2))],
        None,
    )
    .expect("cannot write the fuzz entrainment");
    let cfg = ConfigBuilder::new()
        .set("sim_type_list = [\"null\", \"ent\"]")
        .and_then(|b| b.build())
        .expect("the fuzz base configuration is valid");
    let ava = AvaDir::discover(&dir).expect("the fuzz avalanche directory is valid");
    let terrain = read_terrain(&ava.dem, &cfg.params).expect("the fuzz DEM is valid");
    Ava {
        _dir: RemovedOnDrop(dir),
        ava,
        terrain,
        cfg,
    }
}

/// probAna settings: `data` as `probAnaCfg.ini` read by [`ProbAna::from_ini`]; when it
/// parses, [`ProbAna::validate`] and, for at most 1 000 members, [`ProbAna::members`] on a
/// generated configuration, and
/// the first members and the last set up as `lawine ensemble` sets them up (release and
/// entrainment thickness varied per feature, process inputs, particles created) on a
/// generated avalanche directory. True when every step accepted it.
pub fn probana(data: &[u8]) -> bool {
    let d = scratch();
    let p = d.join("probAnaCfg.ini");
    std::fs::write(&p, data).expect("cannot write a fuzz input file");
    let Ok(pa) = ProbAna::from_ini(&p) else { return false };
    if pa.validate().is_err() {
        return false;
    }
    // building the members is work linear in their number; up to 10 000 are valid, beyond the
    // target's 1 s for an input: larger ensembles are only validated
    let asked = match pa.sampling_strategy {
        1 => pa.n_sample,
        _ => pa
            .number_of_steps
            .iter()
            .map(|s| s.trim().parse::<usize>().unwrap_or(0))
            .fold(0, usize::saturating_add),
    };
    if asked > MEMBERS_BUILT {
        return true;
    }
    AVA.with(|a| {
        let mut a = a.borrow_mut();
        let a = a.get_or_insert_with(make_ava);
        let Ok(members) = pa.members(&a.cfg) else { return false };
        let n = members.len();
        let rel = &a.ava.rel[0];
        let types = a.cfg.sim_types.clone();
        let mut ok = true;
        for m in members
            .iter()
            .enumerate()
            .filter(|(k, _)| *k < MEMBERS_SET_UP || *k + 1 == n)
            .map(|(_, m)| m)
        {
            let mp = &m.cfg.params;
            let r = (|| -> anyhow::Result<()> {
                let (mut sc, _) = build_scenario(&a.ava.dem, &a.terrain, rel, mp)?;
                crate::vary::vary_release(&mut sc, &a.ava, &a.terrain, rel, mp, &m.th)?;
                let inputs = lawine_io::processes::load_inputs(&a.ava, &a.terrain, &types, mp)?;
                for ty in &types {
                    let mut sc = lawine_io::processes::scenario_for(&sc, &inputs, ty, rel)?;
                    crate::vary::vary_processes(&mut sc, &a.ava, &a.terrain, mp, &m.th)?;
                    Simulation::new(sc)?;
                }
                Ok(())
            })();
            ok &= r.is_ok();
        }
        ok
    })
}

fn put(path: &Path, data: &[u8]) {
    if !data.is_empty() {
        std::fs::write(path, data).expect("cannot write a fuzz input file");
    }
}

/// A whole avalanche directory through `lawine run --check` ([`crate::check::check_dir`]:
/// every input read and validated, each release scenario assembled and its particles created
/// for every simulation type, every variation member built). `data` is `dem SEP rel.shp SEP
/// rel.shx SEP rel.dbf SEP rel.prj SEP lawine.toml SEP ent.shp SEP ent.shx SEP ent.dbf SEP
/// res.shp SEP res.shx SEP res.dbf SEP x_com1DFACfg.ini` ([`lawine_io::fuzz::SEP`]; the DEM is
/// a GeoTIFF when it starts with `II` or `MM`, else an ESRI ASCII grid; an empty part: no
/// such file; the `.ini` is given as `--ini`). True when the check found no problem.
pub fn check(data: &[u8]) -> bool {
    let d = scratch();
    let parts = split_parts(data, 13);
    let inputs = d.join("Inputs");
    for sub in ["REL", "ENT", "RES"] {
        std::fs::create_dir_all(inputs.join(sub)).expect("cannot create the fuzz Inputs folder");
    }
    let dem = if parts[0].starts_with(b"II") || parts[0].starts_with(b"MM") {
        "dem.tif"
    } else {
        "dem.asc"
    };
    put(&inputs.join(dem), parts[0]);
    let files = [
        "REL/rel.shp",
        "REL/rel.shx",
        "REL/rel.dbf",
        "REL/rel.prj",
        "../lawine.toml",
        "ENT/ent.shp",
        "ENT/ent.shx",
        "ENT/ent.dbf",
        "RES/res.shp",
        "RES/res.shx",
        "RES/res.dbf",
    ];
    for (f, part) in files.iter().zip(&parts[1..12]) {
        put(&inputs.join(f), part);
    }
    let mut opts = RunOpts {
        quiet: true,
        no_report: true,
        ..Default::default()
    };
    if !parts[12].is_empty() {
        let ini = d.join("x_com1DFACfg.ini");
        put(&ini, parts[12]);
        opts.ini = Some(ini);
    }
    crate::check::check_dir(&d, &opts).problems.is_empty()
}
