//! Deterministic low-discrepancy sampling: Owen-scrambled Sobol' points with hash-based
//! nested uniform scrambling and index shuffling (Burley, "Practical Hash-based Owen
//! Scrambling", JCGT 2020).
//!
//! Every number is a pure function of (seed, frame, pixel, sample index, dimension), so the
//! image does not depend on the thread count or on the order pixels are rendered. Each
//! 2D quantity (film position, aperture position) takes the first two Sobol' dimensions with
//! its own index shuffle and scramble ("padding"), which keeps every pair well stratified and
//! the pairs decorrelated; time takes a 1D sequence the same way.

/// A 64-bit mixing function (the SplitMix64 finaliser).
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Hashes a list of words into 32 bits.
#[inline]
pub fn hash(words: &[u64]) -> u32 {
    let mut h = 0x9e37_79b9_7f4a_7c15u64;
    for &w in words {
        h = mix64(h ^ w.wrapping_mul(0xd6e8_feb8_6659_fd93));
    }
    (h >> 32) as u32
}

/// Sobol' dimension 0 (van der Corput in base 2) as a 32-bit fraction.
#[inline]
fn sobol0(i: u32) -> u32 {
    i.reverse_bits()
}

/// Direction numbers of Sobol' dimension 1 (primitive polynomial x + 1):
/// v_0 = 2³¹, v_k = v_{k−1} ^ (v_{k−1} >> 1).
const SOBOL1_V: [u32; 32] = {
    let mut v = [0u32; 32];
    v[0] = 1 << 31;
    let mut k = 1;
    while k < 32 {
        v[k] = v[k - 1] ^ (v[k - 1] >> 1);
        k += 1;
    }
    v
};

/// The same generator as byte tables: entry `b` of table `j` is the XOR of the direction
/// numbers selected by the bits of `b` at bit positions 8j … 8j+7 of the index.
const SOBOL1_BYTES: [[u32; 256]; 4] = {
    let mut t = [[0u32; 256]; 4];
    let mut j = 0;
    while j < 4 {
        let mut b = 0;
        while b < 256 {
            let mut x = 0u32;
            let mut bit = 0;
            while bit < 8 {
                if b & (1 << bit) != 0 {
                    x ^= SOBOL1_V[8 * j + bit];
                }
                bit += 1;
            }
            t[j][b] = x;
            b += 1;
        }
        j += 1;
    }
    t
};

/// Sobol' dimension 1 as a 32-bit fraction.
#[inline]
fn sobol1(i: u32) -> u32 {
    SOBOL1_BYTES[0][(i & 0xff) as usize]
        ^ SOBOL1_BYTES[1][((i >> 8) & 0xff) as usize]
        ^ SOBOL1_BYTES[2][((i >> 16) & 0xff) as usize]
        ^ SOBOL1_BYTES[3][(i >> 24) as usize]
}

/// A hash-based permutation of the bits of `x` that only lets higher bits affect lower bits
/// (the Laine–Karras construction with Burley's constants), used on bit-reversed values.
#[inline]
fn laine_karras(mut x: u32, seed: u32) -> u32 {
    x = x.wrapping_add(seed);
    x ^= x.wrapping_mul(0x6c50_b47c);
    x ^= x.wrapping_mul(0xb82f_1e52);
    x ^= x.wrapping_mul(0xc7af_e638);
    x ^= x.wrapping_mul(0x8d22_f6e6);
    x
}

/// Nested uniform (Owen) scramble of a 32-bit fraction.
#[inline]
pub fn owen_scramble(x: u32, seed: u32) -> u32 {
    laine_karras(x.reverse_bits(), seed).reverse_bits()
}

#[inline]
fn to_unit(x: u32) -> f64 {
    // 32 bits of precision; strictly below 1.
    x as f64 * (1.0 / 4_294_967_296.0)
}

/// Sample streams of one pixel of one frame.
#[derive(Debug, Clone, Copy)]
pub struct PixelSampler {
    /// Per dimension: seeds of the index shuffle and of the scrambles of its two axes.
    seeds: [[u32; 3]; DIMS],
}

const DIMS: usize = 4;

/// What a sample dimension is used for (each gets its own independent scramble).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub enum Dim {
    /// Position inside the pixel.
    Film = 0,
    /// Position on the aperture (stop).
    Aperture = 1,
    /// Time inside the exposure.
    Time = 2,
    /// Choice among lights.
    Light = 3,
}

impl PixelSampler {
    /// The sampler of pixel (col, row) of `frame` with the render seed.
    pub fn new(seed: u64, frame: u64, col: u32, row: u32) -> Self {
        let pixel = ((row as u64) << 32) | col as u64;
        let mut seeds = [[0u32; 3]; DIMS];
        for (d, s) in seeds.iter_mut().enumerate() {
            for (k, v) in s.iter_mut().enumerate() {
                *v = hash(&[seed, frame, pixel, d as u64 + 1, k as u64]);
            }
        }
        Self { seeds }
    }

