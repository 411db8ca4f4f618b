//! Sweep keys: any key of the camera configuration (a dotted path `section.key` of the TOML,
//! set through serde so that unknown keys and wrong types are the same one-line errors as in a
//! config file), solver keys (`dff.*`), render keys (`render.*`), the derived key
//! `sensor.binning`, and short aliases for the common ones.

use crate::error::{EvalError, Result};
use lcdepth_dff::{DffParams, FocusMeasure};
use lcdepth_optics::CameraConfig;
use serde_json::Value;

/// Short names and the keys they stand for.
pub const ALIASES: &[(&str, &str)] = &[
    ("aperture_mm", "lens.aperture_mm"),
    ("focal_length_mm", "lens.main_focal_length_mm"),
    ("lc_to_main_mm", "lens.lc_to_main_mm"),
    ("base_focus_m", "lens.base_focus_distance_m"),
    ("polarizer", "lens.polarizer"),
    ("direction", "transient.direction"),
    ("model", "transient.model"),
    ("duration_s", "transient.duration_s"),
    ("switching_s", "transient.duration_s"),
    ("focus_from_m", "transient.focus_from_m"),
    ("focus_to_m", "transient.focus_to_m"),
    ("p_from_dpt", "transient.p_from_dpt"),
    ("p_to_dpt", "transient.p_to_dpt"),
    ("frames", "capture.frame_count"),
    ("frame_count", "capture.frame_count"),
    ("frame_rate_hz", "capture.frame_rate_hz"),
    ("exposure_ms", "capture.exposure_ms"),
    ("start_delay_s", "capture.start_delay_s"),
    ("line_time_us", "capture.line_time_us"),
    ("focus_mode", "capture.focus_mode"),
    ("width_px", "sensor.width_px"),
    ("height_px", "sensor.height_px"),
    ("pixel_pitch_um", "sensor.pixel_pitch_um"),
    ("pitch_um", "sensor.pixel_pitch_um"),
    ("read_noise_e", "sensor.read_noise_e"),
    ("full_well_e", "sensor.full_well_e"),
    ("qe", "sensor.quantum_efficiency"),
    ("bit_depth", "sensor.bit_depth"),
    ("binning", "sensor.binning"),
    ("psf", "psf.enabled"),
    ("measure", "dff.measure"),
    ("window_radius", "dff.window_radius"),
    ("gf_radius", "dff.gf_radius"),
    ("gf_eps", "dff.gf_eps"),
    ("gf_subsample", "dff.gf_subsample"),
    ("gf_inner", "dff.gf_inner"),
    ("median", "dff.median"),
    ("median_guard", "dff.median_guard"),
    ("pipeline", "dff.pipeline"),
    ("subframe", "dff.subframe"),
    ("refine", "dff.refine"),
    ("spp", "render.spp"),
];

/// Keys that are not camera-configuration keys.
pub const SOLVER_KEYS: &[&str] = &[
    "dff.pipeline",
    "dff.measure",
    "dff.window_radius",
    "dff.gf_radius",
    "dff.gf_eps",
    "dff.gf_subsample",
    "dff.gf_inner",
    "dff.median",
    "dff.median_guard",
    "dff.subframe",
    "dff.refine",
];

/// What a design sets besides the camera: solver parameters and samples per pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignSettings {
    /// Camera configuration.
    pub camera: CameraConfig,
    /// Solver parameters.
    pub dff: DffParams,
    /// Samples per pixel.
    pub spp: u32,
}

