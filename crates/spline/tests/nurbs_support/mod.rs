//! Closed-form NURBS shapes shared by the NURBS tests (exact conics: their radii are known).

#![allow(dead_code)]

use jawcad_core::Point3;
use jawcad_spline::{NurbsCurve, NurbsSurface};

/// 1/√2, the weight of the 9-point circle's corner points.
pub const S2: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// The 9-point circle of radius `r` in the xy plane (Piegl & Tiller §7.5, Ex. 7.2): degree 2,
/// knots {0,0,0,¼,¼,½,½,¾,¾,1,1,1}, square corners with weight √2/2.
pub fn circle(r: f64) -> NurbsCurve {
    let c = [
        (1.0, 0.0),
        (1.0, 1.0),
        (0.0, 1.0),
        (-1.0, 1.0),
        (-1.0, 0.0),
        (-1.0, -1.0),
        (0.0, -1.0),
        (1.0, -1.0),
        (1.0, 0.0),
    ];
    let control = c.iter().map(|&(x, y)| Point3::new(r * x, r * y, 0.0)).collect();
    let weights = (0..9).map(|i| if i % 2 == 1 { S2 } else { 1.0 }).collect();
    let knots = vec![0.0, 0.0, 0.0, 0.25, 0.25, 0.5, 0.5, 0.75, 0.75, 1.0, 1.0, 1.0];
    NurbsCurve::new(2, knots, control, weights).unwrap()
}

/// Sphere of radius `r` about the origin: u from the south pole (u = 0) to the north pole along a
/// rational semicircle in the xz plane, v once around the z axis (9-point circle).
pub fn sphere(r: f64) -> NurbsSurface {
    // Profile (radial, z) and weights: semicircle from (0, -r) through (r, 0) to (0, r).
    let prof = [(0.0, -r, 1.0), (r, -r, S2), (r, 0.0, 1.0), (r, r, S2), (0.0, r, 1.0)];
    let circ = circle(1.0);
    let mut control = Vec::new();
    let mut weights = Vec::new();
    for &(rad, z, wp) in &prof {
        for (c, &wc) in circ.control_points().iter().zip(circ.weights()) {
            control.push(Point3::new(rad * c.x, rad * c.y, z));
            weights.push(wp * wc);
        }
    }
    let ku = vec![0.0, 0.0, 0.0, 0.5, 0.5, 1.0, 1.0, 1.0];
    NurbsSurface::new(2, 2, ku, circ.knots().to_vec(), 5, 9, control, weights).unwrap()
}
