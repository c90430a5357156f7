//! ICP against known rigid motions: a scan-like surface of the phantom lower arch
//! (`jawcad_phantom::arch_scan`) moved by a known motion must be brought back; the truth is the
//! motion itself (the recovered transform composed with it must be the identity).

use jawcad_core::{Isometry3, Point3, UnitQuaternion, Vector3};
use jawcad_dental::icp::{icp, IcpOptions, IcpStarts, IcpStop, IcpTarget};
use jawcad_dental::DentalError;
use jawcad_mesh::TriMesh;
use jawcad_phantom::arch_scan::{scan_surface, ScanOptions};
use jawcad_phantom::arches::{arches, ArchOptions, Jaw};
use std::sync::OnceLock;

/// The lower phantom arch (crowns at icosphere level 3 keep the debug build fast).
fn lower() -> &'static TriMesh {
    static M: OnceLock<TriMesh> = OnceLock::new();
    M.get_or_init(|| {
        let o = ArchOptions { crown_subdivisions: 3, ..ArchOptions::default() };
        arches(&o).expect("phantom arches").lower
    })
}

fn scan(pitch_mm: f64) -> TriMesh {
    scan_surface(lower(), Jaw::Lower, &ScanOptions { pitch_mm }).expect("scan surface")
}

fn splitmix(s: &mut u64) -> f64 {
    *s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *s;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

fn gauss(s: &mut u64) -> f64 {
    let u1 = splitmix(s).max(1e-300);
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * splitmix(s)).cos()
}

fn centroid(p: &[Point3]) -> Point3 {
    Point3::from(p.iter().fold(Vector3::zeros(), |a, q| a + q.coords) / p.len() as f64)
}

/// Rotation by `deg` about `axis` through `c`, then translation `t`.
fn motion(c: &Point3, axis: Vector3, deg: f64, t: Vector3) -> Isometry3 {
    let r = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), deg.to_radians());
    Isometry3::translation(t.x, t.y, t.z) * Isometry3::from_parts((c.coords - r * c.coords).into(), r)
}

/// (rotation error in degrees, largest displacement error over `pts` in mm) of `found` against the
/// true inverse of `truth`.
fn pose_error(found: &Isometry3, truth: &Isometry3, pts: &[Point3]) -> (f64, f64) {
    let e = found * truth;
    let d = pts.iter().map(|p| (e * p - p).norm()).fold(0.0, f64::max);
    (e.rotation.angle().to_degrees(), d)
}

fn default_motion(pts: &[Point3]) -> Isometry3 {
    motion(&centroid(pts), Vector3::new(0.3, -0.5, 0.8), 3.0, Vector3::new(0.7, -0.5, 0.4))
}

#[test]
fn recovers_a_known_motion_of_the_same_sampling() {
    let target = scan(0.4);
    let src = target.positions().to_vec();
    let m = default_motion(&src);
    let moved: Vec<Point3> = src.iter().map(|p| m * p).collect();
    let tgt = IcpTarget::new(&target).unwrap();
    let r = icp(
        &tgt,
        &moved,
        &Isometry3::identity(),
        &IcpOptions { trim_fraction: 1.0, ..IcpOptions::default() },
    )
    .unwrap();
    let (ang, d) = pose_error(&r.transform, &m, &src);
    println!("same sampling: {ang:.2e}° {d:.2e} mm, {} iterations", r.iterations);
    assert!(r.converged);
    assert!(ang < 1e-5 && d < 1e-5, "{ang}° {d} mm");
    assert!(r.rmse_mm < 1e-5 && r.overlap_fraction == 1.0);
    // The row-major matrix is the transform's.
    let h = r.transform.to_homogeneous();
    for i in 0..4 {
        for j in 0..4 {
            assert_eq!(r.transform_matrix[i][j], h[(i, j)]);
        }
    }
    let json = serde_json::to_value(&r).unwrap();
    assert!(json["transform_matrix"][3][3] == 1.0 && json["rmse_mm"].is_number());
}

