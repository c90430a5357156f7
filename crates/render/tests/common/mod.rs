//! Test meshes with known geometry.
#![allow(dead_code)]

use jawcad_core::Point3;
use jawcad_mesh::TriMesh;

/// An axis-aligned box `[lo, hi]`, outward-oriented, 12 triangles.
pub fn cuboid(lo: [f64; 3], hi: [f64; 3]) -> TriMesh {
    let p = |i: usize| {
        Point3::new(
            if i & 1 == 0 { lo[0] } else { hi[0] },
            if i & 2 == 0 { lo[1] } else { hi[1] },
            if i & 4 == 0 { lo[2] } else { hi[2] },
        )
    };
    let pos = (0..8).map(p).collect();
    let tris = vec![
        [0, 2, 1],
        [1, 2, 3], // z = lo
        [4, 5, 6],
        [5, 7, 6], // z = hi
        [0, 1, 4],
        [1, 5, 4], // y = lo
        [2, 6, 3],
        [3, 6, 7], // y = hi
        [0, 4, 2],
        [2, 4, 6], // x = lo
        [1, 3, 5],
        [3, 7, 5], // x = hi
    ];
    let m = TriMesh::new(pos, tris).unwrap();
    assert!(m.signed_volume() > 0.0, "cuboid must be outward");
    m
}

/// A flat square in the plane y = `y`, spanning `[x0, x1] × [z0, z1]`, facing −y (towards the Front view).
pub fn square_y(y: f64, x0: f64, x1: f64, z0: f64, z1: f64) -> TriMesh {
    let pos =
        vec![Point3::new(x0, y, z0), Point3::new(x1, y, z0), Point3::new(x1, y, z1), Point3::new(x0, y, z1)];
    TriMesh::new(pos, vec![[0, 1, 2], [0, 2, 3]]).unwrap()
}

/// An icosphere of radius `r` about `c` with `level` subdivisions (20 · 4^level triangles).
pub fn icosphere(c: [f64; 3], r: f64, level: u32) -> TriMesh {
    jawcad_mesh::primitives::icosphere(Point3::new(c[0], c[1], c[2]), r, level)
}

/// `../shared/data` beside the repository root, when present.
pub fn shared_data() -> Option<std::path::PathBuf> {
    let p = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"));
    p.is_dir().then(|| p.to_path_buf())
}

/// A minimal OBJ reader for the test data (`v` and `f` lines; faces fanned; `v/vt/vn` forms accepted).
pub fn load_obj(path: &std::path::Path) -> TriMesh {
    let text = std::fs::read_to_string(path).unwrap();
    let mut pos = Vec::new();
    let mut tris = Vec::new();
    for line in text.lines() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let c: Vec<f64> = it.take(3).map(|s| s.parse().unwrap()).collect();
                pos.push(Point3::new(c[0], c[1], c[2]));
            }
            Some("f") => {
                let idx: Vec<u32> = it
                    .map(|s| {
                        let i: i64 = s.split('/').next().unwrap().parse().unwrap();
                        (if i < 0 { pos.len() as i64 + i } else { i - 1 }) as u32
                    })
                    .collect();
                for k in 1..idx.len() - 1 {
                    tris.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            _ => {}
        }
    }
    TriMesh::new(pos, tris).unwrap()
}
