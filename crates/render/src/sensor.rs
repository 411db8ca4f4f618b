//! The ideal sensor: a fixed exposure maps radiance linearly to the 8-bit range and saturates.
//!
//! Its `exposure_scale` fixes the default radiance unit of [`crate::stack::RenderOptions`];
//! frames and the all-in-focus image are formed by the physical chain of [`crate::formation`]
//! (the all-in-focus image with diffraction and noise off).

use crate::film::RadianceImage;
use lcdepth_io::raster::{PixelLayout, Raster};

/// An ideal linear sensor with a fixed exposure: `DN = round(255 · clamp(exposure_scale · L, 0, 1))`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IdealSensor {
    /// Fraction of full scale per unit radiance. The default 0.8 puts a white diffuse surface
    /// under an ambient dome of radiance 1 at 80 % of full scale (DN 204).
    pub exposure_scale: f32,
}

impl Default for IdealSensor {
    fn default() -> Self {
        Self {
            exposure_scale: 0.8,
        }
    }
}

impl IdealSensor {
    /// Quantises one value.
    #[inline]
    pub fn dn(&self, radiance: f32) -> u8 {
        let v = radiance * self.exposure_scale;
        if v.is_nan() {
            0
        } else {
            (v.clamp(0.0, 1.0) * 255.0).round() as u8
        }
    }

    /// Exposes a radiance image to 8-bit RGB (row-major, interleaved).
    pub fn expose(&self, img: &RadianceImage) -> Raster<u8> {
        let mut data = Vec::with_capacity(img.data.len() * 3);
        for v in &img.data {
            data.extend_from_slice(&[self.dn(v.x), self.dn(v.y), self.dn(v.z)]);
        }
        Raster {
            width: img.width,
            height: img.height,
            layout: PixelLayout::Rgb,
            data,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn white_diffuse_under_unit_ambient_is_80_percent() {
        let s = IdealSensor::default();
        assert_eq!(s.dn(1.0), 204);
        assert_eq!(s.dn(0.0), 0);
        assert_eq!(s.dn(10.0), 255);
        assert_eq!(s.dn(f32::NAN), 0);
    }
}
