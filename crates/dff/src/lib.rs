//! Depth from focus for LC-lens focal sweeps (and any other focal stack).
//!
//! Input: K ≥ 3 frames (8-bit or 16-bit, gray or RGB, any size) and one focus distance (m) per
//! frame. The paper pipeline of Xiao et al., "A Depth Sensor Based on Transient Property of
//! Liquid Crystal Lens", Photonic Sensors 2023, §4 ([`DffParams::paper`]):
//! modified Laplacian with thresholds (eq. 5) → 3×3 mean (eq. 4) → WTA (eq. 6–7) → guided-filter
//! cost aggregation of each FM^i with its own frame as guide → WTA → all-in-focus image
//! (eq. 8–9) → spatial-consistency refinement after Tseng & Wang (2014), **reconstructed from
//! that paper's abstract** ([`tseng`]). Beyond the paper: sub-frame Gaussian interpolation,
//! a confidence map, more focus measures ([`FocusMeasure`]), a colour guide and the fast
//! subsampled guided filter.
//!
//! The solver streams over frames and keeps only O(H·W) per-pixel state (see [`solve()`]).
//!
//! ```
//! use lcdepth_dff::{solve, DffParams, FocusCalibration, Frame, MemoryStack};
//! let (w, h) = (32, 24);
//! let tex = lcdepth_dff::synth::texture(w, h, 1);
//! let depth = vec![0.2; w * h];
//! let focus = vec![0.1, 0.15, 0.2, 0.25, 0.3];
//! let model = lcdepth_dff::synth::BlurModel { sigma_px_per_dpt: 0.5, sigma0_px: 0.3 };
//! let frames = lcdepth_dff::synth::render_stack(&tex, w, h, &depth, &focus, model)
//!     .iter().map(|f| Frame::from_gray_u8(w, h, f)).collect();
//! let calib = FocusCalibration::new(focus, "example").unwrap();
//! let mut params = DffParams::paper();
//! params.refine = None;
//! let r = solve(&MemoryStack { frames }, &calib, &params, &mut |_| {}).unwrap();
//! assert_eq!(r.label_aggregated[12 * w + 16], 2);
//! assert!((r.depth_m[12 * w + 16] - 0.2).abs() < 1e-6);
//! ```
#![deny(missing_docs)]
// `!(x > 0.0)` is used on purpose: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod boxfilter;
mod error;
pub mod focus;
pub mod frame;
pub mod guided;
pub mod input;
pub mod median;
pub mod noise;
pub mod preset;
pub mod register;
/// The AVX2 dispatch of the hot loops (switch it off for comparisons: `simd::set_enabled(false)`).
pub use lcdepth_simd as simd;
pub mod solve;
pub mod synth;
pub mod tseng;

pub use error::DffError;
pub use focus::FocusMeasure;
pub use frame::{Channels, FocusCalibration, Frame, FrameSource, MemoryStack};
pub use guided::{GuideKind, GuidedFilter, GuidedFilterParams};
pub use median::{Farther, MedianParams, NearSideGuard};
pub use noise::NoiseParams;
pub use preset::Pipeline;
pub use register::{Register, ScaleRegistered};
pub use solve::{
    DepthResult, DffParams, InnerWindow, NoiseEstimate, Products, SolveEvent, Timing, solve,
    solve_for,
};
pub use tseng::{RefineParams, RefineStats};
