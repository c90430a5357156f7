//! Shared checks for the fuzz targets: a reader must never panic, and whatever it accepts must be a
//! valid mesh that our writer and reader round-trip.

use jawcad_meshio::{read_mesh_bytes, write_mesh_to, MeshFormat};

/// Reads `data` as `format`; on success checks the mesh invariants and a write/read round trip.
pub fn check(data: &[u8], name: &str, format: MeshFormat) {
    let Ok(m) = read_mesh_bytes(data, name, Some(format)) else { return };
    let n = m.n_vertices();
    assert!(m.triangles().iter().flatten().all(|&i| (i as usize) < n));
    assert!(m.positions().iter().all(|p| p.x.is_finite() && p.y.is_finite() && p.z.is_finite()));
    // Binary STL rounds to f32, which can overflow to infinity for huge f64 values: use the exact
    // ASCII form for STL input; every other format round-trips exactly in itself.
    let out_format = match format {
        MeshFormat::StlBinary | MeshFormat::StlAscii => MeshFormat::StlAscii,
        f => f,
    };
    let mut bytes = Vec::new();
    write_mesh_to(&mut bytes, &m, out_format, Some("fuzz")).expect("writing to memory cannot fail");
    let back = read_mesh_bytes(&bytes, name, Some(out_format)).expect("our own output must read back");
    assert_eq!(back.n_triangles(), m.n_triangles());
    if !matches!(out_format, MeshFormat::StlAscii) {
        assert_eq!(back.positions(), m.positions());
        assert_eq!(back.triangles(), m.triangles());
    }
}
