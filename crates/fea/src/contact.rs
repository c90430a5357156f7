//! Contact between two bodies by the penalty method with an active set, in small deformation:
//! frictionless (the plate paper's plate–bone interface) or with Coulomb friction (its screw–bone
//! interface, μ = 0.3).
//!
//! Method: penalty contact with an active set (Wriggers, *Computational Contact Mechanics*, 2nd
//! ed., Springer 2006, §5.2 "penalty method" and §6.3 "active set strategy"), with the gap of each
//! slave node weighted by dual mortar shape functions (Popp, Gee & Wall, "A finite deformation
//! mortar contact formulation using a primal–dual active set strategy", IJNME 79, 2009; the
//! operator of [`crate::tie::TieMethod::DualMortar`]). Each slave node `s` of the slave body's
//! surface facing the master body is projected once onto the closest facing master face (unit
//! outward master normal `n` there). Where the node's contact faces are fully covered by the
//! master surface its linearised weighted gap is
//!
//! `g̃_s = n·(x̂_s + û_s − Σ_m w_sm (x_m + u_m))`,  `w_sm = M_sm / D_s`,
//!
//! (`x̂`, `û`: the transformed slave coefficients, equal to the nodal values for corners and
//! linear faces), and its penalty stiffness is `k = K·D_s` with `D_s = ∫ N̂_s dA`: a uniform
//! pressure is then transmitted exactly between non-matching meshes (the contact patch test). On
//! the rim of the contact zone (faces partly off the master) the node falls back to node-to-surface:
//! `g = n·(x_s + u_s − Σᵢ Nᵢ(ξ)(x_i + u_i))` at its closest point `ξ`, with `k = K·A_s` and `A_s` a
//! third of each adjacent contact face (linear) or, for quadratic faces split into four
//! sub-triangles at their mid-edge nodes, `A/12` for corners and `A/4` for mid-edge nodes.
//! `K` (MPa/mm) is the pressure per millimetre of penetration (CalculiX's
//! `PRESSURE-OVERCLOSURE=LINEAR` slope, so the `.inp` export uses the same value).
//! The active set starts with the pairs whose initial gap is at most [`tol::LENGTH_EPS_MM`]
//! (touching); after each solve the pairs with `g < −`[`tol::LENGTH_EPS_MM`] (penetrating, or
//! pressed when active, beyond round-off) form the next active set, until it no longer changes or
//! [`ContactSpec::max_iterations`] is reached. With the direct solver the active-set iterations
//! share one sparsity pattern that holds every candidate (inactive ones with no value), so the
//! constraint map, the base assembly, the nested-dissection ordering and the symbolic
//! factorization are made once; an iteration whose active penalties differ from those of the last
//! numeric factorization by at most 128 solves through a Sherman–Morrison–Woodbury update of it
//! (Hager, "Updating the inverse of a matrix", SIAM Review 31, 1989: one block solve with the
//! changed penalties' columns and an `m × m` dense system, checked by its residual), and only
//! larger changes refactorize.
//!
//! Friction ([`ContactPair::friction_coefficient`] μ > 0): regularised Coulomb friction by
//! penalty (Wriggers 2006, the penalty regularisation of the Coulomb law: a tangential "stick"
//! penalty, and slip at the Coulomb limit), in its one-step (total, not incremental) form suited to
//! a single static load:
//! a closed pair's tangential force is `min(K_t·|g_t|, μ·N)` along its relative tangential
//! displacement `g_t` (the dual-mortar weighted relative displacement projected on the tangent
//! plane), `K_t` = the normal penalty stiffness and `N` its normal force. A sticking pair gets
//! two tangential springs; a slipping pair gets the force `μN` against its slip direction as a
//! load, updated by fixed-point iteration. The loop ends when the open/stick/slip states repeat
//! and the slip forces and directions change by less than 1e-9 (relative); solves in which only
//! the slip forces changed reuse the last factorization. Sliding blocks transmit exactly `μN`
//! (`tests/interfaces.rs`).
//!
//! A pressed pair penetrates by `p/K` at contact pressure `p`: choose `K` large against
//! `E/h` of the bodies (for example 10–100 × `E/h`) and check [`ContactReport::max_penetration_mm`].
//!
//! Initial overclosures (a slave node inside the master body in the undeformed meshes, as
//! independent meshes of a plate designed onto a curved bone surface give: the chord error of
//! the faceted surfaces) are removed strain-free, as Abaqus's "strain-free adjustment" does: the
//! gap is measured from `max(g₀, 0)`, so that meshing error does not become a press fit (with
//! `K = 10 E/h` a 0.05 mm overlap would otherwise mean thousands of MPa). The largest removed
//! overclosure is reported ([`ContactReport::max_initial_overclosure_mm`]). The `.inp` export
//! cannot say this in CalculiX terms (its `ADJUST` also closes open gaps), so a CalculiX run of a
//! deck with initial overclosures presses them apart.
//!
//! Accuracy: two blocks pressed together on non-matching meshes (4×4 slave faces on 3×3 master
//! faces) give the closed-form series-spring pressure, penetration `p/K` and uniform stress to
//! 1e-9 for both element orders; CalculiX's surface-to-surface contact on the exported deck gives
//! the same pressure to 1e-5 (`tests/calculix.rs`).
//!
//! Small sliding is assumed (projections and normals are those of the undeformed geometry), which
//! suits the sub-millimetre motions of a loaded osteosynthesis. Coordinates in the mesh's frame, mm.

