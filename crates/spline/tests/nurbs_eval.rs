//! NURBS evaluation against closed forms: the 9-point rational circle (Piegl & Tiller §7.5), a
//! sphere and a cylinder as rational surfaces of revolution, and polynomial Bézier curves and
//! surfaces whose derivatives are known monomials.

use jawcad_core::{Point3, Vector3};
use jawcad_spline::{NurbsCurve, NurbsSurface};

mod nurbs_support;
use nurbs_support::{circle, sphere, S2};

fn close(a: &Vector3, b: &Vector3, tol: f64) -> bool {
    (a - b).norm() <= tol
}

#[test]
fn circle_radius_and_speed_at_knots() {
    let r = 7.5;
    let c = circle(r);
    for k in 0..=400 {
        let t = k as f64 / 400.0;
        let p = c.point(t);
        assert!((p.coords.norm() - r).abs() < 1e-13 * r, "t {t}: radius {}", p.coords.norm());
        assert!(p.z == 0.0);
    }
    // At the knots (and ends) the quarter arcs start with |C'| = 2 w1/w0 |P1 − P0| · 4 = 4√2 r and
    // C' ⊥ C, counter-clockwise.
    for &t in &[0.0, 0.25, 0.5, 0.75, 1.0] {
        let d = c.derivatives(t, 1);
        assert!((d[1].norm() - 4.0 * 2f64.sqrt() * r).abs() < 1e-12 * r, "t {t}: |C'| {}", d[1].norm());
        let z = d[0].cross(&d[1]).z;
        assert!(z > 0.0);
    }
    // Quarter points of the arcs: the start of the arc is the angle-0 point, the middle of the first
    // arc (t = 1/8) is at 45° (symmetry of the rational quadratic with equal end weights).
    let m = c.point(0.125);
    assert!(close(&m.coords, &Vector3::new(r * S2, r * S2, 0.0), 1e-13 * r));
}

#[test]
fn circle_derivative_identities() {
    // |C|² = r² identically, so C·C' = 0, C·C'' + |C'|² = 0, C·C''' + 3 C'·C'' = 0; the curvature
    // |C' × C''| / |C'|³ is 1/r everywhere.
    let r = 3.0;
    let c = circle(r);
    for k in 0..=97 {
        let t = k as f64 / 97.0;
        let d = c.derivatives(t, 3);
        let s = d[1].norm();
        let scale = r * s;
        assert!(d[0].dot(&d[1]).abs() < 1e-12 * scale, "t {t}");
        assert!((d[0].dot(&d[2]) + s * s).abs() < 1e-11 * s * s, "t {t}");
        assert!(
            (d[0].dot(&d[3]) + 3.0 * d[1].dot(&d[2])).abs() < 1e-10 * (r * d[3].norm()).max(s * s),
            "t {t}"
        );
        let kappa = d[1].cross(&d[2]).norm() / (s * s * s);
        assert!((kappa - 1.0 / r).abs() < 1e-12 / r, "t {t}: kappa {kappa}");
    }
}

#[test]
fn circle_clamps_parameters() {
    let c = circle(2.0);
    assert_eq!(c.point(-1.0), c.point(0.0));
    assert_eq!(c.point(3.0), c.point(1.0));
    assert!(c.point(f64::NAN).x.is_nan());
}

#[test]
fn cubic_bezier_derivatives_closed_form() {
    // C(t) = (t, t², t³) on [0, 1] in Bernstein form: P = (0,0,0), (1/3,0,0), (2/3,1/3,0), (1,1,1).
    let ctrl = vec![
        Point3::new(0.0, 0.0, 0.0),
        Point3::new(1.0 / 3.0, 0.0, 0.0),
        Point3::new(2.0 / 3.0, 1.0 / 3.0, 0.0),
        Point3::new(1.0, 1.0, 1.0),
    ];
    let c = NurbsCurve::polynomial(3, vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0], ctrl).unwrap();
    for k in 0..=20 {
        let t = k as f64 / 20.0;
        let d = c.derivatives(t, 5);
        assert_eq!(d.len(), 6);
        let want = [
            Vector3::new(t, t * t, t * t * t),
            Vector3::new(1.0, 2.0 * t, 3.0 * t * t),
            Vector3::new(0.0, 2.0, 6.0 * t),
            Vector3::new(0.0, 0.0, 6.0),
            Vector3::zeros(),
            Vector3::zeros(),
        ];
        for (o, (a, b)) in d.iter().zip(&want).enumerate() {
            assert!(close(a, b, 1e-13), "t {t} order {o}: {a:?} vs {b:?}");
        }
        assert!(close(&c.point(t).coords, &want[0], 1e-15));
    }
}

