//! Taubin λ|μ smoothing with a per-vertex displacement cap.
//!
//! Method: G. Taubin, "A signal processing approach to fair surface design", SIGGRAPH 1995. Each
//! iteration applies a shrinking Laplacian step `p += λ·L(p)` followed by an un-shrinking step
//! `p += μ·L(p)` with `μ < -λ < 0`, where `L(p) = mean(neighbours) - p` (the umbrella operator with
//! uniform weights). This is a low-pass filter that, unlike plain Laplacian smoothing, does not
//! shrink the surface.
//!
//! The displacement cap (`max_displacement_mm`, the 0.2 mm of CT segmentation practice) is enforced
//! after every half-step: a vertex that moved farther than the cap from its *original* position is
//! pulled back onto the sphere of that radius, so no vertex ever ends farther than the cap from
//! where it started.
//!
//! Frame: positions are used in whatever frame the mesh is in; smoothing commutes with rigid motions.
//! Updates are Jacobi-style (every vertex reads the previous positions), so the result does not
//! depend on the number of threads.

use crate::{MeshError, TriMesh};
use jawcad_core::Point3;
use rayon::prelude::*;

/// Cosine of the boundary turning angle (30°) above which a boundary vertex is a corner that
/// [`BoundaryPolicy::Preserve`] smoothing keeps fixed. A feature angle, not a tolerance.
const BOUNDARY_CORNER_COS: f64 = 0.866_025_403_784_438_6;

/// What happens to vertices on the mesh boundary (edges used by a single triangle).
/// Shared by smoothing, decimation and remeshing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum BoundaryPolicy {
    /// Boundary vertices never move and boundary edges are never changed.
    #[default]
    Locked,
    /// The boundary may change, but is kept close to the original boundary curve: smoothing moves
    /// boundary vertices along the boundary only (corners where it turns by more than 30° stay
    /// fixed), decimation adds boundary-constraint quadrics,
    /// remeshing splits/collapses boundary edges and keeps boundary vertices on the boundary curve.
    Preserve,
}

/// Options of [`taubin_smooth`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TaubinOptions {
    /// Number of λ|μ step pairs.
    pub iterations: usize,
    /// Shrinking factor λ, in (0, 1]. Taubin's usual value is 0.5.
    pub lambda: f64,
    /// Un-shrinking factor μ, negative with `μ < -λ` (usually `-0.53` for `λ = 0.5`).
    pub mu: f64,
    /// No vertex ends farther than this (mm) from its original position; `None`: no cap.
    pub max_displacement_mm: Option<f64>,
    /// Boundary vertices: fixed (default) or smoothed along the boundary curve.
    pub boundary: BoundaryPolicy,
}

impl Default for TaubinOptions {
    /// Taubin's values (λ = 0.5, μ = -0.53), 10 iterations, no cap, boundary fixed.
    fn default() -> Self {
        TaubinOptions {
            iterations: 10,
            lambda: 0.5,
            mu: -0.53,
            max_displacement_mm: None,
            boundary: BoundaryPolicy::Locked,
        }
    }
}

/// What [`taubin_smooth_in_place`] did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TaubinReport {
    /// λ|μ step pairs applied.
    pub iterations: usize,
    /// Vertices that never moved (boundary under [`BoundaryPolicy::Locked`], non-manifold, isolated).
    pub fixed_vertices: usize,
    /// Vertices whose displacement was clamped by the cap at the end.
    pub capped_vertices: usize,
    /// Largest final displacement of any vertex from its original position (mm).
    pub max_displacement_mm: f64,
}

/// Taubin-smooths a copy of `mesh` (see the module docs). Connectivity is unchanged.
pub fn taubin_smooth(mesh: &TriMesh, opts: &TaubinOptions) -> Result<TriMesh, MeshError> {
    let mut out = mesh.clone();
    taubin_smooth_in_place(&mut out, opts)?;
    Ok(out)
}

