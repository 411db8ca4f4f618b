//! File formats shared by stacks, solver outputs and evaluations: single-channel depth EXR
//! ("Z", metres, f32), 8/16-bit PNG, and atomic output folders.

use std::path::{Path, PathBuf};

/// An I/O failure, naming the file.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct IoError {
    /// The file or folder.
    pub path: PathBuf,
    /// What went wrong.
    pub message: String,
}

impl IoError {
    /// Builds an error for `path`.
    pub fn new(path: &Path, message: impl std::fmt::Display) -> Self {
        Self {
            path: path.to_owned(),
            message: message.to_string(),
        }
    }
}

/// A single-channel f32 image, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthMap {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Depth z (m) per pixel, +∞ where nothing was hit.
    pub data: Vec<f32>,
}

/// Writes a depth map as an EXR with one f32 channel named "Z" (metres), losslessly compressed.
pub fn write_depth_exr(path: &Path, depth: &DepthMap) -> Result<(), IoError> {
    use exr::prelude::*;
    if depth.data.len() != depth.width * depth.height {
        return Err(IoError::new(
            path,
            format!(
                "depth map has {} values for {}×{} pixels",
                depth.data.len(),
                depth.width,
                depth.height
            ),
        ));
    }
    let channel = AnyChannel::new("Z", FlatSamples::F32(depth.data.clone()));
    let layer = Layer::new(
        (depth.width, depth.height),
        LayerAttributes::named("depth"),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(smallvec::smallvec![channel]),
    );
    Image::from_layer(layer)
        .write()
        .to_file(path)
        .map_err(|e| IoError::new(path, e))
}

/// Reads the "Z" channel of an EXR written by [`write_depth_exr`] (or any EXR with a Z channel).
pub fn read_depth_exr(path: &Path) -> Result<DepthMap, IoError> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| IoError::new(path, e))?;
    let layer = image.layer_data;
    let size = layer.size;
    let ch = layer
        .channel_data
        .list
        .iter()
        .find(|c| c.name.to_string() == "Z")
        .ok_or_else(|| IoError::new(path, "no channel named \"Z\""))?;
    let data: Vec<f32> = ch.sample_data.values_as_f32().collect();
    Ok(DepthMap {
        width: size.0,
        height: size.1,
        data,
    })
}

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

/// Writes `bytes` to `path` via a temporary sibling and a rename.
pub fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let tmp = path.with_extension(format!(
        "{}.partial-{}",
        path.extension().and_then(|e| e.to_str()).unwrap_or(""),
        std::process::id()
    ));
    std::fs::write(&tmp, bytes).map_err(|e| IoError::new(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| IoError::new(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_exr_roundtrips_including_infinity() {
        let dir = std::env::temp_dir().join(format!("lcdepth-io-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let d = DepthMap {
            width: 3,
            height: 2,
            data: vec![0.1, 0.15, f32::INFINITY, 0.2, 0.25, 0.3],
        };
        let p = dir.join("depth.exr");
        write_depth_exr(&p, &d).unwrap();
        assert_eq!(read_depth_exr(&p).unwrap(), d);
        std::fs::remove_dir_all(&dir).unwrap();
    }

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
}
