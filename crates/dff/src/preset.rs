//! The named solver pipelines: presets of [`DffParams`], by name.
//!
//! One enum for every place that picks a preset — `lcdepth solve --pipeline`, the base pipeline
//! of a sweep, the pipelines `lcdepth reproduce` compares. With the `clap` cargo feature it is a
//! `clap::ValueEnum`, so command lines take it directly.

use crate::solve::DffParams;
use serde::{Deserialize, Serialize};

/// A named DFF pipeline: a preset of [`DffParams`].
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, Default,
)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum Pipeline {
    /// Xiao et al. 2023: MLAP → WTA → guided-filter aggregation → WTA → AIF → refinement.
    ///
    /// The parameters: [`DffParams::paper`].
    #[default]
    Paper,
    /// The preset chosen on the DFF benchmark: gray-level variance (5 × 5), guided-filter
    /// aggregation r = 20, ε = 0.1 with an inner window (ρ = 5, weight 0.3), sub-frame Gaussian
    /// interpolation, noise-aware confidence (none at peaks on the sweep's ends) weighting the
    /// refinement (λ = 0.02), a joint weighted median filter of the depth (r = 4, σ = 10 DN).
    ///
    /// The parameters: [`DffParams::refined`].
    Refined,
}

impl Pipeline {
    /// Every preset, in report order.
    pub const ALL: [Pipeline; 2] = [Pipeline::Paper, Pipeline::Refined];

    /// The solver parameters of the preset.
    pub fn params(self) -> DffParams {
        match self {
            Pipeline::Paper => DffParams::paper(),
            Pipeline::Refined => DffParams::refined(),
        }
    }

    /// Short name (`paper`, `refined`): command-line value, folder and key name.
    pub fn name(self) -> &'static str {
        match self {
            Pipeline::Paper => "paper",
            Pipeline::Refined => "refined",
        }
    }

    /// The preset of a short name ([`Pipeline::name`]).
    pub fn by_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_select_the_presets() {
        for p in Pipeline::ALL {
            assert_eq!(Pipeline::by_name(p.name()), Some(p));
        }
        assert_eq!(Pipeline::by_name("fast"), None);
        assert_eq!(Pipeline::Paper.params(), DffParams::paper());
        assert_eq!(Pipeline::Refined.params(), DffParams::refined());
        assert_eq!(
            serde_json::to_string(&Pipeline::Refined).expect("serialises"),
            "\"refined\""
        );
    }
}
