//! A minimal reader for a folder of uncompressed CT slices, after DICOM PS3.10 (file format) and PS3.5
//! (implicit and explicit VR little endian, sequences of undefined length), with the geometry of PS3.3
//! C.7.6.2 (image plane module): ImagePositionPatient, ImageOrientationPatient and PixelSpacing in
//! patient LPS mm.
//!
//! Slices are grouped by SeriesInstanceUID (several series are an error that lists them, unless one
//! is chosen), sorted along the slice normal `row × column`, and stacked into a volume whose k axis is
//! that normal; the spacing between slices comes from the positions (checked to be uniform), not from
//! SliceThickness. Stored values are masked to BitsStored, sign-extended when PixelRepresentation is 1,
//! and rescaled to HU by RescaleSlope and RescaleIntercept (rounded, clamped to `i16`).
//!
//! Compressed transfer syntaxes, multi-frame images and colour images are refused with an error naming
//! the file; files that are not DICOM at all (no "DICM" and no plausible dataset) or hold no pixel data
//! (structure sets, DICOMDIR) are skipped and listed in the report.

use crate::dicom_write::{EXPLICIT_VR_LE, IMPLICIT_VR_LE};
use crate::DicomError;
use jawcad_core::{tol, Matrix3, Point3, Vector3};
use jawcad_volume::Volume;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Options of [`read_dicom_series`].
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DicomReadOptions {
    /// Which SeriesInstanceUID to read when the folder holds several (`None`: the folder must hold one).
    pub series_uid: Option<String>,
}

/// What [`read_dicom_series`] found.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DicomSeriesInfo {
    /// The series read.
    pub series_instance_uid: String,
    /// Slices stacked.
    pub n_slices: usize,
    /// Files skipped as not DICOM images, with the reason.
    pub skipped: Vec<String>,
    /// Transfer syntaxes seen (`"none (no meta header)"` for bare implicit-VR datasets).
    pub transfer_syntaxes: Vec<String>,
    /// Spacing between slice positions (mm).
    pub slice_spacing_mm: f64,
    /// SliceThickness of the first slice, when given (mm).
    pub slice_thickness_mm: Option<f64>,
    /// RescaleSlope and RescaleIntercept of the first slice.
    pub rescale: [f64; 2],
    /// Voxels whose HU fell outside `i16` and were clamped.
    pub n_clamped: usize,
}

const TAG_PIXEL_DATA: u32 = 0x7FE0_0010;

/// Header fields of one slice and its raw pixel bytes.
struct Slice {
    path: PathBuf,
    series: String,
    ts: String,
    rows: usize,
    cols: usize,
    bits_stored: u16,
    signed: bool,
    slope: f64,
    intercept: f64,
    ipp: Vector3,
    iop: [f64; 6],
    pixel_spacing: [f64; 2],
    thickness: Option<f64>,
    pixels: Vec<u8>,
}

/// Explicit-VR element types with a 2-byte reserved field and a 4-byte length.
fn long_vr(vr: &[u8]) -> bool {
    matches!(
        vr,
        b"OB" | b"OW" | b"OF" | b"OD" | b"OL" | b"OV" | b"SQ" | b"UT" | b"UN" | b"UC" | b"UR" | b"SV" | b"UV"
    )
}

struct Parser<'a> {
    b: &'a [u8],
    pos: usize,
    explicit: bool,
    path: &'a Path,
}

