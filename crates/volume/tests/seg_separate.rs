//! Mandible separation (ctseg): two balls joined by a thin neck, and the phantom mandible with a
//! synthetic maxilla block resting on its teeth, each part's volume against its known truth.

use jawcad_core::{Matrix3, Point3, Vector3};
use jawcad_phantom::ct::{jaw_ct, CtOptions, Teeth};
use jawcad_volume::components::{keep_largest, Connectivity};
use jawcad_volume::morphology::dilate;
use jawcad_volume::separate::{separate_mandible, Plane, SeparateMethod, SeparateOptions};
use jawcad_volume::threshold::{threshold, HuRange};
use jawcad_volume::{SegError, Volume};
use std::f64::consts::PI;
use std::sync::OnceLock;

/// A lower ball (radius 6 mm at z = −9) and a larger upper ball (radius 8 mm at z = +11) joined by a
/// vertical neck of radius 1.5 mm, at 0.5 mm voxels.
fn dumbbell() -> Volume<u8> {
    let sp = 0.5;
    let n = [40, 40, 76];
    let origin = Point3::new(-10.0 + 0.25, -10.0 + 0.25, -17.0 + 0.25);
    let mut v =
        Volume::from_data(n, [sp; 3], origin, Matrix3::identity(), vec![0u8; n[0] * n[1] * n[2]]).unwrap();
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let p = v.index_to_lps([i as f64, j as f64, k as f64]);
                let lower = (p - Point3::new(0.0, 0.0, -9.0)).norm() <= 6.0;
                let upper = (p - Point3::new(0.0, 0.0, 11.0)).norm() <= 8.0;
                let neck = (p.x * p.x + p.y * p.y).sqrt() <= 1.5 && p.z > -9.0 && p.z < 11.0;
                let x = v.linear(i, j, k);
                v.data_mut()[x] = u8::from(lower || upper || neck);
            }
        }
    }
    v
}

fn count(v: &Volume<u8>) -> f64 {
    v.data().iter().filter(|&&x| x != 0).count() as f64
}

#[test]
fn dumbbell_splits_at_its_neck() {
    let v = dumbbell();
    let vox = 0.125;
    // Truth: each ball plus half of the 6 mm neck between them (z from −3 to +3).
    let neck_half = PI * 1.5 * 1.5 * 3.0;
    let want_lower = 4.0 / 3.0 * PI * 216.0 + neck_half;
    let want_upper = 4.0 / 3.0 * PI * 512.0 + neck_half;
    for seed in [None, Some(Point3::new(0.0, 0.0, -9.0))] {
        let (m, rep) =
            separate_mandible(&v, &SeparateOptions { seed_lps: seed, ..Default::default() }).unwrap();
        println!("{rep:?}");
        assert_eq!(rep.method, SeparateMethod::Erosion);
        assert!(rep.separated);
        let got = count(&m) * vox;
        assert!((got / want_lower - 1.0).abs() < 0.03, "lower {got} vs {want_lower}");
        let other = rep.other_voxels as f64 * vox;
        assert!((other / want_upper - 1.0).abs() < 0.03, "upper {other} vs {want_upper}");
        assert_eq!(rep.mandible_voxels + rep.other_voxels, count(&v) as u64);
        // The cut goes across the neck: about its cross-section, π·1.5² = 7.1 mm².
        assert!(
            rep.contact_area_mm2 > 4.0 && rep.contact_area_mm2 < 12.0,
            "contact {}",
            rep.contact_area_mm2
        );
        // Between the neck's radius (1.5 mm) and the lower ball's (6 mm).
        assert!(rep.erosion_mm >= 1.5 && rep.erosion_mm < 6.0);
        // The mandible (lower part) stays below the neck's middle.
        let top = (0..76).rev().find(|&k| (0..1600).any(|n| m.data()[n + 1600 * k] == 1)).unwrap();
        assert!(m.index_to_lps([0.0, 0.0, top as f64]).z < 3.0);
    }
}

