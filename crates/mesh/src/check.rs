//! `jawcad mesh check`: is this mesh a valid, printable solid, and what are its figures?
//!
//! Method: one sort-based edge map ([`EdgeTopology`]) gives closedness (no boundary edge),
//! edge-manifoldness (no edge with more than two triangles), orientation consistency (every
//! manifold edge traversed once each way), vertex-manifoldness (one fan of triangles around every
//! vertex, counted by union-find over corners) and boundary loops; edge-connected components come
//! from [`connected_components`]. Volume is the divergence-theorem sum of signed tetrahedra
//! (Zhang & Chen 2001, "Efficient feature extraction for 2D/3D objects in mesh representation").
//! Self-intersections use exact orientation predicates (Shewchuk 1997) through
//! [`crate::selfintersect`].
//!
//! **Genus.** Per edge-connected component that is edge- and vertex-manifold and consistently
//! oriented (an orientable surface), with `b` closed boundary loops, Euler's formula for a compact
//! orientable surface with boundary, `V − E + F = 2 − 2g − b`, gives `g = (2 − χ − b) / 2`. For a
//! closed component (`b = 0`) this is the usual `V − E + F = 2 − 2g`; for an open one it is the genus
//! of the surface once its holes are capped. A component that is not such a surface has no genus
//! (`None`), and the mesh's [`CheckReport::genus`] is the sum over components, `None` as soon as one
//! component has none.
//!
//! **Outward.** A closed, consistently oriented component is outward when its signed volume is
//! positive. [`CheckReport::outward`] is `Some(true)` when every component is closed and outward,
//! `Some(false)` when every component is closed and at least one is inward, and `None` for a mesh
//! with open or badly oriented components, for which a sign of volume means nothing.
//!
//! Coordinates are those of the mesh (mm); the report repeats them without changing the frame.

use std::fmt;

use rayon::prelude::*;
use serde::Serialize;

use crate::components::{connected_components, Components};
use crate::topology::{EdgeTopology, NONE};
use crate::TriMesh;
use jawcad_core::{tol, Point3};

/// Whether [`check`] looks for self-intersections (the only part that is not linear time).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[non_exhaustive]
pub enum SelfIntersectionMode {
    /// Count self-intersecting triangle pairs with exact predicates.
    Check,
    /// Do not look (the report's `self_intersections` is `None`).
    Skip,
}

/// Options of [`check`].
#[derive(Clone, Debug, PartialEq)]
pub struct CheckOptions {
    /// How many intersecting triangle pairs to list (all are counted).
    pub max_intersection_pairs: usize,
    /// Whether to look for self-intersections.
    pub self_intersections: SelfIntersectionMode,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions { max_intersection_pairs: 10, self_intersections: SelfIntersectionMode::Check }
    }
}

/// Self-intersections found by [`check`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SelfIntersectionSummary {
    /// Number of intersecting pairs of triangles that share no vertex.
    pub count: usize,
    /// The first pairs (triangle indices, smaller first), at most `max_intersection_pairs`.
    pub first_pairs: Vec<(u32, u32)>,
}

/// Axis-aligned bounding box in the mesh's frame (mm).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BoxSummary {
    /// Smallest corner (mm).
    pub min: [f64; 3],
    /// Largest corner (mm).
    pub max: [f64; 3],
    /// `max − min` (mm).
    pub extent: [f64; 3],
}

/// Minimum, maximum and mean of a set of values; all zero when `count` is zero.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Stats {
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Arithmetic mean.
    pub mean: f64,
    /// Number of values.
    pub count: usize,
}

impl Stats {
    /// Merges partial statistics (in the given order, for a deterministic mean).
    fn merge(parts: &[Stats]) -> Stats {
        let (mut min, mut max, mut sum, mut count) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0usize);
        for p in parts.iter().filter(|p| p.count > 0) {
            min = min.min(p.min);
            max = max.max(p.max);
            sum += p.mean * p.count as f64;
            count += p.count;
        }
        if count == 0 {
            Stats { min: 0.0, max: 0.0, mean: 0.0, count }
        } else {
            Stats { min, max, mean: sum / count as f64, count }
        }
    }

    fn from_iter<I: Iterator<Item = f64>>(it: I) -> Stats {
        let (mut min, mut max, mut sum, mut count) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0usize);
        for x in it {
            min = min.min(x);
            max = max.max(x);
            sum += x;
            count += 1;
        }
        if count == 0 {
            Stats { min: 0.0, max: 0.0, mean: 0.0, count }
        } else {
            Stats { min, max, mean: sum / count as f64, count }
        }
    }
}

