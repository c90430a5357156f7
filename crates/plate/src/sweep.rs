//! The closed surface of the plate: the cross-section rectangles swept along C1 and joined (the plate
//! paper, section "STL model of the plate": "the point cloud undergoes further processing to generate
//! a surface model of the plate").
//!
//! Method: each kept section is a rectangle `2·half_width × thickness` in its frame's normal plane,
//! centred at `origin + offset · thickness_dir`. Its boundary is subdivided into a ring of
//! `2 (width_segments + thickness_segments)` points (the same count on every section, so consecutive
//! rings join by quads, each split along its shorter diagonal). The two end sections are closed by a
//! structured `width_segments × thickness_segments` grid of cells, each split in two, sharing the
//! ring's points. With the segment counts chosen so that cells and quads are not extremely elongated,
//! every triangle is well shaped (the bar: no angle under 1°, no edge under 1 µm).
//!
//! The solid is closed and edge-manifold by construction (every ring edge has one quad on each side,
//! the caps' boundaries are the end rings). Rings run counter-clockwise about the tangent
//! (`width_dir → thickness_dir`), which makes the faces outward for right-handed frames that advance
//! along their tangents; if the result still has negative signed volume (frames whose tangents point
//! backwards), every triangle is flipped, so the output is always outward.
//!
//! Section rectangles for the separating-axis test ([`crate::sat`]) come from [`section_rectangles`],
//! with the corner order of the paper's Eqs. 6 and 12 (see [`crate::frame::paper_euler_rectangles`]).
//!
//! Coordinates: the frames' (bone mesh) frame, mm.

use crate::frame::Frame;
use crate::PlateError;
use jawcad_core::{tol, Point3};
use jawcad_mesh::{FaceLabels, TriMesh};

/// The face labels [`sweep_plate`] attaches (index = label value): the face at `+thickness_dir`, the
/// face at `−thickness_dir`, the side at `+width_dir`, the side at `−width_dir`, the cap of the first
/// kept section and the cap of the last. In `seated` placement with positive offsets the
/// `thickness_minus` face is the one on the bone.
pub const FACE_LABELS: [&str; 6] =
    ["thickness_plus", "thickness_minus", "width_plus", "width_minus", "start_cap", "end_cap"];

/// Options of [`sweep_plate`].
///
/// Triangle shape: the side quads are (section spacing) × (ring edge), the ring edges being
/// `2·half_width / width_segments` and `thickness / thickness_segments`. Keep their ratio well under
/// 50 (an angle of 1° is an aspect ratio of about 57): [`segments_for_edge`] with the section spacing
/// as the target gives nearly square quads.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SweepOptions {
    /// Plate thickness (mm, > 0).
    pub thickness_mm: f64,
    /// Segments across the width (≥ 1) on the outer and inner faces and the caps.
    pub width_segments: usize,
    /// Segments across the thickness (≥ 1) on the two side faces and the caps.
    pub thickness_segments: usize,
    /// Per section, the offset of the rectangle's centre along `thickness_dir` (mm): 0 centres the
    /// plate on C1 (the paper, `centered`); the designer's seated placement measures the bone under
    /// every section (`crate::design`), and [`crate::frame::seated_offsets`] gives the constant offset
    /// of a plate on a locally flat bone. Empty means 0 everywhere.
    pub offset_mm: Vec<f64>,
}

/// Segment counts that keep the ring's edges near `target_edge_mm` (at least 1 each) for a plate of
/// the given full width and thickness (mm).
pub fn segments_for_edge(width_mm: f64, thickness_mm: f64, target_edge_mm: f64) -> (usize, usize) {
    let count = |len: f64| -> usize {
        let c = (len / target_edge_mm).round();
        if c.is_finite() && c >= 1.0 {
            (c as usize).min(1 << 16)
        } else {
            1
        }
    };
    (count(width_mm), count(thickness_mm))
}

/// The four corners of every section's rectangle (one per frame; the shortest of `frames` and
/// `half_widths` decides), in the paper's order: with `a = thickness/2`, `h` the half-width, `w` the
/// width and `th` the thickness direction and `c = origin + offset · th`,
/// `[c − a·th + h·w, c − a·th − h·w, c + a·th − h·w, c + a·th + h·w]`. A missing offset counts as 0.
pub fn section_rectangles(
    frames: &[Frame],
    half_widths: &[f64],
    thickness_mm: f64,
    offset_mm: &[f64],
) -> Vec<[Point3; 4]> {
    let a = 0.5 * thickness_mm;
    frames
        .iter()
        .zip(half_widths)
        .enumerate()
        .map(|(i, (f, &h))| {
            let c = f.origin + f.thickness_dir * offset_mm.get(i).copied().unwrap_or(0.0);
            let (t, w) = (f.thickness_dir * a, f.width_dir * h);
            [c - t + w, c - t - w, c + t - w, c + t + w]
        })
        .collect()
}

