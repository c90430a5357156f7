//! The plate designer's boolean against manifold3d: a curved plate (21 332 triangles) minus ten
//! countersunk cutters, built in Rust exactly as `tools/reference/boolean_peer.py` builds it for
//! manifold3d 3.5.4. Reference figures from
//! `/work/peers-work/venv/bin/python tools/reference/boolean_peer.py --peers /work/peers-work/inputs/boolean`:
//!
//! ```text
//! plate: 21332 triangles, volume 1549.766576, genus 0
//! rust-equivalent plate - 10 cutters: volume 1462.598816 mm^3, genus 10, 24266 triangles
//! peers' plate - 10 holes: volume 1462.598375 mm^3, genus 10, 24336 triangles
//! ```
//! manifold3d reads `f32` coordinates, which moves the plate's vertices by up to 4e-6 mm: the volumes
//! agree to about 1e-6 relative, the clean-up adds at most `max_move_mm` times the seam band's area.

mod boolean_util;

use jawcad_core::Point3;
use jawcad_mesh::boolean::{difference_all, BooleanOptions};
use jawcad_mesh::check::{check, CheckOptions};
use jawcad_mesh::TriMesh;

const MANIFOLD_PLATE_VOLUME: f64 = 1549.766576;
const MANIFOLD_RESULT_VOLUME: f64 = 1462.598816;
const MANIFOLD_PEERS_RESULT_VOLUME: f64 = 1462.598375;

fn assert_plate_result(plate: &TriMesh, tools: &[TriMesh], expected_volume: f64) {
    let opts = BooleanOptions::default();
    let r = difference_all(plate, tools, &opts).expect("boolean");
    let rep = check(&r.mesh, &CheckOptions::default());
    assert!(rep.is_valid_solid(), "{:?}", rep.problems());
    assert_eq!(rep.genus, Some(10));
    assert_eq!(rep.components, 1);
    // The inputs' own triangles are kept as they are: the rule is 1° or the inputs' own minimum (the
    // peers' plate from manifold3d's refine_to_length has a 0.866° triangle).
    let input_min =
        tools.iter().chain([plate]).map(|m| jawcad_mesh::boolean::min_angle_edge(m).0).fold(1.0, f64::min);
    assert!(
        r.report.min_angle_deg >= input_min - 1e-9,
        "min angle {} (inputs {input_min})",
        r.report.min_angle_deg
    );
    assert!(r.report.min_edge_mm >= 1e-3, "min edge {}", r.report.min_edge_mm);
    let v = r.mesh.signed_volume();
    // 1e-5 relative covers manifold3d's f32 input; the clean-up moves the surface by ≤ 10 µm on a
    // seam band of a few mm² per hole.
    assert!(
        (v - expected_volume).abs() < 1e-5 * expected_volume,
        "volume {v} vs manifold3d {expected_volume}"
    );
    println!(
        "volume {v} (manifold3d {expected_volume}), {} triangles, report {:?}",
        r.mesh.n_triangles(),
        r.report
    );
}

#[test]
fn rust_built_plate_matches_manifold3d() {
    let plate = boolean_util::plate();
    assert_eq!(plate.n_triangles(), 21332);
    assert!((plate.signed_volume() - MANIFOLD_PLATE_VOLUME).abs() < 1e-5 * MANIFOLD_PLATE_VOLUME);
    assert_plate_result(&plate, &boolean_util::cutters(10), MANIFOLD_RESULT_VOLUME);
}

fn read_raw(dir: &std::path::Path, stem: &str) -> Option<TriMesh> {
    let v = std::fs::read(dir.join(format!("{stem}_v.f64"))).ok()?;
    let f = std::fs::read(dir.join(format!("{stem}_f.u32"))).ok()?;
    let pos: Vec<Point3> = v
        .chunks_exact(24)
        .map(|c| {
            let g = |k: usize| f64::from_le_bytes(c[8 * k..8 * k + 8].try_into().unwrap_or([0; 8]));
            Point3::new(g(0), g(1), g(2))
        })
        .collect();
    let tris: Vec<[u32; 3]> = f
        .chunks_exact(12)
        .map(|c| {
            let g = |k: usize| u32::from_le_bytes(c[4 * k..4 * k + 4].try_into().unwrap_or([0; 4]));
            [g(0), g(1), g(2)]
        })
        .collect();
    TriMesh::new(pos, tris).ok()
}

/// The peers' exported input (`export_inputs.py boolean`), when present: the ten holes come as one
/// mesh of ten components, which `difference_all` takes as one tool.
#[test]
fn peers_exported_plate_matches_manifold3d() {
    let dir = std::path::Path::new("/work/peers-work/inputs/boolean");
    let (Some(plate), Some(tool)) = (read_raw(dir, "plate"), read_raw(dir, "tool_10holes")) else {
        println!(
            "skipped: the peers' exported input is not at {} (run export_inputs.py boolean)",
            dir.display()
        );
        return;
    };
    assert_plate_result(&plate, &[tool], MANIFOLD_PEERS_RESULT_VOLUME);
}
