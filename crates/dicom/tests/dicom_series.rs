//! DICOM series: write → read round trips, determinism, atomic output, and cross-checks with pydicom
//! and nibabel (run from `<repo>/.venv` when it exists) and with a real scanner series and its NIfTI copy.

use jawcad_core::{Matrix3, Point3, Vector3};
use jawcad_dicom::dicom_read::{read_dicom_series, DicomReadOptions, SeriesSelect};
use jawcad_dicom::dicom_write::{write_dicom_series, DicomWriteOptions, PixelEncoding};
use jawcad_dicom::nifti::{read_nifti, write_nifti, NiftiWriteOptions};
use jawcad_dicom::DicomError;
use jawcad_volume::Volume;
use std::path::{Path, PathBuf};

fn oblique_volume() -> Volume<i16> {
    // Rows along LPS (cos 20°, sin 20°, 0), columns along (−sin 20°·cos 10°, cos 20°·cos 10°, −sin 10°)...
    let r = nalgebra::Rotation3::from_euler_angles(10f64.to_radians(), 0.0, 20f64.to_radians()).into_inner();
    let dims = [7, 5, 4];
    let data: Vec<i16> = (0..140).map(|n| (n * 211 % 3500 - 1100) as i16).collect();
    Volume::from_data(dims, [0.3, 0.45, 1.5], Point3::new(-120.5, 33.25, 401.0), r, data).unwrap()
}

fn same_geometry(a: &Volume<i16>, b: &Volume<i16>, eps: f64) {
    assert_eq!(a.dims(), b.dims());
    for n in 0..3 {
        assert!(
            (a.spacing()[n] - b.spacing()[n]).abs() < eps,
            "spacing {:?} vs {:?}",
            a.spacing(),
            b.spacing()
        );
    }
    assert!((a.origin() - b.origin()).norm() < eps, "origin {} vs {}", a.origin(), b.origin());
    assert!((a.direction() - b.direction()).norm() < eps, "direction {} vs {}", a.direction(), b.direction());
}

#[test]
fn dicom_write_read_round_trip_signed_and_unsigned() {
    let tmp = tempfile::tempdir().unwrap();
    let v = oblique_volume();
    for (name, pixel) in [("s", PixelEncoding::Signed), ("u", PixelEncoding::UnsignedOffset1024)] {
        let dir = tmp.path().join(name);
        let rep = write_dicom_series(&dir, &v, &DicomWriteOptions { pixel, ..Default::default() }).unwrap();
        assert_eq!(rep.n_files, 4);
        let (back, info) = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap();
        assert_eq!(info.series_instance_uid, rep.series_instance_uid);
        assert_eq!(info.transfer_syntaxes, vec!["1.2.840.10008.1.2.1".to_string()]);
        same_geometry(&back, &v, 1e-9);
        if pixel == PixelEncoding::Signed {
            assert_eq!(back.data(), v.data());
            assert_eq!(rep.n_clamped, 0);
        } else {
            // HU below −1024 are clamped to −1024 in the unsigned encoding.
            let expect: Vec<i16> = v.data().iter().map(|&h| h.max(-1024)).collect();
            assert_eq!(back.data(), &expect[..]);
            assert_eq!(rep.n_clamped, v.data().iter().filter(|&&h| h < -1024).count());
            assert!(rep.n_clamped > 0);
        }
        // Files are named IM0001.dcm..., each an even number of bytes (all values padded).
        let mut names: Vec<String> =
            std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
        names.sort();
        assert_eq!(names, ["IM0001.dcm", "IM0002.dcm", "IM0003.dcm", "IM0004.dcm"]);
        for n in &names {
            let b = std::fs::read(dir.join(n)).unwrap();
            assert_eq!(&b[128..132], b"DICM");
            assert_eq!(b.len() % 2, 0);
        }
    }
    // No temporary folder is left beside the outputs.
    assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 2);
}

