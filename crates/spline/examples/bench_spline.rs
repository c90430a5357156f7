//! Benchmark: cubic smoothing spline (csaps semantics) of a noisy 3-D polyline, fit + evaluation at
//! the n sites, n = 1e3 .. 1e6. Prints a table: n, fit+eval ms (median), the reusable-workspace path,
//! and, when the peer's output is present, the largest difference from csaps (mm).
//!
//! Input: the files written by `tools/reference/spline_peer_bench.py DIR` (the peers' own benchmark
//! data, `common.spline_polyline(n)` with `p = common.spline_smooth_p(s)`, and csaps's fitted values;
//! that script prints csaps's time on the same data). Without a DIR argument it generates a noisy
//! arch of the same kind itself.
//!
//! ```text
//! .venv/bin/python tools/reference/spline_peer_bench.py /tmp/spline_bench
//! cargo run --release -p jawcad-spline --example bench_spline -- /tmp/spline_bench
//! ```

use jawcad_spline::{csaps, CsapsOptions, CsapsWorkspace, Derivative};
use std::time::Instant;

const SIZES: [usize; 4] = [1_000, 10_000, 100_000, 1_000_000];

fn read_f64(path: &str) -> Option<Vec<f64>> {
    let bytes = std::fs::read(path).ok()?;
    Some(
        bytes
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
            .collect(),
    )
}

/// The peers' arch (45 sin t, 70 (1 − cos t), 5 sin 3t), t ∈ [−1.3, 1.3], with ±0.05 mm of
/// deterministic pseudo-noise, chord-length sites and the peers' `spline_smooth_p`.
fn generate(n: usize) -> (Vec<f64>, Vec<f64>, f64) {
    let mut pts = Vec::with_capacity(3 * n);
    for i in 0..n {
        let t = -1.3 + 2.6 * i as f64 / (n - 1) as f64;
        let e = |k: f64| {
            let v = i as f64 * k;
            0.1 * (v - v.floor() - 0.5)
        };
        pts.push(45.0 * t.sin() + e(0.618_033_988_749_894_9));
        pts.push(70.0 * (1.0 - t.cos()) + e(0.414_213_562_373_095_1));
        pts.push(5.0 * (3.0 * t).sin() + e(0.732_050_807_568_877_2));
    }
    let mut s = vec![0.0; n];
    for i in 1..n {
        let d: f64 = (0..3).map(|k| (pts[3 * i + k] - pts[3 * (i - 1) + k]).powi(2)).sum();
        s[i] = s[i - 1] + d.sqrt();
    }
    let mean_h = s[n - 1] / (n - 1) as f64;
    (s, pts, 1.0 / (1.0 + mean_h.powi(3) / 0.6))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let dir = std::env::args().nth(1);
    let repeats: usize = std::env::args().nth(2).and_then(|v| v.parse().ok()).unwrap_or(7);
    println!(
        "# jawcad-spline csaps (Reinsch, O(n)), 3-D, fit + eval at the sites; input: {}",
        dir.as_deref().unwrap_or("generated arch")
    );
    println!("# {:>9} | {:>16} | {:>16} | {:>14}", "n", "fit+eval ms", "values-only ms", "max|d| csaps mm");
    for n in SIZES {
        let (s, pts, p, peer) = match &dir {
            Some(d) => {
                let base = format!("{d}/spline_{n}");
                let (Some(s), Some(pts)) =
                    (read_f64(&format!("{base}_s.f64")), read_f64(&format!("{base}_P.f64")))
                else {
                    eprintln!("missing {base}_*.f64: run tools/reference/spline_peer_bench.py {d} first");
                    std::process::exit(2);
                };
                let p: f64 = std::fs::read_to_string(format!("{base}_p.txt"))
                    .ok()
                    .and_then(|t| t.trim().parse().ok())
                    .unwrap_or_else(|| {
                        eprintln!("bad {base}_p.txt");
                        std::process::exit(2)
                    });
                (s, pts, p, read_f64(&format!("{base}_csaps.f64")))
            }
            None => {
                let (s, pts, p) = generate(n);
                (s, pts, p, None)
            }
        };
        let opts = CsapsOptions { smooth: Some(p), ..Default::default() };
        let mut times = Vec::new();
        let mut last = Vec::new();
        for _ in 0..repeats {
            let t0 = Instant::now();
            let fit = csaps(&s, &pts, 3, &opts).expect("valid benchmark data");
            let v = fit.pp.eval(&s, Derivative::Value).expect("finite sites");
            times.push(t0.elapsed().as_secs_f64() * 1e3);
            last = v;
        }
        let mut ws = CsapsWorkspace::new();
        let mut out = vec![0.0; pts.len()];
        let mut wtimes = Vec::new();
        for _ in 0..repeats {
            let t0 = Instant::now();
            ws.fit_values_into(&s, &pts, 3, &opts, &mut out).expect("valid benchmark data");
            wtimes.push(t0.elapsed().as_secs_f64() * 1e3);
        }
        // Largest difference from csaps over both paths (pp evaluation and the value-only path).
        let diff = peer.map(|c| {
            let d = |v: &[f64]| c.iter().zip(v).map(|(a, b)| (a - b).abs()).fold(0.0f64, f64::max);
            d(&last).max(d(&out))
        });
        println!(
            "  {:>9} | {:>16.3} | {:>16.3} | {:>14}",
            n,
            median(times),
            median(wtimes),
            diff.map_or("-".to_string(), |d| format!("{d:.2e}"))
        );
    }
}
