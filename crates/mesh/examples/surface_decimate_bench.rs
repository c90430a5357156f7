//! Decimation benchmark: a ~2.6 M-triangle polygonised implicit surface (a bumpy sphere, 40 mm
//! radius with ±3 mm bumps, sampled on a regular grid and polygonised by marching tetrahedra)
//! decimated to 113 000 triangles; prints the time and the symmetric Hausdorff distance to the
//! input (vertices and face samples of each mesh against the other surface).
//!
//! ```text
//! cargo run --release -p jawcad-mesh --example surface_decimate_bench -- [--cells N] [--export DIR]
//! ```
//! With `--export DIR` the input is written as raw little-endian arrays `DIR/input.pos` (f64 xyz)
//! and `DIR/input.tri` (u32 triples); `tools/reference/surface_meshopt_peer.py DIR` then runs
//! meshoptimizer's `simplify` on it and writes `DIR/meshopt.pos`/`.tri`; a second run of this example
//! with `--export DIR` measures that output with the same distance measure and prints both.

use jawcad_core::Point3;
use jawcad_mesh::decimate::{decimate, DecimateOptions};
use jawcad_mesh::distance::{mesh_distance, Directions, DistanceOptions, Sampling, SignMode};
use jawcad_mesh::TriMesh;
use std::collections::HashMap;
use std::time::Instant;

/// Signed distance-like field (mm): negative inside.
fn field(p: [f64; 3]) -> f64 {
    let k = std::f64::consts::TAU / 25.0;
    let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    r - 40.0 - 3.0 * (k * p[0]).sin() * (k * p[1]).sin() * (k * p[2]).sin()
}

/// Marching tetrahedra (Freudenthal split of each cube into 6 tetrahedra sharing the main
/// diagonal) over `cells³` cubes spanning [-50, 50]³ mm. Closed and manifold for a surface that
/// stays inside the box.
fn polygonise(cells: usize) -> TriMesh {
    let n = cells + 1;
    let h = 100.0 / cells as f64;
    let at = |i: usize| -50.0 + i as f64 * h;
    let mut val = vec![0f64; n * n * n];
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                val[i + n * (j + n * k)] = field([at(i), at(j), at(k)]);
            }
        }
    }
    let gid = |i: usize, j: usize, k: usize| i + n * (j + n * k);
    let mut pos: Vec<Point3> = Vec::new();
    let mut tris: Vec<[u32; 3]> = Vec::new();
    let mut emap: HashMap<u64, u32> = HashMap::new();
    const PERMS: [[usize; 3]; 6] = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
    for k in 0..cells {
        for j in 0..cells {
            for i in 0..cells {
                let corner = |c: usize| (i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
                let cv = |c: usize| {
                    let (x, y, z) = corner(c);
                    val[gid(x, y, z)]
                };
                let (mut any_in, mut any_out) = (false, false);
                for c in 0..8 {
                    if cv(c) < 0.0 {
                        any_in = true;
                    } else {
                        any_out = true;
                    }
                }
                if !(any_in && any_out) {
                    continue;
                }
                for p in PERMS {
                    let c1 = 1 << p[0];
                    let c2 = c1 | (1 << p[1]);
                    let tet = [0usize, c1, c2, 7];
                    let inside: Vec<usize> = tet.iter().copied().filter(|&c| cv(c) < 0.0).collect();
                    let outside: Vec<usize> = tet.iter().copied().filter(|&c| cv(c) >= 0.0).collect();
                    if inside.is_empty() || outside.is_empty() {
                        continue;
                    }
                    let mut vid = |a: usize, b: usize, pos: &mut Vec<Point3>| -> u32 {
                        let (lo, hi) = if a & b == a { (a, b) } else { (b, a) };
                        let (x, y, z) = corner(lo);
                        let key = (gid(x, y, z) as u64) * 8 + (hi ^ lo) as u64;
                        *emap.entry(key).or_insert_with(|| {
                            let (va, vb) = (cv(lo), cv(hi));
                            let t = va / (va - vb);
                            let (xh, yh, zh) = corner(hi);
                            let pa = [at(x), at(y), at(z)];
                            let pb = [at(xh), at(yh), at(zh)];
                            pos.push(Point3::new(
                                pa[0] + t * (pb[0] - pa[0]),
                                pa[1] + t * (pb[1] - pa[1]),
                                pa[2] + t * (pb[2] - pa[2]),
                            ));
                            (pos.len() - 1) as u32
                        })
                    };
                    let cpos = |c: usize| {
                        let (x, y, z) = corner(c);
                        nalgebra::Vector3::new(at(x), at(y), at(z))
                    };
                    let mean = |cs: &[usize]| {
                        cs.iter().map(|&c| cpos(c)).sum::<nalgebra::Vector3<f64>>() / cs.len() as f64
                    };
                    let out_dir = mean(&outside) - mean(&inside);
                    let emit = |t: [u32; 3], pos: &Vec<Point3>, tris: &mut Vec<[u32; 3]>| {
                        let [a, b, c] = t;
                        let nrm =
                            (pos[b as usize] - pos[a as usize]).cross(&(pos[c as usize] - pos[a as usize]));
                        if nrm.dot(&out_dir) >= 0.0 {
                            tris.push([a, b, c]);
                        } else {
                            tris.push([a, c, b]);
                        }
                    };
                    match (inside.len(), outside.len()) {
                        (1, 3) | (3, 1) => {
                            let (s, o) =
                                if inside.len() == 1 { (inside[0], &outside) } else { (outside[0], &inside) };
                            let t = [vid(s, o[0], &mut pos), vid(s, o[1], &mut pos), vid(s, o[2], &mut pos)];
                            emit(t, &pos, &mut tris);
                        }
                        _ => {
                            let (a, b) = (inside[0], inside[1]);
                            let (c, d) = (outside[0], outside[1]);
                            let q = [
                                vid(a, c, &mut pos),
                                vid(a, d, &mut pos),
                                vid(b, d, &mut pos),
                                vid(b, c, &mut pos),
                            ];
                            emit([q[0], q[1], q[2]], &pos, &mut tris);
                            emit([q[0], q[2], q[3]], &pos, &mut tris);
                        }
                    }
                }
            }
        }
    }
    TriMesh::new(pos, tris).expect("generated mesh is valid")
}

