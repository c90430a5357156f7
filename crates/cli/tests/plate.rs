//! `jawcad plate ...` end to end: the issue's flag-only command on the shared real case, the stable
//! report keys, output formats, byte-identical plates for 1 and 2 threads, keyed errors that leave no
//! output, and `plate init`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_jawcad")).args(args).output().unwrap()
}

fn ok(args: &[&str]) -> Output {
    let out = run(args);
    assert!(out.status.success(), "jawcad {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    out
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The shared real case and its bone, or `None` (with the reason printed) when `../shared` is absent.
fn shared() -> Option<(PathBuf, PathBuf)> {
    let case = repo().join("../shared/cases/jaw_smooth_left_body");
    let bone = repo().join("../shared/data/mandible/artisynth_dynjaw/jaw_smooth.obj");
    if case.join("C1.mrk.json").exists() && bone.exists() {
        Some((case, bone))
    } else {
        eprintln!("skipping: ../shared/cases/jaw_smooth_left_body or its bone mesh is absent");
        None
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The issue's command, flags only, on the shared case.
fn design_real(case: &Path, bone: &Path, out: &Path, report: &Path, extra: &[&str]) -> Output {
    let (c1, c2, holes) = (case.join("C1.mrk.json"), case.join("C2.mrk.json"), case.join("holes.mrk.json"));
    let mut args = vec![
        "--quiet",
        "plate",
        "design",
        "--bone",
        s(bone),
        "--c1",
        s(&c1),
        "--c2",
        s(&c2),
        "--holes",
        s(&holes),
        "--width",
        "4.62",
        "--thickness",
        "2.0",
        "--hole-diameter",
        "2.4",
        "--boss-diameter",
        "7.0",
        "--head-diameter",
        "4.2",
        "--head-height",
        "1.0",
        "--head-angle",
        "90",
        "-o",
        s(out),
        "--report",
        s(report),
    ];
    args.extend_from_slice(extra);
    run(&args)
}

#[test]
fn issue_command_on_the_shared_case_writes_plate_and_report() {
    let Some((case, bone)) = shared() else { return };
    let d = tempfile::tempdir().unwrap();
    let (out, report) = (d.path().join("plate.stl"), d.path().join("report.json"));
    let o = design_real(&case, &bone, &out, &report, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    for key in ["triangles", "volume_mm3", "holes", "total_ms"] {
        assert!(r.get(key).is_some(), "report lacks '{key}'");
    }
    assert_eq!(r["holes"].as_array().unwrap().len(), 6);
    // The plate read back: binary STL, the reported triangle count and volume, a valid solid of genus 6.
    let mesh = jawcad_meshio::read_mesh(&out).unwrap();
    assert_eq!(mesh.n_triangles() as u64, r["triangles"].as_u64().unwrap());
    assert!((mesh.signed_volume() - r["volume_mm3"].as_f64().unwrap()).abs() < 1e-3 * mesh.signed_volume());
    let c = jawcad_mesh::check::check(&mesh, &Default::default());
    assert!(c.is_valid_solid(), "{:?}", c.problems());
    assert_eq!(c.genus, Some(6));
    // Provenance: version, every input's digest, every parameter.
    let prov = &r["provenance"];
    assert_eq!(prov["version"], env!("CARGO_PKG_VERSION"));
    assert!(prov["inputs"].as_array().unwrap().len() >= 4, "bone + three point files");
    assert_eq!(r["parameters"]["width_mm"], 4.62);
    let stl = std::fs::read(&out).unwrap();
    assert_eq!(r["output"]["sha256"], jawcad_core::sha256_hex(&stl));
}

#[test]
fn same_plate_bytes_for_one_and_two_threads_and_other_formats() {
    let Some((case, bone)) = shared() else { return };
    let d = tempfile::tempdir().unwrap();
    let mut bytes = Vec::new();
    for n in ["1", "2"] {
        let (out, report) = (d.path().join(format!("p{n}.stl")), d.path().join(format!("r{n}.json")));
        let o = design_real(&case, &bone, &out, &report, &["--threads", n]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        bytes.push(std::fs::read(&out).unwrap());
    }
    assert!(bytes[0] == bytes[1], "the plate depends on the thread count");
    // ASCII STL and 3MF carry the same mesh.
    let (ascii, tmf) = (d.path().join("a.stl"), d.path().join("p.3mf"));
    assert!(design_real(&case, &bone, &ascii, &d.path().join("ra.json"), &["--format", "stl-ascii"])
        .status
        .success());
    assert!(std::fs::read(&ascii).unwrap().starts_with(b"solid"));
    assert!(design_real(&case, &bone, &tmf, &d.path().join("rt.json"), &[]).status.success());
    let (a, b) = (jawcad_meshio::read_mesh(&ascii).unwrap(), jawcad_meshio::read_mesh(&tmf).unwrap());
    let bin = jawcad_meshio::read_mesh(&d.path().join("p1.stl")).unwrap();
    assert_eq!(a.n_triangles(), bin.n_triangles());
    assert_eq!(b.n_triangles(), bin.n_triangles());
}

#[test]
fn bad_values_and_unknown_keys_name_the_key_and_write_nothing() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("plate.stl");
    // A case file with an unknown key and one with an out-of-range value.
    let template = ok(&["--quiet", "plate", "init", "-o", s(&d.path().join("case.toml"))]);
    assert!(template.status.success());
    let text = std::fs::read_to_string(d.path().join("case.toml")).unwrap();
    let bad_key = d.path().join("bad_key.toml");
    std::fs::write(&bad_key, text.replace("[holes]", "[holes]\nboss_diameter = 7.0")).unwrap();
    let o = run(&["--quiet", "plate", "design", s(&bad_key), "-o", s(&out)]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("holes.boss_diameter"), "{err}");
    let bad_value = d.path().join("bad_value.toml");
    std::fs::write(&bad_value, text.replace("head_angle_deg = 90.0", "head_angle_deg = 200.0")).unwrap();
    let o = run(&["--quiet", "plate", "design", s(&bad_value), "-o", s(&out)]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("countersink.head_angle_deg"));
    // A flag overrides the file and is checked the same way.
    let o = run(&["--quiet", "plate", "design", s(&d.path().join("case.toml")), "--width=-1", "-o", s(&out)]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("plate.width_mm"));
    assert!(!out.exists(), "a failed design left {}", out.display());
    let leftovers: Vec<_> =
        std::fs::read_dir(d.path()).unwrap().filter_map(|e| e.ok()).map(|e| e.file_name()).collect();
    assert!(leftovers.iter().all(|n| !n.to_string_lossy().contains("plate")), "{leftovers:?}");
    // `plate init` refuses to overwrite without --force.
    assert!(!run(&["--quiet", "plate", "init", "-o", s(&d.path().join("case.toml"))]).status.success());
}

#[test]
fn watch_redesigns_when_the_case_file_changes() {
    let Some((case, bone)) = shared() else { return };
    let d = tempfile::tempdir().unwrap();
    let case_file = d.path().join("case.toml");
    let text = format!(
        "version = 1\nbone = {bone:?}\n[points]\nc1 = {c1:?}\nc2 = {c2:?}\nholes = {holes:?}\n[plate]\nwidth_mm = 4.62\nthickness_mm = 2.0\n[holes]\ndiameter_mm = 2.4\nboss_diameter_mm = 7.0\n",
        bone = s(&bone),
        c1 = s(&case.join("C1.mrk.json")),
        c2 = s(&case.join("C2.mrk.json")),
        holes = s(&case.join("holes.mrk.json")),
    );
    std::fs::write(&case_file, &text).unwrap();
    let (out, report) = (d.path().join("plate.stl"), d.path().join("report.json"));
    let mut child = Command::new(env!("CARGO_BIN_EXE_jawcad"))
        .args(["--quiet", "plate", "design", s(&case_file), "-o", s(&out), "--report", s(&report), "--watch"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let width = |p: &Path| -> Option<f64> {
        let r: serde_json::Value = serde_json::from_slice(&std::fs::read(p).ok()?).ok()?;
        r["parameters"]["width_mm"].as_f64()
    };
    let wait_for = |want: f64| {
        let t0 = std::time::Instant::now();
        while t0.elapsed().as_secs() < 60 {
            if width(&report) == Some(want) {
                return true;
            }
            std::thread::sleep(std::time::Duration::from_millis(100));
        }
        false
    };
    let first = wait_for(4.62);
    // Editing the case file re-designs with the new width.
    std::thread::sleep(std::time::Duration::from_millis(1100));
    std::fs::write(&case_file, text.replace("width_mm = 4.62", "width_mm = 5.0")).unwrap();
    let second = wait_for(5.0);
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(first, "no first design");
    assert!(second, "the edit was not picked up");
}
