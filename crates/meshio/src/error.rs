//! Errors of the mesh file readers and writers. Every error displays as ONE line,
//! `"<file>: <place>: <problem>"`, so the CLI can print it as it is.

use jawcad_mesh::MeshError;
use std::fmt;

/// Where in a file a problem was found.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Place {
    /// The file as a whole (its size, its kind).
    File,
    /// A byte offset from the start of the file (binary formats).
    Byte(u64),
    /// A 1-based line number (text formats).
    Line(u64),
    /// A byte offset inside a named entry of an archive (3MF).
    Entry {
        /// The entry's name inside the archive, e.g. `3D/3dmodel.model`.
        entry: String,
        /// Byte offset inside the (decompressed) entry.
        offset: u64,
    },
    /// A path into a structured document, e.g. `markups[0].controlPoints[3].position` in a
    /// Slicer markups JSON file.
    Path(String),
}

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Place::File => write!(f, "whole file"),
            Place::Byte(b) => write!(f, "byte {b}"),
            Place::Line(l) => write!(f, "line {l}"),
            Place::Entry { entry, offset } => write!(f, "entry {entry} byte {offset}"),
            Place::Path(p) => write!(f, "{p}"),
        }
    }
}

/// Why reading or writing a mesh file failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MeshIoError {
    /// The operating system refused to read or write the file.
    #[error("{file}: whole file: {source}")]
    Io {
        /// The file.
        file: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file's content is malformed.
    #[error("{file}: {place}: {problem}")]
    Format {
        /// The file.
        file: String,
        /// Where the problem is.
        place: Place,
        /// What is wrong, in one line.
        problem: String,
    },
    /// The file parsed but the mesh it describes breaks a [`jawcad_mesh::TriMesh`] invariant.
    #[error("{file}: {place}: {source}")]
    Mesh {
        /// The file.
        file: String,
        /// Where, when known ([`Place::File`] otherwise).
        place: Place,
        /// The mesh error.
        source: MeshError,
    },
    /// The format could not be told from the name, or is not supported for this operation.
    #[error("{file}: whole file: {problem}")]
    Unsupported {
        /// The file.
        file: String,
        /// What is unsupported.
        problem: String,
    },
}

impl MeshIoError {
    /// A [`MeshIoError::Format`] error. The problem text is made one line (newlines replaced).
    pub fn format(file: &str, place: Place, problem: impl Into<String>) -> Self {
        let problem: String = problem.into();
        let problem =
            if problem.contains(['\n', '\r']) { problem.replace(['\n', '\r'], " ") } else { problem };
        MeshIoError::Format { file: file.to_string(), place, problem }
    }

    /// Where the problem is, when the error has a place.
    pub fn place(&self) -> Option<&Place> {
        match self {
            MeshIoError::Format { place, .. } | MeshIoError::Mesh { place, .. } => Some(place),
            _ => None,
        }
    }
}

/// Shows at most 40 characters of user bytes in an error message, escaped so it stays one line.
pub(crate) fn snippet(bytes: &[u8]) -> String {
    let s = String::from_utf8_lossy(&bytes[..bytes.len().min(40)]);
    let mut out = format!("{s:?}");
    if bytes.len() > 40 {
        out.push_str("...");
    }
    out
}
