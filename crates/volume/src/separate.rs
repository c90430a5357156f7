//! Separation of the mandible from the skull and maxilla where the teeth (occlusion) or the condyles
//! (temporomandibular joints) touch them in a thresholded bone mask.
//!
//! Automatic method (marker-controlled watershed on the distance map, the classic split of touching
//! objects: Beucher & Meyer 1993, "The morphological approach to segmentation: the watershed
//! transformation", in *Mathematical Morphology in Image Processing*; markers from progressive
//! erosion as in ultimate-erosion splitting, Soille, *Morphological Image Analysis*, 2nd ed., §9):
//! 1. Mandible seed: the given point, or automatically the deepest voxel (largest distance to
//!    background) of the largest bone component within [`SeparateOptions::auto_seed_band_mm`] of that
//!    component's most inferior point (LPS +z is superior; in a head CT that does not reach the neck,
//!    the lowest bone is the chin). `S₀` is the seed's component of the bone.
//! 2. Depth: the Euclidean distance `D` (mm, anisotropic spacing) of every voxel of the *filled*
//!    bone (enclosed cavities count as inside, so a cortical shell around spongiosa below the
//!    threshold erodes like the solid bone it encloses) to the background, computed once; the erosion
//!    by `d` mm is `{D > d}`. For `d = 0, step, 2·step, … ≤ max_erosion_mm` the eroded `S₀` is
//!    labelled. The mandible marker is its component nearest to the seed; the other marker is the
//!    component containing [`SeparateOptions::other_seed_lps`] when given, else every other
//!    component with at least [`SeparateOptions::min_other_fraction`] of the mandible marker's
//!    voxels (smaller crumbs are left to the flooding). The first `d` at which the markers are
//!    apart is the erosion depth used.
//! 3. Reconstruction: both markers grow back over the filled `S₀` by priority flooding in
//!    decreasing `D` (deeper voxels first, FIFO within a level of `spacing/8`), so every voxel joins
//!    the marker that reaches it along the deepest path, and the split runs along the narrowest part
//!    of the contact (the watershed line of `D`). The result is cut back to the bone voxels, so the
//!    mandible keeps its original boundary everywhere except at the contact. Flooding is sequential in
//!    a fixed order: deterministic.
//!
//! When no erosion up to `max_erosion_mm` separates the markers (a lone mandible, or a contact
//! thicker than the bone), the result is `S₀` itself and the report says `separated: false`.
//!
//! Known limit: the split follows the narrowest neck of the distance map, which is the contact only
//! when the contact is narrower than the bone on either side. Flat molar crowns pressed on a flat
//! opposing surface, or a condyle pushed into its fossa over a wide area, touch over a disc wider
//! than the tooth's root neck or the upper ramus: the watershed then gives the crown (or condyle) to
//! the other bone (`tests/seg_separate.rs` measures 1.7 % of the phantom mandible lost this way).
//! Use the cut plane there.
//!
//! Manual method: with [`SeparateOptions::cut`], bone voxels on the side of the plane its normal points
//! to (and within [`SeparateOptions::cut_radius_mm`] of the plane's point, measured across the
//! normal) are removed first; then the component at the seed is kept (no erosion).
//!
//! Frames: seeds and planes in patient LPS mm; masks share the input's geometry.

use crate::components::{label_runs, seed_voxel, Connectivity};
use crate::morphology::{fg_bbox, fill_cavities, sq_edt, Crop};
use crate::seg_error::{positive_mm, same_geometry, SegError};
use crate::Volume;
use jawcad_core::{Point3, Vector3};

/// A plane in patient LPS: voxels with `(p − point_lps) · normal > 0` lie on its positive side.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Plane {
    /// A point of the plane (LPS mm).
    pub point_lps: Point3,
    /// Its normal (need not be unit), pointing to the side that is removed.
    pub normal: Vector3,
}

