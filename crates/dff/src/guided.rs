//! The guided filter (He, Sun & Tang, ECCV 2010 / TPAMI 35(6) 2013) with gray and colour
//! guides, and the fast subsampled variant (He & Sun, arXiv:1505.00996).
//!
//! Guides are intensities in [0, 1]; ε is measured against the guide's local variance. Windows
//! are clipped at the border (see [`crate::boxfilter`]). Gray guide: two fused box-filter passes
//! (the means of I, p, I², I·p, then the means of a and b). Colour guide: a per-pixel 3×3
//! symmetric solve `(Σ + εU)⁻¹ cov`.

use crate::boxfilter::BoxFilter;
use serde::{Deserialize, Serialize};

/// Which image guides the filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GuideKind {
    /// Rec. 601 luma of the frame.
    Gray,
    /// The frame's RGB channels (gray frames fall back to the gray guide).
    Color,
}

/// Guided-filter parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GuidedFilterParams {
    /// Window radius r (side 2r+1), in full-resolution pixels.
    pub radius: usize,
    /// Regulariser ε, for guide intensities in [0, 1].
    pub eps: f64,
    /// Gray or colour guide.
    pub guide: GuideKind,
    /// Subsampling factor s of the fast guided filter; 1 = exact filter. The coarse radius is
    /// `max(1, round(r / s))`.
    pub subsample: usize,
}

impl GuidedFilterParams {
    /// r = 10, ε = 1e-3, gray guide, exact: the defaults proposed for the paper pipeline (Jeon et
    /// al.'s RDF code uses r = 10 and ε = 1e-3; Xiao et al. do not state theirs).
    pub fn paper() -> Self {
        Self {
            radius: 10,
            eps: 1e-3,
            guide: GuideKind::Gray,
            subsample: 1,
        }
    }
}

impl Default for GuidedFilterParams {
    fn default() -> Self {
        Self::paper()
    }
}

/// Regularised colour covariance `Σ + ε·U` (packed `[xx, xy, xz, yy, yz, zz]`) from the window
/// means `mu` and the window means of the products `sq` (same packing).
#[inline]
pub fn regularised_cov3(mu: [f64; 3], sq: [f64; 6], eps: f64) -> [f64; 6] {
    [
        sq[0] - mu[0] * mu[0] + eps,
        sq[1] - mu[0] * mu[1],
        sq[2] - mu[0] * mu[2],
        sq[3] - mu[1] * mu[1] + eps,
        sq[4] - mu[1] * mu[2],
        sq[5] - mu[2] * mu[2] + eps,
    ]
}

/// Inverse of the symmetric 3×3 matrix `[[a, b, c], [b, d, e], [c, e, f]]`, returned as the
/// six unique entries in the same order (adjugate / determinant).
#[inline]
pub fn inverse_sym3(m: [f64; 6]) -> [f64; 6] {
    let [a, b, c, d, e, f] = m;
    let i00 = d * f - e * e;
    let i01 = c * e - b * f;
    let i02 = b * e - c * d;
    let i11 = a * f - c * c;
    let i12 = b * c - a * e;
    let i22 = a * d - b * b;
    let det = a * i00 + b * i01 + c * i02;
    let inv = 1.0 / det;
    [
        i00 * inv,
        i01 * inv,
        i02 * inv,
        i11 * inv,
        i12 * inv,
        i22 * inv,
    ]
}

#[inline]
fn sym3_mul(s: &[f64; 6], v: [f64; 3]) -> [f64; 3] {
    [
        s[0] * v[0] + s[1] * v[1] + s[2] * v[2],
        s[1] * v[0] + s[3] * v[1] + s[4] * v[2],
        s[2] * v[0] + s[4] * v[1] + s[5] * v[2],
    ]
}

/// The gray guided filter's second pass: `out = mean(a) · I + mean(b)` (f64, rounded to f32).
fn apply_gray<G: Copy + Into<f64> + Sync>(
    bf: &BoxFilter,
    a: &[f32],
    b: &[f32],
    guide: &[G],
    out: &mut [f32],
) {
    let w = bf.width();
    bf.run_rows(
        [a, b],
        |v| [v[0] as f64, v[1] as f64],
        [out],
        |y, means, [o]| {
            let g = &guide[y * w..][..w];
            for ((o, m), &g) in o.iter_mut().zip(means).zip(g) {
                *o = (m[0] * g.into() + m[1]) as f32;
            }
        },
    );
}

