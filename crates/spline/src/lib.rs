//! # jawcad-spline
//!
//! Splines for jawcad: the curve steps of the plate designer and, later, NURBS. Today it provides
//!
//! - [`cubic_spline`]: cubic-spline interpolation with MATLAB `spline` semantics (not-a-knot ends;
//!   two points give the line, three the parabola), vector-valued;
//! - [`csaps()`]: the cubic smoothing spline with MATLAB `csaps` semantics (smoothing parameter
//!   `p ∈ [0, 1]`, weights, csaps's automatic `p`, csaps's normalised smoothing), vector-valued with one
//!   shared `p`, fitted in O(n) time and memory by the Reinsch algorithm;
//! - [`PiecewiseCubic`]: the pp form both produce (breaks + per-interval cubic coefficients per
//!   component), evaluated with value, first and second derivative;
//! - polyline helpers: [`interpolate_polyline`], [`smooth_polyline`] (against the paper's
//!   `ns = 1..n` or chord length, see [`Parametrisation`]) and [`resample_polyline`].
//!
//! Guarantees: inputs are checked (finite, strictly increasing sites; `n × dim` finite values;
//! `p ∈ [0, 1]`; positive finite weights) and reported as a [`SplineError`] naming the index, never a
//! panic. The interpolant matches SciPy's `CubicSpline(bc_type='not-a-knot')` (MATLAB's `spline`) to
//! about 1e-12 relative, and the smoothing spline the Python `csaps` 1.3.3 package to better than 1e-9
//! mm on mm-scale data (the tests compare with stored peer output). Units are those of the data
//! (mm for points); the site parameter is the caller's. Results are deterministic (single-threaded,
//! fixed operation order).
//!
//! ```
//! use jawcad_core::Point3;
//! use jawcad_spline::{smooth_polyline, SmoothOptions};
//! let picks: Vec<Point3> = (0..8)
//!     .map(|i| {
//!         let t = i as f64;
//!         Point3::new(10.0 * t, 0.3 * t * t + if i % 2 == 0 { 0.2 } else { -0.2 }, 1.0)
//!     })
//!     .collect();
//! // p = 1 interpolates; csaps's own p (smooth: None) smooths the zig-zag away.
//! let exact = smooth_polyline(&picks, &SmoothOptions { smooth: Some(1.0), ..Default::default() }).unwrap();
//! assert!((exact.points[3] - picks[3]).norm() < 1e-9);
//! let auto = smooth_polyline(&picks, &SmoothOptions::default()).unwrap();
//! assert!(auto.smooth > 0.0 && auto.smooth < 1.0);
//! assert_eq!(auto.points.len(), picks.len());
//! ```

pub mod csaps;
mod error;
mod input;
pub mod interp;
pub mod nurbs;
pub mod polyline;
pub mod pp;

pub use crate::csaps::{csaps, CsapsOptions, CsapsWorkspace, SmoothScale, SmoothingSpline};
pub use error::SplineError;
pub use interp::cubic_spline;
pub use nurbs::{NurbsCurve, NurbsSurface};
pub use polyline::{
    interpolate_polyline, interpolate_polyline_with, resample_polyline, smooth_polyline, InterpolateOptions,
    Parametrisation, Resample, SmoothOptions, SmoothedPolyline,
};
pub use pp::{Derivative, PiecewiseCubic};
// cad helper
pub mod cad;
pub use cad::{
    sew_patches, write_iges, write_step, Body, IgesOptions, OrientationPolicy, SewOptions, SewReport, Shell,
    StepOptions, StepSchema,
};
// nurbs helper
pub use nurbs::{
    fit_curve, fit_surface, thin_plate_energy, CurveFitOptions, CurveParametrisation, FitReport,
    SurfaceDirection, SurfaceFitOptions,
};
