//! Filters (ctseg): the Gaussian against its closed-form kernel and against scipy, the median against
//! scipy and a brute-force 27-sample median, and histogram equalisation's uniform output CDF.

use jawcad_volume::filter::{
    equalize_histogram, gaussian, median, EqualizeOptions, FilterScope, GaussianOptions, MedianOptions,
};
use jawcad_volume::threshold::{threshold, HuRange};
use jawcad_volume::Volume;

// Recorded with: /work/main/.venv/bin/python tools/reference/seg_filters_scipy.py (scipy 1.17.1).
// Input: the 7×6×3 volume of `pattern()`; values listed i fastest.
const GAUSS_SLICE: [f64; 126] = [
    -675.2637, -138.0745, 70.2324, -66.3814, 141.9255, 350.2324, 10.8078, -617.1892, -80.0000, 128.3069,
    -8.3069, 200.0000, 408.3069, 68.8823, -537.1892, 0.0000, 208.3069, 71.6931, 134.2796, 248.0546, 3.1619,
    -457.1892, 80.0000, 288.3069, 151.6931, -25.9727, -68.0546, -157.0904, -377.1892, 160.0000, 368.3069,
    231.6931, -91.6931, -228.3069, -222.8108, -319.1147, 218.0745, 426.3814, 289.7676, -33.6186, -170.2324,
    -164.7363, 384.7363, 390.2324, 253.6186, -69.7676, -206.3814, 1.9255, 539.1147, 297.0904, 208.0546,
    165.9727, -11.6931, -148.3069, 60.0000, 597.1892, 136.8381, -108.0546, 5.7204, 68.3069, -68.3069,
    140.0000, 677.1892, 71.1177, -268.3069, -60.0000, 148.3069, 11.6931, 74.2796, 371.2165, 151.1177,
    -188.3069, 20.0000, 228.3069, 91.6931, -85.9727, -185.1449, 209.1922, -130.2324, 78.0745, 286.3814,
    149.7676, -173.6186, -513.0431, -495.2637, 41.9255, 250.2324, 113.6186, -209.7676, -346.3814, -340.8853,
    -437.1892, 100.0000, 308.3069, 171.6931, -151.6931, -288.3069, -282.8108, -357.1892, 180.0000, 388.3069,
    251.6931, -71.6931, -208.3069, -202.8108, -277.1892, 114.2796, 228.0546, 185.9727, 8.3069, -128.3069,
    -122.8108, -197.1892, -45.9727, -88.0546, 25.7204, 88.3069, -48.3069, -42.8108, -139.1147, -133.6186,
    -270.2324, -61.9255, 146.3814, 9.7676, 15.2637,
];
const GAUSS_3D: [f64; 126] = [
    -384.7510, 6.7178, 120.4928, -67.3095, 46.4655, 254.7724, 155.6002, -366.6139, -1.0533, 138.6299,
    -9.2349, 104.5400, 312.8469, 213.6747, -352.4595, -29.6144, 152.7843, 70.7651, 78.7570, 218.4402,
    187.8917, -312.3969, -15.4600, 192.8469, 150.7651, -15.6497, -29.0452, -12.2980, -232.3969, 64.5400,
    272.8469, 230.7651, -41.4327, -189.2976, -212.4878, -174.3224, 122.6145, 330.9214, 288.8396, 16.6418,
    -171.1604, -260.1963, -146.9569, 149.9800, 202.4301, -18.5792, -111.8495, 1.9255, 153.1420, -154.7280,
    99.4935, 194.6590, 39.4954, -53.7750, 60.0000, 211.2165, -183.2890, 0.5065, 166.0979, 119.4954, -13.7123,
    74.1544, 251.2791, -169.1347, -67.9919, 114.4067, 159.5580, 0.4420, -20.2523, 91.0268, -89.1347,
    -53.8376, 85.8456, 173.7123, 40.5046, -114.6590, -156.4586, -31.0602, -35.7004, 78.0745, 191.8495,
    98.5792, -122.4301, -272.7908, -254.0833, 137.3855, 251.1604, 63.3582, -208.8396, -250.9214, -99.7049,
    -235.9462, 129.6144, 269.2976, 121.4327, -150.7651, -192.8469, -41.6304, -221.7918, 101.0533, 283.4519,
    201.4327, -70.7651, -112.8469, 38.3696, -181.7292, 9.4247, 149.1078, 175.6497, 9.2349, -72.7843, 12.5866,
    -101.7292, -84.9820, -58.4402, 81.2430, 89.2349, -58.6299, -81.8201, -43.6547, -132.6905, -174.7724,
    33.5345, 147.3095, -40.4928, -129.5286,
];
const MEDIAN_SLICE: [f64; 126] = [
    -820.0, -160.0, -160.0, 120.0, 120.0, 120.0, -260.0, -740.0, -80.0, -80.0, 200.0, 200.0, 200.0, -180.0,
    -660.0, 0.0, 0.0, 280.0, 200.0, 200.0, -180.0, -580.0, 80.0, 80.0, 360.0, -300.0, -20.0, -100.0, -500.0,
    160.0, 160.0, 440.0, -300.0, -20.0, -100.0, -500.0, 240.0, 240.0, 520.0, -220.0, 60.0, -20.0, 240.0,
    160.0, 440.0, -300.0, -20.0, -20.0, 720.0, 240.0, 160.0, 440.0, -220.0, 60.0, 60.0, 720.0, 320.0, -60.0,
    -60.0, -140.0, 140.0, 140.0, 800.0, 320.0, -60.0, -60.0, -60.0, 220.0, 140.0, 300.0, 400.0, 20.0, 20.0,
    20.0, 300.0, -360.0, 220.0, 480.0, 100.0, 100.0, 100.0, 380.0, -360.0, -820.0, -640.0, 20.0, 20.0, 300.0,
    -440.0, -160.0, -160.0, -560.0, 100.0, 100.0, 380.0, -360.0, -80.0, -160.0, -480.0, 180.0, 180.0, 460.0,
    -280.0, 0.0, -80.0, -400.0, 180.0, 180.0, 460.0, -200.0, 80.0, 0.0, -320.0, -320.0, -40.0, -40.0, -120.0,
    160.0, 80.0, -320.0, -320.0, -40.0, -40.0, -40.0, 240.0, 160.0,
];

