//! Automatic occlusion of an upper and a lower arch (the plaster paper, §3.2, with several starts, a
//! stability check and a measured certificate): the call behind `jawcad dental occlude`.
//!
//! Pipeline: each arch's occlusal frame ([`crate::occlusal_plane`]); the coarse fit of the arch forms
//! (Eq. 1, [`crate::coarse`]); then, from several starts (the coarse pose shifted in the lower's
//! occlusal plane by [`OcclusionOptions::start_shifts_mm`], each dropped until just clear), the
//! upper settles under a closing load onto the fixed lower ([`crate::settle`], Eqs. 2–7).
//!
//! * **Choice of the bite** (centric occlusion: maximal intercuspation, where, in the paper's words,
//!   "the opposing teeth come together at maximal area of contact"): among the converged starts
//!   whose settled load point lies within 0.002 mm of the lowest (least potential energy: the upper
//!   sits deepest in the lower's cusps), the one with the largest contact area (the vertex areas —
//!   a third of each incident triangle — of the vertices of both arches within `contact_mm` of the
//!   other arch); then the lower load point, then the earlier start. Starts that did not converge
//!   rank after those that did. (Contact area alone, tried first, prefers bites tipped onto more
//!   teeth: on the phantom it chose a bite 0.3 mm from the truth.)
//!   Measured on the phantom: the settled bites have a larger contact area than the phantom's
//!   constructed bite (a vertical closure to first contact) at every contact distance from 0.02 to
//!   0.2 mm, and a load point no higher, so neither criterion recovers that construction better
//!   than ~0.1–0.3 mm (see `tests/occlude_phantom.rs`).
//! * **Refinement** ([`BiteRefinement`], off by default): a compass search from the bite for the
//!   largest proximity-weighted contact area with the upper closed to first contact
//!   ([`crate::occlude_refine`]). On the phantom (three start poses) and on the casts it found no
//!   neighbouring pose with more area at any step from 0.1 down to 0.005 mm / degrees — the settled
//!   bite is already a local maximum of contact area — so it is offered as a check, not run.
//! * **Parallel runs**: the starts, the perturbations of the stability check and the refinement's
//!   candidates run in parallel (rayon); each run's result is collected per run and the choice is
//!   made in index order, so the bite is byte-identical whatever the thread count.
//! * **Closing load** ([`ClosingLoad`]): at the centre of mass, as in the paper, or (default) at the
//!   point between the first molars of the upper arch form: the masseter and medial pterygoid close
//!   the jaw there (the bite force peaks at the first molars), and a load at the centre of mass of
//!   a horseshoe (which lies in front of the molars) tips the upper forward onto the incisors.
//! * **Stability check**: the chosen bite is perturbed (±0.3 mm along x and y of the lower's occlusal
//!   frame, 1° about its x and z axes through the load point by default), lifted just clear, settled
//!   again and compared with the chosen bite (largest displacement of an upper vertex, and rotation
//!   angle of the difference); stable when every perturbed run returns within the tolerances (the
//!   report gives, for the runs that did not return, how much higher their load point settled:
//!   [`StabilityReport::unreturned_height_margin_mm`]; on the casts 0.004 mm — neighbouring bites
//!   0.6–1 mm away that are almost as deep, none deeper: a flat landscape, not an unstable bite). A
//!   perturbed run that settles deeper than the chosen bite (its load point 0.005 mm lower or more)
//!   replaces it and the check starts over (at most `max_hops` times: a basin-hopping search, since heavily
//!   damped settling stops in the first basin it reaches).
//! * **Certificate**, measured on the result alone (not on the simulation's state): for every vertex
//!   of each arch the signed distance to the other arch (BVH closest point, capped at
//!   [`OcclusionOptions::map_cap_mm`]; negative — inside — when the closest point lies behind the
//!   vertex within acos([`jawcad_core::tol::BEHIND_SURFACE_COS`]) of the closest triangle's outward
//!   normal, so that points beside an open scan's boundary do not count as inside);
//!   the maximum penetration is the largest negative value over both arches; the **contact area** of
//!   an arch is the total vertex area (a third of the area of each incident triangle) of its
//!   vertices within [`OcclusionOptions::contact_mm`] of the other arch (or inside it); the contact points are the
//!   upper vertices within `contact_mm`, paired with their closest points on the lower.
//!
//! Open scans whose triangles face inward are detected (the crown tops must face the crown
//! direction) and handled on a reversed copy; the report says so. Frames: the lower scan's
//! coordinates (mm) for everything; `transform` maps the upper scan into them.

