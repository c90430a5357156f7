//! Interfaces and export of jawcad-fea: VTU read-back, tied non-matching meshes against the
//! closed-form uniaxial solution, and frictionless penalty contact against the closed-form
//! series-spring solution.

use std::path::Path;

use jawcad_core::{NoProgress, Point3, Provenance, Vector3};
use jawcad_fea::contact::{contact_candidates, solve_with_contact, ContactPair, ContactSpec};
use jawcad_fea::structured::{box_mesh, GridOptions};
use jawcad_fea::tie::{add_tie, add_tie_with, tie_bodies, TieMethod, TieOptions};
use jawcad_fea::vtu::{write_vtu, VtuField, VTK_QUADRATIC_TETRA, VTK_TETRA};
use jawcad_fea::{
    boundary_faces, solve, stress_field, Body, FeaError, FixedDof, Material, Model, SolveOptions, TetMesh,
    TetOrder,
};

fn material() -> Material {
    Material::new("test", 1000.0, 0.3, None).unwrap()
}

fn two_body(a: TetMesh, b: &TetMesh) -> Model {
    let mut m = a;
    m.append(b, 1).unwrap();
    Model::new(
        m,
        vec![
            Body { name: "a".into(), material: material() },
            Body { name: "b".into(), material: material() },
        ],
    )
    .unwrap()
}

fn nodes_where(model: &Model, pred: impl Fn(&Point3) -> bool, body: Option<u32>) -> Vec<u32> {
    let mesh = &model.mesh;
    let mut in_body = vec![body.is_none(); mesh.num_nodes()];
    if let Some(b) = body {
        for e in 0..mesh.num_elements() {
            if mesh.body()[e] == b {
                for &v in mesh.element(e) {
                    in_body[v as usize] = true;
                }
            }
        }
    }
    (0..mesh.num_nodes() as u32).filter(|&n| in_body[n as usize] && pred(&mesh.nodes()[n as usize])).collect()
}

fn fix(model: &mut Model, node: u32, axis: u8, value_mm: f64) {
    model.fixed.push(FixedDof { node, axis, value_mm });
}

// ---------------------------------------------------------------------------------------------
// VTU

/// Standard base64 decoding (RFC 4648), for reading back what the writer encoded.
fn b64_decode(s: &str) -> Vec<u8> {
    let val = |c: u8| -> u32 {
        match c {
            b'A'..=b'Z' => (c - b'A') as u32,
            b'a'..=b'z' => (c - b'a') as u32 + 26,
            b'0'..=b'9' => (c - b'0') as u32 + 52,
            b'+' => 62,
            b'/' => 63,
            _ => panic!("bad base64 {c}"),
        }
    };
    let bytes: Vec<u8> = s.bytes().filter(|c| !c.is_ascii_whitespace()).collect();
    let mut out = Vec::new();
    for ch in bytes.chunks(4) {
        let pad = ch.iter().filter(|&&c| c == b'=').count();
        let n = ch.iter().take(4 - pad).enumerate().fold(0u32, |n, (i, &c)| n | (val(c) << (18 - 6 * i)));
        let b = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        out.extend_from_slice(&b[..3 - pad]);
    }
    out
}

/// The decoded payload of the `DataArray` whose opening tag contains `key`, checking the UInt64
/// byte-count header.
fn data_array(xml: &str, key: &str) -> (String, Vec<u8>) {
    let start = xml.find(key).unwrap_or_else(|| panic!("no {key}"));
    let tag_start = xml[..start].rfind("<DataArray").unwrap();
    let tag_end = start + xml[start..].find('>').unwrap();
    let body_end = tag_end + xml[tag_end..].find("</DataArray>").unwrap();
    let raw = b64_decode(&xml[tag_end + 1..body_end]);
    let n = u64::from_le_bytes(raw[..8].try_into().unwrap()) as usize;
    assert_eq!(n, raw.len() - 8, "byte-count header of {key}");
    (xml[tag_start..=tag_end].to_string(), raw[8..].to_vec())
}

