//! Quad layout and unit-square parametrisation: validity checked from scratch on an icosphere, a
//! torus, the phantom mandible and the shared mandible. The checks use only the mesh and the
//! layout's own data (no code of the layout): every triangle in one quad, every region a disk bounded
//! by its four sides, every layout edge a side of two quads in opposite directions, Euler
//! characteristic `2 − 2g` (sphere 2, torus 0), quad count against the area-based expectation
//! `area / patch_size²`, and the parameters (inside the square, exact corners, arc-length boundary
//! parameters equal on both quads of an edge, no flipped triangle).

use jawcad_core::Point3;
use jawcad_mesh::primitives::icosphere;
use jawcad_mesh::topology::EdgeTopology;
use jawcad_mesh::TriMesh;
use jawcad_reverse::layout::{quad_layout, LayoutOptions, LayoutReport};
use jawcad_reverse::param::parametrize;
use jawcad_reverse::{QuadLayout, QuadParam, ReverseError};
use std::collections::{HashMap, HashSet};

/// Euler characteristic of a triangle mesh, counted directly.
fn mesh_euler(m: &TriMesh) -> i64 {
    let topo = EdgeTopology::new(m);
    m.n_vertices() as i64 - topo.n_edges() as i64 + m.n_triangles() as i64
}

/// Checks every layout condition; `euler` is the mesh's `V − E + F`, `layout_euler` the layout's.
fn check_layout(input: &TriMesh, layout: &QuadLayout, euler: i64, layout_euler: i64) {
    let m = &layout.mesh;
    let tris = m.triangles();
    let pos = m.positions();
    // The refined mesh is the same closed surface: same area, same Euler characteristic, closed.
    let topo = EdgeTopology::new(m);
    assert!(topo.boundary_edges().is_empty() && topo.non_manifold_edges().is_empty());
    assert!(topo.inconsistent_edges().is_empty());
    assert_eq!(mesh_euler(m), euler);
    assert!(
        (m.area() - input.area()).abs() < 1e-9 * input.area(),
        "area changed: {} vs {}",
        m.area(),
        input.area()
    );
    // Every triangle in exactly one quad (face_quad is a function; each quad non-empty).
    assert_eq!(layout.face_quad.len(), tris.len());
    let nq = layout.quads.len();
    let mut per_quad: Vec<Vec<usize>> = vec![Vec::new(); nq];
    for (t, &q) in layout.face_quad.iter().enumerate() {
        assert!((q as usize) < nq);
        per_quad[q as usize].push(t);
    }
    assert!(per_quad.iter().all(|v| !v.is_empty()), "a quad without triangles");
    // Edge paths run along mesh edges between their layout vertices.
    let mesh_edges: HashSet<(u32, u32)> = topo.edges().iter().map(|e| (e[0], e[1])).collect();
    for (i, e) in layout.edges.iter().enumerate() {
        assert!(e.path.len() >= 2);
        assert_eq!(e.path[0], layout.corners[e.ends[0] as usize], "edge {i} start");
        assert_eq!(*e.path.last().unwrap(), layout.corners[e.ends[1] as usize], "edge {i} end");
        for w in e.path.windows(2) {
            assert!(
                mesh_edges.contains(&(w[0].min(w[1]), w[0].max(w[1]))),
                "edge {i}: {w:?} is not a mesh edge"
            );
        }
        let uniq: HashSet<u32> = e.path.iter().copied().collect();
        assert_eq!(uniq.len(), e.path.len(), "edge {i} passes a vertex twice");
    }
    // Every edge is a side of exactly two quads, once in each direction.
    let mut uses = vec![(0u32, 0u32); layout.edges.len()];
    for q in &layout.quads {
        for &(e, rev) in &q.sides {
            if rev {
                uses[e as usize].1 += 1
            } else {
                uses[e as usize].0 += 1
            }
        }
    }
    assert!(uses.iter().all(|&u| u == (1, 1)), "edge uses {:?}", uses.iter().find(|&&u| u != (1, 1)));
    // Every region is a disk bounded exactly by its four sides, corner to corner.
    for (qi, q) in layout.quads.iter().enumerate() {
        let mut lp: Vec<(u32, u32)> = Vec::new();
        for (k, &(e, rev)) in q.sides.iter().enumerate() {
            let mut p = layout.edges[e as usize].path.clone();
            if rev {
                p.reverse();
            }
            assert_eq!(p[0], layout.corners[q.corners[k] as usize]);
            assert_eq!(*p.last().unwrap(), layout.corners[q.corners[(k + 1) % 4] as usize]);
            lp.extend(p.windows(2).map(|w| (w[0], w[1])));
        }
        let mut he: Vec<(u32, u32)> = per_quad[qi]
            .iter()
            .flat_map(|&t| (0..3).map(move |i| (tris[t][i], tris[t][(i + 1) % 3])))
            .collect();
        he.sort_unstable();
        let mut open: Vec<(u32, u32)> =
            he.iter().copied().filter(|&(a, b)| he.binary_search(&(b, a)).is_err()).collect();
        open.sort_unstable();
        lp.sort_unstable();
        assert_eq!(open, lp, "quad {qi}: region boundary is not its four sides");
        let verts: HashSet<u32> = per_quad[qi].iter().flat_map(|&t| tris[t]).collect();
        let ne = (he.len() + open.len()) / 2;
        assert_eq!(verts.len() as i64 - ne as i64 + per_quad[qi].len() as i64, 1, "quad {qi} is not a disk");
        // Connected through interior edges.
        let inq: HashSet<usize> = per_quad[qi].iter().copied().collect();
        let mut by_edge: HashMap<(u32, u32), Vec<usize>> = HashMap::new();
        for &t in &per_quad[qi] {
            for i in 0..3 {
                let (a, b) = (tris[t][i], tris[t][(i + 1) % 3]);
                by_edge.entry((a.min(b), a.max(b))).or_default().push(t);
            }
        }
        let mut seen = HashSet::from([per_quad[qi][0]]);
        let mut stack = vec![per_quad[qi][0]];
        while let Some(t) = stack.pop() {
            for i in 0..3 {
                let (a, b) = (tris[t][i], tris[t][(i + 1) % 3]);
                for &s in &by_edge[&(a.min(b), a.max(b))] {
                    if inq.contains(&s) && seen.insert(s) {
                        stack.push(s);
                    }
                }
            }
        }
        assert_eq!(seen.len(), per_quad[qi].len(), "quad {qi} is not connected");
    }
    // Layout Euler characteristic.
    let chi = layout.corners.len() as i64 - layout.edges.len() as i64 + nq as i64;
    assert_eq!(chi, layout_euler, "layout V - E + F");
    let _ = pos;
}

