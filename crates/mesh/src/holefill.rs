//! Hole filling after Liepa 2003, "Filling holes in meshes" (Eurographics Symposium on Geometry
//! Processing, pp. 200–205):
//!
//! 1. **Triangulation** of the hole's boundary polygon by dynamic programming (Barequet & Sharir
//!    1995), minimising lexicographically the largest dihedral angle between adjacent triangles
//!    (the mesh triangles beside the hole included), then the total area. O(n³) in the number of
//!    boundary vertices `n`; diagonals that already exist as mesh edges are forbidden, so the patch
//!    never creates a non-manifold edge. Each triangle of the result is tested with exact
//!    predicates (Shewchuk 1997, via [`crate::selfintersect`]) against the mesh triangles around
//!    the hole; one that cuts them (a crumpled scan rim) is banned and the programme re-run, up to
//!    8 times, after which the hole is refused rather than filled with a self-intersecting patch.
//!    (Only the coarse triangulation is tested, against the triangles that touch the boundary.)
//! 2. **Refinement** to the surrounding edge density: a patch triangle is split at its centroid when
//!    `α · |c − v|` exceeds both the centroid's and each corner's scale `σ` (a vertex's mean incident
//!    edge length in the mesh; new vertices inherit the mean of their triangle), with Liepa's
//!    `α = √2`; after every sweep of splits, interior edges are relaxed by Delaunay edge swaps (an
//!    edge is swapped when its two opposite angles sum to more than 180°).
//! 3. **Fairing** of the new interior vertices with the scale-dependent umbrella operator
//!    (Fujiwara 1995; Desbrun, Meyer, Schröder & Barr 1999: weights `1 / |x_i − x_j|`, measured on
//!    the refined patch before fairing): either the membrane `Δx = 0` or, by default, the thin plate
//!    `Δ²x = 0`, whose Laplacian at the boundary vertices includes their mesh neighbours, so the patch
//!    continues the surrounding surface's slope. Solved by conjugate gradients on the symmetric
//!    forms `K` and `K D⁻¹ K` (`K = D − W`), which are positive definite on the unknowns.
//!
//! The patch is oriented against the boundary half-edges, so a consistently oriented mesh stays
//! consistently oriented. Coordinates are those of the mesh (mm).

use std::collections::{HashMap, HashSet};

use serde::Serialize;

use crate::selfintersect::triangles_intersect;
use crate::topology::NONE;
use crate::{MeshError, TriMesh};
use jawcad_core::{tol, Aabb, Point3, Vector3};

/// How the new vertices of a patch are placed after refinement.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[non_exhaustive]
pub enum Fairing {
    /// Leave them at their refinement positions (on the flat triangulation).
    None,
    /// Membrane: umbrella Laplacian `Δx = 0` (minimal-area-like, flat across a planar boundary).
    Harmonic,
    /// Thin plate: umbrella bi-Laplacian `Δ²x = 0` (continues the surrounding slope; Liepa's choice).
    Biharmonic,
}

/// Whether the triangulation is refined to the surrounding edge density.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[non_exhaustive]
pub enum Refinement {
    /// Keep the coarse triangulation of the boundary polygon.
    None,
    /// Split triangles until their size matches the boundary's edge lengths (Liepa 2003, §3.2).
    SurroundingDensity,
}

/// Options of [`fill_hole`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HoleFillOptions {
    /// Refinement of the coarse triangulation.
    pub refinement: Refinement,
    /// Liepa's density factor α (√2 in the paper): larger gives fewer, bigger triangles.
    pub density_factor: f64,
    /// Placement of the new vertices.
    pub fairing: Fairing,
    /// Holes with more boundary vertices are refused (the triangulation is O(n³) time, O(n²) memory).
    pub max_boundary_vertices: usize,
}

impl Default for HoleFillOptions {
    fn default() -> Self {
        HoleFillOptions {
            refinement: Refinement::SurroundingDensity,
            density_factor: std::f64::consts::SQRT_2,
            fairing: Fairing::Biharmonic,
            max_boundary_vertices: 1000,
        }
    }
}

/// What [`fill_hole`] did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HoleFillStats {
    /// Vertices on the hole's boundary.
    pub boundary_vertices: usize,
    /// Largest distance between two boundary vertices (mm).
    pub diameter_mm: f64,
    /// Triangles added.
    pub patch_triangles: usize,
    /// Vertices added (interior of the patch).
    pub new_vertices: usize,
    /// Area of the patch (mm²).
    pub patch_area_mm2: f64,
}

/// Largest distance between two vertices of a loop (mm): the hole's diameter.
pub fn loop_diameter(positions: &[Point3], boundary_loop: &[u32]) -> f64 {
    let mut d2 = 0.0f64;
    for (i, &a) in boundary_loop.iter().enumerate() {
        let pa = positions[a as usize];
        for &b in &boundary_loop[i + 1..] {
            d2 = d2.max((positions[b as usize] - pa).norm_squared());
        }
    }
    d2.sqrt()
}

