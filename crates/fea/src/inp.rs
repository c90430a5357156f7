//! Export of a [`Model`] as an Abaqus/CalculiX input deck (`.inp`), so that users can run the same
//! model in their own solver and so that tests can compare with CalculiX.
//!
//! Keywords follow the CalculiX CrunchiX User's Manual, version 2.20 (G. Dhondt, 2022), which
//! reads the Abaqus keyword syntax: `*NODE`, `*ELEMENT` (C3D4, C3D10), `*MATERIAL`, `*ELASTIC`,
//! `*SOLID SECTION`, `*BOUNDARY`, `*EQUATION`, `*SPRING` (SPRINGA), `*SURFACE`, `*CONTACT PAIR`,
//! `*SURFACE INTERACTION`, `*SURFACE BEHAVIOR`, `*STEP`, `*STATIC`, `*CLOAD`, `*NODE FILE`,
//! `*EL FILE`.
//!
//! Mapping of the model (node `n` is CalculiX node `n + 1`, element `e` is element `e + 1`):
//! - each body is an `ELSET` `B<i>_<NAME>` with its own material `M<i>_<NAME>` and solid section;
//! - fixed dofs are `*BOUNDARY` lines in the step (with their prescribed values);
//! - an [`crate::MpcConstraint`] `u_s = Σ c·u_m + offset` is `*EQUATION` `u_s − Σ c·u_m − offset·u_R = 0`,
//!   the slave first (CalculiX eliminates the first term); `u_R` is the x dof of a reference node
//!   fixed at 1 (written only when some offset is non-zero);
//! - a [`crate::NormalSupport`] `n·u = 0` is a three-term `*EQUATION` whose eliminated dof is the
//!   node's free axis with the largest `|n_k|`;
//! - a [`Penalty`] `½k(Σ c·u − g)²` becomes an auxiliary node `A` whose x dof is bound by
//!   `*EQUATION` to `Σ c·u`, and a SPRINGA of stiffness `k` between `A` and a second auxiliary node
//!   `B` one millimetre further along x whose x dof is prescribed to `g` (their y and z dofs are
//!   fixed). In a linear step SPRINGA acts along the line `A → B`, that is along x, so its energy is
//!   exactly `½k(u_Ax − u_Bx)²`. (SPRING2 would need no geometry, but CalculiX 2.20 ignores it in
//!   static steps: a test deck gave zero displacement.)
//! - nodal forces are `*CLOAD`; results are requested as `*NODE FILE` U and `*EL FILE` S (nodal
//!   stresses extrapolated and averaged by CalculiX) in the `.frd` file.
//!
//! Contact pairs from [`InpOptions::contact`] are written as element-face surfaces of the faces the
//! contact search of [`crate::contact`] selects, `*CONTACT PAIR, TYPE=SURFACE TO SURFACE`
//! and `*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=LINEAR` with the spec's penalty slope (MPa/mm);
//! a frictional pair adds `*FRICTION` with μ and the same slope as the stick slope. Provenance is written as `**` comment lines.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;

use jawcad_core::Provenance;

use crate::contact::{contact_faces, ContactPair};
use crate::{FeaError, Model, Penalty, TetOrder};

/// Options of [`write_inp`].
#[derive(Debug, Clone, Default)]
pub struct InpOptions {
    /// Provenance written as `**` comments at the top of the deck.
    pub provenance: Option<Provenance>,
    /// Frictionless contact pairs written as CalculiX surface-to-surface contact. The model itself
    /// should then carry no penalty terms of its own for these pairs (those are what
    /// [`crate::contact::solve_with_contact`] adds while it iterates).
    pub contact: Vec<ContactPair>,
}

/// What [`write_inp`] wrote.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct InpReport {
    /// Model nodes written.
    pub nodes: usize,
    /// Elements written.
    pub elements: usize,
    /// Auxiliary nodes added for penalty springs and MPC offsets (numbered after the model's).
    pub auxiliary_nodes: usize,
    /// `*EQUATION`s written (MPCs, normal supports, penalty bindings).
    pub equations: usize,
    /// SPRINGA elements written (one per penalty term).
    pub springs: usize,
    /// Contact pairs written, with their slave and master face counts.
    pub contact_faces: Vec<(usize, usize)>,
}

/// CalculiX face number (S1..S4) of our local face `f` (opposite corner `f`, see
/// [`crate::TET_FACES`]). CalculiX's tetrahedron faces are 1-2-3, 1-4-2, 2-4-3 and 3-4-1 (1-based
/// corners), i.e. opposite corners 4, 3, 1 and 2.
pub const CCX_FACE_OF_LOCAL: [u8; 4] = [3, 4, 2, 1];

