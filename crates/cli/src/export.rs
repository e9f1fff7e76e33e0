//! Exports besides the peak files: fields at chosen times (`t_steps`:
//! FT, FV, P, FM rasters in `Outputs/lawine/timeSteps/`) and particles as
//! CSV and ParaView `.vtp` (`--particles`, in `Outputs/lawine/particles/`).
//! Every file is written atomically through [`lawine_io::write_atomic`].

use anyhow::{bail, Result};
use lawine_dfa::fields::Fields;
use lawine_dfa::particles::Particles;
use lawine_io::{write_atomic_with, Crs, GridGeom, Raster};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Times at which fields (and particles) are exported.
#[derive(Clone, Debug, PartialEq)]
pub enum TSteps {
    /// every `interval` seconds from `start` on (com1DFA `tSteps = start:interval`)
    Every {
        /// first export time \[s\]
        start: f64,
        /// time between exports \[s\]
        interval: f64,
    },
    /// these times \[s\], ascending
    List(Vec<f64>),
}

impl TSteps {
    /// Parse `start:interval` (e.g. `0:5`) or a list separated by `,`, `|`
    /// or blanks (e.g. `10,20,40` or com1DFA's `10|20|40`). `source` names
    /// where the text came from, for the error message.
    pub fn parse(text: &str, source: &str) -> Result<TSteps> {
        let t = text.trim().trim_matches('"');
        let bad = |why: &str| {
            anyhow::anyhow!(
                "{source}: t_steps `{text}`: {why} — write `start:interval` in seconds (e.g. 0:5) or a list of times (e.g. 10,20,40)"
            )
        };
        let num = |s: &str| -> Result<f64> {
            let v: f64 = s.trim().parse().map_err(|_| bad(&format!("`{}` is not a number", s.trim())))?;
            if !v.is_finite() || v < 0.0 {
                return Err(bad(&format!("`{}` is not a time >= 0", s.trim())));
            }
            Ok(v)
        };
        if t.is_empty() {
            return Err(bad("empty"));
        }
        if let Some((a, b)) = t.split_once(':') {
            let (start, interval) = (num(a)?, num(b)?);
            if interval <= 0.0 {
                return Err(bad("the interval must be > 0"));
            }
            return Ok(TSteps::Every { start, interval });
        }
        let mut v = t
            .split([',', '|', ' ', ';'])
            .filter(|s| !s.trim().is_empty())
            .map(num)
            .collect::<Result<Vec<f64>>>()?;
        v.sort_by(f64::total_cmp);
        v.dedup();
        Ok(TSteps::List(v))
    }

    /// The first requested time strictly after `after` (or at/after 0 for
    /// `after = None`).
    pub fn next_after(&self, after: Option<f64>) -> Option<f64> {
        match self {
            TSteps::Every { start, interval } => match after {
                None => Some(*start),
                Some(a) if a < *start => Some(*start),
                Some(a) => {
                    let k = ((a - start) / interval).floor() + 1.0;
                    Some(start + k * interval)
                }
            },
            TSteps::List(v) => v.iter().copied().find(|&x| match after {
                None => true,
                Some(a) => x > a,
            }),
        }
    }

    /// A canonical text (for the configuration fingerprint).
    pub fn canonical(&self) -> String {
        match self {
            TSteps::Every { start, interval } => format!("{start}:{interval}"),
            TSteps::List(v) => v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(","),
        }
    }
}

/// Tracks which requested time comes next during a run: `due(t)` is true
/// once per requested time, at the first step with `t >= time` (minus half
/// a millisecond, so that `5.0` is met by a step ending at 4.99999...).
#[derive(Clone, Debug)]
pub struct Schedule {
    steps: TSteps,
    next: Option<f64>,
}

impl Schedule {
    /// A schedule that starts before the first time of `steps`.
    pub fn new(steps: TSteps) -> Self {
        let next = steps.next_after(None);
        Schedule { steps, next }
    }
    /// True (once) when an export time has been reached by simulation time `t` \[s\]; skips the times passed since.
    pub fn due(&mut self, t: f64) -> bool {
        let mut hit = false;
        while let Some(n) = self.next {
            if t + 5e-4 >= n {
                hit = true;
                self.next = self.steps.next_after(Some(n));
            } else {
                break;
            }
        }
        hit
    }
}

/// `t12.50`: the time in file names.
pub fn time_tag(t: f64) -> String {
    format!("t{t:.2}")
}

