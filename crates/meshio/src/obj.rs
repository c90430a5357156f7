//! Wavefront OBJ (Wavefront Technologies, "Advanced Visualizer" manual, Appendix B1: Object Files).
//!
//! Read: `v x y z [w]` (also the common `v x y z r g b` vertex-colour extension, colours in 0..1),
//! `f` with `i`, `i/t`, `i//n`, `i/t/n` references, 1-based or negative (relative); polygons are
//! fan-triangulated from their first corner (exact for convex polygons, as in trimesh and most
//! tools). `g` and `o` start a named group; when the file has any, every triangle gets the label
//! of its group (`default` before the first) in [`jawcad_mesh::FaceLabels`]. Other statements
//! (`vt`, `vn`, `usemtl`, `mtllib`, `s`, `l`, `p`, ...) are ignored. Every line must be UTF-8.
//!
//! Write: `v` lines with the shortest decimals that read back to the same `f64` (exact round trip),
//! vertex colours as `v x y z r g b` when present, `g` lines for labels, and `f` lines.

use crate::error::{snippet, MeshIoError, Place};
use jawcad_core::Point3;
use jawcad_mesh::{FaceLabels, TriMesh};
use std::io::Write;

/// Reads an OBJ. `name` is used in error messages.
pub fn read_obj(bytes: &[u8], name: &str) -> Result<TriMesh, MeshIoError> {
    let err = |line: usize, p: String| MeshIoError::format(name, Place::Line(line as u64), p);
    let mut positions: Vec<Point3> = Vec::new();
    let mut colors: Vec<[u8; 4]> = Vec::new();
    let mut all_colored = true;
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut label_names: Vec<String> = Vec::new();
    let mut labels: Vec<u32> = Vec::new();
    let mut current: Option<u32> = None;
    let mut any_group = false;
    let mut poly: Vec<u32> = Vec::new();
    for (li, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let lineno = li + 1;
        let line = std::str::from_utf8(raw).map_err(|e| {
            err(lineno, format!("not valid UTF-8 text (bad byte at column {})", e.valid_up_to() + 1))
        })?;
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut it = line.split_ascii_whitespace();
        let Some(kw) = it.next() else { continue };
        match kw {
            "v" => {
                // Up to 6 values (x y z, then w or r g b); no allocation per line.
                let mut c = [0f64; 6];
                let mut nv = 0usize;
                for s in it.by_ref().take(6) {
                    let v: f64 = s.parse().map_err(|_| {
                        err(lineno, format!("vertex value {} is not a number", snippet(s.as_bytes())))
                    })?;
                    if !v.is_finite() {
                        return Err(err(
                            lineno,
                            format!("vertex value {} is not finite", snippet(s.as_bytes())),
                        ));
                    }
                    c[nv] = v;
                    nv += 1;
                }
                if nv < 3 {
                    return Err(err(lineno, format!("vertex has {nv} coordinates, needs 3")));
                }
                if nv == 6 {
                    colors.push([unit_to_u8(c[3]), unit_to_u8(c[4]), unit_to_u8(c[5]), 255]);
                } else {
                    all_colored = false;
                }
                if positions.len() >= u32::MAX as usize - 1 {
                    return Err(err(lineno, "too many vertices for u32 indices".into()));
                }
                positions.push(Point3::new(c[0], c[1], c[2]));
            }
            "f" => {
                poly.clear();
                for r in it {
                    let idx = r.split('/').next().unwrap_or("");
                    let i: i64 = idx.parse().map_err(|_| {
                        err(lineno, format!("face corner {} is not a vertex index", snippet(r.as_bytes())))
                    })?;
                    let n = positions.len() as i64;
                    let abs = if i > 0 {
                        i - 1
                    } else if i < 0 {
                        n + i
                    } else {
                        return Err(err(lineno, "face index 0: OBJ indices start at 1".into()));
                    };
                    if abs < 0 || abs >= n {
                        return Err(err(
                            lineno,
                            format!("face index {i} is out of range: {n} vertices are defined so far"),
                        ));
                    }
                    poly.push(abs as u32);
                }
                if poly.len() < 3 {
                    return Err(err(lineno, format!("face has {} corners, needs at least 3", poly.len())));
                }
                if any_group && current.is_none() {
                    label_names.push("default".into());
                    current = Some(label_names.len() as u32 - 1);
                }
                for k in 1..poly.len() - 1 {
                    triangles.push([poly[0], poly[k], poly[k + 1]]);
                    labels.push(current.unwrap_or(0));
                }
            }
            "g" | "o" => {
                let gname = line[kw.len()..].trim();
                let gname = if gname.is_empty() { "default" } else { gname };
                if !any_group {
                    any_group = true;
                    if !triangles.is_empty() {
                        // Faces before the first group.
                        label_names.push("default".into());
                    }
                }
                let id = match label_names.iter().position(|n| n == gname) {
                    Some(p) => p as u32,
                    None => {
                        label_names.push(gname.to_string());
                        label_names.len() as u32 - 1
                    }
                };
                current = Some(id);
            }
            _ => {}
        }
    }
    let nt = triangles.len();
    let mut mesh = TriMesh::new(positions, triangles).map_err(|e| MeshIoError::Mesh {
        file: name.to_string(),
        place: Place::File,
        source: e,
    })?;
    let mesh_err = |e| MeshIoError::Mesh { file: name.to_string(), place: Place::File, source: e };
    if all_colored && !colors.is_empty() {
        mesh.set_vertex_colors(Some(colors)).map_err(mesh_err)?;
    }
    if any_group {
        debug_assert_eq!(labels.len(), nt);
        mesh.set_face_labels(Some(FaceLabels { names: label_names, per_triangle: labels }))
            .map_err(mesh_err)?;
    }
    Ok(mesh)
}

