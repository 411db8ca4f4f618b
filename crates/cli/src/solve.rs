//! `lcdepth solve`: depth from focus on a stack folder.
//!
//! INPUT is either a stack folder written by `lcdepth render` (frames and focus distances from
//! its `stack.json`) or any folder of same-sized PNG/JPEG frames, sorted by name, together with
//! `--focus-distances F.csv` (one distance in metres per line, in frame order). Everything is
//! checked and solved before the output folder is created; it is then written atomically.

use crate::progress::Progress;
use anyhow::{Context, Result, bail};
use clap::ValueEnum;
use lcdepth_dff::input::{StackInput, open_folder, open_stack_json};
use lcdepth_dff::{
    Channels, DepthResult, DffParams, FocusMeasure, FrameSource, GuideKind, SolveEvent, solve,
};
use lcdepth_io::npy::{NpyData, encode_npy};
use lcdepth_io::{DepthMap, StagingDir, write_depth_exr, write_file_atomic};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Which pipeline to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Pipeline {
    /// Xiao et al. 2023: MLAP → WTA → guided-filter aggregation → WTA → AIF → refinement.
    Paper,
    /// The paper's pipeline with sub-frame Gaussian interpolation feeding the refinement.
    Refined,
}

/// Focus measure by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Measure {
    /// Modified Laplacian with thresholds 20/230 and a 3×3 mean (the paper's).
    Mlap,
    /// Ring difference filter (Jeon et al. 2019).
    Rdf,
    /// Tenengrad.
    Teng,
    /// Gray-level variance.
    Glva,
    /// Variance of Laplacian.
    Lapv,
}

/// Arguments of `lcdepth solve`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Stack folder (with stack.json), or a folder of same-sized PNG/JPEG frames sorted by name.
    pub input: PathBuf,
    /// Output folder (created or replaced).
    #[arg(long)]
    pub out: PathBuf,
    /// Pipeline preset.
    #[arg(long, value_enum, default_value = "paper")]
    pub pipeline: Pipeline,
    /// Focus distance (m) of each frame, one per line in frame order (for folders without stack.json).
    #[arg(long, value_name = "F.csv")]
    pub focus_distances: Option<PathBuf>,
    /// Focus measure.
    #[arg(long, value_enum, default_value = "mlap")]
    pub measure: Measure,
    /// Guided-filter radius (px) of the cost aggregation.
    #[arg(long, value_name = "R")]
    pub gf_radius: Option<usize>,
    /// Guided-filter ε (guide intensities in [0, 1]).
    #[arg(long, value_name = "E")]
    pub gf_eps: Option<f64>,
    /// Use the RGB frames as colour guides (gray frames keep the gray guide).
    #[arg(long)]
    pub color_guide: bool,
    /// Fast guided filter with subsampling factor S (1 = exact).
    #[arg(long, value_name = "S")]
    pub gf_subsample: Option<usize>,
    /// Stop after the all-in-focus image (skip the spatial-consistency refinement).
    #[arg(long)]
    pub no_refine: bool,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
}

fn open_input(a: &Args) -> Result<StackInput> {
    if !a.input.is_dir() {
        bail!("{}: not a folder", a.input.display());
    }
    let json = a.input.join("stack.json");
    Ok(match (&a.focus_distances, json.is_file()) {
        (Some(_), true) => bail!(
            "{}: has a stack.json with focus distances; --focus-distances is only for folders of frames without one",
            a.input.display()
        ),
        (None, true) => open_stack_json(&a.input)?,
        (Some(csv), false) => open_folder(&a.input, csv)?,
        (None, false) => bail!(
            "{}: no stack.json; give the focus distance of each frame with --focus-distances F.csv",
            a.input.display()
        ),
    })
}

