//! Diffraction and aberration: the in-focus point-spread function of the optics crate
//! ([`lcdepth_optics::psf::pixel_psf`]) convolved with each frame's linear radiance image, per
//! colour channel.
//!
//! The renderer traces defocus geometrically (rays through the 2 mm stop) and then convolves
//! with the *in-focus* wave-optics PSF of the exit pupil: circular, the channel's wavelength,
//! the LC lens's residual aberration a(t) at the frame's reference time (Zernike terms of the
//! configuration scaled to that RMS, [`lcdepth_optics::Camera::pupil_at`]). This is the
//! approximation "geometric defocus ⊛ in-focus wave PSF"; its error against the exact
//! wave-optics defocus PSF is measured in `tests/formation_psf.rs` and stated in
//! docs/image-formation.md.
//!
//! The RMS aberration changes slowly over the switch, so kernels are cached by channel and by
//! the RMS quantised to [`RMS_STEP_WAVES`]; the kernel spectra are cached per image size too.
//! The convolution is a zero-padded FFT (rustfft) with the image edges replicated into the
//! padding, rows and columns transformed in parallel with rayon (every row's transform is the
//! same computation whatever the thread count, so the result is deterministic).

use crate::error::{RenderError, Result};
use crate::film::RadianceImage;
use lcdepth_optics::psf::{PixelPsf, PsfSampling, PupilSpec, pixel_psf};
use lcdepth_optics::{Camera, Meters, Seconds};
use rayon::prelude::*;
use rustfft::num_complex::Complex32;
use rustfft::{Fft, FftPlanner};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// Quantisation of the RMS wavefront error used to key the kernel cache (waves at the
/// transient's wavelength). The paper's a(t) spans 0.087–0.095 λ, i.e. ≤ 5 kernels per channel;
/// a step of 0.002 λ changes the Strehl ratio by < 0.3 %.
pub const RMS_STEP_WAVES: f64 = 0.002;

/// The per-channel PSF kernels of one camera, cached.
pub struct PsfBank {
    camera: Camera,
    sampling: PsfSampling,
    wavelengths_m: [f64; 3],
    /// Keyed by (wavelength bits, quantised RMS): channels of equal wavelength share kernels.
    kernels: Mutex<HashMap<(u64, i64), Arc<PixelPsf>>>,
    spectra: Mutex<HashMap<SpectrumKey, Arc<Vec<Complex32>>>>,
}

/// (wavelength bits, quantised RMS, image width, image height).
type SpectrumKey = (u64, i64, usize, usize);

impl std::fmt::Debug for PsfBank {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PsfBank")
            .field("wavelengths_m", &self.wavelengths_m)
            .field("sampling", &self.sampling)
            .finish_non_exhaustive()
    }
}

/// The wavelengths (m) of the R, G, B channels from `psf.wavelengths_nm` (one value: all three).
pub fn channel_wavelengths_m(camera: &Camera) -> [f64; 3] {
    let w = &camera.psf.wavelengths_nm;
    let at = |i: usize| w.get(i).or(w.last()).copied().unwrap_or(550.0) * 1e-9;
    [at(0), at(1), at(2)]
}

impl PsfBank {
    /// A bank for `camera` (its `[psf]` sampling, wavelengths and Zernike terms).
    pub fn new(camera: &Camera) -> Self {
        Self {
            camera: camera.clone(),
            sampling: camera.psf_sampling(),
            wavelengths_m: channel_wavelengths_m(camera),
            kernels: Mutex::new(HashMap::new()),
            spectra: Mutex::new(HashMap::new()),
        }
    }

