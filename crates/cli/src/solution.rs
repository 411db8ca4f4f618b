//! The output folder of a solved stack (docs/dff.md): depth as EXR, NPY and a colour-mapped
//! PNG, the all-in-focus image, the confidence, and `solve.json`. Written by `lcdepth solve`
//! and, per scene and pipeline, by `lcdepth reproduce`.

use crate::files::{Image8, write_depth_exr, write_npy_f32, write_png};
use anyhow::Result;
use lcdepth_dff::{Channels, DepthResult, DffParams, FocusCalibration, Products};
use lcdepth_io::DepthMap;
use lcdepth_io::solve::{SOLVE_SCHEMA_VERSION, SolveSummary};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// What a solution folder records besides the solver's result.
pub struct Solution<'a> {
    /// The input folder, as given.
    pub input: &'a Path,
    /// The frame files, in frame order.
    pub frames: &'a [PathBuf],
    /// The focus distances the solver was given (per frame, or per row of every frame; or
    /// relative, the frame index alone).
    pub calibration: &'a FocusCalibration,
    /// The solver parameters.
    pub params: &'a DffParams,
    /// The solver's result.
    pub result: &'a DepthResult,
    /// The output files to write (`solve.json` is always written).
    pub outputs: &'a OutputSet,
}

/// A selection of the output files of [`OUTPUTS`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OutputSet(Vec<&'static str>);

impl OutputSet {
    /// Every output file.
    pub fn all() -> Self {
        Self(OUTPUTS.iter().map(|(k, _)| *k).collect())
    }

    /// A comma-separated list of output file names (`depth.npy,aif.png`).
    pub fn parse(list: &str) -> std::result::Result<Self, String> {
        let mut v = Vec::new();
        for name in list.split(',').map(str::trim) {
            let Some((k, _)) = OUTPUTS.iter().find(|(k, _)| *k == name) else {
                let known: Vec<&str> = OUTPUTS.iter().map(|(k, _)| *k).collect();
                return Err(format!(
                    "{name:?} is not an output file (one of {})",
                    known.join(", ")
                ));
            };
            if !v.contains(k) {
                v.push(*k);
            }
        }
        Ok(Self(v))
    }

    /// True if `name` is selected.
    pub fn has(&self, name: &str) -> bool {
        self.0.contains(&name)
    }

    /// The selected depth-map files, which a relative solve cannot write.
    pub fn depth_files(&self) -> Vec<&'static str> {
        self.0
            .iter()
            .copied()
            .filter(|k| RELATIVE.contains(k))
            .collect()
    }

    /// What the solver has to compute for these files.
    pub fn products(&self) -> Products {
        Products {
            confidence: self.has("confidence.npy") || self.has("confidence.png"),
            initial_labels: false,
        }
    }
}

/// A file of the folder, written by one task.
type Job<'a> = Box<dyn Fn() -> Result<()> + Send + Sync + 'a>;

/// Writes the selected output files of `s` ([`Solution::outputs`]) into the existing folder
/// `dir`, the files in parallel in the current rayon pool (each file is written by one task,
/// so the bytes do not depend on the thread count), then `solve.json`. A relative solve (no
/// focus distances) writes no depth map: only the index map, the all-in-focus image and the
/// confidence.
pub fn write_solution(dir: &Path, s: &Solution<'_>) -> Result<()> {
    let r = s.result;
    let (w, h) = (r.width, r.height);
    let relative = s.calibration.is_relative();
    let want = |name: &str| s.outputs.has(name) && !(relative && RELATIVE.contains(&name));
    let confidence = || {
        r.confidence
            .as_deref()
            .ok_or_else(|| anyhow::anyhow!("the solver computed no confidence"))
    };
    let mut jobs: Vec<Job<'_>> = Vec::new();
    if want("aif.png") {
        jobs.push(Box::new(|| write_aif(&dir.join("aif.png"), r)));
    }
    if want("confidence.png") {
        jobs.push(Box::new(move || {
            let conf: Vec<u8> = confidence()?.iter().map(|v| to_u8(v * 255.0)).collect();
            let img = Image8 {
                width: w,
                height: h,
                data: &conf,
                layout: lcdepth_io::PixelLayout::Gray,
            };
            write_png(&dir.join("confidence.png"), &img)
        }));
    }
    if want("index.npy") {
        jobs.push(Box::new(|| {
            write_npy_f32(&dir.join("index.npy"), &[h, w], &r.depth_index)
        }));
    }
    if want("confidence.npy") {
        jobs.push(Box::new(move || {
            write_npy_f32(&dir.join("confidence.npy"), &[h, w], confidence()?)
        }));
    }
    if want("depth.exr") {
        jobs.push(Box::new(|| {
            let depth = DepthMap {
                width: w,
                height: h,
                data: r.depth_m.clone(),
            };
            write_depth_exr(&dir.join("depth.exr"), &depth)
        }));
    }
    if want("depth.png") {
        jobs.push(Box::new(|| {
            let cv = crate::viz::depth_with_scale_bar(&r.depth_m, w, h)?;
            let img = Image8 {
                width: cv.w,
                height: cv.h,
                data: &cv.rgb,
                layout: lcdepth_io::PixelLayout::Rgb,
            };
            write_png(&dir.join("depth.png"), &img)
        }));
    }
    if want("depth.npy") {
        jobs.push(Box::new(|| {
            write_npy_f32(&dir.join("depth.npy"), &[h, w], &r.depth_m)
        }));
    }
    write_jobs(dir, s, &jobs)
}

