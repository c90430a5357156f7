//! Errors of the dental crate.

/// What went wrong in a dental operation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DentalError {
    /// An input mesh is not what the operation needs (empty, too few points, not a scan of an arch).
    #[error("{what}: {reason}")]
    BadInput {
        /// Which input (for example "upper arch", "source scan").
        what: String,
        /// What is wrong with it.
        reason: String,
    },
    /// An option is out of its range.
    #[error("option {name} = {value}: {reason}")]
    BadOption {
        /// The option's name as the caller spells it (for example "IcpOptions::trim_fraction").
        name: &'static str,
        /// Its value.
        value: f64,
        /// The accepted range or rule.
        reason: String,
    },
    /// An error of the mesh kernel.
    #[error(transparent)]
    Mesh(#[from] jawcad_mesh::MeshError),
    // --- helper icp: variants below ---
    /// ICP found too few correspondences within the maximum distance to fix a rigid motion.
    #[error("ICP: {found} correspondences within {max_distance_mm} mm at iteration {iteration} (at least {needed} needed): the initial pose is too far from the target, or the scans do not overlap")]
    TooFewCorrespondences {
        /// Correspondences found (after trimming).
        found: usize,
        /// The least number accepted.
        needed: usize,
        /// The maximum correspondence distance (mm).
        max_distance_mm: f64,
        /// The iteration (0 = the first).
        iteration: usize,
    },
    /// The point-to-plane normal equations are singular: the overlap does not fix all six degrees
    /// of freedom (it is planar, cylindrical or too small).
    #[error("ICP: the point-to-plane system is singular at iteration {iteration}: the overlap does not fix all six degrees of freedom (planar, cylindrical or too small)")]
    SingularIcp {
        /// The iteration (0 = the first).
        iteration: usize,
    },
    // --- helper occlude: variants below ---
    // --- helper base: variants below ---
    /// The trim plane could not cut the scan into a usable crown side.
    #[error("trim at {height_mm} mm: {reason}")]
    Trim {
        /// The requested trim height (mm, crown-up occlusal frame; see `trim`).
        height_mm: f64,
        /// What went wrong.
        reason: String,
    },
    /// The base, the floor or the blending surface could not be built.
    #[error("base: {reason}")]
    Base {
        /// What went wrong.
        reason: String,
    },
    /// A measurement could not be made.
    #[error("measurement {what}: {reason}")]
    Measure {
        /// Which measurement (for example "tooth width 11").
        what: String,
        /// What went wrong.
        reason: String,
    },
}
