//! The plate case file: TOML, `version = 1`, schema documented in `docs/case-file.md` and in the
//! commented [`template`] (`jawcad plate init` writes it).
//!
//! A case names the bone mesh, the three point lists (C1 the sweep path, C2 the guide curve, the
//! screw holes; each a 3D Slicer `.mrk.json` or MeshLab `.pp` file, or inline points) and the plate
//! parameters of the plate paper (width, thickness, smoothing parameter P, points per interval q,
//! hole diameter d, boss diameter D, countersink φ, Ø, h, β) plus jawcad's own (placement, clearance,
//! section spacing, parametrisation). Every key can be overridden by a command-line flag through
//! [`CaseOverrides`], so a plate can be designed with no case file at all ([`from_overrides`]).
//!
//! Parsing is serde + `toml` with `deny_unknown_fields`; serde's messages are mapped to the dotted key
//! they concern by locating the error's byte span in the spanned document tree. Every value is then
//! checked against its documented range; each error is a [`PlateError::Case`] naming the file and
//! the dotted key (`countersink.head_angle_deg`), and TOML syntax errors are
//! [`PlateError::CaseSyntax`] with line and column.
//!
//! Frames: points are in the bone mesh's own frame, which Slicer markups call LPS. Files carry their
//! frame (RAS is converted to LPS when read); inline points are LPS unless `points.frame = "RAS"`.
//!
//! ```
//! use jawcad_plate::case::{from_overrides, load_points, parse_case, CaseOverrides, Placement};
//! use std::path::Path;
//! let src = r#"
//! version = 1
//! bone = "jaw.obj"
//! [points]
//! c1 = [[0, 0, 0], [10, 0, 0], [20, 5, 0]]
//! holes = [[10, 0, 0]]
//! [plate]
//! width_mm = 4.62
//! thickness_mm = 2.0
//! [holes]
//! diameter_mm = 2.4
//! boss_diameter_mm = 7.0
//! "#;
//! let case = parse_case(src, Path::new("cases/left/case.toml")).unwrap();
//! // A flag overrides the file.
//! let flags = CaseOverrides { thickness_mm: Some(2.5), ..Default::default() };
//! let r = from_overrides(Some(case), &flags).unwrap();
//! assert_eq!(r.bone, Path::new("cases/left/jaw.obj"));
//! assert_eq!((r.params.width_mm, r.params.thickness_mm), (4.62, 2.5));
//! assert_eq!(r.params.placement, Placement::Seated);
//! assert_eq!(load_points(&r.c1, "c1").unwrap().len(), 3);
//! // Out-of-range values name their key.
//! let bad = CaseOverrides { width_mm: Some(40.0), ..Default::default() };
//! let e = from_overrides(Some(parse_case(src, Path::new("case.toml")).unwrap()), &bad).unwrap_err();
//! assert!(e.to_string().starts_with("command line: key 'plate.width_mm': 40 mm is out of range"));
//! ```

use crate::PlateError;
use jawcad_core::toml_diag::{line_col, locate_serde_error, locate_syntax_error};
use jawcad_core::Point3;
use jawcad_meshio::{read_point_list, CoordinateSystem, MarkupSelect, MeshFormat, PointFormat};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The case-file version this reader understands.
pub const CASE_VERSION: i64 = 1;

/// Every key of the case file, dotted.
pub const CASE_KEYS: &[&str] = &[
    "version",
    "bone",
    "points.c1",
    "points.c2",
    "points.holes",
    "points.frame",
    "plate.width_mm",
    "plate.thickness_mm",
    "plate.placement",
    "plate.clearance_mm",
    "plate.end_holes",
    "spline.smoothing",
    "spline.points_per_interval",
    "spline.parametrisation",
    "spline.section_spacing_mm",
    "holes.diameter_mm",
    "holes.boss_diameter_mm",
    "countersink.shaft_diameter_mm",
    "countersink.head_diameter_mm",
    "countersink.head_height_mm",
    "countersink.head_angle_deg",
    "output.format",
];

/// The `file` of errors about flags (values given in [`CaseOverrides`]).
pub const COMMAND_LINE: &str = "command line";

/// Where the plate sits relative to the bone surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Placement {
    /// The plate's inner face lies on the bone surface at `clearance_mm` (jawcad's default).
    #[default]
    Seated,
    /// The plate's mid-surface follows C1, half buried in the bone (the paper).
    Centered,
}

/// The parameter against which each coordinate of the picks is smoothed (the spline crate's own type:
/// `index`, the paper's ns = 1..n, or `chord`).
pub use jawcad_spline::Parametrisation;

/// The plate file's format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Default)]
pub enum OutputFormat {
    /// Binary STL.
    #[default]
    #[serde(rename = "stl")]
    Stl,
    /// ASCII STL.
    #[serde(rename = "stl-ascii")]
    StlAscii,
    /// 3MF.
    #[serde(rename = "3mf")]
    ThreeMf,
}

