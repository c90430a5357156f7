//! Errors of the mesh crate.

/// What is wrong with mesh data handed to this crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MeshError {
    /// A triangle refers to a vertex that does not exist.
    #[error("triangle {triangle} refers to vertex {index}, but the mesh has {n_vertices} vertices")]
    IndexOutOfRange {
        /// Triangle number (0-based).
        triangle: usize,
        /// The bad index.
        index: u32,
        /// Number of vertices.
        n_vertices: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate ({x}, {y}, {z})")]
    NonFinite {
        /// Vertex number (0-based).
        vertex: usize,
        /// x (mm).
        x: f64,
        /// y (mm).
        y: f64,
        /// z (mm).
        z: f64,
    },
    /// More vertices than a `u32` index can address.
    #[error("{0} vertices is more than u32 triangle indices can address")]
    TooManyVertices(usize),
    /// A per-vertex or per-triangle attribute has the wrong length.
    #[error("attribute '{name}' has {got} entries, expected {expected}")]
    AttributeLength {
        /// Attribute name.
        name: &'static str,
        /// Its length.
        got: usize,
        /// The length it must have.
        expected: usize,
    },
    /// An operation that needs a property of the mesh found it missing.
    #[error("{0}")]
    Unsupported(String),
}
