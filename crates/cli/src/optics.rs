//! `lcdepth optics`: the lens system at a glance.

use anyhow::Result;
use std::path::PathBuf;

/// Arguments of `lcdepth optics`.
#[derive(clap::Args)]
pub struct Args {
    /// Camera configuration (TOML); defaults to the paper's camera.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// Write plots (PNG and SVG) into this folder.
    #[arg(long)]
    plot: Option<PathBuf>,
}

/// Runs the subcommand.
pub fn run(_args: Args) -> Result<()> {
    Ok(())
}