#[test]
fn dicom_output_is_deterministic_and_never_overwrites() {
    let tmp = tempfile::tempdir().unwrap();
    let v = oblique_volume();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let ra = write_dicom_series(&a, &v, &DicomWriteOptions::default()).unwrap();
    let rb = write_dicom_series(&b, &v, &DicomWriteOptions::default()).unwrap();
    assert_eq!(ra.series_instance_uid, rb.series_instance_uid);
    for k in 1..=4 {
        let f = format!("IM{k:04}.dcm");
        assert_eq!(std::fs::read(a.join(&f)).unwrap(), std::fs::read(b.join(&f)).unwrap());
    }
    // A different volume gets different UIDs.
    let mut w = v.clone();
    w.data_mut()[0] += 1;
    let c = tmp.path().join("c");
    let rc = write_dicom_series(&c, &w, &DicomWriteOptions::default()).unwrap();
    assert_ne!(rc.series_instance_uid, ra.series_instance_uid);
    // Writing into a non-empty folder is refused and leaves it and its neighbours alone.
    let e = write_dicom_series(&a, &w, &DicomWriteOptions::default()).unwrap_err();
    assert!(matches!(e, DicomError::OutputExists { .. }), "{e}");
    assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 3);
    // Two series in one folder: an error listing both.
    for f in ["IM0001.dcm", "IM0002.dcm"] {
        std::fs::copy(c.join(f), a.join(format!("c_{f}"))).unwrap();
    }
    match read_dicom_series(&a, &DicomReadOptions::default()) {
        Err(DicomError::SeveralSeries { series, .. }) => {
            assert_eq!(series.len(), 2);
            assert!(
                series.iter().any(|s| s.series_instance_uid == rc.series_instance_uid && s.n_files == 2),
                "{series:?}"
            );
        }
        other => panic!("expected SeveralSeries, got {other:?}"),
    }
    let (only, _) = read_dicom_series(
        &a,
        &DicomReadOptions { series: SeriesSelect::Uid(ra.series_instance_uid.clone()), ..Default::default() },
    )
    .unwrap();
    assert_eq!(only.data(), v.data());
    // A missing slice makes the spacing uneven: an error naming the gap.
    std::fs::remove_file(b.join("IM0002.dcm")).unwrap();
    let e = read_dicom_series(&b, &DicomReadOptions::default()).unwrap_err();
    assert!(matches!(e, DicomError::MissingSlice { n_missing: 1, .. }), "{e}");
}

fn python() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.venv/bin/python");
    if !p.exists() {
        eprintln!("skipped: no Python venv at {}", p.display());
        return None;
    }
    let ok = std::process::Command::new(&p)
        .args(["-c", "import pydicom, nibabel, numpy"])
        .status()
        .map(|s| s.success());
    if !matches!(ok, Ok(true)) {
        eprintln!("skipped: pydicom / nibabel / numpy not importable from {}", p.display());
        return None;
    }
    Some(p)
}