/// Options of [`separate_mandible`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct SeparateOptions {
    /// A point in the mandible (LPS mm). `None`: automatic (see the module documentation).
    pub seed_lps: Option<Point3>,
    /// A point in the skull or maxilla (LPS mm). `None`: every large part that splits off.
    pub other_seed_lps: Option<Point3>,
    /// Manual cut: remove the positive side of this plane (within [`Self::cut_radius_mm`] of its
    /// point), then keep the seed's component.
    pub cut: Option<Plane>,
    /// Radius (mm) of the cut around the line through the plane's point along its normal: only bone
    /// within it is removed, so that an occlusal cut need not take the rami and condyles above the
    /// occlusal plane with it. `None`: the whole half-space.
    pub cut_radius_mm: Option<f64>,
    /// Deepest erosion tried (mm). Default 6 (a condylar neck is about 8–10 mm thick).
    pub max_erosion_mm: f64,
    /// Erosion step (mm). Default 0.5.
    pub erosion_step_mm: f64,
    /// Connectivity of components and of the flooding. Default [`Connectivity::Face6`].
    pub connectivity: Connectivity,
    /// Smallest size of a split-off part, as a fraction of the mandible marker, that counts as the
    /// other bone (smaller parts are crumbs of the mandible or of the teeth and are flooded). Default
    /// 0.05.
    pub min_other_fraction: f64,
    /// Height of the band above the lowest bone point in which the automatic seed is sought (mm).
    /// Default 15.
    pub auto_seed_band_mm: f64,
}

impl Default for SeparateOptions {
    fn default() -> Self {
        SeparateOptions {
            seed_lps: None,
            other_seed_lps: None,
            cut: None,
            cut_radius_mm: None,
            max_erosion_mm: 6.0,
            erosion_step_mm: 0.5,
            connectivity: Connectivity::Face6,
            min_other_fraction: 0.05,
            auto_seed_band_mm: 15.0,
        }
    }
}

/// How the mandible was separated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[non_exhaustive]
pub enum SeparateMethod {
    /// The seed's component touched no other bone: kept as it is.
    AlreadySeparate,
    /// Erosion to markers and watershed reconstruction.
    Erosion,
    /// A cut plane, then the seed's component.
    Cut,
    /// No erosion up to the maximum separated the mandible: the seed's whole component is returned.
    NotSeparated,
}

/// What [`separate_mandible`] did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SeparateReport {
    /// The method that produced the result.
    pub method: SeparateMethod,
    /// Whether the mandible is apart from other bone in the result.
    pub separated: bool,
    /// The mandible seed used (LPS mm) and its voxel.
    pub seed_lps: [f64; 3],
    /// Voxel index of the seed.
    pub seed_voxel: [usize; 3],
    /// Erosion depth at which the markers came apart (mm; 0 without erosion).
    pub erosion_mm: f64,
    /// Foreground voxels of the input.
    pub bone_voxels: u64,
    /// Voxels removed by the cut plane.
    pub cut_voxels: u64,
    /// Voxels of the seed's component before the split.
    pub component_voxels: u64,
    /// Voxels of the mandible returned.
    pub mandible_voxels: u64,
    /// Voxels of the seed's component assigned to the other bone.
    pub other_voxels: u64,
    /// Mandible volume (mm³, voxel count × voxel volume).
    pub mandible_volume_mm3: f64,
    /// Voxel faces between the mandible and the other bone after the split.
    pub contact_faces: u64,
    /// Area of those faces (mm²).
    pub contact_area_mm2: f64,
}

/// Neighbour offsets of a connectivity.
fn offsets(conn: Connectivity) -> Vec<[isize; 3]> {
    let mut v = Vec::new();
    for dk in -1..=1isize {
        for dj in -1..=1isize {
            for di in -1..=1isize {
                let n = di.abs() + dj.abs() + dk.abs();
                let ok = match conn {
                    Connectivity::Face6 => n == 1,
                    Connectivity::Edge18 => n == 1 || n == 2,
                    _ => n >= 1,
                };
                if ok {
                    v.push([di, dj, dk]);
                }
            }
        }
    }
    v
}

