//! Pair the guide curve C2 with the sweep path C1 point by point (the plate paper, end of the section
//! "Cubic-spline data interpolation": "the points stored in C̄2 are arranged in a sequence such that
//! the Euclidean distance between the i-th points of both curves, C̄1 and C̄2, is minimized").
//!
//! Method: for every point of C1, the closest point of the C2 **polyline** (its segments, not only its
//! vertices; Ericson 2005 §5.1.2 closest point on a segment). Minimising each distance separately is
//! what "the distance between the i-th points is minimal" asks; taking the closest point on a segment
//! rather than the closest vertex removes the dependence on how densely C2 was sampled, so the
//! angulation vector C1→C2 does not jump from one C2 sample to the next.
//!
//! Cost `O(|C1| · |C2|)` with a bounding-box lower bound that skips most segments; C1 points are
//! processed in parallel and each answer depends only on its own point (deterministic).
//!
//! Coordinates: the frame of the input points (the bone mesh's frame, mm).

use jawcad_core::Point3;
use jawcad_mesh::query::closest_point_segment;
use rayon::prelude::*;

/// For each point of `c1`, the closest point of the polyline through `c2` (segments, not only
/// vertices). Ties go to the lowest segment index. A one-point `c2` pairs every point with it; an
/// empty `c2` gives an empty result (which [`crate::frame::frames_from_guide`] rejects by length).
pub fn pair_by_least_distance(c1: &[Point3], c2: &[Point3]) -> Vec<Point3> {
    match c2.len() {
        0 => Vec::new(),
        1 => vec![c2[0]; c1.len()],
        _ => {
            // Per-segment boxes for a cheap lower bound on the distance.
            let boxes: Vec<([f64; 3], [f64; 3])> = c2
                .windows(2)
                .map(|w| {
                    let lo = [w[0].x.min(w[1].x), w[0].y.min(w[1].y), w[0].z.min(w[1].z)];
                    let hi = [w[0].x.max(w[1].x), w[0].y.max(w[1].y), w[0].z.max(w[1].z)];
                    (lo, hi)
                })
                .collect();
            // Seed each search with the segment at the same relative position along C2 (usually
            // near the answer), so that the box bound rejects most other segments at once.
            let (n1, ns) = (c1.len(), boxes.len());
            c1.par_iter()
                .enumerate()
                .map(|(i, p)| {
                    let seed = if n1 > 1 { (i * (ns - 1) + (n1 - 1) / 2) / (n1 - 1) } else { 0 };
                    closest_on_polyline(p, c2, &boxes, seed)
                })
                .collect()
        }
    }
}

fn closest_on_polyline(p: &Point3, c2: &[Point3], boxes: &[([f64; 3], [f64; 3])], seed: usize) -> Point3 {
    let pc = [p.x, p.y, p.z];
    let seg = |s: usize| {
        let (q, _) = closest_point_segment(p, &c2[s], &c2[s + 1]);
        (q, (p - q).norm_squared())
    };
    let (mut best, mut best_d2) = seg(seed);
    let mut best_s = seed;
    for (s, (lo, hi)) in boxes.iter().enumerate() {
        let mut lb = 0.0;
        for k in 0..3 {
            let d = (lo[k] - pc[k]).max(pc[k] - hi[k]).max(0.0);
            lb += d * d;
        }
        // Strict: a segment at exactly the best distance is still examined for the lowest-index tie.
        if lb > best_d2 || s == seed {
            continue;
        }
        let (q, d2) = seg(s);
        if d2 < best_d2 || (d2 == best_d2 && s < best_s) {
            best_d2 = d2;
            best = q;
            best_s = s;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vertex_only_pairing_would_be_wrong_here() {
        // C2 is one long segment; C1's points sit above its interior.
        let c2 = [Point3::new(0.0, 1.0, 0.0), Point3::new(10.0, 1.0, 0.0)];
        let c1 = [Point3::new(3.3, 0.0, 0.0), Point3::new(7.0, -2.0, 0.0), Point3::new(12.0, 0.0, 0.0)];
        let p = pair_by_least_distance(&c1, &c2);
        assert!((p[0] - Point3::new(3.3, 1.0, 0.0)).norm() < 1e-12);
        assert!((p[1] - Point3::new(7.0, 1.0, 0.0)).norm() < 1e-12);
        assert!((p[2] - Point3::new(10.0, 1.0, 0.0)).norm() < 1e-12);
        assert!(pair_by_least_distance(&c1, &[]).is_empty());
        assert_eq!(pair_by_least_distance(&c1, &c2[..1]), vec![c2[0]; 3]);
    }
}
