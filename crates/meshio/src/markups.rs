//! Point files: 3D Slicer markups JSON (`.mrk.json`) and MeshLab picked points (`.pp`).
//!
//! - Slicer markups follow the markups schema v1.0.3
//!   (`Modules/Loadable/Markups/Resources/Schema/markups-schema-v1.0.3.json` in the Slicer repository):
//!   a top-level `markups` array, each markup with a `type`, an optional `name`, an optional
//!   `coordinateSystem` (`LPS` or `RAS`; the schema's default and Slicer's reader,
//!   `vtkMRMLMarkupsJsonStorageNode::UpdateMarkupsNodeFromJsonValue`, both take a missing one as `LPS`),
//!   optional `coordinateUnits` (`mm`, `um`, or a UCUM coded entry) and `controlPoints`, each with an
//!   optional `label`, a `position` and an optional `positionStatus` (`defined`, `preview` or
//!   `undefined`; missing means `defined`, as in Slicer's `ReadControlPoints`). Only `Fiducial`,
//!   `Curve` and `ClosedCurve` markups are point lists; points that are not `defined` are skipped.
//!   RAS positions are converted to LPS by negating x and y; `um` positions are scaled to mm.
//!   Unlike Slicer, a missing `@schema` is accepted (hand-written files); a `@schema` that is not a
//!   markups schema of major version 1 is refused.
//! - MeshLab picked points are XML, `<PickedPoints>` holding `<point x= y= z= name= active=/>`
//!   elements (MeshLab's `PickedPoints::save`). They carry no frame: the coordinates are the mesh's
//!   own, returned unchanged. Inactive points (`active="0"`) are skipped. The XML is read by a small
//!   strict parser (prolog, DOCTYPE without an internal subset, comments, elements, attributes and the
//!   five predefined entities plus character references); anything else is a located error.
//!
//! Every error is a [`MeshIoError::Format`] naming the file, the place (a JSON path such as
//! `markups[0].controlPoints[3].position`, or a 1-based line) and the problem, in one line.
//! Writers go through [`jawcad_core::write_atomic`].

use crate::error::{MeshIoError, Place};
use jawcad_core::Point3;
use serde_json::Value;
use std::io::{self, Write};
use std::path::Path;

/// What a point list describes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PointListKind {
    /// Separate points (Slicer `Fiducial`, MeshLab picked points).
    Points,
    /// An open curve through the points in order (Slicer `Curve`).
    Curve,
    /// A closed curve through the points in order (Slicer `ClosedCurve`).
    ClosedCurve,
}

impl PointListKind {
    /// The Slicer markups `type` of this kind.
    pub fn slicer_type(self) -> &'static str {
        match self {
            PointListKind::Points => "Fiducial",
            PointListKind::Curve => "Curve",
            PointListKind::ClosedCurve => "ClosedCurve",
        }
    }
}

/// A list of points read from (or to be written to) a point file.
#[derive(Clone, Debug, PartialEq)]
pub struct PointList {
    /// The markup's name (Slicer `name`), when the file gives one.
    pub name: Option<String>,
    /// What the list describes.
    pub kind: PointListKind,
    /// The points, in the file's order, in LPS millimetres (for `.pp`: the mesh's own frame).
    pub points: Vec<Point3>,
    /// One label per point (empty when the file gives none).
    pub labels: Vec<String>,
}

/// The anatomical frame of a markups file's positions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum CoordinateSystem {
    /// x to the patient's left, y posterior, z superior (DICOM; Slicer's file default).
    #[default]
    Lps,
    /// x to the patient's right, y anterior, z superior (Slicer's internal frame).
    Ras,
}

impl CoordinateSystem {
    /// Converts a point given in this frame to LPS (RAS → LPS negates x and y; the map is its own
    /// inverse, so it also converts LPS to this frame).
    pub fn to_lps(self, p: Point3) -> Point3 {
        match self {
            CoordinateSystem::Lps => p,
            CoordinateSystem::Ras => Point3::new(-p.x, -p.y, p.z),
        }
    }

    /// The name used in files: `LPS` or `RAS`.
    pub fn name(self) -> &'static str {
        match self {
            CoordinateSystem::Lps => "LPS",
            CoordinateSystem::Ras => "RAS",
        }
    }

    /// Parses `LPS` or `RAS` (exact, upper case, as Slicer writes them).
    pub fn from_name(s: &str) -> Option<CoordinateSystem> {
        match s {
            "LPS" => Some(CoordinateSystem::Lps),
            "RAS" => Some(CoordinateSystem::Ras),
            _ => None,
        }
    }
}

