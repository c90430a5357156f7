//! Remeshing against closed forms: a sphere remeshed to a target length has mean edge length
//! within 10 % of it, stays a closed genus-0 manifold and keeps every vertex on the input surface
//! (within the input's own chord error of the sphere); the adaptive mode puts shorter edges where
//! an ellipsoid is more curved; a planar grid stays planar with its boundary untouched.

use jawcad_core::Point3;
use jawcad_mesh::remesh::{remesh, EdgeLength, RemeshOptions};
use jawcad_mesh::smooth::BoundaryPolicy;
use jawcad_mesh::TriMesh;

mod check_util;
use check_util::assert_closed_manifold;

/// Icosphere of radius `r` about the origin with `levels` 1-to-4 subdivisions (outward, closed).
fn icosphere(r: f64, levels: u32) -> TriMesh {
    jawcad_mesh::primitives::icosphere(Point3::origin(), r, levels)
}

/// n×n-cell grid in the plane z = 0 spanning [0, n·h]², normals +z.
fn grid(n: u32, h: f64) -> TriMesh {
    jawcad_mesh::primitives::grid(n, h)
}

fn edge_lengths(m: &TriMesh) -> Vec<(Point3, f64)> {
    let mut out = Vec::new();
    for t in m.triangles() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if a < b {
                let (pa, pb) = (m.positions()[a as usize], m.positions()[b as usize]);
                out.push((nalgebra::center(&pa, &pb), (pa - pb).norm()));
            }
        }
    }
    out
}

#[test]
fn sphere_remesh_hits_target_length_and_stays_on_surface() {
    let r = 10.0;
    let input = icosphere(r, 4); // edges about 0.55-0.66 mm
                                 // Chord error of the input: its faces' centroids are the deepest points, |c| >= r - s.
    let s_in = input
        .triangles()
        .iter()
        .map(|t| {
            let c =
                (0..3).map(|k| input.positions()[t[k] as usize].coords).sum::<nalgebra::Vector3<f64>>() / 3.0;
            r - c.norm()
        })
        .fold(0.0f64, f64::max);
    for target in [1.5, 0.4] {
        let opts = RemeshOptions {
            edge_length: EdgeLength::Uniform(target),
            iterations: 5,
            boundary: BoundaryPolicy::Locked,
        };
        let (out, rep) = remesh(&input, &opts).unwrap();
        let e = edge_lengths(&out);
        let mean = e.iter().map(|x| x.1).sum::<f64>() / e.len() as f64;
        assert!((mean - target).abs() < 0.1 * target, "target {target}: mean edge {mean} ({rep:?})");
        assert_eq!(assert_closed_manifold(&out), 2, "target {target}");
        for p in out.positions() {
            let d = r - p.coords.norm();
            assert!(
                d >= -1e-9 && d <= s_in + 1e-9,
                "target {target}: vertex {d} mm inside the sphere (input chord error {s_in})"
            );
        }
        // Expected triangle count of an equilateral tiling of the sphere's area: 4πr² / (√3/4 L²).
        let expect = 4.0 * std::f64::consts::PI * r * r / (3f64.sqrt() / 4.0 * target * target);
        let ratio = out.n_triangles() as f64 / expect;
        eprintln!("target {target}: mean edge {mean:.4}, {} triangles (ideal {expect:.0}), chord {s_in:.5}; {rep:?}", out.n_triangles());
        assert!(
            ratio > 0.75 && ratio < 1.35,
            "target {target}: {} triangles vs {expect:.0}",
            out.n_triangles()
        );
    }
}

#[test]
fn adaptive_puts_shorter_edges_where_curvature_is_higher() {
    // Ellipsoid with semi-axes 20, 10, 10 mm: the maximum curvature is a/b² = 0.2 /mm at the tips
    // (x = ±20) and 1/b = 0.1 /mm on the equator (x = 0), so the target lengths sqrt(8ε/κ) differ
    // by √2.
    let mut input = icosphere(10.0, 5);
    for p in input.positions_mut() {
        p.x *= 2.0;
    }
    let eps = 0.01;
    let opts = RemeshOptions {
        edge_length: EdgeLength::Adaptive { min_mm: 0.2, max_mm: 3.0, max_deviation_mm: eps },
        iterations: 5,
        boundary: BoundaryPolicy::Locked,
    };
    let (out, _) = remesh(&input, &opts).unwrap();
    assert_eq!(assert_closed_manifold(&out), 2);
    let e = edge_lengths(&out);
    let mean_where = |f: &dyn Fn(&Point3) -> bool| {
        let sel: Vec<f64> = e.iter().filter(|x| f(&x.0)).map(|x| x.1).collect();
        sel.iter().sum::<f64>() / sel.len() as f64
    };
    let tips = mean_where(&|p| p.x.abs() > 18.5);
    let equator = mean_where(&|p| p.x.abs() < 2.0);
    let l_tip = (8.0 * eps / 0.2f64).sqrt();
    let l_eq = (8.0 * eps / 0.1f64).sqrt();
    eprintln!("tips {tips:.4} (closed form {l_tip:.4}), equator {equator:.4} (closed form {l_eq:.4})");
    assert!(tips < 0.85 * equator, "tips {tips} vs equator {equator}");
    assert!((tips - l_tip).abs() < 0.25 * l_tip, "tips {tips} vs {l_tip}");
    assert!((equator - l_eq).abs() < 0.25 * l_eq, "equator {equator} vs {l_eq}");
}

#[test]
fn planar_grid_stays_planar_and_boundary_is_kept() {
    let g = grid(10, 1.0);
    let opts = RemeshOptions {
        edge_length: EdgeLength::Uniform(0.5),
        iterations: 3,
        boundary: BoundaryPolicy::Locked,
    };
    let (out, _) = remesh(&g, &opts).unwrap();
    for p in out.positions() {
        assert!(p.z.abs() < 1e-12, "z = {}", p.z);
    }
    assert!((out.area() - 100.0).abs() < 1e-9, "area {}", out.area());
    let on_boundary = |p: &Point3| p.x == 0.0 || p.x == 10.0 || p.y == 0.0 || p.y == 10.0;
    assert_eq!(out.positions().iter().filter(|p| on_boundary(p)).count(), 40);
    for t in 0..out.n_triangles() {
        assert!(out.face_normal_scaled(t).z > 0.0);
    }
    assert!(out.n_triangles() > 2 * g.n_triangles());
}

#[test]
fn invalid_lengths_are_errors() {
    let g = grid(2, 1.0);
    let bad = RemeshOptions {
        edge_length: EdgeLength::Uniform(0.0),
        iterations: 1,
        boundary: BoundaryPolicy::Locked,
    };
    assert!(remesh(&g, &bad).is_err());
    let bad = RemeshOptions {
        edge_length: EdgeLength::Adaptive { min_mm: 2.0, max_mm: 1.0, max_deviation_mm: 0.1 },
        iterations: 1,
        boundary: BoundaryPolicy::Locked,
    };
    assert!(remesh(&g, &bad).is_err());
}
