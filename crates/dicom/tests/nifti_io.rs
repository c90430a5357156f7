//! NIfTI-1: round trips, headers built by hand (both byte orders, scaled float data, qform only) and
//! the errors for broken files.

use jawcad_core::{Matrix3, Point3, Vector3};
use jawcad_dicom::nifti::{read_nifti, write_nifti, GeometrySource, NiftiWriteOptions, XformCode};
use jawcad_dicom::DicomError;
use jawcad_volume::Volume;
use std::io::Write;

fn oblique_volume() -> Volume<i16> {
    // A rotation of 30° about the LPS z axis, then the k axis flipped (a left-handed frame).
    let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    let dir = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, -1.0);
    let dims = [5, 4, 3];
    let data: Vec<i16> = (0..60).map(|n| (n * 97 % 4000 - 1024) as i16).collect();
    Volume::from_data(dims, [0.4, 0.5, 1.25], Point3::new(-100.25, 20.5, 310.0), dir, data).unwrap()
}

fn assert_same_geometry(a: &Volume<i16>, b: &Volume<i16>, eps: f64) {
    assert_eq!(a.dims(), b.dims());
    for n in 0..3 {
        assert!((a.spacing()[n] - b.spacing()[n]).abs() < eps, "{:?} {:?}", a.spacing(), b.spacing());
    }
    assert!((a.origin() - b.origin()).norm() < eps * 1000.0, "{} {}", a.origin(), b.origin());
    assert!((a.direction() - b.direction()).norm() < eps, "{} {}", a.direction(), b.direction());
}

#[test]
fn nifti_round_trip_plain_and_gzip_keeps_voxels_and_lps_geometry() {
    let dir = tempfile::tempdir().unwrap();
    let v = oblique_volume();
    for name in ["a.nii", "a.nii.gz"] {
        let p = dir.path().join(name);
        write_nifti(&p, &v, &NiftiWriteOptions { xform: XformCode::Aligned, ..Default::default() }).unwrap();
        let (back, info) = read_nifti(&p).unwrap();
        assert_eq!(back.data(), v.data());
        assert_same_geometry(&back, &v, 1e-6);
        assert_eq!((info.sform_code, info.qform_code, info.geometry), (2, 2, GeometrySource::Sform));
        // The affine is RAS: x and y of the LPS origin negated.
        assert!((info.affine_ras[0][3] - 100.25).abs() < 1e-4 && (info.affine_ras[1][3] + 20.5).abs() < 1e-4);
    }
    // Uncompressed size: 352-byte header + 2 bytes per voxel.
    assert_eq!(std::fs::metadata(dir.path().join("a.nii")).unwrap().len(), 352 + 120);
    // Deterministic gzip: writing again gives the same bytes.
    let p2 = dir.path().join("b.nii.gz");
    write_nifti(&p2, &v, &NiftiWriteOptions { xform: XformCode::Aligned, ..Default::default() }).unwrap();
    assert_eq!(std::fs::read(p2).unwrap(), std::fs::read(dir.path().join("a.nii.gz")).unwrap());
}

/// A hand-built NIfTI-1 header (independent of the writer under test).
struct H {
    be: bool,
    b: Vec<u8>,
}
impl H {
    fn new(be: bool) -> Self {
        let mut h = H { be, b: vec![0u8; 352] };
        h.i32(0, 348);
        h.b[344..348].copy_from_slice(b"n+1\0");
        h.f32(108, 352.0);
        h
    }
    fn i16(&mut self, o: usize, v: i16) {
        let x = if self.be { v.to_be_bytes() } else { v.to_le_bytes() };
        self.b[o..o + 2].copy_from_slice(&x);
    }
    fn i32(&mut self, o: usize, v: i32) {
        let x = if self.be { v.to_be_bytes() } else { v.to_le_bytes() };
        self.b[o..o + 4].copy_from_slice(&x);
    }
    fn f32(&mut self, o: usize, v: f32) {
        let x = if self.be { v.to_be_bytes() } else { v.to_le_bytes() };
        self.b[o..o + 4].copy_from_slice(&x);
    }
    fn dims(&mut self, d: [i16; 3], datatype: i16, bitpix: i16) {
        for (n, x) in [3, d[0], d[1], d[2], 1, 1, 1, 1].iter().enumerate() {
            self.i16(40 + 2 * n, *x);
        }
        self.i16(70, datatype);
        self.i16(72, bitpix);
    }
}

