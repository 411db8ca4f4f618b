//! Physical image formation: a frame's linear radiance image → sensor values (DN).
//!
//! The chain (docs/image-formation.md has every formula and default):
//! 1. optional diffraction + aberration: the in-focus wave-optics PSF per channel
//!    ([`crate::psf_conv`]);
//! 2. radiometry: scene radiance (in the scene's units, see [`Radiometry`]) → image-plane
//!    irradiance `E = π·L/(4·N_w²)` with the exact exit-pupil working f-number → mean
//!    photo-electrons `η·E·A·t/(h·c/λ)` (optics crate, [`lcdepth_optics::sensor`]);
//!    The polariser passes `T` of the unpolarised radiance (all of it without one,
//!    [`lcdepth_optics::polarization`]);
//! 3. the EMVA 1288 sensor ([`lcdepth_optics::sensor::SensorModel::analog_dn`]): PRNU, dark
//!    current, Poisson shot noise, full-well saturation, then the DSNU offset, Gaussian read
//!    noise, gain and black level; then optional gamma and one quantisation to `bit_depth`
//!    bits ([`lcdepth_optics::sensor::SensorModel::quantize`]);
//! 4. colour: RGB (three full-resolution channels), mono (each pixel counts the electrons of
//!    all three bands) or an RGGB Bayer mosaic demosaicked bilinearly before quantisation.
//!
//! Random numbers are a pure function of (seed, frame, pixel, channel) for the temporal noise
//! and of (seed, pixel, channel) for the fixed pattern (PRNU/DSNU, the same in every frame), so
//! frames do not depend on the thread count.

use crate::error::{RenderError, Result};
use crate::film::RadianceImage;
use crate::psf_conv::channel_wavelengths_m;
use crate::sampler::mix64;
use lcdepth_io::IoError;
use lcdepth_io::raster::{ImageRef, PixelLayout, PngCompression, SampleSlice, write_png};
use lcdepth_optics::sensor::{
    ColorMode, SensorModel, band_electrons, irradiance_from_radiance, mean_electrons,
    photon_energy_j, standard_normal,
};
use lcdepth_optics::{Camera, CameraConfig};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What one unit of scene radiance is physically, and how many electrons it gives.
///
/// Scene radiance is linear in unspecified units (a white diffuse surface under an ambient
/// dome of 1 reflects 1). One unit is defined as a **photon radiance** `Q` (photons per s, m²,
/// sr) in each of the three channel bands, the same for R, G and B (so white stays white):
/// `Q = exposure_scale · Q_fs`, where `Q_fs` is the photon radiance that fills the full well of
/// the *default* sensor (QE 0.6, 2.2 µm, full well 6000 e⁻, RGB) in the *default* 10 ms
/// exposure through the default lens (exact exit-pupil N_w) and its polariser (transmittance
/// 0.38). The energy radiance of one unit at channel wavelength λ is `Q·h·c/λ` W/(m²·sr).
/// Then exposure time, f-number, pixel size, QE, full well, polariser (or none: 1/0.38 times
/// the light) and colour layout (mono: three bands) of another configuration act physically.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Radiometry {
    /// Photon radiance of one scene unit (photons s⁻¹ m⁻² sr⁻¹).
    pub radiance_unit_photons_per_s_m2_sr: f64,
    /// Energy radiance of one scene unit at each channel's wavelength (W m⁻² sr⁻¹).
    pub radiance_unit_w_per_m2_sr: [f64; 3],
    /// Channel wavelengths (m).
    pub wavelengths_m: [f64; 3],
    /// Image-side working f-number of the exit pupil `L/D_xp`.
    pub working_f_number: f64,
    /// Mean photo-electrons per unit scene radiance per channel in one exposure (after the
    /// polariser).
    pub electrons_per_unit: [f64; 3],
    /// Irradiance on the sensor per unit scene radiance per channel (W/m², after the
    /// polariser).
    pub irradiance_per_unit_w_per_m2: [f64; 3],
    /// Fraction of the unpolarised scene radiance that reaches the sensor: the polariser's
    /// transmittance T, or 1 without a polariser (1 in stacks of older writers).
    #[serde(default = "unit_transmittance")]
    pub transmittance: f64,
}