fn pattern() -> Volume<i16> {
    let (nx, ny, nz) = (7usize, 6usize, 3usize);
    let mut d = Vec::new();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                d.push((((37 * i + 101 * j + 53 * k) % 97) * 20) as i16 - 900);
            }
        }
    }
    Volume::from_data([nx, ny, nz], [0.5, 0.5, 1.0], Default::default(), jawcad_core::Matrix3::identity(), d)
        .unwrap()
}

#[test]
fn gaussian_3x3_impulse_matches_closed_form_kernel() {
    let mut v = Volume::<i16>::filled([5, 5, 3], [1.0; 3], 0).unwrap();
    let c = v.linear(2, 2, 1);
    v.data_mut()[c] = 10000;
    // sigma = 1, 3 taps: w(t) = exp(-t²/2) / (1 + 2 exp(-1/2)).
    let e = (-0.5f64).exp();
    let w0 = 1.0 / (1.0 + 2.0 * e);
    let w1 = e * w0;
    let g = gaussian(&v, &GaussianOptions::default());
    let at = |i, j, k| f64::from(g.get(i, j, k).unwrap());
    assert_eq!(at(2, 2, 1), (1e4 * w0 * w0).round());
    assert_eq!(at(1, 2, 1), (1e4 * w0 * w1).round());
    assert_eq!(at(2, 3, 1), (1e4 * w0 * w1).round());
    assert_eq!(at(3, 3, 1), (1e4 * w1 * w1).round());
    assert_eq!(at(0, 2, 1), 0.0);
    // Per slice: the neighbouring slices are untouched.
    assert_eq!(at(2, 2, 0), 0.0);
    let g3 = gaussian(&v, &GaussianOptions { scope: FilterScope::Volume3d, ..Default::default() });
    assert_eq!(f64::from(g3.get(2, 2, 1).unwrap()), (1e4 * w0 * w0 * w0).round());
    assert_eq!(f64::from(g3.get(2, 2, 0).unwrap()), (1e4 * w0 * w0 * w1).round());
    assert_eq!(f64::from(g3.get(3, 3, 2).unwrap()), (1e4 * w1 * w1 * w1).round());
    // 3-D across the boundary of the filter's 8-slice work units (slices 7 and 8).
    let mut t = Volume::<i16>::filled([5, 5, 20], [1.0; 3], 0).unwrap();
    let c = t.linear(2, 2, 8);
    t.data_mut()[c] = 10000;
    let t3 = gaussian(&t, &GaussianOptions { scope: FilterScope::Volume3d, ..Default::default() });
    for (k, wk) in [(7, w1), (8, w0), (9, w1)] {
        assert_eq!(f64::from(t3.get(2, 2, k).unwrap()), (1e4 * w0 * w0 * wk).round(), "slice {k}");
        assert_eq!(f64::from(t3.get(1, 2, k).unwrap()), (1e4 * w1 * w0 * wk).round(), "slice {k}");
    }
    assert_eq!(t3.get(2, 2, 6), Some(0));
    // Mass is kept (a Gaussian normalised to 1, no voxel near the edge).
    let sum: i64 = g.data().iter().map(|&x| i64::from(x)).sum();
    assert!((sum - 10000).abs() <= 9, "sum {sum}");
}

#[test]
fn gaussian_matches_scipy_nearest_truncate_1() {
    let v = pattern();
    let g = gaussian(&v, &GaussianOptions::default());
    for (n, (&a, &r)) in g.data().iter().zip(GAUSS_SLICE.iter()).enumerate() {
        assert!((f64::from(a) - r).abs() <= 0.5 + 1e-3, "per slice, voxel {n}: {a} vs scipy {r}");
    }
    let g3 = gaussian(&v, &GaussianOptions { scope: FilterScope::Volume3d, ..Default::default() });
    for (n, (&a, &r)) in g3.data().iter().zip(GAUSS_3D.iter()).enumerate() {
        assert!((f64::from(a) - r).abs() <= 0.5 + 1e-3, "3-D, voxel {n}: {a} vs scipy {r}");
    }
}

