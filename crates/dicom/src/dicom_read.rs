//! Reading a folder of CT slices as one volume of HU in patient LPS, after DICOM PS3.10 (file format),
//! PS3.5 (encodings, transfer syntaxes), PS3.3 C.7.6.2 (image plane: ImagePositionPatient,
//! ImageOrientationPatient, PixelSpacing, in patient LPS mm), C.7.6.3 (image pixel) and C.11.1
//! (modality LUT: RescaleSlope, RescaleIntercept).
//!
//! What it does, in order:
//! 1. **Header pass** (parallel): the first 64 KiB of every regular file in the folder (not recursive)
//!    are parsed up to PixelData. Files without the "DICM" prefix that are not a plausible bare dataset
//!    are skipped and counted (`n_not_dicom`); DICOM objects without image attributes (DICOMDIR,
//!    structure sets, reports) are skipped and counted (`n_not_image`). A file that starts as DICOM but
//!    ends early is an error ([`DicomError::Truncated`]), whatever series it belongs to.
//! 2. **Series choice**: slices are grouped by SeriesInstanceUID. One series is read; several are an
//!    error listing each (UID, number, description, slice count, size) unless
//!    [`DicomReadOptions::series`] picks one by UID, unique UID prefix or SeriesNumber.
//! 3. **Checks** of the chosen series, each an error naming the file: a slice without PixelData;
//!    Rows, Columns, ImageOrientationPatient or PixelSpacing differing from the first slice;
//!    multi-frame or colour images; bits other than 8 or 16 allocated; unusable rescale values
//!    (slope 0, not a number). RescaleSlope and RescaleIntercept missing (or empty) default to 1 and 0
//!    for modality CT (and files without a modality), counted in `n_rescale_defaulted`; for another
//!    modality their absence is an error ([`DicomError::MissingTag`]): its values are not HU.
//! 4. **Stacking** along the slice normal `row × column` ([`crate::dicom_geometry`]): duplicates,
//!    missing slices, uneven spacing and gantry tilt are found and handled by
//!    [`SpacingPolicy`] and [`TiltPolicy`].
//! 5. **Pixel pass** (parallel, one slice per task, assembled by index so the result does not depend on
//!    the thread count): each file is read whole, optionally hashed (SHA-256), and its stored values
//!    masked to BitsStored at HighBit, sign-extended for PixelRepresentation 1, rescaled to HU, rounded
//!    and clamped to `i16` (clamped voxels are counted).

use crate::dicom_geometry::{self, Placed, SpacingPolicy, SpacingReport, TiltPolicy, TiltReport};
use crate::dicom_parse::{parse_header, Parsed, PixelLoc, SliceHeader, HEADER_PREFIX};
use crate::dicom_pixels::{load_slice, PixelLayout};
use crate::error::SeriesSummary;
use crate::DicomError;
use jawcad_core::{tol, Matrix3, Point3, Vector3};
use jawcad_volume::Volume;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

/// Which series of a folder to read.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum SeriesSelect {
    /// The folder must hold exactly one series (the default).
    #[default]
    Only,
    /// The series whose SeriesInstanceUID equals this, or else the one series whose UID starts with it.
    Uid(String),
    /// The one series with this SeriesNumber (0020,0011).
    Number(i64),
}

impl SeriesSelect {
    /// From a command-line argument: digits only (no dot) is a series number, anything else a UID or
    /// UID prefix.
    pub fn from_arg(s: &str) -> Self {
        match s.trim().parse::<i64>() {
            Ok(n) if !s.contains('.') => SeriesSelect::Number(n),
            _ => SeriesSelect::Uid(s.trim().to_string()),
        }
    }
}

/// Whether the pixel pass hashes each file (for provenance).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum InputHash {
    /// SHA-256 of every file of the series (the default; about 0.1 s per 200 MB with SHA-NI).
    #[default]
    Sha256,
    /// No hashes.
    None,
}

