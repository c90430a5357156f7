//! Boundary representation from untrimmed NURBS patches: sewing patches into a closed shell.
//!
//! Method: topological sewing of a quad-patch network (Mäntylä, *An Introduction to Solid
//! Modeling*, 1988, ch. 3 and 10): every patch contributes its four boundary curves
//! ([`NurbsSurface::boundary_curve`], counter-clockwise in `(u, v)`); corners within the tolerance
//! merge into vertices; two sides whose curves coincide (same degree, control points within the
//! tolerance, same normalised knots and weights, in either direction) become one edge. A closed,
//! oriented 2-manifold then has every edge used by exactly two faces in opposite directions. The
//! outward orientation is checked with the signed volume `V = ⅓ ∮ x · n dA` (divergence theorem,
//! Gauss–Legendre quadrature on every knot span): positive when every patch's `S_u × S_v` points out
//! of the solid.
//!
//! Coordinates are those of the patches (patient LPS mm for bone surfaces). Patches are untrimmed
//! and four-sided; a side that collapses to a point (a pole) is rejected, as are open shells,
//! mismatched edges, non-manifold edges (three or more faces), inconsistent orientation and several
//! disconnected shells in one call. Not checked: self-intersection, and whether the faces around a
//! vertex form a single fan.

use crate::nurbs::fair::gauss_legendre;
use crate::nurbs::NurbsSurface;
use crate::{NurbsCurve, SplineError};
use jawcad_core::tol::{SEW_PARAM_REL, SEW_TOL_MM, SHELL_VOLUME_REL};
use jawcad_core::Point3;
use std::collections::{BTreeMap, HashMap};

/// What to do when the sewn shell's patches all point inwards (negative signed volume).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum OrientationPolicy {
    /// Mark every face as reversed (`same_sense = false`), so that writers emit outward faces; the
    /// surfaces themselves keep their parametrisation. Reported in [`SewReport::flipped`].
    FlipToOutward,
    /// Refuse an inward shell with [`SplineError::InvalidBrep`].
    RequireOutward,
}

/// Options of [`sew_patches`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SewOptions {
    /// Largest distance (mm) between matching control points of two patch sides, and between two
    /// corners that become one vertex. Default [`SEW_TOL_MM`].
    pub tolerance_mm: f64,
    /// What to do with an inward shell. Default [`OrientationPolicy::FlipToOutward`].
    pub orientation: OrientationPolicy,
}

impl Default for SewOptions {
    fn default() -> Self {
        Self { tolerance_mm: SEW_TOL_MM, orientation: OrientationPolicy::FlipToOutward }
    }
}

/// A vertex of the shell: a merged patch corner.
#[derive(Debug, Clone, PartialEq)]
pub struct Vertex {
    point: Point3,
}

impl Vertex {
    /// Position (mm), the first patch corner (in patch and side order) of its merged group.
    pub fn point(&self) -> Point3 {
        self.point
    }
}

/// One use of an edge by a face: the face's boundary side and its direction along the edge curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct EdgeUse {
    /// Face index (the patch's index in the input).
    pub face: usize,
    /// Side of the face's domain (0: v = v0, 1: u = u1, 2: v = v1, 3: u = u0).
    pub side: usize,
    /// Whether the side, run counter-clockwise in `(u, v)`, goes along the edge curve's direction.
    pub forward: bool,
}

/// An edge: one curve shared by exactly two faces.
#[derive(Debug, Clone, PartialEq)]
pub struct Edge {
    curve: NurbsCurve,
    start: usize,
    end: usize,
    uses: [EdgeUse; 2],
}

impl Edge {
    /// The edge curve (the boundary curve of its first use, running from [`Self::start`] to
    /// [`Self::end`]).
    pub fn curve(&self) -> &NurbsCurve {
        &self.curve
    }
    /// Index of the start vertex.
    pub fn start(&self) -> usize {
        self.start
    }
    /// Index of the end vertex.
    pub fn end(&self) -> usize {
        self.end
    }
    /// The two uses: `uses()[0]` runs forward, `uses()[1]` backward.
    pub fn uses(&self) -> &[EdgeUse; 2] {
        &self.uses
    }
}

/// An edge as used by one face's loop, with its direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct OrientedEdge {
    /// Edge index.
    pub edge: usize,
    /// Whether the loop runs along the edge curve's direction.
    pub forward: bool,
}

/// A face: an untrimmed NURBS patch bounded by one loop of four edges.
#[derive(Debug, Clone, PartialEq)]
pub struct Face {
    surface: NurbsSurface,
    sides: [OrientedEdge; 4],
    same_sense: bool,
}

