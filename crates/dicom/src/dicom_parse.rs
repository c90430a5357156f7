//! Parsing one DICOM file's header up to its PixelData, after DICOM PS3.10 section 7 (preamble, "DICM",
//! file meta information in explicit VR little endian) and PS3.5 sections 7 and 10 (data element
//! encoding: implicit and explicit VR, little and big endian, sequences and items of defined and
//! undefined length, encapsulated pixel data).
//!
//! Only top-level attributes are kept (values inside sequences are skipped, so a referenced image's
//! position inside a sequence is never taken for this slice's). The pixel data itself is not read here:
//! its offset is recorded, so that the header pass reads only the start of each file.

use crate::transfer_syntax::{self, Decoding, EXPLICIT_VR_LE, IMPLICIT_VR_LE};
use crate::DicomError;
use std::io::Read;
use std::path::{Path, PathBuf};

/// PixelData (7FE0,0010).
const TAG_PIXEL_DATA: u32 = 0x7FE0_0010;
/// How much of a file the header pass reads first (a CT header with a vendor's private blocks is
/// 2–30 KiB; when the header is longer the whole file is read).
pub(crate) const HEADER_PREFIX: usize = 64 * 1024;

/// Where the pixel data of a slice is, as byte offsets into the dataset bytes (the file itself, or the
/// inflated dataset for the deflated syntax).
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum PixelLoc {
    /// No PixelData element.
    None,
    /// Native pixels: `len` bytes from `offset`.
    Native { offset: usize, len: usize },
    /// Encapsulated: the first item (Basic Offset Table) starts at `offset`.
    Encapsulated { offset: usize },
}

/// The attributes of one file that the reader uses (raw text, parsed and checked later, only for the
/// chosen series).
#[derive(Clone, Debug, Default)]
pub(crate) struct Fields {
    pub sop_class: Option<String>,
    pub modality: Option<String>,
    pub series_description: Option<String>,
    pub slice_thickness: Option<String>,
    pub gantry_tilt: Option<String>,
    pub series_uid: Option<String>,
    pub series_number: Option<String>,
    pub instance_number: Option<String>,
    pub ipp: Option<String>,
    pub iop: Option<String>,
    pub samples_per_pixel: Option<u16>,
    pub photometric: Option<String>,
    pub number_of_frames: Option<String>,
    pub rows: Option<u16>,
    pub cols: Option<u16>,
    pub pixel_spacing: Option<String>,
    pub bits_allocated: Option<u16>,
    pub bits_stored: Option<u16>,
    pub high_bit: Option<u16>,
    pub pixel_representation: Option<u16>,
    pub rescale_intercept: Option<String>,
    pub rescale_slope: Option<String>,
}

/// One file's header.
#[derive(Clone, Debug)]
pub(crate) struct SliceHeader {
    pub path: PathBuf,
    /// TransferSyntaxUID; implicit VR LE for a bare dataset without file meta information.
    pub ts_uid: String,
    /// Whether the file has the PS3.10 preamble and meta information.
    pub has_meta: bool,
    pub fields: Fields,
    pub pixels: PixelLoc,
}

/// What the header pass made of one file.
pub(crate) enum Parsed {
    /// A DICOM dataset with image attributes (it may still lack pixel data).
    Image(Box<SliceHeader>),
    /// A DICOM object that is not an image (DICOMDIR, structure set, report...), skipped.
    NotImage(String),
    /// Not DICOM (no "DICM" and no plausible bare dataset), skipped.
    NotDicom,
}

/// Why a parse over a prefix stopped early.
enum Stop {
    /// The prefix ended before the header did: read the whole file.
    NeedMore,
    Fail(DicomError),
}

impl From<DicomError> for Stop {
    fn from(e: DicomError) -> Self {
        Stop::Fail(e)
    }
}

/// Explicit-VR value representations with a 2-byte reserved field and a 4-byte length (PS3.5 7.1.2).
fn long_vr(vr: &[u8]) -> bool {
    matches!(
        vr,
        b"OB" | b"OW" | b"OF" | b"OD" | b"OL" | b"OV" | b"SQ" | b"UT" | b"UN" | b"UC" | b"UR" | b"SV" | b"UV"
    )
}

