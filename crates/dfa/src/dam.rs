//! Dams (model.md §2, Inputs/DAM), the wall model of AvaFrame com1DFA 2.1.
//!
//! The shapefile line is the dam's crown, its vertices carry the crest
//! elevation. The upstream face lies on the LEFT of the line direction
//! (com1DFACfg.ini: "the dam is located on the left side of the dam line"),
//! inclined by `slope_deg`; its foot line is where that face meets the
//! terrain's tangent plane. A particle whose step crosses the foot line (in
//! either direction) is reflected on the plane through the foot and the
//! crown, with the foot raised by half the vertical flow thickness there
//! (the snow filling the wall): `x' = (1-e) F + e x - 2 e (n.(x-F)) n`,
//! `u' = e (u - 2 (n.u) n)`, `e` the restitution coefficient, `n` the unit
//! normal of that plane. A steep wall sends the particle back; once the
//! filling has flattened it below 45 deg the horizontal motion keeps its
//! direction and the particle goes over. With `diss_dam` the speed towards
//! the wall loses up to `sqrt(2 g H)` (`H` crest above the foot): the energy
//! to climb the dam.

use lawine_terrain::{cross, dot, normalize, Mesh};

/// A dam in local coordinates.
#[derive(Clone, Debug)]
pub struct Dam {
    /// foot line of the upstream face, local (x, y) and ground z
    pub foot: Vec<[f64; 3]>,
    /// crown line, local (x, y) and crest z
    pub crown: Vec<[f64; 3]>,
    /// unit tangent of each segment (along the crown line on the ground)
    pub tangent: Vec<[f64; 3]>,
    /// restitution coefficient [-] (1 = elastic)
    pub restitution: f64,
    /// cells within two cells of the foot or crown line (only their particles are checked)
    pub near: Vec<bool>,
}

/// A dam as read from a shapefile, world coordinates.
#[derive(Clone, Debug)]
pub struct DamLine {
    /// name of the dam (from the shapefile's attributes)
    pub name: String,
    /// crown line vertices (x, y, crest z)
    pub points: Vec<[f64; 3]>,
    /// inclination of the upstream face \[deg\], (0, 90]
    pub slope_deg: f64,
    /// restitution coefficient [-] (1 = elastic)
    pub restitution: f64,
}

/// What a particle's step did at a dam.
#[derive(Clone, Copy, Debug)]
pub struct WallHit {
    /// new position, local (x, y, z off the terrain: the caller puts it back on the ground)
    pub x: [f64; 3],
    /// new velocity
    pub u: [f64; 3],
    /// unit tangent of the wall segment
    pub tangent: [f64; 3],
    /// crest height above the ground at the foot point \[m\]
    pub height: f64,
}

/// Where the 2-D segments `a -> b` and `p -> q` cross: the fraction along
/// `p -> q`, or `None` (parallel segments never cross).
fn crossing(a: [f64; 2], b: [f64; 2], p: [f64; 2], q: [f64; 2]) -> Option<f64> {
    let (ax, ay) = (q[0] - p[0], q[1] - p[1]);
    let (bx, by) = (a[0] - b[0], a[1] - b[1]);
    let (cx, cy) = (a[0] - p[0], a[1] - p[1]);
    let det = ax * by - ay * bx;
    if det == 0.0 {
        return None;
    }
    let s = (cx * by - cy * bx) / det; // along p -> q
    let t = (ax * cy - ay * cx) / det; // along a -> b
    ((0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&t)).then_some(s)
}

