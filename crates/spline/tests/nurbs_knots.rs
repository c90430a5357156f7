//! Knot insertion, refinement, Bézier decomposition and degree elevation leave the shape unchanged
//! (checked at many parameters to 1e-12 relative), and match closed forms: de Casteljau's split of a
//! cubic Bézier, the Bézier degree-elevation formula, the exact radius of the rational circle.

use jawcad_core::Point3;
use jawcad_spline::nurbs::SurfaceDirection;
use jawcad_spline::{NurbsCurve, NurbsSurface, SplineError};

mod nurbs_support;
use nurbs_support::circle;

/// A rational cubic on a non-clamped, non-uniform knot vector.
fn wiggly_curve() -> NurbsCurve {
    let n = 9;
    let ctrl: Vec<Point3> = (0..n)
        .map(|i| {
            let t = i as f64;
            Point3::new(3.0 * t, (1.3 * t).sin() * 4.0, (0.4 * t).cos() * 2.0 + 0.1 * t * t)
        })
        .collect();
    let w = (0..n).map(|i| 1.0 + 0.3 * ((i * 5) % 3) as f64).collect();
    let knots = vec![-1.0, -0.5, 0.0, 0.3, 1.0, 1.0, 1.7, 2.0, 2.6, 3.0, 3.2, 4.0, 4.5];
    NurbsCurve::new(3, knots, ctrl, w).unwrap()
}

fn same_shape(a: &NurbsCurve, b: &NurbsCurve, samples: usize) {
    assert_eq!(a.domain(), b.domain());
    let (t0, t1) = a.domain();
    for k in 0..=samples {
        let t = t0 + (t1 - t0) * k as f64 / samples as f64;
        let (pa, pb) = (a.point(t), b.point(t));
        assert!((pa - pb).norm() <= 1e-12 * (1.0 + pa.coords.norm()), "t {t}: {pa:?} vs {pb:?}");
    }
}

#[test]
fn insertion_keeps_the_circle() {
    let c = circle(5.0);
    for (t, times) in [(0.3, 1), (0.3, 2), (0.0, 0), (0.9, 2), (0.5 + 1e-9, 1)] {
        let d = c.insert_knot(t, times).unwrap();
        assert_eq!(d.control_points().len(), 9 + times);
        assert_eq!(d.knot_multiplicity(t), c.knot_multiplicity(t) + times);
        same_shape(&c, &d, 500);
        for k in 0..=100 {
            let p = d.point(k as f64 / 100.0);
            assert!((p.coords.norm() - 5.0).abs() < 1e-13 * 5.0);
        }
    }
    let d = c.refine_knots(&[0.1, 0.1, 0.2, 0.6, 0.6, 0.99]).unwrap();
    same_shape(&c, &d, 500);
    assert_eq!(d.knots().len(), 12 + 6);
}

#[test]
fn insertion_matches_de_casteljau() {
    // Inserting 1/2 three times into a cubic Bézier gives the two halves of de Casteljau's split.
    let p = [
        Point3::new(0.0, 0.0, 0.0),
        Point3::new(1.0, 2.0, 0.5),
        Point3::new(3.0, 2.0, -1.0),
        Point3::new(4.0, 0.0, 2.0),
    ];
    let c = NurbsCurve::polynomial(3, vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0], p.to_vec()).unwrap();
    let d = c.insert_knot(0.5, 3).unwrap();
    let mid = |a: Point3, b: Point3| Point3::from((a.coords + b.coords) / 2.0);
    let (p01, p12, p23) = (mid(p[0], p[1]), mid(p[1], p[2]), mid(p[2], p[3]));
    let (p012, p123) = (mid(p01, p12), mid(p12, p23));
    let m = mid(p012, p123);
    let want = [p[0], p01, p012, m, p123, p23, p[3]];
    assert_eq!(d.knots(), &[0.0, 0.0, 0.0, 0.0, 0.5, 0.5, 0.5, 1.0, 1.0, 1.0, 1.0]);
    for (a, b) in d.control_points().iter().zip(&want) {
        assert!((a - b).norm() < 1e-15, "{a:?} vs {b:?}");
    }
}

#[test]
fn insertion_and_refinement_of_unclamped_curve() {
    let c = wiggly_curve();
    let (a, b) = c.domain();
    assert_eq!((a, b), (0.3, 3.0));
    for &t in &[0.3, 0.5, 1.0, 2.0, 2.99, 3.0] {
        let times = 3 - c.knot_multiplicity(t).min(3);
        let d = c.insert_knot(t, times.min(2)).unwrap();
        same_shape(&c, &d, 300);
    }
    let x: Vec<f64> = (1..40).map(|k| a + (b - a) * k as f64 / 40.0).collect();
    let d = c.refine_knots(&x).unwrap();
    same_shape(&c, &d, 700);
    // Derivatives too (the parametrisation is unchanged).
    for k in 0..=30 {
        let t = a + (b - a) * (k as f64 + 0.5) / 31.0;
        let (da, db) = (c.derivatives(t, 2), d.derivatives(t, 2));
        for o in 0..3 {
            assert!((da[o] - db[o]).norm() < 1e-9 * (1.0 + da[o].norm()), "t {t} order {o}");
        }
    }
}

