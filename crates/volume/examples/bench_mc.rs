//! Marching-cubes benchmark on a numpy `.npy` int16 volume stored (z, y, x), C order, 0.3 mm voxels
//! (the peers' synthetic jaw CT, `/work/peers-work/data/jaw_400x512x512.npy`).
//!
//! `cargo run --release -p jawcad-volume --example bench_mc -- FILE.npy [iso] [repeats]`
//!
//! Prints the best and median wall time of `repeats` runs (default 5) of `isosurface` at `iso`
//! (default +450 HU, inside above), with the triangle and vertex counts and the thread count.

use jawcad_volume::isosurface::{isosurface, Inside, IsoOptions};
use jawcad_volume::Volume;
use std::time::Instant;

/// Reads a little-endian int16 C-order 3-D `.npy` (format 1.0 or 2.0); returns (shape, data).
fn read_npy_i16(path: &str) -> Result<([usize; 3], Vec<i16>), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{path}: {e}"))?;
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(format!("{path}: not a .npy file"));
    }
    let (hlen, hstart) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => {
            (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12)
        }
        v => return Err(format!("{path}: unsupported .npy version {v}")),
    };
    let header = std::str::from_utf8(bytes.get(hstart..hstart + hlen).ok_or("truncated header")?)
        .map_err(|_| "header is not text".to_string())?;
    if !header.contains("'<i2'") || header.contains("'fortran_order': True") {
        return Err(format!("{path}: need little-endian int16 in C order, header {header}"));
    }
    let shape_txt = header
        .split("'shape':")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .ok_or("no shape")?
        .trim()
        .trim_start_matches('(');
    let shape: Vec<usize> = shape_txt
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse().map_err(|_| "bad shape"))
        .collect::<Result<_, _>>()?;
    if shape.len() != 3 {
        return Err(format!("{path}: need a 3-D array, shape {shape:?}"));
    }
    let n = shape[0] * shape[1] * shape[2];
    let body = &bytes[hstart + hlen..];
    if body.len() < 2 * n {
        return Err(format!("{path}: data truncated"));
    }
    let data = body[..2 * n].chunks_exact(2).map(|c| i16::from_le_bytes([c[0], c[1]])).collect();
    // (z, y, x) C order: x fastest, which is our i.
    Ok(([shape[2], shape[1], shape[0]], data))
}

/// Process CPU time (user + system, s) from `/proc/self/stat` (Linux; `None` elsewhere): on a shared
/// machine it shows the work done apart from the time spent waiting for a core.
fn cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = s.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args.first().ok_or("usage: bench_mc FILE.npy [iso] [repeats]")?;
    let iso: f64 = args.get(1).map_or(Ok(450.0), |s| s.parse().map_err(|_| "bad iso"))?;
    let repeats: usize = args.get(2).map_or(Ok(5), |s| s.parse().map_err(|_| "bad repeats"))?;
    let (dims, data) = read_npy_i16(path)?;
    let vol = Volume::from_data(
        dims,
        [0.3; 3],
        jawcad_core::Point3::origin(),
        jawcad_core::Matrix3::identity(),
        data,
    )
    .map_err(|e| e.to_string())?;
    let opts = IsoOptions { iso, inside: Inside::Above };
    let mut times = Vec::with_capacity(repeats);
    let mut counts = (0, 0);
    // One warm-up run (page faults of the output buffers, rayon pool start).
    let _ = isosurface(&vol, &opts);
    let cpu0 = cpu_seconds();
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        let m = isosurface(&vol, &opts);
        times.push(t.elapsed().as_secs_f64());
        counts = (m.n_triangles(), m.n_vertices());
        drop(m);
    }
    let cpu = cpu0.zip(cpu_seconds()).map(|(a, b)| (b - a) / times.len() as f64);
    times.sort_by(f64::total_cmp);
    println!(
        "jawcad isosurface {}x{}x{} int16 iso {iso}: best {:.1} ms, median {:.1} ms, CPU {:.0} ms/run ({} runs, {} threads); tris={} verts={}",
        dims[0],
        dims[1],
        dims[2],
        times[0] * 1e3,
        times[times.len() / 2] * 1e3,
        cpu.unwrap_or(f64::NAN) * 1e3,
        times.len(),
        rayon::current_num_threads(),
        counts.0,
        counts.1
    );
    Ok(())
}
