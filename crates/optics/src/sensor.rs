//! The image sensor's radiometry and noise, after the EMVA 1288 linear camera model.
//!
//! Radiance reaching a pixel through the exit pupil gives an irradiance `E = π·L/(4·N_w²)`
//! (paraxial, on-axis; the cos⁴ falloff is below 0.1 % over this camera's 1.4° half-field).
//! In an exposure `t` a pixel of area `A` collects `E·A·t/(h·c/λ)` photons, of which a fraction
//! η (the quantum efficiency) become electrons. The electrons are Poisson distributed (shot
//! noise), to which dark current (also Poisson) and photo-response non-uniformity (PRNU, a
//! fixed per-pixel gain) add; the signal saturates at the full-well capacity. Dark-signal
//! non-uniformity (DSNU) is a fixed per-pixel offset added after the shot noise. The read-out
//! adds Gaussian read noise σ_d (e⁻), a conversion gain K (DN/e⁻) and a black level, applies
//! the output gamma to the analogue value and quantises once to `bit_depth` bits:
//!
//! `y = K·(min(n_e, full_well) + d_dsnu + n_read) + black`,
//! `out = round(max·(clamp(y, 0, max)/max)^(1/gamma))`, `max = 2^bits − 1`
//!
//! so that (gamma 1) the temporal variance is `σ_y² = K²σ_d² + σ_q² + K·(μ_y − μ_y.dark)`,
//! with `σ_q² = 1/12 DN²` (EMVA 1288 eq. 8), which the photon-transfer test inverts; the DSNU
//! is in the spatial variance only.
//!
//! Random numbers come from the caller (a function returning uniform `[0, 1)` values), so the
//! renderer keeps its per-pixel determinism.

use crate::error::{OpticsError, Result};
use serde::{Deserialize, Serialize};

/// Planck constant (J·s).
pub const PLANCK_J_S: f64 = 6.626_070_15e-34;
/// Speed of light (m/s).
pub const SPEED_OF_LIGHT_M_S: f64 = 299_792_458.0;

/// Energy of one photon of wavelength `lambda_m` (J): `h·c/λ`.
pub fn photon_energy_j(lambda_m: f64) -> f64 {
    PLANCK_J_S * SPEED_OF_LIGHT_M_S / lambda_m
}

/// Image-plane irradiance (W/m²) from scene radiance `radiance` (W/(m²·sr)) through a pupil of
/// working f-number `n_w`: `E = π·L/(4·N_w²)`.
pub fn irradiance_from_radiance(radiance: f64, n_w: f64) -> f64 {
    std::f64::consts::PI * radiance / (4.0 * n_w * n_w)
}

/// Mean photo-electrons collected by a pixel of area `pixel_area_m2` in `exposure_s` under
/// irradiance `irradiance_w_m2` at wavelength `lambda_m` with quantum efficiency `qe`.
pub fn mean_electrons(
    irradiance_w_m2: f64,
    pixel_area_m2: f64,
    exposure_s: f64,
    lambda_m: f64,
    qe: f64,
) -> f64 {
    qe * irradiance_w_m2 * pixel_area_m2 * exposure_s / photon_energy_j(lambda_m)
}

/// Colour layout of the sensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ColorMode {
    /// Three full-resolution channels (an idealised colour sensor).
    Rgb,
    /// One channel: each pixel counts the photons of all three bands ([`band_electrons`]).
    Mono,
    /// An RGGB Bayer mosaic, demosaicked bilinearly into RGB.
    BayerRggb,
}

/// The sensor's radiometric and noise parameters, in physical units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SensorModel {
    /// Quantum efficiency η (electrons per photon).
    pub quantum_efficiency: f64,
    /// Full-well capacity (e⁻).
    pub full_well_e: f64,
    /// Read noise σ_d (e⁻ RMS).
    pub read_noise_e: f64,
    /// Conversion gain K (DN per e⁻).
    pub gain_dn_per_e: f64,
    /// Bits per sample after quantisation.
    pub bit_depth: u32,
    /// Black level added before quantisation (DN).
    pub black_level_dn: f64,
    /// Dark current (e⁻/s).
    pub dark_current_e_per_s: f64,
    /// PRNU: RMS relative gain variation between pixels (fraction).
    pub prnu: f64,
    /// DSNU: RMS dark-signal variation between pixels (e⁻).
    pub dsnu_e: f64,
    /// Output gamma: the stored value is `round(max·(y/max)^(1/gamma))` of the analogue
    /// value y; 1 is linear.
    pub gamma: f64,
    /// Apply temporal noise (shot, dark, read); off gives the noise-free mean.
    pub noise: bool,
}

