//! Vertex normals weighted by the incident corner angles (Thürmer & Wüthrich 1998, "Computing vertex
//! normals from polygonal facets"): unlike area weighting, they do not depend on how a fan is
//! triangulated. The one implementation used by the plate designer's snapping and the dental ICP.

use crate::TriMesh;
use jawcad_core::{tol, Vector3};
use rayon::prelude::*;

/// Angle-weighted normals of every vertex of `mesh` (unit; zero for a vertex that only degenerate
/// triangles use or none). (Thürmer & Wüthrich 1998.) Summed in triangle order: the result does not depend on the thread count.
pub fn angle_weighted_vertex_normals(mesh: &TriMesh) -> Vec<Vector3> {
    // Per-face weighted normals in parallel (each face's three corners at once), then a serial
    // scatter in triangle order, so the sums do not depend on the thread count.
    let corners: Vec<[Vector3; 3]> = mesh
        .triangles()
        .par_iter()
        .enumerate()
        .map(|(t, _)| {
            [
                corner_weighted_normal(mesh, t, 0),
                corner_weighted_normal(mesh, t, 1),
                corner_weighted_normal(mesh, t, 2),
            ]
        })
        .collect();
    let mut n = vec![Vector3::zeros(); mesh.n_vertices()];
    for (tri, c) in mesh.triangles().iter().zip(&corners) {
        for k in 0..3 {
            n[tri[k] as usize] += c[k];
        }
    }
    n.par_iter_mut().for_each(|v| {
        let l = v.norm();
        if l > 0.0 {
            *v /= l;
        }
    });
    n
}

/// Unit face normal of triangle `t` times its interior angle (radians) at corner `k`; zero for a
/// degenerate triangle.
pub fn corner_weighted_normal(mesh: &TriMesh, t: usize, k: usize) -> Vector3 {
    let p = mesh.triangle(t);
    let (a, b, c) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
    let nrm = (b - a).cross(&(c - a));
    let e = [(b - a).norm_squared(), (c - b).norm_squared(), (a - c).norm_squared()];
    let lmax2 = e[0].max(e[1]).max(e[2]);
    if tol::is_degenerate_area(nrm.norm(), lmax2) {
        return Vector3::zeros();
    }
    let (u, w) = (b - a, c - a);
    // atan2(|u × w|, u · w) is accurate for every angle, unlike acos of the normalised dot product.
    let angle = nrm.norm().atan2(u.dot(&w));
    nrm.normalize() * angle
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitives::icosphere;
    use jawcad_core::Point3;

    #[test]
    fn angle_weighted_normals_of_a_sphere_point_outward() {
        let m = icosphere(Point3::new(1.0, 2.0, 3.0), 5.0, 3);
        let n = angle_weighted_vertex_normals(&m);
        for (p, v) in m.positions().iter().zip(&n) {
            let radial = (p - Point3::new(1.0, 2.0, 3.0)).normalize();
            assert!((v - radial).norm() < 1e-2, "{v} vs {radial}");
        }
    }
}
