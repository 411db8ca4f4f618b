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
//!
//! **Foreground-fattening guard** ([`NearSideGuard`]): focus, like stereo matching, fattens the
//! near side of a depth edge — a near, high-contrast edge's focus response spread by the focus
//! and aggregation windows over the faint background beside it gives those background pixels
//! the near depth, in a band up to the aggregation radius wide, too wide for the colour term
//! alone to undo. As in stereo's handling of occlusions, the pixels on the near side of a depth
//! edge of the input (a pixel farther by more than `jump` frames within `radius`) are the
//! suspects: their weight is multiplied by `weight` in that pass, so that a fattened band takes
//! the depth of the confident, like-coloured pixels beyond it, while a true near surface, whose
//! pixels are alike in colour among themselves and far from the edge, keeps its own.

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
    /// The foreground-fattening guard ([`NearSideGuard`]); `None`: off.
    #[serde(default)]
    pub near_side: Option<NearSideGuard>,
}

/// The near side of a depth edge as a weak vote (module documentation): in each pass, a pixel
/// p with a pixel q within the (2·`radius`+1)² window around it (clipped at the borders) that is
/// farther by more than `jump` frames has its weight multiplied by `weight`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NearSideGuard {
    /// Radius of the window searched for a farther pixel, in pixels; ≥ 1.
    pub radius: usize,
    /// Depth difference that makes a depth edge, in frames; finite and ≥ 0.
    pub jump: f32,
    /// Factor of the near side's weights, in [0, 1].
    pub weight: f32,
}

impl NearSideGuard {
    /// Parses `RADIUS:JUMP:WEIGHT` (e.g. `8:4:0.15`; radius ≥ 1 px, jump ≥ 0 frames, weight in
    /// [0, 1]) or `off` (`None`): the syntax of `lcdepth solve --median-guard` and of the sweep
    /// key `dff.median_guard`.
    pub fn parse(v: &str) -> Result<Option<Self>, String> {
        if v == "off" {
            return Ok(None);
        }
        let bad = || format!("{v}: expected RADIUS:JUMP:WEIGHT (e.g. 8:4:0.15) or off");
        let mut it = v.split(':');
        let (Some(r), Some(j), Some(w), None) = (it.next(), it.next(), it.next(), it.next()) else {
            return Err(bad());
        };
        let g = Self {
            radius: r.trim().parse().map_err(|_| bad())?,
            jump: j.trim().parse().map_err(|_| bad())?,
            weight: w.trim().parse().map_err(|_| bad())?,
        };
        g.check().map_err(|m| format!("{v}: {m}"))?;
        Ok(Some(g))
    }

    /// `Err` with a message if a field is out of its range.
    pub fn check(&self) -> Result<(), String> {
        if self.radius == 0
            || !(self.jump >= 0.0 && self.jump.is_finite())
            || !(0.0..=1.0).contains(&self.weight)
        {
            return Err(format!(
                "radius {} must be ≥ 1, jump {} finite and ≥ 0, weight {} in [0, 1]",
                self.radius, self.jump, self.weight
            ));
        }
        Ok(())
    }
}

/// Which way the frame index runs in depth, for [`NearSideGuard`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Farther {
    /// A larger frame index is farther (focus distance increasing with the index).
    HigherIndex,
    /// A smaller frame index is farther.
    LowerIndex,
}

