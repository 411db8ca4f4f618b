//! Primary-ray traversal speed: `Accel::closest_f32` one ray at a time against
//! `Accel::closest_f32_x8` (8-ray packets), on the camera rays of one 640×480 frame with
//! 8 samples per pixel (the renderer's rays: Sobol' film and stop samples of the paper
//! camera, LC lens at 0 m⁻¹ as in the peer benchmark), single thread, both inside the AVX2
//! dispatch. Prints the median of several repetitions of each and their ratio.
//!
//! `cargo run --release -p lcdepth-render --example packet_time -- [scene.gltf] [reps]`
//! (default scene `/work/peer/run/scene.gltf`, 5 repetitions; `LCDEPTH_NO_AVX2=1`: the
//! baseline path).

use glam::Vec3A;
use lcdepth_optics::CameraConfig;
use lcdepth_render::camera::{CameraPose, RenderCamera};
use lcdepth_render::packet::LANES;
use lcdepth_render::sampler::{PixelSampler, concentric_disk_f32};
use std::path::Path;
use std::time::Instant;

/// The paper's camera with the LC lens held at 0 m⁻¹ (the peer benchmark's camera).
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

type Packet = ([[f32; LANES]; 3], [[f32; LANES]; 3]);

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .unwrap_or_else(|| "/work/peer/run/scene.gltf".into());
    let reps: usize = args.next().map_or(5, |s| s.parse().expect("reps"));
    if std::env::var_os("LCDEPTH_NO_AVX2").is_some() {
        lcdepth_render::simd::set_enabled(false);
    }
    let scene = lcdepth_render::load_gltf(Path::new(&path)).expect("scene");
    let accel = &scene.accel;
    let cam = camera();
    let fast = cam.fast();
    let (w, h) = (cam.optics.width_px, cam.optics.height_px);
    // The renderer's first batch of 8 samples of every pixel (film.rs `samples_in`).
    let mut packets: Vec<Packet> = Vec::with_capacity(w * h);
    for row in 0..h {
        for col in 0..w {
            let sampler = PixelSampler::new(0, 0, col as u32, row as u32);
            let (cx, cy) = fast.pixel_origin(col, row);
            let u = sampler.batch::<LANES>(0);
            let mut film = [[0.0f32; LANES]; 2];
            let mut disk = [[0.0f32; LANES]; 2];
            for k in 0..LANES {
                let p = fast.film_point(cx, cy, [u[0][k], u[1][k]]);
                (film[0][k], film[1][k]) = (p.x, p.y);
                (disk[0][k], disk[1][k]) = concentric_disk_f32(u[2][k], u[3][k]);
            }
            let rays = fast.rays(&film[0], &film[1], &disk[0], &disk[1], &[0.0; LANES]);
            let mut o = [[0.0f32; LANES]; 3];
            let mut d = [[0.0f32; LANES]; 3];
            for (k, (ro, rd)) in rays.iter().enumerate() {
                for a in 0..3 {
                    (o[a][k], d[a][k]) = (ro[a], rd[a]);
                }
            }
            packets.push((o, d));
        }
    }
    let n_rays = (packets.len() * LANES) as f64;

    let single = || {
        lcdepth_render::simd::run(|| {
            let mut hits = 0usize;
            let mut sum = 0.0f64;
            for (o, d) in &packets {
                for k in 0..LANES {
                    let ro = Vec3A::new(o[0][k], o[1][k], o[2][k]);
                    let rd = Vec3A::new(d[0][k], d[1][k], d[2][k]);
                    if let Some(hit) = accel.closest_f32(ro, rd) {
                        hits += 1;
                        sum += hit.t as f64;
                    }
                }
            }
            (hits, sum)
        })
    };
    let packet = || {
        lcdepth_render::simd::run(|| {
            let mut hits = 0usize;
            let mut sum = 0.0f64;
            for (o, d) in &packets {
                let h = accel.closest_f32_x8(o, d);
                for k in 0..LANES {
                    if h.triangle[k] != u32::MAX {
                        hits += 1;
                        sum += h.t[k] as f64;
                    }
                }
            }
            (hits, sum)
        })
    };

    // Agreement of the two on this frame (per lane: same triangle and same t bits).
    let mut differ = 0usize;
    for (o, d) in &packets {
        let h = accel.closest_f32_x8(o, d);
        for k in 0..LANES {
            let ro = Vec3A::new(o[0][k], o[1][k], o[2][k]);
            let rd = Vec3A::new(d[0][k], d[1][k], d[2][k]);
            let same = match (h.lane(k), accel.closest_f32(ro, rd)) {
                (Some(a), Some(b)) => a.triangle == b.triangle && a.t.to_bits() == b.t.to_bits(),
                (None, None) => true,
                _ => false,
            };
            differ += usize::from(!same);
        }
    }

    let (mut ts, mut tp) = (Vec::new(), Vec::new());
    let (mut rs, mut rp) = ((0, 0.0), (0, 0.0));
    for _ in 0..reps {
        let t0 = Instant::now();
        rs = std::hint::black_box(single());
        ts.push(t0.elapsed().as_secs_f64());
        let t0 = Instant::now();
        rp = std::hint::black_box(packet());
        tp.push(t0.elapsed().as_secs_f64());
    }
    let (ms, mp) = (median(ts), median(tp));
    println!(
        "{path}: {} triangles, {} packet nodes; {w}×{h} px × {LANES} rays = {n_rays} rays, \
         {} hits; AVX2 path: {}; {reps} repetitions, median",
        accel.len(),
        accel.packet().node_count(),
        rs.0,
        lcdepth_render::simd::active(),
    );
    println!(
        "closest_f32    (1 ray):  {:.3} s, {:.2} Mrays/s, {:.1} ns/ray",
        ms,
        n_rays / ms / 1e6,
        ms / n_rays * 1e9
    );
    println!(
        "closest_f32_x8 (8 rays): {:.3} s, {:.2} Mrays/s, {:.1} ns/ray",
        mp,
        n_rays / mp / 1e6,
        mp / n_rays * 1e9
    );
    println!(
        "ratio (closest_f32 time / closest_f32_x8 time): {:.2}×; lanes that differ: {differ}; \
         hits {} vs {}, Σt {:.6} vs {:.6}",
        ms / mp,
        rs.0,
        rp.0,
        rs.1,
        rp.1
    );
}
