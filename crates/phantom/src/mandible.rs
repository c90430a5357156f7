//! A procedural adult mandible: a signed-distance field built from smooth unions of swept and extruded
//! primitives, its polygonised surface and its landmarks.
//!
//! Method: implicit modelling with signed distances and the polynomial smooth minimum (Quílez 2013,
//! see [`crate::sdf`]); the surface is extracted with marching cubes
//! ([`jawcad_volume::isosurface::isosurface_fn`], Lorensen & Cline 1987). Dimensions are typical
//! adult values from the osteometric literature (Martin & Saller 1957 measurement definitions; see
//! `docs/phantoms.md` for the sources and the target ranges):
//!
//! | measure | phantom (scale 1, measured by `tests/mandible.rs`) | literature range |
//! |---|---|---|
//! | bicondylar width (lateral condylar poles) | 112.7 mm | 100–125 mm |
//! | bigonial width | 96.5 mm | 88–104 mm |
//! | ramus height (condylion–gonion) | 56.6 mm | 50–65 mm |
//! | symphysis height (infradentale–menton) | 33.4 mm | 28–36 mm |
//! | body height at the first molar | 27.1 mm | 25–32 mm |
//! | body thickness at the first molar | 13.0 mm | 10–15 mm |
//! | gonial angle (lateral projection, Co–Go–Me; by construction 122° between the posterior and lower borders) | 118° | 115–135° |
//! | condyle (mediolateral × anteroposterior) | 19 × 9 mm | 15–22 × 7–11 mm |
//! | sigmoid notch depth | 12.4 mm | 10–16 mm |
//!
//! Construction: in a *mandibular-plane frame* (x = patient left, y = posterior, w = up normal to the
//! lower border, lower border at w = 0, the symphysis' centre line at x = y = 0) the body is a rounded
//! rectangular cross-section (height H, thickness T, both tapering) swept along the parabola
//! `y = k x²` that reaches the gonial angle at `(±44, 70)`; the chin is an ellipsoid blended onto the
//! symphysis; each ramus is a 2-D polygon (angle, posterior border, condylar neck, sigmoid notch,
//! coronoid process, anterior border) extruded to a tapering plate with rounded rims, set in a plane
//! flared 14° from the sagittal plane; the condyle is an ellipsoid on a capsule neck, its long axis
//! turned 15° so that the medial pole lies posterior. The field is mirror-symmetric in x.
//!
//! **Output frame** (the frame of the SDF, the mesh and the landmarks; patient LPS axes): x = patient
//! left, y = posterior, z = superior, millimetres, **origin at the midpoint of the two condyle
//! centres** (the hinge axis), with the mandibular plane descending anteriorly at 25° to the x–y
//! plane (the Frankfort–mandibular plane angle of Tweed, ≈ 25°), so that the x–y plane is
//! Frankfort-horizontal-like. Scaling is about that origin.

use crate::error::{positive, within, PhantomError};
use crate::grid::sample_narrow_band;
use crate::sdf::{capsule, ellipsoid, extrude, polygon_2d, project_to_surface, rounded_box_2d, smooth_min};
use jawcad_core::{Aabb, Matrix3, Point3, Vector3};
use jawcad_mesh::TriMesh;
use jawcad_volume::isosurface::{isosurface_fn, Inside, IsoOptions};
use serde::{Deserialize, Serialize};

/// Options of the mandible phantom.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MandibleOptions {
    /// Uniform scale about the origin (between the condyles); 1 is the adult size documented in the
    /// module. Accepted range 0.2–5.
    pub scale: f64,
    /// Marching-cubes grid step (mm) of the surface. Default 0.6 mm; accepted ≥ 0.05 mm.
    pub resolution_mm: f64,
}

impl Default for MandibleOptions {
    fn default() -> Self {
        MandibleOptions { scale: 1.0, resolution_mm: 0.6 }
    }
}

/// A pair of left and right points (output frame, mm).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Bilateral {
    /// On the patient's left (x > 0).
    pub left: Point3,
    /// On the patient's right (x < 0).
    pub right: Point3,
}

