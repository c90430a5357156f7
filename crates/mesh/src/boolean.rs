//! Mesh booleans (union, intersection, difference) of closed, edge-manifold, outward triangle meshes,
//! and the batched difference `a − (t₀ ∪ t₁ ∪ …)` the plate designer uses to cut screw holes.
//!
//! Method: a localised boolean in the style of the "mesh arrangement" family, restricted to the
//! triangles that actually meet the other operand:
//! 1. **Candidates**: the BVH of `b` ([`crate::bvh`]) is queried with the box of every triangle of `a`.
//! 2. **Exact intersection**: every candidate pair is decided with Shewchuk's adaptive `orient3d`
//!    (Shewchuk, *Discrete Comput. Geom.* 18, 1997; the `robust` crate). In general position the
//!    intersection of two triangles is a segment whose two endpoints are each "an edge of one mesh
//!    crossing a face of the other" (Möller 1997; Guigue & Devillers 2003). Points are identified
//!    **symbolically** by that (edge, face) pair, so the neighbouring triangles that share an edge or a
//!    face share the point by construction, and every decision about it is the same exact predicate on
//!    the same inputs, wherever it is made (the idea behind Manifold's symbolic perturbation:
//!    Lévy-type exact predicates, cf. E. Lévy, "Robust and efficient surface intersection for solid
//!    modeling", 1986, and Manifold's `boolean3.cpp`).
//! 3. **Retriangulation** of the intersected triangles only: in each triangle the segments form chains
//!    from edge to edge (or closed loops inside it); the triangle polygon is split along each chain
//!    (a purely combinatorial step: chains cannot cross), loops become holes that are bridged to the
//!    outer polygon (Eberly's bridge), and every piece is ear-clipped (Meisters 1975; the ear choice
//!    maximises the smallest angle), then refined by angle-improving flips inside the original
//!    triangle (Lawson 1977), which leave the geometry unchanged.
//! 4. **Classification**: pieces and untouched triangles are joined across non-seam edges by
//!    union–find into patches; a patch touching the seam is inside or outside the other mesh by the side
//!    of the other face's normal at a seam edge; a patch that never meets the other mesh by one
//!    generalised winding number query ([`crate::winding`], Jacobson et al. 2013).
//! 5. **Stitching** by the shared symbolic points, then a local clean-up of the seam band: caps
//!    (an intersection point next to an edge) are flipped away where the two triangles lie flat on
//!    each other, needles and edges under [`BooleanOptions::min_edge_mm`] are collapsed by moving an
//!    intersection vertex (never an input vertex) along the seam, each operation bounded by
//!    [`BooleanOptions::max_move_mm`] of surface displacement (plane distance for collapses,
//!    volume over area for flips), under the link condition and without turning triangles over
//!    (cf. Botsch & Kobbelt 2004's collapse/flip rules). A needle whose short edge cannot go (it
//!    ends at an input vertex) is removed by collapsing one of its longer edges instead, which
//!    slides its seam vertex along the seam. The result is checked closed, edge-manifold and
//!    consistently oriented before it is returned; the check visits only the edges with an end on
//!    an intersected piece or a cleaned triangle, the others being input edges whose two triangles
//!    fell in one patch (the argument is at `check_local`).
//!
//! **Parallel work** (2 cores and more; the output is byte-identical for any thread count): the
//! plate's validation runs beside the tools' validation and BVH build, candidate pairs and
//! retriangulation run per triangle (results collected in index order), and the two operands'
//! classifications run at once and are concatenated in a fixed order.
//!
//! **Quality**: on the plate designer's input (short cutter facets crossing a plate of 0.45 mm
//! triangles) the clean-up aims for every triangle of the result to have an angle ≥ 1° and an
//! edge ≥ 1 µm; on random placements of one countersunk cutter on the test plate about 1 % of the
//! placements (25 of 2000) still keep one seam triangle under 1° (a cap whose flip would not improve it, or a
//! needle whose collapses all break the link condition or move the surface over `max_move_mm`). Where a seam runs
//! at a shallow angle along a long input edge, the input polygon itself has a wedge under 1° that no
//! triangulation without moving the surface can avoid; the clean-up removes it only within
//! `max_move_mm`, and [`BooleanReport::min_angle_deg`] says what was reached. Input triangles are
//! never changed, so the result is never better than the inputs' own smallest angle.
//!
//! **Degenerate configurations** (a vertex exactly on the other surface, an edge exactly through an
//! edge, coplanar overlapping faces) are detected exactly (an `orient3d` of zero where it decides the
//! topology) and returned as [`BooleanError::Degenerate`] naming the operand or tool; nothing is
//! returned half-built. **Contract for callers**: such a configuration is removed by a perturbation
//! far below manufacturing tolerance, for example rotating a cutter about its own axis by a tiny angle
//! (1e-3°) or moving it by 1e-4 mm, and calling again; the plate designer does this.
//!
//! An **empty result is an error** ([`BooleanError::EmptyResult`]): the plate designer must never
//! receive an empty plate. A tool that misses the mesh leaves it unchanged.
//!
//! Frame: whatever frame the inputs share (mm). Orientation: counter-clockwise seen from outside.
//!
//! ```
//! use jawcad_core::{Isometry3, Point3, Vector3};
//! use jawcad_mesh::boolean::{difference_all, BooleanOptions};
//! use jawcad_mesh::primitives::{cuboid, cylinder};
//! let plate = cuboid(Point3::new(0.0, 0.0, 0.0), Point3::new(20.0, 10.0, 2.0));
//! let mut hole = cylinder(Point3::new(0.0, 0.0, -1.0), 1.5, 4.0, 32);
//! hole.transform(&Isometry3::new(Vector3::new(10.0, 5.0, 0.0), Vector3::new(0.0, 0.0, 0.01)));
//! let r = difference_all(&plate, &[hole], &BooleanOptions::default()).unwrap();
//! let ngon = 0.5 * 32.0 * 1.5f64.powi(2) * (std::f64::consts::TAU / 32.0).sin();
//! assert!((r.mesh.signed_volume() - (400.0 - 2.0 * ngon)).abs() < 1e-2);
//! ```

use crate::bvh::Bvh;
use crate::topology::EdgeTopology;
use crate::winding::{WindingNumber, WindingOptions};
use crate::TriMesh;
use jawcad_core::{tol, Aabb, Point3, Vector3};
use rayon::prelude::*;
use robust::{orient2d, orient3d, Coord, Coord3D};
use std::collections::HashMap;
use std::time::Instant;

/// Which boolean operation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum BooleanOp {
    /// `a ∪ b`.
    Union,
    /// `a ∩ b`.
    Intersection,
    /// `a − b`.
    Difference,
}

/// Options of [`boolean`] and [`difference_all`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BooleanOptions {
    /// Smallest interior angle (degrees) the clean-up aims for along the seams (default 1°).
    pub min_angle_deg: f64,
    /// Shortest edge (mm) the clean-up leaves (default 1 µm = 1e-3 mm).
    pub min_edge_mm: f64,
    /// Whether to run the seam clean-up at all (default true).
    pub cleanup: bool,
    /// Farthest (mm) the clean-up may move the surface off its old place: a flip's volume over its
    /// area, and for a collapse the distance of the kept vertex from the planes of the moved
    /// vertex's old triangles (default 0.01 mm = 10 µm, a fifth of a metal printer's resolution).
    pub max_move_mm: f64,
    /// Longest edge (mm) the clean-up may collapse (default 0.2 mm); collapses along the seam move a
    /// seam vertex along it, which changes the surface by far less than the edge length.
    pub max_collapse_mm: f64,
}

impl Default for BooleanOptions {
    fn default() -> Self {
        BooleanOptions {
            min_angle_deg: 1.0,
            min_edge_mm: 1e-3,
            cleanup: true,
            max_move_mm: 1e-2,
            max_collapse_mm: 0.2,
        }
    }
}

/// Milliseconds spent in each stage.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct BooleanTimings {
    /// Input validation (closed, manifold), tool clustering, and (overlapped with the plate's
    /// validation) the tools' topology and BVH.
    pub validate_ms: f64,
    /// Unions of overlapping tools ([`difference_all`] only).
    pub tool_union_ms: f64,
    /// Candidate pairs and exact intersection segments.
    pub intersect_ms: f64,
    /// Retriangulation of the intersected triangles.
    pub split_ms: f64,
    /// Patch classification.
    pub classify_ms: f64,
    /// Assembly of the result.
    pub assemble_ms: f64,
    /// Sliver clean-up.
    pub cleanup_ms: f64,
    /// Final closed/manifold check.
    pub check_ms: f64,
    /// Everything.
    pub total_ms: f64,
}

/// What a boolean did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct BooleanReport {
    /// Triangles of either operand that were split.
    pub intersected_triangles: usize,
    /// Triangle–triangle intersection segments.
    pub intersection_segments: usize,
    /// Triangles removed or changed by the sliver clean-up (collapses count two, flips two).
    pub cleaned: usize,
    /// Smallest interior angle of the result (degrees).
    pub min_angle_deg: f64,
    /// Shortest edge of the result (mm).
    pub min_edge_mm: f64,
    /// Triangles of the result.
    pub triangles: usize,
    /// Timings per stage.
    pub timings_ms: BooleanTimings,
}

/// A boolean's result: a closed, edge-manifold, outward mesh and its report.
#[derive(Clone, Debug)]
pub struct BooleanResult {
    /// The result (same frame as the inputs, mm).
    pub mesh: TriMesh,
    /// What was done.
    pub report: BooleanReport,
}

/// Which input an error is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Operand {
    /// The first operand (`a`; the plate in [`difference_all`]).
    A,
    /// The second operand of [`boolean`].
    B,
    /// Tool (cutter, hole) number `i` of [`difference_all`] (0-based).
    Tool(usize),
}

impl std::fmt::Display for Operand {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Operand::A => write!(f, "operand A"),
            Operand::B => write!(f, "operand B"),
            Operand::Tool(i) => write!(f, "tool {i}"),
        }
    }
}

