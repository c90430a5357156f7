//! The error type of jawcad-dicom: every variant names the file and what is wrong with it.

use std::path::PathBuf;

/// Why reading or writing a NIfTI file or a DICOM series failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DicomError {
    /// An operating-system error on a file or folder.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file's content is not what its format requires.
    #[error("{path}: {what}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong, for example "truncated header: 120 of 348 bytes".
        what: String,
    },
    /// The file is valid but uses something this reader does not support.
    #[error("{path}: unsupported: {what}")]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// What is unsupported (datatype, transfer syntax, ...).
        what: String,
    },
    /// A folder holds several DICOM series and none was chosen.
    #[error("{path}: {n} series found, choose one with DicomReadOptions::series_uid: {list}", n = series.len(), list = series.join("; "))]
    SeveralSeries {
        /// The folder.
        path: PathBuf,
        /// Each series as "UID (N files)".
        series: Vec<String>,
    },
    /// The slices of a series do not form one regular volume.
    #[error("{path}: {what}")]
    Geometry {
        /// The folder or file.
        path: PathBuf,
        /// What does not fit (differing orientation, duplicate position, uneven spacing...).
        what: String,
    },
    /// The output folder already exists and is not empty.
    #[error("{path}: output folder exists and is not empty; remove it or choose another")]
    OutputExists {
        /// The folder.
        path: PathBuf,
    },
    /// The volume cannot be written in this format (too large a slice, ...).
    #[error("{path}: cannot write: {what}")]
    Unwritable {
        /// The destination.
        path: PathBuf,
        /// Why.
        what: String,
    },
}

impl DicomError {
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        DicomError::Io { path: path.to_path_buf(), source }
    }
    pub(crate) fn format(path: &std::path::Path, what: impl Into<String>) -> Self {
        DicomError::Format { path: path.to_path_buf(), what: what.into() }
    }
    pub(crate) fn unsupported(path: &std::path::Path, what: impl Into<String>) -> Self {
        DicomError::Unsupported { path: path.to_path_buf(), what: what.into() }
    }
    pub(crate) fn geometry(path: &std::path::Path, what: impl Into<String>) -> Self {
        DicomError::Geometry { path: path.to_path_buf(), what: what.into() }
    }
}
