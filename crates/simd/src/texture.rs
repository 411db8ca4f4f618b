//! The AVX2 form of the renderer's bilinear lookup in an 8-bit sRGB mip pyramid: eight
//! lookups per 256-bit register (any multiple of eight per call), with the texel fetches and
//! the sRGB decoding done by gathers.
//!
//! [`Srgb8Pyramid`] owns the texels of every level in one array, so that one gather serves
//! lanes that look up different levels, and checks at construction that every level lies
//! inside it; [`Srgb8Pyramid::bilinear_lanes`] clamps every index it forms into its level, so no
//! input can make it read out of bounds. The scalar reference is the renderer's
//! `TextureRef` lookup (`lcdepth_render::texture`); its tests check that both give the same
//! bits, for all wrap modes and for coordinates far outside [0, 1].

pub use crate::LANES;

/// How a coordinate outside [0, 1] is mapped (the glTF sampler wrap modes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wrap {
    /// REPEAT.
    Repeat,
    /// CLAMP_TO_EDGE.
    Clamp,
    /// MIRRORED_REPEAT.
    Mirror,
}

/// The affine texture transform (KHR_texture_transform) in f32: `s = uv·scale`, then
/// `(cos·s.x + sin·s.y, −sin·s.x + cos·s.y) + offset` with a rotation, `s + offset` without.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UvAffine {
    /// Scale per axis.
    pub scale: [f32; 2],
    /// Offset (UV units).
    pub offset: [f32; 2],
    /// Sine and cosine of the rotation; `None` for none.
    pub rotation: Option<(f32, f32)>,
}

/// Per-lane footprints of [`Srgb8Pyramid::bilinear_lanes`] (`N` lanes): the area each lookup
/// covers (texels of level 0) and its uniform number for the choice between the two levels
/// around it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprints<'a, const N: usize = LANES> {
    /// Texels of level 0 covered.
    pub area: &'a [f32; N],
    /// Uniform numbers in [0, 1).
    pub level_u: &'a [f32; N],
}

/// Texels of every level of an 8-bit image, RGBA bytes packed little-endian into `u32` (red
/// in the low byte), with the 256-entry decoding table of the colour bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct Srgb8Pyramid {
    texels: Vec<u32>,
    lut: Box<[f32; 256]>,
    /// Per level: width, height, index of texel (0, 0) in `texels`, 0.
    levels: Vec<[u32; 4]>,
}

impl Srgb8Pyramid {
    /// The pyramid of levels `(width, height, offset)` (texel (x, y) of a level at
    /// `offset + y·width + x`). `None` if there is no level, a level is empty or does not lie
    /// inside `texels`, or there are 2³¹ texels or more (gathers take 32-bit signed indices).
    pub fn new(
        texels: Vec<u32>,
        lut: Box<[f32; 256]>,
        levels: &[(usize, usize, usize)],
    ) -> Option<Self> {
        if levels.is_empty() || texels.len() > i32::MAX as usize {
            return None;
        }
        let mut table = Vec::with_capacity(levels.len());
        for &(w, h, off) in levels {
            let end = w.checked_mul(h)?.checked_add(off)?;
            if w == 0 || h == 0 || end > texels.len() {
                return None;
            }
            table.push([w as u32, h as u32, off as u32, 0]);
        }
        Some(Self {
            texels,
            lut,
            levels: table,
        })
    }

    /// Packed RGBA bytes of texel `i` (of the whole array).
    #[inline(always)]
    pub fn texel(&self, i: usize) -> u32 {
        self.texels[i]
    }

    /// The decoding table of the colour bytes.
    #[inline(always)]
    pub fn lut(&self) -> &[f32; 256] {
        &self.lut
    }

