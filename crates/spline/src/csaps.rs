//! Cubic smoothing spline with MATLAB `csaps` semantics (and the Python `csaps` 1.3.3 package's
//! arithmetic), fitted in O(n) by the Reinsch algorithm.
//!
//! The spline `f` minimises `p Σ w_i |y_i − f(x_i)|² + (1 − p) ∫ |f''(t)|² dt` over all `C²` functions,
//! with `p ∈ [0, 1]`: `p = 0` gives the weighted least-squares straight line, `p = 1` the natural cubic
//! interpolant (C. H. Reinsch, "Smoothing by spline functions", Numer. Math. 10, 1967; de Boor,
//! *A Practical Guide to Splines*, rev. ed. 2001, ch. XIV "Smoothing and least-squares approximation",
//! routine `SMOOTH`). With `Q` the `n × (n−2)` second-difference matrix, `R` the `(n−2)²` tridiagonal
//! Gram matrix of the hat functions (scaled by 6, as csaps does: diagonal `2(h_i + h_{i+1})`,
//! off-diagonal `h_{i+1}`) and `W = diag(w)`, the coefficients `u` solve
//! `(6(1 − p) Qᵀ W⁻¹ Q + p R) u = Qᵀ y`, a symmetric positive definite pentadiagonal system. It is
//! factored here as `L D Lᵀ` (unit lower triangular `L` with two sub-diagonals), with the forward
//! substitution fused into the factorisation, so no matrix is ever stored: two `n`-vectors for `L`
//! and one `n × dim` buffer for `u`, then one pass that writes the pp coefficients
//! (fitted values `ŷ = y − 6(1 − p) W⁻¹ Q u`, second derivatives `6 p u`). All value components share
//! one factorisation and one `p`, as csaps does for N-D data.
//!
//! Choice of `p` when none is given (csaps `_compute_smooth`, MATLAB's rule): `p = 1 / (1 + tr(R) /
//! (6 tr(Qᵀ W⁻¹ Q)))`, which balances the traces of the two parts of the matrix. With
//! [`SmoothScale::Normalized`] (csaps `normalizedsmooth=True`, csaps pull request 47) the given
//! `s` (0.5 when none is given) is mapped to `p = s / (s + (1 − s) k)` with
//! `k = 80 span³ n⁻² (1 + span² / Σ h_i²)^(−1/2) ((Σ w)² / Σ w²)^(−1/2)`, which makes the result
//! invariant to the sites' range.
//!
//! Two sites give the straight line through them for every `p` (csaps returns it with `p = 1`).

use crate::input::{check_sites, check_smooth, check_values, check_weights};
use crate::{PiecewiseCubic, SplineError};

/// How the smoothing parameter given in [`CsapsOptions::smooth`] is read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum SmoothScale {
    /// `smooth` is MATLAB's `p` itself (csaps `normalizedsmooth=False`, the default).
    #[default]
    Raw,
    /// `smooth` is csaps's normalised `s ∈ [0, 1]`, mapped to `p` from the sites' span and the
    /// weights (csaps `normalizedsmooth=True`); `None` means `s = 0.5`.
    Normalized,
}

/// Options of a cubic smoothing-spline fit.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct CsapsOptions {
    /// The smoothing parameter in `[0, 1]`; `None`: csaps's automatic choice.
    pub smooth: Option<f64>,
    /// One positive, finite weight per site; `None`: all ones.
    pub weights: Option<Vec<f64>>,
    /// How `smooth` is read.
    pub scale: SmoothScale,
}

/// A fitted cubic smoothing spline: the pp form and the `p` that was used.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SmoothingSpline {
    /// The spline in pp form; breaks are the data sites.
    pub pp: PiecewiseCubic,
    /// The smoothing parameter `p` used (the automatic or normalised choice when that was asked for).
    pub smooth: f64,
}

