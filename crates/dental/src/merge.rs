//! Merging two overlapping partial scans of one arch (the plaster paper, §3.1: "the ICP algorithm
//! is used to find a set of matching points on the overlap of the two 3D patches for data
//! integration").
//!
//! Method. The moving scan's vertices are registered onto the fixed scan by the trimmed,
//! point-to-plane, multi-start ICP of [`crate::icp`] (Besl & McKay 1992; Chen & Medioni 1992;
//! Chetverikov et al. 2002). The fit is then **judged by its overlap, not only its RMSE**: ICP can
//! lock onto the wrong part of an arch and still report a near-perfect fit of the few points it
//! kept, so a fit whose overlap is below `min_overlap` is refused whatever its RMSE. Conversely a
//! loose fit (the moving scan laid across the fixed one within the correspondence distance, as a
//! principal-axis start of two mirror-like half arches does) can show a large overlap: a fit whose
//! trimmed RMSE exceeds `max_rmse_mm` is refused too.
//!
//! **Overlap** (both measured at the final pose, with the ICP's `max_distance_mm`):
//! - `overlap_moving`: the fraction of the moving scan's vertices that have a fixed-scan vertex
//!   within the distance (the ICP's own overlap fraction); this is what `min_overlap` tests;
//! - `overlap_fixed`: the fraction of the fixed scan's vertices that have a (moved) moving-scan
//!   vertex within the distance.
//!
//! **Merged mesh** (only for an accepted fit): the moving scan moved by the transform, less its
//! triangles whose three corners all lie within `redundant_distance_mm` of the fixed scan's surface
//! (they duplicate it), appended to the fixed scan (its vertices first, unchanged); unused vertices
//! are removed. The two sheets are not stitched: along the seam the kept moving triangles overlap
//! the fixed scan's edge by up to a triangle, which a later remesh or a watertight reconstruction
//! resolves.
//!
//! Frames: the transform maps the moving scan's coordinates into the fixed scan's (mm); the merged
//! mesh is in the fixed scan's frame.

use crate::icp::{icp, IcpOptions, IcpStarts, IcpTarget, StartScore};
use crate::nn::PointTree;
use crate::DentalError;
use jawcad_core::{Isometry3, Point3};
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::TriMesh;
use rayon::prelude::*;
use serde::Serialize;

/// Options of [`merge_scans`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MergeOptions {
    /// The registration (default: 2 mm correspondences, 90 % trimming, convergence, the standard
    /// multi-start set). Its `min_overlap` is replaced by [`Self::min_overlap`].
    pub icp: IcpOptions,
    /// Initial pose of the moving scan (moving → fixed). Default: identity.
    pub init: Isometry3,
    /// Least `overlap_moving` for the fit to be accepted, in [0, 1]. Default 0.2.
    pub min_overlap: f64,
    /// Largest trimmed point-to-plane RMSE of an accepted fit (mm). Default 0.1 (scans of one cast
    /// agree to a few hundredths of a millimetre).
    pub max_rmse_mm: f64,
    /// Moving-scan triangles with all corners this close to the fixed scan are dropped from the
    /// merged mesh (mm). Default 0.15.
    pub redundant_distance_mm: f64,
}

impl Default for MergeOptions {
    fn default() -> Self {
        MergeOptions {
            icp: IcpOptions { starts: IcpStarts::standard(), ..IcpOptions::default() },
            init: Isometry3::identity(),
            min_overlap: 0.2,
            max_rmse_mm: 0.1,
            redundant_distance_mm: 0.15,
        }
    }
}

/// Whether the fit is used.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "verdict", rename_all = "snake_case")]
pub enum Verdict {
    /// The overlap reaches `min_overlap`; the merged mesh is built.
    Accepted,
    /// The fit is not trusted; no merged mesh.
    Refused {
        /// Why (the overlap found and the least accepted, with the RMSE that does not count).
        reason: String,
    },
}

/// The report of a merge (JSON for the CLI).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MergeReport {
    /// Moving → fixed.
    pub transform: Isometry3,
    /// The same as a row-major 4×4 matrix.
    pub transform_matrix: [[f64; 4]; 4],
    /// Trimmed point-to-plane RMSE at the final pose (mm).
    pub rmse_mm: f64,
    /// Trimmed point-to-point RMSE (to the nearest fixed vertex) at the final pose (mm).
    pub rmse_point_mm: f64,
    /// Fraction of the moving scan's vertices with a fixed vertex within the ICP distance.
    pub overlap_moving: f64,
    /// Fraction of the fixed scan's vertices with a moving vertex within the ICP distance.
    pub overlap_fixed: f64,
    /// The ICP correspondence distance the overlaps use (mm).
    pub max_distance_mm: f64,
    /// The least `overlap_moving` accepted.
    pub min_overlap: f64,
    /// The largest RMSE accepted (mm).
    pub max_rmse_mm: f64,
    /// Accepted or refused.
    pub verdict: Verdict,
    /// ICP updates of the final run.
    pub iterations: usize,
    /// Whether ICP converged.
    pub converged: bool,
    /// The starts tried and how each did.
    pub starts: Vec<StartScore>,
    /// The start that won.
    pub start_index: usize,
    /// Moving-scan triangles dropped as redundant with the fixed scan (0 when refused).
    pub dropped_triangles: usize,
    /// Moving-scan triangles kept in the merged mesh (0 when refused).
    pub kept_triangles: usize,
}

/// The result of [`merge_scans`].
#[derive(Clone, Debug)]
pub struct MergeResult {
    /// The report.
    pub report: MergeReport,
    /// The merged mesh (fixed-scan frame); `None` when the fit is refused.
    pub merged: Option<TriMesh>,
}

