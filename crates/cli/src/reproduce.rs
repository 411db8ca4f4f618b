//! `lcdepth reproduce`: the paper's experiment end to end. Renders both evaluation scenes with
//! the paper's camera, solves each stack with the paper's and the refined pipeline (and, as an
//! ablation, with the paper's eq. 1–2 frame calibration), evaluates Tables 2 and 3 and the
//! whole-map metrics, prints the tables beside the published numbers and writes everything into
//! `DIR/<date>-<host>/` (a new folder each run; written under a temporary name and renamed when
//! complete).

use crate::args::{FramesArgs, OutArgs, SamplingArgs, ThreadArgs};
use crate::figures;
use crate::files::write_text;
use crate::progress::Progress;
use crate::solution::{OutputSet, Solution, write_solution};
use anyhow::{Context, Result};
use lcdepth_dff::{DepthResult, SolveEvent};
use lcdepth_eval::EvalRegions;
use lcdepth_eval::capture_budget::{capture_markdown, run_capture_budget};
use lcdepth_eval::experiment::{
    Calibration, OpenStack, Pipeline, RunRecord, RunSpec, RunSpecExt, SceneName, render_scene,
};
use lcdepth_eval::report::{Results, markdown, result_name};
use lcdepth_eval::tolerance::ErrorSet;
use lcdepth_io::StagingDir;
use lcdepth_render::stack::StackEvent;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Samples per pixel of the full run.
pub const FULL_SPP: u32 = 16;
/// Samples per pixel of `--quick`.
pub const QUICK_SPP: u32 = 16;
/// Sensor binning of the full run: the paper's unbinned 640 × 480 sensor.
pub const BINNING: usize = 1;
/// Sensor binning of `--quick`: 2 × 2 (320 × 240 px of 4.4 µm, the same field of view).
pub const QUICK_BINNING: usize = 2;
/// Draws of the realistic-capture section of the full run (each set: 1 render of both scenes).
pub const BUDGET_TRIALS: usize = 1;
/// Sensor binning of the realistic-capture section: `--quick`'s, so that its 9 error sets
/// cost about one full-resolution run (each set alone and all together, at `--quick` cost).
pub const BUDGET_BINNING: usize = QUICK_BINNING;
/// Draws of the realistic-capture section with `--quick`.
pub const QUICK_BUDGET_TRIALS: usize = 1;
/// Parent folder of the run folders without `--out`.
pub const DEFAULT_OUT: &str = "runs";

/// Arguments of `lcdepth reproduce`.
#[derive(Debug, clap::Args)]
pub struct Args {
    // The parent of the run folder `<YYYY-MM-DD>-<host>` (default: DEFAULT_OUT).
    #[command(flatten)]
    pub out: OutArgs,
    /// Reduced run (about a minute): the sensor read out binned 2 × 2 (a quarter of the
    /// pixels, the same field of view), 16 samples per pixel.
    #[arg(long)]
    pub quick: bool,
    // Samples per pixel (default: FULL_SPP, QUICK_SPP with --quick) and the seed of all
    // sampling and sensor noise.
    #[command(flatten)]
    pub sampling: SamplingArgs,
    // Frames during the switch (default 80, the paper's).
    #[command(flatten)]
    pub frames: FramesArgs,
    /// Sensor binning: 1 (default) is the paper's 640 × 480 sensor of 2.2 µm pixels; 2 reads
    /// it binned 2 × 2 (320 × 240 px of 4.4 µm, the same field of view). Default with
    /// --quick: 2.
    #[arg(long, value_name = "B")]
    pub binning: Option<usize>,
    #[command(flatten)]
    pub threads: ThreadArgs,
    /// Adaptive sampling of the frames: target Monte-Carlo standard error per pixel (DN),
    /// with --spp as the first batch and --max-spp as the limit.
    #[arg(long, value_name = "DN")]
    pub adaptive_dn: Option<f64>,
    /// Most samples per pixel of adaptive sampling (a power of two).
    #[arg(long, value_name = "N", default_value_t = 256)]
    pub max_spp: u32,
    /// Only these scenes (comma-separated: card, wallpaper).
    #[arg(long, value_name = "LIST", value_delimiter = ',', value_parser = scene_name)]
    pub scenes: Option<Vec<SceneName>>,
    /// Seeded draws of the "Under a realistic capture" section (every error source of
    /// docs/error-sources.md at its documented magnitude, and each source alone with the same
    /// draws), rendered with the sensor binned 2 × 2 as --quick; 0 disables it. Default 1;
    /// with --quick 1, of the all-sources set only.
    #[arg(long, value_name = "N")]
    pub budget_trials: Option<usize>,
}

