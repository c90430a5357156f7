//! Exact 3-D nearest neighbours over a fixed point set (a scan's vertices), for ICP.
//!
//! Method: a k-d tree (Bentley 1975, "Multidimensional binary search trees used for associative
//! searching", *CACM* 18(9)) with leaf buckets (Friedman, Bentley & Finkel 1977), split at the
//! median of the axis of largest extent. The tree is flat: nodes in one array in depth-first order
//! (the left child follows its parent), the points reordered so that every leaf is one contiguous
//! run of records (coordinates and original index). A query descends to its leaf first, then
//! backtracks into a far child when its splitting plane is within the best distance found so far
//! and, when popped, its points' bounding box still is.
//!
//! **Exactness.** Distances are `dx² + dy² + dz²` in `f64`, in that order, as a brute-force search
//! would compute them. Floating-point subtraction, squaring and addition of non-negative terms are
//! monotone, so a plane or box distance never exceeds the computed distance of a point beyond the
//! plane or inside the box, and pruning never discards the answer. Ties go to the smallest original
//! index (nodes at exactly the best distance are still visited), so the answer equals a brute-force
//! scan's bit for bit (tests).
//!
//! **Warm start.** ICP asks for nearly the same neighbours in every iteration. A query may carry a
//! hint (the previous iteration's match) whose distance `r` becomes the initial bound. Then:
//! (a) with the optional per-point neighbour lists ([`PointTree::build_warm_lists`], radius `ρ`),
//! when `2r ≤ ρ` the answer is among the hint's list (every point within `r` of the query lies
//! within `2r` of the hint, triangle inequality), scanned in order of distance to the hint up to
//! `2r`; (b) otherwise the search starts at the hint's leaf and climbs only until the node's region
//! (the box of splitting planes above it) strictly holds the ball of radius `r`, so every candidate
//! lies in that subtree. Exact all the same. The list radius may differ per point
//! ([`PointTree::build_adaptive_warm_lists`]: a few local spacings, from the point's leaf box), so
//! that coarsely sampled regions of an irregular mesh stay on the fast path.
//!
//! **Certificates.** A list-path query can also return a radius `g` within which the query may
//! move with its answer unchanged ([`PointTree::nearest_slot_certified`]; the "safe region" of a
//! nearest neighbour under motion, as in kinetic data structures, Basch, Guibas & Hershberger
//! 1999, "Data structures for mobile data", *J. Algorithms* 31(1)): with `b` the answer's distance
//! and `s` a lower bound of every other point's distance, any query within `(s − b) / 2` of the
//! original keeps the answer. ICP bounds each source point's motion per update (rotation angle ×
//! its distance to the centre + translation) and skips the search while the accumulated motion
//! stays below `g`, so converging iterations cost one distance per point.
//!
//! Coordinates are those of the points given (mm).

use jawcad_core::{tol, Point3};
use rayon::prelude::*;

/// Points per leaf bucket (at most). Small enough that a leaf's scan is cheap, large enough that
/// the tree stays shallow (40 000 points: 12 levels). 16 measured fastest for ICP on scans.
const LEAF_SIZE: usize = 16;
/// Queries per parallel chunk of [`PointTree::nearest_batch`] (fixed, so results do not depend on
/// the thread count; they are written by index anyway).
pub const BATCH_CHUNK: usize = 1024;
/// Marks a leaf node in [`Node::a`].
const LEAF_BIT: u32 = 1 << 31;
/// Most steps of the walk of a far hint through the warm lists
/// ([`PointTree::nearest_slot_certified`]).
const WALK_STEPS: usize = 3;
/// No index.
const NONE: u32 = u32::MAX;

/// One node of the flat tree. Inner node: `a` = splitting axis (0, 1, 2), `b` = index of the right
/// child (the left child is the next node), `split` = splitting coordinate. Leaf: `a` = first point
/// slot | [`LEAF_BIT`], `b` = one past the last slot.
#[derive(Clone, Copy, Debug)]
struct Node {
    split: f64,
    a: u32,
    b: u32,
}

