//! The swept frame: where each cross-section rectangle of the plate sits and how it is turned (the
//! plate paper, section "Sweep the rectangle", Eqs. 2–12).
//!
//! # The two conditions of the paper, and the construction used here
//!
//! The paper asks for two things of each rectangle: (1) its normal lies along the instantaneous
//! tangent of the sweep path C1, and (2) its long side is parallel to the angulation vector C1 → C2.
//! Because a long side lies in the rectangle's plane, (2) can only hold for the component of C1 → C2
//! in the normal plane of C1, so the two conditions define the frame directly:
//!
//! ```text
//! t  = tangent of C1 at c_n (unit)
//! w  = (u − (u·t) t) / |u − (u·t) t|,   u = b_n − c_n   (C1 → C2, projected into the normal plane)
//! th = t × w                                             (right-handed: t, w, th)
//! ```
//!
//! [`frames_from_guide`] builds this frame. The tangent is the central difference
//! `c_{n+1} − c_{n−1}` (second-order accurate; one-sided at the two ends) — the paper's Eq. 2a uses the
//! backward difference `c_n − c_{n−1}`, which is first-order and lags half a step behind on curved
//! paths; [`TangentRule::Backward`] reproduces it.
//!
//! # Equivalence with the paper's Euler rotations (Eqs. 5–12)
//!
//! The paper starts from a rectangle centred at the origin in the local y–z plane (normal x̂, long
//! side along ẑ), rotates it by `Rz(α)` about z, then by `Ry(β)` about the rotated y-axis `A_y`
//! (Eqs. 6–8), translates it to `c_n` (Eq. 9), measures the long-side direction `w_n` (Eq. 12) and
//! finally turns it by `γ_n` about the normal `ν̂_n` until `w_n` is along `u_n`. Every one of these is
//! a proper rotation, and the first two take x̂ to `ν̂_n` (with α the azimuth of `ν̂_n` and β minus its
//! elevation, the only reading of "the inclination with x̂ and ŷ" for which the normal ends up on the
//! tangent). Whatever α and β were, the composite takes x̂ to `ν̂_n` and the long side to a unit vector
//! of the normal plane; the last rotation about `ν̂_n` then sends the long side to the in-plane
//! direction of `u_n`. A rotation is fixed by where it sends two independent vectors, so the
//! composite is exactly the rotation `(x̂, ŷ, ẑ) ↦ (t, −th, w)` of the construction above, and the
//! rectangle corners agree (the test `frames_from_guide_equals_paper_euler` checks 1e-9 mm).
//! [`frames_paper_euler`] implements Eqs. 2–12 literally for that check and for users who must
//! reproduce the paper.
//!
//! # Where the Euler form is singular or fragile (and this construction is not)
//!
//! - Tangent along ±z: the azimuth `α = atan2(ν_y, ν_x)` is undefined (`atan2(0, 0)`) and jumps
//!   arbitrarily for tangents near ±z (gimbal lock). The final γ roll absorbs the choice, so the
//!   rectangle is still defined, but any form that divides by `√(ν_x² + ν_y²)` fails there.
//! - The paper's γ is "the angle between `w_n` and `u_n`"; taken as `acos(ŵ·û)` it is unsigned (the
//!   direction of the turn about `ν̂` is not given), it is wrong whenever `u_n` has a component along
//!   the tangent (the angle to `u_n` is not the angle to its projection), and near 0° or 180° it
//!   loses half the digits (`δγ ≈ √(2·10⁻¹⁶) ≈ 1.5·10⁻⁸` rad, i.e. 3.5·10⁻⁸ mm at the 2.31 mm corner).
//!   [`frames_paper_euler`] uses the signed in-plane angle `atan2(ν̂·(w × u), w·u)`, which is the
//!   angle the paper's condition (2) needs and has none of these problems.
//! - The printed Eq. 8 has two typos: entry (2,3) reads `−a_y sin β` and entry (3,2) `−a_x sin β`;
//!   Rodrigues' formula has `−a_x sin β` and `+a_x sin β`. As printed the matrix is not orthogonal.
//!   [`frames_paper_euler`] uses Rodrigues' formula.
//! - Both forms are undefined when `u_n` is parallel to the tangent or two points coincide; here that
//!   is an error naming the sample, there the corners are NaN.
//!
//! # The C2-free mode
//!
//! [`frames_from_normals`] replaces C2 by the bone surface's outward normal `n` along C1 (from
//! [`crate::snap`]): `w = n × t` (normalised; it lies in the tangent plane of the surface) and
//! `th = t × w`, which is the component of `n` normal to the tangent: the thickness direction is the
//! outward surface normal.
//!
//! Coordinates: the bone mesh's frame (mm). Frames are right-handed and orthonormal.

