//! Tests of the ESRI ASCII grid reader and writer (`asc.rs`).
use super::parse_value;

/// Integer tokens take the integer path, the rest `str::parse`: the same value (and sign
/// of zero) as `str::parse` for every token, `None` where it fails.
#[test]
fn grid_values_parse_as_str_parse_does() {
    let toks = [
        "-9999",
        "0",
        "-0",
        "7",
        "007",
        "-123456789012345",
        "999999999999999",
        "1234567890123456",
        "-1234567890123456789",
        "2.5",
        "-0.000001",
        "1e3",
        "-9999.0",
        "+5",
        "nan",
        "inf",
        "-",
        "",
        "12a",
        "--1",
    ];
    for t in toks {
        let want = t.parse::<f64>().ok();
        let got = parse_value(t);
        assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "token '{t}'");
    }
}

/// What `values_as_written` says a file holds is what `read_asc` reads from it, bit for
/// bit: rounding to the written decimals, integers, tiny and huge values, -0, the nodata
/// value and NaN/inf.
#[test]
fn values_as_written_are_the_values_read_back() {
    use super::{read_asc, values_as_written, write_asc};
    let mut data = vec![
        0.0,
        -0.0,
        1.0,
        -9999.0,
        0.99999975,
        1.0000004,
        2.5e-7,
        1e-13,
        -3.2e-12,
        1e15,
        1.5e16,
        -7.25,
        123456.789012345,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1.0 / 3.0,
        -2.0 / 3.0,
        0.1,
        6e-7,
        4.9e-7,
    ];
    // and a spread of magnitudes, from a fixed sequence
    let mut x = 0.123_f64;
    for k in 0..3000 {
        x = (x * 3.917 + 0.311).fract();
        data.push((x - 0.5) * 10f64.powi(k % 19 - 9));
    }
    let (ncols, nrows) = (7, data.len().div_ceil(7));
    data.resize(ncols * nrows, 0.5);
    let r = Raster {
        geom: GridGeom::new(ncols, nrows, 10.0, 20.0, 5.0),
        data,
    };
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("v.asc");
    write_asc(&p, &r, &Crs::default()).unwrap();
    let (back, _) = read_asc(&p).unwrap();
    let mut kept = r.data.clone();
    values_as_written(&mut kept);
    assert_eq!(kept.len(), back.data.len());
    for (k, (a, b)) in kept.iter().zip(&back.data).enumerate() {
        assert!(
            a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
            "value {k} ({}): kept {a}, read {b}",
            r.data[k]
        );
    }
    // the rounding is real: some values differ from what was handed to the writer
    assert!(kept.iter().zip(&r.data).any(|(a, b)| a.is_finite() && a != b));
}

use super::*;

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn reads_orientation_corner_and_nodata() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "g.asc",
        "ncols 3\nnrows 2\nxllcorner 100\nyllcorner 200\ncellsize 10\nNODATA_value -9999\n\
         1 2 3\n4 -9999 6\n",
    );
    let (r, crs) = read_asc(&p).unwrap();
    assert_eq!((r.geom.ncols, r.geom.nrows), (3, 2));
    assert_eq!(r.geom.xll, 105.0);
    assert_eq!(r.geom.yll, 205.0);
    assert_eq!(r.geom.csz, 10.0);
    // last line of the file is row 0 (south)
    assert_eq!(r.get(0, 0), 4.0);
    assert!(r.get(1, 0).is_nan());
    assert_eq!(r.get(2, 0), 6.0);
    assert_eq!(r.get(0, 1), 1.0);
    assert_eq!(r.get(2, 1), 3.0);
    assert!(crs.is_unknown());
}

#[test]
fn centre_keys_any_case_values_across_lines_nan_nodata() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "g.asc",
        "NCOLS 2\r\nNrows 2\r\nXLLCENTER 1.5\r\nyllCenter -3\r\nCELLSIZE 0.5\r\nnodata_value nan\r\n\
         1 2 3\r\n nan\r\n",
    );
    let (r, _) = read_asc(&p).unwrap();
    assert_eq!(r.geom.xll, 1.5);
    assert_eq!(r.geom.yll, -3.0);
    assert_eq!(r.geom.csz, 0.5);
    assert_eq!(r.get(0, 1), 1.0);
    assert_eq!(r.get(1, 1), 2.0);
    assert_eq!(r.get(0, 0), 3.0);
    assert!(r.get(1, 0).is_nan());
}

#[test]
fn no_nodata_key_is_fine() {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "g.asc", "ncols 1\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\n-9999\n");
    let (r, _) = read_asc(&p).unwrap();
    assert_eq!(r.data, vec![-9999.0]);
}

