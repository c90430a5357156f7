//! Linear static solve `K u = f` of a [`Model`]: constraint elimination, assembly of the reduced
//! system, then either a sparse direct Cholesky factorization or preconditioned conjugate
//! gradients.
//!
//! Direct: faer's supernodal Cholesky `LLᵀ` (Ng & Peyton 1993, as implemented in faer by
//! El Kazdadi) after a fill-reducing ordering: nested dissection of the node graph by METIS
//! (`METIS_NodeND`, Karypis & Kumar 1998; the three dofs of a node are kept together, which also
//! makes the graph 9× smaller) or faer's approximate minimum degree (Amestoy, Davis & Duff 1996).
//! A model that still has a rigid-body motion gives a non-positive pivot, or a pivot `L_jj²`
//! below [`CHOLESKY_PIVOT_REL`]` · K_jj`: a typed [`FeaError::Singular`], never garbage.
//!
//! Iterative: conjugate gradients (Hestenes & Stiefel 1952) with a Jacobi or nodal 3×3
//! block-Jacobi preconditioner (Saad, *Iterative Methods for Sparse Linear Systems*, 2003, §10.1),
//! every reduction done in fixed-size chunks summed in index order, so the iterates are bitwise
//! independent of the thread count.

// Index loops over small fixed-size element arrays read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

use std::time::Instant;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltError;
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, supernodal::SupernodalLltRef, LltRef, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Mat, Par, Side};
use jawcad_core::tol::{CHOLESKY_PIVOT_REL, LOW_RANK_RESIDUAL_REL, SOLVER_REL_TOL};
use jawcad_core::{Progress, Vector3};
use rayon::prelude::*;

use crate::assembly::{assemble, reactions, ReducedSystem, Storage};
use crate::constraints::DofMap;
use crate::{FeaError, Model};

/// Which linear solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolverKind {
    /// Cholesky up to [`AUTO_DIRECT_MAX_DOFS`] reduced dofs, CG with the options' preconditioner
    /// above (default). The report names the one used.
    Auto,
    /// Sparse direct supernodal Cholesky (robust; memory grows fast with size on 3-D meshes:
    /// about 2.4 GB for 200 k quadratic-tet dofs of a cube).
    Cholesky,
    /// Preconditioned conjugate gradients (less memory, for very large models).
    Cg,
}

/// Largest reduced system [`SolverKind::Auto`] solves directly: above it the factor of a compact
/// 3-D mesh needs gigabytes and p-multigrid CG is several times faster (measured by
/// `examples/bench_fea.rs` on the shared 2-core machine: 89 k dofs 8.5 s direct vs 2.0 s CG, 202 k
/// dofs 42.5 s and 2.5 GB direct vs 10.3 s and 0.6 GB CG).
pub const AUTO_DIRECT_MAX_DOFS: usize = 60_000;

/// Fill-reducing ordering for the Cholesky factorization.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ordering {
    /// METIS nested dissection of the node graph (default: least fill on 3-D meshes).
    NestedDissection,
    /// faer's approximate minimum degree on the dof graph.
    Amd,
}

/// Preconditioner for [`SolverKind::Cg`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preconditioner {
    /// Inverse diagonal.
    Jacobi,
    /// Inverse of each node's 3×3 (or smaller) diagonal block.
    BlockJacobi,
    /// Two-level p-multigrid for quadratic meshes (linear coarse space on the corner nodes solved
    /// by Cholesky, Chebyshev–Jacobi smoothing; see [`crate::multigrid`]); block Jacobi for linear
    /// meshes.
    PMultigrid,
}

/// Options of [`solve`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolveOptions {
    /// Direct or iterative.
    pub solver: SolverKind,
    /// Ordering for the direct solver.
    pub ordering: Ordering,
    /// Preconditioner for CG.
    pub preconditioner: Preconditioner,
    /// CG stops when `‖K u − f‖ ≤ cg_rel_tol · ‖f‖` (reduced system).
    pub cg_rel_tol: f64,
    /// CG gives up after this many iterations (an error).
    pub cg_max_iterations: usize,
    /// Compute reaction forces at the fixed dofs (one extra pass over the supported elements).
    pub reactions: bool,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            solver: SolverKind::Auto,
            ordering: Ordering::NestedDissection,
            preconditioner: Preconditioner::PMultigrid,
            cg_rel_tol: 1e-10,
            cg_max_iterations: 20_000,
            reactions: true,
        }
    }
}

/// What the solve did and what it cost.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SolveReport {
    /// Global dofs (3 per node).
    pub dofs: usize,
    /// Unknowns of the reduced system (after fixed dofs and constraints are eliminated).
    pub reduced_dofs: usize,
    /// Stored entries of the reduced stiffness matrix (upper triangle for Cholesky, both for CG).
    pub nnz_k: usize,
    /// Entries of the Cholesky factor (0 for CG).
    pub nnz_l: usize,
    /// The solver used (`"cholesky"` or `"cg"`, never `"auto"`).
    pub solver: SolverKind,
    /// Ordering used (Cholesky only).
    pub ordering: Option<Ordering>,
    /// CG iterations (CG only).
    pub cg_iterations: Option<usize>,
    /// Constraint elimination and assembly (s).
    pub assembly_s: f64,
    /// Fill-reducing ordering (s).
    pub ordering_s: f64,
    /// Symbolic factorization (s).
    pub symbolic_s: f64,
    /// Numeric factorization (s).
    pub factor_s: f64,
    /// Triangular solves or CG iterations (s).
    pub solve_s: f64,
    /// Whole call (s).
    pub total_s: f64,
    /// `‖K_r u_r − f_r‖ / ‖f_r‖` on the reduced system.
    pub relative_residual: f64,
    /// Estimated peak memory of the solver's arrays (bytes): matrix, factor, vectors.
    pub peak_memory_estimate_bytes: u64,
    /// The process's peak resident set (VmHWM, bytes) after the solve, where the OS reports it.
    pub peak_rss_bytes: Option<u64>,
    /// Sum of the reaction forces at the fixed dofs (N), if computed.
    pub reaction_sum_n: Option<[f64; 3]>,
    /// Sum of the applied nodal forces (N).
    pub applied_force_sum_n: [f64; 3],
}

