//! Least-squares fitting of polynomial B-spline curves to ordered points and of tensor-product
//! B-spline surfaces to scattered points with given parameters, with an optional fairness term.
//!
//! Methods: Piegl & Tiller, *The NURBS Book*, 2nd ed. (1997), §9.4.1 (curve approximation with the
//! end points interpolated; chord-length parameters, Eq. 9.5, or centripetal ones, Lee 1989, Eq. 9.6;
//! knots placed by Eq. 9.68–9.69 so that every knot span holds data) and §9.4.2–9.4.3 (surface
//! approximation, here to scattered data as in Greiner & Hormann 1997, "Interpolating and
//! approximating scattered 3D-data with hierarchical tensor product B-splines"). The objective is
//!
//! `Σ_k w_k |S(u_k, v_k) − Q_k|² / Σ_k w_k + λ · Σ_{x,y,z} cᵀ E c`,
//!
//! with `E` the thin-plate energy `∫∫ S_uu² + 2 S_uv² + S_vv²` over the parameter domain
//! ([`super::fair::thin_plate_energy`]; for curves `∫ |C''|²` over `[0, 1]`). Dividing the data term
//! by the total weight makes `λ` independent of the number of points. Units: the data term is a
//! mean squared distance (mm²), the energy mm² per (parameter unit)², so `λ` is in (parameter
//! unit)²; with parameters in mm (say chord length) λ = 1 mm² weighs the mean squared residual
//! against the bending energy one to one. The normal equations are solved
//! by a dense Cholesky factorisation (nalgebra); control points may be held fixed (shared patch
//! boundaries), which removes them from the unknowns.
//!
//! Residuals in the report are measured at the points' own parameters (`|S(u_k, v_k) − Q_k|`), an
//! upper bound on the distance from each point to the fitted shape.

use super::basis::{self, MAX_DEGREE};
use super::fair::{gram_matrices, kron_energy};
use super::{NurbsCurve, NurbsSurface};
use crate::SplineError;
use jawcad_core::Point3;
use nalgebra::DMatrix;

/// Parameters given to the points of a curve fit (normalised to `[0, 1]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum CurveParametrisation {
    /// Cumulative chord length (Piegl & Tiller Eq. 9.5).
    #[default]
    #[serde(rename = "chord")]
    ChordLength,
    /// Cumulative square root of the chord lengths (Lee 1989; Piegl & Tiller Eq. 9.6): better for
    /// sharp turns.
    #[serde(rename = "centripetal")]
    Centripetal,
}

/// Options of [`fit_curve`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CurveFitOptions {
    /// Degree `p` (1 ..= [`MAX_DEGREE`]).
    pub degree: usize,
    /// Number of control points `n + 1` (at least `p + 1` and at least 2). With fewer points than
    /// control points the fit needs `fairness > 0`.
    pub control_points: usize,
    /// How the points get their parameters.
    pub parametrisation: CurveParametrisation,
    /// Fairness weight `λ ≥ 0` on `∫₀¹ |C''(t)|² dt` (0: plain least squares).
    pub fairness: f64,
}

impl CurveFitOptions {
    /// Plain least squares with chord-length parameters.
    pub fn new(degree: usize, control_points: usize) -> Self {
        Self { degree, control_points, parametrisation: CurveParametrisation::ChordLength, fairness: 0.0 }
    }
}

/// Options of [`fit_surface`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SurfaceFitOptions {
    /// Degrees `(p, q)` in u and v (1 ..= [`MAX_DEGREE`]).
    pub degree: (usize, usize),
    /// Number of (uniform) knot spans in u and v (at least 1 each); the net has
    /// `(spans.0 + p) × (spans.1 + q)` control points on clamped uniform knots.
    pub spans: (usize, usize),
    /// Parameter rectangle `((u0, u1), (v0, v1))`; `None`: the bounding box of the parameters.
    /// Parameters outside it are clamped to it.
    pub domain: Option<((f64, f64), (f64, f64))>,
    /// Fairness weight `λ ≥ 0` on the thin-plate energy (0: plain least squares).
    pub fairness: f64,
    /// One positive, finite weight per point; `None`: all ones.
    pub weights: Option<Vec<f64>>,
    /// Control points held at given positions: `(i * count_v + j, position)` (for example the
    /// boundary row shared with a neighbouring patch). Each index at most once.
    pub fixed: Vec<(usize, Point3)>,
}

