//! Timing of `render`: an icosphere of 1.3 M triangles (subdivision level 8) with a per-vertex scalar,
//! 1024×768 px, 2×2 supersampling, legend and title, isometric view.
//!
//! Run: `cargo run --release -p jawcad-render --example render_speed [-- OUT.png]`
//! (writes the picture to OUT.png, default `/tmp/render_speed.png`).

use jawcad_core::Point3;
use jawcad_mesh::TriMesh;
use jawcad_render::{render, ColorMap, ColorMapKind, Layer, RenderOptions, Rgb};
use std::collections::HashMap;
use std::time::Instant;

fn icosphere(r: f64, level: u32) -> TriMesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let norm = |p: [f64; 3]| {
        let l = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        [p[0] / l, p[1] / l, p[2] / l]
    };
    let mut v: Vec<[f64; 3]> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .into_iter()
    .map(norm)
    .collect();
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..level {
        let mut cache: HashMap<(u32, u32), u32> = HashMap::with_capacity(f.len() * 2);
        let mut nf = Vec::with_capacity(f.len() * 4);
        for &[a, b, c] in &f {
            let mut mid = |a: u32, b: u32| {
                *cache.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    let (p, q) = (v[a as usize], v[b as usize]);
                    v.push(norm([p[0] + q[0], p[1] + q[1], p[2] + q[2]]));
                    (v.len() - 1) as u32
                })
            };
            let (ab, bc, ca) = (mid(a, b), mid(b, c), mid(c, a));
            nf.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = nf;
    }
    let pos = v.iter().map(|p| Point3::new(r * p[0], r * p[1], r * p[2])).collect();
    TriMesh::new(pos, f).expect("valid icosphere")
}

/// Process CPU time (user + system, s) from `/proc/self/stat` (Linux, 100 ticks/s); `None` elsewhere.
/// Reported beside the wall time because a shared machine's load inflates wall time.
fn cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &s[s.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn main() {
    let out = std::env::args().nth(1).unwrap_or_else(|| "/tmp/render_speed.png".into());
    let mesh = icosphere(25.0, 8);
    // A wavy "distance" field, in mm.
    let scalars: Vec<f64> =
        mesh.positions().iter().map(|p| 0.8 * (p.x * 0.3).sin() * (p.z * 0.2).cos() + 0.02 * p.y).collect();
    let opts = RenderOptions {
        color_map: Some(ColorMap::new(ColorMapKind::CoolWarm, "distance (mm)")),
        title: Some(format!("icosphere, {} triangles", mesh.n_triangles())),
        ..Default::default()
    };
    let layers = [Layer::new(&mesh, Rgb::BONE).with_scalars(&scalars)];
    let _ = render(&layers, &opts).expect("render"); // warm-up (thread pool, page faults)
    let runs = 5;
    let mut best = f64::INFINITY;
    let cpu0 = cpu_seconds();
    for _ in 0..runs {
        let t = Instant::now();
        let img = render(&layers, &opts).expect("render");
        best = best.min(t.elapsed().as_secs_f64());
        std::hint::black_box(img);
    }
    let cpu = cpu0.zip(cpu_seconds()).map(|(a, b)| (b - a) / runs as f64);
    let img = render(&layers, &opts).expect("render");
    let t = Instant::now();
    let png = img.encode_png().expect("encode");
    let enc = t.elapsed().as_secs_f64();
    img.write_png(std::path::Path::new(&out)).expect("write");
    println!(
        "render_speed: {} triangles, {}x{} px, {}x{} supersampling, {} threads: best of {runs} {:.1} ms wall, {} CPU per render; PNG encode {:.1} ms ({} bytes) -> {out}",
        mesh.n_triangles(),
        opts.width,
        opts.height,
        opts.supersample,
        opts.supersample,
        rayon::current_num_threads(),
        best * 1e3,
        cpu.map_or("n/a".to_string(), |c| format!("{:.0} ms", c * 1e3)),
        enc * 1e3,
        png.len()
    );
}
