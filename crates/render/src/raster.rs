//! Triangle rasterisation: edge functions in 24.8 fixed point with the top-left fill rule (Pineda 1988,
//! "A Parallel Algorithm for Polygon Rasterization"; the fill rule as in Direct3D 10 / OpenGL), so that two
//! triangles sharing an edge never both cover, nor both miss, a sample on it. Depth is the triangle's
//! plane evaluated at each sample centre (`x + 0.5`, `y + 0.5`).
//!
//! The raster is split into horizontal bands of [`BAND_ROWS`] sample rows; triangles are binned to the
//! bands they touch in mesh order, and bands are drawn in parallel. Every sample's value is computed by
//! the same arithmetic whichever band or thread draws it, so pictures do not depend on the thread count.

use crate::camera::ScreenVertex;
use rayon::prelude::*;

/// Sample rows per band.
pub(crate) const BAND_ROWS: usize = 32;
const FIX_ONE: i64 = 256;
const FIX_HALF: i64 = 128;
/// Screen coordinates beyond this many samples are not rasterised (the fit keeps the scene inside the
/// picture; this only guards the fixed-point range).
const MAX_COORD: f64 = 1.0e6;

#[inline]
fn to_fixed(v: f32) -> i64 {
    (v as f64 * FIX_ONE as f64).round() as i64
}

/// First sample index whose centre is at or after fixed coordinate `a`.
#[inline]
fn first_sample(a: i64) -> i64 {
    -((FIX_HALF - a).div_euclid(FIX_ONE))
}

/// Last sample index whose centre is at or before fixed coordinate `a`.
#[inline]
fn last_sample(a: i64) -> i64 {
    (a - FIX_HALF).div_euclid(FIX_ONE)
}

#[inline]
fn finite_in_range(v: &ScreenVertex) -> bool {
    (v.x as f64).abs() < MAX_COORD && (v.y as f64).abs() < MAX_COORD
}

/// The sample rows `[first, last]` a triangle can cover, or `None`.
#[inline]
pub(crate) fn row_span(v: &[ScreenVertex; 3], height: usize) -> Option<(usize, usize)> {
    if !v.iter().all(finite_in_range) {
        return None;
    }
    let ymin = to_fixed(v[0].y).min(to_fixed(v[1].y)).min(to_fixed(v[2].y));
    let ymax = to_fixed(v[0].y).max(to_fixed(v[1].y)).max(to_fixed(v[2].y));
    let (a, b) = (first_sample(ymin).max(0), last_sample(ymax).min(height as i64 - 1));
    (a <= b).then_some((a as usize, b as usize))
}

/// Bins triangles `tris` (global ids `ids[i]`) to bands by their row span, preserving the order of `ids`
/// within each band. Parallel over fixed chunks, merged in chunk order (deterministic).
pub(crate) fn bin<F>(ids: &[u32], n_bands: usize, height: usize, verts: F) -> Vec<Vec<u32>>
where
    F: Fn(u32) -> [ScreenVertex; 3] + Sync,
{
    const CHUNK: usize = 1 << 15;
    let partial: Vec<Vec<Vec<u32>>> = ids
        .par_chunks(CHUNK)
        .map(|chunk| {
            let mut bins = vec![Vec::new(); n_bands];
            for &g in chunk {
                if let Some((a, b)) = row_span(&verts(g), height) {
                    for bin in &mut bins[a / BAND_ROWS..=b / BAND_ROWS] {
                        bin.push(g);
                    }
                }
            }
            bins
        })
        .collect();
    (0..n_bands)
        .into_par_iter()
        .map(|band| {
            let n = partial.iter().map(|p| p[band].len()).sum();
            let mut out = Vec::with_capacity(n);
            for p in &partial {
                out.extend_from_slice(&p[band]);
            }
            out
        })
        .collect()
}

