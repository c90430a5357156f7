//! Mesh-to-mesh distance: for sample points of one mesh, the distance to the closest point of the
//! other (a one-sided Hausdorff-type measure, as in Cignoni, Rocchini & Scopigno, "Metro: measuring
//! error on simplified surfaces", *Computer Graphics Forum* 17(2), 1998), in both directions, with
//! statistics (max, mean, RMSE, percentiles) and per-vertex values for colour maps.
//!
//! Signs come from the generalised winding number of the other mesh ([`crate::winding`]): negative
//! inside it, so open scans get sensible signs too. Percentiles interpolate linearly between order
//! statistics (the default of NumPy's `percentile`). All distances are in mm, in the common frame of
//! the two meshes.

use crate::bvh::Bvh;
use crate::winding::{WindingNumber, WindingOptions};
use crate::{MeshError, TriMesh};
use jawcad_core::Point3;
use rayon::prelude::*;

/// Which points of a mesh are measured.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum Sampling {
    /// The vertices only.
    Vertices,
    /// The vertices plus points inside each triangle on a barycentric lattice whose spacing is at most
    /// `spacing_mm` along the triangle's longest edge (at least the centroid of every triangle).
    VerticesAndFaces {
        /// Largest lattice spacing (mm).
        spacing_mm: f64,
    },
}

/// Whether distances carry a sign.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum SignMode {
    /// Distances are all ≥ 0.
    Unsigned,
    /// Negative where the point is inside the other mesh (winding number above ½).
    WindingNumber,
}

/// Which directions are measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum Directions {
    /// Points of A against the surface of B only.
    AToB,
    /// Both A → B and B → A.
    Both,
}

/// Options of [`mesh_distance`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DistanceOptions {
    /// The measured points.
    pub sampling: Sampling,
    /// Signed or unsigned.
    pub sign: SignMode,
    /// One or both directions.
    pub directions: Directions,
}

impl Default for DistanceOptions {
    /// Vertices, signed by winding number, both directions.
    fn default() -> Self {
        DistanceOptions {
            sampling: Sampling::Vertices,
            sign: SignMode::WindingNumber,
            directions: Directions::Both,
        }
    }
}

/// Signed statistics of one direction (mm).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SignedStats {
    /// Mean signed distance.
    pub mean: f64,
    /// Most negative (deepest inside).
    pub min: f64,
    /// Most positive.
    pub max: f64,
    /// Fraction of samples inside the other mesh.
    pub fraction_inside: f64,
}

/// Statistics of one direction, over the unsigned distances of its samples (mm).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct DirectionStats {
    /// Number of sample points.
    pub n_samples: usize,
    /// Largest distance (the one-sided Hausdorff distance of the samples).
    pub max: f64,
    /// Mean distance.
    pub mean: f64,
    /// Root mean square distance.
    pub rmse: f64,
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 95th percentile.
    pub p95: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Signed statistics, when signs were asked for.
    pub signed: Option<SignedStats>,
}

/// The report of [`mesh_distance`].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DistanceReport {
    /// The options used.
    pub options: DistanceOptions,
    /// Samples of A against the surface of B.
    pub a_to_b: DirectionStats,
    /// Samples of B against the surface of A (when both directions were measured).
    pub b_to_a: Option<DirectionStats>,
    /// Symmetric Hausdorff distance of the samples: the larger of the two maxima (A → B alone when
    /// one direction was measured).
    pub hausdorff: f64,
}

/// The result of [`mesh_distance`]: the report and the per-vertex distances (signed when asked for),
/// ready to be written as PLY vertex quality.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DistanceResult {
    /// Statistics.
    pub report: DistanceReport,
    /// Distance of every vertex of A to B (mm).
    pub a_vertex: Vec<f64>,
    /// Distance of every vertex of B to A (mm), when both directions were measured.
    pub b_vertex: Option<Vec<f64>>,
}

/// Measures the distance between meshes `a` and `b` (same frame, mm).
///
/// Errors: a mesh without triangles (nothing to measure against), or a non-positive or non-finite
/// face-sampling spacing.
pub fn mesh_distance(a: &TriMesh, b: &TriMesh, opts: &DistanceOptions) -> Result<DistanceResult, MeshError> {
    if let Sampling::VerticesAndFaces { spacing_mm } = opts.sampling {
        if !(spacing_mm.is_finite() && spacing_mm > 0.0) {
            return Err(MeshError::Unsupported(format!(
                "mesh distance: face-sampling spacing must be a positive number of mm, got {spacing_mm}"
            )));
        }
    }
    for (name, m) in [("A", a), ("B", b)] {
        if m.is_empty() {
            return Err(MeshError::Unsupported(format!("mesh distance: mesh {name} has no triangles")));
        }
    }
    let (a_to_b, a_vertex) = one_direction(a, b, opts);
    let (b_to_a, b_vertex) = match opts.directions {
        Directions::AToB => (None, None),
        Directions::Both => {
            let (s, v) = one_direction(b, a, opts);
            (Some(s), Some(v))
        }
    };
    let hausdorff = b_to_a.map_or(a_to_b.max, |s| s.max.max(a_to_b.max));
    Ok(DistanceResult {
        report: DistanceReport { options: opts.clone(), a_to_b, b_to_a, hausdorff },
        a_vertex,
        b_vertex,
    })
}

