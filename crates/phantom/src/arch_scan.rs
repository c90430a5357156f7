//! A scan-like open surface of a phantom arch: what an optical scanner looking at the crowns sees.
//!
//! Method. The phantom arches are unions of separate closed shells (crowns sunk into a gingiva bar);
//! a real scan is one open surface of their outer envelope, open at the bottom. This generator casts
//! one ray per node of a regular grid in the occlusal plane toward the arch from its crown side (from
//! +z down for the lower arch, from −z up for the upper), keeps each node's first hit — a height field
//! `z(x, y)` of the envelope — and triangulates every grid cell whose four corners hit, along the
//! shorter diagonal. Cells are then removed where two cells touch at a corner only (so every vertex
//! is manifold), and only the largest connected piece is kept. The result is one open, edge- and
//! vertex-manifold surface, outward (normals toward the crown side), whose outer boundary loop is the
//! scan's open bottom; interproximal gaps narrower than the pitch are bridged, as a scanner bridges
//! them. Steep walls (crown sides, the gingiva's flanks) are sampled only as finely as the pitch
//! allows, as in a single-view scan.
//!
//! **Frame**: the occlusion frame of [`crate::arches`] (x = patient left, y = posterior,
//! z = superior, mm). The input arch must be in that frame: the lower arch as returned, the upper
//! after `truth.true_upper_to_occlusion`.

use crate::arches::Jaw;
use crate::error::{within, PhantomError};
use jawcad_core::{Point3, Vector3};
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::TriMesh;

/// Options of the scan-like surface.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct ScanOptions {
    /// Grid pitch in the occlusal plane (mm). Default 0.3; accepted 0.05–5.
    pub pitch_mm: f64,
}

impl Default for ScanOptions {
    fn default() -> Self {
        ScanOptions { pitch_mm: 0.3 }
    }
}

