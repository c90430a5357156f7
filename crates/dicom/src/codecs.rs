//! Decoding of compressed (encapsulated) pixel data through dicom-rs' transfer-syntax registry
//! (`dicom-transfer-syntax-registry`, pure-Rust `jpeg-decoder` for JPEG baseline, extended and
//! lossless, ITU-T T.81; `openjp2` for JPEG 2000, ITU-T T.800, with the `jpeg2000` feature). Only the
//! codec is borrowed: the header, geometry and the HU conversion stay this crate's own.

use crate::dicom_parse::SliceHeader;
use crate::dicom_pixels::{unsupported_ts, PixelLayout};
use crate::DicomError;
use dicom_encoding::adapters::{PixelDataObject, RawPixelData};
use dicom_encoding::transfer_syntax::{Codec, TransferSyntaxIndex};
use dicom_transfer_syntax_registry::TransferSyntaxRegistry;
use std::borrow::Cow;
use std::path::Path;

/// One single-frame slice as the registry's decoders see it.
struct Frame<'a> {
    ts: &'a str,
    rows: u16,
    cols: u16,
    bits_allocated: u16,
    bits_stored: u16,
    photometric: &'a str,
    fragments: Vec<&'a [u8]>,
}

impl PixelDataObject for Frame<'_> {
    fn transfer_syntax_uid(&self) -> &str {
        self.ts
    }
    fn rows(&self) -> Option<u16> {
        Some(self.rows)
    }
    fn cols(&self) -> Option<u16> {
        Some(self.cols)
    }
    fn samples_per_pixel(&self) -> Option<u16> {
        Some(1)
    }
    fn bits_allocated(&self) -> Option<u16> {
        Some(self.bits_allocated)
    }
    fn bits_stored(&self) -> Option<u16> {
        Some(self.bits_stored)
    }
    fn photometric_interpretation(&self) -> Option<&str> {
        Some(self.photometric)
    }
    fn number_of_frames(&self) -> Option<u32> {
        Some(1)
    }
    fn number_of_fragments(&self) -> Option<u32> {
        Some(self.fragments.len() as u32)
    }
    fn fragment(&self, fragment: usize) -> Option<Cow<'_, [u8]>> {
        if self.fragments.len() > 1 && fragment == 0 {
            // One frame split over several fragments: the frame is their concatenation (PS3.5 A.4).
            return Some(Cow::Owned(self.fragments.concat()));
        }
        self.fragments.get(fragment).map(|f| Cow::Borrowed(*f))
    }
    fn offset_table(&self) -> Option<Cow<'_, [u32]>> {
        None
    }
    fn raw_pixel_data(&self) -> Option<RawPixelData> {
        // A single frame: hand the decoders one fragment (the concatenation), so that none of them
        // needs the Basic Offset Table.
        let mut fragments = dicom_core::value::C::new();
        fragments.push(self.fragments.concat());
        Some(RawPixelData { fragments, offset_table: dicom_core::value::C::new() })
    }
}

/// Decodes the one frame of `h` into little-endian native samples appended to `out`.
pub(crate) fn decode(
    path: &Path,
    h: &SliceHeader,
    l: &PixelLayout,
    rows: usize,
    cols: usize,
    fragments: Vec<&[u8]>,
    out: &mut Vec<u8>,
) -> Result<(), DicomError> {
    let reader = match TransferSyntaxRegistry.get(&h.ts_uid).map(|ts| ts.codec()) {
        Some(Codec::EncapsulatedPixelData(Some(reader), _)) => reader,
        _ => return Err(unsupported_ts(path, &h.ts_uid)),
    };
    let frame = Frame {
        ts: &h.ts_uid,
        rows: rows as u16,
        cols: cols as u16,
        bits_allocated: l.bits_allocated,
        bits_stored: l.bits_stored,
        photometric: h.fields.photometric.as_deref().unwrap_or("MONOCHROME2"),
        fragments,
    };
    reader.decode_frame(&frame, 0, out).map_err(|e| {
        DicomError::format(
            path,
            format!("{} data could not be decoded: {e}", crate::transfer_syntax::lookup(&h.ts_uid).0),
        )
    })
}