    /// Bilinear lookups of lane `k` at coordinates `(uv[0][k], uv[1][k])`, transformed by
    /// `transform`, as linear RGBA `out[channel][lane]`, for `N` lanes (a multiple of
    /// [`LANES`], one register of eight at a time); `None` where the AVX2 path is not
    /// [`crate::active`] or `N` is not a multiple of eight (the caller then makes the lookups
    /// one by one).
    ///
    /// The level: 0 without footprints; else, with `a = 0.3025·area` (`(0.55·√area)²`), 0 where
    /// `a ≤ 1` (or NaN), otherwise `⌊lod⌋` or `⌊lod⌋ + 1` for `lod = min(½·log2(min(a, 10³⁰)),
    /// last level)` (log2 piecewise linear between powers of two, from the float's exponent
    /// and mantissa), the upper one where `level_u < lod − ⌊lod⌋`.
    ///
    /// Per axis of `n` texels: the coordinate is folded into [0, 1] by the wrap mode, scaled
    /// to `c = u·n − ½`, and interpolated between texels ⌊c⌋ and ⌊c⌋ + 1 (REPEAT wraps them
    /// around, the other modes clamp `c` to [0, n − 1]). Colour bytes are decoded through the
    /// table, alpha as `byte / 255`.
    #[inline]
    pub fn bilinear_lanes<const N: usize>(
        &self,
        wrap: [Wrap; 2],
        transform: &UvAffine,
        uv: &[[f32; N]; 2],
        footprints: Option<Footprints<N>>,
    ) -> Option<[[f32; N]; 4]> {
        #[cfg(target_arch = "x86_64")]
        if crate::kernel_takes(N) {
            #[allow(unsafe_code)]
            // SAFETY: `kernel_takes` checked at run time (`active()`) that this CPU has AVX2
            // and FMA, and that N is a multiple of 8; the kernel's reads stay inside `self`'s
            // arrays (see `avx2::bilinear`).
            return Some(unsafe { avx2::bilinear(self, wrap, transform, uv, footprints) });
        }
        let _ = (wrap, transform, uv, footprints);
        None
    }
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod avx2 {
    //! The kernel. Every floating-point operation is the one the scalar lookup performs, in
    //! the same order (no fused multiply-adds), so the results are the same bits.
    use super::{Footprints, LANES, Srgb8Pyramid, UvAffine, Wrap};
    use std::arch::x86_64::*;

    /// `floor` as the scalar lookup computes it: truncate and step down below 2²³ in
    /// magnitude; larger values (and NaN) as they are.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn floor(x: __m256) -> __m256 {
        let ax = _mm256_andnot_ps(_mm256_set1_ps(-0.0), x);
        let small = _mm256_cmp_ps::<_CMP_LT_OQ>(ax, _mm256_set1_ps(8_388_608.0));
        let t = _mm256_cvtepi32_ps(_mm256_cvttps_epi32(x));
        let above = _mm256_cmp_ps::<_CMP_GT_OQ>(t, x);
        let stepped = _mm256_sub_ps(t, _mm256_and_ps(above, _mm256_set1_ps(1.0)));
        _mm256_blendv_ps(x, stepped, small)
    }

    /// `x.clamp(lo, hi)` (NaN stays NaN).
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn clamp(x: __m256, lo: __m256, hi: __m256) -> __m256 {
        let x = _mm256_blendv_ps(x, lo, _mm256_cmp_ps::<_CMP_LT_OQ>(x, lo));
        _mm256_blendv_ps(x, hi, _mm256_cmp_ps::<_CMP_GT_OQ>(x, hi))
    }