/// What [`GuidedFilter::filter_gray_f32`] leaves, relative to the largest |p|, where the exact
/// filter gives 0 (p zero over the window): the f32 running sums' rounding residue, measured
/// at most ≈ 1e-6 on rendered 8-bit stacks (`examples/gf_f32_check`) and checked in
/// `tests::f32_gray_path_follows_the_f64_filter`.
pub const F32_RESIDUE: f32 = 1e-5;

/// Scratch planes for one guided filter, reused across frames.
#[derive(Debug, Default)]
pub struct GfScratch {
    planes: Vec<Vec<f32>>,
}

impl GfScratch {
    fn take(&mut self, n: usize, len: usize) -> Vec<Vec<f32>> {
        let mut v: Vec<Vec<f32>> = std::mem::take(&mut self.planes);
        v.resize_with(n.max(v.len()), Vec::new);
        for p in v.iter_mut() {
            p.resize(len, 0.0);
        }
        v
    }
}

/// A guided filter configured for one image size.
#[derive(Debug, Clone)]
pub struct GuidedFilter {
    params: GuidedFilterParams,
    width: usize,
    height: usize,
    full: BoxFilter,
    /// Coarse grid for the fast variant: (width, height, filter).
    coarse: Option<(usize, usize, BoxFilter)>,
}

