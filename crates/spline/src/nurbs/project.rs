//! Point inversion: the closest point of a NURBS curve or surface to a given point (the parameter
//! correction of fits, and deviation measurement from a mesh).
//!
//! Method: Piegl & Tiller, *The NURBS Book*, 2nd ed. (1997), §6.1 (Eqs. 6.3–6.8): Newton's iteration
//! on the orthogonality conditions `(S − P)·S_u = (S − P)·S_v = 0`, parameters clamped to the domain
//! (open curves and surfaces). Where the full Newton step is not a descent of the distance (near a
//! maximum or saddle, far from the surface) the Gauss–Newton step (second derivatives dropped, always
//! a descent direction) is taken instead, with step halving. Start values come from the caller (for
//! example the fit's parameters) or from the best sample of a regular grid.
//!
//! Convergence: the step moves the point by less than [`jawcad_core::tol::LENGTH_EPS_MM`] (1 nm), or
//! the residual is orthogonal to the tangents within [`jawcad_core::tol::ANGLE_EPS_DEG`]. The result
//! is a local minimum of the distance; a grid seed makes it the global one for surfaces whose
//! features are larger than the grid's cells.

use super::{NurbsCurve, NurbsSurface};
use jawcad_core::tol::{ANGLE_EPS_DEG, LENGTH_EPS_MM};
use jawcad_core::{Point3, Vector3};

/// Largest number of Newton iterations of a projection.
const MAX_ITERATIONS: usize = 64;

/// The closest point found on a surface.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SurfaceProjection {
    /// Parameters `[u, v]` of the closest point (inside the domain).
    pub uv: [f64; 2],
    /// The closest point `S(u, v)` (mm).
    pub point: Point3,
    /// Distance from the query point (mm).
    pub distance: f64,
    /// Newton iterations taken.
    pub iterations: usize,
    /// Whether a convergence test was met (false: the iteration limit was reached; the result is
    /// still the best point found).
    pub converged: bool,
}

/// The closest point found on a curve.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CurveProjection {
    /// Parameter of the closest point (inside the domain).
    pub t: f64,
    /// The closest point `C(t)` (mm).
    pub point: Point3,
    /// Distance from the query point (mm).
    pub distance: f64,
    /// Newton iterations taken.
    pub iterations: usize,
    /// Whether a convergence test was met.
    pub converged: bool,
}

/// Position and derivatives up to second order of a surface at one point, without allocation.
struct Ders2 {
    s: Vector3,
    su: Vector3,
    sv: Vector3,
    suu: Vector3,
    suv: Vector3,
    svv: Vector3,
}

fn ders2(surf: &NurbsSurface, u: f64, v: f64) -> Ders2 {
    let mut d = [Vector3::zeros(); 9];
    surf.derivatives_into(u, v, 2, &mut d);
    // Layout d[k * 3 + l] = ∂^{k+l} S / ∂u^k ∂v^l.
    Ders2 { s: d[0], su: d[3], sv: d[1], suu: d[6], suv: d[4], svv: d[2] }
}

fn clampf(x: f64, (a, b): (f64, f64)) -> f64 {
    if x.is_nan() {
        a
    } else {
        x.clamp(a, b)
    }
}

/// Whether `r` is orthogonal to `t` within the angle tolerance (or `r` is zero).
fn orthogonal(r: &Vector3, t: &Vector3) -> bool {
    let (rn, tn) = (r.norm(), t.norm());
    rn <= LENGTH_EPS_MM || tn == 0.0 || r.dot(t).abs() <= ANGLE_EPS_DEG.to_radians().sin() * rn * tn
}

