//! Binary morphology with balls measured in millimetres (anisotropic voxels welcome): dilation,
//! erosion, closing, opening, and filling of enclosed cavities.
//!
//! Method: the structuring element is the ball `{d : Σ (dₐ·spacingₐ)² ≤ r²}`; dilation and erosion are
//! thresholds of the exact Euclidean distance transform, computed separably in `O(n)` per axis by the
//! lower envelope of parabolas (Felzenszwalb & Huttenlocher 2012, "Distance transforms of sampled
//! functions", Theory of Computing 8) with the squared spacing of each axis as the parabola weight.
//! So the cost does not grow with the radius. Work is limited to the foreground's bounding box
//! padded by the radius.
//!
//! - `dilate(X, r)`: voxels within `r` of a voxel of X.
//! - `erode(X, r)`: voxels of X whose every voxel within `r` is in X (the nearest non-X voxel is
//!   farther than `r`). Beyond the volume is background (scipy's `border_value=0`), so objects erode
//!   from the edge of the field of view too.
//! - `close(X, r) = erode(dilate(X, r), r)`, where the erosion treats beyond the volume as foreground,
//!   so closing never removes a voxel (it is extensive) also at the edge of the volume; it fills gaps
//!   and notches narrower than about `2r`.
//! - `open(X, r) = dilate(erode(X, r), r)`: removes parts thinner than about `2r`.
//! - `fill_cavities(X, conn)`: background components (with connectivity `conn`) that do not touch the
//!   volume's border become foreground (ITK's/3D Slicer's "fill holes" of a closed object).
//!
//! A voxel at exactly distance `r` belongs to the ball; distances are compared with the relative
//! slack [`jawcad_core::tol::MORPH_RADIUS_REL_TOL`], so that radii that are whole multiples of the
//! spacing give the same ball whatever the rounding of `spacing²`. Distances are `f32` (mm²).
//! Deterministic: each line's transform is independent of the others and of the thread count.

use crate::components::{label_runs, Connectivity};
use crate::seg_error::{same_geometry, SegError};
use crate::Volume;
use jawcad_core::tol::MORPH_RADIUS_REL_TOL;
use rayon::prelude::*;

/// A box of voxels, possibly reaching beyond the volume: crop voxel `c` is volume voxel `lo + c`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Crop {
    pub lo: [isize; 3],
    pub dims: [usize; 3],
}

impl Crop {
    pub fn len(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }
}

/// Inclusive bounding box `(min, max)` of the nonzero voxels; `None` when there are none.
pub(crate) fn fg_bbox(mask: &Volume<u8>) -> Option<([usize; 3], [usize; 3])> {
    let [nx, ny, _] = mask.dims();
    let ns = nx * ny;
    let per_slice: Vec<Option<([usize; 3], [usize; 3])>> = mask
        .data()
        .par_chunks(ns)
        .enumerate()
        .map(|(k, s)| {
            let mut b: Option<([usize; 3], [usize; 3])> = None;
            for (j, row) in s.chunks_exact(nx).enumerate() {
                if let (Some(a), Some(z)) =
                    (row.iter().position(|&v| v != 0), row.iter().rposition(|&v| v != 0))
                {
                    b = Some(match b {
                        None => ([a, j, k], [z, j, k]),
                        Some((lo, hi)) => ([lo[0].min(a), lo[1], k], [hi[0].max(z), j, k]),
                    });
                }
            }
            b
        })
        .collect();
    per_slice.into_iter().flatten().reduce(|(l1, h1), (l2, h2)| {
        (
            [l1[0].min(l2[0]), l1[1].min(l2[1]), l1[2].min(l2[2])],
            [h1[0].max(h2[0]), h1[1].max(h2[1]), h1[2].max(h2[2])],
        )
    })
}

