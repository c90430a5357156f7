//! VTU export: a [`TetMesh`] with point and cell fields as a VTK XML `UnstructuredGrid` for
//! ParaView.
//!
//! Format: "VTK File Formats", VTK User's Guide (Kitware, 11th ed., 2010), section "XML File
//! Formats", and the VTK cell-type table `vtkCellType.h`: `VTK_TETRA` = 10, `VTK_QUADRATIC_TETRA` =
//! 24. Our node order (corners, then the mid-edge nodes of [`crate::TET10_EDGES`]) is VTK's, so the
//! connectivity is written unchanged.
//!
//! Encoding: inline `format="binary"`, i.e. base64 of a little-endian `UInt64` byte count followed by
//! the raw little-endian array, one base64 stream per `DataArray` (what `vtkXMLWriter` writes without
//! compression). Chosen over ASCII because it keeps every `f64` bit-exact (no decimal round trip),
//! is about a third smaller than shortest-round-trip decimal text, and is several times faster to
//! write and for ParaView to read on 10⁵–10⁶-node models; it needs no compression library. The
//! document stays a plain XML file whose structure can be inspected with any text tool.
//!
//! Provenance is written as an XML comment after the declaration (VTK's expat parser ignores
//! comments). The body id of each element is always written as the `Int32` cell array `body`.
//! Coordinates are in the mesh's frame, mm.

use std::io::Write;
use std::path::Path;

use jawcad_core::{xml_escape, Provenance, Vector3};

use crate::{FeaError, StressField, TetMesh, TetOrder};

/// VTK cell type of a 4-node tetrahedron.
pub const VTK_TETRA: u8 = 10;
/// VTK cell type of a 10-node tetrahedron.
pub const VTK_QUADRATIC_TETRA: u8 = 24;

/// One named field for [`write_vtu`]: `values.len() = n · components`, entity-major
/// (`values[i·components + c]`), with `n` the number of nodes (point data) or elements (cell data).
#[derive(Debug, Clone, PartialEq)]
pub struct VtuField {
    /// Array name shown in ParaView (for example `displacement_mm`, `von_mises_mpa`).
    pub name: String,
    /// Components per entity: 1 (scalar), 3 (vector), 6 (symmetric tensor, VTK order
    /// xx, yy, zz, xy, yz, xz), or any other count up to 9.
    pub components: usize,
    /// The values, entity-major.
    pub values: Vec<f64>,
}

impl VtuField {
    /// A scalar field.
    pub fn scalar(name: &str, values: Vec<f64>) -> Self {
        VtuField { name: name.to_string(), components: 1, values }
    }

    /// A 3-vector field (for example displacements, mm).
    pub fn vector(name: &str, values: &[Vector3]) -> Self {
        VtuField {
            name: name.to_string(),
            components: 3,
            values: values.iter().flat_map(|v| [v.x, v.y, v.z]).collect(),
        }
    }

    /// A symmetric-tensor field, each entry in VTK's order `[xx, yy, zz, xy, yz, xz]` (which is also
    /// CalculiX's `.frd` order SXX, SYY, SZZ, SXY, SYZ, SZX). ParaView recognises six-component
    /// arrays as symmetric tensors.
    pub fn tensor(name: &str, values: &[[f64; 6]]) -> Self {
        VtuField { name: name.to_string(), components: 6, values: values.iter().flatten().copied().collect() }
    }

    fn check(&self, count: usize, what: &str) -> Result<(), FeaError> {
        let bad = |w: String| Err(FeaError::InvalidField { name: self.name.clone(), what: w });
        if self.name.is_empty() {
            return bad("the name is empty".into());
        }
        if self.name == "body" && what == "element" {
            return bad("`body` is reserved for the element body ids".into());
        }
        if !(1..=9).contains(&self.components) {
            return bad(format!("{} components (1 to 9 allowed)", self.components));
        }
        if self.values.len() != count * self.components {
            return bad(format!(
                "{} values, expected {count} {what}s x {} components = {}",
                self.values.len(),
                self.components,
                count * self.components
            ));
        }
        Ok(())
    }
}