/// Fills the hole bounded by `boundary_loop` (vertex indices, in either direction) with a refined,
/// faired patch, appending vertices and triangles to `mesh`. New vertices get the mean colour and
/// quality of the boundary; new triangles the label of the triangle beside the first boundary edge.
///
/// Errors when the loop has fewer than three or repeated vertices, an index out of range, is not
/// a chain of boundary edges of `mesh`, or has more than `max_boundary_vertices` vertices.
pub fn fill_hole(
    mesh: &mut TriMesh,
    boundary_loop: &[u32],
    opts: &HoleFillOptions,
) -> Result<HoleFillStats, MeshError> {
    let nv = mesh.n_vertices();
    if let Some(&bad) = boundary_loop.iter().find(|&&v| v as usize >= nv) {
        return Err(MeshError::Unsupported(format!(
            "hole boundary vertex {bad} does not exist (the mesh has {nv} vertices)"
        )));
    }
    let set: HashSet<u32> = boundary_loop.iter().copied().collect();
    let mut incident: HashMap<u32, Vec<u32>> = HashMap::new();
    for (t, tri) in mesh.triangles().iter().enumerate() {
        for &v in tri {
            if set.contains(&v) {
                let e = incident.entry(v).or_default();
                if e.last() != Some(&(t as u32)) {
                    e.push(t as u32);
                }
            }
        }
    }
    let empty: Vec<u32> = Vec::new();
    let patch = build_patch(mesh, boundary_loop, &|v| incident.get(&v).unwrap_or(&empty).as_slice(), opts)?;
    let stats = patch.stats.clone();
    apply_patches(mesh, vec![patch]);
    Ok(stats)
}

/// A computed patch, ready to be appended to its mesh by [`apply_patches`].
#[derive(Clone, Debug)]
pub(crate) struct Patch {
    /// Positions of the new vertices.
    new_positions: Vec<Point3>,
    /// Triangles: values `< n_vertices` are mesh vertices, `NONE - k` stands for new vertex `k`.
    triangles: Vec<[u32; 3]>,
    /// Boundary (mesh) vertices, for attribute averaging.
    boundary: Vec<u32>,
    /// Triangle beside the first boundary edge (label source).
    beside: u32,
    /// Figures for the report.
    pub(crate) stats: HoleFillStats,
}

/// Appends patches to `mesh`, keeping attributes (see [`fill_hole`]).
pub(crate) fn apply_patches(mesh: &mut TriMesh, patches: Vec<Patch>) {
    if patches.is_empty() {
        return;
    }
    let colors = mesh.vertex_colors().map(|c| c.to_vec());
    let quality = mesh.vertex_quality().map(|q| q.to_vec());
    let labels = mesh.face_labels().cloned();
    let mut pos = mesh.positions().to_vec();
    let mut tris = mesh.triangles().to_vec();
    let mut colors = colors;
    let mut quality = quality;
    let mut labels = labels;
    for p in &patches {
        let base = pos.len() as u32;
        pos.extend_from_slice(&p.new_positions);
        for t in &p.triangles {
            let k_new = p.new_positions.len() as u32;
            tris.push(t.map(|v| if v > NONE - k_new { base + (NONE - v) } else { v }));
        }
        if let Some(c) = &mut colors {
            let mut acc = [0u64; 4];
            for &v in &p.boundary {
                for k in 0..4 {
                    acc[k] += c[v as usize][k] as u64;
                }
            }
            let n = p.boundary.len().max(1) as u64;
            let mean = acc.map(|s| ((s + n / 2) / n) as u8);
            c.extend(std::iter::repeat_n(mean, p.new_positions.len()));
        }
        if let Some(q) = &mut quality {
            let mean =
                p.boundary.iter().map(|&v| q[v as usize]).sum::<f64>() / p.boundary.len().max(1) as f64;
            q.extend(std::iter::repeat_n(mean, p.new_positions.len()));
        }
        if let Some(l) = &mut labels {
            let lab = l.per_triangle.get(p.beside as usize).copied().unwrap_or(0);
            l.per_triangle.extend(std::iter::repeat_n(lab, p.triangles.len()));
        }
    }
    let mut out = TriMesh::from_parts_trusted(pos, tris);
    // The lengths match by construction, so these cannot fail; a failure would only drop attributes.
    let _ = out.set_vertex_colors(colors);
    let _ = out.set_vertex_quality(quality);
    let _ = out.set_face_labels(labels);
    *mesh = out;
}

/// What the mesh looks like around the hole, in the loop's local numbering.
struct Around {
    /// Loop vertices, oriented so that `v[i] -> v[i + 1]` is a mesh half-edge.
    lp: Vec<u32>,
    /// Third vertex of the mesh triangle beside each loop edge `i -> i + 1`.
    opposite: Vec<Point3>,
    /// Triangle beside loop edge 0.
    beside0: u32,
    /// Mesh neighbours (global ids) of each loop vertex.
    ring: Vec<Vec<u32>>,
    /// Mesh edges between non-consecutive loop vertices (local pairs, smaller first).
    forbidden: HashSet<(u32, u32)>,
    /// Mesh triangles using a loop vertex (increasing), which the patch must not cut.
    ring_tris: Vec<u32>,
}

