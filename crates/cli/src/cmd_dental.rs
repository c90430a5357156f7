//! `jawcad dental ...`: the virtual plaster model (the plaster paper): scan merge, scan repair,
//! automatic occlusion, CO/CR comparison, Tweed and GNA bases, measurements, sections and overlays.

use crate::cmd_mesh::{load, save, save_json};
use crate::Ctx;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use jawcad_core::{Isometry3, Point3, Provenance, Vector3};
use jawcad_dental::report::{self, Figure, Row, Table};
use jawcad_dental::{ArchFrame, Jaw};
use jawcad_mesh::TriMesh;
use jawcad_render::{render, ColorMap, ColorMapKind, Layer, RenderOptions, Rgb, View};
use std::path::{Path, PathBuf};

/// Dental subcommands.
#[derive(Subcommand)]
pub enum DentalCommand {
    /// Bite the upper arch onto the lower one automatically (arch-form fit, then settling under
    /// gravity with collision response); the lower stays fixed.
    Occlude(OccludeArgs),
    /// Compare two bites of the same arches (CO versus CR): relative motion, contacts gained and lost.
    Compare(CompareArgs),
    /// Merge a partial scan onto another scan of the same arch by ICP (refused when they overlap too
    /// little, however low the RMSE).
    Merge(MergeArgs),
    /// Repair a scan: drop loose fragments, fill holes and bubbles under a size, leave the open
    /// bottom alone.
    Repair(RepairArgs),
    /// Grow a Tweed or GNA base onto a scan: trim, base profile, mass-spring blending; the model is
    /// closed and manifold.
    Base(BaseArgs),
    /// Measure an arch (tooth widths, arch length, inter-canine and inter-molar widths, basal width
    /// and length, sections) and write the report as JSON, CSV and HTML with renders.
    Measure(MeasureArgs),
    /// Cut a mesh with a plane: the section's polylines as SVG (and JSON).
    Section(SectionArgs),
    /// Deviation map of an "after" model against a "before" model (PLY with the signed deviation
    /// per vertex) and its statistics.
    Overlay(OverlayArgs),
}

/// Which arch.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum JawArg {
    /// Maxillary.
    Upper,
    /// Mandibular.
    Lower,
}

impl From<JawArg> for Jaw {
    fn from(j: JawArg) -> Jaw {
        match j {
            JawArg::Upper => Jaw::Upper,
            JawArg::Lower => Jaw::Lower,
        }
    }
}

/// `dental occlude`.
#[derive(Args)]
pub struct OccludeArgs {
    /// The upper arch (maxilla): STL, OBJ, PLY or 3MF.
    #[arg(long)]
    pub upper: PathBuf,
    /// The lower arch (mandible); it stays fixed.
    #[arg(long)]
    pub lower: PathBuf,
    /// The upper arch moved into occlusion.
    #[arg(short, long)]
    pub output: PathBuf,
    /// The bite certificate (JSON): `transform` (row-major 4 × 4, applied to the upper), contacts,
    /// contact areas, maximum penetration, stability check, starts, steps, time, provenance.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Write both arches in occlusion as PLY files with the clearance to the other arch (mm) as
    /// vertex quality, into this folder (`upper_clearance.ply`, `lower_clearance.ply`).
    #[arg(long)]
    pub contact_map: Option<PathBuf>,
    /// Render the contact map (the lower arch coloured by clearance, seen from above) to this PNG.
    #[arg(long)]
    pub render: Option<PathBuf>,
    /// Also settle from the upper arch's placement as given (dropped until just clear), for scans
    /// that arrive roughly in occlusion (a scanner's bite frame, or casts opened about the hinge).
    #[arg(long)]
    pub start_from_input: bool,
}

