//! PNG overlays: the mask's contour drawn in colour on the CT, on the axial, coronal and sagittal
//! slices through the mask's centre, so that a user sees what was segmented.
//!
//! Display: the CT in a bone window (level +500 HU, width 2000 HU, linear grey), pixels square in mm
//! (each axis resampled by nearest neighbour to the finest spacing), superior at the top of coronal
//! and sagittal views, the patient's right on the image's left in axial and coronal views for the
//! usual identity LPS direction (radiological convention: i runs toward the patient's left). Contour:
//! every pixel whose mask value differs from its right or lower neighbour's.

use crate::crop::Crop;
use jawcad_render::{Image, Rgb};
use jawcad_volume::Volume;

/// Bone window level (HU).
pub const BONE_LEVEL_HU: f64 = 500.0;
/// Bone window width (HU).
pub const BONE_WIDTH_HU: f64 = 2000.0;
/// Colour of the contour.
pub const CONTOUR: Rgb = Rgb::new(255, 70, 30);

/// The three overlays (`axial`, `coronal`, `sagittal`) of `mask` (on the voxels of `crop` of `ct`)
/// over `ct`, through the mask's centroid voxel.
pub fn overlays(ct: &Volume<i16>, mask: &Volume<u8>, crop: &Crop) -> Vec<(String, Image)> {
    let [cx, cy, _] = mask.dims();
    let (mut sum, mut n) = ([0.0f64; 3], 0u64);
    for (idx, &m) in mask.data().iter().enumerate() {
        if m != 0 {
            let (i, j, k) = (idx % cx, (idx / cx) % cy, idx / (cx * cy));
            sum[0] += i as f64;
            sum[1] += j as f64;
            sum[2] += k as f64;
            n += 1;
        }
    }
    let n = n.max(1) as f64;
    let centre = [0, 1, 2].map(|a| crop.lo[a] + (sum[a] / n).round() as usize);
    let centre = [0, 1, 2].map(|a| centre[a].min(ct.dims()[a] - 1));
    let mask_at = |i: usize, j: usize, k: usize| -> bool {
        let (l, d) = (crop.lo, crop.dims);
        if i < l[0] || j < l[1] || k < l[2] || i >= l[0] + d[0] || j >= l[1] + d[1] || k >= l[2] + d[2] {
            return false;
        }
        mask.data()[(i - l[0]) + d[0] * ((j - l[1]) + d[1] * (k - l[2]))] != 0
    };
    // (name, fixed axis, horizontal axis, vertical axis, vertical flipped)
    let views =
        [("axial", 2usize, 0usize, 1usize, false), ("coronal", 1, 0, 2, true), ("sagittal", 0, 1, 2, true)];
    let s = ct.spacing();
    let smin = s.iter().copied().fold(f64::INFINITY, f64::min);
    let dims = ct.dims();
    views
        .iter()
        .map(|&(name, fixed, h, v, flip)| {
            let w = ((dims[h] as f64 * s[h] / smin).round() as u32).max(1);
            let ht = ((dims[v] as f64 * s[v] / smin).round() as u32).max(1);
            let voxel = |px: u32, py: u32| -> [usize; 3] {
                let a = ((px as f64 + 0.5) * smin / s[h]).floor() as usize;
                let mut b = ((py as f64 + 0.5) * smin / s[v]).floor() as usize;
                b = b.min(dims[v] - 1);
                if flip {
                    b = dims[v] - 1 - b;
                }
                let mut ijk = [0usize; 3];
                ijk[fixed] = centre[fixed];
                ijk[h] = a.min(dims[h] - 1);
                ijk[v] = b;
                ijk
            };
            let mut img = Image::filled(w, ht, Rgb::BLACK);
            let inside: Vec<bool> = (0..ht)
                .flat_map(|py| (0..w).map(move |px| (px, py)))
                .map(|(px, py)| {
                    let [i, j, k] = voxel(px, py);
                    mask_at(i, j, k)
                })
                .collect();
            for py in 0..ht {
                for px in 0..w {
                    let [i, j, k] = voxel(px, py);
                    let hu = f64::from(ct.data()[ct.linear(i, j, k)]);
                    let g = (((hu - (BONE_LEVEL_HU - BONE_WIDTH_HU / 2.0)) / BONE_WIDTH_HU).clamp(0.0, 1.0)
                        * 255.0)
                        .round() as u8;
                    let at = (py * w + px) as usize;
                    let me = inside[at];
                    let right = if px + 1 < w { inside[at + 1] } else { me };
                    let below = if py + 1 < ht { inside[at + w as usize] } else { me };
                    let c = if me != right || me != below { CONTOUR } else { Rgb::new(g, g, g) };
                    img.set(px as i64, py as i64, c);
                }
            }
            (name.to_string(), img)
        })
        .collect()
}
