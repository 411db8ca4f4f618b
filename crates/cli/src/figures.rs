//! Figures of `lcdepth reproduce`: depth maps beside the all-in-focus image with a colour bar
//! (the paper's Fig. 9/10), the card error against distance, and the wallpaper profile.

use crate::plot::{Chart, PALETTE, Series, init_font, write_chart};
use anyhow::{Context, Result, anyhow};
use lcdepth_dff::{Channels, Frame};
use lcdepth_eval::EvalRegions;
use lcdepth_eval::published::PAPER_TABLE2;
use lcdepth_eval::report::{PipelineResults, Results};
use lcdepth_io::{DepthMap, write_file_atomic};
use plotters::prelude::*;
use std::path::Path;

/// An RGB canvas.
struct Canvas {
    w: usize,
    h: usize,
    rgb: Vec<u8>,
}

impl Canvas {
    fn new(w: usize, h: usize) -> Self {
        Self {
            w,
            h,
            rgb: vec![255; w * h * 3],
        }
    }
    fn put(&mut self, x: usize, y: usize, c: [u8; 3]) {
        if x < self.w && y < self.h {
            let i = (y * self.w + x) * 3;
            self.rgb[i..i + 3].copy_from_slice(&c);
        }
    }
    fn rect(&mut self, x0: usize, y0: usize, x1: usize, y1: usize, c: [u8; 3], t: usize) {
        for y in y0..y1 {
            for x in x0..x1 {
                if x < x0 + t || x + t >= x1 || y < y0 + t || y + t >= y1 {
                    self.put(x, y, c);
                }
            }
        }
    }
}

/// Colour of depth `z` on the scale `[lo, hi]` (near = dark).
fn depth_color(z: f32, lo: f64, hi: f64) -> [u8; 3] {
    if !z.is_finite() {
        return [0, 0, 0];
    }
    crate::solve::ramp(((z as f64 - lo) / (hi - lo)) as f32)
}

/// The depth scale of a scene: the ground truth's finite range, clipped to the range the
/// frames focus (every estimate lies inside it).
fn depth_range(truth: &[f32], focus_m: &[f64]) -> (f64, f64) {
    let (f0, f1) = focus_m
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &z| {
            (a.min(z), b.max(z))
        });
    let (t0, t1) = truth
        .iter()
        .filter(|z| z.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &z| {
            (a.min(z as f64), b.max(z as f64))
        });
    let lo = t0.max(f0).min(f1);
    let hi = t1.min(f1).max(lo + 1e-3);
    (lo, hi)
}

/// "Nice" tick step (1, 2, 5 × 10ⁿ) for about five ticks over `range`.
fn tick_step(range: f64) -> f64 {
    let p = 10f64.powf((range / 5.0).log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| range / s <= 7.0)
        .unwrap_or(10.0 * p)
}

