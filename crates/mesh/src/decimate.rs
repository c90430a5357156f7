//! Quadric-error edge-collapse decimation.
//!
//! Method: M. Garland and P. S. Heckbert, "Surface simplification using quadric error metrics",
//! SIGGRAPH 1997: every vertex carries the area-weighted sum of the squared-distance quadrics of
//! its faces' planes; an edge collapses to the point minimising the summed quadric (solved from
//! the 3×3 system when it is well conditioned, otherwise the optimum along the edge). The cost used
//! for ordering and for `max_error_mm` is the quadric error divided by the accumulated area, i.e. a
//! mean squared distance (mm²) to the original face planes, as in meshoptimizer.
//!
//! Scheduling follows meshoptimizer's `simplify` (A. Kapoulkine): instead of one global heap,
//! the work proceeds in passes. Each pass ranks every edge in parallel, keeps the cheapest
//! (an exact rank cut at 3× the pass's goal number of collapses, widened 4× while passes starve
//! because the cheapest edges cannot collapse), and greedily collapses them in cost order,
//! skipping an edge when either endpoint already took part in a collapse during the pass (so
//! every ranking used is exact), until the pass has removed its share of triangles. All topology
//! and flip checks use the current state. Between passes the vertex → triangle incidence is
//! updated in place of a rebuild (each surviving vertex keeps its live triangles and appends those
//! of the vertex it absorbed).
//!
//! For speed the vertices are renumbered along a 32³ grid of spatial blocks (4³ regions of 8³
//! blocks), so every block's data is contiguous. Large passes rank and visit candidates block by
//! block (cost order within a block, to 1/128 relative), the 64 regions in parallel: a collapse is
//! made in the parallel phase only when every vertex it reads or writes lies in its region, and
//! each region removes at most its share of the pass's triangles; collapses touching two regions
//! are then made in the 5³ cells of the grid shifted by half a region (in parallel, each cell in
//! cost order and under the same rule), and the few left touching two shifted cells serially in
//! global cost order. So the output does not depend on the number of threads (checked by a
//! test), and the target count is met exactly when it is reachable.
//!
//! A pass that cannot reach the target (it has at least as many triangles to remove as there
//! are movable vertices, and a collapse removes at most two triangles while using up two of them
//! for the pass) needs no budgets. Such a pass is "fused": each region ranks a block just before
//! visiting it, while the block's data is in cache, which gives the same costs as ranking at the
//! start of the pass (a cost depends only on the edge's two ends, and an edge with an end already
//! collapsed in the pass is skipped either way); edges to another region are costed after the
//! regions have run (their far end may change meanwhile).
//! Its rank cut is estimated from a fixed sample of the vertices (one run of 64 in every 1024)
//! instead of the exact histogram; passes near the target keep the exact cut and the budgets.
//! For ranking, the cost at the optimum is evaluated in homogeneous coordinates (one division).
//!
//! The set-up (spatial renumbering by parallel counting sorts, incidence, classification and
//! quadrics in one pass over the fans) is parallel too, each step with a result independent of
//! the split. The collapse checks compare squared lengths, so they take no square roots.
//!
//! Profiling: with the environment variable `JAWCAD_DECIMATE_TIMING` set, the time of each phase
//! (wall and CPU of all threads) and every pass's figures are printed to stderr.
//!
//! Guarantees, for every collapse: the link condition holds (Dey et al. 1999; the common
//! neighbours of the two endpoints are exactly the vertices opposite the edge), no opposite vertex
//! drops below valence 3 (interior) or 2 (boundary), and no remaining triangle around the edge
//! changes its normal by more than `max_normal_change_deg` or becomes degenerate. A closed
//! 2-manifold therefore stays a closed 2-manifold with no flipped triangle. Non-manifold vertices
//! of the input (several fans, an edge in three triangles, inconsistent orientation) are never
//! moved. Boundary: [`BoundaryPolicy::Locked`] never moves a boundary vertex;
//! [`BoundaryPolicy::Preserve`] collapses along boundary edges, held to the boundary by
//! perpendicular constraint quadrics (Garland & Heckbert §6).
//!
//! Frame: the output is in the input's frame; internally coordinates are taken relative to the
//! bounding-box centre, which keeps the quadrics well scaled far from the origin. Vertices that
//! were never moved to an optimised point (locked boundary, non-manifold, untouched) are output
//! with their input coordinates bit for bit. Output vertices follow the internal spatial order.

use crate::smooth::BoundaryPolicy;
use crate::{MeshError, TriMesh};
use jawcad_core::{tol, Point3};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering::Relaxed};

/// How far to decimate.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum DecimateTarget {
    /// Stop at this many triangles or fewer (a closed mesh always has an even count; the result
    /// is exact when the target is reachable by 2-triangle collapses).
    Triangles(usize),
    /// Stop at this fraction of the input triangle count, in (0, 1].
    Ratio(f64),
}

/// Options of [`decimate`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DecimateOptions {
    /// How far to decimate.
    pub target: DecimateTarget,
    /// Boundary handling.
    pub boundary: BoundaryPolicy,
    /// Stop before any collapse whose error (root mean squared distance to the original face
    /// planes around it, mm) exceeds this; `None`: only the target stops.
    pub max_error_mm: Option<f64>,
    /// A collapse is rejected when it would turn any remaining triangle's normal by more than this
    /// (degrees, in (0, 90]); 90 rejects exactly the flips.
    pub max_normal_change_deg: f64,
}

impl DecimateOptions {
    /// Decimate to `n` triangles, boundary locked, no error bound, normals may turn by up to 60°.
    pub fn to_triangles(n: usize) -> Self {
        DecimateOptions {
            target: DecimateTarget::Triangles(n),
            boundary: BoundaryPolicy::Locked,
            max_error_mm: None,
            max_normal_change_deg: 60.0,
        }
    }

    /// Decimate to the fraction `r` of the input triangles, otherwise as [`Self::to_triangles`].
    pub fn to_ratio(r: f64) -> Self {
        DecimateOptions { target: DecimateTarget::Ratio(r), ..Self::to_triangles(0) }
    }
}

/// What [`decimate`] did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DecimateReport {
    /// Input triangles.
    pub triangles_in: usize,
    /// Output triangles.
    pub triangles_out: usize,
    /// Input vertices.
    pub vertices_in: usize,
    /// Output vertices (unreferenced vertices are dropped).
    pub vertices_out: usize,
    /// The triangle count asked for.
    pub target_triangles: usize,
    /// Whether the output has no more than `target_triangles` triangles.
    pub target_reached: bool,
    /// Edge collapses performed.
    pub collapses: usize,
    /// Collapses rejected because a triangle would flip, turn too far or degenerate.
    pub rejected_flip: usize,
    /// Collapses rejected by the link condition or valence limits.
    pub rejected_topology: usize,
    /// Ranking passes.
    pub passes: usize,
    /// Vertices never moved because they are non-manifold in the input.
    pub nonmanifold_vertices: usize,
    /// Largest error (root mean squared plane distance, mm) of any collapse performed.
    pub max_collapse_error_mm: f64,
}

const BOUNDARY: u8 = 1;
const LOCKED: u8 = 2;
/// Bit of the packed vertex state: took part in a collapse during the current pass.
const PLOCK: u32 = 1 << 8;
/// Weight of the boundary-constraint planes relative to face area (per unit edge length²):
/// Garland & Heckbert suggest a large penalty so the boundary moves little.
const BOUNDARY_WEIGHT: f64 = 10.0;
/// Largest neighbour list a collapse examines; beyond it the collapse is rejected (topology).
const MAX_FAN: usize = 96;
/// Vertex ranges of the incidence rebuild (a fixed number, so work splits the same way on any
/// machine; the result does not depend on it anyway).
const REBUILD_PARTS: usize = 4;
/// Cost bits kept in the keys of region runs: the order within a block is by cost to 1/128
/// relative, then by fan slot (coarser keys leave more ties to the spatial order of the slots).
const KEY_COST_MASK: u32 = 0xffff_0000;
/// A pass keeps at most about this many times its goal number of collapses as candidates
/// (the cheapest).
const RANK_CUT: usize = 3;
/// Vertices per chunk of the incidence update after a pass.
const ADVANCE_CHUNK: usize = 8192;
/// Triangles per chunk when finding the triangle span of each rebuild part.
const SPAN_CHUNK: usize = 16_384;
/// Passes with fewer candidates than this run serially in global cost order.
const MIN_PARALLEL_CANDIDATES: usize = 20_000;
/// Spatial blocks per axis for the visiting order of collapses.
const BLOCKS_PER_AXIS: usize = 32;
/// Blocks per axis of one parallel region (so 4³ = 64 regions).
const RBLOCKS: usize = 8;
/// Cells of the grid shifted by half a region (5³).
const N_SHIFTED: usize =
    (BLOCKS_PER_AXIS / RBLOCKS + 1) * (BLOCKS_PER_AXIS / RBLOCKS + 1) * (BLOCKS_PER_AXIS / RBLOCKS + 1);
const N_REGIONS: usize =
    (BLOCKS_PER_AXIS / RBLOCKS) * (BLOCKS_PER_AXIS / RBLOCKS) * (BLOCKS_PER_AXIS / RBLOCKS);

/// A symmetric 4×4 quadric `[A b; bᵀ c]` stored as its 10 distinct entries, plus the weight
/// (area) accumulated into it.
#[derive(Clone, Copy, Default)]
struct Quadric {
    m: [f64; 10],
    w: f64,
}

impl Quadric {
    /// `w · (n·x + d)²` for a unit normal `n`.
    #[inline]
    fn plane(n: [f64; 3], d: f64, w: f64) -> Self {
        let [a, b, c] = n;
        Quadric {
            m: [
                w * a * a,
                w * a * b,
                w * a * c,
                w * a * d,
                w * b * b,
                w * b * c,
                w * b * d,
                w * c * c,
                w * c * d,
                w * d * d,
            ],
            w,
        }
    }

