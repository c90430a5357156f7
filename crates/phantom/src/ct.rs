//! A CT volume of the phantom jaw in Hounsfield units: air, a head-like soft-tissue envelope, the
//! mandible of [`crate::mandible`] (cortical shell over cancellous bone), the lower teeth (enamel over
//! dentine) sitting in the alveolar ridge, a linear partial-volume ramp and Gaussian noise.
//!
//! Method: each voxel centre is classified by signed distances (the same [`MandibleSdf`] as the mesh
//! phantom, sampled exactly within the cortical band by a two-level narrow-band sampler), and
//! tissues are composited in order (air → soft tissue → cortical → cancellous → dentine → enamel)
//! with coverage `clamp(0.5 − d / v, 0, 1)` for a voxel of size `v` — a box-filter partial-volume
//! model (the coverage of a voxel by a half-space at distance `d` from its centre). Noise: independent
//! Gaussian per voxel ([`crate::noise`], counter-based, so the result does not depend on threads).
//!
//! Values (defaults, HU): air −1000; soft tissue +40 (muscle/fat mix); cortical bone +1500 (adult
//! mandibular cortex measures 1200–1800 HU on multislice CT; Norton & Gamble 2001 class D1 > 1250);
//! cancellous bone +250 (D3–D4, 150–850; inside the +150…+450 band); dentine +1500 and enamel +2500
//! (typical CT values of dental hard tissue). The cortical shell is 2 mm thick (mandibular cortex
//! 1.5–3 mm; Schwartz-Dabney & Dechow 2003). Tooth widths: Wheeler's tables (Nelson & Ash 2010), as in
//! [`crate::arches`].
//!
//! **Geometry**: patient LPS, the output frame of [`crate::mandible`] (x = left, y = posterior,
//! z = superior, mm, origin between the condyle centres); identity direction; the volume's origin is
//! the centre of voxel (0, 0, 0), the low corner of the mandible's bounding box less `margin_mm`.
//! Thresholding at +450 HU keeps the cortical shell and the teeth (use [`Teeth::None`] for bone
//! alone); the shell's outer iso-surface lies about 0.22 voxel outside the mandible's zero level set
//! (linear interpolation along grid edges adds up to ±0.35 voxel).

use crate::error::{within, PhantomError};
use crate::grid::sample_narrow_band;
use crate::mandible::{MandibleLandmarks, MandibleSdf, MAX_SAMPLES};
use crate::noise::gaussian;
use crate::sdf::{capsule, ellipsoid, smooth_min};
use jawcad_core::{Aabb, Matrix3, Point3, Vector3};
use jawcad_volume::Volume;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Which teeth the CT contains.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Teeth {
    /// The 14 lower teeth (central incisor to second molar on each side) in the alveolar ridge.
    Lower,
    /// No teeth: the +450 HU region is the cortical shell of the mandible alone.
    None,
}

/// How tissue boundaries are sampled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum PartialVolume {
    /// Linear coverage ramp one voxel wide across every boundary (box-filter partial volume).
    Linear,
    /// Hard classification of each voxel centre.
    None,
}

/// Hounsfield values of the tissues.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TissueHu {
    /// Air outside the head.
    pub air: f64,
    /// Soft tissue.
    pub soft_tissue: f64,
    /// Cortical bone.
    pub cortical: f64,
    /// Cancellous (trabecular) bone.
    pub cancellous: f64,
    /// Dentine (and cementum) of the teeth.
    pub dentine: f64,
    /// Enamel of the crowns.
    pub enamel: f64,
}

impl Default for TissueHu {
    fn default() -> Self {
        TissueHu {
            air: -1000.0,
            soft_tissue: 40.0,
            cortical: 1500.0,
            cancellous: 250.0,
            dentine: 1500.0,
            enamel: 2500.0,
        }
    }
}