impl SurfaceFitOptions {
    /// Plain least squares of the given degrees and span counts over the parameters' bounding box.
    pub fn new(degree: (usize, usize), spans: (usize, usize)) -> Self {
        Self { degree, spans, domain: None, fairness: 0.0, weights: None, fixed: Vec::new() }
    }
}

/// Quality of a fit, at the points' own parameters.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FitReport {
    /// Root mean square of the residual distances (mm), unweighted.
    pub rms_mm: f64,
    /// Largest residual distance (mm).
    pub max_mm: f64,
    /// Index of the point with the largest residual.
    pub max_index: usize,
    /// Number of data points.
    pub points: usize,
    /// Number of control points of the result.
    pub control_points: usize,
    /// Number of control points solved for (not fixed, not interpolated end points).
    pub unknowns: usize,
    /// The fairness weight used.
    pub fairness: f64,
    /// Fairness energy of the result (thin-plate energy of a surface, `∫|C''|²` of a curve), summed
    /// over x, y, z.
    pub energy: f64,
}

/// Dense normal equations with some control points fixed.
struct NormalEquations {
    /// Unknown index of each control point, `None` when fixed.
    free_of: Vec<Option<usize>>,
    fixed_val: Vec<Point3>,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    /// Scratch of [`Self::add_row`]: the free unknowns of one row and their basis values.
    loc_f: Vec<usize>,
    loc_v: Vec<f64>,
}