    /// `(x − a)ᵀ M (x − a)` with weight `w`, for the symmetric `M` given as its upper triangle
    /// `[m00, m01, m02, m11, m12, m22]`: `A = M`, `b = −M a`, `c = aᵀ M a`.
    #[inline]
    fn through(m: [f64; 6], a: [f64; 3], w: f64) -> Self {
        let ma = [
            m[0] * a[0] + m[1] * a[1] + m[2] * a[2],
            m[1] * a[0] + m[3] * a[1] + m[4] * a[2],
            m[2] * a[0] + m[4] * a[1] + m[5] * a[2],
        ];
        Quadric { m: [m[0], m[1], m[2], -ma[0], m[3], m[4], -ma[1], m[5], -ma[2], dot(ma, a)], w }
    }

    #[inline]
    fn add(&mut self, o: &Quadric) {
        for k in 0..10 {
            self.m[k] += o.m[k];
        }
        self.w += o.w;
    }

    #[inline]
    fn sum(&self, o: &Quadric) -> Quadric {
        let mut q = *self;
        q.add(o);
        q
    }

    /// The quadric as 11 atomic `f64` bit patterns (the 10 entries, then the weight).
    fn to_atomic(self) -> [AtomicU64; 11] {
        std::array::from_fn(|k| AtomicU64::new(if k < 10 { self.m[k] } else { self.w }.to_bits()))
    }

    #[inline]
    fn from_atomic(s: &[AtomicU64; 11]) -> Self {
        let mut q = Quadric::default();
        for (m, x) in q.m.iter_mut().zip(s) {
            *m = f64::from_bits(x.load(Relaxed));
        }
        q.w = f64::from_bits(s[10].load(Relaxed));
        q
    }

    #[inline]
    fn store_atomic(&self, s: &[AtomicU64; 11]) {
        for (m, x) in self.m.iter().zip(s) {
            x.store(m.to_bits(), Relaxed);
        }
        s[10].store(self.w.to_bits(), Relaxed);
    }

    #[inline]
    fn eval(&self, p: [f64; 3]) -> f64 {
        let m = &self.m;
        let [x, y, z] = p;
        x * (m[0] * x + 2.0 * (m[1] * y + m[2] * z + m[3]))
            + y * (m[4] * y + 2.0 * (m[5] * z + m[6]))
            + z * (m[7] * z + 2.0 * m[8])
            + m[9]
    }

    /// The minimiser of the quadric when its 3×3 block is well conditioned.
    #[inline]
    fn optimum(&self) -> Option<[f64; 3]> {
        let (pn, det) = self.optimum_homogeneous()?;
        let inv = 1.0 / det;
        Some([pn[0] * inv, pn[1] * inv, pn[2] * inv])
    }

    /// The minimiser `pn / det` of the quadric as `(pn, det)` when its 3×3 block is well
    /// conditioned (no division).
    #[inline(always)]
    fn optimum_homogeneous(&self) -> Option<([f64; 3], f64)> {
        let m = &self.m;
        let (a00, a01, a02, a11, a12, a22) = (m[0], m[1], m[2], m[4], m[5], m[7]);
        let c00 = a11 * a22 - a12 * a12;
        let c01 = a02 * a12 - a01 * a22;
        let c02 = a01 * a12 - a02 * a11;
        let det = a00 * c00 + a01 * c01 + a02 * c02;
        let fro2 = a00 * a00 + a11 * a11 + a22 * a22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12);
        // |det| > QEM_SINGULAR_REL · ‖A‖³, squared; written so that a NaN determinant also counts
        // as singular.
        let regular = det * det > tol::QEM_SINGULAR_REL * tol::QEM_SINGULAR_REL * (fro2 * fro2 * fro2);
        if !regular {
            return None;
        }
        let c11 = a00 * a22 - a02 * a02;
        let c12 = a01 * a02 - a00 * a12;
        let c22 = a00 * a11 - a01 * a01;
        let (b0, b1, b2) = (-m[3], -m[6], -m[8]);
        Some((
            [c00 * b0 + c01 * b1 + c02 * b2, c01 * b0 + c11 * b1 + c12 * b2, c02 * b0 + c12 * b1 + c22 * b2],
            det,
        ))
    }

    /// `det² · q(pn / det)`: the quadric at a point given in homogeneous coordinates.
    #[inline(always)]
    fn eval_homogeneous(&self, pn: [f64; 3], det: f64) -> f64 {
        let m = &self.m;
        let [x, y, z] = pn;
        x * (m[0] * x + 2.0 * (m[1] * y + m[2] * z + m[3] * det))
            + y * (m[4] * y + 2.0 * (m[5] * z + m[6] * det))
            + z * (m[7] * z + 2.0 * m[8] * det)
            + m[9] * det * det
    }
}

#[inline]
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// Compressed vertex → fan incidence of the current triangles: for every triangle at a vertex,
/// its other two corners in counter-clockwise order (`next`, `prev`), so a fan is read without
/// touching the triangle array.
struct Incidence {
    off: Vec<u32>,
    fan: Vec<[u32; 2]>,
    cursor: Vec<u32>,
}

impl Incidence {
    fn new(n: usize) -> Self {
        Incidence { off: vec![0; n + 1], fan: Vec::new(), cursor: vec![0; n] }
    }

    /// Rebuilds from `tris`. Work is split by vertex range (each part scans all triangles and
    /// writes only its own vertices' rows), so every fan lists its triangles in triangle order
    /// whatever the number of parts: the result is identical to a serial build.
    fn rebuild(&mut self, tris: &[[u32; 3]]) {
        let n = self.cursor.len();
        let parts = REBUILD_PARTS.min(n.max(1));
        let bounds: Vec<usize> = (0..=parts).map(|i| i * n / parts).collect();
        // Triangle span of each part: from the first to the last triangle with a corner in it
        // (min / max reductions, so independent of the split). The triangles are kept in spatial
        // order, so each part scans only a fraction of them.
        let spans: Vec<(usize, usize)> = {
            let b = &bounds;
            tris.par_chunks(SPAN_CHUNK)
                .enumerate()
                .map(|(ci, ch)| {
                    let mut sp = [(usize::MAX, 0usize); REBUILD_PARTS];
                    for (j, t) in ch.iter().enumerate() {
                        let mn = t[0].min(t[1]).min(t[2]) as usize;
                        let mx = t[0].max(t[1]).max(t[2]) as usize;
                        for (p, s) in sp.iter_mut().enumerate().take(parts) {
                            if mx >= b[p] && mn < b[p + 1] {
                                let at = ci * SPAN_CHUNK + j;
                                s.0 = s.0.min(at);
                                s.1 = s.1.max(at + 1);
                            }
                        }
                    }
                    sp
                })
                .reduce(
                    || [(usize::MAX, 0usize); REBUILD_PARTS],
                    |mut x, y| {
                        for (a, b) in x.iter_mut().zip(y) {
                            *a = (a.0.min(b.0), a.1.max(b.1));
                        }
                        x
                    },
                )
                .iter()
                .take(parts)
                .map(|&(lo, hi)| if lo >= hi { (0, 0) } else { (lo, hi) })
                .collect()
        };
        // Counts, into off[v + 1].
        {
            let mut rest = &mut self.off[1..];
            let mut chunks = Vec::with_capacity(parts);
            for i in 0..parts {
                let (c, r) = rest.split_at_mut(bounds[i + 1] - bounds[i]);
                chunks.push((bounds[i] as u32, c, spans[i]));
                rest = r;
            }
            chunks.into_par_iter().for_each(|(lo, c, (t0, t1))| {
                c.iter_mut().for_each(|x| *x = 0);
                let hi = lo + c.len() as u32;
                for t in &tris[t0..t1] {
                    for &v in t {
                        if v >= lo && v < hi {
                            c[(v - lo) as usize] += 1;
                        }
                    }
                }
            });
        }
        self.off[0] = 0;
        for i in 0..n {
            self.off[i + 1] += self.off[i];
        }
        let total = self.off[n] as usize;
        grow_zeroed(&mut self.fan, total);
        self.cursor.copy_from_slice(&self.off[..n]);
        let off = &self.off;
        let mut fan_rest = self.fan.as_mut_slice();
        let mut cur_rest = self.cursor.as_mut_slice();
        let mut chunks = Vec::with_capacity(parts);
        for i in 0..parts {
            let (lo, hi) = (bounds[i], bounds[i + 1]);
            let len = (off[hi] - off[lo]) as usize;
            let (f, fr) = fan_rest.split_at_mut(len);
            let (c, cr) = cur_rest.split_at_mut(hi - lo);
            chunks.push((lo as u32, off[lo], f, c, spans[i]));
            fan_rest = fr;
            cur_rest = cr;
        }
        chunks.into_par_iter().for_each(|(lo, base, f, c, (t0, t1))| {
            let hi = lo + c.len() as u32;
            for t in &tris[t0..t1] {
                for k in 0..3 {
                    let v = t[k];
                    if v >= lo && v < hi {
                        let slot = &mut c[(v - lo) as usize];
                        let at = (*slot - base) as usize;
                        f[at] = [t[(k + 1) % 3], t[(k + 2) % 3]];
                        *slot += 1;
                    }
                }
            }
        });
    }

