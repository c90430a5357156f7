//! Colours and scalar colour maps.
//!
//! The colour maps are 256-entry lookup tables taken from matplotlib (see `colormap_tables.rs` and
//! `tools/reference/render_colormaps.py`): viridis (van der Walt & Smith 2015, perceptually uniform,
//! colour-blind safe), turbo (Mikhailov 2019, an improved rainbow) and coolwarm (Moreland 2009, "Diverging
//! Color Maps for Scientific Visualization", diverging, symmetric about 0 by default). Lookup follows
//! matplotlib: `index = min(floor(t * 256), 255)` for `t` in `[0, 1]`, so sampled colours equal
//! matplotlib's `cmap(t)` rounded to bytes.

use crate::colormap_tables::{COOLWARM, TURBO, VIRIDIS};
use serde::{Deserialize, Serialize};

/// An sRGB colour, 8 bits per channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Rgb {
    /// Red.
    pub r: u8,
    /// Green.
    pub g: u8,
    /// Blue.
    pub b: u8,
}

impl Rgb {
    /// A colour from its channels.
    pub const fn new(r: u8, g: u8, b: u8) -> Rgb {
        Rgb { r, g, b }
    }
    /// White, `#ffffff`.
    pub const WHITE: Rgb = Rgb::new(255, 255, 255);
    /// Black, `#000000`.
    pub const BLACK: Rgb = Rgb::new(0, 0, 0);
    /// A bone ivory for anatomy, `#e3dac9`.
    pub const BONE: Rgb = Rgb::new(0xe3, 0xda, 0xc9);
    /// A titanium grey for plates and screws, `#8f9aa6`.
    pub const TITANIUM: Rgb = Rgb::new(0x8f, 0x9a, 0xa6);
    /// The colour of samples whose scalar is not finite (NaN, ±inf): mid grey, `#808080`.
    pub const NO_DATA: Rgb = Rgb::new(128, 128, 128);

    /// Parses `#rrggbb` or `rrggbb` (hex, either case). `None` for anything else.
    pub fn from_hex(s: &str) -> Option<Rgb> {
        let h = s.strip_prefix('#').unwrap_or(s);
        if h.len() != 6 || !h.bytes().all(|b| b.is_ascii_hexdigit()) {
            return None;
        }
        let c = |i: usize| u8::from_str_radix(&h[i..i + 2], 16).ok();
        Some(Rgb::new(c(0)?, c(2)?, c(4)?))
    }

    /// The colour as `#rrggbb`.
    pub fn to_hex(&self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.r, self.g, self.b)
    }

    /// Relative luminance in `[0, 255]` (Rec. 601 weights on the sRGB bytes), for choosing a text
    /// colour that contrasts with a background.
    pub fn luma(&self) -> f64 {
        0.299 * self.r as f64 + 0.587 * self.g as f64 + 0.114 * self.b as f64
    }
}

/// Which colour map turns scalars into colours.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum ColorMapKind {
    /// Sequential, perceptually uniform; dark purple `#440154` (low) to yellow `#fde725` (high).
    Viridis,
    /// Sequential rainbow with better uniformity than "jet"; `#30123b` (low) to `#7a0403` (high).
    Turbo,
    /// Diverging blue `#3b4cc0` (low) – grey `#dddcdc` (middle) – red `#b40426` (high). The automatic
    /// range is symmetric about 0, so 0 is grey (signed distances, over/under-contouring).
    CoolWarm,
}

impl ColorMapKind {
    /// Parses `viridis`, `turbo` or `coolwarm` (any case) for command lines.
    pub fn parse(s: &str) -> Option<ColorMapKind> {
        match s.trim().to_ascii_lowercase().as_str() {
            "viridis" => Some(ColorMapKind::Viridis),
            "turbo" => Some(ColorMapKind::Turbo),
            "coolwarm" | "cool-warm" => Some(ColorMapKind::CoolWarm),
            _ => None,
        }
    }

    /// The colour at `t` in `[0, 1]` (clamped); non-finite `t` gives [`Rgb::NO_DATA`].
    pub fn sample(self, t: f64) -> Rgb {
        if !t.is_finite() {
            return Rgb::NO_DATA;
        }
        let table = match self {
            ColorMapKind::Viridis => &VIRIDIS,
            ColorMapKind::Turbo => &TURBO,
            ColorMapKind::CoolWarm => &COOLWARM,
        };
        let i = (t.clamp(0.0, 1.0) * 256.0).floor().min(255.0) as usize;
        let [r, g, b] = table[i];
        Rgb::new(r, g, b)
    }
}