impl NormalEquations {
    fn new(nc: usize, fixed: &[(usize, Point3)]) -> Result<Self, SplineError> {
        let mut is_fixed = vec![false; nc];
        let mut fixed_val = vec![Point3::origin(); nc];
        for &(idx, p) in fixed {
            if idx >= nc {
                return Err(SplineError::FitFailed(format!(
                    "fixed control point index {idx} is outside the net of {nc} control points"
                )));
            }
            if is_fixed[idx] {
                return Err(SplineError::FitFailed(format!("control point {idx} is fixed twice")));
            }
            if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
                return Err(SplineError::FitFailed(format!(
                    "fixed control point {idx} is not finite ({p:?})"
                )));
            }
            is_fixed[idx] = true;
            fixed_val[idx] = p;
        }
        let mut free_of = vec![None; nc];
        let mut nf = 0;
        for (i, f) in is_fixed.iter().enumerate() {
            if !f {
                free_of[i] = Some(nf);
                nf += 1;
            }
        }
        Ok(Self {
            free_of,
            fixed_val,
            a: DMatrix::zeros(nf, nf),
            b: DMatrix::zeros(nf, 3),
            loc_f: Vec::new(),
            loc_v: Vec::new(),
        })
    }

    fn unknowns(&self) -> usize {
        self.a.nrows()
    }

    /// Adds `w (Σ_r vals[r] c_{idx[r]} − q)²`; `idx` ascending. Only the lower triangle of `a` is
    /// accumulated here (mirrored in [`Self::solve`]).
    #[inline]
    fn add_row(&mut self, w: f64, idx: &[usize], vals: &[f64], q: &Point3) {
        // Right-hand side after moving the fixed part over: q − Σ_fixed b_s X_s.
        let mut rhs = q.coords;
        self.loc_f.clear();
        self.loc_v.clear();
        for (&s, &bs) in idx.iter().zip(vals) {
            match self.free_of[s] {
                Some(fs) => {
                    self.loc_f.push(fs);
                    self.loc_v.push(bs);
                }
                None => rhs -= self.fixed_val[s].coords * bs,
            }
        }
        let nf = self.a.nrows();
        let a = self.a.as_mut_slice();
        let b = self.b.as_mut_slice();
        for (r, (&fr, &br)) in self.loc_f.iter().zip(&self.loc_v).enumerate() {
            let wr = w * br;
            for d in 0..3 {
                b[d * nf + fr] += wr * rhs[d];
            }
            // Column fr, rows fs >= fr (column-major storage).
            let col = &mut a[fr * nf..(fr + 1) * nf];
            for (&fs, &bs) in self.loc_f[r..].iter().zip(&self.loc_v[r..]) {
                col[fs] += wr * bs;
            }
        }
    }

    /// Adds `λ Σ_d cᵀ E c` (E dense `nc × nc`, row-major).
    fn add_energy(&mut self, e: &[f64], lambda: f64) {
        let nc = self.free_of.len();
        for r in 0..nc {
            let Some(fr) = self.free_of[r] else { continue };
            let row = &e[r * nc..(r + 1) * nc];
            for (s, &ers) in row.iter().enumerate() {
                if ers == 0.0 {
                    continue;
                }
                match self.free_of[s] {
                    Some(fs) => self.a[(fr, fs)] += lambda * ers,
                    None => {
                        for d in 0..3 {
                            self.b[(fr, d)] -= lambda * ers * self.fixed_val[s][d];
                        }
                    }
                }
            }
        }
    }

    /// Solves; `name(i)` names control point `i` in error messages.
    fn solve(mut self, name: impl Fn(usize) -> String) -> Result<Vec<Point3>, SplineError> {
        let nf = self.unknowns();
        // add_row filled the lower triangle (and add_energy both): mirror it.
        for j in 0..nf {
            for i in (j + 1)..nf {
                self.a[(j, i)] = self.a[(i, j)];
            }
        }
        let nc = self.free_of.len();
        let mut out = self.fixed_val.clone();
        if nf == 0 {
            return Ok(out);
        }
        let ctrl_of: Vec<usize> = (0..nc).filter(|&i| self.free_of[i].is_some()).collect();
        let diag: Vec<f64> = (0..nf).map(|i| self.a[(i, i)]).collect();
        if let Some(i) = diag.iter().position(|&d| d.is_nan() || d <= 0.0) {
            return Err(SplineError::FitFailed(format!(
                "control point {} has no data in its support and no fairness term: the system is \
                 under-determined (add points, use fewer spans or set a fairness weight)",
                name(ctrl_of[i])
            )));
        }
        let Some(chol) = self.a.cholesky() else {
            return Err(SplineError::FitFailed(
                "the normal equations are not positive definite (the points do not determine the \
                 control net; add points, use fewer spans or set a fairness weight)"
                    .into(),
            ));
        };
        let l = chol.l_dirty();
        for (i, &d) in diag.iter().enumerate() {
            let ratio = l[(i, i)] * l[(i, i)] / d;
            if ratio.is_nan() || ratio < jawcad_core::tol::CHOLESKY_PIVOT_REL {
                return Err(SplineError::FitFailed(format!(
                    "the normal equations are numerically singular at control point {} (pivot ratio \
                     {ratio:e}): the points do not determine the net there (add points, use fewer \
                     spans or set a fairness weight)",
                    name(ctrl_of[i])
                )));
            }
        }
        let x = chol.solve(&self.b);
        for (k, &ci) in ctrl_of.iter().enumerate() {
            let p = Point3::new(x[(k, 0)], x[(k, 1)], x[(k, 2)]);
            if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
                return Err(SplineError::FitFailed(format!(
                    "control point {} came out not finite",
                    name(ci)
                )));
            }
            out[ci] = p;
        }
        Ok(out)
    }
}

fn check_point(index: usize, p: &Point3) -> Result<(), SplineError> {
    for component in 0..3 {
        if !p[component].is_finite() {
            return Err(SplineError::NonFiniteValue { index, component, value: p[component] });
        }
    }
    Ok(())
}

