//! Stage 2: bone mask → mandible mask. Threshold (the paper's +450 HU cortical bone, or a user range),
//! then the mandible is chosen (the largest component, the component at a seed, or
//! `jawcad_volume::separate` to split it from the skull and maxilla where teeth or condyles touch),
//! then a morphological closing and the filling of enclosed cavities (the cancellous core and the
//! canals inside the cortical shell), so that the mask is the solid bone whose surface is the outer
//! bone surface.

use crate::CtError;
use jawcad_core::Point3;
use jawcad_volume::components::{keep_at_seed, keep_largest, Connectivity};
use jawcad_volume::morphology::{close, fill_cavities};
use jawcad_volume::separate::{separate_mandible, SeparateOptions, SeparateReport};
use jawcad_volume::threshold::{threshold, HuRange};
use jawcad_volume::Volume;

/// Which component of the bone mask is the mandible.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum Selection {
    /// The largest 6-connected component (a scan of the mandible alone).
    Largest,
    /// The 6-connected component at this point (LPS mm), no splitting.
    Seed(Point3),
    /// Split the mandible from touching bone (seed point optional, see `SeparateOptions`).
    Separate(SeparateOptions),
}

/// Options of [`segment_bone`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SegmentOptions {
    /// The bone range (default: above +450 HU).
    pub range: HuRange,
    /// The mandible's component.
    pub selection: Selection,
    /// Radius of the closing (mm; 0: none). Default 0.5.
    pub closing_mm: f64,
    /// Fill enclosed cavities (the cancellous core). Default true in [`Default`].
    pub fill: CavityFill,
}

/// Whether enclosed background becomes bone.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum CavityFill {
    /// Background components not touching the volume's border become foreground (6-connected).
    Enclosed,
    /// Keep the mask as thresholded.
    Off,
}

impl Default for SegmentOptions {
    fn default() -> Self {
        SegmentOptions {
            range: HuRange::cortical(),
            selection: Selection::Separate(SeparateOptions::default()),
            closing_mm: 0.5,
            fill: CavityFill::Enclosed,
        }
    }
}

/// What [`segment_bone`] did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SegmentReport {
    /// The range thresholded.
    pub range: HuRange,
    /// Voxels in the range.
    pub bone_voxels: u64,
    /// Voxels of the chosen component (before closing and filling).
    pub mandible_voxels: u64,
    /// Voxels added by the closing.
    pub closing_added_voxels: u64,
    /// Voxels added by cavity filling.
    pub filled_voxels: u64,
    /// Voxels of the final mask.
    pub mask_voxels: u64,
    /// Volume of the final mask (mm³).
    pub mask_volume_mm3: f64,
    /// The separation's report, when splitting was asked for.
    pub separation: Option<SeparateReport>,
}

fn count(m: &Volume<u8>) -> u64 {
    m.data().iter().map(|&v| u64::from(v != 0)).sum()
}

/// The thresholded bone mask of `ct` (0/1).
pub fn bone_mask(ct: &Volume<i16>, range: &HuRange) -> Volume<u8> {
    threshold(ct, range)
}

/// The solid mandible mask of `ct` (0/1, same grid).
pub fn segment_bone(ct: &Volume<i16>, opts: &SegmentOptions) -> Result<(Volume<u8>, SegmentReport), CtError> {
    segment_mask(bone_mask(ct, &opts.range), opts)
}

/// The solid mandible mask from the thresholded bone mask `bone` (taken by value: it is dropped as
/// soon as the mandible is chosen). `opts.range` is only reported.
pub fn segment_mask(bone: Volume<u8>, opts: &SegmentOptions) -> Result<(Volume<u8>, SegmentReport), CtError> {
    if !(opts.closing_mm.is_finite() && opts.closing_mm >= 0.0) {
        return Err(CtError::BadOption {
            option: "closing_mm",
            value: opts.closing_mm,
            why: "must be ≥ 0 mm",
        });
    }
    let bone_voxels = count(&bone);
    if bone_voxels == 0 {
        return Err(CtError::Empty {
            stage: "threshold",
            what: format!("no voxel in ({}, {}] HU", opts.range.min_hu, opts.range.max_hu),
        });
    }
    let (mandible, separation) = match &opts.selection {
        Selection::Largest => (keep_largest(&bone, Connectivity::Face6), None),
        Selection::Seed(p) => (keep_at_seed(&bone, p, Connectivity::Face6)?, None),
        Selection::Separate(s) => {
            let (m, r) = separate_mandible(&bone, s)?;
            (m, Some(r))
        }
    };
    drop(bone);
    let mandible_voxels = count(&mandible);
    let closed = if opts.closing_mm > 0.0 { close(&mandible, opts.closing_mm)? } else { mandible };
    let closed_voxels = count(&closed);
    let filled = match opts.fill {
        CavityFill::Enclosed => fill_cavities(&closed, Connectivity::Face6),
        CavityFill::Off => closed,
    };
    let mask_voxels = count(&filled);
    let s = filled.spacing();
    let report = SegmentReport {
        range: opts.range,
        bone_voxels,
        mandible_voxels,
        closing_added_voxels: closed_voxels - mandible_voxels,
        filled_voxels: mask_voxels - closed_voxels,
        mask_voxels,
        mask_volume_mm3: mask_voxels as f64 * s[0] * s[1] * s[2],
        separation,
    };
    Ok((filled, report))
}
