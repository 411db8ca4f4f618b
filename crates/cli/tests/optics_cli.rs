//! `lcdepth optics` end to end: JSON output against the optics crate, and bad configs.

#![allow(clippy::unwrap_used)]

use std::path::PathBuf;
use std::process::Command;

fn lcdepth() -> Command {
    Command::new(env!("CARGO_BIN_EXE_lcdepth"))
}

fn temp_dir(name: &str) -> PathBuf {
    lcdepth_tests::scratch_dir(&format!("optics-cli-{name}"))
}

#[test]
fn json_matches_the_optics_crate() {
    let out = lcdepth().args(["optics", "--json"]).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let sys = lcdepth_optics::LensSystem::paper();
    let v_m = v["image_distance_m"].as_f64().unwrap();
    assert!((v_m - sys.image_distance.0).abs() < 1e-15);
    let states = v["states"].as_array().unwrap();
    assert_eq!(states.len(), 3);
    for s in states {
        let p = lcdepth_optics::Diopters(s["p_lc_dpt"].as_f64().unwrap());
        let exact = s["focus_exact_m"].as_f64().unwrap();
        let paper = s["focus_paper_m"].as_f64().unwrap();
        assert!((exact - sys.focus_distance(p).unwrap().0).abs() < 1e-15);
        assert!((paper - sys.paper_focus_distance(p).unwrap().0).abs() < 1e-15);
        assert!(s["dof_m"].as_f64().unwrap() > 0.0);
        assert!((s["f_number"].as_f64().unwrap() - sys.paper_f_number(p)).abs() < 1e-12);
    }
    let airy = v["airy_diameter_m"].as_f64().unwrap();
    assert!((airy * 1e6 - 19.79).abs() < 0.01, "{airy}");
}

fn run_bad(config: &str) -> (i32, String) {
    let dir = temp_dir(&format!(
        "{:x}",
        config.len() * 31 + config.bytes().map(usize::from).sum::<usize>()
    ));
    let path = dir.join("lens.toml");
    std::fs::write(&path, config).unwrap();
    let out = lcdepth()
        .args(["optics", "--config"])
        .arg(&path)
        .output()
        .unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn bad_configs_exit_2_with_one_line_naming_the_key() {
    for (cfg, key) in [
        ("[lens]\naperture_mm = -2.0\n", "lens.aperture_mm"),
        ("[lens]\napperture_mm = 2.0\n", "apperture_mm"),
        (
            "[transient]\np_from_dpt = 5.6\np_to_dpt = -30.0\n",
            "transient.p_to_dpt",
        ),
        (
            "[transient]\nfocus_from_m = 0.001\nfocus_to_m = 0.3\n",
            "transient.focus_from_m",
        ),
        (
            "[lens]\nbase_focus_distance_m = 0.01\n",
            "lens.base_focus_distance_m",
        ),
        ("[capture]\nexposure_ms = 500\n", "capture.exposure_ms"),
        ("this is = = not toml\n", "lens.toml"),
    ] {
        let (code, err) = run_bad(cfg);
        assert_eq!(code, 2, "{cfg:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{cfg:?}: {err}");
        assert!(err.contains(key), "{cfg:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn plots_are_written() {
    let dir = temp_dir("plots");
    let out = lcdepth()
        .args(["optics", "--plot"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for stem in [
        "lc_power_vs_time",
        "focus_vs_time",
        "focus_vs_power",
        "dof_vs_power",
    ] {
        for ext in ["png", "svg"] {
            let p = dir.join(format!("{stem}.{ext}"));
            assert!(
                std::fs::metadata(&p)
                    .map(|m| m.len() > 1000)
                    .unwrap_or(false),
                "{}",
                p.display()
            );
        }
    }
    let img = lcdepth_io::raster::read_image_header(&dir.join("focus_vs_power.png")).unwrap();
    assert_eq!((img.width, img.height), (900, 560));
    std::fs::remove_dir_all(&dir).unwrap();
}
