//! Trimming a scan at a chosen height: the plaster paper, §3.3 and §5 (the study model is cut where
//! the base will join it). Exact triangle/plane cut followed by a connected-component filter.
//!
//! **Frame.** Heights are measured in the *crown-up frame*: the occlusal frame ([`crate::frame`])
//! for a lower arch, and for an upper arch the occlusal frame turned 180° about its y axis, so that in
//! both cases the crowns point to +z, the occlusal plane is `z = 0` and the base lies below. A trim
//! height of −12 mm cuts 12 mm below the occlusal plane, on the base side, whichever the jaw.
//!
//! **Cut.** Every triangle is classified by the signed heights of its corners above the plane.
//! Triangles wholly above are kept, wholly below dropped, straddling ones split at the exact points
//! where their edges cross the plane (one new vertex per crossed edge, shared by both triangles of
//! the edge, so the cut stays watertight); the kept part of a triangle with two corners above is a
//! quadrilateral, split along its shorter diagonal. So that no corner lies on or within
//! [`tol::MIN_OUTPUT_EDGE_MM`] of the plane (which would make zero-length or sliver edges), the
//! plane is moved by the smallest amount, at most `max_plane_shift_mm`, that clears every corner;
//! the report gives the height used.
//!
//! **Pieces.** Of the edge-connected pieces of the crown side, those with at least
//! `min_piece_fraction` of the largest piece's triangles are kept (the arch and whatever is joined
//! to it); smaller ones (loose fragments, tips of the base cut off from the rest) are dropped and
//! counted.

use crate::base_geom::crown_up;
use crate::{ArchFrame, DentalError};
use jawcad_core::{tol, Point3};
use jawcad_mesh::components::connected_components;
use jawcad_mesh::topology::EdgeTopology;
use jawcad_mesh::TriMesh;
use serde::Serialize;
use std::collections::HashMap;

/// Options of [`trim_scan`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrimOptions {
    /// Height of the trim plane in the crown-up frame (mm; negative: below the occlusal plane, toward
    /// the base). The crown side (`z` above it) is kept.
    pub height_mm: f64,
    /// Largest shift of the plane allowed to keep every vertex clear of it (mm).
    pub max_plane_shift_mm: f64,
    /// Pieces with fewer triangles than this fraction of the largest piece are dropped.
    pub min_piece_fraction: f64,
}

impl Default for TrimOptions {
    /// 12 mm below the occlusal plane, a 0.05 mm shift at most, pieces under 5 % dropped.
    fn default() -> Self {
        TrimOptions { height_mm: -12.0, max_plane_shift_mm: 0.05, min_piece_fraction: 0.05 }
    }
}

/// What [`trim_scan`] did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrimReport {
    /// The requested height (mm, crown-up frame).
    pub requested_height_mm: f64,
    /// The height of the plane actually used (mm, crown-up frame).
    pub plane_height_mm: f64,
    /// Triangles of the input.
    pub triangles_in: usize,
    /// Triangles of the input split by the plane.
    pub triangles_split: usize,
    /// Triangles of the result.
    pub triangles_out: usize,
    /// New vertices on the plane.
    pub cut_vertices: usize,
    /// Pieces kept.
    pub pieces_kept: usize,
    /// Pieces dropped (too small).
    pub pieces_dropped: usize,
    /// Triangles in the dropped pieces.
    pub triangles_dropped: usize,
}

/// The crown side of a trim, in the crown-up frame.
pub(crate) struct Trimmed {
    /// The kept surface (crown-up frame).
    pub mesh: TriMesh,
    /// Per vertex: whether it is a cut vertex on the plane.
    pub on_plane: Vec<bool>,
    /// The report.
    pub report: TrimReport,
}

/// Trims `scan` at `opts.height_mm` (crown-up frame of `frame`) and returns the crown side in the
/// scan's own frame, with the report.
///
/// Errors: an empty scan, bad options, no vertex above the plane, or no plane within the allowed
/// shift that clears every vertex.
pub fn trim_scan(
    scan: &TriMesh,
    frame: &ArchFrame,
    opts: &TrimOptions,
) -> Result<(TriMesh, TrimReport), DentalError> {
    let to_local = crown_up(frame);
    let mut local = scan.clone();
    local.transform(&to_local);
    let t = trim_local(&local, opts)?;
    let mut m = t.mesh;
    m.transform(&to_local.inverse());
    Ok((m, t.report))
}