impl Parser<'_> {
    fn err(&self, what: impl std::fmt::Display) -> DicomError {
        DicomError::format(self.path, format!("at byte {}: {what}", self.pos))
    }
    fn u16(&self, at: usize) -> Result<u16, DicomError> {
        self.b.get(at..at + 2).map(|s| u16::from_le_bytes([s[0], s[1]])).ok_or_else(|| self.err("truncated"))
    }
    fn u32(&self, at: usize) -> Result<u32, DicomError> {
        self.b
            .get(at..at + 4)
            .map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
            .ok_or_else(|| self.err("truncated"))
    }

    /// Reads one element header: (tag, length), leaving `pos` at the value.
    fn header(&mut self) -> Result<(u32, u32), DicomError> {
        let tag = ((self.u16(self.pos)? as u32) << 16) | self.u16(self.pos + 2)? as u32;
        // Items and delimiters have no VR in either encoding.
        if tag >> 16 == 0xFFFE || !self.explicit {
            let len = self.u32(self.pos + 4)?;
            self.pos += 8;
            return Ok((tag, len));
        }
        let vr = self.b.get(self.pos + 4..self.pos + 6).ok_or_else(|| self.err("truncated"))?;
        if long_vr(vr) {
            let len = self.u32(self.pos + 8)?;
            self.pos += 12;
            Ok((tag, len))
        } else {
            let len = self.u16(self.pos + 6)? as u32;
            self.pos += 8;
            Ok((tag, len))
        }
    }

    /// Skips a value of defined length.
    fn skip(&mut self, len: u32) -> Result<(), DicomError> {
        let end = self.pos.checked_add(len as usize).filter(|&e| e <= self.b.len());
        match end {
            Some(e) => {
                self.pos = e;
                Ok(())
            }
            None => Err(self.err(format!(
                "element of {len} bytes runs past the end of the file ({} bytes)",
                self.b.len()
            ))),
        }
    }

    /// Skips a sequence of undefined length (items until the sequence delimiter).
    fn skip_undefined_sequence(&mut self, depth: usize) -> Result<(), DicomError> {
        if depth > 64 {
            return Err(self.err("sequences nested more than 64 deep"));
        }
        loop {
            let (tag, len) = self.header()?;
            match tag {
                0xFFFE_E0DD => return Ok(()),
                0xFFFE_E000 if len == u32::MAX => loop {
                    let (t, l) = self.header()?;
                    if t == 0xFFFE_E00D {
                        break;
                    }
                    if l == u32::MAX {
                        self.skip_undefined_sequence(depth + 1)?;
                    } else {
                        self.skip(l)?;
                    }
                },
                0xFFFE_E000 => self.skip(len)?,
                other => {
                    return Err(self.err(format!(
                        "unexpected tag ({:04X},{:04X}) in a sequence",
                        other >> 16,
                        other & 0xFFFF
                    )))
                }
            }
        }
    }
}

fn text(v: &[u8]) -> String {
    String::from_utf8_lossy(v).trim_matches(|c: char| c == ' ' || c == '\0').to_string()
}

fn decimals(v: &[u8], path: &Path, name: &str) -> Result<Vec<f64>, DicomError> {
    text(v)
        .split('\\')
        .map(|s| {
            s.trim()
                .parse::<f64>()
                .map_err(|_| DicomError::format(path, format!("{name}: bad decimal {s:?}")))
        })
        .collect()
}

