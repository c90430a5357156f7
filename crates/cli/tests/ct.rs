//! `jawcad ct mandible` end to end on the phantom CT (NIfTI and DICOM written by `jawcad phantom ct`): a
//! closed mandible, its report and overlays; and broken scans (a truncated NIfTI, a DICOM series with a
//! missing slice) give one-line errors naming the file, a non-zero exit and no output at all.

use std::path::Path;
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

#[test]
fn phantom_ct_gives_a_closed_mandible_with_report_and_overlays() {
    let d = tempfile::tempdir().unwrap();
    let nii = d.path().join("ct.nii.gz");
    ok(&["--quiet", "phantom", "ct", "-o", s(&nii), "--voxel", "1.0"]);
    let out = d.path().join("out");
    std::fs::create_dir(&out).unwrap();
    let stl = out.join("mandible.stl");
    let report = out.join("report.json");
    let ov = out.join("overlays");
    ok(&["--quiet", "ct", "mandible", s(&nii), "-o", s(&stl), "--report", s(&report), "--overlays", s(&ov)]);
    let check = ok(&["mesh", "check", "--json", s(&stl)]);
    let doc: serde_json::Value = serde_json::from_slice(&check.stdout).unwrap();
    let r = &doc["report"];
    assert_eq!(r["closed"], true, "{r}");
    assert_eq!(r["components"], 1, "{r}");
    assert_eq!(r["outward"], true, "{r}");
    assert!(r["signed_volume_mm3"].as_f64().unwrap() > 1000.0, "{r}");
    let rep: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert!(rep.get("provenance").is_some(), "the report carries provenance");
    let pngs = std::fs::read_dir(&ov)
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().extension() == Some("png".as_ref()));
    assert_eq!(pngs.count(), 3, "axial, coronal and sagittal overlays");
}

#[test]
fn broken_scans_give_one_line_errors_and_no_output() {
    let d = tempfile::tempdir().unwrap();
    let nii = d.path().join("ct.nii.gz");
    ok(&["--quiet", "phantom", "ct", "-o", s(&nii), "--voxel", "1.5"]);
    let bytes = std::fs::read(&nii).unwrap();
    let truncated = d.path().join("truncated.nii.gz");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let dcm = d.path().join("series");
    ok(&["--quiet", "phantom", "ct", "-o", s(&dcm), "--voxel", "1.5"]);
    let mut slices: Vec<_> = std::fs::read_dir(&dcm).unwrap().map(|e| e.unwrap().path()).collect();
    slices.sort();
    let gone = slices[slices.len() / 2].clone();
    std::fs::remove_file(&gone).unwrap();
    for (scan, names) in [(&truncated, "truncated.nii.gz"), (&dcm, "IM0")] {
        let out = d.path().join("out");
        std::fs::create_dir_all(&out).unwrap();
        let r = run(&[
            "--quiet",
            "ct",
            "mandible",
            s(scan),
            "-o",
            s(&out.join("m.stl")),
            "--report",
            s(&out.join("r.json")),
            "--overlays",
            s(&out.join("ov")),
        ]);
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success(), "{scan:?}: succeeded");
        let lines: Vec<&str> = stderr.lines().collect();
        assert_eq!(lines.len(), 1, "one line expected, got {stderr:?}");
        assert!(lines[0].starts_with("jawcad: error: ") && lines[0].contains(names), "{}", lines[0]);
        let left: Vec<_> = std::fs::read_dir(&out).unwrap().collect();
        assert!(left.is_empty(), "{scan:?}: left files behind: {left:?}");
    }
}
