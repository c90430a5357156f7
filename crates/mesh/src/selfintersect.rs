//! Self-intersections of a triangle mesh, decided with exact predicates.
//!
//! Candidate pairs come from a simultaneous self-traversal of a binary tree built here for the
//! purpose (triangles in Morton order of their box centres, split at the highest differing code bit
//! as in Karras 2012, leaves of 8; far cheaper to build than the SAH [`crate::bvh`], which
//! [`self_intersections_with_bvh`] traverses instead). Each triangle is prepared once: its normal
//! in `f64` with the magnitudes of its monomials, so that a point's side of its plane is a dot
//! product with a conservative forward error bound (a float filter) and the exact `orient3d` runs
//! only when the filter cannot decide; corners are compared by canonical id (one sort of the
//! positions). The neighbour special cases below reject most neighbours with one or two filtered
//! sides. Each pair is decided exactly with Shewchuk's adaptive `orient3d` / `orient2d` (Shewchuk, "Adaptive precision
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
use rayon::prelude::*;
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
    let pos = mesh.positions();
    let tri = mesh.triangles();
    if tri.is_empty() {
        return SelfIntersections { count: 0, first_pairs: Vec::new(), degenerate_skipped: 0 };
    }
    let par = tri.len() >= PAR_PREP_MIN;
    let cid = canonical_vertices(pos);
    let corners = |t: &[u32; 3]| [pos[t[0] as usize], pos[t[1] as usize], pos[t[2] as usize]];
    let centre = |t: &[u32; 3]| {
        let b = tri_box(&corners(t));
        [(b[0] + b[3]) * 0.5, (b[1] + b[4]) * 0.5, (b[2] + b[5]) * 0.5]
    };
    let centres: Vec<[f64; 3]> =
        if par { tri.par_iter().map(centre).collect() } else { tri.iter().map(centre).collect() };
    let (order, codes) = morton_order(&centres, par);
    drop(centres);
    // Prepared triangles straight in tree order; degenerate ones get a box that overlaps nothing.
    let make = |&i: &u32| {
        let t = &tri[i as usize];
        let (tr, d) = Tri::new(corners(t), [cid[t[0] as usize], cid[t[1] as usize], cid[t[2] as usize]], i);
        (tr, if d { EMPTY_BOX } else { tri_box(&tr.p) })
    };
    let (tris, boxes): (Vec<Tri>, Vec<[f64; 6]>) =
        if par { order.par_iter().map(make).unzip() } else { order.iter().map(make).unzip() };
    let degenerate_skipped = boxes.iter().filter(|b| b[0] > b[3]).count();
    let nodes = tree_nodes(&codes, &boxes);
    let ctx = Ctx { nodes: &nodes, boxes: &boxes, tris: &tris };
    finish(ctx.run(), opts, degenerate_skipped)
}

/// [`self_intersections`] with a BVH the caller already built from `mesh` (its tree is traversed
/// instead of the one [`self_intersections`] builds; the answer is the same).
pub fn self_intersections_with_bvh(
    mesh: &TriMesh,
    bvh: &Bvh,
    opts: &SelfIntersectOptions,
) -> SelfIntersections {
    if bvh.nodes.is_empty() {
        return SelfIntersections { count: 0, first_pairs: Vec::new(), degenerate_skipped: 0 };
    }
    let cid = canonical_vertices(mesh.positions());
    let tri = mesh.triangles();
    let prepared: Vec<(Tri, bool)> = bvh
        .tris
        .par_iter()
        .zip(bvh.ids.par_iter())
        .map(|(p, &id)| {
            let t = tri[id as usize];
            Tri::new(*p, [cid[t[0] as usize], cid[t[1] as usize], cid[t[2] as usize]], id)
        })
        .collect();
    let degenerate_skipped = prepared.iter().filter(|(_, d)| *d).count();
    // A degenerate triangle gets an empty box, which overlaps nothing.
    let boxes: Vec<[f64; 6]> =
        prepared.par_iter().map(|(t, d)| if *d { EMPTY_BOX } else { tri_box(&t.p) }).collect();
    let tris: Vec<Tri> = prepared.into_iter().map(|(t, _)| t).collect();
    let ctx = Ctx { nodes: &bvh.nodes, boxes: &boxes, tris: &tris };
    finish(ctx.run(), opts, degenerate_skipped)
}