/// Options of [`read_dicom_series`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DicomReadOptions {
    /// Which series to read.
    pub series: SeriesSelect,
    /// Uneven spacing and missing slices.
    pub spacing: SpacingPolicy,
    /// Gantry tilt.
    pub tilt: TiltPolicy,
    /// HU given to voxels that resampling takes from outside the scanned slices (default −1024, air).
    pub pad_hu: i16,
    /// Hash the input files.
    pub hash: InputHash,
}

impl Default for DicomReadOptions {
    /// One series, uneven spacing refused, tilt resampled, padding −1024 HU, SHA-256 hashes.
    fn default() -> Self {
        DicomReadOptions {
            series: SeriesSelect::Only,
            spacing: SpacingPolicy::Refuse,
            tilt: TiltPolicy::Resample,
            pad_hu: -1024,
            hash: InputHash::Sha256,
        }
    }
}

/// What [`read_dicom_series`] found and did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DicomSeriesInfo {
    /// The series read.
    pub series_instance_uid: String,
    /// Its SeriesNumber.
    pub series_number: Option<i64>,
    /// Its SeriesDescription.
    pub series_description: String,
    /// Its Modality.
    pub modality: String,
    /// Slices (files) read.
    pub n_slices: usize,
    /// Voxel counts of the volume (k differs from `n_slices` after resampling along the normal).
    pub dims: [usize; 3],
    /// Every series in the folder (the one read included).
    pub series_in_folder: Vec<SeriesSummary>,
    /// Files skipped, each "path: reason".
    pub skipped: Vec<String>,
    /// Files skipped as not DICOM.
    pub n_not_dicom: usize,
    /// DICOM files skipped as not images.
    pub n_not_image: usize,
    /// Transfer syntaxes of the slices read (`"none (no meta header)"` for bare datasets).
    pub transfer_syntaxes: Vec<String>,
    /// Spacing between the volume's slices (mm).
    pub slice_spacing_mm: f64,
    /// SliceThickness of the first slice, when given (mm).
    pub slice_thickness_mm: Option<f64>,
    /// Slice positions and what was done about them.
    pub spacing: SpacingReport,
    /// Gantry tilt and what was done about it.
    pub tilt: TiltReport,
    /// RescaleSlope and RescaleIntercept of the first slice (after defaults).
    pub rescale: [f64; 2],
    /// Whether some slice has another slope or intercept (each slice uses its own).
    pub rescale_varies: bool,
    /// Slices whose RescaleSlope or RescaleIntercept was missing and defaulted (1, 0).
    pub n_rescale_defaulted: usize,
    /// Voxels whose HU fell outside `i16` and were clamped.
    pub n_clamped: usize,
    /// The slice files in order along the normal.
    pub files: Vec<PathBuf>,
    /// SHA-256 of each file of `files`, lower-case hex (empty with [`InputHash::None`]).
    pub file_sha256: Vec<String>,
}

/// A slice of the chosen series, checked.
struct Slice {
    h: Box<SliceHeader>,
    ipp: Vector3,
    layout: PixelLayout,
    rescale_defaulted: bool,
}

/// Lists the regular files of `dir`, sorted by path.
pub(crate) fn list_files(dir: &Path) -> Result<Vec<PathBuf>, DicomError> {
    let mut files = Vec::new();
    for e in std::fs::read_dir(dir).map_err(|e| DicomError::io(dir, e))? {
        let e = e.map_err(|e| DicomError::io(dir, e))?;
        let p = e.path();
        if p.is_file() {
            files.push(p);
        }
    }
    files.sort();
    Ok(files)
}

fn header_of(path: &Path) -> Result<Parsed, DicomError> {
    let mut f = std::fs::File::open(path).map_err(|e| DicomError::io(path, e))?;
    let len = f.metadata().map_err(|e| DicomError::io(path, e))?.len();
    let mut prefix = Vec::with_capacity(HEADER_PREFIX.min(len as usize));
    (&mut f).take(HEADER_PREFIX as u64).read_to_end(&mut prefix).map_err(|e| DicomError::io(path, e))?;
    parse_header(path, &prefix, len)
}

