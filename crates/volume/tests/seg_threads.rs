//! Determinism (ctseg): every segmentation stage gives byte-identical output with 1 and 3 threads.

use jawcad_core::{Matrix3, Point3};
use jawcad_volume::components::{keep_largest, Connectivity};
use jawcad_volume::filter::{
    equalize_histogram, gaussian, median, EqualizeOptions, FilterScope, GaussianOptions, MedianOptions,
};
use jawcad_volume::morphology::{close, fill_cavities};
use jawcad_volume::separate::{separate_mandible, SeparateOptions};
use jawcad_volume::threshold::{threshold, HuRange};
use jawcad_volume::Volume;

/// A noisy CT-like volume: two bony balls joined by a neck in soft tissue, with pseudo-random noise.
fn ct() -> Volume<i16> {
    let n = [48, 40, 36];
    let mut v = Volume::from_data(
        n,
        [0.5, 0.5, 0.7],
        Point3::new(-12.0, -10.0, -12.0),
        Matrix3::identity(),
        vec![0i16; n[0] * n[1] * n[2]],
    )
    .unwrap();
    let mut s = 1u64;
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let p = v.index_to_lps([i as f64, j as f64, k as f64]);
                let bone = (p - Point3::new(0.0, 0.0, -6.0)).norm() < 5.0
                    || (p - Point3::new(0.0, 0.0, 6.0)).norm() < 6.0
                    || (p.x * p.x + p.y * p.y < 2.0 && p.z.abs() < 6.0);
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let noise = ((s >> 40) as f64 / (1u64 << 24) as f64 - 0.5) * 200.0;
                let x = v.linear(i, j, k);
                v.data_mut()[x] = ((if bone { 1200.0 } else { 40.0 }) + noise) as i16;
            }
        }
    }
    v
}

#[test]
fn all_stages_are_thread_count_independent() {
    let v = ct();
    let run = || {
        let g = gaussian(&v, &GaussianOptions::default());
        let g3 =
            gaussian(&v, &GaussianOptions { scope: FilterScope::Volume3d, radius_vox: 2, sigma_vox: 1.3 });
        let m = median(&g, &MedianOptions::default());
        let m3 = median(&v, &MedianOptions { scope: FilterScope::Volume3d, radius_vox: 1 });
        let (e, map) = equalize_histogram(&v, &EqualizeOptions::default());
        let b = threshold(&m, &HuRange::cortical());
        let l = keep_largest(&b, Connectivity::Vertex26);
        let c = close(&b, 1.0).unwrap();
        let f = fill_cavities(&c, Connectivity::Face6);
        let (s, rep) = separate_mandible(&b, &SeparateOptions::default()).unwrap();
        (g, g3, m, m3, e, map, b, l, c, f, s, format!("{rep:?}"))
    };
    let pool = |t: usize| rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap();
    let one = pool(1).install(run);
    let three = pool(3).install(run);
    assert!(one == three);
    // And the separation did its job on this volume.
    assert!(one.11.contains("separated: true"), "{}", one.11);
}
