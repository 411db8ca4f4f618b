//! Frame folders of captured stacks in every accepted format — PNG 8/16-bit gray and RGB, with
//! and without alpha, and 8-bit JPEG — give the depth map of the 8-bit PNG of the same data
//! (bit for bit where the samples are the same values; JPEG within a stated tolerance of the
//! ground truth), and mixed bit depths are a one-line error naming the file.

use lcdepth_dff::input::open_folder;
use lcdepth_dff::synth::{BlurModel, render_layered, texture};
use lcdepth_dff::{DepthResult, DffParams, Products, solve, solve_for};
use lcdepth_io::raster::{
    ImageRef, PixelLayout, PngCompression, SampleSlice, encode_jpeg, encode_png,
};
use lcdepth_io::write_file_atomic;
use lcdepth_tests::TempDir;
use std::path::Path;

// Not a multiple of 16: the fold's 16-pixel kernels leave a remainder in every band.
const W: usize = 63;
const H: usize = 48;
const K: usize = 8;

fn focus_m() -> Vec<f64> {
    (0..K).map(|i| 1.0 / (8.0 - 0.8 * i as f64)).collect()
}

/// Frame index of the true depth at each pixel: the left half at frame 2, the right at 5.
fn truth() -> Vec<u16> {
    (0..W * H)
        .map(|i| if i % W < W / 2 { 2 } else { 5 })
        .collect()
}

/// A gray stack and an RGB stack of the two-layer scene (the RGB channels differ).
fn stacks() -> (Vec<Vec<u8>>, Vec<Vec<u8>>) {
    let f = focus_m();
    let layer: Vec<u16> = (0..W * H).map(|i| (i % W >= W / 2) as u16).collect();
    let model = BlurModel {
        sigma_px_per_dpt: 1.5,
        sigma0_px: 0.3,
    };
    let render = |seed| {
        render_layered(
            &texture(W, H, seed),
            W,
            H,
            &layer,
            &[f[2], f[5]],
            &f,
            model,
            4.0,
        )
    };
    let (r, g, b) = (render(11), render(12), render(13));
    let rgb = (0..K)
        .map(|k| {
            (0..W * H)
                .flat_map(|i| [r[k][i], g[k][i], b[k][i]])
                .collect()
        })
        .collect();
    (g, rgb)
}

/// Writes `frames` (`layout`, `bits` per sample; 8-bit values scaled by 257 at 16 bits; alpha
/// `255 − v` of the first channel) as PNG, or JPEG of quality 95 when `jpeg`, plus focus.csv.
fn write_stack(
    dir: &Path,
    frames: &[Vec<u8>],
    nc: usize,
    layout: PixelLayout,
    bits: u16,
    jpeg: bool,
) {
    for (k, f) in frames.iter().enumerate() {
        let alpha = layout.channels() > nc;
        let px: Vec<u8> = f
            .chunks_exact(nc)
            .flat_map(|p| {
                let mut v = p.to_vec();
                if alpha {
                    v.push(255 - p[0]);
                }
                v
            })
            .collect();
        let wide: Vec<u16> = px.iter().map(|&v| v as u16 * 257).collect();
        let samples = if bits == 16 {
            SampleSlice::U16(&wide)
        } else {
            SampleSlice::U8(&px)
        };
        let img = ImageRef {
            width: W,
            height: H,
            layout,
            samples,
        };
        let (bytes, ext) = if jpeg {
            (encode_jpeg(img, 95).expect("jpeg"), "jpg")
        } else {
            (
                encode_png(img, PngCompression::Default).expect("png"),
                "png",
            )
        };
        write_file_atomic(&dir.join(format!("{k:02}.{ext}")), &bytes).expect("write frame");
    }
    let csv: String = focus_m().iter().map(|z| format!("{z}\n")).collect();
    write_file_atomic(&dir.join("focus.csv"), csv.as_bytes()).expect("write csv");
}

fn solve_dir(dir: &Path) -> DepthResult {
    let frames = dir.join("frames");
    let input = open_folder(&frames, &dir.join("frames/focus.csv")).expect("open");
    let params = DffParams {
        refine: None,
        ..DffParams::paper()
    };
    let full = solve(&input.frames, &input.calibration, &params, &mut |_| {}).expect("solve");
    // Depth and the AIF alone (the fold of the FM_c winner only): the same depth, labels and
    // AIF, and neither the confidence nor D.
    let lean = solve_for(
        &input.frames,
        &input.calibration,
        &params,
        Products::DEPTH_AND_AIF,
        &mut |_| {},
    )
    .expect("solve");
    let what = dir.display();
    assert_eq!(lean.depth_m, full.depth_m, "{what}: lean depth");
    assert_eq!(lean.depth_index, full.depth_index, "{what}: lean index");
    assert_eq!(
        lean.label_aggregated, full.label_aggregated,
        "{what}: lean D_c"
    );
    assert_eq!(lean.aif.data, full.aif.data, "{what}: lean AIF");
    assert!(lean.confidence.is_none() && lean.label_initial.is_none());
    assert!(full.confidence.is_some() && full.label_initial.is_some());
    full
}