/// The usual result fields of a solve for [`write_vtu`]: point data `displacement_mm` (vector),
/// `stress_mpa` (nodal tensor, VTK order xx, yy, zz, xy, yz, xz) and `von_mises_mpa` (nodal);
/// cell data `von_mises_mpa` (element maximum over its integration points).
pub fn result_fields(displacement_mm: &[Vector3], field: &StressField) -> (Vec<VtuField>, Vec<VtuField>) {
    // The crate's Voigt order is xx, yy, zz, xy, yz, zx: the same components as VTK's.
    let point = vec![
        VtuField::vector("displacement_mm", displacement_mm),
        VtuField::tensor("stress_mpa", &field.nodal_stress_mpa),
        VtuField::scalar("von_mises_mpa", field.nodal_von_mises_mpa.clone()),
    ];
    let cell = vec![VtuField::scalar("von_mises_mpa", field.element_von_mises_mpa.clone())];
    (point, cell)
}

/// Writes `mesh` with `point_data` (one entry per node) and `cell_data` (one per element) to `path`
/// as a VTK XML unstructured grid, atomically (temporary file, then rename). The element body ids
/// are added as the cell array `body`. Field names must be unique within each list.
pub fn write_vtu(
    path: &Path,
    mesh: &TetMesh,
    point_data: &[VtuField],
    cell_data: &[VtuField],
    provenance: &Provenance,
) -> Result<(), FeaError> {
    let (nn, ne) = (mesh.num_nodes(), mesh.num_elements());
    for f in point_data {
        f.check(nn, "node")?;
    }
    for f in cell_data {
        f.check(ne, "element")?;
    }
    for list in [point_data, cell_data] {
        for (i, f) in list.iter().enumerate() {
            if list[..i].iter().any(|g| g.name == f.name) {
                return Err(FeaError::InvalidField { name: f.name.clone(), what: "duplicate name".into() });
            }
        }
    }
    let path_str = path.display().to_string();
    jawcad_core::write_atomic(path, |w| write_document(w, mesh, point_data, cell_data, provenance)).map_err(
        |e| match e {
            jawcad_core::AtomicWriteError::Io { source, .. }
            | jawcad_core::AtomicWriteError::Write { source, .. } => {
                FeaError::Io { path: path_str.clone(), source }
            }
            other => {
                FeaError::Io { path: path_str.clone(), source: std::io::Error::other(other.to_string()) }
            }
        },
    )
}

fn write_document(
    w: &mut dyn Write,
    mesh: &TetMesh,
    point_data: &[VtuField],
    cell_data: &[VtuField],
    provenance: &Provenance,
) -> std::io::Result<()> {
    let (nn, ne) = (mesh.num_nodes(), mesh.num_elements());
    writeln!(w, "<?xml version=\"1.0\"?>")?;
    let prov = format!("{} parameters: {}", provenance.one_line(), provenance.parameters);
    writeln!(w, "<!-- {} -->", comment_safe(&prov))?;
    writeln!(
        w,
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
    )?;
    writeln!(w, "  <UnstructuredGrid>")?;
    writeln!(w, "    <Piece NumberOfPoints=\"{nn}\" NumberOfCells=\"{ne}\">")?;

    writeln!(w, "      <PointData>")?;
    for f in point_data {
        float_array(w, &f.name, f.components, &f.values)?;
    }
    writeln!(w, "      </PointData>")?;

    writeln!(w, "      <CellData>")?;
    let body: Vec<u8> = mesh.body().iter().flat_map(|&b| (b as i32).to_le_bytes()).collect();
    data_array(w, "Int32", Some("body"), 1, &body)?;
    for f in cell_data {
        float_array(w, &f.name, f.components, &f.values)?;
    }
    writeln!(w, "      </CellData>")?;

    writeln!(w, "      <Points>")?;
    let pts: Vec<u8> = mesh.nodes().iter().flat_map(|p| [p.x, p.y, p.z]).flat_map(f64::to_le_bytes).collect();
    data_array(w, "Float64", None, 3, &pts)?;
    writeln!(w, "      </Points>")?;

    writeln!(w, "      <Cells>")?;
    let conn: Vec<u8> = mesh.elements().iter().flat_map(|&v| i64::from(v).to_le_bytes()).collect();
    data_array(w, "Int64", Some("connectivity"), 1, &conn)?;
    let npe = mesh.order().nodes_per_element() as i64;
    let offsets: Vec<u8> = (1..=ne as i64).flat_map(|k| (k * npe).to_le_bytes()).collect();
    data_array(w, "Int64", Some("offsets"), 1, &offsets)?;
    let cell_type = match mesh.order() {
        TetOrder::Linear => VTK_TETRA,
        TetOrder::Quadratic => VTK_QUADRATIC_TETRA,
    };
    data_array(w, "UInt8", Some("types"), 1, &vec![cell_type; ne])?;
    writeln!(w, "      </Cells>")?;

    writeln!(w, "    </Piece>")?;
    writeln!(w, "  </UnstructuredGrid>")?;
    writeln!(w, "</VTKFile>")?;
    Ok(())
}

