//! NIfTI-1 reading and writing (`.nii` and `.nii.gz`), after the NIfTI-1 data format definition
//! (NIfTI Data Format Working Group, 2004: `nifti1.h`), with the quaternion conversions of its
//! reference library `nifti1_io.c` (`nifti_mat44_to_quatern`, `nifti_quatern_to_mat44`).
//!
//! Frames: NIfTI's affines map voxel index to scanner RAS mm; jawcad volumes are in patient LPS, so
//! `RAS = diag(−1, −1, 1) · LPS`. Reading prefers the sform (when `sform_code > 0`) over the qform
//! (when `qform_code > 0`), as nibabel and ITK do; with neither, the ANALYZE fallback (pixdim on RAS
//! axes, origin 0) is used. Voxels become `i16` HU after `scl_slope` / `scl_inter` (a slope of 0 or NaN
//! means none), rounded to nearest and clamped to the `i16` range (the count is reported).

use crate::DicomError;
use jawcad_core::{tol, Matrix3, Point3, Vector3};
use jawcad_volume::Volume;
use std::io::{Read, Write};
use std::path::Path;

/// Size of the NIfTI-1 header.
const HDR: usize = 348;
/// Header plus the 4-byte extension flag: where single-file voxel data starts by default.
const DATA_OFFSET: usize = 352;

/// NIfTI-1 datatype codes read by [`read_nifti`].
pub mod datatype {
    /// Unsigned 8-bit.
    pub const UINT8: i16 = 2;
    /// Signed 16-bit.
    pub const INT16: i16 = 4;
    /// Signed 32-bit.
    pub const INT32: i16 = 8;
    /// 32-bit float.
    pub const FLOAT32: i16 = 16;
    /// 64-bit float.
    pub const FLOAT64: i16 = 64;
    /// Signed 8-bit.
    pub const INT8: i16 = 256;
    /// Unsigned 16-bit.
    pub const UINT16: i16 = 512;
}

/// The xform code written to both the qform and the sform.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum XformCode {
    /// 1: scanner-based anatomical coordinates (the geometry came from a scanner's DICOM).
    #[default]
    Scanner,
    /// 2: coordinates aligned to some other scan (phantoms, resampled volumes).
    Aligned,
}

impl XformCode {
    fn code(self) -> i16 {
        match self {
            XformCode::Scanner => 1,
            XformCode::Aligned => 2,
        }
    }
}

/// Options of [`write_nifti`]. Compression follows the file name: `.nii.gz` is gzip-compressed.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NiftiWriteOptions {
    /// The qform and sform code.
    pub xform: XformCode,
    /// gzip level 0–9 for `.nii.gz`. The default, 1, wrote the 512×512×110 test CT in 0.41 s CPU
    /// (27.6 MB); level 6 (zlib's default) took 3.1 s for an 11 % smaller file.
    pub gzip_level: u32,
    /// Text for the 80-byte `descrip` field (cut at 79 bytes).
    pub description: String,
}

impl Default for NiftiWriteOptions {
    fn default() -> Self {
        NiftiWriteOptions {
            xform: XformCode::Scanner,
            gzip_level: 1,
            description: format!("jawcad {}", jawcad_core::VERSION),
        }
    }
}

/// Which transform gave a read volume its geometry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[non_exhaustive]
pub enum GeometrySource {
    /// The sform (`srow_x/y/z`).
    Sform,
    /// The qform (quaternion, `qoffset`, `pixdim`).
    Qform,
    /// Neither code set: pixdim along RAS axes, origin 0.
    Analyze,
}

/// What [`read_nifti`] found in the file.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct NiftiInfo {
    /// The datatype code (see [`datatype`]).
    pub datatype: i16,
    /// `dim[1..=3]` as stored.
    pub dims: [usize; 3],
    /// Whether the file is big-endian.
    pub big_endian: bool,
    /// `qform_code` as stored.
    pub qform_code: i16,
    /// `sform_code` as stored.
    pub sform_code: i16,
    /// Which transform was used.
    pub geometry: GeometrySource,
    /// The voxel-index → RAS mm affine that was used (row-major, last row `0 0 0 1`).
    pub affine_ras: [[f64; 4]; 4],
    /// The slope applied (1 when the file gives none).
    pub scl_slope: f64,
    /// The intercept applied (0 when the file gives none).
    pub scl_inter: f64,
    /// Voxels whose scaled value was outside the `i16` range (or NaN) and were clamped (NaN to 0).
    pub n_clamped: usize,
}

