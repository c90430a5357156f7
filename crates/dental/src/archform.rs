//! Crown extraction by a depth threshold and the arch-form curve of one arch (the plaster paper,
//! §3.2: "extracts partial crown data by a depth threshold first. Then arch form poly-line can be
//! calculated by the crown data").
//!
//! Method: in the arch's occlusal frame ([`crate::frame`]), the crown points are the vertices within
//! `crown_depth_mm` of the occlusal plane on the crown side. They are binned by their polar angle
//! about a centre on the midline (at 60 % of the crown region's depth behind its front), which orders
//! them along the horseshoe from the right distal end to the left; the centroid of each bin is one
//! vertex of the raw polyline (through the middle of the crowns, buccal and lingual cusps averaged),
//! bins with too few points are dropped, the polyline is smoothed by two passes of a three-point
//! moving average (ends kept) and resampled at equal arc length. Coordinates: occlusal frame, mm.

use crate::error::DentalError;
use crate::frame::ArchFrame;
use jawcad_core::Point3;
use jawcad_mesh::TriMesh;
use serde::Serialize;

/// Options of [`arch_form`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ArchFormOptions {
    /// Depth below the occlusal plane of the crown points (mm). Default 3.
    pub crown_depth_mm: f64,
    /// Polar bins along the arch. Default 48.
    pub bins: usize,
    /// Points of the resampled curve. Default 64.
    pub samples: usize,
}

impl Default for ArchFormOptions {
    fn default() -> Self {
        ArchFormOptions { crown_depth_mm: 3.0, bins: 48, samples: 64 }
    }
}

/// The arch form of one arch.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ArchForm {
    /// The frame it was computed in.
    pub frame: ArchFrame,
    /// Number of crown points (vertices within the depth threshold).
    pub crown_points: usize,
    /// The curve (occlusal frame, mm), from the right distal end (x < 0) to the left one, at equal
    /// arc-length spacing.
    pub curve: Vec<Point3>,
    /// Its length (mm).
    pub length_mm: f64,
    /// Arc length from the right end to the midline crossing (x = 0) (mm).
    pub midline_arc_mm: f64,
}

impl ArchForm {
    /// The point at arc length `s` from the right end (clamped to the curve), linear between samples.
    pub fn at(&self, s: f64) -> Point3 {
        let n = self.curve.len();
        if n == 1 || self.length_mm <= 0.0 {
            return self.curve[0];
        }
        let h = self.length_mm / (n - 1) as f64;
        let t = (s / h).clamp(0.0, (n - 1) as f64);
        let i = (t.floor() as usize).min(n - 2);
        let f = t - i as f64;
        self.curve[i] + (self.curve[i + 1] - self.curve[i]) * f
    }
}

/// Arc lengths of a polyline's vertices.
fn arc_lengths(p: &[Point3]) -> Vec<f64> {
    let mut s = vec![0.0; p.len()];
    for i in 1..p.len() {
        s[i] = s[i - 1] + (p[i] - p[i - 1]).norm();
    }
    s
}

/// The arch form of `mesh` in the occlusal frame `frame` (module documentation).
pub fn arch_form(mesh: &TriMesh, frame: &ArchFrame, opts: &ArchFormOptions) -> Result<ArchForm, DentalError> {
    if !(opts.crown_depth_mm.is_finite() && opts.crown_depth_mm > 0.0) {
        return Err(DentalError::BadOption {
            name: "ArchFormOptions::crown_depth_mm",
            value: opts.crown_depth_mm,
            reason: "must be a positive finite number".into(),
        });
    }
    if !(8..=1000).contains(&opts.bins) {
        return Err(DentalError::BadOption {
            name: "ArchFormOptions::bins",
            value: opts.bins as f64,
            reason: "must be between 8 and 1000".into(),
        });
    }
    if !(4..=10_000).contains(&opts.samples) {
        return Err(DentalError::BadOption {
            name: "ArchFormOptions::samples",
            value: opts.samples as f64,
            reason: "must be between 4 and 10000".into(),
        });
    }
    let what = match frame.jaw {
        crate::Jaw::Upper => "upper arch",
        crate::Jaw::Lower => "lower arch",
    };
    let sign = frame.jaw.crown_sign();
    let iso = frame.scan_to_occlusal;
    let crown: Vec<Point3> = mesh
        .positions()
        .iter()
        .map(|p| iso * p)
        .filter(|q| sign * q.z >= -opts.crown_depth_mm && sign * q.z <= 3.0 * opts.crown_depth_mm)
        .collect();
    if crown.len() < 3 * opts.bins {
        return Err(DentalError::BadInput {
            what: what.into(),
            reason: format!(
                "only {} crown points within {} mm of the occlusal plane; not an arch scan?",
                crown.len(),
                opts.crown_depth_mm
            ),
        });
    }
    let (ymin, ymax) =
        crown.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |m, p| (m.0.min(p.y), m.1.max(p.y)));
    let yc = ymin + 0.6 * (ymax - ymin);
    // Polar angle: 0 toward the front (−y), +90° toward the left (+x).
    let ang: Vec<f64> = crown.iter().map(|p| p.x.atan2(yc - p.y)).collect();
    let (amin, amax) = ang.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |m, a| (m.0.min(*a), m.1.max(*a)));
    let nb = opts.bins;
    let w = (amax - amin) / nb as f64;
    let mut sum = vec![(0.0f64, 0.0f64, 0.0f64, 0usize); nb];
    for (p, a) in crown.iter().zip(&ang) {
        let b = (((a - amin) / w) as usize).min(nb - 1);
        let s = &mut sum[b];
        s.0 += p.x;
        s.1 += p.y;
        s.2 += p.z;
        s.3 += 1;
    }
    let min_count = (crown.len() / (4 * nb)).max(3);
    let mut poly: Vec<Point3> = sum
        .iter()
        .filter(|s| s.3 >= min_count)
        .map(|s| {
            let n = s.3 as f64;
            Point3::new(s.0 / n, s.1 / n, s.2 / n)
        })
        .collect();
    if poly.len() < 4 {
        return Err(DentalError::BadInput {
            what: what.into(),
            reason: "the crown points do not form an arch".into(),
        });
    }
    for _ in 0..2 {
        let old = poly.clone();
        for i in 1..old.len() - 1 {
            poly[i] = Point3::from((old[i - 1].coords + old[i].coords * 2.0 + old[i + 1].coords) * 0.25);
        }
    }
    let s = arc_lengths(&poly);
    let len = s[s.len() - 1];
    let m = opts.samples;
    let mut curve = Vec::with_capacity(m);
    let mut j = 0;
    for k in 0..m {
        let t = len * k as f64 / (m - 1) as f64;
        while j + 2 < s.len() && s[j + 1] < t {
            j += 1;
        }
        let f = if s[j + 1] > s[j] { ((t - s[j]) / (s[j + 1] - s[j])).clamp(0.0, 1.0) } else { 0.0 };
        curve.push(poly[j] + (poly[j + 1] - poly[j]) * f);
    }
    // Midline: first sign change of x along the curve.
    let sc = arc_lengths(&curve);
    let mut mid = 0.5 * len;
    for i in 0..curve.len() - 1 {
        let (a, b) = (curve[i].x, curve[i + 1].x);
        if a <= 0.0 && b > 0.0 {
            mid = sc[i] + (sc[i + 1] - sc[i]) * (-a / (b - a));
            break;
        }
    }
    Ok(ArchForm { frame: *frame, crown_points: crown.len(), curve, length_mm: len, midline_arc_mm: mid })
}
