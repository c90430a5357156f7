//! Isotropic and curvature-adaptive remeshing.
//!
//! Method: M. Botsch and L. Kobbelt, "A remeshing approach to multiresolution modeling",
//! Symposium on Geometry Processing 2004. Each iteration
//! 1. splits every edge longer than 4/3·L at its midpoint (repeated until none is left),
//! 2. collapses edges shorter than 4/5·L to their midpoint, unless that would create an edge longer
//!    than 4/3·L, break the link condition or flip a triangle,
//! 3. flips edges where that brings the four vertices' valences closer to 6 (4 on the boundary),
//! 4. relaxes vertices tangentially (uniform Laplacian, its normal component removed), and
//! 5. projects the vertices back onto the input surface (closest point, [`crate::bvh::Bvh`]).
//!
//! Target length: [`EdgeLength::Uniform`], or [`EdgeLength::Adaptive`], where the length at a point
//! of the input is the chord whose sagitta equals the allowed deviation on a circle of the local
//! maximum curvature, `L = sqrt(8·ε/κ)` (ε = `max_deviation_mm`), clamped to `[min_mm, max_mm]`.
//! The curvature of an input vertex is the largest normal curvature along its edges,
//! `κ = max 2·|n·(pⱼ−pᵢ)| / |pⱼ−pᵢ|²`; the field is interpolated barycentrically at the projected
//! points. An edge's target is the mean of its two vertices' targets.
//!
//! Boundary: [`BoundaryPolicy::Locked`] leaves boundary edges and vertices untouched;
//! [`BoundaryPolicy::Preserve`] also splits long boundary edges (the new points lie on the old
//! boundary segments) but never moves or removes a boundary vertex. Non-manifold vertices of the
//! input are never moved or removed. All steps are deterministic (serial decisions in a fixed
//! order; parallel steps are per-vertex maps). Frame: that of the input; lengths in mm.

use crate::bvh::Bvh;
use crate::smooth::BoundaryPolicy;
use crate::{MeshError, TriMesh};
use jawcad_core::{tol, Point3};
use rayon::prelude::*;

/// Target edge length.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum EdgeLength {
    /// The same target length (mm) everywhere.
    Uniform(f64),
    /// Target from local curvature and an allowed chord deviation, clamped to `[min_mm, max_mm]`.
    Adaptive {
        /// Shortest target length (mm).
        min_mm: f64,
        /// Longest target length (mm).
        max_mm: f64,
        /// Allowed distance (mm) between an edge's midpoint and the surface it spans.
        max_deviation_mm: f64,
    },
}

/// Options of [`remesh`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RemeshOptions {
    /// Target edge length.
    pub edge_length: EdgeLength,
    /// Split / collapse / flip / relax / project rounds (Botsch & Kobbelt use 5–10).
    pub iterations: usize,
    /// Boundary handling.
    pub boundary: BoundaryPolicy,
}

/// What [`remesh`] did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RemeshReport {
    /// Input triangles.
    pub triangles_in: usize,
    /// Output triangles.
    pub triangles_out: usize,
    /// Output vertices.
    pub vertices_out: usize,
    /// Iterations run.
    pub iterations: usize,
    /// Edge splits, all iterations.
    pub splits: usize,
    /// Edge collapses, all iterations.
    pub collapses: usize,
    /// Edge flips, all iterations.
    pub flips: usize,
    /// Mean output edge length (mm).
    pub mean_edge_mm: f64,
    /// Shortest output edge (mm).
    pub min_edge_mm: f64,
    /// Longest output edge (mm).
    pub max_edge_mm: f64,
    /// Largest distance (mm) a vertex was moved by the last projection onto the input.
    pub max_projection_mm: f64,
}

const BOUNDARY: u8 = 1;
const FIXED: u8 = 2;
/// Rounds of splitting per iteration (each halves the longest edges).
const SPLIT_ROUNDS: usize = 8;
/// Rounds of collapsing / flipping per iteration.
const COLLAPSE_ROUNDS: usize = 3;
const FLIP_ROUNDS: usize = 3;
/// A collapse or flip may turn a remaining triangle's normal by at most this (cos 60°).
const MAX_TURN_COS: f64 = 0.5;
/// Longest fan examined by a collapse.
const MAX_FAN: usize = 64;