impl SensorModel {
    /// The largest output value, `2^bits − 1`.
    #[inline]
    pub fn max_dn(&self) -> f64 {
        ((1u64 << self.bit_depth) - 1) as f64
    }

    /// Checks the parameters (errors name the config key).
    pub fn validate(&self) -> Result<()> {
        let chk = |key: &str, ok: bool, v: f64| {
            if ok {
                Ok(())
            } else {
                Err(OpticsError::invalid(key, format!("out of range: {v}")))
            }
        };
        let q = self.quantum_efficiency;
        chk(
            "sensor.quantum_efficiency",
            q.is_finite() && q > 0.0 && q <= 1.0,
            q,
        )?;
        chk(
            "sensor.full_well_e",
            self.full_well_e.is_finite() && self.full_well_e > 0.0,
            self.full_well_e,
        )?;
        chk(
            "sensor.read_noise_e",
            self.read_noise_e.is_finite() && self.read_noise_e >= 0.0,
            self.read_noise_e,
        )?;
        chk(
            "sensor.gain_dn_per_e",
            self.gain_dn_per_e.is_finite() && self.gain_dn_per_e > 0.0,
            self.gain_dn_per_e,
        )?;
        chk(
            "sensor.bit_depth",
            (1..=16).contains(&self.bit_depth),
            self.bit_depth as f64,
        )?;
        chk(
            "sensor.black_level_dn",
            self.black_level_dn.is_finite() && self.black_level_dn >= 0.0,
            self.black_level_dn,
        )?;
        chk(
            "sensor.dark_current_e_per_s",
            self.dark_current_e_per_s.is_finite() && self.dark_current_e_per_s >= 0.0,
            self.dark_current_e_per_s,
        )?;
        chk(
            "sensor.prnu_percent",
            self.prnu.is_finite() && (0.0..0.5).contains(&self.prnu),
            self.prnu * 100.0,
        )?;
        chk(
            "sensor.dsnu_e",
            self.dsnu_e.is_finite() && self.dsnu_e >= 0.0,
            self.dsnu_e,
        )?;
        chk(
            "sensor.gamma",
            self.gamma.is_finite() && self.gamma > 0.0,
            self.gamma,
        )?;
        Ok(())
    }

    /// The analogue output of one pixel (DN, before gamma and quantisation): `mean_e` expected
    /// photo-electrons in an exposure of `exposure_s`, with this pixel's fixed-pattern factors
    /// (`prnu_gain` ≈ 1 + PRNU·z, `dsnu_e` offset in e⁻) and uniform random numbers from
    /// `uniform`:
    ///
    /// `y = K·(min(n_e, full_well) + d_dsnu + n_read) + black`,
    /// `n_e ~ Poisson(μ_e·g_prnu + i_dark·t)`, `n_read ~ N(0, σ_d²)`.
    ///
    /// The DSNU is a fixed offset added after the shot noise: it adds to the spatial variance
    /// of a dark frame, not to its temporal variance.
    #[inline]
    pub fn analog_dn(
        &self,
        mean_e: f64,
        exposure_s: f64,
        prnu_gain: f64,
        dsnu_e: f64,
        uniform: &mut impl FnMut() -> f64,
    ) -> f64 {
        let signal = (mean_e * prnu_gain).max(0.0);
        let dark = (self.dark_current_e_per_s * exposure_s).max(0.0);
        let (electrons, read) = if self.noise {
            let n = poisson(signal + dark, uniform) as f64;
            (n, self.read_noise_e * standard_normal(uniform))
        } else {
            (signal + dark, 0.0)
        };
        let e = electrons.min(self.full_well_e);
        self.gain_dn_per_e * (e + dsnu_e + read) + self.black_level_dn
    }