fn summary(uid: &str, v: &[Box<SliceHeader>]) -> SeriesSummary {
    let f = &v[0].fields;
    SeriesSummary {
        series_instance_uid: uid.to_string(),
        series_number: f.series_number.as_deref().and_then(|s| s.trim().parse().ok()),
        description: f.series_description.clone().unwrap_or_default(),
        modality: f.modality.clone().unwrap_or_default(),
        n_files: v.len(),
        size: [f.cols.unwrap_or(0) as usize, f.rows.unwrap_or(0) as usize],
    }
}

fn decimals(path: &Path, v: Option<&str>, name: &str, n: usize) -> Result<Vec<f64>, DicomError> {
    let v = v.ok_or_else(|| DicomError::missing(path, name))?;
    let d: Vec<f64> = v
        .split('\\')
        .map(|s| s.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| DicomError::format(path, format!("{name}: {v:?} is not {n} decimal numbers")))?;
    if d.len() != n || d.iter().any(|x| !x.is_finite()) {
        return Err(DicomError::format(path, format!("{name}: {v:?} is not {n} finite decimal numbers")));
    }
    Ok(d)
}

/// A rescale value: `Ok(None)` when missing or empty.
fn rescale_value(path: &Path, v: Option<&str>, tag: &str, slope: bool) -> Result<Option<f64>, DicomError> {
    let Some(v) = v.filter(|s| !s.trim().is_empty()) else { return Ok(None) };
    let bad = |why: &str| DicomError::BadRescale {
        path: path.to_path_buf(),
        tag: tag.to_string(),
        value: v.to_string(),
        why: why.to_string(),
    };
    // A multi-valued DS is malformed here (VM 1).
    let x: f64 = v.trim().parse().map_err(|_| bad("not a decimal number"))?;
    if !x.is_finite() {
        return Err(bad("not finite"));
    }
    if slope && x == 0.0 {
        return Err(bad("a slope of 0 maps every voxel to the intercept"));
    }
    Ok(Some(x))
}

/// Checks one slice's pixel attributes and rescale.
fn check_slice(h: Box<SliceHeader>) -> Result<Slice, DicomError> {
    let path = h.path.clone();
    let p = path.as_path();
    let f = &h.fields;
    if h.pixels == PixelLoc::None {
        return Err(DicomError::NoPixelData { path });
    }
    if let Some(fr) = &f.number_of_frames {
        if fr.trim().parse::<u32>() != Ok(1) {
            return Err(DicomError::unsupported(
                p,
                format!("multi-frame image (NumberOfFrames {fr}); only one frame per file"),
            ));
        }
    }
    let spp = f.samples_per_pixel.unwrap_or(1);
    if spp != 1 {
        return Err(DicomError::unsupported(p, format!("SamplesPerPixel {spp} (only grey-scale images)")));
    }
    if let Some(pi) = &f.photometric {
        // MONOCHROME1 inverts only the display; the modality LUT (HU) is the same.
        if pi != "MONOCHROME2" && pi != "MONOCHROME1" {
            return Err(DicomError::unsupported(
                p,
                format!("PhotometricInterpretation {pi} (only MONOCHROME1/2)"),
            ));
        }
    }
    let bits_allocated =
        f.bits_allocated.ok_or_else(|| DicomError::missing(p, "BitsAllocated (0028,0100)"))?;
    let bits_stored = f.bits_stored.unwrap_or(bits_allocated);
    let high_bit = f.high_bit.unwrap_or(bits_stored.saturating_sub(1));
    if !(bits_allocated == 8 || bits_allocated == 16)
        || bits_stored == 0
        || bits_stored > bits_allocated
        || high_bit + 1 < bits_stored
        || high_bit >= bits_allocated
    {
        return Err(DicomError::unsupported(
            p,
            format!("BitsAllocated {bits_allocated}, BitsStored {bits_stored}, HighBit {high_bit} (8 or 16 bits allocated, stored bits within them)"),
        ));
    }
    let signed = match f.pixel_representation {
        Some(0) => false,
        Some(1) => true,
        Some(x) => return Err(DicomError::format(p, format!("PixelRepresentation {x} (must be 0 or 1)"))),
        None => return Err(DicomError::missing(p, "PixelRepresentation (0028,0103)")),
    };
    let slope = rescale_value(p, f.rescale_slope.as_deref(), "RescaleSlope (0028,1053)", true)?;
    let intercept = rescale_value(p, f.rescale_intercept.as_deref(), "RescaleIntercept (0028,1052)", false)?;
    let modality = f.modality.as_deref().unwrap_or("");
    if (slope.is_none() || intercept.is_none()) && !(modality.is_empty() || modality == "CT") {
        let tag = if slope.is_none() { "RescaleSlope (0028,1053)" } else { "RescaleIntercept (0028,1052)" };
        return Err(DicomError::missing(
            p,
            &format!("{tag} (modality {modality}: stored values are not HU without it)"),
        ));
    }
    let ipp = decimals(p, f.ipp.as_deref(), "ImagePositionPatient (0020,0032)", 3)?;
    Ok(Slice {
        ipp: Vector3::new(ipp[0], ipp[1], ipp[2]),
        layout: PixelLayout {
            bits_allocated,
            bits_stored,
            high_bit,
            signed,
            slope: slope.unwrap_or(1.0),
            intercept: intercept.unwrap_or(0.0),
        },
        rescale_defaulted: slope.is_none() || intercept.is_none(),
        h,
    })
}

