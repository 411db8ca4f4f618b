//! Copies a glTF model (`.gltf` with external or data-URI buffers, or `.glb`) into a generated
//! scene document under a new node with a translation, rotation and uniform scale.
//!
//! This module reads the files (the model, its external buffers and images, confined to the
//! model's folder); [`lcdepth_render::gltf_write`] does the merge: the model's buffers are
//! appended to the scene's single binary buffer, external images become buffer views of it
//! (data-URI images stay as they are), every index is offset, and what a dataset scene does
//! not use is dropped (the model's cameras, lights — the scene is lit by its uniform dome —,
//! skins and animations).

use crate::error::{EvalError, Result};
use lcdepth_render::gltf_write::{GltfDocument, MergeError, ModelSource};
use lcdepth_render::uri::{Resolved, resolve};
use serde_json::Value;
use std::path::Path;

/// Where the model goes: name of the new parent node, translation (glTF frame, m), rotation
/// (unit quaternion x, y, z, w) and uniform scale.
pub use lcdepth_render::gltf_write::ModelPlacement as MergedModel;

fn err(path: &Path, msg: impl std::fmt::Display) -> EvalError {
    EvalError::io(path, msg)
}

/// Splits a GLB container into its JSON chunk and its binary chunk.
fn split_glb(path: &Path, bytes: &[u8]) -> Result<(Vec<u8>, Option<Vec<u8>>)> {
    let u32_at = |o: usize| -> Result<u32> {
        bytes
            .get(o..o + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .ok_or_else(|| err(path, "truncated GLB"))
    };
    let mut off = 12;
    let (mut json_chunk, mut bin) = (None, None);
    while off + 8 <= bytes.len() {
        let (len, kind) = (u32_at(off)? as usize, u32_at(off + 4)?);
        let data = bytes
            .get(off + 8..off + 8 + len)
            .ok_or_else(|| err(path, "GLB chunk runs past the end of the file"))?;
        match kind {
            0x4E4F_534A => json_chunk = Some(data.to_vec()),
            0x004E_4942 => bin = Some(data.to_vec()),
            _ => {}
        }
        off += 8 + len;
    }
    let j = json_chunk.ok_or_else(|| err(path, "GLB has no JSON chunk"))?;
    Ok((j, bin))
}

/// Reads a `.gltf` or `.glb` into its JSON and its GLB binary chunk.
fn read_model(path: &Path) -> Result<(Value, Option<Vec<u8>>)> {
    let bytes = std::fs::read(path).map_err(|e| err(path, e))?;
    if bytes.starts_with(b"glTF") {
        let (j, bin) = split_glb(path, &bytes)?;
        let v = serde_json::from_slice(&j).map_err(|e| err(path, format!("GLB JSON: {e}")))?;
        Ok((v, bin))
    } else {
        let v = serde_json::from_slice(&bytes).map_err(|e| err(path, format!("JSON: {e}")))?;
        Ok((v, None))
    }
}

/// The bytes of a buffer or image URI of a model in `base` (`what` names the element).
fn uri_bytes(base: &Path, uri: &str, what: &str) -> std::result::Result<Vec<u8>, MergeError> {
    match resolve(uri, base).map_err(|m| MergeError::model(format!("{what}: {m}")))? {
        Resolved::Data { bytes, .. } => Ok(bytes),
        Resolved::File(p) => std::fs::read(&p).map_err(|e| MergeError::file(&p, e)),
    }
}

/// Merges the model at `path` into the scene document `doc`; returns the new parent node.
pub fn merge_model(doc: &mut GltfDocument, path: &Path, place: &MergedModel) -> Result<usize> {
    let (json, glb_bin) = read_model(path)?;
    let base = path.parent().unwrap_or(Path::new("."));
    let mut fetch = |uri: &str, what: &str| uri_bytes(base, uri, what);
    let model = ModelSource {
        json,
        glb_bin,
        fetch: &mut fetch,
    };
    doc.merge_model(model, place)
        .map_err(|e| err(e.file.as_deref().unwrap_or(path), e.message))
}
