//! Every file format the CLI itself writes (PNG, SVG, NPY, EXR, JSON, text) or reads (CSV), one
//! function each. Each file is written through a temporary name and a rename, so a file is
//! either complete or absent.

use anyhow::{Context, Result};
use lcdepth_dff::npy::{NpyData, encode_npy};
use lcdepth_render::io::{DepthMap, write_file_atomic};
use std::path::Path;

/// An 8-bit image in memory: `width × height` pixels, row-major, channels interleaved.
pub struct Image8<'a> {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// `width · height · channels` samples.
    pub data: &'a [u8],
    /// Gray (`L8`) or RGB (`Rgb8`).
    pub color: image::ExtendedColorType,
}

/// Writes `img` as a PNG (fast compression, adaptive filter) to `path`.
pub fn write_png(path: &Path, img: &Image8<'_>) -> Result<()> {
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let mut bytes = Vec::new();
    PngEncoder::new_with_quality(&mut bytes, CompressionType::Fast, FilterType::Adaptive)
        .write_image(img.data, img.width as u32, img.height as u32, img.color)
        .with_context(|| format!("{}: cannot encode", path.display()))?;
    Ok(write_file_atomic(path, &bytes)?)
}

/// Writes a float32 array of `shape` (C order) as NumPy `.npy` to `path`.
pub fn write_npy_f32(path: &Path, shape: &[usize], data: &[f32]) -> Result<()> {
    Ok(write_file_atomic(
        path,
        &encode_npy(shape, NpyData::F32(data)),
    )?)
}

/// Writes a depth map (m) as the single-channel `Z` OpenEXR file of docs/stack-format.md.
pub fn write_depth_exr(path: &Path, depth: &DepthMap) -> Result<()> {
    Ok(lcdepth_render::io::write_depth_exr(path, depth)?)
}

/// Writes `value` as pretty-printed JSON (no trailing newline) to `path`.
pub fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    write_text(path, &serde_json::to_string_pretty(value)?)
}

/// Writes `text` (markdown, SVG, JSON made elsewhere) to `path`.
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    Ok(write_file_atomic(path, text.as_bytes())?)
}

/// A comma-separated table: its header and the rows with as many cells.
pub struct Csv {
    /// Column names.
    pub header: Vec<String>,
    /// Rows, each with `header.len()` cells; shorter or longer lines are dropped.
    pub rows: Vec<Vec<String>>,
}

/// Reads a CSV file without quoting (as `lcdepth sweep` writes it).
pub fn read_csv(path: &Path) -> Result<Csv> {
    let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .with_context(|| format!("{}: empty", path.display()))?
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_owned).collect::<Vec<_>>())
        .filter(|r| r.len() == header.len())
        .collect();
    Ok(Csv { header, rows })
}
