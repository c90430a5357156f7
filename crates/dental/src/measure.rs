//! Orthodontic measurements on a virtual study model (the plaster paper, §4, Fig. 7): tooth
//! mesiodistal widths between two points snapped to the surface, arch length along the arch curve,
//! inter-canine and inter-molar widths, basal width and length of a built base, and clipping-plane
//! sections, gathered in one [`Measurements`] report for JSON or CSV.
//!
//! Method: points are snapped to the closest point of the surface (BVH, [`jawcad_mesh::bvh`]);
//! widths are Euclidean distances, given both in 3-D and projected onto the occlusal plane (the
//! gauge's reading when held parallel to it); the arch length is the length of the given polyline,
//! in 3-D and projected onto the occlusal plane; inter-canine and inter-molar widths are distances in
//! the occlusal plane between the given landmark points (cusp tips or centres, the caller's choice);
//! basal width and length are the transverse (x) and anteroposterior (y) extents of the base outline
//! in the occlusal frame; sections are [`crate::section`].
//!
//! **Frames.** Input points are in the scan's frame (mm); the [`ArchFrame`] gives the occlusal plane
//! (its z axis is the plane's normal).

use crate::section::{section, SectionPlane};
use crate::{ArchFrame, DentalError, Jaw};
use jawcad_core::Point3;
use jawcad_mesh::bvh::Bvh;
use jawcad_mesh::TriMesh;
use serde::Serialize;

/// A picked point and where it lands on the surface.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SnappedPoint {
    /// As picked (scan frame, mm).
    pub picked: Point3,
    /// The closest point of the surface (scan frame, mm).
    pub surface: Point3,
    /// Distance between the two (mm).
    pub snap_mm: f64,
    /// The triangle it lies on.
    pub triangle: u32,
}

/// Snaps `p` to the closest point of the surface held by `bvh`, refusing points farther than
/// `max_snap_mm`.
pub fn snap(bvh: &Bvh, p: &Point3, max_snap_mm: f64, what: &str) -> Result<SnappedPoint, DentalError> {
    let hit = bvh.closest_point(p).ok_or_else(|| DentalError::Measure {
        what: what.into(),
        reason: "the model has no triangles".into(),
    })?;
    let d = hit.distance();
    if d > max_snap_mm {
        return Err(DentalError::Measure {
            what: what.into(),
            reason: format!(
                "point {:?} is {d:.2} mm from the surface (more than {max_snap_mm} mm)",
                p.coords.as_slice()
            ),
        });
    }
    Ok(SnappedPoint { picked: *p, surface: hit.point, snap_mm: d, triangle: hit.triangle })
}

/// A named pair of picked points (scan frame, mm).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PointPair {
    /// Name of the measurement (for example a tooth's FDI number).
    pub name: String,
    /// First point (mesial, or the patient's left).
    pub a: Point3,
    /// Second point (distal, or the patient's right).
    pub b: Point3,
}

/// A tooth's mesiodistal width.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ToothWidth {
    /// Its name.
    pub name: String,
    /// The mesial point on the surface.
    pub mesial: SnappedPoint,
    /// The distal point on the surface.
    pub distal: SnappedPoint,
    /// Distance between the two surface points (mm).
    pub width_mm: f64,
    /// The same, projected onto the occlusal plane (mm).
    pub width_occlusal_mm: f64,
}

/// Distance between `a` and `b` (scan frame) projected onto the occlusal plane of `frame` (mm).
pub fn occlusal_distance(frame: &ArchFrame, a: &Point3, b: &Point3) -> f64 {
    let d = frame.scan_to_occlusal.rotation * (b - a);
    d.x.hypot(d.y)
}

/// The mesiodistal width of a tooth between a mesial and a distal point, both snapped to the
/// surface of `bvh`'s mesh.
pub fn tooth_width(
    bvh: &Bvh,
    frame: &ArchFrame,
    pair: &PointPair,
    max_snap_mm: f64,
) -> Result<ToothWidth, DentalError> {
    let what = format!("tooth width {}", pair.name);
    let m = snap(bvh, &pair.a, max_snap_mm, &what)?;
    let d = snap(bvh, &pair.b, max_snap_mm, &what)?;
    Ok(ToothWidth {
        name: pair.name.clone(),
        width_mm: (d.surface - m.surface).norm(),
        width_occlusal_mm: occlusal_distance(frame, &m.surface, &d.surface),
        mesial: m,
        distal: d,
    })
}

