//! `check` and `repair` on every mesh under `../shared/data`, against trimesh.
//!
//! Reference: `crates/cli/tests/data/trimesh_real_data.json`, made by
//! `.venv/bin/python tools/reference/trimesh_real_data.py ../shared/data` (trimesh 5.2.4, numpy 2.4.6).
//! The script welds bit-identical vertices with numpy (`np.unique(axis=0)`), as jawcad's exact weld does,
//! and measures the welded mesh. The test skips with a printed reason when `../shared/data` is absent.

use jawcad_mesh::check::{check, CheckOptions, SelfIntersectionMode};
use jawcad_mesh::repair::{repair, OrientMode, RepairOptions, WeldMode};
use serde_json::Value;
use std::path::PathBuf;

fn shared_data() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    p.is_dir().then_some(p)
}

fn reference() -> Value {
    let text = include_str!("data/trimesh_real_data.json");
    serde_json::from_str(text).expect("reference JSON parses")
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(f64::MIN_POSITIVE)
}

#[track_caller]
fn assert_close(what: &str, file: &str, ours: f64, theirs: f64, rel: f64) {
    assert!(close(ours, theirs, rel), "{file}: {what}: jawcad {ours} vs trimesh {theirs} (rel {rel})");
}

#[test]
fn check_and_repair_match_trimesh_on_every_shared_mesh() {
    let Some(root) = shared_data() else {
        println!("skipped: ../shared/data is absent (a user's clone has no shared data)");
        return;
    };
    let reference = reference();
    let meshes = reference["meshes"].as_array().expect("meshes array");
    assert!(meshes.len() >= 14, "the reference covers every shared mesh");
    for r in meshes {
        let file = r["file"].as_str().unwrap();
        let path = root.join(file);
        let mesh = jawcad_meshio::read_mesh(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(mesh.n_triangles() as u64, r["triangles"].as_u64().unwrap(), "{file}: triangles");

        // Weld exactly and change nothing else: the mesh trimesh's figures describe.
        let weld_only =
            RepairOptions { weld: WeldMode::Exact, orient: OrientMode::Keep, ..Default::default() };
        let (welded, _) = repair(&mesh, &weld_only).unwrap();
        let opts = CheckOptions { max_intersection_pairs: 5, self_intersections: SelfIntersectionMode::Skip };
        let c = check(&welded, &opts);
        let dup = r["duplicate_triangles"].as_u64().unwrap() as usize;
        assert_eq!(
            c.n_triangles + dup,
            mesh.n_triangles(),
            "{file}: only duplicates are dropped by the weld"
        );
        assert_eq!(
            c.n_vertices - c.unreferenced_vertices,
            r["referenced_vertices"].as_u64().unwrap() as usize,
            "{file}: welded vertices"
        );
        // trimesh joins faces only across edges with exactly two faces; jawcad also across non-manifold
        // edges, so the counts agree where there are none, and jawcad's is never larger.
        let tm_components = r["face_components"].as_u64().unwrap() as usize;
        if c.non_manifold_edges == 0 {
            assert_eq!(c.components, tm_components, "{file}: edge-connected components");
        } else {
            assert!(
                c.components <= tm_components,
                "{file}: components {} vs trimesh {tm_components}",
                c.components
            );
        }
        // trimesh keeps duplicate triangles (their edges count twice more); repair drops them, so the edge
        // figures are comparable only where there are none.
        if dup == 0 {
            assert_eq!(
                c.closed,
                r["watertight"].as_bool().unwrap(),
                "{file}: closed vs trimesh is_watertight"
            );
            assert_eq!(
                c.boundary_edges as u64,
                r["boundary_edges"].as_u64().unwrap(),
                "{file}: boundary edges"
            );
            assert_eq!(
                c.non_manifold_edges as u64,
                r["non_manifold_edges"].as_u64().unwrap(),
                "{file}: non-manifold edges"
            );
            assert_eq!(c.n_edges as u64, r["edges"].as_u64().unwrap(), "{file}: unique edges");
            assert_eq!(
                c.euler_characteristic,
                r["euler_number"].as_i64().unwrap(),
                "{file}: Euler characteristic"
            );
            assert_close("area", file, c.area_mm2, r["area_mm2"].as_f64().unwrap(), 1e-9);
            assert_close(
                "edge length mean",
                file,
                c.edge_length.mean,
                r["edge_length"]["mean"].as_f64().unwrap(),
                1e-9,
            );
            assert_close(
                "angle mean",
                file,
                c.angle_deg.mean,
                r["angle_deg"]["mean"].as_f64().unwrap(),
                1e-9,
            );
        }
        if r["watertight"].as_bool().unwrap() && r["winding_consistent"].as_bool().unwrap() {
            assert_close("volume", file, c.signed_volume_mm3, r["signed_volume_mm3"].as_f64().unwrap(), 1e-9);
        }
        assert_close(
            "edge length min",
            file,
            c.edge_length.min,
            r["edge_length"]["min"].as_f64().unwrap(),
            1e-9,
        );
        assert_close(
            "edge length max",
            file,
            c.edge_length.max,
            r["edge_length"]["max"].as_f64().unwrap(),
            1e-9,
        );
        // trimesh takes angles by arccos of a dot product, which loses ~1e-8 rad near 0° and 180°; compare
        // extreme angles to 1e-5° absolute.
        for (k, ours) in [("min", c.angle_deg.min), ("max", c.angle_deg.max)] {
            let theirs = r["angle_deg"][k].as_f64().unwrap();
            assert!((ours - theirs).abs() < 1e-5, "{file}: angle {k}: jawcad {ours} vs trimesh {theirs}");
        }
        let bb = c.bounding_box.unwrap();
        for k in 0..3 {
            assert_close("bbox min", file, bb.min[k], r["bounds_min"][k].as_f64().unwrap(), 1e-12);
            assert_close("bbox max", file, bb.max[k], r["bounds_max"][k].as_f64().unwrap(), 1e-12);
        }

        // The default repair: never opens a mesh further, and keeps a valid solid as it was.
        let (fixed, report) = repair(&mesh, &RepairOptions::default()).unwrap();
        let f = check(&fixed, &opts);
        assert!(f.boundary_edges <= c.boundary_edges, "{file}: repair opened edges ({report})");
        if r["watertight"].as_bool().unwrap() && r["winding_consistent"].as_bool().unwrap() {
            assert!(f.closed && f.outward == Some(true), "{file}: a closed, consistent mesh stays a solid");
            assert_close(
                "repaired volume",
                file,
                f.signed_volume_mm3,
                r["signed_volume_mm3"].as_f64().unwrap().abs(),
                1e-9,
            );
        }
        println!(
            "{file}: {} tris, closed {}, components {}, χ {}, area {:.3}, boundary edges {} -> {} after repair",
            c.n_triangles, c.closed, c.components, c.euler_characteristic, c.area_mm2, c.boundary_edges, f.boundary_edges
        );
    }
}

#[test]
fn cli_check_json_reports_the_shared_mandible() {
    let Some(root) = shared_data() else {
        println!("skipped: ../shared/data is absent");
        return;
    };
    let path = root.join("mandible/artisynth_dynjaw/jaw_smooth.obj");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_jawcad"))
        .args(["mesh", "check", "--json"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let doc: Value = serde_json::from_slice(&out.stdout).unwrap();
    // SOURCES.md: 20,882 vertices, 41,760 triangles, watertight, one piece.
    assert_eq!(doc["report"]["n_vertices"], 20882);
    assert_eq!(doc["report"]["n_triangles"], 41760);
    assert_eq!(doc["report"]["closed"], true);
    assert_eq!(doc["report"]["components"], 1);
    assert_eq!(doc["provenance"]["tool"], "jawcad");
    assert_eq!(doc["provenance"]["inputs"][0]["sha256"].as_str().unwrap().len(), 64);
}
