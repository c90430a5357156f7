//! The error type of jawcad-dicom: every variant names the file (or folder) and what is wrong with it.

use std::path::PathBuf;

/// One series found in a folder, as listed by [`DicomError::SeveralSeries`] and
/// [`DicomError::NoSuchSeries`].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SeriesSummary {
    /// SeriesInstanceUID (0020,000E); empty when the files have none.
    pub series_instance_uid: String,
    /// SeriesNumber (0020,0011), when given.
    pub series_number: Option<i64>,
    /// SeriesDescription (0008,103E), empty when absent.
    pub description: String,
    /// Modality (0008,0060), empty when absent.
    pub modality: String,
    /// Number of files (slices) of the series in the folder.
    pub n_files: usize,
    /// Columns × Rows of the first slice.
    pub size: [usize; 2],
}

impl std::fmt::Display for SeriesSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let number = self.series_number.map_or("-".to_string(), |n| n.to_string());
        write!(
            f,
            "{} (number {number}, \"{}\", {}, {} slices of {}×{})",
            self.series_instance_uid,
            self.description,
            if self.modality.is_empty() { "no modality" } else { &self.modality },
            self.n_files,
            self.size[0],
            self.size[1]
        )
    }
}

fn list(series: &[SeriesSummary]) -> String {
    series.iter().map(|s| s.to_string()).collect::<Vec<_>>().join("; ")
}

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
    /// The file ends before what its own header announces (an element, the pixel data).
    #[error("{path}: truncated file: {what}")]
    Truncated {
        /// The file.
        path: PathBuf,
        /// What is cut short, for example "PixelData needs 524288 bytes, 1000 remain".
        what: String,
    },
    /// A DICOM image (it has Rows, Columns or an ImagePositionPatient) holds no PixelData.
    #[error("{path}: DICOM image without PixelData (7FE0,0010)")]
    NoPixelData {
        /// The file.
        path: PathBuf,
    },
    /// A required DICOM attribute is absent.
    #[error("{path}: missing {tag}")]
    MissingTag {
        /// The file.
        path: PathBuf,
        /// The attribute, as "Name (gggg,eeee)".
        tag: String,
    },
    /// RescaleSlope or RescaleIntercept is present but unusable (not a number, not finite, slope 0).
    #[error("{path}: bad {tag} {value:?}: {why}")]
    BadRescale {
        /// The file.
        path: PathBuf,
        /// "RescaleSlope (0028,1053)" or "RescaleIntercept (0028,1052)".
        tag: String,
        /// The value as stored.
        value: String,
        /// Why it cannot be used.
        why: String,
    },
    /// The file's transfer syntax cannot be decoded (by this build, or at all).
    #[error("{path}: transfer syntax {uid} ({name}) cannot be read: {hint}")]
    UnsupportedTransferSyntax {
        /// The file.
        path: PathBuf,
        /// The TransferSyntaxUID.
        uid: String,
        /// Its name in PS3.6 Annex A, or "unknown".
        name: String,
        /// What would decode it (a cargo feature of jawcad-dicom) or why nothing does.
        hint: String,
    },
    /// The file is valid but uses something this reader does not support.
    #[error("{path}: unsupported: {what}")]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// What is unsupported (datatype, multi-frame, colour, ...).
        what: String,
    },
    /// A folder holds several DICOM series and none was chosen.
    #[error("{path}: {n} series found, choose one (DicomReadOptions::series, by UID, unique UID prefix or series number): {l}", n = series.len(), l = list(series))]
    SeveralSeries {
        /// The folder.
        path: PathBuf,
        /// Every series found, sorted by UID.
        series: Vec<SeriesSummary>,
    },
    /// The chosen series is not in the folder, or the choice fits several.
    #[error("{path}: {why} (wanted {wanted}); the folder holds: {l}", l = list(series))]
    NoSuchSeries {
        /// The folder.
        path: PathBuf,
        /// The choice as given.
        wanted: String,
        /// "no series matches" or "the prefix matches several series".
        why: String,
        /// Every series found.
        series: Vec<SeriesSummary>,
    },
    /// A slice's Rows, Columns, ImageOrientationPatient or PixelSpacing differs from the series' first
    /// slice.
    #[error("{path}: {field} {value} differs from {expected} in {reference}", reference = reference.display())]
    InconsistentSlice {
        /// The differing file.
        path: PathBuf,
        /// Which attribute.
        field: String,
        /// Its value in `path`.
        value: String,
        /// Its value in `reference`.
        expected: String,
        /// The first slice of the series (in file-name order).
        reference: PathBuf,
    },
    /// Two slices of the series lie at the same position along the slice normal.
    #[error("{path}: at the same position ({position_mm:.4} mm along the slice normal) as {other}", other = other.display())]
    DuplicateSlice {
        /// One file.
        path: PathBuf,
        /// The other file.
        other: PathBuf,
        /// Their position along the normal (mm).
        position_mm: f64,
    },
    /// A gap of about a whole multiple (≥ 2) of the median slice step: slices are missing.
    #[error("{path}: about {n_missing} slice(s) missing after it: the next slice {next} is {gap_mm:.4} mm away, the median step is {step_mm:.4} mm (DicomReadOptions::spacing = SpacingPolicy::Resample interpolates across the gap)", next = next.display())]
    MissingSlice {
        /// The slice before the gap.
        path: PathBuf,
        /// The slice after the gap.
        next: PathBuf,
        /// The gap (mm).
        gap_mm: f64,
        /// The median step between slices (mm).
        step_mm: f64,
        /// round(gap / step) − 1.
        n_missing: usize,
    },
    /// Slice steps differ by more than the tolerance (not a missing slice).
    #[error("{path}: uneven slice spacing: the next slice {next} is {gap_mm:.4} mm away, the median step is {step_mm:.4} mm (SpacingPolicy::Resample or ::Accept read it)", next = next.display())]
    UnevenSpacing {
        /// The slice before the odd step.
        path: PathBuf,
        /// The slice after it.
        next: PathBuf,
        /// The step (mm).
        gap_mm: f64,
        /// The median step (mm).
        step_mm: f64,
    },
    /// The slices are not stacked along their normal (gantry tilt) and the options refuse to resample.
    #[error("{path}: gantry tilt of {tilt_deg:.3}° (slices shifted {shift_mm:.3} mm sideways from the slice normal); TiltPolicy::Resample reads it")]
    GantryTilt {
        /// The folder.
        path: PathBuf,
        /// Angle between the slice normal and the line through the slice positions (degrees).
        tilt_deg: f64,
        /// Largest sideways offset of a slice from the normal through the first slice (mm).
        shift_mm: f64,
    },
    /// The slices of a series do not form one regular volume (for reasons not covered above).
    #[error("{path}: {what}")]
    Geometry {
        /// The folder or file.
        path: PathBuf,
        /// What does not fit.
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
    pub(crate) fn truncated(path: &std::path::Path, what: impl Into<String>) -> Self {
        DicomError::Truncated { path: path.to_path_buf(), what: what.into() }
    }
    pub(crate) fn missing(path: &std::path::Path, tag: &str) -> Self {
        DicomError::MissingTag { path: path.to_path_buf(), tag: tag.to_string() }
    }

    /// The file or folder the error is about.
    pub fn path(&self) -> &std::path::Path {
        use DicomError::*;
        match self {
            Io { path, .. }
            | Format { path, .. }
            | Truncated { path, .. }
            | NoPixelData { path }
            | MissingTag { path, .. }
            | BadRescale { path, .. }
            | UnsupportedTransferSyntax { path, .. }
            | Unsupported { path, .. }
            | SeveralSeries { path, .. }
            | NoSuchSeries { path, .. }
            | InconsistentSlice { path, .. }
            | DuplicateSlice { path, .. }
            | MissingSlice { path, .. }
            | UnevenSpacing { path, .. }
            | GantryTilt { path, .. }
            | Geometry { path, .. }
            | OutputExists { path }
            | Unwritable { path, .. } => path,
        }
    }
}
