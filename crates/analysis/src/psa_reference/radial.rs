//! The axisymmetric collapse of a cylinder of heavy fluid on flat ground
//! (docs/psa.md, verification set-up 5): a fine 1-D finite-volume solution of
//! the shallow-water equations with reduced gravity `g'` \[m/s2\] in the radius
//! r \[m\],
//!
//! ```text
//! h_t + (1/r) (r h u)_r = 0
//! (h u)_t + (1/r) (r h u^2)_r + (g' h^2 / 2)_r = 0
//! ```
//!
//! with `h = h0` for `r < r0` and dry beyond at t = 0, `u = 0`.
//!
//! Numerics: cells of equal width on `\[0, R\]`, the state stored as the
//! volume and momentum per radian `V_i = A_i h_i`, `W_i = A_i h_i u_i` with
//! `A_i = (r_{i+1/2}^2 - r_{i-1/2}^2) / 2`; HLL fluxes (dry-front wave speeds
//! `u -+ 2c`, Toro) on MUSCL-minmod reconstructions of `h` and `u`; SSP-RK2
//! (Heun). Written as `(r h u)_t + (r (h u^2 + p))_r = p` with `p = g' h^2 / 2`,
//! the geometric source of cell i is `p_bar (r_{i+1/2} - r_{i-1/2})`, `p_bar`
//! Simpson's mean of `p` over the reconstructed linear `h` in the cell, and
//! it is combined with the face pressures as
//! `r_{i+1/2} (F_{i+1/2} - p_bar) - r_{i-1/2} (F_{i-1/2} - p_bar)`: a lake at
//! rest stays at rest to rounding. The face flux at r = 0 is multiplied by
//! r = 0 (reflective centre; the reconstruction mirrors `h` and `-u`), the
//! outer boundary is a wall that the front must not reach
//! ([`RadialError::FrontAtBoundary`], checked when it starts dry). The volume `2 pi sum V_i` changes
//! only by rounding. Time step
//! `dt = cfl min_f (A_i / r_{i+1/2}) / s_f` (the cell's volume over the face
//! length, `s_f` the face's largest HLL speed); cfl 0.4.

/// Why the solver stopped.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RadialError {
    /// the fluid reached the outer wall: use a larger `r_max`
    #[error("the front reached the outer boundary r = {r_max} m at t = {t} s")]
    FrontAtBoundary {
        /// outer radius \[m\]
        r_max: f64,
        /// time \[s\]
        t: f64,
    },
    /// a parameter out of range
    #[error("invalid input: {0}")]
    Invalid(String),
}

/// The collapse set-up and the grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadialCollapse {
    /// initial cylinder radius r0 \[m\]
    pub r0: f64,
    /// initial height h0 \[m\]
    pub h0: f64,
    /// reduced gravity `g' = g drho / rho` \[m/s2\]
    pub g_reduced: f64,
    /// outer radius of the grid R \[m\] (a wall)
    pub r_max: f64,
    /// number of cells on \[0, R\]
    pub cells: usize,
    /// Courant number (<= 0.5)
    pub cfl: f64,
    /// slab geometry instead (r read as a Cartesian x, all face lengths 1):
    /// the same scheme on the planar dam break, to check it against
    /// [`super::ritter::Ritter`] (dam at x = r0, wall at x = 0)
    pub planar: bool,
}

/// The solution at one time.
#[derive(Clone, Debug, PartialEq)]
pub struct RadialSnapshot {
    /// time \[s\]
    pub t: f64,
    /// cell width \[m\]
    pub dr: f64,
    /// cell centres \[m\]
    pub r: Vec<f64>,
    /// cell-average height \[m\]
    pub h: Vec<f64>,
    /// velocity (radial) \[m/s\] (0 in dry cells)
    pub u: Vec<f64>,
    /// slab geometry (see [`RadialCollapse::planar`])
    pub planar: bool,
}

