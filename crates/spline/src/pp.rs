//! Piecewise cubic polynomials in pp form (breaks + local coefficients), vector-valued, and their
//! evaluation (value, first and second derivative).
//!
//! The representation is MATLAB's `mkpp`/`ppval` pp form (de Boor, *A Practical Guide to Splines*,
//! rev. ed. 2001, ch. VII "The pp-representation"): breaks `ξ_0 < … < ξ_m` and, for every interval
//! `i` and component `d`, four coefficients `[a, b, c, e]` (highest power first, as MATLAB stores them)
//! of the local polynomial `a t³ + b t² + c t + e` in `t = x − ξ_i`. Lower-order pieces (lines,
//! parabolas) have leading zeros.
//!
//! Interval choice follows `ppval` and `scipy.interpolate.PPoly`: intervals are half-open `[ξ_i, ξ_{i+1})`
//! except the last, which is closed; sites left of `ξ_0` or right of `ξ_m` are extrapolated with the
//! first or last piece.

use crate::SplineError;

/// Which derivative to evaluate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub enum Derivative {
    /// The function value.
    #[default]
    Value,
    /// The first derivative with respect to the site parameter.
    First,
    /// The second derivative with respect to the site parameter.
    Second,
}

/// A vector-valued piecewise cubic in pp form. Units: whatever the data had (mm for points); the site
/// parameter is the fit's (index, chord length in mm, ...).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PiecewiseCubic {
    breaks: Vec<f64>,
    dim: usize,
    /// `coefs[(i * dim + d) * 4 + k]`, `k = 0..4` = coefficient of `t^(3 - k)`.
    coefs: Vec<f64>,
}

impl PiecewiseCubic {
    /// Builds a pp from its parts: `breaks` (at least two, finite, strictly increasing), the value
    /// dimension `dim` and `coefs` with `4 × dim` finite numbers per interval, laid out as
    /// [`PiecewiseCubic::coefs`] documents.
    pub fn from_parts(breaks: Vec<f64>, dim: usize, coefs: Vec<f64>) -> Result<Self, SplineError> {
        crate::input::check_sites(&breaks, 2, "piecewise polynomial")?;
        let pieces = breaks.len() - 1;
        if dim == 0 || coefs.len() != pieces.saturating_mul(dim).saturating_mul(4) {
            return Err(SplineError::InvalidPiecewise(format!(
                "{} coefficients for {pieces} pieces of dimension {dim} (expected {})",
                coefs.len(),
                pieces * dim * 4
            )));
        }
        if let Some(k) = coefs.iter().position(|c| !c.is_finite()) {
            return Err(SplineError::InvalidPiecewise(format!(
                "coefficient {k} is not finite ({})",
                coefs[k]
            )));
        }
        Ok(Self { breaks, dim, coefs })
    }

    /// Builds a pp from parts the crate's own fits made valid (no checks).
    pub(crate) fn from_parts_trusted(breaks: Vec<f64>, dim: usize, coefs: Vec<f64>) -> Self {
        debug_assert_eq!(coefs.len(), (breaks.len() - 1) * dim * 4);
        Self { breaks, dim, coefs }
    }

    /// The breaks `ξ_0 < … < ξ_m`.
    pub fn breaks(&self) -> &[f64] {
        &self.breaks
    }

    /// Number of pieces (intervals), `m = breaks().len() - 1`.
    pub fn pieces(&self) -> usize {
        self.breaks.len() - 1
    }

    /// Dimension of the values (3 for a space curve).
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// All coefficients: `coefs()[(i * dim + d) * 4 + k]` is the coefficient of `t^(3 − k)` of piece
    /// `i`, component `d`, with `t = x − breaks()[i]` (MATLAB's `pp.coefs` row order, flattened).
    pub fn coefs(&self) -> &[f64] {
        &self.coefs
    }

    /// The four coefficients (highest power first) of piece `i`, component `d`, or `None` if out of range.
    pub fn piece(&self, i: usize, d: usize) -> Option<[f64; 4]> {
        if i >= self.pieces() || d >= self.dim {
            return None;
        }
        let k = (i * self.dim + d) * 4;
        Some([self.coefs[k], self.coefs[k + 1], self.coefs[k + 2], self.coefs[k + 3]])
    }

    /// The piece that evaluates site `x` (ppval's rule: half-open intervals, the last closed, the end
    /// pieces extrapolate). `x` must not be NaN (a NaN gives piece 0).
    pub fn interval(&self, x: f64) -> usize {
        let m = self.pieces();
        // Number of interior breaks ξ_1..ξ_{m-1} that are <= x.
        self.breaks[1..m].partition_point(|&b| b <= x)
    }

    /// Piece for `x`, trying `hint` and `hint + 1` first (sorted sites cost O(1) each).
    #[inline]
    fn locate(&self, x: f64, hint: usize) -> usize {
        let m = self.pieces();
        let b = &self.breaks;
        if hint < m && x >= b[hint] && (hint + 1 == m || x < b[hint + 1]) {
            return hint;
        }
        let h1 = hint + 1;
        if h1 < m && x >= b[h1] && (h1 + 1 == m || x < b[h1 + 1]) {
            return h1;
        }
        self.interval(x)
    }