/// The plain reference search: every pair of triangles whose boxes overlap is decided with the exact
/// predicates directly (no tree, no shared-corner canonicalisation, no float filter). Quadratic in
/// the number of triangles: for tests and meshes of a few thousand triangles. Same answer as
/// [`self_intersections`].
pub fn self_intersections_brute_force(mesh: &TriMesh, opts: &SelfIntersectOptions) -> SelfIntersections {
    let n = mesh.n_triangles();
    let tri = mesh.triangles();
    let corners: Vec<[Point3; 3]> = (0..n).map(|i| mesh.triangle(i)).collect();
    let degenerate: Vec<bool> = corners.iter().map(is_degenerate).collect();
    let boxes: Vec<[f64; 6]> = corners.iter().map(tri_box).collect();
    let pairs: Vec<(u32, u32)> = (0..n)
        .into_par_iter()
        .flat_map_iter(|i| {
            let (corners, boxes, degenerate) = (&corners, &boxes, &degenerate);
            (i + 1..n).filter_map(move |j| {
                let hit = !degenerate[i]
                    && !degenerate[j]
                    && boxes_overlap(&boxes[i], &boxes[j])
                    && triangles_intersect(&corners[i], &tri[i], &corners[j], &tri[j]);
                hit.then_some((i as u32, j as u32))
            })
        })
        .collect();
    finish(pairs, opts, degenerate.iter().filter(|&&d| d).count())
}

/// Sorts the pairs and keeps the first `max_pairs`.
fn finish(
    mut pairs: Vec<(u32, u32)>,
    opts: &SelfIntersectOptions,
    degenerate_skipped: usize,
) -> SelfIntersections {
    pairs.par_sort_unstable();
    let count = pairs.len();
    pairs.truncate(opts.max_pairs);
    SelfIntersections { count, first_pairs: pairs, degenerate_skipped }
}

