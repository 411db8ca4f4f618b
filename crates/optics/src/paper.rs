//! The seed paper's relations, exactly as printed (Xiao et al. 2023, §3).
//!
//! - eq. 1: `1/u + 1/v = P` (Gaussian formula of one equivalent thin lens at the main lens)
//! - eq. 2: `P = P_LC + P_main − d·P_LC·P_main`
//! - eq. 3: `DOF = 2Fδu²P² / (1 − F²δ²u²P⁴)` with the f-number `F = 1/(P·D)`
//!
//! Eq. 1 with a fixed `v` ignores that the principal planes move when P_LC ≠ 0; the exact
//! system is in [`crate::system`]. Both are exposed so the difference can be measured.

use crate::error::{OpticsError, Result};
use crate::system::LensSystem;
use crate::units::{Diopters, Meters};
use serde::{Deserialize, Serialize};

/// Eq. 1 solved for v: the image distance that focuses depth `u` with total power `p`.
pub fn image_distance(p: Diopters, u: Meters) -> Result<Meters> {
    if !(u.0.is_finite() && u.0 > 0.0) {
        return Err(OpticsError::invalid(
            "lens.base_focus_distance_m",
            format!(
                "the focus distance must be a positive finite depth, got {} m",
                u.0
            ),
        ));
    }
    let inv_v = p.0 - 1.0 / u.0;
    if !(inv_v > 0.0) {
        return Err(OpticsError::invalid(
            "lens.base_focus_distance_m",
            format!(
                "{} m is inside the main lens' focal length ({} m): no real image",
                u.0,
                1.0 / p.0
            ),
        ));
    }
    Ok(Meters(1.0 / inv_v))
}

/// Eq. 2: combined power of two thin lenses `d` apart, `P = P1 + P2 − d·P1·P2`.
#[inline]
pub fn combined_power(p_lc: Diopters, p_main: Diopters, d: Meters) -> Diopters {
    Diopters(p_lc.0 + p_main.0 - d.0 * p_lc.0 * p_main.0)
}

/// Depth of field by eq. 3.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", content = "value_m", rename_all = "snake_case")]
pub enum Dof {
    /// A finite depth of field (m).
    Finite(Meters),
    /// The denominator of eq. 3 is ≤ 0: the far limit is at infinity (hyperfocal or beyond).
    Infinite,
}

impl Dof {
    /// The value in metres, `+∞` for [`Dof::Infinite`].
    pub fn meters(self) -> f64 {
        match self {
            Dof::Finite(m) => m.0,
            Dof::Infinite => f64::INFINITY,
        }
    }
}

/// Eq. 3: `DOF = 2Fδu²P² / (1 − F²δ²u²P⁴)` for f-number `f_number`, accepted blur `delta`,
/// object distance `u` and power `p`.
pub fn depth_of_field(f_number: f64, delta: Meters, u: Meters, p: Diopters) -> Dof {
    let (f, d, u, p) = (f_number, delta.0, u.0, p.0);
    let num = 2.0 * f * d * u * u * p * p;
    let den = 1.0 - f * f * d * d * u * u * p.powi(4);
    if den <= 0.0 {
        Dof::Infinite
    } else {
        Dof::Finite(Meters(num / den))
    }
}

/// The paper's relations bound to a [`LensSystem`].
impl LensSystem {
    /// Eq. 2 for this system.
    pub fn total_power(&self, p_lc: Diopters) -> Diopters {
        combined_power(p_lc, self.main_power, self.lc_to_main)
    }

    /// Eq. 1 solved for u: the in-focus distance by the paper's formula, `u = 1/(P − 1/v)`.
    /// `None` when `P ≤ 1/v` (no real object is in focus).
    pub fn paper_focus_distance(&self, p_lc: Diopters) -> Option<Meters> {
        let inv_u = self.total_power(p_lc).0 - 1.0 / self.image_distance.0;
        (inv_u > 0.0).then(|| Meters(1.0 / inv_u))
    }

    /// Eq. 1–2 inverted: the LC power that focuses `u` by the paper's formula,
    /// `P_LC = (1/u + 1/v − P_main)/(1 − d·P_main)`.
    pub fn paper_p_lc_for_focus(&self, u: Meters) -> Diopters {
        let p = 1.0 / u.0 + 1.0 / self.image_distance.0;
        Diopters((p - self.main_power.0) / (1.0 - self.lc_to_main.0 * self.main_power.0))
    }