/// `dental compare`.
#[derive(Args)]
pub struct CompareArgs {
    /// The upper arch (as given to `dental occlude`).
    #[arg(long)]
    pub upper: PathBuf,
    /// The lower arch.
    #[arg(long)]
    pub lower: PathBuf,
    /// The first bite (CO): a `dental occlude` report, or any JSON with a `transform` (row-major 4 × 4).
    #[arg(long)]
    pub a: PathBuf,
    /// The second bite (CR).
    #[arg(long)]
    pub b: PathBuf,
    /// Write the comparison (JSON).
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// `dental merge`.
#[derive(Args)]
pub struct MergeArgs {
    /// The scan that stays fixed.
    pub fixed: PathBuf,
    /// The partial scan registered onto it.
    pub moving: PathBuf,
    /// The merged mesh (fixed scan's frame). Not written when the fit is refused.
    #[arg(short, long)]
    pub output: PathBuf,
    /// The report (JSON): transform, RMSE, overlaps, verdict, starts.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Least fraction of the moving scan that must overlap the fixed one.
    #[arg(long, default_value_t = 0.2)]
    pub min_overlap: f64,
    /// Largest correspondence distance of the ICP (mm).
    #[arg(long, default_value_t = 2.0)]
    pub max_distance: f64,
}

/// `dental repair`.
#[derive(Args)]
pub struct RepairArgs {
    /// The scan.
    pub scan: PathBuf,
    /// The repaired scan.
    #[arg(short, long)]
    pub output: PathBuf,
    /// The report (JSON): fragments removed, holes and bubbles filled, loops left open.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// Base profiles of the paper's Table 1.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum BaseStyleArg {
    /// Tweed Original.
    TweedOriginal,
    /// Tweed Modified.
    TweedModified,
    /// Gnathostatic (occlusal plane inclined about 12° to the base).
    Gna,
}

/// `dental base`.
#[derive(Args)]
pub struct BaseArgs {
    /// The arch scan.
    pub scan: PathBuf,
    /// Which arch it is.
    #[arg(long, value_enum)]
    pub jaw: JawArg,
    /// The base profile.
    #[arg(long, value_enum, default_value = "tweed-modified")]
    pub style: BaseStyleArg,
    /// Trim height below the occlusal plane (mm, positive = toward the base).
    #[arg(long)]
    pub trim_depth: Option<f64>,
    /// Base height under the blend (mm).
    #[arg(long)]
    pub base_height: Option<f64>,
    /// θ0 (degrees), replacing the profile's.
    #[arg(long)]
    pub theta0: Option<f64>,
    /// θ1 (degrees).
    #[arg(long)]
    pub theta1: Option<f64>,
    /// θ2 (degrees).
    #[arg(long)]
    pub theta2: Option<f64>,
    /// sL (mm).
    #[arg(long)]
    pub sl: Option<f64>,
    /// The finished model (closed and manifold).
    #[arg(short, long)]
    pub output: PathBuf,
    /// The report (JSON): profile, trim, blend, outline, check.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// `dental measure`.
#[derive(Args)]
pub struct MeasureArgs {
    /// The arch model (scan, or the model with its base).
    pub model: PathBuf,
    /// Which arch it is.
    #[arg(long, value_enum)]
    pub jaw: JawArg,
    /// Picked points (JSON, scan frame, mm): `{"tooth_widths": [{"name": "11", "a": [x,y,z], "b":
    /// [x,y,z]}], "canines": {"a": [..], "b": [..]}, "molars": {...}, "arch_curve": [[x,y,z], ...],
    /// "sections": [{"origin": [..], "normal": [..]}], "base_report": "base.json"}`. Every key is
    /// optional; without `arch_curve` the automatic arch form is measured.
    #[arg(long)]
    pub points: Option<PathBuf>,
    /// Output folder: `measurements.json`, `measurements.csv`, `measurements.html`, renders and
    /// section SVGs.
    #[arg(short, long)]
    pub output: PathBuf,
}

/// `dental section`.
#[derive(Args)]
pub struct SectionArgs {
    /// The mesh.
    pub mesh: PathBuf,
    /// A point of the plane: `x,y,z` (mesh frame, mm).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub origin: [f64; 3],
    /// The plane's normal: `x,y,z`.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub normal: [f64; 3],
    /// The section as SVG.
    #[arg(short, long)]
    pub output: PathBuf,
    /// The polylines as JSON (mesh frame and plane coordinates).
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// `dental overlay`.
#[derive(Args)]
pub struct OverlayArgs {
    /// The "before" model.
    pub before: PathBuf,
    /// The "after" model.
    pub after: PathBuf,
    /// The after model with the signed deviation (mm) as vertex quality (PLY keeps it).
    #[arg(short, long)]
    pub output: PathBuf,
    /// The statistics (JSON).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Deviations within ± this count as unchanged (mm).
    #[arg(long, default_value_t = 0.1)]
    pub tolerance: f64,
    /// Render the deviation map to this PNG.
    #[arg(long)]
    pub render: Option<PathBuf>,
}

fn parse_vec3(s: &str) -> std::result::Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>().map_err(|e| format!("`{t}`: {e}")))
        .collect::<std::result::Result<_, _>>()?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok([*x, *y, *z]),
        _ => Err(format!("expected three finite numbers x,y,z, got `{s}`")),
    }
}