impl NurbsSurface {
    /// The closest point to `p` by Newton's iteration from `start` (clamped to the domain); a local
    /// minimum of the distance near `start`.
    pub fn project_point(&self, p: &Point3, start: [f64; 2]) -> SurfaceProjection {
        let (du, dv) = self.domain();
        let mut u = clampf(start[0], du);
        let mut v = clampf(start[1], dv);
        let mut d = ders2(self, u, v);
        let mut r = d.s - p.coords;
        let mut dist2 = r.norm_squared();
        let mut converged = false;
        let mut it = 0;
        while it < MAX_ITERATIONS {
            let (su, sv) = (d.su, d.sv);
            // Converged by zero cosines (P&T Eq. 6.8, second test), respecting the domain's edges:
            // a clamped parameter needs no orthogonality in its direction.
            let gu = r.dot(&su);
            let gv = r.dot(&sv);
            let at_u_edge = (u <= du.0 && gu > 0.0) || (u >= du.1 && gu < 0.0);
            let at_v_edge = (v <= dv.0 && gv > 0.0) || (v >= dv.1 && gv < 0.0);
            if (orthogonal(&r, &su) || at_u_edge) && (orthogonal(&r, &sv) || at_v_edge) {
                converged = true;
                break;
            }
            it += 1;
            // Newton system J δ = −g with J = [[Su·Su + r·Suu, Su·Sv + r·Suv], [.., Sv·Sv + r·Svv]].
            let (a11, a12, a22) = (su.dot(&su), su.dot(&sv), sv.dot(&sv));
            let n11 = a11 + r.dot(&d.suu);
            let n12 = a12 + r.dot(&d.suv);
            let n22 = a22 + r.dot(&d.svv);
            let solve = |m11: f64, m12: f64, m22: f64| -> Option<(f64, f64)> {
                let det = m11 * m22 - m12 * m12;
                if det.is_nan() || det <= 0.0 || m11 <= 0.0 {
                    return None;
                }
                Some(((-gu * m22 + gv * m12) / det, (gu * m12 - gv * m11) / det))
            };
            let mut accepted = false;
            for (m11, m12, m22) in [(n11, n12, n22), (a11, a12, a22)] {
                let Some((mut x, mut y)) = solve(m11, m12, m22) else { continue };
                for _ in 0..30 {
                    let nu = clampf(u + x, du);
                    let nv = clampf(v + y, dv);
                    let nd = ders2(self, nu, nv);
                    let nr = nd.s - p.coords;
                    let nd2 = nr.norm_squared();
                    if nd2 <= dist2 {
                        let moved = (nd.s - d.s).norm();
                        u = nu;
                        v = nv;
                        d = nd;
                        r = nr;
                        dist2 = nd2;
                        accepted = true;
                        if moved <= LENGTH_EPS_MM {
                            converged = true;
                        }
                        break;
                    }
                    x *= 0.5;
                    y *= 0.5;
                }
                if accepted {
                    break;
                }
            }
            if !accepted || converged {
                // No step decreases the distance: a (constrained) minimum up to round-off.
                converged = true;
                break;
            }
        }
        SurfaceProjection {
            uv: [u, v],
            point: Point3::from(d.s),
            distance: dist2.sqrt(),
            iterations: it,
            converged,
        }
    }

    /// The closest point to `p`: Newton's iteration started from each of the [`SEEDS_TRIED`] best
    /// samples of a `seeds × seeds` grid of parameters (at least 2 per direction; 8–16 suits a patch
    /// that bends by less than a half-turn per cell), the nearest result kept. Several starts make
    /// the result robust at a closed surface's seam, where the best sample may lie on the wrong
    /// side of the domain edge.
    pub fn closest_point(&self, p: &Point3, seeds: usize) -> SurfaceProjection {
        let n = seeds.max(2);
        let ((u0, u1), (v0, v1)) = self.domain();
        let mut best = [(f64::INFINITY, [u0, v0]); SEEDS_TRIED];
        for a in 0..n {
            let u = u0 + (u1 - u0) * a as f64 / (n - 1) as f64;
            for b in 0..n {
                let v = v0 + (v1 - v0) * b as f64 / (n - 1) as f64;
                let d2 = (self.point(u, v) - p).norm_squared();
                insert_best(&mut best, d2, [u, v]);
            }
        }
        let mut out: Option<SurfaceProjection> = None;
        for &(d2, uv) in &best {
            if d2.is_finite() {
                let pr = self.project_point(p, uv);
                if out.is_none_or(|o| pr.distance < o.distance) {
                    out = Some(pr);
                }
            }
        }
        out.unwrap_or_else(|| self.project_point(p, [u0, v0]))
    }
}

