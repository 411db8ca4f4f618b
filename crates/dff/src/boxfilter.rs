//! O(N) box filters.
//!
//! Two kinds of window are used in the pipeline:
//!
//! * [`BoxFilter`]: the guided filter's windows, **clipped** at the image border (He's
//!   `boxfilter.m` convention): `mean_r(X)(x) = Σ_{window ∩ image} X / N_r(x)` with
//!   `N_r(x)` the number of pixels of the clipped window. Running sums with f64 accumulators,
//!   processed in fixed bands of [`BAND_ROWS`] rows that run in parallel; the band partition does
//!   not depend on the thread count, so results are bit-identical for any number of threads.
//!   [`BoxFilter::guided_gray_f32`] is the gray guided filter's two passes on the same windows
//!   and bands in f32, structure of arrays (the solver's float path).
//! * [`mean_replicate`]: small focus-measure windows (e.g. the paper's 3×3 mean, eq. 4) with
//!   **replicated** border pixels, summed directly.

use rayon::prelude::*;

/// Rows per parallel band of [`BoxFilter::run`]. Fixed, so that results do not depend on the
/// number of threads.
pub const BAND_ROWS: usize = 64;

/// Interleaved pieces of each row's sliding window sum in [`BoxFilter::run`].
const SEGMENTS: usize = 4;

/// Box filter over square windows of radius `radius` (side 2r+1), clipped at the border.
#[derive(Debug, Clone)]
pub struct BoxFilter {
    width: usize,
    height: usize,
    radius: usize,
    nx: Vec<f64>,
    ny: Vec<f64>,
    inv_nx: Vec<f64>,
}

fn counts(len: usize, r: usize) -> Vec<f64> {
    (0..len)
        .map(|i| {
            let lo = i.saturating_sub(r);
            let hi = (i + r).min(len - 1);
            (hi - lo + 1) as f64
        })
        .collect()
}

impl BoxFilter {
    /// A filter for `width`×`height` planes (both ≥ 1) and window radius `radius`.
    pub fn new(width: usize, height: usize, radius: usize) -> Self {
        assert!(width > 0 && height > 0, "box filter on an empty image");
        let nx = counts(width, radius);
        let inv_nx = nx.iter().map(|n| 1.0 / n).collect();
        Self {
            width,
            height,
            radius,
            nx,
            ny: counts(height, radius),
            inv_nx,
        }
    }

    /// Plane width.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Plane height.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Window radius.
    pub fn radius(&self) -> usize {
        self.radius
    }

    /// `N_r` at pixel (x, y): the number of pixels in the clipped window.
    pub fn count(&self, x: usize, y: usize) -> f64 {
        self.nx[x] * self.ny[y]
    }

    /// `N_r` for every pixel, row-major.
    pub fn count_plane(&self) -> Vec<f32> {
        let mut out = Vec::with_capacity(self.width * self.height);
        for y in 0..self.height {
            for x in 0..self.width {
                out.push(self.count(x, y) as f32);
            }
        }
        out
    }

    /// Window mean of one plane.
    pub fn mean(&self, src: &[f32], dst: &mut [f32]) {
        self.run([src], |v| [v[0] as f64], [dst], |_, m, _| [m[0] as f32]);
    }

    /// The fused kernel behind every box-filter stage.
    ///
    /// For each pixel, `derive` maps the `NI` input values to `NA` quantities; their clipped
    /// window means (f64) are handed to `finish(index, means, N_r)`, which returns the `NO`
    /// output values for that pixel. Deriving products on the fly (e.g. I·p) saves whole
    /// temporary planes.
    pub fn run<const NI: usize, const NA: usize, const NO: usize, D, F>(
        &self,
        inputs: [&[f32]; NI],
        derive: D,
        outputs: [&mut [f32]; NO],
        finish: F,
    ) where
        D: Fn(&[f32; NI]) -> [f64; NA] + Sync,
        F: Fn(usize, &[f64; NA], f64) -> [f32; NO] + Sync,
    {
        let w = self.width;
        self.run_rows(inputs, derive, outputs, |y, means, orows| {
            let ny = self.ny[y];
            let base = y * w;
            let nx = &self.nx[..w];
            for x in 0..w {
                let o = finish(base + x, &means[x], nx[x] * ny);
                for k in 0..NO {
                    orows[k][x] = o[k];
                }
            }
        });
    }

    /// [`BoxFilter::run`] with a finish per row: `finish(y, means, outputs)` gets the window
    /// means of row `y` (one `[f64; NA]` per pixel) and that row of each output. Lets the
    /// finish be written as a loop that vectorises.
    pub fn run_rows<const NI: usize, const NA: usize, const NO: usize, D, F>(
        &self,
        inputs: [&[f32]; NI],
        derive: D,
        outputs: [&mut [f32]; NO],
        finish: F,
    ) where
        D: Fn(&[f32; NI]) -> [f64; NA] + Sync,
        F: Fn(usize, &[[f64; NA]], [&mut [f32]; NO]) + Sync,
    {
        let (w, h) = (self.width, self.height);
        for s in &inputs {
            assert_eq!(s.len(), w * h, "box filter input size");
        }
        let mut iters = outputs.map(|o| {
            assert_eq!(o.len(), w * h, "box filter output size");
            o.chunks_mut(BAND_ROWS * w)
        });
        let n_bands = h.div_ceil(BAND_ROWS);
        let mut bands: Vec<(usize, [&mut [f32]; NO])> = Vec::with_capacity(n_bands);
        for b in 0..n_bands {
            bands.push((b, iters.each_mut().map(|it| it.next().expect("band count"))));
        }
        bands.into_par_iter().for_each(|(b, outs)| {
            let y0 = b * BAND_ROWS;
            let y1 = (y0 + BAND_ROWS).min(h);
            lcdepth_simd::run(|| self.band(y0, y1, &inputs, &derive, outs, &finish));
        });
    }