struct Parser<'a> {
    b: &'a [u8],
    pos: usize,
    explicit: bool,
    big: bool,
    /// `b` is the whole dataset (running out is truncation, not a reason to read more).
    complete: bool,
    /// Length of the whole dataset (≥ `b.len()`).
    total: usize,
    path: &'a Path,
}

impl Parser<'_> {
    fn bytes(&self, at: usize, n: usize) -> Result<&[u8], Stop> {
        match self.b.get(at..at.saturating_add(n)) {
            Some(s) => Ok(s),
            None if !self.complete => Err(Stop::NeedMore),
            None => Err(Stop::Fail(DicomError::truncated(
                self.path,
                format!("an element header at byte {at} runs past the end ({} bytes)", self.total),
            ))),
        }
    }
    fn u16(&self, at: usize) -> Result<u16, Stop> {
        let s = self.bytes(at, 2)?;
        Ok(if self.big { u16::from_be_bytes([s[0], s[1]]) } else { u16::from_le_bytes([s[0], s[1]]) })
    }
    fn u32(&self, at: usize) -> Result<u32, Stop> {
        let s = self.bytes(at, 4)?;
        let a = [s[0], s[1], s[2], s[3]];
        Ok(if self.big { u32::from_be_bytes(a) } else { u32::from_le_bytes(a) })
    }

    /// Reads one element header: (tag, length), leaving `pos` at the value.
    fn header(&mut self) -> Result<(u32, u32), Stop> {
        let tag = ((self.u16(self.pos)? as u32) << 16) | self.u16(self.pos + 2)? as u32;
        // Items and delimiters have no VR in either encoding.
        if tag >> 16 == 0xFFFE || !self.explicit {
            let len = self.u32(self.pos + 4)?;
            self.pos += 8;
            return Ok((tag, len));
        }
        let vr = self.bytes(self.pos + 4, 2)?;
        if long_vr(vr) {
            let len = self.u32(self.pos + 8)?;
            self.pos += 12;
            Ok((tag, len))
        } else {
            let len = self.u16(self.pos + 6)? as u32;
            self.pos += 8;
            Ok((tag, len))
        }
    }

    /// Skips a value of defined length; `tag` names it in the error.
    fn skip(&mut self, tag: u32, len: u32) -> Result<(), Stop> {
        let end = self.pos.saturating_add(len as usize);
        if end > self.total {
            return Err(Stop::Fail(DicomError::truncated(
                self.path,
                format!(
                    "element ({:04X},{:04X}) at byte {} has {len} bytes, only {} remain",
                    tag >> 16,
                    tag & 0xFFFF,
                    self.pos,
                    self.total - self.pos.min(self.total)
                ),
            )));
        }
        if end > self.b.len() {
            return Err(Stop::NeedMore);
        }
        self.pos = end;
        Ok(())
    }

    /// Skips a sequence of undefined length (items until the sequence delimiter).
    fn skip_undefined_sequence(&mut self, depth: usize) -> Result<(), Stop> {
        if depth > 64 {
            return Err(Stop::Fail(DicomError::format(self.path, "sequences nested more than 64 deep")));
        }
        loop {
            let (tag, len) = self.header()?;
            match tag {
                0xFFFE_E0DD => return Ok(()),
                0xFFFE_E000 if len == u32::MAX => loop {
                    let (t, l) = self.header()?;
                    if t == 0xFFFE_E00D {
                        break;
                    }
                    if l == u32::MAX {
                        self.skip_undefined_sequence(depth + 1)?;
                    } else {
                        self.skip(t, l)?;
                    }
                },
                0xFFFE_E000 => self.skip(tag, len)?,
                other => {
                    return Err(Stop::Fail(DicomError::format(
                        self.path,
                        format!(
                            "at byte {}: unexpected tag ({:04X},{:04X}) in a sequence",
                            self.pos,
                            other >> 16,
                            other & 0xFFFF
                        ),
                    )))
                }
            }
        }
    }
}

