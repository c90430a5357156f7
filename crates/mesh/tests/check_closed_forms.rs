//! `check` against closed forms: cube, octahedron, torus, open sphere, and hand-built defects.

mod check_util;

use check_util::*;
use jawcad_core::Point3;
use jawcad_mesh::check::{check, CheckOptions, CheckReport, SelfIntersectionMode};
use jawcad_mesh::TriMesh;

fn run(m: &TriMesh) -> CheckReport {
    check(m, &CheckOptions { max_intersection_pairs: 5, self_intersections: SelfIntersectionMode::Skip })
}

#[test]
fn cube_is_a_valid_genus_zero_solid_with_exact_figures() {
    let a = 2.0;
    let r = run(&cube(a));
    assert_eq!((r.n_vertices, r.n_triangles, r.n_edges), (8, 12, 18));
    assert!(r.closed && r.edge_manifold && r.vertex_manifold && r.consistently_oriented);
    assert_eq!(r.outward, Some(true));
    assert_eq!(r.genus, Some(0));
    assert_eq!(r.euler_characteristic, 2);
    assert_eq!(r.components, 1);
    assert_eq!(
        (r.boundary_edges, r.boundary_loops, r.non_manifold_edges, r.non_manifold_vertices),
        (0, 0, 0, 0)
    );
    assert_eq!((r.degenerate_triangles, r.duplicate_triangles), (0, 0));
    // Volume a³ and area 6a², exact in binary floating point for a = 2.
    assert_eq!(r.signed_volume_mm3, 8.0);
    assert_eq!(r.area_mm2, 24.0);
    // 12 edges of length a and 6 face diagonals of length a√2.
    assert_eq!(r.edge_length.min, a);
    assert!((r.edge_length.max - a * 2f64.sqrt()).abs() < 1e-15);
    assert!((r.edge_length.mean - (12.0 * a + 6.0 * a * 2f64.sqrt()) / 18.0).abs() < 1e-14);
    // Right isosceles triangles: 45°, 45°, 90°; the mean of any triangle's angles is 60°.
    assert!((r.angle_deg.min - 45.0).abs() < 1e-12);
    assert!((r.angle_deg.max - 90.0).abs() < 1e-12);
    assert!((r.angle_deg.mean - 60.0).abs() < 1e-12);
    assert_eq!(r.angle_deg.count, 36);
    let b = r.bounding_box.unwrap();
    assert_eq!((b.min, b.max, b.extent), ([0.0; 3], [a; 3], [a; 3]));
    assert!(r.is_valid_solid());
    let text = r.to_string();
    assert!(text.contains("verdict: VALID SOLID"), "{text}");
}

#[test]
fn octahedron_angles_are_all_sixty_degrees() {
    let r0 = 1.5;
    let r = run(&octahedron(r0));
    assert_eq!((r.n_edges, r.genus, r.euler_characteristic), (12, Some(0), 2));
    assert!((r.angle_deg.min - 60.0).abs() < 1e-12 && (r.angle_deg.max - 60.0).abs() < 1e-12);
    assert!((r.edge_length.min - r0 * 2f64.sqrt()).abs() < 1e-14);
    assert!((r.edge_length.max - r0 * 2f64.sqrt()).abs() < 1e-14);
    // Volume 4/3 r³, area 8 equilateral triangles of side r√2: 4√3 r².
    assert!((r.signed_volume_mm3 - 4.0 / 3.0 * r0.powi(3)).abs() < 1e-13);
    assert!((r.area_mm2 - 4.0 * 3f64.sqrt() * r0 * r0).abs() < 1e-13);
    assert!(r.is_valid_solid());
}

#[test]
fn torus_has_genus_one_and_euler_characteristic_zero() {
    let (n, m) = (48, 24);
    let r = run(&torus(10.0, 3.0, n, m));
    assert_eq!(r.n_edges as u32, 3 * n * m);
    assert_eq!(r.euler_characteristic, 0);
    assert_eq!(r.genus, Some(1));
    assert!(r.closed && r.vertex_manifold && r.consistently_oriented);
    assert_eq!(r.outward, Some(true));
    // Pappus: 2π² R r² = 1776.53 mm³; the inscribed polyhedron is slightly smaller.
    let exact = 2.0 * std::f64::consts::PI.powi(2) * 10.0 * 9.0;
    assert!(r.signed_volume_mm3 < exact && r.signed_volume_mm3 > 0.98 * exact, "{}", r.signed_volume_mm3);
}

#[test]
fn inverted_cube_is_detected_as_inward() {
    let r = run(&inverted(&cube(2.0)));
    assert!(r.closed && r.consistently_oriented);
    assert_eq!(r.outward, Some(false));
    assert_eq!(r.signed_volume_mm3, -8.0);
    assert!(!r.is_valid_solid());
    assert!(r.to_string().contains("inward-facing"));
}

#[test]
fn duplicates_and_degenerates_are_counted_exactly() {
    let c = cube(1.0);
    let mut p = c.positions().to_vec();
    p.push(Point3::new(0.5, 0.0, 0.0)); // vertex 8: midpoint of edge 0-1
    let mut t = c.triangles().to_vec();
    t.push(t[0]); // exact duplicate
    t.push([t[1][0], t[1][2], t[1][1]]); // reversed duplicate
    t.push([0, 0, 1]); // repeated index
    t.push([0, 8, 1]); // collinear, zero area
    let r = run(&TriMesh::new(p, t).unwrap());
    assert_eq!(r.duplicate_triangles, 2);
    assert_eq!(r.degenerate_triangles, 2);
    assert_eq!(r.index_degenerate_triangles, 1);
    assert!(!r.is_valid_solid());
}

