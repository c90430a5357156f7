//! Connected components of a binary mask (6-, 18- or 26-connectivity), keeping the largest one or the
//! one at a seed point.
//!
//! Method: run-based two-pass labelling with union–find (Rosenfeld & Pfaltz 1966, "Sequential
//! operations in digital picture processing"; runs as in He, Chao & Suzuki 2008, "A run-based
//! two-scan labeling algorithm", IEEE TIP 17(5)). Each row (fixed j, k) is split into runs of
//! foreground voxels; a run is joined to the runs of the already scanned neighbour rows it touches
//! (`(j−1, k)` in the slice; `(j, k−1)` and, for 18/26, `(j±1, k−1)` across slices), with one voxel of
//! slack along i where the connectivity allows diagonal steps. Slices are run-coded and joined
//! in-plane in parallel (rayon), then joined across slices in slice order; union by smaller index
//! makes the partition independent of the order of unions.
//!
//! Labels are deterministic: components are numbered 1, 2, … in scan order (i fastest, then j, then
//! k) of their first voxel, whatever the thread count. Label 0 is background.

use crate::seg_error::{same_geometry, SegError};
use crate::Volume;
use jawcad_core::Point3;
use rayon::prelude::*;

/// Which voxels count as neighbours.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum Connectivity {
    /// Voxels sharing a face (6 neighbours).
    Face6,
    /// Voxels sharing a face or an edge (18 neighbours).
    Edge18,
    /// Voxels sharing a face, an edge or a corner (26 neighbours).
    Vertex26,
}

impl Connectivity {
    /// The connectivity to use for the background of a mask labelled with `self` (6 ↔ 26, 18 ↔ 6),
    /// so that a closed surface separates inside from outside (Kong & Rosenfeld 1989, "Digital
    /// topology: introduction and survey").
    pub fn dual(self) -> Connectivity {
        match self {
            Connectivity::Face6 => Connectivity::Vertex26,
            Connectivity::Edge18 | Connectivity::Vertex26 => Connectivity::Face6,
        }
    }

    /// Slack along i when joining to the row `(j − 1, k)`, to the row `(j, k − 1)`, and to the rows
    /// `(j ± 1, k − 1)` (`None`: not neighbours).
    fn slacks(self) -> (u32, u32, Option<u32>) {
        match self {
            Connectivity::Face6 => (0, 0, None),
            Connectivity::Edge18 => (1, 1, Some(0)),
            Connectivity::Vertex26 => (1, 1, Some(1)),
        }
    }
}

/// How far (mm) [`keep_at_seed`] looks for a foreground voxel when the seed point falls on
/// background (a click a little off the bone). 3 mm is a few voxels of a clinical CT.
pub const SEED_SNAP_MM: f64 = 3.0;

/// The connected components of a mask.
#[derive(Clone, Debug, PartialEq)]
pub struct Components {
    /// Per voxel (i fastest, as [`Volume::data`]): its component's label, 0 for background.
    pub labels: Vec<u32>,
    /// `sizes[l]` is the number of voxels with label `l`; `sizes[0]` counts the background.
    pub sizes: Vec<u64>,
    /// Dimensions of the labelled volume.
    pub dims: [usize; 3],
}

impl Components {
    /// Number of components (not counting the background).
    pub fn count(&self) -> usize {
        self.sizes.len() - 1
    }
    /// Label of the largest component (the first in scan order among equals); `None` when the mask
    /// is empty.
    pub fn largest(&self) -> Option<u32> {
        largest_label(&self.sizes)
    }
}

fn largest_label(sizes: &[u64]) -> Option<u32> {
    let mut best: Option<(u32, u64)> = None;
    for (l, &s) in sizes.iter().enumerate().skip(1) {
        if best.is_none_or(|(_, bs)| s > bs) {
            best = Some((l as u32, s));
        }
    }
    best.map(|(l, _)| l)
}

/// The run-coded labelling of a mask (crate-internal: lets callers select components without a
/// per-voxel label array).
pub(crate) struct RunLabels {
    pub dims: [usize; 3],
    /// Runs of row `r = j + ny·k` are `row_start[r]..row_start[r + 1]`.
    pub row_start: Vec<u32>,
    pub start: Vec<u32>,
    pub end: Vec<u32>,
    /// Label (≥ 1) of each run.
    pub label: Vec<u32>,
    /// `sizes[l]`: voxels of label `l`; `sizes[0]`: voxels not in any run.
    pub sizes: Vec<u64>,
}

impl RunLabels {
    /// Label of voxel (i, j, k), 0 if it is in no run.
    pub fn label_at(&self, i: usize, j: usize, k: usize) -> u32 {
        let row = j + self.dims[1] * k;
        let (a, b) = (self.row_start[row] as usize, self.row_start[row + 1] as usize);
        let s = &self.start[a..b];
        // Last run starting at or before i.
        let p = s.partition_point(|&x| x as usize <= i);
        if p == 0 {
            return 0;
        }
        let r = a + p - 1;
        if (self.end[r] as usize) > i {
            self.label[r]
        } else {
            0
        }
    }

