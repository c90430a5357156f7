//! Self-intersections of a triangle mesh, decided with exact predicates.
//!
//! Candidate pairs come from a simultaneous self-traversal of the BVH ([`crate::bvh`]); each pair is
//! decided exactly with Shewchuk's adaptive `orient3d` / `orient2d` (Shewchuk, "Adaptive precision
//! floating-point arithmetic and fast robust geometric predicates", *Discrete & Computational
//! Geometry* 18, 1997; the `robust` crate). Non-coplanar pairs use the edge-against-triangle
//! formulation (two non-coplanar triangles meet iff an edge of one meets the other; cf. Möller,
//! "A fast triangle-triangle intersection test", *J. Graphics Tools* 2(2), 1997, and Guigue &
//! Devillers 2003), coplanar pairs an exact 2-D test in the dominant projection.
//!
//! Triangles are closed sets. Triangles that share corners (same index, or exactly the same
//! position, so unwelded "triangle soup" works too) intersect only where they meet beyond what they
//! share:
//! - sharing an edge `uv` (opposite corners `c`, `d`): only when coplanar with `c` and `d` on the same
//!   side of `uv` (a fold);
//! - sharing one corner `v` (other corners `a b` and `c d`): iff segment `ab` meets the second triangle
//!   or segment `cd` meets the first (the intersection is a segment from `v`, whose far end lies on
//!   `ab` or `cd`);
//! - sharing all three corners (a duplicated face): always.
//!
//! Exactly degenerate triangles (collinear corners) are skipped: `mesh check` reports them separately.

use crate::bvh::{Bvh, Node};
use crate::TriMesh;
use jawcad_core::Point3;
use robust::{orient2d, orient3d, Coord, Coord3D};

/// Options of [`self_intersections`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SelfIntersectOptions {
    /// How many intersecting pairs to return in [`SelfIntersections::first_pairs`] (all are counted).
    pub max_pairs: usize,
}

impl Default for SelfIntersectOptions {
    fn default() -> Self {
        SelfIntersectOptions { max_pairs: 100 }
    }
}

/// Result of [`self_intersections`].
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct SelfIntersections {
    /// Number of intersecting triangle pairs.
    pub count: usize,
    /// The first `max_pairs` intersecting pairs `(i, j)`, `i < j`, in lexicographic order.
    pub first_pairs: Vec<(u32, u32)>,
    /// Triangles skipped because their corners are exactly collinear.
    pub degenerate_skipped: usize,
}

/// Finds the pairs of triangles of `mesh` that intersect (see the module documentation for what
/// counts). Deterministic; parallel.
pub fn self_intersections(mesh: &TriMesh, opts: &SelfIntersectOptions) -> SelfIntersections {
    let bvh = Bvh::build(mesh);
    self_intersections_with_bvh(mesh, &bvh, opts)
}

/// [`self_intersections`] with a BVH the caller already built from `mesh`.
pub fn self_intersections_with_bvh(
    mesh: &TriMesh,
    bvh: &Bvh,
    opts: &SelfIntersectOptions,
) -> SelfIntersections {
    use rayon::prelude::*;
    if bvh.nodes.is_empty() {
        return SelfIntersections { count: 0, first_pairs: Vec::new(), degenerate_skipped: 0 };
    }
    // Degeneracy per BVH position.
    let degenerate: Vec<bool> = bvh.tris.par_iter().map(is_degenerate).collect();
    let ctx = Ctx { bvh, tri: mesh.triangles(), degenerate: &degenerate };
    let mut pairs = ctx.self_node(0, 0);
    pairs.par_sort_unstable();
    let count = pairs.len();
    pairs.truncate(opts.max_pairs);
    SelfIntersections {
        count,
        first_pairs: pairs,
        degenerate_skipped: degenerate.iter().filter(|&&d| d).count(),
    }
}

/// Levels of the self-traversal that fork rayon tasks.
const PAR_DEPTH: u32 = 10;

