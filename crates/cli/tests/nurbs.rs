//! `jawcad nurbs fit` end to end, read back by an independent CAD kernel: gmsh from PyPI (it embeds
//! OpenCASCADE; `.ci/run` installs it into `.venv` from `tools/reference/requirements.txt`) opens
//! the STEP and IGES files, and the test checks that every solid is closed, that its volume is the
//! mesh's, and that points gmsh evaluates on every face lie within the reported deviation of the
//! mesh. Skipped with a printed reason where gmsh or the shared data are missing (a user's clone);
//! under CI a missing gmsh is an error.

use jawcad_mesh::bvh::Bvh;
use std::path::{Path, PathBuf};
use std::process::Command;

fn run(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_jawcad")).args(args).output().unwrap()
}

fn ok(args: &[&str]) -> std::process::Output {
    let out = run(args);
    assert!(out.status.success(), "jawcad {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    out
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The venv's python if gmsh imports there.
fn gmsh_python() -> Option<PathBuf> {
    let py = repo().join(".venv/bin/python");
    let ok = py.exists()
        && Command::new(&py)
            .args(["-c", "import gmsh"])
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false);
    if ok {
        return Some(py);
    }
    assert!(std::env::var_os("CI").is_none(), "CI must have gmsh in .venv (see .ci/run)");
    println!("SKIP: .venv/bin/python with gmsh not found (run .ci/run once to install the peers)");
    None
}

/// gmsh's view of a CAD file, with points at `samples` (unit-square fractions) on every face.
fn readback(py: &Path, file: &Path, samples: &[[f64; 2]]) -> serde_json::Value {
    let script = repo().join("tools/reference/gmsh_readback.py");
    let out = Command::new(py)
        .arg(&script)
        .arg(file)
        .arg("--samples")
        .arg(serde_json::to_string(samples).unwrap())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "gmsh read-back of {}: {}",
        file.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

const SAMPLES: [[f64; 2]; 5] = [[0.5, 0.5], [0.2, 0.3], [0.8, 0.7], [0.1, 0.9], [0.9, 0.15]];

/// Checks a read-back: `names` solids, each closed, with the given volumes (relative tolerance), and
/// every sampled face point within `max_mm` of one of the meshes. Returns the largest distance.
fn check_readback(
    doc: &serde_json::Value,
    names: &[&str],
    volumes: &[f64],
    meshes: &[&Bvh],
    max_mm: f64,
) -> f64 {
    assert_eq!(doc["errors"].as_array().map(Vec::len), Some(0), "{}", doc["errors"]);
    let vols = doc["volumes"].as_array().unwrap();
    assert_eq!(vols.len(), names.len(), "one solid per body");
    for (v, (name, vol)) in vols.iter().zip(names.iter().zip(volumes)) {
        assert_eq!(v["closed"], true, "{name} closed");
        assert!(v["name"].as_str().unwrap().ends_with(name), "{} vs {name}", v["name"]);
        let got = v["volume"].as_f64().unwrap();
        assert!((got - vol).abs() < 2e-3 * vol.abs(), "{name}: gmsh volume {got} vs {vol}");
    }
    let mut worst = 0.0f64;
    for f in doc["surfaces"].as_array().unwrap() {
        for p in f["points"].as_array().unwrap() {
            let q = jawcad_core::Point3::new(
                p[0].as_f64().unwrap(),
                p[1].as_f64().unwrap(),
                p[2].as_f64().unwrap(),
            );
            let d =
                meshes.iter().map(|b| b.closest_point(&q).unwrap().distance()).fold(f64::INFINITY, f64::min);
            worst = worst.max(d);
        }
    }
    assert!(
        worst <= max_mm + 1e-6,
        "a face point read back by gmsh is {worst} mm from the mesh (reported max {max_mm})"
    );
    worst
}

#[test]
fn the_shared_mandible_as_step_and_iges_read_back_closed_within_the_deviation() {
    let mesh_path = repo().join("../shared/data/mandible/artisynth_dynjaw/jaw_smooth.obj");
    if !mesh_path.exists() {
        println!("SKIP: {} not found (the shared data are not in a user's clone)", mesh_path.display());
        return;
    }
    let Some(py) = gmsh_python() else { return };
    let d = tempfile::tempdir().unwrap();
    let (step, iges, report) = (d.path().join("m.step"), d.path().join("m.igs"), d.path().join("r.json"));
    let tess = d.path().join("patches.ply");
    let out = ok(&[
        "--quiet",
        "nurbs",
        "fit",
        s(&mesh_path),
        "--step",
        s(&step),
        "--iges",
        s(&iges),
        "--report",
        s(&report),
        "--spans",
        "3",
        "--tessellation",
        s(&tess),
    ]);
    println!("{}", String::from_utf8_lossy(&out.stdout));
    let rep: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let q = &rep["bodies"][0]["reconstruction"]["quality"];
    let max = q["deviation"]["max_mm"].as_f64().unwrap();
    // The paper's manual reconstruction (max 0.18 mm, RMSE 0.08 mm, G1) and the targets:
    // max ≤ 0.2 mm, RMSE ≤ 0.08 mm, G1 ≤ 0.5°, gaps ≤ 0.01 mm.
    assert!(max <= 0.2, "max deviation {max} mm: {q}");
    assert!(q["deviation"]["rmse_mm"].as_f64().unwrap() <= 0.08, "{q}");
    assert!(q["g1_max_deg"].as_f64().unwrap() <= 0.5, "{q}");
    assert!(q["gap_max_mm"].as_f64().unwrap() < 1e-9, "patches share their boundaries: {q}");
    assert!(rep["provenance"]["inputs"][0]["sha256"].as_str().unwrap().len() == 64);
    // The tessellation: 9 × 9 vertices per patch, one quality value per patch.
    let patches = q["patches"].as_u64().unwrap() as usize;
    let t = jawcad_meshio::read_mesh(&tess).unwrap();
    assert_eq!(t.n_vertices(), 81 * patches);
    assert_eq!(t.vertex_quality().map(<[f64]>::len), Some(81 * patches));
    let mesh = jawcad_meshio::read_mesh(&mesh_path).unwrap();
    let bvh = Bvh::build(&mesh);
    for file in [&step, &iges] {
        let doc = readback(&py, file, &SAMPLES);
        let worst = check_readback(&doc, &["mandible"], &[mesh.signed_volume()], &[&bvh], max);
        println!(
            "{}: closed, volume {}, sampled points at most {worst:.4} mm from the mesh",
            file.display(),
            doc["volumes"][0]["volume"]
        );
    }
}

#[test]
fn ct_layers_become_named_solids_with_their_materials() {
    let Some(py) = gmsh_python() else { return };
    let d = tempfile::tempdir().unwrap();
    let nii = d.path().join("ct.nii.gz");
    ok(&["--quiet", "phantom", "ct", "-o", s(&nii), "--voxel", "1.0"]);
    let layers = d.path().join("layers");
    let stl = d.path().join("mandible.stl");
    ok(&["--quiet", "ct", "mandible", s(&nii), "-o", s(&stl), "--layers", s(&layers)]);
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(layers.join("materials.json")).unwrap()).unwrap();
    let entries = manifest["layers"].as_array().unwrap();
    assert!(entries.len() >= 2, "cortical and spongiosa at least: {entries:?}");
    let step = d.path().join("layers.step");
    let iges = d.path().join("layers.igs");
    let report = d.path().join("r.json");
    // Coarse patches keep the test quick; the figures are checked on the shared mandible above.
    ok(&[
        "--quiet",
        "nurbs",
        "fit",
        "--layers",
        s(&layers),
        "--step",
        s(&step),
        "--iges",
        s(&iges),
        "--report",
        s(&report),
        "--patch-size",
        "6",
        "--spans",
        "2",
    ]);
    let rep: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let bodies = rep["bodies"].as_array().unwrap();
    let names: Vec<&str> = bodies.iter().map(|b| b["name"].as_str().unwrap()).collect();
    let ours: Vec<f64> = bodies.iter().map(|b| b["shell"]["signed_volume_mm3"].as_f64().unwrap()).collect();
    let meshes: Vec<(String, jawcad_mesh::TriMesh)> = entries
        .iter()
        .map(|l| {
            let f = l["file"].as_str().unwrap();
            let stem = Path::new(f).file_stem().unwrap().to_str().unwrap().to_string();
            (stem, jawcad_meshio::read_mesh(&layers.join(f)).unwrap())
        })
        .collect();
    let bvhs: Vec<Bvh> = meshes.iter().map(|(_, m)| Bvh::build(m)).collect();
    let bvh_refs: Vec<&Bvh> = bvhs.iter().collect();
    let max = bodies
        .iter()
        .map(|b| b["reconstruction"]["quality"]["deviation"]["max_mm"].as_f64().unwrap())
        .fold(0.0, f64::max);
    for file in [&step, &iges] {
        let doc = readback(&py, file, &SAMPLES);
        // gmsh's volume of each solid is ours (its own integration of the same surfaces) ...
        check_readback(&doc, &names, &ours, &bvh_refs, max);
        // ... and each layer's solids together hold the layer mesh's volume, within what the
        // deviation allows.
        for (stem, mesh) in &meshes {
            let total: f64 = doc["volumes"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|v| {
                    let n = v["name"].as_str().unwrap();
                    n.ends_with(&format!("/{stem}")) || n.contains(&format!("/{stem}_"))
                })
                .map(|v| v["volume"].as_f64().unwrap())
                .sum();
            // Two closed surfaces at most `max` apart enclose volumes differing by at most about
            // area × max.
            let want = mesh.signed_volume();
            let bound = mesh.area() * max;
            assert!(
                (total - want).abs() < bound,
                "{stem}: solids {total} mm³ vs mesh {want} mm³ (bound {bound})"
            );
        }
    }
    // The manifest's material names are in the STEP file, with the bodies.
    let text = std::fs::read_to_string(&step).unwrap();
    for l in entries {
        if let Some(m) = l["material"].as_str() {
            assert!(text.contains(&format!("'{m}'")), "material {m} in the STEP file");
        }
    }
}