impl GuidedFilter {
    /// Prepares the filter for `width`×`height` planes.
    pub fn new(width: usize, height: usize, params: GuidedFilterParams) -> Self {
        let s = params.subsample.max(1);
        let coarse = (s > 1).then(|| {
            let (wc, hc) = (width.div_ceil(s), height.div_ceil(s));
            let rc = ((params.radius as f64 / s as f64).round() as usize).max(1);
            (wc, hc, BoxFilter::new(wc, hc, rc))
        });
        Self {
            params,
            width,
            height,
            full: BoxFilter::new(width, height, params.radius),
            coarse,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &GuidedFilterParams {
        &self.params
    }

    /// Filters `p` with the gray guide `guide` (values in [0, 1]) into `out`.
    pub fn filter_gray(&self, guide: &[f32], p: &[f32], out: &mut [f32], scratch: &mut GfScratch) {
        let len = self.width * self.height;
        assert!(guide.len() == len && p.len() == len && out.len() == len);
        let eps = self.params.eps;
        match &self.coarse {
            None => {
                let mut pl = scratch.take(2, len);
                {
                    let (a, rest) = pl.split_at_mut(1);
                    gray_ab(&self.full, guide, p, eps, &mut a[0], &mut rest[0]);
                    let (a, b) = (&a[0], &rest[0]);
                    apply_gray(&self.full, a, b, guide, out);
                }
                scratch.planes = pl;
            }
            Some((wc, hc, bfc)) => {
                let lc = wc * hc;
                let mut pl = scratch.take(6, len.max(lc));
                let s = self.params.subsample;
                for p_ in pl.iter_mut() {
                    p_.truncate(lc);
                }
                let (gi, rest) = pl.split_at_mut(1);
                let (pi, rest) = rest.split_at_mut(1);
                let (ai, rest) = rest.split_at_mut(1);
                let (bi, rest) = rest.split_at_mut(1);
                let (ma, mb) = rest.split_at_mut(1);
                subsample_nearest(guide, self.width, self.height, s, *wc, *hc, &mut gi[0]);
                subsample_nearest(p, self.width, self.height, s, *wc, *hc, &mut pi[0]);
                gray_ab(bfc, &gi[0], &pi[0], eps, &mut ai[0], &mut bi[0]);
                bfc.run(
                    [ai[0].as_slice(), bi[0].as_slice()],
                    |v| [v[0] as f64, v[1] as f64],
                    [ma[0].as_mut_slice(), mb[0].as_mut_slice()],
                    |_, m, _| [m[0] as f32, m[1] as f32],
                );
                let (w, h) = (self.width, self.height);
                let (ma, mb) = (&ma[0], &mb[0]);
                upsample_apply(w, h, s, *wc, *hc, out, |i, x| {
                    let a = bilinear(ma, *wc, x);
                    let b = bilinear(mb, *wc, x);
                    (a * guide[i] as f64 + b) as f32
                });
                scratch.planes = pl;
            }
        }
    }

    /// [`GuidedFilter::filter_gray`] in f32 ([`BoxFilter::guided_gray_f32`]), for a guide in
    /// 8-bit units (ε in the same units) and an input `p` ≥ 0 of at most a few thousand: about
    /// twice as fast, with the f32 rounding of the running sums (relative errors ≈ 1e-6 of the
    /// window sums of I², I·p; [`F32_RESIDUE`] bounds what is left where `p` is zero). The
    /// subsampled variant goes through [`GuidedFilter::filter_gray`].
    pub fn filter_gray_f32(
        &self,
        guide: &[f32],
        p: &[f32],
        out: &mut [f32],
        scratch: &mut GfScratch,
    ) {
        if self.coarse.is_some() {
            return self.filter_gray(guide, p, out, scratch);
        }
        let len = self.width * self.height;
        assert!(guide.len() == len && p.len() == len && out.len() == len);
        let mut pl = scratch.take(2, len);
        {
            let [a, b] = pl.get_disjoint_mut([0, 1]).expect("two planes");
            self.full
                .guided_gray_f32(guide, p, self.params.eps as f32, [a, b], out);
        }
        scratch.planes = pl;
    }

    /// [`GuidedFilter::filter_gray`] for an 8-bit guide and an integer-valued input: filters
    /// `p_scale · p` with the guide `guide` (in the guide units that ε refers to) into `out`.
    ///
    /// The first pass (the window means of I, p, I², I·p) runs on exact integer sums, so the
    /// local variances and covariances are free of the cancellation and drift of floating-point
    /// running sums; the second pass is that of [`GuidedFilter::filter_gray`]. Inputs too large
    /// for 32-bit window sums, and the subsampled variant, go through
    /// [`GuidedFilter::filter_gray`] on f32 copies.
    pub fn filter_gray_u8(
        &self,
        guide: &[u8],
        p: &[u16],
        p_scale: f64,
        out: &mut [f32],
        scratch: &mut GfScratch,
    ) {
        let len = self.width * self.height;
        assert!(guide.len() == len && p.len() == len && out.len() == len);
        let p_max = p.iter().copied().max().unwrap_or(0);
        if self.coarse.is_some() || !self.full.moments_fit(p_max) {
            let mut pl = scratch.take(2, len);
            let [g, pf] = pl.get_disjoint_mut([0, 1]).expect("two planes");
            g.iter_mut().zip(guide).for_each(|(d, &v)| *d = v as f32);
            pf.iter_mut()
                .zip(p)
                .for_each(|(d, &v)| *d = (v as f64 * p_scale) as f32);
            let (g, pf) = (std::mem::take(g), std::mem::take(pf));
            scratch.planes = pl;
            self.filter_gray(&g, &pf, out, scratch);
            return;
        }
        let eps = self.params.eps;
        let mut pl = scratch.take(2, len);
        {
            let [a, b] = pl.get_disjoint_mut([0, 1]).expect("two planes");
            self.full.moments_u8(guide, p, [a, b], move |m, n, inv_n| {
                // n²·var and n²·cov exactly (integers below 2^53), then scaled.
                let var_n2 = n * m[2] - m[0] * m[0];
                let cov_n2 = n * m[3] - m[0] * m[1];
                // a is stored as f32: an f32 division is accurate enough and twice as fast.
                let a = ((cov_n2 * p_scale) as f32 / (var_n2 + eps * n * n) as f32) as f64;
                [a as f32, ((m[1] * p_scale - a * m[0]) * inv_n) as f32]
            });
        }
        let (a, b) = (&pl[0], &pl[1]);
        apply_gray(&self.full, a, b, guide, out);
        scratch.planes = pl;
    }

    /// Filters `p` with the colour guide `guide` (three planes R, G, B in [0, 1]) into `out`.
    pub fn filter_color(
        &self,
        guide: [&[f32]; 3],
        p: &[f32],
        out: &mut [f32],
        scratch: &mut GfScratch,
    ) {
        let len = self.width * self.height;
        assert!(guide.iter().all(|g| g.len() == len) && p.len() == len && out.len() == len);
        let eps = self.params.eps;
        match &self.coarse {
            None => {
                let mut pl = scratch.take(4, len);
                {
                    let [a0, a1, a2, b] = pl.get_disjoint_mut([0, 1, 2, 3]).expect("four planes");
                    color_ab(&self.full, guide, p, eps, [a0, a1, a2, b]);
                }
                self.full.run(
                    [
                        pl[0].as_slice(),
                        pl[1].as_slice(),
                        pl[2].as_slice(),
                        pl[3].as_slice(),
                    ],
                    |v| [v[0] as f64, v[1] as f64, v[2] as f64, v[3] as f64],
                    [out],
                    |i, m, _| {
                        [(m[0] * guide[0][i] as f64
                            + m[1] * guide[1][i] as f64
                            + m[2] * guide[2][i] as f64
                            + m[3]) as f32]
                    },
                );
                scratch.planes = pl;
            }
            Some((wc, hc, bfc)) => {
                let lc = wc * hc;
                let s = self.params.subsample;
                let (w, h) = (self.width, self.height);
                let mut pl = scratch.take(12, len.max(lc));
                for p_ in pl.iter_mut() {
                    p_.truncate(lc);
                }
                let [g0, g1, g2, pc, a0, a1, a2, b, m0, m1, m2, m3] = pl
                    .get_disjoint_mut([0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11])
                    .expect("twelve planes");
                subsample_nearest(guide[0], w, h, s, *wc, *hc, g0);
                subsample_nearest(guide[1], w, h, s, *wc, *hc, g1);
                subsample_nearest(guide[2], w, h, s, *wc, *hc, g2);
                subsample_nearest(p, w, h, s, *wc, *hc, pc);
                color_ab(
                    bfc,
                    [g0.as_slice(), g1.as_slice(), g2.as_slice()],
                    pc,
                    eps,
                    [a0, a1, a2, b],
                );
                bfc.run(
                    [a0.as_slice(), a1.as_slice(), a2.as_slice(), b.as_slice()],
                    |v| [v[0] as f64, v[1] as f64, v[2] as f64, v[3] as f64],
                    [
                        m0.as_mut_slice(),
                        m1.as_mut_slice(),
                        m2.as_mut_slice(),
                        m3.as_mut_slice(),
                    ],
                    |_, m, _| [m[0] as f32, m[1] as f32, m[2] as f32, m[3] as f32],
                );
                let (m0, m1, m2, m3) = (&*m0, &*m1, &*m2, &*m3);
                upsample_apply(w, h, s, *wc, *hc, out, |i, x| {
                    let mut q = bilinear(m3, *wc, x);
                    for (m, g) in [m0, m1, m2].into_iter().zip(guide) {
                        q += bilinear(m, *wc, x) * g[i] as f64;
                    }
                    q as f32
                });
                scratch.planes = pl;
            }
        }
    }
}

/// Per-window linear coefficients (a, b) of the gray guided filter.
fn gray_ab(bf: &BoxFilter, guide: &[f32], p: &[f32], eps: f64, a: &mut [f32], b: &mut [f32]) {
    bf.run(
        [guide, p],
        |v| {
            let (i, p) = (v[0] as f64, v[1] as f64);
            [i, p, i * i, i * p]
        },
        [a, b],
        |_, m, _| {
            let var = m[2] - m[0] * m[0];
            let cov = m[3] - m[0] * m[1];
            // a is stored as f32: an f32 division is accurate enough and twice as fast.
            let a = ((cov as f32) / ((var + eps) as f32)) as f64;
            [a as f32, (m[1] - a * m[0]) as f32]
        },
    );
}

/// Per-window linear coefficients (a_r, a_g, a_b, b) of the colour guided filter.
fn color_ab(bf: &BoxFilter, g: [&[f32]; 3], p: &[f32], eps: f64, out: [&mut Vec<f32>; 4]) {
    let [a0, a1, a2, b] = out;
    bf.run(
        [g[0], g[1], g[2], p],
        |v| {
            let (r, gg, bb, p) = (v[0] as f64, v[1] as f64, v[2] as f64, v[3] as f64);
            [
                r,
                gg,
                bb,
                p,
                r * r,
                r * gg,
                r * bb,
                gg * gg,
                gg * bb,
                bb * bb,
                r * p,
                gg * p,
                bb * p,
            ]
        },
        [
            a0.as_mut_slice(),
            a1.as_mut_slice(),
            a2.as_mut_slice(),
            b.as_mut_slice(),
        ],
        |_, m, _| {
            let mu = [m[0], m[1], m[2]];
            let sigma = regularised_cov3(mu, [m[4], m[5], m[6], m[7], m[8], m[9]], eps);
            let cov = [
                m[10] - mu[0] * m[3],
                m[11] - mu[1] * m[3],
                m[12] - mu[2] * m[3],
            ];
            let a = sym3_mul(&inverse_sym3(sigma), cov);
            let b = m[3] - a[0] * mu[0] - a[1] * mu[1] - a[2] * mu[2];
            [a[0] as f32, a[1] as f32, a[2] as f32, b as f32]
        },
    );
}

fn subsample_nearest(
    src: &[f32],
    w: usize,
    h: usize,
    s: usize,
    wc: usize,
    hc: usize,
    dst: &mut [f32],
) {
    debug_assert_eq!(dst.len(), wc * hc);
    for yc in 0..hc {
        let y = (yc * s).min(h - 1);
        for xc in 0..wc {
            dst[yc * wc + xc] = src[y * w + (xc * s).min(w - 1)];
        }
    }
}

/// Bilinear sample position on the coarse grid: (x0, x1, tx, y0, y1, ty).
type Bil = (usize, usize, f64, usize, usize, f64);

#[inline]
fn bilinear(m: &[f32], wc: usize, b: Bil) -> f64 {
    let (x0, x1, tx, y0, y1, ty) = b;
    let top = m[y0 * wc + x0] as f64 * (1.0 - tx) + m[y0 * wc + x1] as f64 * tx;
    let bot = m[y1 * wc + x0] as f64 * (1.0 - tx) + m[y1 * wc + x1] as f64 * tx;
    top * (1.0 - ty) + bot * ty
}

/// Coarse sample (xc, yc) sits at full-resolution pixel (xc·s, yc·s).
fn upsample_apply(
    w: usize,
    h: usize,
    s: usize,
    wc: usize,
    hc: usize,
    out: &mut [f32],
    f: impl Fn(usize, Bil) -> f32,
) {
    let axis = |i: usize, n: usize| -> (usize, usize, f64) {
        let u = i as f64 / s as f64;
        let i0 = (u.floor() as usize).min(n - 1);
        let i1 = (i0 + 1).min(n - 1);
        let t = if i1 == i0 { 0.0 } else { u - i0 as f64 };
        (i0, i1, t)
    };
    let xs: Vec<_> = (0..w).map(|x| axis(x, wc)).collect();
    for y in 0..h {
        let (y0, y1, ty) = axis(y, hc);
        for (x, &(x0, x1, tx)) in xs.iter().enumerate() {
            out[y * w + x] = f(y * w + x, (x0, x1, tx, y0, y1, ty));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise(w: usize, h: usize, seed: u64) -> Vec<f32> {
        let mut s = seed;
        (0..w * h)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 33) as f64 / (1u64 << 31) as f64) as f32
            })
            .collect()
    }