/// Length of a polyline (mm): `(in 3-D, projected onto the occlusal plane)`.
pub fn arch_length(frame: &ArchFrame, curve: &[Point3]) -> Result<(f64, f64), DentalError> {
    if curve.len() < 2 || curve.iter().any(|p| !p.coords.iter().all(|c| c.is_finite())) {
        return Err(DentalError::Measure {
            what: "arch length".into(),
            reason: "needs at least two finite points".into(),
        });
    }
    let mut s3 = 0.0;
    let mut s2 = 0.0;
    for w in curve.windows(2) {
        s3 += (w[1] - w[0]).norm();
        s2 += occlusal_distance(frame, &w[0], &w[1]);
    }
    Ok((s3, s2))
}

/// Basal width and length of a base outline given in the occlusal frame (x, y in mm): its
/// transverse and anteroposterior extents.
pub fn basal_dimensions(outline_occlusal_xy: &[[f64; 2]]) -> Result<(f64, f64), DentalError> {
    if outline_occlusal_xy.len() < 3 {
        return Err(DentalError::Measure {
            what: "basal dimensions".into(),
            reason: "the outline has fewer than 3 corners".into(),
        });
    }
    let ext = |k: usize| {
        let lo = outline_occlusal_xy.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
        let hi = outline_occlusal_xy.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max);
        hi - lo
    };
    Ok((ext(0), ext(1)))
}

/// What to measure (points in the scan's frame, mm).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MeasureRequest {
    /// Tooth widths: mesial and distal points per tooth.
    pub tooth_widths: Vec<PointPair>,
    /// The arch curve (a polyline through the teeth).
    pub arch_curve: Option<Vec<Point3>>,
    /// Left and right canine landmarks.
    pub canines: Option<PointPair>,
    /// Left and right first-molar landmarks.
    pub molars: Option<PointPair>,
    /// The base's rim outline in the occlusal frame (from [`crate::base::BaseReport`]).
    pub base_outline_occlusal_xy: Option<Vec<[f64; 2]>>,
    /// Clipping planes.
    pub sections: Vec<SectionPlane>,
    /// Picked points farther than this from the surface are refused (mm).
    pub max_snap_mm: f64,
}

impl Default for MeasureRequest {
    /// Nothing to measure; points may be picked up to 2 mm off the surface.
    fn default() -> Self {
        MeasureRequest {
            tooth_widths: Vec::new(),
            arch_curve: None,
            canines: None,
            molars: None,
            base_outline_occlusal_xy: None,
            sections: Vec::new(),
            max_snap_mm: 2.0,
        }
    }
}

/// Figures of one section.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SectionSummary {
    /// The plane.
    pub plane: SectionPlane,
    /// Number of polylines.
    pub polylines: usize,
    /// Of which closed.
    pub closed: usize,
    /// Total length (mm).
    pub length_mm: f64,
    /// Enclosed area (mm²; see [`crate::section::Section::area_mm2`]).
    pub area_mm2: f64,
}

/// One row of the tabulated report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MeasurementRow {
    /// What it is.
    pub name: String,
    /// Its value.
    pub value: f64,
    /// Its unit.
    pub unit: &'static str,
}

/// The measurements of one arch.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Measurements {
    /// The arch.
    pub jaw: Jaw,
    /// Tooth widths.
    pub tooth_widths: Vec<ToothWidth>,
    /// Arch length along the curve, in 3-D (mm).
    pub arch_length_mm: Option<f64>,
    /// Arch length projected onto the occlusal plane (mm).
    pub arch_length_occlusal_mm: Option<f64>,
    /// Inter-canine width in the occlusal plane (mm).
    pub intercanine_mm: Option<f64>,
    /// Inter-molar width in the occlusal plane (mm).
    pub intermolar_mm: Option<f64>,
    /// Basal width (mm).
    pub basal_width_mm: Option<f64>,
    /// Basal length (mm).
    pub basal_length_mm: Option<f64>,
    /// Sections.
    pub sections: Vec<SectionSummary>,
}

