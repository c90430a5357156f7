//! A bounding-volume hierarchy over the triangles of a [`TriMesh`], for closest-point queries, ray
//! casts and box-overlap queries.
//!
//! Construction: top-down binned surface-area heuristic (Wald, "On fast construction of SAH-based
//! bounding volume hierarchies", IEEE Symposium on Interactive Ray Tracing 2007), up to 16 bins along
//! the widest centroid axis, on compact 28-byte records with `f32` triangle boxes (the splits only).
//! Bins are 4-lane arrays (one `minps`/`maxps` per update) and each level costs one pass: the
//! partition of a range bins both halves as it classifies them (the halves' binning depends only on
//! their bounds, which the parent's bins give). The binning and partition of the top ranges run on
//! all threads, subtrees are built in parallel, and each subtree writes its triangles and exact
//! `f64` node boxes as its leaves are made (inner boxes are unions of their children's). The tree
//! depends only on the mesh, never on the thread count. Traversal: depth-first, nearer child first, with pruning against the best hit so
//! far. Closest-point search runs on a 4-wide copy of the tree with `f32` boxes rounded outward
//! (one node = two cache lines), which halves the dependent loads of a query; batches are processed
//! in Morton order, each query seeded with its predecessor's answer.
//!
//! The BVH is derived data: it keeps its own copy of the triangle corners (in the mesh's frame, mm),
//! reordered so that each leaf's triangles are contiguous, and is `Send + Sync`.
//!
//! Ties are broken deterministically: among triangles at exactly the same (computed) distance or ray
//! parameter, the one with the smallest triangle id wins, whatever the traversal order.

use crate::query::{closest_point_triangle, ray_triangle};
use crate::TriMesh;
use jawcad_core::{tol, Aabb, Point3, Vector3};
use rayon::prelude::*;

/// Most triangles in a leaf.
const MAX_LEAF: usize = 8;
/// Ranges at most this long are always leaves.
const MIN_SPLIT: usize = 3;
/// Most SAH bins (a range of `n < N_BINS` triangles uses `n` bins). Ranges are binned along their
/// widest centroid axis only: measured on a 1 M triangle mesh, binning all three axes of small
/// ranges (or 16 bins for them) cost a third of the build time for no gain in closest-point speed.
const N_BINS: usize = 16;
/// Relative cost of visiting a node against testing one triangle (SAH).
const TRAVERSAL_COST: f64 = 1.0;
/// Subtrees with fewer triangles than this are built on one thread.
const PAR_BUILD_MIN: usize = 16_384;
/// Initial capacity of traversal stacks (they grow if a pathological tree is deeper).
const STACK: usize = 64;

/// One node: its box and either two children (`count == 0`, children at `index` and `index + 1`) or
/// a leaf with the triangles at positions `index .. index + count` of the BVH order.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Node {
    pub(crate) min: [f64; 3],
    pub(crate) max: [f64; 3],
    pub(crate) index: u32,
    pub(crate) count: u32,
}

impl Node {
    #[inline(always)]
    pub(crate) fn is_leaf(&self) -> bool {
        self.count > 0
    }

    #[inline(always)]
    pub(crate) fn overlaps(&self, b: &Aabb) -> bool {
        self.min[0] <= b.max.x
            && b.min.x <= self.max[0]
            && self.min[1] <= b.max.y
            && b.min.y <= self.max[1]
            && self.min[2] <= b.max.z
            && b.min.z <= self.max[2]
    }

    #[inline(always)]
    pub(crate) fn overlaps_node(&self, o: &Node) -> bool {
        self.min[0] <= o.max[0]
            && o.min[0] <= self.max[0]
            && self.min[1] <= o.max[1]
            && o.min[1] <= self.max[1]
            && self.min[2] <= o.max[2]
            && o.min[2] <= self.max[2]
    }

    /// Entry parameter of the ray into the box, or `INFINITY` when it misses within `[0, t_max]`.
    #[inline(always)]
    fn ray_entry(&self, o: &[f64; 3], inv: &[f64; 3], t_max: f64) -> f64 {
        let mut t0 = 0.0f64;
        let mut t1 = t_max;
        for k in 0..3 {
            let a = (self.min[k] - o[k]) * inv[k];
            let b = (self.max[k] - o[k]) * inv[k];
            // NaN (0 * inf: origin on a slab plane of a parallel ray) leaves the interval unchanged,
            // which is conservative because boxes are padded.
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
        if t0 <= t1 {
            t0
        } else {
            f64::INFINITY
        }
    }
}

/// An inner node of the 4-wide compact tree used by the closest-point search: the boxes of up to
/// four children in `f32` (rounded outward, so they still bound their triangles; one array per axis),
/// and for each child either a leaf (`count > 0`, triangles `child .. child + count`), an inner node
/// (`count == 0`, `qnodes[child]`) or nothing (`child == u32::MAX`). 128 bytes, two cache lines.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct QNode {
    min: [[f32; 4]; 3],
    max: [[f32; 4]; 3],
    child: [u32; 4],
    count: [u32; 4],
}

const NO_CHILD: u32 = u32::MAX;

/// Largest `f32` not above `v`.
fn f32_down(v: f64) -> f32 {
    // Branch-free (the rounding direction is random, so a branch would mispredict half the time).
    let f = v as f32;
    let lower = if f.is_infinite() { f32::MAX } else { f - f.abs() * f32::EPSILON - f32::MIN_POSITIVE };
    if f64::from(f) > v {
        lower
    } else {
        f
    }
}

/// Smallest `f32` not below `v`.
fn f32_up(v: f64) -> f32 {
    -f32_down(-v)
}

