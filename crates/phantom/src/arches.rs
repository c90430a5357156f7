//! A pair of upper and lower dental arches — 14 individual crowns each on a gingiva base — with a
//! known true bite.
//!
//! Method. *Arch form*: the lower arch is the power curve `y = a·|x|^p` (x = left, y = posterior)
//! through the crown centres, with `a` and `p` fitted so that the canine centres are 26 mm apart and
//! the first-molar centres 45 mm apart (adult mandibular intercanine and intermolar widths, Bishara et
//! al. 1997, *Am J Orthod Dentofacial Orthop* 111:401–409); the upper arch runs 2.8 mm outside it (the
//! buccal overlap of the upper cusps and the incisal overjet), which puts the upper canine centres
//! 33 mm and first-molar centres 50.6 mm apart (about 34 and 54 mm at the cusp tips, as
//! Bishara reports). *Crowns*: superquadrics (elliptical in the occlusal plane, exponent 3 along the
//! tooth axis) mapped from an icosphere (star-shaped, so closed, manifold and genus 0 by
//! construction), with the mesiodistal (MD), buccolingual (BL) widths and crown heights of Wheeler's
//! tables (Nelson & Ash, *Wheeler's Dental Anatomy, Physiology and Occlusion*, 9th ed., 2010), spaced
//! along the arch with 0.3 mm interproximal gaps. *Interdigitation*: the occlusal faces of both arches
//! follow one shared, wavy occlusal surface `Z(x, y)` — raised at the lower premolar and molar cusp
//! tips, lowered at their central fossae — so that each lower cusp meets an upper fossa; each crown
//! rolls off that surface toward its margins. *True bite*: the upper arch is lowered along −z until
//! the first contact, computed exactly between the two triangle meshes by vertical ray casting of
//! every vertex against the other arch's triangles (vertex–face contacts; edge–edge contacts can add at
//! most the sagitta of an edge, ~0.01 mm). *Gingiva*: a closed, swept rounded-rectangle bar under each
//! row of crowns, into which the crowns sink 1.5 mm or more (crowns and gingiva are separate closed
//! shells that intersect, like segmented tooth models; the scan-like outer surface is their union).
//!
//! **Frame** (occlusion frame): x = patient left, y = posterior, z = superior, mm; origin on the
//! occlusal plane (z = 0, the plane of the flat parts of the occlusal faces) at the midline, at the
//! depth of the lower central incisors' centres. The lower arch is returned in this frame; the upper
//! arch is returned in a displaced *start pose*; [`ArchTruth::true_upper_to_occlusion`] moves it into
//! occlusion.

use crate::error::{within, PhantomError};
use jawcad_core::{Isometry3, Point3, UnitQuaternion, Vector3};
use jawcad_mesh::{FaceLabels, TriMesh};
use serde::{Deserialize, Serialize};

