//! The evaluation scenes' and the dataset generator's convention on top of
//! [`lcdepth_render::gltf_write`]: quads with positions, normals and texture coordinates in one
//! external `.bin` buffer, diffuse materials with PNG textures (linear filtering, repeat
//! wrapping, one shared sampler), a node per quad, the uniform dome light of radiance 1, and a
//! `.gltf` text ending in a newline.

use lcdepth_render::gltf_write::{
    BufferLocation, Filter, GltfDocument, Image, Material, Node, PrimitiveMode, Sampler, Texture,
    TriangleMesh, WrapMode,
};

/// `asset.generator` of the generated scenes.
const GENERATOR: &str = "lcdepth-eval scene generator";

/// One vertex: position (m), unit normal, texture coordinate (glTF: (0, 0) is the image's top
/// left; `None` for untextured quads).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub uv: Option<[f32; 2]>,
}

/// A generated scene's glTF document under construction.
pub(crate) struct GltfBuilder {
    /// The document (models are merged into it directly).
    pub doc: GltfDocument,
    /// The sampler every texture shares.
    sampler: usize,
}

impl GltfBuilder {
    /// An empty scene named `scene_name`, lit by the uniform dome of radiance 1.
    pub fn new(scene_name: &str) -> Self {
        let mut doc = GltfDocument::new(GENERATOR);
        doc.set_scene_name(scene_name);
        doc.set_ambient_radiance([1.0; 3]);
        let sampler = doc.add_sampler(Sampler {
            mag_filter: Some(Filter::Linear),
            min_filter: Some(Filter::Linear),
            wrap_s: WrapMode::Repeat,
            wrap_t: WrapMode::Repeat,
        });
        Self { doc, sampler }
    }

    /// A diffuse (metallic 0, roughness 1) material with a base-colour texture (sRGB PNG file
    /// `image_uri`, linear filtering, repeat wrapping). Returns the material index.
    pub fn textured_material(&mut self, name: &str, image_uri: &str) -> usize {
        let source = self.doc.add_image(&Image {
            name: Some(name.to_owned()),
            uri: image_uri.to_owned(),
            mime_type: Some("image/png".into()),
        });
        let texture = self.doc.add_texture(Texture {
            source,
            sampler: Some(self.sampler),
        });
        self.doc.add_material(&Material {
            base_color_texture: Some(texture),
            ..Material::diffuse(Some(name))
        })
    }

    /// A diffuse material of constant linear base colour.
    pub fn plain_material(&mut self, name: &str, base_color: [f64; 3]) -> usize {
        let [r, g, b] = base_color;
        self.doc.add_material(&Material {
            base_color_factor: Some([r, g, b, 1.0]),
            ..Material::diffuse(Some(name))
        })
    }

    /// A mesh of one quad (vertices counter-clockwise seen from the front) and a root node
    /// holding it at `translation` (m). Returns the node index.
    pub fn quad_node(
        &mut self,
        name: &str,
        quad: [Vertex; 4],
        material: usize,
        translation: [f64; 3],
    ) -> usize {
        let uv: Option<Vec<[f32; 2]>> = quad.iter().map(|v| v.uv).collect();
        let data = TriangleMesh {
            positions: &quad.map(|v| v.position),
            normals: Some(&quad.map(|v| v.normal)),
            texcoords: uv.as_deref(),
            indices: &[0, 1, 2, 0, 2, 3],
        };
        let mesh =
            self.doc
                .add_triangle_mesh(name, &data, Some(material), Some(PrimitiveMode::Triangles));
        self.doc.add_root_node(&Node {
            mesh: Some(mesh),
            translation: Some(translation),
            ..Node::named(name)
        })
    }

    /// The finished document (`.gltf` JSON text, pretty-printed, ending in a newline) and
    /// buffer bytes, the buffer being the file `bin_uri` next to the `.gltf`.
    pub fn finish(self, bin_uri: &str) -> (String, Vec<u8>) {
        let (mut text, bin) = self
            .doc
            .finish(&BufferLocation::External(bin_uri.to_owned()));
        text.push('\n');
        (text, bin)
    }
}
