//! Textures: decoded once to linear f32 RGBA, sampled without mipmaps with bilinear (or,
//! when the glTF sampler asks for it, nearest) filtering, glTF wrap modes and
//! KHR_texture_transform.
//!
//! UV (0, 0) is the top-left corner of the image (glTF convention), so texel row 0 is the top
//! row of the file.

use glam::{DVec2, Vec2, Vec4};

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
    /// Maps a texture coordinate to [0, 1] without integer division: REPEAT keeps the
    /// fractional part, MIRRORED_REPEAT folds the period-2 fractional part, CLAMP_TO_EDGE
    /// clamps. (f32: at |u| = 2^k the fraction keeps 23 − k bits, e.g. 1/16 of a texel of a
    /// 4096-texel image at u = 500.)
    #[inline(always)]
    fn fold(self, u: f32) -> f32 {
        match self {
            Wrap::Repeat => (u - floor_f32(u)).min(1.0),
            Wrap::Clamp => u.clamp(0.0, 1.0),
            Wrap::Mirror => {
                let m = u - 2.0 * floor_f32(0.5 * u);
                (if m > 1.0 { 2.0 - m } else { m }).clamp(0.0, 1.0)
            }
        }
    }

    /// The two texel indices and the weight of the second for bilinear filtering at
    /// coordinate `u` on an axis of `n` texels (texel k's centre at (k + ½)/n).
    #[inline(always)]
    fn bilinear(self, u: f32, n: usize) -> (usize, usize, f32) {
        let last = n as f32 - 1.0;
        let c = self.fold(u) * n as f32 - 0.5;
        if self == Wrap::Repeat {
            // c ∈ [−½, n − ½]: the neighbours of the edge wrap around.
            let x0 = floor_f32(c);
            let f = c - x0;
            let i0 = if x0 < 0.0 {
                n - 1
            } else {
                (x0 as usize).min(n - 1)
            };
            let i1 = if x0 + 1.0 > last {
                0
            } else {
                (x0 + 1.0) as usize
            };
            (i0, i1, f)
        } else {
            // Clamped (mirroring repeats the edge texel at the fold, like clamping).
            let c = c.clamp(0.0, last);
            let x0 = floor_f32(c);
            let i0 = x0 as usize;
            (i0, (i0 + 1).min(n - 1), c - x0)
        }
    }

    /// The texel index for nearest filtering at coordinate `u`.
    #[inline(always)]
    fn nearest(self, u: f32, n: usize) -> usize {
        let k = (self.fold(u) * n as f32) as usize;
        if k >= n {
            if self == Wrap::Repeat { 0 } else { n - 1 }
        } else {
            k
        }
    }
}

/// Texel storage: 8-bit sources keep their sRGB bytes (4 bytes a texel, decoded through a
/// 256-entry table at fetch: the same linear values as decoding up front, in a quarter of the
/// memory, which keeps large textures in cache); 16-bit sources are decoded to linear f32.
#[derive(Debug, Clone, PartialEq)]
enum Texels {
    /// sRGB-encoded RGB and linear alpha bytes, with the decoding table of the colour bytes.
    Srgb8 {
        rgba: Vec<[u8; 4]>,
        lut: Box<[f32; 256]>,
    },
    /// Linear RGBA.
    Linear(Vec<Vec4>),
}

/// A decoded image in linear RGBA (colour channels converted from sRGB when the image holds
/// colour).
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Columns.
    pub width: usize,
    /// Rows (row 0 = top = v 0).
    pub height: usize,
    texels: Texels,
}

/// The sRGB electro-optical transfer function (IEC 61966-2-1): encoded value → linear.
#[inline(always)]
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
        let mut lut = Box::new([0f32; 256]);
        for (i, v) in lut.iter_mut().enumerate() {
            *v = srgb_to_linear(i as f32 / 255.0);
        }
        let rgba = rgba
            .chunks_exact(4)
            .map(|p| [p[0], p[1], p[2], p[3]])
            .collect();
        Self {
            width,
            height,
            texels: Texels::Srgb8 { rgba, lut },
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
            texels: Texels::Linear(texels),
        }
    }

    /// Linear RGBA of texel (x, y).
    #[inline(always)]
    pub fn texel(&self, x: usize, y: usize) -> Vec4 {
        let i = y * self.width + x;
        match &self.texels {
            Texels::Srgb8 { rgba, lut } => {
                let p = rgba[i];
                Vec4::new(
                    lut[p[0] as usize],
                    lut[p[1] as usize],
                    lut[p[2] as usize],
                    p[3] as f32 * (1.0 / 255.0),
                )
            }
            Texels::Linear(t) => t[i],
        }
    }
}

/// `x.floor()` for |x| < 2²³ without a library call (baseline x86-64 has no rounding
/// instruction); larger f32 values are integers already.
#[inline(always)]
fn floor_f32(x: f32) -> f32 {
    if x.abs() < 8_388_608.0 {
        let t = x as i32 as f32;
        if t > x { t - 1.0 } else { t }
    } else {
        x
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

impl UvTransform {
    /// [`Self::apply`] in f32.
    #[inline(always)]
    pub fn apply_f32(&self, uv: Vec2) -> Vec2 {
        let s = uv * self.scale.as_vec2();
        if self.rotation == 0.0 {
            return s + self.offset.as_vec2();
        }
        let (sin, cos) = (self.rotation as f32).sin_cos();
        Vec2::new(cos * s.x + sin * s.y, -sin * s.x + cos * s.y) + self.offset.as_vec2()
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
    /// Samples `img` at `uv` (before the transform), in f32.
    #[inline(always)]
    pub fn sample(&self, img: &Image, uv: Vec2) -> Vec4 {
        let uv = self.transform.apply_f32(uv);
        let (w, h) = (img.width, img.height);
        if self.nearest {
            return img.texel(self.wrap_s.nearest(uv.x, w), self.wrap_t.nearest(uv.y, h));
        }
        let (xa, xb, fx) = self.wrap_s.bilinear(uv.x, w);
        let (ya, yb, fy) = self.wrap_t.bilinear(uv.y, h);
        let top = img.texel(xa, ya).lerp(img.texel(xb, ya), fx);
        let bot = img.texel(xa, yb).lerp(img.texel(xb, yb), fx);
        top.lerp(bot, fy)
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
        assert_eq!(t.sample(&img, Vec2::new(0.25, 0.5)).x, 0.0); // texel 0 centre
        assert_eq!(t.sample(&img, Vec2::new(0.75, 0.5)).x, 1.0); // texel 1 centre
        assert!((t.sample(&img, Vec2::new(0.5, 0.5)).x - 0.5).abs() < 1e-6);
        assert_eq!(t.sample(&img, Vec2::new(1.5, 0.5)).x, 1.0); // clamped
        // Repeat: u = 0 lies halfway between texel 1 (wrapped) and texel 0.
        assert!((tex(Wrap::Repeat).sample(&img, Vec2::new(0.0, 0.5)).x - 0.5).abs() < 1e-6);
        assert_eq!(tex(Wrap::Repeat).sample(&img, Vec2::new(1.25, 0.5)).x, 0.0);
        // Mirror: u in [1, 2] reads the image backwards.
        assert_eq!(tex(Wrap::Mirror).sample(&img, Vec2::new(1.25, 0.5)).x, 1.0);
        assert_eq!(tex(Wrap::Mirror).sample(&img, Vec2::new(1.75, 0.5)).x, 0.0);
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
