//! `jawcad ct ...`: CT → bone model (the mandible paper's pipeline, `jawcad_ct`). `ct mandible` runs
//! the whole chain; `ct read`, `ct filter`, `ct threshold`, `ct surface` and `ct clean` run one stage
//! each. Every output is computed before the first is written, and each is written atomically, so a
//! failed run leaves no output.

use crate::cmd_mesh::{load, save, save_json};
use crate::Ctx;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use jawcad_core::{Point3, Provenance};
use jawcad_ct::clean::{clean_surface, CleanOptions};
use jawcad_ct::crop::uncrop;
use jawcad_ct::filters::{filter_scan, FilterOptions};
use jawcad_ct::layers::LayerOptions;
use jawcad_ct::segment::{segment_bone, SegmentOptions, Selection};
use jawcad_ct::surface::{surface_from_mask, surface_of_mask};
use jawcad_ct::{mandible_from_scan, MandibleOptions, SurfaceValues};
use jawcad_dicom::nifti::{read_nifti_labels, write_nifti, write_nifti_labels, NiftiWriteOptions};
use jawcad_dicom::{read_scan, ScanInfo, ScanReadOptions};
use jawcad_mesh::decimate::DecimateTarget;
use jawcad_volume::separate::SeparateOptions;
use jawcad_volume::threshold::HuRange;
use jawcad_volume::Volume;
use std::path::{Path, PathBuf};

/// CT subcommands.
#[derive(Subcommand)]
pub enum CtCommand {
    /// The whole chain: SCAN (DICOM folder or NIfTI) → filtered, thresholded, separated mandible →
    /// marching cubes → the paper's clean-up → mesh, report, overlays, labels, layers.
    Mandible(Box<MandibleArgs>),
    /// Read a scan and print what was read (grid, spacing report, tilt, rescale, HU range) as JSON.
    Read(ReadArgs),
    /// Filter a scan (Gaussian 3×3 σ 1, median 3×3, per slice) and write it as NIfTI.
    Filter(FilterArgs),
    /// Threshold a scan and keep the mandible: writes the label volume (NIfTI, 1 = bone).
    Threshold(ThresholdArgs),
    /// Marching cubes of a NIfTI CT at an iso value, or of a label volume (`--mask`).
    Surface(SurfaceArgs),
    /// The paper's clean-up chain on a mesh, each step measured against the input.
    Clean(CleanArgs),
}

/// Options shared by the commands that segment.
#[derive(Args, Clone)]
pub struct SegArgs {
    /// Bone threshold (HU, exclusive): the surface's iso value. The paper's cortical bone: 450.
    #[arg(long, default_value_t = 450.0)]
    pub iso: f64,
    /// A point in the mandible, LPS mm: `X,Y,Z`.
    #[arg(long, value_parser = parse_point)]
    pub seed: Option<Point3>,
    /// Keep the largest (or seeded) component without trying to split it from touching bone.
    #[arg(long)]
    pub no_separate: bool,
    /// Radius of the morphological closing (mm; 0: none).
    #[arg(long, default_value_t = 0.5)]
    pub closing: f64,
    /// Skip the Gaussian and median filters.
    #[arg(long)]
    pub no_filters: bool,
}

/// `ct mandible`.
#[derive(Args)]
pub struct MandibleArgs {
    /// DICOM folder (or one of its files) or `.nii` / `.nii.gz`.
    pub scan: PathBuf,
    /// Output mesh (STL, PLY, OBJ or 3MF by extension).
    #[arg(short, long)]
    pub output: PathBuf,
    /// JSON report: every stage's figures and the provenance.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Folder for `axial.png`, `coronal.png`, `sagittal.png`: the contour over the CT.
    #[arg(long)]
    pub overlays: Option<PathBuf>,
    /// Label volume (NIfTI, on the scan's grid; 1 = mandible).
    #[arg(long)]
    pub labels: Option<PathBuf>,
    /// Folder for the layers: `cortical.stl`, `spongiosa.stl`, `teeth.stl` and `materials.json`.
    #[arg(long)]
    pub layers: Option<PathBuf>,
    #[command(flatten)]
    pub seg: SegArgs,
    /// Decimate to this fraction of the facets (the paper: 0.043).
    #[arg(long, default_value_t = 0.043, conflicts_with = "target_faces")]
    pub target_ratio: f64,
    /// Decimate to this many facets instead.
    #[arg(long)]
    pub target_faces: Option<usize>,
    /// Skip the clean-up chain: write the raw marching-cubes surface.
    #[arg(long)]
    pub no_clean: bool,
    /// Compute the histogram equalisation (reported; used for nothing else, see docs/ct.md).
    #[arg(long)]
    pub equalize: bool,
    /// Values that place the surface's vertices: `raw` (the unfiltered CT; default) or `filtered`
    /// (the paper's chain). The mask decides inside and outside either way.
    #[arg(long, value_enum, default_value = "raw")]
    pub surface_values: SurfaceValuesArg,
}