struct Ctx<'a> {
    bvh: &'a Bvh,
    tri: &'a [[u32; 3]],
    degenerate: &'a [bool],
}

impl Ctx<'_> {
    fn self_node(&self, n: u32, depth: u32) -> Vec<(u32, u32)> {
        let nd = &self.bvh.nodes[n as usize];
        let mut out = Vec::new();
        if nd.is_leaf() {
            let s = nd.index as usize;
            let e = s + nd.count as usize;
            for i in s..e {
                for j in i + 1..e {
                    self.test(i, j, &mut out);
                }
            }
            return out;
        }
        let (l, r) = (nd.index, nd.index + 1);
        if depth < PAR_DEPTH {
            let ((mut a, b), c) = rayon::join(
                || rayon::join(|| self.self_node(l, depth + 1), || self.self_node(r, depth + 1)),
                || {
                    let mut o = Vec::new();
                    self.cross(l, r, &mut o);
                    o
                },
            );
            a.extend(b);
            a.extend(c);
            a
        } else {
            out = self.self_node(l, depth + 1);
            out.extend(self.self_node(r, depth + 1));
            self.cross(l, r, &mut out);
            out
        }
    }

    fn cross(&self, a: u32, b: u32, out: &mut Vec<(u32, u32)>) {
        let nodes = &self.bvh.nodes;
        let mut stack: Vec<(u32, u32)> = vec![(a, b)];
        while let Some((a, b)) = stack.pop() {
            let (na, nb) = (&nodes[a as usize], &nodes[b as usize]);
            if !na.overlaps_node(nb) {
                continue;
            }
            match (na.is_leaf(), nb.is_leaf()) {
                (true, true) => self.leaf_pair(na, nb, out),
                (true, false) => {
                    stack.push((a, nb.index + 1));
                    stack.push((a, nb.index));
                }
                (false, true) => {
                    stack.push((na.index + 1, b));
                    stack.push((na.index, b));
                }
                (false, false) => {
                    // Descend the larger box.
                    if half_area(na) >= half_area(nb) {
                        stack.push((na.index + 1, b));
                        stack.push((na.index, b));
                    } else {
                        stack.push((a, nb.index + 1));
                        stack.push((a, nb.index));
                    }
                }
            }
        }
    }

    fn leaf_pair(&self, na: &Node, nb: &Node, out: &mut Vec<(u32, u32)>) {
        let (sa, sb) = (na.index as usize, nb.index as usize);
        for i in sa..sa + na.count as usize {
            let bi = tri_box(&self.bvh.tris[i]);
            if !box_overlaps_node(&bi, nb) {
                continue;
            }
            for j in sb..sb + nb.count as usize {
                self.test_boxed(i, &bi, j, out);
            }
        }
    }

    #[inline]
    fn test(&self, i: usize, j: usize, out: &mut Vec<(u32, u32)>) {
        let bi = tri_box(&self.bvh.tris[i]);
        self.test_boxed(i, &bi, j, out);
    }

    #[inline]
    fn test_boxed(&self, i: usize, bi: &[f64; 6], j: usize, out: &mut Vec<(u32, u32)>) {
        let bj = tri_box(&self.bvh.tris[j]);
        if !boxes_overlap(bi, &bj) || self.degenerate[i] || self.degenerate[j] {
            return;
        }
        let (ii, jj) = (self.bvh.ids[i], self.bvh.ids[j]);
        if triangles_intersect(
            &self.bvh.tris[i],
            &self.tri[ii as usize],
            &self.bvh.tris[j],
            &self.tri[jj as usize],
        ) {
            out.push((ii.min(jj), ii.max(jj)));
        }
    }
}

#[inline(always)]
fn half_area(n: &Node) -> f64 {
    let d = [n.max[0] - n.min[0], n.max[1] - n.min[1], n.max[2] - n.min[2]];
    d[0] * d[1] + d[1] * d[2] + d[2] * d[0]
}

