//! End-to-end checks of the solver on stacks synthesised here from a texture and a known depth
//! map with an analytic depth-dependent blur (no renderer involved).

mod common;
use common::FloatOnly;
use lcdepth_dff::synth::{BlurModel, render_stack, texture};
use lcdepth_dff::{
    DepthResult, DffParams, FocusCalibration, Frame, FrameSource, MemoryStack, RefineParams, solve,
};

const MODEL: BlurModel = BlurModel {
    sigma_px_per_dpt: 1.1,
    sigma0_px: 0.3,
};

/// Focus distances with deliberately uneven vergence steps (0.55–0.95 dpt).
fn focus_distances() -> Vec<f64> {
    let mut v = 10.0f64;
    let mut out = Vec::new();
    for i in 0..12 {
        out.push(1.0 / v);
        v -= 0.55 + 0.4 * ((i * 7 % 5) as f64 / 4.0);
    }
    out
}

fn stack(w: usize, h: usize, tex: &[f32], depth: &[f64], focus: &[f64]) -> MemoryStack {
    let frames = render_stack(tex, w, h, depth, focus, MODEL)
        .iter()
        .map(|f| Frame::from_gray_u8(w, h, f))
        .collect();
    MemoryStack { frames }
}

fn run(s: &MemoryStack, focus: &[f64], params: &DffParams) -> DepthResult {
    let cal = FocusCalibration::new(focus.to_vec(), "test").expect("valid focus distances");
    solve(s, &cal, params, &mut |_| {}).expect("solve")
}

/// True fractional frame index of depth z: linear in vergence between neighbouring frames.
fn true_index(focus: &[f64], z: f64) -> f64 {
    let v = 1.0 / z;
    for i in 0..focus.len() - 1 {
        let (a, b) = (1.0 / focus[i], 1.0 / focus[i + 1]);
        if (v - a) * (v - b) <= 0.0 {
            return i as f64 + (v - a) / (b - a);
        }
    }
    panic!("depth outside the sweep");
}

/// Four quadrants, each a plane at the given depth; returns the depth map and a mask of pixels
/// at least `margin` from a quadrant boundary.
fn quadrants(w: usize, h: usize, z: [f64; 4], margin: usize) -> (Vec<f64>, Vec<bool>) {
    let mut d = vec![0.0; w * h];
    let mut m = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            let q = (x >= w / 2) as usize + 2 * (y >= h / 2) as usize;
            d[y * w + x] = z[q];
            let dx = (x as isize - w as isize / 2)
                .unsigned_abs()
                .min((x as isize - w as isize / 2 + 1).unsigned_abs());
            let dy = (y as isize - h as isize / 2)
                .unsigned_abs()
                .min((y as isize - h as isize / 2 + 1).unsigned_abs());
            m[y * w + x] = dx >= margin && dy >= margin;
        }
    }
    (d, m)
}

#[test]
fn wta_recovers_the_true_frame_index_on_textured_regions() {
    let (w, h) = (64, 64);
    let focus = focus_distances();
    let labels = [2usize, 5, 7, 10];
    let (depth, mask) = quadrants(w, h, labels.map(|i| focus[i]), 8);
    let tex = texture(w, h, 11);
    let s = stack(w, h, &tex, &depth, &focus);
    let mut p = DffParams::paper();
    p.refine = None;
    p.aggregation.as_mut().expect("paper aggregates").radius = 4;
    let r = run(&s, &focus, &p);
    let (mut n, mut ok0, mut okc) = (0, 0, 0);
    for i in 0..w * h {
        if !mask[i] {
            continue;
        }
        let q = (i % w >= w / 2) as usize + 2 * (i / w >= h / 2) as usize;
        n += 1;
        ok0 += (r.label_initial.as_deref().expect("D")[i] as usize == labels[q]) as usize;
        okc += (r.label_aggregated[i] as usize == labels[q]) as usize;
        if r.label_aggregated[i] as usize == labels[q] {
            assert_eq!(r.depth_m[i] as f64, focus[labels[q]] as f32 as f64);
        }
    }
    let (f0, fc) = (ok0 as f64 / n as f64, okc as f64 / n as f64);
    eprintln!("exact labels: D {:.4}, D_c {:.4} of {n}", f0, fc);
    assert!(f0 > 0.97, "initial WTA exact on {f0}");
    assert_eq!(
        okc, n,
        "aggregated WTA must be exact on every textured interior pixel ({fc})"
    );
}

