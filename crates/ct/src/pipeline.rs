//! The whole chain of the mandible paper with its defaults, as one call: crop → filters → threshold
//! → mandible separation → closing and cavity filling → marching cubes → clean-up → layers.
//!
//! Everything after reading runs on the crop of the scan that can hold bone (see [`crate::crop`]:
//! exact for the paper's filters), which is what keeps a 512 × 512 × 400 scan within seconds and its
//! memory within a small multiple of the scan. Positions are patient LPS mm throughout.

use crate::clean::{clean_surface, CleanOptions, CleanReport};
use crate::crop::{box_above, crop_volume, Crop, CROP_PAD_VOX};
use crate::filters::{filter_scan, FilterOptions, FilterReport};
use crate::layers::{build_layers, LayerOptions, LayerReport, Layers};
use crate::segment::{bone_mask, segment_mask, SegmentOptions, SegmentReport};
use crate::surface::clamp_by_mask;
use crate::CtError;
use jawcad_core::Progress;
use jawcad_mesh::TriMesh;
use jawcad_volume::filter::EqualizeMap;
use jawcad_volume::isosurface::{isosurface, Inside, IsoOptions};
use jawcad_volume::Volume;
use std::time::Instant;

/// Options of [`mandible_from_scan`]. Default: the paper's chain.
#[derive(Clone, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct MandibleOptions {
    /// Stage 1.
    pub filters: FilterOptions,
    /// Stage 2 (its `range.min_hu` is the iso value of the surface).
    pub segment: SegmentOptions,
    /// Stage 4 ([`CleanOptions::none`] for the raw surface).
    pub clean: CleanOptions,
    /// Stage 5 (`None`: no layers).
    pub layers: Option<LayerOptions>,
    /// Which CT values place the surface's vertices (the mask decides inside and outside either
    /// way).
    #[serde(default)]
    pub surface_values: SurfaceValues,
}

/// The values marching cubes interpolates between the voxels on either side of the mask's
/// boundary.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SurfaceValues {
    /// The unfiltered CT (default): the filters decide which voxels are bone, the scan's own values
    /// place the surface. The paper's Gaussian (σ = 1 voxel) moves the +450 HU level outward by
    /// about half a voxel, because +450 HU lies below the middle of the soft-tissue-to-cortex step;
    /// the unfiltered values do not (phantom at 0.3 mm: 0.08 mm mean distance instead of 0.14 mm).
    #[default]
    Raw,
    /// The filtered CT, as the paper's chain (which extracts the surface after filtering) does.
    Filtered,
}

/// The scan's grid, for the report.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct GridReport {
    /// Voxel counts.
    pub dims: [usize; 3],
    /// Spacing (mm).
    pub spacing_mm: [f64; 3],
    /// LPS position of voxel (0, 0, 0) (mm).
    pub origin_lps: [f64; 3],
}

/// The marching-cubes surface.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SurfaceReport {
    /// Iso value (HU).
    pub iso_hu: f64,
    /// Facets.
    pub triangles: usize,
    /// Vertices.
    pub vertices: usize,
    /// Area (mm²).
    pub area_mm2: f64,
    /// Enclosed volume (mm³).
    pub volume_mm3: f64,
}

/// What [`mandible_from_scan`] did, stage by stage.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MandibleReport {
    /// The scan.
    pub scan: GridReport,
    /// The box of the scan the chain ran on.
    pub crop: Crop,
    /// Stage 1.
    pub filters: FilterReport,
    /// Stage 2.
    pub segment: SegmentReport,
    /// Stage 3.
    pub surface: SurfaceReport,
    /// Stage 4.
    pub clean: CleanReport,
    /// Stage 5.
    pub layers: Option<LayerReport>,
    /// Final surface: extent of its bounding box (mm).
    pub extent_mm: [f64; 3],
    /// Wall time of each stage (s). Not part of any output file's content.
    pub timings_s: Vec<(String, f64)>,
}

/// What [`mandible_from_scan`] made.
#[derive(Clone, Debug)]
pub struct MandibleResult {
    /// The final bone surface (closed, outward, patient LPS mm).
    pub mesh: TriMesh,
    /// The solid mandible mask on the voxels of `crop` (its geometry places it in the scan).
    pub mask: Volume<u8>,
    /// Where the mask lies in the scan.
    pub crop: Crop,
    /// The equalisation map, when asked for (display only).
    pub equalize: Option<EqualizeMap>,
    /// The layers, when asked for.
    pub layers: Option<Layers>,
}