    /// The bytes this bank needs for `w × h` frames (a lower bound, for the memory budget):
    /// one sampled PSF's pupil FFT at a time ([`lcdepth_optics::psf::sampled_psf_bytes`]), a
    /// cached `pw × ph` Complex32 spectrum per distinct wavelength, and the two `pw × ph`
    /// planes of a convolution (`pw, ph` the padded FFT sizes of [`FftConv`]).
    pub fn estimated_bytes(&self, w: usize, h: usize) -> Result<u64> {
        use lcdepth_io::budget::product;
        let mut psf_peak = 0u64;
        let mut distinct: Vec<u64> = Vec::new();
        for ch in 0..3 {
            let p = self.pupil(ch, self.rms_key(Seconds(0.0)))?;
            psf_peak = psf_peak.max(lcdepth_optics::psf::sampled_psf_bytes(&p, &self.sampling));
            let bits = self.wavelengths_m[ch].to_bits();
            if !distinct.contains(&bits) {
                distinct.push(bits);
            }
        }
        let r = self.sampling.radius_px;
        let pad = |n: usize| {
            let need = n.saturating_add(r.saturating_mul(2)).min(1 << 40);
            lcdepth_optics::psf::fft_size_at_least(need) as u64
        };
        let plane = product(&[pad(w), pad(h), 8]);
        let planes = product(&[plane, distinct.len() as u64 + 2]);
        Ok(psf_peak.saturating_add(planes))
    }

    /// The quantised RMS key of time `t`.
    fn rms_key(&self, t: Seconds) -> i64 {
        (self.camera.transient.rms_aberration(t) / RMS_STEP_WAVES).round() as i64
    }

    /// The pupil of channel `ch` with the RMS aberration `key·RMS_STEP_WAVES` (waves at the
    /// transient's wavelength).
    pub fn pupil(&self, ch: usize, key: i64) -> Result<PupilSpec> {
        let lambda = self.wavelengths_m[ch];
        let mut p = self
            .camera
            .pupil_at(Seconds(0.0), Meters(lambda))
            .ok_or_else(|| RenderError::Option {
                key: "lens.lc_to_main_mm",
                message: "the stop has no finite exit pupil (it sits at the main lens focus)"
                    .into(),
            })?;
        let rms =
            key as f64 * RMS_STEP_WAVES * self.camera.transient.aberration.wavelength_m / lambda;
        p.aberration = lcdepth_optics::zernike::scale_to_rms(&self.camera.psf.zernike, rms);
        Ok(p)
    }

    /// The pixel kernel of channel `ch` at time `t` (cached).
    pub fn kernel(&self, ch: usize, t: Seconds) -> Result<Arc<PixelPsf>> {
        self.kernel_by_key(ch, self.rms_key(t))
    }

    fn kernel_by_key(&self, ch: usize, key: i64) -> Result<Arc<PixelPsf>> {
        let lam = self.wavelengths_m[ch].to_bits();
        if let Some(k) = lock(&self.kernels).get(&(lam, key)) {
            return Ok(k.clone());
        }
        let k = Arc::new(pixel_psf(&self.pupil(ch, key)?, &self.sampling)?);
        lock(&self.kernels).insert((lam, key), k.clone());
        Ok(k)
    }

