//! Scan merge: two overlapping partial scans cut from one scan-like surface of the phantom lower
//! arch, one displaced by a known motion, must merge back onto the surface they were cut from (the
//! truth: the motion, and the uncut surface); a pair that barely overlaps must be refused.

use jawcad_core::{Isometry3, Point3, UnitQuaternion, Vector3};
use jawcad_dental::merge::{merge_scans, MergeOptions, Verdict};
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::TriMesh;
use jawcad_phantom::arch_scan::{scan_surface, ScanOptions};
use jawcad_phantom::arches::{arches, ArchOptions, Jaw};

fn scan() -> TriMesh {
    let o = ArchOptions { crown_subdivisions: 3, ..ArchOptions::default() };
    let lower = arches(&o).expect("phantom arches").lower;
    scan_surface(&lower, Jaw::Lower, &ScanOptions { pitch_mm: 0.4 }).expect("scan surface")
}

/// The triangles whose centroid's x lies in [lo, hi] (fractions of the scan's width from its left).
fn part(m: &TriMesh, lo: f64, hi: f64) -> TriMesh {
    part_along(m, 0, lo, hi)
}

/// As [`part`] along axis `d`.
fn part_along(m: &TriMesh, d: usize, lo: f64, hi: f64) -> TriMesh {
    let bb = m.bounding_box().unwrap();
    let w = bb.max[d] - bb.min[d];
    let (a, b) = (bb.min[d] + lo * w, bb.min[d] + hi * w);
    let keep: Vec<bool> = (0..m.n_triangles())
        .map(|t| {
            let [p, q, r] = m.triangle(t);
            let x = (p[d] + q[d] + r[d]) / 3.0;
            x >= a && x <= b
        })
        .collect();
    let mut out = m.clone();
    out.retain_triangles(&keep);
    out.remove_unreferenced_vertices();
    out
}

fn motion(m: &TriMesh) -> Isometry3 {
    let n = m.n_vertices() as f64;
    let c = Point3::from(m.positions().iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n);
    let r = UnitQuaternion::from_axis_angle(
        &nalgebra::Unit::new_normalize(Vector3::new(0.2, 0.9, -0.4)),
        2.5f64.to_radians(),
    );
    Isometry3::translation(0.8, -0.6, 0.5) * Isometry3::from_parts((c.coords - r * c.coords).into(), r)
}

#[test]
fn two_partial_scans_merge_back_onto_the_surface_they_were_cut_from() {
    let full = scan();
    let fixed = part(&full, 0.4, 1.0);
    let moving0 = part(&full, 0.0, 0.6);
    let m = motion(&moving0);
    let mut moving = moving0.clone();
    moving.transform(&m);
    let r = merge_scans(&fixed, &moving, &MergeOptions::default()).unwrap();
    let rep = &r.report;
    println!(
        "rmse {:.2e} mm, overlap moving {:.3} fixed {:.3}, dropped {} kept {}, won by {}",
        rep.rmse_mm,
        rep.overlap_moving,
        rep.overlap_fixed,
        rep.dropped_triangles,
        rep.kept_triangles,
        rep.starts[rep.start_index].start
    );
    for s in &rep.starts {
        println!("  {} rmse {:.4} overlap {:.3}", s.start, s.rmse_mm, s.overlap_fraction);
    }
    assert_eq!(rep.verdict, Verdict::Accepted);
    // The pose: the moving scan's vertices go back where they were cut (same sampling: exact).
    let err = rep.transform * m;
    let d = moving0.positions().iter().map(|p| (err * p - p).norm()).fold(0.0, f64::max);
    println!("pose error: {:.2e}°, {d:.2e} mm", err.rotation.angle().to_degrees());
    assert!(d < 0.05, "pose error {d} mm");
    // The overlap, from the cut itself: the moving part's vertices (where they were cut) with a
    // fixed-part vertex within the ICP distance, by brute force.
    let dmax2 = rep.max_distance_mm * rep.max_distance_mm;
    let covered = |a: &TriMesh, b: &TriMesh| {
        let n = a
            .positions()
            .iter()
            .filter(|p| b.positions().iter().any(|q| (*p - q).norm_squared() <= dmax2))
            .count();
        n as f64 / a.n_vertices() as f64
    };
    let (om, of) = (covered(&moving0, &fixed), covered(&fixed, &moving0));
    println!("overlap from the cut: moving {om:.4}, fixed {of:.4}");
    assert!((rep.overlap_moving - om).abs() < 0.005, "{} vs {om}", rep.overlap_moving);
    assert!((rep.overlap_fixed - of).abs() < 0.005, "{} vs {of}", rep.overlap_fixed);
    // The merged mesh lies on the uncut surface and covers it once (plus a seam strip).
    let merged = r.merged.expect("merged mesh");
    let bvh = Bvh::build(&full);
    let worst =
        merged.positions().iter().map(|p| bvh.closest_point(p).unwrap().distance()).fold(0.0, f64::max);
    assert!(worst < 0.05, "merged vertex {worst} mm off the surface");
    let ratio = merged.area() / full.area();
    println!("merged area / full area = {ratio:.4}");
    assert!(ratio > 0.995 && ratio < 1.03, "{ratio}");
    let json = serde_json::to_value(rep).unwrap();
    assert_eq!(json["verdict"]["verdict"], "accepted");
}

