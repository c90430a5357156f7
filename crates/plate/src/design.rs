//! The plate designer's pipeline: the paper's steps in order, each a tested function of its own module.
//!
//! picks → [`snap`](crate::snap) onto the bone → cubic-spline interpolation (q points per interval) →
//! cubic smoothing spline against ns = 1..n (MATLAB `csaps` semantics, `jawcad-spline`) → uniform
//! resampling at `section_spacing_mm` → C2 paired with C1 by least distance ([`pairing`](crate::pairing)) →
//! swept frames ([`frame`](crate::frame)) → half-widths with bosses and rounded ends
//! ([`width`](crate::width), Eqs. 14–15) → seated or centred offsets → separating-axis removal of
//! crossing rectangles ([`sat`](crate::sat), Eqs. 16–24) → closed swept surface ([`sweep`](crate::sweep))
//! → countersunk cutters along the bone normal at each hole ([`cutter`](crate::cutter)) → one batched
//! boolean difference (`jawcad_mesh::boolean`) → manufacturability checks ([`checks`](crate::checks)).
//!
//! Where this differs from the paper, and why:
//! * sections are placed at uniform arc length along the smoothed C1 (the paper puts one at every smoothed
//!   point, whose spacing follows the picks), so that triangles keep a bounded aspect ratio;
//! * the end holes (the paper's h₁ and hₙ) are centred D/2 inside the ends of C1, so that the rounded ends
//!   finish where the surgeon's curve ends instead of overhanging it; an end hole is not added where a picked
//!   hole already lies within D of it;
//! * `seated` placement (the default) lifts each section so that its inner face clears the bone by
//!   `clearance_mm`; the paper's `centered` placement (the rectangle centred on C1, half buried) stays
//!   available.
//!
//! Frame: every coordinate is in the bone mesh's frame (mm).

use crate::case::{Placement, PlateParams};
use crate::checks::{self, ChecksOptions, Warning};
use crate::cutter::{countersunk_cutter, hole_on_plate, CutterSpec};
use crate::frame::{frames_from_guide, frames_from_normals, Frame};
use crate::pairing::pair_by_least_distance;
use crate::sat::{remove_intersecting, SatOptions};
use crate::snap::{angle_weighted_vertex_normals, snap_to_surface};
use crate::sweep::{section_rectangles, segments_for_edge, sweep_plate, SweepOptions};
use crate::width::{arc_lengths, half_widths, EndShape};
use crate::PlateError;
use jawcad_core::tol;
use jawcad_core::{Isometry3, Point3, UnitQuaternion, Vector3};
use jawcad_mesh::boolean::{difference_all, BooleanError, BooleanOptions, Operand};
use jawcad_mesh::bvh::{Bvh, ClosestHit};
use jawcad_mesh::TriMesh;
use jawcad_spline::{
    interpolate_polyline_with, resample_polyline, smooth_polyline, InterpolateOptions, Resample,
    SmoothOptions,
};
use nalgebra::Translation3;
use serde::Serialize;
use std::time::Instant;

/// The bone and the derived data every design on it reuses (the BVH): build once, design many times
/// (the interactive tier; the web app re-designs on every drag).
pub struct Bone {
    mesh: TriMesh,
    bvh: Bvh,
    /// Angle-weighted vertex normals (unit), for smooth normals anywhere on the surface.
    vertex_normals: Vec<Vector3>,
}

impl Bone {
    /// Builds the BVH of a bone mesh (mm, the mesh's own frame).
    pub fn new(mesh: TriMesh) -> Result<Bone, PlateError> {
        if mesh.n_triangles() == 0 {
            return Err(PlateError::Geometry {
                stage: "bone",
                problem: "the bone mesh has no triangles".into(),
            });
        }
        let bvh = Bvh::build(&mesh);
        let vertex_normals = angle_weighted_vertex_normals(&mesh);
        Ok(Bone { mesh, bvh, vertex_normals })
    }

