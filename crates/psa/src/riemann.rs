//! The numerical flux through one cell face (docs/model.md §7.3): hydrostatic reconstruction
//! (Audusse et al. 2004) of the two face states against the higher of the two face elevations,
//! then HLL for the mixture mass and the normal momentum, with the dry-bed wave speeds
//! `u ± 2c` beside a dry side, and the snow and the tangential momentum carried upwind with the
//! mass flux (so a uniform snow concentration stays uniform and bounded).
//!
//! The pressure `½ g_e Δρ h²` has the local effective gravity as a coefficient, not under the
//! gradient: the flux's own pressure uses the face's `g_e` (mean of the two cells), and the
//! correction that returns each cell its own face pressure uses that cell's `g_e`, so that a
//! cloud at rest with a horizontal surface stays at rest exactly on any terrain.

/// A reconstructed state at one side of a face (primitive variables).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FaceState {
    /// cloud height [m]
    pub h: f64,
    /// surface elevation h + b [m]
    pub eta: f64,
    /// excess density Δρ [kg/m³]
    pub drho: f64,
    /// velocity normal to the face (positive from left to right) [m/s]
    pub un: f64,
    /// velocity along the face [m/s]
    pub ut: f64,
}

/// Fluxes through one face per metre of face [per second]; the normal momentum flux differs
/// for the two cells by their hydrostatic corrections.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FaceFlux {
    /// mixture mass [kg/(m s)]
    pub m: f64,
    /// suspended snow [kg/(m s)]
    pub s: f64,
    /// normal momentum leaving the left cell [kg/s²]
    pub pn_left: f64,
    /// normal momentum entering the right cell [kg/s²]
    pub pn_right: f64,
    /// tangential momentum [kg/s²]
    pub pt: f64,
}

/// Constants of the mixture the flux needs.
#[derive(Clone, Copy, Debug)]
pub struct Mixture {
    /// ambient air density [kg/m³]
    pub rho_a: f64,
    /// `1 - rho_a / rho_i`: Δρ h = S k
    pub k: f64,
}

impl Mixture {
    /// Snow per mixture mass S/M of a state of excess density `drho`.
    #[inline]
    pub fn concentration(&self, drho: f64) -> f64 {
        drho / (self.k * (self.rho_a + drho))
    }
}

/// The flux through a face between the states `l` and `r`; `g_l`, `g_r` are the effective
/// gravities of the two cells.
#[inline]
pub fn face_flux(mx: &Mixture, l: &FaceState, r: &FaceState, g_l: f64, g_r: f64) -> FaceFlux {
    if l.h <= 0.0 && r.h <= 0.0 {
        return FaceFlux::default();
    }
    let g = 0.5 * (g_l + g_r);
    // hydrostatic reconstruction: both sides against the higher face elevation
    let bl = l.eta - l.h;
    let br = r.eta - r.h;
    let bs = bl.max(br);
    // h* <= h: the face elevation only rises (min() against rounding)
    let hl = (l.eta - bs).max(0.0).min(l.h.max(0.0));
    let hr = (r.eta - bs).max(0.0).min(r.h.max(0.0));
    let (rho_l, rho_r) = (mx.rho_a + l.drho, mx.rho_a + r.drho);
    let (ml, mr) = (rho_l * hl, rho_r * hr);
    let (pl, pr) = (0.5 * g * l.drho * hl * hl, 0.5 * g * r.drho * hr * hr);
    let mut out = FaceFlux::default();
    if hl > 0.0 || hr > 0.0 {
        let cl = if hl > 0.0 { (g * l.drho.max(0.0) * hl / rho_l).sqrt() } else { 0.0 };
        let cr = if hr > 0.0 { (g * r.drho.max(0.0) * hr / rho_r).sqrt() } else { 0.0 };
        let (sl, sr) = if hr <= 0.0 {
            (l.un - cl, l.un + 2.0 * cl)
        } else if hl <= 0.0 {
            (r.un - 2.0 * cr, r.un + cr)
        } else {
            ((l.un - cl).min(r.un - cr), (l.un + cl).max(r.un + cr))
        };
        let (fm_l, fm_r) = (ml * l.un, mr * r.un);
        let (fp_l, fp_r) = (fm_l * l.un + pl, fm_r * r.un + pr);
        let (fm, fp) = if sl >= 0.0 {
            (fm_l, fp_l)
        } else if sr <= 0.0 {
            (fm_r, fp_r)
        } else {
            let inv = 1.0 / (sr - sl);
            (
                (sr * fm_l - sl * fm_r + sl * sr * (mr - ml)) * inv,
                (sr * fp_l - sl * fp_r + sl * sr * (fm_r - fm_l)) * inv,
            )
        };
        let (c_up, ut_up) = if fm >= 0.0 {
            (mx.concentration(l.drho), l.ut)
        } else {
            (mx.concentration(r.drho), r.ut)
        };
        out.m = fm;
        out.s = fm * c_up;
        out.pt = fm * ut_up;
        out.pn_left = fp;
        out.pn_right = fp;
    }
    // each cell gets back its own face pressure with its own g_e (well-balanced on any terrain)
    out.pn_left += 0.5 * (g_l * l.drho * l.h * l.h) - pl;
    out.pn_right += 0.5 * (g_r * r.drho * r.h * r.h) - pr;
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const MX: Mixture = Mixture {
        rho_a: 1.0,
        k: 1.0 - 1.0 / 917.0,
    };

    fn st(h: f64, b: f64, drho: f64, un: f64) -> FaceState {
        FaceState {
            h,
            eta: h + b,
            drho,
            un,
            ut: 0.0,
        }
    }

    #[test]
    fn at_rest_with_a_level_surface_only_the_cell_pressures_remain() {
        // a step in the terrain under a level surface: no mass flux, each side its own pressure
        let (l, r) = (st(10.0, 2.0, 3.0, 0.0), st(7.0, 5.0, 3.0, 0.0));
        let f = face_flux(&MX, &l, &r, 9.0, 8.0);
        assert_eq!(f.m, 0.0);
        assert_eq!(f.s, 0.0);
        assert!((f.pn_left - 0.5 * 9.0 * 3.0 * 100.0).abs() < 1e-9);
        assert!((f.pn_right - 0.5 * 8.0 * 3.0 * 49.0).abs() < 1e-9);
        // a wet cell beside higher dry ground: nothing moves
        let f = face_flux(&MX, &st(3.0, 0.0, 3.0, 0.0), &st(0.0, 5.0, 0.0, 0.0), 9.0, 9.0);
        assert_eq!(f.m, 0.0);
    }

    #[test]
    fn consistent_with_the_physical_flux_and_upwind_concentration() {
        // equal states on flat ground: the exact flux
        let s = st(4.0, 0.0, 2.0, 5.0);
        let f = face_flux(&MX, &s, &s, 9.81, 9.81);
        let m = 3.0 * 4.0;
        assert!((f.m - m * 5.0).abs() < 1e-12);
        assert!((f.pn_left - (m * 25.0 + 0.5 * 9.81 * 2.0 * 16.0)).abs() < 1e-9);
        assert!((f.s - f.m * MX.concentration(2.0)).abs() < 1e-12);
        // a dry right side: the front wave u + 2c bounds the speeds, mass moves right
        let f = face_flux(&MX, &st(4.0, 0.0, 2.0, 0.0), &st(0.0, 0.0, 0.0, 0.0), 9.81, 9.81);
        assert!(f.m > 0.0 && f.s > 0.0 && f.s < f.m);
    }
}
