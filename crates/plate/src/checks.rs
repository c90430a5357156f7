//! Manufacturability checks of a designed plate, reported as warnings with their locations (beyond the
//! plate paper, which has none): hole-to-edge distance, hole spacing, bend radius along the path, twist
//! rate, self-contact of the plate, and the gap between plate and bone as a per-vertex map.
//!
//! The thresholds are in [`ChecksOptions`], with defaults documented there. They are advisory limits for a
//! 3D-printed titanium plate, not tolerances: a warning does not stop the design.

use crate::case::PlateParams;
use crate::design::{Bone, HoleReport};
use crate::frame::Frame;
use crate::width::arc_lengths;
use jawcad_core::Point3;
use jawcad_mesh::TriMesh;
use serde::Serialize;

/// Limits of the checks.
#[derive(Clone, Debug, Serialize)]
pub struct ChecksOptions {
    /// Least material between the shaft's rim and the plate's edge (mm). Default 1.0.
    pub min_hole_edge_mm: f64,
    /// Least material between the countersink's rim and the plate's edge (mm). Default 0.5.
    pub min_head_edge_mm: f64,
    /// Largest angle between a hole's axis (the bone normal) and the plate's normal (degrees): a screw
    /// driven further off the plate's normal seats its head unevenly in the countersink. Default 10.
    pub max_hole_tilt_deg: f64,
    /// Least radius of curvature of the centre line (mm); default 3 plate thicknesses (set by `run`
    /// when `None`).
    pub min_bend_radius_mm: Option<f64>,
    /// Most twist of the plate about its centre line (degrees per mm). Default 3.
    pub max_twist_deg_per_mm: f64,
    /// Largest gap between the plate's inner face and the bone before it is reported (mm). Default 1.0.
    pub max_gap_mm: f64,
    /// Deepest penetration of the plate into the bone before it is reported (mm). Default 0.1.
    pub max_penetration_mm: f64,
    /// Arc window over which the bend radius is measured (mm): the circle through the centre-line points
    /// at s − w, s, s + w. Default 2.0 (shorter windows measure the spline's sampling, not the bend).
    pub bend_window_mm: f64,
}

impl Default for ChecksOptions {
    fn default() -> Self {
        ChecksOptions {
            min_hole_edge_mm: 1.0,
            min_head_edge_mm: 0.5,
            max_hole_tilt_deg: 10.0,
            min_bend_radius_mm: None,
            max_twist_deg_per_mm: 3.0,
            max_gap_mm: 1.0,
            max_penetration_mm: 0.1,
            bend_window_mm: 2.0,
        }
    }
}

/// A manufacturability warning.
#[derive(Clone, Debug, Serialize)]
pub struct Warning {
    /// `hole_edge`, `head_edge`, `hole_spacing`, `hole_tilt`, `bend_radius`, `twist`, `self_contact`, `gap`,
    /// `penetration`, `snap`.
    pub kind: &'static str,
    /// One line for a person.
    pub message: String,
    /// Where (mm, bone frame).
    pub location: Point3,
    /// Arc length along the centre line (mm), where the warning belongs to a place on it.
    pub arc_mm: Option<f64>,
    /// The hole (1-based), where the warning belongs to one.
    pub hole: Option<usize>,
}

/// Signed distance statistics (mm).
#[derive(Clone, Debug, Default, Serialize)]
pub struct GapStats {
    /// Smallest (most negative = deepest in the bone).
    pub min_mm: f64,
    /// Largest.
    pub max_mm: f64,
    /// Mean.
    pub mean_mm: f64,
    /// Vertices counted.
    pub vertices: usize,
}

/// Figures of the checks.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ChecksSummary {
    /// Least shaft-rim-to-edge material over the holes (mm).
    pub min_hole_edge_mm: Option<f64>,
    /// Least centre-to-centre distance of consecutive holes (mm).
    pub min_hole_spacing_mm: Option<f64>,
    /// Least radius of curvature of the centre line (mm) and where along it (mm of arc).
    pub min_bend_radius_mm: Option<(f64, f64)>,
    /// Largest twist rate (degrees per mm) and where along the centre line (mm of arc).
    pub max_twist_deg_per_mm: Option<(f64, f64)>,
    /// Least distance between parts of the centre line more than a plate width apart along it (mm).
    pub min_self_distance_mm: Option<f64>,
    /// Gap between the plate's inner face (vertices whose normal faces the bone) and the bone.
    pub inner_face_gap: GapStats,
    /// Signed distance of every plate vertex to the bone.
    pub all_vertices_gap: GapStats,
}

/// What [`run`] found.
pub struct ChecksOutcome {
    /// Warnings, in the order: holes, path, gaps.
    pub warnings: Vec<Warning>,
    /// Figures.
    pub summary: ChecksSummary,
    /// Signed distance of every vertex of the plate to the bone (mm; negative inside).
    pub gap_mm: Vec<f64>,
}