type P = [f64; 3];

#[inline]
fn sub(a: P, b: P) -> P {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
fn dot(a: P, b: P) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
fn cross(a: P, b: P) -> P {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
#[inline]
fn mid(a: P, b: P) -> P {
    [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2])]
}
#[inline]
fn dist2(a: P, b: P) -> f64 {
    let d = sub(a, b);
    dot(d, d)
}

/// Vertex → triangle incidence (compressed rows).
struct Inc {
    off: Vec<u32>,
    tri: Vec<u32>,
}

impl Inc {
    fn build(n: usize, tris: &[[u32; 3]]) -> Self {
        let mut off = vec![0u32; n + 1];
        for t in tris {
            for &v in t {
                off[v as usize + 1] += 1;
            }
        }
        for i in 0..n {
            off[i + 1] += off[i];
        }
        let mut cur = off.clone();
        let mut tri = vec![0u32; off[n] as usize];
        for (ti, t) in tris.iter().enumerate() {
            for &v in t {
                tri[cur[v as usize] as usize] = ti as u32;
                cur[v as usize] += 1;
            }
        }
        Inc { off, tri }
    }

    #[inline]
    fn of(&self, v: u32) -> &[u32] {
        &self.tri[self.off[v as usize] as usize..self.off[v as usize + 1] as usize]
    }
}

/// Corners after and before `v` in `t`.
#[inline]
fn next_prev(t: [u32; 3], v: u32) -> (u32, u32) {
    if t[0] == v {
        (t[1], t[2])
    } else if t[1] == v {
        (t[2], t[0])
    } else {
        (t[0], t[1])
    }
}

/// Per-vertex flags (boundary, fixed) and valences of the current mesh.
fn classify(n: usize, tris: &[[u32; 3]], inc: &Inc, input_fixed: &[bool]) -> (Vec<u8>, Vec<u32>) {
    (0..n as u32)
        .into_par_iter()
        .with_min_len(1024)
        .map(|v| {
            let fan = inc.of(v);
            let mut f = if input_fixed.get(v as usize).copied().unwrap_or(false) { FIXED } else { 0 };
            if fan.is_empty() {
                return (FIXED, 0);
            }
            if fan.len() > MAX_FAN {
                return (FIXED, fan.len() as u32);
            }
            let mut nexts = [0u32; MAX_FAN];
            let mut prevs = [0u32; MAX_FAN];
            for (i, &t) in fan.iter().enumerate() {
                let (x, y) = next_prev(tris[t as usize], v);
                nexts[i] = x;
                prevs[i] = y;
            }
            let (nexts, prevs) = (&nexts[..fan.len()], &prevs[..fan.len()]);
            let boundary = nexts.iter().any(|x| !prevs.contains(x));
            let mut nbuf = [0u32; 2 * MAX_FAN];
            nbuf[..fan.len()].copy_from_slice(nexts);
            nbuf[fan.len()..2 * fan.len()].copy_from_slice(prevs);
            let nb = &mut nbuf[..2 * fan.len()];
            nb.sort_unstable();
            let distinct = 1 + nb.windows(2).filter(|w| w[0] != w[1]).count();
            // Manifold fan: k triangles and k (closed) or k+1 (open) distinct neighbours.
            let expect = if boundary { fan.len() + 1 } else { fan.len() };
            if distinct != expect {
                f |= FIXED;
            }
            if boundary {
                f |= BOUNDARY;
            }
            (f, distinct as u32)
        })
        .unzip()
}

/// Target length field on the input vertices (mm).
fn target_field(input: &TriMesh, el: &EdgeLength) -> Vec<f64> {
    match *el {
        EdgeLength::Uniform(l) => vec![l; input.n_vertices()],
        EdgeLength::Adaptive { min_mm, max_mm, max_deviation_mm } => {
            let normals = input.vertex_normals();
            let mut kappa = vec![0.0f64; input.n_vertices()];
            let p = input.positions();
            for t in input.triangles() {
                for k in 0..3 {
                    let (i, j) = (t[k] as usize, t[(k + 1) % 3] as usize);
                    let d = p[j] - p[i];
                    let l2 = d.norm_squared();
                    if l2 > 0.0 {
                        kappa[i] = kappa[i].max(2.0 * normals[i].dot(&d).abs() / l2);
                        kappa[j] = kappa[j].max(2.0 * normals[j].dot(&d).abs() / l2);
                    }
                }
            }
            kappa
                .iter()
                .map(|&k| if k > 0.0 { (8.0 * max_deviation_mm / k).sqrt() } else { max_mm })
                .map(|l| l.clamp(min_mm, max_mm))
                .collect()
        }
    }
}

