//! The countersunk screw-hole cutter (the plate paper, section "STL model of the plate", Fig. 8b):
//! a closed solid of revolution built from circles along the hole axis, given the shaft diameter φ,
//! the head diameter Ø, the height H, the head height h and the head angle β, and subtracted from the
//! plate by a mesh boolean.
//!
//! # Profile (local z along the axis, z = 0 on the plate's outer face, z < 0 into the plate)
//!
//! A cone of full angle β that narrows from Ø at the outer face to φ has height
//! `h_c = (Ø − φ) / (2 tan(β/2))`. The paper gives h as well, which over-determines the head; the
//! three cases are:
//!
//! - `h = h_c` (within [`tol::MIN_OUTPUT_EDGE_MM`]): the plain countersink cone from Ø at the outer
//!   face to φ at depth h_c, then the shaft.
//! - `h > h_c`: a counterbore-like cylinder of diameter Ø from the outer face down to depth `h − h_c`,
//!   then the cone to φ at depth h (the head of a countersunk screw with a cylindrical rim).
//! - `h < h_c`: the cone is cut short at depth h, where its diameter is `Ø − 2 h tan(β/2) > φ`, and a
//!   flat shoulder at depth h steps in to φ (a countersink that stops on a seat).
//!
//! The shaft of diameter φ then runs down to depth `length_mm` (the paper's H; give more than the
//! plate thickness so that the cutter leaves the inner face by a margin). Above the outer face the
//! top section is **extended** by `top_extension_mm` — the cone continues with the same angle, or the
//! Ø cylinder goes on — so that no edge, vertex or face of the cutter lies in the plane of the outer
//! face and the boolean never meets coplanar faces there.
//!
//! # Mesh
//!
//! Every profile point becomes a ring of `segments` vertices (a regular n-gon, the same phase on every
//! ring); consecutive rings are joined by quads (planar trapezoids, since the rings are concentric
//! and aligned), and the two end rings are closed by fans to their centre points, as the paper does.
//! The volume is therefore exactly the sum of n-gon frustum volumes `Δz/3 (A₁ + A₂ + √(A₁A₂))` with
//! `A = (n/2) r² sin(2π/n)`. The solid is closed, edge-manifold and outward.
//!
//! Coordinates: the bone mesh's frame (mm); `axis` points out of the bone.

use crate::frame::Frame;
use crate::PlateError;
use jawcad_core::{tol, Point3, Vector3};
use jawcad_mesh::TriMesh;

/// The countersunk hole's dimensions (mm, degrees) and its tessellation.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CutterSpec {
    /// Shaft diameter φ (mm, > 0).
    pub shaft_diameter_mm: f64,
    /// Head diameter Ø at the plate's outer face (mm, ≥ φ; equal to φ for a plain hole).
    pub head_diameter_mm: f64,
    /// Head height h (mm, ≥ 0): the depth of the countersink below the outer face.
    pub head_height_mm: f64,
    /// Head angle β (degrees, strictly between 0 and 180): the cone's full opening angle.
    pub head_angle_deg: f64,
    /// Height H (mm): how deep the cutter reaches below the outer face; more than the plate thickness
    /// plus a margin, and more than the head depth.
    pub length_mm: f64,
    /// How far the cutter continues above the outer face (mm, > 0), so the boolean sees no coplanar
    /// faces there.
    pub top_extension_mm: f64,
    /// Vertices per circle (3 to 65 536).
    pub segments: usize,
}

/// The full height of a cone of angle β narrowing from Ø to φ: `(Ø − φ) / (2 tan(β/2))` (mm).
pub fn countersink_cone_height_mm(spec: &CutterSpec) -> f64 {
    (spec.head_diameter_mm - spec.shaft_diameter_mm) / (2.0 * (0.5 * spec.head_angle_deg.to_radians()).tan())
}

