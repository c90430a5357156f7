//! Views and projections: where the camera looks from, and how the scene is fitted into the picture.
//!
//! # Frame
//! The world frame is the meshes' own frame (all layers must share it). jawcad's patient frame is
//! **LPS**: +x patient Left, +y Posterior, +z Superior; **+z is "up"** in every view except Top and
//! Bottom. The named views, as seen by the viewer (camera basis: image-right, image-up, and the
//! direction from the scene towards the eye):
//!
//! | view | looks from | image right | image up | azimuth, elevation (deg) |
//! |---|---|---|---|---|
//! | `Front`  | anterior (−y), looking +y  | +x (patient left)  | +z | 0, 0 |
//! | `Back`   | posterior (+y), looking −y | −x (patient right) | +z | 180, 0 |
//! | `Left`   | patient left (+x), looking −x | +y (posterior) | +z | 90, 0 |
//! | `Right`  | patient right (−x), looking +x | −y (anterior) | +z | −90, 0 |
//! | `Top`    | superior (+z), looking −z  | +x | +y (posterior at the top) | 0, 90 |
//! | `Bottom` | inferior (−z), looking +z  | +x | −y (anterior at the top) | 0, −90 |
//! | `Iso`    | anterior-left-superior, along (1, −1, 1) | | | 45, 35.26 |
//!
//! `Custom { azimuth_deg: a, elevation_deg: e }` puts the eye in direction
//! `(sin a cos e, −cos a cos e, sin e)` from the scene, with image-right `(cos a, sin a, 0)` and image-up
//! `(−sin a sin e, cos a sin e, cos e)`: azimuth turns from the front towards the patient's left, elevation
//! raises the eye towards superior. The basis is continuous in both angles (no flip at the poles).
//!
//! # Fit
//! Orthographic (default): the scene's vertices are projected onto the image plane; their extent is
//! centred in the plot area and scaled so that the limiting side spans `1 − 2·margin` of it.
//! Perspective: the eye is placed on the view direction at the distance where the bounding sphere of the
//! scene's box exactly fills the field of view (reduced by the margin), so nothing is clipped.

use crate::RenderError;
use jawcad_core::{Aabb, Point3, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Where the camera looks from. See the module documentation for the frame and each view's axes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum View {
    /// From anterior (−y), +z up, patient left on image right.
    Front,
    /// From posterior (+y), +z up.
    Back,
    /// From the patient's left (+x), +z up, anterior on image left.
    Left,
    /// From the patient's right (−x), +z up, anterior on image right.
    Right,
    /// From superior (+z), posterior at the top of the image.
    Top,
    /// From inferior (−z), anterior at the top (the radiological axial orientation).
    Bottom,
    /// Isometric, from anterior-left-superior: the eye along (1, −1, 1).
    Iso,
    /// Any direction by azimuth and elevation in degrees (see the module documentation).
    Custom {
        /// Degrees from the front towards the patient's left (+x), about +z.
        azimuth_deg: f64,
        /// Degrees above the horizontal plane (towards +z).
        elevation_deg: f64,
    },
}

impl View {
    /// Parses a view name for command lines: `front`, `back`, `left`, `right`, `top`, `bottom`, `iso`
    /// (any case), or `AZIMUTH,ELEVATION` in degrees (e.g. `30,15`). `None` for anything else.
    pub fn parse(s: &str) -> Option<View> {
        let t = s.trim().to_ascii_lowercase();
        Some(match t.as_str() {
            "front" => View::Front,
            "back" => View::Back,
            "left" => View::Left,
            "right" => View::Right,
            "top" => View::Top,
            "bottom" => View::Bottom,
            "iso" => View::Iso,
            _ => {
                let (a, e) = t.split_once(',')?;
                let (azimuth_deg, elevation_deg) = (a.trim().parse().ok()?, e.trim().parse().ok()?);
                View::Custom { azimuth_deg, elevation_deg }
            }
        })
    }

    /// The view as (azimuth, elevation) in degrees.
    pub fn azimuth_elevation_deg(&self) -> (f64, f64) {
        match *self {
            View::Front => (0.0, 0.0),
            View::Back => (180.0, 0.0),
            View::Left => (90.0, 0.0),
            View::Right => (-90.0, 0.0),
            View::Top => (0.0, 90.0),
            View::Bottom => (0.0, -90.0),
            // True isometric: tan e = 1/√2, so the eye direction is ∝ (1, −1, 1).
            View::Iso => (45.0, (1.0 / 2f64.sqrt()).atan().to_degrees()),
            View::Custom { azimuth_deg, elevation_deg } => (azimuth_deg, elevation_deg),
        }
    }

