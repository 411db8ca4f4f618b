//! `lcdepth render` end to end: a small stack, progress lines, and bad input → exit code 2,
//! one line naming the file and element, no output folder.

#![allow(clippy::unwrap_used)]

use lcdepth_render::TextureFilter;
use lcdepth_render::gltf_build::{Card, CardMaterial, SceneBuilder};
use lcdepth_render::stack::StackManifest;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp_dir(tag: &str) -> PathBuf {
    lcdepth_tests::scratch_dir(&format!("cli-render-{tag}"))
}

fn lcdepth(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_lcdepth"))
        .args(args)
        .output()
        .unwrap()
}

/// `lcdepth render SCENE --out OUT` with `extra` arguments.
fn render(scene: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "render",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    lcdepth(&args)
}

fn scene(dir: &Path) -> PathBuf {
    let b = SceneBuilder {
        cards: vec![Card {
            name: "card".into(),
            x: [-0.01, 0.01],
            y: [-0.01, 0.01],
            z: -0.15,
            material: CardMaterial::diffuse([1.0; 3]),
        }],
        ..Default::default()
    };
    let p = dir.join("card.gltf");
    std::fs::write(&p, b.to_gltf_string()).unwrap();
    p
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn renders_a_small_stack() {
    let dir = tmp_dir("ok");
    let s = scene(&dir);
    let out = dir.join("stack");
    let o = render(
        &s,
        &out,
        &[
            "--frames",
            "3",
            "--width",
            "32",
            "--height",
            "24",
            "--spp",
            "2",
            "--seed",
            "5",
            "--threads",
            "2",
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    // Not a terminal: plain progress lines ending with the last step.
    assert!(err.contains("frames: 4/4"), "{err}");
    let m = StackManifest::read(&out).unwrap();
    assert_eq!((m.width, m.height, m.seed), (32, 24, 5));
    assert_eq!(m.physics.render.spp, 2);
    assert_eq!(m.physics.render.texture_filter, TextureFilter::Footprint);
    assert_eq!(m.frames.len(), 3);
    assert_eq!(m.physics.camera_config.sensor.pixel_pitch_um, 2.2);
    // A white diffuse card under the default ambient (1.0, no lights) is at 80 % of full scale.
    let aif = lcdepth_io::raster::read_image(&out.join("aif.png"))
        .unwrap()
        .to_rgb8();
    let i = (12 * aif.width + 16) * 3;
    assert_eq!(aif.data[i..i + 3], [204, 204, 204]);
    assert_eq!(
        entries(&out),
        ["aif.png", "depth.exr", "frames", "stack.json"]
    );
    assert_eq!(entries(&dir), ["card.gltf", "stack"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn texture_filter_option_is_recorded() {
    let dir = tmp_dir("filter");
    let s = scene(&dir);
    let out = dir.join("stack");
    let o = render(
        &s,
        &out,
        &[
            "--frames",
            "1",
            "--width",
            "8",
            "--height",
            "6",
            "--spp",
            "1",
            "--texture-filter",
            "point",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m = StackManifest::read(&out).unwrap();
    assert_eq!(m.physics.render.texture_filter, TextureFilter::Point);
    // An unknown value is a usage error (clap: exit 2) that names the accepted ones.
    let bad = render(&s, &dir.join("bad"), &["--texture-filter", "mipmap"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("footprint"));
    assert!(!dir.join("bad").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Runs a render that must fail: exit code 2, one line naming `needles`, nothing left behind.
fn expect_failure(dir: &Path, scene: &Path, extra: &[&str], needles: &[&str]) {
    let out = dir.join("out");
    let before = entries(dir);
    let mut args = vec![
        "render",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--frames",
        "2",
        "--width",
        "16",
        "--height",
        "12",
        "--spp",
        "1",
    ];
    args.extend_from_slice(extra);
    let o = lcdepth(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(err.starts_with("error: "), "{err}");
    for n in needles {
        assert!(err.contains(n), "{err:?} does not contain {n:?}");
    }
    assert!(!out.exists(), "output folder left behind");
    assert_eq!(entries(dir), before, "files left behind");
}

#[test]
fn bad_input_exits_2_without_output() {
    let dir = tmp_dir("bad");
    let good = scene(&dir);
    let text = std::fs::read_to_string(&good).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let write = |name: &str, v: &serde_json::Value| {
        let p = dir.join(name);
        std::fs::write(&p, serde_json::to_string(v).unwrap()).unwrap();
        p
    };
    // Missing external buffer.
    v["buffers"][0]["uri"] = serde_json::json!("gone.bin");
    let p = write("missing.gltf", &v);
    expect_failure(&dir, &p, &[], &["missing.gltf", "buffer 0 'gone.bin'"]);
    // A buffer outside the scene folder.
    v["buffers"][0]["uri"] = serde_json::json!("../x.bin");
    let p = write("escape.gltf", &v);
    expect_failure(
        &dir,
        &p,
        &[],
        &["escape.gltf", "buffer 0 '../x.bin'", "scene's folder"],
    );
    v["buffers"][0]["uri"] = serde_json::json!("/etc/hostname");
    let p = write("absolute.gltf", &v);
    expect_failure(&dir, &p, &[], &["absolute.gltf", "absolute path"]);
    // LINES.
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["meshes"][0]["primitives"][0]["mode"] = serde_json::json!(1);
    let p = write("lines.gltf", &v);
    expect_failure(
        &dir,
        &p,
        &[],
        &[
            "lines.gltf",
            "mesh 0 'card' primitive 0",
            "LINES not supported",
        ],
    );
    // An index beyond the vertices (only 3 of the card's 4 vertices declared).
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for a in 0..3 {
        v["accessors"][a]["count"] = serde_json::json!(3);
    }
    let p = write("index.gltf", &v);
    expect_failure(
        &dir,
        &p,
        &[],
        &["index.gltf", "mesh 0 'card' primitive 0", "only 3 vertices"],
    );
    // An image that does not decode.
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["images"] = serde_json::json!([{"uri": "data:image/png;base64,iVBORw0KGgoAAAA"}]);
    v["textures"] = serde_json::json!([{"source": 0}]);
    v["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = serde_json::json!({"index": 0});
    let p = write("image.gltf", &v);
    expect_failure(&dir, &p, &[], &["image.gltf", "image 0", "cannot decode"]);
    // Not a scene at all, and a missing scene file.
    let p = dir.join("junk.glb");
    std::fs::write(&p, b"glTF\x02\x00\x00\x00junk").unwrap();
    expect_failure(&dir, &p, &[], &["junk.glb"]);
    expect_failure(
        &dir,
        &dir.join("nope.gltf"),
        &[],
        &["nope.gltf", "cannot read"],
    );
    // Bad options and config.
    expect_failure(
        &dir,
        &good,
        &["--camera", "cam"],
        &["camera_node", "no camera node"],
    );
    let cfg = dir.join("lens.toml");
    std::fs::write(&cfg, "[lens]\naperture_mm = -1\n").unwrap();
    expect_failure(
        &dir,
        &good,
        &["--config", cfg.to_str().unwrap()],
        &["lens.aperture_mm"],
    );
    expect_failure(&dir, &good, &["--ambient", "1,2"], &["--ambient"]);
    std::fs::remove_dir_all(&dir).unwrap();
}
