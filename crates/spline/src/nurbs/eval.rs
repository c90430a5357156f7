//! Evaluation of NURBS curves and surfaces: points, derivatives of any order, surface normals,
//! boundary and iso-parametric curves.
//!
//! Method: Piegl & Tiller, *The NURBS Book*, 2nd ed. (1997): curve point and derivatives
//! (Algorithms A3.1, A3.2), surface point and derivatives (A3.5, A3.6), applied to the homogeneous
//! control points `Pw = (w·P, w)`, then the rational derivatives by Leibniz's rule (A4.2 for curves,
//! A4.4 for surfaces). Iso-parametric curves are exact: the homogeneous control points of the curve
//! `u = const` are the basis combinations `Σ_i N_{i,p}(u) Pw_{i,j}` of the net's columns, which is
//! what inserting `u` to full multiplicity (A5.1) produces.
//!
//! Parameters outside the domain are clamped to it. Each evaluation allocates only its returned
//! `Vec`; the basis functions and homogeneous sums live in stack arrays of
//! [`basis::MAX_DEGREE`]` + 1` entries (the constructors refuse higher degrees).

use super::basis::{self, MAX_DEGREE};
use super::knots::SurfaceDirection;
use super::{NurbsCurve, NurbsSurface};
use jawcad_core::{Point3, Vector3};

const W: usize = MAX_DEGREE + 1;

/// Binomial coefficient `C(n, k)` as `f64` (exact for the orders used here).
#[inline]
fn binomial(n: usize, k: usize) -> f64 {
    let k = k.min(n - k);
    let mut b = 1.0f64;
    for i in 0..k {
        b = b * (n - i) as f64 / (i + 1) as f64;
    }
    b.round()
}

#[inline]
fn clamp_param(t: f64, (a, b): (f64, f64)) -> f64 {
    // NaN stays NaN (and evaluates to NaN, never panics).
    if t < a {
        a
    } else if t > b {
        b
    } else {
        t
    }
}

/// Reverses a knot vector in place of `t ↦ a + b − t` keeping the domain `[a, b] = [knots[p], knots[n+1]]`;
/// knots equal to `a` or `b` map exactly to `b` or `a`.
pub(crate) fn reversed_knots(knots: &[f64], degree: usize) -> Vec<f64> {
    let m = knots.len() - 1;
    let a = knots[degree];
    let b = knots[m - degree];
    (0..=m)
        .map(|i| {
            let k = knots[m - i];
            if k == b {
                a
            } else if k == a {
                b
            } else {
                a + b - k
            }
        })
        .collect()
}

impl NurbsCurve {
    /// The point `C(t)` (mm, the control points' frame); `t` is clamped to [`NurbsCurve::domain`].
    pub fn point(&self, t: f64) -> Point3 {
        let p = self.degree;
        let n = self.control.len();
        let t = clamp_param(t, self.domain());
        let span = basis::find_span(&self.knots, p, n, t);
        let mut nb = [0.0f64; W];
        basis::basis_functions(&self.knots, p, span, t, &mut nb);
        let mut acc = [0.0f64; 4];
        for (j, &b) in nb[..=p].iter().enumerate() {
            let i = span - p + j;
            let w = self.weights[i] * b;
            let c = &self.control[i];
            acc[0] += w * c.x;
            acc[1] += w * c.y;
            acc[2] += w * c.z;
            acc[3] += w;
        }
        Point3::new(acc[0] / acc[3], acc[1] / acc[3], acc[2] / acc[3])
    }

    /// The derivatives `C^(k)(t)` for `k = 0..=order` (index 0 is the position as a vector), with
    /// respect to the curve's parameter; `t` is clamped to the domain. At a knot the derivatives are
    /// those of the span on its right (the last span at the domain end). Derivatives above the degree
    /// of a polynomial curve are zero; those of a rational curve are not.
    pub fn derivatives(&self, t: f64, order: usize) -> Vec<Vector3> {
        let mut out = vec![Vector3::zeros(); order + 1];
        self.derivatives_into(t, order, &mut out);
        out
    }

