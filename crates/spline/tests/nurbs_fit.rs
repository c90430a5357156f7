//! Least-squares B-spline fitting: exact reproduction of data that lie in the spline space, the
//! approximation order O(h^{p+1}) on smooth data, the monotone effect of the fairness weight, fixed
//! control points, and clear errors for under-determined systems.

use jawcad_core::Point3;
use jawcad_spline::nurbs::{
    fit_curve, fit_surface, CurveFitOptions, CurveParametrisation, SurfaceFitOptions,
};
use jawcad_spline::{NurbsSurface, SplineError};

/// Deterministic pseudo-random numbers in [0, 1) (64-bit LCG, Knuth's MMIX constants).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn uniform_knots(p: usize, spans: usize, a: f64, b: f64) -> Vec<f64> {
    let mut k = vec![a; p + 1];
    k.extend((1..spans).map(|s| a + (b - a) * s as f64 / spans as f64));
    k.extend(std::iter::repeat_n(b, p + 1));
    k
}

fn known_surface() -> NurbsSurface {
    let (p, q, su, sv) = (3, 2, 4, 3);
    let (nu, nv) = (su + p, sv + q);
    let mut rng = Lcg(7);
    let ctrl: Vec<Point3> = (0..nu * nv)
        .map(|k| {
            let (i, j) = ((k / nv) as f64, (k % nv) as f64);
            Point3::new(10.0 * i + rng.next(), 8.0 * j + rng.next(), 5.0 * rng.next())
        })
        .collect();
    NurbsSurface::polynomial(
        (p, q),
        uniform_knots(p, su, 0.0, 2.0),
        uniform_knots(q, sv, 1.0, 3.0),
        (nu, nv),
        ctrl,
    )
    .unwrap()
}

fn samples(s: &NurbsSurface, n: usize, seed: u64) -> (Vec<Point3>, Vec<[f64; 2]>) {
    let ((u0, u1), (v0, v1)) = s.domain();
    let mut rng = Lcg(seed);
    let mut pts = Vec::new();
    let mut par = Vec::new();
    for a in 0..n {
        for b in 0..n {
            let u = u0 + (u1 - u0) * ((a as f64 + rng.next()) / n as f64);
            let v = v0 + (v1 - v0) * ((b as f64 + rng.next()) / n as f64);
            pts.push(s.point(u, v));
            par.push([u, v]);
        }
    }
    (pts, par)
}

#[test]
fn surface_fit_reproduces_a_known_spline() {
    let s = known_surface();
    let (pts, par) = samples(&s, 20, 3);
    let mut opts = SurfaceFitOptions::new((3, 2), (4, 3));
    opts.domain = Some(s.domain());
    let (f, rep) = fit_surface(&pts, &par, &opts).unwrap();
    assert_eq!(f.knots_u(), s.knots_u());
    for (a, b) in f.control_points().iter().zip(s.control_points()) {
        assert!((a - b).norm() < 1e-9, "{a:?} vs {b:?}");
    }
    assert!(rep.max_mm < 1e-9 && rep.rms_mm <= rep.max_mm && rep.points == 400);
    assert_eq!((rep.control_points, rep.unknowns), (7 * 5, 7 * 5));
    // Weighted, and with part of the net fixed at its true values: still exact, fixed points bit for bit.
    let mut rng = Lcg(11);
    opts.weights = Some((0..pts.len()).map(|_| 0.1 + rng.next()).collect());
    opts.fixed = (0..5).map(|j| (j, s.control_points()[j])).collect();
    let (f, rep) = fit_surface(&pts, &par, &opts).unwrap();
    assert_eq!(rep.unknowns, 30);
    for j in 0..5 {
        assert_eq!(f.control_points()[j], s.control_points()[j]);
    }
    for (a, b) in f.control_points().iter().zip(s.control_points()) {
        assert!((a - b).norm() < 1e-9);
    }
}

/// Max error over a fine grid of the fit of (u, v, sin 2u · cos 1.5v) with `spans` per direction.
fn smooth_fit_error(p: usize, spans: usize) -> f64 {
    let f = |u: f64, v: f64| Point3::new(u, v, (2.0 * u).sin() * (1.5 * v).cos());
    let n = 64;
    let mut pts = Vec::new();
    let mut par = Vec::new();
    for a in 0..n {
        for b in 0..n {
            let (u, v) = (a as f64 / (n - 1) as f64, b as f64 / (n - 1) as f64);
            pts.push(f(u, v));
            par.push([u, v]);
        }
    }
    let (s, _) = fit_surface(&pts, &par, &SurfaceFitOptions::new((p, p), (spans, spans))).unwrap();
    let mut err: f64 = 0.0;
    for a in 0..=50 {
        for b in 0..=50 {
            let (u, v) = (a as f64 / 50.0, b as f64 / 50.0);
            err = err.max((s.point(u, v) - f(u, v)).norm());
        }
    }
    err
}

