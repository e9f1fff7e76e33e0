//! Adversarial tests of the field scatter and finishing (`fields.rs`) against a naive
//! reference (every particle's bilinear stencil summed cell by cell): isolated clusters, a
//! single row, a thin diagonal flow, the grid's edges and particles off it, a dense blob in a
//! sparse field, orders gone stale since the last sort, a flow that moves, shrinks, vanishes
//! and comes back between steps; the banded parallel, banded serial and serial fallback
//! paths; the same bits on 1, 2 and 3 threads.

use super::*;
use lawine_terrain::topo;

/// Pseudo-random numbers in [0, 1) (an LCG: the same on every machine).
struct Lcg(u64);
impl Lcg {
    fn f(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn disc(&mut self, cx: f64, cy: f64, r: f64) -> (f64, f64) {
        let (a, d) = (std::f64::consts::TAU * self.f(), r * self.f().sqrt());
        (cx + d * a.cos(), cy + d * a.sin())
    }
}

/// A particle as the scatter sees it, and its travel angle.
#[derive(Clone, Copy, Debug)]
struct P {
    x: f64,
    y: f64,
    m: f64,
    u: [f64; 3],
    ta: f64,
}

/// Particles at (x, y) with random masses (50-150 kg), velocities (-10..10 m/s), travel angles.
fn parts(r: &mut Lcg, xy: impl IntoIterator<Item = (f64, f64)>) -> Vec<P> {
    xy.into_iter()
        .map(|(x, y)| P {
            x,
            y,
            m: 50.0 + 100.0 * r.f(),
            u: [20.0 * r.f() - 10.0, 20.0 * r.f() - 10.0, 4.0 * r.f() - 2.0],
            ta: 40.0 * r.f() - 5.0,
        })
        .collect()
}

/// One accumulation: the particles where the scatter sees them, and where the neighbour grid
/// sorted them last (the solver scatters in the order of the last sort, before the move).
struct Step {
    now: Vec<P>,
    sorted_at: Vec<(f64, f64)>,
}

/// A step sorted where the particles are.
fn here(now: Vec<P>) -> Step {
    let sorted_at = now.iter().map(|p| (p.x, p.y)).collect();
    Step { now, sorted_at }
}

/// A step whose particles moved by `d(k)` since the sort.
fn moved(before: Vec<P>, mut d: impl FnMut(usize) -> (f64, f64)) -> Step {
    let sorted_at = before.iter().map(|p| (p.x, p.y)).collect();
    let now = before
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let (dx, dy) = d(k);
            P {
                x: p.x + dx,
                y: p.y + dy,
                ..*p
            }
        })
        .collect();
    Step { now, sorted_at }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Path {
    /// one serial scatter (fewer than 3 bands, or bands of one parity that may share cells)
    Fallback,
    /// the bands, even then odd, on this thread
    Bands,
    /// the bands in parallel
    ParBands,
}

/// The path `accumulate` took (its own condition, read from the bands it kept).
fn path_taken(f: &Fields, n: usize) -> Path {
    if !parallel_bands(&f.band_buf) {
        Path::Fallback
    } else if n < SCATTER_PAR_MIN {
        Path::Bands
    } else {
        Path::ParBands
    }
}

/// The fields after one step (the thickness at the particles in their order in `Step::now`).
#[derive(Clone, Debug, PartialEq)]
struct Snap {
    fm: Vec<f64>,
    cur: Vec<[f64; 4]>,
    pft: Vec<f64>,
    pfv: Vec<f64>,
    ppr: Vec<f64>,
    pta: Vec<f64>,
    h: Vec<f64>,
    covered: Vec<usize>,
    path: Path,
}

impl Snap {
    fn bits(&self) -> Vec<u64> {
        let f = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let mut b = f(&self.fm);
        b.extend(self.cur.iter().flatten().map(|x| x.to_bits()));
        for v in [&self.pft, &self.pfv, &self.ppr, &self.pta, &self.h] {
            b.extend(f(v));
        }
        b
    }
}