/// `a.max(b)` without the NaN handling (inputs here are never NaN; a NaN query is rejected first).
#[inline(always)]
fn fmax(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

impl QNode {
    /// Squared distances from `p` to the four child boxes (infinite for missing children).
    #[inline(always)]
    fn distances_squared(&self, p: &[f64; 3]) -> [f64; 4] {
        let mut d = [0.0f64; 4];
        for (k, dk) in d.iter_mut().enumerate() {
            let mut s = 0.0;
            for (a, pa) in p.iter().enumerate() {
                let e = fmax(fmax(f64::from(self.min[a][k]) - pa, pa - f64::from(self.max[a][k])), 0.0);
                s += e * e;
            }
            *dk = s;
        }
        d
    }
}

/// The 4-wide compact form of `nodes`: each binary inner node takes its children, and an inner
/// child is replaced by its own two children. A leaf root becomes one node with one child.
fn build_qnodes(nodes: &[Node]) -> Vec<QNode> {
    let Some(root) = nodes.first() else { return Vec::new() };
    let empty = QNode {
        min: [[f32::INFINITY; 4]; 3],
        max: [[f32::NEG_INFINITY; 4]; 3],
        child: [NO_CHILD; 4],
        count: [0; 4],
    };
    let set = |q: &mut QNode, k: usize, n: &Node| {
        for a in 0..3 {
            q.min[a][k] = f32_down(n.min[a]);
            q.max[a][k] = f32_up(n.max[a]);
        }
    };
    if root.is_leaf() {
        let mut q = empty;
        set(&mut q, 0, root);
        q.child[0] = root.index;
        q.count[0] = root.count;
        return vec![q];
    }
    // At most one compact node per binary inner node (about half the nodes).
    let mut out = Vec::with_capacity(nodes.len() / 2 + 1);
    out.push(empty);
    let mut todo = vec![(0usize, 0usize)];
    while let Some((b, slot)) = todo.pop() {
        let l = nodes[b].index as usize;
        let mut kids = [0usize; 4];
        let mut nk = 0;
        for c in [l, l + 1] {
            if nodes[c].is_leaf() {
                kids[nk] = c;
                nk += 1;
            } else {
                let g = nodes[c].index as usize;
                kids[nk] = g;
                kids[nk + 1] = g + 1;
                nk += 2;
            }
        }
        let mut q = empty;
        for (k, &c) in kids[..nk].iter().enumerate() {
            let cn = &nodes[c];
            set(&mut q, k, cn);
            if cn.is_leaf() {
                q.child[k] = cn.index;
                q.count[k] = cn.count;
            } else {
                q.child[k] = out.len() as u32;
                out.push(empty);
            }
        }
        // Left-most child on top of the stack: the walk then follows the node array's layout.
        for k in (0..nk).rev() {
            if q.count[k] == 0 {
                todo.push((kids[k], q.child[k] as usize));
            }
        }
        out[slot] = q;
    }
    out
}

/// The closest point of a mesh to a query point.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ClosestHit {
    /// The closest point on the surface (mesh frame, mm).
    pub point: Point3,
    /// The triangle it lies on (smallest id among exact ties).
    pub triangle: u32,
    /// Squared distance from the query point (mm²).
    pub distance_squared: f64,
    /// Barycentric coordinates of `point` with respect to the triangle's corners in index order.
    pub barycentric: [f64; 3],
}

impl ClosestHit {
    /// Distance from the query point (mm).
    pub fn distance(&self) -> f64 {
        self.distance_squared.sqrt()
    }
}

/// The nearest hit of a ray on a mesh.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct RayHit {
    /// Ray parameter: `point = origin + t dir` (in units of `|dir|`).
    pub t: f64,
    /// The hit point (mesh frame, mm).
    pub point: Point3,
    /// The triangle hit (smallest id among exact ties).
    pub triangle: u32,
    /// Barycentric coordinates of `point` with respect to the triangle's corners in index order.
    pub barycentric: [f64; 3],
}

/// A BVH over the triangles of a mesh (derived data; see the module documentation).
#[derive(Clone, Debug)]
pub struct Bvh {
    pub(crate) nodes: Vec<Node>,
    /// The inner nodes again in a compact form for closest-point search (one cache line each).
    qnodes: Vec<QNode>,
    /// Triangle corners in BVH order.
    pub(crate) tris: Vec<[Point3; 3]>,
    /// Original triangle id of each position in BVH order.
    pub(crate) ids: Vec<u32>,
}

/// Per-triangle build data: the triangle's box in `f32` (nearest rounding; used only to choose
/// splits, the nodes' exact `f64` boxes are computed from the triangles once the tree is known) and
/// its id. 28 bytes: the build reorders these records themselves (not indices into them), so every
/// pass streams through a third of the memory an `f64` record would take. The centroid is used
/// doubled (`min + max`), which changes no split.
#[derive(Clone, Copy)]
struct Prim {
    min: [f32; 3],
    max: [f32; 3],
    id: u32,
}

impl Prim {
    /// Twice the centroid along axis `k`.
    #[inline(always)]
    fn c(&self, k: usize) -> f32 {
        self.min[k] + self.max[k]
    }
}

/// Bounds of a set of triangles: the box of their `f32` boxes and the box of their (doubled)
/// centroids, as 4-lane arrays (lane 3 repeats lane 2 and is never read) so that every update is
/// one `minps`/`maxps`. Also one SAH bin (its count is kept apart). 64 bytes, one cache line.
#[derive(Clone, Copy)]
#[repr(C, align(16))]
struct Bin {
    min: [f32; 4],
    max: [f32; 4],
    cmin: [f32; 4],
    cmax: [f32; 4],
}

const EMPTY_BIN: Bin = Bin {
    min: [f32::INFINITY; 4],
    max: [f32::NEG_INFINITY; 4],
    cmin: [f32::INFINITY; 4],
    cmax: [f32::NEG_INFINITY; 4],
};

/// Lane-wise minimum (a select, so it compiles to `minps`; inputs are never NaN in lanes 0..3
/// that matter, and a NaN lane only ever yields one of its operands).
#[inline(always)]
fn min4(a: &mut [f32; 4], b: &[f32; 4]) {
    for k in 0..4 {
        a[k] = if b[k] < a[k] { b[k] } else { a[k] };
    }
}

/// Lane-wise maximum (`maxps`).
#[inline(always)]
fn max4(a: &mut [f32; 4], b: &[f32; 4]) {
    for k in 0..4 {
        a[k] = if b[k] > a[k] { b[k] } else { a[k] };
    }
}

impl Bin {
    #[inline(always)]
    fn add(&mut self, p: &Prim) {
        let lo = [p.min[0], p.min[1], p.min[2], p.min[2]];
        let hi = [p.max[0], p.max[1], p.max[2], p.max[2]];
        let c = [lo[0] + hi[0], lo[1] + hi[1], lo[2] + hi[2], lo[3] + hi[3]];
        min4(&mut self.min, &lo);
        max4(&mut self.max, &hi);
        min4(&mut self.cmin, &c);
        max4(&mut self.cmax, &c);
    }

    #[inline(always)]
    fn merge(&mut self, o: &Bin) {
        min4(&mut self.min, &o.min);
        max4(&mut self.max, &o.max);
        min4(&mut self.cmin, &o.cmin);
        max4(&mut self.cmax, &o.cmax);
    }
}

/// Box of a range's triangles and box of their (doubled) centroids.
type Bounds = Bin;

/// Union of the bounds held by `bins`.
fn bins_bounds(bins: &[Bin]) -> Bounds {
    let mut b = EMPTY_BIN;
    for bin in bins {
        b.merge(bin);
    }
    b
}

/// Half the surface area of the box `min..max` (lanes 0..3; 0 for an empty box).
#[inline(always)]
fn half_area(min: &[f32; 4], max: &[f32; 4]) -> f64 {
    let dx = f64::from(max[0] - min[0]);
    let dy = f64::from(max[1] - min[1]);
    let dz = f64::from(max[2] - min[2]);
    if dx < 0.0 {
        return 0.0;
    }
    dx * dy + dy * dz + dz * dx
}

#[inline(always)]
fn grow<T: Copy + PartialOrd>(min: &mut [T; 3], max: &mut [T; 3], bmin: &[T; 3], bmax: &[T; 3]) {
    // Selects, not conditional stores: they compile to branch-free `minsd`/`maxsd` (inputs are
    // never NaN).
    for k in 0..3 {
        min[k] = if bmin[k] < min[k] { bmin[k] } else { min[k] };
        max[k] = if bmax[k] > max[k] { bmax[k] } else { max[k] };
    }
}