impl Face {
    /// The underlying surface, as given.
    pub fn surface(&self) -> &NurbsSurface {
        &self.surface
    }
    /// The edges of sides 0..=3, counter-clockwise in `(u, v)`.
    pub fn sides(&self) -> &[OrientedEdge; 4] {
        &self.sides
    }
    /// Whether the outward normal is the surface's `S_u × S_v` (false after a flip).
    pub fn same_sense(&self) -> bool {
        self.same_sense
    }
    /// The outer loop, counter-clockwise about the outward normal (the face on the left): the sides
    /// in order when [`Self::same_sense`], otherwise reversed in order and direction.
    pub fn outer_loop(&self) -> [OrientedEdge; 4] {
        if self.same_sense {
            self.sides
        } else {
            let s = self.sides;
            let r = |e: OrientedEdge| OrientedEdge { edge: e.edge, forward: !e.forward };
            [r(s[3]), r(s[2]), r(s[1]), r(s[0])]
        }
    }
}

/// What the sewing found.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SewReport {
    /// Number of faces (patches).
    pub faces: usize,
    /// Number of edges.
    pub edges: usize,
    /// Number of vertices.
    pub vertices: usize,
    /// Euler characteristic `V − E + F` (2 for a sphere-like shell).
    pub euler_characteristic: i64,
    /// Genus `(2 − χ) / 2` of the closed surface.
    pub genus: i64,
    /// Signed volume (mm³) of the patches as given (`S_u × S_v` taken as the outward normal).
    pub signed_volume_mm3: f64,
    /// Whether the faces were marked reversed because the signed volume was negative.
    pub flipped: bool,
    /// Largest distance (mm) between matched control points of two sides sewn into one edge.
    pub max_edge_gap_mm: f64,
    /// Largest distance (mm) between two corners merged into one vertex.
    pub max_corner_gap_mm: f64,
    /// The tolerance (mm) used.
    pub tolerance_mm: f64,
}

/// A closed, oriented shell of NURBS faces (read-only; built by [`sew_patches`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Shell {
    vertices: Vec<Vertex>,
    edges: Vec<Edge>,
    faces: Vec<Face>,
    report: SewReport,
}

impl Shell {
    /// Vertices.
    pub fn vertices(&self) -> &[Vertex] {
        &self.vertices
    }
    /// Edges.
    pub fn edges(&self) -> &[Edge] {
        &self.edges
    }
    /// Faces, in the order of the input patches.
    pub fn faces(&self) -> &[Face] {
        &self.faces
    }
    /// What the sewing found.
    pub fn report(&self) -> &SewReport {
        &self.report
    }
    /// The enclosed volume (mm³), positive (outward orientation).
    pub fn volume_mm3(&self) -> f64 {
        self.report.signed_volume_mm3.abs()
    }
    /// The tolerance (mm) the shell was sewn with.
    pub fn tolerance_mm(&self) -> f64 {
        self.report.tolerance_mm
    }
}

/// One solid of an exported file: a closed shell with a name (`"cortical"`) and a material name
/// (`"cortical bone"`, from the CT manifest).
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Name of the solid (written as the STEP solid's and product's name, the IGES name property).
    pub name: String,
    /// Material name, if known.
    pub material: Option<String>,
    /// The closed shell.
    pub shell: Shell,
}

/// A side's data during sewing.
struct Side {
    curve: NurbsCurve,
    start: usize,
    end: usize,
}

fn bad(msg: String) -> SplineError {
    SplineError::InvalidBrep(msg)
}

fn side_name(face: usize, side: usize) -> String {
    let what = ["v = v0", "u = u1", "v = v1", "u = u0"][side];
    format!("patch {face} side {side} ({what})")
}

