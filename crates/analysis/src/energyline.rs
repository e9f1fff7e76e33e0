//! Energy line test (com1DFA `ana1Tests/energyLineTest`): with Coulomb
//! friction and no lateral forces, the mass-averaged path obeys
//! `z0 = z + v^2/(2g) + s tan(alpha)` with `tan(alpha) = mu`, `s` the
//! horizontal travel distance. The runout is where the alpha line from the
//! start meets the path profile.

use lawine_dfa::particles::Particles;

/// One point of the mass-averaged path.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PathPoint {
    /// time \[s\]
    pub t: f64,
    /// world coordinates of the mass centre \[m\]
    pub x: f64,
    /// world y of the mass centre \[m\]
    pub y: f64,
    /// elevation of the mass centre \[m\]
    pub z: f64,
    /// mass-averaged horizontal travel distance \[m\]
    pub s: f64,
    /// mass-averaged squared speed [m2/s2]
    pub u2: f64,
}

/// Mass-averaged state of the particles (local coordinates + `offset`).
pub fn mass_average(p: &Particles, t: f64, offset: (f64, f64)) -> Option<PathPoint> {
    let mut m = 0.0;
    let mut acc = [0.0; 5];
    for k in 0..p.len() {
        let w = p.m[k];
        let u2 = p.ux[k] * p.ux[k] + p.uy[k] * p.uy[k] + p.uz[k] * p.uz[k];
        m += w;
        acc[0] += w * p.x[k];
        acc[1] += w * p.y[k];
        acc[2] += w * p.z[k];
        acc[3] += w * p.s_xy[k];
        acc[4] += w * u2;
    }
    if m <= 0.0 {
        return None;
    }
    Some(PathPoint {
        t,
        x: acc[0] / m + offset.0,
        y: acc[1] / m + offset.1,
        z: acc[2] / m,
        s: acc[3] / m,
        u2: acc[4] / m,
    })
}

/// Figures of the energy line test.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct EnergyLine {
    /// atan(mu) \[deg\]
    pub alpha_deg: f64,
    /// atan(|z_end - z_0| / (s_end - s_0)) of the mass-averaged path \[deg\]
    pub runout_angle_deg: f64,
    /// travel distance at the end of the path \[m\]
    pub s_end: f64,
    /// elevation at the end of the path \[m\]
    pub z_end: f64,
    /// where the alpha line meets the path profile (extrapolated linearly past the end if needed)
    pub s_intersection: f64,
    /// elevation where the alpha line meets the path profile \[m\]
    pub z_intersection: f64,
    /// s_end - s_intersection \[m\]
    pub runout_s_error: f64,
    /// z_end - z_intersection \[m\]
    pub runout_z_error: f64,
    /// runout angle - alpha \[deg\]
    pub runout_angle_error: f64,
    /// RMSE of `z + u^2/2g` against the alpha line over the path points \[m\]
    pub rmse_velocity_altitude: f64,
    /// slope of the linear extrapolation of the path end [-]
    pub slope_extrapolation: f64,
}

