//! The outline of a base in the crown-up frame: a convex polygon built as the intersection of the
//! half-planes of its facets (Sutherland & Hodgman 1974 clipping), each facet placed as the supporting
//! line of the scan's footprint moved out by the margin; heel-corner cuts sized to the profile's
//! `sL`; for a rounded front, circular fillets. See [`crate::base`] for what each angle means.

use crate::base::{BaseProfile, FrontShape};
use crate::base_geom::{area2, clip_half_plane, P2};
use crate::DentalError;
use jawcad_core::tol;

/// The outline and how its facets came out.
#[derive(Clone, Debug)]
pub(crate) struct Outline {
    /// Corners, counter-clockwise seen from +z (crown-up frame, mm).
    pub corners: Vec<P2>,
    /// Length of each heel-corner cut as built (mm; shorter than `sL` where the footprint forbids).
    pub heel_cut_mm: f64,
}

/// A half-plane `n · p ≤ d` with `n` a unit vector.
#[derive(Clone, Copy, Debug)]
struct Half {
    n: P2,
    d: f64,
}

fn support(pts: &[P2], n: P2) -> f64 {
    pts.iter().map(|p| n[0] * p[0] + n[1] * p[1]).fold(f64::NEG_INFINITY, f64::max)
}

fn meet(a: Half, b: Half) -> Option<P2> {
    let det = a.n[0] * b.n[1] - a.n[1] * b.n[0];
    if det.abs() < tol::ANGLE_EPS_DEG.to_radians().sin() {
        return None;
    }
    Some([(a.d * b.n[1] - b.d * a.n[1]) / det, (a.n[0] * b.d - b.n[0] * a.d) / det])
}