#[inline(always)]
fn tri_box(t: &[Point3; 3]) -> [f64; 6] {
    let [a, b, c] = t;
    [
        a.x.min(b.x).min(c.x),
        a.y.min(b.y).min(c.y),
        a.z.min(b.z).min(c.z),
        a.x.max(b.x).max(c.x),
        a.y.max(b.y).max(c.y),
        a.z.max(b.z).max(c.z),
    ]
}

#[inline(always)]
fn boxes_overlap(a: &[f64; 6], b: &[f64; 6]) -> bool {
    a[0] <= b[3] && b[0] <= a[3] && a[1] <= b[4] && b[1] <= a[4] && a[2] <= b[5] && b[2] <= a[5]
}

#[inline(always)]
fn box_overlaps_node(a: &[f64; 6], n: &Node) -> bool {
    a[0] <= n.max[0]
        && n.min[0] <= a[3]
        && a[1] <= n.max[1]
        && n.min[1] <= a[4]
        && a[2] <= n.max[2]
        && n.min[2] <= a[5]
}

#[inline(always)]
fn c3(p: &Point3) -> Coord3D<f64> {
    Coord3D { x: p.x, y: p.y, z: p.z }
}

/// Exact sign of the orientation of `d` against the plane `abc`: +1, 0 or -1.
#[inline(always)]
fn o3(a: &Point3, b: &Point3, c: &Point3, d: &Point3) -> i8 {
    let v = orient3d(c3(a), c3(b), c3(c), c3(d));
    (v > 0.0) as i8 - (v < 0.0) as i8
}

/// Whether the corners are exactly collinear (all three coordinate projections have zero area).
fn is_degenerate(t: &[Point3; 3]) -> bool {
    (0..3).all(|k| o2(&proj(&t[0], k), &proj(&t[1], k), &proj(&t[2], k)) == 0)
}

/// Projection dropping axis `k`.
#[inline(always)]
fn proj(p: &Point3, k: usize) -> [f64; 2] {
    match k {
        0 => [p.y, p.z],
        1 => [p.z, p.x],
        _ => [p.x, p.y],
    }
}

#[inline(always)]
fn o2(a: &[f64; 2], b: &[f64; 2], c: &[f64; 2]) -> i8 {
    let v = orient2d(Coord { x: a[0], y: a[1] }, Coord { x: b[0], y: b[1] }, Coord { x: c[0], y: c[1] });
    (v > 0.0) as i8 - (v < 0.0) as i8
}

/// The axis to drop when projecting the plane of `t` (its normal's largest component).
fn dominant_axis(t: &[Point3; 3]) -> usize {
    let n = (t[1] - t[0]).cross(&(t[2] - t[0]));
    let a = [n.x.abs(), n.y.abs(), n.z.abs()];
    if a[0] >= a[1] && a[0] >= a[2] {
        0
    } else if a[1] >= a[2] {
        1
    } else {
        2
    }
}

