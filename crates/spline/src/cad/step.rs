//! STEP export: closed NURBS B-rep solids as ISO 10303-21 text in the AP214 (AUTOMOTIVE_DESIGN) or
//! AP242 schema.
//!
//! Method: ISO 10303-21 (clear-text exchange structure), ISO 10303-42 (geometric and topological
//! representation: `B_SPLINE_SURFACE_WITH_KNOTS`, `RATIONAL_B_SPLINE_SURFACE`, `ADVANCED_FACE`,
//! `CLOSED_SHELL`, `MANIFOLD_SOLID_BREP`), ISO 10303-514 (advanced boundary representation), and the
//! CAx Implementor Forum's recommended practices for the product structure and user-defined
//! attributes.
//!
//! What is written, per [`Body`]:
//! - the product structure CAD tools look for: `PRODUCT` (id and name = the body's name, description
//!   = its material name or empty) in a `PRODUCT_CONTEXT`, `PRODUCT_RELATED_PRODUCT_CATEGORY('part')`,
//!   `PRODUCT_DEFINITION_FORMATION`, `PRODUCT_DEFINITION`, `PRODUCT_DEFINITION_SHAPE` and a
//!   `SHAPE_DEFINITION_REPRESENTATION` pointing at an `ADVANCED_BREP_SHAPE_REPRESENTATION` named after
//!   the body, holding an `AXIS2_PLACEMENT_3D` and the solid;
//! - the solid: `MANIFOLD_SOLID_BREP(name)` of a `CLOSED_SHELL` of `ADVANCED_FACE`s, each an untrimmed
//!   B-spline surface (`B_SPLINE_SURFACE_WITH_KNOTS`, or the rational complex entity when a weight
//!   differs from 1) with one `FACE_OUTER_BOUND` `EDGE_LOOP` of four `ORIENTED_EDGE`s over shared
//!   `EDGE_CURVE`s (B-spline curves) between `VERTEX_POINT`s; a face marked reversed by the sewing is
//!   written with `same_sense = .F.` and its loop reversed;
//! - the material name, when given, also as a user-defined property: `PROPERTY_DEFINITION('material
//!   property', 'material name', product definition)` with a `REPRESENTATION('material name')` of one
//!   `DESCRIPTIVE_REPRESENTATION_ITEM('material name', material)` (CAx-IF user-defined attributes).
//!
//! Units: millimetre, radian, steradian; the length uncertainty is the sewing tolerance (or the
//! option's). The header's `FILE_NAME` time stamp and the `FILE_DESCRIPTION` provenance lines come
//! from [`StepOptions`]: the same bodies and options give the same bytes. Reals are written as the
//! shortest text that reads back to the same `f64`; long lines are broken after the first comma
//! past column 76 (never inside a string).

use super::brep::{Body, Face, Shell};
use super::{check_bodies, fmt_real, parse_timestamp, provenance_lines};
use crate::{NurbsCurve, NurbsSurface, SplineError};
use jawcad_core::{Point3, Provenance};

/// The STEP application protocol (schema) to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum StepSchema {
    /// AP214, `AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }`: read by every CAD tool.
    Ap214,
    /// AP242, `AP242_MANAGED_MODEL_BASED_3D_ENGINEERING_MIM_LF { 1 0 10303 442 1 1 4 }`.
    Ap242,
}

/// Options of [`write_step`].
#[derive(Debug, Clone, PartialEq)]
pub struct StepOptions {
    /// Schema. Default [`StepSchema::Ap214`].
    pub schema: StepSchema,
    /// Time stamp of the header's `FILE_NAME`, `YYYY-MM-DDTHH:MM:SS` (the caller's clock, never
    /// read here). Default `1970-01-01T00:00:00`.
    pub timestamp: String,
    /// The name in the header's `FILE_NAME` (usually the output file's name). Default `jawcad.step`.
    pub file_name: String,
    /// Author in the header. Default empty.
    pub author: String,
    /// Organisation in the header. Default empty.
    pub organization: String,
    /// Provenance written as `FILE_DESCRIPTION` lines (tool version, inputs with SHA-256, parameters).
    pub provenance: Option<Provenance>,
    /// Length uncertainty (mm) declared in the representation context; `None` uses the largest sewing
    /// tolerance of the bodies.
    pub uncertainty_mm: Option<f64>,
}

impl Default for StepOptions {
    fn default() -> Self {
        Self {
            schema: StepSchema::Ap214,
            timestamp: "1970-01-01T00:00:00".into(),
            file_name: "jawcad.step".into(),
            author: String::new(),
            organization: String::new(),
            provenance: None,
            uncertainty_mm: None,
        }
    }
}