fn unit_transmittance() -> f64 {
    1.0
}

fn working_f_number(camera: &Camera) -> Result<f64> {
    camera
        .system
        .exit_pupil()
        .map(|xp| xp.working_f_number())
        .filter(|n| n.is_finite() && *n > 0.0)
        .ok_or_else(|| RenderError::Option {
            key: "lens.lc_to_main_mm",
            message: "the stop has no finite exit pupil".into(),
        })
}

impl Radiometry {
    /// The radiometry of `camera` with the given exposure scale (fraction of the default
    /// sensor's full well per unit radiance at the default exposure).
    pub fn new(camera: &Camera, exposure_scale: f64) -> Result<Self> {
        let reference = CameraConfig::default().build()?;
        let n_ref = working_f_number(&reference)?;
        let lam_ref = channel_wavelengths_m(&reference)[1];
        let e_per_watt_ref = reference.polarization().total()
            * mean_electrons(
                irradiance_from_radiance(1.0, n_ref),
                reference.pixel_pitch.0.powi(2),
                reference.timing.exposure.0,
                lam_ref,
                reference.sensor.quantum_efficiency,
            );
        let q_fs = reference.sensor.full_well_e / e_per_watt_ref / photon_energy_j(lam_ref);
        let q = exposure_scale * q_fs;
        let n_w = working_f_number(camera)?;
        let wavelengths_m = channel_wavelengths_m(camera);
        let w = wavelengths_m.map(|l| q * photon_energy_j(l));
        let transmittance = camera.polarization().total();
        let irr = w.map(|l| transmittance * irradiance_from_radiance(l, n_w));
        let mut e = [0.0; 3];
        for c in 0..3 {
            e[c] = mean_electrons(
                irr[c],
                camera.pixel_pitch.0.powi(2),
                camera.timing.exposure.0,
                wavelengths_m[c],
                camera.sensor.quantum_efficiency,
            );
        }
        Ok(Self {
            radiance_unit_photons_per_s_m2_sr: q,
            radiance_unit_w_per_m2_sr: w,
            wavelengths_m,
            working_f_number: n_w,
            electrons_per_unit: e,
            irradiance_per_unit_w_per_m2: irr,
            transmittance,
        })
    }
}

/// A digitised frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorFrame {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// 1 (mono) or 3 (RGB).
    pub channels: usize,
    /// Bits per value (values are `0 ..= 2^bits − 1`).
    pub bit_depth: u32,
    /// Row-major, interleaved channels.
    pub data: Vec<u16>,
}

impl SensorFrame {
    /// Writes a PNG: 8-bit for `bit_depth ≤ 8`, otherwise 16-bit holding the DN unscaled
    /// (a 12-bit frame stores 0 … 4095). Grey for mono, RGB otherwise. Encoded with
    /// [`PngCompression::Frames`] (fast DEFLATE, Up filter: quick to decode).
    pub fn write_png(&self, path: &Path) -> std::result::Result<(), IoError> {
        let narrow: Vec<u8>;
        let samples = if self.bit_depth <= 8 {
            narrow = self.data.iter().map(|&v| v as u8).collect();
            SampleSlice::U8(&narrow)
        } else {
            SampleSlice::U16(&self.data)
        };
        let img = ImageRef {
            width: self.width,
            height: self.height,
            layout: if self.channels == 1 {
                PixelLayout::Gray
            } else {
                PixelLayout::Rgb
            },
            samples,
        };
        write_png(path, img, PngCompression::Frames)
    }
}

/// The sensor stage of a camera.
#[derive(Debug, Clone)]
pub struct SensorPipeline {
    /// The EMVA 1288 parameters.
    pub model: SensorModel,
    /// Colour layout.
    pub color: ColorMode,
    /// Exposure time (s).
    pub exposure_s: f64,
    /// Radiometry.
    pub radiometry: Radiometry,
    /// Seed of the noise.
    pub seed: u64,
    /// The fixed pattern (PRNU gain, DSNU offset) of every pixel and channel of the camera's
    /// sensor size, computed once (the same values as computing them per frame).
    fixed: Option<std::sync::Arc<(usize, Vec<[f64; 2]>)>>,
}