/// The cutter's profile, `[z, r]` from the top ring to the bottom ring (local frame of the module
/// documentation, mm). Errors name the parameter that is out of range.
pub fn cutter_profile(spec: &CutterSpec) -> Result<Vec<[f64; 2]>, PlateError> {
    let phi = spec.shaft_diameter_mm;
    let big = spec.head_diameter_mm;
    let h = spec.head_height_mm;
    let beta = spec.head_angle_deg;
    let len = spec.length_mm;
    let ext = spec.top_extension_mm;
    let fin = [phi, big, h, beta, len, ext].iter().all(|x| x.is_finite());
    if !fin {
        return Err(err("a cutter dimension is not finite".into()));
    }
    let eps = tol::MIN_OUTPUT_EDGE_MM;
    if phi <= eps {
        return Err(err(format!("shaft diameter {phi} mm: must be positive")));
    }
    if big < phi {
        return Err(err(format!("head diameter {big} mm is smaller than the shaft diameter {phi} mm")));
    }
    if !(beta > 0.0 && beta < 180.0) {
        return Err(err(format!("head angle {beta}°: must be strictly between 0° and 180°")));
    }
    if h < 0.0 {
        return Err(err(format!("head height {h} mm: must not be negative")));
    }
    if ext <= eps {
        return Err(err(format!("top extension {ext} mm: must be positive")));
    }
    let tan = (0.5 * beta.to_radians()).tan();
    let (r_phi, r_big) = (0.5 * phi, 0.5 * big);
    let mut p: Vec<[f64; 2]> = Vec::with_capacity(5);
    let head_depth;
    if big - phi <= eps {
        // A plain cylindrical hole.
        p.push([ext, r_phi]);
        head_depth = 0.0;
    } else {
        let hc = countersink_cone_height_mm(spec);
        if h > hc + eps {
            p.push([ext, r_big]);
            p.push([-(h - hc), r_big]);
            p.push([-h, r_phi]);
            head_depth = h;
        } else if h < hc - eps {
            if h <= eps {
                return Err(err(format!(
                    "head height {h} mm: a countersink needs a head height above {eps} mm (or Ø = φ)"
                )));
            }
            p.push([ext, r_big + ext * tan]);
            let r_h = r_big - h * tan;
            p.push([-h, r_h]);
            if r_h - r_phi > eps {
                p.push([-h, r_phi]);
            }
            head_depth = h;
        } else {
            p.push([ext, r_big + ext * tan]);
            p.push([-hc, r_phi]);
            head_depth = hc;
        }
    }
    if len <= head_depth + eps {
        return Err(err(format!(
            "height {len} mm: must exceed the head depth {head_depth:.4} mm (the shaft must go through the plate)"
        )));
    }
    p.push([-len, r_phi]);
    Ok(p)
}

