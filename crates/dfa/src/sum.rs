//! Deterministic sums: fixed chunks added in order, so that a sum does not depend on the
//! number of threads. The bottom of the crate: depends on nothing in it.

use rayon::prelude::*;

/// Deterministic sum (fixed chunking, independent of the thread count).
pub fn sum_fixed(v: &[f64]) -> f64 {
    sum_fixed_by(v.len(), |k| v[k])
}

/// Deterministic sum of `f(0..n)`: fixed chunks, summed in order, so the
/// result does not depend on the number of threads.
pub fn sum_fixed_by(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    const CH: usize = 4096;
    let nch = n.div_ceil(CH);
    let chunk = |c: usize| (c * CH..((c + 1) * CH).min(n)).fold(0.0, |s, k| s + f(k));
    if nch <= 16 {
        // the same chunks summed the same way, on this thread (and without allocating)
        return (0..nch).fold(0.0, |tot, c| tot + chunk(c));
    }
    let parts: Vec<f64> = (0..nch).into_par_iter().map(chunk).collect();
    parts.iter().fold(0.0, |a, &b| a + b)
}
