//! Fine occlusion (the plaster paper, §3.2, Eqs. 2–7): the upper arch, a rigid body, falls under
//! gravity onto the fixed lower arch and settles with collision response and damping.
//!
//! * **Body.** Mass and inertia from the upper mesh's surface as a thin shell of uniform areal
//!   density (scans are open, so a solid's volume is undefined; the shell is exact for any
//!   triangle soup): per triangle, `∫ x xᵀ dA = A/12 (Σ vᵢvᵢᵀ + s sᵀ)` with `s = Σ vᵢ` (the exact
//!   second moment of a triangle), summed, moved to the centroid. The mass is normalised to 1: the
//!   settled pose depends only on the ratios stiffness/mass and damping/mass, which the options give
//!   (units 1/s² and 1/s), so no density is needed.
//! * **Forces.** Gravity `m g` along `down` (the lower's occlusal normal, reversed) applied at the
//!   [`LoadPoint`]. Contact: every vertex of either arch that lies behind the other arch's surface
//!   (found by [`jawcad_mesh::bvh_pairs::vertex_contacts_coherent`], which reuses the candidate
//!   pairs of earlier steps while the upper has moved less than a slack) pushes with `k δ n` (penalty; δ the
//!   penetration depth, n the other surface's outward normal there), on the upper at the vertex (or
//!   its reaction, for a lower vertex inside the upper). Eq. 2: `a = (m g + Σ fᵢ)/m`; Eq. 5:
//!   `α = I⁻¹ Σ rᵢ × fᵢ`.
//! * **Integrator.** The explicit update of Eqs. 3–4 and 6–7 (constant acceleration over the step)
//!   is stable only for `Δt < 2/√(k/m)`, which with stiff contacts (penetration of microns) needs
//!   tens of thousands of steps; we use the same equations with the contact forces taken at the
//!   *end* of the step, linearised (backward Euler on the 6 degrees of freedom: `(M + Δt D + Δt² K)
//!   u⁺ = M u + Δt f`, `K = Σ k Jᵢᵀ Jᵢ` with `Jᵢ = [nᵢ; rᵢ × nᵢ]`), then `p ← p + Δt v⁺` and the
//!   orientation turned by `Δt ω⁺` (Eqs. 3–4, 6–7 with the end-of-step acceleration). It is
//!   unconditionally stable and dissipative, so steps of milliseconds with stiff contacts converge.
//! * **Damping** (the paper: a damper is needed for convergence): viscous, proportional to the
//!   mass matrix (`D = c M`) plus a stiffness-proportional contact damper (`β K`).
//! * **Stop** when the largest motion of any point of the upper per step (`|Δp| + |Δθ| R`, R the
//!   largest distance of a vertex from the centroid) stays below `stop_motion_mm` for `stop_steps`
//!   steps with the arches in contact.
//!
//! Frames: poses map the upper scan's coordinates into the lower scan's (mm).

use crate::error::DentalError;
use jawcad_core::{Isometry3, Matrix3, Point3, UnitQuaternion, Vector3};
use jawcad_mesh::bvh_pairs::{vertex_contacts_coherent, ContactBody, ContactScratch, ContactSet};
use jawcad_mesh::TriMesh;
use nalgebra::{Matrix6, Vector6};
use serde::Serialize;

/// Mass properties of a mesh as a thin shell of uniform areal density, per unit mass.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MassProperties {
    /// Surface area (mm²).
    pub area_mm2: f64,
    /// Centre of mass (mesh frame, mm).
    pub centre: Point3,
    /// Inertia tensor about the centre of mass per unit mass (mm²), mesh axes.
    pub inertia_per_mass_mm2: Matrix3,
}