    /// Writes into `next` the incidence after a pass, from this one and the pass's collapses:
    /// every surviving vertex keeps its live triangles (corners remapped; a triangle with two equal
    /// corners is gone), and a vertex that absorbed `a = st.absorbed[v]` appends the live triangles of
    /// `a`. Per-vertex work on contiguous rows, in parallel, independent of the split.
    fn advance(&self, st: &State, next: &mut Incidence, scratch: &mut Vec<Vec<[u32; 2]>>) {
        let n = self.cursor.len();
        let live = |v: u32, x: u32, y: u32| x != y && x != v && y != v;
        // Each chunk of vertices writes its new rows into its own buffer and the row lengths into
        // `off`; the buffers are then copied to their places.
        scratch.resize_with(n.div_ceil(ADVANCE_CHUNK), Vec::new);
        next.off[1..].par_chunks_mut(ADVANCE_CHUNK).zip(scratch.par_iter_mut()).enumerate().for_each(
            |(ci, (cnt, buf))| {
                buf.clear();
                let lo = ci * ADVANCE_CHUNK;
                for (j, c) in cnt.iter_mut().enumerate() {
                    let v = (lo + j) as u32;
                    let before = buf.len();
                    if st.remap(v) == v {
                        let a = st.absorbed[v as usize].load(Relaxed);
                        let rows = [self.of(v), if a != u32::MAX { self.of(a) } else { &[] }];
                        for row in rows {
                            for &[x, y] in row {
                                let (x, y) = (st.remap(x), st.remap(y));
                                if live(v, x, y) {
                                    buf.push([x, y]);
                                }
                            }
                        }
                    }
                    *c = (buf.len() - before) as u32;
                }
            },
        );
        // Prefix sums of the row lengths: each chunk's base is the sum of the earlier buffers'
        // lengths, then the chunks run in parallel.
        next.off[0] = 0;
        let mut bases = Vec::with_capacity(scratch.len());
        let mut run = 0u32;
        for buf in scratch.iter() {
            bases.push(run);
            run += buf.len() as u32;
        }
        next.off[1..].par_chunks_mut(ADVANCE_CHUNK).zip(bases.par_iter()).for_each(|(cnt, &base)| {
            let mut acc = base;
            for c in cnt.iter_mut() {
                acc += *c;
                *c = acc;
            }
        });
        let total = next.off[n] as usize;
        grow_zeroed(&mut next.fan, total);
        let mut fan_rest = next.fan.as_mut_slice();
        let mut chunks = Vec::with_capacity(scratch.len());
        for buf in scratch.iter() {
            let (f, fr) = fan_rest.split_at_mut(buf.len());
            chunks.push((f, buf));
            fan_rest = fr;
        }
        chunks.into_par_iter().for_each(|(f, buf)| f.copy_from_slice(buf));
    }

    /// The triangles, each once (from the fan of its smallest corner, orientation kept).
    fn triangles(&self) -> Vec<[u32; 3]> {
        let n = self.cursor.len();
        let counts: Vec<usize> = (0..n as u32)
            .into_par_iter()
            .with_min_len(4096)
            .map(|v| self.of(v).iter().filter(|q| v < q[0] && v < q[1]).count())
            .collect();
        let mut tris = Vec::with_capacity(counts.iter().sum());
        for v in 0..n as u32 {
            if counts[v as usize] > 0 {
                tris.extend(self.of(v).iter().filter(|q| v < q[0] && v < q[1]).map(|q| [v, q[0], q[1]]));
            }
        }
        tris
    }

    #[inline]
    fn of(&self, v: u32) -> &[[u32; 2]] {
        &self.fan[self.off[v as usize] as usize..self.off[v as usize + 1] as usize]
    }
}

/// Sets the length of `fan` to `len`: truncates, or replaces it by a new zeroed vector (zeroed
/// pages come from the allocator without a serial fill; the parallel writes that follow touch
/// them first).
fn grow_zeroed(fan: &mut Vec<[u32; 2]>, len: usize) {
    if len <= fan.len() {
        fan.truncate(len);
    } else {
        *fan = vec![[0, 0]; len];
    }
}

/// Classifies vertex `v`: flags and valence (number of distinct neighbours), from its fan.
fn classify(v: u32, inc: &Incidence) -> (u8, u32) {
    let fan = inc.of(v);
    if fan.is_empty() {
        return (LOCKED, 0);
    }
    if fan.len() > MAX_FAN {
        return (LOCKED, 0);
    }
    if fan.iter().any(|&[x, y]| x == v || y == v || x == y) {
        return (LOCKED, 0);
    }
    let np = fan;
    // Manifold: no two triangles share a `next` (or a `prev`).
    for i in 0..np.len() {
        for j in 0..i {
            if np[i][0] == np[j][0] || np[i][1] == np[j][1] {
                return (LOCKED, 0);
            }
        }
    }
    // Walk the fan: from (v, n, p) go to the triangle whose `next` is p. An open fan starts at
    // the triangle without predecessor (no triangle's `prev` is its `next`).
    let k = np.len();
    let start = (0..k).find(|&i| !np.iter().any(|q| q[1] == np[i][0]));
    let boundary = start.is_some();
    let s0 = start.unwrap_or(0);
    let mut cur = s0;
    let mut steps = 1;
    loop {
        let p = np[cur][1];
        match np.iter().position(|q| q[0] == p) {
            None if boundary => break,
            Some(nx) if nx == s0 && !boundary => break,
            Some(nx) if nx != s0 => {
                cur = nx;
                steps += 1;
                if steps > k {
                    return (LOCKED, 0);
                }
            }
            _ => return (LOCKED, 0),
        }
    }
    if steps != np.len() {
        return (LOCKED, 0);
    }
    if boundary {
        (BOUNDARY, np.len() as u32 + 1)
    } else {
        (0, np.len() as u32)
    }
}

/// Working state of one decimation. Fields read and written during the greedy phase are atomics
/// (relaxed loads and stores compile to plain moves) so that spatial regions can run on several
/// threads; a collapse only ever touches vertices of its own region, so no two threads access the
/// same element and the outcome does not depend on scheduling.
struct State {
    /// Positions, 3 `f64` bit patterns per vertex, relative to the bounding-box centre.
    pos: Vec<[AtomicU64; 3]>,
    /// Vertex quadrics, 11 `f64` bit patterns per vertex (the 10 entries, then the weight); merged
    /// at each collapse (a pass never reads a vertex it changed).
    quad: Vec<[AtomicU64; 11]>,
    /// Within a pass: the vertex each vertex absorbed (`u32::MAX` when none).
    absorbed: Vec<AtomicU32>,
    /// Packed per-vertex state, one word so a collapse loads it with one cache miss: flags in
    /// bits 0–7, the pass lock in bit 8, the valence in bits 16–31.
    vs: Vec<AtomicU32>,
    /// Within a pass: the vertex each vertex was collapsed into (itself when not collapsed).
    remap: Vec<AtomicU32>,
    /// The input vertex whose exact position a vertex still has, or `u32::MAX` once it was
    /// moved to an optimised point (so that unmoved vertices are output bit for bit).
    origin: Vec<AtomicU32>,
}

impl State {
    #[inline]
    fn pos(&self, v: u32) -> [f64; 3] {
        self.pos[v as usize].each_ref().map(|c| f64::from_bits(c.load(Relaxed)))
    }

    #[inline]
    fn set_pos(&self, v: u32, p: [f64; 3]) {
        for (slot, c) in self.pos[v as usize].iter().zip(p) {
            slot.store(c.to_bits(), Relaxed);
        }
    }

    #[inline]
    fn flags(&self, v: u32) -> u8 {
        (self.vs[v as usize].load(Relaxed) & 0xff) as u8
    }

    #[inline]
    fn valence(&self, v: u32) -> u32 {
        self.vs[v as usize].load(Relaxed) >> 16
    }

    #[inline]
    fn locked_in_pass(&self, v: u32) -> bool {
        self.vs[v as usize].load(Relaxed) & PLOCK != 0
    }

    #[inline]
    fn remap(&self, v: u32) -> u32 {
        self.remap[v as usize].load(Relaxed)
    }

    #[inline]
    fn quad(&self, v: u32) -> Quadric {
        Quadric::from_atomic(&self.quad[v as usize])
    }

    #[inline]
    fn set_quad(&self, v: u32, q: &Quadric) {
        q.store_atomic(&self.quad[v as usize]);
    }

    /// The position of the vertex that collapsing edge `a`–`b` makes (see [`place_of`]).
    #[inline]
    fn place(&self, a: u32, b: u32) -> [f64; 3] {
        let (fa, fb) = (self.flags(a), self.flags(b));
        let (pa, pb) = (self.pos(a), self.pos(b));
        place_of(&self.quad(a).sum(&self.quad(b)), pa, fa & BOUNDARY != 0, pb, fb & BOUNDARY != 0)
    }
}

/// The position of the vertex made by collapsing an edge with summed quadric `q`, whose ends
/// have positions `pa`, `pb` and boundary flags `ba`, `bb`: a boundary end when only one end is
/// on the boundary, else the quadric's minimiser when it is well conditioned and within the
/// edge's length of its midpoint, else the minimiser along the edge.
#[inline]
fn place_of(q: &Quadric, pa: [f64; 3], ba: bool, pb: [f64; 3], bb: bool) -> [f64; 3] {
    if ba && !bb {
        pa
    } else if bb && !ba {
        pb
    } else {
        let d = sub(pb, pa);
        let l2 = dot(d, d);
        let mid = [0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1]), 0.5 * (pa[2] + pb[2])];
        match q.optimum() {
            Some(o) if dot(sub(o, mid), sub(o, mid)) <= l2 => o,
            _ => along_edge(q, pa, d),
        }
    }
}

/// The minimiser of `q(pa + t d)` over `t` in [0, 1] (a quadratic in `t`).
#[inline]
fn along_edge(q: &Quadric, pa: [f64; 3], d: [f64; 3]) -> [f64; 3] {
    let m = &q.m;
    let ad = [
        m[0] * d[0] + m[1] * d[1] + m[2] * d[2],
        m[1] * d[0] + m[4] * d[1] + m[5] * d[2],
        m[2] * d[0] + m[5] * d[1] + m[7] * d[2],
    ];
    let dad = dot(d, ad);
    let g = dot(ad, pa) + m[3] * d[0] + m[6] * d[1] + m[8] * d[2];
    let t = if dad > 0.0 { (-g / dad).clamp(0.0, 1.0) } else { 0.5 };
    [pa[0] + t * d[0], pa[1] + t * d[1], pa[2] + t * d[2]]
}

