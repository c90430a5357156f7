//! All contacts between two ~44 k-vertex arches per settling step: the phantom arches at
//! `crown_subdivisions: 4`, the upper moved along −z through first contact (40 poses from 0.3 mm
//! above the true bite to 0.1 mm into it), `vertex_contacts` with the settle's skin margin (0.02 mm)
//! and with 0.1 mm; median and range over the poses, each pose timed as the best of 5 calls. Then the
//! same path as a simulation would walk it (each pose once, in order, 0.01 mm apart) with the
//! temporally coherent query the settle uses (candidate pairs reused within a 0.1 mm slack).
//!
//! `cargo run --release -p jawcad-dental --example bench_contacts [-- LOWER UPPER POSES.json]`
//!
//! With files: the peers' inputs of `../shared/peers/bench_collision.py` (two ~40 k-vertex arches of
//! 14 teeth from the synthetic CT, and its 40 chewing-path poses of the upper arch, half of them
//! interpenetrating), written by `tools/reference/peer_dental_inputs.py`: `vertex_contacts` at both
//! margins per pose (best of 5), and the triangle pairs whose boxes overlap (margin 0).

use jawcad_core::Isometry3;
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::bvh_pairs::{
    vertex_contacts, vertex_contacts_coherent, ContactBody, ContactScratch, ContactSet, PairScratch,
};
use jawcad_phantom::arches::{arches, ArchOptions};
use std::time::Instant;

/// The peers' chewing path: `R` row-major 3 × 3 and `t` per pose (upper → lower frame).
fn peer_poses(path: &str) -> Result<Vec<Isometry3>, Box<dyn std::error::Error>> {
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path)?)?;
    let mut out = Vec::new();
    for p in doc["poses"].as_array().ok_or("no poses")? {
        let r = |i: usize, j: usize| p["R"][i][j].as_f64().unwrap_or(f64::NAN);
        let m = jawcad_core::Matrix3::new(
            r(0, 0),
            r(0, 1),
            r(0, 2),
            r(1, 0),
            r(1, 1),
            r(1, 2),
            r(2, 0),
            r(2, 1),
            r(2, 2),
        );
        let t = |i: usize| p["t"][i].as_f64().unwrap_or(f64::NAN);
        out.push(Isometry3::from_parts(
            jawcad_core::Vector3::new(t(0), t(1), t(2)).into(),
            jawcad_core::UnitQuaternion::from_matrix(&m),
        ));
    }
    Ok(out)
}

