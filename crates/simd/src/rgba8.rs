//! Bilinear blends of packed 8-bit RGBA values read from an array by index, eight lanes per
//! 256-bit register ([`bilinear_x8`]): the reads of the four corner values, their decoding
//! (the colour bytes through a 256-entry table, the alpha byte scaled to [0, 1]) and the two
//! interpolation steps, for any multiple of eight lanes per call.
//!
//! The caller computes the corner indices and the weights (in plain lane loops, which
//! vectorise); the indexed reads are what auto-vectorisation does not produce. Every index is
//! clamped into the array, so no input can make the kernel read out of bounds.

use crate::REGISTER_LANES;

/// Most values the array of [`bilinear_x8`] may hold: its indices are signed 32-bit.
pub const MAX_VALUES: usize = i32::MAX as usize;

/// Per lane `k` (of `N`, a multiple of [`REGISTER_LANES`]) the blend of the four values
/// `values[index[c][k]]`, `c` = 0..4 (corners `(0, 0)`, `(1, 0)`, `(0, 1)`, `(1, 1)`), each
/// decoded to four channels: bytes 0–2 (the low three, little-endian) through `table`, byte 3
/// as `byte · (1/255)`. With `(wx, wy) = (weight[0][k], weight[1][k])`, per channel
///
/// `top = v00·(1 − wx) + v10·wx`, `bottom = v01·(1 − wx) + v11·wx`,
/// `out = top·(1 − wy) + bottom·wy`
///
/// (each product and sum rounded in that order, no fused multiply-adds), returned as
/// `out[channel][lane]`. An index outside `0..values.len()` (negative ones too) reads the
/// last value.
///
/// `None` where the AVX2 path is not [`crate::active`], `N` is not a multiple of eight, or
/// `values` is empty or longer than [`MAX_VALUES`]; the caller then blends lane by lane.
#[inline]
pub fn bilinear_x8<const N: usize>(
    values: &[u32],
    table: &[f32; 256],
    index: &[[i32; N]; 4],
    weight: &[[f32; N]; 2],
) -> Option<[[f32; N]; 4]> {
    #[cfg(target_arch = "x86_64")]
    if crate::kernel_takes(N) && !values.is_empty() && values.len() <= MAX_VALUES {
        #[allow(unsafe_code)]
        // SAFETY: `kernel_takes` checked at run time (`active()`) that this CPU has AVX2 and
        // that N is a multiple of 8; `values` is non-empty and short enough for 32-bit
        // gather indices (see `avx2::blend`).
        return Some(unsafe { avx2::blend_all(values, table, index, weight) });
    }
    let _ = (values, table, index, weight);
    None
}

