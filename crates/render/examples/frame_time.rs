//! Renders one frame of a glTF scene through the paper camera and prints the time and the
//! primary-ray throughput (for profiling: `perf record` on this binary).
//!
//! `cargo run --release -p lcdepth-render --example frame_time -- scene.gltf [spp] [reps] [point]`
//! (`point`: point texture lookups instead of the default per-sample footprint filter)
//! (`LCDEPTH_NO_AVX2=1`: the baseline SSE2 path of the render loop, for comparison).

use glam::Vec3;
use lcdepth_render::camera::{CameraPose, RenderCamera};
use lcdepth_render::film::{FrameRenderer, SampleSettings};
use lcdepth_render::shading::ShadingSettings;
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .expect("usage: frame_time scene.gltf [spp] [reps]");
    let spp: u32 = args.next().map_or(16, |s| s.parse().expect("spp"));
    let reps: usize = args.next().map_or(3, |s| s.parse().expect("reps"));
    let texture_filter = match args.next().as_deref() {
        Some("point") => lcdepth_render::TextureFilter::Point,
        _ => lcdepth_render::TextureFilter::Footprint,
    };
    if std::env::var_os("LCDEPTH_NO_AVX2").is_some() {
        lcdepth_render::simd::set_enabled(false);
    }
    let mut scene = lcdepth_render::load_gltf(std::path::Path::new(&path)).expect("scene");
    scene.set_ambient(Vec3::ONE);
    let cam = RenderCamera {
        optics: lcdepth_optics::Camera::paper(),
        pose: CameraPose::default(),
    };
    let r = FrameRenderer {
        scene: &scene,
        camera: &cam,
        sampling: SampleSettings { spp, seed: 0 },
        shading: ShadingSettings {
            background: Vec3::ZERO,
            texture_filter,
        },
    };
    let (w, h) = (cam.optics.width_px, cam.optics.height_px);
    for _ in 0..reps {
        let t0 = Instant::now();
        std::hint::black_box(r.frame(0));
        let dt = t0.elapsed().as_secs_f64();
        println!(
            "{w}×{h} × {spp} spp: {dt:.3} s, {:.2} Mrays/s ({} threads, AVX2 path: {})",
            (w * h) as f64 * spp as f64 / dt / 1e6,
            rayon::current_num_threads(),
            lcdepth_render::simd::active()
        );
    }
}
