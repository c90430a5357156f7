//! Tests of the static bite-force model against closed forms and the plate paper's Tables 1–2.

use jawcad_biomech::muscles::TABLE1;
use jawcad_biomech::{
    default_attachment, scale_to_bite, solve_static, table1, BiomechError, LoadCase, Muscle, MuscleSet, Side,
    StaticSolution,
};
use jawcad_core::{Point3, Vector3};

/// Table 2 of the plate paper (scaled forces, N, same order as Table 1).
const TABLE2: [[f64; 3]; 12] = [
    [-7.09, 14.36, 30.30],
    [-8.02, -5.26, 11.13],
    [17.84, 13.69, 29.04],
    [-4.30, 1.27, 28.49],
    [-3.50, -7.89, 13.20],
    [-2.32, -9.53, 5.29],
    [3.16, 3.79, -0.87],
    [-12.74, 9.78, 20.74],
    [3.41, 1.01, 22.64],
    [3.55, -8.01, 13.40],
    [1.53, -6.30, 3.49],
    [-6.84, 8.22, -1.89],
];

fn solution_with_tooth(t: f64) -> StaticSolution {
    StaticSolution {
        tooth_n: Vector3::new(0.0, 0.0, -t),
        condyle_left_n: Vector3::zeros(),
        condyle_right_n: Vector3::zeros(),
        tooth_magnitude_n: t,
        condyle_left_magnitude_n: 0.0,
        condyle_right_magnitude_n: 0.0,
        condylar_to_tooth_ratio: 0.0,
        force_residual_n: 0.0,
        moment_residual_nmm: 0.0,
        angle_residuals_n: [0.0; 3],
        pivot_ratio: 1.0,
        muscles_used: Vec::new(),
    }
}

fn max_table2_deviation(scaled: &MuscleSet) -> f64 {
    let mut worst: f64 = 0.0;
    for (m, t2) in scaled.muscles.iter().zip(TABLE2.iter()) {
        for (f, t) in m.force_n.iter().zip(t2.iter()) {
            worst = worst.max((f - t).abs());
        }
    }
    worst
}

#[test]
fn table1_has_the_papers_12_muscles_with_attachments() {
    let m = table1();
    assert_eq!(m.muscles.len(), 12);
    // Spot values straight from the paper's Table 1 and the csv (y negated into the paper's frame).
    let smr = m.get("SMR").unwrap();
    assert_eq!(smr.side, Side::Right);
    assert_eq!(smr.force_n, Vector3::new(-28.38, 57.44, 121.19));
    assert_eq!(smr.attachment_mm, Point3::new(-47.121, -18.192, 31.11));
    assert_eq!(default_attachment("ILPL").unwrap(), Point3::new(48.595, -30.883, 77.556));
    assert_eq!(default_attachment("LSM").unwrap(), Point3::new(47.121, -18.192, 31.11));
    assert!(m.get("SML").is_none() && default_attachment("nope").is_none());
    // Left and right insertions are mirror images (the ArtiSynth model mirrors x → −x).
    for (l, r) in [("MPL", "MPR"), ("ATL", "ATR"), ("MTL", "MTR"), ("PTL", "PTR")] {
        let (a, b) = (m.get(l).unwrap().attachment_mm, m.get(r).unwrap().attachment_mm);
        assert_eq!((a.x, a.y, a.z), (-b.x, b.y, b.z));
    }
}