#[test]
fn surface_fit_converges_with_order_p_plus_one() {
    for p in [2, 3] {
        let e: Vec<f64> = [2, 4, 8].iter().map(|&s| smooth_fit_error(p, s)).collect();
        for w in e.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!(order >= p as f64 + 0.5, "degree {p}: errors {e:?}, observed order {order}");
        }
    }
}

#[test]
fn curve_fit_line_and_interpolation() {
    // Points on a straight line, unevenly spaced: chord length is the line's own affine parameter,
    // so the fit reproduces it exactly.
    let a = Point3::new(1.0, -2.0, 3.0);
    let d = jawcad_core::Vector3::new(4.0, 1.0, -2.0);
    let pts: Vec<Point3> = (0..30).map(|i| a + d * ((i as f64) / 29.0).powf(1.7)).collect();
    let (c, rep) = fit_curve(&pts, &CurveFitOptions::new(3, 8)).unwrap();
    assert!(rep.max_mm < 1e-12, "{rep:?}");
    assert_eq!(c.control_points()[0], pts[0]);
    assert_eq!(c.control_points()[7], pts[29]);
    assert_eq!(c.domain(), (0.0, 1.0));
    // As many control points as points: the fit interpolates.
    let pts: Vec<Point3> = (0..12)
        .map(|i| {
            let t = i as f64 * 0.5;
            Point3::new(10.0 * t.cos(), 10.0 * t.sin(), 2.0 * t)
        })
        .collect();
    for par in [CurveParametrisation::ChordLength, CurveParametrisation::Centripetal] {
        let opts = CurveFitOptions { parametrisation: par, ..CurveFitOptions::new(3, 12) };
        let (_, rep) = fit_curve(&pts, &opts).unwrap();
        assert!(rep.max_mm < 1e-9, "{par:?}: {rep:?}");
    }
}

#[test]
fn curve_fit_converges_with_order_p_plus_one() {
    // A helix of radius 10 mm and one turn, densely sampled.
    let pts: Vec<Point3> = (0..2001)
        .map(|i| {
            let t = i as f64 / 2000.0 * std::f64::consts::TAU;
            Point3::new(10.0 * t.cos(), 10.0 * t.sin(), 3.0 * t)
        })
        .collect();
    for p in [2usize, 3, 5] {
        let spans = [4usize, 8, 16];
        let e: Vec<f64> = spans
            .iter()
            .map(|&s| fit_curve(&pts, &CurveFitOptions::new(p, s + p)).unwrap().1.max_mm)
            .collect();
        for w in e.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!(order >= p as f64 + 0.5, "degree {p}: errors {e:?}");
        }
    }
}

#[test]
fn fairness_reduces_energy_monotonically() {
    let s = known_surface();
    let (mut pts, par) = samples(&s, 15, 5);
    let mut rng = Lcg(99);
    for p in pts.iter_mut() {
        p.z += 0.5 * (rng.next() - 0.5);
    }
    let mut last: Option<(f64, f64)> = None;
    for lambda in [0.0, 1e-4, 1e-3, 1e-2, 1e-1, 1.0] {
        let opts = SurfaceFitOptions { fairness: lambda, ..SurfaceFitOptions::new((3, 3), (5, 5)) };
        let (_, rep) = fit_surface(&pts, &par, &opts).unwrap();
        if let Some((e, r)) = last {
            assert!(rep.energy < e, "λ {lambda}: energy {} after {e}", rep.energy);
            assert!(rep.rms_mm >= r * (1.0 - 1e-12), "λ {lambda}: rms {} after {r}", rep.rms_mm);
        }
        last = Some((rep.energy, rep.rms_mm));
    }
    // Curves likewise.
    let mut rng = Lcg(5);
    let pts: Vec<Point3> = (0..200)
        .map(|i| {
            let t = i as f64 / 199.0 * 3.0;
            Point3::new(20.0 * t, 5.0 * t.sin() + rng.next() - 0.5, rng.next() - 0.5)
        })
        .collect();
    let mut last = f64::INFINITY;
    for lambda in [0.0, 1e-6, 1e-4, 1e-2] {
        let opts = CurveFitOptions { fairness: lambda, ..CurveFitOptions::new(3, 30) };
        let (_, rep) = fit_curve(&pts, &opts).unwrap();
        assert!(rep.energy < last);
        last = rep.energy;
    }
}