/// A text value without DICOM's padding (spaces, NUL).
pub(crate) fn text(v: &[u8]) -> String {
    String::from_utf8_lossy(v).trim_matches(|c: char| c == ' ' || c == '\0').to_string()
}

/// Parses the header of the file at `path` from its first bytes `prefix` (the whole file when
/// `prefix.len() == file_len`). Reads the rest of the file itself when the header is longer than the
/// prefix, or when the dataset is deflated.
pub(crate) fn parse_header(path: &Path, prefix: &[u8], file_len: u64) -> Result<Parsed, DicomError> {
    let complete = prefix.len() as u64 >= file_len;
    match parse_from(path, prefix, file_len, complete) {
        Ok(p) => Ok(p),
        Err(Stop::Fail(e)) => Err(e),
        Err(Stop::NeedMore) => {
            let whole = std::fs::read(path).map_err(|e| DicomError::io(path, e))?;
            match parse_from(path, &whole, whole.len() as u64, true) {
                Ok(p) => Ok(p),
                Err(Stop::Fail(e)) => Err(e),
                Err(Stop::NeedMore) => {
                    Err(DicomError::truncated(path, "header runs past the end of the file"))
                }
            }
        }
    }
}

/// The dataset bytes of a deflated file: everything after the meta information, inflated (RFC 1951).
pub(crate) fn inflate_dataset(path: &Path, file: &[u8], at: usize) -> Result<Vec<u8>, DicomError> {
    let mut out = Vec::with_capacity(file.len().saturating_mul(4));
    flate2::read::DeflateDecoder::new(&file[at.min(file.len())..])
        .read_to_end(&mut out)
        .map_err(|e| DicomError::format(path, format!("deflated dataset: {e}")))?;
    Ok(out)
}

/// Parses the file meta information group; returns the TransferSyntaxUID and where the dataset starts.
fn parse_meta(path: &Path, b: &[u8], complete: bool, total: usize) -> Result<(String, usize), Stop> {
    let mut p = Parser { b, pos: 132, explicit: true, big: false, complete, total, path };
    let mut ts = None;
    while p.pos + 8 <= total && p.u16(p.pos)? == 0x0002 {
        let (tag, len) = p.header()?;
        if len == u32::MAX {
            return Err(Stop::Fail(DicomError::format(
                path,
                "undefined length in the file meta information",
            )));
        }
        let start = p.pos;
        p.skip(tag, len)?;
        if tag == 0x0002_0010 {
            ts = Some(text(&b[start..p.pos]));
        }
    }
    match ts {
        Some(ts) => Ok((ts, p.pos)),
        None => Err(Stop::Fail(DicomError::missing(
            path,
            "TransferSyntaxUID (0002,0010) in the file meta information",
        ))),
    }
}

fn parse_from(path: &Path, b: &[u8], file_len: u64, complete: bool) -> Result<Parsed, Stop> {
    let total = file_len as usize;
    let has_meta = b.len() >= 132 && &b[128..132] == b"DICM";
    let (ts, start) = if has_meta {
        parse_meta(path, b, complete, total)?
    } else {
        // No preamble: a bare dataset (ACR-NEMA style) when its first element is plausible: group
        // 0008 with a small element number and either a valid VR or a short implicit length.
        if b.len() < 8
            || u16::from_le_bytes([b[0], b[1]]) != 0x0008
            || u16::from_le_bytes([b[2], b[3]]) > 0x0100
        {
            return Ok(Parsed::NotDicom);
        }
        let explicit = b[4].is_ascii_uppercase() && b[5].is_ascii_uppercase();
        if !explicit && u32::from_le_bytes([b[4], b[5], b[6], b[7]]) > 1024 {
            return Ok(Parsed::NotDicom);
        }
        (if explicit { EXPLICIT_VR_LE } else { IMPLICIT_VR_LE }.to_string(), 0)
    };
    let (_, decoding) = transfer_syntax::lookup(&ts);
    let (explicit, big) = match decoding {
        Decoding::NativeLe { explicit } => (explicit, false),
        Decoding::NativeBe => (true, true),
        Decoding::Deflated => {
            let whole;
            let file = if complete {
                b
            } else {
                whole = std::fs::read(path).map_err(|e| DicomError::io(path, e))?;
                &whole[..]
            };
            let data = inflate_dataset(path, file, start)?;
            let total = data.len();
            return parse_dataset(path, &data, 0, total, true, true, false, ts, has_meta, file_len);
        }
        // Encapsulated syntaxes encode the dataset in explicit VR little endian (PS3.5 A.4); unknown
        // syntaxes are assumed to as well, and refused when their pixels are read.
        Decoding::Rle | Decoding::Codec | Decoding::Undecodable => (true, false),
    };
    parse_dataset(path, b, start, total, complete, explicit, big, ts, has_meta, file_len)
}

