//! Everything the CLI draws: one depth colour map, one tick rule, text in the bundled DejaVu
//! Sans through plotters' font support, an RGB [`Canvas`], line charts ([`chart`]) and the
//! colour-mapped depth image with a scale bar of `lcdepth solve` ([`depth_with_scale_bar`]).

pub mod chart;

use anyhow::{Result, anyhow};
use plotters::prelude::*;
use plotters::style::FontDesc;

/// The bundled font (DejaVu Sans; licence in `assets/DejaVuSans-LICENSE.txt`).
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// The font family every text is drawn in.
pub const FONT_FAMILY: &str = "sans-serif";

/// Registers the bundled font once (plotters' bitmap backend has no system fonts here).
pub fn init_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType font shipped with the binary.
        let _ = plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT);
    });
}

/// The depth colour map, near (dark violet) → far (pale yellow): our own five stops.
const RAMP: [[f32; 3]; 5] = [
    [40.0, 10.0, 80.0],
    [40.0, 70.0, 160.0],
    [30.0, 150.0, 140.0],
    [150.0, 200.0, 60.0],
    [250.0, 240.0, 150.0],
];

/// The colour at `t` ∈ [0, 1] of the depth colour map (clamped).
pub fn ramp(t: f32) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0) * (RAMP.len() - 1) as f32;
    let i = (t.floor() as usize).min(RAMP.len() - 2);
    let f = t - i as f32;
    std::array::from_fn(|c| (RAMP[i][c] * (1.0 - f) + RAMP[i + 1][c] * f).round() as u8)
}

/// Colour of depth `z` (m) on the scale `[lo, hi]` (m): near dark, far pale; black where `z`
/// is not finite.
pub fn depth_color(z: f32, lo: f64, hi: f64) -> [u8; 3] {
    if !z.is_finite() {
        return [0, 0, 0];
    }
    ramp(((z as f64 - lo) / (hi - lo)) as f32)
}

/// The tick rule of every scale: a "nice" step (1, 2 or 5 × 10ⁿ) giving about five ticks, at
/// most seven, over `range` (> 0, in the unit of the labels).
pub fn tick_step(range: f64) -> f64 {
    let p = 10f64.powf((range / 5.0).log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| range / s <= 7.0)
        .unwrap_or(10.0 * p)
}

/// Ticks of `[lo, hi]` by [`tick_step`]: the step and the multiples of it inside the range.
pub fn ticks(lo: f64, hi: f64) -> (f64, Vec<f64>) {
    let step = tick_step(hi - lo);
    let mut v = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while v <= hi + 1e-9 {
        out.push(v);
        v += step;
    }
    (step, out)
}

/// A tick's label with as many decimals as the step needs.
pub fn tick_label(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    format!("{v:.decimals$}")
}

/// The font at `size_px`.
fn font(size_px: f64) -> FontDesc<'static> {
    init_font();
    (FONT_FAMILY, size_px).into_font()
}

/// Width of `text` at `size_px` (px).
pub fn text_width(text: &str, size_px: f64) -> usize {
    font(size_px).box_size(text).map_or(0, |(w, _)| w as usize)
}

/// A text to draw: its top-left corner (px), size (px) and colour.
pub struct Label {
    /// The text.
    pub text: String,
    /// Left edge (px).
    pub x: i32,
    /// Top edge (px).
    pub y: i32,
    /// Font size (px).
    pub size_px: f64,
    /// Colour.
    pub color: RGBColor,
}

/// An RGB image being drawn: `w × h` pixels, row-major, 3 bytes each.
pub struct Canvas {
    /// Columns.
    pub w: usize,
    /// Rows.
    pub h: usize,
    /// `w · h · 3` bytes.
    pub rgb: Vec<u8>,
}

impl Canvas {
    /// A canvas filled with `c`.
    pub fn new(w: usize, h: usize, c: [u8; 3]) -> Self {
        Self {
            w,
            h,
            rgb: c.repeat(w * h),
        }
    }

    /// Sets pixel (x, y) to `c`; pixels outside are ignored.
    pub fn put(&mut self, x: usize, y: usize, c: [u8; 3]) {
        if x < self.w && y < self.h {
            let i = (y * self.w + x) * 3;
            self.rgb[i..i + 3].copy_from_slice(&c);
        }
    }

    /// The outline of the box `[x0, x1) × [y0, y1)`, `t` pixels thick, in `c`.
    pub fn rect(&mut self, x0: usize, y0: usize, x1: usize, y1: usize, c: [u8; 3], t: usize) {
        for y in y0..y1 {
            for x in x0..x1 {
                if x < x0 + t || x + t >= x1 || y < y0 + t || y + t >= y1 {
                    self.put(x, y, c);
                }
            }
        }
    }

    /// Copies the `w × h` pixels `px` (row-major) with their top-left corner at (x0, y0).
    pub fn blit(&mut self, x0: usize, y0: usize, w: usize, px: &[[u8; 3]]) {
        for (i, &c) in px.iter().enumerate() {
            self.put(x0 + i % w, y0 + i / w, c);
        }
    }

