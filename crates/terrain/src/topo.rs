//! Generated idealised topographies (for tests, the demo and `lawine topo`).
//! All return a DEM raster; x grows downhill.

use crate::raster::{GridGeom, Raster};

fn grid(nc: usize, nr: usize, csz: f64, f: impl Fn(f64, f64) -> f64) -> Raster<f64> {
    let g = GridGeom::new(nc, nr, 0.0, 0.0, csz);
    let mut r = Raster::filled(g.clone(), 0.0);
    for j in 0..nr {
        for i in 0..nc {
            let (x, y) = g.centre(i, j);
            r.set(i, j, f(x, y));
        }
    }
    r
}

/// Plane inclined by `slope_deg`, descending in +x; `len` x `width` \[m\].
pub fn inclined(len: f64, width: f64, csz: f64, slope_deg: f64) -> Raster<f64> {
    let t = slope_deg.to_radians().tan();
    let nc = (len / csz).round() as usize + 1;
    let nr = (width / csz).round() as usize + 1;
    grid(nc, nr, csz, |x, _| 1000.0 - t * x)
}

/// Horizontal plane.
pub fn flat(len: f64, width: f64, csz: f64) -> Raster<f64> {
    inclined(len, width, csz, 0.0)
}

/// Parabolic track: `z = drop (1 - x/l_track)^2` for `x < l_track`, flat
/// beyond, over a total length `len`; with `channel` > 0 a parabolic
/// cross-section of that depth \[m\] at 50 m from the axis (y = width/2).
pub fn parabola(len: f64, width: f64, csz: f64, drop: f64, l_track: f64, channel: f64) -> Raster<f64> {
    let nc = (len / csz).round() as usize + 1;
    let nr = (width / csz).round() as usize + 1;
    let yc = width / 2.0;
    grid(nc, nr, csz, |x, y| {
        let s = (1.0 - x / l_track).max(0.0);
        let dy = (y - yc) / 50.0;
        // the channel fades out in the runout
        let ch = channel * dy * dy * (0.3 + 0.7 * s);
        100.0 + drop * s * s + ch
    })
}

/// Radially symmetric bowl: `z = depth (r/radius)^2`, centred.
pub fn bowl(size: f64, csz: f64, depth: f64, radius: f64) -> Raster<f64> {
    let n = (size / csz).round() as usize + 1;
    let c = size / 2.0;
    grid(n, n, csz, |x, y| {
        let r = ((x - c).powi(2) + (y - c).powi(2)).sqrt();
        100.0 + depth * (r / radius).powi(2)
    })
}

/// Pyramid: four planar faces of slope `slope_deg` meeting at the centre.
pub fn pyramid(size: f64, csz: f64, slope_deg: f64) -> Raster<f64> {
    let n = (size / csz).round() as usize + 1;
    let c = size / 2.0;
    let t = slope_deg.to_radians().tan();
    grid(n, n, csz, |x, y| 100.0 + t * (c - (x - c).abs().max((y - c).abs())).max(0.0))
}

/// Hockey stick: a plane of `slope_deg` joined by a circular arc of radius `r_arc` to a flat runout.
pub fn hockey(len: f64, width: f64, csz: f64, slope_deg: f64, l_slope: f64, r_arc: f64) -> Raster<f64> {
    let a = slope_deg.to_radians();
    let t = a.tan();
    let nc = (len / csz).round() as usize + 1;
    let nr = (width / csz).round() as usize + 1;
    // arc from x1 = l_slope to x2 = l_slope + r sin a
    let x2 = l_slope + r_arc * a.sin();
    let z_arc_end = 100.0;
    // elevation of the arc: z = zc - sqrt(r^2 - (x - xc)^2), with centre above x2
    let zc = z_arc_end + r_arc;
    let z1 = zc - (r_arc * r_arc - (l_slope - x2).powi(2)).sqrt();
    grid(nc, nr, csz, |x, _| {
        if x <= l_slope {
            z1 + t * (l_slope - x)
        } else if x <= x2 {
            zc - (r_arc * r_arc - (x - x2).powi(2)).max(0.0).sqrt()
        } else {
            z_arc_end
        }
    })
}

/// Helix-like channel: a parabolic track whose channel axis curves sideways.
pub fn helix(len: f64, width: f64, csz: f64, drop: f64, l_track: f64, channel: f64) -> Raster<f64> {
    let nc = (len / csz).round() as usize + 1;
    let nr = (width / csz).round() as usize + 1;
    grid(nc, nr, csz, |x, y| {
        let s = (1.0 - x / l_track).max(0.0);
        let yc = width / 2.0 + 0.25 * width * (std::f64::consts::PI * x / len).sin();
        let dy = (y - yc) / 50.0;
        100.0 + drop * s * s + channel * dy * dy
    })
}

/// Thickness field of a disc release: `th` inside radius `r` around (xc, yc).
pub fn disc_release(dem: &Raster<f64>, xc: f64, yc: f64, r: f64, th: f64) -> Vec<f64> {
    let g = &dem.geom;
    let mut v = vec![0.0; g.len()];
    for j in 0..g.nrows {
        for i in 0..g.ncols {
            let (x, y) = g.centre(i, j);
            if (x - xc).powi(2) + (y - yc).powi(2) <= r * r {
                v[g.idx(i, j)] = th;
            }
        }
    }
    v
}
