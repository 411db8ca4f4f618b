//! The AVX2 path of the render loop (`lcdepth_render::simd`) gives the same bytes as the
//! baseline (SSE2) path: frames (fixed and adaptive sample counts) and the all-in-focus image,
//! with and without a polariser, whole and partial sample batches,
//! two textured diffuse cards (one shading class, two images) and an unlit one; and packets of rays are shaded lane-parallel
//! with the same bits as one ray at a time. A test binary of its own: the switch is
//! process-wide.

#![allow(clippy::unwrap_used)]

use glam::Vec3;
use lcdepth_render::camera::{CameraPose, RenderCamera};
use lcdepth_render::film::{AdaptiveSampling, FrameRenderer, SampleSettings};
use lcdepth_render::gltf_build::{Card, CardMaterial, SceneBuilder, png_rgb8};
use lcdepth_render::shading::ShadingSettings;

/// Held by each test while it flips the process-wide AVX2 switch.
static SWITCH: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn scene() -> lcdepth_render::scene::Scene {
    // A textured card at 12 cm in front of an unlit one at 20 cm, both partly in view.
    let rgb: Vec<u8> = (0..16 * 16)
        .flat_map(|i| {
            let v = (i * 37 % 251) as u8;
            [v, 255 - v, (i * 11 % 256) as u8]
        })
        .collect();
    let mut tex = CardMaterial::diffuse([1.0; 3]);
    tex.texture_png = Some(png_rgb8(16, 16, rgb));
    // A second textured card beside it, of the same shading class (another image).
    let rgb2: Vec<u8> = (0..8 * 24)
        .flat_map(|i| [(i * 53 % 256) as u8, (i * 5 % 256) as u8, 200])
        .collect();
    let mut tex2 = CardMaterial::diffuse([1.0; 3]);
    tex2.texture_png = Some(png_rgb8(8, 24, rgb2));
    let b = SceneBuilder {
        cards: vec![
            Card {
                name: "near".into(),
                x: [-0.003, 0.0005],
                y: [-0.002, 0.002],
                z: -0.12,
                material: tex,
            },
            Card {
                name: "beside".into(),
                x: [0.0005, 0.004],
                y: [-0.002, 0.002],
                z: -0.13,
                material: tex2,
            },
            Card {
                name: "far".into(),
                x: [-0.01, 0.01],
                y: [-0.01, 0.008],
                z: -0.2,
                material: CardMaterial::unlit([0.6, 0.5, 0.4]),
            },
        ],
        ambient_radiance: Some([0.9, 0.9, 0.9]),
        ..Default::default()
    };
    let dir = lcdepth_tests::TempDir::new("render-simd");
    lcdepth_tests::load_scene(&dir, &b)
}

/// The paper camera at 40×30 pixels, 3 frames, with or without the polariser.
fn camera(polarizer: bool) -> RenderCamera {
    let mut c = lcdepth_tests::camera_config(40, 30, 3);
    c.lens.polarizer = polarizer;
    lcdepth_tests::render_camera(&c)
}

/// The test renderer: `spp` samples with `seed`, the background (0.1, 0.2, 0.3), `filter`.
fn renderer<'a>(
    scene: &'a lcdepth_render::scene::Scene,
    cam: &'a RenderCamera,
    spp: u32,
    seed: u64,
    filter: lcdepth_render::TextureFilter,
) -> FrameRenderer<'a> {
    FrameRenderer {
        scene,
        camera: cam,
        sampling: SampleSettings { spp, seed },
        shading: ShadingSettings {
            background: Vec3::new(0.1, 0.2, 0.3),
            texture_filter: filter,
        },
    }
}

fn bits(scene: &lcdepth_render::scene::Scene, polarizer: bool, spp: u32) -> Vec<u32> {
    let cam = camera(polarizer);
    let r = renderer(
        scene,
        &cam,
        spp,
        7,
        lcdepth_render::TextureFilter::Footprint,
    );
    let mut v = Vec::new();
    for frame in 0..3 {
        v.extend(
            r.frame(frame)
                .data
                .iter()
                .flat_map(|p| p.to_array().map(f32::to_bits)),
        );
    }
    v.extend(
        r.all_in_focus()
            .data
            .iter()
            .flat_map(|p| p.to_array().map(f32::to_bits)),
    );
    let a = AdaptiveSampling {
        min_spp: 4,
        max_spp: 64,
        target_dn: 0.5,
        dn_per_unit: 200.0,
    };
    let (img, mean_spp) = r.frame_adaptive(1, &a);
    v.extend(img.data.iter().flat_map(|p| p.to_array().map(f32::to_bits)));
    v.push(mean_spp.to_bits() as u32);
    v.push((mean_spp.to_bits() >> 32) as u32);
    v
}

