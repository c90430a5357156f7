//! The plate paper's curve steps against closed forms: snapping onto a sphere, pairing of parallel and
//! concentric curves, the swept frame on circles and helices (and its equivalence with the paper's
//! Euler rotations, Eqs. 2–12), and the half-widths of Eqs. 14–15.

// Index loops read closer to the formulas they check (sample i of several parallel lists).
#![allow(clippy::needless_range_loop)]

use jawcad_core::{Point3, Vector3};
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::primitives::icosphere;
use jawcad_plate::frame::{
    frames_from_guide, frames_from_guide_with, frames_from_normals, frames_paper_euler,
    paper_euler_rectangles, seated_offsets, FrameOptions, PaperRectangle, TangentRule, PAPER_RECTANGLE,
};
use jawcad_plate::pairing::pair_by_least_distance;
use jawcad_plate::snap::{snap_to_surface, surface_normals_at};
use jawcad_plate::sweep::section_rectangles;
use jawcad_plate::width::{
    end_disc_centres, half_widths, half_widths_with, BossRule, EndShape, WidthOptions,
};
use jawcad_plate::PlateError;
use std::f64::consts::PI;

/// Deterministic unit directions (a Fibonacci sphere, offset so no point is a mesh vertex).
fn directions(n: usize) -> Vec<Vector3> {
    let golden = PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * i as f64 + 0.1234;
            Vector3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

#[test]
fn snapping_onto_an_icosahedron_vertex_is_exact() {
    // Level 0 is the regular icosahedron: by its 5-fold symmetry the angle-weighted normal at a vertex
    // is the radial direction, and a point straight above a vertex snaps onto it.
    let c = Point3::new(10.0, -5.0, 2.0);
    let r = 7.0;
    let m = icosphere(c, r, 0);
    let bvh = Bvh::build(&m);
    let q: Vec<Point3> = m.positions().iter().map(|p| c + (p - c) * 2.0).collect();
    let s = snap_to_surface(&m, &bvh, &q);
    for (i, p) in m.positions().iter().enumerate() {
        assert!((s.points[i] - p).norm() < 1e-12, "vertex {i}");
        assert!((s.normals[i] - (p - c) / r).norm() < 1e-12, "normal {i}");
        assert!((s.distances_mm[i] - r).abs() < 1e-12);
    }
}

#[test]
fn snapping_onto_an_icosphere_lands_between_inradius_and_radius_with_radial_normals() {
    let c = Point3::new(1.0, 2.0, 3.0);
    let r = 20.0;
    let m = icosphere(c, r, 4);
    let bvh = Bvh::build(&m);
    // Independent bounds from the mesh: every snapped point is on a face, so its radius lies between
    // the smallest face-plane distance from the centre and r; the interpolated normal is a convex
    // combination of vertex normals within one triangle, so its angle to the radial direction is at
    // most the largest angle a triangle's corners subtend at the centre (plus the vertex normals'
    // own deviation, bounded the same way).
    let mut r_in = f64::INFINITY;
    let mut max_corner_angle: f64 = 0.0;
    for t in 0..m.n_triangles() {
        let [a, b, cc] = m.triangle(t);
        let n = (b - a).cross(&(cc - a)).normalize();
        r_in = r_in.min((a - c).dot(&n));
        for (p, q) in [(a, b), (b, cc), (cc, a)] {
            max_corner_angle = max_corner_angle.max((p - c).angle(&(q - c)));
        }
    }
    let dirs = directions(500);
    let q: Vec<Point3> = dirs.iter().map(|d| c + d * (2.0 * r)).collect();
    let s = snap_to_surface(&m, &bvh, &q);
    for i in 0..dirs.len() {
        let rad = (s.points[i] - c).norm();
        assert!(rad >= r_in - 1e-9 && rad <= r + 1e-9, "radius {rad} outside [{r_in}, {r}]");
        assert!((s.distances_mm[i] - (q[i] - s.points[i]).norm()).abs() < 1e-12);
        assert!(s.distances_mm[i] >= r - 1e-9 && s.distances_mm[i] <= 2.0 * r - r_in + 1e-9);
        let radial = (s.points[i] - c) / rad;
        let ang = s.normals[i].angle(&radial);
        assert!(ang <= 2.0 * max_corner_angle, "normal {i} is {ang} rad off radial");
        assert!((s.normals[i].norm() - 1.0).abs() < 1e-12);
    }
    // Points inside the sphere get outward normals too.
    let inner: Vec<Point3> = dirs.iter().map(|d| c + d * (0.5 * r)).collect();
    let ni = surface_normals_at(&m, &bvh, &inner);
    for (d, n) in dirs.iter().zip(&ni) {
        assert!(n.dot(d) > 0.99);
    }
}

#[test]
fn snapped_normals_are_continuous_across_an_edge() {
    // Two points a hair apart on either side of an edge: their face normals differ by the dihedral
    // angle (several degrees at level 2), the interpolated normals by almost nothing.
    let c = Point3::origin();
    let m = icosphere(c, 10.0, 2);
    let bvh = Bvh::build(&m);
    // Points a hair inside triangle 0 and inside its neighbour across edge (v0, v1).
    let [i0, i1, i2] = m.triangles()[0];
    let (t1, other) = m
        .triangles()
        .iter()
        .enumerate()
        .skip(1)
        .find_map(|(t, tri)| {
            (tri.contains(&i0) && tri.contains(&i1))
                .then(|| (t, *tri.iter().find(|&&v| v != i0 && v != i1).unwrap()))
        })
        .unwrap();
    let p = m.positions();
    let mid = Point3::from((p[i0 as usize].coords + p[i1 as usize].coords) * 0.5);
    let q = [mid + (p[i2 as usize] - mid) * 1e-7, mid + (p[other as usize] - mid) * 1e-7];
    let s = snap_to_surface(&m, &bvh, &q);
    assert_eq!((s.triangles[0], s.triangles[1] as usize), (0, t1));
    let f0 = m.face_normal_scaled(s.triangles[0] as usize).normalize();
    let f1 = m.face_normal_scaled(s.triangles[1] as usize).normalize();
    assert!(f0.angle(&f1) > 1f64.to_radians());
    assert!(s.normals[0].angle(&s.normals[1]) < 1e-6);
}

#[test]
fn pairing_parallel_lines_gives_the_foot_of_the_perpendicular() {
    let c1: Vec<Point3> = (0..=14).map(|i| Point3::new(0.7 * i as f64, 0.0, 0.0)).collect();
    // A sparse C2 on the parallel line y = 2, z = 1: vertex-only pairing would give only 3 points.
    let c2 = [Point3::new(-1.0, 2.0, 1.0), Point3::new(3.0, 2.0, 1.0), Point3::new(11.0, 2.0, 1.0)];
    let p = pair_by_least_distance(&c1, &c2);
    for (a, b) in c1.iter().zip(&p) {
        assert!((b - Point3::new(a.x, 2.0, 1.0)).norm() < 1e-12);
    }
}

#[test]
fn pairing_concentric_arcs_matches_the_chord_closed_form() {
    let (r1, r2) = (10.0, 12.0);
    let c1: Vec<Point3> = (0..=50)
        .map(|i| {
            let t = i as f64 / 50.0;
            Point3::new(r1 * t.cos(), r1 * t.sin(), 0.0)
        })
        .collect();
    let nc2 = 9;
    let (a0, a1) = (-0.2f64, 1.2f64);
    let ang = |j: usize| a0 + (a1 - a0) * j as f64 / (nc2 - 1) as f64;
    let c2: Vec<Point3> = (0..nc2).map(|j| Point3::new(r2 * ang(j).cos(), r2 * ang(j).sin(), 0.0)).collect();
    let p = pair_by_least_distance(&c1, &c2);
    let delta = 0.5 * (a1 - a0) / (nc2 - 1) as f64;
    for (i, q) in p.iter().enumerate() {
        let th = i as f64 / 50.0;
        // The chord whose angular span holds θ: its line is {x : x·m = r2 cos δ}, m at the mid angle.
        let j = (((th - a0) / (2.0 * delta)).floor() as usize).min(nc2 - 2);
        let mid = 0.5 * (ang(j) + ang(j + 1));
        let m = Vector3::new(mid.cos(), mid.sin(), 0.0);
        let pt = Vector3::new(r1 * th.cos(), r1 * th.sin(), 0.0);
        let foot = pt - m * (pt.dot(&m) - r2 * delta.cos());
        assert!((q.coords - foot).norm() < 1e-12, "point {i}");
    }
}

fn assert_orthonormal_right_handed(f: &jawcad_plate::frame::Frame) {
    for v in [f.tangent, f.width_dir, f.thickness_dir] {
        assert!((v.norm() - 1.0).abs() < 1e-12);
    }
    assert!(f.tangent.dot(&f.width_dir).abs() < 1e-12);
    assert!(f.tangent.dot(&f.thickness_dir).abs() < 1e-12);
    assert!(f.width_dir.dot(&f.thickness_dir).abs() < 1e-12);
    assert!((f.tangent.cross(&f.width_dir) - f.thickness_dir).norm() < 1e-12);
}

#[test]
fn frames_on_a_circle_are_exact() {
    let rho = 15.0;
    let n = 40;
    let th = |i: usize| 0.05 * i as f64;
    let c1: Vec<Point3> = (0..n).map(|i| Point3::new(rho * th(i).cos(), rho * th(i).sin(), 4.0)).collect();
    let c2: Vec<Point3> =
        (0..n).map(|i| Point3::new((rho + 3.0) * th(i).cos(), (rho + 3.0) * th(i).sin(), 4.0)).collect();
    let f = frames_from_guide(&c1, &c2).unwrap();
    for (i, fr) in f.iter().enumerate() {
        assert_orthonormal_right_handed(fr);
        assert_eq!(fr.origin, c1[i]);
        let er = Vector3::new(th(i).cos(), th(i).sin(), 0.0);
        assert!(fr.width_dir.dot(&er) > 0.999, "width toward C2");
        if i > 0 && i + 1 < n {
            assert!((fr.width_dir - er).norm() < 1e-12);
            // The central difference of a uniformly sampled circle is along the exact tangent.
            let et = Vector3::new(-th(i).sin(), th(i).cos(), 0.0);
            assert!((fr.tangent - et).norm() < 1e-12);
            assert!((fr.thickness_dir + Vector3::z()).norm() < 1e-12);
        }
    }
    // The ends are one-sided: the chord direction, half a step (0.025 rad) off the true tangent.
    let et0 = Vector3::new(0.0, 1.0, 0.0);
    assert!((f[0].tangent.angle(&et0) - 0.025).abs() < 1e-12);
}

#[test]
fn frames_on_a_helix_match_the_central_difference_closed_form() {
    let (rho, pitch, h) = (8.0, 2.0, 0.1);
    let n = 60;
    let c = |s: f64| Point3::new(rho * s.cos(), rho * s.sin(), pitch * s);
    let c1: Vec<Point3> = (0..n).map(|i| c(h * i as f64)).collect();
    // C2 = C1 + 3 e_r + 0.7 t: the tangential part must not tilt the rectangle.
    let tc = |s: f64| Vector3::new(-rho * s.sin() * h.sin(), rho * s.cos() * h.sin(), pitch * h).normalize();
    let er = |s: f64| Vector3::new(s.cos(), s.sin(), 0.0);
    let c2: Vec<Point3> = (0..n)
        .map(|i| {
            let s = h * i as f64;
            c1[i] + er(s) * 3.0 + tc(s) * 0.7
        })
        .collect();
    let f = frames_from_guide(&c1, &c2).unwrap();
    for i in 1..n - 1 {
        let s = h * i as f64;
        assert_orthonormal_right_handed(&f[i]);
        // (c(s+h) − c(s−h)) ∝ (−ρ sin s sin h, ρ cos s sin h, p h) exactly.
        assert!((f[i].tangent - tc(s)).norm() < 1e-12);
        // Within O(h²) of the true tangent.
        let exact = Vector3::new(-rho * s.sin(), rho * s.cos(), pitch).normalize();
        assert!(f[i].tangent.angle(&exact) < h * h);
        assert!((f[i].width_dir - er(s)).norm() < 1e-12);
    }
}

/// Curves on which to compare the two constructions, including a vertical stretch (tangent along +z,
/// where the Euler azimuth is atan2(0, 0)) and guide vectors with components along the tangent.
fn test_curves() -> Vec<(Vec<Point3>, Vec<Point3>)> {
    let mut out = Vec::new();
    // A helix with a guide that leans forward.
    let c1: Vec<Point3> = (0..80)
        .map(|i| {
            let s = 0.07 * i as f64;
            Point3::new(9.0 * s.cos(), 9.0 * s.sin(), 1.5 * s)
        })
        .collect();
    let c2: Vec<Point3> = c1
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let s = 0.07 * i as f64;
            p + Vector3::new(2.0 * s.cos(), 2.0 * s.sin(), 0.5) + Vector3::new(0.3, -0.2, 0.1) * s
        })
        .collect();
    out.push((c1, c2));
    // A wavy mandible-like curve in 3-D with a guide below it.
    let c1: Vec<Point3> = (0..120)
        .map(|i| {
            let s = i as f64 * 0.5;
            Point3::new(s, 10.0 * (0.05 * s).sin(), 3.0 * (0.11 * s).cos())
        })
        .collect();
    let c2: Vec<Point3> = c1.iter().map(|p| p + Vector3::new(0.4, 0.3 * (p.x * 0.2).cos(), -4.0)).collect();
    out.push((c1, c2));
    // A vertical line (tangent exactly +z) and one going down (−z).
    let c1: Vec<Point3> = (0..10).map(|i| Point3::new(1.0, 2.0, i as f64)).collect();
    let c2: Vec<Point3> = c1.iter().map(|p| p + Vector3::new(0.6, -0.8, 0.25)).collect();
    out.push((c1, c2));
    let c1: Vec<Point3> = (0..10).map(|i| Point3::new(1.0, 2.0, -(i as f64))).collect();
    let c2: Vec<Point3> = c1.iter().map(|p| p + Vector3::new(-1.0, 0.0, 0.0)).collect();
    out.push((c1, c2));
    out
}

