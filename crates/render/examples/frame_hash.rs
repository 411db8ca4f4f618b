//! Prints a 64-bit FNV-1a hash of the radiance bits of frames 0, 20, 40, 79 and the
//! all-in-focus image of a scene (160×120 sensor of 4× the paper's pitch, seed 3, background
//! 0.25), for checking that a change to the renderer leaves every rendered value unchanged.
//!
//! `cargo run --release -p lcdepth-render --example frame_hash -- scene.gltf [spp] [point] [nopol]`
//! (`point`: point texture lookups; `nopol`: without the polariser; `LCDEPTH_NO_AVX2=1`: the
//! baseline path, which must print the same hash).

use glam::Vec3;
use lcdepth_render::camera::{CameraPose, RenderCamera};
use lcdepth_render::film::{FrameRenderer, SampleSettings};
use lcdepth_render::shading::ShadingSettings;

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .expect("usage: frame_hash scene.gltf [spp] [point|footprint] [nopol]");
    let spp: u32 = args.next().map_or(16, |s| s.parse().expect("spp"));
    let texture_filter = match args.next().as_deref() {
        Some("point") => lcdepth_render::TextureFilter::Point,
        _ => lcdepth_render::TextureFilter::Footprint,
    };
    let polarizer = args.next().as_deref() != Some("nopol");
    if std::env::var_os("LCDEPTH_NO_AVX2").is_some() {
        lcdepth_render::simd::set_enabled(false);
    }
    let mut scene = lcdepth_render::load_gltf(std::path::Path::new(&path)).expect("scene");
    scene.set_ambient(Vec3::ONE);
    let mut optics = lcdepth_optics::Camera::paper();
    optics.width_px = 160;
    optics.height_px = 120;
    optics.pixel_pitch = lcdepth_optics::Meters(optics.pixel_pitch.0 * 4.0);
    optics.polarizer = polarizer;
    let cam = RenderCamera {
        optics,
        pose: CameraPose::default(),
    };
    let r = FrameRenderer {
        scene: &scene,
        camera: &cam,
        sampling: SampleSettings { spp, seed: 3 },
        shading: ShadingSettings {
            background: Vec3::splat(0.25),
            texture_filter,
        },
    };
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |img: lcdepth_render::film::RadianceImage| {
        for v in &img.data {
            for c in v.to_array() {
                h = (h ^ c.to_bits() as u64).wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
    };
    for f in [0usize, 20, 40, 79] {
        eat(r.frame(f));
    }
    eat(r.all_in_focus());
    println!("{h:016x}");
}
