//! Times each per-frame stage of the paper pipeline on a folder of PNG frames (profiling aid).
//! `cargo run --release -p lcdepth-dff --example stage_times -- DIR`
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
    let gf = GuidedFilter::new(w, h, GuidedFilterParams::paper());
    let (mut t_fm, mut t_gf) = (0.0, 0.0);
    let mut fs = Default::default();
    let mut gs = GfScratch::default();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    pool.install(|| {
        for f in &frames {
            f.gray_into(&mut gray);
            let t = Instant::now();
            FocusMeasure::paper().compute(&gray, w, h, &mut fm, &mut fs);
            t_fm += t.elapsed().as_secs_f64();
            let g: Vec<f32> = gray.iter().map(|v| v / 255.0).collect();
            let t = Instant::now();
            gf.filter_gray(&g, &fm, &mut q, &mut gs);
            t_gf += t.elapsed().as_secs_f64();
        }
    });
    println!(
        "{} frames: decode {t_dec:.3} s, FM {t_fm:.3} s, GF {t_gf:.3} s (1 thread)",
        frames.len()
    );
}