    /// Rows `y0..y1` of [`BoxFilter::run_rows`]: the column sums of the derived quantities
    /// slide down the rows ([`Self::column_sums_at`], [`Self::slide_column_sums`]), each row's
    /// window means follow from them ([`Self::row_means`]), then `finish`.
    #[inline(always)]
    fn band<const NI: usize, const NA: usize, const NO: usize, D, F>(
        &self,
        y0: usize,
        y1: usize,
        inputs: &[&[f32]; NI],
        derive: &D,
        mut outs: [&mut [f32]; NO],
        finish: &F,
    ) where
        D: Fn(&[f32; NI]) -> [f64; NA],
        F: Fn(usize, &[[f64; NA]], [&mut [f32]; NO]),
    {
        let w = self.width;
        let mut colsum_v = vec![[0.0f64; NA]; w];
        let mut means_v = vec![[0.0f64; NA]; w];
        let colsum = &mut colsum_v[..w];
        let means = &mut means_v[..w];
        self.column_sums_at(y0, inputs, derive, colsum);
        for y in y0..y1 {
            if y > y0 {
                self.slide_column_sums(y, inputs, derive, colsum);
            }
            self.row_means(y, colsum, means);
            let orow = (y - y0) * w;
            let orows: [&mut [f32]; NO] = outs.each_mut().map(|o| &mut o[orow..][..w]);
            // The per-pixel finish, free of loop-carried dependencies.
            finish(y, means, orows);
        }
    }

    /// `colsum[x]` = Σ over rows `[y − r, y + r] ∩ [0, h)` of the derived quantities at
    /// column x (`colsum` zero on entry).
    #[inline(always)]
    fn column_sums_at<const NI: usize, const NA: usize, D>(
        &self,
        y: usize,
        inputs: &[&[f32]; NI],
        derive: &D,
        colsum: &mut [[f64; NA]],
    ) where
        D: Fn(&[f32; NI]) -> [f64; NA],
    {
        let (w, h, r) = (self.width, self.height, self.radius);
        for yy in y.saturating_sub(r)..=(y + r).min(h - 1) {
            let ra = rows_at(inputs, yy, w);
            for (x, c) in colsum.iter_mut().enumerate() {
                let v = derive(&ra.map(|s| s[x]));
                for j in 0..NA {
                    c[j] += v[j];
                }
            }
        }
    }

    /// The column sums of row `y − 1` ([`Self::column_sums_at`]) moved to row `y`: row
    /// `y + r` enters the window, row `y − r − 1` leaves it (where they exist).
    #[inline(always)]
    fn slide_column_sums<const NI: usize, const NA: usize, D>(
        &self,
        y: usize,
        inputs: &[&[f32]; NI],
        derive: &D,
        colsum: &mut [[f64; NA]],
    ) where
        D: Fn(&[f32; NI]) -> [f64; NA],
    {
        let (w, h, r) = (self.width, self.height, self.radius);
        let add = y + r;
        let sub = y.checked_sub(r + 1);
        match (add < h, sub) {
            (true, Some(s)) => {
                let (ra, rs) = (rows_at(inputs, add, w), rows_at(inputs, s, w));
                for x in 0..w {
                    let c = &mut colsum[x];
                    let va = derive(&ra.map(|s| s[x]));
                    let vs = derive(&rs.map(|s| s[x]));
                    for j in 0..NA {
                        c[j] += va[j] - vs[j];
                    }
                }
            }
            (true, None) => {
                let ra = rows_at(inputs, add, w);
                for (x, c) in colsum.iter_mut().enumerate() {
                    let va = derive(&ra.map(|s| s[x]));
                    for j in 0..NA {
                        c[j] += va[j];
                    }
                }
            }
            (false, Some(s)) => {
                let rs = rows_at(inputs, s, w);
                for (x, c) in colsum.iter_mut().enumerate() {
                    let vs = derive(&rs.map(|s| s[x]));
                    for j in 0..NA {
                        c[j] -= vs[j];
                    }
                }
            }
            (false, None) => {}
        }
    }

    /// The clipped window means of row `y` into `means`, from the row's column sums: sliding
    /// window sums along the row (a serial chain; the unclipped middle in [`SEGMENTS`]
    /// interleaved pieces, [`Self::row_means_middle`]), each times `1/N_r`.
    #[inline(always)]
    fn row_means<const NA: usize>(&self, y: usize, colsum: &[[f64; NA]], means: &mut [[f64; NA]]) {
        let (w, r) = (self.width, self.radius);
        // Horizontal running sum over the column sums.
        let mut s = [0.0f64; NA];
        for c in &colsum[..=r.min(w - 1)] {
            for j in 0..NA {
                s[j] += c[j];
            }
        }
        let inv_ny = 1.0 / self.ny[y];
        let inv_nx = &self.inv_nx[..w];
        let split1 = r.min(w);
        let split2 = w.saturating_sub(r + 1).max(split1);
        for x in 0..split1 {
            means[x] = s.map(|v| v * inv_ny * inv_nx[x]);
            if x + r + 1 < w {
                let c = &colsum[x + r + 1];
                for j in 0..NA {
                    s[j] += c[j];
                }
            }
        }
        if split2 > split1 {
            self.row_means_middle(split1..split2, inv_ny, colsum, means);
            // The right border starts from a direct window sum too.
            s = window_sum(colsum, split2, r);
        }
        for x in split2..w {
            means[x] = s.map(|v| v * inv_ny * inv_nx[x]);
            if x >= r {
                let c = &colsum[x - r];
                for j in 0..NA {
                    s[j] -= c[j];
                }
            }
            if x + r + 1 < w {
                let c = &colsum[x + r + 1];
                for j in 0..NA {
                    s[j] += c[j];
                }
            }
        }
    }

