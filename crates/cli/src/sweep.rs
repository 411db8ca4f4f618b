//! `lcdepth sweep`: the cartesian product of `--vary KEY=v1,v2,...` axes, every design rendered,
//! solved and evaluated on the scenes; one row per design in `DIR/sweep.csv` (resumable) and
//! plots in `DIR/plots/` (docs/sweeps.md).

use crate::plot::{Chart, PALETTE, Series, write_chart};
use crate::progress::Progress;
use anyhow::{Context, Result, bail};
use lcdepth_dff::DffParams;
use lcdepth_eval::sweep::keys::DesignSettings;
use lcdepth_eval::sweep::{Axis, SweepEvent, SweepPlan, SweepScene, design_label, run_sweep};
use std::path::{Path, PathBuf};

/// Arguments of `lcdepth sweep`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene to evaluate on (repeatable); its NAME.eval.json beside it gives the regions.
    /// Default: the card and wallpaper scenes, written into DIR/scenes.
    #[arg(long, value_name = "GLTF")]
    pub scene: Vec<PathBuf>,
    /// A varied key and its values (repeatable): a dotted config key (lens.aperture_mm,
    /// transient.duration_s, capture.frame_count, sensor.read_noise_e, …), a solver key
    /// (dff.measure, dff.gf_radius, dff.gf_eps, …), render.spp, sensor.binning, or a short name
    /// (aperture_mm, frames, measure, …; docs/sweeps.md lists them).
    #[arg(long, value_name = "KEY=V1,V2,...", required = true)]
    pub vary: Vec<String>,
    /// Output folder: sweep.csv, plots/, designs/ (stacks while a design runs).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Base camera configuration (TOML); default: the paper's camera.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Base solver pipeline.
    #[arg(long, value_enum, default_value_t = BasePipeline::Paper)]
    pub pipeline: BasePipeline,
    /// Base samples per pixel (fewer leave Monte-Carlo noise in defocused frames that focus
    /// measures respond to; docs/sweeps.md).
    #[arg(long, value_name = "N", default_value_t = 16)]
    pub spp: u32,
    /// Seed of every render; part of a design's identity in the CSV.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Keep every design's stacks in DIR/designs/NNNN/<scene>.
    #[arg(long)]
    pub keep_stacks: bool,
    /// Only redraw the plots from DIR/sweep.csv.
    #[arg(long)]
    pub plot_only: bool,
    /// Folder for the plots (default DIR/plots).
    #[arg(long, value_name = "DIR")]
    pub plots: Option<PathBuf>,
    /// Worker threads (default: all cores); results do not depend on it.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
}

/// Base pipeline of `lcdepth sweep`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BasePipeline {
    /// The paper's pipeline.
    Paper,
    /// The paper's with sub-frame interpolation.
    Refined,
}

fn plan(a: &Args) -> Result<SweepPlan> {
    let (camera, config_dir) = lcdepth_render::io::load_camera_config(a.config.as_deref())?;
    let axes: Vec<Axis> = a
        .vary
        .iter()
        .map(|v| Axis::parse(v))
        .collect::<lcdepth_eval::Result<_>>()?;
    for (i, ax) in axes.iter().enumerate() {
        if axes[..i].iter().any(|b| b.key == ax.key) {
            bail!("--vary {}: the key is varied twice", ax.key);
        }
    }
    let gltfs: Vec<PathBuf> = if a.scene.is_empty() {
        let dir = a.out.join("scenes");
        if !dir.join("card.gltf").is_file() || !dir.join("wallpaper.gltf").is_file() {
            lcdepth_eval::scenes::write_all_scenes(&dir)?;
        }
        vec![dir.join("card.gltf"), dir.join("wallpaper.gltf")]
    } else {
        a.scene.clone()
    };
    let scenes = gltfs
        .iter()
        .map(|g| SweepScene::open(g))
        .collect::<lcdepth_eval::Result<Vec<_>>>()?;
    for (i, s) in scenes.iter().enumerate() {
        if scenes[..i].iter().any(|t| t.name == s.name) {
            bail!("--scene {}: two scenes named {}", s.gltf.display(), s.name);
        }
    }
    Ok(SweepPlan {
        base: DesignSettings {
            camera,
            dff: match a.pipeline {
                BasePipeline::Paper => DffParams::paper(),
                BasePipeline::Refined => DffParams::refined(),
            },
            spp: a.spp,
        },
        config_dir,
        axes,
        scenes,
        seed: a.seed,
    })
}

