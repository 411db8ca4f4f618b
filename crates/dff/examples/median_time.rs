//! Times the joint weighted median filter ([`lcdepth_dff::median`]) on a synthetic w × h depth
//! map: `cargo run --release -p lcdepth-dff --example median_time -- [W H RADIUS REPEATS]`.
use std::time::Instant;

fn main() {
    let a: Vec<usize> = std::env::args()
        .skip(1)
        .map(|s| s.parse().expect("integer"))
        .collect();
    let (w, h, r, reps) = (
        a.first().copied().unwrap_or(640),
        a.get(1).copied().unwrap_or(480),
        a.get(2).copied().unwrap_or(5),
        a.get(3).copied().unwrap_or(5),
    );
    let tex = lcdepth_dff::synth::texture(w, h, 3);
    let depth: Vec<f32> = (0..w * h)
        .map(|i| ((i % w) as f32 / w as f32 * 30.0 + tex[i] / 64.0).floor())
        .collect();
    let conf: Vec<f32> = tex.iter().map(|v| v / 255.0).collect();
    let mut best = f64::INFINITY;
    let mut sum = 0.0f64;
    for _ in 0..reps {
        let t = Instant::now();
        let out = lcdepth_dff::median::weighted_median(w, h, &depth, &tex, &conf, r, 10.0);
        best = best.min(t.elapsed().as_secs_f64());
        sum += out.iter().map(|&v| v as f64).sum::<f64>();
    }
    println!(
        "{w}×{h}, r = {r}: best of {reps} {:.1} ms ({:.2} ns per window pixel; checksum {sum})",
        best * 1e3,
        best * 1e9 / (w * h * (2 * r + 1) * (2 * r + 1)) as f64
    );
}
