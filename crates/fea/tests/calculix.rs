//! Cross-check against CalculiX (Debian `calculix-ccx` 2.20): the same model written with
//! `write_inp`, solved by `ccx -i job` in a temporary folder and read back with `read_frd`, against
//! our `solve` and nodal stresses. The criterion is the maximum nodal von Mises stress
//! within 2 %; displacements are compared too. CalculiX prints six significant digits.
//! Skips (with a printed reason) when `ccx` is not on PATH.

use std::path::Path;
use std::process::Command;

use jawcad_core::{NoProgress, Point3, Provenance, Vector3};
use jawcad_fea::contact::{contact_candidates, solve_with_contact, ContactPair, ContactSpec};
use jawcad_fea::structured::{box_mesh, GridOptions};
use jawcad_fea::tie::{add_tie, add_tie_with, TieMethod, TieOptions};
use jawcad_fea::{
    boundary_faces, read_frd, select_faces, solve, stress_field, traction_loads, write_inp, Body, FixedDof,
    FrdResults, InpOptions, Material, Model, NormalSupport, SolveOptions, TetOrder,
};

fn ccx_available() -> bool {
    match Command::new("ccx").arg("-v").output() {
        Ok(_) => true,
        Err(e) => {
            println!(
                "skipping the CalculiX cross-check: `ccx` cannot be run ({e}); install Debian's calculix-ccx"
            );
            false
        }
    }
}

fn run_ccx(model: &Model, opts: &InpOptions) -> FrdResults {
    let dir = tempfile::tempdir().unwrap();
    let inp = dir.path().join("job.inp");
    write_inp(&inp, model, opts).unwrap();
    let out = Command::new("ccx").arg("-i").arg("job").current_dir(dir.path()).output().unwrap();
    let log = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && !log.contains("*ERROR"), "ccx failed:\n{log}");
    read_frd(&dir.path().join(Path::new("job.frd"))).unwrap()
}

/// Von Mises stress of `[xx, yy, zz, xy, yz, zx]` (written out here, independent of the crate's).
fn mises(s: &[f64; 6]) -> f64 {
    let [xx, yy, zz, xy, yz, zx] = *s;
    (0.5 * ((xx - yy).powi(2) + (yy - zz).powi(2) + (zz - xx).powi(2)) + 3.0 * (xy * xy + yz * yz + zx * zx))
        .sqrt()
}

struct Comparison {
    disp_rel: f64,
    vm_ours: f64,
    vm_ccx: f64,
}

fn compare(name: &str, model: &Model, frd: &FrdResults, u: &[Vector3]) -> Comparison {
    let nn = model.mesh.num_nodes();
    let uc = frd.displacements(nn).unwrap();
    let umax = u.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let du = u.iter().zip(&uc).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
    let field = stress_field(model, u).unwrap();
    let vm_ours = field.nodal_stress_mpa.iter().map(mises).fold(0.0, f64::max);
    let vm_ccx = frd.stresses(nn).unwrap().iter().map(mises).fold(0.0, f64::max);
    let c = Comparison { disp_rel: du / umax, vm_ours, vm_ccx };
    println!(
        "{name}: {nn} nodes, max |u| {umax:.6e} mm, max |u - u_ccx| / max |u| = {:.2e}; max nodal von Mises {:.6} MPa (ours) vs {:.6} MPa (CalculiX), {:+.3e} relative",
        c.disp_rel,
        vm_ours,
        vm_ccx,
        vm_ours / vm_ccx - 1.0
    );
    c
}

/// The criterion is 2 % on the maximum nodal von Mises stress; the two solvers discretise
/// identically (same elements, 4-point rule, CalculiX's extrapolation), so the stresses agree to
/// CalculiX's printed precision (measured ~1e-5) and the test holds them to 1e-4.
fn assert_close(c: &Comparison, disp_tol: f64) {
    assert!(c.disp_rel < disp_tol, "displacements differ by {:.3e}", c.disp_rel);
    assert!((c.vm_ours - c.vm_ccx).abs() < 0.02 * c.vm_ccx, "von Mises {} vs {}", c.vm_ours, c.vm_ccx);
    assert!((c.vm_ours - c.vm_ccx).abs() < 1e-4 * c.vm_ccx, "von Mises {} vs {}", c.vm_ours, c.vm_ccx);
}

fn ti() -> Material {
    Material::ti6al7nb()
}

/// A 40 × 4 × 4 mm cantilever clamped at x = 0 with a 10 N downward tip traction.
fn cantilever(order: TetOrder, divisions: [usize; 3]) -> Model {
    let mesh = box_mesh(Point3::origin(), [40.0, 4.0, 4.0], &GridOptions { divisions, order }).unwrap();
    let mut model = Model::new(mesh, vec![Body { name: "beam".into(), material: ti() }]).unwrap();
    let x = model.mesh.nodes().to_vec();
    for (n, p) in x.iter().enumerate() {
        if p.x == 0.0 {
            model.fix_node(n as u32);
        }
    }
    let faces = boundary_faces(&model.mesh);
    let tip = select_faces(&model.mesh, &faces, |p| p.x == 40.0);
    model.forces = traction_loads(&model.mesh, &tip, |_, _| Vector3::new(0.0, 0.0, -10.0 / 16.0));
    model
}