#[test]
fn default_case_is_in_equilibrium_and_meets_the_angle_assumptions() {
    let case = LoadCase::paper_right_molar();
    let sol = solve_static(&table1(), &case).unwrap();
    println!(
        "|T| = {:.3} N, |CL| = {:.3} N, |CR| = {:.3} N, ratio = {:.4}, T = {:?}, CL = {:?}, CR = {:?}, \
         residuals {:.3e} N, {:.3e} N·mm, angles {:?}",
        sol.tooth_magnitude_n,
        sol.condyle_left_magnitude_n,
        sol.condyle_right_magnitude_n,
        sol.condylar_to_tooth_ratio,
        sol.tooth_n,
        sol.condyle_left_n,
        sol.condyle_right_n,
        sol.force_residual_n,
        sol.moment_residual_nmm,
        sol.angle_residuals_n
    );
    // Peer: numpy/LAPACK on the same case, attachments read from the csv itself, moments about the
    // frame origin. Command (repo root): `.venv/bin/python tools/reference/biomech_static_peer.py`
    // -> |T| = 634.618628075  |CL| = 137.988255724  |CR| = 290.437722283  ratio = 0.675092030165
    approx::assert_relative_eq!(sol.tooth_magnitude_n, 634.618628075, max_relative = 1e-10);
    approx::assert_relative_eq!(sol.condyle_left_magnitude_n, 137.988255724, max_relative = 1e-10);
    approx::assert_relative_eq!(sol.condyle_right_magnitude_n, 290.437722283, max_relative = 1e-10);
    approx::assert_relative_eq!(sol.condylar_to_tooth_ratio, 0.675092030165, max_relative = 1e-10);
    // (1) residuals, recomputed about the frame origin.
    assert!(sol.force_residual_n < 1e-9, "{}", sol.force_residual_n);
    assert!(sol.moment_residual_nmm < 1e-9, "{}", sol.moment_residual_nmm);
    // Independent re-check here, from the returned reactions only.
    let m = table1();
    let f = m.total_force_n() + sol.tooth_n + sol.condyle_left_n + sol.condyle_right_n;
    assert!(f.norm() < 1e-9);
    // (2) the angle conditions, directly from the components.
    let (t, cl) = (sol.tooth_n, sol.condyle_left_n);
    let a = 100f64.to_radians();
    let b = 70f64.to_radians();
    assert!((a.cos() * t.z - a.sin() * t.y).abs() < 1e-12);
    assert!((b.cos() * t.z - b.sin() * t.x).abs() < 1e-12);
    assert!(cl.x.abs() < 1e-12); // γ = 90°
    for r in sol.angle_residuals_n {
        assert!(r.abs() < 1e-12);
    }
    // The tooth pushes the mandible down (muscles pull it up), as in clenching.
    assert!(t.z < 0.0);
    assert_eq!(sol.muscles_used.len(), 12);
    let ratio = (sol.condyle_left_magnitude_n + sol.condyle_right_magnitude_n) / sol.tooth_magnitude_n;
    assert!((ratio - sol.condylar_to_tooth_ratio).abs() < 1e-12);
    // Reports serialise for the CLI.
    let json = serde_json::to_string(&sol).unwrap();
    assert!(json.contains("condylar_to_tooth_ratio"));
}

/// (3) A lever solved by hand. Condyles at (±50, 0, 0), bite point (−30, −80, 0), two vertical
/// muscles of f = 100 N at (±50, −20, 0); α = β = γ = 90° make T and CL purely vertical.
/// ΣMx about the condylar axis: 2·(−20)·100 + (−80)·Tz = 0 → Tz = −50 N.
/// ΣMy: 30·Tz − 50·CLz + 50·CRz = 0 and ΣFz: Tz + CLz + CRz = −200 → CLz = −90 N, CRz = −60 N.
/// ΣFx, ΣFy, ΣMz then force every horizontal component to zero.
#[test]
fn planar_lever_matches_hand_solution() {
    let mk = |name: &str, side, x: f64| Muscle {
        name: name.to_string(),
        side,
        attachment_mm: Point3::new(x, -20.0, 0.0),
        force_n: Vector3::new(0.0, 0.0, 100.0),
    };
    let set = MuscleSet { muscles: vec![mk("L", Side::Left, 50.0), mk("R", Side::Right, -50.0)] };
    let case = LoadCase {
        bite_point: Point3::new(-30.0, -80.0, 0.0),
        condyle_left: Point3::new(50.0, 0.0, 0.0),
        condyle_right: Point3::new(-50.0, 0.0, 0.0),
        alpha_deg: 90.0,
        beta_deg: 90.0,
        gamma_deg: 90.0,
        excluded: vec![],
    };
    let s = solve_static(&set, &case).unwrap();
    let close = |v: Vector3, w: [f64; 3]| (v - Vector3::new(w[0], w[1], w[2])).norm() < 1e-10;
    assert!(close(s.tooth_n, [0.0, 0.0, -50.0]), "{:?}", s.tooth_n);
    assert!(close(s.condyle_left_n, [0.0, 0.0, -90.0]), "{:?}", s.condyle_left_n);
    assert!(close(s.condyle_right_n, [0.0, 0.0, -60.0]), "{:?}", s.condyle_right_n);
    approx::assert_abs_diff_eq!(s.condylar_to_tooth_ratio, 3.0, epsilon = 1e-12);

    // Excluding the left muscle, by hand: ΣMx: (−20)·100 − 80·Tz = 0 → Tz = −25 N. ΣMy (about the
    // origin, My = z·Fx − x·Fz): right muscle −(−50)·100 = 5000, tooth −(−30)·Tz = 30·Tz, condyles
    // −50·CLz + 50·CRz; with CLz + CRz = −100 − Tz = −75 → CLz = 5 N (the left condyle is pulled
    // up), CRz = −80 N.
    let case2 = LoadCase { excluded: vec!["L".to_string()], ..case };
    let s2 = solve_static(&set, &case2).unwrap();
    assert!(close(s2.tooth_n, [0.0, 0.0, -25.0]), "{:?}", s2.tooth_n);
    assert!(close(s2.condyle_left_n, [0.0, 0.0, 5.0]), "{:?}", s2.condyle_left_n);
    assert!(close(s2.condyle_right_n, [0.0, 0.0, -80.0]), "{:?}", s2.condyle_right_n);
    assert_eq!(s2.muscles_used, vec!["R".to_string()]);
}