/// Runs `lcdepth sweep`.
pub fn run(a: Args) -> Result<()> {
    let plan = plan(&a)?;
    let total = plan.designs().len();
    if !a.plot_only {
        let pool = crate::pool::thread_pool(a.threads)?;
        eprintln!(
            "sweep: {total} designs × {} scene(s), {} threads → {}",
            plan.scenes.len(),
            pool.current_num_threads(),
            a.out.display()
        );
        let designs = plan.designs();
        let mut bar = Progress::new("designs", total as u64);
        let mut pending: Option<String> = None;
        let mut skipped = 0;
        pool.install(|| {
            run_sweep(&plan, &a.out, a.keep_stacks, &mut |e| {
                if let SweepEvent::Design {
                    index, skipped: s, ..
                } = e
                {
                    if let Some(m) = pending.take() {
                        bar.inc(&m);
                    }
                    let label = design_label(&plan.axes, &designs[index]);
                    if s {
                        skipped += 1;
                        bar.inc(&format!("{label} (in the CSV)"));
                    } else {
                        pending = Some(label);
                    }
                }
            })
        })?;
        if let Some(m) = pending.take() {
            bar.inc(&m);
        }
        bar.finish();
        eprintln!("{skipped} of {total} designs were already in the CSV");
    }
    let csv_path = a.out.join("sweep.csv");
    let plots = a.plots.clone().unwrap_or_else(|| a.out.join("plots"));
    std::fs::create_dir_all(&plots).with_context(|| plots.display().to_string())?;
    let n = write_plots(&plan, &csv_path, &plots)?;
    println!(
        "{} → {} ({n} plots in {})",
        total,
        csv_path.display(),
        plots.display()
    );
    Ok(())
}

/// A curve: the values of the other varied keys, and its points.
type Group = (Vec<String>, Vec<(f64, f64)>);

/// Reads the CSV: header and rows.
fn read_csv(path: &Path) -> Result<(Vec<String>, Vec<Vec<String>>)> {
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
    Ok((header, rows))
}

fn style(i: usize) -> (plotters::style::RGBColor, bool) {
    (PALETTE[i % PALETTE.len()], (i / PALETTE.len()) % 2 == 1)
}

