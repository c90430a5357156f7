//! The error type of the segmentation operations ([`crate::filter`], [`crate::threshold`],
//! [`crate::components`], [`crate::morphology`], [`crate::separate`]).

use crate::{Volume, VolumeError};

/// What went wrong in a segmentation step. Every variant names the option or the place at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SegError {
    /// A seed point lies outside the volume.
    #[error(
        "seed point ({:.2}, {:.2}, {:.2}) mm (LPS) is outside the volume: voxel index ({:.1}, {:.1}, {:.1}) \
         is not within dimensions {dims:?}",
        seed_lps[0], seed_lps[1], seed_lps[2], index[0], index[1], index[2]
    )]
    SeedOutside {
        /// The seed (patient LPS, mm).
        seed_lps: [f64; 3],
        /// Its continuous voxel index.
        index: [f64; 3],
        /// The volume's dimensions.
        dims: [usize; 3],
    },
    /// A seed point lies on background and no foreground voxel is within the snap distance.
    #[error(
        "seed point ({:.2}, {:.2}, {:.2}) mm (LPS) is on background and no foreground voxel lies within \
         {snap_mm} mm of it",
        seed_lps[0], seed_lps[1], seed_lps[2]
    )]
    SeedOnBackground {
        /// The seed (patient LPS, mm).
        seed_lps: [f64; 3],
        /// The search radius used (mm).
        snap_mm: f64,
    },
    /// A mask has no foreground voxel where one is needed.
    #[error("{what}: the mask has no foreground voxel")]
    EmptyMask {
        /// Which input.
        what: &'static str,
    },
    /// An option is out of its range.
    #[error("option {option} = {value}: {reason}")]
    BadOption {
        /// The option's name (`SeparateOptions::max_erosion_mm`, ...).
        option: &'static str,
        /// The value given.
        value: f64,
        /// What is expected.
        reason: &'static str,
    },
    /// A volume could not be built.
    #[error("volume: {0}")]
    Volume(#[from] VolumeError),
}

/// A volume with the geometry (dims, spacing, origin, direction) of `like` holding `data`.
/// `data.len()` must equal `like.len()` (every caller builds it so).
pub(crate) fn same_geometry<T: Copy, U: Copy>(like: &Volume<T>, data: Vec<U>) -> Volume<U> {
    debug_assert_eq!(data.len(), like.len());
    // The geometry comes from a valid volume and the length matches: `from_data` cannot fail.
    Volume::from_data(like.dims(), like.spacing(), like.origin(), *like.direction(), data)
        .expect("geometry of a valid volume with matching data length")
}

/// Checks that `v` is finite and positive.
pub(crate) fn positive_mm(option: &'static str, v: f64) -> Result<f64, SegError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(SegError::BadOption { option, value: v, reason: "must be finite and positive (mm)" })
    }
}
