//! Coarse occlusion (the plaster paper, §3.2, Eq. 1): the arch-form curves of the two arches put in
//! arc-length correspondence, the least-squares rigid motion `Q = R P + T` between them, then the
//! upper arch dropped along the lower's occlusal normal until it is just clear of the lower.
//!
//! * Eq. 1 is solved by the SVD method of Arun, Huang & Blostein (1987) with Umeyama's (1991)
//!   reflection guard (`R = V diag(1, 1, det(V Uᵀ)) Uᵀ`), so a proper rotation is returned even for
//!   nearly planar or noisy points.
//! * Correspondences: each curve is split at its midline crossing; on each side, the point at the
//!   fraction `f` of the side's arc length from the midline on the upper curve is paired with the
//!   point at the same fraction on the lower one (normalised arc length: the upper arch runs outside
//!   the lower, so its curve is longer).
//! * Refinement: the arc-length pairs are then replaced by closest points on the lower curve and
//!   Eq. 1 solved again, a few times (ICP on the two curves; Besl & McKay 1992).
//! * "Just clear": from a start well above, the upper is lowered along the lower's occlusal normal by
//!   the smallest vertex-to-surface distance less the clearance, until that distance is the
//!   clearance (contacts from [`jawcad_mesh::bvh_pairs`]).
//!
//! Frames: `transform` maps the upper scan's coordinates into the lower scan's (mm).

use crate::archform::{arch_form, ArchForm, ArchFormOptions};
use crate::error::DentalError;
use crate::frame::Jaw;
use crate::occlusal_plane::{occlusal_frame, CrownSide, OcclusalFrameEstimate, OcclusalPlaneOptions};
use jawcad_core::{Isometry3, Matrix3, Point3, UnitQuaternion, Vector3};
use jawcad_mesh::bvh_pairs::{vertex_contacts_coherent, ContactBody, ContactScratch, ContactSet};
use jawcad_mesh::TriMesh;
use serde::Serialize;

/// The least-squares rigid motion `q ≈ R p + T` (Eq. 1) and its RMS residual (mm); `None` for fewer
/// than 3 pairs, mismatched lengths or collinear points.
pub fn rigid_fit(p: &[Point3], q: &[Point3]) -> Option<(Isometry3, f64)> {
    if p.len() != q.len() || p.len() < 3 {
        return None;
    }
    let n = p.len() as f64;
    let pc = p.iter().fold(Vector3::zeros(), |s, x| s + x.coords) / n;
    let qc = q.iter().fold(Vector3::zeros(), |s, x| s + x.coords) / n;
    let mut h = Matrix3::zeros();
    for (a, b) in p.iter().zip(q) {
        h += (a.coords - pc) * (b.coords - qc).transpose();
    }
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut sv: Vec<f64> = svd.singular_values.iter().copied().collect();
    sv.sort_by(|a, b| b.total_cmp(a));
    if sv[1].is_nan() || sv[1] <= 1e-12 * sv[0].max(f64::MIN_POSITIVE) {
        return None;
    }
    let v = vt.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let rot = UnitQuaternion::from_matrix(&r);
    let t = qc - rot * pc;
    let iso = Isometry3::from_parts(t.into(), rot);
    let rms = (p.iter().zip(q).map(|(a, b)| (iso * a - b).norm_squared()).sum::<f64>() / n).sqrt();
    Some((iso, rms))
}

/// Options of the coarse step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CoarseOptions {
    /// Occlusal-plane estimation (the crown side is set by [`coarse_align`] itself: each arch's
    /// crowns point toward the other arch).
    pub plane: OcclusalPlaneOptions,
    /// Crown extraction and arch form.
    pub arch: ArchFormOptions,
    /// Correspondence pairs per side of the midline. Default 24.
    pub pairs_per_side: usize,
    /// Largest fraction of each side's arc length used (the distal ends are the least certain).
    /// Default 0.95.
    pub max_fraction: f64,
    /// Clearance left between the arches after the drop (mm). Default 0.3.
    pub clearance_mm: f64,
    /// How far the upper arch form runs outside the lower one in the occlusal plane (the overjet and
    /// buccal overlap of the upper cusps; normally 2–3 mm) (mm). The lower curve is offset outward by
    /// this before the correspondences are taken. Default 2.5.
    pub upper_offset_mm: f64,
    /// Iterations of the closest-point refinement of Eq. 1 on the curves (0: arc-length pairs only);
    /// it stops if it turns more than 5° from the arc-length fit. Default 20.
    pub curve_icp_iterations: usize,
}

