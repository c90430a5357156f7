//! Small planar-geometry helpers of the base builder: the crown-up frame, polygon area and
//! containment, convex hulls (Andrew's monotone chain, 1979), half-plane clipping of convex polygons
//! (Sutherland & Hodgman 1974) and ear-clipping triangulation of simple polygons (Meisters 1975).

use crate::{ArchFrame, Jaw};
use jawcad_core::{tol, Isometry3, Vector3};

/// A point of the plane (mm).
pub(crate) type P2 = [f64; 2];

/// The motion from the scan's frame to the *crown-up frame*: the occlusal frame for a lower arch;
/// for an upper arch the occlusal frame turned 180° about its y axis (x → −x, z → −z), so that the
/// crowns point to +z and the base lies below in both cases. Right-handed; y stays posterior.
pub(crate) fn crown_up(frame: &ArchFrame) -> Isometry3 {
    match frame.jaw {
        Jaw::Lower => frame.scan_to_occlusal,
        Jaw::Upper => {
            let flip = Isometry3::rotation(Vector3::new(0.0, std::f64::consts::PI, 0.0));
            flip * frame.scan_to_occlusal
        }
    }
}

/// Twice the signed area of a closed polygon (positive when counter-clockwise).
pub(crate) fn area2(poly: &[P2]) -> f64 {
    let n = poly.len();
    let mut s = 0.0;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        s += a[0] * b[1] - a[1] * b[0];
    }
    s
}

/// `(b − a) × (c − a)`.
#[inline]
pub(crate) fn cross(a: P2, b: P2, c: P2) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Whether `p` lies inside the closed polygon (even–odd rule).
pub(crate) fn inside(poly: &[P2], p: P2) -> bool {
    let n = poly.len();
    let mut c = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                c = !c;
            }
        }
        j = i;
    }
    c
}

/// Indices of the convex hull's corners, counter-clockwise, collinear points left out.
pub(crate) fn convex_hull(pts: &[P2]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..pts.len()).collect();
    idx.sort_by(|&a, &b| {
        pts[a][0].total_cmp(&pts[b][0]).then(pts[a][1].total_cmp(&pts[b][1])).then(a.cmp(&b))
    });
    idx.dedup_by(|a, b| pts[*a] == pts[*b]);
    if idx.len() < 3 {
        return idx;
    }
    let mut h: Vec<usize> = Vec::with_capacity(2 * idx.len());
    for pass in 0..2 {
        let start = h.len();
        let it: Box<dyn Iterator<Item = &usize>> =
            if pass == 0 { Box::new(idx.iter()) } else { Box::new(idx.iter().rev()) };
        for &i in it {
            while h.len() >= start + 2 && cross(pts[h[h.len() - 2]], pts[h[h.len() - 1]], pts[i]) <= 0.0 {
                h.pop();
            }
            h.push(i);
        }
        h.pop();
    }
    h
}