fn check_degree(what: &str, d: usize) -> Result<(), SplineError> {
    if d == 0 || d > MAX_DEGREE {
        return Err(SplineError::FitFailed(format!("{what}: degree {d} is outside 1..={MAX_DEGREE}")));
    }
    Ok(())
}

fn check_fairness(l: f64) -> Result<(), SplineError> {
    if !(l.is_finite() && l >= 0.0) {
        return Err(SplineError::FitFailed(format!("fairness weight {l} must be finite and at least 0")));
    }
    Ok(())
}

/// Clamped uniform knots of degree `p` with `spans` spans on `[a, b]`.
fn uniform_knots(p: usize, spans: usize, a: f64, b: f64) -> Vec<f64> {
    let mut k = vec![a; p + 1];
    for s in 1..spans {
        k.push(a + (b - a) * s as f64 / spans as f64);
    }
    k.extend(std::iter::repeat_n(b, p + 1));
    k
}

/// `Σ_d cᵀ E c` for the control points `c`.
fn energy_of(e: &[f64], c: &[Point3]) -> f64 {
    let nc = c.len();
    let mut total = 0.0;
    for r in 0..nc {
        for (s, &ers) in e[r * nc..(r + 1) * nc].iter().enumerate() {
            if ers != 0.0 {
                total += ers * c[r].coords.dot(&c[s].coords);
            }
        }
    }
    total
}

fn report(
    residuals: impl Iterator<Item = f64>,
    control_points: usize,
    unknowns: usize,
    fairness: f64,
    energy: f64,
) -> FitReport {
    let (mut s2, mut max, mut max_index, mut n) = (0.0, 0.0, 0, 0);
    for (i, r) in residuals.enumerate() {
        s2 += r * r;
        if r > max {
            max = r;
            max_index = i;
        }
        n += 1;
    }
    FitReport {
        rms_mm: if n > 0 { (s2 / n as f64).sqrt() } else { 0.0 },
        max_mm: max,
        max_index,
        points: n,
        control_points,
        unknowns,
        fairness,
        energy,
    }
}

/// The parameters `ū_k ∈ [0, 1]` of ordered points (chord length or centripetal).
pub fn curve_parameters(points: &[Point3], par: CurveParametrisation) -> Result<Vec<f64>, SplineError> {
    let mut u = Vec::with_capacity(points.len());
    let mut acc = 0.0;
    for (i, p) in points.iter().enumerate() {
        check_point(i, p)?;
        if i > 0 {
            let d = (p - points[i - 1]).norm();
            acc += match par {
                CurveParametrisation::ChordLength => d,
                CurveParametrisation::Centripetal => d.sqrt(),
            };
        }
        u.push(acc);
    }
    if acc.is_nan() || acc <= 0.0 {
        return Err(SplineError::FitFailed("all points of the curve coincide (zero chord length)".into()));
    }
    for x in u.iter_mut() {
        *x /= acc;
    }
    if let Some(l) = u.last_mut() {
        *l = 1.0;
    }
    Ok(u)
}