/// Levels of the self-traversal that fork rayon tasks.
const PAR_DEPTH: u32 = 8;
/// Most triangles in a leaf of the tree [`self_intersections`] builds.
const LEAF: usize = 8;
/// Meshes with fewer (non-degenerate) triangles than this are prepared on one thread (forking costs
/// more than it saves there, and much more on a loaded machine).
const PAR_PREP_MIN: usize = 100_000;
/// A box that overlaps nothing.
const EMPTY_BOX: [f64; 6] =
    [f64::INFINITY, f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
/// Bound on the relative rounding error of [`Tri::side`]'s float evaluation. Not a tolerance (it
/// changes no answer, only when the exact predicate is called): each of the six monomials
/// `e1_i e2_j w_k` of `n · w` is formed with at most 8 roundings (the edge and `w` differences, two
/// products, the cross-product subtraction and the two additions of the dot product), so the
/// computed value is within `γ_8 · P` of the exact one, `P` the sum of the monomials' magnitudes
/// (Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed., §3.1); `P` computed in
/// floating point is within a further `γ_8`. `16 u = 8 · f64::EPSILON` covers both with a factor
/// of two to spare. The same bound (with fewer roundings) serves the normal's components.
const FILTER: f64 = 8.0 * f64::EPSILON;

/// One triangle prepared for the narrow phase: corners, the normal `(p1 - p0) × (p2 - p0)` in `f64`
/// with the magnitudes of its monomials (for the error bound), canonical corner ids (equal iff
/// same index or exactly the same position) and the original triangle id.
#[derive(Clone, Copy)]
struct Tri {
    p: [Point3; 3],
    n: [f64; 3],
    nabs: [f64; 3],
    cid: [u32; 3],
    id: u32,
}

impl Tri {
    /// The prepared triangle and whether it is exactly degenerate.
    fn new(p: [Point3; 3], cid: [u32; 3], id: u32) -> (Tri, bool) {
        let e1 = p[1] - p[0];
        let e2 = p[2] - p[0];
        let n = [e1.y * e2.z - e1.z * e2.y, e1.z * e2.x - e1.x * e2.z, e1.x * e2.y - e1.y * e2.x];
        let nabs = [
            (e1.y * e2.z).abs() + (e1.z * e2.y).abs(),
            (e1.z * e2.x).abs() + (e1.x * e2.z).abs(),
            (e1.x * e2.y).abs() + (e1.y * e2.x).abs(),
        ];
        // A normal component certainly non-zero means that projection has non-zero area.
        let surely_fine = (0..3).any(|k| n[k].abs() > FILTER * nabs[k] + f64::MIN_POSITIVE);
        let degenerate = !surely_fine && is_degenerate(&p);
        (Tri { p, n, nabs, cid, id }, degenerate)
    }

    /// Exactly `o3(p0, p1, p2, x)`: a float filter on the cached plane, the exact predicate when the
    /// filter cannot decide.
    #[inline(always)]
    fn side(&self, x: &Point3) -> i8 {
        let a = &self.p[0];
        let w = [x.x - a.x, x.y - a.y, x.z - a.z];
        let s = self.n[0] * w[0] + self.n[1] * w[1] + self.n[2] * w[2];
        let e = FILTER * (self.nabs[0] * w[0].abs() + self.nabs[1] * w[1].abs() + self.nabs[2] * w[2].abs())
            + f64::MIN_POSITIVE;
        // orient3d(a, b, c, x) = -(x - a) · ((b - a) × (c - a)).
        if s > e {
            -1
        } else if s < -e {
            1
        } else {
            o3(&self.p[0], &self.p[1], &self.p[2], x)
        }
    }
}

/// For each vertex, the smallest index of a vertex at exactly the same position (`-0 == 0`;
/// non-finite positions match nothing but themselves).
fn canonical_vertices(pos: &[Point3]) -> Vec<u32> {
    let key = |p: &Point3| [(p.x + 0.0).to_bits(), (p.y + 0.0).to_bits(), (p.z + 0.0).to_bits()];
    let mut order: Vec<([u64; 3], u32)>;
    if pos.len() >= PAR_PREP_MIN {
        order = pos.par_iter().enumerate().map(|(i, p)| (key(p), i as u32)).collect();
        order.par_sort_unstable();
    } else {
        order = pos.iter().enumerate().map(|(i, p)| (key(p), i as u32)).collect();
        order.sort_unstable();
    }
    let mut cid: Vec<u32> = (0..pos.len() as u32).collect();
    let mut run = 0;
    for k in 1..order.len() {
        if order[k].0 == order[run].0 {
            let first = order[run].1;
            let v = order[k].1;
            let p = &pos[v as usize];
            if p.x.is_finite() && p.y.is_finite() && p.z.is_finite() {
                cid[v as usize] = first;
            }
        } else {
            run = k;
        }
    }
    cid
}

/// Spreads the low 21 bits of `v` to every third bit.
#[inline(always)]
fn spread3(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | x << 32) & 0x001f_0000_0000_ffff;
    x = (x | x << 16) & 0x001f_0000_ff00_00ff;
    x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
    x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
    x = (x | x << 2) & 0x1249_2492_4924_9249;
    x
}

/// The order of the triangles for the tree: sorted by the Morton code of their box centres (30 or
/// 63 bits; ties by id). Returns the order and the sorted codes. See [`tree_nodes`].
fn morton_order(centres: &[[f64; 3]], par: bool) -> (Vec<u32>, Vec<u64>) {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for c in centres {
        for k in 0..3 {
            lo[k] = lo[k].min(c[k]);
            hi[k] = hi[k].max(c[k]);
        }
    }
    // Small meshes: 10 bits per axis and the triangle id in the low 32 bits, one `u64` sort key
    // (ties by id). Large ones: 21 bits per axis, sorted with the id as a second key.
    let bits = if par { 21 } else { 10 };
    let cells = f64::from((1u32 << bits) - 1);
    let scale: [f64; 3] = std::array::from_fn(|k| if hi[k] > lo[k] { cells / (hi[k] - lo[k]) } else { 0.0 });
    let code = |c: &[f64; 3]| {
        let q: [u64; 3] = std::array::from_fn(|k| ((c[k] - lo[k]) * scale[k]).clamp(0.0, cells) as u64);
        spread3(q[0]) << 2 | spread3(q[1]) << 1 | spread3(q[2])
    };
    let (codes, order): (Vec<u64>, Vec<u32>) = if par {
        let mut keys: Vec<(u64, u32)> =
            centres.par_iter().enumerate().map(|(i, c)| (code(c), i as u32)).collect();
        keys.par_sort_unstable();
        keys.into_iter().unzip()
    } else {
        let mut keys: Vec<u64> = centres.iter().enumerate().map(|(i, c)| code(c) << 32 | i as u64).collect();
        keys.sort_unstable();
        keys.iter().map(|&k| (k >> 32, k as u32)).unzip()
    };
    (order, codes)
}

