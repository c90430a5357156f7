//! `jawcad mesh ...`: check, repair, distance, smooth, decimate, remesh, convert.

use crate::Ctx;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use jawcad_core::Provenance;
use jawcad_mesh::{check, decimate, distance, remesh, repair, smooth, TriMesh};
use jawcad_meshio::{write_mesh, WriteOptions};
use std::path::{Path, PathBuf};

/// Mesh subcommands.
#[derive(Subcommand)]
pub enum MeshCommand {
    /// Report closedness, manifoldness, orientation, defects, self-intersections and statistics.
    Check(CheckArgs),
    /// Weld, drop bad triangles, orient outward, remove small pieces, fill small holes.
    Repair(RepairArgs),
    /// Distances between two meshes (both directions), optionally per-vertex values as PLY quality.
    Distance(DistanceArgs),
    /// Taubin smoothing with a per-vertex displacement cap.
    Smooth(SmoothArgs),
    /// Quadric edge-collapse decimation that keeps the mesh manifold and never flips a triangle.
    Decimate(DecimateArgs),
    /// Isotropic or curvature-adaptive remeshing to a target edge length.
    Remesh(RemeshArgs),
    /// Convert between STL, OBJ, PLY and 3MF (format from the extension).
    Convert(ConvertArgs),
}

/// `mesh check`.
#[derive(Args)]
pub struct CheckArgs {
    /// The mesh (STL, OBJ, PLY, 3MF).
    pub file: PathBuf,
    /// Machine-readable JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// How many self-intersecting pairs to list.
    #[arg(long, default_value_t = 10)]
    pub max_pairs: usize,
    /// Skip the self-intersection test.
    #[arg(long)]
    pub no_self_intersections: bool,
    /// Exit with status 2 when the mesh is not a valid closed, manifold, outward solid.
    #[arg(long)]
    pub strict: bool,
}

/// `mesh repair`.
#[derive(Args)]
pub struct RepairArgs {
    /// Input mesh.
    pub input: PathBuf,
    /// Output mesh.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Weld vertices closer than this (mm); default: weld bit-identical positions only.
    #[arg(long)]
    pub weld_tolerance: Option<f64>,
    /// Remove connected components with fewer triangles than this.
    #[arg(long, default_value_t = 0)]
    pub min_component_triangles: usize,
    /// Remove connected components with less area than this (mm²).
    #[arg(long, default_value_t = 0.0)]
    pub min_component_area: f64,
    /// Fill holes up to this diameter (mm); larger openings stay open. 0: fill none.
    #[arg(long, default_value_t = 0.0)]
    pub max_hole_diameter: f64,
    /// Write the repair report (JSON) here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Write the output even when non-manifold edges remain (repair does not split them).
    #[arg(long)]
    pub allow_non_manifold: bool,
}

/// `mesh distance`.
#[derive(Args)]
pub struct DistanceArgs {
    /// First mesh (A).
    pub a: PathBuf,
    /// Second mesh (B).
    pub b: PathBuf,
    /// Signed distances (negative inside the other mesh, by generalised winding number).
    #[arg(long)]
    pub signed: bool,
    /// Machine-readable JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Write A with its per-vertex distance to B as PLY quality.
    #[arg(long)]
    pub output_a: Option<PathBuf>,
    /// Write B with its per-vertex distance to A as PLY quality.
    #[arg(long)]
    pub output_b: Option<PathBuf>,
    /// Also measure points inside the triangles, on a lattice this fine (mm); default: vertices only.
    #[arg(long)]
    pub face_spacing: Option<f64>,
}

/// `mesh smooth`.
#[derive(Args)]
pub struct SmoothArgs {
    /// Input mesh.
    pub input: PathBuf,
    /// Output mesh.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Iterations (each a λ and a μ step).
    #[arg(long, default_value_t = 10)]
    pub iterations: usize,
    /// Taubin λ (shrinking step).
    #[arg(long, default_value_t = 0.5)]
    pub lambda: f64,
    /// Taubin μ (inflating step, negative, |μ| > λ).
    #[arg(long, default_value_t = -0.53)]
    pub mu: f64,
    /// No vertex moves farther than this from where it started (mm); the CT paper uses 0.2.
    #[arg(long)]
    pub max_displacement: Option<f64>,
}

