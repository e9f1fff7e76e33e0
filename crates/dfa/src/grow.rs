//! Growth of the per-particle arrays: by a sixteenth, not by doubling. A run whose particle
//! count grows by a few particles (splitting, secondary releases) would otherwise double the
//! capacity of every per-particle array at once (`Vec`'s amortised growth): up to twice
//! the memory per particle for a handful of particles.

/// Spare capacity a growing array gets: a sixteenth of its length, at least 256 elements.
#[inline]
pub(crate) fn slack(len: usize) -> usize {
    (len / 16).max(256)
}

/// Make room for `extra` more elements of `v`: when its capacity is short, it grows to the
/// new length plus [`slack`] (a reallocation once every sixteenth of growth); an array
/// without any capacity yet (its first sizing) gets exactly the new length.
#[inline]
pub(crate) fn reserve<T>(v: &mut Vec<T>, extra: usize) {
    if v.capacity() - v.len() < extra {
        let spare = if v.capacity() == 0 { 0 } else { slack(v.len() + extra) };
        v.reserve_exact(extra + spare);
    }
}

/// `v.resize(n, fill)` with the growth of [`reserve`].
#[inline]
pub(crate) fn resize<T: Clone>(v: &mut Vec<T>, n: usize, fill: T) {
    reserve(v, n.saturating_sub(v.len()));
    v.resize(n, fill);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One particle more than the capacity adds a sixteenth (or 256), not as much again;
    /// a shorter or equal length leaves the capacity alone; a first sizing is exact.
    #[test]
    fn arrays_grow_by_a_sixteenth_not_by_doubling() {
        let mut v = vec![0.0f64; 32_000];
        v.shrink_to_fit();
        resize(&mut v, 32_001, 1.0);
        assert_eq!(v.len(), 32_001);
        assert!(
            v.capacity() >= 32_001 && v.capacity() <= 32_001 + 2_001,
            "capacity {}",
            v.capacity()
        );
        assert_eq!(v[32_000], 1.0);
        let c = v.capacity();
        resize(&mut v, 31_000, 0.0);
        resize(&mut v, c, 0.0);
        assert_eq!(v.capacity(), c);
        // the first sizing is exact
        let mut e: Vec<f64> = Vec::new();
        resize(&mut e, 1000, 0.0);
        assert_eq!(e.capacity(), 1000);
    }
}
