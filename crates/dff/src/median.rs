//! Joint weighted median filter of the depth (frame index), guided by the all-in-focus image and
//! weighted by the confidence.
//!
//! Every pixel p takes the weighted median of the depths d_q in the (2r+1)² window around it
//! (clipped at the borders), with weights
//!
//! ```text
//! w_pq = exp(−(I_p − I_q)² / (2σ²)) · (c_q + c₀)
//! ```
//!
//! I the gray all-in-focus image (8-bit units), σ the colour scale in the same units, c the
//! per-pixel confidence in [0, 1] and c₀ = [`CONFIDENCE_FLOOR`] (so that where no pixel of a
//! window has any confidence the median is still one of colour). The weighted median is the
//! value minimising Σ_q w_pq |d − d_q|: the smallest d_q whose cumulative weight, in ascending
//! order of d, reaches half the window's total.
//!
//! This is the post-processing of a label map common in stereo matching (e.g. Ma, He, Wei, Sun
//! & Wu, "Constant time weighted median filtering for stereo matching and beyond", ICCV 2013):
//! a depth edge that a focus window has displaced from the intensity edge it belongs to — a near
//! card's outline spread over the faint background next to it — moves back onto that edge,
//! because the background pixels beside it take the depths of the colour-similar, confident
//! background pixels around them. Unlike a mean it never invents an in-between depth at an edge.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// c₀: added to every confidence in the weights.
pub const CONFIDENCE_FLOOR: f32 = 1e-3;

/// Parameters of the joint weighted median filter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MedianParams {
    /// Window radius r (side 2r+1), in pixels; ≥ 1.
    pub radius: usize,
    /// Colour scale σ of the guide, in 8-bit units; > 0.
    pub sigma_dn: f64,
    /// Passes of the filter (each on the previous pass's output); ≥ 1.
    pub iterations: usize,
}

impl MedianParams {
    /// Parses `RADIUS:SIGMA` (e.g. `4:10`; radius ≥ 1, σ in 8-bit units, finite and > 0; one
    /// pass) or `off` (`None`): the syntax of `lcdepth solve --median` and of the sweep key
    /// `dff.median`.
    pub fn parse(v: &str) -> Result<Option<Self>, String> {
        if v == "off" {
            return Ok(None);
        }
        let bad = || format!("{v}: expected RADIUS:SIGMA (e.g. 4:10) or off");
        let (r, s) = v.split_once(':').ok_or_else(bad)?;
        let radius: usize = r.trim().parse().map_err(|_| bad())?;
        let sigma_dn: f64 = s.trim().parse().map_err(|_| bad())?;
        if radius == 0 || !(sigma_dn > 0.0 && sigma_dn.is_finite()) {
            return Err(format!(
                "{v}: the radius must be ≥ 1 and sigma a finite number > 0"
            ));
        }
        Ok(Some(Self {
            radius,
            sigma_dn,
            iterations: 1,
        }))
    }
}

/// Steps per 8-bit unit of the colour term's table: exp(−ΔI²/(2σ²)) is looked up at the
/// nearest multiple of 1/16 DN of |ΔI| (off by at most 0.02/σ of its peak, relative).
const TABLE_STEPS_PER_DN: f32 = 16.0;

