//! Round trips of every format, closed-form checks on what is read back, and hand-built files.

use jawcad_core::Point3;
use jawcad_mesh::{FaceLabels, TriMesh};
use jawcad_meshio::{read_mesh_bytes, write_mesh, write_mesh_to, MeshFormat, PlyEncoding, WriteOptions};
use std::collections::HashSet;

/// An axis-aligned cube [0, s]³, outward, 8 vertices and 12 triangles.
fn cube(s: f64) -> TriMesh {
    let p =
        (0..8).map(|i| Point3::new(s * (i & 1) as f64, s * ((i >> 1) & 1) as f64, s * ((i >> 2) & 1) as f64));
    let t = vec![
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    TriMesh::new(p.collect(), t).unwrap()
}

/// A UV sphere of radius `r` about a centre with awkward (non-f32) coordinates: closed, genus 0.
fn uv_sphere(r: f64, nu: usize, nv: usize) -> TriMesh {
    let c = Point3::new(0.1, -1.0 / 3.0, 12.345678901);
    let mut p = vec![c + nalgebra::Vector3::new(0.0, 0.0, r)];
    for i in 1..nv {
        let th = std::f64::consts::PI * i as f64 / nv as f64;
        for j in 0..nu {
            let ph = 2.0 * std::f64::consts::PI * j as f64 / nu as f64;
            p.push(c + r * nalgebra::Vector3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()));
        }
    }
    p.push(c - nalgebra::Vector3::new(0.0, 0.0, r));
    let ring = |i: usize, j: usize| (1 + (i - 1) * nu + j % nu) as u32;
    let south = (p.len() - 1) as u32;
    let mut t = Vec::new();
    for j in 0..nu {
        t.push([0, ring(1, j), ring(1, j + 1)]);
        t.push([south, ring(nv - 1, j + 1), ring(nv - 1, j)]);
    }
    for i in 1..nv - 1 {
        for j in 0..nu {
            t.push([ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)]);
            t.push([ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)]);
        }
    }
    TriMesh::new(p, t).unwrap()
}

fn n_edges(m: &TriMesh) -> usize {
    let mut e = HashSet::new();
    for t in m.triangles() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            e.insert((a.min(b), a.max(b)));
        }
    }
    e.len()
}

fn roundtrip(m: &TriMesh, f: MeshFormat, name: &str) -> TriMesh {
    let mut b = Vec::new();
    write_mesh_to(&mut b, m, f, Some("jawcad test")).unwrap();
    read_mesh_bytes(&b, name, None).unwrap_or_else(|e| panic!("{e}"))
}

/// The same triangles up to the renumbering of vertices by position (bit-exact).
fn same_soup(a: &TriMesh, b: &TriMesh) -> bool {
    let key = |m: &TriMesh, t: usize| m.triangle(t).map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]);
    a.n_triangles() == b.n_triangles() && (0..a.n_triangles()).all(|t| key(a, t) == key(b, t))
}

#[test]
fn exact_formats_round_trip_positions_and_triangles_bit_for_bit() {
    let m = uv_sphere(7.3, 24, 13);
    for (f, name) in [
        (MeshFormat::StlAscii, "a.stl"),
        (MeshFormat::Obj, "a.obj"),
        (MeshFormat::Ply(PlyEncoding::Ascii), "a.ply"),
        (MeshFormat::Ply(PlyEncoding::BinaryLe), "a.ply"),
        (MeshFormat::Ply(PlyEncoding::BinaryBe), "a.ply"),
        (MeshFormat::ThreeMf, "a.3mf"),
    ] {
        let r = roundtrip(&m, f, name);
        if f == MeshFormat::StlAscii {
            // STL stores a soup; welding restores the vertex count, in first-appearance order.
            assert_eq!(r.n_vertices(), m.n_vertices(), "{f:?}");
            assert!(same_soup(&m, &r), "{f:?}");
        } else {
            assert_eq!(r.positions(), m.positions(), "{f:?}");
            assert_eq!(r.triangles(), m.triangles(), "{f:?}");
        }
    }
}

#[test]
fn binary_stl_rounds_to_f32_and_welds_back_to_a_genus_zero_sphere() {
    let m = uv_sphere(7.3, 24, 13);
    let r = roundtrip(&m, MeshFormat::StlBinary, "a.stl");
    // Euler: V - E + F = 2 for a closed genus-0 surface; UV sphere V = 2 + nu (nv - 1).
    assert_eq!(r.n_vertices(), 2 + 24 * 12);
    assert_eq!(r.n_vertices() as i64 - n_edges(&r) as i64 + r.n_triangles() as i64, 2);
    // Every coordinate is the nearest f32 of the original (relative error <= 2^-24).
    let rounded = |p: &Point3| p.map(|x| x as f32 as f64);
    for t in 0..m.n_triangles() {
        let (a, b) = (m.triangle(t), r.triangle(t));
        for k in 0..3 {
            assert_eq!(rounded(&a[k]), b[k]);
            assert!((a[k] - b[k]).norm() <= 2f64.powi(-24) * a[k].coords.norm() * 2.0);
        }
    }
}

