//! `jawcad mesh repair`: turn a messy triangle soup (scans, segmentations, STL exports) into a clean
//! surface, reporting every change.
//!
//! Steps, in order:
//! 1. **Weld** vertices: exactly equal coordinates (default; `-0.0 == 0.0`), or within a tolerance in
//!    mm by greedy clustering on a uniform grid (each cluster is the set of not-yet-assigned vertices
//!    within the tolerance of the lowest-index vertex, so no chain of merges drifts further than that).
//! 2. **Drop** triangles with a repeated vertex index, and **duplicates** (same vertex set as an
//!    earlier triangle, whatever the orientation; the first is kept).
//! 3. **Degenerate** (zero-area, collinear) triangles: the longest edge is flipped away when the
//!    triangle across it allows (the "cap" removal of Botsch & Kobbelt 2001, "A robust procedure
//!    to eliminate degenerate faces from triangle meshes", VMV 2001; the shape is unchanged);
//!    those that cannot be flipped are dropped.
//! 4. **Orient** consistently: breadth-first propagation across manifold edges per component, the
//!    orientation of the larger area winning (so a mostly correct scan keeps its orientation).
//! 5. **Remove small components** (below a triangle count or an area). The largest component is
//!    always kept.
//! 6. **Fill holes** whose diameter (largest distance between two boundary vertices) is at most the
//!    limit, by [`crate::holefill`] (Liepa 2003); larger openings stay open.
//! 7. **Outward**: each closed component with negative signed volume is flipped (divergence theorem).
//!    Nested shells (a cavity inside a solid) are not recognised: an inner shell facing inward is
//!    flipped outward too.
//!
//! Unused vertices are removed at the end. Vertex colours, quality and face labels follow their
//! vertices and triangles. Coordinates are not changed except by welding (a cluster takes the
//! position of its lowest-index vertex) and by new hole-patch vertices.

use std::collections::HashMap;
use std::fmt;

use serde::Serialize;

use crate::check::{duplicate_triangle_flags, is_degenerate_triangle};
use crate::components::connected_components;
use crate::holefill::{apply_patches, build_patch, loop_diameter, HoleFillOptions};
use crate::topology::{EdgeTopology, NONE};
use crate::{MeshError, TriMesh};
use jawcad_core::{tol, Point3};

/// How vertices are welded.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[non_exhaustive]
pub enum WeldMode {
    /// Do not weld.
    None,
    /// Merge vertices with exactly equal coordinates.
    Exact,
    /// Merge vertices within this distance (mm) of a cluster's first vertex; at least
    /// [`tol::LENGTH_EPS_MM`].
    Tolerance(f64),
}

/// How triangles are oriented.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[non_exhaustive]
pub enum OrientMode {
    /// Leave the orientation as it is.
    Keep,
    /// Make each component consistent (the larger-area orientation wins).
    Consistent,
    /// Consistent, then each closed component outward (positive signed volume).
    Outward,
}

/// Options of [`repair`].
#[derive(Clone, Debug, PartialEq)]
pub struct RepairOptions {
    /// Vertex welding.
    pub weld: WeldMode,
    /// Components with fewer triangles are removed (0: keep all).
    pub min_component_triangles: usize,
    /// Components with a smaller area (mm²) are removed (0: keep all).
    pub min_component_area_mm2: f64,
    /// Holes up to this diameter (mm) are filled; 0 fills none.
    pub max_hole_diameter_mm: f64,
    /// Orientation.
    pub orient: OrientMode,
    /// How holes are filled.
    pub hole_fill: HoleFillOptions,
}

impl Default for RepairOptions {
    /// Exact weld, outward orientation, no component removal, no hole filling.
    fn default() -> Self {
        RepairOptions {
            weld: WeldMode::Exact,
            min_component_triangles: 0,
            min_component_area_mm2: 0.0,
            max_hole_diameter_mm: 0.0,
            orient: OrientMode::Outward,
            hole_fill: HoleFillOptions::default(),
        }
    }
}