/// The displacement field and the solve report.
#[derive(Debug, Clone)]
pub struct Solution {
    /// Displacement of every node (mm), in the model's frame.
    pub displacement_mm: Vec<Vector3>,
    /// Reaction force (N) of each entry of `Model::fixed`, in that order (empty if not computed).
    pub reactions_n: Vec<f64>,
    /// What the solve did.
    pub report: SolveReport,
}

/// The solver `opts` asks for on a reduced system of `n` unknowns (`Auto` resolved).
fn resolve_kind(opts: &SolveOptions, n: usize) -> SolverKind {
    match opts.solver {
        SolverKind::Auto if n <= AUTO_DIRECT_MAX_DOFS => SolverKind::Cholesky,
        SolverKind::Auto => SolverKind::Cg,
        k => k,
    }
}

/// A report with the sizes of `sys` and no timings yet.
fn new_report(
    model: &Model,
    map: &DofMap,
    sys: &ReducedSystem,
    kind: SolverKind,
    assembly_s: f64,
) -> SolveReport {
    SolveReport {
        dofs: map.num_global(),
        reduced_dofs: sys.n,
        nnz_k: sys.nnz(),
        nnz_l: 0,
        solver: kind,
        ordering: None,
        cg_iterations: None,
        assembly_s,
        ordering_s: 0.0,
        symbolic_s: 0.0,
        factor_s: 0.0,
        solve_s: 0.0,
        total_s: 0.0,
        relative_residual: 0.0,
        peak_memory_estimate_bytes: 0,
        peak_rss_bytes: None,
        reaction_sum_n: None,
        applied_force_sum_n: model.total_force_n().into(),
    }
}

/// Solves the linear static problem of `model`.
pub fn solve(model: &Model, opts: &SolveOptions, progress: &dyn Progress) -> Result<Solution, FeaError> {
    let t0 = Instant::now();
    progress.stage("assembly", 0);
    let map = DofMap::build(model)?;
    let kind = resolve_kind(opts, map.num_reduced());
    let storage = match kind {
        SolverKind::Cholesky | SolverKind::Auto => Storage::Upper,
        SolverKind::Cg => Storage::Full,
    };
    let sys = assemble(model, &map, storage)?;
    progress.finish();
    let mut report = new_report(model, &map, &sys, kind, t0.elapsed().as_secs_f64());
    let ur = if sys.n == 0 {
        Vec::new()
    } else {
        match kind {
            SolverKind::Cholesky | SolverKind::Auto => {
                solve_cholesky(&sys, &map, opts.ordering, &mut report, progress)?
            }
            SolverKind::Cg => solve_cg(model, &sys, &map, opts, &mut report, progress)?,
        }
    };
    finish_solution(model, &map, &sys, &ur, opts, report, t0)
}

/// Residual, expansion to global dofs, reactions and the final timings of a solve.
fn finish_solution(
    model: &Model,
    map: &DofMap,
    sys: &ReducedSystem,
    ur: &[f64],
    opts: &SolveOptions,
    mut report: SolveReport,
    t0: Instant,
) -> Result<Solution, FeaError> {
    let n = sys.n;
    // Residual on the reduced system.
    if n > 0 {
        let mut r = vec![0.0; n];
        sys.matvec(ur, &mut r);
        let num = norm2(&r.iter().zip(&sys.rhs).map(|(a, b)| a - b).collect::<Vec<_>>());
        let den = norm2(&sys.rhs);
        report.relative_residual = if den > 0.0 { num / den } else { num };
    }
    let u = map.expand(ur);
    let reactions_n = if opts.reactions && !model.fixed.is_empty() {
        let r = reactions(model, &u)?;
        let mut s = [0.0; 3];
        let mut seen = std::collections::HashSet::new();
        for (f, v) in model.fixed.iter().zip(&r) {
            if seen.insert((f.node, f.axis)) {
                s[f.axis as usize] += v;
            }
        }
        report.reaction_sum_n = Some(s);
        r
    } else {
        Vec::new()
    };
    let displacement_mm = u.chunks_exact(3).map(|c| Vector3::new(c[0], c[1], c[2])).collect();
    report.total_s = t0.elapsed().as_secs_f64();
    report.peak_rss_bytes = peak_rss_bytes();
    Ok(Solution { displacement_mm, reactions_n, report })
}