#[test]
fn two_tetrahedra_touching_at_a_vertex_make_one_non_manifold_vertex() {
    let p = vec![
        Point3::new(0.0, 0.0, 0.0),
        Point3::new(1.0, 0.0, 0.0),
        Point3::new(0.0, 1.0, 0.0),
        Point3::new(0.0, 0.0, 1.0),
        Point3::new(-1.0, 0.0, 0.0),
        Point3::new(0.0, -1.0, 0.0),
        Point3::new(0.0, 0.0, -1.0),
    ];
    let t = vec![
        [0, 2, 1],
        [0, 1, 3],
        [0, 3, 2],
        [1, 2, 3], // first, outward
        [0, 4, 5],
        [0, 6, 4],
        [0, 5, 6],
        [4, 6, 5], // point reflection of the first, re-oriented
    ];
    let r = run(&TriMesh::new(p, t).unwrap());
    assert_eq!(r.components, 2);
    assert_eq!(r.non_manifold_vertices, 1);
    assert!(r.edge_manifold && r.closed && !r.vertex_manifold);
    // Each piece on its own is a sphere.
    assert_eq!(r.genus, Some(0));
    assert_eq!(r.outward, Some(true));
    assert!(!r.is_valid_solid());
}

#[test]
fn three_triangles_on_one_edge_make_a_non_manifold_edge() {
    let p = vec![
        Point3::new(0.0, 0.0, 0.0),
        Point3::new(0.0, 0.0, 1.0),
        Point3::new(1.0, 0.0, 0.0),
        Point3::new(0.0, 1.0, 0.0),
        Point3::new(-1.0, -1.0, 0.0),
    ];
    let m = TriMesh::new(p, vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]]).unwrap();
    let r = run(&m);
    assert_eq!(r.non_manifold_edges, 1);
    assert!(!r.edge_manifold);
    assert_eq!(r.genus, None);
    assert_eq!(r.outward, None);
    assert_eq!(r.boundary_edges, 6);
}

#[test]
fn sphere_with_a_cap_removed_is_open_with_one_loop_and_genus_zero() {
    let (rad, n_lat, n_lon) = (10.0, 16, 32);
    let mut m = uv_sphere(rad, n_lat, n_lon);
    let full = run(&m);
    assert!(full.is_valid_solid() && full.genus == Some(0));
    remove_north_cap(&mut m, rad, n_lat, 3);
    let r = run(&m);
    assert!(!r.closed);
    assert_eq!(r.boundary_loops, 1);
    assert_eq!(r.boundary_edges, n_lon as usize);
    // χ = 1 for a disc; g = (2 − χ − b) / 2 = 0.
    assert_eq!(r.euler_characteristic, 1);
    assert_eq!(r.genus, Some(0));
    assert_eq!(r.outward, None);
    assert!(r.to_string().contains("NOT A VALID SOLID"));
}

#[test]
fn two_disjoint_cubes_are_two_components() {
    let mut m = cube(1.0);
    m.append(&cube_at(1.0, [3.0, 0.0, 0.0]));
    let r = run(&m);
    assert_eq!(r.components, 2);
    assert_eq!(r.genus, Some(0));
    assert_eq!(r.euler_characteristic, 4);
    assert!((r.signed_volume_mm3 - 2.0).abs() < 1e-12);
    assert_eq!(r.component_reports.len(), 2);
    assert_eq!(r.component_reports[1].triangles, 12);
    assert!(r.is_valid_solid());
}

#[test]
fn unreferenced_vertices_are_counted_and_empty_mesh_is_not_a_solid() {
    let mut p = cube(1.0).positions().to_vec();
    p.push(Point3::new(5.0, 5.0, 5.0));
    let m = TriMesh::new(p, cube(1.0).triangles().to_vec()).unwrap();
    assert_eq!(run(&m).unreferenced_vertices, 1);
    let e = run(&TriMesh::default());
    assert!(!e.is_valid_solid() && !e.closed && e.genus.is_none());
}

#[test]
fn interpenetrating_cubes_self_intersect_and_a_single_cube_does_not() {
    let opts = CheckOptions { max_intersection_pairs: 3, self_intersections: SelfIntersectionMode::Check };
    let one = check(&cube(1.0), &opts);
    assert_eq!(one.self_intersections.as_ref().map(|s| s.count), Some(0));
    assert!(one.is_valid_solid());
    let mut m = cube(1.0);
    m.append(&cube_at(1.0, [0.5, 0.5, 0.5]));
    let r = check(&m, &opts);
    let si = r.self_intersections.clone().unwrap();
    assert!(si.count > 0);
    assert_eq!(si.first_pairs.len(), 3.min(si.count));
    // Each component is a valid cube; only the intersections pairs triangles of both.
    assert!(si.first_pairs.iter().all(|&(a, b)| a < 12 && b >= 12));
    assert!(r.closed && r.vertex_manifold && r.outward == Some(true));
    assert!(!r.is_valid_solid());
    assert!(r.to_string().contains("self-intersecting"));
}
