//! Signed-distance primitives and combinators used to build the phantoms.
//!
//! Method: implicit modelling with signed-distance fields (negative inside, mm) and the polynomial
//! smooth minimum, after I. Quílez, "Smooth minimum" (2013) and "2D/3D distance functions"
//! (iquilezles.org/articles/distfunctions, /distfunctions2d); the exact polygon distance is his
//! winding-number `sdPolygon`; the ellipsoid distance is his gradient-normalised approximation
//! `k0 (k0 − 1) / k1`, exact on the surface and first-order accurate near it.
//!
//! All functions work in a local frame given by the caller and return millimetres.

use jawcad_core::{tol, Point3, Vector3};

/// Polynomial smooth minimum of two distances with blend radius `k` (mm): equal to `min(a, b)`
/// where the two differ by more than `k`, and rounds the crease between them elsewhere by at most
/// `k / 4`. `k <= 0` gives the plain minimum.
#[inline]
pub fn smooth_min(a: f64, b: f64, k: f64) -> f64 {
    if k <= 0.0 {
        return a.min(b);
    }
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

/// Smooth subtraction: `a` with `b` carved out, blended over `k` (mm).
#[inline]
pub fn smooth_subtract(a: f64, b: f64, k: f64) -> f64 {
    -smooth_min(-a, b, k)
}

/// Distance from `p` to the segment `a`–`b` minus `radius`: a capsule.
#[inline]
pub fn capsule(p: &Point3, a: &Point3, b: &Point3, radius: f64) -> f64 {
    let pa = p - a;
    let ba = b - a;
    let l2 = ba.norm_squared();
    let h = if l2 > 0.0 { (pa.dot(&ba) / l2).clamp(0.0, 1.0) } else { 0.0 };
    (pa - ba * h).norm() - radius
}

/// Approximate distance to an axis-aligned ellipsoid centred at the origin with semi-axes `r`
/// (mm), evaluated at the local point `q`. Exact on the surface, with unit gradient there.
#[inline]
pub fn ellipsoid(q: &Vector3, r: &Vector3) -> f64 {
    let k0 = Vector3::new(q.x / r.x, q.y / r.y, q.z / r.z).norm();
    let k1 = Vector3::new(q.x / (r.x * r.x), q.y / (r.y * r.y), q.z / (r.z * r.z)).norm();
    if k1 <= 0.0 {
        // At the centre: the distance is the smallest semi-axis, inside.
        return -r.x.min(r.y).min(r.z);
    }
    k0 * (k0 - 1.0) / k1
}

/// Exact distance to a 2-D box centred at the origin with half extents `(hx, hy)` and corner
/// radius `r` (the box's outline includes the rounding: `r <= min(hx, hy)`).
#[inline]
pub fn rounded_box_2d(x: f64, y: f64, hx: f64, hy: f64, r: f64) -> f64 {
    let qx = x.abs() - hx + r;
    let qy = y.abs() - hy + r;
    let ox = qx.max(0.0);
    let oy = qy.max(0.0);
    (ox * ox + oy * oy).sqrt() + qx.max(qy).min(0.0) - r
}

/// Combines a 2-D cross-section distance `d2` with the distance `dz` along the third axis (negative
/// inside the slab): the exact distance to the extrusion of the cross-section.
#[inline]
pub fn extrude(d2: f64, dz: f64) -> f64 {
    let ox = d2.max(0.0);
    let oz = dz.max(0.0);
    d2.max(dz).min(0.0) + (ox * ox + oz * oz).sqrt()
}

/// Exact signed distance from `(x, y)` to a simple closed polygon (any orientation), negative
/// inside (winding-number test).
pub fn polygon_2d(x: f64, y: f64, v: &[[f64; 2]]) -> f64 {
    let n = v.len();
    if n == 0 {
        return f64::INFINITY;
    }
    let mut d = (x - v[0][0]).powi(2) + (y - v[0][1]).powi(2);
    let mut s = 1.0;
    let mut j = n - 1;
    for i in 0..n {
        let (ex, ey) = (v[j][0] - v[i][0], v[j][1] - v[i][1]);
        let (wx, wy) = (x - v[i][0], y - v[i][1]);
        let l2 = ex * ex + ey * ey;
        let h = if l2 > 0.0 { ((wx * ex + wy * ey) / l2).clamp(0.0, 1.0) } else { 0.0 };
        let (bx, by) = (wx - ex * h, wy - ey * h);
        d = d.min(bx * bx + by * by);
        let c1 = y >= v[i][1];
        let c2 = y < v[j][1];
        let c3 = ex * wy > ey * wx;
        if (c1 && c2 && c3) || (!c1 && !c2 && !c3) {
            s = -s;
        }
        j = i;
    }
    s * d.sqrt()
}

/// Central-difference gradient of a field at `p` (step [`tol::SDF_GRADIENT_STEP_MM`]).
pub fn gradient<F: Fn(&Point3) -> f64>(f: &F, p: &Point3) -> Vector3 {
    let h = tol::SDF_GRADIENT_STEP_MM;
    let dx = Vector3::new(h, 0.0, 0.0);
    let dy = Vector3::new(0.0, h, 0.0);
    let dz = Vector3::new(0.0, 0.0, h);
    Vector3::new(f(&(p + dx)) - f(&(p - dx)), f(&(p + dy)) - f(&(p - dy)), f(&(p + dz)) - f(&(p - dz)))
        / (2.0 * h)
}

/// Moves `start` onto the zero level set of `f` by Newton steps along the gradient
/// (`p ← p − f ∇f / |∇f|²`, each step limited to 2 mm). Returns the point and its final |f| (mm).
pub fn project_to_surface<F: Fn(&Point3) -> f64>(f: &F, start: &Point3) -> (Point3, f64) {
    let mut p = *start;
    let mut v = f(&p);
    for _ in 0..100 {
        if v.abs() <= tol::LENGTH_EPS_MM {
            break;
        }
        let g = gradient(f, &p);
        let g2 = g.norm_squared();
        // Zero or NaN gradient: no direction to move in.
        if g2.is_nan() || g2 <= 0.0 {
            break;
        }
        let mut step = g * (v / g2);
        let l = step.norm();
        if l > 2.0 {
            step *= 2.0 / l;
        }
        p -= step;
        v = f(&p);
    }
    (p, v.abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polygon_distance_matches_unit_square_closed_form() {
        let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert!((polygon_2d(0.5, 0.5, &sq) + 0.5).abs() < 1e-15);
        assert!((polygon_2d(2.0, 0.5, &sq) - 1.0).abs() < 1e-15);
        // Corner region: Euclidean distance to (1, 1).
        assert!((polygon_2d(4.0, 5.0, &sq) - 5.0).abs() < 1e-15);
        // Reverse orientation: same field.
        let rev: Vec<_> = sq.iter().rev().copied().collect();
        assert!((polygon_2d(0.25, 0.5, &rev) + 0.25).abs() < 1e-15);
    }

    #[test]
    fn ellipsoid_is_exact_on_axes_near_the_surface() {
        let r = Vector3::new(10.0, 4.5, 5.0);
        // On the x axis, the distance to the surface is |x| − 10.
        assert!((ellipsoid(&Vector3::new(10.0, 0.0, 0.0), &r)).abs() < 1e-12);
        assert!((ellipsoid(&Vector3::new(10.5, 0.0, 0.0), &r) - 0.5).abs() < 0.03);
        assert!((ellipsoid(&Vector3::new(0.0, 0.0, -4.8), &r) + 0.2).abs() < 0.01);
    }

    #[test]
    fn rounded_box_and_capsule_match_closed_forms() {
        assert!((rounded_box_2d(3.0, 0.0, 2.0, 1.0, 0.5) - 1.0).abs() < 1e-15);
        // Corner centre at (1.5, 0.5), radius 0.5: distance along the diagonal.
        let d = rounded_box_2d(2.5, 1.5, 2.0, 1.0, 0.5);
        assert!((d - (2f64.sqrt() - 0.5)).abs() < 1e-15);
        let a = Point3::new(0.0, 0.0, 0.0);
        let b = Point3::new(0.0, 0.0, 10.0);
        assert!((capsule(&Point3::new(3.0, 4.0, 5.0), &a, &b, 1.0) - 4.0).abs() < 1e-15);
        assert!((capsule(&Point3::new(0.0, 0.0, 13.0), &a, &b, 1.0) - 2.0).abs() < 1e-15);
    }

    #[test]
    fn smooth_min_is_min_far_apart_and_bounded_close() {
        assert_eq!(smooth_min(1.0, 5.0, 2.0), 1.0);
        // Equal inputs: lowered by exactly k / 4.
        assert!((smooth_min(1.0, 1.0, 2.0) - 0.5).abs() < 1e-15);
    }

    #[test]
    fn projection_lands_on_a_sphere() {
        let f = |p: &Point3| p.coords.norm() - 7.0;
        let (q, r) = project_to_surface(&f, &Point3::new(20.0, -3.0, 1.0));
        assert!(r < 1e-6);
        assert!((q.coords.norm() - 7.0).abs() < 1e-6);
    }
}