use crate::coarse::{coarse_align_bodies, drop_until_clear, CoarseOptions, CoarseResult};
use crate::error::DentalError;
use crate::occlude_refine::{RefineOptions, RefineProblem, RefineReport};
use crate::settle::{LoadPoint, SettleOptions, Settler};
use jawcad_core::{tol, Isometry3, Point3, UnitQuaternion, Vector3};
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::bvh_pairs::ContactBody;
use jawcad_mesh::TriMesh;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// Where the closing load acts (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum ClosingLoad {
    /// At the upper arch's centre of mass (the paper).
    CentreOfMass,
    /// Between the first molars: the midpoint of the two points of the upper arch form at
    /// `arc_fraction` of each side's arc length from the midline, on the occlusal plane (the first
    /// molar, where the bite force peaks, sits at about 0.72 of a side of a full arch: Wheeler's
    /// crown widths give 0.70–0.75).
    FirstMolars {
        /// Fraction of each side's arc length from the midline (0–1). Default 0.8.
        arc_fraction: f64,
    },
}

/// The final refinement of the bite ([`crate::occlude_refine`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum BiteRefinement {
    /// The settled bite as it is.
    Off,
    /// Compass search for the largest proximity-weighted contact area, closed to first contact.
    MaxContactArea(RefineOptions),
}

/// Whether the input placement of the upper arch is one of the starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum InputPoseStart {
    /// Try it (last, after the coarse starts).
    Include,
    /// Only the coarse starts.
    Ignore,
}

/// One perturbation of the stability check, in the lower's occlusal frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Perturbation {
    /// Translation (mm, occlusal-frame axes).
    pub translation_mm: [f64; 3],
    /// Rotation about the occlusal-frame x, y, z axes through the load point, in that order (degrees).
    pub rotation_deg: [f64; 3],
}

/// Options of [`occlude`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OcclusionOptions {
    /// The coarse step.
    pub coarse: CoarseOptions,
    /// The settling simulation.
    pub settle: SettleOptions,
    /// Where the closing load acts. Default `FirstMolars { arc_fraction: 0.8 }` (just distal of the first molars: a load in front of the first-molar contacts tips the upper forward onto the premolars, one behind them onto the second molars, which are much nearer).
    pub load: ClosingLoad,
    /// Start shifts of the coarse pose in the lower's occlusal plane (x, y; mm). Default
    /// `[0,0], [0,−1.5], [0,−0.75], [∓0.75,0]` (five starts; y is posterior, so the negative
    /// shifts move the upper forward. Posterior shifts of +0.75 and +1.5 mm were tried too and never
    /// won, on the phantom from three start poses nor on the casts: they settle 0.1–0.2 mm shallower
    /// with less contact, into a cusp-to-cusp bite).
    pub start_shifts_mm: Vec<[f64; 2]>,
    /// Whether the upper arch's input placement (dropped until just clear) is tried as one more
    /// start, for scans that arrive roughly in occlusion. Default [`InputPoseStart::Ignore`] (on the
    /// phantom, a start pose turned 8° settled into a deeper but wrong interlock).
    pub input_pose: InputPoseStart,
    /// Perturbations of the stability check (empty: no check). Default four: +0.3 mm x, −0.3 mm y,
    /// +1° about z, +1° about x.
    pub perturbations: Vec<Perturbation>,
    /// The final refinement. Default [`BiteRefinement::MaxContactArea`] with default options.
    pub refine: BiteRefinement,
    /// Most replacements of the bite by a deeper one found by the stability check. Default 4.
    pub max_hops: usize,
    /// A perturbed run is "back" when every upper vertex is within this of the chosen bite (mm).
    /// Default 0.1.
    pub stability_tolerance_mm: f64,
    /// ... and the rotation between them is at most this (degrees). Default 0.5.
    pub stability_tolerance_deg: f64,
    /// Vertices within this of the other arch count as in contact (mm). Default 0.1.
    pub contact_mm: f64,
    /// The clearance map is capped at this distance (mm). Default 3.
    pub map_cap_mm: f64,
    /// Most contact points in the report (closest first). Default 400.
    pub max_contact_points: usize,
    /// If the measured penetration exceeds this, the upper is lifted along the closing direction by
    /// the excess (mm). Default 0.05.
    pub max_penetration_mm: f64,
}

