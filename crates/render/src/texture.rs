//! Textures: decoded once to linear f32 RGBA, sampled without mipmaps with bilinear (or,
//! when the glTF sampler asks for it, nearest) filtering, glTF wrap modes and
//! KHR_texture_transform.
//!
//! UV (0, 0) is the top-left corner of the image (glTF convention), so texel row 0 is the top
//! row of the file.

use glam::{DVec2, Vec4};

/// How coordinates outside [0, 1] are mapped (glTF sampler wrap modes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wrap {
    /// REPEAT (glTF default).
    Repeat,
    /// CLAMP_TO_EDGE.
    Clamp,
    /// MIRRORED_REPEAT.
    Mirror,
}

impl Wrap {
    #[inline]
    fn index(self, i: i64, n: usize) -> usize {
        let n = n as i64;
        let k = match self {
            Wrap::Repeat => i.rem_euclid(n),
            Wrap::Clamp => i.clamp(0, n - 1),
            Wrap::Mirror => {
                let m = i.rem_euclid(2 * n);
                if m >= n { 2 * n - 1 - m } else { m }
            }
        };
        k as usize
    }
}

/// A decoded image in linear RGBA (colour channels already converted from sRGB when the image
/// holds colour).
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Columns.
    pub width: usize,
    /// Rows (row 0 = top = v 0).
    pub height: usize,
    /// Linear RGBA texels, row-major.
    pub texels: Vec<Vec4>,
}

/// The sRGB electro-optical transfer function (IEC 61966-2-1): encoded value → linear.
#[inline]
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

impl Image {
    /// Builds a linear image from 8-bit sRGB-encoded RGBA (alpha is linear).
    pub fn from_srgb8(width: usize, height: usize, rgba: &[u8]) -> Self {
        let lut: Vec<f32> = (0..256).map(|i| srgb_to_linear(i as f32 / 255.0)).collect();
        let texels = rgba
            .chunks_exact(4)
            .map(|p| {
                Vec4::new(
                    lut[p[0] as usize],
                    lut[p[1] as usize],
                    lut[p[2] as usize],
                    p[3] as f32 / 255.0,
                )
            })
            .collect();
        Self {
            width,
            height,
            texels,
        }
    }

    /// Builds a linear image from 16-bit sRGB-encoded RGBA.
    pub fn from_srgb16(width: usize, height: usize, rgba: &[u16]) -> Self {
        let texels = rgba
            .chunks_exact(4)
            .map(|p| {
                let f = |v: u16| srgb_to_linear(v as f32 / 65535.0);
                Vec4::new(f(p[0]), f(p[1]), f(p[2]), p[3] as f32 / 65535.0)
            })
            .collect();
        Self {
            width,
            height,
            texels,
        }
    }

    #[inline]
    fn texel(&self, x: usize, y: usize) -> Vec4 {
        self.texels[y * self.width + x]
    }
}

/// The affine UV transform of KHR_texture_transform: `uv' = T·R·S·uv`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UvTransform {
    /// Offset (UV units).
    pub offset: DVec2,
    /// Rotation (rad): rotates UVs counter-clockwise, i.e. `u' = cos·u + sin·v`,
    /// `v' = −sin·u + cos·v` before the offset.
    pub rotation: f64,
    /// Scale per axis.
    pub scale: DVec2,
}

impl Default for UvTransform {
    fn default() -> Self {
        Self {
            offset: DVec2::ZERO,
            rotation: 0.0,
            scale: DVec2::ONE,
        }
    }
}

impl UvTransform {
    /// Applies the transform.
    #[inline]
    pub fn apply(&self, uv: DVec2) -> DVec2 {
        let s = uv * self.scale;
        if self.rotation == 0.0 {
            return s + self.offset;
        }
        let (sin, cos) = self.rotation.sin_cos();
        DVec2::new(cos * s.x + sin * s.y, -sin * s.x + cos * s.y) + self.offset
    }
}