/// One PNG like the paper's Fig. 9/10: the all-in-focus image with the evaluation regions
/// (white boxes, orange profile band), the ground truth and each depth map, colour-mapped on
/// one scale with a colour bar in cm.
pub fn depth_figure(
    path: &Path,
    aif: &Frame,
    regions: &EvalRegions,
    truth: &DepthMap,
    maps: &[(&str, &[f32])],
    focus_m: &[f64],
) -> Result<()> {
    init_font();
    let (w, h) = (truth.width, truth.height);
    if aif.width != w || aif.height != h {
        return Err(anyhow!(
            "{}: all-in-focus image {}×{} does not match the depth map {w}×{h}",
            path.display(),
            aif.width,
            aif.height
        ));
    }
    let (lo, hi) = depth_range(&truth.data, focus_m);
    let font = if w >= 600 { 22 } else { 13 };
    let (gap, title) = (font, 2 * font);
    let mut panels: Vec<(String, Vec<[u8; 3]>)> = Vec::new();
    let aif_px: Vec<[u8; 3]> = (0..w * h)
        .map(|i| {
            let v = |c: usize| {
                aif.data[i * aif.channels.count() + c]
                    .round()
                    .clamp(0.0, 255.0) as u8
            };
            match aif.channels {
                Channels::Gray => [v(0); 3],
                Channels::Rgb => [v(0), v(1), v(2)],
            }
        })
        .collect();
    panels.push(("all-in-focus (paper pipeline)".into(), aif_px));
    panels.push((
        "ground truth".into(),
        truth.data.iter().map(|&z| depth_color(z, lo, hi)).collect(),
    ));
    for (name, d) in maps {
        panels.push((
            format!("{name} pipeline"),
            d.iter().map(|&z| depth_color(z, lo, hi)).collect(),
        ));
    }
    let cols = 2;
    let rows = panels.len().div_ceil(cols);
    let bar_w = (w / 24).max(12);
    let label_w = 4 * font;
    let cw = gap + cols * (w + gap) + bar_w + label_w;
    let ch = rows * (title + h) + 2 * gap;
    let mut cv = Canvas::new(cw, ch);
    let origin = |k: usize| {
        (
            gap + (k % cols) * (w + gap),
            gap + (k / cols) * (title + h) + title,
        )
    };
    for (k, (_, px)) in panels.iter().enumerate() {
        let (ox, oy) = origin(k);
        for y in 0..h {
            for x in 0..w {
                cv.put(ox + x, oy + y, px[y * w + x]);
            }
        }
    }
    // Evaluation regions on the AIF panel.
    let (ox, oy) = origin(0);
    let t = (w / 320).max(1);
    for roi in &regions.rois {
        let b = roi.bbox;
        cv.rect(
            ox + b.x0,
            oy + b.y0,
            ox + b.x1,
            oy + b.y1,
            [255, 255, 255],
            t,
        );
    }
    if let Some(p) = &regions.profile {
        let b = p.bbox;
        cv.rect(ox + b.x0, oy + b.y0, ox + b.x1, oy + b.y1, [255, 140, 0], t);
    }
    // Colour bar beside the top row, near at the bottom.
    let bx = gap + cols * (w + gap);
    let (by0, by1) = (gap + title, gap + title + h);
    for y in by0..by1 {
        let f = 1.0 - (y - by0) as f64 / (by1 - by0 - 1) as f64;
        let c = crate::solve::ramp(f as f32);
        for x in bx..bx + bar_w {
            cv.put(x, y, c);
        }
    }
    let (lo_cm, hi_cm) = (100.0 * lo, 100.0 * hi);
    let step = tick_step(hi_cm - lo_cm);
    let mut ticks = Vec::new();
    let mut v = (lo_cm / step).ceil() * step;
    while v <= hi_cm + 1e-9 {
        let y =
            by1 - 1 - (((v - lo_cm) / (hi_cm - lo_cm)) * (by1 - by0 - 1) as f64).round() as usize;
        for x in bx + bar_w..bx + bar_w + font / 3 {
            cv.put(x, y, [0, 0, 0]);
        }
        ticks.push((v, y));
        v += step;
    }
    let Canvas {
        w: cw,
        h: ch,
        mut rgb,
    } = cv;
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (cw as u32, ch as u32)).into_drawing_area();
        let err = |e| anyhow!("{}: cannot draw: {e:?}", path.display());
        let style = TextStyle::from(("sans-serif", font as f64).into_font()).color(&BLACK);
        for (k, (name, _)) in panels.iter().enumerate() {
            let (ox, oy) = origin(k);
            root.draw_text(name, &style, (ox as i32, (oy - title + font / 3) as i32))
                .map_err(err)?;
        }
        let decimals = if step >= 1.0 { 0 } else { 1 };
        for (v, y) in &ticks {
            root.draw_text(
                &format!("{v:.decimals$}"),
                &style,
                (
                    (bx + bar_w + font / 2) as i32,
                    (*y as i32) - font as i32 / 2,
                ),
            )
            .map_err(err)?;
        }
        root.draw_text("cm", &style, (bx as i32, (by0 - title + font / 3) as i32))
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    let img = image::RgbImage::from_raw(cw as u32, ch as u32, rgb).context("figure buffer")?;
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .with_context(|| format!("{}: cannot encode", path.display()))?;
    write_file_atomic(path, &png)?;
    Ok(())
}

