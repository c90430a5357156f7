//! The occlusal frame of one arch estimated from its scan alone: the crown direction, the occlusal
//! plane through the cusp tips, the midline and the anterior direction.
//!
//! Method (our construction; the plaster paper, §3.2, starts its coarse occlusion from "the occlusal
//! plane" without saying how it is found):
//! 1. *Crown direction.* The principal axes of the vertices (covariance eigenvectors): an arch, with
//!    or without a plaster base, is wider and deeper than it is tall, so the least-variance axis is
//!    close to the occlusal normal. Its sign is chosen by [`CrownSide`]: toward a given point (the
//!    opposing arch, when both are known), or from the scan alone ([`CrownSide::Auto`]): an open
//!    scan (intraoral, or a cast scanned from above, open at the bottom) has outward normals that
//!    face the scanner, i.e. the crown side, so the sign of the area-weighted normal sum along the
//!    axis decides when it is decisive (|Σ A n·a| > [`AUTO_NORMAL_DECISIVE`] Σ A; for a closed
//!    surface the sum is zero); otherwise the extreme-slab rule does — the surface area within
//!    1 mm of the crown-side extreme is that of a few cusp tips, while the other extreme is the
//!    flat bottom of a plaster base or of a gingiva, so the crowns are on the side of the smaller
//!    slab area. (The slab rule alone fails on an open scan without a base: its bottom is an open
//!    rim, not a flat face.)
//! 2. *Occlusal plane.* The vertices are binned on a grid (`cell_mm`) of the plane, the highest
//!    vertex of each cell along the crown direction is a candidate cusp tip, the tips within
//!    `tip_band_mm` of the highest one are kept, and the plane is their least-squares (principal
//!    axes) plane, refitted robustly (Tukey biweight of scale `robust_mm`, so that the plane lies on
//!    the occlusal table rather than on the few cusps standing above it); twice, each pass starting
//!    from the previous normal.
//! 3. *Midline and anterior direction.* The crown points (within `crown_depth_mm` of the plane) are
//!    projected onto the plane; of their two in-plane principal axes (then turned in 1° steps within
//!    ±12°), the symmetry axis is the one whose mirror image of the points best covers the points (a
//!    0.75 mm occupancy grid). The anterior end of that axis is the end where the crown points gather
//!    near the axis (the closed end of the horseshoe).
//!
//! **Result frame** ([`crate::frame`]): x = patient left, y = posterior, z = superior; origin on the
//! occlusal plane, on the midline, level with the most anterior crown point.

use crate::error::DentalError;
use crate::frame::{ArchFrame, Jaw};
use jawcad_core::{Isometry3, Matrix3, Point3, Vector3};
use jawcad_mesh::TriMesh;
use nalgebra::Rotation3;
use serde::Serialize;

/// For [`CrownSide::Auto`]: the area-weighted normal sum along the least-variance axis decides the
/// crown side when its magnitude exceeds this fraction of the total area (an open scan, whose
/// normals face the scanner); below it (a closed or nearly closed model) the extreme-slab rule does.
/// The footprint of an open arch scan is several times 0.2 of its area; a closed shell gives 0.
pub const AUTO_NORMAL_DECISIVE: f64 = 0.2;

/// How the side of the crowns along the least-variance axis is decided.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum CrownSide {
    /// From the scan alone, by the extreme-slab rule (module documentation).
    Auto,
    /// The crowns point toward this point (scan frame, mm), for example the centroid of the opposing
    /// arch when the two scans face each other.
    Toward(Point3),
}

/// Options of [`occlusal_frame`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct OcclusalPlaneOptions {
    /// How the crown side is decided. Default [`CrownSide::Auto`].
    pub crown_side: CrownSide,
    /// Side of the grid cells whose highest vertices are cusp-tip candidates (mm). Default 3.
    pub cell_mm: f64,
    /// Candidate tips within this depth of the highest one define the plane (mm). Default 2.5.
    pub tip_band_mm: f64,
    /// Depth below the plane of the crown points used for the midline (mm). Default 4.
    pub crown_depth_mm: f64,
    /// Scale of the robust (Tukey biweight) refit of the plane (mm): tips farther than this from
    /// the plane get no weight. Default 0.6.
    pub robust_mm: f64,
}

impl Default for OcclusalPlaneOptions {
    fn default() -> Self {
        OcclusalPlaneOptions {
            crown_side: CrownSide::Auto,
            cell_mm: 3.0,
            tip_band_mm: 2.5,
            crown_depth_mm: 4.0,
            robust_mm: 0.6,
        }
    }
}