/// The thin-shell mass properties of `mesh` (module documentation); `None` for a mesh of zero area.
pub fn shell_mass_properties(mesh: &TriMesh) -> Option<MassProperties> {
    let mut area = 0.0;
    let mut first = Vector3::zeros();
    let mut second = Matrix3::zeros();
    let pos = mesh.positions();
    for t in mesh.triangles() {
        let [a, b, c] = t.map(|i| pos[i as usize].coords);
        let ar = 0.5 * (b - a).cross(&(c - a)).norm();
        if ar.is_nan() || ar <= 0.0 {
            continue;
        }
        let s = a + b + c;
        area += ar;
        first += s * (ar / 3.0);
        second +=
            (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose()) * (ar / 12.0);
    }
    if area.is_nan() || area <= 0.0 {
        return None;
    }
    let com = first / area;
    // Second moment about the centre, per unit mass: E[x xᵀ] − c cᵀ.
    let cov = second / area - com * com.transpose();
    let inertia = Matrix3::identity() * cov.trace() - cov;
    Some(MassProperties { area_mm2: area, centre: Point3::from(com), inertia_per_mass_mm2: inertia })
}

/// Where the closing force (gravity) acts on the upper arch.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum LoadPoint {
    /// At the centre of mass (the paper's falling maxilla).
    CentreOfMass,
    /// At this point of the upper arch (upper scan frame, mm): for example the centre of the molar
    /// region, where the masseters' resultant acts in a real bite.
    Point(Point3),
}

/// Options of the settling simulation (defaults tuned on the phantom arches and the casts).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SettleOptions {
    /// Gravity (mm/s²). Default 9810.
    pub gravity_mm_s2: f64,
    /// Time step (s). Default 0.002.
    pub time_step_s: f64,
    /// Contact stiffness per penetrating vertex over the mass (1/s²). Default 2e7.
    pub contact_stiffness_per_s2: f64,
    /// Viscous damping over the mass (1/s). Default 80.
    pub damping_per_s: f64,
    /// Stiffness-proportional contact damping β (s). Default 0.002.
    pub contact_damping_s: f64,
    /// Contacts are searched within this distance at the first step (mm). Default 0.5.
    pub margin_mm: f64,
    /// Later steps search within 1.5 times the previous step's largest motion (and 1.5 times the
    /// deepest penetration) plus this skin, capped at `margin_mm` (mm): a vertex farther away cannot
    /// penetrate within one step. Default 0.02.
    pub contact_skin_mm: f64,
    /// Stop when every point moves less than this per step, or less than `stop_steps` times this
    /// over the last `stop_steps` steps (mm). Default 5e-4 (2e-4 took twice the steps and chose bites of the same quality).
    pub stop_motion_mm: f64,
    /// ... for this many consecutive steps. Default 10.
    pub stop_steps: usize,
    /// Most steps. Default 3000.
    pub max_steps: usize,
    /// Candidate pairs are found within the margin plus this slack and reused while the upper
    /// has moved less than it (temporal coherence; the contacts are the same) (mm). Default 0.1.
    pub coherence_slack_mm: f64,
    /// A run whose upper arch moves farther than this from its start (largest displacement of a
    /// point, mm) has slid off the other arch: it stops, not converged. Default 10.
    pub escape_mm: f64,
}

impl Default for SettleOptions {
    fn default() -> Self {
        SettleOptions {
            gravity_mm_s2: 9810.0,
            time_step_s: 0.002,
            contact_stiffness_per_s2: 2e7,
            damping_per_s: 80.0,
            contact_damping_s: 0.002,
            margin_mm: 0.5,
            contact_skin_mm: 0.02,
            stop_motion_mm: 5e-4,
            stop_steps: 10,
            max_steps: 3000,
            coherence_slack_mm: 0.1,
            escape_mm: 10.0,
        }
    }
}

