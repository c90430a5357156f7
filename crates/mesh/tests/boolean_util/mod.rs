//! Shared constructions of the boolean tests and benchmark: a curved bone plate and countersunk
//! screw-hole cutters, built the same way as `tools/reference/boolean_peer.py` builds them for
//! manifold3d (the same vertices and triangles, up to rounding of the last bit).
#![allow(dead_code)]

use jawcad_core::{Point3, Vector3};
use jawcad_mesh::TriMesh;

/// Plate length, thickness, width (mm) and bending radius (mm), as the peers' benchmark.
pub const PLATE_L: f64 = 126.0;
/// Plate thickness (mm).
pub const PLATE_T: f64 = 2.0;
/// Plate width (mm).
pub const PLATE_W: f64 = 6.0;
/// Bending radius (mm).
pub const PLATE_R: f64 = 40.0;
/// Grid cells along the length, thickness and width.
pub const PLATE_N: [usize; 3] = [277, 5, 14];
/// Rim segments of a cutter.
pub const HOLE_SEG: usize = 48;

/// The bend of the peers' benchmark: (x, y, z) ↦ ((R + y) sin(x/R), (R + y) cos(x/R) − R, z).
pub fn bend(p: [f64; 3]) -> Point3 {
    let th = p[0] / PLATE_R;
    let r = PLATE_R + p[1];
    Point3::new(r * th.sin(), r * th.cos() - PLATE_R, p[2])
}

/// The box [−L/2, L/2] × [0, T] × [−W/2, W/2] with every face gridded (`PLATE_N` cells), bent.
pub fn plate() -> TriMesh {
    let [nx, ny, nz] = PLATE_N;
    let lo = [-PLATE_L / 2.0, 0.0, -PLATE_W / 2.0];
    let hi = [PLATE_L / 2.0, PLATE_T, PLATE_W / 2.0];
    let n = [nx, ny, nz];
    let coord = |k: usize, i: usize| lo[k] + (hi[k] - lo[k]) * i as f64 / n[k] as f64;
    let mut pos: Vec<[f64; 3]> = Vec::new();
    let mut index = std::collections::HashMap::new();
    let mut tris: Vec<[u32; 3]> = Vec::new();
    let mut vid = |g: [usize; 3], pos: &mut Vec<[f64; 3]>| -> u32 {
        *index.entry(g).or_insert_with(|| {
            pos.push([coord(0, g[0]), coord(1, g[1]), coord(2, g[2])]);
            (pos.len() - 1) as u32
        })
    };
    // For each axis k and each side, a grid over the other two axes (u, v) with (u, v, k) right-handed.
    for k in 0..3 {
        let (u, v) = ((k + 1) % 3, (k + 2) % 3);
        for side in 0..2 {
            for i in 0..n[u] {
                for j in 0..n[v] {
                    let g = |a: usize, b: usize| {
                        let mut c = [0; 3];
                        c[k] = side * n[k];
                        c[u] = a;
                        c[v] = b;
                        c
                    };
                    let q = [
                        vid(g(i, j), &mut pos),
                        vid(g(i + 1, j), &mut pos),
                        vid(g(i + 1, j + 1), &mut pos),
                        vid(g(i, j + 1), &mut pos),
                    ];
                    if side == 1 {
                        tris.push([q[0], q[1], q[2]]);
                        tris.push([q[0], q[2], q[3]]);
                    } else {
                        tris.push([q[0], q[2], q[1]]);
                        tris.push([q[0], q[3], q[2]]);
                    }
                }
            }
        }
    }
    TriMesh::new(pos.into_iter().map(bend).collect(), tris).expect("valid plate")
}

/// Hole centres along the plate before bending (mm): 10 holes at 12 mm pitch, as the peers' benchmark.
pub fn hole_xs(n: usize) -> Vec<f64> {
    (0..n).map(|k| -54.0 + 12.0 * k as f64).collect()
}

/// Profile (radius, height along the axis from the plate's inner face) of the countersunk cutter:
/// shaft r = 1 from h = −1 to T + 1, countersink cone r 1 → 2 from h = T − 0.8 to T + 0.2 (90°).
pub const PROFILE: [(f64, f64); 5] = [(1.0, -1.0), (1.0, 1.2), (2.0, 2.2), (1.0, 2.2), (1.0, 3.0)];

/// The countersunk cutter at plate position `x` (before bending), its axis radial, rotated by
/// `spin` radians about its own axis.
pub fn cutter(x: f64, spin: f64) -> TriMesh {
    let th = x / PLATE_R;
    let a = Vector3::new(th.sin(), th.cos(), 0.0);
    let u = Vector3::new(th.cos(), -th.sin(), 0.0);
    let w = Vector3::new(0.0, 0.0, 1.0);
    let o = Point3::new(0.0, -PLATE_R, 0.0);
    let m = HOLE_SEG;
    let mut pos = Vec::new();
    for &(rho, h) in &PROFILE {
        for s in 0..m {
            let phi = spin + std::f64::consts::TAU * s as f64 / m as f64;
            pos.push(o + a * (PLATE_R + h) + (u * phi.cos() + w * phi.sin()) * rho);
        }
    }
    let bottom = pos.len() as u32;
    pos.push(o + a * (PLATE_R + PROFILE[0].1));
    let top = pos.len() as u32;
    pos.push(o + a * (PLATE_R + PROFILE[PROFILE.len() - 1].1));
    let mut tris = Vec::new();
    let mm = m as u32;
    for s in 0..mm {
        let t = (s + 1) % mm;
        tris.push([bottom, t, s]);
        for r in 0..PROFILE.len() as u32 - 1 {
            let (b0, b1) = (r * mm, (r + 1) * mm);
            tris.push([b0 + s, b0 + t, b1 + t]);
            tris.push([b0 + s, b1 + t, b1 + s]);
        }
        let b = (PROFILE.len() as u32 - 1) * mm;
        tris.push([top, b + s, b + t]);
    }
    let mut c = TriMesh::new(pos, tris).expect("valid cutter");
    if c.signed_volume() < 0.0 {
        let t: Vec<[u32; 3]> = c.triangles().iter().map(|t| [t[0], t[2], t[1]]).collect();
        c.set_triangles(t).expect("same indices");
    }
    c
}

/// The ten cutters of the benchmark, each spun by a small distinct angle.
pub fn cutters(n: usize) -> Vec<TriMesh> {
    hole_xs(n).iter().enumerate().map(|(k, &x)| cutter(x, 0.01 + 0.003 * k as f64)).collect()
}