/// The estimated occlusal frame of one arch and what it was built from.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OcclusalFrameEstimate {
    /// The frame (scan → occlusal frame).
    pub frame: ArchFrame,
    /// Unit crown direction in the scan frame (from the arch toward its cusp tips).
    pub crown_direction: Vector3,
    /// Unit anterior direction in the scan frame (in the occlusal plane).
    pub anterior_direction: Vector3,
    /// The frame's origin in the scan frame (mm).
    pub origin: Point3,
    /// Number of cusp-tip candidates the plane was fitted to.
    pub tips: usize,
    /// RMS distance of those tips from the plane (mm).
    pub tip_rms_mm: f64,
    /// Fraction of mirrored crown points that land on crown points (0–1; 1 = perfectly symmetric).
    pub symmetry_score: f64,
}

fn check_positive(name: &'static str, v: f64) -> Result<(), DentalError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(DentalError::BadOption { name, value: v, reason: "must be a positive finite number".into() })
    }
}

/// Mean and covariance of points.
fn principal_axes(pts: impl Iterator<Item = Point3> + Clone) -> Option<(Point3, [Vector3; 3], [f64; 3])> {
    let mut n = 0usize;
    let mut s = Vector3::zeros();
    for p in pts.clone() {
        s += p.coords;
        n += 1;
    }
    if n < 3 {
        return None;
    }
    let c = s / n as f64;
    let mut cov = Matrix3::zeros();
    for p in pts {
        let d = p.coords - c;
        cov += d * d.transpose();
    }
    cov /= n as f64;
    let e = cov.symmetric_eigen();
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| e.eigenvalues[a].total_cmp(&e.eigenvalues[b]));
    let axes = idx.map(|i| e.eigenvectors.column(i).into_owned().normalize());
    let vals = idx.map(|i| e.eigenvalues[i]);
    Some((Point3::from(c), axes, vals))
}

/// Any unit vector perpendicular to `n`.
pub(crate) fn perpendicular(n: &Vector3) -> Vector3 {
    let a = if n.x.abs() < 0.6 { Vector3::x() } else { Vector3::y() };
    n.cross(&a).normalize()
}

/// The extreme-slab rule (module documentation): flips `d` so that it points to the extreme whose
/// 1 mm slab holds the smaller surface area.
fn crown_side_by_slabs(mesh: &TriMesh, centroid: Point3, d: &mut Vector3) {
    let pos = mesh.positions();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in pos {
        let h = (p - centroid).dot(d);
        lo = lo.min(h);
        hi = hi.max(h);
    }
    // Surface area within a 1 mm slab at each extreme: the cusp tips are small, a base or
    // the bottom of a gingiva is flat and large.
    let slab = 1.0f64.min(0.1 * (hi - lo));
    let (mut a_lo, mut a_hi) = (0.0, 0.0);
    for (t, tri) in mesh.triangles().iter().enumerate() {
        let c =
            (pos[tri[0] as usize].coords + pos[tri[1] as usize].coords + pos[tri[2] as usize].coords) / 3.0;
        let h = (c - centroid.coords).dot(d);
        let a = 0.5 * mesh.face_normal_scaled(t).norm();
        if h <= lo + slab {
            a_lo += a;
        }
        if h >= hi - slab {
            a_hi += a;
        }
    }
    if a_hi > a_lo {
        *d = -*d;
    }
}

