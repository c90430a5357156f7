//! `jawcad nurbs fit`: a closed bone mesh (or the layers of `ct mandible --layers`) to G1 NURBS
//! patches, exported as STEP and IGES solids, with the quality report.

use crate::cmd_mesh::{load, save_json};
use crate::Ctx;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use jawcad_core::Provenance;
use jawcad_mesh::components::components;
use jawcad_mesh::TriMesh;
use jawcad_reverse::reconstruct::{reconstruct, ReconstructOptions, ReconstructReport};
use jawcad_spline::cad::{sew_patches, write_iges, write_step, Body, IgesOptions, SewOptions, StepOptions};
use std::path::{Path, PathBuf};

/// NURBS subcommands.
#[derive(Subcommand)]
pub enum NurbsCommand {
    /// Reconstruct closed meshes as G1 networks of degree-5 B-spline patches; write STEP and IGES.
    Fit(FitArgs),
}

/// `nurbs fit`.
#[derive(Args)]
pub struct FitArgs {
    /// The closed mesh (STL, OBJ, PLY, 3MF). Not with `--layers`.
    pub mesh: Option<PathBuf>,
    /// Fit every layer of a `ct mandible --layers DIR` folder (its `materials.json` names the
    /// meshes and their materials); each becomes one solid.
    #[arg(long, conflicts_with = "mesh")]
    pub layers: Option<PathBuf>,
    /// Write the solids as STEP (AP214).
    #[arg(long)]
    pub step: Option<PathBuf>,
    /// Write the solids as IGES 5.3.
    #[arg(long)]
    pub iges: Option<PathBuf>,
    /// Write the report (JSON): layout, fit, deviation, G1 and gap figures, provenance.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Patch size of the quad layout (mm). The paper's control spacing is about 7 mm; 4 mm with
    /// 2–3 spans meets its deviation figures on the shared mandible (docs/nurbs.md).
    #[arg(long, default_value_t = 4.0)]
    pub patch_size: f64,
    /// Raise the knot spans per patch (from 2) until the maximum deviation is at most this (mm).
    #[arg(long, default_value_t = 0.2)]
    pub tolerance: f64,
    /// Fit with exactly this many knot spans per patch side (no tolerance search).
    #[arg(long)]
    pub spans: Option<usize>,
    /// Most spans per patch side tried with the tolerance.
    #[arg(long, default_value_t = 4)]
    pub max_spans: usize,
    /// Write the patches tessellated (8 × 8 quads each) as a mesh, each vertex's quality a
    /// per-patch value in [0, 1) (a PLY keeps it): `jawcad render FILE.ply --scalars viridis`
    /// shows the patch layout.
    #[arg(long)]
    pub tessellation: Option<PathBuf>,
    /// Name of the solid (single mesh; layers are named after their layer).
    #[arg(long, default_value = "mandible")]
    pub name: String,
    /// Material name of the solid (single mesh).
    #[arg(long)]
    pub material: Option<String>,
}

/// Runs a NURBS subcommand.
pub fn run(c: NurbsCommand, ctx: &Ctx) -> Result<()> {
    match c {
        NurbsCommand::Fit(a) => run_fit(a, ctx),
    }
}

/// One body to fit: its mesh file, name and material.
struct Input {
    path: PathBuf,
    name: String,
    material: Option<String>,
}

fn inputs(a: &FitArgs) -> Result<Vec<Input>> {
    if let Some(mesh) = &a.mesh {
        return Ok(vec![Input { path: mesh.clone(), name: a.name.clone(), material: a.material.clone() }]);
    }
    let Some(dir) = &a.layers else { bail!("give a mesh, or --layers DIR") };
    let manifest = if dir.is_dir() { dir.join("materials.json") } else { dir.clone() };
    let base = manifest.parent().unwrap_or(Path::new(".")).to_path_buf();
    let text =
        std::fs::read_to_string(&manifest).with_context(|| format!("{}: cannot read", manifest.display()))?;
    let doc: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", manifest.display()))?;
    let Some(layers) = doc.get("layers").and_then(|l| l.as_array()) else {
        bail!("{}: no \"layers\" list (expected the manifest of `ct mandible --layers`)", manifest.display());
    };
    let mut out = Vec::new();
    for (i, l) in layers.iter().enumerate() {
        let Some(file) = l.get("file").and_then(|f| f.as_str()) else {
            bail!("{}: layer {i} has no \"file\"", manifest.display());
        };
        let name = Path::new(file).file_stem().and_then(|s| s.to_str()).unwrap_or(file).to_string();
        let material = l.get("material").and_then(|m| m.as_str()).map(str::to_string);
        out.push(Input { path: base.join(file), name, material });
    }
    if out.is_empty() {
        bail!("{}: the manifest lists no layers", manifest.display());
    }
    Ok(out)
}