#[test]
fn a_pair_that_barely_overlaps_is_refused_however_low_its_rmse() {
    let full = scan();
    let fixed = part(&full, 0.475, 1.0);
    let moving0 = part(&full, 0.0, 0.525);
    let m = motion(&moving0);
    let mut moving = moving0.clone();
    moving.transform(&m);
    let r = merge_scans(&fixed, &moving, &MergeOptions::default()).unwrap();
    let rep = &r.report;
    println!("rmse {:.3e} mm, overlap {:.3}: {:?}", rep.rmse_mm, rep.overlap_moving, rep.verdict);
    for s in &rep.starts {
        println!("  {} rmse {:.4} overlap {:.3}", s.start, s.rmse_mm, s.overlap_fraction);
    }
    // Refused: either its overlap is small, or the only fits with a large overlap are loose.
    assert!(matches!(rep.verdict, Verdict::Refused { .. }));
    assert!(rep.overlap_moving < 0.2 || rep.rmse_mm > 0.1, "{rep:?}");
    assert!(r.merged.is_none());
    let json = serde_json::to_value(rep).unwrap();
    assert_eq!(json["verdict"]["verdict"], "refused");
}

#[test]
fn bad_options_are_typed_errors() {
    let full = scan();
    let o = MergeOptions { min_overlap: 1.5, ..MergeOptions::default() };
    assert!(matches!(merge_scans(&full, &full, &o), Err(jawcad_dental::DentalError::BadOption { .. })));
}

/// The real plaster cast of the shared data (a lower arch with its base, ~13 k vertices), cut into
/// two overlapping 60 % parts along its longest box axis, one displaced: merged back onto where it
/// was cut (truth: the motion).
#[test]
fn partial_scans_of_the_real_lower_cast_merge_back() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/dental/artisynth_badin_casts/lowerteeth_mm_derived.stl"
    );
    if !std::path::Path::new(path).exists() {
        println!("skipped: {path} is absent");
        return;
    }
    let full = jawcad_meshio::read_mesh(path.as_ref()).unwrap();
    let e = full.bounding_box().unwrap().extent();
    let d = if e.x >= e.y && e.x >= e.z {
        0
    } else if e.y >= e.z {
        1
    } else {
        2
    };
    let fixed = part_along(&full, d, 0.4, 1.0);
    let moving0 = part_along(&full, d, 0.0, 0.6);
    let m = motion(&moving0);
    let mut moving = moving0.clone();
    moving.transform(&m);
    let r = merge_scans(&fixed, &moving, &MergeOptions::default()).unwrap();
    let rep = &r.report;
    let err = rep.transform * m;
    let dmax = moving0.positions().iter().map(|p| (err * p - p).norm()).fold(0.0, f64::max);
    println!(
        "real cast: {} + {} vertices, pose error {:.2e}° {dmax:.2e} mm, rmse {:.2e} mm, overlap {:.3}/{:.3}",
        fixed.n_vertices(),
        moving.n_vertices(),
        err.rotation.angle().to_degrees(),
        rep.rmse_mm,
        rep.overlap_moving,
        rep.overlap_fixed
    );
    assert_eq!(rep.verdict, Verdict::Accepted);
    assert!(dmax < 0.05, "{dmax} mm");
}