#[test]
fn cantilever_matches_calculix_for_both_element_orders() {
    if !ccx_available() {
        return;
    }
    for (order, div) in [(TetOrder::Quadratic, [10, 2, 2]), (TetOrder::Linear, [20, 4, 4])] {
        let model = cantilever(order, div);
        let sol = solve(&model, &SolveOptions::default(), &NoProgress).unwrap();
        let prov = Provenance::new("test cantilever", serde_json::json!({"order": format!("{order:?}")}));
        let frd = run_ccx(&model, &InpOptions { provenance: Some(prov), ..Default::default() });
        let c = compare(&format!("cantilever {order:?}"), &model, &frd, &sol.displacement_mm);
        assert_close(&c, 1e-4);
    }
}

/// Two non-matching bodies tied at x = 20 (`*EQUATION` per slave dof), clamped at x = 0 and bent
/// by a tip load; and a normal support (three-term `*EQUATION`) on an oblique direction.
#[test]
fn tied_bodies_and_normal_supports_match_calculix() {
    if !ccx_available() {
        return;
    }
    let order = TetOrder::Quadratic;
    let a =
        box_mesh(Point3::origin(), [20.0, 4.0, 4.0], &GridOptions { divisions: [6, 3, 3], order }).unwrap();
    let b =
        box_mesh(Point3::new(20.0, 0.0, 0.0), [20.0, 4.0, 4.0], &GridOptions { divisions: [4, 2, 2], order })
            .unwrap();
    let mut mesh = a;
    mesh.append(&b, 1).unwrap();
    let bone = Material::cortical_bone_plate_paper();
    let mut model = Model::new(
        mesh,
        vec![
            Body { name: "plate-part".into(), material: ti() },
            Body { name: "bone part".into(), material: bone },
        ],
    )
    .unwrap();
    let rep = add_tie(&mut model, 0, 1, &TieOptions { tolerance_mm: 1e-6 }).unwrap();
    assert_eq!(rep.tied_nodes, 49);
    let x = model.mesh.nodes().to_vec();
    for (n, p) in x.iter().enumerate() {
        if p.x == 0.0 {
            model.fix_node(n as u32);
        }
    }
    let faces = boundary_faces(&model.mesh);
    let tip = select_faces(&model.mesh, &faces, |p| p.x == 40.0);
    model.forces = traction_loads(&model.mesh, &tip, |_, _| Vector3::new(0.0, 2.0 / 16.0, -10.0 / 16.0));
    let sol = solve(&model, &SolveOptions::default(), &NoProgress).unwrap();
    let frd = run_ccx(&model, &InpOptions::default());
    assert_close(&compare("tied Tet10", &model, &frd, &sol.displacement_mm), 1e-4);

    // A sliding support under the tip's lower edge, normal (0, 0.6, 0.8).
    for (n, p) in x.iter().enumerate() {
        if p.x == 40.0 && p.z == 0.0 {
            model.normal_supports.push(NormalSupport { node: n as u32, normal: Vector3::new(0.0, 0.6, 0.8) });
        }
    }
    let sol = solve(&model, &SolveOptions::default(), &NoProgress).unwrap();
    // The support holds: u·n = 0 at the supported nodes.
    for s in &model.normal_supports {
        assert!(sol.displacement_mm[s.node as usize].dot(&s.normal).abs() < 1e-12);
    }
    let frd = run_ccx(&model, &InpOptions::default());
    assert_close(&compare("tied Tet10 + normal support", &model, &frd, &sol.displacement_mm), 1e-4);

    // The dual mortar tie of the same bodies: its MPCs have many master terms each.
    model.mpcs.clear();
    let rep =
        add_tie_with(&mut model, 0, 1, &TieOptions { tolerance_mm: 1e-6 }, TieMethod::DualMortar).unwrap();
    assert_eq!((rep.tied_nodes, rep.mortar_nodes), (49, 49));
    let sol = solve(&model, &SolveOptions::default(), &NoProgress).unwrap();
    let frd = run_ccx(&model, &InpOptions::default());
    assert_close(&compare("mortar-tied Tet10 + normal support", &model, &frd, &sol.displacement_mm), 1e-4);
}

