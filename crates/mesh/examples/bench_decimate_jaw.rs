//! Decimation benchmark on the peers' 2.6 M-triangle marching-cubes jaw mesh (the input
//! meshoptimizer is timed on by `tools/reference/peer_decimate_meshopt.py`), to the CT paper's
//! 4.3 %: prints the median and minimum time of several runs and the report.
//!
//! ```text
//! cargo run --release -p jawcad-mesh --example bench_decimate_jaw -- DIR [RUNS] [--hausdorff] [--check] [--threads N] [--out FILE.stl]
//! ```
//! `DIR` holds `jaw_mesh_v.f32` and `jaw_mesh_f.u32` (raw little-endian arrays, made by
//! `PEERS_WORK=/work/peers-work python ../shared/peers/export_inputs.py jaw_mesh`). With
//! `--hausdorff` the symmetric Hausdorff distance to the input is printed (vertices and 0.5 mm face
//! samples in both directions, as `jawcad mesh distance --face-spacing 0.5`); with `--check` the
//! topology of input and output (closed, manifold, oriented, genus); with `--out` the output is
//! written as binary STL (`f32`), e.g. for `jawcad mesh distance`. Set
//! `JAWCAD_DECIMATE_TIMING=1` to print the time of each phase. The CPU time (all threads) is
//! printed too: on a machine shared with other work it is the steadier figure.

use jawcad_core::Point3;
use jawcad_mesh::check::{check, CheckOptions, SelfIntersectionMode};
use jawcad_mesh::decimate::{decimate, DecimateOptions};
use jawcad_mesh::distance::{mesh_distance, Directions, DistanceOptions, Sampling, SignMode};
use jawcad_mesh::TriMesh;
use std::time::Instant;

fn read_raw(path: &str) -> Vec<u8> {
    match std::fs::read(path) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("bench_decimate_jaw: cannot read {path}: {e}");
            std::process::exit(2);
        }
    }
}

