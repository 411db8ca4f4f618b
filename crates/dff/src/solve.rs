//! The streaming depth-from-focus pipeline.
//!
//! Per frame i (frames in parallel, in chunks of one frame per thread): focus measure FM^i,
//! guided filter FM_c^i = GF(I^i, FM^i), then an immediate fold into per-pixel running state:
//! the WTA winners of FM (eq. 6) and FM_c (eq. 8), the FM_c values of the winner's two
//! neighbouring frames (for Gaussian interpolation), the two largest local maxima of the FM_c
//! curve (for the confidence), and the winning frame's pixel (the AIF, eq. 9). Frames are folded
//! in index order with strict `>`, so ties go to the lowest index and the result does not depend
//! on the chunking or the thread count. No K×H×W volume is ever held.

use crate::DffError;
use crate::focus::{FocusMeasure, FocusScratch};
use crate::frame::{Channels, FocusCalibration, Frame, FrameSource};
use crate::guided::{GfScratch, GuideKind, GuidedFilter, GuidedFilterParams};
use crate::tseng::{self, Features, RefineParams, RefineStats};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Everything the solver needs to know besides the frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
}

impl DffParams {
    /// The paper's pipeline (Xiao et al. 2023 §4, Fig. 8): MLAP with T1 = 20, T2 = 230 and a
    /// 3×3 mean, WTA, guided-filter aggregation (r = 10, ε = 1e-3, gray guide = the frame), WTA,
    /// AIF, then the (reconstructed) Tseng–Wang refinement of D_c.
    pub fn paper() -> Self {
        Self {
            measure: FocusMeasure::paper(),
            aggregation: Some(GuidedFilterParams::paper()),
            subframe: false,
            refine: Some(RefineParams::default()),
        }
    }

