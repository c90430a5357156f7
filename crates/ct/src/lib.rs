//! # jawcad-ct
//!
//! CT → bone model: the mandible paper's pipeline (`shared/papers/001`, §2.2–§4.2) from a CT volume
//! in HU (read by `jawcad-dicom`) to closed, outward bone surfaces in patient LPS millimetres, with
//! every stage measured: filters ([`filters`]), threshold and mandible separation ([`segment`]),
//! marching cubes on the mask-clamped CT ([`surface`]), the paper's clean-up chain ([`clean`]),
//! cortical/spongiosa layers, teeth and Table 1's materials ([`layers`]), contour overlays
//! ([`overlay`]), and the whole chain in one call ([`pipeline::mandible_from_scan`]).
//! Each stage is also a function of its own, as the CLI's `jawcad ct ...` subcommands use them.
//!
//! Guarantees: surfaces are closed and edge-manifold (marching cubes with a face-consistent table;
//! the clean-up steps keep that), outward (positive volume), in patient LPS mm; outputs are
//! deterministic for any thread count.
//!
//! ```
//! use jawcad_ct::pipeline::{mandible_from_scan, MandibleOptions};
//! use jawcad_core::NoProgress;
//! use jawcad_volume::Volume;
//! // A 2 mm cube of bone (+1000 HU) in air.
//! let mut v = Volume::<i16>::filled([12, 12, 12], [0.5; 3], -1000).unwrap();
//! for k in 4..8 { for j in 4..8 { for i in 4..8 { let l = v.linear(i, j, k); v.data_mut()[l] = 1000; } } }
//! let mut opts = MandibleOptions::default();
//! opts.filters = jawcad_ct::filters::FilterOptions::none();
//! opts.clean = jawcad_ct::clean::CleanOptions::none();
//! opts.segment.selection = jawcad_ct::segment::Selection::Largest;
//! let (res, report) = mandible_from_scan(&v, &opts, &NoProgress).unwrap();
//! // +450 HU lies 0.725 of the way from the air voxel to the bone voxel: a box of side
//! // 1.5 + 2 · 0.275 · 0.5 = 1.775 mm (5.59 mm³), its edges and corners bevelled by marching cubes.
//! let v = res.mesh.signed_volume();
//! assert!(v > 5.0 && v < 5.59, "{v}");
//! assert_eq!(report.segment.mandible_voxels, 64);
//! ```

pub mod clean;
pub mod crop;
mod error;
pub mod filters;
pub mod layers;
pub mod overlay;
pub mod pipeline;
pub mod segment;
pub mod surface;

pub use error::CtError;
pub use pipeline::{mandible_from_scan, MandibleOptions, MandibleReport, MandibleResult, SurfaceValues};