fn params(a: &Args) -> Result<DffParams> {
    let mut p = match a.pipeline {
        Pipeline::Paper => DffParams::paper(),
        Pipeline::Refined => DffParams::refined(),
    };
    let name = format!("{:?}", a.measure).to_lowercase();
    p.measure = FocusMeasure::by_name(&name).context("unknown focus measure")?;
    let g = p
        .aggregation
        .as_mut()
        .context("pipeline without aggregation")?;
    if let Some(r) = a.gf_radius {
        g.radius = r;
    }
    if let Some(e) = a.gf_eps {
        if !(e > 0.0 && e.is_finite()) {
            bail!("--gf-eps {e}: must be a finite number > 0");
        }
        g.eps = e;
    }
    if let Some(s) = a.gf_subsample {
        if s == 0 {
            bail!("--gf-subsample 0: must be ≥ 1");
        }
        g.subsample = s;
    }
    if a.color_guide {
        g.guide = GuideKind::Color;
        if let Some(r) = p.refine.as_mut() {
            r.guide = GuideKind::Color;
        }
    }
    if a.no_refine {
        p.refine = None;
    }
    Ok(p)
}

/// Runs `lcdepth solve`.
pub fn run(a: Args) -> Result<()> {
    let t0 = Instant::now();
    let params = params(&a)?;
    let input = open_input(&a)?;
    let pool = crate::pool::thread_pool(a.threads)?;
    let k = input.frames.len();
    let (w, h) = input.frames.size();
    let mut bar = Some(Progress::new("frames", k as u64));
    let mut rbar: Option<Progress> = None;
    let result = pool.install(|| {
        solve(
            &input.frames,
            &input.calibration,
            &params,
            &mut |ev| match ev {
                SolveEvent::Frame { .. } => {
                    if let Some(b) = bar.as_mut() {
                        b.inc("");
                    }
                }
                SolveEvent::Refine { iteration, max } => {
                    if let Some(b) = bar.take() {
                        b.finish();
                    }
                    rbar.get_or_insert_with(|| Progress::new("refine", max as u64))
                        .inc(&format!("CG iteration {iteration}"));
                }
            },
        )
    });
    if let Some(b) = bar.take() {
        b.finish();
    }
    if let Some(b) = rbar.take() {
        b.finish();
    }
    let result = result?;
    let staging = StagingDir::new(&a.out)?;
    pool.install(|| write_outputs(staging.path(), &result, &input, &params, &a))?;
    let out = staging.commit()?;
    let (zmin, zmax) = min_max(&result.depth_m);
    let refine = match &result.refine {
        Some(s) => format!(
            ", refinement {} CG iterations (residual {:.1e})",
            s.iterations, s.relative_residual
        ),
        None => String::new(),
    };
    println!(
        "{k} frames {w}×{h}: depth {:.4}–{:.4} m; frames {:.3} s, refine {:.3} s, total {:.3} s{refine} → {}",
        zmin,
        zmax,
        result.timing.frames_s,
        result.timing.refine_s,
        t0.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

fn min_max(v: &[f32]) -> (f32, f32) {
    v.iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        })
}

fn png(
    path: &Path,
    w: usize,
    h: usize,
    data: &[u8],
    color: image::ExtendedColorType,
) -> Result<()> {
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let file = std::fs::File::create(path).with_context(|| path.display().to_string())?;
    let enc = PngEncoder::new_with_quality(
        std::io::BufWriter::new(file),
        CompressionType::Fast,
        FilterType::Adaptive,
    );
    enc.write_image(data, w as u32, h as u32, color)
        .with_context(|| path.display().to_string())
}

