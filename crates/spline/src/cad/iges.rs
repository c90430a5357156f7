//! IGES export: closed NURBS B-rep solids as IGES 5.3 (ASCII, fixed 80 columns).
//!
//! Method: *Initial Graphics Exchange Specification (IGES) 5.3* (US Product Data Association, 1996):
//! sections Start, Global, Directory Entry, Parameter Data and Terminate; rational B-spline curve
//! (entity 126) and surface (entity 128); the manifold solid B-rep object (MSBO, entity 186) over a
//! closed shell (514 form 1), faces (510 form 1), loops (508 form 1), an edge list (504 form 1) and a
//! vertex list (502 form 1); the name property (406 form 15).
//!
//! Choice: the solid is written as an MSBO (186) rather than as trimmed or bounded surfaces (144/143)
//! for a reader to sew, because OpenCASCADE's IGES reader (the one behind gmsh, FreeCAD and many
//! others) reads entity 186 back as a closed solid directly (checked by
//! `crates/spline/tests/cad_readback.rs` with gmsh), with the edges shared exactly as sewn here; loose
//! surfaces would make every reader re-sew them with its own tolerance.
//!
//! What is written, per [`Body`]: one 406 form 15 name property (the body's name) referenced by the
//! 186 entity, whose directory entry label is the name's first 8 characters and whose subscript is
//! the body's 1-based number; one 502 vertex list and one 504 edge list (curves 126, one per edge);
//! per face a 128 surface, a 508 loop of four edges (no parameter-space curves; listed
//! counter-clockwise in the surface's `(u, v)`, with the orientation flag relative to each edge's
//! curve) and a 510 face; a 514 closed shell whose per-face orientation flag is the face's
//! `same_sense`; and the 186 solid. (OpenCASCADE re-orients faces and edges that disagree when it
//! builds the solid, so the read-back confirms the geometry and the closure, not this convention.) IGES has no material entity: material names are written in the
//! Start section (`body 1: name 'cortical' material 'cortical bone'`), with the provenance.
//!
//! Units: millimetres (unit flag 2, `MM`); the minimum resolution is the sewing tolerance (or the
//! option's). The Global section's two time stamps come from [`IgesOptions`]. Strings are written as
//! Hollerith constants of printable ASCII (other characters become `?`). Reals are the shortest text
//! that reads back to the same `f64`; parameters never straddle a line except Hollerith strings.

use super::brep::Body;
use super::{check_bodies, fmt_real, parse_timestamp, provenance_lines};
use crate::{NurbsCurve, NurbsSurface, SplineError};
use jawcad_core::Provenance;

/// Options of [`write_iges`].
#[derive(Debug, Clone, PartialEq)]
pub struct IgesOptions {
    /// Time stamp of the file and of the model, `YYYY-MM-DDTHH:MM:SS` (the caller's clock, never read
    /// here). Default `1970-01-01T00:00:00`.
    pub timestamp: String,
    /// File name in the Global section. Default `jawcad.igs`.
    pub file_name: String,
    /// Author in the Global section. Default empty.
    pub author: String,
    /// Organisation in the Global section. Default empty.
    pub organization: String,
    /// Provenance written in the Start section.
    pub provenance: Option<Provenance>,
    /// Minimum user-intended resolution (mm) in the Global section; `None` uses the largest sewing
    /// tolerance of the bodies.
    pub resolution_mm: Option<f64>,
}

impl Default for IgesOptions {
    fn default() -> Self {
        Self {
            timestamp: "1970-01-01T00:00:00".into(),
            file_name: "jawcad.igs".into(),
            author: String::new(),
            organization: String::new(),
            provenance: None,
            resolution_mm: None,
        }
    }
}

/// Printable ASCII only (IGES strings are ASCII): anything else becomes `?`.
fn ascii(s: &str) -> String {
    s.chars().map(|c| if (' '..='~').contains(&c) { c } else { '?' }).collect()
}

