//! Spatial-consistency refinement after Tseng & Wang, "Shape-from-focus depth reconstruction
//! with a spatial consistency model", IEEE TCSVT 24(12):2063–2076 (2014).
//!
//! **This is a reconstruction from the paper's abstract**, not its equations (which are not
//! available to us): "within a local region, the depth of each pixel can be roughly predicted by
//! an affine transformation of the image features at that pixel", in a MAP framework. Eliminating
//! the per-window affine models (a_k, b_k) of a ridge-regularised least-squares prior gives
//! Levin et al.'s matting Laplacian L of the all-in-focus image, so the MAP estimate is
//!
//! ```text
//! argmin_d  Σ_x c_x (d_x − d0_x)²  +  λ dᵀ L d      ⇔      (C + λ L) d = C d0
//! ```
//!
//! with d0 the depth (frame index) from WTA or sub-frame interpolation and c the per-pixel
//! confidence. The system is solved matrix-free by Jacobi-preconditioned conjugate gradients; one
//! product `L p = N ⊙ (p − GF(f, p; r, ε/N))` costs one guided filter (He, Sun & Tang, "Fast
//! matting using large kernel matting Laplacian matrices", CVPR 2010), O(N) for any radius.

use crate::boxfilter::BoxFilter;
use crate::guided::{GuideKind, inverse_sym3, regularised_cov3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Parameters of the refinement.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RefineParams {
    /// Weight λ of the spatial-consistency prior (confidences are in [0, 1]).
    pub lambda: f64,
    /// Window radius of the local affine model.
    pub radius: usize,
    /// Ridge regulariser ε of the affine model (Levin scale, features in [0, 1]).
    pub eps: f64,
    /// Gray or colour features (colour needs an RGB all-in-focus image).
    pub guide: GuideKind,
    /// Stop when ‖residual‖ / ‖C d0‖ falls below this.
    pub tolerance: f64,
    /// Iteration limit.
    pub max_iterations: usize,
}

impl Default for RefineParams {
    /// λ = 0.05, r = 1, ε = 1e-5, gray features, tolerance 1e-4, ≤ 400 iterations: our choices
    /// (the paper states none); r = 1 and ε = 1e-5 are Levin et al.'s matting defaults.
    fn default() -> Self {
        Self {
            lambda: 0.05,
            radius: 1,
            eps: 1e-5,
            guide: GuideKind::Gray,
            tolerance: 1e-4,
            max_iterations: 400,
        }
    }
}

/// What the solver did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RefineStats {
    /// Conjugate-gradient iterations.
    pub iterations: usize,
    /// Final ‖residual‖ / ‖C d0‖.
    pub relative_residual: f64,
    /// Whether the tolerance was reached.
    pub converged: bool,
}

