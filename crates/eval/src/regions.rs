//! Evaluation regions of a scene: the `*.eval.json` sidecar next to a scene's `.gltf`.
//!
//! Pixel coordinates of the upright `width_px × height_px` image: `x` = column from the left,
//! `y` = row from the top, both starting at 0; boxes are half-open, `[x0, x1) × [y0, y1)`.
//! Depths in metres (z along the optical axis from the main lens).

use crate::error::{EvalError, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Format tag written into every sidecar.
pub const REGIONS_FORMAT: &str = "lcdepth-eval-regions/1";

/// A half-open pixel box `[x0, x1) × [y0, y1)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PixelBox {
    /// First column (inclusive).
    pub x0: usize,
    /// First row (inclusive).
    pub y0: usize,
    /// Last column + 1 (exclusive).
    pub x1: usize,
    /// Last row + 1 (exclusive).
    pub y1: usize,
}

impl PixelBox {
    /// Width (px).
    pub fn width(&self) -> usize {
        self.x1.saturating_sub(self.x0)
    }
    /// Height (px).
    pub fn height(&self) -> usize {
        self.y1.saturating_sub(self.y0)
    }
}

/// A region of interest inside one object of known depth (a card of Table 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Roi {
    /// Name of the object, e.g. `card_10cm` (the glTF node name).
    pub name: String,
    /// True depth of the object's front face (m).
    pub true_depth_m: f64,
    /// The box (px).
    #[serde(rename = "box")]
    pub bbox: PixelBox,
}

/// A depth profile along the image (the wallpaper of Table 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// Name of the profile.
    pub name: String,
    /// The band (px); the profile runs along its columns, averaging its rows.
    #[serde(rename = "box")]
    pub bbox: PixelBox,
    /// Depth (m) of the surface on the chief ray of the image's left edge (informative; the
    /// evaluation uses the ground-truth depth map).
    pub depth_at_left_edge_m: f64,
    /// Depth (m) of the surface on the chief ray of the image's right edge (informative).
    pub depth_at_right_edge_m: f64,
}

/// The contents of a `*.eval.json` sidecar.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalRegions {
    /// Always [`REGIONS_FORMAT`].
    pub format: String,
    /// The scene file these regions belong to (relative to the sidecar).
    pub scene: String,
    /// Image width (px).
    pub width_px: usize,
    /// Image height (px).
    pub height_px: usize,
    /// A human-readable statement of the coordinate convention.
    pub coordinates: String,
    /// Regions of interest (may be empty).
    #[serde(default)]
    pub rois: Vec<Roi>,
    /// The profile, if the scene has one.
    #[serde(default)]
    pub profile: Option<Profile>,
}

/// The coordinate statement written into every sidecar.
pub const COORDINATES: &str = "pixels of the upright image; x = column from the left, y = row from the top, from 0; boxes are half-open [x0, x1) x [y0, y1); depths in metres along the optical axis from the main lens";

impl EvalRegions {
    /// Read and check a sidecar file.
    pub fn from_file(path: &Path) -> Result<Self> {
        Self::from_json_str(&lcdepth_io::fs::read_text(path)?, path)
    }

    /// Parse and check sidecar text; `origin` names the file in errors.
    pub fn from_json_str(text: &str, origin: &Path) -> Result<Self> {
        let r: Self = serde_json::from_str(text).map_err(|e| EvalError::Regions {
            path: origin.to_path_buf(),
            element: format!("line {} column {}", e.line(), e.column()),
            message: e.to_string(),
        })?;
        r.validate(origin)?;
        Ok(r)
    }

    /// Check the format tag, that every box is non-empty and inside the image, and that depths
    /// are finite and positive.
    pub fn validate(&self, origin: &Path) -> Result<()> {
        let bad = |element: String, message: String| EvalError::Regions {
            path: origin.to_path_buf(),
            element,
            message,
        };
        if self.format != REGIONS_FORMAT {
            return Err(bad(
                "format".into(),
                format!("expected \"{REGIONS_FORMAT}\", found \"{}\"", self.format),
            ));
        }
        let check_box = |element: String, b: &PixelBox| -> Result<()> {
            if b.x0 >= b.x1 || b.y0 >= b.y1 {
                return Err(bad(element, format!("empty box {b:?}")));
            }
            if b.x1 > self.width_px || b.y1 > self.height_px {
                return Err(bad(
                    element,
                    format!(
                        "box {b:?} outside the {}x{} image",
                        self.width_px, self.height_px
                    ),
                ));
            }
            Ok(())
        };
        let check_depth = |element: String, z: f64| -> Result<()> {
            if z.is_finite() && z > 0.0 {
                Ok(())
            } else {
                Err(bad(element, format!("depth {z} m is not positive")))
            }
        };
        for (i, roi) in self.rois.iter().enumerate() {
            check_box(format!("rois[{i}] '{}'.box", roi.name), &roi.bbox)?;
            check_depth(
                format!("rois[{i}] '{}'.true_depth_m", roi.name),
                roi.true_depth_m,
            )?;
        }
        if let Some(p) = &self.profile {
            check_box(format!("profile '{}'.box", p.name), &p.bbox)?;
            check_depth(
                format!("profile '{}'.depth_at_left_edge_m", p.name),
                p.depth_at_left_edge_m,
            )?;
            check_depth(
                format!("profile '{}'.depth_at_right_edge_m", p.name),
                p.depth_at_right_edge_m,
            )?;
        }
        Ok(())
    }

    /// Pretty JSON text ending in a newline.
    pub fn to_json_string(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("region types always serialise");
        s.push('\n');
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> EvalRegions {
        EvalRegions {
            format: REGIONS_FORMAT.into(),
            scene: "x.gltf".into(),
            width_px: 64,
            height_px: 48,
            coordinates: COORDINATES.into(),
            rois: vec![Roi {
                name: "a".into(),
                true_depth_m: 0.1,
                bbox: PixelBox {
                    x0: 1,
                    y0: 2,
                    x1: 10,
                    y1: 20,
                },
            }],
            profile: None,
        }
    }

    #[test]
    fn round_trip_and_errors_name_the_element() {
        let p = Path::new("x.eval.json");
        let r = sample();
        assert_eq!(
            EvalRegions::from_json_str(&r.to_json_string(), p).unwrap(),
            r
        );
        let mut bad = sample();
        bad.rois[0].bbox.x1 = 65;
        let e = EvalRegions::from_json_str(&bad.to_json_string(), p)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("x.eval.json: rois[0] 'a'.box: "), "{e}");
        let mut bad = sample();
        bad.rois[0].true_depth_m = -1.0;
        let e = EvalRegions::from_json_str(&bad.to_json_string(), p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("rois[0] 'a'.true_depth_m"), "{e}");
        let e = EvalRegions::from_json_str("{\"format\": 3}", p)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("x.eval.json: line 1"), "{e}");
    }
}