    /// Direct O(N r²) guided filter in f64, written from the TPAMI definition.
    /// Largest |out − reference| over all pixels.
    fn max_abs_error(out: &[f32], reference: &[f64]) -> f64 {
        out.iter()
            .zip(reference)
            .map(|(a, b)| (*a as f64 - b).abs())
            .fold(0.0, f64::max)
    }

    fn brute_gray(g: &[f32], p: &[f32], w: usize, h: usize, r: usize, eps: f64) -> Vec<f64> {
        let win = |x: usize, y: usize| {
            let xs = x.saturating_sub(r)..=(x + r).min(w - 1);
            let ys = y.saturating_sub(r)..=(y + r).min(h - 1);
            let mut v = Vec::new();
            for yy in ys {
                for xx in xs.clone() {
                    v.push(yy * w + xx);
                }
            }
            v
        };
        let mut a = vec![0.0; w * h];
        let mut b = vec![0.0; w * h];
        for y in 0..h {
            for x in 0..w {
                let ids = win(x, y);
                let n = ids.len() as f64;
                let mi = ids.iter().map(|&i| g[i] as f64).sum::<f64>() / n;
                let mp = ids.iter().map(|&i| p[i] as f64).sum::<f64>() / n;
                let var = ids.iter().map(|&i| (g[i] as f64 - mi).powi(2)).sum::<f64>() / n;
                let cov = ids
                    .iter()
                    .map(|&i| (g[i] as f64 - mi) * (p[i] as f64 - mp))
                    .sum::<f64>()
                    / n;
                a[y * w + x] = cov / (var + eps);
                b[y * w + x] = mp - a[y * w + x] * mi;
            }
        }
        let mut q = vec![0.0; w * h];
        for y in 0..h {
            for x in 0..w {
                let ids = win(x, y);
                let n = ids.len() as f64;
                let ma = ids.iter().map(|&i| a[i]).sum::<f64>() / n;
                let mb = ids.iter().map(|&i| b[i]).sum::<f64>() / n;
                q[y * w + x] = ma * g[y * w + x] as f64 + mb;
            }
        }
        q
    }

