//! The error type of the CT pipeline.

use jawcad_mesh::MeshError;
use jawcad_volume::{SegError, VolumeError};

/// What went wrong in a stage of the CT pipeline.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CtError {
    /// A segmentation operation (filter, threshold, components, morphology, separation) failed.
    #[error("segmentation: {0}")]
    Seg(#[from] SegError),
    /// A mesh operation of the clean-up chain failed.
    #[error("mesh: {0}")]
    Mesh(#[from] MeshError),
    /// A volume could not be built.
    #[error("volume: {0}")]
    Volume(#[from] VolumeError),
    /// A stage found nothing to work on.
    #[error("{stage}: {what}")]
    Empty {
        /// The stage.
        stage: &'static str,
        /// What is missing, in words.
        what: String,
    },
    /// An option is out of range.
    #[error("option {option} = {value}: {why}")]
    BadOption {
        /// The option's name.
        option: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        why: &'static str,
    },
    /// A mask and a CT do not share their grid.
    #[error("the mask ({mask:?}) and the CT ({ct:?}) have different dimensions")]
    GridMismatch {
        /// Dimensions of the mask.
        mask: [usize; 3],
        /// Dimensions of the CT.
        ct: [usize; 3],
    },
}
