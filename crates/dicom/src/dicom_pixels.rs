//! Stored pixel values to Hounsfield units, after DICOM PS3.3 C.7.6.3.1 (Image Pixel module: BitsAllocated,
//! BitsStored, HighBit, PixelRepresentation) and C.11.1 (Modality LUT: `HU = stored · RescaleSlope +
//! RescaleIntercept`); encapsulated pixel data after PS3.5 A.4 (items and fragments) and Annex G (RLE
//! lossless, decoded here); other compressed syntaxes through the `codecs` feature.
//!
//! HU are rounded to the nearest integer and clamped to the `i16` range; clamped voxels are counted.

use crate::dicom_parse::{inflate_dataset, PixelLoc, SliceHeader};
use crate::transfer_syntax::{self, Decoding};
use crate::DicomError;
use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::Path;

/// How one slice stores its pixels and maps them to HU.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct PixelLayout {
    /// 8 or 16.
    pub bits_allocated: u16,
    /// 1..=bits_allocated.
    pub bits_stored: u16,
    /// bits_stored − 1 ..= bits_allocated − 1.
    pub high_bit: u16,
    /// PixelRepresentation 1: two's complement.
    pub signed: bool,
    pub slope: f64,
    pub intercept: f64,
}

/// Converts one slice of native stored samples (`big`: big-endian 16-bit words) to HU in `out`;
/// returns the number of values clamped to `i16`.
pub(crate) fn to_hu(src: &[u8], big: bool, l: &PixelLayout, out: &mut [i16]) -> usize {
    let bytes = (l.bits_allocated / 8) as usize;
    debug_assert!(src.len() >= out.len() * bytes);
    let integral = l.slope == 1.0 && l.intercept.fract() == 0.0 && l.intercept.abs() < 1e9;
    // The fast path of most CT: 16 signed bits, identity rescale, little endian.
    if bytes == 2 && !big && l.signed && l.bits_stored == 16 && integral && l.intercept == 0.0 {
        for (o, c) in out.iter_mut().zip(src.chunks_exact(2)) {
            *o = i16::from_le_bytes([c[0], c[1]]);
        }
        return 0;
    }
    let shift = (l.high_bit + 1 - l.bits_stored) as u32;
    let mask: u32 = if l.bits_stored >= 32 { u32::MAX } else { (1u32 << l.bits_stored) - 1 };
    let sign_bit = 1u32 << (l.bits_stored - 1);
    // 16-bit little endian with an integral intercept (most CT, e.g. 12 bits stored, intercept −1024):
    // a branch-free loop in i32 that the compiler vectorises.
    if bytes == 2 && !big && integral {
        let b = l.intercept as i32;
        return if l.signed {
            int_loop::<true>(src, out, shift, mask, sign_bit, b)
        } else {
            int_loop::<false>(src, out, shift, mask, sign_bit, b)
        };
    }
    let stored = |raw: u32| -> i64 {
        let v = (raw >> shift) & mask;
        if l.signed && v & sign_bit != 0 {
            v as i64 - (mask as i64 + 1)
        } else {
            v as i64
        }
    };
    let raw_at = |n: usize| -> u32 {
        if bytes == 1 {
            src[n] as u32
        } else if big {
            u16::from_be_bytes([src[2 * n], src[2 * n + 1]]) as u32
        } else {
            u16::from_le_bytes([src[2 * n], src[2 * n + 1]]) as u32
        }
    };
    let mut clamped = 0usize;
    if integral {
        let b = l.intercept as i64;
        for (n, o) in out.iter_mut().enumerate() {
            let hu = stored(raw_at(n)) + b;
            let c = hu.clamp(i16::MIN as i64, i16::MAX as i64);
            clamped += (c != hu) as usize;
            *o = c as i16;
        }
    } else {
        for (n, o) in out.iter_mut().enumerate() {
            let hu = (stored(raw_at(n)) as f64 * l.slope + l.intercept).round();
            let c = hu.clamp(i16::MIN as f64, i16::MAX as f64);
            clamped += (c != hu) as usize;
            *o = c as i16;
        }
    }
    clamped
}

/// `out = clamp(sign_extend((raw >> shift) & mask) + b)` over little-endian 16-bit words; returns the
/// number clamped.
#[inline(never)]
fn int_loop<const SIGNED: bool>(
    src: &[u8],
    out: &mut [i16],
    shift: u32,
    mask: u32,
    sign_bit: u32,
    b: i32,
) -> usize {
    let mut clamped = 0usize;
    for (o, c) in out.iter_mut().zip(src.chunks_exact(2)) {
        let v = ((u16::from_le_bytes([c[0], c[1]]) as u32) >> shift) & mask;
        // Two's complement of `bits_stored` bits: flip the sign bit and subtract it.
        let s = if SIGNED { (v ^ sign_bit) as i32 - sign_bit as i32 } else { v as i32 };
        let hu = s + b;
        let k = hu.clamp(i16::MIN as i32, i16::MAX as i32);
        clamped += (k != hu) as usize;
        *o = k as i16;
    }
    clamped
}