impl Default for OcclusionOptions {
    fn default() -> Self {
        OcclusionOptions {
            coarse: CoarseOptions::default(),
            settle: SettleOptions::default(),
            load: ClosingLoad::FirstMolars { arc_fraction: 0.8 },
            start_shifts_mm: vec![[0.0, 0.0], [0.0, -1.5], [0.0, -0.75], [-0.75, 0.0], [0.75, 0.0]],
            input_pose: InputPoseStart::Ignore,
            perturbations: vec![
                Perturbation { translation_mm: [0.3, 0.0, 0.0], rotation_deg: [0.0; 3] },
                Perturbation { translation_mm: [0.0, -0.3, 0.0], rotation_deg: [0.0; 3] },
                Perturbation { translation_mm: [0.0; 3], rotation_deg: [0.0, 0.0, 1.0] },
                Perturbation { translation_mm: [0.0; 3], rotation_deg: [1.0, 0.0, 0.0] },
            ],
            refine: BiteRefinement::Off,
            max_hops: 4,
            stability_tolerance_mm: 0.1,
            stability_tolerance_deg: 0.5,
            contact_mm: 0.1,
            map_cap_mm: 3.0,
            max_contact_points: 400,
            max_penetration_mm: 0.05,
        }
    }
}

/// A contact of the bite: an upper vertex near the lower arch (lower scan frame, mm).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ContactPoint {
    /// The upper vertex id.
    pub upper_vertex: u32,
    /// Its position in the bite.
    pub upper: Point3,
    /// The closest point of the lower arch.
    pub lower: Point3,
    /// Signed distance (negative: inside the lower) (mm).
    pub distance_mm: f64,
}

/// One start of the multi-start search.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StartReport {
    /// Shift of the coarse pose in the lower's occlusal plane (mm); `None` for the input placement.
    pub shift_mm: Option<[f64; 2]>,
    /// The settled pose, row-major 4 × 4.
    pub transform: [[f64; 4]; 4],
    /// Settling steps.
    pub steps: usize,
    /// Whether it converged.
    pub converged: bool,
    /// Height of the load point along the lower's occlusal normal (mm; lower is better).
    pub load_height_mm: f64,
    /// Penetrating vertices at the end of the simulation.
    pub contacts: usize,
    /// Deepest penetration the simulation saw at its end (mm).
    pub sim_max_penetration_mm: f64,
    /// Contact area of both arches together (vertex areas within `contact_mm`, mm²): the ranking.
    pub contact_area_mm2: f64,
}

/// One run of the stability check.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PerturbationReport {
    /// The perturbation.
    pub perturbation: Perturbation,
    /// Largest displacement of an upper vertex between the re-settled and the chosen bite (mm).
    pub max_displacement_mm: f64,
    /// Rotation angle between them (degrees).
    pub angle_deg: f64,
    /// Settling steps.
    pub steps: usize,
    /// Height of its load point along the lower's occlusal normal (mm; compare with the chosen
    /// start's `load_height_mm`: no run settles deeper than the bite unless `hops` ran out).
    pub load_height_mm: f64,
    /// Whether it came back within the tolerances.
    pub returned: bool,
}

/// The stability check.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StabilityReport {
    /// Each perturbed run.
    pub runs: Vec<PerturbationReport>,
    /// Largest displacement over the runs (mm).
    pub max_displacement_mm: f64,
    /// Largest angle over the runs (degrees).
    pub max_angle_deg: f64,
    /// Tolerances used (mm, degrees).
    pub tolerance_mm: f64,
    /// Rotation tolerance (degrees).
    pub tolerance_deg: f64,
    /// Every run returned (true also when no perturbation was asked for).
    pub stable: bool,
    /// How many times a perturbed run settled deeper and replaced the bite before the final check.
    pub hops: usize,
    /// Over the runs that did not return: the smallest height of their settled load point above the
    /// bite's (mm; `None` when every run returned). A small positive value means a flat landscape —
    /// neighbouring bites almost as deep as the chosen one, none deeper (a "long centric").
    pub unreturned_height_margin_mm: Option<f64>,
}

/// Wall time of each stage of [`occlude`] (s).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StageTimes {
    /// BVHs and contact bodies of both arches.
    pub bvh_s: f64,
    /// The coarse step (frames, arch forms, Eq. 1, drop).
    pub coarse_s: f64,
    /// The settling runs of the starts.
    pub starts_s: f64,
    /// The stability check.
    pub stability_s: f64,
    /// The certificate (clearance maps, areas, contact points).
    pub certificate_s: f64,
}

