//! Benchmark of issue 7's ICP target: two ~40 k-vertex scans of one arch with different samplings
//! (the phantom lower arch seen by `jawcad_phantom::arch_scan` at two grid pitches), the source
//! moved by 4° about a random axis through its centroid and t = (1.0, −0.8, 0.6) mm, plus Gaussian
//! noise of σ = 0.05 mm per coordinate; point-to-plane ICP over all points, 30 iterations, maximum
//! correspondence distance 2 mm. Prints the median of N runs (ms total, ms per iteration), the
//! target build time and the pose error.
//!
//! ```text
//! cargo run --release -p jawcad-dental --example bench_icp [-- [--runs N] [SOURCE TARGET]]
//! ```
//! With `SOURCE TARGET` mesh files, the source's vertices are moved and registered onto the target
//! (they should be two scans of one object in one frame). With `--truth FILE.json` as well, the
//! source is registered as it is and the answer compared with the file's `T_true` (row-major 4 × 4,
//! source → target): the inputs of `../shared/peers/bench_icp.py`, written by
//! `tools/reference/peer_dental_inputs.py`, so jawcad and the peers time the same meshes. Diagnostics: `BENCH_NN=1` also times the
//! nearest-neighbour queries alone (cold, and warm-started from the exact answer, in four query
//! orders); `BENCH_ITERS=1` times runs of 0, 1, 2, … 30 iterations (where the time goes).

use jawcad_core::{Isometry3, Point3, UnitQuaternion, Vector3};
use jawcad_dental::icp::{icp, IcpOptions, IcpStarts, IcpStop, IcpTarget};
use jawcad_mesh::TriMesh;
use jawcad_phantom::arch_scan::{scan_surface, ScanOptions};
use jawcad_phantom::arches::{arches, ArchOptions, Jaw};
use std::time::Instant;