/// Figures of one edge-connected component.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ComponentReport {
    /// Triangles in it.
    pub triangles: usize,
    /// Distinct vertices its triangles use.
    pub vertices: usize,
    /// Distinct undirected edges.
    pub edges: usize,
    /// Euler characteristic `V − E + F`.
    pub euler_characteristic: i64,
    /// No boundary edge.
    pub closed: bool,
    /// Closed boundary loops.
    pub boundary_loops: usize,
    /// Genus by `V − E + F = 2 − 2g − b` when the component is an orientable manifold surface.
    pub genus: Option<u32>,
    /// Surface area (mm²).
    pub area_mm2: f64,
    /// Signed volume (mm³); meaningful when closed.
    pub signed_volume_mm3: f64,
}

/// Result of [`check`]. Serialises to JSON for `jawcad mesh check --json`; `Display` gives the
/// human-readable report with a verdict line.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CheckReport {
    /// Vertices in the mesh.
    pub n_vertices: usize,
    /// Triangles in the mesh.
    pub n_triangles: usize,
    /// Unique undirected edges.
    pub n_edges: usize,
    /// Vertices no triangle uses.
    pub unreferenced_vertices: usize,
    /// Has triangles and no boundary edge.
    pub closed: bool,
    /// No edge has more than two triangles.
    pub edge_manifold: bool,
    /// Every used vertex has a single fan of triangles.
    pub vertex_manifold: bool,
    /// Every edge with two or more triangles is traversed equally often each way.
    pub consistently_oriented: bool,
    /// Closed components all have positive volume (see the module docs); `None` when not closed.
    pub outward: Option<bool>,
    /// Signed volume (mm³), relative to the bounding-box centre.
    pub signed_volume_mm3: f64,
    /// Surface area (mm²).
    pub area_mm2: f64,
    /// Triangles with (near) zero area by [`tol::is_degenerate_area`], repeated indices included.
    pub degenerate_triangles: usize,
    /// Triangles with a repeated vertex index (a subset of the degenerate ones).
    pub index_degenerate_triangles: usize,
    /// Triangles whose vertex set equals that of an earlier triangle (either orientation).
    pub duplicate_triangles: usize,
    /// Self-intersections; `None` when skipped.
    pub self_intersections: Option<SelfIntersectionSummary>,
    /// Edge-connected components.
    pub components: usize,
    /// Sum of the components' genera; `None` when a component is not an orientable manifold surface.
    pub genus: Option<u32>,
    /// Euler characteristic `V − E + F` of the used vertices, edges and triangles.
    pub euler_characteristic: i64,
    /// Closed boundary loops.
    pub boundary_loops: usize,
    /// Boundary edges (one triangle).
    pub boundary_edges: usize,
    /// Boundary edges that do not chain into closed loops.
    pub unchained_boundary_edges: usize,
    /// Edges with more than two triangles.
    pub non_manifold_edges: usize,
    /// Edges traversed inconsistently.
    pub inconsistent_edges: usize,
    /// Vertices with more than one fan.
    pub non_manifold_vertices: usize,
    /// Bounding box; `None` for a mesh without vertices.
    pub bounding_box: Option<BoxSummary>,
    /// Lengths of the unique edges (mm).
    pub edge_length: Stats,
    /// Interior angles of the triangles (degrees), triangles with a zero-length edge left out.
    pub angle_deg: Stats,
    /// Per-component figures, in the order of their lowest triangle.
    pub component_reports: Vec<ComponentReport>,
}

impl CheckReport {
    /// Whether the mesh is a valid solid: non-empty, closed, edge- and vertex-manifold, consistently
    /// and outwardly oriented, without degenerate or duplicate triangles and, when checked, without
    /// self-intersections.
    pub fn is_valid_solid(&self) -> bool {
        self.problems().is_empty()
    }

