//! Before/after overlay of two models of one arch (the plaster paper, §4, Fig. 7(d)): the signed
//! distance of every vertex of the *after* model to the *before* model's surface, as a deviation map
//! with statistics.
//!
//! Method: closest points by BVH and signs by the generalised winding number of the before model
//! (negative inside it, so open scans get sensible signs too), both from
//! [`jawcad_mesh::distance::mesh_distance`]; percentiles interpolate linearly between order
//! statistics (NumPy's default). The two models must already be in one frame (merge or register
//! them first); distances are in mm.

use crate::DentalError;
use jawcad_mesh::distance::{mesh_distance, Directions, DistanceOptions, Sampling, SignMode};
use jawcad_mesh::TriMesh;
use serde::Serialize;

/// Options of [`overlay`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OverlayOptions {
    /// Deviations within ± this count as unchanged (mm).
    pub tolerance_mm: f64,
}

impl Default for OverlayOptions {
    /// ± 0.1 mm.
    fn default() -> Self {
        OverlayOptions { tolerance_mm: 0.1 }
    }
}

/// Statistics of the deviation map (mm; positive: the after model lies outside the before model).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OverlayReport {
    /// Vertices of the after model measured.
    pub n_vertices: usize,
    /// Mean signed deviation.
    pub mean_mm: f64,
    /// Root mean square deviation.
    pub rms_mm: f64,
    /// Mean absolute deviation.
    pub mean_abs_mm: f64,
    /// Most negative deviation.
    pub min_mm: f64,
    /// Most positive deviation.
    pub max_mm: f64,
    /// 5th, 50th and 95th percentiles of the signed deviation.
    pub p05_mm: f64,
    /// Median signed deviation.
    pub p50_mm: f64,
    /// 95th percentile of the signed deviation.
    pub p95_mm: f64,
    /// The tolerance used.
    pub tolerance_mm: f64,
    /// Fraction of vertices within ± tolerance.
    pub fraction_within: f64,
    /// Fraction above + tolerance (grown).
    pub fraction_above: f64,
    /// Fraction below − tolerance (shrunk).
    pub fraction_below: f64,
}

/// The deviation map of `after` against `before`: a copy of `after` with the signed deviation of
/// each vertex as its vertex quality (mm), and the statistics.
///
/// Errors: an empty mesh, or a non-finite or negative tolerance.
pub fn overlay(
    before: &TriMesh,
    after: &TriMesh,
    opts: &OverlayOptions,
) -> Result<(TriMesh, OverlayReport), DentalError> {
    if !(opts.tolerance_mm.is_finite() && opts.tolerance_mm >= 0.0) {
        return Err(DentalError::BadOption {
            name: "OverlayOptions::tolerance_mm",
            value: opts.tolerance_mm,
            reason: "must be finite and ≥ 0".into(),
        });
    }
    for (m, what) in [(before, "before model"), (after, "after model")] {
        if m.n_triangles() == 0 {
            return Err(DentalError::BadInput { what: what.into(), reason: "has no triangles".into() });
        }
    }
    let d = mesh_distance(
        after,
        before,
        &DistanceOptions {
            sampling: Sampling::Vertices,
            sign: SignMode::WindingNumber,
            directions: Directions::AToB,
        },
    )?;
    let v = d.a_vertex;
    let n = v.len();
    let mut sorted = v.clone();
    sorted.sort_by(f64::total_cmp);
    let pct = |q: f64| {
        let x = q * (n - 1) as f64;
        let (i, f) = (x.floor() as usize, x - x.floor());
        if i + 1 < n {
            sorted[i] * (1.0 - f) + sorted[i + 1] * f
        } else {
            sorted[n - 1]
        }
    };
    let tol = opts.tolerance_mm;
    let nf = n as f64;
    let report = OverlayReport {
        n_vertices: n,
        mean_mm: v.iter().sum::<f64>() / nf,
        rms_mm: (v.iter().map(|x| x * x).sum::<f64>() / nf).sqrt(),
        mean_abs_mm: v.iter().map(|x| x.abs()).sum::<f64>() / nf,
        min_mm: sorted[0],
        max_mm: sorted[n - 1],
        p05_mm: pct(0.05),
        p50_mm: pct(0.5),
        p95_mm: pct(0.95),
        tolerance_mm: tol,
        fraction_within: v.iter().filter(|x| x.abs() <= tol).count() as f64 / nf,
        fraction_above: v.iter().filter(|&&x| x > tol).count() as f64 / nf,
        fraction_below: v.iter().filter(|&&x| x < -tol).count() as f64 / nf,
    };
    let mut map = after.clone();
    map.set_vertex_quality(Some(v))?;
    Ok((map, report))
}