/// Least-squares B-spline curve through ordered `points` (Piegl & Tiller §9.4.1): degree and
/// control-point count from `opts`, parameters in `[0, 1]` by `opts.parametrisation`, knots by
/// Piegl & Tiller Eq. 9.68–9.69 (uniform when there are fewer points than control points), the first
/// and last point interpolated exactly, and `opts.fairness · ∫|C''|²` added to the objective.
///
/// Errors: fewer than 2 points, non-finite points, all points equal, bad options, or a system the
/// points do not determine ([`SplineError::FitFailed`]).
pub fn fit_curve(points: &[Point3], opts: &CurveFitOptions) -> Result<(NurbsCurve, FitReport), SplineError> {
    if points.len() < 2 {
        return Err(SplineError::TooFewPoints { what: "B-spline curve fit", need: 2, got: points.len() });
    }
    let p = opts.degree;
    check_degree("curve fit", p)?;
    check_fairness(opts.fairness)?;
    let ncp = opts.control_points;
    if ncp < p + 1 || ncp < 2 {
        return Err(SplineError::FitFailed(format!(
            "curve fit: {ncp} control points are too few for degree {p} (need {})",
            p + 1
        )));
    }
    let ubar = curve_parameters(points, opts.parametrisation)?;
    let m = points.len() - 1;
    let n = ncp - 1;
    // Knots: Eq. 9.68–9.69 when there are at least as many points as control points.
    let knots = if m >= n {
        let d = (m + 1) as f64 / (n - p + 1) as f64;
        let mut k = vec![0.0; p + 1];
        for j in 1..=(n - p) {
            let jd = j as f64 * d;
            let i = (jd as usize).clamp(1, m);
            let alpha = jd - i as f64;
            k.push((1.0 - alpha) * ubar[i - 1] + alpha * ubar[i]);
        }
        k.extend(std::iter::repeat_n(1.0, p + 1));
        k
    } else {
        uniform_knots(p, n - p + 1, 0.0, 1.0)
    };
    // Multiplicities above p (many coincident parameters) cannot make a valid curve.
    let probe = NurbsCurve::polynomial(p, knots.clone(), vec![Point3::origin(); ncp]).map_err(|e| {
        SplineError::FitFailed(format!("curve fit: the knots from the data are unusable ({e})"))
    })?;
    drop(probe);
    let mut ne = NormalEquations::new(ncp, &[(0, points[0]), (n, points[m])])?;
    let mut nb = [0.0f64; MAX_DEGREE + 1];
    let mut idx = [0usize; MAX_DEGREE + 1];
    let w = 1.0 / (m + 1) as f64;
    for (q, &t) in points.iter().zip(&ubar) {
        let span = basis::find_span(&knots, p, ncp, t);
        basis::basis_functions(&knots, p, span, t, &mut nb);
        for (r, ix) in idx[..=p].iter_mut().enumerate() {
            *ix = span - p + r;
        }
        ne.add_row(w, &idx[..=p], &nb[..=p], q);
    }
    let g = gram_matrices(&knots, p);
    if opts.fairness > 0.0 {
        ne.add_energy(&g.g[2], opts.fairness);
    }
    let unknowns = ne.unknowns();
    let control = ne.solve(|i| format!("{i}"))?;
    let energy = energy_of(&g.g[2], &control);
    let curve = NurbsCurve::polynomial(p, knots, control)?;
    let rep = report(
        points.iter().zip(&ubar).map(|(q, &t)| (curve.point(t) - q).norm()),
        ncp,
        unknowns,
        opts.fairness,
        energy,
    );
    Ok((curve, rep))
}

