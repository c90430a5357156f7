//! A corpus of broken mesh files, generated on request (never committed as binary junk), for the
//! readers' tests and for the CLI's end-to-end test (`jawcad` must exit with an error and write no
//! output for every case with [`Expected::Error`]). Two more files read fine but are bad meshes:
//! `nonmanifold_fan.stl` and `all_degenerate.stl`, for `mesh check` / `mesh repair`.

use std::io;
use std::path::{Path, PathBuf};

/// What reading a corpus file must give.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Expected {
    /// A one-line error containing the file name and every one of these fragments.
    Error(&'static [&'static str]),
    /// The file reads, but the mesh is bad in the way described.
    BadMesh(&'static str),
}

/// One file of the corpus.
#[derive(Clone, Debug)]
pub struct BadInputCase {
    /// File name, with the extension that selects the reader.
    pub file_name: &'static str,
    /// What is wrong with it.
    pub description: &'static str,
    /// The file's bytes.
    pub bytes: Vec<u8>,
    /// What reading it must give.
    pub expected: Expected,
}

/// A binary STL from raw `f32` corners (NaN and infinities allowed), with `count` in the header.
fn stl_bytes(header: &[u8], count: u32, tris: &[[[f32; 3]; 3]]) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b[..header.len().min(80)].copy_from_slice(&header[..header.len().min(80)]);
    b.extend_from_slice(&count.to_le_bytes());
    for t in tris {
        b.extend_from_slice(&[0u8; 12]);
        for c in t {
            for x in c {
                b.extend_from_slice(&x.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0, 0]);
    }
    b
}

fn strip(n: usize) -> Vec<[[f32; 3]; 3]> {
    (0..n)
        .map(|i| {
            let x = i as f32;
            [[x, 0.0, 0.0], [x + 1.0, 0.0, 0.0], [x, 1.0, 0.0]]
        })
        .collect()
}

const TETRA_OBJ_HEAD: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";