/// The nodes of the tree over triangles sorted by Morton `codes`, with `boxes` (both in tree
/// order): ranges split at the highest differing code bit (Karras, "Maximizing parallelism in the
/// construction of BVHs, octrees, and k-d trees", HPG 2012) or at the middle when the codes are
/// equal, leaves of at most [`LEAF`] triangles, exact `f64` boxes; root first, children adjacent.
fn tree_nodes(codes: &[u64], boxes: &[[f64; 6]]) -> Vec<Node> {
    let blank = Node { min: [f64::INFINITY; 3], max: [f64::NEG_INFINITY; 3], index: 0, count: 0 };
    let mut nodes = Vec::with_capacity(2 * codes.len() / LEAF + 2);
    nodes.push(blank);
    let mut todo = vec![(0usize, 0usize, codes.len())];
    while let Some((slot, s, e)) = todo.pop() {
        if e - s <= LEAF {
            nodes[slot].index = s as u32;
            nodes[slot].count = (e - s) as u32;
            continue;
        }
        let (a, b) = (codes[s], codes[e - 1]);
        let mid = if a == b {
            (s + e) / 2
        } else {
            let d = (a ^ b).leading_zeros();
            s + codes[s..e].partition_point(|&c| (a ^ c).leading_zeros() > d)
        };
        let c = nodes.len();
        nodes.push(blank);
        nodes.push(blank);
        nodes[slot].index = c as u32;
        todo.push((c, s, mid));
        todo.push((c + 1, mid, e));
    }
    // Children come after their parent: fill the boxes backwards.
    for k in (0..nodes.len()).rev() {
        let nd = nodes[k];
        let (mut mn, mut mx) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        if nd.is_leaf() {
            for b in &boxes[nd.index as usize..(nd.index + nd.count) as usize] {
                for a in 0..3 {
                    mn[a] = mn[a].min(b[a]);
                    mx[a] = mx[a].max(b[a + 3]);
                }
            }
        } else {
            for ch in [&nodes[nd.index as usize], &nodes[nd.index as usize + 1]] {
                for a in 0..3 {
                    mn[a] = mn[a].min(ch.min[a]);
                    mx[a] = mx[a].max(ch.max[a]);
                }
            }
        }
        nodes[k].min = mn;
        nodes[k].max = mx;
    }
    nodes
}

struct Ctx<'a> {
    nodes: &'a [Node],
    /// Triangle boxes, in the tree's order.
    boxes: &'a [[f64; 6]],
    /// Prepared triangles, in the tree's order.
    tris: &'a [Tri],
}

