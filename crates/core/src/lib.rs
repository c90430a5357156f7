//! # jawcad-core
//!
//! The ground floor of jawcad: the `f64` geometry aliases every crate uses, the one tolerance module,
//! axis-aligned boxes, progress reporting, provenance records and atomic (temporary file + rename)
//! output. It knows nothing of meshes, volumes or clinical domains.
//!
//! Units at every interface are millimetres, newtons, megapascals, seconds and degrees.
//!
//! ```
//! use jawcad_core::{Aabb, Point3};
//! let b = Aabb::from_points([Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 2.0, 3.0)]).unwrap();
//! assert_eq!(b.extent().z, 3.0);
//! ```

pub mod aabb;
pub mod atomic;
pub mod progress;
pub mod provenance;
pub mod rigid;
pub mod text;
pub mod tol;
pub mod toml_diag;

pub use aabb::Aabb;
pub use atomic::{write_atomic, AtomicWriteError};
pub use progress::{NoProgress, Progress};
pub use provenance::{sha256_hex, InputDigest, Provenance};
pub use rigid::{isometry_from_rows, isometry_to_rows};
pub use text::xml_escape;

/// A point in 3-D space, `f64`, millimetres. The frame is stated by whoever holds it.
pub type Point3 = nalgebra::Point3<f64>;
/// A 3-D vector, `f64`, millimetres.
pub type Vector3 = nalgebra::Vector3<f64>;
/// A 3×3 matrix, `f64`.
pub type Matrix3 = nalgebra::Matrix3<f64>;
/// A 4×4 matrix, `f64` (homogeneous transforms, row-major when serialised).
pub type Matrix4 = nalgebra::Matrix4<f64>;
/// A rigid motion (rotation + translation in mm).
pub type Isometry3 = nalgebra::Isometry3<f64>;
/// A unit quaternion rotation.
pub type UnitQuaternion = nalgebra::UnitQuaternion<f64>;

/// The jawcad version, as written into every output's provenance.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