/// Muscle insertion (attachment) points on the mandible, each on the surface.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MuscleInsertions {
    /// Superficial masseter: lateral surface of the gonial angle (masseteric tuberosity).
    pub masseter_superficial: Bilateral,
    /// Deep masseter: lateral surface of the upper ramus.
    pub masseter_deep: Bilateral,
    /// Medial pterygoid: medial surface of the gonial angle (pterygoid tuberosity).
    pub medial_pterygoid: Bilateral,
    /// Temporalis: medial surface of the coronoid process near its tip.
    pub temporalis: Bilateral,
    /// Lateral pterygoid: pterygoid fovea, anteromedial condylar neck.
    pub lateral_pterygoid: Bilateral,
    /// Anterior belly of the digastric: digastric fossa, lingual lower border beside the midline.
    pub digastric: Bilateral,
}

/// Named landmarks of the mandible phantom (output frame, mm). Every point is on the surface
/// (zero level set of the SDF, projected to 1e-6 mm) except the condyle centres.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MandibleLandmarks {
    /// Description of the frame, written into the JSON.
    pub frame: &'static str,
    /// Condylion superius: the top of each condyle.
    pub condylion: Bilateral,
    /// Centre of each condylar ellipsoid (inside the bone; the hinge axis, not on the surface).
    pub condyle_center: Bilateral,
    /// Lateral pole of each condyle (defines the bicondylar width).
    pub condyle_lateral_pole: Bilateral,
    /// Gonion: the lateral point of the rounded gonial angle.
    pub gonion: Bilateral,
    /// Tip of each coronoid process.
    pub coronoid_tip: Bilateral,
    /// A point in each sigmoid (mandibular) notch.
    pub sigmoid_notch: Bilateral,
    /// Menton: lowest point of the symphysis.
    pub menton: Point3,
    /// Pogonion: most anterior point of the chin.
    pub pogonion: Point3,
    /// Incisal bite point: the alveolar crest at the midline (infradentale).
    pub bite_incisal: Point3,
    /// First-molar bite points: the alveolar crest at the first molars.
    pub bite_first_molar: Bilateral,
    /// Muscle insertions.
    pub muscles: MuscleInsertions,
}

impl MandibleLandmarks {
    /// Every on-surface landmark with its name (`gonion_left`, ...); the condyle centres are left out.
    pub fn surface_points(&self) -> Vec<(String, Point3)> {
        let mut v = Vec::new();
        let mut bi = |name: &str, b: &Bilateral| {
            v.push((format!("{name}_left"), b.left));
            v.push((format!("{name}_right"), b.right));
        };
        bi("condylion", &self.condylion);
        bi("condyle_lateral_pole", &self.condyle_lateral_pole);
        bi("gonion", &self.gonion);
        bi("coronoid_tip", &self.coronoid_tip);
        bi("sigmoid_notch", &self.sigmoid_notch);
        bi("bite_first_molar", &self.bite_first_molar);
        let m = &self.muscles;
        bi("masseter_superficial", &m.masseter_superficial);
        bi("masseter_deep", &m.masseter_deep);
        bi("medial_pterygoid", &m.medial_pterygoid);
        bi("temporalis", &m.temporalis);
        bi("lateral_pterygoid", &m.lateral_pterygoid);
        bi("digastric", &m.digastric);
        v.push(("menton".to_string(), self.menton));
        v.push(("pogonion".to_string(), self.pogonion));
        v.push(("bite_incisal".to_string(), self.bite_incisal));
        v
    }
}

/// The mandible phantom: its closed surface and its landmarks.
#[derive(Clone, Debug, PartialEq)]
pub struct MandiblePhantom {
    /// Closed, edge-manifold, outward-oriented surface (output frame, mm).
    pub mesh: TriMesh,
    /// Landmarks on that surface.
    pub landmarks: MandibleLandmarks,
}

// ---------------------------------------------------------------------------------------------------
// Geometry constants (mandibular-plane frame, mm, scale 1). Sources in docs/phantoms.md.

