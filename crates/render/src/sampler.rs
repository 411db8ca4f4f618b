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

/// Hashes a list of words into 64 bits.
#[inline]
pub fn hash64(words: &[u64]) -> u64 {
    let mut h = 0x9e37_79b9_7f4a_7c15u64;
    for &w in words {
        h = mix64(h ^ w.wrapping_mul(0xd6e8_feb8_6659_fd93));
    }
    h
}

/// Hashes a list of words into 32 bits.
#[inline]
pub fn hash(words: &[u64]) -> u32 {
    (hash64(words) >> 32) as u32
}

/// Number of Sobol' dimensions of a camera sample: film x, film y, aperture u, aperture v,
/// time, light choice.
pub const NET_DIMS: usize = 6;

/// Primitive polynomials and initial direction numbers of Sobol' dimensions 1–5 (S. Joe and
/// F. Y. Kuo, "Constructing Sobol sequences with better two-dimensional projections", SIAM J.
/// Sci. Comput. 30, 2008; their table `new-joe-kuo-6.21201`, dimensions 2–6): degree `s`,
/// the inner coefficients `a` as bits (highest first) and `m_1 … m_s`. Dimension 0 is the
/// van der Corput sequence.
const JOE_KUO: [(usize, u32, [u32; 4]); NET_DIMS - 1] = [
    (1, 0, [1, 0, 0, 0]),
    (2, 1, [1, 3, 0, 0]),
    (3, 1, [1, 3, 1, 0]),
    (3, 2, [1, 1, 1, 0]),
    (4, 1, [1, 1, 3, 3]),
];

/// Degree of the primitive polynomial of each dimension (dimension 0: x, degree 1). The
/// first `s` dimensions form a (t, s)-sequence in base 2 with `t = Σ (degree − 1)`.
pub const SOBOL_DEGREES: [usize; NET_DIMS] = [1, 1, 2, 3, 3, 4];

/// Direction numbers `v_k` (32-bit fractions) of every dimension, from the recurrence
/// `v_k = v_{k−s} ⊕ (v_{k−s} ≫ s) ⊕ ⨁_{j=1}^{s−1} a_j·v_{k−j}` (Bratley–Fox).
const SOBOL_V: [[u32; 32]; NET_DIMS] = {
    let mut out = [[0u32; 32]; NET_DIMS];
    let mut k = 0;
    while k < 32 {
        out[0][k] = 1 << (31 - k);
        k += 1;
    }
    let mut d = 1;
    while d < NET_DIMS {
        let (s, a, m) = JOE_KUO[d - 1];
        let v = &mut out[d];
        let mut i = 0;
        while i < 32 {
            if i < s {
                v[i] = m[i] << (31 - i);
            } else {
                let mut x = v[i - s] ^ (v[i - s] >> s);
                let mut j = 1;
                while j < s {
                    if (a >> (s - 1 - j)) & 1 == 1 {
                        x ^= v[i - j];
                    }
                    j += 1;
                }
                v[i] = x;
            }
            i += 1;
        }
        d += 1;
    }
    out
};

/// The generator matrices as byte tables, with the output bit-reversed (the scramble works
/// on reversed values): entry `b` of table `j` of dimension `d` is the bit reversal of the
/// XOR of the direction numbers selected by the bits of `b` at index bits 8j … 8j+7.
const fn rev_byte_tables() -> [[[u32; 256]; 4]; NET_DIMS] {
    let mut t = [[[0u32; 256]; 4]; NET_DIMS];
    let mut d = 0;
    while d < NET_DIMS {
        let mut j = 0;
        while j < 4 {
            let mut b = 0;
            while b < 256 {
                let mut x = 0u32;
                let mut bit = 0;
                while bit < 8 {
                    if b & (1 << bit) != 0 {
                        x ^= SOBOL_V[d][8 * j + bit];
                    }
                    bit += 1;
                }
                t[d][j][b] = x.reverse_bits();
                b += 1;
            }
            j += 1;
        }
        d += 1;
    }
    t
}

/// [`rev_byte_tables`], read one dimension at a time.
static SOBOL_REV_BYTES: [[[u32; 256]; 4]; NET_DIMS] = rev_byte_tables();

