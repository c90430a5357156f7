//! # jawcad-mesh
//!
//! The one triangle-mesh type of jawcad, [`TriMesh`], and everything computed on it: topology, BVH
//! queries, checks, repair, decimation, remeshing, smoothing and mesh-to-mesh distance.
//!
//! Guarantees: a `TriMesh` always has finite positions (mm) and triangle indices inside the vertex
//! array; derived data (edge topology, BVH, normals) is built on request from it and never stored in it.
//!
//! ```
//! use jawcad_mesh::TriMesh;
//! use jawcad_core::Point3;
//! // A unit right tetrahedron, outward-oriented.
//! let m = TriMesh::new(
//!     vec![Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 0.0, 0.0),
//!          Point3::new(0.0, 1.0, 0.0), Point3::new(0.0, 0.0, 1.0)],
//!     vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
//! ).unwrap();
//! assert!((m.signed_volume() - 1.0 / 6.0).abs() < 1e-15);
//! ```

mod error;
mod trimesh;

pub mod boolean;
pub mod bvh;
pub mod bvh_pairs;
pub mod check;
pub mod components;
pub mod decimate;
pub mod distance;
pub mod holefill;
pub mod normals;
pub mod primitives;
pub mod query;
pub mod remesh;
pub mod repair;
pub mod selfintersect;
pub mod smooth;
pub mod topology;
pub mod winding;

pub use error::MeshError;
pub use trimesh::{FaceLabels, TriMesh};