/// A STEP string literal: apostrophes doubled, backslashes doubled, characters outside printable
/// ASCII as `\X2\hhhh\X0\` (UTF-16) per ISO 10303-21.
pub(crate) fn step_string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('\'');
    for ch in s.chars() {
        match ch {
            '\'' => out.push_str("''"),
            '\\' => out.push_str("\\\\"),
            ' '..='~' => out.push(ch),
            _ => {
                let mut buf = [0u16; 2];
                out.push_str("\\X2\\");
                for u in ch.encode_utf16(&mut buf) {
                    out.push_str(&format!("{u:04X}"));
                }
                out.push_str("\\X0\\");
            }
        }
    }
    out.push('\'');
    out
}

/// Entity writer: numbers instances and wraps long lines after commas outside strings.
struct Writer {
    out: String,
    next: usize,
}

impl Writer {
    fn add(&mut self, body: &str) -> usize {
        let id = self.next;
        self.next += 1;
        let text = format!("#{id}={body};");
        let mut col = 0usize;
        let mut in_str = false;
        for ch in text.chars() {
            self.out.push(ch);
            col += 1;
            if ch == '\'' {
                in_str = !in_str;
            }
            if ch == ',' && !in_str && col >= 76 {
                self.out.push('\n');
                col = 0;
            }
        }
        self.out.push('\n');
        id
    }

    fn point(&mut self, p: &Point3) -> usize {
        self.add(&format!("CARTESIAN_POINT('',({},{},{}))", fmt_real(p.x), fmt_real(p.y), fmt_real(p.z)))
    }
}

fn refs(ids: &[usize]) -> String {
    let v: Vec<String> = ids.iter().map(|i| format!("#{i}")).collect();
    format!("({})", v.join(","))
}

fn reals(xs: &[f64]) -> String {
    let v: Vec<String> = xs.iter().map(|&x| fmt_real(x)).collect();
    format!("({})", v.join(","))
}

/// Distinct knots and their multiplicities (exact equality: knots are copied, never recomputed).
pub(crate) fn knot_runs(knots: &[f64]) -> (Vec<f64>, Vec<usize>) {
    let mut vals: Vec<f64> = Vec::new();
    let mut mults: Vec<usize> = Vec::new();
    for &k in knots {
        if vals.last() == Some(&k) {
            if let Some(m) = mults.last_mut() {
                *m += 1;
            }
        } else {
            vals.push(k);
            mults.push(1);
        }
    }
    (vals, mults)
}

fn ints(xs: &[usize]) -> String {
    let v: Vec<String> = xs.iter().map(|x| x.to_string()).collect();
    format!("({})", v.join(","))
}

fn write_curve(w: &mut Writer, c: &NurbsCurve) -> usize {
    let pts: Vec<usize> = c.control_points().iter().map(|p| w.point(p)).collect();
    let (vals, mults) = knot_runs(c.knots());
    let p = c.degree();
    if c.is_rational() {
        w.add(&format!(
            "(BOUNDED_CURVE()B_SPLINE_CURVE({p},{},.UNSPECIFIED.,.F.,.F.)B_SPLINE_CURVE_WITH_KNOTS({},{},.UNSPECIFIED.)CURVE()GEOMETRIC_REPRESENTATION_ITEM()RATIONAL_B_SPLINE_CURVE({})REPRESENTATION_ITEM(''))",
            refs(&pts),
            ints(&mults),
            reals(&vals),
            reals(c.weights())
        ))
    } else {
        w.add(&format!(
            "B_SPLINE_CURVE_WITH_KNOTS('',{p},{},.UNSPECIFIED.,.F.,.F.,{},{},.UNSPECIFIED.)",
            refs(&pts),
            ints(&mults),
            reals(&vals)
        ))
    }
}

