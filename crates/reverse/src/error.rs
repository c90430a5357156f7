//! Errors of the reverse-engineering crate.

/// What went wrong turning a mesh into NURBS patches.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ReverseError {
    /// The input mesh is not what the method needs (closed, manifold, genus, size).
    #[error("input mesh: {0}")]
    BadMesh(String),
    /// The quad layout could not be made valid (after the documented repairs).
    #[error("quad layout: {0}")]
    Layout(String),
    /// A patch's parametrisation failed (for example a region that is not a disk).
    #[error("parametrisation of patch {patch}: {what}")]
    Parametrisation {
        /// The patch (quad) index.
        patch: usize,
        /// What failed.
        what: String,
    },
    /// The constrained least-squares fit failed.
    #[error("fit: {0}")]
    Fit(String),
    /// An error of the spline kernel.
    #[error(transparent)]
    Spline(#[from] jawcad_spline::SplineError),
    /// An error of the mesh kernel.
    #[error(transparent)]
    Mesh(#[from] jawcad_mesh::MeshError),
}
