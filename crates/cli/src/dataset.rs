//! `lcdepth dataset`: random scenes rendered into focal stacks with ground truth, NPY copies and
//! a manifest of every file's size and SHA-256 (docs/datasets.md). `--shard I/N` makes only the
//! scenes with index ≡ I (mod N), byte for byte as an unsharded run; `--merge` joins the shard
//! manifests; `--verify` checks every file against the manifest.

use crate::progress::Progress;
use anyhow::{Context, Result, bail};
use lcdepth_eval::dataset::{DatasetEvent, DatasetSpec, Manifest, Shard, generate, merge_shards};
use std::path::PathBuf;

/// Default samples per pixel of dataset renders.
pub const DEFAULT_SPP: u32 = 16;

/// Arguments of `lcdepth dataset`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Dataset folder (scenes/, manifest.json); existing complete scenes with the same record
    /// are kept, so an interrupted run resumes.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Number of scenes of the whole dataset.
    #[arg(long, value_name = "N", required_unless_present_any = ["merge", "verify"])]
    pub count: Option<usize>,
    /// Dataset seed: scene i depends only on (seed, i).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Frames per stack (overrides capture.frame_count of the config).
    #[arg(long, value_name = "K")]
    pub frames: Option<usize>,
    /// Make only shard I of N (0 ≤ I < N): the scenes with index ≡ I (mod N); writes
    /// manifest-shard-I-of-N.json.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Camera configuration (TOML); default: the paper's camera.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Samples per pixel.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_SPP)]
    pub spp: u32,
    /// Folder of glTF models (.gltf/.glb, searched recursively) to place in the scenes.
    #[arg(long, value_name = "DIR")]
    pub models: Option<PathBuf>,
    /// Folder of textures (.png/.jpg) for the planes; default: procedural print textures.
    #[arg(long, value_name = "DIR")]
    pub textures: Option<PathBuf>,
    /// Side of the procedural textures (texels).
    #[arg(long, value_name = "PX", default_value_t = 256)]
    pub texture_px: usize,
    /// Most foreground objects (cards, models) per scene.
    #[arg(long, value_name = "N", default_value_t = 3)]
    pub max_objects: usize,
    /// Worker threads (default: all cores); the output does not depend on it.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Join the shard manifests of --out into manifest.json and check that every scene is there.
    #[arg(long, conflicts_with_all = ["count", "shard", "verify"])]
    pub merge: bool,
    /// Check every file of --out against its manifest.json (sizes and SHA-256).
    #[arg(long, conflicts_with_all = ["count", "shard"])]
    pub verify: bool,
}

/// Runs `lcdepth dataset`.
pub fn run(a: Args) -> Result<()> {
    if a.merge {
        let p = merge_shards(&a.out)?;
        let m = Manifest::from_file(&p)?;
        let n = m.verify(&a.out)?;
        println!(
            "merged {} scenes into {} ({n} files verified)",
            m.scenes.len(),
            p.display()
        );
        return Ok(());
    }
    if a.verify {
        let p = a.out.join("manifest.json");
        let m = Manifest::from_file(&p)?;
        let n = m.verify(&a.out)?;
        println!(
            "{}: {} scenes, {n} files match",
            p.display(),
            m.scenes.len()
        );
        return Ok(());
    }
    let count = a.count.context("--count is required")?;
    let shard = a.shard.as_deref().map(Shard::parse).transpose()?;
    let (mut camera, config_dir) = lcdepth_render::io::load_camera_config(a.config.as_deref())?;
    if let Some(k) = a.frames {
        if k < 2 {
            bail!("--frames {k}: a stack needs at least 2 frames");
        }
        camera.capture.frame_count = k;
    }
    let spec = DatasetSpec {
        count,
        seed: a.seed,
        camera,
        config_dir,
        spp: a.spp,
        models_dir: a.models.clone(),
        textures_dir: a.textures.clone(),
        texture_px: a.texture_px,
        max_objects: a.max_objects,
    };
    let pool = crate::pool::thread_pool(a.threads)?;
    let mine = (0..count)
        .filter(|&i| shard.is_none_or(|s| s.contains(i)))
        .count();
    let mut bar = Progress::new("scenes", mine as u64);
    let mut kept = 0usize;
    let mut current = None;
    let path = pool.install(|| {
        generate(&spec, shard, &a.out, &mut |ev| match ev {
            DatasetEvent::Scene { index, done, .. } => {
                if done > 0
                    && let Some(i) = current
                {
                    bar.inc(&format!("scene {i}"));
                }
                current = Some(index);
            }
            DatasetEvent::Kept { .. } => kept += 1,
            DatasetEvent::Render(_) => {}
        })
    })?;
    if let Some(i) = current {
        bar.inc(&format!("scene {i}"));
    }
    bar.finish();
    println!(
        "{} scenes ({} kept from an earlier run) → {}",
        mine,
        kept,
        path.display()
    );
    Ok(())
}
