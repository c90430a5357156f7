//! Noise reduction and contrast filters of a CT volume, as in the mandible paper (§2.2): a 3×3 Gaussian
//! (σ = 1.0) then a 3×3 median, each applied to every axial slice on its own, and a global histogram
//! equalisation "applied consistently to all image slices".
//!
//! Methods:
//! - Gaussian: the sampled kernel `w(t) = exp(−t²/(2σ²))`, `|t| ≤ radius`, normalised to sum 1,
//!   applied separably along i, j (and k for [`FilterScope::Volume3d`]) in `f32`, rounded to the
//!   nearest integer (ties to even) and clamped to `i16` (Gonzalez & Woods, *Digital Image Processing*, 4th ed., §3.5).
//!   This equals `scipy.ndimage.gaussian_filter(x, sigma, truncate=radius/sigma, mode="nearest")` on
//!   `float64` input, rounded (checked in `tests/seg_filter.rs`).
//! - Median: radius 1 in a slice uses the exact 9-sample median of Smith (1996, "Implementing median
//!   filters in XC4000E FPGAs", Xilinx XCELL 23): sort each column of three, then the median of the
//!   maximum of the lows, the median of the middles and the minimum of the highs — 19 min/max per
//!   voxel, branch-free, vectorised along rows. Other radii and 3-D windows sort a reused buffer
//!   (`select_nth_unstable`): exact, slower.
//! - Histogram equalisation: the classic cumulative-histogram map (Gonzalez & Woods §3.3.1),
//!   `s(v) = round((L − 1) · (cdf(v) − cdf_min) / (n − cdf_min))` over the exact histogram of the
//!   `i16` values (one bin per HU), rescaled to an output range in HU-like units. The map is monotone
//!   non-decreasing and returned ([`EqualizeMap`]), so that HU thresholds can be carried through it.
//!
//! Edges: samples beyond the volume replicate the nearest edge voxel (scipy's `mode="nearest"`; for
//! radius 1 this is also scipy's default `mode="reflect"`).
//!
//! Frames: everything is in voxel index space; the geometry of the output is that of the input.
//! Work is split by slice with rayon; every output voxel is computed by the same arithmetic whatever
//! the thread count, so results are byte-identical.

use crate::seg_error::same_geometry;
use crate::threshold::HuRange;
use crate::Volume;
use rayon::prelude::*;

/// Whether a filter works on each axial slice alone or on the 3-D neighbourhood.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum FilterScope {
    /// Each k-slice (the i–j plane, axial for a usual CT) is filtered on its own, as in the paper.
    PerSlice,
    /// The window extends along k too (a cube of `2·radius + 1` voxels).
    Volume3d,
}

/// Options of [`gaussian`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct GaussianOptions {
    /// Standard deviation in voxels (along every axis of the window). Default 1.0 (the paper's σ).
    pub sigma_vox: f64,
    /// Half-width of the window in voxels. Default 1 (a 3×3 window, the paper's).
    pub radius_vox: usize,
    /// Per slice (default, the paper) or 3-D.
    pub scope: FilterScope,
}

impl Default for GaussianOptions {
    fn default() -> Self {
        GaussianOptions { sigma_vox: 1.0, radius_vox: 1, scope: FilterScope::PerSlice }
    }
}

/// Options of [`median`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct MedianOptions {
    /// Half-width of the window in voxels. Default 1 (3×3, the paper's).
    pub radius_vox: usize,
    /// Per slice (default, the paper) or 3-D.
    pub scope: FilterScope,
}

impl Default for MedianOptions {
    fn default() -> Self {
        MedianOptions { radius_vox: 1, scope: FilterScope::PerSlice }
    }
}

/// Over which voxels the equalisation histogram is gathered.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum EqualizeScope {
    /// One histogram over every slice, one map for the whole volume (the paper: "applied
    /// consistently to all image slices").
    Global,
}

