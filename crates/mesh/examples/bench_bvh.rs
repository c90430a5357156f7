//! Build time and closest-point throughput of [`Bvh`] on the phantom mandible and a 40 k crop of it.
//!
//! Make the input once, then run:
//!
//! ```text
//! cargo run --release -p jawcad-cli -- phantom mandible -o /tmp/bvh/mandible.stl
//! cargo run --release -p jawcad-mesh --example bench_bvh -- /tmp/bvh/mandible.stl
//! ```
//!
//! The STL (binary) is read here and its corners welded by exact coordinates. The crop keeps the
//! 40 882 triangles with the smallest centroid x (one ramus and part of the body). Build time is
//! the median of 15 builds, on all threads and on one thread. Closest-point throughput: 100 000
//! uniform surface samples jittered uniformly by up to 1 mm per axis, in random order, through
//! `closest_points`, best and median of 5 runs. A fingerprint of the answers is printed so that
//! runs with different thread counts (`RAYON_NUM_THREADS=1`) can be compared.

use jawcad_core::{Point3, Vector3};
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::TriMesh;
use std::collections::HashMap;
use std::time::Instant;

/// Triangles kept by the crop.
const CROP: usize = 40_882;

fn read_stl(path: &str) -> Result<TriMesh, String> {
    let b = std::fs::read(path).map_err(|e| format!("{path}: {e}"))?;
    if b.len() < 84 {
        return Err(format!("{path}: too short for a binary STL"));
    }
    let n = u32::from_le_bytes([b[80], b[81], b[82], b[83]]) as usize;
    if b.len() < 84 + 50 * n {
        return Err(format!("{path}: not a binary STL of {n} triangles"));
    }
    let f = |o: usize| f32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
    let mut index: HashMap<[u32; 3], u32> = HashMap::new();
    let mut pos = Vec::new();
    let mut tris = Vec::with_capacity(n);
    for t in 0..n {
        let o = 84 + 50 * t + 12;
        let mut tri = [0u32; 3];
        for (k, v) in tri.iter_mut().enumerate() {
            let c = [f(o + 12 * k), f(o + 12 * k + 4), f(o + 12 * k + 8)];
            *v = *index.entry(c.map(f32::to_bits)).or_insert_with(|| {
                pos.push(Point3::new(f64::from(c[0]), f64::from(c[1]), f64::from(c[2])));
                (pos.len() - 1) as u32
            });
        }
        tris.push(tri);
    }
    TriMesh::new(pos, tris).map_err(|e| format!("{path}: {e}"))
}

fn crop(m: &TriMesh, keep: usize) -> TriMesh {
    let mut order: Vec<(f64, usize)> = (0..m.n_triangles())
        .map(|t| {
            let [a, b, c] = m.triangle(t);
            (a.x + b.x + c.x, t)
        })
        .collect();
    order.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    let mut keep_t: Vec<usize> = order.iter().take(keep).map(|x| x.1).collect();
    keep_t.sort_unstable();
    let tris: Vec<[u32; 3]> = keep_t.iter().map(|&t| m.triangles()[t]).collect();
    TriMesh::new(m.positions().to_vec(), tris).expect("indices of a valid mesh")
}

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn samples(m: &TriMesh, n: usize, jitter: f64, seed: u64) -> Vec<Point3> {
    let mut rng = Rng(seed);
    (0..n)
        .map(|_| {
            let t = ((rng.next() * m.n_triangles() as f64) as usize).min(m.n_triangles() - 1);
            let [a, b, c] = m.triangle(t);
            let (mut u, mut v) = (rng.next(), rng.next());
            if u + v > 1.0 {
                u = 1.0 - u;
                v = 1.0 - v;
            }
            let j = Vector3::new(rng.next() * 2.0 - 1.0, rng.next() * 2.0 - 1.0, rng.next() * 2.0 - 1.0);
            a + (b - a) * u + (c - a) * v + j * jitter
        })
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// CPU time of the calling thread (s), from /proc/thread-self/schedstat; 0 where unavailable.
fn thread_cpu_seconds() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(0.0, |ns| ns * 1e-9)
}

/// Median and minimum wall-clock build time (ms), median CPU time of the calling thread (ms; the
/// build's CPU time when it runs on one thread) and the node count.
fn build_ms(m: &TriMesh, reps: usize) -> (f64, f64, f64, usize) {
    let mut ts = Vec::with_capacity(reps);
    let mut cs = Vec::with_capacity(reps);
    let mut nodes = 0;
    for _ in 0..reps {
        let (t0, c0) = (Instant::now(), thread_cpu_seconds());
        let b = Bvh::build(m);
        ts.push(t0.elapsed().as_secs_f64() * 1e3);
        cs.push((thread_cpu_seconds() - c0) * 1e3);
        nodes = b.n_nodes();
    }
    let min = ts.iter().copied().fold(f64::INFINITY, f64::min);
    (median(ts), min, median(cs), nodes)
}

fn bench(name: &str, m: &TriMesh) {
    let n = m.n_triangles();
    println!("== {name}: {n} triangles");
    let (med, min, _, nodes) = build_ms(m, 15);
    println!(
        "build, {} threads: median {med:.2} ms (min {min:.2}) = {:.3} us/triangle; {nodes} nodes",
        rayon::current_num_threads(),
        med * 1e3 / n as f64
    );
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a thread pool");
    let (med1, min1, cpu1, _) = one.install(|| build_ms(m, 15));
    println!(
        "build, 1 thread: median {med1:.2} ms (min {min1:.2}) = {:.3} us/triangle; median CPU {cpu1:.2} ms",
        med1 * 1e3 / n as f64
    );

    let bvh = Bvh::build(m);
    // Leaf order of the tree: the traversal order of a box holding everything.
    let mut order = 0xcbf2_9ce4_8422_2325u64;
    if let Some(b) = bvh.bounds() {
        bvh.for_each_overlapping(&b, |t| order = (order ^ u64::from(t)).wrapping_mul(0x100_0000_01b3));
    }
    println!("tree: leaf-order fingerprint {order:016x}");
    let nq = 100_000;
    let qs = samples(m, nq, 1.0, 7);
    let mut rates = Vec::new();
    let mut fp = 0u64;
    for _ in 0..5 {
        let t0 = Instant::now();
        let hits = bvh.closest_points(&qs);
        rates.push(nq as f64 / t0.elapsed().as_secs_f64() / 1e6);
        fp = hits.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, x| {
            let x = x.expect("non-empty mesh");
            let h = (h ^ u64::from(x.triangle)).wrapping_mul(0x100_0000_01b3);
            (h ^ x.distance_squared.to_bits()).wrapping_mul(0x100_0000_01b3)
        });
    }
    let best = rates.iter().copied().fold(0.0, f64::max);
    println!(
        "closest_points, {nq} queries (jitter 1 mm): median {:.2} M/s, best {best:.2} M/s; fingerprint {fp:016x}",
        median(rates)
    );
}

fn main() {
    let path = std::env::args().nth(1).unwrap_or_else(|| "/tmp/bvh/mandible.stl".to_string());
    let m = match read_stl(&path) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("{e}\nmake it with: cargo run --release -p jawcad-cli -- phantom mandible -o {path}");
            std::process::exit(1);
        }
    };
    println!("threads: {}", rayon::current_num_threads());
    bench("mandible crop", &crop(&m, CROP.min(m.n_triangles())));
    bench("phantom mandible", &m);
}
