//! Morphology (ctseg): the ball in mm on anisotropic voxels, erosion against brute force, closing of
//! gaps narrower and wider than 2r, and cavity filling of a hollow sphere against 4/3·πR³.

use jawcad_core::{Matrix3, Point3};
use jawcad_volume::components::Connectivity;
use jawcad_volume::morphology::{close, dilate, erode, fill_cavities, open};
use jawcad_volume::Volume;

fn count(v: &Volume<u8>) -> usize {
    v.data().iter().filter(|&&x| x != 0).count()
}

#[test]
fn dilating_one_voxel_gives_the_lattice_ball_in_mm() {
    let sp = [0.5, 0.5, 1.0];
    let mut v = Volume::filled([21, 21, 11], sp, 0u8).unwrap();
    let c = v.linear(10, 10, 5);
    v.data_mut()[c] = 1;
    // 7.2 mm spans 14 voxels along j: the parabola-envelope path (short radii take a windowed minimum).
    for r in [1.0, 2.0, 2.3, 7.2] {
        let d = dilate(&v, r).unwrap();
        // Lattice points (i·0.5, j·0.5, k·1.0) within r: counted directly.
        let mut want = 0;
        for k in -5i32..=5 {
            for j in -10i32..=10 {
                for i in -10i32..=10 {
                    let d2 =
                        (f64::from(i) * 0.5).powi(2) + (f64::from(j) * 0.5).powi(2) + f64::from(k).powi(2);
                    want += usize::from(d2 <= r * r + 1e-9);
                }
            }
        }
        assert_eq!(count(&d), want, "r = {r}");
    }
    assert!(dilate(&v, -1.0).is_err());
    assert!(dilate(&v, f64::NAN).is_err());
}

fn random_blob(dims: [usize; 3], sp: [f64; 3]) -> Volume<u8> {
    // Union of a few balls: a lumpy shape with concavities.
    let mut v = Volume::filled(dims, sp, 0u8).unwrap();
    let centres = [([4.0, 4.0, 4.0], 3.0), ([7.5, 5.0, 5.0], 2.2), ([5.0, 8.0, 3.5], 2.5)];
    let [nx, ny, nz] = dims;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let p = v.index_to_lps([i as f64, j as f64, k as f64]);
                let inside = centres.iter().any(|(c, r)| (p - Point3::new(c[0], c[1], c[2])).norm() <= *r);
                let n = v.linear(i, j, k);
                v.data_mut()[n] = u8::from(inside);
            }
        }
    }
    v
}

#[test]
fn erosion_and_dilation_equal_brute_force_ball_tests() {
    let sp = [0.4, 0.5, 0.7];
    let v = random_blob([28, 24, 14], sp);
    let [nx, ny, nz] = v.dims();
    for r in [0.9, 1.5] {
        let e = erode(&v, r).unwrap();
        let d = dilate(&v, r).unwrap();
        let (ri, rj, rk) = ((r / sp[0]) as i32, (r / sp[1]) as i32, (r / sp[2]) as i32);
        for k in 0..nz as i32 {
            for j in 0..ny as i32 {
                for i in 0..nx as i32 {
                    let (mut all, mut any) = (true, false);
                    for dk in -rk..=rk {
                        for dj in -rj..=rj {
                            for di in -ri..=ri {
                                let d2 = (f64::from(di) * sp[0]).powi(2)
                                    + (f64::from(dj) * sp[1]).powi(2)
                                    + (f64::from(dk) * sp[2]).powi(2);
                                if d2 > r * r {
                                    continue;
                                }
                                let (a, b, c) = (i + di, j + dj, k + dk);
                                let inside = a >= 0
                                    && b >= 0
                                    && c >= 0
                                    && a < nx as i32
                                    && b < ny as i32
                                    && c < nz as i32;
                                let val = inside && v.get(a as usize, b as usize, c as usize) == Some(1);
                                all &= val; // beyond the volume is background
                                any |= val;
                            }
                        }
                    }
                    let (iu, ju, ku) = (i as usize, j as usize, k as usize);
                    assert_eq!(e.get(iu, ju, ku), Some(u8::from(all)), "erode r={r} at ({i},{j},{k})");
                    assert_eq!(d.get(iu, ju, ku), Some(u8::from(any)), "dilate r={r} at ({i},{j},{k})");
                }
            }
        }
    }
    // Opening never adds, closing never removes.
    let o = open(&v, 1.0).unwrap();
    let c = close(&v, 1.0).unwrap();
    for ((&x, &a), &b) in v.data().iter().zip(o.data()).zip(c.data()) {
        assert!(a <= x && b >= x);
    }
}

#[test]
fn closing_fills_gaps_narrower_than_two_radii() {
    // Two slabs 10 voxels thick with a gap of 1.0 mm (4 voxels of 0.25 mm) between them along i.
    let sp = [0.25, 0.5, 0.5];
    let mut v = Volume::filled([40, 20, 20], sp, 0u8).unwrap();
    for k in 0..20 {
        for j in 0..20 {
            for i in (8..18).chain(22..32) {
                let n = v.linear(i, j, k);
                v.data_mut()[n] = 1;
            }
        }
    }
    let gap = |m: &Volume<u8>| (18..22).all(|i| m.get(i, 10, 10) == Some(1));
    assert!(!gap(&v));
    assert!(gap(&close(&v, 0.6).unwrap()), "2r = 1.2 mm > 1.0 mm gap");
    assert!(!gap(&close(&v, 0.45).unwrap()), "2r = 0.9 mm < 1.0 mm gap");
    // Closing keeps the slabs' outer faces (extensive, no growth outside): voxel counts.
    let c = close(&v, 0.6).unwrap();
    assert_eq!(count(&c), 24 * 20 * 20);
}

#[test]
fn cavity_filling_gives_the_outer_ball() {
    // A hollow sphere: shell between 4 and 8 mm at 0.25 mm voxels, centre between voxels.
    let sp = [0.25; 3];
    let n = 72;
    let c = Point3::new(9.0 - 0.125, 9.0 - 0.125, 9.0 - 0.125);
    let mut v = Volume::from_data([n, n, n], sp, Point3::origin(), Matrix3::identity(), vec![0u8; n * n * n])
        .unwrap();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let r = (v.index_to_lps([i as f64, j as f64, k as f64]) - c).norm();
                let x = v.linear(i, j, k);
                v.data_mut()[x] = u8::from((4.0..=8.0).contains(&r));
            }
        }
    }
    let f = fill_cavities(&v, Connectivity::Face6);
    let vol = count(&f) as f64 * 0.25f64.powi(3);
    let want = 4.0 / 3.0 * std::f64::consts::PI * 8.0f64.powi(3);
    assert!((vol / want - 1.0).abs() < 0.01, "filled {vol} mm³ vs 4/3πR³ = {want}");
    let shell = count(&v) as f64 * 0.25f64.powi(3);
    let want_shell = 4.0 / 3.0 * std::f64::consts::PI * (8.0f64.powi(3) - 4.0f64.powi(3));
    assert!((shell / want_shell - 1.0).abs() < 0.01);
    // An empty mask stays empty (all background touches the border).
    assert_eq!(
        fill_cavities(&Volume::filled([5, 5, 5], sp, 0u8).unwrap(), Connectivity::Face6)
            .data()
            .iter()
            .sum::<u8>(),
        0
    );
}
