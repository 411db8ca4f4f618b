//! The AVX2 kernels (`lcdepth_dff::simd`) give the same bytes as the baseline (SSE2) code, on
//! the 8-bit integer path, the float path and with the colour guide. A test binary of its own:
//! the switch is process-wide.

mod common;
use common::FloatOnly;
use lcdepth_dff::synth::{BlurModel, render_stack, texture};
use lcdepth_dff::{
    Channels, DepthResult, DffParams, FocusCalibration, Frame, FrameSource, GuideKind, MemoryStack,
    solve,
};

fn bits(r: &DepthResult) -> Vec<u32> {
    let mut v: Vec<u32> = r
        .label_initial
        .as_deref()
        .expect("D")
        .iter()
        .map(|&l| l as u32)
        .collect();
    v.extend(r.label_aggregated.iter().map(|&l| l as u32));
    let conf = r.confidence.as_ref().expect("confidence");
    for p in [&r.depth_index, &r.depth_m, conf, &r.aif.data] {
        v.extend(p.iter().map(|x| x.to_bits()));
    }
    v
}

#[test]
fn avx2_and_baseline_kernels_give_identical_bytes() {
    // Odd sizes: partial SIMD vectors, partial bands, clipped windows on every side.
    let (w, h) = (101, 75);
    let focus: Vec<f64> = (0..9).map(|i| 0.1 + 0.04 * i as f64).collect();
    let depth: Vec<f64> = (0..w * h)
        .map(|k| focus[1] + (focus[7] - focus[1]) * ((k % w) as f64 / w as f64))
        .collect();
    let model = BlurModel {
        sigma_px_per_dpt: 0.9,
        sigma0_px: 0.3,
    };
    let tex = texture(w, h, 11);
    let gray: Vec<Frame> = render_stack(&tex, w, h, &depth, &focus, model)
        .iter()
        .map(|f| Frame::from_gray_u8(w, h, f))
        .collect();
    let rgb: Vec<Frame> = gray
        .iter()
        .map(|f| {
            let data = f
                .data
                .iter()
                .enumerate()
                .flat_map(|(k, &v)| [v, (v * 0.7 + (k % 13) as f32).min(255.0), 255.0 - v])
                .collect();
            Frame {
                width: w,
                height: h,
                channels: Channels::Rgb,
                data,
            }
        })
        .collect();
    let cal = FocusCalibration::new(focus.clone(), "test").expect("valid focus distances");
    let mut plain = DffParams::paper();
    plain.refine = None;
    let mut color = plain.clone();
    if let Some(gf) = color.aggregation.as_mut() {
        gf.guide = GuideKind::Color;
    }
    let gray = MemoryStack { frames: gray };
    let float = FloatOnly(gray.clone());
    let rgb = MemoryStack { frames: rgb };
    let cases: [(&str, &dyn FrameSource, &DffParams); 4] = [
        ("8-bit integer path", &gray, &plain),
        ("float path", &float, &plain),
        ("colour guide", &rgb, &color),
        ("with refinement", &gray, &DffParams::paper()),
    ];
    eprintln!("AVX2 available: {}", lcdepth_dff::simd::active());
    for (what, src, p) in cases {
        let run = |simd: bool| {
            lcdepth_dff::simd::set_enabled(simd);
            let r = solve(src, &cal, p, &mut |_| {}).expect("solve");
            lcdepth_dff::simd::set_enabled(true);
            bits(&r)
        };
        assert!(run(true) == run(false), "{what}: AVX2 and baseline differ");
    }
}