/// Reads one CT series from the folder `dir` (not recursive) into a volume of HU in patient LPS, with a
/// report of what was found and done. See the module documentation for the rules; every error names
/// the file (or the folder) and what is wrong.
pub fn read_dicom_series(
    dir: &Path,
    opts: &DicomReadOptions,
) -> Result<(Volume<i16>, DicomSeriesInfo), DicomError> {
    let files = list_files(dir)?;
    // Header pass: results in file order, so the first error reported does not depend on threads.
    let parsed: Vec<Result<Parsed, DicomError>> = files.par_iter().map(|f| header_of(f)).collect();
    let mut skipped = Vec::new();
    let (mut n_not_dicom, mut n_not_image) = (0, 0);
    let mut by_series: BTreeMap<String, Vec<Box<SliceHeader>>> = BTreeMap::new();
    for (f, p) in files.iter().zip(parsed) {
        match p? {
            Parsed::Image(h) => {
                by_series.entry(h.fields.series_uid.clone().unwrap_or_default()).or_default().push(h)
            }
            Parsed::NotImage(why) => {
                n_not_image += 1;
                skipped.push(format!("{}: {why}", f.display()));
            }
            Parsed::NotDicom => {
                n_not_dicom += 1;
                skipped.push(format!("{}: not DICOM (no \"DICM\" prefix)", f.display()));
            }
        }
    }
    let summaries: Vec<SeriesSummary> = by_series.iter().map(|(u, v)| summary(u, v)).collect();
    if by_series.is_empty() {
        return Err(DicomError::format(
            dir,
            format!(
                "no DICOM image in the folder ({} files: {n_not_dicom} not DICOM, {n_not_image} not images)",
                files.len()
            ),
        ));
    }
    let no_such = |wanted: String, why: &str| DicomError::NoSuchSeries {
        path: dir.to_path_buf(),
        wanted,
        why: why.to_string(),
        series: summaries.clone(),
    };
    let uid = match &opts.series {
        SeriesSelect::Only if by_series.len() == 1 => by_series.keys().next().cloned().unwrap_or_default(),
        SeriesSelect::Only => {
            return Err(DicomError::SeveralSeries { path: dir.to_path_buf(), series: summaries })
        }
        SeriesSelect::Uid(u) if by_series.contains_key(u) => u.clone(),
        SeriesSelect::Uid(u) => {
            let m: Vec<&String> = by_series.keys().filter(|k| k.starts_with(u.as_str())).collect();
            match m.len() {
                1 => m[0].clone(),
                0 => return Err(no_such(u.clone(), "no series UID starts with it")),
                _ => return Err(no_such(u.clone(), "several series UIDs start with it")),
            }
        }
        SeriesSelect::Number(n) => {
            let m: Vec<&SeriesSummary> = summaries.iter().filter(|s| s.series_number == Some(*n)).collect();
            match m.len() {
                1 => m[0].series_instance_uid.clone(),
                0 => return Err(no_such(format!("series number {n}"), "no series has this number")),
                _ => return Err(no_such(format!("series number {n}"), "several series have this number")),
            }
        }
    };
    let headers = by_series.remove(&uid).unwrap_or_default();
    let slices: Vec<Slice> = headers.into_iter().map(check_slice).collect::<Result<_, _>>()?;
    stack(dir, slices, uid, summaries, skipped, (n_not_dicom, n_not_image), opts)
}

