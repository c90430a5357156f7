//! Isosurfaces of voxel volumes and procedural fields: marching cubes (Lorensen & Cline 1987,
//! "Marching cubes: a high resolution 3D surface construction algorithm", SIGGRAPH 87) with a case
//! table that is topologically consistent by construction.
//!
//! The 256-case table is not typed in but generated (once, at first use) from one rule per cube
//! face: on each face the contour separates the inside corners from the outside ones, and where a face
//! is ambiguous (two diagonal corners inside, the other two outside) the inside corners are kept
//! *separate*. Because the rule depends only on the four corner signs of a face, the two cubes that
//! share a face always cut it with the same segments, in opposite directions; the segments of one cube
//! join into closed loops, and each loop is triangulated without a diagonal between two vertices that
//! lie on one cube face (such an edge could be made by the neighbouring cube too). The result, for any
//! field, is a closed, edge-manifold, consistently oriented surface (checked exhaustively for every
//! configuration of two adjacent cubes in `tests/iso_exhaustive.rs`).
//!
//! The field is padded virtually by one layer of *outside* samples, so the surface is closed even where
//! the object touches the edge of the volume; there the vertex lies half a voxel beyond the last voxel.
//!
//! Vertices are welded by grid edge: one vertex per edge that crosses the iso value, never duplicated.
//! Work is split into slabs of a fixed number of voxel layers (independent of the thread count) run in
//! parallel with rayon and concatenated in slab order, so the output is byte-identical whatever the
//! number of threads. Vertices are numbered layer by layer in raster order; triangles by cube.
//!
//! Speed: `i16` and `u8` volumes with [`Inside::Above`] take a fast path (see the section "Fast path"
//! below: row spans, integer compares, two passes writing straight into the output) that gives the
//! same mesh. The 512×512×400 int16 jaw CT at +450 HU (2.64 M triangles): 0.161 s median on 2 threads
//! of this shared machine, where VTK's FlyingEdges3D took 0.343 s in the same session
//! (`examples/bench_mc.rs`, figures and loads in `docs/ct.md`). Other sample types and procedural
//! fields use the generic path (every sample converted to `f64`, uniform rows skipped).
//!
//! Frame: output positions are patient LPS millimetres through the volume's geometry
//! (`origin + direction · diag(spacing) · (i, j, k)`). Orientation: triangles are counter-clockwise
//! seen from outside, so normals point out of the inside region (toward lower values when
//! `inside = Inside::Above`), also for a left-handed (reflecting) direction matrix.

use crate::Volume;
use jawcad_core::{tol, Matrix3, Point3, Vector3};
use jawcad_mesh::TriMesh;
use rayon::prelude::*;
use std::sync::OnceLock;

/// Which side of the iso value is the solid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum Inside {
    /// Samples strictly above the iso value are inside (bone in a CT above a HU threshold).
    Above,
    /// Samples strictly below the iso value are inside (a signed distance field, negative inside).
    Below,
}

/// Options of [`isosurface`] and [`isosurface_fn`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IsoOptions {
    /// The iso value, in the units of the samples (HU for a CT, mm for a distance field).
    pub iso: f64,
    /// Which side of `iso` is inside. NaN samples are always outside.
    pub inside: Inside,
}

/// Number of cube layers per parallel work unit. Fixed, so that the output does not depend on the
/// number of threads.
const SLAB_LAYERS: usize = 4;

/// The isosurface of a volume, in patient LPS mm. Closed and edge-manifold for any input (the volume is
/// padded virtually with outside samples); empty when no sample is inside.
///
/// `i16` (CT in HU) and `u8` (label masks) volumes with `Inside::Above` take a fast path (integer
/// compares, rows trimmed to their inside span, reused scratch) that gives exactly the same mesh.
pub fn isosurface<T: Copy + Into<f64> + Sync + 'static>(vol: &Volume<T>, opts: &IsoOptions) -> TriMesh {
    let any = vol as &dyn std::any::Any;
    if let Some(v) = any.downcast_ref::<Volume<i16>>() {
        if let Some(m) = fast::extract(v, opts) {
            return m;
        }
    } else if let Some(v) = any.downcast_ref::<Volume<u8>>() {
        if let Some(m) = fast::extract(v, opts) {
            return m;
        }
    }
    isosurface_generic(vol, opts)
}

/// The isosurface of a volume by the generic path (every sample converted to `f64`): the reference
/// the fast path of [`isosurface`] is tested against. Same output as [`isosurface`].
pub fn isosurface_generic<T: Copy + Into<f64> + Sync>(vol: &Volume<T>, opts: &IsoOptions) -> TriMesh {
    let dims = vol.dims();
    let data = vol.data();
    let (nx, ny) = (dims[0], dims[1]);
    let f = |i: usize, j: usize, k: usize| -> f64 { data[i + nx * (j + ny * k)].into() };
    extract(dims, vol.spacing(), vol.origin(), vol.direction(), &f, opts)
}

/// The isosurface of a procedural field sampled at `f(i, j, k)` for `i < dims[0]`, `j < dims[1]`,
/// `k < dims[2]`, on an axis-aligned grid: sample `(i, j, k)` lies at
/// `origin + (i·spacing[0], j·spacing[1], k·spacing[2])` (mm, in whatever frame `origin` is in; the
/// grid axes are that frame's axes). `f` must be a pure function (it is called from several threads
/// and the boundary layers of each slab are evaluated twice). Each sample is otherwise evaluated once.
/// Closed and edge-manifold for any field; empty when a dimension is zero or no sample is inside.
pub fn isosurface_fn<F>(
    dims: [usize; 3],
    spacing_mm: [f64; 3],
    origin: Point3,
    f: F,
    opts: &IsoOptions,
) -> TriMesh
where
    F: Fn(usize, usize, usize) -> f64 + Sync,
{
    extract(dims, spacing_mm, origin, &Matrix3::identity(), &f, opts)
}

// ---------------------------------------------------------------------------------------------------
// Case table.