/// The countersunk cutter as a closed, outward triangle mesh, placed with its outer-face centre at
/// `top_centre` and its axis along `axis` (unit or not; pointing out of the bone). See the module
/// documentation for the profile.
pub fn countersunk_cutter(
    spec: &CutterSpec,
    top_centre: Point3,
    axis: Vector3,
) -> Result<TriMesh, PlateError> {
    let prof = cutter_profile(spec)?;
    let n = spec.segments;
    if !(3..=1 << 16).contains(&n) {
        return Err(err(format!("{n} segments: must be between 3 and 65536")));
    }
    let la = axis.norm();
    if !(la.is_finite() && la > 0.0 && top_centre.coords.iter().all(|x| x.is_finite())) {
        return Err(err("the hole's centre or axis is not finite or the axis is zero".into()));
    }
    let z = axis / la;
    // A deterministic right-handed (e1, e2, z): e1 ⟂ z built from the coordinate axis least aligned.
    let pick = if z.x.abs() <= z.y.abs() && z.x.abs() <= z.z.abs() {
        Vector3::x()
    } else if z.y.abs() <= z.z.abs() {
        Vector3::y()
    } else {
        Vector3::z()
    };
    let e1 = (pick - z * pick.dot(&z)).normalize();
    let e2 = z.cross(&e1);
    let dirs: Vec<Vector3> = (0..n)
        .map(|q| {
            let (s, c) = (std::f64::consts::TAU * q as f64 / n as f64).sin_cos();
            e1 * c + e2 * s
        })
        .collect();
    let rings = prof.len();
    let mut pos: Vec<Point3> = Vec::with_capacity(rings * n + 2);
    for &[zz, r] in &prof {
        let c = top_centre + z * zz;
        pos.extend(dirs.iter().map(|d| c + d * r));
    }
    let top = pos.len() as u32;
    pos.push(top_centre + z * prof[0][0]);
    let bottom = pos.len() as u32;
    pos.push(top_centre + z * prof[rings - 1][0]);
    let v = |ring: usize, q: usize| (ring * n + q % n) as u32;
    let mut tris: Vec<[u32; 3]> = Vec::with_capacity(2 * n * rings);
    for q in 0..n {
        tris.push([top, v(0, q), v(0, q + 1)]);
        tris.push([bottom, v(rings - 1, q + 1), v(rings - 1, q)]);
    }
    for s in 0..rings - 1 {
        for q in 0..n {
            let (a, b, c, d) = (v(s, q), v(s, q + 1), v(s + 1, q + 1), v(s + 1, q));
            tris.push([a, d, c]);
            tris.push([a, c, b]);
        }
    }
    Ok(TriMesh::from_parts_trusted(pos, tris))
}

/// Where a hole's cutter goes on a swept plate (bone mesh frame, mm).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct HoleOnPlate {
    /// The section whose origin is nearest the hole centre (0-based).
    pub section: usize,
    /// Where the hole's axis crosses the plate's outer face (the `top_centre` of
    /// [`countersunk_cutter`]).
    pub top_centre: Point3,
    /// The unit axis, pointing out of the bone.
    pub axis: Vector3,
}

/// Places a hole on a swept plate: the axis line through `hole_centre` (a point on or near the bone,
/// usually the snapped pick) along `axis` (the bone's outward normal there) meets the plane of the
/// outer face of the nearest section, `origin + (offset ± thickness/2) · thickness_dir`, taking the
/// sign that faces along the axis. `offset_mm` is per section as in
/// [`crate::sweep::SweepOptions::offset_mm`] (empty means 0). Errors when there are no frames, the
/// axis is zero or lies in the section's thickness plane (parallel to the outer face).
pub fn hole_on_plate(
    frames: &[Frame],
    offset_mm: &[f64],
    thickness_mm: f64,
    hole_centre: Point3,
    axis: Vector3,
) -> Result<HoleOnPlate, PlateError> {
    let la = axis.norm();
    if !(la.is_finite() && la > 0.0) {
        return Err(err("the hole axis is zero or not finite".into()));
    }
    let a = axis / la;
    let section = frames
        .iter()
        .enumerate()
        .map(|(i, f)| (i, (f.origin - hole_centre).norm_squared()))
        .min_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)))
        .map(|(i, _)| i)
        .ok_or_else(|| err("no plate sections to place the hole on".into()))?;
    let f = &frames[section];
    let th = f.thickness_dir;
    let cos = th.dot(&a);
    if cos.abs() <= tol::ANGLE_EPS_DEG.to_radians().sin() {
        return Err(err(format!("the hole axis lies in the plate's face plane at section {section}")));
    }
    let off = offset_mm.get(section).copied().unwrap_or(0.0);
    let face = f.origin + th * (off + cos.signum() * 0.5 * thickness_mm);
    let lambda = (face - hole_centre).dot(&th) / cos;
    Ok(HoleOnPlate { section, top_centre: hole_centre + a * lambda, axis: a })
}

fn err(problem: String) -> PlateError {
    PlateError::Geometry { stage: "cutter", problem }
}
