//! General finite-element jobs (`jawcad fea run`): a TOML job file names closed surfaces (STL, OBJ,
//! PLY, 3MF), their element sizes and materials, supports and loads on regions of their surfaces,
//! and ties, embeddings and frictionless contacts between them; [`run_job`] meshes every body
//! (isosurface stuffing, Labelle & Shewchuk 2007, then optionally 10-node elements), builds the
//! [`Model`], solves it (linear elastic statics) and reports maxima and safety factors per body.
//! The schema is documented in `docs/fea-job.md`.
//!
//! Parsing follows the plate case file (`jawcad_plate::case`): serde + `toml` with
//! `deny_unknown_fields`, serde's messages mapped to the dotted key (`body[1].size_mm`) they concern
//! through the error's byte span in the spanned document; every value is then checked against its
//! range. Errors are [`FeaError::Job`] (file and key) or [`FeaError::JobSyntax`] (line, column).
//!
//! Frame and units: the frame of the surfaces (all bodies in one frame); mm, N, MPa.
//! Regions select a body's boundary nodes (corner and mid-edge) inside them; a face is inside when
//! its three corners are. A force is spread as a uniform traction over the selected faces whose
//! resultant equals `force_n` exactly (consistent nodal forces).

use std::path::{Path, PathBuf};
use std::time::Instant;

use jawcad_core::toml_diag::{locate_serde_error, locate_syntax_error};
use jawcad_core::{Point3, Progress, Provenance, Vector3};
use jawcad_mesh::TriMesh;
use serde::{Deserialize, Serialize};

use crate::contact::{solve_with_contact, ContactPair, ContactReport, ContactSpec};
use crate::embed::{add_embedded, EmbedOptions, EmbedReport};
use crate::loads::{pressure_loads, traction_loads};
use crate::results::{results_report, stress_field, ResultsReport, StressField};
use crate::tie::{add_tie, TieOptions, TieReport};
use crate::{
    boundary_faces, mesh_quality, solve, tetrahedralize, to_quadratic, Body, BoundaryFace, FeaError,
    FixedDof, Material, MeshingReport, Model, NormalSupport, QuadraticReport, QualityReport, Solution,
    SolveOptions, SolveReport, StuffingOptions, TetMesh, TetOrder,
};

/// The job-file version this reader understands.
pub const JOB_VERSION: i64 = 1;

/// A region of space selecting surface nodes and faces (mm, the surfaces' frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", deny_unknown_fields)]
pub enum Region {
    /// Points within `radius_mm` of `centre`.
    Sphere {
        /// Centre (mm).
        centre: [f64; 3],
        /// Radius (mm), positive.
        radius_mm: f64,
    },
    /// Points in the axis-aligned box `min..=max`.
    Box {
        /// Lower corner (mm).
        min: [f64; 3],
        /// Upper corner (mm), each coordinate ≥ `min`'s.
        max: [f64; 3],
    },
    /// Points within `tolerance_mm` of the plane through `point` with normal `normal`.
    Plane {
        /// A point of the plane (mm).
        point: [f64; 3],
        /// Plane normal (any length but zero).
        normal: [f64; 3],
        /// Half thickness of the slab (mm), positive.
        tolerance_mm: f64,
    },
}

fn p3(a: [f64; 3]) -> Point3 {
    Point3::new(a[0], a[1], a[2])
}

impl Region {
    /// Distance (mm) from `p` to the region, 0 inside.
    pub fn distance(&self, p: &Point3) -> f64 {
        match *self {
            Region::Sphere { centre, radius_mm } => ((p - p3(centre)).norm() - radius_mm).max(0.0),
            Region::Box { min, max } => {
                let d = Vector3::from_fn(|i, _| (min[i] - p[i]).max(p[i] - max[i]).max(0.0));
                d.norm()
            }
            Region::Plane { point, normal, tolerance_mm } => {
                let n = Vector3::from(normal);
                let n = n / n.norm();
                ((p - p3(point)).dot(&n).abs() - tolerance_mm).max(0.0)
            }
        }
    }

    /// Whether `p` lies in the region.
    pub fn contains(&self, p: &Point3) -> bool {
        self.distance(p) == 0.0
    }

    fn check(&self, file: &str, key: &str) -> Result<(), FeaError> {
        let finite = |a: &[f64]| a.iter().all(|x| x.is_finite());
        let err = |k: &str, p: &str| Err(job_err(file, &format!("{key}.{k}"), p));
        match self {
            Region::Sphere { centre, radius_mm } => {
                if !finite(centre) {
                    return err("sphere.centre", "coordinates must be finite");
                }
                if !(radius_mm.is_finite() && *radius_mm > 0.0) {
                    return err("sphere.radius_mm", &format!("{radius_mm} mm: must be positive"));
                }
            }
            Region::Box { min, max } => {
                if !finite(min) || !finite(max) {
                    return err("box", "coordinates must be finite");
                }
                if (0..3).any(|i| min[i] > max[i]) {
                    return err("box.max", "each coordinate must be at least min's");
                }
            }
            Region::Plane { point, normal, tolerance_mm } => {
                if !finite(point) || !finite(normal) {
                    return err("plane", "coordinates must be finite");
                }
                if Vector3::from(*normal).norm() == 0.0 {
                    return err("plane.normal", "must not be zero");
                }
                if !(tolerance_mm.is_finite() && *tolerance_mm > 0.0) {
                    return err("plane.tolerance_mm", &format!("{tolerance_mm} mm: must be positive"));
                }
            }
        }
        Ok(())
    }
}

