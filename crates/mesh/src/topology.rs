//! Edge topology of a triangle mesh: undirected edges with their incident triangles and the direction
//! in which each triangle traverses them, boundary and non-manifold edges, boundary loops, fans around
//! vertices and triangle neighbours across manifold edges.
//!
//! Method: a counting sort of the 3F half-edges by their smaller vertex, then a small sort inside each
//! bucket by the larger vertex (the sort-based edge map of libigl's `unique_edge_map` and
//! meshoptimizer's adjacency builders), stored in flat compressed-sparse-row arrays. Building is
//! O(F) apart from the tiny per-vertex sorts, needs no hashing, and the result does not depend on the
//! thread count. Fans around a vertex are counted with a union-find over triangle corners
//! (Tarjan 1975), joining the corners of the triangles that share an edge at that vertex.
//!
//! Triangles with a repeated vertex index (`[a, a, b]`) have no well-defined edges; they are left out
//! of the topology (their [`EdgeTopology::triangle_edges`] entries are [`NONE`]) and counted by
//! [`EdgeTopology::index_degenerate_triangles`]. Everything here is derived data, built on request from a
//! [`TriMesh`] and never stored in it.

use crate::TriMesh;

/// The "no such edge / triangle / vertex" marker in the flat `u32` arrays of this module.
pub const NONE: u32 = u32::MAX;

/// Undirected edge topology of a [`TriMesh`] (derived data; see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct EdgeTopology {
    n_vertices: usize,
    /// Unique undirected edges `[a, b]`, `a < b`, sorted lexicographically.
    edges: Vec<[u32; 2]>,
    /// CSR offsets into `edge_tris` / `edge_slot`, one more entry than `edges`.
    face_start: Vec<usize>,
    /// Incident triangles of each edge, in increasing triangle order.
    edge_tris: Vec<u32>,
    /// Which edge of the triangle (0, 1 or 2: `tri[i] -> tri[(i + 1) % 3]`) the entry is.
    edge_slot: Vec<u8>,
    /// Whether the entry's triangle traverses the edge from its smaller to its larger vertex.
    edge_fwd: Vec<bool>,
    /// Edge id of edge `i` of each triangle, [`NONE`] for triangles with a repeated index.
    tri_edges: Vec<[u32; 3]>,
    /// Number of triangles with a repeated vertex index.
    index_degenerate: usize,
}

/// One incident triangle of an edge, as seen from [`EdgeTopology::edge_faces`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EdgeFace {
    /// Triangle index.
    pub triangle: u32,
    /// Which edge of the triangle it is: `tri[slot] -> tri[(slot + 1) % 3]`.
    pub slot: u8,
    /// Whether the triangle traverses the edge from its smaller to its larger vertex.
    pub forward: bool,
}

/// Closed boundary loops of a mesh (see [`EdgeTopology::boundary_loops`]).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct BoundaryLoops {
    /// Each loop as its ordered vertex cycle (first vertex not repeated at the end). Consecutive
    /// vertices `v[i] -> v[i + 1]` follow the direction in which the mesh triangle beside them
    /// traverses the edge, so the hole lies to the right when the surface is seen from outside.
    pub loops: Vec<Vec<u32>>,
    /// One triangle beside the first edge (`loops[k][0] -> loops[k][1]`) of each loop.
    pub first_triangle: Vec<u32>,
    /// Boundary edges that could not be chained into a closed loop (inconsistent orientation or
    /// non-manifold boundary vertices).
    pub unchained_edges: usize,
}