#[test]
fn sphere_radius_normal_and_derivative_identities() {
    let r = 12.0;
    let s = sphere(r);
    for a in 0..=24 {
        for b in 0..=36 {
            let (u, v) = (a as f64 / 24.0, b as f64 / 36.0);
            let p = s.point(u, v);
            assert!((p.coords.norm() - r).abs() < 1e-13 * r, "({u}, {v}): {}", p.coords.norm());
            let d = s.derivatives(u, v, 2);
            assert!(close(&d[0][0], &p.coords, 1e-13 * r));
            assert_eq!(d[1][2], Vector3::zeros());
            assert_eq!(d[2][1], Vector3::zeros());
            // |S|² = r²: S·S_u = S·S_v = 0; S·S_uv + S_u·S_v = 0; S·S_uu + |S_u|² = 0; same in v.
            let (su, sv) = (d[1][0], d[0][1]);
            let sc = r * (su.norm() + sv.norm()) + 1e-300;
            assert!(d[0][0].dot(&su).abs() < 1e-12 * sc);
            assert!(d[0][0].dot(&sv).abs() < 1e-12 * sc);
            let sc2 = su.norm_squared() + sv.norm_squared() + r * (d[2][0].norm() + d[1][1].norm());
            assert!((d[0][0].dot(&d[1][1]) + su.dot(&sv)).abs() < 1e-11 * sc2);
            assert!((d[0][0].dot(&d[2][0]) + su.norm_squared()).abs() < 1e-11 * sc2);
            assert!(
                (d[0][0].dot(&d[0][2]) + sv.norm_squared()).abs() < 1e-11 * sc2 + 1e-11 * r * d[0][2].norm()
            );
            // Normal: the outward radial direction (u from south to north, v counter-clockwise
            // gives S_u × S_v pointing inwards?) — compare up to the fixed orientation.
            match s.normal(u, v) {
                Some(n) => {
                    let radial = p.coords / r;
                    assert!((n.dot(&radial).abs() - 1.0).abs() < 1e-12, "({u}, {v})");
                    // u runs south → north (meridian tangent +z-ish), v east (counter-clockwise):
                    // meridian × east points inwards.
                    assert!(n.dot(&radial) < 0.0);
                }
                None => assert!(a == 0 || a == 24, "normal missing away from the poles at ({u}, {v})"),
            }
        }
    }
    // At the poles S_v vanishes: no normal.
    assert!(s.normal(0.0, 0.3).is_none());
    assert!(s.normal(1.0, 0.7).is_none());
}

#[test]
fn cylinder_radius_normal_and_exact_tangent() {
    // Degree (1, 2): u along the axis z ∈ [−5, 15], v around (9-point circle of radius 4).
    let r = 4.0;
    let circ = circle(r);
    let mut control = Vec::new();
    let mut weights = Vec::new();
    for &z in &[-5.0, 15.0] {
        for (c, &w) in circ.control_points().iter().zip(circ.weights()) {
            control.push(Point3::new(c.x, c.y, z));
            weights.push(w);
        }
    }
    let s = NurbsSurface::new(1, 2, vec![0.0, 0.0, 2.0, 2.0], circ.knots().to_vec(), 2, 9, control, weights)
        .unwrap();
    for a in 0..=10 {
        for b in 0..=40 {
            let (u, v) = (a as f64 / 5.0, b as f64 / 40.0);
            let p = s.point(u, v);
            let rad = (p.x * p.x + p.y * p.y).sqrt();
            assert!((rad - r).abs() < 1e-13 * r);
            assert!((p.z - (-5.0 + 10.0 * u)).abs() < 1e-12);
            let d = s.derivatives(u, v, 2);
            assert!(close(&d[1][0], &Vector3::new(0.0, 0.0, 10.0), 1e-12));
            assert!(close(&d[2][0], &Vector3::zeros(), 1e-12));
            assert!(close(&d[1][1], &Vector3::zeros(), 1e-11));
            let n = s.normal(u, v).unwrap();
            // S_u = +z, S_v counter-clockwise: z × tangent = outward... z × (−sin, cos) = (−cos, −sin):
            // inward radial.
            let want = -Vector3::new(p.x, p.y, 0.0) / rad;
            assert!(close(&n, &want, 1e-12), "({u}, {v}): {n:?} vs {want:?}");
        }
    }
}

