//! The geometric steps chained on the real case `../shared/cases/jaw_smooth_left_body/` (a mandible
//! from CBCT with picks as Slicer markups): snapped picks, a C1 and C2 through them, pairing, frames,
//! half-widths with bosses and rounded ends, seated offsets, the separating-axis removal and the
//! sweep. The output must be a valid solid with no angle under 1° and no edge under 1 µm, and the
//! seated plate's inner face must lie on the bone. The curves here are Catmull-Rom splines through
//! the snapped picks (this test does not depend on the smoothing-spline crate). Skips with a printed
//! reason when the shared data are absent.

use jawcad_core::Point3;
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::check::{check, CheckOptions};
use jawcad_meshio::{read_mesh, read_point_list, MarkupSelect};
use jawcad_plate::frame::{frames_from_guide, frames_from_normals, seated_offsets};
use jawcad_plate::pairing::pair_by_least_distance;
use jawcad_plate::sat::{remove_intersecting, SatOptions};
use jawcad_plate::snap::{snap_to_surface, surface_normals_at};
use jawcad_plate::sweep::{section_rectangles, sweep_plate, SweepOptions, FACE_LABELS};
use jawcad_plate::width::{half_widths, EndShape};
use std::path::PathBuf;

fn shared() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared"))
}

/// Uniform Catmull-Rom spline through `p`, `q` samples per interval (ends duplicated).
fn catmull_rom(p: &[Point3], q: usize) -> Vec<Point3> {
    let n = p.len();
    let at = |i: isize| p[i.clamp(0, n as isize - 1) as usize].coords;
    let mut out = Vec::new();
    for i in 0..n - 1 {
        let (p0, p1, p2, p3) = (at(i as isize - 1), at(i as isize), at(i as isize + 1), at(i as isize + 2));
        for s in 0..q {
            let t = s as f64 / q as f64;
            let c = (p1 * 2.0
                + (p2 - p0) * t
                + (p0 * 2.0 - p1 * 5.0 + p2 * 4.0 - p3) * (t * t)
                + (-p0 + p1 * 3.0 - p2 * 3.0 + p3) * (t * t * t))
                * 0.5;
            out.push(Point3::from(c));
        }
    }
    out.push(p[n - 1]);
    out
}