/// LPS ↔ RAS.
fn flip_xy() -> Matrix3 {
    Matrix3::from_diagonal(&Vector3::new(-1.0, -1.0, 1.0))
}

/// The voxel → RAS affine (3 × 4) of a volume.
fn ras_affine<T: Copy>(vol: &Volume<T>) -> (Matrix3, Vector3) {
    let s = vol.spacing();
    let m = flip_xy() * vol.direction() * Matrix3::from_diagonal(&Vector3::new(s[0], s[1], s[2]));
    let t = flip_xy() * vol.origin().coords;
    (m, t)
}

/// Quaternion (b, c, d) and qfac of a rotation-or-reflection matrix with orthonormal columns
/// (`nifti_mat44_to_quatern`).
fn mat_to_quatern(r: &Matrix3) -> ([f64; 3], f64) {
    let mut r = *r;
    let mut qfac = 1.0;
    if r.determinant() < 0.0 {
        qfac = -1.0;
        r.set_column(2, &(-r.column(2)));
    }
    let (r11, r12, r13) = (r[(0, 0)], r[(0, 1)], r[(0, 2)]);
    let (r21, r22, r23) = (r[(1, 0)], r[(1, 1)], r[(1, 2)]);
    let (r31, r32, r33) = (r[(2, 0)], r[(2, 1)], r[(2, 2)]);
    let trace1 = r11 + r22 + r33 + 1.0;
    let (a, mut b, mut c, mut d): (f64, f64, f64, f64);
    if trace1 > 0.5 {
        a = 0.5 * trace1.sqrt();
        b = 0.25 * (r32 - r23) / a;
        c = 0.25 * (r13 - r31) / a;
        d = 0.25 * (r21 - r12) / a;
    } else {
        let xd = 1.0 + r11 - (r22 + r33);
        let yd = 1.0 + r22 - (r11 + r33);
        let zd = 1.0 + r33 - (r11 + r22);
        if xd > 1.0 {
            b = 0.5 * xd.sqrt();
            c = 0.25 * (r12 + r21) / b;
            d = 0.25 * (r13 + r31) / b;
            a = 0.25 * (r32 - r23) / b;
        } else if yd > 1.0 {
            c = 0.5 * yd.sqrt();
            b = 0.25 * (r12 + r21) / c;
            d = 0.25 * (r23 + r32) / c;
            a = 0.25 * (r13 - r31) / c;
        } else {
            d = 0.5 * zd.sqrt();
            b = 0.25 * (r13 + r31) / d;
            c = 0.25 * (r23 + r32) / d;
            a = 0.25 * (r21 - r12) / d;
        }
        if a < 0.0 {
            b = -b;
            c = -c;
            d = -d;
        }
    }
    ([b, c, d], qfac)
}

/// The rotation of quaternion (b, c, d) (`nifti_quatern_to_mat44`), a = √(1 − b² − c² − d²).
fn quatern_to_mat(b: f64, c: f64, d: f64) -> Matrix3 {
    let s = b * b + c * c + d * d;
    let (a, b, c, d) = if s >= 1.0 {
        let n = s.sqrt();
        (0.0, b / n, c / n, d / n)
    } else {
        ((1.0 - s).sqrt(), b, c, d)
    };
    Matrix3::new(
        a * a + b * b - c * c - d * d,
        2.0 * (b * c - a * d),
        2.0 * (b * d + a * c),
        2.0 * (b * c + a * d),
        a * a + c * c - b * b - d * d,
        2.0 * (c * d - a * b),
        2.0 * (b * d - a * c),
        2.0 * (c * d + a * b),
        a * a + d * d - c * c - b * b,
    )
}

/// What [`header_bytes`] writes besides the geometry.
struct Payload {
    datatype: i16,
    bitpix: i16,
    /// NIFTI_INTENT_* code (0 none, 1002 label).
    intent: i16,
    /// `cal_min`, `cal_max` (display range; 0, 0 for none).
    cal: [f64; 2],
}