    fn brute_color(g: [&[f32]; 3], p: &[f32], w: usize, h: usize, r: usize, eps: f64) -> Vec<f64> {
        let win = |x: usize, y: usize| {
            let mut v = Vec::new();
            for yy in y.saturating_sub(r)..=(y + r).min(h - 1) {
                for xx in x.saturating_sub(r)..=(x + r).min(w - 1) {
                    v.push(yy * w + xx);
                }
            }
            v
        };
        let mut ab = vec![[0.0f64; 4]; w * h];
        for y in 0..h {
            for x in 0..w {
                let ids = win(x, y);
                let n = ids.len() as f64;
                let mu: Vec<f64> = (0..3)
                    .map(|c| ids.iter().map(|&i| g[c][i] as f64).sum::<f64>() / n)
                    .collect();
                let mp = ids.iter().map(|&i| p[i] as f64).sum::<f64>() / n;
                let mut s = [[0.0f64; 3]; 3];
                let mut cov = [0.0f64; 3];
                for &i in &ids {
                    for c in 0..3 {
                        cov[c] += (g[c][i] as f64 - mu[c]) * (p[i] as f64 - mp) / n;
                        for d in 0..3 {
                            s[c][d] += (g[c][i] as f64 - mu[c]) * (g[d][i] as f64 - mu[d]) / n;
                        }
                    }
                }
                for (c, row) in s.iter_mut().enumerate() {
                    row[c] += eps;
                }
                // Gaussian elimination on the 3×3 system.
                let mut m = [[0.0f64; 4]; 3];
                for c in 0..3 {
                    m[c][..3].copy_from_slice(&s[c]);
                    m[c][3] = cov[c];
                }
                for k in 0..3 {
                    for i in k + 1..3 {
                        let f = m[i][k] / m[k][k];
                        for j in k..4 {
                            m[i][j] -= f * m[k][j];
                        }
                    }
                }
                let mut a = [0.0f64; 3];
                for k in (0..3).rev() {
                    let mut v = m[k][3];
                    for j in k + 1..3 {
                        v -= m[k][j] * a[j];
                    }
                    a[k] = v / m[k][k];
                }
                let b = mp - a[0] * mu[0] - a[1] * mu[1] - a[2] * mu[2];
                ab[y * w + x] = [a[0], a[1], a[2], b];
            }
        }
        let mut q = vec![0.0; w * h];
        for y in 0..h {
            for x in 0..w {
                let ids = win(x, y);
                let n = ids.len() as f64;
                let mut m = [0.0f64; 4];
                for &i in &ids {
                    for k in 0..4 {
                        m[k] += ab[i][k] / n;
                    }
                }
                let i = y * w + x;
                q[i] = m[0] * g[0][i] as f64 + m[1] * g[1][i] as f64 + m[2] * g[2][i] as f64 + m[3];
            }
        }
        q
    }

