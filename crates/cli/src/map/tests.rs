//! Tests of `map.rs`.

use super::*;
use crate::render::hillshade;

/// A 40 x 30 plane of 5 m cells falling by `di` m per column and `dj` per row, its
/// hillshade and the whole grid as the window.
fn plane(di: f64, dj: f64) -> (Raster<f64>, Vec<f64>, Window) {
    let g = lawine_io::GridGeom::new(40, 30, 1000.0, 2000.0, 5.0);
    let mut dem = Raster::filled(g, 0.0);
    for j in 0..30 {
        for i in 0..40 {
            dem.set(i, j, 500.0 - di * i as f64 - dj * j as f64);
        }
    }
    let hs = hillshade(&dem);
    (dem, hs, Window::around(40, 30, |_| true))
}

#[test]
fn line_outlines_are_drawn_and_listed_in_the_legend() {
    let (dem, hs, win) = plane(2.0, 0.0);
    let values = vec![f64::NAN; dem.geom.len()];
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

/// The layers drawn once and applied to each map ([`Layer`]) set the same pixels as the
/// same lines drawn on the map one after the other: overlapping lines of different colours,
/// widths and dashes, some crossing the clip.
#[test]
fn a_layer_sets_the_pixels_of_its_lines_drawn_in_order() {
    let (w, h) = (120usize, 90usize);
    let clip = (LEFT, TOP, LEFT + 80, TOP + 50);
    // (from, to, colour, width, dash)
    type Line = ((f64, f64), (f64, f64), Rgb, f64, Option<(f64, f64)>);
    let lines: [Line; 5] = [
        ((5.0, 20.0), (110.0, 70.0), [200, 0, 0], 1.4, None),
        ((15.0, 85.0), (60.0, 10.0), [0, 200, 0], 3.4, Some((6.0, 4.0))),
        ((12.0, 40.0), (95.0, 40.0), [0, 0, 200], 0.8, None),
        ((40.0, 31.0), (41.0, 79.0), [200, 0, 0], 2.2, Some((3.0, 3.0))),
        ((88.0, 31.0), (20.0, 78.0), [90, 90, 0], 1.0, None),
    ];
    let mut direct = Image::new(w, h, [255, 255, 255]);
    let mut layer = Layer::new(80, 50);
    let mut ph = [0.0; 2];
    for &(a, b, c, width, dash) in &lines {
        direct.line(a, b, c, width, dash, clip, &mut ph[0]);
        line_pixels(a, b, width, dash, clip, &mut ph[1], |x, y| layer.set(x, y, c));
    }
    let mut layered = Image::new(w, h, [255, 255, 255]);
    let px = layer.take();
    for &(x, y, c) in &px {
        layered.set(x, y, c);
    }
    assert!(px.len() > 200, "{} pixels set", px.len());
    assert!(direct.px == layered.px, "the layer's pixels differ from the lines drawn in order");
    assert!(layer.take().is_empty(), "take empties the layer");
}

/// Over a shared base the layers keep the old drawing order: the field's own contour over the
/// elevation contours, the outlines over both. A flow whose 1.0 contour runs along a dam line
/// (an open outline) on a sloping DEM (elevation contours everywhere): where the field's
/// contour and the dam cross, the dam's colour; where the field's contour crosses an elevation
/// contour, white. Two maps drawn over one base are each the map drawn alone.
#[test]
fn the_shared_layers_keep_the_drawing_order() {
    let (dem, hs, win) = plane(2.0, 1.3);
    // values 2 for columns < 20, 0 beyond: the 1.0 contour runs down the grid near column 19.5
    let values: Vec<f64> = (0..dem.geom.len()).map(|c| if c % 40 < 20 { 2.0 } else { 0.0 }).collect();
    let spec = |contour| MapSpec {
        values: &values,
        gradient: colorous::BLUES,
        gradient_range: (0.25, 1.0),
        title: "t",
        unit: "m",
        contour,
    };
    let brown = [90, 60, 30];
    // a dam crown across the map, crossing the field's contour (world coordinates: cell
    // centres at xll + (i + 0.5) csz)
    let dam = vec![vec![[1020.0, 2075.0], [1180.0, 2075.0]]];
    let outlines = [Outline {
        polygons: &[],
        lines: &dam,
        color: brown,
        width: 3.4,
        dash: None,
        label: "dam",
    }];
    let base = MapBase::new(&dem, &hs, win, &outlines);
    let with = render_map_on(&base, &spec(Some((1.0, "1"))));
    let without = render_map_on(&base, &spec(None));
    assert!(with.px == render_map(&dem, &hs, win, &spec(Some((1.0, "1"))), &outlines).px);
    assert!(without.px == render_map(&dem, &hs, win, &spec(None), &outlines).px);
    let white = [255, 255, 255];
    // the map area only (the legend draws the dam's colour and a white line too)
    let area = |x: i64, y: i64| (base.clip().0..base.clip().2).contains(&x) && (base.clip().1..base.clip().3).contains(&y);
    let px = |img: &Image, x: i64, y: i64| img.px[y as usize * img.w + x as usize];
    // every dam pixel is brown with or without the field's contour
    assert!(!base.outline_px.is_empty());
    for &(x, y, c) in &base.outline_px {
        assert!(c == brown && px(&with, x, y) == brown && px(&without, x, y) == brown, "({x}, {y})");
    }
    // the field's contour is white where it is drawn, over the elevation contours
    let crossed: Vec<_> = base
        .contours
        .iter()
        .filter(|&&(x, y, _)| area(x, y) && px(&with, x, y) == white && !base.outline_px.iter().any(|o| (o.0, o.1) == (x, y)))
        .collect();
    assert!(!crossed.is_empty(), "the field's contour crosses an elevation contour");
    for &&(x, y, c) in &crossed {
        assert_eq!(
            px(&without, x, y),
            c,
            "without the field's contour: the elevation contour at ({x}, {y})"
        );
    }
    // and the dam crosses the field's contour: pixels white without the dam are brown with it
    let plain = render_map(&dem, &hs, win, &spec(Some((1.0, "1"))), &[]);
    assert!(
        base.outline_px.iter().any(|&(x, y, _)| px(&plain, x, y) == white),
        "the dam crosses the field's contour"
    );
}