fn gather<'a>(
    mesh: &TriMesh,
    boundary_loop: &[u32],
    incident: &dyn Fn(u32) -> &'a [u32],
) -> Result<Around, MeshError> {
    let n = boundary_loop.len();
    if n < 3 {
        return Err(MeshError::Unsupported(format!("a hole boundary needs at least 3 vertices, got {n}")));
    }
    let mut local: HashMap<u32, u32> = HashMap::with_capacity(n);
    for (i, &v) in boundary_loop.iter().enumerate() {
        if local.insert(v, i as u32).is_some() {
            return Err(MeshError::Unsupported(format!(
                "hole boundary visits vertex {v} twice (a non-manifold boundary vertex)"
            )));
        }
    }
    let tris = mesh.triangles();
    // For each loop edge i (v_i -> v_{i+1}): the triangles traversing it forward / backward.
    let mut fwd: Vec<Vec<u32>> = vec![Vec::new(); n];
    let mut bwd: Vec<Vec<u32>> = vec![Vec::new(); n];
    let mut ring: Vec<Vec<u32>> = vec![Vec::new(); n];
    let mut forbidden = HashSet::new();
    let mut ring_tris: Vec<u32> = Vec::new();
    for (i, &v) in boundary_loop.iter().enumerate() {
        ring_tris.extend_from_slice(incident(v));
        for &t in incident(v) {
            let tri = tris[t as usize];
            if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
                continue;
            }
            for k in 0..3 {
                let (p, q) = (tri[k], tri[(k + 1) % 3]);
                if p != v && q != v {
                    continue;
                }
                let other = if p == v { q } else { p };
                ring[i].push(other);
                if let Some(&j) = local.get(&other) {
                    let j = j as usize;
                    if p == v && j == (i + 1) % n {
                        fwd[i].push(t);
                    } else if q == v && j == (i + 1) % n {
                        bwd[i].push(t);
                    } else if j != (i + 1) % n && (j + 1) % n != i {
                        let (a, b) = (i.min(j) as u32, i.max(j) as u32);
                        forbidden.insert((a, b));
                    }
                }
            }
        }
        ring[i].sort_unstable();
        ring[i].dedup();
    }
    let all_fwd = (0..n).all(|i| fwd[i].len() == 1 && bwd[i].is_empty());
    let all_bwd = (0..n).all(|i| bwd[i].len() == 1 && fwd[i].is_empty());
    if !all_fwd && !all_bwd {
        let i = (0..n).find(|&i| fwd[i].len() + bwd[i].len() != 1).unwrap_or(0);
        return Err(MeshError::Unsupported(format!(
            "vertices {} and {} of the hole boundary are not joined by a boundary edge of the mesh \
             ({} triangles share that edge)",
            boundary_loop[i],
            boundary_loop[(i + 1) % n],
            fwd[i].len() + bwd[i].len()
        )));
    }
    // Orient so that loop edges are traversed forward by the mesh.
    let (lp, beside, ring, forbidden) = if all_fwd {
        (boundary_loop.to_vec(), fwd.iter().map(|f| f[0]).collect::<Vec<_>>(), ring, forbidden)
    } else {
        // Reversed loop: new index of old vertex i is n - 1 - i; new edge j joins old n-1-j and n-2-j,
        // which is old edge n-2-j (mod n) traversed backward.
        let lp: Vec<u32> = boundary_loop.iter().rev().copied().collect();
        let beside = (0..n).map(|j| bwd[(2 * n - 2 - j) % n][0]).collect();
        let ring = ring.into_iter().rev().collect();
        let forbidden = forbidden
            .into_iter()
            .map(|(a, b)| {
                let (a, b) = (n as u32 - 1 - a, n as u32 - 1 - b);
                (a.min(b), a.max(b))
            })
            .collect();
        (lp, beside, ring, forbidden)
    };
    let pos = mesh.positions();
    let opposite = (0..n)
        .map(|i| {
            let tri = tris[beside[i] as usize];
            let third = tri.iter().copied().find(|&w| w != lp[i] && w != lp[(i + 1) % n]).unwrap_or(lp[i]);
            pos[third as usize]
        })
        .collect();
    ring_tris.sort_unstable();
    ring_tris.dedup();
    Ok(Around { lp, opposite, beside0: beside[0], ring, forbidden, ring_tris })
}

