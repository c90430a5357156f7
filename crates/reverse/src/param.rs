//! Parametrisation of quad regions onto the unit square.
//!
//! Method: for every quad of a [`QuadLayout`], its corners go to `(0,0), (1,0), (1,1), (0,1)`, its
//! boundary vertices to the point of their side at the normalised arc length along their layout
//! edge's path (in the edge's own direction; [`crate::network::side_uv`]), so that the two quads of
//! an edge agree on every boundary vertex to the last bit of the arc-length parameter, and its
//! interior vertices to the discrete harmonic map with cotangent weights clipped positive (Eck et
//! al. 1995 §3.3; Floater 2003 for why positive weights make the map one-to-one onto the convex
//! square when no interior edge joins two points of one side, which [`crate::layout::quad_layout`]
//! guarantees). One sparse Cholesky solve per quad; quads run in parallel (rayon) and each solve is
//! sequential, so the result does not depend on the thread count.
//!
//! Each quad's entries are sorted by mesh vertex (so they can be binary-searched).
//!
//! Each region is checked before it is mapped: a topological disk (Euler characteristic 1) whose
//! boundary is exactly the concatenation of its four side paths; after mapping, every triangle must
//! have positive area in the square (no flip), else the quad's error is returned.

use crate::layout::harmonic::{harmonic_map, orient2};
use crate::network::{corner_uv, side_uv, QuadLayout, QuadParam};
use crate::ReverseError;
use jawcad_core::Point3;
use rayon::prelude::*;
use std::collections::HashMap;

/// Maps every quad region of `layout` onto the unit square (see the module documentation).
///
/// Errors: [`ReverseError::Parametrisation`] naming the quad whose region is not a disk bounded by
/// its sides, or whose map flips a triangle; [`ReverseError::Layout`] for indices out of range.
pub fn parametrize(layout: &QuadLayout) -> Result<QuadParam, ReverseError> {
    let mesh = &layout.mesh;
    let nq = layout.quads.len();
    if layout.face_quad.len() != mesh.n_triangles() {
        return Err(ReverseError::Layout(format!(
            "face_quad has {} entries for {} triangles",
            layout.face_quad.len(),
            mesh.n_triangles()
        )));
    }
    let mut start = vec![0usize; nq + 1];
    for (t, &q) in layout.face_quad.iter().enumerate() {
        if q as usize >= nq {
            return Err(ReverseError::Layout(format!("triangle {t} is in quad {q} of {nq}")));
        }
        start[q as usize + 1] += 1;
    }
    for q in &layout.quads {
        for &(e, _) in &q.sides {
            if e as usize >= layout.edges.len() {
                return Err(ReverseError::Layout(format!(
                    "a quad side is edge {e} of {}",
                    layout.edges.len()
                )));
            }
        }
        for &c in &q.corners {
            if c as usize >= layout.corners.len() {
                return Err(ReverseError::Layout(format!(
                    "a quad corner is vertex {c} of {}",
                    layout.corners.len()
                )));
            }
        }
    }
    let nv = mesh.n_vertices();
    if let Some(c) = layout.corners.iter().find(|&&c| c as usize >= nv) {
        return Err(ReverseError::Layout(format!("layout vertex at mesh vertex {c} of {nv}")));
    }
    for (i, e) in layout.edges.iter().enumerate() {
        if let Some(v) = e.path.iter().find(|&&v| v as usize >= nv) {
            return Err(ReverseError::Layout(format!("edge {i} passes mesh vertex {v} of {nv}")));
        }
    }
    for i in 0..nq {
        start[i + 1] += start[i];
    }
    let mut by_quad = vec![0u32; layout.face_quad.len()];
    let mut fill = start.clone();
    for (t, &q) in layout.face_quad.iter().enumerate() {
        by_quad[fill[q as usize]] = t as u32;
        fill[q as usize] += 1;
    }
    type QuadResult = Result<Vec<(u32, [f64; 2])>, ReverseError>;
    let quads: Vec<QuadResult> = (0..nq)
        .into_par_iter()
        .map(|q| {
            map_quad(layout, q, &by_quad[start[q]..start[q + 1]])
                .map_err(|what| ReverseError::Parametrisation { patch: q, what })
        })
        .collect();
    Ok(QuadParam { quads: quads.into_iter().collect::<Result<_, _>>()? })
}

/// Normalised arc-length parameters of a path's vertices: exactly 0 at the start and 1 at the end.
pub(crate) fn arc_params(pos: &[Point3], path: &[u32]) -> Vec<f64> {
    let mut cum = Vec::with_capacity(path.len());
    let mut s = 0.0;
    cum.push(0.0);
    for w in path.windows(2) {
        s += (pos[w[1] as usize] - pos[w[0] as usize]).norm();
        cum.push(s);
    }
    if s > 0.0 {
        for c in &mut cum {
            *c /= s;
        }
    }
    if let Some(l) = cum.last_mut() {
        *l = 1.0;
    }
    cum
}

