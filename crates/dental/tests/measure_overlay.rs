//! The before/after deviation map: a convex mesh against its copy moved 0.3 mm out along the vertex
//! normals deviates by exactly +0.3 mm at every vertex (each moved vertex's closest point on a convex
//! polyhedron is the vertex it came from, its normal lying in that vertex's normal cone), and an
//! identical copy by 0.

use jawcad_core::Point3;
use jawcad_dental::overlay::{overlay, OverlayOptions};
use jawcad_mesh::primitives::icosphere;

#[test]
fn offset_copy_deviates_by_the_offset() {
    let before = icosphere(Point3::new(1.0, 2.0, 3.0), 8.0, 3);
    let normals = before.vertex_normals();
    let mut after = before.clone();
    for (p, n) in after.positions_mut().iter_mut().zip(&normals) {
        *p += n.normalize() * 0.3;
    }
    let (map, r) = overlay(&before, &after, &OverlayOptions::default()).unwrap();
    assert_eq!(r.n_vertices, after.n_vertices());
    for x in [r.mean_mm, r.min_mm, r.max_mm, r.p05_mm, r.p50_mm, r.p95_mm, r.rms_mm, r.mean_abs_mm] {
        assert!((x - 0.3).abs() < 1e-9, "{r:?}");
    }
    assert_eq!(r.fraction_above, 1.0);
    assert_eq!(r.fraction_within, 0.0);
    let q = map.vertex_quality().unwrap();
    assert!(q.iter().all(|d| (d - 0.3).abs() < 1e-9));
    // The copy moved inward sits inside: negative.
    let mut inner = before.clone();
    for (p, n) in inner.positions_mut().iter_mut().zip(&normals) {
        *p -= n.normalize() * 0.3;
    }
    let (_, ri) = overlay(&before, &inner, &OverlayOptions::default()).unwrap();
    assert!(ri.max_mm < -0.29 && ri.min_mm >= -0.3 - 1e-9, "{ri:?}");
    let (_, r0) = overlay(&before, &before, &OverlayOptions::default()).unwrap();
    assert!(r0.max_mm.abs() < 1e-12 && r0.min_mm.abs() < 1e-12 && r0.fraction_within == 1.0);
}
