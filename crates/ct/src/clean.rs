//! Stage 4: the mandible paper's clean-up of the marching-cubes surface (§3.2), each step measured as
//! the paper measures it: facets, mean edge length, and the deviation from the raw surface (the
//! distance of every vertex of the step's result to the raw marching-cubes surface: maximum and
//! root mean square, through one BVH of the raw surface built once).
//!
//! 1. Decimate to 4.3 % of the facets (the paper's ratio) or a target count: Garland & Heckbert
//!    quadrics (`jawcad_mesh::decimate`).
//! 2. Curvature-adaptive remesh (Botsch & Kobbelt 2004 with `L = √(8ε/κ)`, `jawcad_mesh::remesh`):
//!    shorter edges where the surface bends, longer where it is flat.
//! 3. Close holes up to 0.5 mm across (Liepa 2003, `jawcad_mesh::holefill`). Marching cubes is
//!    closed, so this normally finds none; a hole left by a failed step would be reported here.
//! 4. Remove pieces of fewer than 3 triangles (`jawcad_mesh::components`).
//! 5. Smooth within 0.2 mm: Taubin λ|μ (`jawcad_mesh::smooth`) with every vertex held within 0.2 mm of
//!    where it was before smoothing (the paper's "tolerance of 0.2 mm"; the deviation from the raw
//!    surface reported after it includes the decimation's own).

use crate::CtError;
use jawcad_core::Progress;
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::components::components;
use jawcad_mesh::decimate::{decimate, DecimateOptions, DecimateTarget};
use jawcad_mesh::holefill::{fill_hole, loop_diameter, HoleFillOptions};
use jawcad_mesh::remesh::{remesh, EdgeLength, RemeshOptions};
use jawcad_mesh::smooth::{taubin_smooth_in_place, BoundaryPolicy, TaubinOptions};
use jawcad_mesh::topology::EdgeTopology;
use jawcad_mesh::TriMesh;
use rayon::prelude::*;

/// Options of [`clean_surface`]; `None` skips a step. Default: the paper's chain.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct CleanOptions {
    /// Decimation target (default: ratio 0.043).
    pub decimate: Option<DecimateTarget>,
    /// Curvature-adaptive remesh (default: edges 0.5–3 mm, chord deviation 0.05 mm, 3 rounds).
    pub remesh: Option<RemeshOptions>,
    /// Largest hole diameter closed (mm; default 0.5).
    pub max_hole_mm: Option<f64>,
    /// Pieces with fewer triangles are removed (default 3).
    pub min_piece_triangles: Option<usize>,
    /// Taubin smoothing with its displacement cap (default: 10 rounds, λ 0.5, μ −0.53, cap 0.2 mm).
    pub smooth: Option<TaubinOptions>,
}

impl Default for CleanOptions {
    fn default() -> Self {
        CleanOptions {
            decimate: Some(DecimateTarget::Ratio(0.043)),
            remesh: Some(RemeshOptions {
                edge_length: EdgeLength::Adaptive { min_mm: 0.5, max_mm: 3.0, max_deviation_mm: 0.05 },
                iterations: 3,
                boundary: BoundaryPolicy::Locked,
            }),
            max_hole_mm: Some(0.5),
            min_piece_triangles: Some(3),
            smooth: Some(TaubinOptions {
                iterations: 10,
                lambda: 0.5,
                mu: -0.53,
                max_displacement_mm: Some(0.2),
                boundary: BoundaryPolicy::Locked,
            }),
        }
    }
}

impl CleanOptions {
    /// No clean-up step.
    pub fn none() -> Self {
        CleanOptions {
            decimate: None,
            remesh: None,
            max_hole_mm: None,
            min_piece_triangles: None,
            smooth: None,
        }
    }
}

/// One step's effect.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StepReport {
    /// The step (`raw`, `decimate`, `remesh`, `holes`, `pieces`, `smooth`).
    pub step: String,
    /// Facets after the step.
    pub triangles: usize,
    /// Vertices after the step.
    pub vertices: usize,
    /// Mean length of the unique edges (mm).
    pub mean_edge_mm: f64,
    /// Largest distance of a vertex to the raw surface (mm).
    pub max_deviation_mm: f64,
    /// Root mean square of those distances (mm).
    pub rmse_mm: f64,
    /// Enclosed volume (mm³).
    pub volume_mm3: f64,
    /// What the step counted (holes filled, pieces removed, collapses, ...).
    pub detail: serde_json::Value,
}

/// What [`clean_surface`] did: one entry per step, the raw surface first.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CleanReport {
    /// The steps in order.
    pub steps: Vec<StepReport>,
}

/// Mean length of the unique edges of `m` (mm; 0 for an empty mesh).
pub fn mean_edge_mm(m: &TriMesh) -> f64 {
    let topo = EdgeTopology::new(m);
    let e = topo.edges();
    if e.is_empty() {
        return 0.0;
    }
    let p = m.positions();
    let sum: f64 = e.par_iter().map(|[a, b]| (p[*a as usize] - p[*b as usize]).norm()).sum();
    sum / e.len() as f64
}