    /// The part of a bone mesh near the picks: every triangle that comes within `margin_mm` of one of
    /// the `polylines` (C1, C2; a hole is a one-point polyline). A plate designed from these picks is
    /// identical on this part and on the whole bone as long as `margin_mm` exceeds every distance the
    /// design measures from the bone (the plate reaches D/2 past C1 and lies within a few millimetres
    /// of the surface; the CLI uses [`BONE_MARGIN_MM`], and a test compares with the whole bone), and
    /// indexing it is several times faster than indexing the whole mandible.
    pub fn around(mesh: &TriMesh, polylines: &[&[Point3]], margin_mm: f64) -> Result<Bone, PlateError> {
        use rayon::prelude::*;
        let segs: Vec<(Point3, Point3)> = polylines
            .iter()
            .flat_map(|l| {
                let l: Vec<Point3> =
                    l.iter().copied().filter(|p| p.coords.iter().all(|c| c.is_finite())).collect();
                if l.len() == 1 {
                    vec![(l[0], l[0])]
                } else {
                    l.windows(2).map(|w| (w[0], w[1])).collect()
                }
            })
            .collect();
        if segs.is_empty() {
            return Bone::new(mesh.clone());
        }
        // Each segment's box grown by the margin rejects most triangles with six comparisons.
        let boxes: Vec<(Point3, Point3)> = segs
            .iter()
            .map(|(p, q)| {
                let m = Vector3::repeat(margin_mm);
                (p.inf(q) - m, p.sup(q) + m)
            })
            .collect();
        let pos = mesh.positions();
        let keep: Vec<bool> = mesh
            .triangles()
            .par_iter()
            .map(|t| {
                let (a, b, c) = (pos[t[0] as usize], pos[t[1] as usize], pos[t[2] as usize]);
                let (tlo, thi) = (a.inf(&b).inf(&c), a.sup(&b).sup(&c));
                let g = Point3::from((a.coords + b.coords + c.coords) / 3.0);
                let r = (a - g).norm().max((b - g).norm()).max((c - g).norm());
                let lim = (margin_mm + r) * (margin_mm + r);
                segs.iter().zip(&boxes).any(|((p, q), (lo, hi))| {
                    if (0..3).any(|k| thi[k] < lo[k] || tlo[k] > hi[k]) {
                        return false;
                    }
                    let d = q - p;
                    let l2 = d.norm_squared();
                    let t = if l2 > 0.0 { ((g - p).dot(&d) / l2).clamp(0.0, 1.0) } else { 0.0 };
                    (g - (p + d * t)).norm_squared() <= lim
                })
            })
            .collect();
        let mut part = mesh.clone();
        part.retain_triangles(&keep);
        part.remove_unreferenced_vertices();
        if part.n_triangles() == 0 {
            return Err(PlateError::Points {
                list: "c1".into(),
                problem: format!("no part of the bone lies within {margin_mm} mm of the picks: are they in the bone mesh's frame?"),
            });
        }
        Bone::new(part)
    }

    /// The smooth outward unit normal of the bone under each point (at its closest surface point): the
    /// angle-weighted vertex normals interpolated by the closest point's barycentric coordinates, as
    /// [`crate::snap::snap_to_surface`] gives them; the face normal where that sum vanishes.
    pub fn normals_at(&self, points: &[Point3]) -> Vec<Vector3> {
        let hits = self.bvh.closest_points(points);
        hits.iter().map(|h| h.as_ref().map_or_else(Vector3::zeros, |h| self.normal_of(h))).collect()
    }

    /// The smooth normal at a closest-point hit.
    pub fn normal_of(&self, h: &ClosestHit) -> Vector3 {
        let tri = self.mesh.triangles()[h.triangle as usize];
        let mut n = Vector3::zeros();
        for (v, b) in tri.iter().zip(&h.barycentric) {
            n += self.vertex_normals[*v as usize] * *b;
        }
        let l = n.norm();
        if l > 0.0 {
            return n / l;
        }
        let f = self.mesh.face_normal_scaled(h.triangle as usize);
        let lf = f.norm();
        if lf > 0.0 {
            f / lf
        } else {
            Vector3::zeros()
        }
    }

    /// The bone mesh.
    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }

    /// Its BVH.
    pub fn bvh(&self) -> &Bvh {
        &self.bvh
    }
}

