//! Primary-ray traversal speed: `Accel::closest_f32` one ray at a time against
//! `Accel::closest_f32_packet` (16-ray packets), on the camera rays of one 640×480 frame with
//! 16 samples per pixel (the renderer's rays: Sobol' film and stop samples of the paper
//! camera, LC lens at 0 m⁻¹ as in the peer benchmark), single thread, both inside the AVX2
//! dispatch, timed row by row with the row's rays in the cache. Prints the median of several
//! repetitions of each and their ratio.
//!
//! `cargo run --release -p lcdepth-render --example packet_time -- [scene.gltf|mesh] [reps]`
//! (default scene `/work/peer/run/scene.gltf`, 7 repetitions; `mesh`: three cards at 10, 16.4
//! and 35 cm in front of a finely tessellated curved wall at ≈ 50 cm, 500 000 triangles;
//! `LCDEPTH_NO_AVX2=1`: the baseline path).

use glam::Vec3;
use glam::Vec3A;
use lcdepth_render::bvh::Accel;
use lcdepth_render::camera::RenderCamera;
use lcdepth_render::packet::PACKET_SIZE;
use lcdepth_render::sampler::{PixelSampler, concentric_disk_f32};
use lcdepth_render::scene::Triangle;
use std::path::Path;
use std::time::Instant;

/// The paper's camera with the LC lens held at 0 m⁻¹ (the peers' `--p-lc 0` frame).
fn camera() -> RenderCamera {
    RenderCamera::paper_static(0.0).expect("camera")
}

type Packet = ([[f32; PACKET_SIZE]; 3], [[f32; PACKET_SIZE]; 3]);

