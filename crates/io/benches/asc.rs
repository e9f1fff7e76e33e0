//! The ESRI ASCII grid writer (`cargo bench -p lawine-io`): a peak raster's text, and the
//! values a reader gets back from it (the report's kept maps).

use lawine_io::asc::{format_asc, values_as_written};
use lawine_io::{GridGeom, Raster};

fn main() {
    divan::main();
}

/// A 1000 x 1000 peak raster as a run leaves it: half nodata, the rest thicknesses and
/// speeds with all their digits.
fn peak() -> Raster<f64> {
    let g = GridGeom::new(1000, 1000, 0.0, 0.0, 5.0);
    let data = (0..g.len())
        .map(|k| {
            if k % 2 == 0 {
                f64::NAN
            } else {
                0.05 + 4.0 * ((k as f64) * 0.37).sin().abs()
            }
        })
        .collect();
    Raster { geom: g, data }
}

#[divan::bench(sample_count = 10)]
fn asc_text(bencher: divan::Bencher) {
    let r = peak();
    bencher.bench_local(|| format_asc(&r).len());
}

#[divan::bench(sample_count = 10)]
fn kept_values(bencher: divan::Bencher) {
    let r = peak();
    bencher.bench_local(|| {
        let mut d = r.data.clone();
        values_as_written(&mut d);
        d.len()
    });
}
