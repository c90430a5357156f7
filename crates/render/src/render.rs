//! The renderer: z-buffered triangle rasterisation into a supersampled visibility buffer, deferred
//! shading, optional image-space edge overlay, sorted transparency, box-filter downsampling, then the
//! title and legend at the final resolution.
//!
//! Method: a visibility buffer (Burns & Hunt 2013, "The Visibility Buffer: A Cache-Friendly Approach to
//! Deferred Shading") holds, per sample, the nearest depth and the triangle id packed into one `u64`, so the
//! depth test is a plain `min` and ties go to the lower id, independent of drawing order. Shading is
//! Lambert plus a Blinn-Phong (Blinn 1977) highlight from a light fixed to the camera (a "headlight",
//! slightly above and left of the eye), two-sided: a back face is lit with its normal flipped and
//! darkened so that open meshes show their inside. Transparent layers are drawn after the opaque ones,
//! triangle by triangle from back to front (painter's order on centroid depth) and blended "over"
//! (Porter & Duff 1984) where they are in front of the opaque surface. Antialiasing is `s × s`
//! supersampling with a box downsample.

use crate::camera::{Camera, ScreenVertex};
use crate::overlay::Layout;
use crate::raster::{bin, raster_triangle, BAND_ROWS};
use crate::{ColorMap, ColorMapKind, Image, Projection, RenderError, Rgb, View};
use jawcad_core::{Aabb, Vector3};
use jawcad_mesh::TriMesh;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The largest accepted width or height (px).
pub const MAX_SIDE_PX: u32 = 16384;
/// The largest accepted supersampling factor.
pub const MAX_SUPERSAMPLE: u32 = 4;
/// The most samples (`width · height · supersample²`) one render allocates (11 bytes each: an 8-byte
/// depth-and-triangle key and 3 bytes of colour), so at most about 3 GB.
pub const MAX_SAMPLES: u64 = 1 << 28;

// Shading style (not tolerances): ambient and diffuse weights of the base colour, the highlight's weight
// and Blinn-Phong exponent, and how much darker back faces are.
const AMBIENT: f64 = 0.3;
const DIFFUSE: f64 = 0.7;
const SPECULAR: f64 = 0.18;
const SHININESS: i32 = 32;
const BACK_FACE: f64 = 0.6;
/// Edge overlay: neighbouring samples of one layer whose depths differ by more than this many sample
/// widths (per sample of distance) are on different surfaces (an occluding contour); a surface inclined
/// up to ~80° to the view changes depth by less than 6 sample widths per sample.
const EDGE_DEPTH_JUMP: f64 = 8.0;
/// Edge overlay: neighbouring triangles whose normals differ by more than this angle (degrees) meet at a
/// crease that is outlined (box edges, plate borders; fine meshes of smooth surfaces stay unmarked).
const CREASE_DEG: f64 = 40.0;
/// Edge overlay colour and how strongly it covers the shaded colour.
const EDGE_COLOR: [f64; 3] = [25.0, 25.0, 25.0];
const EDGE_STRENGTH: f64 = 0.85;

const EMPTY: u64 = u64::MAX;

/// One mesh to draw, with its colour, opacity and optional per-vertex scalars.
#[derive(Clone, Copy, Debug)]
pub struct Layer<'a> {
    /// The mesh (positions in the common world frame, mm).
    pub mesh: &'a TriMesh,
    /// Base colour, used where the layer has no scalars.
    pub color: Rgb,
    /// Opacity in `[0, 1]`: 1 opaque, 0 not drawn.
    pub opacity: f64,
    /// One scalar per vertex (distance in mm, stress in MPa, ...), coloured by the options' colour map
    /// (viridis with an automatic range when none is given) and interpolated across triangles.
    pub scalars: Option<&'a [f64]>,
}

