//! Spokes of a tile: non-crossing paths from the tile's seed to its junctions (see [`super`]).
//!
//! The tile (a closed disk of triangles) is mapped harmonically onto the unit disk, its boundary
//! placed on the circle by arc length (Eck et al. 1995 §3.3). Each spoke is the straight segment from
//! the seed's image to the junction's image, traced through the triangles of the map; where the
//! segment crosses an edge away from its ends the edge is split there (the new vertex lies on the
//! segment in the map and on the edge in space), and where it passes within a fraction of an edge
//! of an end it follows that vertex instead. The circle's polygon is convex, so every segment stays
//! inside the tile and meets its boundary only at its junction; segments from one point to distinct
//! points meet only there, so the spokes are disjoint apart from the seed. Only edges inside the
//! tile are split, which keeps tiles independent (they are cut in parallel).

use super::harmonic::harmonic_map;
use super::voronoi::Tile;
use jawcad_core::Point3;
use std::collections::HashMap;

/// A tile cut into sectors by its spokes (local vertex numbering: the ring first, in ring order,
/// then the tile's inner vertices, then the vertices the cut inserted).
pub(super) struct TileCut {
    /// Global index of each original local vertex.
    pub gmap: Vec<u32>,
    /// Positions (mm) of the inserted vertices.
    pub new_pos: Vec<Point3>,
    /// Local triangles; the first `tile.tris.len()` replace the tile's triangles in order.
    pub tris: Vec<[u32; 3]>,
    /// The sector (arc index: arc `m` runs from junction `m` to junction `m + 1`) of each triangle.
    pub sector: Vec<u32>,
    /// Spoke `m`: local path from the seed to junction `m`.
    pub spokes: Vec<Vec<u32>>,
}

#[inline]
fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

#[inline]
fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

#[inline]
fn norm(a: [f64; 2]) -> f64 {
    a[0].hypot(a[1])
}

struct Local {
    pos: Vec<Point3>,
    uv: Vec<[f64; 2]>,
    tris: Vec<[u32; 3]>,
    vt: Vec<Vec<u32>>,
}

impl Local {
    /// Triangle `t` rotated so that `p` comes first.
    fn rot(&self, t: u32, p: u32) -> [u32; 3] {
        let tr = self.tris[t as usize];
        if tr[0] == p {
            tr
        } else if tr[1] == p {
            [tr[1], tr[2], tr[0]]
        } else {
            [tr[2], tr[0], tr[1]]
        }
    }

    /// The triangle other than `t` holding both `a` and `b`.
    fn other(&self, t: u32, a: u32, b: u32) -> Option<u32> {
        self.vt[a as usize].iter().copied().find(|&s| s != t && self.tris[s as usize].contains(&b))
    }

    /// Splits edge `a b` of triangle `t1 = (p, a, b)` at fraction `f` from `a`; returns the new vertex.
    fn split(&mut self, t1: u32, p: u32, a: u32, b: u32, f: f64) -> Result<u32, String> {
        let t2 = self.other(t1, a, b).ok_or("a spoke reached the tile boundary away from its junction")?;
        let q = self.rot(t2, b)[2];
        let x = self.pos.len() as u32;
        let (pa, pb) = (self.pos[a as usize], self.pos[b as usize]);
        self.pos.push(pa + (pb - pa) * f);
        let (ua, ub) = (self.uv[a as usize], self.uv[b as usize]);
        self.uv.push([ua[0] + (ub[0] - ua[0]) * f, ua[1] + (ub[1] - ua[1]) * f]);
        let t3 = self.tris.len() as u32;
        let t4 = t3 + 1;
        self.tris[t1 as usize] = [p, a, x];
        self.tris.push([p, x, b]);
        self.tris[t2 as usize] = [q, b, x];
        self.tris.push([q, x, a]);
        self.vt[a as usize].retain(|&s| s != t2);
        self.vt[a as usize].push(t4);
        self.vt[b as usize].retain(|&s| s != t1);
        self.vt[b as usize].push(t3);
        self.vt[p as usize].push(t3);
        self.vt[q as usize].push(t4);
        self.vt.push(vec![t1, t3, t2, t4]);
        Ok(x)
    }
}

