//! Exhaustive consistency of the marching-cubes case table: for every one of the 2¹² sign patterns of
//! two cubes sharing a face (along each axis), the surface is closed and edge-manifold. Every edge of
//! a marching-cubes surface lies in one cube or on one face shared by two cubes, so this covers every
//! way two cubes can disagree.

use jawcad_core::Point3;
use jawcad_volume::isosurface::{isosurface_fn, Inside, IsoOptions};
use std::collections::HashMap;

fn check_closed(m: &jawcad_mesh::TriMesh, what: &str) -> i64 {
    let mut dir: HashMap<(u32, u32), u32> = HashMap::new();
    for t in m.triangles() {
        assert!(t[0] != t[1] && t[1] != t[2] && t[0] != t[2], "{what}: degenerate triangle");
        for k in 0..3 {
            *dir.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    let mut e = 0;
    for (&(a, b), &n) in &dir {
        assert!(
            n == 1 && dir.get(&(b, a)) == Some(&1),
            "{what}: edge {a}-{b} not shared by two opposite triangles"
        );
        e += (a < b) as i64;
    }
    m.n_vertices() as i64 - e + m.n_triangles() as i64
}

#[test]
fn iso_every_two_cube_configuration_is_closed() {
    for axis in 0..3 {
        let mut dims = [2usize, 2, 2];
        dims[axis] = 3;
        for bits in 0u32..(1 << 12) {
            let f = |i: usize, j: usize, k: usize| {
                let n = i + dims[0] * (j + dims[1] * k);
                if (bits >> n) & 1 == 1 {
                    1.0
                } else {
                    -1.0
                }
            };
            for inside in [Inside::Above, Inside::Below] {
                let m = isosurface_fn(dims, [1.0; 3], Point3::origin(), f, &IsoOptions { iso: 0.0, inside });
                let chi = check_closed(&m, &format!("axis {axis} bits {bits:012b} {inside:?}"));
                // Each closed component has even Euler characteristic (2 − 2g).
                assert_eq!(chi % 2, 0);
                if bits.count_ones() == 1 && inside == Inside::Above {
                    assert_eq!((m.n_triangles(), chi), (8, 2), "a single voxel is an octahedron");
                }
                assert!(m.signed_volume() >= 0.0);
            }
        }
    }
}