#[test]
fn dumbbell_cut_plane_keeps_the_seed_side() {
    let v = dumbbell();
    let cut = Plane { point_lps: Point3::new(0.0, 0.0, 0.0), normal: Vector3::new(0.0, 0.0, 2.0) };
    let opts =
        SeparateOptions { seed_lps: Some(Point3::new(0.0, 0.0, -9.0)), cut: Some(cut), ..Default::default() };
    let (m, rep) = separate_mandible(&v, &opts).unwrap();
    assert_eq!(rep.method, SeparateMethod::Cut);
    // Truth: the lower ball and the neck below z = 0 (voxel centres at z = k·0.5 − 16.75 ≤ 0).
    let want = 4.0 / 3.0 * PI * 216.0 + PI * 1.5 * 1.5 * 3.0;
    assert!((count(&m) * 0.125 / want - 1.0).abs() < 0.03);
    assert!(m
        .data()
        .iter()
        .enumerate()
        .all(|(n, &x)| x == 0 || m.index_to_lps([0.0, 0.0, (n / 1600) as f64]).z <= 0.0));
    assert!(rep.cut_voxels as f64 * 0.125 > 4.0 / 3.0 * PI * 512.0 * 0.97);
}

#[test]
fn separation_errors_are_clear() {
    let empty = Volume::filled([4, 4, 4], [1.0; 3], 0u8).unwrap();
    assert!(matches!(
        separate_mandible(&empty, &SeparateOptions::default()),
        Err(SegError::EmptyMask { .. })
    ));
    let v = dumbbell();
    let bad = SeparateOptions { erosion_step_mm: 0.0, ..Default::default() };
    let e = separate_mandible(&v, &bad).unwrap_err();
    assert!(e.to_string().contains("erosion_step_mm"), "{e}");
    let outside = SeparateOptions { seed_lps: Some(Point3::new(0.0, 0.0, 100.0)), ..Default::default() };
    assert!(matches!(separate_mandible(&v, &outside), Err(SegError::SeedOutside { .. })));
}

/// The phantom CT's +450 HU bone (mandible with its lower teeth) at 0.8 mm voxels, made once.
fn phantom_bone() -> &'static (Volume<u8>, Vec<Point3>, jawcad_phantom::mandible::MandibleLandmarks) {
    static B: OnceLock<(Volume<u8>, Vec<Point3>, jawcad_phantom::mandible::MandibleLandmarks)> =
        OnceLock::new();
    B.get_or_init(|| {
        let ct = jaw_ct(&CtOptions {
            voxel_mm: [0.8; 3],
            teeth: Teeth::Lower,
            margin_mm: 14.0,
            ..Default::default()
        })
        .unwrap();
        let bone = threshold(&ct.volume, &HuRange::cortical());
        let tops = ct.truth.teeth.iter().map(|t| t.crown_top).collect();
        (bone, tops, ct.truth.landmarks.clone())
    })
}

/// The bone with a box `[lo, hi]` (LPS mm) of bone added, and the number of added voxels that are not
/// mandible (the box's truth volume).
fn with_block(bone: &Volume<u8>, mandible: &Volume<u8>, lo: Point3, hi: Point3) -> (Volume<u8>, f64) {
    let mut joined = bone.clone();
    let [nx, ny, nz] = bone.dims();
    let mut n_block = 0.0;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let p = bone.index_to_lps([i as f64, j as f64, k as f64]);
                if p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y && p.z >= lo.z && p.z <= hi.z {
                    let x = bone.linear(i, j, k);
                    n_block += f64::from(u8::from(mandible.data()[x] == 0));
                    joined.data_mut()[x] = 1;
                }
            }
        }
    }
    assert!(hi.z < bone.index_to_lps([0.0, 0.0, nz as f64 - 1.0]).z, "block inside the field of view");
    // Joined: one component.
    assert_eq!(count(&keep_largest(&joined, Connectivity::Face6)), count(&joined));
    (joined, n_block)
}

fn overlap(a: &Volume<u8>, b: &Volume<u8>) -> f64 {
    a.data().iter().zip(b.data()).filter(|(x, y)| **x == 1 && **y == 1).count() as f64
}

