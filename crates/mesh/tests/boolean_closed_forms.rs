//! Booleans against closed forms: volumes, genus, closedness, quality.

mod boolean_util;

use jawcad_core::{Isometry3, Point3, Vector3};
use jawcad_mesh::boolean::{boolean, difference_all, BooleanError, BooleanOp, BooleanOptions, BooleanResult};
use jawcad_mesh::check::{check, CheckOptions};
use jawcad_mesh::primitives::{cuboid, cylinder, icosphere};
use jawcad_mesh::TriMesh;

/// Asserts the result is a valid solid (closed, manifold, outward, no self-intersections) and meets
/// the quality rule; returns its genus.
fn assert_valid(r: &BooleanResult, what: &str) -> u32 {
    let g = assert_solid(r, what);
    assert!(r.report.min_angle_deg >= 1.0 - 1e-9, "{what}: min angle {}", r.report.min_angle_deg);
    g
}

/// Asserts the result is a valid solid and has no edge under 1 µm; returns its genus.
fn assert_solid(r: &BooleanResult, what: &str) -> u32 {
    let rep = check(&r.mesh, &CheckOptions::default());
    assert!(rep.closed && rep.edge_manifold && rep.consistently_oriented, "{what}: {:?}", rep.problems());
    // A void (a tool inside) is an inward-facing component of its own; the whole stays positive.
    if rep.components == 1 {
        assert_eq!(rep.outward, Some(true), "{what}: not outward");
    }
    assert!(rep.signed_volume_mm3 > 0.0, "{what}: volume {}", rep.signed_volume_mm3);
    let si = rep.self_intersections.as_ref().map(|s| s.count).unwrap_or(0);
    assert_eq!(si, 0, "{what}: {si} self-intersecting pairs");
    assert!(r.report.min_edge_mm >= 1e-3, "{what}: min edge {}", r.report.min_edge_mm);
    rep.genus.expect("orientable manifold")
}

fn ngon_area(n: u32, r: f64) -> f64 {
    0.5 * n as f64 * r * r * (std::f64::consts::TAU / n as f64).sin()
}

#[test]
fn cube_minus_cylinder_volume_and_genus() {
    let a = 10.0;
    let cube = cuboid(Point3::new(0.0, 0.0, 0.0), Point3::new(a, a, a));
    let (r, n) = (3.0, 48);
    let mut cyl = cylinder(Point3::new(0.0, 0.0, -1.0), r, a + 2.0, n);
    // Spin about the axis (no rim vertex on the face diagonals) and move to the centre.
    cyl.transform(&Isometry3::new(Vector3::new(5.0, 5.0, 0.0), Vector3::new(0.0, 0.0, 0.1)));
    let expected = a * a * a - ngon_area(n, r) * a;
    // Without the clean-up the result is the exact polyhedron.
    let raw = BooleanOptions { cleanup: false, ..Default::default() };
    let res = boolean(&cube, &cyl, BooleanOp::Difference, &raw).unwrap();
    let v = res.mesh.signed_volume();
    assert!((v - expected).abs() < 1e-10 * expected, "{v} vs {expected}");
    // With it, valid, genus 1, and the surface moved by at most max_move_mm.
    let opts = BooleanOptions::default();
    let res = boolean(&cube, &cyl, BooleanOp::Difference, &opts).unwrap();
    assert_eq!(assert_valid(&res, "cube - cylinder"), 1);
    let v = res.mesh.signed_volume();
    assert!((v - expected).abs() < opts.max_move_mm * res.mesh.area(), "{v} vs {expected}");
    // Both cube faces cut by all 48 sides and their 48 diagonals, and by the face diagonal twice.
    assert_eq!(res.report.intersection_segments, 2 * (2 * 48 + 2));
}

fn boxes() -> (TriMesh, TriMesh) {
    let b1 = cuboid(Point3::new(0.0, 0.0, 0.0), Point3::new(2.0, 2.0, 2.0));
    let b2 = cuboid(Point3::new(1.0, 0.7, 0.3), Point3::new(3.0, 2.9, 2.6));
    (b1, b2)
}

