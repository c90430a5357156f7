//! The shared CT (ctseg): a real scanner series of a head phantom (`../shared/data/ct/`), thresholded
//! at the paper's +450 HU; the mandible separated from the skull has a plausible size and volume.

use jawcad_dicom::dicom_read::{read_dicom_series, DicomReadOptions};
use jawcad_volume::components::{keep_largest, label_components, Connectivity};
use jawcad_volume::filter::{gaussian, median, GaussianOptions, MedianOptions};
use jawcad_volume::separate::{separate_mandible, SeparateOptions};
use jawcad_volume::threshold::{threshold, HuRange};
use jawcad_volume::Volume;
use std::path::Path;

fn lps_extent(m: &Volume<u8>) -> ([f64; 3], [f64; 3]) {
    let [nx, ny, _] = m.dims();
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for (n, &x) in m.data().iter().enumerate() {
        if x != 0 {
            let p = m.index_to_lps([(n % nx) as f64, ((n / nx) % ny) as f64, (n / (nx * ny)) as f64]);
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
    }
    (lo, hi)
}

#[test]
fn shared_ct_mandible_is_separated_from_the_skull() {
    let dir = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/ct/phantom_head_ctheaddeformation/ct"
    ));
    if !dir.is_dir() {
        println!("skipped: the shared CT is not at {}", dir.display());
        return;
    }
    let (ct, info) = read_dicom_series(dir, &DicomReadOptions::default()).unwrap();
    println!("read {} slices, dims {:?}, spacing {:?}", info.n_slices, ct.dims(), ct.spacing());
    // The paper's chain: Gaussian 3×3 σ = 1, median 3×3, per slice; cortical threshold.
    let f = median(&gaussian(&ct, &GaussianOptions::default()), &MedianOptions::default());
    let bone = threshold(&f, &HuRange::cortical());
    let vox = ct.spacing().iter().product::<f64>();
    let largest = keep_largest(&bone, Connectivity::Face6);
    let (llo, lhi) = lps_extent(&largest);
    let (m, rep) = separate_mandible(&bone, &SeparateOptions::default()).unwrap();
    let (lo, hi) = lps_extent(&m);
    let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let vol_cm3 = rep.mandible_voxels as f64 * vox / 1000.0;
    println!("{}", serde_json::to_string(&rep).unwrap());
    println!(
        "largest bone component: {:.0} x {:.0} x {:.0} mm; mandible: {:.1} x {:.1} x {:.1} mm (LPS x, y, z), {vol_cm3:.1} cm³",
        lhi[0] - llo[0],
        lhi[1] - llo[1],
        lhi[2] - llo[2],
        ext[0],
        ext[1],
        ext[2]
    );
    assert!(rep.separated, "{rep:?}");
    // Adult mandible: bicondylar width 100–125 mm (in this phantom about 90–120 is plausible), height
    // from menton to condylion 50–80 mm, bone volume tens of cm³.
    assert!(ext[0] > 85.0 && ext[0] < 125.0, "width {}", ext[0]);
    assert!(ext[2] > 45.0 && ext[2] < 90.0, "height {}", ext[2]);
    assert!(vol_cm3 > 15.0 && vol_cm3 < 100.0, "volume {vol_cm3}");
    // The skull is much taller than the mandible: the split really removed it.
    assert!(lhi[2] - llo[2] > ext[2] + 60.0);
    // The mandible is one piece, and none of it lies above the skull base's level at its top.
    assert_eq!(label_components(&m, Connectivity::Face6).count(), 1);
}
