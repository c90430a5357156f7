//! # jawcad-dicom
//!
//! CT scans — a DICOM series or a NIfTI-1 file — to [`jawcad_volume::Volume<i16>`] in Hounsfield units
//! and patient LPS millimetres, and volumes back to NIfTI and DICOM. This is the only jawcad crate that
//! knows either format: conversion to HU (rescale slope and intercept) and to LPS (NIfTI's RAS affine,
//! DICOM's ImagePositionPatient and ImageOrientationPatient) happens here, once.
//!
//! - [`read_scan`]: the one entry point. A DICOM folder, a DICOM file (its folder is read), or a
//!   `.nii` / `.nii.gz` file, to a volume and a serialisable [`ScanInfo`] (geometry, series, spacing
//!   and tilt reports, rescale, clamped voxels, SHA-256 of the inputs).
//! - [`dicom_read`]: a DICOM series, with series choice, sorting along the slice normal, detection of
//!   missing slices, uneven spacing and gantry tilt ([`dicom_geometry`]), and typed errors naming the
//!   file. Transfer syntaxes: implicit and explicit VR little endian, explicit VR big endian, deflated
//!   explicit VR little endian and RLE lossless always; JPEG baseline / extended / lossless with the
//!   cargo feature `codecs`, JPEG 2000 with `jpeg2000` (both off by default: about 4 min of CPU on a
//!   cold build); others are refused naming the
//!   syntax ([`transfer_syntax`]).
//! - [`nifti`]: read `.nii` / `.nii.gz` (both byte orders, the common datatypes, `scl_slope` /
//!   `scl_inter`, sform preferred over qform), write int16 CT and uint8 label maps
//!   ([`nifti::write_nifti_labels`], which 3D Slicer loads as a segmentation).
//! - [`dicom_write`]: write a CT series, one explicit-VR little-endian file per slice, atomically and
//!   deterministically (UIDs derived from a hash of the content).
//!
//! ```
//! use jawcad_dicom::dicom_write::{write_dicom_series, DicomWriteOptions};
//! use jawcad_dicom::{read_scan, ScanFormat, ScanReadOptions};
//! use jawcad_volume::Volume;
//! let dir = tempfile::tempdir().unwrap();
//! let series = dir.path().join("ct");
//! let data: Vec<i16> = (0..4 * 3 * 5).map(|n| n as i16 * 10 - 1000).collect();
//! let v = Volume::from_data([4, 3, 5], [0.5, 0.5, 1.25], jawcad_core::Point3::new(-10.0, 5.0, 40.0),
//!     jawcad_core::Matrix3::identity(), data).unwrap();
//! write_dicom_series(&series, &v, &DicomWriteOptions::default()).unwrap();
//! let (back, info) = read_scan(&series, &ScanReadOptions::default()).unwrap();
//! assert_eq!(back.data(), v.data());
//! assert_eq!(info.format, ScanFormat::Dicom);
//! assert_eq!((info.dims, info.spacing_mm), ([4, 3, 5], [0.5, 0.5, 1.25]));
//! assert_eq!(info.n_files, 5);
//! // The same volume as NIfTI reads back the same way.
//! let nii = dir.path().join("ct.nii.gz");
//! jawcad_dicom::nifti::write_nifti(&nii, &v, &Default::default()).unwrap();
//! let (n, ninfo) = read_scan(&nii, &ScanReadOptions::default()).unwrap();
//! assert_eq!((n.data(), ninfo.format), (v.data(), ScanFormat::Nifti));
//! ```

#[cfg(feature = "codecs")]
mod codecs;
pub mod dicom_geometry;
mod dicom_parse;
mod dicom_pixels;
pub mod dicom_read;
pub mod dicom_write;
mod error;
pub mod nifti;
mod scan;
pub mod transfer_syntax;

pub use error::{DicomError, SeriesSummary};
pub use scan::{read_scan, ScanFormat, ScanInfo, ScanReadOptions};