/// Separates the mandible from other bone in `bone` (nonzero = bone). Returns the mandible mask (0/1,
/// same geometry) and the report. Errors: empty mask, bad options, seed outside the volume or off the
/// bone.
pub fn separate_mandible(
    bone: &Volume<u8>,
    opts: &SeparateOptions,
) -> Result<(Volume<u8>, SeparateReport), SegError> {
    let max_e = opts.max_erosion_mm;
    if !(max_e.is_finite() && max_e >= 0.0) {
        return Err(SegError::BadOption {
            option: "SeparateOptions::max_erosion_mm",
            value: max_e,
            reason: "must be finite and not negative (mm)",
        });
    }
    let step = positive_mm("SeparateOptions::erosion_step_mm", opts.erosion_step_mm)?;
    let band = positive_mm("SeparateOptions::auto_seed_band_mm", opts.auto_seed_band_mm)?;
    let frac = opts.min_other_fraction;
    if !(frac.is_finite() && frac >= 0.0) {
        return Err(SegError::BadOption {
            option: "SeparateOptions::min_other_fraction",
            value: frac,
            reason: "must be finite and not negative",
        });
    }
    let dims = bone.dims();
    let sp = bone.spacing();
    let bone_voxels = bone.data().iter().filter(|&&v| v != 0).count() as u64;
    // Cut.
    let mut mask = bone.map(|v| u8::from(v != 0));
    let mut cut_voxels = 0u64;
    if let Some(plane) = &opts.cut {
        let n = plane.normal;
        if !(n.iter().all(|c| c.is_finite()) && n.norm() > 0.0) {
            return Err(SegError::BadOption {
                option: "SeparateOptions::cut.normal",
                value: n.norm(),
                reason: "must be a finite, nonzero vector",
            });
        }
        let n = n.normalize();
        let r2 = match opts.cut_radius_mm {
            None => f64::INFINITY,
            Some(r) => positive_mm("SeparateOptions::cut_radius_mm", r)?.powi(2),
        };
        let [nx, ny, nz] = dims;
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let idx = i + nx * (j + ny * k);
                    if mask.data()[idx] != 0 {
                        let p = bone.index_to_lps([i as f64, j as f64, k as f64]);
                        let d = p - plane.point_lps;
                        let along = d.dot(&n);
                        if along > 0.0 && (d.norm_squared() - along * along) <= r2 {
                            mask.data_mut()[idx] = 0;
                            cut_voxels += 1;
                        }
                    }
                }
            }
        }
    }
    if !mask.data().iter().any(|&v| v != 0) {
        return Err(SegError::EmptyMask { what: "separate_mandible bone (after the cut)" });
    }
    // Depth is measured in the filled envelope: cavities (a cortical shell's spongiosa below the
    // threshold) count as inside, so a hollow shell erodes like the solid bone it encloses.
    let conn = opts.connectivity;
    let filled = fill_cavities(&mask, conn.dual());
    let runs_full = label_runs(&filled, conn, |v| v != 0);
    let (seed_full, l0) = match &opts.seed_lps {
        Some(p) => {
            let v = seed_voxel(&filled, p)?;
            (Some(v), runs_full.label_at(v[0], v[1], v[2]))
        }
        None => {
            let big = (1..runs_full.sizes.len() as u32)
                .max_by_key(|&l| (runs_full.sizes[l as usize], std::cmp::Reverse(l)))
                .unwrap_or(1);
            (None, big)
        }
    };
    let other_full = match &opts.other_seed_lps {
        Some(p) => Some(seed_voxel(&filled, p)?),
        None => None,
    };
    let other_elsewhere = other_full.is_some_and(|o| runs_full.label_at(o[0], o[1], o[2]) != l0);
    // Work on S₀ (the seed's component) in its bounding box plus one voxel of background all round.
    let s0_full = same_geometry(bone, runs_full.mask_where(|l| l == l0));
    drop(runs_full);
    drop(filled);
    let Some((lo, hi)) = fg_bbox(&s0_full) else {
        return Err(SegError::EmptyMask { what: "separate_mandible bone (after the cut)" });
    };
    let crop = Crop { lo: [0, 1, 2].map(|a| lo[a] as isize - 1), dims: [0, 1, 2].map(|a| hi[a] - lo[a] + 3) };
    if crop.len() > u32::MAX as usize {
        return Err(SegError::BadOption {
            option: "separate_mandible bone",
            value: crop.len() as f64,
            reason: "the bone's bounding box holds more than 2³² voxels; crop or resample the volume",
        });
    }
    let [cx, cy, cz] = crop.dims;
    let cidx = |i: usize, j: usize, k: usize| i + cx * (j + cy * k);
    let mut s0 = vec![0u8; crop.len()];
    let mut orig = vec![0u8; crop.len()];
    for k in 1..cz - 1 {
        for j in 1..cy - 1 {
            let (vj, vk) = ((crop.lo[1] + j as isize) as usize, (crop.lo[2] + k as isize) as usize);
            let v0 = (crop.lo[0] + 1) as usize + dims[0] * (vj + dims[1] * vk);
            let (a, b) = (cidx(1, j, k), cidx(cx - 1, j, k));
            s0[a..b].copy_from_slice(&s0_full.data()[v0..v0 + cx - 2]);
            for ((o, &m), &f) in orig[a..b].iter_mut().zip(&mask.data()[v0..v0 + cx - 2]).zip(&s0[a..b]) {
                *o = m & f;
            }
        }
    }
    drop(s0_full);
    let d2 = sq_edt(&crop, sp, f32::INFINITY, |i, j, k| s0[cidx(i, j, k)] == 0);
    let to_crop = |v: [usize; 3]| [0, 1, 2].map(|a| (v[a] as isize - crop.lo[a]) as usize);
    let from_crop = |c: [usize; 3]| [0, 1, 2].map(|a| (c[a] as isize + crop.lo[a]) as usize);
    let seed_c = match seed_full {
        Some(v) => to_crop(v),
        None => auto_seed(&s0, &d2, bone, &crop, band),
    };
    let seed_v = from_crop(seed_c);
    let component_voxels = orig.iter().filter(|&&o| o != 0).count() as u64;
    let other_c = if other_elsewhere { None } else { other_full.map(to_crop) };
    let seed_lps = bone.index_to_lps([seed_v[0] as f64, seed_v[1] as f64, seed_v[2] as f64]);
    let mut report = SeparateReport {
        method: SeparateMethod::AlreadySeparate,
        separated: true,
        seed_lps: [seed_lps.x, seed_lps.y, seed_lps.z],
        seed_voxel: seed_v,
        erosion_mm: 0.0,
        bone_voxels,
        cut_voxels,
        component_voxels,
        mandible_voxels: component_voxels,
        other_voxels: 0,
        mandible_volume_mm3: 0.0,
        contact_faces: 0,
        contact_area_mm2: 0.0,
    };
    // The other seed in another component already, or a cut: the seed's component is the answer.
    let mut labels: Option<Vec<u8>> = None;
    if opts.cut.is_some() {
        report.method = SeparateMethod::Cut;
    } else if other_elsewhere {
        report.method = SeparateMethod::AlreadySeparate;
    } else {
        // Progressive erosion of S₀.
        let mut prev = s0.clone();
        let n_steps = (max_e / step).floor() as usize;
        report.method = SeparateMethod::NotSeparated;
        report.separated = false;
        for s in 0..=n_steps {
            let d = s as f64 * step;
            let lim = (d * d) as f32;
            let eroded: Vec<u8> = prev.iter().zip(&d2).map(|(&p, &q)| u8::from(p != 0 && q > lim)).collect();
            let ev =
                Volume::from_data(crop.dims, sp, Point3::origin(), jawcad_core::Matrix3::identity(), eroded)?;
            let runs = label_runs(&ev, conn, |v| v != 0);
            if runs.sizes.len() <= 1 {
                break; // Everything eroded away.
            }
            // The mandible marker: the part nearest to the seed.
            let m = nearest_label(&runs, seed_c, sp);
            let m_size = runs.sizes[m as usize];
            let others: Vec<u32> = match other_c {
                Some(o) => {
                    let lo_ = runs.label_at(o[0], o[1], o[2]);
                    let lo_ = if lo_ == 0 { nearest_label(&runs, o, sp) } else { lo_ };
                    if lo_ != m {
                        vec![lo_]
                    } else {
                        Vec::new()
                    }
                }
                None => (1..runs.sizes.len() as u32)
                    .filter(|&l| l != m && runs.sizes[l as usize] as f64 >= frac * m_size as f64)
                    .collect(),
            };
            if !others.is_empty() {
                let mut lab = runs.mask_where(|l| l == m);
                let mut is_other = vec![false; runs.sizes.len()];
                for &l in &others {
                    is_other[l as usize] = true;
                }
                let oth = runs.mask_where(|l| is_other[l as usize]);
                for (a, &b) in lab.iter_mut().zip(&oth) {
                    *a += 2 * b;
                }
                flood(&mut lab, &s0, &d2, crop.dims, &offsets(conn), sp);
                report.method = SeparateMethod::Erosion;
                report.separated = true;
                report.erosion_mm = d;
                labels = Some(lab);
                break;
            }
            prev = ev.data().to_vec();
        }
    }
    // Write the result.
    // Back to the bone voxels themselves (the filled cavities were only for depth and flooding).
    let mut lab = labels.unwrap_or_else(|| s0.clone());
    for (l, &o) in lab.iter_mut().zip(&orig) {
        *l *= o;
    }
    let mut out = vec![0u8; bone.len()];
    let (mut nm, mut no) = (0u64, 0u64);
    let (mut faces, mut area) = (0u64, 0f64);
    let face_area = [sp[1] * sp[2], sp[0] * sp[2], sp[0] * sp[1]];
    for k in 1..cz - 1 {
        for j in 1..cy - 1 {
            for i in 1..cx - 1 {
                let c = cidx(i, j, k);
                match lab[c] {
                    1 => {
                        nm += 1;
                        let v = [0, 1, 2].map(|a| (crop.lo[a] + [i, j, k][a] as isize) as usize);
                        out[v[0] + dims[0] * (v[1] + dims[1] * v[2])] = 1;
                        for (a, st) in [1, cx, cx * cy].into_iter().enumerate() {
                            for n in [c - st, c + st] {
                                if lab[n] == 2 {
                                    faces += 1;
                                    area += face_area[a];
                                }
                            }
                        }
                    }
                    2 => no += 1,
                    _ => {}
                }
            }
        }
    }
    report.mandible_voxels = nm;
    report.other_voxels = no;
    report.mandible_volume_mm3 = nm as f64 * sp[0] * sp[1] * sp[2];
    report.contact_faces = faces;
    report.contact_area_mm2 = area;
    Ok((same_geometry(bone, out), report))
}