impl<'a> Layer<'a> {
    /// An opaque layer in `color`.
    pub fn new(mesh: &'a TriMesh, color: Rgb) -> Layer<'a> {
        Layer { mesh, color, opacity: 1.0, scalars: None }
    }

    /// The same layer with per-vertex scalars.
    pub fn with_scalars(self, scalars: &'a [f64]) -> Layer<'a> {
        Layer { scalars: Some(scalars), ..self }
    }

    /// The same layer with the given opacity.
    pub fn with_opacity(self, opacity: f64) -> Layer<'a> {
        Layer { opacity, ..self }
    }
}

/// Which normals light the surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Shading {
    /// Area-weighted vertex normals interpolated across triangles (organic surfaces, scans).
    Smooth,
    /// One normal per triangle (shows facets; suits CAD parts and decimation checks).
    Flat,
}

/// How to render: picture size, view, colours, annotations and quality.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RenderOptions {
    /// Width (px), `1..=MAX_SIDE_PX`.
    pub width: u32,
    /// Height (px), `1..=MAX_SIDE_PX`.
    pub height: u32,
    /// Where the camera looks from (see [`crate::camera`] for the frame).
    pub view: View,
    /// Orthographic (default) or perspective.
    pub projection: Projection,
    /// Background colour.
    pub background: Rgb,
    /// Colour map for layers with scalars (`None`: viridis, automatic range, no label).
    pub color_map: Option<ColorMap>,
    /// Draw a colour-bar legend at the right when some layer has scalars.
    pub legend: bool,
    /// Supersampling factor per axis, `1..=MAX_SUPERSAMPLE` (2 = 4 samples per pixel).
    pub supersample: u32,
    /// Outline the opaque layers' silhouettes, occluding contours and creases (dihedral angle above 40°),
    /// about one pixel wide. Transparent layers are not outlined.
    pub edges: bool,
    /// Title at the top (ASCII).
    pub title: Option<String>,
    /// Smooth or flat normals.
    pub shading: Shading,
    /// Empty border around the fitted scene, as a fraction of the plot area's side, in `[0, 0.45]`.
    pub margin: f64,
}

impl Default for RenderOptions {
    /// 1024×768, isometric orthographic view, white background, 2×2 supersampling, smooth shading,
    /// legend on, no edges, 5 % margin.
    fn default() -> Self {
        RenderOptions {
            width: 1024,
            height: 768,
            view: View::Iso,
            projection: Projection::Orthographic,
            background: Rgb::WHITE,
            color_map: None,
            legend: true,
            supersample: 2,
            edges: false,
            title: None,
            shading: Shading::Smooth,
            margin: 0.05,
        }
    }
}

struct LayerData<'a> {
    mesh: &'a TriMesh,
    screen: Vec<ScreenVertex>,
    normals: Option<Vec<Vector3>>,
    color: Rgb,
    opacity: f64,
    scalars: Option<&'a [f64]>,
    /// Global id of the layer's first triangle.
    offset: u32,
}

struct Scene<'a> {
    layers: Vec<LayerData<'a>>,
    cam: Camera,
    cmap: Option<(ColorMapKind, f64, f64)>,
    light: Vector3,
    half: Vector3,
    flat: bool,
}

