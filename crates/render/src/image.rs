//! [`Image`]: an 8-bit RGBA picture and its PNG encoding (deterministic: no time stamp or other
//! metadata chunk, fixed compression settings, so equal pixels give equal bytes).

use crate::{RenderError, Rgb};
use std::path::Path;

/// An 8-bit sRGB picture with alpha, rows top to bottom, `rgba.len() == 4 * width * height`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// Pixels, 4 bytes each (R, G, B, A), row-major from the top-left corner.
    pub rgba: Vec<u8>,
}

impl Image {
    /// An opaque image filled with `color`.
    pub fn filled(width: u32, height: u32, color: Rgb) -> Image {
        let n = width as usize * height as usize;
        let mut rgba = Vec::with_capacity(4 * n);
        for _ in 0..n {
            rgba.extend_from_slice(&[color.r, color.g, color.b, 255]);
        }
        Image { width, height, rgba }
    }

    /// The pixel at `(x, y)` (`None` outside the image).
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 4]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = 4 * (y as usize * self.width as usize + x as usize);
        self.rgba.get(i..i + 4).map(|p| [p[0], p[1], p[2], p[3]])
    }

    /// The RGB part of the pixel at `(x, y)` (`None` outside the image).
    pub fn rgb(&self, x: u32, y: u32) -> Option<Rgb> {
        self.pixel(x, y).map(|p| Rgb::new(p[0], p[1], p[2]))
    }

    /// Sets the pixel at `(x, y)` (opaque); ignored outside the image.
    pub fn set(&mut self, x: i64, y: i64, c: Rgb) {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            return;
        }
        let i = 4 * (y as usize * self.width as usize + x as usize);
        if let Some(p) = self.rgba.get_mut(i..i + 4) {
            p.copy_from_slice(&[c.r, c.g, c.b, 255]);
        }
    }

    /// Fills the rectangle `[x0, x1) × [y0, y1)` (clipped to the image).
    pub fn fill_rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb) {
        for y in y0.max(0)..y1.min(self.height as i64) {
            for x in x0.max(0)..x1.min(self.width as i64) {
                self.set(x, y, c);
            }
        }
    }

    /// The PNG file bytes (8-bit RGBA, no metadata chunks). Fails only if `rgba` does not hold
    /// `4 * width * height` bytes or a side is zero.
    pub fn encode_png(&self) -> Result<Vec<u8>, RenderError> {
        let n = 4 * self.width as usize * self.height as usize;
        if self.rgba.len() != n || n == 0 {
            return Err(RenderError::Png(format!(
                "{} bytes of pixels for a {}x{} RGBA image (need {n}, non-zero)",
                self.rgba.len(),
                self.width,
                self.height
            )));
        }
        let mut out = Vec::with_capacity(n / 4 + 1024);
        {
            let mut enc = png::Encoder::new(&mut out, self.width, self.height);
            enc.set_color(png::ColorType::Rgba);
            enc.set_depth(png::BitDepth::Eight);
            enc.set_compression(png::Compression::Fast);
            let mut w = enc.write_header().map_err(|e| RenderError::Png(e.to_string()))?;
            w.write_image_data(&self.rgba).map_err(|e| RenderError::Png(e.to_string()))?;
            w.finish().map_err(|e| RenderError::Png(e.to_string()))?;
        }
        Ok(out)
    }

    /// Writes the PNG to `path` atomically (temporary file beside it, then rename).
    pub fn write_png(&self, path: &Path) -> Result<(), RenderError> {
        let bytes = self.encode_png()?;
        jawcad_core::write_atomic::<std::io::Error, _>(path, |w| w.write_all(&bytes))
            .map_err(|e| RenderError::Write { path: path.to_path_buf(), message: e.to_string() })
    }
}
