//! Bad-input classes of the release and the process inputs (entrainment, resistance, friction rasters).

use super::inputs::*;
use super::Case;
use lawine_terrain::{topo, Crs};
use std::path::Path;

pub(crate) fn cases() -> Vec<Case> {
    vec![
        case!(
            "truncated release shapefile",
            |d, r| {
                write(&d.join("Inputs/REL/rel.shp"), b"\0\0\x27\x0a short");
                quiet()
            },
            ["rel.shp", "truncated"]
        ),
        case!(
            "release that is not polygons",
            |d, r| {
                lines_rel(d);
                quiet()
            },
            ["rel.shp", "olygon"]
        ),
        case!(
            "attribute table of another shapefile",
            |d, r| {
                let tmp = r.join("two");
                std::fs::create_dir_all(&tmp).unwrap();
                let two = [(square(40.0, 50.0, 20.0), vec![]), (square(100.0, 50.0, 20.0), vec![])];
                lawine_io::write_polygons(&tmp.join("x.shp"), &two, None).unwrap();
                std::fs::copy(tmp.join("x.dbf"), d.join("Inputs/REL/rel.dbf")).unwrap();
                quiet()
            },
            ["rel.dbf", "does not belong"]
        ),
        case!(
            "release outside the DEM",
            |d, r| {
                rel_feats(d, &[(square(5000.0, 5000.0, 40.0), Some(1.0))]);
                quiet()
            },
            ["rel.shp", "outside the DEM", "CRS"]
        ),
        case!(
            "release over nodata cells",
            |d, r| {
                let mut g = dem();
                let k = g.geom.idx(12, 14);
                g.data[k] = f64::NAN;
                write_dem(d, &g);
                quiet()
            },
            ["rel.shp", "nodata"]
        ),
        case!(
            "overlapping release features",
            |d, r| {
                rel_feats(d, &[(square(40.0, 50.0, 40.0), Some(1.0)), (square(60.0, 60.0, 40.0), Some(1.0))]);
                quiet()
            },
            ["rel.shp", "overlaps"]
        ),
        case!(
            "release without thickness",
            |d, r| {
                rel_feats(d, &[(square(40.0, 50.0, 40.0), None)]);
                quiet()
            },
            ["rel.shp", "feature 0", "thickness", "rel_th"]
        ),
        case!(
            "release thickness not positive",
            |d, r| {
                rel_feats(d, &[(square(40.0, 50.0, 40.0), Some(-1.0))]);
                quiet()
            },
            ["rel.shp", "feature 0", "not a positive number"]
        ),
        case!(
            "release thickness above 50 m",
            |d, r| {
                rel_feats(d, &[(square(40.0, 50.0, 40.0), Some(60.0))]);
                quiet()
            },
            ["rel.shp", "feature 0", "release thickness 60 m", "> 50 m"]
        ),
        case!(
            "release touching the DEM border",
            |d, r| {
                rel_feats(d, &[(square(-10.0, 50.0, 40.0), Some(1.0))]);
                quiet()
            },
            ["rel.shp", "border"]
        ),
        case!(
            "release in another CRS than the DEM",
            |d, r| {
                std::fs::write(d.join("Inputs/dem.prj"), EPSG_31287).unwrap();
                std::fs::write(d.join("Inputs/REL/rel.prj"), EPSG_4326).unwrap();
                quiet()
            },
            ["rel.shp", "EPSG:4326", "EPSG:31287"]
        ),
        // ---- the process inputs ----
        case!(
            "entrainment file that is not polygons",
            |d, r| {
                std::fs::create_dir_all(d.join("Inputs/ENT")).unwrap();
                lawine_io::write_lines(
                    &d.join("Inputs/ENT/ent.shp"),
                    &[(vec![[0.0, 0.0, 0.0], [50.0, 50.0, 0.0]], vec![])],
                    None,
                )
                .unwrap();
                set(&["sim_type_list=[\"ent\"]"])
            },
            ["ent.shp", "olygon"]
        ),
        case!(
            "resistance area outside the DEM",
            |d, r| {
                std::fs::create_dir_all(d.join("Inputs/RES")).unwrap();
                lawine_io::write_polygons(&d.join("Inputs/RES/res.shp"), &[(square(5000.0, 5000.0, 40.0), vec![])], None).unwrap();
                set(&["sim_type_list=[\"res\"]"])
            },
            ["res.shp", "outside the DEM"]
        ),
        case!(
            "friction raster on another grid",
            |d, r| {
                std::fs::create_dir_all(d.join("Inputs/RASTERS")).unwrap();
                let g = topo::inclined(100.0, 50.0, 5.0, 30.0);
                lawine_io::write_asc(&d.join("Inputs/RASTERS/f_mu.asc"), &g, &Crs::default()).unwrap();
                lawine_io::write_asc(&d.join("Inputs/RASTERS/f_xi.asc"), &g, &Crs::default()).unwrap();
                set(&["frict_model=spatialVoellmy"])
            },
            ["f_", "does not match"]
        ),
    ]
}
