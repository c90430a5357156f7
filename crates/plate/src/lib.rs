//! # jawcad-plate
//!
//! Patient-specific reconstruction plate design, after the plate paper (`000_…` in the shared papers):
//! picks on a bone mesh → cubic spline → cubic smoothing spline → a rectangle swept along C1 and tilted
//! toward C2 → discs around screw holes and at the ends → separating-axis removal of intersecting
//! rectangles → countersunk screw holes by mesh boolean → STL / 3MF and a JSON report.
//!
//! Coordinates are in the bone mesh's own frame (mm); the case file's points are converted to it.

pub mod case;
pub mod checks;
pub mod cutter;
pub mod design;
mod error;
pub mod frame;
pub mod pairing;
pub mod report;
pub mod sat;
pub mod snap;
pub mod sweep;
pub mod width;

pub use error::PlateError;
