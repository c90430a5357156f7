//! PLY, the Stanford polygon file format (Greg Turk, "The PLY Polygon File Format", 1994), in its
//! three encodings: `ascii`, `binary_little_endian` and `binary_big_endian`.
//!
//! Read: element `vertex` with `x y z` (any scalar type), optional `red green blue [alpha]`
//! (`uchar`, or a float type in 0..1) and `quality` (any scalar type) kept as vertex colours and
//! vertex quality; element `face` with a `vertex_indices` or `vertex_index` list (any integer count
//! and index types), polygons fan-triangulated from their first corner. Every other element and
//! property, scalar or list, of every PLY type (`char uchar short ushort int uint float double` and
//! their `int8 ... float64` aliases) is skipped. Counts in the header are checked against the bytes
//! that remain before anything is allocated, so a lying header cannot exhaust memory.
//!
//! Write: `x y z` as `double` (exact round trip), `red green blue alpha` as `uchar` and `quality` as
//! `double` when present, faces as `list uchar int vertex_indices`; the header text is a `comment`.

use crate::error::{snippet, MeshIoError, Place};
use crate::stl::Tokens;
use crate::PlyEncoding;
use jawcad_core::Point3;
use jawcad_mesh::TriMesh;
use std::io::Write;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
    fn is_float(self) -> bool {
        matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Clone, Debug)]
struct Property {
    name: String,
    /// `Some(count type)` for a list property.
    list: Option<Scalar>,
    ty: Scalar,
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: u64,
    props: Vec<Property>,
}

/// Where each interesting vertex property sits in the record.
#[derive(Default)]
struct VertexRoles {
    xyz: [Option<usize>; 3],
    rgba: [Option<usize>; 4],
    quality: Option<usize>,
}

