//! Stage 5: the mandible paper's layers (§4.2, Table 1): the cortical shell (the bone surface) and the
//! spongiosa core as nested closed surfaces, the teeth where a threshold separates them, and the
//! materials of Table 1 for the finite-element model.
//!
//! Nesting by construction: the spongiosa mask is the paper's band (+150…+450 HU) intersected with the
//! solid bone mask eroded by `inset_mm` (default two voxels of the coarsest spacing, at least √3
//! voxels). Its marching-cubes surface lies in cubes with a spongiosa corner; the bone surface lies
//! in cubes with a corner outside the bone mask. No cube has both (every voxel within the inset of a
//! spongiosa voxel is bone), so the raw surfaces are disjoint and at least about one voxel apart.
//! The core is then smoothed (Taubin) with a displacement cap of a quarter of that gap, and the
//! pair is checked after all processing: exact triangle–triangle intersection tests of the two
//! surfaces together, and the smallest distance of a core vertex to the outer surface.
//!
//! Teeth: enamel (above +2000 HU by default; dentine and cortical bone share their CT values, about
//! +1500 HU, so roots cannot be told from bone by a threshold) gives the crowns' surfaces where a
//! scan resolves them; the report says when no voxel qualifies.

use crate::clean::mean_edge_mm;
use crate::surface::{surface_from_mask, surface_of_mask};
use crate::CtError;
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::decimate::{decimate, DecimateOptions, DecimateTarget};
use jawcad_mesh::selfintersect::{self_intersections, SelfIntersectOptions};
use jawcad_mesh::smooth::{taubin_smooth_in_place, BoundaryPolicy, TaubinOptions};
use jawcad_mesh::TriMesh;
use jawcad_volume::components::{keep_largest, Connectivity};
use jawcad_volume::morphology::{erode, fill_cavities};
use jawcad_volume::threshold::HuRange;
use jawcad_volume::Volume;

/// Options of [`build_layers`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct LayerOptions {
    /// The spongiosa band (default +150…+450 HU).
    pub spongiosa: HuRange,
    /// How deep inside the bone mask the spongiosa must lie (mm; `None`: two voxels of the coarsest
    /// spacing).
    pub inset_mm: Option<f64>,
    /// Enamel threshold for the teeth (HU, `None`: no teeth). Default +2000.
    pub teeth_min_hu: Option<f64>,
    /// Decimation of the core and teeth surfaces (default: none — decimating the core's voxel-step
    /// surface folded it onto itself in thin places: 7 intersecting pairs on the 0.75 mm phantom).
    pub decimate: Option<DecimateTarget>,
}

impl Default for LayerOptions {
    fn default() -> Self {
        LayerOptions {
            spongiosa: HuRange::spongiosa(),
            inset_mm: None,
            teeth_min_hu: Some(2000.0),
            decimate: None,
        }
    }
}

/// One row of the mandible paper's Table 1, with the names of `jawcad_fea::Material`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MaterialEntry {
    /// Material name (`cortical`, `spongiosa`).
    pub name: String,
    /// Young's modulus E (MPa).
    pub youngs_mpa: f64,
    /// Poisson's ratio ν.
    pub poisson: f64,
    /// Density (g/cm³), as printed.
    pub density_g_cm3: f64,
    /// Shear modulus (MPa).
    pub shear_mpa: f64,
    /// Bulk modulus (MPa).
    pub bulk_mpa: f64,
    /// Isotropic secant coefficient of thermal expansion (1/°C).
    pub thermal_expansion_per_c: f64,
    /// Tensile ultimate strength (MPa).
    pub tensile_ultimate_mpa: f64,
    /// Where the values come from.
    pub source: String,
}

/// The mandible paper's Table 1 (cortical bone, spongiosa), values as printed (the paper gives the
/// spongiosa a density of 1.87 g/cm³, above the cortical 1.8; carried as printed).
pub fn table1_materials() -> Vec<MaterialEntry> {
    let src = "mandible paper (shared/papers/001), Table 1".to_string();
    vec![
        MaterialEntry {
            name: "cortical".into(),
            youngs_mpa: 14_500.0,
            poisson: 0.323,
            density_g_cm3: 1.8,
            shear_mpa: 5_480.0,
            bulk_mpa: 13_650.0,
            thermal_expansion_per_c: 27.5e-6,
            tensile_ultimate_mpa: 60.0,
            source: src.clone(),
        },
        MaterialEntry {
            name: "spongiosa".into(),
            youngs_mpa: 1_370.0,
            poisson: 0.3,
            density_g_cm3: 1.87,
            shear_mpa: 527.0,
            bulk_mpa: 1_140.0,
            thermal_expansion_per_c: 27.5e-6,
            tensile_ultimate_mpa: 2.22,
            source: src,
        },
    ]
}

/// The layer surfaces.
#[derive(Clone, Debug)]
pub struct Layers {
    /// The spongiosa core (closed, inside the bone surface), if the band holds any voxel inside.
    pub spongiosa: Option<TriMesh>,
    /// Enamel crowns, if any voxel is above the enamel threshold.
    pub teeth: Option<TriMesh>,
}