/// Upper tooth crowns, central incisor to second molar: MD width, BL width, crown height (mm),
/// Wheeler's tables.
pub const UPPER_CROWNS_MM: [[f64; 3]; 7] = [
    [8.5, 7.0, 10.5],
    [6.5, 6.0, 9.0],
    [7.5, 8.0, 10.0],
    [7.0, 9.0, 8.5],
    [6.5, 9.0, 8.5],
    [10.0, 11.0, 7.5],
    [9.0, 11.0, 7.0],
];
/// Lower tooth crowns, central incisor to second molar: MD width, BL width, crown height (mm),
/// Wheeler's tables.
pub const LOWER_CROWNS_MM: [[f64; 3]; 7] = [
    [5.0, 6.0, 9.0],
    [5.5, 6.5, 9.5],
    [7.0, 7.5, 11.0],
    [7.0, 7.5, 8.5],
    [7.0, 8.0, 8.0],
    [11.0, 10.5, 7.5],
    [10.5, 10.0, 7.0],
];
/// Interproximal gap between neighbouring crowns (mm).
pub const INTERPROXIMAL_GAP_MM: f64 = 0.3;
/// Lower canine and first-molar centre separations the lower arch form is fitted to (mm).
const LOWER_INTERCANINE_MM: f64 = 26.0;
const LOWER_INTERMOLAR_MM: f64 = 45.0;
/// Offset of the upper arch curve outside the lower one (mm).
const UPPER_OFFSET_MM: f64 = 2.8;
/// Crown exponent along the tooth axis (flat occlusal faces); the occlusal-plane section is an ellipse.
const CROWN_EXPONENT: f64 = 3.0;
/// Cusp height and width (as a fraction of the crown's smaller width) of the occlusal surface, and
/// the depth of the central fossae (mm).
const CUSP_HEIGHT_MM: f64 = 1.2;
const CUSP_SIGMA_FRAC: f64 = 0.16;
const FOSSA_DEPTH_MM: f64 = 0.5;
/// Gingiva bar: its occlusal face lies this far from the occlusal plane, its height and width (mm).
const GINGIVA_TOP_MM: f64 = 5.5;
const GINGIVA_HEIGHT_MM: f64 = 9.0;
const GINGIVA_WIDTH_MM: f64 = 12.0;
const GINGIVA_CORNER_MM: f64 = 3.0;
/// The upper arch is first lifted this far before it is closed onto the lower (mm).
const INITIAL_LIFT_MM: f64 = 4.0;
/// Vertex pairs within this distance of the first contact are reported as contacts (mm), at most
/// MAX_CONTACTS of them, closest first.
const CONTACT_REPORT_MM: f64 = 0.02;
const MAX_CONTACTS: usize = 64;

/// The displacement of the upper arch's start pose from occlusion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct StartPose {
    /// Translation after the rotation (mm, occlusion frame).
    pub translation_mm: [f64; 3],
    /// Rotation about the x, y and z axes through the origin, applied in that order (degrees).
    pub rotation_deg: [f64; 3],
}

impl Default for StartPose {
    fn default() -> Self {
        StartPose { translation_mm: [0.8, -1.2, 5.0], rotation_deg: [3.0, -2.0, 1.5] }
    }
}

/// Options of the arch pair.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ArchOptions {
    /// Icosphere subdivision level of each crown (level `l` has `10·4ˡ + 2` vertices). Default 4;
    /// accepted 1–6.
    pub crown_subdivisions: u32,
    /// Samples per mm along the gingiva bar. Default 2.
    pub gingiva_samples_per_mm: f64,
    /// The start pose of the upper arch.
    pub start_pose: StartPose,
}

impl Default for ArchOptions {
    fn default() -> Self {
        ArchOptions { crown_subdivisions: 4, gingiva_samples_per_mm: 2.0, start_pose: StartPose::default() }
    }
}

/// Which arch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Jaw {
    /// Maxillary.
    Upper,
    /// Mandibular.
    Lower,
}

/// One crown of the phantom, in the occlusion frame (the upper at the true bite).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CrownInfo {
    /// Its arch.
    pub jaw: Jaw,
    /// FDI number (11–17, 21–27 upper; 31–37, 41–47 lower).
    pub fdi: u8,
    /// Centre of the crown's superquadric (mm).
    pub center: Point3,
    /// Unit mesiodistal direction (along the arch, distal).
    pub mesiodistal_axis: Vector3,
    /// Unit lingual direction (toward the tongue).
    pub lingual_axis: Vector3,
    /// Mesiodistal width (mm).
    pub mesiodistal_mm: f64,
    /// Buccolingual width (mm).
    pub buccolingual_mm: f64,
    /// Crown height (mm).
    pub height_mm: f64,
}

/// A contact of the true bite: an upper vertex and the point below it on the lower arch, or a
/// lower vertex and the point above it on the upper arch (occlusion frame, mm).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Contact {
    /// Point on the upper arch.
    pub upper: Point3,
    /// Point on the lower arch.
    pub lower: Point3,
    /// Vertical gap between them at the true bite (mm, ≥ 0).
    pub gap_mm: f64,
}