impl Scene<'_> {
    #[inline]
    fn locate(&self, g: u32) -> (usize, usize) {
        let li = self.layers.iter().rposition(|l| l.offset <= g).unwrap_or(0);
        (li, (g - self.layers[li].offset) as usize)
    }

    #[inline]
    fn screen_tri(&self, g: u32) -> [ScreenVertex; 3] {
        let (li, t) = self.locate(g);
        let l = &self.layers[li];
        let [a, b, c] = l.mesh.triangles()[t];
        [l.screen[a as usize], l.screen[b as usize], l.screen[c as usize]]
    }

    /// The shaded colour (0–255 per channel) of triangle `g` at sample position `(px, py)`.
    fn shade(&self, g: u32, px: f64, py: f64) -> [f64; 3] {
        let (li, t) = self.locate(g);
        let l = &self.layers[li];
        let idx = l.mesh.triangles()[t];
        let sv = [l.screen[idx[0] as usize], l.screen[idx[1] as usize], l.screen[idx[2] as usize]];
        let s = sv.map(|v| [v.x as f64, v.y as f64, v.w_inv as f64]);
        // Screen-space barycentric coordinates, made perspective-correct with 1/z.
        let (x0, y0) = (s[0][0], s[0][1]);
        let d = (s[1][0] - x0) * (s[2][1] - y0) - (s[1][1] - y0) * (s[2][0] - x0);
        let mut bary = if d != 0.0 {
            let inv_d = 1.0 / d;
            let b1 = ((px - x0) * (s[2][1] - y0) - (py - y0) * (s[2][0] - x0)) * inv_d;
            let b2 = ((s[1][0] - x0) * (py - y0) - (s[1][1] - y0) * (px - x0)) * inv_d;
            [1.0 - b1 - b2, b1, b2]
        } else {
            [1.0 / 3.0; 3]
        };
        let mut sum = 0.0;
        for (b, v) in bary.iter_mut().zip(&s) {
            *b = b.clamp(0.0, 1.0) * v[2];
            sum += *b;
        }
        if sum > 0.0 {
            let inv = 1.0 / sum;
            for b in &mut bary {
                *b *= inv;
            }
        } else {
            bary = [1.0 / 3.0; 3];
        }
        // Facing from the screen winding: a triangle counter-clockwise seen from the eye (its outward
        // side towards the camera) has negative signed area in y-down screen coordinates.
        let front = d <= 0.0;
        let face_normal = || {
            let p = l.mesh.triangle(t);
            let nf = (p[1] - p[0]).cross(&(p[2] - p[0]));
            let len = nf.norm();
            if len > 0.0 {
                nf / len
            } else if front {
                self.cam.to_eye
            } else {
                -self.cam.to_eye
            }
        };
        let mut n = match (&l.normals, self.flat) {
            (Some(vn), false) => {
                let v = vn[idx[0] as usize] * bary[0]
                    + vn[idx[1] as usize] * bary[1]
                    + vn[idx[2] as usize] * bary[2];
                let len = v.norm();
                if len > 0.0 {
                    v / len
                } else {
                    face_normal()
                }
            }
            _ => face_normal(),
        };
        if !front {
            n = -n;
        }
        let base = match (l.scalars, self.cmap) {
            (Some(sc), Some((kind, lo, hi))) => {
                let v = sc[idx[0] as usize] * bary[0]
                    + sc[idx[1] as usize] * bary[1]
                    + sc[idx[2] as usize] * bary[2];
                kind.sample((v - lo) / (hi - lo))
            }
            _ => l.color,
        };
        let diffuse = n.dot(&self.light).max(0.0);
        let spec = n.dot(&self.half).max(0.0).powi(SHININESS);
        let k = (AMBIENT + DIFFUSE * diffuse) * if front { 1.0 } else { BACK_FACE };
        let hl = 255.0 * SPECULAR * spec * if front { 1.0 } else { BACK_FACE };
        [
            (base.r as f64 * k + hl).min(255.0),
            (base.g as f64 * k + hl).min(255.0),
            (base.b as f64 * k + hl).min(255.0),
        ]
    }
}

/// Area-weighted unit vertex normals (zero for isolated vertices), in parallel: face normals first, then
/// each worker sums, for its own range of vertices, the faces in triangle order. Every vertex's sum is
/// therefore taken in the same order whatever the number of workers.
fn vertex_normals(mesh: &TriMesh) -> Vec<Vector3> {
    let tris = mesh.triangles();
    let faces: Vec<Vector3> = (0..tris.len()).into_par_iter().map(|t| mesh.face_normal_scaled(t)).collect();
    let n = mesh.n_vertices();
    let mut out = vec![Vector3::zeros(); n];
    let workers = rayon::current_num_threads().clamp(1, 8);
    let range = n.div_ceil(workers).max(1);
    out.par_chunks_mut(range).enumerate().for_each(|(k, chunk)| {
        let (lo, hi) = (k * range, k * range + chunk.len());
        for (tri, f) in tris.iter().zip(&faces) {
            for &i in tri {
                let i = i as usize;
                if i >= lo && i < hi {
                    chunk[i - lo] += f;
                }
            }
        }
        for v in chunk {
            let l = v.norm();
            if l > 0.0 {
                *v /= l;
            }
        }
    });
    out
}