/// Remeshes `mesh` towards the target edge length (see the module docs).
pub fn remesh(mesh: &TriMesh, opts: &RemeshOptions) -> Result<(TriMesh, RemeshReport), MeshError> {
    match opts.edge_length {
        EdgeLength::Uniform(l) if !(l.is_finite() && l > 0.0) => {
            return Err(MeshError::Unsupported(format!("remesh: edge length must be > 0 mm, got {l}")))
        }
        EdgeLength::Adaptive { min_mm, max_mm, max_deviation_mm }
            if !(min_mm.is_finite()
                && min_mm > 0.0
                && max_mm.is_finite()
                && max_mm >= min_mm
                && max_deviation_mm.is_finite()
                && max_deviation_mm > 0.0) =>
        {
            return Err(MeshError::Unsupported(format!(
                "remesh: adaptive lengths need 0 < min_mm <= max_mm and max_deviation_mm > 0, got \
                 min {min_mm}, max {max_mm}, deviation {max_deviation_mm}"
            )))
        }
        _ => {}
    }
    let mut report = RemeshReport {
        triangles_in: mesh.n_triangles(),
        triangles_out: 0,
        vertices_out: 0,
        iterations: opts.iterations,
        splits: 0,
        collapses: 0,
        flips: 0,
        mean_edge_mm: 0.0,
        min_edge_mm: 0.0,
        max_edge_mm: 0.0,
        max_projection_mm: 0.0,
    };
    if mesh.is_empty() {
        let out = TriMesh::default();
        return Ok((out, report));
    }
    let bvh = Bvh::build(mesh);
    let field = target_field(mesh, &opts.edge_length);
    let mut pos: Vec<P> = mesh.positions().iter().map(|p| [p.x, p.y, p.z]).collect();
    let mut tris: Vec<[u32; 3]> =
        mesh.triangles().iter().copied().filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2]).collect();
    let mut len: Vec<f64> = field.clone();
    // Vertices non-manifold in the input stay fixed for good.
    let mut input_fixed: Vec<bool> = {
        let inc = Inc::build(pos.len(), &tris);
        let (f, _) = classify(pos.len(), &tris, &inc, &[]);
        f.iter().map(|&x| x & FIXED != 0).collect()
    };
    let preserve = opts.boundary == BoundaryPolicy::Preserve;

    for _ in 0..opts.iterations {
        // 1. Split long edges.
        for _ in 0..SPLIT_ROUNDS {
            let inc = Inc::build(pos.len(), &tris);
            let (flags, _) = classify(pos.len(), &tris, &inc, &input_fixed);
            let s = split_long(&mut pos, &mut tris, &mut len, &flags, &inc, preserve);
            input_fixed.resize(pos.len(), false);
            report.splits += s;
            if s == 0 {
                break;
            }
        }
        // 2. Collapse short edges.
        for _ in 0..COLLAPSE_ROUNDS {
            let c = collapse_short(&mut pos, &mut tris, &len, &input_fixed);
            report.collapses += c;
            if c == 0 {
                break;
            }
        }
        // 3. Flip towards valence 6.
        for _ in 0..FLIP_ROUNDS {
            let f = flip_valence(&pos, &mut tris, &input_fixed);
            report.flips += f;
            if f == 0 {
                break;
            }
        }
        // 4. Tangential relaxation, 5. projection.
        let inc = Inc::build(pos.len(), &tris);
        let (flags, _) = classify(pos.len(), &tris, &inc, &input_fixed);
        relax(&mut pos, &tris, &inc, &flags);
        report.max_projection_mm = project(&mut pos, &mut len, &flags, &bvh, mesh, &field);
    }

    // Drop unreferenced vertices, keep order.
    let mut map = vec![u32::MAX; pos.len()];
    let mut out_pos = Vec::new();
    for t in &tris {
        for &v in t {
            if map[v as usize] == u32::MAX {
                map[v as usize] = 0;
            }
        }
    }
    for (v, m) in map.iter_mut().enumerate() {
        if *m == 0 {
            *m = out_pos.len() as u32;
            out_pos.push(Point3::new(pos[v][0], pos[v][1], pos[v][2]));
        }
    }
    let out_tris: Vec<[u32; 3]> =
        tris.iter().map(|t| [map[t[0] as usize], map[t[1] as usize], map[t[2] as usize]]).collect();
    let out = TriMesh::from_parts_trusted(out_pos, out_tris);
    let (mut sum, mut cnt, mut lo, mut hi) = (0.0, 0usize, f64::INFINITY, 0.0f64);
    for t in out.triangles() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let l = (out.positions()[a as usize] - out.positions()[b as usize]).norm();
            sum += l;
            cnt += 1;
            lo = lo.min(l);
            hi = hi.max(l);
        }
    }
    report.triangles_out = out.n_triangles();
    report.vertices_out = out.n_vertices();
    report.mean_edge_mm = if cnt > 0 { sum / cnt as f64 } else { 0.0 };
    report.min_edge_mm = if cnt > 0 { lo } else { 0.0 };
    report.max_edge_mm = hi;
    Ok((out, report))
}