/// An exact nearest-neighbour index over a fixed set of points (derived data; see the module
/// documentation).
///
/// Points have two numberings: their original index (the answers' indices) and their *slot* in the
/// tree's leaf order. The slot API ([`Self::nearest_slot`]) is the fast path for callers that keep
/// per-point data in slot order ([`Self::slot_ids`] maps slots to original indices).
#[derive(Clone, Debug)]
pub struct PointTree {
    nodes: Vec<Node>,
    /// Parent of each node (the root's is itself).
    parent: Vec<u32>,
    /// The region of space of each node: `[lo, hi]` per axis, from the splits above it (the root's
    /// is unbounded). Every point of the tree strictly inside a node's region belongs to it.
    cells: Vec<[f64; 6]>,
    /// Bounding box of each node's points, `[lo, hi]` per axis.
    boxes: Vec<[f64; 6]>,
    /// The reordered points with their original indices (one cache-friendly record per slot).
    pts: Vec<Slot>,
    /// Original index of each slot.
    ids: Vec<u32>,
    /// Slot of each original index.
    slot_of: Vec<u32>,
    /// Leaf node of each slot.
    leaf_of: Vec<u32>,
    /// Original points, by original index.
    points: Vec<Point3>,
    /// Warm-start neighbour lists (see [`Self::build_warm_lists`]).
    warm: Option<WarmLists>,
}

/// For every slot, the other slots within `radius` of it, sorted by (squared distance, slot), in
/// CSR form: the fast exact path of a warm-started query.
#[derive(Clone, Debug)]
struct WarmLists {
    /// Each list's own `radius²` (mm²): the list holds every point within it of its owner.
    own_r2: Vec<f64>,
    start: Vec<u32>,
    slot: Vec<u32>,
    /// Squared distance to the list's owner, rounded to `f32` (only used to stop the scan early,
    /// with the slack of [`tol::NN_WARM_SLACK_REL`]).
    d2: Vec<f32>,
}

/// A query's result: the original index of the nearest point and its squared distance (mm²).
pub type Neighbor = Option<(u32, f64)>;

impl PointTree {
    /// Builds the tree over `points` (their indices are the answers' indices). Points must be
    /// finite (a [`jawcad_mesh::TriMesh`]'s are). At most `u32::MAX − 1` points.
    pub fn new(points: &[Point3]) -> Self {
        let n = points.len();
        let mut order: Vec<u32> = (0..n as u32).collect();
        let cap = 2 * n / LEAF_SIZE + 2;
        let mut t = PointTree {
            nodes: Vec::with_capacity(cap),
            parent: Vec::with_capacity(cap),
            cells: Vec::with_capacity(cap),
            boxes: Vec::with_capacity(cap),
            pts: Vec::new(),
            ids: Vec::new(),
            slot_of: vec![0; n],
            leaf_of: vec![0; n],
            points: points.to_vec(),
            warm: None,
        };
        if n > 0 {
            let inf = f64::INFINITY;
            build(points, &mut order, 0, 0, [-inf, -inf, -inf, inf, inf, inf], &mut t);
        }
        t.pts = order
            .iter()
            .map(|&i| {
                let p = &points[i as usize];
                Slot { x: p.x, y: p.y, z: p.z, id: i }
            })
            .collect();
        for (s, &i) in order.iter().enumerate() {
            t.slot_of[i as usize] = s as u32;
        }
        t.ids = order;
        t
    }

    /// Original index of each slot.
    pub fn slot_ids(&self) -> &[u32] {
        &self.ids
    }