/// Which markup to take from a file that may hold several.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub enum MarkupSelect {
    /// The file must hold exactly one markup (or, for `.pp`, its one list).
    #[default]
    Only,
    /// The markup at this 0-based index of the `markups` array.
    Index(usize),
    /// The markup whose `name` is exactly this.
    Name(String),
}

/// Options for writing Slicer markups.
#[derive(Clone, Debug, Default)]
pub struct MarkupsWriteOptions {
    /// The frame written into `coordinateSystem`; positions (held in LPS) are converted to it.
    pub coordinate_system: CoordinateSystem,
}

/// The point file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PointFormat {
    /// 3D Slicer markups JSON (`.mrk.json`, or any `.json`).
    SlicerMarkups,
    /// MeshLab picked points (`.pp`).
    MeshLabPp,
}

impl PointFormat {
    /// The format for a file name (case-insensitive): `.json` (including `.mrk.json`) or `.pp`.
    pub fn from_path(path: &Path) -> Option<PointFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "json" => Some(PointFormat::SlicerMarkups),
            "pp" => Some(PointFormat::MeshLabPp),
            _ => None,
        }
    }
}

const UNKNOWN_POINT_FORMAT: &str =
    "unknown point file format: expected extension .mrk.json (3D Slicer markups) or .pp (MeshLab picked points)";

/// Reads a point file, the format chosen by its extension; `select` picks the markup of a Slicer file
/// that holds several.
pub fn read_point_list(path: &Path, select: &MarkupSelect) -> Result<PointList, MeshIoError> {
    let name = path.display().to_string();
    let format = PointFormat::from_path(path).ok_or_else(|| MeshIoError::Unsupported {
        file: name.clone(),
        problem: UNKNOWN_POINT_FORMAT.into(),
    })?;
    let bytes = std::fs::read(path).map_err(|source| MeshIoError::Io { file: name.clone(), source })?;
    match format {
        PointFormat::SlicerMarkups => read_markups_json(&bytes, &name, select),
        PointFormat::MeshLabPp => {
            match select {
                MarkupSelect::Only | MarkupSelect::Index(0) => {}
                other => {
                    return Err(MeshIoError::format(
                        &name,
                        Place::File,
                        format!("a MeshLab .pp file holds one unnamed point list; cannot select {other:?}"),
                    ))
                }
            }
            read_pp(&bytes, &name)
        }
    }
}

/// Writes a point list atomically, the format chosen by the extension (`.json`/`.mrk.json`: Slicer
/// markups in LPS; `.pp`: MeshLab picked points).
pub fn write_point_list(path: &Path, list: &PointList) -> Result<(), MeshIoError> {
    let name = path.display().to_string();
    match PointFormat::from_path(path) {
        Some(PointFormat::SlicerMarkups) => {
            write_markups_json(path, std::slice::from_ref(list), &MarkupsWriteOptions::default())
        }
        Some(PointFormat::MeshLabPp) => write_pp(path, list),
        None => Err(MeshIoError::Unsupported { file: name, problem: UNKNOWN_POINT_FORMAT.into() }),
    }
}

fn atomic(path: &Path, f: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> Result<(), MeshIoError> {
    let name = path.display().to_string();
    jawcad_core::write_atomic(path, f).map_err(|e| match e {
        jawcad_core::AtomicWriteError::Io { source, .. }
        | jawcad_core::AtomicWriteError::Write { source, .. } => {
            MeshIoError::Io { file: name.clone(), source }
        }
        other => MeshIoError::Io { file: name.clone(), source: io::Error::other(other.to_string()) },
    })
}

// ---------------------------------------------------------------------------------------------
// Slicer markups JSON
// ---------------------------------------------------------------------------------------------

fn fmt_err(file: &str, path: &str, problem: impl Into<String>) -> MeshIoError {
    MeshIoError::format(file, Place::Path(path.to_string()), problem)
}

fn json_type(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// Parses the document and returns its `markups` array.
fn markups_array<'a>(doc: &'a Value, file: &str) -> Result<&'a Vec<Value>, MeshIoError> {
    let obj = doc.as_object().ok_or_else(|| {
        fmt_err(file, "(root)", format!("expected a JSON object, found {}", json_type(doc)))
    })?;
    if let Some(schema) = obj.get("@schema") {
        let s = schema.as_str().ok_or_else(|| {
            fmt_err(file, "@schema", format!("expected a string, found {}", json_type(schema)))
        })?;
        if !s.to_ascii_lowercase().contains("markups-schema-v1.") {
            return Err(fmt_err(
                file,
                "@schema",
                format!("{s:?} is not a 3D Slicer markups schema of version 1 (markups-schema-v1.x.y.json)"),
            ));
        }
    }
    let m = obj
        .get("markups")
        .ok_or_else(|| fmt_err(file, "(root)", "no \"markups\" array: not a 3D Slicer markups file"))?;
    m.as_array().ok_or_else(|| fmt_err(file, "markups", format!("expected an array, found {}", json_type(m))))
}