impl SettleOptions {
    pub(crate) fn validate(&self) -> Result<(), DentalError> {
        let pos = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(DentalError::BadOption {
                    name,
                    value: v,
                    reason: "must be a positive finite number".into(),
                })
            }
        };
        pos("SettleOptions::gravity_mm_s2", self.gravity_mm_s2)?;
        pos("SettleOptions::time_step_s", self.time_step_s)?;
        pos("SettleOptions::contact_stiffness_per_s2", self.contact_stiffness_per_s2)?;
        pos("SettleOptions::margin_mm", self.margin_mm)?;
        pos("SettleOptions::contact_skin_mm", self.contact_skin_mm)?;
        pos("SettleOptions::stop_motion_mm", self.stop_motion_mm)?;
        pos("SettleOptions::escape_mm", self.escape_mm)?;
        pos("SettleOptions::coherence_slack_mm", self.coherence_slack_mm)?;
        if !(self.damping_per_s.is_finite() && self.damping_per_s >= 0.0) {
            return Err(DentalError::BadOption {
                name: "SettleOptions::damping_per_s",
                value: self.damping_per_s,
                reason: "must be finite and ≥ 0".into(),
            });
        }
        if !(self.contact_damping_s.is_finite() && self.contact_damping_s >= 0.0) {
            return Err(DentalError::BadOption {
                name: "SettleOptions::contact_damping_s",
                value: self.contact_damping_s,
                reason: "must be finite and ≥ 0".into(),
            });
        }
        if self.max_steps == 0 || self.stop_steps == 0 {
            return Err(DentalError::BadOption {
                name: "SettleOptions::max_steps",
                value: self.max_steps.min(self.stop_steps) as f64,
                reason: "max_steps and stop_steps must be at least 1".into(),
            });
        }
        Ok(())
    }
}

/// The outcome of one settling run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SettleResult {
    /// Final pose (upper scan → lower scan frame).
    pub pose: Isometry3,
    /// Steps taken.
    pub steps: usize,
    /// Whether the stop criterion was met (otherwise `max_steps` ran out).
    pub converged: bool,
    /// Penetrating vertices at the last step.
    pub contacts: usize,
    /// Deepest penetration at the last step, as the simulation saw it (mm).
    pub sim_max_penetration_mm: f64,
    /// Height of the load point along the lower's occlusal normal (lower scan frame, mm): the
    /// potential energy per unit weight.
    pub load_height_mm: f64,
}

/// The settling simulation of an upper arch on a lower arch, with reusable buffers.
#[derive(Clone)]
pub struct Settler<'a> {
    lower: &'a ContactBody<'a>,
    upper: &'a ContactBody<'a>,
    mass: MassProperties,
    radius: f64,
    scratch: ContactScratch,
    set: ContactSet,
}

impl<'a> Settler<'a> {
    /// Prepares the simulation of `upper` on the fixed `lower`.
    pub fn new(upper: &'a ContactBody<'a>, lower: &'a ContactBody<'a>) -> Result<Self, DentalError> {
        let mass = shell_mass_properties(upper.mesh()).ok_or_else(|| DentalError::BadInput {
            what: "upper arch".into(),
            reason: "the mesh has zero surface area".into(),
        })?;
        let radius =
            upper.mesh().positions().iter().map(|p| (p - mass.centre).norm()).fold(0.0, f64::max).max(1.0);
        Ok(Settler {
            lower,
            upper,
            mass,
            radius,
            scratch: ContactScratch::default(),
            set: ContactSet::default(),
        })
    }

    /// The upper arch's mass properties.
    pub fn mass(&self) -> &MassProperties {
        &self.mass
    }