/// A Hollerith constant `nHtext`.
fn hollerith(s: &str) -> String {
    let a = ascii(s);
    if a.is_empty() {
        String::new()
    } else {
        format!("{}H{a}", a.len())
    }
}

/// Packs tokens (each followed by `,`, the last by `;`) into lines of at most `width` characters.
/// Tokens never straddle lines, except Hollerith strings longer than a line.
fn pack(tokens: &[String], width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut cur = String::new();
    for (i, t) in tokens.iter().enumerate() {
        let delim = if i + 1 == tokens.len() { ';' } else { ',' };
        let item = format!("{t}{delim}");
        if cur.len() + item.len() <= width {
            cur.push_str(&item);
            continue;
        }
        if !cur.is_empty() && item.len() <= width {
            lines.push(std::mem::take(&mut cur));
            cur.push_str(&item);
            continue;
        }
        // A string longer than what is left: split it character by character.
        for ch in item.chars() {
            if cur.len() == width {
                lines.push(std::mem::take(&mut cur));
            }
            cur.push(ch);
        }
    }
    if !cur.is_empty() {
        lines.push(cur);
    }
    lines
}

/// One entity: directory data and parameter tokens (the first token is the type number).
struct Entity {
    etype: u32,
    form: u32,
    status: &'static str,
    label: String,
    subscript: usize,
    params: Vec<String>,
}

/// Status: visible, physically dependent, geometry, global top-down.
const DEPENDENT: &str = "00010000";
/// Status: visible, independent, geometry, global top-down.
const INDEPENDENT: &str = "00000000";

struct Model {
    entities: Vec<Entity>,
}

impl Model {
    /// Adds an entity and returns its directory entry pointer (the sequence number of its first DE
    /// line).
    fn add(&mut self, etype: u32, form: u32, status: &'static str, params: Vec<String>) -> usize {
        let mut p = vec![etype.to_string()];
        p.extend(params);
        self.entities.push(Entity { etype, form, status, label: String::new(), subscript: 0, params: p });
        2 * self.entities.len() - 1
    }
}

fn push_point(out: &mut Vec<String>, p: &jawcad_core::Point3) {
    out.push(fmt_real(p.x));
    out.push(fmt_real(p.y));
    out.push(fmt_real(p.z));
}

fn curve_params(c: &NurbsCurve) -> Vec<String> {
    let n = c.control_points().len();
    let (t0, t1) = c.domain();
    let cp = c.control_points();
    let closed = (cp[0] - cp[n - 1]).norm() == 0.0;
    let mut v = vec![
        (n - 1).to_string(),
        c.degree().to_string(),
        "0".into(),
        if closed { "1" } else { "0" }.into(),
        if c.is_rational() { "0" } else { "1" }.into(),
        "0".into(),
    ];
    v.extend(c.knots().iter().map(|&k| fmt_real(k)));
    v.extend(c.weights().iter().map(|&w| fmt_real(w)));
    for p in cp {
        push_point(&mut v, p);
    }
    v.extend([fmt_real(t0), fmt_real(t1), fmt_real(0.0), fmt_real(0.0), fmt_real(0.0)]);
    v
}

fn surface_params(s: &NurbsSurface) -> Vec<String> {
    let (nu, nv) = (s.count_u(), s.count_v());
    let (p, q) = s.degrees();
    let ((u0, u1), (v0, v1)) = s.domain();
    let mut v = vec![
        (nu - 1).to_string(),
        (nv - 1).to_string(),
        p.to_string(),
        q.to_string(),
        "0".into(),
        "0".into(),
        if s.is_rational() { "0" } else { "1" }.into(),
        "0".into(),
        "0".into(),
    ];
    v.extend(s.knots_u().iter().map(|&k| fmt_real(k)));
    v.extend(s.knots_v().iter().map(|&k| fmt_real(k)));
    // IGES orders the net with the first (u) index fastest.
    for j in 0..nv {
        for i in 0..nu {
            v.push(fmt_real(s.weights()[i * nv + j]));
        }
    }
    for j in 0..nv {
        for i in 0..nu {
            push_point(&mut v, &s.control_point(i, j));
        }
    }
    v.extend([fmt_real(u0), fmt_real(u1), fmt_real(v0), fmt_real(v1)]);
    v
}

