//! BVH-versus-BVH traversal of two meshes, the second under a rigid motion, and the vertex-to-surface
//! contacts built on it (the collision queries of a rigid-body contact simulation).
//!
//! Method: simultaneous depth-first descent of two bounding-volume trees (Gottschalk, Lin & Manocha,
//! "OBBTree", SIGGRAPH 1996; Ericson, *Real-Time Collision Detection*, 2005, §6.5), descending the
//! node with the larger box first. The second tree is never rebuilt: each of its node boxes is moved
//! lazily, when the traversal first reaches it, to the conservative axis-aligned box of the rotated
//! box (centre `R c + t`, half-extents `|R| e`, Arvo, *Graphics Gems* 1990), and cached for the rest of
//! the call; leaf triangles are transformed once per call in the same way. Node pairs whose boxes
//! are farther apart than the margin are pruned. All buffers live in a reusable [`PairScratch`] (no
//! allocation per call once it has grown).
//!
//! Contacts ([`vertex_contacts`]): for every vertex of either mesh within the margin of the other
//! surface, its closest point there, the distance, signed by the closest triangle's outward normal
//! (negative = the vertex lies behind the other surface, i.e. penetrates), and that normal. Each
//! vertex is tested only through the one triangle that *owns* it (its first incident triangle): every
//! triangle within the margin of the vertex is within the margin of the owner's box, so every such
//! triangle is paired with the owner, and no vertex is tested twice against one triangle.
//!
//! Frames: every output is in the frame of the first mesh (`self` / `a`); `other_to_self` maps the
//! second mesh's coordinates into it (mm). The traversal is serial and its order depends only on the
//! two trees and the motion, so results are deterministic.

use crate::bvh::Bvh;
use crate::query::closest_point_triangle;
use crate::TriMesh;
use jawcad_core::{Isometry3, Point3, Vector3};

/// Initial capacity of the traversal stack.
const PAIR_STACK: usize = 128;

/// Reusable buffers of [`Bvh::for_each_pair_within`] and [`vertex_contacts`].
#[derive(Clone, Debug, Default)]
pub struct PairScratch {
    stack: Vec<(u32, u32)>,
    /// Moved boxes of the other tree's nodes (`min`, `max`), valid where `box_stamp == epoch`.
    boxes: Vec<([f64; 3], [f64; 3])>,
    box_stamp: Vec<u32>,
    /// Moved triangles of the other tree (BVH order), valid where `tri_stamp == epoch`.
    tris: Vec<[Point3; 3]>,
    tri_boxes: Vec<([f64; 3], [f64; 3])>,
    tri_stamp: Vec<u32>,
    epoch: u32,
    /// Leaf pairs of the current call.
    leaves: Vec<(u32, u32)>,
}

impl PairScratch {
    /// Starts a new call: sizes the caches for `other` and invalidates them.
    fn begin(&mut self, other: &Bvh) {
        let nn = other.nodes.len();
        let nt = other.tris.len();
        if self.boxes.len() < nn {
            self.boxes.resize(nn, ([0.0; 3], [0.0; 3]));
            self.box_stamp.resize(nn, 0);
        }
        if self.tris.len() < nt {
            self.tris.resize(nt, [Point3::origin(); 3]);
            self.tri_boxes.resize(nt, ([0.0; 3], [0.0; 3]));
            self.tri_stamp.resize(nt, 0);
        }
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == 0 {
            self.box_stamp.iter_mut().for_each(|s| *s = 0);
            self.tri_stamp.iter_mut().for_each(|s| *s = 0);
            self.epoch = 1;
        }
        self.stack.clear();
    }
}

/// One candidate pair of [`Bvh::for_each_pair_within`]: a triangle of each mesh whose bounding boxes
/// (the second's after the motion) are within the margin of each other.
#[derive(Clone, Copy, Debug)]
pub struct TrianglePair<'a> {
    /// Triangle id in the first mesh (`self`).
    pub self_triangle: u32,
    /// Triangle id in the second mesh (`other`).
    pub other_triangle: u32,
    /// Position of the first triangle in its BVH's order (see [`Bvh::triangle_ids`]).
    pub self_slot: u32,
    /// Position of the second triangle in its BVH's order.
    pub other_slot: u32,
    /// Corners of the first triangle (first mesh's frame, mm).
    pub self_corners: &'a [Point3; 3],
    /// Corners of the second triangle moved into the first mesh's frame (mm).
    pub other_corners: &'a [Point3; 3],
}

