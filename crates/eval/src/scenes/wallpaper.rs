//! Scene 2, "wallpaper": a flat textured wall, tilted about the vertical axis so that its depth
//! on the chief rays grows from 10 cm at the image's left edge to 14 cm at its right edge.

use super::gltf::{GltfBuilder, Vertex};
use super::texture::wallpaper;
use super::{NEAR_FOCUS_M, SAFETY_MARGIN_M, SceneFiles};
use crate::error::Result;
use crate::geometry::ViewGeometry;
use crate::regions::{COORDINATES, EvalRegions, PixelBox, Profile, REGIONS_FORMAT};
use std::path::Path;

/// Depth (m) on the chief ray of the image's left edge.
const LEFT_DEPTH_M: f64 = 0.10;
/// Depth (m) on the chief ray of the image's right edge.
const RIGHT_DEPTH_M: f64 = 0.14;
/// Texture tile (texels).
const TILE_W: usize = 640;
const TILE_H: usize = 512;
/// Halftone screen pitch of the print (texels) along the wall and vertically.
const SCREEN_U: usize = 10;
const SCREEN_V: usize = 8;
/// Profile rows `[first, end)`: 10 rows about the middle of the image.
const PROFILE_ROWS: (usize, usize) = (235, 245);

/// The tilted wall: the plane `z − d = a + b·x` (world metres, `d` the stop depth) and its
/// rectangle and texture mapping.
#[derive(Debug, Clone, PartialEq)]
pub struct WallpaperLayout {
    /// Depth of the plane at x = 0, minus the stop depth, `a` (m).
    pub offset_m: f64,
    /// Slope dz/dx of the plane, `b`.
    pub slope: f64,
    /// Extent of the wall in x (m): left, right.
    pub x_m: (f64, f64),
    /// Extent of the wall in y (m): bottom, top.
    pub y_m: (f64, f64),
    /// Texel size along the wall, horizontally (m of arc length) = the smallest arc length one
    /// image column covers (at the left edge).
    pub texel_u_m: f64,
    /// Texel size vertically (m) = one pixel footprint at the left edge's depth.
    pub texel_v_m: f64,
    /// Stop depth `d` (m).
    pub stop_depth_m: f64,
}

impl WallpaperLayout {
    /// x (m) of the wall point on the chief ray of slope `s`.
    pub fn x_on_ray(&self, s: f64) -> f64 {
        s * self.offset_m / (1.0 - self.slope * s)
    }

    /// Depth (m) of the wall on the chief ray of slope `s`: `d + a / (1 − b·s)`.
    pub fn depth_on_ray(&self, s: f64) -> f64 {
        self.stop_depth_m + self.offset_m / (1.0 - self.slope * s)
    }

    /// Depth (m) of the wall at world x (m).
    pub fn depth_at_x(&self, x: f64) -> f64 {
        self.stop_depth_m + self.offset_m + self.slope * x
    }
}

/// The wall for a view: through the left-edge chief ray at 10 cm and the right-edge
/// chief ray at 14 cm; wide and tall enough that the rays of every pixel hit it for
/// any focus from [`NEAR_FOCUS_M`] to infinity (checked at the extreme rays: the hit x is
/// monotone in stop position, slope and focus vergence), plus [`SAFETY_MARGIN_M`].
pub fn wallpaper_layout(g: &ViewGeometry) -> WallpaperLayout {
    let d = g.stop_depth_m;
    let (s_l, s_r) = (g.slope_x(0.0), g.slope_x(g.width_px as f64));
    let (x_l, x_r) = (s_l * (LEFT_DEPTH_M - d), s_r * (RIGHT_DEPTH_M - d));
    let slope = (RIGHT_DEPTH_M - LEFT_DEPTH_M) / (x_r - x_l);
    let offset_m = (LEFT_DEPTH_M - d) - slope * x_l;
    // Ray x(z) = a_x + m·(z − d), m = s − a_x·w, w = 1/(z_f − d) ∈ [0, 1/(near − d)];
    // it meets the plane at x = (a_x + m·a) / (1 − m·b).
    let r = g.stop_radius_m;
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for s in [s_l, s_r] {
        for ax in [-r, r] {
            for w in [0.0, 1.0 / (NEAR_FOCUS_M - d)] {
                let m = s - ax * w;
                let x = (ax + m * offset_m) / (1.0 - m * slope);
                lo = lo.min(x);
                hi = hi.max(x);
            }
        }
    }
    let z_far = d + offset_m + slope * hi;
    let half_h =
        g.slope_y(0.0) * (z_far - d) + g.ray_reach_m(z_far, NEAR_FOCUS_M) + SAFETY_MARGIN_M;
    let arc = (1.0 + slope * slope).sqrt();
    let layout = WallpaperLayout {
        offset_m,
        slope,
        x_m: (lo - SAFETY_MARGIN_M, hi + SAFETY_MARGIN_M),
        y_m: (-half_h, half_h),
        texel_u_m: 0.0,
        texel_v_m: g.pixel_footprint_m(LEFT_DEPTH_M),
        stop_depth_m: d,
    };
    let texel_u_m = (0..g.width_px)
        .map(|c| {
            arc * (layout.x_on_ray(g.slope_x(c as f64 + 1.0))
                - layout.x_on_ray(g.slope_x(c as f64)))
        })
        .fold(f64::INFINITY, f64::min);
    WallpaperLayout {
        texel_u_m,
        ..layout
    }
}

