//! # jawcad-meshio
//!
//! Mesh file formats: STL (binary, ASCII), OBJ, PLY (ASCII, binary little and big endian), 3MF.
//! Readers are strict: every error is one line, `"<file>: <place>: <problem>"`, naming the file, the
//! byte offset or line, and what is wrong; no reader panics or allocates from a size it has not
//! checked against the file. Every reader returns a valid [`TriMesh`] (finite positions in mm, indices
//! in range); the frame of coordinates is the file's own.
//!
//! STL readers weld exactly: bit-identical corners become one vertex, in order of first appearance.
//!
//! ```
//! use jawcad_meshio::{read_mesh_bytes, write_mesh_to, MeshFormat};
//! use jawcad_mesh::TriMesh;
//! use jawcad_core::Point3;
//! let tetra = TriMesh::new(
//!     vec![Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 0.0, 0.0),
//!          Point3::new(0.0, 1.0, 0.0), Point3::new(0.0, 0.0, 1.0)],
//!     vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
//! ).unwrap();
//! let mut bytes = Vec::new();
//! write_mesh_to(&mut bytes, &tetra, MeshFormat::StlBinary, Some("example")).unwrap();
//! let back = read_mesh_bytes(&bytes, "tetra.stl", None).unwrap();
//! assert_eq!(back.n_vertices(), 4); // 12 corners welded to 4 vertices
//! assert!((back.signed_volume() - 1.0 / 6.0).abs() < 1e-12);
//! ```

pub mod corpus;
mod error;
pub mod markups;
pub mod obj;
pub mod ply;
pub mod stl;
pub mod threemf;
mod weld;
mod zip;

pub use corpus::{bad_input_cases, write_bad_input_corpus, BadInputCase, Expected};
pub use error::{MeshIoError, Place};
pub use markups::{
    read_markups_json, read_markups_json_all, read_point_list, read_pp, write_markups_json,
    write_markups_json_to, write_point_list, write_pp, write_pp_to, CoordinateSystem, MarkupSelect,
    MarkupsWriteOptions, PointFormat, PointList, PointListKind,
};
pub use obj::{read_obj, write_obj};
pub use ply::{read_ply, write_ply};
pub use stl::{read_stl, read_stl_ascii, read_stl_binary, write_stl_ascii, write_stl_binary};
pub use threemf::{read_3mf, write_3mf};

use jawcad_mesh::TriMesh;
use std::io::Write;
use std::path::Path;

/// The encoding of a PLY file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PlyEncoding {
    /// `format ascii 1.0`.
    Ascii,
    /// `format binary_little_endian 1.0`.
    BinaryLe,
    /// `format binary_big_endian 1.0`.
    BinaryBe,
}

/// A mesh file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MeshFormat {
    /// Binary STL (`f32` coordinates).
    StlBinary,
    /// ASCII STL.
    StlAscii,
    /// Wavefront OBJ.
    Obj,
    /// Stanford PLY in the given encoding.
    Ply(PlyEncoding),
    /// 3D Manufacturing Format (ZIP package).
    ThreeMf,
}

impl MeshFormat {
    /// The format for a file name's extension (case-insensitive): `.stl` is binary STL (reading
    /// sniffs ASCII), `.ply` is binary little-endian PLY (reading follows the header).
    pub fn from_path(path: &Path) -> Option<MeshFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "stl" => MeshFormat::StlBinary,
            "obj" => MeshFormat::Obj,
            "ply" => MeshFormat::Ply(PlyEncoding::BinaryLe),
            "3mf" => MeshFormat::ThreeMf,
            _ => return None,
        })
    }
}

/// Options for [`write_mesh`].
#[derive(Clone, Debug, Default)]
pub struct WriteOptions {
    /// The format; `None` picks it from the extension (`.stl` -> binary STL, `.ply` -> binary
    /// little-endian PLY).
    pub format: Option<MeshFormat>,
    /// A provenance line, written into the STL header (truncated to 80 bytes in binary STL), PLY and
    /// OBJ comments, or 3MF `Description` metadata.
    pub header: Option<String>,
}

/// Reads a mesh file; the format comes from the extension (STL: binary or ASCII sniffed; PLY and
/// 3MF: from their content).
pub fn read_mesh(path: &Path) -> Result<TriMesh, MeshIoError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| MeshIoError::Io { file: name.clone(), source })?;
    read_mesh_bytes(&bytes, &name, None)
}

/// Reads a mesh from bytes. `name` is the file name used in errors and, when `format_hint` is
/// `None`, to choose the format by extension. Any STL hint sniffs binary versus ASCII; any PLY hint
/// follows the file's own header.
pub fn read_mesh_bytes(
    bytes: &[u8],
    name: &str,
    format_hint: Option<MeshFormat>,
) -> Result<TriMesh, MeshIoError> {
    let format = match format_hint.or_else(|| MeshFormat::from_path(Path::new(name))) {
        Some(f) => f,
        None => {
            return Err(MeshIoError::Unsupported {
                file: name.to_string(),
                problem: "unknown mesh format: expected extension .stl, .obj, .ply or .3mf".into(),
            })
        }
    };
    match format {
        MeshFormat::StlBinary | MeshFormat::StlAscii => read_stl(bytes, name),
        MeshFormat::Obj => read_obj(bytes, name),
        MeshFormat::Ply(_) => read_ply(bytes, name),
        MeshFormat::ThreeMf => read_3mf(bytes, name),
    }
}

/// Writes a mesh atomically (temporary file, then rename) with [`jawcad_core::write_atomic`].
pub fn write_mesh(path: &Path, mesh: &TriMesh, opts: &WriteOptions) -> Result<(), MeshIoError> {
    let name = path.display().to_string();
    let format =
        opts.format.or_else(|| MeshFormat::from_path(path)).ok_or_else(|| MeshIoError::Unsupported {
            file: name.clone(),
            problem: "unknown mesh format: expected extension .stl, .obj, .ply or .3mf".into(),
        })?;
    let header = opts.header.as_deref();
    jawcad_core::write_atomic(path, |w| write_format(w, mesh, format, header)).map_err(|e| match e {
        jawcad_core::AtomicWriteError::Io { source, .. }
        | jawcad_core::AtomicWriteError::Write { source, .. } => {
            MeshIoError::Io { file: name.clone(), source }
        }
        other => MeshIoError::Io { file: name.clone(), source: std::io::Error::other(other.to_string()) },
    })
}

fn write_format(
    w: &mut dyn Write,
    mesh: &TriMesh,
    format: MeshFormat,
    header: Option<&str>,
) -> std::io::Result<()> {
    match format {
        MeshFormat::StlBinary => write_stl_binary(w, mesh, header),
        MeshFormat::StlAscii => write_stl_ascii(w, mesh, header),
        MeshFormat::Obj => write_obj(w, mesh, header),
        MeshFormat::Ply(enc) => write_ply(w, mesh, enc, header),
        MeshFormat::ThreeMf => write_3mf(w, mesh, header),
    }
}

/// Writes a mesh to any writer in the given format (errors are reported for the file `<output>`).
pub fn write_mesh_to(
    w: &mut dyn Write,
    mesh: &TriMesh,
    format: MeshFormat,
    header: Option<&str>,
) -> Result<(), MeshIoError> {
    write_format(w, mesh, format, header)
        .map_err(|source| MeshIoError::Io { file: "<output>".into(), source })
}
