//! The streaming depth-from-focus pipeline.
//!
//! Per frame i (frames in parallel, in chunks of one frame per thread): focus measure FM^i,
//! guided filter FM_c^i = GF(I^i, FM^i), then an immediate fold into per-pixel running state:
//! the WTA winners of FM (eq. 6) and FM_c (eq. 8), the FM_c values of the winner's two
//! neighbouring frames (for Gaussian interpolation), the two largest local maxima of the FM_c
//! curve (for the confidence), and the winning frame's pixel (the AIF, eq. 9). Frames are folded
//! in index order with strict `>`, so ties go to the lowest index and the result does not depend
//! on the chunking or the thread count. No K×H×W volume is ever held. A caller that needs
//! neither the confidence nor the raw-FM labels nor sub-frame interpolation ([`Products`])
//! gets a fold that keeps only the FM_c winner and the AIF (the same depth and AIF).

use crate::DffError;
use crate::focus::{FocusMeasure, FocusScratch};
use crate::frame::{Channels, FocusCalibration, Frame, FrameSource, luma_u8};
use crate::guided::{F32_RESIDUE, GfScratch, GuideKind, GuidedFilter, GuidedFilterParams};
use crate::median::{self, Farther, MedianParams, NearSideGuard};
use crate::noise::{self, NoiseParams};
use crate::tseng::{self, Features, RefineParams, RefineStats};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Everything the solver needs to know besides the frames. Unknown fields are refused when it
/// is read from JSON, so that a misspelt or renamed option is an error, not a silent default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DffParams {
    /// Focus measure.
    pub measure: FocusMeasure,
    /// Guided-filter cost aggregation of each FM^i with its own frame as guide; `None` skips it
    /// (then D_c = D).
    pub aggregation: Option<GuidedFilterParams>,
    /// Sub-frame depth by Gaussian interpolation of the aggregated focus curve.
    pub subframe: bool,
    /// Spatial-consistency refinement; `None` stops after the AIF.
    pub refine: Option<RefineParams>,
    /// Noise-aware thresholds and confidence from the noise estimated in the frames
    /// ([`crate::noise`]); `None`: the measure's fixed thresholds, the curve confidence alone.
    #[serde(default)]
    pub noise: Option<NoiseParams>,
    /// Smaller windows mixed into the aggregation ([`InnerWindow`]); empty: the aggregation's
    /// window alone. Needs `aggregation`; the weights sum to at most 1.
    #[serde(default)]
    pub inner_windows: Vec<InnerWindow>,
    /// Joint weighted median filter of the (refined) depth index, guided by the AIF and weighted
    /// by the confidence ([`crate::median`]); `None`: none.
    #[serde(default)]
    pub median: Option<MedianParams>,
}

/// A centre-weighted aggregation kernel from several windows: with the aggregation filter GF_r
/// (radius r) and the same filter with smaller radii ρ_j and weights w_j,
/// `FM_c = (1 − Σ_j w_j)·GF_r(FM) + Σ_j w_j·GF_ρj(FM)` (one inner window:
/// `(1 − w)·GF_r(FM) + w·GF_ρ(FM)`).
///
/// With ε far above the frames' local variances (the `refined` preset) the filters are close to
/// box means, so the kernel is a (2r+1)² box with raised (2ρ_j+1)² centres: it keeps the large
/// window's support where texture is weak, and a strong neighbour — a near, high-contrast card
/// edge beside a faint background — moves a pixel's focus curve less than through the box
/// alone. Same ε, guide and subsampling as the aggregation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct InnerWindow {
    /// Radius ρ of the inner window (side 2ρ+1), in pixels; ≥ 1.
    pub radius: usize,
    /// Weight w of the inner window's filter, in [0, 1].
    pub weight: f64,
}

impl InnerWindow {
    /// Parses a comma-separated list of `RADIUS:WEIGHT` (e.g. `5:0.3,10:0.15`; radius ≥ 1,
    /// weights in [0, 1] summing to at most 1) or `off` (none): the syntax of
    /// `lcdepth solve --gf-inner` and of the sweep key `dff.gf_inner`.
    pub fn parse_list(v: &str) -> Result<Vec<Self>, String> {
        if v.trim() == "off" {
            return Ok(Vec::new());
        }
        let bad = || format!("{v}: expected RADIUS:WEIGHT[,RADIUS:WEIGHT…] (e.g. 5:0.3) or off");
        let list = v
            .split(',')
            .map(|item| {
                let (r, w) = item.split_once(':').ok_or_else(bad)?;
                Ok(Self {
                    radius: r.trim().parse().map_err(|_| bad())?,
                    weight: w.trim().parse().map_err(|_| bad())?,
                })
            })
            .collect::<Result<Vec<_>, String>>()?;
        check_inner_windows(&list).map_err(|m| format!("{v}: {m}"))?;
        Ok(list)
    }
}

/// `Err` with a message unless every radius is ≥ 1 and the weights lie in [0, 1] with a sum of
/// at most 1.
fn check_inner_windows(list: &[InnerWindow]) -> Result<(), String> {
    for iw in list {
        if iw.radius == 0 || !(0.0..=1.0).contains(&iw.weight) {
            return Err(format!(
                "radius {} must be ≥ 1 and weight {} in [0, 1]",
                iw.radius, iw.weight
            ));
        }
    }
    let sum: f64 = list.iter().map(|iw| iw.weight).sum();
    if sum > 1.0 + 1e-12 {
        return Err(format!("the weights sum to {sum}, more than 1"));
    }
    Ok(())
}

impl DffParams {
    /// Replaces the median filter's radius and σ (`m`'s; `None` drops the filter), keeping the
    /// present filter's guard: what `lcdepth solve --median` and the sweep key `dff.median` do.
    pub fn set_median(&mut self, m: Option<MedianParams>) {
        let guard = self.median.and_then(|m| m.near_side);
        self.median = m.map(|m| MedianParams {
            near_side: guard,
            ..m
        });
    }

    /// Sets (or, `None`, drops) the median filter's guard: `--median-guard` and the sweep key
    /// `dff.median_guard`. `Err` if there is no median filter.
    pub fn set_median_guard(&mut self, g: Option<NearSideGuard>) -> Result<(), &'static str> {
        let m = self
            .median
            .as_mut()
            .ok_or("the pipeline has no median filter")?;
        m.near_side = g;
        Ok(())
    }

    /// The paper's pipeline (Xiao et al. 2023 §4, Fig. 8): MLAP with T1 = 20, T2 = 230 and a
    /// 3×3 mean, WTA, guided-filter aggregation (r = 10, ε = 1e-3, gray guide = the frame), WTA,
    /// AIF, then the (reconstructed) Tseng–Wang refinement of D_c.
    pub fn paper() -> Self {
        Self {
            measure: FocusMeasure::paper(),
            aggregation: Some(GuidedFilterParams::paper()),
            subframe: false,
            refine: Some(RefineParams::default()),
            noise: None,
            inner_windows: Vec::new(),
            median: None,
        }
    }

    /// The preset chosen on the DFF benchmark (docs/dff.md, "The solver benchmark"; never on
    /// the paper's two scenes alone): gray-level variance over 5 × 5 windows, guided-filter
    /// aggregation with r = 20 and ε = 0.1 (above the local variance of nearly every window of a
    /// defocused frame, so close to a box mean of FM) mixed with inner windows ρ = 5 of weight
    /// 0.3 and ρ = 10 of weight 0.15 ([`InnerWindow`]), sub-frame Gaussian interpolation, the
    /// noise-aware signal confidence with no confidence where the peak is the sweep's first or
    /// last frame ([`NoiseParams::end_peak_confidence`] = 0), weighting the refinement
    /// (λ = 0.02, r = 1), then one pass of the joint weighted median filter (r = 10,
    /// σ = 10 DN) with the foreground-fattening guard (8 px, 4 frames, weight 0.15;
    /// [`crate::median`]).
    pub fn refined() -> Self {
        Self {
            measure: FocusMeasure::Glva { window_radius: 2 },
            aggregation: Some(GuidedFilterParams {
                radius: 20,
                eps: 0.1,
                ..GuidedFilterParams::paper()
            }),
            subframe: true,
            refine: Some(RefineParams {
                lambda: 0.02,
                ..RefineParams::default()
            }),
            noise: Some(NoiseParams {
                end_peak_confidence: 0.0,
                ..NoiseParams::default()
            }),
            inner_windows: vec![
                InnerWindow {
                    radius: 5,
                    weight: 0.3,
                },
                InnerWindow {
                    radius: 10,
                    weight: 0.15,
                },
            ],
            median: Some(MedianParams {
                radius: 10,
                sigma_dn: 10.0,
                iterations: 1,
                near_side: Some(NearSideGuard {
                    radius: 8,
                    jump: 4.0,
                    weight: 0.15,
                }),
            }),
        }
    }
}

