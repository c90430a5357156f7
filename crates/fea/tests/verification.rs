//! Verification of the linear elastic solver against closed-form solutions (issue 4, item 5):
//! the patch test (Tet4, Tet10, displacement and traction driven, through ties and penalties),
//! a cantilever against Timoshenko beam theory, a thick-walled cylinder against Lamé, and a plate
//! with a hole against Kirsch with mesh convergence. Every reference value is a closed form
//! written out here; none is a number this code produced.

use jawcad_core::{NoProgress, Point3, Vector3};
use jawcad_fea::element::von_mises;
use jawcad_fea::loads::{pressure_loads, select_faces, traction_loads};
use jawcad_fea::structured::{box_mesh, cylinder_sector_mesh, plate_with_hole_mesh, GridOptions};
use jawcad_fea::{
    boundary_faces, results_report, solve, stress_field, Body, FeaError, FixedDof, Material, Model,
    MpcConstraint, NormalSupport, Ordering, Penalty, Preconditioner, SolveOptions, SolverKind, TetMesh,
    TetOrder, TET10_EDGES,
};

fn steel() -> Material {
    Material::new("steel", 200_000.0, 0.3, Some(250.0)).unwrap()
}

fn one_body(mesh: TetMesh, m: Material) -> Model {
    Model::new(mesh, vec![Body { name: "part".into(), material: m }]).unwrap()
}

/// Deterministic pseudo-random number in [−1, 1].
fn hash01(i: usize, k: usize) -> f64 {
    let x = ((i * 7919 + k * 104_729) as f64 * 0.618_033_988_75).sin() * 43_758.545_3;
    2.0 * (x - x.floor()) - 1.0
}

/// A box mesh with its interior corner nodes moved randomly by up to 25 % of a cell, and the
/// mid-edge nodes of quadratic elements put back at their (straight) edge midpoints.
fn perturbed_box(order: TetOrder, div: [usize; 3], size: [f64; 3]) -> TetMesh {
    let m = box_mesh(Point3::origin(), size, &GridOptions { divisions: div, order }).unwrap();
    let h: [f64; 3] = std::array::from_fn(|a| size[a] / div[a] as f64);
    let mut nodes = m.nodes().to_vec();
    let mut is_corner = vec![false; nodes.len()];
    for e in 0..m.num_elements() {
        for &c in &m.element(e)[..4] {
            is_corner[c as usize] = true;
        }
    }
    let eps = 1e-9;
    for (i, p) in nodes.iter_mut().enumerate() {
        let interior = (0..3).all(|a| p[a] > eps && p[a] < size[a] - eps);
        if is_corner[i] && interior {
            for a in 0..3 {
                p[a] += 0.25 * h[a] * hash01(i, a);
            }
        }
    }
    if order == TetOrder::Quadratic {
        for e in 0..m.num_elements() {
            let c = m.element(e);
            for (k, &[a, b]) in TET10_EDGES.iter().enumerate() {
                let mid = (nodes[c[a] as usize].coords + nodes[c[b] as usize].coords) * 0.5;
                nodes[c[4 + k] as usize] = Point3::from(mid);
            }
        }
    }
    TetMesh::new(nodes, m.elements().to_vec(), order, m.body().to_vec()).unwrap()
}

/// The linear field of the patch tests: u = A x + b (A has a strain and a rotation part).
fn patch_field(p: &Point3) -> Vector3 {
    let a =
        jawcad_core::Matrix3::new(1.0e-3, 2.0e-4, -3.0e-4, -1.0e-4, -5.0e-4, 4.0e-4, 6.0e-4, 1.5e-4, 8.0e-4);
    a * p.coords + Vector3::new(0.01, -0.02, 0.03)
}

fn patch_stress(m: &Material) -> [f64; 6] {
    let a =
        jawcad_core::Matrix3::new(1.0e-3, 2.0e-4, -3.0e-4, -1.0e-4, -5.0e-4, 4.0e-4, 6.0e-4, 1.5e-4, 8.0e-4);
    let e = (a + a.transpose()) * 0.5;
    let (l, mu) = m.lame();
    let tr = e.trace();
    [
        l * tr + 2.0 * mu * e[(0, 0)],
        l * tr + 2.0 * mu * e[(1, 1)],
        l * tr + 2.0 * mu * e[(2, 2)],
        2.0 * mu * e[(0, 1)],
        2.0 * mu * e[(1, 2)],
        2.0 * mu * e[(2, 0)],
    ]
}

