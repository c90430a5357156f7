//! Snap the surgeon's picks onto the bone surface (the plate paper's first step: the picked points of
//! C1, C2 and the holes lie on the reconstructed mandible's STL).
//!
//! Method: the closest point of the mesh to every pick (binned-SAH BVH of `jawcad_mesh::bvh`,
//! Ericson 2005 §5.1.5 closest point on a triangle), and at that point the outward unit normal
//! interpolated from **angle-weighted vertex normals** (Thürmer & Wüthrich 1998, "Computing vertex
//! normals from polygonal facets", *J. Graphics Tools* 3(1)) by the point's barycentric coordinates
//! (Phong 1975). The normal therefore varies continuously over the surface, unlike the face normal,
//! so that neighbouring points of C1 get neighbouring hole axes and tilt directions.
//!
//! A vertex normal is the sum, over the triangles around the vertex, of the triangle's unit normal
//! times its interior angle at the vertex. The triangles around a vertex are found through the BVH
//! (every triangle that uses a vertex has a box that holds it), so no adjacency table of the whole
//! bone mesh is built: snapping costs `O(picks · log triangles)`.
//!
//! Coordinates: the bone mesh's frame (mm). "Outward" is the mesh's own orientation (counter-clockwise
//! seen from outside, as for every closed, outward `TriMesh`).

use jawcad_core::{Aabb, Point3, Vector3};
use jawcad_mesh::bvh::Bvh;
pub use jawcad_mesh::normals::angle_weighted_vertex_normals;
use jawcad_mesh::normals::corner_weighted_normal;
use jawcad_mesh::TriMesh;
use rayon::prelude::*;

/// Picks snapped onto a surface; entry `i` of every vector answers input point `i`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Snapped {
    /// The closest point of the surface (mesh frame, mm). For a non-finite input point or an empty
    /// mesh the input point is repeated unchanged (and `triangles[i]` is `u32::MAX`).
    pub points: Vec<Point3>,
    /// Outward unit normal at the snapped point: angle-weighted vertex normals interpolated by the
    /// point's barycentric coordinates (smooth across edges); the face normal where that sum vanishes;
    /// zero where there is no snapped point.
    pub normals: Vec<Vector3>,
    /// Distance from the input point to the snapped point (mm); `f64::INFINITY` when there is none.
    pub distances_mm: Vec<f64>,
    /// The triangle the snapped point lies on (smallest id among exact ties); `u32::MAX` when none.
    pub triangles: Vec<u32>,
}

impl Snapped {
    /// Index of the first input point that could not be snapped (non-finite point or empty mesh).
    pub fn first_unsnapped(&self) -> Option<usize> {
        self.triangles.iter().position(|&t| t == u32::MAX)
    }
}

/// Snaps every point onto the closest point of `mesh` (whose BVH is `bvh`, built from the same mesh)
/// and gives the smooth outward normal there. See [`Snapped`] for what a point that cannot be snapped
/// gives; [`Snapped::first_unsnapped`] finds it.
pub fn snap_to_surface(mesh: &TriMesh, bvh: &Bvh, points: &[Point3]) -> Snapped {
    let hits = bvh.closest_points(points);
    // Each answer depends only on its own hit: parallel, collected in input order (deterministic).
    let per: Vec<(Point3, Vector3, f64, u32)> = points
        .par_iter()
        .zip(hits.par_iter())
        .map(|(p, hit)| match hit {
            Some(h) if (h.triangle as usize) < mesh.n_triangles() => (
                h.point,
                interpolated_normal(mesh, bvh, h.triangle as usize, &h.barycentric),
                h.distance(),
                h.triangle,
            ),
            _ => (*p, Vector3::zeros(), f64::INFINITY, u32::MAX),
        })
        .collect();
    let n = per.len();
    let mut out = Snapped {
        points: Vec::with_capacity(n),
        normals: Vec::with_capacity(n),
        distances_mm: Vec::with_capacity(n),
        triangles: Vec::with_capacity(n),
    };
    for (p, nrm, d, t) in per {
        out.points.push(p);
        out.normals.push(nrm);
        out.distances_mm.push(d);
        out.triangles.push(t);
    }
    out
}