fn map_quad(layout: &QuadLayout, q: usize, tris_q: &[u32]) -> Result<Vec<(u32, [f64; 2])>, String> {
    let mesh = &layout.mesh;
    let pos = mesh.positions();
    let quad = &layout.quads[q];
    if tris_q.is_empty() {
        return Err("the quad has no triangles".into());
    }
    // Boundary loop from the sides, with its parameters.
    let mut bverts: Vec<u32> = Vec::new();
    let mut buv: Vec<[f64; 2]> = Vec::new();
    for (k, &(e, rev)) in quad.sides.iter().enumerate() {
        let path = &layout.edges[e as usize].path;
        if path.len() < 2 {
            return Err(format!("side {k} (edge {e}) has fewer than two vertices"));
        }
        let t = arc_params(pos, path);
        let order: Vec<usize> = if rev { (0..path.len()).rev().collect() } else { (0..path.len()).collect() };
        let (first, last) = (path[order[0]], path[*order.last().unwrap_or(&0)]);
        let (ca, cb) =
            (layout.corners[quad.corners[k] as usize], layout.corners[quad.corners[(k + 1) % 4] as usize]);
        if first != ca || last != cb {
            return Err(format!(
                "side {k} (edge {e}) does not run from corner {k} to corner {}",
                (k + 1) % 4
            ));
        }
        for (n, &i) in order.iter().enumerate().take(path.len() - 1) {
            bverts.push(path[i]);
            buv.push(if n == 0 { corner_uv(k) } else { side_uv(k, rev, t[i]) });
        }
    }
    let nb = bverts.len();
    let mut lid: HashMap<u32, u32> = HashMap::with_capacity(nb + tris_q.len());
    for (i, &v) in bverts.iter().enumerate() {
        if lid.insert(v, i as u32).is_some() {
            return Err(format!("the boundary passes vertex {v} twice"));
        }
    }
    let mut gl: Vec<u32> = bverts.clone();
    let mut ltris: Vec<[u32; 3]> = Vec::with_capacity(tris_q.len());
    for &t in tris_q {
        let tr = mesh.triangles()[t as usize];
        ltris.push(tr.map(|v| {
            *lid.entry(v).or_insert_with(|| {
                gl.push(v);
                (gl.len() - 1) as u32
            })
        }));
    }
    // The region's boundary half-edges must be exactly the loop's, and the region a disk.
    let mut he: Vec<(u32, u32)> =
        ltris.iter().flat_map(|t| (0..3).map(move |i| (t[i], t[(i + 1) % 3]))).collect();
    he.sort_unstable();
    if he.windows(2).any(|w| w[0] == w[1]) {
        return Err("two triangles of the region run along one edge the same way".into());
    }
    let mut open: Vec<(u32, u32)> =
        he.iter().copied().filter(|&(a, b)| he.binary_search(&(b, a)).is_err()).collect();
    let mut lp: Vec<(u32, u32)> = (0..nb as u32).map(|i| (i, (i + 1) % nb as u32)).collect();
    open.sort_unstable();
    lp.sort_unstable();
    if open != lp {
        return Err(format!(
            "the region's boundary ({} edges) is not the concatenation of its four sides ({} edges)",
            open.len(),
            nb
        ));
    }
    let n_edges = (he.len() + open.len()) / 2;
    let chi = gl.len() as i64 - n_edges as i64 + ltris.len() as i64;
    if chi != 1 {
        return Err(format!("the region is not a disk (Euler characteristic {chi})"));
    }
    let lpos: Vec<Point3> = gl.iter().map(|&v| pos[v as usize]).collect();
    let mut fixed: Vec<Option<[f64; 2]>> = vec![None; gl.len()];
    for (i, uv) in buv.iter().enumerate() {
        fixed[i] = Some(*uv);
    }
    let uv = harmonic_map(&lpos, &ltris, &fixed)?;
    for (i, t) in ltris.iter().enumerate() {
        let a = orient2(uv[t[0] as usize], uv[t[1] as usize], uv[t[2] as usize]);
        if a.is_nan() || a <= 0.0 {
            return Err(format!("triangle {} flips in the unit square (twice its area {a:e})", tris_q[i]));
        }
    }
    let mut out: Vec<(u32, [f64; 2])> = gl.iter().copied().zip(uv).collect();
    out.sort_unstable_by_key(|x| x.0);
    Ok(out)
}
