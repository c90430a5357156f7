//! # jawcad-render
//!
//! An offscreen software renderer (no GPU, no window): one or more meshes in chosen colours, from
//! standard anatomical views or any azimuth/elevation, optionally coloured by a per-vertex scalar
//! (distance, stress) through a colour map with a legend, to PNG. Reports and issues use it to show
//! results.
//!
//! Guarantees: deterministic output (the same layers and options give byte-identical PNGs whatever the
//! thread count), no panics on user input (typed [`RenderError`]s), and the whole scene always in the
//! picture (the camera is fitted to it). The world frame is the meshes' frame; views are defined for
//! patient LPS with +z up (see [`camera`]).
//!
//! ```
//! use jawcad_core::Point3;
//! use jawcad_mesh::TriMesh;
//! use jawcad_render::{render, Layer, RenderOptions, Rgb, View};
//! // A tetrahedron seen from the front.
//! let m = TriMesh::new(
//!     vec![Point3::new(0.0, 0.0, 0.0), Point3::new(10.0, 0.0, 0.0),
//!          Point3::new(0.0, 10.0, 0.0), Point3::new(0.0, 0.0, 10.0)],
//!     vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
//! ).unwrap();
//! let opts = RenderOptions { width: 64, height: 48, view: View::Front, ..Default::default() };
//! let img = render(&[Layer::new(&m, Rgb::BONE)], &opts).unwrap();
//! assert_eq!((img.width, img.height, img.rgba.len()), (64, 48, 64 * 48 * 4));
//! let png = img.encode_png().unwrap();
//! assert_eq!(&png[1..4], b"PNG");
//! ```

pub mod camera;
mod color;
#[rustfmt::skip]
mod colormap_tables;
mod error;
pub mod font;
mod image;
mod overlay;
mod raster;
mod render;

pub use camera::{Projection, View};
pub use color::{ColorMap, ColorMapKind, Rgb};
pub use error::RenderError;
pub use image::Image;
pub use render::{
    render, render_with_report, Layer, RenderOptions, RenderReport, Shading, MAX_SAMPLES, MAX_SIDE_PX,
    MAX_SUPERSAMPLE,
};