/// NIFTI_INTENT_LABEL (`nifti1.h`): voxel values are indices into a set of labels.
const INTENT_LABEL: i16 = 1002;

/// The 352 bytes (header and empty extension flag) of a little-endian NIfTI-1 file.
fn header_bytes<T: Copy>(
    vol: &Volume<T>,
    opts: &NiftiWriteOptions,
    path: &Path,
    payload: &Payload,
) -> Result<Vec<u8>, DicomError> {
    let dims = vol.dims();
    if dims.iter().any(|&d| d > i16::MAX as usize) {
        return Err(DicomError::Unwritable {
            path: path.to_path_buf(),
            what: format!("dimensions {dims:?} exceed NIfTI-1's 32767"),
        });
    }
    let mut h = vec![0u8; DATA_OFFSET];
    let put_i16 = |h: &mut [u8], off: usize, v: i16| h[off..off + 2].copy_from_slice(&v.to_le_bytes());
    let put_i32 = |h: &mut [u8], off: usize, v: i32| h[off..off + 4].copy_from_slice(&v.to_le_bytes());
    let put_f32 =
        |h: &mut [u8], off: usize, v: f64| h[off..off + 4].copy_from_slice(&(v as f32).to_le_bytes());
    put_i32(&mut h, 0, HDR as i32);
    h[38] = b'r'; // regular
    let dim = [3, dims[0] as i16, dims[1] as i16, dims[2] as i16, 1, 1, 1, 1];
    for (n, d) in dim.iter().enumerate() {
        put_i16(&mut h, 40 + 2 * n, *d);
    }
    put_i16(&mut h, 68, payload.intent);
    put_i16(&mut h, 70, payload.datatype);
    put_i16(&mut h, 72, payload.bitpix);
    let (m, t) = ras_affine(vol);
    let s = vol.spacing();
    let rot = flip_xy() * vol.direction();
    let ([qb, qc, qd], qfac) = mat_to_quatern(&rot);
    let pixdim = [qfac, s[0], s[1], s[2], 1.0, 1.0, 1.0, 1.0];
    for (n, p) in pixdim.iter().enumerate() {
        put_f32(&mut h, 76 + 4 * n, *p);
    }
    put_f32(&mut h, 108, DATA_OFFSET as f64);
    put_f32(&mut h, 112, 1.0); // scl_slope: stored values are HU
    put_f32(&mut h, 116, 0.0);
    h[123] = 2 | 8; // mm, s
    put_f32(&mut h, 124, payload.cal[1]);
    put_f32(&mut h, 128, payload.cal[0]);
    let descrip = opts.description.as_bytes();
    let n = descrip.len().min(79);
    h[148..148 + n].copy_from_slice(&descrip[..n]);
    let code = opts.xform.code();
    put_i16(&mut h, 252, code);
    put_i16(&mut h, 254, code);
    put_f32(&mut h, 256, qb);
    put_f32(&mut h, 260, qc);
    put_f32(&mut h, 264, qd);
    put_f32(&mut h, 268, t.x);
    put_f32(&mut h, 272, t.y);
    put_f32(&mut h, 276, t.z);
    for r in 0..3 {
        for c in 0..3 {
            put_f32(&mut h, 280 + 16 * r + 4 * c, m[(r, c)]);
        }
        put_f32(&mut h, 280 + 16 * r + 12, t[r]);
    }
    h[344..348].copy_from_slice(b"n+1\0");
    Ok(h)
}

/// Writes `vol` (HU) as a little-endian int16 NIfTI-1 file, with the sform and qform both set from the
/// volume's LPS geometry (converted to RAS), atomically. `.nii.gz` names are gzip-compressed (with a zero
/// timestamp, so equal volumes give identical files). NIfTI stores the affine in `f32`, so positions
/// survive to about 1e-7 relative.
pub fn write_nifti(path: &Path, vol: &Volume<i16>, opts: &NiftiWriteOptions) -> Result<(), DicomError> {
    let payload = Payload { datatype: datatype::INT16, bitpix: 16, intent: 0, cal: [0.0, 0.0] };
    let header = header_bytes(vol, opts, path, &payload)?;
    let mut body = Vec::with_capacity(vol.len() * 2);
    for v in vol.data() {
        body.extend_from_slice(&v.to_le_bytes());
    }
    write_file(path, &header, &body, opts)
}