/// Parses one file; `Ok(Err(reason))` when it is not a DICOM image.
fn parse_slice(path: &Path, b: &[u8]) -> Result<Result<Slice, String>, DicomError> {
    let (pos, ts) = if b.len() >= 132 && &b[128..132] == b"DICM" {
        let mut p = Parser { b, pos: 132, explicit: true, path };
        let mut ts = None;
        while p.pos + 8 <= b.len() && p.u16(p.pos)? == 0x0002 {
            let (tag, len) = p.header()?;
            let start = p.pos;
            p.skip(len)?;
            if tag == 0x0002_0010 {
                ts = Some(text(&b[start..p.pos]));
            }
        }
        let Some(ts) = ts else {
            return Err(DicomError::format(path, "file meta information has no TransferSyntaxUID"));
        };
        (p.pos, ts)
    } else {
        // No preamble: a bare dataset (old ACR-NEMA style), implicit VR little endian when plausible.
        let plausible = b.len() >= 8 && matches!(u16::from_le_bytes([b[0], b[1]]), 0x0002 | 0x0008);
        if !plausible {
            return Ok(Err("not DICOM (no \"DICM\" prefix)".into()));
        }
        let explicit = b[4].is_ascii_uppercase() && b[5].is_ascii_uppercase();
        (0, if explicit { EXPLICIT_VR_LE.to_string() } else { IMPLICIT_VR_LE.to_string() })
    };
    let explicit = match ts.as_str() {
        IMPLICIT_VR_LE => false,
        EXPLICIT_VR_LE => true,
        other => {
            return Err(DicomError::unsupported(
                path,
                format!("transfer syntax {other} (only uncompressed little endian, 1.2.840.10008.1.2 and .1.2.1, are read here)"),
            ))
        }
    };
    let mut p = Parser { b, pos, explicit, path };
    let mut fields: BTreeMap<u32, (usize, usize)> = BTreeMap::new();
    let mut pixel = None;
    while p.pos + 8 <= b.len() {
        let (tag, len) = p.header()?;
        if len == u32::MAX {
            if tag == TAG_PIXEL_DATA {
                return Err(DicomError::unsupported(path, "encapsulated (compressed) pixel data"));
            }
            p.skip_undefined_sequence(0)?;
            continue;
        }
        let start = p.pos;
        p.skip(len)?;
        if tag == TAG_PIXEL_DATA {
            pixel = Some((start, len as usize));
            break;
        }
        fields.insert(tag, (start, len as usize));
    }
    let Some((px_start, px_len)) = pixel else { return Ok(Err("no pixel data".into())) };
    let get = |tag: u32| fields.get(&tag).map(|&(s, l)| &b[s..s + l]);
    let us = |tag: u32, name: &str| -> Result<u16, DicomError> {
        match get(tag) {
            Some(v) if v.len() >= 2 => Ok(u16::from_le_bytes([v[0], v[1]])),
            _ => Err(DicomError::format(path, format!("missing {name}"))),
        }
    };
    let ds_field = |tag: u32, name: &str, n: usize| -> Result<Vec<f64>, DicomError> {
        let v = get(tag).ok_or_else(|| DicomError::format(path, format!("missing {name}")))?;
        let d = decimals(v, path, name)?;
        if d.len() != n || d.iter().any(|x| !x.is_finite()) {
            return Err(DicomError::format(
                path,
                format!("{name} has {} values, needs {n} finite ones", d.len()),
            ));
        }
        Ok(d)
    };
    if let Some(v) = get(0x0028_0008) {
        let frames = text(v);
        if frames.parse::<u32>() != Ok(1) {
            return Err(DicomError::unsupported(
                path,
                format!("multi-frame image (NumberOfFrames {frames})"),
            ));
        }
    }
    let spp = get(0x0028_0002)
        .map(|v| if v.len() >= 2 { u16::from_le_bytes([v[0], v[1]]) } else { 1 })
        .unwrap_or(1);
    if spp != 1 {
        return Err(DicomError::unsupported(path, format!("SamplesPerPixel {spp} (only grey-scale CT)")));
    }
    if let Some(v) = get(0x0028_0004) {
        let pi = text(v);
        if pi != "MONOCHROME2" {
            return Err(DicomError::unsupported(
                path,
                format!("PhotometricInterpretation {pi} (only MONOCHROME2)"),
            ));
        }
    }
    let rows = us(0x0028_0010, "Rows")? as usize;
    let cols = us(0x0028_0011, "Columns")? as usize;
    let bits_allocated = us(0x0028_0100, "BitsAllocated")?;
    let bits_stored = get(0x0028_0101).map_or(Ok(bits_allocated), |_| us(0x0028_0101, "BitsStored"))?;
    let signed = us(0x0028_0103, "PixelRepresentation")? == 1;
    if bits_allocated != 16 || bits_stored == 0 || bits_stored > 16 {
        return Err(DicomError::unsupported(
            path,
            format!("BitsAllocated {bits_allocated}, BitsStored {bits_stored} (only 16-bit pixels)"),
        ));
    }
    let need = rows * cols * 2;
    if rows == 0 || cols == 0 || px_len < need {
        return Err(DicomError::format(
            path,
            format!("PixelData has {px_len} bytes, {rows}×{cols} 16-bit pixels need {need}"),
        ));
    }
    let slope = if get(0x0028_1053).is_some() { ds_field(0x0028_1053, "RescaleSlope", 1)?[0] } else { 1.0 };
    let intercept =
        if get(0x0028_1052).is_some() { ds_field(0x0028_1052, "RescaleIntercept", 1)?[0] } else { 0.0 };
    let ipp = ds_field(0x0020_0032, "ImagePositionPatient", 3)?;
    let iop = ds_field(0x0020_0037, "ImageOrientationPatient", 6)?;
    let ps = ds_field(0x0028_0030, "PixelSpacing", 2)?;
    if ps.iter().any(|&s| s <= 0.0) {
        return Err(DicomError::format(path, format!("PixelSpacing {ps:?} must be positive")));
    }
    let thickness = get(0x0018_0050).and_then(|v| text(v).parse::<f64>().ok());
    Ok(Ok(Slice {
        path: path.to_path_buf(),
        series: get(0x0020_000E).map(text).unwrap_or_default(),
        ts: if b.len() >= 132 && &b[128..132] == b"DICM" { ts } else { "none (no meta header)".into() },
        rows,
        cols,
        bits_stored,
        signed,
        slope,
        intercept,
        ipp: Vector3::new(ipp[0], ipp[1], ipp[2]),
        iop: [iop[0], iop[1], iop[2], iop[3], iop[4], iop[5]],
        pixel_spacing: [ps[0], ps[1]],
        thickness,
        pixels: b[px_start..px_start + need].to_vec(),
    }))
}