/// The two corners of each cube edge. Corner `c` has offset `(c & 1, (c >> 1) & 1, (c >> 2) & 1)`.
/// Edge `4·a + m` runs along axis `a` from the corner whose other two bits are `m`.
const EDGE_CORNERS: [[u8; 2]; 12] = {
    let mut e = [[0u8; 2]; 12];
    let mut a = 0;
    while a < 3 {
        let mut m = 0;
        while m < 4 {
            // Insert bit `a` = 0 into the two-bit number m.
            let lo = m & ((1 << a) - 1);
            let hi = (m >> a) << (a + 1);
            let c0 = (lo | hi) as u8;
            e[4 * a + m] = [c0, c0 | (1 << a)];
            m += 1;
        }
        a += 1;
    }
    e
};

/// Triangles per case as cube-edge triples, flattened: case `c` owns `tris[offsets[c]..offsets[c+1]]`.
struct CaseTable {
    offsets: [u16; 257],
    tris: Vec<[u8; 3]>,
}

/// LPS position of the iso crossing between padded corner `p` (value `va`) and its neighbour along
/// `axis` (value `vb`); `axes` are the volume's direction columns times the spacing, `origin` the
/// LPS position of voxel (0, 0, 0) (padded index 1). Shared by the generic and the fast paths, so
/// both place every vertex identically.
#[allow(clippy::too_many_arguments)]
fn crossing_point(
    origin: &Point3,
    axes: &[Vector3; 3],
    iso: f64,
    p: [usize; 3],
    axis: usize,
    va: f64,
    vb: f64,
) -> Point3 {
    let mut t = (iso - va) / (vb - va);
    if !t.is_finite() {
        // A padding (or NaN) sample: half-way, half a voxel beyond the last real sample.
        t = 0.5;
    }
    let t = t.clamp(tol::ISO_EDGE_T_MIN, 1.0 - tol::ISO_EDGE_T_MIN);
    let mut ijk = [p[0] as f64 - 1.0, p[1] as f64 - 1.0, p[2] as f64 - 1.0];
    ijk[axis] += t;
    origin + axes[0] * ijk[0] + axes[1] * ijk[1] + axes[2] * ijk[2]
}

fn case_table() -> &'static CaseTable {
    static TABLE: OnceLock<CaseTable> = OnceLock::new();
    TABLE.get_or_init(build_case_table)
}

fn edge_index(c0: u8, c1: u8) -> u8 {
    let (lo, hi) = if c0 < c1 { (c0, c1) } else { (c1, c0) };
    let axis = (hi ^ lo).trailing_zeros() as u8;
    // Remove bit `axis` from lo to get m.
    let below = lo & ((1 << axis) - 1);
    let above = (lo >> (axis + 1)) << axis;
    4 * axis + (below | above)
}

/// Whether cube edges `e` and `f` lie on one face of the cube.
fn share_face(e: u8, f: u8) -> bool {
    let [a0, a1] = EDGE_CORNERS[e as usize];
    let [b0, b1] = EDGE_CORNERS[f as usize];
    (0..3).any(|axis| {
        let bit = |c: u8| (c >> axis) & 1;
        let s = bit(a0);
        bit(a1) == s && bit(b0) == s && bit(b1) == s
    })
}

fn build_case_table() -> CaseTable {
    // The six faces, corners in counter-clockwise order seen from outside the cube.
    let mut faces: Vec<[u8; 4]> = Vec::with_capacity(6);
    for a in 0..3u8 {
        let (u, v) = ((a + 1) % 3, (a + 2) % 3);
        for s in 0..2u8 {
            let c = |bu: u8, bv: u8| (s << a) | (bu << u) | (bv << v);
            // (0,0) (1,0) (1,1) (0,1) in (u, v) is counter-clockwise seen from +a, since e_u × e_v = e_a.
            let mut cyc = [c(0, 0), c(1, 0), c(1, 1), c(0, 1)];
            if s == 0 {
                cyc.reverse();
            }
            faces.push(cyc);
        }
    }
    let mut offsets = [0u16; 257];
    let mut tris: Vec<[u8; 3]> = Vec::new();
    for case in 0..256usize {
        let inside = |c: u8| (case >> c) & 1 == 1;
        // next[e] = the crossing edge that follows edge e along its contour.
        let mut next = [u8::MAX; 12];
        for cyc in &faces {
            let kind = |k: usize| {
                let (p, q) = (inside(cyc[k]), inside(cyc[(k + 1) % 4]));
                match (p, q) {
                    (true, false) => 1i8,  // exit
                    (false, true) => -1i8, // entry
                    _ => 0,
                }
            };
            for k in 0..4 {
                if kind(k) != 1 {
                    continue;
                }
                // Pair the exit with the nearest entry before it (counter-clockwise order): this keeps
                // the inside corners of an ambiguous face apart.
                let mut back = 1;
                while kind((k + 4 - back) % 4) != -1 {
                    back += 1;
                }
                let ke = (k + 4 - back) % 4;
                let from = edge_index(cyc[k], cyc[(k + 1) % 4]);
                let to = edge_index(cyc[ke], cyc[(ke + 1) % 4]);
                next[from as usize] = to;
            }
        }
        let mut seen = [false; 12];
        for start in 0..12u8 {
            if next[start as usize] == u8::MAX || seen[start as usize] {
                continue;
            }
            let mut poly = Vec::with_capacity(12);
            let mut e = start;
            while !seen[e as usize] {
                seen[e as usize] = true;
                poly.push(e);
                e = next[e as usize];
            }
            triangulate_loop(&poly, &mut tris);
        }
        offsets[case + 1] = tris.len() as u16;
    }
    CaseTable { offsets, tris }
}