/// The points a surgeon picked, in the bone mesh's frame (mm).
#[derive(Clone, Debug, Default, Serialize)]
pub struct Picks {
    /// The sweep path C1, in order along the plate.
    pub c1: Vec<Point3>,
    /// The guide curve C2; `None` tilts the plate by the bone normal along C1 (C2-free mode).
    pub c2: Option<Vec<Point3>>,
    /// Screw-hole positions (projected onto C1: the paper puts holes on the plate's centre line).
    pub holes: Vec<Point3>,
}

/// One screw hole of the designed plate.
#[derive(Clone, Debug, Serialize)]
pub struct HoleReport {
    /// 1-based, in order along C1.
    pub index: usize,
    /// `picked` (with its 1-based number in the case file) or `end`.
    pub origin: String,
    /// The pick's number in the case file (1-based); `None` for an end hole.
    pub pick: Option<usize>,
    /// Centre of the hole on the plate's outer face (mm).
    pub centre: Point3,
    /// Unit axis, out of the bone (the bone normal at the hole).
    pub axis: Vector3,
    /// Arc length along C1 from its start (mm).
    pub arc_mm: f64,
    /// Distance from the pick to the centre line (mm); `None` for an end hole.
    pub pick_offset_mm: Option<f64>,
    /// Angle between the hole's axis (the bone normal) and the plate's normal there (degrees): a
    /// screw driven at this angle to the plate.
    pub tilt_deg: f64,
    /// Shaft diameter (mm).
    pub diameter_mm: f64,
    /// Countersink head diameter (mm).
    pub head_diameter_mm: f64,
}

/// Figures of one design (the JSON report adds provenance and file facts).
#[derive(Clone, Debug, Serialize)]
pub struct DesignSummary {
    /// Smoothing parameter p used for C1 (csaps's own choice when none was given).
    pub c1_smoothing: f64,
    /// Smoothing parameter p used for C2; `None` in C2-free mode.
    pub c2_smoothing: Option<f64>,
    /// Distances of the picks from the bone surface before snapping (mm): C1, C2, holes.
    pub snap_distance_max_mm: [f64; 3],
    /// Length of the plate's centre line (mm).
    pub plate_length_mm: f64,
    /// Number of swept sections.
    pub sections: usize,
    /// Sections removed by the separating-axis test, in removal order (0-based section numbers).
    pub removed_rectangles: Vec<usize>,
    /// Rectangle pairs the separating-axis test examined.
    pub rectangle_pairs_tested: usize,
    /// Triangles of the plate before the holes were cut.
    pub triangles_before_holes: usize,
    /// Holes, in order along C1.
    pub holes: Vec<HoleReport>,
    /// Times the boolean was run again with a cutter turned about its axis (a degenerate configuration
    /// or a seam sliver), usually 0.
    pub boolean_retries: usize,
    /// Manufacturability warnings, each with its location.
    pub warnings: Vec<Warning>,
    /// Figures of the checks (bend radius, twist, gaps).
    pub checks: checks::ChecksSummary,
    /// Wall time of each step (ms), in order.
    pub timings_ms: Vec<(String, f64)>,
}

/// A designed plate.
pub struct PlateDesign {
    /// The plate: closed, manifold, outward.
    pub mesh: TriMesh,
    /// The smoothed, resampled centre line C1 (mm).
    pub centre_line: Vec<Point3>,
    /// The frame of every section.
    pub frames: Vec<Frame>,
    /// Signed plate-to-bone distance at every vertex of `mesh` (mm; negative inside the bone).
    pub gap_mm: Vec<f64>,
    /// Figures for the report.
    pub summary: DesignSummary,
}

struct Timer {
    t: Instant,
    steps: Vec<(String, f64)>,
}

impl Timer {
    fn lap(&mut self, name: &str) {
        let now = Instant::now();
        self.steps.push((name.to_string(), (now - self.t).as_secs_f64() * 1e3));
        self.t = now;
    }
}

/// The smoothed curve of one pick list: interpolation with q points per interval, then csaps smoothing.
fn smooth_curve(
    points: &[Point3],
    params: &PlateParams,
    list: &str,
) -> Result<(Vec<Point3>, f64), PlateError> {
    let err =
        |e: jawcad_spline::SplineError| PlateError::Points { list: list.to_string(), problem: e.to_string() };
    let par = params.parametrisation;
    let dense = interpolate_polyline_with(
        points,
        &InterpolateOptions { per_interval: params.points_per_interval, parametrisation: par },
    )
    .map_err(err)?;
    let opts = SmoothOptions { smooth: params.smoothing, parametrisation: par, ..Default::default() };
    let s = smooth_polyline(&dense, &opts).map_err(err)?;
    Ok((s.points, s.smooth))
}

