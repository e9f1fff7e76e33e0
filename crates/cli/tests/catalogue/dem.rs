//! Bad-input classes of the DEM.

use super::inputs::*;
use super::Case;
use std::path::Path;

pub(crate) fn cases() -> Vec<Case> {
    vec![
        case!(
            "DEM that is not text",
            |d, r| {
                write(&d.join("Inputs/dem.asc"), b"\x00\xff\xfe binary");
                quiet()
            },
            ["dem.asc", "not a text file"]
        ),
        case!(
            "DEM header key missing",
            |d, r| {
                replace_dem_text(d, &asc_text("ncols 10\nnrows 10\nxllcorner 0\nyllcorner 0\n", 10, 10));
                quiet()
            },
            ["dem.asc", "cellsize", "missing"]
        ),
        case!(
            "unknown DEM header key",
            |d, r| {
                replace_dem_text(
                    d,
                    &asc_text("ncols 10\nnrows 10\nxllcorner 0\nyllcorner 0\ncellsize 5\nfoo 1\n", 10, 10),
                );
                quiet()
            },
            ["dem.asc", "unknown header key 'foo'"]
        ),
        case!(
            "DEM header count not a whole number",
            |d, r| {
                replace_dem_text(d, &asc_text("ncols -3\nnrows 10\nxllcorner 0\nyllcorner 0\ncellsize 5\n", 10, 10));
                quiet()
            },
            ["dem.asc", "ncols must be a positive whole number"]
        ),
        case!(
            "DEM with fewer values than the header says",
            |d, r| {
                let t = std::fs::read_to_string(d.join("Inputs/dem.asc")).unwrap();
                replace_dem_text(d, &t[..t.len() / 2]);
                quiet()
            },
            ["dem.asc"]
        ),
        case!(
            "DEM value that is not a number",
            |d, r| {
                let mut t = asc_text("ncols 10\nnrows 10\nxllcorner 0\nyllcorner 0\ncellsize 5\n", 10, 10);
                t = t.replacen("100 100", "100 abc", 1);
                replace_dem_text(d, &t);
                quiet()
            },
            ["dem.asc", "abc"]
        ),
        case!(
            "DEM header claiming 10^12 cells",
            |d, r| {
                replace_dem_text(
                    d,
                    &asc_text("ncols 1000000\nnrows 1000000\nxllcorner 0\nyllcorner 0\ncellsize 5\n", 1, 10),
                );
                quiet()
            },
            ["dem.asc"]
        ),
        case!(
            "corrupt GeoTIFF",
            |d, r| {
                std::fs::remove_file(d.join("Inputs/dem.asc")).unwrap();
                write(&d.join("Inputs/dem.tif"), b"II*\0garbage that is not a tiff");
                quiet()
            },
            ["dem.tif"]
        ),
        case!(
            "DEM of nodata only",
            |d, r| {
                replace_dem_text(
                    d,
                    &asc_text(
                        "ncols 10\nnrows 10\nxllcorner 0\nyllcorner 0\ncellsize 5\nNODATA_value 100\n",
                        10,
                        10,
                    ),
                );
                quiet()
            },
            ["dem.asc", "only nodata"]
        ),
        case!(
            "DEM smaller than 3 x 3 cells",
            |d, r| {
                replace_dem_text(d, &asc_text("ncols 2\nnrows 10\nxllcorner 0\nyllcorner 0\ncellsize 5\n", 10, 2));
                quiet()
            },
            ["dem.asc", "at least 3 x 3"]
        ),
        case!(
            "elevation spike (1e30)",
            |d, r| {
                let mut g = dem();
                let k = g.geom.idx(7, 20);
                g.data[k] = 1e30;
                write_dem(d, &g);
                quiet()
            },
            ["dem.asc", "elevation 1e30 m", "column 8", "-500..9000 m"]
        ),
        case!(
            "elevation below -500 m",
            |d, r| {
                let mut g = dem();
                g.data[0] = -11000.0;
                write_dem(d, &g);
                quiet()
            },
            ["dem.asc", "elevation -11000 m", "row 31, column 1", "-500..9000 m"]
        ),
        case!(
            "DEM cell size below 0.1 m",
            |d, r| {
                replace_dem_text(
                    d,
                    &asc_text("ncols 10\nnrows 10\nxllcorner 0\nyllcorner 0\ncellsize 0.05\n", 10, 10),
                );
                quiet()
            },
            ["dem.asc", "cell size 0.05 m", "0.1..100 m"]
        ),
        case!(
            "DEM cell size above 100 m",
            |d, r| {
                replace_dem_text(d, &asc_text("ncols 10\nnrows 10\nxllcorner 0\nyllcorner 0\ncellsize 250\n", 10, 10));
                quiet()
            },
            ["dem.asc", "cell size 250 m", "0.1..100 m"]
        ),
        case!(
            "computational grid too large",
            |d, r| set(&["mesh_cell_size=0.01"]),
            ["dem.asc", "computational grid would have", "mesh_cell_size"]
        ),
    ]
}