#[test]
fn errors_are_errors_not_panics() {
    let d = tempfile::tempdir().unwrap();
    let hdr = "ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n";
    let cases: &[(&str, String, &str)] = &[
        ("short", format!("{hdr}1 2 3\n4 5\n"), "row 2"),
        ("long", format!("{hdr}1 2 3\n4 5 6 7\n"), "more values"),
        ("nonnum", format!("{hdr}1 2 3\n4 x 6\n"), "'x' is not a number"),
        (
            "nocols",
            "nrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2\n".to_string(),
            "ncols",
        ),
        ("noxll", "ncols 1\nnrows 1\nyllcorner 0\ncellsize 1\n1\n".to_string(), "xllcorner"),
        (
            "zerocols",
            "ncols 0\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\n".to_string(),
            "ncols",
        ),
        (
            "negcsz",
            "ncols 1\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize -1\n1\n".to_string(),
            "cellsize",
        ),
        (
            "zerocsz",
            "ncols 1\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 0\n1\n".to_string(),
            "cellsize",
        ),
        (
            "fraccols",
            "ncols 1.5\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\n1\n".to_string(),
            "ncols",
        ),
        ("unknown", "ncols 1\nnrows 1\nfoo 3\n".to_string(), "unknown header key"),
        ("dup", "ncols 1\nncols 1\n".to_string(), "twice"),
        ("dx", "ncols 1\nnrows 1\nxllcorner 0\nyllcorner 0\ndx 1\n".to_string(), "non-square"),
        ("empty", String::new(), "missing"),
        (
            "lying",
            "ncols 100000\nnrows 100000\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3\n".to_string(),
            "expected 100000 values in row 1 (of 100000), found 3",
        ),
        (
            "huge",
            "ncols 99999999999\nnrows 99999999999\nxllcorner 0\nyllcorner 0\ncellsize 1\n1\n".to_string(),
            "too large",
        ),
    ];
    for (name, text, needle) in cases {
        let p = write(d.path(), &format!("{name}.asc"), text);
        let e = read_asc(&p).expect_err(name).to_string();
        assert!(e.contains(needle), "{name}: {e}");
        assert!(e.contains(&format!("{name}.asc")), "{name}: {e}");
    }
    let e = read_asc(&d.path().join("short.asc")).unwrap_err().to_string();
    assert!(
        e.contains("line 7") && e.contains("expected 3 values in row 2") && e.contains("found 2"),
        "{e}"
    );
    // binary garbage
    let p = d.path().join("bin.asc");
    std::fs::write(&p, [0u8, 159, 146, 150, 255, 1, 2]).unwrap();
    assert!(read_asc(&p).is_err());
    // missing file
    let e = read_asc(&d.path().join("none.asc")).unwrap_err();
    assert!(matches!(e, IoError::Read { .. }));
}

#[test]
fn truncating_a_real_file_at_every_cut_never_panics() {
    let d = tempfile::tempdir().unwrap();
    let g = GridGeom::new(4, 3, 0.0, 0.0, 1.0);
    let r = Raster {
        geom: g,
        data: (0..12).map(|k| k as f64 * 1.5).collect(),
    };
    let text = format_asc(&r);
    let p = d.path().join("t.asc");
    for cut in 0..text.len() {
        std::fs::write(&p, &text.as_bytes()[..cut]).unwrap();
        let _ = read_asc(&p); // must not panic
    }
    // a cut in the middle of the data must be an error
    std::fs::write(&p, &text.as_bytes()[..text.len() - 6]).unwrap();
    assert!(read_asc(&p).is_err());
}

#[test]
#[allow(clippy::excessive_precision)] // avaKot's header digits
fn round_trip_values_geometry_nan_and_prj() {
    let d = tempfile::tempdir().unwrap();
    let g = GridGeom::new(5, 4, 176973.437998359208 + 2.5, 376237.836376162944 + 2.5, 4.997688906601);
    let mut r = Raster::filled(g, 0.0);
    let vals = [1234.5678912, -0.25, 1e-5 * 1.2345678, 3.0e7 + 0.123, 0.1 + 0.2, -1e-9];
    for (k, v) in r.data.iter_mut().enumerate() {
        *v = vals[k % vals.len()] * (1.0 + k as f64);
    }
    r.set(3, 0, f64::NAN);
    r.set(0, 3, 42.0); // north-west corner
    let crs = Crs {
        wkt: Some("PROJCS[\"test\"]".into()),
        geokeys: None,
    };
    let p = d.path().join("out.asc");
    write_asc(&p, &r, &crs).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    // first data line is the northern row
    assert!(text.lines().nth(6).unwrap().starts_with("42 "), "{text}");
    assert!(text.contains("NODATA_value -9999"));
    let (back, crs2) = read_asc(&p).unwrap();
    assert!(back.geom.same_as(&r.geom), "{:?} vs {:?}", back.geom, r.geom);
    assert!((back.geom.xll - r.geom.xll).abs() < 1e-9);
    assert!((back.geom.csz - r.geom.csz).abs() < 1e-12);
    for (k, (a, b)) in r.data.iter().zip(&back.data).enumerate() {
        if a.is_nan() {
            assert!(b.is_nan(), "cell {k}");
        } else {
            assert!(
                (a - b).abs() <= 1e-6 * a.abs().max(1.0) && (a - b).abs() <= 1e-6 * a.abs() + 1e-6,
                "cell {k}: {a} vs {b}"
            );
            assert!((a - b).abs() <= 5e-7 * a.abs() || (a - b).abs() <= 5e-7, "cell {k}: {a} vs {b}");
        }
    }
    assert!(back.get(3, 0).is_nan());
    assert_eq!(back.get(0, 3), 42.0);
    assert_eq!(crs2.wkt.as_deref(), Some("PROJCS[\"test\"]"));
    // no temp files left
    let names: Vec<_> = std::fs::read_dir(d.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 2, "{names:?}");
}