/// One body of a job: a closed surface meshed at `size_mm` with one material.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JobBody {
    /// Unique name, used by the boundary conditions and in reports.
    pub name: String,
    /// The surface file (resolved against the job file's folder).
    pub mesh: PathBuf,
    /// Element size (mm).
    pub size_mm: f64,
    /// At least this many elements through the body's thickness (the size shrinks if needed).
    pub min_layers: Option<u32>,
    /// The material.
    pub material: Material,
}

/// A fixed support: the selected nodes may not move along `axes` (x, y, z).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FixedBc {
    /// Its key in the job file (`fixed[0]`).
    pub key: String,
    /// Body index.
    pub body: u32,
    /// Selected region.
    pub region: Region,
    /// Which axes are fixed.
    pub axes: [bool; 3],
}

/// A frictionless support: the selected nodes may not move along `normal`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SlideBc {
    /// Its key (`slide[0]`).
    pub key: String,
    /// Body index.
    pub body: u32,
    /// Selected region.
    pub region: Region,
    /// Support normal (unit).
    pub normal: Vector3,
}

/// A total force spread as a uniform traction over the selected faces.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ForceBc {
    /// Its key (`force[0]`).
    pub key: String,
    /// Body index.
    pub body: u32,
    /// Selected region.
    pub region: Region,
    /// Total force (N).
    pub force_n: Vector3,
}

/// A uniform pressure on the selected faces (positive pushes into the body).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PressureBc {
    /// Its key (`pressure[0]`).
    pub key: String,
    /// Body index.
    pub body: u32,
    /// Selected region.
    pub region: Region,
    /// Pressure (MPa).
    pub pressure_mpa: f64,
}

/// A bonded interface: the slave body's surface nodes within `tolerance_mm` of the master's
/// surface follow it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TieBc {
    /// Its key (`tie[0]`).
    pub key: String,
    /// Slave body index.
    pub slave: u32,
    /// Master body index.
    pub master: u32,
    /// Search tolerance (mm).
    pub tolerance_mm: f64,
}

/// An embedding: the slave body's surface nodes inside the host follow the host's elements.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EmbedBc {
    /// Its key (`embed[0]`).
    pub key: String,
    /// Slave body index.
    pub slave: u32,
    /// Host body index.
    pub host: u32,
}

/// A contact pair (penalty, active set; frictionless or with Coulomb friction).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactBc {
    /// Its key (`contact[0]`).
    pub key: String,
    /// Slave body index.
    pub slave: u32,
    /// Master body index.
    pub master: u32,
    /// Search distance (mm); default half the master's element size.
    pub search_distance_mm: f64,
    /// Penalty (MPa/mm); default 10·E(master)/size(master).
    pub penalty_mpa_per_mm: f64,
    /// Coulomb friction coefficient μ; default 0 (frictionless).
    pub friction: f64,
}