/// Largest stress error at any integration point or node, relative to the largest exact component.
fn max_stress_error(model: &Model, u: &[Vector3], exact: &[f64; 6]) -> f64 {
    let f = stress_field(model, u).unwrap();
    let scale = exact.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut err: f64 = 0.0;
    for s in f.ip_stress_mpa.iter().chain(f.nodal_stress_mpa.iter()) {
        for c in 0..6 {
            err = err.max((s[c] - exact[c]).abs() / scale);
        }
    }
    err
}

fn boundary_nodes(mesh: &TetMesh) -> Vec<u32> {
    let mut v: Vec<u32> = boundary_faces(mesh)
        .iter()
        .flat_map(|f| f.corners.into_iter().chain(f.mids.into_iter().flatten()))
        .collect();
    v.sort_unstable();
    v.dedup();
    v
}

fn prescribe(model: &mut Model, nodes: &[u32], field: impl Fn(&Point3) -> Vector3) {
    for &n in nodes {
        let u = field(&model.mesh.nodes()[n as usize]);
        for a in 0..3u8 {
            model.fixed.push(FixedDof { node: n, axis: a, value_mm: u[a as usize] });
        }
    }
}

#[test]
fn patch_test_displacement_driven_tet4_and_tet10() {
    for order in [TetOrder::Linear, TetOrder::Quadratic] {
        let mesh = perturbed_box(order, [3, 3, 3], [2.0, 1.0, 1.5]);
        let mut model = one_body(mesh, steel());
        let bn = boundary_nodes(&model.mesh);
        prescribe(&mut model, &bn, patch_field);
        for solver in [SolverKind::Cholesky, SolverKind::Cg] {
            let opts = SolveOptions { solver, cg_rel_tol: 1e-13, ..Default::default() };
            let sol = solve(&model, &opts, &NoProgress).unwrap();
            let mut uerr: f64 = 0.0;
            for (p, u) in model.mesh.nodes().iter().zip(&sol.displacement_mm) {
                uerr = uerr.max((u - patch_field(p)).norm());
            }
            let serr = max_stress_error(&model, &sol.displacement_mm, &patch_stress(&steel()));
            assert!(uerr < 1e-12, "{order:?} {solver:?}: displacement error {uerr:e} mm");
            assert!(serr < 1e-9, "{order:?} {solver:?}: relative stress error {serr:e}");
            assert!(sol.report.relative_residual < 1e-10, "{:?}", sol.report);
        }
    }
}