#[allow(clippy::too_many_arguments)]
fn parse_dataset(
    path: &Path,
    b: &[u8],
    start: usize,
    total: usize,
    complete: bool,
    explicit: bool,
    big: bool,
    ts_uid: String,
    has_meta: bool,
    _file_len: u64,
) -> Result<Parsed, Stop> {
    let mut p = Parser { b, pos: start, explicit, big, complete, total, path };
    let mut f = Fields::default();
    let mut pixels = PixelLoc::None;
    let mut media_class = None;
    while p.pos + 8 <= total {
        let (tag, len) = p.header()?;
        if len == u32::MAX {
            if tag == TAG_PIXEL_DATA {
                pixels = PixelLoc::Encapsulated { offset: p.pos };
                break;
            }
            p.skip_undefined_sequence(0)?;
            continue;
        }
        let at = p.pos;
        if tag == TAG_PIXEL_DATA {
            if at + len as usize > total {
                return Err(Stop::Fail(DicomError::truncated(
                    path,
                    format!("PixelData has {len} bytes from byte {at}, the file ends at {total}"),
                )));
            }
            pixels = PixelLoc::Native { offset: at, len: len as usize };
            break;
        }
        p.skip(tag, len)?;
        let v = &b[at..p.pos];
        let s = || Some(text(v));
        let us = || {
            (v.len() >= 2).then(|| {
                if big {
                    u16::from_be_bytes([v[0], v[1]])
                } else {
                    u16::from_le_bytes([v[0], v[1]])
                }
            })
        };
        match tag {
            0x0002_0002 => media_class = s(),
            0x0008_0016 => f.sop_class = s(),
            0x0008_0060 => f.modality = s(),
            0x0008_103E => f.series_description = s(),
            0x0018_0050 => f.slice_thickness = s(),
            0x0018_1120 => f.gantry_tilt = s(),
            0x0020_000E => f.series_uid = s(),
            0x0020_0011 => f.series_number = s(),
            0x0020_0013 => f.instance_number = s(),
            0x0020_0032 => f.ipp = s(),
            0x0020_0037 => f.iop = s(),
            0x0028_0002 => f.samples_per_pixel = us(),
            0x0028_0004 => f.photometric = s(),
            0x0028_0008 => f.number_of_frames = s(),
            0x0028_0010 => f.rows = us(),
            0x0028_0011 => f.cols = us(),
            0x0028_0030 => f.pixel_spacing = s(),
            0x0028_0100 => f.bits_allocated = us(),
            0x0028_0101 => f.bits_stored = us(),
            0x0028_0102 => f.high_bit = us(),
            0x0028_0103 => f.pixel_representation = us(),
            0x0028_1052 => f.rescale_intercept = s(),
            0x0028_1053 => f.rescale_slope = s(),
            _ => {}
        }
    }
    let image_like = f.rows.is_some() || f.cols.is_some() || f.ipp.is_some() || pixels != PixelLoc::None;
    if !image_like {
        let what = media_class.or(f.sop_class.clone()).unwrap_or_default();
        let what = if what == "1.2.840.10008.1.3.10" {
            "DICOMDIR".to_string()
        } else {
            format!("SOP class {what:?}")
        };
        return Ok(Parsed::NotImage(format!("DICOM object without image attributes ({what})")));
    }
    Ok(Parsed::Image(Box::new(SliceHeader { path: path.to_path_buf(), ts_uid, has_meta, fields: f, pixels })))
}
