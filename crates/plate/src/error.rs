//! Errors of the plate designer. Every error displays as one line that names where the problem is
//! (the case file and key, the point list, the hole) and what is wrong, so the CLI prints it as it is.

use jawcad_meshio::MeshIoError;

/// Why a plate could not be designed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlateError {
    /// A key of the case file (or the flag that overrides it) is missing, unknown or out of range.
    #[error("{file}: key '{key}': {problem}")]
    Case {
        /// The case file (or `command line` for a flag).
        file: String,
        /// The key, dotted for nested tables (`countersink.head_angle_deg`).
        key: String,
        /// What is wrong, in one line.
        problem: String,
    },
    /// The case file is not valid TOML.
    #[error("{file}: {problem}")]
    CaseSyntax {
        /// The case file.
        file: String,
        /// The parser's message (with line and column).
        problem: String,
    },
    /// A mesh or point file could not be read.
    #[error(transparent)]
    Io(#[from] MeshIoError),
    /// A point list (C1, C2 or the holes) cannot be used.
    #[error("{list}: {problem}")]
    Points {
        /// Which list: `c1`, `c2` or `holes`, with its source file when it came from one.
        list: String,
        /// What is wrong, in one line.
        problem: String,
    },
    /// A geometric step failed on this input (for example a curve that folds back on itself).
    #[error("{stage}: {problem}")]
    Geometry {
        /// The step of the design (`frame`, `sweep`, ...).
        stage: &'static str,
        /// What is wrong, in one line.
        problem: String,
    },
    /// Cutting a screw hole failed; the plate is not written.
    #[error("hole {hole} (1-based, in the order given): {problem}")]
    Hole {
        /// The hole, 1-based in the order of the case file.
        hole: usize,
        /// What went wrong, in one line.
        problem: String,
    },
}