impl EdgeTopology {
    /// Builds the edge topology of `mesh`.
    pub fn new(mesh: &TriMesh) -> Self {
        let tris = mesh.triangles();
        let nv = mesh.n_vertices();
        // Bucket the half-edges by their smaller endpoint (counting sort), recording (larger, t, slot).
        let mut count = vec![0usize; nv + 1];
        let mut index_degenerate = 0usize;
        for t in tris {
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                index_degenerate += 1;
                continue;
            }
            for i in 0..3 {
                let (a, b) = (t[i], t[(i + 1) % 3]);
                count[a.min(b) as usize + 1] += 1;
            }
        }
        for i in 0..nv {
            count[i + 1] += count[i];
        }
        let n_he = count[nv];
        let mut fill = count.clone();
        // Packed: larger vertex in the high 32 bits, then triangle index << 2 | slot in the low bits.
        // Sorting the packed u64 inside a bucket orders by (larger vertex, triangle, slot).
        let mut he = vec![0u64; n_he];
        let mut he_tri = vec![0u32; n_he];
        for (ti, t) in tris.iter().enumerate() {
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                continue;
            }
            for i in 0..3 {
                let (a, b) = (t[i], t[(i + 1) % 3]);
                let slot = &mut fill[a.min(b) as usize];
                he[*slot] = ((a.max(b) as u64) << 32) | (((a < b) as u64) << 2) | (i as u64);
                he_tri[*slot] = ti as u32;
                *slot += 1;
            }
        }
        // Within each bucket the entries were filled in increasing triangle order; sort by the larger
        // vertex, stable, so triangle order is kept for equal edges.
        let mut scratch: Vec<(u64, u32)> = Vec::new();
        for v in 0..nv {
            let (s, e) = (count[v], count[v + 1]);
            if e - s > 1 {
                scratch.clear();
                scratch.extend(he[s..e].iter().copied().zip(he_tri[s..e].iter().copied()));
                scratch.sort_by_key(|&(k, t)| (k >> 32, t, k & 3));
                for (j, &(k, t)) in scratch.iter().enumerate() {
                    he[s + j] = k;
                    he_tri[s + j] = t;
                }
            }
        }
        let mut edges = Vec::with_capacity(n_he / 2 + 1);
        let mut face_start = Vec::with_capacity(n_he / 2 + 2);
        let mut edge_tris = Vec::with_capacity(n_he);
        let mut edge_slot = Vec::with_capacity(n_he);
        let mut edge_fwd = Vec::with_capacity(n_he);
        let mut tri_edges = vec![[NONE; 3]; tris.len()];
        for a in 0..nv {
            let (s, e) = (count[a], count[a + 1]);
            let mut j = s;
            while j < e {
                let b = (he[j] >> 32) as u32;
                let eid = edges.len() as u32;
                edges.push([a as u32, b]);
                face_start.push(edge_tris.len());
                while j < e && (he[j] >> 32) as u32 == b {
                    let t = he_tri[j];
                    let slot = (he[j] & 3) as u8;
                    edge_tris.push(t);
                    edge_slot.push(slot);
                    edge_fwd.push((he[j] >> 2) & 1 == 1);
                    tri_edges[t as usize][slot as usize] = eid;
                    j += 1;
                }
            }
        }
        face_start.push(edge_tris.len());
        EdgeTopology {
            n_vertices: nv,
            edges,
            face_start,
            edge_tris,
            edge_slot,
            edge_fwd,
            tri_edges,
            index_degenerate,
        }
    }

    /// Number of vertices of the mesh it was built from.
    pub fn n_vertices(&self) -> usize {
        self.n_vertices
    }

    /// Number of triangles of the mesh it was built from.
    pub fn n_triangles(&self) -> usize {
        self.tri_edges.len()
    }

    /// Number of unique undirected edges.
    pub fn n_edges(&self) -> usize {
        self.edges.len()
    }

    /// Unique undirected edges `[a, b]` with `a < b`, sorted.
    pub fn edges(&self) -> &[[u32; 2]] {
        &self.edges
    }

    /// Edge ids of the three edges of each triangle (edge `i` joins `tri[i]` and `tri[(i + 1) % 3]`);
    /// [`NONE`] for triangles with a repeated vertex index.
    pub fn triangle_edges(&self) -> &[[u32; 3]] {
        &self.tri_edges
    }

    /// Number of triangles with a repeated vertex index (left out of the topology).
    pub fn index_degenerate_triangles(&self) -> usize {
        self.index_degenerate
    }

    /// Number of triangles incident to edge `e`.
    #[inline]
    pub fn face_count(&self, e: usize) -> usize {
        self.face_start[e + 1] - self.face_start[e]
    }

    /// The incident triangles of edge `e`, in increasing triangle order.
    pub fn edge_faces(&self, e: usize) -> impl Iterator<Item = EdgeFace> + '_ {
        (self.face_start[e]..self.face_start[e + 1]).map(move |k| EdgeFace {
            triangle: self.edge_tris[k],
            slot: self.edge_slot[k],
            forward: self.edge_fwd[k],
        })
    }

    /// Incident triangle indices of edge `e` (increasing).
    #[inline]
    pub fn edge_triangles(&self, e: usize) -> &[u32] {
        &self.edge_tris[self.face_start[e]..self.face_start[e + 1]]
    }

    /// Slots (see [`EdgeFace::slot`]) matching [`EdgeTopology::edge_triangles`].
    #[inline]
    pub fn edge_slots(&self, e: usize) -> &[u8] {
        &self.edge_slot[self.face_start[e]..self.face_start[e + 1]]
    }

    /// Whether edge `e` has exactly one incident triangle.
    #[inline]
    pub fn is_boundary(&self, e: usize) -> bool {
        self.face_count(e) == 1
    }

    /// Ids of the boundary edges (one incident triangle).
    pub fn boundary_edges(&self) -> Vec<u32> {
        (0..self.edges.len()).filter(|&e| self.face_count(e) == 1).map(|e| e as u32).collect()
    }

    /// Ids of the non-manifold edges (more than two incident triangles).
    pub fn non_manifold_edges(&self) -> Vec<u32> {
        (0..self.edges.len()).filter(|&e| self.face_count(e) > 2).map(|e| e as u32).collect()
    }

    /// Whether edge `e` is traversed inconsistently by its triangles: for an edge with `k >= 2`
    /// triangles, the numbers traversing it each way differ by more than `k mod 2` (two triangles
    /// running the same way; for a manifold edge, the two triangles disagree on orientation).
    pub fn is_inconsistent(&self, e: usize) -> bool {
        let (s, t) = (self.face_start[e], self.face_start[e + 1]);
        let k = t - s;
        if k < 2 {
            return false;
        }
        let fwd = self.edge_fwd[s..t].iter().filter(|&&f| f).count();
        fwd.abs_diff(k - fwd) > k % 2
    }

    /// Ids of the inconsistently oriented edges (see [`EdgeTopology::is_inconsistent`]).
    pub fn inconsistent_edges(&self) -> Vec<u32> {
        (0..self.edges.len()).filter(|&e| self.is_inconsistent(e)).map(|e| e as u32).collect()
    }

    /// For each triangle and each of its edges `i`, the triangle across that edge when the edge is
    /// manifold (exactly two triangles), else [`NONE`].
    pub fn triangle_neighbors(&self) -> Vec<[u32; 3]> {
        let mut out = vec![[NONE; 3]; self.tri_edges.len()];
        for e in 0..self.edges.len() {
            if self.face_count(e) == 2 {
                let s = self.face_start[e];
                let (t0, t1) = (self.edge_tris[s], self.edge_tris[s + 1]);
                out[t0 as usize][self.edge_slot[s] as usize] = t1;
                out[t1 as usize][self.edge_slot[s + 1] as usize] = t0;
            }
        }
        out
    }

    /// Number of fans (groups of incident triangles connected through edges at the vertex) around
    /// each vertex: 0 for a vertex no triangle uses, 1 for a manifold vertex (interior or on the
    /// boundary), more for a non-manifold ("bow-tie") vertex. Triangles sharing a non-manifold edge at
    /// the vertex count as one fan, so this finds the vertex defects that edge checks miss.
    pub fn vertex_fan_counts(&self, mesh: &TriMesh) -> Vec<u32> {
        let (_, roots) = self.corner_fans(mesh);
        let mut fans = vec![0u32; self.n_vertices];
        for (c, &is_root) in roots.iter().enumerate() {
            if is_root {
                fans[mesh.triangles()[c / 3][c % 3] as usize] += 1;
            }
        }
        fans
    }

    /// Union-find over corners (`3 t + i`), corners of triangles sharing an edge at the corner's
    /// vertex joined. Returns the parent array (fully compressed: each entry is its set's root) and,
    /// per corner, whether it is the root of its fan (corners of excluded triangles are never roots).
    pub(crate) fn corner_fans(&self, mesh: &TriMesh) -> (Vec<u32>, Vec<bool>) {
        let tris = mesh.triangles();
        let nc = tris.len() * 3;
        let mut parent: Vec<u32> = (0..nc as u32).collect();
        for e in 0..self.edges.len() {
            let k = self.face_count(e);
            if k < 2 {
                continue;
            }
            let s = self.face_start[e];
            for end in 0..2 {
                let v = self.edges[e][end];
                let corner = |j: usize| -> u32 {
                    let t = self.edge_tris[s + j] as usize;
                    let slot = self.edge_slot[s + j] as usize;
                    // The edge joins tri[slot] and tri[slot + 1]; pick the one equal to v.
                    let i = if tris[t][slot] == v { slot } else { (slot + 1) % 3 };
                    (3 * t + i) as u32
                };
                let c0 = corner(0);
                for j in 1..k {
                    union(&mut parent, c0, corner(j));
                }
            }
        }
        let mut is_root = vec![false; nc];
        for c in 0..nc {
            let r = find(&mut parent, c as u32);
            parent[c] = r;
            if r as usize == c && self.tri_edges[c / 3][0] != NONE {
                is_root[c] = true;
            }
        }
        (parent, is_root)
    }

    /// Vertices with more than one fan (see [`EdgeTopology::vertex_fan_counts`]), increasing.
    pub fn non_manifold_vertices(&self, mesh: &TriMesh) -> Vec<u32> {
        self.vertex_fan_counts(mesh)
            .iter()
            .enumerate()
            .filter(|(_, &f)| f > 1)
            .map(|(v, _)| v as u32)
            .collect()
    }

    /// Chains the boundary edges into closed loops, following each boundary edge in the direction its
    /// triangle traverses it. Loops start at their smallest unused boundary half-edge, so the result is
    /// deterministic. Where a vertex has several outgoing boundary edges (a non-manifold boundary
    /// vertex) the walk takes the one with the smallest end vertex; edges left over when a walk cannot
    /// close are counted in [`BoundaryLoops::unchained_edges`].
    pub fn boundary_loops(&self, mesh: &TriMesh) -> BoundaryLoops {
        let tris = mesh.triangles();
        // Directed boundary half-edges (from, to, triangle), sorted by (from, to).
        let mut bhe: Vec<(u32, u32, u32)> = Vec::new();
        for e in 0..self.edges.len() {
            if self.face_count(e) == 1 {
                let s = self.face_start[e];
                let t = self.edge_tris[s] as usize;
                let slot = self.edge_slot[s] as usize;
                bhe.push((tris[t][slot], tris[t][(slot + 1) % 3], t as u32));
            }
        }
        bhe.sort_unstable();
        let mut out = BoundaryLoops::default();
        if bhe.is_empty() {
            return out;
        }
        // CSR of outgoing boundary half-edges per vertex.
        let mut start = vec![0usize; self.n_vertices + 1];
        for &(a, _, _) in &bhe {
            start[a as usize + 1] += 1;
        }
        for i in 0..self.n_vertices {
            start[i + 1] += start[i];
        }
        let mut used = vec![false; bhe.len()];
        let mut cursor = start.clone();
        let next_unused = |used: &[bool], cursor: &mut [usize], v: u32| -> Option<usize> {
            let v = v as usize;
            while cursor[v] < start[v + 1] && used[cursor[v]] {
                cursor[v] += 1;
            }
            (cursor[v] < start[v + 1]).then_some(cursor[v])
        };
        for h0 in 0..bhe.len() {
            if used[h0] {
                continue;
            }
            let origin = bhe[h0].0;
            let mut lp = vec![origin];
            let mut chain = vec![h0];
            used[h0] = true;
            let mut cur = bhe[h0].1;
            let mut closed = false;
            while let Some(h) = if cur == origin { None } else { next_unused(&used, &mut cursor, cur) } {
                used[h] = true;
                chain.push(h);
                lp.push(cur);
                cur = bhe[h].1;
            }
            if cur == origin {
                closed = true;
            }
            if closed {
                out.first_triangle.push(bhe[h0].2);
                out.loops.push(lp);
            } else {
                out.unchained_edges += chain.len();
            }
        }
        out
    }
}