/// The cost (mean squared plane distance, mm²: `q(p) / w` for the summed quadric `q` of weight
/// `w`) of collapsing an edge whose ends have quadrics `qa`, `qb`, positions `pa`, `pb` and
/// boundary flags `ba`, `bb` to the point `p` of [`place_of`]. At the optimum it is evaluated in
/// homogeneous coordinates (`det · p`), which takes one division instead of two (equal up to
/// round-off).
#[inline(always)]
fn cost_of(qa: &Quadric, pa: [f64; 3], ba: bool, qb: &Quadric, pb: [f64; 3], bb: bool) -> f64 {
    let q = qa.sum(qb);
    let w = q.w.max(f64::MIN_POSITIVE);
    if ba != bb {
        return q.eval(if ba { pa } else { pb }).max(0.0) / w;
    }
    let d = sub(pb, pa);
    let l2 = dot(d, d);
    if let Some((pn, det)) = q.optimum_homogeneous() {
        // |p − mid|² ≤ |d|², times det².
        let h = 0.5 * det;
        let dm = [pn[0] - h * (pa[0] + pb[0]), pn[1] - h * (pa[1] + pb[1]), pn[2] - h * (pa[2] + pb[2])];
        let det2 = det * det;
        if dot(dm, dm) <= l2 * det2 {
            return q.eval_homogeneous(pn, det).max(0.0) / (det2 * w).max(f64::MIN_POSITIVE);
        }
    }
    q.eval(along_edge(&q, pa, d)).max(0.0) / w
}

/// Which collapses a greedy run may make: every vertex read or written must lie inside.
#[derive(Clone, Copy)]
enum Region<'a> {
    /// No restriction (serial runs).
    All,
    /// A vertex index range (a region of the 4³ grid).
    Range(u32, u32),
    /// A cell of the grid shifted by half a region (`shifted[v]` is the cell of vertex `v`), for
    /// the seams of the first grid.
    Shifted(u8, &'a [u8]),
}

impl Region<'_> {
    #[inline]
    fn inside(&self, v: u32) -> bool {
        match *self {
            Region::All => true,
            Region::Range(lo, hi) => v >= lo && v < hi,
            Region::Shifted(r, cell) => cell[v as usize] == r,
        }
    }
}

/// What one greedy run (a region, the seams, or a whole pass) did.
#[derive(Default)]
struct GreedyOut {
    /// Accepted collapses `(from, into)`, in the order performed.
    merges: Vec<(u32, u32)>,
    removed: usize,
    rejected_flip: usize,
    rejected_topology: usize,
    max_cost: f64,
    /// Candidates that touch another region, left for the serial seam run.
    deferred: Vec<u64>,
}

/// A greedy run: fed candidate keys in visiting order, it collapses what it can.
struct Greedy {
    out: GreedyOut,
    scratch: Scratch,
}

impl Greedy {
    fn new() -> Self {
        Greedy { out: GreedyOut::default(), scratch: Scratch { ring: [(0, 0); MAX_FAN] } }
    }

    /// Greedy collapses over `keys` (in order; see [`make_key`]). `region`: only collapses
    /// entirely inside that region are made, the others are deferred; `need`: stop once this many
    /// triangles are removed (in this run, over all its calls). Returns false once `need` is met.
    fn visit(
        &mut self,
        st: &State,
        inc: &Incidence,
        keys: &[u64],
        region: Region<'_>,
        need: usize,
        cos_min: f64,
    ) -> bool {
        let out = &mut self.out;
        for &key in keys {
            if out.removed >= need {
                return false;
            }
            let cbits = key_cost(key);
            let a = key_vertex(key);
            let b = inc.of(a)[key_index(key)][0];
            if st.locked_in_pass(a) || st.locked_in_pass(b) {
                continue;
            }
            match try_collapse(st, inc, (a, b), cos_min, region, need - out.removed, &mut self.scratch) {
                Ok(nopp) => {
                    out.merges.push((a, b));
                    out.removed += nopp;
                    out.max_cost = out.max_cost.max(f32::from_bits(cbits) as f64);
                }
                Err(Reject::Flip) => out.rejected_flip += 1,
                Err(Reject::Topology) => out.rejected_topology += 1,
                Err(Reject::Budget) => {}
                Err(Reject::Seam) => out.deferred.push(key),
            }
        }
        out.removed < need
    }
}

/// Greedy collapses over `keys` (see [`Greedy::visit`]).
fn greedy(
    st: &State,
    inc: &Incidence,
    keys: &[u64],
    region: Region<'_>,
    need: usize,
    cos_min: f64,
) -> GreedyOut {
    let mut g = Greedy::new();
    g.visit(st, inc, keys, region, need, cos_min);
    g.out
}

/// Whether the edge from `a` (flags `fa`, fan `fan`) to its neighbour `x` (flags `fx`) is a
/// candidate taken from `a`: every undirected edge once (from its smaller end, or for a boundary
/// edge from the end whose fan has it), none at a locked vertex.
#[inline]
fn edge_ok(policy: BoundaryPolicy, a: u32, fa: u8, fan: &[[u32; 2]], x: u32, fx: u8) -> bool {
    if (fa | fx) & LOCKED != 0 {
        return false;
    }
    if fa & fx & BOUNDARY != 0 {
        // An interior edge between two boundary vertices would pinch the mesh.
        return policy != BoundaryPolicy::Locked && !fan.iter().any(|q| q[1] == x);
    }
    a < x
}

/// Ranks the candidate edges of the vertices `lo..hi` (one spatial block): pushes onto `out` the
/// key of every candidate whose kept cost bits are at most `cut` (and its cost within
/// `thr_bits`), sorted (see [`sort_block`]). Edges at a vertex that already took part in a
/// collapse this pass are skipped. With `region`, an edge whose other end lies outside it is not
/// costed (its state may be changing on another thread) but pushed onto `cross` with cost 0.
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn rank_block(
    st: &State,
    inc: &Incidence,
    (lo, hi): (u32, u32),
    policy: BoundaryPolicy,
    (thr_bits, cut): (u32, u32),
    region: Option<(u32, u32)>,
    out: &mut Vec<u64>,
    cross: &mut Vec<u64>,
    tmp: &mut Vec<u64>,
) {
    let start = out.len();
    for a in lo..hi {
        let fan = inc.of(a);
        // (A fan longer than MAX_FAN belongs to a locked vertex; the bound keeps the fan index
        // within its 16 key bits in any case.)
        let wa = st.vs[a as usize].load(Relaxed);
        let fa = (wa & 0xff) as u8;
        if fan.is_empty() || fan.len() > MAX_FAN || fa & LOCKED != 0 || wa & PLOCK != 0 {
            continue;
        }
        let qa = st.quad(a);
        let pa = st.pos(a);
        let ba = fa & BOUNDARY != 0;
        for (i, q) in fan.iter().enumerate() {
            let x = q[0];
            // From an interior vertex only edges to larger indices are candidates (see
            // `edge_ok`), decided without reading the other end.
            if !ba && x < a {
                continue;
            }
            if let Some((rlo, rhi)) = region {
                // (Decided on the index alone: the other end's state is not read.)
                if x < rlo || x >= rhi {
                    cross.push(make_key(0, a, i));
                    continue;
                }
            }
            let wx = st.vs[x as usize].load(Relaxed);
            let fx = (wx & 0xff) as u8;
            if !edge_ok(policy, a, fa, fan, x, fx) || wx & PLOCK != 0 {
                continue;
            }
            let bx = fx & BOUNDARY != 0;
            let c = cost_bits(cost_of(&qa, pa, ba, &st.quad(x), st.pos(x), bx));
            if c <= thr_bits {
                let k = make_key(c, a, i);
                if key_cost(k) <= cut {
                    out.push(k);
                }
            }
        }
    }
    sort_block(&mut out[start..], tmp);
}

/// The sample from which a fused pass estimates its rank cut: the first [`CUT_RUN`] vertices of
/// every `CUT_SAMPLE · CUT_RUN` (vertices are in spatial order, so the runs spread over the
/// surface and each is read as one contiguous piece of memory).
const CUT_SAMPLE: usize = 16;
/// See [`CUT_SAMPLE`].
const CUT_RUN: usize = 64;

/// The kept cost bits (as `f32` bits) of rank `keep` in cost order, from the histogram of the
/// candidates' kept cost bits, each bin standing for `scale` candidates.
fn cut_of_histogram(hist: &[u32], keep: usize, scale: usize) -> u32 {
    let mut below = 0usize;
    let mut cut16 = u16::MAX as usize;
    for (c, &h) in hist.iter().enumerate() {
        below += h as usize * scale;
        if below > keep {
            cut16 = c;
            break;
        }
    }
    (cut16 as u32) << 16
}

/// The rank cut of a fused pass (the kept cost bits of rank `keep`), estimated from the
/// candidates of a fixed sample of the vertices (see [`CUT_SAMPLE`]), and whether it cuts
/// anything. Integer sums over
/// a fixed split, so independent of the thread count.
fn sampled_cut(
    st: &State,
    inc: &Incidence,
    policy: BoundaryPolicy,
    thr_bits: u32,
    keep: usize,
) -> (u32, bool) {
    let n = inc.cursor.len();
    let ns = n.div_ceil(CUT_SAMPLE * CUT_RUN);
    let hists: Vec<Vec<u32>> = (0..SORT_CHUNKS)
        .into_par_iter()
        .map(|p| {
            let mut h = vec![0u32; 1 << 16];
            let (mut keys, mut cross, mut tmp) = (Vec::new(), Vec::new(), Vec::new());
            for s in p * ns / SORT_CHUNKS..(p + 1) * ns / SORT_CHUNKS {
                let a = (s * CUT_SAMPLE * CUT_RUN) as u32;
                let range = (a, (a + CUT_RUN as u32).min(n as u32));
                keys.clear();
                rank_block(
                    st,
                    inc,
                    range,
                    policy,
                    (thr_bits, u32::MAX),
                    None,
                    &mut keys,
                    &mut cross,
                    &mut tmp,
                );
                for k in &keys {
                    h[(k >> 48) as usize] += 1;
                }
            }
            h
        })
        .collect();
    let mut hist = vec![0u32; 1 << 16];
    for h in &hists {
        hist.iter_mut().zip(h).for_each(|(a, b)| *a += b);
    }
    let total = hist.iter().map(|&h| h as usize).sum::<usize>() * CUT_SAMPLE;
    if total > keep {
        (cut_of_histogram(&hist, keep, CUT_SAMPLE), true)
    } else {
        (u32::MAX, false)
    }
}