impl Ctx<'_> {
    fn run(&self) -> Vec<(u32, u32)> {
        self.par_self(0, 0)
    }

    fn par_self(&self, n: u32, depth: u32) -> Vec<(u32, u32)> {
        let nd = &self.nodes[n as usize];
        if nd.is_leaf() || depth >= PAR_DEPTH {
            let mut out = Vec::new();
            let mut stack = Vec::with_capacity(64);
            self.seq_self(n, &mut stack, &mut out);
            return out;
        }
        let (l, r) = (nd.index, nd.index + 1);
        let ((mut a, b), c) = rayon::join(
            || rayon::join(|| self.par_self(l, depth + 1), || self.par_self(r, depth + 1)),
            || self.par_cross(l, r, depth + 1),
        );
        a.extend(b);
        a.extend(c);
        a
    }

    fn par_cross(&self, a: u32, b: u32, depth: u32) -> Vec<(u32, u32)> {
        let (na, nb) = (&self.nodes[a as usize], &self.nodes[b as usize]);
        if !na.overlaps_node(nb) {
            return Vec::new();
        }
        if depth >= PAR_DEPTH || (na.is_leaf() && nb.is_leaf()) {
            let mut out = Vec::new();
            let mut stack = Vec::with_capacity(64);
            self.cross(a, b, &mut stack, &mut out);
            return out;
        }
        let split_a = !na.is_leaf() && (nb.is_leaf() || half_area(na) >= half_area(nb));
        let (mut x, y) = if split_a {
            rayon::join(
                || self.par_cross(na.index, b, depth + 1),
                || self.par_cross(na.index + 1, b, depth + 1),
            )
        } else {
            rayon::join(
                || self.par_cross(a, nb.index, depth + 1),
                || self.par_cross(a, nb.index + 1, depth + 1),
            )
        };
        x.extend(y);
        x
    }

    fn seq_self(&self, n: u32, stack: &mut Vec<(u32, u32)>, out: &mut Vec<(u32, u32)>) {
        let nd = &self.nodes[n as usize];
        if nd.is_leaf() {
            let s = nd.index as usize;
            let e = s + nd.count as usize;
            for i in s..e {
                for j in i + 1..e {
                    self.test(i, &self.boxes[i], j, out);
                }
            }
            return;
        }
        let (l, r) = (nd.index, nd.index + 1);
        self.seq_self(l, stack, out);
        self.seq_self(r, stack, out);
        self.cross(l, r, stack, out);
    }

    fn cross(&self, a: u32, b: u32, stack: &mut Vec<(u32, u32)>, out: &mut Vec<(u32, u32)>) {
        let nodes = self.nodes;
        stack.clear();
        stack.push((a, b));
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
            let bi = &self.boxes[i];
            if !box_overlaps_node(bi, nb) {
                continue;
            }
            for j in sb..sb + nb.count as usize {
                self.test(i, bi, j, out);
            }
        }
    }

    #[inline(always)]
    fn test(&self, i: usize, bi: &[f64; 6], j: usize, out: &mut Vec<(u32, u32)>) {
        if !boxes_overlap(bi, &self.boxes[j]) {
            return;
        }
        let (p, q) = (&self.tris[i], &self.tris[j]);
        if fast_intersect(p, q) {
            out.push((p.id.min(q.id), p.id.max(q.id)));
        }
    }
}

/// [`triangles_intersect`] on prepared triangles: shared corners by canonical id, plane sides by
/// [`Tri::side`]. Every sign it uses is the exact sign the plain version computes, so the answers
/// are identical.
fn fast_intersect(p: &Tri, q: &Tri) -> bool {
    let mut share_p = [usize::MAX; 3];
    let mut n_shared = 0;
    for (slot, ca) in share_p.iter_mut().zip(&p.cid) {
        if let Some(b) = q.cid.iter().position(|cb| cb == ca) {
            *slot = b;
            n_shared += 1;
        }
    }
    match n_shared {
        0 => general_fast(p, q),
        1 => {
            let a = share_p.iter().position(|&s| s != usize::MAX).unwrap_or(0);
            let b = share_p[a];
            let (pa, pb) = (&p.p[(a + 1) % 3], &p.p[(a + 2) % 3]);
            let (qc, qd) = (&q.p[(b + 1) % 3], &q.p[(b + 2) % 3]);
            // If `a b` lie strictly on one side of q's plane, all of p but the shared corner does,
            // so the triangles meet only there (and likewise the other way round): the plain
            // test's answer is then false, whichever segment it tries first.
            let (sa, sb) = (q.side(pa), q.side(pb));
            if sa == sb && sa != 0 {
                return false;
            }
            let (sc, sd) = (p.side(qc), p.side(qd));
            if sc == sd && sc != 0 {
                return false;
            }
            segment_triangle_signed(pa, pb, sa, sb, q) || segment_triangle_signed(qc, qd, sc, sd, p)
        }
        2 => {
            let c = share_p.iter().position(|&s| s == usize::MAX).unwrap_or(0);
            let dq = (0..3).find(|&b| !share_p.contains(&b)).unwrap_or(0);
            let qd = &q.p[dq];
            // (p[c+1], p[c+2], p[c]) is a cyclic turn of (p0, p1, p2): the same orientation.
            if p.side(qd) != 0 {
                return false;
            }
            let (u, v, pc) = (&p.p[(c + 1) % 3], &p.p[(c + 2) % 3], &p.p[c]);
            let k = dominant_axis(&p.p);
            let (u2, v2) = (proj(u, k), proj(v, k));
            let sc = o2(&u2, &v2, &proj(pc, k));
            let sd = o2(&u2, &v2, &proj(qd, k));
            sc != 0 && sc == sd
        }
        _ => true,
    }
}