/// Every case of the corpus.
pub fn bad_input_cases() -> Vec<BadInputCase> {
    let mut cases = Vec::new();
    let mut add = |file_name, description, bytes, expected| {
        cases.push(BadInputCase { file_name, description, bytes, expected });
    };
    add("empty.stl", "zero bytes", Vec::new(), Expected::Error(&["whole file", "empty file"]));
    let ten = stl_bytes(b"jawcad corpus", 10, &strip(10));
    add(
        "truncated_binary.stl",
        "binary STL cut in the middle of triangle 5",
        ten[..84 + 50 * 5 + 17].to_vec(),
        Expected::Error(&["byte 80", "header says 10 triangles", "truncated"]),
    );
    add(
        "count_lies.stl",
        "binary STL whose header claims 100 triangles but holds 10",
        stl_bytes(b"jawcad corpus", 100, &strip(10)),
        Expected::Error(&["byte 80", "header says 100 triangles", "5084 bytes"]),
    );
    add(
        "claims_2gb.stl",
        "binary STL whose count claims about 2 GB, in a 134-byte file: refused without allocating",
        stl_bytes(b"jawcad corpus", 42_949_673, &strip(1)),
        Expected::Error(&["byte 80", "header says 42949673 triangles", "2147483734 bytes"]),
    );
    add(
        "solid_header_truncated.stl",
        "binary STL whose header starts with 'solid', truncated",
        stl_bytes(b"solid part exported by a CAD tool", 4, &strip(3)),
        Expected::Error(&["byte 80", "header says 4 triangles"]),
    );
    let mut t = strip(2);
    t[1][1][0] = f32::NAN;
    add(
        "nan_coordinate.stl",
        "binary STL with a NaN x in triangle 1, corner 1",
        stl_bytes(b"jawcad corpus", 2, &t),
        Expected::Error(&["byte 158", "triangle 1 corner 1", "non-finite"]),
    );
    let mut t = strip(2);
    t[0][2][2] = f32::INFINITY;
    add(
        "inf_coordinate.stl",
        "binary STL with an infinite z in triangle 0, corner 2",
        stl_bytes(b"jawcad corpus", 2, &t),
        Expected::Error(&["byte 120", "triangle 0 corner 2", "non-finite"]),
    );
    let facet = "facet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 1 0 0\n  vertex 0 1 0\n endloop\nendfacet\n";
    add(
        "nan_ascii.stl",
        "ASCII STL with 'nan' as a coordinate on line 11",
        format!("solid x\n{facet}facet normal 0 0 1\n outer loop\n  vertex nan 0 0\n").into_bytes(),
        Expected::Error(&["line 11", "not finite"]),
    );
    add(
        "truncated_ascii.stl",
        "ASCII STL that ends inside a facet",
        format!("solid x\n{facet}facet normal 0 0 1\n outer loop\n  vertex 0 0 0\n").into_bytes(),
        Expected::Error(&["line 12", "truncated"]),
    );
    add(
        "index_out_of_range.obj",
        "OBJ face referring to vertex 9 of 3",
        format!("{TETRA_OBJ_HEAD}f 1 2 9\n").into_bytes(),
        Expected::Error(&["line 4", "face index 9 is out of range"]),
    );
    add(
        "zero_index.obj",
        "OBJ face with index 0 (OBJ counts from 1)",
        format!("{TETRA_OBJ_HEAD}f 0 1 2\n").into_bytes(),
        Expected::Error(&["line 4", "index 0"]),
    );
    let mut b = b"v 0 0 0\nv 1 0 0 # caf".to_vec();
    b.extend_from_slice(&[0xE9, 0xFF, b'\n']);
    b.extend_from_slice(b"v 0 1 0\nf 1 2 3\n");
    add("non_utf8.obj", "OBJ with Latin-1 bytes on line 2", b, Expected::Error(&["line 2", "UTF-8"]));
    add(
        "nan.obj",
        "OBJ vertex with a NaN coordinate",
        b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n".to_vec(),
        Expected::Error(&["line 2", "not finite"]),
    );
    add(
        "two_corner_face.obj",
        "OBJ face with two corners",
        format!("{TETRA_OBJ_HEAD}f 1 2\n").into_bytes(),
        Expected::Error(&["line 4", "2 corners"]),
    );
    let ply_head =
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
element face 1\nproperty list uchar int vertex_indices\nend_header\n";
    add(
        "index_out_of_range.ply",
        "ASCII PLY face referring to vertex 7 of 3",
        format!("{ply_head}0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n").into_bytes(),
        Expected::Error(&["line 13", "refers to vertex 7"]),
    );
    add(
        "inf.ply",
        "ASCII PLY vertex with an infinite coordinate",
        format!("{ply_head}0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n").into_bytes(),
        Expected::Error(&["line 11", "vertex 1 has a non-finite coordinate"]),
    );
    let mut b =
        b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
            .to_vec();
    for x in [0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0] {
        b.extend_from_slice(&x.to_le_bytes());
    }
    add(
        "truncated_binary.ply",
        "binary PLY that ends inside vertex 2",
        b,
        Expected::Error(&["byte", "truncated"]),
    );
    add(
        "huge_count.ply",
        "binary PLY header claiming 3 000 000 000 vertices in a tiny file: refused without allocating",
        b"ply\nformat binary_little_endian 1.0\nelement vertex 3000000000\nproperty double x\n\
property double y\nproperty double z\nend_header\n\x00\x00\x00\x00"
            .to_vec(),
        Expected::Error(&["header says 3000000000 vertex records", "lying count"]),
    );
    add(
        "no_end_header.ply",
        "PLY whose header never ends",
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n".to_vec(),
        Expected::Error(&["line 4", "end_header"]),
    );
    add(
        "not_a_zip.3mf",
        "3MF that is not a ZIP archive",
        b"this is plain text pretending to be a 3MF package".to_vec(),
        Expected::Error(&["byte 0", "not a ZIP archive"]),
    );
    let mut good = Vec::new();
    let tri = tetra();
    let _ = crate::threemf::write_3mf(&mut good, &tri, None);
    let half = good.len() / 2;
    add(
        "truncated.3mf",
        "3MF package cut in half (no central directory)",
        good[..half].to_vec(),
        Expected::Error(&["not a ZIP archive"]),
    );
    // Corrupt the model part's compressed data (it is the last entry, just before the directory).
    let mut bad = good.clone();
    if let Some(p) = find(&bad, b"3D/3dmodel.model") {
        let data = p + "3D/3dmodel.model".len();
        for k in 0..8 {
            if let Some(x) = bad.get_mut(data + 10 + k) {
                *x ^= 0x5A;
            }
        }
    }
    add(
        "corrupt_deflate.3mf",
        "3MF package whose model part's compressed bytes are damaged",
        bad,
        Expected::Error(&["ZIP entry \"3D/3dmodel.model\""]),
    );
    // Reads fine, bad meshes.
    add(
        "nonmanifold_fan.stl",
        "three triangles sharing the edge (0,0,0)-(1,0,0): a non-manifold edge",
        stl_bytes(
            b"jawcad corpus",
            3,
            &[
                [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
                [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
                [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, -1.0, -1.0]],
            ],
        ),
        Expected::BadMesh("3 triangles, 5 vertices, one edge shared by 3 triangles"),
    );
    add(
        "all_degenerate.stl",
        "three zero-area triangles (collinear and repeated corners)",
        stl_bytes(
            b"jawcad corpus",
            3,
            &[
                [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
                [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
                [[5.0, 5.0, 5.0], [5.0, 5.0, 5.0], [5.0, 5.0, 5.0]],
            ],
        ),
        Expected::BadMesh("3 triangles, every one of zero area"),
    );
    cases
}

fn tetra() -> jawcad_mesh::TriMesh {
    use jawcad_core::Point3;
    jawcad_mesh::TriMesh::from_parts_trusted(
        vec![
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
            Point3::new(0.0, 0.0, 1.0),
        ],
        vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    )
}

fn find(h: &[u8], n: &[u8]) -> Option<usize> {
    h.windows(n.len()).position(|w| w == n)
}

/// Writes every case of [`bad_input_cases`] into `dir` (created if missing); returns the paths.
pub fn write_bad_input_corpus(dir: &Path) -> io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    bad_input_cases()
        .into_iter()
        .map(|c| {
            let p = dir.join(c.file_name);
            std::fs::write(&p, &c.bytes)?;
            Ok(p)
        })
        .collect()
}