#[test]
fn gaussian_interpolation_recovers_continuous_depth_within_a_fifth_of_a_frame() {
    let (w, h) = (64, 64);
    let focus = focus_distances();
    // Depths between frames, at fractional indices 2.3, 4.5, 6.75, 8.15 (uneven spacing).
    let ts = [2.3, 4.5, 6.75, 8.15];
    let z = ts.map(|t: f64| {
        let i = t.floor() as usize;
        let f = t - i as f64;
        1.0 / ((1.0 - f) / focus[i] + f / focus[i + 1])
    });
    let (depth, mask) = quadrants(w, h, z, 10);
    let tex = texture(w, h, 5);
    let s = stack(w, h, &tex, &depth, &focus);
    // The paper's measure with sub-frame interpolation (the interpolation is under test, not
    // the refined preset's measure and windows).
    let mut p = DffParams {
        subframe: true,
        ..DffParams::paper()
    };
    p.refine = None;
    p.aggregation.as_mut().expect("aggregates").radius = 4;
    let r = run(&s, &focus, &p);
    let sub = r.index_subframe.as_ref().expect("sub-frame index");
    let mut errs = Vec::new();
    let mut errs_wta = Vec::new();
    for i in 0..w * h {
        if mask[i] {
            let t = true_index(&focus, depth[i]);
            errs.push((sub[i] as f64 - t).abs());
            errs_wta.push((r.label_aggregated[i] as f64 - t).abs());
        }
    }
    let mean = errs.iter().sum::<f64>() / errs.len() as f64;
    let mean_wta = errs_wta.iter().sum::<f64>() / errs.len() as f64;
    errs.sort_by(f64::total_cmp);
    let p95 = errs[errs.len() * 95 / 100];
    eprintln!(
        "sub-frame |error|: mean {mean:.3}, p95 {p95:.3}, max {:.3} frames; WTA mean {mean_wta:.3}",
        errs.last().unwrap_or(&0.0)
    );
    assert!(p95 < 0.2, "95% of pixels within 0.2 frames: p95 = {p95}");
    assert!(
        *errs.last().unwrap_or(&0.0) < 0.25,
        "every pixel within 0.25 frames"
    );
    assert!(mean < 0.5 * mean_wta, "interpolation must beat integer WTA");
    // Depth in metres follows from the index through the calibration.
    for i in (0..w * h).step_by(97) {
        let t = sub[i] as f64;
        let j = (t.floor() as usize).min(focus.len() - 2);
        let f = t - j as f64;
        let zt = 1.0 / ((1.0 - f) / focus[j] + f / focus[j + 1]);
        assert!((r.depth_m[i] as f64 - zt).abs() < 1e-5 * zt);
    }
}

#[test]
fn integer_and_float_paths_agree_on_8_bit_frames() {
    let (w, h) = (96, 80);
    let focus = focus_distances();
    let (depth, _) = quadrants(w, h, [focus[1], focus[4], focus[6], focus[9]], 0);
    let tex = texture(w, h, 5);
    let s = stack(w, h, &tex, &depth, &focus);
    let mut buf = Vec::new();
    assert!(
        s.load_gray_u8_into(0, &mut buf).expect("memory").is_some(),
        "8-bit frames have an 8-bit form"
    );
    let mut p = DffParams::paper();
    p.refine = None;
    let cal = FocusCalibration::new(focus.clone(), "test").expect("valid focus distances");
    let int = run(&s, &focus, &p);
    let flt = solve(&FloatOnly(s.clone()), &cal, &p, &mut |_| {}).expect("solve");
    // FM and the AIF samples are the same numbers on both paths.
    assert_eq!(int.label_initial, flt.label_initial);
    // FM_c differs by rounding only: D_c may flip only where two frames tie to rounding.
    let flips = int
        .label_aggregated
        .iter()
        .zip(&flt.label_aggregated)
        .filter(|(a, b)| a != b)
        .count();
    eprintln!("D_c differs on {flips} of {} pixels", w * h);
    assert!(flips * 1000 <= w * h, "{flips} label changes");
    let same_label_aif = int
        .aif
        .data
        .iter()
        .zip(&flt.aif.data)
        .zip(int.label_aggregated.iter().zip(&flt.label_aggregated))
        .filter(|(_, (a, b))| a == b)
        .all(|((x, y), _)| x == y);
    assert!(same_label_aif, "same winner, same AIF sample");
}