/// Options of [`equalize_histogram`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct EqualizeOptions {
    /// Number of output grey levels `L`. Default 4096 (12 bits, a CT's usual depth). At least 2.
    pub bins: usize,
    /// Histogram scope. Default [`EqualizeScope::Global`].
    pub scope: EqualizeScope,
    /// Only voxels in this range enter the histogram (`None`: all). Voxels below it map to the lowest
    /// output value and above it to the highest. A CT's histogram is dominated by air; leaving air out
    /// (e.g. `min_hu: -200`) spends the output levels on tissue.
    pub hist_range: Option<HuRange>,
    /// Output range `[low, high]` in HU-like units (`None`: the range of the histogrammed input values,
    /// so that output voxels stay on a HU-like scale).
    pub output_range: Option<[i16; 2]>,
}

impl Default for EqualizeOptions {
    fn default() -> Self {
        EqualizeOptions { bins: 4096, scope: EqualizeScope::Global, hist_range: None, output_range: None }
    }
}

/// The monotone (non-decreasing) map of a histogram equalisation, input HU → output value.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct EqualizeMap {
    /// Lowest input value with an entry in the table; lower inputs map to `lut[0]`.
    pub input_min: i16,
    /// `lut[v − input_min]` is the output of input value `v`; inputs above the table map to its last entry.
    pub lut: Vec<i16>,
    /// Voxels that entered the histogram.
    pub n_histogram: u64,
}

impl EqualizeMap {
    /// Output value of input value `v` (HU).
    #[inline]
    pub fn apply(&self, v: i16) -> i16 {
        let d = i32::from(v) - i32::from(self.input_min);
        if d <= 0 {
            self.lut[0]
        } else {
            self.lut[(d as usize).min(self.lut.len() - 1)]
        }
    }

    /// Output value of a HU value (rounded down to an integer HU first: voxels are integers).
    pub fn map_hu(&self, hu: f64) -> f64 {
        f64::from(self.apply(hu_floor(hu)))
    }

    /// The range of output values to threshold an equalised volume with, for an input range in HU
    /// (see [`crate::threshold::threshold`]: `min < v ≤ max`). Every voxel in `range` before
    /// equalisation is in the returned range after it; the converse holds except where the map is
    /// flat (input values that share an output level cannot be told apart any more).
    pub fn map_range(&self, range: &HuRange) -> HuRange {
        // v > min ⇔ v ≥ floor(min) + 1 =: a  ⇒  s(v) ≥ s(a)  ⇔  s(v) > s(a) − 0.5 (integer outputs).
        let min_hu = if range.min_hu == f64::NEG_INFINITY {
            f64::NEG_INFINITY
        } else {
            let a = (hu_floor(range.min_hu) as i32 + 1).min(i16::MAX as i32) as i16;
            f64::from(self.apply(a)) - 0.5
        };
        let max_hu = if range.max_hu == f64::INFINITY { f64::INFINITY } else { self.map_hu(range.max_hu) };
        HuRange { min_hu, max_hu }
    }
}

/// `floor(hu)` clamped to `i16` (NaN → 0, documented at the callers through `HuRange`).
fn hu_floor(hu: f64) -> i16 {
    hu.floor().clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
}

/// The normalised sampled Gaussian `w[t]`, `t = 0..=radius` (one side; symmetric).
fn gaussian_kernel(sigma: f64, radius: usize) -> Vec<f32> {
    let w: Vec<f64> = (0..=radius).map(|t| (-((t * t) as f64) / (2.0 * sigma * sigma)).exp()).collect();
    let sum: f64 = w[0] + 2.0 * w[1..].iter().sum::<f64>();
    w.iter().map(|x| (x / sum) as f32).collect()
}

#[inline]
fn clamp_idx(i: isize, n: usize) -> usize {
    i.clamp(0, n as isize - 1) as usize
}

