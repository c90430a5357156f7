//! Measurements against independent truths: a box's width, the phantom crowns' Wheeler
//! mesiodistal widths, a polyline's closed-form length, the phantom's design inter-canine and
//! inter-molar widths, the basal extents of a built base read off its mesh, and the CSV report.

use jawcad_core::{Isometry3, Point3, Vector3};
use jawcad_dental::base::{build_base, BaseOptions, BaseProfile};
use jawcad_dental::measure::{arch_length, measure, MeasureRequest, PointPair};
use jawcad_dental::section::SectionPlane;
use jawcad_dental::{ArchFrame, DentalError, Jaw};
use jawcad_mesh::primitives::cuboid;
use jawcad_phantom::arch_scan::{scan_surface, ScanOptions};
use jawcad_phantom::arches::{arches, ArchOptions};
use std::f64::consts::PI;

#[test]
fn box_width_between_points_snapped_to_opposite_faces() {
    // A 7 × 4 × 3 mm box; points picked 0.5 mm off the x faces (outside and inside) snap onto them.
    let m = cuboid(Point3::new(-1.0, 0.0, 0.0), Point3::new(6.0, 4.0, 3.0));
    let frame = ArchFrame::identity(Jaw::Lower);
    let req = MeasureRequest {
        tooth_widths: vec![PointPair {
            name: "box".into(),
            a: Point3::new(-1.5, 2.0, 1.5),
            b: Point3::new(5.5, 1.0, 1.0),
        }],
        ..MeasureRequest::default()
    };
    let r = measure(&m, &frame, &req).unwrap();
    let w = &r.tooth_widths[0];
    assert!((w.width_mm - (7.0f64).hypot(1.0).hypot(0.5)).abs() < 1e-12, "{}", w.width_mm);
    assert!((w.mesial.surface - Point3::new(-1.0, 2.0, 1.5)).norm() < 1e-12);
    assert!((w.distal.surface - Point3::new(6.0, 1.0, 1.0)).norm() < 1e-12);
    assert!((w.width_occlusal_mm - (7.0f64).hypot(1.0)).abs() < 1e-12);
    // A point 3 mm away is refused with the measurement's name.
    let far = MeasureRequest {
        tooth_widths: vec![PointPair {
            name: "11".into(),
            a: Point3::new(-4.0, 2.0, 1.5),
            b: Point3::new(5.5, 1.0, 1.0),
        }],
        ..MeasureRequest::default()
    };
    match measure(&m, &frame, &far) {
        Err(DentalError::Measure { what, .. }) => assert_eq!(what, "tooth width 11"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn phantom_crown_widths_match_wheeler_and_arch_widths_match_the_design() {
    let pair = arches(&ArchOptions::default()).unwrap();
    let frame = ArchFrame::identity(Jaw::Lower);
    let lower: Vec<_> = pair.truth.crowns.iter().filter(|c| c.fdi >= 31).copied().collect();
    // Points 0.3 mm inside each crown's mesial and distal ends on its mesiodistal axis snap to the
    // ends; their distance is the Wheeler MD width up to the icosphere's chordal error. The points
    // are raised 0.5 mm above the centre (some centres lie on the gingiva's top face), which narrows
    // the superquadric (exponent 3, half-height c ≥ 3.5 mm) by a factor (1 − (0.5/c)³)^⅓ > 0.999.
    let up = Vector3::new(0.0, 0.0, 0.5);
    let req = MeasureRequest {
        tooth_widths: lower
            .iter()
            .map(|c| {
                let h = 0.5 * c.mesiodistal_mm - 0.3;
                PointPair {
                    name: c.fdi.to_string(),
                    a: c.center + up - c.mesiodistal_axis * h,
                    b: c.center + up + c.mesiodistal_axis * h,
                }
            })
            .collect(),
        canines: {
            let f = |fdi: u8| lower.iter().find(|c| c.fdi == fdi).unwrap().center;
            Some(PointPair { name: "canines".into(), a: f(33), b: f(43) })
        },
        molars: {
            let f = |fdi: u8| lower.iter().find(|c| c.fdi == fdi).unwrap().center;
            Some(PointPair { name: "molars".into(), a: f(36), b: f(46) })
        },
        ..MeasureRequest::default()
    };
    let r = measure(&pair.lower, &frame, &req).unwrap();
    for (w, c) in r.tooth_widths.iter().zip(&lower) {
        assert!(
            (w.width_mm - c.mesiodistal_mm).abs() < 0.05,
            "{}: {} vs Wheeler {}",
            c.fdi,
            w.width_mm,
            c.mesiodistal_mm
        );
        assert!(w.mesial.snap_mm > 0.25 && w.distal.snap_mm > 0.25, "{w:?}");
    }
    // The phantom's lower arch form is fitted to 26 mm canine and 45 mm first-molar centre
    // separations (docs/phantoms.md, Bishara et al. 1997; the fit is numerical, to ~1e-5 mm).
    assert!((r.intercanine_mm.unwrap() - 26.0).abs() < 1e-3, "{:?}", r.intercanine_mm);
    assert!((r.intermolar_mm.unwrap() - 45.0).abs() < 1e-3, "{:?}", r.intermolar_mm);
}

#[test]
fn arch_length_of_a_sampled_semicircle_in_a_tilted_frame() {
    // 40 chords of a semicircle of radius 25 mm in the occlusal plane: length 40 · 2r sin(π/80).
    // The scan frame is the occlusal frame rotated and shifted; the points get an extra 1 mm
    // sawtooth along the occlusal normal, which the occlusal-plane length ignores.
    let to_occ = Isometry3::new(Vector3::new(5.0, -3.0, 2.0), Vector3::new(0.3, -0.2, 0.5));
    let frame = ArchFrame { jaw: Jaw::Upper, scan_to_occlusal: to_occ };
    let r = 25.0;
    let occ: Vec<Point3> = (0..=40)
        .map(|k| {
            let a = PI * k as f64 / 40.0;
            Point3::new(r * a.cos(), -r * a.sin(), if k % 2 == 0 { 0.0 } else { 1.0 })
        })
        .collect();
    let scan: Vec<Point3> = occ.iter().map(|p| to_occ.inverse() * p).collect();
    let (l3, l2) = arch_length(&frame, &scan).unwrap();
    let chord = 2.0 * r * (PI / 80.0).sin();
    assert!((l2 - 40.0 * chord).abs() < 1e-9, "{l2}");
    assert!((l3 - 40.0 * chord.hypot(1.0)).abs() < 1e-9, "{l3}");
    assert!(l2 < PI * r && l2 > PI * r * (1.0 - 1e-3));
    assert!(arch_length(&frame, &scan[..1]).is_err());
}

#[test]
fn basal_extents_and_csv_report_of_a_built_base() {
    let pair = arches(&ArchOptions { crown_subdivisions: 2, ..ArchOptions::default() }).unwrap();
    let scan = scan_surface(&pair.lower, jawcad_phantom::arches::Jaw::Lower, &ScanOptions { pitch_mm: 0.6 })
        .unwrap();
    let frame = ArchFrame::identity(Jaw::Lower);
    let mut o = BaseOptions::new(BaseProfile::tweed_original(Jaw::Lower));
    o.trim.height_mm = -7.0;
    let (model, rep) = build_base(&scan, &frame, &o).unwrap();
    // Read the rim's extents off the model: its vertices at the rim height.
    let rim_z = rep.outline.rim_occlusal_z_mm;
    let rim: Vec<Point3> = model.positions().iter().copied().filter(|p| (p.z - rim_z).abs() < 1e-9).collect();
    let ext = |f: fn(&Point3) -> f64| {
        rim.iter().map(f).fold(f64::NEG_INFINITY, f64::max) - rim.iter().map(f).fold(f64::INFINITY, f64::min)
    };
    let req = MeasureRequest {
        base_outline_occlusal_xy: Some(rep.outline.rim_occlusal_xy_mm.clone()),
        sections: vec![SectionPlane {
            origin: Point3::new(0.0, 0.0, -10.0),
            normal: Vector3::z(),
            u_axis: None,
        }],
        ..MeasureRequest::default()
    };
    let m = measure(&model, &frame, &req).unwrap();
    assert!((m.basal_width_mm.unwrap() - ext(|p| p.x)).abs() < 1e-9);
    assert!((m.basal_length_mm.unwrap() - ext(|p| p.y)).abs() < 1e-9);
    // The base's vertical walls: a section below the rim is the outline itself, one closed contour
    // of the outline's area.
    let outline = &rep.outline.rim_occlusal_xy_mm;
    let n = outline.len();
    let area: f64 = (0..n)
        .map(|k| outline[k][0] * outline[(k + 1) % n][1] - outline[(k + 1) % n][0] * outline[k][1])
        .sum::<f64>()
        / 2.0;
    assert_eq!(m.sections[0].closed, 1);
    assert!((m.sections[0].area_mm2 - area).abs() < 1e-6 * area, "{} vs {area}", m.sections[0].area_mm2);
    let csv = m.to_csv();
    assert!(csv.starts_with("name,value,unit\n"));
    assert!(csv.contains(&format!("\"basal width\",{:.4},mm", m.basal_width_mm.unwrap())));
    let json = serde_json::to_string(&m).unwrap();
    assert!(json.contains("\"basal_length_mm\""));
}