/// The byte tables of dimensions 1–4 in one 128-bit word (dimension d in bits 32(d − 1) …
/// 32d − 1): one read serves four dimensions (dimension 0 needs no table, 5 has its own).
static SOBOL_REV_QUADS: [[u128; 256]; 4] = {
    let one = rev_byte_tables();
    let mut t = [[0u128; 256]; 4];
    let mut j = 0;
    while j < 4 {
        let mut b = 0;
        while b < 256 {
            let mut d = 1;
            while d <= 4 {
                t[j][b] |= (one[d][j][b] as u128) << (32 * (d - 1));
                d += 1;
            }
            b += 1;
        }
        j += 1;
    }
    t
};

/// Sobol' points `idx` of every dimension, bit-reversed, by dimension (`out[d][k]`): the
/// values of [`sobol_rev`], with dimensions 1–4 read together from [`SOBOL_REV_QUADS`].
#[inline(always)]
fn sobol_rev_all<const N: usize>(idx: &[u32; N]) -> [[u32; N]; NET_DIMS] {
    let mut out = [[0u32; N]; NET_DIMS];
    for (k, &i) in idx.iter().enumerate() {
        let bytes = [i & 0xff, (i >> 8) & 0xff, (i >> 16) & 0xff, i >> 24].map(|b| b as usize);
        let (mut p, mut q) = (0u128, 0u32);
        for (j, &b) in bytes.iter().enumerate() {
            p ^= SOBOL_REV_QUADS[j][b];
            q ^= SOBOL_REV_BYTES[5][j][b];
        }
        out[0][k] = i;
        for (d, row) in out[1..=4].iter_mut().enumerate() {
            row[k] = (p >> (32 * d)) as u32;
        }
        out[5][k] = q;
    }
    out
}

/// Sobol' point `i` of dimension `d`, bit-reversed.
#[inline(always)]
fn sobol_rev(d: usize, i: u32) -> u32 {
    let t = &SOBOL_REV_BYTES[d];
    t[0][(i & 0xff) as usize]
        ^ t[1][((i >> 8) & 0xff) as usize]
        ^ t[2][((i >> 16) & 0xff) as usize]
        ^ t[3][(i >> 24) as usize]
}

/// Sobol' point `i` of dimension `d` (unscrambled) as a 32-bit fraction.
#[inline]
pub fn sobol(d: usize, i: u32) -> u32 {
    sobol_rev(d, i).reverse_bits()
}

/// A hash-based permutation of the bits of `x` that only lets higher bits affect lower bits
/// (the Laine–Karras construction with Burley's constants), used on bit-reversed values.
#[inline(always)]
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

/// Coordinate `d` (of [`SamplePoint`]'s order) of Sobol' point `idx` before the scramble,
/// bit-reversed: its dimension [`DIM_OF`]`[d]` (dimension 0's generator is the identity in
/// the reversed domain).
#[inline(always)]
fn unscrambled_rev(d: usize, idx: u32) -> u32 {
    let sd = DIM_OF[d];
    if sd == 0 { idx } else { sobol_rev(sd, idx) }
}

