//! Intensity thresholds of a CT volume in Hounsfield units, and the two-layer tissue labelling of the
//! mandible paper (§4.2): cortical bone above +450 HU, spongiosa between +150 and +450 HU.
//!
//! Method: global thresholding (Gonzalez & Woods, *Digital Image Processing*, 4th ed., §10.3). A range
//! is **exclusive below and inclusive above**: voxel value `v` is inside `[min_hu, max_hu]` iff
//! `min_hu < v ≤ max_hu`. So cortical bone is `v > 450` exactly as the paper writes it, spongiosa is
//! `150 < v ≤ 450`, the two never overlap, and a mask at `min_hu = t` is the inside of the
//! marching-cubes surface at iso `t` with [`crate::isosurface::Inside::Above`] (samples strictly above
//! the iso value are inside). Use `f64::INFINITY` / `f64::NEG_INFINITY` for open ends. A NaN bound
//! gives an empty mask.
//!
//! Output masks are `Volume<u8>` of 0 and 1 (labels for [`label_tissues`]) with the input's geometry.
//! Parallel by slice; the result does not depend on the thread count.

use crate::filter::range_bounds;
use crate::seg_error::same_geometry;
use crate::Volume;
use rayon::prelude::*;

/// A range of HU values, `min_hu < v ≤ max_hu` (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HuRange {
    /// Exclusive lower bound (HU).
    pub min_hu: f64,
    /// Inclusive upper bound (HU).
    pub max_hu: f64,
}

impl HuRange {
    /// Everything above `min_hu` (exclusive).
    pub fn above(min_hu: f64) -> Self {
        HuRange { min_hu, max_hu: f64::INFINITY }
    }
    /// The paper's cortical bone: above +450 HU.
    pub fn cortical() -> Self {
        HuRange::above(CORTICAL_MIN_HU)
    }
    /// The paper's spongiosa: +150 to +450 HU.
    pub fn spongiosa() -> Self {
        HuRange { min_hu: SPONGIOSA_MIN_HU, max_hu: CORTICAL_MIN_HU }
    }
    /// Whether value `v` is inside.
    #[inline]
    pub fn contains(&self, v: f64) -> bool {
        v > self.min_hu && v <= self.max_hu
    }
}

/// The paper's lower bound of cortical bone (HU, exclusive).
pub const CORTICAL_MIN_HU: f64 = 450.0;
/// The paper's lower bound of spongiosa (HU, exclusive).
pub const SPONGIOSA_MIN_HU: f64 = 150.0;

/// Label of voxels that are neither layer.
pub const LABEL_BACKGROUND: u8 = 0;
/// Label of spongiosa voxels.
pub const LABEL_SPONGIOSA: u8 = 1;
/// Label of cortical voxels.
pub const LABEL_CORTICAL: u8 = 2;

/// The two bone layers' bounds: spongiosa `spongiosa_min_hu < v ≤ cortical_min_hu`, cortical
/// `cortical_min_hu < v ≤ max_hu`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct TissueThresholds {
    /// Exclusive lower bound of spongiosa (HU). Default +150 (the paper).
    pub spongiosa_min_hu: f64,
    /// Exclusive lower bound of cortical bone and inclusive upper bound of spongiosa (HU). Default
    /// +450 (the paper).
    pub cortical_min_hu: f64,
    /// Inclusive upper bound of cortical bone (HU). Default +∞ (metal and enamel count as cortical;
    /// lower it, e.g. to 3000, to leave metal artefacts out).
    pub max_hu: f64,
}

impl Default for TissueThresholds {
    fn default() -> Self {
        TissueThresholds {
            spongiosa_min_hu: SPONGIOSA_MIN_HU,
            cortical_min_hu: CORTICAL_MIN_HU,
            max_hu: f64::INFINITY,
        }
    }
}

/// Mask (1 inside, 0 outside) of the voxels whose value is in `range`.
pub fn threshold(vol: &Volume<i16>, range: &HuRange) -> Volume<u8> {
    let (lo, hi) = range_bounds(range);
    // `lo < v ≤ hi` for i16 `v` as one unsigned comparison in i16 arithmetic (vectorises to 8 lanes):
    // `v − (lo + 1) ≤ hi − (lo + 1)` with wrapping, after clamping the bounds to the i16 range.
    let a = (lo + 1).clamp(i32::from(i16::MIN), i32::from(i16::MAX) + 1);
    let b = hi.clamp(i32::from(i16::MIN) - 1, i32::from(i16::MAX));
    let ns = vol.dims()[0] * vol.dims()[1];
    let mut out = vec![0u8; vol.len()];
    if a <= b {
        let (base, width) = (a as i16, (b - a) as u16);
        out.par_chunks_mut(ns).zip(vol.data().par_chunks(ns)).for_each(|(o, s)| {
            for (o, &v) in o.iter_mut().zip(s) {
                *o = u8::from((v.wrapping_sub(base) as u16) <= width);
            }
        });
    }
    same_geometry(vol, out)
}

/// Label volume of the two bone layers: [`LABEL_BACKGROUND`], [`LABEL_SPONGIOSA`] or
/// [`LABEL_CORTICAL`] per voxel.
pub fn label_tissues(vol: &Volume<i16>, t: &TissueThresholds) -> Volume<u8> {
    let (s_lo, c_lo) = range_bounds(&HuRange { min_hu: t.spongiosa_min_hu, max_hu: t.cortical_min_hu });
    let (_, c_hi) = range_bounds(&HuRange { min_hu: t.cortical_min_hu, max_hu: t.max_hu });
    let ns = vol.dims()[0] * vol.dims()[1];
    let mut out = vec![0u8; vol.len()];
    out.par_chunks_mut(ns).zip(vol.data().par_chunks(ns)).for_each(|(o, s)| {
        for (o, &v) in o.iter_mut().zip(s) {
            let v = i32::from(v);
            let spong = u8::from(v > s_lo && v <= c_lo);
            let cort = u8::from(v > c_lo && v <= c_hi);
            *o = spong * LABEL_SPONGIOSA + cort * LABEL_CORTICAL;
        }
    });
    same_geometry(vol, out)
}