/// A scene name of `--scenes`, surrounding spaces ignored.
fn scene_name(s: &str) -> Result<SceneName, String> {
    SceneName::by_name(s.trim()).ok_or_else(|| format!("unknown scene {s:?} (card, wallpaper)"))
}

impl Args {
    /// The error sets and draws of the realistic-capture section, and what the section says
    /// about them.
    fn budget(&self) -> (Vec<ErrorSet>, usize, &'static str) {
        let trials = self.budget_trials.unwrap_or(if self.quick {
            QUICK_BUDGET_TRIALS
        } else {
            BUDGET_TRIALS
        });
        if self.quick {
            (
                vec![ErrorSet::All],
                trials,
                " With --quick only the all-sources set is drawn; a full run also draws the ideal capture and each source alone.",
            )
        } else {
            (
                ErrorSet::ALL.to_vec(),
                trials,
                " These draws use the sensor binned 2 × 2 (320 × 240 px), as --quick.",
            )
        }
    }

    fn spec(&self) -> RunSpec {
        let spp = if self.quick { QUICK_SPP } else { FULL_SPP };
        let mut s = RunSpec::paper(spp);
        s.binning = self
            .binning
            .unwrap_or(if self.quick { QUICK_BINNING } else { BINNING });
        s.spp = self.sampling.spp_or(spp);
        if let Some(k) = self.frames.frames {
            s.frames = k;
        }
        s.seed = self.sampling.seed;
        if let Some(dn) = self.adaptive_dn {
            s.adaptive = Some(lcdepth_render::stack::AdaptiveTarget {
                min_spp: s.spp,
                max_spp: self.max_spp,
                target_dn: dn,
            });
        }
        s
    }
}

/// Days since 1970-01-01 → (year, month, day) in the proleptic Gregorian calendar.
fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

/// (YYYY-MM-DD, YYYY-MM-DDTHH:MM:SSZ) of now, UTC.
fn now_utc() -> (String, String) {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (y, m, d) = civil_from_days(secs.div_euclid(86_400));
    let s = secs.rem_euclid(86_400);
    let date = format!("{y:04}-{m:02}-{d:02}");
    let stamp = format!("{date}T{:02}:{:02}:{:02}Z", s / 3600, s / 60 % 60, s % 60);
    (date, stamp)
}

/// The host name, reduced to characters safe in a folder name.
fn host_name() -> String {
    lcdepth_io::fs::safe_host_name(&['-', '_', '.'])
}

/// `parent/<date>-<host>`, or with the first free suffix -2, -3, ….
fn run_folder(parent: &Path, date: &str, host: &str) -> PathBuf {
    let base = format!("{date}-{host}");
    let mut p = parent.join(&base);
    let mut n = 2;
    while p.exists() {
        p = parent.join(format!("{base}-{n}"));
        n += 1;
    }
    p
}

/// Where a run writes and how it renders: shared by its scenes.
struct RunContext<'a> {
    /// The run folder (staging).
    root: &'a Path,
    /// The generated scenes.
    scene_dir: &'a Path,
    spec: &'a RunSpec,
    pool: &'a rayon::ThreadPool,
}