/// Why a boolean failed. Nothing is returned half-built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BooleanError {
    /// An input is not a closed, edge-manifold, consistently oriented mesh.
    #[error(
        "{operand} is not a closed manifold mesh: {boundary_edges} boundary edges, {non_manifold_edges} \
         non-manifold edges, {inconsistent_edges} inconsistently oriented edges, {repeated_index_triangles} \
         triangles with a repeated vertex"
    )]
    NotClosed {
        /// Which input.
        operand: Operand,
        /// Edges with one triangle.
        boundary_edges: usize,
        /// Edges with more than two triangles.
        non_manifold_edges: usize,
        /// Edges whose two triangles disagree on orientation.
        inconsistent_edges: usize,
        /// Triangles like `[a, a, b]`.
        repeated_index_triangles: usize,
    },
    /// An input has no triangles.
    #[error("{0} is empty")]
    EmptyInput(Operand),
    /// A degenerate configuration that the exact predicates detected and this boolean does not
    /// resolve: retry with the tool moved or rotated by a tiny amount (see the module documentation).
    #[error(
        "degenerate configuration between triangle {a_triangle} of operand A and triangle {b_triangle} of \
         {operand}: {what}; rotate or move that tool by a tiny amount and retry"
    )]
    Degenerate {
        /// The tool (or operand B) involved.
        operand: Operand,
        /// Triangle of `a`.
        a_triangle: u32,
        /// Triangle of the other operand (numbered within that tool).
        b_triangle: u32,
        /// What was found.
        what: &'static str,
    },
    /// The result would be empty (for example a tool that swallows the whole plate).
    #[error("the result of the boolean is empty")]
    EmptyResult,
    /// An internal consistency check failed; the result would not have been a closed manifold.
    #[error("boolean with {operand} failed its consistency check: {what}")]
    Inconsistent {
        /// The tool (or operand) whose seam failed.
        operand: Operand,
        /// What failed.
        what: String,
    },
}

/// The boolean `op` of two closed, edge-manifold, outward meshes (same frame, mm).
pub fn boolean(
    a: &TriMesh,
    b: &TriMesh,
    op: BooleanOp,
    opts: &BooleanOptions,
) -> Result<BooleanResult, BooleanError> {
    let t0 = Instant::now();
    // The plate's topology, and b's topology and BVH, on the two cores at once.
    let (ta, rb) =
        rayon::join(|| validate(a, Operand::A), || validate(b, Operand::B).map(|t| (t, Bvh::build(b))));
    let ta = ta?;
    let (tb, bvh_b) = rb?;
    let mut timings = BooleanTimings { validate_ms: ms(t0), ..Default::default() };
    let tools = ToolMap { first_tri: vec![0], names: vec![Operand::B] };
    let r = core(a, &ta, b, &tb, bvh_b, &tools, op, opts, &mut timings)?;
    Ok(finish(r, timings, t0))
}

/// `a − (tools[0] ∪ tools[1] ∪ …)`: the batched difference the plate designer uses. Tools may overlap
/// each other (overlapping ones are united first); errors name the tool.
pub fn difference_all(
    a: &TriMesh,
    tools: &[TriMesh],
    opts: &BooleanOptions,
) -> Result<BooleanResult, BooleanError> {
    let t0 = Instant::now();
    // The plate's validation runs on one core while the tools are validated, united and indexed on
    // the other; errors are reported in the same order as a sequential run (plate first).
    let (ta, rb) = rayon::join(|| validate(a, Operand::A), || prepare_tools(tools, opts));
    let ta = ta?;
    let prep = rb?;
    let mut timings = BooleanTimings {
        validate_ms: ms(t0) - prep.union_ms,
        tool_union_ms: prep.union_ms,
        ..Default::default()
    };
    let Some((b, tb, bvh_b)) = prep.b else {
        let mesh = a.clone();
        let report = quality_report(&mesh, 0, 0, 0, timings, t0);
        return Ok(BooleanResult { mesh, report });
    };
    let r = core(a, &ta, &b, &tb, bvh_b, &prep.map, BooleanOp::Difference, opts, &mut timings)?;
    Ok(finish(r, timings, t0))
}

/// The tools of [`difference_all`], validated, overlapping ones united, as one mesh of disjoint
/// components with its topology and BVH (`None` when there are no tools).
struct PreparedTools {
    b: Option<(TriMesh, EdgeTopology, Bvh)>,
    map: ToolMap,
    union_ms: f64,
}

fn prepare_tools(tools: &[TriMesh], opts: &BooleanOptions) -> Result<PreparedTools, BooleanError> {
    if tools.iter().any(|t| t.is_empty()) {
        // The first bad tool, in order, names the error.
        for (i, t) in tools.iter().enumerate() {
            validate(t, Operand::Tool(i))?;
        }
    }
    // Cluster tools whose boxes overlap (union–find over the sorted-by-x sweep).
    let boxes: Vec<Aabb> = tools.iter().map(|t| t.bounding_box().unwrap_or(Aabb::EMPTY)).collect();
    let mut uf = UnionFind::new(tools.len());
    let mut order: Vec<usize> = (0..tools.len()).collect();
    order.sort_by(|&i, &j| boxes[i].min.x.total_cmp(&boxes[j].min.x).then(i.cmp(&j)));
    for (k, &i) in order.iter().enumerate() {
        for &j in &order[k + 1..] {
            if boxes[j].min.x > boxes[i].max.x {
                break;
            }
            if boxes[i].intersects(&boxes[j]) {
                uf.union(i, j);
            }
        }
    }
    let mut clusters: Vec<Vec<usize>> = Vec::new();
    let mut cluster_of = vec![usize::MAX; tools.len()];
    for i in 0..tools.len() {
        let r = uf.find(i);
        if cluster_of[r] == usize::MAX {
            cluster_of[r] = clusters.len();
            clusters.push(Vec::new());
        }
        clusters[cluster_of[r]].push(i);
    }
    // Tools that overlap no other need no topology of their own: they are validated all at once
    // as one mesh of disjoint components (the per-tool check runs only to name a bad tool).
    if clusters.iter().all(|c| c.len() == 1) {
        let mut b = TriMesh::default();
        let mut map = ToolMap { first_tri: Vec::new(), names: Vec::new() };
        for c in &clusters {
            map.first_tri.push(b.n_triangles() as u32);
            map.names.push(Operand::Tool(c[0]));
            b.append(&tools[c[0]]);
        }
        if b.is_empty() {
            return Ok(PreparedTools { b: None, map, union_ms: 0.0 });
        }
        let (tb, bvh) = rayon::join(|| validate(&b, Operand::B), || Bvh::build(&b));
        let Ok(tb) = tb else {
            for (i, t) in tools.iter().enumerate() {
                validate(t, Operand::Tool(i))?;
            }
            return Err(BooleanError::Inconsistent {
                operand: Operand::B,
                what: "the tools are valid one by one but not together".into(),
            });
        };
        return Ok(PreparedTools { b: Some((b, tb, bvh)), map, union_ms: 0.0 });
    }
    let topos: Vec<Result<EdgeTopology, BooleanError>> =
        tools.par_iter().enumerate().map(|(i, t)| validate(t, Operand::Tool(i))).collect();
    let mut topos_ok = Vec::with_capacity(tools.len());
    for t in topos {
        topos_ok.push(t?);
    }
    let topos = topos_ok;
    let t1 = Instant::now();
    // Overlapping tools are united one after another; the error names the tool being added.
    let mut united: Vec<(TriMesh, Operand)> = Vec::with_capacity(clusters.len());
    for c in &clusters {
        let mut acc = tools[c[0]].clone();
        for &j in &c[1..] {
            let ta2 = validate(&acc, Operand::Tool(c[0]))?;
            let tm = ToolMap { first_tri: vec![0], names: vec![Operand::Tool(j)] };
            let mut tt = BooleanTimings::default();
            let bvh_j = Bvh::build(&tools[j]);
            let r = core(&acc, &ta2, &tools[j], &topos[j], bvh_j, &tm, BooleanOp::Union, opts, &mut tt)
                .map_err(|e| match e {
                    BooleanError::Degenerate { a_triangle, b_triangle, what, .. } => {
                        BooleanError::Degenerate { operand: Operand::Tool(j), a_triangle, b_triangle, what }
                    }
                    other => other,
                })?;
            acc = r.mesh;
        }
        united.push((acc, Operand::Tool(c[0])));
    }
    // All clusters as one mesh of disjoint components.
    let mut b = TriMesh::default();
    let mut map = ToolMap { first_tri: Vec::new(), names: Vec::new() };
    for (m, name) in &united {
        map.first_tri.push(b.n_triangles() as u32);
        map.names.push(*name);
        b.append(m);
    }
    let union_ms = ms(t1);
    if b.is_empty() {
        return Ok(PreparedTools { b: None, map, union_ms });
    }
    let tb = EdgeTopology::new(&b);
    let bvh = Bvh::build(&b);
    Ok(PreparedTools { b: Some((b, tb, bvh)), map, union_ms })
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

struct CoreOut {
    mesh: TriMesh,
    intersected: usize,
    segments: usize,
    cleaned: usize,
}

fn finish(r: CoreOut, timings: BooleanTimings, t0: Instant) -> BooleanResult {
    let report = quality_report(&r.mesh, r.intersected, r.segments, r.cleaned, timings, t0);
    BooleanResult { mesh: r.mesh, report }
}

fn quality_report(
    mesh: &TriMesh,
    intersected: usize,
    segments: usize,
    cleaned: usize,
    mut timings: BooleanTimings,
    t0: Instant,
) -> BooleanReport {
    let (min_angle_deg, min_edge_mm) = min_angle_edge(mesh);
    timings.total_ms = ms(t0);
    BooleanReport {
        intersected_triangles: intersected,
        intersection_segments: segments,
        cleaned,
        min_angle_deg,
        min_edge_mm,
        triangles: mesh.n_triangles(),
        timings_ms: timings,
    }
}

/// Smallest interior angle (degrees) and shortest edge (mm) over all triangles.
pub fn min_angle_edge(mesh: &TriMesh) -> (f64, f64) {
    // Minima are order-independent, so the parallel reduction gives the sequential answer.
    let (smin, emin) = (0..mesh.n_triangles())
        .into_par_iter()
        .with_min_len(4096)
        .map(|t| {
            let p = mesh.triangle(t);
            tri_quality(&p[0], &p[1], &p[2])
        })
        .reduce(|| (f64::INFINITY, f64::INFINITY), |x, y| (x.0.min(y.0), x.1.min(y.1)));
    (sin_to_deg(smin), emin)
}

/// Degrees of an angle in [0°, 90°] from its sine.
fn sin_to_deg(s: f64) -> f64 {
    if s.is_finite() {
        s.clamp(0.0, 1.0).asin().to_degrees()
    } else {
        f64::INFINITY
    }
}

/// Sine of the smallest angle and the shortest edge (mm) of one triangle. The smallest angle
/// (at most 60°) lies between the two longest edges, so its sine is `|cross| / (l_mid · l_max)`:
/// no trigonometry, and monotone in the angle. NaN for a triangle with a zero-length edge.
#[inline]
fn tri_quality(a: &Point3, b: &Point3, c: &Point3) -> (f64, f64) {
    let (e0, e1) = (b - a, c - b);
    let e2 = a - c;
    let l = [e0.norm(), e1.norm(), e2.norm()];
    let lmin = l[0].min(l[1]).min(l[2]);
    let lmax = l[0].max(l[1]).max(l[2]);
    let lmid = l[0] + l[1] + l[2] - lmin - lmax;
    (e0.cross(&e1).norm() / (lmid * lmax), lmin)
}

/// Checks that `m` is closed, edge-manifold and consistently oriented; returns its topology.
fn validate(m: &TriMesh, operand: Operand) -> Result<EdgeTopology, BooleanError> {
    if m.is_empty() {
        return Err(BooleanError::EmptyInput(operand));
    }
    let topo = EdgeTopology::new(m);
    let mut boundary = 0;
    let mut nonman = 0;
    let mut incons = 0;
    for e in 0..topo.n_edges() {
        match topo.face_count(e) {
            1 => boundary += 1,
            2 => incons += topo.is_inconsistent(e) as usize,
            _ => nonman += 1,
        }
    }
    let rep = topo.index_degenerate_triangles();
    if boundary + nonman + incons + rep > 0 {
        return Err(BooleanError::NotClosed {
            operand,
            boundary_edges: boundary,
            non_manifold_edges: nonman,
            inconsistent_edges: incons,
            repeated_index_triangles: rep,
        });
    }
    Ok(topo)
}

/// Which tool each triangle range of the second operand came from.
struct ToolMap {
    first_tri: Vec<u32>,
    names: Vec<Operand>,
}

impl ToolMap {
    fn name(&self, tri: u32) -> (Operand, u32) {
        let k = self.first_tri.partition_point(|&f| f <= tri).saturating_sub(1);
        (self.names.get(k).copied().unwrap_or(Operand::B), tri - self.first_tri.get(k).copied().unwrap_or(0))
    }
}

struct UnionFind {
    p: Vec<u32>,
}

impl UnionFind {
    fn new(n: usize) -> Self {
        UnionFind { p: (0..n as u32).collect() }
    }
    fn find(&mut self, mut x: usize) -> usize {
        while self.p[x] as usize != x {
            let g = self.p[self.p[x] as usize];
            self.p[x] = g;
            x = g as usize;
        }
        x
    }
    fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            // Smaller root wins: deterministic.
            let (lo, hi) = (ra.min(rb), ra.max(rb));
            self.p[hi] = lo as u32;
        }
    }
}