/// Smooths a row: `dst[i] = Σ_t w[|t|] · src[clamp(i + t)]`.
#[inline]
fn smooth_row<T: Copy + Into<f32>>(src: &[T], dst: &mut [f32], w: &[f32]) {
    let n = src.len();
    let r = w.len() - 1;
    let at = |i: isize| -> f32 { src[clamp_idx(i, n)].into() };
    if r == 1 && n >= 3 {
        let (w0, w1) = (w[0], w[1]);
        dst[0] = w0 * src[0].into() + w1 * (src[0].into() + src[1].into());
        for i in 1..n - 1 {
            dst[i] = w0 * src[i].into() + w1 * (src[i - 1].into() + src[i + 1].into());
        }
        dst[n - 1] = w0 * src[n - 1].into() + w1 * (src[n - 2].into() + src[n - 1].into());
        return;
    }
    for (i, d) in dst.iter_mut().enumerate() {
        let ii = i as isize;
        let mut acc = w[0] * at(ii);
        for (t, &wt) in w.iter().enumerate().skip(1) {
            acc += wt * (at(ii - t as isize) + at(ii + t as isize));
        }
        *d = acc;
    }
}

/// Smooths along the line index `l` of `lines` rows of length `len` held in `src`: `dst` row `l`
/// is `Σ_t w[|t|] · src row clamp(l + t)`. Vectorised along the row.
fn smooth_across_rows(src: &[f32], dst: &mut [f32], len: usize, w: &[f32]) {
    let lines = src.len() / len;
    let r = w.len() - 1;
    for l in 0..lines {
        let out = &mut dst[l * len..(l + 1) * len];
        let centre = &src[l * len..(l + 1) * len];
        for (o, &c) in out.iter_mut().zip(centre) {
            *o = w[0] * c;
        }
        for (t, &wt) in w.iter().enumerate().take(r + 1).skip(1) {
            let a = clamp_idx(l as isize - t as isize, lines);
            let b = clamp_idx(l as isize + t as isize, lines);
            let ra = &src[a * len..(a + 1) * len];
            let rb = &src[b * len..(b + 1) * len];
            for ((o, &x), &y) in out.iter_mut().zip(ra).zip(rb) {
                *o += wt * (x + y);
            }
        }
    }
}

/// Rounds to the nearest integer (ties to even) and saturates to `i16`, by the float "magic number"
/// (adding 1.5·2²³ leaves the rounded integer in the low mantissa bits). `f32::round` is a library
/// call and a saturating `as` a scalar conversion on baseline x86-64 (no SSE4.1); this form is plain
/// float and integer arithmetic that the compiler vectorises.
#[inline]
fn to_i16(x: f32) -> i16 {
    const MAGIC: f32 = 12_582_912.0; // 1.5 · 2²³
                                     // NaN cannot occur (finite weights and inputs); clamp keeps |x| far below 2²² where the trick holds.
    let y = x.clamp(-32768.0, 32767.0) + MAGIC;
    (y.to_bits() as i32 - MAGIC.to_bits() as i32) as i16
}