    /// The reasons the mesh is not a valid solid, in words (empty when it is one).
    pub fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        if self.n_triangles == 0 {
            p.push("no triangles".to_string());
            return p;
        }
        if !self.closed {
            p.push(format!("open ({} boundary edges, {} loops)", self.boundary_edges, self.boundary_loops));
        }
        if !self.edge_manifold {
            p.push(format!("{} non-manifold edges", self.non_manifold_edges));
        }
        if !self.vertex_manifold {
            p.push(format!("{} non-manifold vertices", self.non_manifold_vertices));
        }
        if !self.consistently_oriented {
            p.push(format!("{} inconsistently oriented edges", self.inconsistent_edges));
        }
        if self.closed && self.consistently_oriented && self.outward == Some(false) {
            p.push("inward-facing (negative volume)".to_string());
        }
        if self.degenerate_triangles > 0 {
            p.push(format!("{} degenerate triangles", self.degenerate_triangles));
        }
        if self.duplicate_triangles > 0 {
            p.push(format!("{} duplicate triangles", self.duplicate_triangles));
        }
        if let Some(si) = &self.self_intersections {
            if si.count > 0 {
                p.push(format!("{} self-intersecting triangle pairs", si.count));
            }
        }
        p
    }
}

fn yes_no(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "no"
    }
}

impl fmt::Display for CheckReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let w = 26;
        writeln!(f, "{:<w$}{}", "vertices", self.n_vertices)?;
        writeln!(f, "{:<w$}{}", "triangles", self.n_triangles)?;
        writeln!(f, "{:<w$}{}", "edges", self.n_edges)?;
        if self.unreferenced_vertices > 0 {
            writeln!(f, "{:<w$}{}", "unreferenced vertices", self.unreferenced_vertices)?;
        }
        writeln!(f, "{:<w$}{}", "components", self.components)?;
        writeln!(f, "{:<w$}{}", "closed", yes_no(self.closed))?;
        if !self.closed {
            writeln!(
                f,
                "{:<w$}{} edges in {} loops{}",
                "  boundary",
                self.boundary_edges,
                self.boundary_loops,
                if self.unchained_boundary_edges > 0 {
                    format!(" ({} edges not in a loop)", self.unchained_boundary_edges)
                } else {
                    String::new()
                }
            )?;
        }
        writeln!(
            f,
            "{:<w$}{} ({} non-manifold edges)",
            "edge-manifold",
            yes_no(self.edge_manifold),
            self.non_manifold_edges
        )?;
        writeln!(
            f,
            "{:<w$}{} ({} non-manifold vertices)",
            "vertex-manifold",
            yes_no(self.vertex_manifold),
            self.non_manifold_vertices
        )?;
        writeln!(
            f,
            "{:<w$}{} ({} inconsistent edges)",
            "consistently oriented",
            yes_no(self.consistently_oriented),
            self.inconsistent_edges
        )?;
        let outward = match self.outward {
            Some(true) => "yes",
            Some(false) => "no (inward-facing)",
            None => "n/a (not closed and consistently oriented)",
        };
        writeln!(f, "{:<w$}{}", "outward", outward)?;
        let genus = match self.genus {
            Some(g) => g.to_string(),
            None => "n/a (not an orientable manifold surface)".to_string(),
        };
        writeln!(f, "{:<w$}{} (Euler characteristic {})", "genus", genus, self.euler_characteristic)?;
        writeln!(
            f,
            "{:<w$}{} ({} with a repeated index)",
            "degenerate triangles", self.degenerate_triangles, self.index_degenerate_triangles
        )?;
        writeln!(f, "{:<w$}{}", "duplicate triangles", self.duplicate_triangles)?;
        match &self.self_intersections {
            Some(si) => {
                write!(f, "{:<w$}{}", "self-intersections", si.count)?;
                if !si.first_pairs.is_empty() {
                    let pairs: Vec<String> = si.first_pairs.iter().map(|(a, b)| format!("{a}-{b}")).collect();
                    write!(f, " (first pairs: {})", pairs.join(", "))?;
                }
                writeln!(f)?;
            }
            None => writeln!(f, "{:<w$}not checked", "self-intersections")?,
        }
        writeln!(f, "{:<w$}{:.6} mm²", "area", self.area_mm2)?;
        writeln!(f, "{:<w$}{:.6} mm³", "signed volume", self.signed_volume_mm3)?;
        if let Some(b) = &self.bounding_box {
            writeln!(
                f,
                "{:<w$}[{:.4}, {:.4}, {:.4}] .. [{:.4}, {:.4}, {:.4}] mm",
                "bounding box", b.min[0], b.min[1], b.min[2], b.max[0], b.max[1], b.max[2]
            )?;
            writeln!(f, "{:<w$}{:.4} × {:.4} × {:.4} mm", "  extent", b.extent[0], b.extent[1], b.extent[2])?;
        }
        let s = &self.edge_length;
        writeln!(f, "{:<w$}min {:.6}  max {:.6}  mean {:.6} mm", "edge length", s.min, s.max, s.mean)?;
        let s = &self.angle_deg;
        writeln!(f, "{:<w$}min {:.4}  max {:.4}  mean {:.4} °", "triangle angles", s.min, s.max, s.mean)?;
        if self.component_reports.len() > 1 {
            writeln!(f, "components (largest first, at most 10):")?;
            let mut order: Vec<usize> = (0..self.component_reports.len()).collect();
            order.sort_by_key(|&i| (std::cmp::Reverse(self.component_reports[i].triangles), i));
            for &i in order.iter().take(10) {
                let c = &self.component_reports[i];
                writeln!(
                    f,
                    "  #{i:<4} {:>9} triangles  {:<6} loops {:<4} genus {:<4} area {:.3} mm²  volume {:.3} mm³",
                    c.triangles,
                    if c.closed { "closed" } else { "open" },
                    c.boundary_loops,
                    c.genus.map_or("-".to_string(), |g| g.to_string()),
                    c.area_mm2,
                    c.signed_volume_mm3
                )?;
            }
        }
        let problems = self.problems();
        if problems.is_empty() {
            writeln!(f, "verdict: VALID SOLID (closed, manifold, outward, no defects found)")
        } else {
            writeln!(f, "verdict: NOT A VALID SOLID: {}", problems.join("; "))
        }
    }
}

