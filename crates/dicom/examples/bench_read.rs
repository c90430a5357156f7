//! Times reading a DICOM folder into a HU volume: `cargo run --release -p jawcad-dicom --example
//! bench_read -- DIR [RUNS]`. Prints each run's wall time and throughput (file bytes per second), with
//! SHA-256 hashing of the inputs (the default) and without, plus the best of each. The page cache is
//! warmed by one untimed read first, as the peers' benchmark (`shared/peers/bench_dicom.py`) does.
//! Thread count: `RAYON_NUM_THREADS`.

use jawcad_dicom::dicom_read::{read_dicom_series, DicomReadOptions, InputHash};
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(dir) = args.get(1).map(PathBuf::from) else {
        eprintln!("usage: bench_read DIR [RUNS]");
        std::process::exit(2);
    };
    let runs: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5);
    let bytes: u64 = std::fs::read_dir(&dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .filter_map(|e| e.metadata().ok())
                .filter(|m| m.is_file())
                .map(|m| m.len())
                .sum()
        })
        .unwrap_or(0);
    let warm = match read_dicom_series(&dir, &DicomReadOptions::default()) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    };
    let (v, info) = warm;
    let sum: i64 = v.data().iter().map(|&x| x as i64).sum();
    println!(
        "# {} files, {:.1} MB, volume {:?} spacing {:?} mm, HU sum {sum}, threads {}",
        info.n_slices,
        bytes as f64 / 1e6,
        v.dims(),
        v.spacing(),
        rayon::current_num_threads()
    );
    drop(v);
    for (label, hash) in [("with SHA-256", InputHash::Sha256), ("no hashing", InputHash::None)] {
        let opts = DicomReadOptions { hash, ..Default::default() };
        let mut best = f64::INFINITY;
        for _ in 0..runs {
            let t = Instant::now();
            let r = read_dicom_series(&dir, &opts);
            let dt = t.elapsed().as_secs_f64();
            if let Err(e) = r {
                eprintln!("error: {e}");
                std::process::exit(1);
            }
            drop(r);
            best = best.min(dt);
            println!("dicom_read jawcad ({label}): {:.3} s, {:.0} MB/s", dt, bytes as f64 / 1e6 / dt);
        }
        println!(
            "dicom_read jawcad ({label}) best of {runs}: {:.3} s, {:.0} MB/s",
            best,
            bytes as f64 / 1e6 / best
        );
    }
}
