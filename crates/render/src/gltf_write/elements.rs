//! The typed glTF elements a [`super::GltfDocument`] is built from, each with the JSON object
//! it becomes. Optional fields are written only when set; glTF's defaults apply otherwise.

use serde_json::{Map, Value, json};

/// `bufferView.target`: what a view of the buffer holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BufferTarget {
    /// Vertex attributes (`ARRAY_BUFFER`, 34962).
    ArrayBuffer,
    /// Vertex indices (`ELEMENT_ARRAY_BUFFER`, 34963).
    ElementArrayBuffer,
}

impl BufferTarget {
    /// The glTF enum value.
    pub fn code(self) -> u32 {
        match self {
            Self::ArrayBuffer => 34962,
            Self::ElementArrayBuffer => 34963,
        }
    }
}

/// `accessor.componentType`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ComponentType {
    /// `UNSIGNED_SHORT` (5123).
    U16,
    /// `UNSIGNED_INT` (5125).
    U32,
    /// `FLOAT` (5126).
    F32,
}

impl ComponentType {
    /// The glTF enum value.
    pub fn code(self) -> u32 {
        match self {
            Self::U16 => 5123,
            Self::U32 => 5125,
            Self::F32 => 5126,
        }
    }
}

/// `accessor.type`: how many components one element has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AccessorType {
    /// One component.
    Scalar,
    /// Two components.
    Vec2,
    /// Three components.
    Vec3,
    /// Four components.
    Vec4,
}

impl AccessorType {
    /// The glTF name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Scalar => "SCALAR",
            Self::Vec2 => "VEC2",
            Self::Vec3 => "VEC3",
            Self::Vec4 => "VEC4",
        }
    }

    /// Components per element.
    pub fn components(self) -> usize {
        match self {
            Self::Scalar => 1,
            Self::Vec2 => 2,
            Self::Vec3 => 3,
            Self::Vec4 => 4,
        }
    }
}

/// An accessor: typed elements in a buffer view.
#[derive(Debug, Clone, PartialEq)]
pub struct Accessor {
    /// Index of the buffer view.
    pub buffer_view: usize,
    /// Component type.
    pub component_type: ComponentType,
    /// Number of elements.
    pub count: usize,
    /// Element type.
    pub kind: AccessorType,
    /// Per-component minimum and maximum (required for POSITION), in the data's units.
    pub bounds: Option<(Vec<f64>, Vec<f64>)>,
}

impl Accessor {
    pub(super) fn to_json(&self) -> Value {
        let mut v = json!({
            "bufferView": self.buffer_view,
            "componentType": self.component_type.code(),
            "count": self.count,
            "type": self.kind.name(),
        });
        if let Some((lo, hi)) = &self.bounds {
            v["min"] = json!(lo);
            v["max"] = json!(hi);
        }
        v
    }
}

/// `primitive.mode`: how the indices form primitives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PrimitiveMode {
    /// `POINTS` (0).
    Points,
    /// `LINES` (1).
    Lines,
    /// `LINE_LOOP` (2).
    LineLoop,
    /// `LINE_STRIP` (3).
    LineStrip,
    /// `TRIANGLES` (4), glTF's default.
    Triangles,
    /// `TRIANGLE_STRIP` (5).
    TriangleStrip,
    /// `TRIANGLE_FAN` (6).
    TriangleFan,
}

impl PrimitiveMode {
    /// The glTF enum value.
    pub fn code(self) -> u32 {
        match self {
            Self::Points => 0,
            Self::Lines => 1,
            Self::LineLoop => 2,
            Self::LineStrip => 3,
            Self::Triangles => 4,
            Self::TriangleStrip => 5,
            Self::TriangleFan => 6,
        }
    }
}

/// The vertex attributes of a primitive (accessor indices).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Attributes {
    /// `POSITION` (VEC3 f32, m).
    pub position: usize,
    /// `NORMAL` (VEC3 f32, unit).
    pub normal: Option<usize>,
    /// `TEXCOORD_0` (VEC2 f32; (0, 0) is the image's top-left corner).
    pub texcoord_0: Option<usize>,
}

/// One primitive of a mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Primitive {
    /// Vertex attributes.
    pub attributes: Attributes,
    /// Accessor of the indices; `None`: the vertices in order.
    pub indices: Option<usize>,
    /// Material index; `None`: glTF's default material.
    pub material: Option<usize>,
    /// Mode, written explicitly when set (glTF's default is triangles).
    pub mode: Option<PrimitiveMode>,
}

