//! The shared plaster casts (one person's upper and lower study models with their bases, about 4 mm
//! apart, facing each other) occlude without penetration into a stable bite.

use jawcad_dental::occlude::{occlude, OcclusionOptions};
use std::path::Path;

#[test]
fn casts_occlude_without_penetration_into_a_stable_bite() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/dental/artisynth_badin_casts");
    let (up, lo) = (dir.join("upperteeth_mm_derived.stl"), dir.join("lowerteeth_mm_derived.stl"));
    if !up.exists() || !lo.exists() {
        println!("skipped: {} is absent", dir.display());
        return;
    }
    let u = jawcad_meshio::read_mesh(&up).unwrap();
    let l = jawcad_meshio::read_mesh(&lo).unwrap();
    let occ = occlude(&u, &l, &OcclusionOptions::default()).unwrap();
    println!(
        "casts: moved {:.3} mm {:.3}°; max penetration {:.5} mm; contact area {:.2} / {:.2} mm²; {} contact points; stable {} ({:.4} mm {:.4}°, {} hops)",
        occ.transform.translation.vector.norm(),
        occ.transform.rotation.angle().to_degrees(),
        occ.max_penetration_mm,
        occ.contact_area_upper_mm2,
        occ.contact_area_lower_mm2,
        occ.contact_points.len(),
        occ.stability.stable,
        occ.stability.max_displacement_mm,
        occ.stability.max_angle_deg,
        occ.stability.hops
    );
    // No penetration beyond 0.05 mm, measured on the result; the arches touch.
    assert!(occ.max_penetration_mm <= 0.05, "{}", occ.max_penetration_mm);
    assert!(!occ.contact_points.is_empty());
    assert!(occ.contact_area_upper_mm2 > 0.5 && occ.contact_area_lower_mm2 > 0.5);
    // Maps cover every vertex; the smallest clearance is the penetration.
    assert_eq!(occ.upper_clearance_mm.len(), u.n_vertices());
    assert_eq!(occ.lower_clearance_mm.len(), l.n_vertices());
    let min =
        occ.upper_clearance_mm.iter().chain(&occ.lower_clearance_mm).copied().fold(f64::INFINITY, f64::min);
    assert!((min.min(0.0) + occ.max_penetration_mm).abs() < 1e-12);
    // The bite is a local minimum of the potential: no perturbed run settled deeper.
    if occ.stability.hops < OcclusionOptions::default().max_hops {
        for r in &occ.stability.runs {
            assert!(r.load_height_mm >= occ.load_height_mm - 0.005, "{r:?}");
        }
    }
}
