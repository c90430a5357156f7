//! `jawcad render`: meshes to a PNG with the offscreen software renderer.

use crate::Ctx;
use anyhow::{bail, Context, Result};
use clap::Args;
use jawcad_render::{ColorMap, ColorMapKind, Layer, RenderOptions, Rgb, View};
use std::path::PathBuf;

/// `render`.
#[derive(Args)]
pub struct RenderArgs {
    /// Meshes to draw (STL, OBJ, PLY, 3MF).
    #[arg(required = true)]
    pub meshes: Vec<PathBuf>,
    /// Output PNG.
    #[arg(short, long)]
    pub output: PathBuf,
    /// front, back, left, right, top, bottom, iso, or AZIMUTH,ELEVATION in degrees (azimuth from the
    /// front towards the patient's left about +z; elevation above the horizontal plane), e.g. "30,15".
    #[arg(long, default_value = "iso", value_parser = parse_view, allow_hyphen_values = true)]
    pub view: View,
    /// Colours, one per mesh, as #rrggbb (cycled).
    #[arg(long, value_delimiter = ',')]
    pub colors: Vec<String>,
    /// Colour the first mesh by its per-vertex quality (PLY) with this map: viridis, turbo or coolwarm
    /// (diverging, symmetric about 0, for signed distances).
    #[arg(long, value_parser = parse_map)]
    pub scalars: Option<ColorMapKind>,
    /// Scalar range as MIN,MAX (default: the data's range; symmetric for coolwarm).
    #[arg(long, value_delimiter = ',', num_args = 2)]
    pub range: Option<Vec<f64>>,
    /// Legend label for the scalar map.
    #[arg(long, default_value = "value")]
    pub label: String,
    /// Image width (px).
    #[arg(long, default_value_t = 1024)]
    pub width: u32,
    /// Image height (px).
    #[arg(long, default_value_t = 768)]
    pub height: u32,
    /// Opacity of every mesh after the first (0..1).
    #[arg(long, default_value_t = 1.0)]
    pub opacity: f64,
    /// Title text at the top.
    #[arg(long)]
    pub title: Option<String>,
    /// Draw silhouette and crease edges.
    #[arg(long)]
    pub edges: bool,
}

fn parse_view(s: &str) -> Result<View, String> {
    View::parse(s).ok_or_else(|| format!("'{s}' is not a view name nor AZIMUTH,ELEVATION"))
}

fn parse_map(s: &str) -> Result<ColorMapKind, String> {
    ColorMapKind::parse(s).ok_or_else(|| format!("'{s}' is not viridis, turbo or coolwarm"))
}

const PALETTE: [&str; 6] = ["#e3dac9", "#6fa8dc", "#e06666", "#93c47d", "#f6b26b", "#8e7cc3"];

/// Runs `render`.
pub fn run(a: RenderArgs, _ctx: &Ctx) -> Result<()> {
    let mut meshes = Vec::new();
    for p in &a.meshes {
        meshes.push(jawcad_meshio::read_mesh(p)?);
    }
    let mut colors = Vec::new();
    for i in 0..meshes.len() {
        let s = if a.colors.is_empty() { PALETTE[i % PALETTE.len()] } else { &a.colors[i % a.colors.len()] };
        colors.push(Rgb::from_hex(s).with_context(|| format!("--colors: '{s}' is not #rrggbb"))?);
    }
    let mut layers = Vec::new();
    for (i, m) in meshes.iter().enumerate() {
        let mut l = Layer::new(m, colors[i]);
        if i > 0 {
            l = l.with_opacity(a.opacity);
        }
        if i == 0 && a.scalars.is_some() {
            match m.vertex_quality() {
                Some(q) => l = l.with_scalars(q),
                None => bail!(
                    "{}: --scalars needs per-vertex quality (a PLY with a 'quality' property)",
                    a.meshes[0].display()
                ),
            }
        }
        layers.push(l);
    }
    let color_map = a.scalars.map(|kind| ColorMap {
        kind,
        range: a.range.as_ref().map(|r| (r[0], r[1])),
        label: a.label.clone(),
    });
    let opts = RenderOptions {
        width: a.width,
        height: a.height,
        view: a.view,
        legend: color_map.is_some(),
        color_map,
        edges: a.edges,
        title: a.title.clone(),
        ..Default::default()
    };
    let img = jawcad_render::render(&layers, &opts)?;
    img.write_png(&a.output)?;
    Ok(())
}
