//! Clipping-plane cross-sections of a mesh (the plaster paper, §4, Fig. 7(f)): the exact
//! intersection of a plane with the triangles, chained into ordered polylines, and an SVG drawing.
//!
//! Method. Every vertex gets its signed distance `s = n·(p − o)` to the plane; a vertex with
//! `s = 0` counts as being on the positive side (symbolic perturbation), so every crossed edge has
//! one end strictly below and one at or above the plane and every triangle is crossed by zero or
//! two of its edges. A crossed triangle contributes one segment between the points where its two
//! crossed edges meet the plane, directed from the edge where the triangle's winding passes from
//! the positive to the negative side to the edge where it comes back. Segments are chained through the crossed edges they share; on a
//! closed, consistently oriented mesh every chain closes, and the outer contours of an outward
//! mesh come out counter-clockwise seen from the normal's side (holes clockwise). Chains that end
//! (on an open mesh's boundary) are returned open. Consecutive points that coincide (a vertex on
//! the plane) are merged.
//!
//! **Frame.** Points are in the mesh's frame (mm); `u`, `v` coordinates are in the plane's basis
//! `(u, v, n)` (right-handed, `u` from [`SectionPlane::u_axis`] or chosen perpendicular to `n`).

use crate::DentalError;
use jawcad_core::{tol, Point3, Vector3};
use jawcad_mesh::TriMesh;
use serde::Serialize;
use std::collections::HashMap;

/// A cutting plane.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SectionPlane {
    /// A point of the plane (mesh frame, mm).
    pub origin: Point3,
    /// Its normal (need not be unit length; not zero).
    pub normal: Vector3,
    /// The in-plane x axis of the drawing; `None` picks one perpendicular to the normal.
    pub u_axis: Option<Vector3>,
}

/// One polyline of a section.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SectionPolyline {
    /// Its points in order (mesh frame, mm); a closed one does not repeat its first point.
    pub points: Vec<Point3>,
    /// The same points in the plane's (u, v) coordinates (mm).
    pub uv: Vec<[f64; 2]>,
    /// Whether it closes.
    pub closed: bool,
    /// Length (mm), the closing segment included when closed.
    pub length_mm: f64,
    /// Signed enclosed area in the plane (mm², positive counter-clockwise seen from the normal's
    /// side); 0 for an open polyline.
    pub signed_area_mm2: f64,
}

/// A cross-section.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Section {
    /// The plane.
    pub plane: SectionPlane,
    /// The plane's unit axes `u`, `v`, `n` (mesh frame).
    pub axes: [Vector3; 3],
    /// The polylines, longest first.
    pub polylines: Vec<SectionPolyline>,
    /// Sum of the polylines' signed areas (mm²): the section's area for a closed outward mesh.
    pub area_mm2: f64,
}

