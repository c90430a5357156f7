//! The shared real CT (`../shared/data/ct/`: a Siemens head-phantom series, 512 × 512 × 110, 0.98 ×
//! 0.98 × 2 mm, and its NIfTI copy) through the whole chain with the paper's defaults: a closed,
//! manifold mandible of plausible size, the same mesh from the DICOM series and from the NIfTI file.
//! Skips with a printed reason when the data are absent.

use jawcad_core::NoProgress;
use jawcad_ct::{mandible_from_scan, MandibleOptions};
use jawcad_dicom::{read_scan, ScanReadOptions};
use jawcad_mesh::check::{check, CheckOptions, SelfIntersectionMode};
use std::path::PathBuf;

fn data() -> Option<(PathBuf, PathBuf)> {
    let base = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/ct"));
    let dicom = base.join("phantom_head_ctheaddeformation/ct");
    let nifti = base.join("phantom_head_ctheaddeformation_derived.nii.gz");
    if dicom.is_dir() && nifti.is_file() {
        Some((dicom, nifti))
    } else {
        eprintln!("skipped: {} not found (the shared data are absent)", base.display());
        None
    }
}

#[test]
fn ct_shared_scan_gives_one_closed_mandible_the_same_from_dicom_and_nifti() {
    let Some((dicom, nifti)) = data() else { return };
    let (vd, _) = read_scan(&dicom, &ScanReadOptions::default()).unwrap();
    let (vn, _) = read_scan(&nifti, &ScanReadOptions::default()).unwrap();
    let opts = MandibleOptions::default();
    let (rd, report) = mandible_from_scan(&vd, &opts, &NoProgress).unwrap();
    let (rn, _) = mandible_from_scan(&vn, &opts, &NoProgress).unwrap();
    // Same mesh, to the bit, from both formats.
    assert!(rd.mesh == rn.mesh, "DICOM and NIfTI meshes differ");
    let m = &rd.mesh;
    let c = check(m, &CheckOptions { self_intersections: SelfIntersectionMode::Skip, ..Default::default() });
    assert!(c.closed && c.edge_manifold, "{c:?}");
    assert_eq!(c.components, 1, "{c:?}");
    // Plausible adult mandible: 85–130 mm between the condyles/gonial angles, 50–110 mm deep and
    // 45–110 mm high (the dentition included); bone volume 20–120 cm³.
    let e = report.extent_mm;
    let (w, d, h) = (e[0], e[1], e[2]);
    assert!(
        (85.0..130.0).contains(&w) && (50.0..110.0).contains(&d) && (45.0..110.0).contains(&h),
        "extent {e:?}"
    );
    let v = m.signed_volume();
    assert!((20_000.0..120_000.0).contains(&v), "volume {v} mm³");
    eprintln!("shared CT mandible: extent {e:?} mm, volume {v:.0} mm³, {} facets", m.n_triangles());
}