#[test]
fn median_3x3_matches_scipy_and_removes_salt() {
    let v = pattern();
    let m = median(&v, &MedianOptions::default());
    for (n, (&a, &r)) in m.data().iter().zip(MEDIAN_SLICE.iter()).enumerate() {
        assert_eq!(f64::from(a), r, "voxel {n}");
    }
    // The general (selection) path with radius 1 per slice is not used for 3×3; check the 5×5 path on
    // a constant slice with salt: every isolated spike goes.
    let mut s = Volume::<i16>::filled([20, 16, 2], [0.4; 3], 100).unwrap();
    for (n, x) in s.data_mut().iter_mut().enumerate() {
        if n % 7 == 3 {
            *x = 3000; // at most one spike in any 3 consecutive voxels of a row: 3 of 9 at most
        }
    }
    let m3 = median(&s, &MedianOptions::default());
    assert!(m3.data().iter().all(|&x| x == 100));
    let m5 = median(&s, &MedianOptions { radius_vox: 2, ..Default::default() });
    assert!(m5.data().iter().all(|&x| x == 100));
}

#[test]
fn median_3d_matches_brute_force() {
    let v = pattern();
    let m = median(&v, &MedianOptions { radius_vox: 1, scope: FilterScope::Volume3d });
    let [nx, ny, nz] = v.dims();
    let cl = |x: isize, n: usize| x.clamp(0, n as isize - 1) as usize;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let mut w = Vec::new();
                for dk in -1..=1 {
                    for dj in -1..=1 {
                        for di in -1..=1 {
                            w.push(
                                v.get(
                                    cl(i as isize + di, nx),
                                    cl(j as isize + dj, ny),
                                    cl(k as isize + dk, nz),
                                )
                                .unwrap(),
                            );
                        }
                    }
                }
                w.sort();
                assert_eq!(m.get(i, j, k).unwrap(), w[13], "({i}, {j}, {k})");
            }
        }
    }
}

#[test]
fn equalisation_gives_uniform_cdf_and_a_monotone_map() {
    // A skewed histogram: v = floor(2000 · u³) for u uniform on a grid, so low values dominate.
    let n = 64 * 64 * 4;
    let d: Vec<i16> =
        (0..n).map(|t| (2000.0 * ((t as f64 + 0.5) / n as f64).powi(3)).floor() as i16).collect();
    let v = Volume::from_data([64, 64, 4], [0.5; 3], Default::default(), jawcad_core::Matrix3::identity(), d)
        .unwrap();
    let opts = EqualizeOptions { bins: 256, output_range: Some([0, 255]), ..Default::default() };
    let (e, map) = equalize_histogram(&v, &opts);
    assert_eq!(map.n_histogram, n as u64);
    assert!(map.lut.windows(2).all(|w| w[0] <= w[1]), "map not monotone");
    // Output CDF ≈ uniform (Gonzalez & Woods' map sends the lowest value, a fraction c0 of the voxels,
    // to level 0 and spreads the rest evenly): F(q) = c0 + (1 − c0)·q/255, within the largest single
    // input value's share of the voxels (value 1 holds 2.1 %).
    let c0 = v.data().iter().filter(|&&x| x == 0).count() as f64 / n as f64;
    assert!((c0 - 0.079).abs() < 0.002, "c0 {c0}");
    let mut sorted: Vec<i16> = e.data().to_vec();
    sorted.sort();
    for q in [32i16, 64, 128, 192, 224] {
        let frac = sorted.partition_point(|&x| x <= q) as f64 / n as f64;
        let want = c0 + (1.0 - c0) * f64::from(q) / 255.0;
        assert!((frac - want).abs() < 0.022, "level {q}: cdf {frac}, uniform {want}");
    }
    // A threshold carried through the map keeps every voxel it kept before; the only extra voxels
    // share an output level with a bound (the map is flat there: 256 levels for 2000 values).
    let r = HuRange { min_hu: 1000.0, max_hu: 1600.0 };
    let a = threshold(&v, &r);
    let b = threshold(&e, &map.map_range(&r));
    let mut extra = 0;
    for ((&x, &y), (&hu, &eq)) in a.data().iter().zip(b.data()).zip(v.data().iter().zip(e.data())) {
        assert!(!(x == 1 && y == 0), "voxel of {hu} HU lost");
        if x == 0 && y == 1 {
            extra += 1;
            assert!(
                (hu <= 1000 && eq == map.apply(1001)) || (hu > 1600 && eq == map.apply(1600)),
                "voxel of {hu} HU (level {eq}) gained"
            );
        }
    }
    assert!(extra > 0 && extra < 100, "{extra} voxels gained");
    assert!(a.data().iter().map(|&x| x as usize).sum::<usize>() > 1000);
}