/// Options of the jaw CT phantom.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CtOptions {
    /// Voxel size along x, y, z (mm). Default 0.5 mm isotropic (295 × 235 × 241 voxels).
    pub voxel_mm: [f64; 3],
    /// Standard deviation of the Gaussian noise (HU). Default 20; 0 gives a noiseless volume.
    pub noise_hu: f64,
    /// Seed of the noise. Default 1.
    pub seed: u64,
    /// Field of view beyond the mandible's bounding box on every side (mm). Default 12; larger
    /// values give a bigger volume (more air and soft tissue).
    pub margin_mm: f64,
    /// Mandible scale (see [`crate::mandible::MandibleOptions::scale`]). Default 1.
    pub scale: f64,
    /// Thickness of the cortical shell (mm). Default 2.
    pub cortical_mm: f64,
    /// Teeth present. Default [`Teeth::Lower`].
    pub teeth: Teeth,
    /// Partial-volume model. Default [`PartialVolume::Linear`].
    pub partial_volume: PartialVolume,
    /// Tissue values.
    pub hu: TissueHu,
}

impl Default for CtOptions {
    fn default() -> Self {
        CtOptions {
            voxel_mm: [0.5; 3],
            noise_hu: 20.0,
            seed: 1,
            margin_mm: 12.0,
            scale: 1.0,
            cortical_mm: 2.0,
            teeth: Teeth::Lower,
            partial_volume: PartialVolume::Linear,
            hu: TissueHu::default(),
        }
    }
}

/// One tooth of the CT phantom.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CtTooth {
    /// FDI number (31–37 lower left, 41–47 lower right).
    pub fdi: u8,
    /// Centre of the crown ellipsoid (output frame, mm); dentine there.
    pub crown_center: Point3,
    /// Top of the crown (output frame, mm), on its surface: enamel just below.
    pub crown_top: Point3,
}

/// What the CT contains, for tests and for the JSON written beside it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CtTruth {
    /// The frame of every coordinate.
    pub frame: &'static str,
    /// The options the volume was made with.
    pub options: CtOptions,
    /// The teeth (empty with [`Teeth::None`]).
    pub teeth: Vec<CtTooth>,
    /// The mandible's landmarks (identical to those of the mesh phantom at the same scale).
    pub landmarks: MandibleLandmarks,
}

/// The jaw CT phantom.
#[derive(Clone, Debug, PartialEq)]
pub struct JawCt {
    /// The volume, HU, patient LPS.
    pub volume: Volume<i16>,
    /// Its ground truth.
    pub truth: CtTruth,
}

/// Lower tooth dimensions (mm), central incisor to second molar: mesiodistal and buccolingual crown
/// widths, crown height (cervico-occlusal) and root length, after Wheeler's tables (Nelson & Ash,
/// *Wheeler's Dental Anatomy, Physiology and Occlusion*, 9th ed., 2010).
pub(crate) const LOWER_TEETH_MM: [[f64; 4]; 7] = [
    [5.0, 6.0, 9.0, 12.5],
    [5.5, 6.5, 9.5, 14.0],
    [7.0, 7.5, 11.0, 16.0],
    [7.0, 7.5, 8.5, 14.0],
    [7.0, 8.0, 8.0, 14.5],
    [11.0, 10.5, 7.5, 14.0],
    [10.5, 10.0, 7.0, 13.0],
];
/// The crown ellipsoid's height as a fraction of the anatomical crown height: the CT crowns are
/// ellipsoids standing 1 mm above the crest, and the full heights would make towers.
const CROWN_HEIGHT_FRACTION: f64 = 0.8;
/// Cemento-enamel junction above the alveolar crest (mm; 1–2 mm in health).
const CEJ_ABOVE_CREST: f64 = 1.0;
/// Enamel thickness (mm).
const ENAMEL_MM: f64 = 1.2;

/// A lower tooth in the sheared construction frame (scale 1).
#[derive(Clone, Copy, Debug)]
struct ToothGeom {
    fdi_left: u8,
    crown_c: Vector3,
    axes: Vector3,
    /// Rows: tangent, lingual normal, up.
    frame: Matrix3,
    root_top: Vector3,
    root_bottom: Vector3,
    root_r: f64,
    cej_w: f64,
    bound_c: Vector3,
    bound_r: f64,
}