/// Repeated direct solves of one model with different subsets of a fixed list of candidate
/// penalties switched on (the contact active set): the constraint map, the assembly of the base
/// model, the ordering and the symbolic factorization are made once, on a pattern that holds
/// every candidate; each solve copies the base values, adds the active candidates and runs only
/// the numeric factorization and the triangular solves.
pub(crate) struct PenaltySweep {
    map: DofMap,
    base: ReducedSystem,
    node_of: Vec<u32>,
    factor: Option<CholFactor>,
    ordering: Ordering,
    /// Assembly time of the base system (s), charged to the first solve.
    setup_s: f64,
    /// The first factorization's memory estimate (bytes).
    memory_bytes: u64,
    /// Keys and penalties of the candidates in the factorized matrix.
    factored: std::collections::BTreeMap<u64, crate::Penalty>,
    /// Solves made by a low-rank update of the factorization instead of a refactorization.
    pub(crate) low_rank_solves: usize,
    /// Numeric factorizations made.
    pub(crate) factorizations: usize,
}

/// Largest rank of a low-rank (Woodbury) update of the factorization: up to this many penalties
/// switched on or off since the last factorization are applied through `m + 1` block solves and
/// an `m × m` dense system instead of a new numeric factorization (`m` columns of `n` reduced
/// dofs are held in memory: 128 × 732 k dofs is 750 MB).
const LOW_RANK_MAX: usize = 128;

impl PenaltySweep {
    /// Prepares the sweep for `model` (its own penalties always on) and `candidates`; `None` when
    /// `opts` resolves to the iterative solver, which has no factorization to reuse.
    pub(crate) fn new(
        model: &Model,
        candidates: &[crate::Penalty],
        opts: &SolveOptions,
        progress: &dyn Progress,
    ) -> Result<Option<Self>, FeaError> {
        let t0 = Instant::now();
        progress.stage("assembly", 0);
        let map = DofMap::build(model)?;
        if resolve_kind(opts, map.num_reduced()) == SolverKind::Cg {
            progress.finish();
            return Ok(None);
        }
        let base = crate::assembly::assemble_with_pattern(model, &map, Storage::Upper, candidates)?;
        progress.finish();
        let node_of = reduced_nodes(&map);
        Ok(Some(PenaltySweep {
            map,
            base,
            node_of,
            factor: None,
            ordering: opts.ordering,
            setup_s: t0.elapsed().as_secs_f64(),
            memory_bytes: 0,
            factored: Default::default(),
            low_rank_solves: 0,
            factorizations: 0,
        }))
    }

    /// Solves `model` — the model of [`PenaltySweep::new`] with `active` (penalties on the dofs of
    /// the candidates, each with a key that names it across calls) appended to its penalties and
    /// `extra_forces` to its forces, used for the reactions — reusing the ordering and the
    /// symbolic factorization of the earlier solves. When the active penalties differ from those
    /// of the last factorization by at most [`LOW_RANK_MAX`], the solve updates that
    /// factorization by the Sherman–Morrison–Woodbury formula instead of refactorizing; when they
    /// are the same, it only solves.
    pub(crate) fn solve(
        &mut self,
        model: &Model,
        active: &[(u64, crate::Penalty)],
        extra_forces: &[crate::NodalForce],
        opts: &SolveOptions,
        progress: &dyn Progress,
    ) -> Result<Solution, FeaError> {
        let t0 = Instant::now();
        let mut sys = self.base.clone();
        let plain: Vec<crate::Penalty> = active.iter().map(|(_, p)| p.clone()).collect();
        crate::assembly::add_penalties(&mut sys, &self.map, &plain);
        for f in extra_forces {
            if f.node as usize >= model.mesh.num_nodes() || !f.force_n.iter().all(|v| v.is_finite()) {
                return Err(FeaError::InvalidModel { what: format!("contact force on node {}", f.node) });
            }
            for a in 0..3 {
                let (idx, coef, _) = self.map.terms(3 * f.node as usize + a);
                for (&r, &c) in idx.iter().zip(coef) {
                    sys.rhs[r as usize] += c * f.force_n[a];
                }
            }
        }
        let assembly_s = std::mem::take(&mut self.setup_s) + t0.elapsed().as_secs_f64();
        let mut report = new_report(model, &self.map, &sys, SolverKind::Cholesky, assembly_s);
        let new_set: std::collections::BTreeMap<u64, crate::Penalty> = active.iter().cloned().collect();
        let ur = if sys.n == 0 {
            Vec::new()
        } else {
            let mut ur = None;
            if let Some(f) = &self.factor {
                report.ordering = Some(self.ordering);
                report.nnz_l = f.symbolic.len_val();
                report.peak_memory_estimate_bytes = self.memory_bytes;
                // Penalties switched on (+k) and off (−k) since the factorization.
                let mut delta: Vec<(f64, &crate::Penalty)> = Vec::new();
                for (k, p) in &new_set {
                    if self.factored.get(k) != Some(p) {
                        delta.push((1.0, p));
                    }
                }
                for (k, p) in &self.factored {
                    match new_set.get(k) {
                        Some(q) if q == p => {}
                        _ => delta.push((-1.0, p)),
                    }
                }
                if delta.len() <= LOW_RANK_MAX {
                    let t = Instant::now();
                    progress.stage("solve (low-rank update)", 0);
                    let x = low_rank_solve(f, &self.map, &sys, &delta)?;
                    report.solve_s = t.elapsed().as_secs_f64();
                    progress.finish();
                    if let Some(x) = x {
                        if !delta.is_empty() {
                            self.low_rank_solves += 1;
                        }
                        ur = Some(x);
                    }
                }
            }
            match ur {
                Some(x) => x,
                None => {
                    match &mut self.factor {
                        Some(f) => f.refactor(&sys, &self.node_of, &mut report, progress)?,
                        None => {
                            self.factor = Some(CholFactor::new(
                                &sys,
                                &self.node_of,
                                self.ordering,
                                &mut report,
                                progress,
                            )?);
                            self.ordering = report.ordering.unwrap_or(self.ordering);
                            self.memory_bytes = report.peak_memory_estimate_bytes;
                        }
                    }
                    self.factored = new_set;
                    self.factorizations += 1;
                    let t = Instant::now();
                    progress.stage("solve", 0);
                    let f = self
                        .factor
                        .as_ref()
                        .ok_or_else(|| FeaError::SolverFailed { what: "no factor".into() })?;
                    let x = f.solve(&sys.rhs)?;
                    report.solve_s = t.elapsed().as_secs_f64();
                    progress.finish();
                    x
                }
            }
        };
        finish_solution(model, &self.map, &sys, &ur, opts, report, t0)
    }
}

