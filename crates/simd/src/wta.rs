//! One frame's winner-take-all step over pixels with interleaved 8-bit RGB samples, sixteen
//! pixels per step ([`wta_rgb8`]): the running maximum of a focus value, the index of the
//! frame that holds it and that frame's three samples of the pixel, in one pass and in
//! registers (the samples' select needs each pixel's mask three times, a byte shuffle).

/// Pixels per step of the AVX2 kernel of [`wta_rgb8`].
pub const WTA_RGB8_PIXELS: usize = 16;

/// One frame's winner-take-all step for the first `WTA_RGB8_PIXELS · ⌊n / WTA_RGB8_PIXELS⌋`
/// pixels (`n = best.len()`), on the AVX2 path; returns how many pixels it did (0 where the
/// AVX2 path is not [`crate::active`]; the caller does the rest). For each such pixel `k`:
///
/// ```text
/// v = 0 if |q[k]| < floor else q[k]
/// if v > best[k]: best[k] = v, idx[k] = index, aif[3k..3k+3] = rgb[3k..3k+3]
/// ```
///
/// the same comparisons and selects as that scalar code (a NaN `q` never wins; a `v` of zero
/// is +0.0). `idx`, `q` must hold `n` entries and `rgb`, `aif` `3n`.
pub fn wta_rgb8(
    best: &mut [f32],
    idx: &mut [u32],
    q: &[f32],
    floor: f32,
    index: u32,
    rgb: &[u8],
    aif: &mut [u8],
) -> usize {
    let n = best.len();
    assert!(
        idx.len() >= n && q.len() >= n && rgb.len() >= 3 * n && aif.len() >= 3 * n,
        "wta_rgb8: buffer sizes"
    );
    #[cfg(target_arch = "x86_64")]
    if crate::active() {
        let groups = n / WTA_RGB8_PIXELS;
        #[allow(unsafe_code)]
        // SAFETY: `active()` checked at run time that this CPU has AVX2; the kernel touches
        // the first `groups · 16` entries of `best`, `idx`, `q` and `groups · 48` of `rgb`,
        // `aif`, all within the lengths asserted above.
        unsafe {
            avx2::wta_rgb8(best, idx, q, floor, index, rgb, aif, groups)
        };
        return groups * WTA_RGB8_PIXELS;
    }
    let _ = (idx, q, floor, index, rgb, aif);
    0
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod avx2 {
    use std::arch::x86_64::*;

    /// Where each of the 48 sample bytes of sixteen pixels takes its pixel's mask byte from.
    const SPREAD: [[i8; 16]; 3] = {
        let mut t = [[0i8; 16]; 3];
        let mut j = 0;
        while j < 48 {
            t[j / 16][j % 16] = (j / 3) as i8;
            j += 1;
        }
        t
    };

    /// `groups` steps of sixteen pixels of [`super::wta_rgb8`]. Safety: the CPU must have AVX2;
    /// the slices must hold `16 · groups` (`best`, `idx`, `q`) and `48 · groups` (`rgb`, `aif`)
    /// entries.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn wta_rgb8(
        best: &mut [f32],
        idx: &mut [u32],
        q: &[f32],
        floor: f32,
        index: u32,
        rgb: &[u8],
        aif: &mut [u8],
        groups: usize,
    ) {
        // SAFETY: every load and store below is unaligned and within the first 16·groups
        // (48·groups bytes) entries, which the caller guarantees exist.
        unsafe {
            let floor = _mm256_set1_ps(floor);
            let abs = _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff));
            let index = _mm256_set1_epi32(index as i32);
            let spread = SPREAD.map(|t| _mm_loadu_si128(t.as_ptr().cast()));
            let (bp, ip, qp) = (best.as_mut_ptr(), idx.as_mut_ptr(), q.as_ptr());
            let (rp, ap) = (rgb.as_ptr(), aif.as_mut_ptr());
            for g in 0..groups {
                let mut win = [_mm256_setzero_si256(); 2];
                for (h, win) in win.iter_mut().enumerate() {
                    let o = 16 * g + 8 * h;
                    let qv = _mm256_loadu_ps(qp.add(o));
                    let bv = _mm256_loadu_ps(bp.add(o));
                    let iv = _mm256_loadu_si256(ip.add(o).cast());
                    // |q| < floor counts as 0 (ordered: a NaN q stays NaN).
                    let small = _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_and_ps(qv, abs), floor);
                    let v = _mm256_andnot_ps(small, qv);
                    // v > best (ordered: NaN never wins).
                    let w = _mm256_cmp_ps::<_CMP_GT_OQ>(v, bv);
                    _mm256_storeu_ps(bp.add(o), _mm256_blendv_ps(bv, v, w));
                    let wi = _mm256_castps_si256(w);
                    _mm256_storeu_si256(ip.add(o).cast(), _mm256_blendv_epi8(iv, index, wi));
                    *win = wi;
                }
                // Sixteen 32-bit masks (all ones or zero) to sixteen bytes, pixel order.
                let m16 =
                    _mm256_permute4x64_epi64::<0b11_01_10_00>(_mm256_packs_epi32(win[0], win[1]));
                let m8 = _mm_packs_epi16(
                    _mm256_castsi256_si128(m16),
                    _mm256_extracti128_si256::<1>(m16),
                );
                for (c, spread) in spread.iter().enumerate() {
                    let o = 48 * g + 16 * c;
                    let m = _mm_shuffle_epi8(m8, *spread);
                    let d = _mm_loadu_si128(rp.add(o).cast());
                    let a = _mm_loadu_si128(ap.add(o).cast());
                    _mm_storeu_si128(ap.add(o).cast(), _mm_blendv_epi8(a, d, m));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scalar statement of [`wta_rgb8`]'s contract.
    fn scalar(
        best: &mut [f32],
        idx: &mut [u32],
        q: &[f32],
        floor: f32,
        index: u32,
        rgb: &[u8],
        aif: &mut [u8],
    ) {
        for k in 0..best.len() {
            let v = if q[k].abs() < floor { 0.0 } else { q[k] };
            if v > best[k] {
                best[k] = v;
                idx[k] = index;
                aif[3 * k..3 * k + 3].copy_from_slice(&rgb[3 * k..3 * k + 3]);
            }
        }
    }

    #[test]
    fn kernel_matches_the_scalar_contract_bit_for_bit() {
        let n = 16 * 37 + 11;
        let mut seed = 0x9e37_79b9u32;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            seed
        };
        let mut best0: Vec<f32> = (0..n).map(|_| (next() % 1000) as f32 * 0.01).collect();
        best0[3] = -0.0;
        let mut idx0: Vec<u32> = (0..n).map(|_| next() % 80).collect();
        let mut aif0: Vec<u8> = (0..3 * n).map(|_| next() as u8).collect();
        for frame in 0..6u32 {
            let mut q: Vec<f32> = (0..n)
                .map(|_| ((next() % 2000) as f32 - 500.0) * 0.01)
                .collect();
            q[5] = f32::NAN;
            q[7] = 1e-9;
            q[9] = -1e-9;
            q[21] = best0[21];
            let rgb: Vec<u8> = (0..3 * n).map(|_| next() as u8).collect();
            let floor = 1e-6;
            let (mut best1, mut idx1, mut aif1) = (best0.clone(), idx0.clone(), aif0.clone());
            let done = wta_rgb8(&mut best1, &mut idx1, &q, floor, frame, &rgb, &mut aif1);
            if crate::active() {
                assert_eq!(done, n / 16 * 16);
            } else {
                assert_eq!(done, 0);
            }
            scalar(
                &mut best1[done..],
                &mut idx1[done..],
                &q[done..],
                floor,
                frame,
                &rgb[3 * done..],
                &mut aif1[3 * done..],
            );
            scalar(&mut best0, &mut idx0, &q, floor, frame, &rgb, &mut aif0);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<u32>>();
            assert_eq!(bits(&best1), bits(&best0), "frame {frame}");
            assert_eq!(idx1, idx0, "frame {frame}");
            assert_eq!(aif1, aif0, "frame {frame}");
        }
    }
}
