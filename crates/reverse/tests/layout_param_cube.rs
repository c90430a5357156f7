//! The parametrisation against a closed form: a cube whose six faces are uniform `n × n` grids and
//! whose layout is the six faces themselves (built here by hand). The cotangent Laplacian reproduces
//! linear functions on a planar uniform grid (the clipped diagonal weights cancel by symmetry), so the
//! harmonic map of each face must be exactly its affine grid, `(i/n, j/n)`.

use jawcad_core::Point3;
use jawcad_mesh::TriMesh;
use jawcad_reverse::param::parametrize;
use jawcad_reverse::{LayoutEdge, LayoutQuad, QuadLayout};
use std::collections::HashMap;

/// Face origin corner and the two axis directions (unit lattice steps), `u × v` outward.
const FACES: [([i32; 3], [i32; 3], [i32; 3]); 6] = [
    ([0, 0, 0], [0, 1, 0], [1, 0, 0]), // z = 0, normal -z
    ([0, 0, 1], [1, 0, 0], [0, 1, 0]), // z = 1, normal +z
    ([0, 0, 0], [1, 0, 0], [0, 0, 1]), // y = 0, normal -y
    ([0, 1, 0], [0, 0, 1], [1, 0, 0]), // y = 1, normal +y
    ([0, 0, 0], [0, 0, 1], [0, 1, 0]), // x = 0, normal -x
    ([1, 0, 0], [0, 1, 0], [0, 0, 1]), // x = 1, normal +x
];

#[test]
fn cube_faces_map_to_their_affine_grids() {
    let n = 6i32;
    let side_mm = 12.0;
    let mut id: HashMap<[i32; 3], u32> = HashMap::new();
    let mut pos = Vec::new();
    let mut vid = |l: [i32; 3], pos: &mut Vec<Point3>| -> u32 {
        *id.entry(l).or_insert_with(|| {
            pos.push(Point3::new(l[0] as f64, l[1] as f64, l[2] as f64) * (side_mm / n as f64));
            (pos.len() - 1) as u32
        })
    };
    let lat = |f: usize, i: i32, j: i32| -> [i32; 3] {
        let (o, u, v) = FACES[f];
        [0, 1, 2].map(|k| o[k] * n + i * u[k] + j * v[k])
    };
    let mut tris = Vec::new();
    let mut face_quad = Vec::new();
    let mut grid_of: Vec<HashMap<u32, [f64; 2]>> = vec![HashMap::new(); 6];
    for (f, grid) in grid_of.iter_mut().enumerate() {
        for j in 0..=n {
            for i in 0..=n {
                let v = vid(lat(f, i, j), &mut pos);
                grid.insert(v, [i as f64 / n as f64, j as f64 / n as f64]);
            }
        }
        for j in 0..n {
            for i in 0..n {
                let [a, b, c, d] = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
                    .map(|(x, y)| vid(lat(f, x, y), &mut pos));
                tris.push([a, b, c]);
                tris.push([a, c, d]);
                face_quad.extend_from_slice(&[f as u32, f as u32]);
            }
        }
    }
    let mesh = TriMesh::new(pos.clone(), tris).unwrap();
    assert!((mesh.area() - 6.0 * side_mm * side_mm).abs() < 1e-9);
    assert!(mesh.signed_volume() > 0.0, "faces outward");
    // Layout vertices: the 8 cube corners; edges: the 12 cube edges as lattice paths.
    let corner_lat: Vec<[i32; 3]> =
        (0..8).map(|c| [c & 1, (c >> 1) & 1, (c >> 2) & 1].map(|x| x * n)).collect();
    let corners: Vec<u32> = corner_lat.iter().map(|l| id[l]).collect();
    let cidx = |l: [i32; 3]| corner_lat.iter().position(|&c| c == l).unwrap() as u32;
    let mut edges: Vec<LayoutEdge> = Vec::new();
    let mut quads = Vec::new();
    for f in 0..6 {
        let cl = [lat(f, 0, 0), lat(f, n, 0), lat(f, n, n), lat(f, 0, n)];
        let cs = cl.map(cidx);
        let mut sides = [(0u32, false); 4];
        for k in 0..4 {
            let (a, b) = (cs[k], cs[(k + 1) % 4]);
            let found = edges.iter().position(|e| e.ends == [a, b] || e.ends == [b, a]);
            let e = match found {
                Some(e) => e,
                None => {
                    let (la, lb) = (cl[k], cl[(k + 1) % 4]);
                    let path =
                        (0..=n).map(|t| id[&[0, 1, 2].map(|q| la[q] + (lb[q] - la[q]) / n * t)]).collect();
                    edges.push(LayoutEdge { ends: [a, b], path });
                    edges.len() - 1
                }
            };
            sides[k] = (e as u32, edges[e].ends[0] != a);
        }
        quads.push(LayoutQuad { corners: cs, sides });
    }
    assert_eq!(edges.len(), 12);
    let layout = QuadLayout { mesh, corners, edges, quads, face_quad };
    let param = parametrize(&layout).unwrap();
    for (f, grid) in grid_of.iter().enumerate() {
        assert_eq!(param.quads[f].len(), ((n + 1) * (n + 1)) as usize);
        for &(v, uv) in &param.quads[f] {
            let g = grid[&v];
            assert!(
                (uv[0] - g[0]).abs() < 1e-12 && (uv[1] - g[1]).abs() < 1e-12,
                "face {f} vertex {v}: {uv:?} vs {g:?}"
            );
        }
    }
}