/// The label of the component with the voxel nearest to `p` (crop coordinates); ties: smaller label.
fn nearest_label(runs: &crate::components::RunLabels, p: [usize; 3], sp: [f64; 3]) -> u32 {
    let l = runs.label_at(p[0], p[1], p[2]);
    if l != 0 {
        return l;
    }
    let [_, ny, nz] = runs.dims;
    let mut best = (f64::INFINITY, 0u32);
    for k in 0..nz {
        let dk = (k as f64 - p[2] as f64) * sp[2];
        for j in 0..ny {
            let dj = (j as f64 - p[1] as f64) * sp[1];
            let base = dk * dk + dj * dj;
            if base >= best.0 {
                continue;
            }
            let row = j + ny * k;
            for r in runs.row_start[row] as usize..runs.row_start[row + 1] as usize {
                let (s, e) = (runs.start[r] as f64, runs.end[r] as f64 - 1.0);
                let x = (p[0] as f64).clamp(s, e);
                let di = (x - p[0] as f64) * sp[0];
                let d = base + di * di;
                if d < best.0 || (d == best.0 && runs.label[r] < best.1) {
                    best = (d, runs.label[r]);
                }
            }
        }
    }
    best.1
}

/// Automatic mandible seed (crop voxel): the deepest voxel of `s0` (the largest component) within
/// `band` mm of its lowest LPS z; ties: the first in scan order.
fn auto_seed(s0: &[u8], d2: &[f32], bone: &Volume<u8>, crop: &Crop, band: f64) -> [usize; 3] {
    let [cx, cy, cz] = crop.dims;
    let z_of = |i: usize, j: usize, k: usize| {
        bone.index_to_lps([
            (crop.lo[0] + i as isize) as f64,
            (crop.lo[1] + j as isize) as f64,
            (crop.lo[2] + k as isize) as f64,
        ])
        .z
    };
    let voxels = || {
        (0..cz)
            .flat_map(move |k| (0..cy).flat_map(move |j| (0..cx).map(move |i| (i, j, k))))
            .filter(|&(i, j, k)| s0[i + cx * (j + cy * k)] != 0)
    };
    let zmin = voxels().map(|(i, j, k)| z_of(i, j, k)).fold(f64::INFINITY, f64::min);
    let mut best = (f32::NEG_INFINITY, [1usize, 1, 1]);
    for (i, j, k) in voxels() {
        let d = d2[i + cx * (j + cy * k)];
        if d > best.0 && z_of(i, j, k) <= zmin + band {
            best = (d, [i, j, k]);
        }
    }
    best.1
}