impl OutputFormat {
    /// The mesh writer's format.
    pub fn mesh_format(self) -> MeshFormat {
        match self {
            OutputFormat::Stl => MeshFormat::StlBinary,
            OutputFormat::StlAscii => MeshFormat::StlAscii,
            OutputFormat::ThreeMf => MeshFormat::ThreeMf,
        }
    }

    /// The name used in the case file: `stl`, `stl-ascii` or `3mf`.
    pub fn name(self) -> &'static str {
        match self {
            OutputFormat::Stl => "stl",
            OutputFormat::StlAscii => "stl-ascii",
            OutputFormat::ThreeMf => "3mf",
        }
    }

    /// Parses `stl`, `stl-ascii` or `3mf`.
    pub fn from_name(s: &str) -> Option<OutputFormat> {
        match s {
            "stl" => Some(OutputFormat::Stl),
            "stl-ascii" => Some(OutputFormat::StlAscii),
            "3mf" => Some(OutputFormat::ThreeMf),
            _ => None,
        }
    }
}

impl Placement {
    /// Parses `seated` or `centered`.
    pub fn from_name(s: &str) -> Option<Placement> {
        match s {
            "seated" => Some(Placement::Seated),
            "centered" => Some(Placement::Centered),
            _ => None,
        }
    }
}

/// The countersunk screw-hole cutter (the paper's φ, Ø, h, β; its height H is the plate's
/// thickness plus margins, chosen by the cutter).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Countersink {
    /// Shaft diameter φ (mm): the through hole.
    pub shaft_diameter_mm: f64,
    /// Head diameter Ø (mm) at the plate's outer face.
    pub head_diameter_mm: f64,
    /// Head height h (mm): depth of the countersink from the outer face.
    pub head_height_mm: f64,
    /// Head angle β (degrees): the countersink cone's full included angle.
    pub head_angle_deg: f64,
}

/// Every parameter of a plate design, validated (see [`PlateParams::validate`] for the ranges).
/// Lengths in mm, angles in degrees.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlateParams {
    /// Plate width (mm), across the path (the paper: 4.62).
    pub width_mm: f64,
    /// Plate thickness (mm), normal to the bone (the paper: 2.0).
    pub thickness_mm: f64,
    /// Seated on the bone (default) or centred on C1 (the paper).
    pub placement: Placement,
    /// Gap between the plate's inner face and the bone (mm), seated placement only.
    pub clearance_mm: f64,
    /// Whether a hole (with its boss) is added at each end of C1, as the paper does.
    pub end_holes: bool,
    /// csaps smoothing parameter P in [0, 1]; `None`: csaps's own choice.
    pub smoothing: Option<f64>,
    /// Points per interval q of the cubic-spline interpolation through the picks.
    pub points_per_interval: usize,
    /// Parameter of the per-coordinate smoothing.
    pub parametrisation: Parametrisation,
    /// Spacing of the swept sections along C1 (mm).
    pub section_spacing_mm: f64,
    /// Screw hole diameter d (mm).
    pub hole_diameter_mm: f64,
    /// Boss (disc) diameter D around each hole (mm), Eqs. 14–15.
    pub boss_diameter_mm: f64,
    /// The countersunk cutter.
    pub countersink: Countersink,
}

/// The four clinical parameters that have no neutral default.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClinicalParams {
    /// Plate width (mm).
    pub width_mm: f64,
    /// Plate thickness (mm).
    pub thickness_mm: f64,
    /// Screw hole diameter d (mm).
    pub hole_diameter_mm: f64,
    /// Boss diameter D (mm).
    pub boss_diameter_mm: f64,
}

/// Where a point list comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum PointSource {
    /// A 3D Slicer markups (`.mrk.json`) or MeshLab picked-points (`.pp`) file.
    File {
        /// The file (resolved against the case file's folder when it came from one).
        path: PathBuf,
        /// Which markup of a file holding several.
        select: MarkupSelect,
    },
    /// Points written in the case file (or built by a program).
    Inline {
        /// The points, in `frame`.
        points: Vec<Point3>,
        /// Their frame; RAS is converted to LPS by [`load_points`].
        frame: CoordinateSystem,
    },
}

impl PointSource {
    /// A file source with no markup selection.
    pub fn file(path: impl Into<PathBuf>) -> PointSource {
        PointSource::File { path: path.into(), select: MarkupSelect::Only }
    }

    /// Parses a flag's value: `FILE`, or `FILE#NAME` to pick the markup named `NAME` from a Slicer
    /// file holding several.
    pub fn parse_flag(s: &str) -> PointSource {
        match s.rsplit_once('#') {
            Some((path, name)) if !path.is_empty() && !name.is_empty() => {
                PointSource::File { path: path.into(), select: MarkupSelect::Name(name.to_string()) }
            }
            _ => PointSource::file(s),
        }
    }