#[inline(always)]
fn moved_box(r: &[[f64; 3]; 3], t: &[f64; 3], min: &[f64; 3], max: &[f64; 3]) -> ([f64; 3], [f64; 3]) {
    let c = [0.5 * (min[0] + max[0]), 0.5 * (min[1] + max[1]), 0.5 * (min[2] + max[2])];
    let e = [0.5 * (max[0] - min[0]), 0.5 * (max[1] - min[1]), 0.5 * (max[2] - min[2])];
    let mut lo = [0.0; 3];
    let mut hi = [0.0; 3];
    for i in 0..3 {
        let cc = r[i][0] * c[0] + r[i][1] * c[1] + r[i][2] * c[2] + t[i];
        // A hair of slack for the rounding of the rotated centre and extents.
        let ee = r[i][0].abs() * e[0] + r[i][1].abs() * e[1] + r[i][2].abs() * e[2];
        let ee = ee + (ee + cc.abs()) * 4.0 * f64::EPSILON;
        lo[i] = cc - ee;
        hi[i] = cc + ee;
    }
    (lo, hi)
}

#[inline(always)]
fn boxes_within(amin: &[f64; 3], amax: &[f64; 3], bmin: &[f64; 3], bmax: &[f64; 3], m: f64) -> bool {
    amin[0] <= bmax[0] + m
        && bmin[0] <= amax[0] + m
        && amin[1] <= bmax[1] + m
        && bmin[1] <= amax[1] + m
        && amin[2] <= bmax[2] + m
        && bmin[2] <= amax[2] + m
}

#[inline(always)]
fn tri_box(t: &[Point3; 3]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [t[0].x, t[0].y, t[0].z];
    let mut hi = lo;
    for p in &t[1..] {
        let q = [p.x, p.y, p.z];
        for k in 0..3 {
            lo[k] = if q[k] < lo[k] { q[k] } else { lo[k] };
            hi[k] = if q[k] > hi[k] { q[k] } else { hi[k] };
        }
    }
    (lo, hi)
}

impl Bvh {
    /// The original triangle id at each position of the BVH's order.
    pub fn triangle_ids(&self) -> &[u32] {
        &self.ids
    }