/// A 32-bit fraction as an f32 in [0, 1) (its top 24 bits, exactly).
#[inline(always)]
fn to_unit(x: u32) -> f32 {
    (x >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// One camera sample: the coordinates of one point of the 6D Owen-scrambled Sobol' net of a
/// pixel, each in [0, 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SamplePoint {
    /// Position inside the pixel (x right, y down).
    pub film: [f32; 2],
    /// Position on the unit square, mapped to the stop by [`concentric_disk_f32`].
    pub aperture: [f32; 2],
    /// Fraction of the row's exposure window.
    pub time: f32,
    /// Choice among the two polarisations (or lights).
    pub light: f32,
}

/// Which Sobol' dimension each sample coordinate (film x, film y, aperture u, aperture v,
/// time, light) takes. The aperture takes dimensions 0 and 1, whose projection is a
/// (0, 2)-sequence: the defocus integral over the 2 mm stop is the largest source of
/// variance in blurred regions. The film takes dimensions 2 and 3, time 4, light 5.
const DIM_OF: [usize; NET_DIMS] = [2, 3, 0, 1, 4, 5];

/// The sample stream of one pixel of one frame: the first `n` samples of a pixel (n a power
/// of two) are a randomised (t, m, 6)-net of Sobol' points (one shared, Owen-scrambled
/// index, so the dimensions stay jointly stratified), every dimension Owen-scrambled with its
/// own seed.
#[derive(Debug, Clone, Copy)]
pub struct PixelSampler {
    /// Seed of the index shuffle.
    shuffle: u32,
    /// Seed of the scramble of each dimension.
    scramble: [u32; NET_DIMS],
}

impl PixelSampler {
    /// The sampler of pixel (col, row) of `frame` with the render seed.
    pub fn new(seed: u64, frame: u64, col: u32, row: u32) -> Self {
        let pixel = ((row as u64) << 32) | col as u64;
        let h = hash64(&[seed, frame, pixel]);
        let sub = |k: u64| (mix64(h ^ k.wrapping_mul(0x9e37_79b9_7f4a_7c15)) >> 32) as u32;
        let mut scramble = [0u32; NET_DIMS];
        for (d, s) in scramble.iter_mut().enumerate() {
            *s = sub(d as u64 + 2);
        }
        Self {
            shuffle: sub(1),
            scramble,
        }
    }

    /// Coordinate `d` (0..NET_DIMS) of sample `i` as a 32-bit fraction.
    #[inline(always)]
    fn coord(&self, idx: u32, d: usize) -> u32 {
        self.scrambled(unscrambled_rev(d, idx), d)
    }

    /// Owen scramble of coordinate `d` of its bit-reversed Sobol' value `x`.
    #[inline(always)]
    fn scrambled(&self, x: u32, d: usize) -> u32 {
        laine_karras(x, self.scramble[d]).reverse_bits()
    }

    /// The shuffled Sobol' index of sample `i`.
    #[inline(always)]
    fn index(&self, i: u32) -> u32 {
        owen_scramble(i, self.shuffle)
    }

    /// Sample `i` of the pixel.
    #[inline(always)]
    pub fn get(&self, i: u32) -> SamplePoint {
        let idx = self.index(i);
        let c = |d| to_unit(self.coord(idx, d));
        SamplePoint {
            film: [c(0), c(1)],
            aperture: [c(2), c(3)],
            time: c(4),
            light: c(5),
        }
    }

    /// Samples `first..first + N` (indices wrap at 2³²), coordinate-major: `out[d][k]` is
    /// coordinate `d` (as in [`SamplePoint`]: film x, film y, aperture u, aperture v, time,
    /// light) of sample `first + k`. The same values as [`Self::get`]; laid out so that the
    /// loops over `k` vectorise (one sample per SIMD lane).
    #[inline(always)]
    pub fn batch<const N: usize>(&self, first: u32) -> [[f32; N]; NET_DIMS] {
        let mut idx = [0u32; N];
        for (k, x) in idx.iter_mut().enumerate() {
            *x = self.index(first.wrapping_add(k as u32));
        }
        // [`Self::coord`] in two passes: the generator matrices' table lookups (scalar
        // loads), then the scrambles of all lanes (integer arithmetic, one sample per SIMD
        // lane).
        let sobol = sobol_rev_all(&idx);
        let mut out = [[0.0f32; N]; NET_DIMS];
        for (d, row) in out.iter_mut().enumerate() {
            // As `unscrambled_rev`: coordinate d takes dimension DIM_OF[d].
            for (v, &xi) in row.iter_mut().zip(&sobol[DIM_OF[d]]) {
                *v = to_unit(self.scrambled(xi, d));
            }
        }
        out
    }

    /// Only the film position of sample `i` (pinhole rays).
    #[inline]
    pub fn film(&self, i: u32) -> [f32; 2] {
        let idx = self.index(i);
        [to_unit(self.coord(idx, 0)), to_unit(self.coord(idx, 1))]
    }

    /// All six coordinates of sample `i` as 32-bit fractions (for tests of the net).
    pub fn get_bits(&self, i: u32) -> [u32; NET_DIMS] {
        let idx = self.index(i);
        std::array::from_fn(|d| self.coord(idx, d))
    }
}

/// Shirley–Chiu concentric map from the unit square to the unit disk (area-preserving), in
/// f64 with the library sine and cosine (the reference of [`concentric_disk_f32`]).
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

/// The same concentric map in f32 without library calls: the angle inside each octant is
/// `x = π/4·q` with |q| ≤ 1, so |x| ≤ π/4, where the Taylor series of sin to x⁹ and of cos to
/// x⁸ are accurate to 3e-9 and 2.5e-8 (below f32's 6e-8); in the other octant pair
/// `cos(π/2 − x) = sin x` swaps them. Same map, hence area-preserving and stratified.
#[inline(always)]
pub fn concentric_disk_f32(u: f32, v: f32) -> (f32, f32) {
    let (a, b) = (2.0 * u - 1.0, 2.0 * v - 1.0);
    let horizontal = a.abs() > b.abs();
    // Selects rather than branches (so that a loop over samples vectorises); at the centre
    // (r = 0) the quotient is NaN and the result is replaced by (0, 0) at the end.
    let r = if horizontal { a } else { b };
    let q = (if horizontal { b } else { a }) / r;
    let x = std::f32::consts::FRAC_PI_4 * q;
    let x2 = x * x;
    let sin = x
        * (1.0
            + x2 * (-1.0 / 6.0
                + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362_880.0)))));
    let cos = 1.0 + x2 * (-0.5 + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40_320.0))));
    let (x, y) = if horizontal {
        (r * cos, r * sin)
    } else {
        (r * sin, r * cos)
    };
    if r == 0.0 { (0.0, 0.0) } else { (x, y) }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// All ways to write `q` as an ordered sum of `s` non-negative parts.
    fn compositions(q: u32, s: usize) -> Vec<Vec<u32>> {
        if s == 1 {
            return vec![vec![q]];
        }
        (0..=q)
            .flat_map(|k| {
                compositions(q - k, s - 1).into_iter().map(move |mut rest| {
                    rest.insert(0, k);
                    rest
                })
            })
            .collect()
    }

    /// Checks the (t, m, s)-net property: every elementary interval of volume 2^(t−m) (all
    /// splits k_1 + … + k_s = m − t) holds exactly 2^t of the points.
    fn assert_net(points: &[Vec<u32>], t: u32, label: &str) {
        let n = points.len();
        let m = n.trailing_zeros();
        assert_eq!(n, 1 << m);
        let s = points[0].len();
        for ks in compositions(m - t, s) {
            let mut count = vec![0u32; 1 << (m - t)];
            for p in points {
                let mut key = 0usize;
                for (x, &k) in p.iter().zip(&ks) {
                    if k > 0 {
                        key = (key << k) | (x >> (32 - k)) as usize;
                    }
                }
                count[key] += 1;
            }
            assert!(
                count.iter().all(|&c| c == 1 << t),
                "{label}: m = {m}, k = {ks:?}"
            );
        }
    }

    #[test]
    fn sobol_prefixes_are_t_m_s_nets() {
        // Sobol' theory: the first s dimensions are a (t, s)-sequence in base 2 with
        // t = Σ (degree − 1), so every power-of-two prefix is a (t, m, s)-net; Owen scrambling
        // of the coordinates and of the index preserves that.
        let sampler = PixelSampler::new(7, 3, 11, 5);
        for s in 1..=NET_DIMS {
            let t: u32 = SOBOL_DEGREES[..s].iter().map(|d| *d as u32 - 1).sum();
            for m in t..=10 {
                let n = 1u32 << m;
                let raw: Vec<Vec<u32>> = (0..n)
                    .map(|i| (0..s).map(|d| sobol(d, i)).collect())
                    .collect();
                assert_net(&raw, t, &format!("Sobol' s = {s}"));
                // Sample coordinate c takes Sobol' dimension DIM_OF[c].
                let coord_of = |d: usize| DIM_OF.iter().position(|&x| x == d).expect("dim");
                let scr: Vec<Vec<u32>> = (0..n)
                    .map(|i| {
                        let b = sampler.get_bits(i);
                        (0..s).map(|d| b[coord_of(d)]).collect()
                    })
                    .collect();
                assert_net(&scr, t, &format!("scrambled s = {s}"));
            }
        }
    }

    #[test]
    fn direction_numbers_follow_the_recurrence() {
        // Dimension 1 (x + 1): v_k = v_{k−1} ⊕ (v_{k−1} ≫ 1); first points 0, ½, ¾, ¼.
        for k in 1..32 {
            assert_eq!(SOBOL_V[1][k], SOBOL_V[1][k - 1] ^ (SOBOL_V[1][k - 1] >> 1));
        }
        let f = |i| sobol(1, i) as f64 / 4_294_967_296.0;
        assert_eq!([f(0), f(1), f(2), f(3)], [0.0, 0.5, 0.75, 0.25]);
        // Dimension 0 is the van der Corput sequence; the byte tables equal the bit-by-bit
        // definition x = ⨁ v_k over the set bits k of i.
        for i in [0u32, 1, 2, 3, 5, 255, 256, 0x1234_5678, u32::MAX] {
            assert_eq!(sobol(0, i), i.reverse_bits());
            for (d, dirs) in SOBOL_V.iter().enumerate() {
                let mut x = 0;
                for (k, v) in dirs.iter().enumerate() {
                    if i >> k & 1 == 1 {
                        x ^= v;
                    }
                }
                assert_eq!(sobol(d, i), x, "dim {d}, {i}");
            }
        }
        // Every direction number v_k = m_k/2^(k+1) with m_k odd and < 2^(k+1): its lowest set
        // bit is digit k + 1 of the fraction.
        for (d, dirs) in SOBOL_V.iter().enumerate() {
            for (k, v) in dirs.iter().enumerate() {
                assert_eq!(v.trailing_zeros(), 31 - k as u32, "dim {d}, k {k}");
            }
        }
    }

    #[test]
    fn streams_differ_between_pixels_frames_and_dimensions() {
        let a = PixelSampler::new(1, 0, 0, 0);
        let b = PixelSampler::new(1, 0, 1, 0);
        let c = PixelSampler::new(1, 1, 0, 0);
        assert_ne!(a.get(0).film, b.get(0).film);
        assert_ne!(a.get(0).film, c.get(0).film);
        assert_ne!(a.get(0).film, a.get(0).aperture);
        assert_eq!(a.get(3), PixelSampler::new(1, 0, 0, 0).get(3));
        assert_eq!(a.get(5).film, a.film(5));
    }

    #[test]
    fn batches_equal_single_samples() {
        for (p, first) in [(0u32, 0u32), (3, 8), (17, 1000), (5, u32::MAX - 3)] {
            let s = PixelSampler::new(9, 2, p, 2 * p + 1);
            check(&s, first, s.batch::<16>(first));
            check(&s, first, s.batch::<8>(first));
        }
        fn check<const N: usize>(s: &PixelSampler, first: u32, b: [[f32; N]; NET_DIMS]) {
            for k in 0..N as u32 {
                let g = s.get(first.wrapping_add(k));
                let k = k as usize;
                let got = [b[0][k], b[1][k], b[2][k], b[3][k], b[4][k], b[5][k]];
                let want = [
                    g.film[0],
                    g.film[1],
                    g.aperture[0],
                    g.aperture[1],
                    g.time,
                    g.light,
                ];
                assert_eq!(got.map(f32::to_bits), want.map(f32::to_bits));
            }
        }
    }

    #[test]
    fn scrambled_points_are_uniform_on_average() {
        // Mean of many scrambled 1D points → 1/2 with the 1/√(12n) spread of independent
        // uniform pixels (each pixel's 16 points are stratified, pixels are independent).
        let mut sum = 0.0;
        let n = 4096;
        for p in 0..n {
            let s = PixelSampler::new(9, 0, p, 0);
            sum += (0..16).map(|i| s.get(i).time as f64).sum::<f64>() / 16.0;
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
            let [u, v] = s.get(i).aperture;
            let (x, y) = concentric_disk_f32(u, v);
            let r2 = x * x + y * y;
            assert!(r2 <= 1.0 + 1e-6);
            if r2 < 0.25 {
                inside_half += 1;
            }
        }
        // Area-preserving: a quarter of the points within r < 1/2 (stratified: within ±4).
        assert!((inside_half - n as i32 / 4).abs() <= 4, "{inside_half}");
    }

    #[test]
    fn fast_concentric_map_matches_the_reference() {
        let mut worst = 0.0f64;
        for i in 0..=256u32 {
            for j in 0..=256u32 {
                let (u, v) = (i as f32 / 256.0, j as f32 / 256.0);
                let (x, y) = concentric_disk_f32(u, v);
                let (xr, yr) = concentric_disk(u as f64, v as f64);
                worst = worst.max((x as f64 - xr).abs()).max((y as f64 - yr).abs());
            }
        }
        assert!(worst < 3e-7, "{worst}");
    }
}
