//! NURBS curves and surfaces (Piegl & Tiller, *The NURBS Book*, 2nd ed., 1997).
//!
//! The types here are the one NURBS representation of jawcad: the plate designer's cubic splines
//! convert to [`NurbsCurve`], the mesh-to-NURBS reconstruction produces [`NurbsSurface`] patches, and
//! the STEP and IGES writers read them. Coordinates are those of the data (patient LPS mm for bone
//! surfaces); parameters are the caller's.
//!
//! Storage: control points as `Point3` (Cartesian, not homogeneous) with one weight each (all 1 for a
//! polynomial B-spline); knot vectors clamped or not, non-decreasing, of length `n + p + 1`. A surface's
//! control net is stored row-major with `u` as the slow index: point `(i, j)` (i along u, j along v) is
//! `control[i * count_v + j]`.
//!
//! Operations (one file each, method cited there):
//! - evaluation (`eval.rs`): [`NurbsCurve::point`], [`NurbsCurve::derivatives`],
//!   [`NurbsSurface::point`], [`NurbsSurface::derivatives`], [`NurbsSurface::normal`],
//!   [`NurbsSurface::boundary_curve`] (quad convention: sides 0–3 counter-clockwise in `(u, v)`),
//!   [`NurbsSurface::iso_curve_u`] / [`NurbsSurface::iso_curve_v`];
//! - knot operations ([`knots`]): insertion, refinement, Bézier decomposition, degree elevation,
//!   clamping;
//! - conversion of the plate designer's pp cubics (`convert.rs`): [`NurbsCurve::from_piecewise_cubic`];
//! - fairness ([`fair`]): the thin-plate energy matrix [`thin_plate_energy`];
//! - least-squares fitting ([`fit`]): [`fit_curve`], [`fit_surface`];
//! - point inversion ([`project`]): `project_point` / `closest_point` of curves and surfaces;
//! - reversal, u/v swap and rigid or affine motions (`transform.rs`).

pub mod basis;
mod convert;
mod eval;
pub mod fair;
pub mod fit;
pub mod knots;
pub mod project;
mod transform;

pub use fair::{curve_bending_energy, surface_thin_plate_energy, thin_plate_energy};
pub use fit::{
    curve_parameters, fit_curve, fit_surface, CurveFitOptions, CurveParametrisation, FitReport,
    SurfaceFitOptions,
};
pub use knots::SurfaceDirection;
pub use project::{CurveProjection, SurfaceProjection};

use crate::SplineError;
use jawcad_core::Point3;

/// Checks a knot vector for `count` control points of degree `degree`: length `count + degree + 1`,
/// finite, non-decreasing, no interior multiplicity above `degree`, a non-empty parameter range.
fn check_knots(what: &str, knots: &[f64], degree: usize, count: usize) -> Result<(), SplineError> {
    let bad = |msg: String| Err(SplineError::InvalidNurbs(format!("{what}: {msg}")));
    if degree == 0 {
        return bad("degree must be at least 1".into());
    }
    if degree > basis::MAX_DEGREE {
        return bad(format!("degree {degree} is above the supported maximum {}", basis::MAX_DEGREE));
    }
    if count < degree + 1 {
        return bad(format!("{count} control points are too few for degree {degree} (need {})", degree + 1));
    }
    if knots.len() != count + degree + 1 {
        return bad(format!(
            "{} knots given; {count} control points of degree {degree} need {}",
            knots.len(),
            count + degree + 1
        ));
    }
    for (i, k) in knots.iter().enumerate() {
        if !k.is_finite() {
            return bad(format!("knot {i} is not finite ({k})"));
        }
        if i > 0 && *k < knots[i - 1] {
            return bad(format!("knot {i} ({k}) is smaller than knot {} ({})", i - 1, knots[i - 1]));
        }
    }
    // Multiplicity of interior knots at most `degree` (a multiplicity of degree + 1 inside would
    // split the curve); the parameter range [knots[p], knots[n]] must be non-empty.
    let mut i = degree + 1;
    while i < count {
        let mut m = 1;
        while i + m < count && knots[i + m] == knots[i] {
            m += 1;
        }
        if m > degree {
            return bad(format!("interior knot {} has multiplicity {m} > degree {degree}", knots[i]));
        }
        i += m;
    }
    if knots[count] <= knots[degree] {
        return bad(format!("empty parameter range [{}, {}]", knots[degree], knots[count]));
    }
    Ok(())
}

fn check_points(what: &str, control: &[Point3], weights: &[f64]) -> Result<(), SplineError> {
    if weights.len() != control.len() {
        return Err(SplineError::InvalidNurbs(format!(
            "{what}: {} weights for {} control points",
            weights.len(),
            control.len()
        )));
    }
    for (i, p) in control.iter().enumerate() {
        if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            return Err(SplineError::InvalidNurbs(format!(
                "{what}: control point {i} is not finite ({p:?})"
            )));
        }
    }
    for (i, w) in weights.iter().enumerate() {
        if !(w.is_finite() && *w > 0.0) {
            return Err(SplineError::InvalidNurbs(format!(
                "{what}: weight {i} is {w}; weights must be finite and greater than zero"
            )));
        }
    }
    Ok(())
}

/// A NURBS curve in 3-D: degree, knots, control points and weights.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NurbsCurve {
    degree: usize,
    knots: Vec<f64>,
    control: Vec<Point3>,
    weights: Vec<f64>,
}