/// Taubin-smooths `mesh` in place; returns what was done.
pub fn taubin_smooth_in_place(mesh: &mut TriMesh, opts: &TaubinOptions) -> Result<TaubinReport, MeshError> {
    if !(opts.lambda > 0.0 && opts.lambda <= 1.0) {
        return Err(MeshError::Unsupported(format!(
            "taubin smoothing: lambda must be in (0, 1], got {}",
            opts.lambda
        )));
    }
    if !(opts.mu.is_finite() && opts.mu < -opts.lambda && opts.mu >= -1.0) {
        return Err(MeshError::Unsupported(format!(
            "taubin smoothing: mu must satisfy -1 <= mu < -lambda = {}, got {}",
            -opts.lambda, opts.mu
        )));
    }
    if let Some(c) = opts.max_displacement_mm {
        if !(c.is_finite() && c >= 0.0) {
            return Err(MeshError::Unsupported(format!(
                "taubin smoothing: max_displacement_mm must be finite and >= 0, got {c}"
            )));
        }
    }
    let nb = VertexNeighbors::build(mesh);
    let n = mesh.n_vertices();
    // Which neighbours drive each vertex: all of them (interior), only boundary-edge neighbours
    // (boundary under Preserve), or none (fixed).
    let mut drive_off = vec![0u32; n + 1];
    let mut drive: Vec<u32> = Vec::with_capacity(nb.neighbors.len());
    let mut fixed = 0usize;
    for v in 0..n {
        let (ns, ms) = nb.of(v);
        let nonmanifold = ms.iter().any(|&m| m > 2);
        let boundary = ms.contains(&1);
        if ns.is_empty() || nonmanifold || (boundary && opts.boundary == BoundaryPolicy::Locked) {
            fixed += 1;
        } else if boundary {
            let bn: Vec<u32> = ns.iter().zip(ms).filter(|(_, &m)| m == 1).map(|(&u, _)| u).collect();
            let turn_ok = bn.len() == 2 && {
                let p = mesh.positions()[v];
                let a = p - mesh.positions()[bn[0] as usize];
                let b = mesh.positions()[bn[1] as usize] - p;
                a.dot(&b) > BOUNDARY_CORNER_COS * a.norm() * b.norm()
            };
            if turn_ok {
                drive.extend_from_slice(&bn);
            } else {
                // A corner of the boundary, or a vertex where several boundary loops meet: keep it.
                fixed += 1;
            }
        } else {
            drive.extend_from_slice(ns);
        }
        drive_off[v + 1] = drive.len() as u32;
    }
    let orig: Vec<Point3> = mesh.positions().to_vec();
    let mut cur = orig.clone();
    let mut next = orig.clone();
    let cap = opts.max_displacement_mm;
    for _ in 0..opts.iterations {
        for f in [opts.lambda, opts.mu] {
            next.par_iter_mut().enumerate().with_min_len(1024).for_each(|(v, out)| {
                let ds = &drive[drive_off[v] as usize..drive_off[v + 1] as usize];
                let p = cur[v];
                if ds.is_empty() {
                    *out = p;
                    return;
                }
                let mut s = nalgebra::Vector3::zeros();
                for &u in ds {
                    s += cur[u as usize].coords;
                }
                let lap = s / ds.len() as f64 - p.coords;
                let mut q = p + lap * f;
                if let Some(c) = cap {
                    let d = q - orig[v];
                    let l = d.norm();
                    if l > c {
                        q = orig[v] + d * (c / l);
                    }
                }
                *out = q;
            });
            std::mem::swap(&mut cur, &mut next);
        }
    }
    let mut capped = 0usize;
    let mut max_d = 0.0f64;
    for (v, p) in cur.iter().enumerate() {
        let d = (p - orig[v]).norm();
        if let Some(c) = cap {
            // Within one ulp-scale margin of the cap counts as clamped.
            if c > 0.0 && d >= c * (1.0 - 1e-12) {
                capped += 1;
            }
        }
        max_d = max_d.max(d);
    }
    mesh.positions_mut().copy_from_slice(&cur);
    Ok(TaubinReport {
        iterations: opts.iterations,
        fixed_vertices: fixed,
        capped_vertices: capped,
        max_displacement_mm: max_d,
    })
}

/// Derived per-vertex neighbour lists (compressed rows), with for each neighbour the number of
/// triangles using the edge: 1 on the boundary, 2 for a manifold interior edge, more when
/// non-manifold. Shared by the surface operations of this crate.
pub(crate) struct VertexNeighbors {
    /// Row offsets, `n_vertices + 1` entries.
    pub offsets: Vec<u32>,
    /// Neighbour vertex ids, sorted within each row.
    pub neighbors: Vec<u32>,
    /// Triangles using each edge, parallel to `neighbors`.
    pub mult: Vec<u32>,
}

impl VertexNeighbors {
    /// Builds the lists from the triangles of `mesh` (triangles with repeated corners are skipped).
    pub fn build(mesh: &TriMesh) -> Self {
        let n = mesh.n_vertices();
        let tris = mesh.triangles();
        let mut count = vec![0u32; n + 1];
        for t in tris {
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                continue;
            }
            for &v in t {
                count[v as usize + 1] += 2;
            }
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let mut raw = vec![0u32; count[n] as usize];
        let mut fill = count.clone();
        for t in tris {
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                continue;
            }
            for k in 0..3 {
                let v = t[k] as usize;
                let f = fill[v] as usize;
                raw[f] = t[(k + 1) % 3];
                raw[f + 1] = t[(k + 2) % 3];
                fill[v] += 2;
            }
        }
        // Sort each row in parallel, then run-length encode.
        let mut rows: Vec<&mut [u32]> = Vec::with_capacity(n);
        let mut rest = raw.as_mut_slice();
        for v in 0..n {
            let (a, b) = rest.split_at_mut((count[v + 1] - count[v]) as usize);
            rows.push(a);
            rest = b;
        }
        rows.par_iter_mut().with_min_len(4096).for_each(|r| r.sort_unstable());
        let mut offsets = Vec::with_capacity(n + 1);
        offsets.push(0u32);
        let mut neighbors = Vec::with_capacity(raw.len() / 2);
        let mut mult = Vec::with_capacity(raw.len() / 2);
        for v in 0..n {
            let r = &raw[count[v] as usize..count[v + 1] as usize];
            let mut i = 0;
            while i < r.len() {
                let mut j = i + 1;
                while j < r.len() && r[j] == r[i] {
                    j += 1;
                }
                neighbors.push(r[i]);
                mult.push((j - i) as u32);
                i = j;
            }
            offsets.push(neighbors.len() as u32);
        }
        VertexNeighbors { offsets, neighbors, mult }
    }

    /// Neighbours of `v` and the triangle count of each edge.
    #[inline]
    pub fn of(&self, v: usize) -> (&[u32], &[u32]) {
        let a = self.offsets[v] as usize;
        let b = self.offsets[v + 1] as usize;
        (&self.neighbors[a..b], &self.mult[a..b])
    }
}