fn parse_doc(bytes: &[u8], file: &str) -> Result<Value, MeshIoError> {
    // Editors on Windows may prefix a UTF-8 byte-order mark, which JSON does not allow.
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(MeshIoError::format(file, Place::File, "empty file"));
    }
    serde_json::from_slice::<Value>(bytes).map_err(|e| {
        let mut msg = e.to_string();
        if let Some(i) = msg.rfind(" at line ") {
            msg.truncate(i);
        }
        MeshIoError::format(
            file,
            Place::Line(e.line() as u64),
            format!("column {}: invalid JSON: {msg}", e.column()),
        )
    })
}

fn markup_name(m: &Value) -> Option<&str> {
    m.get("name").and_then(Value::as_str)
}

/// Reads one markup of a Slicer markups JSON file. `file` names the file in errors. With
/// [`MarkupSelect::Only`], a file holding more than one markup is an error that lists them.
pub fn read_markups_json(bytes: &[u8], file: &str, select: &MarkupSelect) -> Result<PointList, MeshIoError> {
    let doc = parse_doc(bytes, file)?;
    let markups = markups_array(&doc, file)?;
    let describe = || -> String {
        markups
            .iter()
            .enumerate()
            .map(|(i, m)| match markup_name(m) {
                Some(n) => format!("{i}: {n:?}"),
                None => format!("{i}: unnamed"),
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let index = match select {
        MarkupSelect::Only => match markups.len() {
            0 => return Err(fmt_err(file, "markups", "the file holds no markup")),
            1 => 0,
            n => {
                return Err(fmt_err(
                    file,
                    "markups",
                    format!("the file holds {n} markups ({}); pick one by index or name", describe()),
                ))
            }
        },
        MarkupSelect::Index(i) => {
            if *i >= markups.len() {
                return Err(fmt_err(
                    file,
                    "markups",
                    format!("markup index {i} asked for, but the file holds {} markups", markups.len()),
                ));
            }
            *i
        }
        MarkupSelect::Name(n) => {
            let hits: Vec<usize> =
                (0..markups.len()).filter(|&i| markup_name(&markups[i]) == Some(n.as_str())).collect();
            match hits.as_slice() {
                [i] => *i,
                [] => {
                    return Err(fmt_err(
                        file,
                        "markups",
                        format!("no markup named {n:?} (the file holds: {})", describe()),
                    ))
                }
                _ => {
                    return Err(fmt_err(
                        file,
                        "markups",
                        format!("{} markups are named {n:?}; pick one by index", hits.len()),
                    ))
                }
            }
        }
    };
    parse_markup(&markups[index], index, file)
}

/// Reads every markup of a Slicer markups JSON file (each must be a point list type).
pub fn read_markups_json_all(bytes: &[u8], file: &str) -> Result<Vec<PointList>, MeshIoError> {
    let doc = parse_doc(bytes, file)?;
    let markups = markups_array(&doc, file)?;
    markups.iter().enumerate().map(|(i, m)| parse_markup(m, i, file)).collect()
}

fn parse_markup(m: &Value, index: usize, file: &str) -> Result<PointList, MeshIoError> {
    let base = format!("markups[{index}]");
    let obj = m
        .as_object()
        .ok_or_else(|| fmt_err(file, &base, format!("expected an object, found {}", json_type(m))))?;
    let key = |k: &str| format!("{base}.{k}");
    let ty = obj.get("type").ok_or_else(|| fmt_err(file, &base, "no \"type\""))?;
    let ty_s = ty
        .as_str()
        .ok_or_else(|| fmt_err(file, &key("type"), format!("expected a string, found {}", json_type(ty))))?;
    let kind = match ty_s {
        "Fiducial" => PointListKind::Points,
        "Curve" => PointListKind::Curve,
        "ClosedCurve" => PointListKind::ClosedCurve,
        other => {
            return Err(fmt_err(
                file,
                &key("type"),
                format!("markup type {other:?} is not a point list: expected Fiducial, Curve or ClosedCurve"),
            ))
        }
    };
    let name = match obj.get("name") {
        None => None,
        Some(Value::String(s)) => Some(s.clone()),
        Some(v) => {
            return Err(fmt_err(file, &key("name"), format!("expected a string, found {}", json_type(v))))
        }
    };
    let cs = match obj.get("coordinateSystem") {
        None => CoordinateSystem::Lps,
        Some(Value::String(s)) => CoordinateSystem::from_name(s).ok_or_else(|| {
            fmt_err(
                file,
                &key("coordinateSystem"),
                format!("{s:?} is not a coordinate system: expected \"LPS\" or \"RAS\""),
            )
        })?,
        Some(v) => {
            return Err(fmt_err(
                file,
                &key("coordinateSystem"),
                format!("expected a string, found {}", json_type(v)),
            ))
        }
    };
    let scale = match obj.get("coordinateUnits") {
        None => 1.0,
        Some(v) => {
            let unit = match v {
                Value::String(s) => s.as_str(),
                Value::Array(a) if a.len() == 3 && a.iter().all(Value::is_string) => {
                    let scheme = a[1].as_str().unwrap_or_default();
                    if scheme != "UCUM" {
                        return Err(fmt_err(
                            file,
                            &key("coordinateUnits"),
                            format!("coding scheme {scheme:?} is not supported: expected \"UCUM\""),
                        ));
                    }
                    a[0].as_str().unwrap_or_default()
                }
                other => {
                    return Err(fmt_err(
                        file,
                        &key("coordinateUnits"),
                        format!(
                            "expected a unit string or a [code, scheme, meaning] array, found {}",
                            json_type(other)
                        ),
                    ))
                }
            };
            match unit {
                "mm" => 1.0,
                "um" => 1e-3,
                u => {
                    return Err(fmt_err(
                        file,
                        &key("coordinateUnits"),
                        format!("unit {u:?} is not supported: expected \"mm\" or \"um\""),
                    ))
                }
            }
        }
    };
    let mut points = Vec::new();
    let mut labels = Vec::new();
    if let Some(cps) = obj.get("controlPoints") {
        let cps = cps.as_array().ok_or_else(|| {
            fmt_err(file, &key("controlPoints"), format!("expected an array, found {}", json_type(cps)))
        })?;
        points.reserve(cps.len());
        labels.reserve(cps.len());
        for (j, cp) in cps.iter().enumerate() {
            let cpath = format!("{base}.controlPoints[{j}]");
            let cobj = cp.as_object().ok_or_else(|| {
                fmt_err(file, &cpath, format!("expected an object, found {}", json_type(cp)))
            })?;
            let status = match cobj.get("positionStatus") {
                None => "defined",
                Some(Value::String(s)) => match s.as_str() {
                    "defined" | "preview" | "undefined" => s.as_str(),
                    other => {
                        return Err(fmt_err(
                            file,
                            &format!("{cpath}.positionStatus"),
                            format!("{other:?} is not a position status: expected \"defined\", \"preview\" or \"undefined\""),
                        ))
                    }
                },
                Some(v) => {
                    return Err(fmt_err(
                        file,
                        &format!("{cpath}.positionStatus"),
                        format!("expected a string, found {}", json_type(v)),
                    ))
                }
            };
            let label = match cobj.get("label") {
                None => String::new(),
                Some(Value::String(s)) => s.clone(),
                Some(v) => {
                    return Err(fmt_err(
                        file,
                        &format!("{cpath}.label"),
                        format!("expected a string, found {}", json_type(v)),
                    ))
                }
            };
            if status != "defined" {
                continue;
            }
            let ppath = format!("{cpath}.position");
            let pos = cobj
                .get("position")
                .ok_or_else(|| fmt_err(file, &cpath, "a defined control point has no \"position\""))?;
            let arr = pos.as_array().ok_or_else(|| {
                fmt_err(file, &ppath, format!("expected an array of 3 numbers, found {}", json_type(pos)))
            })?;
            if arr.len() != 3 {
                return Err(fmt_err(file, &ppath, format!("expected 3 numbers, found {}", arr.len())));
            }
            let mut xyz = [0.0; 3];
            for (k, v) in arr.iter().enumerate() {
                let x = v.as_f64().ok_or_else(|| {
                    fmt_err(
                        file,
                        &format!("{ppath}[{k}]"),
                        format!("expected a number, found {}", json_type(v)),
                    )
                })?;
                let x = x * scale;
                if !x.is_finite() {
                    return Err(fmt_err(file, &format!("{ppath}[{k}]"), "coordinate is not finite"));
                }
                xyz[k] = x;
            }
            points.push(cs.to_lps(Point3::new(xyz[0], xyz[1], xyz[2])));
            labels.push(label);
        }
    }
    Ok(PointList { name, kind, points, labels })
}

fn check_list(list: &PointList) -> io::Result<()> {
    if list.labels.len() != list.points.len() && !list.labels.is_empty() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{} labels for {} points", list.labels.len(), list.points.len()),
        ));
    }
    if let Some(i) = list.points.iter().position(|p| !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()))
    {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("point {i} has a non-finite coordinate"),
        ));
    }
    Ok(())
}

