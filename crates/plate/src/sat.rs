//! Elimination of intersecting rectangles (the plate paper, section "Elimination of intersecting
//! rectangles", Eqs. 16–24): a separating-axis test between cross-section rectangles, and the greedy
//! removal of the rectangle that intersects the most others until none intersect.
//!
//! # The separating-axis test
//!
//! Two convex sets are disjoint exactly when some axis separates their projections (Gottschalk, Lin &
//! Manocha 1996, "OBBTree"; Ericson 2005 §5.2.1). For convex polytopes the axes to try are the face
//! normals of both and the cross products of an edge direction of one with an edge direction of the
//! other. A flat rectangle is the limit of a thin box, whose faces have normals `n` (the plane
//! normal) and `n × e` (the in-plane normals of its edges `e`) and whose edge directions are its
//! edges `e` and `n`. The candidate axes are therefore
//!
//! - the two plane normals `n_a`, `n_b` and `n_a × n_b`;
//! - all 16 cross products `e_a × e_b` of an edge of one with an edge of the other (the paper's
//!   Eq. 20; its Eq. 18 also uses the diagonals, which add nothing for a rectangle);
//! - the in-plane edge normals `n_a × e_a`, `n_b × e_b` and the mixed `n_a × e_b`, `n_b × e_a`,
//!   without which two **coplanar** rectangles (all `e_a × e_b` parallel to `n`) could never be told
//!   apart;
//! - the three coordinate axes, so that a degenerate rectangle (zero area) is still handled.
//!
//! Axes shorter than `sin(ANGLE_EPS_DEG)` times the product of their factors' lengths (parallel
//! edges) are skipped; more axes than the minimum never give a wrong answer, since any axis whose
//! projections do not overlap proves separation. Rectangles are **closed** sets: touching ones (a
//! shared corner or edge, projections meeting at one value) intersect. [`SatOptions::contact_gap_mm`]
//! widens "touching" to "closer than the gap along some axis".
//!
//! # Which pairs, and why consecutive sections are not a special case
//!
//! The paper tests `(G'_n, G'_{n+1})`; here every pair whose bounding spheres overlap is tested
//! (sort-and-sweep along x on `centre.x ± radius`, then the sphere test), so that a plate folding back
//! on itself far from its neighbours is caught too. Consecutive sections of a sweep share no corner:
//! they lie in normal planes of C1 a step apart along the tangent. Two such planes meet in a line at
//! the curve's local radius of curvature ρ from C1, so on a smooth path the rectangles are disjoint
//! as long as the plate's extent in the bending direction is below ρ; they cross exactly where the
//! path bends more sharply than the plate is wide — the paper's "intersecting rectangles" (Fig. 7).
//! No neighbour needs to be skipped.
//!
//! # Removal
//!
//! The intersection graph is computed once (removing a rectangle creates no new intersection). Then,
//! as the paper says, the rectangle that intersects the most others is removed and the counts are
//! updated, until no edge is left. Ties go to the **lowest index**: the paper's program was MATLAB,
//! whose `max` returns the first maximum, and the lowest index is deterministic.
//!
//! Coordinates: those of the rectangles (the bone mesh's frame, mm).

use jawcad_core::{tol, Point3, Vector3};
use rayon::prelude::*;

/// Which pairs of rectangles [`remove_intersecting`] tests.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[non_exhaustive]
pub enum PairScope {
    /// Every pair whose bounding spheres overlap (the default).
    #[default]
    AllPairs,
    /// Only consecutive rectangles `(n, n + 1)`, as the paper's Eqs. 16–17 are written.
    ConsecutiveOnly,
}

/// Options of [`remove_intersecting`].
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize)]
pub struct SatOptions {
    /// Which pairs are tested.
    pub scope: PairScope,
    /// Rectangles closer than this (mm) along every candidate axis count as intersecting; 0 means
    /// only touching or overlapping ones do.
    pub contact_gap_mm: f64,
}

/// What [`remove_intersecting`] did.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct SatOutcome {
    /// `kept[i]`: rectangle `i` is kept (the paper's Eq. 24).
    pub kept: Vec<bool>,
    /// The removed rectangles, in removal order.
    pub removed: Vec<usize>,
    /// How many pairs went through the separating-axis test (after the bounding-sphere pruning).
    pub pairs_tested: usize,
    /// The intersecting pairs found before any removal, `(i, j)` with `i < j`, sorted.
    pub intersecting_pairs: Vec<(usize, usize)>,
}

/// Whether two rectangles (corners in cyclic order) intersect or touch, by the separating-axis test
/// described in the module documentation.
pub fn rectangles_intersect(a: &[Point3; 4], b: &[Point3; 4]) -> bool {
    !separated(a, b, 0.0)
}