fn run_py(py: &Path, script: &str, args: &[&Path]) -> Vec<f64> {
    let out = std::process::Command::new(py).arg("-c").arg(script).args(args).output().unwrap();
    assert!(out.status.success(), "python failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap().split_whitespace().map(|s| s.parse().unwrap()).collect()
}

#[test]
fn dicom_and_nifti_writers_agree_with_pydicom_and_nibabel() {
    let Some(py) = python() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let v = oblique_volume();
    let dir = tmp.path().join("series");
    write_dicom_series(
        &dir,
        &v,
        &DicomWriteOptions { pixel: PixelEncoding::UnsignedOffset1024, ..Default::default() },
    )
    .unwrap();
    // pydicom: slice 3 (IM0003): IPP, IOP, PixelSpacing, HU at (row 2, column 5), modality/patient checks
    // as 1/0, then the pixel sum in HU over all slices.
    let script = r#"
import sys, glob, pydicom, numpy as np
fs = sorted(glob.glob(sys.argv[1] + '/IM*.dcm'))
d = pydicom.dcmread(fs[2])
assert d.file_meta.TransferSyntaxUID == '1.2.840.10008.1.2.1'
assert d.SOPClassUID == '1.2.840.10008.5.1.4.1.1.2' and d.file_meta.MediaStorageSOPClassUID == d.SOPClassUID
ok = int(d.Modality == 'CT' and str(d.PatientName) == 'PHANTOM^JAW' and d.PatientID == 'PHANTOM'
         and d.PhotometricInterpretation == 'MONOCHROME2' and d.BitsStored == 16 and d.PixelRepresentation == 0
         and int(d.InstanceNumber) == 3 and d.SOPInstanceUID == d.file_meta.MediaStorageSOPInstanceUID)
hu = lambda x: x.pixel_array.astype(np.float64) * float(x.RescaleSlope) + float(x.RescaleIntercept)
tot = sum(hu(pydicom.dcmread(f)).sum() for f in fs)
vals = list(d.ImagePositionPatient) + list(d.ImageOrientationPatient) + list(d.PixelSpacing) + [
    d.SliceThickness, d.SpacingBetweenSlices, d.SliceLocation, d.Rows, d.Columns, hu(d)[2, 5], ok, tot]
print(' '.join(repr(float(x)) for x in vals))
"#;
    let got = run_py(&py, script, &[&dir]);
    let p = v.index_to_lps([0.0, 0.0, 2.0]);
    let d = v.direction();
    let hu = |i: usize, j: usize, k: usize| v.data()[v.linear(i, j, k)].max(-1024) as f64;
    let tot: f64 = v.data().iter().map(|&h| h.max(-1024) as f64).sum();
    let normal: Vector3 = d.column(0).cross(&d.column(1));
    let expect = [
        p.x,
        p.y,
        p.z,
        d[(0, 0)],
        d[(1, 0)],
        d[(2, 0)],
        d[(0, 1)],
        d[(1, 1)],
        d[(2, 1)],
        0.45,
        0.3,
        1.5,
        1.5,
        p.coords.dot(&normal),
        5.0,
        7.0,
        hu(5, 2, 2),
        1.0,
        tot,
    ];
    assert_eq!(got.len(), expect.len());
    for (n, (g, e)) in got.iter().zip(&expect).enumerate() {
        assert!((g - e).abs() < 1e-9 * e.abs().max(1.0), "value {n}: pydicom {g}, expected {e}");
    }
    // nibabel: the affine of our NIfTI (RAS) and the voxel at (5, 2, 2).
    let nii = tmp.path().join("v.nii.gz");
    write_nifti(&nii, &v, &NiftiWriteOptions::default()).unwrap();
    let script = r#"
import sys, nibabel as nib, numpy as np
im = nib.load(sys.argv[1])
q = im.header.get_qform(); s = im.header.get_sform()
a = np.asanyarray(im.dataobj)
print(' '.join(repr(float(x)) for x in list(s[:3].ravel()) + list(q[:3].ravel()) + [a[5, 2, 2], a.dtype == np.int16, im.header['sform_code'], im.header['qform_code']]))
"#;
    let got = run_py(&py, script, &[&nii]);
    let flip = Matrix3::from_diagonal(&Vector3::new(-1.0, -1.0, 1.0));
    let m = flip * d * Matrix3::from_diagonal(&Vector3::new(0.3, 0.45, 1.5));
    let t = flip * v.origin().coords;
    let mut expect = Vec::new();
    for _ in 0..2 {
        for r in 0..3 {
            expect.extend([m[(r, 0)], m[(r, 1)], m[(r, 2)], t[r]]);
        }
    }
    expect.extend([v.data()[v.linear(5, 2, 2)] as f64, 1.0, 1.0, 1.0]);
    for (n, (g, e)) in got.iter().zip(&expect).enumerate() {
        // The header holds f32: 1e-7 relative, 1e-4 mm on a 400 mm offset.
        assert!((g - e).abs() < 1e-6 * e.abs().max(1.0) + 2e-5, "value {n}: nibabel {g}, expected {e}");
    }
}

#[test]
fn dicom_real_series_and_its_nifti_copy_give_the_same_volume() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/ct");
    let series = data.join("phantom_head_ctheaddeformation/ct");
    let nii = data.join("phantom_head_ctheaddeformation_derived.nii.gz");
    if !series.is_dir() || !nii.is_file() {
        eprintln!("skipped: {} or {} absent", series.display(), nii.display());
        return;
    }
    let (d, info) = read_dicom_series(&series, &DicomReadOptions::default()).unwrap();
    let (n, ninfo) = read_nifti(&nii).unwrap();
    // Reference values from the files' own headers (SOURCES.md and pydicom: PixelSpacing 0.9765625,
    // slices 2 mm apart, IPP of the lowest slice (−249.51171875, −432.01171875, 315.5), IOP 1 0 0 0 1 0).
    assert_eq!(d.dims(), [512, 512, 110]);
    assert_eq!(d.spacing(), [0.9765625, 0.9765625, 2.0]);
    assert_eq!(d.origin(), Point3::new(-249.51171875, -432.01171875, 315.5));
    assert_eq!(*d.direction(), Matrix3::identity());
    assert_eq!(info.transfer_syntaxes, vec!["1.2.840.10008.1.2".to_string()]);
    assert_eq!(info.rescale, [1.0, -1024.0]);
    assert_eq!((ninfo.datatype, ninfo.sform_code), (4, 2));
    same_geometry(&d, &n, 1e-5);
    assert!(d.data() == n.data(), "voxels differ");
    // True HU range of the series (SOURCES.md: −1024…2970).
    let (lo, hi) = d.data().iter().fold((i16::MAX, i16::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    assert_eq!((lo, hi), (-1024, 2970));
}

#[test]
fn dicom_reader_skips_undefined_length_sequences_and_non_dicom_files() {
    let tmp = tempfile::tempdir().unwrap();
    let v = oblique_volume();
    let dir = tmp.path().join("s");
    write_dicom_series(&dir, &v, &DicomWriteOptions::default()).unwrap();
    // Insert, at the start of each dataset, (0008,1140) SQ of undefined length holding one item of
    // undefined length with (0008,1150) UI "1.2" and a nested empty SQ of undefined length (PS3.5 7.5).
    let mut sq = Vec::new();
    sq.extend_from_slice(&[0x08, 0x00, 0x40, 0x11, b'S', b'Q', 0, 0, 0xFF, 0xFF, 0xFF, 0xFF]);
    sq.extend_from_slice(&[0xFE, 0xFF, 0x00, 0xE0, 0xFF, 0xFF, 0xFF, 0xFF]); // item, undefined length
    sq.extend_from_slice(&[0x08, 0x00, 0x50, 0x11, b'U', b'I', 4, 0, b'1', b'.', b'2', 0]);
    sq.extend_from_slice(&[0x08, 0x00, 0x15, 0x92, b'S', b'Q', 0, 0, 0xFF, 0xFF, 0xFF, 0xFF]);
    sq.extend_from_slice(&[0xFE, 0xFF, 0xDD, 0xE0, 0, 0, 0, 0]); // nested sequence delimiter
    sq.extend_from_slice(&[0xFE, 0xFF, 0x0D, 0xE0, 0, 0, 0, 0]); // item delimiter
    sq.extend_from_slice(&[0xFE, 0xFF, 0xDD, 0xE0, 0, 0, 0, 0]); // sequence delimiter
    for k in 1..=4 {
        let p = dir.join(format!("IM{k:04}.dcm"));
        let b = std::fs::read(&p).unwrap();
        let meta_len = u32::from_le_bytes([b[140], b[141], b[142], b[143]]) as usize;
        let start = 144 + meta_len;
        let mut out = b[..start].to_vec();
        out.extend_from_slice(&sq);
        out.extend_from_slice(&b[start..]);
        std::fs::write(&p, out).unwrap();
    }
    std::fs::write(dir.join("README.txt"), b"not a DICOM file").unwrap();
    let (back, info) = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap();
    assert_eq!(back.data(), v.data());
    assert_eq!(info.skipped.len(), 1);
    assert!(info.skipped[0].contains("README.txt"), "{:?}", info.skipped);
    assert_eq!((info.n_not_dicom, info.n_not_image), (1, 0));
}

#[test]
fn dicom_rle_series_compressed_by_pydicom_reads_back_exactly() {
    let Some(py) = python() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let v = oblique_volume();
    let dir = tmp.path().join("s");
    write_dicom_series(
        &dir,
        &v,
        &DicomWriteOptions { pixel: PixelEncoding::UnsignedOffset1024, ..Default::default() },
    )
    .unwrap();
    // pydicom's own RLE encoder (PS3.5 Annex G, with replicate runs), numpy only.
    let script = r#"
import sys, glob, pydicom
from pydicom.uid import RLELossless
fs = sorted(glob.glob(sys.argv[1] + '/IM*.dcm'))
for f in fs:
    d = pydicom.dcmread(f); d.compress(RLELossless); d.save_as(f)
print(len(fs))
"#;
    let got = run_py(&py, script, &[&dir]);
    assert_eq!(got, [4.0]);
    let (back, info) = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap();
    assert_eq!(info.transfer_syntaxes, ["1.2.840.10008.1.2.5"]);
    let expect: Vec<i16> = v.data().iter().map(|&h| h.max(-1024)).collect();
    assert_eq!(back.data(), &expect[..]);
    same_geometry(&back, &v, 1e-9);
}

#[test]
fn dicom_real_series_positions_agree_with_pydicom_through_read_scan() {
    let Some(py) = python() else { return };
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/ct");
    let series = data.join("phantom_head_ctheaddeformation/ct");
    let nii = data.join("phantom_head_ctheaddeformation_derived.nii.gz");
    if !series.is_dir() || !nii.is_file() {
        eprintln!("skipped: {} or {} absent", series.display(), nii.display());
        return;
    }
    // pydicom: slices sorted by IPP·(row × col); print n, the sorted positions along the normal, then
    // the first slice's IPP, and the HU sum (slope·stored + intercept) of every tenth sorted slice.
    let script = r#"
import sys, glob, pydicom, numpy as np
ds = [pydicom.dcmread(f) for f in sorted(glob.glob(sys.argv[1] + '/*.dcm'))]
o = np.array(ds[0].ImageOrientationPatient, float); n = np.cross(o[:3], o[3:])
ds.sort(key=lambda d: float(np.dot(np.array(d.ImagePositionPatient, float), n)))
z = [float(np.dot(np.array(d.ImagePositionPatient, float), n)) for d in ds]
hu = sum(float((d.pixel_array.astype(np.float64) * float(d.RescaleSlope) + float(d.RescaleIntercept)).sum()) for d in ds[::10])
print(' '.join(repr(float(x)) for x in [len(ds)] + z + list(ds[0].ImagePositionPatient) + [hu]))
"#;
    let got = run_py(&py, script, &[&series]);
    let n = got[0] as usize;
    let (d, info) = jawcad_dicom::read_scan(&series, &Default::default()).unwrap();
    let (nv, ninfo) = jawcad_dicom::read_scan(&nii, &Default::default()).unwrap();
    assert_eq!(d.dims()[2], n);
    assert_eq!(info.n_files, n);
    // Every slice position of the volume (origin + k·spacing along the normal) is pydicom's.
    let normal = d.direction().column(2).into_owned();
    for k in 0..n {
        let p = d.index_to_lps([0.0, 0.0, k as f64]);
        assert!(
            (p.coords.dot(&normal) - got[1 + k]).abs() < 1e-9,
            "slice {k}: {} vs pydicom {}",
            p.coords.dot(&normal),
            got[1 + k]
        );
    }
    let ipp = &got[1 + n..4 + n];
    assert_eq!([d.origin().x, d.origin().y, d.origin().z], [ipp[0], ipp[1], ipp[2]]);
    let plane = 512 * 512;
    let sum: f64 =
        (0..n).step_by(10).flat_map(|k| &d.data()[k * plane..(k + 1) * plane]).map(|&x| x as f64).sum();
    assert_eq!(sum, got[4 + n]);
    assert!(info.spacing.as_ref().unwrap().uniform && !info.tilt.as_ref().unwrap().detected);
    assert_eq!((info.n_clamped, info.hu_range), (0, [-1024, 2970]));
    // The NIfTI copy: same voxels and geometry through the same entry point.
    assert_eq!(nv.data(), d.data());
    same_geometry(&nv, &d, 1e-5);
    assert_eq!(ninfo.dims, info.dims);
    assert_eq!(info.input_sha256.len(), 64);
    assert_eq!(info.input_files.len(), n);
}
