//! End-to-end plate designs on the phantom and on the shared real case, checked as issue 3 item 4 asks:
//! closed, manifold, outward, no self-intersections, no angle under 1° or edge under 1 µm, genus = holes,
//! and every hole measured back from the output (shaft and countersink diameters, axis) with exact
//! inside/outside queries.

use jawcad_core::{Point3, Vector3};
use jawcad_mesh::check::{check, CheckOptions};
use jawcad_mesh::winding::WindingNumber;
use jawcad_mesh::TriMesh;
use jawcad_plate::case::{self, CaseOverrides, Placement, PlateParams, PointSource};
use jawcad_plate::design::{design_plate, Bone, HoleReport, Picks, PlateDesign, BONE_MARGIN_MM};
use jawcad_plate::report::read_inputs;
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn shared_case() -> Option<PathBuf> {
    let p = repo().join("../shared/cases/jaw_smooth_left_body");
    if p.join("C1.mrk.json").exists()
        && repo().join("../shared/data/mandible/artisynth_dynjaw/jaw_smooth.obj").exists()
    {
        Some(p)
    } else {
        eprintln!("skipping: ../shared/cases/jaw_smooth_left_body or its bone mesh is absent");
        None
    }
}

/// Radius (from the axis) at which a ray from the axis, at depth `depth` below the outer-face centre,
/// enters the plate's material; bisection on exact inside/outside queries.
fn hole_radius(w: &WindingNumber, h: &HoleReport, depth: f64, angle: f64, r_max: f64) -> Option<f64> {
    let a = h.axis;
    let u = if a.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let u = (u - a * a.dot(&u)).normalize();
    let v = a.cross(&u);
    let dir = u * angle.cos() + v * angle.sin();
    let c = h.centre - a * depth;
    let at = |r: f64| w.is_inside(&(c + dir * r));
    if at(0.0) || !at(r_max) {
        return None;
    }
    let (mut lo, mut hi) = (0.0, r_max);
    for _ in 0..40 {
        let m = 0.5 * (lo + hi);
        if at(m) {
            hi = m;
        } else {
            lo = m;
        }
    }
    Some(0.5 * (lo + hi))
}

/// Where the material starts around the axis at `depth`: the 12 boundary points, their mean
/// distance from the axis and their centroid.
fn ring(w: &WindingNumber, h: &HoleReport, depth: f64, r_max: f64) -> (f64, Point3) {
    let a = h.axis;
    let u = if a.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let u = (u - a * a.dot(&u)).normalize();
    let v = a.cross(&u);
    let mut sum_r = 0.0;
    let mut c = Vector3::zeros();
    for k in 0..12 {
        let ang = k as f64 * std::f64::consts::TAU / 12.0;
        let r = hole_radius(w, h, depth, ang, r_max)
            .unwrap_or_else(|| panic!("hole {}: no material within {r_max} mm at depth {depth}", h.index));
        sum_r += r;
        c += (h.centre - a * depth + (u * ang.cos() + v * ang.sin()) * r).coords;
    }
    (sum_r / 12.0, Point3::from(c / 12.0))
}