use crate::PlateError;
use jawcad_core::{tol, Point3, Vector3};

/// The frame of one cross-section of the plate (bone mesh frame, mm and unit vectors).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Frame {
    /// The point of C1 the section is centred on.
    pub origin: Point3,
    /// Unit tangent of C1 (the section's normal), pointing from the first point of C1 to the last.
    pub tangent: Vector3,
    /// Unit direction of the plate's width, in the normal plane: toward C2 ([`frames_from_guide`]) or
    /// `normal × tangent` ([`frames_from_normals`]).
    pub width_dir: Vector3,
    /// Unit direction of the plate's thickness, `tangent × width_dir` (right-handed).
    pub thickness_dir: Vector3,
}

/// How the tangent of C1 is estimated from its samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[non_exhaustive]
pub enum TangentRule {
    /// `c_{n+1} − c_{n−1}` (one-sided at the ends): second-order accurate, symmetric.
    #[default]
    Central,
    /// The paper's Eq. 2a, `c_n − c_{n−1}` (forward `c_2 − c_1` at the first point, where Eq. 2a is
    /// undefined).
    Backward,
}

/// Options of [`frames_from_guide_with`] and [`frames_from_normals_with`].
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize)]
pub struct FrameOptions {
    /// The tangent estimate.
    pub tangent: TangentRule,
}

/// The cross-section rectangle of the paper (Fig. 5a), for [`paper_euler_rectangles`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PaperRectangle {
    /// The long side (the plate's width; the paper's "height", 4.62 mm), mm.
    pub width_mm: f64,
    /// The short side (the plate's thickness; the paper's "width", 2 mm), mm.
    pub thickness_mm: f64,
}

/// The paper's rectangle: 4.62 mm by 2 mm.
pub const PAPER_RECTANGLE: PaperRectangle = PaperRectangle { width_mm: 4.62, thickness_mm: 2.0 };

/// Unit tangents of the polyline `c1` by `rule`. Errors name the sample (0-based) where two
/// consecutive samples coincide or the central difference vanishes (the curve folds back).
pub fn tangents(c1: &[Point3], rule: TangentRule) -> Result<Vec<Vector3>, PlateError> {
    let n = c1.len();
    if n < 2 {
        return Err(points_err("c1", format!("{n} samples; the sweep path needs at least 2")));
    }
    if let Some(i) = c1.iter().position(|p| !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite())) {
        return Err(points_err("c1", format!("sample {i} (0-based) is not finite")));
    }
    for i in 0..n - 1 {
        let d = (c1[i + 1] - c1[i]).norm();
        if d < tol::LENGTH_EPS_MM {
            return Err(points_err(
                "c1",
                format!("samples {i} and {} (0-based) coincide ({d:.3e} mm apart)", i + 1),
            ));
        }
    }
    let mut t = Vec::with_capacity(n);
    for i in 0..n {
        let v = match rule {
            TangentRule::Central => c1[(i + 1).min(n - 1)] - c1[i.saturating_sub(1)],
            TangentRule::Backward => {
                if i == 0 {
                    c1[1] - c1[0]
                } else {
                    c1[i] - c1[i - 1]
                }
            }
        };
        let l = v.norm();
        if l < tol::LENGTH_EPS_MM {
            return Err(geom_err(format!(
                "the sweep path folds back on itself at sample {i} (0-based): no tangent"
            )));
        }
        t.push(v / l);
    }
    Ok(t)
}

/// Frames along `c1` tilted toward the paired guide curve (see the module documentation), with the
/// central-difference tangent. `c2_paired[i]` is the point of C2 paired with `c1[i]`
/// ([`crate::pairing::pair_by_least_distance`]).
pub fn frames_from_guide(c1: &[Point3], c2_paired: &[Point3]) -> Result<Vec<Frame>, PlateError> {
    frames_from_guide_with(c1, c2_paired, &FrameOptions::default())
}

