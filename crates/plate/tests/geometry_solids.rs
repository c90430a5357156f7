//! The plate paper's solid steps against closed forms: the separating-axis test (Eqs. 16–24) on
//! hand-made pairs and against an independent segment–polygon reference, the removal of crossing
//! rectangles, the swept plate (a box, a Pappus arc, a disc-ended plate with bosses) and the
//! countersunk cutter (n-gon frustum volumes).

// Index loops read closer to the formulas they check (sample i of several parallel lists).
#![allow(clippy::needless_range_loop)]

use jawcad_core::{Point3, Vector3};
use jawcad_mesh::check::{check, CheckOptions};
use jawcad_mesh::TriMesh;
use jawcad_plate::cutter::{
    countersink_cone_height_mm, countersunk_cutter, cutter_profile, hole_on_plate, CutterSpec,
};
use jawcad_plate::frame::{frames_from_guide, Frame};
use jawcad_plate::pairing::pair_by_least_distance;
use jawcad_plate::sat::{rectangles_intersect, remove_intersecting, PairScope, SatOptions};
use jawcad_plate::sweep::{section_rectangles, sweep_plate, SweepOptions};
use jawcad_plate::width::{half_widths, EndShape};
use std::f64::consts::PI;

fn p(x: f64, y: f64, z: f64) -> Point3 {
    Point3::new(x, y, z)
}

/// An axis-free rectangle: centre, two half-axis vectors.
fn rect(c: Point3, u: Vector3, v: Vector3) -> [Point3; 4] {
    [c + u + v, c - u + v, c - u - v, c + u - v]
}

#[test]
fn sat_hand_made_pairs() {
    let sq = rect(p(0.0, 0.0, 0.0), Vector3::x(), Vector3::y());
    // Parallel planes 1 mm apart.
    assert!(!rectangles_intersect(&sq, &rect(p(0.0, 0.0, 1.0), Vector3::x(), Vector3::y())));
    // Crossing at right angles through each other's interior.
    assert!(rectangles_intersect(&sq, &rect(p(0.0, 0.0, 0.0), Vector3::x(), Vector3::z())));
    // A small square piercing the interior without any edge crossing an edge.
    assert!(rectangles_intersect(&sq, &rect(p(0.1, 0.2, 0.0), Vector3::x() * 0.2, Vector3::z() * 0.5)));
    // The same, lifted clear above.
    assert!(!rectangles_intersect(&sq, &rect(p(0.1, 0.2, 0.6), Vector3::x() * 0.2, Vector3::z() * 0.5)));
    // Coplanar overlapping and coplanar separated.
    assert!(rectangles_intersect(&sq, &rect(p(1.5, 1.5, 0.0), Vector3::x(), Vector3::y())));
    assert!(!rectangles_intersect(&sq, &rect(p(3.5, 0.0, 0.0), Vector3::x(), Vector3::y())));
    // Coplanar diamond beyond the corner (1, 1): only the diamond's in-plane edge normal (1, 1)/√2
    // separates them (x and y projections overlap).
    let s = 1.2 / 2f64.sqrt();
    let diamond = rect(p(1.9, 1.9, 0.0), Vector3::new(s, s, 0.0), Vector3::new(-s, s, 0.0));
    assert!(!rectangles_intersect(&sq, &diamond));
    let diamond_in = rect(p(1.6, 1.6, 0.0), Vector3::new(s, s, 0.0), Vector3::new(-s, s, 0.0));
    assert!(rectangles_intersect(&sq, &diamond_in));
    // Touching: a shared edge (coplanar), a shared corner (perpendicular): closed sets intersect.
    assert!(rectangles_intersect(&sq, &rect(p(2.0, 0.0, 0.0), Vector3::x(), Vector3::y())));
    let corner = [p(1.0, 1.0, 0.0), p(1.0, 2.0, 0.0), p(1.0, 2.0, 1.0), p(1.0, 1.0, 1.0)];
    assert!(rectangles_intersect(&sq, &corner));
    let near = corner.map(|q| q + Vector3::new(0.01, 0.0, 0.0));
    assert!(!rectangles_intersect(&sq, &near));
    // Within a contact gap they count.
    let out = remove_intersecting(&[sq, near], &SatOptions { contact_gap_mm: 0.05, ..SatOptions::default() });
    assert_eq!(out.removed, vec![0]);
    // Skew squares whose only separating directions are edge × edge cross products.
    let a = rect(p(0.0, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0), Vector3::new(0.0, 1.0, 1.0));
    let b = rect(p(0.0, 0.0, 0.0), Vector3::new(0.0, 1.0, 0.0), Vector3::new(1.0, 0.0, -1.0));
    let shift = (Vector3::new(1.0, 0.0, 0.0).cross(&Vector3::new(0.0, 1.0, 0.0))).normalize();
    assert!(rectangles_intersect(&a, &b));
    let far = b.map(|q| q + shift * 3.0);
    assert!(!rectangles_intersect(&a, &far));
}

