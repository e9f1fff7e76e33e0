//! Bad-input classes of the avalanche directory.

use super::inputs::*;
use super::Case;
use std::path::Path;

pub(crate) fn cases() -> Vec<Case> {
    vec![
        case!(
            "no Inputs folder",
            |d, r| {
                std::fs::remove_dir_all(d.join("Inputs")).unwrap();
                quiet()
            },
            ["not an avalanche directory", "lawine init"]
        ),
        case!(
            "no DEM",
            |d, r| {
                std::fs::remove_file(d.join("Inputs/dem.asc")).unwrap();
                quiet()
            },
            ["Inputs", "no DEM found"]
        ),
        case!(
            "two DEMs",
            |d, r| {
                std::fs::copy(d.join("Inputs/dem.asc"), d.join("Inputs/dem2.asc")).unwrap();
                quiet()
            },
            ["2 DEMs", "exactly one"]
        ),
        case!(
            "no release shapefile",
            |d, r| {
                for f in std::fs::read_dir(d.join("Inputs/REL")).unwrap() {
                    std::fs::remove_file(f.unwrap().path()).unwrap();
                }
                quiet()
            },
            ["REL", "no release shapefile"]
        ),
        case!(
            "release shapefiles and rasters mixed",
            |d, r| {
                std::fs::copy(d.join("Inputs/dem.asc"), d.join("Inputs/REL/relth.asc")).unwrap();
                quiet()
            },
            ["REL", "both release shapefiles and release rasters"]
        ),
        case!(
            "sim type ent without entrainment file",
            |d, r| set(&["sim_type_list=[\"ent\"]"]),
            ["ENT", "needs an entrainment shapefile"]
        ),
        case!(
            "sim type res without resistance file",
            |d, r| set(&["sim_type_list=[\"res\"]"]),
            ["RES", "needs a resistance shapefile"]
        ),
        case!(
            "DEM symlinked from outside",
            |d, r| {
                std::fs::rename(d.join("Inputs/dem.asc"), r.join("outside.asc")).unwrap();
                std::os::unix::fs::symlink(r.join("outside.asc"), d.join("Inputs/dem.asc")).unwrap();
                quiet()
            },
            ["dem.asc", "points outside the avalanche directory", "outside.asc"]
        ),
        case!(
            "input folder symlinked from outside",
            |d, r| {
                std::fs::rename(d.join("Inputs/REL"), r.join("REL_elsewhere")).unwrap();
                std::os::unix::fs::symlink(r.join("REL_elsewhere"), d.join("Inputs/REL")).unwrap();
                quiet()
            },
            ["REL", "points outside the avalanche directory"]
        ),
        case!(
            "sidecar file symlinked from outside",
            |d, r| {
                std::fs::rename(d.join("Inputs/REL/rel.dbf"), r.join("rel.dbf")).unwrap();
                std::os::unix::fs::symlink(r.join("rel.dbf"), d.join("Inputs/REL/rel.dbf")).unwrap();
                quiet()
            },
            ["rel.dbf", "points outside the avalanche directory"]
        ),
        case!(
            "dangling symlink out of Inputs",
            |d, r| {
                std::os::unix::fs::symlink("/nonexistent/lawine/dem.tif", d.join("Inputs/ghost.tif")).unwrap();
                quiet()
            },
            ["ghost.tif", "points outside the avalanche directory"]
        ),
    ]
}
