//! `repair` against closed forms: welding, orientation, defects, small pieces and hole filling.

mod check_util;

use check_util::*;
use jawcad_core::Point3;
use jawcad_mesh::check::{check, CheckOptions, CheckReport, SelfIntersectionMode};
use jawcad_mesh::holefill::{fill_hole, Fairing, HoleFillOptions};
use jawcad_mesh::repair::{repair, OrientMode, RepairOptions, WeldMode};
use jawcad_mesh::topology::EdgeTopology;
use jawcad_mesh::{MeshError, TriMesh};
use std::f64::consts::PI;

fn run(m: &TriMesh) -> CheckReport {
    check(m, &CheckOptions { max_intersection_pairs: 5, self_intersections: SelfIntersectionMode::Skip })
}

#[test]
fn stl_soup_cube_welds_exactly_to_eight_vertices() {
    let s = soup(&cube(2.0));
    assert_eq!(s.n_vertices(), 36);
    assert!(!run(&s).closed);
    let (m, rep) = repair(&s, &RepairOptions::default()).unwrap();
    assert_eq!(m.n_vertices(), 8);
    assert_eq!(rep.vertices_welded, 28);
    let r = run(&m);
    assert!(r.is_valid_solid(), "{r}");
    assert_eq!(r.signed_volume_mm3, 8.0);
}

#[test]
fn tolerance_weld_merges_jittered_copies_and_exact_weld_does_not() {
    let mut s = soup(&cube(2.0));
    // Move every copy of a corner by a different amount under 1e-4 mm.
    for (i, p) in s.positions_mut().iter_mut().enumerate() {
        p.x += 1e-5 * (i % 7) as f64;
        p.y -= 1e-5 * (i % 5) as f64;
    }
    let (exact, _) = repair(&s, &RepairOptions::default()).unwrap();
    assert!(exact.n_vertices() > 8);
    let opts = RepairOptions { weld: WeldMode::Tolerance(1e-3), ..Default::default() };
    let (m, rep) = repair(&s, &opts).unwrap();
    assert_eq!((m.n_vertices(), rep.vertices_welded), (8, 28));
    let r = run(&m);
    assert!(r.closed && r.outward == Some(true));
    assert!((r.signed_volume_mm3 - 8.0).abs() < 1e-3);
    // Below the 1 nm floor the tolerance is refused with an error, not a panic.
    let bad = RepairOptions { weld: WeldMode::Tolerance(1e-9), ..Default::default() };
    assert!(matches!(repair(&s, &bad), Err(MeshError::Unsupported(_))));
}

#[test]
fn inverted_cube_is_repaired_to_positive_volume() {
    let (m, rep) = repair(&inverted(&cube(2.0)), &RepairOptions::default()).unwrap();
    assert_eq!(rep.components_turned_outward, 1);
    let r = run(&m);
    assert_eq!(r.signed_volume_mm3, 8.0);
    assert!(r.is_valid_solid());
}

#[test]
fn a_few_flipped_triangles_are_reoriented_by_the_majority() {
    let c = cube(1.0);
    let t: Vec<[u32; 3]> = c
        .triangles()
        .iter()
        .enumerate()
        .map(|(i, t)| if i % 4 == 1 { [t[0], t[2], t[1]] } else { *t })
        .collect();
    let m = TriMesh::new(c.positions().to_vec(), t).unwrap();
    assert!(!run(&m).consistently_oriented);
    let (out, rep) = repair(&m, &RepairOptions::default()).unwrap();
    assert_eq!(rep.triangles_reoriented, 3);
    assert_eq!(rep.components_turned_outward, 0);
    assert_eq!(out.triangles(), c.triangles());
}

#[test]
fn duplicates_and_degenerates_are_removed_and_counted() {
    let c = cube(1.0);
    let mut p = c.positions().to_vec();
    p.push(Point3::new(0.0, 0.0, 0.0)); // vertex 8: exact copy of vertex 0
    let mut t = c.triangles().to_vec();
    t.push(t[0]);
    t.push([t[1][0], t[1][2], t[1][1]]);
    t.push([8, 0, 1]); // repeated index once welded
    t.push([3, 3, 3]);
    let (m, rep) = repair(&TriMesh::new(p, t).unwrap(), &RepairOptions::default()).unwrap();
    assert_eq!(rep.vertices_welded, 1);
    assert_eq!(rep.index_degenerate_removed, 2);
    assert_eq!(rep.duplicates_removed, 2);
    assert_eq!(m.n_triangles(), 12);
    assert!(run(&m).is_valid_solid());
}