/// Independent reference for non-coplanar convex quads: they intersect iff an edge of one meets the
/// other (filled) quad.
fn reference_intersect(a: &[Point3; 4], b: &[Point3; 4]) -> bool {
    fn seg_hits(p0: &Point3, p1: &Point3, q: &[Point3; 4]) -> bool {
        let n = (q[1] - q[0]).cross(&(q[2] - q[0]));
        let (d0, d1) = ((p0 - q[0]).dot(&n), (p1 - q[0]).dot(&n));
        if d0 * d1 > 0.0 || d0 == d1 {
            return false;
        }
        let x = p0 + (p1 - p0) * (d0 / (d0 - d1));
        (0..4).all(|k| (q[(k + 1) % 4] - q[k]).cross(&(x - q[k])).dot(&n) >= 0.0)
            || (0..4).all(|k| (q[(k + 1) % 4] - q[k]).cross(&(x - q[k])).dot(&n) <= 0.0)
    }
    (0..4).any(|k| seg_hits(&a[k], &a[(k + 1) % 4], b)) || (0..4).any(|k| seg_hits(&b[k], &b[(k + 1) % 4], a))
}

#[test]
fn sat_agrees_with_an_edge_polygon_reference_on_random_pairs() {
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut v = || Vector3::new(rnd(), rnd(), rnd());
    let (mut hits, mut misses) = (0, 0);
    for _ in 0..3000 {
        let mk = |c: Vector3, u: Vector3, w: Vector3| {
            let u = u * 0.8;
            let w = w - u * (w.dot(&u) / u.norm_squared());
            rect(Point3::from(c * 0.9), u, w * 0.6)
        };
        let a = mk(v(), v(), v());
        let b = mk(v(), v(), v());
        let want = reference_intersect(&a, &b);
        assert_eq!(rectangles_intersect(&a, &b), want, "{a:?} {b:?}");
        if want {
            hits += 1
        } else {
            misses += 1
        }
    }
    assert!(hits > 300 && misses > 300, "{hits} {misses}");
}

/// Frames of a planar path in the xy-plane with the width in the plane (toward +z × tangent side).
fn planar_frames(c1: &[Point3]) -> Vec<Frame> {
    let n = c1.len();
    let mut c2 = Vec::with_capacity(n);
    for i in 0..n {
        let t = c1[(i + 1).min(n - 1)] - c1[i.saturating_sub(1)];
        c2.push(c1[i] + Vector3::z().cross(&t).normalize());
    }
    frames_from_guide(c1, &c2).unwrap()
}

#[test]
fn smooth_arc_keeps_every_rectangle_and_a_kink_loses_the_crossing_ones() {
    // An arc of radius 20 mm, plate 4.62 mm wide in the bending plane: consecutive sections are a
    // step apart along the tangent and never meet.
    let arc: Vec<Point3> = (0..200)
        .map(|i| {
            let t = 0.01 * i as f64;
            p(20.0 * t.cos(), 20.0 * t.sin(), 0.0)
        })
        .collect();
    let f = planar_frames(&arc);
    let r = section_rectangles(&f, &vec![2.31; f.len()], 2.0, &[]);
    let out = remove_intersecting(&r, &SatOptions::default());
    assert!(out.removed.is_empty());
    assert!(out.pairs_tested > 0 && out.pairs_tested < 200 * 30, "pruning: {}", out.pairs_tested);
    assert!(out.kept.iter().all(|&k| k));

    // Two straight legs meeting at a right angle: the sections within about a half-width of the
    // corner cross the sections of the other leg.
    let mut kink: Vec<Point3> = (0..=50).map(|i| p(-10.0 + 0.2 * i as f64, 0.0, 0.0)).collect();
    kink.extend((1..=50).map(|i| p(0.0, 0.2 * i as f64, 0.0)));
    let f = planar_frames(&kink);
    let r = section_rectangles(&f, &vec![2.31; f.len()], 2.0, &[]);
    let out = remove_intersecting(&r, &SatOptions::default());
    assert!(!out.removed.is_empty());
    // Every removed section is near the corner (index 50), and what is left is pairwise disjoint
    // (checked by brute force over all pairs).
    for &i in &out.removed {
        assert!((i as i64 - 50).abs() <= 14, "removed {i}");
        assert!((r[i][0] - kink[50]).norm() < 2.31 * 2.0 + 2.0);
    }
    let kept: Vec<usize> = (0..r.len()).filter(|&i| out.kept[i]).collect();
    for (x, &i) in kept.iter().enumerate() {
        for &j in &kept[x + 1..] {
            assert!(!rectangles_intersect(&r[i], &r[j]), "{i} {j} still intersect");
        }
    }
    // The first removal has the highest count of intersecting partners.
    let deg = |i: usize| out.intersecting_pairs.iter().filter(|&&(a, b)| a == i || b == i).count();
    let first = out.removed[0];
    assert!((0..r.len()).all(|i| deg(i) < deg(first) || (deg(i) == deg(first) && i >= first)));
}

