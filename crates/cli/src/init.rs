//! `lawine init DIR`: an empty avalanche directory in the AvaFrame layout,
//! with a README in `Inputs/` that says what goes where, and a commented
//! `lawine.toml`. Existing files are never overwritten.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// The input folders and what each holds.
pub const FOLDERS: [(&str, &str); 8] = [
    ("REL", "release areas (required)"),
    ("ENT", "entrainment areas"),
    ("RES", "resistance areas (forest)"),
    ("SECREL", "secondary release areas"),
    ("DAM", "dam crown lines"),
    ("LINES", "avalanche path and profile lines"),
    ("POINTS", "points (split point, observations)"),
    ("RASTERS", "optional rasters"),
];

/// The README that `lawine init` writes into `Inputs/`.
pub const INPUTS_README: &str = r#"# Inputs of this avalanche directory

lawine reads the AvaFrame layout. All geodata must use the **same projected
coordinate system** (metres) as the DEM; give shapefiles a `.prj` so lawine can
check it. Lengths are in metres, thicknesses are measured **slope-normal**.

| where | what | required attributes (units) |
|---|---|---|
| `Inputs/*.asc` or `Inputs/*.tif` | **exactly one DEM**: ESRI ASCII grid or GeoTIFF, elevations in m; nodata allowed outside the avalanche path | — |
| `REL/` | **release areas**, polygons; every shapefile is one release scenario, all its features start together; features of one file must not overlap nor touch the DEM border | `thickness` (m, slope-normal; legacy `d0`), or set `rel_th` in lawine.toml; optional `name` |
| `ENT/` | entrainment areas, polygons (one shapefile); used by sim types `ent` / `entres` | `thickness` of erodible snow (m); default `ent_th_if_missing` = 0.3 m |
| `RES/` | resistance areas (forest), polygons (one shapefile); used by sim types `res` / `entres` | none (coefficients `c_res_h`, `det_k` in lawine.toml) |
| `SECREL/` | secondary release areas, polygons: released when the flow reaches them (docs/model.md §2) | `thickness` (m, slope-normal) |
| `DAM/` | dam crown lines, 3-D polylines (z = crest elevation, m), drawn so that the flow arrives from their left, as in AvaFrame (docs/model.md §2) | `slope` of the wall (degrees) |
| `LINES/` | avalanche path / profile lines, polylines, for the analysis of results | `name` |
| `POINTS/` | points, e.g. the split point of the path or observed runout points | `name` |
| `RASTERS/` | optional rasters on the DEM grid, e.g. `*_mu.asc` and `*_xi.asc` for `frict_model = "spatialVoellmy"` | — |
| `RELTH/` (optional, create it) | a release-thickness raster on the DEM grid (m, slope-normal), used inside the release polygons | — |
| `MSC/` (optional, create it) | a mountain snow cover thickness raster (m) for the `msc` simulation type | — |

Results go to `Outputs/lawine/` (peak files, mass and energy logs, summaries,
`report.html`). Check the inputs without simulating:

    lawine run --check .

and run every release scenario:

    lawine run .

Configuration keys (docs/configuration.md) go into `lawine.toml` next to `Inputs/`,
or `--set key=value` on the command line.
"#;

/// The commented `lawine.toml` that `lawine init` writes.
pub const LAWINE_TOML: &str = r#"# lawine configuration of this avalanche directory (docs/configuration.md
# lists every key with its default and unit). Uncomment what you change.

# simulation types: null, ent, res, entres, or available (what the inputs allow)
# sim_type_list = ["available"]
# release scenarios to run (shapefile names in Inputs/REL); empty = all
# release_scenario = []
# end time [s] and stop criterion (fraction of the peak kinetic energy)
# t_end = 400.0
# stop_crit = 0.01
# friction law: samosAT, samosATSmall, samosATMedium, samosATAuto, Coulomb, Voellmy, ...
# frict_model = "samosATAuto"
# release thickness [m] for features without a `thickness` attribute
# rel_th = 1.0
# export FT, FV, P and FM at these times [s] ("start:interval" or a list)
# t_steps = "0:10"
"#;

/// Create the layout under `dir`; returns the files and folders created.
pub fn init_dir(dir: &Path) -> Result<Vec<PathBuf>> {
    if dir.is_file() {
        anyhow::bail!("{}: is a file — give the path of a new or existing folder", dir.display());
    }
    let inputs = dir.join("Inputs");
    let mut made = vec![];
    for (sub, _) in FOLDERS {
        let p = inputs.join(sub);
        if !p.is_dir() {
            std::fs::create_dir_all(&p)
                .with_context(|| format!("{}: cannot create the folder — check the path and permissions", p.display()))?;
            made.push(p);
        }
    }
    for (p, text) in [(inputs.join("README.md"), INPUTS_README), (dir.join("lawine.toml"), LAWINE_TOML)] {
        if !p.exists() {
            lawine_io::write_atomic(&p, text.as_bytes())?;
            made.push(p);
        }
    }
    Ok(made)
}

/// `lawine init DIR`.
pub fn init(dir: &Path) -> Result<()> {
    let made = init_dir(dir)?;
    if made.is_empty() {
        eprintln!(
            "{}: the avalanche directory layout is complete already; nothing changed",
            dir.display()
        );
    } else {
        eprintln!("created the avalanche directory {}:", dir.display());
        for (sub, what) in FOLDERS {
            eprintln!("  Inputs/{sub:<8} {what}");
        }
        eprintln!("  Inputs/README.md  what goes where, required attributes and units");
        eprintln!("  lawine.toml       configuration (all keys commented out)");
    }
    eprintln!(
        "next: put one DEM (.asc or .tif) into {} and release polygons with a `thickness` attribute into {}, then `lawine run --check {}`",
        dir.join("Inputs").display(),
        dir.join("Inputs").join("REL").display(),
        dir.display()
    );
    Ok(())
}