    /// The paper's pipeline plus sub-frame Gaussian interpolation, which feeds a continuous
    /// depth into the refinement.
    pub fn refined() -> Self {
        Self {
            subframe: true,
            ..Self::paper()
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
    /// D: WTA of the raw focus measure (eq. 6), frame index per pixel.
    pub label_initial: Vec<u16>,
    /// D_c: WTA of the aggregated focus measure (eq. 8), frame index per pixel.
    pub label_aggregated: Vec<u16>,
    /// Sub-frame index from Gaussian interpolation of the aggregated focus curve (if enabled).
    pub index_subframe: Option<Vec<f32>>,
    /// Final depth as a fractional frame index (D_c, or interpolated, or refined).
    pub depth_index: Vec<f32>,
    /// Final depth (m).
    pub depth_m: Vec<f32>,
    /// Confidence in [0, 1] per pixel.
    pub confidence: Vec<f32>,
    /// All-in-focus image (eq. 9), 8-bit units, in the stack's channel layout.
    pub aif: Frame,
    /// Refinement statistics (if it ran).
    pub refine: Option<RefineStats>,
    /// Time per stage.
    pub timing: Timing,
}

/// Per-pixel running state of the fold.
#[derive(Debug, Clone, Copy)]
struct PixelState {
    d0_best: f32,
    best: f32,
    left: f32,
    right: f32,
    lm1: f32,
    lm2: f32,
    prev1: f32,
    prev2: f32,
    d0_idx: u16,
    idx: u16,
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
    q: Vec<f32>,
    /// FM_c values with |v| < floor count as 0.
    floor: f32,
    fs: FocusScratch,
    gs: GfScratch,
}

struct Setup<'a> {
    source: &'a dyn FrameSource,
    params: &'a DffParams,
    gf: Option<GuidedFilter>,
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
        // 8-bit gray frames take the exact integer path where the measure has one: the samples
        // stay bytes, FM is kept as the integers n·FM, which also feed the guided filter's
        // integer first pass. FM and the AIF samples are the same as on the float path.
        self.fm_n = None;
        let mut have_bytes = false;
        let bytes = if s.channels == Channels::Gray {
            s.source.load_gray_u8_into(index, &mut self.bytes)?
        } else {
            None
        };
        if let Some((fw, fh)) = bytes {
            if (fw, fh) != (w, h) {
                return Err(size_error(fw, fh));
            }
            have_bytes = true;
            self.fm_sum.resize(w * h, 0);
            self.fm_n =
                s.params
                    .measure
                    .compute_u8_sums(&self.bytes, w, h, &mut self.fm_sum, &mut self.fs);
        }
        self.q.resize(w * h, 0.0);
        self.floor = 0.0;
        if let Some(n) = self.fm_n {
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
                    // As `max_abs(FM) · 1e-6` below (FM ≥ 0 and n·FM ↦ FM is monotone).
                    let max = self.fm_sum.iter().copied().max().unwrap_or(0);
                    self.floor = (max as f32 * inv) * 1e-6;
                }
            }
            return Ok(());
        }
        let mut frame = self.frame.take().unwrap_or_else(|| Frame {
            width: 0,
            height: 0,
            channels: s.channels,
            data: Vec::new(),
        });
        if have_bytes {
            frame.width = w;
            frame.height = h;
            frame.channels = Channels::Gray;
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
        s.params
            .measure
            .compute(gray, w, h, &mut self.fm, &mut self.fs);
        match &s.gf {
            None => self.q.copy_from_slice(&self.fm),
            Some(gf) => {
                // The guide stays in 8-bit units: `gf` was built with ε·255², which gives the
                // same filter as a guide in [0, 1] with ε (q is invariant under I → sI, ε → s²ε).
                let color =
                    gf.params().guide == GuideKind::Color && frame.channels == Channels::Rgb;
                if color {
                    for (c, g) in self.guide.iter_mut().enumerate() {
                        g.clear();
                        g.extend(frame.data.iter().skip(c).step_by(3));
                    }
                    let [r, g, b] = &self.guide;
                    gf.filter_color([r, g, b], &self.fm, &mut self.q, &mut self.gs);
                } else {
                    gf.filter_gray(gray, &self.fm, &mut self.q, &mut self.gs);
                }
                // Running sums leave rounding residue (~1e-12 of the local magnitudes) where the
                // input is exactly zero; left alone, WTA would rank frames by that residue. The
                // fold reads |FM_c| < floor as 0.
                self.floor = max_abs(&self.fm) * 1e-6;
            }
        }
        self.frame = Some(frame);
        Ok(())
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
            None => FoldInput {
                fm: FmPlane::F32(&self.fm),
                q: &self.q,
                floor: self.floor,
                samples: Samples::F32(&self.frame.as_ref().expect("processed lane").data),
            },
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

/// The fold's per-pixel running state, one plane per field (so that the fold vectorises).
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

/// One band of rows of [`FoldState`] (and of the AIF).
struct FoldBand<'a> {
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
    aif: &'a mut [f32],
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
            d0_idx: vec![i.d0_idx as u32; len],
            idx: vec![i.idx as u32; len],
        }
    }

    /// Bands of `chunk` pixels.
    fn bands<'a>(&'a mut self, aif: &'a mut [f32], chunk: usize, nc: usize) -> Vec<FoldBand<'a>> {
        let mut it = (
            self.d0_best.chunks_mut(chunk),
            self.best.chunks_mut(chunk),
            self.left.chunks_mut(chunk),
            self.right.chunks_mut(chunk),
            self.lm1.chunks_mut(chunk),
            self.lm2.chunks_mut(chunk),
            self.prev1.chunks_mut(chunk),
            self.prev2.chunks_mut(chunk),
            self.d0_idx.chunks_mut(chunk),
            self.idx.chunks_mut(chunk),
            aif.chunks_mut(chunk * nc),
        );
        let mut out = Vec::new();
        for d0_best in it.0.by_ref() {
            out.push(FoldBand {
                d0_best,
                best: it.1.next().expect("band"),
                left: it.2.next().expect("band"),
                right: it.3.next().expect("band"),
                lm1: it.4.next().expect("band"),
                lm2: it.5.next().expect("band"),
                prev1: it.6.next().expect("band"),
                prev2: it.7.next().expect("band"),
                d0_idx: it.8.next().expect("band"),
                idx: it.9.next().expect("band"),
                aif: it.10.next().expect("band"),
            });
        }
        out
    }

    fn pixel(&self, k: usize) -> PixelState {
        PixelState {
            d0_best: self.d0_best[k],
            best: self.best[k],
            left: self.left[k],
            right: self.right[k],
            lm1: self.lm1[k],
            lm2: self.lm2[k],
            prev1: self.prev1[k],
            prev2: self.prev2[k],
            d0_idx: self.d0_idx[k] as u16,
            idx: self.idx[k] as u16,
        }
    }
}

