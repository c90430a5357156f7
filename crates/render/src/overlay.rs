//! Annotations drawn at the final resolution after downsampling: the title and the colour-bar legend
//! (a vertical bar with min / mid / max ticks and the map's label), in the embedded 5×7 font.

use crate::font::{for_each_text_pixel, text_width, ADVANCE_X, ADVANCE_Y, GLYPH_H};
use crate::{ColorMapKind, Image, Rgb};

/// Where the annotations go and how large text is (image pixels).
#[derive(Clone, Debug)]
pub(crate) struct Layout {
    pub text_scale: u32,
    pub pad: u32,
    /// Height of the title strip at the top (0 without a title).
    pub title_h: u32,
    /// Width of the legend panel at the right (0 without a legend).
    pub legend_w: u32,
    pub legend: Option<Legend>,
}

#[derive(Clone, Debug)]
pub(crate) struct Legend {
    pub kind: ColorMapKind,
    pub label: String,
    /// `(value, text)` for the max, mid and min ticks, top to bottom.
    pub ticks: [(f64, String); 3],
    /// Bar rectangle `[x0, y0, x1, y1)`.
    pub bar: [i64; 4],
}

/// Formats a tick value with as many decimals as the range's span needs (about three significant
/// digits of the span), switching to exponent form for very large or small spans.
pub(crate) fn format_tick(v: f64, span: f64) -> String {
    if !v.is_finite() {
        return "?".into();
    }
    if span >= 1e6 || (span > 0.0 && span < 1e-4) {
        return format!("{v:.2e}");
    }
    let decimals = if span > 0.0 { (2.0 - span.log10().floor()).clamp(0.0, 6.0) as usize } else { 2 };
    let s = format!("{v:.decimals$}");
    // "-0.00" reads as a sign error; print the zero plainly.
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

impl Layout {
    /// Lays out the title and legend for a `width × height` picture.
    pub fn new(
        width: u32,
        height: u32,
        title: Option<&str>,
        legend: Option<(ColorMapKind, f64, f64, &str)>,
    ) -> Layout {
        let ts = (width.min(height) / 384).max(1);
        let (cw, ch) = (ADVANCE_X * ts, ADVANCE_Y * ts);
        let pad = cw;
        let title_h = if title.is_some_and(|t| !t.is_empty()) { ch + 2 * pad } else { 0 };
        let mut layout = Layout { text_scale: ts, pad, title_h, legend_w: 0, legend: None };
        let Some((kind, lo, hi, label)) = legend else { return layout };
        let span = hi - lo;
        let mid = 0.5 * (lo + hi);
        let ticks = [(hi, format_tick(hi, span)), (mid, format_tick(mid, span)), (lo, format_tick(lo, span))];
        let tick_w = ticks.iter().map(|t| text_width(&t.1, ts)).max().unwrap_or(0);
        let bar_w = 2 * cw;
        let mark = 4 * ts;
        let mut panel_w = pad + bar_w + mark + 2 * ts + tick_w + pad;
        // Keep the label inside half the picture; cut it with ".." when longer.
        let max_label_chars = ((width / 2).saturating_sub(2 * pad) / cw) as usize;
        let mut label = label.to_string();
        if label.chars().count() > max_label_chars {
            label = label.chars().take(max_label_chars.saturating_sub(2)).collect::<String>() + "..";
        }
        panel_w = panel_w.max(text_width(&label, ts) + 2 * pad);
        let top = title_h + pad + ch + pad;
        let bottom = height.saturating_sub(pad + ch / 2);
        if panel_w > width / 2 || bottom < top + 3 * ch {
            // Too small a picture for a readable legend: leave it out rather than overdraw the scene.
            return layout;
        }
        let x0 = (width - panel_w + pad) as i64;
        layout.legend_w = panel_w;
        layout.legend =
            Some(Legend { kind, label, ticks, bar: [x0, top as i64, x0 + bar_w as i64, bottom as i64] });
        layout
    }

    /// Draws the title and legend onto `img` in `text` colour.
    pub fn draw(&self, img: &mut Image, title: Option<&str>, text: Rgb) {
        let ts = self.text_scale;
        if let Some(t) = title.filter(|_| self.title_h > 0) {
            let w = text_width(t, ts) as i64;
            let x = ((img.width as i64 - w) / 2).max(self.pad as i64);
            draw_text(img, t, x, self.pad as i64, ts, text);
        }
        let Some(l) = &self.legend else { return };
        let [x0, y0, x1, y1] = l.bar;
        let h = (y1 - y0).max(2);
        for y in y0..y1 {
            let t = (y1 - 1 - y) as f64 / (h - 1) as f64;
            img.fill_rect(x0, y, x1, y + 1, l.kind.sample(t));
        }
        // Frame.
        let b = ts as i64;
        img.fill_rect(x0 - b, y0 - b, x1 + b, y0, text);
        img.fill_rect(x0 - b, y1, x1 + b, y1 + b, text);
        img.fill_rect(x0 - b, y0, x0, y1, text);
        img.fill_rect(x1, y0, x1 + b, y1, text);
        // Ticks at the top (max), middle and bottom (min) rows of the bar.
        let rows = [y0, y0 + (h - 1) / 2, y1 - 1];
        for ((_, s), y) in l.ticks.iter().zip(rows) {
            img.fill_rect(x1 + b, y - b / 2, x1 + 5 * b, y - b / 2 + b, text);
            let ty = y - (GLYPH_H as i64 * b) / 2;
            draw_text(img, s, x1 + 7 * b, ty, ts, text);
        }
        let label_y = y0 - self.pad as i64 - (ADVANCE_Y * ts) as i64 + ts as i64;
        draw_text(img, &l.label, x0, label_y, ts, text);
    }
}

/// Draws `text` with its top-left at `(x, y)`.
pub(crate) fn draw_text(img: &mut Image, text: &str, x: i64, y: i64, scale: u32, c: Rgb) {
    for_each_text_pixel(text, x, y, scale, |px, py| img.set(px, py, c));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_have_enough_digits_for_their_span() {
        assert_eq!(format_tick(-1.0, 2.0), "-1.00");
        assert_eq!(format_tick(-0.0001, 2.0), "0.00");
        assert_eq!(format_tick(0.125, 0.25), "0.125");
        assert_eq!(format_tick(350.0, 700.0), "350");
        assert_eq!(format_tick(2.0e7, 4.0e7), "2.00e7");
    }
}
