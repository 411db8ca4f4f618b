//! `lcdepth solve`: depth from focus on a stack folder.
//!
//! INPUT is either a stack folder written by `lcdepth render` (frames and focus distances from
//! its `stack.json`) or any folder of same-sized PNG/JPEG frames, sorted by name, together with
//! `--focus-distances F.csv` (one distance in metres per line, in frame order) or
//! `--camera camera.toml` (every frame's and row's focus distance from the configuration's
//! transient, capture timing and calibration). A folder of frames with neither is solved for
//! the relative depth: the sub-frame index map, the all-in-focus image and the confidence, no
//! depth map. Everything is checked and solved before the output folder is created; it is
//! then written atomically.

use crate::args::{OutArgs, ThreadArgs};
use crate::progress::Progress;
use crate::solution::{OutputSet, Solution, write_solution};
use anyhow::{Context, Result, bail};
use lcdepth_dff::input::{
    ImageFolder, StackInput, open_folder, open_folder_relative, open_stack_json,
};
use lcdepth_dff::{
    DepthResult, DffParams, FocusCalibration, FocusMeasure, FrameSource, GuideKind, InnerWindow,
    MedianParams, NearSideGuard, Pipeline, Products, Register, ScaleRegistered, SolveEvent,
    solve_for,
};
use lcdepth_io::StagingDir;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `lcdepth solve`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Stack folder (with stack.json), or a folder of same-sized PNG/JPEG frames sorted by name.
    pub input: PathBuf,
    #[command(flatten)]
    pub out: OutArgs,
    /// Pipeline preset.
    #[arg(long, value_enum, default_value_t = Pipeline::Paper)]
    pub pipeline: Pipeline,
    /// Focus distance (m) of each frame, one per line in frame order (for folders without stack.json).
    #[arg(long, value_name = "F.csv")]
    pub focus_distances: Option<PathBuf>,
    /// Camera configuration (TOML, docs/optics.md) of the capture: every frame's and, with a
    /// rolling shutter, every row's focus distance from its transient, capture timing and
    /// [calibration] (instead of stack.json's or --focus-distances).
    #[arg(long, value_name = "camera.toml", conflicts_with = "focus_distances")]
    pub camera: Option<PathBuf>,
    /// Focus measure (with its default parameters); default: the pipeline's own (`paper`: mlap,
    /// `refined`: its benchmark-chosen measure and window).
    #[arg(long, value_enum)]
    pub measure: Option<FocusMeasure>,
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
    /// Inner windows of the aggregation as RADIUS:WEIGHT[,RADIUS:WEIGHT…] (px, weights in
    /// [0, 1] summing to ≤ 1): FM_c = (1 − Σw)·GF_r + Σ w·GF_ρ, a centre-weighted kernel
    /// (`refined`: 5:0.3,10:0.15); `off` for the aggregation's window alone.
    #[arg(long, value_name = "R:W[,R:W…]|off", value_parser = parse_inner)]
    pub gf_inner: Option<InnerList>,
    /// Joint weighted median filter of the depth as RADIUS:SIGMA (px, 8-bit units of the AIF):
    /// each pixel takes the confidence- and colour-weighted median of its window (`refined`:
    /// 10:10); keeps the pipeline's guard (`--median-guard`); `off` for none.
    #[arg(long, value_name = "R:S|off", value_parser = parse_median)]
    pub median: Option<OrOff<MedianParams>>,
    /// The median filter's foreground-fattening guard as RADIUS:JUMP:WEIGHT (px, frames, in
    /// [0, 1]): pixels with a pixel farther by more than JUMP frames within RADIUS have their
    /// weight in the median multiplied by WEIGHT (`refined`: 8:4:0.15); `off` for none. Needs
    /// a median filter; off without focus distances.
    #[arg(long, value_name = "R:J:W|off", value_parser = parse_guard)]
    pub median_guard: Option<OrOff<NearSideGuard>>,
    /// Stop after the all-in-focus image (skip the spatial-consistency refinement and the
    /// median filter).
    #[arg(long)]
    pub no_refine: bool,
    /// Register the frames before the focus measure: `scale` resamples every frame to the
    /// first frame's image scale (stack.json's `image_scale_mm_per_rad`, or estimated from
    /// the frames by a scale-only alignment when the folder records none).
    #[arg(long, value_enum, default_value_t = Register::None)]
    pub register: Register,
    /// The output files to write, as a comma-separated list of their names (default: all of
    /// them; `solve.json` is always written): depth.exr, depth.npy, index.npy,
    /// confidence.npy, depth.png, aif.png, confidence.png. Without the confidence files (and
    /// with --no-refine) the solver computes no confidence: less work per frame.
    #[arg(long, value_name = "FILE[,FILE…]", value_parser = OutputSet::parse)]
    pub outputs: Option<OutputSet>,
    #[command(flatten)]
    pub threads: ThreadArgs,
}