/// Solves `sys` (matrix `A = A₀ + U C Uᵀ`, `A₀` the factorized matrix, the columns of `U` the
/// reduced vectors of the `delta` penalties and `C` their signed stiffnesses) by the
/// Sherman–Morrison–Woodbury formula `A⁻¹b = A₀⁻¹b − Z S⁻¹ Uᵀ A₀⁻¹ b`, `Z = A₀⁻¹U`,
/// `S = C⁻¹ + Uᵀ Z`, with one step of iterative refinement. `None` when `S` is singular or the
/// residual stays above [`LOW_RANK_RESIDUAL_REL`] (the caller refactorizes).
fn low_rank_solve(
    f: &CholFactor,
    map: &DofMap,
    sys: &ReducedSystem,
    delta: &[(f64, &crate::Penalty)],
) -> Result<Option<Vec<f64>>, FeaError> {
    let n = sys.n;
    let m = delta.len();
    let cols: Vec<Vec<(u32, f64)>> =
        delta.iter().map(|(_, p)| crate::assembly::reduced_terms(map, p)).collect();
    // Block solve of [U | b].
    let mut z = Mat::<f64>::zeros(n, m + 1);
    for (j, c) in cols.iter().enumerate() {
        for &(r, v) in c {
            z[(r as usize, j)] = v;
        }
    }
    for i in 0..n {
        z[(i, m)] = sys.rhs[i];
    }
    f.solve_block(&mut z)?;
    // S = C⁻¹ + Uᵀ Z, LU-factorized once.
    let mut smat = nalgebra::DMatrix::<f64>::zeros(m, m);
    for (i, c) in cols.iter().enumerate() {
        for j in 0..m {
            smat[(i, j)] = c.iter().map(|&(r, v)| v * z[(r as usize, j)]).sum::<f64>();
        }
        smat[(i, i)] += 1.0 / (delta[i].0 * delta[i].1.stiffness_n_per_mm);
    }
    let lu = smat.lu();
    // x = y − Z S⁻¹ Uᵀ y for y = A₀⁻¹ r.
    let correct = |y: &mut [f64], zc: &Mat<f64>| -> Option<()> {
        if m == 0 {
            return Some(());
        }
        let w = nalgebra::DVector::from_iterator(
            m,
            cols.iter().map(|c| c.iter().map(|&(r, v)| v * y[r as usize]).sum::<f64>()),
        );
        let t = lu.solve(&w)?;
        if !t.iter().all(|v| v.is_finite()) {
            return None;
        }
        y.par_iter_mut().enumerate().with_min_len(4096).for_each(|(i, yi)| {
            let mut s = 0.0;
            for j in 0..m {
                s += zc[(i, j)] * t[j];
            }
            *yi -= s;
        });
        Some(())
    };
    let mut x: Vec<f64> = (0..n).map(|i| z[(i, m)]).collect();
    if correct(&mut x, &z).is_none() {
        return Ok(None);
    }
    let den = norm2(&sys.rhs).max(f64::MIN_POSITIVE);
    let residual = |x: &[f64]| -> Vec<f64> {
        let mut r = vec![0.0; n];
        sys.matvec(x, &mut r);
        r.iter_mut().zip(&sys.rhs).for_each(|(a, b)| *a = b - *a);
        r
    };
    let r = residual(&x);
    // Refine unless already a hundredfold below the acceptance bound.
    if norm2(&r) / den > LOW_RANK_RESIDUAL_REL * 1e-2 {
        // One step of iterative refinement.
        let mut dx = f.solve(&r)?;
        if correct(&mut dx, &z).is_none() {
            return Ok(None);
        }
        x.iter_mut().zip(&dx).for_each(|(a, b)| *a += b);
        if norm2(&residual(&x)) / den > LOW_RANK_RESIDUAL_REL {
            return Ok(None);
        }
    }
    Ok(Some(x))
}

/// Euclidean norm, summed in fixed chunks in index order (deterministic).
fn norm2(x: &[f64]) -> f64 {
    dot(x, x).sqrt()
}

/// Number of parallel tasks faer's factorization and solves are split into. faer's parallel
/// supernodal kernels give results that depend on the task count, not on the threads that run
/// them, so a fixed count keeps the output bitwise identical on any machine and pool size.
const FACTOR_TASKS: usize = 8;

/// Chunk length of the deterministic parallel reductions.
const RED_CHUNK: usize = 4096;

/// Dot product with a thread-count-independent summation order.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let parts: Vec<f64> = a
        .par_chunks(RED_CHUNK)
        .zip(b.par_chunks(RED_CHUNK))
        .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>())
        .collect();
    parts.iter().sum()
}

/// The node of each reduced dof.
fn reduced_nodes(map: &DofMap) -> Vec<u32> {
    map.reduced_to_global().iter().map(|&d| d / 3).collect()
}

