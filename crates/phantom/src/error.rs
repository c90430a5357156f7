//! Errors of the phantom generators.

/// What is wrong with the options handed to a phantom generator.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PhantomError {
    /// An option is out of its documented range.
    #[error("option `{option}` = {value}: {reason}")]
    InvalidOption {
        /// The option's name as in the options struct (`MandibleOptions::resolution_mm`, ...).
        option: &'static str,
        /// The value given.
        value: f64,
        /// What the value must be.
        reason: &'static str,
    },
    /// The requested grid would have more voxels than the generator accepts.
    #[error("grid of {dims:?} samples exceeds the limit of {limit} (option `{option}` too fine)")]
    GridTooLarge {
        /// The option that sets the grid step.
        option: &'static str,
        /// Samples along x, y and z.
        dims: [usize; 3],
        /// The largest accepted sample count.
        limit: usize,
    },
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(option: &'static str, value: f64) -> Result<f64, PhantomError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(PhantomError::InvalidOption { option, value, reason: "must be finite and positive" })
    }
}

/// Checks that `value` is finite and within `[lo, hi]`.
pub(crate) fn within(
    option: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    reason: &'static str,
) -> Result<f64, PhantomError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(value)
    } else {
        Err(PhantomError::InvalidOption { option, value, reason })
    }
}
