//! Exact conversion of the plate designer's piecewise cubics (pp form, [`PiecewiseCubic`]) to a
//! cubic B-spline [`NurbsCurve`].
//!
//! Method: each piece `a t³ + b t² + c t + e` on `[ξ_i, ξ_{i+1}]` (`t = x − ξ_i`, `h = ξ_{i+1} − ξ_i`)
//! is rewritten in the Bernstein basis of `s = t / h` (Farin, *Curves and Surfaces for CAGD*, 5th ed.
//! 2002, §4.1 / monomial-to-Bézier conversion): `P0 = e`, `P1 = e + ch/3`, `P2 = e + 2ch/3 + bh²/3`,
//! `P3 = e + ch + bh² + ah³`. The Bézier pieces are joined on a knot vector with triple interior
//! knots at the breaks (Piegl & Tiller 1997, §5.5 on Bézier decomposition, read backwards), sharing
//! each joint point: the result is the pp itself, with the same parameter.
//! [`NurbsCurve::from_piecewise_cubic_reduced`] then removes the knots the pp's continuity allows
//! (Piegl & Tiller A5.8): a C² spline (interpolant, csaps) ends with simple knots at its breaks.

use super::NurbsCurve;
use crate::{PiecewiseCubic, SplineError};
use jawcad_core::Point3;

impl NurbsCurve {
    /// The cubic B-spline (degree 3, all weights 1) that equals `pp` on `[ξ_0, ξ_m]` with the same
    /// parameter: knots `ξ_0` ×4, every interior break ×3, `ξ_m` ×4, and `3m + 1` control points.
    /// Errors: `pp` is not 3-D ([`SplineError::InvalidPiecewise`]), or jumps at a break by more than
    /// [`jawcad_core::tol::PP_CONTINUITY_REL`] of its coefficient scale (a B-spline is continuous).
    pub fn from_piecewise_cubic(pp: &PiecewiseCubic) -> Result<Self, SplineError> {
        if pp.dim() != 3 {
            return Err(SplineError::InvalidPiecewise(format!(
                "conversion to a NURBS curve needs 3-D values; this piecewise cubic has dimension {}",
                pp.dim()
            )));
        }
        let br = pp.breaks();
        let m = pp.pieces();
        let scale = pp.coefs().iter().fold(0.0f64, |s, c| s.max(c.abs()));
        let mut control: Vec<Point3> = Vec::with_capacity(3 * m + 1);
        let mut last_end = [0.0f64; 3];
        for i in 0..m {
            let h = br[i + 1] - br[i];
            let mut q = [[0.0f64; 3]; 4];
            for (d, end) in last_end.iter_mut().enumerate() {
                let k = (i * 3 + d) * 4;
                let (a, b, c, e) = (pp.coefs()[k], pp.coefs()[k + 1], pp.coefs()[k + 2], pp.coefs()[k + 3]);
                let (ch, bh, ah) = (c * h, b * h * h, a * h * h * h);
                q[0][d] = e;
                q[1][d] = e + ch / 3.0;
                q[2][d] = e + 2.0 * ch / 3.0 + bh / 3.0;
                q[3][d] = e + ch + bh + ah;
                if i > 0 {
                    let jump = (*end - e).abs();
                    if jump > jawcad_core::tol::PP_CONTINUITY_REL * scale.max(f64::MIN_POSITIVE) {
                        return Err(SplineError::InvalidPiecewise(format!(
                            "piecewise cubic jumps by {jump} (component {d}) at break {} ({}); a B-spline \
                             curve is continuous",
                            i, br[i]
                        )));
                    }
                }
                *end = q[3][d];
            }
            // The joint point is the right piece's value at its break (ppval's half-open rule).
            let first = if i == 0 { 0 } else { 1 };
            for pt in &q[first..] {
                control.push(Point3::new(pt[0], pt[1], pt[2]));
            }
        }
        let mut knots = Vec::with_capacity(3 * m + 5);
        knots.extend(std::iter::repeat_n(br[0], 4));
        for &b in &br[1..m] {
            knots.extend(std::iter::repeat_n(b, 3));
        }
        knots.extend(std::iter::repeat_n(br[m], 4));
        NurbsCurve::polynomial(3, knots, control)
    }

    /// [`NurbsCurve::from_piecewise_cubic`] followed by knot removal (Piegl & Tiller A5.8) at every
    /// interior break, as far as the curve stays within [`jawcad_core::tol::PP_CONTINUITY_REL`] of the
    /// pp's coefficient scale: breaks where the pp is C² get simple knots (so a csaps or interpolating
    /// spline with `m` pieces has `m + 3` control points), C¹ breaks double knots, C⁰ triple.
    pub fn from_piecewise_cubic_reduced(pp: &PiecewiseCubic) -> Result<Self, SplineError> {
        let mut c = Self::from_piecewise_cubic(pp)?;
        let scale = pp.coefs().iter().fold(0.0f64, |s, c| s.max(c.abs()));
        let tol = jawcad_core::tol::PP_CONTINUITY_REL * scale;
        for &b in &pp.breaks()[1..pp.pieces()] {
            c = c.remove_knot(b, 2, tol).0;
        }
        Ok(c)
    }
}