/// [`trim_scan`] on a scan already in the crown-up frame.
pub(crate) fn trim_local(mesh: &TriMesh, opts: &TrimOptions) -> Result<Trimmed, DentalError> {
    if mesh.n_triangles() == 0 {
        return Err(DentalError::BadInput { what: "scan".into(), reason: "has no triangles".into() });
    }
    for (name, v, ok) in [
        ("TrimOptions::height_mm", opts.height_mm, opts.height_mm.is_finite()),
        ("TrimOptions::max_plane_shift_mm", opts.max_plane_shift_mm, opts.max_plane_shift_mm >= 0.0),
        (
            "TrimOptions::min_piece_fraction",
            opts.min_piece_fraction,
            (0.0..=1.0).contains(&opts.min_piece_fraction),
        ),
    ] {
        if !ok {
            return Err(DentalError::BadOption { name, value: v, reason: "out of range".into() });
        }
    }
    let pos = mesh.positions();
    let h = clear_height(pos, opts.height_mm, opts.max_plane_shift_mm, tol::MIN_OUTPUT_EDGE_MM).ok_or_else(
        || DentalError::Trim {
            height_mm: opts.height_mm,
            reason: format!(
                "every plane within {} mm passes within {} mm of a vertex",
                opts.max_plane_shift_mm,
                tol::MIN_OUTPUT_EDGE_MM
            ),
        },
    )?;
    let s: Vec<f64> = pos.iter().map(|p| p.z - h).collect();
    let mut new_pos: Vec<Point3> = Vec::new();
    let mut on_plane: Vec<bool> = Vec::new();
    let mut remap = vec![u32::MAX; pos.len()];
    let mut edge_vertex: HashMap<(u32, u32), u32> = HashMap::new();
    let mut tris: Vec<[u32; 3]> = Vec::new();
    let mut split = 0usize;
    let mut old = |v: u32, new_pos: &mut Vec<Point3>, on_plane: &mut Vec<bool>| -> u32 {
        if remap[v as usize] == u32::MAX {
            remap[v as usize] = new_pos.len() as u32;
            new_pos.push(pos[v as usize]);
            on_plane.push(false);
        }
        remap[v as usize]
    };
    let mut cut = |a: u32, b: u32, new_pos: &mut Vec<Point3>, on_plane: &mut Vec<bool>| -> u32 {
        let key = (a.min(b), a.max(b));
        *edge_vertex.entry(key).or_insert_with(|| {
            // Interpolate from the lower-index end so both triangles get the same point.
            let (p, q) = (key.0 as usize, key.1 as usize);
            let t = s[p] / (s[p] - s[q]);
            let mut x = pos[p] + (pos[q] - pos[p]) * t;
            x.z = h;
            new_pos.push(x);
            on_plane.push(true);
            (new_pos.len() - 1) as u32
        })
    };
    for tri in mesh.triangles() {
        let above = [s[tri[0] as usize] > 0.0, s[tri[1] as usize] > 0.0, s[tri[2] as usize] > 0.0];
        let n_above = above.iter().filter(|&&a| a).count();
        match n_above {
            3 => {
                let t = [
                    old(tri[0], &mut new_pos, &mut on_plane),
                    old(tri[1], &mut new_pos, &mut on_plane),
                    old(tri[2], &mut new_pos, &mut on_plane),
                ];
                tris.push(t);
            }
            0 => {}
            1 => {
                split += 1;
                let k = above.iter().position(|&a| a).unwrap_or(0);
                let (a, b, c) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
                let na = old(a, &mut new_pos, &mut on_plane);
                let ab = cut(a, b, &mut new_pos, &mut on_plane);
                let ca = cut(c, a, &mut new_pos, &mut on_plane);
                tris.push([na, ab, ca]);
            }
            _ => {
                split += 1;
                let k = above.iter().position(|&a| !a).unwrap_or(0);
                // c is below; a, b above in winding order (a, b, c).
                let (c, a, b) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
                let na = old(a, &mut new_pos, &mut on_plane);
                let nb = old(b, &mut new_pos, &mut on_plane);
                let bc = cut(b, c, &mut new_pos, &mut on_plane);
                let ca = cut(c, a, &mut new_pos, &mut on_plane);
                // Quad a, b, bc, ca: the shorter diagonal.
                let d1 = (new_pos[na as usize] - new_pos[bc as usize]).norm_squared();
                let d2 = (new_pos[nb as usize] - new_pos[ca as usize]).norm_squared();
                if d1 <= d2 {
                    tris.push([na, nb, bc]);
                    tris.push([na, bc, ca]);
                } else {
                    tris.push([na, nb, ca]);
                    tris.push([nb, bc, ca]);
                }
            }
        }
    }
    if tris.is_empty() {
        return Err(DentalError::Trim {
            height_mm: opts.height_mm,
            reason: "no part of the scan lies above the plane".into(),
        });
    }
    let cut_vertices = on_plane.iter().filter(|&&b| b).count();
    let cut_mesh = TriMesh::from_parts_trusted(new_pos, tris);
    // Pieces.
    let topo = EdgeTopology::new(&cut_mesh);
    let comps = connected_components(&cut_mesh, &topo);
    let largest = comps.triangle_counts.iter().copied().max().unwrap_or(0);
    let keep_comp: Vec<bool> =
        comps.triangle_counts.iter().map(|&c| c as f64 >= opts.min_piece_fraction * largest as f64).collect();
    let keep: Vec<bool> =
        comps.per_triangle.iter().map(|&c| (c as usize) < keep_comp.len() && keep_comp[c as usize]).collect();
    let triangles_dropped = keep.iter().filter(|&&k| !k).count();
    let (kept, on_plane) = compact(&cut_mesh, &keep, &on_plane);
    let report = TrimReport {
        requested_height_mm: opts.height_mm,
        plane_height_mm: h,
        triangles_in: mesh.n_triangles(),
        triangles_split: split,
        triangles_out: kept.n_triangles(),
        cut_vertices,
        pieces_kept: keep_comp.iter().filter(|&&k| k).count(),
        pieces_dropped: keep_comp.iter().filter(|&&k| !k).count(),
        triangles_dropped,
    };
    Ok(Trimmed { mesh: kept, on_plane, report })
}