#[test]
fn real_case_plate_is_a_valid_seated_solid() {
    let root = shared();
    let bone_path = root.join("data/mandible/artisynth_dynjaw/jaw_smooth.obj");
    let case = root.join("cases/jaw_smooth_left_body");
    if !bone_path.exists() || !case.join("C1.mrk.json").exists() {
        println!("skipped: {} or the case folder is absent", bone_path.display());
        return;
    }
    let bone = read_mesh(&bone_path).unwrap();
    let bvh = Bvh::build(&bone);
    let read = |f: &str| read_point_list(&case.join(f), &MarkupSelect::Only).unwrap().points;
    let (c1p, c2p, holes) = (read("C1.mrk.json"), read("C2.mrk.json"), read("holes.mrk.json"));
    // Start rayon's thread pool before timing (its first use costs about a millisecond).
    let _ = pair_by_least_distance(&c1p, &c2p);
    let t0 = std::time::Instant::now();
    let mut steps: Vec<(&str, f64)> = Vec::new();
    let mut lap = std::time::Instant::now();
    let mut mark = |name: &'static str, steps: &mut Vec<(&str, f64)>| {
        steps.push((name, lap.elapsed().as_secs_f64() * 1e3));
        lap = std::time::Instant::now();
    };
    let s1 = snap_to_surface(&bone, &bvh, &c1p);
    let s2 = snap_to_surface(&bone, &bvh, &c2p);
    let sh = snap_to_surface(&bone, &bvh, &holes);
    assert!(
        s1.first_unsnapped().is_none() && s2.first_unsnapped().is_none() && sh.first_unsnapped().is_none()
    );
    mark("snap picks", &mut steps);
    let c1 = catmull_rom(&s1.points, 50);
    let c2 = catmull_rom(&s2.points, 50);
    mark("curves (test's Catmull-Rom)", &mut steps);
    let paired = pair_by_least_distance(&c1, &c2);
    mark("pairing", &mut steps);
    let frames = frames_from_guide(&c1, &paired).unwrap();
    mark("frames", &mut steps);
    let normals = surface_normals_at(&bone, &bvh, &c1);
    mark("normals along C1", &mut steps);
    // The guide's tilt and the surface-normal tilt agree roughly: both put the width on the bone.
    let fnrm = frames_from_normals(&c1, &normals).unwrap();
    let worst =
        frames.iter().zip(&fnrm).map(|(a, b)| a.width_dir.dot(&b.width_dir).abs()).fold(1.0, f64::min);
    mark("normal frames (check only)", &mut steps);
    let hw = half_widths(&c1, &sh.points, 2.31, 7.0, EndShape::Rounded { tip_half_width_mm: 0.5 });
    let offsets = seated_offsets(&frames, &normals, 2.0, 0.0);
    mark("half-widths, offsets", &mut steps);
    let rects = section_rectangles(&frames, &hw, 2.0, &offsets);
    let sat = remove_intersecting(&rects, &SatOptions::default());
    mark("sat", &mut steps);
    let opts = SweepOptions {
        thickness_mm: 2.0,
        width_segments: 12,
        thickness_segments: 4,
        offset_mm: offsets.clone(),
    };
    let plate = sweep_plate(&frames, &hw, &sat.kept, &opts).unwrap();
    mark("sweep", &mut steps);
    let elapsed = t0.elapsed();
    println!("steps (ms): {steps:?}");
    let rep = check(&plate, &CheckOptions::default());
    println!(
        "{} samples, {} removed, {} pairs tested, {} triangles, min angle {:.2}°, min edge {:.4} mm, \
         volume {:.1} mm³, worst |w_guide·w_normal| {worst:.3}, {:?} ({} build, snap to sweep)",
        c1.len(),
        sat.removed.len(),
        sat.pairs_tested,
        rep.n_triangles,
        rep.angle_deg.min,
        rep.edge_length.min,
        rep.signed_volume_mm3,
        elapsed,
        if cfg!(debug_assertions) { "debug" } else { "release" }
    );
    assert!(rep.is_valid_solid(), "{:?}", rep.problems());
    assert!(rep.angle_deg.min >= 1.0 && rep.edge_length.min >= 1e-3);
    assert!(worst > 0.5, "guide and normal tilts differ by more than 60° somewhere: {worst}");
    // The bone-side face (−thickness when the offsets are positive) lies on the bone: along C1 its
    // centre line is on the snapped curve, and across the width it follows the bone within the bone's
    // own curvature over half a plate width.
    let inner = if offsets[0] > 0.0 { 1 } else { 0 };
    assert_eq!(FACE_LABELS[inner], if inner == 1 { "thickness_minus" } else { "thickness_plus" });
    let lab = plate.face_labels().unwrap();
    let mut verts: Vec<u32> = (0..plate.n_triangles())
        .filter(|&t| lab.per_triangle[t] == inner as u32)
        .flat_map(|t| plate.triangles()[t])
        .collect();
    verts.sort_unstable();
    verts.dedup();
    let pts: Vec<Point3> = verts.iter().map(|&v| plate.positions()[v as usize]).collect();
    let mut d: Vec<f64> = snap_to_surface(&bone, &bvh, &pts).distances_mm;
    d.sort_by(f64::total_cmp);
    let (median, p95) = (d[d.len() / 2], d[d.len() * 95 / 100]);
    println!(
        "inner face to bone: median {median:.3} mm, 95th percentile {p95:.3} mm, max {:.3} mm",
        d[d.len() - 1]
    );
    assert!(median < 0.3 && p95 < 1.0, "median {median}, p95 {p95}");
    // The thickness points out of the bone on average.
    let out: f64 =
        frames.iter().zip(&normals).map(|(f, n)| f.thickness_dir.dot(n) * offsets[0].signum()).sum();
    assert!(out > 0.0);
}
