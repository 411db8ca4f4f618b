//! A small glTF writer for generated scenes: axis-aligned rectangles ("cards") with a colour
//! or an embedded PNG texture, optional punctual lights and the scene's ambient radiance.
//! Everything is embedded as data URIs, so one `.gltf` file is self-contained.
//!
//! Rectangles lie in a plane of constant world z and face +Z (towards the default camera at
//! the origin looking down −Z). UV (0, 0) is the card's top-left corner.

use crate::uri::encode_base64;
use serde_json::{Value, json};

/// A card's surface.
#[derive(Debug, Clone, PartialEq)]
pub struct CardMaterial {
    /// Linear base colour factor (RGBA).
    pub base_color: [f32; 4],
    /// PNG bytes of a base colour texture (sRGB), if any.
    pub texture_png: Option<Vec<u8>>,
    /// Sample the texture nearest-neighbour (magFilter NEAREST) instead of bilinear.
    pub nearest: bool,
    /// KHR_materials_unlit.
    pub unlit: bool,
}

impl CardMaterial {
    /// An unlit card of one linear colour.
    pub fn unlit(rgb: [f32; 3]) -> Self {
        Self {
            base_color: [rgb[0], rgb[1], rgb[2], 1.0],
            texture_png: None,
            nearest: false,
            unlit: true,
        }
    }
    /// A diffuse card of one linear colour.
    pub fn diffuse(rgb: [f32; 3]) -> Self {
        Self {
            unlit: false,
            ..Self::unlit(rgb)
        }
    }
}

/// An axis-aligned rectangle at depth `-z`.
#[derive(Debug, Clone, PartialEq)]
pub struct Card {
    /// Node name.
    pub name: String,
    /// World x range (m): left, right.
    pub x: [f64; 2],
    /// World y range (m): bottom, top.
    pub y: [f64; 2],
    /// World z of the plane (negative: in front of the default camera).
    pub z: f64,
    /// Surface.
    pub material: CardMaterial,
}

/// A point light for [`SceneBuilder`].
#[derive(Debug, Clone, PartialEq)]
pub struct PointLight {
    /// Position (m).
    pub position: [f64; 3],
    /// Intensity (cd).
    pub intensity: f64,
}

/// Builds a self-contained `.gltf` document.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SceneBuilder {
    /// Cards.
    pub cards: Vec<Card>,
    /// Point lights.
    pub lights: Vec<PointLight>,
    /// `scenes[0].extras.lcdepth.ambient_radiance`.
    pub ambient_radiance: Option<[f32; 3]>,
}

