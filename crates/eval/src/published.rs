//! The paper's published results, as printed, with their source, so reports can show ours
//! beside theirs.

use serde::{Deserialize, Serialize};

/// Where the numbers come from.
pub const PAPER_SOURCE: &str = "H. Xiao, Z. Liu, B. Tan, M. Ye, \"A Depth Sensor Based on Transient Property of Liquid Crystal Lens\", Photonic Sensors 13(2):230230 (2023), Section 5, Tables 2 and 3";

/// One row of the paper's Table 2 ("Depth error of Scene 1"), in the printed units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PublishedCard {
    /// Object distance (cm).
    pub true_cm: f64,
    /// Calculated value (cm).
    pub measured_cm: f64,
    /// Relative error as printed (%).
    pub rel_err_pct: f64,
}

impl PublishedCard {
    /// True distance (m).
    pub fn true_m(&self) -> f64 {
        self.true_cm / 100.0
    }
    /// Calculated value (m).
    pub fn measured_m(&self) -> f64 {
        self.measured_cm / 100.0
    }
    /// Relative error recomputed from the printed distances, |measured − true| / true.
    pub fn recomputed_rel_err(&self) -> f64 {
        (self.measured_cm - self.true_cm).abs() / self.true_cm
    }
}

/// Table 2 of the paper. Note: for the 30 cm card the printed error (1.2 %) does not follow
/// from the printed values (|30.56 − 30| / 30 = 1.87 %); the other four rows agree to the
/// printed rounding.
pub const PAPER_TABLE2: [PublishedCard; 5] = [
    PublishedCard {
        true_cm: 10.0,
        measured_cm: 10.43,
        rel_err_pct: 4.3,
    },
    PublishedCard {
        true_cm: 15.0,
        measured_cm: 14.56,
        rel_err_pct: 2.9,
    },
    PublishedCard {
        true_cm: 20.0,
        measured_cm: 19.14,
        rel_err_pct: 4.3,
    },
    PublishedCard {
        true_cm: 25.0,
        measured_cm: 24.25,
        rel_err_pct: 3.0,
    },
    PublishedCard {
        true_cm: 30.0,
        measured_cm: 30.56,
        rel_err_pct: 1.2,
    },
];

/// The paper's Table 3 ("Depth error of Scene 2").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PublishedWallpaper {
    /// Maximum relative error along the profile (%).
    pub max_rel_err_pct: f64,
    /// Mean relative error along the profile (%).
    pub mean_rel_err_pct: f64,
}

/// Table 3 of the paper.
pub const PAPER_TABLE3: PublishedWallpaper = PublishedWallpaper {
    max_rel_err_pct: 4.1,
    mean_rel_err_pct: 2.1,
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn printed_errors_follow_from_printed_distances_except_the_30_cm_row() {
        for row in &PAPER_TABLE2[..4] {
            let pct = 100.0 * row.recomputed_rel_err();
            assert!(
                (pct - row.rel_err_pct).abs() <= 0.05 + 1e-9,
                "{row:?}: {pct}"
            );
        }
        let last = PAPER_TABLE2[4];
        assert!((100.0 * last.recomputed_rel_err() - 1.8667).abs() < 1e-3);
        assert!((100.0 * last.recomputed_rel_err() - last.rel_err_pct).abs() > 0.5);
    }
}