#[test]
fn frames_from_guide_equals_paper_euler() {
    let opts = FrameOptions { tangent: TangentRule::Backward };
    for (k, (c1, c2)) in test_curves().iter().enumerate() {
        for rect in [PAPER_RECTANGLE, PaperRectangle { width_mm: 7.0, thickness_mm: 1.2 }] {
            let f = frames_from_guide_with(c1, c2, &opts).unwrap();
            let ours = section_rectangles(&f, &vec![0.5 * rect.width_mm; f.len()], rect.thickness_mm, &[]);
            let paper = paper_euler_rectangles(c1, c2, &rect);
            assert_eq!(ours.len(), paper.len());
            for (i, (a, b)) in ours.iter().zip(&paper).enumerate() {
                for q in 0..4 {
                    assert!(
                        (a[q] - b[q]).norm() < 1e-9,
                        "curve {k} section {i} corner {q}: {} vs {}",
                        a[q],
                        b[q]
                    );
                }
            }
        }
        // The default rectangle of frames_paper_euler is the paper's 4.62 × 2 mm.
        let p = frames_paper_euler(c1, c2);
        let side = (p[3][0] - p[3][1]).norm();
        assert!((side - 4.62).abs() < 1e-12);
        assert!(((p[3][1] - p[3][2]).norm() - 2.0).abs() < 1e-12);
    }
}