    /// Convolves the three channels of `img` with the kernels at time `t` (the frame's
    /// reference time).
    pub fn apply(&self, img: &mut RadianceImage, t: Seconds) -> Result<()> {
        let key = self.rms_key(t);
        let conv = FftConv::new(img.width, img.height, self.sampling.radius_px);
        for ch in 0..3 {
            let skey = (self.wavelengths_m[ch].to_bits(), key, img.width, img.height);
            let cached = lock(&self.spectra).get(&skey).cloned();
            let spectrum = match cached {
                Some(s) => s,
                None => {
                    let k = self.kernel_by_key(ch, key)?;
                    let s = Arc::new(conv.kernel_spectrum(&k));
                    lock(&self.spectra).insert(skey, s.clone());
                    s
                }
            };
            let mut plane: Vec<f32> = img.data.iter().map(|v| v[ch]).collect();
            conv.convolve(&mut plane, &spectrum);
            for (v, p) in img.data.iter_mut().zip(&plane) {
                v[ch] = p.max(0.0);
            }
        }
        Ok(())
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// A zero-padded 2D FFT convolution of a `w × h` plane with a `(2r+1)²` kernel.
pub struct FftConv {
    w: usize,
    h: usize,
    r: usize,
    pw: usize,
    ph: usize,
    row_fwd: Arc<dyn Fft<f32>>,
    row_inv: Arc<dyn Fft<f32>>,
    col_fwd: Arc<dyn Fft<f32>>,
    col_inv: Arc<dyn Fft<f32>>,
}

impl FftConv {
    /// Plans the transforms for a `w × h` image and kernel radius `r`.
    pub fn new(w: usize, h: usize, r: usize) -> Self {
        let (pw, ph) = (
            lcdepth_optics::psf::fft_size_at_least(w + 2 * r),
            lcdepth_optics::psf::fft_size_at_least(h + 2 * r),
        );
        let mut planner = FftPlanner::<f32>::new();
        Self {
            w,
            h,
            r,
            pw,
            ph,
            row_fwd: planner.plan_fft_forward(pw),
            row_inv: planner.plan_fft_inverse(pw),
            col_fwd: planner.plan_fft_forward(ph),
            col_inv: planner.plan_fft_inverse(ph),
        }
    }

    fn rows(buf: &mut [Complex32], n: usize, fft: &Arc<dyn Fft<f32>>) {
        let scratch_len = fft.get_inplace_scratch_len();
        buf.par_chunks_mut(n).for_each_init(
            || vec![Complex32::new(0.0, 0.0); scratch_len],
            |scratch, row| fft.process_with_scratch(row, scratch),
        );
    }

    /// `src` (`rows × cols`, row-major) transposed. Each task writes `BLOCK` output rows (source
    /// columns) and reads the source a cache line (8 values) at a time, instead of one value
    /// per source row and output value.
    fn transpose(src: &[Complex32], rows: usize, cols: usize) -> Vec<Complex32> {
        const BLOCK: usize = 8;
        let mut dst = vec![Complex32::new(0.0, 0.0); src.len()];
        dst.par_chunks_mut(rows * BLOCK)
            .enumerate()
            .for_each(|(b, out)| {
                let c0 = b * BLOCK;
                let n = out.len() / rows;
                for r in 0..rows {
                    let line = &src[r * cols + c0..r * cols + c0 + n];
                    for (j, &v) in line.iter().enumerate() {
                        out[j * rows + r] = v;
                    }
                }
            });
        dst
    }

    /// Forward 2D transform of a `pw × ph` field; the result is stored transposed
    /// (`[kx·ph + ky]`).
    fn forward(&self, mut buf: Vec<Complex32>) -> Vec<Complex32> {
        Self::rows(&mut buf, self.pw, &self.row_fwd);
        let mut t = Self::transpose(&buf, self.ph, self.pw);
        Self::rows(&mut t, self.ph, &self.col_fwd);
        t
    }

    /// The spectrum of a kernel, centred at the origin with wrap-around. The image is upright
    /// (the lens inverts it; [`crate::camera::RenderCamera::film_point`] negates both film
    /// axes), so the kernel is the sensor-frame PSF turned by 180°.
    pub fn kernel_spectrum(&self, k: &PixelPsf) -> Vec<Complex32> {
        let mut buf = vec![Complex32::new(0.0, 0.0); self.pw * self.ph];
        let r = k.radius_px as isize;
        let n = k.size();
        for ky in 0..n {
            for kx in 0..n {
                // Image offset (dx, dy) = −(sensor offset).
                let dx = r - kx as isize;
                let dy = r - ky as isize;
                let x = dx.rem_euclid(self.pw as isize) as usize;
                let y = dy.rem_euclid(self.ph as isize) as usize;
                buf[y * self.pw + x].re += k.data[ky * n + kx] as f32;
            }
        }
        self.forward(buf)
    }

    /// Convolves a `w × h` plane in place with a kernel spectrum from [`Self::kernel_spectrum`]
    /// (edges replicated into the padding).
    pub fn convolve(&self, plane: &mut [f32], spectrum: &[Complex32]) {
        let (w, h, r, pw) = (self.w, self.h, self.r as isize, self.pw);
        let mut buf = vec![Complex32::new(0.0, 0.0); pw * self.ph];
        buf.par_chunks_mut(pw)
            .enumerate()
            .take(h + 2 * self.r)
            .for_each(|(py, row)| {
                let y = (py as isize - r).clamp(0, h as isize - 1) as usize;
                for (px, v) in row.iter_mut().enumerate().take(w + 2 * self.r) {
                    let x = (px as isize - r).clamp(0, w as isize - 1) as usize;
                    v.re = plane[y * w + x];
                }
            });
        let mut t = self.forward(buf);
        let scale = 1.0 / (self.pw * self.ph) as f32;
        t.par_iter_mut()
            .zip(spectrum.par_iter())
            .for_each(|(a, b)| *a = *a * *b * scale);
        Self::rows(&mut t, self.ph, &self.col_inv);
        let mut buf = Self::transpose(&t, self.pw, self.ph);
        Self::rows(&mut buf, pw, &self.row_inv);
        plane.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
            let src = &buf[(y + self.r) * pw + self.r..];
            for (o, s) in out.iter_mut().zip(src) {
                *o = s.re;
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transpose_moves_every_value() {
        // Shapes with and without a whole last block of columns, against the definition.
        for (rows, cols) in [(3, 8), (5, 13), (16, 1), (1, 17), (9, 24)] {
            let src: Vec<Complex32> = (0..rows * cols)
                .map(|i| Complex32::new(i as f32, -(i as f32) * 0.5))
                .collect();
            let t = FftConv::transpose(&src, rows, cols);
            for r in 0..rows {
                for c in 0..cols {
                    assert_eq!(
                        t[c * rows + r],
                        src[r * cols + c],
                        "{rows}×{cols} at ({r}, {c})"
                    );
                }
            }
        }
    }

    #[test]
    fn fft_convolution_matches_direct_convolution() {
        let (w, h, r) = (37usize, 23usize, 4usize);
        let n = 2 * r + 1;
        // An asymmetric kernel (sums to 1) and a random plane.
        let mut data: Vec<f64> = (0..n * n)
            .map(|i| 1.0 + ((i * 7919) % 13) as f64 + (i % n) as f64)
            .collect();
        let s: f64 = data.iter().sum();
        data.iter_mut().for_each(|v| *v /= s);
        let k = PixelPsf { radius_px: r, data };
        let plane: Vec<f32> = (0..w * h)
            .map(|i| (crate::sampler::hash(&[i as u64]) % 1000) as f32 / 1000.0)
            .collect();
        let conv = FftConv::new(w, h, r);
        let mut out = plane.clone();
        conv.convolve(&mut out, &conv.kernel_spectrum(&k));
        for y in 0..h {
            for x in 0..w {
                let mut acc = 0.0f64;
                for ky in 0..n {
                    for kx in 0..n {
                        // Image offset = −(sensor offset): out(x) = Σ in(x − d)·K(−d).
                        let sx = (x as isize + kx as isize - r as isize).clamp(0, w as isize - 1);
                        let sy = (y as isize + ky as isize - r as isize).clamp(0, h as isize - 1);
                        acc += plane[sy as usize * w + sx as usize] as f64 * k.data[ky * n + kx];
                    }
                }
                let got = out[y * w + x] as f64;
                assert!((got - acc).abs() < 2e-5, "({x}, {y}): {got} vs {acc}");
            }
        }
    }

    #[test]
    fn smooth_sizes() {
        assert_eq!(lcdepth_optics::psf::fft_size_at_least(664), 729); // 3⁶
        assert_eq!(lcdepth_optics::psf::fft_size_at_least(504), 512);
        assert_eq!(lcdepth_optics::psf::fft_size_at_least(1), 1);
        assert_eq!(lcdepth_optics::psf::fft_size_at_least(7), 8);
        assert_eq!(lcdepth_optics::psf::fft_size_at_least(10), 12);
    }
}
