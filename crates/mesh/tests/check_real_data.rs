//! `check` on the public real data against trimesh 5.2.4, recorded with
//! `.venv/bin/python tools/reference/check_trimesh.py` (run from the repo root; the figures below
//! are its output, after trimesh's exact vertex merge). Skips with a message when the data is absent.

mod check_util;

use jawcad_core::Point3;
use jawcad_mesh::check::{check, CheckOptions, SelfIntersectionMode};
use jawcad_mesh::repair::{repair, OrientMode, RepairOptions, WeldMode};
use jawcad_mesh::TriMesh;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data");

/// Minimal OBJ reader for the test: `v x y z` and `f a b c` (with optional `/vt/vn` parts).
fn read_obj(path: &str) -> Option<TriMesh> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut p = Vec::new();
    let mut t = Vec::new();
    for line in text.lines() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let c: Vec<f64> = it.take(3).map(|s| s.parse().unwrap()).collect();
                p.push(Point3::new(c[0], c[1], c[2]));
            }
            Some("f") => {
                let idx: Vec<u32> =
                    it.map(|s| s.split('/').next().unwrap().parse::<u32>().unwrap() - 1).collect();
                for k in 1..idx.len() - 1 {
                    t.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            _ => {}
        }
    }
    Some(TriMesh::new(p, t).unwrap())
}

