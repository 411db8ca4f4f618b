//! A benchmark dataset's `manifest.json` (or `manifest-shard-I-of-N.json`) and each scene's
//! `scene.json` (docs/datasets.md), with every file's size and SHA-256.
//!
//! The camera configuration (`C`) and the scene objects (`O`) belong to other crates; the
//! dataset generator fills them with its own types, in place.

use crate::error::{FormatError, IoError};
use crate::stack::Software;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::Path;

/// `format` of the manifest.
pub const MANIFEST_FORMAT: &str = "lcdepth-dataset";
/// `version` of the manifest layout.
pub const MANIFEST_VERSION: u32 = 1;

/// A share of a dataset: the scenes whose index `i` has `i mod count == index`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This shard, 0-based (`SLURM_ARRAY_TASK_ID`, `JOB_COMPLETION_INDEX`).
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// Parses `I/N` (0 ≤ I < N), as given to `--shard`.
    pub fn parse(text: &str) -> Result<Self, FormatError> {
        let bad = |m: &str| FormatError::new(format!("--shard '{text}': {m}"));
        let (i, n) = text
            .split_once('/')
            .ok_or_else(|| bad("expected I/N, e.g. 0/4"))?;
        let index: usize = i
            .trim()
            .parse()
            .map_err(|_| bad("I is not a whole number"))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| bad("N is not a whole number"))?;
        if count == 0 || index >= count {
            return Err(bad("need 0 ≤ I < N (shards are numbered from 0)"));
        }
        Ok(Self { index, count })
    }

    /// Whether scene `i` belongs to this shard.
    pub fn contains(&self, i: usize) -> bool {
        i % self.count == self.index
    }

    /// `manifest-shard-I-of-N.json`.
    pub fn manifest_name(&self) -> String {
        format!("manifest-shard-{}-of-{}.json", self.index, self.count)
    }
}

/// One file of a dataset.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileRecord {
    /// Path relative to the dataset folder (in the manifest) or to the scene folder (in
    /// `scene.json`), `/`-separated.
    pub path: String,
    /// Size (bytes).
    pub bytes: u64,
    /// SHA-256 of the contents (lower-case hex).
    pub sha256: String,
}

impl FileRecord {
    /// Reads the file at `path` and records it under the name `rel`.
    pub fn of_file(path: &Path, rel: &str) -> Result<Self, IoError> {
        let bytes = crate::fs::read_bytes(path)?;
        Ok(Self {
            path: rel.to_string(),
            bytes: bytes.len() as u64,
            sha256: sha256_hex(&bytes),
        })
    }
}

/// SHA-256 of bytes, lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    let d = Sha256::digest(bytes);
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// An asset the generator used (a texture or a model file).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct AssetRecord {
    /// Path relative to its folder.
    pub name: String,
    /// SHA-256 of the file.
    pub sha256: String,
}

/// `scene.json` of a scene folder, and the scene's entry of the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneRecord<C, O> {
    /// Index in the dataset.
    pub index: usize,
    /// Seed of the scene's recipe and of its render.
    pub seed: u64,
    /// Folder relative to the dataset folder.
    pub dir: String,
    /// The camera configuration it was rendered with.
    pub camera_config: C,
    /// Samples per pixel.
    pub spp: u32,
    /// Nearest and farthest depth of the objects (m).
    pub depth_range_m: [f64; 2],
    /// The objects: background plane first.
    pub objects: Vec<O>,
    /// Its files: relative to the scene folder in `scene.json` (which is not listed there),
    /// relative to the dataset folder in the manifest (including `scene.json`).
    pub files: Vec<FileRecord>,
}

impl<C: Serialize, O: Serialize> SceneRecord<C, O> {
    /// Pretty JSON ending in a newline (the text of `scene.json`).
    pub fn to_json_string(&self) -> Result<String, FormatError> {
        crate::json::to_json_pretty_line(self)
    }
}

/// How the scenes were drawn.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct GeneratorRecord {
    /// Side of procedural textures (texels).
    pub texture_px: usize,
    /// Most foreground objects per scene.
    pub max_objects: usize,
    /// Textures of the texture folder (empty: procedural textures).
    pub textures: Vec<AssetRecord>,
    /// Models of the model folder.
    pub models: Vec<AssetRecord>,
}