/// Serialises the calls into METIS (see [`nested_dissection`]).
static METIS_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Nested-dissection ordering of the reduced dofs from METIS on the node graph. Reduced dofs of
/// one node are consecutive (free dofs are numbered in global order), and stay together.
fn nested_dissection(sys: &ReducedSystem, node_of: &[u32]) -> Result<Vec<u32>, FeaError> {
    let n = sys.n;
    // Vertices: runs of reduced dofs with the same node.
    let mut vstart: Vec<u32> = Vec::new();
    let mut vert_of = vec![0u32; n];
    for r in 0..n {
        if r == 0 || node_of[r] != node_of[r - 1] {
            vstart.push(r as u32);
        }
        vert_of[r] = (vstart.len() - 1) as u32;
    }
    let nv = vstart.len();
    vstart.push(n as u32);
    // Lower neighbours of each vertex from the upper-triangle columns of its dofs.
    let lower: Vec<Vec<u32>> = (0..nv)
        .into_par_iter()
        .with_min_len(256)
        .map(|v| {
            let mut l: Vec<u32> = Vec::new();
            for j in vstart[v]..vstart[v + 1] {
                let j = j as usize;
                let (a, b) = (sys.col_ptr[j] as usize, sys.col_ptr[j + 1] as usize);
                for &i in &sys.row_idx[a..b] {
                    let u = vert_of[i as usize];
                    if (u as usize) < v {
                        l.push(u);
                    }
                }
            }
            l.sort_unstable();
            l.dedup();
            l
        })
        .collect();
    let mut deg = vec![0usize; nv];
    for (v, l) in lower.iter().enumerate() {
        deg[v] += l.len();
        for &u in l {
            deg[u as usize] += 1;
        }
    }
    let mut xadj = Vec::with_capacity(nv + 1);
    xadj.push(0i32);
    let mut acc = 0usize;
    for d in &deg {
        acc += d;
        if acc > i32::MAX as usize {
            return Err(FeaError::SolverFailed { what: "node graph too large for 32-bit METIS".into() });
        }
        xadj.push(acc as i32);
    }
    let mut fillp: Vec<usize> = xadj[..nv].iter().map(|&x| x as usize).collect();
    let mut adjncy = vec![0i32; acc];
    // Upper neighbours first in increasing order of u (from the lower lists of later vertices),
    // giving a deterministic adjacency order.
    for (v, l) in lower.iter().enumerate() {
        for &u in l {
            adjncy[fillp[v]] = u as i32;
            fillp[v] += 1;
        }
    }
    for (v, l) in lower.iter().enumerate() {
        for &u in l {
            adjncy[fillp[u as usize]] = v as i32;
            fillp[u as usize] += 1;
        }
    }
    drop(lower);
    let mut vwgt: Vec<i32> = (0..nv).map(|v| (vstart[v + 1] - vstart[v]) as i32).collect();
    let mut perm = vec![0i32; nv];
    let mut iperm = vec![0i32; nv];
    let mut options = [0i32; metis_sys::METIS_NOPTIONS as usize];
    let mut nvtxs = nv as i32;
    // SAFETY: `options` has METIS_NOPTIONS entries as METIS_SetDefaultOptions requires.
    #[allow(unsafe_code)]
    let rc = unsafe { metis_sys::METIS_SetDefaultOptions(options.as_mut_ptr()) };
    if rc != metis_sys::rstatus_et_METIS_OK {
        return Err(FeaError::SolverFailed { what: format!("METIS_SetDefaultOptions returned {rc}") });
    }
    // A fixed seed: METIS is then deterministic for a given graph.
    options[metis_sys::moptions_et_METIS_OPTION_SEED as usize] = 7;
    options[metis_sys::moptions_et_METIS_OPTION_NUMBERING as usize] = 0;
    // METIS draws from GKlib's process-wide random state (a static Mersenne Twister, seeded at
    // the start of each call), so two orderings computed at once would interleave their draws and
    // give schedule-dependent permutations. One call at a time keeps the ordering, hence the
    // factor and the displacements, bitwise reproducible (a poisoned lock only means another
    // call panicked; the state is reseeded anyway).
    let _metis = METIS_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    // SAFETY: xadj has nv+1 entries, adjncy xadj[nv] entries all in 0..nv (built above from
    // vertex indices), no self loops (u < v), symmetric; vwgt, perm and iperm have nv entries;
    // options has METIS_NOPTIONS entries. METIS reads the graph and writes only perm and iperm.
    #[allow(unsafe_code)]
    let rc = unsafe {
        metis_sys::METIS_NodeND(
            &mut nvtxs,
            xadj.as_mut_ptr(),
            adjncy.as_mut_ptr(),
            vwgt.as_mut_ptr(),
            options.as_mut_ptr(),
            perm.as_mut_ptr(),
            iperm.as_mut_ptr(),
        )
    };
    if rc != metis_sys::rstatus_et_METIS_OK {
        return Err(FeaError::SolverFailed { what: format!("METIS_NodeND returned {rc}") });
    }
    // perm[new] = old vertex; expand to dofs.
    let mut fwd = Vec::with_capacity(n);
    for &v in &perm {
        let v = v as usize;
        if v >= nv {
            return Err(FeaError::SolverFailed { what: "METIS returned an invalid permutation".into() });
        }
        fwd.extend(vstart[v]..vstart[v + 1]);
    }
    if fwd.len() != n {
        return Err(FeaError::SolverFailed { what: "METIS returned an invalid permutation".into() });
    }
    Ok(fwd)
}