impl Default for DffParams {
    fn default() -> Self {
        Self::paper()
    }
}

/// Progress reports of [`solve`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolveEvent {
    /// `done` of `total` frames folded.
    Frame {
        /// Frames done.
        done: usize,
        /// All frames.
        total: usize,
    },
    /// Refinement iteration `iteration` of at most `max`.
    Refine {
        /// Iterations done.
        iteration: usize,
        /// Iteration limit.
        max: usize,
    },
}

/// Wall-clock time per stage.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Reading frames, focus measure, aggregation, WTA and AIF.
    pub frames_s: f64,
    /// Interpolation and confidence.
    pub finish_s: f64,
    /// Spatial-consistency refinement.
    pub refine_s: f64,
}

/// The solver's output. Depth is z along the optical axis (m), via the frame → focus-distance
/// calibration, and also as a (fractional) frame index.
#[derive(Debug, Clone)]
pub struct DepthResult {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// D: WTA of the raw focus measure (eq. 6), frame index per pixel (`None` if
    /// [`Products::initial_labels`] did not ask for it and nothing else needed the full fold).
    pub label_initial: Option<Vec<u16>>,
    /// D_c: WTA of the aggregated focus measure (eq. 8), frame index per pixel.
    pub label_aggregated: Vec<u16>,
    /// Sub-frame index from Gaussian interpolation of the aggregated focus curve (if enabled).
    pub index_subframe: Option<Vec<f32>>,
    /// Final depth as a fractional frame index (D_c, or interpolated, or refined); with a
    /// rolling shutter, the index of the pixel's row (its depth is that row's focus there).
    pub depth_index: Vec<f32>,
    /// Final depth (m).
    pub depth_m: Vec<f32>,
    /// Confidence in [0, 1] per pixel (`None` if [`Products::confidence`] did not ask for it
    /// and the pipeline does not use it: no refinement, no median filter).
    pub confidence: Option<Vec<f32>>,
    /// All-in-focus image (eq. 9), 8-bit units, in the stack's channel layout.
    pub aif: Frame,
    /// Refinement statistics (if it ran).
    pub refine: Option<RefineStats>,
    /// The noise estimate and what it set (if [`DffParams::noise`] is on).
    pub noise: Option<NoiseEstimate>,
    /// Time per stage.
    pub timing: Timing,
}

/// What [`solve_for`] computes besides the depth, the labels of the FM_c winner and the AIF.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Products {
    /// The per-pixel confidence (computed anyway when the pipeline refines or median-filters,
    /// which weigh by it).
    pub confidence: bool,
    /// D, the labels of the raw-FM winner (eq. 6).
    pub initial_labels: bool,
}

impl Products {
    /// Everything: what [`solve`] computes.
    pub const ALL: Self = Self {
        confidence: true,
        initial_labels: true,
    };
    /// Depth and the AIF alone (with `--no-refine`, the paper pipeline's own product).
    pub const DEPTH_AND_AIF: Self = Self {
        confidence: false,
        initial_labels: false,
    };
}

/// What the noise-aware solver estimated and derived ([`crate::noise`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NoiseEstimate {
    /// Estimated σ of the frames' noise (8-bit units).
    pub sigma: f32,
    /// The focus measure used (MLAP with its noise-aware T1).
    pub measure: FocusMeasure,
    /// The measure's mean response to that noise, F_noise.
    pub floor: f32,
}

/// The [`PixelState`] of pixel `k` of a fold's per-pixel arrays (the whole image's or one
/// band's: the same field names, owned or borrowed).
macro_rules! pixel_state {
    ($s:expr, $k:expr) => {
        PixelState {
            d0_best: $s.d0_best[$k],
            best: $s.best[$k],
            left: $s.left[$k],
            right: $s.right[$k],
            lm1: $s.lm1[$k],
            lm2: $s.lm2[$k],
            prev1: $s.prev1[$k],
            prev2: $s.prev2[$k],
            d0_idx: $s.d0_idx[$k],
            idx: $s.idx[$k],
        }
    };
}

/// Per-pixel running state of the fold (labels as u32, the width of the masks the fold selects
/// with).
#[derive(Debug, Clone, Copy)]
struct PixelState {
    /// Largest raw FM so far (eq. 6).
    d0_best: f32,
    /// Largest FM_c so far (eq. 8).
    best: f32,
    /// FM_c of the frame before the FM_c winner (NaN if none).
    left: f32,
    /// FM_c of the frame after the FM_c winner (NaN until it is folded).
    right: f32,
    /// Largest local maximum of the FM_c curve.
    lm1: f32,
    /// Second largest local maximum of the FM_c curve.
    lm2: f32,
    /// FM_c of the last folded frame.
    prev1: f32,
    /// FM_c of the frame before that.
    prev2: f32,
    /// Frame of `d0_best`.
    d0_idx: u32,
    /// Frame of `best`.
    idx: u32,
}

impl PixelState {
    const INIT: Self = Self {
        d0_best: f32::NEG_INFINITY,
        best: f32::NEG_INFINITY,
        left: f32::NAN,
        right: f32::NAN,
        lm1: f32::NEG_INFINITY,
        lm2: f32::NEG_INFINITY,
        prev1: f32::NAN,
        prev2: f32::NAN,
        d0_idx: 0,
        idx: 0,
    };

    #[inline]
    fn push_local_max(&mut self, v: f32) {
        if v > self.lm1 {
            self.lm2 = self.lm1;
            self.lm1 = v;
        } else if v > self.lm2 {
            self.lm2 = v;
        }
    }

    /// Folds frame `step.index` with FM `f` and FM_c `q` into the state: strict `>` for the
    /// winners, the top-2 local maxima of the FM_c curve, the winner's neighbours. Branch-free
    /// ([`Mask`] selects). Returns "this frame is the new FM_c winner", for the AIF.
    #[inline(always)]
    fn fold(&mut self, step: &FrameStep, f: f32, q: f32) -> Mask {
        let up0 = Mask::of(f > self.d0_best);
        self.d0_best = up0.f32(f, self.d0_best);
        self.d0_idx = up0.u32(step.index, self.d0_idx);
        let v = Mask::of(q.abs() < step.floor).f32(0.0, q);
        let (p1, p2) = (self.prev1, self.prev2);
        // Frame index-1 is a local maximum of the FM_c curve (at index 0, p1 is NaN: never).
        let is_lm = Mask::of(step.first)
            .or(Mask::of(p1 > p2))
            .and(Mask::of(p1 >= v));
        let m = is_lm.f32(p1, f32::NEG_INFINITY);
        let lo = Mask::of(m < self.lm1).f32(m, self.lm1);
        self.lm2 = Mask::of(lo > self.lm2).f32(lo, self.lm2);
        self.lm1 = Mask::of(m > self.lm1).f32(m, self.lm1);
        let r = Mask::of(self.idx == step.prev_index).f32(v, self.right);
        let win = Mask::of(v > self.best);
        self.best = win.f32(v, self.best);
        self.idx = win.u32(step.index, self.idx);
        self.left = win.f32(p1, self.left);
        self.right = win.f32(f32::NAN, r);
        self.prev2 = p1;
        self.prev1 = v;
        win
    }
}

/// A condition as a bit mask: all ones (true) or zero. The fold selects with and/or on the
/// bits instead of branches, so its loops over pixels vectorise.
#[derive(Debug, Clone, Copy)]
struct Mask(u32);

impl Mask {
    #[inline(always)]
    fn of(c: bool) -> Self {
        Self((c as u32).wrapping_neg())
    }
    #[inline(always)]
    fn and(self, other: Self) -> Self {
        Self(self.0 & other.0)
    }
    #[inline(always)]
    fn or(self, other: Self) -> Self {
        Self(self.0 | other.0)
    }
    #[inline(always)]
    fn f32(self, a: f32, b: f32) -> f32 {
        f32::from_bits((a.to_bits() & self.0) | (b.to_bits() & !self.0))
    }
    #[inline(always)]
    fn u32(self, a: u32, b: u32) -> u32 {
        (a & self.0) | (b & !self.0)
    }
}

