//! Lane vectors: `N` f32 lanes ([`Vf`]), `N` i32 lanes ([`Vi`]) and `N` lane masks ([`Vm`]).
//!
//! Every operation is a loop over the `N` lanes without branches per lane (selects instead),
//! `#[inline(always)]`, so that LLVM turns it into vector instructions: with 16 lanes, two
//! 256-bit operations per operation when compiled inside [`crate::run`]'s AVX2 function, four
//! 128-bit ones on the baseline path. Each lane computes exactly the IEEE operation its
//! method names (no fused multiply-adds, no reassociation), so both paths give the same bits,
//! and a lane loop gives the bits of the same scalar code applied lane by lane.
//!
//! The types are 32-byte aligned so that a vector of eight or sixteen lanes is loaded and
//! stored in whole registers.

// Lane loops index several arrays by the lane on purpose (the form LLVM vectorises).
#![allow(clippy::needless_range_loop)]

/// `N` f32 lanes.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
pub struct Vf<const N: usize>(pub [f32; N]);

/// `N` i32 lanes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(C, align(32))]
pub struct Vi<const N: usize>(pub [i32; N]);

/// `N` lane masks: −1 (all bits set) for true, 0 for false.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(C, align(32))]
pub struct Vm<const N: usize>(pub [i32; N]);

impl<const N: usize> Vf<N> {
    /// `x` in every lane.
    #[inline(always)]
    pub fn splat(x: f32) -> Self {
        Self([x; N])
    }

    /// `f` of each lane.
    #[inline(always)]
    pub fn map(self, f: impl Fn(f32) -> f32) -> Self {
        let mut r = [0.0f32; N];
        for k in 0..N {
            r[k] = f(self.0[k]);
        }
        Self(r)
    }

    /// `f` of each pair of lanes of `self` and `b`.
    #[inline(always)]
    pub fn zip(self, b: Self, f: impl Fn(f32, f32) -> f32) -> Self {
        let mut r = [0.0f32; N];
        for k in 0..N {
            r[k] = f(self.0[k], b.0[k]);
        }
        Self(r)
    }

    /// The mask of lanes where `f(self, b)` holds.
    #[inline(always)]
    pub fn cmp(self, b: Self, f: impl Fn(f32, f32) -> bool) -> Vm<N> {
        let mut r = [0i32; N];
        for k in 0..N {
            r[k] = -i32::from(f(self.0[k], b.0[k]));
        }
        Vm(r)
    }

    /// The mask of lanes where `self < b` (false where either is NaN).
    #[inline(always)]
    pub fn lt(self, b: Self) -> Vm<N> {
        self.cmp(b, |x, y| x < y)
    }

    /// `self` where `self > b`, else `b` (a NaN in `self` gives `b`).
    #[inline(always)]
    pub fn max_or(self, b: Self) -> Self {
        self.zip(b, |x, y| if x > y { x } else { y })
    }

    /// `self` where `self < b`, else `b` (a NaN in `self` gives `b`).
    #[inline(always)]
    pub fn min_or(self, b: Self) -> Self {
        self.zip(b, |x, y| if x < y { x } else { y })
    }

    /// Each lane truncated towards zero to i32 as Rust's `as i32` does it (saturating at the
    /// i32 range, NaN to 0). LLVM does not vectorise that conversion; on x86-64 it is made
    /// four lanes at a time by the SSE2 truncation (part of the baseline), with the
    /// saturation and NaN cases fixed up by masks.
    #[inline(always)]
    pub fn to_i32(self) -> Vi<N> {
        let mut r = [0i32; N];
        #[cfg(target_arch = "x86_64")]
        let done = {
            // (Index loops: iterator adapters are not always inlined into large callers.)
            let (out, _) = r.as_chunks_mut::<4>();
            let (x, _) = self.0.as_chunks::<4>();
            for c in 0..N / 4 {
                out[c] = sse2::to_i32(&x[c]);
            }
            N - N % 4
        };
        #[cfg(not(target_arch = "x86_64"))]
        let done = 0;
        for k in done..N {
            r[k] = self.0[k] as i32;
        }
        Vi(r)
    }

