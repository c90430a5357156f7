//! Tweed and GNA bases grown onto an arch scan: the plaster paper, §3.3 (blending surface,
//! Eqs. 8–10), §5 (planar floor of the tongue space) and §5.1 (Table 1: the Tweed Original, Tweed
//! Modified and Gnathostatic profiles).
//!
//! # Frame
//! Everything is built in the *crown-up frame* of [`crate::trim`]: the occlusal frame for a lower
//! arch; for an upper one the occlusal frame turned 180° about y. Crowns point to +z, y is posterior,
//! the occlusal plane is `z = 0`, the base lies below. The finished model is returned in the scan's
//! own frame.
//!
//! # The outline (our reading of the paper's Fig. 8, which is missing from the text)
//! The paper gives the angles θ0, θ1, θ2 and the length sL of Table 1 but not the figure that
//! defines them. We read them on the orthodontic convention for Tweed / ABO study-model bases: seen
//! from the occlusal side the base is a convex polygon around the arch, symmetric about the midline,
//! made of
//! * a straight **heel** (posterior border) perpendicular to the midline;
//! * two **side walls** along the buccal segments; **θ1** is the interior angle between the heel and
//!   each side wall (below 90° the walls converge toward the front);
//! * two **anterior facets** from the canine regions forward; **θ0** is the angle between each facet
//!   and the midline (90° would be a straight transverse front). On the upper base the facets meet at
//!   a point on the midline; on the lower base the front is truncated by a transverse line at the
//!   margin and its two corners rounded with arcs of `FrontShape::Rounded::radius_mm`;
//! * two **heel-corner cuts** joining the heel to the side walls; **θ2** is the angle between each
//!   cut and the heel line, and **sL** the length of each cut (mm).
//!
//! Every facet but the heel-corner cuts is the supporting line of the trimmed scan's footprint (its
//! xy projection) moved out by `margin_mm`, so the outline is as small as the angles allow. A
//! heel-corner cut is placed to be sL long, or shorter where that would cut into the margin (the
//! report gives the length built); the lower base's front fillets may come closer to the footprint
//! than the margin. Why sL is the cut's length: once the other facets touch the
//! footprint, the cuts are the only facets whose size is free.
//!
//! **GNA**: the occlusal plane is inclined `occlusal_tilt_deg` (about 12°) to the base: the bottom is
//! a plane turned about the transverse (x) axis; the lower base is deeper at the back, the upper
//! base deeper at the front (the occlusal plane falls anteriorly relative to a base parallel to the
//! Frankfort plane). Tweed bases have a bottom parallel to the occlusal plane.
//!
//! # Heights
//! * the scan is trimmed at `trim.height_mm` (plane `z = h`, [`crate::trim`]);
//! * the blending strip falls from the scan's outer boundary to the base's top rim at
//!   `z = h − blend_drop_mm`;
//! * the side walls go from the rim down `base_height_mm` (the thinnest point of a GNA base), with
//!   the draft `draft_deg` (the bottom outline is larger by `base_height_mm · tan(draft)`).
//!
//! # Where the base joins the scan
//! After the trim, the scan's boundary loops are sorted: the **outer loop** (the largest in the
//! occlusal plane) is where the base joins. It is the cut where the plane crossed the scan and the
//! scan's own open edge where that lies above the plane (an intraoral scan's or a scan-like
//! surface's bottom rim), so a trim height need not lie below the whole scan. Cut loops nested inside
//! it (wholly or partly on the plane: a cut through the palate, say) get a floor; other loops up to
//! `max_hole_mm` across are scan holes, filled (Liepa 2003,
//! [`jawcad_mesh::holefill`], or a centroid fan where Liepa's patch would repeat an edge); a larger
//! one is an error naming its size and height. Self-intersections of the trimmed scan (the shared
//! casts have 64 and 129 intersecting pairs) are removed with their vertex neighbours and the holes
//! refilled, up to `max_repair_rounds` times (`base_repair`).
//!
//! # Floor (tongue space, palate gaps)
//! The outer loop of a lower arch is a horseshoe: there is no data in the tongue space. Every
//! pocket between the outer loop and its convex hull deeper than `pocket_depth_mm` is closed by a
//! floor: the pocket polygon (the loop's stretch plus the hull edge, subdivided to the loop's mean
//! edge length) triangulated by ear clipping in the occlusal plane. Where the pocket's boundary lies
//! on the trim plane (a cast cut through) the floor is planar, at the trim height, and meets the
//! lingual surfaces along the cut, as the paper describes; where it is the scan's own edge above the
//! plane, the floor spans between those edges (the hull edge's points at heights interpolated
//! between its ends), a ruled surface rather than a plane: this is our departure from the paper.
//! Nested cut loops are closed the same way (planar when wholly on the plane).
//!
//! # Blending strip (Eqs. 8–10)
//! Row 0 is the hull ring (the outer loop's convex-hull stretches and the floors' hull edges); the
//! last row lies on the outline, on the rays from the ring's centroid through the ring's vertices
//! (the paper's closest pairs between the two loops, taken along rays so that connectors cannot
//! cross), with the outline's corners zipped in. Rows between are spaced evenly along the rays,
//! about one mean boundary edge apart (at most `max_blend_rows` intervals). The strip's edges are
//! springs (rest length 0: see [`crate::blend`]), both boundary rows are fixed, and the
//! mass-spring-damper system with the paper's defaults is iterated to rest. Nodes move in 3-D; if
//! that rest state folds the strip in the occlusal plane, it is relaxed again with nodes moving
//! along z only (a height field over the annulus between ring and rim, which cannot fold). The
//! strip, the floors and the base are height fields over disjoint regions of the occlusal plane
//! outside the scan's boundary, below the scan where the plane cut it: [`build_base`] verifies the
//! finished model with [`jawcad_mesh::check`] (closed, manifold, outward, exact self-intersection
//! test) before returning it.