/// Compares two boundary curves: `Ok(max control-point distance)` when degree, control count,
/// normalised knots and normalised weights agree (`b` taken backwards when `reversed`), else
/// `Err(reason)`.
fn curve_deviation(a: &NurbsCurve, b: &NurbsCurve, reversed: bool) -> Result<f64, String> {
    if a.degree() != b.degree() {
        return Err(format!("degrees {} and {} differ", a.degree(), b.degree()));
    }
    let n = a.control_points().len();
    if n != b.control_points().len() {
        return Err(format!("{} and {} control points", n, b.control_points().len()));
    }
    let norm = |c: &NurbsCurve| -> Vec<f64> {
        let (t0, t1) = c.domain();
        c.knots().iter().map(|k| (k - t0) / (t1 - t0)).collect()
    };
    let (ka, mut kb) = (norm(a), norm(b));
    if reversed {
        kb = kb.iter().rev().map(|k| 1.0 - k).collect();
    }
    if let Some(i) = (0..ka.len()).find(|&i| (ka[i] - kb[i]).abs() > SEW_PARAM_REL) {
        return Err(format!("normalised knot {i} differs ({} vs {})", ka[i], kb[i]));
    }
    let wmax = |c: &NurbsCurve| c.weights().iter().fold(0.0f64, |m, &w| m.max(w));
    let (wa, wb) = (wmax(a), wmax(b));
    let mut dev = 0.0f64;
    for i in 0..n {
        let j = if reversed { n - 1 - i } else { i };
        let (w1, w2) = (a.weights()[i] / wa, b.weights()[j] / wb);
        if (w1 - w2).abs() > SEW_PARAM_REL {
            return Err(format!("normalised weight {i} differs ({w1} vs {w2})"));
        }
        dev = dev.max((a.control_points()[i] - b.control_points()[j]).norm());
    }
    Ok(dev)
}