#[test]
fn collinear_cap_triangle_is_flipped_away_keeping_the_cube_closed() {
    // Split cube triangle [0, 1, 4] (face y = 0) at the midpoint m of edge 0-1 into [0, m, 4] and
    // [m, 1, 4], and close the slit with the zero-area triangle [m, 0, 1], whose edge 0-1 is shared
    // with the z = 0 face triangle [0, 2, 1].
    let c = cube(1.0);
    let mut p = c.positions().to_vec();
    p.push(Point3::new(0.5, 0.0, 0.0));
    let mut t: Vec<[u32; 3]> = c.triangles().iter().copied().filter(|t| *t != [0, 1, 4]).collect();
    t.extend([[0, 8, 4], [8, 1, 4], [8, 0, 1]]);
    let m = TriMesh::new(p, t).unwrap();
    let before = run(&m);
    assert!(before.closed && before.degenerate_triangles == 1 && !before.is_valid_solid());
    let (out, rep) = repair(&m, &RepairOptions::default()).unwrap();
    assert_eq!((rep.degenerate_flipped, rep.degenerate_removed), (1, 0));
    let r = run(&out);
    assert!(r.is_valid_solid(), "{r}");
    assert_eq!(r.n_triangles, 14);
    assert!((r.signed_volume_mm3 - 1.0).abs() < 1e-15);
    assert!((r.area_mm2 - 6.0).abs() < 1e-14);
}

#[test]
fn tiny_piece_of_a_soup_is_removed_by_count_and_by_area() {
    let mut m = cube(2.0);
    let mut tiny = octahedron(0.05);
    tiny.transform(&jawcad_core::Isometry3::translation(10.0, 0.0, 0.0));
    m.append(&tiny);
    let by_count = RepairOptions { min_component_triangles: 10, ..Default::default() };
    let (out, rep) = repair(&m, &by_count).unwrap();
    assert_eq!((rep.components_removed, rep.component_triangles_removed), (1, 8));
    assert_eq!((out.n_vertices(), out.n_triangles()), (8, 12));
    // The octahedron's area is 4√3 · 0.05² = 0.0173 mm².
    let by_area = RepairOptions { min_component_area_mm2: 0.02, ..Default::default() };
    let (out, rep) = repair(&m, &by_area).unwrap();
    assert_eq!(rep.components_removed, 1);
    assert_eq!(out.n_triangles(), 12);
    let keep = RepairOptions { min_component_area_mm2: 0.017, ..Default::default() };
    assert_eq!(repair(&m, &keep).unwrap().1.components_removed, 0);
}

const R: f64 = 10.0;
const N_LAT: u32 = 32;
const N_LON: u32 = 64;

/// Ring k's polar angle.
fn theta(k: u32) -> f64 {
    PI * k as f64 / N_LAT as f64
}

