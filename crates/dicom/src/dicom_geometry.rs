//! Stacking the slices of one series into a regular LPS grid, after DICOM PS3.3 C.7.6.2.1.1: each
//! slice's plane is given by ImagePositionPatient (the centre of its first pixel) and
//! ImageOrientationPatient (row and column direction cosines); the slice normal is `row × column`.
//!
//! Slices are sorted by their position along the normal (`IPP · normal`), never by InstanceNumber or
//! file name. The steps between consecutive positions are compared with their (lower) median: equal within
//! [`tol::SLICE_SPACING_REL_TOL`] is a regular series; a step of at least
//! [`tol::MISSING_SLICE_STEP_RATIO`] times the median is a gap of missing slices; anything else is
//! uneven spacing. Slices whose positions drift sideways from the normal through the first slice by
//! more than [`tol::GANTRY_TILT_SHIFT_PX`] of a pixel were acquired with a tilted gantry: the
//! volume's grid is then sheared, which `Volume` (orthonormal axes) cannot represent.
//!
//! Resampling (when the options ask for it) keeps every slice's plane and the in-plane pixel grid of the
//! first slice: output voxel `(i, j, k)` is at `IPP₀ + i·Δc·row + j·Δr·col + t_k·normal`, with
//! `t_k` evenly spaced from the first to the last slice at the median step. Its value interpolates
//! linearly between the two slices whose planes bracket `t_k`, each sampled bilinearly at the point's
//! projection along the normal (which undoes the tilt's sideways shift exactly, as ITK's and
//! 3D Slicer's tilt correction do). Points that fall outside an input slice take the pad value.

use crate::DicomError;
use jawcad_core::{tol, Vector3};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// How uneven slice spacing (including missing slices) is handled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum SpacingPolicy {
    /// Refuse uneven spacing and missing slices with [`DicomError::UnevenSpacing`] /
    /// [`DicomError::MissingSlice`] (the default: a missing slice is missing anatomy).
    #[default]
    Refuse,
    /// Stack uneven slices at their mean step as if regular (the largest resulting position error is
    /// reported); missing slices are still refused.
    Accept,
    /// Resample onto an even grid at the median step, interpolating linearly between slices (also
    /// across gaps of missing slices).
    Resample,
}

/// How a gantry-tilted series (slice positions not along the slice normal) is handled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum TiltPolicy {
    /// Shift each slice in its plane back onto the normal through the first slice (bilinear
    /// interpolation), giving an orthogonal grid whose LPS geometry is exact (the default).
    #[default]
    Resample,
    /// Refuse with [`DicomError::GantryTilt`].
    Refuse,
}

/// A gap in the slice positions.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SliceGap {
    /// The slice before the gap.
    pub after: PathBuf,
    /// The gap (mm).
    pub gap_mm: f64,
    /// Slices missing: round(gap / median step) − 1.
    pub n_missing: usize,
}

/// What the slice positions along the normal looked like and what was done.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SpacingReport {
    /// Median step between consecutive slices (mm); SliceThickness (or 1 mm) for one slice.
    pub median_step_mm: f64,
    /// Smallest step (mm).
    pub min_step_mm: f64,
    /// Largest step (mm).
    pub max_step_mm: f64,
    /// Whether every step equals the median within the tolerance.
    pub uniform: bool,
    /// Steps that are uneven but not gaps.
    pub n_uneven_steps: usize,
    /// Gaps of missing slices.
    pub missing: Vec<SliceGap>,
    /// Whether the slices were resampled along the normal.
    pub resampled: bool,
    /// With [`SpacingPolicy::Accept`], the largest distance (mm) between a slice's true position and
    /// where the regular grid puts it; 0 otherwise.
    pub max_position_error_mm: f64,
}

/// Gantry tilt found in the positions.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TiltReport {
    /// Whether the slices drift sideways by more than the tolerance.
    pub detected: bool,
    /// Angle (degrees) between the slice normal and the line from the first to the last slice position.
    pub angle_deg: f64,
    /// Largest sideways offset (mm) of a slice from the normal through the first slice.
    pub max_shift_mm: f64,
    /// GantryDetectorTilt (0018,1120) of the first slice as recorded by the scanner (degrees).
    pub gantry_detector_tilt_deg: Option<f64>,
    /// Whether slices were shifted in their planes to undo the tilt.
    pub resampled: bool,
}

/// What stacking needs from a slice.
pub(crate) struct Placed<'a> {
    pub path: &'a Path,
    pub ipp: Vector3,
}

/// Where the slices go.
pub(crate) struct StackPlan {
    /// Input slice indices in order along the normal.
    pub order: Vec<usize>,
    /// Step of the output grid along the normal (mm).
    pub step_mm: f64,
    /// For each output slice: input slices (positions in `order`) `a`, `b` and the weight of `b`.
    pub sources: Vec<(usize, usize, f64)>,
    /// Sideways offset (along row, along column; mm) of each sorted input slice; all zero when no
    /// tilt is corrected.
    pub shifts: Vec<[f64; 2]>,
    /// Whether the stacked input slices must be resampled (tilt or spacing).
    pub resample: bool,
    pub spacing: SpacingReport,
    pub tilt: TiltReport,
}