fn unit_to_u8(x: f64) -> u8 {
    (x.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// Writes an OBJ; `header` becomes a `#` comment line.
pub fn write_obj(w: &mut dyn Write, mesh: &TriMesh, header: Option<&str>) -> std::io::Result<()> {
    use std::fmt::Write as _;
    let mut s = String::with_capacity(1 << 16);
    if let Some(h) = header {
        for l in h.lines() {
            let _ = writeln!(s, "# {l}");
        }
    }
    let flush = |s: &mut String, w: &mut dyn Write| -> std::io::Result<()> {
        if s.len() > (1 << 16) - 256 {
            w.write_all(s.as_bytes())?;
            s.clear();
        }
        Ok(())
    };
    let colors = mesh.vertex_colors();
    for (i, p) in mesh.positions().iter().enumerate() {
        match colors {
            Some(c) => {
                let c = c[i];
                let _ = writeln!(
                    s,
                    "v {} {} {} {} {} {}",
                    p.x,
                    p.y,
                    p.z,
                    c[0] as f64 / 255.0,
                    c[1] as f64 / 255.0,
                    c[2] as f64 / 255.0
                );
            }
            None => {
                let _ = writeln!(s, "v {} {} {}", p.x, p.y, p.z);
            }
        }
        flush(&mut s, w)?;
    }
    let labels = mesh.face_labels();
    let mut last: Option<u32> = None;
    for (t, tri) in mesh.triangles().iter().enumerate() {
        if let Some(l) = labels {
            let id = l.per_triangle[t];
            if last != Some(id) {
                let gname = l.names.get(id as usize).map(String::as_str).unwrap_or("default");
                let gname: String = gname.chars().map(|c| if c.is_control() { '_' } else { c }).collect();
                let _ = writeln!(s, "g {}", if gname.trim().is_empty() { "default" } else { &gname });
                last = Some(id);
            }
        }
        let _ = writeln!(s, "f {} {} {}", tri[0] + 1, tri[1] + 1, tri[2] + 1);
        flush(&mut s, w)?;
    }
    w.write_all(s.as_bytes())
}