/// Whether some candidate axis separates `a` and `b` by more than `gap` (mm).
fn separated(a: &[Point3; 4], b: &[Point3; 4], gap: f64) -> bool {
    let ea: [Vector3; 4] = std::array::from_fn(|k| a[(k + 1) % 4] - a[k]);
    let eb: [Vector3; 4] = std::array::from_fn(|k| b[(k + 1) % 4] - b[k]);
    // Plane normals from the diagonals: exact for a planar quad, a fair mean for a slightly bent one.
    let na = (a[2] - a[0]).cross(&(a[3] - a[1]));
    let nb = (b[2] - b[0]).cross(&(b[3] - b[1]));
    let sin_eps = tol::ANGLE_EPS_DEG.to_radians().sin();
    let try_axis = |x: &Vector3, y: &Vector3| -> bool {
        let c = x.cross(y);
        let l = c.norm();
        let scale = x.norm() * y.norm();
        l > sin_eps * scale && l > 0.0 && separated_along(&(c / l), a, b, gap)
    };
    let try_unit = |d: &Vector3| -> bool {
        let l = d.norm();
        l > 0.0 && separated_along(&(d / l), a, b, gap)
    };
    if try_unit(&na) || try_unit(&nb) {
        return true;
    }
    for x in &ea {
        for y in &eb {
            if try_axis(x, y) {
                return true;
            }
        }
    }
    for k in 0..4 {
        if try_axis(&na, &ea[k]) || try_axis(&nb, &eb[k]) || try_axis(&na, &eb[k]) || try_axis(&nb, &ea[k]) {
            return true;
        }
    }
    if try_axis(&na, &nb) {
        return true;
    }
    [Vector3::x(), Vector3::y(), Vector3::z()].iter().any(|d| separated_along(d, a, b, gap))
}

#[inline]
fn separated_along(d: &Vector3, a: &[Point3; 4], b: &[Point3; 4], gap: f64) -> bool {
    let (mut amin, mut amax, mut bmin, mut bmax) =
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..4 {
        let pa = d.dot(&a[k].coords);
        let pb = d.dot(&b[k].coords);
        amin = amin.min(pa);
        amax = amax.max(pa);
        bmin = bmin.min(pb);
        bmax = bmax.max(pb);
    }
    amax + gap < bmin || bmax + gap < amin
}

/// Tests the pairs of rectangles that can touch and removes, one at a time, the rectangle that
/// intersects the most others (ties: lowest index) until none intersect (module documentation).
/// Rectangles with a non-finite corner are never tested and never removed.
pub fn remove_intersecting(rects: &[[Point3; 4]], opts: &SatOptions) -> SatOutcome {
    let n = rects.len();
    let gap = opts.contact_gap_mm.max(0.0);
    let finite: Vec<bool> = rects
        .iter()
        .map(|r| r.iter().all(|p| p.x.is_finite() && p.y.is_finite() && p.z.is_finite()))
        .collect();
    let (candidates, pairs_tested): (Vec<(usize, usize)>, usize) = match opts.scope {
        PairScope::ConsecutiveOnly => {
            let c: Vec<(usize, usize)> =
                (1..n).filter(|&i| finite[i - 1] && finite[i]).map(|i| (i - 1, i)).collect();
            let t = c.len();
            (c.into_iter().filter(|&(i, j)| !separated(&rects[i], &rects[j], gap)).collect(), t)
        }
        PairScope::AllPairs => all_pairs(rects, &finite, gap),
    };
    let mut pairs = candidates;
    pairs.sort_unstable();

    // Greedy removal on the intersection graph.
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); n];
    for &(i, j) in &pairs {
        adj[i].push(j);
        adj[j].push(i);
    }
    let mut degree: Vec<usize> = adj.iter().map(Vec::len).collect();
    let mut kept = vec![true; n];
    let mut removed = Vec::new();
    loop {
        let mut best: Option<usize> = None;
        for i in 0..n {
            if kept[i] && degree[i] > 0 && best.is_none_or(|b| degree[i] > degree[b]) {
                best = Some(i);
            }
        }
        let Some(r) = best else { break };
        kept[r] = false;
        removed.push(r);
        for &j in &adj[r] {
            if kept[j] {
                degree[j] -= 1;
            }
        }
        degree[r] = 0;
    }
    SatOutcome { kept, removed, pairs_tested, intersecting_pairs: pairs }
}

/// Every intersecting pair among the finite rectangles, with the number of pairs tested.
fn all_pairs(rects: &[[Point3; 4]], finite: &[bool], gap: f64) -> (Vec<(usize, usize)>, usize) {
    // Bounding spheres about the corner mean.
    let spheres: Vec<(Point3, f64)> = rects
        .iter()
        .map(|r| {
            let c = Point3::from((r[0].coords + r[1].coords + r[2].coords + r[3].coords) * 0.25);
            let rad = r.iter().map(|p| (p - c).norm()).fold(0.0, f64::max);
            (c, rad + 0.5 * gap)
        })
        .collect();
    let mut order: Vec<usize> = (0..rects.len()).filter(|&i| finite[i]).collect();
    order.sort_by(|&i, &j| {
        let (ci, ri) = spheres[i];
        let (cj, rj) = spheres[j];
        (ci.x - ri).total_cmp(&(cj.x - rj)).then(i.cmp(&j))
    });
    let per: Vec<(Vec<(usize, usize)>, usize)> = (0..order.len())
        .into_par_iter()
        .map(|p| {
            let i = order[p];
            let (ci, ri) = spheres[i];
            let mut hits = Vec::new();
            let mut tested = 0;
            for &j in &order[p + 1..] {
                let (cj, rj) = spheres[j];
                if cj.x - rj > ci.x + ri {
                    break;
                }
                if (ci - cj).norm() > ri + rj {
                    continue;
                }
                tested += 1;
                if !separated(&rects[i], &rects[j], gap) {
                    hits.push((i.min(j), i.max(j)));
                }
            }
            (hits, tested)
        })
        .collect();
    let tested = per.iter().map(|p| p.1).sum();
    (per.into_iter().flat_map(|p| p.0).collect(), tested)
}