fn open_input(a: &Args) -> Result<StackInput> {
    if !a.input.is_dir() {
        bail!("{}: not a folder", a.input.display());
    }
    let json = a.input.join("stack.json").is_file();
    if let Some(cam) = &a.camera {
        let frames = if json {
            open_stack_json(&a.input)?.frames
        } else {
            ImageFolder::from_dir(&a.input)?
        };
        let calibration = camera_calibration(cam, &frames)?;
        return Ok(StackInput {
            frames,
            calibration,
        });
    }
    Ok(match (&a.focus_distances, json) {
        (Some(_), true) => bail!(
            "{}: has a stack.json with focus distances; --focus-distances is only for folders of frames without one",
            a.input.display()
        ),
        (None, true) => open_stack_json(&a.input)?,
        (Some(csv), false) => open_folder(&a.input, csv)?,
        (None, false) => {
            eprintln!(
                "{}: no stack.json, --focus-distances or --camera: depth is relative (the sub-frame index map index.npy, the all-in-focus image and the confidence; no depth map)",
                a.input.display()
            );
            open_folder_relative(&a.input)?
        }
    })
}

/// The focus distances the camera configuration `path` claims for `frames` (its calibration
/// on its transient and capture timing), checked against the frames' count and rows.
fn camera_calibration(path: &std::path::Path, frames: &ImageFolder) -> Result<FocusCalibration> {
    let (cfg, dir) = lcdepth_render::io::load_camera_config(Some(path))?;
    let what = path.display().to_string();
    // Seed 0 for the calibration-curve noise: a captured stack has no render seed (a
    // simulated one drew its claim's noise with its own; set curve_noise_dpt = 0 here).
    let claim = lcdepth_render::io::claimed_focus(&cfg, &dir, 0).with_context(|| what.clone())?;
    let (k, (_, h)) = (frames.len(), frames.size());
    Ok(lcdepth_eval::claim::claim_calibration(
        &cfg, claim, k, h, &what,
    )?)
}

/// The value of `--gf-inner` (empty: `off`).
#[derive(Debug, Clone)]
pub struct InnerList(pub Vec<InnerWindow>);

fn parse_inner(v: &str) -> std::result::Result<InnerList, String> {
    InnerWindow::parse_list(v).map(InnerList)
}

/// The value of a flag that takes a setting or `off` (`None`).
#[derive(Debug, Clone, Copy)]
pub struct OrOff<T>(pub Option<T>);

fn parse_median(v: &str) -> std::result::Result<OrOff<MedianParams>, String> {
    MedianParams::parse(v).map(OrOff)
}

fn parse_guard(v: &str) -> std::result::Result<OrOff<NearSideGuard>, String> {
    NearSideGuard::parse(v).map(OrOff)
}

fn params(a: &Args) -> Result<DffParams> {
    let mut p = a.pipeline.params();
    if let Some(m) = a.measure {
        p.measure = m;
    }
    if let Some(InnerList(w)) = &a.gf_inner {
        p.inner_windows = w.clone();
    }
    if let Some(OrOff(m)) = a.median {
        p.set_median(m);
    }
    if let Some(OrOff(g)) = a.median_guard
        && p.set_median_guard(g).is_err()
    {
        bail!("--median-guard needs a median filter (--median RADIUS:SIGMA)");
    }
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
        p.median = None;
    }
    Ok(p)
}

