//! Point inversion against closed forms: the closest point of a sphere is along the radius at
//! distance |‖P‖ − R|, of a cylinder at |ρ − R|, of a plane patch straight below, and of a circle at
//! |ρ − R| in its plane.

use jawcad_core::{Point3, Vector3};
use jawcad_spline::NurbsSurface;

mod nurbs_support;
use nurbs_support::{circle, sphere};

/// Deterministic directions (golden-angle spiral).
fn directions(n: usize) -> Vec<Vector3> {
    (0..n)
        .map(|k| {
            let z = -0.95 + 1.9 * (k as f64 + 0.5) / n as f64;
            let phi = k as f64 * 2.399963229728653;
            let s = (1.0 - z * z).sqrt();
            Vector3::new(s * phi.cos(), s * phi.sin(), z)
        })
        .collect()
}

#[test]
fn sphere_projection_is_radial() {
    let r = 10.0;
    let s = sphere(r);
    for (k, dir) in directions(60).iter().enumerate() {
        let rho = [3.0, 9.0, 10.5, 25.0][k % 4];
        let p = Point3::from(dir * rho);
        let pr = s.closest_point(&p, 8);
        assert!(pr.converged, "{pr:?}");
        assert!(
            (pr.distance - (rho - r).abs()).abs() < 1e-7,
            "rho {rho}: {} vs {}",
            pr.distance,
            (rho - r).abs()
        );
        assert!((pr.point - Point3::from(dir * r)).norm() < 1e-6, "{:?} vs {:?}", pr.point, dir * r);
        assert!((s.point(pr.uv[0], pr.uv[1]) - pr.point).norm() < 1e-12);
    }
}

#[test]
fn cylinder_and_plane_projection() {
    let r = 4.0;
    let circ = circle(r);
    let mut control = Vec::new();
    let mut weights = Vec::new();
    for &z in &[0.0, 20.0] {
        for (c, &w) in circ.control_points().iter().zip(circ.weights()) {
            control.push(Point3::new(c.x, c.y, z));
            weights.push(w);
        }
    }
    let cyl =
        NurbsSurface::new(1, 2, vec![0.0, 0.0, 1.0, 1.0], circ.knots().to_vec(), 2, 9, control, weights)
            .unwrap();
    for (k, dir) in directions(40).iter().enumerate() {
        let rho = 1.0 + 0.5 * k as f64 % 7.0;
        let xy = Vector3::new(dir.x, dir.y, 0.0).normalize();
        let z = 1.0 + 0.45 * k as f64;
        let p = Point3::new(rho * xy.x, rho * xy.y, z);
        let pr = cyl.closest_point(&p, 8);
        assert!((pr.distance - (rho - r).abs()).abs() < 1e-7, "{pr:?} rho {rho}");
        assert!((pr.point.z - z).abs() < 1e-6);
    }
    // Beyond the end of the cylinder the closest point is on the rim (the domain edge).
    let pr = cyl.closest_point(&Point3::new(7.0, 0.0, 25.0), 8);
    assert!((pr.distance - (9.0f64 + 25.0).sqrt()).abs() < 1e-7, "{pr:?}");
    assert_eq!(pr.uv[0], 1.0);
    // A bilinear plane patch z = 2: straight down.
    let plane = NurbsSurface::bezier(
        (1, 1),
        vec![
            Point3::new(0.0, 0.0, 2.0),
            Point3::new(0.0, 5.0, 2.0),
            Point3::new(8.0, 0.0, 2.0),
            Point3::new(8.0, 5.0, 2.0),
        ],
    )
    .unwrap();
    let pr = plane.project_point(&Point3::new(3.0, 1.0, -4.0), [0.9, 0.9]);
    assert!((pr.distance - 6.0).abs() < 1e-12);
    assert!((pr.uv[0] - 3.0 / 8.0).abs() < 1e-12 && (pr.uv[1] - 0.2).abs() < 1e-12);
}

#[test]
fn circle_projection() {
    let c = circle(5.0);
    for k in 0..50 {
        let a = k as f64 * 0.37;
        let rho = 1.0 + (k % 9) as f64;
        let p = Point3::new(rho * a.cos(), rho * a.sin(), if k % 2 == 0 { 0.0 } else { 2.0 });
        let pr = c.closest_point(&p, 16);
        let want = ((rho - 5.0).powi(2) + p.z * p.z).sqrt();
        assert!((pr.distance - want).abs() < 1e-7, "k {k}: {pr:?} want {want}");
    }
}