/// S(u, v) = (u, v, u² v) as a Bézier patch of degree (2, 1).
fn u2v_patch() -> NurbsSurface {
    let mut ctrl = Vec::new();
    for i in 0..3 {
        for j in 0..2 {
            let z = if i == 2 && j == 1 { 1.0 } else { 0.0 };
            ctrl.push(Point3::new(i as f64 / 2.0, j as f64, z));
        }
    }
    NurbsSurface::bezier((2, 1), ctrl).unwrap()
}

#[test]
fn bezier_patch_derivatives_closed_form() {
    let s = u2v_patch();
    for a in 0..=8 {
        for b in 0..=8 {
            let (u, v) = (a as f64 / 8.0, b as f64 / 8.0);
            let d = s.derivatives(u, v, 4);
            let mut want = vec![vec![Vector3::zeros(); 5]; 5];
            want[0][0] = Vector3::new(u, v, u * u * v);
            want[1][0] = Vector3::new(1.0, 0.0, 2.0 * u * v);
            want[0][1] = Vector3::new(0.0, 1.0, u * u);
            want[2][0] = Vector3::new(0.0, 0.0, 2.0 * v);
            want[1][1] = Vector3::new(0.0, 0.0, 2.0 * u);
            want[2][1] = Vector3::new(0.0, 0.0, 2.0);
            for k in 0..5 {
                for l in 0..5 {
                    assert!(close(&d[k][l], &want[k][l], 1e-13), "({u},{v}) d[{k}][{l}] {:?}", d[k][l]);
                }
            }
            assert!(close(&s.point(u, v).coords, &want[0][0], 1e-15));
            let n = s.normal(u, v).unwrap();
            let nn = Vector3::new(-2.0 * u * v, -u * u, 1.0).normalize();
            assert!(close(&n, &nn, 1e-14));
        }
    }
}

/// A bicubic surface on non-clamped (uniform) knots with uneven weights: its boundary curves must come
/// from iso-curves, not from the net's rows.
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
    let kv: Vec<f64> = (0..nv + 4).map(|k| 0.5 * k as f64).collect();
    NurbsSurface::new(3, 3, ku, kv, nu, nv, ctrl, w).unwrap()
}

#[test]
fn boundary_curves_follow_the_quad_convention() {
    for s in [sphere(5.0), unclamped_surface(), u2v_patch()] {
        let ((u0, u1), (v0, v1)) = s.domain();
        let corners = [(u0, v0), (u1, v0), (u1, v1), (u0, v1)];
        for side in 0..4 {
            let c = s.boundary_curve(side);
            let (a, b) = c.domain();
            let (s0, s1) = (corners[side], corners[(side + 1) % 4]);
            for k in 0..=20 {
                let f = k as f64 / 20.0;
                let t = a + (b - a) * f;
                let (u, v) = (s0.0 + (s1.0 - s0.0) * f, s0.1 + (s1.1 - s0.1) * f);
                let pc = c.point(t);
                let ps = s.point(u, v);
                assert!(
                    (pc - ps).norm() < 1e-12 * (1.0 + ps.coords.norm()),
                    "side {side} f {f}: {pc:?} vs {ps:?}"
                );
            }
        }
        // Sides 4.. wrap around.
        assert_eq!(s.boundary_curve(5), s.boundary_curve(1));
    }
    // Clamped sides are the net's rows, bit for bit.
    let s = sphere(5.0);
    let c = s.boundary_curve(1);
    assert_eq!(c.control_points(), &s.control_points()[4 * 9..5 * 9]);
}