fn stacked_blocks(order: TetOrder, slave_div: [usize; 3], uz_top: f64) -> Model {
    let a =
        box_mesh(Point3::origin(), [10.0, 10.0, 5.0], &GridOptions { divisions: [3, 3, 2], order }).unwrap();
    let b =
        box_mesh(Point3::new(0.0, 0.0, 5.0), [10.0, 10.0, 5.0], &GridOptions { divisions: slave_div, order })
            .unwrap();
    let mut mesh = a;
    mesh.append(&b, 1).unwrap();
    let m = Material::new("soft", 1000.0, 0.3, None).unwrap();
    let mut model = Model::new(
        mesh,
        vec![Body { name: "bone".into(), material: m.clone() }, Body { name: "plate".into(), material: m }],
    )
    .unwrap();
    let x = model.mesh.nodes().to_vec();
    let body_of = {
        let mut v = vec![0u32; x.len()];
        for e in 0..model.mesh.num_elements() {
            for &n in model.mesh.element(e) {
                v[n as usize] = model.mesh.body()[e];
            }
        }
        v
    };
    for (n, p) in x.iter().enumerate() {
        let n32 = n as u32;
        if p.z == 0.0 {
            model.fixed.push(FixedDof { node: n32, axis: 2, value_mm: 0.0 });
        }
        if p.z == 10.0 {
            model.fixed.push(FixedDof { node: n32, axis: 2, value_mm: uz_top });
        }
        let z_end = if body_of[n] == 0 { 0.0 } else { 10.0 };
        if p.z == z_end && p.y == 0.0 && (p.x == 0.0 || p.x == 10.0) {
            if p.x == 0.0 {
                model.fixed.push(FixedDof { node: n32, axis: 0, value_mm: 0.0 });
            }
            model.fixed.push(FixedDof { node: n32, axis: 1, value_mm: 0.0 });
        }
    }
    model
}

/// Penalty terms become SPRINGA elements on auxiliary nodes bound by `*EQUATION`: the final linear
/// system of our contact solve (its active penalties added to the model), solved by CalculiX.
#[test]
fn penalty_springs_match_calculix() {
    if !ccx_available() {
        return;
    }
    let spec = ContactSpec {
        pairs: vec![ContactPair {
            slave_body: 1,
            master_body: 0,
            search_distance_mm: 0.5,
            penalty_mpa_per_mm: 10_000.0,
            max_normal_angle_deg: 60.0,
            friction_coefficient: 0.0,
        }],
        max_iterations: 10,
    };
    let model = stacked_blocks(TetOrder::Linear, [4, 4, 2], -0.01);
    let (sol, rep) = solve_with_contact(&model, &spec, &SolveOptions::default(), &NoProgress).unwrap();
    assert!(rep.converged && rep.active_pairs > 0);
    let mut linear = model.clone();
    for c in contact_candidates(&model.mesh, &spec).unwrap() {
        if c.gap_mm(&sol.displacement_mm) < 0.0 {
            linear.penalties.push(c.penalty());
        }
    }
    assert_eq!(linear.penalties.len(), rep.active_pairs);
    let frd = run_ccx(&linear, &InpOptions::default());
    assert_close(&compare("contact penalties as springs", &linear, &frd, &sol.displacement_mm), 1e-4);
}

/// The contact pair exported as CalculiX surface-to-surface contact (linear pressure-overclosure
/// with our penalty slope), solved by CalculiX's own contact algorithm, against our active-set
/// penalty solve and the closed form p = δ / (H₁/E + H₂/E + 1/K) of the two blocks in series.
#[test]
fn frictionless_contact_pair_matches_calculix_surface_to_surface_contact() {
    if !ccx_available() {
        return;
    }
    let k = 10_000.0;
    let pair = ContactPair {
        slave_body: 1,
        master_body: 0,
        search_distance_mm: 0.5,
        penalty_mpa_per_mm: k,
        max_normal_angle_deg: 60.0,
        friction_coefficient: 0.0,
    };
    for order in [TetOrder::Linear, TetOrder::Quadratic] {
        let model = stacked_blocks(order, [4, 4, 2], -0.01);
        let spec = ContactSpec { pairs: vec![pair], max_iterations: 10 };
        let (sol, _) = solve_with_contact(&model, &spec, &SolveOptions::default(), &NoProgress).unwrap();
        let frd = run_ccx(&model, &InpOptions { contact: vec![pair], ..Default::default() });
        let p = 0.01 / (5.0 / 1000.0 + 5.0 / 1000.0 + 1.0 / k);
        let nn = model.mesh.num_nodes();
        let s_ccx = frd.stresses(nn).unwrap();
        let field = stress_field(&model, &sol.displacement_mm).unwrap();
        // Mean σ_zz over the nodes of the top face (z = 10), far from the contact zone.
        let top: Vec<usize> = (0..nn).filter(|&n| model.mesh.nodes()[n].z == 10.0).collect();
        let mean = |s: &dyn Fn(usize) -> f64| top.iter().map(|&n| s(n)).sum::<f64>() / top.len() as f64;
        let (ours, ccx) = (mean(&|n| field.nodal_stress_mpa[n][2]), mean(&|n| s_ccx[n][2]));
        println!("contact {order:?}: mean sigma_zz on the top face {ours:.6} MPa (ours) vs {ccx:.6} MPa (CalculiX); closed form {:.6}", -p);
        assert!((ours + p).abs() < 1e-6 * p, "ours {ours} vs {}", -p);
        assert!((ccx + p).abs() < 0.02 * p, "CalculiX {ccx} vs {}", -p);
    }
}
