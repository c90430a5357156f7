//! Occlusion of two ~44 k-vertex arches (the phantom at `crown_subdivisions: 4`), coarse and fine,
//! with the recovery error against the phantom's true bite; then the shared plaster casts when
//! `../shared/data` is present. Target: under 1 s (the plaster paper: about 20 s for 40 k vertices).
//!
//! `cargo run --release -p jawcad-dental --example bench_occlude [-- LEVEL]`

use jawcad_dental::occlude::{occlude, pose_difference, OcclusionOptions};
use jawcad_phantom::arches::{arches, ArchOptions, StartPose};
use std::path::Path;

/// CPU time of this process so far (s; user + system, from `/proc/self/stat`, Linux; 0 elsewhere):
/// the machine is shared, so wall times vary with the other load; CPU time does much less.
fn cpu_s() -> f64 {
    let Ok(st) = std::fs::read_to_string("/proc/self/stat") else { return 0.0 };
    let Some(rest) = st.rfind(')').map(|i| &st[i + 2..]) else { return 0.0 };
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // Fields 14 and 15 of stat (utime, stime) are 11 and 12 after the command name and state.
    (tick(11) + tick(12)) / 100.0
}

fn main() {
    let level: u32 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(4);
    let poses = [
        StartPose::default(),
        StartPose { translation_mm: [-1.5, 2.0, 6.0], rotation_deg: [-2.0, 3.0, -4.0] },
        StartPose { translation_mm: [3.0, 1.0, 9.0], rotation_deg: [5.0, 1.0, 8.0] },
    ];
    let mut opts = OcclusionOptions::default();
    // Experiment overrides (timings in the report use the defaults).
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    if let Some(h) = env("OCC_DT") {
        opts.settle.time_step_s = h;
    }
    if let Some(v) = env("OCC_STOP") {
        opts.settle.stop_motion_mm = v;
    }
    if env("OCC_OLD").is_some_and(|v| v > 0.0) {
        // The previous defaults (seven starts, stop at 2e-4 mm per step), for an A/B timing.
        opts.start_shifts_mm =
            vec![[0.0, 0.0], [0.0, -1.5], [0.0, 1.5], [0.0, -0.75], [0.0, 0.75], [-0.75, 0.0], [0.75, 0.0]];
        opts.settle.stop_motion_mm = 2e-4;
    }
    if env("OCC_REFINE").is_some_and(|v| v > 0.0) {
        opts.refine = jawcad_dental::occlude::BiteRefinement::MaxContactArea(Default::default());
    }
    if let Some(v) = env("OCC_STOPSTEPS") {
        opts.settle.stop_steps = v as usize;
    }
    if let Some(v) = env("OCC_DAMP") {
        opts.settle.damping_per_s = v;
    }
    for pose in poses {
        let pair = match arches(&ArchOptions {
            crown_subdivisions: level,
            start_pose: pose,
            ..ArchOptions::default()
        }) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("phantom: {e}");
                return;
            }
        };
        let c0 = cpu_s();
        let occ = match occlude(&pair.upper, &pair.lower, &opts) {
            Ok(o) => o,
            Err(e) => {
                eprintln!("occlude: {e}");
                return;
            }
        };
        let cpu = cpu_s() - c0;
        let (d, a) =
            pose_difference(&occ.transform, &pair.truth.true_upper_to_occlusion, pair.upper.positions());
        println!(
            "phantom level {level} ({} + {} vertices), start {:?} / {:?}: {:.3} s wall, {cpu:.2} s CPU; error {d:.4} mm {a:.4}°; \
             max penetration {:.5} mm; contact area {:.2} / {:.2} mm²; steps {} (chosen) {} (all); start {} of {}; \
             stable {} (max {:.4} mm {:.4}°)",
            pair.upper.n_vertices(),
            pair.lower.n_vertices(),
            pose.translation_mm,
            pose.rotation_deg,
            occ.wall_time_s,
            occ.max_penetration_mm,
            occ.contact_area_upper_mm2,
            occ.contact_area_lower_mm2,
            occ.settling_steps,
            occ.total_steps,
            occ.chosen_start,
            occ.starts.len(),
            occ.stability.stable,
            occ.stability.max_displacement_mm,
            occ.stability.max_angle_deg
        );
        println!("  stages: {:?}", occ.stage_times);
        println!(
            "  refinement: {:?}",
            occ.refinement.map(|r| (r.start_area_mm2, r.area_mm2, r.rounds, r.evaluations))
        );
        {
            use jawcad_dental::occlude_refine::{closed_contact_area, RefineOptions};
            let up = occ
                .coarse
                .lower_frame
                .frame
                .scan_to_occlusal
                .inverse_transform_vector(&jawcad_core::Vector3::z());
            for c in [0.05, 0.1] {
                let ro = RefineOptions { contact_mm: c, margin_mm: 3.0 * c, ..RefineOptions::default() };
                let (tp, ta) = closed_contact_area(
                    &pair.upper,
                    &pair.lower,
                    &pair.truth.true_upper_to_occlusion,
                    &up,
                    &ro,
                );
                let (_, ra) = closed_contact_area(&pair.upper, &pair.lower, &occ.transform, &up, &ro);
                let (td, tang) =
                    pose_difference(&tp, &pair.truth.true_upper_to_occlusion, pair.upper.positions());
                println!("  proximity area at {c}: truth {ta:.3} (closure moved it {td:.4} mm {tang:.4}°), result {ra:.3}");
            }
        }
        let e = occ.transform * pair.truth.true_upper_to_occlusion.inverse();
        println!(
            "  error transform (occlusion frame): rotation {:?}°, translation {:?} mm; load point {:?}",
            e.rotation.scaled_axis().map(f64::to_degrees).as_slice(),
            e.translation.vector.as_slice(),
            (pair.truth.true_upper_to_occlusion * occ.load_point).coords.as_slice()
        );
        for (i, s) in occ.starts.iter().enumerate() {
            println!(
                "  start {i} shift {:?}: steps {} converged {} load height {:.4}",
                s.shift_mm, s.steps, s.converged, s.load_height_mm
            );
        }
        for r in &occ.stability.runs {
            println!(
                "  perturbation {:?} {:?}: back within {:.4} mm {:.4}° in {} steps",
                r.perturbation.translation_mm,
                r.perturbation.rotation_deg,
                r.max_displacement_mm,
                r.angle_deg,
                r.steps
            );
        }
    }
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/dental/artisynth_badin_casts");
    let (up, lo) = (dir.join("upperteeth_mm_derived.stl"), dir.join("lowerteeth_mm_derived.stl"));
    if !up.exists() || !lo.exists() {
        println!("casts: skipped ({} absent)", dir.display());
        return;
    }
    let (Ok(u), Ok(l)) = (jawcad_meshio::read_mesh(&up), jawcad_meshio::read_mesh(&lo)) else {
        println!("casts: could not be read");
        return;
    };
    match occlude(&u, &l, &opts) {
        Ok(occ) => {
            let moved =
                (occ.transform.translation.vector.norm(), occ.transform.rotation.angle().to_degrees());
            println!(
                "casts ({} + {} vertices): {:.3} s; moved {:.3} mm {:.3}°; max penetration {:.5} mm; contact area {:.2} / {:.2} mm²; \
                 contacts {}; steps {} / {}; start {}; stable {} ({:.4} mm {:.4}°); reversed {:?}",
                u.n_vertices(),
                l.n_vertices(),
                occ.wall_time_s,
                moved.0,
                moved.1,
                occ.max_penetration_mm,
                occ.contact_area_upper_mm2,
                occ.contact_area_lower_mm2,
                occ.contact_points.len(),
                occ.settling_steps,
                occ.total_steps,
                occ.chosen_start,
                occ.stability.stable,
                occ.stability.max_displacement_mm,
                occ.stability.max_angle_deg,
                occ.reversed
            );
            println!("  stages: {:?}", occ.stage_times);
            println!(
                "  refinement: {:?}",
                occ.refinement.map(|r| (r.start_area_mm2, r.area_mm2, r.rounds, r.evaluations))
            );
            for (i, s) in occ.starts.iter().enumerate() {
                println!(
                    "  start {i} shift {:?}: steps {} converged {} load height {:.4} area {:.3}",
                    s.shift_mm, s.steps, s.converged, s.load_height_mm, s.contact_area_mm2
                );
            }
            for r in &occ.stability.runs {
                println!(
                    "  perturbation {:?} {:?}: back within {:.4} mm {:.4}° in {} steps, load height {:.4}",
                    r.perturbation.translation_mm,
                    r.perturbation.rotation_deg,
                    r.max_displacement_mm,
                    r.angle_deg,
                    r.steps,
                    r.load_height_mm
                );
            }
        }
        Err(e) => println!("casts: {e}"),
    }
}