impl RadialSnapshot {
    /// Linear interpolation of the cell values `v` at radius `r` \[m\]
    /// (constant inside the first half cell, 0 beyond the grid).
    fn interp(&self, v: &[f64], r: f64) -> f64 {
        let s = r / self.dr - 0.5;
        if s <= 0.0 {
            return v[0];
        }
        let i = s.floor() as usize;
        if i + 1 >= v.len() {
            return if i < v.len() { v[i] } else { 0.0 };
        }
        let w = s - i as f64;
        (1.0 - w) * v[i] + w * v[i + 1]
    }

    /// Height h \[m\] at radius `r` \[m\] (linear between cell centres).
    pub fn h_at(&self, r: f64) -> f64 {
        self.interp(&self.h, r)
    }

    /// Velocity u \[m/s\] at radius `r` \[m\] (linear between cell centres).
    pub fn u_at(&self, r: f64) -> f64 {
        self.interp(&self.u, r)
    }

    /// Volume `int 2 pi r h dr` \[m3\] (exact for the cell averages; in slab
    /// geometry the area `int h dx` \[m2\]).
    pub fn volume(&self) -> f64 {
        if self.planar {
            return self.h.iter().sum::<f64>() * self.dr;
        }
        let s: f64 = self.h.iter().enumerate().map(|(i, &h)| h * (2 * i + 1) as f64).sum();
        std::f64::consts::PI * self.dr * self.dr * s
    }

    /// Front radius \[m\]: the outermost radius where `h` (linear between cell
    /// centres) falls to `h_threshold` \[m\]; 0 when nothing exceeds it.
    pub fn front_radius(&self, h_threshold: f64) -> f64 {
        match self.h.iter().rposition(|&h| h > h_threshold) {
            None => 0.0,
            Some(i) => {
                let next = self.h.get(i + 1).copied().unwrap_or(0.0);
                let w = (self.h[i] - h_threshold) / (self.h[i] - next);
                self.r[i] + w * self.dr
            }
        }
    }

    /// Front radius \[m\] extrapolated to h = 0: near a dry front on flat
    /// ground the wave speed `sqrt(g' h)` falls linearly to 0 (as in Ritter's
    /// fan), so `sqrt(h)` is extrapolated linearly through the outermost
    /// crossings of `4 h_threshold` and `h_threshold` \[m\] (exact for Ritter's
    /// profile): `2 r(h_threshold) - r(4 h_threshold)`. It skips the toe
    /// that numerical diffusion smears ahead of the front.
    pub fn front_radius_extrapolated(&self, h_threshold: f64) -> f64 {
        let (ra, rb) = (self.front_radius(4.0 * h_threshold), self.front_radius(h_threshold));
        2.0 * rb - ra
    }
}

/// u = m / h, 0 where the cell is dry (h <= h_dry).
fn velocity(h: f64, m: f64, h_dry: f64) -> f64 {
    if h > h_dry {
        m / h
    } else {
        0.0
    }
}

fn minmod(a: f64, b: f64) -> f64 {
    if a * b <= 0.0 {
        0.0
    } else if a.abs() < b.abs() {
        a
    } else {
        b
    }
}

impl RadialCollapse {
    /// A cylinder of radius `r0` \[m\], height `h0` \[m\] under reduced gravity
    /// `g_reduced` \[m/s2\]; grid R = 4 r0 with 4000 cells, cfl 0.4.
    pub fn new(r0: f64, h0: f64, g_reduced: f64) -> Self {
        RadialCollapse {
            r0,
            h0,
            g_reduced,
            r_max: 4.0 * r0,
            cells: 4000,
            cfl: 0.4,
            planar: false,
        }
    }

    /// Wave speed of the initial column `c0 = sqrt(g' h0)` \[m/s\].
    pub fn c0(&self) -> f64 {
        (self.g_reduced * self.h0).sqrt()
    }