/// Closest point of a polyline to `q`: (arc length, point).
fn project_on_polyline(path: &[Point3], arc: &[f64], q: &Point3) -> (f64, Point3) {
    let mut best = (f64::INFINITY, 0.0, path[0]);
    for i in 0..path.len().saturating_sub(1) {
        let (a, b) = (path[i], path[i + 1]);
        let ab = b - a;
        let l2 = ab.norm_squared();
        let t = if l2 > 0.0 { ((q - a).dot(&ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
        let p = a + ab * t;
        let d2 = (q - p).norm_squared();
        if d2 < best.0 {
            best = (d2, arc[i] + t * (arc[i + 1] - arc[i]), p);
        }
    }
    (best.1, best.2)
}

/// Extends a curve on the bone past its ends by `before` and `after` mm: a walk in steps of at most
/// `step` mm that starts along the end tangent and follows the bone surface up and down (each step is
/// put back at the end point's height above the bone, keeping only its component in the plane of the
/// end tangent and the bone normal, so the walk bends with the surface but never turns sideways), so
/// that the plate's ends lie on the bone as the rest of it does instead of leaving it along a tangent.
fn extend_on_bone(bone: &Bone, p: &[Point3], before: f64, after: f64, step: f64) -> Vec<Point3> {
    let n = p.len();
    if n < 2 {
        return p.to_vec();
    }
    let walk = |from: Point3, towards: Point3, length: f64| -> Vec<Point3> {
        let mut out = Vec::new();
        if length <= 0.0 {
            return out;
        }
        let Some(h0) = bone.bvh.closest_point(&from) else { return out };
        let n0 = bone.normal_of(&h0);
        let height = (from - h0.point).dot(&n0);
        let mut dir = from - towards;
        if dir.norm() <= 0.0 {
            return out;
        }
        dir = dir.normalize();
        // The sideways direction, which the walk must not take.
        let side = dir.cross(&n0);
        let side = if side.norm() > 1e-9 { side.normalize() } else { Vector3::zeros() };
        let (mut at, mut left) = (from, length);
        let steps = (length / step).ceil().max(1.0);
        let ds = length / steps;
        while left > 1e-12 {
            let q = at + dir * ds;
            let next = match bone.bvh.closest_point(&q) {
                Some(h) => {
                    let on = h.point + bone.normal_of(&h) * height;
                    let d = on - at;
                    let d = d - side * d.dot(&side);
                    if d.norm() > 0.0 {
                        at + d.normalize() * ds
                    } else {
                        q
                    }
                }
                None => q,
            };
            dir = (next - at).normalize();
            out.push(next);
            at = next;
            left -= ds;
        }
        out
    };
    let mut head = walk(p[0], p[1], before);
    head.reverse();
    let tail = walk(p[n - 1], p[n - 2], after);
    let mut out = head;
    out.extend_from_slice(p);
    out.extend(tail);
    out
}

/// Point of the polyline at arc length `s`.
fn point_at_arc(path: &[Point3], arc: &[f64], s: f64) -> Point3 {
    let i = match arc.binary_search_by(|x| x.total_cmp(&s)) {
        Ok(i) => return path[i],
        Err(i) => i.clamp(1, path.len() - 1),
    };
    let (s0, s1) = (arc[i - 1], arc[i]);
    let t = if s1 > s0 { ((s - s0) / (s1 - s0)).clamp(0.0, 1.0) } else { 0.0 };
    path[i - 1] + (path[i] - path[i - 1]) * t
}

/// Designs a plate on `bone` from `picks` with `params`.
pub fn design_plate(bone: &Bone, picks: &Picks, params: &PlateParams) -> Result<PlateDesign, PlateError> {
    let mut tm = Timer { t: Instant::now(), steps: Vec::new() };
    if picks.c1.len() < 2 {
        return Err(PlateError::Points {
            list: "c1".into(),
            problem: format!("{} points; at least 2 are needed", picks.c1.len()),
        });
    }
    if let Some(c2) = &picks.c2 {
        if c2.len() < 2 {
            return Err(PlateError::Points {
                list: "c2".into(),
                problem: format!("{} points; at least 2 are needed", c2.len()),
            });
        }
    }
    // 1. Snap the picks onto the bone.
    let s1 = snap_to_surface(&bone.mesh, &bone.bvh, &picks.c1);
    let s2 = picks.c2.as_ref().map(|c2| snap_to_surface(&bone.mesh, &bone.bvh, c2));
    let sh = snap_to_surface(&bone.mesh, &bone.bvh, &picks.holes);
    let maxd = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    let snap_max =
        [maxd(&s1.distances_mm), s2.as_ref().map_or(0.0, |s| maxd(&s.distances_mm)), maxd(&sh.distances_mm)];
    tm.lap("snap");

    // 2–3. Cubic spline through the picks, then the smoothing spline.
    let (c1s, p1) = smooth_curve(&s1.points, params, "c1")?;
    let spacing = params.section_spacing_mm;
    let dboss = params.boss_diameter_mm;

    // Holes on the smoothed C1: picked holes projected onto it (the paper puts every hole on the
    // centre line, H ⊂ C1), and the paper's end holes h₁, hₙ at the two ends of C1 unless a picked hole
    // already lies within D/2 of that end.
    let arc_s = arc_lengths(&c1s);
    let len_s = *arc_s.last().unwrap_or(&0.0);
    if len_s <= spacing {
        return Err(PlateError::Points {
            list: "c1".into(),
            problem: format!("the smoothed curve is {len_s:.3} mm long, no longer than one section spacing"),
        });
    }
    let mut holes: Vec<(f64, Option<usize>, Option<f64>)> = Vec::new(); // (arc on c1s, pick, offset)
    for (i, h) in sh.points.iter().enumerate() {
        let (s, p) = project_on_polyline(&c1s, &arc_s, h);
        holes.push((s, Some(i + 1), Some((h - p).norm())));
    }
    if params.end_holes {
        for s_end in [0.0, len_s] {
            if !holes.iter().any(|h| (h.0 - s_end).abs() < dboss / 2.0) {
                holes.push((s_end, None, None));
            }
        }
    }
    holes.sort_by(|a, b| a.0.total_cmp(&b.0));
    // The plate reaches D/2 past the outermost holes: extend C1 straight along its end tangents where a
    // hole's disc would overhang an end.
    let ext0 = holes.first().map_or(0.0, |h| (dboss / 2.0 - h.0).max(0.0));
    let ext1 = holes.last().map_or(0.0, |h| (h.0 + dboss / 2.0 - len_s).max(0.0));
    let c1x = extend_on_bone(bone, &c1s, ext0, ext1, spacing);
    for h in &mut holes {
        h.0 += ext0;
    }
    let path = resample_polyline(&c1x, Resample::StepMm(spacing))
        .map_err(|e| PlateError::Points { list: "c1".into(), problem: e.to_string() })?;
    if path.len() < 3 {
        return Err(PlateError::Points {
            list: "c1".into(),
            problem: "the smoothed curve is shorter than three sections".into(),
        });
    }
    let arc = arc_lengths(&path);
    let length = *arc.last().unwrap_or(&0.0);
    let (c2s, p2) = match &s2 {
        Some(s2) => {
            let (c, p) = smooth_curve(&s2.points, params, "c2")?;
            // Extend C2 as C1 (with room to spare) so that the extended sections still pair with it.
            (Some(extend_on_bone(bone, &c, ext0 + dboss, ext1 + dboss, spacing)), Some(p))
        }
        None => (None, None),
    };
    tm.lap("splines");

    // 4–5. Pair C2 with C1 and build the frames.
    let normals = bone.normals_at(&path);
    let frames = match &c2s {
        Some(c2) => frames_from_guide(&path, &pair_by_least_distance(&path, c2))?,
        None => frames_from_normals(&path, &normals)?,
    };
    // Which side of the sections faces away from the bone: ±1 along thickness_dir, one sign for the
    // whole plate (a per-section sign could flip between neighbours and fold the plate).
    let side: f64 = frames.iter().zip(&normals).map(|(f, n)| f.thickness_dir.dot(n)).sum();
    let out = if side < 0.0 { -1.0 } else { 1.0 };
    tm.lap("frames");

    // 6. Half-widths: bosses around the holes, rounded disc ends (Eqs. 14–15, Fig. 6).
    let hole_centres_line: Vec<Point3> = holes.iter().map(|h| point_at_arc(&path, &arc, h.0)).collect();
    let tip = (0.1 * params.width_mm).max(2.0 * tol::MIN_OUTPUT_EDGE_MM);
    let hw = half_widths(
        &path,
        &hole_centres_line,
        params.width_mm / 2.0,
        dboss,
        EndShape::Rounded { tip_half_width_mm: tip },
    );
    tm.lap("holes");

    // 7. Offsets: centred (paper) or seated on the bone.
    let t = params.thickness_mm;
    let offsets: Vec<f64> = match params.placement {
        Placement::Centered => vec![0.0; path.len()],
        Placement::Seated => seat_offsets(bone, &frames, &hw, out, t, params.clearance_mm),
    };
    tm.lap("seat");

    // 8. Separating-axis removal of crossing rectangles.
    let rects = section_rectangles(&frames, &hw, t, &offsets);
    let sat = remove_intersecting(&rects, &SatOptions::default());
    tm.lap("sat");

    // 9. The closed swept surface.
    // Ring edges about 1.6 section spacings long: near-square side quads, about 20 k triangles for a
    // 10-hole, 80 mm plate at the default 0.25 mm spacing.
    let (width_segments, thickness_segments) =
        segments_for_edge(params.width_mm, t, RING_EDGE_PER_SPACING * spacing);
    let sweep_opts =
        SweepOptions { thickness_mm: t, width_segments, thickness_segments, offset_mm: offsets.clone() };
    let plate = sweep_plate(&frames, &hw, &sat.kept, &sweep_opts)?;
    let tris_before = plate.n_triangles();
    tm.lap("sweep");

    // 10. Countersunk cutters along the bone normal at each hole; one batched boolean.
    let cs = &params.countersink;
    let mut cutters = Vec::with_capacity(holes.len());
    let mut hole_reports = Vec::with_capacity(holes.len());
    for (k, (s, pick, off)) in holes.iter().enumerate() {
        let centre_line = hole_centres_line[k];
        let n = bone.normals_at(&[centre_line])[0];
        let i = nearest_section(&arc, *s);
        // The hole's axis is the bone normal at the hole, turned to leave through the outer face.
        let outer = frames[i].thickness_dir * out;
        let axis = if n.norm() > 0.0 {
            if n.dot(&outer) >= 0.0 {
                n
            } else {
                -n
            }
        } else {
            outer
        };
        let place = hole_on_plate(&frames, &offsets, t, centre_line, axis)
            .map_err(|e| PlateError::Hole { hole: k + 1, problem: e.to_string() })?;
        let spec = CutterSpec {
            shaft_diameter_mm: cs.shaft_diameter_mm,
            head_diameter_mm: cs.head_diameter_mm,
            head_height_mm: cs.head_height_mm,
            head_angle_deg: cs.head_angle_deg,
            length_mm: t + CUTTER_MARGIN_MM + (offsets[i].abs() - t / 2.0).max(0.0),
            top_extension_mm: CUTTER_MARGIN_MM,
            segments: CUTTER_SEGMENTS,
        };
        let cut = countersunk_cutter(&spec, place.top_centre, place.axis)
            .map_err(|e| PlateError::Hole { hole: k + 1, problem: e.to_string() })?;
        cutters.push(cut);
        hole_reports.push(HoleReport {
            index: k + 1,
            origin: if pick.is_some() { "picked".into() } else { "end".into() },
            pick: *pick,
            centre: place.top_centre,
            axis: place.axis,
            tilt_deg: place.axis.dot(&outer).clamp(-1.0, 1.0).acos().to_degrees(),
            arc_mm: *s,
            pick_offset_mm: *off,
            diameter_mm: cs.shaft_diameter_mm,
            head_diameter_mm: cs.head_diameter_mm,
        });
    }
    tm.lap("cutters");
    let (mesh, boolean_retries) =
        if cutters.is_empty() { (plate, 0) } else { cut_holes(&plate, &mut cutters, &hole_reports)? };
    tm.lap("boolean");

    // 11. Manufacturability checks and the gap map.
    let chk = checks::run(bone, &mesh, &path, &frames, &hw, &hole_reports, params, &ChecksOptions::default());
    tm.lap("checks");

    let summary = DesignSummary {
        c1_smoothing: p1,
        c2_smoothing: p2,
        snap_distance_max_mm: snap_max,
        plate_length_mm: length,
        sections: path.len(),
        removed_rectangles: sat.removed.clone(),
        rectangle_pairs_tested: sat.pairs_tested,
        triangles_before_holes: tris_before,
        holes: hole_reports,
        boolean_retries,
        warnings: chk.warnings,
        checks: chk.summary,
        timings_ms: tm.steps,
    };
    Ok(PlateDesign { mesh, centre_line: path, frames, gap_mm: chk.gap_mm, summary })
}

/// How far around the picks the CLI indexes the bone (mm): see [`Bone::around`].
pub const BONE_MARGIN_MM: f64 = 12.0;

/// Vertices per circle of a cutter.
const CUTTER_SEGMENTS: usize = 48;
/// How far a cutter reaches past the plate's faces (mm), so the boolean never meets coplanar faces.
const CUTTER_MARGIN_MM: f64 = 0.5;
/// Ring edge length of the sweep, in section spacings.
const RING_EDGE_PER_SPACING: f64 = 1.6;
/// How often a hole whose cutter meets the plate in a degenerate configuration is retried, each time
/// with the cutter turned about its own axis by a further fraction of a segment (which moves no
/// dimension of the hole).
const DEGENERATE_RETRIES: usize = 8;
/// (√5 − 1)/2: the fraction of a cutter segment each retry turns the cutter by.
const GOLDEN_FRACTION: f64 = 0.618_033_988_749_895;

/// The batched boolean `plate − ∪ cutters`. A degenerate configuration (the exact predicates found a
/// cutter vertex exactly on a plate face, or coplanar faces), or a seam sliver under the 1° / 1 µm rule
/// that the boolean's clean-up could not remove, is resolved by turning that cutter about its own axis
/// by a fraction of a segment and cutting again (no dimension of the hole changes); any other failure
/// names the hole.
fn cut_holes(
    plate: &TriMesh,
    cutters: &mut [TriMesh],
    holes: &[HoleReport],
) -> Result<(TriMesh, usize), PlateError> {
    let opts = BooleanOptions::default();
    let mut tries = 0;
    loop {
        let turn: Vec<usize> = match difference_all(plate, cutters, &opts) {
            Ok(r) => {
                // Seam slivers the clean-up could not remove (about 1 % of cutter placements): turn those
                // holes' cutters and cut again, as for a degenerate configuration.
                let bad = holes_with_slivers(&r.mesh, holes, &opts);
                if bad.is_empty() || tries >= DEGENERATE_RETRIES {
                    return Ok((r.mesh, tries));
                }
                bad
            }
            Err(BooleanError::Degenerate { operand: Operand::Tool(i), .. })
                if tries < DEGENERATE_RETRIES && i < cutters.len() =>
            {
                vec![i]
            }
            Err(e) => {
                let hole = match &e {
                    BooleanError::Degenerate { operand: Operand::Tool(i), .. }
                    | BooleanError::Inconsistent { operand: Operand::Tool(i), .. }
                    | BooleanError::NotClosed { operand: Operand::Tool(i), .. } => Some(*i),
                    BooleanError::EmptyInput(Operand::Tool(i)) => Some(*i),
                    _ => None,
                };
                return Err(match hole {
                    Some(i) => PlateError::Hole {
                        hole: holes.get(i).map_or(i + 1, |h| h.index),
                        problem: e.to_string(),
                    },
                    None => PlateError::Geometry { stage: "boolean", problem: e.to_string() },
                });
            }
        };
        tries += 1;
        for i in turn {
            let h = &holes[i];
            // Turn by the golden-ratio fraction of a segment: the n-gon repeats every segment, and the
            // phases k·0.618 (mod 1) of successive retries spread as evenly as possible over it.
            let angle = std::f64::consts::TAU / CUTTER_SEGMENTS as f64 * GOLDEN_FRACTION;
            let rot = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(h.axis), angle);
            // Rotation about the axis through the hole's centre: translate, rotate, translate back.
            let iso = Isometry3::from_parts(Translation3::from(h.centre.coords), rot)
                * Isometry3::from_parts(Translation3::from(-h.centre.coords), UnitQuaternion::identity());
            cutters[i].transform(&iso);
        }
    }
}

/// The holes (indices into `holes`, ascending) nearest the triangles of a cut plate that break the
/// quality rule (an angle under `opts.min_angle_deg` or an edge under `opts.min_edge_mm`); empty when
/// every triangle keeps it or there are no holes. Each bad triangle is charged to its nearest hole.
fn holes_with_slivers(mesh: &TriMesh, holes: &[HoleReport], opts: &BooleanOptions) -> Vec<usize> {
    let cos_lim = opts.min_angle_deg.to_radians().cos();
    let mut bad = vec![false; holes.len()];
    for t in 0..mesh.n_triangles() {
        let p = mesh.triangle(t);
        let sliver = (0..3).any(|k| {
            let (a, b, c) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
            let (u, v) = (b - a, c - a);
            let (lu, lv) = (u.norm(), v.norm());
            lu < opts.min_edge_mm || (lu > 0.0 && lv > 0.0 && u.dot(&v) / (lu * lv) > cos_lim)
        });
        if !sliver {
            continue;
        }
        let nearest = holes
            .iter()
            .enumerate()
            .min_by(|x, y| (x.1.centre - p[0]).norm_squared().total_cmp(&(y.1.centre - p[0]).norm_squared()));
        if let Some((i, _)) = nearest {
            bad[i] = true;
        }
    }
    (0..holes.len()).filter(|&i| bad[i]).collect()
}

fn nearest_section(arc: &[f64], s: f64) -> usize {
    match arc.binary_search_by(|x| x.total_cmp(&s)) {
        Ok(i) => i,
        Err(0) => 0,
        Err(i) if i >= arc.len() => arc.len() - 1,
        Err(i) => {
            if s - arc[i - 1] <= arc[i] - s {
                i - 1
            } else {
                i
            }
        }
    }
}

/// Seated placement: per section, the offset along `thickness_dir` that puts the inner face `clearance`
/// outside the bone. The inner face is sampled across its width; each sample's signed distance to the
/// bone (closest point, sign from the bone's normal there) gives how far the section must rise. The
/// offsets are then smoothed with a running maximum over ±2 sections, so the plate does not ripple.
fn seat_offsets(bone: &Bone, frames: &[Frame], hw: &[f64], out: f64, t: f64, clearance: f64) -> Vec<f64> {
    const ACROSS: usize = 9;
    let mut samples = Vec::with_capacity(frames.len() * ACROSS);
    for (f, &w) in frames.iter().zip(hw) {
        for j in 0..ACROSS {
            let u = -w + 2.0 * w * j as f64 / (ACROSS - 1) as f64;
            samples.push(f.origin + f.width_dir * u);
        }
    }
    let hits = bone.bvh.closest_points(&samples);
    let mut rise = vec![0.0f64; frames.len()];
    for (i, f) in frames.iter().enumerate() {
        let outer = f.thickness_dir * out;
        let mut need = f64::NEG_INFINITY;
        for j in 0..ACROSS {
            let k = i * ACROSS + j;
            let Some(h) = hits[k] else { continue };
            // Height of the bone surface above the sample, measured along the outer direction.
            let n = bone.normal_of(&h);
            let d = samples[k] - h.point;
            let signed = if d.dot(&n) >= 0.0 { d.norm() } else { -d.norm() };
            let cos = outer.dot(&n).abs().max(0.2);
            need = need.max((clearance - signed) / cos);
        }
        rise[i] = if need.is_finite() { need } else { clearance };
    }
    let n = rise.len();
    (0..n)
        .map(|i| {
            let lo = i.saturating_sub(2);
            let hi = (i + 2).min(n - 1);
            let r = rise[lo..=hi].iter().copied().fold(f64::NEG_INFINITY, f64::max);
            out * (r + t / 2.0)
        })
        .collect()
}
