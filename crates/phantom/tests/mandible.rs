//! The mandible phantom against its specification: closed, manifold, one component of genus 0,
//! dimensions inside the literature ranges of `docs/phantoms.md`, landmarks on the surface, linear
//! scaling, determinism and option errors.

mod common;

use jawcad_core::{Point3, Vector3};
use jawcad_phantom::mandible::{mandible, MandibleOptions, MandibleSdf};
use jawcad_phantom::PhantomError;

fn coarse() -> MandibleOptions {
    MandibleOptions { resolution_mm: 1.0, ..Default::default() }
}

#[test]
fn surface_is_closed_manifold_one_component_genus_zero() {
    let m = mandible(&coarse()).unwrap();
    assert!(m.mesh.n_triangles() > 10_000);
    common::closed_oriented_edges(&m.mesh).unwrap();
    assert_eq!(common::components(&m.mesh), 1);
    assert_eq!(common::genus(&m.mesh), 0);
    // Outward orientation: positive enclosed volume, and a plausible bone volume
    // (adult dentate mandibles, about 60–110 cm³ including the trabecular space).
    let v = m.mesh.signed_volume();
    assert!(v > 50_000.0 && v < 110_000.0, "volume {v} mm³");
}

/// Distance from `start` along `dir` (unit) to where the field becomes positive.
fn exit_distance(sdf: &MandibleSdf, start: &Point3, dir: &Vector3) -> f64 {
    let (mut a, mut b) = (0.0, 0.0);
    while sdf.distance(&(start + dir * b)) < 0.0 {
        a = b;
        b += 0.25;
    }
    for _ in 0..50 {
        let m = 0.5 * (a + b);
        if sdf.distance(&(start + dir * m)) < 0.0 {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

#[test]
fn dimensions_fall_in_the_documented_literature_ranges() {
    let m = mandible(&coarse()).unwrap();
    let sdf = MandibleSdf::new(1.0).unwrap();
    let l = &m.landmarks;
    let bb = m.mesh.bounding_box().unwrap();
    // Bicondylar width: the condyles' lateral poles are the widest points (100–125 mm).
    let bicondylar = bb.extent().x;
    assert!((100.0..=125.0).contains(&bicondylar), "bicondylar {bicondylar}");
    let poles = (l.condyle_lateral_pole.left - l.condyle_lateral_pole.right).norm();
    assert!((poles - bicondylar).abs() < 1.5, "poles {poles} vs box {bicondylar}");
    // Bigonial width 88–104 mm.
    let bigonial = (l.gonion.left - l.gonion.right).norm();
    assert!((88.0..=104.0).contains(&bigonial), "bigonial {bigonial}");
    // Ramus height (condylion–gonion) 50–65 mm.
    for (c, g) in [(l.condylion.left, l.gonion.left), (l.condylion.right, l.gonion.right)] {
        let h = (c - g).norm();
        assert!((50.0..=65.0).contains(&h), "ramus height {h}");
    }
    // Symphysis height (infradentale–menton) 28–36 mm.
    let sym = (l.bite_incisal - l.menton).norm();
    assert!((28.0..=36.0).contains(&sym), "symphysis height {sym}");
    // Body height at the first molar, perpendicular to the mandibular plane (25° to x–y): 25–32 mm.
    let th = 25f64.to_radians();
    let down = Vector3::new(0.0, th.sin(), -th.cos());
    let crest = l.bite_first_molar.left + (-down) * 0.01;
    let height = exit_distance(&sdf, &(crest + down * 0.02), &down) + 0.01;
    assert!((25.0..=32.0).contains(&height), "body height at M1 {height}");
    // Body thickness at the first molar, at mid-height: the narrowest horizontal chord (10–15 mm).
    let mid = crest + down * (0.5 * height);
    let mut thick = f64::INFINITY;
    for deg in 0..180 {
        let a = (deg as f64).to_radians();
        let dir = Vector3::new(a.cos(), a.sin() * th.cos(), a.sin() * th.sin());
        thick = thick.min(exit_distance(&sdf, &mid, &dir) + exit_distance(&sdf, &mid, &-dir));
    }
    assert!((10.0..=15.0).contains(&thick), "body thickness at M1 {thick}");
    // Gonial angle in the lateral projection (y–z plane), approximated by the angle
    // condylion–gonion–menton (115–135°).
    let yz = |v: Vector3| Vector3::new(0.0, v.y, v.z).normalize();
    let a = yz(l.condylion.left - l.gonion.left);
    let b = yz(l.menton - l.gonion.left);
    let angle = a.dot(&b).acos().to_degrees();
    assert!((115.0..=135.0).contains(&angle), "gonial angle {angle}");
    // Sigmoid notch below the condylion–coronoid line by 10–16 mm.
    let (c, k, n) = (l.condylion.left, l.coronoid_tip.left, l.sigmoid_notch.left);
    let depth = (n - c).cross(&(k - c)).norm() / (k - c).norm();
    assert!((10.0..=16.0).contains(&depth), "notch depth {depth}");
    eprintln!(
        "bicondylar {bicondylar:.1} bigonial {bigonial:.1} ramus {:.1} symphysis {sym:.1} \
         M1 height {height:.1} M1 thickness {thick:.1} gonial {angle:.1} notch {depth:.1}",
        (l.condylion.left - l.gonion.left).norm()
    );
    // Mirror symmetry of the landmarks.
    assert!((l.gonion.left.x + l.gonion.right.x).abs() < 1e-9);
}

#[test]
fn landmarks_lie_on_the_surface_and_on_the_right_sides() {
    let m = mandible(&MandibleOptions { resolution_mm: 0.8, ..Default::default() }).unwrap();
    let sdf = MandibleSdf::new(1.0).unwrap();
    for (name, p) in m.landmarks.surface_points() {
        assert!(sdf.distance(&p).abs() < 1e-3, "{name} is off the zero level set");
        let d = common::distance_to_mesh(&m.mesh, &p);
        assert!(d < 0.1, "{name} is {d} mm from the mesh");
        if name.ends_with("_left") {
            assert!(p.x > 0.0, "{name} not on the left");
        }
    }
    let l = &m.landmarks;
    // Frame: the origin is the midpoint of the condyle centres.
    let mid = (l.condyle_center.left.coords + l.condyle_center.right.coords) * 0.5;
    assert!(mid.norm() < 1e-9);
    assert!(sdf.distance(&l.condyle_center.left) < -3.0);
    // Anatomical order: chin anterior (−y) and low, condyles high, muscles where they belong.
    assert!(l.pogonion.y < l.bite_first_molar.left.y && l.menton.z < l.gonion.left.z);
    assert!(l.condylion.left.z > l.coronoid_tip.left.z - 10.0);
    assert!(l.muscles.masseter_superficial.left.x > l.muscles.medial_pterygoid.left.x);
}

#[test]
fn scale_scales_the_bounding_box_linearly() {
    let a = mandible(&MandibleOptions { scale: 1.0, resolution_mm: 1.2 }).unwrap();
    let b = mandible(&MandibleOptions { scale: 0.8, resolution_mm: 0.96 }).unwrap();
    let (ea, eb) = (a.mesh.bounding_box().unwrap().extent(), b.mesh.bounding_box().unwrap().extent());
    for i in 0..3 {
        assert!((eb[i] / ea[i] - 0.8).abs() < 0.01, "axis {i}: {} vs {}", eb[i], ea[i]);
    }
    // Same grid relative to the shape: the scaled mesh is the scaled mesh, vertex for vertex.
    assert_eq!(a.mesh.n_vertices(), b.mesh.n_vertices());
    let la = a.landmarks.gonion.left.coords * 0.8;
    assert!((la - b.landmarks.gonion.left.coords).norm() < 1e-6);
}

#[test]
fn output_is_deterministic_and_bad_options_are_refused() {
    let a = mandible(&MandibleOptions { resolution_mm: 2.0, ..Default::default() }).unwrap();
    let b = mandible(&MandibleOptions { resolution_mm: 2.0, ..Default::default() }).unwrap();
    assert_eq!(a, b);
    let e = mandible(&MandibleOptions { resolution_mm: -1.0, ..Default::default() }).unwrap_err();
    assert!(matches!(e, PhantomError::InvalidOption { option: "MandibleOptions::resolution_mm", .. }));
    let e = mandible(&MandibleOptions { scale: f64::NAN, ..Default::default() }).unwrap_err();
    assert!(matches!(e, PhantomError::InvalidOption { option: "MandibleOptions::scale", .. }));
    assert!(e.to_string().contains("scale"));
    let e = mandible(&MandibleOptions { resolution_mm: 0.05, ..Default::default() }).unwrap_err();
    assert!(matches!(e, PhantomError::GridTooLarge { option: "MandibleOptions::resolution_mm", .. }));
}

#[test]
fn output_does_not_depend_on_the_thread_count() {
    let o = MandibleOptions { resolution_mm: 1.5, ..Default::default() };
    let run = |n: usize| {
        rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap().install(|| mandible(&o).unwrap())
    };
    assert_eq!(run(1), run(3));
}