/// A parsed, validated job file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JobFile {
    /// The job file (names it in errors).
    pub file: PathBuf,
    /// Element order (default quadratic).
    pub order: TetOrder,
    /// The bodies, in order (body id = index).
    pub bodies: Vec<JobBody>,
    /// Fixed supports.
    pub fixed: Vec<FixedBc>,
    /// Frictionless supports.
    pub slides: Vec<SlideBc>,
    /// Forces.
    pub forces: Vec<ForceBc>,
    /// Pressures.
    pub pressures: Vec<PressureBc>,
    /// Ties.
    pub ties: Vec<TieBc>,
    /// Embeddings.
    pub embeds: Vec<EmbedBc>,
    /// Contacts.
    pub contacts: Vec<ContactBc>,
    /// The job file's text (hashed into the provenance).
    #[serde(skip)]
    pub source: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawJob {
    version: Option<i64>,
    order: Option<String>,
    #[serde(default)]
    body: Vec<RawBody>,
    #[serde(default)]
    fixed: Vec<RawFixed>,
    #[serde(default)]
    slide: Vec<RawSlide>,
    #[serde(default)]
    force: Vec<RawForce>,
    #[serde(default)]
    pressure: Vec<RawPressure>,
    #[serde(default)]
    tie: Vec<RawTie>,
    #[serde(default)]
    embed: Vec<RawEmbed>,
    #[serde(default)]
    contact: Vec<RawContact>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBody {
    name: String,
    mesh: String,
    size_mm: f64,
    min_layers: Option<i64>,
    material: toml::Value,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFixed {
    body: String,
    region: Region,
    axes: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSlide {
    body: String,
    region: Region,
    normal: [f64; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawForce {
    body: String,
    region: Region,
    force_n: [f64; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPressure {
    body: String,
    region: Region,
    pressure_mpa: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTie {
    slave: String,
    master: String,
    tolerance_mm: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEmbed {
    slave: String,
    host: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawContact {
    slave: String,
    master: String,
    search_distance_mm: Option<f64>,
    penalty_mpa_per_mm: Option<f64>,
    friction: Option<f64>,
}

fn job_err(file: &str, key: &str, problem: impl Into<String>) -> FeaError {
    FeaError::Job { file: file.to_string(), key: key.to_string(), problem: problem.into() }
}

fn map_serde_error(src: &str, file: &str, doc: &toml::de::DeTable<'_>, e: &toml::de::Error) -> FeaError {
    let p = locate_serde_error(src, doc, e);
    match &p.key {
        Some(k) => job_err(file, k, p.message),
        None => FeaError::JobSyntax { file: file.to_string(), problem: p.at_line() },
    }
}

/// The material named `name` (`Ti-6Al-7Nb`, `Ti-grade-1`, `cortical-bone`, `spongiosa`).
pub fn material_by_name(name: &str) -> Option<Material> {
    match name {
        "Ti-6Al-7Nb" => Some(Material::ti6al7nb()),
        "Ti-grade-1" => Some(Material::grade1_titanium()),
        "cortical-bone" => Some(Material::cortical_bone_plate_paper()),
        "spongiosa" => Some(Material::spongiosa_ct_paper()),
        _ => None,
    }
}

fn parse_material(v: &toml::Value, file: &str, key: &str) -> Result<Material, FeaError> {
    const NAMES: &str =
        "Ti-6Al-7Nb, Ti-grade-1, cortical-bone, spongiosa or { name, youngs_mpa, poisson, yield_mpa }";
    match v {
        toml::Value::String(s) => material_by_name(s)
            .ok_or_else(|| job_err(file, key, format!("unknown material {s:?}: expected {NAMES}"))),
        toml::Value::Table(t) => {
            if let Some(k) =
                t.keys().find(|k| !["name", "youngs_mpa", "poisson", "yield_mpa"].contains(&k.as_str()))
            {
                return Err(job_err(
                    file,
                    &format!("{key}.{k}"),
                    "unknown key (expected one of `name`, `youngs_mpa`, `poisson`, `yield_mpa`)",
                ));
            }
            let num = |k: &str, required: bool| -> Result<Option<f64>, FeaError> {
                match t.get(k) {
                    Some(toml::Value::Float(f)) => Ok(Some(*f)),
                    Some(toml::Value::Integer(i)) => Ok(Some(*i as f64)),
                    Some(_) => Err(job_err(file, &format!("{key}.{k}"), "expected a number")),
                    None if required => Err(job_err(file, &format!("{key}.{k}"), "missing")),
                    None => Ok(None),
                }
            };
            let name = match t.get("name") {
                Some(toml::Value::String(s)) => s.clone(),
                Some(_) => return Err(job_err(file, &format!("{key}.name"), "expected a string")),
                None => return Err(job_err(file, &format!("{key}.name"), "missing")),
            };
            let e = num("youngs_mpa", true)?.unwrap_or(0.0);
            let nu = num("poisson", true)?.unwrap_or(0.0);
            let y = num("yield_mpa", false)?;
            Material::new(&name, e, nu, y).map_err(|err| job_err(file, key, err.to_string()))
        }
        _ => Err(job_err(file, key, format!("expected {NAMES}"))),
    }
}

fn parse_axes(s: &str, file: &str, key: &str) -> Result<[bool; 3], FeaError> {
    let mut axes = [false; 3];
    for c in s.chars() {
        let i = match c {
            'x' | 'X' => 0,
            'y' | 'Y' => 1,
            'z' | 'Z' => 2,
            _ => return Err(job_err(file, key, format!("{s:?}: expected letters of \"xyz\""))),
        };
        if axes[i] {
            return Err(job_err(file, key, format!("{s:?}: axis {c} repeated")));
        }
        axes[i] = true;
    }
    if !axes.iter().any(|&a| a) {
        return Err(job_err(file, key, "no axis given (expected letters of \"xyz\")"));
    }
    Ok(axes)
}

/// Reads and parses the job file at `path` (see [`parse_job`]).
pub fn load_job(path: &Path) -> Result<JobFile, FeaError> {
    let src = std::fs::read_to_string(path)
        .map_err(|source| FeaError::Io { path: path.display().to_string(), source })?;
    parse_job(&src, path)
}

/// Parses and validates a job file from text; `path` names it in errors and its folder resolves
/// relative mesh paths (the files are not read here).
pub fn parse_job(src: &str, path: &Path) -> Result<JobFile, FeaError> {
    let file = path.display().to_string();
    let doc = toml::de::DeTable::parse(src).map_err(|e| FeaError::JobSyntax {
        file: file.clone(),
        problem: locate_syntax_error(src, &e).at_line(),
    })?;
    let raw: RawJob = toml::from_str(src).map_err(|e| map_serde_error(src, &file, doc.get_ref(), &e))?;
    let f = file.as_str();
    match raw.version {
        None => {
            return Err(job_err(
                f,
                "version",
                format!("missing (this reader understands version = {JOB_VERSION})"),
            ))
        }
        Some(v) if v != JOB_VERSION => {
            return Err(job_err(
                f,
                "version",
                format!("{v}: this reader understands version = {JOB_VERSION}"),
            ))
        }
        _ => {}
    }
    let order = match raw.order.as_deref() {
        None | Some("quadratic") => TetOrder::Quadratic,
        Some("linear") => TetOrder::Linear,
        Some(o) => return Err(job_err(f, "order", format!("{o:?}: expected \"quadratic\" or \"linear\""))),
    };
    if raw.body.is_empty() {
        return Err(job_err(f, "body", "no [[body]] given"));
    }
    let base = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut bodies: Vec<JobBody> = Vec::new();
    for (i, b) in raw.body.iter().enumerate() {
        let key = |k: &str| format!("body[{i}].{k}");
        if b.name.trim().is_empty() {
            return Err(job_err(f, &key("name"), "must not be empty"));
        }
        if bodies.iter().any(|o| o.name == b.name) {
            return Err(job_err(f, &key("name"), format!("{:?} names two bodies", b.name)));
        }
        if b.mesh.is_empty() {
            return Err(job_err(f, &key("mesh"), "must not be empty"));
        }
        if !(b.size_mm.is_finite() && b.size_mm > 0.0) {
            return Err(job_err(f, &key("size_mm"), format!("{} mm: must be positive", b.size_mm)));
        }
        let min_layers = match b.min_layers {
            None => None,
            Some(n) if (1..=1000).contains(&n) => Some(n as u32),
            Some(n) => return Err(job_err(f, &key("min_layers"), format!("{n}: must be 1 to 1000"))),
        };
        let mp = Path::new(&b.mesh);
        let mesh = if mp.is_absolute() { mp.to_path_buf() } else { base.join(mp) };
        bodies.push(JobBody {
            name: b.name.clone(),
            mesh,
            size_mm: b.size_mm,
            min_layers,
            material: parse_material(&b.material, f, &key("material"))?,
        });
    }
    let body_id = |name: &str, key: &str| -> Result<u32, FeaError> {
        bodies.iter().position(|b| b.name == name).map(|i| i as u32).ok_or_else(|| {
            let names: Vec<&str> = bodies.iter().map(|b| b.name.as_str()).collect();
            job_err(f, key, format!("no body named {name:?} (bodies: {})", names.join(", ")))
        })
    };
    let vec3 = |a: [f64; 3], key: &str, nonzero: bool| -> Result<Vector3, FeaError> {
        let v = Vector3::from(a);
        if !a.iter().all(|x| x.is_finite()) {
            return Err(job_err(f, key, "components must be finite"));
        }
        if nonzero && v.norm() == 0.0 {
            return Err(job_err(f, key, "must not be zero"));
        }
        Ok(v)
    };
    let pair = |a: &str, b: &str, k: &str, ka: &str, kb: &str| -> Result<(u32, u32), FeaError> {
        let (s, m) = (body_id(a, &format!("{k}.{ka}"))?, body_id(b, &format!("{k}.{kb}"))?);
        if s == m {
            return Err(job_err(f, &format!("{k}.{kb}"), format!("{b:?} is also the {ka}")));
        }
        Ok((s, m))
    };
    let mut job = JobFile {
        file: path.to_path_buf(),
        order,
        bodies: Vec::new(),
        fixed: Vec::new(),
        slides: Vec::new(),
        forces: Vec::new(),
        pressures: Vec::new(),
        ties: Vec::new(),
        embeds: Vec::new(),
        contacts: Vec::new(),
        source: src.to_string(),
    };
    for (i, r) in raw.fixed.iter().enumerate() {
        let k = format!("fixed[{i}]");
        r.region.check(f, &format!("{k}.region"))?;
        let axes = parse_axes(r.axes.as_deref().unwrap_or("xyz"), f, &format!("{k}.axes"))?;
        job.fixed.push(FixedBc {
            body: body_id(&r.body, &format!("{k}.body"))?,
            region: r.region,
            axes,
            key: k,
        });
    }
    for (i, r) in raw.slide.iter().enumerate() {
        let k = format!("slide[{i}]");
        r.region.check(f, &format!("{k}.region"))?;
        let n = vec3(r.normal, &format!("{k}.normal"), true)?;
        job.slides.push(SlideBc {
            body: body_id(&r.body, &format!("{k}.body"))?,
            region: r.region,
            normal: n / n.norm(),
            key: k,
        });
    }
    for (i, r) in raw.force.iter().enumerate() {
        let k = format!("force[{i}]");
        r.region.check(f, &format!("{k}.region"))?;
        let force_n = vec3(r.force_n, &format!("{k}.force_n"), false)?;
        job.forces.push(ForceBc {
            body: body_id(&r.body, &format!("{k}.body"))?,
            region: r.region,
            force_n,
            key: k,
        });
    }
    for (i, r) in raw.pressure.iter().enumerate() {
        let k = format!("pressure[{i}]");
        r.region.check(f, &format!("{k}.region"))?;
        if !r.pressure_mpa.is_finite() {
            return Err(job_err(f, &format!("{k}.pressure_mpa"), "must be finite"));
        }
        job.pressures.push(PressureBc {
            body: body_id(&r.body, &format!("{k}.body"))?,
            region: r.region,
            pressure_mpa: r.pressure_mpa,
            key: k,
        });
    }
    for (i, r) in raw.tie.iter().enumerate() {
        let k = format!("tie[{i}]");
        let (s, m) = pair(&r.slave, &r.master, &k, "slave", "master")?;
        let tol = match r.tolerance_mm {
            Some(t) if !(t.is_finite() && t > 0.0) => {
                return Err(job_err(f, &format!("{k}.tolerance_mm"), format!("{t} mm: must be positive")))
            }
            Some(t) => t,
            None => 0.5 * bodies[s as usize].size_mm.max(bodies[m as usize].size_mm),
        };
        job.ties.push(TieBc { key: k, slave: s, master: m, tolerance_mm: tol });
    }
    for (i, r) in raw.embed.iter().enumerate() {
        let k = format!("embed[{i}]");
        let (s, h) = pair(&r.slave, &r.host, &k, "slave", "host")?;
        job.embeds.push(EmbedBc { key: k, slave: s, host: h });
    }
    for (i, r) in raw.contact.iter().enumerate() {
        let k = format!("contact[{i}]");
        let (s, m) = pair(&r.slave, &r.master, &k, "slave", "master")?;
        let positive = |v: Option<f64>, name: &str, default: f64| -> Result<f64, FeaError> {
            match v {
                Some(x) if !(x.is_finite() && x > 0.0) => {
                    Err(job_err(f, &format!("{k}.{name}"), format!("{x}: must be positive")))
                }
                Some(x) => Ok(x),
                None => Ok(default),
            }
        };
        let mb = &bodies[m as usize];
        job.contacts.push(ContactBc {
            search_distance_mm: positive(r.search_distance_mm, "search_distance_mm", 0.5 * mb.size_mm)?,
            penalty_mpa_per_mm: positive(
                r.penalty_mpa_per_mm,
                "penalty_mpa_per_mm",
                10.0 * mb.material.youngs_mpa / mb.size_mm,
            )?,
            friction: match r.friction {
                Some(x) if !(x.is_finite() && x >= 0.0) => {
                    return Err(job_err(f, &format!("{k}.friction"), format!("{x}: must be ≥ 0")))
                }
                Some(x) => x,
                None => 0.0,
            },
            key: k,
            slave: s,
            master: m,
        });
    }
    job.bodies = bodies;
    Ok(job)
}

/// Options of [`mesh_volume`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VolumeMeshOptions {
    /// Element size (mm).
    pub size_mm: f64,
    /// At least this many elements through the thickness.
    pub min_layers: Option<u32>,
    /// Element order.
    pub order: TetOrder,
    /// Body id of every element.
    pub body: u32,
}

/// What [`mesh_volume`] made.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VolumeMeshReport {
    /// Element order.
    pub order: TetOrder,
    /// Elements.
    pub elements: usize,
    /// Nodes (corner and, for quadratic meshes, mid-edge).
    pub nodes: usize,
    /// The mesher's report (linear mesh, its quality included).
    pub meshing: MeshingReport,
    /// The quadratic conversion, if any.
    pub quadratic: Option<QuadraticReport>,
    /// Quality of the final mesh (for quadratic meshes with the scaled Jacobian of the curved elements).
    pub quality: QualityReport,
}

/// Meshes a closed surface: isosurface stuffing, then 10-node elements with boundary mid nodes
/// projected onto `surface` when `opts.order` is quadratic.
pub fn mesh_volume(
    surface: &TriMesh,
    opts: &VolumeMeshOptions,
    progress: &dyn Progress,
) -> Result<(TetMesh, VolumeMeshReport), FeaError> {
    let so = StuffingOptions {
        body: opts.body,
        min_layers: opts.min_layers,
        ..StuffingOptions::new(opts.size_mm)
    };
    let (lin, meshing) = tetrahedralize(surface, &so, progress)?;
    let (mesh, quadratic) = match opts.order {
        TetOrder::Linear => (lin, None),
        TetOrder::Quadratic => {
            let (q, r) = to_quadratic(&lin, Some(surface))?;
            (q, Some(r))
        }
    };
    let quality = mesh_quality(&mesh);
    let report = VolumeMeshReport {
        order: opts.order,
        elements: mesh.num_elements(),
        nodes: mesh.num_nodes(),
        meshing,
        quadratic,
        quality,
    };
    Ok((mesh, report))
}

/// One body's meshing in a job.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JobBodyReport {
    /// Body name.
    pub name: String,
    /// Its material.
    pub material: Material,
    /// The surface file.
    pub mesh_file: String,
    /// The surface's triangles.
    pub surface_triangles: usize,
    /// The volume mesh.
    pub mesh: VolumeMeshReport,
}

/// What one boundary condition selected and applied.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundaryReport {
    /// Its key (`fixed[0]`).
    pub key: String,
    /// Body name.
    pub body: String,
    /// Selected surface nodes.
    pub nodes: usize,
    /// Selected surface faces (loads only).
    pub faces: usize,
    /// Area of the selected faces (mm², loads only).
    pub area_mm2: Option<f64>,
    /// Resultant of the applied nodal forces (N, loads only).
    pub force_n: Option<[f64; 3]>,
}

/// Maximum stress and safety factor of one body.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BodyMaximum {
    /// Body name.
    pub body: String,
    /// Maximum nodal (averaged) von Mises stress (MPa).
    pub max_von_mises_mpa: f64,
    /// Where (mm).
    pub location_mm: [f64; 3],
    /// Maximum element (integration-point) von Mises stress (MPa).
    pub max_element_von_mises_mpa: f64,
    /// Maximum displacement magnitude (mm).
    pub max_displacement_mm: f64,
    /// Yield strength (MPa), if the material has one.
    pub yield_mpa: Option<f64>,
    /// Yield over the larger of the nodal and element maxima (the conservative one).
    pub safety_factor: Option<f64>,
}

/// The report of [`run_job`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JobReport {
    /// Element order.
    pub order: TetOrder,
    /// Per body: meshing and quality.
    pub bodies: Vec<JobBodyReport>,
    /// Nodes of the assembly.
    pub nodes: usize,
    /// Elements of the assembly.
    pub elements: usize,
    /// Degrees of freedom (3 per node).
    pub dof: usize,
    /// Per boundary condition: what it selected.
    pub boundary: Vec<BoundaryReport>,
    /// Ties.
    pub ties: Vec<TieReport>,
    /// Embeddings.
    pub embeds: Vec<EmbedReport>,
    /// Contact iterations, if any pair.
    pub contact: Option<ContactReport>,
    /// Sum of the applied forces (N).
    pub applied_force_n: [f64; 3],
    /// The solver's report.
    pub solve: SolveReport,
    /// Per body: maxima and safety factors.
    pub maxima: Vec<BodyMaximum>,
    /// Smallest safety factor over the bodies with a yield strength.
    pub min_safety_factor: Option<f64>,
    /// Maximum displacement magnitude over the model (mm).
    pub max_displacement_mm: f64,
    /// Wall time of each stage (s).
    pub timings_s: Vec<(String, f64)>,
    /// Whole job (s).
    pub total_s: f64,
    /// Provenance: version, job and surface hashes, parameters.
    pub provenance: Provenance,
}

/// Everything [`run_job`] built, for the exports.
#[derive(Debug, Clone)]
pub struct JobOutcome {
    /// The model.
    pub model: Model,
    /// Its solution.
    pub solution: Solution,
    /// Stresses.
    pub stresses: StressField,
    /// The results report.
    pub results: ResultsReport,
    /// The job report.
    pub report: JobReport,
    /// The contact pairs (for the `.inp` export).
    pub contact_pairs: Vec<ContactPair>,
}

fn secs(t: Instant) -> f64 {
    t.elapsed().as_secs_f64()
}

/// Meshes, assembles and solves `job` (see the module documentation).
pub fn run_job(
    job: &JobFile,
    solve_opts: &SolveOptions,
    progress: &dyn Progress,
) -> Result<JobOutcome, FeaError> {
    let t0 = Instant::now();
    let f = job.file.display().to_string();
    let mut timings = Vec::new();
    let mut prov = Provenance::new("fea run", serde_json::json!({ "job": job, "solver": solve_opts }))
        .with_input(&f, job.source.as_bytes());

    // Surfaces and volume meshes.
    let t = Instant::now();
    let mut mesh: Option<TetMesh> = None;
    let mut body_reports = Vec::new();
    for (i, b) in job.bodies.iter().enumerate() {
        progress.stage(&format!("meshing {}", b.name), 0);
        let name = b.mesh.display().to_string();
        let key = format!("body[{i}].mesh");
        let bytes = std::fs::read(&b.mesh).map_err(|e| job_err(&f, &key, format!("{name}: {e}")))?;
        let surface =
            jawcad_meshio::read_mesh_bytes(&bytes, &name, jawcad_meshio::MeshFormat::from_path(&b.mesh))
                .map_err(|e| job_err(&f, &key, e.to_string()))?;
        prov = prov.with_input(&name, &bytes);
        let opts =
            VolumeMeshOptions { size_mm: b.size_mm, min_layers: b.min_layers, order: job.order, body: 0 };
        let (m, rep) = mesh_volume(&surface, &opts, progress)
            .map_err(|e| job_err(&f, &format!("body[{i}]"), format!("meshing {name}: {e}")))?;
        match &mut mesh {
            None => mesh = Some(m),
            Some(all) => {
                all.append(&m, i as u32)?;
            }
        }
        body_reports.push(JobBodyReport {
            name: b.name.clone(),
            material: b.material.clone(),
            mesh_file: name,
            surface_triangles: surface.triangles().len(),
            mesh: rep,
        });
    }
    let mesh = mesh.ok_or_else(|| job_err(&f, "body", "no [[body]] given"))?;
    timings.push(("volume meshing".to_string(), secs(t)));

    // Model, supports, loads, interfaces.
    let t = Instant::now();
    let bodies: Vec<Body> =
        job.bodies.iter().map(|b| Body { name: b.name.clone(), material: b.material.clone() }).collect();
    let mut model = Model::new(mesh, bodies)?;
    let nb = job.bodies.len();
    let mut faces_of: Vec<Vec<BoundaryFace>> = vec![Vec::new(); nb];
    for face in boundary_faces(&model.mesh) {
        faces_of[model.mesh.body()[face.element as usize] as usize].push(face);
    }
    let nodes_of: Vec<Vec<u32>> = faces_of
        .iter()
        .map(|fs| {
            let mut v: Vec<u32> =
                fs.iter().flat_map(|f| f.corners.into_iter().chain(f.mids.into_iter().flatten())).collect();
            v.sort_unstable();
            v.dedup();
            v
        })
        .collect();
    let pos = model.mesh.nodes().to_vec();
    let select_nodes = |body: u32, region: &Region, key: &str| -> Result<Vec<u32>, FeaError> {
        let all = &nodes_of[body as usize];
        let sel: Vec<u32> = all.iter().copied().filter(|&v| region.contains(&pos[v as usize])).collect();
        if sel.is_empty() {
            let d = all.iter().map(|&v| region.distance(&pos[v as usize])).fold(f64::INFINITY, f64::min);
            return Err(job_err(
                &f,
                &format!("{key}.region"),
                format!(
                    "no surface node of body {:?} in the region; the nearest is {d:.3} mm outside",
                    job.bodies[body as usize].name
                ),
            ));
        }
        Ok(sel)
    };
    let select = |body: u32, region: &Region, key: &str| -> Result<Vec<BoundaryFace>, FeaError> {
        let sel: Vec<BoundaryFace> = faces_of[body as usize]
            .iter()
            .copied()
            .filter(|fc| fc.corners.iter().all(|&c| region.contains(&pos[c as usize])))
            .collect();
        if sel.is_empty() {
            return Err(job_err(
                &f,
                &format!("{key}.region"),
                format!(
                    "no surface face of body {:?} lies wholly in the region (all three corners inside)",
                    job.bodies[body as usize].name
                ),
            ));
        }
        Ok(sel)
    };
    let area = |faces: &[BoundaryFace]| -> f64 {
        faces
            .iter()
            .map(|fc| {
                let [a, b, c] = fc.corners.map(|v| pos[v as usize]);
                0.5 * (b - a).cross(&(c - a)).norm()
            })
            .sum()
    };
    let face_nodes = |faces: &[BoundaryFace]| -> usize {
        let mut v: Vec<u32> =
            faces.iter().flat_map(|f| f.corners.into_iter().chain(f.mids.into_iter().flatten())).collect();
        v.sort_unstable();
        v.dedup();
        v.len()
    };
    let sum = |nf: &[crate::NodalForce]| -> [f64; 3] {
        let s = nf.iter().fold(Vector3::zeros(), |s, x| s + x.force_n);
        [s.x, s.y, s.z]
    };
    let body_name = |b: u32| job.bodies[b as usize].name.clone();
    let mut boundary = Vec::new();
    for bc in &job.fixed {
        let nodes = select_nodes(bc.body, &bc.region, &bc.key)?;
        for &v in &nodes {
            for axis in 0..3u8 {
                if bc.axes[axis as usize] {
                    model.fixed.push(FixedDof { node: v, axis, value_mm: 0.0 });
                }
            }
        }
        boundary.push(BoundaryReport {
            key: bc.key.clone(),
            body: body_name(bc.body),
            nodes: nodes.len(),
            faces: 0,
            area_mm2: None,
            force_n: None,
        });
    }
    for bc in &job.slides {
        let nodes = select_nodes(bc.body, &bc.region, &bc.key)?;
        model.normal_supports.extend(nodes.iter().map(|&v| NormalSupport { node: v, normal: bc.normal }));
        boundary.push(BoundaryReport {
            key: bc.key.clone(),
            body: body_name(bc.body),
            nodes: nodes.len(),
            faces: 0,
            area_mm2: None,
            force_n: None,
        });
    }
    for bc in &job.forces {
        let faces = select(bc.body, &bc.region, &bc.key)?;
        // Consistent forces of the traction `force_n` per unit area sum to force_n · A (A the
        // curved faces' area); dividing by A gives the uniform traction with resultant force_n.
        let unit = traction_loads(&model.mesh, &faces, |_, _| bc.force_n);
        let s = Vector3::from(sum(&unit));
        let a_int = if bc.force_n.norm() > 0.0 { s.norm() / bc.force_n.norm() } else { 1.0 };
        let nf: Vec<crate::NodalForce> = unit
            .into_iter()
            .map(|mut x| {
                x.force_n /= a_int;
                x
            })
            .collect();
        boundary.push(BoundaryReport {
            key: bc.key.clone(),
            body: body_name(bc.body),
            nodes: face_nodes(&faces),
            faces: faces.len(),
            area_mm2: Some(area(&faces)),
            force_n: Some(sum(&nf)),
        });
        model.forces.extend(nf);
    }
    for bc in &job.pressures {
        let faces = select(bc.body, &bc.region, &bc.key)?;
        let nf = pressure_loads(&model.mesh, &faces, bc.pressure_mpa);
        boundary.push(BoundaryReport {
            key: bc.key.clone(),
            body: body_name(bc.body),
            nodes: face_nodes(&faces),
            faces: faces.len(),
            area_mm2: Some(area(&faces)),
            force_n: Some(sum(&nf)),
        });
        model.forces.extend(nf);
    }
    let mut embeds = Vec::new();
    for e in &job.embeds {
        let r = add_embedded(&mut model, e.slave, e.host, &EmbedOptions::default())
            .map_err(|err| job_err(&f, &e.key, err.to_string()))?;
        if r.embedded == 0 {
            return Err(job_err(
                &f,
                &e.key,
                format!("no surface node of {:?} lies inside {:?}", body_name(e.slave), body_name(e.host)),
            ));
        }
        embeds.push(r);
    }
    let mut ties = Vec::new();
    for tb in &job.ties {
        let r = add_tie(&mut model, tb.slave, tb.master, &TieOptions { tolerance_mm: tb.tolerance_mm })
            .map_err(|err| job_err(&f, &tb.key, err.to_string()))?;
        if r.tied_nodes == 0 {
            return Err(job_err(
                &f,
                &tb.key,
                format!(
                    "no surface node of {:?} within {} mm of {:?}",
                    body_name(tb.slave),
                    tb.tolerance_mm,
                    body_name(tb.master)
                ),
            ));
        }
        ties.push(r);
    }
    let contact_pairs: Vec<ContactPair> = job
        .contacts
        .iter()
        .map(|c| ContactPair {
            slave_body: c.slave,
            master_body: c.master,
            search_distance_mm: c.search_distance_mm,
            penalty_mpa_per_mm: c.penalty_mpa_per_mm,
            max_normal_angle_deg: 60.0,
            friction_coefficient: c.friction,
        })
        .collect();
    timings.push(("model".to_string(), secs(t)));

    let t = Instant::now();
    let (solution, contact) = if contact_pairs.is_empty() {
        (solve(&model, solve_opts, progress)?, None)
    } else {
        let spec = ContactSpec { pairs: contact_pairs.clone(), max_iterations: 8 };
        let (s, r) = solve_with_contact(&model, &spec, solve_opts, progress)?;
        (s, Some(r))
    };
    timings.push(("solve".to_string(), secs(t)));

    let t = Instant::now();
    let stresses = stress_field(&model, &solution.displacement_mm)?;
    let results = results_report(&model, &solution.displacement_mm, &stresses);
    timings.push(("stresses".to_string(), secs(t)));

    let maxima: Vec<BodyMaximum> = results
        .bodies
        .iter()
        .map(|r| BodyMaximum {
            body: r.name.clone(),
            max_von_mises_mpa: r.max_nodal_von_mises_mpa,
            location_mm: r.max_node_position_mm,
            max_element_von_mises_mpa: r.max_element_von_mises_mpa,
            max_displacement_mm: r.max_displacement_mm,
            yield_mpa: r.yield_mpa,
            safety_factor: r.safety_factor,
        })
        .collect();
    let total = model.total_force_n();
    let report = JobReport {
        order: job.order,
        bodies: body_reports,
        nodes: model.mesh.num_nodes(),
        elements: model.mesh.num_elements(),
        dof: model.num_dofs(),
        boundary,
        ties,
        embeds,
        contact,
        applied_force_n: [total.x, total.y, total.z],
        solve: solution.report.clone(),
        maxima,
        min_safety_factor: results.min_safety_factor,
        max_displacement_mm: results.max_displacement_mm,
        timings_s: timings,
        total_s: secs(t0),
        provenance: prov,
    };
    Ok(JobOutcome { model, solution, stresses, results, report, contact_pairs })
}