/// Clips a convex polygon (counter-clockwise) by the half-plane `n · p ≤ d`.
pub(crate) fn clip_half_plane(poly: &[P2], n: P2, d: f64) -> Vec<P2> {
    let mut out = Vec::with_capacity(poly.len() + 1);
    let k = poly.len();
    for i in 0..k {
        let (a, b) = (poly[i], poly[(i + 1) % k]);
        let (sa, sb) = (n[0] * a[0] + n[1] * a[1] - d, n[0] * b[0] + n[1] * b[1] - d);
        if sa <= 0.0 {
            out.push(a);
        }
        if (sa < 0.0 && sb > 0.0) || (sa > 0.0 && sb < 0.0) {
            let t = sa / (sa - sb);
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
    }
    out
}

/// Triangulates a simple polygon given counter-clockwise by ear clipping; returns index triples
/// (counter-clockwise). Among the ears it cuts the one with the largest smallest angle first, which
/// keeps slivers away where the polygon allows. `None` when no ear is found (not simple).
pub(crate) fn ear_clip(poly: &[P2]) -> Option<Vec<[usize; 3]>> {
    let n = poly.len();
    if n < 3 {
        return None;
    }
    let mut idx: Vec<usize> = (0..n).collect();
    let mut out = Vec::with_capacity(n - 2);
    let is_ear = |idx: &[usize], k: usize| -> Option<f64> {
        let m = idx.len();
        let (ia, ib, ic) = (idx[(k + m - 1) % m], idx[k], idx[(k + 1) % m]);
        let (a, b, c) = (poly[ia], poly[ib], poly[ic]);
        // Convex, and not (numerically) collinear: a cut along a straight run would be a sliver.
        let l2 = |p: P2, q: P2| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
        if cross(a, b, c) <= tol::PLANAR_COLLINEAR_REL * l2(a, b).max(l2(b, c)).max(l2(c, a)) {
            return None;
        }
        for &j in idx {
            if j == ia || j == ib || j == ic {
                continue;
            }
            let p = poly[j];
            if p == a || p == b || p == c {
                return None;
            }
            let (ab, bc, ca) = (cross(a, b, p), cross(b, c, p), cross(c, a, p));
            // Strictly inside, or on the new diagonal c–a (points on the polygon's own edges a–b and
            // b–c are collinear neighbours of a run, not obstacles).
            if ab > 0.0 && bc > 0.0 && ca >= 0.0 {
                return None;
            }
        }
        Some(min_angle_cos(a, b, c))
    };
    while idx.len() > 3 {
        let m = idx.len();
        // Best ear: smallest largest-cosine (largest minimum angle).
        let mut best: Option<(f64, usize)> = None;
        for k in 0..m {
            if let Some(q) = is_ear(&idx, k) {
                if best.is_none_or(|(bq, _)| q < bq) {
                    best = Some((q, k));
                }
            }
        }
        let (_, k) = best?;
        out.push([idx[(k + m - 1) % m], idx[k], idx[(k + 1) % m]]);
        idx.remove(k);
    }
    let (a, b, c) = (poly[idx[0]], poly[idx[1]], poly[idx[2]]);
    let l2 = |p: P2, q: P2| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
    if cross(a, b, c) <= tol::PLANAR_COLLINEAR_REL * l2(a, b).max(l2(b, c)).max(l2(c, a)) {
        return None;
    }
    out.push([idx[0], idx[1], idx[2]]);
    Some(out)
}

/// The largest cosine of the three angles of a triangle (1 for a degenerate one).
fn min_angle_cos(a: P2, b: P2, c: P2) -> f64 {
    let cosang = |p: P2, q: P2, r: P2| {
        let (u, v) = ([q[0] - p[0], q[1] - p[1]], [r[0] - p[0], r[1] - p[1]]);
        let (nu, nv) = ((u[0] * u[0] + u[1] * u[1]).sqrt(), (v[0] * v[0] + v[1] * v[1]).sqrt());
        if nu == 0.0 || nv == 0.0 {
            1.0
        } else {
            (u[0] * v[0] + u[1] * v[1]) / (nu * nv)
        }
    };
    cosang(a, b, c).max(cosang(b, c, a)).max(cosang(c, a, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_and_ears_of_a_notched_square() {
        // A square with a notch (a U): area 4·4 − 2·2 = 12.
        let u: Vec<P2> = vec![
            [0.0, 0.0],
            [4.0, 0.0],
            [4.0, 4.0],
            [3.0, 4.0],
            [3.0, 2.0],
            [1.0, 2.0],
            [1.0, 4.0],
            [0.0, 4.0],
        ];
        assert!((area2(&u) / 2.0 - 12.0).abs() < 1e-12);
        let h = convex_hull(&u);
        assert_eq!(h.len(), 4);
        let t = ear_clip(&u).unwrap();
        assert_eq!(t.len(), 6);
        let a: f64 = t.iter().map(|t| cross(u[t[0]], u[t[1]], u[t[2]]) / 2.0).sum();
        assert!((a - 12.0).abs() < 1e-12);
        assert!(inside(&u, [0.5, 3.0]) && !inside(&u, [2.0, 3.0]));
        let c = clip_half_plane(&[[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]], [1.0, 0.0], 1.0);
        assert!((area2(&c) / 2.0 - 2.0).abs() < 1e-12);
    }
}