/// A hole that was filled.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FilledHole {
    /// Largest distance between two boundary vertices (mm).
    pub diameter_mm: f64,
    /// Boundary vertices.
    pub boundary_vertices: usize,
    /// Triangles in the patch.
    pub patch_triangles: usize,
    /// New vertices in the patch.
    pub new_vertices: usize,
    /// Patch area (mm²).
    pub patch_area_mm2: f64,
}

/// A hole that was left open, and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OpenHole {
    /// Largest distance between two boundary vertices (mm).
    pub diameter_mm: f64,
    /// Boundary vertices.
    pub boundary_vertices: usize,
    /// Why it was not filled.
    pub reason: String,
}

/// What [`repair`] changed.
#[derive(Clone, Debug, PartialEq, Default, Serialize)]
pub struct RepairReport {
    /// Vertices in the input.
    pub input_vertices: usize,
    /// Triangles in the input.
    pub input_triangles: usize,
    /// Vertices in the output.
    pub output_vertices: usize,
    /// Triangles in the output.
    pub output_triangles: usize,
    /// Vertices no triangle of the input used.
    pub unreferenced_vertices_removed: usize,
    /// Vertices merged into another by welding.
    pub vertices_welded: usize,
    /// Triangles with a repeated vertex index (after welding) removed.
    pub index_degenerate_removed: usize,
    /// Duplicate triangles removed.
    pub duplicates_removed: usize,
    /// Zero-area triangles removed by flipping their longest edge (each flip removes one).
    pub degenerate_flipped: usize,
    /// Zero-area triangles that could not be flipped and were removed.
    pub degenerate_removed: usize,
    /// Triangles reversed to make orientation consistent.
    pub triangles_reoriented: usize,
    /// Edges still inconsistently oriented (non-orientable or non-manifold pieces).
    pub inconsistent_edges_left: usize,
    /// Closed components turned outward.
    pub components_turned_outward: usize,
    /// Small components removed.
    pub components_removed: usize,
    /// Triangles in the removed components.
    pub component_triangles_removed: usize,
    /// Holes filled.
    pub holes_filled: Vec<FilledHole>,
    /// Holes left open.
    pub holes_left_open: Vec<OpenHole>,
}

impl fmt::Display for RepairReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let w = 34;
        writeln!(f, "{:<w$}{} vertices, {} triangles", "input", self.input_vertices, self.input_triangles)?;
        writeln!(f, "{:<w$}{}", "unreferenced vertices removed", self.unreferenced_vertices_removed)?;
        writeln!(f, "{:<w$}{}", "vertices welded", self.vertices_welded)?;
        writeln!(f, "{:<w$}{}", "repeated-index triangles removed", self.index_degenerate_removed)?;
        writeln!(f, "{:<w$}{}", "duplicate triangles removed", self.duplicates_removed)?;
        writeln!(f, "{:<w$}{}", "degenerate triangles flipped away", self.degenerate_flipped)?;
        writeln!(f, "{:<w$}{}", "degenerate triangles removed", self.degenerate_removed)?;
        writeln!(f, "{:<w$}{}", "triangles reoriented", self.triangles_reoriented)?;
        writeln!(f, "{:<w$}{}", "inconsistent edges left", self.inconsistent_edges_left)?;
        writeln!(f, "{:<w$}{}", "components turned outward", self.components_turned_outward)?;
        writeln!(
            f,
            "{:<w$}{} ({} triangles)",
            "small components removed", self.components_removed, self.component_triangles_removed
        )?;
        writeln!(f, "{:<w$}{}", "holes filled", self.holes_filled.len())?;
        for h in &self.holes_filled {
            writeln!(
                f,
                "  diameter {:>10.3} mm  {:>6} boundary vertices  {:>6} patch triangles  {:>6} new vertices",
                h.diameter_mm, h.boundary_vertices, h.patch_triangles, h.new_vertices
            )?;
        }
        writeln!(f, "{:<w$}{}", "holes left open", self.holes_left_open.len())?;
        for h in &self.holes_left_open {
            writeln!(
                f,
                "  diameter {:>10.3} mm  {:>6} boundary vertices  ({})",
                h.diameter_mm, h.boundary_vertices, h.reason
            )?;
        }
        writeln!(f, "{:<w$}{} vertices, {} triangles", "output", self.output_vertices, self.output_triangles)
    }
}