fn write_raw(dir: &std::path::Path, name: &str, m: &TriMesh) -> std::io::Result<()> {
    let mut p = Vec::with_capacity(m.n_vertices() * 24);
    for v in m.positions() {
        for c in [v.x, v.y, v.z] {
            p.extend_from_slice(&c.to_le_bytes());
        }
    }
    std::fs::write(dir.join(format!("{name}.pos")), p)?;
    let mut t = Vec::with_capacity(m.n_triangles() * 12);
    for tri in m.triangles() {
        for i in tri {
            t.extend_from_slice(&i.to_le_bytes());
        }
    }
    std::fs::write(dir.join(format!("{name}.tri")), t)
}

fn read_raw(dir: &std::path::Path, name: &str) -> Option<TriMesh> {
    let p = std::fs::read(dir.join(format!("{name}.pos"))).ok()?;
    let t = std::fs::read(dir.join(format!("{name}.tri"))).ok()?;
    let f = |b: &[u8]| f64::from_le_bytes(b.try_into().unwrap_or([0; 8]));
    let pos = p.chunks_exact(24).map(|c| Point3::new(f(&c[0..8]), f(&c[8..16]), f(&c[16..24]))).collect();
    let u = |b: &[u8]| u32::from_le_bytes(b.try_into().unwrap_or([0; 4]));
    let tris = t.chunks_exact(12).map(|c| [u(&c[0..4]), u(&c[4..8]), u(&c[8..12])]).collect();
    TriMesh::new(pos, tris).ok()
}

