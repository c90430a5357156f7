//! Test meshes with known geometry.
#![allow(dead_code)]

use jawcad_core::Point3;
use jawcad_mesh::TriMesh;
use std::collections::HashMap;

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
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<[f64; 3]> = vec![
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ];
    let norm = |p: [f64; 3]| {
        let l = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        [p[0] / l, p[1] / l, p[2] / l]
    };
    for p in &mut v {
        *p = norm(*p);
    }
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..level {
        let mut cache: HashMap<(u32, u32), u32> = HashMap::new();
        let mut mid = |a: u32, b: u32, v: &mut Vec<[f64; 3]>| {
            let key = (a.min(b), a.max(b));
            *cache.entry(key).or_insert_with(|| {
                let (p, q) = (v[a as usize], v[b as usize]);
                v.push(norm([p[0] + q[0], p[1] + q[1], p[2] + q[2]]));
                (v.len() - 1) as u32
            })
        };
        let mut nf = Vec::with_capacity(f.len() * 4);
        for &[a, b, c] in &f {
            let ab = mid(a, b, &mut v);
            let bc = mid(b, c, &mut v);
            let ca = mid(c, a, &mut v);
            nf.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = nf;
    }
    let pos = v.iter().map(|p| Point3::new(c[0] + r * p[0], c[1] + r * p[1], c[2] + r * p[2])).collect();
    let m = TriMesh::new(pos, f).unwrap();
    assert!(m.signed_volume() > 0.0, "icosphere must be outward");
    m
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
