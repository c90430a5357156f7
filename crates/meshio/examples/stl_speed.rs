//! Times reading + welding a 2.6 M-triangle binary STL (a 1140 x 1140 torus grid, 1 299 600 vertices).
//!
//! `cargo run --release -p jawcad-meshio --example stl_speed [-- /path/to/file.stl]`
//! Writes the file (default `/tmp/jawcad_stl_speed.stl`) unless it exists, then reads it 5 times
//! with `read_mesh` (file read + parse + weld) and prints each time in seconds, then the minimum.
//! The same file is timed with trimesh and numpy-stl by `tools/reference/meshio_peer_stl.py`.

use jawcad_core::Point3;
use jawcad_mesh::TriMesh;
use jawcad_meshio::{read_mesh, write_mesh, MeshFormat, WriteOptions};
use std::path::PathBuf;
use std::time::Instant;

fn torus(n: usize, r_major: f64, r_minor: f64) -> TriMesh {
    let mut p = Vec::with_capacity(n * n);
    for i in 0..n {
        let u = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
        for j in 0..n {
            let v = 2.0 * std::f64::consts::PI * j as f64 / n as f64;
            let r = r_major + r_minor * v.cos();
            p.push(Point3::new(r * u.cos(), r * u.sin(), r_minor * v.sin()));
        }
    }
    let id = |i: usize, j: usize| ((i % n) * n + j % n) as u32;
    let mut t = Vec::with_capacity(2 * n * n);
    for i in 0..n {
        for j in 0..n {
            t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    TriMesh::new(p, t).expect("valid torus")
}

fn main() {
    let path =
        std::env::args().nth(1).map(PathBuf::from).unwrap_or_else(|| "/tmp/jawcad_stl_speed.stl".into());
    if !path.exists() {
        let m = torus(1140, 40.0, 15.0);
        let t0 = Instant::now();
        write_mesh(&path, &m, &WriteOptions { format: Some(MeshFormat::StlBinary), header: None })
            .expect("write");
        println!(
            "wrote {} ({} triangles) in {:.3} s",
            path.display(),
            m.n_triangles(),
            t0.elapsed().as_secs_f64()
        );
    }
    let mut best = f64::INFINITY;
    for run in 0..5 {
        let c0 = cpu_seconds();
        let t0 = Instant::now();
        let m = read_mesh(&path).expect("read");
        let s = t0.elapsed().as_secs_f64();
        let cpu = cpu_seconds() - c0;
        best = best.min(s);
        println!(
            "run {run}: read + weld {:.3} s wall, {:.2} s CPU ({} vertices, {} triangles, threads {})",
            s,
            cpu,
            m.n_vertices(),
            m.n_triangles(),
            rayon::current_num_threads()
        );
    }
    println!("best {best:.3} s");
}

/// User + system CPU seconds of this process (Linux `/proc/self/stat`, 100 ticks/s); 0 elsewhere.
/// On a loaded machine wall time overstates the cost; CPU time / threads is the unloaded estimate.
fn cpu_seconds() -> f64 {
    let Ok(s) = std::fs::read_to_string("/proc/self/stat") else { return 0.0 };
    let Some(rest) = s.rsplit(')').next() else { return 0.0 };
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}
