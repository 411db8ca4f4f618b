//! Line charts written as PNG and SVG, with the bundled DejaVu Sans font for PNG text.

use super::{FONT_FAMILY, init_font};
use crate::files::{Image8, write_png, write_text};
use anyhow::{Context, Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One curve.
pub struct Series {
    /// Legend text.
    pub name: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: RGBColor,
    /// Dashed line.
    pub dashed: bool,
}

/// A chart: title, axis labels, curves.
pub struct Chart {
    /// Title.
    pub title: String,
    /// X-axis label, with unit.
    pub x_label: String,
    /// Y-axis label, with unit.
    pub y_label: String,
    /// Curves.
    pub series: Vec<Series>,
}

/// Palette for series.
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

fn bounds(chart: &Chart) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let pts = chart
        .series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        return (0.0..1.0, 0.0..1.0);
    }
    let pad = 0.05 * (y1 - y0).max(1e-12);
    (x0..x1.max(x0 + 1e-12), (y0 - pad)..(y1 + pad))
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, chart: &Chart) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e:?}");
    root.fill(&WHITE).map_err(err)?;
    let (xr, yr) = bounds(chart);
    let mut c = ChartBuilder::on(&root)
        .caption(&chart.title, (FONT_FAMILY, 22))
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(xr, yr)
        .map_err(err)?;
    c.configure_mesh()
        .x_desc(&chart.x_label)
        .y_desc(&chart.y_label)
        .label_style((FONT_FAMILY, 14))
        .draw()
        .map_err(err)?;
    for s in &chart.series {
        let color = s.color;
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        let style = color.stroke_width(2);
        let anno = if s.dashed {
            c.draw_series(DashedLineSeries::new(pts, 8, 5, style))
                .map_err(err)?
        } else {
            c.draw_series(LineSeries::new(pts, style)).map_err(err)?
        };
        anno.label(&s.name).legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
        });
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT_FAMILY, 14))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// Writes `<stem>.png` and `<stem>.svg` into `dir`, each through a temporary file and a rename.
pub fn write_chart(dir: &Path, stem: &str, chart: &Chart) -> Result<()> {
    init_font();
    let (w, h) = (900u32, 560u32);
    let png_path = dir.join(format!("{stem}.png"));
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    draw(
        BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area(),
        chart,
    )
    .with_context(|| format!("{}: cannot draw the plot", png_path.display()))?;
    write_png(
        &png_path,
        &Image8 {
            width: w as usize,
            height: h as usize,
            data: &rgb,
            layout: lcdepth_io::PixelLayout::Rgb,
        },
    )?;

    let svg_path = dir.join(format!("{stem}.svg"));
    let mut svg = String::new();
    draw(
        SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area(),
        chart,
    )
    .with_context(|| format!("{}: cannot draw the plot", svg_path.display()))?;
    write_text(&svg_path, &svg)?;
    Ok(())
}
