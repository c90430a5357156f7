//! Writes seed inputs for the fuzz targets: the bad-input corpus plus a small valid mesh in every
//! format, sorted into `fuzz/corpus/<target>/` by extension.
//!
//! `cargo run -p jawcad-meshio --example fuzz_seeds -- fuzz/corpus`

use jawcad_meshio::{bad_input_cases, write_mesh_to, MeshFormat, PlyEncoding};
use std::path::PathBuf;

fn main() -> std::io::Result<()> {
    let root = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "fuzz/corpus".into()));
    let target = |ext: &str| match ext {
        "stl" => "fuzz_stl",
        "obj" => "fuzz_obj",
        "ply" => "fuzz_ply",
        _ => "fuzz_3mf",
    };
    let mut files: Vec<(String, Vec<u8>)> =
        bad_input_cases().into_iter().map(|c| (c.file_name.to_string(), c.bytes)).collect();
    let mut m = jawcad_mesh::primitives::unit_tetrahedron();
    m.set_vertex_colors(Some(vec![[1, 2, 3, 4]; 4])).expect("4 colours");
    m.set_vertex_quality(Some(vec![0.5; 4])).expect("4 values");
    for (f, name) in [
        (MeshFormat::StlBinary, "good_binary.stl"),
        (MeshFormat::StlAscii, "good_ascii.stl"),
        (MeshFormat::Obj, "good.obj"),
        (MeshFormat::Ply(PlyEncoding::Ascii), "good_ascii.ply"),
        (MeshFormat::Ply(PlyEncoding::BinaryLe), "good_le.ply"),
        (MeshFormat::Ply(PlyEncoding::BinaryBe), "good_be.ply"),
        (MeshFormat::ThreeMf, "good.3mf"),
    ] {
        let mut b = Vec::new();
        write_mesh_to(&mut b, &m, f, Some("seed")).expect("write to memory");
        files.push((name.to_string(), b));
    }
    for (name, bytes) in files {
        let ext = name.rsplit('.').next().unwrap_or("");
        let dir = root.join(target(ext));
        std::fs::create_dir_all(&dir)?;
        std::fs::write(dir.join(&name), bytes)?;
    }
    Ok(())
}