/// Computes the patch for one hole; `incident(v)` lists the mesh triangles using vertex `v`.
pub(crate) fn build_patch<'a>(
    mesh: &TriMesh,
    boundary_loop: &[u32],
    incident: &dyn Fn(u32) -> &'a [u32],
    opts: &HoleFillOptions,
) -> Result<Patch, MeshError> {
    let n = boundary_loop.len();
    if n > opts.max_boundary_vertices {
        return Err(MeshError::Unsupported(format!(
            "hole with {n} boundary vertices is larger than the limit of {} for filling",
            opts.max_boundary_vertices
        )));
    }
    if !(opts.density_factor.is_finite() && opts.density_factor > 0.0) {
        return Err(MeshError::Unsupported(format!(
            "hole-filling density factor must be positive and finite, got {}",
            opts.density_factor
        )));
    }
    let around = gather(mesh, boundary_loop, incident)?;
    let pos = mesh.positions();
    let bpos: Vec<Point3> = around.lp.iter().map(|&v| pos[v as usize]).collect();
    // Triangulate; a triangle that cuts the surrounding surface (scans often have crumpled rims) is
    // banned and the triangulation redone, a few times at most.
    const MAX_RETRIES: usize = 8;
    let mut banned: HashSet<[u32; 3]> = HashSet::new();
    let mut attempt = 0;
    let coarse = loop {
        let coarse = triangulate(&bpos, &around.opposite, &around.forbidden, &banned).ok_or_else(|| {
            MeshError::Unsupported(format!(
                "hole at vertex {} cannot be triangulated without duplicating existing mesh edges or \
                 cutting the surrounding surface",
                around.lp[0]
            ))
        })?;
        let bad = cutting_triangles(mesh, &around, &coarse);
        if bad.is_empty() {
            break coarse;
        }
        attempt += 1;
        if attempt > MAX_RETRIES {
            return Err(MeshError::Unsupported(format!(
                "hole at vertex {}: every triangulation tried cuts the surrounding surface",
                around.lp[0]
            )));
        }
        for t in bad {
            let mut k = t;
            k.sort_unstable();
            banned.insert(k);
        }
    };
    let mut pm = PatchMesh::new(bpos.clone(), coarse, around.forbidden.clone());
    if opts.refinement == Refinement::SurroundingDensity {
        // σ of a boundary vertex: mean length of its mesh edges.
        let sigma: Vec<f64> = (0..n)
            .map(|i| {
                let r = &around.ring[i];
                if r.is_empty() {
                    0.0
                } else {
                    r.iter().map(|&w| (pos[w as usize] - bpos[i]).norm()).sum::<f64>() / r.len() as f64
                }
            })
            .collect();
        pm.refine(sigma, opts.density_factor);
    }
    if opts.fairing != Fairing::None && pm.pos.len() > n {
        pm.fair(&around, pos, opts.fairing);
    }
    // Emit: local 0..n are loop vertices, n.. new vertices encoded NONE - k.
    let triangles = pm
        .tris
        .iter()
        .map(|t| t.map(|v| if (v as usize) < n { around.lp[v as usize] } else { NONE - (v - n as u32) }))
        .collect::<Vec<_>>();
    let patch_area_mm2 = pm.tris.iter().map(|t| 0.5 * tri_normal(&pm.pos, *t).norm()).sum::<f64>();
    let stats = HoleFillStats {
        boundary_vertices: n,
        diameter_mm: loop_diameter(pos, &around.lp),
        patch_triangles: triangles.len(),
        new_vertices: pm.pos.len() - n,
        patch_area_mm2,
    };
    Ok(Patch {
        new_positions: pm.pos[n..].to_vec(),
        triangles,
        boundary: around.lp,
        beside: around.beside0,
        stats,
    })
}

#[inline]
fn tri_normal(p: &[Point3], t: [u32; 3]) -> Vector3 {
    let (a, b, c) = (p[t[0] as usize], p[t[1] as usize], p[t[2] as usize]);
    (b - a).cross(&(c - a))
}

/// The coarse patch triangles (local indices) that intersect a mesh triangle around the hole,
/// decided exactly by [`crate::selfintersect`]'s predicate (shared corners do not count).
fn cutting_triangles(mesh: &TriMesh, around: &Around, coarse: &[[u32; 3]]) -> Vec<[u32; 3]> {
    let pos = mesh.positions();
    let ring: Vec<([Point3; 3], [u32; 3], Aabb)> = around
        .ring_tris
        .iter()
        .filter(|&&t| !crate::check::is_degenerate_triangle(mesh, t as usize))
        .map(|&t| {
            let c = mesh.triangle(t as usize);
            (c, mesh.triangles()[t as usize], Aabb::from_points(c).unwrap_or(Aabb::EMPTY))
        })
        .collect();
    let mut bad = Vec::new();
    for t in coarse {
        let g = t.map(|v| around.lp[v as usize]);
        let c = g.map(|v| pos[v as usize]);
        let lmax2 =
            (c[1] - c[0]).norm_squared().max((c[2] - c[1]).norm_squared()).max((c[0] - c[2]).norm_squared());
        if tol::is_degenerate_area((c[1] - c[0]).cross(&(c[2] - c[0])).norm(), lmax2) {
            continue;
        }
        let bb = Aabb::from_points(c).unwrap_or(Aabb::EMPTY);
        if ring.iter().any(|(q, iq, qb)| bb.intersects(qb) && triangles_intersect(&c, &g, q, iq)) {
            bad.push(*t);
        }
    }
    bad
}