fn json_str(s: &str) -> String {
    // Serialising a &str cannot fail.
    serde_json::to_string(s).unwrap_or_else(|_| "\"\"".to_string())
}

/// Writes Slicer markups JSON (schema v1.0.3), one markup per list, positions converted from LPS to
/// `opts.coordinate_system`. Numbers are written with the shortest representation that reads back
/// to the same `f64`, so LPS files round-trip exactly. A list with no labels gets none written.
pub fn write_markups_json_to(
    w: &mut dyn Write,
    lists: &[PointList],
    opts: &MarkupsWriteOptions,
) -> io::Result<()> {
    for l in lists {
        check_list(l)?;
    }
    let cs = opts.coordinate_system;
    writeln!(w, "{{")?;
    writeln!(
        w,
        "    \"@schema\": \"https://raw.githubusercontent.com/Slicer/Slicer/main/Modules/Loadable/Markups/Resources/Schema/markups-schema-v1.0.3.json#\","
    )?;
    writeln!(w, "    \"markups\": [")?;
    for (i, l) in lists.iter().enumerate() {
        writeln!(w, "        {{")?;
        writeln!(w, "            \"type\": \"{}\",", l.kind.slicer_type())?;
        if let Some(n) = &l.name {
            writeln!(w, "            \"name\": {},", json_str(n))?;
        }
        writeln!(w, "            \"coordinateSystem\": \"{}\",", cs.name())?;
        writeln!(w, "            \"coordinateUnits\": \"mm\",")?;
        write!(w, "            \"controlPoints\": [")?;
        for (j, p) in l.points.iter().enumerate() {
            let q = cs.to_lps(*p);
            let sep = if j == 0 { "\n" } else { ",\n" };
            write!(w, "{sep}                {{ \"id\": \"{}\", ", j + 1)?;
            if let Some(lab) = l.labels.get(j) {
                write!(w, "\"label\": {}, ", json_str(lab))?;
            }
            write!(w, "\"position\": [{:?}, {:?}, {:?}], \"positionStatus\": \"defined\" }}", q.x, q.y, q.z)?;
        }
        if l.points.is_empty() {
            writeln!(w, "]")?;
        } else {
            writeln!(w, "\n            ]")?;
        }
        writeln!(w, "        }}{}", if i + 1 < lists.len() { "," } else { "" })?;
    }
    writeln!(w, "    ]")?;
    writeln!(w, "}}")
}