    /// [`NurbsCurve::derivatives`] without allocation: writes `C^(k)(t)` into `out[k]` for
    /// `k = 0..=order`. Panics if `out` has fewer than `order + 1` entries.
    pub fn derivatives_into(&self, t: f64, order: usize, out: &mut [Vector3]) {
        let p = self.degree;
        let n = self.control.len();
        let t = clamp_param(t, self.domain());
        let span = basis::find_span(&self.knots, p, n, t);
        let du = order.min(p);
        let mut ders = [0.0f64; W * W];
        basis::basis_derivatives(&self.knots, p, span, t, du, &mut ders);
        // Homogeneous derivatives A^(k) (in the output) and w^(k) (on the stack).
        let out = &mut out[..=order];
        out.fill(Vector3::zeros());
        let mut wd = [0.0f64; W];
        for k in 0..=du {
            let row = &ders[k * (p + 1)..(k + 1) * (p + 1)];
            let mut a = Vector3::zeros();
            let mut ws = 0.0;
            for (j, &b) in row.iter().enumerate() {
                let i = span - p + j;
                let w = self.weights[i] * b;
                a += self.control[i].coords * w;
                ws += w;
            }
            out[k] = a;
            wd[k] = ws;
        }
        // A4.2: C^(k) = (A^(k) − Σ_{i=1..k} C(k,i) w^(i) C^(k−i)) / w, in place (C^(k−i) done).
        for k in 0..=order {
            let mut v = out[k];
            for i in 1..=k.min(du) {
                v -= out[k - i] * (binomial(k, i) * wd[i]);
            }
            out[k] = v / wd[0];
        }
    }

    /// The same curve traversed backwards: parameter `t ↦ a + b − t` on the same domain `[a, b]`.
    pub fn reversed(&self) -> NurbsCurve {
        let mut control = self.control.clone();
        control.reverse();
        let mut weights = self.weights.clone();
        weights.reverse();
        NurbsCurve { degree: self.degree, knots: reversed_knots(&self.knots, self.degree), control, weights }
    }
}

impl NurbsSurface {
    /// The point `S(u, v)`; `(u, v)` is clamped to [`NurbsSurface::domain`].
    pub fn point(&self, u: f64, v: f64) -> Point3 {
        let (p, q) = (self.degree_u, self.degree_v);
        let ((u0, u1), (v0, v1)) = self.domain();
        let u = clamp_param(u, (u0, u1));
        let v = clamp_param(v, (v0, v1));
        let su = basis::find_span(&self.knots_u, p, self.count_u, u);
        let sv = basis::find_span(&self.knots_v, q, self.count_v, v);
        let mut nu = [0.0f64; W];
        let mut nv = [0.0f64; W];
        basis::basis_functions(&self.knots_u, p, su, u, &mut nu);
        basis::basis_functions(&self.knots_v, q, sv, v, &mut nv);
        let mut acc = [0.0f64; 4];
        for (l, &bv) in nv[..=q].iter().enumerate() {
            let j = sv - q + l;
            let mut tmp = [0.0f64; 4];
            for (k, &bu) in nu[..=p].iter().enumerate() {
                let idx = (su - p + k) * self.count_v + j;
                let w = self.weights[idx] * bu;
                let c = &self.control[idx];
                tmp[0] += w * c.x;
                tmp[1] += w * c.y;
                tmp[2] += w * c.z;
                tmp[3] += w;
            }
            for d in 0..4 {
                acc[d] += bv * tmp[d];
            }
        }
        Point3::new(acc[0] / acc[3], acc[1] / acc[3], acc[2] / acc[3])
    }

    /// The partial derivatives `d[k][l] = ∂^{k+l} S / ∂u^k ∂v^l` at `(u, v)` for `k + l ≤ order`
    /// (`d[0][0]` is the position as a vector); entries with `k + l > order` are zero. The result is
    /// `(order + 1) × (order + 1)`. `(u, v)` is clamped to the domain; at a knot the span on the right
    /// (above) is used.
    pub fn derivatives(&self, u: f64, v: f64, order: usize) -> Vec<Vec<Vector3>> {
        let w = order + 1;
        let mut flat = vec![Vector3::zeros(); w * w];
        self.derivatives_into(u, v, order, &mut flat);
        flat.chunks_exact(w).map(|r| r.to_vec()).collect()
    }