/// Writes a label volume (0 background, 1, 2, ... the labels; a segmentation of a CT read by this crate)
/// as a little-endian uint8 NIfTI-1 file with the same geometry code as [`write_nifti`] (sform and
/// qform from the LPS geometry, so it overlays its CT exactly), `intent_code` NIFTI_INTENT_LABEL and
/// `cal_min`/`cal_max` 0…largest label. 3D Slicer loads it as a label map (tick "LabelMap" in Add Data,
/// or name the file `*-label.nii.gz`) and converts it to a segmentation. Atomic like [`write_nifti`].
pub fn write_nifti_labels(
    path: &Path,
    labels: &Volume<u8>,
    opts: &NiftiWriteOptions,
) -> Result<(), DicomError> {
    let max = labels.data().iter().copied().max().unwrap_or(0) as f64;
    let payload = Payload { datatype: datatype::UINT8, bitpix: 8, intent: INTENT_LABEL, cal: [0.0, max] };
    let header = header_bytes(labels, opts, path, &payload)?;
    write_file(path, &header, labels.data(), opts)
}

/// Reads a label volume written by [`write_nifti_labels`] (or any NIfTI-1 whose values are integers
/// 0…255): the voxels as `u8`, the geometry in LPS. Values outside 0…255 are an error naming the file.
pub fn read_nifti_labels(path: &Path) -> Result<(Volume<u8>, NiftiInfo), DicomError> {
    let (v, info) = read_nifti(path)?;
    if info.n_clamped > 0 || v.data().iter().any(|&x| !(0..=255).contains(&x)) {
        return Err(DicomError::format(path, "not a label map: values outside 0…255"));
    }
    Ok((v.map(|x| x as u8), info))
}

/// Writes header and voxel bytes atomically, gzip-compressed for `.gz` names.
fn write_file(path: &Path, header: &[u8], body: &[u8], opts: &NiftiWriteOptions) -> Result<(), DicomError> {
    let gz = path.to_string_lossy().to_ascii_lowercase().ends_with(".gz");
    let level = opts.gzip_level.min(9);
    jawcad_core::write_atomic(path, |w: &mut dyn Write| -> std::io::Result<()> {
        if gz {
            let mut e = flate2::GzBuilder::new().mtime(0).write(w, flate2::Compression::new(level));
            e.write_all(header)?;
            e.write_all(body)?;
            e.finish()?;
            Ok(())
        } else {
            w.write_all(header)?;
            w.write_all(body)
        }
    })
    .map_err(|e| match e {
        jawcad_core::AtomicWriteError::Io { path, source }
        | jawcad_core::AtomicWriteError::Write { path, source } => DicomError::Io { path, source },
        other => DicomError::Unwritable { path: path.to_path_buf(), what: other.to_string() },
    })
}

/// Little- or big-endian field access to the header.
struct Hdr<'a> {
    b: &'a [u8],
    be: bool,
}

impl Hdr<'_> {
    fn i16(&self, off: usize) -> i16 {
        let a = [self.b[off], self.b[off + 1]];
        if self.be {
            i16::from_be_bytes(a)
        } else {
            i16::from_le_bytes(a)
        }
    }
    fn f32(&self, off: usize) -> f64 {
        let a = [self.b[off], self.b[off + 1], self.b[off + 2], self.b[off + 3]];
        (if self.be { f32::from_be_bytes(a) } else { f32::from_le_bytes(a) }) as f64
    }
}

/// Bytes per voxel of a supported datatype.
fn datatype_size(dt: i16) -> Option<usize> {
    use datatype::*;
    match dt {
        UINT8 | INT8 => Some(1),
        INT16 | UINT16 => Some(2),
        INT32 | FLOAT32 => Some(4),
        FLOAT64 => Some(8),
        _ => None,
    }
}

