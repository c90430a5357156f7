//! # jawcad-reverse
//!
//! Automatic NURBS reconstruction of closed bone meshes (the mandible paper, part 2, done without
//! manual curve drawing): a quad layout on the mesh ([`layout`]), a parametrisation of every quad
//! region onto the unit square ([`param`]), and a global least-squares fit of one Bézier patch per
//! quad with shared boundary control points and G1 conditions across every boundary.
//!
//! Coordinates are those of the input mesh (patient LPS mm for meshes from CT).

mod error;
pub mod fit;
pub mod layout;
pub mod network;
pub mod param;
pub mod quality;
pub mod reconstruct;
mod sparse;

pub use error::ReverseError;
pub use network::{LayoutEdge, LayoutQuad, QuadLayout, QuadParam};