impl Dam {
    /// Build from a crown line; `None` if the line has < 2 vertices on the DEM.
    pub fn new(mesh: &Mesh, line: &DamLine) -> Option<Dam> {
        let crown: Vec<[f64; 3]> = line.points.iter().map(|p| [p[0] - mesh.xll, p[1] - mesh.yll, p[2]]).collect();
        let on_dem: Vec<_> = crown.iter().filter_map(|c| mesh.stencil(c[0], c[1])).collect();
        if crown.len() < 2 || on_dem.len() != crown.len() {
            return None;
        }
        let ground: Vec<f64> = on_dem.iter().map(|s| mesh.elevation(s)).collect();
        let g3 = |i: usize| [crown[i][0], crown[i][1], ground[i]];
        let n = crown.len();
        let tangent: Vec<[f64; 3]> = (0..n - 1)
            .map(|i| {
                let (a, b) = (g3(i), g3(i + 1));
                normalize([b[0] - a[0], b[1] - a[1], b[2] - a[2]])
            })
            .collect();
        let tan = line.slope_deg.to_radians().tan().min(1e12);
        let mut foot = Vec::with_capacity(n);
        for i in 0..n {
            // vertex tangent: the mean of the adjacent segments'
            let tv = {
                let (a, b) = (tangent[i.saturating_sub(1)], tangent[i.min(n - 2)]);
                normalize([a[0] + b[0], a[1] + b[1], a[2] + b[2]])
            };
            // horizontal normal to the left, and the face direction going down from the crown
            let d = cross([0.0, 0.0, 1.0], tv);
            let dl = (d[0] * d[0] + d[1] * d[1]).sqrt();
            let face = [d[0], d[1], -tan * dl];
            let ns = mesh.normal(&on_dem[i]);
            let h = crown[i][2] - ground[i];
            // where the face meets the terrain's tangent plane at the crown
            let den = dot(face, ns);
            let r = if h > 0.0 && den < 0.0 { -h * ns[2] / den } else { 0.0 };
            let (fx, fy) = (crown[i][0] + r * d[0], crown[i][1] + r * d[1]);
            let fz = mesh.stencil(fx, fy).map(|s| mesh.elevation(&s)).unwrap_or(ground[i]);
            foot.push([fx, fy, fz]);
        }
        let mut near = vec![false; mesh.ncols * mesh.nrows];
        let xy = |v: &[[f64; 3]]| v.iter().map(|p| [p[0], p[1]]).collect::<Vec<_>>();
        let (fxy, cxy) = (xy(&foot), xy(&crown));
        for w in fxy.windows(2).chain(cxy.windows(2)) {
            let (a, b) = (w[0], w[1]);
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let steps = (len / (0.25 * mesh.csz)).ceil() as usize + 1;
            for q in 0..=steps {
                let t = q as f64 / steps as f64;
                let (x, y) = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
                let ci = (x / mesh.csz).round() as i64;
                let cj = (y / mesh.csz).round() as i64;
                for dj in -2..=2 {
                    for di in -2..=2 {
                        let (i, j) = (ci + di, cj + dj);
                        if i >= 0 && j >= 0 && (i as usize) < mesh.ncols && (j as usize) < mesh.nrows {
                            near[j as usize * mesh.ncols + i as usize] = true;
                        }
                    }
                }
            }
        }
        Some(Dam {
            foot,
            crown,
            tangent,
            restitution: line.restitution,
            near,
        })
    }