/// What the per-pixel fold needs to know of the frame being folded.
#[derive(Debug, Clone, Copy)]
struct FrameStep {
    /// Frame index.
    index: u32,
    /// `index − 1` (wrapping: at frame 0 no label equals it).
    prev_index: u32,
    /// Frame 1 (frame 0 counts as a local maximum if it is not below frame 1).
    first: bool,
    /// FM_c values with |v| < floor count as 0.
    floor: f32,
}

impl FrameStep {
    fn new(index: usize, floor: f32) -> Self {
        let index = index as u32;
        Self {
            index,
            prev_index: index.wrapping_sub(1),
            first: index == 1,
            floor,
        }
    }
}

/// Working buffers of one in-flight frame.
#[derive(Default)]
struct Lane {
    frame: Option<Frame>,
    gray: Vec<f32>,
    guide: [Vec<f32>; 3],
    fm: Vec<f32>,
    /// The frame's samples as bytes (8-bit gray frames).
    bytes: Vec<u8>,
    /// n·FM as integers, where the measure has an exact integer form.
    fm_sum: Vec<u16>,
    /// `Some(n)` if this frame took the integer path: FM = `fm_sum / n`, samples in `bytes`
    /// (`fm` and `frame` unused).
    fm_n: Option<u16>,
    /// This 8-bit RGB frame's samples are in `bytes` (FM in `fm`, `frame` unused).
    rgb_bytes: bool,
    q: Vec<f32>,
    /// An inner window's filter output ([`InnerWindow`]).
    q_inner: Vec<f32>,
    /// FM_c values with |v| < floor count as 0.
    floor: f32,
    fs: FocusScratch,
    gs: GfScratch,
}

struct Setup<'a> {
    source: &'a dyn FrameSource,
    /// The focus measure (the parameters' or its noise-aware form).
    measure: FocusMeasure,
    gf: Option<GuidedFilter>,
    /// The inner windows' filters and weights ([`InnerWindow`]).
    inner: Vec<(GuidedFilter, f32)>,
    width: usize,
    height: usize,
    channels: Channels,
}

impl Lane {
    fn process(&mut self, s: &Setup<'_>, index: usize) -> Result<(), DffError> {
        let (w, h) = (s.width, s.height);
        let size_error = |width: usize, height: usize| DffError::FrameSize {
            what: s.source.describe(index),
            index,
            width,
            height,
            expected_width: w,
            expected_height: h,
        };
        self.fm_n = None;
        self.rgb_bytes = false;
        let bytes = s.source.load_u8_into(index, &mut self.bytes)?;
        if let Some((fw, fh, _)) = bytes
            && (fw, fh) != (w, h)
        {
            return Err(size_error(fw, fh));
        }
        self.q.resize(w * h, 0.0);
        self.floor = 0.0;
        match bytes.map(|b| b.2) {
            // 8-bit RGB frames of an RGB stack stay bytes: the luma and the colour guide are
            // taken from them, and the AIF samples are folded from them (the same values as
            // the f32 frame would give).
            Some(Channels::Rgb) if s.channels == Channels::Rgb => {
                self.process_rgb_bytes(s);
                return Ok(());
            }
            // 8-bit gray frames take the exact integer path where the measure has one: the
            // samples stay bytes, FM is kept as the integers n·FM, which also feed the guided
            // filter's integer first pass. FM and the AIF samples are the same as on the float
            // path.
            Some(Channels::Gray) if s.channels == Channels::Gray => {
                self.fm_sum.resize(w * h, 0);
                self.fm_n =
                    s.measure
                        .compute_u8_sums(&self.bytes, w, h, &mut self.fm_sum, &mut self.fs);
            }
            _ => {}
        }
        if let Some(n) = self.fm_n {
            self.aggregate_integer(s, n);
            return Ok(());
        }
        let mut frame = self.frame.take().unwrap_or_else(|| Frame {
            width: 0,
            height: 0,
            channels: s.channels,
            data: Vec::new(),
        });
        if let Some((_, _, ch)) = bytes {
            frame.width = w;
            frame.height = h;
            frame.channels = ch;
            frame.data.clear();
            frame.data.extend(self.bytes.iter().map(|&v| v as f32));
        } else {
            s.source.load_into(index, &mut frame)?;
            if frame.width != w || frame.height != h {
                return Err(size_error(frame.width, frame.height));
            }
        }
        let frame = frame.to_channels(s.channels);
        // Gray frames are their own gray plane; RGB frames get their luma.
        let gray: &[f32] = match frame.channels {
            Channels::Gray => &frame.data,
            Channels::Rgb => {
                frame.gray_into(&mut self.gray);
                &self.gray
            }
        };
        self.fm.resize(w * h, 0.0);
        s.measure.compute(gray, w, h, &mut self.fm, &mut self.fs);
        let color =
            s.gf.as_ref()
                .is_some_and(|g| g.params().guide == GuideKind::Color)
                && frame.channels == Channels::Rgb;
        if color {
            for (c, g) in self.guide.iter_mut().enumerate() {
                g.clear();
                g.extend(frame.data.iter().skip(c).step_by(3));
            }
        }
        let [r, g, b] = &self.guide;
        let guide = color.then_some([r.as_slice(), g.as_slice(), b.as_slice()]);
        self.floor = aggregate(
            s,
            gray,
            guide,
            &self.fm,
            (&mut self.q, &mut self.q_inner),
            &mut self.gs,
        );
        self.frame = Some(frame);
        Ok(())
    }

    /// An 8-bit RGB frame of an RGB stack, kept as bytes in `self.bytes`: its luma, FM, colour
    /// guide and aggregated FM (the same values as the f32 frame would give).
    fn process_rgb_bytes(&mut self, s: &Setup<'_>) {
        let (w, h) = (s.width, s.height);
        self.rgb_bytes = true;
        self.gray.resize(w * h, 0.0);
        let (gray, bytes) = (&mut self.gray[..w * h], &self.bytes[..3 * w * h]);
        lcdepth_simd::run(
            #[inline(always)]
            || {
                for (g, p) in gray.iter_mut().zip(bytes.chunks_exact(3)) {
                    *g = luma_u8([p[0], p[1], p[2]]);
                }
            },
        );
        self.fm.resize(w * h, 0.0);
        s.measure
            .compute(&self.gray, w, h, &mut self.fm, &mut self.fs);
        let color =
            s.gf.as_ref()
                .is_some_and(|g| g.params().guide == GuideKind::Color);
        if color {
            for (c, g) in self.guide.iter_mut().enumerate() {
                g.clear();
                g.extend(self.bytes.iter().skip(c).step_by(3).map(|&v| v as f32));
            }
        }
        let [r, g, b] = &self.guide;
        let guide = color.then_some([r.as_slice(), g.as_slice(), b.as_slice()]);
        self.floor = aggregate(
            s,
            &self.gray,
            guide,
            &self.fm,
            (&mut self.q, &mut self.q_inner),
            &mut self.gs,
        );
    }

    /// An 8-bit gray frame's integer FM sums `self.fm_sum` (= n·FM) aggregated into `self.q`.
    fn aggregate_integer(&mut self, s: &Setup<'_>, n: u16) {
        let inv = 1.0 / n as f32;
        match &s.gf {
            None => {
                for (q, &v) in self.q.iter_mut().zip(&self.fm_sum) {
                    *q = v as f32 * inv;
                }
            }
            Some(gf) => {
                gf.filter_gray_u8(
                    &self.bytes,
                    &self.fm_sum,
                    1.0 / n as f64,
                    &mut self.q,
                    &mut self.gs,
                );
                let outer_w = outer_weight(&s.inner);
                for (j, (inner, wt)) in s.inner.iter().enumerate() {
                    self.q_inner.resize(self.q.len(), 0.0);
                    inner.filter_gray_u8(
                        &self.bytes,
                        &self.fm_sum,
                        1.0 / n as f64,
                        &mut self.q_inner,
                        &mut self.gs,
                    );
                    mix_inner(&mut self.q, &self.q_inner, (j == 0).then_some(outer_w), *wt);
                }
                // As `aggregate`'s `max_abs(FM) · 1e-6` (FM ≥ 0 and n·FM ↦ FM is monotone).
                let max = self.fm_sum.iter().copied().max().unwrap_or(0);
                self.floor = (max as f32 * inv) * 1e-6;
            }
        }
    }