fn splitmix(s: &mut u64) -> f64 {
    *s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *s;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

fn gauss(s: &mut u64) -> f64 {
    let u1 = splitmix(s).max(1e-300);
    let u2 = splitmix(s);
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Time this thread has run on a CPU (ns), from Linux's schedstat; 0 elsewhere.
fn thread_cpu_ns() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse().ok()))
        .unwrap_or(0.0)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut runs = 15usize;
    let mut truth: Option<Isometry3> = None;
    if let Some(k) = args.iter().position(|a| a == "--truth") {
        let path = args.get(k + 1).ok_or("--truth needs a file")?.clone();
        let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path)?)?;
        let m = |r: usize, c: usize| doc["T_true"][r][c].as_f64().unwrap_or(f64::NAN);
        let rot = jawcad_core::Matrix3::new(
            m(0, 0),
            m(0, 1),
            m(0, 2),
            m(1, 0),
            m(1, 1),
            m(1, 2),
            m(2, 0),
            m(2, 1),
            m(2, 2),
        );
        truth = Some(Isometry3::from_parts(
            Vector3::new(m(0, 3), m(1, 3), m(2, 3)).into(),
            UnitQuaternion::from_matrix(&rot),
        ));
        args.drain(k..k + 2);
    }
    if let Some(k) = args.iter().position(|a| a == "--runs") {
        runs = args.get(k + 1).ok_or("--runs needs a number")?.parse()?;
        args.drain(k..k + 2);
    }
    let (source, target): (TriMesh, TriMesh) = if args.len() == 2 {
        (jawcad_meshio::read_mesh(args[0].as_ref())?, jawcad_meshio::read_mesh(args[1].as_ref())?)
    } else {
        let pair = arches(&ArchOptions::default())?;
        let t = scan_surface(&pair.lower, Jaw::Lower, &ScanOptions { pitch_mm: 0.183 })?;
        let s = scan_surface(&pair.lower, Jaw::Lower, &ScanOptions { pitch_mm: 0.18 })?;
        (s, t)
    };
    println!(
        "source {} vertices, target {} vertices, {} rayon threads",
        source.n_vertices(),
        target.n_vertices(),
        rayon::current_num_threads()
    );

    // The known motion: 4° about a random axis through the source centroid, then t.
    let mut seed = 2026u64;
    let axis = Vector3::new(gauss(&mut seed), gauss(&mut seed), gauss(&mut seed)).normalize();
    let n = source.n_vertices() as f64;
    let c = Point3::from(source.positions().iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n);
    let rot = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), 4f64.to_radians());
    let about_c = Isometry3::from_parts((c.coords - rot * c.coords).into(), rot);
    let (motion, moved): (Isometry3, Vec<Point3>) = match truth {
        // The source is already displaced; the answer is T_true, so "motion" is its inverse.
        Some(t) => (t.inverse(), source.positions().to_vec()),
        None => {
            let motion = Isometry3::translation(1.0, -0.8, 0.6) * about_c;
            let moved = source
                .positions()
                .iter()
                .map(|p| {
                    let q = motion * p;
                    q + 0.05 * Vector3::new(gauss(&mut seed), gauss(&mut seed), gauss(&mut seed))
                })
                .collect();
            (motion, moved)
        }
    };

    if std::env::var_os("BENCH_NN").is_some() {
        // Nearest-neighbour timings alone: cold (bound 2 mm), and warm-started from the exact answer.
        let mut tree = jawcad_dental::nn::PointTree::new(target.positions());
        tree.build_warm_lists(2.5 * tree.typical_spacing());
        let mut qs: Vec<Point3> = source.positions().to_vec();
        for pass in 0..4 {
            if pass == 2 {
                // Shuffle the query order (incoherent queries).
                let mut sd = 5u64;
                for i in (1..qs.len()).rev() {
                    let j = (splitmix(&mut sd) * (i + 1) as f64) as usize;
                    qs.swap(i, j);
                }
            }
            if pass == 3 {
                qs.sort_by(|a, b| a.x.total_cmp(&b.x));
            }
            let t0 = Instant::now();
            let c0 = thread_cpu_ns();
            let ans: Vec<_> = qs.iter().map(|q| tree.nearest_within(q, 4.0)).collect();
            let cold = t0.elapsed().as_secs_f64() * 1e9 / qs.len() as f64;
            let cold_cpu = (thread_cpu_ns() - c0) / qs.len() as f64;
            if pass == 0 {
                // Cold queries split by outcome: with a match within 2 mm, and without.
                for want in [true, false] {
                    let sub: Vec<Point3> =
                        qs.iter().zip(&ans).filter(|(_, a)| a.is_some() == want).map(|(q, _)| *q).collect();
                    let t0 = Instant::now();
                    let k = sub.iter().filter(|q| tree.nearest_within(q, 4.0).is_some()).count();
                    let ns = t0.elapsed().as_secs_f64() * 1e9 / sub.len().max(1) as f64;
                    println!("  cold, matched {want}: {} queries, {ns:.0} ns/query ({k})", sub.len());
                }
            }
            let hints: Vec<u32> = ans.iter().map(|a| a.map_or(u32::MAX, |x| x.0)).collect();
            let t0 = Instant::now();
            let c0 = thread_cpu_ns();
            let mut s = 0.0;
            for (q, &h) in qs.iter().zip(&hints) {
                s += tree.nearest_hinted(q, 4.0, h).map_or(0.0, |x| x.1);
            }
            let warm = t0.elapsed().as_secs_f64() * 1e9 / qs.len() as f64;
            let warm_cpu = (thread_cpu_ns() - c0) / qs.len() as f64;
            println!(
                "nn pass {pass}: cold {cold:.0} ns/query ({cold_cpu:.0} on CPU), warm {warm:.0} ns/query ({warm_cpu:.0} on CPU) ({s:.3})"
            );
        }
    }
    let mut build_ms = Vec::new();
    for _ in 0..5 {
        let t0 = Instant::now();
        let t = IcpTarget::new(&target)?;
        build_ms.push(t0.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(t);
    }
    let tgt = IcpTarget::new(&target)?;
    let opts = IcpOptions {
        max_distance_mm: 2.0,
        trim_fraction: 1.0,
        stop: IcpStop::FixedIterations { iterations: 30 },
        starts: IcpStarts::Single,
        min_overlap: 0.0,
    };
    if std::env::var_os("BENCH_ITERS").is_some() {
        for k in [0usize, 1, 2, 3, 4, 6, 10, 20, 30] {
            let o = IcpOptions { stop: IcpStop::FixedIterations { iterations: k }, ..opts.clone() };
            let mut ts = Vec::new();
            for _ in 0..5 {
                let t0 = Instant::now();
                std::hint::black_box(icp(&tgt, &moved, &Isometry3::identity(), &o)?);
                ts.push(t0.elapsed().as_secs_f64() * 1e3);
            }
            println!("{k} iterations: {:.2} ms", median(ts));
        }
    }
    let mut times = Vec::new();
    let mut res = None;
    for _ in 0..runs {
        let t0 = Instant::now();
        let r = icp(&tgt, &moved, &Isometry3::identity(), &opts)?;
        times.push(t0.elapsed().as_secs_f64() * 1e3);
        res = Some(r);
    }
    let res = res.ok_or("no run")?;
    let best = times.iter().copied().fold(f64::INFINITY, f64::min);
    let med = median(times);
    // Pose error: the recovered transform composed with the motion should be the identity.
    let err = res.transform * motion;
    let ang = err.rotation.angle().to_degrees();
    let dc = (err * c - c).norm();
    let mut dmax = 0.0f64;
    // Over the source in its undisplaced pose (motion⁻¹ of the registered points).
    let inv = motion.inverse();
    for p in &moved {
        let q = inv * p;
        dmax = dmax.max((err * q - q).norm());
    }
    println!("target build (tree + normals): median {:.2} ms", median(build_ms));
    println!(
        "ICP point-to-plane, all {} points, 30 iterations, dmax 2 mm: median {:.2} ms of {} runs ({:.3} ms per iteration), fastest {:.2} ms",
        moved.len(),
        med,
        runs,
        med / 30.0,
        best
    );
    println!(
        "pose error: rotation {:.5}°, centroid {:.5} mm, largest vertex displacement {:.5} mm; rmse {:.4} mm, overlap {:.4}",
        ang, dc, dmax, res.rmse_mm, res.overlap_fraction
    );
    Ok(())
}
