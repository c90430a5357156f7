//! Eq. 1 (least-squares rigid fit) on a known motion, and the occlusal frame of the phantom.

use jawcad_core::{Isometry3, Point3, UnitQuaternion, Vector3};
use jawcad_dental::coarse::rigid_fit;
use jawcad_dental::occlusal_plane::{occlusal_frame, OcclusalPlaneOptions};
use jawcad_dental::Jaw;
use jawcad_phantom::arches::{arches, ArchOptions};

#[test]
fn rigid_fit_recovers_a_known_motion() {
    let m = Isometry3::from_parts(
        Vector3::new(3.0, -7.5, 12.0).into(),
        UnitQuaternion::from_euler_angles(0.4, -1.1, 2.3),
    );
    // A planar horseshoe (the hard, nearly degenerate case for the reflection guard) plus one point off it.
    let mut p: Vec<Point3> = (0..40)
        .map(|i| {
            let t = -1.4 + 2.8 * f64::from(i) / 39.0;
            Point3::new(25.0 * t.sin(), 30.0 * (1.0 - t.cos()), 0.0)
        })
        .collect();
    p.push(Point3::new(0.0, 10.0, 0.5));
    let q: Vec<Point3> = p.iter().map(|x| m * x).collect();
    let (fit, rms) = rigid_fit(&p, &q).unwrap();
    assert!(rms < 1e-10, "{rms}");
    assert!((fit.translation.vector - m.translation.vector).norm() < 1e-9);
    assert!(fit.rotation.angle_to(&m.rotation) < 1e-11);
    // Exactly planar input: the reflection guard still gives the proper rotation.
    p.pop();
    let q: Vec<Point3> = p.iter().map(|x| m * x).collect();
    let (fit, _) = rigid_fit(&p, &q).unwrap();
    assert!(fit.rotation.angle_to(&m.rotation) < 1e-10);
    // Degenerate: collinear points.
    let line: Vec<Point3> = (0..5).map(|i| Point3::new(f64::from(i), 0.0, 0.0)).collect();
    assert!(rigid_fit(&line, &line).is_none());
}

#[test]
fn phantom_lower_frame_is_near_the_occlusion_frame() {
    // The phantom's lower arch is in the occlusion frame already: the estimated crown direction must
    // be near +z and the anterior direction near −y (the arch's truth, docs/phantoms.md).
    let pair = arches(&ArchOptions { crown_subdivisions: 2, ..ArchOptions::default() }).unwrap();
    let f = occlusal_frame(&pair.lower, Jaw::Lower, &OcclusalPlaneOptions::default()).unwrap();
    assert!(f.crown_direction.angle(&Vector3::z()).to_degrees() < 2.0, "{:?}", f.crown_direction);
    assert!(f.anterior_direction.angle(&-Vector3::y()).to_degrees() < 2.0, "{:?}", f.anterior_direction);
    assert!(f.symmetry_score > 0.5, "{}", f.symmetry_score);
    // The upper, from its scan alone (Auto crown side), in the start pose: crowns point along the
    // start pose's image of −z.
    let fu = occlusal_frame(&pair.upper, Jaw::Upper, &OcclusalPlaneOptions::default()).unwrap();
    let down = pair.truth.true_upper_to_occlusion.inverse_transform_vector(&-Vector3::z());
    assert!(fu.crown_direction.angle(&down).to_degrees() < 2.0);
}