/// Cards and a curved wall of `n`×`n` quads in front of the default camera (world −z).
fn mesh_scene(n: usize) -> Vec<Triangle> {
    let mut tris = Vec::new();
    let mut quad = |p: [Vec3; 4]| {
        tris.push(Triangle {
            p: [p[0], p[1], p[2]],
        });
        tris.push(Triangle {
            p: [p[0], p[2], p[3]],
        });
    };
    for (x0, x1, y0, y1, z) in [
        (-0.004, 0.001, -0.003, 0.002, 0.10),
        (-0.002, 0.006, 0.0, 0.005, 0.164),
        (-0.01, 0.002, -0.012, -0.001, 0.35),
    ] {
        quad([
            Vec3::new(x0, y0, -z),
            Vec3::new(x1, y0, -z),
            Vec3::new(x1, y1, -z),
            Vec3::new(x0, y1, -z),
        ]);
    }
    // The view is ±0.037 rad wide: ±19 mm at 0.5 m.
    let wall = |i: usize, j: usize| {
        let (u, v) = (i as f32 / n as f32 - 0.5, j as f32 / n as f32 - 0.5);
        let (x, y) = (0.05 * u, 0.04 * v);
        Vec3::new(
            x,
            y,
            -(0.5 + 0.5 * y + 0.002 * (300.0 * x).sin() * (200.0 * y).cos()),
        )
    };
    for i in 0..n {
        for j in 0..n {
            quad([
                wall(i, j),
                wall(i + 1, j),
                wall(i + 1, j + 1),
                wall(i, j + 1),
            ]);
        }
    }
    tris
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .unwrap_or_else(|| "/work/peer/run/scene.gltf".into());
    let reps: usize = args.next().map_or(7, |s| s.parse().expect("reps"));
    if std::env::var_os("LCDEPTH_NO_AVX2").is_some() {
        lcdepth_render::simd::set_enabled(false);
    }
    let triangles = if path == "mesh" {
        mesh_scene(500)
    } else {
        lcdepth_render::load_gltf(Path::new(&path))
            .expect("scene")
            .triangles
    };
    // Build cost: the whole `Accel` (CWBVH + packet BVH) and the packet BVH alone.
    let t0 = Instant::now();
    let accel = &Accel::build(&triangles);
    let t_accel = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    std::hint::black_box(lcdepth_render::packet::PacketBvh::build(&triangles));
    let t_packet = t0.elapsed().as_secs_f64();
    let cam = camera();
    let fast = cam.fast();
    let (w, h) = (cam.optics.width_px, cam.optics.height_px);
    // The renderer's first batch of samples of every pixel (film.rs `samples_in`).
    let mut packets: Vec<Packet> = Vec::with_capacity(w * h);
    for row in 0..h {
        for col in 0..w {
            let sampler = PixelSampler::new(0, 0, col as u32, row as u32);
            let (cx, cy) = fast.pixel_origin(col, row);
            let u = sampler.batch::<PACKET_SIZE>(0);
            let mut film = [[0.0f32; PACKET_SIZE]; 2];
            let mut disk = [[0.0f32; PACKET_SIZE]; 2];
            for k in 0..PACKET_SIZE {
                let p = fast.film_point(cx, cy, [u[0][k], u[1][k]]);
                (film[0][k], film[1][k]) = (p.x, p.y);
                (disk[0][k], disk[1][k]) = concentric_disk_f32(u[2][k], u[3][k]);
            }
            packets.push(fast.rays(&film[0], &film[1], &disk[0], &disk[1], &[0.0; PACKET_SIZE]));
        }
    }
    let n_rays = (packets.len() * PACKET_SIZE) as f64;

    // Per-lane sums (hits, Σt) so that the bookkeeping is the same small cost for both.
    type Sums = ([u32; PACKET_SIZE], [f32; PACKET_SIZE]);
    let single = |rows: &[Packet], acc: &mut Sums| {
        lcdepth_render::simd::run(|| {
            for (o, d) in rows {
                for k in 0..PACKET_SIZE {
                    let ro = Vec3A::new(o[0][k], o[1][k], o[2][k]);
                    let rd = Vec3A::new(d[0][k], d[1][k], d[2][k]);
                    if let Some(hit) = accel.closest_f32(ro, rd) {
                        acc.0[k] += 1;
                        acc.1[k] += hit.t;
                    }
                }
            }
        })
    };
    let packet = |rows: &[Packet], acc: &mut Sums| {
        lcdepth_render::simd::run(|| {
            for (o, d) in rows {
                let h = accel.closest_f32_packet(o, d);
                for k in 0..PACKET_SIZE {
                    let hit = h.triangle[k] != u32::MAX;
                    acc.0[k] += u32::from(hit);
                    acc.1[k] += if hit { h.t[k] } else { 0.0 };
                }
            }
        })
    };

    // Agreement of the two on this frame (per lane: same triangle and same t bits).
    let mut differ = 0usize;
    for (o, d) in &packets {
        let h = accel.closest_f32_packet(o, d);
        for k in 0..PACKET_SIZE {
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

    // Timed one image row (640 packets, 123 kB) at a time, after an untimed pass over the row
    // that brings its rays into the cache: the renderer makes its rays in registers, so
    // neither method should pay for streaming 59 MB of rays from memory.
    let (mut ts, mut tp) = (Vec::new(), Vec::new());
    let (mut rs, mut rp): (Sums, Sums) = Default::default();
    for _ in 0..reps {
        let (mut s, mut p) = (0.0, 0.0);
        (rs, rp) = Default::default();
        for row in packets.chunks(w) {
            std::hint::black_box(row.iter().map(|r| r.0[0][0]).sum::<f32>());
            let t0 = Instant::now();
            single(std::hint::black_box(row), &mut rs);
            s += t0.elapsed().as_secs_f64();
            let t0 = Instant::now();
            packet(std::hint::black_box(row), &mut rp);
            p += t0.elapsed().as_secs_f64();
        }
        ts.push(s);
        tp.push(p);
    }
    let (ms, mp) = (median(ts), median(tp));
    let total = |r: &Sums| {
        (
            r.0.iter().map(|&h| h as u64).sum::<u64>(),
            r.1.iter().map(|&t| t as f64).sum::<f64>(),
        )
    };
    let (rs, rp) = (total(&rs), total(&rp));
    println!(
        "{path}: {} triangles, {} packet nodes (stack ≤ {}); {w}×{h} px × {PACKET_SIZE} rays = {n_rays} rays, \
         {} hits; AVX2 path: {}; {reps} repetitions, median",
        accel.len(),
        accel.packet().node_count(),
        accel.packet().stack_need(),
        rs.0,
        lcdepth_render::simd::active(),
    );
    println!(
        "build: Accel {:.3} s, of which the packet BVH {:.3} s",
        t_accel, t_packet
    );
    println!(
        "closest_f32    (1 ray):  {:.3} s, {:.2} Mrays/s, {:.1} ns/ray",
        ms,
        n_rays / ms / 1e6,
        ms / n_rays * 1e9
    );
    println!(
        "closest_f32_packet ({PACKET_SIZE} rays): {:.3} s, {:.2} Mrays/s, {:.1} ns/ray",
        mp,
        n_rays / mp / 1e6,
        mp / n_rays * 1e9
    );
    println!(
        "ratio (closest_f32 time / closest_f32_packet time): {:.2}×; lanes that differ: {differ}; \
         hits {} vs {}, Σt {:.6} vs {:.6}",
        ms / mp,
        rs.0,
        rp.0,
        rs.1,
        rp.1
    );
}
