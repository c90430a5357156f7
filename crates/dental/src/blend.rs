//! Mass-spring-damper relaxation of a blending surface: the plaster paper, §3.3, Eqs. 8–10
//! (after Terzopoulos et al. 1987).
//!
//! Every node `i` of mass `m` feels a damping force and the spring-damper forces of its neighbours,
//!
//! ```text
//! F_i  = −K_D V_i + Σ_j f_ij,                                   (Eq. 8)
//! f_ij = −K_S (|L_ij| − l_ij) L_ij/|L_ij| − K_D V_ij,   L_ij = P_i − P_j,
//! V_ij = ((V_i − V_j)·L̂_ij) L̂_ij,
//! V'_i = V_i + F_i/m Δt,                                        (Eq. 9)
//! P'_i = P_i + V'_i Δt.                                          (Eq. 10, standard form)
//! ```
//!
//! The paper's Eq. 8 prints both forces with a `+` sign, which would pump energy in; restoring
//! forces oppose the stretch and the velocity, so we use the standard signs above. Its Eq. 10,
//! `P' = V Δt + ½ a Δt²`, leaves out the previous position; we use the semi-implicit (symplectic)
//! Euler step `P' = P + V' Δt`, which is the standard form and is stable for the step we choose.
//!
//! **Units.** The paper's defaults `K_S = 1500`, `K_D = 4.5`, `m = 0.1 g` are read in SI:
//! `K_S = 1500 N/m`, `K_D = 4.5 N·s/m`, `m = 10⁻⁴ kg`. Positions are in mm; only the ratios
//! `K_S/m` (1/s²) and `K_D/m` (1/s) enter the motion, so the trajectory in time is the same in any
//! consistent unit system. Time is in s.
//!
//! **Damping and time step.** With these values the damping is strong (`K_D/m = 4.5·10⁴ /s`), so an
//! explicit damping term would need `Δt < 2m/K_D ≈ 44 µs`. We treat each node's own damping terms
//! implicitly (its velocity in the damping forces is the new one, the neighbours' velocities the
//! old ones: one Jacobi sweep, which is diagonally dominant and therefore stable) and the spring
//! forces explicitly. The step is chosen from the Gershgorin bound of the stiffness,
//! `Δt² K_S λ_max < 4 (m + Δt K_D)` with `λ_max = 2 · max degree`, times a safety factor of ½.
//!
//! **Rest.** The iteration stops when no node moves more than `rest_tolerance_mm` in one step (or
//! after `max_iterations`); the report gives the iterations, the last step's largest motion and the
//! largest remaining net spring force.
//!
//! **Rest lengths.** `l_ij` is the paper's "original length". With `l_ij` equal to the initial
//! lengths the initial mesh would already be at rest; the blend therefore uses zero rest lengths by
//! default (the membrane limit: the rest state of nodes that move along `z` only is the discrete
//! harmonic height field over the fixed rows), and any positive rest length can be given per spring.

use crate::DentalError;
use jawcad_core::{Point3, Vector3};
use serde::Serialize;

/// One spring between two nodes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Spring {
    /// First node.
    pub a: u32,
    /// Second node.
    pub b: u32,
    /// Rest length `l_ij` (mm).
    pub rest_mm: f64,
}

/// How a node may move.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[non_exhaustive]
pub enum NodeMotion {
    /// Held in place (a boundary row).
    Fixed,
    /// Moves freely in 3-D.
    Free,
    /// Moves only along the z axis of the positions' frame (keeps a height field a height field).
    AlongZ,
}

/// Parameters of the mass-spring-damper system (paper defaults; see the module docs for units).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MassSpringOptions {
    /// Spring constant `K_S` (N/m).
    pub spring_n_per_m: f64,
    /// Damping coefficient `K_D` (N·s/m), for both the node and the spring dampers.
    pub damping_ns_per_m: f64,
    /// Node mass `m` (g).
    pub mass_g: f64,
    /// Time step (s); `None` picks the stable step described in the module docs.
    pub time_step_s: Option<f64>,
    /// At rest when no node moves more than this in one step (mm).
    pub rest_tolerance_mm: f64,
    /// Most steps.
    pub max_iterations: usize,
}