/// Self-intersection search, kept behind this wrapper so the check does not depend on the exact
/// shape of [`crate::selfintersect`]'s API.
fn find_self_intersections(mesh: &TriMesh, max_pairs: usize) -> Option<SelfIntersectionSummary> {
    let si = crate::selfintersect::self_intersections(
        mesh,
        &crate::selfintersect::SelfIntersectOptions { max_pairs },
    );
    Some(SelfIntersectionSummary { count: si.count, first_pairs: si.first_pairs })
}

/// Flags the triangles whose vertex set repeats that of an earlier triangle (either orientation).
pub fn duplicate_triangle_flags(mesh: &TriMesh) -> Vec<bool> {
    duplicate_triangle_flags_with(mesh, &EdgeTopology::new(mesh))
}

/// [`duplicate_triangle_flags`] with the topology already built: two triangles with the same three
/// distinct vertices share all their edges, so only the other triangles on a triangle's first edge
/// need comparing (linear time). Triangles with a repeated index are compared by sorting.
pub fn duplicate_triangle_flags_with(mesh: &TriMesh, topo: &EdgeTopology) -> Vec<bool> {
    let tris = mesh.triangles();
    let key = |t: usize| {
        let mut k = tris[t];
        k.sort_unstable();
        k
    };
    let mut dup = vec![false; tris.len()];
    let mut loose: Vec<([u32; 3], u32)> = Vec::new();
    for (t, te) in topo.triangle_edges().iter().enumerate() {
        if te[0] == NONE {
            loose.push((key(t), t as u32));
            continue;
        }
        let on_edge = topo.edge_triangles(te[0] as usize);
        if on_edge.len() > 1 {
            let kt = key(t);
            dup[t] = on_edge.iter().take_while(|&&u| (u as usize) < t).any(|&u| key(u as usize) == kt);
        }
    }
    loose.sort_unstable();
    for w in loose.windows(2) {
        if w[0].0 == w[1].0 {
            dup[w[1].1 as usize] = true;
        }
    }
    dup
}

/// Whether triangle `t` is degenerate by [`tol::is_degenerate_area`].
#[inline]
pub fn is_degenerate_triangle(mesh: &TriMesh, t: usize) -> bool {
    let [a, b, c] = mesh.triangle(t);
    let (ab, bc, ca) = (b - a, c - b, a - c);
    let lmax2 = ab.norm_squared().max(bc.norm_squared()).max(ca.norm_squared());
    tol::is_degenerate_area(ab.cross(&(c - a)).norm(), lmax2)
}

/// Checks `mesh` (see the module documentation for definitions).
pub fn check(mesh: &TriMesh, opts: &CheckOptions) -> CheckReport {
    let topo = EdgeTopology::new(mesh);
    let comps = connected_components(mesh, &topo);
    check_with(mesh, &topo, &comps, opts)
}