/// The bite and its certificate (see the module documentation).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Occlusion {
    /// Rigid motion applied to the upper arch (upper scan → lower scan frame).
    pub transform: Isometry3,
    /// The same, row-major 4 × 4.
    pub transform_matrix: [[f64; 4]; 4],
    /// Contact points (upper vertices within `contact_mm` of the lower), closest first.
    pub contact_points: Vec<ContactPoint>,
    /// Signed distance of each upper vertex to the lower arch (mm; negative inside; capped).
    pub upper_clearance_mm: Vec<f64>,
    /// Signed distance of each lower vertex to the upper arch in the bite (mm; negative inside; capped).
    pub lower_clearance_mm: Vec<f64>,
    /// The cap of the clearance maps (mm).
    pub clearance_cap_mm: f64,
    /// The contact distance (mm).
    pub contact_mm: f64,
    /// Contact area on the upper arch (mm², module documentation).
    pub contact_area_upper_mm2: f64,
    /// Contact area on the lower arch (mm²).
    pub contact_area_lower_mm2: f64,
    /// Deepest penetration of a vertex of either arch into the other, measured on the result (mm,
    /// ≥ 0).
    pub max_penetration_mm: f64,
    /// Lift applied after settling to meet `max_penetration_mm` (mm; 0 when none was needed).
    pub post_lift_mm: f64,
    /// Settling steps of the chosen start.
    pub settling_steps: usize,
    /// Height of the bite's load point along the lower's occlusal normal (mm).
    pub load_height_mm: f64,
    /// Settling steps of all runs (starts and stability check).
    pub total_steps: usize,
    /// Wall time of the whole call (s).
    pub wall_time_s: f64,
    /// Wall time of each stage.
    pub stage_times: StageTimes,
    /// The coarse step.
    pub coarse: CoarseResult,
    /// Each start.
    pub starts: Vec<StartReport>,
    /// Index of the chosen start.
    pub chosen_start: usize,
    /// The stability check.
    pub stability: StabilityReport,
    /// The load point (upper scan frame, mm).
    pub load_point: Point3,
    /// The final refinement (`None` when off).
    pub refinement: Option<RefineReport>,
    /// Whether the upper / lower scan's triangles faced inward and were handled reversed.
    pub reversed: [bool; 2],
}

/// Largest displacement of `pts` between poses `a` and `b` (mm) and the rotation angle of `a⁻¹ b`
/// (degrees).
pub fn pose_difference(a: &Isometry3, b: &Isometry3, pts: &[Point3]) -> (f64, f64) {
    let d = pts.iter().map(|p| (a * p - b * p).norm()).fold(0.0, f64::max);
    let ang = (a.inverse() * b).rotation.angle().to_degrees();
    (d, ang)
}

/// Whether the triangles near the crown tops face the crown direction (`true`: outward).
fn faces_outward(mesh: &TriMesh, frame: &crate::frame::ArchFrame, depth: f64) -> bool {
    let iso = frame.scan_to_occlusal;
    let up = iso.inverse_transform_vector(&Vector3::z()) * frame.jaw.crown_sign();
    let pos = mesh.positions();
    let mut s = 0.0;
    for (t, tri) in mesh.triangles().iter().enumerate() {
        let z = (iso * pos[tri[0] as usize]).z * frame.jaw.crown_sign();
        if z >= -depth {
            s += mesh.face_normal_scaled(t).dot(&up);
        }
    }
    s >= 0.0
}

fn reversed(mesh: &TriMesh) -> TriMesh {
    let tris = mesh.triangles().iter().map(|t| [t[0], t[2], t[1]]).collect();
    TriMesh::from_parts_trusted(mesh.positions().to_vec(), tris)
}

/// Signed, capped distance of each vertex of `a` (moved by `a_pose`) to `b` (at identity).
fn clearance_map(a: &TriMesh, a_pose: &Isometry3, b: &ContactBody<'_>, cap: f64) -> Vec<f64> {
    a.positions()
        .par_iter()
        .map(|p| {
            let q = a_pose * p;
            match b.bvh().closest_point_within(&q, cap * cap) {
                Some(hit) => {
                    let d = hit.distance();
                    if (hit.point - q).dot(&b.normal(hit.triangle)) >= tol::BEHIND_SURFACE_COS * d && d > 0.0
                    {
                        -d
                    } else {
                        d
                    }
                }
                None => cap,
            }
        })
        .collect()
}