    /// Slot of each original index.
    pub fn slots(&self) -> &[u32] {
        &self.slot_of
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether there is no point.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// The points, by original index.
    pub fn points(&self) -> &[Point3] {
        &self.points
    }

    /// The nearest point to `p` whose squared distance is at most `max_d2` (mm²), as (original
    /// index, squared distance); ties go to the smallest index. `None` when no point is that close.
    pub fn nearest_within(&self, p: &Point3, max_d2: f64) -> Neighbor {
        self.nearest_hinted(p, max_d2, NONE)
    }

    /// The nearest point to `p` without a distance limit.
    pub fn nearest(&self, p: &Point3) -> Neighbor {
        self.nearest_within(p, f64::INFINITY)
    }

    /// As [`Self::nearest_within`], warm-started: `hint` (an original index, typically the previous
    /// match; `u32::MAX` or out of range for none) gives the initial bound. The result is exactly
    /// that of [`Self::nearest_within`].
    #[inline]
    pub fn nearest_hinted(&self, p: &Point3, max_d2: f64, hint: u32) -> Neighbor {
        let hs = self.slot_of.get(hint as usize).copied().unwrap_or(NONE);
        self.nearest_slot(p, max_d2, hs).map(|(s, d2)| (self.ids[s as usize], d2))
    }

    /// As [`Self::nearest_hinted`] with slots for the hint and the answer: (slot, squared distance).
    /// `hint_slot` out of range means no hint. Ties still go to the smallest original index.
    ///
    /// With a hint, the search starts from the hint's leaf and climbs only until the node's region
    /// holds the whole ball of the hint's distance around `p` (every candidate then lies in that
    /// subtree), instead of descending from the root.
    #[inline]
    pub fn nearest_slot(&self, p: &Point3, max_d2: f64, hint_slot: u32) -> Option<(u32, f64)> {
        if self.nodes.is_empty() {
            return None;
        }
        let q = [p.x, p.y, p.z];
        let mut best_d2 = max_d2;
        let mut best = NONE;
        let mut start = 0u32;
        let hs = hint_slot as usize;
        if hs < self.pts.len() {
            let d2 = self.d2_slot(&q, hs);
            if d2 <= best_d2 {
                best_d2 = d2;
                best = hint_slot;
                if let Some(w) = &self.warm {
                    // Any point within the hint's distance r of p lies within 2r of the hint
                    // (triangle inequality), so when 4r² fits the list radius the hint's list holds
                    // every candidate.
                    let reach = 4.0 * d2 * (1.0 + tol::NN_WARM_SLACK_REL);
                    if reach <= w.own_r2[hs] {
                        let mut best_id = self.ids[hs];
                        let (a, b) = (w.start[hs] as usize, w.start[hs + 1] as usize);
                        for k in a..b {
                            if f64::from(w.d2[k]) > reach {
                                break;
                            }
                            let sl = w.slot[k] as usize;
                            let d2 = self.d2_slot(&q, sl);
                            let id = self.pts[sl].id;
                            if d2 < best_d2 || (d2 == best_d2 && id < best_id) {
                                best_d2 = d2;
                                best_id = id;
                                best = sl as u32;
                            }
                        }
                        return Some((best, best_d2));
                    }
                }
                let mut node = self.leaf_of[hs];
                while node != 0 && !ball_inside(&self.cells[node as usize], &q, best_d2) {
                    node = self.parent[node as usize];
                }
                start = node;
            }
        }
        self.search(&q, start, &mut best_d2, &mut best);
        (best != NONE).then_some((best, best_d2))
    }

    /// As [`Self::nearest_slot`], with a *certificate*: `(slot, squared distance, g)` where `g ≥ 0`
    /// (mm) is a radius such that for every query point within `g` of `p` the nearest point of the
    /// whole set (ties to the smallest index, no distance limit) is still this slot. `g` is zero
    /// when the query was not answered from the hint's warm list (see the module documentation).
    ///
    /// How: the hint's list (sorted by distance to the hint) is scanned a little beyond the exact
    /// `2r` bound, keeping the two smallest distances; points not scanned lie at least `L − r` from
    /// `p` (`L` the first unscanned list distance, or the list radius). With `b` the answer's
    /// distance and `s` a lower bound of every other point's, a query moved by less than
    /// `(s − b) / 2` keeps the answer (triangle inequality), shrunk by the relative slack
    /// [`tol::NN_WARM_SLACK_REL`] against rounding.
    ///
    /// A hint too far for its list first walks (at most three times) to the member of its
    /// list nearest to `p`; the answer is exact whatever hint the walk ends on.
    #[inline]
    pub fn nearest_slot_certified(&self, p: &Point3, max_d2: f64, hint_slot: u32) -> Option<(u32, f64, f64)> {
        let mut hint_slot = hint_slot;
        let mut hs = hint_slot as usize;
        if let (Some(w), true) = (&self.warm, hs < self.pts.len()) {
            let q = [p.x, p.y, p.z];
            let mut hd2 = self.d2_slot(&q, hs);
            // A far hint: walk to the nearest of its list members while that improves it (a few
            // steps), so the list path or a tighter tree search follows.
            for _ in 0..WALK_STEPS {
                if hd2 > max_d2 || 4.0 * hd2 * (1.0 + tol::NN_WARM_SLACK_REL) <= w.own_r2[hs] {
                    break;
                }
                let (mut bd2, mut bs) = (hd2, hs);
                for k in w.start[hs] as usize..w.start[hs + 1] as usize {
                    let sl = w.slot[k] as usize;
                    let d2 = self.d2_slot(&q, sl);
                    if d2 < bd2 {
                        bd2 = d2;
                        bs = sl;
                    }
                }
                if bs == hs {
                    break;
                }
                hs = bs;
                hd2 = bd2;
                hint_slot = bs as u32;
            }
            let own_r2 = w.own_r2[hs];
            let reach = 4.0 * hd2 * (1.0 + tol::NN_WARM_SLACK_REL);
            if hd2 <= max_d2 && reach <= own_r2 {
                let rh = hd2.sqrt();
                // Scan a quarter of the list radius beyond the exact bound, for the certificate.
                let ext = 2.0 * rh + 0.25 * own_r2.sqrt();
                let lim = (ext * ext).min(own_r2).max(reach);
                let (mut best_d2, mut best_id, mut best) = (hd2, self.ids[hs], hint_slot);
                let mut second = f64::INFINITY;
                let mut unscanned = own_r2;
                let (a, b) = (w.start[hs] as usize, w.start[hs + 1] as usize);
                for k in a..b {
                    let e = f64::from(w.d2[k]);
                    if e > lim {
                        unscanned = e;
                        break;
                    }
                    let sl = w.slot[k] as usize;
                    let d2 = self.d2_slot(&q, sl);
                    let id = self.pts[sl].id;
                    if d2 < best_d2 || (d2 == best_d2 && id < best_id) {
                        second = best_d2;
                        best_d2 = d2;
                        best_id = id;
                        best = sl as u32;
                    } else if d2 < second {
                        second = d2;
                    }
                }
                let slack = tol::NN_WARM_SLACK_REL;
                let far = unscanned.sqrt() * (1.0 - slack) - rh;
                let s = second.sqrt().min(far) * (1.0 - slack);
                let g = (0.5 * (s - best_d2.sqrt() * (1.0 + slack))).max(0.0);
                return Some((best, best_d2, if g.is_finite() { g } else { 0.0 }));
            }
        }
        self.nearest_slot(p, max_d2, hint_slot).map(|(s, d2)| (s, d2, 0.0))
    }

    /// The core traversal: improves (`best_d2`, `best_id`) to the exact answer.
    #[inline]
    fn search(&self, q: &[f64; 3], start: u32, best_d2: &mut f64, best: &mut u32) {
        // The stack holds inner nodes whose far child is still to be visited; the plane distance is
        // recomputed on popping (cheaper than initialising a wider stack on every query). Median
        // splits halve the points, so the depth stays below 33 for any u32 point count.
        let mut stack = [0u32; 40];
        let mut sp = 0usize;
        let mut node = start;
        let mut best_id = if *best == NONE { NONE } else { self.ids[*best as usize] };
        loop {
            let nd = self.nodes[node as usize];
            if nd.a & LEAF_BIT != 0 {
                let (s, e) = ((nd.a & !LEAF_BIT) as usize, nd.b as usize);
                // Branch-free scan: the squared distances first (vectorisable), then one test per
                // leaf; only a leaf that holds a point within the bound is searched for it.
                let mut d2s = [f64::INFINITY; LEAF_SIZE];
                let leaf = &self.pts[s..e];
                let mut m = f64::INFINITY;
                for (i, p) in leaf.iter().enumerate() {
                    let d2 = dist2(q, p.x, p.y, p.z);
                    d2s[i] = d2;
                    m = m.min(d2);
                }
                if m <= *best_d2 {
                    for (i, &d2) in d2s[..leaf.len()].iter().enumerate() {
                        let id = leaf[i].id;
                        if d2 < *best_d2 || (d2 == *best_d2 && id < best_id) {
                            *best_d2 = d2;
                            best_id = id;
                            *best = (s + i) as u32;
                        }
                    }
                }
                // Pop the next pending node still within the bound.
                loop {
                    if sp == 0 {
                        return;
                    }
                    sp -= 1;
                    let n2 = stack[sp];
                    if self.box_d2(q, n2) <= *best_d2 {
                        node = n2;
                        break;
                    }
                }
                continue;
            }
            // Plane test: the far child can hold a point within the bound only if its splitting
            // plane is that close; it is pushed, and its bounding box checked when popped.
            let diff = q[nd.a as usize] - nd.split;
            let (near, far) = if diff < 0.0 { (node + 1, nd.b) } else { (nd.b, node + 1) };
            if diff * diff <= *best_d2 {
                stack[sp] = far;
                sp += 1;
            }
            node = near;
        }
    }

    /// Squared distance from `q` to the bounding box of node `n`'s points, summed per axis in the
    /// order x, y, z: never more than the computed distance of any point in the box.
    #[inline(always)]
    fn box_d2(&self, q: &[f64; 3], n: u32) -> f64 {
        let b = &self.boxes[n as usize];
        let mut d2 = 0.0;
        for d in 0..3 {
            let g = (b[d] - q[d]).max(q[d] - b[d + 3]).max(0.0);
            d2 += g * g;
        }
        d2
    }

    /// Builds, for every point, the list of the points within `radius_mm` of it. A warm-started
    /// query whose hint lies at distance `r ≤ radius_mm / 2` from the query point is then answered
    /// from the hint's list alone (exactly: every point closer than `r` to the query lies within `2r`
    /// of the hint). Costs one radius query per point (parallel) and memory for the lists; a
    /// non-positive or non-finite radius removes the lists.
    pub fn build_warm_lists(&mut self, radius_mm: f64) {
        if !(radius_mm > 0.0 && radius_mm.is_finite()) || self.nodes.is_empty() {
            self.warm = None;
            return;
        }
        let own_r2 = vec![radius_mm * radius_mm; self.pts.len()];
        self.build_lists(own_r2);
    }

    /// As [`Self::build_warm_lists`], with a radius per point that follows the local spacing:
    /// `leaf_factor` times the largest extent of the bounding box of the point's leaf (16 points
    /// at most: a few local spacings), clamped to `[min_radius_mm, max_radius_mm]`. Where the
    /// sampling is coarse the lists reach further, so warm queries stay on the fast path.
    pub fn build_adaptive_warm_lists(&mut self, min_radius_mm: f64, max_radius_mm: f64, leaf_factor: f64) {
        let ok = |v: f64| v > 0.0 && v.is_finite();
        if !(ok(min_radius_mm) && ok(max_radius_mm) && leaf_factor.is_finite()) || self.nodes.is_empty() {
            self.warm = None;
            return;
        }
        let hi = max_radius_mm.max(min_radius_mm);
        let own_r2 = (0..self.pts.len())
            .map(|s| {
                let b = &self.boxes[self.leaf_of[s] as usize];
                let ext = (b[3] - b[0]).max(b[4] - b[1]).max(b[5] - b[2]);
                let r = (leaf_factor * ext).clamp(min_radius_mm, hi);
                r * r
            })
            .collect();
        self.build_lists(own_r2);
    }

    /// Builds the lists for the given squared radius of every slot.
    fn build_lists(&mut self, own_r2: Vec<f64>) {
        let n = self.pts.len();
        let lists: Vec<Vec<(f64, u32)>> = (0..n)
            .into_par_iter()
            .with_min_len(256)
            .map(|s| {
                let q = self.pts[s].xyz();
                let mut v = Vec::new();
                self.for_each_within(&q, own_r2[s], |sl, d2| {
                    if sl as usize != s {
                        v.push((d2, sl));
                    }
                });
                v.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                v
            })
            .collect();
        let mut start = Vec::with_capacity(n + 1);
        let total: usize = lists.iter().map(Vec::len).sum();
        let (mut slot, mut d2) = (Vec::with_capacity(total), Vec::with_capacity(total));
        start.push(0u32);
        for l in &lists {
            for &(d, sl) in l {
                slot.push(sl);
                d2.push(d as f32);
            }
            start.push(slot.len() as u32);
        }
        self.warm = Some(WarmLists { own_r2, start, slot, d2 });
    }

    /// A typical spacing of the points (mm): the median, over the leaves, of the smallest distance
    /// between two distinct points of the leaf (an upper bound of their nearest-neighbour distances).
    /// Used to size the warm lists; zero when no leaf holds two distinct points.
    pub fn typical_spacing(&self) -> f64 {
        let mut d: Vec<f64> = Vec::new();
        for nd in &self.nodes {
            if nd.a & LEAF_BIT == 0 {
                continue;
            }
            let (s, e) = ((nd.a & !LEAF_BIT) as usize, nd.b as usize);
            let mut m = f64::INFINITY;
            for i in s..e {
                for j in i + 1..e {
                    let d2 = self.d2_slot(&self.pts[i].xyz(), j);
                    if d2 > 0.0 {
                        m = m.min(d2);
                    }
                }
            }
            if m.is_finite() {
                d.push(m);
            }
        }
        if d.is_empty() {
            return 0.0;
        }
        let k = d.len() / 2;
        let (_, v, _) = d.select_nth_unstable_by(k, f64::total_cmp);
        v.sqrt()
    }

    /// Calls `f(slot, squared distance)` for every point whose squared distance to `q` is at most `r2`.
    fn for_each_within(&self, q: &[f64; 3], r2: f64, mut f: impl FnMut(u32, f64)) {
        let mut stack = [0u32; 40];
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            let node = stack[sp];
            let nd = self.nodes[node as usize];
            if nd.a & LEAF_BIT != 0 {
                for s in (nd.a & !LEAF_BIT) as usize..nd.b as usize {
                    let d2 = self.d2_slot(q, s);
                    if d2 <= r2 {
                        f(s as u32, d2);
                    }
                }
                continue;
            }
            let diff = q[nd.a as usize] - nd.split;
            let (near, far) = if diff < 0.0 { (node + 1, nd.b) } else { (nd.b, node + 1) };
            if diff * diff <= r2 {
                stack[sp] = far;
                sp += 1;
            }
            stack[sp] = near;
            sp += 1;
        }
    }