    /// The camera basis `(right, up, towards_eye)`, orthonormal and right-handed
    /// (`right × up = towards_eye`).
    pub fn basis(&self) -> Result<(Vector3, Vector3, Vector3), RenderError> {
        let (a, e) = self.azimuth_elevation_deg();
        if !(a.is_finite() && e.is_finite()) {
            return Err(RenderError::InvalidView(format!("azimuth {a} and elevation {e} must be finite")));
        }
        let (sa, ca) = sin_cos_deg(a);
        let (se, ce) = sin_cos_deg(e);
        let right = Vector3::new(ca, sa, 0.0);
        let up = Vector3::new(-sa * se, ca * se, ce);
        let eye = Vector3::new(sa * ce, -ca * ce, se);
        Ok((right, up, eye))
    }
}

/// How 3-D points map to the image plane.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Projection {
    /// Parallel projection: sizes do not depend on depth (measurements can be read off the picture).
    Orthographic,
    /// Central projection with the given full field of view (degrees, across the plot area's shorter
    /// side), in `(0, 180)`.
    Perspective {
        /// Full field of view (degrees).
        fov_deg: f64,
    },
}

/// Sine and cosine of an angle in degrees, exact at multiples of 90° so that the named views have exact
/// axes.
fn sin_cos_deg(a: f64) -> (f64, f64) {
    let r = a.rem_euclid(360.0);
    if r == 0.0 {
        (0.0, 1.0)
    } else if r == 90.0 {
        (1.0, 0.0)
    } else if r == 180.0 {
        (0.0, -1.0)
    } else if r == 270.0 {
        (-1.0, 0.0)
    } else {
        let t = r.to_radians();
        (t.sin(), t.cos())
    }
}

/// A fitted camera: maps world points (mm) to sample coordinates (x right, y down, in samples of the
/// supersampled raster) and a depth `zs` in `[0, 1]` (0 nearest) that is affine in screen space.
#[derive(Clone, Debug)]
pub(crate) struct Camera {
    pub right: Vector3,
    pub up: Vector3,
    /// Unit vector from the scene towards the eye.
    pub to_eye: Vector3,
    origin: Point3,
    /// Orthographic: samples per mm. Perspective: focal length in samples.
    scale: f64,
    /// Image-plane centre of the fitted extent, (u, v) in mm (orthographic only).
    uv_centre: (f64, f64),
    /// Plot-area centre in samples.
    screen_centre: (f64, f64),
    perspective: bool,
    /// Perspective: eye distance from `origin` along `to_eye` (mm).
    eye_dist: f64,
    /// Depth normalisation: orthographic `d_max`, `1/(d_max - d_min)` on `d = to_eye · (p - origin)`;
    /// perspective `1/z_near`, `1/(1/z_near - 1/z_far)`.
    depth_a: f64,
    depth_b: f64,
    /// Samples per mm at the scene centre (for edge thresholds).
    pub samples_per_mm: f64,
    /// Depth extent of the scene (mm).
    pub depth_range_mm: f64,
}

/// A point in screen space: sample coordinates, normalised depth and the perspective weight `1/z`.
/// Stored in `f32` (16 bytes) to halve the memory traffic of the rasteriser; `f32` resolves 1/256 of a
/// sample up to 65 536 samples, the largest raster allowed, and shared vertices stay bit-identical, so
/// shared edges stay watertight.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct ScreenVertex {
    pub x: f32,
    pub y: f32,
    pub z: f32,
    pub w_inv: f32,
}

