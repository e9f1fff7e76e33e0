//! Set-ups shared by the dfa test binaries.

use lawine_terrain::{topo, Raster};

/// A parabolic slope 600 m x 200 m (5 m cells) with a 1.5 m disc release of 20 m radius
/// near its top: the avalanche of the step-path tests.
pub fn slope_case() -> (Raster<f64>, Vec<f64>) {
    let dem = topo::parabola(600.0, 200.0, 5.0, 200.0, 450.0, 10.0);
    let rel = topo::disc_release(&dem, 60.0, 100.0, 20.0, 1.5);
    (dem, rel)
}