/// The ground truth of an arch pair (contacts at most 64, closest first).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ArchTruth {
    /// The frame of every coordinate.
    pub frame: &'static str,
    /// Rigid motion taking the returned upper arch (start pose) into occlusion with the lower arch.
    pub true_upper_to_occlusion: Isometry3,
    /// The same as a row-major 4 × 4 matrix.
    pub true_upper_to_occlusion_matrix: [[f64; 4]; 4],
    /// The start pose the upper arch was moved to.
    pub start_pose: StartPose,
    /// Every crown (28).
    pub crowns: Vec<CrownInfo>,
    /// The contacts of the true bite (vertex pairs within 0.02 mm of the first contact).
    pub contacts: Vec<Contact>,
}

/// The arch pair.
#[derive(Clone, Debug, PartialEq)]
pub struct ArchPair {
    /// Upper arch (crowns and gingiva, face labels `tooth_<fdi>` and `gingiva`) in the start pose.
    pub upper: TriMesh,
    /// Lower arch (same labels) in the occlusion frame.
    pub lower: TriMesh,
    /// The truth.
    pub truth: ArchTruth,
}

/// A polyline with arc-length parametrisation (x–y plane), symmetric about x = 0 (left half stored).
struct Curve {
    pts: Vec<[f64; 2]>,
    cum: Vec<f64>,
}

impl Curve {
    /// Point and unit tangent (distal, x growing) at arc length `s` from the midline (left half).
    fn at(&self, s: f64) -> ([f64; 2], [f64; 2]) {
        let n = self.pts.len();
        let s = s.clamp(0.0, self.cum[n - 1]);
        let i = match self.cum.binary_search_by(|c| c.total_cmp(&s)) {
            Ok(i) => i.min(n - 2),
            Err(i) => i.saturating_sub(1).min(n - 2),
        };
        let (a, b) = (self.pts[i], self.pts[i + 1]);
        let l = self.cum[i + 1] - self.cum[i];
        let t = if l > 0.0 { (s - self.cum[i]) / l } else { 0.0 };
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let dl = (dx * dx + dy * dy).sqrt();
        ([a[0] + t * dx, a[1] + t * dy], [dx / dl, dy / dl])
    }

    fn from_points(pts: Vec<[f64; 2]>) -> Curve {
        let mut cum = vec![0.0; pts.len()];
        for i in 1..pts.len() {
            cum[i] = cum[i - 1]
                + ((pts[i][0] - pts[i - 1][0]).powi(2) + (pts[i][1] - pts[i - 1][1]).powi(2)).sqrt();
        }
        Curve { pts, cum }
    }
}

/// Arc length of y = a xᵖ from 0 to `x` (Simpson, 400 intervals).
fn power_arc(a: f64, p: f64, x: f64) -> f64 {
    let n = 400;
    let h = x / n as f64;
    let f = |t: f64| (1.0 + (a * p * t.powf(p - 1.0)).powi(2)).sqrt();
    let mut s = f(0.0) + f(x);
    for i in 1..n {
        s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(i as f64 * h);
    }
    s * h / 3.0
}

/// Arc position (mm from the midline) of each crown centre with the widths `w`.
fn crown_arcs(w: &[f64]) -> Vec<f64> {
    let mut s = 0.5 * INTERPROXIMAL_GAP_MM;
    w.iter()
        .map(|&wi| {
            let c = s + 0.5 * wi;
            s += wi + INTERPROXIMAL_GAP_MM;
            c
        })
        .collect()
}

