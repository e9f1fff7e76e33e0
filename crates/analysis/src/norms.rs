//! Error norms between a numerical and a reference field (com1DFA
//! `ana1Tests/analysisTools`): relative L2 `||num - ref||_2 / ||ref||_2`
//! and relative Lmax `max|num - ref| / max|ref|`. The cell area factor of
//! the L2 norm is the same for both and cancels in the ratio.

/// Relative errors of one comparison.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct RelErrors {
    /// relative L2 error: `||a - b||_2 / ||b||_2` [-]
    pub l2: f64,
    /// relative Lmax error: `max |a - b| / max |b|` [-]
    pub lmax: f64,
}

/// Relative L2 and Lmax errors of scalar fields (same length). Cells where
/// either value is not finite count as 0. When the reference is zero
/// everywhere the absolute norms are returned (as com1DFA does).
pub fn rel_errors_scalar(num: &[f64], reference: &[f64]) -> RelErrors {
    assert_eq!(num.len(), reference.len(), "fields of different size");
    let (mut e2, mut r2, mut emax, mut rmax) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (&a, &b) in num.iter().zip(reference) {
        let a = if a.is_finite() { a } else { 0.0 };
        let b = if b.is_finite() { b } else { 0.0 };
        let d = a - b;
        e2 += d * d;
        r2 += b * b;
        emax = emax.max(d.abs());
        rmax = rmax.max(b.abs());
    }
    finish(e2, r2, emax, rmax)
}

/// Relative L2 and Lmax errors of vector fields given by components
/// (`num[c][k]`, `reference[c][k]`), using the Euclidean norm per cell.
pub fn rel_errors_vector(num: &[&[f64]], reference: &[&[f64]]) -> RelErrors {
    assert_eq!(num.len(), reference.len(), "vectors with different numbers of components");
    let n = reference.first().map_or(0, |r| r.len());
    let (mut e2, mut r2, mut emax, mut rmax) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for k in 0..n {
        let (mut d2, mut b2) = (0.0, 0.0);
        for c in 0..reference.len() {
            let a = num[c][k];
            let b = reference[c][k];
            let a = if a.is_finite() { a } else { 0.0 };
            let b = if b.is_finite() { b } else { 0.0 };
            d2 += (a - b) * (a - b);
            b2 += b * b;
        }
        e2 += d2;
        r2 += b2;
        emax = emax.max(d2.sqrt());
        rmax = rmax.max(b2.sqrt());
    }
    finish(e2, r2, emax, rmax)
}

fn finish(e2: f64, r2: f64, emax: f64, rmax: f64) -> RelErrors {
    RelErrors {
        l2: if r2 > 0.0 { (e2 / r2).sqrt() } else { e2.sqrt() },
        lmax: if rmax > 0.0 { emax / rmax } else { emax },
    }
}

/// Least-squares slope of `log(err)` against `log(h)`: the observed order
/// of convergence. Pairs with a non-positive or non-finite value are
/// skipped; None with fewer than two usable pairs or no spread in `h`.
pub fn observed_order(h: &[f64], err: &[f64]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = h
        .iter()
        .zip(err)
        .filter(|(a, b)| a.is_finite() && b.is_finite() && **a > 0.0 && **b > 0.0)
        .map(|(a, b)| (a.ln(), b.ln()))
        .collect();
    linear_fit(&pts).map(|(slope, _)| slope)
}

/// Least-squares line `y = a x + b` through points; None when fewer than
/// two points or all x equal. Returns (a, b).
pub fn linear_fit(pts: &[(f64, f64)]) -> Option<(f64, f64)> {
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if sxx <= 1e-300 {
        return None;
    }
    let a = sxy / sxx;
    Some((a, my - a * mx))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_and_vector_norms() {
        let r = [0.0, 1.0, 2.0, 2.0];
        let n = [0.0, 1.0, 2.0, 2.0];
        assert_eq!(rel_errors_scalar(&n, &r), RelErrors { l2: 0.0, lmax: 0.0 });
        let n = [1.0, 1.0, 2.0, 2.0];
        let e = rel_errors_scalar(&n, &r);
        assert!((e.l2 - 1.0 / 3.0).abs() < 1e-12 && (e.lmax - 0.5).abs() < 1e-12);
        // NaN in the numerical field counts as 0
        let e = rel_errors_scalar(&[f64::NAN, 1.0, 2.0, 2.0], &r);
        assert_eq!(e.l2, 0.0);
        // a vector of two identical components: same relative error
        let v = rel_errors_vector(&[&n, &n], &[&r, &r]);
        assert!((v.l2 - 1.0 / 3.0).abs() < 1e-12 && (v.lmax - 0.5).abs() < 1e-12);
    }

    #[test]
    fn order_of_a_power_law() {
        let h = [1.0, 2.0, 4.0, 8.0];
        let e: Vec<f64> = h.iter().map(|x: &f64| 0.3 * x.powf(1.5)).collect();
        assert!((observed_order(&h, &e).unwrap() - 1.5).abs() < 1e-12);
        assert!(observed_order(&[1.0], &[1.0]).is_none());
        assert!(observed_order(&[2.0, 2.0], &[1.0, 3.0]).is_none());
    }
}