// ------------------------------------------------------------------------------------------------
// Exact predicates.

#[inline(always)]
fn c3(p: &Point3) -> Coord3D<f64> {
    Coord3D { x: p.x, y: p.y, z: p.z }
}

#[inline(always)]
fn o3v(a: &Point3, b: &Point3, c: &Point3, d: &Point3) -> f64 {
    orient3d(c3(a), c3(b), c3(c), c3(d))
}

#[inline(always)]
fn sgn(v: f64) -> i8 {
    (v > 0.0) as i8 - (v < 0.0) as i8
}

#[inline(always)]
fn o2(a: &[f64; 2], b: &[f64; 2], c: &[f64; 2]) -> f64 {
    orient2d(Coord { x: a[0], y: a[1] }, Coord { x: b[0], y: b[1] }, Coord { x: c[0], y: c[1] })
}

/// A triangle's plane for a conservative floating-point pre-filter of `orient3d`: `n = e1 × e2` and
/// the L1 norms of the edges. For a point `q`, `s = n · (q − p0)` differs from the exact orient3d
/// determinant by less than about `8 ε |e1|₁ |e2|₁ |q − p0|₁` (Shewchuk's error bound for the same
/// expression); the filter only decides where `|s|` exceeds [`tol::BOOLEAN_FILTER_REL`] times that
/// product, orders of magnitude above the bound, so it never contradicts the exact predicate.
struct Plane {
    p0: Point3,
    n: Vector3,
    m: f64,
}

impl Plane {
    fn new(t: &[Point3; 3]) -> Plane {
        let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
        Plane { p0: t[0], n: e1.cross(&e2), m: e1.lp_norm(1) * e2.lp_norm(1) * tol::BOOLEAN_FILTER_REL }
    }

    /// The exact sign of `orient3d(t[0], t[1], t[2], q)` (`t` the triangle this plane was made from):
    /// from the filter where it is certain, else from the exact predicate.
    #[inline]
    fn sign(&self, t: &[Point3; 3], q: &Point3) -> i8 {
        let d = q - self.p0;
        let s = self.n.dot(&d);
        let bound = self.m * (d.x.abs() + d.y.abs() + d.z.abs());
        // orient3d is positive below the plane of a counter-clockwise triangle: the opposite of s.
        if s > bound {
            -1
        } else if s < -bound {
            1
        } else {
            sgn(o3v(&t[0], &t[1], &t[2], q))
        }
    }

    /// Whether all three points are certainly strictly on one side of the plane.
    #[inline]
    fn separates(&self, q: &[Point3; 3]) -> bool {
        let mut pos = 0;
        let mut neg = 0;
        for p in q {
            let d = p - self.p0;
            let s = self.n.dot(&d);
            let bound = self.m * (d.x.abs() + d.y.abs() + d.z.abs());
            if s > bound {
                pos += 1;
            } else if s < -bound {
                neg += 1;
            }
        }
        pos == 3 || neg == 3
    }
}

/// A symbolic intersection point: edge `edge` of mesh `side` (0 = a, 1 = b) crossing face `face` of
/// the other mesh. Ordered for deterministic numbering.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
struct Key {
    side: u8,
    edge: u32,
    face: u32,
}

/// One triangle–triangle intersection segment.
#[derive(Clone, Copy, Debug)]
struct Seg {
    ta: u32,
    tb: u32,
    k: [Key; 2],
}

/// Why a pair is degenerate.
type Degen = &'static str;

/// The intersection segment of triangle `ta` of `a` and `tb` of `b`, decided exactly.
#[allow(clippy::too_many_arguments)]
fn pair_segment(
    plane_a: &Plane,
    plane_b: &Plane,
    pa: &[Point3; 3],
    ea: &[u32; 3],
    pb: &[Point3; 3],
    eb: &[u32; 3],
    ta: u32,
    tb: u32,
) -> Result<Option<[Key; 2]>, Degen> {
    let sb = [plane_a.sign(pa, &pb[0]), plane_a.sign(pa, &pb[1]), plane_a.sign(pa, &pb[2])];
    if (sb[0] > 0 && sb[1] > 0 && sb[2] > 0) || (sb[0] < 0 && sb[1] < 0 && sb[2] < 0) {
        return Ok(None);
    }
    let sa = [plane_b.sign(pb, &pa[0]), plane_b.sign(pb, &pa[1]), plane_b.sign(pb, &pa[2])];
    if (sa[0] > 0 && sa[1] > 0 && sa[2] > 0) || (sa[0] < 0 && sa[1] < 0 && sa[2] < 0) {
        return Ok(None);
    }
    if sa.contains(&0) || sb.contains(&0) {
        // A vertex exactly on the other triangle's plane: harmless when the closed triangles do not
        // meet at all, a degenerate contact otherwise.
        let far = [u32::MAX - 2, u32::MAX - 1, u32::MAX];
        if crate::selfintersect::triangles_intersect(pa, &[0, 1, 2], pb, &far) {
            return Err(if sa == [0, 0, 0] {
                "coplanar overlapping triangles"
            } else {
                "a vertex lies exactly on the other surface"
            });
        }
        return Ok(None);
    }
    let mut keys = [Key { side: 0, edge: 0, face: 0 }; 2];
    let mut n = 0usize;
    for (side, (pe, se, ee, pt, tf)) in [(pa, &sa, ea, pb, tb), (pb, &sb, eb, pa, ta)].into_iter().enumerate()
    {
        for i in 0..3 {
            let j = (i + 1) % 3;
            if se[i] == se[j] {
                continue;
            }
            let s0 = sgn(o3v(&pe[i], &pe[j], &pt[0], &pt[1]));
            let s1 = sgn(o3v(&pe[i], &pe[j], &pt[1], &pt[2]));
            let s2 = sgn(o3v(&pe[i], &pe[j], &pt[2], &pt[0]));
            let pos = s0 > 0 || s1 > 0 || s2 > 0;
            let neg = s0 < 0 || s1 < 0 || s2 < 0;
            if pos && neg {
                continue;
            }
            if s0 == 0 || s1 == 0 || s2 == 0 {
                return Err("an edge passes exactly through an edge or vertex of the other surface");
            }
            if n == 2 {
                return Err("more than two intersection points");
            }
            keys[n] = Key { side: side as u8, edge: ee[i], face: tf };
            n += 1;
        }
    }
    match n {
        0 => Ok(None),
        2 => Ok(Some(keys)),
        _ => Err("an odd number of intersection points"),
    }
}

// ------------------------------------------------------------------------------------------------
// The core boolean.

/// Local vertex of a triangle being split: output vertex id, 2-D position, and which of the
/// triangle's edges it lies on (bit k: edge k from corner k to corner k+1).
#[derive(Clone, Copy)]
struct LVert {
    id: u32,
    xy: [f64; 2],
    on: u8,
}

/// A piece of a split triangle: its triangles (output ids), its seed for classification and its
/// boundary sub-edges on the original triangle's edges.
struct Piece {
    tris: Vec<[u32; 3]>,
    /// Normalised `d · n_F` at a seam edge (negative: inside the other mesh).
    seed: f64,
    /// Sub-edges on original edges: (lo, hi, slot).
    sub: Vec<(u32, u32, u8)>,
}

/// The per-triangle output of the retriangulation.
struct Split {
    pieces: Vec<Piece>,
}