#[test]
fn avx2_and_baseline_render_loops_give_identical_bytes() {
    let s = scene();
    let _switch = SWITCH.lock().unwrap_or_else(|e| e.into_inner());
    for polarizer in [false, true] {
        // 16: one whole batch per pixel; 13: one batch partly filled; 20: a whole batch and
        // four single samples.
        for spp in [16, 13, 20] {
            lcdepth_render::simd::set_enabled(true);
            let fast = bits(&s, polarizer, spp);
            lcdepth_render::simd::set_enabled(false);
            let base = bits(&s, polarizer, spp);
            lcdepth_render::simd::set_enabled(true);
            assert_eq!(fast.len(), base.len());
            let differ = fast.iter().zip(&base).filter(|(a, b)| a != b).count();
            assert_eq!(
                differ, 0,
                "polarizer {polarizer}, {spp} spp: {differ} values differ"
            );
            // The image is not trivial (both cards and the background are seen).
            let distinct: std::collections::BTreeSet<u32> = base.iter().copied().collect();
            assert!(distinct.len() > 100, "{} distinct values", distinct.len());
        }
    }
}

#[test]
fn packet_shading_equals_one_ray_at_a_time() {
    // Packets whose rays hit one card, both cards (two materials), or partly nothing, with
    // footprints on and off, on both paths: `shade_packet` against `shade_hit_f32` per lane.
    use lcdepth_render::packet::PACKET_SIZE;
    use lcdepth_render::shading::{PacketFootprints, shade_hit_f32, shade_packet};
    let scene = scene();
    let cam = RenderCamera {
        optics: lcdepth_optics::Camera::paper(),
        pose: CameraPose::default(),
    };
    let u = |i: u64, k: u64| (lcdepth_render::sampler::hash(&[i, k]) >> 8) as f32 / 16_777_216.0;
    let mut kinds = [0usize; 3];
    let _switch = SWITCH.lock().unwrap_or_else(|e| e.into_inner());
    for avx2 in [true, false] {
        lcdepth_render::simd::set_enabled(avx2);
        for filter in [
            lcdepth_render::TextureFilter::Footprint,
            lcdepth_render::TextureFilter::Point,
        ] {
            let settings = ShadingSettings {
                background: Vec3::new(0.1, 0.2, 0.3),
                texture_filter: filter,
            };
            for p in 0..300u64 {
                // Rays from the origin towards points spread over a square whose size
                // grows with p (a few mm to 3 cm at 12–20 cm): coherent to scattered.
                let spread = 0.0005 + 0.03 * (p % 30) as f32 / 30.0;
                let (cx, cy) = (u(p, 0) * 0.012 - 0.008, u(p, 1) * 0.012 - 0.006);
                let mut o = [[0.0f32; PACKET_SIZE]; 3];
                let mut d = [[0.0f32; PACKET_SIZE]; 3];
                for k in 0..PACKET_SIZE {
                    let j = p * PACKET_SIZE as u64 + k as u64;
                    o[0][k] = (u(j, 2) - 0.5) * 0.002;
                    o[1][k] = (u(j, 3) - 0.5) * 0.002;
                    let v = Vec3::new(
                        cx + (u(j, 4) - 0.5) * spread - o[0][k],
                        cy + (u(j, 5) - 0.5) * spread - o[1][k],
                        -0.15,
                    )
                    .normalize();
                    (d[0][k], d[1][k], d[2][k]) = (v.x, v.y, v.z);
                }
                let hits = scene.accel.closest_f32_packet(&o, &d);
                let fp = PacketFootprints {
                    model: cam.footprint_model(false),
                    inv_share: 1.0 / 16.0,
                    p_lc_dpt: std::array::from_fn(|k| {
                        u(p * PACKET_SIZE as u64 + k as u64, 6) * 10.0 - 4.3
                    }),
                    level_u: std::array::from_fn(|k| u(p * PACKET_SIZE as u64 + k as u64, 7)),
                };
                let lanes =
                    lcdepth_render::simd::run(|| shade_packet(&scene, &settings, &hits, &d, &fp));
                let tris: std::collections::BTreeSet<u32> = hits.triangle.iter().copied().collect();
                kinds[tris.len().min(3) - 1] += 1;
                for k in 0..PACKET_SIZE {
                    let dk = glam::Vec3A::new(d[0][k], d[1][k], d[2][k]);
                    let one = shade_hit_f32(&scene, &settings, hits.lane(k), dk, Some(&fp.lane(k)));
                    assert_eq!(
                        [lanes[0][k], lanes[1][k], lanes[2][k]].map(f32::to_bits),
                        one.to_array().map(f32::to_bits),
                        "packet {p} lane {k} (triangles {tris:?}, AVX2 {avx2}, {filter:?})"
                    );
                }
            }
        }
    }
    lcdepth_render::simd::set_enabled(true);
    // Every kind of packet occurred: one triangle, two, and more (or misses).
    assert!(kinds.iter().all(|&n| n > 20), "{kinds:?}");
}