/// One pass of the joint weighted median filter of `depth` (w × h) guided by `guide` (8-bit
/// units) with the weights' confidences `confidence` (see the module documentation).
pub fn weighted_median(
    width: usize,
    height: usize,
    depth: &[f32],
    guide: &[f32],
    confidence: &[f32],
    radius: usize,
    sigma_dn: f64,
) -> Vec<f32> {
    let n = width * height;
    assert!(depth.len() == n && guide.len() == n && confidence.len() == n);
    // The colour term up to 6σ (beyond, below 2e-8: 0).
    let steps = (6.0 * sigma_dn * TABLE_STEPS_PER_DN as f64).ceil() as usize + 1;
    let table: Vec<f32> = (0..steps)
        .map(|i| {
            let d = i as f64 / TABLE_STEPS_PER_DN as f64;
            (-d * d / (2.0 * sigma_dn * sigma_dn)).exp() as f32
        })
        .collect();
    let colour = |d: f32| {
        let i = (d.abs() * TABLE_STEPS_PER_DN + 0.5) as usize;
        table.get(i).copied().unwrap_or(0.0)
    };
    let mut out = vec![0.0f32; n];
    out.par_chunks_mut(width.max(1)).enumerate().for_each_init(
        Vec::new,
        |pairs: &mut Vec<(f32, f32)>, (y, row)| {
            let (y0, y1) = (y.saturating_sub(radius), (y + radius).min(height - 1));
            for (x, o) in row.iter_mut().enumerate() {
                let (x0, x1) = (x.saturating_sub(radius), (x + radius).min(width - 1));
                let (gp, dp) = (guide[y * width + x], depth[y * width + x]);
                pairs.clear();
                // The total weight, and the weights below and up to the pixel's own depth: where
                // its own depth is the median (most pixels of a smooth surface) no selection is
                // needed.
                let (mut total, mut lt, mut le) = (0.0f32, 0.0f32, 0.0f32);
                for yy in y0..=y1 {
                    for i in yy * width + x0..=yy * width + x1 {
                        let w = colour(guide[i] - gp) * (confidence[i] + CONFIDENCE_FLOOR);
                        let d = depth[i];
                        total += w;
                        lt += if d < dp { w } else { 0.0 };
                        le += if d <= dp { w } else { 0.0 };
                        pairs.push((d, w));
                    }
                }
                let half = 0.5 * total;
                *o = if lt < half && le >= half {
                    dp
                } else {
                    select_weighted_median(pairs, half)
                };
            }
        },
    );
    out
}

/// The smallest value v of `pairs` (value, weight ≥ 0) whose weight summed over all values
/// ≤ v reaches `half`: a weighted quickselect with three-way partitions (expected O(n)).
fn select_weighted_median(pairs: &mut [(f32, f32)], half: f32) -> f32 {
    let (mut lo, mut hi) = (0, pairs.len());
    // Weight already known to lie below pairs[lo..hi].
    let mut below = 0.0f32;
    while hi - lo > 16 {
        let s = &mut pairs[lo..hi];
        let m = s.len() / 2;
        let (a, b, c) = (s[0].0, s[m].0, s[s.len() - 1].0);
        let pivot = a.max(b.min(c)).min(a.min(b).max(c));
        // [0, lt): < pivot, [lt, gt): == pivot, [gt, len): > pivot.
        let (mut lt, mut i, mut gt) = (0, 0, s.len());
        let (mut w_lt, mut w_eq) = (0.0f32, 0.0f32);
        while i < gt {
            let v = s[i].0;
            if v < pivot {
                w_lt += s[i].1;
                s.swap(i, lt);
                lt += 1;
                i += 1;
            } else if v > pivot {
                gt -= 1;
                s.swap(i, gt);
            } else {
                w_eq += s[i].1;
                i += 1;
            }
        }
        if below + w_lt >= half && lt > 0 {
            hi = lo + lt;
        } else if below + w_lt + w_eq >= half {
            return pivot;
        } else {
            below += w_lt + w_eq;
            lo += gt;
            if lo == hi {
                return pivot;
            }
        }
    }
    let s = &mut pairs[lo..hi];
    s.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    for &(v, w) in s.iter() {
        below += w;
        if below >= half {
            return v;
        }
    }
    s.last().map_or(f32::NAN, |p| p.0)
}