#[test]
fn cube_read_back_has_closed_form_counts_volume_and_area() {
    let c = cube(2.0);
    for (f, name) in [
        (MeshFormat::StlBinary, "c.stl"),
        (MeshFormat::StlAscii, "c.stl"),
        (MeshFormat::Obj, "c.obj"),
        (MeshFormat::Ply(PlyEncoding::BinaryLe), "c.ply"),
        (MeshFormat::ThreeMf, "c.3mf"),
    ] {
        let r = roundtrip(&c, f, name);
        assert_eq!((r.n_vertices(), r.n_triangles()), (8, 12), "{f:?}");
        // Genus 0: V - E + F = 8 - 18 + 12 = 2.
        assert_eq!(n_edges(&r), 18, "{f:?}");
        assert_eq!(r.signed_volume(), 8.0, "{f:?}");
        assert_eq!(r.area(), 24.0, "{f:?}");
    }
}

#[test]
fn binary_stl_whose_header_starts_with_solid_is_read_as_binary() {
    let c = cube(1.0);
    let mut b = Vec::new();
    write_mesh_to(&mut b, &c, MeshFormat::StlBinary, None).unwrap();
    let mut header = [b' '; 80];
    header[..22].copy_from_slice(b"solid cube from a CAD ");
    b[..80].copy_from_slice(&header);
    let r = read_mesh_bytes(&b, "cad.stl", None).unwrap();
    assert_eq!((r.n_vertices(), r.n_triangles()), (8, 12));
    assert_eq!(r.signed_volume(), 1.0);
    // And our writer never starts a binary header with "solid".
    let mut b2 = Vec::new();
    write_mesh_to(&mut b2, &c, MeshFormat::StlBinary, Some("solid provenance")).unwrap();
    assert!(!b2.starts_with(b"solid"));
}

#[test]
fn stl_weld_joins_bit_identical_corners_only_and_folds_negative_zero() {
    // Two triangles sharing an edge; the second uses -0.0 for a shared zero, and one corner that is
    // 1 ulp away from a shared one, which must stay a separate vertex.
    let nudged = f32::from_bits(1.0f32.to_bits() + 1);
    let text = format!(
        "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n\
facet normal 0 0 1\nouter loop\nvertex 1 -0 0\nvertex {nudged} 1 0\nvertex 0 1 -0.0\nendloop\nendfacet\nendsolid t\n"
    );
    let r = read_mesh_bytes(text.as_bytes(), "t.stl", None).unwrap();
    assert_eq!(r.n_vertices(), 4);
    assert_eq!(r.triangles(), &[[0, 1, 2], [1, 3, 2]]);
    // Upper-case keywords and CRLF line ends, as some exporters write them.
    let upper = text.to_ascii_uppercase().replace('\n', "\r\n");
    let r2 = read_mesh_bytes(upper.as_bytes(), "T.STL", None).unwrap();
    assert_eq!(r2.triangles(), r.triangles());
}

