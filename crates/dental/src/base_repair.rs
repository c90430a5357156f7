//! Local removal of self-intersections from a trimmed scan before a base is grown onto it.
//!
//! Real scans and plaster-cast meshes often fold onto themselves in a few places (the shared casts
//! have 64 and 129 intersecting triangle pairs); a model built on them cannot pass the mesh check.
//! Method: the intersecting triangles (exact predicates, [`jawcad_mesh::selfintersect`]) and every
//! triangle sharing a vertex with them are removed; then, until none is left, the triangles around
//! non-manifold vertices and edges (pinches the removal can leave) are removed too. The holes this
//! opens are closed by the base builder's hole filling (Liepa 2003), and the check is repeated.

use jawcad_mesh::selfintersect::{self_intersections, SelfIntersectOptions};
use jawcad_mesh::topology::EdgeTopology;
use jawcad_mesh::TriMesh;

/// Removes the intersecting triangles and their vertex neighbours, then any non-manifold leftovers.
/// Returns the mesh, the carried vertex flags and the number of triangles removed (0: nothing to do).
pub(crate) fn remove_intersecting(mesh: &TriMesh, flags: &[bool]) -> (TriMesh, Vec<bool>, usize) {
    let si = self_intersections(mesh, &SelfIntersectOptions { max_pairs: usize::MAX });
    if si.count == 0 {
        return (mesh.clone(), flags.to_vec(), 0);
    }
    let nv = mesh.n_vertices();
    let mut bad_vertex = vec![false; nv];
    for &(a, b) in &si.first_pairs {
        for t in [a, b] {
            for &v in &mesh.triangles()[t as usize] {
                bad_vertex[v as usize] = true;
            }
        }
    }
    let mut keep: Vec<bool> =
        mesh.triangles().iter().map(|t| !t.iter().any(|&v| bad_vertex[v as usize])).collect();
    let (mut m, mut fl) = crate::trim::compact(mesh, &keep, flags);
    let mut removed = mesh.n_triangles() - m.n_triangles();
    loop {
        let topo = EdgeTopology::new(&m);
        let nmv = topo.non_manifold_vertices(&m);
        let mut bad = vec![false; m.n_vertices()];
        for v in nmv {
            bad[v as usize] = true;
        }
        for e in topo.non_manifold_edges() {
            let [a, b] = topo.edges()[e as usize];
            bad[a as usize] = true;
            bad[b as usize] = true;
        }
        if !bad.iter().any(|&b| b) {
            break;
        }
        keep = m.triangles().iter().map(|t| !t.iter().any(|&v| bad[v as usize])).collect();
        let (m2, f2) = crate::trim::compact(&m, &keep, &fl);
        removed += m.n_triangles() - m2.n_triangles();
        m = m2;
        fl = f2;
        if m.n_triangles() == 0 {
            break;
        }
    }
    (m, fl, removed)
}