/// Cosine of the angle between two unit (or zero) normals; −1 (180°, the worst) when either is zero.
#[inline]
fn cos_between(n1: &Vector3, n2: &Vector3) -> f64 {
    if n1.norm_squared() > 0.0 && n2.norm_squared() > 0.0 {
        n1.dot(n2)
    } else {
        -1.0
    }
}

/// Unit vector, or zero for a zero (or non-finite) vector.
#[inline]
fn unit_or_zero(v: Vector3) -> Vector3 {
    let l = v.norm();
    if l > 0.0 && l.is_finite() {
        v / l
    } else {
        Vector3::zeros()
    }
}

/// One entry of Liepa's DP table for the sub-polygon `i..=k`: the lexicographic weight (cosine of
/// the largest dihedral angle, larger is better; total area) and the unit normal of the triangle
/// on the diagonal `(i, k)`.
#[derive(Clone, Copy, Debug)]
struct Cell {
    cos: f64,
    area: f64,
    normal: Vector3,
}

impl Cell {
    const NONE: Cell =
        Cell { cos: f64::NEG_INFINITY, area: f64::INFINITY, normal: Vector3::new(0.0, 0.0, 0.0) };

    #[inline]
    fn valid(&self) -> bool {
        self.area.is_finite()
    }

    /// Whether (cos, area) beats `self`; cosines within [`tol::DIHEDRAL_COS_TIE`] tie and area decides.
    #[inline]
    fn beaten_by(&self, cos: f64, area: f64) -> bool {
        if (cos - self.cos).abs() > tol::DIHEDRAL_COS_TIE {
            cos > self.cos
        } else {
            area < self.area
        }
    }
}

/// Triangulates the polygon `p` (oriented so that `p[i] -> p[i + 1]` are mesh half-edges, with the
/// mesh triangle beside edge `i` having third vertex `opp[i]`). Returns local triangles oriented
/// against the polygon, or `None` when every triangulation needs a forbidden diagonal.
fn triangulate(
    p: &[Point3],
    opp: &[Point3],
    forbidden: &HashSet<(u32, u32)>,
    banned: &HashSet<[u32; 3]>,
) -> Option<Vec<[u32; 3]>> {
    let n = p.len();
    // Unit mesh-side normals of the loop edges (the mesh triangle traverses p[i] -> p[i+1] -> opp[i]).
    let edge_normal: Vec<Vector3> =
        (0..n).map(|i| unit_or_zero((p[(i + 1) % n] - p[i]).cross(&(opp[i] - p[i])))).collect();
    // Row-major table `row[i * n + k]` and its transpose `col[k * n + i]`, so that the inner loop over
    // `m` reads both halves contiguously.
    let mut row = vec![Cell::NONE; n * n];
    let mut col = vec![Cell::NONE; n * n];
    let mut lam = vec![NONE; n * n];
    for i in 0..n - 1 {
        // A polygon edge: no triangle, no angle; its "normal" is the mesh triangle's.
        let c = Cell { cos: 1.0, area: 0.0, normal: edge_normal[i] };
        row[i * n + i + 1] = c;
        col[(i + 1) * n + i] = c;
    }
    for len in 2..n {
        for i in 0..n - len {
            let k = i + len;
            let top = i == 0 && k == n - 1;
            if !top && forbidden.contains(&(i as u32, k as u32)) {
                continue;
            }
            let (pi, pk) = (p[i], p[k]);
            let dik = pk - pi;
            let mut best = Cell::NONE;
            let mut best_m = NONE;
            let left = &row[i * n..i * n + k];
            let right = &col[k * n..k * n + k];
            for m in i + 1..k {
                let (cl, cr) = (&left[m], &right[m]);
                if !cl.valid() || !cr.valid() {
                    continue;
                }
                // Patch triangle [p_i, p_k, p_m] (oriented against the polygon).
                let nt = dik.cross(&(p[m] - pi));
                let twice_area = nt.norm();
                let area = cl.area + cr.area + 0.5 * twice_area;
                if cl.cos.min(cr.cos) < best.cos - tol::DIHEDRAL_COS_TIE {
                    continue; // its largest angle is already worse than the best's
                }
                if !banned.is_empty() && banned.contains(&[i as u32, m as u32, k as u32]) {
                    continue;
                }
                let ntu = if twice_area > 0.0 { nt / twice_area } else { Vector3::zeros() };
                // Neighbours across (i, m) and (m, k): the mesh triangle or the sub-solution's.
                let mut c = cos_between(&ntu, &cl.normal).min(cos_between(&ntu, &cr.normal));
                if top {
                    c = c.min(cos_between(&ntu, &edge_normal[n - 1]));
                }
                let c = c.min(cl.cos).min(cr.cos);
                if best.beaten_by(c, area) {
                    best = Cell { cos: c, area, normal: ntu };
                    best_m = m as u32;
                }
            }
            row[i * n + k] = best;
            col[k * n + i] = best;
            lam[i * n + k] = best_m;
        }
    }
    if lam[n - 1] == NONE {
        return None;
    }
    let mut out = Vec::with_capacity(n - 2);
    let mut stack = vec![(0usize, n - 1)];
    while let Some((i, k)) = stack.pop() {
        if k < i + 2 {
            continue;
        }
        let m = lam[i * n + k] as usize;
        out.push([i as u32, k as u32, m as u32]);
        stack.push((m, k));
        stack.push((i, m));
    }
    Some(out)
}