/// The smooth outward unit normal of the surface at the closest point to each of `points`: the same
/// normal [`snap_to_surface`] gives, so a point near the surface (a snapped pick, a hole centre) gets
/// the normal of the surface under it. Zero for a point that cannot be snapped.
pub fn surface_normals_at(mesh: &TriMesh, bvh: &Bvh, points: &[Point3]) -> Vec<Vector3> {
    snap_to_surface(mesh, bvh, points).normals
}

/// The angle-weighted normal of vertex `v` (not normalised), from the triangles around it found
/// through the BVH. Summed in increasing triangle id, so the result does not depend on the query.
fn vertex_normal_sum(mesh: &TriMesh, bvh: &Bvh, v: u32) -> Vector3 {
    let p = mesh.positions()[v as usize];
    let mut fan: Vec<u32> = Vec::with_capacity(12);
    bvh.for_each_overlapping(&Aabb { min: p, max: p }, |t| {
        if mesh.triangles().get(t as usize).is_some_and(|tri| tri.contains(&v)) {
            fan.push(t);
        }
    });
    fan.sort_unstable();
    let mut s = Vector3::zeros();
    for t in fan {
        let tri = mesh.triangles()[t as usize];
        for (k, &w) in tri.iter().enumerate() {
            if w == v {
                s += corner_weighted_normal(mesh, t as usize, k);
            }
        }
    }
    s
}

fn interpolated_normal(mesh: &TriMesh, bvh: &Bvh, t: usize, bary: &[f64; 3]) -> Vector3 {
    let tri = mesh.triangles()[t];
    let mut s = Vector3::zeros();
    for k in 0..3 {
        if bary[k] != 0.0 {
            let vn = vertex_normal_sum(mesh, bvh, tri[k]);
            let l = vn.norm();
            if l > 0.0 {
                s += vn * (bary[k] / l);
            }
        }
    }
    let l = s.norm();
    if l > 0.0 && l.is_finite() {
        return s / l;
    }
    let f = mesh.face_normal_scaled(t);
    let lf = f.norm();
    if lf > 0.0 {
        f / lf
    } else {
        Vector3::zeros()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use jawcad_mesh::primitives::{grid, icosphere};

    #[test]
    fn grid_snaps_straight_down_with_up_normal() {
        let m = grid(4, 1.0);
        let bvh = Bvh::build(&m);
        let s = snap_to_surface(&m, &bvh, &[Point3::new(1.3, 2.6, 5.0), Point3::new(-1.0, 2.0, -3.0)]);
        assert!((s.points[0] - Point3::new(1.3, 2.6, 0.0)).norm() < 1e-12);
        assert!((s.distances_mm[0] - 5.0).abs() < 1e-12);
        assert!((s.normals[0] - Vector3::z()).norm() < 1e-12);
        // Outside the grid: the closest point is on its boundary edge x = 0.
        assert!((s.points[1] - Point3::new(0.0, 2.0, 0.0)).norm() < 1e-12);
        assert!((s.distances_mm[1] - 10f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn unsnappable_points_are_marked() {
        let m = icosphere(Point3::origin(), 1.0, 1);
        let bvh = Bvh::build(&m);
        let s = snap_to_surface(&m, &bvh, &[Point3::new(0.0, 0.0, 2.0), Point3::new(f64::NAN, 0.0, 0.0)]);
        assert_eq!(s.first_unsnapped(), Some(1));
        assert_eq!(s.normals[1], Vector3::zeros());
        assert!(s.distances_mm[1].is_infinite());
    }

    #[test]
    fn whole_mesh_normals_match_local_ones() {
        let m = icosphere(Point3::new(1.0, -2.0, 0.5), 3.0, 2);
        let bvh = Bvh::build(&m);
        let all = angle_weighted_vertex_normals(&m);
        for v in [0u32, 7, 41, 100] {
            let local = vertex_normal_sum(&m, &bvh, v).normalize();
            assert!((local - all[v as usize]).norm() < 1e-12);
        }
    }
}