#[test]
fn central_and_backward_tangents_agree_on_a_straight_line() {
    let c1: Vec<Point3> = (0..5).map(|i| Point3::new(i as f64, 2.0 * i as f64, 0.5)).collect();
    let c2: Vec<Point3> = c1.iter().map(|p| p + Vector3::new(0.0, 0.0, 3.0)).collect();
    let a = frames_from_guide(&c1, &c2).unwrap();
    let b = frames_from_guide_with(&c1, &c2, &FrameOptions { tangent: TangentRule::Backward }).unwrap();
    for (x, y) in a.iter().zip(&b) {
        assert!((x.tangent - y.tangent).norm() < 1e-15);
        assert!((x.tangent - Vector3::new(1.0, 2.0, 0.0) / 5f64.sqrt()).norm() < 1e-15);
        assert!((x.width_dir - Vector3::z()).norm() < 1e-15);
    }
}

#[test]
fn frame_errors_name_the_sample() {
    let c1 = vec![
        Point3::new(0.0, 0.0, 0.0),
        Point3::new(1.0, 0.0, 0.0),
        Point3::new(1.0, 0.0, 0.0),
        Point3::new(2.0, 0.0, 0.0),
    ];
    let c2: Vec<Point3> = c1.iter().map(|p| p + Vector3::y()).collect();
    match frames_from_guide(&c1, &c2) {
        Err(PlateError::Points { list, problem }) => {
            assert_eq!(list, "c1");
            assert!(problem.contains("samples 1 and 2"), "{problem}");
        }
        other => panic!("expected a points error, got {other:?}"),
    }
    // C2 straight ahead of C1 at sample 2: the guide is along the tangent.
    let c1: Vec<Point3> = (0..4).map(|i| Point3::new(i as f64, 0.0, 0.0)).collect();
    let mut c2: Vec<Point3> = c1.iter().map(|p| p + Vector3::y()).collect();
    c2[2] = Point3::new(5.0, 0.0, 0.0);
    let e = frames_from_guide(&c1, &c2).unwrap_err();
    assert!(e.to_string().contains("sample 2"), "{e}");
    assert!(frames_paper_euler(&c1, &c2)[2][0].x.is_nan());
    c2[2] = c1[2];
    assert!(frames_from_guide(&c1, &c2).unwrap_err().to_string().contains("coincide at sample 2"));
    assert!(frames_from_guide(&c1, &c2[..3]).is_err());
    // A curve that folds straight back: no central difference at the turning sample.
    let fold = [Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 0.0, 0.0), Point3::new(0.0, 0.0, 0.0)];
    let g: Vec<Point3> = fold.iter().map(|p| p + Vector3::y()).collect();
    assert!(frames_from_guide(&fold, &g).unwrap_err().to_string().contains("sample 1"));
}

