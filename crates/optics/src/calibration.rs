//! Frame calibration: frame index → LC power → in-focus depth, exactly and by eq. 1–2.

use crate::system::LensSystem;
use crate::timing::CaptureTiming;
use crate::transient::Transient;
use crate::units::Seconds;
use serde::{Deserialize, Serialize};

/// What one frame focuses on, at its reference time (mid-exposure, middle row).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrameFocus {
    /// Frame index (0-based).
    pub index: usize,
    /// Reference time (s from the start of the switch).
    pub t_s: f64,
    /// LC power at that time (m⁻¹).
    pub p_lc_dpt: f64,
    /// Total power by eq. 2 (m⁻¹).
    pub total_power_dpt: f64,
    /// Exact in-focus depth (m); +∞ if the power focuses no real object.
    pub focus_distance_m: f64,
    /// In-focus depth by the paper's eq. 1–2 (m); +∞ if none.
    pub focus_distance_paper_m: f64,
    /// RMS wavefront error of the LC lens (waves at the transient's wavelength).
    pub rms_aberration_waves: f64,
}

/// Calibrates every frame of a capture.
pub fn calibrate(
    system: &LensSystem,
    transient: &Transient,
    timing: &CaptureTiming,
) -> Vec<FrameFocus> {
    (0..timing.frame_count)
        .map(|i| frame_focus(system, transient, i, timing.frame_mid_time(i)))
        .collect()
}

/// Calibration of one frame at time `t`.
pub fn frame_focus(
    system: &LensSystem,
    transient: &Transient,
    index: usize,
    t: Seconds,
) -> FrameFocus {
    let p = transient.p_lc(t);
    FrameFocus {
        index,
        t_s: t.0,
        p_lc_dpt: p.0,
        total_power_dpt: system.total_power(p).0,
        focus_distance_m: system.focus_distance(p).map_or(f64::INFINITY, |m| m.0),
        focus_distance_paper_m: system
            .paper_focus_distance(p)
            .map_or(f64::INFINITY, |m| m.0),
        rms_aberration_waves: transient.rms_aberration(t),
    }
}