/// Reads the CT series in folder `dir` (not recursive) into a volume of HU in patient LPS, with what
/// was found. Errors name the file or folder: unreadable files, compressed or big-endian transfer
/// syntaxes, several series without a choice, slices whose size, orientation or pixel spacing differ,
/// duplicate positions, uneven spacing (a missing slice) or slices not stacked along their normal.
pub fn read_dicom_series(
    dir: &Path,
    opts: &DicomReadOptions,
) -> Result<(Volume<i16>, DicomSeriesInfo), DicomError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| DicomError::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    let mut skipped = Vec::new();
    let mut slices = Vec::new();
    for f in &files {
        let bytes = std::fs::read(f).map_err(|e| DicomError::io(f, e))?;
        match parse_slice(f, &bytes)? {
            Ok(s) => slices.push(s),
            Err(why) => skipped.push(format!("{}: {why}", f.display())),
        }
    }
    let mut by_series: BTreeMap<String, Vec<Slice>> = BTreeMap::new();
    for s in slices {
        by_series.entry(s.series.clone()).or_default().push(s);
    }
    let slices = match (&opts.series_uid, by_series.len()) {
        (_, 0) => {
            return Err(DicomError::format(
                dir,
                format!("no DICOM image in the folder ({} files)", files.len()),
            ))
        }
        (Some(uid), _) => by_series.remove(uid).ok_or_else(|| {
            let list: Vec<String> =
                by_series.iter().map(|(u, v)| format!("{u} ({} files)", v.len())).collect();
            DicomError::format(dir, format!("no series {uid}; the folder holds: {}", list.join("; ")))
        })?,
        (None, 1) => by_series.into_values().next().unwrap_or_default(),
        (None, _) => {
            return Err(DicomError::SeveralSeries {
                path: dir.to_path_buf(),
                series: by_series.iter().map(|(u, v)| format!("{u} ({} files)", v.len())).collect(),
            })
        }
    };
    stack(dir, slices, skipped)
}