/// Ranges at least this long are binned and bounded on all threads.
const PAR_BIN_MIN: usize = 1 << 17;
/// Chunk length of the parallel passes over a long range.
const PAR_CHUNK: usize = 1 << 14;
/// Ranges at least this long are binned into two interleaved sets of bins (even and odd
/// positions), merged at the end: neighbouring triangles usually fall in the same bin, and two sets
/// halve the chain of dependent read-modify-writes through it. The unions are exact, so the bins
/// are the same.
const TWO_SET_MIN: usize = 64;

/// Bounds of a range: box of the triangles and box of their centroids.
fn range_bounds(prims: &[Prim]) -> Bounds {
    let one = |ps: &[Prim]| {
        let mut a = EMPTY_BIN;
        let mut b = EMPTY_BIN;
        let mut it = ps.chunks_exact(2);
        for pq in &mut it {
            a.add(&pq[0]);
            b.add(&pq[1]);
        }
        for p in it.remainder() {
            a.add(p);
        }
        a.merge(&b);
        a
    };
    // Min/max unions are exact, so the parallel reduction is order-independent.
    if prims.len() >= PAR_BIN_MIN {
        prims.par_chunks(PAR_CHUNK).map(one).reduce(
            || EMPTY_BIN,
            |mut a, b| {
                a.merge(&b);
                a
            },
        )
    } else {
        one(prims)
    }
}

/// Bins along axis `k` (bin of a centroid: `(c - c0) * scale`, clamped). `c >= c0` and the
/// product is at most about `nb`, so the `i32` conversion cannot saturate; a NaN (from infinite
/// `f32` boxes) gives bin 0, as before.
#[inline(always)]
fn bin_of(c: f32, c0: f32, scale: f32, nb: usize) -> usize {
    (((c - c0) * scale) as i32).clamp(0, nb as i32 - 1) as usize
}

/// How a range is binned: along `axis`, bin of a doubled centroid `c` is `bin_of(c, c0, scale, nb)`.
/// A function of the range's length and bounds only.
#[derive(Clone, Copy)]
struct Params {
    axis: usize,
    c0: f32,
    scale: f32,
    nb: usize,
}

impl Params {
    /// Binning of a range of `n` triangles with bounds `b`: `None` for a range that is always a
    /// leaf (`n <= MIN_SPLIT`) or whose centroids all fall in one bin.
    #[inline]
    fn of(n: usize, b: &Bounds) -> Option<Params> {
        if n <= MIN_SPLIT {
            return None;
        }
        // Binned SAH along the axis of largest centroid extent.
        let nb = n.min(N_BINS);
        let (cmin, cmax) = (&b.cmin, &b.cmax);
        let axis = (0..3).fold(0, |w, k| if cmax[k] - cmin[k] > cmax[w] - cmin[w] { k } else { w });
        let scale = nb as f32 / (cmax[axis] - cmin[axis]);
        (scale > 0.0 && scale.is_finite()).then_some(Params { axis, c0: cmin[axis], scale, nb })
    }

    #[inline(always)]
    fn bin(&self, p: &Prim) -> usize {
        bin_of(p.c(self.axis), self.c0, self.scale, self.nb)
    }
}

/// SAH bins of a range: bounds and counts of the first `nb` bins (the others are unused).
#[derive(Clone, Copy)]
struct Bins {
    b: [Bin; N_BINS],
    n: [u32; N_BINS],
}

impl Bins {
    const EMPTY: Bins = Bins { b: [EMPTY_BIN; N_BINS], n: [0; N_BINS] };

    /// Empties the first `nb` bins (the others are never read).
    #[inline(always)]
    fn reset(&mut self, nb: usize) {
        self.b[..nb].fill(EMPTY_BIN);
        self.n[..nb].fill(0);
    }

    #[inline(always)]
    fn add(&mut self, i: usize, p: &Prim) {
        self.n[i] += 1;
        self.b[i].add(p);
    }
}

/// Bins `prims` as `pp` says into `out` (one pass; on all threads for long ranges).
fn fill_bins(prims: &[Prim], pp: &Params, out: &mut Bins) {
    let nb = pp.nb;
    let one = |ps: &[Prim], out: &mut Bins| {
        out.reset(nb);
        if ps.len() >= TWO_SET_MIN {
            let mut odd = [EMPTY_BIN; N_BINS];
            let mut it = ps.chunks_exact(2);
            for pq in &mut it {
                let i = pp.bin(&pq[0]);
                let j = pp.bin(&pq[1]);
                out.add(i, &pq[0]);
                out.n[j] += 1;
                odd[j].add(&pq[1]);
            }
            for p in it.remainder() {
                out.add(pp.bin(p), p);
            }
            for (x, y) in out.b[..nb].iter_mut().zip(&odd) {
                x.merge(y);
            }
        } else {
            for p in ps {
                out.add(pp.bin(p), p);
            }
        }
    };
    if prims.len() >= PAR_BIN_MIN {
        let parts: Vec<Bins> = prims
            .par_chunks(PAR_CHUNK)
            .map(|c| {
                let mut b = Bins::EMPTY;
                one(c, &mut b);
                b
            })
            .collect();
        out.reset(nb);
        for p in &parts {
            for i in 0..nb {
                out.b[i].merge(&p.b[i]);
                out.n[i] += p.n[i];
            }
        }
    } else {
        one(prims, out);
    }
}

/// The best SAH split of `n` triangles binned in `bins` (`nb` bins): (cost, bins on the left,
/// triangles on the left, bounds of the left and right halves), or `None` when every centroid falls
/// in one bin.
fn sah(bins: &Bins, n: usize, nb: usize) -> Option<(f64, usize, usize, Bounds, Bounds)> {
    let mut right_cost = [0.0f64; N_BINS];
    let mut r = EMPTY_BIN;
    let mut rn = 0u32;
    for b in (1..nb).rev() {
        min4(&mut r.min, &bins.b[b].min);
        max4(&mut r.max, &bins.b[b].max);
        rn += bins.n[b];
        right_cost[b] = half_area(&r.min, &r.max) * rn as f64;
    }
    let mut l = EMPTY_BIN;
    let mut ln = 0u32;
    let mut best: Option<(f64, usize, u32)> = None;
    for b in 0..nb - 1 {
        min4(&mut l.min, &bins.b[b].min);
        max4(&mut l.max, &bins.b[b].max);
        ln += bins.n[b];
        if ln == 0 || ln as usize == n {
            continue;
        }
        let cost = half_area(&l.min, &l.max) * ln as f64 + right_cost[b + 1];
        if best.is_none_or(|(c, _, _)| cost < c) {
            best = Some((cost, b + 1, ln));
        }
    }
    best.map(|(cost, l, ln)| (cost, l, ln as usize, bins_bounds(&bins.b[..l]), bins_bounds(&bins.b[l..nb])))
}

