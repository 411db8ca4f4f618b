//! # lcdepth-eval
//!
//! The evaluation of the paper (Xiao et al., *Photonic Sensors* 13(2):230230, 2023), §5:
//!
//! * [`scenes`]: the two evaluation scenes, generated as glTF 2.0 with procedural textures —
//!   "card" (five fronto-parallel printed cards at 10, 15, 20, 25, 30 cm; Table 2) and
//!   "wallpaper" (a tilted textured wall from 10 to 14 cm; Table 3) — and their evaluation
//!   regions ([`regions`], the `*.eval.json` sidecars).
//!
//! Depth everywhere is z along the optical axis from the main lens, in metres.
#![deny(missing_docs)]

pub mod error;
pub mod geometry;
pub mod metrics;
pub mod regions;
pub mod scenes;

pub use error::{EvalError, Result};
pub use geometry::ViewGeometry;
pub use regions::{EvalRegions, PixelBox, Profile, Roi};