/// A patch being refined: local vertices (loop first) and triangles with a directed-edge map.
struct PatchMesh {
    n_boundary: usize,
    pos: Vec<Point3>,
    tris: Vec<[u32; 3]>,
    /// Directed edge -> triangle.
    he: HashMap<(u32, u32), u32>,
    /// Forbidden boundary-vertex pairs (mesh edges).
    forbidden: HashSet<(u32, u32)>,
}

impl PatchMesh {
    fn new(pos: Vec<Point3>, tris: Vec<[u32; 3]>, forbidden: HashSet<(u32, u32)>) -> Self {
        let mut pm =
            PatchMesh { n_boundary: pos.len(), pos, tris: Vec::new(), he: HashMap::new(), forbidden };
        for t in tris {
            pm.push(t);
        }
        pm
    }

    fn push(&mut self, t: [u32; 3]) -> u32 {
        let id = self.tris.len() as u32;
        self.tris.push(t);
        self.link(id);
        id
    }

    fn link(&mut self, id: u32) {
        let t = self.tris[id as usize];
        for k in 0..3 {
            self.he.insert((t[k], t[(k + 1) % 3]), id);
        }
    }

    fn unlink(&mut self, id: u32) {
        let t = self.tris[id as usize];
        for k in 0..3 {
            self.he.remove(&(t[k], t[(k + 1) % 3]));
        }
    }

    /// Swaps edge (a, b) when it is interior and not locally Delaunay. Returns whether it swapped.
    fn relax(&mut self, a: u32, b: u32) -> bool {
        let (Some(&t1), Some(&t2)) = (self.he.get(&(a, b)), self.he.get(&(b, a))) else { return false };
        let c = third(self.tris[t1 as usize], a, b);
        let d = third(self.tris[t2 as usize], b, a);
        if c == d || self.he.contains_key(&(c, d)) || self.he.contains_key(&(d, c)) {
            return false;
        }
        let nb = self.n_boundary as u32;
        if c < nb && d < nb && self.forbidden.contains(&(c.min(d), c.max(d))) {
            return false;
        }
        let p = &self.pos;
        let (pa, pb, pc, pd) = (p[a as usize], p[b as usize], p[c as usize], p[d as usize]);
        let ang = |o: Point3, x: Point3, y: Point3| {
            let (u, v) = (x - o, y - o);
            u.cross(&v).norm().atan2(u.dot(&v))
        };
        // Not Delaunay when the opposite angles sum to more than π (with a margin against cycling).
        if ang(pc, pa, pb) + ang(pd, pa, pb) <= std::f64::consts::PI + tol::ANGLE_EPS_DEG.to_radians() {
            return false;
        }
        // The swapped pair must face the same way as the old pair (no fold-over).
        let n_old = (pb - pa).cross(&(pc - pa)) + (pa - pb).cross(&(pd - pb));
        let n1 = (pd - pa).cross(&(pc - pa));
        let n2 = (pb - pd).cross(&(pc - pd));
        if n1.dot(&n_old) <= 0.0 || n2.dot(&n_old) <= 0.0 {
            return false;
        }
        self.unlink(t1);
        self.unlink(t2);
        self.tris[t1 as usize] = [a, d, c];
        self.tris[t2 as usize] = [d, b, c];
        self.link(t1);
        self.link(t2);
        true
    }

    /// Liepa's refinement with scale `sigma` per boundary vertex and density factor `alpha`.
    fn refine(&mut self, mut sigma: Vec<f64>, alpha: f64) {
        // Bounds keep pathological inputs from running away; real holes stop far earlier.
        const MAX_SWEEPS: usize = 200;
        const MAX_RELAX_SWEEPS: usize = 50;
        for _ in 0..MAX_SWEEPS {
            let mut split = false;
            let nt = self.tris.len();
            for t in 0..nt {
                let tri = self.tris[t];
                let pc = Point3::from(
                    (self.pos[tri[0] as usize].coords
                        + self.pos[tri[1] as usize].coords
                        + self.pos[tri[2] as usize].coords)
                        / 3.0,
                );
                let sc = (sigma[tri[0] as usize] + sigma[tri[1] as usize] + sigma[tri[2] as usize]) / 3.0;
                let ok = tri.iter().all(|&v| {
                    let d = alpha * (pc - self.pos[v as usize]).norm();
                    d > sc && d > sigma[v as usize]
                });
                if !ok {
                    continue;
                }
                let c = self.pos.len() as u32;
                self.pos.push(pc);
                sigma.push(sc);
                self.unlink(t as u32);
                let [a, b, d] = tri;
                self.tris[t] = [a, b, c];
                self.link(t as u32);
                self.push([b, d, c]);
                self.push([d, a, c]);
                self.relax(a, b);
                self.relax(b, d);
                self.relax(d, a);
                split = true;
            }
            if !split {
                break;
            }
            for _ in 0..MAX_RELAX_SWEEPS {
                let mut swapped = false;
                for t in 0..self.tris.len() {
                    for k in 0..3 {
                        let tri = self.tris[t];
                        let (a, b) = (tri[k], tri[(k + 1) % 3]);
                        if a < b && self.relax(a, b) {
                            swapped = true;
                        }
                    }
                }
                if !swapped {
                    break;
                }
            }
        }
    }

