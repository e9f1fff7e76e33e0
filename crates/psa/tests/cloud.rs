//! The cloud on generated terrain: a dam break against Ritter's solution, a lake at rest in a
//! bowl, and the mass budget of a cloud with every source on.

use lawine_psa::{Cloud, CloudGrid, Forcing, PsaParams};
use lawine_terrain::GridGeom;

/// No sources, no dry rule: the plain shallow-water cloud.
fn inviscid() -> PsaParams {
    PsaParams::inviscid()
}

fn run(cloud: &mut Cloud, t_end: f64, dt: f64) {
    let f = Forcing::new(cloud.grid.nx, cloud.grid.ny);
    while cloud.t < t_end - 1e-9 {
        cloud.step(dt.min(t_end - cloud.t), &f);
    }
}

#[test]
fn dam_break_follows_ritter() {
    let (dx, h0, drho) = (2.0, 20.0, 2.0);
    let (nx, ny) = (400, 3);
    let geom = GridGeom::new(nx, ny, -399.0, 0.0, dx);
    let grid = CloudGrid::new(geom.clone(), &vec![100.0; nx * ny], 9.81);
    let mut c = Cloud::new(grid, inviscid());
    for j in 0..ny {
        for i in 0..nx {
            let (x, _) = geom.centre(i, j);
            if x < 0.0 {
                let st = c.cell_state(h0, drho, [0.0, 0.0]);
                c.set_cell(j * nx + i, st);
            }
        }
    }
    let m0 = c.totals().0;
    let t = 12.0;
    run(&mut c, t, 0.1);
    let rho = 1.0 + drho;
    let gp = 9.81 * drho / rho;
    let c0 = (gp * h0).sqrt();
    let exact = |x: f64| {
        if x <= -c0 * t {
            h0
        } else if x >= 2.0 * c0 * t {
            0.0
        } else {
            (2.0 * c0 - x / t).powi(2) / (9.0 * gp)
        }
    };
    let (mut e2, mut n2) = (0.0, 0.0);
    for i in 0..nx {
        let (x, _) = geom.centre(i, 1);
        let (h, _, _) = c.primitive(nx + i);
        e2 += (h - exact(x)).powi(2);
        n2 += exact(x).powi(2);
    }
    let l2 = (e2 / n2).sqrt();
    // the front: where h falls below 5 % of h0 (the tip, where h -> 0 quadratically, is
    // smeared over several cells by any shock-capturing scheme; lawine verify psa reports both)
    let thr = 0.05 * h0;
    let mut front = f64::NEG_INFINITY;
    for i in 0..nx {
        let (x, _) = geom.centre(i, 1);
        if c.primitive(nx + i).0 > thr {
            front = front.max(x);
        }
    }
    let front_exact = 2.0 * c0 * t - t * (9.0 * gp * thr).sqrt();
    let m1 = c.totals().0;
    println!("ritter: L2 {l2:.4}, front {front:.1} m vs {front_exact:.1} m, mass {m0} -> {m1}");
    assert!(l2 < 0.05, "L2 {l2}");
    assert!((front - front_exact).abs() <= 2.0 * dx, "front {front} vs {front_exact}");
    assert!(((m1 - m0) / m0).abs() < 1e-12);
}

#[test]
fn a_cloud_at_rest_in_a_bowl_stays_at_rest() {
    let (nx, ny, dx) = (60, 60, 10.0);
    let geom = GridGeom::new(nx, ny, 0.0, 0.0, dx);
    let z: Vec<f64> = (0..nx * ny)
        .map(|k| {
            let (x, y) = geom.centre(k % nx, k / nx);
            let (a, b) = (x - 300.0, y - 300.0);
            1500.0 + (a * a + 0.5 * b * b) / 400.0 + 5.0 * (x / 70.0).sin()
        })
        .collect();
    let grid = CloudGrid::new(geom, &z, 9.81);
    let eta = 1540.0 - grid.b_ref;
    let mut c = Cloud::new(grid, inviscid());
    let mut h_before = vec![0.0; nx * ny];
    for k in 0..nx * ny {
        let h = (eta - c.grid.b[k]).max(0.0);
        if h > 0.0 {
            let st = c.cell_state(h, 2.0, [0.0, 0.0]);
            c.set_cell(k, st);
            h_before[k] = c.primitive(k).0;
        }
    }
    run(&mut c, 100.0, 0.5);
    let mut umax: f64 = 0.0;
    let mut dh: f64 = 0.0;
    for k in 0..nx * ny {
        let (h, _, u) = c.primitive(k);
        umax = umax.max(u[0].hypot(u[1]));
        dh = dh.max((h - h_before[k]).abs());
    }
    println!("lake at rest: max |u| {umax:e}, max |dh| {dh:e}");
    assert!(umax <= 1e-10, "{umax}");
    assert!(dh <= 1e-12 * 40.0, "{dh}");
}

