//! STL, binary and ASCII (3D Systems, "StereoLithography Interface Specification", 1989; binary
//! layout: 80-byte header, little-endian `u32` triangle count, then per triangle 12 `f32` (normal,
//! three corners) and a `u16` attribute).
//!
//! Reading welds exactly: corners with bit-identical coordinates become one vertex (`-0.0` and `+0.0`
//! are the same point), numbered in order of first appearance (see `weld.rs`). Facet normals and
//! attribute bytes are ignored on reading; writing computes unit normals from the geometry.
//!
//! Precision: binary STL stores `f32`, so writing rounds every coordinate to the nearest `f32`
//! (relative error <= 2^-24, about 6e-8; 0.06 µm at 1 m); reading gives those `f32` values exactly as
//! `f64`. ASCII STL is written with the shortest decimal that reads back to the same `f64`, so an
//! ASCII round trip is exact.
//!
//! A file whose first bytes are `solid` is ASCII only if its second line begins with `facet` or
//! `endsolid` (keywords in any case, as some exporters write `SOLID`/`FACET`); otherwise it is binary (many binary exporters start the header with `solid`). In a
//! binary file the triangle count must agree exactly with the file size, which also refuses a lying
//! count before anything is allocated.

use crate::error::{snippet, MeshIoError, Place};
use crate::weld::{key_bits32, key_bits64, weld_with, WeldKey};
use jawcad_core::Point3;
use jawcad_mesh::TriMesh;
use rayon::prelude::*;
use std::io::Write;

const HEADER: usize = 80;
const RECORD: usize = 50;

/// Whether these bytes are an ASCII STL (see the module docs for the rule).
pub fn looks_like_ascii_stl(bytes: &[u8]) -> bool {
    let t = trim_start(bytes);
    if !starts_with_ci(t, b"solid") {
        return false;
    }
    let Some(nl) = t.iter().position(|&b| b == b'\n' || b == b'\r') else {
        // A single line: "solid name" alone is an empty ASCII solid only if it is all text.
        return t.len() < HEADER + 4 && t.iter().all(|b| b.is_ascii_graphic() || *b == b' ' || *b == b'\t');
    };
    let rest = trim_start(&t[nl..]);
    starts_with_ci(rest, b"facet") || starts_with_ci(rest, b"endsolid")
}

fn starts_with_ci(b: &[u8], word: &[u8]) -> bool {
    b.len() >= word.len() && b[..word.len()].eq_ignore_ascii_case(word)
}

fn trim_start(b: &[u8]) -> &[u8] {
    let k = b.iter().position(|c| !c.is_ascii_whitespace()).unwrap_or(b.len());
    &b[k..]
}

/// Reads an STL, binary or ASCII (sniffed), and welds it. `name` is used in error messages.
pub fn read_stl(bytes: &[u8], name: &str) -> Result<TriMesh, MeshIoError> {
    if bytes.is_empty() {
        return Err(MeshIoError::format(name, Place::File, "empty file (0 bytes); not an STL"));
    }
    if looks_like_ascii_stl(bytes) {
        read_stl_ascii(bytes, name)
    } else {
        read_stl_binary(bytes, name)
    }
}