#[test]
fn patch_test_traction_driven_tet10_through_ties_and_a_penalty() {
    // Two boxes side by side, [0,1]×[0,1]×[0,1] and [1,2]×[0,1]×[0,1], meshed separately; the
    // interface nodes of the second are tied to the coincident nodes of the first by MPCs. Loaded
    // by the tractions σ·n of the exact uniform stress on all outer faces, held by the minimal
    // supports (node at the origin fixed, one on the x axis in y, z, one on the y axis in z) with
    // the exact displacement of the pure-strain field, one of them through a stiff penalty.
    let m = steel();
    let sig = patch_stress(&m);
    let s = jawcad_core::Matrix3::new(sig[0], sig[3], sig[5], sig[3], sig[1], sig[4], sig[5], sig[4], sig[2]);
    let (l, mu) = m.lame();
    // The symmetric strain of the field (no rotation: the supports then see no rigid motion).
    let strain = |p: &Point3| -> Vector3 {
        let tr = (sig[0] + sig[1] + sig[2]) / (3.0 * l + 2.0 * mu);
        (s * p.coords - Vector3::from_element(l * tr).component_mul(&p.coords)) / (2.0 * mu)
    };
    let g = GridOptions { divisions: [2, 2, 2], order: TetOrder::Quadratic };
    let mut mesh = box_mesh(Point3::origin(), [1.0, 1.0, 1.0], &g).unwrap();
    let b = box_mesh(Point3::new(1.0, 0.0, 0.0), [1.0, 1.0, 1.0], &g).unwrap();
    let base = mesh.append(&b, 0).unwrap();
    let mut model = one_body(mesh, m.clone());
    let p = model.mesh.nodes().to_vec();
    let near = |a: &Point3, b: &Point3| (a - b).norm() < 1e-9;
    for sn in base as usize..p.len() {
        if (p[sn].x - 1.0).abs() > 1e-9 {
            continue;
        }
        let mn = (0..base as usize).find(|&k| near(&p[k], &p[sn])).unwrap();
        for a in 0..3u32 {
            model.mpcs.push(MpcConstraint {
                slave: 3 * sn as u32 + a,
                masters: vec![(3 * mn as u32 + a, 1.0)],
                offset_mm: 0.0,
            });
        }
    }
    // Outer faces only: the tie interface faces (x = 1) are boundary faces of both boxes.
    let all = boundary_faces(&model.mesh);
    let outer: Vec<_> = all
        .into_iter()
        .filter(|f| !f.corners.iter().all(|&c| (p[c as usize].x - 1.0).abs() < 1e-9))
        .collect();
    model.forces = traction_loads(&model.mesh, &outer, |_, n| s * n);
    let find = |q: Point3| (0..base as usize).find(|&k| near(&p[k], &q)).unwrap() as u32;
    let (o, xa, ya) =
        (find(Point3::origin()), find(Point3::new(1.0, 0.0, 0.0)), find(Point3::new(0.0, 1.0, 0.0)));
    let uo = strain(&p[o as usize]);
    let ux = strain(&p[xa as usize]);
    let uy = strain(&p[ya as usize]);
    for a in 0..3u8 {
        model.fixed.push(FixedDof { node: o, axis: a, value_mm: uo[a as usize] });
    }
    model.fixed.push(FixedDof { node: xa, axis: 1, value_mm: ux.y });
    model.fixed.push(FixedDof { node: xa, axis: 2, value_mm: ux.z });
    model.penalties.push(Penalty { terms: vec![(3 * ya + 2, 1.0)], gap_mm: uy.z, stiffness_n_per_mm: 1e12 });
    let sol = solve(&model, &SolveOptions::default(), &NoProgress).unwrap();
    let serr = max_stress_error(&model, &sol.displacement_mm, &sig);
    assert!(serr < 1e-8, "relative stress error {serr:e}");
    // Equilibrium: the reactions balance the applied forces (which sum to zero for a closed
    // surface under a uniform stress, up to the penalty's share).
    let total = sol.report.applied_force_sum_n;
    assert!(Vector3::from(total).norm() < 1e-9, "{total:?}");
}

#[test]
fn rigid_body_freedom_is_a_typed_error() {
    let mesh = box_mesh(
        Point3::origin(),
        [2.0, 1.0, 1.0],
        &GridOptions { divisions: [2, 1, 1], order: TetOrder::Quadratic },
    )
    .unwrap();
    let mut model = one_body(mesh, steel());
    model.forces.push(jawcad_fea::NodalForce { node: 1, force_n: Vector3::new(0.0, 0.0, 1.0) });
    // One fixed node leaves the three rotations free.
    model.fix_node(0);
    for opts in [
        SolveOptions::default(),
        SolveOptions { ordering: Ordering::Amd, ..Default::default() },
        SolveOptions { solver: SolverKind::Cg, ..Default::default() },
    ] {
        let err = solve(&model, &opts, &NoProgress).unwrap_err();
        assert!(matches!(err, FeaError::Singular { .. }), "{err}");
    }
    model.fixed.clear();
    let err = solve(&model, &SolveOptions::default(), &NoProgress).unwrap_err();
    assert!(matches!(err, FeaError::Singular { .. }), "{err}");
}