/// Writes Slicer markups JSON atomically (see [`write_markups_json_to`]).
pub fn write_markups_json(
    path: &Path,
    lists: &[PointList],
    opts: &MarkupsWriteOptions,
) -> Result<(), MeshIoError> {
    atomic(path, |w| write_markups_json_to(w, lists, opts))
}

// ---------------------------------------------------------------------------------------------
// MeshLab picked points (.pp)
// ---------------------------------------------------------------------------------------------

struct XmlReader<'a> {
    s: &'a str,
    pos: usize,
    file: &'a str,
}

struct Tag<'a> {
    name: &'a str,
    attrs: Vec<(&'a str, String)>,
    self_closing: bool,
    line: u64,
}

enum Token<'a> {
    Open(Tag<'a>),
    Close(&'a str, u64),
    Eof,
}

fn is_name_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '_' | ':' | '.' | '-')
}

impl<'a> XmlReader<'a> {
    fn line_at(&self, pos: usize) -> u64 {
        1 + self.s.as_bytes()[..pos.min(self.s.len())].iter().filter(|&&b| b == b'\n').count() as u64
    }

    fn err(&self, pos: usize, problem: impl Into<String>) -> MeshIoError {
        MeshIoError::format(self.file, Place::Line(self.line_at(pos)), problem)
    }