    /// Batch query: `out[i]` = [`Self::nearest_hinted`]`(queries[i], max_d2, hints[i])` (no hints when
    /// `hints` is `None`). Split into fixed chunks of [`BATCH_CHUNK`] run in parallel, each result
    /// written at its index. `out` and `hints` must have the length of `queries` (checked: a length
    /// mismatch leaves `out` untouched and returns `false`).
    pub fn nearest_batch(
        &self,
        queries: &[Point3],
        max_d2: f64,
        hints: Option<&[u32]>,
        out: &mut [Neighbor],
    ) -> bool {
        if out.len() != queries.len() || hints.is_some_and(|h| h.len() != queries.len()) {
            return false;
        }
        out.par_chunks_mut(BATCH_CHUNK).enumerate().for_each(|(c, o)| {
            let base = c * BATCH_CHUNK;
            for (k, slot) in o.iter_mut().enumerate() {
                let i = base + k;
                let h = hints.map_or(NONE, |h| h[i]);
                *slot = self.nearest_hinted(&queries[i], max_d2, h);
            }
        });
        true
    }
}

/// One point of the tree in slot order: coordinates and original index.
#[derive(Clone, Copy, Debug)]
struct Slot {
    x: f64,
    y: f64,
    z: f64,
    id: u32,
}

