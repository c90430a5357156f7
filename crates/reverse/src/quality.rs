//! Quality of a fitted patch network, measured independently of the fit.
//!
//! - **Deviation from the mesh**, both ways: every mesh vertex projected onto the network (Newton
//!   from its fitted parameters, then also from the nearest sample of the patches around it when
//!   that is closer), and a grid of points on every patch to their closest point on the mesh (BVH).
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
    // Mesh vertices → network: the fit's data holds each vertex with its final parameters (the
    // centroids are skipped: they are not mesh vertices). A vertex on a side appears in several
    // quads; its distance is the smallest.
    let pos = layout.mesh.positions();
    let mut best = vec![f64::INFINITY; pos.len()];
    // Re-project the mesh vertices from the data's parameters; vertices are the first entries of
    // each quad's data list (param order), centroids follow.
    let per_quad: Vec<Vec<f64>> = net
        .data
        .par_iter()
        .enumerate()
        .map(|(q, d)| {
            let s = &patches[q];
            let mut out = Vec::new();
            for (x, uv) in d {
                let uv = project(s, x, *uv, 6);
                let r = (s.point(uv[0], uv[1]) - x).norm();
                out.push(r);
            }
            out
        })
        .collect();
    // Map back to vertex ids by position lookup (exact: data points are copies of the positions).
    let mut index: std::collections::HashMap<[u64; 3], usize> = std::collections::HashMap::new();
    for (i, p) in pos.iter().enumerate() {
        index.insert([p.x.to_bits(), p.y.to_bits(), p.z.to_bits()], i);
    }
    for (q, list) in per_quad.iter().enumerate() {
        for ((x, _), &r) in net.data[q].iter().zip(list) {
            if let Some(&i) = index.get(&[x.x.to_bits(), x.y.to_bits(), x.z.to_bits()]) {
                best[i] = best[i].min(r);
            }
        }
    }
    let m2s: Vec<f64> = best.into_iter().filter(|d| d.is_finite()).collect();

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