#[test]
fn value_formatting() {
    let f = |v: f64| {
        let mut s = String::new();
        push_value(&mut s, v);
        s
    };
    assert_eq!(f(1.0), "1");
    assert_eq!(f(-0.0), "0");
    assert_eq!(f(2.5), "2.5");
    assert_eq!(f(1234.5678912), "1234.567891");
    assert_eq!(f(0.30000000000000004), "0.3");
    assert_eq!(f(f64::NAN), "-9999");
    assert_eq!(f(-1e-7), "-0.0000001");
    let small = 1.2345678e-5;
    assert!((f(small).parse::<f64>().unwrap() - small).abs() < 1e-6 * small);
}

/// The writer's integer path for fixed decimals (`fixed_digits`, `push_fixed`) gives the text
/// of `format!("{v:.decimals$}")` trimmed, the old path, for values of every magnitude the
/// rasters hold, near halves and powers of ten included; and `values_as_written` the value
/// the reader parses from it.
#[test]
fn fixed_decimals_are_the_formatters_digits() {
    let reference = |v: f64| {
        let mut s = String::new();
        if !v.is_finite() || (v == v.trunc() && v.abs() < 1e15) || !(1e-12..1e15).contains(&v.abs()) {
            push_value(&mut s, v);
            return s;
        }
        let decimals = (6 - v.abs().log10().floor() as i32).clamp(6, 20) as usize;
        s = format!("{v:.decimals$}");
        let t = s.trim_end_matches('0').trim_end_matches('.').len();
        s.truncate(t);
        if s == "-0" {
            s = "0".into();
        }
        s
    };
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        // splitmix64
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let mut values = vec![
        0.1,
        0.5,
        1.5,
        0.0000005,
        1234.5678915,
        0.09999999999999999,
        f64::from_bits(1e-6f64.to_bits() - 1),
        1e-12,
        999999999.9999995,
    ];
    for _ in 0..400_000 {
        let u = (next() >> 11) as f64 / (1u64 << 53) as f64;
        let e = (next() % 30) as i32 - 13;
        let sign = if next() % 2 == 0 { 1.0 } else { -1.0 };
        values.push(sign * u * 10f64.powi(e));
        // halves of the last decimal, and their neighbours
        let k = (next() % 10_000_000) as f64;
        let h = (k + 0.5) / 1e6;
        values.extend([h, f64::from_bits(h.to_bits() + 1), f64::from_bits(h.to_bits() - 1)]);
    }
    let (mut fast, mut plain) = (0, 0);
    for &v in &values {
        let mut s = String::new();
        push_value(&mut s, v);
        assert_eq!(s, reference(v), "{v:e}");
        let mut w = [v];
        super::values_as_written(&mut w);
        let back = super::parse_value(&s).filter(|&x| x != super::ASC_NODATA).unwrap_or(f64::NAN);
        assert!(
            w[0].to_bits() == back.to_bits() || (w[0].is_nan() && back.is_nan()),
            "{v:e}: {} vs {back}",
            w[0]
        );
        // of the values the integer path may take (not near a half, below 2^52 when scaled)
        let near_half = (v.abs() * 1e6).fract().abs() > 0.499 && (v.abs() * 1e6).fract().abs() < 0.501;
        if (1e-12..4e9).contains(&v.abs()) && v != v.trunc() && !near_half {
            plain += 1;
            fast += usize::from(super::fixed_value(v).is_some());
        }
    }
    // the integer path takes nearly all of them
    assert!(plain > 250_000 && fast > plain * 99 / 100, "{fast} of {plain}");
}

#[test]
fn big_grid_is_fast() {
    let d = tempfile::tempdir().unwrap();
    let g = GridGeom::new(500, 500, 0.0, 0.0, 5.0);
    let data = (0..250_000).map(|k| 1500.0 + (k as f64 * 0.37).sin() * 300.0).collect();
    let r = Raster { geom: g, data };
    let p = d.path().join("big.asc");
    let t = std::time::Instant::now();
    write_asc(&p, &r, &Crs::default()).unwrap();
    let (back, _) = read_asc(&p).unwrap();
    let dt = t.elapsed();
    assert_eq!(back.data.len(), 250_000);
    assert!(dt.as_secs_f64() < 2.0, "write+read of 500x500 took {dt:?}");
}
