//! All contacts between two ~44 k-vertex arches per settling step: the phantom arches at
//! `crown_subdivisions: 4`, the upper moved along −z through first contact (40 poses from 0.3 mm
//! above the true bite to 0.1 mm into it), `vertex_contacts` with the settle's skin margin (0.02 mm)
//! and with 0.1 mm; median and range over the poses, each pose timed as the best of 5 calls. Then the
//! same path as a simulation would walk it (each pose once, in order, 0.01 mm apart) with the
//! temporally coherent query the settle uses (candidate pairs reused within a 0.1 mm slack).
//!
//! `cargo run --release -p jawcad-dental --example bench_contacts`

use jawcad_core::Isometry3;
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::bvh_pairs::{
    vertex_contacts, vertex_contacts_coherent, ContactBody, ContactScratch, ContactSet, PairScratch,
};
use jawcad_phantom::arches::{arches, ArchOptions};
use std::time::Instant;

fn main() {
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
