//! The jaw CT phantom: tissue classes at the documented HU values, noise with the requested
//! statistics, LPS geometry shared with the mesh phantom, and the mandible recovered by thresholding
//! at +450 HU.

use jawcad_core::{Matrix3, Point3, Vector3};
use jawcad_mesh::bvh::Bvh;
use jawcad_phantom::ct::{jaw_ct, CtOptions, JawCt, PartialVolume, Teeth};
use jawcad_phantom::mandible::{mandible, MandibleOptions, MandibleSdf};
use jawcad_phantom::PhantomError;
use jawcad_volume::isosurface::{isosurface, Inside, IsoOptions};
use std::sync::OnceLock;

fn bone_only() -> &'static JawCt {
    static C: OnceLock<JawCt> = OnceLock::new();
    C.get_or_init(|| {
        jaw_ct(&CtOptions { voxel_mm: [1.0; 3], margin_mm: 8.0, teeth: Teeth::None, ..Default::default() })
            .unwrap()
    })
}

fn centre(ct: &JawCt, i: usize, j: usize, k: usize) -> Point3 {
    ct.volume.index_to_lps([i as f64, j as f64, k as f64])
}

#[test]
fn tissues_have_their_hounsfield_values() {
    let ct = bone_only();
    let v = &ct.volume;
    let sdf = MandibleSdf::new(1.0).unwrap();
    let [nx, ny, nz] = v.dims();
    let (mut cortex, mut cortex_hi, mut spong, mut spong_in_band, mut spong_sum) = (0, 0, 0, 0, 0.0);
    let (mut soft, mut soft_lo, mut soft_sum) = (0, 0, 0.0);
    let head_c = sdf.bounding_box().center();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let p = centre(ct, i, j, k);
                let d = sdf.distance(&p);
                let hu = v.get(i, j, k).unwrap() as f64;
                // Fully cortical voxels: centre at least half a voxel inside the bone and half a voxel
                // outside the 2 mm cortical band (linear partial-volume ramp one voxel wide).
                if d < -0.5 && d > -1.5 {
                    cortex += 1;
                    cortex_hi += usize::from(hu > 450.0);
                } else if d < -2.5 {
                    spong += 1;
                    spong_in_band += usize::from((150.0..=450.0).contains(&hu));
                    spong_sum += hu;
                } else if d > 0.5 && (p - head_c).norm() < 40.0 {
                    soft += 1;
                    soft_lo += usize::from(hu < 450.0);
                    soft_sum += hu;
                }
            }
        }
    }
    assert!(cortex > 10_000 && spong > 10_000 && soft > 10_000, "{cortex} {spong} {soft}");
    // Cortical 1500 HU, noise σ 20 HU: every voxel above +450 (52 σ).
    assert_eq!(cortex_hi, cortex);
    // Cancellous 250 HU ± 20: inside the +150…+450 band (5 σ either side), mean 250 ± 1.
    assert_eq!(spong_in_band, spong);
    assert!((spong_sum / spong as f64 - 250.0).abs() < 1.0, "cancellous mean {}", spong_sum / spong as f64);
    assert_eq!(soft_lo, soft);
    assert!((soft_sum / soft as f64 - 40.0).abs() < 1.0, "soft tissue mean {}", soft_sum / soft as f64);
}

#[test]
fn air_noise_has_the_requested_mean_and_standard_deviation() {
    let ct = bone_only();
    let v = &ct.volume;
    let [nx, ny, _] = v.dims();
    // The corner 8 × 8 columns of every slice lie outside the head envelope: air.
    let mut xs = Vec::new();
    for k in 0..v.dims()[2] {
        for j in 0..8 {
            for i in 0..8 {
                xs.push(v.get(i, j, k).unwrap() as f64);
                xs.push(v.get(nx - 1 - i, ny - 1 - j, k).unwrap() as f64);
            }
        }
    }
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    // Rounding to integers adds a variance of 1/12 HU².
    let expected_sd = (20.0f64.powi(2) + 1.0 / 12.0).sqrt();
    assert!((mean + 1000.0).abs() < 1.0, "air mean {mean}");
    assert!((sd / expected_sd - 1.0).abs() < 0.03, "air sd {sd}");
    // Fraction within one σ of the mean: erf(1/√2) = 0.6827.
    let within = xs.iter().filter(|x| (**x + 1000.0).abs() < 20.0).count() as f64 / n;
    assert!((within - 0.6827).abs() < 0.02, "within 1 sigma {within}");
}