    fn rest(&self) -> &'a str {
        &self.s[self.pos..]
    }

    fn skip_ws(&mut self) {
        let r = self.rest();
        self.pos += r.len() - r.trim_start_matches([' ', '\t', '\r', '\n']).len();
    }

    /// Skips to just after `end`, or fails naming what is unterminated.
    fn skip_past(&mut self, end: &str, what: &str) -> Result<(), MeshIoError> {
        let start = self.pos;
        match self.rest().find(end) {
            Some(i) => {
                self.pos += i + end.len();
                Ok(())
            }
            None => Err(self.err(start, format!("{what} is never closed (no {end:?})"))),
        }
    }

    fn name(&mut self) -> Result<&'a str, MeshIoError> {
        let r = self.rest();
        let n = r.find(|c: char| !is_name_char(c)).unwrap_or(r.len());
        if n == 0 {
            let c = r.chars().next().map(|c| format!("{c:?}")).unwrap_or_else(|| "end of file".into());
            return Err(self.err(self.pos, format!("expected a name, found {c}")));
        }
        self.pos += n;
        Ok(&r[..n])
    }

    fn decode(&self, raw: &str, at: usize) -> Result<String, MeshIoError> {
        let mut out = String::with_capacity(raw.len());
        let mut rest = raw;
        while let Some(i) = rest.find('&') {
            out.push_str(&rest[..i]);
            let after = &rest[i + 1..];
            let semi =
                after.find(';').ok_or_else(|| self.err(at, "'&' without a closing ';' in an attribute"))?;
            let ent = &after[..semi];
            let c = match ent {
                "amp" => '&',
                "lt" => '<',
                "gt" => '>',
                "quot" => '"',
                "apos" => '\'',
                _ => {
                    let code = if let Some(h) = ent.strip_prefix("#x").or_else(|| ent.strip_prefix("#X")) {
                        u32::from_str_radix(h, 16).ok()
                    } else if let Some(d) = ent.strip_prefix('#') {
                        d.parse::<u32>().ok()
                    } else {
                        None
                    };
                    code.and_then(char::from_u32)
                        .ok_or_else(|| self.err(at, format!("unknown entity \"&{ent};\" in an attribute")))?
                }
            };
            out.push(c);
            rest = &after[semi + 1..];
        }
        out.push_str(rest);
        Ok(out)
    }

    /// The next element tag, skipping whitespace, comments, the prolog and DOCTYPE; text that is
    /// not whitespace is an error.
    fn next(&mut self) -> Result<Token<'a>, MeshIoError> {
        loop {
            self.skip_ws();
            let r = self.rest();
            if r.is_empty() {
                return Ok(Token::Eof);
            }
            if !r.starts_with('<') {
                let snip: String = r.chars().take(20).collect();
                return Err(self.err(self.pos, format!("unexpected text {snip:?} outside a tag")));
            }
            if r.starts_with("<!--") {
                self.skip_past("-->", "comment")?;
            } else if r.starts_with("<?") {
                self.skip_past("?>", "processing instruction")?;
            } else if r.starts_with("<!DOCTYPE") {
                let start = self.pos;
                let end = r.find('>').ok_or_else(|| self.err(start, "DOCTYPE is never closed"))?;
                if r[..end].contains('[') {
                    return Err(self.err(start, "a DOCTYPE with an internal subset is not supported"));
                }
                self.pos += end + 1;
            } else if r.starts_with("<![CDATA[") || r.starts_with("<!") {
                return Err(self.err(self.pos, "unexpected markup declaration"));
            } else if r.starts_with("</") {
                let line = self.line_at(self.pos);
                self.pos += 2;
                let name = self.name()?;
                self.skip_ws();
                if !self.rest().starts_with('>') {
                    return Err(self.err(self.pos, format!("expected '>' to end </{name}>")));
                }
                self.pos += 1;
                return Ok(Token::Close(name, line));
            } else {
                let line = self.line_at(self.pos);
                self.pos += 1;
                let name = self.name()?;
                let mut attrs: Vec<(&'a str, String)> = Vec::new();
                loop {
                    let before = self.pos;
                    self.skip_ws();
                    let r = self.rest();
                    if let Some(stripped) = r.strip_prefix("/>") {
                        let _ = stripped;
                        self.pos += 2;
                        return Ok(Token::Open(Tag { name, attrs, self_closing: true, line }));
                    }
                    if r.starts_with('>') {
                        self.pos += 1;
                        return Ok(Token::Open(Tag { name, attrs, self_closing: false, line }));
                    }
                    if r.is_empty() {
                        return Err(self.err(before, format!("file ends inside the tag <{name}>")));
                    }
                    if self.pos == before {
                        return Err(
                            self.err(self.pos, format!("expected whitespace between attributes of <{name}>"))
                        );
                    }
                    let apos = self.pos;
                    let an = self.name()?;
                    self.skip_ws();
                    if !self.rest().starts_with('=') {
                        return Err(self.err(self.pos, format!("attribute {an:?} of <{name}> has no '='")));
                    }
                    self.pos += 1;
                    self.skip_ws();
                    let q = match self.rest().chars().next() {
                        Some(c @ ('"' | '\'')) => c,
                        _ => {
                            return Err(self
                                .err(self.pos, format!("attribute {an:?} of <{name}> has no quoted value")))
                        }
                    };
                    self.pos += 1;
                    let r = self.rest();
                    let end = r.find(q).ok_or_else(|| {
                        self.err(apos, format!("attribute {an:?} of <{name}> is never closed"))
                    })?;
                    let raw = &r[..end];
                    if raw.contains('<') {
                        return Err(self.err(apos, format!("'<' in the value of attribute {an:?}")));
                    }
                    let value = self.decode(raw, apos)?;
                    self.pos += end + 1;
                    if attrs.iter().any(|(k, _)| *k == an) {
                        return Err(self.err(apos, format!("attribute {an:?} is repeated in <{name}>")));
                    }
                    attrs.push((an, value));
                }
            }
        }
    }
}