    /// Initial volume `pi r0^2 h0` \[m3\] (slab: `r0 h0` \[m2\]).
    pub fn volume(&self) -> f64 {
        if self.planar {
            return self.r0 * self.h0;
        }
        std::f64::consts::PI * self.r0 * self.r0 * self.h0
    }

    /// The solution at the `times` \[s\] (ascending, >= 0).
    pub fn solve(&self, times: &[f64]) -> Result<Vec<RadialSnapshot>, RadialError> {
        let h0 = self.h0;
        let init = |ra: f64, rb: f64| {
            // exact cell average of the cylinder over the annulus (or slab) [ra, rb]
            let inner = self.r0.clamp(ra, rb);
            if self.planar {
                h0 * (inner - ra) / (rb - ra)
            } else {
                h0 * (inner * inner - ra * ra) / (rb * rb - ra * ra)
            }
        };
        self.solve_from(times, init)
    }

    /// As [`RadialCollapse::solve`] but from the initial height given as the
    /// cell average `h_init(r_a, r_b)` \[m\] over each annulus \[r_a, r_b\] \[m\]
    /// (at rest); `r0` and `h0` only set the dry tolerance.
    pub fn solve_from(&self, times: &[f64], h_init: impl Fn(f64, f64) -> f64) -> Result<Vec<RadialSnapshot>, RadialError> {
        let n = self.cells;
        if n < 4 || !(self.r_max > 0.0 && self.h0 > 0.0 && self.g_reduced > 0.0 && self.cfl > 0.0 && self.cfl <= 0.5) {
            return Err(RadialError::Invalid("need cells >= 4, r_max, h0, g' > 0, 0 < cfl <= 0.5".into()));
        }
        if times.iter().any(|&t| t.is_nan() || t < 0.0) || times.windows(2).any(|w| w[1] < w[0]) {
            return Err(RadialError::Invalid("times must be >= 0 and ascending".into()));
        }
        let dr = self.r_max / n as f64;
        let (area, face): (Vec<f64>, Vec<f64>) = if self.planar {
            (vec![dr; n], vec![1.0; n + 1])
        } else {
            (
                (0..n).map(|i| 0.5 * (2 * i + 1) as f64 * dr * dr).collect(),
                (0..=n).map(|i| i as f64 * dr).collect(),
            )
        };
        let mut v: Vec<f64> = (0..n).map(|i| area[i] * h_init(i as f64 * dr, (i + 1) as f64 * dr)).collect();
        let mut w = vec![0.0; n];
        // the outer wall must stay dry when it starts dry
        let check_wall = v[n - 3..].iter().all(|&vi| vi == 0.0);
        let mut solver = Stepper::new(self, &area, &face);
        let mut t = 0.0;
        let mut out = Vec::with_capacity(times.len());
        for &ts in times {
            while t < ts {
                let dt = solver.stable_dt(&v, &w).min(ts - t);
                solver.step(&mut v, &mut w, dt);
                t = if ts - t <= dt { ts } else { t + dt };
                // the wall must stay dry
                if check_wall && v[n - 3..].iter().zip(&area[n - 3..]).any(|(&vi, &a)| vi / a > 1e-9 * self.h0) {
                    return Err(RadialError::FrontAtBoundary { r_max: self.r_max, t });
                }
            }
            let h: Vec<f64> = v.iter().zip(&area).map(|(&vi, &a)| vi / a).collect();
            let u: Vec<f64> = (0..n).map(|i| solver.vel(h[i], w[i] / area[i])).collect();
            out.push(RadialSnapshot {
                t: ts,
                dr,
                r: (0..n).map(|i| (i as f64 + 0.5) * dr).collect(),
                h,
                u,
                planar: self.planar,
            });
        }
        Ok(out)
    }
}