/// Gaussian smoothing (see the module documentation). A `sigma_vox` that is not finite and positive,
/// or a radius of 0, returns an unchanged copy.
pub fn gaussian(vol: &Volume<i16>, opts: &GaussianOptions) -> Volume<i16> {
    if !(opts.sigma_vox.is_finite() && opts.sigma_vox > 0.0) || opts.radius_vox == 0 {
        return vol.clone();
    }
    let w = gaussian_kernel(opts.sigma_vox, opts.radius_vox);
    let [nx, ny, nz] = vol.dims();
    let ns = nx * ny;
    let src = vol.data();
    match opts.scope {
        FilterScope::PerSlice => {
            let mut out = vec![0i16; vol.len()];
            let r = w.len() - 1;
            out.par_chunks_mut(ns).zip(src.par_chunks(ns)).for_each_init(
                || (vec![0f32; ns], vec![0f32; nx]),
                |(a, acc), (o, s)| {
                    for (srow, arow) in s.chunks_exact(nx).zip(a.chunks_exact_mut(nx)) {
                        smooth_row(srow, arow, &w);
                    }
                    // Along j, one output row at a time, straight into i16.
                    for (j, orow) in o.chunks_exact_mut(nx).enumerate() {
                        let c = &a[j * nx..(j + 1) * nx];
                        if r == 1 {
                            let ra = &a[clamp_idx(j as isize - 1, ny) * nx..][..nx];
                            let rb = &a[clamp_idx(j as isize + 1, ny) * nx..][..nx];
                            let (w0, w1) = (w[0], w[1]);
                            for (((o, &x), &p), &q) in orow.iter_mut().zip(c).zip(ra).zip(rb) {
                                *o = to_i16(w0 * x + w1 * (p + q));
                            }
                            continue;
                        }
                        for (x, &y) in acc.iter_mut().zip(c) {
                            *x = w[0] * y;
                        }
                        for (t, &wt) in w.iter().enumerate().take(r + 1).skip(1) {
                            let ja = clamp_idx(j as isize - t as isize, ny);
                            let jb = clamp_idx(j as isize + t as isize, ny);
                            let (ra, rb) = (&a[ja * nx..(ja + 1) * nx], &a[jb * nx..(jb + 1) * nx]);
                            for ((x, &p), &q) in acc.iter_mut().zip(ra).zip(rb) {
                                *x += wt * (p + q);
                            }
                        }
                        for (o, &x) in orow.iter_mut().zip(acc.iter()) {
                            *o = to_i16(x);
                        }
                    }
                },
            );
            same_geometry(vol, out)
        }
        FilterScope::Volume3d => {
            // Chunks of CHUNK output slices; each computes the in-plane passes of the slices it
            // needs (its own and `r` on each side) into a local buffer, then the pass along k
            // straight into i16. A slice's in-plane result is the same whichever chunk computes it.
            const CHUNK: usize = 8;
            let r = w.len() - 1;
            let mut out = vec![0i16; vol.len()];
            out.par_chunks_mut(ns * CHUNK).enumerate().for_each(|(c, o)| {
                let k0 = c * CHUNK;
                let k1 = k0 + o.len() / ns;
                let lo = k0.saturating_sub(r);
                let hi = (k1 + r).min(nz);
                let mut planes = vec![0f32; (hi - lo) * ns];
                let mut a = vec![0f32; ns];
                for k in lo..hi {
                    let s = &src[k * ns..(k + 1) * ns];
                    for (srow, arow) in s.chunks_exact(nx).zip(a.chunks_exact_mut(nx)) {
                        smooth_row(srow, arow, &w);
                    }
                    smooth_across_rows(&a, &mut planes[(k - lo) * ns..(k - lo + 1) * ns], nx, &w);
                }
                let plane = |k: usize| &planes[(k - lo) * ns..(k - lo + 1) * ns];
                let mut acc = vec![0f32; ns];
                for k in k0..k1 {
                    for (x, &y) in acc.iter_mut().zip(plane(k)) {
                        *x = w[0] * y;
                    }
                    for (t, &wt) in w.iter().enumerate().take(r + 1).skip(1) {
                        let pa = plane(clamp_idx(k as isize - t as isize, nz));
                        let pb = plane(clamp_idx(k as isize + t as isize, nz));
                        for ((x, &p), &q) in acc.iter_mut().zip(pa).zip(pb) {
                            *x += wt * (p + q);
                        }
                    }
                    for (o, &x) in o[(k - k0) * ns..(k - k0 + 1) * ns].iter_mut().zip(acc.iter()) {
                        *o = to_i16(x);
                    }
                }
            });
            same_geometry(vol, out)
        }
    }
}