/// Splits, in one sweep, every edge longer than 4/3 of its target; returns the number of splits.
fn split_long(
    pos: &mut Vec<P>,
    tris: &mut Vec<[u32; 3]>,
    len: &mut Vec<f64>,
    flags: &[u8],
    inc: &Inc,
    preserve: bool,
) -> usize {
    // Long edges as sorted (min, max) pairs.
    let mut long: Vec<(u32, u32)> = Vec::new();
    for t in tris.iter() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let la = 0.5 * (len[a as usize] + len[b as usize]);
            if dist2(pos[a as usize], pos[b as usize]) <= (4.0 / 3.0 * la).powi(2) {
                continue;
            }
            let boundary_edge = flags[a as usize] & flags[b as usize] & BOUNDARY != 0
                && !inc.of(a).iter().any(|&s| next_prev(tris[s as usize], a).1 == b);
            if boundary_edge && !preserve {
                continue;
            }
            long.push((a.min(b), a.max(b)));
        }
    }
    long.sort_unstable();
    long.dedup();
    if long.is_empty() {
        return 0;
    }
    let base = pos.len() as u32;
    for &(a, b) in &long {
        pos.push(mid(pos[a as usize], pos[b as usize]));
        len.push(0.5 * (len[a as usize] + len[b as usize]));
    }
    let midpoint = |a: u32, b: u32| -> Option<u32> {
        long.binary_search(&(a.min(b), a.max(b))).ok().map(|i| base + i as u32)
    };
    let mut out = Vec::with_capacity(tris.len() * 2);
    for &t in tris.iter() {
        let m = [midpoint(t[0], t[1]), midpoint(t[1], t[2]), midpoint(t[2], t[0])];
        match m.iter().filter(|x| x.is_some()).count() {
            0 => out.push(t),
            1 => {
                let k = m.iter().position(|x| x.is_some()).unwrap_or(0);
                let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                let mm = m[k].unwrap_or(a);
                out.push([a, mm, c]);
                out.push([mm, b, c]);
            }
            2 => {
                // Rotate so that the unsplit edge is (c, a).
                let k = m.iter().position(|x| x.is_none()).unwrap_or(0);
                let (a, b, c) = (t[(k + 1) % 3], t[(k + 2) % 3], t[k]);
                let (mab, mbc) = (m[(k + 1) % 3].unwrap_or(a), m[(k + 2) % 3].unwrap_or(b));
                out.push([mab, b, mbc]);
                let p = |v: u32| pos[v as usize];
                if dist2(p(a), p(mbc)) <= dist2(p(mab), p(c)) {
                    out.push([a, mab, mbc]);
                    out.push([a, mbc, c]);
                } else {
                    out.push([a, mab, c]);
                    out.push([mab, mbc, c]);
                }
            }
            _ => {
                let (m0, m1, m2) = (m[0].unwrap_or(t[0]), m[1].unwrap_or(t[1]), m[2].unwrap_or(t[2]));
                out.push([t[0], m0, m2]);
                out.push([m0, t[1], m1]);
                out.push([m2, m1, t[2]]);
                out.push([m0, m1, m2]);
            }
        }
    }
    *tris = out;
    long.len()
}

