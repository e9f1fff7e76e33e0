//! Tests of `render.rs`.

use super::*;

#[test]
fn base64_matches_rfc4648_vectors() {
    for (i, o) in [
        ("", ""),
        ("f", "Zg=="),
        ("fo", "Zm8="),
        ("foo", "Zm9v"),
        ("foob", "Zm9vYg=="),
        ("fooba", "Zm9vYmE="),
        ("foobar", "Zm9vYmFy"),
    ] {
        assert_eq!(base64(i.as_bytes()), o);
    }
}

#[test]
fn nice_scales_and_labels() {
    assert_eq!(nice_scale(351.6), (400.0, 100.0));
    assert_eq!(nice_scale(12.05), (12.5, 2.5));
    assert_eq!(nice_scale(0.8), (0.8, 0.2));
    assert_eq!(tick_label(2.5, 2.5), "2.5");
    assert_eq!(tick_label(300.0, 100.0), "300");
    assert_eq!(round_length(480.0), 200.0);
    assert_eq!(round_length(999.0), 500.0);
    assert_eq!(tick_label(0.4, 0.2), "0.4");
    assert_eq!(tick_label(0.25, 0.25), "0.25");
}

#[test]
fn contour_of_a_cone_is_closed_around_its_top() {
    let n = 11;
    let v: Vec<f64> = (0..n * n)
        .map(|c| 5.0 - (((c % n) as f64 - 5.0).powi(2) + ((c / n) as f64 - 5.0).powi(2)).sqrt())
        .collect();
    let win = Window {
        i0: 0,
        i1: n - 1,
        j0: 0,
        j1: n - 1,
    };
    let segs = contour_segments(&v, n, win, 2.0, 0.0);
    assert!(segs.len() > 12);
    for (a, b) in segs {
        for p in [a, b] {
            let r = ((p.0 - 5.0).powi(2) + (p.1 - 5.0).powi(2)).sqrt();
            assert!((r - 3.0).abs() < 0.3, "{p:?} at r = {r}");
        }
    }
}

#[test]
fn contours_of_several_levels_are_those_of_each_level() {
    // a tilted, bumpy surface with a nodata hole; more rows than one parallel band (32)
    let n = 75;
    let mut v: Vec<f64> = (0..n * n)
        .map(|c| {
            let (x, y) = ((c % n) as f64, (c / n) as f64);
            10.0 * x + 3.0 * y + 7.0 * (0.5 * x).sin() * (0.3 * y).cos()
        })
        .collect();
    v[5 * n + 7] = f64::NAN;
    let win = Window {
        i0: 0,
        i1: n - 1,
        j0: 0,
        j1: n - 1,
    };
    let levels: Vec<f64> = (0..100).map(|k| 10.0 * k as f64).collect();
    let all = contour_levels(&v, n, win, &levels, f64::NAN);
    assert_eq!(all.len(), levels.len());
    assert!(all.iter().filter(|s| !s.is_empty()).count() > 60);
    for (level, segs) in levels.iter().zip(&all) {
        let brute = {
            // every cell tried, as before the level ranges
            let mut out = vec![];
            for j in 0..n - 1 {
                for i in 0..n - 1 {
                    let c = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
                    let val = c.map(|(a, b)| v[b * n + a]);
                    cell_segments(c, val, *level, &mut out);
                }
            }
            out
        };
        assert_eq!(segs, &brute, "level {level}");
        assert!(
            segs.iter().all(|(a, b)| [a.0, a.1, b.0, b.1].iter().all(|c| c.is_finite())),
            "no NaN ends at nodata"
        );
    }
}