/// Whether two triangles (corners `p`, `q`, vertex indices `ip`, `iq`) intersect beyond the corners they
/// share. Both must be non-degenerate.
pub(crate) fn triangles_intersect(p: &[Point3; 3], ip: &[u32; 3], q: &[Point3; 3], iq: &[u32; 3]) -> bool {
    // Shared corners: same index or exactly the same position.
    let mut share_p = [usize::MAX; 3]; // for each corner of p, the matching corner of q
    let mut n_shared = 0;
    for a in 0..3 {
        for b in 0..3 {
            if ip[a] == iq[b] || p[a] == q[b] {
                share_p[a] = b;
                n_shared += 1;
                break;
            }
        }
    }
    match n_shared {
        0 => general(p, q),
        1 => {
            let a = share_p.iter().position(|&s| s != usize::MAX).unwrap_or(0);
            let b = share_p[a];
            let (pa, pb) = (&p[(a + 1) % 3], &p[(a + 2) % 3]);
            let (qc, qd) = (&q[(b + 1) % 3], &q[(b + 2) % 3]);
            segment_triangle(pa, pb, q) || segment_triangle(qc, qd, p)
        }
        2 => {
            let c = share_p.iter().position(|&s| s == usize::MAX).unwrap_or(0);
            let u = &p[(c + 1) % 3];
            let v = &p[(c + 2) % 3];
            // The corner of q that is not shared.
            let dq = (0..3).find(|&b| !share_p.contains(&b)).unwrap_or(0);
            let (pc, qd) = (&p[c], &q[dq]);
            if o3(u, v, pc, qd) != 0 {
                return false;
            }
            let k = dominant_axis(p);
            let (u2, v2) = (proj(u, k), proj(v, k));
            let sc = o2(&u2, &v2, &proj(pc, k));
            let sd = o2(&u2, &v2, &proj(qd, k));
            sc != 0 && sc == sd
        }
        _ => true,
    }
}

/// Closed segment `ab` against closed triangle `t`.
fn segment_triangle(a: &Point3, b: &Point3, t: &[Point3; 3]) -> bool {
    let sa = o3(&t[0], &t[1], &t[2], a);
    let sb = o3(&t[0], &t[1], &t[2], b);
    if sa == sb && sa != 0 {
        return false;
    }
    if sa == 0 && sb == 0 {
        let k = dominant_axis(t);
        return segment_triangle_2d(
            &proj(a, k),
            &proj(b, k),
            &[proj(&t[0], k), proj(&t[1], k), proj(&t[2], k)],
        );
    }
    line_through_triangle(a, b, t)
}

/// Whether the line `ab` (not in the plane of `t`) passes through the closed triangle `t`.
#[inline]
fn line_through_triangle(a: &Point3, b: &Point3, t: &[Point3; 3]) -> bool {
    let s0 = o3(a, b, &t[0], &t[1]);
    let s1 = o3(a, b, &t[1], &t[2]);
    if s0 != 0 && s1 != 0 && s0 != s1 {
        return false;
    }
    let s2 = o3(a, b, &t[2], &t[0]);
    let pos = s0 > 0 || s1 > 0 || s2 > 0;
    let neg = s0 < 0 || s1 < 0 || s2 < 0;
    !(pos && neg)
}

/// Two triangles that share no corner.
fn general(p: &[Point3; 3], q: &[Point3; 3]) -> bool {
    let sp = [o3(&q[0], &q[1], &q[2], &p[0]), o3(&q[0], &q[1], &q[2], &p[1]), o3(&q[0], &q[1], &q[2], &p[2])];
    if (sp[0] > 0 && sp[1] > 0 && sp[2] > 0) || (sp[0] < 0 && sp[1] < 0 && sp[2] < 0) {
        return false;
    }
    let sq = [o3(&p[0], &p[1], &p[2], &q[0]), o3(&p[0], &p[1], &p[2], &q[1]), o3(&p[0], &p[1], &p[2], &q[2])];
    if (sq[0] > 0 && sq[1] > 0 && sq[2] > 0) || (sq[0] < 0 && sq[1] < 0 && sq[2] < 0) {
        return false;
    }
    if sp == [0, 0, 0] {
        let k = dominant_axis(p);
        let p2 = [proj(&p[0], k), proj(&p[1], k), proj(&p[2], k)];
        let q2 = [proj(&q[0], k), proj(&q[1], k), proj(&q[2], k)];
        return triangles_2d(&p2, &q2);
    }
    edges_meet(p, &sp, q) || edges_meet(q, &sq, p)
}

