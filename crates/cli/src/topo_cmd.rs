//! `lawine topo KIND --out DIR`: an avalanche directory on a generated
//! topography (lawine_terrain::topo) with a release polygon where an
//! avalanche would start, ready for `lawine run DIR`.

use anyhow::{bail, Result};
use geo::{Coord, LineString, Polygon};
use lawine_io::AttrValue;
use lawine_terrain::{topo, Crs, Raster};
use std::path::{Path, PathBuf};

/// The generated topographies.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum TopoKind {
    /// a 30° plane, 1 500 m long (the flow leaves at the lower end)
    Inclined,
    /// parabolic track, 600 m drop over 1 500 m, flat runout
    Parabola,
    /// parabolic track whose channel curves sideways
    Helix,
    /// radially symmetric bowl, 250 m deep at 500 m from the centre
    Bowl,
    /// horizontal plane: the release spreads and stops
    Flat,
    /// 35° slope, circular transition, flat runout
    Hockey,
    /// four 35° faces meeting at the top
    Pyramid,
}

impl TopoKind {
    /// The name used on the command line and in file names.
    pub fn name(self) -> &'static str {
        match self {
            TopoKind::Inclined => "inclined",
            TopoKind::Parabola => "parabola",
            TopoKind::Helix => "helix",
            TopoKind::Bowl => "bowl",
            TopoKind::Flat => "flat",
            TopoKind::Hockey => "hockey",
            TopoKind::Pyramid => "pyramid",
        }
    }
}

/// The DEM and the release ellipse (centre x, y, semi-axes a, b) [m, DEM coordinates].
pub fn generate(kind: TopoKind, csz: f64) -> (Raster<f64>, (f64, f64, f64, f64)) {
    match kind {
        TopoKind::Inclined => (topo::inclined(1500.0, 500.0, csz, 30.0), (200.0, 250.0, 60.0, 80.0)),
        TopoKind::Parabola => (topo::parabola(2500.0, 600.0, csz, 600.0, 1500.0, 0.0), (300.0, 300.0, 80.0, 120.0)),
        TopoKind::Helix => {
            let (len, width) = (2500.0, 1000.0);
            let x = 300.0;
            // on the channel axis (see topo::helix)
            let y = width / 2.0 + 0.25 * width * (std::f64::consts::PI * x / len).sin();
            (topo::helix(len, width, csz, 600.0, 1500.0, 25.0), (x, y, 80.0, 60.0))
        }
        // on the 40° upper part of the rim (samosAT needs about twice its mu to start)
        TopoKind::Bowl => (topo::bowl(1200.0, csz, 250.0, 500.0), (1030.0, 600.0, 40.0, 80.0)),
        TopoKind::Flat => (topo::flat(600.0, 600.0, csz), (300.0, 300.0, 60.0, 60.0)),
        TopoKind::Hockey => (topo::hockey(2000.0, 600.0, csz, 35.0, 800.0, 400.0), (200.0, 300.0, 60.0, 100.0)),
        TopoKind::Pyramid => (topo::pyramid(1500.0, csz, 35.0), (450.0, 750.0, 50.0, 80.0)),
    }
}

/// An ellipse as a polygon (48 vertices).
pub fn ellipse(xc: f64, yc: f64, a: f64, b: f64) -> Polygon<f64> {
    let ring: Vec<Coord<f64>> = (0..=48)
        .map(|k| {
            let t = (k % 48) as f64 / 48.0 * std::f64::consts::TAU;
            Coord {
                x: xc + a * t.cos(),
                y: yc + b * t.sin(),
            }
        })
        .collect();
    Polygon::new(LineString(ring), vec![])
}

/// Write the avalanche directory; returns (DEM path, release path).
pub fn write_topo(kind: TopoKind, out: &Path, csz: f64, thickness: f64) -> Result<(PathBuf, PathBuf)> {
    if !(csz.is_finite() && (0.5..=50.0).contains(&csz)) {
        bail!("--cell-size {csz}: use a cell size between 0.5 and 50 m");
    }
    if !(thickness.is_finite() && thickness > 0.0 && thickness <= 50.0) {
        bail!("--thickness {thickness}: use a release thickness in m, > 0 and <= 50");
    }
    let name = kind.name();
    let inputs = out.join("Inputs");
    let dem_path = inputs.join(format!("{name}.asc"));
    // one DEM per directory: refuse to add a second one
    if let Ok(rd) = std::fs::read_dir(&inputs) {
        for e in rd.flatten() {
            let p = e.path();
            let ext = p.extension().map(|x| x.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
            if p.is_file() && ["asc", "tif", "tiff"].contains(&ext.as_str()) && p != dem_path {
                bail!(
                    "{}: holds another DEM ({}) — choose a new folder with --out, or remove that DEM",
                    inputs.display(),
                    p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
                );
            }
        }
    }
    let fresh_toml = !out.join("lawine.toml").exists();
    crate::init::init_dir(out)?;
    if fresh_toml && (csz - 5.0).abs() > 1e-9 {
        // the default computational cell size is 5 m: keep the generated one
        let text = format!(
            "{}\n# the generated DEM's cell size\nmesh_cell_size = {csz}\n",
            crate::init::LAWINE_TOML
        );
        lawine_io::write_atomic(&out.join("lawine.toml"), text.as_bytes())?;
    }
    let (dem, (xc, yc, a, b)) = generate(kind, csz);
    lawine_io::write_asc(&dem_path, &dem, &Crs::default())?;
    let stem = format!("rel{}{}", name[..1].to_ascii_uppercase(), &name[1..]);
    let rel = inputs.join("REL").join(format!("{stem}.shp"));
    lawine_io::write_polygons(
        &rel,
        &[(
            ellipse(xc, yc, a, b),
            vec![
                ("name".into(), AttrValue::Text(format!("{name} release"))),
                ("thickness".into(), AttrValue::Number(thickness)),
            ],
        )],
        None,
    )?;
    Ok((dem_path, rel))
}

/// `lawine topo KIND --out DIR`.
pub fn topo_cmd(kind: TopoKind, out: &Path, csz: f64, thickness: f64) -> Result<()> {
    let (dem, rel) = write_topo(kind, out, csz, thickness)?;
    eprintln!("wrote {} topography:", kind.name());
    eprintln!("  DEM      {}", dem.display());
    eprintln!("  release  {} ({thickness} m)", rel.display());
    eprintln!("run it:    lawine run {}", out.display());
    Ok(())
}