#[test]
fn sphere_cap_hole_is_filled_above_its_diameter_and_left_below() {
    let k = 6;
    let th = theta(k);
    let diameter = 2.0 * R * th.sin(); // 11.11 mm: ring k has opposite vertices (N_LON even)
    let mut m = uv_sphere(R, N_LAT, N_LON);
    remove_north_cap(&mut m, R, N_LAT, k);
    let area_open = m.area();

    let below = RepairOptions { max_hole_diameter_mm: diameter - 0.01, ..Default::default() };
    let (out, rep) = repair(&m, &below).unwrap();
    assert!(rep.holes_filled.is_empty());
    assert_eq!(rep.holes_left_open.len(), 1);
    assert!((rep.holes_left_open[0].diameter_mm - diameter).abs() < 1e-12);
    assert_eq!(out.n_triangles(), m.n_triangles());

    let above = RepairOptions { max_hole_diameter_mm: diameter + 0.01, ..Default::default() };
    let (out, rep) = repair(&m, &above).unwrap();
    assert_eq!(rep.holes_filled.len(), 1);
    let h = &rep.holes_filled[0];
    assert!((h.diameter_mm - diameter).abs() < 1e-12);
    assert_eq!(h.boundary_vertices, N_LON as usize);
    let r = run(&out);
    assert!(r.closed && r.edge_manifold && r.vertex_manifold && r.consistently_oriented, "{r}");
    assert_eq!(r.outward, Some(true));
    assert_eq!(r.genus, Some(0));
    // Analytic spherical cap area 2πR²(1 − cos θ) and flat disc area π (R sin θ)².
    let cap = 2.0 * PI * R * R * (1.0 - th.cos());
    let disc = PI * (R * th.sin()).powi(2);
    let patch = r.area_mm2 - area_open;
    assert!((patch - h.patch_area_mm2).abs() < 1e-9);
    // The thin-plate patch follows the sphere: area within 1 % of the cap (measured −0.34 %) and far
    // from the flat disc (−8.4 %); apex within 0.1 mm of the pole (measured 10.029 mm; the cap
    // height is 1.69 mm).
    assert!((patch / cap - 1.0).abs() < 0.01, "patch {patch} cap {cap} disc {disc}");
    let apex = out.positions()[m.n_vertices()..].iter().map(|p| p.z).fold(f64::MIN, f64::max);
    assert!((apex - R).abs() < 0.1, "apex {apex}");
    // Every new vertex lies within 0.1 mm of the sphere (measured 0.077 mm).
    let dev =
        out.positions()[m.n_vertices()..].iter().map(|p| (p.coords.norm() - R).abs()).fold(0.0, f64::max);
    assert!(dev < 0.1, "radial deviation {dev}");
    // Refined to the surrounding density: the sphere's edges near the ring are 0.545 mm (along the
    // ring) and 2R sin(π/64) = 0.98 mm (across); the patch's longest edge stays within Liepa's √2 of
    // the latter instead of spanning the 11 mm hole.
    let patch_tris = &out.triangles()[m.n_triangles()..];
    let longest = patch_tris
        .iter()
        .flat_map(|t| (0..3).map(move |i| (t[i], t[(i + 1) % 3])))
        .map(|(a, b)| (out.positions()[a as usize] - out.positions()[b as usize]).norm())
        .fold(0.0, f64::max);
    assert!(longest < 2.0 * 2.0 * R * (PI / 64.0).sin(), "longest patch edge {longest}");
}

#[test]
fn membrane_fairing_over_a_planar_ring_stays_flat() {
    let k = 6;
    let mut m = uv_sphere(R, N_LAT, N_LON);
    remove_north_cap(&mut m, R, N_LAT, k);
    let nv = m.n_vertices();
    let opts = RepairOptions {
        max_hole_diameter_mm: 20.0,
        hole_fill: HoleFillOptions { fairing: Fairing::Harmonic, ..Default::default() },
        ..Default::default()
    };
    let (out, rep) = repair(&m, &opts).unwrap();
    // A harmonic patch of a planar boundary is planar: the flat disc inscribed in ring k, whose
    // area is that of the regular 64-gon of circumradius R sin θ: ½ n ρ² sin(2π/n).
    let rho = R * theta(k).sin();
    let polygon = 0.5 * N_LON as f64 * rho * rho * (2.0 * PI / N_LON as f64).sin();
    assert!((rep.holes_filled[0].patch_area_mm2 - polygon).abs() < 1e-9 * polygon);
    let z = R * theta(k).cos();
    assert!(out.positions()[nv..].iter().all(|p| (p.z - z).abs() < 1e-9));
}

#[test]
fn small_hole_is_filled_and_wide_opening_is_left_open() {
    // A small cap at the north (diameter 2R sin(3π/32) = 5.56 mm) and a wide opening at the south
    // (diameter 2R sin(8π/32) · ... = 2R sin(π/4) = 14.14 mm): like a scan's open bottom.
    let mut m = uv_sphere(R, N_LAT, N_LON);
    remove_north_cap(&mut m, R, N_LAT, 3);
    remove_south_cap(&mut m, R, N_LAT, N_LAT - 8);
    let opts = RepairOptions { max_hole_diameter_mm: 10.0, ..Default::default() };
    let (out, rep) = repair(&m, &opts).unwrap();
    assert_eq!(rep.holes_filled.len(), 1);
    assert_eq!(rep.holes_left_open.len(), 1);
    assert!((rep.holes_filled[0].diameter_mm - 2.0 * R * theta(3).sin()).abs() < 1e-12);
    assert!((rep.holes_left_open[0].diameter_mm - 2.0 * R * theta(8).sin()).abs() < 1e-12);
    let r = run(&out);
    assert_eq!((r.boundary_loops, r.boundary_edges), (1, N_LON as usize));
    assert_eq!(r.genus, Some(0));
    assert!(r.consistently_oriented && r.vertex_manifold && r.edge_manifold);
}