/// The sub-mesh of the kept triangles with its unused vertices removed, and the vertex flags carried.
pub(crate) fn compact(mesh: &TriMesh, keep: &[bool], flags: &[bool]) -> (TriMesh, Vec<bool>) {
    let mut remap = vec![u32::MAX; mesh.n_vertices()];
    let mut pos = Vec::new();
    let mut fl = Vec::new();
    let mut tris = Vec::new();
    for (t, tri) in mesh.triangles().iter().enumerate() {
        if !keep[t] {
            continue;
        }
        let mut nt = [0u32; 3];
        for k in 0..3 {
            let v = tri[k] as usize;
            if remap[v] == u32::MAX {
                remap[v] = pos.len() as u32;
                pos.push(mesh.positions()[v]);
                fl.push(flags[v]);
            }
            nt[k] = remap[v];
        }
        tris.push(nt);
    }
    (TriMesh::from_parts_trusted(pos, tris), fl)
}

/// The height closest to `h`, within `max_shift`, at least `gap` from every vertex's z.
fn clear_height(pos: &[Point3], h: f64, max_shift: f64, gap: f64) -> Option<f64> {
    let reach = max_shift + gap;
    let mut zs: Vec<f64> = pos.iter().map(|p| p.z).filter(|z| (z - h).abs() < reach).collect();
    zs.sort_by(f64::total_cmp);
    // Merged forbidden intervals (z − gap, z + gap).
    let mut iv: Vec<(f64, f64)> = Vec::new();
    for z in zs {
        match iv.last_mut() {
            Some(last) if z - gap <= last.1 => last.1 = last.1.max(z + gap),
            _ => iv.push((z - gap, z + gap)),
        }
    }
    let blocked = |x: f64| iv.iter().any(|&(a, b)| x > a && x < b);
    if !blocked(h) {
        return Some(h);
    }
    let mut best: Option<f64> = None;
    for &(a, b) in &iv {
        for x in [a, b] {
            if (x - h).abs() <= max_shift
                && !blocked(x)
                && best.is_none_or(|bx| (x - h).abs() < (bx - h).abs())
            {
                best = Some(x);
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use jawcad_mesh::primitives::icosphere;

    #[test]
    fn sphere_cut_keeps_cap_area() {
        // Unit-radius-10 sphere cut at z = 5: the cap above has area 2πRh = 2π·10·5.
        let s = icosphere(Point3::origin(), 10.0, 5);
        let t = trim_local(&s, &TrimOptions { height_mm: 5.0, ..TrimOptions::default() }).unwrap();
        let area = t.mesh.area();
        let exact = 2.0 * std::f64::consts::PI * 10.0 * 5.0;
        assert!((area - exact).abs() / exact < 2e-3, "{area} vs {exact}");
        let topo = EdgeTopology::new(&t.mesh);
        let loops = topo.boundary_loops(&t.mesh);
        assert_eq!(loops.loops.len(), 1);
        assert!(loops.loops[0].iter().all(|&v| t.on_plane[v as usize]));
        let h = t.report.plane_height_mm;
        assert!((h - 5.0).abs() <= 0.05, "{h}");
        assert!(s.positions().iter().all(|p| (p.z - h).abs() >= tol::MIN_OUTPUT_EDGE_MM * 0.999));
    }
}
