//! Cubic-spline interpolation with MATLAB `spline` semantics: not-a-knot end conditions.
//!
//! Method: de Boor, *A Practical Guide to Splines* (rev. ed. 2001), ch. IV "Piecewise cubic
//! interpolation", the not-a-knot condition (the third derivative is continuous across the second and
//! the second-to-last site); MATLAB `spline`/`csape` and `scipy.interpolate.CubicSpline(bc_type=
//! 'not-a-knot')` implement the same. The slopes `s_i` at the sites solve a tridiagonal system (the
//! not-a-knot rows eliminated to keep it tridiagonal, as SciPy does), solved in O(n) by forward
//! elimination and back substitution, once for all value components; the pieces then follow from
//! cubic Hermite interpolation.
//!
//! Special cases, as MATLAB: two sites give the straight line, three sites the parabola through them
//! (MATLAB returns the parabola as one piece on `[x_0, x_2]`; here it is kept as two pieces so that
//! breaks and sites coincide: the same function).

use crate::input::{check_sites, check_values};
use crate::{PiecewiseCubic, SplineError};

/// The not-a-knot cubic spline interpolant (MATLAB `spline(x, y)`) of vector-valued data.
///
/// `sites`: `n >= 2` finite, strictly increasing parameter values. `values`: `n × dim` finite numbers,
/// row-major (`values[i * dim + d]` is component `d` at site `i`). The result interpolates every
/// value and has breaks equal to `sites`.
///
/// ```
/// use jawcad_spline::{cubic_spline, Derivative};
/// // y = x³ is reproduced exactly by a not-a-knot spline through 4 or more of its points.
/// let x = [0.0, 1.0, 2.5, 3.0, 4.0];
/// let y: Vec<f64> = x.iter().map(|v| v * v * v).collect();
/// let pp = cubic_spline(&x, &y, 1).unwrap();
/// let v = pp.eval(&[1.7], Derivative::Value).unwrap();
/// assert!((v[0] - 1.7f64.powi(3)).abs() < 1e-12);
/// ```
pub fn cubic_spline(sites: &[f64], values: &[f64], dim: usize) -> Result<PiecewiseCubic, SplineError> {
    check_sites(sites, 2, "cubic spline interpolation")?;
    let n = sites.len();
    check_values(values, n, dim)?;
    let x = sites;
    let y = values;
    let m = n - 1;

    // Divided differences (slopes of the chords), m × dim.
    let mut slope = vec![0.0; m * dim];
    for i in 0..m {
        let h = x[i + 1] - x[i];
        for d in 0..dim {
            slope[i * dim + d] = (y[(i + 1) * dim + d] - y[i * dim + d]) / h;
        }
    }

    // Slopes of the interpolant at the sites, n × dim.
    let mut s = vec![0.0; n * dim];
    match n {
        2 => {
            // The straight line: both end slopes equal the chord slope.
            s[..dim].copy_from_slice(&slope[..dim]);
            s[dim..].copy_from_slice(&slope[..dim]);
        }
        3 => {
            // The parabola through the three points: its derivative is linear, with the second
            // divided difference as half its slope.
            let (h0, h1) = (x[1] - x[0], x[2] - x[1]);
            for d in 0..dim {
                let c = (slope[dim + d] - slope[d]) / (h0 + h1);
                s[d] = slope[d] - h0 * c;
                s[dim + d] = slope[d] + h0 * c;
                s[2 * dim + d] = slope[dim + d] + h1 * c;
            }
        }
        _ => solve_not_a_knot(x, &slope, dim, &mut s)?,
    }

    // Hermite pieces, in SciPy's arithmetic: t = (s_i + s_{i+1} − 2 m_i) / h.
    let mut coefs = vec![0.0; m * dim * 4];
    for i in 0..m {
        let h = x[i + 1] - x[i];
        for d in 0..dim {
            let (s0, s1, mi) = (s[i * dim + d], s[(i + 1) * dim + d], slope[i * dim + d]);
            let t = (s0 + s1 - 2.0 * mi) / h;
            let k = (i * dim + d) * 4;
            coefs[k] = t / h;
            coefs[k + 1] = (mi - s0) / h - t;
            coefs[k + 2] = s0;
            coefs[k + 3] = y[i * dim + d];
        }
    }
    Ok(PiecewiseCubic::from_parts_trusted(x.to_vec(), dim, coefs))
}