impl Primitive {
    fn to_json(self) -> Value {
        let a = self.attributes;
        let mut attributes = json!({ "POSITION": a.position });
        if let Some(n) = a.normal {
            attributes["NORMAL"] = json!(n);
        }
        if let Some(t) = a.texcoord_0 {
            attributes["TEXCOORD_0"] = json!(t);
        }
        let mut v = json!({ "attributes": attributes });
        if let Some(i) = self.indices {
            v["indices"] = json!(i);
        }
        if let Some(m) = self.material {
            v["material"] = json!(m);
        }
        if let Some(m) = self.mode {
            v["mode"] = json!(m.code());
        }
        v
    }
}

/// A mesh: named primitives.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Mesh {
    /// Name.
    pub name: String,
    /// Its primitives.
    pub primitives: Vec<Primitive>,
}

impl Mesh {
    pub(super) fn to_json(&self) -> Value {
        let primitives: Vec<Value> = self.primitives.iter().map(|p| p.to_json()).collect();
        json!({ "name": self.name, "primitives": primitives })
    }
}

/// A metallic-roughness material.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Material {
    /// Name, if any.
    pub name: Option<String>,
    /// Linear base colour factor (RGBA).
    pub base_color_factor: Option<[f64; 4]>,
    /// Texture index of the base colour (sRGB), read with `TEXCOORD_0`.
    pub base_color_texture: Option<usize>,
    /// Metalness (0 = dielectric).
    pub metallic_factor: Option<f64>,
    /// Roughness (1 = diffuse).
    pub roughness_factor: Option<f64>,
    /// `doubleSided: true` (written only when set).
    pub double_sided: bool,
    /// KHR_materials_unlit (the base colour is the outgoing radiance).
    pub unlit: bool,
}

impl Material {
    /// A diffuse material (metallic 0, roughness 1) without colour or texture.
    pub fn diffuse(name: Option<&str>) -> Self {
        Self {
            name: name.map(str::to_owned),
            metallic_factor: Some(0.0),
            roughness_factor: Some(1.0),
            ..Self::default()
        }
    }

    pub(super) fn to_json(&self) -> Value {
        let mut pbr = json!({});
        if let Some(c) = self.base_color_factor {
            pbr["baseColorFactor"] = json!(c);
        }
        if let Some(t) = self.base_color_texture {
            pbr["baseColorTexture"] = json!({ "index": t });
        }
        if let Some(m) = self.metallic_factor {
            pbr["metallicFactor"] = json!(m);
        }
        if let Some(r) = self.roughness_factor {
            pbr["roughnessFactor"] = json!(r);
        }
        let mut v = json!({ "pbrMetallicRoughness": pbr });
        if let Some(n) = &self.name {
            v["name"] = json!(n);
        }
        if self.double_sided {
            v["doubleSided"] = json!(true);
        }
        if self.unlit {
            v["extensions"] = json!({ "KHR_materials_unlit": {} });
        }
        v
    }
}

/// A texture filter (`magFilter`, `minFilter` without mipmaps).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Filter {
    /// `NEAREST` (9728).
    Nearest,
    /// `LINEAR` (9729).
    Linear,
}

impl Filter {
    /// The glTF enum value.
    pub fn code(self) -> u32 {
        match self {
            Self::Nearest => 9728,
            Self::Linear => 9729,
        }
    }
}

/// A texture wrapping mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WrapMode {
    /// `CLAMP_TO_EDGE` (33071).
    ClampToEdge,
    /// `MIRRORED_REPEAT` (33648).
    MirroredRepeat,
    /// `REPEAT` (10497).
    Repeat,
}

impl WrapMode {
    /// The glTF enum value.
    pub fn code(self) -> u32 {
        match self {
            Self::ClampToEdge => 33071,
            Self::MirroredRepeat => 33648,
            Self::Repeat => 10497,
        }
    }
}

/// A texture sampler.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sampler {
    /// Magnification filter; `None`: the viewer's choice.
    pub mag_filter: Option<Filter>,
    /// Minification filter; `None`: the viewer's choice (the renderer then uses mipmaps).
    pub min_filter: Option<Filter>,
    /// Wrapping along u.
    pub wrap_s: WrapMode,
    /// Wrapping along v.
    pub wrap_t: WrapMode,
}

