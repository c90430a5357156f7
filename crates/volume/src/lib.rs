//! # jawcad-volume
//!
//! The one voxel-volume type of jawcad, [`Volume<T>`], and what is computed on voxels: filters,
//! segmentation and isosurfaces. Geometry is in patient LPS millimetres; conversion from scanner
//! formats (DICOM, NIfTI) happens once, in `jawcad-dicom`.
//!
//! ```
//! use jawcad_volume::Volume;
//! let v = Volume::<i16>::filled([4, 3, 2], [0.5, 0.5, 1.0], -1000).unwrap();
//! assert_eq!(v.len(), 24);
//! let p = v.index_to_lps([1.0, 2.0, 1.0]);
//! assert_eq!((p.x, p.y, p.z), (0.5, 1.0, 1.0));
//! ```

mod volume;

pub mod isosurface;

pub use volume::{Volume, VolumeError};

// ctseg: filters, thresholds, components, morphology and mandible separation.
pub mod components;
pub mod filter;
pub mod morphology;
mod seg_error;
pub mod separate;
pub mod threshold;
pub use seg_error::SegError;
// end ctseg
