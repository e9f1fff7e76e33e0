//! Inputs that once crashed lawine (docs/reliability.md, "Crashes found and
//! fixed"), kept as files in `tests/data/regressions/` and run through the
//! fuzz targets that take them: each must now be a clear error.

use std::path::Path;

fn input(name: &str) -> Vec<u8> {
    std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/regressions").join(name)).unwrap()
}

/// `mesh_cell_size = 0.01` on a DEM of 5 m cells: the DEM was resampled onto a grid of
/// 5.7e7 x 3.8e5... cells and the process aborted (memory allocation failed).
/// Now `read_terrain` refuses the grid before allocating it.
#[test]
fn avadir_mesh_cell_size_0_01_is_refused_not_aborted() {
    assert!(!lawine_io::fuzz::avadir(&input("avadir_mesh_cell_size_0.01")));
    let dem = std::env::temp_dir().join(format!("lawine-regression-{}.asc", std::process::id()));
    std::fs::write(&dem, lawine_io::fuzz::split_parts(&input("avadir_mesh_cell_size_0.01"), 6)[0]).unwrap();
    let p = lawine_dfa::Params {
        mesh_cell_size: 0.01,
        ..Default::default()
    };
    let e = lawine_io::avadir::read_terrain(&dem, &p).unwrap_err().to_string();
    let _ = std::fs::remove_file(&dem);
    assert!(
        e.contains("computational grid would have") && e.contains("mesh_cell_size") && !e.contains('\n'),
        "{e}"
    );
}

/// A DEM of 1 000 km cells (a unit error): resampled to the 5 m mesh it aborted the
/// process the same way. Now refused by the cell-size bound.
#[test]
fn avadir_dem_cellsize_1e6_is_refused_not_aborted() {
    assert!(!lawine_io::fuzz::avadir(&input("avadir_cellsize_1e6")));
    assert!(lawine_io::fuzz::asc(
        lawine_io::fuzz::split_parts(&input("avadir_cellsize_1e6"), 6)[0]
    ));
}
