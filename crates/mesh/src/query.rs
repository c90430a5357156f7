//! Elementary point, ray and triangle queries used by the BVH ([`crate::bvh`]).
//!
//! - Closest point on a triangle: Ericson, *Real-Time Collision Detection*, Morgan Kaufmann 2005,
//!   section 5.1.5 (Voronoi-region walk, no square roots).
//! - Ray–triangle intersection: Möller & Trumbore, "Fast, minimum storage ray-triangle
//!   intersection", *Journal of Graphics Tools* 2(1), 1997.
//!
//! All coordinates are in the frame of the mesh the triangle comes from (mm).

use jawcad_core::{Point3, Vector3};

/// The closest point of a triangle to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleClosest {
    /// The closest point on the (closed) triangle.
    pub point: Point3,
    /// Its barycentric coordinates `[u, v, w]` with respect to `(a, b, c)`: `point = u a + v b + w c`.
    pub barycentric: [f64; 3],
    /// The squared distance from the query point (mm²).
    pub distance_squared: f64,
}

/// The closest point on triangle `(a, b, c)` to `p` (Ericson 5.1.5). Degenerate triangles are handled:
/// the walk over Voronoi regions then returns the closest point of an edge or vertex.
#[inline]
pub fn closest_point_triangle(p: &Point3, a: &Point3, b: &Point3, c: &Point3) -> TriangleClosest {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return finish(p, *a, [1.0, 0.0, 0.0]);
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return finish(p, *b, [0.0, 1.0, 0.0]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        // d1 - d3 = |ab|²: zero only for a collapsed edge, where the region tests are meaningless.
        let den = d1 - d3;
        if den <= 0.0 || den.is_nan() {
            return degenerate_closest(p, a, b, c);
        }
        let v = d1 / den;
        return finish(p, a + ab * v, [1.0 - v, v, 0.0]);
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return finish(p, *c, [0.0, 0.0, 1.0]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let den = d2 - d6; // |ac|²
        if den <= 0.0 || den.is_nan() {
            return degenerate_closest(p, a, b, c);
        }
        let w = d2 / den;
        return finish(p, a + ac * w, [1.0 - w, 0.0, w]);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let den = (d4 - d3) + (d5 - d6); // |bc|²
        if den <= 0.0 || den.is_nan() {
            return degenerate_closest(p, a, b, c);
        }
        let w = (d4 - d3) / den;
        return finish(p, b + (c - b) * w, [0.0, 1.0 - w, w]);
    }
    let denom = va + vb + vc;
    if denom <= 0.0 || denom.is_nan() {
        // Degenerate (zero-area) triangle whose regions did not resolve: take the best of its edges.
        return degenerate_closest(p, a, b, c);
    }
    let inv = 1.0 / denom;
    let v = vb * inv;
    let w = vc * inv;
    finish(p, a + ab * v + ac * w, [1.0 - v - w, v, w])
}

#[inline(always)]
fn finish(p: &Point3, q: Point3, barycentric: [f64; 3]) -> TriangleClosest {
    TriangleClosest { point: q, barycentric, distance_squared: (p - q).norm_squared() }
}

/// Closest point on segment `ab` to `p`, with its parameter `t` (`q = a + t (b - a)`).
#[inline]
pub fn closest_point_segment(p: &Point3, a: &Point3, b: &Point3) -> (Point3, f64) {
    let ab = b - a;
    let l2 = ab.norm_squared();
    if l2 <= 0.0 || l2.is_nan() {
        return (*a, 0.0);
    }
    let t = ((p - a).dot(&ab) / l2).clamp(0.0, 1.0);
    (a + ab * t, t)
}

#[cold]
fn degenerate_closest(p: &Point3, a: &Point3, b: &Point3, c: &Point3) -> TriangleClosest {
    let (q0, t0) = closest_point_segment(p, a, b);
    let (q1, t1) = closest_point_segment(p, b, c);
    let (q2, t2) = closest_point_segment(p, c, a);
    let cands = [
        finish(p, q0, [1.0 - t0, t0, 0.0]),
        finish(p, q1, [0.0, 1.0 - t1, t1]),
        finish(p, q2, [t2, 0.0, 1.0 - t2]),
    ];
    let mut best = cands[0];
    for c in &cands[1..] {
        if c.distance_squared < best.distance_squared {
            best = *c;
        }
    }
    best
}

/// A ray's hit on a triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleRayHit {
    /// Ray parameter: the hit is at `origin + t dir`.
    pub t: f64,
    /// Barycentric coordinates `[u, v, w]` of the hit with respect to `(a, b, c)`.
    pub barycentric: [f64; 3],
}