/// Fits y = a|x|ᵖ so that the crown centres at arc lengths `s_c`, `s_m` lie at x = `x_c`, `x_m`.
fn fit_power_curve(s_c: f64, x_c: f64, s_m: f64, x_m: f64) -> (f64, f64) {
    // For each p, the a with arc(x_c) = s_c (arc grows with a); then p by bisection on arc(x_m).
    let a_for = |p: f64| {
        let (mut lo, mut hi) = (0.0, 10.0);
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if power_arc(mid, p, x_c) < s_c {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    let (mut lo, mut hi) = (1.2, 8.0);
    for _ in 0..60 {
        let p = 0.5 * (lo + hi);
        // Larger p: flatter front, steeper back, so a longer arc to the molars.
        if power_arc(a_for(p), p, x_m) < s_m {
            lo = p;
        } else {
            hi = p;
        }
    }
    let p = 0.5 * (lo + hi);
    (a_for(p), p)
}

/// The lower and upper arch curves (left halves, sampled every 0.05 mm of x).
fn arch_curves() -> (Curve, Curve) {
    let lw: Vec<f64> = LOWER_CROWNS_MM.iter().map(|c| c[0]).collect();
    let arcs = crown_arcs(&lw);
    let (a, p) = fit_power_curve(arcs[2], 0.5 * LOWER_INTERCANINE_MM, arcs[5], 0.5 * LOWER_INTERMOLAR_MM);
    let n = 1400;
    let lower: Vec<[f64; 2]> = (0..=n)
        .map(|i| {
            let x = i as f64 * 0.05;
            [x, a * x.powf(p)]
        })
        .collect();
    // Upper: offset outward (away from the tongue: −lingual normal) by UPPER_OFFSET_MM.
    let upper: Vec<[f64; 2]> = (0..=n)
        .map(|i| {
            let x = i as f64 * 0.05;
            let slope = a * p * x.powf(p - 1.0);
            let l = (1.0 + slope * slope).sqrt();
            // Lingual normal (−slope, 1)/l; outward is its negative.
            [x + UPPER_OFFSET_MM * slope / l, a * x.powf(p) - UPPER_OFFSET_MM / l]
        })
        .collect();
    (Curve::from_points(lower), Curve::from_points(upper))
}

/// The shared occlusal surface: raised at the lower posterior cusp tips, lowered at their fossae.
struct OcclusalSurface {
    /// (x, y, amplitude, sigma) of each Gaussian bump, both sides.
    bumps: Vec<[f64; 4]>,
}

impl OcclusalSurface {
    fn z(&self, x: f64, y: f64) -> f64 {
        let mut z = 0.0;
        for b in &self.bumps {
            let r2 = (x - b[0]).powi(2) + (y - b[1]).powi(2);
            if r2 < 16.0 * b[3] * b[3] {
                z += b[2] * (-r2 / (2.0 * b[3] * b[3])).exp();
            }
        }
        z
    }
}

/// Icosphere: unit vertices and outward triangles, subdivided `level` times (the mesh crate's one
/// icosphere, taken apart into unit direction vectors).
fn icosphere(level: u32) -> (Vec<Vector3>, Vec<[u32; 3]>) {
    let (p, t) = jawcad_mesh::primitives::icosphere(Point3::origin(), 1.0, level).into_parts();
    (p.into_iter().map(|q| q.coords).collect(), t)
}

fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// One crown mesh (occlusion frame) from the icosphere.
fn crown_mesh(
    info: &CrownInfo,
    occlusal_dir: f64,
    surface: &OcclusalSurface,
    sphere: &(Vec<Vector3>, Vec<[u32; 3]>),
) -> (Vec<Point3>, Vec<[u32; 3]>) {
    let (a, b, c) = (0.5 * info.mesiodistal_mm, 0.5 * info.buccolingual_mm, 0.5 * info.height_mm);
    let up = Vector3::new(0.0, 0.0, occlusal_dir);
    let e = CROWN_EXPONENT;
    let pts = sphere
        .0
        .iter()
        .map(|d| {
            // Local direction: x → mesiodistal, y → lingual, z → occlusal.
            let r = (((d.x / a).powi(2) + (d.y / b).powi(2)).powf(0.5 * e) + (d.z / c).abs().powf(e))
                .powf(-1.0 / e);
            let (u, v, s) = (r * d.x, r * d.y, r * d.z);
            let mut p = info.center + info.mesiodistal_axis * u + info.lingual_axis * v + up * s;
            let w = smoothstep((s / c - 0.25) / 0.6);
            p.z += w * surface.z(p.x, p.y);
            p
        })
        .collect();
    // Handedness: (mesiodistal, lingual, occlusal) may be a left-handed frame; keep outward order.
    let handed = info.mesiodistal_axis.cross(&info.lingual_axis).dot(&up);
    let tris =
        if handed > 0.0 { sphere.1.clone() } else { sphere.1.iter().map(|t| [t[0], t[2], t[1]]).collect() };
    (pts, tris)
}

/// The closed gingiva bar under a row of crowns: a rounded rectangle (lingual × vertical) swept
/// along the whole arch curve from the right end to the left end, with flat fan caps.
fn gingiva_mesh(
    curve: &Curve,
    end_s: f64,
    top_z: f64,
    down: f64,
    per_mm: f64,
) -> (Vec<Point3>, Vec<[u32; 3]>) {
    // Profile: rounded rectangle in (n, h), h from 0 (occlusal face) to GINGIVA_HEIGHT_MM (away).
    let (hw, hh, r) = (0.5 * GINGIVA_WIDTH_MM, 0.5 * GINGIVA_HEIGHT_MM, GINGIVA_CORNER_MM);
    let per_corner = 8;
    let mut prof = Vec::new();
    let corners = [
        (hw - r, hh - r, 0.0),
        (-(hw - r), hh - r, 90.0),
        (-(hw - r), -(hh - r), 180.0),
        (hw - r, -(hh - r), 270.0),
    ];
    for (cx, cy, start) in corners {
        for k in 0..=per_corner {
            let ang = (start + 90.0 * k as f64 / per_corner as f64).to_radians();
            prof.push((cx + r * ang.cos(), cy + r * ang.sin()));
        }
    }
    let m = prof.len();
    let n_half = ((end_s * per_mm).ceil() as usize).max(4);
    let mut stations = Vec::new();
    for i in (1..=n_half).rev() {
        stations.push(-(i as f64) * end_s / n_half as f64);
    }
    for i in 0..=n_half {
        stations.push(i as f64 * end_s / n_half as f64);
    }
    let mut pts = Vec::with_capacity(stations.len() * m + 2);
    for &s in &stations {
        let (p, t) = curve.at(s.abs());
        let side = if s < 0.0 { -1.0 } else { 1.0 };
        let (px, py) = (side * p[0], p[1]);
        let (tx, ty) = (side * t[0], t[1]);
        // Lingual normal in the plane: the tangent turned toward +y at the midline.
        let (nx, ny) = (-ty * side, tx * side);
        for &(pn, ph) in &prof {
            let h = hh + ph;
            pts.push(Point3::new(px + nx * pn, py + ny * pn, top_z + down * h));
        }
    }
    let ns = stations.len();
    let mut tris = Vec::with_capacity(2 * ns * m + 2 * m);
    for i in 0..ns - 1 {
        for j in 0..m {
            let a = (i * m + j) as u32;
            let b = (i * m + (j + 1) % m) as u32;
            let c = ((i + 1) * m + j) as u32;
            let d = ((i + 1) * m + (j + 1) % m) as u32;
            tris.push([a, c, b]);
            tris.push([b, c, d]);
        }
    }
    for (ring, centre_at) in [(0usize, 0usize), (ns - 1, ns - 1)] {
        let mut cen = Vector3::zeros();
        for j in 0..m {
            cen += pts[centre_at * m + j].coords;
        }
        pts.push(Point3::from(cen / m as f64));
        let ci = (pts.len() - 1) as u32;
        for j in 0..m {
            let a = (ring * m + j) as u32;
            let b = (ring * m + (j + 1) % m) as u32;
            if ring == 0 {
                tris.push([ci, a, b]);
            } else {
                tris.push([ci, b, a]);
            }
        }
    }
    // Orient outward: flip everything if the enclosed volume is negative.
    let mut vol = 0.0;
    let o = pts[0];
    for t in &tris {
        let (a, b, c) = (pts[t[0] as usize] - o, pts[t[1] as usize] - o, pts[t[2] as usize] - o);
        vol += a.dot(&b.cross(&c));
    }
    if vol < 0.0 {
        for t in &mut tris {
            t.swap(1, 2);
        }
    }
    (pts, tris)
}

/// Builds the crowns of one arch (occlusion frame; the upper at the true bite before the lift).
fn crowns_of(jaw: Jaw, curve: &Curve) -> Vec<CrownInfo> {
    let table = match jaw {
        Jaw::Upper => &UPPER_CROWNS_MM,
        Jaw::Lower => &LOWER_CROWNS_MM,
    };
    let widths: Vec<f64> = table.iter().map(|c| c[0]).collect();
    let arcs = crown_arcs(&widths);
    let mut out = Vec::with_capacity(14);
    for (side, quadrant) in
        [(1.0, if jaw == Jaw::Upper { 20 } else { 30 }), (-1.0, if jaw == Jaw::Upper { 10 } else { 40 })]
    {
        for (i, c) in table.iter().enumerate() {
            let (p, t) = curve.at(arcs[i]);
            let occl = if jaw == Jaw::Upper { 1.0 } else { -1.0 };
            let tangent = Vector3::new(side * t[0], t[1], 0.0);
            let lingual = Vector3::new(-t[1] * side, t[0], 0.0);
            out.push(CrownInfo {
                jaw,
                fdi: quadrant + 1 + i as u8,
                center: Point3::new(side * p[0], p[1], occl * 0.5 * c[2]),
                mesiodistal_axis: tangent,
                lingual_axis: lingual,
                mesiodistal_mm: c[0],
                buccolingual_mm: c[1],
                height_mm: c[2],
            });
        }
    }
    out.sort_by_key(|c| c.fdi);
    out
}

/// The occlusal surface from the lower posterior crowns: cusps at (±0.45 MD, ±0.5 BL) half-widths for
/// molars, (0, ±0.5) for premolars, fossae at the centres.
fn occlusal_surface(lower: &[CrownInfo]) -> OcclusalSurface {
    let mut bumps = Vec::new();
    for c in lower {
        let tooth = c.fdi % 10;
        if tooth < 4 {
            continue;
        }
        let sigma = CUSP_SIGMA_FRAC * c.mesiodistal_mm.min(c.buccolingual_mm);
        let us: &[f64] = if tooth >= 6 { &[-0.45, 0.45] } else { &[0.0] };
        for &u in us {
            for v in [-0.5, 0.5] {
                let p = c.center
                    + c.mesiodistal_axis * (u * 0.5 * c.mesiodistal_mm)
                    + c.lingual_axis * (v * 0.5 * c.buccolingual_mm);
                bumps.push([p.x, p.y, CUSP_HEIGHT_MM, sigma]);
            }
        }
        bumps.push([c.center.x, c.center.y, -FOSSA_DEPTH_MM, 1.6 * sigma]);
    }
    OcclusalSurface { bumps }
}

/// Vertical closing distance: how far `upper` can move along −z before touching `lower` (mm), with
/// the pairs that realise it within `CONTACT_REPORT_MM`. Vertex–face contacts both ways, by vertical
/// rays against the other mesh's triangles binned on a 1 mm grid of the x–y plane.
fn closing_distance(upper: &TriMesh, lower: &TriMesh) -> (f64, Vec<Contact>) {
    struct Bins {
        min: [f64; 2],
        n: [usize; 2],
        cells: Vec<Vec<u32>>,
    }
    let bin = |m: &TriMesh| -> Bins {
        let bb =
            m.bounding_box().unwrap_or(jawcad_core::Aabb { min: Point3::origin(), max: Point3::origin() });
        let min = [bb.min.x, bb.min.y];
        let n = [((bb.max.x - min[0]).ceil() as usize + 1), ((bb.max.y - min[1]).ceil() as usize + 1)];
        let mut cells = vec![Vec::new(); n[0] * n[1]];
        for t in 0..m.n_triangles() {
            let tri = m.triangle(t);
            let (mut x0, mut x1, mut y0, mut y1) =
                (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
            for p in &tri {
                x0 = x0.min(p.x);
                x1 = x1.max(p.x);
                y0 = y0.min(p.y);
                y1 = y1.max(p.y);
            }
            let cx = |x: f64| (((x - min[0]).floor()) as usize).min(n[0] - 1);
            let cy = |y: f64| (((y - min[1]).floor()) as usize).min(n[1] - 1);
            for j in cy(y0)..=cy(y1) {
                for i in cx(x0)..=cx(x1) {
                    cells[i + n[0] * j].push(t as u32);
                }
            }
        }
        Bins { min, n, cells }
    };
    // Heights of the surface of `m` on the vertical line through (x, y).
    fn heights(m: &TriMesh, b: &Bins, x: f64, y: f64, mut f: impl FnMut(f64)) {
        let (fx, fy) = ((x - b.min[0]).floor(), (y - b.min[1]).floor());
        if fx < 0.0 || fy < 0.0 || fx as usize >= b.n[0] || fy as usize >= b.n[1] {
            return;
        }
        for &t in &b.cells[fx as usize + b.n[0] * fy as usize] {
            let [p0, p1, p2] = m.triangle(t as usize);
            let det = (p1.x - p0.x) * (p2.y - p0.y) - (p2.x - p0.x) * (p1.y - p0.y);
            if det == 0.0 {
                continue;
            }
            let l1 = ((x - p0.x) * (p2.y - p0.y) - (p2.x - p0.x) * (y - p0.y)) / det;
            let l2 = ((p1.x - p0.x) * (y - p0.y) - (x - p0.x) * (p1.y - p0.y)) / det;
            if l1 >= 0.0 && l2 >= 0.0 && l1 + l2 <= 1.0 {
                f(p0.z + l1 * (p1.z - p0.z) + l2 * (p2.z - p0.z));
            }
        }
    }
    let (bu, bl) = (bin(upper), bin(lower));
    let mut cands: Vec<(f64, Point3, Point3)> = Vec::new();
    for p in upper.positions() {
        heights(lower, &bl, p.x, p.y, |z| {
            if z <= p.z {
                cands.push((p.z - z, *p, Point3::new(p.x, p.y, z)));
            }
        });
    }
    for p in lower.positions() {
        heights(upper, &bu, p.x, p.y, |z| {
            if z >= p.z {
                cands.push((z - p.z, Point3::new(p.x, p.y, z), *p));
            }
        });
    }
    let best = cands.iter().map(|c| c.0).fold(f64::INFINITY, f64::min);
    let mut contacts: Vec<Contact> = cands
        .iter()
        .filter(|c| c.0 <= best + CONTACT_REPORT_MM)
        .map(|c| Contact { upper: c.1, lower: c.2, gap_mm: c.0 - best })
        .collect();
    contacts.sort_by(|a, b| a.gap_mm.total_cmp(&b.gap_mm).then(a.upper.x.total_cmp(&b.upper.x)));
    contacts.truncate(MAX_CONTACTS);
    for c in &mut contacts {
        c.upper.z -= best;
    }
    (best, contacts)
}

fn assemble(parts: Vec<(String, Vec<Point3>, Vec<[u32; 3]>)>) -> TriMesh {
    let mut pos = Vec::new();
    let mut tris = Vec::new();
    let mut labels = FaceLabels::default();
    for (name, p, t) in parts {
        let off = pos.len() as u32;
        let label = labels.names.len() as u32;
        labels.names.push(name);
        pos.extend(p);
        labels.per_triangle.extend(std::iter::repeat_n(label, t.len()));
        tris.extend(t.into_iter().map(|t| [t[0] + off, t[1] + off, t[2] + off]));
    }
    let mut m = TriMesh::from_parts_trusted(pos, tris);
    // One label per triangle, every label named: cannot fail.
    let _ = m.set_face_labels(Some(labels));
    m
}

/// The isometry of a start pose: rotation about x, then y, then z, then the translation.
pub fn start_isometry(pose: &StartPose) -> Isometry3 {
    let [rx, ry, rz] = pose.rotation_deg.map(f64::to_radians);
    let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rz)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), ry)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), rx);
    let t = pose.translation_mm;
    Isometry3::from_parts(Vector3::new(t[0], t[1], t[2]).into(), rot)
}