/// Corner angles (degrees, between the chords to the two adjacent corners): min, max and the
/// fraction outside [30°, 150°].
fn corner_angles(layout: &QuadLayout) -> (f64, f64, f64) {
    let pos = layout.mesh.positions();
    let (mut lo, mut hi, mut bad) = (180.0f64, 0.0f64, 0usize);
    for q in &layout.quads {
        let p: Vec<Point3> = q.corners.iter().map(|&c| pos[layout.corners[c as usize] as usize]).collect();
        for k in 0..4 {
            let a = (p[(k + 1) % 4] - p[k]).angle(&(p[(k + 3) % 4] - p[k])).to_degrees();
            lo = lo.min(a);
            hi = hi.max(a);
            bad += !(30.0..=150.0).contains(&a) as usize;
        }
    }
    (lo, hi, bad as f64 / (4 * layout.quads.len()) as f64)
}

/// Checks the parametrisation against the layout.
fn check_param(layout: &QuadLayout, param: &QuadParam) {
    let m = &layout.mesh;
    let pos = m.positions();
    assert_eq!(param.quads.len(), layout.quads.len());
    let mut per_quad: Vec<Vec<usize>> = vec![Vec::new(); layout.quads.len()];
    for (t, &q) in layout.face_quad.iter().enumerate() {
        per_quad[q as usize].push(t);
    }
    let corner_uv = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    for (qi, q) in layout.quads.iter().enumerate() {
        let uv: HashMap<u32, [f64; 2]> = param.quads[qi].iter().copied().collect();
        assert_eq!(uv.len(), param.quads[qi].len(), "quad {qi}: a vertex listed twice");
        let verts: HashSet<u32> = per_quad[qi].iter().flat_map(|&t| m.triangles()[t]).collect();
        assert_eq!(verts, uv.keys().copied().collect::<HashSet<_>>(), "quad {qi}: vertex set");
        for p in uv.values() {
            assert!((0.0..=1.0).contains(&p[0]) && (0.0..=1.0).contains(&p[1]), "quad {qi}: {p:?} outside");
        }
        for k in 0..4 {
            assert_eq!(uv[&layout.corners[q.corners[k] as usize]], corner_uv[k], "quad {qi} corner {k}");
        }
        // Boundary vertices at the arc-length parameter of their edge, measured here.
        for (k, &(e, rev)) in q.sides.iter().enumerate() {
            let path = &layout.edges[e as usize].path;
            let total: f64 = path.windows(2).map(|w| (pos[w[1] as usize] - pos[w[0] as usize]).norm()).sum();
            let mut s = 0.0;
            for (i, &v) in path.iter().enumerate() {
                if i > 0 {
                    s += (pos[v as usize] - pos[path[i - 1] as usize]).norm();
                }
                let t = s / total;
                let w = if rev { 1.0 - t } else { t };
                let expect = match k {
                    0 => [w, 0.0],
                    1 => [1.0, w],
                    2 => [1.0 - w, 1.0],
                    _ => [0.0, 1.0 - w],
                };
                let got = uv[&v];
                assert!(
                    (got[0] - expect[0]).abs() < 1e-12 && (got[1] - expect[1]).abs() < 1e-12,
                    "quad {qi} side {k} vertex {i}: {got:?} vs {expect:?}"
                );
            }
        }
        for &t in &per_quad[qi] {
            let [a, b, c] = m.triangles()[t].map(|v| uv[&v]);
            let o = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            assert!(o > 0.0, "quad {qi}: triangle {t} flipped ({o:e})");
        }
    }
}

