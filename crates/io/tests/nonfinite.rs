//! No value that is not a finite number reaches a raster or a log (issue 17 item 3): forced
//! into a real result, it makes the writer refuse with a one-line error naming the file and the
//! cell, and nothing is written.

use lawine_dfa::{Params, Scenario, Simulation};
use lawine_terrain::{topo, Crs, Mesh};

fn result() -> (lawine_dfa::SimResult, lawine_terrain::GridGeom) {
    let dem = topo::inclined(600.0, 200.0, 5.0, 30.0);
    let rel = topo::disc_release(&dem, 100.0, 100.0, 25.0, 1.0);
    let p = Params {
        t_end: 5.0,
        ..Params::default()
    };
    let r = Simulation::new(Scenario::null(Mesh::new(&dem), rel, p)).unwrap().run(|_| {});
    (r, dem.geom.clone())
}

#[test]
fn a_nan_in_a_peak_field_is_refused_and_nothing_is_written() {
    let (mut r, g) = result();
    let k = r.fields.reached().iter().position(|&x| x).expect("the flow reached a cell");
    r.fields.pfv[k] = f64::NAN;
    let d = tempfile::tempdir().unwrap();
    let e = lawine_io::output::write_peak_files(d.path(), "sim", "asc", &g, &Crs::default(), &r, false).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("sim_pfv.asc") && msg.contains("not a finite number") && msg.contains("cell (column"),
        "{msg}"
    );
    assert_eq!(msg.lines().count(), 1);
    let written = std::fs::read_dir(d.path().join("peakFiles")).map(|r| r.count()).unwrap_or(0);
    assert_eq!(written, 0, "a peak file was written");
    // an infinity too
    r.fields.pfv[k] = 1.0;
    r.fields.ppr[k] = f64::INFINITY;
    assert!(lawine_io::output::write_peak_files(d.path(), "sim", "asc", &g, &Crs::default(), &r, false).is_err());
}

#[test]
fn a_nan_in_the_mass_log_is_refused_and_nothing_is_written() {
    let (mut r, _) = result();
    r.mass_log[3].current = f64::NAN;
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("mass_sim.txt");
    let e = lawine_io::output::write_mass_log(&p, &r).unwrap_err();
    assert!(e.to_string().contains("mass log at t ="), "{e}");
    assert!(!p.exists());
}