/// User + system CPU time of this process (all threads), from /proc/self/stat (Linux, 100 Hz; 0
/// elsewhere): with other work loading the machine it varies less than the wall time.
fn cpu_seconds() -> f64 {
    let Ok(s) = std::fs::read_to_string("/proc/self/stat") else { return 0.0 };
    let Some(rest) = s.rsplit(')').next() else { return 0.0 };
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    // Fields 14 and 15 of stat (utime, stime) are at 11 and 12 after the command name.
    (tick(11) + tick(12)) / 100.0
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(dir) = args.first() else {
        eprintln!(
            "usage: bench_decimate_jaw DIR [RUNS] [--hausdorff] [--check] [--threads N] [--out FILE.stl]"
        );
        std::process::exit(2);
    };
    let runs: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let hausdorff = args.iter().any(|a| a == "--hausdorff");
    if let Some(i) = args.iter().position(|a| a == "--threads") {
        let t: usize = args.get(i + 1).and_then(|s| s.parse().ok()).unwrap_or(0);
        rayon::ThreadPoolBuilder::new().num_threads(t).build_global().ok();
    }
    let vb = read_raw(&format!("{dir}/jaw_mesh_v.f32"));
    let fb = read_raw(&format!("{dir}/jaw_mesh_f.u32"));
    let pos: Vec<Point3> = vb
        .chunks_exact(12)
        .map(|c| {
            let f = |k: usize| f32::from_le_bytes([c[k], c[k + 1], c[k + 2], c[k + 3]]) as f64;
            Point3::new(f(0), f(4), f(8))
        })
        .collect();
    let tris: Vec<[u32; 3]> = fb
        .chunks_exact(12)
        .map(|c| {
            let f = |k: usize| u32::from_le_bytes([c[k], c[k + 1], c[k + 2], c[k + 3]]);
            [f(0), f(4), f(8)]
        })
        .collect();
    let mesh = match TriMesh::new(pos, tris) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("bench_decimate_jaw: invalid input mesh: {e}");
            std::process::exit(2);
        }
    };
    let opts = DecimateOptions::to_ratio(0.043);
    let mut times = Vec::new();
    let mut cpu = Vec::new();
    let mut last = None;
    for _ in 0..runs.max(1) {
        let c0 = cpu_seconds();
        let t0 = Instant::now();
        let r = decimate(&mesh, &opts);
        times.push(t0.elapsed().as_secs_f64());
        cpu.push(cpu_seconds() - c0);
        last = Some(r);
    }
    let (out, rep) = match last {
        Some(Ok(x)) => x,
        Some(Err(e)) => {
            eprintln!("bench_decimate_jaw: {e}");
            std::process::exit(1);
        }
        None => unreachable!("runs >= 1"),
    };
    times.sort_by(f64::total_cmp);
    cpu.sort_by(f64::total_cmp);
    println!(
        "jawcad decimate: {} -> {} triangles (target {}), median {:.3} s, min {:.3} s over {} runs, {} threads; CPU (all threads) min {:.2} s",
        rep.triangles_in,
        rep.triangles_out,
        rep.target_triangles,
        times[times.len() / 2],
        times[0],
        times.len(),
        rayon::current_num_threads(),
        cpu[0]
    );
    println!(
        "  passes {}, collapses {}, rejected flip {} topology {}, max collapse error {:.4} mm",
        rep.passes, rep.collapses, rep.rejected_flip, rep.rejected_topology, rep.max_collapse_error_mm
    );
    // FNV-1a over the output's coordinate bits and indices: equal for any thread count.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: u64| {
        h ^= x;
        h = h.wrapping_mul(0x0100_0000_01b3);
    };
    for p in out.positions() {
        for c in [p.x, p.y, p.z] {
            eat(c.to_bits());
        }
    }
    for t in out.triangles() {
        for &v in t {
            eat(v as u64);
        }
    }
    println!("  output hash {h:016x}");
    if let Some(i) = args.iter().position(|a| a == "--out") {
        let Some(path) = args.get(i + 1) else {
            eprintln!("bench_decimate_jaw: --out needs a file name");
            std::process::exit(2);
        };
        // Binary STL: 80-byte header, triangle count, then per triangle the normal, the three
        // corners (f32) and a zero attribute word.
        let mut b = Vec::with_capacity(84 + 50 * out.n_triangles());
        b.extend_from_slice(&[b' '; 80]);
        b.extend_from_slice(&(out.n_triangles() as u32).to_le_bytes());
        for t in 0..out.n_triangles() {
            let [p, q, r] = out.triangle(t);
            let n = (q - p).cross(&(r - p));
            let n = if n.norm() > 0.0 { n.normalize() } else { n };
            for c in [n.x, n.y, n.z, p.x, p.y, p.z, q.x, q.y, q.z, r.x, r.y, r.z] {
                b.extend_from_slice(&(c as f32).to_le_bytes());
            }
            b.extend_from_slice(&[0, 0]);
        }
        if let Err(e) = std::fs::write(path, &b) {
            eprintln!("bench_decimate_jaw: cannot write {path}: {e}");
            std::process::exit(1);
        }
    }
    if args.iter().any(|a| a == "--check") {
        let copts =
            CheckOptions { self_intersections: SelfIntersectionMode::Skip, ..CheckOptions::default() };
        for (name, m) in [("input", &mesh), ("output", &out)] {
            let c = check(m, &copts);
            println!(
                "  {name}: closed {}, edge-manifold {}, vertex-manifold {}, oriented {}, genus {:?}, components {}, degenerate {}",
                c.closed,
                c.edge_manifold,
                c.vertex_manifold,
                c.consistently_oriented,
                c.genus,
                c.components,
                c.degenerate_triangles
            );
        }
    }
    if hausdorff {
        let dopts = DistanceOptions {
            sampling: Sampling::VerticesAndFaces { spacing_mm: 0.5 },
            directions: Directions::Both,
            sign: SignMode::Unsigned,
        };
        match mesh_distance(&mesh, &out, &dopts) {
            Ok(d) => {
                let r = &d.report;
                println!(
                    "  Hausdorff to the input: {:.4} mm (input->output max {:.4}, p99 {:.4}, mean {:.5}; output->input max {:.4})",
                    r.hausdorff,
                    r.a_to_b.max,
                    r.a_to_b.p99,
                    r.a_to_b.mean,
                    r.b_to_a.map_or(f64::NAN, |s| s.max)
                );
                let worst = |v: &[f64], m: &TriMesh| {
                    let i = (0..v.len()).max_by(|&i, &j| v[i].total_cmp(&v[j])).unwrap_or(0);
                    (v.get(i).copied().unwrap_or(0.0), m.positions().get(i).copied())
                };
                println!("  worst input vertex: {:?}", worst(&d.a_vertex, &mesh));
                if let Some(b) = &d.b_vertex {
                    println!("  worst output vertex: {:?}", worst(b, &out));
                }
            }
            Err(e) => eprintln!("bench_decimate_jaw: distance: {e}"),
        }
    }
}