#[test]
fn under_determined_fits_fail_clearly_and_fairness_fixes_them() {
    let s = known_surface();
    let (pts, par) = samples(&s, 12, 1);
    // Keep only u < 0.8 of the domain [0, 2]: control points near u = 2 see no data.
    let (p2, q2): (Vec<Point3>, Vec<[f64; 2]>) =
        pts.iter().zip(&par).filter(|(_, uv)| uv[0] < 0.8).map(|(p, uv)| (*p, *uv)).unzip();
    let mut opts = SurfaceFitOptions::new((3, 2), (4, 3));
    opts.domain = Some(s.domain());
    match fit_surface(&p2, &q2, &opts) {
        Err(SplineError::FitFailed(msg)) => assert!(msg.contains("no data"), "{msg}"),
        other => panic!("expected FitFailed, got {other:?}"),
    }
    opts.fairness = 1e-3;
    assert!(fit_surface(&p2, &q2, &opts).is_ok());
    // All points on one iso-line v = 2: singular in v.
    let line: Vec<[f64; 2]> = (0..50).map(|i| [i as f64 / 49.0 * 2.0, 2.0]).collect();
    let lp: Vec<Point3> = line.iter().map(|uv| s.point(uv[0], uv[1])).collect();
    opts.fairness = 0.0;
    assert!(matches!(fit_surface(&lp, &line, &opts), Err(SplineError::FitFailed(_))));
    // Bad input.
    assert!(fit_surface(&lp, &line[..3], &opts).is_err());
    let mut bad = lp.clone();
    bad[3].y = f64::NAN;
    assert!(matches!(
        fit_surface(&bad, &line, &opts),
        Err(SplineError::NonFiniteValue { index: 3, component: 1, .. })
    ));
    opts.weights = Some(vec![1.0; 49]);
    assert!(matches!(fit_surface(&lp, &line, &opts), Err(SplineError::WeightsLength { .. })));
    let opts =
        SurfaceFitOptions { fixed: vec![(999, Point3::origin())], ..SurfaceFitOptions::new((3, 2), (4, 3)) };
    assert!(matches!(fit_surface(&pts, &par, &opts), Err(SplineError::FitFailed(_))));
    // Curves: fewer points than control points needs fairness; coincident points fail.
    let few: Vec<Point3> = (0..4).map(|i| Point3::new(i as f64, 0.0, 0.0)).collect();
    assert!(matches!(fit_curve(&few, &CurveFitOptions::new(3, 9)), Err(SplineError::FitFailed(_))));
    let opts = CurveFitOptions { fairness: 1e-3, ..CurveFitOptions::new(3, 9) };
    let (_, rep) = fit_curve(&few, &opts).unwrap();
    assert!(rep.max_mm < 1e-9, "a straight line has zero bending energy: {rep:?}");
    assert!(fit_curve(&[Point3::origin(); 5], &CurveFitOptions::new(2, 3)).is_err());
    assert!(fit_curve(&few, &CurveFitOptions::new(0, 3)).is_err());
}

#[test]
fn fits_commute_with_rigid_motions() {
    // Least squares with the thin-plate term is invariant under rotations and translations of the
    // data: fitting moved points gives the moved fit (control points mapped, same residuals).
    use jawcad_core::{Isometry3, Vector3};
    let iso = Isometry3::new(Vector3::new(-20.0, 5.0, 13.0), Vector3::new(0.7, 0.2, -1.1));
    let s = known_surface();
    let (mut pts, par) = samples(&s, 12, 8);
    let mut rng = Lcg(3);
    for p in pts.iter_mut() {
        p.z += rng.next() - 0.5;
    }
    let moved: Vec<Point3> = pts.iter().map(|p| iso * p).collect();
    let opts = SurfaceFitOptions { fairness: 1e-2, ..SurfaceFitOptions::new((3, 3), (4, 4)) };
    let (a, ra) = fit_surface(&pts, &par, &opts).unwrap();
    let (b, rb) = fit_surface(&moved, &par, &opts).unwrap();
    for (pa, pb) in a.control_points().iter().zip(b.control_points()) {
        assert!((iso * pa - pb).norm() < 1e-9);
    }
    assert!((ra.rms_mm - rb.rms_mm).abs() < 1e-10 && (ra.energy - rb.energy).abs() < 1e-8 * ra.energy);
    let cpts: Vec<Point3> =
        (0..50).map(|i| Point3::new(i as f64, (i as f64 * 0.3).sin() * 5.0, 0.1 * i as f64)).collect();
    let cmoved: Vec<Point3> = cpts.iter().map(|p| iso * p).collect();
    let copts = CurveFitOptions { fairness: 1e-5, ..CurveFitOptions::new(4, 12) };
    let (ca, _) = fit_curve(&cpts, &copts).unwrap();
    let (cb, _) = fit_curve(&cmoved, &copts).unwrap();
    for (pa, pb) in ca.control_points().iter().zip(cb.control_points()) {
        assert!((iso * pa - pb).norm() < 1e-9);
    }
}