fn expect_quads(area: f64, rep: &LayoutReport, patch: f64) {
    let expected = area / (patch * patch);
    let ratio = rep.quads as f64 / expected;
    assert!((0.6..1.6).contains(&ratio), "{} quads, expected about {expected:.0}", rep.quads);
}

fn same(a: (&QuadLayout, &QuadParam), b: (&QuadLayout, &QuadParam)) {
    assert_eq!(a.0.mesh, b.0.mesh);
    assert_eq!(a.0.corners, b.0.corners);
    assert_eq!(a.0.edges, b.0.edges);
    assert_eq!(a.0.quads, b.0.quads);
    assert_eq!(a.0.face_quad, b.0.face_quad);
    assert_eq!(a.1.quads, b.1.quads);
}

fn run(mesh: &TriMesh, opts: &LayoutOptions) -> (QuadLayout, QuadParam, LayoutReport) {
    let (l, r) = quad_layout(mesh, opts).expect("layout");
    let p = parametrize(&l).expect("parametrisation");
    (l, p, r)
}

#[test]
fn icosphere_layout_is_valid_and_deterministic_across_threads() {
    let mesh = icosphere(Point3::new(1.0, -2.0, 3.0), 20.0, 4);
    let opts = LayoutOptions::default();
    let (l, p, rep) = run(&mesh, &opts);
    println!("icosphere r=20 mm: {}", serde_json::to_string(&rep).unwrap());
    check_layout(&mesh, &l, 2, 2);
    check_param(&l, &p);
    // Sphere area 4πr² against the quad count.
    expect_quads(4.0 * std::f64::consts::PI * 400.0, &rep, opts.patch_size_mm);
    let (lo, hi, bad) = corner_angles(&l);
    assert!(lo > 15.0 && hi < 170.0 && bad < 0.05, "corner angles {lo}..{hi}, {bad} outside 30..150");
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let a = one.install(|| run(&mesh, &opts));
    let b = two.install(|| run(&mesh, &opts));
    same((&l, &p), (&a.0, &a.1));
    same((&b.0, &b.1), (&a.0, &a.1));
}