/// Write FT \[m\], FV [m/s, magnitude], P [kPa, rho |v|^2] and FM \[kg\] of the
/// current fields as `timeSteps/<name>_<FT|FV|P|FM>_t<time>.<ext>` (0 where
/// there is no flow). Returns the paths written.
pub fn write_time_step(
    dir: &Path,
    name: &str,
    ext: &str,
    geom: &GridGeom,
    crs: &Crs,
    fields: &Fields,
    rho: f64,
    t: f64,
) -> Result<Vec<PathBuf>> {
    let ts = dir.join("timeSteps");
    std::fs::create_dir_all(&ts).map_err(|e| anyhow::anyhow!("{}: cannot create the folder: {e} — check the permissions", ts.display()))?;
    let cur = fields.current();
    let speed: Vec<f64> = (0..geom.len())
        .map(|c| (cur.v[0][c].powi(2) + cur.v[1][c].powi(2) + cur.v[2][c].powi(2)).sqrt())
        .collect();
    let pressure: Vec<f64> = speed.iter().map(|s| rho * s * s * 1e-3).collect();
    let mut out = vec![];
    for (res, data) in [("FT", cur.ft), ("FV", speed), ("P", pressure), ("FM", fields.fm.clone())] {
        let p = ts.join(format!("{name}_{res}_{}.{ext}", time_tag(t)));
        let r = Raster { geom: geom.clone(), data };
        lawine_io::write_raster(&p, &r, crs)?;
        out.push(p);
    }
    Ok(out)
}

/// Write the particles at time `t` as `particles/<name>_t<time>.csv` and
/// `.vtp` (world coordinates: local + `xll`/`yll`). Returns the paths.
pub fn write_particles(dir: &Path, name: &str, p: &Particles, xll: f64, yll: f64, t: f64) -> Result<Vec<PathBuf>> {
    let pd = dir.join("particles");
    std::fs::create_dir_all(&pd).map_err(|e| anyhow::anyhow!("{}: cannot create the folder: {e} — check the permissions", pd.display()))?;
    let stem = format!("{name}_{}", time_tag(t));
    let csv = pd.join(format!("{stem}.csv"));
    write_particles_csv(&csv, p, xll, yll)?;
    let vtp = pd.join(format!("{stem}.vtp"));
    write_particles_vtp(&vtp, p, xll, yll, t)?;
    Ok(vec![csv, vtp])
}

/// CSV, one particle a row: id, parent, x, y, z [m, world], ux, uy, uz, speed
/// \[m/s\], mass \[kg\], thickness \[m\], travelled distances s_xy, l_xyz \[m\].
pub fn write_particles_csv(path: &Path, p: &Particles, xll: f64, yll: f64) -> Result<()> {
    write_atomic_with(path, |w| {
        writeln!(
            w,
            "id,parent,x_m,y_m,z_m,ux_ms,uy_ms,uz_ms,speed_ms,mass_kg,thickness_m,s_xy_m,l_xyz_m"
        )?;
        for k in 0..p.len() {
            let sp = (p.ux[k].powi(2) + p.uy[k].powi(2) + p.uz[k].powi(2)).sqrt();
            writeln!(
                w,
                "{},{},{:.3},{:.3},{:.3},{:.4},{:.4},{:.4},{:.4},{:.4},{:.5},{:.2},{:.2}",
                p.id[k],
                p.parent(k),
                p.x[k] + xll,
                p.y[k] + yll,
                p.z[k],
                p.ux[k],
                p.uy[k],
                p.uz[k],
                sp,
                p.m[k],
                p.h[k],
                p.s_xy[k],
                p.l_xyz[k]
            )?;
        }
        Ok(())
    })?;
    Ok(())
}

