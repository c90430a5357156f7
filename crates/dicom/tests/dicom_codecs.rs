//! Compressed series written by pydicom and GDCM (`tools/reference/dicom_jpeg_fixture.py`, fixtures in
//! `tests/fixtures/`): HU(i, j, k) = −1000 + 37 i + 101 j + 503 k on 8 × 6 × 3 voxels. With the
//! feature that decodes a syntax the voxels must be that closed form exactly (both are lossless);
//! without it, the error must name the file, the syntax and the feature.

use jawcad_dicom::dicom_read::{read_dicom_series, DicomReadOptions};
use jawcad_dicom::DicomError;
use std::path::Path;

fn check(sub: &str, decodable: bool, uid: &str, feature: &str) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(sub);
    match read_dicom_series(&dir, &DicomReadOptions::default()) {
        Ok((v, info)) => {
            assert!(decodable, "{sub} decoded without the feature {feature}");
            assert_eq!(info.transfer_syntaxes, [uid]);
            assert_eq!(v.dims(), [8, 6, 3]);
            assert_eq!(v.spacing(), [0.5, 0.4, 1.25]);
            for k in 0..3 {
                for j in 0..6 {
                    for i in 0..8 {
                        let hu = -1000 + 37 * i as i16 + 101 * j as i16 + 503 * k as i16;
                        assert_eq!(v.get(i, j, k), Some(hu), "{sub} ({i}, {j}, {k})");
                    }
                }
            }
        }
        Err(e) => {
            assert!(!decodable, "{sub}: {e}");
            match &e {
                DicomError::UnsupportedTransferSyntax { uid: u, hint, .. } => {
                    assert_eq!(u, uid);
                    assert!(hint.contains(feature), "{e}");
                    assert!(e.to_string().contains("IM0001.dcm"), "{e}");
                }
                _ => panic!("{sub}: expected UnsupportedTransferSyntax, got {e}"),
            }
        }
    }
}

#[test]
fn jpeg_lossless_series_from_gdcm() {
    check("jpegll", cfg!(feature = "codecs"), "1.2.840.10008.1.2.4.70", "codecs");
}

#[test]
fn jpeg2000_lossless_series_from_gdcm() {
    check("j2k", cfg!(feature = "jpeg2000"), "1.2.840.10008.1.2.4.90", "jpeg2000");
}
