//! Timing figures for the exact self-intersection check on a real mesh.
//!
//! Run: `cargo run --release -p jawcad-mesh --example bench_selfintersect -- <file.stl> [runs]`
//! (binary STL; corners with bit-identical coordinates are welded, as the STL reader does). Prints
//! the median and minimum wall-clock time over `runs` runs (default 15) of: the BVH build, the
//! self-intersection search on a built BVH, the whole `self_intersections`, and `check` with and
//! without the self-intersection search, on all threads and on one thread; then the answer.
//! `-- <file.stl> <runs> si` times only `self_intersections` (for `perf stat` / `perf record`).

use jawcad_core::Point3;
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::check::{check, CheckOptions, SelfIntersectionMode};
use jawcad_mesh::selfintersect::{self_intersections, self_intersections_with_bvh, SelfIntersectOptions};
use jawcad_mesh::TriMesh;
use std::collections::HashMap;
use std::time::Instant;

fn read_stl(path: &str) -> TriMesh {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    assert!(b.len() >= 84, "{path}: too short for a binary STL");
    let n = u32::from_le_bytes([b[80], b[81], b[82], b[83]]) as usize;
    assert_eq!(b.len(), 84 + 50 * n, "{path}: not a binary STL of {n} triangles");
    let mut map: HashMap<[u32; 3], u32> = HashMap::new();
    let mut pos = Vec::new();
    let mut tris = Vec::with_capacity(n);
    for t in 0..n {
        let r = &b[84 + 50 * t..84 + 50 * t + 50];
        let mut tri = [0u32; 3];
        for (c, slot) in tri.iter_mut().enumerate() {
            let f = |k: usize| {
                let o = 12 + 12 * c + 4 * k;
                u32::from_le_bytes([r[o], r[o + 1], r[o + 2], r[o + 3]])
            };
            let key = [f(0), f(1), f(2)];
            *slot = *map.entry(key).or_insert_with(|| {
                pos.push(Point3::new(
                    f64::from(f32::from_bits(key[0])),
                    f64::from(f32::from_bits(key[1])),
                    f64::from(f32::from_bits(key[2])),
                ));
                (pos.len() - 1) as u32
            });
        }
        tris.push(tri);
    }
    TriMesh::new(pos, tris).expect("valid mesh")
}

fn stats<T>(runs: usize, mut f: impl FnMut() -> T) -> (f64, f64, T) {
    let mut ts = Vec::with_capacity(runs);
    let mut last = None;
    for _ in 0..runs {
        let t0 = Instant::now();
        let r = f();
        ts.push(t0.elapsed().as_secs_f64() * 1e3);
        last = Some(r);
    }
    ts.sort_by(f64::total_cmp);
    (ts[ts.len() / 2], ts[0], last.expect("at least one run"))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).expect("usage: bench_selfintersect <file.stl> [runs]");
    let runs: usize = args.get(2).map_or(15, |s| s.parse().expect("runs"));
    let m = read_stl(path);
    println!("{path}: {} triangles, {} vertices, {runs} runs", m.n_triangles(), m.n_vertices());
    let opts = SelfIntersectOptions { max_pairs: 10 };
    if args.get(3).is_some_and(|a| a == "si") {
        // Only the search (for `perf stat`: instruction and cycle counts do not depend on the load).
        let t0 = Instant::now();
        let mut c = 0;
        for _ in 0..runs {
            c += self_intersections(&m, &opts).count;
        }
        println!(
            "{runs} runs of self_intersections: {:.2} ms each (count {c})",
            t0.elapsed().as_secs_f64() * 1e3 / runs as f64
        );
        return;
    }
    let co_si = CheckOptions::default();
    let co_skip = CheckOptions { self_intersections: SelfIntersectionMode::Skip, ..CheckOptions::default() };
    for threads in [0usize, 1] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
        pool.install(|| {
            let label = if threads == 0 { "all threads".to_string() } else { format!("{threads} thread") };
            println!("-- {label} ({})", rayon::current_num_threads());
            let (med, min, bvh) = stats(runs, || Bvh::build(&m));
            println!("  Bvh::build                   median {med:8.2} ms  min {min:8.2} ms");
            let (med, min, _) = stats(runs, || self_intersections_with_bvh(&m, &bvh, &opts));
            println!("  self_intersections_with_bvh  median {med:8.2} ms  min {min:8.2} ms");
            let (med, min, si) = stats(runs, || self_intersections(&m, &opts));
            println!("  self_intersections           median {med:8.2} ms  min {min:8.2} ms");
            let (med, min, _) = stats(runs, || check(&m, &co_si));
            println!("  check (default)              median {med:8.2} ms  min {min:8.2} ms");
            let (med, min, _) = stats(runs, || check(&m, &co_skip));
            println!("  check (Skip)                 median {med:8.2} ms  min {min:8.2} ms");
            println!(
                "  answer: count {} degenerate_skipped {} first_pairs {:?}",
                si.count, si.degenerate_skipped, si.first_pairs
            );
        });
    }
}