/// Analyse a mass-averaged path. `extrapolation_length` \[m\] is the length
/// of the path end used to extrapolate it (com1DFA: 4 cells). None for a
/// path of fewer than two points, one that does not move, or one that
/// never meets the alpha line.
pub fn analyse(path: &[PathPoint], mu: f64, g: f64, extrapolation_length: f64) -> Option<EnergyLine> {
    if path.len() < 2 {
        return None;
    }
    let (first, last) = (path[0], path[path.len() - 1]);
    let ds = last.s - first.s;
    if ds <= 0.0 {
        return None;
    }
    let runout_angle_deg = ((last.z - first.z) / ds).abs().atan().to_degrees();
    let alpha_deg = mu.atan().to_degrees();
    let z0 = first.z;
    // linear fit of the end of the profile
    let tail: Vec<(f64, f64)> = path
        .iter()
        .filter(|p| last.s - p.s < extrapolation_length)
        .map(|p| (p.s, p.z))
        .collect();
    let slope_ext = crate::norms::linear_fit(&tail).map(|(a, _)| a).unwrap_or(0.0);
    // last sign change of z - alpha line
    let d: Vec<f64> = path.iter().map(|p| p.z - (z0 - mu * p.s)).collect();
    let sign = |v: f64| {
        if v > 0.0 {
            1
        } else if v < 0.0 {
            -1
        } else {
            0
        }
    };
    let idx = (0..d.len() - 1).rev().find(|&i| sign(d[i]) != sign(d[i + 1]));
    let (s_int, z_int) = match idx {
        Some(i) if path[i].s > 0.0 => {
            let (s0, s1, zp0, zp1) = (path[i].s, path[i + 1].s, path[i].z, path[i + 1].z);
            let (za0, za1) = (z0 - mu * s0, z0 - mu * s1);
            let si = s0 + (s1 - s0) * (za0 - zp0) / ((zp1 - zp0) - (za1 - za0));
            (si, zp0 + (si - s0) * (zp1 - zp0) / (s1 - s0))
        }
        _ => {
            // extend the end of the profile by a straight line of slope `slope_ext`
            let denom = mu + slope_ext;
            if denom.abs() < 1e-12 {
                return None;
            }
            let si = (z0 - last.z + slope_ext * last.s) / denom;
            (si, last.z + slope_ext * (si - last.s))
        }
    };
    let n = path.len() as f64;
    let rmse = (path
        .iter()
        .map(|p| {
            let e = p.z + p.u2 / (2.0 * g) - (z0 - mu * p.s);
            e * e
        })
        .sum::<f64>()
        / n)
        .sqrt();
    Some(EnergyLine {
        alpha_deg,
        runout_angle_deg,
        s_end: last.s,
        z_end: last.z,
        s_intersection: s_int,
        z_intersection: z_int,
        runout_s_error: last.s - s_int,
        runout_z_error: last.z - z_int,
        runout_angle_error: runout_angle_deg - alpha_deg,
        rmse_velocity_altitude: rmse,
        slope_extrapolation: slope_ext,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(s: f64, z: f64, u2: f64) -> PathPoint {
        PathPoint {
            t: 0.0,
            x: s,
            y: 0.0,
            z,
            s,
            u2,
        }
    }

    #[test]
    fn exact_energy_line_gives_zero_errors() {
        // a mass point on a 30 deg plane then flat, obeying the energy line exactly
        let mu = 0.4;
        let g = 9.81;
        let t30 = 30f64.to_radians().tan();
        let mut path = Vec::new();
        for k in 0..=100 {
            let s = k as f64 * 10.0;
            let z = if s < 600.0 { 1000.0 - t30 * s } else { 1000.0 - t30 * 600.0 };
            let u2 = 2.0 * g * (1000.0 - mu * s - z);
            if u2 < 0.0 {
                break;
            }
            path.push(pt(s, z, u2));
        }
        // stop exactly on the alpha line
        let zf = 1000.0 - t30 * 600.0;
        let sf = (1000.0 - zf) / mu;
        path.push(pt(sf, zf, 0.0));
        let e = analyse(&path, mu, g, 40.0).unwrap();
        assert!(e.runout_angle_error.abs() < 1e-9, "{e:?}");
        assert!(e.runout_s_error.abs() < 1e-6 && e.rmse_velocity_altitude < 1e-9, "{e:?}");
        // a path that stops 10 m short is 10 m short
        let mut short = path.clone();
        let l = short.len() - 1;
        short[l].s -= 10.0;
        let e = analyse(&short, mu, g, 40.0).unwrap();
        assert!((e.runout_s_error + 10.0).abs() < 1e-6, "{e:?}");
        assert!(e.runout_angle_error > 0.0);
    }
}