impl Measurements {
    /// The report as rows of name, value and unit, in a fixed order.
    pub fn rows(&self) -> Vec<MeasurementRow> {
        let mut r = Vec::new();
        let mut push =
            |name: String, value: f64, unit: &'static str| r.push(MeasurementRow { name, value, unit });
        for t in &self.tooth_widths {
            push(format!("tooth {} width", t.name), t.width_mm, "mm");
            push(format!("tooth {} width (occlusal plane)", t.name), t.width_occlusal_mm, "mm");
        }
        let opt = [
            ("arch length", self.arch_length_mm),
            ("arch length (occlusal plane)", self.arch_length_occlusal_mm),
            ("inter-canine width", self.intercanine_mm),
            ("inter-molar width", self.intermolar_mm),
            ("basal width", self.basal_width_mm),
            ("basal length", self.basal_length_mm),
        ];
        for (name, v) in opt {
            if let Some(v) = v {
                push(name.to_string(), v, "mm");
            }
        }
        for (k, s) in self.sections.iter().enumerate() {
            push(format!("section {} length", k + 1), s.length_mm, "mm");
            push(format!("section {} area", k + 1), s.area_mm2, "mm2");
        }
        r
    }

    /// The rows as CSV (`name,value,unit`, a header line, values with 4 decimals; names quoted).
    pub fn to_csv(&self) -> String {
        let mut s = String::from("name,value,unit\n");
        for row in self.rows() {
            s.push_str(&format!("\"{}\",{:.4},{}\n", row.name.replace('"', "\"\""), row.value, row.unit));
        }
        s
    }
}

/// Takes the measurements of `request` on `model` (scan frame) with the occlusal frame `frame`.
///
/// Errors: points too far from the surface, degenerate curves or outlines, bad section planes.
pub fn measure(
    model: &TriMesh,
    frame: &ArchFrame,
    request: &MeasureRequest,
) -> Result<Measurements, DentalError> {
    if !(request.max_snap_mm.is_finite() && request.max_snap_mm >= 0.0) {
        return Err(DentalError::BadOption {
            name: "MeasureRequest::max_snap_mm",
            value: request.max_snap_mm,
            reason: "must be finite and ≥ 0".into(),
        });
    }
    let bvh = Bvh::build(model);
    let tooth_widths = request
        .tooth_widths
        .iter()
        .map(|p| tooth_width(&bvh, frame, p, request.max_snap_mm))
        .collect::<Result<Vec<_>, _>>()?;
    let (arch_length_mm, arch_length_occlusal_mm) = match &request.arch_curve {
        Some(c) => {
            let (a, b) = arch_length(frame, c)?;
            (Some(a), Some(b))
        }
        None => (None, None),
    };
    let width = |p: &Option<PointPair>| p.as_ref().map(|p| occlusal_distance(frame, &p.a, &p.b));
    let (basal_width_mm, basal_length_mm) = match &request.base_outline_occlusal_xy {
        Some(o) => {
            let (w, l) = basal_dimensions(o)?;
            (Some(w), Some(l))
        }
        None => (None, None),
    };
    let sections = request
        .sections
        .iter()
        .map(|pl| {
            section(model, pl).map(|s| SectionSummary {
                plane: *pl,
                polylines: s.polylines.len(),
                closed: s.polylines.iter().filter(|p| p.closed).count(),
                length_mm: s.polylines.iter().map(|p| p.length_mm).sum(),
                area_mm2: s.area_mm2,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Measurements {
        jaw: frame.jaw,
        tooth_widths,
        arch_length_mm,
        arch_length_occlusal_mm,
        intercanine_mm: width(&request.canines),
        intermolar_mm: width(&request.molars),
        basal_width_mm,
        basal_length_mm,
        sections,
    })
}
