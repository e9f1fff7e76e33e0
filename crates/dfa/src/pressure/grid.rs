//! Legacy auxiliary-grid thickness gradient (pre-2015 SamosAT "standard"
//! mode, model.md §4.7): particle masses are distributed bilinearly to the
//! cell centres, the thickness there is mass / (rho * cell area), and each
//! particle feels the gradient of the bilinear interpolant of that grid
//! thickness inside its own square of four cell centres. An isolated particle
//! is therefore pushed towards the centre of its square — the artefact the
//! 2015 SPH method removed.

use lawine_terrain::Stencil;

/// Force `-m g grad h` \[N\] (horizontal components; reprojected later) from the
/// flow thickness `ft` at the four cells of the stencil `s` (in the order of `Stencil::cells`).
#[inline]
pub fn force(m: f64, g: f64, s: &Stencil, csz: f64, ft: [f64; 4]) -> [f64; 3] {
    let [h00, h10, h01, h11] = ft;
    // recover fractional position from the weights
    let fx = s.w[1] + s.w[3];
    let fy = s.w[2] + s.w[3];
    let dhdx = ((1.0 - fy) * (h10 - h00) + fy * (h11 - h01)) / csz;
    let dhdy = ((1.0 - fx) * (h01 - h00) + fx * (h11 - h10)) / csz;
    [-m * g * dhdx, -m * g * dhdy, 0.0]
}