/// [`segment_triangle`] given the sides `sa`, `sb` of `a`, `b` against the plane of `t`.
#[inline]
fn segment_triangle_signed(a: &Point3, b: &Point3, sa: i8, sb: i8, t: &Tri) -> bool {
    if sa == sb && sa != 0 {
        return false;
    }
    if sa == 0 && sb == 0 {
        let k = dominant_axis(&t.p);
        let tp = &t.p;
        return segment_triangle_2d(
            &proj(a, k),
            &proj(b, k),
            &[proj(&tp[0], k), proj(&tp[1], k), proj(&tp[2], k)],
        );
    }
    line_through_triangle(a, b, &t.p)
}

/// [`general`] with the plane sides from the prepared triangles.
fn general_fast(p: &Tri, q: &Tri) -> bool {
    let sp = [q.side(&p.p[0]), q.side(&p.p[1]), q.side(&p.p[2])];
    if (sp[0] > 0 && sp[1] > 0 && sp[2] > 0) || (sp[0] < 0 && sp[1] < 0 && sp[2] < 0) {
        return false;
    }
    let sq = [p.side(&q.p[0]), p.side(&q.p[1]), p.side(&q.p[2])];
    if (sq[0] > 0 && sq[1] > 0 && sq[2] > 0) || (sq[0] < 0 && sq[1] < 0 && sq[2] < 0) {
        return false;
    }
    if sp == [0, 0, 0] {
        let k = dominant_axis(&p.p);
        let p2 = [proj(&p.p[0], k), proj(&p.p[1], k), proj(&p.p[2], k)];
        let q2 = [proj(&q.p[0], k), proj(&q.p[1], k), proj(&q.p[2], k)];
        return triangles_2d(&p2, &q2);
    }
    edges_meet(&p.p, &sp, &q.p) || edges_meet(&q.p, &sq, &p.p)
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
    fn filtered_plane_side_is_the_exact_orientation() {
        // Random triangles and points, many of them exactly or nearly in the plane.
        let mut st = 0x1234_5678_9abc_def0u64;
        let mut r = || {
            st = st.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (st >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut exact_zero = 0;
        for k in 0..20_000 {
            let s = if k % 3 == 0 { 1e-6 } else { 100.0 };
            let mut t = [
                pt(r() * s + 50.0, r() * s, r() * s),
                pt(r() * s + 50.0, r() * s, r() * s),
                pt(r() * s + 50.0, r() * s, r() * s),
            ];
            if k % 4 == 0 {
                // Grid corners: the midpoint combination below is then exactly in the plane.
                t = t.map(|p| p.map(|c| (c * 64.0).round() / 64.0));
            }
            let (u, v) = (r(), r());
            // A point on the plane up to rounding (or exactly, for dyadic weights), nudged a little.
            let mut x = t[0] + (t[1] - t[0]) * u + (t[2] - t[0]) * v;
            match k % 4 {
                0 => x = t[0] + (t[1] - t[0]) * 0.5 + (t[2] - t[0]) * 0.25,
                1 => x.z += r() * 1e-14,
                2 => x.x += r() * s,
                _ => {}
            }
            let tri = Tri::new(t, [0, 1, 2], 0).0;
            let want = o3(&t[0], &t[1], &t[2], &x);
            exact_zero += (want == 0) as usize;
            assert_eq!(tri.side(&x), want, "k {k}");
        }
        assert!(exact_zero > 1000, "{exact_zero}");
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