/// Cantilever 100 × 10 × 10 mm, clamped at x = 0, end shear P = 100 N (uniform traction) in −y.
/// Timoshenko: δ = PL³/(3EI) + PL/(κGA), κ = 10(1+ν)/(12+11ν) (Cowper 1966, rectangle).
fn cantilever(div: [usize; 3]) -> (f64, f64) {
    let (l, h, b, p) = (100.0, 10.0, 10.0, 100.0);
    let m = steel();
    let mesh =
        box_mesh(Point3::origin(), [l, h, b], &GridOptions { divisions: div, order: TetOrder::Quadratic })
            .unwrap();
    let mut model = one_body(mesh, m.clone());
    let nodes: Vec<u32> = (0..model.mesh.num_nodes() as u32)
        .filter(|&i| model.mesh.nodes()[i as usize].x.abs() < 1e-9)
        .collect();
    for n in nodes {
        model.fix_node(n);
    }
    let end = select_faces(&model.mesh, &boundary_faces(&model.mesh), |q| (q.x - l).abs() < 1e-9);
    model.forces = traction_loads(&model.mesh, &end, |_, _| Vector3::new(0.0, -p / (h * b), 0.0));
    let sol = solve(&model, &SolveOptions::default(), &NoProgress).unwrap();
    // Reactions balance the load.
    let r = sol.report.reaction_sum_n.unwrap();
    assert!((r[1] - p).abs() < 1e-6 * p, "{r:?}");
    let tip =
        model.mesh.nodes().iter().position(|q| (q - Point3::new(l, h / 2.0, b / 2.0)).norm() < 1e-9).unwrap();
    let fe = -sol.displacement_mm[tip].y;
    let (e, nu) = (m.youngs_mpa, m.poisson);
    let i = b * h.powi(3) / 12.0;
    let g = e / (2.0 * (1.0 + nu));
    let kappa = 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu);
    let exact = p * l.powi(3) / (3.0 * e * i) + p * l / (kappa * g * b * h);
    (fe, exact)
}

#[test]
fn cantilever_tip_deflection_matches_timoshenko() {
    let (coarse, exact) = cantilever([10, 1, 1]);
    let (mid, _) = cantilever([20, 2, 2]);
    let (fine, _) = cantilever([40, 4, 4]);
    let err = |v: f64| (v - exact).abs() / exact;
    println!(
        "cantilever: Timoshenko {exact:.6} mm; Tet10 10x1x1 {coarse:.6} ({:.2} %), 20x2x2 {mid:.6} ({:.2} %), 40x4x4 {fine:.6} ({:.2} %)",
        100.0 * err(coarse),
        100.0 * err(mid),
        100.0 * err(fine)
    );
    assert!(err(fine) < 0.01, "40x4x4 error {:.3} %", 100.0 * err(fine));
    assert!(err(fine) < err(mid) && err(mid) < err(coarse), "refinement must reduce the error");
}

/// Thick-walled cylinder r = 10..20 mm under internal pressure 100 MPa, plane strain (u_z = 0),
/// a 30° sector with frictionless supports on both cut planes (the 30° plane's normal is oblique).
/// Lamé: u_r(r) = (1+ν) p a² / (E (b²−a²)) · ((1−2ν) r + b²/r), σ_θθ(a) = p (b²+a²)/(b²−a²).
fn lame(div: [usize; 3]) -> (f64, f64, f64, f64) {
    let (a, b, p, ang) = (10.0, 20.0, 100.0, 30.0f64);
    let m = steel();
    let mesh =
        cylinder_sector_mesh(a, b, ang, 2.0, &GridOptions { divisions: div, order: TetOrder::Quadratic })
            .unwrap();
    let mut model = one_body(mesh, m.clone());
    let t = ang.to_radians();
    let n30 = Vector3::new(-t.sin(), t.cos(), 0.0);
    let pts = model.mesh.nodes().to_vec();
    for (i, q) in pts.iter().enumerate() {
        let i = i as u32;
        model.fixed.push(FixedDof { node: i, axis: 2, value_mm: 0.0 });
        if q.y.abs() < 1e-9 {
            model.normal_supports.push(NormalSupport { node: i, normal: Vector3::new(0.0, 1.0, 0.0) });
        }
        if q.coords.dot(&n30).abs() < 1e-9 {
            model.normal_supports.push(NormalSupport { node: i, normal: n30 });
        }
    }
    let bore = select_faces(&model.mesh, &boundary_faces(&model.mesh), |q| {
        ((q.x * q.x + q.y * q.y).sqrt() - a).abs() < 1e-9
    });
    model.forces = pressure_loads(&model.mesh, &bore, p);
    let sol = solve(&model, &SolveOptions::default(), &NoProgress).unwrap();
    let field = stress_field(&model, &sol.displacement_mm).unwrap();
    let (e, nu) = (m.youngs_mpa, m.poisson);
    let ur_exact = (1.0 + nu) * p * a * a / (e * (b * b - a * a)) * ((1.0 - 2.0 * nu) * a + b * b / a);
    let hoop_exact = p * (b * b + a * a) / (b * b - a * a);
    // Worst relative errors over the bore nodes.
    let (mut eu, mut es) = (0.0f64, 0.0f64);
    for (i, q) in pts.iter().enumerate() {
        let r = (q.x * q.x + q.y * q.y).sqrt();
        if (r - a).abs() > 1e-9 {
            continue;
        }
        let er = Vector3::new(q.x / r, q.y / r, 0.0);
        let et = Vector3::new(-q.y / r, q.x / r, 0.0);
        let ur = sol.displacement_mm[i].dot(&er);
        let s = field.nodal_stress_mpa[i];
        let sm = jawcad_core::Matrix3::new(s[0], s[3], s[5], s[3], s[1], s[4], s[5], s[4], s[2]);
        let hoop = et.dot(&(sm * et));
        eu = eu.max((ur - ur_exact).abs() / ur_exact);
        es = es.max((hoop - hoop_exact).abs() / hoop_exact);
        // The support keeps the cut-plane nodes on their planes.
        if q.y.abs() < 1e-9 {
            assert!(sol.displacement_mm[i].y.abs() < 1e-15);
        }
    }
    (eu, es, ur_exact, hoop_exact)
}

