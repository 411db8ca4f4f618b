//! Defocus in wave optics, and the approximation the renderer makes.
//!
//! The renderer forms a defocused image by ray tracing (geometric blur: a uniform disk of
//! diameter `c`, [`crate::LensSystem::blur_diameter`]) and then convolves it with the in-focus
//! diffraction PSF ([`crate::psf`]). Exactly, defocus is a quadratic phase `W020·ρ²` across the
//! pupil; a ray leaving the pupil edge then misses the image point by `4·N_w·W020` (length
//! units), so a geometric blur of diameter `c` corresponds to
//!
//! `W020 = c / (8·N_w·λ)` waves.
//!
//! For a rotationally symmetric pupil (defocus and primary spherical aberration only) the exact
//! PSF is a one-dimensional Hankel transform, which this module evaluates by quadrature. The
//! test compares edge-spread functions of the two over the focal sweep.

use std::f64::consts::PI;

/// The defocus coefficient `W020` (waves at the pupil edge) equivalent to a geometric blur
/// diameter `c` (m) at working f-number `n_w` and wavelength `lambda` (m).
pub fn w020_for_blur(c: f64, n_w: f64, lambda: f64) -> f64 {
    c / (8.0 * n_w * lambda)
}

/// Bessel J0 by its integral representation `(1/π)∫₀^π cos(x·sin τ) dτ` (trapezoid on a
/// periodic integrand: exponentially convergent).
pub fn bessel_j0(x: f64) -> f64 {
    let n = 48 + (x.abs() * 1.5) as usize;
    let h = PI / n as f64;
    let mut s = 0.5 * (1.0 + (x * PI.sin()).cos());
    for i in 1..n {
        s += (x * (i as f64 * h).sin()).cos();
    }
    s * h / PI
}

/// The exact PSF of a circular pupil with defocus `w020` and primary spherical aberration
/// `w040` (both waves, as `W·ρ²` and `W·ρ⁴`), at radii `r` (m) on the sensor, for working
/// f-number `n_w` and wavelength `lambda`. Intensities are normalised to the aberration-free
/// peak (so the value at r = 0 is the Strehl ratio).
pub fn radial_psf(r: &[f64], w020: f64, w040: f64, n_w: f64, lambda: f64) -> Vec<f64> {
    // Enough pupil samples for ≥ 16 per wave of the phase gradient at the edge.
    let grad = 2.0 * w020.abs() + 4.0 * w040.abs();
    let m = ((grad * 16.0) as usize).max(400);
    let h = 1.0 / m as f64;
    // Midpoint rule on ρ ∈ [0, 1]; the aberration-free peak is ∫ 2ρ dρ = 1.
    let rho: Vec<f64> = (0..m).map(|i| (i as f64 + 0.5) * h).collect();
    let phase: Vec<(f64, f64)> = rho
        .iter()
        .map(|&p| {
            let w = 2.0 * PI * (w020 * p * p + w040 * p.powi(4));
            (w.cos(), w.sin())
        })
        .collect();
    r.iter()
        .map(|&ri| {
            let v = PI * ri / (lambda * n_w);
            let (mut re, mut im) = (0.0, 0.0);
            for (k, &p) in rho.iter().enumerate() {
                let j = bessel_j0(v * p) * 2.0 * p * h;
                re += j * phase[k].0;
                im += j * phase[k].1;
            }
            re * re + im * im
        })
        .collect()
}

/// Line-spread function from a radial PSF sampled at `r[i] = i·dr`: `LSF(x) = ∫ p(√(x²+y²)) dy`,
/// at `x = i·dr` for `i` in `0..n`, by the trapezoid rule with linear interpolation of `p`.
pub fn lsf_from_radial(p: &[f64], dr: f64, n: usize) -> Vec<f64> {
    let interp = |r: f64| {
        let t = r / dr;
        let i = t.floor() as usize;
        if i + 1 >= p.len() {
            return 0.0;
        }
        let f = t - i as f64;
        p[i] * (1.0 - f) + p[i + 1] * f
    };
    let ny = p.len();
    (0..n)
        .map(|ix| {
            let x = ix as f64 * dr;
            let mut s = 0.5 * interp(x);
            for iy in 1..ny {
                let y = iy as f64 * dr;
                s += interp((x * x + y * y).sqrt());
            }
            2.0 * s * dr
        })
        .collect()
}