/// Error vs distance per design, and every headline metric vs every numeric axis. Returns the
/// number of charts written.
fn write_plots(plan: &SweepPlan, csv: &Path, dir: &Path) -> Result<usize> {
    let (header, rows) = read_csv(csv)?;
    let col = |name: &str| header.iter().position(|h| h == name);
    let num = |r: &[String], c: usize| r[c].parse::<f64>().ok();
    let n_axes = plan.axes.len();
    // Legends name only the axes with more than one value.
    let label = |r: &[String]| {
        plan.axes
            .iter()
            .enumerate()
            .filter(|(_, a)| a.values.len() > 1)
            .map(|(k, a)| format!("{}={}", short(&a.key), r[1 + k]))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut charts = 0;
    // Error vs distance, per scene with ROIs: one chart, or with more designs than colours one
    // chart per value of the first varied key.
    let multi: Vec<usize> = (0..n_axes)
        .filter(|&k| plan.axes[k].values.len() > 1)
        .collect();
    let split = (rows.len() > PALETTE.len() && multi.len() >= 2).then(|| multi[0]);
    let groups: Vec<(String, Vec<&Vec<String>>)> = match split {
        Some(k) => plan.axes[k]
            .values
            .iter()
            .map(|v| {
                (
                    format!("{}={v}", short(&plan.axes[k].key)),
                    rows.iter().filter(|r| r[1 + k] == *v).collect(),
                )
            })
            .collect(),
        None => vec![(String::new(), rows.iter().collect())],
    };
    for s in &plan.scenes {
        let Some(reg) = &s.regions else { continue };
        if reg.rois.is_empty() {
            continue;
        }
        for (title, group) in &groups {
            let mut series = Vec::new();
            for (i, r) in group.iter().enumerate() {
                let pts: Vec<(f64, f64)> = reg
                    .rois
                    .iter()
                    .filter_map(|roi| {
                        let c = col(&format!("{}.{}.rel_err", s.name, roi.name))?;
                        Some((100.0 * roi.true_depth_m, 100.0 * num(r, c)?))
                    })
                    .collect();
                let (color, dashed) = style(i);
                let name = label(r)
                    .split(", ")
                    .filter(|p| *p != title.as_str())
                    .collect::<Vec<_>>()
                    .join(", ");
                series.push(Series {
                    name,
                    points: pts,
                    color,
                    dashed,
                });
            }
            let (stem, what) = if title.is_empty() {
                (format!("{}_error_vs_distance", s.name), String::new())
            } else {
                (
                    format!("{}_error_vs_distance_{}", s.name, title.replace('=', "_")),
                    format!(", {title}"),
                )
            };
            write_chart(
                dir,
                &stem,
                &Chart {
                    title: format!("{}: relative error of the mean ROI depth{what}", s.name),
                    x_label: "true distance (cm)".into(),
                    y_label: "relative error (%)".into(),
                    series,
                },
            )?;
            charts += 1;
        }
    }
    // Headline metrics vs each numeric axis; one curve per combination of the other axes.
    let mut metrics: Vec<(String, String, f64)> = Vec::new();
    for s in &plan.scenes {
        if let Some(reg) = &s.regions {
            if !reg.rois.is_empty() {
                metrics.push((
                    format!("{}.mean_rel_err", s.name),
                    format!("{}: mean relative error over the ROIs (%)", s.name),
                    100.0,
                ));
            }
            if reg.profile.is_some() {
                metrics.push((
                    format!("{}.profile.mean_rel_err", s.name),
                    format!("{}: mean relative error along the profile (%)", s.name),
                    100.0,
                ));
            }
        }
        metrics.push((
            format!("{}.rmse_m", s.name),
            format!("{}: RMSE of the whole map (mm)", s.name),
            1000.0,
        ));
    }
    for (k, axis) in plan.axes.iter().enumerate() {
        if axis.values.len() < 2 {
            continue;
        }
        // A key with names for values (dff.measure, …) is plotted against the value's position.
        let categorical = axis.values.iter().any(|v| v.parse::<f64>().is_err());
        let x_of = |r: &[String]| -> Option<f64> {
            if categorical {
                axis.values
                    .iter()
                    .position(|v| *v == r[1 + k])
                    .map(|i| i as f64)
            } else {
                num(r, 1 + k)
            }
        };
        let x_label = if categorical {
            format!(
                "{} ({})",
                axis.key,
                axis.values
                    .iter()
                    .enumerate()
                    .map(|(i, v)| format!("{i} = {v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        } else {
            axis.key.clone()
        };
        for (metric, ylabel, scale) in &metrics {
            let Some(mc) = col(metric) else { continue };
            let mut groups: Vec<Group> = Vec::new();
            for r in &rows {
                let others: Vec<String> = (0..n_axes)
                    .filter(|&j| j != k && plan.axes[j].values.len() > 1)
                    .map(|j| format!("{}={}", short(&plan.axes[j].key), r[1 + j]))
                    .collect();
                let (Some(x), Some(y)) = (x_of(r), num(r, mc)) else {
                    continue;
                };
                match groups.iter_mut().find(|g| g.0 == others) {
                    Some(g) => g.1.push((x, y * scale)),
                    None => groups.push((others, vec![(x, y * scale)])),
                }
            }
            let series = groups
                .into_iter()
                .enumerate()
                .map(|(i, (others, mut pts))| {
                    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                    let (color, dashed) = style(i);
                    Series {
                        name: if others.is_empty() {
                            "all designs".into()
                        } else {
                            others.join(", ")
                        },
                        points: pts,
                        color,
                        dashed,
                    }
                })
                .collect();
            let stem = format!("{}_vs_{}", metric.replace('.', "_"), short(&axis.key));
            write_chart(
                dir,
                &stem,
                &Chart {
                    title: format!("{ylabel} vs {}", axis.key),
                    x_label: x_label.clone(),
                    y_label: ylabel.clone(),
                    series,
                },
            )?;
            charts += 1;
        }
    }
    Ok(charts)
}

/// The last part of a dotted key (`lens.aperture_mm` → `aperture_mm`).
fn short(key: &str) -> &str {
    key.rsplit('.').next().unwrap_or(key)
}
