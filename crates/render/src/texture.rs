//! Textures: 8-bit images kept as sRGB bytes (16-bit ones decoded to linear f32), sampled
//! with bilinear (or, when the glTF sampler asks for it, nearest) filtering, glTF wrap modes
//! and KHR_texture_transform. Each image also carries a mip pyramid (box-filtered in linear
//! space) for footprint-filtered lookups ([`TextureRef::sample_footprint`]).
//!
//! UV (0, 0) is the top-left corner of the image (glTF convention), so texel row 0 is the top
//! row of the file.

// Lane loops index several arrays by the lane on purpose (the form LLVM vectorises).
#![allow(clippy::needless_range_loop)]

use crate::packet::{PACKET_SIZE, PerRay};
use glam::{DVec2, Vec2, Vec4};
use lcdepth_simd::{Vf, Vi};

/// [`PACKET_SIZE`] f32 lanes: one value per lookup of a packet.
type F = Vf<PACKET_SIZE>;

/// [`PACKET_SIZE`] i32 lanes.
type I = Vi<PACKET_SIZE>;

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

    /// [`Self::fold`] of each lane, with selects: the same operations.
    #[inline(always)]
    fn fold_packet(self, u: F) -> F {
        let (zero, one) = (Vf::splat(0.0), Vf::splat(1.0));
        match self {
            // `min_or(1)` is `f32::min(1)`: 1 for NaN.
            Wrap::Repeat => (u - floor_packet(u)).min_or(one),
            Wrap::Clamp => clamp_packet(u, zero, one),
            Wrap::Mirror => {
                let two = Vf::splat(2.0);
                let m = u - two * floor_packet(Vf::splat(0.5) * u);
                let m = m.cmp(one, |m, one| m > one).select(two - m, m);
                clamp_packet(m, zero, one)
            }
        }
    }

    /// [`Self::bilinear`] of each lane (coordinates `u` on axes of `n` texels, `n` below
    /// 2³¹), with selects and i32 indices: the same values.
    #[inline(always)]
    fn bilinear_packet(self, u: F, n: I) -> (I, I, F) {
        let nf = n.to_f32();
        let last = nf - Vf::splat(1.0);
        let n1 = n.map(|n| n - 1);
        let c = self.fold_packet(u) * nf - Vf::splat(0.5);
        // The integers below are within ±(n + 1), n < 2²² ([`MAX_PACKET_AXIS`]), so
        // `integer_to_i32_small` gives what `as i32` (and `as usize`) gives.
        if self == Wrap::Repeat {
            // c ∈ [−½, n − ½] (the fold is in [0, 1]): x0 ≥ −1 and finite.
            let x0 = floor_packet(c);
            let i0 = x0
                .lt(Vf::splat(0.0))
                .select_i(n1, x0.integer_to_i32_small().zip(n1, i32::min));
            let x1 = x0 + Vf::splat(1.0);
            let past = x1.cmp(last, |x, l| x > l);
            let i1 = past.select_i(Vi::splat(0), x1.integer_to_i32_small());
            (i0, i1, c - x0)
        } else {
            let c = clamp_packet(c, Vf::splat(0.0), last);
            let x0 = floor_packet(c);
            // `as usize` here: x0 ∈ [0, n − 1], or NaN, which gives 0.
            let i0 = x0
                .cmp(x0, |a, b| a == b)
                .select_i(x0.integer_to_i32_small(), Vi::splat(0));
            let i1 = i0.zip(n1, |i, n1| (i + 1).min(n1));
            (i0, i1, c - x0)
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

/// Texel storage of all levels, level after level (the layout of [`Image`]'s level table):
/// 8-bit sources keep their sRGB bytes (4 bytes a texel, decoded through a 256-entry table at
/// fetch: the same linear values as decoding up front, in a quarter of the memory, which keeps
/// large textures in cache); 16-bit sources are decoded to linear f32.
#[derive(Debug, Clone, PartialEq)]
enum Texels {
    /// sRGB-encoded RGB and linear alpha bytes packed little-endian (red in the low byte),
    /// with the decoding table of the colour bytes (the form the AVX2 blend
    /// [`lcdepth_simd::rgba8::bilinear_x8`] reads).
    Srgb8 {
        /// Packed texels of all levels.
        texels: Vec<u32>,
        /// Linear value of each sRGB colour byte.
        lut: &'static [f32; 256],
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
    /// The image (level 0) and its mip levels 1, 2, … down to 1 × 1 (level k:
    /// `max(1, ⌊w/2^k⌋) × max(1, ⌊h/2^k⌋)`).
    levels: Vec<Level>,
    /// The texels of all levels.
    texels: Texels,
}

/// One level of a mip pyramid: texel (x, y) is texel `offset + y·width + x` of the image.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Level {
    width: usize,
    height: usize,
    offset: usize,
}

/// The sRGB opto-electronic transfer function (IEC 61966-2-1): linear → encoded value.
#[inline]
pub fn linear_to_srgb(l: f32) -> f32 {
    if l <= 0.003_130_8 {
        12.92 * l
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    }
}

/// Box-filters `src` (`w` × `h`, linear RGBA) to `nw` × `nh` (each at most the source size):
/// every destination texel is the area-weighted mean of the source texels its footprint
/// covers (exact box resampling, also for odd sizes), one axis after the other.
fn box_downsample(src: &[Vec4], w: usize, h: usize, nw: usize, nh: usize) -> Vec<Vec4> {
    // Weights of source index i for destination j on an axis of n → m texels.
    fn taps(n: usize, m: usize) -> Vec<Vec<(usize, f32)>> {
        let r = n as f64 / m as f64;
        (0..m)
            .map(|j| {
                let (a, b) = (j as f64 * r, (j + 1) as f64 * r);
                let mut t = Vec::new();
                let mut i = a.floor() as usize;
                while (i as f64) < b && i < n {
                    let overlap = (b.min(i as f64 + 1.0) - a.max(i as f64)).max(0.0);
                    if overlap > 0.0 {
                        t.push((i, (overlap / r) as f32));
                    }
                    i += 1;
                }
                t
            })
            .collect()
    }
    let (tx, ty) = (taps(w, nw), taps(h, nh));
    let mut rows = vec![Vec4::ZERO; nw * h];
    for y in 0..h {
        for (x, t) in tx.iter().enumerate() {
            rows[y * nw + x] = t.iter().map(|&(i, wt)| src[y * w + i] * wt).sum();
        }
    }
    let mut out = vec![Vec4::ZERO; nw * nh];
    for (y, t) in ty.iter().enumerate() {
        for x in 0..nw {
            out[y * nw + x] = t.iter().map(|&(i, wt)| rows[i * nw + x] * wt).sum();
        }
    }
    out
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

/// The linear value of each sRGB-encoded byte, one table for every 8-bit image (so that
/// lookups in several images can share it, [`TextureRef::sample_packet_lanes`]).
fn srgb8_table() -> &'static [f32; 256] {
    static TABLE: std::sync::OnceLock<[f32; 256]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| std::array::from_fn(|i| srgb_to_linear(i as f32 / 255.0)))
}

impl Image {
    /// Whether the image is kept as 8-bit sRGB bytes (the form of the AVX2 lookups).
    pub fn is_srgb8(&self) -> bool {
        matches!(self.texels, Texels::Srgb8 { .. })
    }

    /// Builds a linear image from 8-bit sRGB-encoded RGBA (alpha is linear).
    pub fn from_srgb8(width: usize, height: usize, rgba: &[u8]) -> Self {
        let lut = srgb8_table();
        let rgba: Vec<u32> = rgba
            .chunks_exact(4)
            .map(|p| u32::from_le_bytes([p[0], p[1], p[2], p[3]]))
            .collect();
        // Level 0's linear values, then the pyramid below it.
        let linear = rgba.iter().map(|&p| decode_srgb8(p, lut)).collect();
        let (levels, mips) = mip_pyramid(width, height, linear);
        let mut all = rgba;
        for m in &mips[1..] {
            all.extend(m.iter().map(|v| {
                let e = |c: f32| (linear_to_srgb(c.clamp(0.0, 1.0)) * 255.0).round() as u8;
                let a = (v.w.clamp(0.0, 1.0) * 255.0).round() as u8;
                u32::from_le_bytes([e(v.x), e(v.y), e(v.z), a])
            }));
        }
        Self {
            width,
            height,
            levels,
            texels: Texels::Srgb8 { texels: all, lut },
        }
    }

    /// Builds a linear image from 16-bit sRGB-encoded RGBA.
    pub fn from_srgb16(width: usize, height: usize, rgba: &[u16]) -> Self {
        let texels: Vec<Vec4> = rgba
            .chunks_exact(4)
            .map(|p| {
                let f = |v: u16| srgb_to_linear(v as f32 / 65535.0);
                Vec4::new(f(p[0]), f(p[1]), f(p[2]), p[3] as f32 / 65535.0)
            })
            .collect();
        let (levels, mips) = mip_pyramid(width, height, texels);
        Self {
            width,
            height,
            levels,
            texels: Texels::Linear(mips.concat()),
        }
    }

    /// Linear RGBA of texel (x, y).
    #[inline(always)]
    pub fn texel(&self, x: usize, y: usize) -> Vec4 {
        self.texels.get(y * self.width + x)
    }

    /// Number of mip levels below the image itself.
    pub fn mip_levels(&self) -> usize {
        self.levels.len() - 1
    }

    /// Linear RGBA of texel (x, y) of mip level `level` (0 = the image).
    pub fn mip_texel(&self, level: usize, x: usize, y: usize) -> Vec4 {
        let l = self.level(level);
        self.texels.get(l.offset + y * l.width + x)
    }

    /// Size (columns, rows) of mip level `level` (0 = the image).
    pub fn mip_size(&self, level: usize) -> (usize, usize) {
        let l = self.level(level);
        (l.width, l.height)
    }

    #[inline(always)]
    fn level(&self, level: usize) -> &Level {
        &self.levels[level]
    }
}

/// The mip pyramid of a `w × h` image of linear texels `level0`: the level table (level 0
/// first, offsets counted from level 0's first texel) and the levels' texels (level 0 first,
/// then each level the box-filtered half of the one above, down to 1 × 1).
fn mip_pyramid(w: usize, h: usize, level0: Vec<Vec4>) -> (Vec<Level>, Vec<Vec<Vec4>>) {
    let mut levels = vec![Level {
        width: w,
        height: h,
        offset: 0,
    }];
    let mut texels = vec![level0];
    let (mut w, mut h) = (w, h);
    let mut offset = w * h;
    while w > 1 || h > 1 {
        let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
        let next = box_downsample(texels.last().expect("level 0"), w, h, nw, nh);
        levels.push(Level {
            width: nw,
            height: nh,
            offset,
        });
        offset += nw * nh;
        texels.push(next);
        (w, h) = (nw, nh);
    }
    (levels, texels)
}

/// Linear RGBA of packed sRGB bytes (red in the low byte) through the decoding table.
#[inline(always)]
fn decode_srgb8(p: u32, lut: &[f32; 256]) -> Vec4 {
    let [r, g, b, a] = p.to_le_bytes();
    Vec4::new(
        lut[r as usize],
        lut[g as usize],
        lut[b as usize],
        a as f32 * (1.0 / 255.0),
    )
}

impl Texels {
    /// Linear RGBA of texel `i`.
    #[inline(always)]
    fn get(&self, i: usize) -> Vec4 {
        match self {
            Texels::Srgb8 { texels, lut } => decode_srgb8(texels[i], lut),
            Texels::Linear(t) => t[i],
        }
    }
}

/// `log2(x)` for x ≥ 1, piecewise linear between powers of two (exact at them, at most
/// 0.086 low in between), from the float's exponent and mantissa: a mip level needs no more.
#[inline(always)]
fn log2_approx(x: f32) -> f32 {
    let bits = x.to_bits();
    let e = ((bits >> 23) & 0xff) as i32 - 127;
    let m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    e as f32 + (m - 1.0)
}

/// The most texels on an axis of an image the lane-parallel lookups take (their texel
/// coordinates are converted by [`Vf::integer_to_i32_small`]); larger images, which glTF loading
/// refuses anyway ([`crate::gltf_load::MAX_IMAGE_SIDE`]), are looked up lane by lane.
const MAX_PACKET_AXIS: usize = (1 << 22) - 1;

/// [`floor_f32`] of each lane, with selects: the same values. For |x| < 2²³, adding and
/// then subtracting ±2²³ (the sign of x) rounds x to an integer r exactly (the sum lies where
/// the f32 spacing is 1); r − 1 where r > x is the floor, as `floor_f32`'s truncation stepped
/// down, and never −0. This needs no float-to-int conversion, which AVX2 code makes only four
/// lanes at a time ([`Vf::to_i32`]).
#[inline(always)]
fn floor_packet(x: F) -> F {
    let two23 = x
        .to_bits()
        .map(|b| (b & i32::MIN) | 0x4b00_0000)
        .from_bits();
    let r = (x + two23) - two23;
    let stepped = r.cmp(x, |r, x| r > x).select(r - Vf::splat(1.0), r);
    x.map(f32::abs)
        .lt(Vf::splat(8_388_608.0))
        .select(stepped, x)
}

/// `x.clamp(lo, hi)` of each lane (`lo ≤ hi`; NaN stays NaN), with selects.
#[inline(always)]
fn clamp_packet(x: F, lo: F, hi: F) -> F {
    let x = x.lt(lo).select(lo, x);
    hi.lt(x).select(hi, x)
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

/// The mip level of a footprint lookup covering `area` texels of level 0 in an image of
/// `levels` levels, with the uniform number `level_u` (see [`TextureRef::sample_footprint`]):
/// 0 (the point lookup) where `0.55·√area` is at most one texel or NaN.
#[inline(always)]
fn footprint_level(levels: usize, area: f32, level_u: f32) -> u32 {
    let a = 0.3025 * area; // (0.55·w)²
    let top = (levels - 1) as f32;
    let lod = (0.5 * log2_approx(a.min(1e30))).min(top);
    // Where it is used (a > 1), lod ≥ 0: truncation is floor (in i32, which vectorises).
    let l0 = lod as i32;
    // Without a branch: the upper level with probability equal to the fraction (at
    // lod = top the fraction is 0 and the level stays in range).
    let level = l0 + (level_u < lod - l0 as f32) as i32;
    // `a > 1` is false for NaN too.
    if a > 1.0 { level as u32 } else { 0 }
}

/// [`footprint_level`] of each lane (`top`: its image's level count less one, as f32), with
/// selects and i32 levels: the same values.
#[inline(always)]
fn footprint_level_packet(top: F, area: F, level_u: F) -> I {
    let a = Vf::splat(0.3025) * area;
    // `min_or` is `f32::min` with a number as its second operand; the log2 is never NaN.
    let bits = a.min_or(Vf::splat(1e30)).to_bits();
    let e = bits.map(|b| ((b >> 23) & 0xff) - 127);
    let m = bits.map(|b| (b & 0x007f_ffff) | 0x3f80_0000).from_bits();
    let log2 = e.to_f32() + (m - Vf::splat(1.0));
    let lod = (Vf::splat(0.5) * log2).min_or(top);
    // Where the level is used (a > 1), lod ∈ [0, levels − 1]: its truncation is its floor,
    // a small integer. (Elsewhere lod ≥ −64 and the level is discarded.)
    let l0 = floor_packet(lod).integer_to_i32_small();
    // The mask is −1 where true: subtracting it adds one.
    let up = level_u.lt(lod - l0.to_f32());
    let level = l0.zip(Vi(up.0), |l, up| l - up);
    a.cmp(Vf::splat(1.0), |a, one| a > one)
        .select_i(level, Vi::splat(0))
}

/// The 8-bit images of a packet's lanes and their texels: one for every lane, or one per
/// lane.
#[derive(Clone, Copy)]
enum LaneImages<'a> {
    One(&'a Image, &'a [u32]),
    Each(&'a PerRay<&'a Image>, &'a PerRay<&'a [u32]>),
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

    /// [`Self::apply_f32`] of a packet of coordinates `uv[axis][lane]`, the same operations
    /// lane by lane (the rotation's sine and cosine computed once).
    #[inline(always)]
    fn apply_f32_packet(&self, uv: &[PerRay<f32>; 2]) -> [F; 2] {
        let (scale, offset) = (self.scale.as_vec2(), self.offset.as_vec2());
        let s = [
            Vf(uv[0]) * Vf::splat(scale.x),
            Vf(uv[1]) * Vf::splat(scale.y),
        ];
        let s = if self.rotation == 0.0 {
            s
        } else {
            let (sin, cos) = (self.rotation as f32).sin_cos();
            let (sin_v, cos_v) = (Vf::splat(sin), Vf::splat(cos));
            [
                cos_v * s[0] + sin_v * s[1],
                Vf::splat(-sin) * s[0] + cos_v * s[1],
            ]
        };
        [s[0] + Vf::splat(offset.x), s[1] + Vf::splat(offset.y)]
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
    /// Whether lookups may use the mip pyramid (glTF minFilter unset or one of the
    /// `*_MIPMAP_*` modes); `false` for minFilter NEAREST or LINEAR.
    pub mipmaps: bool,
}

impl TextureRef {
    /// Samples `img` at `uv` (before the transform), in f32: a point lookup (bilinear or
    /// nearest) of the full-resolution image.
    #[inline(always)]
    pub fn sample(&self, img: &Image, uv: Vec2) -> Vec4 {
        let uv = self.transform.apply_f32(uv);
        if self.nearest {
            let (w, h) = (img.width, img.height);
            return img.texel(self.wrap_s.nearest(uv.x, w), self.wrap_t.nearest(uv.y, h));
        }
        self.bilinear(img, 0, uv)
    }

    /// Texels of level 0 per unit of UV area: `w·h` times the transform's area scale
    /// `|s_u·s_v|`.
    #[inline(always)]
    pub fn texels_per_uv_area(&self, img: &Image) -> f32 {
        let s = self.transform.scale;
        (img.width * img.height) as f32 * (s.x * s.y).abs() as f32
    }

    /// Samples `img` at `uv` (before the transform) filtered like a box covering `area`
    /// texels of level 0 (a square of side `w = √area`): a bilinear lookup of one of the two
    /// mip levels around `lod = log2(0.55·w)`, the upper one with probability equal to the
    /// fraction of `lod`, chosen by the uniform number `level_u` ∈ [0, 1) (in expectation
    /// the trilinear lookup, with half its texel fetches).
    ///
    /// The 0.55 matches the spread: a box of width w has a standard deviation of
    /// w/√12 = 0.289·w per axis; a bilinear lookup of level L (texels that are box means of
    /// 2^L × 2^L texels, interpolated by a tent of half-width 2^L) has
    /// 2^L·√(1/12 + 1/6) = 0.5·2^L, and mixing levels L and L + 1 at fraction f gives
    /// 0.50–0.56·2^(L+f). Where `0.55·w` is at most one texel (or the texture has no mipmaps,
    /// or nearest filtering) this is the point lookup [`Self::sample`], bit for bit.
    #[inline(always)]
    pub fn sample_footprint(&self, img: &Image, uv: Vec2, area: f32, level_u: f32) -> Vec4 {
        if !self.mipmaps || self.nearest {
            return self.sample(img, uv);
        }
        let level = footprint_level(img.levels.len(), area, level_u) as usize;
        self.bilinear(img, level, self.transform.apply_f32(uv))
    }

    /// [`Self::sample_footprint`] of a packet of [`PACKET_SIZE`] lookups (`area: None`:
    /// [`Self::sample`] of each), with the same value per lane: for bilinear lookups of 8-bit
    /// images on the AVX2 path by lane loops (level choice, transform, wrap folding, texel
    /// indices and weights) and the gathers and blends of
    /// [`lcdepth_simd::rgba8::bilinear_x8`], otherwise lane by lane. Coordinates are
    /// `uv[axis][lane]`, the result `out[channel][lane]` (linear RGBA).
    #[inline(always)]
    pub fn sample_packet(
        &self,
        img: &Image,
        uv: &[PerRay<f32>; 2],
        area: Option<&PerRay<f32>>,
        level_u: &PerRay<f32>,
    ) -> [PerRay<f32>; 4] {
        if let (Texels::Srgb8 { texels, lut }, false) = (&img.texels, self.nearest) {
            let footprints = area.filter(|_| self.mipmaps).map(|area| (area, level_u));
            let lanes = LaneImages::One(img, texels);
            if let Some(out) = self.bilinear_srgb8_packet(lanes, lut, uv, footprints) {
                return out;
            }
        }
        let mut out = [[0.0; PACKET_SIZE]; 4];
        for k in 0..PACKET_SIZE {
            let uv = Vec2::new(uv[0][k], uv[1][k]);
            let v = match area {
                Some(a) => self.sample_footprint(img, uv, a[k], level_u[k]),
                None => self.sample(img, uv),
            };
            (out[0][k], out[1][k], out[2][k], out[3][k]) = (v.x, v.y, v.z, v.w);
        }
        out
    }

    /// Bilinear lookups of a packet in the 8-bit `texels` of `img` (decoding table `lut`) by
    /// [`Self::bilinear_srgb8_packet_avx2`] on the AVX2 path; `None` where that does not run (no
    /// AVX2, or 2³¹ texels or more): the caller looks up lane by lane.
    ///
    /// Not inlined: one copy of the lane loops, compiled for AVX2 inside
    /// [`lcdepth_simd::run`], serves every call site (copies inlined into each material pass
    /// made the render loop's code twice as large, and slower).
    #[inline(never)]
    fn bilinear_srgb8_packet(
        &self,
        images: LaneImages<'_>,
        lut: &[f32; 256],
        uv: &[PerRay<f32>; 2],
        footprints: Option<(&PerRay<f32>, &PerRay<f32>)>,
    ) -> Option<[PerRay<f32>; 4]> {
        let fits = |img: &Image, texels: &[u32]| {
            let base = img.level(0);
            texels.len() <= lcdepth_simd::rgba8::MAX_VALUES
                && base.width <= MAX_PACKET_AXIS
                && base.height <= MAX_PACKET_AXIS
        };
        let all_fit = match images {
            LaneImages::One(img, texels) => fits(img, texels),
            LaneImages::Each(imgs, texels) => (0..PACKET_SIZE).all(|k| fits(imgs[k], texels[k])),
        };
        if !lcdepth_simd::active() || !all_fit {
            return None;
        }
        lcdepth_simd::run(
            #[inline(always)]
            || self.bilinear_srgb8_packet_avx2(images, lut, uv, footprints),
        )
    }

    /// [`Self::sample_packet`] where lane `k` looks up `images[image_of[k]]` (the same
    /// value per lane as `sample_packet` of that image): for the lanes of a packet on
    /// materials that differ only in their base-colour image
    /// ([`crate::scene::Scene::shading_class`]). Lanes of 8-bit images take the AVX2 lookups
    /// together; otherwise each lane is looked up on its own.
    pub fn sample_packet_lanes(
        &self,
        images: &[Image],
        image_of: &PerRay<usize>,
        uv: &[PerRay<f32>; 2],
        area: Option<&PerRay<f32>>,
        level_u: &PerRay<f32>,
    ) -> [PerRay<f32>; 4] {
        let first = image_of[0];
        if image_of.iter().all(|&i| i == first) {
            return self.sample_packet(&images[first], uv, area, level_u);
        }
        let imgs: PerRay<&Image> = std::array::from_fn(|k| &images[image_of[k]]);
        if let (Texels::Srgb8 { lut, .. }, false) = (&imgs[0].texels, self.nearest) {
            let mut texels: PerRay<&[u32]> = [&[]; PACKET_SIZE];
            let mut shared = true;
            for k in 0..PACKET_SIZE {
                match &imgs[k].texels {
                    Texels::Srgb8 { texels: t, lut: l } if std::ptr::eq(*l, *lut) => texels[k] = t,
                    _ => shared = false,
                }
            }
            let footprints = area.filter(|_| self.mipmaps).map(|area| (area, level_u));
            let lanes = LaneImages::Each(&imgs, &texels);
            if shared && let Some(out) = self.bilinear_srgb8_packet(lanes, lut, uv, footprints) {
                return out;
            }
        }
        let mut out = [[0.0; PACKET_SIZE]; 4];
        for k in 0..PACKET_SIZE {
            let p = Vec2::new(uv[0][k], uv[1][k]);
            let v = match area {
                Some(a) => self.sample_footprint(imgs[k], p, a[k], level_u[k]),
                None => self.sample(imgs[k], p),
            };
            (out[0][k], out[1][k], out[2][k], out[3][k]) = (v.x, v.y, v.z, v.w);
        }
        out
    }

    /// The body of [`Self::bilinear_srgb8_packet`] (compiled into its AVX2 function): per
    /// lane the level of [`footprint_level`] (0 without `footprints`, which are `(area,
    /// level_u)`), the transform of [`UvTransform::apply_f32`] and the texel indices and
    /// weights of [`Wrap::bilinear`], computed in lane loops, then the gathers and the blend
    /// by [`lcdepth_simd::rgba8::bilinear_x8`] (`None` where it does not run).
    #[inline(always)]
    fn bilinear_srgb8_packet_avx2(
        &self,
        images: LaneImages<'_>,
        lut: &[f32; 256],
        uv: &[PerRay<f32>; 2],
        footprints: Option<(&PerRay<f32>, &PerRay<f32>)>,
    ) -> Option<[PerRay<f32>; 4]> {
        // The level table rows of the lanes (all within i32: the texels are).
        // (No `array::map` here: it is not always inlined into large callers.)
        let row = |l: &Level| [l.width as i32, l.height as i32, l.offset as i32];
        let [w, h, offset] = match (footprints, images) {
            (None, LaneImages::One(img, _)) => {
                let r = row(img.level(0));
                [Vi::splat(r[0]), Vi::splat(r[1]), Vi::splat(r[2])]
            }
            (None, LaneImages::Each(imgs, _)) => {
                let mut rows = [[0i32; PACKET_SIZE]; 3];
                for k in 0..PACKET_SIZE {
                    let r = row(imgs[k].level(0));
                    (rows[0][k], rows[1][k], rows[2][k]) = (r[0], r[1], r[2]);
                }
                [Vi(rows[0]), Vi(rows[1]), Vi(rows[2])]
            }
            (Some((area, level_u)), _) => {
                let img = |k: usize| match images {
                    LaneImages::One(img, _) => img,
                    LaneImages::Each(imgs, _) => imgs[k],
                };
                let mut top = [0.0f32; PACKET_SIZE];
                for k in 0..PACKET_SIZE {
                    top[k] = (img(k).levels.len() - 1) as f32;
                }
                let level = footprint_level_packet(Vf(top), Vf(*area), Vf(*level_u));
                let mut rows = [[0i32; PACKET_SIZE]; 3];
                for k in 0..PACKET_SIZE {
                    // (Clamped for the bounds check only: the level is at most the top.)
                    let levels = img(k).levels.len();
                    let r = row(img(k).level((level.0[k] as usize).min(levels - 1)));
                    (rows[0][k], rows[1][k], rows[2][k]) = (r[0], r[1], r[2]);
                }
                [Vi(rows[0]), Vi(rows[1]), Vi(rows[2])]
            }
        };
        let [s, t] = self.transform.apply_f32_packet(uv);
        let (x0, x1, fx) = self.wrap_s.bilinear_packet(s, w);
        let (y0, y1, fy) = self.wrap_t.bilinear_packet(t, h);
        // Texel (x, y) of a level at offset + y·width + x.
        let at = |y: I, x: I| {
            let row = offset.zip(y.zip(w, i32::wrapping_mul), i32::wrapping_add);
            row.zip(x, i32::wrapping_add).0
        };
        let index = [at(y0, x0), at(y0, x1), at(y1, x0), at(y1, x1)];
        match images {
            LaneImages::One(_, texels) => {
                lcdepth_simd::rgba8::bilinear_x8(texels, lut, &index, &[fx.0, fy.0])
            }
            LaneImages::Each(_, texels) => {
                lcdepth_simd::rgba8::bilinear_x8_lanes(texels, lut, &index, &[fx.0, fy.0])
            }
        }
    }

    /// Bilinear lookup of one level at transformed coordinates `uv`.
    #[inline(always)]
    fn bilinear(&self, img: &Image, level: usize, uv: Vec2) -> Vec4 {
        let l = img.level(level);
        let (xa, xb, fx) = self.wrap_s.bilinear(uv.x, l.width);
        let (ya, yb, fy) = self.wrap_t.bilinear(uv.y, l.height);
        let t = |x: usize, y: usize| img.texels.get(l.offset + y * l.width + x);
        let top = t(xa, ya).lerp(t(xb, ya), fx);
        let bot = t(xa, yb).lerp(t(xb, yb), fx);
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
            mipmaps: true,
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

    /// A `w`×`h` sRGB8 image of pseudo-random colours.
    fn random_srgb8(w: usize, h: usize) -> Image {
        let bytes: Vec<u8> = (0..w * h * 4)
            .map(|i| (crate::sampler::hash(&[i as u64, 5]) >> 24) as u8)
            .collect();
        Image::from_srgb8(w, h, &bytes)
    }

    #[test]
    fn mip_levels_are_box_means_of_the_image() {
        // Brute force: level k texel = mean of the 2^k × 2^k linear texels it covers, to the
        // sRGB 8-bit re-encoding (half a code step: ≤ 0.0047 in linear).
        let img = random_srgb8(16, 8);
        assert_eq!(img.mip_levels(), 4); // 8×4, 4×2, 2×1, 1×1
        for level in 1..=img.mip_levels() {
            let (w, h) = img.mip_size(level);
            let (bx, by) = (16 / w, 8 / h);
            for y in 0..h {
                for x in 0..w {
                    let mut sum = Vec4::ZERO;
                    for j in 0..by {
                        for i in 0..bx {
                            sum += img.texel(x * bx + i, y * by + j);
                        }
                    }
                    let want = sum / (bx * by) as f32;
                    let got = img.mip_texel(level, x, y);
                    assert!(
                        (got - want).abs().max_element() < 0.0048,
                        "level {level} ({x}, {y}): {got} vs {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn odd_sized_levels_keep_the_mean() {
        // 5×3 linear (16-bit) image: exact area-weighted box resampling keeps the mean on
        // every level, down to the 1×1 top.
        let raw: Vec<u16> = (0..5 * 3 * 4)
            .map(|i| (crate::sampler::hash(&[i as u64, 6]) >> 16) as u16)
            .collect();
        let img = Image::from_srgb16(5, 3, &raw);
        let mean = |l: usize| {
            let (w, h) = img.mip_size(l);
            let mut s = Vec4::ZERO;
            for y in 0..h {
                for x in 0..w {
                    s += img.mip_texel(l, x, y);
                }
            }
            s / (w * h) as f32
        };
        let m0 = mean(0);
        assert_eq!(img.mip_size(1), (2, 1));
        for l in 1..=img.mip_levels() {
            assert!((mean(l) - m0).abs().max_element() < 1e-5, "level {l}");
        }
    }

    #[test]
    fn footprint_lookup_spans_point_to_mean() {
        let img = random_srgb8(64, 32);
        let t = tex(Wrap::Repeat);
        let top = img.mip_levels();
        for k in 0..50 {
            let uv = Vec2::new(k as f32 * 0.0731, k as f32 * 0.0417);
            // Footprints of at most (1/0.55)² texels are the point lookup, bit for bit.
            let p = t.sample(&img, uv);
            let u = (k as f32 + 0.5) / 50.0;
            assert_eq!(t.sample_footprint(&img, uv, 0.0, u), p);
            assert_eq!(t.sample_footprint(&img, uv, 3.3, u), p);
            assert_eq!(t.sample_footprint(&img, uv, f32::NAN, u), p);
            // A footprint larger than the image is the top level: the image's mean.
            assert_eq!(
                t.sample_footprint(&img, uv, 1e9, u),
                img.mip_texel(top, 0, 0)
            );
        }
        // The level choice averages to the trilinear blend: at lod = 2.5 exactly (area =
        // 2^5/0.3025) uniform `level_u` picks levels 2 and 3 half the time each.
        let area = 32.0 / 0.3025;
        let uv = Vec2::new(0.37, 0.61);
        let (l2, l3) = (
            t.sample_footprint(&img, uv, area, 0.99),
            t.sample_footprint(&img, uv, area, 0.0),
        );
        assert_ne!(l2, l3);
        let n = 1000;
        let avg = (0..n)
            .map(|i| t.sample_footprint(&img, uv, area, (i as f32 + 0.5) / n as f32))
            .sum::<Vec4>()
            / n as f32;
        assert!((avg - 0.5 * (l2 + l3)).abs().max_element() < 1e-5, "{avg}");
        // Without mipmaps (minFilter LINEAR) every lookup is the point lookup.
        let flat = TextureRef {
            mipmaps: false,
            ..t
        };
        let uv = Vec2::new(0.3, 0.7);
        assert_eq!(
            flat.sample_footprint(&img, uv, 1e4, 0.5),
            flat.sample(&img, uv)
        );
    }

    #[test]
    fn srgb_encoding_inverts_decoding() {
        for i in 0..=255u32 {
            let v = i as f32 / 255.0;
            assert!((linear_to_srgb(srgb_to_linear(v)) - v).abs() < 1e-5, "{i}");
        }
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

    #[test]
    fn lanes_on_several_images_equal_their_own_lookups() {
        // Lanes spread over 8-bit images of different sizes (and level counts), with and
        // without footprints, on the lanes' own images one by one; with a 16-bit image among
        // them the lanes are looked up one by one, with the same values.
        let images = [
            random_srgb8(37, 5),
            random_srgb8(64, 64),
            random_srgb8(3, 17),
            Image::from_srgb16(8, 8, &vec![40_000u16; 8 * 8 * 4]),
        ];
        let u = |i: u64, k: u64| (crate::sampler::hash(&[i, k, 9]) >> 8) as f32 / 16_777_216.0;
        let mut t = tex(Wrap::Repeat);
        t.wrap_t = Wrap::Mirror;
        for batch in 0..60u64 {
            let with_linear = batch % 3 == 2;
            let mut image_of = [0usize; PACKET_SIZE];
            let mut uv = [[0.0f32; PACKET_SIZE]; 2];
            let (mut area, mut lu) = ([0.0f32; PACKET_SIZE], [0.0f32; PACKET_SIZE]);
            for k in 0..PACKET_SIZE {
                let j = batch * 16 + k as u64;
                image_of[k] = (j * 7 % if with_linear { 4 } else { 3 }) as usize;
                uv[0][k] = (u(j, 1) - 0.43) * 7.0;
                uv[1][k] = (u(j, 2) - 0.43) * 7.0;
                area[k] = (u(j, 3) * 14.0).exp2() - 1.0;
                lu[k] = u(j, 4);
            }
            for a in [Some(&area), None] {
                let lanes = t.sample_packet_lanes(&images, &image_of, &uv, a, &lu);
                for k in 0..PACKET_SIZE {
                    let (img, p) = (&images[image_of[k]], Vec2::new(uv[0][k], uv[1][k]));
                    let one = match a {
                        Some(a) => t.sample_footprint(img, p, a[k], lu[k]),
                        None => t.sample(img, p),
                    };
                    for c in 0..4 {
                        assert_eq!(
                            lanes[c][k].to_bits(),
                            one[c].to_bits(),
                            "batch {batch} lane {k}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn lane_floor_and_integer_conversion_equal_the_scalar_ones() {
        // Halves (the rounding's ties), the zeros, values next to the integers and to 2²²
        // and 2²³, and non-finite values, against `floor_f32` and `as i32`.
        let mut xs = vec![
            0.0f32,
            -0.0,
            f32::NAN,
            f32::INFINITY,
            -f32::INFINITY,
            1e30,
            -1e30,
        ];
        for base in [
            0.0f32,
            1.0,
            2.0,
            3.0,
            100.0,
            4_194_303.0,
            4_194_304.0,
            8_388_607.0,
        ] {
            for sign in [1.0f32, -1.0] {
                let b = sign * base;
                for x in [b, b + 0.5, b - 0.5, b + 0.3, b - 0.7] {
                    let bits = x.to_bits();
                    xs.extend([
                        x,
                        f32::from_bits(bits.wrapping_add(1)),
                        f32::from_bits(bits.wrapping_sub(1)),
                    ]);
                }
            }
        }
        xs.extend([8_388_608.0, -8_388_608.0, 8_388_608.5, 16_777_217.0]);
        for chunk in xs.chunks(PACKET_SIZE) {
            let mut lanes = [0.0f32; PACKET_SIZE];
            lanes[..chunk.len()].copy_from_slice(chunk);
            let floor = floor_packet(Vf(lanes));
            for (k, &x) in chunk.iter().enumerate() {
                let want = floor_f32(x);
                assert!(
                    floor.0[k].to_bits() == want.to_bits()
                        || (want.is_nan() && floor.0[k].is_nan()),
                    "floor({x}): {} vs {want}",
                    floor.0[k]
                );
            }
        }
        let ints: Vec<f32> = (-70..70)
            .map(|i| i as f32)
            .chain([4_194_303.0, -4_194_303.0, 4_194_000.0, -1.0, -0.0])
            .collect();
        for chunk in ints.chunks(PACKET_SIZE) {
            let mut lanes = [0.0f32; PACKET_SIZE];
            lanes[..chunk.len()].copy_from_slice(chunk);
            let got = Vf(lanes).integer_to_i32_small();
            for (k, &x) in chunk.iter().enumerate() {
                assert_eq!(got.0[k], x as i32, "{x}");
            }
        }
    }

    #[test]
    fn lane_lookups_equal_one_by_one_lookups_bit_for_bit() {
        // The AVX2 kernel (where the CPU has it) and the lane-by-lane path against the scalar
        // lookups, on odd sizes, every wrap-mode pair, a rotated transform, coordinates far
        // outside [0, 1] and footprints from point to the whole image.
        let u = |i: u64, k: u64| (crate::sampler::hash(&[i, k]) >> 8) as f32 / 16_777_216.0;
        let modes = [Wrap::Repeat, Wrap::Clamp, Wrap::Mirror];
        let mut checked = 0;
        for (wi, (w, h)) in [(37, 5), (1, 9), (64, 64), (3, 1)].into_iter().enumerate() {
            let img = random_srgb8(w, h);
            let linear = Image::from_srgb16(w, h, &vec![40_000u16; w * h * 4]);
            for (mi, (&ws, &wt)) in modes
                .iter()
                .flat_map(|a| modes.iter().map(move |b| (a, b)))
                .enumerate()
            {
                for rotated in [false, true] {
                    let mut t = tex(ws);
                    t.wrap_t = wt;
                    if rotated {
                        t.transform = UvTransform {
                            offset: DVec2::new(0.25, -1.5),
                            rotation: 0.7,
                            scale: DVec2::new(3.0, 0.5),
                        };
                    }
                    for batch in 0..40u64 {
                        let key = ((wi * 100 + mi) as u64) << 8 | batch << 1 | rotated as u64;
                        let mut uv = [[0.0f32; PACKET_SIZE]; 2];
                        let (mut area, mut lu) = ([0.0f32; PACKET_SIZE], [0.0f32; PACKET_SIZE]);
                        for k in 0..PACKET_SIZE {
                            let j = key * 16 + k as u64;
                            // Mostly in [−3, 4]; every 8th batch far out (|u| up to 1e6).
                            let span = if batch % 8 == 7 { 2e6 } else { 7.0 };
                            uv[0][k] = (u(j, 1) - 0.43) * span;
                            uv[1][k] = (u(j, 2) - 0.43) * span;
                            area[k] = (u(j, 3) * 14.0).exp2() - 1.0;
                            lu[k] = u(j, 4);
                        }
                        for im in [&img, &linear] {
                            for a in [Some(&area), None] {
                                let lanes = t.sample_packet(im, &uv, a, &lu);
                                for k in 0..PACKET_SIZE {
                                    let p = Vec2::new(uv[0][k], uv[1][k]);
                                    let one = match a {
                                        Some(a) => t.sample_footprint(im, p, a[k], lu[k]),
                                        None => t.sample(im, p),
                                    };
                                    for c in 0..4 {
                                        assert_eq!(
                                            lanes[c][k].to_bits(),
                                            one[c].to_bits(),
                                            "{w}×{h} {ws:?}/{wt:?} rotated {rotated} uv {p} area {:?} channel {c}",
                                            a.map(|a| a[k])
                                        );
                                    }
                                    checked += 1;
                                }
                            }
                        }
                    }
                }
            }
        }
        assert_eq!(checked, 4 * 9 * 2 * 40 * 2 * 2 * PACKET_SIZE);
        // Non-finite coordinates: no out-of-bounds read, NaN where the scalar lookup is NaN.
        let t = tex(Wrap::Clamp);
        let img = random_srgb8(37, 5);
        let special = [
            f32::NAN,
            f32::INFINITY,
            -f32::INFINITY,
            0.5,
            1e30,
            -1e30,
            0.0,
        ];
        let mut uv = [[0.0f32; PACKET_SIZE]; 2];
        for k in 0..PACKET_SIZE {
            // Every pair of special values, in both kernel halves.
            (uv[0][k], uv[1][k]) = (special[k % 7], special[(k * 3 + 1) % 7]);
        }
        let lanes = t.sample_packet(&img, &uv, Some(&[1e9; PACKET_SIZE]), &[0.5; PACKET_SIZE]);
        for k in 0..PACKET_SIZE {
            let one = t.sample_footprint(&img, Vec2::new(uv[0][k], uv[1][k]), 1e9, 0.5);
            for c in 0..4 {
                assert!(
                    lanes[c][k].to_bits() == one[c].to_bits()
                        || (lanes[c][k].is_nan() && one[c].is_nan()),
                    "lane {k} channel {c}: {} vs {}",
                    lanes[c][k],
                    one[c]
                );
            }
        }
    }
}