/// Distances of the vertices of `m` to the surface in `bvh`: (max, rmse).
fn deviation(bvh: &Bvh, m: &TriMesh) -> (f64, f64) {
    let hits = bvh.closest_points(m.positions());
    let d2: Vec<f64> = hits.iter().map(|h| h.map_or(0.0, |h| h.distance_squared)).collect();
    let max = d2.iter().copied().fold(0.0, f64::max).sqrt();
    let rmse = if d2.is_empty() { 0.0 } else { (d2.iter().sum::<f64>() / d2.len() as f64).sqrt() };
    (max, rmse)
}

fn step(name: &str, m: &TriMesh, bvh: &Bvh, detail: serde_json::Value) -> StepReport {
    let (max, rmse) = deviation(bvh, m);
    StepReport {
        step: name.into(),
        triangles: m.n_triangles(),
        vertices: m.n_vertices(),
        mean_edge_mm: mean_edge_mm(m),
        max_deviation_mm: max,
        rmse_mm: rmse,
        volume_mm3: m.signed_volume(),
        detail,
    }
}

/// Closes the holes of `m` whose diameter is at most `max_mm`; returns (filled, left open).
pub fn close_small_holes(m: &mut TriMesh, max_mm: f64) -> Result<(usize, usize), CtError> {
    let loops = EdgeTopology::new(m).boundary_loops(m);
    let (mut filled, mut open) = (0, 0);
    for l in &loops.loops {
        if loop_diameter(m.positions(), l) <= max_mm {
            fill_hole(m, l, &HoleFillOptions::default())?;
            filled += 1;
        } else {
            open += 1;
        }
    }
    Ok((filled, open))
}

/// Removes the connected pieces of `m` with fewer than `min` triangles; returns the pieces removed.
pub fn remove_small_pieces(m: &mut TriMesh, min: usize) -> usize {
    let c = components(m);
    let small: Vec<bool> = c.triangle_counts.iter().map(|&n| n < min).collect();
    let removed = small.iter().filter(|&&s| s).count();
    if removed > 0 {
        let keep: Vec<bool> =
            c.per_triangle.iter().map(|&l| small.get(l as usize).is_some_and(|&s| !s)).collect();
        m.retain_triangles(&keep);
        m.remove_unreferenced_vertices();
    }
    removed
}

/// Runs the clean-up chain on the raw marching-cubes surface `raw`.
pub fn clean_surface(
    raw: &TriMesh,
    opts: &CleanOptions,
    progress: &dyn Progress,
) -> Result<(TriMesh, CleanReport), CtError> {
    if raw.is_empty() {
        return Err(CtError::Empty { stage: "clean-up", what: "the surface has no triangle".into() });
    }
    let n_steps = 1 + [
        opts.decimate.is_some(),
        opts.remesh.is_some(),
        opts.max_hole_mm.is_some(),
        opts.min_piece_triangles.is_some(),
        opts.smooth.is_some(),
    ]
    .iter()
    .filter(|&&b| b)
    .count();
    progress.stage("clean-up", n_steps as u64);
    let bvh = Bvh::build(raw);
    let mut steps = vec![step("raw", raw, &bvh, serde_json::Value::Null)];
    progress.advance(1);
    let mut m = raw.clone();
    if let Some(target) = opts.decimate {
        let (d, r) = decimate(&m, &DecimateOptions { target, ..DecimateOptions::to_ratio(0.5) })?;
        m = d;
        steps.push(step("decimate", &m, &bvh, serde_json::to_value(&r).unwrap_or_default()));
        progress.advance(1);
    }
    if let Some(ro) = &opts.remesh {
        let (d, r) = remesh(&m, ro)?;
        m = d;
        steps.push(step("remesh", &m, &bvh, serde_json::to_value(&r).unwrap_or_default()));
        progress.advance(1);
    }
    if let Some(h) = opts.max_hole_mm {
        let (filled, open) = close_small_holes(&mut m, h)?;
        steps.push(step(
            "holes",
            &m,
            &bvh,
            serde_json::json!({ "filled": filled, "left_open": open, "max_hole_mm": h }),
        ));
        progress.advance(1);
    }
    if let Some(min) = opts.min_piece_triangles {
        let removed = remove_small_pieces(&mut m, min);
        steps.push(step("pieces", &m, &bvh, serde_json::json!({ "removed": removed, "min_triangles": min })));
        progress.advance(1);
    }
    if let Some(s) = &opts.smooth {
        let r = taubin_smooth_in_place(&mut m, s)?;
        steps.push(step("smooth", &m, &bvh, serde_json::to_value(&r).unwrap_or_default()));
        progress.advance(1);
    }
    progress.finish();
    Ok((m, CleanReport { steps }))
}