impl NurbsCurve {
    /// A rational curve. Errors: see [`SplineError::InvalidNurbs`] (knot count `n + p + 1`,
    /// non-decreasing finite knots, finite points, positive weights).
    pub fn new(
        degree: usize,
        knots: Vec<f64>,
        control: Vec<Point3>,
        weights: Vec<f64>,
    ) -> Result<Self, SplineError> {
        check_knots("NURBS curve", &knots, degree, control.len())?;
        check_points("NURBS curve", &control, &weights)?;
        Ok(Self { degree, knots, control, weights })
    }

    /// A polynomial B-spline curve (all weights 1).
    pub fn polynomial(degree: usize, knots: Vec<f64>, control: Vec<Point3>) -> Result<Self, SplineError> {
        let w = vec![1.0; control.len()];
        Self::new(degree, knots, control, w)
    }

    /// Degree `p`.
    pub fn degree(&self) -> usize {
        self.degree
    }
    /// Knot vector (`n + p + 1` values).
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }
    /// Control points (Cartesian).
    pub fn control_points(&self) -> &[Point3] {
        &self.control
    }
    /// Weights, one per control point.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }
    /// Whether any weight differs from 1.
    pub fn is_rational(&self) -> bool {
        self.weights.iter().any(|&w| w != 1.0)
    }
    /// Parameter range `[knots[p], knots[n]]`.
    pub fn domain(&self) -> (f64, f64) {
        (self.knots[self.degree], self.knots[self.control.len()])
    }
}

/// A tensor-product NURBS surface in 3-D. Control point `(i, j)` (i along u, j along v) is
/// `control_points()[i * count_v() + j]`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NurbsSurface {
    degree_u: usize,
    degree_v: usize,
    knots_u: Vec<f64>,
    knots_v: Vec<f64>,
    count_u: usize,
    count_v: usize,
    control: Vec<Point3>,
    weights: Vec<f64>,
}

impl NurbsSurface {
    /// A rational surface with `count_u × count_v` control points (row-major, u slow).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        degree_u: usize,
        degree_v: usize,
        knots_u: Vec<f64>,
        knots_v: Vec<f64>,
        count_u: usize,
        count_v: usize,
        control: Vec<Point3>,
        weights: Vec<f64>,
    ) -> Result<Self, SplineError> {
        if control.len() != count_u * count_v {
            return Err(SplineError::InvalidNurbs(format!(
                "NURBS surface: {} control points for a {count_u} x {count_v} net",
                control.len()
            )));
        }
        check_knots("NURBS surface (u)", &knots_u, degree_u, count_u)?;
        check_knots("NURBS surface (v)", &knots_v, degree_v, count_v)?;
        check_points("NURBS surface", &control, &weights)?;
        Ok(Self { degree_u, degree_v, knots_u, knots_v, count_u, count_v, control, weights })
    }

    /// A polynomial tensor-product B-spline surface (all weights 1).
    pub fn polynomial(
        degree: (usize, usize),
        knots_u: Vec<f64>,
        knots_v: Vec<f64>,
        count: (usize, usize),
        control: Vec<Point3>,
    ) -> Result<Self, SplineError> {
        let w = vec![1.0; control.len()];
        Self::new(degree.0, degree.1, knots_u, knots_v, count.0, count.1, control, w)
    }

    /// A Bézier patch of degree `(p, q)` on `[0, 1]²` from its `(p+1) × (q+1)` control net.
    pub fn bezier(degree: (usize, usize), control: Vec<Point3>) -> Result<Self, SplineError> {
        let clamped = |p: usize| {
            let mut k = vec![0.0; p + 1];
            k.extend(std::iter::repeat_n(1.0, p + 1));
            k
        };
        Self::polynomial(degree, clamped(degree.0), clamped(degree.1), (degree.0 + 1, degree.1 + 1), control)
    }

    /// Degrees `(p, q)` in u and v.
    pub fn degrees(&self) -> (usize, usize) {
        (self.degree_u, self.degree_v)
    }
    /// Knot vector in u.
    pub fn knots_u(&self) -> &[f64] {
        &self.knots_u
    }
    /// Knot vector in v.
    pub fn knots_v(&self) -> &[f64] {
        &self.knots_v
    }
    /// Number of control points along u.
    pub fn count_u(&self) -> usize {
        self.count_u
    }
    /// Number of control points along v.
    pub fn count_v(&self) -> usize {
        self.count_v
    }
    /// Control points, row-major with u slow.
    pub fn control_points(&self) -> &[Point3] {
        &self.control
    }
    /// Control point `(i, j)`.
    pub fn control_point(&self, i: usize, j: usize) -> Point3 {
        self.control[i * self.count_v + j]
    }
    /// Weights, in the order of the control points.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }
    /// Whether any weight differs from 1.
    pub fn is_rational(&self) -> bool {
        self.weights.iter().any(|&w| w != 1.0)
    }
    /// Parameter rectangle `((u0, u1), (v0, v1))`.
    pub fn domain(&self) -> ((f64, f64), (f64, f64)) {
        (
            (self.knots_u[self.degree_u], self.knots_u[self.count_u]),
            (self.knots_v[self.degree_v], self.knots_v[self.count_v]),
        )
    }
}