fn f64s(b: &[u8]) -> Vec<f64> {
    b.chunks(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect()
}

#[test]
fn vtu_reads_back_with_counts_types_and_values() {
    let dir = tempfile::tempdir().unwrap();
    for order in [TetOrder::Linear, TetOrder::Quadratic] {
        let mesh = box_mesh(
            Point3::new(1.0, 2.0, 3.0),
            [3.0, 2.0, 1.0],
            &GridOptions { divisions: [3, 2, 1], order },
        )
        .unwrap();
        let mut mesh2 = mesh.clone();
        mesh2.append(&mesh, 1).unwrap();
        let (nn, ne) = (mesh2.num_nodes(), mesh2.num_elements());
        let disp: Vec<Vector3> =
            mesh2.nodes().iter().map(|p| Vector3::new(p.x * 1e-3, -p.y, p.z + 0.5)).collect();
        let vm: Vec<f64> = (0..ne).map(|e| e as f64 * 0.25 - 1.0).collect();
        let tens: Vec<[f64; 6]> = (0..ne).map(|e| [e as f64, 1.0, 2.0, 3.0, 4.0, -(e as f64)]).collect();
        let path = dir.path().join(format!("m{order:?}.vtu"));
        let prov = Provenance::new("test vtu -- export", serde_json::json!({"order": format!("{order:?}")}));
        write_vtu(
            &path,
            &mesh2,
            &[
                VtuField::vector("displacement_mm", &disp),
                VtuField::scalar("x", mesh2.nodes().iter().map(|p| p.x).collect()),
            ],
            &[VtuField::scalar("von_mises_mpa", vm.clone()), VtuField::tensor("stress_mpa", &tens)],
            &prov,
        )
        .unwrap();
        // For the peer check with VTK (tools/reference/vtu_readback.py): keep a copy on request.
        if let Some(dir) = std::env::var_os("JAWCAD_VTU_KEEP") {
            std::fs::copy(&path, Path::new(&dir).join(path.file_name().unwrap())).unwrap();
        }
        let xml = std::fs::read_to_string(&path).unwrap();
        assert!(xml.starts_with("<?xml"));
        assert!(xml.contains(&format!("NumberOfPoints=\"{nn}\" NumberOfCells=\"{ne}\"")));
        let comment = &xml[xml.find("<!--").unwrap() + 4..xml.find("-->").unwrap()];
        assert!(!comment.contains("--") && comment.contains("test vtu"), "{comment}");

        let (tag, pts) = data_array(&xml, "type=\"Float64\" NumberOfComponents=\"3\"");
        assert!(tag.contains("Float64"));
        let pts = f64s(&pts);
        assert_eq!(pts.len(), 3 * nn);
        for (i, p) in mesh2.nodes().iter().enumerate() {
            assert_eq!([pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]], [p.x, p.y, p.z]);
        }
        let (_, conn) = data_array(&xml, "Name=\"connectivity\"");
        let conn: Vec<u32> =
            conn.chunks(8).map(|c| i64::from_le_bytes(c.try_into().unwrap()) as u32).collect();
        assert_eq!(conn, mesh2.elements());
        let (_, offs) = data_array(&xml, "Name=\"offsets\"");
        let npe = order.nodes_per_element() as i64;
        let offs: Vec<i64> = offs.chunks(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect();
        assert_eq!(offs.len(), ne);
        assert_eq!(*offs.last().unwrap(), npe * ne as i64);
        let (_, types) = data_array(&xml, "Name=\"types\"");
        let want = if order == TetOrder::Linear { VTK_TETRA } else { VTK_QUADRATIC_TETRA };
        assert_eq!(types, vec![want; ne]);
        assert_eq!(want, if order == TetOrder::Linear { 10 } else { 24 });
        let (tag, body) = data_array(&xml, "Name=\"body\"");
        assert!(tag.contains("Int32"));
        let body: Vec<u32> =
            body.chunks(4).map(|c| i32::from_le_bytes(c.try_into().unwrap()) as u32).collect();
        assert_eq!(body, mesh2.body());
        let (tag, d) = data_array(&xml, "Name=\"displacement_mm\"");
        assert!(tag.contains("NumberOfComponents=\"3\""));
        let d = f64s(&d);
        assert_eq!(d[3 * 5..3 * 6], [disp[5].x, disp[5].y, disp[5].z]);
        assert_eq!(f64s(&data_array(&xml, "Name=\"von_mises_mpa\"").1), vm);
        let (tag, t) = data_array(&xml, "Name=\"stress_mpa\"");
        assert!(tag.contains("NumberOfComponents=\"6\""));
        assert_eq!(f64s(&t)[6 * 7..6 * 8], tens[7]);
    }
}

#[test]
fn vtu_rejects_fields_of_the_wrong_length() {
    let mesh =
        box_mesh(Point3::origin(), [1.0; 3], &GridOptions { divisions: [1, 1, 1], order: TetOrder::Linear })
            .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.vtu");
    let prov = Provenance::new("test", serde_json::Value::Null);
    let err = write_vtu(&path, &mesh, &[VtuField::scalar("s", vec![0.0; 3])], &[], &prov).unwrap_err();
    assert!(
        matches!(err, FeaError::InvalidField { .. }) && err.to_string().contains("expected 8 nodes"),
        "{err}"
    );
    let err = write_vtu(&path, &mesh, &[], &[VtuField::scalar("body", vec![0.0; 6])], &prov).unwrap_err();
    assert!(err.to_string().contains("reserved"), "{err}");
    assert!(!path.exists());
}

// ---------------------------------------------------------------------------------------------
// Ties

/// Two boxes of the same material end to end, tied at x = L and stretched by δ at x = 2L with free
/// lateral contraction. The exact solution is linear: σ_xx = E δ / 2L everywhere, the other
/// components zero, the lateral displacement −ν ε y.
fn tied_boxes(order: TetOrder, slave_div: [usize; 3], master_div: [usize; 3]) -> (Model, f64) {
    tied_boxes_with(order, slave_div, master_div, TieMethod::NodeToSurface)
}

fn tied_boxes_with(
    order: TetOrder,
    slave_div: [usize; 3],
    master_div: [usize; 3],
    method: TieMethod,
) -> (Model, f64) {
    let l = 20.0;
    let a = box_mesh(Point3::origin(), [l, 4.0, 4.0], &GridOptions { divisions: slave_div, order }).unwrap();
    let b = box_mesh(Point3::new(l, 0.0, 0.0), [l, 4.0, 4.0], &GridOptions { divisions: master_div, order })
        .unwrap();
    let mut model = two_body(a, &b);
    let rep = add_tie_with(&mut model, 0, 1, &TieOptions { tolerance_mm: 1e-6 }, method).unwrap();
    // Every node of the slave's interface face is tied (by the mortar, if chosen).
    let per_side = |d: usize| if order == TetOrder::Linear { d + 1 } else { 2 * d + 1 };
    assert_eq!(rep.tied_nodes, per_side(slave_div[1]) * per_side(slave_div[2]), "{rep:?}");
    assert_eq!(rep.skipped_conflicts, 0);
    assert!(rep.max_distance_mm < 1e-12, "{rep:?}");
    assert_eq!(model.mpcs.len(), 3 * rep.tied_nodes);
    if method == TieMethod::DualMortar {
        assert_eq!(rep.mortar_nodes, rep.tied_nodes, "{rep:?}");
    }
    let delta = 0.01;
    for n in nodes_where(&model, |p| p.x == 0.0, None) {
        fix(&mut model, n, 0, 0.0);
    }
    for n in nodes_where(&model, |p| p.x == 2.0 * l, None) {
        fix(&mut model, n, 0, delta);
    }
    let o = nodes_where(&model, |p| p.x == 0.0 && p.y == 0.0 && p.z == 0.0, None)[0];
    fix(&mut model, o, 1, 0.0);
    fix(&mut model, o, 2, 0.0);
    let c = nodes_where(&model, |p| p.x == 0.0 && p.y == 4.0 && p.z == 0.0, None)[0];
    fix(&mut model, c, 2, 0.0);
    (model, 1000.0 * delta / (2.0 * l))
}

/// Matching interface meshes: the tie reproduces the linear field exactly (both orders).
#[test]
fn tied_matching_boxes_in_tension_give_the_exact_uniaxial_solution() {
    for order in [TetOrder::Linear, TetOrder::Quadratic] {
        let (model, sxx) = tied_boxes(order, [3, 2, 2], [4, 2, 2]);
        let sol = solve(&model, &SolveOptions::default(), &NoProgress).unwrap();
        let field = stress_field(&model, &sol.displacement_mm).unwrap();
        for (q, s) in field.ip_stress_mpa.iter().enumerate() {
            assert!((s[0] - sxx).abs() < 1e-9 * sxx, "{order:?} point {q}: {s:?}");
            for k in 1..6 {
                assert!(s[k].abs() < 1e-9 * sxx, "{order:?} point {q}: {s:?}");
            }
        }
        if order == TetOrder::Quadratic {
            // The solve's fields as VTU: the von Mises array reads back as the uniaxial stress.
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("tied.vtu");
            let (pd, cd) = jawcad_fea::result_fields(&sol.displacement_mm, &field);
            write_vtu(&path, &model.mesh, &pd, &cd, &Provenance::new("test", serde_json::Value::Null))
                .unwrap();
            let xml = std::fs::read_to_string(&path).unwrap();
            let start = xml.find("<CellData>").unwrap();
            let vm = f64s(&data_array(&xml[start..], "Name=\"von_mises_mpa\"").1);
            assert_eq!(vm.len(), model.mesh.num_elements());
            assert!(vm.iter().all(|v| (v - sxx).abs() < 1e-9 * sxx));
        }
        let far = nodes_where(&model, |p| p.x == 40.0 && p.y == 4.0 && p.z == 4.0, None)[0];
        let uy = sol.displacement_mm[far as usize].y;
        assert!((uy - (-0.3 * sxx / 1000.0 * 4.0)).abs() < 1e-12, "{uy}");
    }
}

/// Non-matching interface meshes (the finer one is the slave). Node-to-surface ties do not pass
/// the patch test there (the slave's nodal forces, spread by the master's shape functions, are
/// not the master's consistent load), so the stress is disturbed next to the interface; the
/// stiffness stays within 0.5 % and the disturbance decays away from it (Saint-Venant).
#[test]
fn tied_non_matching_boxes_in_tension_approach_the_uniaxial_stress_away_from_the_interface() {
    for order in [TetOrder::Linear, TetOrder::Quadratic] {
        let (model, sxx) = tied_boxes(order, [8, 3, 3], [6, 2, 2]);
        let sol = solve(&model, &SolveOptions::default(), &NoProgress).unwrap();
        let field = stress_field(&model, &sol.displacement_mm).unwrap();
        let (mut near, mut far) = (0.0f64, 0.0f64);
        for (q, s) in field.ip_stress_mpa.iter().enumerate() {
            let d = (0..6).map(|k| (s[k] - if k == 0 { sxx } else { 0.0 }).abs()).fold(0.0, f64::max) / sxx;
            if (field.ip_position[q].x - 20.0).abs() > 8.0 {
                far = far.max(d);
            } else {
                near = near.max(d);
            }
        }
        let pulled =
            model.fixed.iter().zip(&sol.reactions_n).filter(|(f, _)| f.axis == 0 && f.value_mm > 0.0);
        let force: f64 = pulled.map(|(_, r)| r).sum();
        eprintln!(
            "{order:?}: max relative stress error near {near:.3e} far {far:.3e}, force {force} vs {}",
            sxx * 16.0
        );
        assert!((force - sxx * 16.0).abs() < 5e-3 * sxx * 16.0, "{order:?}: force {force}");
        assert!(far < 0.01, "{order:?}: far-field stress error {far}");
        assert!(near < 0.15, "{order:?}: interface stress error {near}");
    }
}

/// The dual mortar tie passes the patch test on the same non-matching meshes: the uniaxial
/// solution is reproduced exactly (both orders), stresses at the interface included.
#[test]
fn dual_mortar_tie_of_non_matching_boxes_gives_the_exact_uniaxial_solution() {
    for order in [TetOrder::Linear, TetOrder::Quadratic] {
        let (model, sxx) = tied_boxes_with(order, [8, 3, 3], [6, 2, 2], TieMethod::DualMortar);
        let sol = solve(&model, &SolveOptions::default(), &NoProgress).unwrap();
        let field = stress_field(&model, &sol.displacement_mm).unwrap();
        let worst = field
            .ip_stress_mpa
            .iter()
            .map(|s| (0..6).map(|k| (s[k] - if k == 0 { sxx } else { 0.0 }).abs()).fold(0.0, f64::max))
            .fold(0.0, f64::max);
        eprintln!("{order:?}: dual mortar max stress error {:.3e} of {sxx}", worst / sxx);
        assert!(worst < 1e-8 * sxx, "{order:?}: {worst}");
    }
}

#[test]
fn a_second_tie_of_the_same_slave_is_skipped_and_bad_ties_are_errors() {
    let order = TetOrder::Linear;
    let a =
        box_mesh(Point3::origin(), [1.0, 1.0, 1.0], &GridOptions { divisions: [1, 2, 2], order }).unwrap();
    let b =
        box_mesh(Point3::new(1.0, 0.0, 0.0), [1.0, 1.0, 1.0], &GridOptions { divisions: [1, 1, 1], order })
            .unwrap();
    let mut model = two_body(a, &b);
    let (mpcs, rep) = tie_bodies(&model.mesh, 0, 1, &TieOptions { tolerance_mm: 1e-9 }).unwrap();
    assert_eq!(rep.tied_nodes, 9);
    // The centre node of the slave face lies at the middle of a master face diagonal or inside a
    // face: its weights sum to one and reproduce its position.
    for m in &mpcs {
        let s: f64 = m.masters.iter().map(|&(_, c)| c).sum();
        assert!((s - 1.0).abs() < 1e-14);
        let axis = (m.slave % 3) as usize;
        let x: f64 = m.masters.iter().map(|&(d, c)| c * model.mesh.nodes()[(d / 3) as usize][axis]).sum();
        assert!((x - model.mesh.nodes()[(m.slave / 3) as usize][axis]).abs() < 1e-14);
    }
    let first = add_tie(&mut model, 0, 1, &TieOptions { tolerance_mm: 1e-9 }).unwrap();
    let second = add_tie(&mut model, 0, 1, &TieOptions { tolerance_mm: 1e-9 }).unwrap();
    assert_eq!((first.tied_nodes, second.tied_nodes, second.skipped_conflicts), (9, 0, 9));
    // Reversed roles: the old masters' nodes are now slaves whose masters are constrained.
    let third = add_tie(&mut model, 1, 0, &TieOptions { tolerance_mm: 1e-9 }).unwrap();
    assert_eq!(third.tied_nodes, 0);
    assert!(add_tie(&mut model, 0, 0, &TieOptions { tolerance_mm: 1e-9 }).is_err());
    assert!(add_tie(&mut model, 0, 7, &TieOptions { tolerance_mm: 1e-9 }).is_err());
    assert!(tie_bodies(&model.mesh, 0, 1, &TieOptions { tolerance_mm: f64::NAN }).is_err());
}

// ---------------------------------------------------------------------------------------------
// Contact

/// Bottom block [0,10]² × [0,5] (master, body 0) and top block [0,10]² × [5,10] (slave, body 1),
/// meshed non-matching and touching at z = 5. The bottom rests on z = 0 (u_z = 0), the top face is
/// moved by `uz_top`; lateral motion is free apart from rigid-body constraints.
fn stacked_blocks(order: TetOrder, uz_top: f64, slave_div: [usize; 3]) -> Model {
    stacked_blocks_from(order, uz_top, slave_div, 5.0)
}

/// [`stacked_blocks`] with the top block's bottom face at `z0` (below 5: initially overlapping).
fn stacked_blocks_from(order: TetOrder, uz_top: f64, slave_div: [usize; 3], z0: f64) -> Model {
    let a =
        box_mesh(Point3::origin(), [10.0, 10.0, 5.0], &GridOptions { divisions: [3, 3, 2], order }).unwrap();
    let b = box_mesh(
        Point3::new(0.0, 0.0, z0),
        [10.0, 10.0, 10.0 - z0],
        &GridOptions { divisions: slave_div, order },
    )
    .unwrap();
    let mut model = two_body(a, &b);
    for n in nodes_where(&model, |p| p.z == 0.0, None) {
        fix(&mut model, n, 2, 0.0);
    }
    for n in nodes_where(&model, |p| p.z == 10.0, None) {
        fix(&mut model, n, 2, uz_top);
    }
    for (z, body) in [(0.0, 0), (10.0, 1)] {
        let o = nodes_where(&model, |p| p.x == 0.0 && p.y == 0.0 && p.z == z, Some(body))[0];
        fix(&mut model, o, 0, 0.0);
        fix(&mut model, o, 1, 0.0);
        let c = nodes_where(&model, |p| p.x == 10.0 && p.y == 0.0 && p.z == z, Some(body))[0];
        fix(&mut model, c, 1, 0.0);
    }
    model
}

fn pair(k: f64) -> ContactSpec {
    ContactSpec {
        pairs: vec![ContactPair {
            slave_body: 1,
            master_body: 0,
            search_distance_mm: 0.5,
            penalty_mpa_per_mm: k,
            max_normal_angle_deg: 60.0,
            friction_coefficient: 0.0,
        }],
        max_iterations: 10,
    }
}

/// Pressed by δ, the two blocks and the penalty layer act as springs in series (uniaxial stress,
/// frictionless so lateral expansion is free): p = δ / (H₁/E + H₂/E + 1/K), penetration p/K.
/// On matching linear meshes, with third-area penalty weights (the consistent load of a uniform
/// pressure), the FE solution is that linear field exactly.
#[test]
fn pressed_blocks_on_matching_meshes_carry_the_exact_series_spring_pressure() {
    let (k, delta) = (10_000.0, 0.01);
    let p = delta / (5.0 / 1000.0 + 5.0 / 1000.0 + 1.0 / k);
    let model = stacked_blocks(TetOrder::Linear, -delta, [3, 3, 2]);
    let (sol, rep) = solve_with_contact(&model, &pair(k), &SolveOptions::default(), &NoProgress).unwrap();
    assert!(rep.converged && rep.active_pairs == 16 && rep.iterations == 1, "{rep:?}");
    assert!((rep.total_normal_force_n - p * 100.0).abs() < 1e-9 * p * 100.0, "{rep:?}");
    assert!((rep.max_penetration_mm - p / k).abs() < 1e-9 * p / k, "{rep:?}");
    assert!((rep.max_pressure_mpa - p).abs() < 1e-9 * p, "{rep:?}");
    let field = stress_field(&model, &sol.displacement_mm).unwrap();
    for s in &field.ip_stress_mpa {
        assert!((s[2] + p).abs() < 1e-8 * p && s[0].abs() < 1e-8 * p, "{s:?}");
    }
}

/// The same on non-matching meshes (the finer top block is the slave) and with quadratic
/// elements: the dual-mortar weighted gaps transmit the uniform pressure exactly, so force,
/// penetration, nodal pressure and the stress field are the closed form's.
#[test]
fn pressed_blocks_on_non_matching_meshes_carry_the_exact_series_spring_pressure() {
    let (k, delta) = (10_000.0, 0.01);
    let p = delta / (5.0 / 1000.0 + 5.0 / 1000.0 + 1.0 / k);
    let pen = p / k;
    for order in [TetOrder::Linear, TetOrder::Quadratic] {
        let model = stacked_blocks(order, -delta, [4, 4, 2]);
        let spec = pair(k);
        let cands = contact_candidates(&model.mesh, &spec).unwrap();
        let expect_nodes = if order == TetOrder::Linear { 25 } else { 81 };
        assert_eq!(cands.len(), expect_nodes);
        let area: f64 = cands.iter().map(|c| c.area_mm2).sum();
        assert!((area - 100.0).abs() < 1e-9, "{area}");
        let (sol, rep) = solve_with_contact(&model, &spec, &SolveOptions::default(), &NoProgress).unwrap();
        eprintln!("{order:?}: {rep:?}; closed form p = {p}, penetration {pen}");
        assert!(rep.converged && rep.active_pairs == expect_nodes, "{rep:?}");
        let force = rep.total_normal_force_n;
        assert!((force - p * 100.0).abs() < 1e-9 * p * 100.0, "{order:?}: {force} vs {}", p * 100.0);
        assert!((rep.max_penetration_mm - pen).abs() < 1e-9 * pen, "{rep:?} vs {pen}");
        assert!((rep.max_pressure_mpa - p).abs() < 1e-9 * p, "{rep:?}");
        let field = stress_field(&model, &sol.displacement_mm).unwrap();
        for s in &field.ip_stress_mpa {
            assert!((s[2] + p).abs() < 1e-8 * p && s[0].abs() < 1e-8 * p, "{order:?}: {s:?}");
        }
    }
}

/// A 0.05 mm initial overlap (as meshing a plate onto a curved bone gives) is removed strain-free:
/// the blocks then behave as if touching, p = δ / (H₁/E + H₂/E + 1/K) with H₂ = 5.05 mm.
#[test]
fn initial_overclosure_is_removed_strain_free() {
    let (k, delta) = (10_000.0, 0.01);
    let p = delta / (5.0 / 1000.0 + 5.05 / 1000.0 + 1.0 / k);
    let model = stacked_blocks_from(TetOrder::Linear, -delta, [3, 3, 2], 4.95);
    let (_, rep) = solve_with_contact(&model, &pair(k), &SolveOptions::default(), &NoProgress).unwrap();
    assert!((rep.max_initial_overclosure_mm - 0.05).abs() < 1e-12, "{rep:?}");
    assert!((rep.total_normal_force_n - p * 100.0).abs() < 1e-9 * p * 100.0, "{rep:?} vs {}", p * 100.0);
    // Unloaded, the overlap presses nothing.
    let model = stacked_blocks_from(TetOrder::Linear, 0.0, [3, 3, 2], 4.95);
    let (sol, rep) = solve_with_contact(&model, &pair(k), &SolveOptions::default(), &NoProgress).unwrap();
    assert!(
        rep.total_normal_force_n.abs() < 1e-9 && sol.displacement_mm.iter().all(|u| u.norm() < 1e-12),
        "{rep:?}"
    );
}

/// A tilted press (the top face pressed by δ at x = 0 and lifted by δ at x = 10) opens part of the
/// interface, so the active set changes over several solves. The direct path reuses one ordering,
/// symbolic and numeric factorization across them (later active sets by low-rank updates); its
/// answer must equal a fresh direct solve of the
/// model with the final active pairs' penalties, and the iterative path's (which reassembles each
/// time).
#[test]
fn active_set_iterations_reusing_the_factorization_match_fresh_solves() {
    let delta = 0.01;
    let mut model = stacked_blocks(TetOrder::Quadratic, 0.0, [4, 4, 2]);
    for f in model.fixed.iter_mut() {
        let p = model.mesh.nodes()[f.node as usize];
        if p.z == 10.0 && f.axis == 2 {
            f.value_mm = -delta + 2.0 * delta * p.x / 10.0;
        }
    }
    let spec = pair(10_000.0);
    let (sol, rep) = solve_with_contact(&model, &spec, &SolveOptions::default(), &NoProgress).unwrap();
    assert_eq!(sol.report.solver, jawcad_fea::SolverKind::Cholesky);
    assert!(rep.converged && rep.iterations >= 2, "{rep:?}");
    // One factorization; the later active sets are low-rank updates of it.
    assert_eq!(rep.factorizations, 1, "{rep:?}");
    assert_eq!(rep.low_rank_updates, rep.iterations - 1, "{rep:?}");
    let cands = contact_candidates(&model.mesh, &spec).unwrap();
    assert!(rep.active_pairs > 0 && rep.active_pairs < cands.len(), "{rep:?}");
    // Fresh direct solve with the final active set.
    let mut fresh = model.clone();
    fresh
        .penalties
        .extend(cands.iter().filter(|c| c.gap_mm(&sol.displacement_mm) < -1e-9).map(|c| c.penalty()));
    assert_eq!(fresh.penalties.len(), rep.active_pairs);
    let direct = solve(&fresh, &SolveOptions::default(), &NoProgress).unwrap();
    let umax = sol.displacement_mm.iter().map(|u| u.norm()).fold(0.0, f64::max);
    let diff =
        |a: &[Vector3], b: &[Vector3]| a.iter().zip(b).map(|(x, y)| (x - y).norm()).fold(0.0, f64::max);
    assert!(diff(&sol.displacement_mm, &direct.displacement_mm) < 1e-10 * umax, "fresh direct");
    // The iterative path, no reuse.
    let cg = SolveOptions { solver: jawcad_fea::SolverKind::Cg, cg_rel_tol: 1e-13, ..Default::default() };
    let (sol_cg, rep_cg) = solve_with_contact(&model, &spec, &cg, &NoProgress).unwrap();
    assert_eq!(rep_cg.active_history, rep.active_history);
    assert!(diff(&sol.displacement_mm, &sol_cg.displacement_mm) < 1e-8 * umax, "cg");
}

/// Two blocks (bottom 0 ≤ z ≤ 5, top 5 ≤ z ≤ 10) clamped at z = 0, the top face pressed down by
/// `delta` and moved sideways by `shift` in x; the interface is frictional contact (μ) or a tie.
fn sheared_blocks(delta: f64, shift: f64) -> Model {
    let g = GridOptions { divisions: [3, 3, 2], order: TetOrder::Quadratic };
    let a = box_mesh(Point3::origin(), [10.0, 10.0, 5.0], &g).unwrap();
    let b = box_mesh(Point3::new(0.0, 0.0, 5.0), [10.0, 10.0, 5.0], &g).unwrap();
    let mut model = two_body(a, &b);
    for n in nodes_where(&model, |p| p.z == 0.0, None) {
        for axis in 0..3 {
            fix(&mut model, n, axis, 0.0);
        }
    }
    for n in nodes_where(&model, |p| p.z == 10.0, None) {
        fix(&mut model, n, 0, shift);
        fix(&mut model, n, 1, 0.0);
        fix(&mut model, n, 2, -delta);
    }
    model
}

fn friction_pair(mu: f64) -> ContactSpec {
    let mut spec = pair(10_000.0);
    spec.pairs[0].friction_coefficient = mu;
    spec.max_iterations = 60;
    spec
}

/// Sum of the reactions (N) along `axis` at the nodes with z = 10 (the top face).
fn top_reaction(model: &Model, reactions: &[f64], axis: u8) -> f64 {
    let x = model.mesh.nodes();
    model
        .fixed
        .iter()
        .zip(reactions)
        .filter(|(f, _)| f.axis == axis && x[f.node as usize].z == 10.0)
        .map(|(_, r)| r)
        .sum()
}

/// Coulomb friction. Sliding far (0.05 mm, against a stick limit of μ·p/K ≈ 3e-5 mm), every
/// closed pair slips, and the top block's equilibrium in x gives the closed form: the shear it
/// transmits equals μ times the normal force. Frictionless, it transmits none.
#[test]
fn sliding_blocks_transmit_mu_times_the_normal_force() {
    let model = sheared_blocks(0.01, 0.05);
    let mu = 0.3;
    let (sol, rep) =
        solve_with_contact(&model, &friction_pair(mu), &SolveOptions::default(), &NoProgress).unwrap();
    eprintln!("{rep:?}");
    assert!(rep.converged, "{rep:?}");
    assert!(rep.active_pairs > 0 && rep.slip_pairs == rep.active_pairs && rep.stick_pairs == 0, "{rep:?}");
    assert!(rep.factorizations < rep.iterations, "slip-force updates reuse the factor: {rep:?}");
    let rx = top_reaction(&model, &sol.reactions_n, 0);
    let rz = top_reaction(&model, &sol.reactions_n, 2);
    let n = rep.total_normal_force_n;
    assert!((rz.abs() - n).abs() < 1e-6 * n, "normal force {n} vs top reaction {rz}");
    // Every slipping pair carries exactly μ times its normal force (to the loop's tolerance) ...
    assert!((rep.total_tangential_force_n - mu * n).abs() < 1e-6 * mu * n, "{rep:?}");
    // ... along its own slip direction, which the blocks' lateral (Poisson) motion tilts off x by
    // a few thousandths of a radian: the x resultant is μN to 1e-4 and never more.
    assert!(rx.abs() <= mu * n * (1.0 + 1e-9), "friction {rx} exceeds μN = {}", mu * n);
    assert!((rx.abs() - mu * n).abs() < 1e-4 * mu * n, "friction {rx} vs μN = {}", mu * n);
    // The interface drags the top block back (−x): its support pushes it forward.
    assert!(rx > 0.0);
    let (sol0, rep0) =
        solve_with_contact(&model, &friction_pair(0.0), &SolveOptions::default(), &NoProgress).unwrap();
    assert!(top_reaction(&model, &sol0.reactions_n, 0).abs() < 1e-9 * n, "{rep0:?}");
    assert_eq!(rep0.slip_pairs + rep0.stick_pairs, 0);
}

/// A small shift (1 µm: interface shear far below μp) sticks everywhere, and the sticking interface
/// then carries what a bonded (tied) interface carries, up to the penalty's compliance (1/K =
/// 1e-4 mm/MPa against the blocks' H/G ≈ 0.03 mm/MPa).
#[test]
fn sticking_blocks_carry_the_shear_of_a_tied_interface() {
    let model = sheared_blocks(0.01, 0.001);
    let (sol, rep) =
        solve_with_contact(&model, &friction_pair(0.3), &SolveOptions::default(), &NoProgress).unwrap();
    assert!(rep.converged && rep.stick_pairs == rep.active_pairs && rep.slip_pairs == 0, "{rep:?}");
    let mut tied = model.clone();
    add_tie(&mut tied, 1, 0, &TieOptions { tolerance_mm: 1e-6 }).unwrap();
    let t = solve(&tied, &SolveOptions::default(), &NoProgress).unwrap();
    let (rx, rx_tied) = (top_reaction(&model, &sol.reactions_n, 0), top_reaction(&tied, &t.reactions_n, 0));
    eprintln!("stick {rx} N, tied {rx_tied} N; {rep:?}");
    assert!(rx_tied.abs() > 0.1);
    assert!((rx - rx_tied).abs() < 0.01 * rx_tied.abs(), "stick {rx} vs tied {rx_tied}");
    assert!(rx.abs() < 0.3 * rep.total_normal_force_n);
}

#[test]
fn pulled_blocks_separate_with_no_active_pairs() {
    for order in [TetOrder::Linear, TetOrder::Quadratic] {
        let model = stacked_blocks(order, 0.01, [4, 4, 2]);
        let (sol, rep) =
            solve_with_contact(&model, &pair(10_000.0), &SolveOptions::default(), &NoProgress).unwrap();
        assert!(rep.converged, "{rep:?}");
        assert_eq!(rep.active_pairs, 0, "{rep:?}");
        assert_eq!(rep.max_penetration_mm, 0.0);
        assert!(rep.iterations >= 2, "all touching pairs start active and are released: {rep:?}");
        // The top block moves up rigidly by 0.01 and carries no stress.
        let field = stress_field(&model, &sol.displacement_mm).unwrap();
        assert!(
            field.element_von_mises_mpa.iter().all(|&v| v < 1e-9),
            "max {:?}",
            field.element_von_mises_mpa.iter().cloned().fold(0.0, f64::max)
        );
        let top = nodes_where(&model, |p| p.z == 5.0, Some(1));
        assert!(top.iter().all(|&n| (sol.displacement_mm[n as usize].z - 0.01).abs() < 1e-12));
    }
}

#[test]
fn contact_faces_of_the_stacked_blocks_are_the_touching_faces() {
    let model = stacked_blocks(TetOrder::Linear, 0.0, [4, 4, 2]);
    let faces = jawcad_fea::contact::contact_faces(&model.mesh, &pair(1.0).pairs[0]).unwrap();
    // 4×4 hexes × 2 triangles on the slave, 3×3 × 2 on the master.
    assert_eq!((faces.slave.len(), faces.master.len()), (32, 18));
    let all = boundary_faces(&model.mesh);
    assert!(faces.slave.iter().all(|f| all.contains(f) && model.mesh.body()[f.element as usize] == 1));
    let bad = ContactPair { penalty_mpa_per_mm: -1.0, ..pair(1.0).pairs[0] };
    assert!(jawcad_fea::contact::contact_faces(&model.mesh, &bad).is_err());
}