/// (4) Table 2 from Table 1 by the scaling. With the paper's own figures, k = 91 / 365.13 =
/// 0.249226, the largest |Table1·k − Table2| over the 36 entries is 0.0963 N (MPR z: 116.14·k =
/// 28.945 vs 29.04), far beyond the 0.005 N of two-decimal rounding. Every entry of Table 2 is
/// instead Table 1 × 0.25 rounded to 0.01 N (max deviation 0.005000 N, a half-cent tie): the
/// feasible interval of k for rounding is [0.25, 0.25], i.e. the paper's Table 2 implies
/// |T| = 91 / 0.25 = 364.00 N, not the 365.13 N its text reports.
#[test]
fn table2_is_table1_scaled_to_91_newtons() {
    let t1 = table1();
    let paper = scale_to_bite(&t1, &solution_with_tooth(365.13), 91.0).unwrap();
    let dev_paper = max_table2_deviation(&paper);
    assert!(dev_paper < 0.1, "{dev_paper}");
    let implied = scale_to_bite(&t1, &solution_with_tooth(364.0), 91.0).unwrap();
    let dev_implied = max_table2_deviation(&implied);
    assert!(dev_implied <= 0.005 + 1e-9, "{dev_implied}");
    // Names, sides and attachments are untouched by the scaling.
    for (a, b) in t1.muscles.iter().zip(implied.muscles.iter()) {
        assert_eq!((&a.name, a.side, a.attachment_mm), (&b.name, b.side, b.attachment_mm));
    }
    assert_eq!(TABLE1.len(), TABLE2.len());

    // Scaling the solved default case gives exactly the measured bite force back (linearity).
    let case = LoadCase::paper_right_molar();
    let sol = solve_static(&t1, &case).unwrap();
    let scaled = scale_to_bite(&t1, &sol, 91.0).unwrap();
    let again = solve_static(&scaled, &case).unwrap();
    approx::assert_relative_eq!(again.tooth_magnitude_n, 91.0, max_relative = 1e-12);
}

/// (5) Singular and invalid inputs give typed errors.
#[test]
fn bad_inputs_give_typed_errors() {
    let m = table1();
    let base = LoadCase::paper_right_molar();

    let e = solve_static(&m, &LoadCase { alpha_deg: 0.0, beta_deg: 180.0, ..base.clone() });
    assert!(matches!(e, Err(BiomechError::ConflictingAngles { .. })), "{e:?}");

    let e = solve_static(&m, &LoadCase { condyle_right: base.condyle_left, ..base.clone() });
    match e {
        Err(BiomechError::Singular { hint, .. }) => assert!(hint.contains("coincide"), "{hint}"),
        other => panic!("{other:?}"),
    }

    let mid = nalgebra::center(&base.condyle_left, &base.condyle_right);
    let e = solve_static(&m, &LoadCase { bite_point: mid, ..base.clone() });
    match e {
        Err(BiomechError::Singular { hint, .. }) => assert!(hint.contains("collinear"), "{hint}"),
        other => panic!("{other:?}"),
    }

    let e = solve_static(&m, &LoadCase { gamma_deg: f64::NAN, ..base.clone() });
    assert!(matches!(e, Err(BiomechError::NonFinite { ref what }) if what == "gamma_deg"), "{e:?}");

    let e = solve_static(&m, &LoadCase { excluded: vec!["SML".to_string()], ..base.clone() });
    assert!(matches!(e, Err(BiomechError::UnknownMuscle { ref name }) if name == "SML"), "{e:?}");

    let mut dup = m.clone();
    dup.muscles.push(m.muscles[0].clone());
    assert!(matches!(solve_static(&dup, &base), Err(BiomechError::DuplicateMuscle { .. })));

    let mut inf = m.clone();
    inf.muscles[3].force_n.x = f64::INFINITY;
    assert!(matches!(solve_static(&inf, &base), Err(BiomechError::NonFinite { .. })));

    let sol = solve_static(&m, &base).unwrap();
    for bad in [0.0, -5.0, f64::NAN] {
        assert!(matches!(scale_to_bite(&m, &sol, bad), Err(BiomechError::InvalidBiteForce { .. })));
    }
    assert!(matches!(
        scale_to_bite(&m, &solution_with_tooth(0.0), 91.0),
        Err(BiomechError::InvalidBiteForce { .. })
    ));
}
