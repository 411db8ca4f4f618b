//! The noise-aware solver against independent truth: the noise estimate against the σ of the
//! noise added to synthesised frames, noise-aware MLAP against the known depth of a
//! low-contrast stack, and the confidence of a textureless region.

use lcdepth_dff::noise::{NoiseParams, estimate_sigma};
use lcdepth_dff::synth::{BlurModel, render_stack, texture};
use lcdepth_dff::{DffParams, FocusCalibration, Frame, MemoryStack, solve};

const MODEL: BlurModel = BlurModel {
    sigma_px_per_dpt: 1.1,
    sigma0_px: 0.3,
};

/// Standard normal samples from a fixed SplitMix64 stream (Box–Muller), independent of the
/// solver's own noise patch.
fn gaussian(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed;
    let mut unit = || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        (((z ^ (z >> 31)) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let (a, b) = (unit(), unit());
            (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
        })
        .collect()
}

/// `frame` + N(0, σ²), rounded to 8 bits.
fn add_noise(frame: &[u8], sigma: f64, seed: u64) -> Vec<u8> {
    frame
        .iter()
        .zip(gaussian(frame.len(), seed))
        .map(|(&v, n)| (v as f64 + sigma * n).round().clamp(0.0, 255.0) as u8)
        .collect()
}

/// Contrast of the low-contrast texture (of the synthetic texture's).
const CONTRAST: f32 = 0.1;

fn focus_distances(k: usize) -> Vec<f64> {
    (0..k).map(|i| 1.0 / (10.0 - 0.7 * i as f64)).collect()
}

#[test]
fn the_noise_estimate_finds_the_added_sigma() {
    let (w, h) = (96, 80);
    let tex = texture(w, h, 5);
    let depth = vec![1.0 / 9.0; w * h];
    // A frame focused 3 dpt away from the plane: defocused, as most frames of a sweep.
    let frame = &render_stack(&tex, w, h, &depth, &[1.0 / 6.0], MODEL)[0];
    for sigma in [1.5, 3.0, 6.0] {
        let noisy = add_noise(frame, sigma, 11);
        let g: Vec<f32> = noisy.iter().map(|&v| v as f32).collect();
        let est = estimate_sigma(&g, w, h) as f64;
        // Quantisation adds 1/12 to the variance.
        let truth = (sigma * sigma + 1.0 / 12.0).sqrt();
        assert!(
            (est / truth - 1.0).abs() < 0.12,
            "σ {sigma}: estimated {est}"
        );
    }
    // A flat, noise-free frame gives the quantisation floor.
    let flat = vec![100.0f32; w * h];
    assert!((estimate_sigma(&flat, w, h) - (1.0f32 / 12.0).sqrt()).abs() < 1e-6);
}

/// A stack of a low-contrast texture (`contrast` times the synthetic texture's) at known
/// depths, with noise of σ; the left quarter is flat gray (no texture at all).
fn low_contrast_stack(
    w: usize,
    h: usize,
    sigma: f64,
    contrast: f32,
) -> (MemoryStack, Vec<f64>, Vec<f64>) {
    let k = 10;
    let focus = focus_distances(k);
    let tex: Vec<f32> = texture(w, h, 9)
        .iter()
        .enumerate()
        .map(|(i, v)| {
            if i % w < w / 4 {
                128.0
            } else {
                128.0 + (v - 128.0) * contrast
            }
        })
        .collect();
    // Depth: a ramp over the frames' range, left to right.
    let depth: Vec<f64> = (0..w * h)
        .map(|i| {
            let t = 1.0 + 7.0 * (i % w) as f64 / (w - 1) as f64;
            1.0 / (10.0 - 0.7 * t)
        })
        .collect();
    let frames = render_stack(&tex, w, h, &depth, &focus, MODEL)
        .iter()
        .enumerate()
        .map(|(j, f)| Frame::from_gray_u8(w, h, &add_noise(f, sigma, 100 + j as u64)))
        .collect();
    (MemoryStack { frames }, depth, focus)
}

#[test]
fn noise_aware_mlap_finds_low_contrast_texture_that_t1_20_misses() {
    let (w, h) = (96, 48);
    let (stack, depth, focus) = low_contrast_stack(w, h, 1.0, CONTRAST);
    let cal = FocusCalibration::new(focus.clone(), "test").unwrap();
    let mut paper = DffParams::paper();
    paper.refine = None;
    let aware = DffParams {
        noise: Some(NoiseParams::default()),
        ..paper.clone()
    };
    let within = |p: &DffParams| {
        let r = solve(&stack, &cal, p, &mut |_| {}).unwrap();
        let (mut ok, mut n) = (0, 0);
        for y in 12..h - 12 {
            for x in w / 4 + 12..w - 12 {
                let v = 1.0 / depth[y * w + x];
                let t = (10.0 - v) / 0.7;
                n += 1;
                ok += ((r.label_aggregated[y * w + x] as f64 - t).abs() <= 1.0) as usize;
            }
        }
        (ok as f64 / n as f64, r)
    };
    let (fixed, _) = within(&paper);
    let (noise_aware, r) = within(&aware);
    let est = r.noise.expect("noise estimate");
    assert!(
        (est.sigma as f64 / (1.0f64 + 1.0 / 12.0).sqrt() - 1.0).abs() < 0.2,
        "{est:?}"
    );
    assert!(noise_aware > 0.9, "noise-aware MLAP: {noise_aware}");
    assert!(
        fixed < 0.5,
        "T1 = 20 should miss the low-contrast texture: {fixed}"
    );
}

#[test]
fn a_textureless_region_gets_low_confidence() {
    let (w, h) = (96, 48);
    let (stack, _, focus) = low_contrast_stack(w, h, 2.0, 0.2);
    let cal = FocusCalibration::new(focus, "test").unwrap();
    let mut p = DffParams::paper();
    p.measure = lcdepth_dff::FocusMeasure::Glva { window_radius: 1 };
    p.refine = None;
    p.noise = Some(NoiseParams::default());
    let r = solve(&stack, &cal, &p, &mut |_| {}).unwrap();
    let mean = |x0: usize, x1: usize| {
        let mut s = 0.0;
        for y in 12..h - 12 {
            for x in x0..x1 {
                s += r.confidence.as_deref().expect("confidence")[y * w + x] as f64;
            }
        }
        s / ((h - 24) * (x1 - x0)) as f64
    };
    let flat = mean(2, w / 4 - 12);
    let textured = mean(w / 4 + 12, w - 12);
    assert!(flat < 0.1, "flat region: confidence {flat}");
    assert!(textured > 0.3, "textured region: confidence {textured}");
}

#[test]
fn a_peak_at_the_end_of_the_sweep_gets_the_end_peak_confidence() {
    // Left half: a plane inside the sweep (between frames 4 and 5); right half: a plane at
    // 2 dpt, beyond the last frame's 3.7 dpt, whose focus curve only rises towards frame 9.
    let (w, h, k) = (64, 32, 10);
    let focus = focus_distances(k);
    let depth: Vec<f64> = (0..w * h)
        .map(|i| if i % w < w / 2 { 1.0 / 6.85 } else { 0.5 })
        .collect();
    let frames = render_stack(&texture(w, h, 4), w, h, &depth, &focus, MODEL)
        .iter()
        .enumerate()
        .map(|(j, f)| Frame::from_gray_u8(w, h, &add_noise(f, 1.0, 300 + j as u64)))
        .collect();
    let stack = MemoryStack { frames };
    let cal = FocusCalibration::new(focus, "test").unwrap();
    let run = |end: f32| {
        let mut p = DffParams::refined();
        p.refine = None;
        // A small aggregation window, so that the two halves do not mix.
        if let Some(g) = p.aggregation.as_mut() {
            g.radius = 2;
        }
        p.noise = Some(NoiseParams {
            end_peak_confidence: end,
            ..NoiseParams::default()
        });
        solve(&stack, &cal, &p, &mut |_| {}).unwrap()
    };
    let (kept, dropped) = (run(1.0), run(0.0));
    let (kc, dc) = (
        kept.confidence.as_deref().expect("confidence"),
        dropped.confidence.as_deref().expect("confidence"),
    );
    let (mut n_end, mut n_in) = (0, 0);
    for y in 4..h - 4 {
        for x in (4..w / 2 - 8).chain(w / 2 + 8..w - 4) {
            let i = y * w + x;
            assert_eq!(kept.label_aggregated[i], dropped.label_aggregated[i]);
            if kept.label_aggregated[i] as usize == k - 1 {
                n_end += 1;
                assert!(kc[i] > 0.0, "pixel {x},{y}: {}", kc[i]);
                assert_eq!(dc[i], 0.0, "pixel {x},{y}");
            } else if x < w / 2 {
                n_in += 1;
                assert_eq!(kc[i], dc[i], "pixel {x},{y}");
            }
        }
    }
    let half = (h - 8) * (w / 2 - 12);
    assert!(
        n_end > half * 9 / 10,
        "{n_end} of {half} right-half pixels peak at frame 9"
    );
    assert!(
        n_in > half * 9 / 10,
        "{n_in} of {half} left-half pixels peak inside"
    );
}