/// Sample points of `m`: its vertices first, then face samples.
fn sample_points(m: &TriMesh, sampling: Sampling) -> Vec<Point3> {
    let mut pts = m.positions().to_vec();
    if let Sampling::VerticesAndFaces { spacing_mm } = sampling {
        for t in 0..m.n_triangles() {
            let [a, b, c] = m.triangle(t);
            let l = (b - a).norm().max((c - b).norm()).max((a - c).norm());
            let k = (l / spacing_mm).ceil().clamp(1.0, 1e4) as usize;
            if k < 3 {
                pts.push(Point3::from((a.coords + b.coords + c.coords) / 3.0));
                continue;
            }
            let kf = k as f64;
            for i in 1..k - 1 {
                for j in 1..k - i {
                    let (u, v) = (i as f64 / kf, j as f64 / kf);
                    pts.push(a + (b - a) * u + (c - a) * v);
                }
            }
        }
    }
    pts
}

/// Distances of the samples of `from` to the surface of `to`; returns the statistics and the values
/// at `from`'s vertices.
fn one_direction(from: &TriMesh, to: &TriMesh, opts: &DistanceOptions) -> (DirectionStats, Vec<f64>) {
    let pts = sample_points(from, opts.sampling);
    let bvh = Bvh::build(to);
    let hits = bvh.closest_points(&pts);
    let unsigned: Vec<f64> =
        hits.iter().map(|h| h.map_or(f64::INFINITY, |h| h.distance_squared.sqrt())).collect();
    let signed: Option<Vec<f64>> = match opts.sign {
        SignMode::Unsigned => None,
        SignMode::WindingNumber => {
            let wn = WindingNumber::from_bvh(bvh, &WindingOptions::default());
            Some(
                pts.par_iter()
                    .zip(unsigned.par_iter())
                    .map(|(p, &d)| if wn.is_inside(p) { -d } else { d })
                    .collect(),
            )
        }
    };
    let stats = statistics(&unsigned, signed.as_deref());
    let nv = from.n_vertices();
    let per_vertex = match &signed {
        Some(s) => s[..nv].to_vec(),
        None => unsigned[..nv].to_vec(),
    };
    (stats, per_vertex)
}

/// Linear-interpolation percentile of sorted data (NumPy's default): position `q/100 · (n−1)`.
fn percentile(sorted: &[f64], q: f64) -> f64 {
    let n = sorted.len();
    if n == 0 {
        return f64::NAN;
    }
    let pos = q / 100.0 * (n - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = (lo + 1).min(n - 1);
    let f = pos - lo as f64;
    sorted[lo] + (sorted[hi] - sorted[lo]) * f
}

fn statistics(unsigned: &[f64], signed: Option<&[f64]>) -> DirectionStats {
    let n = unsigned.len();
    let mut sorted = unsigned.to_vec();
    sorted.par_sort_unstable_by(f64::total_cmp);
    // Sums in index order: deterministic whatever the thread count.
    let sum: f64 = unsigned.iter().sum();
    let sum2: f64 = unsigned.iter().map(|d| d * d).sum();
    let nf = n.max(1) as f64;
    let signed = signed.map(|s| SignedStats {
        mean: s.iter().sum::<f64>() / nf,
        min: s.iter().copied().fold(f64::INFINITY, f64::min),
        max: s.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        fraction_inside: s.iter().filter(|&&d| d < 0.0).count() as f64 / nf,
    });
    DirectionStats {
        n_samples: n,
        max: sorted.last().copied().unwrap_or(0.0),
        mean: sum / nf,
        rmse: (sum2 / nf).sqrt(),
        p50: percentile(&sorted, 50.0),
        p90: percentile(&sorted, 90.0),
        p95: percentile(&sorted, 95.0),
        p99: percentile(&sorted, 99.0),
        signed,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_matches_numpy_linear() {
        // numpy.percentile([1, 2, 3, 4], [50, 90]) == [2.5, 3.7]
        let s = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(percentile(&s, 50.0), 2.5);
        assert!((percentile(&s, 90.0) - 3.7).abs() < 1e-15);
        assert_eq!(percentile(&s, 100.0), 4.0);
    }
}