fn write_surface(w: &mut Writer, s: &NurbsSurface) -> usize {
    let (nu, nv) = (s.count_u(), s.count_v());
    let ids: Vec<usize> = s.control_points().iter().map(|p| w.point(p)).collect();
    let rows: Vec<String> = (0..nu).map(|i| refs(&ids[i * nv..(i + 1) * nv])).collect();
    let net = format!("({})", rows.join(","));
    let (uk, um) = knot_runs(s.knots_u());
    let (vk, vm) = knot_runs(s.knots_v());
    let (p, q) = s.degrees();
    if s.is_rational() {
        let wrows: Vec<String> = (0..nu).map(|i| reals(&s.weights()[i * nv..(i + 1) * nv])).collect();
        w.add(&format!(
            "(BOUNDED_SURFACE()B_SPLINE_SURFACE({p},{q},{net},.UNSPECIFIED.,.F.,.F.,.F.)B_SPLINE_SURFACE_WITH_KNOTS({},{},{},{},.UNSPECIFIED.)GEOMETRIC_REPRESENTATION_ITEM()RATIONAL_B_SPLINE_SURFACE(({}))REPRESENTATION_ITEM('')SURFACE())",
            ints(&um),
            ints(&vm),
            reals(&uk),
            reals(&vk),
            wrows.join(",")
        ))
    } else {
        w.add(&format!(
            "B_SPLINE_SURFACE_WITH_KNOTS('',{p},{q},{net},.UNSPECIFIED.,.F.,.F.,.F.,{},{},{},{},.UNSPECIFIED.)",
            ints(&um),
            ints(&vm),
            reals(&uk),
            reals(&vk)
        ))
    }
}

fn write_face(w: &mut Writer, f: &Face, edge_ids: &[usize]) -> usize {
    let surf = write_surface(w, f.surface());
    let oes: Vec<usize> = f
        .outer_loop()
        .iter()
        .map(|oe| w.add(&format!("ORIENTED_EDGE('',*,*,#{},{})", edge_ids[oe.edge], logical(oe.forward))))
        .collect();
    let lp = w.add(&format!("EDGE_LOOP('',{})", refs(&oes)));
    let bound = w.add(&format!("FACE_OUTER_BOUND('',#{lp},.T.)"));
    w.add(&format!("ADVANCED_FACE('',(#{bound}),#{surf},{})", logical(f.same_sense())))
}

fn logical(b: bool) -> &'static str {
    if b {
        ".T."
    } else {
        ".F."
    }
}

/// The solid of one shell; returns the `MANIFOLD_SOLID_BREP` id.
fn write_solid(w: &mut Writer, shell: &Shell, name: &str) -> usize {
    let vids: Vec<usize> = shell
        .vertices()
        .iter()
        .map(|v| {
            let p = w.point(&v.point());
            w.add(&format!("VERTEX_POINT('',#{p})"))
        })
        .collect();
    let eids: Vec<usize> = shell
        .edges()
        .iter()
        .map(|e| {
            let c = write_curve(w, e.curve());
            w.add(&format!("EDGE_CURVE('',#{},#{},#{c},.T.)", vids[e.start()], vids[e.end()]))
        })
        .collect();
    let fids: Vec<usize> = shell.faces().iter().map(|f| write_face(w, f, &eids)).collect();
    let sh = w.add(&format!("CLOSED_SHELL('',{})", refs(&fids)));
    w.add(&format!("MANIFOLD_SOLID_BREP({},#{sh})", step_string(name)))
}