/// What one scene produced: its stack and the depth maps of every (pipeline, calibration).
struct SceneOutcome {
    scene: SceneName,
    regions: EvalRegions,
    stack: OpenStack,
    depth: Vec<(Pipeline, Calibration, Vec<f32>)>,
    aif: lcdepth_dff::Frame,
}

/// Runs `lcdepth reproduce`.
pub fn run(a: Args) -> Result<()> {
    let t0 = Instant::now();
    let spec = a.spec();
    let cfg = spec.camera_config()?;
    let pool = a.threads.pool()?;
    let (date, stamp) = now_utc();
    let host = host_name();
    let target = run_folder(&a.out.or(DEFAULT_OUT), &date, &host);
    let staging = StagingDir::new(&target)?;
    let root = staging.path().to_owned();
    eprintln!(
        "reproduce: {}×{} px of {} µm, {} frames, {} spp, {} threads → {}",
        cfg.sensor.width_px,
        cfg.sensor.height_px,
        cfg.sensor.pixel_pitch_um,
        spec.frames,
        spec.spp,
        pool.current_num_threads(),
        target.display()
    );
    let scene_dir = root.join("scenes");
    lcdepth_eval::scenes::write_all_scenes(&scene_dir)?;
    let ctx = RunContext {
        root: &root,
        scene_dir: &scene_dir,
        spec: &spec,
        pool: &pool,
    };
    let mut stage_s: Vec<(String, f64)> = Vec::new();
    let mut results = Results::default();
    let mut outcomes = Vec::new();
    for &scene in a.scenes.as_deref().unwrap_or(&SceneName::ALL) {
        outcomes.push(run_scene(&ctx, scene, &mut results, &mut stage_s)?);
    }
    let (sets, trials, note) = a.budget();
    if trials > 0 {
        let t = Instant::now();
        results.realistic_capture = Some(realistic_capture(&ctx, &sets, trials)?);
        stage_s.push(("realistic capture".into(), t.elapsed().as_secs_f64()));
    }
    let t = Instant::now();
    write_figures(&root.join("figures"), &outcomes, &results)?;
    stage_s.push(("figures".into(), t.elapsed().as_secs_f64()));
    let command = std::iter::once("lcdepth".to_string())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ");
    results.run = Some(RunRecord {
        command,
        started_utc: stamp,
        host,
        threads: pool.current_num_threads(),
        software_version: env!("CARGO_PKG_VERSION").into(),
        spec,
        width_px: cfg.sensor.width_px,
        height_px: cfg.sensor.height_px,
        pixel_pitch_um: cfg.sensor.pixel_pitch_um,
        stage_s: stage_s.clone(),
        total_s: t0.elapsed().as_secs_f64(),
    });
    let mut tables = markdown(&results);
    if let Some(b) = &results.realistic_capture {
        let ideal = results.get(Pipeline::Paper, Calibration::Exact);
        tables.push('\n');
        tables.push_str(&capture_markdown(b, ideal, note));
    }
    write_text(&root.join("results.json"), &results.to_json_string())?;
    write_text(
        &root.join("results.md"),
        &report_markdown(&results, &tables),
    )?;
    drop(outcomes);
    let out = staging.commit()?;
    println!("{tables}");
    println!(
        "total {:.1} s ({}) → {}",
        t0.elapsed().as_secs_f64(),
        stage_s
            .iter()
            .map(|(k, v)| format!("{k} {v:.1} s"))
            .collect::<Vec<_>>()
            .join(", "),
        out.display()
    );
    Ok(())
}

