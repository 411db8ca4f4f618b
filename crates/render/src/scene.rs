//! The renderable scene: world-space triangles with their shading attributes, materials,
//! images, lights, the ambient (dome) illumination and the camera nodes found in the file.
//!
//! World space is glTF's: metres, right-handed, +Y up. Build one with [`crate::load_gltf`] or
//! programmatically with [`Scene::new`].

use crate::bvh::Accel;
use crate::texture::{Image, TextureRef};
use glam::{DMat4, DVec3, Vec2, Vec3, Vec4};

/// A material (glTF metallic-roughness reduced to what the renderer shades).
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// Name for messages.
    pub name: String,
    /// Linear base colour factor (RGBA).
    pub base_color: Vec4,
    /// Base colour texture (sRGB-encoded in the file, linear here).
    pub base_color_texture: Option<TextureRef>,
    /// Linear emissive radiance factor, already multiplied by KHR_materials_emissive_strength.
    pub emissive: Vec3,
    /// Emissive texture.
    pub emissive_texture: Option<TextureRef>,
    /// KHR_materials_unlit: the base colour is the outgoing radiance.
    pub unlit: bool,
}

impl Default for Material {
    /// glTF's default material: white, diffuse, not emissive.
    fn default() -> Self {
        Self {
            name: "default".into(),
            base_color: Vec4::ONE,
            base_color_texture: None,
            emissive: Vec3::ZERO,
            emissive_texture: None,
            unlit: false,
        }
    }
}

/// Per-vertex attributes of one triangle (world space).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangleAttributes {
    /// Shading normals at the three vertices (unit, world space), or `None` for flat shading.
    pub normals: Option<[Vec3; 3]>,
    /// TEXCOORD_0 at the vertices (zero if absent).
    pub uv0: [Vec2; 3],
    /// TEXCOORD_1 at the vertices (zero if absent).
    pub uv1: [Vec2; 3],
    /// COLOR_0 (linear RGBA) at the vertices (white if absent).
    pub colors: [Vec4; 3],
    /// Index into [`Scene::materials`].
    pub material: u32,
}

/// A triangle in world space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangle {
    /// Vertices (m).
    pub p: [Vec3; 3],
}

/// KHR_lights_punctual light types.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LightKind {
    /// Light arriving along `direction` (unit, the node's −Z in world space).
    Directional {
        /// Direction of travel of the light.
        direction: DVec3,
    },
    /// Isotropic point light.
    Point {
        /// Position (m).
        position: DVec3,
    },
    /// Spot light with a smooth angular falloff between the inner and outer cone.
    Spot {
        /// Position (m).
        position: DVec3,
        /// Axis of the cone (unit, direction of travel).
        direction: DVec3,
        /// Cosine of the inner cone angle.
        cos_inner: f64,
        /// Cosine of the outer cone angle.
        cos_outer: f64,
    },
}

/// A punctual light. Intensities are glTF's (candela for point/spot, lux for directional)
/// and are used as radiometric quantities in the renderer's linear radiance units.
#[derive(Debug, Clone, PartialEq)]
pub struct Light {
    /// Name for messages.
    pub name: String,
    /// Type and geometry.
    pub kind: LightKind,
    /// Linear colour × intensity.
    pub intensity: DVec3,
    /// Range (m) beyond which the light is off, with the extension's smooth window.
    pub range: Option<f64>,
}

impl Light {
    /// Whether the light has a position (point, spot).
    pub fn position(&self) -> Option<DVec3> {
        match self.kind {
            LightKind::Point { position } | LightKind::Spot { position, .. } => Some(position),
            LightKind::Directional { .. } => None,
        }
    }
}

/// A camera node of the glTF file (only its pose is used).
#[derive(Debug, Clone, PartialEq)]
pub struct CameraNode {
    /// Node index.
    pub node: usize,
    /// Node name (may be empty).
    pub name: String,
    /// The node's world matrix.
    pub world_from_node: DMat4,
}

/// Where the ambient radiance came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AmbientSource {
    /// `scenes[i].extras.lcdepth.ambient_radiance`.
    Scene,
    /// The render option.
    Option,
    /// The default: 1.0 without punctual lights, 0 with.
    Default,
}

/// The loaded scene.
#[derive(Debug)]
pub struct Scene {
    /// Triangles in world space (m).
    pub triangles: Vec<Triangle>,
    /// Their attributes, same order.
    pub attributes: Vec<TriangleAttributes>,
    /// Materials; the last one is glTF's default material.
    pub materials: Vec<Material>,
    /// Decoded images referenced by materials.
    pub images: Vec<Image>,
    /// Punctual lights.
    pub lights: Vec<Light>,
    /// Uniform dome illumination (linear radiance), not visible to camera rays.
    pub ambient_radiance: Vec3,
    /// Where the ambient value came from.
    pub ambient_source: AmbientSource,
    /// Camera nodes.
    pub cameras: Vec<CameraNode>,
    /// The acceleration structure over `triangles`, built once.
    pub accel: Accel,
    /// Axis-aligned bounds of all triangles (min, max), for ray offsets.
    pub bounds: (Vec3, Vec3),
    /// Per triangle, what a footprint-filtered texture lookup needs, same order.
    pub texel_geometry: Vec<TexelGeometry>,
    /// Per material, its shading class ([`Scene::shading_class`]), same order.
    shading_classes: Vec<u32>,
}