/// The solid-validity and hole checks of issue 3 item 4 on a designed plate.
fn assert_valid_plate(d: &PlateDesign, params: &PlateParams) {
    let r = check(&d.mesh, &CheckOptions::default());
    assert!(r.is_valid_solid(), "plate is not a valid solid: {:?}", r.problems());
    assert_eq!(r.components, 1);
    assert_eq!(r.genus, Some(d.summary.holes.len() as u32), "one through hole per screw");
    if r.angle_deg.min < 1.0 {
        // Say where the worst triangle is, relative to the holes.
        let (mut worst, mut wt) = (f64::INFINITY, 0);
        for t in 0..d.mesh.n_triangles() {
            let p = d.mesh.triangle(t);
            for k in 0..3 {
                let (a, b, c) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
                let ang = (b - a).angle(&(c - a)).to_degrees();
                if ang < worst {
                    worst = ang;
                    wt = t;
                }
            }
        }
        let p = d.mesh.triangle(wt);
        let near = d
            .summary
            .holes
            .iter()
            .map(|h| (h.index, (h.centre - p[0]).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        panic!("min angle {worst}° at triangle {wt} {:?}; nearest hole {:?}", p, near);
    }
    assert!(r.edge_length.min >= 1e-3, "min edge {} mm", r.edge_length.min);
    let w = WindingNumber::new(&d.mesh);
    let cs = &params.countersink;
    // Cone of angle β from φ at depth h up to Ø at the top: at depth z (between h − h_c and h) its
    // radius is φ/2 + (h − z) tan(β/2).
    let tan = (cs.head_angle_deg.to_radians() / 2.0).tan();
    for h in &d.summary.holes {
        assert!((h.axis.norm() - 1.0).abs() < 1e-9);
        // Shaft, below the countersink.
        let z_shaft = cs.head_height_mm + 0.5 * (params.thickness_mm - cs.head_height_mm);
        let (r_shaft, c_shaft) = ring(&w, h, z_shaft, cs.shaft_diameter_mm / 2.0 + 0.6);
        assert!(
            (2.0 * r_shaft - cs.shaft_diameter_mm).abs() < 0.03,
            "hole {}: shaft Ø {:.4} mm",
            h.index,
            2.0 * r_shaft
        );
        // Countersink, half way up the head.
        let z_head = 0.5 * cs.head_height_mm;
        let want = cs.shaft_diameter_mm + 2.0 * (cs.head_height_mm - z_head) * tan;
        let want = want.min(cs.head_diameter_mm);
        let (r_head, c_head) = ring(&w, h, z_head, want / 2.0 + 0.6);
        assert!(
            (2.0 * r_head - want).abs() < 0.03,
            "hole {}: countersink Ø {:.4} mm at depth {z_head}, expected {want:.4}",
            h.index,
            2.0 * r_head
        );
        // Axis: the centres of the two rings lie on the reported axis.
        let measured = (c_head - c_shaft).normalize();
        let angle = measured.dot(&h.axis).clamp(-1.0, 1.0).acos().to_degrees();
        assert!(angle < 1.0, "hole {}: measured axis {angle:.3}° off the reported one", h.index);
    }
}

/// The shipped phantom case on the phantom mandible: (whole bone mesh, picks, parameters).
fn phantom_case() -> (TriMesh, Picks, PlateParams) {
    let ph = jawcad_phantom::mandible::mandible(&Default::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    jawcad_meshio::write_mesh(&dir.path().join("mandible.stl"), &ph.mesh, &Default::default()).unwrap();
    let case_path = dir.path().join("case.toml");
    std::fs::copy(repo().join("cases/phantom_left_body/case.toml"), &case_path).unwrap();
    let resolved =
        case::from_overrides(Some(case::load_case(&case_path).unwrap()), &CaseOverrides::default()).unwrap();
    let inp = read_inputs(&resolved).unwrap();
    (ph.mesh, inp.picks, resolved.params)
}

fn crop(mesh: &TriMesh, p: &Picks) -> Bone {
    let mut lists: Vec<&[Point3]> = vec![&p.c1];
    if let Some(c2) = &p.c2 {
        lists.push(c2);
    }
    lists.extend(p.holes.iter().map(std::slice::from_ref));
    Bone::around(mesh, &lists, BONE_MARGIN_MM).unwrap()
}

fn stl(m: &TriMesh) -> Vec<u8> {
    let mut b = Vec::new();
    jawcad_meshio::write_mesh_to(&mut b, m, jawcad_meshio::MeshFormat::StlBinary, None).unwrap();
    b
}

#[test]
fn phantom_plate_is_a_valid_solid_with_measured_holes() {
    let (mesh, picks, params) = phantom_case();
    let d = design_plate(&crop(&mesh, &picks), &picks, &params).unwrap();
    assert_eq!(d.summary.holes.len(), 10, "8 picked holes and the paper's two end holes");
    assert_eq!(d.summary.holes.iter().filter(|h| h.origin == "end").count(), 2);
    assert_valid_plate(&d, &params);
    // Seated with zero clearance: the inner face lies on the bone, nothing sinks into it.
    let g = &d.summary.checks.inner_face_gap;
    assert!(g.min_mm > -0.1 && g.mean_mm < 0.5, "inner-face gap {g:?}");
}

#[test]
fn cropped_bone_gives_the_same_plate_as_the_whole_bone() {
    let (mesh, picks, params) = phantom_case();
    let a = design_plate(&crop(&mesh, &picks), &picks, &params).unwrap();
    let b = design_plate(&Bone::new(mesh).unwrap(), &picks, &params).unwrap();
    assert!(stl(&a.mesh) == stl(&b.mesh), "cropping the bone changed the plate");
    assert_eq!(a.gap_mm, b.gap_mm);
}

#[test]
fn same_plate_for_one_and_two_threads() {
    let (mesh, picks, params) = phantom_case();
    let bone = crop(&mesh, &picks);
    let run = |n: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
        pool.install(|| stl(&design_plate(&bone, &picks, &params).unwrap().mesh))
    };
    assert!(run(1) == run(2), "the plate depends on the thread count");
}

#[test]
fn centered_placement_is_half_buried_as_in_the_paper() {
    let (mesh, picks, mut params) = phantom_case();
    params.placement = Placement::Centered;
    let d = design_plate(&crop(&mesh, &picks), &picks, &params).unwrap();
    assert_valid_plate(&d, &params);
    // The mid-surface follows C1 on the bone, so the plate reaches about t/2 into it.
    let deepest = d.summary.checks.all_vertices_gap.min_mm;
    assert!((deepest + params.thickness_mm / 2.0).abs() < 0.5, "deepest point {deepest} mm");
}

#[test]
fn seated_clearance_lifts_the_inner_face() {
    let (mesh, picks, mut params) = phantom_case();
    params.clearance_mm = 0.5;
    let d = design_plate(&crop(&mesh, &picks), &picks, &params).unwrap();
    assert_valid_plate(&d, &params);
    let g = &d.summary.checks.inner_face_gap;
    assert!(g.min_mm > 0.4, "inner face only {:.3} mm off the bone", g.min_mm);
}

#[test]
fn c2_free_mode_tilts_with_the_bone_normal() {
    let (mesh, mut picks, params) = phantom_case();
    picks.c2 = None;
    let d = design_plate(&crop(&mesh, &picks), &picks, &params).unwrap();
    assert_valid_plate(&d, &params);
    assert!(d.summary.c2_smoothing.is_none());
}

#[test]
fn shared_case_plate_is_a_valid_solid_with_measured_holes() {
    let Some(dir) = shared_case() else { return };
    let bone = repo().join("../shared/data/mandible/artisynth_dynjaw/jaw_smooth.obj");
    let o = CaseOverrides {
        bone: Some(bone),
        c1: Some(PointSource::file(dir.join("C1.mrk.json"))),
        c2: Some(PointSource::file(dir.join("C2.mrk.json"))),
        holes: Some(PointSource::file(dir.join("holes.mrk.json"))),
        width_mm: Some(4.62),
        thickness_mm: Some(2.0),
        hole_diameter_mm: Some(2.4),
        boss_diameter_mm: Some(7.0),
        head_diameter_mm: Some(4.2),
        head_height_mm: Some(1.0),
        head_angle_deg: Some(90.0),
        ..Default::default()
    };
    let resolved = case::from_overrides(None, &o).unwrap();
    let inp = read_inputs(&resolved).unwrap();
    let d = design_plate(&inp.bone, &inp.picks, &resolved.params).unwrap();
    // The first and last picked holes lie at the ends of C1 (the paper's h1 and hn): no extra end holes.
    assert_eq!(d.summary.holes.len(), 6);
    assert_valid_plate(&d, &resolved.params);
    let g = &d.summary.checks.inner_face_gap;
    assert!(g.min_mm > -0.1, "inner-face gap {g:?}");
}