/// The key of an edge between two regions (pushed by [`rank_block`] as `make_key(0, a, i)`),
/// costed now, or `None` when an end took part in a collapse this pass, the edge is no candidate,
/// or its cost is above `thr_bits` or its kept bits above `cut`.
fn cross_key(
    st: &State,
    inc: &Incidence,
    k: u64,
    policy: BoundaryPolicy,
    (thr_bits, cut): (u32, u32),
) -> Option<u64> {
    let (a, i) = (key_vertex(k), key_index(k));
    let fan = inc.of(a);
    let x = fan[i][0];
    let (wa, wx) = (st.vs[a as usize].load(Relaxed), st.vs[x as usize].load(Relaxed));
    let (fa, fx) = ((wa & 0xff) as u8, (wx & 0xff) as u8);
    if (wa | wx) & PLOCK != 0 || !edge_ok(policy, a, fa, fan, x, fx) {
        return None;
    }
    let (fa, fx) = (fa & BOUNDARY != 0, fx & BOUNDARY != 0);
    let c = cost_bits(cost_of(&st.quad(a), st.pos(a), fa, &st.quad(x), st.pos(x), fx));
    let key = make_key(c, a, i);
    (c <= thr_bits && key_cost(key) <= cut).then_some(key)
}

/// Phase timer printed to stderr when `JAWCAD_DECIMATE_TIMING` is set (for profiling only).
struct Phases {
    on: bool,
    last: std::time::Instant,
    last_cpu: f64,
    acc: [f64; PHASE_NAMES.len()],
    acc_cpu: [f64; PHASE_NAMES.len()],
}

/// CPU time (s) of all threads of this process, from `/proc/self/task/*/schedstat` (Linux; 0
/// elsewhere). Profiling only: on a machine shared with other work it is steadier than the wall
/// time.
fn process_cpu_seconds() -> f64 {
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else { return 0.0 };
    let mut ns = 0u64;
    for e in dir.flatten() {
        let Ok(s) = std::fs::read_to_string(e.path().join("schedstat")) else { continue };
        ns += s.split_whitespace().next().and_then(|x| x.parse::<u64>().ok()).unwrap_or(0);
    }
    ns as f64 * 1e-9
}

const PHASE_NAMES: [&str; 10] = [
    "setup",
    "classify+quadrics",
    "incidence",
    "pass start",
    "rank+cut",
    "order",
    "regions",
    "seams",
    "apply",
    "output",
];

impl Phases {
    fn new() -> Self {
        let on = std::env::var_os("JAWCAD_DECIMATE_TIMING").is_some();
        Phases {
            on,
            last: std::time::Instant::now(),
            last_cpu: if on { process_cpu_seconds() } else { 0.0 },
            acc: [0.0; PHASE_NAMES.len()],
            acc_cpu: [0.0; PHASE_NAMES.len()],
        }
    }

    /// Charges the time since the previous mark to phase `k`.
    #[inline]
    fn mark(&mut self, k: usize) {
        if self.on {
            let now = std::time::Instant::now();
            let cpu = process_cpu_seconds();
            self.acc[k] += (now - self.last).as_secs_f64();
            self.acc_cpu[k] += cpu - self.last_cpu;
            self.last = now;
            self.last_cpu = cpu;
        }
    }

    fn print(&self) {
        if self.on {
            for (what, acc) in [("wall", &self.acc), ("CPU", &self.acc_cpu)] {
                let parts: Vec<String> =
                    PHASE_NAMES.iter().zip(acc).map(|(n, t)| format!("{n} {t:.3}")).collect();
                eprintln!(
                    "decimate phases ({what}, s): {}, total {:.3}",
                    parts.join(", "),
                    acc.iter().sum::<f64>()
                );
            }
        }
    }
}

/// Chunks of the parallel counting sort (a fixed number, so the work splits the same way on any
/// machine; the result does not depend on it anyway).
const SORT_CHUNKS: usize = 8;

/// Stable counting sort by `keys` (each below `n_bins`), in parallel: the destination of every
/// element, i.e. the number of elements with a smaller key or an equal key earlier. Each chunk
/// counts its keys, the chunks' starts per key follow in (key, chunk) order, and each chunk then
/// numbers its elements: the same result as the serial sort whatever the split.
fn counting_ranks(keys: &[u16], n_bins: usize) -> Vec<u32> {
    let chunk = keys.len().div_ceil(SORT_CHUNKS).max(1);
    let mut starts: Vec<Vec<u32>> = keys
        .par_chunks(chunk)
        .map(|c| {
            let mut h = vec![0u32; n_bins];
            for &k in c {
                h[k as usize] += 1;
            }
            h
        })
        .collect();
    let mut run = 0u32;
    for b in 0..n_bins {
        for h in starts.iter_mut() {
            let c = h[b];
            h[b] = run;
            run += c;
        }
    }
    let mut dest = vec![0u32; keys.len()];
    dest.par_chunks_mut(chunk).zip(keys.par_chunks(chunk)).zip(starts.par_iter_mut()).for_each(
        |((d, k), st)| {
            for (out, &key) in d.iter_mut().zip(k) {
                let c = &mut st[key as usize];
                *out = *c;
                *c += 1;
            }
        },
    );
    dest
}

/// Sorts the keys of one block (see [`make_key`]; pushed in increasing slot order):
/// a stable two-pass radix sort on the 16 kept cost bits, which for keys pushed in slot order
/// gives exactly the order of `sort_unstable`, in fewer operations for the larger blocks.
fn sort_block(keys: &mut [u64], tmp: &mut Vec<u64>) {
    debug_assert!(keys.windows(2).all(|w| w[0] & 0xffff_ffff_ffff < w[1] & 0xffff_ffff_ffff));
    if keys.len() <= 48 {
        keys.sort_unstable();
        return;
    }
    tmp.clear();
    tmp.resize(keys.len(), 0);
    let mut h0 = [0u32; 257];
    let mut h1 = [0u32; 257];
    for &k in keys.iter() {
        h0[((k >> 48) & 0xff) as usize + 1] += 1;
        h1[(k >> 56) as usize + 1] += 1;
    }
    for i in 0..256 {
        h0[i + 1] += h0[i];
        h1[i + 1] += h1[i];
    }
    for &k in keys.iter() {
        let c = &mut h0[((k >> 48) & 0xff) as usize];
        tmp[*c as usize] = k;
        *c += 1;
    }
    for &k in tmp.iter() {
        let c = &mut h1[(k >> 56) as usize];
        keys[*c as usize] = k;
        *c += 1;
    }
}

/// Candidate key: the kept cost bits ([`KEY_COST_MASK`] of the cost's `f32` bits) in bits 48–63,
/// the vertex `a` in bits 16–47 and the index of the edge in `a`'s fan (below [`MAX_FAN`]) in bits
/// 0–15, so keys order by kept cost, then by fan slot.
#[inline]
fn make_key(cost_bits: u32, a: u32, i: usize) -> u64 {
    (((cost_bits & KEY_COST_MASK) >> 16) as u64) << 48 | (a as u64) << 16 | i as u64
}

/// The kept cost bits of a key, as `f32` bits.
#[inline]
fn key_cost(k: u64) -> u32 {
    ((k >> 48) as u32) << 16
}

/// The vertex `a` of a key's edge.
#[inline]
fn key_vertex(k: u64) -> u32 {
    (k >> 16) as u32
}

/// The index of a key's edge in the fan of [`key_vertex`].
#[inline]
fn key_index(k: u64) -> usize {
    (k & 0xffff) as usize
}

/// The bits of a non-negative cost as `f32`, which order like the costs.
#[inline]
fn cost_bits(c: f64) -> u32 {
    (c.min(f32::MAX as f64) as f32).to_bits()
}