/// Runs the chain on `vol` (HU, patient LPS).
pub fn mandible_from_scan(
    vol: &Volume<i16>,
    opts: &MandibleOptions,
    progress: &dyn Progress,
) -> Result<(MandibleResult, MandibleReport), CtError> {
    let mut timings = Vec::new();
    let mut t = Instant::now();
    let mut lap = |name: &str, t: &mut Instant| {
        timings.push((name.to_string(), t.elapsed().as_secs_f64()));
        *t = Instant::now();
    };
    let iso = opts.segment.range.min_hu;
    if !(iso.is_finite() && iso >= f64::from(i16::MIN) && iso < f64::from(i16::MAX)) {
        return Err(CtError::BadOption {
            option: "segment.range.min_hu",
            value: iso,
            why: "must be a finite HU value",
        });
    }
    progress.stage("crop", 1);
    // The lowest threshold that matters for the bone mask; the layers' band lies inside it.
    let crop = box_above(vol, iso.floor() as i16, CROP_PAD_VOX).ok_or_else(|| CtError::Empty {
        stage: "threshold",
        what: format!("no voxel above {iso} HU in the scan"),
    })?;
    let cropped = crop_volume(vol, &crop)?;
    progress.finish();
    lap("crop", &mut t);

    progress.stage("filters", 1);
    let mut thresholds = vec![iso];
    if let Some(l) = &opts.layers {
        thresholds.push(l.spongiosa.min_hu);
    }
    let (filtered, filter_report) = filter_scan(&cropped, &opts.filters, &thresholds);
    drop(cropped);
    progress.finish();
    lap("filters", &mut t);

    progress.stage("segment", 1);
    // The filtered crop is not kept through segmentation (whose distance maps and labels are the
    // peak of the chain's memory): the bone mask is taken, the filtered crop dropped, and the
    // filters run again afterwards (they are cheap and deterministic), so the peak stays within
    // about three times the scan.
    let equalize = filtered.equalize;
    let bone = bone_mask(&filtered.volume, &opts.segment.range);
    drop(filtered.volume);
    let (mask, segment_report) = segment_mask(bone, &opts.segment)?;
    progress.finish();
    lap("segment", &mut t);
    let cropped = crop_volume(vol, &crop)?;
    let filtered = if opts.surface_values == SurfaceValues::Filtered || opts.layers.is_some() {
        let (f, _) = filter_scan(&cropped, &FilterOptions { equalize: None, ..opts.filters.clone() }, &[]);
        lap("filters again", &mut t);
        Some(f.volume)
    } else {
        None
    };

    progress.stage("surface", 1);
    let mut w = match (opts.surface_values, &filtered) {
        (SurfaceValues::Filtered, Some(f)) => f.clone(),
        _ => cropped,
    };
    clamp_by_mask(&mut w, &mask, iso)?;
    let raw = isosurface(&w, &IsoOptions { iso, inside: Inside::Above });
    drop(w);
    let surface = SurfaceReport {
        iso_hu: iso,
        triangles: raw.n_triangles(),
        vertices: raw.n_vertices(),
        area_mm2: raw.area(),
        volume_mm3: raw.signed_volume(),
    };
    progress.finish();
    lap("surface", &mut t);

    let (mesh, clean_report) = clean_surface(&raw, &opts.clean, progress)?;
    drop(raw);
    lap("clean", &mut t);

    let (layers, layer_report) = match &opts.layers {
        None => (None, None),
        Some(lo) => {
            progress.stage("layers", 1);
            let filtered = filtered.as_ref().ok_or_else(|| CtError::Empty {
                stage: "layers",
                what: "the filtered scan was not kept".into(),
            })?;
            let (l, r) = build_layers(filtered, &mask, &mesh, lo)?;
            progress.finish();
            (Some(l), Some(r))
        }
    };
    lap("layers", &mut t);
    let extent_mm = mesh.bounding_box().map_or([0.0; 3], |b| {
        let e = b.extent();
        [e.x, e.y, e.z]
    });
    let o = vol.origin();
    let report = MandibleReport {
        scan: GridReport { dims: vol.dims(), spacing_mm: vol.spacing(), origin_lps: [o.x, o.y, o.z] },
        crop,
        filters: filter_report,
        segment: segment_report,
        surface,
        clean: clean_report,
        layers: layer_report,
        extent_mm,
        timings_s: timings,
    };
    Ok((MandibleResult { mesh, mask, crop, equalize, layers }, report))
}