    /// Evaluates derivative `deriv` at one site into `out` (`dim` entries).
    #[inline]
    fn eval_piece(&self, i: usize, x: f64, deriv: Derivative, out: &mut [f64]) {
        let t = x - self.breaks[i];
        let c = &self.coefs[i * self.dim * 4..(i + 1) * self.dim * 4];
        for (o, q) in out.iter_mut().zip(c.chunks_exact(4)) {
            *o = match deriv {
                Derivative::Value => ((q[0] * t + q[1]) * t + q[2]) * t + q[3],
                Derivative::First => (3.0 * q[0] * t + 2.0 * q[1]) * t + q[2],
                Derivative::Second => 6.0 * q[0] * t + 2.0 * q[1],
            };
        }
    }

    /// Evaluates at every site of `sites` (any order; sorted sites are fastest) into `out`,
    /// row-major (`out[j * dim + d]`), which must hold `sites.len() × dim` numbers.
    pub fn eval_into(&self, sites: &[f64], deriv: Derivative, out: &mut [f64]) -> Result<(), SplineError> {
        let expected = sites.len().saturating_mul(self.dim);
        if out.len() != expected {
            return Err(SplineError::ValuesLength {
                got: out.len(),
                expected,
                n_sites: sites.len(),
                dim: self.dim,
            });
        }
        let mut hint = 0;
        for (j, (&x, o)) in sites.iter().zip(out.chunks_exact_mut(self.dim)).enumerate() {
            if !x.is_finite() {
                return Err(SplineError::NonFiniteSite { index: j, value: x });
            }
            hint = self.locate(x, hint);
            self.eval_piece(hint, x, deriv, o);
        }
        Ok(())
    }

    /// Evaluates at every site of `sites`; returns `sites.len() × dim` numbers, row-major.
    pub fn eval(&self, sites: &[f64], deriv: Derivative) -> Result<Vec<f64>, SplineError> {
        let mut out = vec![0.0; sites.len() * self.dim];
        self.eval_into(sites, deriv, &mut out)?;
        Ok(out)
    }

    /// Evaluates at one site into `out` (`dim` numbers).
    pub fn eval_at(&self, x: f64, deriv: Derivative, out: &mut [f64]) -> Result<(), SplineError> {
        self.eval_into(std::slice::from_ref(&x), deriv, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Closed form: the pp of p(x) = 2 (x-1)^3 - (x-1) + 5 on [1, 2] continued as a line on [2, 3].
    fn sample() -> PiecewiseCubic {
        PiecewiseCubic::from_parts(vec![1.0, 2.0, 3.0], 1, vec![2.0, 0.0, -1.0, 5.0, 0.0, 0.0, 4.0, 6.0])
            .unwrap()
    }

    #[test]
    fn evaluates_closed_form_and_derivatives() {
        let pp = sample();
        let v = pp.eval(&[1.5, 2.0, 2.5, 0.0, 4.0], Derivative::Value).unwrap();
        // 2*0.125 - 0.5 + 5 = 4.75; at 2 the second piece: 6; 2.5 -> 8; left extrapolation of piece 0
        // at 0: 2*(-1) + 1 + 5 = 4; right extrapolation of the line at 4: 6 + 8 = 14.
        assert_eq!(v, vec![4.75, 6.0, 8.0, 4.0, 14.0]);
        let d1 = pp.eval(&[1.5], Derivative::First).unwrap();
        assert_eq!(d1, vec![6.0 * 0.25 - 1.0]);
        let d2 = pp.eval(&[1.5], Derivative::Second).unwrap();
        assert_eq!(d2, vec![12.0 * 0.5]);
    }

    #[test]
    fn rejects_bad_parts_and_sites() {
        assert!(matches!(
            PiecewiseCubic::from_parts(vec![0.0, 1.0], 1, vec![0.0; 3]),
            Err(SplineError::InvalidPiecewise(_))
        ));
        assert!(matches!(
            PiecewiseCubic::from_parts(vec![0.0, 0.0], 1, vec![0.0; 4]),
            Err(SplineError::NotIncreasing { index: 1, .. })
        ));
        let pp = sample();
        assert!(matches!(
            pp.eval(&[1.0, f64::NAN], Derivative::Value),
            Err(SplineError::NonFiniteSite { index: 1, .. })
        ));
        assert!(matches!(
            pp.eval(&[1.0, f64::INFINITY], Derivative::Value),
            Err(SplineError::NonFiniteSite { index: 1, .. })
        ));
        let mut out = [0.0; 2];
        assert!(pp.eval_into(&[1.0], Derivative::Value, &mut out).is_err());
    }

    #[test]
    fn interval_rule_matches_ppval() {
        let pp = sample();
        assert_eq!(pp.interval(-5.0), 0);
        assert_eq!(pp.interval(1.999), 0);
        assert_eq!(pp.interval(2.0), 1);
        assert_eq!(pp.interval(3.0), 1);
        assert_eq!(pp.interval(9.0), 1);
    }
}
