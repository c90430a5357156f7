//! Distance of the chain's surfaces to the phantom CT's true mandible surface (its signed-distance
//! field), at a chosen voxel size (default 0.3 mm, the paper's).
//!
//! `cargo run --release -p jawcad-ct --example phantom_distance -- [voxel_mm]`
//!
//! Prints, for the raw marching-cubes surface and for the cleaned surface, the mean, RMS and largest
//! |distance| of the vertices to the true surface, and the timings of the stages.

use jawcad_core::NoProgress;
use jawcad_ct::segment::{SegmentOptions, Selection};
use jawcad_ct::{mandible_from_scan, MandibleOptions};
use jawcad_mesh::TriMesh;
use jawcad_phantom::ct::{jaw_ct, CtOptions, Teeth};
use jawcad_phantom::mandible::MandibleSdf;

fn stats(m: &TriMesh, sdf: &MandibleSdf) -> (f64, f64, f64) {
    let d: Vec<f64> = m.positions().iter().map(|p| sdf.distance(p).abs()).collect();
    let n = d.len().max(1) as f64;
    let mean = d.iter().sum::<f64>() / n;
    let rms = (d.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
    (mean, rms, d.iter().copied().fold(0.0, f64::max))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let voxel: f64 = std::env::args().nth(1).map_or(Ok(0.3), |s| s.parse())?;
    let t = std::time::Instant::now();
    let ct = jaw_ct(&CtOptions {
        voxel_mm: [voxel; 3],
        teeth: Teeth::None,
        margin_mm: 4.0,
        ..Default::default()
    })?;
    println!("phantom {:?} voxels of {voxel} mm in {:.2} s", ct.volume.dims(), t.elapsed().as_secs_f64());
    let sdf = MandibleSdf::new(1.0)?;
    let seg = SegmentOptions { selection: Selection::Largest, ..Default::default() };
    let raw_opts = MandibleOptions {
        clean: jawcad_ct::clean::CleanOptions::none(),
        segment: seg.clone(),
        ..Default::default()
    };
    let (raw, _) = mandible_from_scan(&ct.volume, &raw_opts, &NoProgress)?;
    let (mean, rms, max) = stats(&raw.mesh, &sdf);
    println!(
        "raw     {:>8} facets: mean |d| {mean:.4} mm, RMS {rms:.4} mm, max {max:.3} mm",
        raw.mesh.n_triangles()
    );
    let unf = MandibleOptions { filters: jawcad_ct::filters::FilterOptions::none(), ..raw_opts.clone() };
    let (raw_u, _) = mandible_from_scan(&ct.volume, &unf, &NoProgress)?;
    let (mean, rms, max) = stats(&raw_u.mesh, &sdf);
    println!(
        "raw, no filters {:>8} facets: mean |d| {mean:.4} mm, RMS {rms:.4} mm, max {max:.3} mm",
        raw_u.mesh.n_triangles()
    );
    let (clean, report) =
        mandible_from_scan(&ct.volume, &MandibleOptions { segment: seg, ..Default::default() }, &NoProgress)?;
    let (mean, rms, max) = stats(&clean.mesh, &sdf);
    println!(
        "cleaned {:>8} facets: mean |d| {mean:.4} mm, RMS {rms:.4} mm, max {max:.3} mm",
        clean.mesh.n_triangles()
    );
    for s in &report.clean.steps {
        println!(
            "  {:<9} {:>8} facets, mean edge {:.3} mm, deviation from raw: max {:.3} mm, RMSE {:.4} mm",
            s.step, s.triangles, s.mean_edge_mm, s.max_deviation_mm, s.rmse_mm
        );
    }
    for (name, s) in &report.timings_s {
        println!("  {name:<8} {s:.3} s");
    }
    Ok(())
}