/// A uniform `[0, 1)` stream (SplitMix64) from a key.
struct Stream(u64);

impl Stream {
    fn new(words: &[u64]) -> Self {
        Self(0x243f_6a88_85a3_08d3u64).then(words)
    }
    /// The stream of this key followed by `words` (`Stream::new(&[a, b])` is
    /// `Stream::new(&[a]).then(&[b])`): a key prefix shared by many streams is hashed once.
    #[inline(always)]
    fn then(&self, words: &[u64]) -> Self {
        let mut h = self.0;
        for &w in words {
            h = mix64(h ^ w.wrapping_mul(0x9e37_79b9_7f4a_7c15));
        }
        Self(h)
    }
    #[inline(always)]
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        (mix64(self.0) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// Domain tags of the random streams.
const TAG_TEMPORAL: u64 = 0x6e_6f69_7365;
const TAG_FIXED: u64 = 0x66_706e;

/// The Bayer RGGB channel of pixel (x, y).
#[inline]
pub fn bayer_channel(x: usize, y: usize) -> usize {
    match (y % 2, x % 2) {
        (0, 0) => 0,
        (1, 1) => 2,
        _ => 1,
    }
}

impl SensorPipeline {
    /// The sensor of `camera`, `exposure_scale` setting the radiance unit ([`Radiometry`]).
    pub fn new(camera: &Camera, exposure_scale: f64, seed: u64) -> Result<Self> {
        let mut s = Self {
            model: camera.sensor,
            color: camera.color,
            exposure_s: camera.timing.exposure.0,
            radiometry: Radiometry::new(camera, exposure_scale)?,
            seed,
            fixed: None,
        };
        if s.model.prnu != 0.0 || s.model.dsnu_e != 0.0 {
            let n = camera.width_px * camera.height_px;
            let table: Vec<[f64; 2]> = (0..n * 3)
                .into_par_iter()
                .map(|i| {
                    let (g, d) = s.fixed_pattern(i / 3, i % 3);
                    [g, d]
                })
                .collect();
            s.fixed = Some(std::sync::Arc::new((n, table)));
        }
        Ok(s)
    }

    /// DN per electron times electrons per unit radiance of channel `ch`: the mean-signal slope
    /// (DN per unit radiance), below saturation.
    pub fn dn_per_unit(&self, ch: usize) -> f64 {
        self.model.gain_dn_per_e * self.radiometry.electrons_per_unit[ch]
    }

    /// The steepest output slope (DN) per unit of a pixel's channel-mean radiance: the
    /// steepest channel's [`Self::dn_per_unit`]; for mono, whose pixel sums the three bands,
    /// their sum.
    pub fn dn_per_unit_of_mean(&self) -> f64 {
        if self.color == ColorMode::Mono {
            (0..3).map(|c| self.dn_per_unit(c)).sum()
        } else {
            (0..3).map(|c| self.dn_per_unit(c)).fold(0.0, f64::max)
        }
    }

    /// The fixed-pattern factors (PRNU gain, DSNU offset in e⁻) of pixel `p`, channel `ch`.
    fn fixed_pattern(&self, p: usize, ch: usize) -> (f64, f64) {
        if self.model.prnu == 0.0 && self.model.dsnu_e == 0.0 {
            return (1.0, 0.0);
        }
        let mut s = Stream::new(&[self.seed, TAG_FIXED, p as u64, ch as u64]);
        let mut u = || s.next();
        let g = 1.0 + self.model.prnu * standard_normal(&mut u);
        let d = self.model.dsnu_e * standard_normal(&mut u);
        (g, d)
    }

    /// One pixel-channel's analogue DN (before gamma and quantisation) from its mean
    /// electrons.
    /// `frame` is the frame's temporal stream key, `Stream::new(&[seed, TAG_TEMPORAL, frame_key])`.
    #[inline(always)]
    fn digitize(&self, model: &SensorModel, frame: &Stream, p: usize, ch: usize, e: f64) -> f64 {
        let (g, d) = match (&self.fixed, model.noise) {
            (_, false) => (1.0, 0.0),
            (Some(t), true) if p < t.0 => {
                let [g, d] = t.1[3 * p + ch];
                (g, d)
            }
            (_, true) => self.fixed_pattern(p, ch),
        };
        let mut s = frame.then(&[p as u64, ch as u64]);
        let mut u = || s.next();
        model.analog_dn(e, self.exposure_s, g, d, &mut u)
    }

    /// Digitises a radiance image. `frame_key` keys the temporal noise (the frame index);
    /// `noise = false` gives the noise-free, pattern-free mean (used for the all-in-focus image).
    pub fn expose(&self, img: &RadianceImage, frame_key: u64, noise: bool) -> SensorFrame {
        let mut model = self.model;
        model.noise = model.noise && noise;
        let (w, h) = (img.width, img.height);
        let e_unit = self.radiometry.electrons_per_unit;
        let channels = if self.color == ColorMode::Mono { 1 } else { 3 };
        let mut data = vec![0u16; w * h * channels];
        let encode = |y: f64| model.quantize(y) as u16;
        let frame = Stream::new(&[self.seed, TAG_TEMPORAL, frame_key]);
        match self.color {
            ColorMode::Rgb => {
                data.par_chunks_mut(w * 3).enumerate().for_each(|(y, out)| {
                    lcdepth_simd::run(
                        #[inline(always)]
                        || {
                            for x in 0..w {
                                let p = y * w + x;
                                let l = img.data[p];
                                for c in 0..3 {
                                    let e = l[c] as f64 * e_unit[c];
                                    out[3 * x + c] = encode(self.digitize(&model, &frame, p, c, e));
                                }
                            }
                        },
                    );
                });
            }
            ColorMode::Mono => {
                data.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
                    for (x, o) in out.iter_mut().enumerate() {
                        let p = y * w + x;
                        let l = img.data[p];
                        let e = band_electrons([0, 1, 2].map(|c| l[c] as f64 * e_unit[c]));
                        *o = encode(self.digitize(&model, &frame, p, 0, e));
                    }
                });
            }
            ColorMode::BayerRggb => {
                let mut mosaic = vec![0f64; w * h];
                mosaic.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
                    for (x, o) in out.iter_mut().enumerate() {
                        let p = y * w + x;
                        let c = bayer_channel(x, y);
                        let e = img.data[p][c] as f64 * e_unit[c];
                        *o = self.digitize(&model, &frame, p, c, e);
                    }
                });
                let rgb = demosaic_bilinear(&mosaic, w, h);
                data.par_iter_mut()
                    .zip(rgb.par_iter())
                    .for_each(|(o, &v)| *o = encode(v));
            }
        }
        SensorFrame {
            width: w,
            height: h,
            channels,
            bit_depth: model.bit_depth,
            data,
        }
    }
}

