//! Lookups in a 16-entry table by AVX2 register permutes, eight lanes per register
//! ([`lookup16_x8`]; no memory access per lane).

use crate::REGISTER_LANES;

/// `table[i[k]]` for each of the `N` lanes `k` (indices in 0..16; other indices give some
/// entry of the table), eight lanes ([`REGISTER_LANES`]) per pair of permutes; `None` where the
/// AVX2 path is not [`crate::active`] or `N` is not a multiple of eight (the caller then reads
/// the table lane by lane).
#[inline]
pub fn lookup16_x8<const N: usize>(table: &[f32; 16], i: &[i32; N]) -> Option<[f32; N]> {
    #[cfg(target_arch = "x86_64")]
    if crate::kernel_takes(N) {
        let mut out = [0.0f32; N];
        for (o, i) in out
            .chunks_exact_mut(REGISTER_LANES)
            .zip(i.chunks_exact(REGISTER_LANES))
        {
            let i = i.first_chunk().expect("a chunk of eight");
            #[allow(unsafe_code)]
            // SAFETY: `kernel_takes` checked at run time (`active()`) that this CPU has AVX2;
            // the kernel reads only the two arrays it is given.
            o.copy_from_slice(&unsafe { avx2::lookup16(table, i) });
        }
        return Some(out);
    }
    let _ = (table, i);
    None
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod avx2 {
    use super::REGISTER_LANES as L;
    use std::arch::x86_64::*;

    /// Eight lanes of [`super::lookup16_x8`]. Safety: the CPU must have AVX2.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn lookup16(table: &[f32; 16], i: &[i32; L]) -> [f32; L] {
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
            let mut out = [0.0f32; L];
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
        fn check<const N: usize>(table: &[f32; 16]) {
            for r in 0..16 {
                let i: [i32; N] = std::array::from_fn(|k| ((r * 5 + k * 3) % 16) as i32);
                let Some(got) = lookup16_x8(table, &i) else {
                    assert!(!crate::active(), "AVX2 present: a result is expected");
                    return;
                };
                for k in 0..N {
                    assert_eq!(
                        got[k].to_bits(),
                        table[i[k] as usize].to_bits(),
                        "index {} of {N} lanes",
                        i[k]
                    );
                }
            }
        }
        check::<8>(&table);
        check::<16>(&table);
        check::<32>(&table);
        // Not a multiple of eight: the caller reads the table itself.
        assert!(lookup16_x8(&table, &[0i32; 12]).is_none());
    }
}