/// Writes `bodies` as one IGES 5.3 file: per body a manifold solid B-rep object (entity 186) over
/// rational B-spline surfaces (128) and curves (126), millimetres. See the module documentation.
///
/// Errors ([`SplineError::CadExport`]): no bodies, an empty body name, a malformed time stamp, a
/// non-positive resolution.
pub fn write_iges(bodies: &[Body], opts: &IgesOptions) -> Result<String, SplineError> {
    let resolution = check_bodies(bodies, opts.resolution_mm)?;
    let ts = parse_timestamp(&opts.timestamp)?;
    let [y, mo, d, h, mi, s] = ts.parts;
    let stamp = format!("{y:04}{mo:02}{d:02}.{h:02}{mi:02}{s:02}");
    let mut model = Model { entities: Vec::new() };
    let mut max_coord = resolution;
    for (bi, body) in bodies.iter().enumerate() {
        let shell = &body.shell;
        let name_de = model.add(406, 15, DEPENDENT, vec!["1".into(), hollerith(&body.name)]);
        let mut vparams = vec![shell.vertices().len().to_string()];
        for v in shell.vertices() {
            let p = v.point();
            max_coord = max_coord.max(p.x.abs()).max(p.y.abs()).max(p.z.abs());
            push_point(&mut vparams, &p);
        }
        let vlist = model.add(502, 1, DEPENDENT, vparams);
        let curves: Vec<usize> =
            shell.edges().iter().map(|e| model.add(126, 0, DEPENDENT, curve_params(e.curve()))).collect();
        let mut eparams = vec![shell.edges().len().to_string()];
        for (e, &c) in shell.edges().iter().zip(&curves) {
            eparams.extend([c, vlist, e.start() + 1, vlist, e.end() + 1].map(|x| x.to_string()));
        }
        let elist = model.add(504, 1, DEPENDENT, eparams);
        let mut shell_params = vec![shell.faces().len().to_string()];
        for f in shell.faces() {
            let s = f.surface();
            for p in s.control_points() {
                max_coord = max_coord.max(p.x.abs()).max(p.y.abs()).max(p.z.abs());
            }
            let surf = model.add(128, 0, DEPENDENT, surface_params(s));
            let mut lparams = vec!["4".to_string()];
            for oe in f.sides() {
                lparams.extend(["0".into(), elist.to_string(), (oe.edge + 1).to_string()]);
                lparams.push(if oe.forward { "1" } else { "0" }.into());
                lparams.push("0".into());
            }
            let lp = model.add(508, 1, DEPENDENT, lparams);
            let face =
                model.add(510, 1, DEPENDENT, vec![surf.to_string(), "1".into(), "1".into(), lp.to_string()]);
            shell_params.push(face.to_string());
            shell_params.push(if f.same_sense() { "1" } else { "0" }.into());
        }
        let sh = model.add(514, 1, DEPENDENT, shell_params);
        // Shell, orientation flag, no voids; then no associativities and one property (the name).
        let solid = model.add(
            186,
            0,
            INDEPENDENT,
            vec![sh.to_string(), "1".into(), "0".into(), "0".into(), "1".into(), name_de.to_string()],
        );
        let ent = &mut model.entities[(solid - 1) / 2];
        ent.label = ascii(&body.name).chars().take(8).collect();
        ent.subscript = bi + 1;
    }

    // Start section.
    let mut start = vec![format!(
        "jawcad {} IGES 5.3 export: {} bodies as manifold solid B-reps (186)",
        jawcad_core::VERSION,
        bodies.len()
    )];
    for (i, b) in bodies.iter().enumerate() {
        let m = b.material.as_deref().map(|m| format!(" material '{}'", ascii(m))).unwrap_or_default();
        start.push(format!("body {}: name '{}'{m}", i + 1, ascii(&b.name)));
    }
    if let Some(p) = &opts.provenance {
        start.extend(provenance_lines(p).iter().map(|l| ascii(l)));
    }
    let mut start_lines = Vec::new();
    for l in &start {
        let chars: Vec<char> = l.chars().collect();
        for chunk in chars.chunks(72) {
            start_lines.push(chunk.iter().collect::<String>());
        }
    }

    // Global section.
    let version = format!("jawcad {}", jawcad_core::VERSION);
    let global_tokens: Vec<String> = vec![
        "1H,".into(),
        "1H;".into(),
        hollerith("jawcad"),
        hollerith(&opts.file_name),
        hollerith(&version),
        hollerith(&version),
        "32".into(),
        "38".into(),
        "6".into(),
        "308".into(),
        "15".into(),
        hollerith("jawcad"),
        fmt_real(1.0),
        "2".into(),
        hollerith("MM"),
        "1".into(),
        fmt_real(1.0),
        hollerith(&stamp),
        fmt_real(resolution),
        fmt_real(max_coord),
        hollerith(&opts.author),
        hollerith(&opts.organization),
        "11".into(),
        "0".into(),
        hollerith(&stamp),
    ];
    let global_lines = pack(&global_tokens, 72);

    // Parameter data and directory entries.
    let mut out = String::new();
    for (i, l) in start_lines.iter().enumerate() {
        out.push_str(&format!("{l:<72}S{:>7}\n", i + 1));
    }
    for (i, l) in global_lines.iter().enumerate() {
        out.push_str(&format!("{l:<72}G{:>7}\n", i + 1));
    }
    let mut pd = String::new();
    let mut de = String::new();
    let mut pseq = 0usize;
    for (k, e) in model.entities.iter().enumerate() {
        let de_ptr = 2 * k + 1;
        let lines = pack(&e.params, 64);
        let first = pseq + 1;
        for l in &lines {
            pseq += 1;
            pd.push_str(&format!("{l:<64} {de_ptr:>7}P{pseq:>7}\n"));
        }
        de.push_str(&format!(
            "{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}D{:>7}\n",
            e.etype, first, 0, 0, 0, 0, 0, 0, e.status, de_ptr
        ));
        de.push_str(&format!(
            "{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}{:>8}D{:>7}\n",
            e.etype,
            0,
            0,
            lines.len(),
            e.form,
            "",
            "",
            e.label,
            e.subscript,
            de_ptr + 1
        ));
    }
    out.push_str(&de);
    out.push_str(&pd);
    let term = format!(
        "S{:>7}G{:>7}D{:>7}P{:>7}",
        start_lines.len(),
        global_lines.len(),
        2 * model.entities.len(),
        pseq
    );
    out.push_str(&format!("{term:<72}T{:>7}\n", 1));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packing_keeps_numbers_whole_and_splits_long_strings() {
        let toks: Vec<String> = (0..30).map(|i| format!("{}.5", i * 1000)).collect();
        let lines = pack(&toks, 64);
        assert!(lines.iter().all(|l| l.len() <= 64));
        let joined: String = lines.concat();
        assert_eq!(joined, toks.join(",") + ";");
        for l in &lines {
            assert!(l.ends_with(',') || l.ends_with(';'), "{l}");
        }
        let long = vec![hollerith(&"x".repeat(100)), "1".into()];
        let lines = pack(&long, 64);
        assert_eq!(lines.concat(), format!("100H{},1;", "x".repeat(100)));
        assert!(lines.iter().all(|l| l.len() <= 64));
    }

    #[test]
    fn hollerith_counts_ascii_characters() {
        assert_eq!(hollerith("MM"), "2HMM");
        assert_eq!(hollerith("Kn\u{f6}chel"), "7HKn?chel");
    }
}
