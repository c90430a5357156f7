//! Scan repair on the scan-like surface of the phantom lower arch (`jawcad_phantom::arch_scan`,
//! one boundary loop: its open bottom), damaged in known ways: a hole punched in a molar's occlusal
//! face, a bubble (a closed dimple) carved into another molar, and a loose fragment. The truth is
//! the undamaged surface: the repair must close the hole and the bubble back onto it, remove the
//! fragment and leave the open bottom as it was.

use jawcad_core::{Point3, Vector3};
use jawcad_dental::scan_repair::{repair_scan, ScanRepairOptions};
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::normals::angle_weighted_vertex_normals;
use jawcad_mesh::primitives::icosphere;
use jawcad_mesh::topology::EdgeTopology;
use jawcad_mesh::TriMesh;
use jawcad_phantom::arch_scan::{scan_surface, ScanOptions};
use jawcad_phantom::arches::{arches, ArchOptions, Jaw};

/// The scan vertex highest above (in z) a crown centre, within 1.5 mm of it in x-y.
fn crown_top(scan: &TriMesh, centre: &Point3) -> usize {
    let mut best = (f64::NEG_INFINITY, 0);
    for (i, p) in scan.positions().iter().enumerate() {
        let dxy = ((p.x - centre.x).powi(2) + (p.y - centre.y).powi(2)).sqrt();
        if dxy < 1.5 && p.z > best.0 {
            best = (p.z, i);
        }
    }
    best.1
}

#[test]
fn a_punched_hole_a_carved_bubble_and_a_fragment_are_repaired_and_the_bottom_is_left_open() {
    let o = ArchOptions { crown_subdivisions: 3, ..ArchOptions::default() };
    let pair = arches(&o).unwrap();
    let original = scan_surface(&pair.lower, Jaw::Lower, &ScanOptions { pitch_mm: 0.25 }).unwrap();
    let crown = |fdi: u8| pair.truth.crowns.iter().find(|c| c.fdi == fdi).unwrap().center;
    let topo = EdgeTopology::new(&original);
    let bottom = topo.boundary_loops(&original).loops;
    assert_eq!(bottom.len(), 1, "the phantom scan has one boundary loop");
    let bottom_pts: Vec<Point3> = bottom[0].iter().map(|&v| original.positions()[v as usize]).collect();

    let mut damaged = original.clone();
    // A bubble: a hemispherical pit of radius 0.5 mm (narrower than the 0.8 mm rolling ball) on
    // tooth 46.
    let br = 0.5;
    let b = crown_top(&original, &crown(46));
    let (pb, nb) = (original.positions()[b], angle_weighted_vertex_normals(&original)[b]);
    for p in damaged.positions_mut() {
        let r = (*p - pb).norm();
        if r < br {
            *p -= nb * (br * br - r * r).sqrt();
        }
    }
    // A hole: the triangles with a corner within 1 mm of the top of tooth 36.
    let h = original.positions()[crown_top(&original, &crown(36))];
    let keep: Vec<bool> = (0..damaged.n_triangles())
        .map(|t| !original.triangle(t).iter().any(|p| (p - h).norm() < 1.0))
        .collect();
    let punched_area: f64 = (0..original.n_triangles())
        .filter(|&t| !keep[t])
        .map(|t| 0.5 * original.face_normal_scaled(t).norm())
        .sum();
    damaged.retain_triangles(&keep);
    damaged.remove_unreferenced_vertices();
    // A loose fragment floating 3 mm above the arch.
    let frag = icosphere(h + Vector3::new(0.0, 0.0, 3.0), 0.4, 1);
    damaged.append(&frag);

    let (fixed, rep) = repair_scan(&damaged, &ScanRepairOptions::default()).unwrap();
    println!("{}", serde_json::to_string_pretty(&rep).unwrap());
    assert_eq!(rep.boundary_loops_before, 2);
    assert_eq!(rep.boundary_loops_after, 1);
    assert_eq!(rep.fragments_removed.len(), 1);
    assert_eq!(rep.fragments_removed[0].vertices, frag.n_vertices());
    // The hole: filled with about the punched area.
    assert_eq!(rep.holes_filled.len(), 1);
    let ratio = rep.holes_filled[0].patch_area_mm2 / punched_area;
    assert!((ratio - 1.0).abs() < 0.1, "patch/punched area {ratio}");
    // The bubble: found where it was carved, and nothing else (the phantom's sharp concave creases
    // where crowns meet the gingiva are not bubbles).
    assert_eq!(rep.bubbles.len(), 1, "{:?}", rep.bubbles);
    assert!((rep.bubbles[0].centroid - pb).norm() < 0.6, "{:?}", rep.bubbles[0].centroid);
    // The open bottom: left exactly as it was.
    assert_eq!(rep.holes_left_open.len(), 1);
    let loops = EdgeTopology::new(&fixed).boundary_loops(&fixed).loops;
    let after: Vec<Point3> = loops[0].iter().map(|&v| fixed.positions()[v as usize]).collect();
    assert_eq!(after.len(), bottom_pts.len());
    let mut a: Vec<[u64; 3]> = after.iter().map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]).collect();
    let mut b0: Vec<[u64; 3]> =
        bottom_pts.iter().map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]).collect();
    a.sort_unstable();
    b0.sort_unstable();
    assert_eq!(a, b0);
    // Back onto the undamaged surface: every vertex close to it, and about its area.
    let bvh = Bvh::build(&original);
    let (worst, at) = fixed
        .positions()
        .iter()
        .map(|p| (bvh.closest_point(p).unwrap().distance(), *p))
        .fold((0.0, Point3::origin()), |a, b| if b.0 > a.0 { b } else { a });
    println!(
        "worst distance to the undamaged scan {worst:.4} mm at {at:.2?} (bubble {pb:.2?}, hole {h:.2?})"
    );
    assert!(worst < 0.05, "{worst} mm");
    let area_ratio = fixed.area() / original.area();
    println!("area ratio {area_ratio:.6}");
    assert!((area_ratio - 1.0).abs() < 1e-3, "{area_ratio}");
}

#[test]
fn bad_options_are_typed_errors() {
    let m = icosphere(Point3::origin(), 1.0, 1);
    let o = ScanRepairOptions { ball_slack: 1.5, ..ScanRepairOptions::default() };
    assert!(matches!(repair_scan(&m, &o), Err(jawcad_dental::DentalError::BadOption { .. })));
}