#[test]
fn big_endian_ply_built_by_hand_keeps_colour_quality_and_skips_unknown_properties() {
    let header = "ply\nformat binary_big_endian 1.0\ncomment hand-built\nelement vertex 4\n\
property float x\nproperty float y\nproperty float z\nproperty short flags\n\
property uchar red\nproperty uchar green\nproperty uchar blue\nproperty double quality\n\
property list uchar float junk\nelement face 4\nproperty uchar kind\n\
property list uchar uint vertex_indices\nproperty int tag\nelement edge 1\nproperty int vertex1\n\
property int vertex2\nend_header\n";
    let mut b = header.as_bytes().to_vec();
    let pts = [[0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for (i, p) in pts.iter().enumerate() {
        for x in p {
            b.extend_from_slice(&x.to_be_bytes());
        }
        b.extend_from_slice(&(-7i16).to_be_bytes());
        b.extend_from_slice(&[10 * i as u8, 20, 250]);
        b.extend_from_slice(&(0.25 * i as f64).to_be_bytes());
        b.push(i as u8); // junk list of i floats
        for _ in 0..i {
            b.extend_from_slice(&9.5f32.to_be_bytes());
        }
    }
    let faces: [&[u32]; 4] = [&[0, 2, 1], &[0, 1, 3], &[0, 3, 2], &[1, 2, 3]];
    for f in faces {
        b.push(7);
        b.push(f.len() as u8);
        for &i in f {
            b.extend_from_slice(&i.to_be_bytes());
        }
        b.extend_from_slice(&123i32.to_be_bytes());
    }
    b.extend_from_slice(&0i32.to_be_bytes());
    b.extend_from_slice(&1i32.to_be_bytes());
    let m = read_mesh_bytes(&b, "hand.ply", None).unwrap();
    assert_eq!((m.n_vertices(), m.n_triangles()), (4, 4));
    assert_eq!(m.positions()[3], Point3::new(0.0, 0.0, 1.0));
    assert!((m.signed_volume() - 1.0 / 6.0).abs() < 1e-15);
    assert_eq!(m.vertex_colors().unwrap()[2], [20, 20, 250, 255]);
    assert_eq!(m.vertex_quality().unwrap(), &[0.0, 0.25, 0.5, 0.75]);
}

#[test]
fn ply_colour_and_quality_round_trip_in_every_encoding() {
    let mut m = cube(3.0);
    m.set_vertex_colors(Some((0..8u8).map(|i| [i, 255 - i, 3 * i, 200]).collect())).unwrap();
    m.set_vertex_quality(Some((0..8).map(|i| (i as f64).sqrt()).collect())).unwrap();
    for enc in [PlyEncoding::Ascii, PlyEncoding::BinaryLe, PlyEncoding::BinaryBe] {
        let r = roundtrip(&m, MeshFormat::Ply(enc), "q.ply");
        assert_eq!(r.vertex_colors(), m.vertex_colors(), "{enc:?}");
        assert_eq!(r.vertex_quality(), m.vertex_quality(), "{enc:?}");
    }
}

#[test]
fn obj_quads_polygons_negative_indices_and_groups() {
    // The unit cube as six quads in two groups, with texture/normal references and a pentagon
    // (the top face split by a collinear midpoint) written with negative indices.
    let text =
        "# cube\nmtllib x.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 0 0 1\nv 1 0 1\nv 0 1 1\nv 1 1 1\n\
v 0.5 0 1\nvt 0 0\nvn 0 0 1\ng sides\nf 1/1/1 3/1/1 4/1/1 2/1/1\nf 1//1 2//1 6//1 5//1\nf 3 7 8 4\n\
f 1 5 7 3\nf 2 4 8 6\ng top lid\nusemtl m\nf -5 -1 -4 -2 -3\n";
    let m = read_mesh_bytes(text.as_bytes(), "cube.obj", None).unwrap();
    // 5 quads -> 10 triangles, the pentagon -> 3.
    assert_eq!(m.n_triangles(), 13);
    assert!((m.signed_volume() - 1.0).abs() < 1e-15);
    assert!((m.area() - 6.0).abs() < 1e-14);
    let l = m.face_labels().unwrap();
    assert_eq!(l.names, vec!["sides".to_string(), "top lid".to_string()]);
    assert_eq!(l.per_triangle.iter().filter(|&&i| i == 1).count(), 3);
    // Labels and colours survive our own round trip.
    let mut c = cube(1.0);
    c.set_face_labels(Some(FaceLabels {
        names: vec!["a".into(), "b".into()],
        per_triangle: (0..12).map(|t| (t >= 4) as u32).collect(),
    }))
    .unwrap();
    c.set_vertex_colors(Some((0..8u8).map(|i| [i * 30, 0, 255, 255]).collect())).unwrap();
    let r = roundtrip(&c, MeshFormat::Obj, "l.obj");
    assert_eq!(r.face_labels(), c.face_labels());
    assert_eq!(r.vertex_colors(), c.vertex_colors());
}

#[test]
fn write_mesh_picks_format_from_extension_and_writes_atomically() {
    let dir = tempfile::tempdir().unwrap();
    let c = cube(1.5);
    for ext in ["stl", "obj", "ply", "3mf"] {
        let p = dir.path().join(format!("c.{ext}"));
        write_mesh(&p, &c, &WriteOptions { format: None, header: Some("prov".into()) }).unwrap();
        let r = jawcad_meshio::read_mesh(&p).unwrap();
        assert_eq!(r.signed_volume(), 1.5f64.powi(3), "{ext}");
    }
    // Only the four outputs: no temporary files left behind.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 4);
    let e = write_mesh(&dir.path().join("c.xyz"), &c, &WriteOptions::default()).unwrap_err();
    assert!(e.to_string().contains("unknown mesh format"));
    // The binary STL header carries the provenance line.
    let b = std::fs::read(dir.path().join("c.stl")).unwrap();
    assert!(b.starts_with(b"prov"));
    let ply = std::fs::read(dir.path().join("c.ply")).unwrap();
    assert!(ply.starts_with(b"ply\nformat binary_little_endian 1.0\ncomment prov\n"));
}
