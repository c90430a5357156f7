//! The small part of ZIP (PKWARE, "APPNOTE.TXT - .ZIP File Format Specification", 6.3.x) that 3MF
//! needs: writing deflated entries with a central directory, and reading entries through the
//! central directory (stored or deflated, no ZIP64, no encryption). Every offset and size read from
//! the file is bounds-checked, and decompression is capped by the declared size and by deflate's
//! maximum ratio, so garbage and zip bombs give errors, never panics or runaway allocation.

use flate2::{read::DeflateDecoder, write::DeflateEncoder, Compression, Crc};
use std::io::{Read, Write};

const LOCAL_SIG: u32 = 0x0403_4b50;
const CENTRAL_SIG: u32 = 0x0201_4b50;
const EOCD_SIG: u32 = 0x0605_4b50;
/// MS-DOS date 1980-01-01: fixed, so output is byte-identical run to run.
const DOS_DATE: u16 = 0x21;
/// General-purpose flag bit 11: names are UTF-8.
const FLAG_UTF8: u16 = 0x0800;

/// Writes a ZIP archive of `(name, content)` entries, each deflated.
pub(crate) fn write_zip(w: &mut dyn Write, entries: &[(&str, &[u8])]) -> std::io::Result<()> {
    let too_big = || std::io::Error::other("3MF archive exceeds 4 GiB (ZIP64 is not supported)");
    let mut central = Vec::new();
    let mut offset: u64 = 0;
    for (name, data) in entries {
        let mut crc = Crc::new();
        crc.update(data);
        let mut enc = DeflateEncoder::new(Vec::with_capacity(data.len() / 4), Compression::new(3));
        enc.write_all(data)?;
        let comp = enc.finish()?;
        let csize = u32::try_from(comp.len()).map_err(|_| too_big())?;
        let usize_ = u32::try_from(data.len()).map_err(|_| too_big())?;
        let off32 = u32::try_from(offset).map_err(|_| too_big())?;
        let nb = name.as_bytes();
        let mut local = Vec::with_capacity(30 + nb.len());
        put32(&mut local, LOCAL_SIG);
        put16(&mut local, 20);
        put16(&mut local, FLAG_UTF8);
        put16(&mut local, 8);
        put16(&mut local, 0);
        put16(&mut local, DOS_DATE);
        put32(&mut local, crc.sum());
        put32(&mut local, csize);
        put32(&mut local, usize_);
        put16(&mut local, nb.len() as u16);
        put16(&mut local, 0);
        local.extend_from_slice(nb);
        w.write_all(&local)?;
        w.write_all(&comp)?;
        put32(&mut central, CENTRAL_SIG);
        put16(&mut central, 20);
        put16(&mut central, 20);
        put16(&mut central, FLAG_UTF8);
        put16(&mut central, 8);
        put16(&mut central, 0);
        put16(&mut central, DOS_DATE);
        put32(&mut central, crc.sum());
        put32(&mut central, csize);
        put32(&mut central, usize_);
        put16(&mut central, nb.len() as u16);
        put16(&mut central, 0);
        put16(&mut central, 0);
        put16(&mut central, 0);
        put16(&mut central, 0);
        put32(&mut central, 0);
        put32(&mut central, off32);
        central.extend_from_slice(nb);
        offset += local.len() as u64 + comp.len() as u64;
    }
    let cd_off = u32::try_from(offset).map_err(|_| too_big())?;
    w.write_all(&central)?;
    let mut eocd = Vec::with_capacity(22);
    put32(&mut eocd, EOCD_SIG);
    put16(&mut eocd, 0);
    put16(&mut eocd, 0);
    put16(&mut eocd, entries.len() as u16);
    put16(&mut eocd, entries.len() as u16);
    put32(&mut eocd, central.len() as u32);
    put32(&mut eocd, cd_off);
    put16(&mut eocd, 0);
    w.write_all(&eocd)
}