#[test]
fn budgets_close_with_every_source_on() {
    let (nx, ny, dx) = (80, 40, 10.0);
    let geom = GridGeom::new(nx, ny, 0.0, 0.0, dx);
    let t30 = 30f64.to_radians().tan();
    let z: Vec<f64> = (0..nx * ny).map(|k| 2000.0 - t30 * (k % nx) as f64 * dx).collect();
    let grid = CloudGrid::new(geom, &z, 9.81);
    let mut c = Cloud::new(
        grid,
        PsaParams {
            psa: true,
            ..Default::default()
        },
    );
    let mut f = Forcing::new(nx, ny);
    let a = c.grid.area();
    for step in 0..400 {
        f.clear();
        if step < 100 {
            for j in 15..25 {
                for i in (5 + step / 10)..(10 + step / 10) {
                    f.set(j * nx + i, [30.0, 0.0], 0.05);
                }
            }
        }
        c.step(0.1, &f);
        let b = c.budget;
        let (m, s) = c.totals();
        let snow = b.snow_in - b.settled - b.dissipated_snow - b.lost_snow;
        let mix = b.snow_in + b.air_in + b.air_entrained - b.settled - b.dissipated_mix - b.lost_mix;
        let scale = b.snow_in.max(a);
        assert!((s - snow).abs() <= 1e-9 * scale, "step {step}: snow {s} vs {snow}");
        assert!(
            (m - mix).abs() <= 1e-9 * (b.snow_in + b.air_in + b.air_entrained),
            "step {step}: mix {m} vs {mix}"
        );
    }
    let b = c.budget;
    println!("{b:?}");
    assert!(b.settled > 0.0 && b.air_entrained > 0.0 && b.lost_snow >= 0.0);
    let dep: f64 = c.deposit.iter().sum::<f64>() * a;
    assert!((dep - b.settled).abs() <= 1e-9 * b.settled);
}

#[test]
fn the_row_spans_skip_only_cells_that_stay_dry() {
    // a cloud fed along a diagonal band, spreading over a 30 degree plane: the spans around the
    // wet cells give the bits of the full window
    let run = |full: bool| {
        let (nx, ny, dx) = (90, 70, 10.0);
        let geom = GridGeom::new(nx, ny, 0.0, 0.0, dx);
        let t30 = 30f64.to_radians().tan();
        let z: Vec<f64> = (0..nx * ny)
            .map(|k| 2000.0 - t30 * (k % nx) as f64 * dx + 0.3 * ((k / nx) as f64).powi(2))
            .collect();
        let mut c = Cloud::new(
            CloudGrid::new(geom, &z, 9.81),
            PsaParams {
                psa: true,
                ..Default::default()
            },
        );
        c.full_window = full;
        let mut f = Forcing::new(nx, ny);
        for step in 0..300 {
            f.clear();
            if step < 120 {
                for d in 0..6 {
                    let (i, j) = (8 + step / 8 + d, 20 + step / 10 + d);
                    f.set(j * nx + i, [25.0, 4.0], 0.5);
                }
            }
            c.step(0.1, &f);
        }
        (c.state, c.peaks.h, c.deposit, c.budget)
    };
    let (a, b) = (run(false), run(true));
    let wet = a.1.iter().filter(|&&h| h > 0.0).count();
    println!("cells reached: {wet}");
    assert!(wet > 200, "the cloud spread too little to test anything: {wet} cells");
    assert!(a.0 == b.0 && a.1 == b.1 && a.2 == b.2 && a.3 == b.3, "spans and full window differ");
}

#[test]
fn held_cells_alone_start_a_cloud() {
    // an inflow held at a fixed state in an otherwise empty grid: the window finds it
    let (nx, ny) = (40, 40);
    let geom = GridGeom::new(nx, ny, 0.0, 0.0, 10.0);
    let mut c = Cloud::new(CloudGrid::new(geom, &vec![0.0; nx * ny], 9.81), inviscid());
    let k = 20 * nx + 20;
    let st = c.cell_state(5.0, 1.0, [3.0, 0.0]);
    c.held.push((k, st));
    run(&mut c, 5.0, 0.1);
    let wet = (0..nx * ny).filter(|&q| q != k && c.state[q][0] > 0.0).count();
    assert!(wet > 4, "the held cell fed no neighbour: {wet}");
    let b = c.budget;
    let (m, _) = c.totals();
    assert!((m - (b.held_mix - b.lost_mix - b.dissipated_mix)).abs() <= 1e-9 * b.held_mix);
}