#[test]
fn thick_cylinder_matches_lame() {
    let (eu1, es1, ur, hoop) = lame([2, 2, 1]);
    let (eu2, es2, _, _) = lame([4, 4, 1]);
    let (eu3, es3, _, _) = lame([8, 8, 1]);
    println!(
        "Lamé: u_r(a) = {ur:.6} mm, σθθ(a) = {hoop:.3} MPa; max errors at the bore (u_r / nodal σθθ): \
         2x2: {:.3} % / {:.3} %, 4x4: {:.3} % / {:.3} %, 8x8: {:.3} % / {:.3} %",
        100.0 * eu1,
        100.0 * es1,
        100.0 * eu2,
        100.0 * es2,
        100.0 * eu3,
        100.0 * es3
    );
    assert!(eu3 < 5e-4, "radial displacement error {:.3} %", 100.0 * eu3);
    assert!(es3 < 0.01, "hoop stress error {:.3} %", 100.0 * es3);
    assert!(es3 < es2 && es2 < es1 && eu3 < eu2 && eu2 < eu1);
}

/// Kirsch: infinite plate with a hole of radius a under remote σ along x; the exact stress field
/// (polar r, θ) is imposed as traction on the outer edges of a quarter plate, so the finite plate
/// has the Kirsch solution and the stress at (0, a) converges to 3σ.
fn kirsch_stress(q: &Point3, a: f64, sig: f64) -> jawcad_core::Matrix3 {
    let r = (q.x * q.x + q.y * q.y).sqrt();
    let th = q.y.atan2(q.x);
    let (c2, s2) = ((2.0 * th).cos(), (2.0 * th).sin());
    let (a2, a4) = (a * a / (r * r), a.powi(4) / r.powi(4));
    let srr = 0.5 * sig * (1.0 - a2) + 0.5 * sig * (1.0 - 4.0 * a2 + 3.0 * a4) * c2;
    let stt = 0.5 * sig * (1.0 + a2) - 0.5 * sig * (1.0 + 3.0 * a4) * c2;
    let srt = -0.5 * sig * (1.0 + 2.0 * a2 - 3.0 * a4) * s2;
    let (c, s) = (th.cos(), th.sin());
    let sxx = srr * c * c + stt * s * s - 2.0 * srt * s * c;
    let syy = srr * s * s + stt * c * c + 2.0 * srt * s * c;
    let sxy = (srr - stt) * s * c + srt * (c * c - s * s);
    jawcad_core::Matrix3::new(sxx, sxy, 0.0, sxy, syy, 0.0, 0.0, 0.0, 0.0)
}

