//! Times [`lcdepth_dff::solve`] on a stack folder (profiling aid; only this crate is built):
//! the frame loop of the paper pipeline without refinement, as `lcdepth solve --no-refine`
//! runs it, at a given thread count, and prints a hash of the depth labels, the confidence and
//! the AIF (to compare builds and thread counts).
//! `cargo run --release -p lcdepth-dff --example solve_time -- STACK [THREADS] [REPEATS] [PRESET]`
//! (PRESET: `paper`, the default, or `refined`; both without refinement).
use lcdepth_dff::DffParams;
use lcdepth_dff::input::open_stack_json;
use std::hash::{Hash, Hasher};
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let dir = args
        .next()
        .expect("usage: solve_time STACK [THREADS] [REPEATS] [PRESET]");
    let threads: usize = args.next().map_or(1, |s| s.parse().expect("threads"));
    let repeats: usize = args.next().map_or(1, |s| s.parse().expect("repeats"));
    let mut params = match args.next().as_deref() {
        None | Some("paper") => DffParams::paper(),
        Some("refined") => DffParams::refined(),
        Some(other) => panic!("unknown preset {other}"),
    };
    params.refine = None;
    let stack = open_stack_json(std::path::Path::new(&dir)).expect("open stack");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    for _ in 0..repeats {
        let t = Instant::now();
        let r = pool
            .install(|| lcdepth_dff::solve(&stack.frames, &stack.calibration, &params, &mut |_| {}))
            .expect("solve");
        let wall = t.elapsed().as_secs_f64();
        let mut h = std::collections::hash_map::DefaultHasher::new();
        r.label_initial.hash(&mut h);
        r.label_aggregated.hash(&mut h);
        for v in r
            .confidence
            .iter()
            .flatten()
            .chain(&r.depth_index)
            .chain(&r.aif.data)
        {
            v.to_bits().hash(&mut h);
        }
        println!(
            "{} × {}×{} px, {threads} thread(s): solve {wall:.3} s (frames {:.3} s), hash {:016x}",
            stack.frames.files().len(),
            r.width,
            r.height,
            r.timing.frames_s,
            h.finish()
        );
    }
}