use std::collections::HashMap;

use jawcad_core::{tol, Point3, Progress, Vector3};

use crate::boundary::BoundaryFace;
use crate::solver::PenaltySweep;
use crate::tie::{body_faces, FaceProjector};
use crate::{
    boundary_faces, solve, FeaError, Model, NodalForce, Penalty, Solution, SolveOptions, TetMesh, TetOrder,
};

/// `(node, weight)` terms of one side of a gap.
type Weights = Vec<(u32, f64)>;

/// One contact pair (frictionless, or with Coulomb friction).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactPair {
    /// The body whose surface nodes are checked for penetration (the plate).
    pub slave_body: u32,
    /// The body whose surface faces are penetrated (the bone).
    pub master_body: u32,
    /// Largest initial distance (mm) between a slave node and the master surface for the node to be
    /// a contact candidate (larger than any gap that may close under load).
    pub search_distance_mm: f64,
    /// Penalty slope `K` (MPa/mm): contact pressure per millimetre of penetration.
    pub penalty_mpa_per_mm: f64,
    /// Largest angle (degrees) between a slave face's outward normal and the reversed master normal
    /// for the face to count as facing the master (60° is a common choice).
    pub max_normal_angle_deg: f64,
    /// Coulomb friction coefficient μ (0: frictionless; the paper's screw–bone value is 0.3). The
    /// tangential (stick) penalty slope is the normal one.
    #[serde(default)]
    pub friction_coefficient: f64,
}

/// The contact problem of [`solve_with_contact`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactSpec {
    /// The pairs.
    pub pairs: Vec<ContactPair>,
    /// Most solves of the active-set loop (each a full linear solve).
    pub max_iterations: usize,
}

/// The surfaces of one contact pair: slave faces facing the master body within the search
/// distance, and master faces facing those.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactFaces {
    /// Slave-body boundary faces in contact range.
    pub slave: Vec<BoundaryFace>,
    /// Master-body boundary faces in contact range.
    pub master: Vec<BoundaryFace>,
}

/// One slave node of a contact pair with its linearised gap.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ContactCandidate {
    /// Which pair of the spec (index).
    pub pair: usize,
    /// The slave node.
    pub slave_node: u32,
    /// `(dof, coefficient)` of `g − g₀ = Σ c·u`.
    pub terms: Vec<(u32, f64)>,
    /// Initial gap `g₀` (mm, ≥ 0) after the strain-free removal of any initial overclosure.
    pub initial_gap_mm: f64,
    /// Initial overclosure removed (mm, ≥ 0): `max(0, −g₀)` of the undeformed geometry.
    pub initial_overclosure_mm: f64,
    /// Tributary area (mm²).
    pub area_mm2: f64,
    /// Penalty stiffness `K·A` (N/mm).
    pub stiffness_n_per_mm: f64,
    /// Unit outward normal of the master surface at the projection.
    pub normal: Vector3,
    /// Signed node weights of the gap, slave side positive and master side negative: the relative
    /// displacement of the pair is `Σ w·u_node`, and `terms` are these weights times `normal`.
    pub weights: Vec<(u32, f64)>,
    /// The pair's Coulomb friction coefficient μ.
    pub friction_coefficient: f64,
}

