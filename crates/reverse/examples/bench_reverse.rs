//! Times the NURBS reconstruction of a closed mesh and prints its quality figures:
//! `cargo run --release -p jawcad-reverse --example bench_reverse -- MESH [PATCH_MM] [SPANS]`
//! (default: the shared mandible `../shared/data/mandible/artisynth_dynjaw/jaw_smooth.obj`, 7 mm,
//! spans chosen by the 0.2 mm tolerance).

use jawcad_core::NoProgress;
use jawcad_reverse::reconstruct::{reconstruct, ReconstructOptions};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).cloned().unwrap_or_else(|| {
        concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/mandible/artisynth_dynjaw/jaw_smooth.obj")
            .into()
    });
    let mut opts = ReconstructOptions::default();
    if let Some(p) = args.get(2) {
        opts.layout.patch_size_mm = p.parse()?;
    }
    if let Some(s) = args.get(3) {
        opts.fit.spans = s.parse()?;
        opts.tolerance_mm = None;
    }
    if let Ok(w) = std::env::var("JAWCAD_G1_WEIGHT") {
        opts.fit.g1_weight = w.parse()?;
    }
    if let Ok(w) = std::env::var("JAWCAD_PASSES") {
        opts.fit.passes = w.parse()?;
    }
    if std::env::var("JAWCAD_G1").as_deref() == Ok("peters") {
        opts.fit.g1 = jawcad_reverse::fit::G1Scheme::Peters;
    }
    let t = Instant::now();
    let mesh = jawcad_meshio::read_mesh(std::path::Path::new(&path))?;
    let read_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let (rec, rep) = reconstruct(&mesh, &opts, &NoProgress)?;
    let total = t.elapsed().as_secs_f64();
    let q = &rep.quality;
    println!("{path}: {} vertices, {} triangles (read {read_s:.3} s)", mesh.n_vertices(), mesh.n_triangles());
    println!(
        "layout: {} quads, {} layout vertices, on a mesh of {} triangles",
        rec.layout.quads.len(),
        rec.layout.corners.len(),
        rec.layout.mesh.n_triangles()
    );
    println!("layout report: {}", serde_json::to_string(&rep.layout)?);
    for a in &rep.attempts {
        println!(
            "  spans {}: max {:.4} mm, RMSE {:.4} mm, G1 max {:.4} deg",
            a.spans, a.max_mm, a.rmse_mm, a.g1_max_deg
        );
    }
    println!(
        "kept: degree {}, {} spans, {} control points, fit {:.3} s",
        rep.fit.degree, rep.fit.spans, rep.fit.control_points, rep.fit.seconds
    );
    println!(
        "deviation: max {:.4} mm RMSE {:.4} mm (mesh->surface max {:.4}, surface->mesh max {:.4}); G1 max {:.4} deg, mean {:.5}, p99 {:.4}; gap {:.2e} mm",
        q.deviation.max_mm,
        q.deviation.rmse_mm,
        q.mesh_to_surface.max_mm,
        q.surface_to_mesh.max_mm,
        q.g1_max_deg,
        q.g1_mean_deg,
        q.g1_p99_deg,
        q.gap_max_mm
    );
    println!("total reconstruction {total:.3} s");
    Ok(())
}
