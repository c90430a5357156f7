//! Writing a CT volume as a DICOM series, after DICOM PS3.10 (file format: preamble, "DICM", file meta
//! information), PS3.5 (explicit VR little endian encoding, value padding) and PS3.3 A.3 (the CT Image
//! IOD: patient, study, series, frame of reference, image plane, image pixel and CT image modules).
//!
//! One file per k slice, `IM0001.dcm`, `IM0002.dcm`, ..., in the order of the volume's k axis.
//! Geometry (patient LPS, as DICOM is): ImageOrientationPatient is the i axis (row direction) then the j
//! axis (column direction); ImagePositionPatient of slice k is `origin + k·spacing[2]·direction_k`;
//! PixelSpacing is `spacing[1] \ spacing[0]` (between rows, then between columns); SliceThickness and
//! SpacingBetweenSlices are `spacing[2]`; SliceLocation is the position along `row × column`.
//!
//! No real patient data is ever written: the patient is "PHANTOM^JAW", id "PHANTOM", no dates. UIDs are
//! `2.25.<decimal>` with the decimal from a SHA-256 of the volume (geometry and voxels), so the same
//! volume always gives byte-identical files. The series is written into a sibling folder
//! `DIR.tmp-<pid>` and renamed to `DIR` at the end, so a failed run leaves no half series.

use crate::DicomError;
use jawcad_core::Vector3;
use jawcad_volume::Volume;
use sha2::{Digest, Sha256};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Transfer syntax written: explicit VR little endian.
pub const EXPLICIT_VR_LE: &str = "1.2.840.10008.1.2.1";
/// Implicit VR little endian (read only).
pub const IMPLICIT_VR_LE: &str = "1.2.840.10008.1.2";
/// SOP class: CT Image Storage.
pub const CT_IMAGE_STORAGE: &str = "1.2.840.10008.5.1.4.1.1.2";
/// Implementation class UID of jawcad's writer (under the UUID-derived root 2.25).
const IMPLEMENTATION_UID: &str = "2.25.157298541233017460285617307593526488315";

/// How HU are stored in the 16-bit pixels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum PixelEncoding {
    /// Signed (PixelRepresentation 1), stored value = HU, RescaleIntercept 0.
    #[default]
    Signed,
    /// Unsigned (PixelRepresentation 0), stored value = HU + 1024, RescaleIntercept −1024, as many
    /// scanners write. HU below −1024 are clamped to −1024 (counted in the report).
    UnsignedOffset1024,
}

/// Options of [`write_dicom_series`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DicomWriteOptions {
    /// Pixel encoding.
    pub pixel: PixelEncoding,
    /// Default display window centre (HU).
    pub window_center_hu: f64,
    /// Default display window width (HU).
    pub window_width_hu: f64,
    /// SeriesDescription (0008,103E), at most 64 characters.
    pub series_description: String,
}

impl Default for DicomWriteOptions {
    /// A bone window (centre 400 HU, width 1800 HU) and a signed encoding.
    fn default() -> Self {
        DicomWriteOptions {
            pixel: PixelEncoding::Signed,
            window_center_hu: 400.0,
            window_width_hu: 1800.0,
            series_description: "jawcad phantom CT".into(),
        }
    }
}

/// What [`write_dicom_series`] wrote.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DicomWriteReport {
    /// The series folder.
    pub dir: PathBuf,
    /// Number of files (slices).
    pub n_files: usize,
    /// StudyInstanceUID.
    pub study_instance_uid: String,
    /// SeriesInstanceUID.
    pub series_instance_uid: String,
    /// Voxels clamped to the encoding's range.
    pub n_clamped: usize,
}

/// Formats a decimal string (DS) of at most 16 characters, as short as round-trips where possible.
pub(crate) fn ds(x: f64) -> String {
    let x = if x == 0.0 { 0.0 } else { x }; // no "-0"
    let s = format!("{x}");
    if s.len() <= 16 {
        return s;
    }
    for p in (0..=15).rev() {
        let s = format!("{x:.p$}");
        let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
        if s.len() <= 16 {
            return s;
        }
    }
    format!("{x:.6e}")
}