/// Triangulates one contour loop (cube edges in contour order) into `out`, reversing the loop order so
/// that the triangles face out of the inside region. Diagonals between two vertices on one cube face are
/// avoided (a fan from the first start that allows it; otherwise any triangulation that does).
fn triangulate_loop(poly: &[u8], out: &mut Vec<[u8; 3]>) {
    let m = poly.len();
    let emit = |out: &mut Vec<[u8; 3]>, a: u8, b: u8, c: u8| out.push([a, c, b]);
    for s in 0..m {
        let ok = (2..m.saturating_sub(1)).all(|j| !share_face(poly[s], poly[(s + j) % m]));
        if ok {
            for j in 1..m - 1 {
                emit(out, poly[s], poly[(s + j) % m], poly[(s + j + 1) % m]);
            }
            return;
        }
    }
    let mut tri = Vec::new();
    if triangulate_constrained(poly, &mut tri) {
        for t in tri {
            emit(out, t[0], t[1], t[2]);
        }
        return;
    }
    // Not reached for the cube's loops (checked by the exhaustive test); a plain fan keeps the surface
    // closed even so.
    for j in 1..m - 1 {
        emit(out, poly[0], poly[j], poly[j + 1]);
    }
}

/// Any triangulation of the polygon whose diagonals join no two vertices on one cube face.
fn triangulate_constrained(poly: &[u8], out: &mut Vec<[u8; 3]>) -> bool {
    let m = poly.len();
    if m == 3 {
        out.push([poly[0], poly[1], poly[2]]);
        return true;
    }
    // The triangle on side (0, 1) has apex k; sides (1, k) and (k, 0) become diagonals unless adjacent.
    for k in 2..m {
        if (k != 2 && share_face(poly[1], poly[k])) || (k != m - 1 && share_face(poly[k], poly[0])) {
            continue;
        }
        let mark = out.len();
        out.push([poly[0], poly[1], poly[k]]);
        let right: Vec<u8> = poly[1..=k].to_vec();
        let mut left: Vec<u8> = poly[k..].to_vec();
        left.push(poly[0]);
        let ok_r = right.len() < 3 || triangulate_constrained(&right, out);
        let ok_l = ok_r && (left.len() < 3 || triangulate_constrained(&left, out));
        if ok_r && ok_l {
            return true;
        }
        out.truncate(mark);
    }
    false
}

// ---------------------------------------------------------------------------------------------------
// Extraction.

/// One slab's output: its own vertices, then (after `own`) vertices of the in-plane edges of the next
/// slab's first corner layer, which that slab owns.
struct SlabOut {
    positions: Vec<Point3>,
    own: usize,
    first_layer_inplane: usize,
    triangles: Vec<[u32; 3]>,
}

struct Grid<'a, F: Fn(usize, usize, usize) -> f64 + Sync> {
    dims: [usize; 3],
    /// Padded sizes `dims + 2`.
    p: [usize; 3],
    origin: Point3,
    /// `direction · diag(spacing)` columns.
    axes: [Vector3; 3],
    f: &'a F,
    iso: f64,
    above: bool,
    /// The direction matrix is a reflection (a left-handed LPS frame): the winding chosen in index
    /// space must be reversed to face outward in LPS.
    flip: bool,
}

/// Per-corner-layer scratch: samples and vertex ids of the x, y and z edges from each corner.
struct Layer {
    val: Vec<f64>,
    inside: Vec<bool>,
    /// Per row of corners: 0 all outside, 1 all inside, 2 mixed (lets uniform rows be skipped).
    row: Vec<u8>,
    ex: Vec<u32>,
    ey: Vec<u32>,
    ez: Vec<u32>,
}

const NONE: u32 = u32::MAX;

impl Layer {
    fn new(n: usize) -> Self {
        Layer {
            val: vec![f64::NAN; n],
            inside: vec![false; n],
            row: Vec::new(),
            ex: vec![NONE; n],
            ey: vec![NONE; n],
            ez: vec![NONE; n],
        }
    }
}