    /// The processed frame's FM and samples, for the fold.
    fn fold_input(&self) -> FoldInput<'_> {
        match self.fm_n {
            Some(n) => FoldInput {
                fm: FmPlane::Sums(&self.fm_sum, 1.0 / n as f32),
                q: &self.q,
                floor: self.floor,
                samples: Samples::U8(&self.bytes),
            },
            None if self.rgb_bytes => FoldInput {
                fm: FmPlane::F32(&self.fm),
                q: &self.q,
                floor: self.floor,
                samples: Samples::U8(&self.bytes),
            },
            None => FoldInput {
                fm: FmPlane::F32(&self.fm),
                q: &self.q,
                floor: self.floor,
                samples: Samples::F32(&self.frame.as_ref().expect("processed lane").data),
            },
        }
    }
}

/// FM_c of one frame on the float path: the guided filter of `fm` with the gray plane (or, with
/// a colour guide, the three colour planes; guide in 8-bit units) into `q`, mixed with the inner
/// window's filter (computed into `q_inner`) if there is one, or `fm` itself without
/// aggregation. Returns the fold's zero floor of FM_c.
fn aggregate(
    s: &Setup<'_>,
    gray: &[f32],
    color: Option<[&[f32]; 3]>,
    fm: &[f32],
    (q, q_inner): (&mut [f32], &mut Vec<f32>),
    gs: &mut GfScratch,
) -> f32 {
    let Some(gf) = s.gf.as_ref() else {
        q.copy_from_slice(fm);
        return 0.0;
    };
    filter(gf, gray, color, fm, q, gs);
    let outer_w = outer_weight(&s.inner);
    for (j, (inner, w)) in s.inner.iter().enumerate() {
        q_inner.resize(q.len(), 0.0);
        filter(inner, gray, color, fm, q_inner, gs);
        mix_inner(q, q_inner, (j == 0).then_some(outer_w), *w);
    }
    // Running sums leave rounding residue where the input is exactly zero (~1e-12 of the
    // local magnitudes in f64, below `F32_RESIDUE` in f32); left alone, WTA would rank frames
    // by that residue. The fold reads |FM_c| < floor as 0. (With inner windows every filter's
    // residue stays below the floor, and so does their convex combination.)
    max_abs(fm)
        * match color {
            Some(_) => 1e-6,
            None => F32_RESIDUE,
        }
}

/// One aggregation filter of `fm` into `q`, with the colour guide or the gray plane. The guide
/// stays in 8-bit units: `gf` was built with ε·255², which gives the same filter as a guide in
/// [0, 1] with ε (q is invariant under I → sI, ε → s²ε).
fn filter(
    gf: &GuidedFilter,
    gray: &[f32],
    color: Option<[&[f32]; 3]>,
    fm: &[f32],
    q: &mut [f32],
    gs: &mut GfScratch,
) {
    match color {
        Some(guide) => gf.filter_color(guide, fm, q, gs),
        None => gf.filter_gray_f32(gray, fm, q, gs),
    }
}

/// The outer filter's weight 1 − Σ_j w_j ([`InnerWindow`]).
fn outer_weight(inner: &[(GuidedFilter, f32)]) -> f32 {
    1.0 - inner.iter().map(|(_, w)| w).sum::<f32>()
}

/// One term of the mixture ([`InnerWindow`]): `q ← outer·q + w·inner` for the first inner
/// window (`Some(outer)`, the outer weight), `q ← q + w·inner` for the others.
fn mix_inner(q: &mut [f32], inner: &[f32], outer: Option<f32>, w: f32) {
    match outer {
        Some(o) => {
            for (q, &v) in q.iter_mut().zip(inner) {
                *q = o * *q + w * v;
            }
        }
        None => {
            for (q, &v) in q.iter_mut().zip(inner) {
                *q += w * v;
            }
        }
    }
}

/// FM of one frame: f32 values, or integers n·FM with the factor 1/n.
#[derive(Clone, Copy)]
enum FmPlane<'a> {
    F32(&'a [f32]),
    Sums(&'a [u16], f32),
}

/// The samples of one frame (channels interleaved): f32, or 8-bit gray.
#[derive(Clone, Copy)]
enum Samples<'a> {
    F32(&'a [f32]),
    U8(&'a [u8]),
}

/// What the fold needs of one frame: FM, FM_c, FM_c's zero floor, the samples.
#[derive(Clone, Copy)]
struct FoldInput<'a> {
    fm: FmPlane<'a>,
    q: &'a [f32],
    floor: f32,
    samples: Samples<'a>,
}

/// A plane element the gray fold reads as f32 (exactly).
trait Sample: Copy {
    fn value(self) -> f32;
}

impl Sample for f32 {
    #[inline(always)]
    fn value(self) -> f32 {
        self
    }
}

impl Sample for u16 {
    #[inline(always)]
    fn value(self) -> f32 {
        self as f32
    }
}

impl Sample for u8 {
    #[inline(always)]
    fn value(self) -> f32 {
        self as f32
    }
}

/// Largest |v| (eight independent lanes, so that it vectorises).
fn max_abs(v: &[f32]) -> f32 {
    let mut m = [0.0f32; 8];
    let chunks = v.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for j in 0..8 {
            m[j] = if c[j].abs() > m[j] { c[j].abs() } else { m[j] };
        }
    }
    let mut out = rest
        .iter()
        .fold(0.0f32, |a, x| if x.abs() > a { x.abs() } else { a });
    for x in m {
        if x > out {
            out = x;
        }
    }
    out
}

/// Rows per parallel chunk of the fold (any value gives the same result).
const FOLD_ROWS: usize = 8;

/// The fold's per-pixel running state, one plane per field of [`PixelState`] (so that the
/// fold vectorises).
struct FoldState {
    d0_best: Vec<f32>,
    best: Vec<f32>,
    left: Vec<f32>,
    right: Vec<f32>,
    lm1: Vec<f32>,
    lm2: Vec<f32>,
    prev1: Vec<f32>,
    prev2: Vec<f32>,
    d0_idx: Vec<u32>,
    idx: Vec<u32>,
}

/// One band of pixels of [`FoldState`], and their AIF samples (`nc` per pixel, of type `A`).
struct FoldBand<'a, A> {
    d0_best: &'a mut [f32],
    best: &'a mut [f32],
    left: &'a mut [f32],
    right: &'a mut [f32],
    lm1: &'a mut [f32],
    lm2: &'a mut [f32],
    prev1: &'a mut [f32],
    prev2: &'a mut [f32],
    d0_idx: &'a mut [u32],
    idx: &'a mut [u32],
    aif: &'a mut [A],
}

impl FoldState {
    fn new(len: usize) -> Self {
        let i = PixelState::INIT;
        Self {
            d0_best: vec![i.d0_best; len],
            best: vec![i.best; len],
            left: vec![i.left; len],
            right: vec![i.right; len],
            lm1: vec![i.lm1; len],
            lm2: vec![i.lm2; len],
            prev1: vec![i.prev1; len],
            prev2: vec![i.prev2; len],
            d0_idx: vec![i.d0_idx; len],
            idx: vec![i.idx; len],
        }
    }

    /// Consecutive bands of `chunk` pixels (the last one may be shorter); `aif` has `nc`
    /// samples per pixel.
    fn bands<'a, A>(
        &'a mut self,
        aif: &'a mut [A],
        chunk: usize,
        nc: usize,
    ) -> Vec<FoldBand<'a, A>> {
        let mut rest = FoldBand {
            d0_best: &mut self.d0_best,
            best: &mut self.best,
            left: &mut self.left,
            right: &mut self.right,
            lm1: &mut self.lm1,
            lm2: &mut self.lm2,
            prev1: &mut self.prev1,
            prev2: &mut self.prev2,
            d0_idx: &mut self.d0_idx,
            idx: &mut self.idx,
            aif,
        };
        let mut out = Vec::new();
        while rest.len() > chunk {
            let (band, tail) = rest.split_at(chunk, nc);
            out.push(band);
            rest = tail;
        }
        out.push(rest);
        out
    }

    #[inline(always)]
    fn pixel(&self, k: usize) -> PixelState {
        pixel_state!(self, k)
    }

    /// Pixels in the image.
    fn len(&self) -> usize {
        self.best.len()
    }

    /// Counts the last folded frame as a local maximum of each pixel's FM_c curve where it is
    /// above the frame before it (the fold only sees a local maximum once the next frame is
    /// folded).
    fn last_frame(&mut self) {
        let (lm1, lm2) = (&mut self.lm1, &mut self.lm2);
        for (((&p1, &p2), l1), l2) in self.prev1.iter().zip(&self.prev2).zip(lm1).zip(lm2) {
            if p1 > p2 {
                let mut s = PixelState {
                    lm1: *l1,
                    lm2: *l2,
                    ..PixelState::INIT
                };
                s.push_local_max(p1);
                (*l1, *l2) = (s.lm1, s.lm2);
            }
        }
    }
}

