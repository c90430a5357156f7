//! Timing figures for the BVH queries, winding numbers, mesh distance and the self-intersection check.
//!
//! Run: `cargo run --release -p jawcad-mesh --example query_bench` (add `-- <file.obj>` to also time a
//! real mesh, e.g. `../shared/data/mandible/artisynth_dynjaw/jaw_smooth.obj`; `-- closest` or
//! `-- selfint` time only the closest-point or only the 1 M self-intersection figures).
//!
//! Inputs are procedural: a bumpy torus (major radius 40 mm, minor 12 mm, 1 mm bumps) at about 100 k
//! triangles (0.19 mm² per triangle: the density of a 100 k-triangle mandible; `jaw_smooth.obj` has
//! 0.44 mm² at 41.8 k) and at 1 M triangles. Query points are uniform surface samples jittered
//! uniformly by up to 1 mm on each axis, in random order (like snapping picked points). Wall-clock
//! and CPU time are both printed because the machine may be shared.

use jawcad_core::{Point3, Vector3};
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::distance::{mesh_distance, DistanceOptions};
use jawcad_mesh::selfintersect::{self_intersections, SelfIntersectOptions};
use jawcad_mesh::winding::{signed_distance, WindingNumber};
use jawcad_mesh::TriMesh;
use std::time::Instant;

fn torus(nu: u32, nv: u32, phase: f64) -> TriMesh {
    let (big_r, r) = (40.0, 12.0);
    let mut p = Vec::with_capacity((nu * nv) as usize);
    for j in 0..nv {
        for i in 0..nu {
            let u = i as f64 / nu as f64 * std::f64::consts::TAU;
            let v = j as f64 / nv as f64 * std::f64::consts::TAU;
            let rr = r + 1.0 * (7.0 * u + phase).sin() * (5.0 * v).cos();
            p.push(Point3::new(
                (big_r + rr * v.cos()) * u.cos(),
                (big_r + rr * v.cos()) * u.sin(),
                rr * v.sin(),
            ));
        }
    }
    let mut t = Vec::with_capacity((2 * nu * nv) as usize);
    for j in 0..nv {
        for i in 0..nu {
            let a = j * nu + i;
            let b = j * nu + (i + 1) % nu;
            let c = ((j + 1) % nv) * nu + (i + 1) % nu;
            let d = ((j + 1) % nv) * nu + i;
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
    }
    TriMesh::new(p, t).expect("valid torus")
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

fn load_obj(path: &str) -> Option<TriMesh> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut p = Vec::new();
    let mut t = Vec::new();
    for line in text.lines() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let c: Vec<f64> = it.take(3).filter_map(|s| s.parse().ok()).collect();
                if c.len() == 3 {
                    p.push(Point3::new(c[0], c[1], c[2]));
                }
            }
            Some("f") => {
                let idx: Vec<u32> = it
                    .filter_map(|s| s.split('/').next()?.parse::<i64>().ok())
                    .map(|i| if i < 0 { (p.len() as i64 + i) as u32 } else { (i - 1) as u32 })
                    .collect();
                for k in 1..idx.len().saturating_sub(1) {
                    t.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            _ => {}
        }
    }
    TriMesh::new(p, t).ok()
}

/// CPU time of this process (user + system, s), from /proc/self/stat; 0 where unavailable. The
/// machine is shared, so throughput per CPU-second is printed beside wall-clock throughput.
fn cpu_seconds() -> f64 {
    let Ok(s) = std::fs::read_to_string("/proc/self/stat") else { return 0.0 };
    let Some(rest) = s.rsplit(')').next() else { return 0.0 };
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(11) + ticks(12)) / 100.0
}

/// CPU time of the calling thread (s), from /proc/thread-self/schedstat (ns resolution).
fn thread_cpu_seconds() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(0.0, |ns| ns * 1e-9)
}

/// Runs `f`, prints its wall-clock and CPU time, returns its value.
fn timed<T>(label: &str, f: impl FnOnce() -> T) -> T {
    let (t0, c0) = (Instant::now(), cpu_seconds());
    let v = f();
    println!("{label}: {:.1} ms wall, {:.2} CPU-s", t0.elapsed().as_secs_f64() * 1e3, cpu_seconds() - c0);
    v
}