fn kirsch(div: [usize; 3]) -> f64 {
    let (a, w, sig) = (1.0, 5.0, 100.0);
    let mesh =
        plate_with_hole_mesh(a, w, w, 0.5, 1.6, &GridOptions { divisions: div, order: TetOrder::Quadratic })
            .unwrap();
    let mut model = one_body(mesh, steel());
    let pts = model.mesh.nodes().to_vec();
    for (i, q) in pts.iter().enumerate() {
        let i = i as u32;
        model.fixed.push(FixedDof { node: i, axis: 2, value_mm: 0.0 });
        if q.x.abs() < 1e-9 {
            model.normal_supports.push(NormalSupport { node: i, normal: Vector3::new(1.0, 0.0, 0.0) });
        }
        if q.y.abs() < 1e-9 {
            model.normal_supports.push(NormalSupport { node: i, normal: Vector3::new(0.0, 1.0, 0.0) });
        }
    }
    let outer = select_faces(&model.mesh, &boundary_faces(&model.mesh), |q| {
        (q.x - w).abs() < 1e-9 || (q.y - w).abs() < 1e-9
    });
    let outer: Vec<_> = outer
        .into_iter()
        .filter(|f| {
            let c = f.corners.map(|i| pts[i as usize]);
            c.iter().all(|q| (q.x - w).abs() < 1e-9) || c.iter().all(|q| (q.y - w).abs() < 1e-9)
        })
        .collect();
    model.forces = traction_loads(&model.mesh, &outer, |x, n| kirsch_stress(&x, a, sig) * n);
    let sol = solve(&model, &SolveOptions::default(), &NoProgress).unwrap();
    let field = stress_field(&model, &sol.displacement_mm).unwrap();
    // The corner node at the top of the hole on the z = 0 face (a corner of several elements).
    let top = pts.iter().position(|q| (q - Point3::new(0.0, a, 0.0)).norm() < 1e-9).unwrap();
    field.nodal_stress_mpa[top][0] / sig
}

#[test]
fn plate_with_hole_converges_to_the_kirsch_factor() {
    let k: Vec<f64> = [[4, 8, 1], [8, 16, 1], [16, 32, 1]].iter().map(|&d| kirsch(d)).collect();
    let err: Vec<f64> = k.iter().map(|v| (v - 3.0).abs() / 3.0).collect();
    println!("Kirsch Kt (exact 3): {k:?}, relative errors {err:?}");
    assert!(err[0] > err[1] && err[1] > err[2], "errors must decrease: {err:?}");
    assert!(err[2] < 0.005, "finest mesh error {:.3} %", 100.0 * err[2]);
}

