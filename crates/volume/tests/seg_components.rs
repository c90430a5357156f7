//! Connected components (ctseg): counts on constructed shapes, agreement with an independent
//! breadth-first labelling on a random mask for every connectivity, seeds, and thread independence.

use jawcad_core::{Matrix3, Point3};
use jawcad_volume::components::{keep_at_seed, keep_largest, label_components, Connectivity};
use jawcad_volume::{SegError, Volume};
use std::collections::VecDeque;

fn boxes(dims: [usize; 3], boxes: &[([usize; 3], [usize; 3])]) -> Volume<u8> {
    let mut v = Volume::filled(dims, [1.0; 3], 0u8).unwrap();
    for (lo, hi) in boxes {
        for k in lo[2]..=hi[2] {
            for j in lo[1]..=hi[1] {
                for i in lo[0]..=hi[0] {
                    let n = v.linear(i, j, k);
                    v.data_mut()[n] = 1;
                }
            }
        }
    }
    v
}

const ALL: [Connectivity; 3] = [Connectivity::Face6, Connectivity::Edge18, Connectivity::Vertex26];

#[test]
fn cubes_touching_at_a_corner_an_edge_and_a_face() {
    let corner = boxes([8, 8, 8], &[([1, 1, 1], [3, 3, 3]), ([4, 4, 4], [6, 6, 6])]);
    let edge = boxes([8, 8, 8], &[([1, 1, 1], [3, 3, 3]), ([4, 4, 1], [6, 6, 3])]);
    let face = boxes([8, 8, 8], &[([1, 1, 1], [3, 3, 3]), ([4, 1, 1], [6, 3, 3])]);
    let counts = |m: &Volume<u8>| ALL.map(|c| label_components(m, c).count());
    assert_eq!(counts(&corner), [2, 2, 1]);
    assert_eq!(counts(&edge), [2, 1, 1]);
    assert_eq!(counts(&face), [1, 1, 1]);
    let c = label_components(&corner, Connectivity::Face6);
    assert_eq!(c.sizes[1..], [27, 27]);
    assert_eq!(c.sizes[0], 512 - 54);
    // Scan order: the first voxel (1,1,1) belongs to label 1.
    assert_eq!(c.labels[corner.linear(1, 1, 1)], 1);
    assert_eq!(c.labels[corner.linear(6, 6, 6)], 2);
}

/// Independent reference: breadth-first search, labels in scan order of first voxel.
fn bfs_labels(m: &Volume<u8>, conn: Connectivity) -> Vec<u32> {
    let [nx, ny, nz] = m.dims();
    let mut lab = vec![0u32; m.len()];
    let mut next = 0;
    let mut q = VecDeque::new();
    let ok = |d: [i32; 3]| {
        let s = d[0].abs() + d[1].abs() + d[2].abs();
        match conn {
            Connectivity::Face6 => s == 1,
            Connectivity::Edge18 => (1..=2).contains(&s),
            _ => s >= 1,
        }
    };
    for start in 0..m.len() {
        if m.data()[start] == 0 || lab[start] != 0 {
            continue;
        }
        next += 1;
        lab[start] = next;
        q.push_back(start);
        while let Some(c) = q.pop_front() {
            let (i, j, k) = ((c % nx) as i32, ((c / nx) % ny) as i32, (c / (nx * ny)) as i32);
            for dk in -1..=1 {
                for dj in -1..=1 {
                    for di in -1..=1 {
                        let (a, b, e) = (i + di, j + dj, k + dk);
                        if !ok([di, dj, dk])
                            || a < 0
                            || b < 0
                            || e < 0
                            || a >= nx as i32
                            || b >= ny as i32
                            || e >= nz as i32
                        {
                            continue;
                        }
                        let n = a as usize + nx * (b as usize + ny * e as usize);
                        if m.data()[n] != 0 && lab[n] == 0 {
                            lab[n] = next;
                            q.push_back(n);
                        }
                    }
                }
            }
        }
    }
    lab
}

