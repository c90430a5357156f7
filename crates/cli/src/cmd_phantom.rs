//! `jawcad phantom ...` and `jawcad demo`: procedural test subjects with known truth.

use crate::cmd_mesh::{save, save_json};
use crate::Ctx;
use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use jawcad_core::Provenance;
use jawcad_mesh::check;
use jawcad_phantom::{arches, ct, mandible};
use std::path::{Path, PathBuf};

/// Phantom subcommands.
#[derive(Subcommand)]
pub enum PhantomCommand {
    /// A closed, manifold adult mandible (STL, OBJ, PLY or 3MF) and its landmarks (JSON beside it).
    Mandible(MandibleArgs),
    /// A CT of the jaw in HU: `-o FILE.nii.gz` (or `.nii`) writes NIfTI, any other `-o DIR` a DICOM series.
    Ct(CtArgs),
    /// Upper and lower dental arches with individual crowns, displaced from a known true bite.
    Arches(ArchesArgs),
}

/// `phantom mandible`.
#[derive(Args)]
pub struct MandibleArgs {
    /// Output mesh.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Size factor (1 = the documented adult dimensions).
    #[arg(long, default_value_t = 1.0)]
    pub scale: f64,
    /// Sampling step of the surface (mm); smaller is finer.
    #[arg(long, default_value_t = 0.6)]
    pub resolution: f64,
    /// Landmarks JSON (default: `<output stem>_landmarks.json` beside the mesh).
    #[arg(long)]
    pub landmarks: Option<PathBuf>,
}

/// `phantom ct`.
#[derive(Args)]
pub struct CtArgs {
    /// `FILE.nii.gz` / `FILE.nii` for NIfTI, otherwise a new folder for a DICOM series.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Voxel size (mm), isotropic.
    #[arg(long, default_value_t = 0.5)]
    pub voxel: f64,
    /// Standard deviation of the Gaussian image noise (HU).
    #[arg(long, default_value_t = 20.0)]
    pub noise: f64,
    /// Noise seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Size factor of the jaw.
    #[arg(long, default_value_t = 1.0)]
    pub scale: f64,
}

/// `phantom arches`.
#[derive(Args)]
pub struct ArchesArgs {
    /// Output folder: `upper.stl`, `lower.stl`, `truth.json`.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write scan-like open surfaces of both arches (what a scanner looking at the crowns
    /// sees: `upper_scan.stl` in the same start pose as `upper.stl`, `lower_scan.stl`), sampled
    /// on a grid of this pitch (mm).
    #[arg(long, value_name = "PITCH_MM")]
    pub scans: Option<f64>,
}

/// `demo`.
#[derive(Args)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(short, long, default_value = "jawcad-demo")]
    pub output: PathBuf,
}

/// Runs a phantom subcommand.
pub fn run(cmd: PhantomCommand, _ctx: &Ctx) -> Result<()> {
    match cmd {
        PhantomCommand::Mandible(a) => {
            write_mandible(&a)?;
            Ok(())
        }
        PhantomCommand::Ct(a) => run_ct(a),
        PhantomCommand::Arches(a) => run_arches(a),
    }
}

fn sibling(path: &Path, suffix: &str) -> PathBuf {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let stem = stem.strip_suffix(".nii").unwrap_or(&stem).to_string();
    path.with_file_name(format!("{stem}{suffix}"))
}

fn write_mandible(a: &MandibleArgs) -> Result<(jawcad_mesh::TriMesh, Provenance)> {
    let opts = mandible::MandibleOptions { scale: a.scale, resolution_mm: a.resolution };
    let prov = Provenance::new("phantom mandible", serde_json::to_value(opts)?);
    let ph = mandible::mandible(&opts)?;
    save(&a.output, &ph.mesh, &prov)?;
    let lm_path = a.landmarks.clone().unwrap_or_else(|| sibling(&a.output, "_landmarks.json"));
    save_json(&lm_path, &serde_json::json!({ "landmarks": ph.landmarks, "provenance": prov }))?;
    Ok((ph.mesh, prov))
}

