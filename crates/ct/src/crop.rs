//! Cropping a CT to the box that can hold bone, and putting results back on the scan's grid.
//!
//! Why it is exact: the paper's filters are a 3×3 Gaussian (a weighted mean with positive weights) and
//! a 3×3 median, each per slice. Both outputs are at most the maximum of the 3×3 window, so a voxel
//! can rise above a threshold `t` after both filters only if some voxel within two voxels of it, in
//! its slice, was above `t` before. Cropping to the box of the voxels above `t`, padded by
//! [`CROP_PAD_VOX`] voxels (more than the two voxels the filters reach plus the two whose values the
//! crop's replicated edge can change), gives the same filtered values above `t` as filtering the
//! whole scan, and nothing above `t` is lost. Everything after the filters (thresholds at or above
//! `t`, components, morphology, marching cubes) then runs on the crop. Positions stay in patient LPS:
//! the crop's origin is the LPS position of its first voxel.

use jawcad_volume::{Volume, VolumeError};
use rayon::prelude::*;

/// Voxels of padding around the box of the voxels above the lowest threshold used.
pub const CROP_PAD_VOX: usize = 6;

/// A box of voxels of a scan: `lo` (inclusive) and `dims`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Crop {
    /// First voxel (i, j, k) of the box in the scan.
    pub lo: [usize; 3],
    /// Voxel counts of the box.
    pub dims: [usize; 3],
}

/// The box of the voxels above `t`, padded by `pad` voxels along i and j and `pad` along k (clamped
/// to the scan); `None` when no voxel is above `t`.
pub fn box_above(vol: &Volume<i16>, t: i16, pad: usize) -> Option<Crop> {
    let [nx, ny, nz] = vol.dims();
    let data = vol.data();
    // Per slice: (i_min, i_max, j_min, j_max), found row by row with a vectorised max first.
    let per_slice: Vec<Option<[usize; 4]>> = (0..nz)
        .into_par_iter()
        .map(|k| {
            let mut b: Option<[usize; 4]> = None;
            for j in 0..ny {
                let row = &data[nx * (j + ny * k)..][..nx];
                if row.iter().copied().fold(i16::MIN, i16::max) <= t {
                    continue;
                }
                let first = row.iter().position(|&v| v > t).unwrap_or(0);
                let last = row.iter().rposition(|&v| v > t).unwrap_or(nx - 1);
                b = Some(match b {
                    None => [first, last, j, j],
                    Some([a, c, d, _]) => [a.min(first), c.max(last), d, j],
                });
            }
            b
        })
        .collect();
    let mut acc: Option<[usize; 6]> = None;
    for (k, b) in per_slice.iter().enumerate() {
        if let Some([i0, i1, j0, j1]) = *b {
            acc = Some(match acc {
                None => [i0, i1, j0, j1, k, k],
                Some(a) => [a[0].min(i0), a[1].max(i1), a[2].min(j0), a[3].max(j1), a[4], k],
            });
        }
    }
    let a = acc?;
    let lo = [a[0].saturating_sub(pad), a[2].saturating_sub(pad), a[4].saturating_sub(pad)];
    let hi = [(a[1] + pad).min(nx - 1), (a[3] + pad).min(ny - 1), (a[5] + pad).min(nz - 1)];
    Some(Crop { lo, dims: [hi[0] - lo[0] + 1, hi[1] - lo[1] + 1, hi[2] - lo[2] + 1] })
}

/// The voxels of `vol` in `crop`, as a volume whose geometry places them where they are in the scan.
pub fn crop_volume<T: Copy + Send + Sync>(vol: &Volume<T>, crop: &Crop) -> Result<Volume<T>, VolumeError> {
    let [nx, ny, _] = vol.dims();
    let [cx, cy, cz] = crop.dims;
    let data = vol.data();
    let mut out = Vec::with_capacity(cx * cy * cz);
    for k in 0..cz {
        for j in 0..cy {
            let start = crop.lo[0] + nx * (crop.lo[1] + j + ny * (crop.lo[2] + k));
            out.extend_from_slice(&data[start..start + cx]);
        }
    }
    let origin = vol.index_to_lps([crop.lo[0] as f64, crop.lo[1] as f64, crop.lo[2] as f64]);
    Volume::from_data(crop.dims, vol.spacing(), origin, *vol.direction(), out)
}

/// `part` (the voxels of `crop`) put back on the grid of `like` (the scan), `fill` elsewhere.
pub fn uncrop<T: Copy, U>(
    part: &Volume<T>,
    crop: &Crop,
    like: &Volume<U>,
    fill: T,
) -> Result<Volume<T>, VolumeError>
where
    U: Copy,
{
    let [nx, ny, nz] = like.dims();
    let mut out = vec![fill; nx * ny * nz];
    let [cx, cy, cz] = crop.dims;
    let src = part.data();
    for k in 0..cz {
        for j in 0..cy {
            let dst = crop.lo[0] + nx * (crop.lo[1] + j + ny * (crop.lo[2] + k));
            out[dst..dst + cx].copy_from_slice(&src[cx * (j + cy * k)..][..cx]);
        }
    }
    Volume::from_data(like.dims(), like.spacing(), like.origin(), *like.direction(), out)
}