/// [`Scene::shading_class`] of every material.
fn shading_classes(materials: &[Material], images: &[Image]) -> Vec<u32> {
    let srgb8 = |t: &TextureRef| images.get(t.image).is_some_and(Image::is_srgb8);
    let same = |a: &Material, b: &Material| {
        let textures = match (&a.base_color_texture, &b.base_color_texture) {
            (None, None) => true,
            (Some(ta), Some(tb)) => {
                srgb8(ta)
                    && srgb8(tb)
                    && TextureRef { image: 0, ..*ta } == TextureRef { image: 0, ..*tb }
            }
            _ => false,
        };
        textures
            && a.base_color == b.base_color
            && a.emissive == b.emissive
            && a.emissive_texture == b.emissive_texture
            && a.unlit == b.unlit
    };
    (0..materials.len())
        .map(|i| {
            let first = (0..i).find(|&j| same(&materials[j], &materials[i]));
            first.unwrap_or(i) as u32
        })
        .collect()
}

/// The geometry of one triangle for footprint-filtered texture lookups.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TexelGeometry {
    /// Unit geometric normal (zero for a degenerate triangle).
    pub normal: glam::Vec3A,
    /// UV area per surface area (m⁻²) of TEXCOORD_0 and TEXCOORD_1 (zero for degenerate
    /// UVs or a degenerate triangle).
    pub uv_area_per_m2: [f32; 2],
}

impl TexelGeometry {
    /// From the triangle's vertices and UVs.
    pub fn new(t: &Triangle, at: &TriangleAttributes) -> Self {
        let [p0, p1, p2] = t.p.map(|v| v.as_dvec3());
        let n = (p1 - p0).cross(p2 - p0);
        let area = n.length();
        let density = |uv: &[Vec2; 3]| {
            let [a, b, c] = uv.map(|v| v.as_dvec2());
            let d = (b - a).perp_dot(c - a).abs() / area;
            if d.is_finite() { d as f32 } else { 0.0 }
        };
        Self {
            normal: if area > 0.0 && area.is_finite() {
                glam::Vec3A::from((n / area).as_vec3())
            } else {
                glam::Vec3A::ZERO
            },
            uv_area_per_m2: [density(&at.uv0), density(&at.uv1)],
        }
    }
}

impl Scene {
    /// Builds a scene (and its BVH) from parts. `attributes` must match `triangles`.
    pub fn new(
        triangles: Vec<Triangle>,
        attributes: Vec<TriangleAttributes>,
        materials: Vec<Material>,
        images: Vec<Image>,
        lights: Vec<Light>,
        ambient: Option<Vec3>,
    ) -> Self {
        assert_eq!(
            triangles.len(),
            attributes.len(),
            "one attribute record per triangle"
        );
        let accel = Accel::build(&triangles);
        let texel_geometry = triangles
            .iter()
            .zip(&attributes)
            .map(|(t, a)| TexelGeometry::new(t, a))
            .collect();
        let (ambient_radiance, ambient_source) = match ambient {
            Some(a) => (a, AmbientSource::Scene),
            None if lights.is_empty() => (Vec3::ONE, AmbientSource::Default),
            None => (Vec3::ZERO, AmbientSource::Default),
        };
        let shading_classes = shading_classes(&materials, &images);
        Self {
            shading_classes,
            triangles,
            attributes,
            materials,
            images,
            lights,
            ambient_radiance,
            ambient_source,
            cameras: Vec::new(),
            bounds: accel.bounds(),
            accel,
            texel_geometry,
        }
    }

    /// The shading class of material `material`: the first material (by index) that shades
    /// the same way but for the image of its base-colour texture, both images 8-bit sRGB
    /// (name aside, every other field equal). The lanes of a packet on materials of one class
    /// are shaded together, each with its own image
    /// ([`crate::texture::TextureRef::sample_packet_lanes`]).
    pub fn shading_class(&self, material: usize) -> u32 {
        self.shading_classes[material]
    }

    /// Overrides the ambient radiance (render option).
    pub fn set_ambient(&mut self, radiance: Vec3) {
        self.ambient_radiance = radiance;
        self.ambient_source = AmbientSource::Option;
    }

    /// A distance used to offset secondary rays from surfaces (m): 1e-6 of the scene's size,
    /// at least 1 nm.
    pub fn ray_epsilon(&self) -> f64 {
        let (lo, hi) = self.bounds;
        let ext = if lo.is_finite() && hi.is_finite() {
            (hi - lo).length() as f64 + hi.abs().max(lo.abs()).length() as f64
        } else {
            1.0
        };
        (ext * 1e-6).max(1e-9)
    }
}
