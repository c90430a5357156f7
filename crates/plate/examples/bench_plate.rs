//! Times `jawcad plate design` step by step: case file read to plate and report written.
//!
//! `cargo run --release -p jawcad-plate --example bench_plate [-- CASE.toml [RUNS]]`
//!
//! Without a case file it designs the shipped phantom case (`cases/phantom_left_body/case.toml`, a
//! 10-hole plate) on the phantom mandible written to a temporary folder. Prints the median of every
//! step over the runs, the median total, and the plate's size.

use jawcad_plate::case::{from_overrides, load_case, CaseOverrides};
use jawcad_plate::report::{design_case, RunOptions};
use std::path::PathBuf;
use std::time::Instant;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = tempfile::tempdir().expect("temporary folder");
    let case_path = match args.first() {
        Some(p) => PathBuf::from(p),
        None => {
            let ph = jawcad_phantom::mandible::mandible(&Default::default()).expect("phantom");
            jawcad_meshio::write_mesh(&dir.path().join("mandible.stl"), &ph.mesh, &Default::default())
                .expect("write");
            let case = concat!(env!("CARGO_MANIFEST_DIR"), "/../../cases/phantom_left_body/case.toml");
            let p = dir.path().join("case.toml");
            std::fs::copy(case, &p).expect("copy case");
            p
        }
    };
    let runs: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(15);
    let out = dir.path().join("plate.stl");
    let report_path = dir.path().join("plate_report.json");
    let mut steps: Vec<(String, Vec<f64>)> = Vec::new();
    let mut totals = Vec::new();
    let mut tris = 0;
    let mut holes = 0;
    for _ in 0..runs {
        let t0 = Instant::now();
        let case = from_overrides(Some(load_case(&case_path).expect("case")), &CaseOverrides::default())
            .expect("case");
        let t_case = t0.elapsed().as_secs_f64() * 1e3;
        let (_, report) = design_case(&case, &out, &RunOptions { started: Some(t0) }).expect("design");
        let t_r = Instant::now();
        let json = serde_json::to_string_pretty(&report).expect("json");
        std::fs::write(&report_path, json).expect("report");
        let report_ms = t_r.elapsed().as_secs_f64() * 1e3;
        let total = t0.elapsed().as_secs_f64() * 1e3;
        let mut row = vec![("read case".to_string(), t_case)];
        row.extend(report.timings_ms.iter().cloned());
        row.push(("write report".to_string(), report_ms));
        if steps.is_empty() {
            steps = row.iter().map(|(n, _)| (n.clone(), Vec::new())).collect();
        }
        for ((_, v), (_, ms)) in steps.iter_mut().zip(&row) {
            v.push(*ms);
        }
        totals.push(total);
        tris = report.triangles;
        holes = report.holes.len();
    }
    println!("plate design, {} runs: {} holes, {} triangles (median ms per step)", runs, holes, tris);
    for (name, v) in &mut steps {
        println!("  {:<14} {:>8.2}", name, median(v));
    }
    println!("  {:<14} {:>8.2}   (case file read to plate and report written)", "total", median(&mut totals));
}
