//! The closed loop behind `jawcad design-check`: plate design → bite-force load case → FEA →
//! verdict against the safety target, optionally iterating the plate's width and thickness.

use std::time::Instant;

use jawcad_biomech::{lps_from_paper, scale_to_bite, solve_static, BiomechSetup, StaticSolution};
use jawcad_core::{Point3, Progress, Provenance, Vector3};
use jawcad_fea::contact::{solve_with_contact, ContactReport};
use jawcad_fea::embed::{add_embedded, EmbedOptions, EmbedReport};
use jawcad_fea::job::{VolumeMeshOptions, VolumeMeshReport};
use jawcad_fea::results::{results_report, stress_field, ResultsReport, StressField};
use jawcad_fea::{
    add_tie, mesh_volume, Body, ContactPair, ContactSpec, Model, Solution, SolveOptions, TetMesh, TetOrder,
    TieOptions, TieReport,
};
use jawcad_mesh::boolean::{boolean, BooleanOp, BooleanOptions};
use jawcad_mesh::TriMesh;
use jawcad_plate::case::{PlateParams, ResolvedCase};
use jawcad_plate::design::{design_plate, PlateDesign};
use jawcad_plate::report::read_inputs;

use crate::assembly::{
    body_boundary, defect_slab, fix_nodes, nodes_near, patch_force, screw_surface, slide_nodes, Screw,
};
use crate::options::{CheckOptions, Defect, PlateBone};
use crate::CheckError;

/// Body ids of the assembly.
pub const BONE: u32 = 0;
/// The plate's body id.
pub const PLATE: u32 = 1;
/// The first screw's body id (screw `k` is `FIRST_SCREW + k`).
pub const FIRST_SCREW: u32 = 2;

/// One body's meshing figures.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BodyMeshing {
    /// Body name.
    pub name: String,
    /// The mesher's report: stuffing, quadratic conversion and quality of the final elements.
    pub meshing: VolumeMeshReport,
}

/// Maximum von Mises stress of a group of bodies and where it is.
#[derive(Debug, Clone, serde::Serialize)]
pub struct StressMax {
    /// Maximum nodal (averaged, extrapolated) von Mises stress (MPa).
    pub von_mises_mpa: f64,
    /// Maximum element (integration-point) von Mises stress (MPa).
    pub element_von_mises_mpa: f64,
    /// Where the nodal maximum is (mm, bone frame).
    pub location: Point3,
    /// Which body.
    pub body: String,
    /// Yield strength used (MPa).
    pub yield_mpa: Option<f64>,
    /// Yield over the nodal maximum.
    pub safety_factor: Option<f64>,
}

/// One design-and-check step.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CheckStep {
    /// Plate width (mm).
    pub width_mm: f64,
    /// Plate thickness (mm).
    pub thickness_mm: f64,
    /// Plate maximum.
    pub plate: StressMax,
    /// Screws maximum (over all screws).
    pub screws: Option<StressMax>,
    /// Bone maximum.
    pub bone: StressMax,
    /// Per screw (hole number, maximum nodal von Mises, MPa).
    pub per_screw_mpa: Vec<(usize, f64)>,
    /// The smaller of the plate's and the screws' safety factors.
    pub safety_factor: f64,
    /// Whether `safety_factor ≥ safety_target`.
    pub pass: bool,
    /// Degrees of freedom of the model.
    pub dof: usize,
    /// Elements of the model.
    pub elements: usize,
    /// Meshing of each body.
    pub meshing: Vec<BodyMeshing>,
    /// Interfaces: screw–bone embedding and screw–plate ties.
    pub embeds: Vec<EmbedReport>,
    /// Screw–plate ties.
    pub ties: Vec<TieReport>,
    /// Plate–bone contact (frictionless mode).
    pub contact: Option<ContactReport>,
    /// Defect plane used (point, normal), if any.
    pub defect: Option<(Point3, Vector3)>,
    /// Sum of the applied forces (N).
    pub applied_force_n: Vector3,
    /// Solver figures.
    pub solve: jawcad_fea::SolveReport,
    /// Wall time of each stage (s).
    pub timings_s: Vec<(String, f64)>,
}

