//! Renders frames of a glTF scene as linear radiance (no PSF, no sensor, no noise) into EXR
//! files, for comparing pixels with another renderer (bench/mitsuba_parity.py).
//!
//! `cargo run --release -p lcdepth-render --example radiance_exr -- SCENE.gltf OUT_DIR SPP [FRAME ...]`
//!
//! The camera is the paper's (`Camera::paper()`), with a polariser (every sample sees the LC
//! power; without one half the light would be the unfocused ordinary image) and an exposure of
//! 1 ns with no rolling shutter, so that each frame has one LC power: one focus, like a thin
//! lens. Texture lookups are the point (bilinear) lookups, the background black, the ambient
//! the scene's. `OUT_DIR/frames.json` lists, for every frame of the sweep, the LC power, the
//! exact in-focus depth from the main lens (m) and the camera constants a thin-lens model of
//! the same object-space geometry needs, and `dn_per_unit`: the default stack's 8-bit output
//! slope (DN per unit radiance of the steepest channel, `SensorPipeline::dn_per_unit_of_mean`
//! of `Camera::paper()` at the default exposure scale), the scale on which a Monte-Carlo error
//! in DN is stated; `OUT_DIR/NNNN.exr` is frame NNNN's radiance.
//!
//! `LCDEPTH_SEED=S` sets the sample seed (default 0; renders with different seeds have
//! independent scrambles), `LCDEPTH_FILTER=footprint` the per-sample footprint filter instead
//! of point lookups (bench/equal_quality.py). Each frame's line ends with `render_s=T`: the
//! seconds spent tracing it, without the EXR write; with `LCDEPTH_WARM=1` the frame is traced
//! once before the timed run (threads started, scene data in cache).

use glam::Vec3;
use lcdepth_optics::{Diopters, Seconds};
use lcdepth_render::camera::{CameraPose, RenderCamera};
use lcdepth_render::film::{FrameRenderer, SampleSettings};
use lcdepth_render::shading::ShadingSettings;
use std::path::Path;

fn main() {
    let usage = "usage: radiance_exr SCENE.gltf OUT_DIR SPP [FRAME ...]";
    let mut args = std::env::args().skip(1);
    let scene_path = args.next().expect(usage);
    let out = std::path::PathBuf::from(args.next().expect(usage));
    let spp: u32 = args.next().expect(usage).parse().expect("SPP");
    let frames: Vec<usize> = args.map(|s| s.parse().expect("FRAME")).collect();
    // `LCDEPTH_CROP=X,Y,W,H`: render only that window of the full field.
    let crop: Option<[usize; 4]> = std::env::var("LCDEPTH_CROP").ok().map(|c| {
        let v: Vec<usize> = c
            .split(',')
            .map(|s| s.parse().expect("LCDEPTH_CROP"))
            .collect();
        v.try_into().expect("LCDEPTH_CROP=X,Y,W,H")
    });
    let seed: u64 = std::env::var("LCDEPTH_SEED").map_or(0, |s| s.parse().expect("LCDEPTH_SEED"));
    let texture_filter = match std::env::var("LCDEPTH_FILTER").as_deref() {
        Err(_) | Ok("point") => lcdepth_render::TextureFilter::Point,
        Ok("footprint") => lcdepth_render::TextureFilter::Footprint,
        Ok(other) => panic!("LCDEPTH_FILTER must be point or footprint, got {other}"),
    };
    let dn_per_unit = lcdepth_render::formation::SensorPipeline::new(
        &lcdepth_optics::Camera::paper(),
        lcdepth_render::IdealSensor::default().exposure_scale as f64,
        0,
    )
    .expect("default sensor")
    .dn_per_unit_of_mean();
    let scene = lcdepth_render::load_gltf(Path::new(&scene_path)).expect("scene");
    let mut optics = lcdepth_optics::Camera::paper();
    optics.polarizer = true;
    optics.timing.exposure = Seconds(1e-9);
    optics.timing.line_time = Seconds(0.0);
    let cam = RenderCamera {
        optics,
        pose: CameraPose::default(),
    };
    lcdepth_io::fs::create_dir_all(&out).expect("out dir");
    let sys = &cam.optics.system;
    let list: Vec<serde_json::Value> = (0..cam.optics.timing.frame_count)
        .map(|i| {
            let p = cam
                .optics
                .transient
                .p_lc(cam.optics.timing.frame_mid_time(i));
            let blur = [0.10, 0.15, 0.20, 0.25, 0.30].map(|z| {
                sys.blur_diameter(p, lcdepth_optics::Meters(z)).0 / cam.optics.pixel_pitch.0
            });
            serde_json::json!({
                "frame": i,
                "p_lc_dpt": p.0,
                "focus_m": sys.focus_distance(p).map(|z| z.0),
                "blur_px_at": blur,
            })
        })
        .collect();
    let info = serde_json::json!({
        "width_px": cam.optics.width_px,
        "height_px": cam.optics.height_px,
        "pixel_pitch_m": cam.optics.pixel_pitch.0,
        "image_scale_m_per_rad": sys.image_scale_per_radian().0,
        "stop_radius_m": sys.aperture.0 / 2.0,
        "lc_to_main_m": sys.lc_to_main.0,
        "spp": spp,
        "seed": seed,
        "dn_per_unit": dn_per_unit,
        "frames": list,
    });
    lcdepth_io::write_file_atomic(
        &out.join("frames.json"),
        serde_json::to_string_pretty(&info)
            .expect("json")
            .as_bytes(),
    )
    .expect("frames.json");
    // Black background, bilinear point lookups unless asked otherwise.
    let shading = ShadingSettings {
        texture_filter,
        background: Vec3::ZERO,
    };
    let sampling = SampleSettings { spp, seed };
    let r = FrameRenderer {
        camera: &cam,
        scene: &scene,
        sampling,
        shading,
    };
    let warm = std::env::var_os("LCDEPTH_WARM").is_some();
    for i in frames {
        let render = || match crop {
            // A window of the full field: the same pixel values as in the whole frame.
            Some(window) => r.frame_window(i, window),
            None => r.frame(i),
        };
        if warm {
            render();
        }
        let t0 = std::time::Instant::now();
        let img = render();
        let render_s = t0.elapsed().as_secs_f64();
        let (w, h) = (img.width, img.height);
        let rgb: Vec<[f32; 3]> = img.data.iter().map(|v| v.to_array()).collect();
        lcdepth_io::write_rgb_exr(&out.join(format!("{i:04}.exr")), w, h, &rgb).expect("exr");
        let p: Diopters = cam
            .optics
            .transient
            .p_lc(cam.optics.timing.frame_mid_time(i));
        println!(
            "frame {i}: P_LC {:.4} m⁻¹, {spp} spp, {:.1} s render_s={render_s:.6}",
            p.0,
            t0.elapsed().as_secs_f64()
        );
    }
}