/// Sweeps the kept sections into a closed, outward, edge-manifold triangle mesh (module
/// documentation), with the face labels of [`FACE_LABELS`]. `frames`, `half_widths` and `kept` have one entry per section (and
/// `opts.offset_mm` too, unless empty). Errors name the section (0-based) whose half-width is not
/// positive, and reject fewer than two kept sections, mismatched lengths, a non-positive thickness,
/// zero segment counts and ring edges shorter than [`tol::MIN_OUTPUT_EDGE_MM`].
pub fn sweep_plate(
    frames: &[Frame],
    half_widths: &[f64],
    kept: &[bool],
    opts: &SweepOptions,
) -> Result<TriMesh, PlateError> {
    let n = frames.len();
    if half_widths.len() != n || kept.len() != n || !(opts.offset_mm.is_empty() || opts.offset_mm.len() == n)
    {
        return Err(err(format!(
            "{n} frames, {} half-widths, {} kept flags and {} offsets: the lengths must agree",
            half_widths.len(),
            kept.len(),
            opts.offset_mm.len()
        )));
    }
    let t = opts.thickness_mm;
    if !(t.is_finite() && t > 0.0) {
        return Err(err(format!("thickness {t} mm: must be positive")));
    }
    let (m, k) = (opts.width_segments, opts.thickness_segments);
    if m == 0 || k == 0 {
        return Err(err(format!("{m} width and {k} thickness segments: both must be at least 1")));
    }
    if t / k as f64 <= tol::MIN_OUTPUT_EDGE_MM {
        return Err(err(format!(
            "thickness {t} mm in {k} segments gives edges under {} mm",
            tol::MIN_OUTPUT_EDGE_MM
        )));
    }
    let sections: Vec<usize> = (0..n).filter(|&i| kept[i]).collect();
    if sections.len() < 2 {
        return Err(err(format!("{} of {n} sections kept: a plate needs at least 2", sections.len())));
    }
    for &i in &sections {
        let h = half_widths[i];
        if !(h.is_finite() && h > 0.0) {
            return Err(err(format!("section {i} (0-based) has half-width {h} mm: must be positive")));
        }
        if 2.0 * h / m as f64 <= tol::MIN_OUTPUT_EDGE_MM {
            return Err(err(format!(
                "section {i} (0-based): half-width {h} mm in {m} segments gives edges under {} mm",
                tol::MIN_OUTPUT_EDGE_MM
            )));
        }
        let f = &frames[i];
        let ok = [f.origin.coords, f.tangent, f.width_dir, f.thickness_dir]
            .iter()
            .all(|v| v.iter().all(|x| x.is_finite()));
        if !ok || !opts.offset_mm.get(i).copied().unwrap_or(0.0).is_finite() {
            return Err(err(format!("section {i} (0-based) has a non-finite frame or offset")));
        }
    }

    let ring = 2 * (m + k);
    let interior = (m - 1) * (k - 1);
    let mut pos: Vec<Point3> = Vec::with_capacity(sections.len() * ring + 2 * interior);
    let a = 0.5 * t;
    for &i in &sections {
        let f = &frames[i];
        let h = half_widths[i];
        let c = f.origin + f.thickness_dir * opts.offset_mm.get(i).copied().unwrap_or(0.0);
        let at = |u: f64, v: f64| c + f.width_dir * u + f.thickness_dir * v;
        for j in 0..k {
            pos.push(at(h, -a + t * j as f64 / k as f64));
        }
        for j in 0..m {
            pos.push(at(h - 2.0 * h * j as f64 / m as f64, a));
        }
        for j in 0..k {
            pos.push(at(-h, a - t * j as f64 / k as f64));
        }
        for j in 0..m {
            pos.push(at(-h + 2.0 * h * j as f64 / m as f64, -a));
        }
    }
    let mut tris: Vec<[u32; 3]> = Vec::with_capacity(2 * ring * (sections.len() - 1) + 4 * m * k);
    let mut labels: Vec<u32> = Vec::with_capacity(tris.capacity());
    // Ring edge j lies on: [0, k) the +width side, [k, k+m) the +thickness face, [k+m, 2k+m) the
    // −width side, [2k+m, 2k+2m) the −thickness face.
    let ring_label = |j: usize| -> u32 {
        if j < k {
            2
        } else if j < k + m {
            0
        } else if j < 2 * k + m {
            3
        } else {
            1
        }
    };
    for s in 0..sections.len() - 1 {
        let (b0, b1) = (s * ring, (s + 1) * ring);
        for j in 0..ring {
            let jn = (j + 1) % ring;
            let (p, q, r, d) = (b0 + j, b0 + jn, b1 + jn, b1 + j);
            // Split along the shorter diagonal (p–r or q–d).
            if (pos[p] - pos[r]).norm_squared() <= (pos[q] - pos[d]).norm_squared() {
                tris.push([p as u32, q as u32, r as u32]);
                tris.push([p as u32, r as u32, d as u32]);
            } else {
                tris.push([p as u32, q as u32, d as u32]);
                tris.push([q as u32, r as u32, d as u32]);
            }
            labels.extend_from_slice(&[ring_label(j); 2]);
        }
    }
    for (end, &i) in [sections[0], *sections.last().unwrap_or(&0)].iter().enumerate() {
        let s = if end == 0 { 0 } else { sections.len() - 1 };
        let before = tris.len();
        cap(&mut pos, &mut tris, frames, half_widths, opts, i, s * ring, m, k, end == 1);
        labels.resize(labels.len() + tris.len() - before, 4 + end as u32);
    }
    let mut mesh = TriMesh::from_parts_trusted(pos, tris);
    if mesh.signed_volume() < 0.0 {
        let flipped: Vec<[u32; 3]> = mesh.triangles().iter().map(|&[a, b, c]| [a, c, b]).collect();
        mesh = TriMesh::from_parts_trusted(mesh.positions().to_vec(), flipped);
    }
    let names = FACE_LABELS.iter().map(|s| s.to_string()).collect();
    mesh.set_face_labels(Some(FaceLabels { names, per_triangle: labels }))
        .map_err(|e| err(format!("internal: face labels: {e}")))?;
    Ok(mesh)
}