    /// The file, for a file source.
    pub fn path(&self) -> Option<&Path> {
        match self {
            PointSource::File { path, .. } => Some(path),
            PointSource::Inline { .. } => None,
        }
    }
}

/// Every key of the case file as an option: the values of a case file ([`CaseFile::values`]) or the
/// command-line flags that override them. `None` leaves the key to the file, then to its default.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CaseOverrides {
    /// `bone`: the bone mesh.
    pub bone: Option<PathBuf>,
    /// `points.c1`: the sweep path.
    pub c1: Option<PointSource>,
    /// `points.c2`: the guide curve.
    pub c2: Option<PointSource>,
    /// Ignore any C2 (C2-free mode: the tilt follows the bone normal), e.g. `--no-c2`.
    pub no_c2: bool,
    /// `points.holes`: the screw holes.
    pub holes: Option<PointSource>,
    /// `plate.width_mm`.
    pub width_mm: Option<f64>,
    /// `plate.thickness_mm`.
    pub thickness_mm: Option<f64>,
    /// `plate.placement`.
    pub placement: Option<Placement>,
    /// `plate.clearance_mm`.
    pub clearance_mm: Option<f64>,
    /// `plate.end_holes`.
    pub end_holes: Option<bool>,
    /// `spline.smoothing`.
    pub smoothing: Option<f64>,
    /// `spline.points_per_interval`.
    pub points_per_interval: Option<i64>,
    /// `spline.parametrisation`.
    pub parametrisation: Option<Parametrisation>,
    /// `spline.section_spacing_mm`.
    pub section_spacing_mm: Option<f64>,
    /// `holes.diameter_mm`.
    pub hole_diameter_mm: Option<f64>,
    /// `holes.boss_diameter_mm`.
    pub boss_diameter_mm: Option<f64>,
    /// `countersink.shaft_diameter_mm`.
    pub shaft_diameter_mm: Option<f64>,
    /// `countersink.head_diameter_mm`.
    pub head_diameter_mm: Option<f64>,
    /// `countersink.head_height_mm`.
    pub head_height_mm: Option<f64>,
    /// `countersink.head_angle_deg`.
    pub head_angle_deg: Option<f64>,
    /// `output.format`.
    pub format: Option<OutputFormat>,
}

/// A parsed case file: every key it sets, each checked against its range, paths resolved against
/// the case file's folder. Keys it leaves out are `None`.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseFile {
    /// The case file.
    pub path: PathBuf,
    /// Its values.
    pub values: CaseOverrides,
    /// The sections other crates read (`biomech`, `fea`), kept as parsed TOML for them to check
    /// with their own keyed errors.
    pub sections: std::collections::BTreeMap<String, toml::Value>,
}

/// A complete, validated design request: the case file's values with the flags applied and the
/// defaults filled in.
#[derive(Clone, Debug, PartialEq)]
pub struct ResolvedCase {
    /// The case file, when there was one.
    pub case_file: Option<PathBuf>,
    /// The bone mesh.
    pub bone: PathBuf,
    /// C1, the sweep path.
    pub c1: PointSource,
    /// C2, the guide curve; `None`: C2-free mode.
    pub c2: Option<PointSource>,
    /// The screw holes.
    pub holes: PointSource,
    /// The plate parameters.
    pub params: PlateParams,
    /// The plate file's format.
    pub output_format: OutputFormat,
    /// Every input file (case file, bone, point files), each once, in that order: for provenance.
    pub source_files: Vec<PathBuf>,
}

// ---------------------------------------------------------------------------------------------
// Ranges and defaults
// ---------------------------------------------------------------------------------------------

/// Inclusive range and unit of a numeric key.
fn range_of(key: &str) -> Option<(f64, f64, &'static str)> {
    Some(match key {
        "plate.width_mm" => (1.0, 20.0, " mm"),
        "plate.thickness_mm" => (0.3, 6.0, " mm"),
        "plate.clearance_mm" => (0.0, 5.0, " mm"),
        "spline.smoothing" => (0.0, 1.0, ""),
        "spline.points_per_interval" => (1.0, 200.0, ""),
        "spline.section_spacing_mm" => (0.01, 5.0, " mm"),
        "holes.diameter_mm" => (0.5, 10.0, " mm"),
        "holes.boss_diameter_mm" => (1.0, 30.0, " mm"),
        "countersink.shaft_diameter_mm" => (0.5, 10.0, " mm"),
        "countersink.head_diameter_mm" => (0.5, 20.0, " mm"),
        "countersink.head_height_mm" => (0.05, 6.0, " mm"),
        "countersink.head_angle_deg" => (30.0, 150.0, "°"),
        _ => return None,
    })
}