    /// The means at the columns `span` where the window slides unclipped, in [`SEGMENTS`]
    /// interleaved pieces: independent chains of additions hide the floating-point latency.
    /// Each piece starts from a direct window sum.
    #[inline(always)]
    fn row_means_middle<const NA: usize>(
        &self,
        span: std::ops::Range<usize>,
        inv_ny: f64,
        colsum: &[[f64; NA]],
        means: &mut [[f64; NA]],
    ) {
        let (r, inv_nx) = (self.radius, &self.inv_nx[..self.width]);
        let (split1, split2) = (span.start, span.end);
        let seg = (split2 - split1).div_ceil(SEGMENTS);
        let start: [usize; SEGMENTS] = std::array::from_fn(|k| (split1 + k * seg).min(split2));
        let end: [usize; SEGMENTS] = std::array::from_fn(|k| (start[k] + seg).min(split2));
        let mut st: [[f64; NA]; SEGMENTS] =
            std::array::from_fn(|k| window_sum(colsum, start[k], r));
        for t in 0..seg {
            for k in 0..SEGMENTS {
                let x = start[k] + t;
                if x < end[k] {
                    let inv = inv_ny * inv_nx[x];
                    means[x] = st[k].map(|v| v * inv);
                    let (ca, cs) = (&colsum[x + r + 1], &colsum[x - r]);
                    for j in 0..NA {
                        st[k][j] += ca[j] - cs[j];
                    }
                }
            }
        }
    }
}

/// Row `y` (of width `w`) of each input plane.
#[inline(always)]
fn rows_at<'a, const NI: usize>(inputs: &[&'a [f32]; NI], y: usize, w: usize) -> [&'a [f32]; NI] {
    inputs.map(|s| &s[y * w..][..w])
}

/// The direct sum of the column sums in the window of radius `r` around column `x`, clipped
/// to the row.
#[inline(always)]
fn window_sum<const NA: usize>(colsum: &[[f64; NA]], x: usize, r: usize) -> [f64; NA] {
    let mut s = [0.0f64; NA];
    for c in &colsum[x.saturating_sub(r)..=(x + r).min(colsum.len() - 1)] {
        for j in 0..NA {
            s[j] += c[j];
        }
    }
    s
}

impl BoxFilter {
    /// True if [`BoxFilter::moments_u8`] cannot overflow for inputs `p ≤ p_max`: every window
    /// sum of I·p (I ≤ 255) must fit in an `i32`.
    pub fn moments_fit(&self, p_max: u16) -> bool {
        let side = (2 * self.radius + 1) as i64;
        let n_max = side.min(self.width as i64) * side.min(self.height as i64);
        n_max * 255 * p_max as i64 <= i32::MAX as i64
    }

    /// The guided filter's first pass for an 8-bit guide `guide` and an integer input `p`:
    /// exact clipped window sums `[ΣI, Σp, ΣI², ΣI·p]` (integer running sums, so free of
    /// rounding and of drift), handed as f64 to `finish(sums, N_r, 1/N_r)`, which returns the two
    /// outputs of the pixel. Requires [`BoxFilter::moments_fit`] for the largest `p`.
    ///
    /// Same banding as [`BoxFilter::run`]; the sums are exact, so the result does not depend on
    /// the band partition either.
    pub fn moments_u8<F>(&self, guide: &[u8], p: &[u16], outputs: [&mut [f32]; 2], finish: F)
    where
        F: Fn(&[f64; 4], f64, f64) -> [f32; 2] + Sync,
    {
        let (w, h) = (self.width, self.height);
        assert!(
            guide.len() == w * h && p.len() == w * h,
            "box filter input size"
        );
        assert!(
            self.moments_fit(p.iter().copied().max().unwrap_or(0)),
            "window sums overflow i32"
        );
        let [o0, o1] = outputs;
        assert!(
            o0.len() == w * h && o1.len() == w * h,
            "box filter output size"
        );
        o0.par_chunks_mut(BAND_ROWS * w)
            .zip(o1.par_chunks_mut(BAND_ROWS * w))
            .enumerate()
            .for_each(|(b, (o0, o1))| {
                let y0 = b * BAND_ROWS;
                let y1 = (y0 + BAND_ROWS).min(h);
                lcdepth_simd::run(|| self.moments_band(y0, y1, guide, p, [o0, o1], &finish));
            });
    }

    #[inline(always)]
    fn moments_band<F>(
        &self,
        y0: usize,
        y1: usize,
        guide: &[u8],
        p: &[u16],
        outs: [&mut [f32]; 2],
        finish: &F,
    ) where
        F: Fn(&[f64; 4], f64, f64) -> [f32; 2],
    {
        let (w, h, r) = (self.width, self.height, self.radius);
        let [o0, o1] = outs;
        // Column sums over rows [y-r, y+r] ∩ [0, h): I, p, I², I·p (one plane each, so that
        // the row updates vectorise), their prefix sums along the row (two chains of packed
        // pairs, see `prefix_sums_packed`), the packed window sums taken from those and
        // unpacked (vectorised).
        let mut col = [vec![0i32; w], vec![0i32; w], vec![0i32; w], vec![0i32; w]];
        let mut pre = [vec![0u64; w + 1], vec![0u64; w + 1]];
        let mut packed = [vec![0u64; w], vec![0u64; w]];
        let mut win = [vec![0i32; w], vec![0i32; w], vec![0i32; w], vec![0i32; w]];
        let row = |y: usize| (&guide[y * w..][..w], &p[y * w..][..w]);
        for yy in y0.saturating_sub(r)..=(y0 + r).min(h - 1) {
            let (g, q) = row(yy);
            moments_row_update::<1>(&mut col, g, q);
        }
        let inv_nx = &self.inv_nx[..w];
        for y in y0..y1 {
            if y > y0 {
                if y + r < h {
                    let (g, q) = row(y + r);
                    moments_row_update::<1>(&mut col, g, q);
                }
                if let Some(s) = y.checked_sub(r + 1) {
                    let (g, q) = row(s);
                    moments_row_update::<-1>(&mut col, g, q);
                }
            }
            prefix_sums_packed(&col, &mut pre);
            for (p, s) in pre.iter().zip(packed.iter_mut()) {
                window_from_prefix(p, r, s);
            }
            {
                let [si, sp, sii, sip] = &mut win;
                unpack(&packed[0], si, sii);
                unpack(&packed[1], sp, sip);
            }
            let ny = self.ny[y];
            let inv_ny = 1.0 / ny;
            let out = (y - y0) * w;
            let (r0, r1) = (&mut o0[out..][..w], &mut o1[out..][..w]);
            let [si, sp, sii, sip] = &win;
            let (si, sp, sii, sip) = (&si[..w], &sp[..w], &sii[..w], &sip[..w]);
            let nx = &self.nx[..w];
            moments_finish_row(r0, r1, si, sp, sii, sip, nx, inv_nx, ny, inv_ny, finish);
        }
    }
}