    fn params(r: usize, eps: f64, guide: GuideKind, s: usize) -> GuidedFilterParams {
        GuidedFilterParams {
            radius: r,
            eps,
            guide,
            subsample: s,
        }
    }

    #[test]
    fn gray_matches_brute_force() {
        for &(w, h, r, eps) in &[
            (40usize, 35usize, 4usize, 1e-3f64),
            (23, 50, 10, 1e-4),
            (17, 9, 2, 1e-2),
        ] {
            let g = noise(w, h, 1);
            // A focus-measure-like input: 8-bit-unit magnitudes.
            let p: Vec<f32> = noise(w, h, 2).iter().map(|v| v * 200.0).collect();
            let gf = GuidedFilter::new(w, h, params(r, eps, GuideKind::Gray, 1));
            let mut out = vec![0.0; w * h];
            gf.filter_gray(&g, &p, &mut out, &mut GfScratch::default());
            let q = brute_gray(&g, &p, w, h, r, eps);
            let err = max_abs_error(&out, &q);
            eprintln!("gray {w}x{h} r{r}: max abs error {err:.2e}");
            // Absolute, on focus-measure-like values up to 200 (8-bit ML units).
            assert!(err < 1e-4, "{w}x{h} r{r}: max abs error {err}");
        }
    }