/// The area of each vertex: a third of the area of each incident triangle (mm²).
pub(crate) fn vertex_areas(mesh: &TriMesh) -> Vec<f64> {
    let mut a = vec![0.0; mesh.n_vertices()];
    for (i, t) in mesh.triangles().iter().enumerate() {
        let third = mesh.face_normal_scaled(i).norm() / 6.0;
        for &v in t {
            a[v as usize] += third;
        }
    }
    a
}

fn contact_area(areas: &[f64], map: &[f64], contact: f64) -> f64 {
    areas.iter().zip(map).filter(|(_, d)| **d <= contact).map(|(a, _)| *a).sum()
}

/// Contact area of both arches at `pose` from the contact query (for ranking bites): the vertex
/// areas of the vertices of either arch within `contact` of the other (mm², sum of both arches).
fn bite_area(
    cl: &ContactBody<'_>,
    cu: &ContactBody<'_>,
    pose: &Isometry3,
    contact: f64,
    areas: (&[f64], &[f64]),
) -> f64 {
    let mut scratch = jawcad_mesh::bvh_pairs::ContactScratch::default();
    let mut set = jawcad_mesh::bvh_pairs::ContactSet::default();
    jawcad_mesh::bvh_pairs::vertex_contacts(cl, cu, pose, contact, &mut scratch, &mut set);
    let l: f64 = set.a_vertices.iter().map(|c| areas.0[c.vertex as usize]).sum();
    let u: f64 = set.b_vertices.iter().map(|c| areas.1[c.vertex as usize]).sum();
    l + u
}

fn check_options(o: &OcclusionOptions) -> Result<(), DentalError> {
    o.settle.validate()?;
    let pos = |name: &'static str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(DentalError::BadOption { name, value: v, reason: "must be a positive finite number".into() })
        }
    };
    pos("OcclusionOptions::contact_mm", o.contact_mm)?;
    pos("OcclusionOptions::map_cap_mm", o.map_cap_mm)?;
    pos("OcclusionOptions::max_penetration_mm", o.max_penetration_mm)?;
    pos("OcclusionOptions::stability_tolerance_mm", o.stability_tolerance_mm)?;
    pos("OcclusionOptions::stability_tolerance_deg", o.stability_tolerance_deg)?;
    if o.start_shifts_mm.is_empty() {
        return Err(DentalError::BadOption {
            name: "OcclusionOptions::start_shifts_mm",
            value: 0.0,
            reason: "at least one start is needed".into(),
        });
    }
    for s in &o.start_shifts_mm {
        for v in s {
            if !(v.is_finite() && v.abs() <= 20.0) {
                return Err(DentalError::BadOption {
                    name: "OcclusionOptions::start_shifts_mm",
                    value: *v,
                    reason: "each shift must be finite and within ±20 mm".into(),
                });
            }
        }
    }
    for p in &o.perturbations {
        for v in p.translation_mm.iter().chain(&p.rotation_deg) {
            if !(v.is_finite() && v.abs() <= 20.0) {
                return Err(DentalError::BadOption {
                    name: "OcclusionOptions::perturbations",
                    value: *v,
                    reason: "each component must be finite and within ±20".into(),
                });
            }
        }
    }
    if let BiteRefinement::MaxContactArea(r) = &o.refine {
        pos("RefineOptions::contact_mm", r.contact_mm)?;
        pos("RefineOptions::closure_tol_mm", r.closure_tol_mm)?;
        pos("RefineOptions::initial_step_mm", r.initial_step_mm)?;
        pos("RefineOptions::final_step_mm", r.final_step_mm)?;
        if !(r.margin_mm.is_finite() && r.margin_mm > r.contact_mm) {
            return Err(DentalError::BadOption {
                name: "RefineOptions::margin_mm",
                value: r.margin_mm,
                reason: "must be finite and larger than contact_mm".into(),
            });
        }
    }
    if let ClosingLoad::FirstMolars { arc_fraction } = o.load {
        if !(arc_fraction > 0.0 && arc_fraction <= 1.0) {
            return Err(DentalError::BadOption {
                name: "OcclusionOptions::load.arc_fraction",
                value: arc_fraction,
                reason: "must be in (0, 1]".into(),
            });
        }
    }
    Ok(())
}