/// The per-pixel finish of one row of [`BoxFilter::moments_u8`], free of loop-carried
/// dependencies. A function of its own, so that its slices are known not to alias (the loop
/// vectorises without run-time overlap checks).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn moments_finish_row<F>(
    r0: &mut [f32],
    r1: &mut [f32],
    si: &[i32],
    sp: &[i32],
    sii: &[i32],
    sip: &[i32],
    nx: &[f64],
    inv_nx: &[f64],
    ny: f64,
    inv_ny: f64,
    finish: &F,
) where
    F: Fn(&[f64; 4], f64, f64) -> [f32; 2],
{
    let it = r0
        .iter_mut()
        .zip(r1.iter_mut())
        .zip(si.iter().zip(sp))
        .zip(sii.iter().zip(sip))
        .zip(nx.iter().zip(inv_nx));
    for ((((o0, o1), (&si, &sp)), (&sii, &sip)), (&nx, &inv_nx)) in it {
        let m = [si as f64, sp as f64, sii as f64, sip as f64];
        let [a, b] = finish(&m, nx * ny, inv_nx * inv_ny);
        *o0 = a;
        *o1 = b;
    }
}

/// Prefix sums along the row of the four column-sum rows `[I, p, I², I·p]`, packed in pairs:
/// `pre[0][x] = Σ_{u < x} (I[u] + 2³²·I²[u])` and `pre[1][x] = Σ_{u < x} (p[u] + 2³²·(I·p)[u])`,
/// wrapping in u64. Two chains of 64-bit stores instead of four of 32-bit ones (the loop is
/// limited by its stores).
///
/// Exact: all column sums are ≥ 0, so the difference of two prefix sums (mod 2⁶⁴) is
/// `2³²·H + L` with `L`, `H` the true window sums of the low and high quantity; both are below
/// 2³¹ ([`BoxFilter::moments_fit`]), so `L` is the low and `H` the high half ([`unpack`]).
#[inline(always)]
fn prefix_sums_packed(col: &[Vec<i32>; 4], pre: &mut [Vec<u64>; 2]) {
    let w = col[0].len();
    let [ci, cp, cii, cip] = col;
    let [p0, p1] = pre;
    let (ci, cp, cii, cip) = (&ci[..w], &cp[..w], &cii[..w], &cip[..w]);
    let (p0, p1) = (&mut p0[..=w], &mut p1[..=w]);
    let pack = |lo: i32, hi: i32| (lo as u32 as u64) | ((hi as u32 as u64) << 32);
    let mut s = [0u64; 2];
    for x in 0..w {
        p0[x] = s[0];
        p1[x] = s[1];
        s[0] = s[0].wrapping_add(pack(ci[x], cii[x]));
        s[1] = s[1].wrapping_add(pack(cp[x], cip[x]));
    }
    p0[w] = s[0];
    p1[w] = s[1];
}

/// Splits packed window sums `2³²·hi + lo` (see [`prefix_sums_packed`]) into `lo` and `hi`.
#[inline(always)]
fn unpack(packed: &[u64], lo: &mut [i32], hi: &mut [i32]) {
    for ((&v, l), h) in packed.iter().zip(lo.iter_mut()).zip(hi.iter_mut()) {
        *l = v as u32 as i32;
        *h = (v >> 32) as u32 as i32;
    }
}

/// Clipped window sums of radius `r` from the prefix sums `pre` (length `out.len() + 1`).
#[inline(always)]
fn window_from_prefix(pre: &[u64], r: usize, out: &mut [u64]) {
    let w = out.len();
    let sum = |lo: usize, hi: usize| pre[hi].wrapping_sub(pre[lo]);
    // Left border (window clipped at 0), middle (vectorises), right border (clipped at w).
    let split1 = r.min(w);
    let split2 = w.saturating_sub(r + 1).max(split1);
    for (x, o) in out.iter_mut().enumerate().take(split1) {
        *o = sum(0, (x + r + 1).min(w));
    }
    if split2 > split1 {
        let hi = &pre[split1 + r + 1..split2 + r + 1];
        let lo = &pre[split1 - r..split2 - r];
        for ((o, &a), &b) in out[split1..split2].iter_mut().zip(hi).zip(lo) {
            *o = a.wrapping_sub(b);
        }
    }
    for (x, o) in out.iter_mut().enumerate().skip(split2) {
        *o = sum(x.saturating_sub(r), w);
    }
}

/// Adds (`SIGN` = 1) or subtracts (`SIGN` = −1) one row's I, p, I², I·p to the column sums.
#[inline(always)]
fn moments_row_update<const SIGN: i32>(col: &mut [Vec<i32>; 4], g: &[u8], p: &[u16]) {
    let [ci, cp, cii, cip] = col;
    let w = g.len();
    let (ci, cp, cii, cip) = (&mut ci[..w], &mut cp[..w], &mut cii[..w], &mut cip[..w]);
    let p = &p[..w];
    for x in 0..w {
        let (i, q) = (g[x] as i32, p[x] as i32);
        ci[x] += SIGN * i;
        cp[x] += SIGN * q;
        cii[x] += SIGN * (i * i);
        cip[x] += SIGN * (i * q);
    }
}