fn put16(v: &mut Vec<u8>, x: u16) {
    v.extend_from_slice(&x.to_le_bytes());
}
fn put32(v: &mut Vec<u8>, x: u32) {
    v.extend_from_slice(&x.to_le_bytes());
}
fn get16(b: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(b.get(at..at + 2)?.try_into().ok()?))
}
fn get32(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

/// One entry of the central directory.
pub(crate) struct Entry {
    pub name: String,
    method: u16,
    crc: u32,
    csize: u64,
    usize: u64,
    local: u64,
}

/// A ZIP problem: the byte offset where it was found and what is wrong.
pub(crate) type ZipError = (u64, String);

/// Lists the entries of a ZIP archive.
pub(crate) fn entries(b: &[u8]) -> Result<Vec<Entry>, ZipError> {
    if b.len() < 22 {
        return Err((0, format!("{} bytes is too short for a ZIP archive (3MF is a ZIP)", b.len())));
    }
    let lo = b.len().saturating_sub(22 + 65535);
    let eocd = (lo..=b.len() - 22)
        .rev()
        .find(|&i| get32(b, i) == Some(EOCD_SIG))
        .ok_or((0, "not a ZIP archive: no end-of-central-directory record (3MF is a ZIP)".to_string()))?;
    let bad = |what: &str| (eocd as u64, format!("corrupt ZIP end record: {what}"));
    let n = get16(b, eocd + 10).ok_or_else(|| bad("short"))? as usize;
    let cd_size = get32(b, eocd + 12).ok_or_else(|| bad("short"))? as usize;
    let cd_off = get32(b, eocd + 16).ok_or_else(|| bad("short"))? as usize;
    if cd_off.checked_add(cd_size).is_none_or(|e| e > eocd) {
        return Err(bad("central directory lies outside the file"));
    }
    let mut out = Vec::with_capacity(n.min(cd_size / 46 + 1));
    let mut p = cd_off;
    for _ in 0..n {
        let bad = |what: &str| (p as u64, format!("corrupt ZIP central directory entry: {what}"));
        if get32(b, p) != Some(CENTRAL_SIG) {
            return Err(bad("bad signature"));
        }
        let g16 = |o: usize| get16(b, p + o).ok_or_else(|| bad("short"));
        let g32 = |o: usize| get32(b, p + o).ok_or_else(|| bad("short"));
        let flags = g16(8)?;
        let method = g16(10)?;
        let crc = g32(16)?;
        let csize = g32(20)? as u64;
        let usize = g32(24)? as u64;
        let nl = g16(28)? as usize;
        let el = g16(30)? as usize;
        let cl = g16(32)? as usize;
        let local = g32(42)? as u64;
        let name_b = b.get(p + 46..p + 46 + nl).ok_or_else(|| bad("name runs past the end"))?;
        if flags & 1 != 0 {
            return Err(bad("encrypted entries are not supported"));
        }
        let name = String::from_utf8_lossy(name_b).into_owned();
        out.push(Entry { name, method, crc, csize, usize, local });
        p += 46 + nl + el + cl;
    }
    Ok(out)
}

/// The decompressed content of `e`, checked against its CRC-32.
pub(crate) fn read_entry(b: &[u8], e: &Entry) -> Result<Vec<u8>, ZipError> {
    let lp = e.local as usize;
    let bad = |what: String| (e.local, format!("ZIP entry {:?}: {what}", e.name));
    if get32(b, lp) != Some(LOCAL_SIG) {
        return Err(bad("bad local header signature".into()));
    }
    let nl = get16(b, lp + 26).ok_or_else(|| bad("short local header".into()))? as usize;
    let el = get16(b, lp + 28).ok_or_else(|| bad("short local header".into()))? as usize;
    let start = lp + 30 + nl + el;
    let data = start
        .checked_add(e.csize as usize)
        .and_then(|end| b.get(start..end))
        .ok_or_else(|| bad("compressed data runs past the end of the file".into()))?;
    let out = match e.method {
        0 => data.to_vec(),
        8 => {
            // Deflate cannot expand more than 1032:1, so a larger declared size is a lie.
            let cap = e.usize.min(e.csize.saturating_mul(1032) + 1024);
            // Start modestly (XML deflates about 4-10:1) and let the vector grow with real data.
            let mut out = Vec::with_capacity(cap.min(e.csize.saturating_mul(8) + 4096).min(1 << 26) as usize);
            DeflateDecoder::new(data)
                .take(cap + 1)
                .read_to_end(&mut out)
                .map_err(|err| bad(format!("corrupt deflate data: {err}")))?;
            out
        }
        m => return Err(bad(format!("compression method {m} is not supported (only stored and deflate)"))),
    };
    if out.len() as u64 != e.usize {
        return Err(bad(format!("decompressed to {} bytes, but the directory says {}", out.len(), e.usize)));
    }
    let mut crc = Crc::new();
    crc.update(&out);
    if crc.sum() != e.crc {
        return Err(bad("CRC-32 mismatch (corrupt archive)".into()));
    }
    Ok(out)
}