/// `p.iterations` passes of [`weighted_median`].
pub fn filter(
    width: usize,
    height: usize,
    depth: &[f32],
    guide: &[f32],
    confidence: &[f32],
    p: &MedianParams,
) -> Vec<f32> {
    let mut d = depth.to_vec();
    for _ in 0..p.iterations {
        d = weighted_median(width, height, &d, guide, confidence, p.radius, p.sigma_dn);
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> f32 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 40) as f32 / (1u64 << 24) as f32
    }

    #[test]
    fn each_output_minimises_the_weighted_l1_cost_over_the_window() {
        let (w, h, r, sigma) = (11, 9, 2, 12.0);
        let mut s = 5u64;
        let depth: Vec<f32> = (0..w * h)
            .map(|_| (lcg(&mut s) * 40.0).floor() / 2.0)
            .collect();
        let guide: Vec<f32> = (0..w * h).map(|_| lcg(&mut s) * 60.0 + 100.0).collect();
        let conf: Vec<f32> = (0..w * h)
            .map(|_| if lcg(&mut s) < 0.2 { 0.0 } else { lcg(&mut s) })
            .collect();
        let out = weighted_median(w, h, &depth, &guide, &conf, r, sigma);
        // Σ_q w_pq |d − d_q| at pixel (x, y), by its definition.
        let l1_cost = |x: usize, y: usize, d: f64| {
            let mut cost = 0.0;
            for yy in y.saturating_sub(r)..=(y + r).min(h - 1) {
                for xx in x.saturating_sub(r)..=(x + r).min(w - 1) {
                    let q = yy * w + xx;
                    let dg = (guide[q] - guide[y * w + x]) as f64;
                    let wt = (-dg * dg / (2.0 * sigma * sigma)).exp()
                        * (conf[q] + CONFIDENCE_FLOOR) as f64;
                    cost += wt * (d - depth[q] as f64).abs();
                }
            }
            cost
        };
        for y in 0..h {
            for x in 0..w {
                let got = l1_cost(x, y, out[y * w + x] as f64);
                // Every depth of the window is a candidate; the weighted median is one of them.
                for yy in y.saturating_sub(r)..=(y + r).min(h - 1) {
                    for xx in x.saturating_sub(r)..=(x + r).min(w - 1) {
                        let c = depth[yy * w + xx] as f64;
                        let other = l1_cost(x, y, c);
                        assert!(
                            got <= other * (1.0 + 1e-5) + 1e-9,
                            "({x}, {y}): {got} > {other} at {c}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn a_displaced_depth_edge_moves_onto_the_intensity_edge() {
        // Intensity edge at x = 20; the depth edge displaced to x = 22 (a fattened near side at
        // x < 22), with the displaced band's confidence as high as the rest.
        let (w, h) = (40, 12);
        let guide: Vec<f32> = (0..w * h)
            .map(|i| if i % w < 20 { 60.0 } else { 150.0 })
            .collect();
        let depth: Vec<f32> = (0..w * h)
            .map(|i| if i % w < 22 { 5.0 } else { 30.0 })
            .collect();
        let conf = vec![0.8f32; w * h];
        let out = filter(
            w,
            h,
            &depth,
            &guide,
            &conf,
            &MedianParams {
                radius: 5,
                sigma_dn: 10.0,
                iterations: 1,
            },
        );
        for y in 0..h {
            for x in 0..w {
                let want = if x < 20 { 5.0 } else { 30.0 };
                assert_eq!(out[y * w + x], want, "({x}, {y})");
            }
        }
        // Without a colour difference the median keeps the majority: the edge stays put.
        let flat = vec![100.0f32; w * h];
        let kept = weighted_median(w, h, &depth, &flat, &conf, 1, 10.0);
        assert_eq!(kept, depth);
    }

    #[test]
    fn confidence_decides_between_equal_colours() {
        // Two depths in one flat-coloured window: the confident one wins wherever it outweighs.
        let (w, h) = (9, 9);
        let depth: Vec<f32> = (0..w * h)
            .map(|i| if (i / w + i % w) % 2 == 0 { 1.0 } else { 7.0 })
            .collect();
        let conf: Vec<f32> = depth
            .iter()
            .map(|&d| if d == 7.0 { 1.0 } else { 0.0 })
            .collect();
        let guide = vec![128.0f32; w * h];
        let out = weighted_median(w, h, &depth, &guide, &conf, 2, 10.0);
        assert!(out.iter().all(|&d| d == 7.0));
    }
}
