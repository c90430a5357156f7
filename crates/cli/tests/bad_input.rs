//! Every file of the broken-input corpus (`jawcad_meshio::bad_input_cases`) through the CLI: a clear
//! one-line error naming the file, a non-zero exit, and no output file (nor a temporary one) left behind.

use std::process::Command;

#[test]
fn every_broken_file_gives_one_line_error_nonzero_exit_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let inputs = dir.path().join("in");
    let outputs = dir.path().join("out");
    std::fs::create_dir_all(&outputs).unwrap();
    let files = jawcad_meshio::write_bad_input_corpus(&inputs).unwrap();
    assert!(files.len() >= 10, "the corpus has the issue's cases");
    for f in &files {
        let name = f.file_name().unwrap().to_string_lossy().to_string();
        for (cmd, out_name) in [("repair", "fixed.stl"), ("convert", "converted.ply")] {
            let out = outputs.join(out_name);
            let r = Command::new(env!("CARGO_BIN_EXE_jawcad"))
                .args(["--quiet", "mesh", cmd])
                .arg(f)
                .arg("-o")
                .arg(&out)
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&r.stderr);
            let lines: Vec<&str> = stderr.lines().collect();
            if cmd == "convert" && (name == "nonmanifold_fan.stl" || name == "all_degenerate.stl") {
                // These read fine: converting is allowed, repair is what refuses them.
                assert!(r.status.success(), "{name}: convert: {stderr}");
                std::fs::remove_file(&out).unwrap();
                continue;
            }
            assert!(!r.status.success(), "{name}: mesh {cmd} succeeded on a broken file");
            assert_eq!(lines.len(), 1, "{name}: mesh {cmd}: one line expected, got {stderr:?}");
            assert!(lines[0].starts_with("jawcad: error: "), "{name}: {}", lines[0]);
            assert!(lines[0].contains(&name), "{name}: the error names the file: {}", lines[0]);
            assert!(!out.exists(), "{name}: mesh {cmd} left an output file");
            let left: Vec<_> = std::fs::read_dir(&outputs).unwrap().collect();
            assert!(left.is_empty(), "{name}: mesh {cmd} left files behind: {left:?}");
        }
    }
}

#[test]
fn check_runs_on_bad_meshes_and_strict_exits_with_status_2() {
    let dir = tempfile::tempdir().unwrap();
    let files = jawcad_meshio::write_bad_input_corpus(dir.path()).unwrap();
    let fan = files.iter().find(|f| f.ends_with("nonmanifold_fan.stl")).unwrap();
    let r = Command::new(env!("CARGO_BIN_EXE_jawcad"))
        .args(["mesh", "check", "--json"])
        .arg(fan)
        .output()
        .unwrap();
    assert!(r.status.success());
    let doc: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    // The corpus builds one edge shared by three triangles.
    assert_eq!(doc["report"]["non_manifold_edges"], 1);
    assert_eq!(doc["report"]["n_triangles"], 3);
    let r = Command::new(env!("CARGO_BIN_EXE_jawcad"))
        .args(["mesh", "check", "--strict"])
        .arg(fan)
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
}