fn lower_teeth(sdf: &MandibleSdf) -> Vec<ToothGeom> {
    let mut s = 0.0;
    let mut out = Vec::with_capacity(7);
    for (i, t) in LOWER_TEETH_MM.iter().enumerate() {
        let [md, bl, ch, rl] = *t;
        let (c, tan, nrm) = sdf.crest_frame(s + 0.5 * md);
        s += md;
        let h = CROWN_HEIGHT_FRACTION * ch;
        let cej_w = c.z + CEJ_ABOVE_CREST;
        let crown_c = Vector3::new(c.x, c.y, cej_w + 0.5 * h);
        let root_bottom = Vector3::new(c.x, c.y, cej_w - rl);
        let frame = Matrix3::from_rows(&[tan.transpose(), nrm.transpose(), Vector3::z().transpose()]);
        let bound_c = (crown_c + root_bottom) * 0.5;
        let bound_r = 0.5 * (crown_c.z + 0.5 * h - root_bottom.z) + 0.5 * md.max(bl) + 1.0;
        out.push(ToothGeom {
            fdi_left: 31 + i as u8,
            crown_c,
            axes: Vector3::new(0.5 * md, 0.5 * bl, 0.5 * h),
            frame,
            root_top: crown_c,
            root_bottom,
            root_r: 0.32 * md.min(bl) + 0.4,
            cej_w,
            bound_c,
            bound_r,
        });
    }
    out
}

/// Distances (construction frame, scale 1) to the nearest tooth and to its enamel layer.
fn teeth_distances(teeth: &[ToothGeom], q: &Vector3) -> (f64, f64) {
    let (mut tooth, mut enamel) = (f64::INFINITY, f64::INFINITY);
    for t in teeth {
        if (q - t.bound_c).norm() - t.bound_r > tooth.min(enamel).min(2.0) {
            continue;
        }
        let crown = ellipsoid(&(t.frame * (q - t.crown_c)), &t.axes);
        let root =
            capsule(&Point3::from(*q), &Point3::from(t.root_top), &Point3::from(t.root_bottom), t.root_r);
        tooth = tooth.min(smooth_min(crown, root, 1.0));
        let shell = crown.max(-(crown + ENAMEL_MM)).max(t.cej_w - q.z);
        enamel = enamel.min(shell);
    }
    (tooth, enamel)
}

/// Approximate distance (mm) to a superellipsoid `Σ |qᵢ / rᵢ|⁴ = 1`: `(F^¼ − 1) · min r`.
fn superellipsoid4(q: &Vector3, r: &Vector3) -> f64 {
    let f = (q.x / r.x).powi(4) + (q.y / r.y).powi(4) + (q.z / r.z).powi(4);
    (f.powf(0.25) - 1.0) * r.x.min(r.y).min(r.z)
}

