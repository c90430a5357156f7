//! CO versus CR (the plaster paper, §4, Fig. 7h): two bites of the same pair of arches compared —
//! the relative rigid motion of the upper arch (rotation angle and axis, translation, largest
//! displacement of an upper vertex) and the contacts gained and lost.
//!
//! A vertex of the upper arch is in contact in a bite when it lies within `contact_mm` of the lower
//! arch (or inside it), measured by BVH closest point; counts are of upper vertices. Frames: the lower
//! scan's (mm); both transforms map the upper scan into it.

use crate::error::DentalError;
use jawcad_core::{Isometry3, Vector3};
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::TriMesh;
use rayon::prelude::*;
use serde::Serialize;

/// Options of [`compare_bites`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CompareOptions {
    /// Contact distance (mm). Default 0.1.
    pub contact_mm: f64,
}

impl Default for CompareOptions {
    fn default() -> Self {
        CompareOptions { contact_mm: 0.1 }
    }
}

/// The comparison of bite `b` against bite `a`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BiteComparison {
    /// `b ∘ a⁻¹`: the motion taking the upper arch from bite `a` to bite `b` (lower scan frame).
    pub relative: Isometry3,
    /// Its rotation angle (degrees).
    pub angle_deg: f64,
    /// Its rotation axis (unit; zero when the angle is zero).
    pub axis: Vector3,
    /// Displacement of the upper arch's centroid (mm).
    pub centroid_shift_mm: Vector3,
    /// Largest displacement of an upper vertex (mm).
    pub max_displacement_mm: f64,
    /// Upper vertices in contact in `a`.
    pub contacts_a: usize,
    /// Upper vertices in contact in `b`.
    pub contacts_b: usize,
    /// In contact in `b` but not in `a`.
    pub gained: usize,
    /// In contact in `a` but not in `b`.
    pub lost: usize,
}

/// Compares two bites `a` and `b` (upper scan → lower scan transforms) of `upper` on `lower`.
pub fn compare_bites(
    upper: &TriMesh,
    lower: &TriMesh,
    a: &Isometry3,
    b: &Isometry3,
    opts: &CompareOptions,
) -> Result<BiteComparison, DentalError> {
    if !(opts.contact_mm.is_finite() && opts.contact_mm > 0.0) {
        return Err(DentalError::BadOption {
            name: "CompareOptions::contact_mm",
            value: opts.contact_mm,
            reason: "must be a positive finite number".into(),
        });
    }
    if upper.is_empty() || lower.n_triangles() == 0 {
        return Err(DentalError::BadInput { what: "arches".into(), reason: "an arch mesh is empty".into() });
    }
    let bvh = Bvh::build(lower);
    let c2 = opts.contact_mm * opts.contact_mm;
    let pts = upper.positions();
    let flags: Vec<(bool, bool)> = pts
        .par_iter()
        .map(|p| {
            let near = |iso: &Isometry3| bvh.closest_point_within(&(iso * p), c2).is_some();
            (near(a), near(b))
        })
        .collect();
    let relative = b * a.inverse();
    let (axis, angle) = relative
        .rotation
        .axis_angle()
        .map(|(ax, an)| (ax.into_inner(), an))
        .unwrap_or((Vector3::zeros(), 0.0));
    let n = pts.len().max(1) as f64;
    let c = pts.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / n;
    let cp = jawcad_core::Point3::from(c);
    Ok(BiteComparison {
        relative,
        angle_deg: angle.to_degrees(),
        axis,
        centroid_shift_mm: b * cp - a * cp,
        max_displacement_mm: pts.iter().map(|p| (a * p - b * p).norm()).fold(0.0, f64::max),
        contacts_a: flags.iter().filter(|f| f.0).count(),
        contacts_b: flags.iter().filter(|f| f.1).count(),
        gained: flags.iter().filter(|f| f.1 && !f.0).count(),
        lost: flags.iter().filter(|f| f.0 && !f.1).count(),
    })
}