fn hausdorff(a: &TriMesh, b: &TriMesh) -> (f64, f64, f64) {
    let opts = DistanceOptions {
        sampling: Sampling::VerticesAndFaces { spacing_mm: 0.5 },
        sign: SignMode::Unsigned,
        directions: Directions::Both,
    };
    let r = mesh_distance(a, b, &opts).expect("distance").report;
    (r.hausdorff, r.a_to_b.max, r.b_to_a.map(|s| s.max).unwrap_or(f64::NAN))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut cells = 330usize;
    let mut export: Option<std::path::PathBuf> = None;
    let mut runs = 3usize;
    let mut measure = true;
    let mut i = 1;
    while i < args.len() {
        match args[i].as_str() {
            "--cells" => {
                cells = args.get(i + 1).and_then(|s| s.parse().ok()).unwrap_or(cells);
                i += 1;
            }
            "--runs" => {
                runs = args.get(i + 1).and_then(|s| s.parse().ok()).unwrap_or(runs);
                i += 1;
            }
            "--no-distance" => measure = false,
            "--export" => {
                export = args.get(i + 1).map(Into::into);
                i += 1;
            }
            _ => {}
        }
        i += 1;
    }
    let t0 = Instant::now();
    let input = polygonise(cells);
    println!(
        "input: bumpy sphere, marching tetrahedra on {cells}³ cells: {} triangles, {} vertices ({:.2} s)",
        input.n_triangles(),
        input.n_vertices(),
        t0.elapsed().as_secs_f64()
    );
    if let Some(d) = &export {
        std::fs::create_dir_all(d).expect("create export dir");
        write_raw(d, "input", &input).expect("write input");
    }
    let target = 113_000;
    let opts = DecimateOptions::to_triangles(target);
    let mut best = f64::INFINITY;
    let mut best_cpu = f64::INFINITY;
    let mut result = None;
    for _ in 0..runs {
        let c = cpu_seconds();
        let t = Instant::now();
        let r = decimate(&input, &opts).expect("decimate");
        best = best.min(t.elapsed().as_secs_f64());
        best_cpu = best_cpu.min(cpu_seconds() - c);
        result = Some(r);
    }
    let Some((out, rep)) = result else { return };
    println!(
        "jawcad decimate: {} -> {} triangles in {:.3} s wall, {:.3} s CPU (best of {}, {} threads); {}",
        input.n_triangles(),
        out.n_triangles(),
        best,
        best_cpu,
        runs,
        rayon::current_num_threads(),
        serde_json_like(&rep)
    );
    if !measure {
        return;
    }
    let (h, ab, ba) = hausdorff(&out, &input);
    println!("jawcad   Hausdorff {h:.4} mm (output->input {ab:.4}, input->output {ba:.4})");
    if let Some(d) = &export {
        write_raw(d, "jawcad", &out).expect("write output");
        if let Some(mo) = read_raw(d, "meshopt") {
            let (h, ab, ba) = hausdorff(&mo, &input);
            println!(
                "meshopt  Hausdorff {h:.4} mm (output->input {ab:.4}, input->output {ba:.4}), {} triangles",
                mo.n_triangles()
            );
        } else {
            println!("(no {}/meshopt.pos yet: run tools/reference/surface_meshopt_peer.py)", d.display());
        }
    }
}

/// User + system CPU time of this process (all threads), from /proc/self/stat (Linux; 0 elsewhere).
fn cpu_seconds() -> f64 {
    let Ok(s) = std::fs::read_to_string("/proc/self/stat") else { return 0.0 };
    let Some(rest) = s.rsplit(')').next() else { return 0.0 };
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    // Fields 14 and 15 of stat (utime, stime) are at 11 and 12 after the command name; 100 Hz.
    (tick(11) + tick(12)) / 100.0
}

fn serde_json_like(r: &jawcad_mesh::decimate::DecimateReport) -> String {
    format!(
        "collapses {} rejected_flip {} rejected_topology {} passes {} max_collapse_error {:.4} mm",
        r.collapses, r.rejected_flip, r.rejected_topology, r.passes, r.max_collapse_error_mm
    )
}