/// Folds frames `start..start + lanes.len()` (in that order) into the per-pixel state, in one
/// pass over the state.
fn fold(
    state: &mut FoldState,
    aif: &mut [f32],
    lanes: &[Lane],
    start: usize,
    width: usize,
    nc: usize,
) {
    let frames: Vec<FoldInput<'_>> = lanes.iter().map(Lane::fold_input).collect();
    let chunk = FOLD_ROWS * width;
    state
        .bands(aif, chunk, nc)
        .into_par_iter()
        .enumerate()
        .for_each(|(c, mut band)| {
            let base = c * chunk;
            // Frame-major inside the band: the band's state stays in cache across the chunk.
            for (j, f) in frames.iter().enumerate() {
                let index = start + j;
                if nc == 3 {
                    let (FmPlane::F32(fm), Samples::F32(data)) = (f.fm, f.samples) else {
                        unreachable!("RGB frames take the float path");
                    };
                    fold_band::<3>(&mut band, base, index, fm, f.q, f.floor, data);
                    continue;
                }
                let n = band.best.len();
                let r = base..base + n;
                let q = &f.q[r.clone()];
                let b = &mut band;
                let planes = [
                    &mut *b.d0_best,
                    &mut *b.best,
                    &mut *b.left,
                    &mut *b.right,
                    &mut *b.lm1,
                    &mut *b.lm2,
                    &mut *b.prev1,
                    &mut *b.prev2,
                    &mut *b.aif,
                ];
                let labels = [&mut *b.d0_idx, &mut *b.idx];
                match (f.fm, f.samples) {
                    (FmPlane::F32(fm), Samples::F32(d)) => {
                        let (fm, d) = (&fm[r.clone()], &d[r]);
                        lcdepth_simd::run(|| {
                            fold_gray(index, fm, 1.0, q, f.floor, d, planes, labels)
                        });
                    }
                    (FmPlane::Sums(fm, scale), Samples::U8(d)) => {
                        let (fm, d) = (&fm[r.clone()], &d[r]);
                        lcdepth_simd::run(|| {
                            fold_gray(index, fm, scale, q, f.floor, d, planes, labels)
                        });
                    }
                    _ => unreachable!("a lane's FM and samples come from the same path"),
                }
            }
        });
}

/// Folds frame `index` into one band; branch-free per pixel, same operations as the scalar rules:
/// strict `>` for the winners, the top-2 local maxima of the FM_c curve, the winner's neighbours.
#[inline(always)]
fn fold_band<const NC: usize>(
    b: &mut FoldBand<'_>,
    base: usize,
    index: usize,
    fm: &[f32],
    q: &[f32],
    floor: f32,
    data: &[f32],
) {
    let n = b.best.len();
    let i = index as u32;
    let fm = &fm[base..base + n];
    let q = &q[base..base + n];
    let data = &data[base * NC..(base + n) * NC];
    let (d0_best, d0_idx) = (&mut b.d0_best[..n], &mut b.d0_idx[..n]);
    let (best, idx) = (&mut b.best[..n], &mut b.idx[..n]);
    let (left, right) = (&mut b.left[..n], &mut b.right[..n]);
    let (lm1, lm2) = (&mut b.lm1[..n], &mut b.lm2[..n]);
    let (prev1, prev2) = (&mut b.prev1[..n], &mut b.prev2[..n]);
    let aif = &mut b.aif[..n * NC];
    for k in 0..n {
        let f = fm[k];
        let up0 = f > d0_best[k];
        d0_best[k] = if up0 { f } else { d0_best[k] };
        d0_idx[k] = if up0 { i } else { d0_idx[k] };
        let v = if q[k].abs() < floor { 0.0 } else { q[k] };
        let (p1, p2) = (prev1[k], prev2[k]);
        let mut r = right[k];
        if index >= 1 {
            // Is frame index-1 a local maximum of the FM_c curve? (top-2 update)
            let is_lm = (index == 1 || p1 > p2) && p1 >= v;
            let m = if is_lm { p1 } else { f32::NEG_INFINITY };
            lm2[k] = lm2[k].max(lm1[k].min(m));
            lm1[k] = lm1[k].max(m);
            r = if idx[k] == i - 1 { v } else { r };
        }
        let win = v > best[k];
        best[k] = if win { v } else { best[k] };
        idx[k] = if win { i } else { idx[k] };
        left[k] = if win { p1 } else { left[k] };
        right[k] = if win { f32::NAN } else { r };
        for c in 0..NC {
            aif[k * NC + c] = if win {
                data[k * NC + c]
            } else {
                aif[k * NC + c]
            };
        }
        prev2[k] = p1;
        prev1[k] = v;
    }
}

