//! The one entry point for scans: a DICOM folder, a DICOM file (its folder, that file's series), or a
//! NIfTI-1 file (`.nii`, `.nii.gz`), read to a volume of HU in patient LPS with a serialisable report.
//!
//! Provenance: `input_sha256` is the SHA-256 of the text that `sha256sum` prints for the input files
//! (one line `<hex digest>  <file name>\n` per file, files in byte order of their names), so that
//! `cd DIR && sha256sum FILE... | sha256sum` reproduces it outside jawcad.

use crate::dicom_geometry::{SpacingReport, TiltReport};
use crate::dicom_parse::{parse_header, Parsed, HEADER_PREFIX};
use crate::dicom_read::{hex, read_dicom_series, DicomReadOptions, DicomSeriesInfo, InputHash, SeriesSelect};
use crate::nifti::{read_nifti, NiftiInfo};
use crate::DicomError;
use jawcad_volume::Volume;
use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::{Path, PathBuf};

/// The format a scan was read from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[non_exhaustive]
pub enum ScanFormat {
    /// A DICOM series.
    Dicom,
    /// A NIfTI-1 file.
    Nifti,
}

/// Options of [`read_scan`].
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ScanReadOptions {
    /// For DICOM input (series choice, spacing and tilt policies, hashing). Its `hash` also decides
    /// whether a NIfTI file is hashed.
    pub dicom: DicomReadOptions,
}

/// What [`read_scan`] read, ready to print as JSON.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ScanInfo {
    /// The input format.
    pub format: ScanFormat,
    /// The path given.
    pub path: PathBuf,
    /// Voxel counts along i, j, k.
    pub dims: [usize; 3],
    /// Voxel spacing along i, j, k (mm).
    pub spacing_mm: [f64; 3],
    /// LPS position of voxel (0, 0, 0) (mm).
    pub origin_lps: [f64; 3],
    /// Unit LPS directions of the i, j and k axes (`direction_lps[0]` is the i axis).
    pub direction_lps: [[f64; 3]; 3],
    /// SeriesInstanceUID (DICOM only).
    pub series_instance_uid: Option<String>,
    /// Files read (slices for DICOM, 1 for NIfTI).
    pub n_files: usize,
    /// Slice positions along the normal (DICOM only).
    pub spacing: Option<SpacingReport>,
    /// Gantry tilt (DICOM only).
    pub tilt: Option<TiltReport>,
    /// Rescale slope and intercept applied (of the first slice for DICOM; `scl_slope`, `scl_inter`).
    pub rescale: [f64; 2],
    /// Voxels clamped to the `i16` range.
    pub n_clamped: usize,
    /// Smallest and largest HU in the volume.
    pub hu_range: [i16; 2],
    /// See the module documentation; empty with [`InputHash::None`].
    pub input_sha256: String,
    /// The input files in byte order of their names.
    pub input_files: Vec<PathBuf>,
    /// The DICOM reader's full report.
    pub dicom: Option<DicomSeriesInfo>,
    /// The NIfTI reader's report.
    pub nifti: Option<NiftiInfo>,
}

