//! `NurbsCurve::from_piecewise_cubic` equals the pp it converts (evaluated by `PiecewiseCubic::eval`,
//! an independent code path) to 1e-12 relative, on the plate designer's csaps-smoothed polylines and
//! on a not-a-knot interpolant, including first and second derivatives.

use jawcad_core::Point3;
use jawcad_spline::{csaps, cubic_spline, CsapsOptions, Derivative, NurbsCurve, PiecewiseCubic, SplineError};

/// A noisy mandible-like arc of picks (mm), as the plate designer gets them.
fn picks() -> Vec<Point3> {
    (0..23)
        .map(|i| {
            let t = i as f64 / 22.0 * std::f64::consts::PI;
            let noise = if i % 2 == 0 { 0.3 } else { -0.25 };
            Point3::new(45.0 * t.cos() + noise, 38.0 * t.sin() - 0.2 * noise, 12.0 + 3.0 * (2.0 * t).sin())
        })
        .collect()
}

fn flat(points: &[Point3]) -> Vec<f64> {
    points.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
}

fn check_equal(pp: &PiecewiseCubic) {
    let c = NurbsCurve::from_piecewise_cubic(pp).unwrap();
    let br = pp.breaks();
    assert_eq!(c.domain(), (br[0], br[br.len() - 1]));
    assert_eq!(c.control_points().len(), 3 * pp.pieces() + 1);
    let scale = pp.coefs().iter().fold(0.0f64, |s, v| s.max(v.abs()));
    let mut sites: Vec<f64> = br.to_vec();
    for w in br.windows(2) {
        for k in 1..7 {
            sites.push(w[0] + (w[1] - w[0]) * k as f64 / 7.0);
        }
    }
    let v = pp.eval(&sites, Derivative::Value).unwrap();
    let d1 = pp.eval(&sites, Derivative::First).unwrap();
    let d2 = pp.eval(&sites, Derivative::Second).unwrap();
    for (j, &x) in sites.iter().enumerate() {
        let p = c.point(x);
        let d = c.derivatives(x, 2);
        for k in 0..3 {
            assert!(
                (p[k] - v[j * 3 + k]).abs() <= 1e-12 * scale,
                "x {x} comp {k}: {} vs {}",
                p[k],
                v[j * 3 + k]
            );
            // Derivatives at a break: the NURBS takes the right span, ppval the right piece.
            assert!((d[1][k] - d1[j * 3 + k]).abs() <= 1e-11 * scale, "x {x} d1 comp {k}");
            assert!((d[2][k] - d2[j * 3 + k]).abs() <= 1e-10 * scale, "x {x} d2 comp {k}");
        }
    }
}

#[test]
fn csaps_smoothed_polyline_converts_exactly() {
    let pts = picks();
    let sites: Vec<f64> = (1..=pts.len()).map(|i| i as f64).collect();
    for smooth in [Some(0.3), Some(0.95), None] {
        let fit = csaps(&sites, &flat(&pts), 3, &CsapsOptions { smooth, ..Default::default() }).unwrap();
        check_equal(&fit.pp);
    }
    // Chord-length sites, as `Parametrisation::ChordLength` uses.
    let mut chord = vec![0.0];
    for w in pts.windows(2) {
        chord.push(chord.last().unwrap() + (w[1] - w[0]).norm());
    }
    let fit =
        csaps(&chord, &flat(&pts), 3, &CsapsOptions { smooth: Some(0.5), ..Default::default() }).unwrap();
    check_equal(&fit.pp);
}

#[test]
fn interpolant_converts_exactly() {
    let pts = picks();
    let sites: Vec<f64> = (0..pts.len()).map(|i| 2.5 * i as f64 - 7.0).collect();
    let pp = cubic_spline(&sites, &flat(&pts), 3).unwrap();
    check_equal(&pp);
    // Two points: the line.
    let pp = cubic_spline(&[0.0, 3.0], &[0.0, 1.0, 2.0, 3.0, 1.0, -2.0], 3).unwrap();
    check_equal(&pp);
}

#[test]
fn rejects_non_3d_and_discontinuous() {
    let pp = PiecewiseCubic::from_parts(vec![0.0, 1.0], 2, vec![0.0; 8]).unwrap();
    assert!(matches!(NurbsCurve::from_piecewise_cubic(&pp), Err(SplineError::InvalidPiecewise(_))));
    // Piece 0 is the constant (1, 0, 0) and piece 1 starts at (2, 0, 0): a jump of 1 at x = 1.
    let mut coefs = vec![0.0; 24];
    coefs[3] = 1.0;
    coefs[12 + 3] = 2.0;
    let pp = PiecewiseCubic::from_parts(vec![0.0, 1.0, 2.0], 3, coefs).unwrap();
    assert!(matches!(NurbsCurve::from_piecewise_cubic(&pp), Err(SplineError::InvalidPiecewise(_))));
}

#[test]
fn reduced_conversion_has_simple_knots_for_c2_splines() {
    let pts = picks();
    let sites: Vec<f64> = (1..=pts.len()).map(|i| i as f64).collect();
    let fit =
        csaps(&sites, &flat(&pts), 3, &CsapsOptions { smooth: Some(0.8), ..Default::default() }).unwrap();
    let pp = &fit.pp;
    let c = NurbsCurve::from_piecewise_cubic_reduced(pp).unwrap();
    let m = pp.pieces();
    assert_eq!(c.control_points().len(), m + 3);
    for &b in &pp.breaks()[1..m] {
        assert_eq!(c.knot_multiplicity(b), 1);
    }
    let scale = pp.coefs().iter().fold(0.0f64, |s, v| s.max(v.abs()));
    let xs: Vec<f64> = (0..=400).map(|k| 1.0 + (m as f64) * k as f64 / 400.0).collect();
    let v = pp.eval(&xs, Derivative::Value).unwrap();
    for (j, &x) in xs.iter().enumerate() {
        let p = c.point(x);
        for k in 0..3 {
            assert!((p[k] - v[j * 3 + k]).abs() <= 1e-10 * scale, "x {x}");
        }
    }
    // A pp that is only C1 at one break (a kink in curvature) keeps a double knot there.
    // Piece 0: x(t) = t² on [0, 1]; piece 1: x = 1 + 2t (C1, not C2), y, z = 0.
    let mut coefs = vec![0.0; 24];
    coefs[1] = 1.0; // piece 0, x: t²
    coefs[12 + 2] = 2.0; // piece 1, x: 2t
    coefs[12 + 3] = 1.0; // + 1
    let pp = PiecewiseCubic::from_parts(vec![0.0, 1.0, 2.0], 3, coefs).unwrap();
    let c = NurbsCurve::from_piecewise_cubic_reduced(&pp).unwrap();
    assert_eq!(c.knot_multiplicity(1.0), 2);
    assert!((c.point(1.5).x - 2.0).abs() < 1e-12 && (c.point(0.5).x - 0.25).abs() < 1e-12);
}