    /// Calls `f` for every pair of triangles, one of `self` and one of `other` moved by
    /// `other_to_self`, that intersect (exact predicates, as in [`crate::selfintersect`]; the two
    /// meshes share no vertex). The "all colliding triangle pairs" query of FCL, coal or MeshLib.
    /// Degenerate triangles are skipped. Order: the traversal order, deterministic.
    pub fn for_each_intersecting_pair(
        &self,
        other: &Bvh,
        other_to_self: &Isometry3,
        scratch: &mut PairScratch,
        mut f: impl FnMut(&TrianglePair<'_>),
    ) {
        // Distinct index sets, so that no corner counts as shared by index.
        const IP: [u32; 3] = [0, 1, 2];
        const IQ: [u32; 3] = [3, 4, 5];
        self.for_each_pair_within(other, other_to_self, 0.0, scratch, |pair| {
            let (p, q) = (pair.self_corners, pair.other_corners);
            let degenerate = |t: &[Point3; 3]| (t[1] - t[0]).cross(&(t[2] - t[0])).norm_squared() == 0.0;
            if !degenerate(p) && !degenerate(q) && crate::selfintersect::triangles_intersect(p, &IP, q, &IQ) {
                f(pair);
            }
        });
    }

    /// Calls `f` for every pair of triangles, one of `self` and one of `other` moved by
    /// `other_to_self`, whose bounding boxes come within `margin_mm` of each other (touching
    /// counts; a superset of the pairs within `margin_mm`, and of the pairs that intersect).
    /// A non-finite or negative margin is taken as 0. Order: the traversal order, deterministic.
    pub fn for_each_pair_within(
        &self,
        other: &Bvh,
        other_to_self: &Isometry3,
        margin_mm: f64,
        scratch: &mut PairScratch,
        mut f: impl FnMut(&TrianglePair<'_>),
    ) {
        if self.nodes.is_empty() || other.nodes.is_empty() {
            return;
        }
        let m = clean_margin(margin_mm);
        scratch.begin(other);
        let mv = Motion::of(other_to_self);
        let mut leaves = std::mem::take(&mut scratch.leaves);
        leaves.clear();
        self.leaf_pairs(other, &mv, m, scratch, &mut leaves);
        for &(na, nb) in &leaves {
            self.leaf_leaf(other, other_to_self, na, nb, m, scratch, &mut f);
        }
        scratch.leaves = leaves;
    }

    /// [`Bvh::for_each_pair_within`] with temporal coherence: the leaf pairs found within
    /// `margin_mm + slack_mm` at some earlier pose are kept in `cache` and reused, without a
    /// traversal, while every point of `other` has moved less than `slack_mm` from that pose (the
    /// bound is taken over the corners of `other`'s root box: a rigid motion's displacement is
    /// affine in the point, so its norm peaks at a corner) and the cached search distance is at most
    /// `margin_mm + 2 slack_mm` (a cache built for a much wider search is rebuilt, so that its far
    /// pairs are not box-tested at every call). The pairs reported are exactly those of
    /// [`Bvh::for_each_pair_within`], in the cached order. Use one cache per pair of trees.
    #[allow(clippy::too_many_arguments)]
    pub fn for_each_pair_within_coherent(
        &self,
        other: &Bvh,
        other_to_self: &Isometry3,
        margin_mm: f64,
        slack_mm: f64,
        cache: &mut PairCache,
        scratch: &mut PairScratch,
        mut f: impl FnMut(&TrianglePair<'_>),
    ) {
        if self.nodes.is_empty() || other.nodes.is_empty() {
            return;
        }
        let m = clean_margin(margin_mm);
        let slack = clean_margin(slack_mm);
        scratch.begin(other);
        let root = &other.nodes[0];
        let reuse = cache.pose.is_some_and(|p| {
            let mut d = 0.0f64;
            for k in 0..8 {
                let c = Point3::new(
                    if k & 1 == 0 { root.min[0] } else { root.max[0] },
                    if k & 2 == 0 { root.min[1] } else { root.max[1] },
                    if k & 4 == 0 { root.min[2] } else { root.max[2] },
                );
                d = d.max((p * c - other_to_self * c).norm());
            }
            // A little slack for the rounding of the moved boxes. A cache built for a much larger
            // margin (a simulation's first steps search wider) is rebuilt: its many far pairs
            // would all be box-tested at every step.
            d + m + 1e-9 * (1.0 + d) <= cache.margin && cache.margin <= m + 2.0 * slack + 1e-9
        });
        let mv = Motion::of(other_to_self);
        if !reuse {
            cache.leaves.clear();
            let mc = m + slack;
            self.leaf_pairs(other, &mv, mc, scratch, &mut cache.leaves);
            cache.pose = Some(*other_to_self);
            cache.margin = mc;
        }
        let epoch = scratch.epoch;
        for &(na, nb) in &cache.leaves {
            let nbu = nb as usize;
            if scratch.box_stamp[nbu] != epoch {
                let b = &other.nodes[nbu];
                scratch.boxes[nbu] = moved_box(&mv.r, &mv.t, &b.min, &b.max);
                scratch.box_stamp[nbu] = epoch;
            }
            let a = &self.nodes[na as usize];
            let (bmin, bmax) = scratch.boxes[nbu];
            if boxes_within(&a.min, &a.max, &bmin, &bmax, m) {
                self.leaf_leaf(other, other_to_self, na, nb, m, scratch, &mut f);
            }
        }
    }

    /// The leaf pairs (self leaf, other leaf) whose boxes are within `m` (moved boxes cached in
    /// `scratch` for the current epoch), in traversal order, appended to `out`.
    fn leaf_pairs(
        &self,
        other: &Bvh,
        mv: &Motion,
        m: f64,
        scratch: &mut PairScratch,
        out: &mut Vec<(u32, u32)>,
    ) {
        let epoch = scratch.epoch;
        let PairScratch { stack, boxes, box_stamp, .. } = scratch;
        stack.clear();
        stack.reserve(PAIR_STACK);
        stack.push((0, 0));
        while let Some((na, nb)) = stack.pop() {
            let a = &self.nodes[na as usize];
            let nbu = nb as usize;
            if box_stamp[nbu] != epoch {
                let b = &other.nodes[nbu];
                boxes[nbu] = moved_box(&mv.r, &mv.t, &b.min, &b.max);
                box_stamp[nbu] = epoch;
            }
            let (bmin, bmax) = boxes[nbu];
            if !boxes_within(&a.min, &a.max, &bmin, &bmax, m) {
                continue;
            }
            let b = &other.nodes[nbu];
            match (a.is_leaf(), b.is_leaf()) {
                (true, true) => out.push((na, nb)),
                (false, true) => {
                    stack.push((a.index + 1, nb));
                    stack.push((a.index, nb));
                }
                (true, false) => {
                    stack.push((na, b.index + 1));
                    stack.push((na, b.index));
                }
                (false, false) => {
                    // Descend the larger box (by its longest side); the other tree's node is
                    // compared by its own (unmoved) extent, which the motion preserves.
                    let ea = (a.max[0] - a.min[0]).max(a.max[1] - a.min[1]).max(a.max[2] - a.min[2]);
                    let eb = (b.max[0] - b.min[0]).max(b.max[1] - b.min[1]).max(b.max[2] - b.min[2]);
                    if ea >= eb {
                        stack.push((a.index + 1, nb));
                        stack.push((a.index, nb));
                    } else {
                        stack.push((na, b.index + 1));
                        stack.push((na, b.index));
                    }
                }
            }
        }
    }

    /// The triangle pairs of one leaf pair within `m`.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn leaf_leaf(
        &self,
        other: &Bvh,
        iso: &Isometry3,
        na: u32,
        nb: u32,
        m: f64,
        scratch: &mut PairScratch,
        f: &mut impl FnMut(&TrianglePair<'_>),
    ) {
        let epoch = scratch.epoch;
        let (a, b) = (&self.nodes[na as usize], &other.nodes[nb as usize]);
        let (bs, bc) = (b.index as usize, b.count as usize);
        for k in bs..bs + bc {
            if scratch.tri_stamp[k] != epoch {
                scratch.tris[k] = other.tris[k].map(|p| iso * p);
                scratch.tri_boxes[k] = tri_box(&scratch.tris[k]);
                scratch.tri_stamp[k] = epoch;
            }
        }
        let (lo_b, hi_b) = scratch.boxes[nb as usize];
        let (as_, ac) = (a.index as usize, a.count as usize);
        for i in as_..as_ + ac {
            let ta = &self.tris[i];
            let (alo, ahi) = tri_box(ta);
            if !boxes_within(&alo, &ahi, &lo_b, &hi_b, m) {
                continue;
            }
            for k in bs..bs + bc {
                let tb = &scratch.tris[k];
                let (blo, bhi) = &scratch.tri_boxes[k];
                if boxes_within(&alo, &ahi, blo, bhi, m) {
                    f(&TrianglePair {
                        self_triangle: self.ids[i],
                        other_triangle: other.ids[k],
                        self_slot: i as u32,
                        other_slot: k as u32,
                        self_corners: ta,
                        other_corners: tb,
                    });
                }
            }
        }
    }
}

/// A non-finite or negative margin is 0.
fn clean_margin(m: f64) -> f64 {
    if m.is_finite() && m > 0.0 {
        m
    } else {
        0.0
    }
}

/// A rigid motion as a row-major rotation and a translation.
struct Motion {
    r: [[f64; 3]; 3],
    t: [f64; 3],
}

impl Motion {
    fn of(iso: &Isometry3) -> Motion {
        let rm = iso.rotation.to_rotation_matrix();
        let rm = rm.matrix();
        let tv = iso.translation.vector;
        Motion { r: std::array::from_fn(|i| std::array::from_fn(|j| rm[(i, j)])), t: [tv.x, tv.y, tv.z] }
    }
}

/// Leaf pairs kept between calls of [`Bvh::for_each_pair_within_coherent`].
#[derive(Clone, Debug, Default)]
pub struct PairCache {
    pose: Option<Isometry3>,
    margin: f64,
    leaves: Vec<(u32, u32)>,
}

impl PairCache {
    /// Forgets the cached pairs (the next call traverses).
    pub fn clear(&mut self) {
        self.pose = None;
        self.leaves.clear();
    }
}

/// One mesh prepared for contact queries: the mesh, its BVH, the unit normal of each triangle and the
/// triangle that owns each vertex (derived data; build it once per mesh).
#[derive(Clone, Debug)]
pub struct ContactBody<'a> {
    mesh: &'a TriMesh,
    bvh: &'a Bvh,
    /// Unit outward normal of each triangle (zero for a degenerate one), mesh frame.
    normals: Vec<Vector3>,
    /// Per position of the BVH's order: the triangle's vertex ids, which of its corners it owns (bit
    /// k: corner k; a vertex is owned by its first incident triangle) and its unit normal. Kept in
    /// BVH order so that the pair traversal reads it sequentially.
    slots: Vec<Slot>,
}

#[derive(Clone, Copy, Debug)]
struct Slot {
    verts: [u32; 3],
    owned: u8,
    normal: Vector3,
}

impl<'a> ContactBody<'a> {
    /// Prepares `mesh` whose BVH is `bvh` (built from this same mesh).
    pub fn new(mesh: &'a TriMesh, bvh: &'a Bvh) -> Self {
        let normals: Vec<Vector3> = (0..mesh.n_triangles())
            .map(|t| {
                let n = mesh.face_normal_scaled(t);
                let l = n.norm();
                if l > 0.0 && l.is_finite() {
                    n / l
                } else {
                    Vector3::zeros()
                }
            })
            .collect();
        let mut owner = vec![u32::MAX; mesh.n_vertices()];
        for (t, tri) in mesh.triangles().iter().enumerate().rev() {
            for &v in tri {
                owner[v as usize] = t as u32;
            }
        }
        let tris = mesh.triangles();
        let slots = bvh
            .ids
            .iter()
            .map(|&id| {
                let verts = tris[id as usize];
                let mut owned = 0u8;
                for (k, v) in verts.iter().enumerate() {
                    if owner[*v as usize] == id {
                        owned |= 1 << k;
                    }
                }
                let normal: Vector3 = normals[id as usize];
                Slot { verts, owned, normal }
            })
            .collect();
        ContactBody { mesh, bvh, normals, slots }
    }

    /// The mesh.
    pub fn mesh(&self) -> &TriMesh {
        self.mesh
    }

    /// The BVH.
    pub fn bvh(&self) -> &Bvh {
        self.bvh
    }

    /// Unit normal of triangle `t` (mesh frame).
    pub fn normal(&self, t: u32) -> Vector3 {
        self.normals[t as usize]
    }
}

/// A vertex of one mesh within the margin of the other mesh's surface (frame of the first mesh `a`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct VertexContact {
    /// The vertex id in its own mesh.
    pub vertex: u32,
    /// The vertex's position (frame of `a`, mm).
    pub point: Point3,
    /// The closest point on the other mesh (frame of `a`, mm).
    pub closest: Point3,
    /// The triangle of the other mesh it lies on (smallest id among exact ties).
    pub triangle: u32,
    /// Distance to the other surface, negative when the vertex lies behind it (on the inner side of
    /// the closest triangle's outward normal): minus the penetration depth (mm).
    pub signed_distance_mm: f64,
    /// Unit outward normal of the closest triangle (frame of `a`): the direction in which the other
    /// surface pushes the vertex out.
    pub normal: Vector3,
}

/// The contacts of [`vertex_contacts`]: vertices of `a` near `b` and vertices of `b` near `a`, each
/// sorted by vertex id.
#[derive(Clone, Debug, Default)]
pub struct ContactSet {
    /// Vertices of `a` within the margin of `b`'s surface.
    pub a_vertices: Vec<VertexContact>,
    /// Vertices of `b` within the margin of `a`'s surface.
    pub b_vertices: Vec<VertexContact>,
}

/// Reusable buffers of [`vertex_contacts`].
#[derive(Clone, Debug, Default)]
pub struct ContactScratch {
    pairs: PairScratch,
    /// Best squared distance so far per vertex of a / b (valid where the stamp is current) and the
    /// index of its entry in the output.
    a_best: Vec<(u32, u32)>,
    b_best: Vec<(u32, u32)>,
    epoch: u32,
    cache: PairCache,
}

#[inline(always)]
fn point_box_d2(p: &Point3, lo: &[f64; 3], hi: &[f64; 3]) -> f64 {
    let q = [p.x, p.y, p.z];
    let mut s = 0.0;
    for k in 0..3 {
        let e = (lo[k] - q[k]).max(q[k] - hi[k]).max(0.0);
        s += e * e;
    }
    s
}

/// Tests `p` (vertex `v`, frame of `a`) against triangle `tri` (frame of `a`) of the other mesh and
/// keeps the closer answer in `out`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn consider(
    v: u32,
    p: &Point3,
    tri_id: u32,
    tri: &[Point3; 3],
    normal: Vector3,
    m2: f64,
    best: &mut [(u32, u32)],
    epoch: u32,
    out: &mut Vec<VertexContact>,
) {
    let (lo, hi) = tri_box(tri);
    if point_box_d2(p, &lo, &hi) > m2 {
        return;
    }
    let c = closest_point_triangle(p, &tri[0], &tri[1], &tri[2]);
    if c.distance_squared > m2 {
        return;
    }
    let d = c.distance_squared.sqrt();
    let side = (p - c.point).dot(&normal);
    let signed = if side < 0.0 { -d } else { d };
    let slot = &mut best[v as usize];
    if slot.0 == epoch {
        let e = &mut out[slot.1 as usize];
        let ed2 = e.signed_distance_mm * e.signed_distance_mm;
        if c.distance_squared < ed2 || (c.distance_squared == ed2 && tri_id < e.triangle) {
            *e = VertexContact {
                vertex: v,
                point: *p,
                closest: c.point,
                triangle: tri_id,
                signed_distance_mm: signed,
                normal,
            };
        }
    } else {
        *slot = (epoch, out.len() as u32);
        out.push(VertexContact {
            vertex: v,
            point: *p,
            closest: c.point,
            triangle: tri_id,
            signed_distance_mm: signed,
            normal,
        });
    }
}