use crate::base_geom::{area2, crown_up, P2};
use crate::base_outline::outline;
use crate::base_repair::remove_intersecting;
use crate::base_strip::{hull_ring, nested_floor, strip, walls_and_bottom, Builder};
pub use crate::base_strip::{FloorReport, StripReport};
use crate::blend::MassSpringOptions;
use crate::trim::{trim_local, TrimOptions, TrimReport};
use crate::{ArchFrame, DentalError, Jaw};
use jawcad_core::tol;
use jawcad_mesh::check::{check, CheckOptions, CheckReport};
use jawcad_mesh::holefill::{fill_hole, loop_diameter, HoleFillOptions};
use jawcad_mesh::topology::EdgeTopology;
use jawcad_mesh::TriMesh;
use serde::Serialize;

/// The named base types of the paper's Table 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[non_exhaustive]
pub enum BaseStyle {
    /// Tweed Original.
    TweedOriginal,
    /// Tweed Modified.
    TweedModified,
    /// Gnathostatic (GNA).
    Gna,
    /// Parameters edited by the user.
    Custom,
}

/// The shape of the base's front.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[non_exhaustive]
pub enum FrontShape {
    /// The two anterior facets meet at a point on the midline (upper bases).
    Pointed,
    /// Truncated by a transverse line, its corners rounded with arcs of this radius (mm; lower bases).
    Rounded {
        /// Fillet radius (mm).
        radius_mm: f64,
    },
}

/// A base profile: the paper's Table 1 parameters, editable (see the module docs for their meaning).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BaseProfile {
    /// Which table column it came from.
    pub style: BaseStyle,
    /// The arch it is for.
    pub jaw: Jaw,
    /// Angle between each anterior facet and the midline (degrees).
    pub theta0_deg: f64,
    /// Interior angle between the heel and each side wall (degrees).
    pub theta1_deg: f64,
    /// Angle between each heel-corner cut and the heel (degrees).
    pub theta2_deg: f64,
    /// Length of each heel-corner cut (mm).
    pub sl_mm: f64,
    /// Inclination of the occlusal plane to the base (degrees; 0 for Tweed, about 12 for GNA).
    pub occlusal_tilt_deg: f64,
    /// The front.
    pub front: FrontShape,
}

/// Front of the presets: pointed upper, rounded lower (8 mm fillets).
fn front_for(jaw: Jaw) -> FrontShape {
    match jaw {
        Jaw::Upper => FrontShape::Pointed,
        Jaw::Lower => FrontShape::Rounded { radius_mm: 8.0 },
    }
}