#[test]
fn frames_from_normals_put_the_thickness_along_the_outward_normal() {
    // C1 a circle on the cylinder of axis z, normals radial: the width runs along the cylinder's axis.
    let rho = 12.0;
    let th = |i: usize| 0.1 * i as f64;
    let c1: Vec<Point3> = (0..20).map(|i| Point3::new(rho * th(i).cos(), rho * th(i).sin(), 0.0)).collect();
    let nrm: Vec<Vector3> = (0..20).map(|i| Vector3::new(th(i).cos(), th(i).sin(), 0.0)).collect();
    let f = frames_from_normals(&c1, &nrm).unwrap();
    for (i, fr) in f.iter().enumerate().skip(1).take(18) {
        assert_orthonormal_right_handed(fr);
        assert!((fr.thickness_dir - nrm[i]).norm() < 1e-12);
        assert!((fr.width_dir - Vector3::z()).norm() < 1e-12);
    }
    let off = seated_offsets(&f, &nrm, 2.0, 0.1);
    assert!(off.iter().all(|&o| (o - 1.1).abs() < 1e-15));
    // Frames whose thickness points into the bone get negative offsets.
    let inward: Vec<Vector3> = nrm.iter().map(|n| -n).collect();
    assert!(seated_offsets(&f, &inward, 2.0, 0.1).iter().all(|&o| (o + 1.1).abs() < 1e-15));
    let mut bad = nrm.clone();
    bad[4] = Vector3::new(-th(4).sin(), th(4).cos(), 0.0) * 2.0; // along the tangent
    assert!(frames_from_normals(&c1, &bad).unwrap_err().to_string().contains("sample 4"));
}