/// All vertex contacts between `a` and `b` moved by `b_to_a`, within `margin_mm` (see the module
/// documentation); results in the frame of `a`, written into `out` (cleared first).
pub fn vertex_contacts(
    a: &ContactBody<'_>,
    b: &ContactBody<'_>,
    b_to_a: &Isometry3,
    margin_mm: f64,
    scratch: &mut ContactScratch,
    out: &mut ContactSet,
) {
    contacts_impl(a, b, b_to_a, margin_mm, None, scratch, out);
}

/// [`vertex_contacts`] for a sequence of nearby poses (a simulation): the candidate leaf pairs are
/// found within `margin_mm + slack_mm` and reused from `scratch` while the motion since stays
/// below `slack_mm` ([`Bvh::for_each_pair_within_coherent`]). Same results as [`vertex_contacts`].
/// Use one scratch per pair of bodies.
pub fn vertex_contacts_coherent(
    a: &ContactBody<'_>,
    b: &ContactBody<'_>,
    b_to_a: &Isometry3,
    margin_mm: f64,
    slack_mm: f64,
    scratch: &mut ContactScratch,
    out: &mut ContactSet,
) {
    contacts_impl(a, b, b_to_a, margin_mm, Some(slack_mm), scratch, out);
}

fn contacts_impl(
    a: &ContactBody<'_>,
    b: &ContactBody<'_>,
    b_to_a: &Isometry3,
    margin_mm: f64,
    slack: Option<f64>,
    scratch: &mut ContactScratch,
    out: &mut ContactSet,
) {
    out.a_vertices.clear();
    out.b_vertices.clear();
    let m = if margin_mm.is_finite() && margin_mm > 0.0 { margin_mm } else { 0.0 };
    let m2 = m * m;
    let ContactScratch { pairs, a_best, b_best, epoch, cache } = scratch;
    if a_best.len() < a.mesh.n_vertices() {
        a_best.resize(a.mesh.n_vertices(), (0, 0));
    }
    if b_best.len() < b.mesh.n_vertices() {
        b_best.resize(b.mesh.n_vertices(), (0, 0));
    }
    *epoch = epoch.wrapping_add(1);
    if *epoch == 0 {
        a_best.iter_mut().for_each(|s| s.0 = 0);
        b_best.iter_mut().for_each(|s| s.0 = 0);
        *epoch = 1;
    }
    let ep = *epoch;
    let rot = b_to_a.rotation.to_rotation_matrix();
    let ContactSet { a_vertices, b_vertices } = out;
    let visit = |pr: &TrianglePair<'_>| {
        let (ia, ib) = (pr.self_triangle, pr.other_triangle);
        let sa = &a.slots[pr.self_slot as usize];
        let sb = &b.slots[pr.other_slot as usize];
        if sa.owned != 0 {
            let nb = rot * sb.normal;
            for k in 0..3 {
                // Corner k of the BVH's copy is corner k of the mesh triangle (the BVH keeps the order).
                if sa.owned & (1 << k) != 0 {
                    consider(
                        sa.verts[k],
                        &pr.self_corners[k],
                        ib,
                        pr.other_corners,
                        nb,
                        m2,
                        a_best,
                        ep,
                        a_vertices,
                    );
                }
            }
        }
        if sb.owned != 0 {
            for k in 0..3 {
                if sb.owned & (1 << k) != 0 {
                    consider(
                        sb.verts[k],
                        &pr.other_corners[k],
                        ia,
                        pr.self_corners,
                        sa.normal,
                        m2,
                        b_best,
                        ep,
                        b_vertices,
                    );
                }
            }
        }
    };
    match slack {
        Some(sl) => a.bvh.for_each_pair_within_coherent(b.bvh, b_to_a, m, sl, cache, pairs, visit),
        None => a.bvh.for_each_pair_within(b.bvh, b_to_a, m, pairs, visit),
    }
    a_vertices.sort_unstable_by_key(|c| c.vertex);
    b_vertices.sort_unstable_by_key(|c| c.vertex);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitives::icosphere;
    use jawcad_core::{UnitQuaternion, Vector3};

    fn brute_pairs(a: &TriMesh, b: &TriMesh, iso: &Isometry3, m: f64) -> Vec<(u32, u32)> {
        let mut out = Vec::new();
        for i in 0..a.n_triangles() {
            let ta = a.triangle(i);
            let (alo, ahi) = tri_box(&ta);
            for j in 0..b.n_triangles() {
                let tb = b.triangle(j).map(|p| iso * p);
                let (blo, bhi) = tri_box(&tb);
                if boxes_within(&alo, &ahi, &blo, &bhi, m) {
                    out.push((i as u32, j as u32));
                }
            }
        }
        out.sort_unstable();
        out
    }

    #[test]
    fn pairs_match_brute_force() {
        let a = icosphere(Point3::origin(), 1.0, 2);
        let b = icosphere(Point3::origin(), 0.7, 2);
        let iso = Isometry3::from_parts(
            Vector3::new(1.2, 0.3, -0.2).into(),
            UnitQuaternion::from_euler_angles(0.3, -0.5, 1.1),
        );
        let (ba, bb) = (Bvh::build(&a), Bvh::build(&b));
        let mut s = PairScratch::default();
        for m in [0.0, 0.05, 0.3] {
            let mut got = Vec::new();
            ba.for_each_pair_within(&bb, &iso, m, &mut s, |p| got.push((p.self_triangle, p.other_triangle)));
            got.sort_unstable();
            let want = brute_pairs(&a, &b, &iso, m);
            assert!(!want.is_empty());
            assert_eq!(got, want, "margin {m}");
        }
    }

    #[test]
    fn coherent_pairs_equal_fresh_pairs() {
        let a = icosphere(Point3::origin(), 1.0, 3);
        let b = icosphere(Point3::origin(), 0.8, 3);
        let (ba, bb) = (Bvh::build(&a), Bvh::build(&b));
        let mut cache = PairCache::default();
        let (mut s1, mut s2) = (PairScratch::default(), PairScratch::default());
        // A path of small motions: the cache is reused for some steps and rebuilt for others.
        for k in 0..30 {
            let x = 1.75 - 0.01 * f64::from(k);
            let iso = Isometry3::from_parts(
                Vector3::new(x, 0.02 * f64::from(k), 0.0).into(),
                UnitQuaternion::from_euler_angles(0.01 * f64::from(k), 0.0, 0.3),
            );
            let mut fresh = Vec::new();
            ba.for_each_pair_within(&bb, &iso, 0.02, &mut s1, |p| {
                fresh.push((p.self_triangle, p.other_triangle))
            });
            let mut coh = Vec::new();
            ba.for_each_pair_within_coherent(&bb, &iso, 0.02, 0.05, &mut cache, &mut s2, |p| {
                coh.push((p.self_triangle, p.other_triangle))
            });
            fresh.sort_unstable();
            coh.sort_unstable();
            assert_eq!(fresh, coh, "step {k}");
        }
    }

    #[test]
    fn contacts_match_brute_force() {
        // Two unit spheres 1.9 apart: they overlap by 0.1 (analytic), so vertices near the contact
        // penetrate by up to about 0.1 and the brute-force closest distances must agree exactly.
        let a = icosphere(Point3::origin(), 1.0, 3);
        let b = icosphere(Point3::origin(), 1.0, 3);
        let iso = Isometry3::from_parts(
            Vector3::new(1.9, 0.0, 0.0).into(),
            UnitQuaternion::from_euler_angles(0.2, 0.1, -0.3),
        );
        let (ba, bb) = (Bvh::build(&a), Bvh::build(&b));
        let (ca, cb) = (ContactBody::new(&a, &ba), ContactBody::new(&b, &bb));
        let mut s = ContactScratch::default();
        let mut out = ContactSet::default();
        let m = 0.2;
        vertex_contacts(&ca, &cb, &iso, m, &mut s, &mut out);
        // Brute force: vertices of b (moved) against every triangle of a.
        let mut want = Vec::new();
        for (v, p) in b.positions().iter().enumerate() {
            let p = iso * p;
            let mut best = f64::INFINITY;
            for t in 0..a.n_triangles() {
                let [x, y, z] = a.triangle(t);
                best = best.min(closest_point_triangle(&p, &x, &y, &z).distance_squared);
            }
            if best <= m * m {
                want.push((v as u32, best.sqrt(), p.coords.norm() < 1.0));
            }
        }
        assert!(want.len() > 10);
        assert_eq!(out.b_vertices.len(), want.len());
        for (c, w) in out.b_vertices.iter().zip(&want) {
            assert_eq!(c.vertex, w.0);
            assert!((c.signed_distance_mm.abs() - w.1).abs() < 1e-12);
            // Inside the sphere (to within its tessellation) means a negative distance.
            if w.1 > 0.02 {
                assert_eq!(c.signed_distance_mm < 0.0, w.2);
            }
        }
        let deepest = out.b_vertices.iter().map(|c| -c.signed_distance_mm).fold(0.0, f64::max);
        assert!(deepest > 0.07 && deepest < 0.11, "{deepest}");
        // Symmetric situation: as many of a's vertices, to within the rotation's effect.
        assert!(!out.a_vertices.is_empty());
    }
}

#[cfg(test)]
mod intersecting_pairs_tests {
    use super::*;
    use crate::primitives::icosphere;

    #[test]
    fn intersecting_pairs_of_two_overlapping_spheres_equal_brute_force() {
        let a = icosphere(Point3::origin(), 5.0, 2);
        let b = icosphere(Point3::origin(), 5.0, 2);
        let (ba, bb) = (Bvh::build(&a), Bvh::build(&b));
        let pose = Isometry3::translation(6.0, 0.5, 0.3);
        let mut found = Vec::new();
        ba.for_each_intersecting_pair(&bb, &pose, &mut PairScratch::default(), |p| {
            found.push((p.self_triangle, p.other_triangle))
        });
        found.sort_unstable();
        let mut brute = Vec::new();
        for i in 0..a.n_triangles() {
            for j in 0..b.n_triangles() {
                let p = a.triangle(i);
                let q = b.triangle(j).map(|c| pose * c);
                if crate::selfintersect::triangles_intersect(&p, &[0, 1, 2], &q, &[3, 4, 5]) {
                    brute.push((i as u32, j as u32));
                }
            }
        }
        assert!(!brute.is_empty());
        assert_eq!(found, brute);
    }
}
