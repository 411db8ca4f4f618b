//! `lcdepth._lcdepth`: the Python extension of lcdepth (the `lcdepth` package wraps it).
//!
//! Every call releases the GIL while it works and runs in its own rayon pool of `threads`
//! workers (default: one per core; results do not depend on it). Errors are raised as
//! `lcdepth.Error` (a `ValueError`) with the one-line message the CLI prints.

mod arrays;

use arrays::{Samples, frames_from_array, samples_to_numpy, to_numpy_f32};
use lcdepth_dff::{FocusCalibration, FocusMeasure, MemoryStack, Pipeline};
use lcdepth_eval::metrics::{BADPIX_THRESHOLD, DepthView, badpix, depth_metrics};
use lcdepth_io::stack_arrays::{self as stack, StackData};
use numpy::{PyReadonlyArray2, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};

pyo3::create_exception!(
    _lcdepth,
    Error,
    pyo3::exceptions::PyValueError,
    "An error of lcdepth: the one-line message the CLI prints."
);

/// An lcdepth error as the Python exception.
pub(crate) fn err(e: impl std::fmt::Display) -> PyErr {
    Error::new_err(format!("{e}").replace('\n', " "))
}

/// A rayon pool of `threads` workers (default: one per core); 0 is an error as `--threads 0`.
fn pool(threads: Option<usize>) -> PyResult<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 {
            return Err(err("threads=0: must be ≥ 1"));
        }
        b = b.num_threads(n);
    }
    b.build()
        .map_err(|e| err(format!("cannot start the worker threads: {e}")))
}

/// `json.loads(text)`.
fn json_to_py(py: Python<'_>, text: &str) -> PyResult<Py<PyAny>> {
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}

/// A focal stack: frames, ground truth and what stack.json records.
#[pyclass(frozen, get_all, module = "lcdepth")]
struct Stack {
    /// (K, H, W, 3) RGB or (K, H, W) mono, uint8 or uint16 (the sensor's bit depth).
    frames: Py<PyAny>,
    /// (H, W) float32 ground-truth depth (m), +inf where no surface; None if the stack has none.
    depth: Py<PyAny>,
    /// The all-in-focus image, shaped and typed like one frame; None if the stack has none.
    aif: Py<PyAny>,
    /// (K,) float64: the focus distance (m) the calibration claims for each frame.
    focus_distance_m: Py<PyAny>,
    /// (K, H) float64 per-row claimed focus distances of a rolling shutter (NaN where none), or None.
    row_focus_distance_m: Py<PyAny>,
    /// Rolling-shutter delay between rows (s); 0 for a global shutter.
    row_time_s: f64,
    /// The content of stack.json as a dict.
    metadata: Py<PyAny>,
}

fn stack_to_py(py: Python<'_>, s: StackData) -> PyResult<Stack> {
    let (k, w, h) = (s.focus.len(), s.width, s.height);
    let frame_shape = |n: Option<usize>| {
        let mut v: Vec<usize> = n.into_iter().collect();
        v.extend([h, w]);
        if s.channels == 3 {
            v.push(3);
        }
        v
    };
    let none = || py.None();
    let rows = match s.row_focus {
        Some(r) => arrays::to_numpy_f64(py, r, &[k, h])?,
        None => none(),
    };
    Ok(Stack {
        frames: samples_to_numpy(py, s.frames, &frame_shape(Some(k)))?,
        depth: match s.depth {
            Some(d) => to_numpy_f32(py, d, &[h, w])?,
            None => none(),
        },
        aif: match s.aif {
            Some(a) => samples_to_numpy(py, a, &frame_shape(None))?,
            None => none(),
        },
        focus_distance_m: arrays::to_numpy_f64(py, s.focus, &[k])?,
        row_focus_distance_m: rows,
        row_time_s: s.row_time_s,
        metadata: json_to_py(py, &s.metadata)?,
    })
}

/// Opens a stack folder (a `stack.json` with its frames, depth.exr and aif.png).
#[pyfunction]
fn open_stack(py: Python<'_>, folder: PathBuf) -> PyResult<Stack> {
    let data = py.detach(|| stack::read_stack(&folder)).map_err(err)?;
    stack_to_py(py, data)
}

/// Render settings of [`render_stack`] beyond the scene.
struct RenderArgs {
    scene: PathBuf,
    config: Option<PathBuf>,
    frames: Option<usize>,
    width: Option<usize>,
    height: Option<usize>,
    spp: u32,
    seed: u64,
}

/// A fresh name for a temporary stack folder of this process.
fn temp_stack_target() -> PathBuf {
    static N: AtomicU64 = AtomicU64::new(0);
    let n = N.fetch_add(1, Ordering::Relaxed);
    std::env::temp_dir().join(format!("lcdepth-py-{}-{n}", std::process::id()))
}