/// `mesh decimate`.
#[derive(Args)]
pub struct DecimateArgs {
    /// Input mesh.
    pub input: PathBuf,
    /// Output mesh.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Target triangle count.
    #[arg(long, conflicts_with = "ratio")]
    pub triangles: Option<usize>,
    /// Target fraction of the input's triangles (the CT paper: 0.043).
    #[arg(long)]
    pub ratio: Option<f64>,
    /// Stop before any collapse whose quadric error exceeds this (mm).
    #[arg(long)]
    pub max_error: Option<f64>,
    /// Write the report (JSON) here.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// `mesh remesh`.
#[derive(Args)]
pub struct RemeshArgs {
    /// Input mesh.
    pub input: PathBuf,
    /// Output mesh.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Uniform target edge length (mm).
    #[arg(long)]
    pub edge_length: Option<f64>,
    /// Curvature-adaptive: the largest allowed deviation from the input (mm).
    #[arg(long, requires_all = ["min_edge", "max_edge"], conflicts_with = "edge_length")]
    pub max_deviation: Option<f64>,
    /// Curvature-adaptive: shortest edge (mm).
    #[arg(long)]
    pub min_edge: Option<f64>,
    /// Curvature-adaptive: longest edge (mm).
    #[arg(long)]
    pub max_edge: Option<f64>,
    /// Iterations of split/collapse/flip/relax.
    #[arg(long, default_value_t = 5)]
    pub iterations: usize,
}

/// `mesh convert`.
#[derive(Args)]
pub struct ConvertArgs {
    /// Input mesh.
    pub input: PathBuf,
    /// Output mesh (format from the extension: .stl, .obj, .ply, .3mf).
    #[arg(short, long)]
    pub output: PathBuf,
}

/// Runs a mesh subcommand.
pub fn run(cmd: MeshCommand, ctx: &Ctx) -> Result<()> {
    match cmd {
        MeshCommand::Check(a) => run_check(a, ctx),
        MeshCommand::Repair(a) => run_repair(a, ctx),
        MeshCommand::Distance(a) => run_distance(a, ctx),
        MeshCommand::Smooth(a) => run_smooth(a, ctx),
        MeshCommand::Decimate(a) => run_decimate(a, ctx),
        MeshCommand::Remesh(a) => run_remesh(a, ctx),
        MeshCommand::Convert(a) => {
            let (m, prov) = load(&a.input, "mesh convert", serde_json::json!({}), ctx)?;
            save(&a.output, &m, &prov)
        }
    }
}

/// Reads a mesh and starts its provenance record.
pub fn load(
    path: &Path,
    operation: &str,
    params: serde_json::Value,
    ctx: &Ctx,
) -> Result<(TriMesh, Provenance)> {
    let bytes = std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))?;
    let mesh =
        ctx.stage("read", || jawcad_meshio::read_mesh_bytes(&bytes, &path.display().to_string(), None))?;
    let prov = Provenance::new(operation, params).with_input(&path.display().to_string(), &bytes);
    Ok((mesh, prov))
}

/// Writes a mesh atomically with a provenance line in its header or comments.
pub fn save(path: &Path, mesh: &TriMesh, prov: &Provenance) -> Result<()> {
    write_mesh(path, mesh, &WriteOptions { format: None, header: Some(prov.one_line()) })?;
    Ok(())
}

/// Writes a JSON document atomically.
pub fn save_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    let text = serde_json::to_string_pretty(value)? + "\n";
    jawcad_core::write_atomic::<std::io::Error, _>(path, |w| w.write_all(text.as_bytes()))?;
    Ok(())
}