/// One greedy sweep of collapses of edges shorter than 4/5 of their target, shortest first, each
/// vertex in at most one collapse. Returns the number of collapses.
fn collapse_short(pos: &mut [P], tris: &mut Vec<[u32; 3]>, len: &[f64], input_fixed: &[bool]) -> usize {
    let n = pos.len();
    let inc = Inc::build(n, tris);
    let (flags, mut valence) = classify(n, tris, &inc, input_fixed);
    let mut cand: Vec<(u64, u32, u32)> = Vec::new();
    for t in tris.iter() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if a > b || (flags[a as usize] | flags[b as usize]) & FIXED != 0 {
                continue;
            }
            let l = 0.5 * (len[a as usize] + len[b as usize]);
            let d2 = dist2(pos[a as usize], pos[b as usize]);
            if d2 < (0.8 * l).powi(2) {
                cand.push((d2.to_bits(), a, b));
            }
        }
    }
    cand.sort_unstable();
    let mut remap: Vec<u32> = (0..n as u32).collect();
    let mut locked = vec![false; n];
    let mut count = 0;
    for &(_, a0, b0) in &cand {
        if locked[a0 as usize] || locked[b0 as usize] {
            continue;
        }
        let (fa, fb) = (flags[a0 as usize], flags[b0 as usize]);
        if (fa | fb) & FIXED != 0 || (fa & fb & BOUNDARY) != 0 {
            continue;
        }
        // Collapse the interior vertex into a boundary one; otherwise to the midpoint.
        let (a, b, p) = if fa & BOUNDARY != 0 {
            (b0, a0, pos[a0 as usize])
        } else if fb & BOUNDARY != 0 {
            (a0, b0, pos[b0 as usize])
        } else {
            (a0, b0, mid(pos[a0 as usize], pos[b0 as usize]))
        };
        if let Some(opp) = check_collapse(pos, tris, &inc, &remap, &valence, &flags, len, a, b, p) {
            remap[a as usize] = b;
            pos[b as usize] = p;
            locked[a as usize] = true;
            locked[b as usize] = true;
            count += 1;
            // Valences of the merged vertex and the two opposite vertices.
            let (va, vb) = (valence[a as usize], valence[b as usize]);
            valence[b as usize] = (va + vb).saturating_sub(4);
            for c in opp {
                valence[c as usize] = valence[c as usize].saturating_sub(1);
            }
        }
    }
    if count > 0 {
        let r = &remap;
        tris.retain_mut(|t| {
            *t = [r[t[0] as usize], r[t[1] as usize], r[t[2] as usize]];
            t[0] != t[1] && t[1] != t[2] && t[0] != t[2]
        });
    }
    count
}