    /// Each lane holding an integer with |x| < 2²² as an i32, without a float-to-int
    /// conversion: the bits of x + 1.5·2²³ (where consecutive integers have consecutive bit
    /// patterns) less those of 1.5·2²³. Other lanes give meaningless values (never undefined
    /// behaviour).
    #[inline(always)]
    pub fn integer_to_i32_small(self) -> Vi<N> {
        const MAGIC: f32 = 12_582_912.0; // 1.5·2²³
        let mut r = [0i32; N];
        for k in 0..N {
            r[k] = ((self.0[k] + MAGIC).to_bits() as i32).wrapping_sub(MAGIC.to_bits() as i32);
        }
        Vi(r)
    }

    /// Each lane's floor as an i32 where |x| < 2²² (NaN: 0), without a float-to-int
    /// conversion (which [`Self::to_i32`] makes four lanes at a time): x + 1.5·2²³ lies where
    /// the f32 spacing is 1, so it is x rounded to an integer r, and its bits less those of
    /// 1.5·2²³ are r; one less where r > x. Lanes outside that range give meaningless values
    /// (never undefined behaviour). For x ≥ 0 this is `x as i32` (truncation).
    #[inline(always)]
    pub fn floor_to_i32_small(self) -> Vi<N> {
        const MAGIC: f32 = 12_582_912.0; // 1.5·2²³
        let mut r = [0i32; N];
        for k in 0..N {
            let x = self.0[k];
            let s = x + MAGIC;
            let i = (s.to_bits() as i32).wrapping_sub(MAGIC.to_bits() as i32);
            let i = i.wrapping_sub(i32::from(s - MAGIC > x));
            r[k] = if x.is_nan() { 0 } else { i };
        }
        Vi(r)
    }

    /// The bits of each lane (`f32::to_bits`, as i32).
    #[inline(always)]
    pub fn to_bits(self) -> Vi<N> {
        let mut r = [0i32; N];
        for k in 0..N {
            r[k] = self.0[k].to_bits() as i32;
        }
        Vi(r)
    }

    /// Lanes rearranged: lane `k` of the result is lane `perm[k]` of `self`.
    #[inline(always)]
    pub fn permute(self, perm: [usize; N]) -> Self {
        let mut r = [0.0f32; N];
        for k in 0..N {
            r[k] = self.0[perm[k]];
        }
        Self(r)
    }

    /// Lanes swapped with the lane `step` away (lane `k` takes lane `k ^ step`; `step` a
    /// power of two below `N`).
    #[inline(always)]
    pub fn butterfly(self, step: usize) -> Self {
        let mut perm = [0usize; N];
        for k in 0..N {
            perm[k] = k ^ step;
        }
        self.permute(perm)
    }

    /// All lanes combined by `f` in a butterfly: `log2 N` steps, each combining every lane
    /// with the lane `N/2`, `N/4`, …, 1 away; lane 0 of the last step. `N` must be a power of
    /// two (checked at compile time).
    #[inline(always)]
    pub fn reduce(self, f: impl Fn(Self, Self) -> Self) -> f32 {
        const {
            assert!(
                N.is_power_of_two(),
                "a butterfly needs a power of two lanes"
            )
        };
        let mut m = self;
        let mut step = N / 2;
        while step > 0 {
            m = f(m, m.butterfly(step));
            step /= 2;
        }
        m.0[0]
    }

    /// The smallest lane (for lanes without NaN).
    #[inline(always)]
    pub fn reduce_min(self) -> f32 {
        self.reduce(Self::min_or)
    }

