//! The typed errors of `jawcad-render`.

use std::path::PathBuf;

/// Why a picture could not be made or written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// No layer has a triangle (or every layer is fully transparent).
    #[error("nothing to render: no layer has a visible triangle")]
    EmptyScene,
    /// A layer's scalar array does not have one value per vertex.
    #[error("layer {layer}: {got} scalars for {expected} vertices (one scalar per vertex is needed)")]
    ScalarLength {
        /// Index of the layer in the slice given to `render`.
        layer: usize,
        /// Number of scalars given.
        got: usize,
        /// Number of vertices of the layer's mesh.
        expected: usize,
    },
    /// A layer's opacity is not a number in `[0, 1]`.
    #[error("layer {layer}: opacity {opacity} is not in [0, 1]")]
    InvalidOpacity {
        /// Index of the layer.
        layer: usize,
        /// The opacity given.
        opacity: f64,
    },
    /// The image has a zero width or height.
    #[error("image size {width}x{height} px has a zero side")]
    ZeroSize {
        /// Requested width (px).
        width: u32,
        /// Requested height (px).
        height: u32,
    },
    /// The image is larger than the renderer accepts.
    #[error("image size {width}x{height} px exceeds the limit of {max} px per side")]
    TooLarge {
        /// Requested width (px).
        width: u32,
        /// Requested height (px).
        height: u32,
        /// The limit ([`crate::MAX_SIDE_PX`]).
        max: u32,
    },
    /// The supersampling factor is outside `1..=MAX_SUPERSAMPLE`.
    #[error("supersample factor {factor} is not in 1..={max}")]
    InvalidSupersample {
        /// The factor given.
        factor: u32,
        /// The largest accepted factor ([`crate::MAX_SUPERSAMPLE`]).
        max: u32,
    },
    /// Width × height × supersample² is more samples than the renderer allocates.
    #[error("{samples} samples ({width}x{height} px at {supersample}x{supersample} supersampling) exceed the limit of {max}; lower the supersampling")]
    TooManySamples {
        /// Requested width (px).
        width: u32,
        /// Requested height (px).
        height: u32,
        /// Requested supersampling factor.
        supersample: u32,
        /// Samples that would be needed.
        samples: u64,
        /// The limit ([`crate::MAX_SAMPLES`]).
        max: u64,
    },
    /// The scene has more triangles than fit the renderer's 32-bit triangle ids.
    #[error("{count} triangles in all layers together exceed the renderer's limit of {max}")]
    TooManyTriangles {
        /// Triangles in all layers.
        count: u64,
        /// The limit.
        max: u64,
    },
    /// A view or projection parameter is out of range (non-finite angle, field of view not in (0, 180)).
    #[error("invalid view: {0}")]
    InvalidView(String),
    /// A colour-map range is not finite with `min < max`, or the margin is not in `[0, 0.45]`.
    #[error("invalid option: {0}")]
    InvalidOption(String),
    /// Writing the PNG file failed.
    #[error("{path}: {message}")]
    Write {
        /// The destination.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The PNG encoder failed (not expected for valid images).
    #[error("PNG encoding failed: {0}")]
    Png(String),
}