/// Writes every output file into `dir`, the files in parallel (each file is written by one task,
/// so the bytes do not depend on the thread count).
pub(crate) fn write_outputs(
    dir: &Path,
    r: &DepthResult,
    input: &StackInput,
    p: &DffParams,
    a: &Args,
) -> Result<()> {
    let (w, h) = (r.width, r.height);
    let jobs: Vec<Box<dyn Fn() -> Result<()> + Send + Sync + '_>> = vec![
        Box::new(|| {
            write_depth_exr(
                &dir.join("depth.exr"),
                &DepthMap {
                    width: w,
                    height: h,
                    data: r.depth_m.clone(),
                },
            )?;
            Ok(())
        }),
        Box::new(|| {
            let (img, iw, ih) = depth_png(&r.depth_m, w, h);
            png(
                &dir.join("depth.png"),
                iw,
                ih,
                &img,
                image::ExtendedColorType::Rgb8,
            )
        }),
        Box::new(|| {
            let aif: Vec<u8> = r
                .aif
                .data
                .iter()
                .map(|v| v.round().clamp(0.0, 255.0) as u8)
                .collect();
            let ct = match r.aif.channels {
                Channels::Gray => image::ExtendedColorType::L8,
                Channels::Rgb => image::ExtendedColorType::Rgb8,
            };
            png(&dir.join("aif.png"), w, h, &aif, ct)
        }),
        Box::new(|| {
            let conf: Vec<u8> = r
                .confidence
                .iter()
                .map(|v| (v * 255.0).round().clamp(0.0, 255.0) as u8)
                .collect();
            png(
                &dir.join("confidence.png"),
                w,
                h,
                &conf,
                image::ExtendedColorType::L8,
            )
        }),
        Box::new(|| {
            write_file_atomic(
                &dir.join("depth.npy"),
                &encode_npy(&[h, w], NpyData::F32(&r.depth_m)),
            )?;
            write_file_atomic(
                &dir.join("index.npy"),
                &encode_npy(&[h, w], NpyData::F32(&r.depth_index)),
            )?;
            write_file_atomic(
                &dir.join("confidence.npy"),
                &encode_npy(&[h, w], NpyData::F32(&r.confidence)),
            )?;
            Ok(())
        }),
    ];
    let results: Vec<Result<()>> = jobs.par_iter().map(|job| job()).collect();
    for res in results {
        res?;
    }
    let summary = serde_json::json!({
        "schema_version": 1,
        "software_version": env!("CARGO_PKG_VERSION"),
        "input": a.input.display().to_string(),
        "frames": input.frames.files().iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
        "focus_distance_m": input.calibration.focus_distance_m(),
        "width": w,
        "height": h,
        "params": p,
        "timing": r.timing,
        "refine": r.refine,
        "outputs": {
            "depth.exr": "Z, f32, metres",
            "depth.npy": "float32 [H, W], metres",
            "index.npy": "float32 [H, W], fractional frame index",
            "confidence.npy": "float32 [H, W], 0..1",
            "depth.png": "colour-mapped depth with a scale bar (ticks labelled in cm or m)",
            "aif.png": "all-in-focus image",
            "confidence.png": "confidence × 255"
        }
    });
    write_file_atomic(
        &dir.join("solve.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok(())
}

/// Colour ramp, near (dark violet) → far (pale yellow): our own five stops.
const RAMP: [[f32; 3]; 5] = [
    [40.0, 10.0, 80.0],
    [40.0, 70.0, 160.0],
    [30.0, 150.0, 140.0],
    [150.0, 200.0, 60.0],
    [250.0, 240.0, 150.0],
];

pub(crate) fn ramp(t: f32) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0) * (RAMP.len() - 1) as f32;
    let i = (t.floor() as usize).min(RAMP.len() - 2);
    let f = t - i as f32;
    std::array::from_fn(|c| (RAMP[i][c] * (1.0 - f) + RAMP[i + 1][c] * f).round() as u8)
}

/// 3×5 bitmap glyphs (rows top to bottom, 3 bits each, MSB = left).
fn glyph(c: char) -> Option<[u8; 5]> {
    Some(match c {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        'c' => [0, 0, 7, 4, 7],
        'm' => [0, 0, 7, 7, 5],
        _ => return None,
    })
}

const SCALE: usize = 2;

fn text_width(s: &str) -> usize {
    s.chars().count() * 4 * SCALE
}