/// Eq. 15 as printed: (D/2) sin(acos(k / (D/2))).
fn eq15(k: f64, d: f64) -> f64 {
    0.5 * d * (k / (0.5 * d)).acos().sin()
}

#[test]
fn half_widths_follow_eqs_14_15() {
    let (h, d) = (2.31, 7.0);
    let c1: Vec<Point3> = (0..=300).map(|i| Point3::new(0.1 * i as f64, 0.0, 0.0)).collect();
    // One hole on C1 at x = 15, one 2 mm off the curve at x = 25.
    let holes = [Point3::new(15.0, 0.0, 0.0), Point3::new(25.0, 2.0, 0.0)];
    let hw = half_widths(&c1, &holes, h, d, EndShape::Square);
    let lit = half_widths_with(
        &c1,
        &holes,
        &WidthOptions {
            half_width_mm: h,
            boss_diameter_mm: d,
            ends: EndShape::Square,
            boss: BossRule::PaperLiteral,
        },
    );
    for (i, p) in c1.iter().enumerate() {
        let k = holes.iter().map(|c| (p - c).norm()).fold(f64::INFINITY, f64::min);
        let (want_lit, want_max) = if k > 3.5 { (h, h) } else { (eq15(k, d), eq15(k, d).max(h)) };
        assert!((lit[i] - want_lit).abs() < 1e-12, "literal at x = {}", p.x);
        assert!((hw[i] - want_max).abs() < 1e-12, "max at x = {}", p.x);
    }
    // Hard numbers: the boss centre is D/2 wide; 3 mm from the centre the literal rule narrows the
    // plate to √(3.5² − 3²) = 1.8028 mm, below H.
    assert!((hw[150] - 3.5).abs() < 1e-12);
    assert!((lit[180] - 3.25f64.sqrt()).abs() < 1e-12);
    assert!((hw[180] - 2.31).abs() < 1e-12);
    // At x = 25 the hole is 2 mm away: √(3.5² − 2²) = √8.25.
    assert!((hw[250] - 8.25f64.sqrt()).abs() < 1e-12);
    assert!((hw[0] - h).abs() < 1e-12 && (hw[300] - h).abs() < 1e-12);
}