/// Decimates `mesh` by quadric edge collapses (see the module docs) to the target of `opts`.
pub fn decimate(mesh: &TriMesh, opts: &DecimateOptions) -> Result<(TriMesh, DecimateReport), MeshError> {
    let t_in = mesh.n_triangles();
    let target = match opts.target {
        DecimateTarget::Triangles(n) => n,
        DecimateTarget::Ratio(r) => {
            if !(r > 0.0 && r <= 1.0) {
                return Err(MeshError::Unsupported(format!(
                    "decimate: target ratio must be in (0, 1], got {r}"
                )));
            }
            (t_in as f64 * r).round() as usize
        }
    };
    if !(opts.max_normal_change_deg > 0.0 && opts.max_normal_change_deg <= 90.0) {
        return Err(MeshError::Unsupported(format!(
            "decimate: max_normal_change_deg must be in (0, 90], got {}",
            opts.max_normal_change_deg
        )));
    }
    let err_limit2 = match opts.max_error_mm {
        Some(e) if e.is_finite() && e >= 0.0 => e * e,
        Some(e) => {
            return Err(MeshError::Unsupported(format!(
                "decimate: max_error_mm must be finite and >= 0, got {e}"
            )))
        }
        None => f64::INFINITY,
    };
    let cos_min = opts.max_normal_change_deg.to_radians().cos().max(0.0);
    if 3 * t_in as u64 > u32::MAX as u64 {
        return Err(MeshError::Unsupported(format!(
            "decimate: {t_in} triangles is more than the 32-bit corner indexing allows (1.4e9)"
        )));
    }

    let mut ph = Phases::new();
    let n = mesh.n_vertices();
    let bb = mesh.bounding_box();
    let center = bb.map(|b| b.center()).unwrap_or_else(Point3::origin);
    let positions = mesh.positions();
    // Spatial block of each vertex on a 32³ grid over the bounding box, numbered region-major:
    // 4×4×4 regions of 8×8×8 blocks each, so that a region's blocks are contiguous.
    let vblock0: Vec<u16> = {
        let (lo, ext) = bb
            .map(|b| (b.min - center, b.extent()))
            .unwrap_or((jawcad_core::Vector3::zeros(), jawcad_core::Vector3::zeros()));
        positions
            .par_iter()
            .with_min_len(4096)
            .map(|q| {
                let p = [q.x - center.x, q.y - center.y, q.z - center.z];
                let mut c = [0usize; 3];
                for k in 0..3 {
                    let f = if ext[k] > 0.0 { (p[k] - lo[k]) / ext[k] } else { 0.0 };
                    c[k] = ((f * BLOCKS_PER_AXIS as f64) as usize).min(BLOCKS_PER_AXIS - 1);
                }
                let r = RBLOCKS;
                let rpa = BLOCKS_PER_AXIS / r;
                let region = c[0] / r + rpa * (c[1] / r + rpa * (c[2] / r));
                let local = c[0] % r + r * (c[1] % r + r * (c[2] % r));
                (region * r * r * r + local) as u16
            })
            .collect()
    };
    // Renumber vertices by block (stable counting sort) and order the triangles by the block of
    // their first corner, so that every block's data is contiguous in memory.
    let n_blocks = BLOCKS_PER_AXIS * BLOCKS_PER_AXIS * BLOCKS_PER_AXIS;
    let new_of_old = counting_ranks(&vblock0, n_blocks);
    let old_of_new: Vec<u32> = {
        let inv: Vec<AtomicU32> =
            (0..n).into_par_iter().with_min_len(4096).map(|_| AtomicU32::new(0)).collect();
        new_of_old
            .par_iter()
            .enumerate()
            .with_min_len(4096)
            .for_each(|(v, &d)| inv[d as usize].store(v as u32, Relaxed));
        inv.into_iter().map(AtomicU32::into_inner).collect()
    };
    // Positions relative to the bounding-box centre, in the new order, built in place as the
    // working state (no intermediate copies: every large array is written once).
    let st_pos: Vec<[AtomicU64; 3]> = old_of_new
        .par_iter()
        .with_min_len(4096)
        .map(|&o| {
            let q = positions[o as usize];
            [q.x - center.x, q.y - center.y, q.z - center.z].map(|c| AtomicU64::new(c.to_bits()))
        })
        .collect();
    let vblock: Vec<u16> = old_of_new.par_iter().with_min_len(4096).map(|&o| vblock0[o as usize]).collect();
    let mut tris: Vec<[u32; 3]> = {
        // Counting sort by the block of the first corner, renumbering on the way.
        let key: Vec<u16> =
            mesh.triangles().par_iter().with_min_len(4096).map(|t| vblock0[t[0] as usize]).collect();
        let dest = counting_ranks(&key, n_blocks);
        let sorted: Vec<[AtomicU32; 3]> = (0..mesh.n_triangles())
            .into_par_iter()
            .with_min_len(4096)
            .map(|_| [AtomicU32::new(0), AtomicU32::new(0), AtomicU32::new(0)])
            .collect();
        mesh.triangles().par_iter().zip(&dest).with_min_len(4096).for_each(|(t, &d)| {
            for (slot, &v) in sorted[d as usize].iter().zip(t) {
                slot.store(new_of_old[v as usize], Relaxed);
            }
        });
        sorted.into_iter().map(|t| t.map(AtomicU32::into_inner)).collect()
    };
    drop(vblock0);
    drop(new_of_old);
    let mut inc = Incidence::new(n);
    ph.mark(0);
    inc.rebuild(&tris);
    ph.mark(2);

    // Classify vertices and build their quadrics in one parallel pass over the fans
    // (order-independent). A vertex's quadric is the area-weighted sum of its faces' planes, summed
    // in fan order (deterministic); all these planes pass through the vertex `a`, so the sum is
    // `(x − a)ᵀ M (x − a)` with `M = Σ w n nᵀ`, and only `M` and the weight are accumulated.
    let ld = |v: u32| st_pos[v as usize].each_ref().map(|c| f64::from_bits(c.load(Relaxed)));
    let mut vs: Vec<AtomicU32> = Vec::new();
    let mut st_quad: Vec<[AtomicU64; 11]> = Vec::new();
    (0..n as u32)
        .into_par_iter()
        .with_min_len(4096)
        .map(|v| {
            let (f, val) = classify(v, &inc);
            let a = ld(v);
            let mut m = [0.0f64; 6];
            let mut w = 0.0f64;
            for &[x, y] in inc.of(v) {
                let (b, c) = (ld(x), ld(y));
                let nrm = cross(sub(b, a), sub(c, a));
                let l2 = dot(nrm, nrm);
                if l2 > 0.0 {
                    // w n nᵀ with w = |N| / 2 (the area) and n = N / |N|.
                    let l = l2.sqrt();
                    let s = 0.5 / l;
                    let sn = [s * nrm[0], s * nrm[1], s * nrm[2]];
                    m[0] += sn[0] * nrm[0];
                    m[1] += sn[0] * nrm[1];
                    m[2] += sn[0] * nrm[2];
                    m[3] += sn[1] * nrm[1];
                    m[4] += sn[1] * nrm[2];
                    m[5] += sn[2] * nrm[2];
                    w += 0.5 * l;
                }
            }
            (AtomicU32::new(f as u32 | val.min(0xffff) << 16), Quadric::through(m, a, w).to_atomic())
        })
        .unzip_into_vecs(&mut vs, &mut st_quad);
    let flag = |v: u32| (vs[v as usize].load(Relaxed) & 0xff) as u8;
    let nonmanifold = (0..n as u32)
        .into_par_iter()
        .with_min_len(4096)
        .filter(|&v| flag(v) & LOCKED != 0 && !inc.of(v).is_empty())
        .count();
    // Vertices that may still take part in a collapse: a pass removes at most this many triangles.
    let mut movable =
        (0..n as u32).into_par_iter().with_min_len(4096).filter(|&v| flag(v) & LOCKED == 0).count();
    if opts.boundary == BoundaryPolicy::Preserve {
        // Boundary constraint planes: through each boundary edge, perpendicular to its face.
        let add = |v: u32, q: &Quadric| {
            let s = &st_quad[v as usize];
            let mut cur = Quadric::from_atomic(s);
            cur.add(q);
            cur.store_atomic(s);
        };
        for t in &tris {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if flag(a) & flag(b) & BOUNDARY == 0 {
                    continue;
                }
                let reverse = inc.of(a).iter().any(|q| q[1] == b);
                if reverse {
                    continue;
                }
                let (pa, pb, pc) = (ld(a), ld(b), ld(t[(k + 2) % 3]));
                let e = sub(pb, pa);
                let fnrm = cross(e, sub(pc, pa));
                let m = cross(e, fnrm);
                let l = dot(m, m).sqrt();
                if l > 0.0 {
                    let u = [m[0] / l, m[1] / l, m[2] / l];
                    let q = Quadric::plane(u, -dot(u, pa), BOUNDARY_WEIGHT * dot(e, e));
                    add(a, &q);
                    add(b, &q);
                }
            }
        }
    }
    // Vertices are numbered region-major, so region r owns the index range
    // [region_start[r], region_start[r + 1]): a region test is two comparisons.
    let region_start: Vec<u32> = {
        let per_region = (RBLOCKS * RBLOCKS * RBLOCKS) as u16;
        (0..=N_REGIONS).map(|r| vblock.partition_point(|&b| b / per_region < r as u16) as u32).collect()
    };
    // Cell of every vertex in the grid shifted by half a region (RBLOCKS / 2 blocks per axis).
    let scell: Vec<u8> = {
        let per_region = RBLOCKS * RBLOCKS * RBLOCKS;
        let rpa = BLOCKS_PER_AXIS / RBLOCKS;
        let table: Vec<u8> = (0..BLOCKS_PER_AXIS * BLOCKS_PER_AXIS * BLOCKS_PER_AXIS)
            .map(|b| {
                let (region, local) = (b / per_region, b % per_region);
                let c = [
                    (region % rpa) * RBLOCKS + local % RBLOCKS,
                    (region / rpa % rpa) * RBLOCKS + local / RBLOCKS % RBLOCKS,
                    (region / (rpa * rpa)) * RBLOCKS + local / (RBLOCKS * RBLOCKS),
                ];
                let s = c.map(|x| (x + RBLOCKS / 2) / RBLOCKS);
                (s[0] + (rpa + 1) * (s[1] + (rpa + 1) * s[2])) as u8
            })
            .collect();
        vblock.par_iter().with_min_len(4096).map(|&b| table[b as usize]).collect()
    };
    let st = State {
        pos: st_pos,
        quad: st_quad,
        absorbed: (0..n).into_par_iter().with_min_len(4096).map(|_| AtomicU32::new(u32::MAX)).collect(),
        vs,
        remap: (0..n as u32).into_par_iter().with_min_len(4096).map(AtomicU32::new).collect(),
        origin: old_of_new.par_iter().with_min_len(4096).map(|&o| AtomicU32::new(o)).collect(),
    };

    let mut report = DecimateReport {
        triangles_in: t_in,
        triangles_out: t_in,
        vertices_in: n,
        vertices_out: n,
        target_triangles: target,
        target_reached: t_in <= target,
        collapses: 0,
        rejected_flip: 0,
        rejected_topology: 0,
        passes: 0,
        nonmanifold_vertices: nonmanifold,
        max_collapse_error_mm: 0.0,
    };

    ph.mark(1);
    let mut cut_mult = RANK_CUT;
    let mut order: Vec<u64> = Vec::new();
    let mut ranked: Vec<Vec<u64>> = vec![Vec::new(); N_REGIONS];
    // First vertex of every spatial block (vertices are numbered by block).
    let block_start: Vec<u32> =
        (0..=n_blocks).map(|b| vblock.partition_point(|&x| (x as usize) < b) as u32).collect();
    let mut spare = Incidence::new(n);
    let mut scratch: Vec<Vec<[u32; 2]>> = Vec::new();
    let policy = opts.boundary;
    // Live triangles (index-degenerate input triangles count until the first pass drops them).
    let mut n_tris = tris.len();
    let mut changed = false;
    while n_tris > target && report.passes < 1000 {
        report.passes += 1;
        // 1. Candidate edges: entry `i` of the fan of vertex `a` is the edge from `a` to the
        // entry's `next` corner (key: `make_key`); every undirected edge is taken once (from its smaller end, or for a
        // boundary edge from the end whose fan has it), if its cost is within `max_error_mm`.
        let need = n_tris - target;
        let edge_goal = need.div_ceil(2);
        let thr_bits = cost_bits(err_limit2);
        let keep = cut_mult.saturating_mul(edge_goal);
        ph.mark(3);
        // A pass that cannot reach the target (each collapse removes at most two triangles and
        // uses up two movable vertices) needs no budgets, so it can rank each block just before
        // visiting it, while the block's data is in cache ("fused"); its rank cut is estimated
        // from a sample. Other passes rank everything first.
        let fused = movable <= need && inc.fan.len() / 2 >= MIN_PARALLEL_CANDIDATES;
        let cut_applied;
        let mut n_cand: usize;
        let blocked;
        // Greedy runs, candidates deferred to the seams, and what is left to remove after the
        // regions.
        let (mut runs, mut seams, left): (Vec<GreedyOut>, Vec<u64>, usize) = if fused {
            let (cut, applied) = sampled_cut(&st, &inc, policy, thr_bits, keep);
            cut_applied = applied;
            blocked = true;
            ph.mark(4);
            let (st_r, inc_r, bs, rs) = (&st, &inc, &block_start, &region_start);
            let per_region = RBLOCKS * RBLOCKS * RBLOCKS;
            let outs: Vec<(GreedyOut, Vec<u64>, usize)> = (0..N_REGIONS)
                .into_par_iter()
                .map(|r| {
                    let mut g = Greedy::new();
                    let (mut keys, mut tmp, mut cross) = (Vec::new(), Vec::new(), Vec::new());
                    let (lo, hi) = (rs[r], rs[r + 1]);
                    let mut count = 0usize;
                    for bl in r * per_region..(r + 1) * per_region {
                        keys.clear();
                        let range = (bs[bl], bs[bl + 1]);
                        rank_block(
                            st_r,
                            inc_r,
                            range,
                            policy,
                            (thr_bits, cut),
                            Some((lo, hi)),
                            &mut keys,
                            &mut cross,
                            &mut tmp,
                        );
                        count += keys.len();
                        g.visit(st_r, inc_r, &keys, Region::Range(lo, hi), need, cos_min);
                    }
                    (g.out, cross, count)
                })
                .collect();
            ph.mark(6);
            // The edges between regions are costed now that no region runs: an edge whose ends
            // are both untouched has its pass-start cost.
            let cross: Vec<u64> = outs
                .par_iter()
                .flat_map_iter(|o| {
                    o.1.iter().filter_map(|&k| cross_key(st_r, inc_r, k, policy, (thr_bits, cut)))
                })
                .collect();
            n_cand = outs.iter().map(|o| o.2).sum::<usize>() + cross.len();
            let mut runs: Vec<GreedyOut> = outs.into_iter().map(|o| o.0).collect();
            let mut seams = cross;
            for r in runs.iter_mut() {
                seams.append(&mut r.deferred);
            }
            let left = need - runs.iter().map(|r| r.removed).sum::<usize>().min(need);
            (runs, seams, left)
        } else {
            // 2. Rank every region in parallel, keeping the edges under the threshold; within a
            // region, candidates are visited block by block, each block in cost order: far-apart
            // edges do not interact, so this differs from the global order only at block seams,
            // and it keeps the memory the collapses touch in cache.
            {
                let (st_r, inc_r, bs) = (&st, &inc, &block_start);
                ranked.par_iter_mut().enumerate().for_each(|(r, out)| {
                    out.clear();
                    let (mut tmp, mut cross) = (Vec::new(), Vec::new());
                    let per_region = RBLOCKS * RBLOCKS * RBLOCKS;
                    for bl in r * per_region..(r + 1) * per_region {
                        let range = (bs[bl], bs[bl + 1]);
                        let thr = (thr_bits, u32::MAX);
                        rank_block(st_r, inc_r, range, policy, thr, None, out, &mut cross, &mut tmp);
                    }
                });
            }
            n_cand = ranked.iter().map(|r| r.len()).sum();
            // A pass with far more candidates than it can use keeps only the cheapest (an exact
            // rank cut), so that a pass limited by its budget does not spend it on the expensive
            // edges of the first blocks it visits.
            cut_applied = n_cand > keep;
            if cut_applied {
                // The kept cost bits take 2^16 values: the exact rank cut (the value of rank
                // `keep` in cost order) comes from their histogram (integer sums, so independent
                // of the split).
                let hist = ranked
                    .par_iter()
                    .with_min_len(N_REGIONS / 4)
                    .fold(
                        || vec![0u32; 1 << 16],
                        |mut h, r| {
                            for k in r {
                                h[(k >> 48) as usize] += 1;
                            }
                            h
                        },
                    )
                    .reduce(
                        || vec![0u32; 1 << 16],
                        |mut x, y| {
                            x.iter_mut().zip(&y).for_each(|(a, b)| *a += b);
                            x
                        },
                    );
                let cut = cut_of_histogram(&hist, keep, 1);
                ranked.par_iter_mut().for_each(|r| r.retain(|&k| key_cost(k) <= cut));
                n_cand = ranked.iter().map(|r| r.len()).sum();
            }
            if n_cand == 0 {
                break;
            }
            ph.mark(4);
            // 3. Small passes use the exact global order, serially.
            blocked = n_cand >= MIN_PARALLEL_CANDIDATES;
            if !blocked {
                order.clear();
                for r in &ranked {
                    order.extend_from_slice(r);
                }
                order.sort_unstable();
            }
            ph.mark(5);
            if blocked {
                // 4. Greedy collapses: regions in parallel, then the seams between them. Each
                // region may remove its share of the triangles still to go, in proportion to its
                // candidates; the seams get the rest. So a pass never overshoots the target.
                let (st_r, inc_r, rk, rs) = (&st, &inc, &ranked, &region_start);
                let total = n_cand as u128;
                let budget = |r: usize| ((need as u128 * rk[r].len() as u128) / total) as usize;
                let mut runs: Vec<GreedyOut> = (0..N_REGIONS)
                    .into_par_iter()
                    .map(|r| greedy(st_r, inc_r, &rk[r], Region::Range(rs[r], rs[r + 1]), budget(r), cos_min))
                    .collect();
                ph.mark(6);
                let left = need - runs.iter().map(|r| r.removed).sum::<usize>().min(need);
                let seams: Vec<u64> = runs.iter_mut().flat_map(|r| std::mem::take(&mut r.deferred)).collect();
                (runs, seams, left)
            } else {
                (vec![greedy(&st, &inc, &order, Region::All, need, cos_min)], Vec::new(), 0)
            }
        };
        if blocked {
            seams.par_sort_unstable();
            // The seams lie inside the cells of the grid shifted by half a region: run those cells
            // in parallel (each in global cost order, with its share of what is left), then the
            // few collapses that cross a shifted cell too, serially.
            let mut counts = vec![0usize; N_SHIFTED + 1];
            for &k in &seams {
                counts[scell[key_vertex(k) as usize] as usize + 1] += 1;
            }
            for i in 0..N_SHIFTED {
                counts[i + 1] += counts[i];
            }
            let sbounds = counts.clone();
            let mut bucketed = vec![0u64; seams.len()];
            for &k in &seams {
                let c = &mut counts[scell[key_vertex(k) as usize] as usize];
                bucketed[*c] = k;
                *c += 1;
            }
            let stotal = seams.len().max(1) as u128;
            let sbudget =
                |r: usize| ((left as u128 * (sbounds[r + 1] - sbounds[r]) as u128) / stotal) as usize;
            let (st_r, inc_r, bk, sc) = (&st, &inc, &bucketed, &scell);
            let mut sruns: Vec<GreedyOut> = (0..N_SHIFTED)
                .into_par_iter()
                .map(|r| {
                    let keys = &bk[sbounds[r]..sbounds[r + 1]];
                    greedy(st_r, inc_r, keys, Region::Shifted(r as u8, sc), sbudget(r), cos_min)
                })
                .collect();
            let left2 = left - sruns.iter().map(|r| r.removed).sum::<usize>().min(left);
            let mut rest: Vec<u64> = sruns.iter_mut().flat_map(|r| std::mem::take(&mut r.deferred)).collect();
            rest.par_sort_unstable();
            if ph.on {
                eprintln!("  seams {} candidates, serial rest {}", bucketed.len(), rest.len());
            }
            runs.append(&mut sruns);
            runs.push(greedy(&st, &inc, &rest, Region::All, left2, cos_min));
        }
        ph.mark(7);
        let mut pass_collapses = 0usize;
        for r in &runs {
            pass_collapses += r.merges.len();
            report.rejected_flip += r.rejected_flip;
            report.rejected_topology += r.rejected_topology;
            report.max_collapse_error_mm = report.max_collapse_error_mm.max(r.max_cost.sqrt());
        }
        report.collapses += pass_collapses;
        movable = movable.saturating_sub(pass_collapses);
        if pass_collapses == 0 {
            if !cut_applied {
                break;
            }
            cut_mult = cut_mult.saturating_mul(4);
            continue;
        }
        // A pass that removed little means the cheapest edges cannot collapse (flips, topology):
        // widen the rank cut while passes starve, restore it after.
        let removed_now: usize = runs.iter().map(|r| r.removed).sum();
        let starved = removed_now * 8 < need;
        cut_mult = if starved { cut_mult.saturating_mul(4) } else { RANK_CUT };
        // 5. Apply the pass: update the incidence (remapped corners, collapsed triangles gone).
        inc.advance(&st, &mut spare, &mut scratch);
        std::mem::swap(&mut inc, &mut spare);
        n_tris = inc.fan.len() / 3;
        changed = true;
        if ph.on {
            eprintln!(
                "pass {}{}: {} candidates (cut x{}), {} collapses, {} triangles left, rejected so far {} flip {} topology; CPU so far (s): rank {:.3} regions {:.3} seams {:.3} apply {:.3}",
                report.passes,
                if fused { " (fused)" } else { "" },
                n_cand,
                cut_mult,
                pass_collapses,
                n_tris,
                report.rejected_flip,
                report.rejected_topology,
                ph.acc_cpu[4],
                ph.acc_cpu[6],
                ph.acc_cpu[7],
                ph.acc_cpu[8]
            );
        }
        // Every vertex takes part in at most one collapse per pass, so the runs reset disjoint
        // vertices.
        runs.par_iter().for_each(|r| {
            for &(a, b) in &r.merges {
                st.remap[a as usize].store(a, Relaxed);
                st.absorbed[b as usize].store(u32::MAX, Relaxed);
                for v in [a, b] {
                    let w = st.vs[v as usize].load(Relaxed);
                    st.vs[v as usize].store(w & !PLOCK, Relaxed);
                }
            }
        });
        ph.mark(8);
    }

    if changed {
        tris = inc.triangles();
    }
    ph.mark(8);
    // Compact vertices in index order and return to the input frame.
    let mut used = vec![u32::MAX; n];
    for t in &tris {
        for &v in t {
            used[v as usize] = 0;
        }
    }
    let mut out_pos = Vec::new();
    for (v, u) in used.iter_mut().enumerate() {
        if *u == 0 {
            *u = out_pos.len() as u32;
            let o = st.origin[v].load(Relaxed);
            if o == u32::MAX {
                let p = st.pos(v as u32);
                out_pos.push(Point3::new(p[0] + center.x, p[1] + center.y, p[2] + center.z));
            } else {
                out_pos.push(mesh.positions()[o as usize]);
            }
        }
    }
    for t in &mut tris {
        for v in t.iter_mut() {
            *v = used[*v as usize];
        }
    }
    report.triangles_out = tris.len();
    report.vertices_out = out_pos.len();
    report.target_reached = tris.len() <= target;
    ph.mark(9);
    ph.print();
    Ok((TriMesh::from_parts_trusted(out_pos, tris), report))
}