/// `lcdepth render` into a temporary folder, read back and removed.
fn render_into_memory(a: &RenderArgs) -> Result<StackData, String> {
    use lcdepth_render::stack::{RenderOptions, StackJob, render_stack};
    let (mut cfg, config_dir) =
        lcdepth_render::io::load_camera_config(a.config.as_deref()).map_err(|e| e.to_string())?;
    cfg.override_frames_and_size(a.frames, a.width, a.height);
    let options = RenderOptions {
        spp: a.spp,
        seed: a.seed,
        ..RenderOptions::default()
    };
    // A staging folder is removed when dropped: nothing is left behind, even on errors.
    let tmp = lcdepth_io::StagingDir::new(&temp_stack_target()).map_err(|e| e.to_string())?;
    let out = tmp.path().join("stack");
    let job = StackJob {
        scene_path: &a.scene,
        camera_config: &cfg,
        config_dir: &config_dir,
        options: &options,
        out: &out,
    };
    render_stack(&job, |_| {}).map_err(|e| e.to_string())?;
    stack::read_stack(&out)
}

/// Renders a glTF scene into a focal stack, as `lcdepth render` with the same arguments.
#[pyfunction]
#[pyo3(signature = (scene, *, config=None, frames=None, width=None, height=None, spp=16, seed=0, threads=None))]
#[allow(clippy::too_many_arguments)]
fn render_stack(
    py: Python<'_>,
    scene: PathBuf,
    config: Option<PathBuf>,
    frames: Option<usize>,
    width: Option<usize>,
    height: Option<usize>,
    spp: u32,
    seed: u64,
    threads: Option<usize>,
) -> PyResult<Stack> {
    let a = RenderArgs {
        scene,
        config,
        frames,
        width,
        height,
        spp,
        seed,
    };
    let pool = pool(threads)?;
    let data = py
        .detach(|| pool.install(|| render_into_memory(&a)))
        .map_err(err)?;
    stack_to_py(py, data)
}

/// The solver's result.
#[pyclass(frozen, get_all, module = "lcdepth")]
struct Solution {
    /// (H, W) float32 depth (m); None for a relative solve (no focus distances).
    depth: Py<PyAny>,
    /// The all-in-focus image, (H, W, 3) or (H, W) float32 in 8-bit units.
    aif: Py<PyAny>,
    /// (H, W) float32 confidence in [0, 1].
    confidence: Py<PyAny>,
    /// (H, W) float32 sub-frame index of the best focus.
    index: Py<PyAny>,
}

/// The solver parameters of `lcdepth solve --pipeline P --measure M`.
fn solver_params(pipeline: &str, measure: Option<&str>) -> PyResult<lcdepth_dff::DffParams> {
    let p = Pipeline::by_name(pipeline).ok_or_else(|| {
        let names: Vec<&str> = Pipeline::ALL.iter().map(|p| p.name()).collect();
        err(format!(
            "pipeline {pipeline:?}: unknown (one of {})",
            names.join(", ")
        ))
    })?;
    let mut params = p.params();
    // As the CLI: without --measure, the pipeline's own measure.
    params.measure = match measure {
        None => params.measure,
        Some(m) => FocusMeasure::by_name(m).ok_or_else(|| {
            let names: Vec<&str> = FocusMeasure::DEFAULTS.iter().map(|m| m.name()).collect();
            err(format!(
                "measure {m:?}: unknown (one of {})",
                names.join(", ")
            ))
        })?,
    };
    Ok(params)
}

/// The focus calibration of `solve`'s arguments.
fn calibration(
    k: usize,
    h: usize,
    focus: Option<Vec<f64>>,
    rows: Option<Vec<f64>>,
) -> Result<FocusCalibration, lcdepth_dff::DffError> {
    let Some(z) = focus else {
        return Ok(FocusCalibration::frame_index(k));
    };
    let what = "focus_distance_m";
    if z.len() != k {
        return Err(lcdepth_dff::DffError::Focus {
            what: what.into(),
            message: format!("{} focus distances for {k} frames", z.len()),
        });
    }
    let cal = FocusCalibration::new(z, what)?;
    match rows {
        None => Ok(cal),
        Some(r) => {
            let per_frame: Vec<Vec<f64>> = r.chunks(h.max(1)).map(<[f64]>::to_vec).collect();
            cal.with_rows(h, &per_frame, "row_focus_distance_m")
        }
    }
}

/// The frames of a uint8 or uint16 numpy array.
fn frames_of(frames: &Bound<'_, PyAny>) -> PyResult<MemoryStack> {
    if let Ok(a) = frames.extract::<PyReadonlyArrayDyn<'_, u8>>() {
        let s = Samples::U8(a.as_array().iter().copied().collect());
        return frames_from_array(s, a.shape());
    }
    if let Ok(a) = frames.extract::<PyReadonlyArrayDyn<'_, u16>>() {
        let s = Samples::U16(a.as_array().iter().copied().collect());
        return frames_from_array(s, a.shape());
    }
    Err(err("frames: expected a uint8 or uint16 numpy array"))
}

/// Depth from focus on a stack of frames, as `lcdepth solve` on the same frames and focus
/// distances.
#[pyfunction]
#[pyo3(signature = (frames, focus_distance_m=None, *, pipeline="paper", measure=None, threads=None, row_focus_distance_m=None))]
fn solve(
    py: Python<'_>,
    frames: &Bound<'_, PyAny>,
    focus_distance_m: Option<Vec<f64>>,
    pipeline: &str,
    measure: Option<&str>,
    threads: Option<usize>,
    row_focus_distance_m: Option<Vec<f64>>,
) -> PyResult<Solution> {
    solve_samples(
        py,
        frames_of(frames)?,
        (focus_distance_m, row_focus_distance_m),
        solver_params(pipeline, measure)?,
        threads,
    )
}

