//! `CrownSide::Auto` on open scans without a base: the crown side comes from the outward normals
//! (a scan's normals face the scanner), not from the extreme slabs. Reference: the phantom's truth —
//! the lower scan is made in the occlusion frame (crowns +z); the upper scan is made in the true bite
//! (crowns −z) and moved back into the start pose, where its crowns point along the start pose's
//! image of −z.

use jawcad_core::Vector3;
use jawcad_dental::occlusal_plane::{occlusal_frame, OcclusalPlaneOptions};
use jawcad_dental::Jaw;
use jawcad_phantom::arch_scan::{scan_surface, ScanOptions};
use jawcad_phantom::arches::{arches, ArchOptions, Jaw as PJaw};

#[test]
fn open_phantom_scans_get_the_crown_side_from_their_normals() {
    let pair = arches(&ArchOptions { crown_subdivisions: 2, ..ArchOptions::default() }).unwrap();
    let so = ScanOptions { pitch_mm: 0.5 };
    let lower = scan_surface(&pair.lower, PJaw::Lower, &so).unwrap();
    let f = occlusal_frame(&lower, Jaw::Lower, &OcclusalPlaneOptions::default()).unwrap();
    let ang = f.crown_direction.angle(&Vector3::z()).to_degrees();
    assert!(ang < 3.0, "lower scan crown direction {:?} ({ang}° from +z)", f.crown_direction);

    let to_bite = pair.truth.true_upper_to_occlusion;
    let mut upper_bite = pair.upper.clone();
    upper_bite.transform(&to_bite);
    let mut upper = scan_surface(&upper_bite, PJaw::Upper, &so).unwrap();
    // In the bite (occlusion frame): crowns −z.
    let fb = occlusal_frame(&upper, Jaw::Upper, &OcclusalPlaneOptions::default()).unwrap();
    let ang = fb.crown_direction.angle(&-Vector3::z()).to_degrees();
    assert!(ang < 3.0, "upper scan (bite) crown direction {:?} ({ang}° from −z)", fb.crown_direction);
    // Back in the start pose.
    upper.transform(&to_bite.inverse());
    let fs = occlusal_frame(&upper, Jaw::Upper, &OcclusalPlaneOptions::default()).unwrap();
    let down = to_bite.inverse_transform_vector(&-Vector3::z());
    let ang = fs.crown_direction.angle(&down).to_degrees();
    assert!(ang < 3.0, "upper scan (start) crown direction {:?} ({ang}° from truth)", fs.crown_direction);
}
