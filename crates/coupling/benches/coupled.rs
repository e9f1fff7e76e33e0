//! One coupled step (`cargo bench -p lawine-coupling`): the dense step, the hand-over of snow
//! by the particles and the cloud's sub-steps, against the dense step alone, on a generated path.

use lawine_coupling::Avalanche;
use lawine_dfa::{Params, Scenario, Simulation};
use lawine_psa::PsaParams;
use lawine_terrain::{topo, Mesh};

fn main() {
    divan::main();
}

fn avalanche(psa: bool) -> Avalanche {
    let dem = topo::parabola(2000.0, 400.0, 5.0, 500.0, 1200.0, 20.0);
    let rel = topo::disc_release(&dem, 150.0, 200.0, 60.0, 1.5);
    let sim = Simulation::new(Scenario::null(Mesh::new(&dem), rel, Params::default())).unwrap();
    let mut av = Avalanche::new(sim, &PsaParams { psa, ..Default::default() }).unwrap();
    // 30 s into the run: the flow is fast and the cloud has formed
    for _ in 0..300 {
        av.advance();
    }
    av
}

#[divan::bench(args = [false, true], sample_count = 10)]
fn step(bencher: divan::Bencher, psa: bool) {
    let mut av = avalanche(psa);
    bencher.bench_local(|| {
        av.advance();
    });
}