const RHO: f64 = 200.0;

/// The steps as the solver runs them: the particles permuted by the grid's sort of
/// `sorted_at`, then `begin`, `accumulate`, `finish_cells`, `particle_h` (one `Fields` over
/// all the steps). With `serial_update`, [`Fields::update`] on the particles in their own
/// order instead.
fn drive(mesh: &Mesh, rk: f64, steps: &[Step], with_ta: bool, serial_update: bool) -> Vec<Snap> {
    let mut f = Fields::new(mesh);
    let mut out = vec![];
    for st in steps {
        let n = st.now.len();
        let (sx, sy): (Vec<f64>, Vec<f64>) = st.sorted_at.iter().copied().unzip();
        let mut g = NeighbourGrid::new(rk);
        let mut perm = vec![];
        if serial_update {
            perm = (0..n as u32).collect();
        } else {
            g.sort(&sx, &sy, &mut perm);
        }
        let mut p = Particles::default();
        for (q, &k) in perm.iter().enumerate() {
            let s = &st.now[k as usize];
            p.push(s.x, s.y, 0.0, s.m, f64::NAN, q as u32);
            (p.ux[q], p.uy[q], p.uz[q]) = (s.u[0], s.u[1], s.u[2]);
        }
        let ta: Vec<f64> = perm.iter().map(|&k| st.now[k as usize].ta).collect();
        let ta = with_ta.then_some(&ta[..]);
        let path = if serial_update {
            f.update(mesh, &mut p, RHO, ta);
            Path::Fallback
        } else {
            f.begin(mesh, &p, &g);
            f.accumulate(mesh, p.scatter_cols(), ta, crate::isa::avx512());
            let path = path_taken(&f, n);
            f.finish_cells(mesh, RHO, crate::isa::avx512());
            f.particle_h(mesh, &mut p);
            path
        };
        // the accumulators are left zero everywhere for the next accumulation
        assert!(f.acc.iter().all(|a| *a == [0.0; 4]), "acc left non-zero");
        assert!(f.ta.iter().all(|&t| t == 0.0), "ta left non-zero");
        let mut h = vec![f64::NAN; n];
        for (q, &k) in perm.iter().enumerate() {
            h[k as usize] = p.h[q];
        }
        out.push(Snap {
            fm: f.fm.clone(),
            cur: f.cur.clone(),
            pft: f.pft.clone(),
            pfv: f.pfv.clone(),
            ppr: f.ppr.clone(),
            pta: f.pta.clone(),
            h,
            covered: f.covered_cells().collect(),
            path,
        });
    }
    out
}

/// The naive reference of one step: per cell the mass, momentum, the sum of |momentum| (the
/// scale of its rounding) and the travel angle of the particles whose nearest cell it is.
struct Ref {
    m: Vec<f64>,
    mom: Vec<[f64; 3]>,
    abs: Vec<[f64; 3]>,
    ta: Vec<f64>,
}

