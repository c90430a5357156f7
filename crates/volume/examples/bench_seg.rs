//! Times each segmentation stage (ctseg) on a CT volume stored as numpy `.npy` (int16, (z, y, x),
//! little endian): the paper's per-slice Gaussian 3×3 σ = 1 and median 3×3, the +450 HU threshold,
//! connected components (keep the largest), plus the heavier optional stages.
//!
//! ```text
//! cargo run --release -p jawcad-volume --example bench_seg -- /work/peers-work/data/jaw_400x512x512.npy [voxel_mm] [repeats] [core]
//! ```
//! Peer figures from the same session: `tools/reference/seg_bench_scipy.py` (scipy.ndimage).

use jawcad_core::{Matrix3, Point3};
use jawcad_volume::components::{keep_largest, label_components, Connectivity};
use jawcad_volume::filter::{
    equalize_histogram, gaussian, median, EqualizeOptions, GaussianOptions, MedianOptions,
};
use jawcad_volume::morphology::{close, fill_cavities};
use jawcad_volume::separate::{separate_mandible, SeparateOptions};
use jawcad_volume::threshold::{threshold, HuRange};
use jawcad_volume::Volume;
use std::time::Instant;

/// Reads a C-order little-endian int16 `.npy` (format 1.0 or 2.0) of shape (z, y, x).
fn read_npy(path: &str, voxel_mm: [f64; 3]) -> Result<Volume<i16>, String> {
    let b = std::fs::read(path).map_err(|e| format!("{path}: {e}"))?;
    if b.len() < 10 || &b[..6] != b"\x93NUMPY" {
        return Err(format!("{path}: not a .npy file"));
    }
    let (hlen, hstart) = match b[6] {
        1 => (u16::from_le_bytes([b[8], b[9]]) as usize, 10),
        _ => (u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize, 12),
    };
    let header =
        std::str::from_utf8(&b[hstart..hstart + hlen]).map_err(|e| format!("{path}: header: {e}"))?;
    if !header.contains("'<i2'") || header.contains("'fortran_order': True") {
        return Err(format!("{path}: need C-order little-endian int16, header {header}"));
    }
    let shape: Vec<usize> = header
        .split("'shape':")
        .nth(1)
        .and_then(|s| s.split('(').nth(1))
        .and_then(|s| s.split(')').next())
        .ok_or(format!("{path}: no shape in {header}"))?
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse::<usize>().map_err(|e| format!("{path}: shape: {e}")))
        .collect::<Result<_, _>>()?;
    let [nz, ny, nx] = shape[..] else { return Err(format!("{path}: shape {shape:?} is not 3-D")) };
    let data: Vec<i16> =
        b[hstart + hlen..].chunks_exact(2).map(|c| i16::from_le_bytes([c[0], c[1]])).collect();
    Volume::from_data([nx, ny, nz], voxel_mm, Point3::origin(), Matrix3::identity(), data)
        .map_err(|e| format!("{path}: {e}"))
}

/// CPU time (user + system) of this process in seconds, from `/proc/self/stat` (Linux; 0 elsewhere).
/// On a loaded machine the CPU time is a steadier figure than the wall time.
fn cpu_s() -> f64 {
    let Ok(s) = std::fs::read_to_string("/proc/self/stat") else { return 0.0 };
    let Some(rest) = s.rsplit(')').next() else { return 0.0 };
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    // Fields 14 and 15 of stat (utime, stime) are at 11 and 12 after the command name; 100 Hz ticks.
    (ticks(11) + ticks(12)) / 100.0
}

fn time<T>(name: &str, reps: usize, mut f: impl FnMut() -> T) -> (T, f64) {
    let mut best = f64::INFINITY;
    let mut best_cpu = f64::INFINITY;
    let mut out = None;
    for _ in 0..reps {
        let (t, c) = (Instant::now(), cpu_s());
        let r = f();
        best = best.min(t.elapsed().as_secs_f64());
        best_cpu = best_cpu.min(cpu_s() - c);
        out = Some(r);
    }
    println!("{name:<44} {:>8.1} ms wall, {:>6.0} ms CPU (best of {reps})", best * 1e3, best_cpu * 1e3);
    (out.expect("at least one repeat"), best)
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).ok_or("usage: bench_seg FILE.npy [voxel_mm] [repeats] [core]")?;
    // One size for all axes ("0.3") or three ("0.9765625,0.9765625,2").
    let voxel: [f64; 3] = match args.get(2) {
        None => [0.3; 3],
        Some(s) => {
            let v: Vec<f64> = s
                .split(',')
                .map(|x| x.parse::<f64>().map_err(|e| format!("voxel_mm: {e}")))
                .collect::<Result<_, _>>()?;
            match v[..] {
                [a] => [a; 3],
                [a, b, c] => [a, b, c],
                _ => return Err(format!("voxel_mm: one or three sizes, not {s}")),
            }
        }
    };
    let reps: usize =
        args.get(3).map(|s| s.parse().map_err(|e| format!("repeats: {e}"))).transpose()?.unwrap_or(3);
    let t = Instant::now();
    let vol = read_npy(path, voxel)?;
    println!(
        "# {path}: {:?} int16 ({:.0} MB), {voxel:?} mm, {} rayon threads; read {:.0} ms",
        vol.dims(),
        vol.len() as f64 * 2e-6,
        rayon::current_num_threads(),
        t.elapsed().as_secs_f64() * 1e3
    );
    let (g, tg) =
        time("gaussian 3x3 sigma=1 per slice", reps, || gaussian(&vol, &GaussianOptions::default()));
    let (m, tm) = time("median 3x3 per slice", reps, || median(&g, &MedianOptions::default()));
    let (b, tt) = time("threshold > 450 HU", reps, || threshold(&m, &HuRange::cortical()));
    let (_, tk) = time("keep_largest (6-conn)", reps, || keep_largest(&b, Connectivity::Face6));
    println!("{:<44} {:>8.1} ms", "TOTAL gaussian+median+threshold+largest", (tg + tm + tt + tk) * 1e3);
    let (c, _) =
        time("label_components (6-conn, voxel labels)", reps, || label_components(&b, Connectivity::Face6));
    println!(
        "#   {} components, largest {} voxels",
        c.count(),
        c.largest().map_or(0, |l| c.sizes[l as usize])
    );
    drop(c);
    if args.get(4).is_some_and(|a| a == "core") {
        return Ok(());
    }
    time("label_components (26-conn, voxel labels)", reps, || label_components(&b, Connectivity::Vertex26));
    time("gaussian 3x3x3 (3-D)", 1, || {
        gaussian(
            &vol,
            &GaussianOptions { scope: jawcad_volume::filter::FilterScope::Volume3d, ..Default::default() },
        )
    });
    time("equalize_histogram (global, 4096 levels)", reps, || {
        equalize_histogram(&vol, &EqualizeOptions::default())
    });
    time("fill_cavities (6-conn bone)", 1, || fill_cavities(&b, Connectivity::Vertex26));
    let _closed = time("close 1.0 mm", 1, || close(&b, 1.0)).0.map_err(|e| e.to_string())?;
    let (r, _) =
        time("separate_mandible (automatic)", 1, || separate_mandible(&b, &SeparateOptions::default()));
    match r {
        Ok((_, rep)) => println!("#   {}", serde_json::to_string(&rep).unwrap_or_default()),
        Err(e) => println!("#   separate_mandible: {e}"),
    }
    Ok(())
}