fn fmt_vec(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join("\\")
}

fn stack(
    dir: &Path,
    slices: Vec<Slice>,
    uid: String,
    summaries: Vec<SeriesSummary>,
    skipped: Vec<String>,
    (n_not_dicom, n_not_image): (usize, usize),
    opts: &DicomReadOptions,
) -> Result<(Volume<i16>, DicomSeriesInfo), DicomError> {
    let first = &slices[0];
    let fp = first.h.path.as_path();
    let rows = first.h.fields.rows.ok_or_else(|| DicomError::missing(fp, "Rows (0028,0010)"))? as usize;
    let cols = first.h.fields.cols.ok_or_else(|| DicomError::missing(fp, "Columns (0028,0011)"))? as usize;
    if rows == 0 || cols == 0 {
        return Err(DicomError::format(fp, format!("image of {cols}×{rows} pixels")));
    }
    let iop = decimals(fp, first.h.fields.iop.as_deref(), "ImageOrientationPatient (0020,0037)", 6)?;
    let ps = decimals(fp, first.h.fields.pixel_spacing.as_deref(), "PixelSpacing (0028,0030)", 2)?;
    if ps.iter().any(|&s| s <= 0.0) {
        return Err(DicomError::format(fp, format!("PixelSpacing {} must be positive", fmt_vec(&ps))));
    }
    let inconsistent =
        |s: &Slice, field: &str, value: String, expected: String| DicomError::InconsistentSlice {
            path: s.h.path.clone(),
            field: field.to_string(),
            value,
            expected,
            reference: first.h.path.clone(),
        };
    for s in &slices[1..] {
        let p = s.h.path.as_path();
        let (r, c) = (s.h.fields.rows.unwrap_or(0) as usize, s.h.fields.cols.unwrap_or(0) as usize);
        if (r, c) != (rows, cols) {
            return Err(inconsistent(s, "Columns×Rows", format!("{c}×{r}"), format!("{cols}×{rows}")));
        }
        let o = decimals(p, s.h.fields.iop.as_deref(), "ImageOrientationPatient (0020,0037)", 6)?;
        if o.iter().zip(&iop).any(|(a, b)| (a - b).abs() > tol::DIRECTION_COSINE_EPS) {
            return Err(inconsistent(s, "ImageOrientationPatient", fmt_vec(&o), fmt_vec(&iop)));
        }
        let q = decimals(p, s.h.fields.pixel_spacing.as_deref(), "PixelSpacing (0028,0030)", 2)?;
        if q.iter().zip(&ps).any(|(a, b)| (a - b).abs() > tol::SLICE_SPACING_REL_TOL * b) {
            return Err(inconsistent(s, "PixelSpacing", fmt_vec(&q), fmt_vec(&ps)));
        }
    }
    let row0 = Vector3::new(iop[0], iop[1], iop[2]);
    let col0 = Vector3::new(iop[3], iop[4], iop[5]);
    if (row0.norm() - 1.0).abs() > tol::DIRECTION_COSINE_EPS
        || (col0.norm() - 1.0).abs() > tol::DIRECTION_COSINE_EPS
        || row0.dot(&col0).abs() > tol::DIRECTION_COSINE_EPS
    {
        return Err(DicomError::geometry(
            fp,
            format!("ImageOrientationPatient {} is not two perpendicular unit vectors", fmt_vec(&iop)),
        ));
    }
    let row = row0.normalize();
    let col = (col0 - row * row.dot(&col0)).normalize();
    let normal = row.cross(&col);
    let thickness = first.h.fields.slice_thickness.as_deref().and_then(|t| t.trim().parse::<f64>().ok());
    let gantry = first.h.fields.gantry_tilt.as_deref().and_then(|t| t.trim().parse::<f64>().ok());
    let placed: Vec<Placed> = slices.iter().map(|s| Placed { path: &s.h.path, ipp: s.ipp }).collect();
    let plan = dicom_geometry::plan(
        dir,
        &placed,
        row,
        col,
        ps[0].min(ps[1]),
        thickness,
        gantry,
        opts.spacing,
        opts.tilt,
    )?;
    drop(placed);

    // Pixel pass.
    let plane = rows * cols;
    let n = slices.len();
    let mut data = vec![0i16; plane * n];
    let mut hashes = vec![[0u8; 32]; n];
    let hash = opts.hash == InputHash::Sha256;
    let results: Vec<Result<usize, DicomError>> = data
        .par_chunks_mut(plane)
        .zip(hashes.par_iter_mut())
        .zip(plan.order.par_iter())
        .map_init(Vec::new, |buf, ((out, hsh), &i)| {
            let s = &slices[i];
            load_slice(&s.h, &s.layout, rows, cols, out, buf, hash.then_some(hsh))
        })
        .collect();
    let mut n_clamped = 0;
    for r in results {
        n_clamped += r?;
    }
    let data = if plan.resample {
        dicom_geometry::resample(&data, cols, rows, [ps[1], ps[0]], &plan, opts.pad_hu)
    } else {
        data
    };
    let nk = plan.sources.len();
    let direction = Matrix3::from_columns(&[row, col, normal]);
    let origin = Point3::from(slices[plan.order[0]].ipp);
    let vol = Volume::from_data([cols, rows, nk], [ps[1], ps[0], plan.step_mm], origin, direction, data)
        .map_err(|e| DicomError::geometry(dir, e.to_string()))?;

    let sorted: Vec<&Slice> = plan.order.iter().map(|&i| &slices[i]).collect();
    let mut ts: Vec<String> = sorted
        .iter()
        .map(|s| if s.h.has_meta { s.h.ts_uid.clone() } else { "none (no meta header)".into() })
        .collect();
    ts.sort();
    ts.dedup();
    let l0 = sorted[0].layout;
    let f0 = &sorted[0].h.fields;
    let info = DicomSeriesInfo {
        series_number: f0.series_number.as_deref().and_then(|s| s.trim().parse().ok()),
        series_description: f0.series_description.clone().unwrap_or_default(),
        modality: f0.modality.clone().unwrap_or_default(),
        series_instance_uid: uid,
        n_slices: n,
        dims: vol.dims(),
        series_in_folder: summaries,
        skipped,
        n_not_dicom,
        n_not_image,
        transfer_syntaxes: ts,
        slice_spacing_mm: plan.step_mm,
        slice_thickness_mm: thickness,
        spacing: plan.spacing,
        tilt: plan.tilt,
        rescale: [l0.slope, l0.intercept],
        rescale_varies: sorted
            .iter()
            .any(|s| s.layout.slope != l0.slope || s.layout.intercept != l0.intercept),
        n_rescale_defaulted: sorted.iter().filter(|s| s.rescale_defaulted).count(),
        n_clamped,
        files: sorted.iter().map(|s| s.h.path.clone()).collect(),
        file_sha256: if hash { hashes.iter().map(|h| hex(h)).collect() } else { Vec::new() },
    };
    Ok((vol, info))
}

/// Lower-case hex of a digest.
pub(crate) fn hex(d: &[u8]) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}