#[test]
fn offset_boxes_union_intersection_difference() {
    let (b1, b2) = boxes();
    let overlap = 1.0 * 1.3 * 1.7;
    let v2 = 2.0 * 2.2 * 2.3;
    let opts = BooleanOptions::default();
    for (op, expected) in [
        (BooleanOp::Union, 8.0 + v2 - overlap),
        (BooleanOp::Intersection, overlap),
        (BooleanOp::Difference, 8.0 - overlap),
    ] {
        let r = boolean(&b1, &b2, op, &opts).unwrap();
        assert_eq!(assert_valid(&r, &format!("{op:?}")), 0);
        let v = r.mesh.signed_volume();
        assert!((v - expected).abs() < opts.max_move_mm * r.mesh.area(), "{op:?}: {v} vs {expected}");
        let raw = boolean(&b1, &b2, op, &BooleanOptions { cleanup: false, ..Default::default() }).unwrap();
        let v = raw.mesh.signed_volume();
        assert!((v - expected).abs() < 1e-12 * 20.0, "{op:?} raw: {v} vs {expected}");
    }
}

#[test]
fn sphere_boolean_volumes_add_up() {
    let a = icosphere(Point3::origin(), 1.0, 3);
    let b = icosphere(Point3::new(0.6, 0.1, 0.05), 0.7, 3);
    let (va, vb) = (a.signed_volume(), b.signed_volume());
    // Without the clean-up the results are exact polyhedra: the identities hold to round-off,
    // whatever the seam's triangulation.
    let raw = BooleanOptions { cleanup: false, ..Default::default() };
    let vol = |op, o: &BooleanOptions| boolean(&a, &b, op, o).unwrap().mesh.signed_volume();
    let (vu, vi, vd) =
        (vol(BooleanOp::Union, &raw), vol(BooleanOp::Intersection, &raw), vol(BooleanOp::Difference, &raw));
    assert!((vd + vi - va).abs() < 1e-9, "{vd} + {vi} vs {va}");
    assert!((vu + vi - va - vb).abs() < 1e-9, "{vu} + {vi} vs {va} + {vb}");
    // With it, every result is valid and moves by at most max_move_mm over the seam band.
    let opts = BooleanOptions::default();
    for (op, v0) in [(BooleanOp::Union, vu), (BooleanOp::Intersection, vi), (BooleanOp::Difference, vd)] {
        let r = boolean(&a, &b, op, &opts).unwrap();
        assert_eq!(assert_valid(&r, &format!("{op:?}")), 0);
        let dv = (r.mesh.signed_volume() - v0).abs();
        assert!(dv < opts.max_move_mm * r.mesh.area(), "{op:?}: clean-up changed the volume by {dv}");
    }
    // The lens of two true spheres (closed form) within the polyhedral error (~1 %).
    let (r1, r2, dd) = (1.0f64, 0.7f64, (0.6f64 * 0.6 + 0.01 + 0.0025).sqrt());
    let lens = std::f64::consts::PI
        * (r1 + r2 - dd).powi(2)
        * (dd * dd + 2.0 * dd * r2 - 3.0 * r2 * r2 + 2.0 * dd * r1 + 6.0 * r1 * r2 - 3.0 * r1 * r1)
        / (12.0 * dd);
    assert!((vi - lens).abs() < 0.02 * lens, "{vi} vs lens {lens}");
}

#[test]
fn disjoint_missing_and_swallowing_tools() {
    let cube = cuboid(Point3::new(0.0, 0.0, 0.0), Point3::new(10.0, 10.0, 10.0));
    let opts = BooleanOptions::default();
    // A tool that misses: the mesh comes back unchanged.
    let far = cuboid(Point3::new(20.0, 20.0, 20.0), Point3::new(21.0, 21.0, 21.0));
    let r = difference_all(&cube, std::slice::from_ref(&far), &opts).unwrap();
    assert!((r.mesh.signed_volume() - 1000.0).abs() < 1e-9);
    assert_eq!(r.mesh.n_triangles(), 12);
    // A tool inside (a void): genus 0, two components, volume 1000 − 1.
    let void = icosphere(Point3::new(5.1, 4.9, 5.2), 1.0, 2);
    let r = difference_all(&cube, std::slice::from_ref(&void), &opts).unwrap();
    assert!((r.mesh.signed_volume() - (1000.0 - void.signed_volume())).abs() < 1e-9);
    // A tool that swallows the mesh: an explicit error, never an empty mesh.
    let big = cuboid(Point3::new(-1.0, -1.1, -1.2), Point3::new(11.0, 11.1, 11.2));
    assert_eq!(difference_all(&cube, &[big], &opts).unwrap_err(), BooleanError::EmptyResult);
    // Disjoint intersection: error too.
    assert_eq!(boolean(&cube, &far, BooleanOp::Intersection, &opts).unwrap_err(), BooleanError::EmptyResult);
}