#[test]
fn iso_curves_are_exact() {
    let s = unclamped_surface();
    let ((u0, u1), (v0, v1)) = s.domain();
    for a in 0..=6 {
        let u = u0 + (u1 - u0) * a as f64 / 6.0 + 0.01;
        let cu = s.iso_curve_u(u);
        let v = v0 + (v1 - v0) * a as f64 / 6.0;
        let cv = s.iso_curve_v(v);
        for b in 0..=10 {
            let t = v0 + (v1 - v0) * b as f64 / 10.0;
            let d = cu.point(t) - s.point(u, t);
            assert!(d.norm() < 1e-12, "iso u {u} at v {t}: {}", d.norm());
            let t = u0 + (u1 - u0) * b as f64 / 10.0;
            let d = cv.point(t) - s.point(t, v);
            assert!(d.norm() < 1e-12, "iso v {v} at u {t}: {}", d.norm());
        }
        // Derivatives along the iso-curve are the surface's partial derivatives.
        let t = v0 + 0.37 * (v1 - v0);
        let dc = cu.derivatives(t, 2);
        let ds = s.derivatives(u, t, 2);
        assert!((dc[1] - ds[0][1]).norm() < 1e-10 * (1.0 + ds[0][1].norm()));
        assert!((dc[2] - ds[0][2]).norm() < 1e-9 * (1.0 + ds[0][2].norm()));
    }
}

#[test]
fn rejects_degree_above_the_maximum() {
    let n = 17;
    let ctrl = vec![Point3::origin(); n];
    let knots: Vec<f64> = (0..2 * n).map(|k| k as f64).collect();
    assert!(NurbsCurve::polynomial(16, knots[..n + 17].to_vec(), ctrl).is_err());
}

#[test]
fn reversal_swap_and_motion_are_exact() {
    use jawcad_core::{Isometry3, Matrix4};
    let s = unclamped_surface();
    let ((u0, u1), (v0, v1)) = s.domain();
    let (ru, rv, sw) = (s.reversed_u(), s.reversed_v(), s.swapped_uv());
    assert_eq!(ru.domain(), s.domain());
    assert_eq!(sw.domain(), ((v0, v1), (u0, u1)));
    let iso = Isometry3::new(Vector3::new(3.0, -2.0, 7.0), Vector3::new(0.3, -0.5, 0.9));
    let moved = s.transformed(&iso);
    let scale = Matrix4::new_nonuniform_scaling(&Vector3::new(2.0, 0.5, -1.0));
    let scaled = s.affine_transformed(&scale).unwrap();
    for a in 0..=10 {
        for b in 0..=10 {
            let (u, v) = (u0 + (u1 - u0) * a as f64 / 10.0, v0 + (v1 - v0) * b as f64 / 10.0);
            let p = s.point(u, v);
            let tol = 1e-12 * (1.0 + p.coords.norm());
            assert!((ru.point(u0 + u1 - u, v) - p).norm() < tol);
            assert!((rv.point(u, v0 + v1 - v) - p).norm() < tol);
            assert!((sw.point(v, u) - p).norm() < tol);
            assert!((moved.point(u, v) - iso * p).norm() < tol);
            let q = scaled.point(u, v);
            assert!((q - Point3::new(2.0 * p.x, 0.5 * p.y, -p.z)).norm() < tol);
            if let (Some(n), Some(m)) = (s.normal(u, v), ru.normal(u0 + u1 - u, v)) {
                assert!((n + m).norm() < 1e-9, "reversing u flips the normal");
                let m = sw.normal(v, u).unwrap();
                assert!((n + m).norm() < 1e-9, "swapping u and v flips the normal");
                let m = moved.normal(u, v).unwrap();
                assert!((iso.rotation * n - m).norm() < 1e-9);
            }
        }
    }
    let mut projective = Matrix4::identity();
    projective[(3, 0)] = 0.1;
    assert!(s.affine_transformed(&projective).is_none());
    let c = s.iso_curve_u(u0 + 0.3);
    let cm = c.transformed(&iso);
    let (t0, t1) = c.domain();
    for k in 0..=10 {
        let t = t0 + (t1 - t0) * k as f64 / 10.0;
        assert!((cm.point(t) - iso * c.point(t)).norm() < 1e-12 * (1.0 + c.point(t).coords.norm()));
        assert!(
            (c.reversed().point(t0 + t1 - t) - c.point(t)).norm() < 1e-12 * (1.0 + c.point(t).coords.norm())
        );
    }
}