    /// The stored value of an analogue output `y` (DN): clipped to `0 … 2^bits − 1`, the
    /// output gamma applied, rounded once: `round(max·(clamp(y, 0, max)/max)^(1/gamma))`
    /// (`round(clamp(y, 0, max))` for gamma = 1).
    #[inline]
    pub fn quantize(&self, y: f64) -> f64 {
        let m = self.max_dn();
        let y = if y.is_nan() { 0.0 } else { y.clamp(0.0, m) };
        let v = if self.gamma == 1.0 {
            y
        } else {
            m * (y / m).powf(1.0 / self.gamma)
        };
        v.round().clamp(0.0, m)
    }

    /// Digitises one pixel: [`Self::analog_dn`], then [`Self::quantize`] (gamma, one rounding).
    pub fn digitize(
        &self,
        mean_e: f64,
        exposure_s: f64,
        prnu_gain: f64,
        dsnu_e: f64,
        uniform: &mut impl FnMut() -> f64,
    ) -> f64 {
        self.quantize(self.analog_dn(mean_e, exposure_s, prnu_gain, dsnu_e, uniform))
    }
}

/// Mean photo-electrons of a monochrome pixel, which counts the photons of every band it sees:
/// `μ_e = Σ_c μ_e,c = η·Σ_c N_c` (e⁻), the sum of the per-channel mean electrons
/// `μ_e,c = η·N_c` of the colour model ([`mean_electrons`] per channel band).
pub fn band_electrons(channel_electrons: [f64; 3]) -> f64 {
    channel_electrons.iter().sum()
}

