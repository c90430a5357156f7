//! End-to-end runs of the `jawcad` binary: the phantoms, the demo, rendering, repair and distance,
//! with determinism across thread counts (byte-identical outputs) and provenance in the outputs.

use std::path::Path;
use std::process::Command;

fn jawcad(args: &[&str]) -> std::process::Output {
    let out = Command::new(env!("CARGO_BIN_EXE_jawcad")).args(args).output().unwrap();
    assert!(out.status.success(), "jawcad {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    out
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn phantom_mandible_is_a_valid_solid_and_identical_for_one_and_two_threads() {
    let d = tempfile::tempdir().unwrap();
    let a = d.path().join("a.stl");
    let b = d.path().join("b.stl");
    jawcad(&[
        "--quiet",
        "--threads",
        "1",
        "phantom",
        "mandible",
        "-o",
        a.to_str().unwrap(),
        "--resolution",
        "1.0",
    ]);
    jawcad(&[
        "--quiet",
        "--threads",
        "2",
        "phantom",
        "mandible",
        "-o",
        b.to_str().unwrap(),
        "--resolution",
        "1.0",
    ]);
    assert_eq!(read(&a), read(&b), "byte-identical for 1 and 2 threads");
    let lm: serde_json::Value = serde_json::from_slice(&read(&d.path().join("a_landmarks.json"))).unwrap();
    assert_eq!(lm["provenance"]["operation"], "phantom mandible");
    assert!(
        lm["landmarks"]["condylion"]["left"].is_array() || lm["landmarks"]["condylion"]["left"].is_object()
    );
    let out = jawcad(&["mesh", "check", "--json", a.to_str().unwrap()]);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let r = &doc["report"];
    assert_eq!(r["closed"], true);
    assert_eq!(r["edge_manifold"], true);
    assert_eq!(r["outward"], true);
    assert_eq!(r["genus"], 0);
    assert_eq!(r["components"], 1);
    // docs/phantoms.md: bicondylar width 112.7 mm at scale 1 (literature range 100–125 mm).
    let w = r["bounding_box"]["extent"][0].as_f64().unwrap();
    assert!((100.0..125.0).contains(&w), "bicondylar width {w}");
    // The STL header carries the provenance line.
    assert!(read(&a)[..80].starts_with(b"jawcad "));
}

#[test]
fn phantom_ct_nifti_and_dicom_and_arches_are_written() {
    let d = tempfile::tempdir().unwrap();
    let nii = d.path().join("jaw.nii.gz");
    jawcad(&["--quiet", "phantom", "ct", "-o", nii.to_str().unwrap(), "--voxel", "1.5"]);
    let (vol, _) = jawcad_dicom::nifti::read_nifti(&nii).unwrap();
    let dcm = d.path().join("dicom");
    jawcad(&["--quiet", "phantom", "ct", "-o", dcm.to_str().unwrap(), "--voxel", "1.5"]);
    let (vol2, _) = jawcad_dicom::dicom_read::read_dicom_series(
        &dcm,
        &jawcad_dicom::dicom_read::DicomReadOptions::default(),
    )
    .unwrap();
    // The same phantom written both ways reads back to the same voxels and geometry.
    assert_eq!(vol.dims(), vol2.dims());
    assert_eq!(vol.data(), vol2.data());
    assert!((vol.origin() - vol2.origin()).norm() < 1e-4);
    // Air (−1000 HU) and bone (> +450 HU) are both present.
    assert!(vol.data().iter().any(|&v| v < -900) && vol.data().iter().any(|&v| v > 450));

    let arches = d.path().join("arches");
    jawcad(&["--quiet", "phantom", "arches", "-o", arches.to_str().unwrap()]);
    let truth: serde_json::Value = serde_json::from_slice(&read(&arches.join("truth.json"))).unwrap();
    assert_eq!(truth["truth"]["true_upper_to_occlusion_matrix"].as_array().unwrap().len(), 4);
    let upper = jawcad_meshio::read_mesh(&arches.join("upper.stl")).unwrap();
    assert!(upper.n_triangles() > 10_000);
}

#[test]
fn demo_render_repair_and_distance_run_end_to_end() {
    let d = tempfile::tempdir().unwrap();
    let demo = d.path().join("demo");
    let out = jawcad(&["--quiet", "demo", "-o", demo.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("verdict: VALID SOLID"), "{text}");
    let stl = demo.join("mandible.stl");

    // Render twice with different thread counts: byte-identical PNGs.
    let p1 = d.path().join("v1.png");
    let p2 = d.path().join("v2.png");
    jawcad(&[
        "--threads",
        "1",
        "render",
        stl.to_str().unwrap(),
        "-o",
        p1.to_str().unwrap(),
        "--width",
        "320",
        "--height",
        "240",
    ]);
    jawcad(&[
        "--threads",
        "2",
        "render",
        stl.to_str().unwrap(),
        "-o",
        p2.to_str().unwrap(),
        "--width",
        "320",
        "--height",
        "240",
    ]);
    // A camera by azimuth/elevation; a bad view is a clear error and writes nothing.
    let p3 = d.path().join("v3.png");
    jawcad(&[
        "render",
        stl.to_str().unwrap(),
        "-o",
        p3.to_str().unwrap(),
        "--view",
        "-30,15",
        "--width",
        "64",
        "--height",
        "48",
    ]);
    let bad = d.path().join("bad.png");
    let r = Command::new(env!("CARGO_BIN_EXE_jawcad"))
        .args(["render", stl.to_str().unwrap(), "-o", bad.to_str().unwrap(), "--view", "sideways"])
        .output()
        .unwrap();
    assert!(!r.status.success() && !bad.exists());
    let png = read(&p1);
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(png, read(&p2));

    // Smooth with the CT paper's 0.2 mm cap, then measure: no vertex moved more than the cap, so the
    // vertex-to-surface distance is at most 0.2 mm too.
    let sm = d.path().join("smooth.stl");
    jawcad(&[
        "--quiet",
        "mesh",
        "smooth",
        stl.to_str().unwrap(),
        "-o",
        sm.to_str().unwrap(),
        "--max-displacement",
        "0.2",
    ]);
    let ply = d.path().join("dist.ply");
    let out = jawcad(&[
        "--quiet",
        "mesh",
        "distance",
        sm.to_str().unwrap(),
        stl.to_str().unwrap(),
        "--json",
        "--output-a",
        ply.to_str().unwrap(),
    ]);
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let max = doc["report"]["a_to_b"]["max"].as_f64().unwrap();
    assert!(max <= 0.2 + 1e-6 && max > 0.0, "max distance {max}");
    let m = jawcad_meshio::read_mesh(&ply).unwrap();
    let q = m.vertex_quality().expect("distance written as PLY quality");
    assert!(q.iter().all(|v| v.abs() <= 0.2 + 1e-6));
    let img = d.path().join("dist.png");
    jawcad(&[
        "render",
        ply.to_str().unwrap(),
        "-o",
        img.to_str().unwrap(),
        "--scalars",
        "viridis",
        "--label",
        "distance (mm)",
    ]);

    // Repair of a valid solid writes it unchanged in shape and a JSON report with provenance.
    let fixed = d.path().join("fixed.obj");
    let rep = d.path().join("r.json");
    jawcad(&[
        "--quiet",
        "mesh",
        "repair",
        stl.to_str().unwrap(),
        "-o",
        fixed.to_str().unwrap(),
        "--report",
        rep.to_str().unwrap(),
    ]);
    let r: serde_json::Value = serde_json::from_slice(&read(&rep)).unwrap();
    assert_eq!(
        r["provenance"]["inputs"][0]["sha256"].as_str().unwrap(),
        jawcad_core::sha256_hex(&read(&stl))
    );
}
