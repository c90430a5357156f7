//! The JSON report of a plate design and the one library call behind `jawcad plate design`: resolved case
//! in, STL/3MF written atomically and the report out.
//!
//! Stable top-level keys that scripts can rely on: `triangles`, `volume_mm3`, `holes` (a list) and
//! `total_ms` (case file read to plate file written). Everything in the report is deterministic for the
//! same inputs except the timings (`total_ms`, `timings_ms`).

use crate::case::{load_points, OutputFormat, PlateParams, ResolvedCase};
use crate::checks::{ChecksSummary, Warning};
use crate::design::{design_plate, Bone, HoleReport, Picks, PlateDesign, BONE_MARGIN_MM};
use crate::PlateError;
use jawcad_core::Point3;
use jawcad_core::Provenance;
use jawcad_mesh::check::{check, CheckOptions};
use jawcad_meshio::{write_mesh_to, MeshFormat, MeshIoError};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Quality figures of the written plate, measured on the mesh as written.
#[derive(Clone, Debug, Serialize)]
pub struct MeshFigures {
    /// Closed (no boundary edge).
    pub closed: bool,
    /// Edge- and vertex-manifold.
    pub manifold: bool,
    /// Positive signed volume with consistent orientation.
    pub outward: bool,
    /// Self-intersecting triangle pairs (exact predicates).
    pub self_intersections: usize,
    /// Genus (the number of through holes of a plate with screw holes).
    pub genus: Option<u32>,
    /// Edge lengths (mm): min, max, mean.
    pub edge_min_mm: f64,
    /// Longest edge (mm).
    pub edge_max_mm: f64,
    /// Mean edge (mm).
    pub edge_mean_mm: f64,
    /// Smallest interior angle of any triangle (degrees).
    pub min_angle_deg: f64,
    /// Surface area (mm²).
    pub area_mm2: f64,
}

/// The report of `jawcad plate design`.
#[derive(Clone, Debug, Serialize)]
pub struct PlateReport {
    /// Triangles of the written plate.
    pub triangles: usize,
    /// Vertices of the written plate.
    pub vertices: usize,
    /// Enclosed volume (mm³).
    pub volume_mm3: f64,
    /// Holes in order along the plate.
    pub holes: Vec<HoleReport>,
    /// Case file read to plate file written (ms).
    pub total_ms: f64,
    /// Length of the centre line (mm).
    pub plate_length_mm: f64,
    /// Sections removed by the separating-axis test (0-based, in removal order).
    pub removed_rectangles: Vec<usize>,
    /// Manufacturability warnings.
    pub warnings: Vec<Warning>,
    /// Figures of the manufacturability checks.
    pub checks: ChecksSummary,
    /// Quality of the written mesh.
    pub mesh: MeshFigures,
    /// csaps smoothing parameters used (C1, C2).
    pub smoothing_used: (f64, Option<f64>),
    /// Largest pick-to-surface distance before snapping: C1, C2, holes (mm).
    pub snap_distance_max_mm: [f64; 3],
    /// Sections swept.
    pub sections: usize,
    /// Times the boolean was run again with a cutter turned about its axis (usually 0).
    pub boolean_retries: usize,
    /// Triangles before the holes were cut.
    pub triangles_before_holes: usize,
    /// Wall time of each step (ms), in order: read, the design's steps, write.
    pub timings_ms: Vec<(String, f64)>,
    /// The written file.
    pub output: OutputFacts,
    /// Every parameter of the design.
    pub parameters: PlateParams,
    /// jawcad version, input digests, parameters.
    pub provenance: Provenance,
}

/// The written plate file.
#[derive(Clone, Debug, Serialize)]
pub struct OutputFacts {
    /// Path as given.
    pub path: String,
    /// `stl`, `stl-ascii` or `3mf`.
    pub format: String,
    /// SHA-256 of the file's bytes.
    pub sha256: String,
}

/// Options of [`design_case`] that are not design parameters.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// When the run began (case file read); `None`: when `design_case` is called.
    pub started: Option<Instant>,
}