pub(super) fn build() -> Result<SceneFiles> {
    let g = ViewGeometry::paper();
    let w = wallpaper_layout(&g);
    let mut b = GltfBuilder::new("wallpaper");
    let png = "wallpaper.png".to_string();
    let tex = wallpaper(0x3A11_9A9E, TILE_W, TILE_H, SCREEN_U, SCREEN_V);
    let png_bytes = tex.png_bytes(Path::new(&png))?;
    let material = b.textured_material("wallpaper", &png);
    let arc = (1.0 + w.slope * w.slope).sqrt();
    // glTF: Z = −z = −(d + a + b·x); front normal ∝ (b, 0, 1) (towards the camera).
    let n = [w.slope / arc, 0.0, 1.0 / arc];
    let normal = [n[0] as f32, n[1] as f32, n[2] as f32];
    let x_left_edge = w.x_on_ray(g.slope_x(0.0));
    let xc = 0.5 * (w.x_m.0 + w.x_m.1);
    let centre = [xc, 0.0, -w.depth_at_x(xc)];
    let corner = |x: f64, y: f64| Vertex {
        position: [
            (x - centre[0]) as f32,
            y as f32,
            (-w.depth_at_x(x) - centre[2]) as f32,
        ],
        normal,
        uv: Some([
            ((x - x_left_edge) * arc / (w.texel_u_m * TILE_W as f64)) as f32,
            (0.5 - y / (w.texel_v_m * TILE_H as f64)) as f32,
        ]),
    };
    let (l, r, bot, top) = (w.x_m.0, w.x_m.1, w.y_m.0, w.y_m.1);
    b.quad_node(
        "wallpaper",
        [
            corner(l, bot),
            corner(r, bot),
            corner(r, top),
            corner(l, top),
        ],
        material,
        centre,
    );
    let (gltf, bin) = b.finish("wallpaper.bin");
    let regions = EvalRegions {
        format: REGIONS_FORMAT.into(),
        scene: "wallpaper.gltf".into(),
        width_px: g.width_px,
        height_px: g.height_px,
        coordinates: COORDINATES.into(),
        rois: Vec::new(),
        profile: Some(Profile {
            name: "profile_10x640".into(),
            bbox: PixelBox {
                x0: 0,
                y0: PROFILE_ROWS.0,
                x1: g.width_px,
                y1: PROFILE_ROWS.1,
            },
            depth_at_left_edge_m: LEFT_DEPTH_M,
            depth_at_right_edge_m: RIGHT_DEPTH_M,
        }),
    };
    Ok(SceneFiles {
        files: vec![
            ("wallpaper.gltf".into(), gltf.into_bytes()),
            ("wallpaper.bin".into(), bin),
            (png, png_bytes),
            (
                "wallpaper.eval.json".into(),
                regions.to_json_string().into_bytes(),
            ),
        ],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wall_depth_runs_from_10_to_14_cm_across_the_image() {
        let g = ViewGeometry::paper();
        let w = wallpaper_layout(&g);
        assert!((w.depth_on_ray(g.slope_x(0.0)) - 0.10).abs() < 1e-12);
        assert!((w.depth_on_ray(g.slope_x(640.0)) - 0.14).abs() < 1e-12);
        // Depth grows monotonically across the columns.
        let z: Vec<f64> = (0..=640)
            .map(|c| w.depth_on_ray(g.slope_x(c as f64)))
            .collect();
        assert!(z.windows(2).all(|p| p[1] > p[0]));
        // A chief ray meets the plane where the plane equation says.
        let s = g.slope_x(200.5);
        let x = w.x_on_ray(s);
        assert!((x - s * (w.depth_at_x(x) - g.stop_depth_m)).abs() < 1e-15);
    }

    #[test]
    fn every_ray_hits_the_wall_and_texels_are_at_most_one_pixel() {
        let g = ViewGeometry::paper();
        let w = wallpaper_layout(&g);
        let d = g.stop_depth_m;
        for &zf in &[NEAR_FOCUS_M, 0.1, 0.14, 0.366, 1e9] {
            for col in (0..=640).step_by(32) {
                for &row in &[0.0, 240.0, 480.0] {
                    for k in 0..16 {
                        let phi = k as f64 * std::f64::consts::TAU / 16.0;
                        let (ax, ay) = (g.stop_radius_m * phi.cos(), g.stop_radius_m * phi.sin());
                        let (mx, my) = (
                            g.slope_x(col as f64) - ax / (zf - d),
                            g.slope_y(row) - ay / (zf - d),
                        );
                        let x = (ax + mx * w.offset_m) / (1.0 - mx * w.slope);
                        let y = ay + my * (w.depth_at_x(x) - d);
                        assert!(x > w.x_m.0 && x < w.x_m.1, "x {x} col {col} focus {zf}");
                        assert!(y > w.y_m.0 && y < w.y_m.1, "y {y} row {row} focus {zf}");
                    }
                }
            }
        }
        // Texels ≤ 1 px everywhere in the view, in both directions.
        let arc = (1.0 + w.slope * w.slope).sqrt();
        for c in 0..640 {
            let (s0, s1) = (g.slope_x(c as f64), g.slope_x(c as f64 + 1.0));
            let along = arc * (w.x_on_ray(s1) - w.x_on_ray(s0));
            assert!(w.texel_u_m <= along * (1.0 + 1e-12));
            let z = w.depth_on_ray(0.5 * (s0 + s1));
            assert!(w.texel_v_m <= g.pixel_footprint_m(z) * (1.0 + 1e-12));
        }
    }
}