/// Feature image of the prior, intensities in [0, 1].
#[derive(Debug, Clone, Copy)]
pub enum Features<'a> {
    /// One plane.
    Gray(&'a [f32]),
    /// Three planes R, G, B.
    Color([&'a [f32]; 3]),
}

/// Levin's matting Laplacian of a feature image, applied matrix-free.
#[derive(Debug)]
pub struct MattingLaplacian<'a> {
    features: Features<'a>,
    bf: BoxFilter,
    count: Vec<f32>,
    /// Window means of the features (1 or 3 planes).
    mean: Vec<Vec<f32>>,
    /// Per window: 1/(var + ε/N) (gray), or the 6 entries of (Σ + ε/N·U)⁻¹ (colour).
    inv: Vec<Vec<f32>>,
}

impl<'a> MattingLaplacian<'a> {
    /// Precomputes the window statistics of `features` (`width`×`height`).
    pub fn new(
        width: usize,
        height: usize,
        radius: usize,
        eps: f64,
        features: Features<'a>,
    ) -> Self {
        let bf = BoxFilter::new(width, height, radius);
        let len = width * height;
        let count = bf.count_plane();
        let (mean, inv) = match features {
            Features::Gray(f) => {
                let (mut m, mut v) = (vec![0.0; len], vec![0.0; len]);
                bf.run(
                    [f],
                    |x| [x[0] as f64, (x[0] as f64).powi(2)],
                    [&mut m, &mut v],
                    |_, s, n| [s[0] as f32, (1.0 / (s[1] - s[0] * s[0] + eps / n)) as f32],
                );
                (vec![m], vec![v])
            }
            Features::Color(f) => {
                let mut planes: Vec<Vec<f32>> = (0..9).map(|_| vec![0.0; len]).collect();
                {
                    let outs: [&mut [f32]; 9] = planes
                        .get_disjoint_mut([0, 1, 2, 3, 4, 5, 6, 7, 8])
                        .expect("nine planes")
                        .map(|p| p.as_mut_slice());
                    bf.run(
                        f,
                        |x| {
                            let (r, g, b) = (x[0] as f64, x[1] as f64, x[2] as f64);
                            [r, g, b, r * r, r * g, r * b, g * g, g * b, b * b]
                        },
                        outs,
                        |_, s, n| {
                            let e = eps / n;
                            let sig = regularised_cov3(
                                [s[0], s[1], s[2]],
                                [s[3], s[4], s[5], s[6], s[7], s[8]],
                                e,
                            );
                            let i = inverse_sym3(sig);
                            [
                                s[0] as f32,
                                s[1] as f32,
                                s[2] as f32,
                                i[0] as f32,
                                i[1] as f32,
                                i[2] as f32,
                                i[3] as f32,
                                i[4] as f32,
                                i[5] as f32,
                            ]
                        },
                    );
                }
                let inv = planes.split_off(3);
                (planes, inv)
            }
        };
        Self {
            features,
            bf,
            count,
            mean,
            inv,
        }
    }

    /// `out = L p`. `a` holds 2 (gray) or 4 (colour) scratch planes.
    pub fn apply(&self, p: &[f32], out: &mut [f32], a: &mut Vec<Vec<f32>>) {
        let len = p.len();
        let count = &self.count;
        match self.features {
            Features::Gray(f) => {
                a.resize_with(2, Vec::new);
                for x in a.iter_mut() {
                    x.resize(len, 0.0);
                }
                let (mean, inv) = (&self.mean[0], &self.inv[0]);
                let [a0, b0] = a.get_disjoint_mut([0, 1]).expect("two planes");
                self.bf.run(
                    [p, f],
                    |v| [v[0] as f64, v[0] as f64 * v[1] as f64],
                    [a0.as_mut_slice(), b0.as_mut_slice()],
                    |i, m, _| {
                        let mu = mean[i] as f64;
                        let ak = (m[1] - mu * m[0]) * inv[i] as f64;
                        [ak as f32, (m[0] - ak * mu) as f32]
                    },
                );
                self.bf.run(
                    [a0.as_slice(), b0.as_slice()],
                    |v| [v[0] as f64, v[1] as f64],
                    [out],
                    |i, m, n| {
                        let q = m[0] * f[i] as f64 + m[1];
                        [(n * (p[i] as f64 - q)) as f32]
                    },
                );
                let _ = count;
            }
            Features::Color(f) => {
                a.resize_with(4, Vec::new);
                for x in a.iter_mut() {
                    x.resize(len, 0.0);
                }
                let mean = &self.mean;
                let inv = &self.inv;
                let [a0, a1, a2, b0] = a.get_disjoint_mut([0, 1, 2, 3]).expect("four planes");
                self.bf.run(
                    [p, f[0], f[1], f[2]],
                    |v| {
                        let p = v[0] as f64;
                        [p, v[1] as f64 * p, v[2] as f64 * p, v[3] as f64 * p]
                    },
                    [
                        a0.as_mut_slice(),
                        a1.as_mut_slice(),
                        a2.as_mut_slice(),
                        b0.as_mut_slice(),
                    ],
                    |i, m, _| {
                        let mu = [mean[0][i] as f64, mean[1][i] as f64, mean[2][i] as f64];
                        let cov = [
                            m[1] - mu[0] * m[0],
                            m[2] - mu[1] * m[0],
                            m[3] - mu[2] * m[0],
                        ];
                        let s: [f64; 6] = std::array::from_fn(|j| inv[j][i] as f64);
                        let ak = [
                            s[0] * cov[0] + s[1] * cov[1] + s[2] * cov[2],
                            s[1] * cov[0] + s[3] * cov[1] + s[4] * cov[2],
                            s[2] * cov[0] + s[4] * cov[1] + s[5] * cov[2],
                        ];
                        let bk = m[0] - ak[0] * mu[0] - ak[1] * mu[1] - ak[2] * mu[2];
                        [ak[0] as f32, ak[1] as f32, ak[2] as f32, bk as f32]
                    },
                );
                self.bf.run(
                    [a0.as_slice(), a1.as_slice(), a2.as_slice(), b0.as_slice()],
                    |v| [v[0] as f64, v[1] as f64, v[2] as f64, v[3] as f64],
                    [out],
                    |i, m, n| {
                        let q = m[0] * f[0][i] as f64
                            + m[1] * f[1][i] as f64
                            + m[2] * f[2][i] as f64
                            + m[3];
                        [(n * (p[i] as f64 - q)) as f32]
                    },
                );
            }
        }
    }

    /// The diagonal of L (for the Jacobi preconditioner).
    pub fn diagonal(&self) -> Vec<f32> {
        let len = self.count.len();
        let mut d = vec![0.0f32; len];
        match self.features {
            Features::Gray(f) => {
                self.bf.run(
                    [
                        self.count.as_slice(),
                        self.inv[0].as_slice(),
                        self.mean[0].as_slice(),
                    ],
                    |v| {
                        let (n, iv, mu) = (v[0] as f64, v[1] as f64, v[2] as f64);
                        [1.0 / n, iv / n, iv * mu / n, iv * mu * mu / n]
                    },
                    [&mut d],
                    |i, m, n| {
                        let fi = f[i] as f64;
                        let s = m.map(|x| x * n);
                        [(n - s[0] - (fi * fi * s[1] - 2.0 * fi * s[2] + s[3])) as f32]
                    },
                );
            }
            Features::Color(f) => {
                let ins: [&[f32]; 10] = [
                    &self.count,
                    &self.mean[0],
                    &self.mean[1],
                    &self.mean[2],
                    &self.inv[0],
                    &self.inv[1],
                    &self.inv[2],
                    &self.inv[3],
                    &self.inv[4],
                    &self.inv[5],
                ];
                self.bf.run(
                    ins,
                    |v| {
                        let n = v[0] as f64;
                        let mu = [v[1] as f64, v[2] as f64, v[3] as f64];
                        let s: [f64; 6] = std::array::from_fn(|j| v[4 + j] as f64);
                        let smu = [
                            s[0] * mu[0] + s[1] * mu[1] + s[2] * mu[2],
                            s[1] * mu[0] + s[3] * mu[1] + s[4] * mu[2],
                            s[2] * mu[0] + s[4] * mu[1] + s[5] * mu[2],
                        ];
                        let q = mu[0] * smu[0] + mu[1] * smu[1] + mu[2] * smu[2];
                        [
                            1.0 / n,
                            s[0] / n,
                            s[1] / n,
                            s[2] / n,
                            s[3] / n,
                            s[4] / n,
                            s[5] / n,
                            smu[0] / n,
                            smu[1] / n,
                            smu[2] / n,
                            q / n,
                        ]
                    },
                    [&mut d],
                    |i, m, n| {
                        let s = m.map(|x| x * n);
                        let fi = [f[0][i] as f64, f[1][i] as f64, f[2][i] as f64];
                        let quad = s[1] * fi[0] * fi[0]
                            + 2.0 * s[2] * fi[0] * fi[1]
                            + 2.0 * s[3] * fi[0] * fi[2]
                            + s[4] * fi[1] * fi[1]
                            + 2.0 * s[5] * fi[1] * fi[2]
                            + s[6] * fi[2] * fi[2];
                        let lin = fi[0] * s[7] + fi[1] * s[8] + fi[2] * s[9];
                        [(n - s[0] - (quad - 2.0 * lin + s[10])) as f32]
                    },
                );
            }
        }
        d
    }
}

const DOT_CHUNK: usize = 8192;

/// Dot product with a fixed chunking (deterministic for any thread count).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let parts: Vec<f64> = a
        .par_chunks(DOT_CHUNK)
        .zip(b.par_chunks(DOT_CHUNK))
        .map(|(x, y)| x.iter().zip(y).map(|(u, v)| u * v).sum::<f64>())
        .collect();
    parts.iter().sum()
}