fn run_ct(a: CtArgs) -> Result<()> {
    let opts = ct::CtOptions {
        voxel_mm: [a.voxel; 3],
        noise_hu: a.noise,
        seed: a.seed,
        scale: a.scale,
        ..Default::default()
    };
    let prov = Provenance::new("phantom ct", serde_json::to_value(opts)?);
    let jaw = ct::jaw_ct(&opts)?;
    let name = a.output.to_string_lossy().to_lowercase();
    if name.ends_with(".nii") || name.ends_with(".nii.gz") {
        jawcad_dicom::nifti::write_nifti(&a.output, &jaw.volume, &Default::default())?;
        save_json(
            &sibling(&a.output, "_truth.json"),
            &serde_json::json!({ "truth": jaw.truth, "provenance": prov }),
        )?;
    } else {
        jawcad_dicom::dicom_write::write_dicom_series(&a.output, &jaw.volume, &Default::default())?;
        let truth = a.output.with_extension("truth.json");
        save_json(&truth, &serde_json::json!({ "truth": jaw.truth, "provenance": prov }))?;
    }
    let d = jaw.volume.dims();
    eprintln!("{}: {}×{}×{} voxels of {} mm", a.output.display(), d[0], d[1], d[2], a.voxel);
    Ok(())
}

fn run_arches(a: ArchesArgs) -> Result<()> {
    let opts = arches::ArchOptions::default();
    let params = match a.scans {
        Some(pitch) => serde_json::json!({ "arches": opts, "scan_pitch_mm": pitch }),
        None => serde_json::to_value(opts)?,
    };
    let prov = Provenance::new("phantom arches", params);
    let pair = arches::arches(&opts)?;
    std::fs::create_dir_all(&a.output)
        .with_context(|| format!("{}: cannot create folder", a.output.display()))?;
    save(&a.output.join("upper.stl"), &pair.upper, &prov)?;
    save(&a.output.join("lower.stl"), &pair.lower, &prov)?;
    if let Some(pitch) = a.scans {
        use jawcad_phantom::arch_scan::{scan_surface, ScanOptions};
        let opts = ScanOptions { pitch_mm: pitch };
        let mut upper = pair.upper.clone();
        let to_bite = pair.truth.true_upper_to_occlusion;
        upper.transform(&to_bite);
        let mut upper_scan = scan_surface(&upper, arches::Jaw::Upper, &opts)?;
        upper_scan.transform(&to_bite.inverse());
        let lower_scan = scan_surface(&pair.lower, arches::Jaw::Lower, &opts)?;
        save(&a.output.join("upper_scan.stl"), &upper_scan, &prov)?;
        save(&a.output.join("lower_scan.stl"), &lower_scan, &prov)?;
    }
    save_json(&a.output.join("truth.json"), &serde_json::json!({ "truth": pair.truth, "provenance": prov }))?;
    Ok(())
}

/// The README's main job: a phantom mandible, written and checked.
pub fn demo(a: DemoArgs, ctx: &Ctx) -> Result<()> {
    std::fs::create_dir_all(&a.output)
        .with_context(|| format!("{}: cannot create folder", a.output.display()))?;
    let args = MandibleArgs {
        output: a.output.join("mandible.stl"),
        scale: 1.0,
        resolution: 0.6,
        landmarks: Some(a.output.join("mandible_landmarks.json")),
    };
    let t0 = std::time::Instant::now();
    let (_, _) = write_mandible(&args)?;
    let t_gen = t0.elapsed().as_secs_f64();
    outln!("phantom mandible written to {} ({t_gen:.2} s)", args.output.display());
    outln!("landmarks written to {}", a.output.join("mandible_landmarks.json").display());
    // The shipped phantom case, beside the bone it names.
    let case = a.output.join("case.toml");
    jawcad_core::write_atomic(&case, |w| w.write_all(PHANTOM_CASE.as_bytes()))
        .map_err(|e| anyhow::anyhow!("{}: {e}", case.display()))?;
    outln!("case file written to {}", case.display());
    outln!();
    outln!("jawcad plate design {} -o {}", case.display(), a.output.join("plate.stl").display());
    let design = crate::cmd_plate::DesignArgs {
        case: Some(case),
        output: a.output.join("plate.stl"),
        report: None,
        gap_map: Some(a.output.join("plate_gap.ply")),
        watch: false,
        keys: Default::default(),
    };
    crate::cmd_plate::design_once(&design, ctx)?;
    // Check what was written, as a user would: read the plate back.
    let mesh = jawcad_meshio::read_mesh(&design.output)?;
    let report = check::check(&mesh, &check::CheckOptions::default());
    outln!();
    outln!("jawcad mesh check {}", design.output.display());
    out!("{report}");
    Ok(())
}

/// The README's main job designs this case (`cases/phantom_left_body/case.toml`) on the phantom.
const PHANTOM_CASE: &str = include_str!("../../../cases/phantom_left_body/case.toml");
