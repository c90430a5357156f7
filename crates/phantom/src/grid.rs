//! Sampling a signed-distance field on a regular grid, exactly only near the surface.
//!
//! Method: two-level (coarse-to-fine) narrow-band evaluation, as in adaptive distance-field sampling
//! (Frisken et al. 2000, "Adaptively sampled distance fields", SIGGRAPH). The field is first evaluated
//! on every `BLOCK`-th node; a block whose eight coarse corners all lie farther from the surface than
//! `LIPSCHITZ · (block diagonal) + band` cannot contain a point within `band` of the zero level set,
//! so its nodes are filled by trilinear interpolation of the corners (same sign as the true field,
//! magnitude approximate); every other node is evaluated exactly. With `band` at least one grid step,
//! the zero crossings on grid edges, and so a marching-cubes surface, are the same as with exact
//! evaluation everywhere.
//!
//! Deterministic: every value depends only on its node; blocks are filled in parallel into disjoint
//! slices of the output.

use jawcad_core::{Point3, Vector3};
use rayon::prelude::*;

/// Nodes per block edge.
const BLOCK: usize = 4;
/// Upper bound on the field's slope used to rule blocks out. The phantom fields are distances or
/// smooth minima of distances (slope ≤ 1) with approximate ellipsoids and tapering extrusions
/// (slope up to about 1.3); 2 leaves a margin.
const LIPSCHITZ: f64 = 2.0;

/// Samples `f` at `origin + (i·s₀, j·s₁, k·s₂)` for the nodes of `dims` (i fastest), exactly where
/// the field may be within `band_mm` of zero, by interpolation elsewhere.
pub(crate) fn sample_narrow_band<F>(
    f: &F,
    dims: [usize; 3],
    origin: Point3,
    spacing: [f64; 3],
    band_mm: f64,
) -> Vec<f64>
where
    F: Fn(&Point3) -> f64 + Sync,
{
    let [nx, ny, nz] = dims;
    let pos = |i: usize, j: usize, k: usize| {
        origin + Vector3::new(i as f64 * spacing[0], j as f64 * spacing[1], k as f64 * spacing[2])
    };
    // Coarse nodes: multiples of BLOCK, plus the last node of each axis.
    let coarse_axis = |n: usize| -> Vec<usize> {
        let mut v: Vec<usize> = (0..n).step_by(BLOCK).collect();
        if v.last() != Some(&(n - 1)) {
            v.push(n - 1);
        }
        v
    };
    let (cx, cy, cz) = (coarse_axis(nx), coarse_axis(ny), coarse_axis(nz));
    let (mx, my) = (cx.len(), cy.len());
    let coarse: Vec<f64> = (0..cx.len() * cy.len() * cz.len())
        .into_par_iter()
        .map(|c| {
            let (a, b, e) = (c % mx, (c / mx) % my, c / (mx * my));
            f(&pos(cx[a], cy[b], cz[e]))
        })
        .collect();
    let diag =
        (BLOCK as f64) * (spacing[0] * spacing[0] + spacing[1] * spacing[1] + spacing[2] * spacing[2]).sqrt();
    let far = LIPSCHITZ * diag + band_mm;
    let mut out = vec![0.0; nx * ny * nz];
    let slab = nx * ny * BLOCK;
    out.par_chunks_mut(slab).enumerate().for_each(|(bk, chunk)| {
        let k0 = bk * BLOCK;
        let k_end = (k0 + BLOCK).min(nz);
        // The coarse z nodes bounding this slab.
        let (ez0, ez1) = (bk, (bk + 1).min(cz.len() - 1));
        for by in 0..(ny.div_ceil(BLOCK)) {
            let j0 = by * BLOCK;
            let j_end = (j0 + BLOCK).min(ny);
            let (ey0, ey1) = (by, (by + 1).min(my - 1));
            for bx in 0..(nx.div_ceil(BLOCK)) {
                let i0 = bx * BLOCK;
                let i_end = (i0 + BLOCK).min(nx);
                let (ex0, ex1) = (bx, (bx + 1).min(mx - 1));
                let cv = |a: usize, b: usize, e: usize| coarse[a + mx * (b + my * e)];
                let corners = [
                    cv(ex0, ey0, ez0),
                    cv(ex1, ey0, ez0),
                    cv(ex0, ey1, ez0),
                    cv(ex1, ey1, ez0),
                    cv(ex0, ey0, ez1),
                    cv(ex1, ey0, ez1),
                    cv(ex0, ey1, ez1),
                    cv(ex1, ey1, ez1),
                ];
                let all_out = corners.iter().all(|&v| v > far);
                let all_in = corners.iter().all(|&v| v < -far);
                let span = |lo: usize, hi: usize| if hi > lo { (hi - lo) as f64 } else { 1.0 };
                let (sx, sy, sz) = (span(cx[ex0], cx[ex1]), span(cy[ey0], cy[ey1]), span(cz[ez0], cz[ez1]));
                for k in k0..k_end {
                    for j in j0..j_end {
                        let row = (k - k0) * nx * ny + j * nx;
                        for i in i0..i_end {
                            chunk[row + i] = if all_out || all_in {
                                let u = (i - cx[ex0]) as f64 / sx;
                                let v = (j - cy[ey0]) as f64 / sy;
                                let w = (k - cz[ez0]) as f64 / sz;
                                let l = |a: f64, b: f64, t: f64| a + (b - a) * t;
                                let c00 = l(corners[0], corners[1], u);
                                let c10 = l(corners[2], corners[3], u);
                                let c01 = l(corners[4], corners[5], u);
                                let c11 = l(corners[6], corners[7], u);
                                l(l(c00, c10, v), l(c01, c11, v), w)
                            } else {
                                f(&pos(i, j, k))
                            };
                        }
                    }
                }
            }
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn narrow_band_is_exact_near_a_sphere_and_sign_correct_everywhere() {
        let c = Point3::new(10.0, 11.0, 12.0);
        let f = |p: &Point3| (p - c).norm() - 8.0;
        let dims = [23, 25, 27];
        let o = Point3::origin();
        let s = [1.0, 1.0, 1.0];
        let g = sample_narrow_band(&f, dims, o, s, 1.0);
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let exact = f(&Point3::new(i as f64, j as f64, k as f64));
                    let v = g[i + dims[0] * (j + dims[1] * k)];
                    assert_eq!(v > 0.0, exact > 0.0, "sign at {i} {j} {k}");
                    if exact.abs() <= 1.0 {
                        assert_eq!(v, exact, "exact near the surface at {i} {j} {k}");
                    }
                }
            }
        }
    }
}