/// Runs a dental subcommand.
pub fn run(c: DentalCommand, ctx: &Ctx) -> Result<()> {
    match c {
        DentalCommand::Occlude(a) => run_occlude(a, ctx),
        DentalCommand::Compare(a) => run_compare(a, ctx),
        DentalCommand::Merge(a) => run_merge(a, ctx),
        DentalCommand::Repair(a) => run_repair(a, ctx),
        DentalCommand::Base(a) => run_base(a, ctx),
        DentalCommand::Measure(a) => run_measure(a, ctx),
        DentalCommand::Section(a) => run_section(a, ctx),
        DentalCommand::Overlay(a) => run_overlay(a, ctx),
    }
}

/// Reads the `transform` (row-major 4 × 4 rigid motion) of a JSON report.
fn read_transform(path: &Path) -> Result<Isometry3> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{}: cannot read", path.display()))?;
    let doc: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    let Some(t) = doc.get("transform") else {
        bail!(
            "{}: no \"transform\" (a row-major 4 × 4 matrix, as `dental occlude --report` writes)",
            path.display()
        );
    };
    let m: [[f64; 4]; 4] = serde_json::from_value(t.clone())
        .with_context(|| format!("{}: \"transform\" is not 4 rows of 4 numbers", path.display()))?;
    jawcad_core::isometry_from_rows(&m, 1e-6)
        .map_err(|e| anyhow::anyhow!("{}: \"transform\" is not a rigid motion: {e}", path.display()))
}

fn occlusal_frame(mesh: &TriMesh, jaw: Jaw, what: &Path) -> Result<ArchFrame> {
    use jawcad_dental::occlusal_plane::{occlusal_frame, OcclusalPlaneOptions};
    let est = occlusal_frame(mesh, jaw, &OcclusalPlaneOptions::default())
        .with_context(|| format!("{}: occlusal plane", what.display()))?;
    Ok(est.frame)
}

/// Renders layers in `frame` (the occlusal frame: x left, y posterior, z superior, as the
/// renderer's views expect) and writes the PNG.
fn render_png(
    path: &Path,
    layers: &[(TriMesh, Rgb, Option<Vec<f64>>)],
    view: View,
    title: &str,
    map: Option<ColorMap>,
) -> Result<()> {
    let ls: Vec<Layer> = layers
        .iter()
        .map(|(m, c, s)| {
            let l = Layer::new(m, *c);
            match s {
                Some(s) => l.with_scalars(s),
                None => l,
            }
        })
        .collect();
    let opts = RenderOptions {
        view,
        title: Some(title.to_string()),
        color_map: map,
        width: 900,
        height: 700,
        ..RenderOptions::default()
    };
    let img = render(&ls, &opts)?;
    let png = img.encode_png()?;
    jawcad_core::write_atomic::<std::io::Error, _>(path, |w| w.write_all(&png))
        .with_context(|| format!("{}: cannot write", path.display()))?;
    Ok(())
}