impl BoxFilter {
    /// The gray guided filter's two passes in f32, for a guide `guide` in 8-bit units
    /// (0–255) and an input `p` ≥ 0 of 8-bit-unit magnitude: the window means of I, p, I², I·p
    /// give `a = cov/(var + eps)` and `b = mean(p) − a·mean(I)` into `a`, `b`, whose window
    /// means give `out = mean(a)·I + mean(b)`.
    ///
    /// Structure-of-arrays f32 running sums, eight pixels per AVX2 register: the column sums
    /// slide down each band of [`BAND_ROWS`] rows (restarted from direct sums in every band,
    /// so the drift of the running sums is bounded by one band) and each row's window sums
    /// slide along it in [`SEGMENTS`] pieces, each started from a direct sum. Same banding as
    /// [`BoxFilter::run`], so the result does not depend on the thread count. The bands are
    /// grouped, one contiguous group per thread, and each group runs the second pass of a band
    /// as soon as its own first passes have written the rows of `a` and `b` that it reads
    /// (they are still in cache); the bands at a group's edges follow at the end.
    pub fn guided_gray_f32(
        &self,
        guide: &[f32],
        p: &[f32],
        eps: f32,
        [a, b]: [&mut [f32]; 2],
        out: &mut [f32],
    ) {
        let (w, h) = (self.width, self.height);
        for s in [guide, p, &*a, &*b, &*out] {
            assert_eq!(s.len(), w * h, "box filter plane size");
        }
        let inv_nx: Vec<f32> = self.inv_nx.iter().map(|&v| v as f32).collect();
        let r = self.radius;
        let n_bands = h.div_ceil(BAND_ROWS);
        let band_rows = |k: usize| k * BAND_ROWS..((k + 1) * BAND_ROWS).min(h);
        // The rows of a and b that the second pass of band k reads.
        let needs = |k: usize| {
            let rows = band_rows(k);
            rows.start.saturating_sub(r)..(rows.end - 1 + r).min(h - 1) + 1
        };
        // Contiguous groups of bands, one job each: a group runs the first pass band by band
        // and, right behind it, the second pass of every band whose rows of a and b it has
        // just written (still in cache); the other bands' second passes follow once all groups
        // are done. Every band's passes are the same operations whatever the grouping, so the
        // result does not depend on the thread count.
        let groups = rayon::current_num_threads().clamp(1, n_bands);
        let first_band = |g: usize| g * n_bands / groups;
        let group_rows =
            |g: usize| band_rows(first_band(g)).start..band_rows(first_band(g + 1) - 1).end;
        let fused = |k: usize| {
            let g = (0..groups).rfind(|&g| first_band(g) <= k).unwrap_or(0);
            let (need, rows) = (needs(k), group_rows(g));
            rows.start <= need.start && need.end <= rows.end
        };
        let mut parts = Vec::with_capacity(groups);
        {
            let (mut a, mut b, mut o) = (&mut *a, &mut *b, &mut *out);
            for g in 0..groups {
                let n = group_rows(g).len() * w;
                let (ga, ra) = std::mem::take(&mut a).split_at_mut(n);
                let (gb, rb) = std::mem::take(&mut b).split_at_mut(n);
                let (go, ro) = std::mem::take(&mut o).split_at_mut(n);
                parts.push((g, ga, gb, go));
                (a, b, o) = (ra, rb, ro);
            }
        }
        parts.into_par_iter().for_each(|(g, a, b, o)| {
            let rows = group_rows(g);
            let base = rows.start;
            let bands = first_band(g)..first_band(g + 1);
            let mut next = bands.start;
            for k in bands.clone() {
                let ys = band_rows(k);
                let (lo, hi) = ((ys.start - base) * w, (ys.end - base) * w);
                lcdepth_simd::run(
                    #[inline(always)]
                    || {
                        self.gray_ab_band_f32(
                            ys.start,
                            ys.end,
                            guide,
                            p,
                            eps,
                            &inv_nx,
                            &mut a[lo..hi],
                            &mut b[lo..hi],
                        )
                    },
                );
                while next < bands.end && (!fused(next) || needs(next).end <= ys.end) {
                    if fused(next) {
                        let yj = band_rows(next);
                        let o = &mut o[(yj.start - base) * w..(yj.end - base) * w];
                        lcdepth_simd::run(
                            #[inline(always)]
                            || {
                                self.gray_apply_band_f32(
                                    yj.start, yj.end, guide, a, b, base, &inv_nx, o,
                                )
                            },
                        );
                    }
                    next += 1;
                }
            }
        });
        let (a, b) = (&*a, &*b);
        out.par_chunks_mut(BAND_ROWS * w)
            .enumerate()
            .filter(|(k, _)| !fused(*k))
            .for_each(|(k, o)| {
                let ys = band_rows(k);
                lcdepth_simd::run(
                    #[inline(always)]
                    || self.gray_apply_band_f32(ys.start, ys.end, guide, a, b, 0, &inv_nx, o),
                );
            });
    }

