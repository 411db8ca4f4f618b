//! Synthetic focal stacks with an analytic, depth-dependent Gaussian blur, for tests and
//! benchmarks (independent of any renderer).
//!
//! Model (a test fixture, not the camera's physics): a pixel whose scene depth is z, seen in a
//! frame focused at z_f, is the texture blurred by a Gaussian of standard deviation
//! `σ = sqrt(σ0² + (k·|1/z_f − 1/z|)²)` pixels, with k in pixels per dioptre of defocus.

use rayon::prelude::*;

/// The blur model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlurModel {
    /// k: blur σ (px) per dioptre of defocus.
    pub sigma_px_per_dpt: f64,
    /// σ0: blur (px) in focus.
    pub sigma0_px: f64,
}

impl BlurModel {
    /// σ (px) for a frame focused at `focus_m` and a pixel at depth `depth_m`.
    pub fn sigma_px(&self, focus_m: f64, depth_m: f64) -> f64 {
        let d = self.sigma_px_per_dpt * (1.0 / focus_m - 1.0 / depth_m);
        (self.sigma0_px * self.sigma0_px + d * d).sqrt()
    }
}

fn hash(x: i64, y: i64, seed: u64) -> f32 {
    let mut h = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ seed.wrapping_mul(0x1656_67B1_9E37_79F9);
    h ^= h >> 31;
    h = h.wrapping_mul(0xD6E8_FEB8_6659_FD93);
    h ^= h >> 32;
    (h >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
}

fn value_noise(x: usize, y: usize, period: f32, seed: u64) -> f32 {
    let (u, v) = (x as f32 / period, y as f32 / period);
    let (x0, y0) = (u.floor() as i64, v.floor() as i64);
    let (tx, ty) = (u - x0 as f32, v - y0 as f32);
    let (sx, sy) = (tx * tx * (3.0 - 2.0 * tx), ty * ty * (3.0 - 2.0 * ty));
    let a = hash(x0, y0, seed) * (1.0 - sx) + hash(x0 + 1, y0, seed) * sx;
    let b = hash(x0, y0 + 1, seed) * (1.0 - sx) + hash(x0 + 1, y0 + 1, seed) * sx;
    a * (1.0 - sy) + b * sy
}

/// A deterministic multi-scale noise texture in 8-bit units (mean 128), whose sharp modified
/// Laplacian lies mostly inside the paper's [20, 230] band.
pub fn texture(width: usize, height: usize, seed: u64) -> Vec<f32> {
    (0..width * height)
        .into_par_iter()
        .map(|i| {
            let (x, y) = (i % width, i / width);
            let v = 128.0
                + 22.0 * hash(x as i64, y as i64, seed)
                + 35.0 * value_noise(x, y, 3.0, seed + 1)
                + 30.0 * value_noise(x, y, 9.0, seed + 2);
            v.clamp(0.0, 255.0)
        })
        .collect()
}

/// Renders frame by frame with a per-pixel Gaussian (gathered over a clipped, renormalised
/// window of radius ⌈3σ⌉). Cost O(N σ²): for small test images.
pub fn render_stack(
    tex: &[f32],
    width: usize,
    height: usize,
    depth_m: &[f64],
    focus_m: &[f64],
    model: BlurModel,
) -> Vec<Vec<u8>> {
    assert_eq!(tex.len(), width * height);
    assert_eq!(depth_m.len(), width * height);
    focus_m
        .iter()
        .map(|&zf| {
            (0..width * height)
                .into_par_iter()
                .map(|i| {
                    let (x, y) = ((i % width) as isize, (i / width) as isize);
                    let s = model.sigma_px(zf, depth_m[i]);
                    let r = (3.0 * s).ceil() as isize;
                    let inv = -0.5 / (s * s);
                    let (mut acc, mut wsum) = (0.0f64, 0.0f64);
                    for v in -r..=r {
                        let yy = y + v;
                        if yy < 0 || yy >= height as isize {
                            continue;
                        }
                        for u in -r..=r {
                            let xx = x + u;
                            if xx < 0 || xx >= width as isize {
                                continue;
                            }
                            let wgt = (((u * u + v * v) as f64) * inv).exp();
                            acc += wgt * tex[yy as usize * width + xx as usize] as f64;
                            wsum += wgt;
                        }
                    }
                    (acc / wsum).round().clamp(0.0, 255.0) as u8
                })
                .collect()
        })
        .collect()
}

fn blur_1d(
    src: &[f32],
    dst: &mut [f32],
    n: usize,
    stride: usize,
    count: usize,
    lstride: usize,
    k: &[f32],
) {
    let r = (k.len() / 2) as isize;
    for l in 0..count {
        for i in 0..n as isize {
            let mut s = 0.0f32;
            for (j, &kw) in k.iter().enumerate() {
                let ii = (i + j as isize - r).clamp(0, n as isize - 1) as usize;
                s += kw * src[l * lstride + ii * stride];
            }
            dst[l * lstride + i as usize * stride] = s;
        }
    }
}

/// Renders a scene of layers at discrete depths (`layer[i]` indexes `layer_depth_m`), blurring
/// the whole texture separably once per (frame, layer) with replicated borders, then picking each
/// pixel from its layer. Frames are rendered in parallel. σ is capped at `max_sigma_px` (the
/// focus curve is flat that far from focus anyway), which bounds the kernel size. For
/// benchmark-sized stacks.
#[allow(clippy::too_many_arguments)]
pub fn render_layered(
    tex: &[f32],
    width: usize,
    height: usize,
    layer: &[u16],
    layer_depth_m: &[f64],
    focus_m: &[f64],
    model: BlurModel,
    max_sigma_px: f64,
) -> Vec<Vec<u8>> {
    assert_eq!(layer.len(), width * height);
    focus_m
        .par_iter()
        .map(|&zf| {
            let mut out = vec![0u8; width * height];
            let mut tmp = vec![0.0f32; width * height];
            let mut blurred = vec![0.0f32; width * height];
            for (li, &zl) in layer_depth_m.iter().enumerate() {
                if !layer.contains(&(li as u16)) {
                    continue;
                }
                let s = model.sigma_px(zf, zl).min(max_sigma_px);
                let r = (3.0 * s).ceil() as i32;
                let mut k: Vec<f32> = (-r..=r)
                    .map(|u| (-(u * u) as f64 / (2.0 * s * s)).exp() as f32)
                    .collect();
                let ks: f32 = k.iter().sum();
                k.iter_mut().for_each(|v| *v /= ks);
                blur_1d(tex, &mut tmp, width, 1, height, width, &k);
                blur_1d(&tmp, &mut blurred, height, width, width, 1, &k);
                for (i, o) in out.iter_mut().enumerate() {
                    if layer[i] as usize == li {
                        *o = blurred[i].round().clamp(0.0, 255.0) as u8;
                    }
                }
            }
            out
        })
        .collect()
}