fn moved(mesh: &TriMesh, iso: &Isometry3) -> TriMesh {
    let mut m = mesh.clone();
    m.transform(iso);
    m
}

fn run_occlude(a: OccludeArgs, ctx: &Ctx) -> Result<()> {
    use jawcad_dental::occlude::{occlude, InputPoseStart, OcclusionOptions};
    let mut opts = OcclusionOptions::default();
    if a.start_from_input {
        opts.input_pose = InputPoseStart::Include;
    }
    let params = serde_json::to_value(&opts)?;
    let (upper, pu) = load(&a.upper, "dental occlude", params.clone(), ctx)?;
    let (lower, pl) = load(&a.lower, "dental occlude", params, ctx)?;
    let mut prov = pu;
    prov.inputs.extend(pl.inputs);
    let occ = ctx.stage("occlude", || occlude(&upper, &lower, &opts)).context("automatic occlusion")?;
    let upper_bite = moved(&upper, &occ.transform);
    save(&a.output, &upper_bite, &prov)?;
    if let Some(dir) = &a.contact_map {
        std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create folder", dir.display()))?;
        let mut u = upper_bite.clone();
        u.set_vertex_quality(Some(occ.upper_clearance_mm.clone()))?;
        let mut l = lower.clone();
        l.set_vertex_quality(Some(occ.lower_clearance_mm.clone()))?;
        save(&dir.join("upper_clearance.ply"), &u, &prov)?;
        save(&dir.join("lower_clearance.ply"), &l, &prov)?;
    }
    if let Some(path) = &a.render {
        // The lower's occlusal frame as the occlusion estimated it (lower scan → occlusal frame).
        let to_occ = occ.coarse.lower_frame.frame.scan_to_occlusal;
        let cap = occ.contact_mm.max(1e-3) * 10.0;
        let clear: Vec<f64> = occ.lower_clearance_mm.iter().map(|d| d.min(cap)).collect();
        let map =
            ColorMap { kind: ColorMapKind::Turbo, range: Some((0.0, cap)), label: "clearance mm".into() };
        render_png(
            path,
            &[(moved(&lower, &to_occ), Rgb::WHITE, Some(clear))],
            View::Top,
            "contact map (lower arch)",
            Some(map),
        )?;
    }
    let mut doc = serde_json::to_value(&occ)?;
    doc["transform"] = serde_json::to_value(occ.transform_matrix)?;
    doc["provenance"] = serde_json::to_value(&prov)?;
    if let Some(path) = &a.report {
        save_json(path, &doc)?;
    }
    outln!(
        "bite: {} contact points, contact area {:.2} mm² (upper) / {:.2} mm² (lower), max penetration {:.3} mm, {} settling steps, stable: {}, {:.2} s",
        occ.contact_points.len(),
        occ.contact_area_upper_mm2,
        occ.contact_area_lower_mm2,
        occ.max_penetration_mm,
        occ.total_steps,
        occ.stability.stable,
        occ.wall_time_s
    );
    Ok(())
}