/// The whole check.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CheckReport {
    /// Every step (one without optimisation).
    pub steps: Vec<CheckStep>,
    /// The static bite-force solution (paper's frame) and the scale applied.
    pub biomech: StaticSolution,
    /// Factor applied to Table 1's forces (1 without a measured bite).
    pub force_scale: f64,
    /// Measured bite force (N), if given.
    pub bite_force_n: Option<f64>,
    /// The required safety factor.
    pub safety_target: f64,
    /// The options.
    pub options: CheckOptions,
    /// Wall time of the whole check (s).
    pub total_s: f64,
    /// Provenance: version, inputs, parameters.
    pub provenance: Provenance,
}

/// What the last step built, for the VTU and `.inp` outputs.
pub struct CheckOutcome {
    /// The report.
    pub report: CheckReport,
    /// The last step's plate.
    pub design: PlateDesign,
    /// The last step's model.
    pub model: Model,
    /// The last step's solution.
    pub solution: Solution,
    /// The last step's stresses.
    pub stresses: StressField,
    /// The contact pair of the plate–bone interface (frictionless mode), for the `.inp` export.
    pub contact_pairs: Vec<ContactPair>,
}

/// The defect plane of `opts` for this design.
fn defect_plane(opts: &CheckOptions, design: &PlateDesign) -> Result<Option<(Point3, Vector3)>, CheckError> {
    match &opts.defect {
        Defect::None => Ok(None),
        Defect::Plane { point, normal } => Ok(Some((*point, *normal))),
        Defect::Auto => {
            let holes = &design.summary.holes;
            if holes.len() < 2 {
                return Err(CheckError::Assembly { what: "defect = auto needs at least two holes".into() });
            }
            let (i, _) = holes
                .windows(2)
                .enumerate()
                .map(|(i, w)| (i, (w[1].centre - w[0].centre).norm()))
                .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
                .unwrap_or((0, 0.0));
            let (a, b) = (&holes[i], &holes[i + 1]);
            let gap = (b.centre - a.centre).norm();
            let clear = 0.5 * gap - 0.5 * (a.diameter_mm.max(b.diameter_mm)) - 0.5 * opts.defect_gap_mm;
            if clear < 0.5 {
                return Err(CheckError::Assembly {
                    what: format!(
                        "defect = auto: holes {} and {} are {gap:.1} mm apart, too close for a {} mm gap between them",
                        a.index, b.index, opts.defect_gap_mm
                    ),
                });
            }
            // Mid-plane between the two hole centres, pushed back onto the bone along the axes.
            let mid = Point3::from((a.centre.coords + b.centre.coords) * 0.5);
            Ok(Some((mid, (b.centre - a.centre) / gap)))
        }
    }
}

fn secs(t: Instant) -> f64 {
    t.elapsed().as_secs_f64()
}

/// Meshes one closed surface as body `body` (the same call as `jawcad fea mesh`), naming the
/// body in errors.
fn mesh_body(
    surface: &TriMesh,
    name: &str,
    size: f64,
    min_layers: Option<u32>,
    body: u32,
    order: TetOrder,
    progress: &dyn Progress,
) -> Result<(TetMesh, BodyMeshing), CheckError> {
    let opts = VolumeMeshOptions { size_mm: size, min_layers, order, body };
    let (mesh, meshing) = mesh_volume(surface, &opts, progress)
        .map_err(|e| CheckError::Assembly { what: format!("meshing the {name}: {e}") })?;
    Ok((mesh, BodyMeshing { name: name.to_string(), meshing }))
}

/// What one step produced.
type StepOutcome = (CheckStep, PlateDesign, Model, Solution, StressField, Vec<ContactPair>);