/// The jaw CT phantom (see the module documentation for geometry and values).
pub fn jaw_ct(opts: &CtOptions) -> Result<JawCt, PhantomError> {
    for (i, name) in
        ["CtOptions::voxel_mm[0]", "CtOptions::voxel_mm[1]", "CtOptions::voxel_mm[2]"].iter().enumerate()
    {
        within(name, opts.voxel_mm[i], 0.05, 10.0, "must be between 0.05 and 10 mm")?;
    }
    within("CtOptions::noise_hu", opts.noise_hu, 0.0, 1000.0, "must be between 0 and 1000 HU")?;
    within("CtOptions::margin_mm", opts.margin_mm, 0.0, 500.0, "must be between 0 and 500 mm")?;
    within("CtOptions::cortical_mm", opts.cortical_mm, 0.1, 10.0, "must be between 0.1 and 10 mm")?;
    let hu = &opts.hu;
    for (name, v) in [
        ("CtOptions::hu.air", hu.air),
        ("CtOptions::hu.soft_tissue", hu.soft_tissue),
        ("CtOptions::hu.cortical", hu.cortical),
        ("CtOptions::hu.cancellous", hu.cancellous),
        ("CtOptions::hu.dentine", hu.dentine),
        ("CtOptions::hu.enamel", hu.enamel),
    ] {
        within(name, v, -32768.0, 32767.0, "must fit a signed 16-bit voxel")?;
    }
    let sdf = MandibleSdf::new(opts.scale)?;
    let scale = sdf.scale();
    let bone_box = sdf.bounding_box();
    let vox = opts.voxel_mm;
    let m = Vector3::repeat(opts.margin_mm);
    let fov = Aabb { min: bone_box.min - m, max: bone_box.max + m };
    let ext = fov.extent();
    let n = |e: f64, v: f64| (e / v).ceil() as usize + 1;
    let dims = [n(ext.x, vox[0]), n(ext.y, vox[1]), n(ext.z, vox[2])];
    let total = dims[0].saturating_mul(dims[1]).saturating_mul(dims[2]);
    if total > MAX_SAMPLES {
        return Err(PhantomError::GridTooLarge { option: "CtOptions::voxel_mm", dims, limit: MAX_SAMPLES });
    }
    let origin = fov.min;
    let v_mean = (vox[0] + vox[1] + vox[2]) / 3.0;
    let vmax = vox[0].max(vox[1]).max(vox[2]);
    // Exact bone distances wherever the cortical and partial-volume bands need them.
    let band = opts.cortical_mm + 2.0 * vmax;
    let bone = sample_narrow_band(&|p: &Point3| sdf.distance(p), dims, origin, vox, band);
    let teeth = match opts.teeth {
        Teeth::Lower => lower_teeth(&sdf),
        Teeth::None => Vec::new(),
    };
    // Head-like envelope: a superellipsoid (exponent 4) around the bone's box.
    let head_c = bone_box.center();
    let head_r = bone_box.extent() * 0.56 + Vector3::repeat(4.0 * scale);
    let coverage = |d: f64| match opts.partial_volume {
        PartialVolume::Linear => (0.5 - d / v_mean).clamp(0.0, 1.0),
        PartialVolume::None => {
            if d < 0.0 {
                1.0
            } else {
                0.0
            }
        }
    };
    let mix = |a: f64, b: f64, c: f64| a + (b - a) * c;
    let (nx, ny) = (dims[0], dims[1]);
    let mut data = vec![0i16; total];
    data.par_chunks_mut(nx * ny).enumerate().for_each(|(k, slice)| {
        for j in 0..ny {
            for i in 0..nx {
                let idx = i + nx * (j + ny * k);
                let p = origin + Vector3::new(i as f64 * vox[0], j as f64 * vox[1], k as f64 * vox[2]);
                let d_bone = bone[idx];
                let mut v = hu.air;
                v = mix(v, hu.soft_tissue, coverage(superellipsoid4(&(p - head_c), &head_r)));
                v = mix(v, hu.cortical, coverage(d_bone));
                v = mix(v, hu.cancellous, coverage(d_bone + opts.cortical_mm));
                if !teeth.is_empty() {
                    let c = sdf.to_construction(&p);
                    let q = MandibleSdf::shear(&Vector3::new(c.x.abs(), c.y, c.z));
                    let (dt, de) = teeth_distances(&teeth, &q);
                    v = mix(v, hu.dentine, coverage(dt * scale));
                    v = mix(v, hu.enamel, coverage(de * scale));
                }
                if opts.noise_hu > 0.0 {
                    v += opts.noise_hu * gaussian(opts.seed, idx as u64);
                }
                slice[i + nx * j] = v.round().clamp(-32768.0, 32767.0) as i16;
            }
        }
    });
    let volume = Volume::from_data(dims, vox, origin, Matrix3::identity(), data).map_err(|_| {
        PhantomError::GridTooLarge { option: "CtOptions::voxel_mm", dims, limit: MAX_SAMPLES }
    })?;
    let mut ct_teeth = Vec::new();
    for t in &teeth {
        for (side, fdi) in [(1.0, t.fdi_left), (-1.0, t.fdi_left + 10)] {
            // Undo the shear at the crown centre height (x is beyond the fade only for molars).
            let unshear = |v: Vector3| {
                let s = MandibleSdf::shear(&v) - v;
                Vector3::new(side * v.x, v.y - s.y, v.z)
            };
            let top = t.crown_c + Vector3::new(0.0, 0.0, t.axes.z);
            ct_teeth.push(CtTooth {
                fdi,
                crown_center: sdf.to_output(&unshear(t.crown_c)),
                crown_top: sdf.to_output(&unshear(top)),
            });
        }
    }
    ct_teeth.sort_by_key(|t| t.fdi);
    Ok(JawCt {
        volume,
        truth: CtTruth {
            frame: "patient LPS (x = left, y = posterior, z = superior), mm; origin between the condyle \
                    centres (the mandible phantom's frame); identity direction",
            options: *opts,
            teeth: ct_teeth,
            landmarks: sdf.landmarks(),
        },
    })
}