/// Reads a PLY (any encoding). `name` is used in error messages.
pub fn read_ply(bytes: &[u8], name: &str) -> Result<TriMesh, MeshIoError> {
    let ferr = |place: Place, p: String| MeshIoError::format(name, place, p);
    if bytes.is_empty() {
        return Err(ferr(Place::File, "empty file (0 bytes); not a PLY".into()));
    }
    // Header: lines up to and including "end_header".
    let mut pos = 0usize;
    let mut lineno = 0u64;
    let mut encoding: Option<PlyEncoding> = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut saw_end = false;
    while pos < bytes.len() {
        let end = bytes[pos..].iter().position(|&b| b == b'\n').map(|k| pos + k + 1).unwrap_or(bytes.len());
        let raw = &bytes[pos..end];
        pos = end;
        lineno += 1;
        let place = Place::Line(lineno);
        let line = std::str::from_utf8(raw)
            .map_err(|_| ferr(place.clone(), "header line is not valid UTF-8 text".into()))?
            .trim();
        let words: Vec<&str> = line.split_ascii_whitespace().collect();
        if lineno == 1 {
            if line != "ply" {
                return Err(ferr(place, format!("expected 'ply' as the first line, found {}", snippet(raw))));
            }
            continue;
        }
        match words.first().copied() {
            None | Some("comment") | Some("obj_info") => {}
            Some("format") => {
                encoding = Some(match words.get(1).copied() {
                    Some("ascii") => PlyEncoding::Ascii,
                    Some("binary_little_endian") => PlyEncoding::BinaryLe,
                    Some("binary_big_endian") => PlyEncoding::BinaryBe,
                    _ => return Err(ferr(place, format!("unknown PLY format {}", snippet(raw)))),
                });
            }
            Some("element") => {
                let (Some(en), Some(cnt)) = (words.get(1), words.get(2)) else {
                    return Err(ferr(place, "element line needs a name and a count".into()));
                };
                let count: u64 = cnt
                    .parse()
                    .map_err(|_| ferr(place.clone(), format!("element count {cnt:?} is not a number")))?;
                elements.push(Element { name: en.to_string(), count, props: Vec::new() });
            }
            Some("property") => {
                let Some(el) = elements.last_mut() else {
                    return Err(ferr(place, "property before any element".into()));
                };
                let bad = || ferr(Place::Line(lineno), format!("bad property line {}", snippet(raw)));
                let prop = if words.get(1) == Some(&"list") {
                    let (Some(ct), Some(it), Some(pn)) = (words.get(2), words.get(3), words.get(4)) else {
                        return Err(bad());
                    };
                    let (Some(ct), Some(it)) = (Scalar::parse(ct), Scalar::parse(it)) else {
                        return Err(bad());
                    };
                    if ct.is_float() {
                        return Err(ferr(place, "list count type must be an integer type".into()));
                    }
                    Property { name: pn.to_string(), list: Some(ct), ty: it }
                } else {
                    let (Some(ty), Some(pn)) = (words.get(1), words.get(2)) else { return Err(bad()) };
                    let Some(ty) = Scalar::parse(ty) else { return Err(bad()) };
                    Property { name: pn.to_string(), list: None, ty }
                };
                el.props.push(prop);
            }
            Some("end_header") => {
                saw_end = true;
                break;
            }
            Some(other) => {
                return Err(ferr(place, format!("unknown header keyword {}", snippet(other.as_bytes()))));
            }
        }
    }
    if !saw_end {
        return Err(ferr(Place::Line(lineno), "file ends inside the header: no 'end_header'".into()));
    }
    let Some(encoding) = encoding else {
        return Err(ferr(Place::Line(lineno), "header has no 'format' line".into()));
    };
    let header_lines = lineno;
    let body = &bytes[pos..];
    let mut reader: Box<dyn Reader> = match encoding {
        PlyEncoding::Ascii => Box::new(AsciiReader { t: Tokens::new(body), line0: header_lines }),
        PlyEncoding::BinaryLe => Box::new(BinReader { b: body, pos: 0, base: pos as u64, be: false }),
        PlyEncoding::BinaryBe => Box::new(BinReader { b: body, pos: 0, base: pos as u64, be: true }),
    };

    let mut positions: Vec<Point3> = Vec::new();
    let mut colors: Option<Vec<[u8; 4]>> = None;
    let mut quality: Option<Vec<f64>> = None;
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut seen_vertex = false;
    let mut poly: Vec<u32> = Vec::new();
    for el in &elements {
        // Every record takes at least one byte per scalar (ASCII: a digit and a separator), so
        // a count above the remaining bytes is a lie; refuse it before allocating.
        let min_rec: u64 = el
            .props
            .iter()
            .map(|p| match (encoding, p.list) {
                (PlyEncoding::Ascii, _) => 2,
                (_, Some(ct)) => ct.size() as u64,
                (_, None) => p.ty.size() as u64,
            })
            .sum::<u64>()
            .max(1);
        let remaining = reader.remaining() as u64;
        if el.count > remaining / min_rec {
            return Err(ferr(
                reader.place(),
                format!(
                    "header says {} {} records, but only {remaining} bytes remain (truncated or lying count)",
                    el.count, el.name
                ),
            ));
        }
        let count = el.count as usize;
        if el.name == "vertex" && !seen_vertex {
            seen_vertex = true;
            if count >= u32::MAX as usize {
                return Err(ferr(reader.place(), format!("{count} vertices is too many for u32 indices")));
            }
            let mut roles = VertexRoles::default();
            for (k, p) in el.props.iter().enumerate() {
                if p.list.is_some() {
                    continue;
                }
                match p.name.as_str() {
                    "x" => roles.xyz[0] = Some(k),
                    "y" => roles.xyz[1] = Some(k),
                    "z" => roles.xyz[2] = Some(k),
                    "red" | "r" => roles.rgba[0] = Some(k),
                    "green" | "g" => roles.rgba[1] = Some(k),
                    "blue" | "b" => roles.rgba[2] = Some(k),
                    "alpha" | "a" => roles.rgba[3] = Some(k),
                    "quality" => roles.quality = Some(k),
                    _ => {}
                }
            }
            if roles.xyz.iter().any(Option::is_none) {
                return Err(ferr(Place::Line(header_lines), "element vertex lacks one of x, y, z".into()));
            }
            let has_rgb = roles.rgba[..3].iter().all(Option::is_some);
            positions.reserve_exact(count);
            if has_rgb {
                colors = Some(Vec::with_capacity(count));
            }
            if roles.quality.is_some() {
                quality = Some(Vec::with_capacity(count));
            }
            let mut vals = vec![0f64; el.props.len()];
            for vi in 0..count {
                let place = reader.place();
                for (k, p) in el.props.iter().enumerate() {
                    match p.list {
                        Some(ct) => {
                            let n = reader.list_len(ct, name)?;
                            for _ in 0..n {
                                reader.scalar(p.ty, name)?;
                            }
                        }
                        None => vals[k] = reader.scalar(p.ty, name)?,
                    }
                }
                let [x, y, z] = roles.xyz.map(|r| r.map_or(0.0, |k| vals[k]));
                if !(x.is_finite() && y.is_finite() && z.is_finite()) {
                    return Err(ferr(
                        place,
                        format!("vertex {vi} has a non-finite coordinate ({x}, {y}, {z})"),
                    ));
                }
                positions.push(Point3::new(x, y, z));
                if let Some(c) = &mut colors {
                    let ch = |i: usize, default: u8| match roles.rgba[i] {
                        Some(k) if el.props[k].ty.is_float() => {
                            (vals[k].clamp(0.0, 1.0) * 255.0).round() as u8
                        }
                        Some(k) => vals[k].clamp(0.0, 255.0) as u8,
                        None => default,
                    };
                    c.push([ch(0, 0), ch(1, 0), ch(2, 0), ch(3, 255)]);
                }
                if let (Some(q), Some(k)) = (&mut quality, roles.quality) {
                    q.push(vals[k]);
                }
            }
        } else if el.name == "face" && triangles.is_empty() {
            let vi = el
                .props
                .iter()
                .position(|p| p.list.is_some() && (p.name == "vertex_indices" || p.name == "vertex_index"));
            let Some(vi) = vi else {
                return Err(ferr(
                    Place::Line(header_lines),
                    "element face has no 'vertex_indices' list property".into(),
                ));
            };
            if el.props[vi].ty.is_float() {
                return Err(ferr(Place::Line(header_lines), "face vertex indices must be integers".into()));
            }
            triangles.reserve(count);
            let nv = positions.len() as f64;
            for fi in 0..count {
                for (k, p) in el.props.iter().enumerate() {
                    match p.list {
                        Some(ct) => {
                            let place = reader.place();
                            let n = reader.list_len(ct, name)?;
                            if k != vi {
                                for _ in 0..n {
                                    reader.scalar(p.ty, name)?;
                                }
                                continue;
                            }
                            poly.clear();
                            for _ in 0..n {
                                let i = reader.scalar(p.ty, name)?;
                                if !(i >= 0.0 && i < nv) {
                                    return Err(ferr(
                                        place,
                                        format!(
                                            "face {fi} refers to vertex {i}, but the file has {} vertices",
                                            positions.len()
                                        ),
                                    ));
                                }
                                poly.push(i as u32);
                            }
                            if n < 3 {
                                return Err(ferr(
                                    place,
                                    format!("face {fi} has {n} corners, needs at least 3"),
                                ));
                            }
                            for j in 1..poly.len() - 1 {
                                triangles.push([poly[0], poly[j], poly[j + 1]]);
                            }
                        }
                        None => {
                            reader.scalar(p.ty, name)?;
                        }
                    }
                }
            }
        } else {
            for _ in 0..count {
                for p in &el.props {
                    match p.list {
                        Some(ct) => {
                            let n = reader.list_len(ct, name)?;
                            for _ in 0..n {
                                reader.scalar(p.ty, name)?;
                            }
                        }
                        None => {
                            reader.scalar(p.ty, name)?;
                        }
                    }
                }
            }
        }
    }
    let mesh_err = |e| MeshIoError::Mesh { file: name.to_string(), place: Place::File, source: e };
    let mut mesh = TriMesh::new(positions, triangles).map_err(mesh_err)?;
    mesh.set_vertex_colors(colors).map_err(mesh_err)?;
    mesh.set_vertex_quality(quality).map_err(mesh_err)?;
    Ok(mesh)
}