/// Writes `model` to `path` as a CalculiX/Abaqus deck, atomically.
pub fn write_inp(path: &Path, model: &Model, opts: &InpOptions) -> Result<InpReport, FeaError> {
    let deck = build_deck(model, opts)?;
    let path_str = path.display().to_string();
    jawcad_core::write_atomic(path, |w: &mut dyn Write| w.write_all(deck.text.as_bytes())).map_err(|e| {
        match e {
            jawcad_core::AtomicWriteError::Io { source, .. }
            | jawcad_core::AtomicWriteError::Write { source, .. } => {
                FeaError::Io { path: path_str.clone(), source }
            }
            other => {
                FeaError::Io { path: path_str.clone(), source: std::io::Error::other(other.to_string()) }
            }
        }
    })?;
    Ok(deck.report)
}

struct Deck {
    text: String,
    report: InpReport,
}

/// An upper-case name of letters, digits and underscores (CalculiX names are case-insensitive and at
/// most 80 characters).
fn set_name(prefix: &str, index: usize, name: &str) -> String {
    let clean: String =
        name.chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_uppercase() } else { '_' }).collect();
    let mut s = format!("{prefix}{index}_{clean}");
    s.truncate(80);
    s
}

/// A real for the deck: the shortest round-trip decimal in exponent form (`1.5e-7`) where it fits
/// in 20 characters, else 13 significant digits (CalculiX reads at most 20 characters per field:
/// a 21-character `-4.166666666666655E-1` is a fatal input error).
fn num(v: f64) -> String {
    let s = format!("{v:e}");
    if s.len() <= 20 {
        s
    } else {
        format!("{v:.12e}")
    }
}

fn check_finite(v: f64, what: impl Fn() -> String) -> Result<(), FeaError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(FeaError::InpExport { what: format!("{} is not finite ({v})", what()) })
    }
}

/// Merges repeated dofs and drops zero coefficients, in dof order (deterministic).
fn merged_terms(terms: &[(u32, f64)]) -> BTreeMap<u32, f64> {
    let mut m = BTreeMap::new();
    for &(d, c) in terms {
        *m.entry(d).or_insert(0.0) += c;
    }
    m.retain(|_, c| *c != 0.0);
    m
}

/// Writes one `*EQUATION` (terms: CalculiX node id, dof 1..3, coefficient), four terms a line.
fn push_equation(out: &mut String, terms: &[(usize, u8, f64)]) {
    out.push_str("*EQUATION\n");
    out.push_str(&format!("{}\n", terms.len()));
    for chunk in terms.chunks(4) {
        let line: Vec<String> = chunk.iter().map(|(n, d, c)| format!("{n}, {d}, {}", num(*c))).collect();
        out.push_str(&line.join(", "));
        out.push('\n');
    }
}

fn push_comment(out: &mut String, text: &str) {
    // Input lines are limited to 132 characters; wrap comments well below that.
    let chars: Vec<char> = text.chars().filter(|c| *c != '\n' && *c != '\r').collect();
    for chunk in chars.chunks(120) {
        out.push_str("** ");
        out.extend(chunk.iter());
        out.push('\n');
    }
}