/// One-dimensional squared distance transform of the sampled function `f` (INF = no feature) with
/// squared sample spacing `w` (Felzenszwalb & Huttenlocher's lower envelope of parabolas).
fn edt1d(f: &[f32], out: &mut [f32], w: f64, v: &mut Vec<usize>, z: &mut Vec<f64>) {
    v.clear();
    z.clear();
    // v: feature positions of the parabolas of the lower envelope; z[k]: where parabola k starts.
    for (q, &fq) in f.iter().enumerate() {
        if !fq.is_finite() {
            continue;
        }
        let (qf, fq) = (q as f64, f64::from(fq));
        loop {
            let Some(&p) = v.last() else {
                v.push(q);
                z.push(f64::NEG_INFINITY);
                break;
            };
            let (pf, fp) = (p as f64, f64::from(f[p]));
            let s = ((fq + w * qf * qf) - (fp + w * pf * pf)) / (2.0 * w * (qf - pf));
            if s <= z[z.len() - 1] {
                v.pop();
                z.pop();
            } else {
                v.push(q);
                z.push(s);
                break;
            }
        }
    }
    if v.is_empty() {
        out.fill(f32::INFINITY);
        return;
    }
    let mut k = 0;
    for (q, o) in out.iter_mut().enumerate() {
        let qf = q as f64;
        while k + 1 < v.len() && z[k + 1] < qf {
            k += 1;
        }
        let d = qf - v[k] as f64;
        *o = (w * d * d + f64::from(f[v[k]])) as f32;
    }
}

/// Columns gathered at once in the passes along j and k: 16 `f32` fill one 64-byte cache line, so
/// strided gathers use every byte they fetch.
const BLOCK: usize = 16;

/// Largest half-width (voxels) of the windowed minimum used instead of the parabola envelope when the
/// distance is capped (cost grows with the window; the envelope's does not).
const MAX_WINDOW: usize = 12;