fn run_compare(a: CompareArgs, ctx: &Ctx) -> Result<()> {
    use jawcad_dental::compare::{compare_bites, CompareOptions};
    let opts = CompareOptions::default();
    let params = serde_json::to_value(opts)?;
    let (upper, pu) = load(&a.upper, "dental compare", params.clone(), ctx)?;
    let (lower, pl) = load(&a.lower, "dental compare", params, ctx)?;
    let ta = read_transform(&a.a)?;
    let tb = read_transform(&a.b)?;
    let mut prov = pu;
    prov.inputs.extend(pl.inputs);
    for p in [&a.a, &a.b] {
        let bytes = std::fs::read(p).with_context(|| format!("{}: cannot read", p.display()))?;
        prov = prov.with_input(&p.display().to_string(), &bytes);
    }
    let cmp = compare_bites(&upper, &lower, &ta, &tb, &opts)?;
    if let Some(path) = &a.report {
        let mut doc = serde_json::to_value(&cmp)?;
        doc["relative_transform"] = serde_json::to_value(jawcad_core::isometry_to_rows(&cmp.relative))?;
        doc["provenance"] = serde_json::to_value(&prov)?;
        save_json(path, &doc)?;
    }
    outln!(
        "B relative to A: {:.3}° rotation, max displacement {:.3} mm; contacts {} → {} (gained {}, lost {})",
        cmp.angle_deg,
        cmp.max_displacement_mm,
        cmp.contacts_a,
        cmp.contacts_b,
        cmp.gained,
        cmp.lost
    );
    Ok(())
}

fn run_merge(a: MergeArgs, ctx: &Ctx) -> Result<()> {
    use jawcad_dental::merge::{merge_scans, MergeOptions, Verdict};
    let mut opts = MergeOptions { min_overlap: a.min_overlap, ..MergeOptions::default() };
    opts.icp.max_distance_mm = a.max_distance;
    let params = serde_json::to_value(&opts)?;
    let (fixed, pf) = load(&a.fixed, "dental merge", params.clone(), ctx)?;
    let (moving, pm) = load(&a.moving, "dental merge", params, ctx)?;
    let mut prov = pf;
    prov.inputs.extend(pm.inputs);
    let res = ctx.stage("merge", || merge_scans(&fixed, &moving, &opts))?;
    let r = &res.report;
    if let Some(path) = &a.report {
        let mut doc = serde_json::to_value(r)?;
        doc["transform"] = serde_json::to_value(r.transform_matrix)?;
        doc["provenance"] = serde_json::to_value(&prov)?;
        save_json(path, &doc)?;
    }
    match (&r.verdict, &res.merged) {
        (Verdict::Accepted, Some(m)) => {
            save(&a.output, m, &prov)?;
            outln!(
                "merged: RMSE {:.4} mm, overlap {:.1} % of the moving scan ({:.1} % of the fixed), {} triangles kept, {} dropped as redundant",
                r.rmse_mm,
                100.0 * r.overlap_moving,
                100.0 * r.overlap_fixed,
                r.kept_triangles,
                r.dropped_triangles
            );
            Ok(())
        }
        (Verdict::Refused { reason }, _) => bail!("merge refused: {reason} (nothing written but the report)"),
        _ => bail!("merge: accepted without a merged mesh"),
    }
}

fn run_repair(a: RepairArgs, ctx: &Ctx) -> Result<()> {
    use jawcad_dental::scan_repair::{repair_scan, ScanRepairOptions};
    let opts = ScanRepairOptions::default();
    let params = serde_json::to_value(&opts)?;
    let (scan, prov) = load(&a.scan, "dental repair", params, ctx)?;
    let (out, rep) = ctx.stage("repair", || repair_scan(&scan, &opts))?;
    save(&a.output, &out, &prov)?;
    let doc = serde_json::json!({ "repair": rep, "provenance": prov });
    if let Some(path) = &a.report {
        save_json(path, &doc)?;
    }
    outln!("{}", serde_json::to_string(&rep)?);
    Ok(())
}