#[allow(clippy::too_many_arguments)]
fn core(
    a: &TriMesh,
    topo_a: &EdgeTopology,
    b: &TriMesh,
    topo_b: &EdgeTopology,
    bvh_b: Bvh,
    tools: &ToolMap,
    op: BooleanOp,
    opts: &BooleanOptions,
    timings: &mut BooleanTimings,
) -> Result<CoreOut, BooleanError> {
    let t_int = Instant::now();
    let tri_a = a.triangles();
    let tri_b = b.triangles();
    let ea = topo_a.triangle_edges();
    let eb = topo_b.triangle_edges();
    let bbox_b = bvh_b.bounds().unwrap_or(Aabb::EMPTY);
    // The box of each tool: most triangles of a are rejected against these few boxes.
    let mut tool_boxes: Vec<Aabb> = Vec::with_capacity(tools.first_tri.len());
    for (k, &f) in tools.first_tri.iter().enumerate() {
        let e = tools.first_tri.get(k + 1).copied().unwrap_or(tri_b.len() as u32);
        let mut bx = Aabb::EMPTY;
        for t in &tri_b[f as usize..e as usize] {
            for &v in t {
                bx.grow(&b.positions()[v as usize]);
            }
        }
        tool_boxes.push(bx);
    }
    // Pairs, per triangle of a, in order (deterministic whatever the thread count).
    // Planes of b's triangles for the floating-point pre-filter (see [`Plane`]).
    let planes_b: Vec<Plane> = (0..tri_b.len()).into_par_iter().map(|t| Plane::new(&b.triangle(t))).collect();
    let per_a: Vec<Result<Vec<Seg>, (u32, u32, Degen)>> = (0..tri_a.len())
        .into_par_iter()
        .with_min_len(256)
        .map_init(Vec::new, |cands: &mut Vec<u32>, ta| {
            let pa = a.triangle(ta);
            let bx = Aabb { min: pa[0].inf(&pa[1]).inf(&pa[2]), max: pa[0].sup(&pa[1]).sup(&pa[2]) };
            let mut out = Vec::new();
            if !bx.intersects(&bbox_b) || !tool_boxes.iter().any(|tb| tb.intersects(&bx)) {
                return Ok(out);
            }
            cands.clear();
            bvh_b.for_each_overlapping(&bx, |tb| cands.push(tb));
            cands.sort_unstable();
            let plane_a = Plane::new(&pa);
            for &tb in cands.iter() {
                let pb = b.triangle(tb as usize);
                if plane_a.separates(&pb) || planes_b[tb as usize].separates(&pa) {
                    continue;
                }
                match pair_segment(
                    &plane_a,
                    &planes_b[tb as usize],
                    &pa,
                    &ea[ta],
                    &pb,
                    &eb[tb as usize],
                    ta as u32,
                    tb,
                ) {
                    Ok(Some(k)) => out.push(Seg { ta: ta as u32, tb, k }),
                    Ok(None) => {}
                    Err(w) => return Err((ta as u32, tb, w)),
                }
            }
            Ok(out)
        })
        .collect();
    let mut segs: Vec<Seg> = Vec::new();
    for r in per_a {
        match r {
            Ok(v) => segs.extend(v),
            Err((ta, tb, what)) => {
                let (operand, local) = tools.name(tb);
                return Err(BooleanError::Degenerate { operand, a_triangle: ta, b_triangle: local, what });
            }
        }
    }
    // Number the symbolic points.
    // Sorted packed keys with their (segment, end) slot; one linear pass numbers them, so no
    // segment end has to search for its point.
    let pack = |k: &Key| ((k.side as u128) << 64) | ((k.edge as u128) << 32) | k.face as u128;
    let mut kk: Vec<(u128, u32)> = segs
        .iter()
        .enumerate()
        .flat_map(|(i, s)| [(pack(&s.k[0]), 2 * i as u32), (pack(&s.k[1]), 2 * i as u32 + 1)])
        .collect();
    kk.par_sort_unstable();
    let mut keys: Vec<Key> = Vec::with_capacity(kk.len() / 2 + 1);
    let mut seg_key = vec![0u32; kk.len()];
    let mut last = None;
    for &(k, slot) in &kk {
        if last != Some(k) {
            last = Some(k);
            keys.push(Key { side: (k >> 64) as u8, edge: (k >> 32) as u32, face: k as u32 });
        }
        seg_key[slot as usize] = keys.len() as u32 - 1;
    }
    let na = a.n_vertices() as u32;
    let nb = b.n_vertices() as u32;
    let base = na + nb;
    // Positions and parameters along their (lo → hi) edge.
    let pts: Vec<(Point3, f64)> = keys
        .par_iter()
        .map(|k| {
            let (em, et, fm, ft) = if k.side == 0 { (a, topo_a, b, tri_b) } else { (b, topo_b, a, tri_a) };
            let [lo, hi] = et.edges()[k.edge as usize];
            let (p0, p1) = (em.positions()[lo as usize], em.positions()[hi as usize]);
            let f = ft[k.face as usize];
            let fp = fm.positions();
            let (f0, f1, f2) = (&fp[f[0] as usize], &fp[f[1] as usize], &fp[f[2] as usize]);
            let d0 = o3v(f0, f1, f2, &p0);
            let d1 = o3v(f0, f1, f2, &p1);
            let t = (d0 / (d0 - d1)).clamp(0.0, 1.0);
            (p0 + (p1 - p0) * t, t)
        })
        .collect();
    timings.intersect_ms += ms(t_int);

    let t_split = Instant::now();
    // Segments per triangle of a (already grouped) and of b.
    let mut by_a: Vec<(u32, u32, u32)> = Vec::new(); // (tri, start, end) into segs
    {
        let mut s = 0;
        while s < segs.len() {
            let mut e = s;
            while e < segs.len() && segs[e].ta == segs[s].ta {
                e += 1;
            }
            by_a.push((segs[s].ta, s as u32, e as u32));
            s = e;
        }
    }
    let mut order_b: Vec<u32> = (0..segs.len() as u32).collect();
    order_b.sort_by_key(|&i| (segs[i as usize].tb, i));
    let mut by_b: Vec<(u32, u32, u32)> = Vec::new(); // (tri, start, end) into order_b
    {
        let mut s = 0;
        while s < order_b.len() {
            let t = segs[order_b[s] as usize].tb;
            let mut e = s;
            while e < order_b.len() && segs[order_b[e] as usize].tb == t {
                e += 1;
            }
            by_b.push((t, s as u32, e as u32));
            s = e;
        }
    }
    let all_order: Vec<u32> = (0..segs.len() as u32).collect();
    let jobs: Vec<(u8, u32, u32, u32)> = by_a
        .iter()
        .map(|&(t, s, e)| (0u8, t, s, e))
        .chain(by_b.iter().map(|&(t, s, e)| (1u8, t, s, e)))
        .collect();
    // (operand, triangle of a, triangle of the tool) of a split job, for error messages.
    let who = |job: (u8, u32, u32, u32)| -> (Operand, u32, u32) {
        let (side, _, s, _) = job;
        let sg = if side == 0 { &segs[s as usize] } else { &segs[order_b[s as usize] as usize] };
        let (operand, local) = tools.name(sg.tb);
        (operand, sg.ta, local)
    };
    let splits: Vec<Result<Split, String>> = jobs
        .par_iter()
        .map_init(
            || (SplitScratch::default(), Vec::new()),
            |(sc, segl): &mut (SplitScratch, Vec<SegRef>), &(side, t, s, e)| {
                let (m, topo, ord, off) =
                    if side == 0 { (a, topo_a, &all_order, 0) } else { (b, topo_b, &order_b, na) };
                let other = if side == 0 { b } else { a };
                let tri = m.triangles()[t as usize];
                let edges = topo.triangle_edges()[t as usize];
                let corners = m.triangle(t as usize);
                segl.clear();
                segl.extend(ord[s as usize..e as usize].iter().map(|&i| {
                    let sg = &segs[i as usize];
                    let ki = [seg_key[2 * i as usize], seg_key[2 * i as usize + 1]];
                    (sg.k, ki, if side == 0 { sg.tb } else { sg.ta })
                }));
                split_triangle(
                    side,
                    [tri[0] + off, tri[1] + off, tri[2] + off],
                    &corners,
                    &edges,
                    segl,
                    &pts,
                    base,
                    other,
                    sc,
                )
            },
        )
        .collect();
    let mut split_of: Vec<Split> = Vec::with_capacity(splits.len());
    for (j, r) in splits.into_iter().enumerate() {
        match r {
            Ok(s) => split_of.push(s),
            Err(what) => {
                let (operand, a_triangle, b_triangle) = who(jobs[j]);
                return Err(BooleanError::Inconsistent {
                    operand,
                    what: format!("{what} (triangle {a_triangle} of A, triangle {b_triangle} of the tool)"),
                });
            }
        }
    }
    timings.split_ms += ms(t_split);

    // Classification: union–find over untouched triangles and pieces, per side.
    let t_cls = Instant::now();
    // b's BVH, for the winding number of a patch of a that never meets b (side 0 only).
    let bvh_cell = std::sync::Mutex::new(Some(bvh_b));
    let bbox_a = a.bounding_box().unwrap_or(Aabb::EMPTY);
    // One side's kept untouched triangles and kept piece triangles; the two sides run at once.
    let classify_side = |side: u8| -> Result<KeptTriangles, BooleanError> {
        let mut out_tris: Vec<[u32; 3]> = Vec::new();
        let mut piece_out: Vec<[u32; 3]> = Vec::new();
        // Built only if a patch never meets the other mesh (b's from the BVH already at hand).
        let mut wn: Option<WindingNumber> = None;
        let (m, topo, jobs_range, off, other) = if side == 0 {
            (a, topo_a, 0..by_a.len(), 0u32, b)
        } else {
            (b, topo_b, by_a.len()..jobs.len(), na, a)
        };
        let nt = m.n_triangles();
        let mut split_idx = vec![u32::MAX; nt];
        let mut piece_base = Vec::with_capacity(jobs_range.len());
        let mut np = 0usize;
        for j in jobs_range.clone() {
            split_idx[jobs[j].1 as usize] = j as u32;
            piece_base.push(nt + np);
            np += split_of[j].pieces.len();
        }
        let mut uf = UnionFind::new(nt + np);
        // Untouched neighbours.
        for e in 0..topo.n_edges() {
            let ts = topo.edge_triangles(e);
            if ts.len() == 2 && split_idx[ts[0] as usize] == u32::MAX && split_idx[ts[1] as usize] == u32::MAX
            {
                uf.union(ts[0] as usize, ts[1] as usize);
            }
        }
        // Pieces: across sub-edges.
        let mut sub_map: HashMap<(u32, u32), usize> = HashMap::new();
        for (k, j) in jobs_range.clone().enumerate() {
            let t = jobs[j].1 as usize;
            for (pi, piece) in split_of[j].pieces.iter().enumerate() {
                let node = piece_base[k] + pi;
                for &(lo, hi, slot) in &piece.sub {
                    let e = topo.triangle_edges()[t][slot as usize] as usize;
                    let ts = topo.edge_triangles(e);
                    let nbr = if ts[0] as usize == t { ts[1] } else { ts[0] } as usize;
                    if split_idx[nbr] == u32::MAX {
                        uf.union(node, nbr);
                    } else if let Some(&o) = sub_map.get(&(lo, hi)) {
                        uf.union(node, o);
                    } else {
                        sub_map.insert((lo, hi), node);
                    }
                }
            }
        }
        // Seeds per root: the most confident one decides; a confident disagreement is an error.
        let mut best = vec![0.0f64; nt + np];
        for (k, j) in jobs_range.clone().enumerate() {
            for (pi, piece) in split_of[j].pieces.iter().enumerate() {
                let r = uf.find(piece_base[k] + pi);
                if piece.seed.abs() > best[r].abs() {
                    best[r] = piece.seed;
                }
            }
        }
        for (k, j) in jobs_range.clone().enumerate() {
            for (pi, piece) in split_of[j].pieces.iter().enumerate() {
                let r = uf.find(piece_base[k] + pi);
                let bv = best[r];
                if bv.abs() < tol::BOOLEAN_SEAM_COS_MIN {
                    let (operand, a_triangle, b_triangle) = who(jobs[j]);
                    return Err(BooleanError::Degenerate {
                        operand,
                        a_triangle,
                        b_triangle,
                        what: "the surfaces meet (nearly) tangentially",
                    });
                }
                if piece.seed.abs() > tol::BOOLEAN_SEAM_COS_MIN && (piece.seed < 0.0) != (bv < 0.0) {
                    let (operand, a_triangle, b_triangle) = who(jobs[j]);
                    return Err(BooleanError::Inconsistent {
                        operand,
                        what: format!(
                            "a surface patch is both inside and outside the other (triangles {a_triangle}, {b_triangle})"
                        ),
                    });
                }
            }
        }
        // Inside flags per root; untouched roots by a winding number.
        // Per root: 1 inside, 0 outside, -1 not known yet (never met the other mesh).
        let mut inside_root: Vec<i8> =
            best.iter().map(|&v| if v != 0.0 { (v < 0.0) as i8 } else { -1 }).collect();
        let keep_inside = match (op, side) {
            (BooleanOp::Union, _) => false,
            (BooleanOp::Intersection, _) => true,
            (BooleanOp::Difference, 0) => false,
            (BooleanOp::Difference, _) => true,
        };
        let flip = op == BooleanOp::Difference && side == 1;
        let obox = if side == 0 { bbox_b } else { bbox_a };
        for (t, &si) in split_idx.iter().enumerate() {
            if si != u32::MAX {
                continue;
            }
            let r = uf.find(t);
            let ins = match inside_root[r] {
                v if v >= 0 => v == 1,
                _ => {
                    let p = m.positions()[m.triangles()[t][0] as usize];
                    let v = if !obox.contains_point(&p) {
                        false
                    } else if side == 0 {
                        let bv = bvh_cell.lock().ok().and_then(|mut g| g.take());
                        let wn = wn.get_or_insert_with(|| match bv {
                            Some(bv) => WindingNumber::from_bvh(bv, &WindingOptions::default()),
                            None => WindingNumber::new(other),
                        });
                        wn.is_inside(&p)
                    } else {
                        wn.get_or_insert_with(|| WindingNumber::new(other)).is_inside(&p)
                    };
                    inside_root[r] = v as i8;
                    v
                }
            };
            if ins == keep_inside {
                let tr = m.triangles()[t];
                let tr = [tr[0] + off, tr[1] + off, tr[2] + off];
                out_tris.push(if flip { [tr[0], tr[2], tr[1]] } else { tr });
            }
        }
        for (k, j) in jobs_range.clone().enumerate() {
            for (pi, piece) in split_of[j].pieces.iter().enumerate() {
                let r = uf.find(piece_base[k] + pi);
                if (inside_root[r] == 1) == keep_inside {
                    for tr in &piece.tris {
                        piece_out.push(if flip { [tr[0], tr[2], tr[1]] } else { *tr });
                    }
                }
            }
        }
        Ok((out_tris, piece_out))
    };
    let (r0, r1) = rayon::join(|| classify_side(0), || classify_side(1));
    let (u0, p0) = r0?;
    let (u1, p1) = r1?;
    // Vertices of the output pieces (see [`check_local`]).
    let mut marked = vec![false; (na + nb) as usize + pts.len()];
    for &v in p0.iter().chain(&p1).flatten() {
        marked[v as usize] = true;
    }
    let mut out_tris: Vec<[u32; 3]> = Vec::with_capacity(u0.len() + p0.len() + u1.len() + p1.len());
    out_tris.extend_from_slice(&u0);
    out_tris.extend_from_slice(&p0);
    out_tris.extend_from_slice(&u1);
    out_tris.extend_from_slice(&p1);
    timings.classify_ms += ms(t_cls);

    let t_asm = Instant::now();
    if out_tris.is_empty() {
        return Err(BooleanError::EmptyResult);
    }
    let mut positions: Vec<Point3> = Vec::with_capacity(base as usize + pts.len());
    positions.extend_from_slice(a.positions());
    positions.extend_from_slice(b.positions());
    positions.extend(pts.iter().map(|p| p.0));
    let mut mesh = TriMesh::from_parts_trusted(positions, out_tris);
    let map = mesh.remove_unreferenced_vertices();
    // Input vertices keep their relative order and come first.
    let n_fixed = map[..base as usize].iter().filter(|&&m| m != u32::MAX).count();
    let mut marks = vec![false; mesh.n_vertices()];
    for (old, &new) in map.iter().enumerate() {
        if new != u32::MAX {
            marks[new as usize] = marked[old];
        }
    }
    timings.assemble_ms += ms(t_asm);
    let t_cl = Instant::now();
    let cleaned = if opts.cleanup { cleanup(&mut mesh, &mut marks, n_fixed, opts) } else { 0 };
    timings.cleanup_ms += ms(t_cl);
    let t_chk = Instant::now();
    let bad = check_local(&mesh, &marks);
    timings.check_ms += ms(t_chk);
    if bad > 0 {
        let operand = segs.first().map(|s| tools.name(s.tb).0).unwrap_or(Operand::B);
        return Err(BooleanError::Inconsistent {
            operand,
            what: format!("{bad} edges of the result are open, non-manifold or inconsistently oriented"),
        });
    }
    let intersected = by_a.len() + by_b.len();
    Ok(CoreOut { mesh, intersected, segments: segs.len(), cleaned })
}