/// `ct read`.
#[derive(Args)]
pub struct ReadArgs {
    /// DICOM folder (or one of its files) or `.nii` / `.nii.gz`.
    pub scan: PathBuf,
    /// Print the full report (the default prints it too; kept for `ct read SCAN --info`).
    #[arg(long)]
    pub info: bool,
    /// Also write the volume as NIfTI.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

/// `ct filter`.
#[derive(Args)]
pub struct FilterArgs {
    /// The scan.
    pub scan: PathBuf,
    /// Output NIfTI.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Gaussian σ (voxels); 0 skips the Gaussian.
    #[arg(long, default_value_t = 1.0)]
    pub sigma: f64,
    /// Skip the median.
    #[arg(long)]
    pub no_median: bool,
}

/// `ct threshold`.
#[derive(Args)]
pub struct ThresholdArgs {
    /// The scan (usually already filtered: no filters are applied here).
    pub scan: PathBuf,
    /// Output label volume (NIfTI).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Upper bound (HU, inclusive; default none).
    #[arg(long)]
    pub max: Option<f64>,
    #[command(flatten)]
    pub seg: SegArgs,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// `ct surface`.
#[derive(Args)]
pub struct SurfaceArgs {
    /// A NIfTI CT (or a DICOM folder).
    pub input: PathBuf,
    /// Output mesh.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Iso value (HU).
    #[arg(long, default_value_t = 450.0)]
    pub iso: f64,
    /// A label volume on the same grid: the surface of its non-zero voxels at the CT's iso value
    /// (without it, the whole CT's iso-surface).
    #[arg(long)]
    pub mask: Option<PathBuf>,
    /// `input` is itself a label volume: its surface half-way between voxel centres.
    #[arg(long, conflicts_with = "mask")]
    pub labels: bool,
}

/// `ct clean`.
#[derive(Args)]
pub struct CleanArgs {
    /// Input mesh (the raw surface).
    pub input: PathBuf,
    /// Output mesh.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Decimate to this fraction of the facets.
    #[arg(long, default_value_t = 0.043, conflicts_with = "target_faces")]
    pub target_ratio: f64,
    /// Decimate to this many facets instead.
    #[arg(long)]
    pub target_faces: Option<usize>,
    /// Largest hole closed (mm).
    #[arg(long, default_value_t = 0.5)]
    pub max_hole: f64,
    /// Smoothing displacement cap (mm).
    #[arg(long, default_value_t = 0.2)]
    pub smooth_within: f64,
    /// JSON report of the steps.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

fn parse_point(s: &str) -> Result<Point3, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{s:?}: {e}"))?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(Point3::new(x, y, z)),
        _ => Err(format!("{s:?}: expected three numbers X,Y,Z (LPS mm)")),
    }
}

/// Runs a CT subcommand.
pub fn run(cmd: CtCommand, ctx: &Ctx) -> Result<()> {
    match cmd {
        CtCommand::Mandible(a) => run_mandible(*a, ctx),
        CtCommand::Read(a) => run_read(a, ctx),
        CtCommand::Filter(a) => run_filter(a, ctx),
        CtCommand::Threshold(a) => run_threshold(a, ctx),
        CtCommand::Surface(a) => run_surface(a, ctx),
        CtCommand::Clean(a) => run_clean(a, ctx),
    }
}

fn read(scan: &Path, ctx: &Ctx) -> Result<(Volume<i16>, ScanInfo)> {
    ctx.stage("read", || read_scan(scan, &ScanReadOptions::default()))
        .with_context(|| format!("{}: cannot read the scan", scan.display()))
}

fn provenance(op: &str, params: serde_json::Value, info: &ScanInfo) -> Provenance {
    let mut p = Provenance::new(op, params);
    p.inputs.push(jawcad_core::provenance::InputDigest {
        path: info.path.display().to_string(),
        sha256: info.input_sha256.clone(),
    });
    p
}

fn seg_options(s: &SegArgs, max_hu: Option<f64>) -> SegmentOptions {
    let selection = match (s.no_separate, s.seed) {
        (true, None) => Selection::Largest,
        (true, Some(p)) => Selection::Seed(p),
        (false, seed) => Selection::Separate(SeparateOptions { seed_lps: seed, ..Default::default() }),
    };
    SegmentOptions {
        range: HuRange { min_hu: s.iso, max_hu: max_hu.unwrap_or(f64::INFINITY) },
        selection,
        closing_mm: s.closing,
        ..Default::default()
    }
}

fn decimate_target(ratio: f64, faces: Option<usize>) -> Result<DecimateTarget> {
    match faces {
        Some(n) => Ok(DecimateTarget::Triangles(n)),
        None if ratio > 0.0 && ratio <= 1.0 => Ok(DecimateTarget::Ratio(ratio)),
        None => bail!("--target-ratio {ratio}: must lie in (0, 1]"),
    }
}

/// `--surface-values`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum SurfaceValuesArg {
    /// The unfiltered CT.
    Raw,
    /// The filtered CT.
    Filtered,
}

