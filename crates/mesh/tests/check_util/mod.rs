//! Closed-form test meshes shared by the check and repair tests.
#![allow(dead_code)]

use jawcad_core::Point3;
use jawcad_mesh::TriMesh;
use std::collections::HashMap;

/// Axis-aligned cube of side `a` with its minimum corner at `o`, 12 outward triangles.
pub fn cube_at(a: f64, o: [f64; 3]) -> TriMesh {
    let mut p = Vec::new();
    for i in 0..8 {
        p.push(Point3::new(
            o[0] + a * (i & 1) as f64,
            o[1] + a * ((i >> 1) & 1) as f64,
            o[2] + a * ((i >> 2) & 1) as f64,
        ));
    }
    // Vertex i = x + 2y + 4z; faces counter-clockwise seen from outside.
    let t = vec![
        [0, 2, 1],
        [1, 2, 3], // z = 0
        [4, 5, 6],
        [5, 7, 6], // z = a
        [0, 1, 4],
        [1, 5, 4], // y = 0
        [2, 6, 3],
        [3, 6, 7], // y = a
        [0, 4, 2],
        [2, 4, 6], // x = 0
        [1, 3, 5],
        [3, 7, 5], // x = a
    ];
    TriMesh::new(p, t).unwrap()
}

/// Cube of side `a` at the origin.
pub fn cube(a: f64) -> TriMesh {
    cube_at(a, [0.0; 3])
}

/// Regular octahedron with vertices at distance `r` on the axes.
pub fn octahedron(r: f64) -> TriMesh {
    let p = vec![
        Point3::new(r, 0.0, 0.0),
        Point3::new(-r, 0.0, 0.0),
        Point3::new(0.0, r, 0.0),
        Point3::new(0.0, -r, 0.0),
        Point3::new(0.0, 0.0, r),
        Point3::new(0.0, 0.0, -r),
    ];
    let t = vec![[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]];
    TriMesh::new(p, t).unwrap()
}

/// Torus of radii `big` (centre circle) and `small` (tube), `n` segments around and `m` around the tube.
pub fn torus(big: f64, small: f64, n: u32, m: u32) -> TriMesh {
    let mut p = Vec::new();
    for i in 0..n {
        let u = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
        for j in 0..m {
            let v = 2.0 * std::f64::consts::PI * j as f64 / m as f64;
            let r = big + small * v.cos();
            p.push(Point3::new(r * u.cos(), r * u.sin(), small * v.sin()));
        }
    }
    let id = |i: u32, j: u32| (i % n) * m + (j % m);
    let mut t = Vec::new();
    for i in 0..n {
        for j in 0..m {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
    }
    TriMesh::new(p, t).unwrap()
}

/// UV sphere of radius `r`: poles on ±z, `n_lat` latitude bands (rings at polar angles
/// `k π / n_lat`, k = 1..n_lat-1) and `n_lon` longitudes. Vertex 0 is the north pole, then the
/// rings from north to south, then the south pole. Outward.
pub fn uv_sphere(r: f64, n_lat: u32, n_lon: u32) -> TriMesh {
    let mut p = vec![Point3::new(0.0, 0.0, r)];
    for k in 1..n_lat {
        let th = std::f64::consts::PI * k as f64 / n_lat as f64;
        for j in 0..n_lon {
            let ph = 2.0 * std::f64::consts::PI * j as f64 / n_lon as f64;
            p.push(Point3::new(r * th.sin() * ph.cos(), r * th.sin() * ph.sin(), r * th.cos()));
        }
    }
    p.push(Point3::new(0.0, 0.0, -r));
    let south = p.len() as u32 - 1;
    let ring = |k: u32, j: u32| 1 + (k - 1) * n_lon + (j % n_lon);
    let mut t = Vec::new();
    for j in 0..n_lon {
        t.push([0, ring(1, j), ring(1, j + 1)]);
    }
    for k in 1..n_lat - 1 {
        for j in 0..n_lon {
            let (a, b, c, d) = (ring(k, j), ring(k + 1, j), ring(k + 1, j + 1), ring(k, j + 1));
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
    }
    for j in 0..n_lon {
        t.push([ring(n_lat - 1, j), south, ring(n_lat - 1, j + 1)]);
    }
    TriMesh::new(p, t).unwrap()
}

/// Removes the triangles with a vertex strictly north of ring `k` (polar angle `k π / n_lat`):
/// the cap above that ring, leaving a hole bounded by ring `k`'s `n_lon` vertices.
pub fn remove_north_cap(m: &mut TriMesh, r: f64, n_lat: u32, k: u32) {
    let z = r * (std::f64::consts::PI * k as f64 / n_lat as f64).cos();
    remove_where(m, |p| p.z > z + 1e-9 * r);
}

/// Removes the triangles with a vertex strictly south of ring `k`.
pub fn remove_south_cap(m: &mut TriMesh, r: f64, n_lat: u32, k: u32) {
    let z = r * (std::f64::consts::PI * k as f64 / n_lat as f64).cos();
    remove_where(m, |p| p.z < z - 1e-9 * r);
}

fn remove_where(m: &mut TriMesh, f: impl Fn(&Point3) -> bool) {
    let keep: Vec<bool> = (0..m.n_triangles()).map(|t| !m.triangle(t).iter().any(&f)).collect();
    m.retain_triangles(&keep);
    m.remove_unreferenced_vertices();
}

/// Every triangle with its own three vertices (an STL-style soup).
pub fn soup(m: &TriMesh) -> TriMesh {
    let mut p = Vec::new();
    let mut t = Vec::new();
    for i in 0..m.n_triangles() {
        let c = m.triangle(i);
        let b = p.len() as u32;
        p.extend_from_slice(&c);
        t.push([b, b + 1, b + 2]);
    }
    TriMesh::new(p, t).unwrap()
}

/// The mesh with every triangle reversed.
pub fn inverted(m: &TriMesh) -> TriMesh {
    let t = m.triangles().iter().map(|t| [t[0], t[2], t[1]]).collect();
    TriMesh::new(m.positions().to_vec(), t).unwrap()
}

/// Checks that every directed edge occurs once and its reverse once (closed, consistently
/// oriented, edge-manifold), that every vertex fan is a single cycle (vertex-manifold), and
/// returns the Euler characteristic V - E + F over the referenced vertices.
pub fn assert_closed_manifold(m: &TriMesh) -> i64 {
    let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
    for t in m.triangles() {
        assert!(t[0] != t[1] && t[1] != t[2] && t[0] != t[2], "degenerate triangle {t:?}");
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    for (&(a, b), &c) in &directed {
        assert_eq!(c, 1, "directed edge {a}->{b} used {c} times");
        assert_eq!(directed.get(&(b, a)), Some(&1), "edge {a}-{b} is a boundary");
    }
    // Fans: next-of map per vertex must form one cycle.
    let mut fan: HashMap<u32, Vec<(u32, u32)>> = HashMap::new();
    for t in m.triangles() {
        for k in 0..3 {
            fan.entry(t[k]).or_default().push((t[(k + 1) % 3], t[(k + 2) % 3]));
        }
    }
    for (v, f) in &fan {
        let next: HashMap<u32, u32> = f.iter().map(|&(a, b)| (a, b)).collect();
        let start = f[0].0;
        let mut cur = start;
        let mut steps = 0;
        loop {
            cur = next[&cur];
            steps += 1;
            if cur == start || steps > f.len() {
                break;
            }
        }
        assert_eq!(steps, f.len(), "vertex {v} has several fans");
    }
    fan.len() as i64 - (directed.len() / 2) as i64 + m.n_triangles() as i64
}
