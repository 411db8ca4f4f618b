//! `lcdepth solve` as a process: outputs on good input; one-line errors, exit code 2 and nothing
//! written on bad input.

use lcdepth_dff::synth::{BlurModel, render_stack, texture};
use lcdepth_io::PixelLayout::{self, Gray, Rgb};
use lcdepth_io::raster::SampleSlice::{self, U8, U16};
use lcdepth_io::raster::{ImageRef, PngCompression, read_image, read_image_header};
use std::path::{Path, PathBuf};
use std::process::Command;

const W: usize = 40;
const H: usize = 32;

fn tmp(name: &str) -> PathBuf {
    lcdepth_tests::scratch_dir(&format!("solve-test-{name}"))
}

/// Writes a test frame as PNG.
fn write_png(path: &Path, w: usize, h: usize, layout: PixelLayout, samples: SampleSlice<'_>) {
    let img = ImageRef {
        width: w,
        height: h,
        layout,
        samples,
    };
    lcdepth_io::raster::write_png(path, img, PngCompression::Default).expect("write frame");
}

fn focus() -> Vec<f64> {
    vec![0.10, 0.12, 0.15, 0.19, 0.25]
}

/// Writes a 5-frame stack of a plane at 0.15 m as frame_0.png … and a focus CSV.
fn write_stack(dir: &Path) -> PathBuf {
    let tex = texture(W, H, 2);
    let depth = vec![0.15; W * H];
    let frames = render_stack(
        &tex,
        W,
        H,
        &depth,
        &focus(),
        BlurModel {
            sigma_px_per_dpt: 0.4,
            sigma0_px: 0.3,
        },
    );
    for (i, f) in frames.iter().enumerate() {
        write_png(&dir.join(format!("frame_{i}.png")), W, H, Gray, U8(f));
    }
    let csv = dir.join("focus.csv");
    let text: String = focus().iter().map(|z| format!("{z}\n")).collect();
    std::fs::write(&csv, text).expect("write csv");
    csv
}

fn solve(input: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_lcdepth"))
        .arg("solve")
        .arg(input)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .expect("run lcdepth")
}

/// `lcdepth solve INPUT --out OUT --focus-distances CSV`.
fn solve_csv(input: &Path, out: &Path, csv: &Path) -> std::process::Output {
    solve(
        input,
        out,
        &["--focus-distances", csv.to_str().expect("utf8")],
    )
}

fn assert_rejected(o: &std::process::Output, out: &Path, needle: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    // Progress lines may precede it; the error is exactly one line, the last.
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 1, "one error line expected: {err}");
    assert_eq!(
        err.trim_end().lines().last(),
        Some(errors[0]),
        "the error ends the output: {err}"
    );
    assert!(errors[0].contains(needle), "{needle:?} not in {err}");
    assert!(!out.exists(), "output folder must not be created");
    let parent = out.parent().expect("parent");
    let leftovers: Vec<_> = std::fs::read_dir(parent)
        .expect("list")
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("partial"))
        .collect();
    assert!(leftovers.is_empty(), "staging left behind: {leftovers:?}");
}

