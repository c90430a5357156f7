//! Quadric decimation against closed forms and invariants: an icosphere stays a closed 2-manifold
//! of genus 0 with no flipped triangle, reaches the exact target count and keeps the sphere's
//! volume; a flat grid decimates to an exactly planar mesh of the same area; the result does not
//! depend on the number of threads.

use jawcad_core::Point3;
use jawcad_mesh::decimate::{decimate, DecimateOptions, DecimateTarget};
use jawcad_mesh::smooth::BoundaryPolicy;
use jawcad_mesh::TriMesh;
use std::collections::HashMap;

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

#[test]
fn icosphere_decimates_to_exact_count_closed_manifold_unflipped() {
    let r = 10.0;
    let input = icosphere(r, 5); // 20480 triangles
    assert_eq!(input.n_triangles(), 20480);
    let (out, rep) = decimate(&input, &DecimateOptions::to_triangles(2000)).unwrap();
    assert_eq!(out.n_triangles(), 2000);
    assert_eq!(rep.triangles_out, 2000);
    assert!(rep.target_reached);
    assert_eq!(rep.collapses, (20480 - 2000) / 2);
    // Genus 0: V - E + F = 2.
    assert_eq!(assert_closed_manifold(&out), 2);
    // No flipped triangle: each normal points away from the centre (the sphere's normal at the
    // centroid), and no vertex leaves the sphere by more than a small fraction of r.
    for t in 0..out.n_triangles() {
        let [a, b, c] = out.triangle(t);
        let n = (b - a).cross(&(c - a)).normalize();
        let centroid = (a.coords + b.coords + c.coords) / 3.0;
        assert!(n.dot(&centroid.normalize()) > 0.5, "triangle {t} is flipped or folded");
    }
    for p in out.positions() {
        assert!((p.coords.norm() - r).abs() < 0.02 * r, "vertex off the sphere: |p| = {}", p.coords.norm());
    }
    // Volume within 2 % of 4/3 π r³ (a 2000-triangle polyhedron inscribed in the sphere loses
    // about 0.3 %; quadric placement keeps it close).
    let v = out.signed_volume();
    let exact = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    assert!((v - exact).abs() < 0.02 * exact, "volume {v} vs {exact}");
}

#[test]
fn ratio_target_and_option_errors() {
    let input = icosphere(5.0, 3); // 1280 triangles
    let (out, _) = decimate(&input, &DecimateOptions::to_ratio(0.25)).unwrap();
    assert_eq!(out.n_triangles(), 320);
    assert!(decimate(&input, &DecimateOptions::to_ratio(0.0)).is_err());
    assert!(decimate(&input, &DecimateOptions::to_ratio(f64::NAN)).is_err());
    let bad = DecimateOptions { max_normal_change_deg: 120.0, ..DecimateOptions::to_triangles(10) };
    assert!(decimate(&input, &bad).is_err());
    // A tetrahedron cannot be decimated without losing closedness: nothing happens.
    let tet = jawcad_mesh::primitives::unit_tetrahedron();
    let (out, rep) = decimate(&tet, &DecimateOptions::to_triangles(0)).unwrap();
    assert_eq!(out.n_triangles(), 4);
    assert!(!rep.target_reached);
}

#[test]
fn max_error_stops_on_sphere_but_not_on_plane() {
    let sphere = icosphere(10.0, 3);
    let opts = DecimateOptions { max_error_mm: Some(1e-9), ..DecimateOptions::to_triangles(10) };
    let (out, rep) = decimate(&sphere, &opts).unwrap();
    assert_eq!(out.n_triangles(), sphere.n_triangles());
    assert_eq!(rep.collapses, 0);
    // On a plane the interior collapses cost nothing: only the boundary (locked) remains.
    let g = grid(10, 1.0);
    let (out, _) = decimate(&g, &opts).unwrap();
    assert!(out.n_triangles() < g.n_triangles() / 2, "{} triangles left", out.n_triangles());
}

#[test]
fn flat_grid_decimates_exactly_planar_with_locked_boundary() {
    let g = grid(20, 1.0);
    let (out, rep) = decimate(&g, &DecimateOptions::to_triangles(0)).unwrap();
    // Planar and same area, exactly (up to round-off of the area sum).
    for p in out.positions() {
        assert_eq!(p.z, 0.0);
    }
    assert!((out.area() - 400.0).abs() < 1e-9, "area {}", out.area());
    // Every boundary vertex of the input is still there, unmoved; no interior vertex is left
    // (an n-gon with 80 boundary vertices needs 78 triangles).
    let on_boundary = |p: &Point3| p.x == 0.0 || p.x == 20.0 || p.y == 0.0 || p.y == 20.0;
    assert_eq!(out.positions().iter().filter(|p| on_boundary(p)).count(), 80);
    assert_eq!(out.n_vertices(), 80, "{rep:?}");
    assert_eq!(out.n_triangles(), 78);
    for t in 0..out.n_triangles() {
        assert!(out.face_normal_scaled(t).z > 0.0, "triangle {t} flipped");
    }
}

