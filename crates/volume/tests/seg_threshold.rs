//! Thresholds (ctseg) on the phantom jaw CT against its known truth: the tissue labels of a crisp,
//! noiseless CT equal the classification of every voxel centre by the phantom's signed distance, and
//! the bone mask of the realistic CT (partial volume, noise) has the analytic volume of the mandible.

use jawcad_phantom::ct::{jaw_ct, CtOptions, PartialVolume, Teeth};
use jawcad_phantom::mandible::{mandible, MandibleOptions, MandibleSdf};
use jawcad_volume::threshold::{
    label_tissues, threshold, HuRange, TissueThresholds, LABEL_CORTICAL, LABEL_SPONGIOSA,
};
use rayon::prelude::*;

#[test]
fn tissue_labels_equal_the_phantom_truth() {
    let opts = CtOptions {
        voxel_mm: [1.2, 1.3, 1.1],
        noise_hu: 0.0,
        teeth: Teeth::None,
        partial_volume: PartialVolume::None,
        margin_mm: 3.0,
        ..Default::default()
    };
    let ct = jaw_ct(&opts).unwrap();
    let lab = label_tissues(&ct.volume, &TissueThresholds::default());
    let sdf = MandibleSdf::new(1.0).unwrap();
    let v = &ct.volume;
    let [nx, ny, _] = v.dims();
    let wrong: usize = lab
        .data()
        .par_iter()
        .enumerate()
        .filter(|&(n, &l)| {
            let (i, j, k) = (n % nx, (n / nx) % ny, n / (nx * ny));
            let d = sdf.distance(&v.index_to_lps([i as f64, j as f64, k as f64]));
            // Truth: cortical within 2 mm inside the surface, spongiosa deeper (the phantom's layers).
            let truth = if d < -opts.cortical_mm {
                LABEL_SPONGIOSA
            } else if d < 0.0 {
                LABEL_CORTICAL
            } else {
                0
            };
            // Voxels within 1e-9 mm of a layer boundary could go either way.
            l != truth && d.abs() > 1e-9 && (d + opts.cortical_mm).abs() > 1e-9
        })
        .count();
    let n_cort = lab.data().iter().filter(|&&l| l == LABEL_CORTICAL).count();
    let n_spon = lab.data().iter().filter(|&&l| l == LABEL_SPONGIOSA).count();
    println!("cortical {n_cort}, spongiosa {n_spon} voxels, {wrong} wrong");
    assert!(n_cort > 10_000 && n_spon > 5_000);
    assert_eq!(wrong, 0);
}

#[test]
fn bone_mask_volume_matches_the_analytic_mandible() {
    // The default CT (linear partial volume, 20 HU noise) at 0.8 mm voxels.
    let opts = CtOptions { voxel_mm: [0.8; 3], teeth: Teeth::None, margin_mm: 3.0, ..Default::default() };
    let ct = jaw_ct(&opts).unwrap();
    let bone = threshold(&ct.volume, &HuRange::above(150.0));
    let voxel_mm3 = 0.8f64.powi(3);
    let n = bone.data().iter().filter(|&&x| x == 1).count() as f64;
    // Reference: the phantom's closed surface (marching cubes of its SDF at 0.6 mm): volume V0 and
    // area A. The CT's box-filter partial volume puts the 150 HU level (soft tissue 40, cortex 1500)
    // at coverage c = 110/1460, i.e. δ = (0.5 − c)·0.8 mm outside the surface: V ≈ V0 + A·δ.
    let m = mandible(&MandibleOptions { resolution_mm: 0.6, ..Default::default() }).unwrap();
    let (v0, a) = (m.mesh.signed_volume(), m.mesh.area());
    let delta = (0.5 - 110.0 / 1460.0) * 0.8;
    let want = v0 + a * delta;
    let got = n * voxel_mm3;
    println!("bone mask {got:.0} mm³; V0 {v0:.0} mm³, A {a:.0} mm², V0 + A·δ {want:.0} mm³");
    assert!((got / want - 1.0).abs() < 0.02, "{got} vs {want}");
    // And the paper's ranges partition it: spongiosa + cortical = bone.
    let c = threshold(&ct.volume, &HuRange::cortical());
    let s = threshold(&ct.volume, &HuRange::spongiosa());
    let sum = c.data().iter().zip(s.data()).filter(|(a, b)| **a + **b == 1).count() as f64;
    assert_eq!(sum, n);
}