#[test]
fn far_apart_indices_are_tested_too_and_ties_go_to_the_lowest_index() {
    // A lemniscate of Gerono (x = a sin t, y = a sin t cos t; radius of curvature ≥ a = 20 mm) for
    // t in [−0.5, π + 0.5]: it passes the origin at t = 0 and t = π, crossing itself at right angles,
    // so sections about 250 indices apart cross while neighbours never meet.
    let c: Vec<Point3> = (0..=300)
        .map(|i| {
            let t = -0.5 + (PI + 1.0) * i as f64 / 300.0;
            p(20.0 * t.sin(), 20.0 * t.sin() * t.cos(), 0.0)
        })
        .collect();
    let n = c.len();
    let mut c2 = Vec::new();
    for q in &c {
        c2.push(q + Vector3::z());
    }
    let f = frames_from_guide(&c, &c2).unwrap();
    let r = section_rectangles(&f, &vec![2.31; n], 2.0, &[]);
    let all = remove_intersecting(&r, &SatOptions::default());
    let cons =
        remove_intersecting(&r, &SatOptions { scope: PairScope::ConsecutiveOnly, ..SatOptions::default() });
    assert!(cons.removed.is_empty());
    assert!(!all.removed.is_empty());
    assert!(all.intersecting_pairs.iter().all(|&(i, j)| j - i > 200));
    // Only sections near the crossing go (the origin is at t = 0 and t = π: i ≈ 36 and i ≈ 264).
    assert!(all.removed.iter().all(|&i| c[i].coords.norm() < 4.0), "{:?}", all.removed);
    // Ties: two equal overlapping squares and a lone one: the lower index of the pair goes.
    let sq = rect(p(0.0, 0.0, 0.0), Vector3::x(), Vector3::y());
    let sq2 = rect(p(0.5, 0.0, 0.0), Vector3::x(), Vector3::y());
    let lone = rect(p(9.0, 0.0, 0.0), Vector3::x(), Vector3::y());
    let out = remove_intersecting(&[lone, sq, sq2], &SatOptions::default());
    assert_eq!(out.removed, vec![1]);
    assert_eq!(out.kept, vec![true, false, true]);
}

fn opts(t: f64, m: usize, k: usize) -> SweepOptions {
    SweepOptions { thickness_mm: t, width_segments: m, thickness_segments: k, offset_mm: Vec::new() }
}

fn assert_solid(mesh: &TriMesh) -> jawcad_mesh::check::CheckReport {
    let r = check(mesh, &CheckOptions::default());
    assert!(r.is_valid_solid(), "{:?}", r.problems());
    assert_eq!(r.genus, Some(0));
    assert!(r.angle_deg.min >= 1.0, "min angle {}", r.angle_deg.min);
    assert!(r.edge_length.min >= 1e-3, "min edge {}", r.edge_length.min);
    r
}