/// `manifest.json` (or `manifest-shard-I-of-N.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetManifest<C, O> {
    /// [`MANIFEST_FORMAT`].
    pub format: String,
    /// [`MANIFEST_VERSION`].
    pub version: u32,
    /// Who wrote it.
    pub software: Software,
    /// Dataset seed.
    pub seed: u64,
    /// Scenes in the whole dataset.
    pub count: usize,
    /// The shard this manifest covers; `null` for the whole dataset.
    pub shard: Option<Shard>,
    /// Samples per pixel.
    pub spp: u32,
    /// The camera configuration of every scene.
    pub camera_config: C,
    /// The generator's settings and assets.
    pub generator: GeneratorRecord,
    /// The scenes of this manifest, by index.
    pub scenes: Vec<SceneRecord<C, O>>,
}

impl<C: Serialize, O: Serialize> DatasetManifest<C, O> {
    /// Pretty JSON ending in a newline.
    pub fn to_json_string(&self) -> Result<String, FormatError> {
        crate::json::to_json_pretty_line(self)
    }
}

impl<C: DeserializeOwned, O: DeserializeOwned> DatasetManifest<C, O> {
    /// Reads a manifest file, refusing other formats and versions.
    pub fn from_file(path: &Path) -> Result<Self, IoError> {
        let m: Self = crate::json::read_json(path)?;
        if m.format != MANIFEST_FORMAT || m.version != MANIFEST_VERSION {
            return Err(IoError::new(
                path,
                format!(
                    "not a {MANIFEST_FORMAT} manifest of version {MANIFEST_VERSION} (format '{}', version {})",
                    m.format, m.version
                ),
            ));
        }
        Ok(m)
    }
}

impl<C, O> DatasetManifest<C, O> {
    /// Checks every listed file's size and SHA-256 below the dataset folder `dir`; returns the
    /// number of files checked.
    pub fn verify(&self, dir: &Path) -> Result<usize, IoError> {
        let mut n = 0;
        for s in &self.scenes {
            for f in &s.files {
                let p = dir.join(&f.path);
                let got = FileRecord::of_file(&p, &f.path)?;
                if got != *f {
                    return Err(IoError::new(
                        &p,
                        format!(
                            "differs from the manifest ({} bytes, sha256 {}; expected {} bytes, {})",
                            got.bytes, got.sha256, f.bytes, f.sha256
                        ),
                    ));
                }
                n += 1;
            }
        }
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn shards_parse_and_name_their_manifest() {
        let s = Shard::parse(" 1 / 4").unwrap();
        assert!(s.contains(5) && !s.contains(4));
        assert_eq!(s.manifest_name(), "manifest-shard-1-of-4.json");
        for bad in ["4/4", "1", "a/2", "0/0"] {
            assert!(Shard::parse(bad).unwrap_err().0.starts_with("--shard '"));
        }
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn manifests_check_format_and_files() {
        let dir = std::env::temp_dir().join(format!("lcdepth-io-ds-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("s")).unwrap();
        std::fs::write(dir.join("s/a"), b"abc").unwrap();
        let m = DatasetManifest::<u8, u8> {
            format: MANIFEST_FORMAT.into(),
            version: MANIFEST_VERSION,
            software: Software::lcdepth("0.1.0"),
            seed: 1,
            count: 1,
            shard: None,
            spp: 2,
            camera_config: 7,
            generator: GeneratorRecord {
                texture_px: 32,
                max_objects: 1,
                textures: vec![],
                models: vec![],
            },
            scenes: vec![SceneRecord {
                index: 0,
                seed: 5,
                dir: "s".into(),
                camera_config: 7,
                spp: 2,
                depth_range_m: [0.1, 0.2],
                objects: vec![1, 2],
                files: vec![FileRecord::of_file(&dir.join("s/a"), "s/a").unwrap()],
            }],
        };
        let p = dir.join("manifest.json");
        std::fs::write(&p, m.to_json_string().unwrap()).unwrap();
        let back = DatasetManifest::<u8, u8>::from_file(&p).unwrap();
        assert_eq!(back, m);
        assert_eq!(back.verify(&dir).unwrap(), 1);
        std::fs::write(dir.join("s/a"), b"abd").unwrap();
        assert!(back.verify(&dir).unwrap_err().message.contains("differs"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