/// Least-squares tensor-product B-spline surface to scattered `points` with given `params`
/// (`[u, v]` per point): degrees, uniform span counts, domain, fairness `λ` (thin-plate energy),
/// point weights and fixed control points from `opts`.
///
/// Errors: `params.len() != points.len()`, non-finite points or parameters, bad weights or options,
/// an empty domain, or normal equations the data do not determine (no points in a control point's
/// support with `λ = 0`, or a singular system: [`SplineError::FitFailed`] naming the control point).
pub fn fit_surface(
    points: &[Point3],
    params: &[[f64; 2]],
    opts: &SurfaceFitOptions,
) -> Result<(NurbsSurface, FitReport), SplineError> {
    if params.len() != points.len() {
        return Err(SplineError::FitFailed(format!(
            "surface fit: {} parameters given for {} points",
            params.len(),
            points.len()
        )));
    }
    if points.is_empty() {
        return Err(SplineError::TooFewPoints { what: "B-spline surface fit", need: 1, got: 0 });
    }
    let (p, q) = opts.degree;
    check_degree("surface fit (u)", p)?;
    check_degree("surface fit (v)", q)?;
    check_fairness(opts.fairness)?;
    let (su, sv) = opts.spans;
    if su == 0 || sv == 0 {
        return Err(SplineError::FitFailed(format!(
            "surface fit: span counts ({su}, {sv}) must be at least 1"
        )));
    }
    for (i, (pt, uv)) in points.iter().zip(params).enumerate() {
        check_point(i, pt)?;
        for (c, &x) in uv.iter().enumerate() {
            if !x.is_finite() {
                return Err(SplineError::FitFailed(format!(
                    "surface fit: parameter {c} of point {i} is not finite ({x})"
                )));
            }
        }
    }
    let weights = match &opts.weights {
        Some(w) => {
            if w.len() != points.len() {
                return Err(SplineError::WeightsLength { got: w.len(), expected: points.len() });
            }
            if let Some(i) = w.iter().position(|x| !(x.is_finite() && *x > 0.0)) {
                return Err(SplineError::BadWeight { index: i, value: w[i] });
            }
            Some(w.as_slice())
        }
        None => None,
    };
    let ((u0, u1), (v0, v1)) = match opts.domain {
        Some(d) => d,
        None => {
            let mut d = ((f64::INFINITY, f64::NEG_INFINITY), (f64::INFINITY, f64::NEG_INFINITY));
            for uv in params {
                d.0 .0 = d.0 .0.min(uv[0]);
                d.0 .1 = d.0 .1.max(uv[0]);
                d.1 .0 = d.1 .0.min(uv[1]);
                d.1 .1 = d.1 .1.max(uv[1]);
            }
            d
        }
    };
    if !(u0.is_finite() && u1.is_finite() && v0.is_finite() && v1.is_finite() && u0 < u1 && v0 < v1) {
        return Err(SplineError::FitFailed(format!(
            "surface fit: empty or invalid parameter domain [{u0}, {u1}] x [{v0}, {v1}]"
        )));
    }
    let ku = uniform_knots(p, su, u0, u1);
    let kv = uniform_knots(q, sv, v0, v1);
    let (nu, nv) = (su + p, sv + q);
    let nc = nu * nv;
    let mut ne = NormalEquations::new(nc, &opts.fixed)?;
    let wsum: f64 = weights.map_or(points.len() as f64, |w| w.iter().sum());
    let mut bu = [0.0f64; MAX_DEGREE + 1];
    let mut bv = [0.0f64; MAX_DEGREE + 1];
    let local = (p + 1) * (q + 1);
    let mut idx = vec![0usize; local];
    let mut vals = vec![0.0f64; local];
    for (k, (pt, uv)) in points.iter().zip(params).enumerate() {
        let u = uv[0].clamp(u0, u1);
        let v = uv[1].clamp(v0, v1);
        let spu = basis::find_span(&ku, p, nu, u);
        let spv = basis::find_span(&kv, q, nv, v);
        basis::basis_functions(&ku, p, spu, u, &mut bu);
        basis::basis_functions(&kv, q, spv, v, &mut bv);
        for (a, &ba) in bu[..=p].iter().enumerate() {
            for (b, &bb) in bv[..=q].iter().enumerate() {
                let r = a * (q + 1) + b;
                idx[r] = (spu - p + a) * nv + spv - q + b;
                vals[r] = ba * bb;
            }
        }
        let w = weights.map_or(1.0, |w| w[k]) / wsum;
        ne.add_row(w, &idx, &vals, pt);
    }
    let e = kron_energy(&gram_matrices(&ku, p), &gram_matrices(&kv, q));
    if opts.fairness > 0.0 {
        ne.add_energy(&e, opts.fairness);
    }
    let unknowns = ne.unknowns();
    let control = ne.solve(|i| format!("({}, {}) (index {i})", i / nv, i % nv))?;
    let energy = energy_of(&e, &control);
    let surf = NurbsSurface::polynomial((p, q), ku, kv, (nu, nv), control)?;
    let rep = report(
        points.iter().zip(params).map(|(pt, uv)| (surf.point(uv[0], uv[1]) - pt).norm()),
        nc,
        unknowns,
        opts.fairness,
        energy,
    );
    Ok((surf, rep))
}
