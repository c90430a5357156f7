//! Decimation of meshes large enough for the fused passes (see the `decimate` module docs: a
//! pass that cannot reach the target ranks each block just before visiting it, with a sampled
//! rank cut), against closed forms: an open hemisphere keeps its locked boundary bit for bit,
//! reaches the exact target, flips no triangle and does not depend on the thread count; a flat
//! grid with a preserved boundary stays exactly planar with the area n²h² of its square.

use jawcad_core::Point3;
use jawcad_mesh::decimate::{decimate, DecimateOptions, DecimateTarget};
use jawcad_mesh::smooth::BoundaryPolicy;
use jawcad_mesh::TriMesh;
use std::collections::HashMap;

/// Edges used once (boundary) and the check that every other edge is used exactly twice with
/// opposite orientations (edge-manifold, consistently oriented).
fn boundary_edges(m: &TriMesh) -> Vec<(u32, u32)> {
    let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
    for t in m.triangles() {
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    let mut open = Vec::new();
    for (&(a, b), &c) in &directed {
        assert_eq!(c, 1, "directed edge ({a}, {b}) used {c} times");
        if !directed.contains_key(&(b, a)) {
            open.push((a, b));
        }
    }
    open
}

/// The boundary vertices of `m` as exact coordinate triples, sorted.
fn boundary_points(m: &TriMesh) -> Vec<[u64; 3]> {
    let mut v: Vec<[u64; 3]> = boundary_edges(m)
        .into_iter()
        .flat_map(|(a, b)| [a, b])
        .map(|i| {
            let p = m.positions()[i as usize];
            [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]
        })
        .collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// The upper half (z > 0 by centroid) of an icosphere of radius `r` with `levels` subdivisions.
fn hemisphere(r: f64, levels: u32) -> TriMesh {
    let s = jawcad_mesh::primitives::icosphere(Point3::origin(), r, levels);
    let keep: Vec<[u32; 3]> = s
        .triangles()
        .iter()
        .copied()
        .filter(|t| t.iter().map(|&i| s.positions()[i as usize].z).sum::<f64>() > 0.0)
        .collect();
    let mut h = TriMesh::new(s.positions().to_vec(), keep).unwrap();
    h.remove_unreferenced_vertices();
    h
}

#[test]
fn large_hemisphere_keeps_boundary_and_count_whatever_the_threads() {
    let r = 10.0;
    let h = hemisphere(r, 6); // 81920 / 2 triangles: large enough for fused passes
    assert!(h.n_triangles() > 40_000);
    let b_in = boundary_points(&h);
    let target = 3000;
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| decimate(&h, &DecimateOptions::to_triangles(target)).unwrap())
    };
    let (out, rep) = run(2);
    let (out1, _) = run(1);
    assert_eq!(out, out1, "output depends on the thread count");
    assert_eq!(out.n_triangles(), target, "{rep:?}");
    assert!(rep.target_reached);
    // Locked boundary: the same vertices, bit for bit.
    assert_eq!(boundary_points(&out), b_in, "the locked boundary changed");
    // Euler characteristic of a disc: V − E + F = 1.
    let e = (3 * out.n_triangles() + boundary_edges(&out).len()) / 2;
    assert_eq!(out.n_vertices() as i64 - e as i64 + out.n_triangles() as i64, 1);
    // No flipped triangle, every vertex near the sphere.
    for t in 0..out.n_triangles() {
        let [a, b, c] = out.triangle(t);
        let n = (b - a).cross(&(c - a)).normalize();
        let centroid = (a.coords + b.coords + c.coords) / 3.0;
        assert!(n.dot(&centroid.normalize()) > 0.5, "triangle {t} flipped");
    }
    for p in out.positions() {
        assert!((p.coords.norm() - r).abs() < 0.02 * r, "vertex off the sphere: |p| = {}", p.coords.norm());
    }
}

#[test]
fn large_flat_grid_with_preserved_boundary_stays_planar_with_its_area() {
    let (n, h) = (130u32, 0.5);
    let g = jawcad_mesh::primitives::grid(n, h); // 2·130² = 33800 triangles
    let opts = DecimateOptions {
        target: DecimateTarget::Triangles(200),
        boundary: BoundaryPolicy::Preserve,
        ..DecimateOptions::to_triangles(200)
    };
    let (out, rep) = decimate(&g, &opts).unwrap();
    assert_eq!(out.n_triangles(), 200, "{rep:?}");
    let side = n as f64 * h;
    assert!((out.area() - side * side).abs() < 1e-9 * side * side, "area {}", out.area());
    for p in out.positions() {
        assert_eq!(p.z, 0.0);
        // The boundary is held to the square: no vertex leaves it (to round-off of the solve).
        assert!(p.x > -1e-9 && p.x < side + 1e-9 && p.y > -1e-9 && p.y < side + 1e-9, "{p:?}");
    }
    for t in 0..out.n_triangles() {
        assert!(out.face_normal_scaled(t).z > 0.0, "triangle {t} flipped");
    }
    // Still one disc.
    let e = (3 * out.n_triangles() + boundary_edges(&out).len()) / 2;
    assert_eq!(out.n_vertices() as i64 - e as i64 + out.n_triangles() as i64, 1);
}