impl Slot {
    #[inline(always)]
    fn xyz(&self) -> [f64; 3] {
        [self.x, self.y, self.z]
    }
}

impl PointTree {
    #[inline(always)]
    fn d2_slot(&self, q: &[f64; 3], s: usize) -> f64 {
        let p = &self.pts[s];
        dist2(q, p.x, p.y, p.z)
    }
}

#[inline(always)]
fn dist2(q: &[f64; 3], x: f64, y: f64, z: f64) -> f64 {
    let (dx, dy, dz) = (q[0] - x, q[1] - y, q[2] - z);
    dx * dx + dy * dy + dz * dz
}

/// Whether the ball of squared radius `r2` around `q` lies strictly inside `cell`, decided so that
/// every point whose computed squared distance is at most `r2` lies strictly inside (see the module
/// documentation: the same monotonicity argument as the plane test).
#[inline(always)]
fn ball_inside(cell: &[f64; 6], q: &[f64; 3], r2: f64) -> bool {
    (0..3).all(|d| {
        let lo = q[d] - cell[d];
        let hi = cell[d + 3] - q[d];
        lo > 0.0 && hi > 0.0 && lo * lo > r2 && hi * hi > r2
    })
}

/// Builds the subtree over `order[..]` (slot offset `base`, region `cell`, parent node `parent`)
/// and returns its node index.
fn build(
    points: &[Point3],
    order: &mut [u32],
    base: usize,
    parent: u32,
    cell: [f64; 6],
    t: &mut PointTree,
) -> u32 {
    let me = t.nodes.len() as u32;
    t.parent.push(parent);
    t.cells.push(cell);
    let n = order.len();
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for &i in order.iter() {
        let p = &points[i as usize];
        for d in 0..3 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    t.boxes.push([lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]]);
    if n <= LEAF_SIZE {
        t.nodes.push(Node { split: 0.0, a: base as u32 | LEAF_BIT, b: (base + n) as u32 });
        for s in base..base + n {
            t.leaf_of[s] = me;
        }
        return me;
    }
    let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let axis = if ext[0] >= ext[1] && ext[0] >= ext[2] {
        0
    } else if ext[1] >= ext[2] {
        1
    } else {
        2
    };
    let mid = n / 2;
    // Total order (coordinate, then index): the partition is deterministic.
    order.select_nth_unstable_by(mid, |&a, &b| {
        points[a as usize][axis].total_cmp(&points[b as usize][axis]).then(a.cmp(&b))
    });
    let split = points[order[mid] as usize][axis];
    // Left holds coordinates <= split, right >= split (the median itself goes right).
    t.nodes.push(Node { split, a: axis as u32, b: 0 });
    let (left, right) = order.split_at_mut(mid);
    let mut lcell = cell;
    lcell[axis + 3] = split;
    let mut rcell = cell;
    rcell[axis] = split;
    build(points, left, base, me, lcell, t);
    let r = build(points, right, base + mid, me, rcell, t);
    t.nodes[me as usize].b = r;
    me
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic pseudo-random numbers in [0, 1) (SplitMix64).
    fn rng(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *seed;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn brute(points: &[Point3], p: &Point3, max_d2: f64) -> Neighbor {
        let q = [p.x, p.y, p.z];
        let mut best: Neighbor = None;
        for (i, a) in points.iter().enumerate() {
            let d2 = dist2(&q, a.x, a.y, a.z);
            if d2 <= max_d2 && best.is_none_or(|(_, b)| d2 < b) {
                best = Some((i as u32, d2));
            }
        }
        best
    }

    #[test]
    fn matches_brute_force_on_random_points() {
        let mut s = 7u64;
        let pts: Vec<Point3> = (0..3000)
            .map(|_| Point3::new(rng(&mut s) * 40.0, rng(&mut s) * 30.0, rng(&mut s) * 5.0))
            .collect();
        let mut tree = PointTree::new(&pts);
        let qs: Vec<Point3> = (0..2000)
            .map(|_| Point3::new(rng(&mut s) * 44.0 - 2.0, rng(&mut s) * 34.0 - 2.0, rng(&mut s) * 9.0 - 2.0))
            .collect();
        for max_d2 in [0.04, 1.0, f64::INFINITY] {
            for (k, q) in qs.iter().enumerate() {
                let b = brute(&pts, q, max_d2);
                assert_eq!(tree.nearest_within(q, max_d2), b, "query {k}, max_d2 {max_d2}");
                // Any hint, good or bad, gives the same answer.
                let hint = (k * 37 % pts.len()) as u32;
                assert_eq!(tree.nearest_hinted(q, max_d2, hint), b);
                if let Some((i, _)) = b {
                    assert_eq!(tree.nearest_hinted(q, max_d2, i), b);
                }
            }
        }
        // With warm lists: the same answers for good hints (list path) and bad ones (tree path).
        tree.build_warm_lists(1.5);
        for (k, q) in qs.iter().enumerate() {
            let b = brute(&pts, q, 1.0);
            assert_eq!(tree.nearest_hinted(q, 1.0, (k * 13 % pts.len()) as u32), b);
            if let Some((i, _)) = brute(&pts, q, f64::INFINITY) {
                assert_eq!(tree.nearest_hinted(q, f64::INFINITY, i), brute(&pts, q, f64::INFINITY));
                // A near but wrong hint: a neighbour of the answer.
                let near = tree.nearest_hinted(&pts[i as usize], 1.0, u32::MAX).map_or(i, |x| x.0);
                assert_eq!(tree.nearest_hinted(q, 1.0, near), b);
            }
        }
        let mut out = vec![None; qs.len()];
        let hints: Vec<u32> = (0..qs.len() as u32).collect();
        assert!(tree.nearest_batch(&qs, 1.0, Some(&hints), &mut out));
        for (q, o) in qs.iter().zip(&out) {
            assert_eq!(*o, brute(&pts, q, 1.0));
        }
        assert!(!tree.nearest_batch(&qs[1..], 1.0, None, &mut out));
    }

    #[test]
    fn ties_go_to_the_smallest_index_on_a_grid() {
        // Integer lattice points (many exact ties, many points on splitting planes), duplicated.
        let mut pts = Vec::new();
        for i in 0..12 {
            for j in 0..12 {
                for k in 0..4 {
                    pts.push(Point3::new(i as f64, j as f64, k as f64));
                }
            }
        }
        let dup = pts.clone();
        pts.extend(dup);
        let mut tree = PointTree::new(&pts);
        tree.build_warm_lists(1.2);
        let mut s = 3u64;
        for _ in 0..500 {
            // Half-integer queries are equidistant from up to 8 lattice points.
            let q = Point3::new(
                (rng(&mut s) * 24.0).floor() * 0.5,
                (rng(&mut s) * 24.0).floor() * 0.5,
                (rng(&mut s) * 8.0).floor() * 0.5,
            );
            assert_eq!(tree.nearest(&q), brute(&pts, &q, f64::INFINITY), "{q:?}");
            assert_eq!(tree.nearest_hinted(&q, 2.0, 577), brute(&pts, &q, 2.0), "{q:?}");
            // A hint next to the query: the list path, with exact ties.
            let h = tree.nearest(&(q + jawcad_core::Vector3::new(0.26, -0.24, 0.1))).map_or(0, |x| x.0);
            assert_eq!(tree.nearest_hinted(&q, 2.0, h), brute(&pts, &q, 2.0), "{q:?}");
        }
    }

    #[test]
    fn certificates_hold_against_brute_force() {
        // Irregular spacing: a dense and a sparse cluster, plus exact duplicates (ties).
        let mut s = 17u64;
        let mut pts: Vec<Point3> =
            (0..1500).map(|_| Point3::new(rng(&mut s) * 4.0, rng(&mut s) * 4.0, rng(&mut s) * 0.5)).collect();
        pts.extend((0..600).map(|_| Point3::new(5.0 + rng(&mut s) * 10.0, rng(&mut s) * 10.0, rng(&mut s))));
        let dup: Vec<Point3> = pts[..50].to_vec();
        pts.extend(dup);
        let mut tree = PointTree::new(&pts);
        let sp = tree.typical_spacing();
        tree.build_adaptive_warm_lists(2.5 * sp, 7.5 * sp, 0.8);
        let (mut certified, mut total) = (0, 0);
        for k in 0..3000 {
            let q = Point3::new(rng(&mut s) * 15.0, rng(&mut s) * 10.0, rng(&mut s) * 1.2 - 0.1);
            let Some((i, _)) = brute(&pts, &q, f64::INFINITY) else { continue };
            // Hints: the answer, a neighbour of it, or an arbitrary point.
            let hint = match k % 3 {
                0 => i,
                1 => tree
                    .nearest_hinted(&(q + jawcad_core::Vector3::new(0.05, 0.0, 0.0)), 1.0, u32::MAX)
                    .map_or(i, |x| x.0),
                _ => (k * 31 % pts.len()) as u32,
            };
            let hs = tree.slots()[hint as usize];
            let (sl, d2, g) = tree.nearest_slot_certified(&q, 4.0, hs).map_or((NONE, 0.0, 0.0), |x| x);
            let want = brute(&pts, &q, 4.0);
            assert_eq!(want, (sl != NONE).then(|| (tree.slot_ids()[sl as usize], d2)), "query {k}");
            total += 1;
            if g > 0.0 {
                certified += 1;
                // Every query moved by less than g keeps the answer (no distance limit).
                for _ in 0..8 {
                    let dir =
                        jawcad_core::Vector3::new(rng(&mut s) - 0.5, rng(&mut s) - 0.5, rng(&mut s) - 0.5);
                    let q2 = q + dir.normalize() * (g * (0.9 + 0.1 * rng(&mut s)));
                    let got = brute(&pts, &q2, f64::INFINITY).map(|x| x.0);
                    assert_eq!(got, Some(tree.slot_ids()[sl as usize]), "query {k} moved by {g}");
                }
            }
        }
        // Enough certificates that the check above means something (measured: 735 of 3000).
        assert!(certified * 6 > total, "{certified} of {total} certified");
    }

    #[test]
    fn empty_and_tiny_sets() {
        let t = PointTree::new(&[]);
        assert!(t.is_empty());
        assert_eq!(t.nearest(&Point3::origin()), None);
        let t = PointTree::new(&[Point3::new(1.0, 0.0, 0.0)]);
        assert_eq!(t.nearest_within(&Point3::origin(), 0.99), None);
        assert_eq!(t.nearest_within(&Point3::origin(), 1.0), Some((0, 1.0)));
    }
}