/// Root of `x` in a union-find forest, with path halving.
#[inline]
pub(crate) fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let p = parent[x as usize];
        parent[x as usize] = parent[p as usize];
        x = p;
    }
    x
}

/// Joins the sets of `a` and `b`; the smaller root becomes the root, which keeps it deterministic.
#[inline]
pub(crate) fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        parent[hi as usize] = lo;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use jawcad_core::Point3;

    fn tetra() -> TriMesh {
        crate::primitives::unit_tetrahedron()
    }

    #[test]
    fn tetrahedron_has_six_manifold_consistent_edges() {
        let m = tetra();
        let t = EdgeTopology::new(&m);
        assert_eq!(t.n_edges(), 6);
        assert_eq!(t.edges(), &[[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]);
        assert!((0..6).all(|e| t.face_count(e) == 2));
        assert!(t.inconsistent_edges().is_empty());
        assert!(t.boundary_loops(&m).loops.is_empty());
        assert_eq!(t.vertex_fan_counts(&m), vec![1, 1, 1, 1]);
        let nb = t.triangle_neighbors();
        // Triangle 0 = [0, 2, 1]: edge 0-2 is shared with triangle 2, 2-1 with 3, 1-0 with 1.
        assert_eq!(nb[0], [2, 3, 1]);
    }

    #[test]
    fn open_tetrahedron_has_one_triangular_loop_following_triangle_direction() {
        let m = tetra();
        let mut m2 = m.clone();
        m2.retain_triangles(&[true, true, true, false]);
        let t = EdgeTopology::new(&m2);
        assert_eq!(t.boundary_edges().len(), 3);
        let bl = t.boundary_loops(&m2);
        assert_eq!(bl.loops.len(), 1);
        assert_eq!(bl.unchained_edges, 0);
        // The removed face was [1, 2, 3]; remaining triangles traverse 2->1, 3->2, 1->3.
        assert_eq!(bl.loops[0], vec![1, 3, 2]);
    }

    #[test]
    fn repeated_index_triangle_is_left_out() {
        let m = TriMesh::new(
            vec![Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 0.0, 0.0), Point3::new(0.0, 1.0, 0.0)],
            vec![[0, 1, 2], [0, 0, 1]],
        )
        .unwrap();
        let t = EdgeTopology::new(&m);
        assert_eq!(t.index_degenerate_triangles(), 1);
        assert_eq!(t.n_edges(), 3);
        assert_eq!(t.triangle_edges()[1], [NONE; 3]);
    }
}