impl BaseProfile {
    /// Tweed Original (Table 1): θ0 60°, θ1 65° upper / 55° lower, θ2 25°, sL 12.5 mm upper (the
    /// middle of 10–15) and 17.5 mm lower (upper + 5).
    pub fn tweed_original(jaw: Jaw) -> Self {
        let (theta1_deg, sl_mm) = match jaw {
            Jaw::Upper => (65.0, 12.5),
            Jaw::Lower => (55.0, 17.5),
        };
        BaseProfile {
            style: BaseStyle::TweedOriginal,
            jaw,
            theta0_deg: 60.0,
            theta1_deg,
            theta2_deg: 25.0,
            sl_mm,
            occlusal_tilt_deg: 0.0,
            front: front_for(jaw),
        }
    }

    /// Tweed Modified (Table 1): θ0 65°, θ1 65°, θ2 25°, sL 12.5 mm (the middle of 10–15).
    pub fn tweed_modified(jaw: Jaw) -> Self {
        BaseProfile {
            style: BaseStyle::TweedModified,
            jaw,
            theta0_deg: 65.0,
            theta1_deg: 65.0,
            theta2_deg: 25.0,
            sl_mm: 12.5,
            occlusal_tilt_deg: 0.0,
            front: front_for(jaw),
        }
    }

    /// Gnathostatic (Table 1): θ0 50°, θ1 70°, θ2 25°, sL 15 mm (the middle of 10–20), occlusal plane
    /// inclined 12° to the base.
    pub fn gna(jaw: Jaw) -> Self {
        BaseProfile {
            style: BaseStyle::Gna,
            jaw,
            theta0_deg: 50.0,
            theta1_deg: 70.0,
            theta2_deg: 25.0,
            sl_mm: 15.0,
            occlusal_tilt_deg: 12.0,
            front: front_for(jaw),
        }
    }

    fn validate(&self) -> Result<(), DentalError> {
        let bad = |name: &'static str, value: f64, reason: &str| {
            Err(DentalError::BadOption { name, value, reason: reason.into() })
        };
        if !(self.theta0_deg > 0.0 && self.theta0_deg <= 90.0) {
            return bad("BaseProfile::theta0_deg", self.theta0_deg, "must lie in (0, 90]");
        }
        if !(self.theta1_deg > 0.0 && self.theta1_deg <= 90.0) {
            return bad("BaseProfile::theta1_deg", self.theta1_deg, "must lie in (0, 90]");
        }
        if self.theta0_deg + self.theta1_deg <= 90.0 {
            return bad(
                "BaseProfile::theta0_deg",
                self.theta0_deg,
                "θ0 + θ1 must exceed 90° (a convex outline)",
            );
        }
        if !(self.theta2_deg > 0.0 && self.theta2_deg < 180.0 - self.theta1_deg) {
            return bad("BaseProfile::theta2_deg", self.theta2_deg, "must lie in (0, 180 − θ1)");
        }
        if !(self.sl_mm.is_finite() && self.sl_mm >= 0.0) {
            return bad("BaseProfile::sl_mm", self.sl_mm, "must be finite and ≥ 0");
        }
        if self.occlusal_tilt_deg.is_nan() || self.occlusal_tilt_deg.abs() >= 45.0 {
            return bad("BaseProfile::occlusal_tilt_deg", self.occlusal_tilt_deg, "must lie in (−45, 45)");
        }
        if let FrontShape::Rounded { radius_mm } = self.front {
            if !(radius_mm.is_finite() && radius_mm >= 0.0) {
                return bad("FrontShape::Rounded::radius_mm", radius_mm, "must be finite and ≥ 0");
            }
        }
        Ok(())
    }
}

/// What to do when the finished model fails the mesh check.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[non_exhaustive]
pub enum InvalidModel {
    /// Return an error naming the problems (the default: a model that cannot be printed is not
    /// returned).
    Refuse,
    /// Return it anyway, with the check in the report (for inspection).
    Return,
}