#[test]
fn solvers_orderings_and_thread_counts_agree() {
    let mesh = box_mesh(
        Point3::origin(),
        [40.0, 8.0, 8.0],
        &GridOptions { divisions: [10, 2, 2], order: TetOrder::Quadratic },
    )
    .unwrap();
    let mut model = one_body(mesh, Material::ti6al7nb());
    for i in 0..model.mesh.num_nodes() as u32 {
        if model.mesh.nodes()[i as usize].x < 1e-9 {
            model.fix_node(i);
        }
    }
    let end = select_faces(&model.mesh, &boundary_faces(&model.mesh), |q| (q.x - 40.0).abs() < 1e-9);
    model.forces = traction_loads(&model.mesh, &end, |_, _| Vector3::new(0.0, 1.0, -2.0));
    let run = |threads: usize, opts: SolveOptions| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| solve(&model, &opts, &NoProgress).unwrap())
    };
    let direct = SolveOptions { solver: SolverKind::Cholesky, ..Default::default() };
    let nd = run(1, direct);
    let nd2 = run(2, direct);
    let nd3 = run(3, direct);
    for (a, b) in nd
        .displacement_mm
        .iter()
        .zip(&nd2.displacement_mm)
        .chain(nd.displacement_mm.iter().zip(&nd3.displacement_mm))
    {
        assert_eq!(a, b, "results differ with the thread count");
    }
    let amd = run(2, SolveOptions { ordering: Ordering::Amd, ..direct });
    let cg = run(
        2,
        SolveOptions {
            solver: SolverKind::Cg,
            preconditioner: Preconditioner::BlockJacobi,
            cg_rel_tol: 1e-12,
            ..Default::default()
        },
    );
    let cgj = run(
        2,
        SolveOptions {
            solver: SolverKind::Cg,
            preconditioner: Preconditioner::Jacobi,
            cg_rel_tol: 1e-12,
            ..Default::default()
        },
    );
    let cg1 = run(
        1,
        SolveOptions {
            solver: SolverKind::Cg,
            preconditioner: Preconditioner::BlockJacobi,
            cg_rel_tol: 1e-12,
            ..Default::default()
        },
    );
    let pmg_opts = SolveOptions {
        solver: SolverKind::Cg,
        preconditioner: Preconditioner::PMultigrid,
        cg_rel_tol: 1e-12,
        ..Default::default()
    };
    let pmg = run(2, pmg_opts);
    let pmg1 = run(1, pmg_opts);
    let (it_pmg, it_bj) = (pmg.report.cg_iterations.unwrap(), cg.report.cg_iterations.unwrap());
    assert!(it_pmg * 3 < it_bj, "p-multigrid {it_pmg} iterations vs block Jacobi {it_bj}");
    for (a, b) in pmg.displacement_mm.iter().zip(&pmg1.displacement_mm) {
        assert_eq!(a, b, "p-multigrid CG results differ with the thread count");
    }
    let scale = nd.displacement_mm.iter().fold(0.0f64, |m, u| m.max(u.norm()));
    for other in [&amd, &cg, &cgj, &pmg] {
        let d = nd
            .displacement_mm
            .iter()
            .zip(&other.displacement_mm)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).norm()));
        assert!(d < 1e-8 * scale, "{d} vs scale {scale} ({:?})", other.report.solver);
    }
    for (a, b) in cg.displacement_mm.iter().zip(&cg1.displacement_mm) {
        assert_eq!(a, b, "CG results differ with the thread count");
    }
    assert!(nd.report.nnz_l > 0 && nd.report.relative_residual < 1e-11, "{:?}", nd.report);
    // Results: the body's maxima and safety factor (yield 800 MPa).
    let f = stress_field(&model, &nd.displacement_mm).unwrap();
    let rep = results_report(&model, &nd.displacement_mm, &f);
    let b = &rep.bodies[0];
    let vm_max = f.nodal_von_mises_mpa.iter().fold(0.0f64, |m, &v| m.max(v));
    assert_eq!(b.max_nodal_von_mises_mpa, vm_max);
    assert_eq!(b.max_element_von_mises_mpa, f.element_von_mises_mpa.iter().fold(0.0f64, |m, &v| m.max(v)));
    let worst = b.max_nodal_von_mises_mpa.max(b.max_element_von_mises_mpa);
    assert!((b.safety_factor.unwrap() - 800.0 / worst).abs() < 1e-12);
    assert!(von_mises(&f.nodal_stress_mpa[b.max_node as usize]) == vm_max);
    let json = serde_json::to_string(&rep).unwrap();
    assert!(json.contains("safety_factor"));
    assert!(serde_json::to_string(&nd.report).unwrap().contains("nnz_l"));
}

/// Orderings computed at the same time on several threads give the same factor and displacements
/// as one computed alone: METIS keeps its random state in process-wide statics, so the solver
/// must not call it from two threads at once (a race that once made CI flaky).
#[test]
fn concurrent_solves_are_bitwise_identical() {
    let mesh = box_mesh(
        Point3::origin(),
        [30.0, 6.0, 6.0],
        &GridOptions { divisions: [12, 3, 3], order: TetOrder::Linear },
    )
    .unwrap();
    let mut model = one_body(mesh, Material::ti6al7nb());
    for i in 0..model.mesh.num_nodes() as u32 {
        if model.mesh.nodes()[i as usize].x < 1e-9 {
            model.fix_node(i);
        }
    }
    let end = select_faces(&model.mesh, &boundary_faces(&model.mesh), |q| (q.x - 30.0).abs() < 1e-9);
    model.forces = traction_loads(&model.mesh, &end, |_, _| Vector3::new(0.0, 0.5, -1.0));
    let opts = SolveOptions { solver: SolverKind::Cholesky, ..Default::default() };
    let alone = solve(&model, &opts, &NoProgress).unwrap().displacement_mm;
    let together: Vec<Vec<Vec<Vector3>>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..4)
            .map(|_| {
                s.spawn(|| {
                    (0..6).map(|_| solve(&model, &opts, &NoProgress).unwrap().displacement_mm).collect()
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for run in together.iter().flatten() {
        assert_eq!(run, &alone, "a solve run beside others differs from one run alone");
    }
}