/// The lower median: of an even count, the smaller middle value, so that with two steps, one of them
/// a gap, the regular one is the reference (an average would make neither look regular).
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[(v.len() - 1) / 2]
}

/// Sorts and checks the slice positions; `row`, `col` are the unit in-plane directions, `pixel_mm` the
/// smaller pixel spacing, `thickness` the first slice's SliceThickness.
#[allow(clippy::too_many_arguments)]
pub(crate) fn plan(
    dir: &Path,
    slices: &[Placed<'_>],
    row: Vector3,
    col: Vector3,
    pixel_mm: f64,
    thickness: Option<f64>,
    gantry_tilt: Option<f64>,
    spacing: SpacingPolicy,
    tilt: TiltPolicy,
) -> Result<StackPlan, DicomError> {
    let normal = row.cross(&col);
    let n = slices.len();
    let mut order: Vec<usize> = (0..n).collect();
    let d_of = |i: usize| slices[i].ipp.dot(&normal);
    order.sort_by(|&a, &b| d_of(a).total_cmp(&d_of(b)).then_with(|| slices[a].path.cmp(slices[b].path)));
    let d: Vec<f64> = order.iter().map(|&i| d_of(i)).collect();
    let path = |k: usize| slices[order[k]].path;
    for k in 1..n {
        if d[k] - d[k - 1] < tol::SLICE_POSITION_EPS_MM {
            return Err(DicomError::DuplicateSlice {
                path: path(k).to_path_buf(),
                other: path(k - 1).to_path_buf(),
                position_mm: d[k],
            });
        }
    }
    let steps: Vec<f64> = d.windows(2).map(|w| w[1] - w[0]).collect();
    let med = if n > 1 {
        median(&mut steps.clone())
    } else {
        thickness.filter(|t| t.is_finite() && *t > 0.0).unwrap_or(1.0)
    };
    let mut missing = Vec::new();
    let mut first_uneven = None;
    let mut n_uneven = 0;
    for (k, &g) in steps.iter().enumerate() {
        if (g - med).abs() <= tol::SLICE_SPACING_REL_TOL * med {
            continue;
        }
        if g >= tol::MISSING_SLICE_STEP_RATIO * med {
            missing.push((k, g));
        } else {
            n_uneven += 1;
            first_uneven.get_or_insert((k, g));
        }
    }
    let gaps: Vec<SliceGap> = missing
        .iter()
        .map(|&(k, g)| SliceGap {
            after: path(k).to_path_buf(),
            gap_mm: g,
            n_missing: ((g / med).round() as usize).saturating_sub(1).max(1),
        })
        .collect();
    if spacing != SpacingPolicy::Resample {
        if let Some(&(k, g)) = missing.first() {
            return Err(DicomError::MissingSlice {
                path: path(k).to_path_buf(),
                next: path(k + 1).to_path_buf(),
                gap_mm: g,
                step_mm: med,
                n_missing: gaps[0].n_missing,
            });
        }
    }
    if spacing == SpacingPolicy::Refuse {
        if let Some((k, g)) = first_uneven {
            return Err(DicomError::UnevenSpacing {
                path: path(k).to_path_buf(),
                next: path(k + 1).to_path_buf(),
                gap_mm: g,
                step_mm: med,
            });
        }
    }
    let uniform = missing.is_empty() && n_uneven == 0;

    // Tilt: sideways offsets from the normal through the first slice.
    let p0 = slices[order[0]].ipp;
    let mut shifts: Vec<[f64; 2]> = order
        .iter()
        .map(|&i| {
            let o = slices[i].ipp - p0;
            let o = o - normal * o.dot(&normal);
            [o.dot(&row), o.dot(&col)]
        })
        .collect();
    let max_shift = shifts.iter().map(|s| s[0].hypot(s[1])).fold(0.0, f64::max);
    let detected = max_shift > tol::GANTRY_TILT_SHIFT_PX * pixel_mm;
    let angle_deg = if n > 1 {
        let s = shifts[n - 1];
        s[0].hypot(s[1]).atan2(d[n - 1] - d[0]).to_degrees()
    } else {
        0.0
    };
    if detected && tilt == TiltPolicy::Refuse {
        return Err(DicomError::GantryTilt {
            path: dir.to_path_buf(),
            tilt_deg: angle_deg,
            shift_mm: max_shift,
        });
    }
    if !detected {
        shifts.iter_mut().for_each(|s| *s = [0.0, 0.0]);
    }

    let along = !uniform && spacing == SpacingPolicy::Resample;
    let (step_mm, sources, max_err) = if n == 1 {
        (med, vec![(0, 0, 0.0)], 0.0)
    } else if along {
        let span = d[n - 1] - d[0];
        let n_out = ((span / med).round() as usize).max(1) + 1;
        let step = span / (n_out - 1) as f64;
        let mut src = Vec::with_capacity(n_out);
        let mut a = 0;
        for k in 0..n_out {
            let t = if k + 1 == n_out { d[n - 1] } else { d[0] + k as f64 * step };
            while a + 2 < n && d[a + 1] <= t {
                a += 1;
            }
            let w = ((t - d[a]) / (d[a + 1] - d[a])).clamp(0.0, 1.0);
            src.push((a, a + 1, w));
        }
        (step, src, 0.0)
    } else {
        let step = (d[n - 1] - d[0]) / (n - 1) as f64;
        let err = (0..n).map(|k| (d[k] - d[0] - k as f64 * step).abs()).fold(0.0, f64::max);
        (step, (0..n).map(|k| (k, k, 0.0)).collect(), err)
    };
    let resample = along || detected;
    Ok(StackPlan {
        order,
        step_mm,
        sources,
        shifts,
        resample,
        spacing: SpacingReport {
            median_step_mm: med,
            min_step_mm: steps.iter().copied().fold(f64::INFINITY, f64::min).min(med),
            max_step_mm: steps.iter().copied().fold(0.0, f64::max).max(if n == 1 { med } else { 0.0 }),
            uniform,
            n_uneven_steps: n_uneven,
            missing: gaps,
            resampled: along,
            max_position_error_mm: if spacing == SpacingPolicy::Accept { max_err } else { 0.0 },
        },
        tilt: TiltReport {
            detected,
            angle_deg,
            max_shift_mm: max_shift,
            gantry_detector_tilt_deg: gantry_tilt,
            resampled: detected,
        },
    })
}

/// Bilinear sample of one slice (`cols` × `rows`, i fastest) at continuous pixel index (x, y); `None`
/// outside the slice's pixel centres.
#[inline]
fn bilinear(s: &[i16], cols: usize, rows: usize, x: f64, y: f64) -> Option<f64> {
    // Within a micro-pixel of the edge counts as on it (positions carry round-off).
    let eps = 1e-6;
    if !(x >= -eps && y >= -eps && x <= (cols - 1) as f64 + eps && y <= (rows - 1) as f64 + eps) {
        return None;
    }
    let x = x.clamp(0.0, (cols - 1) as f64);
    let y = y.clamp(0.0, (rows - 1) as f64);
    let (i0, j0) =
        ((x.floor() as usize).min(cols.saturating_sub(2)), (y.floor() as usize).min(rows.saturating_sub(2)));
    let (i1, j1) = ((i0 + 1).min(cols - 1), (j0 + 1).min(rows - 1));
    let (fx, fy) = (x - i0 as f64, y - j0 as f64);
    let v = |i: usize, j: usize| s[i + cols * j] as f64;
    let top = v(i0, j0) * (1.0 - fx) + v(i1, j0) * fx;
    let bot = v(i0, j1) * (1.0 - fx) + v(i1, j1) * fx;
    Some(top * (1.0 - fy) + bot * fy)
}

/// Resamples the sorted input stack `input` (`cols·rows` per slice) by the plan; `spacing_px` is
/// (column spacing Δc, row spacing Δr) in mm.
pub(crate) fn resample(
    input: &[i16],
    cols: usize,
    rows: usize,
    spacing_px: [f64; 2],
    plan: &StackPlan,
    pad_hu: i16,
) -> Vec<i16> {
    let plane = cols * rows;
    let mut out = vec![0i16; plane * plan.sources.len()];
    out.par_chunks_mut(plane).zip(plan.sources.par_iter()).for_each(|(o, &(a, b, w))| {
        let sample = |k: usize, i: usize, j: usize| -> Option<f64> {
            let s = &input[k * plane..(k + 1) * plane];
            let [sx, sy] = plan.shifts[k];
            if sx == 0.0 && sy == 0.0 {
                return Some(s[i + cols * j] as f64);
            }
            bilinear(s, cols, rows, i as f64 - sx / spacing_px[0], j as f64 - sy / spacing_px[1])
        };
        for j in 0..rows {
            for i in 0..cols {
                let va = if w < 1.0 { sample(a, i, j) } else { Some(0.0) };
                let vb = if w > 0.0 { sample(b, i, j) } else { Some(0.0) };
                o[i + cols * j] = match (va, vb) {
                    (Some(x), Some(y)) => {
                        let v = if w <= 0.0 {
                            x
                        } else if w >= 1.0 {
                            y
                        } else {
                            x * (1.0 - w) + y * w
                        };
                        v.round().clamp(i16::MIN as f64, i16::MAX as f64) as i16
                    }
                    _ => pad_hu,
                };
            }
        }
    });
    out
}