fn run_mandible(a: MandibleArgs, ctx: &Ctx) -> Result<()> {
    let mut opts = MandibleOptions { segment: seg_options(&a.seg, None), ..Default::default() };
    if a.seg.no_filters {
        opts.filters = FilterOptions::none();
    }
    if a.equalize {
        opts.filters.equalize = Some(Default::default());
    }
    opts.surface_values = match a.surface_values {
        SurfaceValuesArg::Raw => SurfaceValues::Raw,
        SurfaceValuesArg::Filtered => SurfaceValues::Filtered,
    };
    if a.no_clean {
        opts.clean = CleanOptions::none();
    } else {
        opts.clean.decimate = Some(decimate_target(a.target_ratio, a.target_faces)?);
    }
    if a.layers.is_some() {
        opts.layers = Some(LayerOptions::default());
    }
    let (vol, info) = read(&a.scan, ctx)?;
    let prov = provenance("ct mandible", serde_json::to_value(&opts)?, &info);
    let (res, report) = ctx.stage("mandible", || mandible_from_scan(&vol, &opts, &ctx.bar))?;
    // Everything is computed before anything is written.
    let overlays = a.overlays.as_ref().map(|_| jawcad_ct::overlay::overlays(&vol, &res.mask, &res.crop));
    let labels = match &a.labels {
        Some(_) => Some(uncrop(&res.mask, &res.crop, &vol, 0u8)?),
        None => None,
    };
    let mut pngs = Vec::new();
    if let (Some(dir), Some(ov)) = (&a.overlays, &overlays) {
        for (name, img) in ov {
            pngs.push((dir.join(format!("{name}.png")), img.encode_png()?));
        }
    }
    save(&a.output, &res.mesh, &prov)?;
    if let (Some(dir), Some(layers)) = (&a.layers, &res.layers) {
        std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create folder", dir.display()))?;
        save(&dir.join("cortical.stl"), &res.mesh, &prov)?;
        let mut entries = vec![
            serde_json::json!({ "file": "cortical.stl", "layer": "cortical shell (outer bone surface)", "material": "cortical" }),
        ];
        if let Some(s) = &layers.spongiosa {
            save(&dir.join("spongiosa.stl"), s, &prov)?;
            entries.push(serde_json::json!({ "file": "spongiosa.stl", "layer": "spongiosa core (inside the cortical surface)", "material": "spongiosa" }));
        }
        if let Some(t) = &layers.teeth {
            save(&dir.join("teeth.stl"), t, &prov)?;
            entries
                .push(serde_json::json!({ "file": "teeth.stl", "layer": "enamel crowns", "material": null }));
        }
        let materials = jawcad_ct::layers::table1_materials();
        save_json(
            &dir.join("materials.json"),
            &serde_json::json!({ "layers": entries, "materials": materials, "layer_report": report.layers, "provenance": prov }),
        )?;
    }
    if let Some(dir) = &a.overlays {
        std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create folder", dir.display()))?;
        for (path, bytes) in &pngs {
            jawcad_core::write_atomic::<std::io::Error, _>(path, |w| w.write_all(bytes))?;
        }
    }
    if let (Some(path), Some(l)) = (&a.labels, &labels) {
        write_nifti_labels(path, l, &NiftiWriteOptions::default())?;
    }
    if let Some(path) = &a.report {
        save_json(
            path,
            &serde_json::json!({ "scan": info_summary(&info), "report": report, "provenance": prov }),
        )?;
    }
    if !ctx.quiet {
        let last = report.clean.steps.last();
        eprintln!(
            "{}: {} facets (raw {}), volume {:.0} mm³, extent {:.1} × {:.1} × {:.1} mm{}",
            a.output.display(),
            res.mesh.n_triangles(),
            report.surface.triangles,
            res.mesh.signed_volume(),
            report.extent_mm[0],
            report.extent_mm[1],
            report.extent_mm[2],
            last.map_or(String::new(), |s| format!(
                ", deviation max {:.3} mm, RMSE {:.3} mm",
                s.max_deviation_mm, s.rmse_mm
            ))
        );
    }
    Ok(())
}