fn build_deck(model: &Model, opts: &InpOptions) -> Result<Deck, FeaError> {
    let mesh = &model.mesh;
    let nn = mesh.num_nodes();
    let ne = mesh.num_elements();
    let ndof = 3 * nn;
    let dof_check = |d: u32, what: &str| -> Result<(), FeaError> {
        if (d as usize) < ndof {
            Ok(())
        } else {
            Err(FeaError::InpExport { what: format!("{what} names dof {d}, but the model has {ndof} dofs") })
        }
    };
    let node_check = |n: u32, what: &str| -> Result<(), FeaError> {
        if (n as usize) < nn {
            Ok(())
        } else {
            Err(FeaError::InpExport { what: format!("{what} names node {n}, but the model has {nn} nodes") })
        }
    };
    if let Some((e, &b)) = mesh.body().iter().enumerate().find(|(_, &b)| b as usize >= model.bodies.len()) {
        return Err(FeaError::InpExport {
            what: format!("element {e} has body id {b}, but there are {} bodies", model.bodies.len()),
        });
    }

    let mut out = String::with_capacity(64 * (nn + ne) + 4096);
    push_comment(
        &mut out,
        "CalculiX/Abaqus deck written by jawcad-fea (units: mm, N, MPa; displacements in mm)",
    );
    if let Some(p) = &opts.provenance {
        push_comment(&mut out, &format!("provenance: {}", p.one_line()));
        push_comment(&mut out, &format!("parameters: {}", p.parameters));
    }
    out.push_str("*HEADING\n");
    out.push_str(&format!(
        "jawcad model: {nn} nodes, {ne} {:?} tetrahedra, {} bodies\n",
        mesh.order(),
        model.bodies.len()
    ));

    // Nodes.
    out.push_str("*NODE, NSET=NALL\n");
    for (i, p) in mesh.nodes().iter().enumerate() {
        out.push_str(&format!("{}, {}, {}, {}\n", i + 1, num(p.x), num(p.y), num(p.z)));
    }

    // Dofs already eliminated (for choosing the eliminated dof of normal supports).
    let mut eliminated = vec![false; ndof];
    for f in &model.fixed {
        node_check(f.node, "a fixed dof")?;
        if f.axis > 2 {
            return Err(FeaError::InpExport {
                what: format!("fixed dof of node {} has axis {}", f.node, f.axis),
            });
        }
        check_finite(f.value_mm, || format!("the prescribed value of node {} axis {}", f.node, f.axis))?;
        eliminated[3 * f.node as usize + f.axis as usize] = true;
    }
    for (i, m) in model.mpcs.iter().enumerate() {
        dof_check(m.slave, &format!("MPC {i}"))?;
        eliminated[m.slave as usize] = true;
    }

    // Auxiliary nodes: a reference node for MPC offsets, two per penalty.
    let mut aux_nodes: Vec<String> = Vec::new();
    let mut aux_fixed: Vec<(usize, u8, f64)> = Vec::new();
    let mut next_id = nn + 1;
    let needs_ref = model.mpcs.iter().any(|m| m.offset_mm != 0.0);
    let mut spring_pairs: Vec<(usize, usize, f64)> = Vec::new();
    let ref_node = if needs_ref {
        let (r, r2) = (next_id, next_id + 1);
        next_id += 2;
        let p = mesh.nodes().first().copied().unwrap_or_else(jawcad_core::Point3::origin);
        aux_nodes.push(format!("{r}, {}, {}, {}", num(p.x), num(p.y), num(p.z)));
        aux_nodes.push(format!("{r2}, {}, {}, {}", num(p.x + 1.0), num(p.y), num(p.z)));
        aux_fixed.push((r, 1, 1.0));
        for (n, d) in [(r, 2), (r, 3), (r2, 1), (r2, 2), (r2, 3)] {
            aux_fixed.push((n, d, 0.0));
        }
        // A spring between two fully prescribed nodes adds nothing to the free dofs; it only makes
        // the reference node belong to an element, so that CalculiX keeps its dofs.
        spring_pairs.push((r, r2, 1.0));
        Some(r)
    } else {
        None
    };

    let mut equations = String::new();
    let mut n_equations = 0usize;
    for (i, m) in model.mpcs.iter().enumerate() {
        check_finite(m.offset_mm, || format!("the offset of MPC {i}"))?;
        let mut terms: Vec<(usize, u8, f64)> = vec![(m.slave as usize / 3 + 1, (m.slave % 3) as u8 + 1, 1.0)];
        for (&d, &c) in &merged_terms(&m.masters) {
            dof_check(d, &format!("MPC {i}"))?;
            check_finite(c, || format!("a coefficient of MPC {i}"))?;
            if d == m.slave {
                return Err(FeaError::InpExport {
                    what: format!("MPC {i} names its slave dof among its masters"),
                });
            }
            terms.push((d as usize / 3 + 1, (d % 3) as u8 + 1, -c));
        }
        if let Some(r) = ref_node.filter(|_| m.offset_mm != 0.0) {
            terms.push((r, 1, -m.offset_mm));
        }
        push_equation(&mut equations, &terms);
        n_equations += 1;
    }
    for (i, s) in model.normal_supports.iter().enumerate() {
        node_check(s.node, &format!("normal support {i}"))?;
        let n = s.normal;
        if !(n.x.is_finite() && n.y.is_finite() && n.z.is_finite()) || n.norm() == 0.0 {
            return Err(FeaError::InpExport { what: format!("normal support {i} has normal {n:?}") });
        }
        let base = 3 * s.node as usize;
        let mut axes = [0usize, 1, 2];
        axes.sort_by(|&a, &b| n[b].abs().total_cmp(&n[a].abs()));
        let Some(&dep) = axes.iter().find(|&&a| n[a] != 0.0 && !eliminated[base + a]) else {
            return Err(FeaError::InpExport {
                what: format!(
                    "normal support {i} at node {}: every dof along its normal is already fixed or eliminated",
                    s.node
                ),
            });
        };
        eliminated[base + dep] = true;
        let mut terms = vec![(s.node as usize + 1, dep as u8 + 1, n[dep])];
        for a in 0..3 {
            if a != dep && n[a] != 0.0 {
                terms.push((s.node as usize + 1, a as u8 + 1, n[a]));
            }
        }
        push_equation(&mut equations, &terms);
        n_equations += 1;
    }
    for (i, pen) in model.penalties.iter().enumerate() {
        let terms = merged_terms(&pen.terms);
        check_penalty(pen, i, ndof)?;
        if terms.is_empty() {
            continue;
        }
        let (a, b) = (next_id, next_id + 1);
        next_id += 2;
        let first_node = (*terms.keys().next().unwrap_or(&0) / 3) as usize;
        let p = mesh.nodes()[first_node];
        aux_nodes.push(format!("{a}, {}, {}, {}", num(p.x), num(p.y), num(p.z)));
        aux_nodes.push(format!("{b}, {}, {}, {}", num(p.x + 1.0), num(p.y), num(p.z)));
        let mut eq = vec![(a, 1u8, 1.0)];
        for (&d, &c) in &terms {
            eq.push((d as usize / 3 + 1, (d % 3) as u8 + 1, -c));
        }
        push_equation(&mut equations, &eq);
        n_equations += 1;
        aux_fixed.push((b, 1, pen.gap_mm));
        for (n, d) in [(a, 2), (a, 3), (b, 2), (b, 3)] {
            aux_fixed.push((n, d, 0.0));
        }
        spring_pairs.push((a, b, pen.stiffness_n_per_mm));
    }
    if !aux_nodes.is_empty() {
        out.push_str("*NODE\n");
        for l in &aux_nodes {
            out.push_str(l);
            out.push('\n');
        }
    }

    // Elements, one ELSET per body.
    let (ty, npe) = match mesh.order() {
        TetOrder::Linear => ("C3D4", 4),
        TetOrder::Quadratic => ("C3D10", 10),
    };
    let body_sets: Vec<String> =
        model.bodies.iter().enumerate().map(|(i, b)| set_name("B", i, &b.name)).collect();
    for (bi, set) in body_sets.iter().enumerate() {
        let mut any = false;
        for e in 0..ne {
            if mesh.body()[e] as usize != bi {
                continue;
            }
            if !any {
                out.push_str(&format!("*ELEMENT, TYPE={ty}, ELSET={set}\n"));
                any = true;
            }
            // Writing into a String cannot fail.
            let _ = write!(out, "{}", e + 1);
            for &v in &mesh.elements()[e * npe..(e + 1) * npe] {
                let _ = write!(out, ", {}", v + 1);
            }
            out.push('\n');
        }
    }
    // Springs, grouped by stiffness (bit-exact) in first-appearance order.
    let mut spring_sets: Vec<(f64, Vec<(usize, usize)>)> = Vec::new();
    for &(a, b, k) in &spring_pairs {
        match spring_sets.iter_mut().find(|(kk, _)| kk.to_bits() == k.to_bits()) {
            Some((_, list)) => list.push((a, b)),
            None => spring_sets.push((k, vec![(a, b)])),
        }
    }
    let mut eid = ne + 1;
    for (i, (_, list)) in spring_sets.iter().enumerate() {
        out.push_str(&format!("*ELEMENT, TYPE=SPRINGA, ELSET=SPRINGS{}\n", i + 1));
        for &(a, b) in list {
            out.push_str(&format!("{eid}, {a}, {b}\n"));
            eid += 1;
        }
    }

    // Materials and sections.
    for (i, b) in model.bodies.iter().enumerate() {
        let m = &b.material;
        check_finite(m.youngs_mpa, || format!("Young's modulus of body {i}"))?;
        check_finite(m.poisson, || format!("Poisson's ratio of body {i}"))?;
        let mat = set_name("M", i, &m.name);
        out.push_str(&format!(
            "*MATERIAL, NAME={mat}\n*ELASTIC\n{}, {}\n",
            num(m.youngs_mpa),
            num(m.poisson)
        ));
        if mesh.body().iter().any(|&x| x as usize == i) {
            out.push_str(&format!("*SOLID SECTION, ELSET={}, MATERIAL={mat}\n", body_sets[i]));
        }
    }
    for (i, (k, _)) in spring_sets.iter().enumerate() {
        out.push_str(&format!("*SPRING, ELSET=SPRINGS{}\n\n{}\n", i + 1, num(*k)));
    }

    out.push_str(&equations);

    // Contact pairs.
    let mut contact_report = Vec::new();
    for (ci, spec) in opts.contact.iter().enumerate() {
        let faces = contact_faces(mesh, spec)?;
        let (sname, mname, iname) =
            (format!("CSLAVE{}", ci + 1), format!("CMASTER{}", ci + 1), format!("CINT{}", ci + 1));
        for (name, list) in [(&sname, &faces.slave), (&mname, &faces.master)] {
            out.push_str(&format!("*SURFACE, NAME={name}, TYPE=ELEMENT\n"));
            for f in list {
                out.push_str(&format!(
                    "{}, S{}\n",
                    f.element as usize + 1,
                    CCX_FACE_OF_LOCAL[f.local_face as usize]
                ));
            }
        }
        out.push_str(&format!(
            "*CONTACT PAIR, INTERACTION={iname}, TYPE=SURFACE TO SURFACE\n{sname}, {mname}\n"
        ));
        out.push_str(&format!(
            "*SURFACE INTERACTION, NAME={iname}\n*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=LINEAR\n{}\n",
            num(spec.penalty_mpa_per_mm)
        ));
        if spec.friction_coefficient > 0.0 {
            // μ and the stick slope (MPa/mm), the normal penalty's as in crate::contact.
            out.push_str(&format!(
                "*FRICTION\n{}, {}\n",
                num(spec.friction_coefficient),
                num(spec.penalty_mpa_per_mm)
            ));
        }
        contact_report.push((faces.slave.len(), faces.master.len()));
    }

    // The step.
    out.push_str("*STEP\n*STATIC\n");
    let mut bc: Vec<(usize, u8, f64)> =
        model.fixed.iter().map(|f| (f.node as usize + 1, f.axis + 1, f.value_mm)).collect();
    bc.extend_from_slice(&aux_fixed);
    if !bc.is_empty() {
        out.push_str("*BOUNDARY\n");
        for (n, d, v) in bc {
            out.push_str(&format!("{n}, {d}, {d}, {}\n", num(v)));
        }
    }
    if !model.forces.is_empty() {
        out.push_str("*CLOAD\n");
        for (i, f) in model.forces.iter().enumerate() {
            node_check(f.node, &format!("nodal force {i}"))?;
            for a in 0..3 {
                let v = f.force_n[a];
                check_finite(v, || format!("nodal force {i}"))?;
                if v != 0.0 {
                    out.push_str(&format!("{}, {}, {}\n", f.node + 1, a + 1, num(v)));
                }
            }
        }
    }
    out.push_str("*NODE FILE\nU\n*EL FILE\nS\n*END STEP\n");

    let report = InpReport {
        nodes: nn,
        elements: ne,
        auxiliary_nodes: aux_nodes.len(),
        equations: n_equations,
        springs: spring_pairs.len(),
        contact_faces: contact_report,
    };
    Ok(Deck { text: out, report })
}

