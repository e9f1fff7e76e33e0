//! AIMEC-style comparison of two results along an avalanche path
//! (Fischer 2013, NHESS 13; AvaFrame `ana3AIMEC`). The peak fields are
//! transformed into path coordinates: `s` along the thalweg line
//! (horizontal distance from its first point), `l` across it (positive to
//! the left), over a domain of given width. In that frame:
//!
//! * the maximum of each field across the path at every `s` (the
//!   max-along-path profile);
//! * the runout: the largest `s` where the peak pressure reaches the
//!   threshold (default 1 kPa), and the difference B - A;
//! * area indicators with A as the reference: true positive (both reach the
//!   threshold), false positive (only B), false negative (only A), true
//!   negative (neither), as ratios of the reference's affected area
//!   (TN: of the rest of the domain).
//!
//! Missing values (NaN, -9999) count as 0.

use lawine_terrain::Raster;
use serde::Serialize;

/// Why a [`PathDomain`] cannot be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum AimecError {
    /// The path line is shorter than one step; its length \[m\].
    #[error("the path line needs at least two distinct points (it has a length of {0} m)")]
    ShortPath(f64),
    /// The domain width is not positive and finite; the width given \[m\].
    #[error("the domain width must be > 0 (got {0} m)")]
    Width(f64),
    /// The sampling step is not positive and finite; the step given \[m\].
    #[error("the sampling step must be > 0 (got {0} m)")]
    Step(f64),
}

/// The path-following grid: `ns` points along the line, `nl` across.
#[derive(Clone, Debug)]
pub struct PathDomain {
    /// distance along the path \[m\]
    pub s: Vec<f64>,
    /// distance across (left positive) \[m\]
    pub l: Vec<f64>,
    /// world coordinates of node (i, j) at `i * nl + j`
    pub x: Vec<f64>,
    /// world y of node (i, j) at `i * nl + j` \[m\]
    pub y: Vec<f64>,
    /// area represented by each node \[m2\]
    pub area: Vec<f64>,
}

impl PathDomain {
    /// Number of points along the path (length of `s`).
    pub fn ns(&self) -> usize {
        self.s.len()
    }
    /// Number of points across the path (length of `l`).
    pub fn nl(&self) -> usize {
        self.l.len()
    }

    /// Resample `line` (world x, y) every `ds` metres and build normals of
    /// half-length `width / 2` sampled every `ds` metres.
    pub fn new(line: &[(f64, f64)], width: f64, ds: f64) -> Result<Self, AimecError> {
        if !(width > 0.0 && width.is_finite()) {
            return Err(AimecError::Width(width));
        }
        if !(ds > 0.0 && ds.is_finite()) {
            return Err(AimecError::Step(ds));
        }
        let mut cum = vec![0.0];
        for w in line.windows(2) {
            let d = (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1);
            cum.push(cum.last().copied().unwrap_or(0.0) + d);
        }
        let len = cum.last().copied().unwrap_or(0.0);
        if line.len() < 2 || len <= 0.0 || !len.is_finite() {
            return Err(AimecError::ShortPath(len));
        }
        let ns = (len / ds).floor() as usize + 1;
        let at = |s: f64| -> (f64, f64) {
            let k = cum.partition_point(|&c| c <= s).clamp(1, cum.len() - 1);
            let seg = cum[k] - cum[k - 1];
            let f = if seg > 0.0 { ((s - cum[k - 1]) / seg).clamp(0.0, 1.0) } else { 0.0 };
            let (a, b) = (line[k - 1], line[k]);
            (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1))
        };
        let s: Vec<f64> = (0..ns).map(|i| i as f64 * ds).collect();
        let pts: Vec<(f64, f64)> = s.iter().map(|&v| at(v)).collect();
        let nh = (width / 2.0 / ds).floor() as i64;
        let l: Vec<f64> = (-nh..=nh).map(|j| j as f64 * ds).collect();
        let nl = l.len();
        let mut x = vec![0.0; ns * nl];
        let mut y = vec![0.0; ns * nl];
        for i in 0..ns {
            // centred tangent (one-sided at the ends), from the resampled line
            let (a, b) = if ns == 1 {
                (line[0], line[line.len() - 1])
            } else {
                (pts[i.saturating_sub(1)], pts[(i + 1).min(ns - 1)])
            };
            let (tx, ty) = (b.0 - a.0, b.1 - a.1);
            let tn = tx.hypot(ty).max(1e-12);
            let (nx, ny) = (-ty / tn, tx / tn);
            for (j, lj) in l.iter().enumerate() {
                x[i * nl + j] = pts[i].0 + lj * nx;
                y[i * nl + j] = pts[i].1 + lj * ny;
            }
        }
        // node areas from the local Jacobian |dX/ds x dX/dl|
        let mut area = vec![0.0; ns * nl];
        for i in 0..ns {
            for j in 0..nl {
                let (i0, i1) = (i.saturating_sub(1), (i + 1).min(ns - 1));
                let (j0, j1) = (j.saturating_sub(1), (j + 1).min(nl - 1));
                let k = |a: usize, b: usize| a * nl + b;
                let (dsx, dsy, dsn) = (x[k(i1, j)] - x[k(i0, j)], y[k(i1, j)] - y[k(i0, j)], (i1 - i0).max(1) as f64);
                let (dlx, dly, dln) = (x[k(i, j1)] - x[k(i, j0)], y[k(i, j1)] - y[k(i, j0)], (j1 - j0).max(1) as f64);
                area[k(i, j)] = ((dsx * dly - dsy * dlx) / (dsn * dln)).abs();
            }
        }
        Ok(PathDomain { s, l, x, y, area })
    }

    /// Sample a raster at every node (bilinear; NaN, -9999 and outside = 0).
    pub fn sample(&self, r: &Raster<f64>) -> Vec<f64> {
        self.x.iter().zip(&self.y).map(|(&x, &y)| sample_world(r, x, y)).collect()
    }
}

