//! 3MF (3MF Consortium, "3D Manufacturing Format, Core Specification" 1.3): a ZIP package with
//! `[Content_Types].xml`, `_rels/.rels` and the model part `3D/3dmodel.model`.
//!
//! Write: one `object` of type `model` holding the mesh, unit `millimeter`, coordinates with the
//! shortest decimals that read back to the same `f64` (exact round trip), the header text as
//! `Description` metadata, and one build item.
//!
//! Read (what we write, and simple files of other tools): the model part named by the package
//! relationship (falling back to `3D/3dmodel.model`), every `object`'s `mesh` merged into one
//! `TriMesh` (object indices offset), the `unit` attribute converted to millimetres. Build-item
//! and component transforms are not applied. The XML is read by a small tag scanner, not a full
//! XML parser: it handles what the core specification's meshes need and never panics on garbage.

use crate::error::{MeshIoError, Place};
use crate::zip;
use jawcad_core::Point3;
use jawcad_mesh::TriMesh;
use std::io::Write;

const MODEL_PATH: &str = "3D/3dmodel.model";

/// Reads a 3MF package. `name` is used in error messages.
pub fn read_3mf(bytes: &[u8], name: &str) -> Result<TriMesh, MeshIoError> {
    let zerr = |(off, p): zip::ZipError| MeshIoError::format(name, Place::Byte(off), p);
    let entries = zip::entries(bytes).map_err(zerr)?;
    let mut model_path = MODEL_PATH.to_string();
    if let Some(rels) = entries.iter().find(|e| e.name == "_rels/.rels") {
        let xml = zip::read_entry(bytes, rels).map_err(zerr)?;
        let mut sc = Scanner { b: &xml, pos: 0 };
        while let Some(tag) = sc.next_tag() {
            if local(tag.name) == b"Relationship"
                && attr(tag.attrs, b"Type").is_some_and(|t| t.ends_with(b"/3dmodel"))
            {
                if let Some(t) = attr(tag.attrs, b"Target") {
                    model_path = String::from_utf8_lossy(t).trim_start_matches('/').to_string();
                    break;
                }
            }
        }
    }
    let entry = entries.iter().find(|e| e.name == model_path).ok_or_else(|| {
        MeshIoError::format(name, Place::File, format!("3MF package has no model part {model_path:?}"))
    })?;
    let xml = zip::read_entry(bytes, entry).map_err(zerr)?;
    parse_model(&xml, name, &model_path)
}