/// Fits the cubic smoothing spline of vector-valued data (MATLAB `csaps(x, y, p, [], w)`).
///
/// `sites`: `n >= 2` finite, strictly increasing. `values`: `n × dim` finite numbers, row-major
/// (`values[i * dim + d]`). Matches the Python `csaps` package to about 1e-12 relative on
/// well-conditioned data.
///
/// ```
/// use jawcad_spline::{csaps, CsapsOptions, Derivative};
/// let x = [0.0, 1.0, 2.0, 3.0, 4.0];
/// let y = [0.0, 1.2, 1.9, 3.1, 4.0];
/// // p = 0: the least-squares straight line, here y = 0.99 x + 0.06.
/// let fit = csaps(&x, &y, 1, &CsapsOptions { smooth: Some(0.0), ..Default::default() }).unwrap();
/// let v = fit.pp.eval(&[2.0], Derivative::Value).unwrap();
/// assert!((v[0] - (0.99 * 2.0 + 0.06)).abs() < 1e-12);
/// ```
pub fn csaps(
    sites: &[f64],
    values: &[f64],
    dim: usize,
    opts: &CsapsOptions,
) -> Result<SmoothingSpline, SplineError> {
    let mut ws = CsapsWorkspace::default();
    let mut coefs = Vec::new();
    let smooth = ws.fit_coefs(sites, values, dim, opts, &mut coefs)?;
    Ok(SmoothingSpline { pp: PiecewiseCubic::from_parts_trusted(sites.to_vec(), dim, coefs), smooth })
}

/// Reusable scratch for repeated fits (the interactive tier: re-smoothing on every edit without
/// reallocating). Holds the factor and solution buffers; grows to the largest `n` seen.
#[derive(Debug, Clone, Default)]
pub struct CsapsWorkspace {
    l1: Vec<f64>,
    l2: Vec<f64>,
    u: Vec<f64>,
}

impl CsapsWorkspace {
    /// A new, empty workspace.
    pub fn new() -> Self {
        Self::default()
    }

    /// Fits like [`csaps`] and writes the pp coefficients into `coefs` (resized to
    /// `(n − 1) × dim × 4`, laid out as [`PiecewiseCubic::coefs`]); breaks are `sites`.
    /// Returns the `p` used.
    pub fn fit_coefs(
        &mut self,
        sites: &[f64],
        values: &[f64],
        dim: usize,
        opts: &CsapsOptions,
        coefs: &mut Vec<f64>,
    ) -> Result<f64, SplineError> {
        let p = prepare(sites, values, dim, opts)?;
        let n = sites.len();
        // Every coefficient is overwritten below, so existing contents need no zeroing.
        ensure_len(coefs, (n - 1) * dim * 4);
        coefs.truncate((n - 1) * dim * 4);
        if n == 2 {
            // The line through the two points (every p gives it).
            let h = sites[1] - sites[0];
            coefs.fill(0.0);
            for d in 0..dim {
                coefs[d * 4 + 2] = (values[dim + d] - values[d]) / h;
                coefs[d * 4 + 3] = values[d];
            }
            return Ok(p);
        }
        self.run(sites, values, dim, opts, p, &mut Target::Coefs(coefs))?;
        Ok(p)
    }

    /// Fits like [`csaps`] and writes only the smoothed values at the sites into `out`
    /// (`n × dim`, row-major), without building the pp form: the fast path for "smooth a polyline"
    /// (the back substitution and the fitted values share one pass). Returns the `p` used.
    pub fn fit_values_into(
        &mut self,
        sites: &[f64],
        values: &[f64],
        dim: usize,
        opts: &CsapsOptions,
        out: &mut [f64],
    ) -> Result<f64, SplineError> {
        let p = prepare(sites, values, dim, opts)?;
        let n = sites.len();
        if out.len() != values.len() {
            return Err(SplineError::ValuesLength {
                got: out.len(),
                expected: values.len(),
                n_sites: n,
                dim,
            });
        }
        if n == 2 {
            out.copy_from_slice(values);
            return Ok(p);
        }
        self.run(sites, values, dim, opts, p, &mut Target::Values(out))?;
        Ok(p)
    }