impl ContactCandidate {
    /// The gap (mm) for the displacements `u` (3 per node, mm).
    pub fn gap_mm(&self, u: &[Vector3]) -> f64 {
        self.initial_gap_mm
            + self.terms.iter().map(|&(d, c)| c * u[(d / 3) as usize][(d % 3) as usize]).sum::<f64>()
    }

    /// The relative displacement `Σ w·u_node` (mm) of the slave point against the master surface.
    pub fn relative_displacement_mm(&self, u: &[Vector3]) -> Vector3 {
        self.weights.iter().map(|&(n, w)| w * u[n as usize]).sum()
    }

    /// `(dof, coefficient)` terms of the relative displacement along `d`.
    fn terms_along(&self, d: &Vector3) -> Vec<(u32, f64)> {
        let mut t = Vec::with_capacity(3 * self.weights.len());
        for &(n, w) in &self.weights {
            for a in 0..3 {
                if d[a] != 0.0 {
                    t.push((3 * n + a as u32, w * d[a]));
                }
            }
        }
        t
    }

    /// Two unit tangents `t₁, t₂` with `(t₁, t₂, n)` right-handed and orthonormal.
    pub fn tangents(&self) -> (Vector3, Vector3) {
        let n = self.normal;
        let a = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        let t1 = (a - n * n.dot(&a)).normalize();
        (t1, n.cross(&t1))
    }

    /// The stick penalty along the tangent `t`: a spring of the normal stiffness against any
    /// relative tangential displacement.
    fn stick_penalty(&self, t: &Vector3) -> Penalty {
        Penalty { terms: self.terms_along(t), gap_mm: 0.0, stiffness_n_per_mm: self.stiffness_n_per_mm }
    }

    /// A penalty touching every dof of the pair's nodes (for a sparsity pattern only).
    fn pattern_penalty(&self) -> Penalty {
        let terms = self.weights.iter().flat_map(|&(n, w)| (0..3u32).map(move |a| (3 * n + a, w))).collect();
        Penalty { terms, gap_mm: 0.0, stiffness_n_per_mm: self.stiffness_n_per_mm }
    }

    /// The penalty term of this pair when active.
    pub fn penalty(&self) -> Penalty {
        Penalty {
            terms: self.terms.clone(),
            gap_mm: -self.initial_gap_mm,
            stiffness_n_per_mm: self.stiffness_n_per_mm,
        }
    }
}

fn check_pair(mesh: &TetMesh, p: &ContactPair) -> Result<(), FeaError> {
    let bad = |w: String| Err(FeaError::InvalidInterface { what: w });
    if p.slave_body == p.master_body {
        return bad(format!("contact of body {} with itself", p.slave_body));
    }
    if !(p.search_distance_mm.is_finite() && p.search_distance_mm >= 0.0) {
        return bad(format!("contact search distance {} mm", p.search_distance_mm));
    }
    if !(p.penalty_mpa_per_mm.is_finite() && p.penalty_mpa_per_mm > 0.0) {
        return bad(format!("contact penalty {} MPa/mm must be positive", p.penalty_mpa_per_mm));
    }
    if !(p.max_normal_angle_deg > 0.0 && p.max_normal_angle_deg <= 180.0) {
        return bad(format!("contact normal angle {} deg must lie in (0, 180]", p.max_normal_angle_deg));
    }
    if !(p.friction_coefficient.is_finite() && p.friction_coefficient >= 0.0) {
        return bad(format!("friction coefficient {} must be finite and ≥ 0", p.friction_coefficient));
    }
    let _ = mesh;
    Ok(())
}

