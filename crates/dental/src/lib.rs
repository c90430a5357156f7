//! # jawcad-dental
//!
//! The virtual plaster model of the plaster paper (`../shared/papers/002_…`): partial scans of an
//! arch merged by ICP, scans repaired, the upper arch brought into occlusion with the lower one
//! automatically (arch-form rigid fit, then settling under gravity with collision response), Tweed and
//! GNA bases grown onto the scans by a mass-spring-damper blend, and the orthodontic measurements.
//!
//! Coordinates are those of the input scans (mm) unless a type says otherwise; the occlusal frame is
//! described in [`frame`].

mod error;
pub mod frame;
pub mod report;

pub use error::DentalError;
pub use frame::{ArchFrame, Jaw};

// --- helper icp: modules below ---
pub mod icp;
pub mod merge;
pub mod nn;
pub mod scan_repair;

// --- helper occlude: modules below ---
pub mod archform;
pub mod coarse;
pub mod compare;
pub mod occlude;
pub mod occlude_refine;
pub mod occlusal_plane;
pub mod settle;

// --- helper base: modules below ---
pub mod base;
mod base_geom;
mod base_outline;
mod base_repair;
mod base_strip;
pub mod blend;
pub mod measure;
pub mod overlay;
pub mod section;
pub mod trim;