#[test]
fn geometry_is_lps_around_the_mesh_phantom_frame() {
    let ct = bone_only();
    let v = &ct.volume;
    assert_eq!(v.direction(), &Matrix3::identity());
    assert_eq!(v.spacing(), [1.0; 3]);
    let bb = MandibleSdf::new(1.0).unwrap().bounding_box();
    let o = v.origin();
    assert!((o - (bb.min - Vector3::repeat(8.0))).norm() < 1e-12);
    let far = v.index_to_lps([(v.dims()[0] - 1) as f64, (v.dims()[1] - 1) as f64, (v.dims()[2] - 1) as f64]);
    assert!(far.x >= bb.max.x + 8.0 && far.y >= bb.max.y + 8.0 && far.z >= bb.max.z + 8.0);
    // The landmarks are the mesh phantom's: the left condyle centre is bone (positive x = left).
    let c = ct.truth.landmarks.condyle_center.left;
    assert!(c.x > 40.0);
    let ijk = v.lps_to_index(&c).map(|x| x.round() as usize);
    assert!(v.get(ijk[0], ijk[1], ijk[2]).unwrap() > 150);
}

#[test]
fn thresholding_at_450_hu_recovers_the_mandible_surface() {
    let ct = bone_only();
    let sdf = MandibleSdf::new(1.0).unwrap();
    let mesh = isosurface(&ct.volume, &IsoOptions { iso: 450.0, inside: Inside::Above });
    assert!(mesh.n_triangles() > 10_000);
    // With the one-voxel linear partial-volume ramp, +450 HU sits where the cortical coverage is
    // (450 − 40) / (1500 − 40) = 0.28, i.e. 0.22 voxel outside the bone surface; linear interpolation
    // along grid edges that leave the ramp moves it by up to ±0.35 voxel more. The other vertices lie
    // on the cortical/cancellous boundary inside the bone.
    let mut outer = 0;
    for p in mesh.positions() {
        let d = sdf.distance(p);
        assert!(d < 0.22 + 0.45, "vertex {p:?} at {d} mm outside the bone");
        outer += usize::from(d > 0.22 - 0.45);
    }
    assert!(outer * 3 > mesh.n_vertices(), "{outer} of {} vertices on the outer surface", mesh.n_vertices());
    // The mesh phantom's surface is recovered everywhere: each of its vertices is within 0.7 mm of
    // the thresholded surface.
    let phantom = mandible(&MandibleOptions { resolution_mm: 1.5, ..Default::default() }).unwrap();
    let bvh = Bvh::build(&mesh);
    let worst =
        phantom.mesh.positions().iter().map(|p| bvh.closest_point(p).unwrap().distance()).fold(0.0, f64::max);
    assert!(worst < 0.7, "mandible vertex {worst} mm from the +450 HU surface");
}

#[test]
fn teeth_are_enamel_over_dentine_in_the_ridge() {
    let ct = jaw_ct(&CtOptions {
        voxel_mm: [0.5; 3],
        margin_mm: 2.0,
        noise_hu: 0.0,
        partial_volume: PartialVolume::None,
        ..Default::default()
    })
    .unwrap();
    let v = &ct.volume;
    assert_eq!(ct.truth.teeth.len(), 14);
    let at = |p: &Point3| {
        let ijk = v.lps_to_index(p).map(|x| x.round() as usize);
        v.get(ijk[0], ijk[1], ijk[2]).unwrap()
    };
    let sdf = MandibleSdf::new(1.0).unwrap();
    for t in &ct.truth.teeth {
        assert_eq!(at(&t.crown_center), 1500, "dentine at the crown centre of {}", t.fdi);
        // 0.6 mm below the top of the crown, along the crown axis (toward the centre): enamel.
        let dir = (t.crown_center - t.crown_top).normalize();
        assert_eq!(at(&(t.crown_top + dir * 0.6)), 2500, "enamel under the top of {}", t.fdi);
        // The crown stands above the bone.
        assert!(sdf.distance(&t.crown_top) > 1.0);
    }
}

#[test]
fn noise_is_reproducible_and_options_are_checked() {
    let o = CtOptions { voxel_mm: [3.0; 3], ..Default::default() };
    let a = jaw_ct(&o).unwrap();
    assert_eq!(a, jaw_ct(&o).unwrap());
    let b = jaw_ct(&CtOptions { seed: 2, ..o }).unwrap();
    assert_ne!(a.volume.data(), b.volume.data());
    let e = jaw_ct(&CtOptions { voxel_mm: [0.0, 1.0, 1.0], ..o }).unwrap_err();
    assert!(matches!(e, PhantomError::InvalidOption { option: "CtOptions::voxel_mm[0]", .. }));
    assert!(jaw_ct(&CtOptions { noise_hu: -1.0, ..o }).is_err());
    let e = jaw_ct(&CtOptions { voxel_mm: [0.1; 3], ..o }).unwrap_err();
    assert!(matches!(e, PhantomError::GridTooLarge { option: "CtOptions::voxel_mm", .. }));
}

#[test]
fn volume_does_not_depend_on_the_thread_count() {
    let o = CtOptions { voxel_mm: [2.5; 3], ..Default::default() };
    let run = |n: usize| {
        rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap().install(|| jaw_ct(&o).unwrap())
    };
    assert_eq!(run(1), run(4));
}