/// Reads scalars of the body, whatever the encoding.
trait Reader {
    fn scalar(&mut self, ty: Scalar, name: &str) -> Result<f64, MeshIoError>;
    fn place(&mut self) -> Place;
    fn remaining(&self) -> usize;
    fn list_len(&mut self, ct: Scalar, name: &str) -> Result<usize, MeshIoError> {
        let place = self.place();
        let n = self.scalar(ct, name)?;
        // A list longer than the bytes left cannot be real.
        if !(n >= 0.0 && n <= self.remaining() as f64) {
            return Err(MeshIoError::format(
                name,
                place,
                format!("list length {n} is negative or exceeds the file"),
            ));
        }
        Ok(n as usize)
    }
}

struct AsciiReader<'a> {
    t: Tokens<'a>,
    line0: u64,
}

impl Reader for AsciiReader<'_> {
    fn scalar(&mut self, ty: Scalar, name: &str) -> Result<f64, MeshIoError> {
        let Some((tok, line)) = self.t.next_tok() else {
            return Err(MeshIoError::format(name, self.place(), "file ends inside the data (truncated?)"));
        };
        let place = Place::Line(line + self.line0);
        let v = crate::stl::parse_f64(tok).ok_or_else(|| {
            MeshIoError::format(name, place.clone(), format!("expected a number, found {}", snippet(tok)))
        })?;
        if !ty.is_float() && v.fract() != 0.0 {
            return Err(MeshIoError::format(
                name,
                place,
                format!("expected an integer, found {}", snippet(tok)),
            ));
        }
        Ok(v)
    }
    fn place(&mut self) -> Place {
        self.t.skip_ws();
        Place::Line(self.t.line() + self.line0)
    }
    fn remaining(&self) -> usize {
        self.t.remaining()
    }
}