impl Default for MassSpringOptions {
    /// `K_S = 1500`, `K_D = 4.5`, `m = 0.1 g` (the paper), automatic step, rest at 0.1 nm per step,
    /// at most 20 000 steps.
    fn default() -> Self {
        MassSpringOptions {
            spring_n_per_m: 1500.0,
            damping_ns_per_m: 4.5,
            mass_g: 0.1,
            time_step_s: None,
            rest_tolerance_mm: 1e-7,
            max_iterations: 20_000,
        }
    }
}

/// What [`relax`] did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RelaxReport {
    /// Steps taken.
    pub iterations: usize,
    /// Whether the rest tolerance was reached.
    pub converged: bool,
    /// Largest motion of a node in the last step (mm): the residual motion.
    pub residual_motion_mm: f64,
    /// Largest net spring force left on a moving node (N), along its allowed directions.
    pub residual_force_n: f64,
    /// Time step used (s).
    pub time_step_s: f64,
    /// Simulated time (s).
    pub simulated_time_s: f64,
    /// Largest displacement of a node from its start (mm).
    pub max_displacement_mm: f64,
}

/// Relaxes `positions` (mm) under the springs, holding the `Fixed` nodes, until at rest.
///
/// Errors: `motion` of another length than `positions`, a spring naming a missing node or itself,
/// a negative or non-finite rest length, or non-positive / non-finite parameters.
pub fn relax(
    positions: &mut [Point3],
    springs: &[Spring],
    motion: &[NodeMotion],
    opts: &MassSpringOptions,
) -> Result<RelaxReport, DentalError> {
    let n = positions.len();
    if motion.len() != n {
        return Err(DentalError::BadInput {
            what: "mass-spring nodes".into(),
            reason: format!("{} motions for {} nodes", motion.len(), n),
        });
    }
    for (name, v) in [
        ("MassSpringOptions::spring_n_per_m", opts.spring_n_per_m),
        ("MassSpringOptions::damping_ns_per_m", opts.damping_ns_per_m),
        ("MassSpringOptions::mass_g", opts.mass_g),
        ("MassSpringOptions::rest_tolerance_mm", opts.rest_tolerance_mm),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(DentalError::BadOption { name, value: v, reason: "must be finite and > 0".into() });
        }
    }
    if let Some(dt) = opts.time_step_s {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(DentalError::BadOption {
                name: "MassSpringOptions::time_step_s",
                value: dt,
                reason: "must be finite and > 0".into(),
            });
        }
    }
    for (k, s) in springs.iter().enumerate() {
        if s.a as usize >= n
            || s.b as usize >= n
            || s.a == s.b
            || !(s.rest_mm.is_finite() && s.rest_mm >= 0.0)
        {
            return Err(DentalError::BadInput {
                what: "mass-spring springs".into(),
                reason: format!(
                    "spring {k} ({} – {}, rest {} mm) is invalid for {n} nodes",
                    s.a, s.b, s.rest_mm
                ),
            });
        }
    }
    // Ratios per unit mass (SI mass, mm lengths): k/m in 1/s², c/m in 1/s.
    let mass_kg = opts.mass_g * 1e-3;
    let km = opts.spring_n_per_m / mass_kg;
    let cm = opts.damping_ns_per_m / mass_kg;
    let mut degree = vec![0u32; n];
    for s in springs {
        degree[s.a as usize] += 1;
        degree[s.b as usize] += 1;
    }
    let lam = 2.0 * degree.iter().copied().max().unwrap_or(0).max(1) as f64;
    let dt = opts.time_step_s.unwrap_or_else(|| {
        // Largest dt with dt² km λ < 4 (1 + dt cm), halved.
        let a = km * lam;
        0.5 * (4.0 * cm + (16.0 * cm * cm + 16.0 * a).sqrt()) / (2.0 * a)
    });
    // Flat arrays for the hot loop.
    let mut x: Vec<[f64; 3]> = positions.iter().map(|p| [p.x, p.y, p.z]).collect();
    let start = x.clone();
    let mut v = vec![[0.0f64; 3]; n];
    let mut force = vec![[0.0f64; 3]; n];
    // Per node: Σ over its springs of the damping "weight" along the allowed directions, and the
    // explicit neighbour damping term.
    let mut diag = vec![0.0f64; n];
    let mut nbr = vec![[0.0f64; 3]; n];
    let mut report = RelaxReport {
        iterations: 0,
        converged: false,
        residual_motion_mm: 0.0,
        residual_force_n: 0.0,
        time_step_s: dt,
        simulated_time_s: 0.0,
        max_displacement_mm: 0.0,
    };
    let project = |m: NodeMotion, f: [f64; 3]| -> [f64; 3] {
        match m {
            NodeMotion::Fixed => [0.0; 3],
            NodeMotion::Free => f,
            NodeMotion::AlongZ => [0.0, 0.0, f[2]],
        }
    };
    let mut last_force = 0.0;
    for it in 0..opts.max_iterations {
        for f in force.iter_mut() {
            *f = [0.0; 3];
        }
        diag.iter_mut().for_each(|d| *d = 0.0);
        for w in nbr.iter_mut() {
            *w = [0.0; 3];
        }
        for s in springs {
            let (a, b) = (s.a as usize, s.b as usize);
            let l = [x[a][0] - x[b][0], x[a][1] - x[b][1], x[a][2] - x[b][2]];
            let len = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
            if len <= 0.0 {
                continue;
            }
            let u = [l[0] / len, l[1] / len, l[2] / len];
            // Spring force on a (per unit mass): −k (|L| − l) L̂.
            let fs = -km * (len - s.rest_mm);
            for c in 0..3 {
                force[a][c] += fs * u[c];
                force[b][c] -= fs * u[c];
            }
            // Relative damping −c ((V_a − V_b)·û) û: V_a implicit (diagonal), V_b explicit.
            let ua = project(motion[a], u);
            let ub = project(motion[b], u);
            diag[a] += cm * (ua[0] * u[0] + ua[1] * u[1] + ua[2] * u[2]);
            diag[b] += cm * (ub[0] * u[0] + ub[1] * u[1] + ub[2] * u[2]);
            let vb = v[b][0] * u[0] + v[b][1] * u[1] + v[b][2] * u[2];
            let va = v[a][0] * u[0] + v[a][1] * u[1] + v[a][2] * u[2];
            for c in 0..3 {
                nbr[a][c] += cm * vb * u[c];
                nbr[b][c] += cm * va * u[c];
            }
        }
        let mut max_step2 = 0.0f64;
        let mut max_f2 = 0.0f64;
        for i in 0..n {
            if motion[i] == NodeMotion::Fixed {
                continue;
            }
            let f = project(motion[i], force[i]);
            let nb = project(motion[i], nbr[i]);
            max_f2 = max_f2.max(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
            // V' (1 + dt (c + diag)) = V + dt (F + nbr), per allowed component.
            let den = 1.0 + dt * (cm + diag[i]);
            let mut step2 = 0.0;
            for c in 0..3 {
                let free = match motion[i] {
                    NodeMotion::AlongZ => c == 2,
                    _ => true,
                };
                if !free {
                    v[i][c] = 0.0;
                    continue;
                }
                v[i][c] = (v[i][c] + dt * (f[c] + nb[c])) / den;
                let dx = v[i][c] * dt;
                x[i][c] += dx;
                step2 += dx * dx;
            }
            max_step2 = max_step2.max(step2);
        }
        report.iterations = it + 1;
        report.residual_motion_mm = max_step2.sqrt();
        last_force = max_f2.sqrt() * mass_kg * 1e-3; // per-unit-mass mm/s² → N (m/s² · kg).
        if report.residual_motion_mm <= opts.rest_tolerance_mm && it > 0 {
            report.converged = true;
            break;
        }
    }
    report.residual_force_n = last_force;
    report.simulated_time_s = dt * report.iterations as f64;
    let mut maxd = 0.0f64;
    for (i, p) in positions.iter_mut().enumerate() {
        let d = Vector3::new(x[i][0] - start[i][0], x[i][1] - start[i][1], x[i][2] - start[i][2]).norm();
        maxd = maxd.max(d);
        *p = Point3::new(x[i][0], x[i][1], x[i][2]);
    }
    report.max_displacement_mm = maxd;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_fixed_one_free_rests_midway() {
        let mut p = vec![Point3::new(0.0, 0.0, 0.0), Point3::new(3.0, 1.0, 0.0), Point3::new(10.0, 0.0, 0.0)];
        let s = [Spring { a: 0, b: 1, rest_mm: 0.0 }, Spring { a: 1, b: 2, rest_mm: 0.0 }];
        let m = [NodeMotion::Fixed, NodeMotion::Free, NodeMotion::Fixed];
        let r = relax(&mut p, &s, &m, &MassSpringOptions::default()).unwrap();
        assert!(r.converged, "{r:?}");
        assert!((p[1] - Point3::new(5.0, 0.0, 0.0)).norm() < 1e-3, "{:?}", p[1]);
    }
}
