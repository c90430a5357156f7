//! Connected components of a triangle mesh: triangles joined through shared edges (manifold or
//! not). Two pieces that touch only at a vertex are two components.
//!
//! Method: union-find over triangles (Tarjan 1975) driven by the sort-based edge map of
//! [`EdgeTopology`]; components are numbered in the order of their lowest triangle index, so the
//! labelling is deterministic. Triangles with a repeated vertex index have no edges and belong to no
//! component (label [`NONE`]).

use crate::topology::{find, union, EdgeTopology, NONE};
use crate::TriMesh;

/// Component labels of a mesh's triangles.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Components {
    /// Component of each triangle, `0..n_components`, or [`NONE`] for a triangle with a repeated index.
    pub per_triangle: Vec<u32>,
    /// Number of triangles in each component.
    pub triangle_counts: Vec<usize>,
}

impl Components {
    /// Number of components.
    pub fn len(&self) -> usize {
        self.triangle_counts.len()
    }

    /// Whether there is no component.
    pub fn is_empty(&self) -> bool {
        self.triangle_counts.is_empty()
    }
}

/// Labels the edge-connected components of `mesh`, using its already built topology.
pub fn connected_components(mesh: &TriMesh, topo: &EdgeTopology) -> Components {
    let nt = mesh.n_triangles();
    let mut parent: Vec<u32> = (0..nt as u32).collect();
    for e in 0..topo.n_edges() {
        let ts = topo.edge_triangles(e);
        for &t in &ts[1..] {
            union(&mut parent, ts[0], t);
        }
    }
    let mut label = vec![NONE; nt];
    let mut per_triangle = vec![NONE; nt];
    let mut triangle_counts = Vec::new();
    let tri_edges = topo.triangle_edges();
    for t in 0..nt {
        if tri_edges[t][0] == NONE {
            continue;
        }
        let r = find(&mut parent, t as u32) as usize;
        if label[r] == NONE {
            label[r] = triangle_counts.len() as u32;
            triangle_counts.push(0);
        }
        per_triangle[t] = label[r];
        triangle_counts[label[r] as usize] += 1;
    }
    Components { per_triangle, triangle_counts }
}

/// Labels the edge-connected components of `mesh` (builds the topology).
pub fn components(mesh: &TriMesh) -> Components {
    connected_components(mesh, &EdgeTopology::new(mesh))
}

#[cfg(test)]
mod tests {
    use super::*;
    use jawcad_core::Point3;

    #[test]
    fn two_triangles_sharing_only_a_vertex_are_two_components() {
        let p = vec![
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
            Point3::new(-1.0, 0.0, 0.0),
            Point3::new(0.0, -1.0, 0.0),
            Point3::new(1.0, 1.0, 0.0),
        ];
        // Triangles 0 and 2 share edge 1-2; triangle 1 touches them only at vertex 0.
        let m = TriMesh::new(p, vec![[0, 1, 2], [0, 3, 4], [2, 1, 5]]).unwrap();
        let c = components(&m);
        assert_eq!(c.per_triangle, vec![0, 1, 0]);
        assert_eq!(c.triangle_counts, vec![2, 1]);
    }
}