/// Squared Euclidean distance (mm²) from every voxel of `crop` to the nearest voxel where `feature`
/// holds (INF when there is none, or when the distance exceeds `cap_mm2`: callers that only compare
/// with a radius pass its square, which lets whole lines be skipped). `feature` takes crop
/// coordinates.
pub(crate) fn sq_edt<F: Fn(usize, usize, usize) -> bool + Sync>(
    crop: &Crop,
    spacing: [f64; 3],
    cap_mm2: f32,
    feature: F,
) -> Vec<f32> {
    let [nx, ny, nz] = crop.dims;
    let ns = nx * ny;
    let mut d = vec![0f32; crop.len()];
    let w = spacing.map(|s| s * s);
    let capped = |x: f32| if x > cap_mm2 { f32::INFINITY } else { x };
    // Along i: distance to the nearest feature in the row by two linear sweeps (no envelope needed
    // for a binary input).
    d.par_chunks_mut(nx).enumerate().for_each(|(r, row)| {
        let (j, k) = (r % ny, r / ny);
        let mut last: Option<usize> = None;
        for (i, x) in row.iter_mut().enumerate() {
            if feature(i, j, k) {
                last = Some(i);
            }
            *x = match last {
                Some(l) => (i - l) as f32,
                None => f32::INFINITY,
            };
        }
        let mut next: Option<usize> = None;
        for i in (0..nx).rev() {
            if row[i] == 0.0 {
                next = Some(i);
            }
            let b = next.map_or(f32::INFINITY, |n| (n - i) as f32);
            let n = row[i].min(b);
            row[i] = capped(n * n * w[0] as f32);
        }
    });
    // With a small cap, the passes along j and k only need offsets |t| ≤ √cap / spacing: a windowed
    // minimum of `g(x + t) + (t·s)²` over whole rows or slices, contiguous and vectorised. Offsets
    // beyond the window give more than the cap, which would be INF anyway, so this is exact.
    let window = |w: f64| -> Option<usize> {
        let r = (f64::from(cap_mm2) / w).sqrt().floor();
        (cap_mm2.is_finite() && r <= MAX_WINDOW as f64).then_some(r as usize)
    };
    if let (Some(rj), true) = (window(w[1]), ny > 1) {
        d.par_chunks_mut(ns).for_each_init(
            || vec![0f32; ns],
            |src, s| {
                src.copy_from_slice(s);
                for j in 0..ny {
                    let out = &mut s[j * nx..(j + 1) * nx];
                    for t in 1..=rj.min(ny) {
                        let add = (t * t) as f32 * w[1] as f32;
                        for jj in [j.wrapping_sub(t), j + t] {
                            if jj < ny {
                                for (o, &x) in out.iter_mut().zip(&src[jj * nx..(jj + 1) * nx]) {
                                    *o = o.min(x + add);
                                }
                            }
                        }
                    }
                    for o in out.iter_mut() {
                        *o = capped(*o);
                    }
                }
            },
        );
    } else if ny > 1 {
        d.par_chunks_mut(ns).for_each_init(
            || (vec![0f32; ny * BLOCK], vec![0f32; ny], Vec::new(), Vec::new()),
            |(lines, o, v, z), s| {
                for i0 in (0..nx).step_by(BLOCK) {
                    let bw = BLOCK.min(nx - i0);
                    for j in 0..ny {
                        for b in 0..bw {
                            lines[b * ny + j] = s[i0 + b + nx * j];
                        }
                    }
                    for b in 0..bw {
                        let line = &lines[b * ny..(b + 1) * ny];
                        if line.iter().all(|x| x.is_infinite()) || line.iter().all(|&x| x == 0.0) {
                            continue;
                        }
                        edt1d(line, o, w[1], v, z);
                        for j in 0..ny {
                            s[i0 + b + nx * j] = capped(o[j]);
                        }
                    }
                }
            },
        );
    }
    if let (Some(rk), true) = (window(w[2]), nz > 1) {
        let mut out = d.clone();
        out.par_chunks_mut(ns).enumerate().for_each(|(k, o)| {
            for t in 1..=rk.min(nz) {
                let add = (t * t) as f32 * w[2] as f32;
                for kk in [k.wrapping_sub(t), k + t] {
                    if kk < nz {
                        for (o, &x) in o.iter_mut().zip(&d[kk * ns..(kk + 1) * ns]) {
                            *o = o.min(x + add);
                        }
                    }
                }
            }
            for o in o.iter_mut() {
                *o = capped(*o);
            }
        });
        return out;
    }
    // Along k: each j-plane (i, k) is transformed into its own buffer, then copied back row by row.
    if nz > 1 {
        let planes: Vec<Vec<f32>> = (0..ny)
            .into_par_iter()
            .map_init(
                || (vec![0f32; nz * BLOCK], vec![0f32; nz], Vec::new(), Vec::new()),
                |(lines, o, v, z), j| {
                    let mut plane = vec![f32::INFINITY; nx * nz];
                    for i0 in (0..nx).step_by(BLOCK) {
                        let bw = BLOCK.min(nx - i0);
                        for k in 0..nz {
                            let src = &d[i0 + nx * (j + ny * k)..][..bw];
                            for b in 0..bw {
                                lines[b * nz + k] = src[b];
                            }
                        }
                        for b in 0..bw {
                            let line = &lines[b * nz..(b + 1) * nz];
                            if line.iter().all(|x| x.is_infinite()) {
                                continue; // the plane starts at INF
                            }
                            if line.iter().all(|&x| x == 0.0) {
                                for k in 0..nz {
                                    plane[i0 + b + nx * k] = 0.0;
                                }
                                continue;
                            }
                            edt1d(line, o, w[2], v, z);
                            for k in 0..nz {
                                plane[i0 + b + nx * k] = capped(o[k]);
                            }
                        }
                    }
                    plane
                },
            )
            .collect();
        d.par_chunks_mut(ns).enumerate().for_each(|(k, s)| {
            for (j, p) in planes.iter().enumerate() {
                s[nx * j..nx * (j + 1)].copy_from_slice(&p[nx * k..nx * (k + 1)]);
            }
        });
    }
    d
}

/// `r²` with the relative slack of [`MORPH_RADIUS_REL_TOL`].
fn r2_limit(r: f64) -> f32 {
    (r * r * (1.0 + MORPH_RADIUS_REL_TOL)) as f32
}

fn check_radius(option: &'static str, r: f64) -> Result<f64, SegError> {
    if r.is_finite() && r >= 0.0 {
        Ok(r)
    } else {
        Err(SegError::BadOption { option, value: r, reason: "must be finite and not negative (mm)" })
    }
}