/// Reads a MeshLab picked-points file. Points with `active="0"` are skipped; `name` becomes the label.
pub fn read_pp(bytes: &[u8], file: &str) -> Result<PointList, MeshIoError> {
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(MeshIoError::format(file, Place::File, "empty file"));
    }
    let s = match std::str::from_utf8(bytes) {
        Ok(s) => s,
        Err(e) => {
            let line = 1 + bytes[..e.valid_up_to()].iter().filter(|&&b| b == b'\n').count() as u64;
            return Err(MeshIoError::format(file, Place::Line(line), "not valid UTF-8"));
        }
    };
    let s = s.strip_prefix('\u{feff}').unwrap_or(s);
    let mut rd = XmlReader { s, pos: 0, file };
    // (name, line) of the open elements.
    let mut stack: Vec<(&str, u64)> = Vec::new();
    let mut seen_root = false;
    let mut points = Vec::new();
    let mut labels = Vec::new();
    loop {
        match rd.next()? {
            Token::Eof => break,
            Token::Close(name, line) => match stack.pop() {
                Some((open, _)) if open == name => {}
                Some((open, oline)) => {
                    return Err(MeshIoError::format(
                        file,
                        Place::Line(line),
                        format!("</{name}> closes <{open}> opened on line {oline}"),
                    ))
                }
                None => {
                    return Err(MeshIoError::format(
                        file,
                        Place::Line(line),
                        format!("</{name}> closes nothing"),
                    ))
                }
            },
            Token::Open(tag) => {
                let line = tag.line;
                if stack.is_empty() {
                    if seen_root {
                        return Err(MeshIoError::format(
                            file,
                            Place::Line(line),
                            format!("a second root element <{}>", tag.name),
                        ));
                    }
                    if tag.name != "PickedPoints" {
                        return Err(MeshIoError::format(
                            file,
                            Place::Line(line),
                            format!("root element is <{}>: not a MeshLab picked-points file (expected <PickedPoints>)", tag.name),
                        ));
                    }
                    seen_root = true;
                } else if tag.name == "point" {
                    if stack.len() != 1 {
                        return Err(MeshIoError::format(
                            file,
                            Place::Line(line),
                            format!(
                                "<point> inside <{}>: points must be children of <PickedPoints>",
                                stack[stack.len() - 1].0
                            ),
                        ));
                    }
                    let get = |k: &str| tag.attrs.iter().find(|(a, _)| *a == k).map(|(_, v)| v.as_str());
                    let mut xyz = [0.0; 3];
                    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
                        let v = get(axis).ok_or_else(|| {
                            MeshIoError::format(
                                file,
                                Place::Line(line),
                                format!("<point> has no {axis:?} attribute"),
                            )
                        })?;
                        let x: f64 = v.trim().parse().map_err(|_| {
                            MeshIoError::format(
                                file,
                                Place::Line(line),
                                format!("<point> {axis}={v:?} is not a number"),
                            )
                        })?;
                        if !x.is_finite() {
                            return Err(MeshIoError::format(
                                file,
                                Place::Line(line),
                                format!("<point> {axis}={v:?} is not finite"),
                            ));
                        }
                        xyz[k] = x;
                    }
                    let active = match get("active") {
                        None | Some("1") | Some("true") => true,
                        Some("0") | Some("false") => false,
                        Some(v) => {
                            return Err(MeshIoError::format(
                                file,
                                Place::Line(line),
                                format!("<point> active={v:?}: expected \"1\" or \"0\""),
                            ))
                        }
                    };
                    if active {
                        points.push(Point3::new(xyz[0], xyz[1], xyz[2]));
                        labels.push(get("name").unwrap_or_default().to_string());
                    }
                }
                if !tag.self_closing {
                    stack.push((tag.name, line));
                }
            }
        }
    }
    if let Some((open, line)) = stack.last() {
        return Err(MeshIoError::format(
            file,
            Place::Line(rd.line_at(s.len())),
            format!("file ends inside <{open}> opened on line {line}"),
        ));
    }
    if !seen_root {
        return Err(MeshIoError::format(
            file,
            Place::File,
            "no <PickedPoints> element: not a MeshLab picked-points file",
        ));
    }
    Ok(PointList { name: None, kind: PointListKind::Points, points, labels })
}