fn parse_model(xml: &[u8], name: &str, entry: &str) -> Result<TriMesh, MeshIoError> {
    let err = |offset: usize, p: String| {
        MeshIoError::format(name, Place::Entry { entry: entry.to_string(), offset: offset as u64 }, p)
    };
    let mut sc = Scanner { b: xml, pos: 0 };
    let mut scale = 1.0;
    let mut positions: Vec<Point3> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut obj_start = 0usize;
    let mut saw_model = false;
    while let Some(tag) = sc.next_tag() {
        let at = tag.offset;
        match local(tag.name) {
            b"model" if !tag.closing => {
                saw_model = true;
                scale = match attr(tag.attrs, b"unit").unwrap_or(b"millimeter") {
                    b"micron" => 1e-3,
                    b"millimeter" => 1.0,
                    b"centimeter" => 10.0,
                    b"inch" => 25.4,
                    b"foot" => 304.8,
                    b"meter" => 1000.0,
                    u => return Err(err(at, format!("unknown unit {:?}", String::from_utf8_lossy(u)))),
                };
            }
            b"object" if !tag.closing => obj_start = positions.len(),
            b"vertex" if !tag.closing => {
                let mut c = [0f64; 3];
                for (k, a) in [&b"x"[..], b"y", b"z"].iter().enumerate() {
                    let v = attr(tag.attrs, a).ok_or_else(|| {
                        err(at, format!("vertex {} lacks attribute {}", positions.len(), a[0] as char))
                    })?;
                    let x = crate::stl::parse_f64(v).filter(|x| x.is_finite()).ok_or_else(|| {
                        err(
                            at,
                            format!(
                                "vertex coordinate {:?} is not a finite number",
                                String::from_utf8_lossy(v)
                            ),
                        )
                    })?;
                    c[k] = x * scale;
                }
                if positions.len() >= u32::MAX as usize - 1 {
                    return Err(err(at, "too many vertices".into()));
                }
                positions.push(Point3::new(c[0], c[1], c[2]));
            }
            b"triangle" if !tag.closing => {
                let mut t = [0u32; 3];
                let n_obj = positions.len() - obj_start;
                for (k, a) in [&b"v1"[..], b"v2", b"v3"].iter().enumerate() {
                    let v = attr(tag.attrs, a).ok_or_else(|| {
                        err(at, format!("triangle lacks attribute {}", String::from_utf8_lossy(a)))
                    })?;
                    let i: usize =
                        std::str::from_utf8(v).ok().and_then(|s| s.parse().ok()).ok_or_else(|| {
                            err(
                                at,
                                format!("triangle index {:?} is not a number", String::from_utf8_lossy(v)),
                            )
                        })?;
                    if i >= n_obj {
                        return Err(err(
                            at,
                            format!("triangle refers to vertex {i}, but its object has {n_obj} vertices"),
                        ));
                    }
                    t[k] = (obj_start + i) as u32;
                }
                triangles.push(t);
            }
            _ => {}
        }
    }
    if !saw_model {
        return Err(err(0, "model part has no <model> element".into()));
    }
    TriMesh::new(positions, triangles).map_err(|e| MeshIoError::Mesh {
        file: name.to_string(),
        place: Place::File,
        source: e,
    })
}

struct Tag<'a> {
    name: &'a [u8],
    attrs: &'a [u8],
    closing: bool,
    offset: usize,
}

struct Scanner<'a> {
    b: &'a [u8],
    pos: usize,
}

impl<'a> Scanner<'a> {
    /// The next element tag (`<name attrs>`, `<name/>` or `</name>`); comments, declarations and
    /// processing instructions are skipped. `None` at the end or at an unterminated tag.
    fn next_tag(&mut self) -> Option<Tag<'a>> {
        loop {
            let lt = self.pos + self.b.get(self.pos..)?.iter().position(|&c| c == b'<')?;
            let rest = &self.b[lt..];
            if rest.starts_with(b"<!--") {
                let end = find(rest, b"-->")?;
                self.pos = lt + end + 3;
                continue;
            }
            if rest.starts_with(b"<?") || rest.starts_with(b"<!") {
                let end = rest.iter().position(|&c| c == b'>')?;
                self.pos = lt + end + 1;
                continue;
            }
            // Find the closing '>' outside quotes.
            let mut q: u8 = 0;
            let mut gt = None;
            for (k, &c) in rest.iter().enumerate().skip(1) {
                if q != 0 {
                    if c == q {
                        q = 0;
                    }
                } else if c == b'"' || c == b'\'' {
                    q = c;
                } else if c == b'>' {
                    gt = Some(k);
                    break;
                }
            }
            let gt = gt?;
            self.pos = lt + gt + 1;
            let mut inner = &rest[1..gt];
            let closing = inner.first() == Some(&b'/');
            if closing {
                inner = &inner[1..];
            }
            if inner.last() == Some(&b'/') {
                inner = &inner[..inner.len() - 1];
            }
            let nend = inner.iter().position(|c| c.is_ascii_whitespace()).unwrap_or(inner.len());
            return Some(Tag { name: &inner[..nend], attrs: &inner[nend..], closing, offset: lt });
        }
    }
}

fn find(h: &[u8], n: &[u8]) -> Option<usize> {
    h.windows(n.len()).position(|w| w == n)
}