fn is_nifti_name(p: &Path) -> bool {
    let n = p.file_name().map(|n| n.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    n.ends_with(".nii") || n.ends_with(".nii.gz")
}

/// The combined digest of `(file, sha256)` pairs, `sha256sum`-style.
fn combined(mut files: Vec<(PathBuf, String)>) -> String {
    files.sort_by(|a, b| a.0.as_os_str().cmp(b.0.as_os_str()));
    let mut h = Sha256::new();
    for (p, d) in &files {
        let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        h.update(format!("{d}  {name}\n").as_bytes());
    }
    hex(&h.finalize())
}

/// Reads a scan: `path` is a DICOM folder, one DICOM file (its folder is read, and with
/// [`SeriesSelect::Only`] the series of that file is chosen), or a `.nii` / `.nii.gz` file. Returns
/// the volume in HU and patient LPS and what was read. Errors are those of
/// [`read_dicom_series`] and [`read_nifti`], plus a path that is none of these.
pub fn read_scan(path: &Path, opts: &ScanReadOptions) -> Result<(Volume<i16>, ScanInfo), DicomError> {
    let meta = std::fs::metadata(path).map_err(|e| DicomError::io(path, e))?;
    let hash = opts.dicom.hash == InputHash::Sha256;
    if meta.is_file() && is_nifti_name(path) {
        let (vol, info) = read_nifti(path)?;
        let input_sha256 = if hash {
            let mut f = std::fs::File::open(path).map_err(|e| DicomError::io(path, e))?;
            let mut h = Sha256::new();
            std::io::copy(&mut f, &mut h).map_err(|e| DicomError::io(path, e))?;
            combined(vec![(path.to_path_buf(), hex(&h.finalize()))])
        } else {
            String::new()
        };
        let rescale = [info.scl_slope, info.scl_inter];
        let n_clamped = info.n_clamped;
        return Ok(finish(
            vol,
            ScanFormat::Nifti,
            path,
            None,
            1,
            None,
            None,
            rescale,
            n_clamped,
            input_sha256,
            vec![path.to_path_buf()],
            None,
            Some(info),
        ));
    }
    let (dir, dicom_opts) = if meta.is_dir() {
        (path.to_path_buf(), opts.dicom.clone())
    } else {
        // One file: DICOM? Then its folder, and its series unless one was chosen.
        let mut f = std::fs::File::open(path).map_err(|e| DicomError::io(path, e))?;
        let mut prefix = Vec::new();
        (&mut f).take(HEADER_PREFIX as u64).read_to_end(&mut prefix).map_err(|e| DicomError::io(path, e))?;
        let uid = match parse_header(path, &prefix, meta.len())? {
            Parsed::Image(h) => h.fields.series_uid.clone().unwrap_or_default(),
            _ => {
                return Err(DicomError::format(
                    path,
                    "not a scan: expected a DICOM folder, a DICOM image file or a .nii / .nii.gz file",
                ))
            }
        };
        let mut o = opts.dicom.clone();
        if o.series == SeriesSelect::Only {
            o.series = SeriesSelect::Uid(uid);
        }
        (path.parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from(".")), o)
    };
    let (vol, info) = read_dicom_series(&dir, &dicom_opts)?;
    let input_sha256 = if hash {
        combined(info.files.iter().cloned().zip(info.file_sha256.iter().cloned()).collect())
    } else {
        String::new()
    };
    let mut input_files = info.files.clone();
    input_files.sort_by(|a, b| a.as_os_str().cmp(b.as_os_str()));
    Ok(finish(
        vol,
        ScanFormat::Dicom,
        path,
        Some(info.series_instance_uid.clone()),
        info.n_slices,
        Some(info.spacing.clone()),
        Some(info.tilt.clone()),
        info.rescale,
        info.n_clamped,
        input_sha256,
        input_files,
        Some(info),
        None,
    ))
}

#[allow(clippy::too_many_arguments)]
fn finish(
    vol: Volume<i16>,
    format: ScanFormat,
    path: &Path,
    series_instance_uid: Option<String>,
    n_files: usize,
    spacing: Option<SpacingReport>,
    tilt: Option<TiltReport>,
    rescale: [f64; 2],
    n_clamped: usize,
    input_sha256: String,
    input_files: Vec<PathBuf>,
    dicom: Option<DicomSeriesInfo>,
    nifti: Option<NiftiInfo>,
) -> (Volume<i16>, ScanInfo) {
    let d = vol.direction();
    let o = vol.origin();
    let (lo, hi) = vol.data().iter().fold((i16::MAX, i16::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let info = ScanInfo {
        format,
        path: path.to_path_buf(),
        dims: vol.dims(),
        spacing_mm: vol.spacing(),
        origin_lps: [o.x, o.y, o.z],
        direction_lps: [0, 1, 2].map(|c| [d[(0, c)], d[(1, c)], d[(2, c)]]),
        series_instance_uid,
        n_files,
        spacing,
        tilt,
        rescale,
        n_clamped,
        hu_range: [lo, hi],
        input_sha256,
        input_files,
        dicom,
        nifti,
    };
    (vol, info)
}
