//! The arch pair against its specification: 14 closed crowns per arch with Wheeler's widths, arch
//! widths in the range of Bishara et al. (1997), surfaces touching at the true bite without
//! interpenetration, clearly apart at the start pose, and a transform that round-trips.

mod common;

use jawcad_core::{Isometry3, Point3};
use jawcad_mesh::bvh::Bvh;
use jawcad_phantom::arches::{arches, start_isometry, ArchOptions, ArchPair, Jaw};
use jawcad_phantom::PhantomError;
use std::sync::OnceLock;

/// Wheeler's mesiodistal and buccolingual crown widths (mm), central incisor to second molar
/// (Nelson & Ash, Wheeler's Dental Anatomy, 9th ed., tables of tooth dimensions).
const WHEELER_UPPER: [[f64; 2]; 7] =
    [[8.5, 7.0], [6.5, 6.0], [7.5, 8.0], [7.0, 9.0], [6.5, 9.0], [10.0, 11.0], [9.0, 11.0]];
const WHEELER_LOWER: [[f64; 2]; 7] =
    [[5.0, 6.0], [5.5, 6.5], [7.0, 7.5], [7.0, 7.5], [7.0, 8.0], [11.0, 10.5], [10.5, 10.0]];

fn pair() -> &'static ArchPair {
    static P: OnceLock<ArchPair> = OnceLock::new();
    P.get_or_init(|| arches(&ArchOptions { crown_subdivisions: 3, ..Default::default() }).unwrap())
}

fn upper_at_truth() -> jawcad_mesh::TriMesh {
    let p = pair();
    let mut up = p.upper.clone();
    up.transform(&p.truth.true_upper_to_occlusion);
    up
}

#[test]
fn each_arch_has_fourteen_closed_crowns_with_wheeler_widths_and_a_closed_gingiva() {
    let p = pair();
    let up = upper_at_truth();
    for (mesh, jaw, quadrants, table) in
        [(&up, Jaw::Upper, [1u8, 2], &WHEELER_UPPER), (&p.lower, Jaw::Lower, [4, 3], &WHEELER_LOWER)]
    {
        let names = &mesh.face_labels().unwrap().names;
        assert_eq!(names.iter().filter(|n| n.starts_with("tooth_")).count(), 14);
        let g = common::labelled_part(mesh, "gingiva").unwrap();
        common::closed_oriented_edges(&g).unwrap();
        assert_eq!(common::genus(&g), 0);
        assert!(g.signed_volume() > 0.0);
        for q in quadrants {
            for (i, w) in table.iter().enumerate() {
                let fdi = 10 * q + 1 + i as u8;
                let crown = common::labelled_part(mesh, &format!("tooth_{fdi}")).unwrap();
                common::closed_oriented_edges(&crown).unwrap();
                assert_eq!(common::components(&crown), 1);
                assert_eq!(common::genus(&crown), 0);
                assert!(crown.signed_volume() > 0.0, "tooth {fdi} inside out");
                let info = p.truth.crowns.iter().find(|c| c.fdi == fdi && c.jaw == jaw).unwrap();
                let extent = |axis: &jawcad_core::Vector3| {
                    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                    for v in crown.positions() {
                        let s = (v - info.center).dot(axis);
                        lo = lo.min(s);
                        hi = hi.max(s);
                    }
                    hi - lo
                };
                let md = extent(&info.mesiodistal_axis);
                let bl = extent(&info.lingual_axis);
                assert!((md - w[0]).abs() < 0.05, "tooth {fdi}: MD {md} vs Wheeler {}", w[0]);
                assert!((bl - w[1]).abs() < 0.05, "tooth {fdi}: BL {bl} vs Wheeler {}", w[1]);
            }
        }
    }
}

#[test]
fn arch_widths_match_adult_norms() {
    let c = |fdi: u8| p_center(fdi);
    // Bishara et al. 1997 (adults): maxillary intercanine ≈ 34, intermolar ≈ 52–54 mm (cusp tips);
    // mandibular intercanine ≈ 26, intermolar ≈ 45 mm. Centres lie inside the cusp tips.
    let d = |a: u8, b: u8| (c(a) - c(b)).norm();
    assert!((30.0..=36.0).contains(&d(13, 23)), "upper intercanine {}", d(13, 23));
    assert!((46.0..=54.0).contains(&d(16, 26)), "upper intermolar {}", d(16, 26));
    assert!((24.0..=28.0).contains(&d(33, 43)), "lower intercanine {}", d(33, 43));
    assert!((42.0..=48.0).contains(&d(36, 46)), "lower intermolar {}", d(36, 46));
}

fn p_center(fdi: u8) -> Point3 {
    pair().truth.crowns.iter().find(|c| c.fdi == fdi).unwrap().center
}