    /// Runs the simulation from `start` with gravity along the unit vector `down` (lower scan frame)
    /// acting at `load`.
    pub fn settle(
        &mut self,
        start: &Isometry3,
        down: &Vector3,
        load: &LoadPoint,
        opts: &SettleOptions,
    ) -> SettleResult {
        let h = opts.time_step_s;
        let k = opts.contact_stiffness_per_s2;
        let g = down.normalize() * opts.gravity_mm_s2;
        let load_body = match load {
            LoadPoint::CentreOfMass => self.mass.centre,
            LoadPoint::Point(p) => *p,
        };
        let mut pose = *start;
        let mut u = Vector6::<f64>::zeros();
        let mut quiet = 0usize;
        let mut steps = 0usize;
        let mut converged = false;
        let mut contacts = 0usize;
        let mut deepest = 0.0f64;
        let mut margin = opts.margin_mm;
        let mut window: std::collections::VecDeque<(Point3, UnitQuaternion)> =
            std::collections::VecDeque::with_capacity(opts.stop_steps + 1);
        for step in 0..opts.max_steps {
            steps = step + 1;
            vertex_contacts_coherent(
                self.lower,
                self.upper,
                &pose,
                margin,
                opts.coherence_slack_mm,
                &mut self.scratch,
                &mut self.set,
            );
            let c = pose * self.mass.centre;
            let mut f = Vector6::<f64>::zeros();
            let lp = pose * load_body;
            let tg = (lp - c).cross(&g);
            f.fixed_rows_mut::<3>(0).copy_from(&g);
            f.fixed_rows_mut::<3>(3).copy_from(&tg);
            let mut kk = Matrix6::<f64>::zeros();
            contacts = 0;
            deepest = 0.0;
            let add = |p: &Point3, n: &Vector3, depth: f64, f: &mut Vector6<f64>, kk: &mut Matrix6<f64>| {
                let r = p - c;
                let rn = r.cross(n);
                let j = Vector6::new(n.x, n.y, n.z, rn.x, rn.y, rn.z);
                *f += j * (k * depth);
                *kk += j * j.transpose() * k;
            };
            for vc in &self.set.b_vertices {
                if vc.signed_distance_mm < 0.0 {
                    contacts += 1;
                    deepest = deepest.max(-vc.signed_distance_mm);
                    add(&vc.point, &vc.normal, -vc.signed_distance_mm, &mut f, &mut kk);
                }
            }
            for vc in &self.set.a_vertices {
                if vc.signed_distance_mm < 0.0 {
                    contacts += 1;
                    deepest = deepest.max(-vc.signed_distance_mm);
                    add(&vc.point, &(-vc.normal), -vc.signed_distance_mm, &mut f, &mut kk);
                }
            }
            let rot = pose.rotation.to_rotation_matrix();
            let iw = rot.matrix() * self.mass.inertia_per_mass_mm2 * rot.matrix().transpose();
            let mut m = Matrix6::<f64>::zeros();
            m.fixed_view_mut::<3, 3>(0, 0).copy_from(&Matrix3::identity());
            m.fixed_view_mut::<3, 3>(3, 3).copy_from(&iw);
            let a = m * (1.0 + h * opts.damping_per_s) + kk * (h * opts.contact_damping_s + h * h);
            let rhs = m * u + f * h;
            let Some(un) = a.cholesky().map(|ch| ch.solve(&rhs)) else { break };
            u = un;
            let dp = Vector3::new(u[0], u[1], u[2]) * h;
            let dth = Vector3::new(u[3], u[4], u[5]) * h;
            let dq = UnitQuaternion::from_scaled_axis(dth);
            // Turn about the centre of mass, then move it.
            let about = Isometry3::translation(c.x, c.y, c.z)
                * Isometry3::from_parts(dp.into(), dq)
                * Isometry3::translation(-c.x, -c.y, -c.z);
            pose = about * pose;
            let motion = dp.norm() + dth.norm() * self.radius;
            margin = (1.5 * motion + opts.contact_skin_mm)
                .max(1.5 * deepest + opts.contact_skin_mm)
                .min(opts.margin_mm);
            // Net motion over a window of `stop_steps` steps (chatter between contact states
            // cancels out in it).
            let cw = pose * self.mass.centre;
            window.push_back((cw, pose.rotation));
            if window.len() > opts.stop_steps {
                window.pop_front();
            }
            let (c_start, q_start) = (start * self.mass.centre, start.rotation);
            if (cw - c_start).norm() + q_start.angle_to(&pose.rotation) * self.radius > opts.escape_mm {
                break;
            }
            let (c0, q0) = window[0];
            let net = (cw - c0).norm() + q0.angle_to(&pose.rotation) * self.radius;
            if contacts > 0
                && (motion < opts.stop_motion_mm || net < opts.stop_motion_mm * opts.stop_steps as f64)
            {
                quiet += 1;
                if quiet >= opts.stop_steps {
                    converged = true;
                    break;
                }
            } else {
                quiet = 0;
            }
        }
        let load_height_mm = -(pose * load_body).coords.dot(&down.normalize());
        SettleResult { pose, steps, converged, contacts, sim_max_penetration_mm: deepest, load_height_mm }
    }
}
