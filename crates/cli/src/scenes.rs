//! `lcdepth scenes`: write the two evaluation scenes (card, wallpaper) with their textures and
//! evaluation regions, and print their geometry.

use anyhow::Context;
use std::path::PathBuf;

/// Arguments of `lcdepth scenes`.
#[derive(clap::Args)]
pub struct Args {
    /// Folder to write into (created if missing; existing scene files are replaced).
    #[arg(long, default_value = "scenes")]
    out: PathBuf,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    // Everything is generated in memory first, then each file is written atomically.
    let files = lcdepth_eval::scenes::all_scene_files().context("generating the scenes")?;
    let written = files.write_to(&a.out)?;
    for p in &written {
        println!("wrote {}", p.display());
    }
    println!();
    print!("{}", lcdepth_eval::scenes::describe_markdown());
    Ok(())
}
