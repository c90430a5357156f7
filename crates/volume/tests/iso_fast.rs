//! The fast integer path of `isosurface` (i16 CT volumes, u8 masks) against the generic `f64` path,
//! which the exhaustive and analytic tests check independently: the two must give the same mesh,
//! vertex for vertex and triangle for triangle, on fields built to stress the row trimming (objects
//! touching every face of the volume, single voxels, rows full of bone, non-integer iso values,
//! reflecting direction matrices), and the same for any thread count.

use jawcad_core::{Matrix3, Point3};
use jawcad_volume::isosurface::{isosurface, isosurface_generic, Inside, IsoOptions};
use jawcad_volume::Volume;

/// A deterministic pseudo-random generator (SplitMix64), so the fields need no dependency.
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn blobby_i16(dims: [usize; 3], seed: u64) -> Vec<i16> {
    let mut s = seed;
    let centres: Vec<[f64; 4]> = (0..6)
        .map(|_| {
            let mut r = || (splitmix(&mut s) % 10_000) as f64 / 10_000.0;
            [r() * dims[0] as f64, r() * dims[1] as f64, r() * dims[2] as f64, 2.0 + r() * 6.0]
        })
        .collect();
    let mut out = Vec::with_capacity(dims[0] * dims[1] * dims[2]);
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let mut v = -1000.0f64;
                for c in &centres {
                    let d =
                        ((i as f64 - c[0]).powi(2) + (j as f64 - c[1]).powi(2) + (k as f64 - c[2]).powi(2))
                            .sqrt();
                    v = v.max(1500.0 * (1.0 - d / c[3]));
                }
                // Salt: isolated bright voxels and a noisy texture.
                let n = splitmix(&mut s);
                if n.is_multiple_of(97) {
                    v = 1200.0;
                }
                v += (n % 41) as f64 - 20.0;
                out.push(v.clamp(-1024.0, 3000.0) as i16);
            }
        }
    }
    out
}

fn both(vol: &Volume<i16>, iso: f64) {
    let opts = IsoOptions { iso, inside: Inside::Above };
    let fast = isosurface(vol, &opts);
    let generic = isosurface_generic(vol, &opts);
    assert!(
        fast == generic,
        "fast and generic paths differ at iso {iso} ({} vs {} triangles)",
        fast.n_triangles(),
        generic.n_triangles()
    );
}

#[test]
fn iso_fast_equals_generic_on_blobs_touching_the_border() {
    for (seed, dims) in
        [(1u64, [37usize, 29, 23]), (2, [9, 70, 11]), (3, [64, 8, 40]), (4, [1, 5, 7]), (5, [20, 1, 1])]
    {
        let data = blobby_i16(dims, seed);
        let vol =
            Volume::from_data(dims, [0.3, 0.4, 0.5], Point3::new(-3.0, 7.0, 11.0), Matrix3::identity(), data)
                .unwrap();
        for iso in [450.0, 150.5, -999.7, 1199.0, 2999.0, 3000.0, 40000.0] {
            both(&vol, iso);
        }
    }
}

#[test]
fn iso_fast_equals_generic_with_a_reflecting_direction_and_full_rows() {
    let dims = [24usize, 17, 13];
    let mut data = blobby_i16(dims, 9);
    // A slab of bone filling whole rows and the whole first layer.
    for j in 0..dims[1] {
        for i in 0..dims[0] {
            data[i + dims[0] * j] = 2000;
            data[i + dims[0] * (j + dims[1] * 6)] = 2000;
        }
    }
    let dir = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
    let vol = Volume::from_data(dims, [0.5, 0.5, 1.25], Point3::new(10.0, -4.0, 2.0), dir, data).unwrap();
    both(&vol, 450.0);
    let m = isosurface(&vol, &IsoOptions { iso: 450.0, inside: Inside::Above });
    assert!(m.signed_volume() > 0.0, "outward in a left-handed frame");
}

#[test]
fn iso_fast_equals_generic_for_every_two_cube_configuration() {
    // The exhaustive configurations of tests/iso_exhaustive.rs, as i16 volumes through the fast path.
    for axis in 0..3 {
        let mut dims = [2usize, 2, 2];
        dims[axis] = 3;
        for bits in 0u32..(1 << 12) {
            let data: Vec<i16> = (0..12).map(|n| if (bits >> n) & 1 == 1 { 1000 } else { -1000 }).collect();
            let vol = Volume::from_data(dims, [1.0; 3], Point3::origin(), Matrix3::identity(), data).unwrap();
            both(&vol, 0.0);
        }
    }
}

#[test]
fn iso_fast_u8_mask_equals_generic_and_is_thread_count_independent() {
    let dims = [41usize, 33, 29];
    let data: Vec<u8> = blobby_i16(dims, 17).iter().map(|&v| (v > 300) as u8).collect();
    let vol = Volume::from_data(dims, [0.3; 3], Point3::origin(), Matrix3::identity(), data).unwrap();
    let opts = IsoOptions { iso: 0.5, inside: Inside::Above };
    let generic = isosurface_generic(&vol, &opts);
    for threads in [1, 2, 5] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let fast = pool.install(|| isosurface(&vol, &opts));
        assert!(fast == generic, "u8 mask with {threads} threads");
    }
    assert!(!generic.is_empty());
}