    /// A 2D point in [0, 1)² for sample `i` of dimension pair `dim`.
    #[inline]
    pub fn get_2d(&self, dim: Dim, i: u32) -> (f64, f64) {
        let s = &self.seeds[dim as usize];
        let idx = owen_scramble(i, s[0]);
        (
            to_unit(owen_scramble(sobol0(idx), s[1])),
            to_unit(owen_scramble(sobol1(idx), s[2])),
        )
    }

    /// A 1D point in [0, 1) for sample `i` of dimension `dim`.
    #[inline]
    pub fn get_1d(&self, dim: Dim, i: u32) -> f64 {
        let s = &self.seeds[dim as usize];
        to_unit(owen_scramble(sobol0(owen_scramble(i, s[0])), s[1]))
    }
}

/// Shirley–Chiu concentric map from the unit square to the unit disk (area-preserving).
#[inline]
pub fn concentric_disk(u: f64, v: f64) -> (f64, f64) {
    let (a, b) = (2.0 * u - 1.0, 2.0 * v - 1.0);
    if a == 0.0 && b == 0.0 {
        return (0.0, 0.0);
    }
    let (r, phi) = if a.abs() > b.abs() {
        (a, std::f64::consts::FRAC_PI_4 * (b / a))
    } else {
        (
            b,
            std::f64::consts::FRAC_PI_2 - std::f64::consts::FRAC_PI_4 * (a / b),
        )
    };
    (r * phi.cos(), r * phi.sin())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sobol_2d_is_a_0_2_sequence() {
        // Every power-of-two prefix of the (unscrambled) Sobol' pair puts exactly one point in
        // each elementary interval of area 1/n; Owen scrambling preserves that.
        for log_n in 0..=8u32 {
            let n = 1u32 << log_n;
            for split in 0..=log_n {
                let (nx, ny) = (1u32 << split, 1u32 << (log_n - split));
                let s = PixelSampler::new(7, 3, 11, 5);
                let mut seen = vec![0u32; n as usize];
                for i in 0..n {
                    let (x, y) = s.get_2d(Dim::Aperture, i);
                    let cell = (x * nx as f64) as u32 * ny + (y * ny as f64) as u32;
                    seen[cell as usize] += 1;
                }
                assert!(seen.iter().all(|&c| c == 1), "n = {n}, {nx}×{ny}: {seen:?}");
            }
        }
    }

    #[test]
    fn sobol1_tables_match_the_direction_numbers() {
        // Bit-by-bit definition: x = XOR of v_k over the set bits k of i.
        for i in [0u32, 1, 2, 3, 5, 255, 256, 0x1234_5678, u32::MAX] {
            let mut x = 0;
            for (k, v) in SOBOL1_V.iter().enumerate() {
                if i >> k & 1 == 1 {
                    x ^= v;
                }
            }
            assert_eq!(sobol1(i), x, "{i}");
        }
        // First points of the dimension: 0, 1/2, 3/4, 1/4 (Gray-code-free order).
        let f = |i| sobol1(i) as f64 / 4_294_967_296.0;
        assert_eq!([f(0), f(1), f(2), f(3)], [0.0, 0.5, 0.75, 0.25]);
    }

    #[test]
    fn streams_differ_between_pixels_frames_and_dimensions() {
        let a = PixelSampler::new(1, 0, 0, 0);
        let b = PixelSampler::new(1, 0, 1, 0);
        let c = PixelSampler::new(1, 1, 0, 0);
        assert_ne!(a.get_2d(Dim::Film, 0), b.get_2d(Dim::Film, 0));
        assert_ne!(a.get_2d(Dim::Film, 0), c.get_2d(Dim::Film, 0));
        assert_ne!(a.get_2d(Dim::Film, 0), a.get_2d(Dim::Aperture, 0));
        assert_eq!(
            a.get_2d(Dim::Film, 3),
            PixelSampler::new(1, 0, 0, 0).get_2d(Dim::Film, 3)
        );
    }

    #[test]
    fn scrambled_points_are_uniform_on_average() {
        // Mean of many scrambled 1D points → 1/2 with the 1/√(12n) spread of independent
        // uniform pixels (each pixel's 16 points are stratified, pixels are independent).
        let mut sum = 0.0;
        let n = 4096;
        for p in 0..n {
            let s = PixelSampler::new(9, 0, p, 0);
            sum += (0..16).map(|i| s.get_1d(Dim::Time, i)).sum::<f64>() / 16.0;
        }
        let mean = sum / n as f64;
        assert!(
            (mean - 0.5).abs() < 4.0 / (12.0f64 * n as f64 * 16.0).sqrt(),
            "{mean}"
        );
    }

    #[test]
    fn concentric_map_stays_in_the_disk_and_preserves_area() {
        let mut inside_half = 0;
        let n = 256;
        let s = PixelSampler::new(0, 0, 0, 0);
        for i in 0..n {
            let (u, v) = s.get_2d(Dim::Aperture, i);
            let (x, y) = concentric_disk(u, v);
            let r2 = x * x + y * y;
            assert!(r2 <= 1.0 + 1e-12);
            if r2 < 0.25 {
                inside_half += 1;
            }
        }
        // Area-preserving: a quarter of the points within r < 1/2 (stratified: within ±4).
        assert!(
            (inside_half as i32 - n as i32 / 4).abs() <= 4,
            "{inside_half}"
        );
    }
}