/// A 128-bit number from a hash, as a `2.25.` UID.
fn uid(content: &[u8; 32], what: &str, n: u32) -> String {
    let mut h = Sha256::new();
    h.update(content);
    h.update(what.as_bytes());
    h.update(n.to_le_bytes());
    let d = h.finalize();
    let mut b = [0u8; 16];
    b.copy_from_slice(&d[..16]);
    // A version-4-like layout keeps the value in the UUID space that the 2.25 root is defined for.
    b[6] = (b[6] & 0x0f) | 0x40;
    b[8] = (b[8] & 0x3f) | 0x80;
    format!("2.25.{}", u128::from_be_bytes(b))
}

/// The SHA-256 of a volume's geometry and voxels.
fn content_hash(vol: &Volume<i16>) -> [u8; 32] {
    let mut h = Sha256::new();
    for d in vol.dims() {
        h.update((d as u64).to_le_bytes());
    }
    for s in vol.spacing() {
        h.update(s.to_le_bytes());
    }
    for o in vol.origin().iter() {
        h.update(o.to_le_bytes());
    }
    for x in vol.direction().iter() {
        h.update(x.to_le_bytes());
    }
    let mut buf = Vec::with_capacity(vol.len() * 2);
    for v in vol.data() {
        buf.extend_from_slice(&v.to_le_bytes());
    }
    h.update(&buf);
    h.finalize().into()
}

/// An explicit-VR little-endian element writer.
struct Ds {
    b: Vec<u8>,
}

impl Ds {
    fn elem(&mut self, group: u16, element: u16, vr: &[u8; 2], value: &[u8]) {
        let pad = match vr {
            b"UI" | b"OB" => 0u8,
            b"OW" | b"US" | b"UL" | b"SS" | b"SL" | b"FL" | b"FD" => 0,
            _ => b' ',
        };
        let len = value.len() + value.len() % 2;
        self.b.extend_from_slice(&group.to_le_bytes());
        self.b.extend_from_slice(&element.to_le_bytes());
        self.b.extend_from_slice(vr);
        if matches!(vr, b"OB" | b"OW" | b"OF" | b"SQ" | b"UT" | b"UN") {
            self.b.extend_from_slice(&[0, 0]);
            self.b.extend_from_slice(&(len as u32).to_le_bytes());
        } else {
            self.b.extend_from_slice(&(len as u16).to_le_bytes());
        }
        self.b.extend_from_slice(value);
        if value.len() % 2 == 1 {
            self.b.push(pad);
        }
    }
    fn str(&mut self, g: u16, e: u16, vr: &[u8; 2], s: &str) {
        self.elem(g, e, vr, s.as_bytes());
    }
    fn us(&mut self, g: u16, e: u16, v: u16) {
        self.elem(g, e, b"US", &v.to_le_bytes());
    }
}