fn runs(r: &Results) -> Vec<(&'static str, &PipelineResults, bool)> {
    let mut v = Vec::new();
    if let Some(p) = &r.paper {
        v.push(("paper pipeline", p, false));
    }
    if let Some(p) = &r.refined {
        v.push(("refined pipeline", p, false));
    }
    if let Some(p) = &r.paper_eq12_calibration {
        v.push(("paper pipeline, eq. 1–2 calibration", p, true));
    }
    v
}

/// `error_vs_distance.{png,svg}`: Table 2's relative error (%) against the true distance (cm),
/// published and ours.
pub fn error_vs_distance(dir: &Path, r: &Results) -> Result<()> {
    let mut series = vec![Series {
        name: "published (Xiao et al. 2023, Table 2)".into(),
        points: PAPER_TABLE2
            .iter()
            .map(|c| (c.true_cm, c.rel_err_pct))
            .collect(),
        color: RGBColor(0, 0, 0),
        dashed: true,
    }];
    for (k, (name, p, dashed)) in runs(r).into_iter().enumerate() {
        series.push(Series {
            name: name.into(),
            points: p
                .card
                .iter()
                .map(|c| (100.0 * c.true_m, 100.0 * c.rel_err))
                .collect(),
            color: PALETTE[k],
            dashed,
        });
    }
    write_chart(
        dir,
        "error_vs_distance",
        &Chart {
            title: "Card scene: relative error of the ROI mean".into(),
            x_label: "true distance (cm)".into(),
            y_label: "relative error (%)".into(),
            series,
        },
    )
}

/// `wallpaper_profile.{png,svg}`: depth along the wallpaper profile (cm) against the image
/// column: ground truth and each pipeline.
pub fn wallpaper_profile(dir: &Path, r: &Results) -> Result<()> {
    let mut series = Vec::new();
    let all = runs(r);
    if let Some(w) = all.iter().find_map(|(_, p, _)| p.wallpaper.as_ref()) {
        series.push(Series {
            name: "ground truth".into(),
            points: w
                .profile
                .iter()
                .map(|c| (c.x as f64, 100.0 * c.true_m))
                .collect(),
            color: RGBColor(0, 0, 0),
            dashed: false,
        });
    }
    for (k, (name, p, dashed)) in all.into_iter().enumerate() {
        if let Some(w) = &p.wallpaper {
            series.push(Series {
                name: name.into(),
                points: w
                    .profile
                    .iter()
                    .map(|c| (c.x as f64, 100.0 * c.estimate_m))
                    .collect(),
                color: PALETTE[k],
                dashed,
            });
        }
    }
    write_chart(
        dir,
        "wallpaper_profile",
        &Chart {
            title: "Wallpaper: depth along the profile (mean of its rows)".into(),
            x_label: "image column (px)".into(),
            y_label: "depth (cm)".into(),
            series,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_range_is_the_truth_clipped_to_the_sweep() {
        let truth = [0.1f32, 0.3, f32::INFINITY, 1.0];
        let (lo, hi) = depth_range(&truth, &[0.096, 0.2, 0.366]);
        assert!((lo - 0.1).abs() < 1e-7 && (hi - 0.366).abs() < 1e-12);
        let (lo, hi) = depth_range(&[0.12f32, 0.13], &[0.096, 0.366]);
        assert!((lo - 0.12).abs() < 1e-7 && (hi - 0.13).abs() < 1e-7);
    }

    #[test]
    fn tick_steps_give_a_handful_of_ticks() {
        for range in [4.0, 20.0, 27.0, 0.8] {
            let n = range / tick_step(range);
            assert!((2.0..=7.0).contains(&n), "{range}: {n}");
        }
    }
}