/// [`tol::is_degenerate_area`] on squared lengths (`s`: squared twice-area, `lmax2`: longest edge
/// length²), so the collapse checks need no square roots. NaN counts as degenerate.
#[inline]
fn degenerate2(s: f64, lmax2: f64) -> bool {
    let k = 2.0 * tol::DEGENERATE_AREA_REL * lmax2;
    let nondegenerate = s > k * k && lmax2 > 0.0;
    !nondegenerate
}

/// Per-run scratch memory of [`try_collapse`] (not zeroed per call).
struct Scratch {
    /// The live triangles around the edge, not on it, as (next, prev): first those of `a`.
    ring: [(u32, u32); MAX_FAN],
}

enum Reject {
    Flip,
    Topology,
    Seam,
    /// The collapse would remove more triangles than the pass may still remove.
    Budget,
}

/// Checks the collapse of `a` into `b` against the current state and, when valid, commits it:
/// `b` moves to the collapse point, `a` is remapped to `b`, both are locked for the pass, the
/// valences are updated and the quadric of `a` is added to that of `b`. Returns the number of triangles
/// removed. With `region`, a collapse touching a vertex outside that region is a `Seam` reject.
fn try_collapse(
    st: &State,
    inc: &Incidence,
    (a, b): (u32, u32),
    cos_min: f64,
    region: Region<'_>,
    budget: usize,
    scratch: &mut Scratch,
) -> Result<usize, Reject> {
    // Gather both fans in the current state: (next, prev) of each live triangle not on the edge.
    let ring = &mut scratch.ring;
    let mut nr = 0usize;
    let mut opp = [u32::MAX; 2];
    let mut nopp = 0usize;
    let mut na_ring = 0usize;
    for (v, other) in [(a, b), (b, a)] {
        if v == b {
            na_ring = nr;
        }
        for &[x, y] in inc.of(v) {
            let (x, y) = (st.remap(x), st.remap(y));
            // Triangles collapsed earlier in this pass have two equal corners.
            if x == y || x == v || y == v {
                continue;
            }
            if x == other || y == other {
                if v == a {
                    if nopp == 2 {
                        return Err(Reject::Topology);
                    }
                    opp[nopp] = if x == other { y } else { x };
                    nopp += 1;
                }
                continue;
            }
            if nr == MAX_FAN {
                return Err(Reject::Topology);
            }
            ring[nr] = (x, y);
            nr += 1;
        }
    }
    if !matches!(region, Region::All) {
        let inside = |v: u32| region.inside(v);
        if !(inside(a) && inside(b) && ring[..nr].iter().all(|q| inside(q.0) && inside(q.1))) {
            return Err(Reject::Seam);
        }
    }
    if nopp == 0 || (nopp == 2 && opp[0] == opp[1]) {
        return Err(Reject::Topology);
    }
    if nopp > budget {
        return Err(Reject::Budget);
    }
    // Link condition: every common neighbour of a and b is opposite the edge. Both fans are
    // manifold (a vertex whose fan is not is locked, and collapses keep fans manifold), so the
    // `next` corners of a vertex's live triangles are its neighbours, each once; for an interior
    // vertex only the edge's two triangles' `next` corners are missing from its ring (the other
    // end of the edge and one opposite vertex), for a boundary vertex also the far end of its open
    // fan, which the `prev` corners add. So the link condition holds exactly when no ring corner of
    // `a` other than an opposite vertex is a ring corner of `b`.
    let (fa, fb) = (st.flags(a), st.flags(b));
    let (ring_a, ring_b) = ring[..nr].split_at(na_ring);
    let b_has = |x: u32| ring_b.iter().any(|r| r.0 == x || (fb & BOUNDARY != 0 && r.1 == x));
    for r in ring_a {
        let shared = |x: u32| x != opp[0] && x != opp[1] && b_has(x);
        if shared(r.0) || (fa & BOUNDARY != 0 && shared(r.1)) {
            return Err(Reject::Topology);
        }
    }
    // Valences: opposite vertices keep at least 3 (interior) / 2 (boundary) neighbours.
    for &c in &opp[..nopp] {
        let fc = st.flags(c);
        if fc & LOCKED != 0 {
            continue;
        }
        let min = if fc & BOUNDARY != 0 { 3 } else { 4 };
        if st.valence(c) < min {
            return Err(Reject::Topology);
        }
    }
    let va = st.valence(a) as usize;
    let vb = st.valence(b) as usize;
    let new_val = (va + vb).saturating_sub(2 + nopp);
    if new_val < 3 {
        return Err(Reject::Topology);
    }
    // Geometry: no remaining triangle may flip, turn too far or degenerate.
    let p = st.place(a, b);
    let (pa, pb) = (st.pos(a), st.pos(b));
    let ring = &ring[..nr];
    let cos2_min = cos_min * cos_min;
    // The summed normal of the fans (computed only when a degenerate old triangle needs it).
    let fans_normal = || {
        let mut nsum = [0.0; 3];
        for (i, r) in ring.iter().enumerate() {
            let pv = if i < na_ring { pa } else { pb };
            let n0 = cross(sub(st.pos(r.0), pv), sub(st.pos(r.1), pv));
            nsum = [nsum[0] + n0[0], nsum[1] + n0[1], nsum[2] + n0[2]];
        }
        nsum
    };
    for (i, r) in ring.iter().enumerate() {
        let pv = if i < na_ring { pa } else { pb };
        let (px, py) = (st.pos(r.0), st.pos(r.1));
        let (ex, ey) = (sub(px, pv), sub(py, pv));
        let n0 = cross(ex, ey);
        let e1 = sub(px, p);
        let e2 = sub(py, p);
        let n1 = cross(e1, e2);
        let s1 = dot(n1, n1);
        let e3 = sub(py, px);
        let lmax2 = dot(e1, e1).max(dot(e2, e2)).max(dot(e3, e3));
        if degenerate2(s1, lmax2) {
            return Err(Reject::Flip);
        }
        let s0 = dot(n0, n0);
        let lmax0 = dot(ex, ex).max(dot(ey, ey)).max(dot(e3, e3));
        // A degenerate old triangle has no normal of its own: compare with the fans' normal.
        let (reference, sr) = if degenerate2(s0, lmax0) {
            let f = fans_normal();
            (f, dot(f, f))
        } else {
            (n0, s0)
        };
        // cos(angle) > cos_min, squared (cos_min >= 0); written so that NaN counts as a turn too
        // far.
        let d = dot(n1, reference);
        let turns_ok = d > 0.0 && d * d > cos2_min * s1 * sr;
        if !turns_ok {
            return Err(Reject::Flip);
        }
    }
    // Commit.
    let same = |q: [f64; 3]| q.iter().zip(&p).all(|(x, y)| x.to_bits() == y.to_bits());
    if same(pa) {
        st.origin[b as usize].store(st.origin[a as usize].load(Relaxed), Relaxed);
    } else if !same(pb) {
        st.origin[b as usize].store(u32::MAX, Relaxed);
    }
    st.set_pos(b, p);
    let wb = st.vs[b as usize].load(Relaxed);
    let wb = (wb & 0xffff) | (fa & BOUNDARY) as u32 | PLOCK | (new_val.min(0xffff) as u32) << 16;
    st.vs[b as usize].store(wb, Relaxed);
    for &c in &opp[..nopp] {
        if st.flags(c) & LOCKED == 0 {
            // Plain load and store, not a locked read-modify-write: only this run touches `c`.
            let w = st.vs[c as usize].load(Relaxed);
            st.vs[c as usize].store(w - (1 << 16), Relaxed);
        }
    }
    st.remap[a as usize].store(b, Relaxed);
    st.absorbed[b as usize].store(a, Relaxed);
    st.set_quad(b, &st.quad(a).sum(&st.quad(b)));
    let w = st.vs[a as usize].load(Relaxed);
    st.vs[a as usize].store(w | PLOCK, Relaxed);
    Ok(nopp)
}