#[test]
fn batched_samples_equal_single_samples() {
    // A pixel's samples traced as packets (whole, partly filled) give the same sums, bit for
    // bit, as each sample traced alone (the single-sample path). Point lookups: a sample's
    // value then does not depend on how many samples share the pixel.
    let scene = scene();
    for polarizer in [false, true] {
        let cam = camera(polarizer);
        let r = renderer(&scene, &cam, 16, 5, lcdepth_render::TextureFilter::Point);
        let mut distinct = std::collections::BTreeSet::new();
        for (col, row) in [(3, 4), (20, 15), (22, 14), (35, 25), (11, 17)] {
            for (start, end) in [(0, 16), (0, 13), (3, 12), (0, 20), (8, 40)] {
                let (sum, sq) = r.pixel_samples(0, col, row, start, end);
                let (mut one, mut one_sq) = (glam::DVec3::ZERO, 0.0);
                for i in start..end {
                    let (s, q) = r.pixel_samples(0, col, row, i, i + 1);
                    one += s;
                    one_sq += q;
                }
                assert_eq!(
                    (sum.to_array().map(f64::to_bits), sq.to_bits()),
                    (one.to_array().map(f64::to_bits), one_sq.to_bits()),
                    "pixel ({col}, {row}), samples {start}..{end}, polarizer {polarizer}"
                );
                distinct.insert(sum.x.to_bits());
            }
        }
        assert!(distinct.len() > 15, "{} distinct sums", distinct.len());
    }
}

#[test]
fn a_window_of_a_frame_has_the_frame_s_pixels() {
    // `frame_window` against the whole frame and against `pixel` (one pixel at a time, an
    // independent path through the sampler).
    let s = scene();
    let cam = camera(false);
    let r = renderer(&s, &cam, 16, 3, lcdepth_render::TextureFilter::Footprint);
    let _switch = SWITCH.lock().unwrap_or_else(|e| e.into_inner());
    lcdepth_render::simd::set_enabled(true);
    let full = r.frame(2);
    let [x0, y0, w, h] = [7, 5, 23, 11];
    let win = r.frame_window(2, [x0, y0, w, h]);
    assert_eq!((win.width, win.height), (w, h));
    for y in 0..h {
        for x in 0..w {
            let v = win.data[y * w + x];
            assert_eq!(v, full.data[(y0 + y) * full.width + x0 + x], "({x}, {y})");
            assert_eq!(v, r.pixel(2, x0 + x, y0 + y), "({x}, {y}) one by one");
        }
    }
}

#[test]
fn textured_cards_share_a_shading_class() {
    // The two textured cards differ only in their image: one class, shaded together; the
    // unlit card and glTF's default material each form their own.
    let s = scene();
    let n = s.materials.len();
    let joined: Vec<usize> = (0..n)
        .filter(|&m| s.shading_class(m) as usize != m)
        .collect();
    assert_eq!(joined.len(), 1, "{n} materials, joined {joined:?}");
    let m = joined[0];
    let first = s.shading_class(m) as usize;
    let image = |m: usize| s.materials[m].base_color_texture.map(|t| t.image);
    assert!(image(m).is_some() && image(first).is_some() && image(m) != image(first));
}
