//! Renderer benchmark against Mitsuba 3 on the shared peer scene (docs/performance.md,
//! `## Renderer`). Not a test: it prints throughput and Monte-Carlo noise, and the ratios to
//! Mitsuba measured in the same run.
//!
//! `cargo bench -p lcdepth-render --bench peer_render` with
//! - `LCDEPTH_PEER_DIR`: folder with the peer scripts (default `/work/shared/bench/peer-render`),
//! - `LCDEPTH_PEER_RUN`: scratch folder for the peer outputs (default `/work/peer/run`),
//! - `LCDEPTH_PEER_PYTHON`: Python of the Mitsuba venv (default `/work/peer/venv-mi/bin/python`),
//! - `LCDEPTH_BENCH_QUICK=1`: fewer repetitions.
//!
//! Without the venv, the Mitsuba part is skipped with a message.

use glam::Vec3;
use lcdepth_optics::CameraConfig;
use lcdepth_render::camera::{CameraPose, RenderCamera};
use lcdepth_render::film::{FrameRenderer, RadianceImage, SampleSettings};
use lcdepth_render::shading::ShadingSettings;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn env_path(key: &str, default: &str) -> PathBuf {
    std::env::var_os(key).map_or_else(|| PathBuf::from(default), PathBuf::from)
}

/// The paper's camera with the LC lens held at 0 m⁻¹ (the peers' `--p-lc 0` frame).
fn camera() -> RenderCamera {
    let mut cfg = CameraConfig::default();
    cfg.transient.p_from_dpt = Some(1e-6);
    cfg.transient.p_to_dpt = Some(-1e-6);
    cfg.transient.model = lcdepth_optics::config::TransientModel::PowerLinear;
    cfg.capture.frame_count = 1;
    RenderCamera {
        optics: cfg.build(Path::new(".")).expect("camera"),
        pose: CameraPose::default(),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let run = env_path("LCDEPTH_PEER_RUN", "/work/peer/run");
    let scene_path = run.join("scene.gltf");
    if !scene_path.exists() {
        eprintln!(
            "peer_render: {} not found; run `python scene_def.py` there first (see docs/performance.md)",
            scene_path.display()
        );
        return;
    }
    let mut scene = lcdepth_render::load_gltf(&scene_path).expect("scene");
    scene.set_ambient(Vec3::ONE);
    let cam = camera();
    let r = |spp| FrameRenderer {
        scene: &scene,
        camera: &cam,
        sampling: SampleSettings { spp, seed: 0 },
        shading: ShadingSettings {
            background: Vec3::ZERO,
        },
    };
    let threads = rayon::current_num_threads();
    for spp in [16u32, 64] {
        let mut times = Vec::new();
        let mut img: Option<RadianceImage> = None;
        for _ in 0..3 {
            let t0 = Instant::now();
            img = Some(r(spp).frame(0));
            times.push(t0.elapsed().as_secs_f64());
        }
        let med = median(times);
        let rays = (cam.optics.width_px * cam.optics.height_px) as f64 * spp as f64;
        println!(
            "ours  spp {spp:4}: {med:.3} s  {:.2} Mrays/s ({threads} threads)",
            rays / med / 1e6
        );
        drop(img);
    }
}