/// Whether an edge of `e` (with corner signs `s` against the plane of `t`) meets the closed triangle `t`.
fn edges_meet(e: &[Point3; 3], s: &[i8; 3], t: &[Point3; 3]) -> bool {
    for i in 0..3 {
        let j = (i + 1) % 3;
        if s[i] == s[j] && s[i] != 0 {
            continue;
        }
        let hit = if s[i] == 0 && s[j] == 0 {
            let k = dominant_axis(t);
            segment_triangle_2d(
                &proj(&e[i], k),
                &proj(&e[j], k),
                &[proj(&t[0], k), proj(&t[1], k), proj(&t[2], k)],
            )
        } else {
            line_through_triangle(&e[i], &e[j], t)
        };
        if hit {
            return true;
        }
    }
    false
}

/// Closed point-in-triangle in 2-D (either orientation).
fn point_in_triangle_2d(p: &[f64; 2], t: &[[f64; 2]; 3]) -> bool {
    let s0 = o2(&t[0], &t[1], p);
    let s1 = o2(&t[1], &t[2], p);
    let s2 = o2(&t[2], &t[0], p);
    let pos = s0 > 0 || s1 > 0 || s2 > 0;
    let neg = s0 < 0 || s1 < 0 || s2 < 0;
    !(pos && neg)
}

/// Whether `p` (collinear with `a b`) lies within their bounding box.
#[inline]
fn on_segment_2d(a: &[f64; 2], b: &[f64; 2], p: &[f64; 2]) -> bool {
    p[0] >= a[0].min(b[0]) && p[0] <= a[0].max(b[0]) && p[1] >= a[1].min(b[1]) && p[1] <= a[1].max(b[1])
}

/// Closed segments `ab` and `cd` in 2-D.
fn segments_2d(a: &[f64; 2], b: &[f64; 2], c: &[f64; 2], d: &[f64; 2]) -> bool {
    let d1 = o2(c, d, a);
    let d2 = o2(c, d, b);
    let d3 = o2(a, b, c);
    let d4 = o2(a, b, d);
    if d1 * d2 < 0 && d3 * d4 < 0 {
        return true;
    }
    (d1 == 0 && on_segment_2d(c, d, a))
        || (d2 == 0 && on_segment_2d(c, d, b))
        || (d3 == 0 && on_segment_2d(a, b, c))
        || (d4 == 0 && on_segment_2d(a, b, d))
}

/// Closed segment against closed triangle in 2-D.
fn segment_triangle_2d(a: &[f64; 2], b: &[f64; 2], t: &[[f64; 2]; 3]) -> bool {
    point_in_triangle_2d(a, t)
        || point_in_triangle_2d(b, t)
        || (0..3).any(|i| segments_2d(a, b, &t[i], &t[(i + 1) % 3]))
}