#[test]
fn parallel_and_serial_give_identical_bits() {
    let (w, h) = (48, 40);
    let focus = focus_distances();
    let (depth, _) = quadrants(w, h, [focus[1], focus[4], focus[6], focus[9]], 0);
    let tex = texture(w, h, 3);
    let s = stack(w, h, &tex, &depth, &focus);
    let p = DffParams::refined();
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .expect("pool")
    };
    let a = pool(1).install(|| run(&s, &focus, &p));
    let b = pool(3).install(|| run(&s, &focus, &p));
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(a.label_initial, b.label_initial);
    assert_eq!(a.label_aggregated, b.label_aggregated);
    assert_eq!(bits(&a.depth_index), bits(&b.depth_index));
    assert_eq!(bits(&a.depth_m), bits(&b.depth_m));
    assert_eq!(
        bits(a.confidence.as_deref().expect("confidence")),
        bits(b.confidence.as_deref().expect("confidence"))
    );
    assert_eq!(bits(&a.aif.data), bits(&b.aif.data));
    assert_eq!(
        a.refine.map(|s| s.iterations),
        b.refine.map(|s| s.iterations)
    );
    assert!(a.refine.expect("refined").iterations > 0);
}

#[test]
fn refinement_reduces_error_where_texture_is_missing() {
    let (w, h) = (112, 112);
    let focus = focus_distances();
    // Two planes (left/right halves) with untextured discs of radius 22 px inside each.
    let zl = focus[3];
    let zr = focus[8];
    let mut depth = vec![0.0; w * h];
    let mut tex = texture(w, h, 21);
    let mut flat = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            depth[i] = if x < w / 2 { zl } else { zr };
            for (cx, cy) in [(28.0, 56.0), (84.0, 56.0)] {
                let (dx, dy) = (x as f64 - cx, y as f64 - cy);
                if dx * dx + dy * dy < 22.0 * 22.0 {
                    tex[i] = 128.0;
                    flat[i] = true;
                }
            }
        }
    }
    let s = stack(w, h, &tex, &depth, &focus);
    let mut p = DffParams::paper();
    p.refine = None;
    p.aggregation.as_mut().expect("aggregates").radius = 5;
    let before = run(&s, &focus, &p);
    p.refine = Some(RefineParams::default());
    let after = run(&s, &focus, &p);
    let truth: Vec<f64> = depth.iter().map(|&z| true_index(&focus, z)).collect();
    let rms = |d: &[f32], sel: &dyn Fn(usize) -> bool| {
        let (mut s, mut n) = (0.0, 0);
        for i in 0..w * h {
            if sel(i) {
                s += (d[i] as f64 - truth[i]).powi(2);
                n += 1;
            }
        }
        (s / n as f64).sqrt()
    };
    let all = |_: usize| true;
    let in_flat = |i: usize| flat[i];
    let (b_all, a_all) = (
        rms(&before.depth_index, &all),
        rms(&after.depth_index, &all),
    );
    let (b_flat, a_flat) = (
        rms(&before.depth_index, &in_flat),
        rms(&after.depth_index, &in_flat),
    );
    eprintln!(
        "RMS error (frames): whole image {b_all:.3} → {a_all:.3}; untextured discs {b_flat:.3} → {a_flat:.3}; {:?}",
        after.refine
    );
    assert!(
        b_flat > 1.0,
        "the untextured discs must defeat plain DFF for this test to mean anything"
    );
    assert!(
        a_flat < 0.5 * b_flat,
        "refinement must at least halve the error inside the untextured discs"
    );
    assert!(
        a_all < b_all,
        "refinement must reduce the whole-image error"
    );
}