/// Registers `moving` onto `fixed` and merges them (see the module documentation).
pub fn merge_scans(
    fixed: &TriMesh,
    moving: &TriMesh,
    opts: &MergeOptions,
) -> Result<MergeResult, DentalError> {
    if !(0.0..=1.0).contains(&opts.min_overlap) {
        return Err(DentalError::BadOption {
            name: "MergeOptions::min_overlap",
            value: opts.min_overlap,
            reason: "in [0, 1]".into(),
        });
    }
    if opts.max_rmse_mm.is_nan() || opts.max_rmse_mm <= 0.0 {
        return Err(DentalError::BadOption {
            name: "MergeOptions::max_rmse_mm",
            value: opts.max_rmse_mm,
            reason: "a positive distance (mm)".into(),
        });
    }
    if !(opts.redundant_distance_mm >= 0.0 && opts.redundant_distance_mm.is_finite()) {
        return Err(DentalError::BadOption {
            name: "MergeOptions::redundant_distance_mm",
            value: opts.redundant_distance_mm,
            reason: "a non-negative, finite distance (mm)".into(),
        });
    }
    let target = IcpTarget::new(fixed).map_err(|e| rename(e, "fixed scan"))?;
    let icp_opts = IcpOptions { min_overlap: opts.min_overlap, ..opts.icp.clone() };
    let r = icp(&target, moving.positions(), &opts.init, &icp_opts).map_err(|e| rename(e, "moving scan"))?;
    let dmax2 = icp_opts.max_distance_mm * icp_opts.max_distance_mm;
    let moved: Vec<Point3> = moving.positions().iter().map(|p| r.transform * p).collect();
    let moved_tree = PointTree::new(&moved);
    let fixed_hits = fixed
        .positions()
        .par_chunks(1024)
        .map(|c| c.iter().filter(|p| moved_tree.nearest_within(p, dmax2).is_some()).count())
        .collect::<Vec<_>>()
        .iter()
        .sum::<usize>();
    let overlap_fixed = fixed_hits as f64 / fixed.n_vertices().max(1) as f64;
    // The best overlap among the starts whose coarse fit was tight: what a refusal should name.
    let tight_overlap = r
        .starts
        .iter()
        .filter(|s| s.rmse_mm <= opts.max_rmse_mm)
        .map(|s| s.overlap_fraction)
        .fold(f64::NAN, f64::max);
    let verdict = if r.overlap_fraction < opts.min_overlap {
        Verdict::Refused {
            reason: format!(
                "overlap {:.3} of the moving scan is below the least accepted {:.3} (RMSE {:.4} mm does not count: a fit of a small overlap can be a wrong lock)",
                r.overlap_fraction, opts.min_overlap, r.rmse_mm
            ),
        }
    } else if r.rmse_mm > opts.max_rmse_mm {
        let tight = if tight_overlap.is_nan() {
            "no start fitted tightly".to_string()
        } else {
            format!("the tight fits among the starts overlap at most {tight_overlap:.3}")
        };
        Verdict::Refused {
            reason: format!(
                "the best fit with overlap ≥ {:.3} has RMSE {:.4} mm, above the largest accepted {:.4} mm (a loose fit across the scan); {tight}",
                opts.min_overlap, r.rmse_mm, opts.max_rmse_mm
            ),
        }
    } else {
        Verdict::Accepted
    };
    let (merged, dropped, kept) = if verdict == Verdict::Accepted {
        let (m, d, k) = build_merged(fixed, moving, &r.transform, opts.redundant_distance_mm);
        (Some(m), d, k)
    } else {
        (None, 0, 0)
    };
    let report = MergeReport {
        transform: r.transform,
        transform_matrix: r.transform_matrix,
        rmse_mm: r.rmse_mm,
        rmse_point_mm: r.rmse_point_mm,
        overlap_moving: r.overlap_fraction,
        overlap_fixed,
        max_distance_mm: icp_opts.max_distance_mm,
        min_overlap: opts.min_overlap,
        max_rmse_mm: opts.max_rmse_mm,
        verdict,
        iterations: r.iterations,
        converged: r.converged,
        starts: r.starts,
        start_index: r.start_index,
        dropped_triangles: dropped,
        kept_triangles: kept,
    };
    Ok(MergeResult { report, merged })
}

/// Names the input in a `BadInput` error.
fn rename(e: DentalError, what: &str) -> DentalError {
    match e {
        DentalError::BadInput { reason, .. } => DentalError::BadInput { what: what.into(), reason },
        e => e,
    }
}

/// The merged mesh, and the moving triangles dropped and kept.
fn build_merged(
    fixed: &TriMesh,
    moving: &TriMesh,
    iso: &Isometry3,
    redundant_mm: f64,
) -> (TriMesh, usize, usize) {
    let mut mv = moving.clone();
    mv.transform(iso);
    let bvh = Bvh::build(fixed);
    let r2 = redundant_mm * redundant_mm;
    let near: Vec<bool> = mv
        .positions()
        .par_iter()
        .with_min_len(1024)
        .map(|p| bvh.closest_point_within(p, r2).is_some())
        .collect();
    let keep: Vec<bool> = mv.triangles().iter().map(|t| !t.iter().all(|&v| near[v as usize])).collect();
    let kept = keep.iter().filter(|&&k| k).count();
    mv.retain_triangles(&keep);
    mv.remove_unreferenced_vertices();
    let mut out = fixed.clone();
    out.append(&mv);
    out.remove_unreferenced_vertices();
    (out, keep.len() - kept, kept)
}
