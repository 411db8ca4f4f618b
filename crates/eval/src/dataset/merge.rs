//! Copies a glTF model (`.gltf` with external or data-URI buffers, or `.glb`) into a generated
//! scene document under a new node with a translation, rotation and uniform scale.
//!
//! The model's buffers are appended to the scene's single binary buffer, external images
//! become buffer views of it (data-URI images stay as they are), and every index (buffer
//! views, accessors, samplers, images, textures, materials, meshes, nodes) is offset. What a
//! dataset scene does not use is dropped: the model's cameras, lights (the scene is lit by its
//! uniform dome), skins and animations.

use crate::error::{EvalError, Result};
use lcdepth_render::uri::{Resolved, resolve};
use serde_json::{Value, json};
use std::path::Path;

/// Where the model goes.
#[derive(Debug, Clone, PartialEq)]
pub struct MergedModel {
    /// Name of the new parent node.
    pub name: String,
    /// Translation (glTF frame, m).
    pub translation: [f64; 3],
    /// Rotation (unit quaternion x, y, z, w).
    pub rotation_xyzw: [f64; 4],
    /// Uniform scale.
    pub scale: f64,
}

fn err(path: &Path, msg: impl std::fmt::Display) -> EvalError {
    EvalError::io(path, msg)
}

/// Reads a `.gltf` or `.glb` into its JSON and its GLB binary chunk.
fn read_model(path: &Path) -> Result<(Value, Option<Vec<u8>>)> {
    let bytes = std::fs::read(path).map_err(|e| err(path, e))?;
    if bytes.starts_with(b"glTF") {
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
        let v = serde_json::from_slice(&j).map_err(|e| err(path, format!("GLB JSON: {e}")))?;
        Ok((v, bin))
    } else {
        let v = serde_json::from_slice(&bytes).map_err(|e| err(path, format!("JSON: {e}")))?;
        Ok((v, None))
    }
}

fn uri_bytes(path: &Path, base: &Path, uri: &str, what: &str) -> Result<Vec<u8>> {
    match resolve(uri, base).map_err(|m| err(path, format!("{what}: {m}")))? {
        Resolved::Data { bytes, .. } => Ok(bytes),
        Resolved::File(p) => std::fs::read(&p).map_err(|e| err(&p, e)),
    }
}

fn pad4(bin: &mut Vec<u8>) {
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
}

fn array_len(doc: &Value, key: &str) -> usize {
    doc.get(key).and_then(Value::as_array).map_or(0, Vec::len)
}

fn push_all(doc: &mut Value, key: &str, items: Vec<Value>) {
    if doc.get(key).and_then(Value::as_array).is_none() {
        doc[key] = json!([]);
    }
    if let Some(a) = doc[key].as_array_mut() {
        a.extend(items);
    }
}

/// Adds `by` to the integer at `v[key]`, if there is one.
fn offset(v: &mut Value, key: &str, by: usize) {
    if let Some(i) = v.get(key).and_then(Value::as_u64) {
        v[key] = json!(i as usize + by);
    }
}

/// Offsets every texture reference (`{"index": N, ...}`) below a material.
fn offset_texture_refs(v: &mut Value, by: usize) {
    match v {
        Value::Object(map) => {
            if map.contains_key("index") && map.get("index").is_some_and(Value::is_u64) {
                offset(v, "index", by);
                if let Some(m) = v.as_object_mut() {
                    for (k, child) in m.iter_mut() {
                        if k != "index" {
                            offset_texture_refs(child, by);
                        }
                    }
                }
            } else {
                for child in map.values_mut() {
                    offset_texture_refs(child, by);
                }
            }
        }
        Value::Array(a) => a.iter_mut().for_each(|c| offset_texture_refs(c, by)),
        _ => {}
    }
}

fn take_array(doc: &mut Value, key: &str) -> Vec<Value> {
    match doc.get_mut(key).map(Value::take) {
        Some(Value::Array(a)) => a,
        _ => Vec::new(),
    }
}