/// Renders `scene`, solves its stack with every pipeline under both calibrations, writes each
/// solution and evaluates it into `results`; appends the stages' wall-clock times.
fn run_scene(
    ctx: &RunContext<'_>,
    scene: SceneName,
    results: &mut Results,
    stage_s: &mut Vec<(String, f64)>,
) -> Result<SceneOutcome> {
    let name = scene.name();
    let regions = scene.regions(ctx.scene_dir)?;
    let stack_dir = ctx.root.join("stacks").join(name);
    let t = Instant::now();
    render_with_progress(ctx, scene, &stack_dir)?;
    stage_s.push((format!("render {name}"), t.elapsed().as_secs_f64()));
    let stack = OpenStack::open(&stack_dir)?;
    let mut depth = Vec::new();
    let mut aif = None;
    for calibration in Calibration::ALL {
        for pipeline in Pipeline::ALL {
            let key = result_name((pipeline, calibration));
            let label = format!("solve {name} {key}");
            let t = Instant::now();
            let r = ctx
                .pool
                .install(|| solve_with_progress(&stack, &label, pipeline, calibration))?;
            stage_s.push((label, t.elapsed().as_secs_f64()));
            let dir = ctx.root.join("solve").join(name).join(&key);
            write_stack_solution(&dir, &stack, &r, pipeline, calibration)?;
            let into = results.entry(pipeline, calibration);
            stack.evaluate(scene, &regions, &r.depth_m, into)?;
            if aif.is_none() {
                aif = Some(r.aif.clone());
            }
            depth.push((pipeline, calibration, r.depth_m));
        }
    }
    Ok(SceneOutcome {
        scene,
        regions,
        stack,
        depth,
        aif: aif.context("no solution")?,
    })
}

/// The realistic-capture draws of `sets` (`trials` each, the run's seed) in the run's pool,
/// with a progress bar; stacks go to `budget/` of the run folder and are removed.
fn realistic_capture(
    ctx: &RunContext<'_>,
    sets: &[ErrorSet],
    trials: usize,
) -> Result<lcdepth_io::results::CaptureBudget> {
    let mut bar = Progress::new("realistic capture", (sets.len() * trials) as u64);
    let work = ctx.root.join("budget");
    let spec = RunSpec {
        binning: ctx.spec.binning.max(BUDGET_BINNING),
        ..*ctx.spec
    };
    let b = ctx.pool.install(|| {
        run_capture_budget(
            &spec,
            sets,
            trials,
            ctx.spec.seed,
            (ctx.scene_dir, &work),
            &mut |set, t| bar.inc(&format!("{} {t}", set.name())),
        )
    })?;
    bar.finish();
    Ok(b)
}

/// Renders `scene` into the stack folder `out` in the run's pool, with a progress bar.
fn render_with_progress(ctx: &RunContext<'_>, scene: SceneName, out: &Path) -> Result<()> {
    let name = scene.name();
    let gltf = ctx.scene_dir.join(format!("{name}.gltf"));
    let mut bar: Option<Progress> = None;
    ctx.pool.install(|| {
        render_scene(&gltf, ctx.spec, out, |ev| {
            let StackEvent::Step { done, total } = ev;
            let b =
                bar.get_or_insert_with(|| Progress::new(&format!("render {name}"), total as u64));
            b.inc(&if done == 1 {
                "depth + AIF".to_string()
            } else {
                format!("frame {}", done - 2)
            });
        })
    })?;
    if let Some(b) = bar {
        b.finish();
    }
    Ok(())
}

fn solve_with_progress(
    stack: &OpenStack,
    label: &str,
    pipeline: Pipeline,
    calibration: Calibration,
) -> Result<DepthResult> {
    let k = lcdepth_dff::FrameSource::len(&stack.input.frames);
    let mut bar = Some(Progress::new(label, k as u64));
    let mut on_event = |ev: SolveEvent| {
        if let (SolveEvent::Frame { .. }, Some(b)) = (ev, bar.as_mut()) {
            b.inc("");
        }
    };
    let r = stack.solve(pipeline, calibration, &mut on_event);
    if let Some(b) = bar.take() {
        b.finish();
    }
    Ok(r?)
}

/// Writes the solver outputs (the same files as `lcdepth solve`) into `dir`.
fn write_stack_solution(
    dir: &Path,
    stack: &OpenStack,
    r: &DepthResult,
    pipeline: Pipeline,
    calibration: Calibration,
) -> Result<()> {
    lcdepth_io::fs::create_dir_all(dir)?;
    let solution = Solution {
        input: &stack.dir,
        frames: stack.input.frames.files(),
        calibration: &stack.calibration(calibration)?,
        params: &pipeline.params(),
        result: r,
        outputs: &OutputSet::all(),
    };
    write_solution(dir, &solution)
}

