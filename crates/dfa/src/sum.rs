//! Deterministic sums: fixed chunks added in order, so that a sum does not depend on the
//! number of threads. The bottom of the crate: depends on nothing in it.

use rayon::prelude::*;

/// Deterministic sum (fixed chunking, independent of the thread count).
pub fn sum_fixed(v: &[f64]) -> f64 {
    sum_fixed_by(v.len(), |k| v[k])
}

/// Deterministic sum of `f(0..n)`: fixed chunks, summed in order, so the
/// result does not depend on the number of threads. Never allocates: the
/// chunk sums of a batch of 64 chunks are formed in parallel in an array
/// on the stack, then added to the total in chunk order (the same additions in
/// the same order for any batch size).
pub fn sum_fixed_by(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    let nch = n.div_ceil(CH);
    if nch <= 16 {
        // the same chunks summed the same way, on this thread
        let mut parts = [0.0f64; 16];
        chunk_sums(n, &f, 0, &mut parts[..nch]);
        return parts[..nch].iter().fold(0.0, |a, &b| a + b);
    }
    let mut tot = 0.0;
    let mut parts = [0.0f64; BATCH];
    for b0 in (0..nch).step_by(BATCH) {
        let nb = BATCH.min(nch - b0);
        parts[..nb]
            .par_chunks_mut(LANES)
            .enumerate()
            .for_each(|(i, p)| chunk_sums(n, &f, b0 + i * LANES, p));
        tot = parts[..nb].iter().fold(tot, |a, &b| a + b);
    }
    tot
}

/// Particles (terms) per chunk of [`sum_fixed_by`].
const CH: usize = 4096;

/// Chunks summed side by side by [`chunk_sums`].
const LANES: usize = 8;

/// The sums of the chunks `c0..c0 + out.len()` of `f(0..n)` into `out`, each the terms of its
/// chunk added one after the other from 0 (a fold); the full chunks [`LANES`] at a time, one
/// term of each in turn, so that their chains of additions overlap instead of waiting on each
/// other (each chunk's sum the same additions in the same order: the same bits; a group of
/// fewer than [`LANES`] in 1, 2 or 4 lanes, [`group`]).
fn chunk_sums(n: usize, f: &impl Fn(usize) -> f64, c0: usize, out: &mut [f64]) {
    let full = (n / CH).saturating_sub(c0).min(out.len());
    let (whole, rest) = out.split_at_mut(full);
    for (g, o) in whole.chunks_mut(LANES).enumerate() {
        let first = c0 + g * LANES;
        // a short group in fewer lanes (a small run's two or three chunks took eight)
        match o.len() {
            1 => group::<1>(f, first, o),
            2 => group::<2>(f, first, o),
            3 | 4 => group::<4>(f, first, o),
            _ => group::<LANES>(f, first, o),
        }
    }
    // the last chunk, shorter
    for (l, v) in rest.iter_mut().enumerate() {
        let c = c0 + full + l;
        *v = (c * CH..((c + 1) * CH).min(n)).fold(0.0, |s, k| s + f(k));
    }
}

/// The sums of the `o.len() <= N` full chunks from chunk `first` into `o`, `N` lanes side by
/// side ([`chunk_sums`]; lanes past `o.len()` repeat its last chunk, not used).
#[inline(always)]
fn group<const N: usize>(f: &impl Fn(usize) -> f64, first: usize, o: &mut [f64]) {
    let base: [usize; N] = std::array::from_fn(|l| (first + l.min(o.len() - 1)) * CH);
    let mut s = [0.0f64; N];
    for i in 0..CH {
        for l in 0..N {
            s[l] += f(base[l] + i);
        }
    }
    o.copy_from_slice(&s[..o.len()]);
}

/// Chunk sums formed in parallel at a time by [`sum_fixed_by`].
const BATCH: usize = 64;

#[cfg(test)]
mod tests {
    use super::*;

    /// The chunk sums added in order, as the sum is defined (the reference).
    fn reference(v: &[f64]) -> f64 {
        v.chunks(4096).map(|c| c.iter().fold(0.0, |s, &x| s + x)).fold(0.0, |a, b| a + b)
    }

    #[test]
    fn sums_of_many_chunks_are_the_chunk_sums_in_order_on_any_thread_count() {
        // values whose sum depends on the order of the additions
        let v: Vec<f64> = (0u64..4096 * 150 + 17)
            .map(|k| ((k * 7919) % 1000) as f64 * 1e-3 + if k % 97 == 0 { 1e12 } else { 0.0 })
            .collect();
        for n in [
            0,
            1,
            4096 + 1,
            4096 * 2 + 7,
            4096 * 3,
            4096 * 5 + 3,
            4096 * 11,
            4096 * 16,
            4096 * 16 + 1,
            4096 * 16 + 4095,
            4096 * 64,
            4096 * 64 + 5,
            4096 * 129,
            v.len(),
        ] {
            let want = reference(&v[..n]);
            for threads in [1, 2, 3] {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                let got = pool.install(|| sum_fixed(&v[..n]));
                assert_eq!(got.to_bits(), want.to_bits(), "n = {n}, {threads} threads");
            }
        }
    }
}