fn check_options(opts: &RenderOptions) -> Result<(), RenderError> {
    let (w, h) = (opts.width, opts.height);
    if w == 0 || h == 0 {
        return Err(RenderError::ZeroSize { width: w, height: h });
    }
    if w > MAX_SIDE_PX || h > MAX_SIDE_PX {
        return Err(RenderError::TooLarge { width: w, height: h, max: MAX_SIDE_PX });
    }
    let s = opts.supersample;
    if s == 0 || s > MAX_SUPERSAMPLE {
        return Err(RenderError::InvalidSupersample { factor: s, max: MAX_SUPERSAMPLE });
    }
    let samples = w as u64 * h as u64 * (s as u64).pow(2);
    if samples > MAX_SAMPLES {
        return Err(RenderError::TooManySamples {
            width: w,
            height: h,
            supersample: s,
            samples,
            max: MAX_SAMPLES,
        });
    }
    if !(opts.margin >= 0.0 && opts.margin <= 0.45) {
        return Err(RenderError::InvalidOption(format!("margin {} is not in [0, 0.45]", opts.margin)));
    }
    Ok(())
}

/// Packs a depth in `[0, 1]` and a triangle id so that `u64` order is (depth, id) order: the bits of a
/// non-negative `f32` sort like the number (`+ 0.0` turns a `-0.0` into `+0.0`).
#[inline]
fn pack(z: f64, g: u32) -> u64 {
    (((z as f32) + 0.0).to_bits() as u64) << 32 | g as u64
}

#[inline]
fn unpack_z(k: u64) -> f32 {
    f32::from_bits((k >> 32) as u32)
}

/// Renders the layers into a `width × height` picture.
///
/// All layers share one world frame (mm); the camera is fitted to the vertices of every layer with
/// triangles (including hidden ones, opacity 0). Deterministic:
/// the same layers and options give the same pixels whatever the number of threads.
///
/// Errors: [`RenderError::EmptyScene`] when no layer has a triangle and non-zero opacity; size, supersampling,
/// margin, view and colour-range errors for invalid options; [`RenderError::ScalarLength`] and
/// [`RenderError::InvalidOpacity`] for invalid layers.
pub fn render(layers: &[Layer], opts: &RenderOptions) -> Result<Image, RenderError> {
    render_with_report(layers, opts).map(|(img, _)| img)
}

/// What a render did, for the CLI's JSON output and for captions.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RenderReport {
    /// Picture width (px).
    pub width: u32,
    /// Picture height (px).
    pub height: u32,
    /// Layers drawn (non-empty, opacity > 0).
    pub layers_drawn: usize,
    /// Triangles drawn, over all those layers.
    pub triangles: u64,
    /// The scalar range mapped to the colour map's ends, when some layer has scalars.
    pub scalar_range: Option<(f64, f64)>,
    /// Whether the legend was drawn (it is left out when the picture is too small for it).
    pub legend_drawn: bool,
    /// Orthographic: picture pixels per mm (a scale bar). Perspective: pixels per mm at the scene centre.
    pub px_per_mm: f64,
    /// Unit vector from the scene towards the eye (world frame).
    pub view_direction: [f64; 3],
}