fn reference(mesh: &Mesh, pts: &[P]) -> Ref {
    let n = mesh.ncols * mesh.nrows;
    let mut r = Ref {
        m: vec![0.0; n],
        mom: vec![[0.0; 3]; n],
        abs: vec![[0.0; 3]; n],
        ta: vec![0.0; n],
    };
    for p in pts {
        let Some(s) = mesh.stencil(p.x, p.y) else { continue };
        let cells = s.cells(mesh.ncols);
        for q in 0..4 {
            let (c, mw) = (cells[q], p.m * s.w[q]);
            r.m[c] += mw;
            for d in 0..3 {
                r.mom[c][d] += mw * p.u[d];
                r.abs[c][d] += (mw * p.u[d]).abs();
            }
        }
        // the nearest cell (the largest weight; ties: the last)
        let q = (0..4).max_by(|&a, &b| s.w[a].total_cmp(&s.w[b])).unwrap();
        r.ta[cells[q]] = r.ta[cells[q]].max(p.ta);
    }
    r
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// Every step's fields against the reference: mass, thickness and velocity where mass is,
/// exact zeros everywhere else (nothing left of a flow that moved on), the covered cells,
/// the peaks (the maxima over the steps so far), the thickness at the particles.
fn check(mesh: &Mesh, steps: &[Step], snaps: &[Snap], with_ta: bool, what: &str) {
    let n = mesh.ncols * mesh.nrows;
    let (mut pft, mut pfv, mut ppr, mut pta) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut ever = vec![false; n];
    for (t, (st, s)) in steps.iter().zip(snaps).enumerate() {
        let r = reference(mesh, &st.now);
        let mut ft_ref = vec![0.0; n];
        for c in 0..n {
            let at = || format!("{what}, step {t}, cell {c} (col {}, row {})", c % mesh.ncols, c / mesh.ncols);
            let m = r.m[c];
            if m == 0.0 {
                assert!(
                    s.fm[c] == 0.0 && s.cur[c] == [0.0; 4],
                    "{}: no mass, fm {} cur {:?}",
                    at(),
                    s.fm[c],
                    s.cur[c]
                );
                continue;
            }
            ever[c] = true;
            assert!(close(s.fm[c], m, 1e-12 * m), "{}: fm {} vs {m}", at(), s.fm[c]);
            let ft = m / (mesh.area[c] * RHO);
            ft_ref[c] = ft;
            assert!(close(s.cur[c][3], ft, 1e-12 * ft), "{}: ft {} vs {ft}", at(), s.cur[c][3]);
            let v: [f64; 3] = std::array::from_fn(|d| r.mom[c][d] / m);
            for d in 0..3 {
                let tol = 1e-12 * (r.abs[c][d] / m) + 1e-300;
                assert!(close(s.cur[c][d], v[d], tol), "{}: v[{d}] {} vs {}", at(), s.cur[c][d], v[d]);
            }
            let vm = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            pft[c] = f64::max(pft[c], ft);
            pfv[c] = f64::max(pfv[c], vm);
            ppr[c] = f64::max(ppr[c], RHO * vm * vm);
            if with_ta {
                pta[c] = f64::max(pta[c], r.ta[c]);
            }
        }
        for c in 0..n {
            let at = || format!("{what}, step {t}, cell {c}");
            assert!(close(s.pft[c], pft[c], 1e-12 * pft[c]), "{}: pft {} vs {}", at(), s.pft[c], pft[c]);
            assert!(close(s.pfv[c], pfv[c], 1e-10), "{}: pfv {} vs {}", at(), s.pfv[c], pfv[c]);
            assert!(
                close(s.ppr[c], ppr[c], 1e-10 * RHO * 400.0),
                "{}: ppr {} vs {}",
                at(),
                s.ppr[c],
                ppr[c]
            );
            assert_eq!(s.pta[c], pta[c], "{}: pta", at());
            assert_eq!(s.pft[c] > 0.0, ever[c], "{}: reached", at());
        }
        let covered: Vec<usize> = (0..n).filter(|&c| r.m[c] > 0.0).collect();
        let mut got = s.covered.clone();
        got.sort_unstable();
        assert_eq!(got, covered, "{what}, step {t}: covered cells");
        if s.h.is_empty() {
            continue;
        }
        for (k, p) in st.now.iter().enumerate() {
            let h = match mesh.stencil(p.x, p.y) {
                Some(sn) => sn.cells(mesh.ncols).iter().zip(sn.w).map(|(&c, w)| w * ft_ref[c]).sum::<f64>(),
                None => 0.0,
            };
            assert!(
                close(s.h[k], h, 1e-12 * h),
                "{what}, step {t}, particle {k} at ({}, {}): h {} vs {h}",
                p.x,
                p.y,
                s.h[k]
            );
        }
    }
}

/// A 600 m x 400 m mesh of 5 m cells (121 x 81) with a curved track and a channel (cells of
/// different areas).
fn mesh() -> Mesh {
    Mesh::new(&topo::parabola(600.0, 400.0, 5.0, 200.0, 400.0, 30.0))
}

/// The scenarios: named sequences of steps (one `Fields` each).
fn scenarios(mesh: &Mesh) -> Vec<(&'static str, Vec<Step>)> {
    let (w, h) = ((mesh.ncols - 1) as f64 * mesh.csz, (mesh.nrows - 1) as f64 * mesh.csz);
    let mut r = Lcg(7);
    let mut v = vec![];
    let uniform = |r: &mut Lcg, n: usize, x0: f64, x1: f64, y0: f64, y1: f64| {
        let xy: Vec<_> = (0..n).map(|_| (x0 + (x1 - x0) * r.f(), y0 + (y1 - y0) * r.f())).collect();
        parts(r, xy)
    };
    v.push(("uniform", vec![here(uniform(&mut r, 20000, 5.0, w - 5.0, 5.0, h - 5.0))]));
    // isolated clusters, two of them in the same rows far apart in x
    let centres = [(30.0, 30.0), (570.0, 30.0), (570.0, 370.0), (300.0, 200.0), (40.0, 300.0)];
    let xy: Vec<_> = (0..15000)
        .map(|k| {
            let (cx, cy) = centres[k % centres.len()];
            r.disc(cx, cy, 8.0)
        })
        .collect();
    v.push(("clusters", vec![here(parts(&mut r, xy))]));
    // one row of the neighbour grid, two, three (one band, one, two: the fallback)
    for (name, dy) in [("one grid row", 2.4), ("two grid rows", 7.4), ("three grid rows", 12.4)] {
        v.push((name, vec![here(uniform(&mut r, 12000, 3.0, w - 3.0, 197.6, 197.6 + dy))]));
    }
    // a single line of particles on a mesh row (weights 0 on the next row) at cell centres
    let xy: Vec<_> = (0..9000).map(|k| ((k % 120) as f64 * 5.0, 200.0)).collect();
    v.push(("on cell centres", vec![here(parts(&mut r, xy))]));
    // every cell centre of the mesh but the last row and column, and the points half a cell
    // up (on the neighbour grid's cell boundaries with r_k = csz)
    let xy: Vec<_> = (0..2 * 120 * 80)
        .map(|k| ((k % 120) as f64 * 5.0, (k / 240) as f64 * 5.0 + (k / 120 % 2) as f64 * 2.5))
        .collect();
    v.push(("mesh lines", vec![here(parts(&mut r, xy))]));
    // a long thin flow diagonal to the grid, and one along the other diagonal
    let xy: Vec<_> = (0..16000)
        .map(|_| {
            let (t, d) = (r.f(), 1.5 * (r.f() - 0.5));
            (10.0 + 580.0 * t + d, 10.0 + 380.0 * t - d)
        })
        .collect();
    let diag = parts(&mut r, xy);
    let xy: Vec<_> = (0..9000)
        .map(|_| {
            let (t, d) = (r.f(), 0.8 * (r.f() - 0.5));
            (590.0 - 580.0 * t + d, 10.0 + 380.0 * t + d)
        })
        .collect();
    let anti = parts(&mut r, xy);
    v.push(("diagonal", vec![here(diag.clone())]));
    v.push(("anti-diagonal", vec![here(anti.clone())]));
    // the grid's edges: the first and last valid stencils, corners, and particles just off
    // the grid (no stencil: skipped)
    let below = |v: f64| f64::from_bits(v.to_bits() - 1);
    let mut xy = vec![(0.0, 0.0), (-0.0, -0.0), (below(w), below(h)), (0.0, below(h)), (below(w), 0.0)];
    for k in 0..9000 {
        let (a, e) = (r.f(), 0.3 * r.f());
        xy.push(match k % 4 {
            0 => (a * w, e),
            1 => (a * w, below(h) - e),
            2 => (e, a * h),
            _ => (below(w) - e, a * h),
        });
    }
    v.push(("edges", vec![here(parts(&mut r, xy.clone()))]));
    // and particles just off the grid (no stencil: skipped; the ones below and above widen
    // the first and last bands to the mesh's first and last rows)
    xy.extend([
        (w, 10.0),
        (10.0, h),
        (-1e-12, 10.0),
        (10.0, -1e-12),
        (w + 50.0, 100.0),
        (100.0, h + 30.0),
        (-20.0, -20.0),
    ]);
    v.push(("edges and off the grid", vec![here(parts(&mut r, xy))]));
    // a dense blob in a sparse field
    let mut xy: Vec<_> = (0..10000).map(|_| r.disc(200.0, 150.0, 15.0)).collect();
    xy.extend((0..3000).map(|_| (5.0 + 590.0 * r.f(), 5.0 + 390.0 * r.f())));
    v.push(("blob in sparse field", vec![here(parts(&mut r, xy))]));
    // below the parallel threshold: bands on one thread; and a handful of particles
    v.push(("small", vec![here(uniform(&mut r, 3000, 5.0, w - 5.0, 5.0, h - 5.0))]));
    v.push(("five", vec![here(uniform(&mut r, 5, 100.0, 300.0, 100.0, 110.0))]));
    // a flow that moves between steps: sorted before a small move (bands still disjoint),
    // shrunk to a third after a larger one, scattered after random jumps (the sorted order
    // is no order: bands of one parity overlap), gone entirely, then a thin diagonal flow,
    // then back to the first blob
    let blob: Vec<_> = (0..12000).map(|_| r.disc(100.0, 100.0, 40.0)).collect();
    let blob = parts(&mut r, blob);
    let s1 = moved(blob.clone(), |_| (3.0, 2.0));
    let third: Vec<P> = s1.now.iter().step_by(3).copied().collect();
    let s2 = moved(third.clone(), |_| (150.0, 90.0));
    let mut rj = Lcg(99);
    let s3 = moved(s2.now.clone(), |_| (200.0 * rj.f() - 100.0, 200.0 * rj.f() - 100.0));
    let steps = vec![
        here(blob.clone()),
        s1,
        s2,
        s3,
        here(vec![]),
        here(diag.clone()),
        moved(blob.clone(), |_| (-1.0, 0.5)),
        here(blob),
    ];
    v.push(("moving flow", steps));
    // a flow along the diagonal that moves by a cell diagonally each step, and to a cluster
    let steps = vec![
        here(diag.clone()),
        moved(diag.clone(), |_| (5.0, 5.0)),
        moved(
            diag.iter()
                .map(|p| P {
                    x: p.x + 5.0,
                    y: p.y + 5.0,
                    ..*p
                })
                .collect(),
            |_| (-7.0, 3.0),
        ),
        here(anti),
    ];
    v.push(("drifting diagonal", steps));
    // particles that moved each on its own since the sort, across the bands' boundaries
    let mut rj = Lcg(3);
    let field = uniform(&mut r, 15000, 10.0, w - 10.0, 10.0, h - 10.0);
    v.push((
        "jitter",
        vec![
            moved(field.clone(), |_| (6.0 * rj.f() - 3.0, 4.0 * rj.f() - 2.0)),
            moved(field, |_| (0.0, 10.0 * rj.f() - 5.0)),
        ],
    ));
    v
}

/// Every scenario, with kernel radii of a cell, less than half one and more than two (bands
/// of fewer or more mesh rows), with and without travel angles: the fields agree with the
/// reference; the same bits on 1, 2 and 3 threads; [`Fields::update`] agrees as well.
#[test]
fn scatter_and_finish_agree_with_the_naive_reference_on_adversarial_flows() {
    let mesh = mesh();
    let scen = scenarios(&mesh);
    let pools: Vec<_> = [1, 2, 3]
        .map(|k| rayon::ThreadPoolBuilder::new().num_threads(k).build().unwrap())
        .into();
    let mut paths = vec![];
    for (name, steps) in &scen {
        for (rk, with_ta) in [(5.0, true), (2.0, false), (13.0, true)] {
            let what = format!("{name}, rk {rk}");
            let snaps: Vec<Vec<Snap>> = pools
                .iter()
                .map(|pool| pool.install(|| drive(&mesh, rk, steps, with_ta, false)))
                .collect();
            check(&mesh, steps, &snaps[0], with_ta, &what);
            for (k, s) in snaps.iter().enumerate().skip(1) {
                for t in 0..steps.len() {
                    assert!(
                        s[t].path == snaps[0][t].path && s[t].covered == snaps[0][t].covered,
                        "{what}, step {t}"
                    );
                    assert!(
                        s[t].bits() == snaps[0][t].bits(),
                        "{what}, step {t}: {} threads differ from 1",
                        k + 1
                    );
                }
            }
            paths.extend(snaps[0].iter().map(|s| (name.to_string(), rk, s.path)));
        }
        let serial = pools[1].install(|| drive(&mesh, 5.0, steps, true, true));
        check(&mesh, steps, &serial, true, &format!("{name}, Fields::update"));
    }
    // every path ran, on the scenarios meant for it
    let took = |name: &str, rk: f64| paths.iter().filter(|p| p.0 == name && p.1 == rk).map(|p| p.2).collect::<Vec<_>>();
    for name in [
        "uniform",
        "clusters",
        "mesh lines",
        "diagonal",
        "anti-diagonal",
        "edges",
        "blob in sparse field",
    ] {
        assert_eq!(took(name, 5.0), [Path::ParBands], "{name}");
    }
    assert_eq!(took("small", 5.0), [Path::Bands]);
    for name in ["one grid row", "two grid rows", "three grid rows", "on cell centres", "five"] {
        assert_eq!(took(name, 5.0), [Path::Fallback], "{name}");
    }
    use Path::*;
    assert_eq!(
        took("moving flow", 5.0),
        [ParBands, ParBands, Bands, Fallback, Fallback, ParBands, ParBands, ParBands]
    );
    assert_eq!(took("drifting diagonal", 5.0), [ParBands; 4]);
    assert_eq!(took("jitter", 5.0), [ParBands, Fallback]);
    // bands of 4 m (r_k 2 m) are thinner than the 5 m mesh rows: bands two apart share a row
    assert!(paths.iter().filter(|q| q.1 == 2.0).all(|q| q.2 == Fallback));
    for p in [Fallback, Bands, ParBands] {
        assert!(paths.iter().any(|q| q.1 == 13.0 && q.2 == p), "rk 13: {p:?}");
    }
}

/// Cells the flow left are cleared in whatever order the flow leaves them: a row of the
/// mesh that held mass two steps ago and none since, a flow that jumps back and forth
/// between two far clusters (each step's cells and the last step's are scanned, not the
/// older ones: they must have been cleared then).
#[test]
fn cells_left_two_steps_ago_hold_nothing() {
    let mesh = mesh();
    let mut r = Lcg(5);
    let a: Vec<_> = (0..9000).map(|_| r.disc(60.0, 60.0, 20.0)).collect();
    let b: Vec<_> = (0..9000).map(|_| r.disc(500.0, 330.0, 20.0)).collect();
    let (a, b) = (parts(&mut r, a), parts(&mut r, b));
    let mut ab = a.clone();
    ab.extend(b.iter().copied());
    let steps = vec![
        here(a.clone()),
        here(b.clone()),
        here(ab),
        here(a.clone()),
        here(vec![]),
        here(vec![]),
        here(b),
        here(a),
    ];
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let snaps = pool.install(|| drive(&mesh, 5.0, &steps, true, false));
        check(&mesh, &steps, &snaps, true, &format!("jumps, {threads} threads"));
        let empty = &snaps[4];
        assert!(empty.fm.iter().all(|&m| m == 0.0) && empty.covered.is_empty());
    }
}

