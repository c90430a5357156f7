//! Exact re-parametrisations and rigid or affine motions of NURBS curves and surfaces: reversing a
//! direction (flips a surface's normal), swapping u and v, and mapping the control points.
//!
//! Method: NURBS are affinely invariant (Piegl & Tiller 1997, §4.2 property P4.6 for curves, §4.4
//! P4.27 for surfaces): an affine map applied to the control points (weights unchanged) maps the
//! curve or surface exactly. Reversal maps knots by `t ↦ a + b − t` and reverses the control order.

use super::eval::reversed_knots;
use super::{NurbsCurve, NurbsSurface};
use jawcad_core::{Isometry3, Matrix4};

impl NurbsCurve {
    /// The curve with every control point mapped by the rigid motion `iso` (exact).
    pub fn transformed(&self, iso: &Isometry3) -> NurbsCurve {
        let mut c = self.clone();
        for p in c.control.iter_mut() {
            *p = iso * *p;
        }
        c
    }

    /// The curve with every control point mapped by the affine map `m` (a homogeneous 4×4 matrix whose
    /// last row is `[0, 0, 0, 1]`; exact). `None` if the last row is not affine or a point comes out
    /// not finite.
    pub fn affine_transformed(&self, m: &Matrix4) -> Option<NurbsCurve> {
        let mut c = self.clone();
        for p in c.control.iter_mut() {
            *p = affine(m, p)?;
        }
        Some(c)
    }
}

fn affine(m: &Matrix4, p: &jawcad_core::Point3) -> Option<jawcad_core::Point3> {
    if m[(3, 0)] != 0.0 || m[(3, 1)] != 0.0 || m[(3, 2)] != 0.0 || m[(3, 3)] != 1.0 {
        return None;
    }
    let q = m.transform_point(p);
    (q.x.is_finite() && q.y.is_finite() && q.z.is_finite()).then_some(q)
}

impl NurbsSurface {
    /// The same surface with u reversed: `S'(u, v) = S(u0 + u1 − u, v)` on the same domain. The
    /// normal `S_u × S_v` flips.
    pub fn reversed_u(&self) -> NurbsSurface {
        let (nu, nv) = (self.count_u, self.count_v);
        let mut s = self.clone();
        s.knots_u = reversed_knots(&self.knots_u, self.degree_u);
        for i in 0..nu {
            for j in 0..nv {
                s.control[i * nv + j] = self.control[(nu - 1 - i) * nv + j];
                s.weights[i * nv + j] = self.weights[(nu - 1 - i) * nv + j];
            }
        }
        s
    }

    /// The same surface with v reversed: `S'(u, v) = S(u, v0 + v1 − v)`. The normal flips.
    pub fn reversed_v(&self) -> NurbsSurface {
        let nv = self.count_v;
        let mut s = self.clone();
        s.knots_v = reversed_knots(&self.knots_v, self.degree_v);
        for row in s.control.chunks_exact_mut(nv) {
            row.reverse();
        }
        for row in s.weights.chunks_exact_mut(nv) {
            row.reverse();
        }
        s
    }

    /// The same surface with the parameters swapped: `S'(u, v) = S(v, u)` (degrees, knots and net
    /// transposed). The normal flips.
    pub fn swapped_uv(&self) -> NurbsSurface {
        let (nu, nv) = (self.count_u, self.count_v);
        let mut control = Vec::with_capacity(nu * nv);
        let mut weights = Vec::with_capacity(nu * nv);
        for j in 0..nv {
            for i in 0..nu {
                control.push(self.control[i * nv + j]);
                weights.push(self.weights[i * nv + j]);
            }
        }
        NurbsSurface {
            degree_u: self.degree_v,
            degree_v: self.degree_u,
            knots_u: self.knots_v.clone(),
            knots_v: self.knots_u.clone(),
            count_u: nv,
            count_v: nu,
            control,
            weights,
        }
    }

    /// The surface with every control point mapped by the rigid motion `iso` (exact).
    pub fn transformed(&self, iso: &Isometry3) -> NurbsSurface {
        let mut s = self.clone();
        for p in s.control.iter_mut() {
            *p = iso * *p;
        }
        s
    }

    /// The surface with every control point mapped by the affine map `m` (exact); `None` as for
    /// [`NurbsCurve::affine_transformed`].
    pub fn affine_transformed(&self, m: &Matrix4) -> Option<NurbsSurface> {
        let mut s = self.clone();
        for p in s.control.iter_mut() {
            *p = affine(m, p)?;
        }
        Some(s)
    }
}