/// Repairs `mesh` (see the module documentation for the steps). Errors only on invalid options.
pub fn repair(mesh: &TriMesh, opts: &RepairOptions) -> Result<(TriMesh, RepairReport), MeshError> {
    if let WeldMode::Tolerance(d) = opts.weld {
        if !(d.is_finite() && d >= tol::LENGTH_EPS_MM) {
            return Err(MeshError::Unsupported(format!(
                "weld tolerance must be a finite distance of at least {} mm, got {d} mm",
                tol::LENGTH_EPS_MM
            )));
        }
    }
    for (name, v) in [
        ("minimum component area", opts.min_component_area_mm2),
        ("maximum hole diameter", opts.max_hole_diameter_mm),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(MeshError::Unsupported(format!("{name} must be finite and not negative, got {v}")));
        }
    }
    let mut rep = RepairReport {
        input_vertices: mesh.n_vertices(),
        input_triangles: mesh.n_triangles(),
        ..Default::default()
    };
    let mut m = mesh.clone();
    let before = m.n_vertices();
    m.remove_unreferenced_vertices();
    rep.unreferenced_vertices_removed = before - m.n_vertices();

    // 1. Weld.
    let rep_of = match opts.weld {
        WeldMode::None => None,
        WeldMode::Exact => Some(weld_exact(m.positions())),
        WeldMode::Tolerance(d) => Some(weld_tolerance(m.positions(), d)),
    };
    if let Some(map) = rep_of {
        let tris: Vec<[u32; 3]> = m.triangles().iter().map(|t| t.map(|v| map[v as usize])).collect();
        m.set_triangles(tris)?;
        let before = m.n_vertices();
        m.remove_unreferenced_vertices();
        rep.vertices_welded = before - m.n_vertices();
    }

    // 2. Repeated indices and duplicates.
    let keep: Vec<bool> =
        m.triangles().iter().map(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2]).collect();
    rep.index_degenerate_removed = keep.iter().filter(|&&k| !k).count();
    m.retain_triangles(&keep);
    let dup = duplicate_triangle_flags(&m);
    rep.duplicates_removed = dup.iter().filter(|&&d| d).count();
    m.retain_triangles(&dup.iter().map(|&d| !d).collect::<Vec<_>>());

    // 3. Degenerate triangles.
    let (flipped, removed) = fix_degenerates(&mut m)?;
    rep.degenerate_flipped = flipped;
    rep.degenerate_removed = removed;

    // 4. Consistent orientation.
    if opts.orient != OrientMode::Keep {
        rep.triangles_reoriented = orient_consistently(&mut m)?;
    }

    // 5. Small components.
    if opts.min_component_triangles > 0 || opts.min_component_area_mm2 > 0.0 {
        let topo = EdgeTopology::new(&m);
        let comps = connected_components(&m, &topo);
        let mut area = vec![0.0; comps.len()];
        for t in 0..m.n_triangles() {
            let c = comps.per_triangle[t];
            if c != NONE {
                area[c as usize] += 0.5 * m.face_normal_scaled(t).norm();
            }
        }
        let largest = (0..comps.len()).max_by_key(|&c| (comps.triangle_counts[c], std::cmp::Reverse(c)));
        let drop: Vec<bool> = (0..comps.len())
            .map(|c| {
                Some(c) != largest
                    && (comps.triangle_counts[c] < opts.min_component_triangles
                        || area[c] < opts.min_component_area_mm2)
            })
            .collect();
        rep.components_removed = drop.iter().filter(|&&d| d).count();
        let keep: Vec<bool> = comps.per_triangle.iter().map(|&c| c == NONE || !drop[c as usize]).collect();
        rep.component_triangles_removed = keep.iter().filter(|&&k| !k).count();
        m.retain_triangles(&keep);
    }

    // 6. Holes.
    // The topology is reused when filling changed nothing.
    let topo = fill_holes(&mut m, opts, &mut rep).unwrap_or_else(|| EdgeTopology::new(&m));
    // Turning whole closed, consistent components outward changes no edge's consistency.
    rep.inconsistent_edges_left = topo.inconsistent_edges().len();

    // 7. Outward.
    if opts.orient == OrientMode::Outward {
        rep.components_turned_outward = orient_outward(&mut m, &topo)?;
    }
    m.remove_unreferenced_vertices();
    rep.output_vertices = m.n_vertices();
    rep.output_triangles = m.n_triangles();
    Ok((m, rep))
}