#[test]
fn decoding_into_a_reused_frame_gives_the_same_frame_as_a_fresh_decode() {
    use lcdepth_dff::input::{load_frame, load_frame_into};
    let dir = lcdepth_tests::scratch_dir("dff-load-into");
    use lcdepth_io::raster::{PixelLayout, PngCompression, Raster, write_png};
    let (w, h) = (13usize, 7usize);
    let v = |i: usize| ((i * 37 + 11) % 256) as u8;
    let gray = Raster {
        width: w,
        height: h,
        layout: PixelLayout::Gray,
        data: (0..w * h).map(v).collect(),
    };
    let rgb = Raster {
        layout: PixelLayout::Rgb,
        data: (0..3 * w * h).map(v).collect(),
        ..gray.clone()
    };
    let gray16 = Raster {
        width: w,
        height: h,
        layout: PixelLayout::Gray,
        data: (0..w * h).map(|i| i as u16 * 499).collect(),
    };
    let files = [dir.join("g.png"), dir.join("c.png"), dir.join("g16.png")];
    let png = PngCompression::Default;
    write_png(&files[0], (&gray).into(), png).expect("write gray");
    write_png(&files[1], (&rgb).into(), png).expect("write rgb");
    write_png(&files[2], (&gray16).into(), png).expect("write gray16");
    // One frame reused across files of different layouts, starting from stale contents.
    let mut frame = load_frame(&files[1]).expect("decode");
    frame.data.iter_mut().for_each(|x| *x = -1.0);
    for f in files.iter().chain(files.iter().rev()) {
        load_frame_into(f, &mut frame).expect("decode into");
        assert_eq!(frame, load_frame(f).expect("decode"), "{}", f.display());
    }
    assert_eq!(frame.data[1], v(1) as f32);
    load_frame_into(&files[2], &mut frame).expect("decode into");
    assert!((frame.data[1] - 499.0 * 255.0 / 65535.0).abs() < 1e-4);
    std::fs::remove_dir_all(&dir).ok();
}