#[test]
fn rounded_ends_are_discs_of_the_boss_diameter() {
    let (h, d, tip) = (2.31, 7.0, 0.4);
    let c1: Vec<Point3> = (0..=300).map(|i| Point3::new(0.1 * i as f64, 0.0, 0.0)).collect();
    let e = end_disc_centres(&c1, d).unwrap();
    assert!((e[0] - Point3::new(3.5, 0.0, 0.0)).norm() < 1e-12);
    assert!((e[1] - Point3::new(26.5, 0.0, 0.0)).norm() < 1e-12);
    let hw = half_widths(&c1, &[], h, d, EndShape::Rounded { tip_half_width_mm: tip });
    let at = |x: f64| hw[(x * 10.0).round() as usize];
    assert!((at(0.0) - tip).abs() < 1e-12 && (at(30.0) - tip).abs() < 1e-12);
    assert!((at(1.0) - 6f64.sqrt()).abs() < 1e-12); // √(3.5² − 2.5²), below H: the rounded tip
    assert!((at(29.0) - 6f64.sqrt()).abs() < 1e-12);
    assert!((at(3.5) - 3.5).abs() < 1e-12);
    assert!((at(6.0) - 6f64.sqrt()).abs() < 1e-12); // inside the disc, past its centre: max(H, circle)
    assert!((at(6.6) - h).abs() < 1e-12); // √(3.5² − 3.1²) = 1.62 < H
    assert!((at(15.0) - h).abs() < 1e-12);
    assert!((at(0.1) - eq15(3.4, d)).abs() < 1e-12);
}