/// The result's closed / edge-manifold / orientation check, restricted to where it can fail.
/// `marked`: every vertex of every output piece of a split triangle and of every triangle the
/// clean-up changed. Returns the number of bad half-edges and repeated-index triangles (0 exactly
/// when the full check of every edge would find none).
///
/// Equivalence with the full check: an edge with no marked endpoint belongs only to output
/// triangles that are unchanged input triangles (a piece or a changed triangle has all its
/// vertices marked). Two input triangles across an unsplit edge share a union–find patch, so
/// both are kept (with the same orientation flip) or both dropped, and no third output triangle
/// has that edge (it would be a piece or a changed triangle, whose vertices are marked). So such an
/// edge is as good as in the valid input. Every edge with a marked endpoint has all its output
/// triangles among those with a marked vertex, which are all checked here: the edge must be used
/// exactly once in each direction.
fn check_local(mesh: &TriMesh, marked: &[bool]) -> usize {
    // Every checked half-edge is filed under one endpoint (the smaller marked one), so both
    // half-edges of an edge land in the same small bucket: a counting sort, no global sort.
    let anchor = |u: u32, v: u32| -> u32 {
        match (marked[u as usize], marked[v as usize]) {
            (true, true) => u.min(v),
            (true, false) => u,
            _ => v,
        }
    };
    let nv = mesh.n_vertices();
    let mut start = vec![0u32; nv + 1];
    let mut bad = 0usize;
    let tris = mesh.triangles();
    let checked = |t: &[u32; 3]| marked[t[0] as usize] || marked[t[1] as usize] || marked[t[2] as usize];
    for t in tris {
        if !checked(t) {
            continue;
        }
        if t[0] == t[1] || t[1] == t[2] || t[2] == t[0] {
            bad += 1;
            continue;
        }
        for k in 0..3 {
            let (u, v) = (t[k], t[(k + 1) % 3]);
            if marked[u as usize] || marked[v as usize] {
                start[anchor(u, v) as usize + 1] += 1;
            }
        }
    }
    for i in 0..nv {
        start[i + 1] += start[i];
    }
    // (other end, whether the half-edge leaves the anchor).
    let mut entries = vec![(0u32, false); start[nv] as usize];
    let mut fill = start.clone();
    for t in tris {
        if !checked(t) || t[0] == t[1] || t[1] == t[2] || t[2] == t[0] {
            continue;
        }
        for k in 0..3 {
            let (u, v) = (t[k], t[(k + 1) % 3]);
            if marked[u as usize] || marked[v as usize] {
                let x = anchor(u, v);
                let e = if x == u { (v, true) } else { (u, false) };
                entries[fill[x as usize] as usize] = e;
                fill[x as usize] += 1;
            }
        }
    }
    // Each edge: exactly one half-edge each way.
    for x in 0..nv {
        let b = &entries[start[x] as usize..start[x + 1] as usize];
        for (i, &(w, out)) in b.iter().enumerate() {
            let same = b.iter().filter(|&&(w2, o2)| w2 == w && o2 == out).count();
            let rev = b.iter().filter(|&&(w2, o2)| w2 == w && o2 != out).count();
            if same != 1 || rev != 1 {
                // Count each bad half-edge once.
                let first = b[..i].iter().all(|&(w2, o2)| !(w2 == w && o2 == out));
                bad += first as usize;
            }
        }
    }
    bad
}

trait ContainsPoint {
    fn contains_point(&self, p: &Point3) -> bool;
}

impl ContainsPoint for Aabb {
    fn contains_point(&self, p: &Point3) -> bool {
        p.x >= self.min.x
            && p.x <= self.max.x
            && p.y >= self.min.y
            && p.y <= self.max.y
            && p.z >= self.min.z
            && p.z <= self.max.z
    }
}

/// 2-D projection of the plane of a triangle with normal `n`, keeping its orientation.
fn projector(n: &Vector3) -> impl Fn(&Point3) -> [f64; 2] {
    let a = [n.x.abs(), n.y.abs(), n.z.abs()];
    let k = if a[0] >= a[1] && a[0] >= a[2] {
        0
    } else if a[1] >= a[2] {
        1
    } else {
        2
    };
    let pos = [n.x, n.y, n.z][k] > 0.0;
    move |p: &Point3| match (k, pos) {
        (0, true) => [p.y, p.z],
        (0, false) => [p.z, p.y],
        (1, true) => [p.z, p.x],
        (1, false) => [p.x, p.z],
        (_, true) => [p.x, p.y],
        (_, false) => [p.y, p.x],
    }
}

/// A segment as [`split_triangle`] sees it: its two keys, their point numbers, the other face.
type SegRef = ([Key; 2], [u32; 2], u32);

/// One side's kept untouched triangles and kept piece triangles (output ids, oriented).
type KeptTriangles = (Vec<[u32; 3]>, Vec<[u32; 3]>);

/// Working memory of [`split_triangle`], reused from one triangle to the next of a thread.
#[derive(Default)]
struct SplitScratch {
    lv: Vec<LVert>,
    pos3: Vec<Point3>,
    local: Vec<(u32, usize)>,
    nbr: Vec<[(usize, u32); 2]>,
    seg_local: Vec<(usize, usize, u32)>,
    edge_pts: [Vec<(f64, usize)>; 3],
    visited: Vec<bool>,
    tris_local: Vec<[usize; 3]>,
    ring: Vec<usize>,
}

