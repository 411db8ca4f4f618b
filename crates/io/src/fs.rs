//! Atomic output: single files written via a temporary sibling and a rename, and whole
//! folders written under a temporary name ([`StagingDir`]).

use crate::error::IoError;
use std::path::{Path, PathBuf};

/// A folder written under a temporary name and renamed into place by [`StagingDir::commit`].
/// Dropped without committing, it is removed: an interrupted or failed write never leaves a
/// folder that looks complete.
#[derive(Debug)]
pub struct StagingDir {
    tmp: PathBuf,
    target: PathBuf,
    committed: bool,
}

impl StagingDir {
    /// Creates `<parent>/.<name>.partial-<pid>` for the final folder `target`.
    pub fn new(target: &Path) -> Result<Self, IoError> {
        let name = target
            .file_name()
            .ok_or_else(|| IoError::new(target, "output path has no folder name"))?
            .to_string_lossy()
            .into_owned();
        let parent = target
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        std::fs::create_dir_all(parent).map_err(|e| IoError::new(parent, e))?;
        let tmp = parent.join(format!(".{name}.partial-{}", std::process::id()));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(|e| IoError::new(&tmp, e))?;
        }
        std::fs::create_dir_all(&tmp).map_err(|e| IoError::new(&tmp, e))?;
        Ok(Self {
            tmp,
            target: target.to_owned(),
            committed: false,
        })
    }

    /// The temporary folder to write into.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// Moves the finished folder to its final name, replacing an older one.
    pub fn commit(mut self) -> Result<PathBuf, IoError> {
        if self.target.exists() {
            let old = self.tmp.with_extension("old");
            std::fs::rename(&self.target, &old).map_err(|e| IoError::new(&self.target, e))?;
            std::fs::rename(&self.tmp, &self.target).map_err(|e| IoError::new(&self.target, e))?;
            let _ = std::fs::remove_dir_all(&old);
        } else {
            std::fs::rename(&self.tmp, &self.target).map_err(|e| IoError::new(&self.target, e))?;
        }
        self.committed = true;
        Ok(self.target.clone())
    }
}

impl Drop for StagingDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}

/// Writes `bytes` to `path` via a temporary sibling (`NAME.EXT.partial-<pid>`) and a rename.
pub fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let tmp = path.with_extension(format!(
        "{}.partial-{}",
        path.extension().and_then(|e| e.to_str()).unwrap_or(""),
        std::process::id()
    ));
    std::fs::write(&tmp, bytes).map_err(|e| IoError::new(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| IoError::new(path, e))
}

/// Creates `dir` and its parents.
pub fn create_dir_all(dir: &Path) -> Result<(), IoError> {
    std::fs::create_dir_all(dir).map_err(|e| IoError::new(dir, e))
}

/// Reads a whole file; the error is the operating system's message.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, IoError> {
    std::fs::read(path).map_err(|e| IoError::new(path, e))
}

/// Reads a whole UTF-8 text file; the error is the operating system's message.
pub fn read_text(path: &Path) -> Result<String, IoError> {
    std::fs::read_to_string(path).map_err(|e| IoError::new(path, e))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn staging_dir_vanishes_unless_committed() {
        let base = std::env::temp_dir().join(format!("lcdepth-stage-{}", std::process::id()));
        let target = base.join("out");
        {
            let s = StagingDir::new(&target).unwrap();
            std::fs::write(s.path().join("a"), b"x").unwrap();
        }
        assert!(!target.exists());
        assert_eq!(std::fs::read_dir(&base).unwrap().count(), 0);
        let s = StagingDir::new(&target).unwrap();
        std::fs::write(s.path().join("a"), b"x").unwrap();
        s.commit().unwrap();
        assert!(target.join("a").exists());
        std::fs::remove_dir_all(&base).unwrap();
    }

    #[test]
    fn atomic_write_leaves_only_the_file() {
        let dir = std::env::temp_dir().join(format!("lcdepth-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        write_file_atomic(&dir.join("a.json"), b"{}").unwrap();
        assert_eq!(read_text(&dir.join("a.json")).unwrap(), "{}");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