/// [`bilinear_x8`] with an array of its own per lane: lane `k` reads `values[k]` (each index
/// clamped into that array), for lanes of a packet that look up different images. `None`
/// under the conditions of [`bilinear_x8`], for any of the arrays.
#[inline]
pub fn bilinear_x8_lanes<const N: usize>(
    values: &[&[u32]; N],
    table: &[f32; 256],
    index: &[[i32; N]; 4],
    weight: &[[f32; N]; 2],
) -> Option<[[f32; N]; 4]> {
    #[cfg(target_arch = "x86_64")]
    if crate::kernel_takes(N)
        && values
            .iter()
            .all(|v| !v.is_empty() && v.len() <= MAX_VALUES)
    {
        #[allow(unsafe_code)]
        // SAFETY: as in `bilinear_x8`, for every lane's array.
        return Some(unsafe { avx2::blend_all(avx2::PerLane(values), table, index, weight) });
    }
    let _ = (values, table, index, weight);
    None
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod avx2 {
    //! The kernel: the operations of [`super::bilinear_x8`]'s formula, in its order.
    use super::REGISTER_LANES as L;
    use std::arch::x86_64::*;

    /// Where the lanes' values are read: one array for all lanes, or one per lane.
    pub(super) trait Source: Copy {
        /// The value at `index` (clamped into the array) of lane `lane`.
        ///
        /// Safety: the array(s) non-empty.
        unsafe fn read(self, lane: usize, index: i32) -> u32;
    }

    impl Source for &[u32] {
        #[inline(always)]
        unsafe fn read(self, _lane: usize, index: i32) -> u32 {
            // A negative index is a large unsigned value, clamped to the last.
            self[(index as u32 as usize).min(self.len() - 1)]
        }
    }

    /// One array per lane (lane `k` of a call reads array `k`).
    #[derive(Clone, Copy)]
    pub(super) struct PerLane<'a, const N: usize>(pub &'a [&'a [u32]; N]);

    impl<const N: usize> Source for PerLane<'_, N> {
        #[inline(always)]
        unsafe fn read(self, lane: usize, index: i32) -> u32 {
            let v = self.0[lane];
            v[(index as u32 as usize).min(v.len() - 1)]
        }
    }

    /// Lanes `first..first + 8` of an `N`-lane array.
    #[inline(always)]
    fn part<T, const N: usize>(a: &[T; N], first: usize) -> &[T; L] {
        a[first..].first_chunk().expect("N is a multiple of 8")
    }

    /// All `N` lanes, eight at a time ([`blend`]).
    ///
    /// Safety: the CPU must have AVX2, `N` must be a multiple of eight, `values` non-empty
    /// with at most `i32::MAX` entries.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn blend_all<S: Source, const N: usize>(
        values: S,
        table: &[f32; 256],
        index: &[[i32; N]; 4],
        weight: &[[f32; N]; 2],
    ) -> [[f32; N]; 4] {
        let mut out = [[0.0f32; N]; 4];
        for first in (0..N).step_by(L) {
            let index = [0, 1, 2, 3].map(|c| part(&index[c], first));
            let weight = [part(&weight[0], first), part(&weight[1], first)];
            // SAFETY: the caller's contract.
            let v = unsafe { blend(values, first, table, index, weight) };
            for (o, v) in out.iter_mut().zip(&v) {
                o[first..first + L].copy_from_slice(v);
            }
        }
        out
    }

    /// Four channels of the values at `index` (clamped into `values`).
    ///
    /// The reads are scalar loads into lane arrays, not `vpgatherdd`/`vgatherdps`: the four
    /// gathers of a texel (the value, then three table entries that depend on it) were slower
    /// on the machine this project is measured on (docs/performance.md, "Full stack"). The
    /// values read and the arithmetic are the same either way.
    ///
    /// Safety: the CPU must have AVX2; `values` non-empty with at most `i32::MAX` entries.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn fetch<S: Source>(
        values: S,
        first: usize,
        table: &[f32; 256],
        index: &[i32; L],
    ) -> [__m256; 4] {
        let (mut r, mut g, mut b, mut a) = ([0f32; L], [0f32; L], [0f32; L], [0i32; L]);
        for k in 0..L {
            // SAFETY: the caller's contract (non-empty arrays).
            let p = unsafe { values.read(first + k, index[k]) }.to_le_bytes();
            (r[k], g[k], b[k]) = (
                table[p[0] as usize],
                table[p[1] as usize],
                table[p[2] as usize],
            );
            a[k] = p[3] as i32;
        }
        // SAFETY: unaligned loads of eight-lane arrays.
        unsafe {
            [
                _mm256_loadu_ps(r.as_ptr()),
                _mm256_loadu_ps(g.as_ptr()),
                _mm256_loadu_ps(b.as_ptr()),
                _mm256_mul_ps(
                    _mm256_cvtepi32_ps(_mm256_loadu_si256(a.as_ptr().cast())),
                    _mm256_set1_ps(1.0 / 255.0),
                ),
            ]
        }
    }

    /// Eight lanes of [`super::bilinear_x8`].
    ///
    /// Safety: the CPU must have AVX2; `values` non-empty with at most `i32::MAX` entries.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn blend<S: Source>(
        values: S,
        first: usize,
        table: &[f32; 256],
        index: [&[i32; L]; 4],
        weight: [&[f32; L]; 2],
    ) -> [[f32; L]; 4] {
        // SAFETY: the caller's contract; unaligned loads of eight weights.
        let (v00, v10, v01, v11, wx, wy) = unsafe {
            (
                fetch(values, first, table, index[0]),
                fetch(values, first, table, index[1]),
                fetch(values, first, table, index[2]),
                fetch(values, first, table, index[3]),
                _mm256_loadu_ps(weight[0].as_ptr()),
                _mm256_loadu_ps(weight[1].as_ptr()),
            )
        };
        let one = _mm256_set1_ps(1.0);
        let (gx, gy) = (_mm256_sub_ps(one, wx), _mm256_sub_ps(one, wy));
        let mut out = [[0.0f32; L]; 4];
        for (c, o) in out.iter_mut().enumerate() {
            let top = _mm256_add_ps(_mm256_mul_ps(v00[c], gx), _mm256_mul_ps(v10[c], wx));
            let bottom = _mm256_add_ps(_mm256_mul_ps(v01[c], gx), _mm256_mul_ps(v11[c], wx));
            let v = _mm256_add_ps(_mm256_mul_ps(top, gy), _mm256_mul_ps(bottom, wy));
            // SAFETY: an unaligned store into an 8-lane array.
            unsafe { _mm256_storeu_ps(o.as_mut_ptr(), v) };
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The formula of [`bilinear_x8`] for one lane, in scalar code.
    fn reference(values: &[u32], table: &[f32; 256], i: [i32; 4], w: [f32; 2]) -> [f32; 4] {
        let at = |i: i32| {
            let p = values[(i as u32 as usize).min(values.len() - 1)];
            let b = p.to_le_bytes();
            [
                table[b[0] as usize],
                table[b[1] as usize],
                table[b[2] as usize],
                b[3] as f32 * (1.0 / 255.0),
            ]
        };
        let (v00, v10, v01, v11) = (at(i[0]), at(i[1]), at(i[2]), at(i[3]));
        std::array::from_fn(|c| {
            let top = v00[c] * (1.0 - w[0]) + v10[c] * w[0];
            let bottom = v01[c] * (1.0 - w[0]) + v11[c] * w[0];
            top * (1.0 - w[1]) + bottom * w[1]
        })
    }

    #[test]
    fn blends_equal_the_scalar_formula() {
        let values: Vec<u32> = (0..37u32)
            .map(|i| i.wrapping_mul(0x9e37_79b9) ^ 0x5a5a_1234)
            .collect();
        let table: [f32; 256] = std::array::from_fn(|k| (k as f32 / 255.0).powf(2.2));
        fn check<const N: usize>(values: &[u32], table: &[f32; 256]) {
            for r in 0..20 {
                // Indices in range, and some outside it (negative, past the end).
                let index: [[i32; N]; 4] = std::array::from_fn(|c| {
                    std::array::from_fn(|k| ((r * 11 + k * 7 + c * 5) % 45) as i32 - 4)
                });
                let weight: [[f32; N]; 2] = std::array::from_fn(|a| {
                    std::array::from_fn(|k| ((r * 3 + k + a * 17) % 29) as f32 / 28.0)
                });
                let Some(got) = bilinear_x8(values, table, &index, &weight) else {
                    assert!(!crate::active(), "AVX2 present: a result is expected");
                    return;
                };
                for k in 0..N {
                    let i = [0, 1, 2, 3].map(|c| index[c][k]);
                    let want = reference(values, table, i, [weight[0][k], weight[1][k]]);
                    for c in 0..4 {
                        assert_eq!(got[c][k].to_bits(), want[c].to_bits(), "lane {k} of {N}");
                    }
                }
            }
        }
        check::<8>(&values, &table);
        check::<16>(&values, &table);
        check::<32>(&values, &table);
        // One array per lane (three arrays of different lengths, lanes cycling over them).
        let arrays: [Vec<u32>; 3] = std::array::from_fn(|a| {
            (0..(5 + 13 * a as u32))
                .map(|i| i.wrapping_mul(0x85eb_ca6b) ^ (a as u32 * 0x1234_5678))
                .collect()
        });
        let per_lane: [&[u32]; 16] = std::array::from_fn(|k| arrays[k * 5 % 3].as_slice());
        for r in 0..20 {
            let index: [[i32; 16]; 4] = std::array::from_fn(|c| {
                std::array::from_fn(|k| ((r * 11 + k * 7 + c * 5) % 49) as i32 - 4)
            });
            let weight: [[f32; 16]; 2] = std::array::from_fn(|a| {
                std::array::from_fn(|k| ((r * 3 + k + a * 17) % 29) as f32 / 28.0)
            });
            let Some(got) = bilinear_x8_lanes(&per_lane, &table, &index, &weight) else {
                assert!(!crate::active(), "AVX2 present: a result is expected");
                break;
            };
            for k in 0..16 {
                let i = [0, 1, 2, 3].map(|c| index[c][k]);
                let want = reference(per_lane[k], &table, i, [weight[0][k], weight[1][k]]);
                for c in 0..4 {
                    assert_eq!(
                        got[c][k].to_bits(),
                        want[c].to_bits(),
                        "lane {k}, own array"
                    );
                }
            }
        }
        // Not a multiple of eight, or no values: the caller blends lane by lane.
        let (i, w) = ([[0i32; 12]; 4], [[0.0f32; 12]; 2]);
        assert!(bilinear_x8(&values, &table, &i, &w).is_none());
        let (i, w) = ([[0i32; 8]; 4], [[0.0f32; 8]; 2]);
        assert!(bilinear_x8(&[], &table, &i, &w).is_none());
    }
}