/// Closes the ring starting at vertex `base` (section `i`) with a `m × k` grid; `last` selects the
/// orientation (normal along +tangent for the last section, −tangent for the first).
#[allow(clippy::too_many_arguments)]
fn cap(
    pos: &mut Vec<Point3>,
    tris: &mut Vec<[u32; 3]>,
    frames: &[Frame],
    half_widths: &[f64],
    opts: &SweepOptions,
    i: usize,
    base: usize,
    m: usize,
    k: usize,
    last: bool,
) {
    let f = &frames[i];
    let h = half_widths[i];
    let t = opts.thickness_mm;
    let a = 0.5 * t;
    let c = f.origin + f.thickness_dir * opts.offset_mm.get(i).copied().unwrap_or(0.0);
    // Grid (gi, gj): u = −h + 2h·gi/m along width_dir, v = −a + t·gj/k along thickness_dir.
    let mut id = vec![0u32; (m + 1) * (k + 1)];
    for gj in 0..=k {
        for gi in 0..=m {
            let r = if gj == 0 {
                Some(if gi == m { 0 } else { 2 * k + m + gi })
            } else if gi == m {
                Some(if gj == k { k } else { gj })
            } else if gj == k {
                Some(k + m - gi)
            } else if gi == 0 {
                Some(2 * k + m - gj)
            } else {
                None
            };
            id[gj * (m + 1) + gi] = match r {
                Some(r) => (base + r) as u32,
                None => {
                    let u = -h + 2.0 * h * gi as f64 / m as f64;
                    let v = -a + t * gj as f64 / k as f64;
                    pos.push(c + f.width_dir * u + f.thickness_dir * v);
                    (pos.len() - 1) as u32
                }
            };
        }
    }
    for gj in 0..k {
        for gi in 0..m {
            let p00 = id[gj * (m + 1) + gi];
            let p10 = id[gj * (m + 1) + gi + 1];
            let p11 = id[(gj + 1) * (m + 1) + gi + 1];
            let p01 = id[(gj + 1) * (m + 1) + gi];
            // (p00, p10, p11) turns counter-clockwise about width_dir × thickness_dir = tangent.
            if last {
                tris.push([p00, p10, p11]);
                tris.push([p00, p11, p01]);
            } else {
                tris.push([p00, p11, p10]);
                tris.push([p00, p01, p11]);
            }
        }
    }
}

fn err(problem: String) -> PlateError {
    PlateError::Geometry { stage: "sweep", problem }
}