/// Reads slice `h`'s file whole into `buf` (scratch reused between slices), hashes it with SHA-256 when
/// `hash` is given, and converts its pixels to HU in `out` (`rows·cols` values). Returns the number of
/// clamped values.
pub(crate) fn load_slice(
    h: &SliceHeader,
    l: &PixelLayout,
    rows: usize,
    cols: usize,
    out: &mut [i16],
    buf: &mut Vec<u8>,
    hash: Option<&mut [u8; 32]>,
) -> Result<usize, DicomError> {
    let path = &h.path;
    let need = rows * cols * (l.bits_allocated / 8) as usize;
    let (name, decoding) = transfer_syntax::lookup(&h.ts_uid);
    if h.pixels == PixelLoc::None {
        return Err(DicomError::NoPixelData { path: path.clone() });
    }
    buf.clear();
    let mut f = std::fs::File::open(path).map_err(|e| DicomError::io(path, e))?;
    f.read_to_end(buf).map_err(|e| DicomError::io(path, e))?;
    if let Some(hash) = hash {
        *hash = Sha256::digest(&buf[..]).into();
    }
    match (&h.pixels, decoding) {
        (PixelLoc::Native { offset, len }, Decoding::NativeLe { .. } | Decoding::NativeBe) => {
            if *len < need {
                return Err(DicomError::format(
                    path,
                    format!(
                        "PixelData has {len} bytes, {cols}×{rows} pixels of {} bits need {need}",
                        l.bits_allocated
                    ),
                ));
            }
            let src = buf.get(*offset..offset + need).ok_or_else(|| {
                DicomError::truncated(
                    path,
                    format!("PixelData needs {need} bytes from byte {offset}, the file has {}", buf.len()),
                )
            })?;
            Ok(to_hu(src, decoding == Decoding::NativeBe, l, out))
        }
        (PixelLoc::Native { offset, len }, Decoding::Deflated) => {
            let data = inflate_dataset(path, buf, meta_end(buf))?;
            let src =
                data.get(*offset..offset + need.min(*len)).filter(|s| s.len() == need).ok_or_else(|| {
                    DicomError::format(
                        path,
                        format!("PixelData has {len} bytes, {cols}×{rows} pixels need {need}"),
                    )
                })?;
            Ok(to_hu(src, false, l, out))
        }
        (PixelLoc::Encapsulated { offset }, Decoding::Rle | Decoding::Codec | Decoding::Undecodable) => {
            if decoding == Decoding::Undecodable || (decoding == Decoding::Codec && !cfg!(feature = "codecs"))
            {
                return Err(unsupported_ts(path, &h.ts_uid));
            }
            let fragments = fragments(path, buf, *offset)?;
            let mut decoded = Vec::with_capacity(need);
            if decoding == Decoding::Rle {
                decode_rle(path, &fragments, rows * cols, l.bits_allocated, &mut decoded)?;
            } else {
                decode_codec(path, h, l, rows, cols, fragments, &mut decoded)?;
            }
            if decoded.len() < need {
                return Err(DicomError::format(
                    path,
                    format!(
                        "{name} data decoded to {} bytes, {cols}×{rows} pixels need {need}",
                        decoded.len()
                    ),
                ));
            }
            Ok(to_hu(&decoded[..need], false, l, out))
        }
        (PixelLoc::Native { .. }, _) => Err(DicomError::format(
            path,
            format!(
                "transfer syntax {} ({name}) needs encapsulated pixel data, the file's is native",
                h.ts_uid
            ),
        )),
        (_, _) => Err(DicomError::format(
            path,
            format!(
                "encapsulated pixel data in a file of the uncompressed transfer syntax {} ({name})",
                h.ts_uid
            ),
        )),
    }
}

/// The error for a transfer syntax this build cannot decode.
pub(crate) fn unsupported_ts(path: &Path, uid: &str) -> DicomError {
    DicomError::UnsupportedTransferSyntax {
        path: path.to_path_buf(),
        uid: uid.to_string(),
        name: transfer_syntax::lookup(uid).0.to_string(),
        hint: transfer_syntax::hint(uid),
    }
}