impl Default for CoarseOptions {
    fn default() -> Self {
        CoarseOptions {
            plane: OcclusalPlaneOptions::default(),
            arch: ArchFormOptions::default(),
            pairs_per_side: 24,
            max_fraction: 0.95,
            clearance_mm: 0.3,
            upper_offset_mm: 2.5,
            curve_icp_iterations: 20,
        }
    }
}

/// The result of the coarse step.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CoarseResult {
    /// Upper scan → lower scan frame after the fit and the drop.
    pub transform: Isometry3,
    /// RMS residual of Eq. 1 over the correspondences (mm).
    pub fit_rms_mm: f64,
    /// Number of correspondences.
    pub pairs: usize,
    /// How far above the Eq. 1 pose the upper ends, along the lower's occlusal normal (mm; negative
    /// when below it).
    pub lift_mm: f64,
    /// The upper arch's occlusal frame.
    pub upper_frame: OcclusalFrameEstimate,
    /// The lower arch's occlusal frame.
    pub lower_frame: OcclusalFrameEstimate,
    /// The upper arch form (its occlusal frame).
    pub upper_arch: ArchForm,
    /// The lower arch form (its occlusal frame).
    pub lower_arch: ArchForm,
}

/// The curve of `a` offset by `d` in its occlusal plane, away from the inside of the arch (the side
/// of the curve's centroid), and projected onto the plane (z = 0).
fn offset_curve(a: &ArchForm, d: f64) -> ArchForm {
    let n = a.curve.len();
    let c = a.curve.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / n as f64;
    let mut out = a.clone();
    for i in 0..n {
        let (p, q) = (a.curve[i.saturating_sub(1)], a.curve[(i + 1).min(n - 1)]);
        let t = Vector3::new(q.x - p.x, q.y - p.y, 0.0);
        let mut nrm = Vector3::new(t.y, -t.x, 0.0);
        let l = nrm.norm();
        if l > 0.0 {
            nrm /= l;
        }
        let r = Vector3::new(a.curve[i].x - c.x, a.curve[i].y - c.y, 0.0);
        if nrm.dot(&r) < 0.0 {
            nrm = -nrm;
        }
        let p = a.curve[i] + nrm * d;
        out.curve[i] = Point3::new(p.x, p.y, 0.0);
    }
    out
}

/// The closest point to `x` on the polyline `poly`.
fn closest_on_polyline(poly: &[Point3], x: &Point3) -> Point3 {
    let mut best = poly[0];
    let mut bd = f64::INFINITY;
    for w in poly.windows(2) {
        let (c, d2) = jawcad_mesh::query::closest_point_segment(x, &w[0], &w[1]);
        if d2 < bd {
            bd = d2;
            best = c;
        }
    }
    best
}

/// Normalised-arc-length correspondences between two arch forms, in their scan frames: `(P, Q)`.
/// Both curves are projected onto their occlusal planes first (so that Eq. 1 lays one plane onto the
/// other); the lower curve is offset outward by `upper_offset_mm` (see [`CoarseOptions`]).
pub fn correspondences(
    upper: &ArchForm,
    lower: &ArchForm,
    per_side: usize,
    max_fraction: f64,
    upper_offset_mm: f64,
) -> (Vec<Point3>, Vec<Point3>) {
    let upper = &offset_curve(upper, 0.0);
    let lower = &offset_curve(lower, upper_offset_mm);
    let (iu, il) = (upper.frame.scan_to_occlusal.inverse(), lower.frame.scan_to_occlusal.inverse());
    let mut p = Vec::with_capacity(2 * per_side + 1);
    let mut q = Vec::with_capacity(2 * per_side + 1);
    for side in [-1.0f64, 1.0] {
        let k0 = if side < 0.0 { 0 } else { 1 };
        for k in k0..=per_side {
            let f = max_fraction * k as f64 / per_side as f64;
            let su = if side < 0.0 {
                upper.midline_arc_mm * (1.0 - f)
            } else {
                upper.midline_arc_mm + f * (upper.length_mm - upper.midline_arc_mm)
            };
            let sl = if side < 0.0 {
                lower.midline_arc_mm * (1.0 - f)
            } else {
                lower.midline_arc_mm + f * (lower.length_mm - lower.midline_arc_mm)
            };
            p.push(iu * upper.at(su));
            q.push(il * lower.at(sl));
        }
    }
    (p, q)
}