/// Closed triangles in 2-D.
fn triangles_2d(p: &[[f64; 2]; 3], q: &[[f64; 2]; 3]) -> bool {
    (0..3).any(|i| (0..3).any(|j| segments_2d(&p[i], &p[(i + 1) % 3], &q[j], &q[(j + 1) % 3])))
        || point_in_triangle_2d(&p[0], q)
        || point_in_triangle_2d(&q[0], p)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(x: f64, y: f64, z: f64) -> Point3 {
        Point3::new(x, y, z)
    }

    #[test]
    fn piercing_and_separated_pairs() {
        let p = [pt(0.0, 0.0, 0.0), pt(2.0, 0.0, 0.0), pt(0.0, 2.0, 0.0)];
        // A vertical triangle piercing p's interior.
        let q = [pt(0.5, 0.5, -1.0), pt(0.5, 0.5, 1.0), pt(3.0, 3.0, 0.5)];
        assert!(triangles_intersect(&p, &[0, 1, 2], &q, &[3, 4, 5]));
        // The same lifted above p.
        let q2 = [pt(0.5, 0.5, 0.1), pt(0.5, 0.5, 1.0), pt(3.0, 3.0, 0.5)];
        assert!(!triangles_intersect(&p, &[0, 1, 2], &q2, &[3, 4, 5]));
        // Touching at one point (q's corner on p's edge) counts.
        let q3 = [pt(1.0, 0.0, 0.0), pt(1.0, -1.0, 1.0), pt(1.0, -1.0, -1.0)];
        assert!(triangles_intersect(&p, &[0, 1, 2], &q3, &[3, 4, 5]));
    }

    #[test]
    fn shared_edge_fold_and_hinge() {
        let p = [pt(0.0, 0.0, 0.0), pt(1.0, 0.0, 0.0), pt(0.0, 1.0, 0.0)];
        // Hinge (dihedral angle): touches only on the edge.
        let q = [pt(0.0, 0.0, 0.0), pt(1.0, 0.0, 0.0), pt(0.3, -0.5, 0.5)];
        assert!(!triangles_intersect(&p, &[0, 1, 2], &q, &[0, 1, 3]));
        // Coplanar on the other side: a flat neighbour.
        let q = [pt(0.0, 0.0, 0.0), pt(1.0, 0.0, 0.0), pt(0.3, -0.5, 0.0)];
        assert!(!triangles_intersect(&p, &[0, 1, 2], &q, &[0, 1, 3]));
        // Coplanar on the same side: folded over.
        let q = [pt(0.0, 0.0, 0.0), pt(1.0, 0.0, 0.0), pt(0.6, 0.5, 0.0)];
        assert!(triangles_intersect(&p, &[0, 1, 2], &q, &[0, 1, 3]));
    }

    #[test]
    fn shared_vertex_cases() {
        let p = [pt(0.0, 0.0, 0.0), pt(1.0, 0.0, 0.0), pt(0.0, 1.0, 0.0)];
        // Fan neighbour tilted away: only the corner.
        let q = [pt(0.0, 0.0, 0.0), pt(-1.0, 0.0, 0.3), pt(0.0, -1.0, 0.2)];
        assert!(!triangles_intersect(&p, &[0, 1, 2], &q, &[0, 3, 4]));
        // A triangle from the shared corner passing through p's interior and out below.
        let q = [pt(0.0, 0.0, 0.0), pt(1.0, 1.0, -1.0), pt(1.0, 1.0, 1.0)];
        assert!(triangles_intersect(&p, &[0, 1, 2], &q, &[0, 3, 4]));
        // Coplanar overlap of wedges.
        let q = [pt(0.0, 0.0, 0.0), pt(1.0, 0.5, 0.0), pt(2.0, 3.0, 0.0)];
        assert!(triangles_intersect(&p, &[0, 1, 2], &q, &[0, 3, 4]));
        // Coplanar, disjoint wedges.
        let q = [pt(0.0, 0.0, 0.0), pt(-1.0, 0.5, 0.0), pt(-2.0, -3.0, 0.0)];
        assert!(!triangles_intersect(&p, &[0, 1, 2], &q, &[0, 3, 4]));
    }

    #[test]
    fn coplanar_overlap_without_shared_corners() {
        let p = [pt(0.0, 0.0, 1.0), pt(2.0, 0.0, 1.0), pt(0.0, 2.0, 1.0)];
        let q = [pt(0.5, 0.5, 1.0), pt(3.0, 0.5, 1.0), pt(0.5, 3.0, 1.0)];
        assert!(triangles_intersect(&p, &[0, 1, 2], &q, &[3, 4, 5]));
        // q entirely inside p (no edge crossings).
        let q = [pt(0.2, 0.2, 1.0), pt(0.6, 0.2, 1.0), pt(0.2, 0.6, 1.0)];
        assert!(triangles_intersect(&p, &[0, 1, 2], &q, &[3, 4, 5]));
        let q = [pt(3.0, 3.0, 1.0), pt(4.0, 3.0, 1.0), pt(3.0, 4.0, 1.0)];
        assert!(!triangles_intersect(&p, &[0, 1, 2], &q, &[3, 4, 5]));
    }
}