fn run_base(a: BaseArgs, ctx: &Ctx) -> Result<()> {
    use jawcad_dental::base::{build_base, BaseOptions, BaseProfile};
    let jaw: Jaw = a.jaw.into();
    let mut profile = match a.style {
        BaseStyleArg::TweedOriginal => BaseProfile::tweed_original(jaw),
        BaseStyleArg::TweedModified => BaseProfile::tweed_modified(jaw),
        BaseStyleArg::Gna => BaseProfile::gna(jaw),
    };
    let edited = a.theta0.is_some() || a.theta1.is_some() || a.theta2.is_some() || a.sl.is_some();
    if let Some(v) = a.theta0 {
        profile.theta0_deg = v;
    }
    if let Some(v) = a.theta1 {
        profile.theta1_deg = v;
    }
    if let Some(v) = a.theta2 {
        profile.theta2_deg = v;
    }
    if let Some(v) = a.sl {
        profile.sl_mm = v;
    }
    if edited {
        profile.style = jawcad_dental::base::BaseStyle::Custom;
    }
    let mut opts = BaseOptions::new(profile);
    if let Some(d) = a.trim_depth {
        opts.trim.height_mm = -d;
    }
    if let Some(h) = a.base_height {
        opts.base_height_mm = h;
    }
    let params = serde_json::to_value(&opts)?;
    let (scan, prov) = load(&a.scan, "dental base", params, ctx)?;
    let frame = occlusal_frame(&scan, jaw, &a.scan)?;
    let (model, rep) = ctx.stage("base", || build_base(&scan, &frame, &opts))?;
    save(&a.output, &model, &prov)?;
    if let Some(path) = &a.report {
        save_json(path, &serde_json::json!({ "base": rep, "frame": frame, "provenance": prov }))?;
    }
    let c = &rep.check;
    outln!(
        "base: {} triangles, closed {}, edge-manifold {}, vertex-manifold {}, outward {}, {} self-intersections, volume {:.1} mm³; basal width {:.2} mm, length {:.2} mm",
        rep.triangles,
        c.closed,
        c.edge_manifold,
        c.vertex_manifold,
        c.outward,
        c.self_intersections,
        c.volume_mm3,
        rep.outline.basal_width_mm,
        rep.outline.basal_length_mm
    );
    Ok(())
}

