//! The patch structure shared by the layout, the parametrisation and the fit.
//!
//! A [`QuadLayout`] cuts a closed, oriented triangle mesh into quadrilateral regions whose sides
//! are paths along mesh edges; a [`QuadParam`] maps every region onto the unit square. Conventions
//! (every producer and consumer relies on them):
//!
//! - a quad's corners `c0, c1, c2, c3` run counter-clockwise seen from outside the solid (the mesh's
//!   own orientation), and map to `(u, v) = (0, 0), (1, 0), (1, 1), (0, 1)`; the fitted patch's
//!   normal `S_u × S_v` then points outward;
//! - side `k` runs from corner `k` to corner `(k + 1) % 4`: side 0 is `v = 0` (u from 0 to 1),
//!   side 1 is `u = 1`, side 2 is `v = 1` (u from 1 to 0), side 3 is `u = 0` (v from 1 to 0);
//! - a boundary vertex sits, on every side that holds it, at the normalised arc length of its
//!   edge's path (measured in the edge's own direction), so the two quads of an edge agree on it.

use jawcad_mesh::TriMesh;

/// An edge of the layout: a path of mesh vertices between two layout vertices.
#[derive(Debug, Clone, PartialEq)]
pub struct LayoutEdge {
    /// Layout vertices at the start and the end.
    pub ends: [u32; 2],
    /// Mesh vertices from `ends[0]`'s to `ends[1]`'s, both included; consecutive ones share a mesh
    /// edge.
    pub path: Vec<u32>,
}

/// A quadrilateral region of the layout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayoutQuad {
    /// Layout vertices, counter-clockwise seen from outside.
    pub corners: [u32; 4],
    /// Side `k` (from `corners[k]` to `corners[(k + 1) % 4]`): the layout edge and whether the edge
    /// runs the other way (from `corners[(k + 1) % 4]` to `corners[k]`).
    pub sides: [(u32, bool); 4],
}

/// A quad layout on a closed triangle mesh.
#[derive(Debug, Clone)]
pub struct QuadLayout {
    /// The mesh the layout lives on (the input, or a refinement of it that the layout needed).
    pub mesh: TriMesh,
    /// The mesh vertex of each layout vertex.
    pub corners: Vec<u32>,
    /// Layout edges; each is a side of exactly two quads, once in each direction.
    pub edges: Vec<LayoutEdge>,
    /// Quads.
    pub quads: Vec<LayoutQuad>,
    /// The quad of each mesh triangle.
    pub face_quad: Vec<u32>,
}

/// Unit-square parameters of the mesh vertices, per quad.
#[derive(Debug, Clone, Default)]
pub struct QuadParam {
    /// For each quad, `(mesh vertex, [u, v])` for every vertex of its closed region (boundary
    /// vertices appear in every quad that holds them).
    pub quads: Vec<Vec<(u32, [f64; 2])>>,
}

/// `(u, v)` of the point at edge parameter `t ∈ [0, 1]` (measured in the edge's own direction) on
/// side `side` of a quad, `reversed` being that side's flag in [`LayoutQuad::sides`].
pub fn side_uv(side: usize, reversed: bool, t: f64) -> [f64; 2] {
    let s = if reversed { 1.0 - t } else { t };
    match side {
        0 => [s, 0.0],
        1 => [1.0, s],
        2 => [1.0 - s, 1.0],
        _ => [0.0, 1.0 - s],
    }
}

/// `(u, v)` of corner `k` of a quad.
pub fn corner_uv(k: usize) -> [f64; 2] {
    [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]][k % 4]
}