/// One slice file's bytes. `ids` = (study, series, frame of reference, SOP instance).
#[allow(clippy::too_many_arguments)]
fn slice_file(
    vol: &Volume<i16>,
    k: usize,
    opts: &DicomWriteOptions,
    ids: [&str; 4],
    pixels: &[u8],
) -> Vec<u8> {
    let [study, series, frame, sop] = ids;
    let dims = vol.dims();
    let s = vol.spacing();
    let d = vol.direction();
    let row = d.column(0).into_owned();
    let col = d.column(1).into_owned();
    let normal: Vector3 = row.cross(&col);
    let pos = vol.index_to_lps([0.0, 0.0, k as f64]);
    let (pixrep, intercept) = match opts.pixel {
        PixelEncoding::Signed => (1u16, 0.0),
        PixelEncoding::UnsignedOffset1024 => (0u16, -1024.0),
    };
    let desc: String = opts.series_description.chars().take(64).collect();

    let mut ds_ = Ds { b: Vec::with_capacity(pixels.len() + 2048) };
    let x = &mut ds_;
    x.str(0x0008, 0x0008, b"CS", "DERIVED\\SECONDARY\\AXIAL");
    x.str(0x0008, 0x0016, b"UI", CT_IMAGE_STORAGE);
    x.str(0x0008, 0x0018, b"UI", sop);
    x.str(0x0008, 0x0020, b"DA", "");
    x.str(0x0008, 0x0030, b"TM", "");
    x.str(0x0008, 0x0050, b"SH", "");
    x.str(0x0008, 0x0060, b"CS", "CT");
    x.str(0x0008, 0x0070, b"LO", "jawcad");
    x.str(0x0008, 0x0090, b"PN", "");
    x.str(0x0008, 0x103E, b"LO", &desc);
    x.str(0x0010, 0x0010, b"PN", "PHANTOM^JAW");
    x.str(0x0010, 0x0020, b"LO", "PHANTOM");
    x.str(0x0010, 0x0030, b"DA", "");
    x.str(0x0010, 0x0040, b"CS", "O");
    x.str(0x0018, 0x0050, b"DS", &ds(s[2]));
    x.str(0x0018, 0x0088, b"DS", &ds(s[2]));
    x.str(0x0018, 0x1020, b"LO", &format!("jawcad {}", jawcad_core::VERSION));
    x.str(0x0020, 0x000D, b"UI", study);
    x.str(0x0020, 0x000E, b"UI", series);
    x.str(0x0020, 0x0010, b"SH", "1");
    x.str(0x0020, 0x0011, b"IS", "1");
    x.str(0x0020, 0x0013, b"IS", &(k + 1).to_string());
    x.str(0x0020, 0x0032, b"DS", &format!("{}\\{}\\{}", ds(pos.x), ds(pos.y), ds(pos.z)));
    x.str(
        0x0020,
        0x0037,
        b"DS",
        &format!("{}\\{}\\{}\\{}\\{}\\{}", ds(row.x), ds(row.y), ds(row.z), ds(col.x), ds(col.y), ds(col.z)),
    );
    x.str(0x0020, 0x0052, b"UI", frame);
    x.str(0x0020, 0x1040, b"LO", "");
    x.str(0x0020, 0x1041, b"DS", &ds(pos.coords.dot(&normal)));
    x.us(0x0028, 0x0002, 1);
    x.str(0x0028, 0x0004, b"CS", "MONOCHROME2");
    x.us(0x0028, 0x0010, dims[1] as u16);
    x.us(0x0028, 0x0011, dims[0] as u16);
    x.str(0x0028, 0x0030, b"DS", &format!("{}\\{}", ds(s[1]), ds(s[0])));
    x.us(0x0028, 0x0100, 16);
    x.us(0x0028, 0x0101, 16);
    x.us(0x0028, 0x0102, 15);
    x.us(0x0028, 0x0103, pixrep);
    x.str(0x0028, 0x1050, b"DS", &ds(opts.window_center_hu));
    x.str(0x0028, 0x1051, b"DS", &ds(opts.window_width_hu));
    x.str(0x0028, 0x1052, b"DS", &ds(intercept));
    x.str(0x0028, 0x1053, b"DS", "1");
    x.str(0x0028, 0x1054, b"LO", "HU");
    x.elem(0x7FE0, 0x0010, b"OW", pixels);
    let dataset = ds_.b;

    let mut meta = Ds { b: Vec::with_capacity(256) };
    meta.elem(0x0002, 0x0001, b"OB", &[0, 1]);
    meta.str(0x0002, 0x0002, b"UI", CT_IMAGE_STORAGE);
    meta.str(0x0002, 0x0003, b"UI", sop);
    meta.str(0x0002, 0x0010, b"UI", EXPLICIT_VR_LE);
    meta.str(0x0002, 0x0012, b"UI", IMPLEMENTATION_UID);
    meta.str(0x0002, 0x0013, b"SH", "JAWCAD");
    let mut out = Vec::with_capacity(132 + 12 + meta.b.len() + dataset.len());
    out.extend_from_slice(&[0u8; 128]);
    out.extend_from_slice(b"DICM");
    let mut gl = Ds { b: Vec::with_capacity(12) };
    gl.elem(0x0002, 0x0000, b"UL", &(meta.b.len() as u32).to_le_bytes());
    out.extend_from_slice(&gl.b);
    out.extend_from_slice(&meta.b);
    out.extend_from_slice(&dataset);
    out
}