/// Work arrays of the finite-volume update.
struct Stepper<'a> {
    g: f64,
    h_dry: f64,
    cfl: f64,
    area: &'a [f64],
    face: &'a [f64],
    hf: Vec<(f64, f64)>,
    flux: Vec<(f64, f64)>,
    speed: Vec<f64>,
    v1: Vec<f64>,
    w1: Vec<f64>,
    dv: Vec<f64>,
    dw: Vec<f64>,
}

impl<'a> Stepper<'a> {
    fn new(p: &RadialCollapse, area: &'a [f64], face: &'a [f64]) -> Self {
        let n = area.len();
        Stepper {
            g: p.g_reduced,
            h_dry: 1e-12 * p.h0,
            cfl: p.cfl,
            area,
            face,
            hf: vec![(0.0, 0.0); n],
            flux: vec![(0.0, 0.0); n + 1],
            speed: vec![0.0; n + 1],
            v1: vec![0.0; n],
            w1: vec![0.0; n],
            dv: vec![0.0; n],
            dw: vec![0.0; n],
        }
    }

    fn vel(&self, h: f64, m: f64) -> f64 {
        velocity(h, m, self.h_dry)
    }

    /// HLL flux (mass, momentum incl. pressure) and the largest |speed|.
    fn hll(&self, hl: f64, ul: f64, hr: f64, ur: f64) -> ((f64, f64), f64) {
        let (dl, dry_r) = (hl <= self.h_dry, hr <= self.h_dry);
        if dl && dry_r {
            return ((0.0, 0.0), 0.0);
        }
        let (cl, cr) = ((self.g * hl).sqrt(), (self.g * hr).sqrt());
        let (sl, sr) = if dry_r {
            (ul - cl, ul + 2.0 * cl)
        } else if dl {
            (ur - 2.0 * cr, ur + cr)
        } else {
            ((ul - cl).min(ur - cr), (ul + cl).max(ur + cr))
        };
        let fl = (hl * ul, hl * ul * ul + 0.5 * self.g * hl * hl);
        let fr = (hr * ur, hr * ur * ur + 0.5 * self.g * hr * hr);
        let s = sl.abs().max(sr.abs());
        let f = if sl >= 0.0 {
            fl
        } else if sr <= 0.0 {
            fr
        } else {
            let d = sr - sl;
            (
                (sr * fl.0 - sl * fr.0 + sl * sr * (hr - hl)) / d,
                (sr * fl.1 - sl * fr.1 + sl * sr * (hr * ur - hl * ul)) / d,
            )
        };
        (f, s)
    }

    /// Face values, fluxes and speeds of the state (v, w); the rates into dv, dw.
    fn rates(&mut self, v: &[f64], w: &[f64]) {
        let n = v.len();
        let (area, h_dry) = (self.area, self.h_dry);
        let h = |i: usize| v[i] / area[i];
        let prim = |i: isize| -> (f64, f64) {
            // ghosts: mirror at r = 0 and at the wall r = R
            let (j, s) = if i < 0 {
                ((-i - 1) as usize, -1.0)
            } else if i as usize >= n {
                (2 * n - 1 - i as usize, -1.0)
            } else {
                (i as usize, 1.0)
            };
            let hj = h(j);
            (hj, s * velocity(hj, w[j] / area[j], h_dry))
        };
        // reconstructed (h, u) at the left and right face of each cell
        let mut left = vec![(0.0, 0.0); n];
        let mut right = vec![(0.0, 0.0); n];
        for i in 0..n {
            let (a, b, c) = (prim(i as isize - 1), prim(i as isize), prim(i as isize + 1));
            let sh = minmod(b.0 - a.0, c.0 - b.0);
            let su = minmod(b.1 - a.1, c.1 - b.1);
            left[i] = (b.0 - 0.5 * sh, b.1 - 0.5 * su);
            right[i] = (b.0 + 0.5 * sh, b.1 + 0.5 * su);
            self.hf[i] = (left[i].0, right[i].0);
        }
        // reflective: no mass through r = 0 (there the face length is 0 anyway)
        self.flux[0] = (0.0, 0.5 * self.g * left[0].0 * left[0].0);
        self.speed[0] = 0.0;
        for f in 1..n {
            let (l, r) = (right[f - 1], left[f]);
            let (fl, s) = self.hll(l.0, l.1, r.0, r.1);
            self.flux[f] = fl;
            self.speed[f] = s;
        }
        self.flux[n] = (0.0, 0.5 * self.g * right[n - 1].0 * right[n - 1].0);
        self.speed[n] = 0.0;
        for i in 0..n {
            let (hm, hp) = self.hf[i];
            let hc = h(i);
            let pbar = 0.5 * self.g * (hm * hm + 4.0 * hc * hc + hp * hp) / 6.0;
            let (rm, rp) = (self.face[i], self.face[i + 1]);
            self.dv[i] = -(rp * self.flux[i + 1].0 - rm * self.flux[i].0);
            self.dw[i] = -(rp * (self.flux[i + 1].1 - pbar) - rm * (self.flux[i].1 - pbar));
        }
    }