/// Brings `upper` into occlusion with the fixed `lower` (see the module documentation).
pub fn occlude(upper: &TriMesh, lower: &TriMesh, opts: &OcclusionOptions) -> Result<Occlusion, DentalError> {
    let t0 = Instant::now();
    check_options(opts)?;
    for (m, what) in [(upper, "upper arch"), (lower, "lower arch")] {
        if m.n_triangles() < 100 {
            return Err(DentalError::BadInput {
                what: what.into(),
                reason: format!("{} triangles: too few for an arch scan", m.n_triangles()),
            });
        }
    }
    // Bodies and the coarse step on the inputs; reversed copies if a scan faces inward.
    let (bu0, bl0) = rayon::join(|| Bvh::build(upper), || Bvh::build(lower));
    let (cu0, cl0) = (ContactBody::new(upper, &bu0), ContactBody::new(lower, &bl0));
    let t_bvh = t0.elapsed().as_secs_f64();
    let coarse0 = coarse_align_bodies(&cu0, &cl0, &opts.coarse)?;
    let depth = opts.coarse.arch.crown_depth_mm;
    let rev = [
        !faces_outward(upper, &coarse0.upper_frame.frame, depth),
        !faces_outward(lower, &coarse0.lower_frame.frame, depth),
    ];
    let (ru, rl) = (rev[0].then(|| reversed(upper)), rev[1].then(|| reversed(lower)));
    let um = ru.as_ref().unwrap_or(upper);
    let lm = rl.as_ref().unwrap_or(lower);
    let (bu1, bl1) = (rev[0].then(|| Bvh::build(um)), rev[1].then(|| Bvh::build(lm)));
    let cu1 = bu1.as_ref().map(|b| ContactBody::new(um, b));
    let cl1 = bl1.as_ref().map(|b| ContactBody::new(lm, b));
    let cu = cu1.as_ref().unwrap_or(&cu0);
    let cl = cl1.as_ref().unwrap_or(&cl0);
    let coarse = if rev[0] || rev[1] { coarse_align_bodies(cu, cl, &opts.coarse)? } else { coarse0 };

    let t_coarse = t0.elapsed().as_secs_f64();
    let lower_frame = coarse.lower_frame.frame.scan_to_occlusal;
    let occl_to_lower = lower_frame.inverse();
    let up = occl_to_lower.transform_vector(&Vector3::z());
    let down = -up;
    let settler = Settler::new(cu, cl)?;
    let load_point = match opts.load {
        ClosingLoad::CentreOfMass => settler.mass().centre,
        ClosingLoad::FirstMolars { arc_fraction } => {
            let a = &coarse.upper_arch;
            let iu = a.frame.scan_to_occlusal.inverse();
            let r = a.at(a.midline_arc_mm * (1.0 - arc_fraction));
            let l = a.at(a.midline_arc_mm + (a.length_mm - a.midline_arc_mm) * arc_fraction);
            iu * Point3::new(0.5 * (r.x + l.x), 0.5 * (r.y + l.y), 0.0)
        }
    };
    let load = LoadPoint::Point(load_point);
    // Multi-start.
    let mut starts = Vec::with_capacity(opts.start_shifts_mm.len());
    let mut total_steps = 0;
    let mut plan: Vec<Option<[f64; 2]>> = opts.start_shifts_mm.iter().map(|s| Some(*s)).collect();
    if opts.input_pose == InputPoseStart::Include {
        plan.push(None);
    }
    let proto = &settler;
    let (va_u, va_l) = (vertex_areas(um), vertex_areas(lm));
    let areas = (&va_l[..], &va_u[..]);
    let results: Vec<(crate::settle::SettleResult, Option<[f64; 2]>, f64)> = plan
        .par_iter()
        .map(|sh| {
            let mut settler = proto.clone();
            let (start, _) = match sh {
                Some(sh) => {
                    let shift = occl_to_lower.transform_vector(&Vector3::new(sh[0], sh[1], 0.0));
                    let shifted =
                        Isometry3::from_parts(shift.into(), UnitQuaternion::identity()) * coarse.transform;
                    drop_until_clear(cl, cu, &shifted, &up, 1.5, opts.coarse.clearance_mm)
                }
                None => drop_until_clear(cl, cu, &Isometry3::identity(), &up, 1.0, opts.coarse.clearance_mm),
            };
            let r = settler.settle(&start, &down, &load, &opts.settle);
            (r, *sh, bite_area(cl, cu, &r.pose, opts.contact_mm, areas))
        })
        .collect();
    for (r, sh, area) in results {
        total_steps += r.steps;
        starts.push((
            r,
            StartReport {
                shift_mm: sh,
                transform: jawcad_core::isometry_to_rows(&r.pose),
                steps: r.steps,
                converged: r.converged,
                load_height_mm: r.load_height_mm,
                contacts: r.contacts,
                sim_max_penetration_mm: r.sim_max_penetration_mm,
                contact_area_mm2: area,
            },
        ));
    }
    let t_starts = t0.elapsed().as_secs_f64();
    // Rank: converged first; then among the bites within `NEAR_MM` of the lowest load point, the
    // larger contact area; then the lower load point; then the order.
    const NEAR_MM: f64 = 0.002;
    let lowest = starts
        .iter()
        .filter(|s| s.1.converged)
        .map(|s| s.1.load_height_mm)
        .reduce(f64::min)
        .unwrap_or_else(|| starts.iter().map(|s| s.1.load_height_mm).fold(f64::INFINITY, f64::min));
    let better = |a: &StartReport, b: &StartReport| {
        let (na, nb) = (a.load_height_mm <= lowest + NEAR_MM, b.load_height_mm <= lowest + NEAR_MM);
        if a.converged != b.converged {
            return a.converged;
        }
        if na != nb {
            return na;
        }
        if a.contact_area_mm2 != b.contact_area_mm2 {
            return a.contact_area_mm2 > b.contact_area_mm2;
        }
        a.load_height_mm < b.load_height_mm
    };
    let mut chosen = 0;
    for i in 1..starts.len() {
        if better(&starts[i].1, &starts[chosen].1) {
            chosen = i;
        }
    }
    let mut pose = starts[chosen].0.pose;
    let settling_steps = starts[chosen].0.steps;
    // Stability check; a perturbed run that settles deeper (its load point lower by more than
    // `HOP_MM`) replaces the bite and the check starts again (at most `opts.max_hops` times).
    const HOP_MM: f64 = 0.005;
    // Perturbed bites are lifted only just clear (they start in near-contact, as a jaw pushed
    // sideways and released).
    const PERTURB_CLEARANCE_MM: f64 = 0.02;
    let pts = um.positions();
    let mut best_h = starts[chosen].1.load_height_mm;
    let mut hops = 0usize;
    let runs: Vec<PerturbationReport>;
    loop {
        let base = pose;
        let rs: Vec<(crate::settle::SettleResult, f64)> = opts
            .perturbations
            .par_iter()
            .map(|pt| {
                let mut settler = proto.clone();
                let lp = base * load_point;
                let [rx, ry, rz] = pt.rotation_deg.map(f64::to_radians);
                let rot_occl = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rz)
                    * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), ry)
                    * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), rx);
                let rot = occl_to_lower.rotation * rot_occl * occl_to_lower.rotation.inverse();
                let tr = occl_to_lower.transform_vector(&Vector3::from(pt.translation_mm));
                let about = Isometry3::translation(lp.x + tr.x, lp.y + tr.y, lp.z + tr.z)
                    * Isometry3::from_parts(Vector3::zeros().into(), rot)
                    * Isometry3::translation(-lp.x, -lp.y, -lp.z);
                let perturbed = about * base;
                let (start, _) = drop_until_clear(cl, cu, &perturbed, &up, 1.0, PERTURB_CLEARANCE_MM);
                let r = settler.settle(&start, &down, &load, &opts.settle);
                (r, bite_area(cl, cu, &r.pose, opts.contact_mm, areas))
            })
            .collect();
        total_steps += rs.iter().map(|r| r.0.steps).sum::<usize>();
        // The converged run with the lowest load point (first among equals), if it is lower than
        // the bite's by more than `HOP_MM`.
        let deeper = rs
            .iter()
            .filter(|r| r.0.converged && r.0.load_height_mm < best_h - HOP_MM)
            .reduce(|a, b| if b.0.load_height_mm < a.0.load_height_mm { b } else { a });
        if let (Some(r), true) = (deeper, hops < opts.max_hops) {
            hops += 1;
            best_h = r.0.load_height_mm;
            pose = r.0.pose;
            continue;
        }
        runs = opts
            .perturbations
            .iter()
            .zip(&rs)
            .map(|(pt, (r, _))| {
                let (d, a) = pose_difference(&pose, &r.pose, pts);
                PerturbationReport {
                    perturbation: *pt,
                    max_displacement_mm: d,
                    angle_deg: a,
                    steps: r.steps,
                    load_height_mm: r.load_height_mm,
                    returned: d <= opts.stability_tolerance_mm && a <= opts.stability_tolerance_deg,
                }
            })
            .collect();
        break;
    }
    let stability = StabilityReport {
        max_displacement_mm: runs.iter().map(|r| r.max_displacement_mm).fold(0.0, f64::max),
        max_angle_deg: runs.iter().map(|r| r.angle_deg).fold(0.0, f64::max),
        stable: runs.iter().all(|r| r.returned),
        unreturned_height_margin_mm: runs
            .iter()
            .filter(|r| !r.returned)
            .map(|r| r.load_height_mm - best_h)
            .reduce(f64::min),
        hops,
        tolerance_mm: opts.stability_tolerance_mm,
        tolerance_deg: opts.stability_tolerance_deg,
        runs,
    };
    let t_stab = t0.elapsed().as_secs_f64();
    let refinement = match opts.refine {
        BiteRefinement::Off => None,
        BiteRefinement::MaxContactArea(ro) => {
            let prob = RefineProblem { lower: cl, upper: cu, areas, up, occl_to_lower, load_point };
            let r = prob.refine(&pose, &ro);
            pose = r.pose;
            Some(r)
        }
    };
    // Certificate, measured on the result.
    let cap = opts.map_cap_mm;
    let measure = |pose: &Isometry3| {
        let inv = pose.inverse();
        rayon::join(|| clearance_map(um, pose, cl, cap), || clearance_map(lm, &inv, cu, cap))
    };
    let (mut umap, mut lmap) = measure(&pose);
    let pen = |u: &[f64], l: &[f64]| -u.iter().chain(l).copied().fold(0.0f64, f64::min);
    let mut post_lift = 0.0;
    for _ in 0..5 {
        let p = pen(&umap, &lmap);
        if p <= opts.max_penetration_mm {
            break;
        }
        let lift = p - 0.5 * opts.max_penetration_mm;
        post_lift += lift;
        pose = Isometry3::from_parts((up * lift).into(), UnitQuaternion::identity()) * pose;
        (umap, lmap) = measure(&pose);
    }
    let max_pen = pen(&umap, &lmap);
    let mut contact_points: Vec<ContactPoint> = umap
        .iter()
        .enumerate()
        .filter(|(_, d)| **d <= opts.contact_mm)
        .filter_map(|(v, d)| {
            let q = pose * pts[v];
            cl.bvh().closest_point(&q).map(|h| ContactPoint {
                upper_vertex: v as u32,
                upper: q,
                lower: h.point,
                distance_mm: *d,
            })
        })
        .collect();
    contact_points
        .sort_by(|a, b| a.distance_mm.total_cmp(&b.distance_mm).then(a.upper_vertex.cmp(&b.upper_vertex)));
    contact_points.truncate(opts.max_contact_points);
    let area_u = contact_area(&va_u, &umap, opts.contact_mm);
    let area_l = contact_area(&va_l, &lmap, opts.contact_mm);
    Ok(Occlusion {
        transform: pose,
        transform_matrix: jawcad_core::isometry_to_rows(&pose),
        contact_points,
        upper_clearance_mm: umap,
        lower_clearance_mm: lmap,
        clearance_cap_mm: cap,
        contact_mm: opts.contact_mm,
        contact_area_upper_mm2: area_u,
        contact_area_lower_mm2: area_l,
        max_penetration_mm: max_pen.max(0.0),
        post_lift_mm: post_lift,
        settling_steps,
        load_height_mm: best_h,
        total_steps,
        wall_time_s: t0.elapsed().as_secs_f64(),
        stage_times: StageTimes {
            bvh_s: t_bvh,
            coarse_s: t_coarse - t_bvh,
            starts_s: t_starts - t_coarse,
            stability_s: t_stab - t_starts,
            certificate_s: t0.elapsed().as_secs_f64() - t_stab,
        },
        coarse,
        starts: starts.into_iter().map(|s| s.1).collect(),
        chosen_start: chosen,
        stability,
        load_point,
        refinement,
        reversed: rev,
    })
}