/// Representative (lowest index) of each vertex among those with exactly equal coordinates.
fn weld_exact(p: &[Point3]) -> Vec<u32> {
    use rayon::prelude::*;
    // Adding 0.0 turns -0.0 into +0.0, so the two compare equal by bits. Keys are unique with the
    // index, so the parallel sort's result does not depend on the thread count.
    let mut order: Vec<([u64; 3], u32)> = p
        .iter()
        .enumerate()
        .map(|(i, q)| ([(q.x + 0.0).to_bits(), (q.y + 0.0).to_bits(), (q.z + 0.0).to_bits()], i as u32))
        .collect();
    order.par_sort_unstable();
    let mut map: Vec<u32> = (0..p.len() as u32).collect();
    let mut s = 0;
    while s < order.len() {
        let mut e = s + 1;
        while e < order.len() && order[e].0 == order[s].0 {
            e += 1;
        }
        for &(_, i) in &order[s..e] {
            map[i as usize] = order[s].1;
        }
        s = e;
    }
    map
}

/// Greedy clustering within `d` mm on a uniform grid of cell size `d`.
fn weld_tolerance(p: &[Point3], d: f64) -> Vec<u32> {
    let cell = |q: &Point3| [(q.x / d).floor() as i64, (q.y / d).floor() as i64, (q.z / d).floor() as i64];
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    for (i, q) in p.iter().enumerate() {
        grid.entry(cell(q)).or_default().push(i as u32);
    }
    let mut map = vec![NONE; p.len()];
    let d2 = d * d;
    for i in 0..p.len() {
        if map[i] != NONE {
            continue;
        }
        map[i] = i as u32;
        let c = cell(&p[i]);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(list) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                        for &j in list {
                            if map[j as usize] == NONE && (p[j as usize] - p[i]).norm_squared() <= d2 {
                                map[j as usize] = i as u32;
                            }
                        }
                    }
                }
            }
        }
    }
    map
}