/// [`render`], also returning a [`RenderReport`].
pub fn render_with_report(
    layers: &[Layer],
    opts: &RenderOptions,
) -> Result<(Image, RenderReport), RenderError> {
    check_options(opts)?;
    let mut total: u64 = 0;
    for (i, l) in layers.iter().enumerate() {
        if !(l.opacity >= 0.0 && l.opacity <= 1.0) {
            return Err(RenderError::InvalidOpacity { layer: i, opacity: l.opacity });
        }
        if let Some(s) = l.scalars {
            if s.len() != l.mesh.n_vertices() {
                return Err(RenderError::ScalarLength {
                    layer: i,
                    got: s.len(),
                    expected: l.mesh.n_vertices(),
                });
            }
        }
        if l.opacity > 0.0 {
            total += l.mesh.n_triangles() as u64;
        }
    }
    let max_tris = u32::MAX as u64 - 1;
    if total > max_tris {
        return Err(RenderError::TooManyTriangles { count: total, max: max_tris });
    }
    let visible: Vec<&Layer> = layers.iter().filter(|l| l.opacity > 0.0 && !l.mesh.is_empty()).collect();
    if visible.is_empty() {
        return Err(RenderError::EmptyScene);
    }
    let total_drawn: u64 = visible.iter().map(|l| l.mesh.n_triangles() as u64).sum();

    // Colour map and range over the visible layers' scalars.
    let with_scalars: Vec<&[f64]> = visible.iter().filter_map(|l| l.scalars).collect();
    let cmap_opts = opts.color_map.clone().unwrap_or_else(|| ColorMap::new(ColorMapKind::Viridis, ""));
    let cmap = if with_scalars.is_empty() {
        None
    } else {
        let (lo, hi) = cmap_opts.resolve_range(with_scalars.iter().copied())?;
        Some((cmap_opts.kind, lo, hi))
    };

    // Layout at the final resolution, then the plot area in samples.
    let (w, h, ss) = (opts.width, opts.height, opts.supersample);
    let legend = match (opts.legend, cmap) {
        (true, Some((kind, lo, hi))) => Some((kind, lo, hi, cmap_opts.label.as_str())),
        _ => None,
    };
    let layout = Layout::new(w, h, opts.title.as_deref(), legend);
    let (ws, hs) = ((w * ss) as usize, (h * ss) as usize);
    let area = [0.0, (layout.title_h * ss) as f64, ((w - layout.legend_w) * ss) as f64, hs as f64];
    // The camera is fitted to every layer with triangles, hidden (opacity 0) ones included, so that
    // hiding a layer does not move the others in the picture.
    let framed: Vec<&Layer> = layers.iter().filter(|l| !l.mesh.is_empty()).collect();
    let bbox = framed
        .par_iter()
        .flat_map(|l| l.mesh.positions().par_chunks(1 << 14))
        .filter_map(|c| Aabb::from_points(c.iter().copied()))
        .reduce(|| Aabb::EMPTY, |a, b| a.union(&b));
    let framed_points: Vec<&[jawcad_core::Point3]> = framed.iter().map(|l| l.mesh.positions()).collect();
    let cam = Camera::fit(&opts.view, &opts.projection, &bbox, &framed_points, area, opts.margin)?;

    // Per-layer screen vertices and normals.
    let mut data = Vec::with_capacity(visible.len());
    let mut offset = 0u32;
    for l in &visible {
        let screen: Vec<ScreenVertex> = l.mesh.positions().par_iter().map(|p| cam.project(p)).collect();
        let normals = (opts.shading == Shading::Smooth).then(|| vertex_normals(l.mesh));
        data.push(LayerData {
            mesh: l.mesh,
            screen,
            normals,
            color: l.color,
            opacity: l.opacity,
            scalars: l.scalars,
            offset,
        });
        offset += l.mesh.n_triangles() as u32;
    }
    // Light: from slightly above and to the left of the eye.
    let light = (cam.to_eye + 0.35 * cam.up - 0.2 * cam.right).normalize();
    let half = (light + cam.to_eye).normalize();
    let scene = Scene { layers: data, cam, cmap, light, half, flat: opts.shading == Shading::Flat };

    let n_bands = hs.div_ceil(BAND_ROWS);
    let opaque_ids: Vec<u32> = scene
        .layers
        .iter()
        .filter(|l| l.opacity >= 1.0)
        .flat_map(|l| l.offset..l.offset + l.mesh.n_triangles() as u32)
        .collect();
    let bins = bin(&opaque_ids, n_bands, hs, |g| scene.screen_tri(g));
    drop(opaque_ids);

    // Visibility buffer: nearest (depth, id) per sample.
    let mut keys = vec![EMPTY; ws * hs];
    keys.par_chunks_mut(BAND_ROWS * ws).zip(bins.par_iter()).enumerate().for_each(|(band, (buf, tris))| {
        let row0 = band * BAND_ROWS;
        let row1 = (row0 + BAND_ROWS).min(hs);
        for &g in tris {
            let v = scene.screen_tri(g);
            raster_triangle(&v, ws, row0, row1, |x, y, z| {
                let k = pack(z, g);
                let slot = &mut buf[(y - row0) * ws + x];
                if k < *slot {
                    *slot = k;
                }
            });
        }
    });
    drop(bins);

    // Deferred shading of the opaque surface.
    let bg = opts.background;
    let mut color = vec![[bg.r, bg.g, bg.b]; ws * hs];
    color.par_chunks_mut(ws).zip(keys.par_chunks(ws)).enumerate().for_each(|(y, (crow, krow))| {
        for (x, (c, &k)) in crow.iter_mut().zip(krow).enumerate() {
            if k != EMPTY {
                let s = scene.shade(k as u32, x as f64 + 0.5, y as f64 + 0.5);
                *c = [s[0].round() as u8, s[1].round() as u8, s[2].round() as u8];
            }
        }
    });

    if opts.edges {
        overlay_edges(&scene, &keys, &mut color, ws, hs, ss);
    }

    draw_transparent(&scene, &keys, &mut color, ws, hs, n_bands);

    // Box downsample.
    let mut img = Image::filled(w, h, bg);
    let n = ss * ss;
    img.rgba.par_chunks_mut(4 * w as usize).enumerate().for_each(|(y, row)| {
        for x in 0..w as usize {
            let mut acc = [0u32; 3];
            for sy in 0..ss as usize {
                let base = (y * ss as usize + sy) * ws + x * ss as usize;
                for c in &color[base..base + ss as usize] {
                    acc[0] += c[0] as u32;
                    acc[1] += c[1] as u32;
                    acc[2] += c[2] as u32;
                }
            }
            let p = &mut row[4 * x..4 * x + 4];
            p[0] = ((acc[0] + n / 2) / n) as u8;
            p[1] = ((acc[1] + n / 2) / n) as u8;
            p[2] = ((acc[2] + n / 2) / n) as u8;
            p[3] = 255;
        }
    });

    let text = if bg.luma() > 128.0 { Rgb::BLACK } else { Rgb::WHITE };
    layout.draw(&mut img, opts.title.as_deref(), text);
    let report = RenderReport {
        width: w,
        height: h,
        layers_drawn: scene.layers.len(),
        triangles: total_drawn,
        scalar_range: cmap.map(|(_, lo, hi)| (lo, hi)),
        legend_drawn: layout.legend.is_some(),
        px_per_mm: scene.cam.samples_per_mm / ss as f64,
        view_direction: [scene.cam.to_eye.x, scene.cam.to_eye.y, scene.cam.to_eye.z],
    };
    Ok((img, report))
}

