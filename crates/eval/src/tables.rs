//! The paper's two evaluations (§5): per-card ROI means (Table 2) and the wallpaper profile
//! (Table 3).
//!
//! * Card: for each ROI, `measured_m` = mean of the finite estimates inside the box;
//!   `rel_err = |measured_m − true_m| / true_m` with `true_m` the card's true depth from the
//!   region file.
//! * Wallpaper profile (10 rows × 640 columns): per column `j`, over the rows of the band where
//!   the estimate is finite and the ground truth finite and > 0, `est_j` = mean estimate and
//!   `true_j` = mean ground truth; `rel_j = |est_j − true_j| / true_j`. Reported: the maximum
//!   and the mean of `rel_j` over the columns that have at least one such row. (The paper only
//!   says "the depth value on a profile with a width of 10 pixels and length of 640 pixels is
//!   used as the calculated value"; averaging the 10 rows per column is our reading.)

use crate::error::{EvalError, Result};
use crate::metrics::{DepthView, is_valid};
use crate::regions::EvalRegions;

pub use lcdepth_io::results::{CardRow, ProfileColumn, WallpaperRow};

fn check_size(regions: &EvalRegions, map: &DepthView<'_>, what: &str) -> Result<()> {
    if map.width != regions.width_px || map.height != regions.height_px {
        return Err(EvalError::SizeMismatch {
            what: what.into(),
            got_w: map.width,
            got_h: map.height,
            want_w: regions.width_px,
            want_h: regions.height_px,
        });
    }
    Ok(())
}

/// Table 2 of `estimate` for every ROI of `regions`.
pub fn card_table(estimate: DepthView<'_>, regions: &EvalRegions) -> Result<Vec<CardRow>> {
    check_size(regions, &estimate, "estimate")?;
    regions
        .rois
        .iter()
        .map(|roi| {
            let b = roi.bbox;
            let (mut sum, mut n) = (0.0f64, 0usize);
            for y in b.y0..b.y1 {
                for x in b.x0..b.x1 {
                    let p = estimate.at(x, y);
                    if p.is_finite() {
                        sum += p as f64;
                        n += 1;
                    }
                }
            }
            if n == 0 {
                return Err(EvalError::NoValidPixels {
                    region: roi.name.clone(),
                });
            }
            let measured_m = sum / n as f64;
            Ok(CardRow {
                name: roi.name.clone(),
                true_m: roi.true_depth_m,
                measured_m,
                rel_err: (measured_m - roi.true_depth_m).abs() / roi.true_depth_m,
                valid_px: n,
            })
        })
        .collect()
}