/// Mandibular-plane angle to the Frankfort-like x–y plane of the output frame (degrees).
const MANDIBULAR_PLANE_DEG: f64 = 25.0;
/// Half-width and depth of the body arch at the gonial angle: the parabola passes (±44, 70).
const ARCH_END_X: f64 = 44.0;
const ARCH_END_Y: f64 = 70.0;
/// Body height H and thickness T along u = |x*| / ARCH_END_X (piecewise linear).
const BODY_HEIGHT: [[f64; 2]; 4] = [[0.0, 29.5], [0.3, 29.5], [0.59, 27.0], [1.0, 25.0]];
const BODY_THICKNESS: [[f64; 2]; 5] = [[0.0, 14.5], [0.3, 12.0], [0.59, 13.0], [0.85, 12.5], [1.0, 11.0]];
/// Corner radius of the body cross-section as a fraction of half its thickness.
const BODY_CORNER: f64 = 0.8;
/// Chin (mental protuberance) ellipsoid: centre and semi-axes.
const CHIN_CENTER: [f64; 3] = [0.0, -3.5, 9.0];
const CHIN_AXES: [f64; 3] = [14.0, 5.5, 9.0];
/// Backward lean of the symphysis: y-shear per mm of height at the midline (tan 18°), fading
/// (smoothstep) to zero at |x| = SHEAR_FADE_X.
const SYMPHYSIS_SHEAR: f64 = 0.325;
const SHEAR_FADE_X: f64 = 22.0;
/// Flare of the ramus plane from the sagittal plane (degrees, posterior border lateral).
const RAMUS_FLARE_DEG: f64 = 14.0;
/// Ramus outline in its plane (a = posterior along the plane, b = up), before dilation by
/// RAMUS_ROUND: angle, posterior border, neck, sigmoid notch, coronoid tip, anterior border, body.
const RAMUS_POLYGON: [[f64; 2]; 9] = [
    [0.5, 1.5],
    [23.0, 37.0],
    [18.0, 37.5],
    [10.5, 34.0],
    [-3.0, 47.0],
    [-8.5, 39.0],
    [-13.0, 24.0],
    [-24.0, 16.0],
    [-24.0, 1.5],
];
const RAMUS_ROUND: f64 = 1.5;
/// Ramus half-thickness at b = 0 and its decrease per mm of height.
const RAMUS_HALF_THICKNESS: f64 = 3.6;
const RAMUS_TAPER: f64 = 0.03;
/// Rim rounding as a fraction of the local half-thickness.
const RAMUS_RIM: f64 = 0.85;
/// Condyle centre in the ramus frame (a, b, n) and its semi-axes (mediolateral, AP, vertical).
const CONDYLE_CENTER: [f64; 3] = [27.0, 44.0, -3.5];
const CONDYLE_AXES: [f64; 3] = [9.5, 4.5, 5.0];
/// Rotation of the condyle's long axis about the vertical (degrees; medial pole posterior).
const CONDYLE_TWIST_DEG: f64 = 15.0;
/// Base of the condylar neck in the ramus frame (a, b) and its radius.
const NECK_BASE: [f64; 2] = [21.0, 36.0];
const NECK_RADIUS: f64 = 4.2;
/// Smooth-union blend radii (mm).
const BLEND_CHIN: f64 = 4.0;
const BLEND_RAMUS: f64 = 8.0;
const BLEND_CONDYLE: f64 = 2.5;
const BLEND_PROCESS: f64 = 3.0;
/// Arc length (mm, along the body curve from the midline) of the lower first molar's centre: the sum
/// of the mesiodistal widths of the lower incisors, canine and premolars plus half the first molar's
/// (Wheeler: 5.0 + 5.5 + 7.0 + 7.0 + 7.0 + 11.0 / 2).
pub(crate) const LOWER_FIRST_MOLAR_ARC_MM: f64 = 37.0;

/// Largest number of grid samples a generator accepts (the distance grid is f64: 2.4 GB).
pub(crate) const MAX_SAMPLES: usize = 300_000_000;

/// The mandible's signed-distance field (mm, negative inside) in the output frame.
#[derive(Clone, Debug, PartialEq)]
pub struct MandibleSdf {
    scale: f64,
    /// Output = rot · (scale · construction) + offset.
    rot: Matrix3,
    offset: Vector3,
    k: f64,
    ramus_origin: Vector3,
    e_a: Vector3,
    e_n: Vector3,
    condyle_c: Vector3,
    condyle_rot: Matrix3,
    neck_base: Vector3,
    /// Construction-frame box (x folded to ≥ 0) outside which the box distance is returned.
    lo: Vector3,
    hi: Vector3,
    /// Bounding spheres (construction frame) of the ramus plate and of the condylar process.
    ramus_sphere: (Vector3, f64),
    process_sphere: (Vector3, f64),
    /// Tight output-frame bounding box of the bone.
    tight: Aabb,
}