/// Smallest signed vertex-to-surface distance between the arches at `pose` (mm), over the vertices
/// within `margin` of the other arch; `None` when nothing is within the margin.
/// Slack of the coherent contact queries of [`drop_until_clear`] (mm).
const DROP_SLACK_MM: f64 = 0.25;

pub(crate) fn min_distance(
    lower: &ContactBody<'_>,
    upper: &ContactBody<'_>,
    pose: &Isometry3,
    margin: f64,
    scratch: &mut ContactScratch,
    set: &mut ContactSet,
) -> Option<f64> {
    // Coherent: the drop's poses differ by small vertical moves, so the candidate pairs found at
    // the first (largest) margin are reused while the move stays within the slack (same results as
    // `vertex_contacts`).
    vertex_contacts_coherent(lower, upper, pose, margin, DROP_SLACK_MM, scratch, set);
    set.a_vertices.iter().chain(&set.b_vertices).map(|c| c.signed_distance_mm).reduce(f64::min)
}

/// Lowers `pose` along `-up` (lower scan frame) from `start_lift` above it until the arches are
/// `clearance` apart; returns the new pose and the lift left (mm, may be negative).
pub(crate) fn drop_until_clear(
    lower: &ContactBody<'_>,
    upper: &ContactBody<'_>,
    pose: &Isometry3,
    up: &Vector3,
    start_lift: f64,
    clearance: f64,
) -> (Isometry3, f64) {
    const MARGIN: f64 = 1.0;
    let mut scratch = ContactScratch::default();
    let mut set = ContactSet::default();
    let at = |lift: f64| Isometry3::from_parts((up * lift).into(), UnitQuaternion::identity()) * pose;
    let mut lift = start_lift;
    // Make sure the start is clear (raise it if not): clear when no vertex within the margin lies
    // behind the other surface (where the surfaces cross, vertices within an edge length of the
    // crossing lie inside, and the scans' edges are far shorter than the margin).
    for _ in 0..20 {
        match min_distance(lower, upper, &at(lift), MARGIN, &mut scratch, &mut set) {
            Some(d) if d < 0.0 => lift += 2.0 * MARGIN,
            _ => break,
        }
    }
    // The search margin shrinks with the gap so that the queries near contact stay cheap.
    let mut margin = MARGIN;
    for _ in 0..200 {
        match min_distance(lower, upper, &at(lift), margin, &mut scratch, &mut set) {
            None => lift -= 0.8 * margin,
            Some(d) => {
                if (d - clearance).abs() <= 0.2 * clearance.max(0.01) {
                    break;
                }
                // Vertex distances never exceed the gap along `up`, so this step cannot overshoot
                // into the other arch (to within edge-edge effects).
                lift -= (d - clearance).min(0.8 * margin);
                margin = (2.0 * d.abs() + 2.0 * clearance).min(MARGIN);
            }
        }
        if lift < start_lift - 100.0 {
            break;
        }
    }
    (at(lift), lift)
}

