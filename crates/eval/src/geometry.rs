//! Which part of the scene each pixel sees: the camera's view geometry, as the scenes need it.
//!
//! Camera frame of the scenes (glTF): the main lens at the origin, looking down −Z, +Y up; depth
//! `z` (m, along the optical axis) is glTF `−Z`. The chief ray of every pixel passes the centre
//! of the stop, the LC lens at depth `d`, so a pixel at film position `h` looks along the slope
//! `h / k`, where `k` is [`LensSystem::image_scale_per_radian`]. The image is stored upright:
//! column `c` grows to +x (right), row `r` grows to −y (down).

use lcdepth_optics::{Camera, LensSystem};

/// View geometry of a camera: image size, pixel pitch and the chief-ray slope per pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewGeometry {
    /// Image width (px).
    pub width_px: usize,
    /// Image height (px).
    pub height_px: usize,
    /// Slope change per pixel, pixel pitch / `k` (rad per px).
    pub slope_per_px: f64,
    /// Depth of the LC lens (the stop) in front of the main lens, `d` (m).
    pub stop_depth_m: f64,
    /// Radius of the stop, `D/2` (m).
    pub stop_radius_m: f64,
}

impl ViewGeometry {
    /// The geometry of a camera.
    pub fn of(camera: &Camera) -> Self {
        Self::from_parts(
            &camera.system,
            camera.width_px,
            camera.height_px,
            camera.pixel_pitch.0,
        )
    }

    /// The geometry of a lens system with a sensor of `width_px × height_px` pixels of
    /// `pixel_pitch_m`.
    pub fn from_parts(
        system: &LensSystem,
        width_px: usize,
        height_px: usize,
        pixel_pitch_m: f64,
    ) -> Self {
        Self {
            width_px,
            height_px,
            slope_per_px: pixel_pitch_m / system.image_scale_per_radian().0,
            stop_depth_m: system.lc_to_main.0,
            stop_radius_m: 0.5 * system.aperture.0,
        }
    }

    /// The paper's camera (640×480, 2.2 µm, [`Camera::paper`]).
    pub fn paper() -> Self {
        Self::of(&Camera::paper())
    }

    /// Chief-ray slope dx/dz (rad) at image column coordinate `col` (pixel edges are integers,
    /// pixel centres at `c + 0.5`; 0 is the left edge of the image).
    pub fn slope_x(&self, col: f64) -> f64 {
        (col - 0.5 * self.width_px as f64) * self.slope_per_px
    }

    /// Chief-ray slope dy/dz (rad) at image row coordinate `row` (0 is the top edge; +y is up).
    pub fn slope_y(&self, row: f64) -> f64 {
        -(row - 0.5 * self.height_px as f64) * self.slope_per_px
    }

    /// World x (m) seen by image column coordinate `col` on a fronto-parallel plane at depth `z_m`.
    pub fn world_x(&self, col: f64, z_m: f64) -> f64 {
        self.slope_x(col) * (z_m - self.stop_depth_m)
    }

    /// World y (m) seen by image row coordinate `row` on a fronto-parallel plane at depth `z_m`.
    pub fn world_y(&self, row: f64, z_m: f64) -> f64 {
        self.slope_y(row) * (z_m - self.stop_depth_m)
    }

    /// Side of one pixel's footprint (m) on a fronto-parallel plane at depth `z_m`.
    pub fn pixel_footprint_m(&self, z_m: f64) -> f64 {
        self.slope_per_px * (z_m - self.stop_depth_m)
    }

    /// How far (m) beyond a pixel's chief ray, at depth `z_m`, the rays of that pixel can reach
    /// when the camera focuses anywhere from `near_focus_m` to infinity. A ray through stop point
    /// `a` towards the focus point at `z_f` is at `x = s·(z − d) + a·(1 − (z − d)/(z_f − d))`, so
    /// the reach is `D/2 · max(1, |1 − (z − d)/(near_focus − d)|)`.
    pub fn ray_reach_m(&self, z_m: f64, near_focus_m: f64) -> f64 {
        let d = self.stop_depth_m;
        let near = (1.0 - (z_m - d) / (near_focus_m - d)).abs();
        self.stop_radius_m * near.max(1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_view_matches_the_stated_field_of_view() {
        let g = ViewGeometry::paper();
        // DESIGN.md: 2.83° × 2.12° measured at the LC lens.
        let fov_x = 2.0 * g.slope_x(640.0).atan();
        let fov_y = 2.0 * g.slope_y(0.0).atan();
        assert!(
            (fov_x.to_degrees() - 2.83).abs() < 0.005,
            "{}",
            fov_x.to_degrees()
        );
        assert!(
            (fov_y.to_degrees() - 2.12).abs() < 0.005,
            "{}",
            fov_y.to_degrees()
        );
        // 7.3 µm per pixel at 10 cm, 23 µm at 30 cm (2.2 µm / 28.507 mm × (z − 5.5 mm)).
        assert!((g.pixel_footprint_m(0.10) * 1e6 - 7.293).abs() < 0.01);
        assert!((g.pixel_footprint_m(0.30) * 1e6 - 22.73).abs() < 0.01);
        // Symmetric about the axis, upright.
        assert_eq!(g.slope_x(320.0), 0.0);
        assert!(g.slope_y(0.0) > 0.0 && g.slope_y(480.0) < 0.0);
    }

    #[test]
    fn ray_reach_is_the_stop_radius_at_the_stop_and_grows_behind_the_near_focus() {
        let g = ViewGeometry::paper();
        assert!((g.ray_reach_m(g.stop_depth_m, 0.08) - 0.001).abs() < 1e-15);
        // Brute force over stop points and focus distances.
        let z = 0.30;
        let mut worst: f64 = 0.0;
        for i in 0..=20 {
            let a = -0.001 + 0.0001 * i as f64;
            for j in 0..=200 {
                let w = j as f64 / 200.0 / (0.08 - g.stop_depth_m);
                worst = worst.max((a * (1.0 - (z - g.stop_depth_m) * w)).abs());
            }
        }
        assert!((g.ray_reach_m(z, 0.08) - worst).abs() < 1e-12);
    }
}