fn check_penalty(pen: &Penalty, i: usize, ndof: usize) -> Result<(), FeaError> {
    if !(pen.stiffness_n_per_mm.is_finite() && pen.stiffness_n_per_mm > 0.0) {
        return Err(FeaError::InpExport {
            what: format!("penalty {i} has stiffness {} N/mm", pen.stiffness_n_per_mm),
        });
    }
    check_finite(pen.gap_mm, || format!("the gap of penalty {i}"))?;
    for &(d, c) in &pen.terms {
        if d as usize >= ndof {
            return Err(FeaError::InpExport {
                what: format!("penalty {i} names dof {d}, but the model has {ndof} dofs"),
            });
        }
        check_finite(c, || format!("a coefficient of penalty {i}"))?;
    }
    Ok(())
}

/// The `.inp` text of `model` without writing a file (for tests and for callers that stream it).
pub fn inp_string(model: &Model, opts: &InpOptions) -> Result<String, FeaError> {
    Ok(build_deck(model, opts)?.text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reals_fit_calculix_fields() {
        for v in [
            -4.166666666666655e-1,
            -1.2345678901234567e-300,
            1.0,
            0.0,
            2.4999999999999992e-1,
            f64::MIN_POSITIVE,
        ] {
            let s = num(v);
            assert!(s.len() <= 20, "{s}");
            let back: f64 = s.parse().unwrap();
            assert!((back - v).abs() <= 1e-12 * v.abs(), "{s}");
        }
        assert_eq!(num(1.5e-7), "1.5e-7");
    }

    #[test]
    fn names_are_upper_case_identifiers() {
        assert_eq!(set_name("B", 3, "screw-3 left"), "B3_SCREW_3_LEFT");
        assert!(set_name("M", 0, &"x".repeat(200)).len() <= 80);
    }
}