    /// [`NurbsSurface::derivatives`] without allocation: writes `∂^{k+l}S/∂u^k∂v^l` into
    /// `out[k * (order + 1) + l]` (zero where `k + l > order`). Panics if `out` has fewer than
    /// `(order + 1)²` entries.
    pub fn derivatives_into(&self, u: f64, v: f64, order: usize, out: &mut [Vector3]) {
        let (p, q) = (self.degree_u, self.degree_v);
        let ((u0, u1), (v0, v1)) = self.domain();
        let u = clamp_param(u, (u0, u1));
        let v = clamp_param(v, (v0, v1));
        let su = basis::find_span(&self.knots_u, p, self.count_u, u);
        let sv = basis::find_span(&self.knots_v, q, self.count_v, v);
        let du = order.min(p);
        let dv = order.min(q);
        let mut nu = [0.0f64; W * W];
        let mut nv = [0.0f64; W * W];
        basis::basis_derivatives(&self.knots_u, p, su, u, du, &mut nu);
        basis::basis_derivatives(&self.knots_v, q, sv, v, dv, &mut nv);
        let ow = order + 1;
        let out = &mut out[..ow * ow];
        out.fill(Vector3::zeros());
        // Homogeneous derivatives (A3.6): A^{(k,l)} into `out`, w^{(k,l)} on the stack.
        let mut wd = [[0.0f64; W]; W];
        for k in 0..=du {
            let rowu = &nu[k * (p + 1)..(k + 1) * (p + 1)];
            let mut tmp = [[0.0f64; 4]; W];
            for (s, t) in tmp[..=q].iter_mut().enumerate() {
                let j = sv - q + s;
                for (r, &b) in rowu.iter().enumerate() {
                    let idx = (su - p + r) * self.count_v + j;
                    let w = self.weights[idx] * b;
                    let c = &self.control[idx];
                    t[0] += w * c.x;
                    t[1] += w * c.y;
                    t[2] += w * c.z;
                    t[3] += w;
                }
            }
            for l in 0..=dv.min(order - k) {
                let rowv = &nv[l * (q + 1)..(l + 1) * (q + 1)];
                let mut acc = [0.0f64; 4];
                for (s, &b) in rowv.iter().enumerate() {
                    for d in 0..4 {
                        acc[d] += b * tmp[s][d];
                    }
                }
                out[k * ow + l] = Vector3::new(acc[0], acc[1], acc[2]);
                wd[k][l] = acc[3];
            }
        }
        // A4.4, in place: every term on the right uses entries with smaller (k, l), already final.
        let w0 = wd[0][0];
        for k in 0..=order {
            for l in 0..=(order - k) {
                let mut val = out[k * ow + l];
                for j in 1..=l.min(dv) {
                    val -= out[k * ow + l - j] * (binomial(l, j) * wd[0][j]);
                }
                for i in 1..=k.min(du) {
                    val -= out[(k - i) * ow + l] * (binomial(k, i) * wd[i][0]);
                    let mut v2 = Vector3::zeros();
                    for j in 1..=l.min(dv) {
                        v2 += out[(k - i) * ow + l - j] * (binomial(l, j) * wd[i][j]);
                    }
                    val -= v2 * binomial(k, i);
                }
                out[k * ow + l] = val / w0;
            }
        }
    }

    /// The first partial derivatives `(S_u, S_v)` at `(u, v)` (clamped to the domain).
    pub fn tangents(&self, u: f64, v: f64) -> (Vector3, Vector3) {
        let mut d = [Vector3::zeros(); 4];
        self.derivatives_into(u, v, 1, &mut d);
        (d[2], d[1])
    }

    /// The unit normal `S_u × S_v / |S_u × S_v|` at `(u, v)` (clamped to the domain), or `None` where
    /// the surface is degenerate: the parallelogram of the tangents is degenerate by
    /// [`jawcad_core::tol::is_degenerate_area`] (`|S_u × S_v| ≤ 2·10⁻¹² max(|S_u|, |S_v|)²`: a pole,
    /// where one tangent vanishes up to round-off, or parallel tangents).
    pub fn normal(&self, u: f64, v: f64) -> Option<Vector3> {
        let (su, sv) = self.tangents(u, v);
        let n = su.cross(&sv);
        let len = n.norm();
        let lmax2 = su.norm_squared().max(sv.norm_squared());
        if jawcad_core::tol::is_degenerate_area(len, lmax2) || !len.is_finite() {
            return None;
        }
        Some(n / len)
    }

    /// The control net of an iso-parametric curve: `Σ_r N_r(t) Pw` along `dir` (u: the curve
    /// `u = t`, running along v; v: the curve `v = t`, running along u), as Cartesian points and
    /// weights.
    fn iso_net(&self, dir: SurfaceDirection, t: f64) -> (Vec<Point3>, Vec<f64>) {
        let (p, knots, count, range, others) = match dir {
            SurfaceDirection::U => {
                (self.degree_u, &self.knots_u, self.count_u, self.domain().0, self.count_v)
            }
            SurfaceDirection::V => {
                (self.degree_v, &self.knots_v, self.count_v, self.domain().1, self.count_u)
            }
        };
        let index = |r: usize, k: usize| match dir {
            SurfaceDirection::U => r * self.count_v + k,
            SurfaceDirection::V => k * self.count_v + r,
        };
        let t = clamp_param(t, range);
        let span = basis::find_span(knots, p, count, t);
        let mut n = [0.0f64; W];
        basis::basis_functions(knots, p, span, t, &mut n);
        let mut pts = Vec::with_capacity(others);
        let mut ws = Vec::with_capacity(others);
        for k in 0..others {
            let mut acc = [0.0f64; 4];
            for (r, &b) in n[..=p].iter().enumerate() {
                let idx = index(span - p + r, k);
                let w = self.weights[idx] * b;
                let c = &self.control[idx];
                acc[0] += w * c.x;
                acc[1] += w * c.y;
                acc[2] += w * c.z;
                acc[3] += w;
            }
            pts.push(Point3::new(acc[0] / acc[3], acc[1] / acc[3], acc[2] / acc[3]));
            ws.push(acc[3]);
        }
        (pts, ws)
    }