/// The solver settings the design check uses: the direct Cholesky. The model's embedded and tied
/// screws, its penalty contact and the 8:1 titanium-to-bone stiffness contrast leave the iterative
/// solver's p-multigrid preconditioner without a good coarse space (it ignores MPC slaves), so CG
/// converges far too slowly there; the factorization is also reused by nothing else.
pub fn check_solve_options() -> SolveOptions {
    SolveOptions { solver: jawcad_fea::SolverKind::Cholesky, ..SolveOptions::default() }
}

/// One design and check with the plate parameters `params`.
#[allow(clippy::too_many_arguments)]
fn check_once(
    bone_full: &TriMesh,
    inputs: &jawcad_plate::report::Inputs,
    params: &PlateParams,
    forces: &[(String, Point3, Vector3)],
    bite_point: Point3,
    condyles: [Point3; 2],
    opts: &CheckOptions,
    solve_opts: &SolveOptions,
    progress: &dyn Progress,
) -> Result<StepOutcome, CheckError> {
    let mut timings = Vec::new();
    let t = Instant::now();
    let design = design_plate(&inputs.bone, &inputs.picks, params)?;
    timings.push(("plate design".to_string(), secs(t)));

    // Bone, cut by the defect gap.
    let t = Instant::now();
    let defect = defect_plane(opts, &design)?;
    let bone_surface = match defect {
        None => bone_full.clone(),
        Some((p, n)) => {
            let slab = defect_slab(p, n, opts.defect_gap_mm, 25.0);
            let cut = boolean(bone_full, &slab, BooleanOp::Difference, &BooleanOptions::default()).map_err(
                |e| CheckError::Assembly { what: format!("cutting the defect gap into the bone: {e}") },
            )?;
            let pieces = jawcad_mesh::components::components(&cut.mesh).triangle_counts.len();
            if pieces < 2 {
                return Err(CheckError::Assembly {
                    what: format!(
                        "the defect plane through ({:.1}, {:.1}, {:.1}) does not sever the bone (one piece after the cut); give fea.defect explicitly",
                        p.x, p.y, p.z
                    ),
                });
            }
            cut.mesh
        }
    };
    timings.push(("defect cut".to_string(), secs(t)));

    // Screws.
    let screws: Vec<Screw> = design
        .summary
        .holes
        .iter()
        .map(|h| Screw {
            hole: h.index,
            head_centre: h.centre,
            axis: h.axis,
            diameter_mm: h.diameter_mm,
            length_mm: params.thickness_mm + opts.screw_length_mm,
        })
        .collect();

    // Meshes.
    let t = Instant::now();
    let (mut mesh, bone_m) =
        mesh_body(&bone_surface, "bone", opts.bone_size_mm, Some(2), BONE, opts.order, progress)?;
    let (plate_mesh, plate_m) = mesh_body(
        &design.mesh,
        "plate",
        opts.plate_size_mm,
        Some(opts.plate_min_layers),
        PLATE,
        opts.order,
        progress,
    )?;
    mesh.append(&plate_mesh, 0)?;
    let mut meshing = vec![bone_m, plate_m];
    let mut bodies = vec![
        Body { name: "bone".into(), material: opts.bone_material.clone() },
        Body { name: "plate".into(), material: opts.plate_material.clone() },
    ];
    for (k, s) in screws.iter().enumerate() {
        let name = format!("screw-{}", s.hole);
        let (sm, rep) =
            mesh_body(&screw_surface(s, 24), &name, opts.screw_size_mm, Some(3), 0, opts.order, progress)?;
        mesh.append(&sm, FIRST_SCREW + k as u32)?;
        meshing.push(rep);
        bodies.push(Body { name, material: opts.screw_material.clone() });
    }
    timings.push(("volume meshing".to_string(), secs(t)));

    // Model, interfaces, supports, loads.
    let t = Instant::now();
    let mut model = Model::new(mesh, bodies)?;
    let (bone_faces, bone_nodes) = body_boundary(&model.mesh, BONE);
    for (c, name) in condyles.iter().zip(["left condyle", "right condyle"]) {
        let near = nodes_near(&model.mesh, &bone_nodes, *c, opts.condyle_radius_mm, name)?;
        fix_nodes(&mut model, &near);
    }
    let near = nodes_near(&model.mesh, &bone_nodes, bite_point, opts.bite_radius_mm, "bite point")?;
    slide_nodes(&mut model, &near, Vector3::z());
    for (name, at, f) in forces {
        let (nf, _area) = patch_force(&model.mesh, &bone_faces, *at, opts.muscle_radius_mm, *f, name)?;
        model.forces.extend(nf);
    }
    let mut embeds = Vec::new();
    let mut ties = Vec::new();
    let tie_tol = TieOptions { tolerance_mm: 0.75 * opts.plate_size_mm.max(opts.screw_size_mm) };
    for k in 0..screws.len() as u32 {
        embeds.push(add_embedded(&mut model, FIRST_SCREW + k, BONE, &EmbedOptions::default())?);
        ties.push(add_tie(&mut model, FIRST_SCREW + k, PLATE, &tie_tol)?);
    }
    let mut contact_pairs = Vec::new();
    match opts.plate_bone {
        PlateBone::Bonded => ties.push(add_tie(
            &mut model,
            PLATE,
            BONE,
            &TieOptions { tolerance_mm: 0.5 * opts.bone_size_mm.max(opts.plate_size_mm) },
        )?),
        PlateBone::Frictionless => contact_pairs.push(ContactPair {
            slave_body: PLATE,
            master_body: BONE,
            search_distance_mm: 0.5 * opts.bone_size_mm,
            penalty_mpa_per_mm: 10.0 * opts.bone_material.youngs_mpa / opts.bone_size_mm,
            max_normal_angle_deg: 60.0,
            friction_coefficient: 0.0,
        }),
    }
    timings.push(("model".to_string(), secs(t)));

    let t = Instant::now();
    let (solution, contact) = if contact_pairs.is_empty() {
        (jawcad_fea::solve(&model, solve_opts, progress)?, None)
    } else {
        let spec = ContactSpec { pairs: contact_pairs.clone(), max_iterations: 8 };
        let (s, r) = solve_with_contact(&model, &spec, solve_opts, progress)?;
        (s, Some(r))
    };
    timings.push(("solve".to_string(), secs(t)));

    let t = Instant::now();
    let stresses = stress_field(&model, &solution.displacement_mm)?;
    let results: ResultsReport = results_report(&model, &solution.displacement_mm, &stresses);
    timings.push(("stresses".to_string(), secs(t)));

    let group_max = |ids: &[u32]| -> Option<StressMax> {
        ids.iter()
            .filter_map(|&b| results.bodies.get(b as usize).map(|m| (b, m)))
            .max_by(|a, b| a.1.max_nodal_von_mises_mpa.total_cmp(&b.1.max_nodal_von_mises_mpa))
            .map(|(b, m)| {
                let y = model.bodies[b as usize].material.yield_mpa;
                StressMax {
                    von_mises_mpa: m.max_nodal_von_mises_mpa,
                    element_von_mises_mpa: m.max_element_von_mises_mpa,
                    location: Point3::from(m.max_node_position_mm),
                    body: model.bodies[b as usize].name.clone(),
                    yield_mpa: y,
                    safety_factor: y.map(|y| y / m.max_nodal_von_mises_mpa.max(f64::MIN_POSITIVE)),
                }
            })
    };
    let plate = group_max(&[PLATE]).ok_or_else(|| CheckError::Assembly { what: "no plate stress".into() })?;
    let bone = group_max(&[BONE]).ok_or_else(|| CheckError::Assembly { what: "no bone stress".into() })?;
    let screw_ids: Vec<u32> = (0..screws.len() as u32).map(|k| FIRST_SCREW + k).collect();
    let screws_max = group_max(&screw_ids);
    let per_screw_mpa = screws
        .iter()
        .enumerate()
        .map(|(k, s)| (s.hole, results.bodies[FIRST_SCREW as usize + k].max_nodal_von_mises_mpa))
        .collect();
    let safety_factor = [plate.safety_factor, screws_max.as_ref().and_then(|s| s.safety_factor)]
        .into_iter()
        .flatten()
        .fold(f64::INFINITY, f64::min);
    let step = CheckStep {
        width_mm: params.width_mm,
        thickness_mm: params.thickness_mm,
        plate,
        screws: screws_max,
        bone,
        per_screw_mpa,
        safety_factor,
        pass: safety_factor >= opts.safety_target,
        dof: model.num_dofs(),
        elements: model.mesh.num_elements(),
        meshing,
        embeds,
        ties,
        contact,
        defect,
        applied_force_n: model.total_force_n(),
        solve: solution.report.clone(),
        timings_s: timings,
    };
    Ok((step, design, model, solution, stresses, contact_pairs))
}