/// What [`read_inputs`] read: the bone (with its index), the picks, every input file's bytes (for the
/// provenance digests) and the time of each reading step (ms).
pub struct Inputs {
    /// The bone and its derived data.
    pub bone: Bone,
    /// The picks, in the bone's frame.
    pub picks: Picks,
    /// (path, bytes) of the bone and every other input file.
    pub files: Vec<(String, Vec<u8>)>,
    /// (step, ms): `read bone`, `index bone`, `read points`.
    pub timings_ms: Vec<(String, f64)>,
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Reads the bone and the points of a resolved case.
pub fn read_inputs(case: &ResolvedCase) -> Result<Inputs, PlateError> {
    let mut files = Vec::new();
    let mut timings = Vec::new();
    let t = Instant::now();
    let bone_name = case.bone.display().to_string();
    let bytes =
        std::fs::read(&case.bone).map_err(|source| MeshIoError::Io { file: bone_name.clone(), source })?;
    let mesh = jawcad_meshio::read_mesh_bytes(&bytes, &bone_name, MeshFormat::from_path(&case.bone))?;
    files.push((bone_name, bytes));
    timings.push(("read bone".to_string(), ms_since(t)));
    let t = Instant::now();
    for f in case.source_files.iter().filter(|f| **f != case.bone) {
        if let Ok(b) = std::fs::read(f) {
            files.push((f.display().to_string(), b));
        }
    }
    let picks = Picks {
        c1: load_points(&case.c1, "c1")?,
        c2: match &case.c2 {
            Some(s) => Some(load_points(s, "c2")?),
            None => None,
        },
        holes: load_points(&case.holes, "holes")?,
    };
    timings.push(("read points".to_string(), ms_since(t)));
    let t = Instant::now();
    let mut lists: Vec<&[Point3]> = vec![&picks.c1];
    if let Some(c2) = &picks.c2 {
        lists.push(c2);
    }
    lists.extend(picks.holes.iter().map(std::slice::from_ref));
    let bone = Bone::around(&mesh, &lists, BONE_MARGIN_MM)?;
    timings.push(("index bone".to_string(), ms_since(t)));
    Ok(Inputs { bone, picks, files, timings_ms: timings })
}

/// Designs the plate of a resolved case, writes it to `output` (atomically) and returns the report.
pub fn design_case(
    case: &ResolvedCase,
    output: &Path,
    opts: &RunOptions,
) -> Result<(PlateDesign, PlateReport), PlateError> {
    let t0 = opts.started.unwrap_or_else(Instant::now);
    let inp = read_inputs(case)?;
    design_and_write(
        &inp.bone,
        &inp.picks,
        &case.params,
        case.output_format,
        output,
        &inp.files,
        t0,
        &inp.timings_ms,
    )
}

/// The interactive tier: the bone is read once and reused; writes `output` and returns the report.
#[allow(clippy::too_many_arguments)]
pub fn design_and_write(
    bone: &Bone,
    picks: &Picks,
    params: &PlateParams,
    format: OutputFormat,
    output: &Path,
    inputs: &[(String, Vec<u8>)],
    t0: Instant,
    read_timings_ms: &[(String, f64)],
) -> Result<(PlateDesign, PlateReport), PlateError> {
    let design = design_plate(bone, picks, params)?;
    let mut prov =
        Provenance::new("plate design", serde_json::json!({ "parameters": params, "picks": picks }));
    for (name, bytes) in inputs {
        prov = prov.with_input(name, bytes);
    }
    let (mf, fname) = (format.mesh_format(), format.name());
    // Measure the plate as it will be written, and refuse to write anything that is not a valid solid.
    let t_c = Instant::now();
    let chk = check(&design.mesh, &CheckOptions::default());
    if !chk.is_valid_solid() {
        return Err(PlateError::Geometry {
            stage: "output",
            problem: format!("the plate is not a valid solid: {}", chk.problems().join("; ")),
        });
    }
    let check_ms = ms_since(t_c);
    let t_w = Instant::now();
    let name = output.display().to_string();
    let mut written = Vec::with_capacity(84 + 50 * design.mesh.n_triangles());
    write_mesh_to(&mut written, &design.mesh, mf, Some(&prov.one_line()))?;
    jawcad_core::write_atomic(output, |w| w.write_all(&written))
        .map_err(|e| MeshIoError::Io { file: name.clone(), source: std::io::Error::other(e.to_string()) })?;
    let write_ms = ms_since(t_w);
    let total_ms = ms_since(t0);
    let mut timings = read_timings_ms.to_vec();
    timings.extend(design.summary.timings_ms.iter().cloned());
    timings.push(("measure".to_string(), check_ms));
    timings.push(("write".to_string(), write_ms));
    let s = &design.summary;
    let report = PlateReport {
        triangles: design.mesh.n_triangles(),
        vertices: design.mesh.n_vertices(),
        volume_mm3: design.mesh.signed_volume(),
        holes: s.holes.clone(),
        total_ms,
        plate_length_mm: s.plate_length_mm,
        removed_rectangles: s.removed_rectangles.clone(),
        warnings: s.warnings.clone(),
        checks: s.checks.clone(),
        mesh: MeshFigures {
            closed: chk.closed,
            manifold: chk.edge_manifold && chk.vertex_manifold,
            outward: chk.outward == Some(true) && chk.consistently_oriented,
            self_intersections: chk.self_intersections.as_ref().map_or(0, |s| s.count),
            genus: chk.genus,
            edge_min_mm: chk.edge_length.min,
            edge_max_mm: chk.edge_length.max,
            edge_mean_mm: chk.edge_length.mean,
            min_angle_deg: chk.angle_deg.min,
            area_mm2: chk.area_mm2,
        },
        smoothing_used: (s.c1_smoothing, s.c2_smoothing),
        snap_distance_max_mm: s.snap_distance_max_mm,
        sections: s.sections,
        boolean_retries: s.boolean_retries,
        triangles_before_holes: s.triangles_before_holes,
        timings_ms: timings,
        output: OutputFacts {
            path: output.display().to_string(),
            format: fname.into(),
            sha256: jawcad_core::sha256_hex(&written),
        },
        parameters: params.clone(),
        provenance: prov,
    };
    Ok((design, report))
}

/// The report's path beside an output when none is given: `plate.stl` → `plate_report.json`.
pub fn default_report_path(output: &Path) -> PathBuf {
    let stem = output.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "plate".into());
    output.with_file_name(format!("{stem}_report.json"))
}