/// Runs `lcdepth solve`.
pub fn run(a: Args) -> Result<()> {
    let t0 = Instant::now();
    let out = a.out.required()?;
    let params = params(&a)?;
    let outputs = a.outputs.clone().unwrap_or_else(OutputSet::all);
    let input = open_input(&a)?;
    if input.calibration.is_relative() && a.outputs.is_some() {
        let depth = outputs.depth_files();
        if !depth.is_empty() {
            bail!(
                "--outputs {}: depth is relative (no focus distances), so there is no depth map; a relative solve writes index.npy, aif.png, confidence.npy and confidence.png",
                depth.join(",")
            );
        }
    }
    let products = outputs.products();
    let pool = a.threads.pool()?;
    let k = input.frames.len();
    let (w, h) = input.frames.size();
    let result = pool.install(|| -> Result<DepthResult> {
        match a.register {
            Register::None => {
                solve_with_progress(&input.frames, &input.calibration, &params, products)
            }
            Register::Scale => {
                let source = scale_registered(&a, &input)?;
                solve_with_progress(&source, &input.calibration, &params, products)
            }
        }
    })?;
    let staging = StagingDir::new(out)?;
    let solution = Solution {
        input: &a.input,
        frames: input.frames.files(),
        calibration: &input.calibration,
        params: &params,
        result: &result,
        outputs: &outputs,
    };
    pool.install(|| write_solution(staging.path(), &solution))?;
    let out = staging.commit()?;
    let (zmin, zmax) = if input.calibration.is_relative() {
        let (a, b) = min_max(&result.depth_index);
        eprintln!("depth is relative: frame index {a:.2}–{b:.2}, no depth map written");
        (a, b)
    } else {
        min_max(&result.depth_m)
    };
    let unit = if input.calibration.is_relative() {
        "frame index"
    } else {
        "depth"
    };
    let refine = match &result.refine {
        Some(s) => format!(
            ", refinement {} CG iterations (residual {:.1e})",
            s.iterations, s.relative_residual
        ),
        None => String::new(),
    };
    println!(
        "{k} frames {w}×{h}: {unit} {:.4}–{:.4}{}; frames {:.3} s, refine {:.3} s, total {:.3} s{refine} → {}",
        zmin,
        zmax,
        if input.calibration.is_relative() {
            ""
        } else {
            " m"
        },
        result.timing.frames_s,
        result.timing.refine_s,
        t0.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

/// The frames of `input` resampled to frame 0's image scale: the scales recorded in the
/// folder's stack.json, else estimated from the frames.
fn scale_registered<'a>(a: &Args, input: &'a StackInput) -> Result<ScaleRegistered<'a>> {
    use lcdepth_dff::register::{estimate_ratios, ratios_from_scales, read_image_scales};
    let recorded = if a.input.join("stack.json").is_file() {
        read_image_scales(&a.input)?
    } else {
        None
    };
    let (ratios, how) = match recorded {
        Some(s) => (ratios_from_scales(&s), "recorded"),
        None => (estimate_ratios(&input.frames)?, "estimated"),
    };
    let (lo, hi) = min_max(&ratios.iter().map(|&r| r as f32).collect::<Vec<_>>());
    eprintln!("--register scale: {how} image scales, {lo:.5}–{hi:.5} × frame 0's");
    Ok(ScaleRegistered::new(&input.frames, ratios)?)
}

/// Solves `frames` with `params` for `products` in the current pool, with a progress bar over
/// the frames and one over the refinement's iterations.
fn solve_with_progress(
    frames: &dyn FrameSource,
    calibration: &FocusCalibration,
    params: &DffParams,
    products: Products,
) -> Result<DepthResult> {
    let mut bar = Some(Progress::new("frames", frames.len() as u64));
    let mut rbar: Option<Progress> = None;
    let result = solve_for(frames, calibration, params, products, &mut |ev| match ev {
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
    });
    if let Some(b) = bar.take() {
        b.finish();
    }
    if let Some(b) = rbar.take() {
        b.finish();
    }
    Ok(result?)
}

fn min_max(v: &[f32]) -> (f32, f32) {
    v.iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        })
}