/// Byte offset of the dataset after the file meta group (group length (0002,0000) as written first).
fn meta_end(file: &[u8]) -> usize {
    let mut pos = 132;
    while pos + 8 <= file.len() && u16::from_le_bytes([file[pos], file[pos + 1]]) == 0x0002 {
        let vr = &file[pos + 4..pos + 6];
        let long = matches!(vr, b"OB" | b"OW" | b"UN" | b"UT" | b"SQ" | b"UC" | b"UR");
        let (len, hdr) = if long && pos + 12 <= file.len() {
            (u32::from_le_bytes([file[pos + 8], file[pos + 9], file[pos + 10], file[pos + 11]]) as usize, 12)
        } else {
            (u16::from_le_bytes([file[pos + 6], file[pos + 7]]) as usize, 8)
        };
        pos += hdr + len;
    }
    pos
}

/// The fragments of encapsulated pixel data starting at `offset` (the Basic Offset Table item first),
/// PS3.5 A.4: items (FFFE,E000) with defined lengths, ended by the sequence delimiter (FFFE,E0DD).
fn fragments<'a>(path: &Path, file: &'a [u8], offset: usize) -> Result<Vec<&'a [u8]>, DicomError> {
    let mut pos = offset;
    let mut out = Vec::new();
    let mut first = true;
    loop {
        let h = file.get(pos..pos + 8).ok_or_else(|| {
            DicomError::truncated(
                path,
                format!("encapsulated pixel data ends at byte {pos} without a sequence delimiter"),
            )
        })?;
        let tag = ((u16::from_le_bytes([h[0], h[1]]) as u32) << 16) | u16::from_le_bytes([h[2], h[3]]) as u32;
        let len = u32::from_le_bytes([h[4], h[5], h[6], h[7]]) as usize;
        pos += 8;
        match tag {
            0xFFFE_E0DD => break,
            0xFFFE_E000 => {
                let v = file.get(pos..pos.saturating_add(len)).ok_or_else(|| {
                    DicomError::truncated(
                        path,
                        format!("pixel data fragment of {len} bytes at byte {pos} runs past the end"),
                    )
                })?;
                if !first {
                    out.push(v);
                }
                first = false;
                pos += len;
            }
            t => {
                return Err(DicomError::format(
                    path,
                    format!(
                        "unexpected tag ({:04X},{:04X}) in encapsulated pixel data at byte {pos}",
                        t >> 16,
                        t & 0xFFFF
                    ),
                ))
            }
        }
    }
    if out.is_empty() {
        return Err(DicomError::format(path, "encapsulated pixel data without fragments"));
    }
    Ok(out)
}

/// Decodes one RLE lossless frame (PS3.5 Annex G) of `n` pixels into little-endian samples in `out`.
/// The frame is one fragment: a 64-byte header (segment count, 15 offsets), then one PackBits segment
/// per byte plane, most significant plane first.
pub(crate) fn decode_rle(
    path: &Path,
    frags: &[&[u8]],
    n: usize,
    bits_allocated: u16,
    out: &mut Vec<u8>,
) -> Result<(), DicomError> {
    let bad = |what: String| DicomError::format(path, format!("RLE data: {what}"));
    let frame: std::borrow::Cow<[u8]> =
        if frags.len() == 1 { frags[0].into() } else { frags.concat().into() };
    if frame.len() < 64 {
        return Err(bad(format!("header of {} bytes (needs 64)", frame.len())));
    }
    let word = |i: usize| {
        u32::from_le_bytes([frame[4 * i], frame[4 * i + 1], frame[4 * i + 2], frame[4 * i + 3]]) as usize
    };
    let planes = (bits_allocated / 8) as usize;
    let n_seg = word(0);
    if n_seg != planes {
        return Err(bad(format!("{n_seg} segments, {bits_allocated}-bit grey pixels need {planes}")));
    }
    out.clear();
    out.resize(n * planes, 0);
    let mut plane = Vec::with_capacity(n);
    for s in 0..n_seg {
        let start = word(1 + s);
        let end = if s + 1 < n_seg { word(2 + s) } else { frame.len() };
        let seg = frame
            .get(start..end)
            .filter(|_| start >= 64)
            .ok_or_else(|| bad(format!("segment {s} offsets {start}..{end} outside the frame")))?;
        plane.clear();
        let mut i = 0;
        while i < seg.len() && plane.len() < n {
            let c = seg[i] as i8;
            i += 1;
            if c >= 0 {
                let k = c as usize + 1;
                let lit =
                    seg.get(i..i + k).ok_or_else(|| bad(format!("segment {s}: literal run past its end")))?;
                plane.extend_from_slice(lit);
                i += k;
            } else if c != -128 {
                let b = *seg.get(i).ok_or_else(|| bad(format!("segment {s}: replicate run past its end")))?;
                plane.resize(plane.len() + (1 - c as isize) as usize, b);
                i += 1;
            }
        }
        if plane.len() < n {
            return Err(bad(format!("segment {s} decodes to {} bytes, {n} needed", plane.len())));
        }
        // Plane s holds byte (planes − 1 − s) of each little-endian sample.
        let byte = planes - 1 - s;
        for (p, &v) in plane[..n].iter().enumerate() {
            out[p * planes + byte] = v;
        }
    }
    Ok(())
}

