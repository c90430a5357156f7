//! Closed-form test and building-block meshes: the icosphere (a subdivided icosahedron projected onto
//! the sphere) and a planar grid. Used by the phantoms (crowns are deformed icospheres) and by tests
//! whose references are closed forms (sphere area and volume, planar area).

use crate::TriMesh;
use jawcad_core::{Point3, Vector3};
use std::collections::HashMap;

/// The most subdivision levels [`icosphere`] does (20 · 4¹⁰ ≈ 21 M triangles); more are clamped.
pub const MAX_ICOSPHERE_LEVELS: u32 = 10;

/// An icosphere of `radius` (mm) about `center`: the regular icosahedron subdivided `levels` times
/// 1-to-4, every new vertex projected onto the sphere. Closed, outward, genus 0, `20 · 4^levels`
/// triangles and `10 · 4^levels + 2` vertices; all vertices lie exactly on the sphere up to rounding.
pub fn icosphere(center: Point3, radius: f64, levels: u32) -> TriMesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<Vector3> = [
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
    ]
    .iter()
    .map(|c| Vector3::new(c[0], c[1], c[2]).normalize())
    .collect();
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
    for _ in 0..levels.min(MAX_ICOSPHERE_LEVELS) {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::with_capacity(f.len() * 3 / 2);
        let mut nf = Vec::with_capacity(f.len() * 4);
        let mut midpoint = |a: u32, b: u32, v: &mut Vec<Vector3>| -> u32 {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                v.push(((v[a as usize] + v[b as usize]) * 0.5).normalize());
                (v.len() - 1) as u32
            })
        };
        for &[a, b, c] in &f {
            let ab = midpoint(a, b, &mut v);
            let bc = midpoint(b, c, &mut v);
            let ca = midpoint(c, a, &mut v);
            nf.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = nf;
    }
    TriMesh::from_parts_trusted(v.iter().map(|d| center + d * radius).collect(), f)
}

/// The right tetrahedron with corners at the origin and the three unit points on the axes (mm):
/// closed, outward, volume 1/6, area 3/2 + √3/2.
pub fn unit_tetrahedron() -> TriMesh {
    TriMesh::from_parts_trusted(
        vec![
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
            Point3::new(0.0, 0.0, 1.0),
        ],
        vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    )
}

/// An `n × n`-cell grid in the plane z = 0 spanning `[0, n·h]²` (mm), two triangles per cell, normals +z.
pub fn grid(n: u32, h: f64) -> TriMesh {
    let mut p = Vec::with_capacity(((n + 1) * (n + 1)) as usize);
    for j in 0..=n {
        for i in 0..=n {
            p.push(Point3::new(i as f64 * h, j as f64 * h, 0.0));
        }
    }
    let id = |i: u32, j: u32| j * (n + 1) + i;
    let mut f = Vec::with_capacity((2 * n * n) as usize);
    for j in 0..n {
        for i in 0..n {
            f.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            f.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    TriMesh::from_parts_trusted(p, f)
}

/// The axis-aligned box `[min, max]` (mm): 8 vertices, 12 triangles, closed and outward.
pub fn cuboid(min: Point3, max: Point3) -> TriMesh {
    let p = |i: u32| {
        Point3::new(
            if i & 1 != 0 { max.x } else { min.x },
            if i & 2 != 0 { max.y } else { min.y },
            if i & 4 != 0 { max.z } else { min.z },
        )
    };
    let f = vec![
        [0, 2, 3],
        [0, 3, 1], // z = min
        [4, 5, 7],
        [4, 7, 6], // z = max
        [0, 1, 5],
        [0, 5, 4], // y = min
        [2, 6, 7],
        [2, 7, 3], // y = max
        [0, 4, 6],
        [0, 6, 2], // x = min
        [1, 3, 7],
        [1, 7, 5], // x = max
    ];
    TriMesh::from_parts_trusted((0..8).map(p).collect(), f)
}

/// A closed prism approximating the cylinder of `radius` about the z axis through `base` (mm), from
/// `base.z` to `base.z + height`, with `segments ≥ 3` vertices on each rim (the first at angle 0,
/// +x) and a centre vertex on each cap. Its volume is that of the regular `segments`-gon prism:
/// `½ n r² sin(2π/n) · height`.
pub fn cylinder(base: Point3, radius: f64, height: f64, segments: u32) -> TriMesh {
    let n = segments.max(3);
    let mut p = Vec::with_capacity(2 * n as usize + 2);
    for ring in 0..2 {
        let z = base.z + ring as f64 * height;
        for i in 0..n {
            let a = std::f64::consts::TAU * i as f64 / n as f64;
            p.push(Point3::new(base.x + radius * a.cos(), base.y + radius * a.sin(), z));
        }
    }
    let (cb, ct) = (2 * n, 2 * n + 1);
    p.push(base);
    p.push(Point3::new(base.x, base.y, base.z + height));
    let mut f = Vec::with_capacity(4 * n as usize);
    for i in 0..n {
        let j = (i + 1) % n;
        f.push([i, j, n + j]);
        f.push([i, n + j, n + i]);
        f.push([cb, j, i]);
        f.push([ct, n + i, n + j]);
    }
    TriMesh::from_parts_trusted(p, f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn icosphere_counts_and_radius_match_closed_form() {
        for levels in 0..4 {
            let m = icosphere(Point3::new(1.0, 2.0, 3.0), 5.0, levels);
            assert_eq!(m.n_triangles(), 20 * 4usize.pow(levels));
            assert_eq!(m.n_vertices(), 10 * 4usize.pow(levels) + 2);
            for p in m.positions() {
                assert!(((p - Point3::new(1.0, 2.0, 3.0)).norm() - 5.0).abs() < 1e-12);
            }
            assert!(m.signed_volume() > 0.0);
        }
        // Level 0 is the regular icosahedron inscribed in the sphere: V = (5/12)(3 + √5) a³ with edge
        // a = r / sin(2π/5).
        let m = icosphere(Point3::origin(), 1.0, 0);
        let a = 1.0 / (2.0 * std::f64::consts::PI / 5.0).sin();
        let v = 5.0 / 12.0 * (3.0 + 5f64.sqrt()) * a.powi(3);
        assert!((m.signed_volume() - v).abs() < 1e-12);
    }

    #[test]
    fn grid_area_is_the_square() {
        let g = grid(7, 0.5);
        assert_eq!(g.n_triangles(), 98);
        assert!((g.area() - 3.5 * 3.5).abs() < 1e-12);
    }
}