/// Bilinear demosaic of an RGGB mosaic: each missing value is the mean of the nearest
/// same-colour neighbours (2 or 4; edges use those that exist). Returns interleaved RGB.
pub fn demosaic_bilinear(mosaic: &[f64], w: usize, h: usize) -> Vec<f64> {
    let mut out = vec![0f64; w * h * 3];
    out.par_chunks_mut(w * 3).enumerate().for_each(|(y, row)| {
        for x in 0..w {
            for c in 0..3 {
                let v = if bayer_channel(x, y) == c {
                    mosaic[y * w + x]
                } else {
                    let (mut s, mut n) = (0.0, 0u32);
                    for dy in -1isize..=1 {
                        for dx in -1isize..=1 {
                            let (xx, yy) = (x as isize + dx, y as isize + dy);
                            if xx < 0 || yy < 0 || xx >= w as isize || yy >= h as isize {
                                continue;
                            }
                            let (xx, yy) = (xx as usize, yy as usize);
                            if bayer_channel(xx, yy) == c {
                                s += mosaic[yy * w + xx];
                                n += 1;
                            }
                        }
                    }
                    if n == 0 { 0.0 } else { s / n as f64 }
                };
                row[3 * x + c] = v;
            }
        }
    });
    out
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn default_white_card_fills_80_percent_of_the_well() {
        let cam = CameraConfig::default().build().unwrap();
        let r = Radiometry::new(&cam, 0.8).unwrap();
        for c in 0..3 {
            assert!(
                (r.electrons_per_unit[c] / cam.sensor.full_well_e - 0.8).abs() < 1e-9,
                "{c}: {}",
                r.electrons_per_unit[c]
            );
        }
        // Independent check of the chain for the green channel: photons/s/m²/sr · π/(4N²) ·
        // A · t · η.
        let n = r.working_f_number;
        // A · t · η, times the polariser's transmittance 0.38.
        let want = r.radiance_unit_photons_per_s_m2_sr * std::f64::consts::PI / (4.0 * n * n)
            * (2.2e-6f64).powi(2)
            * 0.01
            * 0.6
            * 0.38;
        assert!((r.electrons_per_unit[1] / want - 1.0).abs() < 1e-9);
        assert_eq!(r.transmittance, 0.38);
        // Exposure time acts physically: 5 ms gives half the electrons.
        let mut cfg = CameraConfig::default();
        cfg.capture.exposure_ms = 5.0;
        let half = Radiometry::new(&cfg.build().unwrap(), 0.8).unwrap();
        assert!((half.electrons_per_unit[1] / r.electrons_per_unit[1] - 0.5).abs() < 1e-12);
    }

    #[test]
    fn mono_and_bayer_agree_with_rgb_on_grey_without_noise() {
        // Noise off: a grey radiance image gives the same DN in RGB and Bayer, and a
        // channel-coloured image is mosaicked per channel; a mono pixel counts the electrons of
        // the three bands, three times one channel's.
        let mut cfg = CameraConfig::default();
        cfg.sensor.width_px = 8;
        cfg.sensor.height_px = 6;
        cfg.sensor.noise = false;
        let cam = cfg.build().unwrap();
        let img = RadianceImage {
            width: 8,
            height: 6,
            data: (0..48)
                .map(|i| glam::Vec3::splat(0.1 + 0.015 * i as f32))
                .collect(),
        };
        let rgb = SensorPipeline::new(&cam, 0.8, 1)
            .unwrap()
            .expose(&img, 0, true);
        let mut mono = SensorPipeline::new(&cam, 0.8, 1).unwrap();
        mono.color = ColorMode::Mono;
        let m = mono.expose(&img, 0, true);
        assert_eq!(m.channels, 1);
        for p in 0..48 {
            // 4800 e⁻ per unit, gain 255/6000: DN = round(204·L).
            let want = (204.0 * img.data[p].x as f64).round() as u16;
            assert_eq!(rgb.data[3 * p + 1], want);
            let mono_want = (3.0 * 204.0 * img.data[p].x as f64).round().min(255.0) as u16;
            assert_eq!(m.data[p], mono_want, "{p}");
        }
        let mut bayer = mono.clone();
        bayer.color = ColorMode::BayerRggb;
        let flat = RadianceImage {
            width: 8,
            height: 6,
            data: vec![glam::Vec3::new(0.2, 0.5, 0.9); 48],
        };
        let b = bayer.expose(&flat, 0, true);
        assert_eq!(b.channels, 3);
        for p in 0..48 {
            for (c, l) in [0.2f64, 0.5, 0.9].iter().enumerate() {
                assert_eq!(b.data[3 * p + c], (204.0 * l).round() as u16, "{p} {c}");
            }
        }
    }

    #[test]
    fn demosaic_reproduces_a_smooth_ramp_inside() {
        // A linear ramp per channel is reproduced exactly by bilinear interpolation away from
        // the border.
        let (w, h) = (12, 10);
        let f = |x: usize, y: usize, c: usize| 10.0 * c as f64 + 2.0 * x as f64 + 3.0 * y as f64;
        let mosaic: Vec<f64> = (0..w * h)
            .map(|p| f(p % w, p / w, bayer_channel(p % w, p / w)))
            .collect();
        let rgb = demosaic_bilinear(&mosaic, w, h);
        for y in 1..h - 1 {
            for x in 1..w - 1 {
                for c in 0..3 {
                    assert!((rgb[(y * w + x) * 3 + c] - f(x, y, c)).abs() < 1e-9);
                }
            }
        }
    }
}