/// Default points per interval q.
pub const DEFAULT_POINTS_PER_INTERVAL: usize = 10;
/// Default section spacing along C1 (mm).
pub const DEFAULT_SECTION_SPACING_MM: f64 = 0.3;
/// Default countersink head angle β (degrees): the common 90° countersink.
pub const DEFAULT_HEAD_ANGLE_DEG: f64 = 90.0;
/// Default head diameter Ø as a multiple of the shaft diameter (4.2 mm for 2.4 mm screws).
pub const DEFAULT_HEAD_TO_SHAFT: f64 = 1.75;
/// Default head height h as a fraction of the plate thickness.
pub const DEFAULT_HEAD_HEIGHT_TO_THICKNESS: f64 = 0.5;

fn case_err(file: &str, key: &str, problem: impl Into<String>) -> PlateError {
    PlateError::Case { file: file.to_string(), key: key.to_string(), problem: problem.into() }
}

fn check_num(file: &str, key: &str, v: f64) -> Result<(), PlateError> {
    if !v.is_finite() {
        return Err(case_err(file, key, format!("{v} is not a finite number")));
    }
    if let Some((lo, hi, unit)) = range_of(key) {
        if !(lo..=hi).contains(&v) {
            return Err(case_err(
                file,
                key,
                format!("{v}{unit} is out of range: expected {lo} to {hi}{unit}"),
            ));
        }
    }
    Ok(())
}

impl PlateParams {
    /// Parameters with every default applied to the four clinical values; validated.
    pub fn from_clinical(c: &ClinicalParams) -> Result<PlateParams, PlateError> {
        let p = PlateParams {
            width_mm: c.width_mm,
            thickness_mm: c.thickness_mm,
            placement: Placement::Seated,
            clearance_mm: 0.0,
            end_holes: true,
            smoothing: None,
            points_per_interval: DEFAULT_POINTS_PER_INTERVAL,
            parametrisation: Parametrisation::Index,
            section_spacing_mm: DEFAULT_SECTION_SPACING_MM,
            hole_diameter_mm: c.hole_diameter_mm,
            boss_diameter_mm: c.boss_diameter_mm,
            countersink: Countersink {
                shaft_diameter_mm: c.hole_diameter_mm,
                head_diameter_mm: DEFAULT_HEAD_TO_SHAFT * c.hole_diameter_mm,
                head_height_mm: DEFAULT_HEAD_HEIGHT_TO_THICKNESS * c.thickness_mm,
                head_angle_deg: DEFAULT_HEAD_ANGLE_DEG,
            },
        };
        p.validate()?;
        Ok(p)
    }

    /// Checks every value against its documented range and the relations between them (boss wider
    /// than the hole, head wider than the shaft and narrower than the boss, head shallower than the
    /// plate). Errors name the dotted case-file key, with `parameters` as the file.
    pub fn validate(&self) -> Result<(), PlateError> {
        self.validate_with(&|_| "parameters".to_string())
    }