/// Options of [`build_base`]. Heights are in the crown-up frame (mm; see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BaseOptions {
    /// The profile (its jaw must be the frame's).
    pub profile: BaseProfile,
    /// The trim of the scan (its height is the plane the base joins).
    pub trim: TrimOptions,
    /// Clearance of the outline around the trimmed scan's footprint (mm).
    pub margin_mm: f64,
    /// Drop of the base's top rim below the trim plane (mm).
    pub blend_drop_mm: f64,
    /// Height of the side walls below the rim (mm; the thinnest point of a tilted base).
    pub base_height_mm: f64,
    /// Draft of the walls, outward going down (degrees, 0 = vertical).
    pub draft_deg: f64,
    /// Pockets of the cut outline shallower than this (mm) are bridged by the strip, deeper ones
    /// get a floor.
    pub pocket_depth_mm: f64,
    /// Scan holes above the trim plane up to this diameter are filled (mm).
    pub max_hole_mm: f64,
    /// Most rows of the blending strip.
    pub max_blend_rows: usize,
    /// Rounds of local self-intersection removal on the trimmed scan (see `base_repair`); 0 keeps
    /// the scan as it is.
    pub max_repair_rounds: usize,
    /// The mass-spring-damper system.
    pub mass_spring: MassSpringOptions,
    /// What to do with a model that fails the mesh check.
    pub on_invalid: InvalidModel,
}

impl BaseOptions {
    /// Options for `profile` with the defaults: trimmed 12 mm below the occlusal plane, 3 mm margin,
    /// 2 mm blend drop, 15 mm walls, no draft, pockets deeper than 1 µm floored (the strip starts
    /// from the convex hull of the boundary), holes up to 10 mm
    /// filled, at most 8 strip rows, the paper's mass-spring constants, invalid models refused.
    pub fn new(profile: BaseProfile) -> Self {
        BaseOptions {
            profile,
            trim: TrimOptions::default(),
            margin_mm: 3.0,
            blend_drop_mm: 2.0,
            base_height_mm: 15.0,
            draft_deg: 0.0,
            pocket_depth_mm: tol::MIN_OUTPUT_EDGE_MM,
            max_hole_mm: 10.0,
            max_blend_rows: 8,
            max_repair_rounds: 3,
            mass_spring: MassSpringOptions::default(),
            on_invalid: InvalidModel::Refuse,
        }
    }
}

/// The mesh check of the finished model, in short (the full report is `jawcad mesh check`'s).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CheckSummary {
    /// No boundary edge.
    pub closed: bool,
    /// No edge with more than two triangles.
    pub edge_manifold: bool,
    /// One fan of triangles around every vertex.
    pub vertex_manifold: bool,
    /// Closed, consistently oriented and of positive volume.
    pub outward: bool,
    /// Intersecting triangle pairs (exact predicates).
    pub self_intersections: usize,
    /// Signed volume (mm³).
    pub volume_mm3: f64,
    /// Why it is not a valid solid (empty when it is one).
    pub problems: Vec<String>,
}

impl CheckSummary {
    fn of(r: &CheckReport) -> Self {
        CheckSummary {
            closed: r.closed,
            edge_manifold: r.edge_manifold,
            vertex_manifold: r.vertex_manifold,
            outward: r.outward == Some(true),
            self_intersections: r.self_intersections.as_ref().map_or(0, |s| s.count),
            volume_mm3: r.signed_volume_mm3,
            problems: r.problems(),
        }
    }
}

/// The base outline as built.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OutlineReport {
    /// Corners of the top rim, counter-clockwise seen from the crowns, in the **occlusal frame**
    /// (x = patient left, y = posterior; mm).
    pub rim_occlusal_xy_mm: Vec<[f64; 2]>,
    /// Height of the rim in the occlusal frame (mm).
    pub rim_occlusal_z_mm: f64,
    /// Length of each heel-corner cut as built (mm).
    pub heel_cut_mm: f64,
    /// Transverse extent of the outline (mm): the basal width.
    pub basal_width_mm: f64,
    /// Anteroposterior extent of the outline (mm): the basal length.
    pub basal_length_mm: f64,
}