/// Writes `vol` (HU, patient LPS) as a CT series into the folder `dir`, one explicit-VR little-endian
/// file per k slice. `dir` must not exist or be empty. Atomic: the files go into `DIR.tmp-<pid>` first,
/// each synced, and the folder is renamed to `dir` when all are written; on failure the temporary
/// folder is removed. Deterministic: the same volume and options give byte-identical files.
pub fn write_dicom_series(
    dir: &Path,
    vol: &Volume<i16>,
    opts: &DicomWriteOptions,
) -> Result<DicomWriteReport, DicomError> {
    let dims = vol.dims();
    if dims[0] > u16::MAX as usize || dims[1] > u16::MAX as usize {
        return Err(DicomError::Unwritable {
            path: dir.to_path_buf(),
            what: format!("slice {}×{} exceeds 65535", dims[0], dims[1]),
        });
    }
    if dims[2] > 9999 {
        return Err(DicomError::Unwritable {
            path: dir.to_path_buf(),
            what: format!("{} slices exceed the IM0001–IM9999 naming", dims[2]),
        });
    }
    if dir.exists() {
        let mut rd = std::fs::read_dir(dir).map_err(|e| DicomError::io(dir, e))?;
        if rd.next().is_some() {
            return Err(DicomError::OutputExists { path: dir.to_path_buf() });
        }
    }
    let hash = content_hash(vol);
    let study = uid(&hash, "study", 0);
    let series = uid(&hash, "series", 0);
    let frame = uid(&hash, "frame", 0);
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "series".into());
    let tmp = dir.with_file_name(format!("{name}.tmp-{}", std::process::id()));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(|e| DicomError::io(&tmp, e))?;
    }
    std::fs::create_dir_all(&tmp).map_err(|e| DicomError::io(&tmp, e))?;
    let result = (|| -> Result<usize, DicomError> {
        let plane = dims[0] * dims[1];
        let mut n_clamped = 0usize;
        let mut pixels = Vec::with_capacity(plane * 2);
        for k in 0..dims[2] {
            pixels.clear();
            for &v in &vol.data()[k * plane..(k + 1) * plane] {
                let stored: [u8; 2] = match opts.pixel {
                    PixelEncoding::Signed => v.to_le_bytes(),
                    PixelEncoding::UnsignedOffset1024 => {
                        let u = v as i32 + 1024;
                        if u < 0 {
                            n_clamped += 1;
                        }
                        (u.max(0) as u16).to_le_bytes()
                    }
                };
                pixels.extend_from_slice(&stored);
            }
            let sop = uid(&hash, "sop", k as u32);
            let bytes = slice_file(vol, k, opts, [&study, &series, &frame, &sop], &pixels);
            let path = tmp.join(format!("IM{:04}.dcm", k + 1));
            let mut f = std::fs::File::create(&path).map_err(|e| DicomError::io(&path, e))?;
            f.write_all(&bytes).map_err(|e| DicomError::io(&path, e))?;
            f.sync_all().map_err(|e| DicomError::io(&path, e))?;
        }
        if dir.exists() {
            std::fs::remove_dir(dir).map_err(|e| DicomError::io(dir, e))?;
        }
        std::fs::rename(&tmp, dir).map_err(|e| DicomError::io(dir, e))?;
        Ok(n_clamped)
    })();
    match result {
        Ok(n_clamped) => Ok(DicomWriteReport {
            dir: dir.to_path_buf(),
            n_files: dims[2],
            study_instance_uid: study,
            series_instance_uid: series,
            n_clamped,
        }),
        Err(e) => {
            let _ = std::fs::remove_dir_all(&tmp);
            Err(e)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimal_strings_fit_sixteen_characters() {
        assert_eq!(ds(0.9765625), "0.9765625");
        assert_eq!(ds(-0.0), "0");
        assert_eq!(ds(2.0), "2");
        let s = ds(-249.51171875123456);
        assert!(s.len() <= 16 && (s.parse::<f64>().unwrap() + 249.51171875123456).abs() < 1e-10, "{s}");
        let s = ds(1.0 / 3.0);
        assert!(s.len() <= 16 && (s.parse::<f64>().unwrap() - 1.0 / 3.0).abs() < 1e-14, "{s}");
    }

    #[test]
    fn uids_are_valid_and_distinct() {
        let h = [7u8; 32];
        let a = uid(&h, "sop", 0);
        let b = uid(&h, "sop", 1);
        assert_ne!(a, b);
        for u in [&a, &b] {
            assert!(u.len() <= 64 && u.starts_with("2.25."));
            let n = &u[5..];
            assert!(n.bytes().all(|c| c.is_ascii_digit()) && !n.starts_with('0'));
        }
    }
}
