//! The network fit on a sphere with a cube layout built by hand (so the test does not depend on
//! the automatic layout): the fitted surface must be the sphere (closed form: every point at
//! radius R), G1 across every edge, and watertight.

use jawcad_core::Point3;
use jawcad_mesh::TriMesh;
use jawcad_reverse::fit::{fit_network, FitOptions};
use jawcad_reverse::quality::{measure, QualityOptions};
use jawcad_reverse::{LayoutEdge, LayoutQuad, QuadLayout, QuadParam};
use std::collections::HashMap;

/// A sphere of radius `r` meshed as a projected cube lattice with `per` patches per cube face side
/// and `sub` grid cells per patch side, and its cube layout with exact grid parameters.
pub fn cube_sphere(r: f64, per: usize, sub: usize) -> (QuadLayout, QuadParam) {
    let n = per * sub;
    let mut vid: HashMap<[usize; 3], u32> = HashMap::new();
    let mut pos: Vec<Point3> = Vec::new();
    let mut id = |key: [usize; 3], pos: &mut Vec<Point3>| -> u32 {
        *vid.entry(key).or_insert_with(|| {
            let c = [key[0], key[1], key[2]].map(|k| 2.0 * k as f64 / n as f64 - 1.0);
            let v = nalgebra::Vector3::new(c[0], c[1], c[2]).normalize() * r;
            pos.push(Point3::from(v));
            (pos.len() - 1) as u32
        })
    };
    // Faces: axis a, sign; in-face axes (b, c) with e_b × e_c outward.
    let mut tris: Vec<[u32; 3]> = Vec::new();
    let mut face_quad: Vec<u32> = Vec::new();
    let mut corner_of: HashMap<u32, u32> = HashMap::new();
    let mut corners: Vec<u32> = Vec::new();
    let mut edges: Vec<LayoutEdge> = Vec::new();
    let mut edge_of: HashMap<(u32, u32), u32> = HashMap::new();
    let mut quads: Vec<LayoutQuad> = Vec::new();
    let mut params: Vec<Vec<(u32, [f64; 2])>> = Vec::new();
    for a in 0..3 {
        for sign in [1i32, -1] {
            let (b, c) = if sign > 0 { ((a + 1) % 3, (a + 2) % 3) } else { ((a + 2) % 3, (a + 1) % 3) };
            let key = |s: usize, t: usize| {
                let mut k = [0usize; 3];
                k[a] = if sign > 0 { n } else { 0 };
                k[b] = s;
                k[c] = t;
                k
            };
            for qi in 0..per {
                for qj in 0..per {
                    let q = quads.len() as u32;
                    let (s0, t0) = (qi * sub, qj * sub);
                    let mut list = Vec::new();
                    for ds in 0..=sub {
                        for dt in 0..=sub {
                            let v = id(key(s0 + ds, t0 + dt), &mut pos);
                            list.push((v, [ds as f64 / sub as f64, dt as f64 / sub as f64]));
                        }
                    }
                    for ds in 0..sub {
                        for dt in 0..sub {
                            let v00 = id(key(s0 + ds, t0 + dt), &mut pos);
                            let v10 = id(key(s0 + ds + 1, t0 + dt), &mut pos);
                            let v11 = id(key(s0 + ds + 1, t0 + dt + 1), &mut pos);
                            let v01 = id(key(s0 + ds, t0 + dt + 1), &mut pos);
                            tris.push([v00, v10, v11]);
                            tris.push([v00, v11, v01]);
                            face_quad.push(q);
                            face_quad.push(q);
                        }
                    }
                    params.push(list);
                    let cs = [(s0, t0), (s0 + sub, t0), (s0 + sub, t0 + sub), (s0, t0 + sub)];
                    let mut cv = [0u32; 4];
                    for (k, &(s, t)) in cs.iter().enumerate() {
                        let m = id(key(s, t), &mut pos);
                        let len = corners.len() as u32;
                        cv[k] = *corner_of.entry(m).or_insert(len);
                        if cv[k] == len {
                            corners.push(m);
                        }
                    }
                    let mut sides = [(0u32, false); 4];
                    for k in 0..4 {
                        let (a0, a1) = (cv[k], cv[(k + 1) % 4]);
                        let (p0, p1) = (cs[k], cs[(k + 1) % 4]);
                        if let Some(&e) = edge_of.get(&(a1, a0)) {
                            sides[k] = (e, true);
                        } else {
                            let path: Vec<u32> = (0..=sub)
                                .map(|i| {
                                    let s = p0.0 as isize
                                        + (p1.0 as isize - p0.0 as isize) * i as isize / sub as isize;
                                    let t = p0.1 as isize
                                        + (p1.1 as isize - p0.1 as isize) * i as isize / sub as isize;
                                    id(key(s as usize, t as usize), &mut pos)
                                })
                                .collect();
                            let e = edges.len() as u32;
                            edges.push(LayoutEdge { ends: [a0, a1], path });
                            edge_of.insert((a0, a1), e);
                            sides[k] = (e, false);
                        }
                    }
                    quads.push(LayoutQuad { corners: cv, sides });
                }
            }
        }
    }
    let mesh = TriMesh::new(pos, tris).unwrap();
    (QuadLayout { mesh, corners, edges, quads, face_quad }, QuadParam { quads: params })
}