/// The local part of a possibly prefixed XML name (`m:vertex` -> `vertex`).
fn local(name: &[u8]) -> &[u8] {
    match name.iter().rposition(|&c| c == b':') {
        Some(k) => &name[k + 1..],
        None => name,
    }
}

/// The raw value of attribute `key` (local name compared), without entity decoding.
fn attr<'a>(attrs: &'a [u8], key: &[u8]) -> Option<&'a [u8]> {
    let mut p = 0;
    while p < attrs.len() {
        while p < attrs.len() && attrs[p].is_ascii_whitespace() {
            p += 1;
        }
        let ns = p;
        while p < attrs.len() && attrs[p] != b'=' && !attrs[p].is_ascii_whitespace() {
            p += 1;
        }
        let aname = &attrs[ns..p];
        while p < attrs.len() && (attrs[p].is_ascii_whitespace() || attrs[p] == b'=') {
            p += 1;
        }
        let q = *attrs.get(p)?;
        if q != b'"' && q != b'\'' {
            return None;
        }
        let vs = p + 1;
        let ve = vs + attrs.get(vs..)?.iter().position(|&c| c == q)?;
        if local(aname) == key && !aname.is_empty() {
            return Some(&attrs[vs..ve]);
        }
        p = ve + 1;
    }
    None
}

pub(crate) use jawcad_core::xml_escape;

/// Writes a 3MF package holding the mesh as one object; `header` becomes `Description` metadata.
pub fn write_3mf(w: &mut dyn Write, mesh: &TriMesh, header: Option<&str>) -> std::io::Result<()> {
    use std::fmt::Write as _;
    let mut m = String::with_capacity(64 * mesh.n_vertices() + 48 * mesh.n_triangles() + 1024);
    m.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    m.push_str(
        "<model unit=\"millimeter\" xml:lang=\"en-US\" \
         xmlns=\"http://schemas.microsoft.com/3dmanufacturing/core/2015/02\">\n",
    );
    let _ = writeln!(m, " <metadata name=\"Application\">jawcad {}</metadata>", jawcad_core::VERSION);
    if let Some(h) = header {
        let _ = writeln!(m, " <metadata name=\"Description\">{}</metadata>", xml_escape(h));
    }
    m.push_str(" <resources>\n  <object id=\"1\" type=\"model\">\n   <mesh>\n    <vertices>\n");
    for p in mesh.positions() {
        let _ = writeln!(m, "     <vertex x=\"{}\" y=\"{}\" z=\"{}\"/>", p.x, p.y, p.z);
    }
    m.push_str("    </vertices>\n    <triangles>\n");
    for t in mesh.triangles() {
        let _ = writeln!(m, "     <triangle v1=\"{}\" v2=\"{}\" v3=\"{}\"/>", t[0], t[1], t[2]);
    }
    m.push_str("    </triangles>\n   </mesh>\n  </object>\n </resources>\n");
    m.push_str(" <build>\n  <item objectid=\"1\"/>\n </build>\n</model>\n");
    let content_types = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
<Types xmlns=\"http://schemas.openxmlformats.org/package/2006/content-types\">\
<Default Extension=\"rels\" ContentType=\"application/vnd.openxmlformats-package.relationships+xml\"/>\
<Default Extension=\"model\" ContentType=\"application/vnd.ms-package.3dmanufacturing-3dmodel+xml\"/>\
</Types>\n";
    let rels = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
<Relationships xmlns=\"http://schemas.openxmlformats.org/package/2006/relationships\">\
<Relationship Target=\"/3D/3dmodel.model\" Id=\"rel0\" \
Type=\"http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel\"/>\
</Relationships>\n";
    zip::write_zip(
        w,
        &[
            ("[Content_Types].xml", content_types.as_bytes()),
            ("_rels/.rels", rels.as_bytes()),
            (MODEL_PATH, m.as_bytes()),
        ],
    )
}