#[test]
fn solves_a_folder_and_writes_every_output() {
    let d = tmp("ok");
    let csv = write_stack(&d);
    let out = d.join("out");
    let o = solve(
        &d,
        &out,
        &[
            "--focus-distances",
            csv.to_str().expect("utf8"),
            "--gf-radius",
            "4",
            "--threads",
            "2",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "depth.exr",
        "depth.png",
        "aif.png",
        "confidence.png",
        "depth.npy",
        "index.npy",
        "solve.json",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let exr = lcdepth_io::read_depth_exr(&out.join("depth.exr")).expect("exr");
    let bytes = std::fs::read(out.join("depth.npy")).expect("npy");
    let (shape, npy) =
        lcdepth_io::npy::decode_npy_f32(&bytes, &out.join("depth.npy")).expect("npy parse");
    assert_eq!(shape, vec![H, W]);
    assert_eq!(npy, exr.data);
    // The plane is at 0.15 m = frame 2; most interior pixels come back there.
    let near = npy.iter().filter(|z| (**z - 0.15).abs() < 0.01).count();
    assert!(
        near as f64 > 0.8 * (W * H) as f64,
        "{near} of {} pixels near 0.15 m",
        W * H
    );
    let png = read_image_header(&out.join("depth.png")).expect("depth.png");
    assert_eq!(png.width, W);
    assert!(png.height > H, "scale bar below the map");
}

#[test]
fn outputs_selects_the_files_with_the_same_bytes() {
    let d = tmp("outputs");
    let csv = write_stack(&d);
    let csv = csv.to_str().expect("utf8");
    let (all, some) = (d.join("all"), d.join("some"));
    let common = ["--focus-distances", csv, "--no-refine", "--gf-radius", "4"];
    let o = solve(&d, &all, &common);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut args = common.to_vec();
    args.extend(["--outputs", "depth.npy,aif.png"]);
    let o = solve(&d, &some, &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut names: Vec<String> = std::fs::read_dir(&some)
        .expect("list")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["aif.png", "depth.npy", "solve.json"]);
    // Computed without the confidence's state: the same depth and AIF.
    for f in ["depth.npy", "aif.png"] {
        let (a, b) = (
            std::fs::read(all.join(f)).expect("read"),
            std::fs::read(some.join(f)).expect("read"),
        );
        assert!(a == b, "{f} differs");
    }
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(some.join("solve.json")).expect("solve.json"))
            .expect("json");
    let listed: Vec<&String> = json["outputs"]
        .as_object()
        .expect("outputs")
        .keys()
        .collect();
    assert_eq!(listed, ["aif.png", "depth.npy"]);
    // Unknown names and depth files of a relative solve are one-line errors.
    let bad = d.join("bad");
    let mut args = common.to_vec();
    args.extend(["--outputs", "depth.npy,depth.tiff"]);
    let o = solve(&d, &bad, &args);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("\"depth.tiff\" is not an output file"));
    assert!(!bad.exists());
    let o = solve(&d, &bad, &["--outputs", "depth.exr,aif.png"]);
    assert_rejected(&o, &bad, "--outputs depth.exr: depth is relative");
}

#[test]
fn frames_of_different_sizes_are_rejected() {
    let d = tmp("sizes");
    let csv = write_stack(&d);
    write_png(&d.join("frame_3.png"), 20, 10, Gray, U8(&[100u8; 20 * 10]));
    let out = d.join("out");
    assert_rejected(&solve_csv(&d, &out, &csv), &out, "frame_3.png");
}

#[test]
fn fewer_than_three_frames_are_rejected() {
    let d = tmp("few");
    let csv = write_stack(&d);
    for i in 2..5 {
        std::fs::remove_file(d.join(format!("frame_{i}.png"))).expect("rm");
    }
    std::fs::write(&csv, "0.1\n0.12\n").expect("csv");
    let out = d.join("out");
    assert_rejected(&solve_csv(&d, &out, &csv), &out, "2 frame(s)");
}

#[test]
fn focus_lists_with_the_wrong_count_or_bad_values_are_rejected() {
    let d = tmp("csv");
    let csv = write_stack(&d);
    let out = d.join("out");
    for (text, needle) in [
        ("0.1\n0.12\n0.15\n0.19\n", "4 focus distances for 5 frames"),
        ("0.1\n0.12\nNaN\n0.19\n0.25\n", "line 3"),
        ("0.1\n0.12\n0.15\ninf\n0.25\n", "line 4"),
        ("0.1\n0.12\n0.15\n-0.2\n0.25\n", "line 4"),
    ] {
        std::fs::write(&csv, text).expect("csv");
        assert_rejected(&solve_csv(&d, &out, &csv), &out, needle);
    }
}

