//! Quality of a fitted patch network, measured independently of the fit.
//!
//! - **Deviation from the mesh**, both ways: every mesh vertex to the network (the closest point
//!   of a fine tessellation of the patches, refined by Newton on its patch), and a grid of points
//!   on every patch to their closest point on the mesh (BVH).
//!   Max and RMSE of each, and of both together.
//! - **G1**: the angle between the normals of the two patches on each side of every layout edge,
//!   at points between the fit's G1 samples, and between all patches at every layout vertex.
//! - **Gaps**: the distance between the two patches' points at the same edge parameter.
//!
//! Distances in mm, angles in degrees.

use crate::fit::{project, PatchNetwork};
use crate::network::{side_uv, QuadLayout};
use jawcad_core::Point3;
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::TriMesh;
use rayon::prelude::*;

/// Max and RMS of a set of distances (mm).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Deviation {
    /// Largest distance (mm).
    pub max_mm: f64,
    /// Root mean square (mm).
    pub rmse_mm: f64,
    /// Number of points measured.
    pub points: usize,
}

fn deviation(d: &[f64]) -> Deviation {
    let max = d.iter().fold(0.0f64, |m, &x| m.max(x));
    let ss: f64 = d.iter().map(|x| x * x).sum();
    Deviation { max_mm: max, rmse_mm: (ss / d.len().max(1) as f64).sqrt(), points: d.len() }
}

/// Options of the quality measurement.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct QualityOptions {
    /// Samples per patch side of the patch-to-mesh grid.
    pub patch_grid: usize,
    /// Samples per layout edge for G1 and gaps.
    pub edge_samples: usize,
}

impl Default for QualityOptions {
    fn default() -> Self {
        Self { patch_grid: 9, edge_samples: 23 }
    }
}

/// The measured quality.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct QualityReport {
    /// Patches.
    pub patches: usize,
    /// Mesh vertices to the network.
    pub mesh_to_surface: Deviation,
    /// Patch sample grids to the mesh.
    pub surface_to_mesh: Deviation,
    /// Both directions together: the figure to compare with the paper (max 0.18, RMSE 0.08 mm).
    pub deviation: Deviation,
    /// Largest normal angle across an edge or at a vertex (degrees).
    pub g1_max_deg: f64,
    /// Mean normal angle across edges (degrees).
    pub g1_mean_deg: f64,
    /// The 99th percentile of the normal angles (degrees).
    pub g1_p99_deg: f64,
    /// Largest gap between neighbouring patches (mm).
    pub gap_max_mm: f64,
    /// The edge of the largest angle.
    pub g1_worst_edge: usize,
}