fn lerp_profile(table: &[[f64; 2]], u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    for w in table.windows(2) {
        if u <= w[1][0] {
            let t = (u - w[0][0]) / (w[1][0] - w[0][0]);
            return w[0][1] + t * (w[1][1] - w[0][1]);
        }
    }
    table[table.len() - 1][1]
}

impl MandibleSdf {
    /// The field for `scale` (see [`MandibleOptions::scale`]).
    pub fn new(scale: f64) -> Result<Self, PhantomError> {
        within("MandibleOptions::scale", scale, 0.2, 5.0, "must be between 0.2 and 5")?;
        let k = ARCH_END_Y / (ARCH_END_X * ARCH_END_X);
        let phi = RAMUS_FLARE_DEG.to_radians();
        let e_a = Vector3::new(phi.sin(), phi.cos(), 0.0);
        let e_n = Vector3::new(phi.cos(), -phi.sin(), 0.0);
        let ramus_origin = Vector3::new(ARCH_END_X, ARCH_END_Y, 0.0);
        let in_ramus = |a: f64, b: f64, n: f64| ramus_origin + e_a * a + Vector3::z() * b + e_n * n;
        let condyle_c = in_ramus(CONDYLE_CENTER[0], CONDYLE_CENTER[1], CONDYLE_CENTER[2]);
        let neck_base = in_ramus(NECK_BASE[0], NECK_BASE[1], 0.0);
        let beta = CONDYLE_TWIST_DEG.to_radians();
        // Rows: the condyle's mediolateral, anteroposterior and vertical axes (construction frame).
        let condyle_rot =
            Matrix3::new(beta.cos(), -beta.sin(), 0.0, beta.sin(), beta.cos(), 0.0, 0.0, 0.0, 1.0);
        let th = MANDIBULAR_PLANE_DEG.to_radians();
        let rot = Matrix3::new(1.0, 0.0, 0.0, 0.0, th.cos(), -th.sin(), 0.0, th.sin(), th.cos());
        // Midpoint of the two condyle centres (x cancels by symmetry) goes to the origin.
        let mid = Vector3::new(0.0, condyle_c.y, condyle_c.z);
        let offset = -(rot * mid) * scale;
        let (amin, amax, bmin, bmax) = RAMUS_POLYGON.iter().fold(
            (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY),
            |(a0, a1, b0, b1), v| (a0.min(v[0]), a1.max(v[0]), b0.min(v[1]), b1.max(v[1])),
        );
        let plate_r = (0.5 * (amax - amin)).hypot(0.5 * (bmax - bmin)) + RAMUS_ROUND;
        let ramus_sphere = (
            in_ramus(0.5 * (amin + amax), 0.5 * (bmin + bmax), 0.0),
            plate_r.hypot(RAMUS_HALF_THICKNESS) + 0.5,
        );
        let process_sphere = (
            (neck_base + condyle_c) * 0.5,
            0.5 * (condyle_c - neck_base).norm() + CONDYLE_AXES[0].max(NECK_RADIUS) + 0.5,
        );
        let mut sdf = MandibleSdf {
            scale,
            rot,
            offset,
            k,
            ramus_origin,
            e_a,
            e_n,
            condyle_c,
            condyle_rot,
            neck_base,
            lo: Vector3::new(-1.0, -16.0, -6.0),
            hi: Vector3::new(64.0, 106.0, 62.0),
            ramus_sphere,
            process_sphere,
            tight: Aabb { min: Point3::origin(), max: Point3::origin() },
        };
        sdf.tight = sdf.sampled_box();
        Ok(sdf)
    }