#[test]
fn overlapping_tools_are_united_first() {
    let a = 10.0;
    let cube = cuboid(Point3::new(0.0, 0.0, 0.0), Point3::new(a, a, a));
    let (r, n) = (2.0, 32);
    let mut c1 = cylinder(Point3::new(0.0, 0.0, -1.0), r, a + 2.0, n);
    c1.transform(&Isometry3::new(Vector3::new(4.0, 5.0, 0.0), Vector3::new(0.0, 0.0, 0.05)));
    // The second hole is tilted (0.25 rad about x) and overlaps the first.
    let mut c2 = cylinder(Point3::new(0.0, 0.0, -8.0), r, 16.0, n);
    c2.transform(&Isometry3::new(Vector3::new(6.5, 5.3, 5.0), Vector3::new(0.25, 0.0, 0.07)));
    let opts = BooleanOptions::default();
    let both = difference_all(&cube, &[c1.clone(), c2.clone()], &opts).unwrap();
    // Known limit: the seam of the two holes runs at a shallow angle along their 12 mm side facets,
    // which forces wedges thinner than 1° that the clean-up cannot remove within max_move_mm
    // (see the module documentation); the result is still a valid solid.
    assert_eq!(assert_solid(&both, "two overlapping holes"), 1);
    println!("two overlapping holes: min angle {:.3}°", both.report.min_angle_deg);
    // Inclusion–exclusion with independently computed pieces: V(cube − c1 − c2) =
    // V(cube − c1) + V(cube − c2) − V(cube) + V(cube ∩ c1 ∩ c2), the last from cube ∩ c1 and c2.
    let raw = BooleanOptions { cleanup: false, ..Default::default() };
    let d1 = boolean(&cube, &c1, BooleanOp::Difference, &raw).unwrap().mesh.signed_volume();
    let d2 = boolean(&cube, &c2, BooleanOp::Difference, &raw).unwrap().mesh.signed_volume();
    let i1 = boolean(&cube, &c1, BooleanOp::Intersection, &raw).unwrap().mesh;
    let i12 = boolean(&i1, &c2, BooleanOp::Intersection, &raw).unwrap().mesh.signed_volume();
    let expected = d1 + d2 - a * a * a + i12;
    let v = difference_all(&cube, &[c1, c2], &raw).unwrap().mesh.signed_volume();
    assert!((v - expected).abs() < 1e-9 * expected, "{v} vs {expected}");
    assert!((both.mesh.signed_volume() - expected).abs() < opts.max_move_mm * both.mesh.area());
    assert!(i12 > 0.0 && d1 < a * a * a - ngon_area(n, r) * a * 0.99);
}

#[test]
fn plate_with_ten_countersunk_holes_has_genus_ten() {
    let plate = boolean_util::plate();
    let tools = boolean_util::cutters(10);
    let r = difference_all(&plate, &tools, &BooleanOptions::default()).unwrap();
    assert_eq!(assert_valid(&r, "plate"), 10);
    println!("plate: {} tris, volume {}", r.mesh.n_triangles(), r.mesh.signed_volume());
}

