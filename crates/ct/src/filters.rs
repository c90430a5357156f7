//! Stage 1: noise reduction and contrast, as in the mandible paper (§2.2): a 3×3 Gaussian (σ = 1.0)
//! then a 3×3 median, each per slice (`jawcad_volume::filter`), and optionally a global histogram
//! equalisation.
//!
//! Equalisation and thresholds: the paper equalises before segmenting, but its thresholds are in HU.
//! An equalisation map `s` is monotone (non-decreasing), so `v > t ⇒ s(v) ≥ s(t)` and
//! `s(v) > s(t) ⇒ v > t`: thresholding the equalised volume at the mapped threshold `s(t)` selects
//! the same voxels as thresholding the HU volume at `t`, except where `s` is flat just above `t`
//! (values merged into one output level), where the HU threshold is the exact one. So jawcad always
//! thresholds in HU; with equalisation on, the map is computed, reported with the mapped thresholds,
//! and used to display the CT in the overlays. Segmentation results do not change.

use jawcad_volume::filter::{
    equalize_histogram, gaussian, median, EqualizeMap, EqualizeOptions, GaussianOptions, MedianOptions,
};
use jawcad_volume::Volume;

/// Options of [`filter_scan`]. Default: the paper's Gaussian and median, no equalisation.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct FilterOptions {
    /// Gaussian smoothing (`None`: skipped).
    pub gaussian: Option<GaussianOptions>,
    /// Median filter, after the Gaussian (`None`: skipped).
    pub median: Option<MedianOptions>,
    /// Histogram equalisation for display (`None`: off). See the module documentation.
    pub equalize: Option<EqualizeOptions>,
}

impl Default for FilterOptions {
    fn default() -> Self {
        FilterOptions {
            gaussian: Some(GaussianOptions::default()),
            median: Some(MedianOptions::default()),
            equalize: None,
        }
    }
}

impl FilterOptions {
    /// No filter at all.
    pub fn none() -> Self {
        FilterOptions { gaussian: None, median: None, equalize: None }
    }
}

/// What [`filter_scan`] did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FilterReport {
    /// Gaussian applied.
    pub gaussian: Option<GaussianOptions>,
    /// Median applied.
    pub median: Option<MedianOptions>,
    /// With equalisation: the thresholds given (HU) and their images under the map.
    pub equalized_thresholds: Vec<[f64; 2]>,
}

/// The filtered volume and, with equalisation on, its map.
#[derive(Clone, Debug)]
pub struct Filtered {
    /// The filtered CT (HU).
    pub volume: Volume<i16>,
    /// The equalisation map of the filtered CT (for display), if asked for.
    pub equalize: Option<EqualizeMap>,
}

/// Applies the filters of `opts` to `vol`; `thresholds_hu` are the thresholds the caller will use,
/// reported through the equalisation map when there is one.
pub fn filter_scan(
    vol: &Volume<i16>,
    opts: &FilterOptions,
    thresholds_hu: &[f64],
) -> (Filtered, FilterReport) {
    let mut cur: Option<Volume<i16>> = None;
    if let Some(g) = &opts.gaussian {
        cur = Some(gaussian(vol, g));
    }
    if let Some(m) = &opts.median {
        cur = Some(median(cur.as_ref().unwrap_or(vol), m));
    }
    let volume = cur.unwrap_or_else(|| vol.clone());
    let equalize = opts.equalize.as_ref().map(|e| equalize_histogram(&volume, e).1);
    let equalized_thresholds = match &equalize {
        Some(map) => thresholds_hu.iter().map(|&t| [t, map.map_hu(t)]).collect(),
        None => Vec::new(),
    };
    let report = FilterReport { gaussian: opts.gaussian, median: opts.median, equalized_thresholds };
    (Filtered { volume, equalize }, report)
}