/// Solves the not-a-knot slope system (n >= 4) into `s` (n × dim) by the Thomas algorithm.
fn solve_not_a_knot(x: &[f64], slope: &[f64], dim: usize, s: &mut [f64]) -> Result<(), SplineError> {
    let n = x.len();
    let dx = |i: usize| x[i + 1] - x[i];
    // Row r: lower[r] s_{r-1} + diag[r] s_r + upper[r] s_{r+1} = rhs_r.
    let row = |r: usize| -> (f64, f64, f64) {
        if r == 0 {
            (0.0, dx(1), x[2] - x[0])
        } else if r == n - 1 {
            (x[n - 1] - x[n - 3], dx(n - 3), 0.0)
        } else {
            (dx(r), 2.0 * (dx(r - 1) + dx(r)), dx(r - 1))
        }
    };
    let rhs = |r: usize, d: usize| -> f64 {
        if r == 0 {
            let (h0, h1, dd) = (dx(0), dx(1), x[2] - x[0]);
            ((h0 + 2.0 * dd) * h1 * slope[d] + h0 * h0 * slope[dim + d]) / dd
        } else if r == n - 1 {
            let (ha, hb, dd) = (dx(n - 3), dx(n - 2), x[n - 1] - x[n - 3]);
            (hb * hb * slope[(n - 3) * dim + d] + (2.0 * dd + hb) * ha * slope[(n - 2) * dim + d]) / dd
        } else {
            3.0 * (dx(r) * slope[(r - 1) * dim + d] + dx(r - 1) * slope[r * dim + d])
        }
    };
    // Forward elimination: cp[r] = modified upper coefficient, s holds the modified right-hand sides.
    let mut cp = vec![0.0; n];
    for r in 0..n {
        let (lo, di, up) = row(r);
        let denom = if r == 0 { di } else { di - lo * cp[r - 1] };
        if !(denom.is_finite() && denom != 0.0) {
            return Err(SplineError::NumericalBreakdown { row: r, pivot: denom });
        }
        cp[r] = up / denom;
        for d in 0..dim {
            let prev = if r == 0 { 0.0 } else { s[(r - 1) * dim + d] };
            s[r * dim + d] = (rhs(r, d) - lo * prev) / denom;
        }
    }
    // Back substitution.
    for r in (0..n - 1).rev() {
        for d in 0..dim {
            s[r * dim + d] -= cp[r] * s[(r + 1) * dim + d];
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Derivative;

    #[test]
    fn two_points_give_the_line_three_the_parabola() {
        let pp = cubic_spline(&[1.0, 3.0], &[2.0, 6.0], 1).unwrap();
        assert_eq!(pp.piece(0, 0), Some([0.0, 0.0, 2.0, 2.0]));
        // Parabola y = x² through x = 0, 1, 3: second derivative 2 everywhere, no cubic term.
        let pp = cubic_spline(&[0.0, 1.0, 3.0], &[0.0, 1.0, 9.0], 1).unwrap();
        for x in [-1.0, 0.5, 2.0, 4.0] {
            let v = pp.eval(&[x], Derivative::Value).unwrap()[0];
            assert!((v - x * x).abs() < 1e-13, "{x}: {v}");
            let d2 = pp.eval(&[x], Derivative::Second).unwrap()[0];
            assert!((d2 - 2.0).abs() < 1e-13);
        }
    }

    #[test]
    fn reproduces_a_cubic_exactly() {
        // Not-a-knot reproduces cubics (de Boor ch. IV): uneven sites, 2-D values.
        let x = [0.0, 0.3, 1.1, 1.2, 2.0, 3.5];
        let f = |t: f64| [t * t * t - 2.0 * t + 1.0, -0.5 * t * t * t + t * t];
        let y: Vec<f64> = x.iter().flat_map(|&t| f(t)).collect();
        let pp = cubic_spline(&x, &y, 2).unwrap();
        for t in [-0.5, 0.2, 0.9, 1.15, 2.7, 4.0] {
            let v = pp.eval(&[t], Derivative::Value).unwrap();
            let e = f(t);
            assert!((v[0] - e[0]).abs() < 1e-12 && (v[1] - e[1]).abs() < 1e-12, "{t}: {v:?} vs {e:?}");
        }
    }

    #[test]
    fn rejects_bad_input() {
        assert!(matches!(cubic_spline(&[0.0], &[1.0], 1), Err(SplineError::TooFewPoints { got: 1, .. })));
        assert!(matches!(
            cubic_spline(&[0.0, 1.0, 1.0], &[1.0, 2.0, 3.0], 1),
            Err(SplineError::NotIncreasing { index: 2, .. })
        ));
        assert!(matches!(
            cubic_spline(&[0.0, 1.0], &[1.0, 2.0, 3.0], 1),
            Err(SplineError::ValuesLength { .. })
        ));
        assert!(matches!(
            cubic_spline(&[0.0, 1.0], &[1.0, f64::NAN], 1),
            Err(SplineError::NonFiniteValue { index: 1, component: 0, .. })
        ));
    }
}
