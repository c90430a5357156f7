//! # jawcad-phantom
//!
//! Procedural, anatomically plausible test subjects with known truth, the embedded defaults of the
//! README and the fixtures of jawcad's tests:
//!
//! - [`mandible`]: an adult mandible as a signed-distance field, its closed surface and landmarks;
//! - [`ct`]: a CT volume of that jaw in Hounsfield units (air, soft tissue, cortical and cancellous
//!   bone, teeth, noise) on patient LPS geometry;
//! - [`arches`]: a pair of upper and lower dental arches with individual crowns, a gingiva base and a
//!   known true bite.
//!
//! Guarantees: everything is `f64` millimetres, deterministic (byte-identical for the same options,
//! whatever the thread count), and every mesh is closed and edge-manifold. Dimensions come from the
//! literature and are documented in each module and in `docs/phantoms.md`.
//!
//! ```
//! use jawcad_phantom::mandible::MandibleSdf;
//! let sdf = MandibleSdf::new(1.0).unwrap();
//! let lm = sdf.landmarks();
//! assert!(sdf.distance(&lm.gonion.left).abs() < 1e-3);
//! ```

mod error;
mod grid;

pub mod arch_scan;
pub mod arches;
pub mod ct;
pub mod mandible;
pub mod noise;
pub mod sdf;

pub use error::PhantomError;