fn solve_cholesky(
    sys: &ReducedSystem,
    map: &DofMap,
    ordering: Ordering,
    report: &mut SolveReport,
    progress: &dyn Progress,
) -> Result<Vec<f64>, FeaError> {
    let node_of = reduced_nodes(map);
    let f = CholFactor::new(sys, &node_of, ordering, report, progress)?;
    let t = Instant::now();
    progress.stage("solve", 0);
    let ur = f.solve(&sys.rhs)?;
    report.solve_s = t.elapsed().as_secs_f64();
    progress.finish();
    Ok(ur)
}

/// A sparse Cholesky factorization `P K Pᵀ = L Lᵀ`.
pub(crate) struct CholFactor {
    symbolic: faer::sparse::linalg::cholesky::SymbolicCholesky<u32>,
    values: Vec<f64>,
}

impl CholFactor {
    /// Orders and factorizes `sys` (upper storage); `node_of` groups dofs into graph vertices.
    pub(crate) fn new(
        sys: &ReducedSystem,
        node_of: &[u32],
        ordering: Ordering,
        report: &mut SolveReport,
        progress: &dyn Progress,
    ) -> Result<Self, FeaError> {
        let n = sys.n;
        let t = Instant::now();
        progress.stage("ordering", 0);
        // Small systems: METIS has nothing to dissect; AMD is as good.
        let ordering = if n < 64 { Ordering::Amd } else { ordering };
        report.ordering = Some(ordering);
        let fwd = match ordering {
            Ordering::NestedDissection => Some(nested_dissection(sys, node_of)?),
            Ordering::Amd => None,
        };
        let inv = fwd.as_ref().map(|f| {
            let mut inv = vec![0u32; n];
            for (k, &o) in f.iter().enumerate() {
                inv[o as usize] = k as u32;
            }
            inv
        });
        report.ordering_s += t.elapsed().as_secs_f64();
        progress.finish();
        let symb = SymbolicSparseColMatRef::new_checked(n, n, &sys.col_ptr, None, &sys.row_idx);
        let ord = match (&fwd, &inv) {
            (Some(f), Some(i)) => SymmetricOrdering::Custom(PermRef::new_checked(f, i, n)),
            _ => SymmetricOrdering::Amd,
        };
        let t = Instant::now();
        progress.stage("symbolic factorization", 0);
        let symbolic = factorize_symbolic_cholesky(symb, Side::Upper, ord, Default::default())
            .map_err(|e| FeaError::SolverFailed { what: format!("symbolic Cholesky: {e:?}") })?;
        if fwd.is_none() {
            report.ordering_s += t.elapsed().as_secs_f64();
        } else {
            report.symbolic_s += t.elapsed().as_secs_f64();
        }
        progress.finish();
        let len = symbolic.len_val();
        report.nnz_l += len;
        report.peak_memory_estimate_bytes +=
            (sys.nnz() * 12 + len * 8 + sys.nnz() * 12 + n * 64 + symbolic_index_bytes(&symbolic)) as u64;
        let mut f = CholFactor { symbolic, values: Vec::new() };
        f.refactor(sys, node_of, report, progress)?;
        Ok(f)
    }