/// Link condition, valences, maximum new edge length and normal turn of collapsing `a` into `b`
/// placed at `p`, against the current state. Returns the two vertices opposite the edge.
#[allow(clippy::too_many_arguments)]
fn check_collapse(
    pos: &[P],
    tris: &[[u32; 3]],
    inc: &Inc,
    remap: &[u32],
    valence: &[u32],
    flags: &[u8],
    len: &[f64],
    a: u32,
    b: u32,
    p: P,
) -> Option<[u32; 2]> {
    let mut ring = [(0u32, 0u32, false); MAX_FAN];
    let mut nr = 0;
    let mut opp = [u32::MAX; 2];
    let mut nopp = 0;
    for (v, other) in [(a, b), (b, a)] {
        for &t in inc.of(v) {
            let tr = tris[t as usize];
            let m = [remap[tr[0] as usize], remap[tr[1] as usize], remap[tr[2] as usize]];
            if m[0] == m[1] || m[1] == m[2] || m[0] == m[2] {
                continue;
            }
            let (x, y) = next_prev(m, v);
            if x == other || y == other {
                if v == a {
                    if nopp == 2 {
                        return None;
                    }
                    opp[nopp] = if x == other { y } else { x };
                    nopp += 1;
                }
                continue;
            }
            if nr == MAX_FAN {
                return None;
            }
            ring[nr] = (x, y, v == b);
            nr += 1;
        }
    }
    if nopp != 2 || opp[0] == opp[1] {
        return None;
    }
    let in_side = |x: u32, side: bool| ring[..nr].iter().any(|r| r.2 == side && (r.0 == x || r.1 == x));
    // Link condition: every vertex in both rings is an opposite vertex.
    for r in &ring[..nr] {
        if r.2 {
            continue;
        }
        for x in [r.0, r.1] {
            if in_side(x, true) && x != opp[0] && x != opp[1] {
                return None;
            }
        }
    }
    for &c in &opp {
        if flags[c as usize] & FIXED == 0 {
            let min = if flags[c as usize] & BOUNDARY != 0 { 3 } else { 4 };
            if valence[c as usize] < min {
                return None;
            }
        }
    }
    if (valence[a as usize] + valence[b as usize]).saturating_sub(4) < 3 {
        return None;
    }
    for r in &ring[..nr] {
        let v = if r.2 { b } else { a };
        let (px, py, pv) = (pos[r.0 as usize], pos[r.1 as usize], pos[v as usize]);
        // No new edge longer than 4/3 of its target.
        for x in [r.0, r.1] {
            let l = 0.5 * (len[x as usize] + len[b as usize]);
            if dist2(pos[x as usize], p) > (4.0 / 3.0 * l).powi(2) {
                return None;
            }
        }
        let n0 = cross(sub(px, pv), sub(py, pv));
        let n1 = cross(sub(px, p), sub(py, p));
        let (l0, l1) = (dot(n0, n0).sqrt(), dot(n1, n1).sqrt());
        let lmax2 = dist2(px, p).max(dist2(py, p)).max(dist2(px, py));
        if tol::is_degenerate_area(l1, lmax2) || dot(n0, n1) <= MAX_TURN_COS * l0 * l1 {
            return None;
        }
    }
    Some(opp)
}

/// One sweep of valence-improving flips, each vertex in at most one flip. Returns the count.
fn flip_valence(pos: &[P], tris: &mut [[u32; 3]], input_fixed: &[bool]) -> usize {
    let n = pos.len();
    let inc = Inc::build(n, tris);
    let (flags, mut valence) = classify(n, tris, &inc, input_fixed);
    let mut locked = vec![false; n];
    let mut count = 0;
    let target = |v: u32| if flags[v as usize] & BOUNDARY != 0 { 4i64 } else { 6i64 };
    for t0 in 0..tris.len() {
        for k in 0..3 {
            let tr = tris[t0];
            let (a, b, c) = (tr[k], tr[(k + 1) % 3], tr[(k + 2) % 3]);
            if a > b {
                continue;
            }
            if [a, b, c].iter().any(|&v| locked[v as usize] || flags[v as usize] & FIXED != 0) {
                continue;
            }
            if flags[a as usize] & flags[b as usize] & BOUNDARY != 0 {
                continue;
            }
            // The other triangle (a, d, b), which holds the reverse half-edge b -> a.
            let Some(&t1) =
                inc.of(a).iter().find(|&&s| s as usize != t0 && next_prev(tris[s as usize], a).1 == b)
            else {
                continue;
            };
            let (d, _) = next_prev(tris[t1 as usize], a);
            if locked[d as usize] || flags[d as usize] & FIXED != 0 || c == d {
                continue;
            }
            // c–d must not be an edge already.
            if inc.of(c).iter().any(|&s| tris[s as usize].contains(&d)) {
                continue;
            }
            let dev = |va: i64, vb: i64, vc: i64, vd: i64| {
                (va - target(a)).pow(2)
                    + (vb - target(b)).pow(2)
                    + (vc - target(c)).pow(2)
                    + (vd - target(d)).pow(2)
            };
            let (va, vb, vc, vd) = (
                valence[a as usize] as i64,
                valence[b as usize] as i64,
                valence[c as usize] as i64,
                valence[d as usize] as i64,
            );
            if va <= 3 || vb <= 3 || dev(va - 1, vb - 1, vc + 1, vd + 1) >= dev(va, vb, vc, vd) {
                continue;
            }
            // Geometry: the quad a, d, b, c (counter-clockwise) gets the diagonal c–d instead of
            // a–b: (a, b, c) + (a, d, b) become (c, a, d) + (d, b, c).
            let p = |v: u32| pos[v as usize];
            let n_old = {
                let n1 = cross(sub(p(b), p(a)), sub(p(c), p(a)));
                let n2 = cross(sub(p(a), p(b)), sub(p(d), p(b)));
                [n1[0] + n2[0], n1[1] + n2[1], n1[2] + n2[2]]
            };
            let mut ok = true;
            for q in [[c, a, d], [d, b, c]] {
                let nn = cross(sub(p(q[1]), p(q[0])), sub(p(q[2]), p(q[0])));
                let l = dot(nn, nn).sqrt();
                let lmax2 = dist2(p(q[0]), p(q[1])).max(dist2(p(q[1]), p(q[2]))).max(dist2(p(q[2]), p(q[0])));
                if tol::is_degenerate_area(l, lmax2)
                    || dot(nn, n_old) <= MAX_TURN_COS * l * dot(n_old, n_old).sqrt()
                {
                    ok = false;
                }
            }
            if !ok {
                continue;
            }
            tris[t0] = [c, a, d];
            tris[t1 as usize] = [d, b, c];
            valence[a as usize] -= 1;
            valence[b as usize] -= 1;
            valence[c as usize] += 1;
            valence[d as usize] += 1;
            for v in [a, b, c, d] {
                locked[v as usize] = true;
            }
            count += 1;
            break;
        }
    }
    count
}