/// Runs the file jobs in parallel, then writes `solve.json`.
fn write_jobs(dir: &Path, s: &Solution<'_>, jobs: &[Job<'_>]) -> Result<()> {
    let results: Vec<Result<()>> = jobs.par_iter().map(|job| job()).collect();
    for res in results {
        res?;
    }
    Ok(summary(s).write(dir)?)
}

/// An 8-bit sample: `v` rounded half away from zero (as `f32::round`) and clamped to 0–255 (NaN → 0), in inline
/// arithmetic: on the value clamped to [−1, 256] the cast truncates exactly and `v − trunc(v)`
/// is exact, so the rounding is that of `f32::round` (a library call on baseline x86-64).
fn to_u8(v: f32) -> u8 {
    let v = v.clamp(-1.0, 256.0);
    let t = v as i32 as f32;
    let d = v - t;
    let r = if d >= 0.5 {
        t + 1.0
    } else if d <= -0.5 {
        t - 1.0
    } else {
        t
    };
    r.clamp(0.0, 255.0) as u8
}

/// `aif.png`: the all-in-focus image, gray or RGB like the frames.
fn write_aif(path: &Path, r: &DepthResult) -> Result<()> {
    let aif: Vec<u8> = r.aif.data.iter().map(|&v| to_u8(v)).collect();
    let layout = match r.aif.channels {
        Channels::Gray => lcdepth_io::PixelLayout::Gray,
        Channels::Rgb => lcdepth_io::PixelLayout::Rgb,
    };
    let img = Image8 {
        width: r.width,
        height: r.height,
        data: &aif,
        layout,
    };
    write_png(path, &img)
}

/// What each output file holds (the `outputs` of `solve.json`).
const OUTPUTS: [(&str, &str); 7] = [
    ("depth.exr", "Z, f32, metres"),
    ("depth.npy", "float32 [H, W], metres"),
    ("index.npy", "float32 [H, W], fractional frame index"),
    ("confidence.npy", "float32 [H, W], 0..1"),
    (
        "depth.png",
        "colour-mapped depth with a scale bar (ticks labelled in cm or m)",
    ),
    ("aif.png", "all-in-focus image"),
    ("confidence.png", "confidence × 255"),
];

/// The outputs of a relative solve (no focus distances): no depth files.
const RELATIVE: [&str; 3] = ["depth.exr", "depth.npy", "depth.png"];

/// The contents of `solve.json` (the schema is `lcdepth_io::solve::SolveSummary`).
fn summary<'a>(
    s: &'a Solution<'_>,
) -> SolveSummary<&'a DffParams, &'a lcdepth_dff::Timing, &'a Option<lcdepth_dff::RefineStats>> {
    let r = s.result;
    let relative = s.calibration.is_relative();
    let outputs = OUTPUTS
        .iter()
        .filter(|(k, _)| s.outputs.has(k) && !(relative && RELATIVE.contains(k)))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let (depth, focus_distance_m) = if relative {
        (
            "relative: no focus distances were given, only the frame index is meaningful (index.npy); no depth map",
            Vec::new(),
        )
    } else {
        (
            "metric: metres from the frames' focus distances",
            s.calibration.focus_distance_m().to_vec(),
        )
    };
    SolveSummary {
        depth: depth.to_owned(),
        row_focus_distances: s.calibration.rows().is_some(),
        focus_distance_m,
        frames: s.frames.iter().map(|f| f.display().to_string()).collect(),
        height: r.height,
        input: s.input.display().to_string(),
        outputs,
        params: s.params,
        refine: &r.refine,
        schema_version: SOLVE_SCHEMA_VERSION,
        software_version: env!("CARGO_PKG_VERSION").to_owned(),
        timing: &r.timing,
        width: r.width,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn to_u8_rounds_as_f32_round_then_clamps() {
        let reference = |v: f32| v.round().clamp(0.0, 255.0) as u8;
        // Every f32 of magnitude 1/4 to 512 (both signs below 4), where the rounding and the
        // clamps decide, then smaller and larger values and the special ones.
        let all = |lo: f32, hi: f32| (lo.to_bits()..hi.to_bits()).map(f32::from_bits);
        let mut n = 0u64;
        for v in all(0.25, 512.0).chain(all(0.25, 4.0).map(|v| -v)) {
            assert_eq!(to_u8(v), reference(v), "{v:e}");
            n += 1;
        }
        assert!(n > 100_000_000, "{n} values");
        let special = [
            0.0,
            -0.0,
            1e-45,
            -1e-45,
            1e-30,
            0.2499999,
            -0.2499999,
            1e4,
            -1e4,
            1e30,
            -1e30,
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ];
        for v in special {
            assert_eq!(to_u8(v), reference(v), "{v:e}");
        }
    }
}