/// A split: position, the bounds of both halves and whether the halves' bins were filled on the
/// way (left, right).
type Split = Option<(usize, Bounds, Bounds, bool, bool)>;

/// Decides how to split `prims` with bounds `bounds` (SAH on the bins in `cur`, which are filled
/// here unless `have`), partitions it in place (using `scratch`, of the same length, for long
/// ranges) and returns the split, or `None` for a leaf. The halves' bounds come from the bins, and a
/// sequential partition bins each half as it goes (the left half into `cur`, the right one into
/// `right`, as [`Params::of`] says for each half), so each level of the tree costs one pass.
fn split_range(
    prims: &mut [Prim],
    bounds: &Bounds,
    have: bool,
    cur: &mut Bins,
    right: &mut Bins,
    scratch: &mut [Prim],
) -> Split {
    let n = prims.len();
    if n <= MIN_SPLIT {
        return None;
    }
    let area = half_area(&bounds.min, &bounds.max);
    let pp = Params::of(n, bounds);
    let best = pp.and_then(|pp| {
        if !have {
            fill_bins(prims, &pp, cur);
        }
        sah(cur, n, pp.nb)
    });
    match (best, pp) {
        (Some((cost, left_bins, n_left, lb, rb)), Some(pp)) => {
            let split_cost = TRAVERSAL_COST * area + cost;
            if n <= MAX_LEAF && split_cost >= area * n as f64 {
                return None;
            }
            if n >= PAR_BIN_MIN {
                let mid = partition_par(prims, scratch, |p: &Prim| pp.bin(p) < left_bins);
                return Some((mid, lb, rb, false, false));
            }
            let lp = Params::of(n_left, &lb);
            let rp = Params::of(n - n_left, &rb);
            if let Some(lp) = &lp {
                cur.reset(lp.nb);
            }
            if let Some(rp) = &rp {
                right.reset(rp.nb);
            }
            let mid = partition_binned(prims, &pp, left_bins, (lp.as_ref(), cur), (rp.as_ref(), right));
            debug_assert_eq!(mid, n_left);
            Some((mid, lb, rb, lp.is_some(), rp.is_some()))
        }
        _ => {
            // All centroids coincide: halve by position (only reached for n > MIN_SPLIT).
            if n <= MAX_LEAF {
                None
            } else {
                let m = n / 2;
                Some((m, range_bounds(&prims[..m]), range_bounds(&prims[m..]), false, false))
            }
        }
    }
}

/// Where a partition bins one half: its binning (`None`: not binned) and its bins.
type HalfBins<'a> = (Option<&'a Params>, &'a mut Bins);

/// In-place partition of `idx` by `pp.bin(p) < left_bins` (those come first; returns how many),
/// binning every element into its half's bins as it is classified. Hoare's scheme: only misplaced
/// pairs are swapped, and every element is classified exactly once.
fn partition_binned(idx: &mut [Prim], pp: &Params, left_bins: usize, l: HalfBins, r: HalfBins) -> usize {
    let (lp, lb) = l;
    let (rp, rb) = r;
    let left = |p: &Prim| pp.bin(p) < left_bins;
    let mut i = 0;
    let mut j = idx.len();
    loop {
        while i < j && left(&idx[i]) {
            if let Some(lp) = lp {
                lb.add(lp.bin(&idx[i]), &idx[i]);
            }
            i += 1;
        }
        while i < j && !left(&idx[j - 1]) {
            if let Some(rp) = rp {
                rb.add(rp.bin(&idx[j - 1]), &idx[j - 1]);
            }
            j -= 1;
        }
        if i >= j {
            return i;
        }
        idx.swap(i, j - 1);
        if let Some(lp) = lp {
            lb.add(lp.bin(&idx[i]), &idx[i]);
        }
        if let Some(rp) = rp {
            rb.add(rp.bin(&idx[j - 1]), &idx[j - 1]);
        }
        i += 1;
        j -= 1;
    }
}

/// Stable partition on all threads through `scratch` (same length): count per chunk, scatter into
/// `scratch` at prefix-sum offsets, copy back. The result does not depend on the thread count.
fn partition_par(prims: &mut [Prim], scratch: &mut [Prim], left: impl Fn(&Prim) -> bool + Sync) -> usize {
    let counts: Vec<usize> =
        prims.par_chunks(PAR_CHUNK).map(|c| c.iter().filter(|p| left(p)).count()).collect();
    let n_left: usize = counts.iter().sum();
    // Split `scratch` into, per chunk, its left slice and its right slice (in chunk order).
    let (mut sl, mut sr) = scratch.split_at_mut(n_left);
    let mut outs: Vec<(&mut [Prim], &mut [Prim])> = Vec::with_capacity(counts.len());
    for (chunk, &cl) in prims.chunks(PAR_CHUNK).zip(&counts) {
        let (a, rest_l) = std::mem::take(&mut sl).split_at_mut(cl);
        let (b, rest_r) = std::mem::take(&mut sr).split_at_mut(chunk.len() - cl);
        sl = rest_l;
        sr = rest_r;
        outs.push((a, b));
    }
    prims.par_chunks(PAR_CHUNK).zip(outs.into_par_iter()).for_each(|(chunk, (a, b))| {
        let (mut i, mut j) = (0, 0);
        for p in chunk {
            if left(p) {
                a[i] = *p;
                i += 1;
            } else {
                b[j] = *p;
                j += 1;
            }
        }
    });
    prims
        .par_chunks_mut(PAR_CHUNK)
        .zip(scratch.par_chunks(PAR_CHUNK))
        .for_each(|(d, s)| d.copy_from_slice(s));
    n_left
}

/// A placeholder node (boxes are filled in once the tree is complete).
const BLANK: Node = Node { min: [0.0; 3], max: [0.0; 3], index: 0, count: 0 };

/// What the leaves are made from: the mesh and the box padding.
struct Ctx<'a> {
    pos: &'a [Point3],
    tri: &'a [[u32; 3]],
    pad: f64,
}

/// Outputs of a range in BVH order: triangle corners and ids (same length as its prims).
struct Out<'a> {
    tris: &'a mut [[Point3; 3]],
    ids: &'a mut [u32],
}

impl Out<'_> {
    fn split_at(&mut self, m: usize) -> (Out<'_>, Out<'_>) {
        let (ta, tb) = self.tris.split_at_mut(m);
        let (ia, ib) = self.ids.split_at_mut(m);
        (Out { tris: ta, ids: ia }, Out { tris: tb, ids: ib })
    }
}

/// A leaf over `prims` (at positions `s ..` of `out`, `base + s ..` of the BVH order): writes its
/// triangles' corners and ids and returns the node with its exact box, padded by `ctx.pad`.
fn make_leaf(prims: &[Prim], s: usize, base: usize, out: &mut Out, ctx: &Ctx) -> Node {
    let (mut min, mut max) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for (k, p) in prims.iter().enumerate() {
        let t = ctx.tri[p.id as usize];
        let c = [ctx.pos[t[0] as usize], ctx.pos[t[1] as usize], ctx.pos[t[2] as usize]];
        for q in &c {
            let a = arr(q);
            grow(&mut min, &mut max, &a, &a);
        }
        out.tris[s + k] = c;
        out.ids[s + k] = p.id;
    }
    for k in 0..3 {
        min[k] -= ctx.pad;
        max[k] += ctx.pad;
    }
    Node { min, max, index: (base + s) as u32, count: prims.len() as u32 }
}