    /// Rows `y0..y1` of the first pass of [`BoxFilter::guided_gray_f32`] into the band's rows
    /// of `a` and `b`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn gray_ab_band_f32(
        &self,
        y0: usize,
        y1: usize,
        guide: &[f32],
        p: &[f32],
        eps: f32,
        inv_nx: &[f32],
        a: &mut [f32],
        b: &mut [f32],
    ) {
        let (w, h, r) = (self.width, self.height, self.radius);
        let mut col = [
            vec![0.0f32; w],
            vec![0.0f32; w],
            vec![0.0f32; w],
            vec![0.0f32; w],
        ];
        let mut win = vec![[0.0f32; 4]; w];
        let row = |y: usize| (&guide[y * w..][..w], &p[y * w..][..w]);
        let zero = vec![0.0f32; w];
        let mut diff = vec![[0.0f32; 4]; w];
        for yy in y0.saturating_sub(r)..=(y0 + r).min(h - 1) {
            let (g, q) = row(yy);
            let [ci, cp, cii, cip] = &mut col;
            slide_moments_f32(ci, cp, cii, cip, g, q, &zero, &zero);
        }
        for y in y0..y1 {
            if y > y0 {
                let [(ga, pa), (gs, ps)] = self.entering_leaving(y, &row, &zero);
                let [ci, cp, cii, cip] = &mut col;
                slide_moments_f32(ci, cp, cii, cip, ga, pa, gs, ps);
            }
            let [ci, cp, cii, cip] = &col;
            window_sums_f32([ci, cp, cii, cip], r, &mut win, &mut diff);
            let inv_ny = (1.0 / self.ny[y]) as f32;
            let o = (y - y0) * w;
            gray_ab_row_f32(
                &win,
                inv_nx,
                inv_ny,
                eps,
                &mut a[o..][..w],
                &mut b[o..][..w],
            );
        }
    }

    /// The two planes' rows that enter (`y + r`) and leave (`y − r − 1`) the column sums when
    /// they move to row `y`, `row(y)` giving both planes' rows; `zero` (a row of zeros) where
    /// there is no such row.
    #[inline(always)]
    fn entering_leaving<'a>(
        &self,
        y: usize,
        row: &impl Fn(usize) -> (&'a [f32], &'a [f32]),
        zero: &'a [f32],
    ) -> [(&'a [f32], &'a [f32]); 2] {
        let r = self.radius;
        let enter = if y + r < self.height {
            row(y + r)
        } else {
            (zero, zero)
        };
        let leave = y.checked_sub(r + 1).map_or((zero, zero), row);
        [enter, leave]
    }

    /// Rows `y0..y1` of the second pass of [`BoxFilter::guided_gray_f32`] into the band's
    /// rows of `out`; `a` and `b` hold the rows from `base` on (all that the band reads).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn gray_apply_band_f32(
        &self,
        y0: usize,
        y1: usize,
        guide: &[f32],
        a: &[f32],
        b: &[f32],
        base: usize,
        inv_nx: &[f32],
        out: &mut [f32],
    ) {
        let (w, h, r) = (self.width, self.height, self.radius);
        let mut col = [vec![0.0f32; w], vec![0.0f32; w]];
        let mut win = vec![[0.0f32; 2]; w];
        let row = |y: usize| (&a[(y - base) * w..][..w], &b[(y - base) * w..][..w]);
        let zero = vec![0.0f32; w];
        let mut diff = vec![[0.0f32; 2]; w];
        for yy in y0.saturating_sub(r)..=(y0 + r).min(h - 1) {
            let (ra, rb) = row(yy);
            let [ca, cb] = &mut col;
            slide_pair_f32(ca, cb, ra, rb, &zero, &zero);
        }
        for y in y0..y1 {
            if y > y0 {
                let [(aa, ba), (as_, bs)] = self.entering_leaving(y, &row, &zero);
                let [ca, cb] = &mut col;
                slide_pair_f32(ca, cb, aa, ba, as_, bs);
            }
            let [ca, cb] = &col;
            window_sums_f32([ca, cb], r, &mut win, &mut diff);
            let inv_ny = (1.0 / self.ny[y]) as f32;
            let g = &guide[y * w..][..w];
            let o = &mut out[(y - y0) * w..][..w];
            for (((o, &g), &[sa, sb]), &ix) in o.iter_mut().zip(g).zip(&win).zip(inv_nx) {
                let inv = inv_ny * ix;
                *o = (sa * inv) * g + sb * inv;
            }
        }
    }
}

/// The column sums of I, p, I², I·p moved by one row: row `(ga, pa)` enters, row `(gs, ps)`
/// leaves (a row of zeros where there is none). Separate slices, so the loop vectorises.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn slide_moments_f32(
    ci: &mut [f32],
    cp: &mut [f32],
    cii: &mut [f32],
    cip: &mut [f32],
    ga: &[f32],
    pa: &[f32],
    gs: &[f32],
    ps: &[f32],
) {
    let w = ci.len();
    let (cp, cii, cip) = (&mut cp[..w], &mut cii[..w], &mut cip[..w]);
    let (ga, pa, gs, ps) = (&ga[..w], &pa[..w], &gs[..w], &ps[..w]);
    for x in 0..w {
        let (i, q, j, s) = (ga[x], pa[x], gs[x], ps[x]);
        ci[x] += i - j;
        cp[x] += q - s;
        cii[x] += i * i - j * j;
        cip[x] += i * q - j * s;
    }
}

/// Two column sums moved by one row: `(aa, ba)` enters, `(as_, bs)` leaves.
#[inline(always)]
fn slide_pair_f32(ca: &mut [f32], cb: &mut [f32], aa: &[f32], ba: &[f32], as_: &[f32], bs: &[f32]) {
    let w = ca.len();
    let cb = &mut cb[..w];
    let (aa, ba, as_, bs) = (&aa[..w], &ba[..w], &as_[..w], &bs[..w]);
    for x in 0..w {
        ca[x] += aa[x] - as_[x];
        cb[x] += ba[x] - bs[x];
    }
}

/// One row of the f32 first pass's finish: window means from the sums `win` (of I, p, I², I·p
/// per pixel) and `1/N_r`, then `a = cov/(var + eps)`, `b = mean(p) − a·mean(I)`.
#[inline(always)]
fn gray_ab_row_f32(
    win: &[[f32; 4]],
    inv_nx: &[f32],
    inv_ny: f32,
    eps: f32,
    a: &mut [f32],
    b: &mut [f32],
) {
    let w = a.len();
    let (b, win, inv_nx) = (&mut b[..w], &win[..w], &inv_nx[..w]);
    for x in 0..w {
        let [si, sp, sii, sip] = win[x];
        let inv = inv_ny * inv_nx[x];
        let (mi, mp) = (si * inv, sp * inv);
        let var = sii * inv - mi * mi;
        let cov = sip * inv - mi * mp;
        let av = cov / (var + eps);
        a[x] = av;
        b[x] = mp - av * mi;
    }
}

/// `a += b` lane by lane.
#[inline(always)]
fn add_n<const N: usize>(a: &mut [f32; N], b: &[f32; N]) {
    for c in 0..N {
        a[c] += b[c];
    }
}