/// With inner windows FM_c is `(1 − w₁ − w₂)·GF_r(FM) + w₁·GF_ρ₁(FM) + w₂·GF_ρ₂(FM)`: the
/// solver's aggregated labels are the winners of that mixture, built here frame by frame from
/// the public measure and filter, wherever the mixture's best frame leads the runner-up by more
/// than rounding.
#[test]
fn inner_windows_aggregate_with_the_mixture_of_the_filters() {
    use lcdepth_dff::focus::{FocusMeasure, FocusScratch};
    use lcdepth_dff::guided::{GfScratch, GuidedFilter, GuidedFilterParams};
    let (w, h) = (48, 40);
    let tex = texture(w, h, 7);
    let (depth, _) = quadrants(w, h, [0.13, 0.2, 0.3, 0.45], 0);
    let focus = focus_distances();
    let s = stack(w, h, &tex, &depth, &focus);
    let (r, rho, wt, rho2, wt2, eps) = (6, 2, 0.3, 4, 0.15, 1e-2);
    let agg = GuidedFilterParams {
        radius: r,
        eps,
        ..GuidedFilterParams::paper()
    };
    let measure = FocusMeasure::Glva { window_radius: 2 };
    let p = DffParams {
        measure,
        aggregation: Some(agg),
        inner_windows: vec![
            lcdepth_dff::InnerWindow {
                radius: rho,
                weight: wt,
            },
            lcdepth_dff::InnerWindow {
                radius: rho2,
                weight: wt2,
            },
        ],
        refine: None,
        subframe: false,
        noise: None,
        median: None,
    };
    let got = run(&s, &focus, &p);
    // The solver's filters take guides in 8-bit units with ε·255².
    let filter = |radius| {
        GuidedFilter::new(
            w,
            h,
            GuidedFilterParams {
                radius,
                eps: eps * 255.0 * 255.0,
                ..agg
            },
        )
    };
    let (outer, inner, inner2) = (filter(r), filter(rho), filter(rho2));
    let (mut fs, mut gs) = (FocusScratch::default(), GfScratch::default());
    let mut curves = vec![Vec::new(); w * h];
    for f in &s.frames {
        let mut fm = vec![0.0f32; w * h];
        measure.compute(&f.data, w, h, &mut fm, &mut fs);
        let mut a = [
            vec![0.0f32; w * h],
            vec![0.0f32; w * h],
            vec![0.0f32; w * h],
        ];
        outer.filter_gray_f32(&f.data, &fm, &mut a[0], &mut gs);
        inner.filter_gray_f32(&f.data, &fm, &mut a[1], &mut gs);
        inner2.filter_gray_f32(&f.data, &fm, &mut a[2], &mut gs);
        for (i, c) in curves.iter_mut().enumerate() {
            let [o, b, b2] = [a[0][i], a[1][i], a[2][i]].map(f64::from);
            c.push((1.0 - wt - wt2) * o + wt * b + wt2 * b2);
        }
    }
    let (mut checked, mut wrong) = (0, 0);
    for (i, c) in curves.iter().enumerate() {
        let mut order: Vec<usize> = (0..c.len()).collect();
        order.sort_by(|&x, &y| c[y].total_cmp(&c[x]));
        if c[order[0]] - c[order[1]] > 1e-4 * c[order[0]].abs() {
            checked += 1;
            wrong += (got.label_aggregated[i] as usize != order[0]) as usize;
        }
    }
    assert!(
        checked > w * h * 9 / 10,
        "{checked} of {} px checked",
        w * h
    );
    assert_eq!(
        wrong, 0,
        "{wrong} of {checked} labels differ from the mixture's winner"
    );
    // Weight 0 is the outer filter alone; a bad inner window, or weights summing to more
    // than 1, are refused.
    let alone = DffParams {
        inner_windows: Vec::new(),
        ..p.clone()
    };
    let zero = DffParams {
        inner_windows: vec![lcdepth_dff::InnerWindow {
            radius: rho,
            weight: 0.0,
        }],
        ..p.clone()
    };
    assert_eq!(
        run(&s, &focus, &zero).label_aggregated,
        run(&s, &focus, &alone).label_aggregated
    );
    let cal = FocusCalibration::new(focus.clone(), "test").expect("valid focus distances");
    for (radius, weight) in [(0, 0.3), (2, 1.5), (2, f64::NAN), (2, 0.9)] {
        let bad = DffParams {
            inner_windows: vec![
                lcdepth_dff::InnerWindow { radius, weight },
                lcdepth_dff::InnerWindow {
                    radius: 3,
                    weight: 0.2,
                },
            ],
            ..p.clone()
        };
        assert!(
            solve(&s, &cal, &bad, &mut |_| {}).is_err(),
            "{radius} {weight}"
        );
    }
}