/// Cuts `mesh` with `plane`.
///
/// Errors: a zero or non-finite normal or origin, or a `u_axis` parallel to the normal.
pub fn section(mesh: &TriMesh, plane: &SectionPlane) -> Result<Section, DentalError> {
    let nl = plane.normal.norm();
    if !(nl.is_finite() && nl > 0.0 && plane.origin.coords.iter().all(|c| c.is_finite())) {
        return Err(DentalError::BadInput {
            what: "section plane".into(),
            reason: "needs a finite origin and a non-zero normal".into(),
        });
    }
    let n = plane.normal / nl;
    let u = match plane.u_axis {
        Some(a) => {
            let a = a - n * a.dot(&n);
            if a.norm().is_nan()
                || a.norm() <= tol::PLANAR_COLLINEAR_REL * plane.u_axis.map_or(1.0, |x| x.norm())
            {
                return Err(DentalError::BadInput {
                    what: "section plane".into(),
                    reason: "u_axis is parallel to the normal".into(),
                });
            }
            a.normalize()
        }
        None => {
            let a = if n.x.abs() < 0.6 { Vector3::x() } else { Vector3::y() };
            (a - n * a.dot(&n)).normalize()
        }
    };
    let v = n.cross(&u);
    let pos = mesh.positions();
    let s: Vec<f64> = pos.iter().map(|p| n.dot(&(p - plane.origin))).collect();
    let pos_side = |i: u32| s[i as usize] >= 0.0;
    // Segments: from the edge key where the winding leaves the positive side to the one where it
    // returns.
    let mut seg_from: HashMap<(u32, u32), usize> = HashMap::new();
    let mut segs: Vec<((u32, u32), (u32, u32))> = Vec::new();
    for t in mesh.triangles() {
        let mut exit = None;
        let mut entry = None;
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            match (pos_side(a), pos_side(b)) {
                (true, false) => exit = Some((a.min(b), a.max(b))),
                (false, true) => entry = Some((a.min(b), a.max(b))),
                _ => {}
            }
        }
        if let (Some(x), Some(e)) = (exit, entry) {
            seg_from.insert(x, segs.len());
            segs.push((x, e));
        }
    }
    let point = |key: (u32, u32)| -> Point3 {
        let (a, b) = (key.0 as usize, key.1 as usize);
        let t = s[a] / (s[a] - s[b]);
        pos[a] + (pos[b] - pos[a]) * t
    };
    // Chain: segment i goes from key x to key e; the next segment starts at e. Starts: segments
    // whose start key is no other segment's end (open chains) first, then the rest.
    let mut has_pred = vec![false; segs.len()];
    for &(_, e) in &segs {
        if let Some(&j) = seg_from.get(&e) {
            has_pred[j] = true;
        }
    }
    let mut used = vec![false; segs.len()];
    let mut polylines = Vec::new();
    let order: Vec<usize> =
        (0..segs.len()).filter(|&i| !has_pred[i]).chain((0..segs.len()).filter(|&i| has_pred[i])).collect();
    for start in order {
        if used[start] {
            continue;
        }
        let mut keys = vec![segs[start].0];
        let mut i = start;
        let mut closed = false;
        loop {
            used[i] = true;
            let e = segs[i].1;
            match seg_from.get(&e) {
                Some(&j) if j == start => {
                    closed = true;
                    break;
                }
                Some(&j) if !used[j] => {
                    keys.push(e);
                    i = j;
                }
                _ => {
                    keys.push(e);
                    break;
                }
            }
        }
        let mut pts: Vec<Point3> = Vec::with_capacity(keys.len());
        for k in keys {
            let p = point(k);
            if pts.last().is_none_or(|q: &Point3| (q - p).norm() > 0.0) {
                pts.push(p);
            }
        }
        if closed && pts.len() > 1 && (pts[0] - pts[pts.len() - 1]).norm() == 0.0 {
            pts.pop();
        }
        if pts.len() < 2 {
            continue;
        }
        let uv: Vec<[f64; 2]> =
            pts.iter().map(|p| [u.dot(&(p - plane.origin)), v.dot(&(p - plane.origin))]).collect();
        let m = pts.len();
        let nseg = if closed { m } else { m - 1 };
        let length_mm = (0..nseg).map(|k| (pts[(k + 1) % m] - pts[k]).norm()).sum();
        let signed_area_mm2 = if closed {
            (0..m).map(|k| uv[k][0] * uv[(k + 1) % m][1] - uv[(k + 1) % m][0] * uv[k][1]).sum::<f64>() / 2.0
        } else {
            0.0
        };
        polylines.push(SectionPolyline { points: pts, uv, closed, length_mm, signed_area_mm2 });
    }
    polylines.sort_by(|a, b| b.length_mm.total_cmp(&a.length_mm));
    let area_mm2 = polylines.iter().map(|p| p.signed_area_mm2).sum();
    Ok(Section { plane: *plane, axes: [u, v, n], polylines, area_mm2 })
}

/// Options of [`section_svg`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SvgOptions {
    /// Drawing scale (SVG pixels per mm).
    pub px_per_mm: f64,
    /// Blank border (mm).
    pub margin_mm: f64,
    /// Stroke width (SVG pixels).
    pub stroke_px: f64,
    /// Stroke colour (SVG colour).
    pub stroke: String,
}

impl Default for SvgOptions {
    /// 10 px/mm, 2 mm border, 1.5 px black strokes.
    fn default() -> Self {
        SvgOptions { px_per_mm: 10.0, margin_mm: 2.0, stroke_px: 1.5, stroke: "#000000".into() }
    }
}

/// The section drawn in its plane's (u, v) coordinates as an SVG document (v up), with a 10 mm scale
/// bar. Deterministic: the same section gives the same text.
pub fn section_svg(sec: &Section, opts: &SvgOptions) -> String {
    use std::fmt::Write;
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in sec.polylines.iter().flat_map(|p| p.uv.iter()) {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if !lo[0].is_finite() {
        lo = [0.0, 0.0];
        hi = [10.0, 10.0];
    }
    let s = opts.px_per_mm;
    let m = opts.margin_mm;
    let w = (hi[0] - lo[0] + 2.0 * m) * s;
    let h = (hi[1] - lo[1] + 2.0 * m) * s + 30.0;
    let x = |u: f64| (u - lo[0] + m) * s;
    let y = |v: f64| (hi[1] - v + m) * s;
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.1}" height="{h:.1}" viewBox="0 0 {w:.1} {h:.1}">"#
    );
    let _ = writeln!(out, r#"<rect width="100%" height="100%" fill="white"/>"#);
    for p in &sec.polylines {
        let tag = if p.closed { "polygon" } else { "polyline" };
        let mut pts = String::new();
        for q in &p.uv {
            let _ = write!(pts, "{:.3},{:.3} ", x(q[0]), y(q[1]));
        }
        let _ = writeln!(
            out,
            r#"<{tag} points="{}" fill="none" stroke="{}" stroke-width="{}"/>"#,
            pts.trim_end(),
            opts.stroke,
            opts.stroke_px
        );
    }
    let by = h - 15.0;
    let _ = writeln!(
        out,
        r#"<line x1="{:.1}" y1="{by:.1}" x2="{:.1}" y2="{by:.1}" stroke="black" stroke-width="2"/>"#,
        m * s,
        (m + 10.0) * s
    );
    let _ = writeln!(
        out,
        r#"<text x="{:.1}" y="{:.1}" font-size="12" font-family="sans-serif">10 mm</text>"#,
        (m + 10.5) * s,
        by + 4.0
    );
    out.push_str("</svg>\n");
    out
}