fn clean(v: f64) -> f64 {
    if v.is_finite() && v != -9999.0 {
        v
    } else {
        0.0
    }
}

/// Bilinear value of a raster at world (x, y); 0 outside or where missing.
pub fn sample_world(r: &Raster<f64>, x: f64, y: f64) -> f64 {
    let g = &r.geom;
    let (lx, ly) = ((x - g.xll) / g.csz, (y - g.yll) / g.csz);
    let (fx, fy) = (lx.floor(), ly.floor());
    if !(fx >= 0.0 && fy >= 0.0 && fx + 1.0 < g.ncols as f64 && fy + 1.0 < g.nrows as f64) {
        // the last row / column: nearest cell
        let (i, j) = (lx.round(), ly.round());
        if i >= 0.0 && j >= 0.0 && (i as usize) < g.ncols && (j as usize) < g.nrows && (lx - i).abs() <= 0.5 && (ly - j).abs() <= 0.5 {
            return clean(r.get(i as usize, j as usize));
        }
        return 0.0;
    }
    let (i, j) = (fx as usize, fy as usize);
    let (dx, dy) = (lx - fx, ly - fy);
    clean(r.get(i, j)) * (1.0 - dx) * (1.0 - dy)
        + clean(r.get(i + 1, j)) * dx * (1.0 - dy)
        + clean(r.get(i, j + 1)) * (1.0 - dx) * dy
        + clean(r.get(i + 1, j + 1)) * dx * dy
}

/// The peak fields of one result (any may be missing except `ppr`).
pub struct Peaks<'a> {
    /// peak pressure \[kPa\]
    pub ppr: &'a Raster<f64>,
    /// peak flow thickness \[m\]
    pub pft: Option<&'a Raster<f64>>,
    /// peak flow velocity \[m/s\]
    pub pfv: Option<&'a Raster<f64>>,
}

/// Runout of one result.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Runout {
    /// distance along the path from its first point \[m\]
    pub s_m: f64,
    /// the point on the thalweg line at s_m (world coordinates)
    pub x: f64,
    /// world y of that point \[m\]
    pub y: f64,
    /// terrain elevation there, when a DEM was given \[m\]
    pub z: Option<f64>,
}

/// Area indicators with A as reference.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Areas {
    /// affected area of A and B (ppr >= threshold) inside the domain \[m2\]
    pub area_a_m2: f64,
    /// affected area of B \[m2\]
    pub area_b_m2: f64,
    /// true positive: affected in A and in B \[m2\]
    pub tp_m2: f64,
    /// false positive: affected in B only \[m2\]
    pub fp_m2: f64,
    /// false negative: affected in A only \[m2\]
    pub fn_m2: f64,
    /// true negative: affected in neither, inside the domain \[m2\]
    pub tn_m2: f64,
    /// TP / A, FP / A, FN / A, TN / (domain - A)
    pub tp_ratio: f64,
    /// FP / A [-]
    pub fp_ratio: f64,
    /// FN / A [-]
    pub fn_ratio: f64,
    /// TN / (domain - A) [-]
    pub tn_ratio: f64,
}