/// Sets the box of every inner node of `nodes` (children follow their parents) to the union of its
/// children's.
fn union_boxes(nodes: &mut [Node]) {
    for i in (0..nodes.len()).rev() {
        let nd = nodes[i];
        if !nd.is_leaf() {
            let (l, r) = (&nodes[nd.index as usize], &nodes[nd.index as usize + 1]);
            let (mut min, mut max) = (l.min, l.max);
            grow(&mut min, &mut max, &r.min, &r.max);
            nodes[i].min = min;
            nodes[i].max = max;
        }
    }
}

/// A range still to be built: its node, positions `s .. e`, bounds, and its slot in the stack of
/// bins with whether that holds the range's bins.
struct Task {
    node: usize,
    s: usize,
    e: usize,
    bounds: Bounds,
    slot: usize,
    have: bool,
}

/// Builds the subtree of `idx` (positions `base ..` of the BVH order) on one thread, starting from
/// the root's bins when `bins` holds them, writing the triangles into `res`. The returned nodes have
/// their root at 0, child indices relative to it and their exact boxes.
fn build_seq(
    idx: &mut [Prim],
    bounds: Bounds,
    bins: Option<Box<Bins>>,
    base: usize,
    res: &mut Out,
    ctx: &Ctx,
) -> Vec<Node> {
    // A binary tree over n >= 1 triangles has at most 2n - 1 nodes.
    let mut out = Vec::with_capacity(2 * idx.len());
    out.push(BLANK);
    let mut todo: Vec<Task> = Vec::with_capacity(STACK);
    // Bins of pending ranges, one slot per pending right half plus the current range's: a range's
    // left half inherits its slot, its right half takes the next free one. Slots above a popped
    // task's belong to finished ranges.
    let have = bins.is_some();
    let mut slots: Vec<Bins> = vec![bins.map_or(Bins::EMPTY, |b| *b)];
    let mut top = 1;
    // The left half is built next without a trip through the stack (the node order is that of a
    // depth-first walk that pushes the right half, then the left).
    let mut next = Some(Task { node: 0, s: 0, e: idx.len(), bounds, slot: 0, have });
    loop {
        let t = match next.take() {
            Some(t) => t,
            None => match todo.pop() {
                Some(t) => {
                    top = t.slot + 1;
                    t
                }
                None => break,
            },
        };
        if top == slots.len() {
            slots.push(Bins::EMPTY);
        }
        let (lo, hi) = slots.split_at_mut(top);
        let (s, e) = (t.s, t.e);
        let mut nd = BLANK;
        match split_range(&mut idx[s..e], &t.bounds, t.have, &mut lo[t.slot], &mut hi[0], &mut []) {
            None => nd = make_leaf(&idx[s..e], s, base, res, ctx),
            Some((m, lb, rb, lhave, rhave)) => {
                let l = out.len();
                out.push(BLANK);
                out.push(BLANK);
                nd.index = l as u32;
                todo.push(Task { node: l + 1, s: s + m, e, bounds: rb, slot: top, have: rhave });
                top += 1;
                next = Some(Task { node: l, s, e: s + m, bounds: lb, slot: t.slot, have: lhave });
            }
        }
        out[t.node] = nd;
    }
    union_boxes(&mut out);
    out
}

/// The top of the tree, built in parallel: splits of large ranges with their halves, down to
/// sequentially built subtrees.
enum Top {
    Split(Box<(Top, Top)>),
    Seq(Vec<Node>),
}

/// Builds in parallel: large ranges are split here and their halves built with `rayon::join`.
fn build_par(
    idx: &mut [Prim],
    scratch: &mut [Prim],
    bounds: Bounds,
    bins: Option<Box<Bins>>,
    base: usize,
    mut res: Out,
    ctx: &Ctx,
) -> Top {
    if idx.len() < PAR_BUILD_MIN {
        return Top::Seq(build_seq(idx, bounds, bins, base, &mut res, ctx));
    }
    let have = bins.is_some();
    let mut cur = bins.unwrap_or_else(|| Box::new(Bins::EMPTY));
    let mut right = Box::new(Bins::EMPTY);
    let Some((m, lb, rb, lhave, rhave)) = split_range(idx, &bounds, have, &mut cur, &mut right, scratch)
    else {
        return Top::Seq(vec![make_leaf(idx, 0, base, &mut res, ctx)]);
    };
    let (lbins, rbins) = (lhave.then_some(cur), rhave.then_some(right));
    let (li, ri) = idx.split_at_mut(m);
    // `scratch` is empty when the whole mesh is too small for parallel partitions.
    let (ls, rs) = if scratch.is_empty() { (&mut [][..], &mut [][..]) } else { scratch.split_at_mut(m) };
    let (lo, ro) = res.split_at(m);
    let (l, r) = rayon::join(
        || build_par(li, ls, lb, lbins, base, lo, ctx),
        || build_par(ri, rs, rb, rbins, base + m, ro, ctx),
    );
    Top::Split(Box::new((l, r)))
}

/// Number of nodes of the tree `t`.
fn top_len(t: &Top) -> usize {
    match t {
        Top::Split(lr) => 1 + top_len(&lr.0) + top_len(&lr.1),
        Top::Seq(v) => v.len(),
    }
}

/// Writes `t` into `out` with its root at `out[slot]`: a split takes two fresh slots for its
/// children (`[root, l.root, r.root, l.rest.., r.rest..]`), a sequential subtree is appended.
fn flatten(t: Top, out: &mut Vec<Node>, slot: usize) {
    match t {
        Top::Split(lr) => {
            let c = out.len();
            out.push(BLANK);
            out.push(BLANK);
            out[slot] = Node { index: c as u32, ..BLANK };
            let (l, r) = *lr;
            flatten(l, out, c);
            flatten(r, out, c + 1);
            let (mut min, mut max) = (out[c].min, out[c].max);
            grow(&mut min, &mut max, &out[c + 1].min, &out[c + 1].max);
            out[slot].min = min;
            out[slot].max = max;
        }
        Top::Seq(v) => {
            let off = (out.len() - 1) as u32; // node k >= 1 goes to k + off
            let shift = |mut nd: Node| {
                if !nd.is_leaf() {
                    nd.index += off;
                }
                nd
            };
            out[slot] = shift(v[0]);
            out.extend(v[1..].iter().map(|&nd| shift(nd)));
        }
    }
}

