//! Bases grown onto scan-like phantom arches and onto the shared plaster casts: the finished model
//! must be a valid solid by `jawcad mesh check` (closed, edge- and vertex-manifold, outward, no
//! self-intersections, checked with exact predicates), and the outline must have the profile's
//! angles and heel-cut length (measured on the polygon, against the definitions in `base.rs`).

use jawcad_core::{Point3, Vector3};
use jawcad_dental::base::{build_base, BaseOptions, BaseProfile, BaseStyle};
use jawcad_dental::occlusal_plane::{occlusal_frame, CrownSide, OcclusalPlaneOptions};
use jawcad_dental::{ArchFrame, DentalError, Jaw};
use jawcad_mesh::check::{check, CheckOptions};
use jawcad_mesh::selfintersect::{self_intersections, SelfIntersectOptions};
use jawcad_mesh::TriMesh;
use jawcad_phantom::arch_scan::{scan_surface, ScanOptions};
use jawcad_phantom::arches::{arches, ArchOptions};
use std::path::PathBuf;

/// The scan-like surface of a phantom arch in the occlusal frame (the upper at its true bite).
fn phantom_scan(jaw: Jaw) -> TriMesh {
    let pair = arches(&ArchOptions { crown_subdivisions: 2, ..ArchOptions::default() }).unwrap();
    let (mut arch, pj) = match jaw {
        Jaw::Lower => (pair.lower, jawcad_phantom::arches::Jaw::Lower),
        Jaw::Upper => (pair.upper, jawcad_phantom::arches::Jaw::Upper),
    };
    if jaw == Jaw::Upper {
        arch.transform(&pair.truth.true_upper_to_occlusion);
    }
    scan_surface(&arch, pj, &ScanOptions { pitch_mm: 0.6 }).unwrap()
}

/// The trim height (crown-up frame): through the lower part of the scan's open bottom, which lies
/// between 5.5 and 8.5 mm below the occlusal plane, so that the base joins a boundary that is partly
/// the cut and partly the scan's own edge.
const PHANTOM_TRIM_MM: f64 = -7.0;

fn assert_valid_solid(m: &TriMesh, what: &str) {
    let r = check(m, &CheckOptions::default());
    assert!(r.is_valid_solid(), "{what}: {:?}", r.problems());
    assert!(r.closed && r.edge_manifold && r.vertex_manifold && r.outward == Some(true), "{what}");
    let si = self_intersections(m, &SelfIntersectOptions::default());
    assert_eq!(si.count, 0, "{what}: self-intersections {:?}", si.first_pairs);
    assert_eq!(r.components, 1, "{what}: one piece");
}

/// Angle (degrees, 0–180) between two 2-D directions taken as lines.
fn line_angle(a: [f64; 2], b: [f64; 2]) -> f64 {
    let c = (a[0] * b[0] + a[1] * b[1]) / (a[0].hypot(a[1]) * b[0].hypot(b[1]));
    c.abs().clamp(0.0, 1.0).acos().to_degrees()
}

#[test]
fn tweed_and_gna_bases_on_the_phantom_lower_scan_are_valid_solids() {
    let scan = phantom_scan(Jaw::Lower);
    let frame = ArchFrame::identity(Jaw::Lower);
    let h = PHANTOM_TRIM_MM;
    // (Tweed Modified is built in the tests below.)
    for profile in [BaseProfile::tweed_original(Jaw::Lower), BaseProfile::gna(Jaw::Lower)] {
        let mut o = BaseOptions::new(profile.clone());
        o.trim.height_mm = h;
        // The GNA base with a 5° wall draft.
        o.draft_deg = if profile.style == BaseStyle::Gna { 5.0 } else { 0.0 };
        let (model, rep) =
            build_base(&scan, &frame, &o).unwrap_or_else(|e| panic!("{:?}: {e}", profile.style));
        assert_valid_solid(&model, &format!("{:?}", profile.style));
        assert!(rep.check.problems.is_empty());
        assert!(rep.blend.relax.converged, "{:?}", rep.blend.relax);
        // The tongue space of the horseshoe gets a floor.
        assert!(rep.floor.pockets >= 1 && rep.floor.area_mm2 > 100.0, "{:?}", rep.floor);
        // Bottom: base_height below the rim at its thinnest point; a GNA bottom falls tan 12° per mm
        // posteriorly.
        let zmin = model.positions().iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
        let rim = rep.trim.plane_height_mm - o.blend_drop_mm;
        let draft = o.base_height_mm * o.draft_deg.to_radians().tan();
        let depth_span =
            (rep.outline.basal_length_mm + 2.0 * draft) * profile.occlusal_tilt_deg.to_radians().tan();
        assert!((zmin - (rim - o.base_height_mm - depth_span)).abs() < 1e-9, "{zmin}");
        // With draft, every bottom vertex lies outside the rim outline by at least the draft offset
        // (exactly it along a facet, more at a mitred corner).
        let c = &rep.outline.rim_occlusal_xy_mm;
        let bottom_z = |y: f64| {
            rim - o.base_height_mm
                - (y - (c.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min) - draft))
                    * profile.occlusal_tilt_deg.to_radians().tan()
        };
        let mut interior = 0;
        for p in model.positions().iter().filter(|p| (p.z - bottom_z(p.y)).abs() < 1e-9) {
            let d = (0..c.len())
                .map(|k| {
                    let (a, b) = (c[k], c[(k + 1) % c.len()]);
                    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
                    ((p.x - a[0]) * ey - (p.y - a[1]) * ex) / ex.hypot(ey)
                })
                .fold(f64::NEG_INFINITY, f64::max);
            if d < -1.0 {
                interior += 1; // the bottom's centre vertex
                continue;
            }
            assert!(
                d >= draft - 1e-9 && d <= 2.0 * draft + 1e-9,
                "bottom vertex {p:?} is {d} mm out (draft {draft})"
            );
        }
        assert_eq!(interior, 1);
        // The model keeps the scan above the trim plane.
        let top = model.positions().iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max);
        let scan_top = scan.positions().iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(top, scan_top);
    }
}