/// [`frames_from_guide`] with options (the tangent rule). Errors name the sample (0-based) where
/// C1 → C2 vanishes or is parallel to the tangent, and reject lists of different lengths.
pub fn frames_from_guide_with(
    c1: &[Point3],
    c2_paired: &[Point3],
    opts: &FrameOptions,
) -> Result<Vec<Frame>, PlateError> {
    if c2_paired.len() != c1.len() {
        return Err(points_err(
            "c2",
            format!("{} paired points for {} samples of C1", c2_paired.len(), c1.len()),
        ));
    }
    let t = tangents(c1, opts.tangent)?;
    let sin_eps = tol::ANGLE_EPS_DEG.to_radians().sin();
    let mut out = Vec::with_capacity(c1.len());
    for i in 0..c1.len() {
        let u = c2_paired[i] - c1[i];
        let lu = u.norm();
        if !lu.is_finite() {
            return Err(points_err("c2", format!("paired point {i} (0-based) is not finite")));
        }
        if lu < tol::LENGTH_EPS_MM {
            return Err(geom_err(format!("C1 and C2 coincide at sample {i} (0-based): no width direction")));
        }
        let up = u - t[i] * u.dot(&t[i]);
        let lp = up.norm();
        if lp <= sin_eps * lu {
            return Err(geom_err(format!(
                "C1 → C2 is parallel to the tangent of C1 at sample {i} (0-based): no width direction"
            )));
        }
        let w = up / lp;
        out.push(Frame { origin: c1[i], tangent: t[i], width_dir: w, thickness_dir: t[i].cross(&w) });
    }
    Ok(out)
}

/// C2-free frames: the width lies in the bone's tangent plane, `width_dir = normal × tangent`
/// (normalised), and `thickness_dir = tangent × width_dir` is the outward normal's component normal
/// to the tangent. `normals[i]` is the outward surface normal at `c1[i]` ([`crate::snap`]).
pub fn frames_from_normals(c1: &[Point3], normals: &[Vector3]) -> Result<Vec<Frame>, PlateError> {
    frames_from_normals_with(c1, normals, &FrameOptions::default())
}

/// [`frames_from_normals`] with options (the tangent rule). Errors name the sample (0-based) where
/// the normal is zero, not finite or parallel to the tangent.
pub fn frames_from_normals_with(
    c1: &[Point3],
    normals: &[Vector3],
    opts: &FrameOptions,
) -> Result<Vec<Frame>, PlateError> {
    if normals.len() != c1.len() {
        return Err(points_err("c1", format!("{} normals for {} samples", normals.len(), c1.len())));
    }
    let t = tangents(c1, opts.tangent)?;
    let sin_eps = tol::ANGLE_EPS_DEG.to_radians().sin();
    let mut out = Vec::with_capacity(c1.len());
    for i in 0..c1.len() {
        let n = normals[i];
        let ln = n.norm();
        if !(ln.is_finite() && ln > 0.0) {
            return Err(geom_err(format!("no surface normal at sample {i} (0-based) of C1")));
        }
        let w = n.cross(&t[i]);
        let lw = w.norm();
        if lw <= sin_eps * ln {
            return Err(geom_err(format!(
                "the surface normal is parallel to the tangent of C1 at sample {i} (0-based)"
            )));
        }
        let w = w / lw;
        out.push(Frame { origin: c1[i], tangent: t[i], width_dir: w, thickness_dir: t[i].cross(&w) });
    }
    Ok(out)
}

/// Offsets along `thickness_dir` (mm, one per frame) that put the plate's inner face at `clearance_mm`
/// above the bone at C1 where the bone is flat across the plate (the designer's `seated` placement
/// refines this by sampling the bone under each section's whole width, `crate::design`): `s · (thickness_mm / 2 + clearance_mm)`, where the
/// sign `s = ±1` makes the offset point out of the bone. One sign for the whole plate, from
/// `Σ thickness_dir · normal` (a per-section sign could flip between neighbours and fold the plate);
/// `+1` when that sum is zero. `normals` are the outward surface normals at the frames' origins.
pub fn seated_offsets(
    frames: &[Frame],
    normals: &[Vector3],
    thickness_mm: f64,
    clearance_mm: f64,
) -> Vec<f64> {
    let s: f64 = frames.iter().zip(normals).map(|(f, n)| f.thickness_dir.dot(n)).sum();
    let sign = if s < 0.0 { -1.0 } else { 1.0 };
    vec![sign * (0.5 * thickness_mm + clearance_mm); frames.len()]
}

/// The paper's Eqs. 2–12 taken literally (with the readings stated in the module documentation), for
/// the paper's 4.62 mm × 2 mm rectangle: the four corners of each section. See
/// [`paper_euler_rectangles`].
pub fn frames_paper_euler(c1: &[Point3], c2_paired: &[Point3]) -> Vec<[Point3; 4]> {
    paper_euler_rectangles(c1, c2_paired, &PAPER_RECTANGLE)
}