/// Splits one triangle along its intersection segments. `segl`: (the two keys, their point
/// numbers, the other face).
#[allow(clippy::too_many_arguments)]
fn split_triangle(
    side: u8,
    ids: [u32; 3],
    corners: &[Point3; 3],
    edges: &[u32; 3],
    segl: &[SegRef],
    pts: &[(Point3, f64)],
    base: u32,
    other: &TriMesh,
    sc: &mut SplitScratch,
) -> Result<Split, String> {
    let n = (corners[1] - corners[0]).cross(&(corners[2] - corners[0]));
    let proj = projector(&n);
    let SplitScratch { lv, pos3, local, nbr, seg_local, edge_pts, visited, tris_local, ring } = sc;
    lv.clear();
    pos3.clear();
    local.clear();
    nbr.clear();
    nbr.resize(3, [(usize::MAX, 0); 2]);
    seg_local.clear();
    for ep in edge_pts.iter_mut() {
        ep.clear();
    }
    for k in 0..3 {
        lv.push(LVert { id: ids[k], xy: proj(&corners[k]), on: (1 << k) | (1 << ((k + 2) % 3)) });
        pos3.push(corners[k]);
    }
    // Local vertices of the segments' points.
    // Output id → local index (a short list: a linear search beats hashing here).
    for &(kp, kis, f) in segl {
        let mut ends = [0usize; 2];
        for (e, k) in kp.iter().enumerate() {
            let ki = kis[e];
            let id = base + ki;
            let found = local.iter().find(|x| x.0 == id).map(|x| x.1);
            let li = found.unwrap_or_else(|| {
                let p = pts[ki as usize].0;
                let mut on = 0u8;
                if k.side == side {
                    for (s, &e) in edges.iter().enumerate() {
                        if e == k.edge {
                            on = 1 << s;
                        }
                    }
                }
                lv.push(LVert { id, xy: proj(&p), on });
                pos3.push(p);
                nbr.push([(usize::MAX, 0); 2]);
                if on != 0 {
                    let s = on.trailing_zeros() as usize;
                    // Parameter along this triangle's edge s (corner s → corner s+1).
                    let t = pts[ki as usize].1;
                    let fwd = ids[s] < ids[(s + 1) % 3];
                    edge_pts[s].push((if fwd { t } else { 1.0 - t }, lv.len() - 1));
                }
                local.push((id, lv.len() - 1));
                lv.len() - 1
            });
            ends[e] = li;
        }
        let (u, v) = (ends[0], ends[1]);
        if u == v {
            return Err("a segment with coincident ends".into());
        }
        for (x, y) in [(u, v), (v, u)] {
            let slot = if nbr[x][0].0 == usize::MAX {
                0
            } else if nbr[x][1].0 == usize::MAX {
                1
            } else {
                return Err("a point with more than two segments".into());
            };
            nbr[x][slot] = (y, f);
        }
        seg_local.push((u, v, f));
    }
    // Boundary cycle.
    let mut boundary: Vec<usize> = Vec::with_capacity(lv.len());
    for (s, ep) in edge_pts.iter_mut().enumerate() {
        boundary.push(s);
        ep.sort_by(|x, y| x.0.total_cmp(&y.0).then(lv[x.1].id.cmp(&lv[y.1].id)));
        boundary.extend(ep.iter().map(|x| x.1));
    }
    for (i, v) in lv.iter().enumerate().skip(3) {
        let deg = (nbr[i][0].0 != usize::MAX) as usize + (nbr[i][1].0 != usize::MAX) as usize;
        if (v.on != 0 && deg != 1) || (v.on == 0 && deg != 2) {
            return Err(format!("intersection point with {deg} segments (on edge: {})", v.on != 0));
        }
    }
    let mut polys: Vec<Vec<usize>> = vec![boundary];
    visited.clear();
    visited.resize(lv.len(), false);
    // Chains from boundary point to boundary point.
    for start in 3..lv.len() {
        if lv[start].on == 0 || visited[start] {
            continue;
        }
        let mut chain = vec![start];
        visited[start] = true;
        let mut prev = start;
        let mut cur = nbr[start][0].0;
        loop {
            chain.push(cur);
            visited[cur] = true;
            if lv[cur].on != 0 {
                break;
            }
            let nx = if nbr[cur][0].0 == prev { nbr[cur][1].0 } else { nbr[cur][0].0 };
            prev = cur;
            cur = nx;
            if chain.len() > lv.len() {
                return Err("a chain does not end".into());
            }
        }
        let (p, q) = (chain[0], chain[chain.len() - 1]);
        let Some(pi) = polys.iter().position(|pl| pl.contains(&p)) else {
            return Err("chain start in no piece".into());
        };
        let pl = std::mem::take(&mut polys[pi]);
        let i = pl.iter().position(|&x| x == p).unwrap_or(0);
        let Some(j) = pl.iter().position(|&x| x == q) else {
            return Err("chain ends in different pieces".into());
        };
        let m = pl.len();
        let mut n1 = Vec::new();
        let mut k = i;
        loop {
            n1.push(pl[k]);
            if k == j {
                break;
            }
            k = (k + 1) % m;
        }
        n1.extend(chain[1..chain.len() - 1].iter().rev());
        let mut n2 = Vec::new();
        let mut k = j;
        loop {
            n2.push(pl[k]);
            if k == i {
                break;
            }
            k = (k + 1) % m;
        }
        n2.extend(chain[1..chain.len() - 1].iter());
        polys[pi] = n1;
        polys.push(n2);
    }
    // Closed loops of interior points: holes, bridged to the piece that contains them.
    let mut loops: Vec<Vec<usize>> = Vec::new();
    for start in 3..lv.len() {
        if visited[start] {
            continue;
        }
        let mut lp = vec![start];
        visited[start] = true;
        let mut prev = start;
        let mut cur = nbr[start][0].0;
        while cur != start {
            lp.push(cur);
            visited[cur] = true;
            let nx = if nbr[cur][0].0 == prev { nbr[cur][1].0 } else { nbr[cur][0].0 };
            prev = cur;
            cur = nx;
            if lp.len() > lv.len() {
                return Err("a loop does not close".into());
            }
        }
        if signed_area(&lp, lv) < 0.0 {
            lp.reverse();
        }
        loops.push(lp);
    }
    loops.sort_by(|x, y| signed_area(y, lv).total_cmp(&signed_area(x, lv)));
    for lp in loops {
        let probe = lv[lp[0]].xy;
        // Innermost containing piece: the smallest-area polygon containing the probe.
        let mut host = usize::MAX;
        let mut host_area = f64::INFINITY;
        for (pi, pl) in polys.iter().enumerate() {
            if point_in_polygon(&probe, pl, lv) {
                let ar = signed_area(pl, lv).abs();
                if ar < host_area {
                    host = pi;
                    host_area = ar;
                }
            }
        }
        if host == usize::MAX {
            return Err("a loop inside no piece".into());
        }
        let pl = std::mem::take(&mut polys[host]);
        let mut hole: Vec<usize> = lp.iter().rev().copied().collect(); // clockwise
        let Some((hi, pj)) = find_bridge(&hole, &pl, lv, &polys) else {
            return Err("no bridge from a loop to its piece".into());
        };
        hole.rotate_left(hi);
        let mut np = Vec::with_capacity(pl.len() + hole.len() + 2);
        np.extend_from_slice(&pl[..=pj]);
        np.extend_from_slice(&hole);
        np.push(hole[0]);
        np.extend_from_slice(&pl[pj..]);
        polys[host] = np;
        polys.push(lp);
    }
    // Triangulate and describe the pieces.
    let seg_face = |u: usize, v: usize| -> Option<u32> {
        seg_local.iter().find(|s| (s.0 == u && s.1 == v) || (s.0 == v && s.1 == u)).map(|s| s.2)
    };
    let nt = n.normalize();
    let mut pieces = Vec::with_capacity(polys.len());
    for pl in &polys {
        tris_local.clear();
        ear_clip(pl, lv, ring, tris_local);
        flip_improve(tris_local, pos3, &|u, v| seg_face(u, v).is_some() || is_sub_edge(lv, u, v));
        let mut seed = 0.0f64;
        let mut sub = Vec::new();
        let m = pl.len();
        for i in 0..m {
            let (u, v) = (pl[i], pl[(i + 1) % m]);
            if let Some(f) = seg_face(u, v) {
                let d = nt.cross(&(pos3[v] - pos3[u]));
                let nf = other.face_normal_scaled(f as usize);
                let den = d.norm() * nf.norm();
                if den > 0.0 {
                    let c = d.dot(&nf) / den;
                    if c.abs() > seed.abs() {
                        seed = c;
                    }
                }
            } else {
                let on = lv[u].on & lv[v].on;
                if on != 0 && u != v {
                    let (x, y) = (lv[u].id, lv[v].id);
                    sub.push((x.min(y), x.max(y), on.trailing_zeros() as u8));
                }
            }
        }
        let tris = tris_local.iter().map(|t| [lv[t[0]].id, lv[t[1]].id, lv[t[2]].id]).collect();
        pieces.push(Piece { tris, seed, sub });
    }
    Ok(Split { pieces })
}

/// Whether `u v` lies along an edge of the original triangle (both on the same edge).
fn is_sub_edge(lv: &[LVert], u: usize, v: usize) -> bool {
    lv[u].on & lv[v].on != 0
}

fn signed_area(pl: &[usize], lv: &[LVert]) -> f64 {
    let m = pl.len();
    let mut a = 0.0;
    for i in 0..m {
        let (p, q) = (lv[pl[i]].xy, lv[pl[(i + 1) % m]].xy);
        a += p[0] * q[1] - p[1] * q[0];
    }
    0.5 * a
}

/// Crossing-number point-in-polygon test (float; bridge edges cancel).
fn point_in_polygon(p: &[f64; 2], pl: &[usize], lv: &[LVert]) -> bool {
    let m = pl.len();
    let mut inside = false;
    for i in 0..m {
        let a = lv[pl[i]].xy;
        let b = lv[pl[(i + 1) % m]].xy;
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if x > p[0] {
                inside = !inside;
            }
        }
    }
    inside
}

/// Whether segments `ab` and `cd` cross properly (shared end points excluded by the caller).
fn segments_cross(a: &[f64; 2], b: &[f64; 2], c: &[f64; 2], d: &[f64; 2]) -> bool {
    let d1 = sgn(o2(c, d, a));
    let d2 = sgn(o2(c, d, b));
    let d3 = sgn(o2(a, b, c));
    let d4 = sgn(o2(a, b, d));
    d1 * d2 <= 0 && d3 * d4 <= 0 && !(d1 == 0 && d2 == 0)
}