/// Runs the design check of `case` with the load case `setup` (see the crate docs).
pub fn design_check(
    case: &ResolvedCase,
    setup: &BiomechSetup,
    opts: &CheckOptions,
    solve_opts: &SolveOptions,
    progress: &dyn Progress,
) -> Result<CheckOutcome, CheckError> {
    let t0 = Instant::now();
    progress.stage("read inputs", 0);
    let inputs = read_inputs(case)?;
    let (bone_name, bone_bytes) = &inputs.files[0];
    let bone_full = jawcad_meshio::read_mesh_bytes(
        bone_bytes,
        bone_name,
        jawcad_meshio::MeshFormat::from_path(&case.bone),
    )?;

    // The load case: Table 1 at the resolved attachments, scaled to the measured bite.
    let resolved = setup.resolve()?;
    let sol = solve_static(&resolved.muscles, &resolved.case)?;
    let (muscles, scale) = match resolved.bite_force_n {
        Some(b) => {
            let s = scale_to_bite(&resolved.muscles, &sol, b)?;
            (s, b / sol.tooth_magnitude_n)
        }
        None => (resolved.muscles.clone(), 1.0),
    };
    let forces: Vec<(String, Point3, Vector3)> = muscles
        .muscles
        .iter()
        .filter(|m| !resolved.case.excluded.contains(&m.name))
        .map(|m| {
            let f = lps_from_paper(Point3::from(m.force_n));
            (m.name.clone(), lps_from_paper(m.attachment_mm), f.coords)
        })
        .collect();
    let bite_point = lps_from_paper(resolved.case.bite_point);
    let condyles = [lps_from_paper(resolved.case.condyle_left), lps_from_paper(resolved.case.condyle_right)];

    let mut params = case.params.clone();
    let mut steps = Vec::new();
    let mut last;
    loop {
        let (step, design, model, solution, stresses, pairs) = check_once(
            &bone_full, &inputs, &params, &forces, bite_point, condyles, opts, solve_opts, progress,
        )?;
        let pass = step.pass;
        steps.push(step);
        last = Some((design, model, solution, stresses, pairs));
        if pass || steps.len() > opts.optimise_steps as usize {
            break;
        }
        // Stiffen: thickness first (bending stress falls with t²), then width, within printable limits.
        params.thickness_mm = (params.thickness_mm + 0.25).min(4.0);
        params.width_mm = (params.width_mm + 0.5).min(params.boss_diameter_mm);
    }
    let (design, model, solution, stresses, contact_pairs) =
        last.ok_or_else(|| CheckError::Assembly { what: "no step ran".into() })?;
    let mut prov = Provenance::new(
        "design-check",
        serde_json::json!({ "plate": case.params, "biomech": setup, "options": opts, "solver": solve_opts }),
    );
    for (p, b) in &inputs.files {
        prov = prov.with_input(p, b);
    }
    let report = CheckReport {
        steps,
        biomech: sol,
        force_scale: scale,
        bite_force_n: resolved.bite_force_n,
        safety_target: opts.safety_target,
        options: opts.clone(),
        total_s: secs(t0),
        provenance: prov,
    };
    Ok(CheckOutcome { report, design, model, solution, stresses, contact_pairs })
}