/// Flips the longest edge of zero-area triangles away where possible; drops the rest.
/// Returns (flipped, removed).
fn fix_degenerates(m: &mut TriMesh) -> Result<(usize, usize), MeshError> {
    const MAX_PASSES: usize = 10;
    let mut flipped = 0;
    for _ in 0..MAX_PASSES {
        let degenerate: Vec<usize> = (0..m.n_triangles()).filter(|&t| is_degenerate_triangle(m, t)).collect();
        if degenerate.is_empty() {
            break;
        }
        let topo = EdgeTopology::new(m);
        let mut tris = m.triangles().to_vec();
        let mut touched = vec![false; tris.len()];
        let mut any = false;
        for &t in &degenerate {
            if touched[t] {
                continue;
            }
            let tri = tris[t];
            let pos = m.positions();
            let len2 = |i: usize| (pos[tri[(i + 1) % 3] as usize] - pos[tri[i] as usize]).norm_squared();
            let i = (0..3).max_by(|&x, &y| len2(x).total_cmp(&len2(y))).unwrap_or(0);
            let (a, b, c) = (tri[i], tri[(i + 1) % 3], tri[(i + 2) % 3]);
            let e = topo.triangle_edges()[t][i];
            if e == NONE || topo.face_count(e as usize) != 2 {
                continue;
            }
            let ts = topo.edge_triangles(e as usize);
            let u = if ts[0] as usize == t { ts[1] } else { ts[0] } as usize;
            if touched[u] {
                continue;
            }
            let ut = tris[u];
            // u must traverse b -> a (consistent orientation) for the flip to keep it.
            let k = (0..3).find(|&k| ut[k] == b && ut[(k + 1) % 3] == a);
            let Some(k) = k else { continue };
            let d = ut[(k + 2) % 3];
            if d == c {
                continue;
            }
            let key = [c.min(d), c.max(d)];
            if topo.edges().binary_search(&key).is_ok() {
                continue;
            }
            let n1 = [a, d, c];
            let n2 = [d, b, c];
            let nd = |q: [u32; 3]| {
                let (x, y, z) = (pos[q[0] as usize], pos[q[1] as usize], pos[q[2] as usize]);
                let lmax2 = (y - x).norm_squared().max((z - y).norm_squared()).max((x - z).norm_squared());
                !tol::is_degenerate_area((y - x).cross(&(z - x)).norm(), lmax2)
            };
            if !(nd(n1) && nd(n2)) {
                continue;
            }
            tris[t] = n1;
            tris[u] = n2;
            touched[t] = true;
            touched[u] = true;
            flipped += 1;
            any = true;
        }
        m.set_triangles(tris)?;
        if !any {
            break;
        }
    }
    let keep: Vec<bool> = (0..m.n_triangles()).map(|t| !is_degenerate_triangle(m, t)).collect();
    let removed = keep.iter().filter(|&&k| !k).count();
    m.retain_triangles(&keep);
    Ok((flipped, removed))
}

/// Breadth-first orientation propagation across manifold edges; in each region reached, the
/// orientation with the larger area wins. Returns the number of triangles reversed.
fn orient_consistently(m: &mut TriMesh) -> Result<usize, MeshError> {
    let topo = EdgeTopology::new(m);
    let nb = topo.triangle_neighbors();
    let tris = m.triangles();
    let nt = tris.len();
    let mut flip = vec![false; nt];
    let mut seen = vec![false; nt];
    let mut queue = Vec::new();
    let mut region = Vec::new();
    for seed in 0..nt {
        if seen[seed] {
            continue;
        }
        seen[seed] = true;
        queue.clear();
        region.clear();
        queue.push(seed as u32);
        let mut head = 0;
        while head < queue.len() {
            let t = queue[head] as usize;
            head += 1;
            region.push(t);
            for i in 0..3 {
                let u = nb[t][i];
                if u == NONE || seen[u as usize] {
                    continue;
                }
                let (a, b) = (tris[t][i], tris[t][(i + 1) % 3]);
                // Does u traverse a -> b (same direction as t, before flips)?
                let ut = tris[u as usize];
                let same = (0..3).any(|k| ut[k] == a && ut[(k + 1) % 3] == b);
                flip[u as usize] = flip[t] ^ same;
                seen[u as usize] = true;
                queue.push(u);
            }
        }
        let (mut fa, mut ka) = (0.0, 0.0);
        for &t in &region {
            let ar = m.face_normal_scaled(t).norm();
            if flip[t] {
                fa += ar;
            } else {
                ka += ar;
            }
        }
        if fa > ka {
            for &t in &region {
                flip[t] = !flip[t];
            }
        }
    }
    let count = flip.iter().filter(|&&f| f).count();
    if count > 0 {
        let tris: Vec<[u32; 3]> =
            tris.iter().zip(&flip).map(|(t, &f)| if f { [t[0], t[2], t[1]] } else { *t }).collect();
        m.set_triangles(tris)?;
    }
    Ok(count)
}