    /// Draws `labels` in the bundled font.
    pub fn draw_labels(&mut self, labels: &[Label]) -> Result<()> {
        let (w, h) = (self.w as u32, self.h as u32);
        let root = BitMapBackend::with_buffer(&mut self.rgb, (w, h)).into_drawing_area();
        let err = |e| anyhow!("cannot draw text: {e:?}");
        for l in labels {
            let style = TextStyle::from(font(l.size_px)).color(&l.color);
            root.draw_text(&l.text, &style, (l.x, l.y)).map_err(err)?;
        }
        root.present().map_err(err)?;
        Ok(())
    }
}

/// Height of the scale bar below the depth map of [`depth_with_scale_bar`] (px).
const SCALE_BAR_H: usize = 50;
/// Size of the scale bar's labels (px).
const SCALE_LABEL_PX: f64 = 13.0;

/// Colour-mapped depth (m, `w × h`) with a scale bar underneath: a gradient over the depth
/// range, tick marks at round values ([`ticks`]), labelled in cm (or m for ranges over 2 m).
pub fn depth_with_scale_bar(depth_m: &[f32], w: usize, h: usize) -> Result<Canvas> {
    let (lo, hi) = depth_m
        .iter()
        .filter(|z| z.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &z| {
            (a.min(z as f64), b.max(z as f64))
        });
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 0.0) };
    let hi = if hi > lo { hi } else { lo + 1e-3 };
    let mut cv = Canvas::new(w, h + SCALE_BAR_H, [0, 0, 0]);
    let px: Vec<[u8; 3]> = depth_m.iter().map(|&z| depth_color(z, lo, hi)).collect();
    cv.blit(0, 0, w, &px);
    let margin = (w / 20).max(4).min(w / 4);
    let (bx0, bx1) = (margin, w.saturating_sub(margin).max(margin + 1));
    let (by0, by1) = (h + 8, h + 22);
    for y in by0..by1 {
        for x in bx0..bx1 {
            cv.put(x, y, ramp((x - bx0) as f32 / (bx1 - bx0 - 1).max(1) as f32));
        }
    }
    let (unit, scale) = if hi - lo > 2.0 {
        ("m", 1.0)
    } else {
        ("cm", 100.0)
    };
    let (step, values) = ticks(lo * scale, hi * scale);
    let mut labels = Vec::new();
    let mut last_label_end = 0usize;
    let label = |text: String, x: usize| Label {
        text,
        x: x as i32,
        y: (by1 + 7) as i32,
        size_px: SCALE_LABEL_PX,
        color: WHITE,
    };
    for v in values {
        let t = (v / scale - lo) / (hi - lo);
        let x = bx0 + (t * (bx1 - bx0 - 1) as f64).round() as usize;
        for y in by1..by1 + 5 {
            cv.put(x, y, [255, 255, 255]);
        }
        let text = tick_label(v, step);
        let tw = text_width(&text, SCALE_LABEL_PX);
        let lx = x.saturating_sub(tw / 2);
        if lx >= last_label_end && lx + tw <= w {
            last_label_end = lx + tw + 4;
            labels.push(label(text, lx));
        }
    }
    let uw = text_width(unit, SCALE_LABEL_PX);
    if w > uw + 2 && last_label_end + uw + 2 <= w {
        labels.push(label(unit.to_owned(), w - uw - 2));
    }
    cv.draw_labels(&labels)?;
    Ok(cv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_steps_give_a_handful_of_ticks() {
        for range in [0.04, 0.7, 0.8, 3.0, 4.0, 12.0, 20.0, 27.0, 55.0] {
            let n = range / tick_step(range);
            assert!((2.0..=7.0).contains(&n), "range {range}: {n} ticks");
        }
        let (step, v) = ticks(9.6, 36.6);
        assert_eq!(step, 5.0);
        assert_eq!(v, [10.0, 15.0, 20.0, 25.0, 30.0, 35.0]);
        assert_eq!(tick_label(0.25, 0.05), "0.25");
        assert_eq!(tick_label(0.5, 0.1), "0.5");
        assert_eq!(tick_label(20.0, 5.0), "20");
    }

    #[test]
    fn ramp_runs_from_near_to_far_colour() {
        assert_eq!(ramp(0.0), [40, 10, 80]);
        assert_eq!(ramp(1.0), [250, 240, 150]);
        assert_eq!(depth_color(f32::INFINITY, 0.1, 0.2), [0, 0, 0]);
        assert_eq!(depth_color(0.1, 0.1, 0.2), ramp(0.0));
    }

    #[test]
    fn scale_bar_has_white_ticks_and_text_below_the_map() {
        let (w, h) = (120, 20);
        let depth: Vec<f32> = (0..w * h)
            .map(|i| 0.1 + 0.2 * (i % w) as f32 / w as f32)
            .collect();
        let cv = depth_with_scale_bar(&depth, w, h).expect("draws");
        assert_eq!((cv.w, cv.h), (w, h + SCALE_BAR_H));
        let white = |y0: usize, y1: usize| {
            (y0..y1)
                .flat_map(|y| (0..w).map(move |x| (y * w + x) * 3))
                .filter(|&i| cv.rgb[i..i + 3].iter().all(|&v| v > 200))
                .count()
        };
        assert!(white(h + 22, h + 27) >= 3, "tick marks");
        assert!(white(h + 27, h + SCALE_BAR_H) > 20, "labels");
        assert_eq!(&cv.rgb[..3], &ramp(0.0));
    }
}