#[test]
fn straight_sweep_is_an_exact_box() {
    let (l, w, t) = (30.0, 4.62, 2.0);
    let n = 61;
    let frames: Vec<Frame> = (0..n)
        .map(|i| Frame {
            origin: p(l * i as f64 / (n - 1) as f64, 5.0, -3.0),
            tangent: Vector3::x(),
            width_dir: Vector3::y(),
            thickness_dir: Vector3::z(),
        })
        .collect();
    let hw = vec![0.5 * w; n];
    let mesh = sweep_plate(&frames, &hw, &vec![true; n], &opts(t, 6, 3)).unwrap();
    let rep = assert_solid(&mesh);
    assert!((mesh.signed_volume() - l * w * t).abs() < 1e-9);
    assert!((mesh.area() - 2.0 * (l * w + l * t + w * t)).abs() < 1e-9);
    let bb = mesh.bounding_box().unwrap();
    assert!(
        (bb.min - p(0.0, 5.0 - 0.5 * w, -4.0)).norm() < 1e-12
            && (bb.max - p(l, 5.0 + 0.5 * w, -2.0)).norm() < 1e-12
    );
    // Vertices: 61 rings of 2 (6 + 3) plus 2 × (5 · 2) cap interiors; triangles 2·18·60 + 2·2·18.
    assert_eq!(rep.n_vertices, 61 * 18 + 20);
    assert_eq!(rep.n_triangles, 2 * 18 * 60 + 4 * 18);
    // Face labels: the +thickness face is the top (z = −2), L × W of it.
    let lab = mesh.face_labels().unwrap();
    assert_eq!(lab.names[0], "thickness_plus");
    let top_area: f64 = (0..mesh.n_triangles())
        .filter(|&t| lab.per_triangle[t] == 0)
        .map(|t| {
            assert!(mesh.triangle(t).iter().all(|q| (q.z + 2.0).abs() < 1e-12));
            0.5 * mesh.face_normal_scaled(t).norm()
        })
        .sum();
    assert!((top_area - l * w).abs() < 1e-9);
    let caps = lab.per_triangle.iter().filter(|&&x| x >= 4).count();
    assert_eq!(caps, 2 * 2 * 18);
    // Seated offset: the same box moved by the offset along the thickness direction.
    let mut o = opts(t, 6, 3);
    o.offset_mm = vec![1.1; n];
    let seated = sweep_plate(&frames, &hw, &vec![true; n], &o).unwrap();
    assert!((seated.bounding_box().unwrap().min.z - (-3.0 - 1.0 + 1.1)).abs() < 1e-12);
    assert!((seated.signed_volume() - l * w * t).abs() < 1e-9);
    // Frames whose tangents point backwards still give an outward solid.
    let back: Vec<Frame> =
        frames.iter().map(|f| Frame { tangent: -f.tangent, width_dir: -f.width_dir, ..*f }).collect();
    let b = sweep_plate(&back, &hw, &vec![true; n], &opts(t, 6, 3)).unwrap();
    assert!((b.signed_volume() - l * w * t).abs() < 1e-9);
}

#[test]
fn arc_sweep_matches_pappus_and_the_chordal_closed_form() {
    // A rectangle (width radial, thickness along z) swept along an arc of radius ρ through Θ in N
    // equal steps. Each step is a planar-faced wedge of volume A ρ sin Δθ and the faces are planar
    // trapezoids, so the mesh's volume and area have exact closed forms; Pappus (A ρ Θ) is the
    // smooth limit, within the relative bound Δθ²/6.
    let (rho, w, t) = (25.0, 2.31, 2.0);
    let (theta, n) = (1.3f64, 130usize);
    let dt = theta / n as f64;
    let frames: Vec<Frame> = (0..=n)
        .map(|i| {
            let a = dt * i as f64;
            let er = Vector3::new(a.cos(), a.sin(), 0.0);
            let et = Vector3::new(-a.sin(), a.cos(), 0.0);
            Frame { origin: Point3::from(er * rho), tangent: et, width_dir: er, thickness_dir: et.cross(&er) }
        })
        .collect();
    let mesh = sweep_plate(&frames, &vec![w; n + 1], &vec![true; n + 1], &opts(t, 8, 4)).unwrap();
    assert_solid(&mesh);
    let area_cs = 2.0 * w * t;
    let v_chordal = area_cs * rho * n as f64 * dt.sin();
    assert!((mesh.signed_volume() - v_chordal).abs() < 1e-9 * v_chordal);
    let pappus = area_cs * rho * theta;
    assert!((mesh.signed_volume() - pappus).abs() <= pappus * dt * dt / 6.0);
    let nf = n as f64;
    let a_exact = 2.0 * nf * 2.0 * rho * w * dt.sin()
        + nf * t * 2.0 * (rho + w) * (0.5 * dt).sin()
        + nf * t * 2.0 * (rho - w) * (0.5 * dt).sin()
        + 2.0 * 2.0 * w * t;
    assert!((mesh.area() - a_exact).abs() < 1e-9 * a_exact);
}

