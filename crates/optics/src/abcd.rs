//! Paraxial ray-transfer (ABCD) matrices.
//!
//! A ray is `(h, θ)`: height above the axis (m) and slope dh/ds (rad) along the direction of
//! travel. Propagation over a distance `s` is `T(s) = [[1, s], [0, 1]]`; a thin lens of power
//! `P` is `L(P) = [[1, 0], [−P, 1]]`. Matrices compose right to left in the order the ray meets
//! the elements.

use serde::{Deserialize, Serialize};

/// A 2×2 paraxial ray-transfer matrix `[[a, b], [c, d]]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Abcd {
    /// Height from height.
    pub a: f64,
    /// Height from slope (m per rad).
    pub b: f64,
    /// Slope from height (−power, m⁻¹).
    pub c: f64,
    /// Slope from slope.
    pub d: f64,
}

impl Abcd {
    /// The identity.
    pub const IDENTITY: Self = Self {
        a: 1.0,
        b: 0.0,
        c: 0.0,
        d: 1.0,
    };

    /// Free propagation over `s` metres.
    #[inline]
    pub fn translation(s: f64) -> Self {
        Self {
            a: 1.0,
            b: s,
            c: 0.0,
            d: 1.0,
        }
    }

    /// A thin lens of power `p` (m⁻¹).
    #[inline]
    pub fn thin_lens(p: f64) -> Self {
        Self {
            a: 1.0,
            b: 0.0,
            c: -p,
            d: 1.0,
        }
    }

    /// `self · rhs`: first `rhs`, then `self`.
    #[inline]
    #[allow(clippy::should_implement_trait)]
    pub fn mul(self, rhs: Self) -> Self {
        Self {
            a: self.a * rhs.a + self.b * rhs.c,
            b: self.a * rhs.b + self.b * rhs.d,
            c: self.c * rhs.a + self.d * rhs.c,
            d: self.c * rhs.b + self.d * rhs.d,
        }
    }

    /// Applies the matrix to a ray `(h, θ)`.
    #[inline]
    pub fn apply(self, h: f64, theta: f64) -> (f64, f64) {
        (self.a * h + self.b * theta, self.c * h + self.d * theta)
    }

    /// The determinant (1 for systems in one medium).
    #[inline]
    pub fn det(self) -> f64 {
        self.a * self.d - self.b * self.c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thin_lens_focuses_parallel_rays_at_focal_length() {
        let f = 0.025;
        let m = Abcd::translation(f).mul(Abcd::thin_lens(1.0 / f));
        let (h, _) = m.apply(1e-3, 0.0);
        assert!(h.abs() < 1e-15);
        assert!((m.det() - 1.0).abs() < 1e-12);
    }
}