/// Darkens the samples of a surface within `ss` samples (one output pixel) of where it occludes
/// something: the background, a farther layer, or a farther part of itself (a depth jump larger than
/// [`EDGE_DEPTH_JUMP`] sample widths per sample); and one side of creases, where neighbouring samples
/// lie on triangles of one layer whose normals differ by more than [`CREASE_DEG`]. Lines therefore lie
/// on the occluding side, about one pixel wide.
fn overlay_edges(scene: &Scene, keys: &[u64], color: &mut [[u8; 3]], ws: usize, hs: usize, ss: u32) {
    let reach = ss as usize;
    let zscale = scene.cam.samples_per_mm * scene.cam.depth_range_mm;
    let thr = if zscale > 0.0 { (EDGE_DEPTH_JUMP / zscale) as f32 } else { f32::INFINITY };
    let crease_cos = CREASE_DEG.to_radians().cos() as f32;
    // Unit face normals by global triangle id (zero for degenerate triangles, which never crease).
    let fnorm: Vec<[f32; 3]> = scene
        .layers
        .iter()
        .flat_map(|l| {
            let m = l.mesh;
            (0..m.n_triangles())
                .into_par_iter()
                .map(move |t| {
                    let n = m.face_normal_scaled(t);
                    let len = n.norm();
                    if len > 0.0 {
                        [(n.x / len) as f32, (n.y / len) as f32, (n.z / len) as f32]
                    } else {
                        [0.0; 3]
                    }
                })
                .collect::<Vec<_>>()
        })
        .collect();
    let dot = |a: &[f32; 3], b: &[f32; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    color.par_chunks_mut(ws).enumerate().for_each(|(y, crow)| {
        for (x, c) in crow.iter_mut().enumerate() {
            let key = keys[y * ws + x];
            if key == EMPTY {
                continue;
            }
            let g = key as u32;
            let layer = scene.locate(g).0;
            let z = unpack_z(key);
            let mut edge = false;
            'search: for d in 1..=reach {
                let nbrs = [
                    (x >= d).then(|| y * ws + x - d),
                    (x + d < ws).then(|| y * ws + x + d),
                    (y >= d).then(|| (y - d) * ws + x),
                    (y + d < hs).then(|| (y + d) * ws + x),
                ];
                for j in nbrs.into_iter().flatten() {
                    let kn = keys[j];
                    let marks = kn == EMPTY || {
                        let (gn, zn) = (kn as u32, unpack_z(kn));
                        if scene.locate(gn).0 != layer {
                            zn > z
                        } else {
                            zn - z > thr * d as f32
                                || (gn > g && {
                                    let (a, b) = (&fnorm[g as usize], &fnorm[gn as usize]);
                                    dot(a, a) > 0.0 && dot(b, b) > 0.0 && dot(a, b) < crease_cos
                                })
                        }
                    };
                    if marks {
                        edge = true;
                        break 'search;
                    }
                }
            }
            if edge {
                for (ch, e) in c.iter_mut().zip(EDGE_COLOR) {
                    *ch = (*ch as f64 * (1.0 - EDGE_STRENGTH) + e * EDGE_STRENGTH).round() as u8;
                }
            }
        }
    });
}