#[test]
fn unreadable_images_are_rejected() {
    let d = tmp("garbage");
    let csv = write_stack(&d);
    std::fs::write(d.join("frame_1.png"), b"not a png at all").expect("write");
    let out = d.join("out");
    assert_rejected(&solve_csv(&d, &out, &csv), &out, "frame_1.png");
    // A valid header with a truncated body fails only when decoded: still nothing written.
    let d = tmp("truncated");
    let csv = write_stack(&d);
    let bytes = std::fs::read(d.join("frame_2.png")).expect("read");
    std::fs::write(d.join("frame_2.png"), &bytes[..bytes.len() / 2]).expect("write");
    let out = d.join("out");
    assert_rejected(&solve_csv(&d, &out, &csv), &out, "frame_2.png");
}

#[test]
fn stack_json_input_and_escaping_paths() {
    let d = tmp("json");
    write_stack(&d);
    std::fs::create_dir_all(d.join("frames")).expect("mkdir");
    let mut frames = Vec::new();
    for (i, z) in focus().iter().enumerate() {
        std::fs::rename(
            d.join(format!("frame_{i}.png")),
            d.join(format!("frames/{i:04}.png")),
        )
        .expect("mv");
        frames.push(serde_json::json!({"index": i, "focus_distance_m": z, "file": format!("frames/{i:04}.png")}));
    }
    let json = serde_json::json!({"schema_version": 1, "width": W, "height": H, "frames": frames});
    std::fs::write(d.join("stack.json"), json.to_string()).expect("json");
    let out = d.join("out");
    let o = solve(&d, &out, &["--no-refine", "--gf-radius", "4"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("depth.exr").is_file());
    let mut bad = json.clone();
    bad["frames"][1]["file"] = serde_json::json!("../outside.png");
    std::fs::write(d.join("stack.json"), bad.to_string()).expect("json");
    let out2 = d.join("out2");
    assert_rejected(&solve(&d, &out2, &[]), &out2, "frames[1].file");
}

#[test]
fn sixteen_bit_and_rgb_frames_are_read_in_8_bit_units() {
    let d8 = tmp("bits8");
    let csv = write_stack(&d8);
    let d16 = tmp("bits16");
    let drgb = tmp("rgb");
    for i in 0..focus().len() {
        let img = read_image(&d8.join(format!("frame_{i}.png")))
            .expect("frame")
            .into_u8()
            .expect("8-bit frame");
        assert_eq!(img.layout, Gray);
        let wide: Vec<u16> = img.data.iter().map(|&v| v as u16 * 257).collect();
        write_png(&d16.join(format!("frame_{i}.png")), W, H, Gray, U16(&wide));
        let rgb: Vec<u8> = img.data.iter().flat_map(|&v| [v, v, v]).collect();
        write_png(&drgb.join(format!("frame_{i}.png")), W, H, Rgb, U8(&rgb));
    }
    let depth_of = |dir: &Path, extra: &[&str]| {
        let out = dir.join("out");
        let mut args = vec![
            "--focus-distances",
            csv.to_str().expect("utf8"),
            "--gf-radius",
            "4",
        ];
        args.extend_from_slice(extra);
        let o = solve(dir, &out, &args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let bytes = std::fs::read(out.join("depth.npy")).expect("npy");
        lcdepth_io::npy::decode_npy_f32(&bytes, &out.join("depth.npy"))
            .expect("npy")
            .1
    };
    let z8 = depth_of(&d8, &[]);
    // v·257 scaled by 255/65535 is v again: the same depth, bit for bit.
    assert_eq!(depth_of(&d16, &[]), z8);
    // Gray stored as RGB: luma = v up to f32 rounding of the Rec. 601 weights.
    let zrgb = depth_of(&drgb, &["--color-guide"]);
    let same = zrgb
        .iter()
        .zip(&z8)
        .filter(|(a, b)| (**a - **b).abs() < 1e-3)
        .count();
    assert!(
        same as f64 > 0.95 * z8.len() as f64,
        "{same} of {} pixels agree",
        z8.len()
    );
    let aif = read_image_header(&drgb.join("out/aif.png")).expect("aif");
    assert_eq!((aif.layout, aif.bits_per_sample), (Rgb, 8));
}

#[test]
fn a_pipeline_solves_with_its_own_measure_unless_one_is_given() {
    let d = tmp("preset-measure");
    let csv = write_stack(&d);
    let params_of = |out: &Path, extra: &[&str]| {
        let mut args = vec!["--focus-distances", csv.to_str().expect("utf8")];
        args.extend_from_slice(extra);
        let o = solve(&d, out, &args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(out.join("solve.json")).expect("solve.json");
        let json: serde_json::Value = serde_json::from_str(&text).expect("json");
        serde_json::from_value::<lcdepth_dff::DffParams>(json["params"].clone()).expect("params")
    };
    let refined = params_of(&d.join("refined"), &["--pipeline", "refined"]);
    assert_eq!(refined, lcdepth_dff::DffParams::refined());
    let teng = params_of(
        &d.join("refined-teng"),
        &["--pipeline", "refined", "--measure", "teng"],
    );
    assert_eq!(
        teng.measure,
        lcdepth_dff::FocusMeasure::Teng { window_radius: 1 }
    );
    assert_eq!(
        params_of(&d.join("paper"), &[]),
        lcdepth_dff::DffParams::paper()
    );
    // `--gf-inner` sets or drops the inner aggregation windows; a bad one is refused.
    let off = params_of(
        &d.join("inner-off"),
        &["--pipeline", "refined", "--gf-inner", "off"],
    );
    assert_eq!(off.inner_windows, []);
    let set = params_of(&d.join("inner-set"), &["--gf-inner", "3:0.5,7:0.25"]);
    assert_eq!(
        set.inner_windows,
        [
            lcdepth_dff::InnerWindow {
                radius: 3,
                weight: 0.5
            },
            lcdepth_dff::InnerWindow {
                radius: 7,
                weight: 0.25
            }
        ]
    );
    // `--median` likewise, keeping the pipeline's guard; `--median-guard` sets the guard;
    // `--no-refine` stops before the filter.
    let median = params_of(
        &d.join("median"),
        &["--pipeline", "refined", "--median", "2:7.5"],
    );
    let refined_guard = lcdepth_dff::DffParams::refined()
        .median
        .and_then(|m| m.near_side);
    assert!(refined_guard.is_some());
    assert_eq!(
        median.median,
        Some(lcdepth_dff::MedianParams {
            radius: 2,
            sigma_dn: 7.5,
            iterations: 1,
            near_side: refined_guard,
        })
    );
    let guard = params_of(
        &d.join("guard"),
        &["--pipeline", "refined", "--median-guard", "5:3:0"],
    );
    assert_eq!(
        guard.median.and_then(|m| m.near_side),
        Some(lcdepth_dff::NearSideGuard {
            radius: 5,
            jump: 3.0,
            weight: 0.0
        })
    );
    let unguarded = params_of(
        &d.join("guard-off"),
        &["--pipeline", "refined", "--median-guard", "off"],
    );
    assert_eq!(unguarded.median.map(|m| m.near_side), Some(None));
    let off = params_of(
        &d.join("median-off"),
        &["--pipeline", "refined", "--median", "off"],
    );
    assert_eq!(off.median, None);
    let early = params_of(
        &d.join("no-refine"),
        &["--pipeline", "refined", "--no-refine"],
    );
    assert_eq!((early.refine, early.median), (None, None));
    let rejects = |flag: &str, bad: &str| {
        let out = d.join("bad-value");
        let csv = csv.to_str().expect("utf8");
        let o = solve(&d, &out, &["--focus-distances", csv, flag, bad]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flag} {bad}: {err}");
        assert!(
            err.contains(flag) && err.contains(bad),
            "{flag} {bad}: {err}"
        );
        assert!(!out.exists(), "{flag} {bad}: no output");
    };
    for bad in ["0:0.3", "3:1.5", "3", "x:0.2", "3:0.6,5:0.6"] {
        rejects("--gf-inner", bad);
    }
    for bad in ["8:4", "0:4:0.1", "8:4:2"] {
        rejects("--median-guard", bad);
    }
    for bad in ["0:10", "3:0", "3:-1", "3:nan", "3", "off:3"] {
        rejects("--median", bad);
    }
}