#[test]
fn disc_ended_plate_with_bosses_is_a_valid_solid() {
    // A mandible-like arc with a guide curve along the bone, three holes and rounded ends.
    let c1: Vec<Point3> = (0..=240)
        .map(|i| {
            let a = -0.6 + 1.2 * i as f64 / 240.0;
            p(40.0 * a.sin(), 30.0 * a.cos(), 2.0 * (3.0 * a).sin())
        })
        .collect();
    let c2: Vec<Point3> = (0..=60)
        .map(|i| {
            let a = -0.7 + 1.4 * i as f64 / 60.0;
            p(40.0 * a.sin(), 30.0 * a.cos(), 2.0 * (3.0 * a).sin() - 6.0)
        })
        .collect();
    let paired = pair_by_least_distance(&c1, &c2);
    let frames = frames_from_guide(&c1, &paired).unwrap();
    let holes = [c1[60], c1[120], c1[180]];
    let hw = half_widths(&c1, &holes, 2.31, 7.0, EndShape::Rounded { tip_half_width_mm: 0.5 });
    let rects = section_rectangles(&frames, &hw, 2.0, &[]);
    let sat = remove_intersecting(&rects, &SatOptions::default());
    assert!(sat.removed.is_empty());
    let mesh = sweep_plate(&frames, &hw, &sat.kept, &opts(2.0, 8, 4)).unwrap();
    let rep = assert_solid(&mesh);
    assert_eq!(rep.self_intersections.as_ref().map(|s| s.count), Some(0));
    // The plate is at least as wide as its bosses: the widest section is D = 7 mm across.
    let widest = hw.iter().cloned().fold(0.0, f64::max);
    assert!((widest - 3.5).abs() < 0.05, "{widest}");
}

#[test]
fn sweep_rejects_bad_input_with_the_section() {
    let frames: Vec<Frame> = (0..4)
        .map(|i| Frame {
            origin: p(i as f64, 0.0, 0.0),
            tangent: Vector3::x(),
            width_dir: Vector3::y(),
            thickness_dir: Vector3::z(),
        })
        .collect();
    let e = sweep_plate(&frames, &[1.0, 1.0, 0.0, 1.0], &[true; 4], &opts(2.0, 4, 2)).unwrap_err();
    assert!(e.to_string().contains("section 2"), "{e}");
    assert!(sweep_plate(&frames, &[1.0; 4], &[true, false, false, false], &opts(2.0, 4, 2)).is_err());
    assert!(sweep_plate(&frames, &[1.0; 3], &[true; 4], &opts(2.0, 4, 2)).is_err());
    assert!(sweep_plate(&frames, &[1.0; 4], &[true; 4], &opts(0.0, 4, 2)).is_err());
    assert!(sweep_plate(&frames, &[1.0; 4], &[true; 4], &opts(2.0, 0, 2)).is_err());
    // Removed sections are skipped: two kept sections 3 mm apart make a 3 × 2 × 2 box.
    let m = sweep_plate(&frames, &[1.0; 4], &[true, false, false, true], &opts(2.0, 4, 2)).unwrap();
    assert!((m.signed_volume() - 12.0).abs() < 1e-12);
}

/// Volume of the solid between two aligned regular n-gons of circumradii r1, r2, dz apart.
fn ngon_frustum(n: usize, r1: f64, r2: f64, dz: f64) -> f64 {
    let area = |r: f64| 0.5 * n as f64 * r * r * (2.0 * PI / n as f64).sin();
    dz / 3.0 * (area(r1) + area(r2) + (area(r1) * area(r2)).sqrt())
}

fn spec(h: f64) -> CutterSpec {
    CutterSpec {
        shaft_diameter_mm: 2.4,
        head_diameter_mm: 4.4,
        head_height_mm: h,
        head_angle_deg: 90.0,
        length_mm: 4.0,
        top_extension_mm: 0.5,
        segments: 48,
    }
}