    /// The largest lane (for lanes without NaN).
    #[inline(always)]
    pub fn reduce_max(self) -> f32 {
        self.reduce(Self::max_or)
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const N: usize> std::ops::$tr for Vf<N> {
            type Output = Vf<N>;
            /// The IEEE operation lane by lane.
            #[inline(always)]
            fn $f(self, b: Vf<N>) -> Vf<N> {
                self.zip(b, |x, y| x $op y)
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl<const N: usize> Vi<N> {
    /// `x` in every lane.
    #[inline(always)]
    pub fn splat(x: i32) -> Self {
        Self([x; N])
    }

    /// `f` of each lane.
    #[inline(always)]
    pub fn map(self, f: impl Fn(i32) -> i32) -> Self {
        let mut r = [0i32; N];
        for k in 0..N {
            r[k] = f(self.0[k]);
        }
        Self(r)
    }

    /// `f` of each pair of lanes of `self` and `b`.
    #[inline(always)]
    pub fn zip(self, b: Self, f: impl Fn(i32, i32) -> i32) -> Self {
        let mut r = [0i32; N];
        for k in 0..N {
            r[k] = f(self.0[k], b.0[k]);
        }
        Self(r)
    }

    /// The mask of lanes where `f(self, b)` holds.
    #[inline(always)]
    pub fn cmp(self, b: Self, f: impl Fn(i32, i32) -> bool) -> Vm<N> {
        let mut r = [0i32; N];
        for k in 0..N {
            r[k] = -i32::from(f(self.0[k], b.0[k]));
        }
        Vm(r)
    }

    /// Each lane converted to the nearest f32 (`as f32`).
    #[inline(always)]
    pub fn to_f32(self) -> Vf<N> {
        let mut r = [0.0f32; N];
        for k in 0..N {
            r[k] = self.0[k] as f32;
        }
        Vf(r)
    }

    /// Each lane's bits as an f32 (`f32::from_bits`).
    #[inline(always)]
    pub fn from_bits(self) -> Vf<N> {
        let mut r = [0.0f32; N];
        for k in 0..N {
            r[k] = f32::from_bits(self.0[k] as u32);
        }
        Vf(r)
    }
}

impl<const N: usize> Vm<N> {
    /// True (or false) in every lane.
    #[inline(always)]
    pub fn splat(b: bool) -> Self {
        Self([-i32::from(b); N])
    }

    /// Lanes true in both masks.
    #[inline(always)]
    pub fn and(self, b: Self) -> Self {
        let mut r = [0i32; N];
        for k in 0..N {
            r[k] = self.0[k] & b.0[k];
        }
        Self(r)
    }

    /// Lanes true in either mask.
    #[inline(always)]
    pub fn or(self, b: Self) -> Self {
        let mut r = [0i32; N];
        for k in 0..N {
            r[k] = self.0[k] | b.0[k];
        }
        Self(r)
    }

    /// Bit `k` set where lane `k` is true (`N` at most 32, checked at compile time).
    #[inline(always)]
    pub fn bits(self) -> u32 {
        const { assert!(N <= 32, "one bit per lane in a u32") };
        let mut b = 0u32;
        for k in 0..N {
            b |= ((self.0[k] as u32) >> 31) << k;
        }
        b
    }

    /// Whether some lane is true.
    #[inline(always)]
    pub fn any(self) -> bool {
        self.bits() != 0
    }

    /// Whether every lane is true.
    #[inline(always)]
    pub fn all(self) -> bool {
        self.bits() == Self::splat(true).bits()
    }

    /// `a` where true, else `b`.
    #[inline(always)]
    pub fn select(self, a: Vf<N>, b: Vf<N>) -> Vf<N> {
        let mut r = [0.0f32; N];
        for k in 0..N {
            r[k] = if self.0[k] < 0 { a.0[k] } else { b.0[k] };
        }
        Vf(r)
    }

    /// `a` where true, else `b`.
    #[inline(always)]
    pub fn select_i(self, a: Vi<N>, b: Vi<N>) -> Vi<N> {
        let mut r = [0i32; N];
        for k in 0..N {
            r[k] = if self.0[k] < 0 { a.0[k] } else { b.0[k] };
        }
        Vi(r)
    }
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod sse2 {
    //! SSE2 (baseline x86-64, no run-time check needed) for what LLVM does not vectorise.
    use std::arch::x86_64::*;

    /// `x as i32` of four lanes: `cvttps2dq` truncates and gives `i32::MIN` for NaN and out
    /// of range; the lanes at or above 2³¹ flip to `i32::MAX`, NaN lanes are cleared to 0.
    #[inline(always)]
    pub(super) fn to_i32(x: &[f32; 4]) -> [i32; 4] {
        let mut out = [0i32; 4];
        // SAFETY: an unaligned load of four f32 and an unaligned store of four i32, from and
        // into arrays of four.
        unsafe {
            let v = _mm_loadu_ps(x.as_ptr());
            let t = _mm_cvttps_epi32(v);
            let high = _mm_castps_si128(_mm_cmpge_ps(v, _mm_set1_ps(2_147_483_648.0)));
            let number = _mm_castps_si128(_mm_cmpord_ps(v, v));
            let r = _mm_and_si128(_mm_xor_si128(t, high), number);
            _mm_storeu_si128(out.as_mut_ptr().cast(), r);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reductions_find_the_extremes() {
        let v = Vf::<16>(std::array::from_fn(|k| ((k * 7 % 16) as f32 - 5.5) * 0.25));
        assert_eq!(v.reduce_min(), -5.5 * 0.25);
        assert_eq!(v.reduce_max(), 9.5 * 0.25);
        let w = Vf::<8>([3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0, 6.0]);
        assert_eq!((w.reduce_min(), w.reduce_max()), (1.0, 9.0));
    }

    #[test]
    fn small_floors_equal_the_library_floor() {
        // Every quarter in ±70, values next to integers, halves (the rounding's ties), and
        // the ends of the range, against `f32::floor` (NaN: 0).
        let mut xs: Vec<f32> = (-280..280).map(|i| i as f32 * 0.25).collect();
        for b in [
            0.0f32,
            1.0,
            -1.0,
            2.5,
            -2.5,
            4_194_303.0,
            -4_194_303.0,
            4_194_303.5,
        ] {
            let bits = b.to_bits();
            xs.extend([
                b,
                f32::from_bits(bits.wrapping_add(1)),
                f32::from_bits(bits.wrapping_sub(1)),
            ]);
        }
        xs.extend([-0.0, 1e-30, -1e-30, f32::NAN]);
        for chunk in xs.chunks(8) {
            let mut lanes = [0.0f32; 8];
            lanes[..chunk.len()].copy_from_slice(chunk);
            let got = Vf(lanes).floor_to_i32_small();
            for (k, &x) in chunk.iter().enumerate() {
                let want = if x.is_nan() { 0 } else { x.floor() as i32 };
                assert_eq!(got.0[k], want, "{x}");
            }
            let floors = Vf(lanes.map(f32::floor));
            let ints = floors.integer_to_i32_small();
            for (k, &x) in chunk.iter().enumerate() {
                if !x.is_nan() {
                    assert_eq!(ints.0[k], x.floor() as i32, "{x}");
                }
            }
        }
    }

    #[test]
    fn masks_select_and_count() {
        let a = Vf::<8>(std::array::from_fn(|k| k as f32));
        let m = a.lt(Vf::splat(3.0));
        assert_eq!(m.bits(), 0b111);
        assert!(m.any() && !m.all());
        assert!(Vm::<8>::splat(true).all() && !Vm::<8>::splat(false).any());
        let s = m.select(Vf::splat(-1.0), a);
        assert_eq!(s.0, [-1.0, -1.0, -1.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
        let i = m.select_i(Vi::splat(9), a.to_i32());
        assert_eq!(i.0, [9, 9, 9, 3, 4, 5, 6, 7]);
        assert_eq!(m.and(a.lt(Vf::splat(1.0))).bits(), 0b1);
        assert_eq!(
            m.or(a.cmp(Vf::splat(7.0), |x, y| x == y)).bits(),
            0b1000_0111
        );
    }

    #[test]
    fn conversions_are_those_of_rust_casts() {
        let x = Vf::<8>([f32::NAN, 1e20, -1e20, -2.5, 2.5, -0.0, 7.0, f32::INFINITY]);
        assert_eq!(x.to_i32().0, [0, i32::MAX, i32::MIN, -2, 2, 0, 7, i32::MAX]);
        // Around the limits, and lanes past a multiple of four.
        let edges = [
            2_147_483_648.0,
            2_147_483_520.0,
            -2_147_483_648.0,
            -2_147_483_904.0,
            f32::NEG_INFINITY,
            -f32::NAN,
            0.999_999_9,
        ];
        let y = Vf::<7>(edges);
        assert_eq!(y.to_i32().0, edges.map(|x| x as i32));
        assert_eq!(x.to_bits().from_bits().to_bits(), x.to_bits());
        assert_eq!(Vi::<8>::splat(-3).to_f32().0, [-3.0; 8]);
        let y = Vi::<8>(std::array::from_fn(|k| k as i32));
        assert_eq!(y.zip(y.map(|v| v * 2), |a, b| a + b).0[5], 15);
        assert_eq!(y.cmp(Vi::splat(4), |a, b| a >= b).bits(), 0b1111_0000);
    }
}
