//! A convenience layer on [`crate::gltf_write`] for generated test scenes: axis-aligned
//! rectangles ("cards") with a colour or an embedded PNG texture, optional punctual lights and
//! the scene's ambient radiance. Everything is embedded as data URIs, so one `.gltf` file is
//! self-contained.
//!
//! Rectangles lie in a plane of constant world z and face +Z (towards the default camera at
//! the origin looking down −Z). UV (0, 0) is the card's top-left corner.

use crate::gltf_write::{
    BufferLocation, Filter, GltfDocument, Image, Light, LightKind, Material, Node, Sampler,
    Texture, TriangleMesh, WrapMode,
};

/// `asset.generator` of the documents written here.
const GENERATOR: &str = "lcdepth-render gltf_build";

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
    /// World z of the plane (m; negative: in front of the default camera).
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
    /// `scenes[0].extras.lcdepth.ambient_radiance` (linear RGB radiance).
    pub ambient_radiance: Option<[f32; 3]>,
}

/// Adds a card's material (its texture, with a sampler of its own, first); returns its index.
fn add_card_material(doc: &mut GltfDocument, m: &CardMaterial) -> usize {
    let base_color_texture = m.texture_png.as_ref().map(|png| {
        let filter = m.nearest.then_some(Filter::Nearest);
        let sampler = doc.add_sampler(Sampler {
            mag_filter: filter,
            min_filter: filter,
            wrap_s: WrapMode::ClampToEdge,
            wrap_t: WrapMode::ClampToEdge,
        });
        let source = doc.add_image(&Image::embedded_png(png));
        doc.add_texture(Texture {
            source,
            sampler: Some(sampler),
        })
    });
    doc.add_material(&Material {
        base_color_factor: Some(m.base_color.map(f64::from)),
        base_color_texture,
        double_sided: true,
        unlit: m.unlit,
        ..Material::diffuse(None)
    })
}

/// Adds a card's mesh (four vertices, two triangles, counter-clockwise seen from +Z); returns
/// its index.
fn add_card_mesh(doc: &mut GltfDocument, c: &Card, material: usize) -> usize {
    let (x0, x1, y0, y1, z) = (
        c.x[0] as f32,
        c.x[1] as f32,
        c.y[0] as f32,
        c.y[1] as f32,
        c.z as f32,
    );
    // Vertices: top-left, top-right, bottom-right, bottom-left.
    let mesh = TriangleMesh {
        positions: &[[x0, y1, z], [x1, y1, z], [x1, y0, z], [x0, y0, z]],
        normals: Some(&[[0.0, 0.0, 1.0]; 4]),
        texcoords: Some(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]),
        indices: &[0, 3, 2, 0, 2, 1],
    };
    doc.add_triangle_mesh(&c.name, &mesh, Some(material), None)
}

impl SceneBuilder {
    /// The glTF JSON text.
    pub fn to_gltf_string(&self) -> String {
        let mut doc = GltfDocument::new(GENERATOR);
        for c in &self.cards {
            let material = add_card_material(&mut doc, &c.material);
            let mesh = add_card_mesh(&mut doc, c, material);
            doc.add_root_node(&Node {
                mesh: Some(mesh),
                ..Node::named(c.name.clone())
            });
        }
        for (k, l) in self.lights.iter().enumerate() {
            let light = doc.add_light(Light {
                kind: LightKind::Point,
                intensity: l.intensity,
                color: [1.0; 3],
            });
            doc.add_root_node(&Node {
                translation: Some(l.position),
                light: Some(light),
                ..Node::named(format!("light{k}"))
            });
        }
        if let Some(a) = self.ambient_radiance {
            doc.set_ambient_radiance(a.map(f64::from));
        }
        doc.finish(&BufferLocation::Embedded).0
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
