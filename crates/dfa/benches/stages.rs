//! Hot stages of the solver (`cargo bench -p lawine-dfa`): one full time
//! step at several particle counts, the surface reprojection and the SPH pair sums.

use lawine_dfa::{Params, Scenario, Simulation};
use lawine_terrain::{topo, Mesh};

fn main() {
    divan::main();
}

fn scenario(n: usize) -> Scenario {
    let side = ((n as f64 / 4.0).sqrt() * 5.0).max(20.0);
    let dem = topo::inclined(side + 600.0, side + 200.0, 5.0, 32.0);
    let g = dem.geom.clone();
    let rel = (0..g.len())
        .map(|c| {
            let (x, y) = g.centre(c % g.ncols, c / g.ncols);
            if (50.0..50.0 + side).contains(&x) && (100.0..100.0 + side).contains(&y) {
                1.0
            } else {
                0.0
            }
        })
        .collect();
    Scenario::null(Mesh::new(&dem), rel, Params::default())
}

/// One time step, after 20 steps of spin-up so the flow is moving.
#[divan::bench(args = [10_000, 100_000], sample_count = 10)]
fn time_step(bencher: divan::Bencher, n: usize) {
    let mut sim = Simulation::new(scenario(n)).unwrap();
    for _ in 0..20 {
        sim.advance();
    }
    bencher.bench_local(|| {
        sim.advance();
    });
}

#[divan::bench]
fn project_samos(bencher: divan::Bencher) {
    let mesh = Mesh::new(&topo::parabola(1000.0, 300.0, 5.0, 300.0, 700.0, 20.0));
    bencher.bench_local(|| {
        let mut acc = 0.0;
        for k in 0..1000 {
            let x = 10.0 + (k as f64) * 0.7;
            if let Some((px, _, _)) = mesh.project_samos(x, 150.0, 500.0, 5) {
                acc += px;
            }
        }
        divan::black_box(acc)
    });
}

/// The block projection (`Mesh::project_samos_block`, the first iteration four points per
/// vector with AVX2): 32 blocks of 32 points near the surface of a rough slope, as the
/// position update's new positions.
#[divan::bench]
fn project_samos_block(bencher: divan::Bencher) {
    let mut dem = topo::inclined(1000.0, 300.0, 5.0, 30.0);
    for (k, v) in dem.data.iter_mut().enumerate() {
        *v += 0.3 * (k as f64 * 0.61).sin();
    }
    let mesh = Mesh::new(&dem);
    let mut pts = Vec::new();
    for b in 0..32 {
        let (mut x, mut y, mut z) = ([0.0; 32], [0.0; 32], [0.0; 32]);
        for l in 0..32 {
            let k = (b * 32 + l) as f64;
            (x[l], y[l]) = (20.0 + (k * 0.917) % 900.0, 20.0 + (k * 0.377) % 250.0);
            z[l] = mesh.stencil(x[l], y[l]).map_or(0.0, |s| mesh.elevation(&s)) + 0.05 * ((k * 0.3).sin());
        }
        pts.push((x, y, z));
    }
    let mut out = lawine_terrain::ProjectedBlock::<32>::default();
    bencher.bench_local(|| {
        let mut acc = 0.0;
        for (x, y, z) in &pts {
            mesh.project_samos_block(x, y, z, 32, 5, &mut out);
            acc += out.x[7];
        }
        divan::black_box(acc)
    });
}

/// The SPH pair sums (`pressure::pairs::gradient_sums`, option 1) on one thread: 30 000
/// points at `density` per m² (r_k = 5 m: 0.24 per m² is about avaAlr's and
/// avaHelixChannel's flows, 1.4 the large case's 5 m release), in clusters as a flow's
/// particles (every fifth one beside the one before). Divide the time by 30 000 for ns per
/// particle (docs/performance.md, round 24).
#[divan::bench(args = [0.24, 0.45, 1.4], sample_count = 20)]
fn pair_sums(bencher: divan::Bencher, density: f64) {
    use lawine_dfa::neighbours::NeighbourGrid;
    use lawine_dfa::pressure::{pairs, sph};
    let n = 30_000usize;
    let side = (n as f64 / density).sqrt();
    let mut s = 7u64;
    let mut r = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut x, mut y, mut z, mut m) = (vec![], vec![], vec![], vec![]);
    for q in 0..n {
        let (a, b) = if q % 5 == 4 {
            (x[q - 1] + 0.3 * r(), y[q - 1] + 0.3 * r())
        } else {
            (2503.0 + side * r(), -1201.0 + side * r())
        };
        x.push(a);
        y.push(b);
        z.push(1500.0 + 3.0 * r());
        m.push(50.0 + 100.0 * r());
    }
    let kn = sph::Kernel::new(5.0, 0.001);
    let mut grid = NeighbourGrid::new(5.0);
    let mut perm = vec![];
    grid.sort(&x, &y, &mut perm);
    let by = |v: &[f64]| perm.iter().map(|&p| v[p as usize]).collect::<Vec<_>>();
    let (x, y, z, m) = (by(&x), by(&y), by(&z), by(&m));
    let mut b = [vec![0.0f32; n], vec![0.0f32; n], vec![0.0f32; n], vec![0.0f32; n]];
    let [b0, b1, b2, b3] = &mut b;
    let org = sph::SphPoints32::origin(&grid, &z);
    let p = sph::SphPoints32::fill(&x, &y, &z, &m, &kn, org, [b0, b1, b2, b3]);
    let mut out = [vec![0.0f32; n], vec![0.0f32; n], vec![0.0f32; n]];
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    bencher.bench_local(|| {
        let [o0, o1, o2] = &mut out;
        one.install(|| pairs::gradient_sums(&p, &grid, &kn, false, [o0, o1, o2]));
        divan::black_box(out[0][n / 2])
    });
}
