//! # jawcad-dicom
//!
//! DICOM series and NIfTI files to and from [`jawcad_volume::Volume<i16>`] in Hounsfield units and patient LPS.