#[test]
fn cutter_volumes_match_ngon_frustums() {
    let n = 48;
    // β = 90°: tan 45° = 1, cone height (4.4 − 2.4)/2 = 1 mm.
    assert!((countersink_cone_height_mm(&spec(1.0)) - 1.0).abs() < 1e-15);
    let top = p(3.0, -2.0, 7.0);
    let axis = Vector3::new(1.0, 2.0, 2.0) / 3.0;
    // h = h_c: cone extended 0.5 mm above the face (radius 2.2 + 0.5), then the shaft.
    let want_eq = ngon_frustum(n, 2.7, 1.2, 1.5) + ngon_frustum(n, 1.2, 1.2, 3.0);
    // h > h_c (1.5): Ø cylinder from +0.5 to −0.5, cone to −1.5, shaft to −4.
    let want_gt =
        ngon_frustum(n, 2.2, 2.2, 1.0) + ngon_frustum(n, 2.2, 1.2, 1.0) + ngon_frustum(n, 1.2, 1.2, 2.5);
    // h < h_c (0.6): cone from 2.7 at +0.5 to 1.6 at −0.6, shoulder, shaft to −4.
    let want_lt = ngon_frustum(n, 2.7, 1.6, 1.1) + ngon_frustum(n, 1.2, 1.2, 3.4);
    for (h, want, rings) in [(1.0, want_eq, 3), (1.5, want_gt, 4), (0.6, want_lt, 4)] {
        let m = countersunk_cutter(&spec(h), top, axis * 2.0).unwrap();
        let r = check(&m, &CheckOptions::default());
        assert!(r.is_valid_solid(), "h = {h}: {:?}", r.problems());
        assert!((m.signed_volume() - want).abs() < 1e-9, "h = {h}: {} vs {want}", m.signed_volume());
        assert_eq!(cutter_profile(&spec(h)).unwrap().len(), rings);
        // The axis runs through `top` along `axis`: the top centre vertex is 0.5 mm above it.
        let topc = m.positions()[rings * n];
        assert!((topc - (top + axis * 0.5)).norm() < 1e-12);
        // Every vertex lies within its ring's radius of the axis.
        let rmax = m
            .positions()
            .iter()
            .map(|q| {
                let d = q - top;
                (d - axis * d.dot(&axis)).norm()
            })
            .fold(0.0, f64::max);
        assert!(rmax <= 2.7 + 1e-12);
    }
    // A plain hole (Ø = φ) is a prism.
    let mut plain = spec(0.0);
    plain.head_diameter_mm = 2.4;
    let m = countersunk_cutter(&plain, top, axis).unwrap();
    assert!((m.signed_volume() - ngon_frustum(n, 1.2, 1.2, 4.5)).abs() < 1e-9);
}

#[test]
fn cutter_rejects_bad_dimensions() {
    let top = p(0.0, 0.0, 0.0);
    let z = Vector3::z();
    let mut s = spec(1.0);
    s.head_diameter_mm = 2.0;
    assert!(countersunk_cutter(&s, top, z).unwrap_err().to_string().contains("head diameter"));
    let mut s = spec(1.0);
    s.head_angle_deg = 180.0;
    assert!(countersunk_cutter(&s, top, z).unwrap_err().to_string().contains("head angle"));
    let mut s = spec(1.0);
    s.length_mm = 0.9;
    assert!(countersunk_cutter(&s, top, z).unwrap_err().to_string().contains("height"));
    let mut s = spec(1.0);
    s.segments = 2;
    assert!(countersunk_cutter(&s, top, z).is_err());
    assert!(countersunk_cutter(&spec(1.0), top, Vector3::zeros()).is_err());
}

#[test]
fn holes_are_placed_on_the_outer_face() {
    // A straight plate along x with thickness along +z, seated 1.1 mm up: faces at z = 0.1 and 2.1.
    let frames: Vec<Frame> = (0..11)
        .map(|i| Frame {
            origin: p(i as f64, 0.0, 0.0),
            tangent: Vector3::x(),
            width_dir: Vector3::y(),
            thickness_dir: Vector3::z(),
        })
        .collect();
    let off = vec![1.1; 11];
    // A hole picked at (4.2, 0.3, 0) with an axis tilted in x: along the line to z = 2.1.
    let axis = Vector3::new(0.3, 0.0, 1.0);
    let h = hole_on_plate(&frames, &off, 2.0, p(4.2, 0.3, 0.0), axis).unwrap();
    assert_eq!(h.section, 4);
    assert!((h.top_centre - p(4.2 + 0.3 * 2.1, 0.3, 2.1)).norm() < 1e-12);
    assert!((h.axis - axis.normalize()).norm() < 1e-15);
    // An axis pointing the other way finds the other face (z = 0.1).
    let h = hole_on_plate(&frames, &off, 2.0, p(4.2, 0.3, 0.0), -Vector3::z()).unwrap();
    assert!((h.top_centre - p(4.2, 0.3, 0.1)).norm() < 1e-12);
    assert!(hole_on_plate(&frames, &off, 2.0, p(4.2, 0.3, 0.0), Vector3::x()).is_err());
    assert!(hole_on_plate(&[], &off, 2.0, p(4.2, 0.3, 0.0), Vector3::z()).is_err());
}
