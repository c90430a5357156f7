//! Benchmark of the linear static solve on a quadratic-tetrahedron cube (Kuhn split of n³
//! hexahedra, 3·(2n+1)³ dofs), clamped at x = 0 with a shear traction on x = L.
//!
//! `cargo run --release -p jawcad-fea --example bench_fea -- [N ...] [--ordering nd|amd]
//! [--solver cholesky|cg|auto] [--precond pmg|bj|jacobi] [--linear] [--check-threads] [--ccx]`
//! (`--ccx` also writes the model as a CalculiX deck and times `ccx` on it, with
//! `OMP_NUM_THREADS` = the rayon thread count).
//! (default sizes 10 15 20 27: about 28 k, 89 k, 207 k and 499 k dofs). Prints one line per size
//! with the times of each stage, nnz of K and L, the residual and the peak resident memory (VmHWM).

use jawcad_core::{NoProgress, Point3, Vector3};
use jawcad_fea::loads::{select_faces, traction_loads};
use jawcad_fea::structured::{box_mesh, GridOptions};
use jawcad_fea::{
    boundary_faces, solve, Body, Material, Model, Ordering, Preconditioner, SolveOptions, SolverKind,
    TetOrder,
};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut sizes: Vec<usize> = Vec::new();
    let mut opts = SolveOptions { solver: SolverKind::Cholesky, reactions: false, ..Default::default() };
    let mut order = TetOrder::Quadratic;
    let mut check_threads = false;
    let mut ccx = false;
    let mut i = 0;
    while i < args.len() {
        match args[i].as_str() {
            "--ordering" => {
                i += 1;
                opts.ordering = if args.get(i).map(String::as_str) == Some("amd") {
                    Ordering::Amd
                } else {
                    Ordering::NestedDissection
                };
            }
            "--solver" => {
                i += 1;
                opts.solver = match args.get(i).map(String::as_str) {
                    Some("cg") => SolverKind::Cg,
                    Some("auto") => SolverKind::Auto,
                    _ => SolverKind::Cholesky,
                };
            }
            "--precond" => {
                i += 1;
                opts.preconditioner = match args.get(i).map(String::as_str) {
                    Some("jacobi") => Preconditioner::Jacobi,
                    Some("bj") => Preconditioner::BlockJacobi,
                    _ => Preconditioner::PMultigrid,
                };
            }
            "--linear" => order = TetOrder::Linear,
            "--check-threads" => check_threads = true,
            "--ccx" => ccx = true,
            s => sizes.push(s.parse().expect("sizes are integers")),
        }
        i += 1;
    }
    if sizes.is_empty() {
        sizes = vec![10, 15, 20, 27];
    }
    println!("threads: {}", rayon::current_num_threads());
    for n in sizes {
        let l = 100.0;
        let t = std::time::Instant::now();
        let mesh = box_mesh(Point3::origin(), [l, l, l], &GridOptions { divisions: [n, n, n], order })
            .expect("mesh");
        let mut model = Model::new(mesh, vec![Body { name: "cube".into(), material: Material::ti6al7nb() }])
            .expect("model");
        for k in 0..model.mesh.num_nodes() as u32 {
            if model.mesh.nodes()[k as usize].x < 1e-9 {
                model.fix_node(k);
            }
        }
        let end = select_faces(&model.mesh, &boundary_faces(&model.mesh), |q| (q.x - l).abs() < 1e-9);
        model.forces = traction_loads(&model.mesh, &end, |_, _| Vector3::new(0.0, 0.0, -1.0));
        let setup_s = t.elapsed().as_secs_f64();
        let sol = match solve(&model, &opts, &NoProgress) {
            Ok(s) => s,
            Err(e) => {
                println!("n={n}: {e}");
                continue;
            }
        };
        let r = &sol.report;
        println!(
            "n={n} {:?} dofs={} reduced={} nnz_k={} nnz_l={} ordering={:?} cg_it={:?} | setup {:.2}s assembly {:.2}s ordering {:.2}s symbolic {:.2}s factor {:.2}s solve {:.2}s total {:.2}s | residual {:.2e} | est {:.0} MiB, VmHWM {:.0} MiB",
            order,
            r.dofs,
            r.reduced_dofs,
            r.nnz_k,
            r.nnz_l,
            r.ordering,
            r.cg_iterations,
            setup_s,
            r.assembly_s,
            r.ordering_s,
            r.symbolic_s,
            r.factor_s,
            r.solve_s,
            r.total_s,
            r.relative_residual,
            r.peak_memory_estimate_bytes as f64 / 1048576.0,
            r.peak_rss_bytes.unwrap_or(0) as f64 / 1048576.0
        );
        if ccx {
            run_ccx(&model, &sol);
        }
        if check_threads {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
            let one = pool.install(|| solve(&model, &opts, &NoProgress)).expect("solve");
            let same = one.displacement_mm == sol.displacement_mm;
            println!(
                "  1-thread result bitwise identical: {same} (1 thread total {:.2}s)",
                one.report.total_s
            );
        }
    }
}

/// Writes `model` as a deck, runs CalculiX on it and prints its wall time and tip displacement.
fn run_ccx(model: &Model, sol: &jawcad_fea::Solution) {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("bench.inp");
    if let Err(e) = jawcad_fea::inp::write_inp(&path, model, &jawcad_fea::inp::InpOptions::default()) {
        println!("  ccx: cannot write the deck: {e}");
        return;
    }
    // CPU time and peak memory through GNU time where it exists (the wall time on a loaded machine
    // says little about a mostly single-threaded solver).
    let gnu_time = std::path::Path::new("/usr/bin/time").exists();
    let mut cmd = if gnu_time {
        let mut c = std::process::Command::new("/usr/bin/time");
        c.args(["-f", "JAWCAD_TIME %e %U %S %M", "ccx"]);
        c
    } else {
        std::process::Command::new("ccx")
    };
    let t = std::time::Instant::now();
    let out = cmd
        .arg("-i")
        .arg("bench")
        .current_dir(dir.path())
        .env("OMP_NUM_THREADS", rayon::current_num_threads().to_string())
        .output();
    let wall = t.elapsed().as_secs_f64();
    match out {
        Ok(o) if o.status.success() => {
            let ours = sol.displacement_mm.iter().fold(0.0f64, |m, u| m.max(u.norm()));
            let stderr = String::from_utf8_lossy(&o.stderr);
            let cpu = stderr.lines().find_map(|l| l.strip_prefix("JAWCAD_TIME ")).map(|l| {
                let v: Vec<f64> = l.split_whitespace().filter_map(|x| x.parse().ok()).collect();
                match v.as_slice() {
                    [_, u, s, m] => format!(", {:.2}s CPU (user+sys), peak {:.0} MiB", u + s, m / 1024.0),
                    _ => String::new(),
                }
            });
            println!(
                "  ccx: {wall:.2}s wall{} on the same model (ours {:.2}s wall); our max |u| {ours:.6e} mm",
                cpu.unwrap_or_default(),
                sol.report.total_s
            );
        }
        Ok(o) => println!(
            "  ccx failed ({}): {}",
            o.status,
            String::from_utf8_lossy(&o.stdout).lines().last().unwrap_or("")
        ),
        Err(e) => println!("  ccx not run: {e}"),
    }
}