fn float_array(w: &mut dyn Write, name: &str, components: usize, values: &[f64]) -> std::io::Result<()> {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    data_array(w, "Float64", Some(name), components, &bytes)
}

/// One `<DataArray format="binary">`: base64 of (UInt64 byte count ‖ data) as a single stream.
fn data_array(
    w: &mut dyn Write,
    ty: &str,
    name: Option<&str>,
    components: usize,
    data: &[u8],
) -> std::io::Result<()> {
    write!(w, "        <DataArray type=\"{ty}\"")?;
    if let Some(n) = name {
        write!(w, " Name=\"{}\"", xml_escape(n))?;
    }
    if components != 1 || name.is_none() {
        write!(w, " NumberOfComponents=\"{components}\"")?;
    }
    write!(w, " format=\"binary\">\n          ")?;
    let mut stream = Vec::with_capacity(8 + data.len());
    stream.extend_from_slice(&(data.len() as u64).to_le_bytes());
    stream.extend_from_slice(data);
    w.write_all(&base64_encode(&stream))?;
    writeln!(w, "\n        </DataArray>")
}

const B64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Standard base64 (RFC 4648, section 4) with `=` padding.
fn base64_encode(data: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(data.len().div_ceil(3) * 4);
    let mut chunks = data.chunks_exact(3);
    for c in &mut chunks {
        let n = (u32::from(c[0]) << 16) | (u32::from(c[1]) << 8) | u32::from(c[2]);
        out.extend_from_slice(&[
            B64[(n >> 18) as usize & 63],
            B64[(n >> 12) as usize & 63],
            B64[(n >> 6) as usize & 63],
            B64[n as usize & 63],
        ]);
    }
    match *chunks.remainder() {
        [a] => {
            let n = u32::from(a) << 16;
            out.extend_from_slice(&[B64[(n >> 18) as usize & 63], B64[(n >> 12) as usize & 63], b'=', b'=']);
        }
        [a, b] => {
            let n = (u32::from(a) << 16) | (u32::from(b) << 8);
            out.extend_from_slice(&[
                B64[(n >> 18) as usize & 63],
                B64[(n >> 12) as usize & 63],
                B64[(n >> 6) as usize & 63],
                b'=',
            ]);
        }
        _ => {}
    }
    out
}

/// An XML comment may not contain `--` (XML 1.0, section 2.5).
fn comment_safe(s: &str) -> String {
    let mut out = s.replace("--", "- -");
    while out.contains("--") {
        out = out.replace("--", "- -");
    }
    if out.ends_with('-') {
        out.push(' ');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_test_vectors() {
        // RFC 4648, section 10.
        let cases = [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ];
        for (plain, enc) in cases {
            assert_eq!(String::from_utf8(base64_encode(plain.as_bytes())).unwrap(), enc);
        }
    }

    #[test]
    fn comments_never_contain_double_dashes() {
        assert_eq!(comment_safe("a---b-"), "a- - -b- ");
        assert!(!comment_safe("----").contains("--"));
    }
}
