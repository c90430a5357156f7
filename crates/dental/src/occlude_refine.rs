//! Final refinement of a settled bite toward **maximal contact area** (centric occlusion as the
//! plaster paper, §3.2, defines it: the position where the opposing teeth come together "at maximal
//! area of contact with a maximum amount of force"; a technician bites the casts by hand and rocks
//! them until they lock in).
//!
//! A settled bite is a local minimum of the load point's height: with frictionless rigid contacts
//! the upper rolls on its contacts until it rests on three or more of them, and where it rests
//! depends on where the load acts. The refinement asks the clinical question directly: among the
//! poses near the settled one where the arches *touch without penetrating* (the upper closed along
//! the lower's occlusal normal to first contact), which one brings the largest surface area of the
//! two arches close together?
//!
//! * **Closure.** A pose is closed along `up` (the lower's occlusal normal) until the smallest signed
//!   vertex distance between the arches (both arches' vertices, [`vertex_contacts`] within
//!   [`RefineOptions::margin_mm`]) is zero to within [`RefineOptions::closure_tol_mm`]: a Newton-like
//!   iteration `lift -= d_min` (vertex distances change by at most the lift).
//! * **Objective** (the *proximity-weighted contact area*, mm²): the sum over the vertices of both
//!   arches of their vertex area (a third of each incident triangle's area) times
//!   `max(0, 1 − d/c)`, `d` the vertex's distance to the other arch and `c` =
//!   [`RefineOptions::contact_mm`]: the contact area at distance `c` with a linear taper, so that the
//!   objective changes continuously as surfaces approach (a hard threshold makes it a step function
//!   that a local search cannot climb).
//! * **Search.** Compass (pattern) search over five degrees of freedom in the lower's occlusal frame
//!   (translations along x and y; rotations about x, y and z through the load point), each candidate
//!   closed as above: the ten neighbours at the current step are evaluated (in parallel; the best is
//!   chosen in index order, so the result does not depend on the thread count), the best replaces the
//!   pose if it raises the objective, else the steps halve, until they are below the final step.
//!   Torczon (1997), *On the convergence of pattern search algorithms*, SIAM J. Optim. 7(1).
//!
//! Frames: poses map the upper scan into the lower scan's frame (mm).

use jawcad_core::{Isometry3, Point3, UnitQuaternion, Vector3};
use jawcad_mesh::bvh_pairs::{vertex_contacts, ContactBody, ContactScratch, ContactSet};
use rayon::prelude::*;
use serde::Serialize;

/// Options of the contact-area refinement.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RefineOptions {
    /// Taper distance of the proximity-weighted contact area (mm). Default 0.1.
    pub contact_mm: f64,
    /// Vertex contacts are searched within this distance (mm; must exceed `contact_mm`). Default 0.3.
    pub margin_mm: f64,
    /// Closure stops when the smallest vertex distance is within this of zero (mm). Default 5e-4.
    pub closure_tol_mm: f64,
    /// First translation step (mm); rotation steps are the same number in degrees. Default 0.1.
    pub initial_step_mm: f64,
    /// The search stops when the step falls below this (mm / degrees). Default 0.005.
    pub final_step_mm: f64,
    /// Most rounds of the compass search. Default 60.
    pub max_rounds: usize,
}

impl Default for RefineOptions {
    fn default() -> Self {
        RefineOptions {
            contact_mm: 0.1,
            margin_mm: 0.3,
            closure_tol_mm: 5e-4,
            initial_step_mm: 0.1,
            final_step_mm: 0.005,
            max_rounds: 60,
        }
    }
}

/// The outcome of a refinement.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RefineReport {
    /// The refined pose (closed to first contact).
    pub pose: Isometry3,
    /// Proximity-weighted contact area of the start pose, closed (mm²).
    pub start_area_mm2: f64,
    /// ... and of the refined pose (mm²).
    pub area_mm2: f64,
    /// Rounds of the compass search.
    pub rounds: usize,
    /// Candidate poses evaluated.
    pub evaluations: usize,
}

/// What the refinement needs of the bite.
pub(crate) struct RefineProblem<'a> {
    pub lower: &'a ContactBody<'a>,
    pub upper: &'a ContactBody<'a>,
    /// Vertex areas of the lower and the upper arch (mm²).
    pub areas: (&'a [f64], &'a [f64]),
    /// Unit occlusal normal of the lower (closing is along −up).
    pub up: Vector3,
    /// Lower occlusal frame → lower scan frame (its rotation gives the search axes).
    pub occl_to_lower: Isometry3,
    /// Load point (upper scan frame): the centre of the search's rotations.
    pub load_point: Point3,
}