/// The 0/1 values of `mask` over `crop` (crop voxel order), `outside` beyond the volume; row copies.
fn crop_copy(mask: &Volume<u8>, crop: &Crop, outside: bool) -> Vec<u8> {
    let [nx, ny, nz] = mask.dims();
    let [cx, cy, _] = crop.dims;
    let mut out = vec![u8::from(outside); crop.len()];
    out.par_chunks_mut(cx * cy).enumerate().for_each(|(ck, s)| {
        let k = crop.lo[2] + ck as isize;
        if k < 0 || k >= nz as isize {
            return;
        }
        // The crop's i range inside the volume.
        let i0 = crop.lo[0].max(0);
        let i1 = (crop.lo[0] + cx as isize).min(nx as isize);
        if i0 >= i1 {
            return;
        }
        for cj in 0..cy {
            let j = crop.lo[1] + cj as isize;
            if j < 0 || j >= ny as isize {
                continue;
            }
            let src =
                &mask.data()[(i0 as usize) + nx * (j as usize + ny * k as usize)..][..(i1 - i0) as usize];
            let dst = &mut s[cx * cj + (i0 - crop.lo[0]) as usize..][..(i1 - i0) as usize];
            for (d, &v) in dst.iter_mut().zip(src) {
                *d = u8::from(v != 0);
            }
        }
    });
    out
}

/// Dilation by a ball of radius `radius_mm` (see the module documentation). 0 gives a copy; a
/// negative or non-finite radius is an error.
pub fn dilate(mask: &Volume<u8>, radius_mm: f64) -> Result<Volume<u8>, SegError> {
    let r = check_radius("dilate radius_mm", radius_mm)?;
    let binary = mask.map(|v| u8::from(v != 0));
    let Some((lo, hi)) = fg_bbox(mask) else { return Ok(binary) };
    if r == 0.0 {
        return Ok(binary);
    }
    let dims = mask.dims();
    let sp = mask.spacing();
    let pad = [0, 1, 2].map(|a| (r / sp[a]).floor() as usize + 1);
    let clo = [0, 1, 2].map(|a| lo[a].saturating_sub(pad[a]));
    let chi = [0, 1, 2].map(|a| (hi[a] + pad[a]).min(dims[a] - 1));
    let crop = Crop { lo: clo.map(|x| x as isize), dims: [0, 1, 2].map(|a| chi[a] - clo[a] + 1) };
    let lim = r2_limit(r);
    let cm = crop_copy(mask, &crop, false);
    let [cx, cy, _] = crop.dims;
    let d = sq_edt(&crop, sp, lim, |i, j, k| cm[i + cx * (j + cy * k)] != 0);
    let mut out = binary.data().to_vec();
    write_crop(&mut out, dims, &crop, |c| d[c] <= lim);
    Ok(same_geometry(mask, out))
}

/// Sets `out` (a full volume) to the predicate over the part of `crop` inside the volume.
fn write_crop<F: Fn(usize) -> bool + Sync>(out: &mut [u8], dims: [usize; 3], crop: &Crop, inside: F) {
    let [nx, ny, _] = dims;
    let [cx, cy, cz] = crop.dims;
    out.par_chunks_mut(nx * ny).enumerate().for_each(|(k, s)| {
        let ck = k as isize - crop.lo[2];
        if ck < 0 || ck >= cz as isize {
            return;
        }
        for j in 0..ny {
            let cj = j as isize - crop.lo[1];
            if cj < 0 || cj >= cy as isize {
                continue;
            }
            for ci in 0..cx {
                let i = crop.lo[0] + ci as isize;
                if i < 0 || i >= nx as isize {
                    continue;
                }
                let c = ci + cx * (cj as usize + cy * ck as usize);
                s[i as usize + nx * j] = u8::from(inside(c));
            }
        }
    });
}