#[test]
fn torus_layout_has_euler_characteristic_zero() {
    // Torus R = 20 mm, r = 8 mm: area 4π²Rr ≈ 6317 mm², genus 1.
    let (nu, nv) = (72u32, 28u32);
    let (rr, r) = (20.0f64, 8.0f64);
    let mut p = Vec::new();
    for i in 0..nu {
        for j in 0..nv {
            let (a, b) =
                (std::f64::consts::TAU * i as f64 / nu as f64, std::f64::consts::TAU * j as f64 / nv as f64);
            p.push(Point3::new((rr + r * b.cos()) * a.cos(), (rr + r * b.cos()) * a.sin(), r * b.sin()));
        }
    }
    let id = |i: u32, j: u32| (i % nu) * nv + (j % nv);
    let mut f = Vec::new();
    for i in 0..nu {
        for j in 0..nv {
            f.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            f.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    let mesh = TriMesh::new(p, f).unwrap();
    assert!(mesh.signed_volume() > 0.0);
    let opts = LayoutOptions::default();
    let (l, pm, rep) = run(&mesh, &opts);
    println!("torus: {}", serde_json::to_string(&rep).unwrap());
    check_layout(&mesh, &l, 0, 0);
    check_param(&l, &pm);
    let (lo, hi, bad) = corner_angles(&l);
    assert!(lo > 15.0 && hi < 170.0 && bad < 0.05, "corner angles {lo}..{hi}, {bad} outside 30..150");
    expect_quads(4.0 * std::f64::consts::PI.powi(2) * rr * r, &rep, opts.patch_size_mm);
}

#[test]
fn phantom_mandible_layout_is_valid() {
    use jawcad_phantom::mandible::{mandible, MandibleOptions};
    let ph = mandible(&MandibleOptions { resolution_mm: 1.5, ..Default::default() }).unwrap();
    let mesh = ph.mesh;
    assert_eq!(mesh_euler(&mesh), 2, "the phantom is a sphere topologically");
    let opts = LayoutOptions::default();
    let (l, p, rep) = run(&mesh, &opts);
    println!("phantom mandible (1.5 mm): {}", serde_json::to_string(&rep).unwrap());
    check_layout(&mesh, &l, 2, 2);
    check_param(&l, &p);
    expect_quads(mesh.area(), &rep, opts.patch_size_mm);
    let (lo, hi, bad) = corner_angles(&l);
    assert!(lo > 5.0 && hi < 178.0 && bad < 0.05, "corner angles {lo}..{hi}, {bad} outside 30..150");
}

#[test]
fn shared_mandible_layout_is_valid() {
    let path =
        concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/mandible/artisynth_dynjaw/jaw_smooth.obj");
    let path = std::path::Path::new(path);
    if !path.exists() {
        println!("skipped: {} is absent", path.display());
        return;
    }
    let mesh = jawcad_meshio::read_mesh(path).unwrap();
    assert_eq!(mesh.n_triangles(), 41_760);
    let opts = LayoutOptions::default();
    let clock = std::time::Instant::now();
    let (l, p, rep) = run(&mesh, &opts);
    let total = clock.elapsed().as_secs_f64();
    println!("jaw_smooth.obj: {}", serde_json::to_string(&rep).unwrap());
    println!("jaw_smooth.obj: layout {:.3} s, layout + parametrisation {total:.3} s", rep.time_s);
    check_layout(&mesh, &l, 2, 2);
    check_param(&l, &p);
    // SOURCES: area 18 578 mm², so about 380 quads of 7 mm.
    expect_quads(18_578.0, &rep, opts.patch_size_mm);
    let (lo, hi, bad) = corner_angles(&l);
    assert!(lo > 5.0 && hi < 178.0 && bad < 0.05, "corner angles {lo}..{hi}, {bad} outside 30..150");
}

#[test]
fn open_mesh_and_bad_options_are_refused() {
    let mut mesh = icosphere(Point3::origin(), 10.0, 2);
    let opts = LayoutOptions::default();
    let bad = LayoutOptions { patch_size_mm: -1.0, ..Default::default() };
    assert!(matches!(quad_layout(&mesh, &bad), Err(ReverseError::BadMesh(_))));
    let mut keep = vec![true; mesh.n_triangles()];
    keep[7] = false;
    mesh.retain_triangles(&keep);
    match quad_layout(&mesh, &opts) {
        Err(ReverseError::BadMesh(s)) => assert!(s.contains("3 open"), "{s}"),
        other => panic!("expected BadMesh, got {:?}", other.map(|x| x.1)),
    }
}

#[test]
fn two_spheres_and_an_unused_vertex_give_two_layouts() {
    // Two disjoint spheres (r = 10 mm) and one vertex no triangle uses: Euler characteristic 2 + 2
    // (the unused vertex is not part of the surface and is no layout vertex).
    let mut mesh = icosphere(Point3::origin(), 10.0, 3);
    mesh.append(&icosphere(Point3::new(40.0, 0.0, 0.0), 10.0, 3));
    let (mut p, t) = mesh.clone().into_parts();
    p.push(Point3::new(100.0, 100.0, 100.0));
    let mesh = TriMesh::new(p, t).unwrap();
    let (l, pm, rep) = run(&mesh, &LayoutOptions::default());
    println!("two spheres: {}", serde_json::to_string(&rep).unwrap());
    let lone = (mesh.n_vertices() - 1) as u32;
    assert!(!l.corners.contains(&lone));
    // The mesh's own V - E + F counts the lone vertex once more.
    check_layout(&mesh, &l, 5, 4);
    check_param(&l, &pm);
}