/// A scalar colour map with its range and the legend's label.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ColorMap {
    /// Which map.
    pub kind: ColorMapKind,
    /// The scalar values mapped to the low and high ends; `None`: the finite minimum and maximum of all
    /// layers' scalars (for [`ColorMapKind::CoolWarm`]: `±max |s|`, symmetric about 0). Values outside
    /// the range take the end colours.
    pub range: Option<(f64, f64)>,
    /// The legend's label, with units, e.g. `"distance (mm)"` (ASCII; other characters show as `?`).
    pub label: String,
}

impl ColorMap {
    /// A map with an automatic range.
    pub fn new(kind: ColorMapKind, label: &str) -> ColorMap {
        ColorMap { kind, range: None, label: label.to_string() }
    }

    /// The range used for `scalars` (all layers' values): the given range, checked, or the automatic one.
    /// An automatic range of a constant field `v` is `(v - 0.5, v + 0.5)`; with no finite value, `(0, 1)`.
    pub fn resolve_range<'a, I>(&self, scalars: I) -> Result<(f64, f64), crate::RenderError>
    where
        I: IntoIterator<Item = &'a [f64]>,
    {
        if let Some((lo, hi)) = self.range {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(crate::RenderError::InvalidOption(format!(
                    "colour map range ({lo}, {hi}) must be finite with min < max"
                )));
            }
            return Ok((lo, hi));
        }
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for s in scalars {
            for &v in s.iter().filter(|v| v.is_finite()) {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        if lo > hi {
            return Ok((0.0, 1.0));
        }
        if self.kind == ColorMapKind::CoolWarm {
            let m = lo.abs().max(hi.abs());
            return Ok(if m > 0.0 { (-m, m) } else { (-0.5, 0.5) });
        }
        Ok(if lo < hi { (lo, hi) } else { (lo - 0.5, hi + 0.5) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference samples from matplotlib 3.11.2, `cmap(t)` rounded to bytes, printed by
    /// `/tmp/render_venv/bin/python tools/reference/render_colormaps.py --samples`.
    #[test]
    fn colour_maps_match_matplotlib_samples() {
        let refs: [(ColorMapKind, [[u8; 3]; 5]); 3] = [
            (
                ColorMapKind::Viridis,
                [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]],
            ),
            (
                ColorMapKind::Turbo,
                [[48, 18, 59], [40, 188, 235], [164, 252, 60], [251, 126, 33], [122, 4, 3]],
            ),
            (
                ColorMapKind::CoolWarm,
                [[59, 76, 192], [141, 176, 254], [221, 220, 220], [244, 152, 122], [180, 4, 38]],
            ),
        ];
        for (kind, samples) in refs {
            for (i, [r, g, b]) in samples.into_iter().enumerate() {
                let t = i as f64 * 0.25;
                assert_eq!(kind.sample(t), Rgb::new(r, g, b), "{kind:?} at {t}");
            }
        }
    }

    #[test]
    fn viridis_endpoints_are_the_published_hex_values() {
        // The viridis definition (bids/colormap, matplotlib docs): #440154 and #fde725.
        assert_eq!(ColorMapKind::Viridis.sample(0.0).to_hex(), "#440154");
        assert_eq!(ColorMapKind::Viridis.sample(1.0).to_hex(), "#fde725");
        // Moreland 2009, table 1: the cool-warm end points (59, 76, 192) and (180, 4, 38).
        assert_eq!(ColorMapKind::CoolWarm.sample(0.0), Rgb::new(59, 76, 192));
        assert_eq!(ColorMapKind::CoolWarm.sample(1.0), Rgb::new(180, 4, 38));
        assert_eq!(ColorMapKind::Viridis.sample(-3.0), ColorMapKind::Viridis.sample(0.0));
        assert_eq!(ColorMapKind::Viridis.sample(f64::NAN), Rgb::NO_DATA);
    }

    #[test]
    fn automatic_ranges() {
        let s: &[f64] = &[-0.5, 2.0, f64::NAN, 1.0];
        let v = ColorMap::new(ColorMapKind::Viridis, "d");
        assert_eq!(v.resolve_range([s]).unwrap(), (-0.5, 2.0));
        let c = ColorMap::new(ColorMapKind::CoolWarm, "d");
        assert_eq!(c.resolve_range([s]).unwrap(), (-2.0, 2.0));
        let k: &[f64] = &[3.0, 3.0];
        assert_eq!(v.resolve_range([k]).unwrap(), (2.5, 3.5));
        let bad = ColorMap { range: Some((1.0, 1.0)), ..v.clone() };
        assert!(matches!(bad.resolve_range([s]), Err(crate::RenderError::InvalidOption(_))));
        assert_eq!(Rgb::from_hex("#FDE725"), Some(Rgb::new(253, 231, 37)));
        assert_eq!(Rgb::from_hex("fde72"), None);
        assert_eq!(ColorMapKind::parse("CoolWarm"), Some(ColorMapKind::CoolWarm));
        assert_eq!(ColorMapKind::parse("jet"), None);
    }
}