    /// The iso-parametric curve `v ↦ S(u, v)` at fixed `u` (clamped to the u range): exact, of degree
    /// `q` on the surface's v knots.
    pub fn iso_curve_u(&self, u: f64) -> NurbsCurve {
        let (control, weights) = self.iso_net(SurfaceDirection::U, u);
        NurbsCurve { degree: self.degree_v, knots: self.knots_v.clone(), control, weights }
    }

    /// The iso-parametric curve `u ↦ S(u, v)` at fixed `v` (clamped to the v range): exact, of degree
    /// `p` on the surface's u knots.
    pub fn iso_curve_v(&self, v: f64) -> NurbsCurve {
        let (control, weights) = self.iso_net(SurfaceDirection::V, v);
        NurbsCurve { degree: self.degree_u, knots: self.knots_u.clone(), control, weights }
    }

    /// Boundary curve `side` of the domain rectangle, oriented counter-clockwise in `(u, v)`:
    /// side 0 is `v = v0` with u increasing, side 1 `u = u1` with v increasing, side 2 `v = v1` with
    /// u decreasing, side 3 `u = u0` with v decreasing (`side` is taken modulo 4). Exact: where the
    /// knot vector is clamped at that end the boundary row or column of the net (bit for bit),
    /// otherwise the iso-parametric curve (see [`Self::iso_curve_u`]).
    pub fn boundary_curve(&self, side: usize) -> NurbsCurve {
        let side = side % 4;
        let ((u0, u1), (v0, v1)) = self.domain();
        let (p, q) = (self.degree_u, self.degree_v);
        let (nu, nv) = (self.count_u, self.count_v);
        let clamped_start = |k: &[f64], d: usize| k[1..=d].iter().all(|&x| x == k[d]);
        let clamped_end = |k: &[f64], d: usize, n: usize| k[n..n + d].iter().all(|&x| x == k[n]);
        let row = |i: usize| -> NurbsCurve {
            // Fixed u index i: curve along v.
            NurbsCurve {
                degree: q,
                knots: self.knots_v.clone(),
                control: self.control[i * nv..(i + 1) * nv].to_vec(),
                weights: self.weights[i * nv..(i + 1) * nv].to_vec(),
            }
        };
        let col = |j: usize| -> NurbsCurve {
            NurbsCurve {
                degree: p,
                knots: self.knots_u.clone(),
                control: (0..nu).map(|i| self.control[i * nv + j]).collect(),
                weights: (0..nu).map(|i| self.weights[i * nv + j]).collect(),
            }
        };
        match side {
            0 => {
                if clamped_start(&self.knots_v, q) {
                    col(0)
                } else {
                    self.iso_curve_v(v0)
                }
            }
            1 => {
                if clamped_end(&self.knots_u, p, nu) {
                    row(nu - 1)
                } else {
                    self.iso_curve_u(u1)
                }
            }
            2 => {
                if clamped_end(&self.knots_v, q, nv) {
                    col(nv - 1).reversed()
                } else {
                    self.iso_curve_v(v1).reversed()
                }
            }
            _ => {
                if clamped_start(&self.knots_u, p) {
                    row(0).reversed()
                } else {
                    self.iso_curve_u(u0).reversed()
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binomials() {
        assert_eq!(binomial(5, 2), 10.0);
        assert_eq!(binomial(10, 0), 1.0);
        assert_eq!(binomial(10, 10), 1.0);
        assert_eq!(binomial(20, 7), 77520.0);
    }

    #[test]
    fn reversed_knots_keep_domain() {
        let k = [0.0, 0.0, 0.0, 1.0, 3.0, 4.0, 4.0, 4.0];
        assert_eq!(reversed_knots(&k, 2), vec![0.0, 0.0, 0.0, 1.0, 3.0, 4.0, 4.0, 4.0]);
        let k = [0.0, 1.0, 2.0, 3.5, 4.0, 5.0];
        // degree 2, domain [2, 3.5]: t -> 5.5 - t.
        assert_eq!(reversed_knots(&k, 2), vec![0.5, 1.5, 2.0, 3.5, 4.5, 5.5]);
    }
}
