//! Marching cubes on analytic fields: closed, edge-manifold, outward surfaces whose area, volume and
//! Euler characteristic match the closed forms of the sphere and torus.

use jawcad_core::{Matrix3, Point3};
use jawcad_mesh::TriMesh;
use jawcad_volume::isosurface::{isosurface, isosurface_fn, Inside, IsoOptions};
use jawcad_volume::Volume;
use std::collections::HashMap;
use std::f64::consts::PI;

/// Checks that every undirected edge is used by exactly two triangles, once in each direction, that no
/// triangle repeats a vertex and that every vertex is used. Returns the Euler characteristic V − E + F.
fn closed_manifold_euler(m: &TriMesh) -> i64 {
    let mut dir: HashMap<(u32, u32), u32> = HashMap::new();
    let mut used = vec![false; m.n_vertices()];
    for t in m.triangles() {
        assert!(t[0] != t[1] && t[1] != t[2] && t[0] != t[2], "triangle repeats a vertex: {t:?}");
        for k in 0..3 {
            used[t[k] as usize] = true;
            *dir.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    assert!(used.iter().all(|&u| u), "unused vertex");
    let mut n_edges = 0i64;
    for (&(a, b), &n) in &dir {
        assert_eq!(n, 1, "directed edge {a}->{b} used {n} times");
        assert_eq!(dir.get(&(b, a)), Some(&1), "edge {a}-{b} is a boundary or non-manifold");
        if a < b {
            n_edges += 1;
        }
    }
    m.n_vertices() as i64 - n_edges + m.n_triangles() as i64
}

fn no_duplicate_positions(m: &TriMesh) {
    let mut seen = std::collections::HashSet::new();
    for p in m.positions() {
        assert!(seen.insert((p.x.to_bits(), p.y.to_bits(), p.z.to_bits())), "duplicate vertex at {p:?}");
    }
}

#[test]
fn iso_sphere_sdf_is_closed_with_closed_form_area_and_volume() {
    // Sphere of radius 10 mm, centre (0.3, -0.2, 0.1) off the grid, sampled at 0.5 mm.
    let r = 10.0;
    let h = 0.5;
    let n = 48;
    let origin = Point3::new(-12.0, -12.0, -12.0);
    let c = Point3::new(0.3, -0.2, 0.1);
    let sdf = |i: usize, j: usize, k: usize| {
        let p = origin + jawcad_core::Vector3::new(i as f64 * h, j as f64 * h, k as f64 * h);
        (p - c).norm() - r
    };
    let m = isosurface_fn([n, n, n], [h, h, h], origin, sdf, &IsoOptions { iso: 0.0, inside: Inside::Below });
    assert_eq!(closed_manifold_euler(&m), 2);
    no_duplicate_positions(&m);
    let area = m.area();
    let vol = m.signed_volume();
    let a0 = 4.0 * PI * r * r;
    let v0 = 4.0 / 3.0 * PI * r * r * r;
    assert!((area - a0).abs() / a0 < 0.02, "area {area} vs {a0}");
    assert!((vol - v0).abs() / v0 < 0.01, "volume {vol} vs {v0}");
    // Every vertex lies within a small fraction of a voxel of the true sphere.
    for p in m.positions() {
        assert!(((p - c).norm() - r).abs() < 0.05 * h + 0.02, "vertex {p:?} off the sphere");
    }
    // Outward: normals point away from the centre.
    for t in 0..m.n_triangles() {
        let [a, b, cc] = m.triangle(t);
        let centroid = Point3::from((a.coords + b.coords + cc.coords) / 3.0);
        assert!(m.face_normal_scaled(t).dot(&(centroid - c)) > 0.0, "triangle {t} faces inward");
    }
}

#[test]
fn iso_torus_has_euler_characteristic_zero() {
    // Torus R = 8, r = 3 around z, sampled at 0.5 mm.
    let (rr, r, h) = (8.0, 3.0, 0.5);
    let origin = Point3::new(-12.0, -12.0, -5.0);
    let sdf = |i: usize, j: usize, k: usize| {
        let (x, y, z) = (origin.x + i as f64 * h, origin.y + j as f64 * h, origin.z + k as f64 * h);
        let q = (x * x + y * y).sqrt() - rr;
        (q * q + z * z).sqrt() - r
    };
    let m =
        isosurface_fn([49, 49, 21], [h, h, h], origin, sdf, &IsoOptions { iso: 0.0, inside: Inside::Below });
    assert_eq!(closed_manifold_euler(&m), 0);
    let v0 = 2.0 * PI * PI * rr * r * r;
    let a0 = 4.0 * PI * PI * rr * r;
    assert!((m.signed_volume() - v0).abs() / v0 < 0.02, "volume {} vs {v0}", m.signed_volume());
    assert!((m.area() - a0).abs() / a0 < 0.03, "area {} vs {a0}", m.area());
}

#[test]
fn iso_volume_touching_the_border_is_closed_and_uses_lps_geometry() {
    // A 4×3×2 block of 1000 HU filling the whole volume: the virtual padding closes it half a voxel
    // beyond the last voxel centres, so it is a box of (4·0.5) × (3·0.8) × (2·2.0) mm.
    let dir = Matrix3::new(-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0); // i → R, j → A, k → S
    let origin = Point3::new(100.0, 50.0, -20.0);
    let v = Volume::from_data([4, 3, 2], [0.5, 0.8, 2.0], origin, dir, vec![1000i16; 24]).unwrap();
    let m = isosurface(&v, &IsoOptions { iso: 300.0, inside: Inside::Above });
    assert_eq!(closed_manifold_euler(&m), 2);
    let bb = m.bounding_box().unwrap();
    let e = bb.extent();
    // Corners of the cut-off box corners are bevelled, but the extents are those of the box.
    assert!((e.x - 2.0).abs() < 1e-9 && (e.y - 2.4).abs() < 1e-9 && (e.z - 4.0).abs() < 1e-9, "{e:?}");
    // i runs toward −x (R): the box spans x from origin + 0.25 down to origin − 1.75.
    assert!((bb.max.x - 100.25).abs() < 1e-9 && (bb.min.x - 98.25).abs() < 1e-9, "{bb:?}");
    assert!((bb.min.z - -21.0).abs() < 1e-9 && (bb.max.z - -17.0).abs() < 1e-9, "{bb:?}");
    assert!(m.signed_volume() > 0.0);
    // A left-handed frame (k toward inferior, as a DICOM stack sorted head first can give): still
    // outward, volume positive and equal.
    let dir_lh = Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0);
    let lh = Volume::from_data([4, 3, 2], [0.5, 0.8, 2.0], origin, dir_lh, vec![1000i16; 24]).unwrap();
    let mlh = isosurface(&lh, &IsoOptions { iso: 300.0, inside: Inside::Above });
    assert!(
        (mlh.signed_volume() - m.signed_volume()).abs() < 1e-9,
        "{} vs {}",
        mlh.signed_volume(),
        m.signed_volume()
    );
    // Nothing inside: empty.
    let none = isosurface(&v, &IsoOptions { iso: 2000.0, inside: Inside::Above });
    assert!(none.is_empty());
}

#[test]
fn iso_output_does_not_depend_on_thread_count() {
    let f = |i: usize, j: usize, k: usize| {
        let (x, y, z) = (i as f64 - 20.0, j as f64 - 17.0, k as f64 - 23.0);
        (x * 0.3).sin() + (y * 0.25).cos() + (z * 0.2).sin() * 1.3
    };
    let opts = IsoOptions { iso: 0.4, inside: Inside::Above };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| isosurface_fn([40, 35, 45], [1.0, 1.0, 1.0], Point3::origin(), f, &opts))
    };
    let a = run(1);
    let b = run(3);
    assert_eq!(a, b);
    // A gyroid-like field with many handles and pieces: still closed and manifold.
    closed_manifold_euler(&a);
}