impl<F: Fn(usize, usize, usize) -> f64 + Sync> Grid<'_, F> {
    fn is_inside(&self, v: f64) -> bool {
        if self.above {
            v > self.iso
        } else {
            v < self.iso
        }
    }

    /// Samples padded corner layer `pk` into `l` (NaN and outside in the padding).
    fn sample(&self, pk: usize, l: &mut Layer) {
        let [px, py, _] = self.p;
        let real_k = pk >= 1 && pk <= self.dims[2];
        for pj in 0..py {
            let real_j = real_k && pj >= 1 && pj <= self.dims[1];
            for pi in 0..px {
                let idx = pi + px * pj;
                let v = if real_j && pi >= 1 && pi <= self.dims[0] {
                    (self.f)(pi - 1, pj - 1, pk - 1)
                } else {
                    f64::NAN
                };
                l.val[idx] = v;
                l.inside[idx] = self.is_inside(v);
            }
        }
        l.row.clear();
        l.row.extend(l.inside.chunks_exact(px).map(|r| {
            let first = r[0];
            if r.iter().all(|&x| x == first) {
                first as u8
            } else {
                2
            }
        }));
    }

    /// Position of the crossing between padded corner `(pi, pj, pk)` with value `va` and its neighbour
    /// along `axis` with value `vb`.
    fn crossing(&self, pi: usize, pj: usize, pk: usize, axis: usize, va: f64, vb: f64) -> Point3 {
        crossing_point(&self.origin, &self.axes, self.iso, [pi, pj, pk], axis, va, vb)
    }

    /// Vertices on the x and y edges of corner layer `pk` (in raster order, x edges before y edges of
    /// each corner).
    fn inplane_vertices(&self, pk: usize, l: &mut Layer, pos: &mut Vec<Point3>) {
        let [px, py, _] = self.p;
        // No reset of the ids: the case table only ever looks up edges that cross, and every crossing
        // edge of this layer is written below, so stale ids of non-crossing edges are never read.
        for pj in 0..py {
            let x_edges = l.row[pj] == 2;
            let y_edges = pj + 1 < py && (l.row[pj] == 2 || l.row[pj] != l.row[pj + 1]);
            if !(x_edges || y_edges) {
                continue;
            }
            for pi in 0..px {
                let a = pi + px * pj;
                if x_edges && pi + 1 < px && l.inside[a] != l.inside[a + 1] {
                    l.ex[a] = pos.len() as u32;
                    pos.push(self.crossing(pi, pj, pk, 0, l.val[a], l.val[a + 1]));
                }
                if y_edges && l.inside[a] != l.inside[a + px] {
                    l.ey[a] = pos.len() as u32;
                    pos.push(self.crossing(pi, pj, pk, 1, l.val[a], l.val[a + px]));
                }
            }
        }
    }

    /// Vertices on the z edges from corner layer `pk` (in `lo`) to `pk + 1` (in `hi`).
    fn z_vertices(&self, pk: usize, lo: &mut Layer, hi: &Layer, pos: &mut Vec<Point3>) {
        let [px, py, _] = self.p;
        for pj in 0..py {
            if lo.row[pj] == hi.row[pj] && lo.row[pj] < 2 {
                continue;
            }
            for pi in 0..px {
                let a = pi + px * pj;
                if lo.inside[a] != hi.inside[a] {
                    lo.ez[a] = pos.len() as u32;
                    pos.push(self.crossing(pi, pj, pk, 2, lo.val[a], hi.val[a]));
                }
            }
        }
    }

    /// Triangles of the cubes between corner layers `lo` and `hi`.
    fn cubes(&self, lo: &Layer, hi: &Layer, table: &CaseTable, out: &mut Vec<[u32; 3]>) {
        let [px, py, _] = self.p;
        // The four corners of the cube column at x = pi, as case bits 0, 2, 4, 6 (the x = 0 corners);
        // shifted by one they are the x = 1 corners (bits 1, 3, 5, 7) of the cube before.
        let column = |a: usize| -> usize {
            (lo.inside[a] as usize)
                | (lo.inside[a + px] as usize) << 2
                | (hi.inside[a] as usize) << 4
                | (hi.inside[a + px] as usize) << 6
        };
        for pj in 0..py - 1 {
            let r = lo.row[pj];
            if r < 2 && lo.row[pj + 1] == r && hi.row[pj] == r && hi.row[pj + 1] == r {
                continue;
            }
            let mut left = column(px * pj);
            for pi in 0..px - 1 {
                let a = pi + px * pj;
                let right = column(a + 1);
                let case = left | right << 1;
                left = right;
                if case == 0 || case == 255 {
                    continue;
                }
                let id = |e: u8| -> u32 {
                    let e = e as usize;
                    let (axis, m) = (e / 4, e % 4);
                    match axis {
                        // m bits: (y, z)
                        0 => {
                            let l = if m & 2 != 0 { hi } else { lo };
                            l.ex[a + px * (m & 1)]
                        }
                        // m bits: (x, z)
                        1 => {
                            let l = if m & 2 != 0 { hi } else { lo };
                            l.ey[a + (m & 1)]
                        }
                        // m bits: (x, y)
                        _ => lo.ez[a + (m & 1) + px * ((m >> 1) & 1)],
                    }
                };
                let (s, e) = (table.offsets[case] as usize, table.offsets[case + 1] as usize);
                for t in &table.tris[s..e] {
                    let (a, b, c) = (id(t[0]), id(t[1]), id(t[2]));
                    out.push(if self.flip { [a, c, b] } else { [a, b, c] });
                }
            }
        }
    }

    /// Cube layers `c0..c1` (padded): corner layers `c0..c1` owned, in-plane edges of `c1` borrowed.
    fn slab(&self, c0: usize, c1: usize, table: &CaseTable) -> SlabOut {
        let n = self.p[0] * self.p[1];
        let (mut lo, mut hi) = (Layer::new(n), Layer::new(n));
        let mut positions = Vec::new();
        let mut triangles = Vec::new();
        self.sample(c0, &mut lo);
        self.inplane_vertices(c0, &mut lo, &mut positions);
        let first_layer_inplane = positions.len();
        let mut own = 0;
        for pk in c0..c1 {
            self.sample(pk + 1, &mut hi);
            self.z_vertices(pk, &mut lo, &hi, &mut positions);
            if pk + 1 == c1 {
                own = positions.len();
            }
            self.inplane_vertices(pk + 1, &mut hi, &mut positions);
            self.cubes(&lo, &hi, table, &mut triangles);
            std::mem::swap(&mut lo, &mut hi);
        }
        SlabOut { positions, own, first_layer_inplane, triangles }
    }
}

fn extract<F>(
    dims: [usize; 3],
    spacing: [f64; 3],
    origin: Point3,
    dir: &Matrix3,
    f: &F,
    opts: &IsoOptions,
) -> TriMesh
where
    F: Fn(usize, usize, usize) -> f64 + Sync,
{
    if dims.contains(&0) {
        return TriMesh::default();
    }
    let axes = [
        dir.column(0).into_owned() * spacing[0],
        dir.column(1).into_owned() * spacing[1],
        dir.column(2).into_owned() * spacing[2],
    ];
    let grid = Grid {
        dims,
        p: [dims[0] + 2, dims[1] + 2, dims[2] + 2],
        origin,
        axes,
        f,
        iso: opts.iso,
        above: matches!(opts.inside, Inside::Above),
        flip: dir.determinant() < 0.0,
    };
    let table = case_table();
    let n_cube_layers = dims[2] + 1;
    let slabs: Vec<(usize, usize)> = (0..n_cube_layers)
        .step_by(SLAB_LAYERS)
        .map(|c0| (c0, (c0 + SLAB_LAYERS).min(n_cube_layers)))
        .collect();
    let outs: Vec<SlabOut> = slabs.par_iter().map(|&(c0, c1)| grid.slab(c0, c1, table)).collect();
    let mut offsets = Vec::with_capacity(outs.len() + 1);
    let mut total = 0usize;
    for o in &outs {
        offsets.push(total);
        total += o.own;
    }
    offsets.push(total);
    let n_tris: usize = outs.iter().map(|o| o.triangles.len()).sum();
    let mut positions = Vec::with_capacity(total);
    for o in &outs {
        positions.extend_from_slice(&o.positions[..o.own]);
    }
    let remapped: Vec<Vec<[u32; 3]>> = outs
        .par_iter()
        .enumerate()
        .map(|(s, o)| {
            let base = offsets[s] as u32;
            let next_base = offsets[s + 1] as u32;
            // The next slab's first in-plane vertices are ours after `own`; the top slab borrows from
            // the padding layer, which has none.
            let next_count = outs.get(s + 1).map_or(0, |n| n.first_layer_inplane) as u32;
            let own = o.own as u32;
            let max_index = (total as u32).saturating_sub(1);
            o.triangles
                .iter()
                .map(|t| {
                    t.map(|l| {
                        if l < own {
                            base + l
                        } else {
                            debug_assert!(l - own < next_count, "field function is not pure");
                            (next_base + (l - own).min(next_count.saturating_sub(1))).min(max_index)
                        }
                    })
                })
                .collect()
        })
        .collect();
    let mut triangles = Vec::with_capacity(n_tris);
    for r in remapped {
        triangles.extend_from_slice(&r);
    }
    TriMesh::from_parts_trusted(positions, triangles)
}