/// Interleaves the low 21 bits of three integers (x in bit 0).
#[inline]
fn morton3(x: u64, y: u64, z: u64) -> u64 {
    fn spread(mut v: u64) -> u64 {
        v &= 0x1f_ffff;
        v = (v | v << 32) & 0x1f00000000ffff;
        v = (v | v << 16) & 0x1f0000ff0000ff;
        v = (v | v << 8) & 0x100f00f00f00f00f;
        v = (v | v << 4) & 0x10c30c30c30c30c3;
        v = (v | v << 2) & 0x1249249249249249;
        v
    }
    spread(x) | spread(y) << 1 | spread(z) << 2
}

#[inline(always)]
fn finite(p: &Point3) -> bool {
    p.x.is_finite() && p.y.is_finite() && p.z.is_finite()
}

#[inline(always)]
fn arr(p: &Point3) -> [f64; 3] {
    [p.x, p.y, p.z]
}

/// The best hit so far of a closest-point search, ordered by (distance², triangle id).
#[derive(Clone, Copy)]
struct Best {
    d2: f64,
    pos: u32,
    id: u32,
    point: Point3,
    bary: [f64; 3],
}

impl Bvh {
    /// Builds the BVH of `mesh` (deterministic; parallel for large meshes). An empty mesh gives an
    /// empty BVH whose queries return `None`.
    pub fn build(mesh: &TriMesh) -> Bvh {
        let n = mesh.n_triangles();
        if n == 0 {
            return Bvh { nodes: Vec::new(), qnodes: Vec::new(), tris: Vec::new(), ids: Vec::new() };
        }
        let pos = mesh.positions();
        let tri = mesh.triangles();
        // Largest |coordinate| (exact, so any order; four lanes so that it vectorises).
        let scale = pos
            .iter()
            .fold([0.0f64; 4], |m, p| {
                let a = [p.x.abs(), p.y.abs(), p.z.abs(), 0.0];
                std::array::from_fn(|k| if a[k] > m[k] { a[k] } else { m[k] })
            })
            .into_iter()
            .fold(0.0f64, fmax);
        let pad = tol::BVH_BOX_PAD_REL * scale.max(1.0);
        let mut prims: Vec<Prim> = tri
            .par_iter()
            .enumerate()
            .map(|(id, t)| {
                let a = arr(&pos[t[0] as usize]);
                let b = arr(&pos[t[1] as usize]);
                let c = arr(&pos[t[2] as usize]);
                let mut min = a;
                let mut max = a;
                grow(&mut min, &mut max, &b, &b);
                grow(&mut min, &mut max, &c, &c);
                Prim { min: min.map(|v| v as f32), max: max.map(|v| v as f32), id: id as u32 }
            })
            .collect();
        let bounds = range_bounds(&prims);
        let mut scratch: Vec<Prim> =
            if n >= PAR_BIN_MIN { prims.par_iter().copied().collect() } else { Vec::new() };
        let mut tris = vec![[Point3::origin(); 3]; n];
        let mut idx = vec![0u32; n];
        let ctx = Ctx { pos, tri, pad };
        let res = Out { tris: &mut tris, ids: &mut idx };
        let top = build_par(&mut prims, &mut scratch, bounds, None, 0, res, &ctx);
        drop(scratch);
        drop(prims);
        let mut nodes = Vec::with_capacity(top_len(&top));
        nodes.push(BLANK);
        flatten(top, &mut nodes, 0);
        let qnodes = build_qnodes(&nodes);
        Bvh { nodes, qnodes, tris, ids: idx }
    }

    /// Number of triangles.
    pub fn n_triangles(&self) -> usize {
        self.ids.len()
    }

    /// Number of nodes (for statistics).
    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// The box of the whole mesh (padded slightly, see the module documentation); `None` when empty.
    pub fn bounds(&self) -> Option<Aabb> {
        self.nodes.first().map(|n| Aabb {
            min: Point3::new(n.min[0], n.min[1], n.min[2]),
            max: Point3::new(n.max[0], n.max[1], n.max[2]),
        })
    }

    /// The closest point of the surface to `p`; `None` only for an empty mesh or a non-finite `p`.
    pub fn closest_point(&self, p: &Point3) -> Option<ClosestHit> {
        self.closest_point_within(p, f64::INFINITY)
    }

    /// The closest point of the surface to `p` if it is at distance² at most `max_d2` (mm²).
    pub fn closest_point_within(&self, p: &Point3, max_d2: f64) -> Option<ClosestHit> {
        if !finite(p) {
            return None;
        }
        let mut best = Best { d2: max_d2, pos: u32::MAX, id: u32::MAX, point: *p, bary: [0.0; 3] };
        self.closest_search(p, &mut best, &mut Vec::new());
        (best.pos != u32::MAX).then_some(ClosestHit {
            point: best.point,
            triangle: best.id,
            distance_squared: best.d2,
            barycentric: best.bary,
        })
    }

    /// Closest points of many query points, in parallel; `out[i]` answers `ps[i]`. Identical to calling
    /// [`Bvh::closest_point`] on each point, whatever the thread count.
    pub fn closest_points(&self, ps: &[Point3]) -> Vec<Option<ClosestHit>> {
        let mut out = vec![None; ps.len()];
        self.closest_points_into(ps, &mut out);
        out
    }

    /// [`Bvh::closest_points`] into a caller's buffer: `out[i]` answers `ps[i]` for
    /// `i < min(ps.len(), out.len())`; other entries are left untouched.
    ///
    /// The queries are processed in Morton (Z-curve) order of their positions, in fixed-size chunks,
    /// each query seeded with the previous query's triangle: neighbouring queries then reuse the same
    /// cached nodes and start with a tight bound. Ties are broken by triangle id, so every answer is
    /// the one [`Bvh::closest_point`] gives.
    pub fn closest_points_into(&self, ps: &[Point3], out: &mut [Option<ClosestHit>]) {
        const CHUNK: usize = 256;
        let n = ps.len().min(out.len());
        let Some(root) = self.nodes.first() else {
            out[..n].iter_mut().for_each(|o| *o = None);
            return;
        };
        // Morton keys (10 bits per axis over the mesh's box; points outside are clamped onto it)
        // with the query index in the low 32 bits: one u64 sort, ties impossible.
        let lo = root.min;
        let ext = [root.max[0] - lo[0], root.max[1] - lo[1], root.max[2] - lo[2]];
        let scale: [f64; 3] = std::array::from_fn(|k| if ext[k] > 0.0 { 1023.0 / ext[k] } else { 0.0 });
        let mut order: Vec<u64> = ps[..n]
            .par_iter()
            .enumerate()
            .map(|(i, p)| {
                let q = |v: f64, k: usize| ((v - lo[k]) * scale[k]).clamp(0.0, 1023.0) as u64;
                morton3(q(p.x, 0), q(p.y, 1), q(p.z, 2)) << 32 | i as u64
            })
            .collect();
        order.par_sort_unstable();
        let sp: Vec<Point3> = order.par_iter().map(|&k| ps[k as u32 as usize]).collect();
        let mut sorted: Vec<Option<ClosestHit>> = vec![None; n];
        sorted.par_chunks_mut(CHUNK).zip(sp.par_chunks(CHUNK)).for_each(|(o, p)| {
            let mut prev: Option<u32> = None;
            let mut stack = Vec::with_capacity(STACK);
            for (oi, pi) in o.iter_mut().zip(p) {
                let h = self.closest_seeded(pi, prev, &mut stack);
                prev = h.map(|h| h.pos);
                *oi = h.map(|h| ClosestHit {
                    point: h.point,
                    triangle: h.id,
                    distance_squared: h.d2,
                    barycentric: h.bary,
                });
            }
        });
        // Back to input order: inverse permutation, then a parallel gather.
        let mut inv = vec![0u32; n];
        for (k, &key) in order.iter().enumerate() {
            inv[key as u32 as usize] = k as u32;
        }
        out[..n].par_iter_mut().zip(inv.par_iter()).for_each(|(o, &k)| *o = sorted[k as usize]);
    }