/// Max-along-path profiles (one value per `s`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Profiles {
    /// distance along the path of each profile value \[m\]
    pub s_m: Vec<f64>,
    /// largest peak pressure of A across the path \[kPa\]
    pub ppr_a: Vec<f64>,
    /// largest peak pressure of B across the path \[kPa\]
    pub ppr_b: Vec<f64>,
    /// largest peak flow thickness of A across the path, when given \[m\]
    pub pft_a: Option<Vec<f64>>,
    /// largest peak flow thickness of B across the path, when given \[m\]
    pub pft_b: Option<Vec<f64>>,
    /// largest peak flow velocity of A across the path, when given \[m/s\]
    pub pfv_a: Option<Vec<f64>>,
    /// largest peak flow velocity of B across the path, when given \[m/s\]
    pub pfv_b: Option<Vec<f64>>,
    /// thalweg elevation, when a DEM was given
    pub z: Option<Vec<f64>>,
}

/// The comparison of result B with the reference A along one path (`aimec.json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// a cell is affected where its peak pressure is at least this \[kPa\]
    pub threshold_kpa: f64,
    /// width of the path-following domain \[m\]
    pub domain_width_m: f64,
    /// sampling step along and across the path \[m\]
    pub step_m: f64,
    /// runout of A; None when A never reaches the threshold
    pub runout_a: Option<Runout>,
    /// runout of B; None when B never reaches the threshold
    pub runout_b: Option<Runout>,
    /// s_runout(B) - s_runout(A) \[m\]
    pub runout_diff_m: Option<f64>,
    /// area indicators of B against A
    pub areas: Areas,
    /// maxima over the domain
    pub max_ppr_a: f64,
    /// largest peak pressure of B \[kPa\]
    pub max_ppr_b: f64,
    /// largest peak flow thickness of A, when given \[m\]
    pub max_pft_a: Option<f64>,
    /// largest peak flow thickness of B, when given \[m\]
    pub max_pft_b: Option<f64>,
    /// largest peak flow velocity of A, when given \[m/s\]
    pub max_pfv_a: Option<f64>,
    /// largest peak flow velocity of B, when given \[m/s\]
    pub max_pfv_b: Option<f64>,
    /// the largest values across the path, per distance along it
    pub profiles: Profiles,
}

fn cross_max(d: &PathDomain, v: &[f64]) -> Vec<f64> {
    let nl = d.nl();
    (0..d.ns())
        .map(|i| v[i * nl..(i + 1) * nl].iter().copied().fold(0.0, f64::max))
        .collect()
}