fn case(
    tmp: &TempDir,
    name: &str,
    frames: &[Vec<u8>],
    nc: usize,
    layout: PixelLayout,
    bits: u16,
    jpeg: bool,
) -> DepthResult {
    let dir = tmp.path().join(name);
    std::fs::create_dir_all(dir.join("frames")).expect("mkdir");
    write_stack(&dir.join("frames"), frames, nc, layout, bits, jpeg);
    solve_dir(&dir)
}

/// Fraction of pixels whose aggregated label is within one frame of the truth.
fn within_one(r: &DepthResult) -> f64 {
    let t = truth();
    let ok = r
        .label_aggregated
        .iter()
        .zip(&t)
        .filter(|(a, b)| (**a as i32 - **b as i32).abs() <= 1)
        .count();
    ok as f64 / t.len() as f64
}

fn same(a: &DepthResult, b: &DepthResult, what: &str) {
    assert_eq!(a.depth_m, b.depth_m, "{what}: depth");
    assert_eq!(a.label_initial, b.label_initial, "{what}: D");
    assert_eq!(a.aif.data, b.aif.data, "{what}: AIF");
    assert_eq!(a.confidence, b.confidence, "{what}: confidence");
}

#[test]
fn every_frame_format_gives_the_depth_of_the_8_bit_png() {
    let tmp = TempDir::new("dff-frame-formats");
    let (gray, rgb) = stacks();
    // Each reference (8-bit PNG) and the files of the same values in other formats.
    let variants = [
        (
            "rgb",
            &rgb,
            3,
            PixelLayout::Rgb,
            [
                (PixelLayout::Rgb, 16),
                (PixelLayout::Rgba, 8),
                (PixelLayout::Rgba, 16),
            ],
        ),
        (
            "gray",
            &gray,
            1,
            PixelLayout::Gray,
            [
                (PixelLayout::Gray, 16),
                (PixelLayout::GrayAlpha, 8),
                (PixelLayout::GrayAlpha, 16),
            ],
        ),
    ];
    for (name, frames, nc, layout, others) in variants {
        let reference = case(&tmp, name, frames, nc, layout, 8, false);
        let f = within_one(&reference);
        assert!(f > 0.97, "{name} PNG: {f}");
        for (other, bits) in others {
            let what = format!("{name} as {other:?} {bits}-bit PNG");
            let tag = format!("{name}-{other:?}-{bits}");
            same(
                &reference,
                &case(&tmp, &tag, frames, nc, other, bits, false),
                &what,
            );
        }
    }
    // JPEG (quality 95) is lossy: the labels stay within one frame of the truth on at least
    // 95 % of the pixels (the PNGs above: > 97 %).
    for (name, frames, nc, layout) in [
        ("rgb-jpeg", &rgb, 3, PixelLayout::Rgb),
        ("gray-jpeg", &gray, 1, PixelLayout::Gray),
    ] {
        let r = case(&tmp, name, frames, nc, layout, 8, true);
        let f = within_one(&r);
        assert!(f >= 0.95, "{name}: {f}");
    }
}

#[test]
fn mixed_bit_depths_are_an_error_naming_the_file() {
    let tmp = TempDir::new("dff-frame-mixed");
    let (gray, _) = stacks();
    let dir = tmp.path().join("frames");
    std::fs::create_dir_all(&dir).expect("mkdir");
    write_stack(&dir, &gray, 1, PixelLayout::Gray, 8, false);
    let wide: Vec<u16> = gray[3].iter().map(|&v| v as u16 * 257).collect();
    let img = ImageRef {
        width: W,
        height: H,
        layout: PixelLayout::Gray,
        samples: SampleSlice::U16(&wide),
    };
    let png = encode_png(img, PngCompression::Default).expect("png");
    write_file_atomic(&dir.join("03.png"), &png).expect("write");
    let e = open_folder(&dir, &dir.join("focus.csv"))
        .expect_err("mixed depths")
        .to_string();
    assert!(!e.contains('\n'), "{e}");
    assert!(
        e.contains("03.png") && e.contains("16-bit") && e.contains("8-bit"),
        "{e}"
    );
}
