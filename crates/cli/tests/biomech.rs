//! `jawcad biomech` end to end: the report holds an equilibrium solution (residuals under 1e-9) and
//! forces scaled so that the tooth reaction equals the measured bite; bad input is a one-line error.

use std::process::Command;

#[test]
fn biomech_report_scales_the_forces_to_the_bite() {
    let d = tempfile::tempdir().unwrap();
    let report = d.path().join("bio.json");
    let out = Command::new(env!("CARGO_BIN_EXE_jawcad"))
        .args(["--quiet", "biomech", "--bite-force", "91", "--report", report.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let sol = &r["solution"];
    assert!(sol["force_residual_n"].as_f64().unwrap() < 1e-9);
    assert!(sol["moment_residual_nmm"].as_f64().unwrap() < 1e-9);
    // Scaling is linear: every scaled force is the Table 1 force times 91 / |T|.
    let k = 91.0 / sol["tooth_magnitude_n"].as_f64().unwrap();
    let (m, s) =
        (r["muscles"]["muscles"].as_array().unwrap(), r["scaled_muscles"]["muscles"].as_array().unwrap());
    assert_eq!(m.len(), 12);
    for (a, b) in m.iter().zip(s) {
        for c in 0..3 {
            let (fa, fb) = (a["force_n"][c].as_f64().unwrap(), b["force_n"][c].as_f64().unwrap());
            assert!((fa * k - fb).abs() < 1e-9, "{}: {fa} × {k} ≠ {fb}", a["name"]);
        }
    }
    // A muscle that does not exist is a clear error.
    let bad = Command::new(env!("CARGO_BIN_EXE_jawcad"))
        .args(["--quiet", "biomech", "--exclude", "XYZ"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("XYZ"));
}