/// The crop around the foreground with one voxel of margin (reaching beyond the volume where the
/// foreground touches its edge, unless `outside_is_fg`), and the squared distance of every crop voxel to
/// the nearest background voxel, voxels beyond the volume counting as `outside`.
fn inside_sq_distance(
    mask: &Volume<u8>,
    outside_is_fg: bool,
    cap_mm2: f32,
) -> Option<(Crop, Vec<u8>, Vec<f32>)> {
    let (lo, hi) = fg_bbox(mask)?;
    let dims = mask.dims();
    let (clo, chi): ([isize; 3], [isize; 3]) = if outside_is_fg {
        (
            [0, 1, 2].map(|a| lo[a].saturating_sub(1) as isize),
            [0, 1, 2].map(|a| (hi[a] + 1).min(dims[a] - 1) as isize),
        )
    } else {
        ([0, 1, 2].map(|a| lo[a] as isize - 1), [0, 1, 2].map(|a| hi[a] as isize + 1))
    };
    let crop = Crop { lo: clo, dims: [0, 1, 2].map(|a| (chi[a] - clo[a] + 1) as usize) };
    let cm = crop_copy(mask, &crop, outside_is_fg);
    let [cx, cy, _] = crop.dims;
    let d = sq_edt(&crop, mask.spacing(), cap_mm2, |i, j, k| cm[i + cx * (j + cy * k)] == 0);
    Some((crop, cm, d))
}

fn erode_impl(mask: &Volume<u8>, r: f64, outside_is_fg: bool) -> Volume<u8> {
    let binary = mask.map(|v| u8::from(v != 0));
    if r == 0.0 {
        return binary;
    }
    let lim = r2_limit(r);
    let Some((crop, cm, d)) = inside_sq_distance(mask, outside_is_fg, lim) else { return binary };
    let mut out = binary.data().to_vec();
    // Only foreground voxels can survive (write_crop only visits crop voxels inside the volume, where
    // `cm` is the mask itself).
    write_crop(&mut out, mask.dims(), &crop, |c| cm[c] != 0 && d[c] > lim);
    same_geometry(mask, out)
}

/// Erosion by a ball of radius `radius_mm`, beyond the volume counting as background (see the module
/// documentation). 0 gives a copy; a negative or non-finite radius is an error.
pub fn erode(mask: &Volume<u8>, radius_mm: f64) -> Result<Volume<u8>, SegError> {
    let r = check_radius("erode radius_mm", radius_mm)?;
    Ok(erode_impl(mask, r, false))
}

/// Closing by a ball of radius `radius_mm` (dilation, then erosion with beyond the volume counting as
/// foreground): fills gaps and notches narrower than about `2 · radius_mm`, never removes a voxel.
pub fn close(mask: &Volume<u8>, radius_mm: f64) -> Result<Volume<u8>, SegError> {
    let r = check_radius("close radius_mm", radius_mm)?;
    let d = dilate(mask, r)?;
    Ok(erode_impl(&d, r, true))
}

/// Opening by a ball of radius `radius_mm` (erosion, then dilation): removes parts thinner than
/// about `2 · radius_mm`, never adds a voxel.
pub fn open(mask: &Volume<u8>, radius_mm: f64) -> Result<Volume<u8>, SegError> {
    let r = check_radius("open radius_mm", radius_mm)?;
    let e = erode_impl(mask, r, false);
    let mut d = dilate(&e, r)?;
    // Dilation of the erosion stays within the mask up to distance round-off; make it exact.
    for (o, &m) in d.data_mut().iter_mut().zip(mask.data()) {
        *o &= u8::from(m != 0);
    }
    Ok(d)
}

/// Fills enclosed cavities: background voxels whose background component (connectivity `conn`) does
/// not touch the border of the volume become foreground. Output 0/1, same geometry.
pub fn fill_cavities(mask: &Volume<u8>, conn: Connectivity) -> Volume<u8> {
    let runs = label_runs(mask, conn, |v| v == 0);
    let [nx, ny, nz] = mask.dims();
    let mut touches = vec![false; runs.sizes.len()];
    for k in 0..nz {
        for j in 0..ny {
            let row = j + ny * k;
            let edge_row = j == 0 || j + 1 == ny || k == 0 || k + 1 == nz;
            for r in runs.row_start[row] as usize..runs.row_start[row + 1] as usize {
                if edge_row || runs.start[r] == 0 || runs.end[r] as usize == nx {
                    touches[runs.label[r] as usize] = true;
                }
            }
        }
    }
    // Background that stays background: the components touching the border.
    let outside = runs.mask_where(|l| touches[l as usize]);
    same_geometry(mask, outside.into_iter().map(|o| 1 - o).collect())
}