    /// A 0/1 voxel mask of the runs whose label passes `keep`.
    pub fn mask_where<F: Fn(u32) -> bool + Sync>(&self, keep: F) -> Vec<u8> {
        let [nx, ny, nz] = self.dims;
        let ns = nx * ny;
        let mut out = vec![0u8; nx * ny * nz];
        out.par_chunks_mut(ns).enumerate().for_each(|(k, o)| {
            for j in 0..ny {
                let row = j + ny * k;
                for r in self.row_start[row] as usize..self.row_start[row + 1] as usize {
                    if keep(self.label[r]) {
                        o[j * nx + self.start[r] as usize..j * nx + self.end[r] as usize].fill(1);
                    }
                }
            }
        });
        out
    }

    /// The per-voxel label array.
    pub fn voxel_labels(&self) -> Vec<u32> {
        let [nx, ny, nz] = self.dims;
        let ns = nx * ny;
        let mut out = vec![0u32; nx * ny * nz];
        out.par_chunks_mut(ns).enumerate().for_each(|(k, o)| {
            for j in 0..ny {
                let row = j + ny * k;
                for r in self.row_start[row] as usize..self.row_start[row + 1] as usize {
                    o[j * nx + self.start[r] as usize..j * nx + self.end[r] as usize].fill(self.label[r]);
                }
            }
        });
        out
    }
}

#[inline]
fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let p = parent[x as usize];
        parent[x as usize] = parent[p as usize];
        x = p;
    }
    x
}

#[inline]
fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        parent[hi as usize] = lo;
    }
}

/// Joins the runs `a0..a1` of one row to the runs `b0..b1` of a neighbour row that they touch with
/// `slack` voxels along i. `base` is subtracted from run indices to address `parent`.
#[allow(clippy::too_many_arguments)]
fn join_rows(
    start: &[u32],
    end: &[u32],
    (a0, a1): (usize, usize),
    (b0, b1): (usize, usize),
    slack: u32,
    base: usize,
    parent: &mut [u32],
) {
    let (mut a, mut b) = (a0, b0);
    while a < a1 && b < b1 {
        if start[a] < end[b] + slack && start[b] < end[a] + slack {
            union(parent, (a - base) as u32, (b - base) as u32);
        }
        if end[a] < end[b] {
            a += 1;
        } else {
            b += 1;
        }
    }
}

/// Run-codes the voxels for which `fg` holds and labels them.
pub(crate) fn label_runs<F: Fn(u8) -> bool + Sync>(
    mask: &Volume<u8>,
    conn: Connectivity,
    fg: F,
) -> RunLabels {
    let [nx, ny, nz] = mask.dims();
    let ns = nx * ny;
    let (s_row, s_slice, s_diag) = conn.slacks();
    // 1. Per slice: runs, and in-plane unions on slice-local indices.
    struct SliceRuns {
        counts: Vec<u32>,
        start: Vec<u32>,
        end: Vec<u32>,
        parent: Vec<u32>,
    }
    let slices: Vec<SliceRuns> = mask
        .data()
        .par_chunks(ns)
        .map(|s| {
            let mut counts = Vec::with_capacity(ny);
            let (mut start, mut end) = (Vec::new(), Vec::new());
            for row in s.chunks_exact(nx) {
                let before = start.len();
                let mut i = 0;
                while i < nx {
                    if fg(row[i]) {
                        let s0 = i;
                        while i < nx && fg(row[i]) {
                            i += 1;
                        }
                        start.push(s0 as u32);
                        end.push(i as u32);
                    } else {
                        i += 1;
                    }
                }
                counts.push((start.len() - before) as u32);
            }
            let mut parent: Vec<u32> = (0..start.len() as u32).collect();
            let mut off = 0usize;
            let mut prev: Option<(usize, usize)> = None;
            for &c in &counts {
                let cur = (off, off + c as usize);
                if let Some(p) = prev {
                    join_rows(&start, &end, cur, p, s_row, 0, &mut parent);
                }
                prev = Some(cur);
                off += c as usize;
            }
            for x in 0..parent.len() as u32 {
                let r = find(&mut parent, x);
                parent[x as usize] = r;
            }
            SliceRuns { counts, start, end, parent }
        })
        .collect();
    // 2. Concatenate.
    let total: usize = slices.iter().map(|s| s.start.len()).sum();
    let mut row_start = Vec::with_capacity(ny * nz + 1);
    let mut start = Vec::with_capacity(total);
    let mut end = Vec::with_capacity(total);
    let mut parent = Vec::with_capacity(total);
    let mut acc = 0u32;
    for s in &slices {
        let base = start.len() as u32;
        for &c in &s.counts {
            row_start.push(acc);
            acc += c;
        }
        start.extend_from_slice(&s.start);
        end.extend_from_slice(&s.end);
        parent.extend(s.parent.iter().map(|&p| p + base));
    }
    row_start.push(acc);
    drop(slices);
    // 3. Across slices, in slice order.
    let row = |j: usize, k: usize| (row_start[j + ny * k] as usize, row_start[j + ny * k + 1] as usize);
    for k in 1..nz {
        for j in 0..ny {
            let cur = row(j, k);
            if cur.0 == cur.1 {
                continue;
            }
            join_rows(&start, &end, cur, row(j, k - 1), s_slice, 0, &mut parent);
            if let Some(sd) = s_diag {
                if j > 0 {
                    join_rows(&start, &end, cur, row(j - 1, k - 1), sd, 0, &mut parent);
                }
                if j + 1 < ny {
                    join_rows(&start, &end, cur, row(j + 1, k - 1), sd, 0, &mut parent);
                }
            }
        }
    }
    // 4. Labels in scan order of first voxel (runs are stored in scan order; a component's root is its
    // smallest run index, met first).
    let mut label = vec![0u32; total];
    let mut sizes = vec![0u64];
    for r in 0..total {
        let root = find(&mut parent, r as u32) as usize;
        let l = if root == r {
            sizes.push(0);
            (sizes.len() - 1) as u32
        } else {
            label[root]
        };
        label[r] = l;
        sizes[l as usize] += u64::from(end[r] - start[r]);
    }
    let fg_total: u64 = sizes.iter().sum();
    sizes[0] = (nx * ny * nz) as u64 - fg_total;
    RunLabels { dims: [nx, ny, nz], row_start, start, end, label, sizes }
}