fn flat(mesh: &TetMesh, f: &BoundaryFace) -> (Point3, Vector3, f64) {
    let [a, b, c] = f.corners.map(|i| mesh.nodes()[i as usize]);
    let n = (b - a).cross(&(c - a));
    let area = 0.5 * n.norm();
    let centroid = Point3::from((a.coords + b.coords + c.coords) / 3.0);
    let unit = if area > 0.0 { n / (2.0 * area) } else { Vector3::zeros() };
    (centroid, unit, area)
}

/// Faces of `from` facing and within `dist` of the surface of `projector`.
fn facing(
    mesh: &TetMesh,
    from: &[BoundaryFace],
    projector: &FaceProjector,
    dist: f64,
    cos_min: f64,
) -> Vec<BoundaryFace> {
    from.iter()
        .filter(|f| {
            let (c, n, _) = flat(mesh, f);
            projector.project(&c, dist).is_some_and(|p| -n.dot(&p.normal) >= cos_min)
        })
        .copied()
        .collect()
}

/// The slave and master surfaces of `pair` (see [`ContactFaces`]).
pub fn contact_faces(mesh: &TetMesh, pair: &ContactPair) -> Result<ContactFaces, FeaError> {
    check_pair(mesh, pair)?;
    let all = boundary_faces(mesh);
    let sf = body_faces(&all, mesh, pair.slave_body, "contact slave")?;
    let mf = body_faces(&all, mesh, pair.master_body, "contact master")?;
    let cos_min = pair.max_normal_angle_deg.to_radians().cos();
    let master_proj = FaceProjector::new(mesh, mf.clone());
    let slave = facing(mesh, &sf, &master_proj, pair.search_distance_mm, cos_min);
    let slave_proj = FaceProjector::new(mesh, slave.clone());
    let master = if slave.is_empty() {
        Vec::new()
    } else {
        facing(mesh, &mf, &slave_proj, pair.search_distance_mm, cos_min)
    };
    Ok(ContactFaces { slave, master })
}