#[inline(always)]
fn sel(m: u32, a: f32, b: f32) -> f32 {
    f32::from_bits((a.to_bits() & m) | (b.to_bits() & !m))
}

#[inline(always)]
fn mask(c: bool) -> u32 {
    (c as u32).wrapping_neg()
}

/// [`fold_band`] for gray frames, the same rules written with bit masks so that the loop
/// vectorises (one pixel per SIMD lane; called through [`lcdepth_simd::run`]).
/// FM is `fm[k] · fm_scale` (`fm_scale` = 1 for f32 planes), read exactly as on the float path.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn fold_gray<F: Sample, P: Sample>(
    index: usize,
    fm: &[F],
    fm_scale: f32,
    q: &[f32],
    floor: f32,
    data: &[P],
    planes: [&mut [f32]; 9],
    labels: [&mut [u32]; 2],
) {
    let [d0_best, best, left, right, lm1, lm2, prev1, prev2, aif] = planes;
    let [d0_idx, idx] = labels;
    let i = index as u32;
    let first = mask(index == 1);
    let prev_i = i.wrapping_sub(1);
    let it = fm
        .iter()
        .zip(q)
        .zip(data)
        .zip(d0_best.iter_mut())
        .zip(d0_idx.iter_mut())
        .zip(best.iter_mut())
        .zip(idx.iter_mut())
        .zip(left.iter_mut())
        .zip(right.iter_mut())
        .zip(lm1.iter_mut())
        .zip(lm2.iter_mut())
        .zip(prev1.iter_mut())
        .zip(prev2.iter_mut())
        .zip(aif.iter_mut());
    for (
        (
            (((((((((((&f, &q), &px), d0b), d0i), best), idx), left), right), lm1), lm2), prev1),
            prev2,
        ),
        aif,
    ) in it
    {
        let (f, px) = (f.value() * fm_scale, px.value());
        let up0 = mask(f > *d0b);
        *d0b = sel(up0, f, *d0b);
        *d0i = (i & up0) | (*d0i & !up0);
        let v = sel(mask(q.abs() < floor), 0.0, q);
        let (p1, p2) = (*prev1, *prev2);
        // Frame index-1 is a local maximum of the FM_c curve (at index 0, p1 is NaN: never).
        let is_lm = (first | mask(p1 > p2)) & mask(p1 >= v);
        let m = sel(is_lm, p1, f32::NEG_INFINITY);
        let lo = sel(mask(m < *lm1), m, *lm1);
        *lm2 = sel(mask(lo > *lm2), lo, *lm2);
        *lm1 = sel(mask(m > *lm1), m, *lm1);
        let r = sel(mask(*idx == prev_i), v, *right);
        let win = mask(v > *best);
        *best = sel(win, v, *best);
        *idx = (i & win) | (*idx & !win);
        *left = sel(win, p1, *left);
        *right = sel(win, f32::NAN, r);
        *aif = sel(win, px, *aif);
        *prev2 = p1;
        *prev1 = v;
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

/// Runs the pipeline on `source` with one focus distance per frame in `calibration`.
pub fn solve(
    source: &dyn FrameSource,
    calibration: &FocusCalibration,
    params: &DffParams,
    progress: &mut dyn FnMut(SolveEvent),
) -> Result<DepthResult, DffError> {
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
    if let Some(g) = &params.aggregation
        && !(g.eps > 0.0 && g.eps.is_finite())
    {
        return Err(DffError::param(
            "gf eps",
            format!("{} must be finite and > 0", g.eps),
        ));
    }
    if let Some(r) = &params.refine
        && !(r.eps > 0.0 && r.eps.is_finite() && r.lambda >= 0.0 && r.lambda.is_finite())
    {
        return Err(DffError::param(
            "refine",
            "eps must be > 0 and lambda ≥ 0, both finite",
        ));
    }
    let t0 = Instant::now();
    let channels = source.channels();
    let nc = channels.count();
    let setup = Setup {
        source,
        params,
        gf: params.aggregation.map(|g| {
            GuidedFilter::new(
                width,
                height,
                GuidedFilterParams {
                    eps: g.eps * 255.0 * 255.0,
                    ..g
                },
            )
        }),
        width,
        height,
        channels,
    };
    let len = width * height;
    let mut fold_state = FoldState::new(len);
    let mut aif = vec![0.0f32; len * nc];
    // Frames in flight per chunk: enough to keep every thread busy and to fold several frames
    // per pass over the state. Any value gives the same result.
    let lanes_n = (2 * rayon::current_num_threads()).clamp(4, 16).min(k);
    let mut lanes: Vec<Lane> = (0..lanes_n).map(|_| Lane::default()).collect();
    let mut start = 0;
    while start < k {
        let n = lanes_n.min(k - start);
        let results: Vec<Result<(), DffError>> = lanes[..n]
            .par_iter_mut()
            .enumerate()
            .map(|(j, lane)| lane.process(&setup, start + j))
            .collect();
        for r in results {
            r?;
        }
        fold(&mut fold_state, &mut aif, &lanes[..n], start, width, nc);
        for j in 0..n {
            progress(SolveEvent::Frame {
                done: start + j + 1,
                total: k,
            });
        }
        start += n;
    }
    drop(lanes);
    let mut state: Vec<PixelState> = (0..len)
        .into_par_iter()
        .map(|k| fold_state.pixel(k))
        .collect();
    drop(fold_state);
    // The last frame may be a local maximum.
    state.par_iter_mut().for_each(|s| {
        if s.prev1 > s.prev2 {
            let v = s.prev1;
            s.push_local_max(v);
        }
    });
    let frames_s = t0.elapsed().as_secs_f64();

    // Interpolation, curvature and confidence.
    let t1 = Instant::now();
    let verg = calibration.vergence_dpt();
    let per_px: Vec<(f32, f32)> = state
        .par_iter()
        .map(|s| {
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
            if params.subframe
                && let Some(mu) = gaussian_peak([verg[m - 1], verg[m], verg[m + 1]], [fl, f0, fr])
            {
                // Keep the peak between the two neighbouring frames.
                t = if (mu - verg[m]) * (verg[m - 1] - verg[m]) > 0.0 {
                    calibration.index_between(mu, m, m - 1)
                } else {
                    calibration.index_between(mu, m, m + 1)
                };
            }
            (t as f32, curv as f32)
        })
        .collect();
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
    let confidence: Vec<f32> = state
        .par_iter()
        .zip(per_px.par_iter())
        .map(|(s, &(_, curv))| {
            if !(s.best > 0.0) || !(s.lm1 > 0.0) {
                return 0.0;
            }
            let ratio = (1.0 - s.lm2.max(0.0) / s.lm1).clamp(0.0, 1.0);
            (curv / kappa).clamp(0.0, 1.0) * ratio
        })
        .collect();
    let label_initial: Vec<u16> = state.iter().map(|s| s.d0_idx).collect();
    let label_aggregated: Vec<u16> = state.iter().map(|s| s.idx).collect();
    drop(state);
    let index_subframe: Option<Vec<f32>> = params
        .subframe
        .then(|| per_px.iter().map(|p| p.0).collect());
    drop(per_px);
    let d0: Vec<f32> = match &index_subframe {
        Some(t) => t.clone(),
        None => label_aggregated.iter().map(|&i| i as f32).collect(),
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
            let planes: Vec<Vec<f32>> = if rp.guide == GuideKind::Color && channels == Channels::Rgb
            {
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
            };
            let feats = if planes.len() == 3 {
                Features::Color([&planes[0], &planes[1], &planes[2]])
            } else {
                Features::Gray(&planes[0])
            };
            let max = rp.max_iterations;
            let (d, stats) = tseng::refine(width, height, feats, &d0, &confidence, rp, &mut |it| {
                progress(SolveEvent::Refine { iteration: it, max })
            });
            let hi = (k - 1) as f32;
            (
                d.into_iter().map(|v| v.clamp(0.0, hi)).collect(),
                Some(stats),
            )
        }
    };
    let depth_m: Vec<f32> = depth_index
        .par_iter()
        .map(|&t| calibration.depth_at(t as f64) as f32)
        .collect();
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