#[test]
fn nifti_big_endian_float32_with_scaling_and_qform_only() {
    // 2×2×1 float32, big-endian, slope 2, intercept −1000; qform = 90° about RAS z (quaternion d = sin 45°),
    // pixdim (0.5, 0.25, 3), qoffset (10, 20, 30) RAS.
    let mut h = H::new(true);
    h.dims([2, 2, 1], 16, 32);
    for (n, p) in [1.0f32, 0.5, 0.25, 3.0].iter().enumerate() {
        h.f32(76 + 4 * n, *p);
    }
    h.f32(112, 2.0);
    h.f32(116, -1000.0);
    h.i16(252, 1);
    h.f32(264, std::f32::consts::FRAC_1_SQRT_2);
    h.f32(268, 10.0);
    h.f32(272, 20.0);
    h.f32(276, 30.0);
    let mut bytes = h.b.clone();
    for v in [0.0f32, 100.25, 500.0, 40000.0] {
        bytes.extend_from_slice(&v.to_be_bytes());
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("be.nii");
    std::fs::write(&p, &bytes).unwrap();
    let (v, info) = read_nifti(&p).unwrap();
    assert!(info.big_endian);
    assert_eq!(info.geometry, GeometrySource::Qform);
    // 0·2 − 1000, 100.25·2 − 1000 = −799.5 → −800 (round half away from zero), 0, 79000 clamped.
    assert_eq!(v.data(), &[-1000, -800, 0, 32767]);
    assert_eq!(info.n_clamped, 1);
    // The rotation takes i to RAS (0, 1, 0) (anterior), which is LPS (0, −1, 0), and j to RAS
    // (−1, 0, 0) (left), which is LPS (1, 0, 0).
    let d = v.direction();
    assert!((d.column(0) - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-6, "{d}");
    assert!((d.column(1) - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-6, "{d}");
    assert!((d.column(2) - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-6, "{d}");
    assert_eq!(v.spacing(), [0.5, 0.25, 3.0]);
    assert!((v.origin() - Point3::new(-10.0, -20.0, 30.0)).norm() < 1e-9);
}

#[test]
fn nifti_uint8_little_endian_without_xforms_uses_pixdim() {
    let mut h = H::new(false);
    h.dims([3, 1, 1], 2, 8);
    for (n, p) in [0.0f32, 1.5, 2.0, 2.5].iter().enumerate() {
        h.f32(76 + 4 * n, *p);
    }
    let mut bytes = h.b.clone();
    bytes.extend_from_slice(&[0, 128, 255]);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("u8.nii");
    std::fs::write(&p, &bytes).unwrap();
    let (v, info) = read_nifti(&p).unwrap();
    assert_eq!(v.data(), &[0, 128, 255]);
    assert_eq!(info.geometry, GeometrySource::Analyze);
    assert_eq!(v.spacing(), [1.5, 2.0, 2.5]);
    // RAS identity is LPS diag(−1, −1, 1).
    assert_eq!(*v.direction(), Matrix3::from_diagonal(&Vector3::new(-1.0, -1.0, 1.0)));
}

fn format_error(r: Result<(Volume<i16>, jawcad_dicom::nifti::NiftiInfo), DicomError>) -> String {
    match r {
        Err(e @ (DicomError::Format { .. } | DicomError::Unsupported { .. })) => e.to_string(),
        other => panic!("expected a format error, got {other:?}"),
    }
}

#[test]
fn nifti_broken_files_give_errors_naming_file_and_problem() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.nii");
    // Truncated header.
    std::fs::write(&p, [0u8; 100]).unwrap();
    let e = format_error(read_nifti(&p));
    assert!(e.contains("bad.nii") && e.contains("truncated header: 100 of 348"), "{e}");
    // Bad sizeof_hdr.
    let mut h = H::new(false);
    h.dims([2, 2, 2], 4, 16);
    let mut b = h.b.clone();
    b[0] = 1;
    std::fs::write(&p, &b).unwrap();
    let e = format_error(read_nifti(&p));
    assert!(e.contains("bad sizeof_hdr"), "{e}");
    // Dimensions that need more bytes than the file has.
    let mut b = h.b.clone();
    b.extend_from_slice(&[0u8; 10]);
    std::fs::write(&p, &b).unwrap();
    let e = format_error(read_nifti(&p));
    assert!(e.contains("need 368 bytes, the file has 362"), "{e}");
    // Unsupported datatype (complex64 = 32).
    let mut h2 = H::new(false);
    h2.dims([1, 1, 1], 32, 64);
    std::fs::write(&p, &h2.b).unwrap();
    let e = format_error(read_nifti(&p));
    assert!(e.contains("unsupported: datatype 32"), "{e}");
    // A gzip file whose header claims 32767³ float64 voxels (2.2 TB): refused as truncated, at once.
    let mut h3 = H::new(false);
    h3.dims([32767, 32767, 32767], 64, 64);
    let pz = dir.path().join("huge.nii.gz");
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    enc.write_all(&h3.b).unwrap();
    enc.write_all(&[0u8; 1000]).unwrap();
    std::fs::write(&pz, enc.finish().unwrap()).unwrap();
    let e = format_error(read_nifti(&pz));
    assert!(e.contains("huge.nii.gz") && e.contains("truncated") && e.contains("1000 found"), "{e}");
    // The same claim uncompressed is refused from the file length.
    std::fs::write(&p, &h3.b).unwrap();
    let e = format_error(read_nifti(&p));
    assert!(e.contains("the file has 352"), "{e}");
    // A missing file is an I/O error naming it.
    let missing = dir.path().join("missing.nii");
    assert!(matches!(read_nifti(&missing), Err(DicomError::Io { ref path, .. }) if path == &missing));
}
