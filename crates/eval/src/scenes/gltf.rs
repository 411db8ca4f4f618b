//! A small glTF 2.0 writer: quads with positions, normals and texture coordinates in one
//! external `.bin` buffer, diffuse materials, textures and nodes. JSON objects use sorted keys
//! (serde_json's default map), so the output is the same bytes every run.

use serde_json::{Value, json};

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_SHORT: u32 = 5123;
const LINEAR: u32 = 9729;
const REPEAT: u32 = 10497;

/// One vertex: position (m), unit normal, texture coordinate (glTF: (0, 0) is the image's top
/// left; `None` for untextured quads).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub uv: Option<[f32; 2]>,
}

/// A glTF document under construction.
#[derive(Default)]
pub(crate) struct GltfBuilder {
    bin: Vec<u8>,
    buffer_views: Vec<Value>,
    accessors: Vec<Value>,
    meshes: Vec<Value>,
    materials: Vec<Value>,
    textures: Vec<Value>,
    images: Vec<Value>,
    nodes: Vec<Value>,
}

impl GltfBuilder {
    fn view(&mut self, bytes: &[u8], target: u32) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.buffer_views.push(json!({
            "buffer": 0, "byteOffset": offset, "byteLength": bytes.len(), "target": target
        }));
        self.buffer_views.len() - 1
    }

    fn float_accessor(&mut self, data: &[f32], components: usize, with_bounds: bool) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.view(&bytes, ARRAY_BUFFER);
        let kind = match components {
            2 => "VEC2",
            3 => "VEC3",
            _ => "SCALAR",
        };
        let mut acc = json!({
            "bufferView": view, "componentType": FLOAT, "count": data.len() / components, "type": kind
        });
        if with_bounds {
            let mut lo = vec![f32::INFINITY; components];
            let mut hi = vec![f32::NEG_INFINITY; components];
            for chunk in data.chunks(components) {
                for (k, &v) in chunk.iter().enumerate() {
                    lo[k] = lo[k].min(v);
                    hi[k] = hi[k].max(v);
                }
            }
            // f32 → f64 is exact, so the bounds equal the stored values bit for bit.
            acc["min"] = json!(lo.iter().map(|&v| v as f64).collect::<Vec<_>>());
            acc["max"] = json!(hi.iter().map(|&v| v as f64).collect::<Vec<_>>());
        }
        self.accessors.push(acc);
        self.accessors.len() - 1
    }

    /// A diffuse (metallic 0, roughness 1) material with a base-colour texture (sRGB PNG file
    /// `image_uri`, linear filtering, repeat wrapping). Returns the material index.
    pub fn textured_material(&mut self, name: &str, image_uri: &str) -> usize {
        self.images
            .push(json!({ "name": name, "uri": image_uri, "mimeType": "image/png" }));
        self.textures
            .push(json!({ "sampler": 0, "source": self.images.len() - 1 }));
        self.materials.push(json!({
            "name": name,
            "pbrMetallicRoughness": {
                "baseColorTexture": { "index": self.textures.len() - 1 },
                "metallicFactor": 0.0,
                "roughnessFactor": 1.0
            }
        }));
        self.materials.len() - 1
    }

    /// A diffuse material of constant linear base colour.
    pub fn plain_material(&mut self, name: &str, base_color: [f64; 3]) -> usize {
        self.materials.push(json!({
            "name": name,
            "pbrMetallicRoughness": {
                "baseColorFactor": [base_color[0], base_color[1], base_color[2], 1.0],
                "metallicFactor": 0.0,
                "roughnessFactor": 1.0
            }
        }));
        self.materials.len() - 1
    }

    /// A mesh of one quad (vertices counter-clockwise seen from the front) and a node holding
    /// it at `translation` (m). Returns the node index.
    pub fn quad_node(
        &mut self,
        name: &str,
        quad: [Vertex; 4],
        material: usize,
        translation: [f64; 3],
    ) -> usize {
        let pos: Vec<f32> = quad.iter().flat_map(|v| v.position).collect();
        let nrm: Vec<f32> = quad.iter().flat_map(|v| v.normal).collect();
        let p = self.float_accessor(&pos, 3, true);
        let n = self.float_accessor(&nrm, 3, false);
        let mut attributes = json!({ "POSITION": p, "NORMAL": n });
        if quad.iter().all(|v| v.uv.is_some()) {
            let uv: Vec<f32> = quad.iter().flat_map(|v| v.uv.unwrap_or_default()).collect();
            attributes["TEXCOORD_0"] = json!(self.float_accessor(&uv, 2, false));
        }
        let idx: [u16; 6] = [0, 1, 2, 0, 2, 3];
        let bytes: Vec<u8> = idx.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.view(&bytes, ELEMENT_ARRAY_BUFFER);
        self.accessors.push(json!({
            "bufferView": view, "componentType": UNSIGNED_SHORT, "count": idx.len(), "type": "SCALAR"
        }));
        let i = self.accessors.len() - 1;
        self.meshes.push(json!({
            "name": name,
            "primitives": [{
                "attributes": attributes,
                "indices": i, "material": material, "mode": 4
            }]
        }));
        self.nodes.push(
            json!({ "name": name, "mesh": self.meshes.len() - 1, "translation": translation }),
        );
        self.nodes.len() - 1
    }

    /// The finished document (`.gltf` JSON text, pretty-printed, ending in a newline) and
    /// buffer bytes. `scene_extras` goes on the scene object.
    pub fn finish(
        mut self,
        scene_name: &str,
        bin_uri: &str,
        scene_extras: Value,
    ) -> (String, Vec<u8>) {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let all_nodes: Vec<usize> = (0..self.nodes.len()).collect();
        let doc = json!({
            "asset": { "version": "2.0", "generator": "lcdepth-eval scene generator" },
            "scene": 0,
            "scenes": [{ "name": scene_name, "nodes": all_nodes, "extras": scene_extras }],
            "nodes": self.nodes,
            "meshes": self.meshes,
            "materials": self.materials,
            "textures": self.textures,
            "images": self.images,
            "samplers": [{ "magFilter": LINEAR, "minFilter": LINEAR, "wrapS": REPEAT, "wrapT": REPEAT }],
            "accessors": self.accessors,
            "bufferViews": self.buffer_views,
            "buffers": [{ "uri": bin_uri, "byteLength": self.bin.len() }]
        });
        let mut text = serde_json::to_string_pretty(&doc).expect("JSON values always serialise");
        text.push('\n');
        (text, self.bin)
    }
}