#[test]
fn flat_grid_with_preserved_boundary_reaches_two_triangles() {
    let g = grid(8, 1.0);
    let opts = DecimateOptions {
        target: DecimateTarget::Triangles(2),
        boundary: BoundaryPolicy::Preserve,
        ..DecimateOptions::to_triangles(2)
    };
    let (out, _) = decimate(&g, &opts).unwrap();
    assert_eq!(out.n_triangles(), 2);
    assert!((out.area() - 64.0).abs() < 1e-9, "area {}", out.area());
    // The four corners survive (to round-off of the quadric solve: 1e-12 mm).
    let corners: Vec<(f64, f64)> = out.positions().iter().map(|p| (p.x, p.y)).collect();
    assert_eq!(corners.len(), 4);
    for e in [(0.0, 0.0), (0.0, 8.0), (8.0, 0.0), (8.0, 8.0)] {
        let found = corners.iter().any(|c| (c.0 - e.0).abs() < 1e-12 && (c.1 - e.1).abs() < 1e-12);
        assert!(found, "corner {e:?} missing from {corners:?}");
    }
    for p in out.positions() {
        assert_eq!(p.z, 0.0);
    }
}

#[test]
fn result_is_independent_of_thread_count() {
    let input = icosphere(10.0, 5);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| decimate(&input, &DecimateOptions::to_triangles(1000)).unwrap().0)
    };
    assert_eq!(run(1), run(3));
}

/// Boundary vertices (on an edge used once) of `m`, as exact coordinate triples.
fn boundary_points(m: &TriMesh) -> Vec<[u64; 3]> {
    let mut count: HashMap<(u32, u32), u32> = HashMap::new();
    for t in m.triangles() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    let mut v: Vec<[u64; 3]> = count
        .iter()
        .filter(|(_, &c)| c == 1)
        .flat_map(|(&(a, b), _)| [a, b])
        .map(|i| {
            let p = m.positions()[i as usize];
            [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]
        })
        .collect();
    v.sort_unstable();
    v.dedup();
    v
}

#[test]
fn open_hemisphere_keeps_locked_boundary_exactly() {
    let r = 10.0;
    let s = icosphere(r, 4);
    let keep: Vec<[u32; 3]> = s
        .triangles()
        .iter()
        .copied()
        .filter(|t| t.iter().map(|&i| s.positions()[i as usize].z).sum::<f64>() > 0.0)
        .collect();
    let mut h = TriMesh::new(s.positions().to_vec(), keep).unwrap();
    h.remove_unreferenced_vertices();
    let b_in = boundary_points(&h);
    assert!(b_in.len() > 40);
    let (out, rep) = decimate(&h, &DecimateOptions::to_ratio(0.2)).unwrap();
    assert!(rep.target_reached, "{rep:?}");
    assert_eq!(boundary_points(&out), b_in, "the locked boundary changed");
    for t in 0..out.n_triangles() {
        let [a, b, c] = out.triangle(t);
        let n = (b - a).cross(&(c - a)).normalize();
        let centroid = (a.coords + b.coords + c.coords) / 3.0;
        assert!(n.dot(&centroid.normalize()) > 0.5, "triangle {t} flipped");
    }
}

#[test]
fn nonmanifold_vertex_is_kept_and_the_rest_decimated() {
    // Two spheres of radius 5 touching at one shared vertex (a pinch): the pinch vertex is
    // non-manifold and must stay where it is; both spheres stay closed.
    let a = icosphere(5.0, 3);
    let top = a.positions().iter().enumerate().max_by(|x, y| x.1.z.total_cmp(&y.1.z)).map(|x| x.0).unwrap();
    let bottom =
        a.positions().iter().enumerate().min_by(|x, y| x.1.z.total_cmp(&y.1.z)).map(|x| x.0).unwrap();
    let shift = a.positions()[top].z - a.positions()[bottom].z;
    let n = a.n_vertices() as u32;
    let mut pos = a.positions().to_vec();
    pos.extend(a.positions().iter().map(|p| Point3::new(p.x, p.y, p.z + shift)));
    let mut tris = a.triangles().to_vec();
    tris.extend(
        a.triangles().iter().map(|t| t.map(|i| if i as usize == bottom { top as u32 } else { i + n })),
    );
    let mut m = TriMesh::new(pos, tris).unwrap();
    m.remove_unreferenced_vertices();
    let pinch = Point3::new(0.0, 0.0, 5.0);
    assert!(m.positions().iter().any(|p| (p - pinch).norm() < 1e-12));
    let (out, rep) = decimate(&m, &DecimateOptions::to_triangles(400)).unwrap();
    assert_eq!(rep.nonmanifold_vertices, 1);
    assert_eq!(out.n_triangles(), 400);
    assert!(out.positions().iter().any(|p| (p - pinch).norm() < 1e-12), "pinch vertex moved");
    // Closed: every directed edge has its reverse.
    let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
    for t in out.triangles() {
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    for (&(a, b), &c) in &directed {
        assert_eq!(c, 1);
        assert_eq!(directed.get(&(b, a)), Some(&1));
    }
}
