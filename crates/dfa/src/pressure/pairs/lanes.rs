//! The layout the pair sums' paths share (`pressure/pairs.rs` and its `portable`, `avx2` and
//! `avx512` files): groups of eight candidates, the particle's sixteen own lanes and the fixed
//! order in which they are added, the bands of candidates, the sums a job writes and the
//! kernel's constants in single precision.

use crate::neighbours::REACH;
use crate::pressure::sph::Kernel;

/// Candidates per group: one AVX2 vector of eight f32.
pub(crate) const LANES: usize = 8;

/// Lanes of a particle's own partial sums: candidate `q` of a band adds into lane `q mod 16`
/// (two groups of eight, one AVX-512 vector), so that consecutive groups do not wait for each
/// other's sums.
pub(crate) const OWN: usize = 2 * LANES;

/// The candidate bands of one particle: the rest of its row's band, then one band per row above.
pub(crate) type Bands = [std::ops::Range<usize>; REACH + 1];

/// The x, y, z sums of the rows one job writes.
pub(crate) type Sums<'a> = [&'a mut [f32]; 3];

/// Kernel constants in single precision.
#[derive(Clone, Copy)]
pub(crate) struct Kernel32 {
    pub(crate) rk: f32,
    pub(crate) rk2: f32,
    pub(crate) rmin: f32,
}

impl Kernel32 {
    pub(crate) fn of(kn: &Kernel) -> Self {
        Kernel32 {
            rk: kn.rk as f32,
            rk2: (kn.rk * kn.rk) as f32,
            rmin: kn.rmin() as f32,
        }
    }
}

/// The sixteen lanes of the partial sums added in f64 in a fixed order: lane `l` and lane
/// `l + 8` first, then the eight sums by the tree ((w0 + w1) + (w2 + w3)) + ((w4 + w5) + (w6 +
/// w7)).
#[inline]
pub(crate) fn lane_sums(acc: &[[f32; OWN]; 3]) -> [f64; 3] {
    let lanes = |a: [f32; OWN]| {
        let w: [f64; LANES] = std::array::from_fn(|l| f64::from(a[l]) + f64::from(a[l + LANES]));
        ((w[0] + w[1]) + (w[2] + w[3])) + ((w[4] + w[5]) + (w[6] + w[7]))
    };
    [lanes(acc[0]), lanes(acc[1]), lanes(acc[2])]
}