/// A standard normal deviate from two uniforms (Box–Muller; one of the pair is used).
#[inline]
pub fn standard_normal(uniform: &mut impl FnMut() -> f64) -> f64 {
    let u1 = 1.0 - uniform(); // (0, 1]
    let u2 = uniform();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

fn ln_factorial(k: f64) -> f64 {
    if k < 16.0 {
        (2..=(k as u64)).map(|i| (i as f64).ln()).sum()
    } else {
        // Stirling series; error < 1e-10 for k ≥ 16.
        let n = k + 1.0;
        (n - 0.5) * n.ln() - n + 0.5 * std::f64::consts::TAU.ln() + 1.0 / (12.0 * n)
            - 1.0 / (360.0 * n.powi(3))
            + 1.0 / (1260.0 * n.powi(5))
    }
}

/// A Poisson deviate with mean `mu`: sequential inversion for small means, Hörmann's transformed
/// rejection (PTRS, 1993) for `mu ≥ 10`. Exact for every mean.
#[inline]
pub fn poisson(mu: f64, uniform: &mut impl FnMut() -> f64) -> u64 {
    if !(mu > 0.0) {
        return 0;
    }
    if mu < 10.0 {
        let u = uniform();
        let mut k = 0u64;
        let mut p = (-mu).exp();
        let mut cdf = p;
        while u > cdf && k < 1000 {
            k += 1;
            p *= mu / k as f64;
            cdf += p;
        }
        return k;
    }
    let smu = mu.sqrt();
    let b = 0.931 + 2.53 * smu;
    let a = -0.059 + 0.024_83 * b;
    let vr = 0.9277 - 3.6224 / (b - 2.0);
    loop {
        let u = uniform() - 0.5;
        let v = uniform();
        let us = 0.5 - u.abs();
        let k = ((2.0 * a / us + b) * u + mu + 0.43).floor();
        if us >= 0.07 && v <= vr {
            return k as u64;
        }
        if k < 0.0 || (us < 0.013 && v > us) {
            continue;
        }
        // Only the rarely reached squeeze needs these (computed here, not per call).
        let inv_alpha = 1.1239 + 1.1328 / (b - 3.4);
        let ln_mu = mu.ln();
        if v.ln() + inv_alpha.ln() - (a / (us * us) + b).ln() <= -mu + k * ln_mu - ln_factorial(k) {
            return k as u64;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic uniform generator for tests (SplitMix64).
    pub(crate) fn splitmix(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn poisson_moments_and_pmf() {
        for mu in [0.5f64, 3.0, 9.9, 10.0, 47.0, 900.0, 5000.0] {
            let mut u = splitmix(mu.to_bits());
            let n = 200_000;
            let xs: Vec<f64> = (0..n).map(|_| poisson(mu, &mut u) as f64).collect();
            let mean = xs.iter().sum::<f64>() / n as f64;
            let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            let se = (mu / n as f64).sqrt();
            assert!((mean - mu).abs() < 5.0 * se, "mu {mu}: mean {mean}");
            assert!((var / mu - 1.0).abs() < 0.02, "mu {mu}: var {var}");
            // The probability of the mode against the pmf.
            let m = mu.floor();
            let p = (-mu + m * mu.ln() - ln_factorial(m)).exp();
            let f = xs.iter().filter(|&&x| x == m).count() as f64 / n as f64;
            assert!(
                (f - p).abs() < 5.0 * (p / n as f64).sqrt() + 1e-4,
                "mu {mu}: P(mode) {f} vs {p}"
            );
        }
    }

    #[test]
    fn ln_factorial_is_accurate() {
        let mut exact = 0.0f64;
        for k in 1..200u32 {
            exact += f64::from(k).ln();
            assert!((ln_factorial(f64::from(k)) - exact).abs() < 1e-9, "{k}");
        }
    }

    fn model12() -> SensorModel {
        SensorModel {
            quantum_efficiency: 0.6,
            full_well_e: 6000.0,
            read_noise_e: 2.5,
            gain_dn_per_e: (4095.0 - 64.0) / 6000.0,
            bit_depth: 12,
            black_level_dn: 64.0,
            dark_current_e_per_s: 0.0,
            prnu: 0.0,
            dsnu_e: 0.0,
            gamma: 1.0,
            noise: true,
        }
    }

    /// EMVA 1288 photon-transfer method: from pairs of flat fields at several exposure levels,
    /// the slope of temporal variance against mean signal is K and the intercept gives σ_d.
    #[test]
    fn photon_transfer_recovers_gain_and_read_noise() {
        let s = model12();
        let pixels = 20_000;
        let mut u = splitmix(7);
        let frame = |mean_e: f64, u: &mut dyn FnMut() -> f64| -> Vec<f64> {
            let mut f = || u();
            (0..pixels)
                .map(|_| s.digitize(mean_e, 0.01, 1.0, 0.0, &mut f))
                .collect()
        };
        let stats = |a: &[f64], b: &[f64]| {
            let mean = (a.iter().sum::<f64>() + b.iter().sum::<f64>()) / (2 * pixels) as f64;
            let var =
                a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / (2 * pixels) as f64;
            (mean, var)
        };
        let (d1, d2) = (frame(0.0, &mut u), frame(0.0, &mut u));
        let (mu_dark, var_dark) = stats(&d1, &d2);
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        for level in 1..=8 {
            let e = s.full_well_e * 0.1 * level as f64;
            let (a, b) = (frame(e, &mut u), frame(e, &mut u));
            let (mu, var) = stats(&a, &b);
            xs.push(mu - mu_dark);
            ys.push(var - var_dark);
        }
        // Least-squares slope through the origin: σ_y² − σ_y.dark² = K·(μ_y − μ_y.dark).
        let k = xs.iter().zip(&ys).map(|(x, y)| x * y).sum::<f64>()
            / xs.iter().map(|x| x * x).sum::<f64>();
        let read = ((var_dark - 1.0 / 12.0).max(0.0)).sqrt() / k;
        assert!(
            (k / s.gain_dn_per_e - 1.0).abs() < 0.05,
            "K {k} vs {}",
            s.gain_dn_per_e
        );
        assert!(
            (read / s.read_noise_e - 1.0).abs() < 0.05,
            "σ_d {read} vs {}",
            s.read_noise_e
        );
    }

    #[test]
    fn saturation_clips_at_full_well() {
        let mut s = model12();
        s.noise = false;
        let mut u = splitmix(1);
        let top = s.digitize(10.0 * s.full_well_e, 0.01, 1.0, 0.0, &mut u);
        assert_eq!(
            top,
            (s.gain_dn_per_e * s.full_well_e + s.black_level_dn).round()
        );
        assert!(top <= s.max_dn());
        assert_eq!(top, s.digitize(s.full_well_e, 0.01, 1.0, 0.0, &mut u));
        // With noise, no value exceeds the full-well level.
        s.noise = true;
        for _ in 0..1000 {
            assert!(
                s.digitize(2.0 * s.full_well_e, 0.01, 1.0, 0.0, &mut u)
                    <= top + (3.0 * s.read_noise_e * s.gain_dn_per_e).ceil() + 1.0
            );
        }
    }

    /// A dark frame (no light, no dark current): the temporal variance (difference of two
    /// frames of the same pixels) is the read noise and quantisation only; the spatial variance
    /// of one frame adds the DSNU, `K²·σ_dsnu²`.
    #[test]
    fn dsnu_is_in_the_spatial_variance_of_a_dark_frame_not_in_its_temporal_variance() {
        let mut s = model12();
        s.dsnu_e = 20.0;
        s.read_noise_e = 2.0;
        s.black_level_dn = 200.0;
        let pixels = 20_000;
        let mut fixed = splitmix(5);
        let offsets: Vec<f64> = (0..pixels)
            .map(|_| s.dsnu_e * standard_normal(&mut fixed))
            .collect();
        let mut u = splitmix(9);
        let mut frame = || -> Vec<f64> {
            offsets
                .iter()
                .map(|&d| s.digitize(0.0, 0.01, 1.0, d, &mut u))
                .collect()
        };
        let (a, b) = (frame(), frame());
        let n = pixels as f64;
        let temporal = a.iter().zip(&b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / (2.0 * n);
        let mean = a.iter().sum::<f64>() / n;
        let spatial = a.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
        let k2 = s.gain_dn_per_e.powi(2);
        let want_t = k2 * s.read_noise_e.powi(2) + 1.0 / 12.0;
        let want_s = want_t + k2 * s.dsnu_e.powi(2);
        // Shot noise on the DSNU would add K²·E[max(0, d)] ≈ K²·8 e⁻ = 3.7 DN² to the
        // temporal variance (1.9 DN² expected): far outside the 4 % allowed.
        assert!(
            (temporal / want_t - 1.0).abs() < 0.04,
            "temporal {temporal} vs {want_t}"
        );
        assert!(
            (spatial / want_s - 1.0).abs() < 0.04,
            "spatial {spatial} vs {want_s}"
        );
        assert!((mean - s.black_level_dn).abs() < 0.2, "dark mean {mean}");
    }

    /// Gamma is applied to the analogue value, and the result rounded once: a noiseless ramp
    /// of electrons gives exactly `round(max·(y/max)^(1/γ))` with `y = K·e + black`.
    #[test]
    fn gamma_is_applied_before_the_one_rounding() {
        for (bits, gamma) in [(8u32, 2.2f64), (12, 1.8), (8, 1.0)] {
            let mut s = model12();
            s.noise = false;
            s.bit_depth = bits;
            s.gamma = gamma;
            s.black_level_dn = 0.0;
            let max = ((1u64 << bits) - 1) as f64;
            s.gain_dn_per_e = max / s.full_well_e;
            let mut u = splitmix(1);
            let mut differs_from_twice_rounded = 0;
            for i in 0..=20_000 {
                let e = s.full_well_e * i as f64 / 20_000.0;
                let y = s.gain_dn_per_e * e;
                let want = (max * (y / max).powf(1.0 / gamma)).round();
                assert_eq!(
                    s.digitize(e, 0.01, 1.0, 0.0, &mut u),
                    want,
                    "{bits} bit, e {e}"
                );
                let twice = (max * (y.round() / max).powf(1.0 / gamma)).round();
                differs_from_twice_rounded += usize::from(twice != want);
            }
            // The ramp is fine enough that rounding before gamma would change many values.
            assert_eq!(
                gamma == 1.0,
                differs_from_twice_rounded == 0,
                "{bits} {gamma}"
            );
        }
    }

    #[test]
    fn mono_pixel_counts_every_band() {
        assert_eq!(band_electrons([100.0, 250.0, 50.0]), 400.0);
    }

    #[test]
    fn radiometry_chain() {
        // 1 W/(m²·sr) at N = 14.25: E = π/(4·14.25²) W/m².
        let e = irradiance_from_radiance(1.0, 14.25);
        assert!((e - std::f64::consts::PI / 812.25).abs() < 1e-15);
        // 550 nm photon: 3.612e-19 J.
        assert!((photon_energy_j(550e-9) - 3.6117e-19).abs() < 1e-22);
        let n = mean_electrons(1e-3, (2.2e-6f64).powi(2), 0.01, 550e-9, 0.5);
        assert!((n - 0.5 * 1e-3 * 4.84e-12 * 0.01 / 3.6117e-19).abs() < 1e-2 * n);
    }
}