#[inline]
fn sort3(a: i16, b: i16, c: i16) -> (i16, i16, i16) {
    let (lo, hi) = (a.min(b), a.max(b));
    let (mid, hi) = (hi.min(c), hi.max(c));
    let (lo, mid) = (lo.min(mid), lo.max(mid));
    (lo, mid, hi)
}

#[inline]
fn med3(a: i16, b: i16, c: i16) -> i16 {
    a.max(b).min(a.min(b).max(c))
}

/// The exact 3×3 median of one slice with replicated edges (Smith 1996; see the module docs).
fn median3x3_slice(s: &[i16], o: &mut [i16], nx: usize, ny: usize, scratch: &mut [Vec<i16>; 3]) {
    let [lo, mi, hi] = scratch;
    // Padded by one column on each side (replicated), so the row loop has no branches.
    for j in 0..ny {
        let ra = &s[clamp_idx(j as isize - 1, ny) * nx..][..nx];
        let rb = &s[j * nx..][..nx];
        let rc = &s[clamp_idx(j as isize + 1, ny) * nx..][..nx];
        for i in 0..nx {
            let (l, m, h) = sort3(ra[i], rb[i], rc[i]);
            lo[i + 1] = l;
            mi[i + 1] = m;
            hi[i + 1] = h;
        }
        lo[0] = lo[1];
        mi[0] = mi[1];
        hi[0] = hi[1];
        lo[nx + 1] = lo[nx];
        mi[nx + 1] = mi[nx];
        hi[nx + 1] = hi[nx];
        let out = &mut o[j * nx..][..nx];
        for i in 0..nx {
            let mx_lo = lo[i].max(lo[i + 1]).max(lo[i + 2]);
            let md_mi = med3(mi[i], mi[i + 1], mi[i + 2]);
            let mn_hi = hi[i].min(hi[i + 1]).min(hi[i + 2]);
            out[i] = med3(mx_lo, md_mi, mn_hi);
        }
    }
}

/// Median of a general window by selection in a reused buffer; `rk` is the half-width along k
/// (0 for a slice).
fn median_general_slice(vol: &Volume<i16>, k: usize, r: usize, rk: usize, o: &mut [i16], buf: &mut Vec<i16>) {
    let [nx, ny, nz] = vol.dims();
    let d = vol.data();
    let (r, rk) = (r as isize, rk as isize);
    for j in 0..ny {
        for i in 0..nx {
            buf.clear();
            for dk in -rk..=rk {
                let kk = clamp_idx(k as isize + dk, nz);
                for dj in -r..=r {
                    let jj = clamp_idx(j as isize + dj, ny);
                    let row = &d[nx * (jj + ny * kk)..][..nx];
                    for di in -r..=r {
                        buf.push(row[clamp_idx(i as isize + di, nx)]);
                    }
                }
            }
            let mid = buf.len() / 2;
            let (_, m, _) = buf.select_nth_unstable(mid);
            o[i + nx * j] = *m;
        }
    }
}

/// Median filtering (see the module documentation). A radius of 0 returns an unchanged copy.
pub fn median(vol: &Volume<i16>, opts: &MedianOptions) -> Volume<i16> {
    let r = opts.radius_vox;
    if r == 0 {
        return vol.clone();
    }
    let [nx, ny, _] = vol.dims();
    let ns = nx * ny;
    let mut out = vec![0i16; vol.len()];
    match (opts.scope, r) {
        (FilterScope::PerSlice, 1) => {
            out.par_chunks_mut(ns).zip(vol.data().par_chunks(ns)).for_each_init(
                || [vec![0i16; nx + 2], vec![0i16; nx + 2], vec![0i16; nx + 2]],
                |scratch, (o, s)| median3x3_slice(s, o, nx, ny, scratch),
            );
        }
        (scope, _) => {
            let rk = if scope == FilterScope::Volume3d { r } else { 0 };
            out.par_chunks_mut(ns).enumerate().for_each_init(Vec::new, |buf, (k, o)| {
                median_general_slice(vol, k, r, rk, o, buf);
            });
        }
    }
    same_geometry(vol, out)
}