/// Cuts `tile` into one sector per boundary arc. `snap` is the fraction of an edge within which a
/// crossing follows the edge's end vertex instead of splitting the edge.
pub(super) fn cut_tile(pos: &[Point3], tris: &[[u32; 3]], tile: &Tile, snap: f64) -> Result<TileCut, String> {
    let nring = tile.ring.len();
    let mut lid: HashMap<u32, u32> = HashMap::with_capacity(tile.tris.len());
    let mut gmap: Vec<u32> = Vec::with_capacity(tile.tris.len());
    for &v in &tile.ring {
        lid.insert(v, gmap.len() as u32);
        gmap.push(v);
    }
    let mut ltris = Vec::with_capacity(tile.tris.len() + 64);
    for &t in &tile.tris {
        let mut lt = [0u32; 3];
        for (i, &v) in tris[t as usize].iter().enumerate() {
            lt[i] = *lid.entry(v).or_insert_with(|| {
                gmap.push(v);
                (gmap.len() - 1) as u32
            });
        }
        ltris.push(lt);
    }
    let n_old = gmap.len();
    let lpos: Vec<Point3> = gmap.iter().map(|&g| pos[g as usize]).collect();
    // Boundary on the unit circle by arc length.
    let mut cum = vec![0.0f64; nring + 1];
    for i in 0..nring {
        cum[i + 1] = cum[i] + (lpos[(i + 1) % nring] - lpos[i]).norm();
    }
    let total = cum[nring];
    if total <= 0.0 {
        return Err("a tile boundary of zero length".into());
    }
    let mut fixed: Vec<Option<[f64; 2]>> = vec![None; n_old];
    for (i, f) in fixed.iter_mut().enumerate().take(nring) {
        let th = std::f64::consts::TAU * cum[i] / total;
        *f = Some([th.cos(), th.sin()]);
    }
    let mut uv = harmonic_map(&lpos, &ltris, &fixed)?;
    // Centre the seed: move the boundary by the disk automorphism z -> (z - s) / (1 - conj(s) z)
    // that takes the seed's image s to the centre, and solve again (harmonic maps are not Möbius
    // invariant, so twice). With the seed near the centre the spokes meet the boundary nearly
    // radially, that is nearly bisecting the tile's corner at each junction.
    let seed_l = *lid.get(&tile.seed).ok_or("the seed is not in its tile")? as usize;
    for _ in 0..2 {
        let [sx, sy] = uv[seed_l];
        if sx.hypot(sy) < 0.05 {
            break;
        }
        for f in fixed.iter_mut().take(nring) {
            let Some([x, y]) = *f else { continue };
            // (z - s) / (1 - conj(s) z), s = sx + i sy.
            let (nx, ny) = (x - sx, y - sy);
            let (dx, dy) = (1.0 - (sx * x + sy * y), -(sx * y - sy * x));
            let d2 = dx * dx + dy * dy;
            let (zx, zy) = ((nx * dx + ny * dy) / d2, (ny * dx - nx * dy) / d2);
            let r = zx.hypot(zy);
            *f = Some([zx / r, zy / r]);
        }
        uv = harmonic_map(&lpos, &ltris, &fixed)?;
    }
    let mut vt: Vec<Vec<u32>> = vec![Vec::new(); n_old];
    for (t, tr) in ltris.iter().enumerate() {
        for &v in tr {
            vt[v as usize].push(t as u32);
        }
    }
    let mut m = Local { pos: lpos, uv, tris: ltris, vt };
    let seed = *lid.get(&tile.seed).ok_or("the seed is not in its tile")?;
    let mut blocked = vec![false; n_old];
    blocked.iter_mut().take(nring).for_each(|b| *b = true);
    blocked[seed as usize] = true;
    // Each spoke keeps to its own wedge about the seed (half-width under half the angular gap to
    // its neighbours, at most 45°), so snapping to a vertex never carries it across another spoke.
    let k = tile.junctions.len();
    let su = m.uv[seed as usize];
    let phi: Vec<f64> = tile
        .junctions
        .iter()
        .map(|&j| {
            let d = sub(m.uv[j], su);
            d[1].atan2(d[0])
        })
        .collect();
    let wrap = |a: f64| {
        let t = a.rem_euclid(std::f64::consts::TAU);
        if t > std::f64::consts::PI {
            t - std::f64::consts::TAU
        } else {
            t
        }
    };
    let half: Vec<f64> = (0..k)
        .map(|i| {
            let g1 = wrap(phi[i] - phi[(i + k - 1) % k]).rem_euclid(std::f64::consts::TAU);
            let g2 = wrap(phi[(i + 1) % k] - phi[i]).rem_euclid(std::f64::consts::TAU);
            (0.45 * g1.min(g2)).min(std::f64::consts::FRAC_PI_4)
        })
        .collect();
    let mut spoke_edges: Vec<(u32, u32)> = Vec::new();
    let mut spokes = Vec::with_capacity(k);
    for (si, &j) in tile.junctions.iter().enumerate() {
        let target = j as u32;
        let mut path = vec![seed];
        let mut p = seed;
        let mut guard = 4 * m.tris.len() + 64;
        let in_wedge = |m: &Local, v: u32| {
            let d = sub(m.uv[v as usize], su);
            wrap(d[1].atan2(d[0]) - phi[si]).abs() < half[si]
        };
        while p != target {
            guard = guard.checked_sub(1).ok_or("a spoke did not reach its junction")?;
            let d = sub(m.uv[target as usize], m.uv[p as usize]);
            let dn = norm(d);
            // The triangle around p whose corner contains the direction to the target.
            let mut best: Option<(f64, u32, [u32; 3])> = None;
            for &t in &m.vt[p as usize] {
                let r = m.rot(t, p);
                let ea = sub(m.uv[r[1] as usize], m.uv[p as usize]);
                let eb = sub(m.uv[r[2] as usize], m.uv[p as usize]);
                let s = (cross(ea, d) / (norm(ea) * dn)).min(cross(d, eb) / (norm(eb) * dn));
                if best.is_none_or(|b| s > b.0) {
                    best = Some((s, t, r));
                }
            }
            let (_, t, [_, a, b]) = best.ok_or("a spoke vertex without triangles")?;
            let next = if a == target || b == target {
                target
            } else {
                let (ua, ub) = (m.uv[a as usize], m.uv[b as usize]);
                let e = sub(ub, ua);
                let den = cross(e, d);
                let f = if den.abs() > 0.0 {
                    (cross(sub(m.uv[p as usize], ua), d) / den).clamp(0.0, 1.0)
                } else {
                    0.5
                };
                if f < snap && !blocked[a as usize] && in_wedge(&m, a) {
                    a
                } else if f > 1.0 - snap && !blocked[b as usize] && in_wedge(&m, b) {
                    b
                } else {
                    if spoke_edges.contains(&(a.min(b), a.max(b))) {
                        return Err("two spokes of a tile cross".into());
                    }
                    // Keep clear of the edge's ends (no slivers) unless that leaves the wedge.
                    let lo = 0.25 * snap;
                    let mut fc = f.clamp(lo, 1.0 - lo);
                    if fc != f {
                        let (ua, ub) = (m.uv[a as usize], m.uv[b as usize]);
                        let x = [ua[0] + (ub[0] - ua[0]) * fc, ua[1] + (ub[1] - ua[1]) * fc];
                        let dx = sub(x, su);
                        if wrap(dx[1].atan2(dx[0]) - phi[si]).abs() >= half[si] {
                            if !(f > 0.0 && f < 1.0) {
                                return Err("a spoke runs through a vertex it may not use".into());
                            }
                            fc = f;
                        }
                    }
                    let x = m.split(t, p, a, b, fc)?;
                    blocked.push(false);
                    x
                }
            };
            if next != target {
                blocked[next as usize] = true;
            }
            spoke_edges.push((p.min(next), p.max(next)));
            path.push(next);
            p = next;
        }
        spokes.push(path);
    }
    // Sectors: flood from each arc's first boundary edge, never across a spoke or the boundary.
    spoke_edges.sort_unstable();
    let is_spoke = |a: u32, b: u32| spoke_edges.binary_search(&(a.min(b), a.max(b))).is_ok();
    let nt = m.tris.len();
    let mut sector = vec![u32::MAX; nt];
    let mut stack = Vec::new();
    for arc in 0..k {
        let (u, v) = (tile.junctions[arc] as u32, ((tile.junctions[arc] + 1) % nring) as u32);
        let t0 = m.vt[u as usize]
            .iter()
            .copied()
            .find(|&t| m.rot(t, u)[1] == v)
            .ok_or("a tile boundary edge without its triangle")?;
        if sector[t0 as usize] != u32::MAX {
            return Err("two arcs of a tile fell in one sector".into());
        }
        sector[t0 as usize] = arc as u32;
        stack.push(t0);
        while let Some(t) = stack.pop() {
            let tr = m.tris[t as usize];
            for i in 0..3 {
                let (a, b) = (tr[i], tr[(i + 1) % 3]);
                if is_spoke(a, b) {
                    continue;
                }
                if let Some(s) = m.other(t, a, b) {
                    match sector[s as usize] {
                        u32::MAX => {
                            sector[s as usize] = arc as u32;
                            stack.push(s);
                        }
                        x if x == arc as u32 => {}
                        _ => return Err("the spokes of a tile do not separate its sectors".into()),
                    }
                }
            }
        }
    }
    if sector.contains(&u32::MAX) {
        return Err("a tile triangle in no sector".into());
    }
    Ok(TileCut { gmap, new_pos: m.pos[n_old..].to_vec(), tris: m.tris, sector, spokes })
}