    /// Texel indices `(i0, i1)` along one axis of `n` texels and the weight of `i1`.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn axis(wrap: Wrap, u: __m256, n: __m256i) -> (__m256i, __m256i, __m256) {
        let (zero, one) = (_mm256_setzero_ps(), _mm256_set1_ps(1.0));
        let nf = _mm256_cvtepi32_ps(n);
        let last = _mm256_sub_ps(nf, one);
        let n1 = _mm256_sub_epi32(n, _mm256_set1_epi32(1));
        let fold = match wrap {
            // `_mm256_min_ps(x, 1)` gives 1 for NaN x, as `f32::min`.
            Wrap::Repeat => _mm256_min_ps(_mm256_sub_ps(u, floor(u)), one),
            Wrap::Clamp => clamp(u, zero, one),
            Wrap::Mirror => {
                let two = _mm256_set1_ps(2.0);
                let m = _mm256_sub_ps(
                    u,
                    _mm256_mul_ps(two, floor(_mm256_mul_ps(_mm256_set1_ps(0.5), u))),
                );
                let m = _mm256_blendv_ps(
                    m,
                    _mm256_sub_ps(two, m),
                    _mm256_cmp_ps::<_CMP_GT_OQ>(m, one),
                );
                clamp(m, zero, one)
            }
        };
        let c = _mm256_sub_ps(_mm256_mul_ps(fold, nf), _mm256_set1_ps(0.5));
        let (i0, i1, f) = if wrap == Wrap::Repeat {
            let x0 = floor(c);
            let below = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LT_OQ>(x0, zero));
            let i0 = _mm256_blendv_epi8(_mm256_min_epi32(_mm256_cvttps_epi32(x0), n1), n1, below);
            let x1 = _mm256_add_ps(x0, one);
            let past = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_GT_OQ>(x1, last));
            let i1 = _mm256_andnot_si256(past, _mm256_cvttps_epi32(x1));
            (i0, i1, _mm256_sub_ps(c, x0))
        } else {
            let c = clamp(c, zero, last);
            let x0 = floor(c);
            // `as usize` sends NaN to 0.
            let i0 = _mm256_max_epi32(_mm256_cvttps_epi32(x0), _mm256_setzero_si256());
            let i1 = _mm256_min_epi32(_mm256_add_epi32(i0, _mm256_set1_epi32(1)), n1);
            (i0, i1, _mm256_sub_ps(c, x0))
        };
        // Bounds, whatever the input: inside [0, n − 1] (a no-op for every finite input).
        (_mm256_min_epu32(i0, n1), _mm256_min_epu32(i1, n1), f)
    }

    /// The mip level of each lane (see [`Srgb8Pyramid::bilinear_lanes`]), as
    /// `footprint_level`, from the footprints' `area` and `level_u`.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn level(levels: usize, area: &[f32; LANES], level_u: &[f32; LANES]) -> __m256i {
        // SAFETY: unaligned loads of 8-lane arrays.
        let (area, level_u) = unsafe {
            (
                _mm256_loadu_ps(area.as_ptr()),
                _mm256_loadu_ps(level_u.as_ptr()),
            )
        };
        let a = _mm256_mul_ps(_mm256_set1_ps(0.3025), area);
        let top = _mm256_set1_ps((levels - 1) as f32);
        // log2 of min(a, 1e30): exponent + (mantissa − 1); `_mm256_min_ps` gives 1e30 for NaN.
        let bits = _mm256_castps_si256(_mm256_min_ps(a, _mm256_set1_ps(1e30)));
        let e = _mm256_sub_epi32(
            _mm256_and_si256(_mm256_srli_epi32::<23>(bits), _mm256_set1_epi32(0xff)),
            _mm256_set1_epi32(127),
        );
        let m = _mm256_castsi256_ps(_mm256_or_si256(
            _mm256_and_si256(bits, _mm256_set1_epi32(0x007f_ffff)),
            _mm256_set1_epi32(0x3f80_0000),
        ));
        let log2 = _mm256_add_ps(_mm256_cvtepi32_ps(e), _mm256_sub_ps(m, _mm256_set1_ps(1.0)));
        let lod = _mm256_min_ps(_mm256_mul_ps(_mm256_set1_ps(0.5), log2), top);
        let l0 = _mm256_cvttps_epi32(lod);
        let up = _mm256_cmp_ps::<_CMP_LT_OQ>(level_u, _mm256_sub_ps(lod, _mm256_cvtepi32_ps(l0)));
        // The mask is −1 where true: subtracting it adds one.
        let level = _mm256_sub_epi32(l0, _mm256_castps_si256(up));
        let above = _mm256_cmp_ps::<_CMP_GT_OQ>(a, _mm256_set1_ps(1.0));
        _mm256_and_si256(level, _mm256_castps_si256(above))
    }

    /// The texture transform of both coordinates.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn transform(t: &UvAffine, u: &[f32; LANES], v: &[f32; LANES]) -> (__m256, __m256) {
        // SAFETY: unaligned loads of 8-lane arrays.
        let (u, v) = unsafe { (_mm256_loadu_ps(u.as_ptr()), _mm256_loadu_ps(v.as_ptr())) };
        let su = _mm256_mul_ps(u, _mm256_set1_ps(t.scale[0]));
        let sv = _mm256_mul_ps(v, _mm256_set1_ps(t.scale[1]));
        let (su, sv) = match t.rotation {
            None => (su, sv),
            Some((sin, cos)) => {
                let (s, c) = (_mm256_set1_ps(sin), _mm256_set1_ps(cos));
                (
                    _mm256_add_ps(_mm256_mul_ps(c, su), _mm256_mul_ps(s, sv)),
                    _mm256_add_ps(
                        _mm256_mul_ps(_mm256_set1_ps(-sin), su),
                        _mm256_mul_ps(c, sv),
                    ),
                )
            }
        };
        (
            _mm256_add_ps(su, _mm256_set1_ps(t.offset[0])),
            _mm256_add_ps(sv, _mm256_set1_ps(t.offset[1])),
        )
    }

    /// Linear RGBA of four gathered texels' packed bytes.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn decode(lut: &[f32; 256], p: __m256i) -> [__m256; 4] {
        let byte = _mm256_set1_epi32(0xff);
        // SAFETY: every index is a byte value, inside the 256-entry table.
        let colour = |shift: __m128i| unsafe {
            _mm256_i32gather_ps::<4>(
                lut.as_ptr(),
                _mm256_and_si256(_mm256_srl_epi32(p, shift), byte),
            )
        };
        [
            colour(_mm_cvtsi32_si128(0)),
            colour(_mm_cvtsi32_si128(8)),
            colour(_mm_cvtsi32_si128(16)),
            _mm256_mul_ps(
                _mm256_cvtepi32_ps(_mm256_srli_epi32::<24>(p)),
                _mm256_set1_ps(1.0 / 255.0),
            ),
        ]
    }

    /// See [`Srgb8Pyramid::bilinear_lanes`]: the lanes eight at a time ([`bilinear8`]); `N`
    /// must be a multiple of eight.
    ///
    /// Safety: the CPU must have AVX2.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn bilinear<const N: usize>(
        p: &Srgb8Pyramid,
        wrap: [Wrap; 2],
        affine: &UvAffine,
        uv: &[[f32; N]; 2],
        footprints: Option<Footprints<N>>,
    ) -> [[f32; N]; 4] {
        let mut out = [[0.0f32; N]; 4];
        // Lanes `first..first + 8` of an `N`-lane array.
        #[inline(always)]
        fn part<const N: usize>(a: &[f32; N], first: usize) -> &[f32; LANES] {
            a[first..].first_chunk().expect("N is a multiple of 8")
        }
        for first in (0..N).step_by(LANES) {
            let fp = footprints.map(|f| (part(f.area, first), part(f.level_u, first)));
            // SAFETY: the CPU has AVX2 (the caller's contract).
            let v = unsafe {
                bilinear8(
                    p,
                    wrap,
                    affine,
                    part(&uv[0], first),
                    part(&uv[1], first),
                    fp,
                )
            };
            for (o, v) in out.iter_mut().zip(&v) {
                o[first..first + LANES].copy_from_slice(v);
            }
        }
        out
    }

    /// Eight lookups of [`bilinear`]: coordinates `(u, v)`, footprints `(area, level_u)`.
    ///
    /// Safety: the CPU must have AVX2. Reads: the level table at the clamped level index;
    /// texels at `offset + y·width + x` with `x < width`, `y < height` (clamped by [`axis`]),
    /// inside the array by [`Srgb8Pyramid::new`]'s checks; the decoding table at bytes.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn bilinear8(
        p: &Srgb8Pyramid,
        wrap: [Wrap; 2],
        affine: &UvAffine,
        u: &[f32; LANES],
        v: &[f32; LANES],
        footprints: Option<(&[f32; LANES], &[f32; LANES])>,
    ) -> [[f32; LANES]; 4] {
        let top = _mm256_set1_epi32(p.levels.len() as i32 - 1);
        let lv = match footprints {
            Some((area, level_u)) => level(p.levels.len(), area, level_u),
            None => _mm256_setzero_si256(),
        };
        let lv4 = _mm256_slli_epi32::<2>(_mm256_min_epu32(lv, top));
        let table = p.levels.as_ptr().cast::<i32>();
        // SAFETY: `lv4 + field` (field < 4) indexes the row of a level that exists.
        let field = |k: i32| unsafe {
            _mm256_i32gather_epi32::<4>(table, _mm256_add_epi32(lv4, _mm256_set1_epi32(k)))
        };
        let (w, h, offset) = (field(0), field(1), field(2));
        let (s, t) = transform(affine, u, v);
        let (x0, x1, fx) = axis(wrap[0], s, w);
        let (y0, y1, fy) = axis(wrap[1], t, h);
        let row0 = _mm256_add_epi32(offset, _mm256_mullo_epi32(y0, w));
        let row1 = _mm256_add_epi32(offset, _mm256_mullo_epi32(y1, w));
        let texels = p.texels.as_ptr().cast::<i32>();
        // SAFETY: x < w and y < h of a level that lies inside the texel array.
        let fetch = |row: __m256i, x: __m256i| unsafe {
            decode(
                &p.lut,
                _mm256_i32gather_epi32::<4>(texels, _mm256_add_epi32(row, x)),
            )
        };
        let (t00, t10, t01, t11) = (
            fetch(row0, x0),
            fetch(row0, x1),
            fetch(row1, x0),
            fetch(row1, x1),
        );
        let one = _mm256_set1_ps(1.0);
        let (gx, gy) = (_mm256_sub_ps(one, fx), _mm256_sub_ps(one, fy));
        let mut out = [[0.0f32; LANES]; 4];
        for (c, o) in out.iter_mut().enumerate() {
            // `Vec4::lerp`: a·(1 − s) + b·s, along x, then along y.
            let top = _mm256_add_ps(_mm256_mul_ps(t00[c], gx), _mm256_mul_ps(t10[c], fx));
            let bot = _mm256_add_ps(_mm256_mul_ps(t01[c], gx), _mm256_mul_ps(t11[c], fx));
            let v = _mm256_add_ps(_mm256_mul_ps(top, gy), _mm256_mul_ps(bot, fy));
            // SAFETY: an unaligned store into an 8-lane array.
            unsafe { _mm256_storeu_ps(o.as_mut_ptr(), v) };
        }
        out
    }
}