impl Camera {
    /// Fits a camera to `points` (all layers' vertices) inside the plot area `[x0, x1] × [y0, y1]`
    /// (samples). `bbox` is their bounding box.
    pub fn fit(
        view: &View,
        projection: &Projection,
        bbox: &Aabb,
        points: &[&[Point3]],
        area: [f64; 4],
        margin: f64,
    ) -> Result<Camera, RenderError> {
        let (right, up, to_eye) = view.basis()?;
        let origin = bbox.center();
        let [x0, y0, x1, y1] = area;
        let (aw, ah) = ((x1 - x0).max(1.0), (y1 - y0).max(1.0));
        let screen_centre = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let fill = 1.0 - 2.0 * margin;
        match *projection {
            Projection::Orthographic => {
                // Min and max are exact, so the parallel reduction is deterministic.
                let init = [
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                ];
                let merge = |a: [f64; 6], b: [f64; 6]| {
                    [
                        a[0].min(b[0]),
                        a[1].max(b[1]),
                        a[2].min(b[2]),
                        a[3].max(b[3]),
                        a[4].min(b[4]),
                        a[5].max(b[5]),
                    ]
                };
                let r = points
                    .par_iter()
                    .flat_map(|ps| ps.par_chunks(1 << 14))
                    .map(|chunk| {
                        let mut m = init;
                        for p in chunk {
                            let q = p - origin;
                            let (u, v, d) = (right.dot(&q), up.dot(&q), to_eye.dot(&q));
                            m = merge(m, [u, u, v, v, d, d]);
                        }
                        m
                    })
                    .reduce(|| init, merge);
                let [umin, umax, vmin, vmax, dmin, dmax] = r;
                let (eu, ev) = (umax - umin, vmax - vmin);
                let su = if eu > 0.0 { aw * fill / eu } else { f64::INFINITY };
                let sv = if ev > 0.0 { ah * fill / ev } else { f64::INFINITY };
                let mut scale = su.min(sv);
                if !scale.is_finite() {
                    // A single point (or all points on the view axis): any scale shows it.
                    scale = 1.0;
                }
                let dr = dmax - dmin;
                Ok(Camera {
                    right,
                    up,
                    to_eye,
                    origin,
                    scale,
                    uv_centre: (0.5 * (umin + umax), 0.5 * (vmin + vmax)),
                    screen_centre,
                    perspective: false,
                    eye_dist: 0.0,
                    depth_a: dmax,
                    depth_b: if dr > 0.0 { 1.0 / dr } else { 0.0 },
                    samples_per_mm: scale,
                    depth_range_mm: dr,
                })
            }
            Projection::Perspective { fov_deg } => {
                if !(fov_deg.is_finite() && fov_deg > 0.0 && fov_deg < 180.0) {
                    return Err(RenderError::InvalidView(format!(
                        "perspective field of view {fov_deg} deg is not in (0, 180)"
                    )));
                }
                let half = 0.5 * fov_deg.to_radians();
                let r = (0.5 * bbox.diagonal()).max(f64::MIN_POSITIVE.sqrt());
                let eye_dist = r / half.sin();
                // The sphere's silhouette has half-angle `half`; it maps to `fill` of the half side.
                let focal = 0.5 * aw.min(ah) * fill / half.tan();
                let (zn, zf) = (eye_dist - r, eye_dist + r);
                let (a, b) = (1.0 / zn, 1.0 / (1.0 / zn - 1.0 / zf));
                Ok(Camera {
                    right,
                    up,
                    to_eye,
                    origin,
                    scale: focal,
                    uv_centre: (0.0, 0.0),
                    screen_centre,
                    perspective: true,
                    eye_dist,
                    depth_a: a,
                    depth_b: b,
                    samples_per_mm: focal / eye_dist,
                    depth_range_mm: 2.0 * r,
                })
            }
        }
    }

    /// Projects a world point.
    #[inline]
    pub fn project(&self, p: &Point3) -> ScreenVertex {
        let q = p - self.origin;
        let (u, v, d) = (self.right.dot(&q), self.up.dot(&q), self.to_eye.dot(&q));
        if self.perspective {
            let z = self.eye_dist - d;
            let w_inv = 1.0 / z;
            ScreenVertex {
                x: (self.screen_centre.0 + self.scale * u * w_inv) as f32,
                y: (self.screen_centre.1 - self.scale * v * w_inv) as f32,
                z: ((self.depth_a - w_inv) * self.depth_b).clamp(0.0, 1.0) as f32,
                w_inv: w_inv as f32,
            }
        } else {
            ScreenVertex {
                x: (self.screen_centre.0 + self.scale * (u - self.uv_centre.0)) as f32,
                y: (self.screen_centre.1 - self.scale * (v - self.uv_centre.1)) as f32,
                z: ((self.depth_a - d) * self.depth_b).clamp(0.0, 1.0) as f32,
                w_inv: 1.0,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn named_views_have_the_documented_axes() {
        let x = Vector3::x();
        let y = Vector3::y();
        let z = Vector3::z();
        let cases = [
            (View::Front, x, z, -y),
            (View::Back, -x, z, y),
            (View::Left, y, z, x),
            (View::Right, -y, z, -x),
            (View::Top, x, y, z),
            (View::Bottom, x, -y, -z),
        ];
        for (v, r, u, e) in cases {
            let (br, bu, be) = v.basis().unwrap();
            assert_eq!((br, bu, be), (r, u, e), "{v:?}");
            assert!((br.cross(&bu) - be).norm() < 1e-15, "{v:?} is not right-handed");
        }
        let (_, _, e) = View::Iso.basis().unwrap();
        assert!((e - Vector3::new(1.0, -1.0, 1.0).normalize()).norm() < 1e-15);
        assert_eq!(View::parse(" ISO "), Some(View::Iso));
        assert_eq!(View::parse("30, -15"), Some(View::Custom { azimuth_deg: 30.0, elevation_deg: -15.0 }));
        assert_eq!(View::parse("sideways"), None);
        // Custom angles reproduce the named views.
        for v in [View::Front, View::Back, View::Left, View::Right, View::Top, View::Bottom] {
            let (a, e) = v.azimuth_elevation_deg();
            let (r1, u1, e1) = v.basis().unwrap();
            let (r2, u2, e2) = View::Custom { azimuth_deg: a + 360.0, elevation_deg: e }.basis().unwrap();
            assert!((r1 - r2).norm() + (u1 - u2).norm() + (e1 - e2).norm() < 1e-12, "{v:?}");
        }
        let bad = View::Custom { azimuth_deg: f64::NAN, elevation_deg: 0.0 };
        assert!(matches!(bad.basis(), Err(RenderError::InvalidView(_))));
    }
}
