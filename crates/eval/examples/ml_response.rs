//! What the paper's ML focus measure (eq. 5, thresholds T1 = 20, T2 = 230 in 8-bit units) can
//! see through the paper's optics: the in-focus response of the second difference to sinusoids
//! and bar patterns on the sensor, from the optics crate's pixel-integrated in-focus PSF
//! (diffraction of the exit pupil + the LC lens's residual aberration), unbinned (2.2 µm) and
//! binned 2 × 2 (4.4 µm).
//!
//! `cargo run --release -p lcdepth-eval --example ml_response [-- CONTRAST_DN [KERNEL.txt]]`
//!
//! CONTRAST_DN is the peak-to-peak signal of the printed pattern on the sensor before blur
//! (default 200 DN: black ink on white card under the default exposure, 0.8 of full scale for a
//! white diffuser). For a sinusoid of amplitude A = CONTRAST_DN / 2 at f cycles/px the second
//! difference along x has amplitude `4·A·sin²(π f)·MTF(f)`; ML adds the x and y terms.
//! KERNEL.txt, if given, receives the unbinned pixel kernel (one row of the kernel per line).

use lcdepth_optics::psf::{PixelPsf, pixel_psf};
use lcdepth_optics::{Camera, Meters, Seconds};

/// MTF of a pixel kernel along x at `f` cycles/px (its discrete-time Fourier transform; the
/// kernel is symmetric, so the cosine sum).
fn mtf_x(k: &PixelPsf, f: f64) -> f64 {
    let r = k.radius_px as isize;
    let side = k.size();
    let mut s = 0.0;
    for y in 0..side {
        for x in 0..side {
            let dx = x as isize - r;
            s += k.data[y * side + x] * (2.0 * std::f64::consts::PI * f * dx as f64).cos();
        }
    }
    s
}

/// Largest |second difference along x| of the blurred image of vertical bars (`width_px`
/// dark, `width_px` light, on the pixel grid) of peak-to-peak `contrast`.
fn bars_second_diff(k: &PixelPsf, width_px: usize, contrast: f64) -> f64 {
    let n = 256usize;
    let period = 2 * width_px;
    let row: Vec<f64> = (0..n)
        .map(|x| {
            if (x % period) < width_px {
                0.0
            } else {
                contrast
            }
        })
        .collect();
    // The line-spread function: the kernel summed over its rows.
    let r = k.radius_px as isize;
    let side = k.size();
    let lsf: Vec<f64> = (0..side)
        .map(|x| (0..side).map(|y| k.data[y * side + x]).sum())
        .collect();
    let img: Vec<f64> = (0..n as isize)
        .map(|x| {
            (-r..=r)
                .map(|d| lsf[(d + r) as usize] * row[(x - d).rem_euclid(n as isize) as usize])
                .sum()
        })
        .collect();
    (r as usize + 1..n - r as usize - 1)
        .map(|x| (2.0 * img[x] - img[x - 1] - img[x + 1]).abs())
        .fold(0.0, f64::max)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let contrast: f64 = match std::env::args().nth(1) {
        Some(s) => s.parse()?,
        None => 200.0,
    };
    let kernel_out = std::env::args().nth(2);
    let cam = Camera::paper();
    let t_mid = Seconds(0.5 * cam.transient.duration.0);
    let lambda = Meters(550e-9);
    let pupil = cam.pupil_at(t_mid, lambda).ok_or("no exit pupil")?;
    let n_w = pupil.working_f_number();
    let cutoff_cyc_per_mm = 1.0 / (lambda.0 * n_w) * 1e-3;
    let airy_um = cam.system.airy_diameter(lambda).ok_or("no exit pupil")?.0 * 1e6;
    println!(
        "exit pupil: working f-number {n_w:.2}; incoherent cut-off 1/(λN) = {cutoff_cyc_per_mm:.1} cyc/mm at 550 nm; Airy disk (first zero) {airy_um:.2} µm"
    );
    println!(
        "pattern contrast {contrast} DN peak to peak (A = {} DN)\n",
        contrast / 2.0
    );
    for (label, pitch_m) in [("unbinned 2.2 µm", 2.2e-6), ("binned 2×2, 4.4 µm", 4.4e-6)] {
        let mut s = cam.psf_sampling();
        s.pixel_pitch_m = pitch_m;
        let k = pixel_psf(&pupil, &s)?;
        if let (Some(path), true) = (&kernel_out, pitch_m == 2.2e-6) {
            let side = k.size();
            let text: String = k
                .data
                .chunks(side)
                .map(|row| {
                    let r: Vec<String> = row.iter().map(|v| format!("{v:.6e}")).collect();
                    r.join(" ") + "\n"
                })
                .collect();
            std::fs::write(path, text)?;
        }
        let fc_px = cutoff_cyc_per_mm * 1e3 * pitch_m;
        println!(
            "## {label}: cut-off {fc_px:.3} cyc/px (period {:.2} px), Airy disk {:.1} px, in-focus kernel centre {:.3}",
            1.0 / fc_px,
            airy_um * 1e-6 / pitch_m,
            k.data[k.data.len() / 2]
        );
        println!(
            "period (px) | MTF | 2nd diff, one direction (DN) | ML of a 2-D pattern (x + y, DN)"
        );
        for period in [2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0, 12.0, 16.0, 24.0] {
            let f: f64 = 1.0 / period;
            let m = mtf_x(&k, f);
            let d2 = 4.0 * 0.5 * contrast * (std::f64::consts::PI * f).sin().powi(2) * m;
            println!("{period:>5} | {m:.3} | {d2:6.1} | {:6.1}", 2.0 * d2);
        }
        println!("bar width (px) | largest |2nd diff| of bars (DN)");
        for w in [1usize, 2, 3, 4, 5, 6, 8] {
            println!("{w:>3} | {:6.1}", bars_second_diff(&k, w, contrast));
        }
        println!();
    }
    Ok(())
}