/// Measures `net` against the mesh of `layout`.
pub fn measure(layout: &QuadLayout, net: &PatchNetwork, opts: &QualityOptions) -> QualityReport {
    let patches = &net.patches;
    // Mesh vertices → network: the closest point of a fine tessellation of the patches (BVH),
    // refined by Newton on its patch. The tessellation's point is a point of the surface's chord
    // set, and Newton only lowers the distance, so each figure is a true distance to the network
    // up to the tessellation's chord error where Newton cannot move (at a patch side).
    let pos = layout.mesh.positions();
    let g = opts.patch_grid.max(2) * 2;
    let mut tpos: Vec<Point3> = Vec::with_capacity(patches.len() * (g + 1) * (g + 1));
    let mut tuv: Vec<(usize, [f64; 2])> = Vec::with_capacity(tpos.capacity());
    let mut ttri: Vec<[u32; 3]> = Vec::with_capacity(patches.len() * g * g * 2);
    for (q, s) in patches.iter().enumerate() {
        let base = tpos.len() as u32;
        for i in 0..=g {
            for j in 0..=g {
                let uv = [i as f64 / g as f64, j as f64 / g as f64];
                tpos.push(s.point(uv[0], uv[1]));
                tuv.push((q, uv));
            }
        }
        let id = |i: usize, j: usize| base + (i * (g + 1) + j) as u32;
        for i in 0..g {
            for j in 0..g {
                ttri.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                ttri.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
    }
    let tess = TriMesh::from_parts_trusted(tpos, ttri);
    let tbvh = Bvh::build(&tess);
    let m2s: Vec<f64> = pos
        .par_iter()
        .map(|x| {
            let Some(hit) = tbvh.closest_point(x) else { return f64::INFINITY };
            let t = tess.triangles()[hit.triangle as usize];
            let q = tuv[t[0] as usize].0;
            let mut uv = [0.0; 2];
            for k in 0..3 {
                let w = hit.barycentric[k];
                uv[0] += w * tuv[t[k] as usize].1[0];
                uv[1] += w * tuv[t[k] as usize].1[1];
            }
            let s = &patches[q];
            let d0 = (s.point(uv[0], uv[1]) - x).norm();
            let uv1 = project(s, x, uv, 8);
            d0.min((s.point(uv1[0], uv1[1]) - x).norm())
        })
        .collect();

    // Patch grids → mesh.
    let bvh = Bvh::build(&layout.mesh);
    let g = opts.patch_grid.max(2);
    let pts: Vec<Point3> = patches
        .iter()
        .flat_map(|s| {
            (0..g).flat_map(move |i| {
                (0..g).map(move |j| s.point(i as f64 / (g - 1) as f64, j as f64 / (g - 1) as f64))
            })
        })
        .collect();
    let hits = bvh.closest_points(&pts);
    let s2m: Vec<f64> = hits.iter().map(|h| h.map_or(f64::INFINITY, |h| h.distance())).collect();

    // G1 and gaps along edges.
    let mut holders: Vec<Vec<(usize, usize, bool)>> = vec![Vec::new(); layout.edges.len()];
    for (q, quad) in layout.quads.iter().enumerate() {
        for (k, &(e, rev)) in quad.sides.iter().enumerate() {
            holders[e as usize].push((q, k, rev));
        }
    }
    let m = opts.edge_samples.max(2);
    let per_edge: Vec<(Vec<f64>, f64)> = holders
        .par_iter()
        .map(|hold| {
            let mut angles = Vec::with_capacity(m);
            let mut gap = 0.0f64;
            for s in 0..=m {
                let t = s as f64 / m as f64;
                let mut pts = Vec::with_capacity(hold.len());
                let mut nrm = Vec::with_capacity(hold.len());
                for &(q, k, rev) in hold {
                    let uv = side_uv(k, rev, t);
                    pts.push(patches[q].point(uv[0], uv[1]));
                    nrm.push(patches[q].normal(uv[0], uv[1]));
                }
                for a in 0..pts.len() {
                    for b in a + 1..pts.len() {
                        gap = gap.max((pts[a] - pts[b]).norm());
                        if let (Some(na), Some(nb)) = (nrm[a], nrm[b]) {
                            angles.push(na.dot(&nb).clamp(-1.0, 1.0).acos().to_degrees());
                        } else {
                            angles.push(90.0);
                        }
                    }
                }
            }
            (angles, gap)
        })
        .collect();
    let mut all_angles: Vec<f64> = Vec::new();
    let mut worst = (0.0f64, 0usize);
    let mut gap_max = 0.0f64;
    for (e, (a, gmax)) in per_edge.iter().enumerate() {
        for &x in a {
            if x > worst.0 {
                worst = (x, e);
            }
        }
        all_angles.extend_from_slice(a);
        gap_max = gap_max.max(*gmax);
    }
    let mean = all_angles.iter().sum::<f64>() / all_angles.len().max(1) as f64;
    let mut sorted = all_angles.clone();
    sorted.sort_by(f64::total_cmp);
    let p99 = sorted.get(((sorted.len() as f64) * 0.99) as usize).copied().unwrap_or(0.0);
    let mut both = m2s.clone();
    both.extend_from_slice(&s2m);
    QualityReport {
        patches: patches.len(),
        mesh_to_surface: deviation(&m2s),
        surface_to_mesh: deviation(&s2m),
        deviation: deviation(&both),
        g1_max_deg: worst.0,
        g1_mean_deg: mean,
        g1_p99_deg: p99,
        gap_max_mm: gap_max,
        g1_worst_edge: worst.1,
    }
}