    /// Runs the kernel on chunks of at most 4 components (n >= 3).
    fn run(
        &mut self,
        sites: &[f64],
        values: &[f64],
        dim: usize,
        opts: &CsapsOptions,
        p: f64,
        target: &mut Target<'_>,
    ) -> Result<(), SplineError> {
        let n = sites.len();
        let w = opts.weights.as_deref();
        ensure_len(&mut self.l1, n);
        ensure_len(&mut self.l2, n);
        let mut off = 0;
        let mut ok = true;
        while off < dim {
            let width = (dim - off).min(4);
            let (x, y) = (sites, values);
            ok &= match (width, w) {
                (1, None) => self.kernel::<1, _>(x, y, dim, off, p, |_| 1.0, target)?,
                (2, None) => self.kernel::<2, _>(x, y, dim, off, p, |_| 1.0, target)?,
                (3, None) => self.kernel::<3, _>(x, y, dim, off, p, |_| 1.0, target)?,
                (_, None) => self.kernel::<4, _>(x, y, dim, off, p, |_| 1.0, target)?,
                (1, Some(w)) => self.kernel::<1, _>(x, y, dim, off, p, |i| 1.0 / w[i], target)?,
                (2, Some(w)) => self.kernel::<2, _>(x, y, dim, off, p, |i| 1.0 / w[i], target)?,
                (3, Some(w)) => self.kernel::<3, _>(x, y, dim, off, p, |i| 1.0 / w[i], target)?,
                (_, Some(w)) => self.kernel::<4, _>(x, y, dim, off, p, |i| 1.0 / w[i], target)?,
            };
            off += width;
        }
        if ok {
            Ok(())
        } else {
            Err(SplineError::NumericalBreakdown { row: n - 1, pivot: f64::NAN })
        }
    }

