//! CAD exchange: closed B-rep solids from NURBS patches and their STEP and IGES files.
//!
//! - [`brep`]: [`sew_patches`] matches the boundary curves of untrimmed NURBS patches into a closed,
//!   consistently oriented [`Shell`] (vertices, edges, faces, loops); a [`Body`] is one solid with a
//!   name and a material name.
//! - [`step`]: [`write_step`] writes bodies as ISO 10303-21 text (AP214 or AP242), one
//!   `MANIFOLD_SOLID_BREP` per body.
//! - [`iges`]: [`write_iges`] writes bodies as IGES 5.3, one manifold solid B-rep object (entity
//!   186) per body over rational B-spline surfaces (128) and curves (126).
//!
//! Coordinates are those of the patches (patient LPS mm for bone surfaces); files declare
//! millimetres. Output bytes depend only on the bodies and the options (the time stamp and the
//! provenance come from the options, never from the clock).

pub mod brep;
pub mod iges;
pub mod step;

pub use brep::{
    sew_patches, Body, Edge, EdgeUse, Face, OrientationPolicy, OrientedEdge, SewOptions, SewReport, Shell,
    Vertex,
};
pub use iges::{write_iges, IgesOptions};
pub use step::{write_step, StepOptions, StepSchema};

use crate::SplineError;
use jawcad_core::Provenance;

/// A real number as the shortest text that reads back to the same `f64`, always with a decimal point
/// and an upper-case exponent where one is needed (`1.5`, `-0.25`, `1.E-7`, `2.5E12`): valid as a
/// STEP (ISO 10303-21) `REAL` and as an IGES real. Negative zero is written as `0.0`.
pub(crate) fn fmt_real(x: f64) -> String {
    let x = if x == 0.0 { 0.0 } else { x };
    let s = format!("{x:?}");
    match s.split_once('e') {
        Some((mant, exp)) => {
            let mant = if mant.contains('.') { mant.to_string() } else { format!("{mant}.") };
            format!("{mant}E{exp}")
        }
        None => {
            if s.contains('.') {
                s
            } else {
                format!("{s}.")
            }
        }
    }
}

/// A validated time stamp `YYYY-MM-DDTHH:MM:SS` split into its six numbers.
pub(crate) struct Timestamp {
    pub(crate) text: String,
    pub(crate) parts: [u32; 6],
}

/// Parses `YYYY-MM-DDTHH:MM:SS` (ISO 8601, no zone, no fraction) as given in the writers' options.
pub(crate) fn parse_timestamp(s: &str) -> Result<Timestamp, SplineError> {
    let bad = || {
        SplineError::CadExport(format!(
            "time stamp '{s}' is not of the form YYYY-MM-DDTHH:MM:SS (for example 2026-12-14T09:30:00)"
        ))
    };
    let b = s.as_bytes();
    if b.len() != 19 || b[4] != b'-' || b[7] != b'-' || b[10] != b'T' || b[13] != b':' || b[16] != b':' {
        return Err(bad());
    }
    let num = |r: std::ops::Range<usize>| -> Result<u32, SplineError> {
        let t = &s[r];
        if t.bytes().all(|c| c.is_ascii_digit()) {
            t.parse::<u32>().map_err(|_| bad())
        } else {
            Err(bad())
        }
    };
    let parts = [num(0..4)?, num(5..7)?, num(8..10)?, num(11..13)?, num(14..16)?, num(17..19)?];
    let ok = (1..=12).contains(&parts[1])
        && (1..=31).contains(&parts[2])
        && parts[3] < 24
        && parts[4] < 60
        && parts[5] < 61;
    if !ok {
        return Err(bad());
    }
    Ok(Timestamp { text: s.to_string(), parts })
}

/// Provenance as header lines (each short enough for any reader).
pub(crate) fn provenance_lines(p: &Provenance) -> Vec<String> {
    let mut lines = vec![format!("provenance: {} {} {}", p.tool, p.version, p.operation)];
    for i in &p.inputs {
        lines.push(format!("input: {} sha256 {}", i.path, i.sha256));
    }
    let params = p.parameters.to_string();
    let chars: Vec<char> = params.chars().collect();
    for (k, chunk) in chars.chunks(160).enumerate() {
        let text: String = chunk.iter().collect();
        lines.push(if k == 0 { format!("parameters: {text}") } else { format!("parameters+ {text}") });
    }
    lines
}

/// Checks the bodies' names and returns the uncertainty to declare.
pub(crate) fn check_bodies(bodies: &[Body], uncertainty: Option<f64>) -> Result<f64, SplineError> {
    if bodies.is_empty() {
        return Err(SplineError::CadExport("no bodies to write".into()));
    }
    for (i, b) in bodies.iter().enumerate() {
        if b.name.trim().is_empty() {
            return Err(SplineError::CadExport(format!("body {i} has an empty name")));
        }
    }
    let u = uncertainty.unwrap_or_else(|| bodies.iter().map(|b| b.shell.tolerance_mm()).fold(0.0, f64::max));
    if !(u.is_finite() && u > 0.0) {
        return Err(SplineError::CadExport(format!("uncertainty must be positive and finite, got {u} mm")));
    }
    Ok(u)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reals_read_back_exactly_and_carry_a_point() {
        for &x in &[0.0, -0.0, 1.0, -2.5, 0.1, 1e-7, 123456.789, 2.5e12, 1.0 / 3.0, -7.0e-300] {
            let s = fmt_real(x);
            assert!(s.contains('.'), "{s}");
            assert!(!s.contains('e'), "{s}");
            let back: f64 = s.replace("E", "e").parse().unwrap();
            assert_eq!(back, x, "{s}");
        }
        assert_eq!(fmt_real(-0.0), "0.0");
        assert_eq!(fmt_real(1e-7), "1.E-7");
        assert_eq!(fmt_real(10.0), "10.0");
    }

    #[test]
    fn timestamps_are_checked() {
        let t = parse_timestamp("2026-12-14T09:30:05").unwrap();
        assert_eq!(t.parts, [2026, 12, 14, 9, 30, 5]);
        for bad in ["2026-12-14 09:30:05", "2026-13-14T09:30:05", "2026-12-14T09:30", "2026-1a-14T09:30:05"] {
            assert!(matches!(parse_timestamp(bad), Err(SplineError::CadExport(_))), "{bad}");
        }
    }
}