/// Clipped window sums of radius `r` along one row of each of `N` planes' column sums `col`
/// into `out` (interleaved: `out[x][c]` for plane `c`; `diff`: scratch of the same length):
/// direct sums where the window is clipped, sliding sums in between — the differences
/// `col[x + r + 1] − col[x − r]` first (a loop that vectorises), then four equal pieces summed
/// as interleaved independent chains, each started from a direct sum (the `N` planes of one
/// piece in one register: the chains' additions are vector additions); the remainder
/// continues the last chain. Each plane's sums are the same operations in the same order as
/// for that plane alone.
#[inline(always)]
fn window_sums_f32<const N: usize>(
    col: [&[f32]; N],
    r: usize,
    out: &mut [[f32; N]],
    diff: &mut [[f32; N]],
) {
    let w = col[0].len();
    let col: [&[f32]; N] = std::array::from_fn(|c| &col[c][..w]);
    let out = &mut out[..w];
    let direct = |x: usize| -> [f32; N] {
        std::array::from_fn(|c| {
            col[c][x.saturating_sub(r)..=(x + r).min(w - 1)]
                .iter()
                .sum()
        })
    };
    let split1 = r.min(w);
    let split2 = w.saturating_sub(r + 1).max(split1);
    let mut s = direct(0);
    for x in 0..split1 {
        out[x] = s;
        if x + r + 1 < w {
            for c in 0..N {
                s[c] += col[c][x + r + 1];
            }
        }
    }
    if split2 > split1 {
        let n = split2 - split1;
        let d = &mut diff[..n];
        let hi: [&[f32]; N] = std::array::from_fn(|c| &col[c][split1 + r + 1..][..n]);
        let lo: [&[f32]; N] = std::array::from_fn(|c| &col[c][split1 - r..][..n]);
        for (x, d) in d.iter_mut().enumerate() {
            for c in 0..N {
                d[c] = hi[c][x] - lo[c][x];
            }
        }
        // Four equal pieces, summed as four interleaved chains (locals, zipped: no bounds
        // checks); the remainder continues the last chain.
        let seg = n / 4;
        let mid = &mut out[split1..split2];
        let (mut s0, mut s1, mut s2, mut s3) = (
            direct(split1),
            direct(split1 + seg),
            direct(split1 + 2 * seg),
            direct(split1 + 3 * seg),
        );
        {
            let (d01, d23) = d[..4 * seg].split_at(2 * seg);
            let ((d0, d1), (d2, d3)) = (d01.split_at(seg), d23.split_at(seg));
            let (o01, o23) = mid[..4 * seg].split_at_mut(2 * seg);
            let ((o0, o1), (o2, o3)) = (o01.split_at_mut(seg), o23.split_at_mut(seg));
            let outs = o0
                .iter_mut()
                .zip(o1.iter_mut())
                .zip(o2.iter_mut().zip(o3.iter_mut()));
            let ds = d0.iter().zip(d1).zip(d2.iter().zip(d3));
            for (((o0, o1), (o2, o3)), ((e0, e1), (e2, e3))) in outs.zip(ds) {
                (*o0, *o1, *o2, *o3) = (s0, s1, s2, s3);
                add_n(&mut s0, e0);
                add_n(&mut s1, e1);
                add_n(&mut s2, e2);
                add_n(&mut s3, e3);
            }
        }
        for (o, e) in mid[4 * seg..].iter_mut().zip(&d[4 * seg..]) {
            *o = s3;
            add_n(&mut s3, e);
        }
        s = direct(split2);
    }
    for x in split2..w {
        out[x] = s;
        for c in 0..N {
            if x >= r {
                s[c] -= col[c][x - r];
            }
            if x + r + 1 < w {
                s[c] += col[c][x + r + 1];
            }
        }
    }
}

/// Mean over (2r+1)² windows with replicated border pixels, summed directly (for small r).
/// `tmp` is scratch of the same size.
#[inline(always)]
pub fn mean_replicate(
    src: &[f32],
    width: usize,
    height: usize,
    r: usize,
    dst: &mut [f32],
    tmp: &mut Vec<f32>,
) {
    let (w, h) = (width, height);
    assert_eq!(src.len(), w * h);
    assert_eq!(dst.len(), w * h);
    if r == 0 {
        dst.copy_from_slice(src);
        return;
    }
    tmp.resize(w * h, 0.0);
    if r == 1 && w >= 2 && h >= 2 {
        mean3_replicate(src, w, h, dst, tmp);
        return;
    }
    let inv = 1.0 / (2 * r + 1) as f32;
    // Horizontal pass into tmp (clamped indices only near the borders).
    for y in 0..h {
        let row = &src[y * w..(y + 1) * w];
        let out = &mut tmp[y * w..(y + 1) * w];
        let clamped = |x: usize| -> f32 {
            let mut s = 0.0f32;
            for u in 0..=2 * r {
                s += row[(x + u).saturating_sub(r).min(w - 1)];
            }
            s
        };
        if w > 2 * r {
            for (x, o) in out.iter_mut().enumerate().take(r) {
                *o = clamped(x);
            }
            for (o, win) in out[r..w - r].iter_mut().zip(row.windows(2 * r + 1)) {
                *o = win.iter().sum();
            }
            for x in w - r..w {
                out[x] = clamped(x);
            }
        } else {
            for (x, o) in out.iter_mut().enumerate() {
                *o = clamped(x);
            }
        }
    }
    // Vertical pass into dst.
    for y in 0..h {
        let out = &mut dst[y * w..(y + 1) * w];
        out.fill(0.0);
        for v in 0..=2 * r {
            let yy = (y + v).saturating_sub(r).min(h - 1);
            let row = &tmp[yy * w..(yy + 1) * w];
            for (o, &t) in out.iter_mut().zip(row) {
                *o += t;
            }
        }
        for o in out.iter_mut() {
            *o *= inv * inv;
        }
    }
}

/// The 3×3 case of [`mean_replicate`], written for auto-vectorisation.
#[inline(always)]
fn mean3_replicate(src: &[f32], w: usize, h: usize, dst: &mut [f32], tmp: &mut [f32]) {
    for y in 0..h {
        row_sums3(&src[y * w..][..w], &mut tmp[y * w..][..w]);
    }
    for y in 0..h {
        let a = &tmp[y.saturating_sub(1) * w..][..w];
        let b = &tmp[y * w..][..w];
        let c = &tmp[(y + 1).min(h - 1) * w..][..w];
        mean3_rows(a, b, c, &mut dst[y * w..][..w]);
    }
}

