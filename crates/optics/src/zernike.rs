//! Zernike polynomials in Noll's ordering and normalisation (each term has unit RMS over the
//! unit disk), used to describe the LC lens's residual wavefront error.

use serde::{Deserialize, Serialize};

/// One Zernike term of a wavefront, in waves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZernikeTerm {
    /// Noll index j ≥ 1 (4 defocus, 5/6 astigmatism, 7/8 coma, 11 primary spherical).
    pub noll: u32,
    /// Coefficient (waves RMS, since terms are RMS-normalised), or a relative weight in a
    /// config before [`scale_to_rms`].
    pub weight: f64,
}

/// Radial order n and signed azimuthal frequency m of Noll index `j` (m < 0 means sin).
pub fn noll_to_nm(j: u32) -> (u32, i32) {
    assert!(j >= 1, "Noll indices start at 1");
    let mut n = 0u32;
    while (n + 1) * (n + 2) / 2 < j {
        n += 1;
    }
    let k = j - n * (n + 1) / 2 - 1;
    let m_abs = if n.is_multiple_of(2) {
        2 * k.div_ceil(2)
    } else {
        2 * (k / 2) + 1
    };
    let m = if m_abs == 0 {
        0
    } else if j.is_multiple_of(2) {
        m_abs as i32
    } else {
        -(m_abs as i32)
    };
    (n, m)
}

fn factorial(n: u32) -> f64 {
    (1..=n).map(f64::from).product()
}

/// The RMS-normalised Zernike polynomial Z_j at polar pupil coordinates (ρ ≤ 1, θ).
pub fn zernike(j: u32, rho: f64, theta: f64) -> f64 {
    let (n, m) = noll_to_nm(j);
    let ma = m.unsigned_abs();
    let mut r = 0.0;
    for s in 0..=((n - ma) / 2) {
        let c = factorial(n - s)
            / (factorial(s) * factorial((n + ma) / 2 - s) * factorial((n - ma) / 2 - s));
        let sign = if s % 2 == 0 { 1.0 } else { -1.0 };
        r += sign * c * rho.powi((n - 2 * s) as i32);
    }
    if m == 0 {
        f64::from(n + 1).sqrt() * r
    } else {
        let norm = (2.0 * f64::from(n + 1)).sqrt();
        let ang = if m > 0 {
            (f64::from(ma) * theta).cos()
        } else {
            (f64::from(ma) * theta).sin()
        };
        norm * r * ang
    }
}

/// Scales relative weights so the wavefront's RMS (over the unit disk, piston excluded) is
/// `rms_waves`. With orthonormal terms the RMS is the root-sum-square of the coefficients.
pub fn scale_to_rms(weights: &[ZernikeTerm], rms_waves: f64) -> Vec<ZernikeTerm> {
    let norm: f64 = weights
        .iter()
        .filter(|t| t.noll > 1)
        .map(|t| t.weight * t.weight)
        .sum::<f64>()
        .sqrt();
    weights
        .iter()
        .filter(|t| t.noll > 1)
        .map(|t| ZernikeTerm {
            noll: t.noll,
            weight: if norm > 0.0 {
                t.weight * rms_waves / norm
            } else {
                0.0
            },
        })
        .collect()
}

/// Wavefront (waves) of a list of terms at (ρ, θ).
pub fn wavefront(terms: &[ZernikeTerm], rho: f64, theta: f64) -> f64 {
    terms
        .iter()
        .map(|t| t.weight * zernike(t.noll, rho, theta))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noll_ordering() {
        let want = [
            (1, (0, 0)),
            (2, (1, 1)),
            (3, (1, -1)),
            (4, (2, 0)),
            (5, (2, -2)),
            (6, (2, 2)),
            (7, (3, -1)),
            (8, (3, 1)),
            (9, (3, -3)),
            (10, (3, 3)),
            (11, (4, 0)),
        ];
        for (j, nm) in want {
            assert_eq!(noll_to_nm(j), nm, "j = {j}");
        }
    }

    #[test]
    fn terms_have_unit_rms_and_are_orthogonal() {
        // Midpoint quadrature over the unit disk in polar coordinates.
        let (nr, nt) = (400, 256);
        let mut acc = [[0.0f64; 12]; 12];
        let mut area = 0.0;
        for ir in 0..nr {
            let rho = (ir as f64 + 0.5) / nr as f64;
            for it in 0..nt {
                let th = (it as f64 + 0.5) / nt as f64 * std::f64::consts::TAU;
                let w = rho;
                area += w;
                for a in 1..12u32 {
                    for b in a..12u32 {
                        acc[a as usize][b as usize] +=
                            w * zernike(a, rho, th) * zernike(b, rho, th);
                    }
                }
            }
        }
        for a in 1..12usize {
            for b in a..12usize {
                let v = acc[a][b] / area;
                let want = if a == b { 1.0 } else { 0.0 };
                assert!((v - want).abs() < 2e-3, "<Z{a} Z{b}> = {v}");
            }
        }
    }
}