/// Table 3 of `estimate` against `truth` along the profile of `regions`.
pub fn wallpaper_profile(
    estimate: DepthView<'_>,
    truth: DepthView<'_>,
    regions: &EvalRegions,
) -> Result<WallpaperRow> {
    check_size(regions, &estimate, "estimate")?;
    check_size(regions, &truth, "ground truth")?;
    let profile = regions
        .profile
        .as_ref()
        .ok_or_else(|| EvalError::NoValidPixels {
            region: "profile (the region file has none)".into(),
        })?;
    let b = profile.bbox;
    let mut columns = Vec::new();
    for x in b.x0..b.x1 {
        let (mut sp, mut sg, mut n) = (0.0f64, 0.0f64, 0usize);
        for y in b.y0..b.y1 {
            let (p, g) = (estimate.at(x, y), truth.at(x, y));
            if is_valid(p, g) {
                sp += p as f64;
                sg += g as f64;
                n += 1;
            }
        }
        if n > 0 {
            columns.push(ProfileColumn {
                x,
                estimate_m: sp / n as f64,
                true_m: sg / n as f64,
            });
        }
    }
    if columns.is_empty() {
        return Err(EvalError::NoValidPixels {
            region: profile.name.clone(),
        });
    }
    let rel: Vec<f64> = columns
        .iter()
        .map(|c| (c.estimate_m - c.true_m).abs() / c.true_m)
        .collect();
    Ok(WallpaperRow {
        max_rel_err: rel.iter().copied().fold(0.0, f64::max),
        mean_rel_err: rel.iter().sum::<f64>() / rel.len() as f64,
        columns: columns.len(),
        skipped_columns: b.width() - columns.len(),
        profile: columns,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::regions::{COORDINATES, PixelBox, Profile, REGIONS_FORMAT, Roi};

    fn regions(w: usize, h: usize) -> EvalRegions {
        EvalRegions {
            format: REGIONS_FORMAT.into(),
            scene: "t.gltf".into(),
            width_px: w,
            height_px: h,
            coordinates: COORDINATES.into(),
            rois: vec![
                Roi {
                    name: "left".into(),
                    true_depth_m: 0.10,
                    bbox: PixelBox {
                        x0: 0,
                        y0: 1,
                        x1: 2,
                        y1: 3,
                    },
                },
                Roi {
                    name: "right".into(),
                    true_depth_m: 0.20,
                    bbox: PixelBox {
                        x0: 2,
                        y0: 0,
                        x1: 4,
                        y1: 1,
                    },
                },
            ],
            profile: Some(Profile {
                name: "band".into(),
                bbox: PixelBox {
                    x0: 0,
                    y0: 1,
                    x1: 4,
                    y1: 3,
                },
                depth_at_left_edge_m: 0.1,
                depth_at_right_edge_m: 0.2,
            }),
        }
    }

    #[test]
    fn card_rows_by_hand() {
        // 4×3 estimate; ROI "left" = (0..2)×(1..3) = {0.11, 0.12, NaN, 0.13}, "right" = {0.19, 0.18}.
        let e = [
            9.0,
            9.0,
            0.19,
            0.18, //
            0.11,
            0.12,
            9.0,
            9.0, //
            f32::NAN,
            0.13,
            9.0,
            9.0,
        ];
        let rows = card_table(DepthView::new("e", 4, 3, &e).unwrap(), &regions(4, 3)).unwrap();
        let m0 = (0.11f32 as f64 + 0.12f32 as f64 + 0.13f32 as f64) / 3.0;
        assert_eq!(rows[0].valid_px, 3);
        assert!((rows[0].measured_m - m0).abs() < 1e-15);
        assert!((rows[0].measured_m - 0.12).abs() < 1e-7);
        assert!((rows[0].rel_err - 0.2).abs() < 1e-6); // |0.12 − 0.10| / 0.10
        assert!((rows[1].measured_m - 0.185).abs() < 1e-7);
        assert!((rows[1].rel_err - 0.075).abs() < 1e-6); // 0.015 / 0.2
        // Wrong size and an all-NaN ROI are errors.
        assert!(card_table(DepthView::new("e", 3, 4, &e).unwrap(), &regions(4, 3)).is_err());
        let nan = [f32::NAN; 12];
        let err = card_table(DepthView::new("e", 4, 3, &nan).unwrap(), &regions(4, 3)).unwrap_err();
        assert!(err.to_string().starts_with("left: no valid pixel"), "{err}");
    }

    #[test]
    fn wallpaper_profile_by_hand() {
        // Band rows 1..3. Column 0: est (0.11, 0.13) vs gt (0.10, 0.10) → 0.12 vs 0.10 → 20 %.
        // Column 1: est (0.15, NaN) vs gt (0.15, 0.2) → only row 1: 0 %. Column 2: gt +inf in
        // both rows → skipped. Column 3: est (0.21, 0.19) vs gt (0.2, 0.2) → 0.2 vs 0.2 → 0 %.
        let inf = f32::INFINITY;
        let e = [
            1.0,
            1.0,
            1.0,
            1.0, //
            0.11,
            0.15,
            0.3,
            0.21, //
            0.13,
            f32::NAN,
            0.3,
            0.19,
        ];
        let g = [
            1.0, 1.0, 1.0, 1.0, //
            0.10, 0.15, inf, 0.2, //
            0.10, 0.2, inf, 0.2,
        ];
        let r = regions(4, 3);
        let w = wallpaper_profile(
            DepthView::new("e", 4, 3, &e).unwrap(),
            DepthView::new("g", 4, 3, &g).unwrap(),
            &r,
        )
        .unwrap();
        assert_eq!((w.columns, w.skipped_columns), (3, 1));
        assert_eq!(
            w.profile.iter().map(|c| c.x).collect::<Vec<_>>(),
            vec![0, 1, 3]
        );
        assert!((w.max_rel_err - 0.2).abs() < 1e-6);
        assert!((w.mean_rel_err - 0.2 / 3.0).abs() < 1e-6);
    }
}