fn solve_samples(
    py: Python<'_>,
    stack: MemoryStack,
    (focus, rows): (Option<Vec<f64>>, Option<Vec<f64>>),
    params: lcdepth_dff::DffParams,
    threads: Option<usize>,
) -> PyResult<Solution> {
    use lcdepth_dff::FrameSource;
    let (k, (w, h)) = (stack.len(), stack.size());
    let relative = focus.is_none();
    let pool = pool(threads)?;
    let r = py
        .detach(|| {
            let cal = calibration(k, h, focus, rows)?;
            pool.install(|| lcdepth_dff::solve(&stack, &cal, &params, &mut |_| {}))
        })
        .map_err(err)?;
    // `solve` computes every product (`Products::ALL`), the confidence among them.
    let confidence = r
        .confidence
        .ok_or_else(|| err("the solver computed no confidence"))?;
    let mut aif_shape = vec![h, w];
    if r.aif.channels == lcdepth_dff::Channels::Rgb {
        aif_shape.push(3);
    }
    Ok(Solution {
        depth: if relative {
            py.None()
        } else {
            to_numpy_f32(py, r.depth_m, &[h, w])?
        },
        aif: to_numpy_f32(py, r.aif.data, &aif_shape)?,
        confidence: to_numpy_f32(py, confidence, &[h, w])?,
        index: to_numpy_f32(py, r.depth_index, &[h, w])?,
    })
}

/// The DDFF-12 metrics of `pred` against `target` (float32 maps of one size; pixels whose
/// target is 0 or not finite, or whose prediction is not finite, are ignored).
#[pyfunction]
#[pyo3(signature = (pred, target, *, badpix_threshold=BADPIX_THRESHOLD))]
fn metrics<'py>(
    py: Python<'py>,
    pred: PyReadonlyArray2<'py, f32>,
    target: PyReadonlyArray2<'py, f32>,
    badpix_threshold: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let view = |a: &PyReadonlyArray2<'py, f32>| -> (usize, usize, Vec<f32>) {
        let s = a.shape();
        (s[1], s[0], a.as_array().iter().copied().collect())
    };
    let (pw, ph, p) = view(&pred);
    let (tw, th, t) = view(&target);
    let (m, bad) = py
        .detach(|| {
            let pv = DepthView::new("pred", pw, ph, &p)?;
            let tv = DepthView::new("target", tw, th, &t)?;
            Ok::<_, lcdepth_eval::EvalError>((
                depth_metrics(pv, tv)?,
                badpix(pv, tv, badpix_threshold)?,
            ))
        })
        .map_err(err)?;
    let d = PyDict::new(py);
    d.set_item("mse", m.mse_m2)?;
    d.set_item("rmse", m.rmse_m)?;
    d.set_item("log_rmse", m.log_rmse)?;
    d.set_item("abs_rel", m.abs_rel)?;
    d.set_item("sq_rel", m.sq_rel_m)?;
    d.set_item("delta1", m.delta1_pct)?;
    d.set_item("delta2", m.delta2_pct)?;
    d.set_item("delta3", m.delta3_pct)?;
    d.set_item("badpix", bad)?;
    d.set_item("bumpiness", m.bumpiness)?;
    d.set_item("valid_px", m.valid_px)?;
    d.set_item("missing_px", m.missing_px)?;
    Ok(d)
}

/// What `lcdepth optics --json` prints for the camera configuration `config` (default: the
/// paper's camera).
#[pyfunction]
#[pyo3(signature = (config=None))]
fn optics(py: Python<'_>, config: Option<PathBuf>) -> PyResult<Py<PyAny>> {
    let text = py
        .detach(|| {
            let (cfg, dir) = lcdepth_render::io::load_camera_config(config.as_deref())
                .map_err(|e| e.to_string())?;
            let cam = lcdepth_render::io::build_camera(&cfg, &dir).map_err(|e| {
                let what = config
                    .as_ref()
                    .map_or_else(|| "default camera".to_owned(), |p| p.display().to_string());
                format!("{what}: {e}")
            })?;
            serde_json::to_string(&lcdepth_optics::report::optics_report(&cam))
                .map_err(|e| e.to_string())
        })
        .map_err(err)?;
    json_to_py(py, &text)
}

#[pymodule]
fn _lcdepth(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("Error", m.py().get_type::<Error>())?;
    m.add_class::<Stack>()?;
    m.add_class::<Solution>()?;
    m.add_function(wrap_pyfunction!(open_stack, m)?)?;
    m.add_function(wrap_pyfunction!(render_stack, m)?)?;
    m.add_function(wrap_pyfunction!(solve, m)?)?;
    m.add_function(wrap_pyfunction!(metrics, m)?)?;
    m.add_function(wrap_pyfunction!(optics, m)?)?;
    Ok(())
}