#[cfg(feature = "codecs")]
fn decode_codec(
    path: &Path,
    h: &SliceHeader,
    l: &PixelLayout,
    rows: usize,
    cols: usize,
    fragments: Vec<&[u8]>,
    out: &mut Vec<u8>,
) -> Result<(), DicomError> {
    crate::codecs::decode(path, h, l, rows, cols, fragments, out)
}

#[cfg(not(feature = "codecs"))]
fn decode_codec(
    path: &Path,
    h: &SliceHeader,
    _l: &PixelLayout,
    _rows: usize,
    _cols: usize,
    _fragments: Vec<&[u8]>,
    _out: &mut Vec<u8>,
) -> Result<(), DicomError> {
    Err(unsupported_ts(path, &h.ts_uid))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout(bits_stored: u16, high_bit: u16, signed: bool, slope: f64, intercept: f64) -> PixelLayout {
        PixelLayout { bits_allocated: 16, bits_stored, high_bit, signed, slope, intercept }
    }

    #[test]
    fn stored_values_are_masked_sign_extended_and_rescaled() {
        // 12 bits stored, high bit 11, garbage in the top 4 bits: 0xF800 | 0x0800 → stored −2048 signed.
        let src = [0x00u8, 0xF8, 0xFF, 0x07, 0x01, 0x00];
        let mut out = [0i16; 3];
        assert_eq!(to_hu(&src, false, &layout(12, 11, true, 1.0, 0.0), &mut out), 0);
        assert_eq!(out, [-2048, 2047, 1]);
        assert_eq!(to_hu(&src, false, &layout(12, 11, false, 1.0, -1024.0), &mut out), 0);
        assert_eq!(out, [2048 - 1024, 2047 - 1024, 1 - 1024]);
        // High bit 15 with 12 bits stored: the value sits in the top bits.
        let src = [0x10u8, 0x00, 0x00, 0x80];
        let mut out = [0i16; 2];
        to_hu(&src, false, &layout(12, 15, false, 1.0, 0.0), &mut out);
        assert_eq!(out, [1, 2048]);
        // Slope 2.5, intercept −1000.2: round(4·2.5 − 1000.2) = −990; overflow clamps and counts.
        let src = [4u8, 0, 0xFF, 0xFF];
        let mut out = [0i16; 2];
        assert_eq!(to_hu(&src, false, &layout(16, 15, false, 2.5, -1000.2), &mut out), 1);
        assert_eq!(out, [-990, i16::MAX]);
        // Big endian words.
        let src = [0x01u8, 0x02];
        let mut out = [0i16; 1];
        to_hu(&src, true, &layout(16, 15, true, 1.0, 0.0), &mut out);
        assert_eq!(out, [0x0102]);
    }

    #[test]
    fn rle_frames_decode_per_annex_g() {
        // Two segments (high bytes, low bytes) of 4 pixels 0x0102, 0x0102, 0x0003, 0xFF04:
        // high plane 01 01 00 FF as a replicate run (−1 → 2 copies) then a literal of 2;
        // low plane 02 02 03 04 as a literal of 4.
        let mut f = vec![0u8; 64];
        f[0] = 2;
        let seg0 = [0xFFu8, 0x01, 0x01, 0x00, 0xFF];
        let seg1 = [0x03u8, 0x02, 0x02, 0x03, 0x04];
        f[4] = 64;
        f[8] = (64 + seg0.len()) as u8;
        f.extend_from_slice(&seg0);
        f.extend_from_slice(&seg1);
        let mut out = Vec::new();
        decode_rle(Path::new("x"), &[&f], 4, 16, &mut out).unwrap();
        assert_eq!(out, [0x02, 0x01, 0x02, 0x01, 0x03, 0x00, 0x04, 0xFF]);
        let e = decode_rle(Path::new("x"), &[&f], 5, 16, &mut out).unwrap_err();
        assert!(e.to_string().contains("segment 0 decodes to 4 bytes, 5 needed"), "{e}");
    }
}