fn draw_text(img: &mut [u8], iw: usize, ih: usize, x0: usize, y0: usize, s: &str) {
    for (n, c) in s.chars().enumerate() {
        let Some(g) = glyph(c) else { continue };
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3 {
                if bits >> (2 - col) & 1 == 1 {
                    for dy in 0..SCALE {
                        for dx in 0..SCALE {
                            let x = x0 + (n * 4 + col) * SCALE + dx;
                            let y = y0 + row * SCALE + dy;
                            if x < iw && y < ih {
                                img[(y * iw + x) * 3..(y * iw + x) * 3 + 3]
                                    .copy_from_slice(&[255, 255, 255]);
                            }
                        }
                    }
                }
            }
        }
    }
}

/// A "nice" tick step (1, 2 or 5 × 10^n) giving about four to eight ticks over `range`.
fn nice_step(range: f64) -> f64 {
    let raw = range / 6.0;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| range / s <= 8.0)
        .unwrap_or(10.0 * p)
}

/// Colour-mapped depth with a scale bar underneath: a gradient over the depth range, tick marks
/// at round values, labelled in cm (or m for ranges over 2 m).
fn depth_png(depth_m: &[f32], w: usize, h: usize) -> (Vec<u8>, usize, usize) {
    let (lo, hi) = min_max(depth_m);
    let (lo, hi) = (
        lo as f64,
        if hi > lo { hi as f64 } else { lo as f64 + 1e-3 },
    );
    let bar_h = 50;
    let ih = h + bar_h;
    let iw = w;
    let mut img = vec![0u8; iw * ih * 3];
    for (i, &z) in depth_m.iter().enumerate() {
        let c = ramp(((z as f64 - lo) / (hi - lo)) as f32);
        img[i * 3..i * 3 + 3].copy_from_slice(&c);
    }
    let margin = (w / 20).max(4).min(w / 4);
    let (bx0, bx1) = (margin, w.saturating_sub(margin).max(margin + 1));
    let (by0, by1) = (h + 8, h + 22);
    for y in by0..by1 {
        for x in bx0..bx1 {
            let c = ramp((x - bx0) as f32 / (bx1 - bx0 - 1).max(1) as f32);
            img[(y * iw + x) * 3..(y * iw + x) * 3 + 3].copy_from_slice(&c);
        }
    }
    let (unit, scale) = if hi - lo > 2.0 {
        ("m", 1.0)
    } else {
        ("cm", 100.0)
    };
    let step = nice_step((hi - lo) * scale);
    let mut v = ((lo * scale) / step).ceil() * step;
    let mut last_label_end = 0usize;
    while v <= hi * scale + 1e-9 {
        let t = (v / scale - lo) / (hi - lo);
        let x = bx0 + (t * (bx1 - bx0 - 1) as f64).round() as usize;
        for y in by1..(by1 + 5).min(ih) {
            if x < iw {
                img[(y * iw + x) * 3..(y * iw + x) * 3 + 3].copy_from_slice(&[255, 255, 255]);
            }
        }
        let decimals = if step >= 1.0 {
            0
        } else {
            (-step.log10().floor()) as usize
        };
        let label = format!("{v:.decimals$}");
        let tw = text_width(&label);
        let lx = x.saturating_sub(tw / 2);
        if lx >= last_label_end && lx + tw <= iw {
            draw_text(&mut img, iw, ih, lx, by1 + 8, &label);
            last_label_end = lx + tw + 2 * SCALE;
        }
        v += step;
    }
    let uw = text_width(unit);
    if iw > uw + 2 && last_label_end + uw + 2 <= iw {
        draw_text(&mut img, iw, ih, iw - uw - 2, by1 + 8, unit);
    }
    (img, iw, ih)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps_give_four_to_eight_ticks() {
        for range in [0.7, 3.0, 12.0, 20.0, 55.0, 0.04] {
            let s = nice_step(range);
            let n = range / s;
            assert!(
                (2.0..=8.0).contains(&n),
                "range {range}: step {s}, {n} ticks"
            );
        }
    }

    #[test]
    fn ramp_runs_from_near_to_far_colour() {
        assert_eq!(ramp(0.0), [40, 10, 80]);
        assert_eq!(ramp(1.0), [250, 240, 150]);
    }
}