/// Union–find root with path halving.
fn root(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Merges points within `tol` (transitively) by a spatial hash of cell size `tol`. Returns the
/// vertex index of every point (vertices numbered by first appearance), the vertex positions (first
/// point of each group) and the largest distance between merged points and their vertex.
fn merge_points(points: &[Point3], tol: f64) -> (Vec<usize>, Vec<Point3>, f64) {
    let cell = |p: &Point3| -> [i64; 3] {
        [(p.x / tol).floor() as i64, (p.y / tol).floor() as i64, (p.z / tol).floor() as i64]
    };
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    let mut parent: Vec<usize> = (0..points.len()).collect();
    for (i, p) in points.iter().enumerate() {
        let c = cell(p);
        for dx in -1..=1i64 {
            for dy in -1..=1i64 {
                for dz in -1..=1i64 {
                    let key = [c[0].saturating_add(dx), c[1].saturating_add(dy), c[2].saturating_add(dz)];
                    if let Some(list) = grid.get(&key) {
                        for &j in list {
                            if (points[j] - p).norm() <= tol {
                                let (ri, rj) = (root(&mut parent, i), root(&mut parent, j));
                                // Keep the smaller index as the root: deterministic, first appearance.
                                if ri != rj {
                                    let (lo, hi) = if ri < rj { (ri, rj) } else { (rj, ri) };
                                    parent[hi] = lo;
                                }
                            }
                        }
                    }
                }
            }
        }
        grid.entry(c).or_default().push(i);
    }
    let mut id_of_root = vec![usize::MAX; points.len()];
    let mut ids = vec![0usize; points.len()];
    let mut verts = Vec::new();
    let mut gap = 0.0f64;
    for i in 0..points.len() {
        let r = root(&mut parent, i);
        if id_of_root[r] == usize::MAX {
            id_of_root[r] = verts.len();
            verts.push(points[r]);
        }
        ids[i] = id_of_root[r];
        gap = gap.max((points[i] - verts[ids[i]]).norm());
    }
    (ids, verts, gap)
}

/// `⅓ ∫∫ S · (S_u × S_v) du dv` over the surface's domain: its contribution to the signed volume of
/// a closed shell (divergence theorem), with Gauss–Legendre quadrature on every non-empty knot span
/// (exact for polynomial patches).
pub(crate) fn patch_volume(s: &NurbsSurface) -> f64 {
    let (p, q) = s.degrees();
    let extra = if s.is_rational() { 4 } else { 1 };
    let n = 3 * p.max(q) / 2 + extra;
    let (gx, gw) = gauss_legendre(n);
    let gl: Vec<(f64, f64)> = gx.into_iter().zip(gw).collect();
    let spans = |k: &[f64], d: usize, c: usize| -> Vec<(f64, f64)> {
        (d..c).filter(|&i| k[i + 1] > k[i]).map(|i| (k[i], k[i + 1])).collect()
    };
    let su = spans(s.knots_u(), p, s.count_u());
    let sv = spans(s.knots_v(), q, s.count_v());
    let mut total = 0.0;
    for &(a0, a1) in &su {
        for &(b0, b1) in &sv {
            let (hu, hv) = (0.5 * (a1 - a0), 0.5 * (b1 - b0));
            let mut acc = 0.0;
            for &(xu, wu) in &gl {
                for &(xv, wv) in &gl {
                    let d = s.derivatives(a0 + hu * (xu + 1.0), b0 + hv * (xv + 1.0), 1);
                    acc += wu * wv * d[0][0].dot(&d[1][0].cross(&d[0][1]));
                }
            }
            total += acc * hu * hv;
        }
    }
    total / 3.0
}

/// Sews untrimmed NURBS patches into one closed, oriented shell.
///
/// Every patch's four sides ([`NurbsSurface::boundary_curve`]) must each coincide with exactly one
/// side of another patch (or another side of the same patch: a seam), run the opposite way; corners
/// within `opts.tolerance_mm` become one vertex. The patches' `S_u × S_v` is taken as the outward
/// normal; the signed volume checks it and `opts.orientation` says what to do with an inward shell.
///
/// Errors ([`SplineError::InvalidBrep`], naming the patch and side): no patches, a side that
/// collapses to a point, a side with no neighbour (open shell), sides that share corners but whose
/// curves differ (mismatched edge), an edge used by three or more sides, two sides run the same way
/// (inconsistent orientation), several separate shells, a shell enclosing no volume, an inward shell
/// under [`OrientationPolicy::RequireOutward`]; [`SplineError::CadExport`] for a tolerance that is
/// not positive and finite.
pub fn sew_patches(patches: Vec<NurbsSurface>, opts: &SewOptions) -> Result<Shell, SplineError> {
    let tol = opts.tolerance_mm;
    if !(tol.is_finite() && tol > 0.0) {
        return Err(SplineError::CadExport(format!(
            "sewing tolerance must be positive and finite, got {tol} mm"
        )));
    }
    if patches.is_empty() {
        return Err(bad("no patches to sew".into()));
    }
    // Sides and their end points.
    let mut curves = Vec::with_capacity(4 * patches.len());
    let mut ends = Vec::with_capacity(8 * patches.len());
    for (f, s) in patches.iter().enumerate() {
        for side in 0..4 {
            let c = s.boundary_curve(side);
            let cp = c.control_points();
            let span = cp.iter().map(|p| (p - cp[0]).norm()).fold(0.0f64, f64::max);
            if span <= tol {
                return Err(bad(format!(
                    "{} collapses to a point at ({:.6}, {:.6}, {:.6}); degenerate sides (poles) are not supported",
                    side_name(f, side),
                    cp[0].x,
                    cp[0].y,
                    cp[0].z
                )));
            }
            let (t0, t1) = c.domain();
            ends.push(c.point(t0));
            ends.push(c.point(t1));
            curves.push(c);
        }
    }
    let (vid, vpos, max_corner_gap) = merge_points(&ends, tol);
    let sides: Vec<Side> = curves
        .into_iter()
        .enumerate()
        .map(|(k, curve)| Side { curve, start: vid[2 * k], end: vid[2 * k + 1] })
        .collect();
    // Group sides by their unordered pair of end vertices.
    let mut groups: BTreeMap<(usize, usize), Vec<usize>> = BTreeMap::new();
    for (k, s) in sides.iter().enumerate() {
        groups.entry((s.start.min(s.end), s.start.max(s.end))).or_default().push(k);
    }
    let mut edge_of = vec![usize::MAX; sides.len()];
    let mut edges: Vec<Edge> = Vec::new();
    let mut max_edge_gap = 0.0f64;
    for k in 0..sides.len() {
        if edge_of[k] != usize::MAX {
            continue;
        }
        let s = &sides[k];
        let group = &groups[&(s.start.min(s.end), s.start.max(s.end))];
        // Every side of the group whose curve coincides with this one, either way.
        let mut matches: Vec<(usize, bool, f64)> = Vec::new();
        let mut closest: Option<(usize, String)> = None;
        for &c in group {
            if c == k {
                continue;
            }
            let other = &sides[c];
            for reversed in [true, false] {
                let ends_fit = if reversed {
                    other.start == s.end && other.end == s.start
                } else {
                    other.start == s.start && other.end == s.end
                };
                if !ends_fit {
                    continue;
                }
                match curve_deviation(&s.curve, &other.curve, reversed) {
                    Ok(d) if d <= tol => {
                        matches.push((c, reversed, d));
                        break;
                    }
                    Ok(d) => {
                        if closest.is_none() {
                            closest = Some((c, format!("control points differ by up to {d:.3e} mm")));
                        }
                    }
                    Err(reason) => {
                        if closest.is_none() {
                            closest = Some((c, reason));
                        }
                    }
                }
            }
        }
        let (f, side) = (k / 4, k % 4);
        match matches.len() {
            0 => {
                return Err(bad(match closest {
                    Some((c, why)) => format!(
                        "mismatched edge: {} and {} share their end points but not their curve: {why} (tolerance {tol:e} mm)",
                        side_name(f, side),
                        side_name(c / 4, c % 4)
                    ),
                    None => {
                        let (a, b) = (vpos[s.start], vpos[s.end]);
                        format!(
                            "open shell: {} from ({:.6}, {:.6}, {:.6}) to ({:.6}, {:.6}, {:.6}) has no neighbour",
                            side_name(f, side),
                            a.x,
                            a.y,
                            a.z,
                            b.x,
                            b.y,
                            b.z
                        )
                    }
                }));
            }
            1 => {}
            _ => {
                let names: Vec<String> = std::iter::once(k)
                    .chain(matches.iter().map(|m| m.0))
                    .map(|c| side_name(c / 4, c % 4))
                    .collect();
                return Err(bad(format!(
                    "non-manifold edge: {} sides share one curve: {}",
                    names.len(),
                    names.join(", ")
                )));
            }
        }
        let (c, reversed, d) = matches[0];
        if edge_of[c] != usize::MAX {
            let e = &edges[edge_of[c]];
            let names =
                [k, c, 4 * e.uses[0].face + e.uses[0].side].map(|x| side_name(x / 4, x % 4)).join(", ");
            return Err(bad(format!("non-manifold edge: 3 sides share one curve: {names}")));
        }
        if !reversed {
            return Err(bad(format!(
                "inconsistent orientation: {} and {} run the same way along their shared edge; every patch's S_u x S_v must point to the same side of the shell",
                side_name(f, side),
                side_name(c / 4, c % 4)
            )));
        }
        max_edge_gap = max_edge_gap.max(d);
        edge_of[k] = edges.len();
        edge_of[c] = edges.len();
        edges.push(Edge {
            curve: s.curve.clone(),
            start: s.start,
            end: s.end,
            uses: [
                EdgeUse { face: f, side, forward: true },
                EdgeUse { face: c / 4, side: c % 4, forward: false },
            ],
        });
    }
    // One connected shell.
    let nf = patches.len();
    let mut comp = vec![usize::MAX; nf];
    let mut n_comp = 0;
    for start in 0..nf {
        if comp[start] != usize::MAX {
            continue;
        }
        let mut stack = vec![start];
        comp[start] = n_comp;
        while let Some(f) = stack.pop() {
            for side in 0..4 {
                let e = &edges[edge_of[4 * f + side]];
                for u in &e.uses {
                    if comp[u.face] == usize::MAX {
                        comp[u.face] = n_comp;
                        stack.push(u.face);
                    }
                }
            }
        }
        n_comp += 1;
    }
    if n_comp > 1 {
        let first_other = (0..nf).find(|&f| comp[f] == 1).unwrap_or(0);
        return Err(bad(format!(
            "the patches form {n_comp} separate closed shells (patch 0 and patch {first_other} are not connected); pass each shell as its own body"
        )));
    }
    // Orientation from the signed volume.
    let signed: f64 = patches.iter().map(patch_volume).sum();
    let (mut lo, mut hi) = (vpos[0], vpos[0]);
    for s in &patches {
        for p in s.control_points() {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
    }
    let diag = (hi - lo).norm();
    if !(signed.is_finite() && signed.abs() > SHELL_VOLUME_REL * diag * diag * diag) {
        return Err(bad(format!(
            "the closed shell encloses no volume (signed volume {signed:e} mm3 for a {diag:.3} mm bounding-box diagonal)"
        )));
    }
    let flipped = signed < 0.0;
    if flipped && opts.orientation == OrientationPolicy::RequireOutward {
        return Err(bad(format!(
            "the patches' normals S_u x S_v point into the solid (signed volume {signed:.6e} mm3); reverse them or use OrientationPolicy::FlipToOutward"
        )));
    }
    let faces: Vec<Face> = patches
        .into_iter()
        .enumerate()
        .map(|(f, surface)| {
            let sides = [0, 1, 2, 3].map(|side| {
                let e = edge_of[4 * f + side];
                let forward = edges[e].uses[0].face == f && edges[e].uses[0].side == side;
                OrientedEdge { edge: e, forward }
            });
            Face { surface, sides, same_sense: !flipped }
        })
        .collect();
    let chi = vpos.len() as i64 - edges.len() as i64 + faces.len() as i64;
    let report = SewReport {
        faces: faces.len(),
        edges: edges.len(),
        vertices: vpos.len(),
        euler_characteristic: chi,
        genus: (2 - chi) / 2,
        signed_volume_mm3: signed,
        flipped,
        max_edge_gap_mm: max_edge_gap,
        max_corner_gap_mm: max_corner_gap,
        tolerance_mm: tol,
    };
    let vertices = vpos.into_iter().map(|point| Vertex { point }).collect();
    Ok(Shell { vertices, edges, faces, report })
}