/// The figures of the run into `dir`: each scene's depth maps (exact calibration) beside its
/// all-in-focus image, the card error against distance, the wallpaper profile.
fn write_figures(dir: &Path, outcomes: &[SceneOutcome], results: &Results) -> Result<()> {
    lcdepth_io::fs::create_dir_all(dir)?;
    for o in outcomes {
        let regions = o
            .regions
            .scaled_to(o.stack.truth.width, o.stack.truth.height)?;
        let exact: Vec<(&str, &[f32])> = o
            .depth
            .iter()
            .filter(|d| d.1 == Calibration::Exact)
            .map(|d| (d.0.name(), d.2.as_slice()))
            .collect();
        let cal = o.stack.calibration(Calibration::Exact)?;
        figures::depth_figure(
            &dir.join(format!("depth_{}.png", o.scene.name())),
            &o.aif,
            &regions,
            &o.stack.truth,
            &exact,
            cal.focus_distance_m(),
        )?;
    }
    figures::error_vs_distance(dir, results)?;
    figures::wallpaper_profile(dir, results)
}

/// The run's `results.md`: how it was made, the tables, the figures.
fn report_markdown(r: &Results, tables: &str) -> String {
    use std::fmt::Write as _;
    let mut s = String::from("# lcdepth reproduce: results\n\n");
    if let Some(run) = &r.run {
        let _ = writeln!(s, "Command: `{}`  ", run.command);
        let _ = writeln!(
            s,
            "Started {} on {} ({} threads), lcdepth {}; total {:.1} s.  ",
            run.started_utc, run.host, run.threads, run.software_version, run.total_s
        );
        let _ = writeln!(
            s,
            "Camera: the paper's (Xiao et al. 2023), sensor read out at {}×{} px of {} µm (binning {}), {} frames during the positive → negative switch, {} samples per pixel{}, seed {}.\n",
            run.width_px,
            run.height_px,
            run.pixel_pitch_um,
            run.spec.binning,
            run.spec.frames,
            run.spec.spp,
            match run.spec.adaptive {
                Some(a) => format!(
                    " (adaptive up to {} for a Monte-Carlo error of {} DN)",
                    a.max_spp, a.target_dn
                ),
                None => String::new(),
            },
            run.spec.seed
        );
        let _ = writeln!(s, "| stage | wall clock (s) |\n|---|---:|");
        for (k, v) in &run.stage_s {
            let _ = writeln!(s, "| {k} | {v:.1} |");
        }
        s.push('\n');
    }
    s.push_str(tables);
    s.push_str(
        "\n### Figures\n\n\
         ![card](figures/depth_card.png)\n\n\
         ![wallpaper](figures/depth_wallpaper.png)\n\n\
         ![error vs distance](figures/error_vs_distance.png)\n\n\
         ![wallpaper profile](figures/wallpaper_profile.png)\n",
    );
    s
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn civil_dates() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
        assert_eq!(civil_from_days(19_723), (2024, 1, 1));
        assert_eq!(civil_from_days(-1), (1969, 12, 31));
    }

    #[test]
    fn run_folders_never_clobber() {
        let base = lcdepth_tests::TempDir::new("runs");
        let a = run_folder(&base, "2026-01-02", "h");
        assert_eq!(a, base.join("2026-01-02-h"));
        std::fs::create_dir_all(&a).unwrap();
        let b = run_folder(&base, "2026-01-02", "h");
        assert_eq!(b, base.join("2026-01-02-h-2"));
        std::fs::create_dir_all(&b).unwrap();
        assert_eq!(
            run_folder(&base, "2026-01-02", "h"),
            base.join("2026-01-02-h-3")
        );
    }
}
