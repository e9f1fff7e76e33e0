//! lawine-io: reading and writing the files of an avalanche directory.
//!
//! Crate arrows (docs/design.md, "Crate arrows"): lawine-io depends on
//! `lawine-terrain` (rasters, georeferencing) and `lawine-dfa` (it assembles
//! the solver's `Scenario` and `Params`), nothing else of ours. The solvers
//! (`lawine-terrain`, `lawine-dfa`, the coming powder-snow crate `lawine-psa`
//! and the crate coupling dfa and psa) must never depend on it: they never
//! touch files. `lawine-analysis` does not use it either; the cli does.
//!
//! * rasters: ESRI ASCII grids ([`asc`]) and GeoTIFF ([`geotiff`]), into
//!   [`Raster<f64>`] with row 0 at the south and `xll`/`yll` the centre of
//!   the lower-left cell; missing values are NaN. The CRS is carried through
//!   unchanged ([`Crs`]: `.prj` text and/or raw GeoKeys).
//! * shapefiles ([`shp`]): polygons, lines and points with their `.dbf`
//!   attributes and `.prj` text.
//! * every writer is atomic ([`atomic`]): temp file, fsync, rename.
//!
//! No input file can make these functions panic; every error is an
//! [`IoError`] naming the file, what is wrong and what to do.

#![warn(missing_docs)]

pub mod asc;
pub mod atomic;
pub mod attr;
pub mod avadir;
pub mod cloud_output;
pub mod config;
pub mod error;
pub mod fuzz;
pub mod geotiff;
mod ini_keys;
pub mod input_error;
pub mod output;
pub mod plausibility;
pub mod processes;
pub mod shp;
pub mod shp_write;
pub mod variation;

use std::path::Path;

pub use asc::{read_asc, write_asc};
pub use atomic::{write_atomic, write_atomic_with};
pub use error::IoError;
pub use geotiff::{read_tif, write_tif, write_tif_as, TifSampleFormat};
pub use lawine_terrain::{Crs, GeoKeys, GridGeom, Raster};
pub use shp::{read_lines, read_points, read_polygons, AttrValue, LineFeature, PointFeature, PolygonFeature};
pub use shp_write::{write_lines, write_multipolygons, write_points, write_polygons};

/// Raster file formats known to [`read_raster`] / [`write_raster`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RasterFormat {
    /// ESRI ASCII grid (`.asc`)
    Asc,
    /// GeoTIFF (`.tif`, `.tiff`)
    Tif,
}

impl RasterFormat {
    /// The format named by the extension of `path` (case-insensitive).
    pub fn from_path(path: &Path) -> Result<Self, IoError> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "asc" => Ok(RasterFormat::Asc),
            "tif" | "tiff" => Ok(RasterFormat::Tif),
            _ => Err(IoError::UnknownExtension {
                path: path.to_path_buf(),
                ext,
            }),
        }
    }
}

/// Reads a raster, choosing the format by extension (`.asc`, `.tif`,
/// `.tiff`, any case).
pub fn read_raster(path: &Path) -> Result<(Raster<f64>, Crs), IoError> {
    match RasterFormat::from_path(path)? {
        RasterFormat::Asc => read_asc(path),
        RasterFormat::Tif => read_tif(path),
    }
}

/// Writes a raster, choosing the format by extension (`.asc`, `.tif`,
/// `.tiff`, any case).
pub fn write_raster(path: &Path, r: &Raster<f64>, crs: &Crs) -> Result<(), IoError> {
    match RasterFormat::from_path(path)? {
        RasterFormat::Asc => write_asc(path, r, crs),
        RasterFormat::Tif => write_tif(path, r, crs),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dispatch_by_extension() {
        let d = tempfile::tempdir().unwrap();
        let r = Raster {
            geom: GridGeom::new(3, 2, 10.0, 20.0, 2.0),
            data: vec![1.0, 2.0, 3.0, 4.0, f64::NAN, 6.0],
        };
        for name in ["a.asc", "b.TIF", "c.tiff", "d.ASC"] {
            let p = d.path().join(name);
            write_raster(&p, &r, &Crs::default()).unwrap();
            let (back, _) = read_raster(&p).unwrap();
            assert_eq!(back.geom, r.geom, "{name}");
            assert_eq!(back.get(2, 1), 6.0);
            assert!(back.get(1, 1).is_nan());
        }
        // the .TIF really is a TIFF and the .asc text
        assert_eq!(&std::fs::read(d.path().join("b.TIF")).unwrap()[..2], b"II");
        assert!(std::fs::read_to_string(d.path().join("a.asc")).unwrap().starts_with("ncols"));
        for name in ["x.png", "noext"] {
            let p = d.path().join(name);
            let e = write_raster(&p, &r, &Crs::default()).unwrap_err();
            assert!(matches!(e, IoError::UnknownExtension { .. }));
            assert!(e.to_string().contains(name), "{e}");
            assert!(read_raster(&p).is_err());
        }
    }
}