#[test]
fn fill_hole_accepts_either_direction_and_rejects_non_boundaries() {
    let k = 4;
    let mut m = uv_sphere(R, N_LAT, N_LON);
    remove_north_cap(&mut m, R, N_LAT, k);
    let lp = EdgeTopology::new(&m).boundary_loops(&m).loops.remove(0);
    let rev: Vec<u32> = lp.iter().rev().copied().collect();
    let mut a = m.clone();
    let sa = fill_hole(&mut a, &lp, &HoleFillOptions::default()).unwrap();
    let mut b = m.clone();
    let sb = fill_hole(&mut b, &rev, &HoleFillOptions::default()).unwrap();
    assert_eq!(sa.boundary_vertices, N_LON as usize);
    assert!((sa.patch_area_mm2 - sb.patch_area_mm2).abs() < 1e-6 * sa.patch_area_mm2);
    for out in [&a, &b] {
        let r = run(out);
        assert!(r.closed && r.consistently_oriented && r.outward == Some(true), "{r}");
    }
    // Not a hole: a loop of interior vertices (ring k + 2).
    let mut c = m.clone();
    let ring: Vec<u32> = (0..c.n_vertices() as u32)
        .filter(|&v| (c.positions()[v as usize].z - R * theta(k + 2).cos()).abs() < 1e-9)
        .collect();
    assert_eq!(ring.len(), N_LON as usize);
    assert!(matches!(fill_hole(&mut c, &ring, &HoleFillOptions::default()), Err(MeshError::Unsupported(_))));
    assert!(matches!(
        fill_hole(&mut c, &lp[..2], &HoleFillOptions::default()),
        Err(MeshError::Unsupported(_))
    ));
    assert!(matches!(
        fill_hole(&mut c, &[0, 1, u32::MAX], &HoleFillOptions::default()),
        Err(MeshError::Unsupported(_))
    ));
    assert_eq!(c, m);
}

#[test]
fn orientation_keep_leaves_an_inverted_cube_inverted() {
    let inv = inverted(&cube(1.0));
    let (out, rep) = repair(&inv, &RepairOptions { orient: OrientMode::Keep, ..Default::default() }).unwrap();
    assert_eq!((rep.triangles_reoriented, rep.components_turned_outward), (0, 0));
    assert_eq!(out, inv);
}

#[test]
fn vertex_quality_and_face_labels_follow_their_vertices_and_triangles() {
    use jawcad_mesh::FaceLabels;
    let mut s = soup(&cube(2.0));
    // Quality = x coordinate, so after welding each vertex must still carry its own x.
    let q: Vec<f64> = s.positions().iter().map(|p| p.x).collect();
    s.set_vertex_quality(Some(q)).unwrap();
    // Label: 1 for the two z = 0 triangles, 0 elsewhere.
    let per_triangle = (0..12).map(|t| (t < 2) as u32).collect();
    s.set_face_labels(Some(FaceLabels { names: vec!["side".into(), "bottom".into()], per_triangle }))
        .unwrap();
    let (m, _) = repair(&s, &RepairOptions::default()).unwrap();
    let q = m.vertex_quality().unwrap();
    assert!(m.positions().iter().zip(q).all(|(p, &q)| p.x == q));
    let l = m.face_labels().unwrap();
    for t in 0..m.n_triangles() {
        let bottom = m.triangle(t).iter().all(|p| p.z == 0.0);
        assert_eq!(l.per_triangle[t] == 1, bottom);
    }
    // A filled hole's patch takes the label of the triangle beside it and the boundary's mean quality.
    let mut h = uv_sphere(R, N_LAT, N_LON);
    remove_north_cap(&mut h, R, N_LAT, 4);
    let zq: Vec<f64> = h.positions().iter().map(|p| p.z).collect();
    h.set_vertex_quality(Some(zq)).unwrap();
    let n = h.n_triangles();
    h.set_face_labels(Some(FaceLabels { names: vec!["bone".into()], per_triangle: vec![0; n] })).unwrap();
    let nv = h.n_vertices();
    let (out, rep) = repair(&h, &RepairOptions { max_hole_diameter_mm: 20.0, ..Default::default() }).unwrap();
    assert_eq!(rep.holes_filled.len(), 1);
    assert_eq!(out.face_labels().unwrap().per_triangle.len(), out.n_triangles());
    let ring_z = R * theta(4).cos();
    assert!(out.vertex_quality().unwrap()[nv..].iter().all(|&q| (q - ring_z).abs() < 1e-12));
}