/// VTK XML PolyData (ASCII) for ParaView: one vertex per particle, point
/// data `velocity` (3 components, m/s), `speed`, `mass` (kg), `thickness`
/// (m) and `id`; field data `TIME` (s).
pub fn write_particles_vtp(path: &Path, p: &Particles, xll: f64, yll: f64, t: f64) -> Result<()> {
    let n = p.len();
    write_atomic_with(path, |w| {
        writeln!(w, "<?xml version=\"1.0\"?>")?;
        writeln!(
            w,
            "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
        )?;
        writeln!(w, "  <PolyData>")?;
        writeln!(w, "    <FieldData>")?;
        writeln!(
            w,
            "      <DataArray type=\"Float64\" Name=\"TIME\" NumberOfTuples=\"1\" format=\"ascii\">{t}</DataArray>"
        )?;
        writeln!(w, "    </FieldData>")?;
        writeln!(
            w,
            "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
        )?;
        writeln!(w, "      <Points>")?;
        writeln!(w, "        <DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">")?;
        for k in 0..n {
            writeln!(w, "{:.3} {:.3} {:.3}", p.x[k] + xll, p.y[k] + yll, p.z[k])?;
        }
        writeln!(w, "        </DataArray>")?;
        writeln!(w, "      </Points>")?;
        writeln!(w, "      <PointData Scalars=\"thickness\" Vectors=\"velocity\">")?;
        writeln!(
            w,
            "        <DataArray type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"ascii\">"
        )?;
        for k in 0..n {
            writeln!(w, "{:.4} {:.4} {:.4}", p.ux[k], p.uy[k], p.uz[k])?;
        }
        writeln!(w, "        </DataArray>")?;
        let scalar = |w: &mut dyn Write, name: &str, f: &dyn Fn(usize) -> f64| -> std::io::Result<()> {
            writeln!(w, "        <DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">")?;
            for k in 0..n {
                writeln!(w, "{:.5}", f(k))?;
            }
            writeln!(w, "        </DataArray>")
        };
        scalar(w, "speed", &|k| (p.ux[k].powi(2) + p.uy[k].powi(2) + p.uz[k].powi(2)).sqrt())?;
        scalar(w, "mass", &|k| p.m[k])?;
        scalar(w, "thickness", &|k| p.h[k])?;
        writeln!(w, "        <DataArray type=\"UInt64\" Name=\"id\" format=\"ascii\">")?;
        for k in 0..n {
            writeln!(w, "{}", p.id[k])?;
        }
        writeln!(w, "        </DataArray>")?;
        writeln!(w, "      </PointData>")?;
        writeln!(w, "      <Verts>")?;
        writeln!(w, "        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">")?;
        for k in 0..n {
            writeln!(w, "{k}")?;
        }
        writeln!(w, "        </DataArray>")?;
        writeln!(w, "        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">")?;
        for k in 0..n {
            writeln!(w, "{}", k + 1)?;
        }
        writeln!(w, "        </DataArray>")?;
        writeln!(w, "      </Verts>")?;
        writeln!(w, "    </Piece>")?;
        writeln!(w, "  </PolyData>")?;
        writeln!(w, "</VTKFile>")?;
        Ok(())
    })?;
    Ok(())
}

/// `t_steps` from the configuration file(s) when `--t-steps` is not given:
/// key `t_steps` in the TOML file, or com1DFA's `tSteps` in the .ini.
pub fn t_steps_from_config(toml_path: Option<&Path>, ini_path: Option<&Path>, flag: Option<&str>) -> Result<Option<TSteps>> {
    if let Some(f) = flag {
        return TSteps::parse(f, "--t-steps").map(Some);
    }
    let mut found = None;
    if let Some(p) = toml_path {
        if let Ok(text) = std::fs::read_to_string(p) {
            if let Ok(t) = text.parse::<toml::Table>() {
                match t.get("t_steps") {
                    None => {}
                    Some(toml::Value::String(s)) => found = Some(TSteps::parse(s, &p.display().to_string())?),
                    Some(toml::Value::Array(a)) => {
                        let mut v = vec![];
                        for x in a {
                            match x {
                                toml::Value::Float(f) => v.push(*f),
                                toml::Value::Integer(i) => v.push(*i as f64),
                                o => bail!(
                                    "{}: key `t_steps`: `{o}` is not a time — write t_steps = \"0:5\" or t_steps = [10, 20, 40] (seconds)",
                                    p.display()
                                ),
                            }
                        }
                        let s = v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(",");
                        found = Some(TSteps::parse(&s, &p.display().to_string())?);
                    }
                    Some(toml::Value::Integer(i)) => found = Some(TSteps::List(vec![*i as f64])),
                    Some(toml::Value::Float(f)) => found = Some(TSteps::List(vec![*f])),
                    Some(o) => bail!(
                        "{}: key `t_steps`: `{o}` is not a time list — write t_steps = \"0:5\" or t_steps = [10, 20, 40] (seconds)",
                        p.display()
                    ),
                }
            }
        }
    }
    if let (None, Some(p)) = (&found, ini_path) {
        if let Ok(text) = std::fs::read_to_string(p) {
            for (no, line) in text.lines().enumerate() {
                if let Some((k, v)) = line.split_once('=') {
                    if k.trim() == "tSteps" && !v.trim().is_empty() {
                        found = Some(TSteps::parse(v, &format!("{}: line {}", p.display(), no + 1))?);
                    }
                }
            }
        }
    }
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_forms() {
        assert_eq!(TSteps::parse("0:5", "x").unwrap(), TSteps::Every { start: 0.0, interval: 5.0 });
        assert_eq!(TSteps::parse("40, 10|20", "x").unwrap(), TSteps::List(vec![10.0, 20.0, 40.0]));
        for bad in ["", "a:1", "0:0", "1,-2", "1,x"] {
            let e = TSteps::parse(bad, "--t-steps").unwrap_err().to_string();
            assert!(e.contains("--t-steps") && e.contains("start:interval"), "{e}");
        }
    }

    #[test]
    fn schedule_hits_each_time_once() {
        let mut s = Schedule::new(TSteps::parse("0:5", "x").unwrap());
        let hits: Vec<f64> = (0..=130).map(|k| k as f64 * 0.1).filter(|&t| s.due(t)).collect();
        assert_eq!(hits.len(), 3, "{hits:?}"); // 0, 5, 10
        assert!((hits[1] - 5.0).abs() < 1e-9 && (hits[2] - 10.0).abs() < 1e-9, "{hits:?}");
        let mut s = Schedule::new(TSteps::List(vec![1.0, 1.05, 3.0]));
        // a coarse step passes two requested times at once: one export
        assert!(!s.due(0.5));
        assert!(s.due(1.2));
        assert!(!s.due(2.0));
        assert!(s.due(3.0));
        assert!(!s.due(100.0));
    }
}