    /// Factorizes `sys` again with the ordering and symbolic factorization of `self`: `sys` must
    /// have the pattern of the system `self` was made from (only its values may differ).
    pub(crate) fn refactor(
        &mut self,
        sys: &ReducedSystem,
        node_of: &[u32],
        report: &mut SolveReport,
        progress: &dyn Progress,
    ) -> Result<(), FeaError> {
        let n = sys.n;
        let symbolic = &self.symbolic;
        if symbolic.nrows() != n {
            return Err(FeaError::SolverFailed {
                what: "refactorization of a system of another size".into(),
            });
        }
        let symb = SymbolicSparseColMatRef::new_checked(n, n, &sys.col_ptr, None, &sys.row_idx);
        let len = symbolic.len_val();
        let t = Instant::now();
        progress.stage("numeric factorization", 0);
        let mut lval = std::mem::take(&mut self.values);
        if lval.len() != len {
            lval.clear();
            lval.try_reserve_exact(len).map_err(|_| FeaError::SolverFailed {
                what: format!(
                    "out of memory for a Cholesky factor of {len} entries ({} MiB)",
                    (len * 8) >> 20
                ),
            })?;
            lval.resize(len, 0.0);
        }
        let par = Par::rayon(FACTOR_TASKS);
        let req = symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default());
        let mut mem = MemBuffer::try_new(req).map_err(|_| FeaError::SolverFailed {
            what: "out of memory for the factorization workspace".into(),
        })?;
        let a = SparseColMatRef::new(symb, &sys.values);
        let perm_fwd: Vec<u32> = match symbolic.perm() {
            Some(p) => p.arrays().0.to_vec(),
            None => (0..n as u32).collect(),
        };
        match symbolic.factorize_numeric_llt::<f64>(
            &mut lval,
            a,
            Side::Upper,
            Default::default(),
            par,
            MemStack::new(&mut mem),
            Default::default(),
        ) {
            Ok(_) => {}
            Err(LltError::NonPositivePivot { index }) => {
                let r = perm_fwd.get(index).copied().unwrap_or(0) as usize;
                return Err(FeaError::Singular {
                    reduced_dof: r,
                    node: node_of.get(r).copied().unwrap_or(0),
                    what: "non-positive pivot: a rigid-body motion is left free by the supports, or a body is not connected"
                        .into(),
                });
            }
        };
        drop(mem);
        report.factor_s += t.elapsed().as_secs_f64();
        progress.finish();
        // Near-zero pivots: compare L_jj² with the permuted diagonal of K.
        let diag = sys.diagonal();
        let ldiag = factor_diagonal(symbolic, &lval);
        let mut worst = (f64::INFINITY, 0usize);
        for (k, &l) in ldiag.iter().enumerate() {
            let kd = diag[perm_fwd[k] as usize];
            let ratio = if kd > 0.0 { l * l / kd } else { 0.0 };
            if ratio < worst.0 {
                worst = (ratio, k);
            }
        }
        if worst.0 < CHOLESKY_PIVOT_REL {
            let r = perm_fwd[worst.1] as usize;
            return Err(FeaError::Singular {
                reduced_dof: r,
                node: node_of[r],
                what: format!(
                    "pivot ratio L_jj²/K_jj = {:.3e}: a rigid-body motion is left free by the supports, or a body is not connected",
                    worst.0
                ),
            });
        }
        self.values = lval;
        Ok(())
    }

    /// `K⁻¹ B` for the columns of `b` (in place).
    fn solve_block(&self, b: &mut Mat<f64>) -> Result<(), FeaError> {
        let par = Par::rayon(FACTOR_TASKS);
        let req = self.symbolic.solve_in_place_scratch::<f64>(b.ncols(), par);
        let mut mem = MemBuffer::try_new(req)
            .map_err(|_| FeaError::SolverFailed { what: "out of memory for the solve workspace".into() })?;
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            faer::Conj::No,
            b.as_mut(),
            par,
            MemStack::new(&mut mem),
        );
        Ok(())
    }

    /// `K⁻¹ b`.
    pub(crate) fn solve(&self, b: &[f64]) -> Result<Vec<f64>, FeaError> {
        let n = b.len();
        let par = Par::rayon(FACTOR_TASKS);
        let mut x = Mat::<f64>::zeros(n, 1);
        for (i, v) in b.iter().enumerate() {
            x[(i, 0)] = *v;
        }
        let req = self.symbolic.solve_in_place_scratch::<f64>(1, par);
        let mut mem = MemBuffer::try_new(req)
            .map_err(|_| FeaError::SolverFailed { what: "out of memory for the solve workspace".into() })?;
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            faer::Conj::No,
            x.as_mut(),
            par,
            MemStack::new(&mut mem),
        );
        let ur: Vec<f64> = (0..n).map(|i| x[(i, 0)]).collect();
        if !ur.iter().all(|v| v.is_finite()) {
            return Err(FeaError::Singular {
                reduced_dof: 0,
                node: 0,
                what: "the solution is not finite".into(),
            });
        }
        Ok(ur)
    }
}

/// Bytes of the factor's index arrays (row indices and pointers).
fn symbolic_index_bytes(s: &faer::sparse::linalg::cholesky::SymbolicCholesky<u32>) -> usize {
    match s.raw() {
        SymbolicCholeskyRaw::Supernodal(sn) => 4 * (sn.row_idx().len() + 4 * sn.n_supernodes()),
        SymbolicCholeskyRaw::Simplicial(sp) => 4 * (sp.row_idx().len() + sp.col_ptr().len()),
    }
}

/// The diagonal `L_jj` of the factor, in permuted order.
fn factor_diagonal(s: &faer::sparse::linalg::cholesky::SymbolicCholesky<u32>, values: &[f64]) -> Vec<f64> {
    let n = s.nrows();
    let mut d = vec![0.0; n];
    match s.raw() {
        SymbolicCholeskyRaw::Supernodal(sn) => {
            let l = SupernodalLltRef::new(sn, values);
            for k in 0..sn.n_supernodes() {
                let node = l.supernode(k);
                let start = node.start();
                let m = node.val();
                let w = m.ncols();
                for c in 0..w {
                    d[start + c] = m[(c, c)];
                }
            }
        }
        SymbolicCholeskyRaw::Simplicial(sp) => {
            let cp = sp.col_ptr();
            let ri = sp.row_idx();
            for j in 0..n {
                let (a, b) = (cp[j] as usize, cp[j + 1] as usize);
                if let Some(k) = (a..b).find(|&k| ri[k] as usize == j) {
                    d[j] = values[k];
                }
            }
        }
    }
    d
}

/// Preconditioner application `z = M⁻¹ r`.
/// One block of the block-Jacobi preconditioner: start, size, inverse.
type Block = (u32, u8, [f64; 9]);

enum Precond {
    Diag(Vec<f64>),
    /// Blocks: start index, size (1..3), inverse (row-major 3×3, upper-left `size×size` used).
    Blocks(Vec<Block>),
    TwoLevel(Box<crate::multigrid::TwoLevel>),
}