/// The scan-like open surface of `arch` (in the occlusion frame) seen from the crown side of `jaw`
/// (see the module documentation).
pub fn scan_surface(arch: &TriMesh, jaw: Jaw, opts: &ScanOptions) -> Result<TriMesh, PhantomError> {
    let pitch = within("ScanOptions::pitch_mm", opts.pitch_mm, 0.05, 5.0, "must be between 0.05 and 5")?;
    let bvh = Bvh::build(arch);
    let Some(bb) = bvh.bounds() else {
        return Ok(TriMesh::from_parts_trusted(Vec::new(), Vec::new()));
    };
    let nx = ((bb.max.x - bb.min.x) / pitch).ceil() as usize + 1;
    let ny = ((bb.max.y - bb.min.y) / pitch).ceil() as usize + 1;
    let n_max = 4_000_000;
    if nx * ny > n_max {
        return Err(PhantomError::GridTooLarge {
            option: "ScanOptions::pitch_mm",
            dims: [nx, ny, 1],
            limit: n_max,
        });
    }
    // Rays start 1 mm beyond the box on the crown side.
    let sign = match jaw {
        Jaw::Lower => 1.0,
        Jaw::Upper => -1.0,
    };
    let z0 = if sign > 0.0 { bb.max.z + 1.0 } else { bb.min.z - 1.0 };
    let dir = Vector3::new(0.0, 0.0, -sign);
    let depth = bb.max.z - bb.min.z + 2.0;
    let x0 = 0.5 * (bb.min.x + bb.max.x) - 0.5 * pitch * (nx - 1) as f64;
    let y0 = 0.5 * (bb.min.y + bb.max.y) - 0.5 * pitch * (ny - 1) as f64;
    let hits: Vec<Option<Point3>> = {
        use rayon::prelude::*;
        (0..nx * ny)
            .into_par_iter()
            .map(|k| {
                let (i, j) = (k % nx, k / nx);
                let o = Point3::new(x0 + pitch * i as f64, y0 + pitch * j as f64, z0);
                bvh.ray_cast(&o, &dir, depth).map(|h| h.point)
            })
            .collect()
    };
    let node = |i: usize, j: usize| j * nx + i;
    // Cells whose four corners hit.
    let cx = nx - 1;
    let cy = ny - 1;
    let mut cell = vec![false; cx * cy];
    for j in 0..cy {
        for i in 0..cx {
            cell[j * cx + i] = [node(i, j), node(i + 1, j), node(i, j + 1), node(i + 1, j + 1)]
                .iter()
                .all(|&n| hits[n].is_some());
        }
    }
    // Remove corner-only contacts (a vertex shared by two diagonal cells and no edge neighbour)
    // until none is left: each pass drops the higher-index cell of every such pair.
    loop {
        let mut changed = false;
        for j in 0..cy.saturating_sub(1) {
            for i in 0..cx.saturating_sub(1) {
                let a = cell[j * cx + i];
                let b = cell[j * cx + i + 1];
                let c = cell[(j + 1) * cx + i];
                let d = cell[(j + 1) * cx + i + 1];
                if a && d && !b && !c {
                    cell[(j + 1) * cx + i + 1] = false;
                    changed = true;
                } else if b && c && !a && !d {
                    cell[(j + 1) * cx + i] = false;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    // Largest 4-connected piece of cells (edge-connected cells share a mesh edge).
    let mut comp = vec![u32::MAX; cx * cy];
    let mut best = (0usize, u32::MAX);
    let mut stack = Vec::new();
    let mut next = 0u32;
    for start in 0..cx * cy {
        if !cell[start] || comp[start] != u32::MAX {
            continue;
        }
        let id = next;
        next += 1;
        let mut size = 0usize;
        comp[start] = id;
        stack.push(start);
        while let Some(c) = stack.pop() {
            size += 1;
            let (i, j) = (c % cx, c / cx);
            let mut visit = |n: usize| {
                if cell[n] && comp[n] == u32::MAX {
                    comp[n] = id;
                    stack.push(n);
                }
            };
            if i > 0 {
                visit(c - 1);
            }
            if i + 1 < cx {
                visit(c + 1);
            }
            if j > 0 {
                visit(c - cx);
            }
            if j + 1 < cy {
                visit(c + cx);
            }
        }
        if size > best.0 {
            best = (size, id);
        }
    }
    // Vertices of the kept cells, numbered in grid order; triangles wound so the normals face the
    // crown side (+z for the lower arch, −z for the upper).
    let mut index = vec![u32::MAX; nx * ny];
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for j in 0..cy {
        for i in 0..cx {
            if comp[j * cx + i] != best.1 {
                continue;
            }
            for n in [node(i, j), node(i + 1, j), node(i, j + 1), node(i + 1, j + 1)] {
                if index[n] == u32::MAX {
                    index[n] = 0;
                }
            }
        }
    }
    for (n, ix) in index.iter_mut().enumerate() {
        if *ix == 0 {
            if let Some(p) = hits[n] {
                *ix = positions.len() as u32;
                positions.push(p);
            }
        }
    }
    for j in 0..cy {
        for i in 0..cx {
            if comp[j * cx + i] != best.1 {
                continue;
            }
            let (a, b, c, d) = (node(i, j), node(i + 1, j), node(i, j + 1), node(i + 1, j + 1));
            let (pa, pb, pc, pd) = (hits[a], hits[b], hits[c], hits[d]);
            let (Some(pa), Some(pb), Some(pc), Some(pd)) = (pa, pb, pc, pd) else {
                continue;
            };
            let (a, b, c, d) = (index[a], index[b], index[c], index[d]);
            // Counter-clockwise seen from +z: (a, b, d), (a, d, c) or (a, b, c), (b, d, c).
            let quad = if (pd - pa).norm_squared() <= (pc - pb).norm_squared() {
                [[a, b, d], [a, d, c]]
            } else {
                [[a, b, c], [b, d, c]]
            };
            for t in quad {
                triangles.push(if sign > 0.0 { t } else { [t[0], t[2], t[1]] });
            }
        }
    }
    Ok(TriMesh::from_parts_trusted(positions, triangles))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arches::{arches, ArchOptions};
    use jawcad_mesh::topology::EdgeTopology;

    #[test]
    fn lower_scan_is_one_open_manifold_surface_with_one_bottom_loop() {
        let pair = arches(&ArchOptions { crown_subdivisions: 2, ..ArchOptions::default() }).unwrap();
        let scan = scan_surface(&pair.lower, Jaw::Lower, &ScanOptions { pitch_mm: 0.5 }).unwrap();
        let topo = EdgeTopology::new(&scan);
        assert!(topo.non_manifold_edges().is_empty());
        assert!(topo.inconsistent_edges().is_empty());
        assert!(topo.non_manifold_vertices(&scan).is_empty());
        let loops = topo.boundary_loops(&scan);
        // The horseshoe footprint is simply connected: the open bottom is the only boundary loop.
        assert_eq!(loops.loops.len(), 1, "loops: {:?}", loops.loops.iter().map(Vec::len).collect::<Vec<_>>());
        // Every vertex lies on the arch's surface (first hits of rays).
        let bvh = Bvh::build(&pair.lower);
        let worst = scan
            .positions()
            .iter()
            .map(|p| bvh.closest_point(p).map_or(f64::INFINITY, |h| h.distance()))
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "vertex off the arch by {worst} mm");
        // The plan-view footprint covers the gingiva bar: at least its 12 mm width times the arch
        // length of roughly 2 × 45 mm.
        let area: f64 = scan
            .triangles()
            .iter()
            .map(|t| {
                let p = scan.positions();
                let (a, b, c) = (p[t[0] as usize], p[t[1] as usize], p[t[2] as usize]);
                0.5 * ((b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y))
            })
            .sum();
        assert!(area > 12.0 * 90.0, "plan area {area} mm²");
    }

    #[test]
    fn upper_scan_faces_down_and_has_one_bottom_loop() {
        let pair = arches(&ArchOptions { crown_subdivisions: 2, ..ArchOptions::default() }).unwrap();
        let mut upper = pair.upper.clone();
        upper.transform(&pair.truth.true_upper_to_occlusion);
        let scan = scan_surface(&upper, Jaw::Upper, &ScanOptions { pitch_mm: 0.5 }).unwrap();
        let topo = EdgeTopology::new(&scan);
        assert!(topo.non_manifold_vertices(&scan).is_empty());
        assert_eq!(topo.boundary_loops(&scan).loops.len(), 1);
        // Normals face the crowns' side (−z): the signed plan area seen from +z is negative.
        let p = scan.positions();
        let area: f64 = scan
            .triangles()
            .iter()
            .map(|t| {
                let (a, b, c) = (p[t[0] as usize], p[t[1] as usize], p[t[2] as usize]);
                0.5 * ((b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y))
            })
            .sum();
        assert!(area < -12.0 * 90.0, "plan area {area} mm²");
    }
}