    /// The bounding box of the bone from the inside samples of a 3 mm (× scale) grid over the loose
    /// box, grown by 6 mm (× scale), more than a sample step's diagonal (5.2 mm).
    fn sampled_box(&self) -> Aabb {
        let loose = self.loose_box();
        let step = 3.0 * self.scale;
        let ext = loose.extent();
        let n = |e: f64| (e / step).ceil() as usize + 1;
        let (nx, ny, nz) = (n(ext.x), n(ext.y), n(ext.z));
        let mut bb: Option<Aabb> = None;
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let p = loose.min + Vector3::new(i as f64, j as f64, k as f64) * step;
                    if self.distance(&p) < 0.0 {
                        match &mut bb {
                            Some(b) => b.grow(&p),
                            None => bb = Some(Aabb { min: p, max: p }),
                        }
                    }
                }
            }
        }
        bb.map(|b| b.inflated(6.0 * self.scale)).unwrap_or(loose)
    }

    /// The uniform scale.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// Output-frame point of a construction-frame point.
    pub(crate) fn to_output(&self, c: &Vector3) -> Point3 {
        Point3::from(self.rot * (c * self.scale) + self.offset)
    }

    /// Construction-frame point of an output-frame point.
    pub(crate) fn to_construction(&self, p: &Point3) -> Vector3 {
        self.rot.transpose() * (p.coords - self.offset) / self.scale
    }

    /// Signed distance (mm, negative inside the bone) at `p` (output frame). Approximately Euclidean
    /// near the surface (exact for the extruded and swept parts away from blends); far outside the
    /// bounding box it is the distance to the box, a lower bound.
    pub fn distance(&self, p: &Point3) -> f64 {
        let c = self.to_construction(p);
        self.eval_construction(&c) * self.scale
    }

    /// Bounding box of the bone in the output frame (mm), padded by about 1–6 mm (× scale).
    pub fn bounding_box(&self) -> Aabb {
        self.tight
    }

    /// The rotated construction box: contains the bone, loosely.
    fn loose_box(&self) -> Aabb {
        let (lo, hi) = (self.lo, self.hi);
        let first = self.to_output(&Vector3::new(-hi.x, lo.y, lo.z));
        let mut bb = Aabb { min: first, max: first };
        for &x in &[-hi.x, hi.x] {
            for &y in &[lo.y, hi.y] {
                for &z in &[lo.z, hi.z] {
                    bb.grow(&self.to_output(&Vector3::new(x, y, z)));
                }
            }
        }
        bb
    }

    fn eval_construction(&self, c: &Vector3) -> f64 {
        let q = Vector3::new(c.x.abs(), c.y, c.z);
        // Outside the padded box, the distance to the box is a lower bound of the true distance.
        let out = Vector3::new(
            (self.lo.x - q.x).max(q.x - self.hi.x).max(0.0),
            (self.lo.y - q.y).max(q.y - self.hi.y).max(0.0),
            (self.lo.z - q.z).max(q.z - self.hi.z).max(0.0),
        );
        let box_d = out.norm();
        if box_d > 2.0 {
            return box_d;
        }
        let sheared = Self::shear(&q);
        let mut d = self.body(&sheared);
        d = smooth_min(d, self.chin(&sheared), BLEND_CHIN);
        // A part whose bounding sphere is farther than the blend radius beyond the current distance
        // cannot change the smooth minimum (h = 0 there), so it is skipped.
        if (q - self.ramus_sphere.0).norm() - self.ramus_sphere.1 < d + BLEND_RAMUS {
            d = smooth_min(d, self.ramus(&q), BLEND_RAMUS);
        }
        if (q - self.process_sphere.0).norm() - self.process_sphere.1 < d + BLEND_PROCESS {
            d = smooth_min(d, self.process(&q), BLEND_PROCESS);
        }
        d
    }

    /// The symphysis leans back: a y-shear proportional to height, fading out laterally. Applied to
    /// the folded construction point before the body, the chin and the teeth are evaluated.
    pub(crate) fn shear(q: &Vector3) -> Vector3 {
        let fade = (1.0 - q.x / SHEAR_FADE_X).max(0.0);
        Vector3::new(q.x, q.y - SYMPHYSIS_SHEAR * fade * fade * (3.0 - 2.0 * fade) * q.z, q.z)
    }

    /// The alveolar crest at arc length `s` (mm, scale 1) from the midline on the left side, in the
    /// sheared construction frame: point (on the crest, w = body height), unit tangent (lateral-
    /// posterior) and unit lingual normal (in the horizontal plane).
    pub(crate) fn crest_frame(&self, s: f64) -> (Vector3, Vector3, Vector3) {
        let (x, y, h) = self.arch_point_at_arc(s);
        let slope = 2.0 * self.k * x;
        let l = (1.0 + slope * slope).sqrt();
        (Vector3::new(x, y, h), Vector3::new(1.0, slope, 0.0) / l, Vector3::new(-slope, 1.0, 0.0) / l)
    }

    /// Closest parameter x* ≥ 0 on the parabola y = k x² to the in-plane point (px ≥ 0, py):
    /// the positive root of 2k²x³ + (1 − 2k·py)x − px = 0, by Newton from an upper bound (the cubic is
    /// convex and increasing there, so the iteration decreases monotonically onto the root).
    fn arch_param(&self, px: f64, py: f64) -> f64 {
        let k = self.k;
        let a = 2.0 * k * k;
        let c = 1.0 - 2.0 * k * py;
        let mut x = if c >= 0.0 {
            if px <= 0.0 {
                return 0.0;
            }
            (px / a).cbrt().min(if c > 0.0 { px / c } else { f64::INFINITY })
        } else {
            ((-c).sqrt() / k).max((px / (k * k)).cbrt())
        };
        for _ in 0..40 {
            let g = a * x * x * x + c * x - px;
            let dg = 3.0 * a * x * x + c;
            if dg <= 0.0 {
                break;
            }
            let step = g / dg;
            x -= step;
            if step.abs() < 1e-10 {
                break;
            }
        }
        x.max(0.0)
    }

    /// The body: a rounded rectangle swept along the arch parabola, flat-ended at the gonial angle.
    fn body(&self, q: &Vector3) -> f64 {
        let k = self.k;
        let xs = self.arch_param(q.x, q.y);
        let clamped = xs > ARCH_END_X;
        let xs = xs.min(ARCH_END_X);
        let slope = 2.0 * k * xs;
        let l = (1.0 + slope * slope).sqrt();
        let (ox, oy) = (q.x - xs, q.y - k * xs * xs);
        let qn = (-slope * ox + oy) / l;
        let u = xs / ARCH_END_X;
        let h = lerp_profile(&BODY_HEIGHT, u);
        let t = lerp_profile(&BODY_THICKNESS, u);
        let d2 = rounded_box_2d(qn, q.z - 0.5 * h, 0.5 * t, 0.5 * h, BODY_CORNER * 0.5 * t);
        if clamped {
            let qt = (ox + slope * oy) / l;
            extrude(d2, qt)
        } else {
            d2
        }
    }

    fn chin(&self, q: &Vector3) -> f64 {
        let v = Vector3::new(q.x - CHIN_CENTER[0], q.y - CHIN_CENTER[1], q.z - CHIN_CENTER[2]);
        ellipsoid(&v, &Vector3::new(CHIN_AXES[0], CHIN_AXES[1], CHIN_AXES[2]))
    }

    /// Ramus coordinates (a, b, n) of a construction point.
    fn ramus_coords(&self, q: &Vector3) -> (f64, f64, f64) {
        let r = q - self.ramus_origin;
        (r.dot(&self.e_a), q.z, r.dot(&self.e_n))
    }

    fn ramus(&self, q: &Vector3) -> f64 {
        let (a, b, n) = self.ramus_coords(q);
        let d2 = polygon_2d(a, b, &RAMUS_POLYGON) - RAMUS_ROUND;
        let h = (RAMUS_HALF_THICKNESS - RAMUS_TAPER * b.max(0.0)).max(1.0);
        let re = RAMUS_RIM * h;
        extrude(d2 + re, n.abs() - h + re) - re
    }

    /// The condylar process: capsule neck and ellipsoidal condyle.
    fn process(&self, q: &Vector3) -> f64 {
        let neck = capsule(
            &Point3::from(*q),
            &Point3::from(self.neck_base),
            &Point3::from(self.condyle_c),
            NECK_RADIUS,
        );
        let local = self.condyle_rot * (q - self.condyle_c);
        let cond = ellipsoid(&local, &Vector3::new(CONDYLE_AXES[0], CONDYLE_AXES[1], CONDYLE_AXES[2]));
        smooth_min(neck, cond, BLEND_CONDYLE)
    }

    /// Arch point (construction frame, x ≥ 0, on the lower border plane) at arc length `s` (mm)
    /// from the midline, with the body height there.
    fn arch_point_at_arc(&self, s: f64) -> (f64, f64, f64) {
        let k = self.k;
        let arc = |x: f64| {
            let u = 2.0 * k * x;
            (u * (1.0 + u * u).sqrt() + u.asinh()) / (4.0 * k)
        };
        let (mut lo, mut hi) = (0.0, ARCH_END_X);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if arc(mid) < s {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let x = 0.5 * (lo + hi);
        (x, k * x * x, lerp_profile(&BODY_HEIGHT, x / ARCH_END_X))
    }

    /// Projects a construction-frame start point onto the surface; returns the output-frame point.
    fn land(&self, c: Vector3) -> Point3 {
        let f = |p: &Point3| self.distance(p);
        project_to_surface(&f, &self.to_output(&c)).0
    }

    fn bilateral(&self, c: Vector3) -> Bilateral {
        let left = self.land(c);
        let right = self.land(Vector3::new(-c.x, c.y, c.z));
        Bilateral { left, right }
    }

    /// The surface point of the midsagittal plane (x = 0) with the smallest output coordinate along
    /// `axis` (1: most anterior, pogonion; 2: lowest, menton): for each position along the other axis
    /// (0.1 mm × scale steps), the first crossing from the low side is found by marching and bisection.
    fn midplane_extreme(&self, axis: usize) -> Point3 {
        let bb = self.tight;
        let other = 3 - axis;
        let step = 0.1 * self.scale;
        let n = ((bb.max[other] - bb.min[other]) / step).ceil() as usize;
        let mut best: Option<Point3> = None;
        let at = |p: &Point3, t: f64| {
            let mut q = *p;
            q[axis] = t;
            q
        };
        for s in 0..=n {
            let mut p = Point3::new(0.0, 0.0, 0.0);
            p[other] = bb.min[other] + s as f64 * step;
            // Sphere tracing (steps of 0.8 × the distance, never below 0.05 mm × scale) up to the
            // first inside sample, then bisection.
            let mut t = bb.min[axis];
            let mut hit = None;
            while t < bb.max[axis] {
                let d = self.distance(&at(&p, t));
                let dt = (0.8 * d).max(0.05 * self.scale);
                if self.distance(&at(&p, t + dt)) < 0.0 {
                    hit = Some((t, t + dt));
                    break;
                }
                t += dt;
            }
            let Some((mut a, mut b)) = hit else { continue };
            for _ in 0..40 {
                let m = 0.5 * (a + b);
                if self.distance(&at(&p, m)) < 0.0 {
                    b = m;
                } else {
                    a = m;
                }
            }
            p[axis] = 0.5 * (a + b);
            if best.is_none_or(|bp| p[axis] < bp[axis]) {
                best = Some(p);
            }
        }
        best.unwrap_or_else(|| self.to_output(&Vector3::zeros()))
    }

    /// The landmarks (see [`MandibleLandmarks`]), projected onto the zero level set.
    pub fn landmarks(&self) -> MandibleLandmarks {
        let ra = |a: f64, b: f64, n: f64| self.ramus_origin + self.e_a * a + Vector3::z() * b + self.e_n * n;
        let cc = self.condyle_c;
        let ml_axis = self.condyle_rot.transpose() * Vector3::x();
        let (mx, my, mh) = self.arch_point_at_arc(LOWER_FIRST_MOLAR_ARC_MM);
        let (_, _, h0) = self.arch_point_at_arc(0.0);
        let neck_dir = (self.condyle_c - self.neck_base).normalize();
        let fovea = self.neck_base + neck_dir * (0.7 * (self.condyle_c - self.neck_base).norm());
        MandibleLandmarks {
            frame: "x = patient left, y = posterior, z = superior (LPS axes), mm; origin at the midpoint \
                    of the condyle centres; mandibular plane 25 deg to the x-y plane",
            condylion: self.bilateral(cc + Vector3::new(0.0, 0.0, 8.0)),
            condyle_center: Bilateral {
                left: self.to_output(&cc),
                right: self.to_output(&Vector3::new(-cc.x, cc.y, cc.z)),
            },
            condyle_lateral_pole: self.bilateral(cc + ml_axis * (CONDYLE_AXES[0] + 3.0)),
            gonion: self.bilateral(ra(RAMUS_POLYGON[0][0] + 1.0, RAMUS_POLYGON[0][1] - 2.5, 4.5)),
            coronoid_tip: self.bilateral(ra(RAMUS_POLYGON[4][0], RAMUS_POLYGON[4][1] + 5.0, 0.0)),
            sigmoid_notch: self.bilateral(ra(RAMUS_POLYGON[3][0], RAMUS_POLYGON[3][1] + 3.0, 0.0)),
            menton: self.midplane_extreme(2),
            pogonion: self.midplane_extreme(1),
            bite_incisal: self.land(Vector3::new(0.0, SYMPHYSIS_SHEAR * h0, h0 + 5.0)),
            bite_first_molar: self.bilateral(Vector3::new(mx, my, mh + 5.0)),
            muscles: MuscleInsertions {
                masseter_superficial: self.bilateral(ra(5.0, 9.0, 10.0)),
                masseter_deep: self.bilateral(ra(11.0, 27.0, 10.0)),
                medial_pterygoid: self.bilateral(ra(5.0, 9.0, -10.0)),
                temporalis: self.bilateral(ra(RAMUS_POLYGON[4][0] - 1.5, RAMUS_POLYGON[4][1] - 4.0, -8.0)),
                lateral_pterygoid: self.bilateral(fovea - self.e_a * 7.0 - self.e_n * 3.0),
                digastric: self.bilateral(Vector3::new(9.0, 8.0, -5.0)),
            },
        }
    }
}