    /// The Reinsch solve and pp construction for components `off .. off + D` (n >= 3).
    /// Returns whether every coefficient came out finite.
    #[allow(clippy::too_many_arguments)]
    fn kernel<const D: usize, W: Fn(usize) -> f64>(
        &mut self,
        x: &[f64],
        y: &[f64],
        dim: usize,
        off: usize,
        p: f64,
        iw: W,
        target: &mut Target<'_>,
    ) -> Result<bool, SplineError> {
        let n = x.len();
        let m = n - 2;
        let pp6 = 6.0 * (1.0 - p);
        let l1 = &mut self.l1[..m];
        let l2 = &mut self.l2[..m];
        ensure_len(&mut self.u, n * D);
        let u = &mut self.u[..n * D];
        // Only the padding rows need zeros: every other row is written by the forward pass.
        u[..D].fill(0.0);
        u[(n - 1) * D..].fill(0.0);
        let yv = |i: usize| -> [f64; D] { std::array::from_fn(|d| y[i * dim + off + d]) };
        let h = |i: usize| x[i + 1] - x[i];

        // Forward pass: build row i of A on the fly, factor it (A = L D Lᵀ) and forward-substitute.
        // Rolling state: h_i, h_{i+1} and reciprocals; y_i, y_{i+1}; d_{i-1}, d_{i-2};
        // l1_{i-1}, l2_{i-1}, l2_{i-2}; z_{i-1}, z_{i-2} (L z = b, before the division by D).
        let (mut h0, mut h1) = (h(0), h(1));
        let (mut r0, mut r1) = (1.0 / h0, 1.0 / h1);
        let (mut y0, mut y1) = (yv(0), yv(1));
        let (mut dm1, mut dm2) = (0.0, 0.0);
        let (mut l1m1, mut l2m1, mut l2m2) = (0.0, 0.0, 0.0);
        let mut zm1 = [0.0; D];
        let mut zm2 = [0.0; D];
        for i in 0..m {
            let (h2, r2) = if i + 2 < n - 1 {
                let hh = h(i + 2);
                (hh, 1.0 / hh)
            } else {
                (0.0, 0.0)
            };
            let y2 = yv(i + 2);
            let (w0, w1, w2) = (iw(i), iw(i + 1), iw(i + 2));
            // Row i of Qᵀ: (r0, −(r0 + r1), r1) at columns i, i+1, i+2.
            let q1 = -(r0 + r1);
            let a0 = pp6 * (r0 * r0 * w0 + q1 * q1 * w1 + r1 * r1 * w2) + p * (2.0 * (h0 + h1));
            let a1 = if i + 1 < m { pp6 * (q1 * r1 * w1 + r1 * (-(r1 + r2)) * w2) + p * h1 } else { 0.0 };
            let a2 = if i + 2 < m { pp6 * (r1 * r2 * w2) } else { 0.0 };
            let di = a0 - l1m1 * l1m1 * dm1 - l2m2 * l2m2 * dm2;
            if !(di > 0.0 && di.is_finite()) {
                return Err(SplineError::NumericalBreakdown { row: i, pivot: di });
            }
            let inv_di = 1.0 / di;
            let l1i = (a1 - l2m1 * l1m1 * dm1) * inv_di;
            let l2i = a2 * inv_di;
            l1[i] = l1i;
            l2[i] = l2i;
            let ur = &mut u[(i + 1) * D..(i + 2) * D];
            let mut z = [0.0; D];
            for d in 0..D {
                let b = (y2[d] - y1[d]) * r1 - (y1[d] - y0[d]) * r0;
                z[d] = b - l1m1 * zm1[d] - l2m2 * zm2[d];
                ur[d] = z[d] * inv_di;
            }
            zm2 = zm1;
            zm1 = z;
            dm2 = dm1;
            dm1 = di;
            l2m2 = l2m1;
            l1m1 = l1i;
            l2m1 = l2i;
            h0 = h1;
            h1 = h2;
            r0 = r1;
            r1 = r2;
            y0 = y1;
            y1 = y2;
        }
        let coefs = match target {
            Target::Coefs(c) => &mut **c,
            Target::Values(out) => return Ok(values_pass::<D, W>(x, y, dim, off, p, &iw, l1, l2, u, out)),
        };
        // Back substitution Lᵀ u = D⁻¹ z (u is padded: rows 0 and n − 1 stay zero).
        for i in (0..m).rev() {
            let (a, b) = (l1[i], l2[i]);
            for d in 0..D {
                let u1 = u[(i + 2) * D + d];
                let u2 = if i + 3 < n { u[(i + 3) * D + d] } else { 0.0 };
                u[(i + 1) * D + d] -= a * u1 + b * u2;
            }
        }
        // Pp pass (csaps `_make_spline`): d1 = Δu / h, d2 = Δd1 (= Q u), ŷ = y − 6(1 − p) W⁻¹ d2;
        // piece i: [p d1_i, 3 p u_i, (ŷ_{i+1} − ŷ_i) / h_i − h_i (2 p u_i + p u_{i+1}), ŷ_i].
        // One division per site; finiteness is tracked with a branch-free AND (no add chain).
        let mut d1m = [0.0; D];
        let mut yim = [0.0; D];
        let mut ok = true;
        let (mut hm, mut rhm) = (0.0, 0.0);
        for i in 0..n {
            let last = i + 1 == n;
            let (hi, rh) = if last {
                (0.0, 0.0)
            } else {
                let hh = h(i);
                (hh, 1.0 / hh)
            };
            let wi = iw(i);
            for d in 0..D {
                let ui = u[i * D + d];
                let d1 = if last { 0.0 } else { (u[(i + 1) * D + d] - ui) * rh };
                let yi = y[i * dim + off + d] - pp6 * wi * (d1 - d1m[d]);
                let pui = p * ui;
                if !last {
                    let k = (i * dim + off + d) * 4;
                    coefs[k] = p * d1;
                    coefs[k + 1] = 3.0 * pui;
                    coefs[k + 3] = yi;
                    ok &= yi.is_finite() & d1.is_finite();
                }
                if i >= 1 {
                    let k = ((i - 1) * dim + off + d) * 4;
                    let pum = p * u[(i - 1) * D + d];
                    let c1 = (yi - yim[d]) * rhm - hm * (2.0 * pum + pui);
                    coefs[k + 2] = c1;
                    ok &= c1.is_finite();
                }
                d1m[d] = d1;
                yim[d] = yi;
            }
            hm = hi;
            rhm = rh;
        }
        Ok(ok)
    }
}