/// A vector scatter kernel: particles `a..b` in whole blocks into `acc`; the first particle
/// left and the box of the cells reached.
#[cfg(target_arch = "x86_64")]
type Kernel = fn(&Mesh, ScatterCols, std::ops::Range<usize>, &mut [[f64; 4]]) -> (usize, Option<[usize; 4]>);

#[test]
#[cfg(target_arch = "x86_64")]
fn the_vector_scatter_is_the_scalar_one_bit_for_bit() {
    let mut kernels: Vec<(&str, usize, Kernel)> = vec![];
    #[cfg(target_feature = "avx2")]
    kernels.push(("AVX2", 4, |mesh, p, r, acc| {
        super::scatter_block::scatter_range4(mesh, p, r, 0, acc)
    }));
    if crate::isa::avx512_available() {
        // SAFETY: the CPU has AVX-512 (checked above)
        kernels.push(("AVX-512", 8, |mesh, p, r, acc| unsafe {
            super::scatter_block::scatter_range(mesh, p, r, 0, acc)
        }));
    } else {
        println!("skipped the AVX-512 kernel: this processor has no AVX-512");
    }
    if kernels.is_empty() {
        println!("skipped: this build has no vector scatter kernel");
        return;
    }
    let mesh = Mesh::new(&topo::flat(200.0, 150.0, 5.0));
    let (w, h) = (mesh.ncols as f64 * mesh.csz, mesh.nrows as f64 * mesh.csz);
    // particles over the whole grid and past its edges (no stencil there), runs of the
    // same cell, a NaN position; an LCG: the same on every machine
    let mut s = 0x2545_f491_4f6c_dd1d_u64;
    let mut f = move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let n = 301;
    let (mut x, mut y) = (vec![0.0; n], vec![0.0; n]);
    for k in 0..n {
        (x[k], y[k]) = if k % 7 == 3 && k > 0 {
            (x[k - 1] + 0.01, y[k - 1])
        } else {
            (f() * (w + 20.0) - 10.0, f() * (h + 20.0) - 10.0)
        };
    }
    x[40] = f64::NAN;
    y[41] = f64::INFINITY;
    let m: Vec<f64> = (0..n).map(|_| 1e3 * f() + 1.0).collect();
    let u: Vec<Vec<f64>> = (0..3).map(|_| (0..n).map(|_| 40.0 * f() - 20.0).collect()).collect();
    let p = ScatterCols {
        x: &x,
        y: &y,
        m: &m,
        ux: &u[0],
        uy: &u[1],
        uz: &u[2],
    };
    let cells = mesh.ncols * mesh.nrows;
    for &(name, lanes, kernel) in &kernels {
        for (a, b) in [(0, 0), (0, 1), (3, 10), (0, 8), (5, 21), (0, n), (17, n)] {
            let (mut scalar, mut vector) = (vec![[0.0; 4]; cells], vec![[0.0; 4]; cells]);
            let bs = scatter::<false>(&mesh, p, a..b, 0, &mut scalar, &mut [], None, &mut []);
            let (done, vb) = kernel(&mesh, p, a..b, &mut vector);
            assert!(
                done <= b && (b - done) < lanes && (done - a) % lanes == 0,
                "{name}: whole blocks of {a}..{b}: {done}"
            );
            let rest = scatter::<false>(&mesh, p, done..b, 0, &mut vector, &mut [], None, &mut []);
            let bv = rest.union(vb);
            assert_eq!(bs, bv, "{name}: box of {a}..{b}");
            for c in 0..cells {
                let bits = |r: &[f64; 4]| r.map(f64::to_bits);
                assert_eq!(bits(&scalar[c]), bits(&vector[c]), "{name}: cell {c} of {a}..{b}");
            }
            if b - a > 100 {
                assert!(
                    scalar.iter().filter(|r| r[0] != 0.0).count() > 200,
                    "the particles reach many cells"
                );
            }
        }
    }
}