/// Writes `bodies` as one STEP file (ISO 10303-21 text): one part (`PRODUCT`) and one
/// `MANIFOLD_SOLID_BREP` per body, millimetres. See the module documentation for the entities.
///
/// Errors ([`SplineError::CadExport`]): no bodies, an empty body name, a malformed time stamp, a
/// non-positive uncertainty.
pub fn write_step(bodies: &[Body], opts: &StepOptions) -> Result<String, SplineError> {
    let uncertainty = check_bodies(bodies, opts.uncertainty_mm)?;
    let ts = parse_timestamp(&opts.timestamp)?;
    let (schema, app_context, apd_name, apd_year) = match opts.schema {
        StepSchema::Ap214 => (
            "AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }",
            "core data for automotive mechanical design processes",
            "automotive_design",
            2001,
        ),
        StepSchema::Ap242 => (
            "AP242_MANAGED_MODEL_BASED_3D_ENGINEERING_MIM_LF { 1 0 10303 442 1 1 4 }",
            "managed model based 3d engineering",
            "ap242_managed_model_based_3d_engineering",
            2011,
        ),
    };
    let mut desc = vec![format!("jawcad B-rep export: {} bodies", bodies.len())];
    if let Some(p) = &opts.provenance {
        desc.extend(provenance_lines(p));
    }
    let desc: Vec<String> = desc.iter().map(|d| step_string(d)).collect();
    let version = format!("jawcad {}", jawcad_core::VERSION);
    let mut head = String::new();
    head.push_str("ISO-10303-21;\nHEADER;\n");
    head.push_str(&format!("FILE_DESCRIPTION(({}),'2;1');\n", desc.join(",\n  ")));
    head.push_str(&format!(
        "FILE_NAME({},{},({}),({}),{},{},'');\n",
        step_string(&opts.file_name),
        step_string(&ts.text),
        step_string(&opts.author),
        step_string(&opts.organization),
        step_string(&version),
        step_string(&version)
    ));
    head.push_str(&format!("FILE_SCHEMA(({}));\nENDSEC;\nDATA;\n", step_string(schema)));
    let mut w = Writer { out: head, next: 1 };
    let app = w.add(&format!("APPLICATION_CONTEXT({})", step_string(app_context)));
    w.add(&format!(
        "APPLICATION_PROTOCOL_DEFINITION('international standard','{apd_name}',{apd_year},#{app})"
    ));
    let pctx = w.add(&format!("PRODUCT_CONTEXT('',#{app},'mechanical')"));
    let pdctx = w.add(&format!("PRODUCT_DEFINITION_CONTEXT('part definition',#{app},'design')"));
    let mm = w.add("(LENGTH_UNIT()NAMED_UNIT(*)SI_UNIT(.MILLI.,.METRE.))");
    let rad = w.add("(NAMED_UNIT(*)PLANE_ANGLE_UNIT()SI_UNIT($,.RADIAN.))");
    let sr = w.add("(NAMED_UNIT(*)SI_UNIT($,.STERADIAN.)SOLID_ANGLE_UNIT())");
    let unc = w.add(&format!(
        "UNCERTAINTY_MEASURE_WITH_UNIT(LENGTH_MEASURE({}),#{mm},'distance_accuracy_value','confusion accuracy')",
        fmt_real(uncertainty)
    ));
    let ctx = w.add(&format!(
        "(GEOMETRIC_REPRESENTATION_CONTEXT(3)GLOBAL_UNCERTAINTY_ASSIGNED_CONTEXT((#{unc}))GLOBAL_UNIT_ASSIGNED_CONTEXT((#{mm},#{rad},#{sr}))REPRESENTATION_CONTEXT('3D','3D'))"
    ));
    for body in bodies {
        let name = step_string(&body.name);
        let material = body.material.as_deref().unwrap_or("");
        let origin = w.point(&Point3::origin());
        let z = w.add("DIRECTION('',(0.0,0.0,1.0))");
        let x = w.add("DIRECTION('',(1.0,0.0,0.0))");
        let axis = w.add(&format!("AXIS2_PLACEMENT_3D('',#{origin},#{z},#{x})"));
        let solid = write_solid(&mut w, &body.shell, &body.name);
        let absr = w.add(&format!("ADVANCED_BREP_SHAPE_REPRESENTATION({name},(#{axis},#{solid}),#{ctx})"));
        let prod = w.add(&format!("PRODUCT({name},{name},{},(#{pctx}))", step_string(material)));
        w.add(&format!("PRODUCT_RELATED_PRODUCT_CATEGORY('part',$,(#{prod}))"));
        let pdf = w.add(&format!("PRODUCT_DEFINITION_FORMATION('','',#{prod})"));
        let pd = w.add(&format!("PRODUCT_DEFINITION('design','',#{pdf},#{pdctx})"));
        let pds = w.add(&format!("PRODUCT_DEFINITION_SHAPE('','',#{pd})"));
        w.add(&format!("SHAPE_DEFINITION_REPRESENTATION(#{pds},#{absr})"));
        if let Some(m) = &body.material {
            let prop = w.add(&format!("PROPERTY_DEFINITION('material property','material name',#{pd})"));
            let item = w.add(&format!("DESCRIPTIVE_REPRESENTATION_ITEM('material name',{})", step_string(m)));
            let rep = w.add(&format!("REPRESENTATION('material name',(#{item}),#{ctx})"));
            w.add(&format!("PROPERTY_DEFINITION_REPRESENTATION(#{prop},#{rep})"));
        }
    }
    let mut out = w.out;
    out.push_str("ENDSEC;\nEND-ISO-10303-21;\n");
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strings_are_escaped_per_part_21() {
        assert_eq!(step_string("it's"), "'it''s'");
        assert_eq!(step_string("a\\b"), "'a\\\\b'");
        assert_eq!(step_string("Knochen \u{e4}"), "'Knochen \\X2\\00E4\\X0\\'");
    }

    #[test]
    fn knot_runs_count_multiplicities() {
        let (v, m) = knot_runs(&[0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0]);
        assert_eq!(v, vec![0.0, 0.5, 1.0]);
        assert_eq!(m, vec![3, 1, 3]);
    }
}