fn info_summary(info: &ScanInfo) -> serde_json::Value {
    serde_json::json!({
        "path": info.path,
        "format": info.format,
        "dims": info.dims,
        "spacing_mm": info.spacing_mm,
        "origin_lps": info.origin_lps,
        "direction_lps": info.direction_lps,
        "n_files": info.n_files,
        "hu_range": info.hu_range,
        "input_sha256": info.input_sha256,
        "spacing": info.spacing,
        "tilt": info.tilt,
    })
}

fn run_read(a: ReadArgs, ctx: &Ctx) -> Result<()> {
    let (vol, info) = read(&a.scan, ctx)?;
    if let Some(out) = &a.output {
        write_nifti(out, &vol, &NiftiWriteOptions::default())?;
    }
    let _ = a.info;
    outln!("{}", serde_json::to_string_pretty(&info_summary(&info))?);
    Ok(())
}

fn run_filter(a: FilterArgs, ctx: &Ctx) -> Result<()> {
    let mut opts = FilterOptions::default();
    if a.sigma <= 0.0 {
        opts.gaussian = None;
    } else if let Some(g) = &mut opts.gaussian {
        g.sigma_vox = a.sigma;
    }
    if a.no_median {
        opts.median = None;
    }
    let (vol, _) = read(&a.scan, ctx)?;
    let (f, _) = ctx.stage("filter", || filter_scan(&vol, &opts, &[]));
    write_nifti(&a.output, &f.volume, &NiftiWriteOptions::default())?;
    Ok(())
}

fn run_threshold(a: ThresholdArgs, ctx: &Ctx) -> Result<()> {
    let opts = seg_options(&a.seg, a.max);
    let (vol, info) = read(&a.scan, ctx)?;
    let (mask, report) = ctx.stage("segment", || segment_bone(&vol, &opts))?;
    write_nifti_labels(&a.output, &mask, &NiftiWriteOptions::default())?;
    if a.json {
        let prov = provenance("ct threshold", serde_json::to_value(&opts)?, &info);
        outln!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({ "report": report, "provenance": prov }))?
        );
    }
    Ok(())
}

fn run_surface(a: SurfaceArgs, ctx: &Ctx) -> Result<()> {
    let params = serde_json::json!({ "iso_hu": a.iso, "mask": a.mask, "labels": a.labels });
    let mesh = if a.labels {
        let (labels, _) = read_nifti_labels(&a.input)?;
        ctx.stage("surface", || surface_of_mask(&labels))
    } else {
        let (vol, _) = read(&a.input, ctx)?;
        match &a.mask {
            Some(m) => {
                let (mask, _) = read_nifti_labels(m)?;
                ctx.stage("surface", || surface_from_mask(&vol, &mask, a.iso))?
            }
            None => ctx.stage("surface", || {
                jawcad_volume::isosurface::isosurface(
                    &vol,
                    &jawcad_volume::isosurface::IsoOptions {
                        iso: a.iso,
                        inside: jawcad_volume::isosurface::Inside::Above,
                    },
                )
            }),
        }
    };
    if mesh.is_empty() {
        bail!("{}: nothing above {} — no surface written", a.input.display(), a.iso);
    }
    let bytes = std::fs::read(&a.input).unwrap_or_default();
    let prov = Provenance::new("ct surface", params).with_input(&a.input.display().to_string(), &bytes);
    save(&a.output, &mesh, &prov)?;
    Ok(())
}

fn run_clean(a: CleanArgs, ctx: &Ctx) -> Result<()> {
    let mut opts = CleanOptions {
        decimate: Some(decimate_target(a.target_ratio, a.target_faces)?),
        max_hole_mm: Some(a.max_hole),
        ..Default::default()
    };
    if let Some(s) = &mut opts.smooth {
        s.max_displacement_mm = Some(a.smooth_within);
    }
    let (mesh, prov) = load(&a.input, "ct clean", serde_json::to_value(&opts)?, ctx)?;
    let (out, report) = ctx.stage("clean", || clean_surface(&mesh, &opts, &ctx.bar))?;
    save(&a.output, &out, &prov)?;
    if let Some(p) = &a.report {
        save_json(p, &serde_json::json!({ "report": report, "provenance": prov }))?;
    }
    Ok(())
}
