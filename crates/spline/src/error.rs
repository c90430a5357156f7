//! Errors of the spline crate: what is wrong with the data handed to a fit or an evaluation.
//!
//! Every check names the offending index (0-based) and value, so that the caller can point at the pick
//! or row that caused it. No function of this crate panics on user input.

/// What is wrong with spline input data.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SplineError {
    /// Fewer data points than the operation needs.
    #[error("{what} needs at least {need} points, got {got}")]
    TooFewPoints {
        /// The operation (for example "cubic smoothing spline").
        what: &'static str,
        /// The number of points it needs.
        need: usize,
        /// The number of points given.
        got: usize,
    },
    /// The data sites are not strictly increasing: `sites[index] <= sites[index - 1]`.
    #[error("sites must be strictly increasing: site {index} ({value}) is not greater than site {} ({previous})", index - 1)]
    NotIncreasing {
        /// Index of the first site that is not greater than its predecessor.
        index: usize,
        /// Its value.
        value: f64,
        /// The value of the site before it.
        previous: f64,
    },
    /// A site (parameter value) is NaN or infinite.
    #[error("site {index} is not finite ({value})")]
    NonFiniteSite {
        /// Index of the site.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A data value is NaN or infinite.
    #[error("value {component} of point {index} is not finite ({value})")]
    NonFiniteValue {
        /// Index of the data point (row).
        index: usize,
        /// Component (column, 0-based: x = 0, y = 1, z = 2 for points).
        component: usize,
        /// The value.
        value: f64,
    },
    /// The value array's length is not `sites × dim`, or `dim` is zero.
    #[error("values have {got} entries, expected {expected} ({n_sites} sites x dimension {dim})")]
    ValuesLength {
        /// Length of the value array.
        got: usize,
        /// The length it must have.
        expected: usize,
        /// Number of sites.
        n_sites: usize,
        /// Dimension of each value (must be at least 1).
        dim: usize,
    },
    /// The smoothing parameter is outside `[0, 1]` or not finite.
    #[error("smoothing parameter p = {0} is outside [0, 1]")]
    SmoothOutOfRange(f64),
    /// The weight vector's length differs from the number of sites.
    #[error("{got} weights given for {expected} sites")]
    WeightsLength {
        /// Number of weights.
        got: usize,
        /// Number of sites.
        expected: usize,
    },
    /// A weight is zero, negative or not finite (csaps divides by the weights).
    #[error("weight {index} is {value}; weights must be finite and greater than zero")]
    BadWeight {
        /// Index of the weight.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// Piecewise-polynomial parts that do not fit together (`from_parts`).
    #[error("inconsistent piecewise polynomial: {0}")]
    InvalidPiecewise(String),
    /// A resampling request that cannot be met (zero points, non-positive spacing).
    #[error("invalid resampling request: {0}")]
    InvalidResample(String),
    /// The banded solve met a non-positive or non-finite pivot: the data's scale is so extreme
    /// (sites spanning many orders of magnitude, values near the `f64` limits) that the system cannot
    /// be solved in `f64`.
    #[error(
        "the spline system is numerically singular at row {row} (pivot {pivot}); rescale the sites or values"
    )]
    NumericalBreakdown {
        /// Row of the banded system (0-based).
        row: usize,
        /// The pivot found there.
        pivot: f64,
    },
    /// A NURBS curve or surface whose parts do not fit together (knot count, order, weights).
    #[error("invalid NURBS: {0}")]
    InvalidNurbs(String),
    /// A boundary representation (faces, edges, loops) that is not a closed, consistent shell.
    #[error("invalid B-rep: {0}")]
    InvalidBrep(String),
    /// A fit that cannot be made (too few points for the unknowns, singular system).
    #[error("fit failed: {0}")]
    FitFailed(String),
    // cad helper
    /// A CAD export request that cannot be written (a malformed time stamp, an empty body name, a
    /// tolerance that is not positive).
    #[error("CAD export: {0}")]
    CadExport(String),
}