/// The contact candidates of every pair of `spec`: one per slave node of the slave contact faces
/// that projects onto the master surface within the search distance, in pair then node order.
pub fn contact_candidates(mesh: &TetMesh, spec: &ContactSpec) -> Result<Vec<ContactCandidate>, FeaError> {
    let all = boundary_faces(mesh);
    let nn = mesh.num_nodes();
    let mut out = Vec::new();
    for (pi, pair) in spec.pairs.iter().enumerate() {
        check_pair(mesh, pair)?;
        let sf = body_faces(&all, mesh, pair.slave_body, "contact slave")?;
        let mf = body_faces(&all, mesh, pair.master_body, "contact master")?;
        let cos_min = pair.max_normal_angle_deg.to_radians().cos();
        let slave =
            facing(mesh, &sf, &FaceProjector::new(mesh, mf.clone()), pair.search_distance_mm, cos_min);
        if slave.is_empty() {
            continue;
        }
        // Project onto the master faces that face the slave surface only: a slave node on the rim
        // of the contact zone is as close to the master's side faces, whose normals are wrong.
        let master =
            facing(mesh, &mf, &FaceProjector::new(mesh, slave.clone()), pair.search_distance_mm, cos_min);
        if master.is_empty() {
            continue;
        }
        let projector = FaceProjector::new(mesh, master);
        // Tributary areas.
        let mut area = vec![0.0f64; nn];
        for f in &slave {
            let (_, _, a) = flat(mesh, f);
            match (mesh.order(), f.mids) {
                (TetOrder::Quadratic, Some(m)) => {
                    for &c in &f.corners {
                        area[c as usize] += a / 12.0;
                    }
                    for &c in &m {
                        area[c as usize] += a / 4.0;
                    }
                }
                _ => {
                    for &c in &f.corners {
                        area[c as usize] += a / 3.0;
                    }
                }
            }
        }
        let nodes = crate::tie::face_nodes(&slave);
        // Dual mortar weights where the slave faces are fully covered (see the module docs).
        let op = crate::tie::mortar::operator(mesh, &slave, &projector, pair.search_distance_mm);
        let mut mid_edge: HashMap<u32, (u32, u32)> = HashMap::new();
        for f in &slave {
            if let Some(m) = f.mids {
                for (e, &mid) in m.iter().enumerate() {
                    mid_edge.insert(mid, (f.corners[e], f.corners[(e + 1) % 3]));
                }
            }
        }
        let x = mesh.nodes();
        let alpha = crate::tie::mortar::ALPHA;
        for s in nodes {
            let xs = x[s as usize];
            let Some(p) = projector.project(&xs, pair.search_distance_mm) else { continue };
            if p.nodes[..p.count].contains(&s) {
                continue;
            }
            let n = p.normal;
            // (node, weight) of the slave side and of the master side of the gap.
            let (slave_side, master_side, a_s): (Weights, Weights, f64) = match (op.hat.get(&s), op.d.get(&s))
            {
                (Some(hat), Some(&d)) => {
                    // Transformed slave coefficient: a mid-edge node's is
                    // (d_m − α (d_a + d_b)) / (1 − 2α); a corner's is its own.
                    let ss = match mid_edge.get(&s) {
                        Some(&(ca, cb)) => {
                            let c = 1.0 / (1.0 - 2.0 * alpha);
                            vec![(s, c), (ca, -alpha * c), (cb, -alpha * c)]
                        }
                        None => vec![(s, 1.0)],
                    };
                    (ss, hat.iter().map(|(&m, &w)| (m, w)).collect(), d)
                }
                _ => {
                    if area[s as usize] <= 0.0 {
                        continue;
                    }
                    let ms = (0..p.count).map(|i| (p.nodes[i], p.weights[i])).collect();
                    (vec![(s, 1.0)], ms, area[s as usize])
                }
            };
            let mut terms = Vec::with_capacity(3 * (slave_side.len() + master_side.len()));
            let mut weights = Vec::with_capacity(slave_side.len() + master_side.len());
            let mut g0 = 0.0;
            for (list, sign) in [(&slave_side, 1.0), (&master_side, -1.0)] {
                for &(node, w) in list {
                    weights.push((node, sign * w));
                    g0 += sign * w * n.dot(&x[node as usize].coords);
                    for a in 0..3 {
                        let c = sign * w * n[a];
                        if c != 0.0 {
                            terms.push((3 * node + a as u32, c));
                        }
                    }
                }
            }
            out.push(ContactCandidate {
                pair: pi,
                slave_node: s,
                terms,
                initial_gap_mm: g0.max(0.0),
                initial_overclosure_mm: (-g0).max(0.0),
                area_mm2: a_s,
                stiffness_n_per_mm: pair.penalty_mpa_per_mm * a_s,
                normal: n,
                weights,
                friction_coefficient: pair.friction_coefficient,
            });
        }
    }
    Ok(out)
}

/// What [`solve_with_contact`] did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ContactReport {
    /// Solves made (active-set iterations).
    pub iterations: usize,
    /// Whether the active set (and, with friction, the stick/slip states and slip forces) stopped
    /// changing within [`ContactSpec::max_iterations`].
    pub converged: bool,
    /// Contact candidates (slave nodes in range) over all pairs.
    pub candidates: usize,
    /// Active pairs at the end.
    pub active_pairs: usize,
    /// Active pairs after each solve.
    pub active_history: Vec<usize>,
    /// Largest penetration (mm, ≥ 0) of the final solution over all candidates.
    pub max_penetration_mm: f64,
    /// Sum of the contact forces' magnitudes `k·|g|` of the active pairs (N).
    pub total_normal_force_n: f64,
    /// Sum of the tributary areas of the active pairs (mm²).
    pub active_area_mm2: f64,
    /// Largest nodal contact pressure `k·|g| / A` (MPa).
    pub max_pressure_mpa: f64,
    /// Largest initial overclosure removed strain-free (mm; see the module documentation).
    pub max_initial_overclosure_mm: f64,
    /// Closed frictional pairs that stick at the end.
    pub stick_pairs: usize,
    /// Closed frictional pairs that slip at the end.
    pub slip_pairs: usize,
    /// Sum of the magnitudes of the frictional pairs' tangential forces (N).
    pub total_tangential_force_n: f64,
    /// Numeric factorizations made (direct solver; 0 with CG).
    pub factorizations: usize,
    /// Solves made by a low-rank (Sherman–Morrison–Woodbury) update of the last factorization,
    /// where at most 128 penalties were switched on or off since it (direct solver).
    pub low_rank_updates: usize,
}