impl Precond {
    fn apply(&self, sys: &ReducedSystem, r: &[f64], z: &mut [f64]) -> Result<(), FeaError> {
        match self {
            Precond::TwoLevel(t) => t.apply(sys, r, z)?,
            Precond::Diag(d) => {
                z.par_iter_mut().zip(r.par_iter().zip(d.par_iter())).for_each(|(z, (r, d))| *z = r * d)
            }
            Precond::Blocks(b) => {
                // Blocks are disjoint and in order: process sequential slices per block.
                let mut rest: &mut [f64] = z;
                let mut pos = 0usize;
                let mut pieces: Vec<(&mut [f64], &Block)> = Vec::with_capacity(b.len());
                for blk in b {
                    let s = blk.0 as usize;
                    let (_, tail) = rest.split_at_mut(s - pos);
                    let (mine, tail) = tail.split_at_mut(blk.1 as usize);
                    pieces.push((mine, blk));
                    rest = tail;
                    pos = s + blk.1 as usize;
                }
                pieces.par_iter_mut().with_min_len(1024).for_each(|(zz, blk)| {
                    let (s, m, inv) = (blk.0 as usize, blk.1 as usize, &blk.2);
                    for i in 0..m {
                        let mut v = 0.0;
                        for j in 0..m {
                            v += inv[3 * i + j] * r[s + j];
                        }
                        zz[i] = v;
                    }
                });
            }
        }
        Ok(())
    }
}

fn solve_cg(
    model: &Model,
    sys: &ReducedSystem,
    map: &DofMap,
    opts: &SolveOptions,
    report: &mut SolveReport,
    progress: &dyn Progress,
) -> Result<Vec<f64>, FeaError> {
    let n = sys.n;
    let diag = sys.diagonal();
    if let Some(r) = diag.iter().position(|&d| d.is_nan() || d <= 0.0) {
        return Err(FeaError::Singular {
            reduced_dof: r,
            node: map.reduced_to_global()[r] / 3,
            what: "zero or negative stiffness on the diagonal: this dof is not connected to any element"
                .into(),
        });
    }
    let pc = match opts.preconditioner {
        Preconditioner::Jacobi => Precond::Diag(diag.iter().map(|d| 1.0 / d).collect()),
        Preconditioner::PMultigrid if model.mesh.order() == crate::TetOrder::Quadratic => {
            match crate::multigrid::TwoLevel::new(model, map, sys, report, progress)? {
                Some(t) => Precond::TwoLevel(Box::new(t)),
                None => Precond::Diag(diag.iter().map(|d| 1.0 / d).collect()),
            }
        }
        Preconditioner::BlockJacobi | Preconditioner::PMultigrid => {
            let node_of = reduced_nodes(map);
            let mut blocks = Vec::new();
            let mut r = 0;
            while r < n {
                let mut m = 1;
                while r + m < n && m < 3 && node_of[r + m] == node_of[r] {
                    m += 1;
                }
                let mut a = nalgebra::DMatrix::<f64>::zeros(m, m);
                for j in 0..m {
                    let c = r + j;
                    let (s, e) = (sys.col_ptr[c] as usize, sys.col_ptr[c + 1] as usize);
                    for k in s..e {
                        let i = sys.row_idx[k] as usize;
                        if i >= r && i < r + m {
                            a[(i - r, j)] = sys.values[k];
                        }
                    }
                }
                let inv = a.clone().try_inverse().unwrap_or_else(|| {
                    nalgebra::DMatrix::from_fn(m, m, |i, j| if i == j { 1.0 / a[(i, i)] } else { 0.0 })
                });
                let mut b = [0.0; 9];
                for i in 0..m {
                    for j in 0..m {
                        b[3 * i + j] = inv[(i, j)];
                    }
                }
                blocks.push((r as u32, m as u8, b));
                r += m;
            }
            Precond::Blocks(blocks)
        }
    };
    report.peak_memory_estimate_bytes = (sys.nnz() * 12 + n * 8 * 8) as u64;
    let t = Instant::now();
    progress.stage("conjugate gradients", opts.cg_max_iterations as u64);
    let b = &sys.rhs;
    let bnorm = norm2(b);
    let mut x = vec![0.0; n];
    if bnorm == 0.0 {
        report.cg_iterations = Some(0);
        return Ok(x);
    }
    let tol = opts.cg_rel_tol.max(SOLVER_REL_TOL) * bnorm;
    let mut r = b.clone();
    let mut z = vec![0.0; n];
    pc.apply(sys, &r, &mut z)?;
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let mut q = vec![0.0; n];
    let mut it = 0;
    loop {
        let rn = norm2(&r);
        if rn <= tol {
            break;
        }
        if it >= opts.cg_max_iterations {
            return Err(FeaError::SolverFailed {
                what: format!(
                    "CG did not converge in {it} iterations (relative residual {:.3e})",
                    rn / bnorm
                ),
            });
        }
        sys.matvec(&p, &mut q);
        let pq = dot(&p, &q);
        if pq.is_nan() || pq <= 0.0 {
            return Err(FeaError::Singular {
                reduced_dof: 0,
                node: 0,
                what: format!("CG met non-positive curvature pᵀKp = {pq:.3e} at iteration {it}: the model is not positive definite"),
            });
        }
        let alpha = rz / pq;
        x.par_iter_mut().zip(p.par_iter()).for_each(|(x, p)| *x += alpha * p);
        r.par_iter_mut().zip(q.par_iter()).for_each(|(r, q)| *r -= alpha * q);
        pc.apply(sys, &r, &mut z)?;
        let rz_new = dot(&r, &z);
        let beta = rz_new / rz;
        rz = rz_new;
        p.par_iter_mut().zip(z.par_iter()).for_each(|(p, z)| *p = z + beta * *p);
        it += 1;
        if it % 50 == 0 {
            progress.advance(50);
        }
    }
    report.cg_iterations = Some(it);
    report.solve_s = t.elapsed().as_secs_f64();
    progress.finish();
    Ok(x)
}

/// Peak resident set size (VmHWM) of this process, from `/proc/self/status` (Linux only).
pub fn peak_rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}