/// The arch pair (see the module documentation).
pub fn arches(opts: &ArchOptions) -> Result<ArchPair, PhantomError> {
    let level = opts.crown_subdivisions;
    within("ArchOptions::crown_subdivisions", level as f64, 1.0, 6.0, "must be between 1 and 6")?;
    within(
        "ArchOptions::gingiva_samples_per_mm",
        opts.gingiva_samples_per_mm,
        0.2,
        20.0,
        "must be between 0.2 and 20",
    )?;
    for (i, v) in opts.start_pose.translation_mm.iter().chain(opts.start_pose.rotation_deg.iter()).enumerate()
    {
        let name = if i < 3 {
            "ArchOptions::start_pose.translation_mm"
        } else {
            "ArchOptions::start_pose.rotation_deg"
        };
        within(name, *v, -90.0, 90.0, "must be between -90 and 90")?;
    }
    let (lower_curve, upper_curve) = arch_curves();
    let lower_crowns = crowns_of(Jaw::Lower, &lower_curve);
    let mut upper_crowns = crowns_of(Jaw::Upper, &upper_curve);
    let surface = occlusal_surface(&lower_crowns);
    let sphere = icosphere(level);
    let build = |crowns: &[CrownInfo], occl: f64, curve: &Curve, table: &[[f64; 3]; 7]| -> TriMesh {
        let mut parts = Vec::new();
        for c in crowns {
            let (p, t) = crown_mesh(c, occl, &surface, &sphere);
            parts.push((format!("tooth_{}", c.fdi), p, t));
        }
        let widths: Vec<f64> = table.iter().map(|c| c[0]).collect();
        let arcs = crown_arcs(&widths);
        let end = arcs[6] + 0.5 * widths[6] + 1.0;
        let (p, t) = gingiva_mesh(curve, end, -occl * GINGIVA_TOP_MM, -occl, opts.gingiva_samples_per_mm);
        parts.push(("gingiva".to_string(), p, t));
        assemble(parts)
    };
    let lower = build(&lower_crowns, 1.0, &lower_curve, &LOWER_CROWNS_MM);
    let mut upper = build(&upper_crowns, -1.0, &upper_curve, &UPPER_CROWNS_MM);
    // Close the bite: lift, then lower until the first contact.
    let lift = Isometry3::translation(0.0, 0.0, INITIAL_LIFT_MM);
    upper.transform(&lift);
    let (gap, contacts) = closing_distance(&upper, &lower);
    // The arches always overlap in plan view, so a contact exists; keep the lift if none were found.
    let gap = if gap.is_finite() { gap } else { 0.0 };
    let drop = Isometry3::translation(0.0, 0.0, -gap);
    upper.transform(&drop);
    let dz = INITIAL_LIFT_MM - gap;
    for c in &mut upper_crowns {
        c.center.z += dz;
    }
    let start = start_isometry(&opts.start_pose);
    upper.transform(&start);
    let truth_iso = start.inverse();
    let mat = jawcad_core::isometry_to_rows(&truth_iso);
    let mut crowns = upper_crowns;
    crowns.extend(lower_crowns);
    Ok(ArchPair {
        upper,
        lower,
        truth: ArchTruth {
            frame: "occlusion frame: x = patient left, y = posterior, z = superior, mm; origin on the \
                    occlusal plane at the midline vertex of the lower arch curve",
            true_upper_to_occlusion: truth_iso,
            true_upper_to_occlusion_matrix: mat,
            start_pose: opts.start_pose,
            crowns,
            contacts,
        },
    })
}