/// The paper's Eqs. 2–12 for a rectangle of any size: backward-difference tangent (Eq. 2a; forward at
/// the first point), `Rz(α)` then Rodrigues' rotation by β about the updated axis `A_y` of Eq. 6,
/// translation (Eq. 9), `w_n` from Eq. 12 and the turn by the signed in-plane angle γ about `ν̂_n`.
///
/// Corner order (the one Eqs. 6 and 12 imply, rectangle in the local y–z plane, y the thickness and
/// z the width): `g1 = (0, T/2, W/2)`, `g2 = (0, T/2, −W/2)`, `g3 = (0, −T/2, −W/2)`,
/// `g4 = (0, −T/2, W/2)`; [`crate::sweep::section_rectangles`] uses the same order. One entry per
/// pair `(c1[i], c2_paired[i])` (the shorter list decides); where the construction is undefined
/// (coincident points, `u_n` along the tangent) the corners are NaN.
pub fn paper_euler_rectangles(
    c1: &[Point3],
    c2_paired: &[Point3],
    rect: &PaperRectangle,
) -> Vec<[Point3; 4]> {
    let n = c1.len().min(c2_paired.len());
    let (a, b) = (0.5 * rect.thickness_mm, 0.5 * rect.width_mm);
    let g = [
        Vector3::new(0.0, a, b),
        Vector3::new(0.0, a, -b),
        Vector3::new(0.0, -a, -b),
        Vector3::new(0.0, -a, b),
    ];
    let nan = Point3::new(f64::NAN, f64::NAN, f64::NAN);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        if n < 2 {
            out.push([nan; 4]);
            continue;
        }
        // Eqs. 2a, 2b, 3, 4.
        let v = if i == 0 { c1[1] - c1[0] } else { c1[i] - c1[i - 1] };
        let u = c2_paired[i] - c1[i];
        let nu = v / v.norm();
        // The inclination of ν̂ in the xy-plane (azimuth) and out of it (elevation).
        let alpha = nu.y.atan2(nu.x);
        let beta = -nu.z.atan2((nu.x * nu.x + nu.y * nu.y).sqrt());
        // Eq. 5: [G][Rz], rows (−g_i1 sin α, g_i1 cos α, g_i2).
        let (sa, ca) = alpha.sin_cos();
        let gz: Vec<Vector3> = g.iter().map(|p| Vector3::new(-p.y * sa, p.y * ca, p.z)).collect();
        // Eqs. 6, 7: the updated y-axis from the rotated corners.
        let ay = 0.5 * ((gz[0] + gz[1]) - (gz[2] + gz[3]));
        let ay = ay / ay.norm();
        // Eqs. 8–10: rotation by β about Â_y (Rodrigues), then translation to c_n.
        let gp: Vec<Point3> = gz.iter().map(|p| c1[i] + rodrigues(p, &ay, beta)).collect();
        // Eq. 12: the long-side direction.
        let w = Point3::from(0.5 * (gp[0].coords + gp[3].coords)) - c1[i];
        // γ: the signed angle from w to u in the normal plane, about ν̂.
        let gamma = nu.dot(&w.cross(&u)).atan2(w.dot(&u));
        let valid = v.norm() >= tol::LENGTH_EPS_MM
            && u.norm() >= tol::LENGTH_EPS_MM
            && (u - nu * u.dot(&nu)).norm() > tol::ANGLE_EPS_DEG.to_radians().sin() * u.norm();
        if !valid || !gamma.is_finite() {
            out.push([nan; 4]);
            continue;
        }
        let r: [Point3; 4] = std::array::from_fn(|k| c1[i] + rodrigues(&(gp[k] - c1[i]), &nu, gamma));
        out.push(r);
    }
    out
}

/// Rotation of `p` by `angle` (radians) about the unit axis `a` through the origin (Rodrigues).
fn rodrigues(p: &Vector3, a: &Vector3, angle: f64) -> Vector3 {
    let (s, c) = angle.sin_cos();
    p * c + a.cross(p) * s + a * (a.dot(p) * (1.0 - c))
}

fn points_err(list: &str, problem: String) -> PlateError {
    PlateError::Points { list: list.to_string(), problem }
}

fn geom_err(problem: String) -> PlateError {
    PlateError::Geometry { stage: "frame", problem }
}