    /// Closest search that starts from the triangle at BVH position `seed` (the previous query's
    /// answer): a close upper bound prunes most of the tree. Ties are still broken by id, so the
    /// answer equals the unseeded one.
    #[inline]
    fn closest_seeded(&self, p: &Point3, seed: Option<u32>, stack: &mut Vec<(u32, f64)>) -> Option<Best> {
        if self.nodes.is_empty() || !finite(p) {
            return None;
        }
        let mut best = Best { d2: f64::INFINITY, pos: u32::MAX, id: u32::MAX, point: *p, bary: [0.0; 3] };
        if let Some(s) = seed {
            let [a, b, c] = &self.tris[s as usize];
            let r = closest_point_triangle(p, a, b, c);
            best = Best {
                d2: r.distance_squared,
                pos: s,
                id: self.ids[s as usize],
                point: r.point,
                bary: r.barycentric,
            };
        }
        self.closest_search(p, &mut best, stack);
        Some(best)
    }

    /// Depth-first closest-point search over the compact nodes, nearer child first, improving `best`
    /// in place. Leaf children are searched as soon as they are reached.
    #[inline]
    fn closest_search(&self, p: &Point3, best: &mut Best, stack: &mut Vec<(u32, f64)>) {
        if self.qnodes.is_empty() {
            return;
        }
        let pa = arr(p);
        stack.clear();
        let mut node = 0u32;
        loop {
            let q = &self.qnodes[node as usize];
            let d = q.distances_squared(&pa);
            // Children that may hold a better hit, nearest first (insertion sort of at most four).
            let mut idx = [0usize; 4];
            let mut m = 0;
            for k in 0..4 {
                if q.child[k] != NO_CHILD && d[k] <= best.d2 {
                    let mut j = m;
                    while j > 0 && d[idx[j - 1]] > d[k] {
                        idx[j] = idx[j - 1];
                        j -= 1;
                    }
                    idx[j] = k;
                    m += 1;
                }
            }
            let mut inner = [(0u32, 0.0f64); 4];
            let mut ni = 0;
            for &k in &idx[..m] {
                if d[k] > best.d2 {
                    continue;
                }
                if q.count[k] > 0 {
                    let s = q.child[k] as usize;
                    self.search_leaf(p, s, s + q.count[k] as usize, best);
                } else {
                    inner[ni] = (q.child[k], d[k]);
                    ni += 1;
                }
            }
            if ni > 0 {
                for j in (1..ni).rev() {
                    stack.push(inner[j]);
                }
                node = inner[0].0;
                continue;
            }
            // Pop the next node that can still hold a better hit.
            loop {
                let Some((n, dn)) = stack.pop() else { return };
                if dn <= best.d2 {
                    node = n;
                    break;
                }
            }
        }
    }

    #[inline(always)]
    fn search_leaf(&self, p: &Point3, s: usize, e: usize, best: &mut Best) {
        for (k, [a, b, c]) in self.tris[s..e].iter().enumerate() {
            let r = closest_point_triangle(p, a, b, c);
            if r.distance_squared <= best.d2 {
                let id = self.ids[s + k];
                if r.distance_squared < best.d2 || id < best.id {
                    *best = Best {
                        d2: r.distance_squared,
                        pos: (s + k) as u32,
                        id,
                        point: r.point,
                        bary: r.barycentric,
                    };
                }
            }
        }
    }

    /// The nearest hit of the ray `origin + t dir`, `0 <= t <= max_t` (both faces count). `dir` need not
    /// be unit length; `t` is in units of `|dir|`. `None` when nothing is hit or `dir` is zero.
    pub fn ray_cast(&self, origin: &Point3, dir: &Vector3, max_t: f64) -> Option<RayHit> {
        let root = self.nodes.first()?;
        if dir.norm_squared() == 0.0 || max_t.is_nan() {
            return None;
        }
        let o = arr(origin);
        let inv = [1.0 / dir.x, 1.0 / dir.y, 1.0 / dir.z];
        let mut best_t = max_t;
        let mut best: Option<(u32, [f64; 3])> = None;
        let mut best_id = u32::MAX;
        if root.ray_entry(&o, &inv, best_t) == f64::INFINITY {
            return None;
        }
        let mut stack: Vec<(u32, f64)> = Vec::with_capacity(STACK);
        let mut node = 0u32;
        loop {
            let nd = &self.nodes[node as usize];
            if nd.is_leaf() {
                let s = nd.index as usize;
                for k in s..s + nd.count as usize {
                    let [a, b, c] = &self.tris[k];
                    if let Some(h) = ray_triangle(origin, dir, a, b, c, 0.0, best_t) {
                        let id = self.ids[k];
                        if h.t < best_t || best.is_none() || id < best_id {
                            best_t = h.t;
                            best_id = id;
                            best = Some((id, h.barycentric));
                        }
                    }
                }
            } else {
                let l = nd.index;
                let tl = self.nodes[l as usize].ray_entry(&o, &inv, best_t);
                let tr = self.nodes[l as usize + 1].ray_entry(&o, &inv, best_t);
                let (near, tn, far, tf) = if tl <= tr { (l, tl, l + 1, tr) } else { (l + 1, tr, l, tl) };
                if tn < f64::INFINITY && tn <= best_t {
                    if tf < f64::INFINITY && tf <= best_t {
                        stack.push((far, tf));
                    }
                    node = near;
                    continue;
                }
            }
            loop {
                let Some((n, t)) = stack.pop() else {
                    return best.map(|(id, bary)| RayHit {
                        t: best_t,
                        point: origin + dir * best_t,
                        triangle: id,
                        barycentric: bary,
                    });
                };
                if t <= best_t {
                    node = n;
                    break;
                }
            }
        }
    }