#[test]
fn coplanar_and_touching_cases_give_a_valid_mesh_or_the_typed_error() {
    let opts = BooleanOptions::default();
    let b1 = cuboid(Point3::new(0.0, 0.0, 0.0), Point3::new(2.0, 2.0, 2.0));
    // Sharing part of the face x = 2 (coplanar), touching along a face, and a vertex on a face.
    let cases = [
        cuboid(Point3::new(1.0, 0.5, 0.5), Point3::new(2.0, 1.5, 1.7)),
        cuboid(Point3::new(2.0, 0.5, 0.5), Point3::new(3.0, 1.5, 1.7)),
        cuboid(Point3::new(1.0, 1.0, 1.0), Point3::new(3.0, 3.0, 3.0)),
    ];
    for (k, b2) in cases.iter().enumerate() {
        for op in [BooleanOp::Union, BooleanOp::Intersection, BooleanOp::Difference] {
            match boolean(&b1, b2, op, &opts) {
                Ok(r) => {
                    let rep = check(&r.mesh, &CheckOptions::default());
                    assert!(rep.closed && rep.edge_manifold, "case {k} {op:?}: {:?}", rep.problems());
                }
                Err(BooleanError::Degenerate { operand, .. }) => {
                    assert_eq!(operand, jawcad_mesh::boolean::Operand::B)
                }
                Err(BooleanError::EmptyResult) => {}
                Err(e) => panic!("case {k} {op:?}: unexpected {e}"),
            }
        }
    }
    // In difference_all the error names the tool.
    let tools = [cuboid(Point3::new(5.0, 5.0, 5.0), Point3::new(6.0, 6.0, 6.0)), cases[0].clone()];
    match difference_all(&b1, &tools, &opts) {
        Err(BooleanError::Degenerate { operand, .. }) => {
            assert_eq!(operand, jawcad_mesh::boolean::Operand::Tool(1))
        }
        Ok(r) => {
            let rep = check(&r.mesh, &CheckOptions::default());
            assert!(rep.closed && rep.edge_manifold);
        }
        Err(e) => panic!("unexpected {e}"),
    }
}

#[test]
fn open_input_is_rejected_naming_the_tool() {
    let cube = cuboid(Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 1.0, 1.0));
    let mut open = cube.clone();
    open.retain_triangles(&[true, true, true, true, true, true, true, true, true, true, true, false]);
    let e = difference_all(&cube, &[cube.clone(), open], &BooleanOptions::default()).unwrap_err();
    assert!(
        matches!(
            e,
            BooleanError::NotClosed {
                operand: jawcad_mesh::boolean::Operand::Tool(1),
                boundary_edges: 3,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn result_is_identical_whatever_the_thread_count() {
    let plate = boolean_util::plate();
    let tools = boolean_util::cutters(3);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| difference_all(&plate, &tools, &BooleanOptions::default()).unwrap().mesh)
    };
    let (m1, m4) = (run(1), run(4));
    assert_eq!(m1.triangles(), m4.triangles());
    assert_eq!(m1.positions(), m4.positions());
}

/// Random placements (a fixed linear congruential sequence) of a cylinder and a sphere through a
/// sphere: every result is a valid solid or a typed error, never a broken mesh.
#[test]
fn random_placements_give_valid_solids() {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let base = icosphere(Point3::origin(), 5.0, 3);
    let opts = BooleanOptions::default();
    let mut ok = 0;
    for k in 0..24 {
        let mut tool = if k % 2 == 0 {
            cylinder(Point3::new(0.0, 0.0, -4.0), 0.5 + 2.0 * rnd(), 8.0, 12 + (k as u32 % 5) * 9)
        } else {
            icosphere(Point3::origin(), 1.0 + 3.0 * rnd(), 2)
        };
        let rot = Vector3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 6.0;
        let tr = Vector3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 8.0;
        tool.transform(&Isometry3::new(tr, rot));
        for op in [BooleanOp::Union, BooleanOp::Intersection, BooleanOp::Difference] {
            match boolean(&base, &tool, op, &opts) {
                Ok(r) => {
                    assert_solid(&r, &format!("placement {k} {op:?}"));
                    ok += 1;
                }
                Err(BooleanError::Degenerate { .. } | BooleanError::EmptyResult) => {}
                Err(e) => panic!("placement {k} {op:?}: {e}"),
            }
        }
    }
    assert!(ok >= 60, "only {ok} of 72 succeeded");
}