// ---------------------------------------------------------------------------------------------------
// Fast path for integer volumes (CT in HU, label masks).
//
// The same surface as the generic path, vertex for vertex and triangle for triangle, found with less
// work, in the spirit of flying edges (Schroeder, Maynard & Geveci 2015, "Flying edges: a
// high-performance scalable isocontouring algorithm", LDAV): each row of samples is first trimmed to
// the span of its inside samples (found with a vectorised max over chunks of the row, comparing the
// integer samples against an integer threshold equivalent to the `f64` iso value), and every later
// pass (edge crossings along x, y and z, cube cases) visits only the union of the spans of the rows
// it touches. In a CT most rows hold no bone at +450 HU, so most of the volume is read once, in the
// span search, and never again. Inside flags live in per-layer byte arrays that are cleared only where
// they were written, and per-thread scratch is reused across slabs, so no work is proportional to the
// volume except the one span search.

mod fast {
    use super::{case_table, CaseTable, Inside, IsoOptions};
    use crate::Volume;
    use jawcad_core::{Point3, Vector3};
    use jawcad_mesh::TriMesh;
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;

    /// Integer sample types: the iso value becomes an integer threshold `t` with
    /// `v > t ⇔ (v as f64) > iso`, which holds for `t = ⌊iso⌋`.
    pub(super) trait Sample: Copy + Ord + Into<f64> + Send + Sync + 'static {
        /// Smallest value.
        const MIN: Self;
        /// Largest value, as `f64`.
        const MAX_F64: f64;
        /// `x` (an integer in range) as a sample.
        fn from_f64(x: f64) -> Self;
    }
    impl Sample for i16 {
        const MIN: i16 = i16::MIN;
        const MAX_F64: f64 = i16::MAX as f64;
        fn from_f64(x: f64) -> i16 {
            x as i16
        }
    }
    impl Sample for u8 {
        const MIN: u8 = 0;
        const MAX_F64: f64 = u8::MAX as f64;
        fn from_f64(x: f64) -> u8 {
            x as u8
        }
    }

    /// Work units per thread. The output does not depend on how the layers are split (vertices are
    /// numbered in global raster order and triangles by cube, whatever the split), so the split may
    /// follow the thread count; a few units per thread let the workers balance slabs with more bone.
    const SLABS_PER_THREAD: usize = 4;

    /// An empty span of padded x indices.
    const EMPTY: (u32, u32) = (u32::MAX, 0);

    /// Eight flag bytes from `i` as one word.
    #[inline]
    fn word(b: &[u8], i: usize) -> u64 {
        let mut w = [0u8; 8];
        w.copy_from_slice(&b[i..i + 8]);
        u64::from_le_bytes(w)
    }

    #[inline]
    fn union(a: (u32, u32), b: (u32, u32)) -> (u32, u32) {
        (a.0.min(b.0), a.1.max(b.1))
    }

    /// First and last index of a sample above `t` in `row`. Most rows of a CT hold nothing above
    /// the threshold: one vectorised max over the whole row settles those.
    #[inline]
    fn inside_span<S: Sample>(row: &[S], t: S) -> Option<(usize, usize)> {
        const C: usize = 32;
        let max = |c: &[S]| c.iter().copied().fold(S::MIN, Ord::max);
        if max(row) <= t {
            return None;
        }
        let n_chunks = row.len().div_ceil(C);
        let chunk = |ci: usize| &row[ci * C..((ci + 1) * C).min(row.len())];
        let first_chunk = (0..n_chunks).find(|&ci| max(chunk(ci)) > t)?;
        let first = first_chunk * C + chunk(first_chunk).iter().position(|&v| v > t)?;
        let last_chunk = (first_chunk..n_chunks).rev().find(|&ci| max(chunk(ci)) > t)?;
        let last = last_chunk * C + chunk(last_chunk).iter().rposition(|&v| v > t)?;
        Some((first, last))
    }

    /// One corner layer: inside flags (0 or 1, zero outside the spans), the span of each padded row,
    /// and the vertex ids of the x, y and z edges from each corner (stale outside crossings: the case
    /// table only looks up crossing edges, and every crossing edge is written before it is read).
    struct Layer {
        flags: Vec<u8>,
        span: Vec<(u32, u32)>,
        ex: Vec<u32>,
        ey: Vec<u32>,
        ez: Vec<u32>,
    }

    impl Layer {
        fn new(n: usize, py: usize, ids: bool) -> Self {
            let m = if ids { n } else { 0 };
            Layer { flags: vec![0; n], span: vec![EMPTY; py], ex: vec![0; m], ey: vec![0; m], ez: vec![0; m] }
        }
    }

    /// Per-worker scratch, reused across the slabs a worker takes.
    struct Scratch {
        lo: Layer,
        hi: Layer,
        col: Vec<u8>,
    }

    /// Where a slab's output goes. In the counting pass the slices are empty and only the counters
    /// move; in the emitting pass vertex `id` (global) is written to `pos[id − first_id]` when the
    /// slab owns it (`id < end_id`), and triangles to `tris` in order.
    struct Sink<'a> {
        next_id: u32,
        first_id: u32,
        end_id: u32,
        pos: &'a mut [[f64; 3]],
        tris: &'a mut [[u32; 3]],
        n_tris: usize,
    }

    struct Grid<'a, S> {
        data: &'a [S],
        dims: [usize; 3],
        px: usize,
        py: usize,
        t: S,
        iso: f64,
        origin: Point3,
        axes: [Vector3; 3],
        flip: bool,
    }

    impl<S: Sample> Grid<'_, S> {
        /// Sample at padded corner `(pi, pj, pk)` as `f64`; NaN in the padding.
        #[inline]
        fn value(&self, pi: usize, pj: usize, pk: usize) -> f64 {
            let [nx, ny, nz] = self.dims;
            if pi >= 1 && pi <= nx && pj >= 1 && pj <= ny && pk >= 1 && pk <= nz {
                self.data[(pi - 1) + nx * ((pj - 1) + ny * (pk - 1))].into()
            } else {
                f64::NAN
            }
        }

        /// The crossing on the edge from padded corner `(pi, pj, pk)` along `axis`: the same
        /// arithmetic as the generic path, so positions agree to the bit.
        #[inline]
        fn crossing(&self, pi: usize, pj: usize, pk: usize, axis: usize) -> Point3 {
            let va = self.value(pi, pj, pk);
            let vb = match axis {
                0 => self.value(pi + 1, pj, pk),
                1 => self.value(pi, pj + 1, pk),
                _ => self.value(pi, pj, pk + 1),
            };
            super::crossing_point(&self.origin, &self.axes, self.iso, [pi, pj, pk], axis, va, vb)
        }

        /// Classifies padded corner layer `pk` into `l`, clearing what the layer held before. The row
        /// spans are searched (`spans` is `None`) or taken from the counting pass.
        fn sample(&self, pk: usize, l: &mut Layer, spans: Option<&[(u32, u32)]>) {
            let px = self.px;
            for (pj, s) in l.span.iter_mut().enumerate() {
                if s.0 <= s.1 {
                    l.flags[pj * px + s.0 as usize..=pj * px + s.1 as usize].fill(0);
                }
                *s = EMPTY;
            }
            let [nx, ny, nz] = self.dims;
            if pk == 0 || pk > nz {
                return;
            }
            let k = pk - 1;
            let t = self.t;
            for j in 0..ny {
                let row = &self.data[nx * (j + ny * k)..][..nx];
                let span = match spans {
                    None => inside_span(row, t),
                    Some(sp) => {
                        let s = sp[j + ny * k];
                        (s.0 <= s.1).then(|| (s.0 as usize - 1, s.1 as usize - 1))
                    }
                };
                if let Some((a, b)) = span {
                    let base = (j + 1) * px + 1;
                    for (f, &v) in l.flags[base + a..=base + b].iter_mut().zip(&row[a..=b]) {
                        *f = (v > t) as u8;
                    }
                    l.span[j + 1] = (a as u32 + 1, b as u32 + 1);
                }
            }
        }

        /// Counts (or emits) a vertex on the edge of padded corner `lin` along `axis`; its id.
        #[inline(always)]
        fn vertex<const EMIT: bool>(
            &self,
            sink: &mut Sink,
            (pi, pj, pk): (usize, usize, usize),
            axis: usize,
        ) -> u32 {
            let id = sink.next_id;
            sink.next_id += 1;
            if EMIT && id < sink.end_id {
                sink.pos[(id - sink.first_id) as usize] = self.crossing(pi, pj, pk, axis).coords.into();
            }
            id
        }

        /// Vertices on the x and y edges of corner layer `pk`, in raster order (x before y per corner).
        fn inplane_vertices<const EMIT: bool>(&self, pk: usize, l: &mut Layer, sink: &mut Sink) {
            let (px, py) = (self.px, self.py);
            for pj in 0..py {
                let s = l.span[pj];
                let xs = if s.0 <= s.1 { (s.0 - 1, s.1) } else { EMPTY };
                let has_y = pj + 1 < py;
                let ys = if has_y { union(s, l.span[pj + 1]) } else { EMPTY };
                let u = union(xs, ys);
                if u.0 > u.1 {
                    continue;
                }
                let (mut pi, end) = (u.0 as usize, u.1 as usize + 1);
                while pi < end {
                    let a = pi + px * pj;
                    // Eight corners at once: no x or y crossing among them.
                    if pi + 8 <= end {
                        let w = word(&l.flags, a);
                        let dx = w ^ word(&l.flags, a + 1);
                        let dy = if has_y { w ^ word(&l.flags, a + px) } else { 0 };
                        if dx | dy == 0 {
                            pi += 8;
                            continue;
                        }
                        if !EMIT {
                            sink.next_id += dx.count_ones() + dy.count_ones();
                            pi += 8;
                            continue;
                        }
                    }
                    let f = l.flags[a];
                    if f != l.flags[a + 1] {
                        let id = self.vertex::<EMIT>(sink, (pi, pj, pk), 0);
                        if EMIT {
                            l.ex[a] = id;
                        }
                    }
                    if has_y && f != l.flags[a + px] {
                        let id = self.vertex::<EMIT>(sink, (pi, pj, pk), 1);
                        if EMIT {
                            l.ey[a] = id;
                        }
                    }
                    pi += 1;
                }
            }
        }

        /// Vertices on the z edges from corner layer `pk` (in `lo`) to `pk + 1` (in `hi`).
        fn z_vertices<const EMIT: bool>(&self, pk: usize, lo: &mut Layer, hi: &Layer, sink: &mut Sink) {
            let px = self.px;
            for pj in 0..self.py {
                let u = union(lo.span[pj], hi.span[pj]);
                if u.0 > u.1 {
                    continue;
                }
                let (mut pi, end) = (u.0 as usize, u.1 as usize + 1);
                while pi < end {
                    let a = pi + px * pj;
                    if pi + 8 <= end {
                        let d = word(&lo.flags, a) ^ word(&hi.flags, a);
                        if d == 0 {
                            pi += 8;
                            continue;
                        }
                        if !EMIT {
                            sink.next_id += d.count_ones();
                            pi += 8;
                            continue;
                        }
                    }
                    if lo.flags[a] != hi.flags[a] {
                        let id = self.vertex::<EMIT>(sink, (pi, pj, pk), 2);
                        if EMIT {
                            lo.ez[a] = id;
                        }
                    }
                    pi += 1;
                }
            }
        }

        /// Triangles of the cubes between corner layers `lo` and `hi`; `col` is scratch.
        fn cubes<const EMIT: bool>(
            &self,
            lo: &Layer,
            hi: &Layer,
            table: &CaseTable,
            col: &mut Vec<u8>,
            sink: &mut Sink,
        ) {
            let px = self.px;
            for pj in 0..self.py - 1 {
                let u = union(union(lo.span[pj], lo.span[pj + 1]), union(hi.span[pj], hi.span[pj + 1]));
                if u.0 > u.1 {
                    continue;
                }
                // Cube pi has corners pi and pi + 1: cubes c0..=c1 touch every inside corner.
                let (c0, c1) = (u.0 as usize - 1, u.1 as usize);
                let r = c0 + px * pj..c1 + 2 + px * pj;
                let r1 = r.start + px..r.end + px;
                // The four corners of each column as case bits 0, 2, 4, 6 (its x = 0 corners); shifted
                // by one they are bits 1, 3, 5, 7 (the x = 1 corners of the cube before).
                col.clear();
                col.extend(
                    lo.flags[r.clone()]
                        .iter()
                        .zip(&lo.flags[r1.clone()])
                        .zip(hi.flags[r].iter().zip(&hi.flags[r1]))
                        .map(|((&a, &b), (&c, &d))| a | b << 2 | c << 4 | d << 6),
                );
                let n_cubes = col.len() - 1;
                let mut q = 0;
                while q < n_cubes {
                    // Eight cubes at once, all outside or all inside: nine equal uniform columns.
                    if q + 9 <= col.len() {
                        let w = word(col, q);
                        if w == word(col, q + 1) && (w == 0 || w == 0x5555_5555_5555_5555) {
                            q += 8;
                            continue;
                        }
                    }
                    let case = (col[q] | col[q + 1] << 1) as usize;
                    let a = c0 + q + px * pj;
                    q += 1;
                    if case == 0 || case == 255 {
                        continue;
                    }
                    let (s, e) = (table.offsets[case] as usize, table.offsets[case + 1] as usize);
                    if !EMIT {
                        sink.n_tris += e - s;
                        continue;
                    }
                    let id = |e: u8| -> u32 {
                        let e = e as usize;
                        let (axis, m) = (e / 4, e % 4);
                        match axis {
                            0 => (if m & 2 != 0 { hi } else { lo }).ex[a + px * (m & 1)],
                            1 => (if m & 2 != 0 { hi } else { lo }).ey[a + (m & 1)],
                            _ => lo.ez[a + (m & 1) + px * ((m >> 1) & 1)],
                        }
                    };
                    for t in &table.tris[s..e] {
                        let (a, b, c) = (id(t[0]), id(t[1]), id(t[2]));
                        sink.tris[sink.n_tris] = if self.flip { [a, c, b] } else { [a, b, c] };
                        sink.n_tris += 1;
                    }
                }
            }
        }

        /// Cube layers `c0..c1` (padded), in the order of the generic path: corner layers `c0..c1`
        /// owned, the in-plane edges of `c1` borrowed from the next slab. The counting pass records
        /// the row spans of its own layers in `spans_out` (rows of real layers `c0 − 1..c1 − 1`).
        fn slab<const EMIT: bool>(
            &self,
            sc: &mut Scratch,
            (c0, c1): (usize, usize),
            table: &CaseTable,
            spans_in: Option<&[(u32, u32)]>,
            mut spans_out: Option<&mut Vec<(u32, u32)>>,
            sink: &mut Sink,
        ) {
            let Scratch { lo, hi, col } = sc;
            let ny = self.dims[1];
            let mut keep_spans = |pk: usize, l: &Layer| {
                if let Some(out) = spans_out.as_deref_mut() {
                    if pk >= 1 && pk <= self.dims[2] && pk < c1 {
                        out.extend_from_slice(&l.span[1..=ny]);
                    }
                }
            };
            self.sample(c0, lo, spans_in);
            keep_spans(c0, lo);
            self.inplane_vertices::<EMIT>(c0, lo, sink);
            for pk in c0..c1 {
                self.sample(pk + 1, hi, spans_in);
                keep_spans(pk + 1, hi);
                self.z_vertices::<EMIT>(pk, lo, hi, sink);
                if pk + 1 == c1 {
                    sink.end_id = if EMIT { sink.end_id } else { sink.next_id };
                    if !EMIT {
                        // Counting ends here: the borrowed layer's vertices belong to the next slab.
                        self.cubes::<EMIT>(lo, hi, table, col, sink);
                        break;
                    }
                }
                self.inplane_vertices::<EMIT>(pk + 1, hi, sink);
                self.cubes::<EMIT>(lo, hi, table, col, sink);
                std::mem::swap(lo, hi);
            }
        }
    }

    /// Runs `f(scratch, slab)` for every slab on the rayon pool, one scratch per worker, results in
    /// slab order.
    fn for_slabs<R: Send>(
        n: usize,
        init: impl Fn() -> Scratch + Sync,
        f: impl Fn(&mut Scratch, usize) -> R + Sync,
    ) -> Vec<R> {
        let next = AtomicUsize::new(0);
        let results: Vec<Mutex<Option<R>>> = (0..n).map(|_| Mutex::new(None)).collect();
        let workers = rayon::current_num_threads().clamp(1, n.max(1));
        (0..workers).into_par_iter().for_each(|_| {
            let mut sc = init();
            loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= n {
                    break;
                }
                let r = f(&mut sc, i);
                *results[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
            }
        });
        results.into_iter().filter_map(|m| m.into_inner().unwrap_or_else(|e| e.into_inner())).collect()
    }

    /// The fast extraction, or `None` where the generic path must run (`Inside::Below`, NaN iso, or an
    /// iso value below every representable sample).
    ///
    /// Two passes over slabs of cube layers. The first searches every row's inside span and counts
    /// each slab's vertices and triangles; a prefix sum gives each slab its first vertex and triangle
    /// index; the second pass (reading only the spans) writes vertex records and triangles straight
    /// into the output arrays, and the positions are computed from the records in parallel.
    pub(super) fn extract<S: Sample>(vol: &Volume<S>, opts: &IsoOptions) -> Option<TriMesh> {
        if opts.inside != Inside::Above || opts.iso.is_nan() {
            return None;
        }
        let tf = opts.iso.floor();
        let min: f64 = S::MIN.into();
        if tf < min {
            return None;
        }
        if tf >= S::MAX_F64 {
            return Some(TriMesh::default());
        }
        let dims = vol.dims();
        let spacing = vol.spacing();
        let dir = vol.direction();
        let axes = [
            dir.column(0).into_owned() * spacing[0],
            dir.column(1).into_owned() * spacing[1],
            dir.column(2).into_owned() * spacing[2],
        ];
        let (px, py) = (dims[0] + 2, dims[1] + 2);
        let grid = Grid {
            data: vol.data(),
            dims,
            px,
            py,
            t: S::from_f64(tf),
            iso: opts.iso,
            origin: vol.origin(),
            axes,
            flip: dir.determinant() < 0.0,
        };
        let table = case_table();
        let n_cube_layers = dims[2] + 1;
        let n_slabs = (SLABS_PER_THREAD * rayon::current_num_threads()).clamp(1, n_cube_layers);
        let per = n_cube_layers.div_ceil(n_slabs);
        let slabs: Vec<(usize, usize)> =
            (0..n_cube_layers).step_by(per).map(|c0| (c0, (c0 + per).min(n_cube_layers))).collect();
        let n = px * py;

        // Pass 1: spans and counts.
        let counted = for_slabs(
            slabs.len(),
            || Scratch { lo: Layer::new(n, py, false), hi: Layer::new(n, py, false), col: Vec::new() },
            |sc, s| {
                let mut spans = Vec::new();
                let mut sink =
                    Sink { next_id: 0, first_id: 0, end_id: 0, pos: &mut [], tris: &mut [], n_tris: 0 };
                grid.slab::<false>(sc, slabs[s], table, None, Some(&mut spans), &mut sink);
                (spans, sink.end_id as usize, sink.n_tris)
            },
        );
        let mut spans = Vec::with_capacity(dims[1] * dims[2]);
        let (mut nv, mut nt) = (0usize, 0usize);
        let mut bases = Vec::with_capacity(counted.len());
        for (sp, v, t) in &counted {
            spans.extend_from_slice(sp);
            bases.push((nv, nt, *v, *t));
            nv += v;
            nt += t;
        }
        drop(counted);
        if nv > u32::MAX as usize {
            return None;
        }

        // Pass 2: records and triangles into their final places.
        // Zeroed allocations: fresh pages, faulted in by the workers that write them.
        let mut pos = vec![[0.0f64; 3]; nv];
        let mut triangles = vec![[0u32; 3]; nt];
        let mut parts = Vec::with_capacity(slabs.len());
        let (mut rrest, mut trest) = (pos.as_mut_slice(), triangles.as_mut_slice());
        for &(_, _, v, t) in &bases {
            let (r, rr) = rrest.split_at_mut(v);
            let (t, tr) = trest.split_at_mut(t);
            parts.push(Mutex::new(Some((r, t))));
            rrest = rr;
            trest = tr;
        }
        let spans = &spans[..];
        for_slabs(
            slabs.len(),
            || Scratch { lo: Layer::new(n, py, true), hi: Layer::new(n, py, true), col: Vec::new() },
            |sc, s| {
                let taken = parts[s].lock().unwrap_or_else(|e| e.into_inner()).take();
                if let Some((r, t)) = taken {
                    let (v0, _, v, _) = bases[s];
                    let mut sink = Sink {
                        next_id: v0 as u32,
                        first_id: v0 as u32,
                        end_id: (v0 + v) as u32,
                        pos: r,
                        tris: t,
                        n_tris: 0,
                    };
                    grid.slab::<true>(sc, slabs[s], table, Some(spans), None, &mut sink);
                }
            },
        );
        drop(parts);
        // Same size and alignment: collected in place, no new allocation.
        let positions: Vec<Point3> = pos.into_iter().map(Point3::from).collect();
        Some(TriMesh::from_parts_trusted(positions, triangles))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edge_table_is_consistent() {
        for (e, [a, b]) in EDGE_CORNERS.iter().enumerate() {
            assert_eq!(edge_index(*a, *b) as usize, e);
            assert_eq!((a ^ b).count_ones(), 1);
        }
    }

    #[test]
    fn one_inside_corner_gives_one_triangle_and_complement_gives_one() {
        let t = case_table();
        for c in 0..8 {
            let case = 1usize << c;
            assert_eq!(t.offsets[case + 1] - t.offsets[case], 1);
            let inv = 255 - case;
            assert_eq!(t.offsets[inv + 1] - t.offsets[inv], 1);
        }
    }
}
