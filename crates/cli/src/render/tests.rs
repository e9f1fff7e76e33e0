//! Tests of `render.rs`.

use super::*;

#[test]
fn line_outlines_are_drawn_and_listed_in_the_legend() {
    let g = lawine_io::GridGeom::new(40, 30, 1000.0, 2000.0, 5.0);
    let mut dem = Raster::filled(g.clone(), 0.0);
    for j in 0..30 {
        for i in 0..40 {
            dem.set(i, j, 500.0 - 2.0 * i as f64);
        }
    }
    let hs = hillshade(&dem);
    let win = Window::around(40, 30, |_| true);
    let values = vec![f64::NAN; g.len()];
    let spec = MapSpec {
        values: &values,
        gradient: colorous::BLUES,
        gradient_range: (0.25, 1.0),
        title: "t",
        unit: "m",
        contour: None,
    };
    let brown = [90, 60, 30];
    // a dam crown across the middle of the map (world coordinates)
    let dam = vec![vec![[1100.0, 2010.0], [1100.0, 2130.0]]];
    let count = |lines: &[Vec<[f64; 2]>]| {
        let o = Outline {
            polygons: &[],
            lines,
            color: brown,
            width: 3.4,
            dash: None,
            label: "dam",
        };
        let img = render_map(&dem, &hs, win, &spec, &[o]);
        img.px.iter().filter(|p| **p == brown).count()
    };
    let (with, without) = (count(&dam), count(&[]));
    // the line itself (tens of pixels long, 3 wide) plus its legend entry
    assert!(with > 100 + without, "{with} dam-coloured pixels with the line, {without} without");
}

/// Each cell's pixels carry the gradient's colour of that cell's value (blended over the
/// hillshade), in a window that does not start at the grid's origin: the colours made once
/// per cell of the window land on the cell they belong to.
#[test]
fn each_cell_is_drawn_in_the_colour_of_its_value() {
    // a horizontal DEM: the same hillshade everywhere and no elevation contours over the map
    let g = lawine_io::GridGeom::new(60, 50, 1000.0, 2000.0, 5.0);
    let dem = Raster::filled(g.clone(), 500.0);
    let hs = hillshade(&dem);
    // a flow over columns 20..40 and rows 15..35: distinct values, none elsewhere
    let inside = |i: usize, j: usize| (20..40).contains(&i) && (15..35).contains(&j);
    let values: Vec<f64> = (0..g.len())
        .map(|c| {
            let (i, j) = (c % 60, c / 60);
            if inside(i, j) {
                1.0 + (i - 20) as f64 * 0.37 + (j - 15) as f64 * 0.05
            } else {
                f64::NAN
            }
        })
        .collect();
    let win = Window::around(60, 50, |c| values[c].is_finite());
    assert!(win.i0 > 0 && win.j0 > 0, "the window starts inside the grid");
    let spec = MapSpec {
        values: &values,
        gradient: colorous::YELLOW_ORANGE_RED,
        gradient_range: (0.1, 1.0),
        title: "t",
        unit: "m",
        contour: None,
    };
    let img = render_map(&dem, &hs, win, &spec, &[]);
    // the map's scale and its top-left corner (10 px from the left, `TOP` from the top)
    let f = (MAP_MAX_W / win.ncols() as f64).min(MAP_MAX_H / win.nrows() as f64).min(12.0);
    let (vmax, _) = nice_scale(values.iter().copied().filter(|v| v.is_finite()).fold(0.0, f64::max));
    // the pixel at the centre of cell (i, j)
    let at = |i: usize, j: usize| {
        let x = 10.0 + (i as f64 - win.i0 as f64 + 0.5) * f;
        let y = TOP as f64 + (win.j1 as f64 + 0.5 - j as f64) * f;
        img.px[y as usize * img.w + x as usize]
    };
    // the plane's hillshade is the same in the interior: the base under the colours is the
    // colour of a cell without a value
    let base = at(win.i0 + 2, 25);
    assert!(!inside(win.i0 + 2, 25) && !inside(win.i1 - 2, 20));
    assert_eq!(base, at(win.i1 - 2, 20), "a uniform hillshade");
    assert_ne!(base, [255, 255, 255], "the hillshade, not the background");
    for (i, j) in [(20, 15), (21, 15), (20, 16), (33, 28), (39, 34), (25, 30)] {
        let t = (values[j * 60 + i] / vmax).clamp(0.0, 1.0);
        let c = colorous::YELLOW_ORANGE_RED.eval_continuous(0.1 + 0.9 * t);
        let want = [c.r, c.g, c.b]
            .iter()
            .zip(base)
            .map(|(&k, b)| (FIELD_OPACITY * k as f64 + (1.0 - FIELD_OPACITY) * b as f64).round() as u8)
            .collect::<Vec<u8>>();
        assert_eq!(at(i, j).to_vec(), want, "cell ({i}, {j})");
    }
}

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