impl<'a, A> FoldBand<'a, A> {
    /// Pixels in the band.
    fn len(&self) -> usize {
        self.best.len()
    }

    /// The first `mid` pixels and the rest.
    fn split_at(self, mid: usize, nc: usize) -> (Self, Self) {
        let (d0_best, d0_best_r) = self.d0_best.split_at_mut(mid);
        let (best, best_r) = self.best.split_at_mut(mid);
        let (left, left_r) = self.left.split_at_mut(mid);
        let (right, right_r) = self.right.split_at_mut(mid);
        let (lm1, lm1_r) = self.lm1.split_at_mut(mid);
        let (lm2, lm2_r) = self.lm2.split_at_mut(mid);
        let (prev1, prev1_r) = self.prev1.split_at_mut(mid);
        let (prev2, prev2_r) = self.prev2.split_at_mut(mid);
        let (d0_idx, d0_idx_r) = self.d0_idx.split_at_mut(mid);
        let (idx, idx_r) = self.idx.split_at_mut(mid);
        let (aif, aif_r) = self.aif.split_at_mut(mid * nc);
        let head = FoldBand {
            d0_best,
            best,
            left,
            right,
            lm1,
            lm2,
            prev1,
            prev2,
            d0_idx,
            idx,
            aif,
        };
        let tail = FoldBand {
            d0_best: d0_best_r,
            best: best_r,
            left: left_r,
            right: right_r,
            lm1: lm1_r,
            lm2: lm2_r,
            prev1: prev1_r,
            prev2: prev2_r,
            d0_idx: d0_idx_r,
            idx: idx_r,
            aif: aif_r,
        };
        (head, tail)
    }

    #[inline(always)]
    fn get(&self, k: usize) -> PixelState {
        pixel_state!(self, k)
    }

    #[inline(always)]
    fn set(&mut self, k: usize, s: PixelState) {
        self.d0_best[k] = s.d0_best;
        self.best[k] = s.best;
        self.left[k] = s.left;
        self.right[k] = s.right;
        self.lm1[k] = s.lm1;
        self.lm2[k] = s.lm2;
        self.prev1[k] = s.prev1;
        self.prev2[k] = s.prev2;
        self.d0_idx[k] = s.d0_idx;
        self.idx[k] = s.idx;
    }

    /// The same band with every plane cut to exactly `n` pixels (so that a loop over `0..n`
    /// needs no bounds checks).
    #[inline(always)]
    fn first(&mut self, n: usize, nc: usize) -> FoldBand<'_, A> {
        FoldBand {
            d0_best: &mut self.d0_best[..n],
            best: &mut self.best[..n],
            left: &mut self.left[..n],
            right: &mut self.right[..n],
            lm1: &mut self.lm1[..n],
            lm2: &mut self.lm2[..n],
            prev1: &mut self.prev1[..n],
            prev2: &mut self.prev2[..n],
            d0_idx: &mut self.d0_idx[..n],
            idx: &mut self.idx[..n],
            aif: &mut self.aif[..n * nc],
        }
    }
}

/// The AIF samples of the fold (channels interleaved): bytes while every folded frame's
/// samples are bytes, else f32 (8-bit units either way; the same values).
enum AifPlane {
    U8(Vec<u8>),
    F32(Vec<f32>),
}

impl AifPlane {
    /// The samples as f32 (exact), written into `buf` (cleared; its allocation reused) for byte ones.
    fn into_f32(self, mut buf: Vec<f32>) -> Vec<f32> {
        match self {
            Self::U8(v) => {
                buf.clear();
                buf.extend(v.iter().map(|&b| f32::from(b)));
                buf
            }
            Self::F32(v) => v,
        }
    }

    /// Turns byte samples into f32 ones, before a frame with f32 samples is folded.
    fn widen(&mut self) {
        if let Self::U8(v) = self {
            *self = Self::F32(v.iter().map(|&b| f32::from(b)).collect());
        }
    }
}

/// The fold's per-pixel state: all of it, or only the FM_c winner (value and frame) where
/// nothing else is needed ([`Products`]).
enum Folded {
    Full(FoldState),
    Wta { best: Vec<f32>, idx: Vec<u32> },
}

/// Folds frames `start..start + lanes.len()` (in that order) into the per-pixel state, in one
/// pass over the state.
fn fold(
    state: &mut Folded,
    aif: &mut AifPlane,
    lanes: &[Lane],
    start: usize,
    width: usize,
    nc: usize,
) {
    let frames: Vec<FoldInput<'_>> = lanes.iter().map(Lane::fold_input).collect();
    if frames.iter().any(|f| matches!(f.samples, Samples::F32(_))) {
        aif.widen();
    }
    let chunk = FOLD_ROWS * width;
    match (state, aif) {
        (Folded::Full(st), AifPlane::U8(a)) => fold_bands(st, a, &frames, start, chunk, nc),
        (Folded::Full(st), AifPlane::F32(a)) => fold_bands(st, a, &frames, start, chunk, nc),
        (Folded::Wta { best, idx }, AifPlane::U8(a)) => {
            fold_wta(best, idx, a, &frames, start, chunk, nc)
        }
        (Folded::Wta { best, idx }, AifPlane::F32(a)) => {
            fold_wta(best, idx, a, &frames, start, chunk, nc)
        }
    }
}