/// Draws the transparent layers' triangles back to front over the shaded opaque surface.
fn draw_transparent(
    scene: &Scene,
    keys: &[u64],
    color: &mut [[u8; 3]],
    ws: usize,
    hs: usize,
    n_bands: usize,
) {
    let mut ids: Vec<(f64, u32)> = scene
        .layers
        .iter()
        .filter(|l| l.opacity < 1.0)
        .flat_map(|l| l.offset..l.offset + l.mesh.n_triangles() as u32)
        .map(|g| {
            let v = scene.screen_tri(g);
            ((v[0].z as f64 + v[1].z as f64 + v[2].z as f64) / 3.0, g)
        })
        .collect();
    if ids.is_empty() {
        return;
    }
    // Far (large z) first; equal depths in id order, so the order is total and deterministic.
    ids.par_sort_unstable_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let order: Vec<u32> = ids.into_iter().map(|(_, g)| g).collect();
    let bins = bin(&order, n_bands, hs, |g| scene.screen_tri(g));
    color.par_chunks_mut(BAND_ROWS * ws).zip(bins.par_iter()).enumerate().for_each(|(band, (buf, tris))| {
        let row0 = band * BAND_ROWS;
        let row1 = (row0 + BAND_ROWS).min(hs);
        for &g in tris {
            let v = scene.screen_tri(g);
            let alpha = scene.layers[scene.locate(g).0].opacity;
            raster_triangle(&v, ws, row0, row1, |x, y, z| {
                let i = y * ws + x;
                let k = keys[i];
                if k != EMPTY && (z as f32) >= unpack_z(k) {
                    return;
                }
                let s = scene.shade(g, x as f64 + 0.5, y as f64 + 0.5);
                let c = &mut buf[(y - row0) * ws + x];
                for (ch, sv) in c.iter_mut().zip(s) {
                    *ch = (sv * alpha + *ch as f64 * (1.0 - alpha)).round() as u8;
                }
            });
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use jawcad_core::Point3;

    #[test]
    fn parallel_vertex_normals_equal_the_serial_ones_bit_for_bit() {
        // A bumpy grid (shared vertices, varied normals) against jawcad-mesh's serial accumulation.
        let n = 40u32;
        let pos: Vec<Point3> = (0..n * n)
            .map(|k| {
                let (i, j) = ((k % n) as f64, (k / n) as f64);
                Point3::new(i, j, (0.3 * i).sin() * (0.2 * j).cos())
            })
            .collect();
        let mut tris = Vec::new();
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let a = j * n + i;
                tris.push([a, a + 1, a + n + 1]);
                tris.push([a, a + n + 1, a + n]);
            }
        }
        let m = TriMesh::new(pos, tris).unwrap();
        let reference = m.vertex_normals();
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            assert_eq!(pool.install(|| vertex_normals(&m)), reference, "{threads} threads");
        }
    }
}
