//! `read_scan` (DICOM folder, DICOM file, NIfTI) and `write_nifti_labels`: geometry and provenance
//! checked against independent tools (coreutils `sha256sum`, a hand-built NIfTI header).

use jawcad_core::{Matrix3, Point3};
use jawcad_dicom::dicom_write::{write_dicom_series, DicomWriteOptions};
use jawcad_dicom::nifti::{read_nifti_labels, write_nifti_labels, NiftiWriteOptions};
use jawcad_dicom::{read_scan, DicomError, ScanFormat, ScanReadOptions};
use jawcad_volume::Volume;

fn rotated<T: Copy>(data: Vec<T>) -> Volume<T> {
    let r = nalgebra::Rotation3::from_euler_angles(0.2, -0.1, 0.7).into_inner();
    Volume::from_data([6, 4, 3], [0.4, 0.5, 1.25], Point3::new(-30.0, 12.5, 80.0), r, data).unwrap()
}

#[test]
fn scan_input_hash_is_sha256sum_of_sha256sum() {
    let tmp = tempfile::tempdir().unwrap();
    let v = rotated((0..72).map(|n| n as i16 * 37 - 900).collect());
    let dir = tmp.path().join("ct");
    write_dicom_series(&dir, &v, &DicomWriteOptions::default()).unwrap();
    std::fs::write(dir.join("README"), "not part of the series").unwrap();
    let (back, info) = read_scan(&dir, &ScanReadOptions::default()).unwrap();
    assert_eq!(back.data(), v.data());
    assert_eq!(info.format, ScanFormat::Dicom);
    assert_eq!(info.dicom.as_ref().unwrap().n_not_dicom, 1);
    // `sha256sum IM0001.dcm IM0002.dcm IM0003.dcm | sha256sum` in the folder.
    let out = std::process::Command::new("sh")
        .arg("-c")
        .arg("sha256sum IM0001.dcm IM0002.dcm IM0003.dcm | sha256sum")
        .current_dir(&dir)
        .output();
    match out {
        Ok(o) if o.status.success() => {
            let s = String::from_utf8(o.stdout).unwrap();
            assert_eq!(info.input_sha256, s.split_whitespace().next().unwrap());
        }
        _ => eprintln!("skipped the sha256sum comparison: no sha256sum"),
    }
    // Geometry in the report is the volume's.
    let d = v.direction();
    for c in 0..3 {
        for r in 0..3 {
            assert!((info.direction_lps[c][r] - d[(r, c)]).abs() < 1e-9);
        }
    }
    assert_eq!(info.origin_lps, [-30.0, 12.5, 80.0]);
    assert_eq!(info.hu_range, [-900, 71 * 37 - 900]);
    // A JSON report serialises.
    let j = serde_json::to_string(&info).unwrap();
    assert!(j.contains("\"format\":\"Dicom\""));
    // One file of the series stands for its series.
    let (one, oinfo) = read_scan(&dir.join("IM0002.dcm"), &ScanReadOptions::default()).unwrap();
    assert_eq!(one.data(), v.data());
    assert_eq!(oinfo.input_sha256, info.input_sha256);
    // A path that is no scan.
    let e = read_scan(&dir.join("README"), &ScanReadOptions::default()).unwrap_err();
    assert!(matches!(e, DicomError::Format { .. }), "{e}");
}

#[test]
fn label_volume_round_trips_as_uint8_nifti_with_the_ct_geometry() {
    let tmp = tempfile::tempdir().unwrap();
    let labels = rotated((0..72).map(|n| (n % 3) as u8 * 2).collect());
    let p = tmp.path().join("mandible-label.nii.gz");
    write_nifti_labels(&p, &labels, &NiftiWriteOptions::default()).unwrap();
    let (back, info) = read_nifti_labels(&p).unwrap();
    assert_eq!(back.data(), labels.data());
    assert_eq!((info.datatype, info.sform_code, info.qform_code), (2, 1, 1));
    assert!((back.origin() - labels.origin()).norm() < 1e-4);
    assert!((back.direction() - labels.direction()).norm() < 1e-6);
    // Header fields a label map carries, read by hand: intent_code 1002 (NIFTI_INTENT_LABEL), bitpix 8,
    // cal_max 4 (the largest label), and a raw .nii is 352 + 72 bytes.
    let raw = tmp.path().join("l.nii");
    write_nifti_labels(&raw, &labels, &NiftiWriteOptions::default()).unwrap();
    let b = std::fs::read(&raw).unwrap();
    assert_eq!(b.len(), 352 + 72);
    assert_eq!(i16::from_le_bytes([b[68], b[69]]), 1002);
    assert_eq!(i16::from_le_bytes([b[72], b[73]]), 8);
    assert_eq!(f32::from_le_bytes([b[124], b[125], b[126], b[127]]), 4.0);
    assert_eq!(&b[352..], labels.data());
    // The same geometry as the CT written beside it: identical sform rows.
    let ct = Volume::from_data(
        labels.dims(),
        labels.spacing(),
        labels.origin(),
        *labels.direction(),
        vec![0i16; 72],
    )
    .unwrap();
    let ctp = tmp.path().join("ct.nii");
    jawcad_dicom::nifti::write_nifti(&ctp, &ct, &NiftiWriteOptions::default()).unwrap();
    let c = std::fs::read(&ctp).unwrap();
    assert_eq!(&c[252..344], &b[252..344]);
    // A CT is not a label map.
    let _ = Matrix3::identity();
    let hu = Volume::from_data([2, 1, 1], [1.0; 3], Point3::origin(), Matrix3::identity(), vec![-1000i16, 5])
        .unwrap();
    let hp = tmp.path().join("hu.nii");
    jawcad_dicom::nifti::write_nifti(&hp, &hu, &NiftiWriteOptions::default()).unwrap();
    assert!(matches!(read_nifti_labels(&hp), Err(DicomError::Format { .. })));
}