/// A near, high-contrast plane beside a far, faint one: box aggregation spreads the near
/// plane's focus response over the far plane next to the boundary; the inner window narrows
/// that band (against the true depth).
#[test]
fn inner_window_narrows_the_halo_of_a_strong_neighbour() {
    let (w, h) = (96, 48);
    let base = texture(w, h, 11);
    let (z_near, z_far) = (0.13, 0.4);
    let near = |x: usize| x < w / 2;
    let tex: Vec<f32> = base
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let c = if near(i % w) { 1.0 } else { 0.3 };
            (128.0 + c * (v - 128.0)).clamp(0.0, 255.0)
        })
        .collect();
    let depth: Vec<f64> = (0..w * h)
        .map(|i| if near(i % w) { z_near } else { z_far })
        .collect();
    let focus = focus_distances();
    let s = stack(w, h, &tex, &depth, &focus);
    let truth = true_index(&focus, z_far);
    let box_like = DffParams {
        measure: lcdepth_dff::FocusMeasure::Glva { window_radius: 2 },
        aggregation: Some(lcdepth_dff::GuidedFilterParams {
            radius: 14,
            eps: 0.1,
            ..lcdepth_dff::GuidedFilterParams::paper()
        }),
        inner_windows: Vec::new(),
        refine: None,
        subframe: false,
        noise: None,
        median: None,
    };
    let centred = DffParams {
        inner_windows: vec![lcdepth_dff::InnerWindow {
            radius: 3,
            weight: 0.3,
        }],
        ..box_like.clone()
    };
    // Far-plane pixels 4–23 px from the boundary, away from the top and bottom borders. (The
    // halo is wider than the window: in this blur model a far pixel's defocus gathers the near
    // plane's texture too.)
    let band_right = |p: &DffParams| {
        let r = run(&s, &focus, p);
        let mut ok = 0;
        for y in 8..h - 8 {
            for x in w / 2 + 4..w / 2 + 24 {
                ok += ((r.label_aggregated[y * w + x] as f64 - truth).abs() <= 1.0) as usize;
            }
        }
        ok
    };
    let (a, b) = (band_right(&box_like), band_right(&centred));
    assert!(
        b >= a + 40,
        "band pixels within one frame: box {a}, with the inner window {b}"
    );
}

/// The median filter runs last: the solver's depth with it is the filter of its depth without
/// it, guided by the AIF's luma and weighted by the confidence, with the guard's direction from
/// the focus distances; depth in metres follows it.
#[test]
fn the_median_filter_applies_to_the_refined_depth() {
    use lcdepth_dff::median::{Farther, MedianParams, NearSideGuard, filter};
    let (w, h) = (40, 32);
    let tex = texture(w, h, 5);
    let (depth, _) = quadrants(w, h, [0.12, 0.19, 0.27, 0.4], 0);
    let focus = focus_distances();
    let s = stack(w, h, &tex, &depth, &focus);
    let mp = MedianParams {
        radius: 2,
        sigma_dn: 8.0,
        iterations: 2,
        near_side: Some(NearSideGuard {
            radius: 3,
            jump: 2.0,
            weight: 0.2,
        }),
    };
    let farther = if focus[focus.len() - 1] > focus[0] {
        Farther::HigherIndex
    } else {
        Farther::LowerIndex
    };
    let with = DffParams {
        median: Some(mp),
        ..DffParams::refined()
    };
    let without = DffParams {
        median: None,
        ..DffParams::refined()
    };
    let (a, b) = (run(&s, &focus, &with), run(&s, &focus, &without));
    let mut luma = Vec::new();
    b.aif.gray_into(&mut luma);
    let want = filter(
        w,
        h,
        &b.depth_index,
        &luma,
        b.confidence.as_deref().expect("confidence"),
        &mp,
        Some(farther),
    );
    assert_eq!(a.depth_index, want);
    let unguarded = MedianParams {
        near_side: None,
        ..mp
    };
    let conf = b.confidence.as_deref().expect("confidence");
    let plain = filter(w, h, &b.depth_index, &luma, conf, &unguarded, None);
    assert_ne!(want, plain, "the guard changed nothing");
    assert_ne!(a.depth_index, b.depth_index, "the filter changed nothing");
    let cal = FocusCalibration::new(focus.clone(), "test").expect("valid focus distances");
    for (i, (&t, &z)) in a.depth_index.iter().zip(&a.depth_m).enumerate() {
        let zt = cal.depth_at_row(i / w, t as f64) as f32;
        assert_eq!(z, zt, "pixel {i}");
    }
    let bad = DffParams {
        median: Some(MedianParams {
            sigma_dn: 0.0,
            ..mp
        }),
        ..DffParams::refined()
    };
    assert!(solve(&s, &cal, &bad, &mut |_| {}).is_err());
}