impl RefineProblem<'_> {
    /// Closes `pose` along −up to first contact; returns the closed pose and its objective.
    pub(crate) fn close(
        &self,
        pose: &Isometry3,
        o: &RefineOptions,
        scratch: &mut ContactScratch,
        set: &mut ContactSet,
    ) -> (Isometry3, f64) {
        let mut lift = 0.0;
        let at =
            |lift: f64| Isometry3::from_parts((self.up * lift).into(), UnitQuaternion::identity()) * pose;
        let mut p = *pose;
        for _ in 0..30 {
            p = at(lift);
            vertex_contacts(self.lower, self.upper, &p, o.margin_mm, scratch, set);
            let dmin =
                set.a_vertices.iter().chain(&set.b_vertices).map(|c| c.signed_distance_mm).reduce(f64::min);
            match dmin {
                None => lift -= 0.8 * o.margin_mm,
                Some(d) if d.abs() <= o.closure_tol_mm => break,
                Some(d) => lift -= d.min(0.8 * o.margin_mm),
            }
        }
        let c = o.contact_mm;
        let w = |d: f64| (1.0 - d.max(0.0) / c).max(0.0);
        let a: f64 =
            set.a_vertices.iter().map(|v| self.areas.0[v.vertex as usize] * w(v.signed_distance_mm)).sum();
        let b: f64 =
            set.b_vertices.iter().map(|v| self.areas.1[v.vertex as usize] * w(v.signed_distance_mm)).sum();
        (p, a + b)
    }

    /// The pose moved by the unit motion `k` (0–4: x, y translation; rotation about x, y, z) times
    /// `s` (mm or degrees) in the occlusal frame, the rotations through the load point.
    fn moved(&self, pose: &Isometry3, k: usize, s: f64) -> Isometry3 {
        let r = self.occl_to_lower.rotation;
        if k < 2 {
            let mut t = Vector3::zeros();
            t[k] = s;
            let t = r * t;
            return Isometry3::from_parts(t.into(), UnitQuaternion::identity()) * pose;
        }
        let axis = r * Vector3::ith(k - 2, 1.0);
        let q = UnitQuaternion::from_scaled_axis(axis * s.to_radians());
        let lp = pose * self.load_point;
        Isometry3::translation(lp.x, lp.y, lp.z)
            * Isometry3::from_parts(Vector3::zeros().into(), q)
            * Isometry3::translation(-lp.x, -lp.y, -lp.z)
            * pose
    }

    /// Compass search for the largest proximity-weighted contact area from `start` (module
    /// documentation).
    pub(crate) fn refine(&self, start: &Isometry3, o: &RefineOptions) -> RefineReport {
        let mut scratch = ContactScratch::default();
        let mut set = ContactSet::default();
        let (mut pose, mut best) = self.close(start, o, &mut scratch, &mut set);
        let start_area = best;
        let mut step = o.initial_step_mm;
        let mut rounds = 0;
        let mut evaluations = 1;
        while step >= o.final_step_mm && rounds < o.max_rounds {
            rounds += 1;
            let cands: Vec<(Isometry3, f64)> = (0..10)
                .into_par_iter()
                .map_init(
                    || (ContactScratch::default(), ContactSet::default()),
                    |(sc, st), i| {
                        let s = if i % 2 == 0 { step } else { -step };
                        self.close(&self.moved(&pose, i / 2, s), o, sc, st)
                    },
                )
                .collect();
            evaluations += cands.len();
            let mut pick = None;
            for (i, c) in cands.iter().enumerate() {
                if c.1 > best * (1.0 + 1e-9) && pick.is_none_or(|j: usize| c.1 > cands[j].1) {
                    pick = Some(i);
                }
            }
            match pick {
                Some(i) => {
                    best = cands[i].1;
                    pose = cands[i].0;
                }
                None => step *= 0.5,
            }
        }
        RefineReport { pose, start_area_mm2: start_area, area_mm2: best, rounds, evaluations }
    }
}

/// The proximity-weighted contact area (module documentation) of the bite `pose` of `upper` on
/// `lower` after closing it along −`up` (lower scan frame) to first contact; returns the closed pose
/// and the area (mm²). For measuring a given bite (for example a reference bite) on the same terms
/// as the refinement.
pub fn closed_contact_area(
    upper: &jawcad_mesh::TriMesh,
    lower: &jawcad_mesh::TriMesh,
    pose: &Isometry3,
    up: &Vector3,
    opts: &RefineOptions,
) -> (Isometry3, f64) {
    let (bu, bl) = (jawcad_mesh::bvh::Bvh::build(upper), jawcad_mesh::bvh::Bvh::build(lower));
    let (cu, cl) = (ContactBody::new(upper, &bu), ContactBody::new(lower, &bl));
    let (au, al) = (crate::occlude::vertex_areas(upper), crate::occlude::vertex_areas(lower));
    let prob = RefineProblem {
        lower: &cl,
        upper: &cu,
        areas: (&al, &au),
        up: up.normalize(),
        occl_to_lower: Isometry3::identity(),
        load_point: Point3::origin(),
    };
    prob.close(pose, opts, &mut ContactScratch::default(), &mut ContactSet::default())
}
