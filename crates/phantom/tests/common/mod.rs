//! Independent checks shared by the phantom tests: edge-manifoldness by directed-edge counting,
//! connected components by union-find, Euler characteristic, point-to-mesh distance by brute force.
#![allow(dead_code)]

use jawcad_core::Point3;
use jawcad_mesh::query::closest_point_triangle;
use jawcad_mesh::TriMesh;
use std::collections::HashMap;

/// Whether every directed edge occurs exactly once and its reverse exactly once: closed,
/// edge-manifold and consistently oriented. Returns the number of undirected edges.
pub fn closed_oriented_edges(m: &TriMesh) -> Result<usize, String> {
    let mut count: HashMap<(u32, u32), u32> = HashMap::new();
    for t in m.triangles() {
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            if a == b {
                return Err(format!("degenerate triangle {t:?}"));
            }
            *count.entry((a, b)).or_insert(0) += 1;
        }
    }
    for (&(a, b), &c) in &count {
        if c != 1 {
            return Err(format!("directed edge {a}->{b} used {c} times"));
        }
        if count.get(&(b, a)) != Some(&1) {
            return Err(format!("edge {a}->{b} has no single opposite"));
        }
    }
    Ok(count.len() / 2)
}

fn find(p: &mut [u32], mut x: u32) -> u32 {
    while p[x as usize] != x {
        p[x as usize] = p[p[x as usize] as usize];
        x = p[x as usize];
    }
    x
}

/// Number of connected components of the vertices used by triangles.
pub fn components(m: &TriMesh) -> usize {
    let n = m.n_vertices();
    let mut p: Vec<u32> = (0..n as u32).collect();
    let mut used = vec![false; n];
    for t in m.triangles() {
        for &v in t {
            used[v as usize] = true;
        }
        for i in 1..3 {
            let (a, b) = (find(&mut p, t[0]), find(&mut p, t[i]));
            if a != b {
                p[a as usize] = b;
            }
        }
    }
    (0..n as u32).filter(|&v| used[v as usize] && find(&mut p, v) == v).count()
}

/// Genus of a closed, connected, orientable mesh from V − E + F = 2 − 2g.
pub fn genus(m: &TriMesh) -> i64 {
    let e = closed_oriented_edges(m).expect("closed") as i64;
    let mut used = vec![false; m.n_vertices()];
    for &v in m.triangles().iter().flatten() {
        used[v as usize] = true;
    }
    let v = used.iter().filter(|&&u| u).count() as i64;
    let f = m.n_triangles() as i64;
    (2 - (v - e + f)) / 2
}

/// Distance from `p` to the mesh (brute force over triangles near `p`).
pub fn distance_to_mesh(m: &TriMesh, p: &Point3) -> f64 {
    let mut best = f64::INFINITY;
    for t in 0..m.n_triangles() {
        let [a, b, c] = m.triangle(t);
        // Cheap reject: a triangle whose first corner is farther than the best plus its longest edge.
        let r = (b - a).norm().max((c - a).norm());
        let da = (a - p).norm();
        if da - r > best {
            continue;
        }
        let d = closest_point_triangle(p, &a, &b, &c).distance_squared.sqrt();
        best = best.min(d);
    }
    best
}

/// The sub-mesh of the triangles labelled `name` (vertices renumbered).
pub fn labelled_part(m: &TriMesh, name: &str) -> Option<TriMesh> {
    let labels = m.face_labels()?;
    let id = labels.names.iter().position(|n| n == name)? as u32;
    let keep: Vec<bool> = labels.per_triangle.iter().map(|&l| l == id).collect();
    let mut part = TriMesh::new(m.positions().to_vec(), m.triangles().to_vec()).ok()?;
    part.retain_triangles(&keep);
    part.remove_unreferenced_vertices();
    Some(part)
}

/// Whether `p` is inside the closed mesh `m`: parity of crossings of a ray along a fixed, generic
/// direction (Möller–Trumbore intersection, brute force).
pub fn inside_by_parity(m: &TriMesh, p: &Point3) -> bool {
    let d = jawcad_core::Vector3::new(0.5773, 0.5774, 0.5775).normalize();
    let mut crossings = 0;
    for t in 0..m.n_triangles() {
        let [a, b, c] = m.triangle(t);
        let (e1, e2) = (b - a, c - a);
        let h = d.cross(&e2);
        let det = e1.dot(&h);
        if det == 0.0 {
            continue;
        }
        let s = p - a;
        let u = s.dot(&h) / det;
        if !(0.0..=1.0).contains(&u) {
            continue;
        }
        let q = s.cross(&e1);
        let v = d.dot(&q) / det;
        if v < 0.0 || u + v > 1.0 {
            continue;
        }
        if e2.dot(&q) / det > 0.0 {
            crossings += 1;
        }
    }
    crossings % 2 == 1
}