/// The connected components of the nonzero voxels of `mask`.
pub fn label_components(mask: &Volume<u8>, conn: Connectivity) -> Components {
    let runs = label_runs(mask, conn, |v| v != 0);
    Components { labels: runs.voxel_labels(), sizes: runs.sizes.clone(), dims: mask.dims() }
}

/// The largest connected component of the nonzero voxels (0/1 mask, same geometry; the first in scan
/// order among equally large ones). An empty mask gives an empty mask.
pub fn keep_largest(mask: &Volume<u8>, conn: Connectivity) -> Volume<u8> {
    let runs = label_runs(mask, conn, |v| v != 0);
    let best = largest_label(&runs.sizes).unwrap_or(0);
    same_geometry(mask, runs.mask_where(|l| l == best && best != 0))
}

/// The voxel of `mask` nearest to `seed_lps`: the voxel containing it when that is foreground,
/// otherwise the nearest foreground voxel centre within [`SEED_SNAP_MM`] (ties: the first in scan
/// order).
pub(crate) fn seed_voxel(mask: &Volume<u8>, seed_lps: &Point3) -> Result<[usize; 3], SegError> {
    let dims = mask.dims();
    let idx = mask.lps_to_index(seed_lps);
    let seed = [seed_lps.x, seed_lps.y, seed_lps.z];
    let inside = (0..3).all(|a| idx[a].is_finite() && idx[a] >= -0.5 && idx[a] < dims[a] as f64 - 0.5);
    if !inside {
        return Err(SegError::SeedOutside { seed_lps: seed, index: idx, dims });
    }
    let c = [0, 1, 2].map(|a| (idx[a].round().max(0.0) as usize).min(dims[a] - 1));
    if mask.get(c[0], c[1], c[2]).is_some_and(|v| v != 0) {
        return Ok(c);
    }
    let sp = mask.spacing();
    let reach = [0, 1, 2].map(|a| (SEED_SNAP_MM / sp[a]).ceil() as usize);
    let lo = [0, 1, 2].map(|a| c[a].saturating_sub(reach[a]));
    let hi = [0, 1, 2].map(|a| (c[a] + reach[a]).min(dims[a] - 1));
    let mut best: Option<(f64, [usize; 3])> = None;
    for k in lo[2]..=hi[2] {
        for j in lo[1]..=hi[1] {
            for i in lo[0]..=hi[0] {
                if mask.get(i, j, k).is_some_and(|v| v != 0) {
                    let d2: f64 = [i, j, k]
                        .iter()
                        .enumerate()
                        .map(|(a, &x)| ((x as f64 - idx[a]) * sp[a]).powi(2))
                        .sum();
                    if d2 <= SEED_SNAP_MM * SEED_SNAP_MM && best.is_none_or(|(bd, _)| d2 < bd) {
                        best = Some((d2, [i, j, k]));
                    }
                }
            }
        }
    }
    best.map(|(_, v)| v).ok_or(SegError::SeedOnBackground { seed_lps: seed, snap_mm: SEED_SNAP_MM })
}

/// The connected component of the nonzero voxels that contains `seed_lps` (patient LPS mm). A seed on
/// background snaps to the nearest foreground voxel within [`SEED_SNAP_MM`]. Errors: the seed is
/// outside the volume ([`SegError::SeedOutside`]) or no foreground is near it
/// ([`SegError::SeedOnBackground`]).
pub fn keep_at_seed(
    mask: &Volume<u8>,
    seed_lps: &Point3,
    conn: Connectivity,
) -> Result<Volume<u8>, SegError> {
    let s = seed_voxel(mask, seed_lps)?;
    let runs = label_runs(mask, conn, |v| v != 0);
    let l = runs.label_at(s[0], s[1], s[2]);
    Ok(same_geometry(mask, runs.mask_where(|x| x == l)))
}