/// A bridge (hole vertex index, polygon vertex index) that crosses no edge.
fn find_bridge(hole: &[usize], pl: &[usize], lv: &[LVert], others: &[Vec<usize>]) -> Option<(usize, usize)> {
    let mut cands: Vec<(f64, usize, usize)> = Vec::with_capacity(hole.len() * pl.len());
    for (hi, &h) in hole.iter().enumerate() {
        for (pj, &q) in pl.iter().enumerate() {
            let (a, b) = (lv[h].xy, lv[q].xy);
            cands.push(((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2), hi, pj));
        }
    }
    cands.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
    let crosses = |h: usize, q: usize, ring: &[usize]| -> bool {
        let m = ring.len();
        (0..m).any(|i| {
            let (c, d) = (ring[i], ring[(i + 1) % m]);
            if c == h || d == h || c == q || d == q {
                return false;
            }
            segments_cross(&lv[h].xy, &lv[q].xy, &lv[c].xy, &lv[d].xy)
        })
    };
    for &(_, hi, pj) in &cands {
        let (h, q) = (hole[hi], pl[pj]);
        // The bridge must leave q into the polygon's interior: inside the angle at q.
        let m = pl.len();
        let (qp, qn) = (pl[(pj + m - 1) % m], pl[(pj + 1) % m]);
        if !in_cone(&lv[qp].xy, &lv[q].xy, &lv[qn].xy, &lv[h].xy) {
            continue;
        }
        if crosses(h, q, pl)
            || crosses(h, q, hole)
            || others.iter().any(|o| !o.is_empty() && crosses(h, q, o))
        {
            continue;
        }
        return Some((hi, pj));
    }
    None
}

/// Whether `p` lies strictly inside the interior angle at `b` of a counter-clockwise polygon `a b c`.
fn in_cone(a: &[f64; 2], b: &[f64; 2], c: &[f64; 2], p: &[f64; 2]) -> bool {
    if o2(a, b, c) >= 0.0 {
        // Convex corner: left of both a→b and b→c.
        o2(a, b, p) > 0.0 && o2(b, c, p) > 0.0
    } else {
        // Reflex corner: not in the exterior cone.
        !(o2(a, b, p) <= 0.0 && o2(b, c, p) <= 0.0)
    }
}

/// Ear clipping of a (weakly) simple counter-clockwise polygon; each step takes the valid ear whose
/// smallest angle is largest. Falls back to the most convex corner if numerical trouble leaves no
/// valid ear (topology stays valid either way).
fn ear_clip(pl: &[usize], lv: &[LVert], ring: &mut Vec<usize>, out: &mut Vec<[usize; 3]>) {
    ring.clear();
    ring.extend_from_slice(pl);
    while ring.len() > 3 {
        let m = ring.len();
        let mut best = usize::MAX;
        let mut best_q = f64::NEG_INFINITY;
        let mut convex_best = 0usize;
        let mut convex_q = f64::NEG_INFINITY;
        for i in 0..m {
            let (ip, inx) = ((i + m - 1) % m, (i + 1) % m);
            let (a, b, c) = (ring[ip], ring[i], ring[inx]);
            let (pa, pb, pc) = (lv[a].xy, lv[b].xy, lv[c].xy);
            let o = o2(&pa, &pb, &pc);
            if o > convex_q {
                convex_q = o;
                convex_best = i;
            }
            if o <= 0.0 {
                continue;
            }
            let q = min_sin_2d(&pa, &pb, &pc);
            if q <= best_q {
                continue;
            }
            let blocked = ring.iter().any(|&v| {
                if v == a || v == b || v == c {
                    return false;
                }
                let pv = lv[v].xy;
                o2(&pa, &pb, &pv) >= 0.0 && o2(&pb, &pc, &pv) >= 0.0 && o2(&pc, &pa, &pv) >= 0.0
            });
            if !blocked {
                best = i;
                best_q = q;
            }
        }
        let i = if best == usize::MAX { convex_best } else { best };
        let m = ring.len();
        out.push([ring[(i + m - 1) % m], ring[i], ring[(i + 1) % m]]);
        ring.remove(i);
    }
    if ring.len() == 3 {
        out.push([ring[0], ring[1], ring[2]]);
    }
}

/// Sine of the smallest angle of a 2-D triangle (see [`tri_quality`]).
fn min_sin_2d(a: &[f64; 2], b: &[f64; 2], c: &[f64; 2]) -> f64 {
    let d = |p: &[f64; 2], q: &[f64; 2]| ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
    let l = [d(a, b), d(b, c), d(c, a)];
    let lmin = l[0].min(l[1]).min(l[2]);
    let lmax = l[0].max(l[1]).max(l[2]);
    let lmid = l[0] + l[1] + l[2] - lmin - lmax;
    let cr = ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])).abs();
    cr / (lmid * lmax)
}

