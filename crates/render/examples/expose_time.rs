//! Times the sensor model ([`SensorPipeline::expose`]) of the default camera on a 640×480
//! radiance ramp and prints a hash of the digitised values (for checking that a change to
//! the sensor code leaves every value unchanged).
//!
//! `cargo run --release -p lcdepth-render --example expose_time -- [reps]`
//! (`LCDEPTH_NO_AVX2=1`: the baseline path, which must print the same hash).

use glam::Vec3;
use lcdepth_optics::CameraConfig;
use lcdepth_render::film::RadianceImage;
use lcdepth_render::formation::SensorPipeline;
use std::time::Instant;

fn main() {
    let reps: usize = std::env::args()
        .nth(1)
        .map_or(5, |s| s.parse().expect("reps"));
    if std::env::var_os("LCDEPTH_NO_AVX2").is_some() {
        lcdepth_render::simd::set_enabled(false);
    }
    let cam = CameraConfig::default().build().expect("default camera");
    let (w, h) = (cam.width_px, cam.height_px);
    let sensor = SensorPipeline::new(&cam, 0.8, 0).expect("sensor");
    // Radiance 0 … 1.25 (past saturation) over the columns, a colour tilt over the rows.
    let data = (0..w * h)
        .map(|p| {
            let (x, y) = ((p % w) as f32 / w as f32, (p / w) as f32 / h as f32);
            Vec3::new(1.25 * x, 1.25 * x * (0.5 + 0.5 * y), 0.02 + x * 0.8)
        })
        .collect();
    let img = RadianceImage {
        width: w,
        height: h,
        data,
    };
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for rep in 0..reps {
        let t0 = Instant::now();
        let frame = std::hint::black_box(sensor.expose(&img, rep as u64, true));
        let dt = t0.elapsed().as_secs_f64();
        for &v in &frame.data {
            hash = (hash ^ v as u64).wrapping_mul(0x0000_0100_0000_01b3);
        }
        println!(
            "{w}×{h}×{}: {:.1} ms ({} threads, AVX2 path: {})",
            frame.channels,
            dt * 1e3,
            rayon::current_num_threads(),
            lcdepth_render::simd::active()
        );
    }
    println!("hash {hash:016x}");
}