/// Builds the outline around `footprint` (crown-up xy of the trimmed scan, mm).
pub(crate) fn outline(
    profile: &BaseProfile,
    footprint: &[P2],
    margin_mm: f64,
) -> Result<Outline, DentalError> {
    if footprint.len() < 3 {
        return Err(DentalError::Base { reason: "the trimmed scan has fewer than three points".into() });
    }
    let (t0, t1, t2) =
        (profile.theta0_deg.to_radians(), profile.theta1_deg.to_radians(), profile.theta2_deg.to_radians());
    let place = |n: P2| Half { n, d: support(footprint, n) + margin_mm };
    let heel = place([0.0, 1.0]);
    let wall_r = place([t1.sin(), -t1.cos()]);
    let wall_l = place([-t1.sin(), -t1.cos()]);
    let front_r = place([t0.cos(), -t0.sin()]);
    let front_l = place([-t0.cos(), -t0.sin()]);
    // Heel-corner cuts: normal at θ2 from the heel's, sized so that the cut is sL long.
    let mut halves = vec![heel, wall_r, wall_l, front_r, front_l];
    let mut heel_cut = f64::INFINITY;
    for (wall, sx) in [(wall_r, 1.0), (wall_l, -1.0)] {
        let n = [sx * t2.sin(), t2.cos()];
        let c = meet(heel, wall)
            .ok_or_else(|| DentalError::Base { reason: "heel and side wall are parallel".into() })?;
        // Along the heel toward the midline and along the wall toward the front, from the corner.
        let u1 = [-sx, 0.0];
        let dw = [-sx * t1.cos(), -t1.sin()];
        let (s1, s2) = (t2.sin(), (t1 + t2).sin());
        let k = ((u1[0] / s1 - dw[0] / s2).powi(2) + (u1[1] / s1 - dw[1] / s2).powi(2)).sqrt();
        let nc = n[0] * c[0] + n[1] * c[1];
        let d_len = nc - profile.sl_mm / k;
        let d_sup = support(footprint, n) + margin_mm;
        let d = d_len.max(d_sup);
        heel_cut = heel_cut.min((nc - d) * k);
        halves.push(Half { n, d });
    }
    if let FrontShape::Rounded { .. } = profile.front {
        halves.push(place([0.0, -1.0]));
    }
    // Intersect with a box far larger than the footprint.
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in footprint {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let r = (hi[0] - lo[0]).max(hi[1] - lo[1]) * 10.0 + 100.0 + margin_mm;
    let (cx, cy) = ((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0);
    let mut poly: Vec<P2> = vec![[cx - r, cy - r], [cx + r, cy - r], [cx + r, cy + r], [cx - r, cy + r]];
    for h in &halves {
        poly = clip_half_plane(&poly, h.n, h.d);
    }
    // Drop (near-)duplicate corners.
    let mut clean: Vec<P2> = Vec::with_capacity(poly.len());
    for p in poly {
        if clean.last().is_none_or(|q: &P2| (q[0] - p[0]).hypot(q[1] - p[1]) > tol::LENGTH_EPS_MM) {
            clean.push(p);
        }
    }
    while clean.len() > 1
        && (clean[0][0] - clean[clean.len() - 1][0]).hypot(clean[0][1] - clean[clean.len() - 1][1])
            <= tol::LENGTH_EPS_MM
    {
        clean.pop();
    }
    if clean.len() < 3 || area2(&clean) <= 0.0 {
        return Err(DentalError::Base {
            reason: "the profile's facets leave no outline around the scan".into(),
        });
    }
    if let FrontShape::Rounded { radius_mm } = profile.front {
        let ymin = clean.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
        clean = fillet_front(&clean, ymin, radius_mm);
    }
    Ok(Outline { corners: clean, heel_cut_mm: heel_cut })
}

/// Rounds the corners of the front (those on the line `y = ymin`) with circular arcs of radius at
/// most `radius` (smaller where an adjacent edge is too short), sampled every ≤ 10°.
fn fillet_front(poly: &[P2], ymin: f64, radius: f64) -> Vec<P2> {
    let n = poly.len();
    let mut out = Vec::with_capacity(n + 32);
    for i in 0..n {
        let (a, v, b) = (poly[(i + n - 1) % n], poly[i], poly[(i + 1) % n]);
        if (v[1] - ymin).abs() > tol::LENGTH_EPS_MM || radius <= 0.0 {
            out.push(v);
            continue;
        }
        let (la, lb) = ((a[0] - v[0]).hypot(a[1] - v[1]), (b[0] - v[0]).hypot(b[1] - v[1]));
        let ua = [(a[0] - v[0]) / la, (a[1] - v[1]) / la];
        let ub = [(b[0] - v[0]) / lb, (b[1] - v[1]) / lb];
        let phi = (ua[0] * ub[0] + ua[1] * ub[1]).clamp(-1.0, 1.0).acos(); // interior angle
        let tan_half = (phi / 2.0).tan();
        // Tangent distance r / tan(φ/2), at most 45 % of either edge.
        let t = (radius / tan_half).min(0.45 * la).min(0.45 * lb);
        let r = t * tan_half;
        let pa = [v[0] + ua[0] * t, v[1] + ua[1] * t];
        let pb = [v[0] + ub[0] * t, v[1] + ub[1] * t];
        // Centre along the bisector at distance r / sin(φ/2).
        let bis = [ua[0] + ub[0], ua[1] + ub[1]];
        let bl = bis[0].hypot(bis[1]);
        let dc = r / (phi / 2.0).sin();
        let c = [v[0] + bis[0] / bl * dc, v[1] + bis[1] / bl * dc];
        let (a0, a1) = ((pa[1] - c[1]).atan2(pa[0] - c[0]), (pb[1] - c[1]).atan2(pb[0] - c[0]));
        let mut sweep = a1 - a0;
        while sweep > std::f64::consts::PI {
            sweep -= std::f64::consts::TAU;
        }
        while sweep < -std::f64::consts::PI {
            sweep += std::f64::consts::TAU;
        }
        let steps = ((sweep.abs() / 10f64.to_radians()).ceil() as usize).max(1);
        for s in 0..=steps {
            let ang = a0 + sweep * s as f64 / steps as f64;
            out.push([c[0] + r * ang.cos(), c[1] + r * ang.sin()]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Jaw;

    /// A horseshoe footprint: the parabola y = x²/40 for |x| ≤ 25 mm, 10 mm wide.
    fn horseshoe() -> Vec<P2> {
        let mut p = Vec::new();
        for k in 0..=50 {
            let x = -25.0 + k as f64;
            for off in [-5.0, 5.0] {
                p.push([x * (1.0 + off / 40.0), x * x / 40.0 + off]);
            }
        }
        p
    }

    /// Signed distance of `p` inside the convex counter-clockwise polygon (positive inside).
    fn depth(poly: &[P2], p: P2) -> f64 {
        (0..poly.len())
            .map(|k| {
                let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
                let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
                -((p[0] - a[0]) * ey - (p[1] - a[1]) * ex) / ex.hypot(ey)
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn lower_outline_clears_the_footprint_and_rounds_its_front() {
        let fp = horseshoe();
        let margin = 3.0;
        let prof = BaseProfile::tweed_modified(Jaw::Lower);
        let o = outline(&prof, &fp, margin).unwrap();
        assert!(area2(&o.corners) > 0.0);
        // Every footprint point is at least the margin inside (here the points that the heel and the
        // walls touch at the margin lie in the corners the heel-corner cuts remove).
        let dmin = fp.iter().map(|&p| depth(&o.corners, p)).fold(f64::INFINITY, f64::min);
        assert!(dmin >= margin - 1e-9, "{dmin}");
        // A pointed (upper) outline of a footprint whose extreme points the heel-corner cuts leave
        // alone touches it at exactly the margin.
        let sq: Vec<P2> = vec![[-5.0, -5.0], [5.0, -5.0], [5.0, 5.0], [-5.0, 5.0], [0.0, -40.0], [0.0, 40.0]];
        let os = outline(&BaseProfile::tweed_modified(Jaw::Upper), &sq, margin).unwrap();
        let ds = sq.iter().map(|&p| depth(&os.corners, p)).fold(f64::INFINITY, f64::min);
        assert!((ds - margin).abs() < 1e-9, "{ds}");
        // The front: the truncation at y_min − margin, and the fillet points on 8 mm circles tangent
        // to it (their centres 8 mm behind the truncation line).
        let ymin_fp = fp.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
        let ymin = o.corners.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
        assert!((ymin - (ymin_fp - margin)).abs() < 1e-9);
        let front: Vec<P2> = o
            .corners
            .iter()
            .copied()
            .filter(|p| p[1] < ymin + 8.0 * (1.0 - (25f64).to_radians().cos()) - 1e-9)
            .collect();
        assert!(front.len() >= 4, "{front:?}");
        // Upper: pointed on the midline.
        let up = outline(&BaseProfile::tweed_modified(Jaw::Upper), &fp, margin).unwrap();
        let tip =
            up.corners.iter().copied().fold([0.0, f64::INFINITY], |a, p| if p[1] < a[1] { p } else { a });
        assert!(tip[0].abs() < 1e-9, "{tip:?}");
        // The horseshoe's back corners limit its heel cuts; the square's leave them sL long.
        assert!(up.heel_cut_mm < 12.5, "{}", up.heel_cut_mm);
        assert!((os.heel_cut_mm - 12.5).abs() < 1e-9, "{}", os.heel_cut_mm);
    }
}