/// The coarse step with prepared contact bodies (see the module documentation).
pub fn coarse_align_bodies(
    upper: &ContactBody<'_>,
    lower: &ContactBody<'_>,
    opts: &CoarseOptions,
) -> Result<CoarseResult, DentalError> {
    if !(opts.clearance_mm.is_finite() && opts.clearance_mm > 0.0 && opts.clearance_mm < 5.0) {
        return Err(DentalError::BadOption {
            name: "CoarseOptions::clearance_mm",
            value: opts.clearance_mm,
            reason: "must be in (0, 5) mm".into(),
        });
    }
    if !(2..=1000).contains(&opts.pairs_per_side) {
        return Err(DentalError::BadOption {
            name: "CoarseOptions::pairs_per_side",
            value: opts.pairs_per_side as f64,
            reason: "must be between 2 and 1000".into(),
        });
    }
    if !(opts.upper_offset_mm.is_finite() && opts.upper_offset_mm.abs() <= 10.0) {
        return Err(DentalError::BadOption {
            name: "CoarseOptions::upper_offset_mm",
            value: opts.upper_offset_mm,
            reason: "must be within ±10 mm".into(),
        });
    }
    if !(opts.max_fraction > 0.0 && opts.max_fraction <= 1.0) {
        return Err(DentalError::BadOption {
            name: "CoarseOptions::max_fraction",
            value: opts.max_fraction,
            reason: "must be in (0, 1]".into(),
        });
    }
    let (um, lm) = (upper.mesh(), lower.mesh());
    let centroid = |m: &TriMesh| {
        let n = m.n_vertices().max(1) as f64;
        Point3::from(m.positions().iter().fold(Vector3::zeros(), |s, p| s + p.coords) / n)
    };
    let (cu, cl) = (centroid(um), centroid(lm));
    let mut po = opts.plane;
    po.crown_side = CrownSide::Toward(cl);
    let uf = occlusal_frame(um, Jaw::Upper, &po)?;
    po.crown_side = CrownSide::Toward(cu);
    let lf = occlusal_frame(lm, Jaw::Lower, &po)?;
    let ua = arch_form(um, &uf.frame, &opts.arch)?;
    let la = arch_form(lm, &lf.frame, &opts.arch)?;
    let (p, q) = correspondences(&ua, &la, opts.pairs_per_side, opts.max_fraction, opts.upper_offset_mm);
    let (mut fit, mut rms) = rigid_fit(&p, &q).ok_or_else(|| DentalError::BadInput {
        what: "arch forms".into(),
        reason: "the arch-form correspondences are degenerate (collinear)".into(),
    })?;
    // Refinement: the upper curve's points re-paired with their closest points on the (offset,
    // projected) lower curve, and Eq. 1 solved again (ICP on the curves), so that an error in
    // either midline does not turn the fit.
    let lower_poly = {
        let il = la.frame.scan_to_occlusal.inverse();
        offset_curve(&la, opts.upper_offset_mm).curve.iter().map(|x| il * x).collect::<Vec<_>>()
    };
    const MAX_ICP_TURN_RAD: f64 = 0.087; // 5°
    let fit0 = fit;
    for _ in 0..opts.curve_icp_iterations {
        let moved: Vec<Point3> = p.iter().map(|x| fit * x).collect();
        let q2: Vec<Point3> = moved.iter().map(|x| closest_on_polyline(&lower_poly, x)).collect();
        match rigid_fit(&p, &q2) {
            // A refinement that turns far from Eq. 1's answer has lost the curves' correspondence.
            Some((f, _)) if f.rotation.angle_to(&fit0.rotation) > MAX_ICP_TURN_RAD => break,
            Some((f, r)) => {
                let change = (f.translation.vector - fit.translation.vector).norm()
                    + f.rotation.angle_to(&fit.rotation);
                fit = f;
                rms = r;
                if change < 1e-6 {
                    break;
                }
            }
            None => break,
        }
    }
    // Lower's occlusal normal (toward the upper) in the lower scan frame.
    let up = lf.frame.scan_to_occlusal.inverse_transform_vector(&Vector3::z());
    const START: f64 = 8.0;
    let (pose, lift) = drop_until_clear(lower, upper, &fit, &up, START, opts.clearance_mm);
    Ok(CoarseResult {
        transform: pose,
        fit_rms_mm: rms,
        pairs: p.len(),
        lift_mm: lift,
        upper_frame: uf,
        lower_frame: lf,
        upper_arch: ua,
        lower_arch: la,
    })
}