impl SceneBuilder {
    /// The glTF JSON text.
    pub fn to_gltf_string(&self) -> String {
        let mut bin: Vec<u8> = Vec::new();
        let (mut views, mut accessors, mut meshes, mut nodes, mut materials) =
            (vec![], vec![], vec![], vec![], vec![]);
        let (mut images, mut textures) = (vec![], vec![]);
        let mut push_view = |bin: &mut Vec<u8>, bytes: &[u8], target: Option<u32>| -> usize {
            while !bin.len().is_multiple_of(4) {
                bin.push(0);
            }
            let off = bin.len();
            bin.extend_from_slice(bytes);
            let mut v = json!({"buffer": 0, "byteOffset": off, "byteLength": bytes.len()});
            if let Some(t) = target {
                v["target"] = json!(t);
            }
            views.push(v);
            views.len() - 1
        };
        for (i, c) in self.cards.iter().enumerate() {
            let (x0, x1, y0, y1, z) = (
                c.x[0] as f32,
                c.x[1] as f32,
                c.y[0] as f32,
                c.y[1] as f32,
                c.z as f32,
            );
            // Vertices: top-left, top-right, bottom-right, bottom-left.
            let pos = [[x0, y1, z], [x1, y1, z], [x1, y0, z], [x0, y0, z]];
            let uv = [[0.0f32, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
            let idx: [u16; 6] = [0, 3, 2, 0, 2, 1]; // counter-clockwise seen from +Z
            let pb: Vec<u8> = pos.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
            let nb: Vec<u8> = [[0f32, 0.0, 1.0]; 4]
                .iter()
                .flatten()
                .flat_map(|f| f.to_le_bytes())
                .collect();
            let ub: Vec<u8> = uv.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
            let ib: Vec<u8> = idx.iter().flat_map(|v| v.to_le_bytes()).collect();
            let vp = push_view(&mut bin, &pb, Some(34962));
            let vn = push_view(&mut bin, &nb, Some(34962));
            let vu = push_view(&mut bin, &ub, Some(34962));
            let vi = push_view(&mut bin, &ib, Some(34963));
            let a = accessors.len();
            accessors.push(
                json!({"bufferView": vp, "componentType": 5126, "count": 4, "type": "VEC3",
                "min": [x0.min(x1), y0.min(y1), z], "max": [x0.max(x1), y0.max(y1), z]}),
            );
            accessors
                .push(json!({"bufferView": vn, "componentType": 5126, "count": 4, "type": "VEC3"}));
            accessors
                .push(json!({"bufferView": vu, "componentType": 5126, "count": 4, "type": "VEC2"}));
            accessors.push(
                json!({"bufferView": vi, "componentType": 5123, "count": 6, "type": "SCALAR"}),
            );
            let m = &c.material;
            let mut pbr = json!({"baseColorFactor": m.base_color, "metallicFactor": 0.0, "roughnessFactor": 1.0});
            if let Some(png) = &m.texture_png {
                images
                    .push(json!({"uri": format!("data:image/png;base64,{}", encode_base64(png))}));
                let mut sampler = json!({"wrapS": 33071, "wrapT": 33071});
                if m.nearest {
                    sampler["magFilter"] = json!(9728);
                    sampler["minFilter"] = json!(9728);
                }
                textures.push(json!({"source": images.len() - 1, "sampler": textures.len()}));
                pbr["baseColorTexture"] = json!({"index": textures.len() - 1});
                // One sampler per texture keeps indices aligned.
                let _ = &sampler;
                materials.push((pbr, m.unlit, Some(sampler)));
            } else {
                materials.push((pbr, m.unlit, None));
            }
            meshes.push(json!({"name": c.name, "primitives": [{"attributes": {"POSITION": a, "NORMAL": a + 1, "TEXCOORD_0": a + 2},
                "indices": a + 3, "material": i}]}));
            nodes.push(json!({"name": c.name, "mesh": i}));
        }
        let mut samplers = vec![];
        let mats: Vec<Value> = materials
            .into_iter()
            .map(|(pbr, unlit, sampler)| {
                if let Some(s) = sampler {
                    samplers.push(s);
                }
                let mut m = json!({"pbrMetallicRoughness": pbr, "doubleSided": true});
                if unlit {
                    m["extensions"] = json!({"KHR_materials_unlit": {}});
                }
                m
            })
            .collect();
        let mut ext_used = vec![];
        if mats.iter().any(|m| m.get("extensions").is_some()) {
            ext_used.push("KHR_materials_unlit");
        }
        let mut lights = vec![];
        for (k, l) in self.lights.iter().enumerate() {
            lights
                .push(json!({"type": "point", "intensity": l.intensity, "color": [1.0, 1.0, 1.0]}));
            nodes.push(
                json!({"name": format!("light{k}"), "translation": l.position,
                "extensions": {"KHR_lights_punctual": {"light": k}}}),
            );
        }
        let mut root = json!({
            "asset": {"version": "2.0", "generator": "lcdepth-render gltf_build"},
            "scene": 0,
            "scenes": [{"nodes": (0..nodes.len()).collect::<Vec<_>>()}],
            "nodes": nodes, "meshes": meshes, "materials": mats, "accessors": accessors, "bufferViews": views,
            "buffers": [{"byteLength": bin.len(), "uri": format!("data:application/octet-stream;base64,{}", encode_base64(&bin))}],
        });
        if !images.is_empty() {
            root["images"] = json!(images);
            root["textures"] = json!(textures);
            root["samplers"] = json!(samplers);
        }
        if !lights.is_empty() {
            ext_used.push("KHR_lights_punctual");
            root["extensions"] = json!({"KHR_lights_punctual": {"lights": lights}});
        }
        if !ext_used.is_empty() {
            root["extensionsUsed"] = json!(ext_used);
        }
        if let Some(a) = self.ambient_radiance {
            root["scenes"][0]["extras"] = json!({"lcdepth": {"ambient_radiance": a}});
        }
        serde_json::to_string_pretty(&root).expect("JSON values serialise")
    }
}

/// Encodes 8-bit sRGB RGB pixels (row-major, row 0 = top) as PNG.
pub fn png_rgb8(width: u32, height: u32, rgb: Vec<u8>) -> Vec<u8> {
    use lcdepth_io::raster::{PixelLayout, PngCompression, Raster, encode_png};
    let img = Raster {
        width: width as usize,
        height: height as usize,
        layout: PixelLayout::Rgb,
        data: rgb,
    };
    assert!(img.is_consistent(), "pixel count matches");
    encode_png((&img).into(), PngCompression::Default).expect("PNG encoding to memory succeeds")
}
