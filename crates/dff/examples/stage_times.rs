//! Times each per-frame stage of the paper pipeline on a folder of PNG frames (profiling aid),
//! for the float path and for the exact integer path that 8-bit gray frames take, with the AVX2
//! kernels forbidden and allowed (see `lcdepth_dff::simd`).
//! `cargo run --release -p lcdepth-dff --example stage_times -- DIR`
use lcdepth_dff::focus::FocusScratch;
use lcdepth_dff::guided::GfScratch;
use lcdepth_dff::input::{ImageFolder, load_frame};
use lcdepth_dff::{FocusMeasure, GuidedFilter, GuidedFilterParams};
use std::time::Instant;

fn main() {
    let dir = std::env::args().nth(1).expect("usage: stage_times DIR");
    let folder = ImageFolder::from_dir(std::path::Path::new(&dir)).expect("open");
    let t = Instant::now();
    let frames: Vec<_> = folder
        .files()
        .iter()
        .map(|f| load_frame(f).expect("decode"))
        .collect();
    let t_dec = t.elapsed().as_secs_f64();
    let (w, h) = (frames[0].width, frames[0].height);
    let mut gray = Vec::new();
    let mut fm = vec![0.0; w * h];
    let mut q = vec![0.0; w * h];
    let mut sums = vec![0u16; w * h];
    let params = GuidedFilterParams {
        eps: GuidedFilterParams::paper().eps * 255.0 * 255.0,
        ..GuidedFilterParams::paper()
    };
    let gf = GuidedFilter::new(w, h, params);
    let m = FocusMeasure::paper();
    let (mut t_fm, mut t_gf, mut t_fm8, mut t_gf8);
    let mut fs = FocusScratch::default();
    let mut gs = GfScratch::default();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    for simd in [false, true] {
        lcdepth_dff::simd::set_enabled(simd);
        (t_fm, t_gf, t_fm8, t_gf8) = (0.0, 0.0, 0.0, 0.0);
        pool.install(|| {
            for f in &frames {
                f.gray_into(&mut gray);
                let bytes: Vec<u8> = gray.iter().map(|&v| v as u8).collect();
                let t = Instant::now();
                m.compute(&gray, w, h, &mut fm, &mut fs);
                t_fm += t.elapsed().as_secs_f64();
                let t = Instant::now();
                gf.filter_gray(&gray, &fm, &mut q, &mut gs);
                t_gf += t.elapsed().as_secs_f64();
                let t = Instant::now();
                let n = m.compute_u8_sums(&bytes, w, h, &mut sums, &mut fs);
                t_fm8 += t.elapsed().as_secs_f64();
                let n = n.expect("integer form of the paper's measure");
                let t = Instant::now();
                gf.filter_gray_u8(&bytes, &sums, 1.0 / n as f64, &mut q, &mut gs);
                t_gf8 += t.elapsed().as_secs_f64();
            }
        });
        println!(
            "{} frames, 1 thread, AVX2 {}: decode {t_dec:.3} s; float path FM {t_fm:.3} s, \
         GF {t_gf:.3} s; 8-bit integer path FM {t_fm8:.3} s, GF {t_gf8:.3} s",
            frames.len(),
            if lcdepth_dff::simd::active() {
                "on"
            } else {
                "off"
            },
        );
    }
}