/// A texture reference as a material uses it: which image, which UV set, how it is sampled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TextureRef {
    /// Index into [`crate::Scene::images`].
    pub image: usize,
    /// UV set (TEXCOORD_n).
    pub tex_coord: u32,
    /// KHR_texture_transform, identity if absent.
    pub transform: UvTransform,
    /// Wrap along u.
    pub wrap_s: Wrap,
    /// Wrap along v.
    pub wrap_t: Wrap,
    /// Nearest-neighbour instead of bilinear (glTF magFilter NEAREST).
    pub nearest: bool,
}

impl TextureRef {
    /// Samples `img` at `uv` (before the transform).
    pub fn sample(&self, img: &Image, uv: DVec2) -> Vec4 {
        let uv = self.transform.apply(uv);
        let (w, h) = (img.width, img.height);
        let x = uv.x * w as f64 - 0.5;
        let y = uv.y * h as f64 - 0.5;
        if self.nearest {
            let xi = self.wrap_s.index((x + 0.5).floor() as i64, w);
            let yi = self.wrap_t.index((y + 0.5).floor() as i64, h);
            return img.texel(xi, yi);
        }
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let xa = self.wrap_s.index(x0, w);
        let xb = self.wrap_s.index(x0 + 1, w);
        let ya = self.wrap_t.index(y0, h);
        let yb = self.wrap_t.index(y0 + 1, h);
        let top = img.texel(xa, ya) * (1.0 - fx) + img.texel(xb, ya) * fx;
        let bot = img.texel(xa, yb) * (1.0 - fx) + img.texel(xb, yb) * fx;
        top * (1.0 - fy) + bot * fy
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tex(wrap: Wrap) -> TextureRef {
        TextureRef {
            image: 0,
            tex_coord: 0,
            transform: UvTransform::default(),
            wrap_s: wrap,
            wrap_t: wrap,
            nearest: false,
        }
    }

    #[test]
    fn srgb_decoding_matches_the_standard() {
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-6);
        // sRGB 0.5 → 0.21404 linear (IEC 61966-2-1).
        assert!((srgb_to_linear(0.5) - 0.214_041).abs() < 1e-5);
    }

    #[test]
    fn bilinear_interpolates_between_texel_centres_and_wraps() {
        // 2×1 image: black, white (linear after decoding 0 and 255).
        let img = Image::from_srgb8(2, 1, &[0, 0, 0, 255, 255, 255, 255, 255]);
        let t = tex(Wrap::Clamp);
        assert_eq!(t.sample(&img, DVec2::new(0.25, 0.5)).x, 0.0); // texel 0 centre
        assert_eq!(t.sample(&img, DVec2::new(0.75, 0.5)).x, 1.0); // texel 1 centre
        assert!((t.sample(&img, DVec2::new(0.5, 0.5)).x - 0.5).abs() < 1e-6);
        assert_eq!(t.sample(&img, DVec2::new(1.5, 0.5)).x, 1.0); // clamped
        // Repeat: u = 0 lies halfway between texel 1 (wrapped) and texel 0.
        assert!((tex(Wrap::Repeat).sample(&img, DVec2::new(0.0, 0.5)).x - 0.5).abs() < 1e-6);
        assert_eq!(tex(Wrap::Repeat).sample(&img, DVec2::new(1.25, 0.5)).x, 0.0);
        // Mirror: u in [1, 2] reads the image backwards.
        assert_eq!(tex(Wrap::Mirror).sample(&img, DVec2::new(1.25, 0.5)).x, 1.0);
        assert_eq!(tex(Wrap::Mirror).sample(&img, DVec2::new(1.75, 0.5)).x, 0.0);
    }

    #[test]
    fn texture_transform_follows_the_extension_example() {
        // KHR_texture_transform README: offset [0, 1], rotation π/2, scale 0.5 maps the unit
        // square onto the lower-left quadrant [0, 0.5] × [0.5, 1].
        let t = UvTransform {
            offset: DVec2::new(0.0, 1.0),
            rotation: std::f64::consts::FRAC_PI_2,
            scale: DVec2::splat(0.5),
        };
        for (u, v) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
            let p = t.apply(DVec2::new(u, v));
            assert!(
                (-1e-12..=0.5 + 1e-12).contains(&p.x) && (0.5 - 1e-12..=1.0 + 1e-12).contains(&p.y),
                "{u},{v} → {p}"
            );
        }
    }
}