/// Reads a NIfTI-1 file (`.nii`, or gzip-compressed `.nii.gz`, recognised by its content) into a
/// volume of HU in patient LPS, with what was found. Errors name the file and the problem: a
/// truncated header, a bad `sizeof_hdr`, a two-file (`.hdr`/`.img`) pair, 4-D data, an unsupported
/// datatype, dimensions that need more bytes than the file holds (checked before any voxel buffer is
/// allocated), or an affine that is not a rotation times a scaling.
pub fn read_nifti(path: &Path) -> Result<(Volume<i16>, NiftiInfo), DicomError> {
    let file = std::fs::File::open(path).map_err(|e| DicomError::io(path, e))?;
    let file_len = file.metadata().map_err(|e| DicomError::io(path, e))?.len();
    let mut raw = std::io::BufReader::with_capacity(1 << 20, file);
    let mut magic = [0u8; 2];
    let n = read_full(&mut raw, &mut magic).map_err(|e| DicomError::io(path, e))?;
    let gz = n == 2 && magic == [0x1f, 0x8b];
    let mut reader: Box<dyn Read> = if gz {
        Box::new(flate2::read::MultiGzDecoder::new(std::io::Cursor::new(magic).chain(raw)))
    } else {
        Box::new(std::io::Cursor::new(magic[..n].to_vec()).chain(raw))
    };
    let mut head = vec![0u8; DATA_OFFSET];
    let got = read_full(&mut reader, &mut head)
        .map_err(|e| DicomError::format(path, format!("reading header: {e}")))?;
    if got < HDR {
        return Err(DicomError::format(path, format!("truncated header: {got} of {HDR} bytes")));
    }
    let le = i32::from_le_bytes([head[0], head[1], head[2], head[3]]);
    let be = i32::from_be_bytes([head[0], head[1], head[2], head[3]]);
    let big_endian = match (le, be) {
        (348, _) => false,
        (_, 348) => true,
        _ => {
            let what = if le == 540 || be == 540 {
                "this is a NIfTI-2 file (sizeof_hdr 540); only NIfTI-1 is supported".to_string()
            } else {
                format!("bad sizeof_hdr {le} (must be 348): not a NIfTI-1 file")
            };
            return Err(DicomError::format(path, what));
        }
    };
    let h = Hdr { b: &head, be: big_endian };
    match &head[344..348] {
        b"n+1\0" => {}
        b"ni1\0" => {
            return Err(DicomError::unsupported(
                path,
                "two-file NIfTI (.hdr + .img); convert to a single .nii",
            ))
        }
        m => return Err(DicomError::format(path, format!("bad magic {m:?} (expected \"n+1\\0\")"))),
    }
    let ndim = h.i16(40);
    if !(1..=7).contains(&ndim) {
        return Err(DicomError::format(path, format!("dim[0] = {ndim} (must be 1 to 7)")));
    }
    let mut dims = [1usize; 3];
    for (a, d) in dims.iter_mut().enumerate() {
        if (a as i16) < ndim {
            let v = h.i16(42 + 2 * a);
            if v < 1 {
                return Err(DicomError::format(path, format!("dim[{}] = {v} (must be at least 1)", a + 1)));
            }
            *d = v as usize;
        }
    }
    for a in 3..ndim as usize {
        let v = h.i16(42 + 2 * a);
        if v > 1 {
            return Err(DicomError::unsupported(
                path,
                format!("{ndim}-D data (dim[{}] = {v}); only one 3-D volume", a + 1),
            ));
        }
    }
    let dt = h.i16(70);
    let Some(bpv) = datatype_size(dt) else {
        return Err(DicomError::unsupported(
            path,
            format!("datatype {dt} (supported: uint8 2, int16 4, int32 8, float32 16, float64 64, int8 256, uint16 512)"),
        ));
    };
    let vox_offset = h.f32(108);
    let vox_offset = if vox_offset.is_finite() && vox_offset >= DATA_OFFSET as f64 {
        vox_offset as u64
    } else {
        DATA_OFFSET as u64
    };
    let n_vox = dims[0] as u64 * dims[1] as u64 * dims[2] as u64;
    let need = vox_offset.saturating_add(n_vox * bpv as u64);
    if !gz && file_len < need {
        return Err(DicomError::format(
            path,
            format!("dimensions {dims:?} of {bpv}-byte voxels need {need} bytes, the file has {file_len}"),
        ));
    }
    // Skip to the voxels, then read only as much as the file really holds: a header claiming
    // terabytes makes this stop at the end of the data, never allocate that much.
    let skip = vox_offset - got as u64;
    let skipped = std::io::copy(&mut (&mut reader).take(skip), &mut std::io::sink())
        .map_err(|e| DicomError::format(path, format!("reading: {e}")))?;
    let n_bytes = n_vox * bpv as u64;
    // Capacity from what the file can plausibly hold (CT compresses a few times; read_to_end grows
    // the buffer further if it must), never from the header's claim alone.
    let plausible = if gz { file_len.saturating_mul(16) } else { file_len };
    let mut body = Vec::with_capacity(n_bytes.min(plausible) as usize);
    reader
        .take(n_bytes)
        .read_to_end(&mut body)
        .map_err(|e| DicomError::format(path, format!("reading voxels: {e}")))?;
    if skipped < skip || (body.len() as u64) < n_bytes {
        return Err(DicomError::format(
            path,
            format!(
                "truncated: dimensions {dims:?} of {bpv}-byte voxels need {n_bytes} bytes of data, {} found",
                body.len()
            ),
        ));
    }
    let (mut slope, mut inter) = (h.f32(112), h.f32(116));
    if slope == 0.0 || !slope.is_finite() {
        slope = 1.0;
        inter = 0.0;
    }
    if !inter.is_finite() {
        inter = 0.0;
    }
    let (data, n_clamped) = convert_voxels(&body, dt, big_endian, slope, inter);
    let (geometry, m, t) = geometry(&h, path)?;
    let (mut spacing, direction) = split_affine(&m, path)?;
    if geometry != GeometrySource::Sform {
        // pixdim exactly, rather than the column norms of the rotated affine (which round).
        spacing = [h.f32(80).abs(), h.f32(84).abs(), h.f32(88).abs()];
    }
    let origin_lps = Point3::from(flip_xy() * t);
    let dir_lps = flip_xy() * direction;
    let vol = Volume::from_data(dims, spacing, origin_lps, dir_lps, data)
        .map_err(|e| DicomError::format(path, e.to_string()))?;
    let mut affine_ras = [[0.0; 4]; 4];
    for (r, row) in affine_ras.iter_mut().enumerate().take(3) {
        for (c, x) in row.iter_mut().enumerate().take(3) {
            *x = m[(r, c)];
        }
        row[3] = t[r];
    }
    affine_ras[3][3] = 1.0;
    let info = NiftiInfo {
        datatype: dt,
        dims,
        big_endian,
        qform_code: h.i16(252),
        sform_code: h.i16(254),
        geometry,
        affine_ras,
        scl_slope: slope,
        scl_inter: inter,
        n_clamped,
    };
    Ok((vol, info))
}