#[test]
fn insertion_errors() {
    let c = circle(1.0);
    assert!(matches!(c.insert_knot(0.25, 1), Err(SplineError::InvalidNurbs(_))));
    assert!(matches!(c.insert_knot(1.5, 1), Err(SplineError::InvalidNurbs(_))));
    assert!(matches!(c.insert_knot(f64::NAN, 1), Err(SplineError::InvalidNurbs(_))));
    assert!(matches!(c.insert_knot(0.3, 3), Err(SplineError::InvalidNurbs(_))));
    assert!(matches!(c.refine_knots(&[0.6, 0.4]), Err(SplineError::InvalidNurbs(_))));
    assert!(matches!(c.insert_knot(0.0, 1), Err(SplineError::InvalidNurbs(_))));
}

#[test]
fn bezier_segments_cover_the_curve() {
    for c in [circle(2.0), wiggly_curve()] {
        let segs = c.bezier_segments();
        let (a, b) = c.domain();
        let mut distinct: Vec<f64> = c.knots().iter().copied().filter(|&k| k >= a && k <= b).collect();
        distinct.dedup();
        assert_eq!(segs.len(), distinct.len() - 1);
        for (s, w) in segs.iter().zip(distinct.windows(2)) {
            assert_eq!(s.domain(), (w[0], w[1]));
            assert_eq!(s.control_points().len(), c.degree() + 1);
            for k in 0..=20 {
                let t = w[0] + (w[1] - w[0]) * k as f64 / 20.0;
                assert!((s.point(t) - c.point(t)).norm() < 1e-12 * (1.0 + c.point(t).coords.norm()));
            }
        }
    }
}

#[test]
fn degree_elevation_matches_bezier_formula() {
    // Q_i = i/(p+1) P_{i-1} + (1 − i/(p+1)) P_i for a Bézier curve raised by one.
    let p = [
        Point3::new(0.0, 0.0, 0.0),
        Point3::new(1.0, 2.0, 0.5),
        Point3::new(3.0, 2.0, -1.0),
        Point3::new(4.0, 0.0, 2.0),
    ];
    let c = NurbsCurve::polynomial(3, vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0], p.to_vec()).unwrap();
    let e = c.elevate_degree(1).unwrap();
    assert_eq!(e.degree(), 4);
    assert_eq!(e.knots(), &[0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0]);
    for i in 0..5 {
        let a = i as f64 / 4.0;
        let want = if i == 0 {
            p[0]
        } else if i == 4 {
            p[3]
        } else {
            Point3::from(p[i - 1].coords * a + p[i].coords * (1.0 - a))
        };
        assert!((e.control_points()[i] - want).norm() < 1e-15);
    }
}

#[test]
fn degree_elevation_keeps_shape() {
    for c in [circle(3.0), wiggly_curve()] {
        for by in 1..=3 {
            let e = c.elevate_degree(by).unwrap();
            assert_eq!(e.degree(), c.degree() + by);
            same_shape(&c, &e, 600);
            // Every interior knot gains `by` in multiplicity.
            let (a, b) = c.domain();
            let mut interior: Vec<f64> = c.knots().iter().copied().filter(|&k| k > a && k < b).collect();
            interior.dedup();
            for &k in &interior {
                assert_eq!(e.knot_multiplicity(k), c.knot_multiplicity(k) + by, "knot {k}");
            }
            assert_eq!(e.knot_multiplicity(a), e.degree() + 1);
        }
    }
    let c = circle(1.0);
    for k in 0..=100 {
        let p = c.elevate_degree(2).unwrap().point(k as f64 / 100.0);
        assert!((p.coords.norm() - 1.0).abs() < 1e-13);
    }
    assert!(c.elevate_degree(14).is_err());
}

#[test]
fn clamping_keeps_shape() {
    let c = wiggly_curve();
    let k = c.clamped();
    same_shape(&c, &k, 400);
    assert_eq!(k.knots()[0], 0.3);
    assert_eq!(k.knot_multiplicity(0.3), 4);
    assert_eq!(k.knot_multiplicity(3.0), 4);
}