impl Sampler {
    pub(super) fn to_json(self) -> Value {
        let mut v = json!({ "wrapS": self.wrap_s.code(), "wrapT": self.wrap_t.code() });
        if let Some(f) = self.mag_filter {
            v["magFilter"] = json!(f.code());
        }
        if let Some(f) = self.min_filter {
            v["minFilter"] = json!(f.code());
        }
        v
    }
}

/// An image given by a URI (a file next to the `.gltf`, or a `data:` URI).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    /// Name, if any.
    pub name: Option<String>,
    /// The URI.
    pub uri: String,
    /// MIME type (`image/png`, `image/jpeg`), if written.
    pub mime_type: Option<String>,
}

impl Image {
    /// PNG bytes embedded as a `data:image/png;base64,` URI (no name, no MIME type field).
    pub fn embedded_png(png: &[u8]) -> Self {
        Self {
            name: None,
            uri: format!("data:image/png;base64,{}", crate::uri::encode_base64(png)),
            mime_type: None,
        }
    }

    pub(super) fn to_json(&self) -> Value {
        let mut v = json!({ "uri": self.uri });
        if let Some(n) = &self.name {
            v["name"] = json!(n);
        }
        if let Some(m) = &self.mime_type {
            v["mimeType"] = json!(m);
        }
        v
    }
}

/// A texture: an image and how it is sampled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Texture {
    /// Image index.
    pub source: usize,
    /// Sampler index; `None`: repeat wrapping, the viewer's filters.
    pub sampler: Option<usize>,
}

impl Texture {
    pub(super) fn to_json(self) -> Value {
        let mut v = json!({ "source": self.source });
        if let Some(s) = self.sampler {
            v["sampler"] = json!(s);
        }
        v
    }
}

/// A node of the hierarchy.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Node {
    /// Name.
    pub name: String,
    /// Mesh index.
    pub mesh: Option<usize>,
    /// Translation (m).
    pub translation: Option<[f64; 3]>,
    /// Rotation (unit quaternion x, y, z, w).
    pub rotation: Option<[f64; 4]>,
    /// Scale per axis.
    pub scale: Option<[f64; 3]>,
    /// Child node indices (written when not empty).
    pub children: Vec<usize>,
    /// KHR_lights_punctual light index.
    pub light: Option<usize>,
}

impl Node {
    /// A node with only a name.
    pub fn named(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            ..Self::default()
        }
    }

    pub(super) fn to_json(&self) -> Value {
        let mut v = Map::new();
        v.insert("name".into(), json!(self.name));
        if let Some(m) = self.mesh {
            v.insert("mesh".into(), json!(m));
        }
        if let Some(t) = self.translation {
            v.insert("translation".into(), json!(t));
        }
        if let Some(r) = self.rotation {
            v.insert("rotation".into(), json!(r));
        }
        if let Some(s) = self.scale {
            v.insert("scale".into(), json!(s));
        }
        if !self.children.is_empty() {
            v.insert("children".into(), json!(self.children));
        }
        if let Some(l) = self.light {
            v.insert(
                "extensions".into(),
                json!({ "KHR_lights_punctual": { "light": l } }),
            );
        }
        Value::Object(v)
    }
}

/// The kind of a KHR_lights_punctual light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LightKind {
    /// Isotropic point light at the node's origin; intensity in candela.
    Point,
    /// Light along the node's −Z; intensity in lux.
    Directional,
    /// A cone along the node's −Z; intensity in candela.
    Spot {
        /// Inner cone angle (rad).
        inner_cone_angle: f64,
        /// Outer cone angle (rad).
        outer_cone_angle: f64,
    },
}

/// A KHR_lights_punctual light (placed by a [`Node`] with `light` set).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    /// Its kind.
    pub kind: LightKind,
    /// Intensity (cd for point and spot lights, lx for directional ones).
    pub intensity: f64,
    /// Linear RGB colour.
    pub color: [f64; 3],
}

impl Light {
    pub(super) fn to_json(self) -> Value {
        let mut v = json!({ "intensity": self.intensity, "color": self.color });
        match self.kind {
            LightKind::Point => v["type"] = json!("point"),
            LightKind::Directional => v["type"] = json!("directional"),
            LightKind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => {
                v["type"] = json!("spot");
                v["spot"] = json!({
                    "innerConeAngle": inner_cone_angle,
                    "outerConeAngle": outer_cone_angle
                });
            }
        }
        v
    }
}