/// Intersection of the ray `origin + t dir`, `t_min <= t <= t_max`, with triangle `(a, b, c)`,
/// both faces (Möller–Trumbore 1997). Rays parallel to the triangle's plane (within round-off) and
/// degenerate triangles give `None`.
#[inline]
pub fn ray_triangle(
    origin: &Point3,
    dir: &Vector3,
    a: &Point3,
    b: &Point3,
    c: &Point3,
    t_min: f64,
    t_max: f64,
) -> Option<TriangleRayHit> {
    let e1 = b - a;
    let e2 = c - a;
    let pv = dir.cross(&e2);
    let det = e1.dot(&pv);
    // An exactly zero determinant means the ray is parallel to the plane (or the triangle has no
    // area); nearly parallel rays still give a finite, meaningful answer below.
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let tv = origin - a;
    let u = tv.dot(&pv) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let qv = tv.cross(&e1);
    let v = dir.dot(&qv) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(&qv) * inv;
    if !(t >= t_min && t <= t_max) {
        return None;
    }
    Some(TriangleRayHit { t, barycentric: [1.0 - u - v, u, v] })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> [Point3; 3] {
        [Point3::new(0.0, 0.0, 0.0), Point3::new(2.0, 0.0, 0.0), Point3::new(0.0, 2.0, 0.0)]
    }

    #[test]
    fn closest_point_in_each_voronoi_region_matches_hand_geometry() {
        let [a, b, c] = tri();
        // Above the interior: orthogonal projection, distance = height.
        let r = closest_point_triangle(&Point3::new(0.5, 0.5, 3.0), &a, &b, &c);
        assert_eq!(r.point, Point3::new(0.5, 0.5, 0.0));
        assert_eq!(r.distance_squared, 9.0);
        assert_eq!(r.barycentric, [0.5, 0.25, 0.25]);
        // Beyond vertex a.
        let r = closest_point_triangle(&Point3::new(-1.0, -1.0, 1.0), &a, &b, &c);
        assert_eq!(r.point, a);
        assert_eq!(r.distance_squared, 3.0);
        // Beyond edge bc (the hypotenuse x + y = 2): the foot of (2, 2, 0) is (1, 1, 0).
        let r = closest_point_triangle(&Point3::new(2.0, 2.0, 0.0), &a, &b, &c);
        assert_eq!(r.point, Point3::new(1.0, 1.0, 0.0));
        assert_eq!(r.distance_squared, 2.0);
        assert_eq!(r.barycentric, [0.0, 0.5, 0.5]);
        // Beyond edge ab (y < 0).
        let r = closest_point_triangle(&Point3::new(1.5, -2.0, 0.0), &a, &b, &c);
        assert_eq!(r.point, Point3::new(1.5, 0.0, 0.0));
        assert_eq!(r.distance_squared, 4.0);
    }

    #[test]
    fn degenerate_triangle_gives_closest_point_on_its_segment() {
        let a = Point3::new(0.0, 0.0, 0.0);
        let b = Point3::new(1.0, 0.0, 0.0);
        let c = Point3::new(2.0, 0.0, 0.0);
        let r = closest_point_triangle(&Point3::new(1.5, 1.0, 0.0), &a, &b, &c);
        assert!((r.point - Point3::new(1.5, 0.0, 0.0)).norm() < 1e-15);
        assert!((r.distance_squared - 1.0).abs() < 1e-15);
    }

    #[test]
    fn ray_hits_triangle_at_plane_distance() {
        let [a, b, c] = tri();
        let o = Point3::new(0.5, 0.5, 5.0);
        let d = Vector3::new(0.0, 0.0, -2.0);
        let h = ray_triangle(&o, &d, &a, &b, &c, 0.0, f64::INFINITY).unwrap();
        assert_eq!(h.t, 2.5);
        assert_eq!(h.barycentric, [0.5, 0.25, 0.25]);
        assert!(ray_triangle(&o, &d, &a, &b, &c, 0.0, 2.0).is_none());
        // Parallel ray misses.
        assert!(ray_triangle(&o, &Vector3::x(), &a, &b, &c, 0.0, f64::INFINITY).is_none());
        // Outside the triangle.
        let o2 = Point3::new(1.5, 1.5, 5.0);
        assert!(ray_triangle(&o2, &d, &a, &b, &c, 0.0, f64::INFINITY).is_none());
    }

    /// Regression: a triangle with two equal corners (marching-cubes output has them) gave 0/0 = NaN
    /// on the collapsed edge, which turned mesh-distance means into NaN.
    #[test]
    fn collapsed_edge_gives_the_distance_to_the_remaining_segment() {
        let a = Point3::new(0.0, 0.0, 0.0);
        let c = Point3::new(4.0, 0.0, 0.0);
        for (p, expected) in [
            (Point3::new(-1.0, 0.0, 0.0), 1.0),
            (Point3::new(2.0, 3.0, 0.0), 3.0),
            (Point3::new(0.0, 0.0, 2.0), 2.0),
            (Point3::new(5.0, 0.0, 0.0), 1.0),
        ] {
            for (x, y, z) in [(a, a, c), (a, c, a), (c, a, a), (a, c, c)] {
                let r = closest_point_triangle(&p, &x, &y, &z);
                assert!(r.barycentric.iter().all(|b| b.is_finite()), "{p:?} {x:?} {y:?} {z:?}");
                assert!(
                    (r.distance_squared.sqrt() - expected).abs() < 1e-12,
                    "{p:?}: {}",
                    r.distance_squared
                );
            }
        }
    }
}
