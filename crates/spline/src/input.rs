//! Input checks shared by the fits: finite, strictly increasing sites; finite values of the right
//! length; positive finite weights. Each returns the first offending index.

use crate::SplineError;

/// Checks that `sites` are finite and strictly increasing and that there are at least `need` of them.
pub(crate) fn check_sites(sites: &[f64], need: usize, what: &'static str) -> Result<(), SplineError> {
    if sites.len() < need {
        return Err(SplineError::TooFewPoints { what, need, got: sites.len() });
    }
    for (index, &value) in sites.iter().enumerate() {
        if !value.is_finite() {
            return Err(SplineError::NonFiniteSite { index, value });
        }
        if index > 0 && value <= sites[index - 1] {
            return Err(SplineError::NotIncreasing { index, value, previous: sites[index - 1] });
        }
    }
    Ok(())
}

/// Checks that `values` holds `n_sites × dim` finite numbers (row-major: point `i`, component `d`
/// at `i * dim + d`) and that `dim >= 1`.
pub(crate) fn check_values(values: &[f64], n_sites: usize, dim: usize) -> Result<(), SplineError> {
    let expected = n_sites.saturating_mul(dim);
    if dim == 0 || values.len() != expected {
        return Err(SplineError::ValuesLength { got: values.len(), expected, n_sites, dim });
    }
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        return Err(SplineError::NonFiniteValue { index: k / dim, component: k % dim, value: values[k] });
    }
    Ok(())
}

/// Checks that `weights` has one finite, strictly positive entry per site.
pub(crate) fn check_weights(weights: &[f64], n_sites: usize) -> Result<(), SplineError> {
    if weights.len() != n_sites {
        return Err(SplineError::WeightsLength { got: weights.len(), expected: n_sites });
    }
    if let Some(index) = weights.iter().position(|w| !(w.is_finite() && *w > 0.0)) {
        return Err(SplineError::BadWeight { index, value: weights[index] });
    }
    Ok(())
}

/// Checks that a smoothing parameter lies in `[0, 1]`.
pub(crate) fn check_smooth(p: f64) -> Result<(), SplineError> {
    if (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        Err(SplineError::SmoothOutOfRange(p))
    }
}