/// The canonical key of `name` (an alias or a dotted key); errors name it.
pub fn canonical(name: &str) -> Result<String> {
    let name = name.trim();
    if let Some((_, k)) = ALIASES.iter().find(|(a, _)| *a == name) {
        return Ok((*k).to_string());
    }
    if SOLVER_KEYS.contains(&name) || name == "render.spp" || name == "sensor.binning" {
        return Ok(name.to_string());
    }
    let (section, key) = name.split_once('.').ok_or_else(|| {
        EvalError::Spec(format!(
            "--vary {name}: unknown key (use a dotted config key such as lens.aperture_mm, a dff.* or render.* key, or one of the short names: {})",
            ALIASES.iter().map(|(a, _)| *a).collect::<Vec<_>>().join(", ")
        ))
    })?;
    if section == "dff" || section == "render" {
        return Err(EvalError::Spec(format!(
            "--vary {name}: unknown key (known: {}, render.spp)",
            SOLVER_KEYS.join(", ")
        )));
    }
    // A camera key: it must exist in the serialised configuration (every field is there,
    // unset optional ones as null).
    let v = serde_json::to_value(CameraConfig::default()).expect("the config serialises");
    let sec = v.get(section).and_then(Value::as_object).ok_or_else(|| {
        EvalError::Spec(format!(
            "--vary {name}: unknown config section '{section}' (sections: lens, transient, capture, sensor, psf, light, calibration)"
        ))
    })?;
    if !sec.contains_key(key) {
        return Err(EvalError::Spec(format!(
            "--vary {name}: unknown key '{key}' in [{section}] (keys: {})",
            sec.keys().cloned().collect::<Vec<_>>().join(", ")
        )));
    }
    Ok(name.to_string())
}

/// A value as written on the command line → JSON: true/false, a number, a JSON array or
/// object, otherwise a string.
fn parse_value(text: &str) -> Value {
    let t = text.trim();
    match t {
        "true" => return Value::Bool(true),
        "false" => return Value::Bool(false),
        _ => {}
    }
    if let Ok(i) = t.parse::<i64>() {
        return Value::from(i);
    }
    if let Ok(f) = t.parse::<f64>()
        && f.is_finite()
    {
        return Value::from(f);
    }
    if (t.starts_with('[') || t.starts_with('{'))
        && let Ok(v) = serde_json::from_str(t)
    {
        return v;
    }
    Value::String(t.to_string())
}

fn bad(key: &str, value: &str, msg: impl std::fmt::Display) -> EvalError {
    EvalError::Spec(format!("{key}={value}: {msg}"))
}

/// `cfg` with the camera key `key` (canonical, `section.key`) set to `value`, through serde.
pub fn set_camera_key(cfg: &CameraConfig, key: &str, value: &str) -> Result<CameraConfig> {
    let (section, leaf) = key
        .split_once('.')
        .ok_or_else(|| bad(key, value, "not a section.key path"))?;
    let mut v = serde_json::to_value(cfg).map_err(|e| bad(key, value, e))?;
    let slot = v
        .get_mut(section)
        .and_then(|s| s.get_mut(leaf))
        .ok_or_else(|| bad(key, value, "unknown key"))?;
    *slot = parse_value(value);
    serde_json::from_value(v).map_err(|e| bad(key, value, e.to_string().replace('\n', " ")))
}

/// `cfg` with its sensor read out binned `b × b` ([`lcdepth_optics::config::SensorConfig::binned`],
/// the rule `lcdepth reproduce` uses too).
pub fn bin_sensor(cfg: &CameraConfig, b: usize) -> Result<CameraConfig> {
    let mut c = cfg.clone();
    c.sensor = cfg
        .sensor
        .binned(b)
        .map_err(|e| EvalError::Spec(e.to_string()))?;
    Ok(c)
}

fn parse_usize(key: &str, value: &str) -> Result<usize> {
    value
        .trim()
        .parse()
        .map_err(|_| bad(key, value, "expected a whole number"))
}

fn parse_f64(key: &str, value: &str) -> Result<f64> {
    value
        .trim()
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| bad(key, value, "expected a finite number"))
}

fn parse_bool(key: &str, value: &str) -> Result<bool> {
    match value.trim() {
        "true" | "on" | "1" => Ok(true),
        "false" | "off" | "0" => Ok(false),
        _ => Err(bad(key, value, "expected true or false")),
    }
}

/// Order in which keys are applied: the pipeline before its parts, the binning before other
/// sensor keys (so `width_px` after binning means the binned sensor), the rest as given.
fn precedence(key: &str) -> u8 {
    match key {
        "dff.pipeline" => 0,
        "sensor.binning" => 1,
        "dff.measure" => 2,
        _ => 3,
    }
}