    /// Fairs the new vertices (local index >= n_boundary) with the scale-dependent umbrella
    /// Laplacian or bi-Laplacian (see the module documentation).
    fn fair(&mut self, around: &Around, mesh_pos: &[Point3], fairing: Fairing) {
        let nb = self.n_boundary;
        let np = self.pos.len();
        // Extended vertex set: patch vertices, then outer-ring mesh vertices of the boundary.
        let mut ext_pos = self.pos.clone();
        let mut global_to_ext: HashMap<u32, u32> = HashMap::new();
        for (i, &g) in around.lp.iter().enumerate() {
            global_to_ext.insert(g, i as u32);
        }
        let mut adj: Vec<Vec<u32>> = vec![Vec::new(); np];
        for t in &self.tris {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                adj[a as usize].push(b);
                adj[b as usize].push(a);
            }
        }
        for (i, ring) in around.ring.iter().enumerate() {
            for &g in ring {
                let e = *global_to_ext.entry(g).or_insert_with(|| {
                    ext_pos.push(mesh_pos[g as usize]);
                    (ext_pos.len() - 1) as u32
                });
                adj[i].push(e);
            }
        }
        // Flat CSR rows (patch vertices only) with weights 1 / length.
        let mut start = Vec::with_capacity(np + 1);
        let mut cols: Vec<u32> = Vec::new();
        let mut wts: Vec<f64> = Vec::new();
        let mut wsum = vec![0.0; np];
        start.push(0);
        for (v, a) in adj.iter_mut().enumerate() {
            a.sort_unstable();
            a.dedup();
            for &j in a.iter() {
                let l = (ext_pos[j as usize] - ext_pos[v]).norm();
                let w = if l > 0.0 { 1.0 / l } else { 1.0 };
                cols.push(j);
                wts.push(w);
                wsum[v] += w;
            }
            start.push(cols.len());
        }
        drop(adj);
        let ne = ext_pos.len();
        let n_unknown = np - nb;
        // The membrane solution is a cheap, smooth starting point for the thin plate, whose operator
        // is far worse conditioned; both use the weights measured before fairing.
        let passes: &[bool] = if fairing == Fairing::Biharmonic { &[false, true] } else { &[false] };
        for &biharmonic in passes {
            // (K x)_v for patch vertex v, three coordinates at once.
            let lap = |x: &[Vector3], v: usize| -> Vector3 {
                let mut acc = x[v] * wsum[v];
                for k in start[v]..start[v + 1] {
                    acc -= x[cols[k] as usize] * wts[k];
                }
                acc
            };
            // y = (K x)_I or (K D⁻¹ K x)_I, x given on the extended set, with K = D − W the weighted graph
            // Laplacian of the union graph (patch rows and boundary rows; outer-ring rows are never
            // needed) and D its weight sums: D⁻¹K is the scale-dependent umbrella operator, and K D⁻¹ K
            // the symmetric (positive definite on the unknowns) form of its square.
            let apply = |x: &[Vector3], tmp: &mut [Vector3], y: &mut [Vector3]| {
                if biharmonic {
                    for v in 0..np {
                        tmp[v] = lap(x, v) / wsum[v].max(f64::MIN_POSITIVE);
                    }
                    for (k, yk) in y.iter_mut().enumerate() {
                        *yk = lap(tmp, nb + k);
                    }
                } else {
                    for (k, yk) in y.iter_mut().enumerate() {
                        *yk = lap(x, nb + k);
                    }
                }
            };
            // Jacobi preconditioner: the operator's diagonal.
            let diag: Vec<f64> = (nb..np)
                .map(|v| {
                    if biharmonic {
                        let mut d = wsum[v];
                        for k in start[v]..start[v + 1] {
                            let j = cols[k] as usize;
                            if j < np {
                                d += wts[k] * wts[k] / wsum[j].max(f64::MIN_POSITIVE);
                            }
                        }
                        d
                    } else {
                        wsum[v]
                    }
                })
                .collect();
            let mut tmp = vec![Vector3::zeros(); ne];
            // Right-hand side b = −(op x_fixed)_I, x_fixed = positions with the unknowns zeroed.
            let mut xf: Vec<Vector3> = ext_pos.iter().map(|p| p.coords).collect();
            xf[nb..np].iter_mut().for_each(|v| *v = Vector3::zeros());
            let mut b = vec![Vector3::zeros(); n_unknown];
            apply(&xf, &mut tmp, &mut b);
            b.iter_mut().for_each(|v| *v = -*v);
            let mut xv = vec![Vector3::zeros(); ne];
            let mut op = |y_in: &[Vector3], out: &mut [Vector3]| {
                xv[nb..np].copy_from_slice(y_in);
                apply(&xv, &mut tmp, out);
            };
            let x0: Vec<Vector3> = self.pos[nb..np].iter().map(|p| p.coords).collect();
            let sol = conjugate_gradient3(&mut op, &diag, &b, x0, tol::SOLVER_REL_TOL, 10 * n_unknown + 100);
            for (k, s) in sol.into_iter().enumerate() {
                self.pos[nb + k] = Point3::from(s);
            }
        }
    }
}