    /// Calls `f` with the id of every triangle whose bounding box overlaps `aabb` (touching counts),
    /// in traversal order.
    pub fn for_each_overlapping(&self, aabb: &Aabb, mut f: impl FnMut(u32)) {
        if self.nodes.is_empty() || aabb.is_empty() {
            return;
        }
        let mut stack: Vec<u32> = Vec::with_capacity(STACK);
        stack.push(0);
        while let Some(n) = stack.pop() {
            let nd = &self.nodes[n as usize];
            if !nd.overlaps(aabb) {
                continue;
            }
            if nd.is_leaf() {
                let s = nd.index as usize;
                for k in s..s + nd.count as usize {
                    let [a, b, c] = &self.tris[k];
                    let tb = Aabb { min: a.inf(b).inf(c), max: a.sup(b).sup(c) };
                    if tb.intersects(aabb) {
                        f(self.ids[k]);
                    }
                }
            } else {
                stack.push(nd.index + 1);
                stack.push(nd.index);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> TriMesh {
        // A wavy n×n grid over [0, n]² (mm).
        let mut p = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                let (x, y) = (i as f64, j as f64);
                p.push(Point3::new(x, y, (0.7 * x).sin() * (0.4 * y).cos()));
            }
        }
        let mut t = Vec::new();
        let w = (n + 1) as u32;
        for j in 0..n as u32 {
            for i in 0..n as u32 {
                let a = j * w + i;
                t.push([a, a + 1, a + w + 1]);
                t.push([a, a + w + 1, a + w]);
            }
        }
        TriMesh::new(p, t).unwrap()
    }

    #[test]
    fn every_triangle_is_in_exactly_one_leaf() {
        let m = grid(40);
        let b = Bvh::build(&m);
        let mut seen = vec![0u32; m.n_triangles()];
        for nd in b.nodes.iter().filter(|n| n.is_leaf()) {
            for k in nd.index..nd.index + nd.count {
                seen[b.ids[k as usize] as usize] += 1;
            }
        }
        assert!(seen.iter().all(|&s| s == 1));
    }

    #[test]
    fn large_tree_is_valid_exact_and_independent_of_thread_count() {
        // 2·260² = 135 200 triangles: above PAR_BIN_MIN, so the parallel binning and partition run.
        let m = grid(260);
        assert!(m.n_triangles() >= PAR_BIN_MIN);
        let pool = |t| rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap();
        let b = pool(1).install(|| Bvh::build(&m));
        let b3 = pool(3).install(|| Bvh::build(&m));
        assert_eq!(b.ids, b3.ids);
        assert_eq!(b.nodes.len(), b3.nodes.len());
        for (x, y) in b.nodes.iter().zip(&b3.nodes) {
            assert_eq!((x.min, x.max, x.index, x.count), (y.min, y.max, y.index, y.count));
        }
        // Every triangle in exactly one leaf, with its own corners; every box holds its leaf's
        // corners or its children's boxes.
        let mut seen = vec![0u32; m.n_triangles()];
        for nd in &b.nodes {
            let inside =
                |lo: &[f64; 3], hi: &[f64; 3]| (0..3).all(|k| nd.min[k] <= lo[k] && hi[k] <= nd.max[k]);
            if nd.is_leaf() {
                for k in nd.index as usize..(nd.index + nd.count) as usize {
                    seen[b.ids[k] as usize] += 1;
                    assert_eq!(b.tris[k], m.triangle(b.ids[k] as usize));
                    assert!(b.tris[k].iter().all(|p| inside(&arr(p), &arr(p))));
                }
            } else {
                for c in [nd.index, nd.index + 1] {
                    let c = &b.nodes[c as usize];
                    assert!(inside(&c.min, &c.max));
                }
            }
        }
        assert!(seen.iter().all(|&s| s == 1));
        // Closest points against brute force.
        for i in 0..20 {
            let p = Point3::new(13.1 * i as f64 - 3.0, 250.0 - 11.7 * i as f64, 0.3 * i as f64 - 3.0);
            let mut bd = f64::INFINITY;
            let mut bt = u32::MAX;
            for t in 0..m.n_triangles() {
                let [x, y, z] = m.triangle(t);
                let r = closest_point_triangle(&p, &x, &y, &z);
                if r.distance_squared < bd {
                    bd = r.distance_squared;
                    bt = t as u32;
                }
            }
            let h = b.closest_point(&p).unwrap();
            assert_eq!((h.distance_squared, h.triangle), (bd, bt));
        }
    }

    #[test]
    fn mid_size_tree_is_exact_and_identical_for_one_and_two_threads() {
        // 2·150² = 45 000 triangles: parallel subtrees (above PAR_BUILD_MIN) with sequential,
        // binning partitions (below PAR_BIN_MIN), like the 40 k-triangle meshes of the plate designer.
        let m = grid(150);
        assert!(m.n_triangles() >= 2 * PAR_BUILD_MIN && m.n_triangles() < PAR_BIN_MIN);
        let pool = |t| rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap();
        let b1 = pool(1).install(|| Bvh::build(&m));
        let b2 = pool(2).install(|| Bvh::build(&m));
        assert_eq!(b1.ids, b2.ids);
        assert_eq!(b1.tris, b2.tris);
        assert_eq!(b1.nodes.len(), b2.nodes.len());
        for (x, y) in b1.nodes.iter().zip(&b2.nodes) {
            assert_eq!((x.min, x.max, x.index, x.count), (y.min, y.max, y.index, y.count));
        }
        // Each leaf's box is exactly its corners' box grown by the padding; each inner box is
        // exactly the union of its children's.
        let pad = tol::BVH_BOX_PAD_REL * 150.0;
        let mut seen = vec![0u32; m.n_triangles()];
        for nd in &b1.nodes {
            let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
            if nd.is_leaf() {
                for k in nd.index as usize..(nd.index + nd.count) as usize {
                    seen[b1.ids[k] as usize] += 1;
                    assert_eq!(b1.tris[k], m.triangle(b1.ids[k] as usize));
                    for p in &b1.tris[k] {
                        grow(&mut lo, &mut hi, &arr(p), &arr(p));
                    }
                }
                lo = lo.map(|v| v - pad);
                hi = hi.map(|v| v + pad);
            } else {
                for c in [nd.index, nd.index + 1] {
                    let c = &b1.nodes[c as usize];
                    grow(&mut lo, &mut hi, &c.min, &c.max);
                }
            }
            assert_eq!((nd.min, nd.max), (lo, hi));
        }
        assert!(seen.iter().all(|&s| s == 1));
    }

    #[test]
    fn bvh_closest_point_equals_brute_force_exactly() {
        let m = grid(30);
        let b = Bvh::build(&m);
        let mut s = 12345u64;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let ps: Vec<Point3> = (0..500)
            .map(|_| Point3::new(rnd() * 34.0 - 2.0, rnd() * 34.0 - 2.0, rnd() * 6.0 - 3.0))
            .collect();
        let batch = b.closest_points(&ps);
        for (p, h) in ps.iter().zip(&batch) {
            let mut bd = f64::INFINITY;
            let mut bt = u32::MAX;
            for t in 0..m.n_triangles() {
                let [x, y, z] = m.triangle(t);
                let r = closest_point_triangle(p, &x, &y, &z);
                if r.distance_squared < bd {
                    bd = r.distance_squared;
                    bt = t as u32;
                }
            }
            let h1 = b.closest_point(p).unwrap();
            assert_eq!(h1.distance_squared, bd);
            assert_eq!(h1.triangle, bt);
            assert_eq!(h.unwrap(), h1);
        }
    }
}