/// The picked points of `dental measure --points`.
#[derive(serde::Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct PointsFile {
    #[serde(default)]
    tooth_widths: Vec<NamedPair>,
    canines: Option<Pair>,
    molars: Option<Pair>,
    arch_curve: Option<Vec<[f64; 3]>>,
    #[serde(default)]
    sections: Vec<PlaneSpec>,
    base_report: Option<PathBuf>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct NamedPair {
    name: String,
    a: [f64; 3],
    b: [f64; 3],
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Pair {
    a: [f64; 3],
    b: [f64; 3],
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PlaneSpec {
    origin: [f64; 3],
    normal: [f64; 3],
}

fn p3(v: [f64; 3]) -> Point3 {
    Point3::new(v[0], v[1], v[2])
}

fn run_measure(a: MeasureArgs, ctx: &Ctx) -> Result<()> {
    use jawcad_dental::archform::{arch_form, ArchFormOptions};
    use jawcad_dental::measure::{measure, MeasureRequest, PointPair};
    use jawcad_dental::section::{section, section_svg, SectionPlane, SvgOptions};
    let jaw: Jaw = a.jaw.into();
    let (points, points_bytes) = match &a.points {
        Some(p) => {
            let bytes = std::fs::read(p).with_context(|| format!("{}: cannot read", p.display()))?;
            let pf: PointsFile = serde_json::from_slice(&bytes).with_context(|| {
                format!("{}: not a points file (see `jawcad dental measure --help`)", p.display())
            })?;
            (pf, Some(bytes))
        }
        None => (PointsFile::default(), None),
    };
    let (model, mut prov) = load(&a.model, "dental measure", serde_json::json!({}), ctx)?;
    if let (Some(p), Some(b)) = (&a.points, &points_bytes) {
        prov = prov.with_input(&p.display().to_string(), b);
    }
    let frame = occlusal_frame(&model, jaw, &a.model)?;
    let auto_curve = points.arch_curve.is_none();
    let arch_curve = match &points.arch_curve {
        Some(c) => c.iter().map(|v| p3(*v)).collect(),
        None => {
            let form =
                arch_form(&model, &frame, &ArchFormOptions::default()).context("automatic arch form")?;
            let back = frame.scan_to_occlusal.inverse();
            form.curve.iter().map(|p| back * p).collect()
        }
    };
    let mut req = MeasureRequest {
        tooth_widths: points
            .tooth_widths
            .iter()
            .map(|t| PointPair { name: t.name.clone(), a: p3(t.a), b: p3(t.b) })
            .collect(),
        canines: points.canines.as_ref().map(|p| PointPair {
            name: "canines".into(),
            a: p3(p.a),
            b: p3(p.b),
        }),
        molars: points.molars.as_ref().map(|p| PointPair {
            name: "first molars".into(),
            a: p3(p.a),
            b: p3(p.b),
        }),
        arch_curve: Some(arch_curve),
        ..MeasureRequest::default()
    };
    if let Some(path) = &points.base_report {
        let path = match &a.points {
            Some(pf) if path.is_relative() => pf.parent().unwrap_or(Path::new(".")).join(path),
            _ => path.clone(),
        };
        let text =
            std::fs::read_to_string(&path).with_context(|| format!("{}: cannot read", path.display()))?;
        let doc: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
        let outline = doc.pointer("/base/outline/rim_occlusal_xy_mm").with_context(|| {
            format!("{}: no base/outline/rim_occlusal_xy_mm (a `dental base --report`?)", path.display())
        })?;
        let xy: Vec<[f64; 2]> = serde_json::from_value(outline.clone()).with_context(|| {
            format!("{}: base/outline/rim_occlusal_xy_mm is not a list of [x, y]", path.display())
        })?;
        req.base_outline_occlusal_xy = Some(xy);
    }
    req.sections = points
        .sections
        .iter()
        .map(|s| SectionPlane {
            origin: p3(s.origin),
            normal: Vector3::new(s.normal[0], s.normal[1], s.normal[2]),
            u_axis: None,
        })
        .collect();
    let m = ctx.stage("measure", || measure(&model, &frame, &req))?;
    let mut svgs = Vec::new();
    for (k, plane) in req.sections.iter().enumerate() {
        let sec = section(&model, plane)?;
        svgs.push((format!("section_{}.svg", k + 1), section_svg(&sec, &SvgOptions::default())));
    }
    // Tables.
    let mut rows: Vec<Row> = m.rows().into_iter().map(|r| Row::number(r.name, r.value, 2, r.unit)).collect();
    if auto_curve {
        for r in rows.iter_mut().filter(|r| r.name.starts_with("arch length")) {
            r.name.push_str(" (automatic arch form)");
        }
    }
    let tables =
        vec![Table { title: format!("{} arch", if jaw == Jaw::Upper { "upper" } else { "lower" }), rows }];
    // Renders in the occlusal frame.
    let occ = moved(&model, &frame.scan_to_occlusal);
    std::fs::create_dir_all(&a.output)
        .with_context(|| format!("{}: cannot create folder", a.output.display()))?;
    let view_top = if jaw == Jaw::Upper { View::Bottom } else { View::Top };
    let mut figures = Vec::new();
    for (file, view, caption) in
        [("occlusal.png", view_top, "occlusal view"), ("front.png", View::Front, "front view")]
    {
        render_png(&a.output.join(file), &[(occ.clone(), Rgb::WHITE, None)], view, caption, None)?;
        figures.push(Figure { file: file.into(), caption: caption.into() });
    }
    for (file, svg) in &svgs {
        let path = a.output.join(file);
        jawcad_core::write_atomic::<std::io::Error, _>(&path, |w| w.write_all(svg.as_bytes()))
            .with_context(|| format!("{}: cannot write", path.display()))?;
        figures.push(Figure { file: file.clone(), caption: format!("cross-section {file}") });
    }
    let prov_json = serde_json::to_string_pretty(&prov)?;
    let html = report::to_html("jawcad dental measurements", &tables, &figures, &prov_json);
    let csv = report::to_csv(&tables);
    save_json(
        &a.output.join("measurements.json"),
        &serde_json::json!({ "measurements": m, "frame": frame, "automatic_arch_form": auto_curve, "provenance": prov }),
    )?;
    for (name, text) in [("measurements.csv", csv), ("measurements.html", html)] {
        let path = a.output.join(name);
        jawcad_core::write_atomic::<std::io::Error, _>(&path, |w| w.write_all(text.as_bytes()))
            .with_context(|| format!("{}: cannot write", path.display()))?;
    }
    for r in &tables[0].rows {
        outln!("{:<40} {:>10} {}", r.name, r.value, r.unit);
    }
    Ok(())
}

fn run_section(a: SectionArgs, ctx: &Ctx) -> Result<()> {
    use jawcad_dental::section::{section, section_svg, SectionPlane, SvgOptions};
    let plane = SectionPlane {
        origin: p3(a.origin),
        normal: Vector3::new(a.normal[0], a.normal[1], a.normal[2]),
        u_axis: None,
    };
    let (mesh, prov) = load(&a.mesh, "dental section", serde_json::to_value(plane)?, ctx)?;
    let sec = section(&mesh, &plane)?;
    let svg = section_svg(&sec, &SvgOptions::default());
    if let Some(path) = &a.json {
        save_json(path, &serde_json::json!({ "section": sec, "provenance": prov }))?;
    }
    jawcad_core::write_atomic::<std::io::Error, _>(&a.output, |w| w.write_all(svg.as_bytes()))
        .with_context(|| format!("{}: cannot write", a.output.display()))?;
    let closed = sec.polylines.iter().filter(|p| p.closed).count();
    let length: f64 = sec.polylines.iter().map(|p| p.length_mm).sum();
    outln!(
        "section: {} polylines ({closed} closed), length {length:.3} mm, area {:.3} mm²",
        sec.polylines.len(),
        sec.area_mm2
    );
    Ok(())
}

fn run_overlay(a: OverlayArgs, ctx: &Ctx) -> Result<()> {
    use jawcad_dental::overlay::{overlay, OverlayOptions};
    let opts = OverlayOptions { tolerance_mm: a.tolerance };
    let params = serde_json::to_value(&opts)?;
    let (before, pb) = load(&a.before, "dental overlay", params.clone(), ctx)?;
    let (after, pa) = load(&a.after, "dental overlay", params, ctx)?;
    let mut prov: Provenance = pb;
    prov.inputs.extend(pa.inputs);
    let (map, rep) = ctx.stage("overlay", || overlay(&before, &after, &opts))?;
    save(&a.output, &map, &prov)?;
    if let Some(path) = &a.render {
        let q = map.vertex_quality().map(<[f64]>::to_vec);
        let lim = rep.min_mm.abs().max(rep.max_mm.abs()).max(a.tolerance);
        let cm =
            ColorMap { kind: ColorMapKind::CoolWarm, range: Some((-lim, lim)), label: "deviation mm".into() };
        render_png(path, &[(map.clone(), Rgb::WHITE, q)], View::Iso, "after vs before", Some(cm))?;
    }
    if let Some(path) = &a.report {
        save_json(path, &serde_json::json!({ "overlay": rep, "provenance": prov }))?;
    }
    outln!(
        "deviation: mean {:.3} mm, RMS {:.3} mm, range {:.3} .. {:.3} mm, {:.1} % within ±{} mm",
        rep.mean_mm,
        rep.rms_mm,
        rep.min_mm,
        rep.max_mm,
        100.0 * rep.fraction_within,
        rep.tolerance_mm
    );
    Ok(())
}
