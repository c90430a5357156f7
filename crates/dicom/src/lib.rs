//! # jawcad-dicom
//!
//! DICOM series and NIfTI-1 files to and from [`jawcad_volume::Volume<i16>`] in Hounsfield units and
//! patient LPS millimetres. This is the only jawcad crate that knows either format: conversion to HU
//! (rescale slope and intercept) and to LPS (NIfTI's RAS affine, DICOM's ImagePositionPatient and
//! ImageOrientationPatient) happens here, once.
//!
//! - [`nifti`]: read `.nii` / `.nii.gz` (both byte orders, the common integer and float datatypes,
//!   `scl_slope` / `scl_inter`, sform preferred over qform), write int16 with sform and qform.
//! - [`dicom_write`]: write a CT series, one explicit-VR little-endian file per slice, atomically and
//!   deterministically (UIDs derived from a hash of the content).
//! - [`dicom_read`]: read a folder of uncompressed little-endian (explicit or implicit VR) CT slices.
//!
//! ```
//! use jawcad_dicom::nifti::{read_nifti, write_nifti, NiftiWriteOptions};
//! use jawcad_volume::Volume;
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("ct.nii.gz");
//! let v = Volume::<i16>::filled([4, 3, 2], [0.5, 0.5, 1.0], -1000).unwrap();
//! write_nifti(&path, &v, &NiftiWriteOptions::default()).unwrap();
//! let (back, info) = read_nifti(&path).unwrap();
//! assert_eq!(back, v);
//! assert_eq!(info.datatype, 4);
//! ```

pub mod dicom_read;
pub mod dicom_write;
mod error;
pub mod nifti;

pub use error::DicomError;