    fn stable_dt(&mut self, v: &[f64], w: &[f64]) -> f64 {
        self.rates(v, w);
        let mut dt = f64::INFINITY;
        for f in 1..self.speed.len() - 1 {
            if self.speed[f] > 0.0 {
                dt = dt.min(self.area[f - 1] / self.face[f] / self.speed[f]);
            }
        }
        self.cfl * dt
    }

    /// One SSP-RK2 step (the rates of (v, w) are those of the last `stable_dt`).
    fn step(&mut self, v: &mut [f64], w: &mut [f64], dt: f64) {
        let n = v.len();
        for i in 0..n {
            self.v1[i] = v[i] + dt * self.dv[i];
            self.w1[i] = w[i] + dt * self.dw[i];
        }
        let (v1, w1) = (std::mem::take(&mut self.v1), std::mem::take(&mut self.w1));
        self.rates(&v1, &w1);
        for i in 0..n {
            v[i] = 0.5 * (v[i] + v1[i] + dt * self.dv[i]);
            w[i] = 0.5 * (w[i] + w1[i] + dt * self.dw[i]);
        }
        self.v1 = v1;
        self.w1 = w1;
    }
}

#[cfg(test)]
mod tests {
    use super::super::ritter::Ritter;
    use super::*;

    fn setup(cells: usize) -> RadialCollapse {
        // r0 = 100 m, h0 = 20 m, drho = 2 kg/m3 in air: g' = 9.81 * 2/3 m/s2
        RadialCollapse {
            cells,
            r_max: 3.0 * 100.0,
            ..RadialCollapse::new(100.0, 20.0, 9.81 * 2.0 / 3.0)
        }
    }

    #[test]
    fn lake_at_rest_stays_at_rest() {
        let p = setup(400);
        let s = &p.solve_from(&[50.0], |_, _| 7.0).unwrap()[0];
        let umax = s.u.iter().fold(0.0f64, |m, &u| m.max(u.abs()));
        let dh = s.h.iter().fold(0.0f64, |m, &h| m.max((h - 7.0).abs()));
        assert!(umax < 1e-12 && dh < 1e-12 * 7.0, "max |u| {umax}, max |h - h0| {dh}");
    }

    #[test]
    fn planar_mode_matches_ritter() {
        // the same scheme in slab geometry against the exact dam break (dam at x = r0)
        let mut errs = Vec::new();
        for n in [750, 1500, 3000] {
            let p = RadialCollapse { planar: true, ..setup(n) };
            let r = Ritter {
                h0: p.h0,
                g_reduced: p.g_reduced,
            };
            let t = 0.5 * p.r0 / p.c0();
            let s = &p.solve(&[t]).unwrap()[0];
            assert!((s.volume() - p.volume()).abs() < 1e-12 * p.volume());
            let e: f64 = s.r.iter().zip(&s.h).map(|(&x, &h)| (h - r.h_u(x - p.r0, t).0).abs() * s.dr).sum();
            errs.push(e / (p.h0 * p.r0));
        }
        assert!(errs[2] < 2e-3 && errs[1] < errs[0] && errs[2] < errs[1], "L1 errors {errs:?}");
    }