#[test]
fn upper_outline_has_the_profile_angles_and_heel_cut() {
    let scan = phantom_scan(Jaw::Upper);
    let frame = ArchFrame::identity(Jaw::Upper);
    let h = PHANTOM_TRIM_MM;
    let profile = BaseProfile::tweed_modified(Jaw::Upper);
    let mut o = BaseOptions::new(profile.clone());
    o.trim.height_mm = h;
    let (model, rep) = build_base(&scan, &frame, &o).unwrap();
    assert_valid_solid(&model, "upper Tweed Modified");
    // The upper model's base lies above the crowns (occlusal frame, crowns point to −z).
    let zmax = model.positions().iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max);
    assert!((zmax - (-h + o.blend_drop_mm + o.base_height_mm)).abs() < 0.06, "{zmax}");
    // Outline: heel ⟂ midline, side walls at θ1 to the heel, anterior facets at θ0 to the midline
    // meeting on it, heel-corner cuts at θ2 to the heel and sL long.
    let c = &rep.outline.rim_occlusal_xy_mm;
    let n = c.len();
    assert_eq!(n, 7, "pointed upper outline: heel, 2 cuts, 2 walls, 2 facets: {c:?}");
    let mut found = [0usize; 4];
    let ymid = c.iter().map(|p| p[1]).sum::<f64>() / n as f64;
    for i in 0..n {
        let (p, q) = (c[i], c[(i + 1) % n]);
        let d = [q[0] - p[0], q[1] - p[1]];
        let len = d[0].hypot(d[1]);
        let to_heel = line_angle(d, [1.0, 0.0]);
        let to_mid = line_angle(d, [0.0, 1.0]);
        if to_heel < 1e-6 && p[1] > 0.0 {
            found[0] += 1;
        } else if (to_heel - profile.theta1_deg).abs() < 1e-6 {
            found[1] += 1;
        } else if (to_mid - profile.theta0_deg).abs() < 1e-6 && p[1] + q[1] < 2.0 * ymid {
            found[2] += 1;
        } else if (to_heel - profile.theta2_deg).abs() < 1e-6 && p[1] + q[1] > 2.0 * ymid {
            assert!((len - profile.sl_mm).abs() < 1e-6, "heel cut {len} mm");
            found[3] += 1;
        }
    }
    assert_eq!(found, [1, 2, 2, 2], "{c:?}");
    // The facets meet on the midline at the front (the most anterior corner has x = 0).
    let front = c.iter().copied().fold([0.0, f64::INFINITY], |a, p| if p[1] < a[1] { p } else { a });
    assert!(front[0].abs() < 1e-6, "{front:?}");
    // Basal width and length are the outline's extents.
    let w = c.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max)
        - c.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
    assert!((w - rep.outline.basal_width_mm).abs() < 1e-9);
    assert_eq!(rep.profile.style, BaseStyle::TweedModified);
}

fn cast_dir() -> Option<PathBuf> {
    let d = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/dental/artisynth_badin_casts"
    ));
    if d.join("upperteeth_mm_derived.stl").exists() && d.join("lowerteeth_mm_derived.stl").exists() {
        Some(d)
    } else {
        None
    }
}