fn stack(
    dir: &Path,
    mut slices: Vec<Slice>,
    skipped: Vec<String>,
) -> Result<(Volume<i16>, DicomSeriesInfo), DicomError> {
    let first = &slices[0];
    let (rows, cols, iop, ps) = (first.rows, first.cols, first.iop, first.pixel_spacing);
    for s in &slices[1..] {
        if (s.rows, s.cols) != (rows, cols) {
            return Err(DicomError::geometry(
                &s.path,
                format!("{}×{} pixels, the first slice has {}×{}", s.cols, s.rows, cols, rows),
            ));
        }
        if s.iop.iter().zip(&iop).any(|(a, b)| (a - b).abs() > tol::DIRECTION_COSINE_EPS) {
            return Err(DicomError::geometry(
                &s.path,
                format!("ImageOrientationPatient {:?} differs from the first slice's {iop:?}", s.iop),
            ));
        }
        if s.pixel_spacing.iter().zip(&ps).any(|(a, b)| (a - b).abs() > tol::SLICE_SPACING_REL_TOL * b) {
            return Err(DicomError::geometry(
                &s.path,
                format!("PixelSpacing {:?} differs from the first slice's {ps:?}", s.pixel_spacing),
            ));
        }
    }
    let row0 = Vector3::new(iop[0], iop[1], iop[2]);
    let col0 = Vector3::new(iop[3], iop[4], iop[5]);
    if (row0.norm() - 1.0).abs() > tol::DIRECTION_COSINE_EPS
        || (col0.norm() - 1.0).abs() > tol::DIRECTION_COSINE_EPS
        || row0.dot(&col0).abs() > tol::DIRECTION_COSINE_EPS
    {
        return Err(DicomError::geometry(
            &first.path,
            format!("ImageOrientationPatient {iop:?} is not two perpendicular unit vectors"),
        ));
    }
    let row = row0.normalize();
    let col = (col0 - row * row.dot(&col0)).normalize();
    let normal = row.cross(&col);
    slices
        .sort_by(|a, b| a.ipp.dot(&normal).total_cmp(&b.ipp.dot(&normal)).then_with(|| a.path.cmp(&b.path)));
    let d: Vec<f64> = slices.iter().map(|s| s.ipp.dot(&normal)).collect();
    let n = slices.len();
    let spacing_k = if n > 1 {
        (d[n - 1] - d[0]) / (n - 1) as f64
    } else {
        slices[0].thickness.filter(|t| *t > 0.0).unwrap_or(1.0)
    };
    for w in 0..n.saturating_sub(1) {
        let gap = d[w + 1] - d[w];
        if gap <= 0.0 || (gap - spacing_k).abs() > tol::SLICE_SPACING_REL_TOL * spacing_k {
            return Err(DicomError::geometry(
                dir,
                format!(
                    "uneven slice positions: {} and {} are {gap:.4} mm apart, the mean spacing is {spacing_k:.4} mm (missing or duplicate slice?)",
                    slices[w].path.display(),
                    slices[w + 1].path.display()
                ),
            ));
        }
    }
    for s in &slices[1..] {
        let off = s.ipp - slices[0].ipp;
        let lateral = (off - normal * off.dot(&normal)).norm();
        if lateral > tol::SLICE_SPACING_REL_TOL * spacing_k.max(ps[0]) {
            return Err(DicomError::unsupported(
                &s.path,
                format!("slices shifted {lateral:.3} mm sideways from the slice normal (gantry tilt); resample first"),
            ));
        }
    }
    let plane = rows * cols;
    let mut data = vec![0i16; plane * n];
    let mut n_clamped = 0usize;
    for (k, s) in slices.iter().enumerate() {
        let mask: u32 = if s.bits_stored >= 16 { 0xFFFF } else { (1u32 << s.bits_stored) - 1 };
        let sign_bit = 1u32 << (s.bits_stored - 1);
        let identity = s.slope == 1.0 && s.intercept.fract() == 0.0;
        for (o, c) in data[k * plane..(k + 1) * plane].iter_mut().zip(s.pixels.chunks_exact(2)) {
            let raw = u16::from_le_bytes([c[0], c[1]]) as u32 & mask;
            let stored =
                if s.signed && raw & sign_bit != 0 { raw as i64 - (mask as i64 + 1) } else { raw as i64 };
            let hu = if identity {
                (stored + s.intercept as i64) as f64
            } else {
                (stored as f64 * s.slope + s.intercept).round()
            };
            *o = if hu < i16::MIN as f64 || hu > i16::MAX as f64 {
                n_clamped += 1;
                hu.clamp(i16::MIN as f64, i16::MAX as f64) as i16
            } else {
                hu as i16
            };
        }
    }
    let direction = Matrix3::from_columns(&[row, col, normal]);
    let origin = Point3::from(slices[0].ipp);
    let vol = Volume::from_data([cols, rows, n], [ps[1], ps[0], spacing_k], origin, direction, data)
        .map_err(|e| DicomError::geometry(dir, e.to_string()))?;
    let mut ts: Vec<String> = slices.iter().map(|s| s.ts.clone()).collect();
    ts.sort();
    ts.dedup();
    let info = DicomSeriesInfo {
        series_instance_uid: slices[0].series.clone(),
        n_slices: n,
        skipped,
        transfer_syntaxes: ts,
        slice_spacing_mm: spacing_k,
        slice_thickness_mm: slices[0].thickness,
        rescale: [slices[0].slope, slices[0].intercept],
        n_clamped,
    };
    Ok((vol, info))
}