fn random_mask(dims: [usize; 3], density: f64, seed: u64) -> Volume<u8> {
    let mut s = seed;
    let mut v = Volume::filled(dims, [0.7, 0.7, 1.5], 0u8).unwrap();
    for x in v.data_mut() {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        *x = u8::from(((s >> 33) as f64 / (1u64 << 31) as f64) < density);
    }
    v
}

#[test]
fn labels_equal_breadth_first_search_for_every_connectivity() {
    for (n, density) in [0.25, 0.35, 0.5].into_iter().enumerate() {
        let m = random_mask([23, 17, 11], density, n as u64 + 7);
        for c in ALL {
            let got = label_components(&m, c);
            let want = bfs_labels(&m, c);
            assert_eq!(got.labels, want, "density {density}, {c:?}");
            let nl = *want.iter().max().unwrap() as usize;
            assert_eq!(got.count(), nl);
            for l in 1..=nl {
                assert_eq!(got.sizes[l], want.iter().filter(|&&x| x as usize == l).count() as u64);
            }
        }
    }
}

#[test]
fn labels_do_not_depend_on_the_thread_count() {
    let m = random_mask([64, 48, 40], 0.4, 3);
    let run = |t: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .unwrap()
            .install(|| label_components(&m, Connectivity::Vertex26))
    };
    assert_eq!(run(1), run(3));
}

fn two_balls() -> Volume<u8> {
    // Balls of radius 4 and 6 mm at 0.5 mm voxels, 2 mm apart.
    let mut v = Volume::from_data(
        [60, 30, 30],
        [0.5; 3],
        Point3::new(-10.0, 0.0, 0.0),
        Matrix3::identity(),
        vec![0u8; 54000],
    )
    .unwrap();
    let [nx, ny, nz] = v.dims();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let p = v.index_to_lps([i as f64, j as f64, k as f64]);
                let small = (p - Point3::new(-2.0, 7.5, 7.5)).norm() <= 4.0;
                let big = (p - Point3::new(10.0, 7.5, 7.5)).norm() <= 6.0;
                let n = v.linear(i, j, k);
                v.data_mut()[n] = u8::from(small || big);
            }
        }
    }
    v
}

fn count_ball(r_vox: f64) -> usize {
    let n = r_vox.ceil() as i32;
    let mut c = 0;
    for k in -n..=n {
        for j in -n..=n {
            for i in -n..=n {
                c += usize::from(f64::from(i * i + j * j + k * k) <= r_vox * r_vox);
            }
        }
    }
    c
}

#[test]
fn largest_and_seeded_components() {
    let v = two_balls();
    let big = keep_largest(&v, Connectivity::Face6);
    let nb = big.data().iter().filter(|&&x| x == 1).count();
    assert_eq!(nb, count_ball(12.0));
    assert_eq!(big.get(40, 15, 15), Some(1));
    let small = keep_at_seed(&v, &Point3::new(-2.0, 7.5, 7.5), Connectivity::Face6).unwrap();
    assert_eq!(small.data().iter().filter(|&&x| x == 1).count(), count_ball(8.0));
    // 1 mm off the small ball's surface: snaps to it.
    let near = keep_at_seed(&v, &Point3::new(-7.0, 7.5, 7.5), Connectivity::Face6).unwrap();
    assert_eq!(near, small);
    // Far from any bone, and outside the volume: clear errors.
    let far = keep_at_seed(&v, &Point3::new(4.0, 0.5, 0.5), Connectivity::Face6);
    assert!(matches!(far, Err(SegError::SeedOnBackground { .. })), "{far:?}");
    let out = keep_at_seed(&v, &Point3::new(4.0, 7.5, 40.0), Connectivity::Face6);
    assert!(matches!(out, Err(SegError::SeedOutside { .. })), "{out:?}");
    assert!(out.unwrap_err().to_string().contains("outside the volume"));
}