#[test]
fn bases_on_the_shared_plaster_casts_pass_the_mesh_check() {
    let Some(dir) = cast_dir() else {
        println!("skipped: the shared casts are not under ../shared/data/dental/artisynth_badin_casts");
        return;
    };
    let upper = jawcad_meshio::read_mesh(&dir.join("upperteeth_mm_derived.stl")).unwrap();
    let lower = jawcad_meshio::read_mesh(&dir.join("lowerteeth_mm_derived.stl")).unwrap();
    let centroid = |m: &TriMesh| {
        let s: Vector3 = m.positions().iter().map(|p| p.coords).sum();
        Point3::from(s / m.n_vertices() as f64)
    };
    let (cu, cl) = (centroid(&upper), centroid(&lower));
    // Trim depths below the occlusal plane: 20 mm keeps the upper palate, 14 mm the lower's
    // lingual gingiva (the casts reach 32 and 35 mm from the plane to their plaster bases).
    for (mesh, jaw, toward, depth) in [(&upper, Jaw::Upper, cl, 20.0), (&lower, Jaw::Lower, cu, 14.0)] {
        let est = occlusal_frame(
            mesh,
            jaw,
            &OcclusalPlaneOptions { crown_side: CrownSide::Toward(toward), ..Default::default() },
        )
        .unwrap();
        let profiles = match jaw {
            Jaw::Upper => [BaseProfile::tweed_original(jaw)],
            Jaw::Lower => [BaseProfile::gna(jaw)],
        };
        for profile in profiles {
            let mut o = BaseOptions::new(profile.clone());
            o.trim.height_mm = -depth;
            let t0 = std::time::Instant::now();
            let (model, rep) = build_base(mesh, &est.frame, &o)
                .unwrap_or_else(|e| panic!("{jaw:?} {:?}: {e}", profile.style));
            println!(
                "{jaw:?} {:?}: {:.0} ms, {} triangles, blend {} rows, {} iterations, residual {:.2e} mm, floor {:?}, basal {:.1} × {:.1} mm",
                profile.style,
                t0.elapsed().as_secs_f64() * 1e3,
                rep.triangles,
                rep.blend.rows,
                rep.blend.relax.iterations,
                rep.blend.relax.residual_motion_mm,
                rep.floor,
                rep.outline.basal_width_mm,
                rep.outline.basal_length_mm
            );
            assert_valid_solid(&model, &format!("{jaw:?} cast {:?}", profile.style));
        }
    }
}

#[test]
fn an_inward_scan_gets_an_outward_model() {
    // The same phantom scan with every triangle reversed: the builder follows the scan's own
    // orientation and flips the finished model to face outward.
    let scan = phantom_scan(Jaw::Lower);
    let flipped: Vec<[u32; 3]> = scan.triangles().iter().map(|t| [t[0], t[2], t[1]]).collect();
    let inward = TriMesh::new(scan.positions().to_vec(), flipped).unwrap();
    // Trimmed below the whole scan (its bottom is at −8.5 mm): the base joins the scan's own edge.
    let mut o = BaseOptions::new(BaseProfile::tweed_modified(Jaw::Lower));
    o.trim.height_mm = -9.5;
    let (model, rep) = build_base(&inward, &ArchFrame::identity(Jaw::Lower), &o).unwrap();
    assert_eq!(rep.trim.triangles_split, 0);
    assert!(rep.flipped_to_outward);
    assert_valid_solid(&model, "inward scan");
    // A profile for the other jaw is refused.
    let o = BaseOptions::new(BaseProfile::tweed_modified(Jaw::Upper));
    assert!(matches!(
        build_base(&scan, &ArchFrame::identity(Jaw::Lower), &o),
        Err(DentalError::BadInput { .. })
    ));
    // A plane through the crowns above the gingiva splits the arch into separate outlines.
    let mut o = BaseOptions::new(BaseProfile::tweed_modified(Jaw::Lower));
    o.trim.height_mm = -3.0;
    match build_base(&scan, &ArchFrame::identity(Jaw::Lower), &o) {
        Err(DentalError::Trim { reason, .. }) => {
            assert!(reason.contains("separate") || reason.contains("open boundary"), "{reason}")
        }
        other => panic!("{:?}", other.map(|r| r.1)),
    }
}

#[test]
fn the_model_does_not_depend_on_the_thread_count() {
    let scan = phantom_scan(Jaw::Upper);
    let mut o = BaseOptions::new(BaseProfile::gna(Jaw::Upper));
    o.trim.height_mm = PHANTOM_TRIM_MM;
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| build_base(&scan, &ArchFrame::identity(Jaw::Upper), &o).unwrap())
    };
    let (a, ra) = run(1);
    let (b, rb) = run(3);
    assert_eq!(a.triangles(), b.triangles());
    assert!(a.positions().iter().zip(b.positions()).all(|(p, q)| p
        .coords
        .iter()
        .zip(q.coords.iter())
        .all(|(x, y)| x.to_bits() == y.to_bits())));
    assert_eq!(ra, rb);
}