/// State of a contact candidate in the active-set loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PairState {
    /// Gap open: no force.
    Open,
    /// Closed; a frictional pair also sticks (tangential springs).
    Stick,
    /// Closed and slipping: the friction force `μ·N` opposes the slip.
    Slip,
}

/// Solves `model` with the frictionless contact pairs of `spec` by penalty and active set (see the
/// module documentation). The model must be supported without the contact (each body held against
/// rigid-body motion by supports, ties or springs) wherever the active set can become empty; the
/// returned solution is that of the last solve, with the final active pairs' penalties included.
pub fn solve_with_contact(
    model: &Model,
    spec: &ContactSpec,
    opts: &SolveOptions,
    progress: &dyn Progress,
) -> Result<(Solution, ContactReport), FeaError> {
    if spec.max_iterations == 0 {
        return Err(FeaError::InvalidInterface { what: "contact needs at least one iteration".into() });
    }
    let nb = model.bodies.len() as u32;
    for p in &spec.pairs {
        for b in [p.slave_body, p.master_body] {
            if b >= nb {
                return Err(FeaError::InvalidInterface {
                    what: format!("contact body {b} does not exist (the model has {nb} bodies)"),
                });
            }
        }
    }
    let cands = contact_candidates(&model.mesh, spec)?;
    let frictional = cands.iter().any(|c| c.friction_coefficient > 0.0);
    // Touching (within the length tolerance) or penetrating pairs start closed (and sticking).
    let mut state: Vec<PairState> = cands
        .iter()
        .map(|c| if c.initial_gap_mm <= tol::LENGTH_EPS_MM { PairState::Stick } else { PairState::Open })
        .collect();
    // Slip pairs: friction force magnitude (N) and the unit slip direction it opposes.
    let mut slip: Vec<(f64, Vector3)> = vec![(0.0, Vector3::zeros()); cands.len()];
    let tangents: Vec<(Vector3, Vector3)> = cands.iter().map(|c| c.tangents()).collect();
    let mut work = model.clone();
    let base = work.penalties.len();
    let fbase = work.forces.len();
    let mut history = Vec::new();
    let mut converged = false;
    let mut sol;
    let mut gaps;
    // Direct solver: one pattern holding every candidate, ordered and analysed once.
    let pattern: Vec<Penalty> = cands
        .iter()
        .map(|c| if c.friction_coefficient > 0.0 { c.pattern_penalty() } else { c.penalty() })
        .collect();
    let mut sweep = PenaltySweep::new(model, &pattern, opts, progress)?;
    loop {
        work.penalties.truncate(base);
        work.forces.truncate(fbase);
        // Each penalty keyed by its candidate and kind (normal, first and second tangent), so that
        // the sweep can tell which ones changed since its factorization.
        let mut keyed: Vec<(u64, Penalty)> = Vec::new();
        for (i, c) in cands.iter().enumerate() {
            let key = 3 * i as u64;
            match state[i] {
                PairState::Open => {}
                PairState::Stick => {
                    keyed.push((key, c.penalty()));
                    if c.friction_coefficient > 0.0 {
                        keyed.push((key + 1, c.stick_penalty(&tangents[i].0)));
                        keyed.push((key + 2, c.stick_penalty(&tangents[i].1)));
                    }
                }
                PairState::Slip => {
                    keyed.push((key, c.penalty()));
                    // The friction force on the slave side opposes the slip (−F·ŝ, weighted).
                    let (f, dir) = slip[i];
                    for &(n, w) in &c.weights {
                        work.forces.push(NodalForce { node: n, force_n: -f * w * dir });
                    }
                }
            }
        }
        work.penalties.extend(keyed.iter().map(|(_, p)| p.clone()));
        sol = match &mut sweep {
            Some(s) => s.solve(&work, &keyed, &work.forces[fbase..], opts, progress)?,
            None => solve(&work, opts, progress)?,
        };
        gaps = cands.iter().map(|c| c.gap_mm(&sol.displacement_mm)).collect::<Vec<f64>>();
        history.push(state.iter().filter(|s| **s != PairState::Open).count());
        // Pairs penetrating by more than the length tolerance are closed next (a closed one is
        // then pressed: its penalty force pushes); touching pairs whose gap is a round-off
        // ±1e-16 mm are not, so that they cannot flip back and forth. A closed frictional pair
        // sticks while its tangential spring force is within μ times its normal force, and slips
        // otherwise, carrying μ times its normal force against the slip.
        let mut next = Vec::with_capacity(cands.len());
        let mut next_slip = slip.clone();
        for (i, c) in cands.iter().enumerate() {
            if gaps[i] >= -tol::LENGTH_EPS_MM {
                next.push(PairState::Open);
                continue;
            }
            if c.friction_coefficient == 0.0 {
                next.push(PairState::Stick);
                continue;
            }
            let limit = c.friction_coefficient * c.stiffness_n_per_mm * (-gaps[i]);
            let r = c.relative_displacement_mm(&sol.displacement_mm);
            let gt = r - c.normal * c.normal.dot(&r);
            let stick_force = c.stiffness_n_per_mm * gt.norm();
            let was_slipping = state[i] == PairState::Slip;
            if stick_force <= limit * (1.0 + tol::FRICTION_REL_TOL) && !(was_slipping && stick_force > limit)
            {
                next.push(PairState::Stick);
            } else {
                next.push(PairState::Slip);
                let dir = if gt.norm() > 0.0 { gt / gt.norm() } else { slip[i].1 };
                next_slip[i] = (limit, dir);
            }
        }
        let forces_settled = (0..cands.len()).filter(|&i| next[i] == PairState::Slip).all(|i| {
            let ((f0, d0), (f1, d1)) = (slip[i], next_slip[i]);
            (f1 - f0).abs() <= tol::FRICTION_REL_TOL * f1.max(f64::MIN_POSITIVE)
                && (d1 - d0).norm() <= tol::FRICTION_REL_TOL
        });
        if next == state && forces_settled {
            converged = true;
            break;
        }
        if history.len() >= spec.max_iterations {
            break;
        }
        state = next;
        slip = next_slip;
    }
    let closed = |i: usize| state[i] != PairState::Open;
    let mut rep = ContactReport {
        iterations: history.len(),
        converged,
        candidates: cands.len(),
        active_pairs: (0..cands.len()).filter(|&i| closed(i)).count(),
        active_history: history,
        max_penetration_mm: gaps.iter().fold(0.0f64, |m, &g| m.max(-g)),
        total_normal_force_n: 0.0,
        active_area_mm2: 0.0,
        max_pressure_mpa: 0.0,
        max_initial_overclosure_mm: cands.iter().map(|c| c.initial_overclosure_mm).fold(0.0, f64::max),
        stick_pairs: 0,
        slip_pairs: 0,
        total_tangential_force_n: 0.0,
        factorizations: sweep.as_ref().map_or(0, |s| s.factorizations),
        low_rank_updates: sweep.as_ref().map_or(0, |s| s.low_rank_solves),
    };
    for (i, (c, &g)) in cands.iter().zip(&gaps).enumerate() {
        if closed(i) {
            let f = c.stiffness_n_per_mm * g.abs();
            rep.total_normal_force_n += f;
            rep.active_area_mm2 += c.area_mm2;
            rep.max_pressure_mpa = rep.max_pressure_mpa.max(f / c.area_mm2);
        }
        if frictional && c.friction_coefficient > 0.0 {
            match state[i] {
                PairState::Stick => {
                    rep.stick_pairs += 1;
                    let r = c.relative_displacement_mm(&sol.displacement_mm);
                    rep.total_tangential_force_n +=
                        c.stiffness_n_per_mm * (r - c.normal * c.normal.dot(&r)).norm();
                }
                PairState::Slip => {
                    rep.slip_pairs += 1;
                    rep.total_tangential_force_n += slip[i].0;
                }
                PairState::Open => {}
            }
        }
    }
    Ok((sol, rep))
}