/// [`check`] with the topology and components already built.
pub fn check_with(
    mesh: &TriMesh,
    topo: &EdgeTopology,
    comps: &Components,
    opts: &CheckOptions,
) -> CheckReport {
    let tris = mesh.triangles();
    let pos = mesh.positions();
    let nt = tris.len();
    let nc = comps.len();
    let centre = mesh.bounding_box().map_or(Point3::origin(), |b| b.center());

    // Per-triangle figures, computed in parallel and summed in triangle order (deterministic).
    let per_tri: Vec<(f64, f64, bool)> = (0..nt)
        .into_par_iter()
        .map(|t| {
            let [a, b, c] = mesh.triangle(t);
            let ar = 0.5 * (b - a).cross(&(c - a)).norm();
            let v = (a - centre).dot(&(b - centre).cross(&(c - centre))) / 6.0;
            (ar, v, is_degenerate_triangle(mesh, t))
        })
        .collect();
    let mut c_area = vec![0.0; nc];
    let mut c_vol = vec![0.0; nc];
    let mut area = 0.0;
    let mut vol = 0.0;
    let mut degenerate = 0usize;
    for (t, &(ar, v, deg)) in per_tri.iter().enumerate() {
        area += ar;
        vol += v;
        degenerate += deg as usize;
        let ci = comps.per_triangle[t];
        if ci != NONE {
            c_area[ci as usize] += ar;
            c_vol[ci as usize] += v;
        }
    }
    drop(per_tri);
    let duplicate_triangles = duplicate_triangle_flags_with(mesh, topo).iter().filter(|&&d| d).count();

    // Edges.
    let mut c_edges = vec![0usize; nc];
    let mut c_boundary = vec![0usize; nc];
    let mut c_bad = vec![false; nc];
    let (mut boundary_edges, mut non_manifold_edges, mut inconsistent_edges) = (0, 0, 0);
    for e in 0..topo.n_edges() {
        let k = topo.face_count(e);
        let ci = comps.per_triangle[topo.edge_triangles(e)[0] as usize] as usize;
        c_edges[ci] += 1;
        if k == 1 {
            boundary_edges += 1;
            c_boundary[ci] += 1;
        } else if k > 2 {
            non_manifold_edges += 1;
            c_bad[ci] = true;
        }
        if topo.is_inconsistent(e) {
            inconsistent_edges += 1;
            c_bad[ci] = true;
        }
    }

    // Vertices and fans, per (component, vertex). A vertex's corners normally all lie in one
    // component (its "primary", that of its first corner); corners in other components (vertices
    // where pieces touch) are rare and collected apart, so no sort over all corners is needed.
    let (_, is_root) = topo.corner_fans(mesh);
    let nv = mesh.n_vertices();
    let mut primary = vec![NONE; nv];
    let mut primary_roots = vec![0u32; nv];
    let mut extra: Vec<(u32, u32, bool)> = Vec::new();
    for t in 0..nt {
        let ci = comps.per_triangle[t];
        if ci == NONE {
            continue;
        }
        for i in 0..3 {
            let v = tris[t][i] as usize;
            let root = is_root[3 * t + i];
            if primary[v] == NONE {
                primary[v] = ci;
            }
            if primary[v] == ci {
                primary_roots[v] += root as u32;
            } else {
                extra.push((ci, v as u32, root));
            }
        }
    }
    extra.sort_unstable();
    let mut c_vertices = vec![0usize; nc];
    let mut fans = vec![0u32; nv];
    let mut used = vec![false; nv];
    for v in 0..nv {
        if primary[v] != NONE {
            c_vertices[primary[v] as usize] += 1;
            if primary_roots[v] > 1 {
                c_bad[primary[v] as usize] = true;
            }
            fans[v] = primary_roots[v];
            used[v] = true;
        }
    }
    let mut i = 0;
    while i < extra.len() {
        let (ci, v, _) = extra[i];
        let mut roots = 0;
        while i < extra.len() && extra[i].0 == ci && extra[i].1 == v {
            roots += extra[i].2 as u32;
            i += 1;
        }
        c_vertices[ci as usize] += 1;
        if roots > 1 {
            c_bad[ci as usize] = true;
        }
        fans[v as usize] += roots;
    }
    // A vertex shared by two components (touching at a point) has one fan in each: non-manifold.
    let non_manifold_vertices = fans.iter().filter(|&&f| f > 1).count();
    for tri in tris {
        for &v in tri {
            used[v as usize] = true;
        }
    }
    let unreferenced_vertices = used.iter().filter(|&&u| !u).count();

    // Boundary loops per component.
    let loops = topo.boundary_loops(mesh);
    let mut c_loops = vec![0usize; nc];
    for &t in &loops.first_triangle {
        c_loops[comps.per_triangle[t as usize] as usize] += 1;
    }
    let mut c_loop_edges = vec![0usize; nc];
    for (l, &t) in loops.loops.iter().zip(&loops.first_triangle) {
        c_loop_edges[comps.per_triangle[t as usize] as usize] += l.len();
    }

    let mut component_reports = Vec::with_capacity(nc);
    let mut genus_sum: Option<u32> = Some(0);
    // The mesh's Euler characteristic counts every referenced vertex once (V − E + F), as usual; a vertex
    // where components touch belongs to each component's own χ, which is what the genus uses.
    let euler = (mesh.n_vertices() - unreferenced_vertices) as i64 - topo.n_edges() as i64
        + (nt - topo.index_degenerate_triangles()) as i64;
    let mut all_closed = nc > 0;
    let mut all_outward = true;
    for ci in 0..nc {
        let f = comps.triangle_counts[ci] as i64;
        let chi = c_vertices[ci] as i64 - c_edges[ci] as i64 + f;
        let b = c_loops[ci] as i64;
        let genus = if !c_bad[ci] && c_loop_edges[ci] == c_boundary[ci] {
            let twice_g = 2 - chi - b;
            (twice_g >= 0 && twice_g % 2 == 0).then_some((twice_g / 2) as u32)
        } else {
            None
        };
        genus_sum = match (genus_sum, genus) {
            (Some(s), Some(g)) => Some(s + g),
            _ => None,
        };
        let closed = c_boundary[ci] == 0;
        all_closed &= closed && !c_bad[ci];
        all_outward &= c_vol[ci] > 0.0;
        component_reports.push(ComponentReport {
            triangles: f as usize,
            vertices: c_vertices[ci],
            edges: c_edges[ci],
            euler_characteristic: chi,
            closed,
            boundary_loops: c_loops[ci],
            genus,
            area_mm2: c_area[ci],
            signed_volume_mm3: c_vol[ci],
        });
    }
    if nc == 0 {
        genus_sum = None;
    }

    let edge_length =
        Stats::from_iter(topo.edges().iter().map(|&[a, b]| (pos[a as usize] - pos[b as usize]).norm()));
    // Angles in fixed-size chunks, in parallel; the partial statistics are merged in chunk order so
    // the mean does not depend on the thread count.
    const CHUNK: usize = 1 << 14;
    let partial: Vec<Stats> = tris
        .par_chunks(CHUNK)
        .map(|chunk| {
            Stats::from_iter(chunk.iter().flat_map(|tri| {
                let p = [pos[tri[0] as usize], pos[tri[1] as usize], pos[tri[2] as usize]];
                let mut out = [f64::NAN; 3];
                for i in 0..3 {
                    let u = p[(i + 1) % 3] - p[i];
                    let v = p[(i + 2) % 3] - p[i];
                    if u.norm_squared() > 0.0 && v.norm_squared() > 0.0 {
                        out[i] = u.cross(&v).norm().atan2(u.dot(&v)).to_degrees();
                    }
                }
                out.into_iter().filter(|x| !x.is_nan())
            }))
        })
        .collect();
    let angle_deg = Stats::merge(&partial);

    let self_intersections = match opts.self_intersections {
        SelfIntersectionMode::Check => find_self_intersections(mesh, opts.max_intersection_pairs),
        SelfIntersectionMode::Skip => None,
    };

    CheckReport {
        n_vertices: mesh.n_vertices(),
        n_triangles: nt,
        n_edges: topo.n_edges(),
        unreferenced_vertices,
        closed: nt > 0 && boundary_edges == 0,
        edge_manifold: non_manifold_edges == 0,
        vertex_manifold: non_manifold_vertices == 0,
        consistently_oriented: inconsistent_edges == 0,
        outward: all_closed.then_some(all_outward),
        signed_volume_mm3: vol,
        area_mm2: area,
        degenerate_triangles: degenerate,
        index_degenerate_triangles: topo.index_degenerate_triangles(),
        duplicate_triangles,
        self_intersections,
        components: nc,
        genus: genus_sum,
        euler_characteristic: euler,
        boundary_loops: loops.loops.len(),
        boundary_edges,
        unchained_boundary_edges: loops.unchained_edges,
        non_manifold_edges,
        inconsistent_edges,
        non_manifold_vertices,
        bounding_box: mesh.bounding_box().map(|b| BoxSummary {
            min: [b.min.x, b.min.y, b.min.z],
            max: [b.max.x, b.max.y, b.max.z],
            extent: [b.max.x - b.min.x, b.max.y - b.min.y, b.max.z - b.min.z],
        }),
        edge_length,
        angle_deg,
        component_reports,
    }
}