/// Index of the first point at arc length ≥ `s`.
fn at_arc(arc: &[f64], s: f64) -> usize {
    arc.partition_point(|&x| x < s).min(arc.len() - 1)
}

/// Radius of the circle through three points (∞ for collinear ones).
fn circumradius(a: &Point3, b: &Point3, c: &Point3) -> f64 {
    let (ab, bc, ca) = ((b - a).norm(), (c - b).norm(), (a - c).norm());
    let area2 = (b - a).cross(&(c - a)).norm();
    if area2 <= f64::MIN_POSITIVE {
        f64::INFINITY
    } else {
        ab * bc * ca / (2.0 * area2)
    }
}

fn stats(v: impl Iterator<Item = f64>) -> GapStats {
    let (mut lo, mut hi, mut sum, mut n) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0usize);
    for x in v {
        lo = lo.min(x);
        hi = hi.max(x);
        sum += x;
        n += 1;
    }
    if n == 0 {
        GapStats::default()
    } else {
        GapStats { min_mm: lo, max_mm: hi, mean_mm: sum / n as f64, vertices: n }
    }
}

/// Runs every check on a designed plate.
#[allow(clippy::too_many_arguments)]
pub fn run(
    bone: &Bone,
    plate: &TriMesh,
    path: &[Point3],
    frames: &[Frame],
    half_widths: &[f64],
    holes: &[HoleReport],
    params: &PlateParams,
    opts: &ChecksOptions,
) -> ChecksOutcome {
    let mut warnings = Vec::new();
    let mut summary = ChecksSummary::default();
    let arc = arc_lengths(path);
    let length = *arc.last().unwrap_or(&0.0);

    // Holes: material to the plate's edge, and spacing.
    for h in holes {
        let i = at_arc(&arc, h.arc_mm);
        let edge = half_widths[i] - h.diameter_mm / 2.0;
        let head = half_widths[i] - h.head_diameter_mm / 2.0;
        summary.min_hole_edge_mm = Some(summary.min_hole_edge_mm.map_or(edge, |m: f64| m.min(edge)));
        if edge < opts.min_hole_edge_mm {
            warnings.push(Warning {
                kind: "hole_edge",
                message: format!(
                    "hole {}: {:.2} mm of plate beside the shaft (limit {:.2} mm)",
                    h.index, edge, opts.min_hole_edge_mm
                ),
                location: h.centre,
                arc_mm: Some(h.arc_mm),
                hole: Some(h.index),
            });
        } else if head < opts.min_head_edge_mm {
            warnings.push(Warning {
                kind: "head_edge",
                message: format!(
                    "hole {}: {:.2} mm of plate beside the countersink (limit {:.2} mm)",
                    h.index, head, opts.min_head_edge_mm
                ),
                location: h.centre,
                arc_mm: Some(h.arc_mm),
                hole: Some(h.index),
            });
        }
    }
    for h in holes.iter().filter(|h| h.tilt_deg > opts.max_hole_tilt_deg) {
        warnings.push(Warning {
            kind: "hole_tilt",
            message: format!(
                "hole {}: its axis (the bone normal) is {:.1}° off the plate's normal (limit {:.1}°)",
                h.index, h.tilt_deg, opts.max_hole_tilt_deg
            ),
            location: h.centre,
            arc_mm: Some(h.arc_mm),
            hole: Some(h.index),
        });
    }
    for w in holes.windows(2) {
        let d = (w[1].centre - w[0].centre).norm();
        summary.min_hole_spacing_mm = Some(summary.min_hole_spacing_mm.map_or(d, |m: f64| m.min(d)));
        if d < params.boss_diameter_mm {
            warnings.push(Warning {
                kind: "hole_spacing",
                message: format!(
                    "holes {} and {} are {:.2} mm apart, less than the boss diameter {:.2} mm: their bosses merge",
                    w[0].index, w[1].index, d, params.boss_diameter_mm
                ),
                location: Point3::from((w[0].centre.coords + w[1].centre.coords) / 2.0),
                arc_mm: Some((w[0].arc_mm + w[1].arc_mm) / 2.0),
                hole: Some(w[1].index),
            });
        }
    }

    // Bend radius of the centre line, over a window of ±bend_window_mm.
    let min_r = opts.min_bend_radius_mm.unwrap_or(3.0 * params.thickness_mm);
    let win = opts.bend_window_mm;
    let mut worst_r: Option<(f64, f64)> = None;
    for (i, &s) in arc.iter().enumerate() {
        if s < win || s > length - win {
            continue;
        }
        let (a, c) = (at_arc(&arc, s - win), at_arc(&arc, s + win));
        let r = circumradius(&path[a], &path[i], &path[c]);
        if worst_r.is_none_or(|(wr, _)| r < wr) {
            worst_r = Some((r, s));
        }
    }
    summary.min_bend_radius_mm = worst_r.filter(|(r, _)| r.is_finite());
    if let Some((r, s)) = summary.min_bend_radius_mm {
        if r < min_r {
            warnings.push(Warning {
                kind: "bend_radius",
                message: format!("bend radius {r:.1} mm at {s:.1} mm along the plate (limit {min_r:.1} mm)"),
                location: path[at_arc(&arc, s)],
                arc_mm: Some(s),
                hole: None,
            });
        }
    }

    // Twist: rotation of the width direction about the tangent between consecutive sections.
    let mut worst_t: Option<(f64, f64)> = None;
    for i in 1..frames.len() {
        let ds = arc[i] - arc[i - 1];
        if ds <= 0.0 {
            continue;
        }
        let t = frames[i].tangent;
        // Carry the previous width direction into this section's normal plane, then measure the angle.
        let prev = frames[i - 1].width_dir - t * frames[i - 1].width_dir.dot(&t);
        if prev.norm() <= f64::MIN_POSITIVE {
            continue;
        }
        let prev = prev.normalize();
        let ang = prev.cross(&frames[i].width_dir).dot(&t).atan2(prev.dot(&frames[i].width_dir)).to_degrees();
        let rate = ang.abs() / ds;
        if worst_t.is_none_or(|(w, _)| rate > w) {
            worst_t = Some((rate, arc[i]));
        }
    }
    summary.max_twist_deg_per_mm = worst_t;
    if let Some((rate, s)) = worst_t {
        if rate > opts.max_twist_deg_per_mm {
            warnings.push(Warning {
                kind: "twist",
                message: format!(
                    "twist {rate:.2}°/mm at {s:.1} mm along the plate (limit {:.2}°/mm)",
                    opts.max_twist_deg_per_mm
                ),
                location: path[at_arc(&arc, s)],
                arc_mm: Some(s),
                hole: None,
            });
        }
    }

    // Self-contact: parts of the plate far apart along it but close in space.
    let wmax = half_widths.iter().copied().fold(0.0, f64::max);
    let reach = 2.0 * wmax + params.thickness_mm;
    let mut min_self: Option<(f64, usize)> = None;
    for i in 0..path.len() {
        for j in (i + 1)..path.len() {
            if arc[j] - arc[i] <= 2.0 * reach {
                continue;
            }
            let d = (path[j] - path[i]).norm();
            if min_self.is_none_or(|(m, _)| d < m) {
                min_self = Some((d, i));
            }
        }
    }
    summary.min_self_distance_mm = min_self.map(|m| m.0);
    if let Some((d, i)) = min_self {
        if d < reach {
            warnings.push(Warning {
                kind: "self_contact",
                message: format!("the plate comes within {d:.2} mm of itself at {:.1} mm along it", arc[i]),
                location: path[i],
                arc_mm: Some(arc[i]),
                hole: None,
            });
        }
    }

    // Gap map: signed distance of every plate vertex to the bone.
    let pts = plate.positions();
    let hits = bone.bvh().closest_points(pts);
    let vn = plate.vertex_normals();
    let mut gap = vec![0.0; pts.len()];
    let mut inner = vec![false; pts.len()];
    for (k, p) in pts.iter().enumerate() {
        if let Some(h) = hits[k] {
            let d = p - h.point;
            let bn = bone.normal_of(&h);
            gap[k] = if d.dot(&bn) >= 0.0 { d.norm() } else { -d.norm() };
            inner[k] = vn[k].dot(&bn) < -0.5;
        }
    }
    summary.all_vertices_gap = stats(gap.iter().copied());
    summary.inner_face_gap = stats(gap.iter().zip(&inner).filter(|(_, &i)| i).map(|(g, _)| *g));
    let worst_in = gap.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1));
    if let Some((k, &g)) = worst_in {
        if g < -opts.max_penetration_mm {
            warnings.push(Warning {
                kind: "penetration",
                message: format!(
                    "the plate lies {:.2} mm inside the bone (limit {:.2} mm)",
                    -g, opts.max_penetration_mm
                ),
                location: pts[k],
                arc_mm: None,
                hole: None,
            });
        }
    }
    let worst_gap =
        gap.iter().zip(&inner).enumerate().filter(|(_, (_, &i))| i).max_by(|a, b| a.1 .0.total_cmp(b.1 .0));
    if let Some((k, (&g, _))) = worst_gap {
        if g > opts.max_gap_mm {
            warnings.push(Warning {
                kind: "gap",
                message: format!(
                    "the plate's inner face stands {g:.2} mm off the bone (limit {:.2} mm)",
                    opts.max_gap_mm
                ),
                location: pts[k],
                arc_mm: None,
                hole: None,
            });
        }
    }
    ChecksOutcome { warnings, summary, gap_mm: gap }
}