    #[test]
    fn f32_gray_path_follows_the_f64_filter() {
        // 8-bit-unit guide, FM-like input with a band of zero columns wide enough that the
        // exact filter is 0 inside it; several bands of rows, clipped windows on every side;
        // a radius beyond one band of rows. At 1 to 4 threads (the bands' passes are grouped
        // per thread), with the same bits.
        let cases = [
            (150usize, 140usize, 10usize),
            (37, 70, 20),
            (9, 5, 3),
            (23, 300, 70),
            (31, 333, 10),
        ];
        for &(w, h, r) in &cases {
            let g: Vec<f32> = noise(w, h, 6).iter().map(|v| (v * 255.0).floor()).collect();
            let p: Vec<f32> = noise(w, h, 7)
                .iter()
                .enumerate()
                .map(|(i, v)| {
                    let x = i % w;
                    if x >= w / 3 && x < 2 * w / 3 {
                        0.0
                    } else {
                        v * 230.0
                    }
                })
                .collect();
            let eps = 1e-3 * 255.0 * 255.0;
            let gf = GuidedFilter::new(w, h, params(r, eps, GuideKind::Gray, 1));
            let run = |threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .expect("pool");
                let mut out = vec![0.0; w * h];
                pool.install(|| gf.filter_gray_f32(&g, &p, &mut out, &mut GfScratch::default()));
                out
            };
            let out = run(1);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<u32>>();
            for threads in 2..=4 {
                assert!(
                    bits(&run(threads)) == bits(&out),
                    "{w}x{h} r{r}: {threads} threads differ from 1"
                );
            }
            let q = brute_gray(&g, &p, w, h, r, eps);
            let max_p = 230.0;
            let err = max_abs_error(&out, &q) / max_p;
            let residue = out
                .iter()
                .zip(&q)
                .filter(|(_, e)| **e == 0.0)
                .map(|(o, _)| (*o as f64).abs() / max_p)
                .fold(0.0, f64::max);
            eprintln!("f32 gray {w}x{h} r{r}: max error {err:.2e}, residue {residue:.2e} of max p");
            assert!(err < 1e-5, "{w}x{h} r{r}: max error {err:.2e} of max p");
            assert!(
                residue < F32_RESIDUE as f64,
                "{w}x{h} r{r}: residue {residue:.2e}"
            );
        }
    }

    #[test]
    fn integer_gray_path_matches_brute_force() {
        for &(w, h, r) in &[(40usize, 150usize, 10usize), (23, 50, 4), (9, 7, 10)] {
            // An 8-bit guide and 9·FM-like integer sums up to 9180 (FM up to 1020).
            let g8: Vec<u8> = noise(w, h, 3).iter().map(|v| (v * 255.99) as u8).collect();
            let p9: Vec<u16> = noise(w, h, 4).iter().map(|v| (v * 9180.0) as u16).collect();
            // Some all-zero windows, as behind the focus measure's thresholds.
            let p9: Vec<u16> = p9
                .iter()
                .enumerate()
                .map(|(i, &v)| if (i % w) < w / 3 { 0 } else { v })
                .collect();
            let eps = 1e-3 * 255.0 * 255.0;
            let gf = GuidedFilter::new(w, h, params(r, eps, GuideKind::Gray, 1));
            let mut out = vec![0.0; w * h];
            gf.filter_gray_u8(&g8, &p9, 1.0 / 9.0, &mut out, &mut GfScratch::default());
            let g: Vec<f32> = g8.iter().map(|&v| v as f32).collect();
            let p: Vec<f32> = p9.iter().map(|&v| (v as f64 / 9.0) as f32).collect();
            let q = brute_gray(&g, &p, w, h, r, eps);
            let err = max_abs_error(&out, &q);
            eprintln!("integer gray {w}x{h} r{r}: max abs error {err:.2e}");
            assert!(err < 1e-4, "{w}x{h} r{r}: max abs error {err}");
            // The subsampled variant goes through the float path.
            let fast = GuidedFilter::new(w, h, params(r, eps, GuideKind::Gray, 2));
            let (mut a, mut b) = (vec![0.0; w * h], vec![0.0; w * h]);
            fast.filter_gray_u8(&g8, &p9, 1.0 / 9.0, &mut a, &mut GfScratch::default());
            fast.filter_gray(&g, &p, &mut b, &mut GfScratch::default());
            assert_eq!(a, b);
        }
    }

    #[test]
    fn color_matches_brute_force() {
        let (w, h, r, eps) = (31, 26, 3, 1e-3);
        let g: Vec<Vec<f32>> = (0..3).map(|c| noise(w, h, 10 + c)).collect();
        let p: Vec<f32> = noise(w, h, 20).iter().map(|v| v * 100.0).collect();
        let gf = GuidedFilter::new(w, h, params(r, eps, GuideKind::Color, 1));
        let mut out = vec![0.0; w * h];
        let guide = [g[0].as_slice(), g[1].as_slice(), g[2].as_slice()];
        gf.filter_color(guide, &p, &mut out, &mut GfScratch::default());
        let q = brute_color(guide, &p, w, h, r, eps);
        let err = max_abs_error(&out, &q);
        eprintln!("colour: max abs error {err:.2e}");
        assert!(err < 1e-4, "max abs error {err}");
    }

    #[test]
    fn constant_input_is_returned_unchanged() {
        let (w, h) = (45, 38);
        let g = noise(w, h, 5);
        let gc: Vec<Vec<f32>> = (0..3).map(|c| noise(w, h, 30 + c)).collect();
        let p = vec![37.25f32; w * h];
        for s in [1, 2, 4] {
            let mut out = vec![0.0; w * h];
            let gf = GuidedFilter::new(w, h, params(6, 1e-3, GuideKind::Gray, s));
            gf.filter_gray(&g, &p, &mut out, &mut GfScratch::default());
            assert!(out.iter().all(|v| (v - 37.25).abs() < 1e-4), "gray s={s}");
            let gf = GuidedFilter::new(w, h, params(6, 1e-3, GuideKind::Color, s));
            gf.filter_color(
                [&gc[0], &gc[1], &gc[2]],
                &p,
                &mut out,
                &mut GfScratch::default(),
            );
            assert!(out.iter().all(|v| (v - 37.25).abs() < 1e-3), "colour s={s}");
        }
    }

    #[test]
    fn fast_variant_follows_exact_filter_on_smooth_input() {
        let (w, h) = (64, 48);
        // Smooth guide and input: subsampling loses little.
        let g: Vec<f32> = (0..w * h)
            .map(|i| ((i % w) as f32 / w as f32) * 0.8 + 0.1)
            .collect();
        let p: Vec<f32> = (0..w * h)
            .map(|i| 50.0 + 30.0 * ((i / w) as f32 / h as f32))
            .collect();
        let mut exact = vec![0.0; w * h];
        let mut fast = vec![0.0; w * h];
        GuidedFilter::new(w, h, params(8, 1e-3, GuideKind::Gray, 1)).filter_gray(
            &g,
            &p,
            &mut exact,
            &mut GfScratch::default(),
        );
        GuidedFilter::new(w, h, params(8, 1e-3, GuideKind::Gray, 2)).filter_gray(
            &g,
            &p,
            &mut fast,
            &mut GfScratch::default(),
        );
        let err = exact
            .iter()
            .zip(&fast)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        assert!(
            err < 1.0,
            "fast vs exact max diff {err} (input range 50..80)"
        );
    }

    #[test]
    fn inverse_sym3_is_an_inverse() {
        let m = [2.0, 0.3, -0.2, 1.5, 0.1, 1.2];
        let inv = inverse_sym3(m);
        let full = |s: &[f64; 6]| [[s[0], s[1], s[2]], [s[1], s[3], s[4]], [s[2], s[4], s[5]]];
        let (a, b) = (full(&m), full(&inv));
        for i in 0..3 {
            for j in 0..3 {
                let v: f64 = (0..3).map(|k| a[i][k] * b[k][j]).sum();
                assert!((v - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
    }
}
