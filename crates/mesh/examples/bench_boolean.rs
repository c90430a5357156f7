//! Benchmark of the plate designer's boolean: a curved plate of 21 332 triangles minus ten
//! countersunk cutters (the construction of `tools/reference/boolean_peer.py`), and, when present,
//! the peers' exported input (`/work/peers-work/inputs/boolean`, from `export_inputs.py boolean`).
//! Prints the median and fastest of 21 runs and the fastest time of each stage. Run with
//! `cargo run --release -p jawcad-mesh --example bench_boolean [DIR]` (DIR: an extra input as raw
//! `plate_{v.f64,f.u32}` and `tools_{v.f64,f.u32}` files); the manifold3d figure of the same
//! session comes from `tools/reference/boolean_peer.py --peers /work/peers-work/inputs/boolean`.

#[path = "../tests/boolean_util/mod.rs"]
mod boolean_util;

use jawcad_core::Point3;
use jawcad_mesh::boolean::{difference_all, BooleanOptions, BooleanResult};
use jawcad_mesh::TriMesh;
use std::time::Instant;

fn read_raw(dir: &std::path::Path, stem: &str) -> Option<TriMesh> {
    let v = std::fs::read(dir.join(format!("{stem}_v.f64"))).ok()?;
    let f = std::fs::read(dir.join(format!("{stem}_f.u32"))).ok()?;
    let pos = v
        .chunks_exact(24)
        .map(|c| {
            let g = |k: usize| f64::from_le_bytes(c[8 * k..8 * k + 8].try_into().unwrap_or([0; 8]));
            Point3::new(g(0), g(1), g(2))
        })
        .collect();
    let tris = f
        .chunks_exact(12)
        .map(|c| {
            let g = |k: usize| u32::from_le_bytes(c[4 * k..4 * k + 4].try_into().unwrap_or([0; 4]));
            [g(0), g(1), g(2)]
        })
        .collect();
    TriMesh::new(pos, tris).ok()
}

fn run(name: &str, plate: &TriMesh, tools: &[TriMesh]) {
    let opts = BooleanOptions::default();
    let mut times = Vec::new();
    let mut last: Option<BooleanResult> = None;
    let mut stage_min: Vec<f64> = Vec::new();
    for _ in 0..21 {
        let t = Instant::now();
        let r = difference_all(plate, tools, &opts);
        times.push(t.elapsed().as_secs_f64() * 1e3);
        match r {
            Ok(r) => {
                let t = &r.report.timings_ms;
                let v = [
                    t.validate_ms,
                    t.tool_union_ms,
                    t.intersect_ms,
                    t.split_ms,
                    t.classify_ms,
                    t.assemble_ms,
                    t.cleanup_ms,
                    t.check_ms,
                    t.total_ms,
                ];
                if stage_min.is_empty() {
                    stage_min = v.to_vec();
                }
                for (m, x) in stage_min.iter_mut().zip(v) {
                    *m = m.min(x);
                }
                last = Some(r)
            }
            Err(e) => {
                println!("{name}: error: {e}");
                return;
            }
        }
    }
    times.sort_by(f64::total_cmp);
    let Some(r) = last else { return };
    println!(
        "{name}: plate {} tris - {} tools -> {} tris, volume {:.6} mm^3 | median {:.2} ms, min {:.2} ms | \
         min angle {:.3} deg, min edge {:.4} mm, cleaned {}",
        plate.n_triangles(),
        tools.len(),
        r.mesh.n_triangles(),
        r.mesh.signed_volume(),
        times[times.len() / 2],
        times[0],
        r.report.min_angle_deg,
        r.report.min_edge_mm,
        r.report.cleaned
    );
    let names =
        ["validate", "tool_union", "intersect", "split", "classify", "assemble", "cleanup", "check", "total"];
    let parts: Vec<String> = names.iter().zip(&stage_min).map(|(n, m)| format!("{n} {m:.2}")).collect();
    println!("  fastest per stage (ms): {}", parts.join(", "));
}

fn main() {
    println!("# threads: {}", rayon::current_num_threads());
    run("rust-built plate", &boolean_util::plate(), &boolean_util::cutters(10));
    // An extra input: `bench_boolean DIR` reads DIR/plate_{v,f} and DIR/tools_{v,f} (raw little-endian
    // f64 positions and u32 triangles).
    if let Some(d) = std::env::args().nth(1) {
        let d = std::path::Path::new(&d);
        match (read_raw(d, "plate"), read_raw(d, "tools")) {
            (Some(p), Some(t)) => run(&d.display().to_string(), &p, &[t]),
            _ => println!("{}: skipped (plate_v.f64 / tools_v.f64 missing)", d.display()),
        }
    }
    let dir = std::path::Path::new("/work/peers-work/inputs/boolean");
    match (read_raw(dir, "plate"), read_raw(dir, "tool_10holes")) {
        (Some(p), Some(t)) => run("peers' input", &p, &[t]),
        _ => println!("peers' input: skipped ({} absent)", dir.display()),
    }
}