fn run_check(a: CheckArgs, ctx: &Ctx) -> Result<()> {
    let params =
        serde_json::json!({ "max_pairs": a.max_pairs, "self_intersections": !a.no_self_intersections });
    let (mesh, prov) = load(&a.file, "mesh check", params, ctx)?;
    let opts = check::CheckOptions {
        max_intersection_pairs: a.max_pairs,
        self_intersections: if a.no_self_intersections {
            check::SelfIntersectionMode::Skip
        } else {
            check::SelfIntersectionMode::Check
        },
    };
    let report = ctx.stage("check", || check::check(&mesh, &opts));
    if a.json {
        let doc =
            serde_json::json!({ "file": a.file.display().to_string(), "report": report, "provenance": prov });
        outln!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        outln!("{}", a.file.display());
        out!("{report}");
    }
    if a.strict && !report.is_valid_solid() {
        std::process::exit(2);
    }
    Ok(())
}

fn run_repair(a: RepairArgs, ctx: &Ctx) -> Result<()> {
    let opts = repair::RepairOptions {
        weld: match a.weld_tolerance {
            Some(t) => repair::WeldMode::Tolerance(t),
            None => repair::WeldMode::Exact,
        },
        min_component_triangles: a.min_component_triangles,
        min_component_area_mm2: a.min_component_area,
        max_hole_diameter_mm: a.max_hole_diameter,
        ..Default::default()
    };
    let params = serde_json::json!({
        "weld_tolerance_mm": a.weld_tolerance, "min_component_triangles": a.min_component_triangles,
        "min_component_area_mm2": a.min_component_area, "max_hole_diameter_mm": a.max_hole_diameter,
    });
    let (mesh, prov) = load(&a.input, "mesh repair", params, ctx)?;
    let (out, report) = ctx
        .stage("repair", || repair::repair(&mesh, &opts))
        .with_context(|| format!("{}", a.input.display()))?;
    if out.is_empty() {
        bail!(
            "{}: nothing is left after repair (every triangle was degenerate or removed)",
            a.input.display()
        );
    }
    if !a.allow_non_manifold {
        let n = jawcad_mesh::topology::EdgeTopology::new(&out).non_manifold_edges().len();
        if n > 0 {
            bail!(
                "{}: {n} non-manifold edges (shared by more than two triangles) remain after repair; \
                 output not written (--allow-non-manifold writes it anyway)",
                a.input.display()
            );
        }
    }
    save(&a.output, &out, &prov)?;
    if let Some(r) = &a.report {
        save_json(r, &serde_json::json!({ "report": report, "provenance": prov }))?;
    }
    eprintln!("{report}");
    Ok(())
}

fn run_distance(a: DistanceArgs, ctx: &Ctx) -> Result<()> {
    let params = serde_json::json!({ "signed": a.signed, "face_spacing_mm": a.face_spacing });
    let (ma, prov) = load(&a.a, "mesh distance", params, ctx)?;
    let (mb, prov_b) = load(&a.b, "mesh distance", serde_json::json!({}), ctx)?;
    let mut prov = prov;
    prov.inputs.extend(prov_b.inputs);
    let opts = distance::DistanceOptions {
        sign: if a.signed { distance::SignMode::WindingNumber } else { distance::SignMode::Unsigned },
        sampling: match a.face_spacing {
            Some(spacing_mm) => distance::Sampling::VerticesAndFaces { spacing_mm },
            None => distance::Sampling::Vertices,
        },
        ..Default::default()
    };
    let result = ctx
        .stage("distance", || distance::mesh_distance(&ma, &mb, &opts))
        .with_context(|| format!("{} vs {}", a.a.display(), a.b.display()))?;
    if let Some(p) = &a.output_a {
        let mut m = ma.clone();
        m.set_vertex_quality(Some(result.a_vertex.clone()))?;
        save(p, &m, &prov)?;
    }
    if let (Some(p), Some(values)) = (&a.output_b, &result.b_vertex) {
        let mut m = mb.clone();
        m.set_vertex_quality(Some(values.clone()))?;
        save(p, &m, &prov)?;
    }
    if a.json {
        let doc = serde_json::json!({ "report": result.report, "provenance": prov });
        outln!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        print_distance(&a, &result.report)?;
    }
    Ok(())
}