#[test]
fn a_sphere_is_fitted_within_microns_with_g1_edges() {
    let r = 20.0;
    let (layout, param) = cube_sphere(r, 2, 12);
    assert_eq!((layout.corners.len(), layout.edges.len(), layout.quads.len()), (26, 48, 24));
    assert!(layout.mesh.signed_volume() > 0.0);
    let (net, rep) = fit_network(&layout, &param, &FitOptions::default()).unwrap();
    println!("fit: {rep:?}");
    // Closed form: every point of the network at radius r. The data are the mesh's vertices (on
    // the sphere) and triangle centroids (inside it by about h²/(9r) ≈ 0.015 mm for h = 1.6 mm),
    // so the fit may sit up to that far inside; the valence-3 cube corners cost a little more.
    let mut worst = 0.0f64;
    for s in &net.patches {
        for i in 0..=20 {
            for j in 0..=20 {
                let p = s.point(i as f64 / 20.0, j as f64 / 20.0);
                worst = worst.max((p.coords.norm() - r).abs());
            }
        }
    }
    let q = measure(&layout, &net, &QualityOptions::default());
    println!("quality: {q:?}");
    assert!(worst < 0.03, "radius error {worst} mm");
    assert!(q.g1_max_deg < 0.01, "G1 {} deg", q.g1_max_deg);
    assert!(q.gap_max_mm < 1e-9, "gap {} mm", q.gap_max_mm);
    assert!(q.deviation.max_mm < 0.03 && q.deviation.rmse_mm < 0.015, "{:?}", q.deviation);
    // Peters' fixed coefficients also join the cube's valence-3 corners with G1.
    let peters = FitOptions { g1: jawcad_reverse::fit::G1Scheme::Peters, ..Default::default() };
    let (pn, _) = fit_network(&layout, &param, &peters).unwrap();
    let qp = measure(&layout, &pn, &QualityOptions::default());
    println!("Peters: {qp:?}");
    assert!(qp.g1_max_deg < 0.01 && qp.deviation.max_mm < 0.03, "{qp:?}");
    // Without the G1 term the patches meet at a visible angle: the term does the work.
    let (free, _) =
        fit_network(&layout, &param, &FitOptions { g1_weight: 0.0, passes: 1, ..Default::default() })
            .unwrap();
    let qf = measure(&layout, &free, &QualityOptions::default());
    println!("without G1: {} deg", qf.g1_max_deg);
    assert!(qf.g1_max_deg > 1.0, "{}", qf.g1_max_deg);
    // Outward: the normal at a patch centre points away from the centre.
    for s in &net.patches {
        let (p, n) = (s.point(0.5, 0.5), s.normal(0.5, 0.5).unwrap());
        assert!(p.coords.normalize().dot(&n) > 0.999);
    }
}