/// Angle-improving flips of the interior diagonals of one piece (all in one plane, so a flip never
/// changes the geometry). `fixed(u, v)`: seam or original-edge edges, never flipped.
fn flip_improve(tris: &mut [[usize; 3]], pos: &[Point3], fixed: &dyn Fn(usize, usize) -> bool) {
    if tris.len() < 2 {
        return;
    }
    let q3 = |t: &[usize; 3]| tri_quality(&pos[t[0]], &pos[t[1]], &pos[t[2]]).0;
    for _pass in 0..4 {
        let mut changed = false;
        for i in 0..tris.len() {
            for j in i + 1..tris.len() {
                // Shared edge u→v in i (v→u in j).
                let (ti, tj) = (tris[i], tris[j]);
                let mut found = None;
                for a in 0..3 {
                    let (u, v) = (ti[a], ti[(a + 1) % 3]);
                    for bb in 0..3 {
                        if tj[bb] == v && tj[(bb + 1) % 3] == u {
                            found = Some((a, bb));
                        }
                    }
                }
                let Some((a, bb)) = found else { continue };
                let (u, v) = (ti[a], ti[(a + 1) % 3]);
                if fixed(u, v) {
                    continue;
                }
                let w = ti[(a + 2) % 3];
                let x = tj[(bb + 2) % 3];
                let n1 = [w, u, x];
                let n2 = [x, v, w];
                // Convexity: both new triangles must keep the orientation of the old ones.
                let nrm = (pos[ti[1]] - pos[ti[0]]).cross(&(pos[ti[2]] - pos[ti[0]]));
                let on = |t: &[usize; 3]| (pos[t[1]] - pos[t[0]]).cross(&(pos[t[2]] - pos[t[0]])).dot(&nrm);
                if on(&n1) <= 0.0 || on(&n2) <= 0.0 {
                    continue;
                }
                let old = q3(&ti).min(q3(&tj));
                let new = q3(&n1).min(q3(&n2));
                if new > old + 1e-9 {
                    tris[i] = n1;
                    tris[j] = n2;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
}

/// Local clean-up of the seams: removes triangles below `min_angle_deg` or with an edge below
/// `min_edge_mm`, all of which touch an intersection vertex (the inputs' own triangles are left as
/// they are). Caps (an angle above 120°: an intersection point next to an edge) are removed by
/// flipping their longest edge when the two triangles are nearly coplanar (the flip moves the
/// surface by at most `max_move_mm`; seam creases are never flipped, since that would move it by
/// far more); needles (a short edge) by collapsing the short edge onto one end, moving only an
/// intersection vertex, by at most `max_move_mm`, under the link condition and without turning any
/// triangle over. Returns the number of operations.
fn cleanup(mesh: &mut TriMesh, marked: &mut Vec<bool>, n_fixed: usize, opts: &BooleanOptions) -> usize {
    let (mut pos, mut tris) = std::mem::take(mesh).into_parts();
    let nv = pos.len();
    let sin_min = opts.min_angle_deg.to_radians().sin();
    let bad = |t: &[u32; 3], pos: &[Point3]| {
        let (a, e) = tri_quality(&pos[t[0] as usize], &pos[t[1] as usize], &pos[t[2] as usize]);
        a < sin_min || e < opts.min_edge_mm || a.is_nan()
    };
    let mut cands: Vec<u32> = (0..tris.len() as u32)
        .filter(|&t| {
            let tr = &tris[t as usize];
            tr.iter().any(|&v| v as usize >= n_fixed) && bad(tr, &pos)
        })
        .collect();
    if cands.is_empty() {
        *mesh = TriMesh::from_parts_trusted(pos, tris);
        return 0;
    }
    // Vertex → triangles, for the vertices of the neighbourhood only (others stay empty).
    let mut vt: Vec<Vec<u32>> = vec![Vec::new(); nv];
    // Whether a vertex's fan in `vt` is complete; only such vertices are operated on.
    let mut need = vec![false; nv];
    {
        for &t in &cands {
            for &v in &tris[t as usize] {
                need[v as usize] = true;
            }
        }
        // Two rings: the fans of the candidates' vertices and the fans of their vertices.
        for _ in 0..2 {
            let mut more = need.clone();
            for tr in &tris {
                if tr.iter().any(|&v| need[v as usize]) {
                    for &v in tr {
                        more[v as usize] = true;
                    }
                }
            }
            need = more;
        }
        for (t, tr) in tris.iter().enumerate() {
            for &v in tr {
                if need[v as usize] {
                    vt[v as usize].push(t as u32);
                }
            }
        }
    }
    const DEAD: [u32; 3] = [u32::MAX; 3];
    let mut ops = 0usize;
    // Vertices whose fans hold a triangle changed in this pass: a triangle's quality changes only
    // when its corners change, so only these fans need re-examining.
    let mut touched: Vec<u32> = Vec::new();
    for _pass in 0..6 {
        let mut next: Vec<u32> = Vec::new();
        touched.clear();
        for &t in &cands {
            let tr = tris[t as usize];
            if tr == DEAD || !bad(&tr, &pos) {
                continue;
            }
            let p = |i: usize| pos[tr[i % 3] as usize];
            let l = [(p(1) - p(0)).norm(), (p(2) - p(1)).norm(), (p(0) - p(2)).norm()];
            let s = (0..3).min_by(|&i, &j| l[i].total_cmp(&l[j])).unwrap_or(0);
            let g = (0..3).max_by(|&i, &j| l[i].total_cmp(&l[j])).unwrap_or(0);
            // Largest angle: opposite the longest edge g, at corner g + 2.
            let (u, v) = (p(g + 2) - p(g + 1), p(g) - p(g + 2));
            let big = (-v).cross(&u).norm().atan2((-v).dot(&u)).to_degrees();
            let big = 180.0 - big;
            // Caps are flipped first, needles collapsed first; either falls back on the other.
            let cap = big > 120.0 && l[s] >= opts.min_edge_mm;
            let mut done = cap && try_flip(&mut tris, &mut vt, &pos, &need, marked, &mut touched, t, g, opts);
            done = done
                || try_collapse(
                    &mut tris,
                    &mut vt,
                    &mut pos,
                    &need,
                    marked,
                    &mut touched,
                    t,
                    s,
                    n_fixed,
                    opts,
                );
            done =
                done || (!cap && try_flip(&mut tris, &mut vt, &pos, &need, marked, &mut touched, t, g, opts));
            // Last resort: collapse one of the two longer edges (shorter first). A needle whose short
            // edge ends at an input vertex, with the seam along its long edges, is removed by
            // sliding its seam vertex along the seam (the plate designer's countersink rims).
            if !done {
                let mut rest: Vec<usize> = (0..3).filter(|&k| k != s).collect();
                rest.sort_by(|&i, &j| l[i].total_cmp(&l[j]).then(i.cmp(&j)));
                for k in rest {
                    if try_collapse(
                        &mut tris,
                        &mut vt,
                        &mut pos,
                        &need,
                        marked,
                        &mut touched,
                        t,
                        k,
                        n_fixed,
                        opts,
                    ) {
                        done = true;
                        break;
                    }
                }
            }
            if done {
                ops += 1;
            }
            next.push(t);
        }
        // Triangles changed by the operations are re-examined through their vertices.
        let mut again: Vec<u32> = Vec::new();
        for &t in &next {
            let tr = tris[t as usize];
            if tr != DEAD && bad(&tr, &pos) {
                again.push(t);
            }
        }
        touched.sort_unstable();
        touched.dedup();
        for &x in &touched {
            for &t in &vt[x as usize] {
                let tr = tris[t as usize];
                if tr != DEAD && tr.iter().any(|&x| x as usize >= n_fixed) && bad(&tr, &pos) {
                    again.push(t);
                }
            }
        }
        again.sort_unstable();
        again.dedup();
        if again.is_empty() {
            break;
        }
        cands = again;
    }
    tris.retain(|t| *t != DEAD);
    let mut m = TriMesh::from_parts_trusted(pos, tris);
    let map = m.remove_unreferenced_vertices();
    let mut marks = vec![false; m.n_vertices()];
    for (old, &new) in map.iter().enumerate() {
        if new != u32::MAX {
            marks[new as usize] = marked[old];
        }
    }
    *marked = marks;
    *mesh = m;
    ops
}

fn tri_normal(pos: &[Point3], t: &[u32; 3]) -> Vector3 {
    (pos[t[1] as usize] - pos[t[0] as usize]).cross(&(pos[t[2] as usize] - pos[t[0] as usize]))
}

fn min_sin_of(pos: &[Point3], t: &[u32; 3]) -> f64 {
    tri_quality(&pos[t[0] as usize], &pos[t[1] as usize], &pos[t[2] as usize]).0
}

/// Flips edge `k` of triangle `t` (see [`cleanup`]).
#[allow(clippy::too_many_arguments)]
fn try_flip(
    tris: &mut [[u32; 3]],
    vt: &mut [Vec<u32>],
    pos: &[Point3],
    complete: &[bool],
    marked: &mut [bool],
    touched: &mut Vec<u32>,
    t: u32,
    k: usize,
    opts: &BooleanOptions,
) -> bool {
    let tr = tris[t as usize];
    let (u, v, p) = (tr[k], tr[(k + 1) % 3], tr[(k + 2) % 3]);
    if !(complete[u as usize] && complete[v as usize] && complete[p as usize]) {
        return false;
    }
    let mut other = None;
    for &t2 in &vt[u as usize] {
        if t2 == t {
            continue;
        }
        let o = tris[t2 as usize];
        for i in 0..3 {
            if o[i] == v && o[(i + 1) % 3] == u {
                if other.is_some() {
                    return false;
                }
                other = Some((t2, o[(i + 2) % 3]));
            }
        }
    }
    let Some((t2, w)) = other else { return false };
    if !complete[w as usize] || w == p || vt[p as usize].iter().any(|&x| tris[x as usize].contains(&w)) {
        return false;
    }
    let n1 = [p, u, w];
    let n2 = [w, v, p];
    let (na, nb) = (tri_normal(pos, &tr), tri_normal(pos, &tris[t2 as usize]));
    let nsum = na + nb;
    let (m1, m2) = (tri_normal(pos, &n1), tri_normal(pos, &n2));
    // Both new triangles must lie flat on the larger old one (a flip across a crease would fold).
    let big = if na.norm() >= nb.norm() { na } else { nb };
    let flat = |x: &Vector3, y: &Vector3| x.dot(y) > tol::BOOLEAN_FLAT_COS * x.norm() * y.norm();
    if m1.dot(&nsum) <= 0.0 || m2.dot(&nsum) <= 0.0 || !flat(&m1, &m2) || !flat(&m1, &big) || !flat(&m2, &big)
    {
        return false;
    }
    // How far the flip moves the surface: volume of the tetrahedron over the quad's area.
    let det = (pos[v as usize] - pos[u as usize])
        .cross(&(pos[p as usize] - pos[u as usize]))
        .dot(&(pos[w as usize] - pos[u as usize]));
    let dev = det.abs() / (na.norm() + nb.norm()).max(f64::MIN_POSITIVE);
    if dev > opts.max_move_mm {
        return false;
    }
    let old = min_sin_of(pos, &tr).min(min_sin_of(pos, &tris[t2 as usize]));
    let new = min_sin_of(pos, &n1).min(min_sin_of(pos, &n2));
    if new <= old {
        return false;
    }
    tris[t as usize] = n1;
    tris[t2 as usize] = n2;
    for x in [u, v, p, w] {
        marked[x as usize] = true;
        touched.push(x);
    }
    // u loses t2, v loses t, p gains t2, w gains t.
    vt[u as usize].retain(|&x| x != t2);
    vt[v as usize].retain(|&x| x != t);
    vt[p as usize].push(t2);
    vt[w as usize].push(t);
    true
}

/// Collapses edge `k` of triangle `t`, moving an intersection vertex onto the other end (see
/// [`cleanup`]).
#[allow(clippy::too_many_arguments)]
fn try_collapse(
    tris: &mut [[u32; 3]],
    vt: &mut [Vec<u32>],
    pos: &mut [Point3],
    complete: &[bool],
    marked: &mut [bool],
    touched: &mut Vec<u32>,
    t: u32,
    k: usize,
    n_fixed: usize,
    opts: &BooleanOptions,
) -> bool {
    let tr = tris[t as usize];
    let (a, b) = (tr[k], tr[(k + 1) % 3]);
    if !complete[a as usize] || !complete[b as usize] {
        return false;
    }
    if (pos[a as usize] - pos[b as usize]).norm() > opts.max_collapse_mm {
        return false;
    }
    let worst = min_sin_of(pos, &tr);
    // The direction that moves the surface least.
    let mut choice: Option<(f64, u32, u32)> = None;
    for (u, v) in [(a, b), (b, a)] {
        if (u as usize) < n_fixed {
            continue;
        }
        if let Some(dev) = collapse_dev(tris, vt, pos, u, v, worst, opts.min_angle_deg.to_radians().sin()) {
            if dev <= opts.max_move_mm && choice.is_none_or(|c| dev < c.0) {
                choice = Some((dev, u, v));
            }
        }
    }
    if let Some((_, u, v)) = choice {
        {
            let fan: Vec<u32> = vt[u as usize].clone();
            for &x in &fan {
                let o = &mut tris[x as usize];
                for &y in o.iter() {
                    marked[y as usize] = true;
                    touched.push(y);
                }
                if o.contains(&v) {
                    for &y in o.iter() {
                        if y != u && y != v {
                            vt[y as usize].retain(|&z| z != x);
                        }
                    }
                    vt[v as usize].retain(|&z| z != x);
                    *o = [u32::MAX; 3];
                } else {
                    for y in o.iter_mut() {
                        if *y == u {
                            *y = v;
                        }
                    }
                    vt[v as usize].push(x);
                }
            }
            vt[u as usize].clear();
            pos[u as usize] = pos[v as usize];
            return true;
        }
    }
    false
}

/// Whether collapsing `u` onto `v` is allowed (link condition, no triangle turned over or made worse
/// than `worst` (a sine) below the minimum angle), and if so how far it moves the surface (mm).
#[allow(clippy::too_many_arguments)]
fn collapse_dev(
    tris: &[[u32; 3]],
    vt: &[Vec<u32>],
    pos: &[Point3],
    u: u32,
    v: u32,
    worst: f64,
    sin_min: f64,
) -> Option<f64> {
    if vt[u as usize].is_empty() || vt[v as usize].is_empty() {
        return None;
    }
    // Link condition: the common neighbours of u and v are exactly the two apexes of edge uv.
    let nbrs = |x: u32| -> Vec<u32> {
        let mut n: Vec<u32> =
            vt[x as usize].iter().flat_map(|&t| tris[t as usize]).filter(|&y| y != x).collect();
        n.sort_unstable();
        n.dedup();
        n
    };
    let (nu, nv) = (nbrs(u), nbrs(v));
    let common = nu.iter().filter(|x| nv.binary_search(x).is_ok()).count();
    let shared = vt[u as usize].iter().filter(|&&t| tris[t as usize].contains(&v)).count();
    if shared != 2 || common != 2 {
        return None;
    }
    let pv = pos[v as usize];
    let pu = pos[u as usize];
    // How far the surface moves at u: the largest distance of v from the planes of u's old faces.
    let mut dev = 0.0f64;
    for &x in &vt[u as usize] {
        let o = tris[x as usize];
        if o.contains(&v) {
            continue;
        }
        let n_old = tri_normal(pos, &o);
        let moved = o.map(|y| if y == u { v } else { y });
        let pm = |i: usize| if moved[i] == v { pv } else { pos[moved[i] as usize] };
        let n_new = (pm(1) - pm(0)).cross(&(pm(2) - pm(0)));
        // Not turned over, and not rotated by more than 60° (tiny fan triangles at a crease do
        // rotate when a sub-micrometre edge goes; the plane-distance bound below limits the move).
        if n_new.dot(&n_old) <= 0.5 * n_new.norm() * n_old.norm() {
            return None;
        }
        let q = tri_quality(&pm(0), &pm(1), &pm(2)).0;
        if q.is_nan() || (q <= worst && q < sin_min) {
            return None;
        }
        // The old face's plane, displaced at the moved corner.
        let nn = n_old.norm();
        if nn > 0.0 {
            dev = dev.max((pv - pu).dot(&n_old).abs() / nn);
        }
    }
    Some(dev)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filter_sign_agrees_with_orient3d() {
        let t = [Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 0.0, 0.0), Point3::new(0.0, 1.0, 0.0)];
        let pl = Plane::new(&t);
        for q in [Point3::new(0.2, 0.3, 1.0), Point3::new(0.2, 0.3, -1.0), Point3::new(5.0, -3.0, 1e-300)] {
            assert_eq!(pl.sign(&t, &q), sgn(o3v(&t[0], &t[1], &t[2], &q)), "{q:?}");
        }
        // A point exactly on the plane falls through to the exact predicate.
        assert_eq!(pl.sign(&t, &Point3::new(0.7, 0.1, 0.0)), 0);
    }
}