/// Where the kernel writes: the pp coefficients, or only the fitted values at the sites.
enum Target<'a> {
    Coefs(&'a mut Vec<f64>),
    Values(&'a mut [f64]),
}

/// Checks the input and chooses `p` (given, automatic or normalised; for two sites the given `p`
/// or 1, as csaps reports).
fn prepare(sites: &[f64], values: &[f64], dim: usize, opts: &CsapsOptions) -> Result<f64, SplineError> {
    check_sites(sites, 2, "cubic smoothing spline")?;
    let n = sites.len();
    check_values(values, n, dim)?;
    let w = opts.weights.as_deref();
    if let Some(w) = w {
        check_weights(w, n)?;
    }
    if let Some(s) = opts.smooth {
        check_smooth(s)?;
    }
    if n == 2 {
        return Ok(opts.smooth.unwrap_or(1.0));
    }
    Ok(match (opts.scale, opts.smooth, w) {
        (SmoothScale::Normalized, s, _) => normalized_p(sites, w, s.unwrap_or(0.5)),
        (SmoothScale::Raw, Some(s), _) => s,
        (SmoothScale::Raw, None, None) => auto_p(sites, |_| 1.0),
        (SmoothScale::Raw, None, Some(w)) => auto_p(sites, |i| 1.0 / w[i]),
    })
}

/// Back substitution fused with the fitted values `ŷ_j = y_j − 6(1 − p) W⁻¹ (d1_j − d1_{j−1})`,
/// running from the last site to the first: `ŷ_j` is written as soon as `u_{j−1}` is final.
/// `u` holds `D⁻¹ z` from the forward pass (padded rows 0 and n − 1 are zero).
#[allow(clippy::too_many_arguments)]
fn values_pass<const D: usize, W: Fn(usize) -> f64>(
    x: &[f64],
    y: &[f64],
    dim: usize,
    off: usize,
    p: f64,
    iw: &W,
    l1: &[f64],
    l2: &[f64],
    u: &mut [f64],
    out: &mut [f64],
) -> bool {
    let n = x.len();
    let m = n - 2;
    let pp6 = 6.0 * (1.0 - p);
    let mut d1c = [0.0; D]; // d1_j of the site emitted last (d1_{n−1} = 0)
    let mut ok = true;
    let mut emit = |j: usize, u: &[f64], ok: &mut bool| {
        let wj = iw(j);
        let rh = if j >= 1 { 1.0 / (x[j] - x[j - 1]) } else { 0.0 };
        for d in 0..D {
            let d1m = if j >= 1 { (u[j * D + d] - u[(j - 1) * D + d]) * rh } else { 0.0 };
            let yi = y[j * dim + off + d] - pp6 * wj * (d1c[d] - d1m);
            out[j * dim + off + d] = yi;
            *ok &= yi.is_finite();
            d1c[d] = d1m;
        }
    };
    for r in (0..m).rev() {
        let (a, b) = (l1[r], l2[r]);
        for d in 0..D {
            let u1 = u[(r + 2) * D + d];
            let u2 = if r + 3 < n { u[(r + 3) * D + d] } else { 0.0 };
            u[(r + 1) * D + d] -= a * u1 + b * u2;
        }
        emit(r + 2, u, &mut ok);
    }
    emit(1, u, &mut ok);
    emit(0, u, &mut ok);
    ok
}

/// Makes `v` at least `len` long without zero-filling memory that will be overwritten: a fresh
/// allocation comes from the allocator's zeroed pages (no memset).
fn ensure_len(v: &mut Vec<f64>, len: usize) {
    if v.capacity() < len {
        *v = vec![0.0; len];
    } else if v.len() < len {
        v.resize(len, 0.0);
    }
}

/// csaps's automatic `p`: `1 / (1 + tr(R) / (6 tr(Qᵀ W⁻¹ Q)))`; `iw(i)` = 1 / w_i.
fn auto_p(x: &[f64], iw: impl Fn(usize) -> f64) -> f64 {
    let n = x.len();
    let mut tr_r = 0.0;
    let mut tr_q = 0.0;
    for i in 0..n - 2 {
        let (ha, hb) = (x[i + 1] - x[i], x[i + 2] - x[i + 1]);
        let (ra, rb) = (1.0 / ha, 1.0 / hb);
        tr_r += 2.0 * (ha + hb);
        tr_q += ra * ra * iw(i) + (ra + rb) * (ra + rb) * iw(i + 1) + rb * rb * iw(i + 2);
    }
    1.0 / (1.0 + tr_r / (6.0 * tr_q))
}

/// csaps's normalised smoothing (`normalizedsmooth=True`): maps `s` to `p`.
fn normalized_p(x: &[f64], w: Option<&[f64]>, s: f64) -> f64 {
    let n = x.len();
    let span = x[n - 1] - x[0];
    let sum_h2: f64 = x.windows(2).map(|v| (v[1] - v[0]) * (v[1] - v[0])).sum();
    let eff_x = 1.0 + span * span / sum_h2;
    let eff_w = match w {
        Some(w) => {
            let sw: f64 = w.iter().sum();
            let sw2: f64 = w.iter().map(|v| v * v).sum();
            sw * sw / sw2
        }
        None => n as f64,
    };
    let k = 80.0 * span.powi(3) * (n as f64).powi(-2) * eff_x.powf(-0.5) * eff_w.powf(-0.5);
    s / (s + (1.0 - s) * k)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Derivative;

    fn opts(p: Option<f64>) -> CsapsOptions {
        CsapsOptions { smooth: p, ..Default::default() }
    }

    #[test]
    fn p0_is_the_weighted_least_squares_line() {
        let x = [0.0, 0.5, 2.0, 3.5, 4.0, 6.0];
        let y = [1.0, 0.2, 2.5, 2.9, 4.4, 5.0];
        let w = vec![1.0, 2.0, 0.5, 3.0, 1.0, 0.25];
        let fit = csaps(
            &x,
            &y,
            1,
            &CsapsOptions { smooth: Some(0.0), weights: Some(w.clone()), ..Default::default() },
        )
        .unwrap();
        // Normal equations of min Σ w (y − a − b x)².
        let (mut sw, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..x.len() {
            sw += w[i];
            sx += w[i] * x[i];
            sy += w[i] * y[i];
            sxx += w[i] * x[i] * x[i];
            sxy += w[i] * x[i] * y[i];
        }
        let b = (sw * sxy - sx * sy) / (sw * sxx - sx * sx);
        let a = (sy - b * sx) / sw;
        for t in [-1.0, 0.0, 1.3, 4.0, 7.0] {
            let v = fit.pp.eval(&[t], Derivative::Value).unwrap()[0];
            assert!((v - (a + b * t)).abs() < 1e-12, "{t}: {v} vs {}", a + b * t);
        }
    }

    #[test]
    fn p1_is_the_natural_interpolant() {
        let x = [0.0, 1.0, 1.5, 3.0, 4.2, 5.0];
        let y = [0.0, 2.0, 1.0, -1.0, 0.5, 3.0];
        let fit = csaps(&x, &y, 1, &opts(Some(1.0))).unwrap();
        let pp = &fit.pp;
        let v = pp.eval(&x, Derivative::Value).unwrap();
        for (a, b) in v.iter().zip(&y) {
            assert!((a - b).abs() < 1e-12);
        }
        let d2 = pp.eval(&[x[0], x[5]], Derivative::Second).unwrap();
        assert!(d2[0].abs() < 1e-12 && d2[1].abs() < 1e-12, "natural ends: {d2:?}");
        // C² at the interior breaks: piece i−1 at its right end equals piece i at its left end.
        for i in 1..5 {
            let h = x[i] - x[i - 1];
            let [a, b, c, _] = pp.piece(i - 1, 0).unwrap();
            let [_, b1, c1, _] = pp.piece(i, 0).unwrap();
            assert!((3.0 * a * h * h + 2.0 * b * h + c - c1).abs() < 1e-12);
            assert!((6.0 * a * h + 2.0 * b - 2.0 * b1).abs() < 1e-12);
        }
    }

    #[test]
    fn a_line_is_reproduced_for_every_p() {
        // A straight line has no residual and no curvature: every p returns it.
        let x = [0.0, 0.3, 1.1, 2.0, 2.2, 4.0, 5.5];
        let y: Vec<f64> = x.iter().flat_map(|t| [2.0 * t - 1.0, -0.5 * t + 3.0]).collect();
        for p in [None, Some(0.0), Some(0.4), Some(1.0)] {
            let fit = csaps(&x, &y, 2, &opts(p)).unwrap();
            let v = fit.pp.eval(&[-1.0, 0.7, 6.0], Derivative::Value).unwrap();
            let want = [-3.0, 3.5, 0.4, 2.65, 11.0, 0.0];
            for (a, b) in v.iter().zip(want) {
                assert!((a - b).abs() < 1e-12, "{p:?}: {v:?}");
            }
        }
    }

    #[test]
    fn auto_p_on_uniform_sites_is_the_closed_form() {
        // Unit weights, uniform spacing h: tr R = 4 h (n − 2), tr QᵀQ = 6 (n − 2) / h², so
        // p = 1 / (1 + h³ / 9).
        let h = 0.7;
        let x: Vec<f64> = (0..20).map(|i| i as f64 * h).collect();
        let y: Vec<f64> = x.iter().map(|t| t.sin()).collect();
        let fit = csaps(&x, &y, 1, &opts(None)).unwrap();
        assert!((fit.smooth - 1.0 / (1.0 + h * h * h / 9.0)).abs() < 1e-14);
    }

    #[test]
    fn workspace_and_value_path_agree_with_pp() {
        let x: Vec<f64> = (0..50).map(|i| i as f64 + 0.3 * ((i * 7) % 5) as f64 / 5.0).collect();
        let y: Vec<f64> = (0..250).map(|k| ((k * 37) % 17) as f64 * 0.1).collect();
        let o = opts(Some(0.6));
        let fit = csaps(&x, &y, 5, &o).unwrap();
        let mut ws = CsapsWorkspace::new();
        let mut coefs = Vec::new();
        let p = ws.fit_coefs(&x, &y, 5, &o, &mut coefs).unwrap();
        assert_eq!(p, 0.6);
        assert_eq!(coefs, fit.pp.coefs());
        // Reuse of the workspace (now holding 50-site buffers) on a smaller problem.
        let p = ws.fit_coefs(&x[..10], &y[..50], 5, &o, &mut coefs).unwrap();
        let small = csaps(&x[..10], &y[..50], 5, &o).unwrap();
        assert_eq!((p, coefs.as_slice()), (0.6, small.pp.coefs()));
        // The value-only path (fused back substitution) agrees with evaluating the pp at the sites.
        let mut out = vec![0.0; y.len()];
        ws.fit_values_into(&x, &y, 5, &o, &mut out).unwrap();
        let v = fit.pp.eval(&x, Derivative::Value).unwrap();
        for (a, b) in out.iter().zip(&v) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }

    #[test]
    fn rejects_bad_input() {
        let x = [0.0, 1.0, 2.0];
        let y = [0.0, 1.0, 0.0];
        let e = |o: &CsapsOptions| csaps(&x, &y, 1, o).unwrap_err();
        assert_eq!(e(&opts(Some(1.5))), SplineError::SmoothOutOfRange(1.5));
        assert!(matches!(e(&opts(Some(f64::NAN))), SplineError::SmoothOutOfRange(_)));
        let ow = |w: Vec<f64>| CsapsOptions { weights: Some(w), ..Default::default() };
        assert_eq!(e(&ow(vec![1.0, 1.0])), SplineError::WeightsLength { got: 2, expected: 3 });
        assert_eq!(e(&ow(vec![1.0, -1.0, 1.0])), SplineError::BadWeight { index: 1, value: -1.0 });
        assert!(matches!(e(&ow(vec![1.0, 1.0, f64::INFINITY])), SplineError::BadWeight { index: 2, .. }));
        assert!(matches!(
            csaps(&[0.0], &[1.0], 1, &opts(None)),
            Err(SplineError::TooFewPoints { need: 2, got: 1, .. })
        ));
        assert!(matches!(
            csaps(&[0.0, 2.0, 1.0], &y, 1, &opts(None)),
            Err(SplineError::NotIncreasing { index: 2, .. })
        ));
        assert!(matches!(
            csaps(&x, &[0.0, f64::NAN, 1.0], 1, &opts(None)),
            Err(SplineError::NonFiniteValue { index: 1, component: 0, .. })
        ));
        assert!(matches!(csaps(&x, &y, 0, &opts(None)), Err(SplineError::ValuesLength { dim: 0, .. })));
    }
}