    fn validate_with(&self, origin: &dyn Fn(&str) -> String) -> Result<(), PlateError> {
        let c = &self.countersink;
        let nums: [(&str, f64); 11] = [
            ("plate.width_mm", self.width_mm),
            ("plate.thickness_mm", self.thickness_mm),
            ("plate.clearance_mm", self.clearance_mm),
            ("spline.points_per_interval", self.points_per_interval as f64),
            ("spline.section_spacing_mm", self.section_spacing_mm),
            ("holes.diameter_mm", self.hole_diameter_mm),
            ("holes.boss_diameter_mm", self.boss_diameter_mm),
            ("countersink.shaft_diameter_mm", c.shaft_diameter_mm),
            ("countersink.head_diameter_mm", c.head_diameter_mm),
            ("countersink.head_height_mm", c.head_height_mm),
            ("countersink.head_angle_deg", c.head_angle_deg),
        ];
        for (k, v) in nums {
            check_num(&origin(k), k, v)?;
        }
        if let Some(p) = self.smoothing {
            check_num(&origin("spline.smoothing"), "spline.smoothing", p)?;
        }
        let rel = |key: &str, ok: bool, problem: String| -> Result<(), PlateError> {
            if ok {
                Ok(())
            } else {
                Err(case_err(&origin(key), key, problem))
            }
        };
        rel(
            "holes.boss_diameter_mm",
            self.boss_diameter_mm > self.hole_diameter_mm,
            format!(
                "the boss ({} mm) must be wider than the hole (holes.diameter_mm = {} mm)",
                self.boss_diameter_mm, self.hole_diameter_mm
            ),
        )?;
        rel(
            "countersink.head_diameter_mm",
            c.head_diameter_mm > c.shaft_diameter_mm,
            format!(
                "the head ({} mm) must be wider than the shaft (countersink.shaft_diameter_mm = {} mm)",
                c.head_diameter_mm, c.shaft_diameter_mm
            ),
        )?;
        rel(
            "countersink.head_diameter_mm",
            c.head_diameter_mm < self.boss_diameter_mm,
            format!(
                "the head ({} mm) must be narrower than the boss (holes.boss_diameter_mm = {} mm)",
                c.head_diameter_mm, self.boss_diameter_mm
            ),
        )?;
        rel(
            "countersink.shaft_diameter_mm",
            c.shaft_diameter_mm < self.boss_diameter_mm,
            format!(
                "the shaft ({} mm) must be narrower than the boss (holes.boss_diameter_mm = {} mm)",
                c.shaft_diameter_mm, self.boss_diameter_mm
            ),
        )?;
        rel(
            "countersink.head_height_mm",
            c.head_height_mm < self.thickness_mm,
            format!(
                "the head height ({} mm) must be less than the plate thickness (plate.thickness_mm = {} mm)",
                c.head_height_mm, self.thickness_mm
            ),
        )?;
        if self.placement == Placement::Centered && self.clearance_mm != 0.0 {
            rel(
                "plate.clearance_mm",
                false,
                format!(
                    "a clearance ({} mm) applies to seated placement only, but placement is centered",
                    self.clearance_mm
                ),
            )?;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Reading the file
// ---------------------------------------------------------------------------------------------

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCase {
    version: Option<i64>,
    bone: Option<String>,
    points: Option<RawPoints>,
    plate: Option<RawPlate>,
    spline: Option<RawSpline>,
    holes: Option<RawHoles>,
    countersink: Option<RawCountersink>,
    output: Option<RawOutput>,
    biomech: Option<toml::Value>,
    fea: Option<toml::Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPoints {
    c1: Option<toml::Value>,
    c2: Option<toml::Value>,
    holes: Option<toml::Value>,
    frame: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlate {
    width_mm: Option<f64>,
    thickness_mm: Option<f64>,
    placement: Option<String>,
    clearance_mm: Option<f64>,
    end_holes: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpline {
    smoothing: Option<f64>,
    points_per_interval: Option<i64>,
    parametrisation: Option<String>,
    section_spacing_mm: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawHoles {
    diameter_mm: Option<f64>,
    boss_diameter_mm: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCountersink {
    shaft_diameter_mm: Option<f64>,
    head_diameter_mm: Option<f64>,
    head_height_mm: Option<f64>,
    head_angle_deg: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOutput {
    format: Option<String>,
}

fn map_serde_error(src: &str, file: &str, doc: &toml::de::DeTable<'_>, e: &toml::de::Error) -> PlateError {
    let p = locate_serde_error(src, doc, e);
    match &p.key {
        Some(k) => case_err(file, k, p.message),
        None => PlateError::CaseSyntax { file: file.to_string(), problem: p.at_line() },
    }
}

fn resolve(base: &Path, p: &str) -> PathBuf {
    let p = Path::new(p);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}

fn point_spec(
    file: &str,
    key: &str,
    v: &toml::Value,
    base: &Path,
    frame: CoordinateSystem,
) -> Result<PointSource, PlateError> {
    let check_file = |path: &str, k: &str| -> Result<PathBuf, PlateError> {
        if path.is_empty() {
            return Err(case_err(file, k, "empty path"));
        }
        let p = resolve(base, path);
        if PointFormat::from_path(&p).is_none() {
            return Err(case_err(
                file,
                k,
                format!(
                    "{path:?}: expected a .mrk.json (3D Slicer markups) or .pp (MeshLab picked points) file"
                ),
            ));
        }
        Ok(p)
    };
    match v {
        toml::Value::String(s) => Ok(PointSource::File { path: check_file(s, key)?, select: MarkupSelect::Only }),
        toml::Value::Array(items) => {
            let mut pts = Vec::with_capacity(items.len());
            for (i, it) in items.iter().enumerate() {
                let bad = || case_err(file, &format!("{key}[{i}]"), "expected [x, y, z], three numbers (mm)");
                let a = it.as_array().ok_or_else(bad)?;
                if a.len() != 3 {
                    return Err(bad());
                }
                let mut xyz = [0.0; 3];
                for (j, c) in a.iter().enumerate() {
                    let x = match c {
                        toml::Value::Float(f) => *f,
                        toml::Value::Integer(n) => *n as f64,
                        _ => return Err(bad()),
                    };
                    if !x.is_finite() {
                        return Err(case_err(file, &format!("{key}[{i}]"), "coordinate is not finite"));
                    }
                    xyz[j] = x;
                }
                pts.push(Point3::new(xyz[0], xyz[1], xyz[2]));
            }
            Ok(PointSource::Inline { points: pts, frame })
        }
        toml::Value::Table(t) => {
            for k in t.keys() {
                if k != "file" && k != "markup" {
                    return Err(case_err(file, &format!("{key}.{k}"), "unknown key (expected `file` or `markup`)"));
                }
            }
            let path = match t.get("file") {
                Some(toml::Value::String(s)) => check_file(s, &format!("{key}.file"))?,
                Some(_) => return Err(case_err(file, &format!("{key}.file"), "expected a path (string)")),
                None => return Err(case_err(file, &format!("{key}.file"), "missing: the point file")),
            };
            let select = match t.get("markup") {
                None => MarkupSelect::Only,
                Some(toml::Value::String(s)) => MarkupSelect::Name(s.clone()),
                Some(toml::Value::Integer(i)) if *i >= 0 => MarkupSelect::Index(*i as usize),
                Some(_) => {
                    return Err(case_err(
                        file,
                        &format!("{key}.markup"),
                        "expected a markup name (string) or a 0-based index",
                    ))
                }
            };
            Ok(PointSource::File { path, select })
        }
        _ => Err(case_err(
            file,
            key,
            "expected a point file path, an array of [x, y, z] points, or { file = \"...\", markup = \"name\" }",
        )),
    }
}

fn parse_name<T>(
    file: &str,
    key: &str,
    v: Option<String>,
    f: fn(&str) -> Option<T>,
    options: &str,
) -> Result<Option<T>, PlateError> {
    match v {
        None => Ok(None),
        Some(s) => f(&s).map(Some).ok_or_else(|| case_err(file, key, format!("{s:?}: expected {options}"))),
    }
}

/// Parses a case file from text; `path` names it in errors and its folder resolves relative paths.
pub fn parse_case(src: &str, path: &Path) -> Result<CaseFile, PlateError> {
    let file = path.display().to_string();
    let doc = toml::de::DeTable::parse(src).map_err(|e| PlateError::CaseSyntax {
        file: file.clone(),
        problem: locate_syntax_error(src, &e).at_line(),
    })?;
    let raw: RawCase = toml::from_str(src).map_err(|e| map_serde_error(src, &file, doc.get_ref(), &e))?;
    let base = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    match raw.version {
        None => {
            return Err(case_err(
                &file,
                "version",
                format!("missing: write `version = {CASE_VERSION}` first"),
            ))
        }
        Some(CASE_VERSION) => {}
        Some(v) => {
            return Err(case_err(
                &file,
                "version",
                format!("version {v} is not supported: this jawcad reads version {CASE_VERSION}"),
            ))
        }
    }
    let mut o = CaseOverrides::default();
    if let Some(b) = raw.bone {
        if b.is_empty() {
            return Err(case_err(&file, "bone", "empty path"));
        }
        let p = resolve(&base, &b);
        if MeshFormat::from_path(&p).is_none() {
            return Err(case_err(&file, "bone", format!("{b:?}: expected a .stl, .obj, .ply or .3mf mesh")));
        }
        o.bone = Some(p);
    }
    if let Some(pts) = raw.points {
        let frame = match pts.frame.as_deref() {
            None => CoordinateSystem::Lps,
            Some(s) => CoordinateSystem::from_name(s).ok_or_else(|| {
                case_err(&file, "points.frame", format!("{s:?}: expected \"LPS\" or \"RAS\""))
            })?,
        };
        let spec = |k: &str, v: &Option<toml::Value>| -> Result<Option<PointSource>, PlateError> {
            v.as_ref().map(|v| point_spec(&file, k, v, &base, frame)).transpose()
        };
        o.c1 = spec("points.c1", &pts.c1)?;
        o.c2 = spec("points.c2", &pts.c2)?;
        o.holes = spec("points.holes", &pts.holes)?;
        let any_inline =
            [&o.c1, &o.c2, &o.holes].iter().any(|s| matches!(s, Some(PointSource::Inline { .. })));
        if pts.frame.is_some() && !any_inline {
            return Err(case_err(
                &file,
                "points.frame",
                "applies to inline points only, and no point list is inline (point files carry their own frame)",
            ));
        }
    }
    if let Some(p) = raw.plate {
        o.width_mm = p.width_mm;
        o.thickness_mm = p.thickness_mm;
        o.placement = parse_name(
            &file,
            "plate.placement",
            p.placement,
            Placement::from_name,
            "\"seated\" or \"centered\"",
        )?;
        o.clearance_mm = p.clearance_mm;
        o.end_holes = p.end_holes;
    }
    if let Some(s) = raw.spline {
        o.smoothing = s.smoothing;
        o.points_per_interval = s.points_per_interval;
        o.parametrisation = parse_name(
            &file,
            "spline.parametrisation",
            s.parametrisation,
            Parametrisation::from_name,
            "\"index\" or \"chord\"",
        )?;
        o.section_spacing_mm = s.section_spacing_mm;
    }
    if let Some(h) = raw.holes {
        o.hole_diameter_mm = h.diameter_mm;
        o.boss_diameter_mm = h.boss_diameter_mm;
    }
    if let Some(c) = raw.countersink {
        o.shaft_diameter_mm = c.shaft_diameter_mm;
        o.head_diameter_mm = c.head_diameter_mm;
        o.head_height_mm = c.head_height_mm;
        o.head_angle_deg = c.head_angle_deg;
    }
    if let Some(out) = raw.output {
        o.format = parse_name(
            &file,
            "output.format",
            out.format,
            OutputFormat::from_name,
            "\"stl\", \"stl-ascii\" or \"3mf\"",
        )?;
    }
    check_values(&o, &file)?;
    let mut sections = std::collections::BTreeMap::new();
    for (name, v) in [("biomech", raw.biomech), ("fea", raw.fea)] {
        if let Some(v) = v {
            if !v.is_table() {
                return Err(case_err(&file, name, "expected a table"));
            }
            sections.insert(name.to_string(), v);
        }
    }
    Ok(CaseFile { path: path.to_path_buf(), values: o, sections })
}

/// Checks each numeric value that is set against its range (relations between keys are checked
/// once the case is resolved).
fn check_values(o: &CaseOverrides, file: &str) -> Result<(), PlateError> {
    let nums: [(&str, Option<f64>); 12] = [
        ("plate.width_mm", o.width_mm),
        ("plate.thickness_mm", o.thickness_mm),
        ("plate.clearance_mm", o.clearance_mm),
        ("spline.smoothing", o.smoothing),
        ("spline.points_per_interval", o.points_per_interval.map(|q| q as f64)),
        ("spline.section_spacing_mm", o.section_spacing_mm),
        ("holes.diameter_mm", o.hole_diameter_mm),
        ("holes.boss_diameter_mm", o.boss_diameter_mm),
        ("countersink.shaft_diameter_mm", o.shaft_diameter_mm),
        ("countersink.head_diameter_mm", o.head_diameter_mm),
        ("countersink.head_height_mm", o.head_height_mm),
        ("countersink.head_angle_deg", o.head_angle_deg),
    ];
    for (k, v) in nums {
        if let Some(v) = v {
            check_num(file, k, v)?;
        }
    }
    Ok(())
}

/// Reads and parses a case file (see [`parse_case`]). The point and mesh files are not read here.
pub fn load_case(path: &Path) -> Result<CaseFile, PlateError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path)
        .map_err(|source| PlateError::Io(jawcad_meshio::MeshIoError::Io { file: file.clone(), source }))?;
    let src = String::from_utf8(bytes).map_err(|e| {
        let (l, c) = line_col(&String::from_utf8_lossy(e.as_bytes()), e.utf8_error().valid_up_to());
        PlateError::CaseSyntax {
            file: file.clone(),
            problem: format!("line {l}, column {c}: not valid UTF-8"),
        }
    })?;
    parse_case(&src, path)
}

/// Applies the flags `o` over the case file `base` (if any), fills in the defaults, and validates the
/// result. Values from flags are reported as from [`COMMAND_LINE`]; a required key missing from both
/// is an error naming it.
pub fn from_overrides(base: Option<CaseFile>, o: &CaseOverrides) -> Result<ResolvedCase, PlateError> {
    check_values(o, COMMAND_LINE)?;
    let (file_name, b) = match &base {
        Some(c) => (c.path.display().to_string(), c.values.clone()),
        None => (COMMAND_LINE.to_string(), CaseOverrides::default()),
    };
    check_values(&b, &file_name)?;
    // The origin of each key: the command line when a flag set it, else the case file.
    let mut from_flag: Vec<&str> = Vec::new();
    macro_rules! pick {
        ($field:ident, $key:expr) => {{
            if o.$field.is_some() {
                from_flag.push($key);
                o.$field.clone()
            } else {
                b.$field.clone()
            }
        }};
    }
    let bone = pick!(bone, "bone");
    let c1 = pick!(c1, "points.c1");
    let c2 = if o.no_c2 { None } else { pick!(c2, "points.c2") };
    let holes = pick!(holes, "points.holes");
    let width = pick!(width_mm, "plate.width_mm");
    let thickness = pick!(thickness_mm, "plate.thickness_mm");
    let placement = pick!(placement, "plate.placement");
    let clearance = pick!(clearance_mm, "plate.clearance_mm");
    let end_holes = pick!(end_holes, "plate.end_holes");
    let smoothing = pick!(smoothing, "spline.smoothing");
    let q = pick!(points_per_interval, "spline.points_per_interval");
    let param = pick!(parametrisation, "spline.parametrisation");
    let spacing = pick!(section_spacing_mm, "spline.section_spacing_mm");
    let hole_d = pick!(hole_diameter_mm, "holes.diameter_mm");
    let boss_d = pick!(boss_diameter_mm, "holes.boss_diameter_mm");
    let shaft = pick!(shaft_diameter_mm, "countersink.shaft_diameter_mm");
    let head_d = pick!(head_diameter_mm, "countersink.head_diameter_mm");
    let head_h = pick!(head_height_mm, "countersink.head_height_mm");
    let angle = pick!(head_angle_deg, "countersink.head_angle_deg");
    let format = pick!(format, "output.format");
    let origin = |key: &str| -> String {
        if from_flag.contains(&key) {
            COMMAND_LINE.to_string()
        } else {
            file_name.clone()
        }
    };
    let required = |key: &str, flag: &str| -> PlateError {
        case_err(&file_name, key, format!("required: set it in the case file or with {flag}"))
    };
    let bone = bone.ok_or_else(|| required("bone", "--bone"))?;
    let c1 = c1.ok_or_else(|| required("points.c1", "--c1"))?;
    let holes = holes.ok_or_else(|| required("points.holes", "--holes"))?;
    let width_mm = width.ok_or_else(|| required("plate.width_mm", "--width"))?;
    let thickness_mm = thickness.ok_or_else(|| required("plate.thickness_mm", "--thickness"))?;
    let hole_diameter_mm = hole_d.ok_or_else(|| required("holes.diameter_mm", "--hole-diameter"))?;
    let boss_diameter_mm = boss_d.ok_or_else(|| required("holes.boss_diameter_mm", "--boss-diameter"))?;
    let q = q.unwrap_or(DEFAULT_POINTS_PER_INTERVAL as i64);
    let shaft_diameter_mm = shaft.unwrap_or(hole_diameter_mm);
    let params = PlateParams {
        width_mm,
        thickness_mm,
        placement: placement.unwrap_or_default(),
        clearance_mm: clearance.unwrap_or(0.0),
        end_holes: end_holes.unwrap_or(true),
        smoothing,
        // In range (checked above), so the conversion is exact.
        points_per_interval: q.clamp(1, 200) as usize,
        parametrisation: param.unwrap_or_default(),
        section_spacing_mm: spacing.unwrap_or(DEFAULT_SECTION_SPACING_MM),
        hole_diameter_mm,
        boss_diameter_mm,
        countersink: Countersink {
            shaft_diameter_mm,
            head_diameter_mm: head_d.unwrap_or(DEFAULT_HEAD_TO_SHAFT * shaft_diameter_mm),
            head_height_mm: head_h.unwrap_or(DEFAULT_HEAD_HEIGHT_TO_THICKNESS * thickness_mm),
            head_angle_deg: angle.unwrap_or(DEFAULT_HEAD_ANGLE_DEG),
        },
    };
    params.validate_with(&origin)?;
    let mut source_files: Vec<PathBuf> = Vec::new();
    let mut add = |p: &Path| {
        if !source_files.iter().any(|q| q == p) {
            source_files.push(p.to_path_buf());
        }
    };
    if let Some(c) = &base {
        add(&c.path);
    }
    add(&bone);
    for s in [Some(&c1), c2.as_ref(), Some(&holes)].into_iter().flatten() {
        if let Some(p) = s.path() {
            add(p);
        }
    }
    Ok(ResolvedCase {
        case_file: base.map(|c| c.path),
        bone,
        c1,
        c2,
        holes,
        params,
        output_format: format.unwrap_or_default(),
        source_files,
    })
}

/// Reads a point list in the bone mesh's frame: files through `jawcad_meshio` (RAS converted to
/// LPS, undefined and inactive points skipped), inline points converted from their frame. `list`
/// (`c1`, `c2` or `holes`) names it in errors. C1 and C2 need at least two points; a holes file
/// must hold at least one (an empty inline `holes = []` is allowed: only the end holes).
pub fn load_points(src: &PointSource, list: &str) -> Result<Vec<Point3>, PlateError> {
    let min = if list == "holes" { 0 } else { 2 };
    match src {
        PointSource::File { path, select } => {
            let l = read_point_list(path, select)?;
            let need = min.max(1);
            if l.points.len() < need {
                return Err(PlateError::Points {
                    list: format!("{list} ({})", path.display()),
                    problem: format!(
                        "{} defined point(s), at least {need} needed (points that are not 'defined' or not active are skipped)",
                        l.points.len()
                    ),
                });
            }
            Ok(l.points)
        }
        PointSource::Inline { points, frame } => {
            if points.len() < min {
                return Err(PlateError::Points {
                    list: format!("{list} (inline)"),
                    problem: format!("{} point(s), at least {min} needed", points.len()),
                });
            }
            Ok(points.iter().map(|p| frame.to_lps(*p)).collect())
        }
    }
}

/// The commented case-file template that `jawcad plate init` writes: every key, with its unit,
/// range, default and the paper's value.
pub fn template() -> &'static str {
    include_str!("case_template.toml")
}