/// Minimal binary STL reader for the test (f32 coordinates widened to f64, one vertex per corner).
fn read_stl(path: &str) -> Option<TriMesh> {
    let b = std::fs::read(path).ok()?;
    let n = u32::from_le_bytes(b[80..84].try_into().unwrap()) as usize;
    let f = |o: usize| f32::from_le_bytes(b[o..o + 4].try_into().unwrap()) as f64;
    let mut p = Vec::with_capacity(3 * n);
    for i in 0..n {
        let o = 84 + 50 * i + 12;
        for k in 0..3 {
            p.push(Point3::new(f(o + 12 * k), f(o + 12 * k + 4), f(o + 12 * k + 8)));
        }
    }
    let t = (0..n as u32).map(|i| [3 * i, 3 * i + 1, 3 * i + 2]).collect();
    Some(TriMesh::new(p, t).unwrap())
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn opts() -> CheckOptions {
    CheckOptions { max_intersection_pairs: 5, self_intersections: SelfIntersectionMode::Skip }
}

#[test]
fn jaw_smooth_matches_trimesh() {
    let path = format!("{DATA}/mandible/artisynth_dynjaw/jaw_smooth.obj");
    let Some(m) = read_obj(&path) else {
        println!("skipped: {path} not found");
        return;
    };
    let r = check(&m, &opts());
    // SOURCES.md: 20,882 vertices, 41,760 triangles, watertight, one piece.
    assert_eq!((r.n_vertices, r.n_triangles, r.n_edges), (20882, 41760, 62640));
    assert!(r.closed && r.edge_manifold && r.vertex_manifold && r.consistently_oriented);
    assert_eq!((r.components, r.euler_characteristic, r.genus, r.outward), (1, 2, Some(0), Some(true)));
    assert!(rel(r.area_mm2, 18577.786577276165) < 1e-12);
    assert!(rel(r.signed_volume_mm3, 57635.0741934129) < 1e-12);
    let e = r.bounding_box.unwrap().extent;
    for (a, b) in e.iter().zip([117.7454, 87.2034, 76.868797]) {
        assert!((a - b).abs() < 1e-9);
    }
    assert!(rel(r.edge_length.min, 0.1055715577463934) < 1e-12);
    assert!(rel(r.edge_length.max, 6.359682487829324) < 1e-12);
    assert!(rel(r.edge_length.mean, 1.1337281457315784) < 1e-12);
    // trimesh uses arccos of the dot product; jawcad atan2 (more accurate for small angles).
    assert!((r.angle_deg.min - 1.2264302427638034).abs() < 1e-9);
    assert!((r.angle_deg.max - 177.00933346727797).abs() < 1e-9);
    assert!((r.angle_deg.mean - 60.0).abs() < 1e-9);
    // A valid, outward, closed manifold: repair changes nothing.
    let (out, rep) = repair(&m, &RepairOptions::default()).unwrap();
    assert_eq!(out, m);
    assert_eq!((rep.vertices_welded, rep.triangles_reoriented, rep.components_turned_outward), (0, 0, 0));
}

#[test]
fn postcan_matches_trimesh() {
    let path = format!("{DATA}/mandible/artisynth_dynjaw/postcan.obj");
    let Some(m) = read_obj(&path) else {
        println!("skipped: {path} not found");
        return;
    };
    let r = check(&m, &opts());
    // The file has 3 vertices no face uses; trimesh's loader drops them (14,852 vertices).
    assert_eq!((r.n_vertices, r.unreferenced_vertices, r.n_triangles, r.n_edges), (14855, 3, 29700, 44550));
    assert_eq!((r.components, r.euler_characteristic, r.genus, r.outward), (1, 2, Some(0), Some(true)));
    assert!(rel(r.area_mm2, 11321.339569809505) < 1e-12);
    assert!(rel(r.signed_volume_mm3, 34180.93352979974) < 1e-12);
    assert!(rel(r.edge_length.mean, 0.9625805165000786) < 1e-12);
    assert!((r.angle_deg.min - 0.1820019579479247).abs() < 1e-9);
}

#[test]
fn lower_cast_stl_welds_to_trimesh_topology() {
    let path = format!("{DATA}/dental/artisynth_badin_casts/lowerteeth_mm_derived.stl");
    let Some(s) = read_stl(&path) else {
        println!("skipped: {path} not found");
        return;
    };
    assert_eq!((s.n_vertices(), s.n_triangles()), (79446, 26482));
    let weld_only = RepairOptions { weld: WeldMode::Exact, orient: OrientMode::Keep, ..Default::default() };
    let (m, rep) = repair(&s, &weld_only).unwrap();
    assert_eq!(rep.vertices_welded, 79446 - 13288);
    let r = check(&m, &opts());
    assert_eq!((r.n_vertices, r.n_edges, r.components, r.euler_characteristic), (13288, 39778, 4, -8));
    assert!(!r.closed && r.consistently_oriented);
    assert!(rel(r.area_mm2, 12921.511468305438) < 1e-12);
    assert!(rel(r.edge_length.mean, 1.1655203579093367) < 1e-12);
    println!("{r}");
}

#[test]
fn lower_cast_repair_fills_small_holes_and_keeps_the_base_open() {
    let path = format!("{DATA}/dental/artisynth_badin_casts/lowerteeth_mm_derived.stl");
    let Some(s) = read_stl(&path) else {
        println!("skipped: {path} not found");
        return;
    };
    let o = RepairOptions { min_component_triangles: 10, max_hole_diameter_mm: 5.0, ..Default::default() };
    let (m, rep) = repair(&s, &o).unwrap();
    // 3 loose pieces of 6, 3 and 1 triangles go. Of the 13 small holes of the main piece
    // (0.9–1.7 mm), 11 are filled; at 2 (5 and 7 boundary vertices) the scan's rim is crumpled so
    // that every triangulation would cut the surrounding surface, and they stay open.
    assert_eq!((rep.components_removed, rep.component_triangles_removed), (3, 10));
    assert_eq!((rep.holes_filled.len(), rep.holes_left_open.len()), (11, 2));
    assert!(rep.holes_filled.iter().all(|h| h.diameter_mm < 2.0));
    assert!(rep.holes_left_open.iter().all(|h| h.reason.contains("cutting the surrounding surface")));
    let si = CheckOptions { max_intersection_pairs: 5, self_intersections: SelfIntersectionMode::Check };
    let r = check(&m, &si);
    assert!(r.edge_manifold && r.vertex_manifold && r.consistently_oriented, "{r}");
    assert_eq!((r.components, r.boundary_loops), (1, 2));
    assert_eq!(r.genus, Some(0));
    // Filling adds area only where there were holes: under 0.1 % of the total.
    assert!(r.area_mm2 > 12920.692 && r.area_mm2 < 12920.692 * 1.001, "{}", r.area_mm2);
    // The patches cut nothing: the scan's own self-intersections are all there is.
    let unfilled = RepairOptions { max_hole_diameter_mm: 0.0, ..o.clone() };
    let (base, _) = repair(&s, &unfilled).unwrap();
    let base_si = check(&base, &si).self_intersections.unwrap().count;
    assert_eq!(r.self_intersections.unwrap().count, base_si);
}