/// Applies the (canonical key, value) pairs of one design to `base`.
pub fn apply(base: &DesignSettings, pairs: &[(String, String)]) -> Result<DesignSettings> {
    let mut order: Vec<&(String, String)> = pairs.iter().collect();
    order.sort_by_key(|(k, _)| precedence(k));
    let mut d = base.clone();
    for (key, value) in order {
        let v = value.as_str();
        match key.as_str() {
            "render.spp" => {
                d.spp = value
                    .trim()
                    .parse()
                    .ok()
                    .filter(|&n: &u32| n > 0)
                    .ok_or_else(|| bad(key, v, "expected a whole number ≥ 1"))?;
            }
            "sensor.binning" => d.camera = bin_sensor(&d.camera, parse_usize(key, v)?)?,
            "dff.pipeline" => {
                d.dff = lcdepth_dff::Pipeline::by_name(v.trim())
                    .ok_or_else(|| bad(key, v, "expected paper or refined"))?
                    .params();
            }
            "dff.measure" => {
                d.dff.measure = FocusMeasure::by_name(v.trim()).ok_or_else(|| {
                    bad(
                        key,
                        v,
                        "unknown focus measure (mlap, rdf, teng, glva, glvn, lapv)",
                    )
                })?
            }
            "dff.window_radius" => {
                let r = parse_usize(key, v)?;
                match &mut d.dff.measure {
                    FocusMeasure::Mlap { window_radius, .. }
                    | FocusMeasure::Rdf { window_radius }
                    | FocusMeasure::Teng { window_radius }
                    | FocusMeasure::Glva { window_radius }
                    | FocusMeasure::Glvn { window_radius, .. }
                    | FocusMeasure::Lapv { window_radius } => *window_radius = r,
                }
            }
            "dff.gf_radius" | "dff.gf_eps" | "dff.gf_subsample" => {
                let gf =
                    d.dff.aggregation.as_mut().ok_or_else(|| {
                        bad(key, v, "the pipeline has no guided-filter aggregation")
                    })?;
                match key.as_str() {
                    "dff.gf_radius" => gf.radius = parse_usize(key, v)?,
                    "dff.gf_eps" => {
                        gf.eps = parse_f64(key, v)?;
                        if gf.eps <= 0.0 {
                            return Err(bad(key, v, "must be positive"));
                        }
                    }
                    _ => {
                        gf.subsample = parse_usize(key, v)?;
                        if gf.subsample == 0 {
                            return Err(bad(key, v, "must be ≥ 1"));
                        }
                    }
                }
            }
            "dff.gf_inner" => {
                if d.dff.aggregation.is_none() {
                    return Err(bad(key, v, "the pipeline has no guided-filter aggregation"));
                }
                d.dff.inner_windows =
                    lcdepth_dff::InnerWindow::parse_list(v.trim()).map_err(|m| bad(key, v, m))?;
            }
            "dff.median" => d.dff.set_median(
                lcdepth_dff::MedianParams::parse(v.trim()).map_err(|m| bad(key, v, m))?,
            ),
            "dff.median_guard" => d
                .dff
                .set_median_guard(
                    lcdepth_dff::NearSideGuard::parse(v.trim()).map_err(|m| bad(key, v, m))?,
                )
                .map_err(|m| bad(key, v, m))?,
            "dff.subframe" => d.dff.subframe = parse_bool(key, v)?,
            "dff.refine" => {
                d.dff.refine = if parse_bool(key, v)? {
                    Some(d.dff.refine.unwrap_or_default())
                } else {
                    None
                }
            }
            camera_key => d.camera = set_camera_key(&d.camera, camera_key, v)?,
        }
    }
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> DesignSettings {
        DesignSettings {
            camera: CameraConfig::default(),
            dff: DffParams::paper(),
            spp: 4,
        }
    }

    #[test]
    fn the_focus_mode_is_a_sweep_key() {
        use lcdepth_optics::FocusMode;
        assert_eq!(canonical("focus_mode").unwrap(), "capture.focus_mode");
        for mode in FocusMode::ALL {
            let d = apply(
                &base(),
                &[("capture.focus_mode".into(), mode.name().into())],
            )
            .unwrap();
            assert_eq!(d.camera.capture.focus_mode, mode);
        }
        let e = apply(
            &base(),
            &[("capture.focus_mode".into(), "voice_coil".into())],
        )
        .unwrap_err();
        assert!(e.to_string().contains("capture.focus_mode"), "{e}");
    }

    #[test]
    fn aliases_and_dotted_keys_set_the_config() {
        assert_eq!(canonical("aperture_mm").unwrap(), "lens.aperture_mm");
        assert_eq!(canonical("frames").unwrap(), "capture.frame_count");
        assert_eq!(canonical("median").unwrap(), "dff.median");
        assert_eq!(canonical("gf_inner").unwrap(), "dff.gf_inner");
        assert_eq!(
            canonical("sensor.read_noise_e").unwrap(),
            "sensor.read_noise_e"
        );
        let d = apply(
            &base(),
            &[
                ("lens.aperture_mm".into(), "3".into()),
                ("capture.frame_count".into(), "20".into()),
                ("transient.duration_s".into(), "1.7".into()),
                ("transient.model".into(), "logistic".into()),
                ("dff.measure".into(), "rdf".into()),
                ("dff.gf_radius".into(), "5".into()),
                ("dff.gf_inner".into(), "2:0.4,6:0.1".into()),
                ("dff.median".into(), "3:12".into()),
                ("dff.median_guard".into(), "5:2:0.25".into()),
                ("render.spp".into(), "2".into()),
            ],
        )
        .unwrap();
        assert_eq!(
            d.dff.inner_windows,
            [
                lcdepth_dff::InnerWindow {
                    radius: 2,
                    weight: 0.4
                },
                lcdepth_dff::InnerWindow {
                    radius: 6,
                    weight: 0.1
                }
            ]
        );
        assert_eq!(
            d.dff.median,
            Some(lcdepth_dff::MedianParams {
                radius: 3,
                sigma_dn: 12.0,
                iterations: 1,
                near_side: Some(lcdepth_dff::NearSideGuard {
                    radius: 5,
                    jump: 2.0,
                    weight: 0.25
                })
            })
        );
        assert_eq!(d.camera.lens.aperture_mm, 3.0);
        assert_eq!(d.camera.capture.frame_count, 20);
        assert_eq!(d.camera.transient.duration_s, Some(1.7));
        assert_eq!(
            d.camera.transient.model,
            lcdepth_optics::config::TransientModel::Logistic
        );
        assert_eq!(d.dff.measure.name(), "rdf");
        assert_eq!(d.dff.aggregation.unwrap().radius, 5);
        assert_eq!(d.spp, 2);
        // Everything else is the base.
        let mut want = CameraConfig::default();
        want.lens.aperture_mm = 3.0;
        want.capture.frame_count = 20;
        want.transient.duration_s = Some(1.7);
        want.transient.model = lcdepth_optics::config::TransientModel::Logistic;
        assert_eq!(d.camera, want);
    }

    #[test]
    fn unknown_keys_and_bad_values_are_one_line_errors_naming_the_key() {
        for (k, needle) in [
            ("lens.aperture_mmm", "aperture_mmm"),
            ("lenz.aperture_mm", "lenz"),
            ("aperture", "aperture"),
            ("dff.radius", "dff.radius"),
        ] {
            let e = canonical(k).unwrap_err().to_string();
            assert!(e.contains(needle) && !e.contains('\n'), "{e}");
        }
        for (k, v) in [
            ("capture.frame_count", "2.5"),
            ("lens.aperture_mm", "wide"),
            ("transient.model", "cubic"),
            ("dff.measure", "sobel"),
            ("dff.gf_inner", "0:0.3"),
            ("dff.gf_inner", "5:0.6,10:0.6"),
            ("dff.median", "4"),
            ("dff.median_guard", "8:4"),
            ("sensor.binning", "7"),
        ] {
            let e = apply(&base(), &[(k.into(), v.into())])
                .unwrap_err()
                .to_string();
            assert!(e.starts_with(k) && !e.contains('\n'), "{e}");
        }
    }

    #[test]
    fn binning_keeps_the_view() {
        let d = apply(&base(), &[("sensor.binning".into(), "4".into())]).unwrap();
        let s = &d.camera.sensor;
        assert_eq!((s.width_px, s.height_px), (160, 120));
        assert!((s.width_px as f64 * s.pixel_pitch_um - 640.0 * 2.2).abs() < 1e-9);
        assert_eq!(s.full_well_e, 16.0 * 6000.0);
    }
}