/// The pixels on the near side of a depth edge of `depth` (frame indices, w × h): those with a
/// pixel farther by more than `g.jump` within the (2·`g.radius`+1)² window. With `farther` =
/// [`Farther::HigherIndex`]: max over the window > d_p + jump (a separable max filter).
pub fn near_side(
    width: usize,
    height: usize,
    depth: &[f32],
    g: &NearSideGuard,
    farther: Farther,
) -> Vec<bool> {
    assert_eq!(depth.len(), width * height);
    let sign = match farther {
        Farther::HigherIndex => 1.0f32,
        Farther::LowerIndex => -1.0,
    };
    let d: Vec<f32> = depth.iter().map(|&v| sign * v).collect();
    let r = g.radius;
    let w = width.max(1);
    // Row maxima, then column maxima of those.
    let mut rows = vec![0.0f32; d.len()];
    rows.par_chunks_mut(w)
        .zip(d.par_chunks(w))
        .for_each(|(out, row)| {
            for (x, o) in out.iter_mut().enumerate() {
                let (x0, x1) = (x.saturating_sub(r), (x + r).min(width - 1));
                *o = row[x0..=x1]
                    .iter()
                    .copied()
                    .fold(f32::NEG_INFINITY, f32::max);
            }
        });
    let mut near = vec![false; d.len()];
    near.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
        let (y0, y1) = (y.saturating_sub(r), (y + r).min(height - 1));
        for (x, o) in out.iter_mut().enumerate() {
            let far = (y0..=y1)
                .map(|yy| rows[yy * width + x])
                .fold(f32::NEG_INFINITY, f32::max);
            *o = far > d[y * width + x] + g.jump;
        }
    });
    near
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
        let m = Self {
            radius: r.trim().parse().map_err(|_| bad())?,
            sigma_dn: s.trim().parse().map_err(|_| bad())?,
            iterations: 1,
            near_side: None,
        };
        m.check().map_err(|e| format!("{v}: {e}"))?;
        Ok(Some(m))
    }

    /// `Err` with a message if a field, or the guard's, is out of its range.
    pub fn check(&self) -> Result<(), String> {
        if self.radius == 0
            || self.iterations == 0
            || !(self.sigma_dn > 0.0 && self.sigma_dn.is_finite())
        {
            return Err(format!(
                "radius {} and iterations {} must be ≥ 1, sigma_dn {} finite and > 0",
                self.radius, self.iterations, self.sigma_dn
            ));
        }
        match &self.near_side {
            Some(g) => g.check().map_err(|e| format!("guard: {e}")),
            None => Ok(()),
        }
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

/// `p.iterations` passes of [`weighted_median`]; with [`MedianParams::near_side`] and a known
/// direction `farther` (`None`: a stack without focus distances, the guard is off), each pass
/// first scales the confidences of the input's near side ([`near_side`]).
pub fn filter(
    width: usize,
    height: usize,
    depth: &[f32],
    guide: &[f32],
    confidence: &[f32],
    p: &MedianParams,
    farther: Option<Farther>,
) -> Vec<f32> {
    let mut d = depth.to_vec();
    for _ in 0..p.iterations {
        d = match p.near_side.zip(farther) {
            None => weighted_median(width, height, &d, guide, confidence, p.radius, p.sigma_dn),
            Some((g, dir)) => {
                let near = near_side(width, height, &d, &g, dir);
                let c: Vec<f32> = confidence
                    .iter()
                    .zip(&near)
                    .map(|(&c, &n)| if n { c * g.weight } else { c })
                    .collect();
                weighted_median(width, height, &d, guide, &c, p.radius, p.sigma_dn)
            }
        };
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
                near_side: None,
            },
            Some(Farther::HigherIndex),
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
    fn near_side_is_the_brute_force_window_test_in_either_direction() {
        let (w, h) = (23, 17);
        let mut s = 11u64;
        let depth: Vec<f32> = (0..w * h).map(|_| (lcg(&mut s) * 12.0).floor()).collect();
        for (radius, jump) in [(1, 0.0), (3, 4.0), (8, 2.5)] {
            let g = NearSideGuard {
                radius,
                jump,
                weight: 0.1,
            };
            for (dir, sign) in [(Farther::HigherIndex, 1.0f32), (Farther::LowerIndex, -1.0)] {
                let got = near_side(w, h, &depth, &g, dir);
                for y in 0..h {
                    for x in 0..w {
                        let p = sign * depth[y * w + x];
                        let mut want = false;
                        for yy in y.saturating_sub(radius)..=(y + radius).min(h - 1) {
                            for xx in x.saturating_sub(radius)..=(x + radius).min(w - 1) {
                                want |= sign * depth[yy * w + xx] > p + jump;
                            }
                        }
                        assert_eq!(got[y * w + x], want, "({x}, {y}), r {radius}, {dir:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_guard_returns_a_fattened_band_to_the_far_side_and_keeps_the_near_surface() {
        // A near card (colour 200, x < 20) on a far background (colour 40); focus has fattened
        // the card over the background by 6 px (x = 20..25 at the card's depth).
        let (w, h) = (48, 14);
        let guide: Vec<f32> = (0..w * h)
            .map(|i| if i % w < 20 { 200.0 } else { 40.0 })
            .collect();
        let (near, far) = (5.0f32, 30.0f32);
        let depth: Vec<f32> = (0..w * h)
            .map(|i| if i % w < 26 { near } else { far })
            .collect();
        let conf = vec![0.8f32; w * h];
        let mut p = MedianParams {
            radius: 10,
            sigma_dn: 10.0,
            iterations: 1,
            near_side: None,
        };
        // Without the guard the band's like-coloured pixels outvote the far side next to the
        // card (at x = 20 six band pixels of the window against five far ones).
        let plain = filter(w, h, &depth, &guide, &conf, &p, Some(Farther::HigherIndex));
        assert!((0..h).all(|y| plain[y * w + 20] == near));
        p.near_side = Some(NearSideGuard {
            radius: 8,
            jump: 4.0,
            weight: 0.15,
        });
        let want = |x: usize| if x < 20 { near } else { far };
        let guarded = filter(w, h, &depth, &guide, &conf, &p, Some(Farther::HigherIndex));
        for y in 0..h {
            for x in 0..w {
                assert_eq!(guarded[y * w + x], want(x), "({x}, {y})");
            }
        }
        // The same with the frame index running the other way.
        let flipped: Vec<f32> = depth.iter().map(|&d| 40.0 - d).collect();
        let back = filter(w, h, &flipped, &guide, &conf, &p, Some(Farther::LowerIndex));
        for y in 0..h {
            for x in 0..w {
                assert_eq!(back[y * w + x], 40.0 - want(x), "flipped ({x}, {y})");
            }
        }
        // Without a known direction (no focus distances) the guard is off.
        assert_eq!(filter(w, h, &depth, &guide, &conf, &p, None), plain);
    }

    #[test]
    fn guard_syntax() {
        assert_eq!(NearSideGuard::parse("off"), Ok(None));
        assert_eq!(
            NearSideGuard::parse("8:4:0.15"),
            Ok(Some(NearSideGuard {
                radius: 8,
                jump: 4.0,
                weight: 0.15
            }))
        );
        for bad in [
            "8:4",
            "0:4:0.1",
            "8:-1:0.1",
            "8:4:1.5",
            "8:4:0.1:2",
            "a:4:0.1",
        ] {
            assert!(NearSideGuard::parse(bad).is_err(), "{bad}");
        }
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