/// Reads a binary STL and welds it.
pub fn read_stl_binary(bytes: &[u8], name: &str) -> Result<TriMesh, MeshIoError> {
    if bytes.len() < HEADER + 4 {
        return Err(MeshIoError::format(
            name,
            Place::File,
            format!(
                "file has {} bytes, shorter than the 84-byte header and triangle count of a binary STL",
                bytes.len()
            ),
        ));
    }
    let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
    let expected = HEADER as u64 + 4 + RECORD as u64 * count;
    if expected != bytes.len() as u64 {
        let what = if expected > bytes.len() as u64 { "truncated or lying count" } else { "trailing bytes" };
        return Err(MeshIoError::format(
            name,
            Place::Byte(80),
            format!(
                "header says {count} triangles, which needs {expected} bytes, but the file has {} bytes ({what})",
                bytes.len()
            ),
        ));
    }
    let n_tri = count as usize;
    if 3 * (n_tri as u64) >= 1 << 31 {
        return Err(MeshIoError::format(name, Place::Byte(80), format!("{count} triangles is too many")));
    }
    let body = &bytes[HEADER + 4..];
    // Decode each corner straight from the file while partitioning (no intermediate key array).
    let key = |c: usize| -> [u32; 3] {
        let s = (c / 3) * RECORD + 12 + (c % 3) * 12;
        let r = &body[s..s + 12];
        let f = |k: usize| key_bits32(f32::from_le_bytes([r[k], r[k + 1], r[k + 2], r[k + 3]]));
        [f(0), f(4), f(8)]
    };
    let w = weld_with(3 * n_tri, key);
    let positions: Vec<Point3> = w
        .first_corner
        .par_iter()
        .map(|&c| {
            let k = key(c as usize);
            Point3::new(f32::from_bits(k[0]) as f64, f32::from_bits(k[1]) as f64, f32::from_bits(k[2]) as f64)
        })
        .collect();
    // Every corner equals its vertex bit for bit, so checking the vertices checks every corner, and
    // the first bad vertex is the first bad corner in the file.
    if let Some(v) = positions.iter().position(|p| !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite())) {
        let corner = w.first_corner[v] as usize;
        let (t, c) = (corner / 3, corner % 3);
        let off = HEADER + 4 + t * RECORD + 12 + 12 * c;
        let p = positions[v];
        return Err(MeshIoError::format(
            name,
            Place::Byte(off as u64),
            format!("triangle {t} corner {c} has a non-finite coordinate ({}, {}, {})", p.x, p.y, p.z),
        ));
    }
    // Finite coordinates were checked above and the weld makes every index valid.
    Ok(TriMesh::from_parts_trusted(positions, w.triangles))
}

fn build<K: WeldKey>(keys: &[K], to_point: impl Fn(&K) -> Point3 + Sync) -> TriMesh {
    let w = weld_with(keys.len(), |c| keys[c]);
    let positions: Vec<Point3> = w.first_corner.par_iter().map(|&c| to_point(&keys[c as usize])).collect();
    // Finite coordinates were checked while parsing and the weld makes every index valid.
    TriMesh::from_parts_trusted(positions, w.triangles)
}

/// A whitespace tokenizer over bytes that tracks 1-based line numbers.
pub(crate) struct Tokens<'a> {
    b: &'a [u8],
    pos: usize,
    line: u64,
}

impl<'a> Tokens<'a> {
    pub(crate) fn new(b: &'a [u8]) -> Self {
        Tokens { b, pos: 0, line: 1 }
    }