    /// The wall interaction of a step from `a` (local xy) to `b` (local xyz,
    /// on the terrain) with velocity `u` (tangent to the terrain at `b`), or
    /// `None` when the step does not cross the foot line. `ground(x, y)` and
    /// `flow(x, y)` give the terrain elevation and its unit normal, and the
    /// slope-normal flow thickness, there (`None` off the DEM).
    pub fn interact(
        &self,
        a: [f64; 2],
        b: [f64; 3],
        u: [f64; 3],
        ground: impl Fn(f64, f64) -> Option<(f64, [f64; 3])>,
        flow: impl Fn(f64, f64) -> f64,
    ) -> Option<WallHit> {
        // the first segment crossed, in line order
        let (i, r) = (0..self.foot.len() - 1).find_map(|i| {
            let (p, q) = (self.foot[i], self.foot[i + 1]);
            crossing(a, [b[0], b[1]], [p[0], p[1]], [q[0], q[1]]).map(|r| (i, r))
        })?;
        let lerp = |p: [f64; 3], q: [f64; 3]| [p[0] + r * (q[0] - p[0]), p[1] + r * (q[1] - p[1]), p[2] + r * (q[2] - p[2])];
        let f = lerp(self.foot[i], self.foot[i + 1]);
        let c = lerp(self.crown[i], self.crown[i + 1]);
        let (zf, nf) = ground(f[0], f[1])?;
        // the snow at the foot fills the wall: its plane starts half the vertical flow height up
        let zfill = zf + 0.5 * flow(f[0], f[1]) / nf[2].max(1e-6);
        let t = self.tangent[i];
        let n = normalize(cross([c[0] - f[0], c[1] - f[1], c[2] - zfill], t));
        let fp = [f[0], f[1], zf];
        let e = self.restitution;
        let nc = dot(n, [b[0] - fp[0], b[1] - fp[1], b[2] - fp[2]]);
        let nu = dot(n, u);
        let mut x = [0.0; 3];
        let mut un = [0.0; 3];
        for k in 0..3 {
            x[k] = (1.0 - e) * fp[k] + e * b[k] - 2.0 * e * nc * n[k];
            un[k] = e * (u[k] - 2.0 * nu * n[k]);
        }
        Some(WallHit {
            x,
            u: un,
            tangent: t,
            height: c[2] - zf,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lawine_terrain::topo;

    fn wall(slope_deg: f64, height: f64) -> (Mesh, Dam, f64) {
        let dem = topo::flat(100.0, 100.0, 5.0);
        let mesh = Mesh::new(&dem);
        let z0 = mesh.z[0];
        // crown along +y at x = 50: its left, -x, is the upstream side
        let line = DamLine {
            name: "d".into(),
            points: vec![
                [50.0 + mesh.xll, 10.0 + mesh.yll, z0 + height],
                [50.0 + mesh.xll, 90.0 + mesh.yll, z0 + height],
            ],
            slope_deg,
            restitution: 1.0,
        };
        let dam = Dam::new(&mesh, &line).unwrap();
        (mesh, dam, z0)
    }

    #[test]
    fn the_foot_of_the_face_lies_upstream_on_the_left() {
        // 4 m high, 45 deg face: the foot is 4 m left of the crown (x = 46)
        let (_, dam, z0) = wall(45.0, 4.0);
        for f in &dam.foot {
            assert!((f[0] - 46.0).abs() < 1e-9 && (f[2] - z0).abs() < 1e-9, "foot at {f:?}");
        }
    }

    #[test]
    fn a_steep_empty_wall_reflects_and_a_filled_flat_one_lets_the_flow_pass() {
        let (mesh, dam, z0) = wall(60.0, 4.0);
        let ground = |x: f64, y: f64| mesh.stencil(x, y).map(|s| (mesh.elevation(&s), mesh.normal(&s)));
        let foot = dam.foot[0][0];
        // a step across the foot towards the wall, on the flat ground
        let (a, b, u) = ([foot - 1.0, 50.0], [foot + 1.0, 50.0, z0], [10.0, 0.0, 0.0]);
        let hit = dam.interact(a, b, u, ground, |_, _| 0.0).expect("the step crosses the foot line");
        assert!(hit.x[0] < foot && hit.u[0] < 0.0, "reflected upstream: {hit:?}");
        // speed kept by the elastic wall
        let s = (hit.u[0].powi(2) + hit.u[1].powi(2) + hit.u[2].powi(2)).sqrt();
        assert!((s - 10.0).abs() < 1e-9);
        assert!((hit.height - 4.0).abs() < 1e-9);
        // 7 m of snow at the foot (3.5 m fill): the face is below 45 deg, the flow goes on
        let over = dam.interact(a, b, u, ground, |_, _| 7.0).unwrap();
        assert!(over.u[0] > 0.0 && over.x[0] > foot, "passes: {over:?}");
        // a step that does not reach the foot line, or passes beside the dam, does nothing
        assert!(dam
            .interact([foot - 3.0, 50.0], [foot - 1.0, 50.0, z0], u, ground, |_, _| 0.0)
            .is_none());
        assert!(dam
            .interact([foot - 1.0, 95.0], [foot + 1.0, 95.0, z0], u, ground, |_, _| 0.0)
            .is_none());
    }
}