/// Number of grid samples [`NurbsSurface::closest_point`] and [`NurbsCurve::closest_point`] start
/// Newton's iteration from.
pub const SEEDS_TRIED: usize = 3;

/// Keeps `best` sorted by distance with the `SEEDS_TRIED` smallest entries.
fn insert_best<T: Copy>(best: &mut [(f64, T); SEEDS_TRIED], d2: f64, x: T) {
    if d2 < best[SEEDS_TRIED - 1].0 {
        let mut k = SEEDS_TRIED - 1;
        while k > 0 && best[k - 1].0 > d2 {
            best[k] = best[k - 1];
            k -= 1;
        }
        best[k] = (d2, x);
    }
}

impl NurbsCurve {
    /// The closest point to `p` by Newton's iteration from `start` (clamped to the domain).
    pub fn project_point(&self, p: &Point3, start: f64) -> CurveProjection {
        let dom = self.domain();
        let mut t = clampf(start, dom);
        let mut d = [Vector3::zeros(); 3];
        self.derivatives_into(t, 2, &mut d);
        let mut r = d[0] - p.coords;
        let mut dist2 = r.norm_squared();
        let mut converged = false;
        let mut it = 0;
        while it < MAX_ITERATIONS {
            let g = r.dot(&d[1]);
            let at_edge = (t <= dom.0 && g > 0.0) || (t >= dom.1 && g < 0.0);
            if orthogonal(&r, &d[1]) || at_edge {
                converged = true;
                break;
            }
            it += 1;
            let newton = d[1].norm_squared() + r.dot(&d[2]);
            let gauss = d[1].norm_squared();
            let mut accepted = false;
            for h in [newton, gauss] {
                if h.is_nan() || h <= 0.0 {
                    continue;
                }
                let mut x = -g / h;
                for _ in 0..30 {
                    let nt = clampf(t + x, dom);
                    let mut nd = [Vector3::zeros(); 3];
                    self.derivatives_into(nt, 2, &mut nd);
                    let nr = nd[0] - p.coords;
                    if nr.norm_squared() <= dist2 {
                        let moved = (nd[0] - d[0]).norm();
                        t = nt;
                        d = nd;
                        r = nr;
                        dist2 = r.norm_squared();
                        accepted = true;
                        converged = moved <= LENGTH_EPS_MM;
                        break;
                    }
                    x *= 0.5;
                }
                if accepted {
                    break;
                }
            }
            if !accepted || converged {
                converged = true;
                break;
            }
        }
        CurveProjection { t, point: Point3::from(d[0]), distance: dist2.sqrt(), iterations: it, converged }
    }

    /// The closest point to `p`: Newton's iteration from each of the [`SEEDS_TRIED`] best of
    /// `seeds` (at least 2) equally spaced parameters, the nearest result kept.
    pub fn closest_point(&self, p: &Point3, seeds: usize) -> CurveProjection {
        let n = seeds.max(2);
        let (a, b) = self.domain();
        let mut best = [(f64::INFINITY, a); SEEDS_TRIED];
        for k in 0..n {
            let t = a + (b - a) * k as f64 / (n - 1) as f64;
            let d2 = (self.point(t) - p).norm_squared();
            insert_best(&mut best, d2, t);
        }
        let mut out: Option<CurveProjection> = None;
        for &(d2, t) in &best {
            if d2.is_finite() {
                let pr = self.project_point(p, t);
                if out.is_none_or(|o| pr.distance < o.distance) {
                    out = Some(pr);
                }
            }
        }
        out.unwrap_or_else(|| self.project_point(p, a))
    }
}