fn print_distance(a: &DistanceArgs, r: &distance::DistanceReport) -> Result<()> {
    let row = |name: &str, d: &distance::DirectionStats| -> Result<()> {
        outln!(
            "{name:<12} {:>9} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>9.4}",
            d.n_samples,
            d.max,
            d.mean,
            d.rmse,
            d.p50,
            d.p90,
            d.p95,
            d.p99
        );
        if let Some(s) = &d.signed {
            outln!(
                "{:<12} signed mean {:.4}, min {:.4}, max {:.4}, {:.1} % inside",
                "",
                s.mean,
                s.min,
                s.max,
                100.0 * s.fraction_inside
            );
        }
        Ok(())
    };
    outln!("A = {}\nB = {}", a.a.display(), a.b.display());
    outln!(
        "{:<12} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "(mm)",
        "samples",
        "max",
        "mean",
        "rmse",
        "p50",
        "p90",
        "p95",
        "p99"
    );
    row("A -> B", &r.a_to_b)?;
    if let Some(b) = &r.b_to_a {
        row("B -> A", b)?;
    }
    outln!("Hausdorff distance: {:.4} mm", r.hausdorff);
    Ok(())
}

fn run_smooth(a: SmoothArgs, ctx: &Ctx) -> Result<()> {
    let opts = smooth::TaubinOptions {
        iterations: a.iterations,
        lambda: a.lambda,
        mu: a.mu,
        max_displacement_mm: a.max_displacement,
        boundary: smooth::BoundaryPolicy::Locked,
    };
    let params = serde_json::json!({ "iterations": a.iterations, "lambda": a.lambda, "mu": a.mu,
        "max_displacement_mm": a.max_displacement });
    let (mesh, prov) = load(&a.input, "mesh smooth", params, ctx)?;
    let out = ctx
        .stage("smooth", || smooth::taubin_smooth(&mesh, &opts))
        .with_context(|| format!("{}", a.input.display()))?;
    save(&a.output, &out, &prov)
}

fn run_decimate(a: DecimateArgs, ctx: &Ctx) -> Result<()> {
    let target = match (a.triangles, a.ratio) {
        (Some(n), _) => decimate::DecimateTarget::Triangles(n),
        (None, Some(r)) => decimate::DecimateTarget::Ratio(r),
        (None, None) => bail!("give --triangles N or --ratio R"),
    };
    let opts = decimate::DecimateOptions {
        target,
        max_error_mm: a.max_error,
        ..decimate::DecimateOptions::to_ratio(1.0)
    };
    let params =
        serde_json::json!({ "triangles": a.triangles, "ratio": a.ratio, "max_error_mm": a.max_error });
    let (mesh, prov) = load(&a.input, "mesh decimate", params, ctx)?;
    let (out, report) = ctx
        .stage("decimate", || decimate::decimate(&mesh, &opts))
        .with_context(|| format!("{}", a.input.display()))?;
    save(&a.output, &out, &prov)?;
    if let Some(r) = &a.report {
        save_json(r, &serde_json::json!({ "report": report, "provenance": prov }))?;
    }
    Ok(())
}

fn run_remesh(a: RemeshArgs, ctx: &Ctx) -> Result<()> {
    let edge_length = match (a.edge_length, a.max_deviation, a.min_edge, a.max_edge) {
        (Some(l), _, _, _) => remesh::EdgeLength::Uniform(l),
        (None, Some(d), Some(lo), Some(hi)) => {
            remesh::EdgeLength::Adaptive { min_mm: lo, max_mm: hi, max_deviation_mm: d }
        }
        _ => bail!("give --edge-length L, or --max-deviation D --min-edge A --max-edge B"),
    };
    let opts = remesh::RemeshOptions {
        edge_length,
        iterations: a.iterations,
        boundary: smooth::BoundaryPolicy::Locked,
    };
    let params = serde_json::json!({ "edge_length_mm": a.edge_length, "max_deviation_mm": a.max_deviation,
        "min_edge_mm": a.min_edge, "max_edge_mm": a.max_edge, "iterations": a.iterations });
    let (mesh, prov) = load(&a.input, "mesh remesh", params, ctx)?;
    let (out, _report) = ctx
        .stage("remesh", || remesh::remesh(&mesh, &opts))
        .with_context(|| format!("{}", a.input.display()))?;
    save(&a.output, &out, &prov)
}