/// [`fold`] of the whole state into AIF samples of type `A`.
fn fold_bands<A: AifSample>(
    state: &mut FoldState,
    aif: &mut [A],
    frames: &[FoldInput<'_>],
    start: usize,
    chunk: usize,
    nc: usize,
) {
    state
        .bands(aif, chunk, nc)
        .into_par_iter()
        .enumerate()
        // The winner mask of each of the band's AIF samples for one frame (every entry is
        // written before it is read; one buffer per rayon job, not per band).
        .for_each_init(Vec::new, |wins, (c, mut band)| {
            let r = c * chunk..c * chunk + band.len();
            wins.resize(nc * band.len(), 0);
            // Frame-major inside the band: the band's state stays in cache across the chunk.
            for (j, f) in frames.iter().enumerate() {
                let step = FrameStep::new(start + j, f.floor);
                let q = &f.q[r.clone()];
                match f.fm {
                    FmPlane::F32(fm) => {
                        let fm = &fm[r.clone()];
                        lcdepth_simd::run(
                            #[inline(always)]
                            || fold_state(&mut band, step, fm, 1.0, q, nc, wins),
                        );
                    }
                    FmPlane::Sums(fm, scale) => {
                        let fm = &fm[r.clone()];
                        lcdepth_simd::run(
                            #[inline(always)]
                            || fold_state(&mut band, step, fm, scale, q, nc, wins),
                        );
                    }
                }
                pick_aif(band.aif, f.samples, r.clone(), nc, wins);
            }
        });
}

/// [`fold`] of the FM_c winner alone into AIF samples of type `A`: the same winners, labels and
/// AIF as the whole state's fold ([`PixelState::fold`]).
fn fold_wta<A: AifSample>(
    best: &mut [f32],
    idx: &mut [u32],
    aif: &mut [A],
    frames: &[FoldInput<'_>],
    start: usize,
    chunk: usize,
    nc: usize,
) {
    best.par_chunks_mut(chunk)
        .zip(idx.par_chunks_mut(chunk))
        .zip(aif.par_chunks_mut(chunk * nc))
        .enumerate()
        .for_each_init(Vec::new, |wins, (c, ((best, idx), aif))| {
            let n = best.len();
            let r = c * chunk..c * chunk + n;
            wins.resize(nc * n, 0);
            for (j, f) in frames.iter().enumerate() {
                let step = FrameStep::new(start + j, f.floor);
                let q = &f.q[r.clone()];
                // The kernel's pixels (8-bit RGB samples into byte AIF samples), then the rest.
                let done = match f.samples {
                    Samples::U8(d) if nc == 3 => {
                        A::wta_rgb8(best, &mut idx[..n], q, step, &d[3 * r.start..], aif)
                    }
                    _ => 0,
                };
                if done == n {
                    continue;
                }
                let rest = r.start + done..r.end;
                lcdepth_simd::run(
                    #[inline(always)]
                    || {
                        wta_state(
                            &mut best[done..],
                            &mut idx[done..n],
                            step,
                            &q[done..],
                            nc,
                            wins,
                        )
                    },
                );
                pick_aif(&mut aif[done * nc..], f.samples, rest, nc, wins);
            }
        });
}

/// The FM_c winner's part of [`PixelState::fold`] for one frame and one band, with the winner
/// masks as [`fold_state`] writes them.
#[inline(always)]
fn wta_state(
    best: &mut [f32],
    idx: &mut [u32],
    step: FrameStep,
    q: &[f32],
    nc: usize,
    wins: &mut [u32],
) {
    let n = best.len();
    let (idx, q) = (&mut idx[..n], &q[..n]);
    // Two loops rather than one closure: the closure would not be inlined (nor vectorised).
    if nc == 3 {
        for (k, w) in wins[..3 * n].chunks_exact_mut(3).enumerate() {
            let v = Mask::of(q[k].abs() < step.floor).f32(0.0, q[k]);
            let win = Mask::of(v > best[k]);
            best[k] = win.f32(v, best[k]);
            idx[k] = win.u32(step.index, idx[k]);
            w.copy_from_slice(&[win.0; 3]);
        }
    } else {
        for (k, w) in wins[..n].iter_mut().enumerate() {
            let v = Mask::of(q[k].abs() < step.floor).f32(0.0, q[k]);
            let win = Mask::of(v > best[k]);
            best[k] = win.f32(v, best[k]);
            idx[k] = win.u32(step.index, idx[k]);
            *w = win.0;
        }
    }
}

/// The AIF part of the fold: one frame's `samples` of the band's pixels `r` (`nc` per pixel)
/// into `aif` where their winner mask `wins` is set.
fn pick_aif<A: AifSample>(
    aif: &mut [A],
    samples: Samples<'_>,
    r: std::ops::Range<usize>,
    nc: usize,
    wins: &[u32],
) {
    let s = r.start * nc..r.end * nc;
    match samples {
        Samples::U8(d) => {
            let d = &d[s];
            lcdepth_simd::run(
                #[inline(always)]
                || A::pick_u8(aif, d, wins),
            );
        }
        Samples::F32(d) => {
            let d = &d[s];
            lcdepth_simd::run(
                #[inline(always)]
                || A::pick_f32(aif, d, wins),
            );
        }
    }
}

/// Folds one frame's FM (`fm[k] · fm_scale`; `fm_scale` = 1 for f32 planes, read exactly as on
/// the float path) and FM_c into one band, pixel by pixel ([`PixelState::fold`]), and writes
/// each pixel's winner mask (all ones: this frame is its new FM_c winner) `nc` times into `wins`,
/// one per AIF sample. Called through [`lcdepth_simd::run`] (the loop vectorises).
#[inline(always)]
fn fold_state<F: Sample, A>(
    band: &mut FoldBand<'_, A>,
    step: FrameStep,
    fm: &[F],
    fm_scale: f32,
    q: &[f32],
    nc: usize,
    wins: &mut [u32],
) {
    let n = band.len();
    let (fm, q) = (&fm[..n], &q[..n]);
    let mut b = band.first(n, nc);
    if nc == 3 {
        for (k, w) in wins[..3 * n].chunks_exact_mut(3).enumerate() {
            let mut s = b.get(k);
            let win = s.fold(&step, fm[k].value() * fm_scale, q[k]);
            b.set(k, s);
            w.copy_from_slice(&[win.0; 3]);
        }
    } else {
        for (k, w) in wins[..n].iter_mut().enumerate() {
            let mut s = b.get(k);
            let win = s.fold(&step, fm[k].value() * fm_scale, q[k]);
            b.set(k, s);
            *w = win.0;
        }
    }
}

/// An AIF sample type of the fold: takes a frame's sample where its winner mask is set (a loop
/// over samples, which vectorises; [`lcdepth_simd::run`]).
trait AifSample: Copy + Send {
    /// `aif[i] ← data[i]` where `wins[i]` is set (all ones), for byte samples.
    fn pick_u8(aif: &mut [Self], data: &[u8], wins: &[u32]);
    /// The same for f32 samples.
    fn pick_f32(aif: &mut [Self], data: &[f32], wins: &[u32]);
    /// [`wta_state`] and [`pick_aif`] of 8-bit RGB samples `rgb` in one pass, for the pixels
    /// that [`lcdepth_simd::wta::wta_rgb8`] takes (none for f32 AIF samples); returns how
    /// many pixels, from the first, it did.
    fn wta_rgb8(
        _best: &mut [f32],
        _idx: &mut [u32],
        _q: &[f32],
        _step: FrameStep,
        _rgb: &[u8],
        _aif: &mut [Self],
    ) -> usize {
        0
    }
}

impl AifSample for u8 {
    #[inline(always)]
    fn pick_u8(aif: &mut [u8], data: &[u8], wins: &[u32]) {
        for ((a, &d), &m) in aif.iter_mut().zip(data).zip(wins) {
            let m = m as u8;
            *a = (d & m) | (*a & !m);
        }
    }
    fn pick_f32(_: &mut [u8], _: &[f32], _: &[u32]) {
        unreachable!("the fold widens byte AIF samples before it folds f32 ones")
    }
    fn wta_rgb8(
        best: &mut [f32],
        idx: &mut [u32],
        q: &[f32],
        step: FrameStep,
        rgb: &[u8],
        aif: &mut [u8],
    ) -> usize {
        lcdepth_simd::wta::wta_rgb8(best, idx, q, step.floor, step.index, rgb, aif)
    }
}

impl AifSample for f32 {
    #[inline(always)]
    fn pick_u8(aif: &mut [f32], data: &[u8], wins: &[u32]) {
        for ((a, &d), &m) in aif.iter_mut().zip(data).zip(wins) {
            *a = Mask(m).f32(f32::from(d), *a);
        }
    }
    #[inline(always)]
    fn pick_f32(aif: &mut [f32], data: &[f32], wins: &[u32]) {
        for ((a, &d), &m) in aif.iter_mut().zip(data).zip(wins) {
            *a = Mask(m).f32(d, *a);
        }
    }
}

/// Gaussian fit through three samples (x_i, F_i) of a focus curve (Nayar & Nakagawa 1994;
/// non-uniform spacing as in Pertuz's `gauss3P`): returns the peak position μ, or `None` if the
/// log-curve is not concave.
pub fn gaussian_peak(x: [f64; 3], f: [f64; 3]) -> Option<f64> {
    if f.iter().any(|v| !(*v > 0.0)) {
        return None;
    }
    // Centre on x2 for conditioning.
    let (x1, x3) = (x[0] - x[1], x[2] - x[1]);
    let y = f.map(f64::ln);
    let (y1, y2, y3) = (y[0], y[1], y[2]);
    // y = a + b·x + c·x² through (x1,y1), (0,y2), (x3,y3).
    let den = x1 * x3 * (x1 - x3);
    if den == 0.0 {
        return None;
    }
    let c = ((y1 - y2) * x3 - (y3 - y2) * x1) / den;
    let b = ((y3 - y2) * x1 * x1 - (y1 - y2) * x3 * x3) / den;
    if !(c < 0.0) {
        return None;
    }
    let mu = -b / (2.0 * c) + x[1];
    mu.is_finite().then_some(mu)
}

/// Checks the stack, the calibration and the parameters; returns the frame count.
fn check_inputs(
    source: &dyn FrameSource,
    calibration: &FocusCalibration,
    params: &DffParams,
) -> Result<usize, DffError> {
    let k = source.len();
    if k < 3 {
        return Err(DffError::TooFewFrames {
            what: "stack".into(),
            count: k,
            min: 3,
        });
    }
    if k > u16::MAX as usize {
        return Err(DffError::param(
            "frames",
            format!("{k} frames, at most {} supported", u16::MAX),
        ));
    }
    if calibration.len() != k {
        return Err(DffError::Focus {
            what: "focus distances".into(),
            message: format!("{} distances for {k} frames", calibration.len()),
        });
    }
    let (width, height) = source.size();
    if width == 0 || height == 0 {
        return Err(DffError::param("frames", "empty frame size"));
    }
    if let Some(rows) = calibration.rows()
        && rows != height
    {
        return Err(DffError::Focus {
            what: "row focus distances".into(),
            message: format!("{rows} rows for frames of {height} rows"),
        });
    }
    if let Some(g) = &params.aggregation
        && !(g.eps > 0.0 && g.eps.is_finite())
    {
        return Err(DffError::param(
            "gf eps",
            format!("{} must be finite and > 0", g.eps),
        ));
    }
    if !params.inner_windows.is_empty() {
        if params.aggregation.is_none() {
            return Err(DffError::param(
                "inner window",
                "needs the guided-filter aggregation",
            ));
        }
        check_inner_windows(&params.inner_windows)
            .map_err(|m| DffError::param("inner window", m))?;
    }
    if let Some(m) = &params.median {
        m.check().map_err(|e| DffError::param("median", e))?;
    }
    if let Some(r) = &params.refine
        && !(r.eps > 0.0 && r.eps.is_finite() && r.lambda >= 0.0 && r.lambda.is_finite())
    {
        return Err(DffError::param(
            "refine",
            "eps must be > 0 and lambda ≥ 0, both finite",
        ));
    }
    Ok(k)
}

impl<'a> Setup<'a> {
    fn new(source: &'a dyn FrameSource, params: &DffParams, measure: FocusMeasure) -> Self {
        let (width, height) = source.size();
        // The guide stays in 8-bit units: ε·255² (see `filter`).
        let filter = |g: GuidedFilterParams| {
            GuidedFilter::new(
                width,
                height,
                GuidedFilterParams {
                    eps: g.eps * 255.0 * 255.0,
                    ..g
                },
            )
        };
        Self {
            source,
            measure,
            gf: params.aggregation.map(filter),
            inner: match params.aggregation {
                None => Vec::new(),
                Some(g) => params
                    .inner_windows
                    .iter()
                    .map(|iw| {
                        let inner = GuidedFilterParams {
                            radius: iw.radius,
                            ..g
                        };
                        (filter(inner), iw.weight as f32)
                    })
                    .collect(),
            },
            width,
            height,
            channels: source.channels(),
        }
    }
}

/// Processes and folds all `k` frames in index order, several in flight at a time; returns
/// every pixel's final state (`full`: all of it, the last frame counted as a possible local
/// maximum, [`FoldState::last_frame`]; else the FM_c winner alone) and the AIF samples.
fn fold_stack(
    s: &Setup<'_>,
    k: usize,
    full: bool,
    progress: &mut dyn FnMut(SolveEvent),
) -> Result<(Folded, Vec<f32>), DffError> {
    let len = s.width * s.height;
    let nc = s.channels.count();
    let mut fold_state = if full {
        Folded::Full(FoldState::new(len))
    } else {
        Folded::Wta {
            best: vec![PixelState::INIT.best; len],
            idx: vec![PixelState::INIT.idx; len],
        }
    };
    let mut aif = AifPlane::U8(vec![0; len * nc]);
    // Frames in flight per chunk: enough to keep every thread busy and to fold several frames
    // per pass over the state. Any value gives the same result.
    let threads = rayon::current_num_threads();
    let lanes_n = if full {
        (2 * threads).clamp(2, 16)
    } else {
        // The winner's state is small: one frame per thread per pass is cheaper than more
        // lanes' buffers.
        threads.clamp(1, 16)
    }
    .min(k);
    let mut lanes: Vec<Lane> = (0..lanes_n).map(|_| Lane::default()).collect();
    let mut start = 0;
    while start < k {
        let n = lanes_n.min(k - start);
        let results: Vec<Result<(), DffError>> = lanes[..n]
            .par_iter_mut()
            .enumerate()
            .map(|(j, lane)| lane.process(s, start + j))
            .collect();
        for r in results {
            r?;
        }
        fold(&mut fold_state, &mut aif, &lanes[..n], start, s.width, nc);
        for j in 0..n {
            progress(SolveEvent::Frame {
                done: start + j + 1,
                total: k,
            });
        }
        start += n;
    }
    // A lane's FM_c plane holds the f32 AIF samples (grown where it is too small: its mapped
    // pages are kept).
    let buf = lanes
        .iter_mut()
        .map(|l| std::mem::take(&mut l.q))
        .max_by_key(Vec::capacity)
        .unwrap_or_default();
    drop(lanes);
    if let Folded::Full(st) = &mut fold_state {
        st.last_frame();
    }
    Ok((fold_state, aif.into_f32(buf)))
}

/// One pixel's sub-frame index (the winning frame, or its Gaussian-interpolated peak when
/// `subframe`) and the curvature of its log focus curve at the winner; `row` is the pixel's
/// image row, whose focus vergences `verg` are.
fn interpolate(
    s: &PixelState,
    calibration: &FocusCalibration,
    row: usize,
    k: usize,
    subframe: bool,
) -> (f32, f32) {
    let verg = calibration.row_vergence_dpt(row);
    let m = s.idx as usize;
    let f0 = s.best as f64;
    if !(f0 > 0.0) {
        return (m as f32, 0.0);
    }
    let floor = f0 * 1e-3;
    let l0 = f0.ln();
    let side = |v: f32| (v as f64).max(floor).ln();
    if m == 0 || m == k - 1 {
        let nb = if m == 0 { s.right } else { s.left };
        return (m as f32, (2.0 * (l0 - side(nb))) as f32);
    }
    let (fl, fr) = ((s.left as f64).max(floor), (s.right as f64).max(floor));
    let curv = 2.0 * l0 - fl.ln() - fr.ln();
    let mut t = m as f64;
    if subframe && let Some(mu) = gaussian_peak([verg[m - 1], verg[m], verg[m + 1]], [fl, f0, fr]) {
        // Keep the peak between the two neighbouring frames.
        t = if (mu - verg[m]) * (verg[m - 1] - verg[m]) > 0.0 {
            calibration.index_between_row(row, mu, m, m - 1)
        } else {
            calibration.index_between_row(row, mu, m, m + 1)
        };
    }
    (t as f32, curv as f32)
}

/// Confidence per pixel: curvature over its median κ (clamped to [0, 1]) times how much the
/// best local maximum stands out of the second; with a noise estimate, times the signal
/// confidence of the peak against the noise floor ([`noise::signal_confidence`]) and, where the
/// peak is the first or last of the `k` frames, [`NoiseParams::end_peak_confidence`].
fn confidence(
    state: &FoldState,
    per_px: &[(f32, f32)],
    noise: Option<(NoiseEstimate, NoiseParams)>,
    k: usize,
) -> Vec<f32> {
    let mut curvs: Vec<f32> = per_px
        .iter()
        .map(|p| p.1)
        .filter(|c| *c > 0.0 && c.is_finite())
        .collect();
    let kappa = if curvs.is_empty() {
        1.0
    } else {
        let mid = curvs.len() / 2;
        *curvs.select_nth_unstable_by(mid, f32::total_cmp).1
    };
    per_px
        .par_iter()
        .enumerate()
        .map(|(i, &(_, curv))| {
            let s = state.pixel(i);
            if !(s.best > 0.0) || !(s.lm1 > 0.0) {
                return 0.0;
            }
            let ratio = (1.0 - s.lm2.max(0.0) / s.lm1).clamp(0.0, 1.0);
            let signal = noise.map_or(1.0, |(n, np)| {
                let end = if s.idx == 0 || s.idx as usize == k - 1 {
                    np.end_peak_confidence
                } else {
                    1.0
                };
                end * noise::signal_confidence(s.best, n.floor, np.confidence_full_snr)
            });
            (curv / kappa).clamp(0.0, 1.0) * ratio * signal
        })
        .collect()
}

/// The refinement's guide features of the AIF (8-bit units → [0, 1]): its three colour planes
/// with a colour guide and an RGB stack, else its gray plane.
fn refine_features(aif: &Frame, guide: GuideKind) -> Vec<Vec<f32>> {
    if guide == GuideKind::Color && aif.channels == Channels::Rgb {
        (0..3)
            .map(|c| {
                aif.data
                    .iter()
                    .skip(c)
                    .step_by(3)
                    .map(|v| v / 255.0)
                    .collect()
            })
            .collect()
    } else {
        let mut g = Vec::new();
        aif.gray_into(&mut g);
        vec![g.iter().map(|v| v / 255.0).collect()]
    }
}

/// Which way the frame index runs in depth, from the first and the last frame's focus
/// distances, for the median filter's guard; `None` without focus distances
/// ([`FocusCalibration::is_relative`]) or if both are equal.
fn farther(calibration: &FocusCalibration) -> Option<Farther> {
    if calibration.is_relative() {
        return None;
    }
    let z = calibration.focus_distance_m();
    let (first, last) = (*z.first()?, *z.last()?);
    if last > first {
        Some(Farther::HigherIndex)
    } else if last < first {
        Some(Farther::LowerIndex)
    } else {
        None
    }
}

/// The spatial-consistency refinement of the depth `d0` (frame index) of a `k`-frame stack,
/// clamped to the frames.
fn refine_depth(
    aif: &Frame,
    d0: &[f32],
    confidence: &[f32],
    rp: &RefineParams,
    k: usize,
    progress: &mut dyn FnMut(SolveEvent),
) -> (Vec<f32>, RefineStats) {
    let planes = refine_features(aif, rp.guide);
    let feats = if planes.len() == 3 {
        Features::Color([&planes[0], &planes[1], &planes[2]])
    } else {
        Features::Gray(&planes[0])
    };
    let max = rp.max_iterations;
    let (d, stats) = tseng::refine(
        aif.width,
        aif.height,
        feats,
        d0,
        confidence,
        rp,
        &mut |it| progress(SolveEvent::Refine { iteration: it, max }),
    );
    let hi = (k - 1) as f32;
    (d.into_iter().map(|v| v.clamp(0.0, hi)).collect(), stats)
}

/// The stack's noise ([`noise::stack_sigma`] of [`noise::estimate_sigma`] on the gray planes
/// of a few frames spread over the sweep), `measure`'s noise-aware form and its noise floor.
fn estimate_noise(
    source: &dyn FrameSource,
    measure: FocusMeasure,
    np: &NoiseParams,
    k: usize,
) -> Result<NoiseEstimate, DffError> {
    let picks = noise::sample_indices(k, np.sample_frames);
    let sigmas = picks
        .par_iter()
        .map(|&i| {
            let f = source.load(i)?;
            let mut gray = Vec::new();
            let g: &[f32] = match f.channels {
                Channels::Gray => &f.data,
                Channels::Rgb => {
                    f.gray_into(&mut gray);
                    &gray
                }
            };
            Ok(noise::estimate_sigma(g, f.width, f.height))
        })
        .collect::<Result<Vec<f32>, DffError>>()?;
    let sigma = noise::stack_sigma(sigmas);
    let measure = noise::noise_aware_measure(measure, np, sigma);
    Ok(NoiseEstimate {
        sigma,
        measure,
        floor: noise::noise_floor(measure, sigma),
    })
}

/// Bytes per pixel the solver holds (a lower bound): the per-pixel focus state, the AIF
/// (3 × f32), depth, index and confidence (f32 each) and their interpolation (2 × f32).
const SOLVER_PIXEL_BYTES: u64 = 32 + 12 + 12 + 8;

/// Runs the pipeline on `source` with the focus distances of `calibration`: one per frame, or
/// with a rolling shutter one per row of every frame (row r's frame index, sub-frame
/// interpolation included, maps to depth through row r's distances). Computes every product
/// ([`Products::ALL`]); [`solve_for`] computes only some.
pub fn solve(
    source: &dyn FrameSource,
    calibration: &FocusCalibration,
    params: &DffParams,
    progress: &mut dyn FnMut(SolveEvent),
) -> Result<DepthResult, DffError> {
    solve_for(source, calibration, params, Products::ALL, progress)
}

/// [`solve`], computing of the confidence and the raw-FM labels only what `products` asks
/// for and what the pipeline itself uses. Without either, and without sub-frame
/// interpolation, the fold keeps only the FM_c winner per pixel: less state to update per
/// frame, and the same depth, labels D_c and AIF.
pub fn solve_for(
    source: &dyn FrameSource,
    calibration: &FocusCalibration,
    params: &DffParams,
    products: Products,
    progress: &mut dyn FnMut(SolveEvent),
) -> Result<DepthResult, DffError> {
    let k = check_inputs(source, calibration, params)?;
    // The refinement and the median filter weigh by the confidence.
    let want_confidence = products.confidence || params.refine.is_some() || params.median.is_some();
    let full = want_confidence || products.initial_labels || params.subframe;
    let t0 = Instant::now();
    let noise_est = match &params.noise {
        Some(np) => Some(estimate_noise(source, params.measure, np, k)?),
        None => None,
    };
    let measure = noise_est.map_or(params.measure, |n| n.measure);
    let setup = Setup::new(source, params, measure);
    let (width, height, channels) = (setup.width, setup.height, setup.channels);
    lcdepth_io::budget::check(
        &format!("the solver's state for {width}×{height} px frames"),
        lcdepth_io::budget::product(&[width as u64, height as u64, SOLVER_PIXEL_BYTES]),
        "the frame size (crop or bin the frames)",
    )?;
    let (state, aif) = fold_stack(&setup, k, full, progress)?;
    let frames_s = t0.elapsed().as_secs_f64();

    // Interpolation, curvature and confidence.
    let t1 = Instant::now();
    // Planes of the winner-only fold's state, free once its labels are taken: their
    // allocations (pages already mapped) hold the per-pixel outputs below.
    let mut spare: Vec<Vec<f32>> = Vec::new();
    let (label_initial, label_aggregated, index_subframe, confidence) = match state {
        Folded::Full(state) => {
            let per_px: Vec<(f32, f32)> = (0..state.len())
                .into_par_iter()
                .map(|i| interpolate(&state.pixel(i), calibration, i / width, k, params.subframe))
                .collect();
            let confidence = want_confidence
                .then(|| confidence(&state, &per_px, noise_est.zip(params.noise), k));
            let label_initial: Vec<u16> = state.d0_idx.iter().map(|&v| v as u16).collect();
            let label_aggregated: Vec<u16> = state.idx.iter().map(|&v| v as u16).collect();
            drop(state);
            let index_subframe: Option<Vec<f32>> = params
                .subframe
                .then(|| per_px.iter().map(|p| p.0).collect());
            (
                Some(label_initial),
                label_aggregated,
                index_subframe,
                confidence,
            )
        }
        Folded::Wta { idx, best } => {
            let labels = idx.iter().map(|&v| v as u16).collect();
            // u32 → f32 in place (the same layout: the allocation is kept).
            spare.push(idx.into_iter().map(|_| 0.0f32).collect());
            spare.push(best);
            (None, labels, None, None)
        }
    };
    let d0: Vec<f32> = match &index_subframe {
        Some(t) => t.clone(),
        None => {
            let mut d = spare.pop().unwrap_or_default();
            d.clear();
            d.extend(label_aggregated.iter().map(|&i| i as f32));
            d
        }
    };
    let aif = Frame {
        width,
        height,
        channels,
        data: aif,
    };
    let finish_s = t1.elapsed().as_secs_f64();

    let t2 = Instant::now();
    let (depth_index, refine) = match &params.refine {
        None => (d0, None),
        Some(rp) => {
            let conf = confidence.as_deref().expect("the refinement's confidence");
            let (d, stats) = refine_depth(&aif, &d0, conf, rp, k, progress);
            (d, Some(stats))
        }
    };
    let depth_index = match &params.median {
        None => depth_index,
        Some(mp) => {
            let mut luma = Vec::new();
            aif.gray_into(&mut luma);
            median::filter(
                width,
                height,
                &depth_index,
                &luma,
                confidence
                    .as_deref()
                    .expect("the median filter's confidence"),
                mp,
                farther(calibration),
            )
        }
    };
    let mut depth_m = spare.pop().unwrap_or_default();
    depth_m.clear();
    depth_m.par_extend(
        depth_index
            .par_iter()
            .enumerate()
            .map(|(i, &t)| calibration.depth_at_row(i / width, t as f64) as f32),
    );
    let refine_s = t2.elapsed().as_secs_f64();
    Ok(DepthResult {
        width,
        height,
        label_initial,
        label_aggregated,
        index_subframe,
        depth_index,
        depth_m,
        confidence,
        aif,
        refine,
        noise: noise_est,
        timing: Timing {
            frames_s,
            finish_s,
            refine_s,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_peak_recovers_a_sampled_gaussian_with_uneven_spacing() {
        let (mu, sigma) = (3.37, 1.3);
        let g = |x: f64| 5.0 * (-(x - mu) * (x - mu) / (2.0 * sigma * sigma)).exp();
        for xs in [[2.5, 3.1, 4.4], [3.0, 4.0, 5.0], [1.0, 3.6, 3.9]] {
            let est = gaussian_peak(xs, xs.map(g)).expect("concave");
            assert!((est - mu).abs() < 1e-9, "{xs:?}: {est}");
        }
        assert_eq!(gaussian_peak([1.0, 2.0, 3.0], [1.0, 0.5, 1.0]), None);
    }
}