struct BinReader<'a> {
    b: &'a [u8],
    pos: usize,
    base: u64,
    be: bool,
}

impl Reader for BinReader<'_> {
    fn scalar(&mut self, ty: Scalar, name: &str) -> Result<f64, MeshIoError> {
        let n = ty.size();
        let Some(s) = self.b.get(self.pos..self.pos + n) else {
            return Err(MeshIoError::format(name, self.place(), "file ends inside the data (truncated?)"));
        };
        self.pos += n;
        let mut a = [0u8; 8];
        a[..n].copy_from_slice(s);
        if self.be {
            a[..n].reverse();
        }
        Ok(match ty {
            Scalar::I8 => a[0] as i8 as f64,
            Scalar::U8 => a[0] as f64,
            Scalar::I16 => i16::from_le_bytes([a[0], a[1]]) as f64,
            Scalar::U16 => u16::from_le_bytes([a[0], a[1]]) as f64,
            Scalar::I32 => i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::U32 => u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::F32 => f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::F64 => f64::from_le_bytes(a),
        })
    }
    fn place(&mut self) -> Place {
        Place::Byte(self.base + self.pos as u64)
    }
    fn remaining(&self) -> usize {
        self.b.len() - self.pos
    }
}

/// Writes a PLY in the given encoding; `header` becomes `comment` lines.
pub fn write_ply(
    w: &mut dyn Write,
    mesh: &TriMesh,
    encoding: PlyEncoding,
    header: Option<&str>,
) -> std::io::Result<()> {
    use std::fmt::Write as _;
    let mut h = String::new();
    let fmt = match encoding {
        PlyEncoding::Ascii => "ascii",
        PlyEncoding::BinaryLe => "binary_little_endian",
        PlyEncoding::BinaryBe => "binary_big_endian",
    };
    let _ = writeln!(h, "ply\nformat {fmt} 1.0");
    if let Some(text) = header {
        for l in text.lines() {
            let _ = writeln!(h, "comment {l}");
        }
    }
    let colors = mesh.vertex_colors();
    let quality = mesh.vertex_quality();
    let _ = writeln!(h, "element vertex {}", mesh.n_vertices());
    h.push_str("property double x\nproperty double y\nproperty double z\n");
    if colors.is_some() {
        h.push_str("property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n");
    }
    if quality.is_some() {
        h.push_str("property double quality\n");
    }
    let _ = writeln!(h, "element face {}", mesh.n_triangles());
    h.push_str("property list uchar int vertex_indices\nend_header\n");
    w.write_all(h.as_bytes())?;
    let mut buf: Vec<u8> = Vec::with_capacity(1 << 16);
    let be = encoding == PlyEncoding::BinaryBe;
    let f64b = |x: f64| if be { x.to_be_bytes() } else { x.to_le_bytes() };
    let i32b = |x: i32| if be { x.to_be_bytes() } else { x.to_le_bytes() };
    let ascii = encoding == PlyEncoding::Ascii;
    for (i, p) in mesh.positions().iter().enumerate() {
        if ascii {
            let mut s = format!("{} {} {}", p.x, p.y, p.z);
            if let Some(c) = colors {
                let c = c[i];
                let _ = write!(s, " {} {} {} {}", c[0], c[1], c[2], c[3]);
            }
            if let Some(q) = quality {
                let _ = write!(s, " {}", q[i]);
            }
            s.push('\n');
            buf.extend_from_slice(s.as_bytes());
        } else {
            for x in [p.x, p.y, p.z] {
                buf.extend_from_slice(&f64b(x));
            }
            if let Some(c) = colors {
                buf.extend_from_slice(&c[i]);
            }
            if let Some(q) = quality {
                buf.extend_from_slice(&f64b(q[i]));
            }
        }
        if buf.len() > (1 << 16) - 128 {
            w.write_all(&buf)?;
            buf.clear();
        }
    }
    for t in mesh.triangles() {
        if ascii {
            buf.extend_from_slice(format!("3 {} {} {}\n", t[0], t[1], t[2]).as_bytes());
        } else {
            buf.push(3);
            for &i in t {
                let i =
                    i32::try_from(i).map_err(|_| std::io::Error::other("vertex index exceeds PLY int"))?;
                buf.extend_from_slice(&i32b(i));
            }
        }
        if buf.len() > (1 << 16) - 128 {
            w.write_all(&buf)?;
            buf.clear();
        }
    }
    w.write_all(&buf)
}