fn unclamped_surface() -> NurbsSurface {
    let (nu, nv) = (6, 5);
    let mut ctrl = Vec::new();
    let mut w = Vec::new();
    for i in 0..nu {
        for j in 0..nv {
            let (x, y) = (i as f64, j as f64);
            ctrl.push(Point3::new(x * 2.0 + 0.3 * y, y * 1.5, (0.7 * x).sin() * (0.4 * y).cos() * 3.0));
            w.push(1.0 + 0.1 * ((i * 7 + j * 3) % 5) as f64);
        }
    }
    let ku: Vec<f64> = (0..nu + 4).map(|k| k as f64).collect();
    let kv: Vec<f64> = vec![0.0, 0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 3.0, 3.5];
    NurbsSurface::new(3, 3, ku, kv, nu, nv, ctrl, w).unwrap()
}

fn same_surface(a: &NurbsSurface, b: &NurbsSurface) {
    assert_eq!(a.domain(), b.domain());
    let ((u0, u1), (v0, v1)) = a.domain();
    for i in 0..=30 {
        for j in 0..=30 {
            let (u, v) = (u0 + (u1 - u0) * i as f64 / 30.0, v0 + (v1 - v0) * j as f64 / 30.0);
            let (pa, pb) = (a.point(u, v), b.point(u, v));
            assert!((pa - pb).norm() <= 1e-12 * (1.0 + pa.coords.norm()), "({u}, {v})");
        }
    }
}

#[test]
fn surface_refinement_in_u_and_v() {
    let s = unclamped_surface();
    let ((u0, u1), (v0, v1)) = s.domain();
    let t = s.insert_knot(SurfaceDirection::U, 0.5 * (u0 + u1), 2).unwrap();
    assert_eq!((t.count_u(), t.count_v()), (8, 5));
    same_surface(&s, &t);
    let t = s.insert_knot(SurfaceDirection::V, v0 + 0.3, 3).unwrap();
    assert_eq!((t.count_u(), t.count_v()), (6, 8));
    same_surface(&s, &t);
    let xu: Vec<f64> = (1..12).map(|k| u0 + (u1 - u0) * k as f64 / 12.0).collect();
    let xv: Vec<f64> = (1..9).map(|k| v0 + (v1 - v0) * k as f64 / 9.0).collect();
    let t = s.refine_knots(SurfaceDirection::U, &xu).unwrap().refine_knots(SurfaceDirection::V, &xv).unwrap();
    assert_eq!(t.control_points().len(), (6 + 11) * (5 + 8));
    same_surface(&s, &t);
    assert!(s.insert_knot(SurfaceDirection::V, v1 + 1.0, 1).is_err());
}

#[test]
fn surface_degree_elevation_and_clamping() {
    let s = unclamped_surface();
    let c = s.clamped();
    same_surface(&s, &c);
    assert_eq!(c.knots_u()[0], c.domain().0 .0);
    for (dir, by) in [(SurfaceDirection::U, 1), (SurfaceDirection::V, 2), (SurfaceDirection::U, 2)] {
        let e = s.elevate_degree(dir, by).unwrap();
        let (p, q) = s.degrees();
        let want = match dir {
            SurfaceDirection::U => (p + by, q),
            SurfaceDirection::V => (p, q + by),
        };
        assert_eq!(e.degrees(), want);
        same_surface(&s, &e);
    }
    // A Bézier patch raised in both directions stays a Bézier patch: (p+1)(q+1) → (p+2)(q+3).
    let b = NurbsSurface::bezier(
        (1, 1),
        vec![
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 1.0),
            Point3::new(1.0, 0.0, 2.0),
            Point3::new(1.0, 1.0, -1.0),
        ],
    )
    .unwrap();
    let e = b.elevate_degree(SurfaceDirection::U, 1).unwrap().elevate_degree(SurfaceDirection::V, 2).unwrap();
    assert_eq!((e.count_u(), e.count_v()), (3, 4));
    same_surface(&b, &e);
    assert!(b.elevate_degree(SurfaceDirection::V, 15).is_err());
}

#[test]
fn knot_removal_inverts_insertion() {
    let c = wiggly_curve();
    for &(t, times) in &[(1.4, 1usize), (2.3, 2), (0.8, 3)] {
        let d = c.insert_knot(t, times).unwrap();
        let (e, removed) = d.remove_knot(t, times, 1e-9);
        assert_eq!(removed, times, "t {t}");
        assert_eq!(e.knots(), c.knots());
        for (a, b) in e.control_points().iter().zip(c.control_points()) {
            assert!((a - b).norm() < 1e-10, "{a:?} vs {b:?}");
        }
        for (a, b) in e.weights().iter().zip(c.weights()) {
            assert!((a - b).abs() < 1e-12);
        }
    }
    // The circle's double knots carry a jump in the second derivative: not removable.
    let circ = circle(4.0);
    let (same, removed) = circ.remove_knot(0.25, 1, 1e-6);
    assert_eq!(removed, 0);
    assert_eq!(same, circ);
    // Not an interior knot, or a domain end: nothing to do.
    assert_eq!(circ.remove_knot(0.3, 1, 1.0).1, 0);
    assert_eq!(circ.remove_knot(0.0, 1, 1.0).1, 0);
}
