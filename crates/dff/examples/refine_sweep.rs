//! Sweeps the refinement's λ and radius on a folder of frames with a ground-truth frame-index
//! map (`true_index.npy`, float32 H×W), printing the mean absolute error in frames.
//! `cargo run --release -p lcdepth-dff --example refine_sweep -- DIR FOCUS.csv`
use lcdepth_dff::input::open_folder;
use lcdepth_dff::{DffParams, RefineParams, solve};
use std::path::Path;

fn main() {
    let mut args = std::env::args().skip(1);
    let dir = args.next().expect("usage: refine_sweep DIR FOCUS.csv");
    let csv = args.next().expect("usage: refine_sweep DIR FOCUS.csv");
    let input = open_folder(Path::new(&dir), Path::new(&csv)).expect("open");
    let tp = Path::new(&dir).join("true_index.npy");
    let (_, truth) = lcdepth_io::npy::read_npy_f32(&tp).expect("true_index.npy");
    let mae = |d: &[f32]| {
        d.iter()
            .zip(&truth)
            .map(|(a, b)| (a - b).abs() as f64)
            .sum::<f64>()
            / d.len() as f64
    };
    for pipeline in ["paper", "refined"] {
        let mut p = if pipeline == "paper" {
            DffParams::paper()
        } else {
            DffParams::refined()
        };
        p.refine = None;
        let r = solve(&input.frames, &input.calibration, &p, &mut |_| {}).expect("solve");
        println!("{pipeline}: no refinement MAE {:.3}", mae(&r.depth_index));
        for radius in [1usize, 2, 4] {
            for lambda in [0.3, 0.1, 0.03, 0.01] {
                p.refine = Some(RefineParams {
                    lambda,
                    radius,
                    ..RefineParams::default()
                });
                let r = solve(&input.frames, &input.calibration, &p, &mut |_| {}).expect("solve");
                let s = r.refine.expect("refined");
                println!(
                    "{pipeline}: r {radius} λ {lambda:<5} MAE {:.3}  ({} it, {:.3} s)",
                    mae(&r.depth_index),
                    s.iterations,
                    r.timing.refine_s
                );
            }
        }
    }
}