/// Solves `(C + λL) d = C d0` for the refined frame-index map. `progress(iteration)` is called
/// after each iteration. Pixels with zero confidence take their value from the prior alone.
pub fn refine(
    width: usize,
    height: usize,
    features: Features<'_>,
    d0: &[f32],
    confidence: &[f32],
    params: &RefineParams,
    progress: &mut dyn FnMut(usize),
) -> (Vec<f32>, RefineStats) {
    let len = width * height;
    assert!(d0.len() == len && confidence.len() == len);
    let lap = MattingLaplacian::new(width, height, params.radius, params.eps, features);
    let lambda = params.lambda;
    let c: Vec<f64> = confidence.iter().map(|&v| v.max(0.0) as f64).collect();
    let b: Vec<f64> = c.iter().zip(d0).map(|(c, d)| c * *d as f64).collect();
    let bnorm = dot(&b, &b).sqrt();
    if bnorm == 0.0 {
        return (
            d0.to_vec(),
            RefineStats {
                iterations: 0,
                relative_residual: 0.0,
                converged: true,
            },
        );
    }
    let diag = lap.diagonal();
    let minv: Vec<f64> = c
        .iter()
        .zip(&diag)
        .map(|(c, l)| 1.0 / (c + lambda * (*l as f64).max(0.0)).max(1e-12))
        .collect();
    let mut scratch = Vec::new();
    let mut pf = vec![0.0f32; len];
    let mut lp = vec![0.0f32; len];
    let mut apply = |p: &[f64], out: &mut [f64], pf: &mut Vec<f32>, lp: &mut Vec<f32>| {
        pf.par_iter_mut()
            .zip(p.par_iter())
            .for_each(|(o, v)| *o = *v as f32);
        lap.apply(pf, lp, &mut scratch);
        out.par_iter_mut()
            .zip(p.par_iter().zip(lp.par_iter().zip(c.par_iter())))
            .for_each(|(o, (p, (l, c)))| *o = c * p + lambda * *l as f64);
    };
    let mut x: Vec<f64> = d0.iter().map(|&v| v as f64).collect();
    let mut ax = vec![0.0f64; len];
    apply(&x, &mut ax, &mut pf, &mut lp);
    let mut r: Vec<f64> = b.iter().zip(&ax).map(|(b, a)| b - a).collect();
    let mut z: Vec<f64> = r.iter().zip(&minv).map(|(r, m)| r * m).collect();
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let mut ap = vec![0.0f64; len];
    let mut rel = dot(&r, &r).sqrt() / bnorm;
    let mut it = 0;
    while rel > params.tolerance && it < params.max_iterations {
        apply(&p, &mut ap, &mut pf, &mut lp);
        let pap = dot(&p, &ap);
        if pap <= 0.0 || !pap.is_finite() {
            break;
        }
        let alpha = rz / pap;
        x.par_iter_mut()
            .zip(p.par_iter())
            .for_each(|(x, p)| *x += alpha * p);
        r.par_iter_mut()
            .zip(ap.par_iter())
            .for_each(|(r, a)| *r -= alpha * a);
        it += 1;
        rel = dot(&r, &r).sqrt() / bnorm;
        progress(it);
        if rel <= params.tolerance {
            break;
        }
        z.par_iter_mut()
            .zip(r.par_iter().zip(minv.par_iter()))
            .for_each(|(z, (r, m))| *z = r * m);
        let rz_new = dot(&r, &z);
        let beta = rz_new / rz;
        rz = rz_new;
        p.par_iter_mut()
            .zip(z.par_iter())
            .for_each(|(p, z)| *p = z + beta * *p);
    }
    let out = x.iter().map(|&v| v as f32).collect();
    (
        out,
        RefineStats {
            iterations: it,
            relative_residual: rel,
            converged: rel <= params.tolerance,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise(n: usize, seed: u64) -> Vec<f32> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 33) as f64 / (1u64 << 31) as f64) as f32
            })
            .collect()
    }

    /// Dense matting Laplacian from Levin et al.'s formula (clipped windows, ε/|w_k| regulariser).
    fn dense_laplacian(f: &[Vec<f32>], w: usize, h: usize, r: usize, eps: f64) -> Vec<Vec<f64>> {
        let nc = f.len();
        let n = w * h;
        let mut l = vec![vec![0.0f64; n]; n];
        for ky in 0..h {
            for kx in 0..w {
                let mut ids = Vec::new();
                for y in ky.saturating_sub(r)..=(ky + r).min(h - 1) {
                    for x in kx.saturating_sub(r)..=(kx + r).min(w - 1) {
                        ids.push(y * w + x);
                    }
                }
                let m = ids.len() as f64;
                let mu: Vec<f64> = (0..nc)
                    .map(|c| ids.iter().map(|&i| f[c][i] as f64).sum::<f64>() / m)
                    .collect();
                let mut s = vec![vec![0.0f64; nc]; nc];
                for &i in &ids {
                    for a in 0..nc {
                        for b in 0..nc {
                            s[a][b] += (f[a][i] as f64 - mu[a]) * (f[b][i] as f64 - mu[b]) / m;
                        }
                    }
                }
                for (a, row) in s.iter_mut().enumerate() {
                    row[a] += eps / m;
                }
                let inv: Vec<Vec<f64>> = if nc == 1 {
                    vec![vec![1.0 / s[0][0]]]
                } else {
                    let v = inverse_sym3([s[0][0], s[0][1], s[0][2], s[1][1], s[1][2], s[2][2]]);
                    vec![
                        vec![v[0], v[1], v[2]],
                        vec![v[1], v[3], v[4]],
                        vec![v[2], v[4], v[5]],
                    ]
                };
                for &i in &ids {
                    for &j in &ids {
                        let mut q = 0.0;
                        for a in 0..nc {
                            for b in 0..nc {
                                q +=
                                    (f[a][i] as f64 - mu[a]) * inv[a][b] * (f[b][j] as f64 - mu[b]);
                            }
                        }
                        l[i][j] += if i == j { 1.0 } else { 0.0 } - (1.0 + q) / m;
                    }
                }
            }
        }
        l
    }

    fn check(nc: usize) {
        let (w, h, r, eps) = (9, 7, 1, 1e-3);
        let f: Vec<Vec<f32>> = (0..nc).map(|c| noise(w * h, 3 + c as u64)).collect();
        let dense = dense_laplacian(&f, w, h, r, eps);
        let feats = if nc == 1 {
            Features::Gray(&f[0])
        } else {
            Features::Color([&f[0], &f[1], &f[2]])
        };
        let lap = MattingLaplacian::new(w, h, r, eps, feats);
        let p: Vec<f32> = noise(w * h, 99).iter().map(|v| 10.0 * v).collect();
        let mut out = vec![0.0; w * h];
        lap.apply(&p, &mut out, &mut Vec::new());
        for i in 0..w * h {
            let e: f64 = (0..w * h).map(|j| dense[i][j] * p[j] as f64).sum();
            assert!(
                (out[i] as f64 - e).abs() < 2e-3 * (1.0 + e.abs()),
                "L·p at {i}: {} vs {e}",
                out[i]
            );
        }
        let diag = lap.diagonal();
        for i in 0..w * h {
            assert!(
                (diag[i] as f64 - dense[i][i]).abs() < 1e-3 * (1.0 + dense[i][i]),
                "diag {i}: {} vs {}",
                diag[i],
                dense[i][i]
            );
        }
    }

    #[test]
    fn operator_and_diagonal_match_dense_gray_laplacian() {
        check(1);
    }

    #[test]
    fn operator_and_diagonal_match_dense_color_laplacian() {
        check(3);
    }

    #[test]
    fn laplacian_annihilates_constants() {
        let (w, h) = (20, 15);
        let f = noise(w * h, 7);
        let lap = MattingLaplacian::new(w, h, 2, 1e-5, Features::Gray(&f));
        let mut out = vec![0.0; w * h];
        lap.apply(&vec![4.0; w * h], &mut out, &mut Vec::new());
        assert!(
            out.iter().all(|v| v.abs() < 1e-3),
            "{:?}",
            out.iter().fold(0.0f32, |a, v| a.max(v.abs()))
        );
    }

    #[test]
    fn fills_an_unconfident_hole_from_its_surroundings() {
        // Constant features, depth 3 with confidence 1 outside a hole, garbage inside.
        let (w, h) = (40, 40);
        let f = vec![0.5f32; w * h];
        let mut d0 = vec![3.0f32; w * h];
        let mut c = vec![1.0f32; w * h];
        for y in 12..28 {
            for x in 12..28 {
                d0[y * w + x] = 17.0;
                c[y * w + x] = 0.0;
            }
        }
        let params = RefineParams {
            tolerance: 1e-6,
            max_iterations: 2000,
            ..RefineParams::default()
        };
        let (d, stats) = refine(w, h, Features::Gray(&f), &d0, &c, &params, &mut |_| {});
        assert!(stats.converged, "{stats:?}");
        assert!(
            d.iter().all(|v| (v - 3.0).abs() < 1e-2),
            "max dev {}",
            d.iter().fold(0.0f32, |a, v| a.max((v - 3.0).abs()))
        );
    }
}
