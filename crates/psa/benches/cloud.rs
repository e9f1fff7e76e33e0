//! The cloud's hot loop (`cargo bench -p lawine-psa`): one dense step (its CFL sub-steps) of a
//! cloud moving down a 30° plane, at two window sizes.

use lawine_psa::{Cloud, CloudGrid, Forcing, PsaParams};
use lawine_terrain::GridGeom;

fn main() {
    divan::main();
}

/// A cloud of `side` x `side` cells of 10 m, 30 m high, 20 m/s down a 30° plane, after 20 steps.
fn cloud(side: usize) -> (Cloud, Forcing) {
    let (nx, ny) = (side * 3, side + 20);
    let geom = GridGeom::new(nx, ny, 0.0, 0.0, 10.0);
    let t = 30f64.to_radians().tan();
    let z: Vec<f64> = (0..nx * ny).map(|k| 3000.0 - t * 10.0 * (k % nx) as f64).collect();
    let mut c = Cloud::new(
        CloudGrid::new(geom, &z, 9.81),
        PsaParams {
            psa: true,
            ..Default::default()
        },
    );
    for j in 10..10 + side {
        for i in 10..10 + side {
            let st = c.cell_state(30.0, 1.0, [20.0, 0.0]);
            c.set_cell(j * nx + i, st);
        }
    }
    let f = Forcing::new(nx, ny);
    for _ in 0..20 {
        c.step(0.1, &f);
    }
    (c, f)
}

#[divan::bench(args = [50, 200], sample_count = 10)]
fn dense_step(bencher: divan::Bencher, side: usize) {
    let (mut c, f) = cloud(side);
    bencher.bench_local(|| {
        c.step(0.1, &f);
    });
}