/// What [`build_base`] did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BaseReport {
    /// The profile used.
    pub profile: BaseProfile,
    /// The trim.
    pub trim: TrimReport,
    /// Height of the blend's top (the trim plane), of the rim and the bottom's lowest and highest
    /// points (crown-up frame, mm).
    pub levels_mm: [f64; 4],
    /// Scan holes above the plane filled (those the self-intersection repair opened included).
    pub holes_filled: usize,
    /// Scan triangles removed because they intersected others, with their neighbours.
    pub repaired_triangles: usize,
    /// The floors.
    pub floor: FloorReport,
    /// The blending strip and its relaxation (iterations, residual motion).
    pub blend: StripReport,
    /// The outline.
    pub outline: OutlineReport,
    /// Vertices of the model.
    pub vertices: usize,
    /// Triangles of the model.
    pub triangles: usize,
    /// Triangles from the scan.
    pub scan_triangles: usize,
    /// Whether every triangle was flipped at the end because the scan was oriented inward.
    pub flipped_to_outward: bool,
    /// The mesh check of the model.
    pub check: CheckSummary,
}

/// Builds a base under `scan` (its own frame, mm; `frame` moves it to the occlusal frame) and
/// returns the closed model in the scan's frame with its report.
///
/// Errors: bad options, a profile for the other jaw, a trim that leaves nothing or several separate
/// outlines, scan holes above the plane larger than `max_hole_mm` or touching the plane, and (with
/// [`InvalidModel::Refuse`]) a model that fails the mesh check.
pub fn build_base(
    scan: &TriMesh,
    frame: &ArchFrame,
    opts: &BaseOptions,
) -> Result<(TriMesh, BaseReport), DentalError> {
    opts.profile.validate()?;
    if opts.profile.jaw != frame.jaw {
        return Err(DentalError::BadInput {
            what: "base profile".into(),
            reason: format!(
                "is for the {:?} arch but the frame is the {:?} arch's",
                opts.profile.jaw, frame.jaw
            ),
        });
    }
    for (name, v, ok) in [
        ("BaseOptions::margin_mm", opts.margin_mm, opts.margin_mm > 0.0),
        ("BaseOptions::blend_drop_mm", opts.blend_drop_mm, opts.blend_drop_mm > 0.0),
        ("BaseOptions::base_height_mm", opts.base_height_mm, opts.base_height_mm > 0.0),
        ("BaseOptions::draft_deg", opts.draft_deg, (0.0..45.0).contains(&opts.draft_deg)),
        ("BaseOptions::pocket_depth_mm", opts.pocket_depth_mm, opts.pocket_depth_mm >= 0.0),
        ("BaseOptions::max_hole_mm", opts.max_hole_mm, opts.max_hole_mm >= 0.0),
        ("BaseOptions::max_blend_rows", opts.max_blend_rows as f64, opts.max_blend_rows >= 2),
    ] {
        if !(ok && v.is_finite()) {
            return Err(DentalError::BadOption { name, value: v, reason: "out of range".into() });
        }
    }
    let to_local = crown_up(frame);
    let mut local = scan.clone();
    local.transform(&to_local);
    let trimmed = trim_local(&local, &opts.trim)?;
    let z_cut = trimmed.report.plane_height_mm;
    let mut mesh = trimmed.mesh;
    let mut on_plane = trimmed.on_plane;

    let mut holes_filled = 0;
    let mut repaired_triangles = 0;
    let mut round = 0;
    let (outer_loop, scan_ccw, nested) = loop {
        let (outer, ccw, nested, holes) = classify_loops(&mesh, &on_plane, opts)?;
        for lp in &holes {
            fill_small_hole(&mut mesh, lp);
            on_plane.resize(mesh.n_vertices(), false);
            holes_filled += 1;
        }
        if round == opts.max_repair_rounds {
            break (outer, ccw, nested);
        }
        round += 1;
        let (m2, f2, removed) = remove_intersecting(&mesh, &on_plane);
        if removed == 0 {
            break (outer, ccw, nested);
        }
        repaired_triangles += removed;
        mesh = m2;
        on_plane = f2;
    };
    let mut lccw = outer_loop;
    if !scan_ccw {
        lccw.reverse();
    }
    let mean_edge = {
        let n = lccw.len();
        let p = mesh.positions();
        (0..n).map(|i| (p[lccw[i] as usize] - p[lccw[(i + 1) % n] as usize]).norm()).sum::<f64>() / n as f64
    };
    let target = mean_edge.max(0.25);
    let scan_triangles = mesh.n_triangles();
    let (pos0, scan_tris) = mesh.into_parts();
    let mut b = Builder { pos: pos0, tris: Vec::new() };
    let mut floor = FloorReport::default();
    let ring = hull_ring(&mut b, &lccw, target, opts.pocket_depth_mm, &mut floor)?;
    let mut nested_tris = Vec::new();
    for lp in &nested {
        nested_tris.extend(nested_floor(&b, lp, &mut floor)?);
    }
    // Outline around the footprint of everything above the plane.
    let footprint: Vec<P2> = b.pos.iter().map(|p| [p.x, p.y]).collect();
    let out = outline(&opts.profile, &footprint, opts.margin_mm)?;
    let z_rim = z_cut - opts.blend_drop_mm;
    let (rim, blend) =
        strip(&mut b, &ring, &out.corners, z_rim, target, opts.max_blend_rows, &opts.mass_spring)?;
    let ys: Vec<f64> = out.corners.iter().map(|p| p[1]).collect();
    let (ymin, ymax) = (
        ys.iter().copied().fold(f64::INFINITY, f64::min),
        ys.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    let tilt = opts.profile.occlusal_tilt_deg.to_radians().tan();
    let z_base = z_rim - opts.base_height_mm;
    let draft = opts.base_height_mm * opts.draft_deg.to_radians().tan();
    let jaw = frame.jaw;
    // The bottom plane: thinnest at the front for a lower base, at the back for an upper one; the
    // draft widens the bottom, so measure y over the wider outline.
    let (y0, y1) = (ymin - draft, ymax + draft);
    let bottom = move |y: f64| match jaw {
        Jaw::Lower => z_base - tilt.abs() * (y - y0),
        Jaw::Upper => z_base - tilt.abs() * (y1 - y),
    };
    walls_and_bottom(&mut b, &rim, &out.corners, draft, &bottom);
    let levels_mm = [z_cut, z_rim, z_base - tilt.abs() * (y1 - y0), z_base];
    // Assemble: scan, new parts (flipped when the scan runs its outer loop clockwise), nested floors.
    let mut tris = scan_tris;
    tris.extend(b.tris.iter().map(|t| if scan_ccw { *t } else { [t[0], t[2], t[1]] }));
    tris.extend(nested_tris);
    let mut model = TriMesh::from_parts_trusted(b.pos, tris);
    let mut flipped = false;
    if model.signed_volume() < 0.0 {
        let t: Vec<[u32; 3]> = model.triangles().iter().map(|t| [t[0], t[2], t[1]]).collect();
        model = TriMesh::from_parts_trusted(model.into_parts().0, t);
        flipped = true;
    }
    model.transform(&to_local.inverse());
    let rep = check(&model, &CheckOptions::default());
    let summary = CheckSummary::of(&rep);
    let sign = match jaw {
        Jaw::Lower => 1.0,
        Jaw::Upper => -1.0,
    };
    // Crown-up → occlusal: x and z change sign for the upper arch; keep the list counter-clockwise.
    let mut rim_occ: Vec<[f64; 2]> = out.corners.iter().map(|p| [sign * p[0], p[1]]).collect();
    if sign < 0.0 {
        rim_occ.reverse();
    }
    let xs: Vec<f64> = rim_occ.iter().map(|p| p[0]).collect();
    let basal_width_mm = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - xs.iter().copied().fold(f64::INFINITY, f64::min);
    let report = BaseReport {
        profile: opts.profile.clone(),
        trim: trimmed.report,
        levels_mm,
        holes_filled,
        repaired_triangles,
        floor,
        blend,
        outline: OutlineReport {
            rim_occlusal_xy_mm: rim_occ,
            rim_occlusal_z_mm: sign * z_rim,
            heel_cut_mm: out.heel_cut_mm,
            basal_width_mm,
            basal_length_mm: ymax - ymin,
        },
        vertices: model.n_vertices(),
        triangles: model.n_triangles(),
        scan_triangles,
        flipped_to_outward: flipped,
        check: summary,
    };
    if !report.check.problems.is_empty() && opts.on_invalid == InvalidModel::Refuse {
        return Err(DentalError::Base {
            reason: format!("the finished model fails the mesh check: {}", report.check.problems.join("; ")),
        });
    }
    Ok((model, report))
}

/// The boundary loops of the trimmed scan: the outer one (largest in the occlusal plane, where the
/// base joins) with whether the scan runs it counter-clockwise, the large loops nested in it that
/// the plane cut (floors) and the small holes (to fill). Anything else is an error.
#[allow(clippy::type_complexity)]
fn classify_loops(
    mesh: &TriMesh,
    on_plane: &[bool],
    opts: &BaseOptions,
) -> Result<(Vec<u32>, bool, Vec<Vec<u32>>, Vec<Vec<u32>>), DentalError> {
    let loops = EdgeTopology::new(mesh).boundary_loops(mesh);
    if loops.unchained_edges > 0 {
        return Err(DentalError::BadInput {
            what: "scan".into(),
            reason: format!(
                "{} boundary edges do not form closed loops (repair the scan first)",
                loops.unchained_edges
            ),
        });
    }
    if loops.loops.is_empty() {
        return Err(DentalError::Trim {
            height_mm: opts.trim.height_mm,
            reason: "the trimmed scan has no open boundary".into(),
        });
    }
    let xy = |lp: &[u32]| -> Vec<P2> {
        lp.iter().map(|&v| [mesh.positions()[v as usize].x, mesh.positions()[v as usize].y]).collect()
    };
    let areas: Vec<f64> = loops.loops.iter().map(|lp| area2(&xy(lp))).collect();
    let oi = (0..areas.len()).fold(0, |best, i| if areas[i].abs() > areas[best].abs() { i } else { best });
    let outer_poly = xy(&loops.loops[oi]);
    let mut nested: Vec<Vec<u32>> = Vec::new();
    let mut holes: Vec<Vec<u32>> = Vec::new();
    for (i, lp) in loops.loops.iter().enumerate() {
        if i == oi {
            continue;
        }
        let touches = lp.iter().any(|&v| on_plane[v as usize]);
        let d = loop_diameter(mesh.positions(), lp);
        if d <= opts.max_hole_mm {
            holes.push(lp.clone());
        } else if touches {
            if !crate::base_geom::inside(&outer_poly, xy(lp)[0]) {
                return Err(DentalError::Trim {
                    height_mm: opts.trim.height_mm,
                    reason: "the plane cuts the scan into separate outlines; choose another height".into(),
                });
            }
            nested.push(lp.clone());
        } else {
            let zmin = lp.iter().map(|&v| mesh.positions()[v as usize].z).fold(f64::INFINITY, f64::min);
            return Err(DentalError::Trim {
                height_mm: opts.trim.height_mm,
                reason: format!(
                    "the scan has a second open boundary {d:.1} mm across (lowest at z = {zmin:.2} mm, crown-up frame); trim below it or repair the scan"
                ),
            });
        }
    }
    Ok((loops.loops[oi].clone(), areas[oi] > 0.0, nested, holes))
}

/// Fills a small hole: Liepa's patch, or where that would duplicate an edge (a hole bounded by two
/// fans), a fan from the loop's centroid (a new vertex, so no edge can repeat).
fn fill_small_hole(mesh: &mut TriMesh, lp: &[u32]) {
    if fill_hole(mesh, lp, &HoleFillOptions::default()).is_ok() {
        return;
    }
    let c = lp.iter().map(|&v| mesh.positions()[v as usize].coords).sum::<jawcad_core::Vector3>()
        / lp.len() as f64;
    let (mut pos, mut tris) =
        std::mem::replace(mesh, TriMesh::from_parts_trusted(Vec::new(), Vec::new())).into_parts();
    let ci = pos.len() as u32;
    pos.push(jawcad_core::Point3::from(c));
    for k in 0..lp.len() {
        tris.push([ci, lp[(k + 1) % lp.len()], lp[k]]);
    }
    *mesh = TriMesh::from_parts_trusted(pos, tris);
}