/// Sums of three along a row (`row.len() ≥ 2`) with replicated border pixels into `out`.
#[inline(always)]
pub(crate) fn row_sums3(row: &[f32], out: &mut [f32]) {
    let w = row.len();
    let out = &mut out[..w];
    out[0] = 2.0 * row[0] + row[1];
    for x in 1..w - 1 {
        out[x] = row[x - 1] + row[x] + row[x + 1];
    }
    out[w - 1] = row[w - 2] + 2.0 * row[w - 1];
}

/// The 3×3 mean of a row from the row sums of three of the rows above, at and below it.
#[inline(always)]
pub(crate) fn mean3_rows(a: &[f32], b: &[f32], c: &[f32], out: &mut [f32]) {
    const INV9: f32 = 1.0 / 9.0;
    let w = out.len();
    let (a, b, c) = (&a[..w], &b[..w], &c[..w]);
    for x in 0..w {
        out[x] = (a[x] + b[x] + c[x]) * INV9;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(w: usize, h: usize, seed: u32) -> Vec<f32> {
        (0..w * h)
            .map(|i| {
                let v = (i as u32)
                    .wrapping_mul(2654435761)
                    .wrapping_add(seed.wrapping_mul(40503));
                ((v >> 8) % 1000) as f32 / 1000.0
            })
            .collect()
    }

    #[test]
    fn clipped_box_mean_matches_naive_sum() {
        for &(w, h, r) in &[
            (37usize, 41usize, 3usize),
            (5, 70, 4),
            (50, 3, 10),
            (1, 1, 2),
            (20, 33, 0),
        ] {
            let src = plane(w, h, 7);
            let bf = BoxFilter::new(w, h, r);
            let mut dst = vec![0.0; w * h];
            bf.mean(&src, &mut dst);
            for y in 0..h {
                for x in 0..w {
                    let (mut s, mut n) = (0.0f64, 0usize);
                    for yy in y.saturating_sub(r)..=(y + r).min(h - 1) {
                        for xx in x.saturating_sub(r)..=(x + r).min(w - 1) {
                            s += src[yy * w + xx] as f64;
                            n += 1;
                        }
                    }
                    assert_eq!(bf.count(x, y), n as f64);
                    assert!(
                        (dst[y * w + x] as f64 - s / n as f64).abs() < 1e-6,
                        "{w}x{h} r{r} at {x},{y}"
                    );
                }
            }
        }
    }

    #[test]
    fn integer_moments_are_the_exact_window_sums() {
        for &(w, h, r) in &[(37usize, 141usize, 4usize), (9, 5, 10), (70, 66, 0)] {
            let g: Vec<u8> = (0..w * h).map(|i| ((i * 2654435761) >> 7) as u8).collect();
            let p: Vec<u16> = (0..w * h).map(|i| ((i * 40503) % 9181) as u16).collect();
            let bf = BoxFilter::new(w, h, r);
            assert!(bf.moments_fit(9180));
            // Each f32 output carries one sum exactly: below 2^24 as it is, the larger ones
            // modulo 2^23 (ΣI·p); N_r (mod 64) is checked through ΣI + 2^17·N_r.
            let lo = |v: i64| (v % (1 << 23)) as f32;
            let sums = |pick: fn(&[f64; 4], f64) -> [i64; 2]| {
                let (mut o0, mut o1) = (vec![0.0f32; w * h], vec![0.0f32; w * h]);
                bf.moments_u8(&g, &p, [&mut o0, &mut o1], |m, n, _| pick(m, n).map(lo));
                (o0, o1)
            };
            let (si, sp) = sums(|m, n| [m[0] as i64 + (n as i64) * (1 << 17), m[1] as i64]);
            let (sii, sip) = sums(|m, _| [m[2] as i64, m[3] as i64]);
            for y in 0..h {
                for x in 0..w {
                    let mut s = [0i64; 4];
                    let mut n = 0i64;
                    for yy in y.saturating_sub(r)..=(y + r).min(h - 1) {
                        for xx in x.saturating_sub(r)..=(x + r).min(w - 1) {
                            let (i, q) = (g[yy * w + xx] as i64, p[yy * w + xx] as i64);
                            s = [s[0] + i, s[1] + q, s[2] + i * i, s[3] + i * q];
                            n += 1;
                        }
                    }
                    let k = y * w + x;
                    let got = [si[k], sp[k], sii[k], sip[k]];
                    let want = [lo(s[0] + n * (1 << 17)), lo(s[1]), lo(s[2]), lo(s[3])];
                    assert_eq!(got, want, "{w}x{h} r{r} at {x},{y}");
                }
            }
        }
        // 441 · 255 · 65535 does not fit in 32 bits.
        assert!(!BoxFilter::new(100, 100, 10).moments_fit(u16::MAX));
    }

    #[test]
    fn replicate_mean_matches_naive_sum() {
        let (w, h) = (13, 9);
        let src = plane(w, h, 3);
        for r in 0..3 {
            let mut dst = vec![0.0; w * h];
            mean_replicate(&src, w, h, r, &mut dst, &mut Vec::new());
            for y in 0..h as isize {
                for x in 0..w as isize {
                    let mut s = 0.0f64;
                    for v in -(r as isize)..=r as isize {
                        for u in -(r as isize)..=r as isize {
                            let xx = (x + u).clamp(0, w as isize - 1) as usize;
                            let yy = (y + v).clamp(0, h as isize - 1) as usize;
                            s += src[yy * w + xx] as f64;
                        }
                    }
                    let m = s / ((2 * r + 1) * (2 * r + 1)) as f64;
                    assert!((dst[y as usize * w + x as usize] as f64 - m).abs() < 1e-5);
                }
            }
        }
    }
}