/// Tangential relaxation: each free vertex moves to the centroid of its neighbours, minus the
/// normal component of that move.
fn relax(pos: &mut [P], tris: &[[u32; 3]], inc: &Inc, flags: &[u8]) {
    let old = pos.to_vec();
    pos.par_iter_mut().enumerate().with_min_len(1024).for_each(|(v, out)| {
        if flags[v] & (FIXED | BOUNDARY) != 0 {
            return;
        }
        let fan = inc.of(v as u32);
        if fan.is_empty() {
            return;
        }
        let mut c = [0.0; 3];
        let mut nrm = [0.0; 3];
        let mut k = 0.0;
        for &t in fan {
            let tr = tris[t as usize];
            let (x, y) = next_prev(tr, v as u32);
            let (px, py) = (old[x as usize], old[y as usize]);
            // Each neighbour appears twice around a closed fan: sum the `next` corners only.
            c = [c[0] + px[0], c[1] + px[1], c[2] + px[2]];
            k += 1.0;
            let nn = cross(sub(px, old[v]), sub(py, old[v]));
            nrm = [nrm[0] + nn[0], nrm[1] + nn[1], nrm[2] + nn[2]];
        }
        let c = [c[0] / k, c[1] / k, c[2] / k];
        let ln = dot(nrm, nrm).sqrt();
        if ln == 0.0 {
            return;
        }
        let u = [nrm[0] / ln, nrm[1] / ln, nrm[2] / ln];
        let d = sub(c, old[v]);
        let dn = dot(d, u);
        *out = [old[v][0] + d[0] - dn * u[0], old[v][1] + d[1] - dn * u[1], old[v][2] + d[2] - dn * u[2]];
    });
}

/// Projects the free vertices onto the input surface and updates their target length from the
/// input field. Returns the largest projection distance.
fn project(pos: &mut [P], len: &mut [f64], flags: &[u8], bvh: &Bvh, input: &TriMesh, field: &[f64]) -> f64 {
    let pts: Vec<Point3> = pos.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect();
    let hits = bvh.closest_points(&pts);
    let mut maxd = 0.0f64;
    for (v, h) in hits.into_iter().enumerate() {
        let Some(h) = h else { continue };
        let t = input.triangles()[h.triangle as usize];
        let bc = h.barycentric;
        len[v] = bc[0] * field[t[0] as usize] + bc[1] * field[t[1] as usize] + bc[2] * field[t[2] as usize];
        if flags.get(v).is_some_and(|&f| f & (FIXED | BOUNDARY) != 0) {
            continue;
        }
        maxd = maxd.max(h.distance_squared.sqrt());
        pos[v] = [h.point.x, h.point.y, h.point.z];
    }
    maxd
}