/// What [`build_layers`] did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LayerReport {
    /// Inset used (mm).
    pub inset_mm: f64,
    /// Spongiosa voxels (after the inset, largest component, cavities filled).
    pub spongiosa_voxels: u64,
    /// Spongiosa volume (mm³, from the final surface).
    pub spongiosa_volume_mm3: f64,
    /// Facets of the spongiosa surface.
    pub spongiosa_triangles: usize,
    /// Mean edge of the spongiosa surface (mm).
    pub spongiosa_mean_edge_mm: f64,
    /// Intersecting pairs of a spongiosa triangle with an outer-surface triangle (0: nested without
    /// contact).
    pub intersections: usize,
    /// Intersecting pairs of triangles within the spongiosa surface.
    pub spongiosa_self_intersections: usize,
    /// Smallest distance of a spongiosa vertex to the outer surface (mm).
    pub min_gap_mm: f64,
    /// Whether the enamel threshold found teeth.
    pub teeth_separable: bool,
    /// Enamel voxels.
    pub teeth_voxels: u64,
    /// Facets of the teeth surface.
    pub teeth_triangles: usize,
    /// In words, what the teeth layer is.
    pub teeth_note: String,
    /// Table 1.
    pub materials: Vec<MaterialEntry>,
}

fn count(m: &Volume<u8>) -> u64 {
    m.data().iter().map(|&v| u64::from(v != 0)).sum()
}

/// Builds the spongiosa core and the teeth of the bone `mask` (solid, 0/1) of the filtered `ct`
/// (same grid), and checks the core against the final bone surface `outer`.
pub fn build_layers(
    ct: &Volume<i16>,
    mask: &Volume<u8>,
    outer: &TriMesh,
    opts: &LayerOptions,
) -> Result<(Layers, LayerReport), CtError> {
    if ct.dims() != mask.dims() {
        return Err(CtError::GridMismatch { mask: mask.dims(), ct: ct.dims() });
    }
    let smax = ct.spacing().iter().copied().fold(0.0, f64::max);
    let inset = opts.inset_mm.unwrap_or(2.0 * smax).max(3f64.sqrt() * smax * 1.0001);
    let inner = erode(mask, inset)?;
    let band = opts.spongiosa;
    let mut core = inner;
    for (c, &v) in core.data_mut().iter_mut().zip(ct.data()) {
        *c = u8::from(*c != 0 && band.contains(f64::from(v)));
    }
    let core = fill_cavities(&keep_largest(&core, Connectivity::Face6), Connectivity::Face6);
    let spongiosa_voxels = count(&core);
    let bvh_outer = Bvh::build(outer);
    let (spongiosa, intersections, min_gap) = if spongiosa_voxels == 0 {
        (None, [0, 0], f64::INFINITY)
    } else {
        let mut m = surface_of_mask(&core);
        if let Some(target) = opts.decimate {
            m = decimate(&m, &DecimateOptions { target, ..DecimateOptions::to_ratio(0.5) })?.0;
        }
        // The gap before smoothing bounds how far the core may move.
        let gap0 = min_distance(&bvh_outer, &m);
        let cap = (0.25 * gap0).min(0.2);
        taubin_smooth_in_place(
            &mut m,
            &TaubinOptions {
                iterations: 10,
                lambda: 0.5,
                mu: -0.53,
                max_displacement_mm: Some(cap),
                boundary: BoundaryPolicy::Locked,
            },
        )?;
        let si = |x: &TriMesh| self_intersections(x, &SelfIntersectOptions { max_pairs: 0 }).count;
        let mut both = outer.clone();
        both.append(&m);
        let (n_both, n_outer, n_core) = (si(&both), si(outer), si(&m));
        let gap = min_distance(&bvh_outer, &m);
        (Some(m), [n_both - n_outer - n_core, n_core], gap)
    };
    let (teeth, teeth_voxels) = match opts.teeth_min_hu {
        None => (None, 0),
        Some(t) => {
            let mut enamel = mask.clone();
            for (e, &v) in enamel.data_mut().iter_mut().zip(ct.data()) {
                *e = u8::from(*e != 0 && f64::from(v) > t);
            }
            let n = count(&enamel);
            if n == 0 {
                (None, 0)
            } else {
                let mut m = surface_from_mask(ct, &enamel, t)?;
                if let Some(target) = opts.decimate {
                    m = decimate(&m, &DecimateOptions { target, ..DecimateOptions::to_ratio(0.5) })?.0;
                }
                (Some(m), n)
            }
        }
    };
    let teeth_note = match (opts.teeth_min_hu, &teeth) {
        (None, _) => "teeth not asked for".to_string(),
        (Some(t), None) => format!(
            "not separable: no bone voxel above {t} HU (enamel); dentine and cortical bone share their CT values"
        ),
        (Some(t), Some(_)) => format!(
            "enamel crowns above {t} HU; roots (dentine, about the HU of cortical bone) stay in the bone layer"
        ),
    };
    let report = LayerReport {
        inset_mm: inset,
        spongiosa_voxels,
        spongiosa_volume_mm3: spongiosa.as_ref().map_or(0.0, |m| m.signed_volume()),
        spongiosa_triangles: spongiosa.as_ref().map_or(0, |m| m.n_triangles()),
        spongiosa_mean_edge_mm: spongiosa.as_ref().map_or(0.0, mean_edge_mm),
        intersections: intersections[0],
        spongiosa_self_intersections: intersections[1],
        min_gap_mm: min_gap,
        teeth_separable: teeth.is_some(),
        teeth_voxels,
        teeth_triangles: teeth.as_ref().map_or(0, |m| m.n_triangles()),
        teeth_note,
        materials: table1_materials(),
    };
    Ok((Layers { spongiosa, teeth }, report))
}

fn min_distance(bvh: &Bvh, m: &TriMesh) -> f64 {
    bvh.closest_points(m.positions())
        .iter()
        .map(|h| h.map_or(f64::INFINITY, |h| h.distance()))
        .fold(f64::INFINITY, f64::min)
}
