//! Property tests of the exact lens system over random powers, depths and field points.

#![allow(clippy::unwrap_used)]

use glam::DVec2;
use lcdepth_optics::{Diopters, LensSystem, Meters};
use proptest::prelude::*;

fn system() -> LensSystem {
    LensSystem::paper()
}

proptest! {
    /// inverse(focus(P)) == P over the LC lens's whole range and beyond.
    #[test]
    fn inverse_of_focus_is_identity(p in -6.0f64..12.0) {
        let sys = system();
        if let Some(u) = sys.focus_distance(Diopters(p)) {
            prop_assert!((sys.p_lc_for_focus(u).0 - p).abs() < 1e-9 * (1.0 + p.abs()));
        }
    }

    /// focus(inverse(u)) == u for every depth in front of the LC lens.
    #[test]
    fn focus_of_inverse_is_identity(u in 0.02f64..5.0) {
        let sys = system();
        let back = sys.focus_distance(sys.p_lc_for_focus(Meters(u))).unwrap();
        prop_assert!((back.0 - u).abs() < 1e-9 * u);
    }

    /// Blur is 0 at the focus distance and grows monotonically away from it on both sides.
    #[test]
    fn blur_zero_at_focus_and_monotone(p in -4.3f64..5.6, a in 0.0f64..1.0, b in 0.0f64..1.0) {
        let sys = system();
        let uf = sys.focus_distance(Diopters(p)).unwrap().0;
        prop_assert!(sys.blur_diameter(Diopters(p), Meters(uf)).0 < 1e-12);
        // Two depths on the far side and two on the near side, ordered by distance from focus.
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        let far = |s: f64| uf + s * 2.0;
        let near = |s: f64| uf - s * (uf - 0.006);
        let blur = |z: f64| sys.blur_diameter(Diopters(p), Meters(z)).0;
        prop_assert!(blur(far(lo)) <= blur(far(hi)) + 1e-15);
        prop_assert!(blur(near(lo)) <= blur(near(hi)) + 1e-15);
    }

    /// The chief ray (through the stop centre) lands at the same sensor point for every P_LC.
    #[test]
    fn chief_ray_landing_is_independent_of_power(tx in -0.03f64..0.03, ty in -0.03f64..0.03,
                                                  p1 in -6.0f64..8.0, p2 in -6.0f64..8.0) {
        let sys = system();
        let t = DVec2::new(tx, ty);
        let a = sys.chief_ray_landing(t, Diopters(p1));
        let b = sys.chief_ray_landing(t, Diopters(p2));
        prop_assert!((a - b).length() < 1e-15);
        // And the traced chief ray from a film point leaves the stop centre in the same
        // direction whatever the LC power.
        let film = DVec2::new(tx, ty) * 0.02;
        let r1 = sys.trace_from_sensor(film, DVec2::ZERO, Diopters(p1));
        let r2 = sys.trace_from_sensor(film, DVec2::ZERO, Diopters(p2));
        prop_assert!((r1.direction - r2.direction).length() < 1e-14);
    }

    /// The exact blur equals the blur measured by tracing the marginal ray through the stop
    /// edge with the ray-transfer matrix (an independent computation).
    #[test]
    fn blur_matches_marginal_ray_trace(p in -4.3f64..5.6, z in 0.05f64..1.0) {
        let sys = system();
        let m = sys.object_to_sensor(Diopters(p), Meters(z));
        let x = z - sys.lc_to_main.0;
        let r = 0.5 * sys.aperture.0;
        let (h, _) = m.apply(0.0, r / x);
        let blur = sys.blur_diameter(Diopters(p), Meters(z)).0;
        prop_assert!((2.0 * h.abs() - blur).abs() < 1e-12);
    }
}

#[test]
fn paper_and_exact_agree_only_with_the_lc_lens_off() {
    let sys = system();
    let e = sys.focus_distance(Diopters(0.0)).unwrap().0;
    let p = sys.paper_focus_distance(Diopters(0.0)).unwrap().0;
    assert!((e - p).abs() < 1e-12);
    for pw in [5.6, -4.3] {
        let e = sys.focus_distance(Diopters(pw)).unwrap().0;
        let p = sys.paper_focus_distance(Diopters(pw)).unwrap().0;
        assert!((e - p).abs() > 5e-3, "{pw}: {e} vs {p}");
    }
}