#[test]
fn recovers_a_known_motion_of_another_sampling_with_noise_and_outliers() {
    let target = scan(0.35);
    let source = scan(0.41);
    let src = source.positions().to_vec();
    let m = default_motion(&src);
    let tgt = IcpTarget::new(&target).unwrap();
    let bb = target.bounding_box().unwrap();
    let mut seed = 11u64;
    for case in ["sampling", "noise", "outliers"] {
        let mut moved: Vec<Point3> = src.iter().map(|p| m * p).collect();
        if case != "sampling" {
            for p in &mut moved {
                *p += 0.05 * Vector3::new(gauss(&mut seed), gauss(&mut seed), gauss(&mut seed));
            }
        }
        let mut opts = IcpOptions::default();
        if case == "outliers" {
            // 20 % of the points are outliers: uniform in the box, or 0.3–1.5 mm off the surface.
            let n_out = src.len() / 4;
            for k in 0..n_out {
                let q = if k % 2 == 0 {
                    let e = bb.extent();
                    bb.min
                        + Vector3::new(
                            splitmix(&mut seed) * e.x,
                            splitmix(&mut seed) * e.y,
                            splitmix(&mut seed) * e.z,
                        )
                } else {
                    let p = moved[(k * 7) % src.len()];
                    p + Vector3::new(0.0, 0.0, 0.3 + 1.2 * splitmix(&mut seed))
                };
                moved.push(q);
            }
            opts.trim_fraction = 0.7;
        }
        let r = icp(&tgt, &moved, &Isometry3::identity(), &opts).unwrap();
        let (ang, d) = pose_error(&r.transform, &m, &src);
        println!("{case}: {ang:.4}° {d:.4} mm, rmse {:.4} mm, {} iterations", r.rmse_mm, r.iterations);
        assert!(r.converged, "{case}");
        assert!(ang < 0.05 && d < 0.01, "{case}: {ang}° {d} mm");
    }
}

#[test]
fn several_starts_recover_a_large_rotation_that_one_start_does_not() {
    let target = scan(0.45);
    let src = target.positions().to_vec();
    // 55° about the vertical axis: outside the basin of a single start with a 2 mm correspondence
    // limit (measured: 28° is still inside it); the −30° start brings it within.
    let m = motion(&centroid(&src), Vector3::z(), 55.0, Vector3::new(0.5, 0.3, -0.2));
    let moved: Vec<Point3> = src.iter().map(|p| m * p).collect();
    let tgt = IcpTarget::new(&target).unwrap();
    let single = icp(&tgt, &moved, &Isometry3::identity(), &IcpOptions::default());
    if let Ok(s) = &single {
        let (ang, _) = pose_error(&s.transform, &m, &src);
        assert!(ang > 1.0, "a single start should not find it ({ang}°)");
    }
    let opts = IcpOptions { starts: IcpStarts::standard(), min_overlap: 0.5, ..IcpOptions::default() };
    let r = icp(&tgt, &moved, &Isometry3::identity(), &opts).unwrap();
    let (ang, d) = pose_error(&r.transform, &m, &src);
    println!("multi-start: {ang:.2e}° {d:.2e} mm, won by {}", r.starts[r.start_index].start);
    assert_eq!(r.starts.len(), 17);
    assert!(ang < 0.01 && d < 0.005, "{ang}° {d} mm");
}

#[test]
fn bitwise_identical_for_every_thread_count() {
    let target = scan(0.45);
    let source = scan(0.5);
    let src = source.positions().to_vec();
    let m = default_motion(&src);
    let moved: Vec<Point3> = src.iter().map(|p| m * p).collect();
    let tgt = IcpTarget::new(&target).unwrap();
    let opts = IcpOptions { stop: IcpStop::FixedIterations { iterations: 8 }, ..IcpOptions::default() };
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| icp(&tgt, &moved, &Isometry3::identity(), &opts).unwrap())
    };
    let (a, b) = (run(1), run(3));
    assert_eq!(a.transform_matrix, b.transform_matrix);
    assert_eq!(a.rmse_mm.to_bits(), b.rmse_mm.to_bits());
    assert_eq!(a.iterations, 8);
    assert!(!a.converged);
}

#[test]
fn a_far_source_is_a_typed_error() {
    let target = scan(0.5);
    let tgt = IcpTarget::new(&target).unwrap();
    let moved: Vec<Point3> = target.positions().iter().map(|p| p + Vector3::new(0.0, 0.0, 50.0)).collect();
    let r = icp(&tgt, &moved, &Isometry3::identity(), &IcpOptions::default());
    assert!(matches!(r, Err(DentalError::TooFewCorrespondences { found: 0, .. })), "{r:?}");
}