/// Writes a MeshLab picked-points file (coordinates as held, shortest round-trip decimals, every
/// point active; a point without a label is named by its 1-based index).
pub fn write_pp_to(w: &mut dyn Write, list: &PointList) -> io::Result<()> {
    check_list(list)?;
    writeln!(w, "<!DOCTYPE PickedPoints>")?;
    writeln!(w, "<PickedPoints>")?;
    writeln!(w, " <DocumentData>")?;
    writeln!(w, "  <templateName name=\"\"/>")?;
    writeln!(w, " </DocumentData>")?;
    for (i, p) in list.points.iter().enumerate() {
        let name = match list.labels.get(i) {
            Some(l) if !l.is_empty() => crate::threemf::xml_escape(l),
            _ => (i + 1).to_string(),
        };
        writeln!(
            w,
            " <point x=\"{:?}\" y=\"{:?}\" z=\"{:?}\" active=\"1\" name=\"{name}\"/>",
            p.x, p.y, p.z
        )?;
    }
    writeln!(w, "</PickedPoints>")
}

/// Writes a MeshLab picked-points file atomically (see [`write_pp_to`]).
pub fn write_pp(path: &Path, list: &PointList) -> Result<(), MeshIoError> {
    atomic(path, |w| write_pp_to(w, list))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ras_to_lps_negates_x_and_y_only() {
        let p = CoordinateSystem::Ras.to_lps(Point3::new(1.5, -2.0, 3.0));
        assert_eq!((p.x, p.y, p.z), (-1.5, 2.0, 3.0));
        assert_eq!(CoordinateSystem::Lps.to_lps(p), p);
    }

    #[test]
    fn entities_decode() {
        let pp =
            b"<PickedPoints><point x='1' y=\"2\" z=\"3\" name=\"a&amp;b&#x41;&#66;&lt;\"/></PickedPoints>";
        let l = read_pp(pp, "t.pp").unwrap();
        assert_eq!(l.labels, vec!["a&bAB<".to_string()]);
    }
}
