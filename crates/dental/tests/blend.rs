//! The mass-spring-damper relaxation (plaster paper Eqs. 8–10, paper constants) against analytic
//! rest states: a straight chain with fixed ends, and a membrane whose fixed rim is a plane.

use jawcad_core::Point3;
use jawcad_dental::blend::{relax, MassSpringOptions, NodeMotion, Spring};
use jawcad_dental::DentalError;

#[test]
fn chain_with_fixed_ends_comes_to_rest_evenly_spaced_on_the_line() {
    // 11 nodes, ends fixed at x = 0 and x = 10 mm, springs with rest length 0.4 mm (shorter than the
    // 1 mm spacing, so the chain is under tension). Equal tension in every spring at rest means
    // equal lengths: x_i = i mm, y = z = 0.
    let n = 11;
    let mut p: Vec<Point3> = (0..n)
        .map(|i| {
            let t = i as f64;
            let wiggle = if i == 0 || i == n - 1 { 0.0 } else { 1.0 };
            Point3::new(
                0.7 * t + 0.3 * (t * t / 10.0),
                wiggle * (0.8 * (1.3 * t).sin()),
                wiggle * (0.5 * (0.7 * t).cos()),
            )
        })
        .collect();
    p[n - 1] = Point3::new(10.0, 0.0, 0.0);
    let springs: Vec<Spring> =
        (0..n - 1).map(|i| Spring { a: i as u32, b: i as u32 + 1, rest_mm: 0.4 }).collect();
    let mut motion = vec![NodeMotion::Free; n];
    motion[0] = NodeMotion::Fixed;
    motion[n - 1] = NodeMotion::Fixed;
    let opts = MassSpringOptions::default();
    assert_eq!((opts.spring_n_per_m, opts.damping_ns_per_m, opts.mass_g), (1500.0, 4.5, 0.1));
    let r = relax(&mut p, &springs, &motion, &opts).unwrap();
    assert!(r.converged && r.residual_motion_mm <= opts.rest_tolerance_mm, "{r:?}");
    for (i, q) in p.iter().enumerate() {
        assert!((q - Point3::new(i as f64, 0.0, 0.0)).norm() < 1e-4, "node {i}: {q:?}");
    }
    // Remaining net force is that of the residual motion: far below one spring's tension
    // (1500 N/m · 0.6 mm = 0.9 N).
    assert!(r.residual_force_n < 1e-3, "{r:?}");
}

#[test]
fn membrane_with_a_planar_fixed_rim_relaxes_to_the_plane() {
    // A 9 × 9 node grid, triangulated with one diagonal per cell, rim fixed on the plane
    // z = 0.2 x − 0.1 y + 1, interior starting at z = 0 and moving along z only, zero rest lengths.
    // Every interior node has its neighbours in opposite pairs, so the plane is the exact discrete
    // harmonic (rest) state.
    let m = 9usize;
    let plane = |x: f64, y: f64| 0.2 * x - 0.1 * y + 1.0;
    let mut p = Vec::new();
    let mut motion = Vec::new();
    for j in 0..m {
        for i in 0..m {
            let (x, y) = (i as f64, j as f64);
            let rim = i == 0 || j == 0 || i == m - 1 || j == m - 1;
            p.push(Point3::new(x, y, if rim { plane(x, y) } else { 0.0 }));
            motion.push(if rim { NodeMotion::Fixed } else { NodeMotion::AlongZ });
        }
    }
    let id = |i: usize, j: usize| (j * m + i) as u32;
    let mut springs = Vec::new();
    for j in 0..m {
        for i in 0..m {
            if i + 1 < m {
                springs.push(Spring { a: id(i, j), b: id(i + 1, j), rest_mm: 0.0 });
            }
            if j + 1 < m {
                springs.push(Spring { a: id(i, j), b: id(i, j + 1), rest_mm: 0.0 });
            }
            if i + 1 < m && j + 1 < m {
                springs.push(Spring { a: id(i, j), b: id(i + 1, j + 1), rest_mm: 0.0 });
            }
        }
    }
    let r = relax(&mut p, &springs, &motion, &MassSpringOptions::default()).unwrap();
    assert!(r.converged, "{r:?}");
    for q in &p {
        assert!((q.z - plane(q.x, q.y)).abs() < 1e-4, "{q:?}");
        // Nodes moved along z only.
        assert!((q.x - q.x.round()).abs() < 1e-12 && (q.y - q.y.round()).abs() < 1e-12);
    }
}

#[test]
fn bad_springs_and_options_are_refused() {
    let mut p = vec![Point3::origin(), Point3::new(1.0, 0.0, 0.0)];
    let m = [NodeMotion::Fixed, NodeMotion::Free];
    let e =
        relax(&mut p, &[Spring { a: 0, b: 2, rest_mm: 0.0 }], &m, &MassSpringOptions::default()).unwrap_err();
    assert!(matches!(e, DentalError::BadInput { .. }), "{e}");
    let o = MassSpringOptions { mass_g: 0.0, ..MassSpringOptions::default() };
    let e = relax(&mut p, &[Spring { a: 0, b: 1, rest_mm: 0.0 }], &m, &o).unwrap_err();
    assert!(matches!(e, DentalError::BadOption { name: "MassSpringOptions::mass_g", .. }), "{e}");
}