/// Compare B against the reference A along `line`.
pub fn compare(
    a: &Peaks,
    b: &Peaks,
    line: &[(f64, f64)],
    width: f64,
    threshold_kpa: f64,
    dem: Option<&Raster<f64>>,
) -> Result<Comparison, AimecError> {
    let step = a.ppr.geom.csz.min(b.ppr.geom.csz);
    let d = PathDomain::new(line, width, step)?;
    let nl = d.nl();
    let pa = d.sample(a.ppr);
    let pb = d.sample(b.ppr);
    let ca = cross_max(&d, &pa);
    let cb = cross_max(&d, &pb);
    let mid = nl / 2;
    let z: Option<Vec<f64>> = dem.map(|r| (0..d.ns()).map(|i| sample_world(r, d.x[i * nl + mid], d.y[i * nl + mid])).collect());
    let runout = |c: &[f64]| {
        c.iter().rposition(|&v| v >= threshold_kpa).map(|i| Runout {
            s_m: d.s[i],
            x: d.x[i * nl + mid],
            y: d.y[i * nl + mid],
            z: z.as_ref().map(|z| z[i]),
        })
    };
    let (ra, rb) = (runout(&ca), runout(&cb));
    let (mut tp, mut fp, mut fnn, mut tn, mut aa, mut ab) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for k in 0..pa.len() {
        let (x, y) = (pa[k] >= threshold_kpa, pb[k] >= threshold_kpa);
        let w = d.area[k];
        match (x, y) {
            (true, true) => tp += w,
            (false, true) => fp += w,
            (true, false) => fnn += w,
            (false, false) => tn += w,
        }
        if x {
            aa += w;
        }
        if y {
            ab += w;
        }
    }
    let rest = tn + fp;
    let ratio = |v: f64, of: f64| if of > 0.0 { v / of } else { f64::NAN };
    let prof = |r: Option<&Raster<f64>>| r.map(|r| cross_max(&d, &d.sample(r)));
    let (fa, fb, va, vb) = (prof(a.pft), prof(b.pft), prof(a.pfv), prof(b.pfv));
    let mx = |v: &Option<Vec<f64>>| v.as_ref().map(|v| v.iter().copied().fold(0.0, f64::max));
    Ok(Comparison {
        threshold_kpa,
        domain_width_m: width,
        step_m: step,
        runout_diff_m: match (ra, rb) {
            (Some(x), Some(y)) => Some(y.s_m - x.s_m),
            _ => None,
        },
        runout_a: ra,
        runout_b: rb,
        areas: Areas {
            area_a_m2: aa,
            area_b_m2: ab,
            tp_m2: tp,
            fp_m2: fp,
            fn_m2: fnn,
            tn_m2: tn,
            tp_ratio: ratio(tp, aa),
            fp_ratio: ratio(fp, aa),
            fn_ratio: ratio(fnn, aa),
            tn_ratio: ratio(tn, rest),
        },
        max_ppr_a: ca.iter().copied().fold(0.0, f64::max),
        max_ppr_b: cb.iter().copied().fold(0.0, f64::max),
        max_pft_a: mx(&fa),
        max_pft_b: mx(&fb),
        max_pfv_a: mx(&va),
        max_pfv_b: mx(&vb),
        profiles: Profiles {
            s_m: d.s.clone(),
            ppr_a: ca,
            ppr_b: cb,
            pft_a: fa,
            pft_b: fb,
            pfv_a: va,
            pfv_b: vb,
            z,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use lawine_terrain::GridGeom;

    /// ppr = 10 kPa in a strip along x from x0 to x1, |y - 50| < hw, on a 2 m grid
    fn strip(x1: f64, hw: f64) -> Raster<f64> {
        let g = GridGeom::new(201, 51, 0.0, 0.0, 2.0);
        let mut r = Raster::filled(g.clone(), -9999.0);
        for j in 0..g.nrows {
            for i in 0..g.ncols {
                let (x, y) = g.centre(i, j);
                if x >= 20.0 && x <= x1 && (y - 50.0).abs() <= hw {
                    r.set(i, j, 10.0);
                }
            }
        }
        r
    }

    #[test]
    fn runout_difference_and_areas_of_two_strips() {
        let a = strip(300.0, 10.0);
        let b = strip(340.0, 10.0);
        let line = [(0.0, 50.0), (150.0, 50.0), (400.0, 50.0)];
        let pa = Peaks {
            ppr: &a,
            pft: None,
            pfv: None,
        };
        let pb = Peaks {
            ppr: &b,
            pft: None,
            pfv: None,
        };
        let c = compare(&pa, &pb, &line, 60.0, 1.0, None).unwrap();
        let ra = c.runout_a.unwrap();
        assert!(c.runout_b.is_some());
        // bilinear sampling reaches 1 kPa 0.9 cell beyond the last wet centre
        assert!((ra.s_m - 300.0).abs() <= 2.0, "{ra:?}");
        assert!((c.runout_diff_m.unwrap() - 40.0).abs() <= 2.0, "{:?}", c.runout_diff_m);
        assert!((ra.y - 50.0).abs() < 1e-9);
        // B covers A: no false negatives; false positives = 40 m / 280 m of A
        assert!(c.areas.fn_m2 < 1e-9);
        assert!((c.areas.tp_ratio - 1.0).abs() < 1e-9);
        assert!((c.areas.fp_ratio - 40.0 / 280.0).abs() < 0.02, "{:?}", c.areas);
        // the domain is 60 m wide, so the reference strip (~22 m) is ~1/3 of it
        assert!(c.areas.tn_ratio > 0.5 && c.areas.tn_ratio < 1.0);
        // swapping the roles swaps false positives and negatives
        let d = compare(&pb, &pa, &line, 60.0, 1.0, None).unwrap();
        assert!((d.areas.fn_m2 - c.areas.fp_m2).abs() < 1e-6);
        assert!((d.runout_diff_m.unwrap() + c.runout_diff_m.unwrap()).abs() < 1e-9);
    }

    #[test]
    fn path_domain_areas_add_up_on_a_bend() {
        // quarter circle of radius 200 m: the domain area is width x length
        let line: Vec<(f64, f64)> = (0..=90)
            .map(|k| (k as f64).to_radians())
            .map(|a| (200.0 * a.cos(), 200.0 * a.sin()))
            .collect();
        let d = PathDomain::new(&line, 100.0, 2.0).unwrap();
        let total: f64 = d.area.iter().sum();
        let len = d.s[d.ns() - 1];
        assert!(
            (total - 100.0 * len).abs() / (100.0 * len) < 0.03,
            "total {total} vs {}",
            100.0 * len
        );
        assert!(PathDomain::new(&[(0.0, 0.0)], 100.0, 2.0).is_err());
        assert!(PathDomain::new(&[(0.0, 0.0), (0.0, 0.0)], 100.0, 2.0).is_err());
        assert_eq!(PathDomain::new(&line, 0.0, 2.0).unwrap_err(), AimecError::Width(0.0));
    }
}