/// Priority flooding of the labels 1 and 2 of `lab` over the voxels of `domain`, deeper (larger `d2`)
/// first, FIFO within a level.
fn flood(lab: &mut [u8], domain: &[u8], d2: &[f32], dims: [usize; 3], offs: &[[isize; 3]], sp: [f64; 3]) {
    let [cx, cy, _] = dims;
    let q = sp[0].min(sp[1]).min(sp[2]) / 8.0;
    let dmax =
        d2.iter().zip(domain).filter(|(_, &m)| m != 0).map(|(&d, _)| d).fold(0f32, f32::max).sqrt() as f64;
    let nlev = (dmax / q).ceil() as usize + 2;
    let level = |c: usize| -> usize {
        let d = f64::from(d2[c]).sqrt();
        (((dmax - d) / q).floor().max(0.0) as usize).min(nlev - 1)
    };
    let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); nlev];
    for (c, &l) in lab.iter().enumerate() {
        if l != 0 {
            buckets[level(c)].push(c as u32);
        }
    }
    let strides: Vec<isize> = offs.iter().map(|o| o[0] + cx as isize * (o[1] + cy as isize * o[2])).collect();
    for cur in 0..nlev {
        let mut pos = 0;
        while pos < buckets[cur].len() {
            let c = buckets[cur][pos] as usize;
            pos += 1;
            let l = lab[c];
            for &s in &strides {
                // Crop voxels on the outer layer are background, so neighbours stay inside the crop.
                let n = (c as isize + s) as usize;
                if domain[n] != 0 && lab[n] == 0 {
                    lab[n] = l;
                    let ln = level(n).max(cur);
                    buckets[ln].push(n as u32);
                }
            }
        }
        buckets[cur] = Vec::new();
    }
}
