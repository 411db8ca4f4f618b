//! Lookups in a 16-entry table for eight lanes at once by AVX2 permutes (registers only, no
//! memory access per lane).

/// Lanes of [`lookup16_x8`].
pub const LANES: usize = 8;

/// `table[i[k]]` for each lane `k` (indices in 0..16; other indices give some entry of the
/// table), or `None` where the AVX2 path is not [`crate::active`] (the caller then reads the
/// table lane by lane).
#[inline]
pub fn lookup16_x8(table: &[f32; 16], i: &[i32; LANES]) -> Option<[f32; LANES]> {
    #[cfg(target_arch = "x86_64")]
    if crate::active() {
        #[allow(unsafe_code)]
        // SAFETY: `active()` checked at run time that this CPU has AVX2; the kernel reads only
        // the two arrays it is given.
        return Some(unsafe { avx2::lookup16(table, i) });
    }
    let _ = (table, i);
    None
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod avx2 {
    use super::LANES;
    use std::arch::x86_64::*;

    /// See [`super::lookup16_x8`]. Safety: the CPU must have AVX2.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn lookup16(table: &[f32; 16], i: &[i32; LANES]) -> [f32; LANES] {
        // SAFETY: unaligned loads of 8-entry halves and of the 8 indices, and a store into an
        // 8-lane array.
        unsafe {
            let lo = _mm256_loadu_ps(table.as_ptr());
            let hi = _mm256_loadu_ps(table[8..].as_ptr());
            let idx = _mm256_loadu_si256(i.as_ptr().cast());
            // The permutes use the low three bits; the upper half where the index is 8–15.
            let upper = _mm256_castsi256_ps(_mm256_cmpgt_epi32(idx, _mm256_set1_epi32(7)));
            let v = _mm256_blendv_ps(
                _mm256_permutevar8x32_ps(lo, idx),
                _mm256_permutevar8x32_ps(hi, idx),
                upper,
            );
            let mut out = [0.0f32; LANES];
            _mm256_storeu_ps(out.as_mut_ptr(), v);
            out
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permutes_read_the_table() {
        let table: [f32; 16] = std::array::from_fn(|k| (k as f32 + 0.5).sqrt() * -3.0);
        for r in 0..16 {
            let i: [i32; LANES] = std::array::from_fn(|k| ((r * 5 + k * 3) % 16) as i32);
            let Some(got) = lookup16_x8(&table, &i) else {
                return; // no AVX2 on this machine: nothing to compare
            };
            for k in 0..LANES {
                assert_eq!(
                    got[k].to_bits(),
                    table[i[k] as usize].to_bits(),
                    "index {}",
                    i[k]
                );
            }
        }
    }
}