    /// The paper's f-number `F = 1/(P·D)`.
    pub fn paper_f_number(&self, p_lc: Diopters) -> f64 {
        1.0 / (self.total_power(p_lc).0 * self.aperture.0)
    }

    /// Eq. 3 at the paper's in-focus distance for `p_lc`, with accepted blur `delta`.
    pub fn paper_dof(&self, p_lc: Diopters, delta: Meters) -> Option<Dof> {
        let u = self.paper_focus_distance(p_lc)?;
        Some(depth_of_field(
            self.paper_f_number(p_lc),
            delta,
            u,
            self.total_power(p_lc),
        ))
    }

    /// Blur diameter of the paper-equivalent thin lens (aperture D at the sensor distance v):
    /// `c = D·v·|1/u_f − 1/u|` for a point at `u` when `u_f` is in focus.
    pub fn paper_blur_diameter(&self, u_focus: Meters, u: Meters) -> Meters {
        Meters(self.paper_blur_per_diopter().0 * (1.0 / u_focus.0 - 1.0 / u.0).abs())
    }

    /// `D·v`: blur per diopter of the paper-equivalent thin lens (m per m⁻¹).
    pub fn paper_blur_per_diopter(&self) -> Meters {
        Meters(self.aperture.0 * self.image_distance.0)
    }

    /// Airy first-zero diameter `2.44·λ·v/D` of the paper-equivalent thin lens (pupil D at the
    /// main lens). The exact system's exit pupil gives [`LensSystem::airy_diameter`].
    pub fn paper_airy_diameter(&self, wavelength: Meters) -> Meters {
        Meters(2.44 * wavelength.0 * self.image_distance.0 / self.aperture.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::test_util::sig4;

    #[test]
    fn image_distance_matches_design() {
        // DESIGN.md §2 ✓ v = 1/(40 − 1/0.164) = 29.496 mm.
        let v = LensSystem::paper().image_distance;
        assert_eq!(sig4(v.mm()), 29.50);
        assert!((v.mm() - 29.496).abs() < 5e-4);
    }

    #[test]
    fn paper_focus_distances_match_design() {
        // ✓ 9.555 / 16.400 / 36.449 cm.
        let sys = LensSystem::paper();
        let cm = |p| sig4(sys.paper_focus_distance(Diopters(p)).unwrap().cm());
        assert_eq!(cm(5.6), 9.555);
        assert_eq!(cm(0.0), 16.40);
        assert_eq!(cm(-4.3), 36.45);
        assert!((sys.paper_focus_distance(Diopters(-4.3)).unwrap().cm() - 36.449).abs() < 5e-4);
    }

    #[test]
    fn paper_dof_matches_design() {
        // ✓ 0.089 / 0.237 / 1.071 cm with δ = 2.2 µm, D = 2.0 mm.
        let sys = LensSystem::paper();
        let delta = Meters::from_um(2.2);
        let cm = |p| match sys.paper_dof(Diopters(p), delta).unwrap() {
            Dof::Finite(m) => m.cm(),
            Dof::Infinite => f64::INFINITY,
        };
        assert!((cm(5.6) - 0.089).abs() < 5e-4, "{}", cm(5.6));
        assert!((cm(0.0) - 0.237).abs() < 5e-4, "{}", cm(0.0));
        assert!((cm(-4.3) - 1.071).abs() < 5e-4, "{}", cm(-4.3));
        assert_eq!(sig4(cm(-4.3)), 1.071);
    }

    #[test]
    fn dof_denominator_non_positive_is_infinite() {
        // A large blur circle at a far distance puts the far limit at infinity.
        let d = depth_of_field(14.0, Meters(1e-3), Meters(10.0), Diopters(40.0));
        assert_eq!(d, Dof::Infinite);
    }

    #[test]
    fn airy_and_blur_per_diopter_match_design() {
        let sys = LensSystem::paper();
        // ✓ 2.44·λ·v/D ≈ 19.8 µm at 550 nm; 59 µm per diopter.
        assert_eq!(sig4(sys.paper_airy_diameter(Meters(550e-9)).um()), 19.79);
        assert_eq!(sig4(sys.paper_blur_per_diopter().um()), 58.99);
    }

    #[test]
    fn paper_inverse_roundtrips() {
        let sys = LensSystem::paper();
        for p in [5.6, 2.0, 0.0, -4.3] {
            let u = sys.paper_focus_distance(Diopters(p)).unwrap();
            assert!((sys.paper_p_lc_for_focus(u).0 - p).abs() < 1e-9);
        }
    }
}