fn bench_closest(m: &TriMesh, bvh: &Bvh) {
    let nq = 2_000_000;
    let qs = samples(m, nq, 1.0, 7);
    let (t0, c0) = (Instant::now(), cpu_seconds());
    let hits = bvh.closest_points(&qs);
    let (tq, cq) = (t0.elapsed().as_secs_f64(), cpu_seconds() - c0);
    let mean: f64 = hits.iter().map(|h| h.map_or(0.0, |h| h.distance())).sum::<f64>() / nq as f64;
    println!(
        "closest_points: {nq} queries (jitter 1 mm, random order): {:.1} ms wall = {:.2} M/s; {:.2} CPU-s = {:.2} M per CPU-s (mean distance {:.3} mm)",
        tq * 1e3,
        nq as f64 / tq / 1e6,
        cq,
        nq as f64 / cq.max(1e-9) / 1e6,
        mean
    );
    let n1 = 200_000;
    let (t0, c0) = (Instant::now(), thread_cpu_seconds());
    let s: f64 = qs[..n1].iter().map(|p| bvh.closest_point(p).map_or(0.0, |h| h.distance_squared)).sum();
    let (t1, c1) = (t0.elapsed().as_secs_f64(), thread_cpu_seconds() - c0);
    println!(
        "closest_point (single calls, one thread, random order): {:.2} M/s wall, {:.2} M per CPU-s ({s:.1})",
        n1 as f64 / t1 / 1e6,
        n1 as f64 / c1.max(1e-9) / 1e6
    );
}

fn bench_mesh(name: &str, m: &TriMesh) {
    println!("== {name}: {} triangles, {} vertices", m.n_triangles(), m.n_vertices());
    let bvh = timed("BVH build", || Bvh::build(m));
    bench_closest(m, &bvh);

    let nr = 200_000;
    let mut rng = Rng(3);
    let c = m.bounding_box().expect("non-empty").center();
    let nhit = timed(&format!("ray_cast: {nr} rays from 1 m away through the middle, one thread"), || {
        (0..nr)
            .filter(|_| {
                let d = Vector3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5);
                let o = c + Vector3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5) * 10.0
                    - d * 1000.0;
                bvh.ray_cast(&o, &d, f64::INFINITY).is_some()
            })
            .count()
    });
    println!("  ({nhit} hits)");

    let wn = timed("WindingNumber::new", || WindingNumber::new(m));
    let nw = 20_000;
    let ws = samples(m, nw, 1.0, 11);
    let sd: Vec<f64> = timed(&format!("signed_distance: {nw} queries (jitter 1 mm), rayon"), || {
        use rayon::prelude::*;
        ws.par_iter().map(|p| signed_distance(&bvh, &wn, p)).collect()
    });
    println!("  ({} inside)", sd.iter().filter(|&&d| d < 0.0).count());

    let si = timed("self_intersections (BVH build included)", || {
        self_intersections(m, &SelfIntersectOptions { max_pairs: 10 })
    });
    println!("  ({} pairs)", si.count);

    let mut shifted = m.clone();
    for p in shifted.positions_mut() {
        p.x += 0.1;
    }
    let dr = timed("mesh_distance (A vs A shifted 0.1 mm in x, signed, both directions)", || {
        mesh_distance(m, &shifted, &DistanceOptions::default()).expect("non-empty meshes")
    });
    println!("  hausdorff {:.4} mm, mean A->B {:.4} mm", dr.report.hausdorff, dr.report.a_to_b.mean);
}

fn main() {
    println!("threads: {}", rayon::current_num_threads());
    let arg = std::env::args().nth(1);
    if arg.as_deref() == Some("closest") {
        let m = torus(224, 224, 0.0);
        let bvh = timed("100k torus BVH build", || Bvh::build(&m));
        bench_closest(&m, &bvh);
        return;
    }
    let big = torus(708, 708, 0.0);
    println!("== bumpy torus ~1M: {} triangles", big.n_triangles());
    drop(timed("BVH build", || Bvh::build(&big)));
    let si = timed("self_intersections (BVH build included)", || {
        self_intersections(&big, &SelfIntersectOptions { max_pairs: 10 })
    });
    println!("  ({} pairs)", si.count);
    if arg.as_deref() == Some("selfint") {
        return;
    }
    drop(big);
    bench_mesh("bumpy torus ~100k", &torus(224, 224, 0.0));
    if let Some(path) = arg {
        match load_obj(&path) {
            Some(m) => bench_mesh(&path, &m),
            None => println!("could not read {path}"),
        }
    }
}