fn peer_inputs(lower: &str, upper: &str, poses: &str) -> Result<(), Box<dyn std::error::Error>> {
    let lo = jawcad_meshio::read_mesh(lower.as_ref())?;
    let up = jawcad_meshio::read_mesh(upper.as_ref())?;
    let poses = peer_poses(poses)?;
    let t = Instant::now();
    let (bu, bl) = (Bvh::build(&up), Bvh::build(&lo));
    let build = t.elapsed().as_secs_f64();
    let (cu, cl) = (ContactBody::new(&up, &bu), ContactBody::new(&lo, &bl));
    println!(
        "peer arches: upper {} vertices / {} triangles, lower {} / {}, {} poses; two BVHs built in {:.1} ms",
        up.n_vertices(),
        up.n_triangles(),
        lo.n_vertices(),
        lo.n_triangles(),
        poses.len(),
        build * 1e3
    );
    let (mut scratch, mut ps, mut set) =
        (ContactScratch::default(), PairScratch::default(), ContactSet::default());
    // All intersecting triangle pairs (the peers' "all" query), best of 5 per pose.
    let mut times = Vec::new();
    let (mut pairs, mut hits) = (0usize, 0usize);
    for pose in &poses {
        let mut best = f64::INFINITY;
        let mut n = 0usize;
        for _ in 0..5 {
            n = 0;
            let t = Instant::now();
            bl.for_each_intersecting_pair(&bu, pose, &mut ps, |_| n += 1);
            best = best.min(t.elapsed().as_secs_f64());
        }
        pairs += n;
        hits += usize::from(n > 0);
        times.push(best * 1e3);
    }
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    println!(
        "all intersecting triangle pairs: median {:.3} ms per step, {:.2} ms for all {} steps; {hits} steps intersect, {pairs} pairs in all",
        sorted[sorted.len() / 2],
        times.iter().sum::<f64>(),
        times.len()
    );
    for margin in [0.0, 0.02, 0.1] {
        let mut times = Vec::new();
        let mut inside = 0usize;
        let mut pairs = 0usize;
        for pose in &poses {
            let mut best = f64::INFINITY;
            for _ in 0..5 {
                let t = Instant::now();
                vertex_contacts(&cl, &cu, pose, margin, &mut scratch, &mut set);
                best = best.min(t.elapsed().as_secs_f64());
            }
            bl.for_each_pair_within(&bu, pose, margin, &mut ps, |_| pairs += 1);
            inside += set.a_vertices.len() + set.b_vertices.len();
            times.push(best * 1e3);
        }
        let mut sorted = times.clone();
        sorted.sort_by(f64::total_cmp);
        let total: f64 = times.iter().sum();
        println!(
            "vertex_contacts, margin {margin} mm: median {:.3} ms per step, {total:.2} ms for all {} steps; contact vertices {inside} in all, box-overlapping triangle pairs {pairs} in all",
            sorted[sorted.len() / 2],
            times.len()
        );
    }
    Ok(())
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() == 3 {
        if let Err(e) = peer_inputs(&args[0], &args[1], &args[2]) {
            eprintln!("{e}");
        }
        return;
    }
    let pair = match arches(&ArchOptions::default()) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("{e}");
            return;
        }
    };
    let t = Instant::now();
    let (bu, bl) = (Bvh::build(&pair.upper), Bvh::build(&pair.lower));
    let build = t.elapsed().as_secs_f64();
    let (cu, cl) = (ContactBody::new(&pair.upper, &bu), ContactBody::new(&pair.lower, &bl));
    println!(
        "arches: upper {} vertices / {} triangles, lower {} / {}; two BVHs built in {:.1} ms",
        pair.upper.n_vertices(),
        pair.upper.n_triangles(),
        pair.lower.n_vertices(),
        pair.lower.n_triangles(),
        build * 1e3
    );
    let truth = pair.truth.true_upper_to_occlusion;
    let mut scratch = ContactScratch::default();
    let mut ps = PairScratch::default();
    let mut set = ContactSet::default();
    for margin in [0.02, 0.1] {
        let mut times = Vec::new();
        let mut counts = Vec::new();
        let mut pairs = Vec::new();
        for k in 0..40 {
            let dz = 0.3 - 0.4 * f64::from(k) / 39.0;
            let pose = Isometry3::translation(0.0, 0.0, dz) * truth;
            let mut best = f64::INFINITY;
            for _ in 0..5 {
                let t = Instant::now();
                vertex_contacts(&cl, &cu, &pose, margin, &mut scratch, &mut set);
                best = best.min(t.elapsed().as_secs_f64());
            }
            let mut np = 0usize;
            bl.for_each_pair_within(&bu, &pose, margin, &mut ps, |_| np += 1);
            times.push(best * 1e3);
            counts.push(set.a_vertices.len() + set.b_vertices.len());
            pairs.push(np);
        }
        let mut sorted = times.clone();
        sorted.sort_by(f64::total_cmp);
        println!(
            "vertex_contacts, margin {margin} mm: median {:.3} ms (min {:.3}, max {:.3}) over 40 poses; contact vertices {}..{}, candidate triangle pairs {}..{}",
            sorted[20],
            sorted[0],
            sorted[39],
            counts.iter().min().unwrap_or(&0),
            counts.iter().max().unwrap_or(&0),
            pairs.iter().min().unwrap_or(&0),
            pairs.iter().max().unwrap_or(&0)
        );
    }
    let mut coh = ContactScratch::default();
    for margin in [0.02, 0.1] {
        let mut times = Vec::new();
        for k in 0..40 {
            let dz = 0.3 - 0.4 * f64::from(k) / 39.0;
            let pose = Isometry3::translation(0.0, 0.0, dz) * truth;
            let t = Instant::now();
            vertex_contacts_coherent(&cl, &cu, &pose, margin, 0.1, &mut coh, &mut set);
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        times.sort_by(f64::total_cmp);
        println!(
            "vertex_contacts_coherent along the path, margin {margin} mm: median {:.3} ms per step (min {:.3}, max {:.3})",
            times[20], times[0], times[39]
        );
    }
}