/// Global histogram equalisation (see the module documentation). Returns the equalised volume and its
/// map. `bins` below 2 is taken as 2; an empty histogram (no voxel in `hist_range`) gives the identity
/// map.
pub fn equalize_histogram(vol: &Volume<i16>, opts: &EqualizeOptions) -> (Volume<i16>, EqualizeMap) {
    const OFF: i32 = 32768;
    let (lo_ok, hi_ok) = match &opts.hist_range {
        Some(r) => range_bounds(r),
        None => (i32::MIN, i32::MAX),
    };
    // Exact histogram, one bin per i16 value; per-slice partial histograms summed in slice order.
    let ns = vol.dims()[0] * vol.dims()[1];
    // Integer counts: the sum does not depend on how rayon splits the work.
    let hist = vol
        .data()
        .par_chunks(ns)
        .fold(
            || vec![0u64; 65536],
            |mut h, s| {
                for &v in s {
                    let v = i32::from(v);
                    if v > lo_ok && v <= hi_ok {
                        h[(v + OFF) as usize] += 1;
                    }
                }
                h
            },
        )
        .reduce(
            || vec![0u64; 65536],
            |mut a, b| {
                for (x, y) in a.iter_mut().zip(b) {
                    *x += y;
                }
                a
            },
        );
    let n: u64 = hist.iter().sum();
    let first = hist.iter().position(|&c| c > 0);
    let last = hist.iter().rposition(|&c| c > 0);
    let (Some(first), Some(last)) = (first, last) else {
        let identity =
            EqualizeMap { input_min: i16::MIN, lut: (i16::MIN..=i16::MAX).collect(), n_histogram: 0 };
        return (vol.clone(), identity);
    };
    let in_min = (first as i32 - OFF) as i16;
    let in_max = (last as i32 - OFF) as i16;
    let [out_lo, out_hi] = opts.output_range.unwrap_or([in_min, in_max]);
    let levels = opts.bins.max(2) as f64;
    let cdf_min = hist[first] as f64;
    let denom = (n as f64 - cdf_min).max(1.0);
    let mut lut = Vec::with_capacity(last - first + 1);
    let mut cum = 0u64;
    for &c in &hist[first..=last] {
        cum += c;
        let s = ((levels - 1.0) * (cum as f64 - cdf_min) / denom).round();
        let out = f64::from(out_lo) + s * (f64::from(out_hi) - f64::from(out_lo)) / (levels - 1.0);
        lut.push(out.round().clamp(-32768.0, 32767.0) as i16);
    }
    let map = EqualizeMap { input_min: in_min, lut, n_histogram: n };
    let full: Vec<i16> = (i16::MIN..=i16::MAX).map(|v| map.apply(v)).collect();
    let mut out = vec![0i16; vol.len()];
    out.par_chunks_mut(ns).zip(vol.data().par_chunks(ns)).for_each(|(o, s)| {
        for (o, &v) in o.iter_mut().zip(s) {
            *o = full[(i32::from(v) + OFF) as usize];
        }
    });
    (same_geometry(vol, out), map)
}

/// Integer bounds `(lo, hi)` of a range for `i16` voxels: `v` is inside iff `lo < v ≤ hi`.
/// A NaN bound gives an empty range.
pub(crate) fn range_bounds(r: &HuRange) -> (i32, i32) {
    if r.min_hu.is_nan() || r.max_hu.is_nan() {
        return (i32::MAX, i32::MIN);
    }
    let lo = r.min_hu.floor().clamp(-1.0e6, 1.0e6) as i32;
    let hi = r.max_hu.floor().clamp(-1.0e6, 1.0e6) as i32;
    (lo, hi)
}
