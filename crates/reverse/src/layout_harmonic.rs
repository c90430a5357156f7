//! Harmonic maps of triangulated disks onto convex planar domains, shared by the quad layout (tile
//! disk maps) and the parametrisation (quad regions onto the unit square).
//!
//! Method: the discrete harmonic map with cotangent weights (Pinkall & Polthier 1993; Eck et al.
//! 1995, "Multiresolution analysis of arbitrary meshes", §3), each edge weight
//! `w_ij = ½ (cot α_ij + cot β_ij)` clipped from below at [`tol::HARMONIC_WEIGHT_FLOOR`]. With every
//! weight positive and the boundary on a convex polygon, the map is a convex-combination map, which
//! Tutte (1963) and Floater (2003, "One-to-one piecewise linear mappings over triangulations") prove
//! one-to-one provided no interior edge joins two boundary vertices on one straight side of the
//! domain. The interior positions solve the symmetric positive definite Dirichlet system
//! `L_II x_I = −L_IB x_B` by sparse Cholesky (faer, AMD ordering), sequentially, so that callers can
//! run many maps in parallel and stay deterministic.

use faer::sparse::{SparseColMat, Triplet};
use faer::Mat;
use jawcad_core::{tol, Point3};

/// Harmonic map of the triangulated disk (`pos`, `tris`, local indices) with the vertices where
/// `fixed[i]` is `Some` held at those planar positions. Returns the planar position of every vertex.
/// Errors (as text, for the caller to wrap) when the system cannot be factorised (a free vertex not
/// connected to any fixed one).
pub(crate) fn harmonic_map(
    pos: &[Point3],
    tris: &[[u32; 3]],
    fixed: &[Option<[f64; 2]>],
) -> Result<Vec<[f64; 2]>, String> {
    let n = pos.len();
    let mut free_id = vec![u32::MAX; n];
    let mut n_free = 0usize;
    for (i, f) in fixed.iter().enumerate() {
        if f.is_none() {
            free_id[i] = n_free as u32;
            n_free += 1;
        }
    }
    let mut out: Vec<[f64; 2]> = fixed.iter().map(|f| f.unwrap_or([0.0, 0.0])).collect();
    if n_free == 0 {
        return Ok(out);
    }
    // Edge weights, summed over the (at most two) triangles of each edge.
    let mut half: Vec<(u32, u32, f64)> = Vec::with_capacity(tris.len() * 3);
    for t in tris {
        for k in 0..3 {
            let (i, j, o) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
            let (ei, ej) = (pos[i as usize] - pos[o as usize], pos[j as usize] - pos[o as usize]);
            let cr = ei.cross(&ej).norm();
            let scale = ei.norm() * ej.norm();
            let cot = ei.dot(&ej) / cr.max(tol::DEGENERATE_AREA_REL * scale).max(f64::MIN_POSITIVE);
            half.push((i.min(j), i.max(j), 0.5 * cot));
        }
    }
    half.sort_unstable_by_key(|a| (a.0, a.1));
    let mut trip: Vec<Triplet<usize, usize, f64>> = Vec::with_capacity(half.len() * 2);
    let mut diag = vec![0.0f64; n_free];
    let mut rhs = Mat::<f64>::zeros(n_free, 2);
    let mut k = 0;
    while k < half.len() {
        let (i, j) = (half[k].0, half[k].1);
        let mut w = 0.0;
        while k < half.len() && half[k].0 == i && half[k].1 == j {
            w += half[k].2;
            k += 1;
        }
        let w = w.max(tol::HARMONIC_WEIGHT_FLOOR);
        let (fi, fj) = (free_id[i as usize], free_id[j as usize]);
        for (fa, fb, b) in [(fi, fj, j), (fj, fi, i)] {
            if fa == u32::MAX {
                continue;
            }
            diag[fa as usize] += w;
            if fb == u32::MAX {
                let x = out[b as usize];
                rhs[(fa as usize, 0)] += w * x[0];
                rhs[(fa as usize, 1)] += w * x[1];
            } else {
                trip.push(Triplet::new(fa as usize, fb as usize, -w));
            }
        }
    }
    for (i, &d) in diag.iter().enumerate() {
        trip.push(Triplet::new(i, i, d));
    }
    let mat = SparseColMat::<usize, f64>::try_new_from_triplets(n_free, n_free, &trip)
        .map_err(|e| format!("assembling the harmonic system: {e:?}"))?;
    let rhs = crate::sparse::spd_solve(&mat, rhs, "the harmonic system")
        .map_err(|e| format!("{e}: a vertex not connected to the boundary?"))?;
    for i in 0..n {
        let f = free_id[i];
        if f != u32::MAX {
            let (u, v) = (rhs[(f as usize, 0)], rhs[(f as usize, 1)]);
            if !(u.is_finite() && v.is_finite()) {
                return Err("the harmonic solve returned a non-finite value".into());
            }
            out[i] = [u, v];
        }
    }
    Ok(out)
}

/// Twice the signed area of the planar triangle `a, b, c` (positive counter-clockwise).
#[inline]
pub(crate) fn orient2(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}