/// Estimates the occlusal frame of the arch scan `mesh` of jaw `jaw` (module documentation).
pub fn occlusal_frame(
    mesh: &TriMesh,
    jaw: Jaw,
    opts: &OcclusalPlaneOptions,
) -> Result<OcclusalFrameEstimate, DentalError> {
    check_positive("OcclusalPlaneOptions::cell_mm", opts.cell_mm)?;
    check_positive("OcclusalPlaneOptions::tip_band_mm", opts.tip_band_mm)?;
    check_positive("OcclusalPlaneOptions::crown_depth_mm", opts.crown_depth_mm)?;
    check_positive("OcclusalPlaneOptions::robust_mm", opts.robust_mm)?;
    let what = match jaw {
        Jaw::Upper => "upper arch",
        Jaw::Lower => "lower arch",
    };
    let bad = |reason: &str| DentalError::BadInput { what: what.into(), reason: reason.into() };
    let pos = mesh.positions();
    let (centroid, axes, vals) =
        principal_axes(pos.iter().copied()).ok_or_else(|| bad("fewer than 3 vertices"))?;
    if vals[1].is_nan() || vals[1] <= 0.0 {
        return Err(bad("the vertices are collinear or coincident"));
    }
    let mut d = axes[0];
    match opts.crown_side {
        CrownSide::Toward(p) => {
            if (p - centroid).dot(&d) < 0.0 {
                d = -d;
            }
        }
        CrownSide::Auto => {
            // Open scans: the outward normals face the scanner (the crown side), so the
            // area-weighted normal sum (the vector area, zero for a closed surface) points to the
            // crowns when it is decisive.
            let mut vec_area = Vector3::zeros();
            let mut area = 0.0;
            for t in 0..mesh.triangles().len() {
                let n2 = mesh.face_normal_scaled(t);
                vec_area += n2;
                area += n2.norm();
            }
            let along = vec_area.dot(&d);
            if area > 0.0 && along.abs() > AUTO_NORMAL_DECISIVE * area {
                if along < 0.0 {
                    d = -d;
                }
            } else {
                crown_side_by_slabs(mesh, centroid, &mut d);
            }
        }
    }
    // Occlusal plane through the cusp tips, two passes.
    let mut plane_point = centroid;
    let mut tips_n = 0;
    let mut tip_rms = 0.0;
    for _ in 0..2 {
        let u = perpendicular(&d);
        let v = d.cross(&u);
        let (mut umin, mut vmin, mut umax, mut vmax) =
            (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        for p in pos {
            let q = p - centroid;
            let (a, b) = (q.dot(&u), q.dot(&v));
            umin = umin.min(a);
            umax = umax.max(a);
            vmin = vmin.min(b);
            vmax = vmax.max(b);
        }
        let nu = (((umax - umin) / opts.cell_mm).floor() as usize + 1).min(4096);
        let nv = (((vmax - vmin) / opts.cell_mm).floor() as usize + 1).min(4096);
        let mut best: Vec<(f64, u32)> = vec![(f64::NEG_INFINITY, u32::MAX); nu * nv];
        for (i, p) in pos.iter().enumerate() {
            let q = p - centroid;
            let iu = (((q.dot(&u) - umin) / opts.cell_mm) as usize).min(nu - 1);
            let iv = (((q.dot(&v) - vmin) / opts.cell_mm) as usize).min(nv - 1);
            let h = q.dot(&d);
            let c = &mut best[iu + nu * iv];
            if h > c.0 {
                *c = (h, i as u32);
            }
        }
        let top = best.iter().map(|c| c.0).fold(f64::NEG_INFINITY, f64::max);
        let tips: Vec<Point3> = best
            .iter()
            .filter(|c| c.1 != u32::MAX && c.0 >= top - opts.tip_band_mm)
            .map(|c| pos[c.1 as usize])
            .collect();
        let Some((mut tc, taxes, _)) = principal_axes(tips.iter().copied()) else {
            return Err(bad("too few cusp-tip candidates for an occlusal plane"));
        };
        let mut nd = taxes[0];
        // Robust refit (Tukey biweight, scale `robust_mm`): isolated cusps standing above the
        // occlusal table, and cells at the crowns' rolled-off margins, lose their weight.
        for _ in 0..6 {
            let w: Vec<f64> = tips
                .iter()
                .map(|p| {
                    let r = (p - tc).dot(&nd) / opts.robust_mm;
                    if r.abs() < 1.0 {
                        (1.0 - r * r).powi(2)
                    } else {
                        0.0
                    }
                })
                .collect();
            let ws: f64 = w.iter().sum();
            if ws < 3.0 {
                break;
            }
            let c = tips.iter().zip(&w).fold(Vector3::zeros(), |s, (p, wi)| s + p.coords * *wi) / ws;
            let mut cov = Matrix3::zeros();
            for (p, wi) in tips.iter().zip(&w) {
                let q = p.coords - c;
                cov += q * q.transpose() * *wi;
            }
            let e = cov.symmetric_eigen();
            let k = (0..3).fold(0, |b, i| if e.eigenvalues[i] < e.eigenvalues[b] { i } else { b });
            nd = e.eigenvectors.column(k).into_owned().normalize();
            tc = Point3::from(c);
        }
        if nd.dot(&d) < 0.0 {
            nd = -nd;
        }
        d = nd;
        plane_point = tc;
        tips_n = tips.len();
        tip_rms = (tips.iter().map(|p| (p - tc).dot(&d).powi(2)).sum::<f64>() / tips.len() as f64).sqrt();
    }
    // Crown points in the plane.
    let u0 = perpendicular(&d);
    let v0 = d.cross(&u0);
    let crown: Vec<[f64; 2]> = pos
        .iter()
        .filter(|p| (*p - plane_point).dot(&d) >= -opts.crown_depth_mm)
        .map(|p| {
            let q = p - plane_point;
            [q.dot(&u0), q.dot(&v0)]
        })
        .collect();
    if crown.len() < 10 {
        return Err(bad("too few crown points near the occlusal plane"));
    }
    let n = crown.len() as f64;
    let (mx, my) = (crown.iter().map(|c| c[0]).sum::<f64>() / n, crown.iter().map(|c| c[1]).sum::<f64>() / n);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for c in &crown {
        let (a, b) = (c[0] - mx, c[1] - my);
        sxx += a * a;
        sxy += a * b;
        syy += b * b;
    }
    let theta0 = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    // Occupancy grid of the crown points.
    const G: f64 = 0.75;
    let (mut xmin, mut ymin, mut xmax, mut ymax) =
        (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
    for c in &crown {
        xmin = xmin.min(c[0]);
        xmax = xmax.max(c[0]);
        ymin = ymin.min(c[1]);
        ymax = ymax.max(c[1]);
    }
    let gx = ((xmax - xmin) / G) as usize + 1;
    let gy = ((ymax - ymin) / G) as usize + 1;
    if gx.saturating_mul(gy) > 50_000_000 {
        return Err(bad("the crown region is implausibly large for an arch (check the units: mm)"));
    }
    let mut occ = vec![false; gx * gy];
    let cell = |x: f64, y: f64| -> Option<usize> {
        let (i, j) = (((x - xmin) / G).floor(), ((y - ymin) / G).floor());
        (i >= 0.0 && j >= 0.0 && (i as usize) < gx && (j as usize) < gy).then(|| i as usize + gx * j as usize)
    };
    for c in &crown {
        if let Some(k) = cell(c[0], c[1]) {
            occ[k] = true;
        }
    }
    // Subsample for the score (at most 4000 points, evenly strided).
    let stride = (crown.len() / 4000).max(1);
    let score = |th: f64| -> f64 {
        let (ax, ay) = (th.cos(), th.sin());
        let mut hit = 0usize;
        let mut tot = 0usize;
        for c in crown.iter().step_by(stride) {
            let (a, b) = (c[0] - mx, c[1] - my);
            // Reflect across the line through the mean along (ax, ay).
            let t = a * ax + b * ay;
            let (rx, ry) = (2.0 * t * ax - a + mx, 2.0 * t * ay - b + my);
            tot += 1;
            if cell(rx, ry).is_some_and(|k| occ[k]) {
                hit += 1;
            }
        }
        hit as f64 / tot as f64
    };
    let mut best_th = theta0;
    let mut best_s = -1.0;
    for base in [theta0, theta0 + std::f64::consts::FRAC_PI_2] {
        for k in -12..=12 {
            let th = base + f64::from(k).to_radians();
            let s = score(th);
            if s > best_s {
                best_s = s;
                best_th = th;
            }
        }
    }
    let (ax, ay) = (best_th.cos(), best_th.sin());
    // Anterior end: the end where points sit near the axis.
    let ts: Vec<(f64, f64)> = crown
        .iter()
        .map(|c| {
            let (a, b) = (c[0] - mx, c[1] - my);
            (a * ax + b * ay, (-a * ay + b * ax).abs())
        })
        .collect();
    let (tmin, tmax) =
        ts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |m, t| (m.0.min(t.0), m.1.max(t.0)));
    let span = tmax - tmin;
    let end_spread = |lo: f64, hi: f64| {
        let sel: Vec<f64> = ts.iter().filter(|t| t.0 >= lo && t.0 <= hi).map(|t| t.1).collect();
        sel.iter().sum::<f64>() / sel.len().max(1) as f64
    };
    let spread_lo = end_spread(tmin, tmin + 0.2 * span);
    let spread_hi = end_spread(tmax - 0.2 * span, tmax);
    // Anterior direction in plane coordinates: toward the end with the smaller spread.
    let (adir, t_front) = if spread_hi < spread_lo { (1.0, tmax) } else { (-1.0, tmin) };
    let ant = (u0 * ax + v0 * ay) * adir;
    let origin = plane_point + u0 * (mx + ax * t_front) + v0 * (my + ay * t_front);
    // Occlusal axes in the scan frame.
    // Lower crowns point to +z, upper crowns to -z.
    let z = (d * jaw.crown_sign()).normalize();
    let y = -ant.normalize();
    let y = (y - z * y.dot(&z)).normalize();
    let x = y.cross(&z);
    // Rows of the scan → occlusal rotation are the occlusal axes in scan coordinates.
    let m = Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]);
    let rot = Rotation3::from_matrix_unchecked(m);
    let rotq = jawcad_core::UnitQuaternion::from_rotation_matrix(&rot);
    let t = -(rotq * origin.coords);
    let iso = Isometry3::from_parts(t.into(), rotq);
    Ok(OcclusalFrameEstimate {
        frame: ArchFrame { jaw, scan_to_occlusal: iso },
        crown_direction: d,
        anterior_direction: ant.normalize(),
        origin,
        tips: tips_n,
        tip_rms_mm: tip_rms,
        symmetry_score: best_s,
    })
}
