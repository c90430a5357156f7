//! Timing of `render`: an icosphere of 1.3 M triangles (subdivision level 8) with a per-vertex scalar,
//! 1024×768 px, 2×2 supersampling, legend and title, isometric view.
//!
//! Run: `cargo run --release -p jawcad-render --example render_speed [-- OUT.png]`
//! (writes the picture to OUT.png, default `/tmp/render_speed.png`).

use jawcad_mesh::TriMesh;
use jawcad_render::{render, ColorMap, ColorMapKind, Layer, RenderOptions, Rgb};
use std::time::Instant;

fn icosphere(r: f64, level: u32) -> TriMesh {
    jawcad_mesh::primitives::icosphere(jawcad_core::Point3::origin(), r, level)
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