fn run_fit(a: FitArgs, ctx: &Ctx) -> Result<()> {
    if a.step.is_none() && a.iges.is_none() && a.report.is_none() && a.tessellation.is_none() {
        bail!("nothing to write: give --step, --iges, --report and/or --tessellation");
    }
    if !(a.patch_size.is_finite() && a.patch_size > 0.0) {
        bail!("--patch-size {} must be a positive length (mm)", a.patch_size);
    }
    let mut opts = ReconstructOptions::default();
    opts.layout.patch_size_mm = a.patch_size;
    opts.max_spans = a.max_spans.max(1);
    match a.spans {
        Some(s) => {
            opts.fit.spans = s;
            opts.tolerance_mm = None;
        }
        None => opts.tolerance_mm = Some(a.tolerance),
    }
    let params = serde_json::to_value(&opts)?;
    let mut prov = Provenance::new("nurbs fit", params.clone());
    let mut bodies = Vec::new();
    let mut tess: Vec<TriMesh> = Vec::new();
    let mut n_patches = 0usize;
    let mut reports: Vec<(String, ReconstructReport, serde_json::Value)> = Vec::new();
    for input in inputs(&a)? {
        let (mesh, p) = load(&input.path, "nurbs fit", params.clone(), ctx)?;
        for i in p.inputs {
            prov.inputs.push(i);
        }
        // One solid per connected piece (a layer of teeth is one crown per tooth).
        let pieces = split_components(&mesh);
        let n_pieces = pieces.len();
        for (k, piece) in pieces.into_iter().enumerate() {
            let name = if n_pieces == 1 { input.name.clone() } else { format!("{}_{}", input.name, k + 1) };
            let (rec, report) = ctx
                .stage(&format!("reconstruct {name}"), || reconstruct(&piece, &opts, &ctx.bar))
                .with_context(|| format!("{} ({name})", input.path.display()))?;
            if a.tessellation.is_some() {
                tess.push(tessellate(&rec.network.patches, &mut n_patches));
            }
            let shell = sew_patches(rec.network.patches, &SewOptions::default())
                .with_context(|| format!("{} ({name}): sewing the patches", input.path.display()))?;
            let sew = serde_json::to_value(shell.report())?;
            reports.push((name.clone(), report, sew));
            bodies.push(Body { name, material: input.material.clone(), shell });
        }
    }
    // Everything is computed before anything is written.
    let file_name = |p: &Path| p.file_name().and_then(|s| s.to_str()).unwrap_or("jawcad").to_string();
    let step = match &a.step {
        Some(p) => Some(write_step(
            &bodies,
            &StepOptions { file_name: file_name(p), provenance: Some(prov.clone()), ..Default::default() },
        )?),
        None => None,
    };
    let iges = match &a.iges {
        Some(p) => Some(write_iges(
            &bodies,
            &IgesOptions { file_name: file_name(p), provenance: Some(prov.clone()), ..Default::default() },
        )?),
        None => None,
    };
    if let Some(path) = &a.tessellation {
        let mut all = TriMesh::default();
        let mut quality = Vec::new();
        for t in &tess {
            quality.extend_from_slice(t.vertex_quality().unwrap_or(&[]));
            all.append(t);
        }
        all.set_vertex_quality(Some(quality))?;
        crate::cmd_mesh::save(path, &all, &prov)?;
    }
    for (path, text) in [(&a.step, &step), (&a.iges, &iges)] {
        if let (Some(path), Some(text)) = (path, text) {
            jawcad_core::write_atomic::<std::io::Error, _>(path, |w| w.write_all(text.as_bytes()))
                .with_context(|| format!("{}: cannot write", path.display()))?;
        }
    }
    let body_docs: Vec<serde_json::Value> = reports
        .iter()
        .zip(&bodies)
        .map(|((name, r, sew), b)| {
            serde_json::json!({ "name": name, "material": b.material, "reconstruction": r, "shell": sew })
        })
        .collect();
    if let Some(path) = &a.report {
        save_json(path, &serde_json::json!({ "bodies": body_docs, "provenance": prov }))?;
    }
    for (name, r, _) in &reports {
        let q = &r.quality;
        outln!(
            "{name}: {} patches ({} spans per side), deviation max {:.3} mm RMSE {:.3} mm, G1 max {:.3}° (mean {:.4}°), gap max {:.2e} mm{}",
            q.patches,
            r.fit.spans,
            q.deviation.max_mm,
            q.deviation.rmse_mm,
            q.g1_max_deg,
            q.g1_mean_deg,
            q.gap_max_mm,
            match r.tolerance_met {
                Some(false) => " (tolerance NOT met)",
                _ => "",
            }
        );
    }
    Ok(())
}

/// The connected pieces of a mesh, in the order of their first triangle.
fn split_components(mesh: &TriMesh) -> Vec<TriMesh> {
    let comps = components(mesh);
    if comps.len() <= 1 {
        return vec![mesh.clone()];
    }
    (0..comps.len() as u32)
        .map(|c| {
            let mut m = mesh.clone();
            let keep: Vec<bool> = comps.per_triangle.iter().map(|&l| l == c).collect();
            m.retain_triangles(&keep);
            m.remove_unreferenced_vertices();
            m
        })
        .collect()
}

/// The patches as a triangle mesh, 8 × 8 quads each, every vertex's quality the golden-ratio
/// sequence value of its patch (neighbouring patches get well-separated colours).
fn tessellate(patches: &[jawcad_spline::NurbsSurface], counter: &mut usize) -> TriMesh {
    const G: usize = 8;
    let mut pos = Vec::with_capacity(patches.len() * (G + 1) * (G + 1));
    let mut tris = Vec::with_capacity(patches.len() * G * G * 2);
    let mut quality = Vec::with_capacity(pos.capacity());
    for s in patches {
        let base = pos.len() as u32;
        let value = (*counter as f64 * 0.618_033_988_749_895).fract();
        *counter += 1;
        for i in 0..=G {
            for j in 0..=G {
                pos.push(s.point(i as f64 / G as f64, j as f64 / G as f64));
                quality.push(value);
            }
        }
        let id = |i: usize, j: usize| base + (i * (G + 1) + j) as u32;
        for i in 0..G {
            for j in 0..G {
                tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
    }
    let mut m = TriMesh::from_parts_trusted(pos, tris);
    // Lengths match by construction.
    let _ = m.set_vertex_quality(Some(quality));
    m
}