/// The grid the mandible is polygonised on: the padded bounding box at `resolution_mm`.
pub(crate) fn surface_grid(
    bb: &Aabb,
    resolution_mm: f64,
    option: &'static str,
) -> Result<([usize; 3], Point3), PhantomError> {
    let ext = bb.extent();
    let pad = 2.0 * resolution_mm;
    let n = |e: f64| ((e + 2.0 * pad) / resolution_mm).ceil() as usize + 1;
    let dims = [n(ext.x), n(ext.y), n(ext.z)];
    let total = dims[0].saturating_mul(dims[1]).saturating_mul(dims[2]);
    if total > MAX_SAMPLES {
        return Err(PhantomError::GridTooLarge { option, dims, limit: MAX_SAMPLES });
    }
    let origin = bb.min - Vector3::repeat(pad);
    Ok((dims, origin))
}

/// The mandible phantom: closed surface (marching cubes of [`MandibleSdf`] at
/// `resolution_mm`) and landmarks.
///
/// ```
/// use jawcad_phantom::mandible::{mandible, MandibleOptions};
/// let m = mandible(&MandibleOptions { resolution_mm: 1.5, ..Default::default() }).unwrap();
/// let bb = m.mesh.bounding_box().unwrap();
/// assert!(bb.extent().x > 100.0 && bb.extent().x < 125.0); // bicondylar width, mm
/// ```
pub fn mandible(opts: &MandibleOptions) -> Result<MandiblePhantom, PhantomError> {
    let res = positive("MandibleOptions::resolution_mm", opts.resolution_mm)?;
    within("MandibleOptions::resolution_mm", res, 0.05, 20.0, "must be between 0.05 and 20 mm")?;
    let sdf = MandibleSdf::new(opts.scale)?;
    let (dims, origin) = surface_grid(&sdf.bounding_box(), res, "MandibleOptions::resolution_mm")?;
    let grid = sample_narrow_band(&|p: &Point3| sdf.distance(p), dims, origin, [res; 3], 2.0 * res);
    let (nx, ny) = (dims[0], dims[1]);
    let f = |i: usize, j: usize, k: usize| grid[i + nx * (j + ny * k)];
    let mesh = isosurface_fn(dims, [res; 3], origin, f, &IsoOptions { iso: 0.0, inside: Inside::Below });
    Ok(MandiblePhantom { mesh, landmarks: sdf.landmarks() })
}