fn read_full(r: &mut dyn Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

/// Raw voxels → rounded, clamped HU and the number clamped.
fn convert_voxels(body: &[u8], dt: i16, be: bool, slope: f64, inter: f64) -> (Vec<i16>, usize) {
    use datatype::*;
    let identity = slope == 1.0 && inter == 0.0;
    if dt == INT16 && identity {
        let data = body
            .chunks_exact(2)
            .map(|c| if be { i16::from_be_bytes([c[0], c[1]]) } else { i16::from_le_bytes([c[0], c[1]]) })
            .collect();
        return (data, 0);
    }
    let bpv = datatype_size(dt).unwrap_or(1);
    let mut clamped = 0usize;
    let data = body
        .chunks_exact(bpv)
        .map(|c| {
            let mut b = [0u8; 8];
            b[..bpv].copy_from_slice(c);
            if be {
                b[..bpv].reverse();
            }
            let raw = match dt {
                UINT8 => b[0] as f64,
                INT8 => b[0] as i8 as f64,
                INT16 => i16::from_le_bytes([b[0], b[1]]) as f64,
                UINT16 => u16::from_le_bytes([b[0], b[1]]) as f64,
                INT32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                FLOAT32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                _ => f64::from_le_bytes(b),
            };
            let v = (raw * slope + inter).round();
            if v.is_nan() {
                clamped += 1;
                0
            } else if v < i16::MIN as f64 || v > i16::MAX as f64 {
                clamped += 1;
                v.clamp(i16::MIN as f64, i16::MAX as f64) as i16
            } else {
                v as i16
            }
        })
        .collect();
    (data, clamped)
}

/// The voxel → RAS linear part and translation chosen from the header.
fn geometry(h: &Hdr<'_>, path: &Path) -> Result<(GeometrySource, Matrix3, Vector3), DicomError> {
    let pix = |n: usize| h.f32(76 + 4 * n);
    let sform = h.i16(254);
    let qform = h.i16(252);
    if sform > 0 {
        let mut m = Matrix3::zeros();
        let mut t = Vector3::zeros();
        for r in 0..3 {
            for c in 0..3 {
                m[(r, c)] = h.f32(280 + 16 * r + 4 * c);
            }
            t[r] = h.f32(280 + 16 * r + 12);
        }
        let ok = m.iter().chain(t.iter()).all(|x| x.is_finite()) && split_affine(&m, path).is_ok();
        if ok || qform <= 0 {
            return Ok((GeometrySource::Sform, m, t));
        }
    }
    let spacing = [pix(1).abs(), pix(2).abs(), pix(3).abs()];
    if qform > 0 {
        let r = quatern_to_mat(h.f32(256), h.f32(260), h.f32(264));
        let qfac = if pix(0) < 0.0 { -1.0 } else { 1.0 };
        let m = r * Matrix3::from_diagonal(&Vector3::new(spacing[0], spacing[1], qfac * spacing[2]));
        let t = Vector3::new(h.f32(268), h.f32(272), h.f32(276));
        return Ok((GeometrySource::Qform, m, t));
    }
    Ok((
        GeometrySource::Analyze,
        Matrix3::from_diagonal(&Vector3::new(spacing[0], spacing[1], spacing[2])),
        Vector3::zeros(),
    ))
}

/// Splits `m = direction · diag(spacing)`; direction re-orthonormalised when it is orthonormal within
/// [`tol::DIRECTION_COSINE_EPS`] (the affine is stored in `f32`), an error otherwise.
fn split_affine(m: &Matrix3, path: &Path) -> Result<([f64; 3], Matrix3), DicomError> {
    let mut spacing = [0.0; 3];
    let mut dir = Matrix3::zeros();
    for (c, sp) in spacing.iter_mut().enumerate() {
        let col = m.column(c).into_owned();
        let n = col.norm();
        if !(n.is_finite() && n > 0.0) {
            return Err(DicomError::format(
                path,
                format!("affine column {c} has length {n}: voxel spacing must be positive"),
            ));
        }
        *sp = n;
        dir.set_column(c, &(col / n));
    }
    let e = dir.transpose() * dir - Matrix3::identity();
    if e.iter().any(|x| x.abs() > tol::DIRECTION_COSINE_EPS) {
        return Err(DicomError::unsupported(path, "affine with shear (axes not perpendicular)"));
    }
    // Gram–Schmidt, keeping the handedness of the third axis.
    let x = dir.column(0).normalize();
    let y = (dir.column(1) - x * x.dot(&dir.column(1))).normalize();
    let z0 = x.cross(&y);
    let z = if z0.dot(&dir.column(2)) < 0.0 { -z0 } else { z0 };
    Ok((spacing, Matrix3::from_columns(&[x, y, z])))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quaternion_round_trip_for_proper_and_improper_rotations() {
        let rot = nalgebra::Rotation3::from_euler_angles(0.3, -1.1, 2.5).into_inner();
        for m in [rot, rot * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0)), flip_xy()] {
            let ([b, c, d], qfac) = mat_to_quatern(&m);
            let mut back = quatern_to_mat(b, c, d);
            if qfac < 0.0 {
                back.set_column(2, &(-back.column(2)));
            }
            assert!((back - m).norm() < 1e-12, "{m} vs {back}");
        }
        // nifti1.h: a 180° turn about z (the LPS → RAS flip) is quaternion (b, c, d) = (0, 0, 1).
        let ([b, c, d], qfac) = mat_to_quatern(&flip_xy());
        assert_eq!((b, c, d, qfac), (0.0, 0.0, 1.0, 1.0));
    }
}