/// Merges the model at `path` into the scene document `doc` (buffer 0 is `bin`).
pub fn merge_model(
    doc: &mut Value,
    bin: &mut Vec<u8>,
    path: &Path,
    place: &MergedModel,
) -> Result<()> {
    let (mut m, glb) = read_model(path)?;
    let base = path.parent().unwrap_or(Path::new("."));
    if m.get("asset")
        .and_then(|a| a.get("version"))
        .and_then(Value::as_str)
        != Some("2.0")
    {
        return Err(err(path, "asset.version is not \"2.0\""));
    }
    // Buffers → offsets into the scene's buffer.
    let mut glb = glb;
    let mut buffer_offsets = Vec::new();
    for (i, b) in take_array(&mut m, "buffers").iter().enumerate() {
        let data = match b.get("uri").and_then(Value::as_str) {
            Some(uri) => uri_bytes(path, base, uri, &format!("buffers[{i}]"))?,
            None => glb.take().ok_or_else(|| {
                err(
                    path,
                    format!("buffers[{i}] has no uri and there is no GLB chunk"),
                )
            })?,
        };
        pad4(bin);
        buffer_offsets.push(bin.len());
        bin.extend_from_slice(&data);
    }
    let n_views = array_len(doc, "bufferViews");
    let n_acc = array_len(doc, "accessors");
    let n_samplers = array_len(doc, "samplers");
    let n_images = array_len(doc, "images");
    let n_tex = array_len(doc, "textures");
    let n_mat = array_len(doc, "materials");
    let n_mesh = array_len(doc, "meshes");
    let n_nodes = array_len(doc, "nodes");

    let mut views = take_array(&mut m, "bufferViews");
    for (i, v) in views.iter_mut().enumerate() {
        let b = v.get("buffer").and_then(Value::as_u64).unwrap_or(0) as usize;
        let base_off = *buffer_offsets
            .get(b)
            .ok_or_else(|| err(path, format!("bufferViews[{i}].buffer {b} does not exist")))?;
        let o = v.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize;
        v["buffer"] = json!(0);
        v["byteOffset"] = json!(base_off + o);
    }
    // External images become buffer views of the scene's buffer.
    let mut images = take_array(&mut m, "images");
    for (i, img) in images.iter_mut().enumerate() {
        offset(img, "bufferView", n_views);
        let uri = img.get("uri").and_then(Value::as_str).map(str::to_owned);
        if let Some(uri) = uri
            && !uri.starts_with("data:")
        {
            let data = uri_bytes(path, base, &uri, &format!("images[{i}]"))?;
            let mime = if data.starts_with(b"\x89PNG") {
                "image/png"
            } else if data.starts_with(&[0xFF, 0xD8]) {
                "image/jpeg"
            } else {
                return Err(err(
                    path,
                    format!("images[{i}] '{uri}' is neither PNG nor JPEG"),
                ));
            };
            pad4(bin);
            views.push(json!({ "buffer": 0, "byteOffset": bin.len(), "byteLength": data.len() }));
            bin.extend_from_slice(&data);
            if let Some(o) = img.as_object_mut() {
                o.remove("uri");
            }
            img["bufferView"] = json!(n_views + views.len() - 1);
            img["mimeType"] = json!(mime);
        }
    }
    let mut accessors = take_array(&mut m, "accessors");
    for a in &mut accessors {
        offset(a, "bufferView", n_views);
        if let Some(s) = a.get_mut("sparse") {
            for part in ["indices", "values"] {
                if let Some(p) = s.get_mut(part) {
                    offset(p, "bufferView", n_views);
                }
            }
        }
    }
    let mut textures = take_array(&mut m, "textures");
    for t in &mut textures {
        offset(t, "sampler", n_samplers);
        offset(t, "source", n_images);
    }
    let mut materials = take_array(&mut m, "materials");
    for mat in &mut materials {
        offset_texture_refs(mat, n_tex);
    }
    let mut meshes = take_array(&mut m, "meshes");
    for mesh in &mut meshes {
        if let Some(prims) = mesh.get_mut("primitives").and_then(Value::as_array_mut) {
            for p in prims {
                offset(p, "indices", n_acc);
                offset(p, "material", n_mat);
                if let Some(attrs) = p.get_mut("attributes").and_then(Value::as_object_mut) {
                    for v in attrs.values_mut() {
                        if let Some(i) = v.as_u64() {
                            *v = json!(i as usize + n_acc);
                        }
                    }
                }
                if let Some(targets) = p.get_mut("targets").and_then(Value::as_array_mut) {
                    for t in targets {
                        if let Some(o) = t.as_object_mut() {
                            for v in o.values_mut() {
                                if let Some(i) = v.as_u64() {
                                    *v = json!(i as usize + n_acc);
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    let mut nodes = take_array(&mut m, "nodes");
    let mut is_child = vec![false; nodes.len()];
    for node in &mut nodes {
        offset(node, "mesh", n_mesh);
        if let Some(o) = node.as_object_mut() {
            o.remove("camera");
            o.remove("skin");
            o.remove("extensions");
        }
        if let Some(ch) = node.get_mut("children").and_then(Value::as_array_mut) {
            for c in ch {
                if let Some(i) = c.as_u64() {
                    if let Some(f) = is_child.get_mut(i as usize) {
                        *f = true;
                    }
                    *c = json!(i as usize + n_nodes);
                }
            }
        }
    }
    let roots: Vec<usize> = {
        let scene_idx = m.get("scene").and_then(Value::as_u64).unwrap_or(0) as usize;
        match m
            .get("scenes")
            .and_then(Value::as_array)
            .and_then(|s| s.get(scene_idx))
            .and_then(|s| s.get("nodes"))
            .and_then(Value::as_array)
        {
            Some(list) => list
                .iter()
                .filter_map(Value::as_u64)
                .map(|i| i as usize)
                .collect(),
            None => (0..nodes.len()).filter(|&i| !is_child[i]).collect(),
        }
    };
    if roots.iter().any(|&r| r >= nodes.len()) {
        return Err(err(path, "a scene refers to a node that does not exist"));
    }
    let n_model_nodes = nodes.len();
    push_all(doc, "bufferViews", views);
    push_all(doc, "accessors", accessors);
    push_all(doc, "samplers", take_array(&mut m, "samplers"));
    push_all(doc, "images", images);
    push_all(doc, "textures", textures);
    push_all(doc, "materials", materials);
    push_all(doc, "meshes", meshes);
    push_all(doc, "nodes", nodes);
    let parent = json!({
        "name": place.name,
        "children": roots.iter().map(|r| r + n_nodes).collect::<Vec<_>>(),
        "translation": place.translation,
        "rotation": place.rotation_xyzw,
        "scale": [place.scale, place.scale, place.scale],
    });
    push_all(doc, "nodes", vec![parent]);
    let parent_idx = n_nodes + n_model_nodes;
    if let Some(list) = doc["scenes"][0]["nodes"].as_array_mut() {
        list.push(json!(parent_idx));
    }
    for key in ["extensionsUsed", "extensionsRequired"] {
        let wanted: Vec<Value> = take_array(&mut m, key)
            .into_iter()
            .filter(|e| e.as_str() != Some("KHR_lights_punctual"))
            .collect();
        for e in wanted {
            let have = doc
                .get(key)
                .and_then(Value::as_array)
                .is_some_and(|a| a.contains(&e));
            if !have {
                push_all(doc, key, vec![e]);
            }
        }
    }
    pad4(bin);
    doc["buffers"][0]["byteLength"] = json!(bin.len());
    Ok(())
}