/// Flips each closed, consistently oriented component with negative signed volume.
fn orient_outward(m: &mut TriMesh, topo: &EdgeTopology) -> Result<usize, MeshError> {
    let comps = connected_components(m, topo);
    let nc = comps.len();
    let mut closed = vec![true; nc];
    for e in 0..topo.n_edges() {
        let c = comps.per_triangle[topo.edge_triangles(e)[0] as usize] as usize;
        if topo.face_count(e) != 2 || topo.is_inconsistent(e) {
            closed[c] = false;
        }
    }
    let centre = m.bounding_box().map_or(Point3::origin(), |b| b.center());
    let mut vol = vec![0.0; nc];
    for t in 0..m.n_triangles() {
        let [a, b, c] = m.triangle(t);
        let ci = comps.per_triangle[t];
        if ci != NONE {
            vol[ci as usize] += (a - centre).dot(&(b - centre).cross(&(c - centre)));
        }
    }
    let turn: Vec<bool> = (0..nc).map(|c| closed[c] && vol[c] < 0.0).collect();
    let n = turn.iter().filter(|&&x| x).count();
    if n > 0 {
        let tris: Vec<[u32; 3]> = m
            .triangles()
            .iter()
            .zip(&comps.per_triangle)
            .map(|(t, &c)| if c != NONE && turn[c as usize] { [t[0], t[2], t[1]] } else { *t })
            .collect();
        m.set_triangles(tris)?;
    }
    Ok(n)
}

/// Fills the holes up to the diameter limit; records filled and open holes. Returns the topology it
/// built when it left the mesh unchanged.
fn fill_holes(m: &mut TriMesh, opts: &RepairOptions, rep: &mut RepairReport) -> Option<EdgeTopology> {
    let topo = EdgeTopology::new(m);
    let loops = topo.boundary_loops(m);
    if loops.loops.is_empty() {
        return Some(topo);
    }
    // Vertex -> triangles (CSR), for the patches' surroundings.
    let nv = m.n_vertices();
    let mut start = vec![0usize; nv + 1];
    for t in m.triangles() {
        for &v in t {
            start[v as usize + 1] += 1;
        }
    }
    for i in 0..nv {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut inc = vec![0u32; start[nv]];
    for (ti, t) in m.triangles().iter().enumerate() {
        for &v in t {
            inc[fill[v as usize]] = ti as u32;
            fill[v as usize] += 1;
        }
    }
    let incident = |v: u32| &inc[start[v as usize]..start[v as usize + 1]];
    // Vertices on more than one loop: such loops touch at a non-manifold vertex; leave them open.
    let mut on_loops = vec![0u32; nv];
    for l in &loops.loops {
        for &v in l {
            on_loops[v as usize] += 1;
        }
    }
    let mut patches = Vec::new();
    for l in &loops.loops {
        let diameter_mm = loop_diameter(m.positions(), l);
        let open = |reason: String| OpenHole { diameter_mm, boundary_vertices: l.len(), reason };
        if opts.max_hole_diameter_mm <= 0.0 {
            rep.holes_left_open.push(open("hole filling is off".to_string()));
            continue;
        }
        if diameter_mm > opts.max_hole_diameter_mm {
            rep.holes_left_open.push(open(format!("larger than the {} mm limit", opts.max_hole_diameter_mm)));
            continue;
        }
        if l.iter().any(|&v| on_loops[v as usize] > 1) {
            rep.holes_left_open.push(open("touches another hole at a non-manifold vertex".to_string()));
            continue;
        }
        match build_patch(m, l, &incident, &opts.hole_fill) {
            Ok(p) => {
                let s = &p.stats;
                rep.holes_filled.push(FilledHole {
                    diameter_mm,
                    boundary_vertices: s.boundary_vertices,
                    patch_triangles: s.patch_triangles,
                    new_vertices: s.new_vertices,
                    patch_area_mm2: s.patch_area_mm2,
                });
                patches.push(p);
            }
            Err(e) => rep.holes_left_open.push(open(e.to_string())),
        }
    }
    if patches.is_empty() {
        return Some(topo);
    }
    apply_patches(m, patches);
    None
}