#[test]
fn phantom_mandible_separates_from_a_maxilla_block_on_its_teeth() {
    let (bone, tops, _) = phantom_bone();
    // The truth mandible: the bone's largest component (mandible and teeth) before the block.
    let mandible = keep_largest(bone, Connectivity::Face6);
    let n_mand = count(&mandible);
    // The maxilla: a 10 mm block over the dental arch from the highest crown top up.
    let z0 = tops.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max);
    let (mut lo, mut hi) = (
        Point3::new(f64::INFINITY, f64::INFINITY, z0),
        Point3::new(f64::NEG_INFINITY, f64::NEG_INFINITY, z0 + 10.0),
    );
    for p in tops {
        lo.x = lo.x.min(p.x - 6.0);
        lo.y = lo.y.min(p.y - 6.0);
        hi.x = hi.x.max(p.x + 6.0);
        hi.y = hi.y.max(p.y + 6.0);
    }
    let (joined, n_block) = with_block(bone, &mandible, lo, hi);
    let (m, rep) = separate_mandible(&joined, &SeparateOptions::default()).unwrap();
    println!("teeth contact, automatic: {rep:?}");
    println!("truth: mandible {n_mand} voxels, block {n_block}");
    assert!(rep.separated && rep.method == SeparateMethod::Erosion);
    // The flat molar crowns pressed on a flat plate touch it over a disc wider than their root necks,
    // so the watershed gives their tops to the block: about 1.7 % of the mandible.
    let got = count(&m);
    assert!((got / n_mand - 1.0).abs() < 0.025, "mandible {got} voxels vs truth {n_mand}");
    assert!(
        (rep.other_voxels as f64 / n_block - 1.0).abs() < 0.04,
        "block {} vs {n_block}",
        rep.other_voxels
    );
    assert!(overlap(&m, &mandible) / n_mand > 0.975);
    assert!(overlap(&m, &mandible) / got > 0.999, "nothing of the block in the mandible");
    // The manual fallback: the occlusal plane just below the block, within 45 mm of the arch's centre
    // (the molars but not the coronoid processes and condyles above the plane); the crown tips above
    // it are lost.
    let centre = Point3::new(0.0, 0.5 * (lo.y + hi.y), z0 - 0.01);
    let cut = Plane { point_lps: centre, normal: Vector3::new(0.0, 0.0, 1.0) };
    let opts = SeparateOptions { cut: Some(cut), cut_radius_mm: Some(45.0), ..Default::default() };
    let (mc, rc) = separate_mandible(&joined, &opts).unwrap();
    println!("teeth contact, cut plane: {rc:?}");
    assert_eq!(rc.method, SeparateMethod::Cut);
    assert!((count(&mc) / n_mand - 1.0).abs() < 0.005, "cut: mandible {} vs {n_mand}", count(&mc));
    assert_eq!(overlap(&mc, &mandible), count(&mc));
}

#[test]
fn phantom_mandible_separates_from_a_skull_with_fossae_at_its_condyles() {
    let (bone, _, lm) = phantom_bone();
    let mandible = keep_largest(bone, Connectivity::Face6);
    let n_mand = count(&mandible);
    // The skull base: a plate from 3 mm below the condyle tops to 10 mm above them, hollowed into
    // fossae 1.6 mm clear of the mandible (a joint space), with one bridge of bone 1 mm in radius
    // across each joint space at the condyle's top (what partial volume does to a narrow joint space
    // at +450 HU).
    let c = lm.condylion;
    let clear = dilate(&mandible, 1.6).unwrap();
    let z0 = c.left.z.max(c.right.z);
    let lo = Point3::new(c.right.x - 15.0, c.left.y.min(c.right.y) - 12.0, z0 - 3.0);
    let hi = Point3::new(c.left.x + 15.0, c.left.y.max(c.right.y) + 12.0, z0 + 10.0);
    let mut joined = bone.clone();
    let [nx, ny, nz] = bone.dims();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let p = bone.index_to_lps([i as f64, j as f64, k as f64]);
                let x = bone.linear(i, j, k);
                let in_box =
                    p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y && p.z >= lo.z && p.z <= hi.z;
                let bridge = [c.left, c.right].iter().any(|t| {
                    let d = p - t;
                    d.x * d.x + d.y * d.y <= 1.0 && d.z > -1.0 && d.z < 2.5
                });
                if (in_box && clear.data()[x] == 0) || bridge {
                    joined.data_mut()[x] = 1;
                }
            }
        }
    }
    assert_eq!(
        count(&keep_largest(&joined, Connectivity::Face6)),
        count(&joined),
        "joined through the bridges"
    );
    let n_block = count(&joined) - n_mand;
    for seed in [Some(lm.menton), None] {
        let (m, rep) =
            separate_mandible(&joined, &SeparateOptions { seed_lps: seed, ..Default::default() }).unwrap();
        println!("condyle contact: {rep:?}; truth mandible {n_mand}, skull {n_block}");
        assert!(rep.separated && rep.method == SeparateMethod::Erosion);
        let got = count(&m);
        assert!((got / n_mand - 1.0).abs() < 0.005, "mandible {got} voxels vs truth {n_mand}");
        assert!(
            (rep.other_voxels as f64 / n_block - 1.0).abs() < 0.005,
            "skull {} vs {n_block}",
            rep.other_voxels
        );
        assert!(overlap(&m, &mandible) / n_mand > 0.995);
        assert!(rep.erosion_mm <= 1.5, "the 1 mm bridges go first");
    }
}