    /// Skips whitespace, counting lines, so that [`Tokens::line`] is the next token's line.
    pub(crate) fn skip_ws(&mut self) {
        while self.pos < self.b.len() && self.b[self.pos].is_ascii_whitespace() {
            if self.b[self.pos] == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
    }

    /// The next token and its line, or `None` at the end.
    pub(crate) fn next_tok(&mut self) -> Option<(&'a [u8], u64)> {
        self.skip_ws();
        if self.pos >= self.b.len() {
            return None;
        }
        let s = self.pos;
        while self.pos < self.b.len() && !self.b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        Some((&self.b[s..self.pos], self.line))
    }

    /// Skips to the start of the next line.
    pub(crate) fn skip_line(&mut self) {
        while self.pos < self.b.len() && self.b[self.pos] != b'\n' {
            self.pos += 1;
        }
    }

    /// The current line number.
    pub(crate) fn line(&self) -> u64 {
        self.line
    }

    /// Bytes not yet consumed.
    pub(crate) fn remaining(&self) -> usize {
        self.b.len() - self.pos
    }
}

/// Parses a decimal number token; `None` when it is not one.
pub(crate) fn parse_f64(tok: &[u8]) -> Option<f64> {
    std::str::from_utf8(tok).ok()?.parse::<f64>().ok()
}

/// Reads an ASCII STL (one or more `solid ... endsolid` blocks) and welds it.
pub fn read_stl_ascii(bytes: &[u8], name: &str) -> Result<TriMesh, MeshIoError> {
    let mut t = Tokens::new(bytes);
    let err = |line: u64, p: String| MeshIoError::format(name, Place::Line(line), p);
    let mut keys: Vec<[u64; 3]> = Vec::new();
    let expect = |t: &mut Tokens, word: &[u8]| -> Result<(), MeshIoError> {
        match t.next_tok() {
            Some((tok, _)) if tok.eq_ignore_ascii_case(word) => Ok(()),
            Some((tok, line)) => Err(err(
                line,
                format!("expected '{}', found {}", String::from_utf8_lossy(word), snippet(tok)),
            )),
            None => Err(err(
                t.line(),
                format!("file ends where '{}' was expected (truncated?)", String::from_utf8_lossy(word)),
            )),
        }
    };
    let number = |t: &mut Tokens, what: &str| -> Result<f64, MeshIoError> {
        match t.next_tok() {
            Some((tok, line)) => match parse_f64(tok) {
                Some(v) if v.is_finite() || what == "normal" => Ok(v),
                Some(_) => Err(err(line, format!("{what} coordinate {} is not finite", snippet(tok)))),
                None => Err(err(line, format!("expected a {what} coordinate, found {}", snippet(tok)))),
            },
            None => {
                Err(err(t.line(), format!("file ends where a {what} coordinate was expected (truncated?)")))
            }
        }
    };
    let mut solids = 0usize;
    loop {
        match t.next_tok() {
            None if solids > 0 => break,
            None => return Err(err(t.line(), "empty ASCII STL: no 'solid'".into())),
            Some((tok, _)) if tok.eq_ignore_ascii_case(b"solid") => t.skip_line(),
            Some((tok, line)) => {
                return Err(err(line, format!("expected 'solid', found {}", snippet(tok))));
            }
        }
        solids += 1;
        loop {
            match t.next_tok() {
                Some((tok, _)) if tok.eq_ignore_ascii_case(b"facet") => {}
                Some((tok, _)) if tok.eq_ignore_ascii_case(b"endsolid") => {
                    t.skip_line();
                    break;
                }
                Some((tok, line)) => {
                    return Err(err(line, format!("expected 'facet' or 'endsolid', found {}", snippet(tok))))
                }
                None => {
                    return Err(err(t.line(), "file ends inside a solid: no 'endsolid' (truncated?)".into()))
                }
            }
            expect(&mut t, b"normal")?;
            for _ in 0..3 {
                number(&mut t, "normal")?;
            }
            expect(&mut t, b"outer")?;
            expect(&mut t, b"loop")?;
            let line0 = t.line();
            for _ in 0..3 {
                expect(&mut t, b"vertex")?;
                let x = number(&mut t, "vertex")?;
                let y = number(&mut t, "vertex")?;
                let z = number(&mut t, "vertex")?;
                keys.push([key_bits64(x), key_bits64(y), key_bits64(z)]);
            }
            match t.next_tok() {
                Some((tok, _)) if tok.eq_ignore_ascii_case(b"endloop") => {}
                Some((tok, line)) if tok.eq_ignore_ascii_case(b"vertex") => {
                    return Err(err(line, format!("facet starting at line {line0} has more than 3 vertices")))
                }
                Some((tok, line)) => {
                    return Err(err(line, format!("expected 'endloop', found {}", snippet(tok))))
                }
                None => {
                    return Err(err(t.line(), "file ends where 'endloop' was expected (truncated?)".into()))
                }
            }
            expect(&mut t, b"endfacet")?;
            if keys.len() >= (1 << 31) - 3 {
                return Err(err(t.line(), "too many triangles".into()));
            }
        }
    }
    Ok(build(&keys, |k| Point3::new(f64::from_bits(k[0]), f64::from_bits(k[1]), f64::from_bits(k[2]))))
}

fn unit_normal(m: &TriMesh, t: usize, round_f32: bool) -> [f64; 3] {
    let [mut a, mut b, mut c] = m.triangle(t);
    if round_f32 {
        for p in [&mut a, &mut b, &mut c] {
            *p = p.map(|x| x as f32 as f64);
        }
    }
    let n = (b - a).cross(&(c - a));
    let l = n.norm();
    if l > 0.0 && l.is_finite() {
        [n.x / l, n.y / l, n.z / l]
    } else {
        [0.0; 3]
    }
}

/// The 80-byte binary header: the provenance text, never starting with `solid` (which would make
/// naive readers take the file for ASCII), padded with zero bytes.
fn binary_header(header: Option<&str>) -> [u8; HEADER] {
    let mut h = [0u8; HEADER];
    let text = header.unwrap_or("jawcad binary STL");
    let text = if text.trim_start().to_ascii_lowercase().starts_with("solid") {
        format!("STL {text}")
    } else {
        text.to_string()
    };
    let b = text.as_bytes();
    let n = b.len().min(HEADER);
    h[..n].copy_from_slice(&b[..n]);
    h
}

/// Writes a binary STL (coordinates rounded to `f32`).
pub fn write_stl_binary(w: &mut dyn Write, mesh: &TriMesh, header: Option<&str>) -> std::io::Result<()> {
    let nt = mesh.n_triangles();
    let count = u32::try_from(nt)
        .map_err(|_| std::io::Error::other(format!("{nt} triangles do not fit a binary STL's u32 count")))?;
    w.write_all(&binary_header(header))?;
    w.write_all(&count.to_le_bytes())?;
    const BLOCK: usize = 8192;
    let mut buf = vec![0u8; RECORD * BLOCK.min(nt.max(1))];
    for start in (0..nt).step_by(BLOCK) {
        let end = (start + BLOCK).min(nt);
        let out = &mut buf[..RECORD * (end - start)];
        out.par_chunks_mut(RECORD).enumerate().for_each(|(j, rec)| {
            let t = start + j;
            let n = unit_normal(mesh, t, true);
            let corners = mesh.triangle(t);
            let vals = n.iter().copied().chain(corners.iter().flat_map(|p| [p.x, p.y, p.z]));
            for (k, v) in vals.enumerate() {
                rec[4 * k..4 * k + 4].copy_from_slice(&(v as f32).to_le_bytes());
            }
            rec[48] = 0;
            rec[49] = 0;
        });
        w.write_all(out)?;
    }
    Ok(())
}

/// Writes an ASCII STL with the shortest decimals that read back to the same `f64` values.
pub fn write_stl_ascii(w: &mut dyn Write, mesh: &TriMesh, header: Option<&str>) -> std::io::Result<()> {
    use std::fmt::Write as _;
    let name: String =
        header.unwrap_or("jawcad").chars().map(|c| if c.is_control() { ' ' } else { c }).collect();
    writeln!(w, "solid {name}")?;
    let mut s = String::with_capacity(1 << 16);
    for t in 0..mesh.n_triangles() {
        let n = unit_normal(mesh, t, false);
        let _ = writeln!(s, "  facet normal {} {} {}\n    outer loop", n[0], n[1], n[2]);
        for p in mesh.triangle(t) {
            let _ = writeln!(s, "      vertex {} {} {}", p.x, p.y, p.z);
        }
        s.push_str("    endloop\n  endfacet\n");
        if s.len() > (1 << 16) - 512 {
            w.write_all(s.as_bytes())?;
            s.clear();
        }
    }
    w.write_all(s.as_bytes())?;
    writeln!(w, "endsolid {name}")?;
    Ok(())
}