    #[test]
    fn volume_is_conserved_and_height_stays_positive() {
        let p = RadialCollapse {
            r_max: 4.0 * 100.0,
            ..setup(2000)
        };
        let t1 = p.r0 / p.c0();
        let snaps = p.solve(&[0.0, 0.5 * t1, t1, 1.4 * t1]).unwrap();
        let v0 = p.volume();
        for s in &snaps {
            assert!((s.volume() - v0).abs() < 1e-12 * v0, "t = {}: volume {} vs {v0}", s.t, s.volume());
            assert!(s.h.iter().all(|&h| h >= 0.0));
        }
    }

    #[test]
    fn early_front_runs_at_the_planar_ritter_speed() {
        let p = setup(3000);
        let t = 0.25 * p.r0 / p.c0();
        let s = &p.solve(&[t]).unwrap()[0];
        let travel = 2.0 * p.c0() * t;
        let rf = s.front_radius_extrapolated(1e-3 * p.h0);
        // the same scheme in slab geometry: the curvature does not change the early front
        let planar = &RadialCollapse { planar: true, ..p }.solve(&[t]).unwrap()[0];
        let rp = planar.front_radius_extrapolated(1e-3 * p.h0);
        assert!((rf - rp).abs() < 0.02 * travel, "radial front {rf} vs planar {rp}");
        // the scheme's front lags the exact dry front slowly converging (2 % at 3000 cells)
        assert!(
            (rf - (p.r0 + travel)).abs() < 0.03 * (p.r0 + travel),
            "front {rf} vs {}",
            p.r0 + travel
        );
        // at the initial edge Ritter gives 4/9 h0 and 2/3 c0, up to curvature O(c0 t / r0)
        let (h, u) = (s.h_at(p.r0), s.u_at(p.r0));
        eprintln!("at r0: h/h0 {} u/c0 {}", h / p.h0, u / p.c0());
        assert!((h / p.h0 - 4.0 / 9.0).abs() < 0.05 && (u / p.c0() - 2.0 / 3.0).abs() < 0.05);
        // the centre has not been reached yet
        assert!((s.h_at(0.0) - p.h0).abs() < 1e-9 * p.h0 && s.u_at(0.0).abs() < 1e-9);
    }

    #[test]
    fn converges_with_resolution() {
        let t1 = 100.0 / setup(10).c0();
        let runs: Vec<RadialSnapshot> = [500, 1000, 2000, 4000]
            .iter()
            .map(|&n| setup(n).solve(&[t1]).unwrap().remove(0))
            .collect();
        // L1 distance (per unit r0 h0) of each run to the next finer, on the coarse cells
        let dist = |a: &RadialSnapshot, b: &RadialSnapshot| -> f64 {
            let s: f64 = (0..a.h.len())
                .map(|k| (a.h[k] - 0.5 * (b.h[2 * k] + b.h[2 * k + 1])).abs() * a.dr)
                .sum();
            s / (100.0 * 20.0)
        };
        let d: Vec<f64> = runs.windows(2).map(|w| dist(&w[0], &w[1])).collect();
        let fronts: Vec<f64> = runs.iter().map(|s| s.front_radius_extrapolated(1e-3 * 20.0)).collect();
        eprintln!("L1 differences {d:?}, fronts {fronts:?}");
        assert!(d[1] < 0.7 * d[0] && d[2] < 0.7 * d[1], "{d:?}");
        let df: Vec<f64> = fronts.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
        assert!(df[1] < df[0] && df[2] < df[1], "{fronts:?}");
    }
}