/// Edge-spread function (0 → 1) of a symmetric LSF given on `x ≥ 0` at spacing `dx`, returned
/// at `x = −(n−1)·dx … (n−1)·dx`.
pub fn esf_from_lsf(lsf_half: &[f64]) -> Vec<f64> {
    let n = lsf_half.len();
    let full: Vec<f64> = (0..2 * n - 1)
        .map(|i| lsf_half[(i as isize - (n as isize - 1)).unsigned_abs()])
        .collect();
    let total: f64 = full.iter().sum();
    let mut acc = 0.0;
    full.iter()
        .map(|v| {
            acc += v;
            (acc - 0.5 * v) / total
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn j0_matches_known_values() {
        // Abramowitz & Stegun table 9.1.
        for (x, j) in [
            (0.0, 1.0),
            (1.0, 0.765_197_686_6),
            (2.404_825_557_7, 0.0),
            (5.0, -0.177_596_771_3),
            (10.0, -0.245_935_764_5),
        ] {
            assert!(
                (bessel_j0(x) - j).abs() < 1e-9,
                "J0({x}) = {}",
                bessel_j0(x)
            );
        }
    }

    #[test]
    fn focused_radial_psf_is_airy_and_strehl_is_marechal() {
        let (n_w, lam) = (14.25, 550e-9);
        let zero = 1.22 * lam * n_w;
        let p = radial_psf(&[0.0, zero], 0.0, 0.0, n_w, lam);
        assert!((p[0] - 1.0).abs() < 1e-9 && p[1] < 1e-6, "{p:?}");
        // Balanced spherical W040 with W020 = −W040 has RMS W040/(6√5).
        let w040 = 0.2;
        let rms = w040 / (6.0 * 5f64.sqrt());
        let s = radial_psf(&[0.0], -w040, w040, n_w, lam)[0];
        assert!((s - (-(2.0 * PI * rms).powi(2)).exp()).abs() < 0.01, "{s}");
    }

    /// The renderer's approximation (geometric defocus disk ⊛ in-focus diffraction PSF) against
    /// the exact wave-optics defocus PSF, over blur diameters from 0 to 40 pixels.
    #[test]
    fn geometric_blur_convolved_with_airy_matches_wave_defocus() {
        let (n_w, lam, pitch) = (14.25, 550e-9, 2.2e-6);
        let dr = pitch / 8.0;
        let n_half = 8 * 40; // ±40 px
        let radii: Vec<f64> = (0..2 * n_half).map(|i| i as f64 * dr).collect();
        let focused = radial_psf(&radii, 0.0, 0.0, n_w, lam);
        let lsf_airy = lsf_from_radial(&focused, dr, 2 * n_half);
        let mut worst = 0.0f64;
        for c_px in [0.0, 1.0, 2.0, 4.0, 8.0, 16.0, 30.0] {
            let c = c_px * pitch;
            let exact = radial_psf(&radii, w020_for_blur(c, n_w, lam), 0.0, n_w, lam);
            let esf_exact = esf_from_lsf(&lsf_from_radial(&exact, dr, n_half));
            // LSF of a uniform disk of radius R: ∝ √(R² − x²), convolved with the Airy LSF.
            let rad = 0.5 * c;
            let approx_half: Vec<f64> = (0..n_half)
                .map(|i| {
                    let x = i as f64 * dr;
                    if rad < dr {
                        return lsf_airy[i];
                    }
                    let k = (rad / dr).ceil() as isize;
                    (-k..=k)
                        .map(|j| {
                            let xd = j as f64 * dr;
                            let w = (rad * rad - xd * xd).max(0.0).sqrt();
                            let xi = (x - xd).abs() / dr;
                            let l = if (xi as usize) < lsf_airy.len() {
                                lsf_airy[xi.round() as usize]
                            } else {
                                0.0
                            };
                            w * l
                        })
                        .sum::<f64>()
                })
                .collect();
            let esf_approx = esf_from_lsf(&approx_half);
            let err = esf_exact
                .iter()
                .zip(&esf_approx)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            worst = worst.max(err);
            eprintln!("blur {c_px} px: max |ΔESF| = {err:.4}");
            // Measured: 0.002 at 1 px, 0.008 at 2 px, 0.029 at 4 px, 0.070 at 8 px (the worst:
            // Fresnel structure of the defocused pupil), falling to 0.040 at 30 px as geometric
            // optics takes over.
            let bound = if c_px <= 2.0 { 0.01 } else { 0.08 };
            assert!(err < bound, "blur {c_px} px: max |ΔESF| = {err}");
        }
        eprintln!("max |ΔESF| over the sweep: {worst:.4}");
    }
}