/// Calls `f(x, y, z)` for every sample centre of rows `[row0, row1)` and columns `[0, width)` covered
/// by the triangle, `z` its plane depth there, clamped to `[0, 1]`. Both windings are drawn.
#[inline]
pub(crate) fn raster_triangle(
    v: &[ScreenVertex; 3],
    width: usize,
    row0: usize,
    row1: usize,
    mut f: impl FnMut(usize, usize, f64),
) {
    if !v.iter().all(finite_in_range) {
        return;
    }
    let mut p = [
        (to_fixed(v[0].x), to_fixed(v[0].y)),
        (to_fixed(v[1].x), to_fixed(v[1].y)),
        (to_fixed(v[2].x), to_fixed(v[2].y)),
    ];
    let area = (p[1].0 - p[0].0) * (p[2].1 - p[0].1) - (p[1].1 - p[0].1) * (p[2].0 - p[0].0);
    if area == 0 {
        return;
    }
    if area < 0 {
        p.swap(1, 2);
    }
    let xmin = p[0].0.min(p[1].0).min(p[2].0);
    let xmax = p[0].0.max(p[1].0).max(p[2].0);
    let ymin = p[0].1.min(p[1].1).min(p[2].1);
    let ymax = p[0].1.max(p[1].1).max(p[2].1);
    let x0 = first_sample(xmin).max(0);
    let x1 = last_sample(xmax).min(width as i64 - 1);
    let y0 = first_sample(ymin).max(row0 as i64);
    let y1 = last_sample(ymax).min(row1 as i64 - 1);
    if x0 > x1 || y0 > y1 {
        return;
    }
    // Edge i runs from p[i] to p[(i + 1) % 3]; E(q) = dx (qy - ay) - dy (qx - ax) is > 0 inside for the
    // (clockwise on screen, y down) winding that `area > 0` now guarantees.
    let mut a = [0i64; 3];
    let mut b = [0i64; 3];
    let mut c = [0i64; 3];
    for i in 0..3 {
        let (ax, ay) = p[i];
        let (bx, by) = p[(i + 1) % 3];
        let (dx, dy) = (bx - ax, by - ay);
        // Top edge (horizontal, interior below) or left edge (going up): samples on it are inside.
        let top_left = (dy == 0 && dx > 0) || dy < 0;
        a[i] = -dy;
        b[i] = dx;
        c[i] = -(a[i] * ax + b[i] * ay) + if top_left { 0 } else { -1 };
    }
    // Depth plane from the floating-point vertices.
    let (vx0, vy0, vz0) = (v[0].x as f64, v[0].y as f64, v[0].z as f64);
    let (dx1, dy1, dz1) = (v[1].x as f64 - vx0, v[1].y as f64 - vy0, v[1].z as f64 - vz0);
    let (dx2, dy2, dz2) = (v[2].x as f64 - vx0, v[2].y as f64 - vy0, v[2].z as f64 - vz0);
    let det = dx1 * dy2 - dy1 * dx2;
    let (dzdx, dzdy) =
        if det != 0.0 { ((dz1 * dy2 - dz2 * dy1) / det, (dx1 * dz2 - dx2 * dz1) / det) } else { (0.0, 0.0) };
    let qx0 = x0 * FIX_ONE + FIX_HALF;
    for y in y0..=y1 {
        let qy = y * FIX_ONE + FIX_HALF;
        let mut w = [0i64; 3];
        for i in 0..3 {
            w[i] = a[i] * qx0 + b[i] * qy + c[i];
        }
        let sy = y as f64 + 0.5 - vy0;
        let zrow = vz0 + dzdy * sy;
        let step = [a[0] * FIX_ONE, a[1] * FIX_ONE, a[2] * FIX_ONE];
        for x in x0..=x1 {
            if (w[0] | w[1] | w[2]) >= 0 {
                let z = zrow + dzdx * (x as f64 + 0.5 - vx0);
                f(x as usize, y as usize, z.clamp(0.0, 1.0));
            }
            w[0] += step[0];
            w[1] += step[1];
            w[2] += step[2];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sv(x: f64, y: f64) -> ScreenVertex {
        ScreenVertex { x: x as f32, y: y as f32, z: 0.5, w_inv: 1.0 }
    }

    fn coverage(tris: &[[ScreenVertex; 3]], w: usize, h: usize) -> Vec<u32> {
        let mut c = vec![0u32; w * h];
        for t in tris {
            raster_triangle(t, w, 0, h, |x, y, _| c[y * w + x] += 1);
        }
        c
    }

    #[test]
    fn shared_edges_cover_each_sample_exactly_once() {
        // A 4×4-sample square split along its diagonal, with vertices on sample centres and edges through
        // them: the top-left rule must give every sample of the square exactly one owner.
        let (a, b, c, d) = (sv(0.5, 0.5), sv(4.5, 0.5), sv(4.5, 4.5), sv(0.5, 4.5));
        let cov = coverage(&[[a, b, c], [a, c, d]], 6, 6);
        for y in 0..6 {
            for x in 0..6 {
                let want = u32::from(x < 4 && y < 4);
                assert_eq!(cov[y * 6 + x], want, "sample ({x}, {y})");
            }
        }
        // Reversed winding draws the same samples.
        let cov2 = coverage(&[[a, c, b], [a, d, c]], 6, 6);
        assert_eq!(cov, cov2);
    }

    #[test]
    fn fan_around_a_vertex_covers_disk_once() {
        // Eight triangles fanned around a centre: no sample counted twice, no hole inside the octagon.
        let o = sv(10.0, 10.0);
        let pts: Vec<ScreenVertex> = (0..8)
            .map(|k| {
                let t = k as f64 * std::f64::consts::FRAC_PI_4 + 0.1;
                sv(10.0 + 7.3 * t.cos(), 10.0 + 7.3 * t.sin())
            })
            .collect();
        let tris: Vec<_> = (0..8).map(|k| [o, pts[k], pts[(k + 1) % 8]]).collect();
        let cov = coverage(&tris, 20, 20);
        assert!(cov.iter().all(|&c| c <= 1));
        // The inscribed circle of the octagon (radius 7.3 cos(pi/8) = 6.74) is fully covered.
        for y in 0..20 {
            for x in 0..20 {
                let (dx, dy) = (x as f64 + 0.5 - 10.0, y as f64 + 0.5 - 10.0);
                if dx * dx + dy * dy < 6.7 * 6.7 {
                    assert_eq!(cov[y * 20 + x], 1, "hole at ({x}, {y})");
                }
            }
        }
    }
}
