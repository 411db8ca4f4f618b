//! The worker-thread pool every subcommand runs its parallel work in.

use anyhow::{Context, Result, bail};

/// A rayon pool of `threads` workers (`None`: one per core). Results never depend on the
/// count; `--threads 0` is an error rather than rayon's "pick for me".
pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 {
            bail!("--threads 0: must be ≥ 1");
        }
        builder = builder.num_threads(n);
    }
    builder.build().context("cannot start the worker threads")
}