/// The vertex of `t` other than `a` and `b`.
#[inline]
fn third(t: [u32; 3], a: u32, b: u32) -> u32 {
    t.into_iter().find(|&v| v != a && v != b).unwrap_or(a)
}

/// Jacobi-preconditioned conjugate gradients for a symmetric positive definite operator applied to
/// three right-hand sides at once (one per coordinate, each with its own step lengths), from `x`,
/// until every `|r_c| <= rel_tol |b_c|` or `max_iter` iterations.
fn conjugate_gradient3(
    op: &mut dyn FnMut(&[Vector3], &mut [Vector3]),
    diag: &[f64],
    b: &[Vector3],
    mut x: Vec<Vector3>,
    rel_tol: f64,
    max_iter: usize,
) -> Vec<Vector3> {
    let n = b.len();
    let dot = |a: &[Vector3], b: &[Vector3]| -> Vector3 {
        a.iter().zip(b).fold(Vector3::zeros(), |acc, (u, v)| acc + u.component_mul(v))
    };
    let precond = |r: &[Vector3], z: &mut [Vector3]| {
        for i in 0..r.len() {
            z[i] = r[i] / diag[i].max(f64::MIN_POSITIVE);
        }
    };
    let mut ax = vec![Vector3::zeros(); n];
    op(&x, &mut ax);
    let mut r: Vec<Vector3> = b.iter().zip(&ax).map(|(b, a)| b - a).collect();
    let mut z = vec![Vector3::zeros(); n];
    precond(&r, &mut z);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let bnorm = dot(b, b).map(|v| v.sqrt().max(f64::MIN_POSITIVE));
    let mut ap = vec![Vector3::zeros(); n];
    for _ in 0..max_iter {
        let rn = dot(&r, &r).map(f64::sqrt);
        if (0..3).all(|c| rn[c] <= rel_tol * bnorm[c]) {
            break;
        }
        op(&p, &mut ap);
        let pap = dot(&p, &ap);
        // A coordinate that has converged (or broken down) keeps its solution: zero step.
        let alpha = Vector3::from_fn(|c, _| {
            if pap[c] > 0.0 && pap[c].is_finite() && rn[c] > rel_tol * bnorm[c] {
                rz[c] / pap[c]
            } else {
                0.0
            }
        });
        for i in 0..n {
            x[i] += p[i].component_mul(&alpha);
            r[i] -= ap[i].component_mul(&alpha);
        }
        precond(&r, &mut z);
        let rz_new = dot(&r, &z);
        let beta = Vector3::from_fn(|c, _| if rz[c] > 0.0 { rz_new[c] / rz[c] } else { 0.0 });
        rz = rz_new;
        for i in 0..n {
            p[i] = z[i] + p[i].component_mul(&beta);
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_hole_in_a_flat_grid_is_filled_flat_with_the_square_area() {
        // A 4x4 grid of unit squares in z = 0 with the middle 2x2 squares removed: a square hole of
        // side 2, area 4, diameter 2√2.
        let mut p = Vec::new();
        for j in 0..5 {
            for i in 0..5 {
                p.push(Point3::new(i as f64, j as f64, 0.0));
            }
        }
        let mut t = Vec::new();
        for j in 0..4u32 {
            for i in 0..4u32 {
                if (1..3).contains(&i) && (1..3).contains(&j) {
                    continue;
                }
                let v = j * 5 + i;
                t.push([v, v + 1, v + 6]);
                t.push([v, v + 6, v + 5]);
            }
        }
        let mut m = TriMesh::new(p, t).unwrap();
        let lp = [6, 7, 8, 13, 18, 17, 16, 11];
        let s = fill_hole(&mut m, &lp, &HoleFillOptions::default()).unwrap();
        assert_eq!(s.boundary_vertices, 8);
        assert!((s.diameter_mm - 8f64.sqrt()).abs() < 1e-12);
        assert!((s.patch_area_mm2 - 4.0).abs() < 1e-9, "{}", s.patch_area_mm2);
        assert!(m.positions().iter().all(|p| p.z.abs() < 1e-9));
        assert!((m.area() - 16.0).abs() < 1e-9);
    }
}