#[test]
fn at_the_true_bite_the_arches_touch_without_interpenetrating() {
    let p = pair();
    let up = upper_at_truth();
    let bvh = Bvh::build(&p.lower);
    let mut min_d = f64::INFINITY;
    let mut near = Vec::new();
    for v in up.positions() {
        let d = bvh.closest_point(v).unwrap().distance();
        min_d = min_d.min(d);
        if d < 0.3 {
            near.push(*v);
        }
    }
    assert!(min_d < 0.05, "min distance at the true bite {min_d}");
    assert!(!near.is_empty());
    // No upper vertex near the lower arch is inside a lower crown (beyond 0.05 mm).
    let crowns: Vec<_> = (1..=7)
        .flat_map(|i| [30 + i, 40 + i])
        .map(|fdi| common::labelled_part(&p.lower, &format!("tooth_{fdi}")).unwrap())
        .collect();
    for v in &near {
        for c in &crowns {
            let bb = c.bounding_box().unwrap().inflated(0.5);
            if bb.distance_squared(v) > 0.0 {
                continue;
            }
            if common::inside_by_parity(c, v) {
                let depth = Bvh::build(c).closest_point(v).unwrap().distance();
                assert!(depth < 0.05, "upper vertex {v:?} is {depth} mm inside a lower crown");
            }
        }
    }
    // A stable bite: both molars on both sides touch (four contact regions spanning about 10 mm
    // front to back), the incisors stay clear.
    let up_bvh = Bvh::build(&up);
    let gap_of = |fdi: u8| {
        let c = common::labelled_part(&p.lower, &format!("tooth_{fdi}")).unwrap();
        c.positions()
            .iter()
            .map(|v| up_bvh.closest_point(v).unwrap().distance())
            .fold(f64::INFINITY, f64::min)
    };
    for fdi in [36, 37, 46, 47] {
        assert!(gap_of(fdi) < 0.05, "tooth {fdi} out of contact: {}", gap_of(fdi));
    }
    for fdi in [31, 41] {
        assert!(gap_of(fdi) > 0.1, "incisor {fdi} in contact");
    }
    // Reported contacts lie on both surfaces.
    for c in &p.truth.contacts {
        assert!(bvh.closest_point(&c.lower).unwrap().distance() < 1e-6);
        assert!(c.gap_mm >= 0.0 && c.gap_mm <= 0.02);
    }
    // Closing 0.2 mm further makes them interpenetrate: the bite is tight.
    let mut deeper = up.clone();
    deeper.transform(&Isometry3::translation(0.0, 0.0, -0.2));
    let inside = deeper.positions().iter().any(|v| {
        crowns
            .iter()
            .any(|c| c.bounding_box().unwrap().distance_squared(v) == 0.0 && common::inside_by_parity(c, v))
    });
    assert!(inside);
}

#[test]
fn start_pose_is_apart_and_the_transform_round_trips() {
    let p = pair();
    let bvh = Bvh::build(&p.lower);
    let min_start = p
        .upper
        .positions()
        .iter()
        .map(|v| bvh.closest_point(v).unwrap().distance())
        .fold(f64::INFINITY, f64::min);
    assert!(min_start > 2.0, "start pose distance {min_start}");
    let start = start_isometry(&p.truth.start_pose);
    let id = start * p.truth.true_upper_to_occlusion;
    assert!((id.to_homogeneous() - jawcad_core::Matrix4::identity()).abs().max() < 1e-12);
    let m = p.truth.true_upper_to_occlusion.to_homogeneous();
    for r in 0..4 {
        for c in 0..4 {
            assert_eq!(p.truth.true_upper_to_occlusion_matrix[r][c], m[(r, c)]);
        }
    }
    // The default start pose: 3° about x, −2° about y, 1.5° about z, then (0.8, −1.2, 5) mm.
    let o = start * Point3::origin();
    assert!((o - Point3::new(0.8, -1.2, 5.0)).norm() < 1e-12);
    let angle = start.rotation.angle().to_degrees();
    assert!(angle > 3.0 && angle < 3.0 + 2.0 + 1.5);
}

#[test]
fn arches_are_deterministic_and_bad_options_are_refused() {
    let o = ArchOptions { crown_subdivisions: 1, ..Default::default() };
    assert_eq!(arches(&o).unwrap(), arches(&o).unwrap());
    let e = arches(&ArchOptions { crown_subdivisions: 9, ..Default::default() }).unwrap_err();
    assert!(matches!(e, PhantomError::InvalidOption { option: "ArchOptions::crown_subdivisions", .. }));
    let mut bad = ArchOptions::default();
    bad.start_pose.rotation_deg[1] = f64::INFINITY;
    assert!(arches(&bad).is_err());
}

#[test]
fn neighbouring_crowns_do_not_intersect() {
    let p = pair();
    for (mesh, quadrants) in [(&p.lower, [3u8, 4]), (&upper_at_truth(), [1, 2])] {
        let crown = |fdi: u8| common::labelled_part(mesh, &format!("tooth_{fdi}")).unwrap();
        // Pairs along the arch, including the two central incisors across the midline.
        let mut pairs = vec![(10 * quadrants[0] + 1, 10 * quadrants[1] + 1)];
        for q in quadrants {
            for i in 1..7 {
                pairs.push((10 * q + i, 10 * q + i + 1));
            }
        }
        for (a, b) in pairs {
            let (ca, cb) = (crown(a), crown(b));
            let bvh = Bvh::build(&cb);
            let gap = ca
                .positions()
                .iter()
                .map(|v| bvh.closest_point(v).unwrap().distance())
                .fold(f64::INFINITY, f64::min);
            let inside = ca.positions().iter().any(|v| common::inside_by_parity(&cb, v));
            assert!(!inside && gap > 0.05, "crowns {a} and {b}: gap {gap}, inside {inside}");
        }
    }
}
