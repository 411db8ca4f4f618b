//! Shading: diffuse (Lambertian) and unlit surfaces, emission, direct lighting from
//! KHR_lights_punctual lights with shadow rays, and a uniform ambient dome (unoccluded).
//!
//! Radiometry is linear, in the scene's radiance units: a white diffuse surface under an
//! ambient dome of radiance L_a reflects radiance L_a; an unlit surface emits its base colour.
//! Surfaces are two-sided.

// Lane loops index several arrays by the lane on purpose (the form LLVM vectorises).
#![allow(clippy::needless_range_loop)]

use crate::bvh::Hit;
use crate::packet::{PACKET_SIZE, PacketHits, PerRay};
use crate::scene::{LightKind, Scene};
use glam::{DVec3, Vec3, Vec3A, Vec4};
use lcdepth_optics::system::SensorRayCoefficients;

/// Shading settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShadingSettings {
    /// Radiance of camera rays that hit nothing (linear RGB).
    pub background: Vec3,
    /// How camera samples filter textures.
    pub texture_filter: TextureFilter,
}

/// How camera samples look up textures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum TextureFilter {
    /// Each sample filters the texture over its share of what the pixel sees through the
    /// stop (see [`Footprint`]), from the mip pyramid, where the glTF sampler allows
    /// mipmaps. Far less Monte-Carlo noise in blurred regions; in focus the share is below a
    /// texel and the lookup is the point lookup.
    #[default]
    Footprint,
    /// Bilinear (or nearest) point lookups of the full-resolution texture.
    Point,
}

/// The camera constants of the per-sample texture footprint (see [`Footprint`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootprintModel {
    /// The lens map (crossing of a camera ray with a plane at depth z).
    pub coefficients: SensorRayCoefficients,
    /// The camera's optical axis (+z of the camera frame) in world space.
    pub axis: Vec3A,
    /// Pixel pitch (m).
    pub pitch_m: f32,
    /// Stop diameter (m); zero for pinhole rays.
    pub stop_diameter_m: f32,
}

impl FootprintModel {
    /// [`Footprint::area_m2`] from components, for a sample of LC power `p_lc_dpt` and share
    /// `inv_share` (dot products summed x, y, z in order, as `Vec3A::dot`).
    #[inline(always)]
    fn share_m2(&self, t: f32, d: [f32; 3], n: [f32; 3], p_lc_dpt: f32, inv_share: f32) -> f32 {
        let dot = |a: [f32; 3], b: [f32; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let z = self.coefficients.lc_to_main_m as f32 + t * dot(d, self.axis.to_array());
        let area = self.coefficients.pixel_footprint_area_f32(
            z,
            p_lc_dpt,
            self.pitch_m,
            self.stop_diameter_m,
        );
        let cos = dot(n, d).abs().max(0.05);
        area * inv_share / cos
    }
}

/// The footprints of the [`PACKET_SIZE`] samples of a packet ([`Footprint`] per lane).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PacketFootprints {
    /// Camera constants.
    pub model: FootprintModel,
    /// `1/n`: each sample's share of the domain.
    pub inv_share: f32,
    /// Each sample's LC power (m⁻¹).
    pub p_lc_dpt: PerRay<f32>,
    /// Each sample's uniform number for the mip-level choice.
    pub level_u: PerRay<f32>,
}

impl PacketFootprints {
    /// Lane `k` as one footprint.
    #[inline(always)]
    pub fn lane(&self, k: usize) -> Footprint {
        Footprint {
            model: self.model,
            p_lc_dpt: self.p_lc_dpt[k],
            inv_share: self.inv_share,
            level_u: self.level_u[k],
        }
    }
}

/// The footprint of one camera sample, for texture filtering: of the region a pixel sees
/// through the stop on a surface, the share that belongs to one of its `n` samples.
///
/// At depth z the pixel × stop domain maps onto the plane z as a square (the pixel) swept by
/// a disk (the stop, the object-space blur), of area
/// [`SensorRayCoefficients::pixel_footprint_area_f32`]. On a surface whose normal makes angle θ with the ray the area grows by `1/|cos θ|`
/// (limited to 20×). A sample's share is that area over `n`; the texture filter covers a
/// square of that area. Stratified samples each cover such a share, so filtering over it
/// averages what a sample stands for: the Monte-Carlo variance from texture detail falls,
/// and the image is blurred by no more than about one stratum (≤ 1/√n of the pixel in focus).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// Camera constants.
    pub model: FootprintModel,
    /// The sample's LC power (m⁻¹).
    pub p_lc_dpt: f32,
    /// `1/n`: the sample's share of the domain.
    pub inv_share: f32,
    /// A uniform number in [0, 1) of the sample that picks the mip level
    /// ([`crate::texture::TextureRef::sample_footprint`]).
    pub level_u: f32,
}

impl Footprint {
    /// The sample's share of surface area (m²) at the hit at distance `t` along the unit
    /// direction `d`, on a triangle with unit normal `n` (the filter covers a square of
    /// this area).
    #[inline(always)]
    pub fn area_m2(&self, t: f32, d: Vec3A, n: Vec3A) -> f32 {
        self.model
            .share_m2(t, d.to_array(), n.to_array(), self.p_lc_dpt, self.inv_share)
    }

    /// The texture lookup of this sample at a hit (see [`Self::area_m2`]).
    #[inline(always)]
    pub fn lookup(&self, t: f32, d: Vec3A, n: Vec3A) -> TexelLookup {
        TexelLookup {
            share_m2: self.area_m2(t, d, n),
            level_u: self.level_u,
        }
    }
}

/// How one texture lookup is filtered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TexelLookup {
    /// The sample's share of surface (m², see [`Footprint::area_m2`]); 0: a point lookup.
    pub share_m2: f32,
    /// The sample's uniform number for the mip-level choice.
    pub level_u: f32,
}

impl TexelLookup {
    /// A point lookup.
    pub const POINT: Self = Self {
        share_m2: 0.0,
        level_u: 0.0,
    };
}

/// Surface attributes interpolated at a hit.
#[derive(Debug, Clone, Copy)]
pub struct SurfacePoint {
    /// World position (m).
    pub p: DVec3,
    /// Geometric normal, facing the incoming ray.
    pub ng: DVec3,
    /// Shading normal, facing the incoming ray.
    pub ns: DVec3,
    /// Base colour (linear RGBA) including texture and vertex colour.
    pub base: Vec4,
    /// Emitted radiance.
    pub emitted: Vec3,
    /// Unlit material.
    pub unlit: bool,
}

/// Interpolates the surface at `hit` for a ray with direction `d`; textures are filtered
/// over the sample's footprint `fp` (point lookups for `None`).
pub fn surface_at(
    scene: &Scene,
    o: DVec3,
    d: DVec3,
    hit: &Hit,
    fp: Option<&Footprint>,
) -> SurfacePoint {
    let tri = &scene.triangles[hit.triangle];
    let at = &scene.attributes[hit.triangle];
    let (b1, b2) = (hit.b1, hit.b2);
    let b0 = 1.0 - b1 - b2;
    let p = o + d * hit.t;
    let [p0, p1, p2] = tri.p.map(|v| v.as_dvec3());
    let mut ng = (p1 - p0).cross(p2 - p0).normalize();
    if ng.dot(d) > 0.0 {
        ng = -ng;
    }
    let mut ns = match at.normals {
        Some(n) => {
            (n[0].as_dvec3() * b0 + n[1].as_dvec3() * b1 + n[2].as_dvec3() * b2).normalize_or_zero()
        }
        None => ng,
    };
    if ns == DVec3::ZERO {
        ns = ng;
    }
    if ns.dot(ng) < 0.0 {
        ns = -ns;
    }
    let lookup = fp.map_or(TexelLookup::POINT, |f| {
        f.lookup(
            hit.t as f32,
            d.as_vec3a(),
            scene.texel_geometry[hit.triangle].normal,
        )
    });
    let (base, emitted) = material_at(scene, hit.triangle, b1 as f32, b2 as f32, lookup);
    let m = &scene.materials[at.material as usize];
    SurfacePoint {
        p,
        ng,
        ns,
        base,
        emitted,
        unlit: m.unlit,
    }
}

/// Base colour (linear RGBA: factor × vertex colour × texture) and emitted radiance of
/// triangle `tri` at barycentrics (b1, b2), in f32 (texture coordinates in f32: see
/// [`crate::texture::TextureRef::sample`]); textures filtered as `lookup` says.
#[inline(always)]
pub fn material_at(
    scene: &Scene,
    tri: usize,
    b1: f32,
    b2: f32,
    lookup: TexelLookup,
) -> (Vec4, Vec3) {
    let at = &scene.attributes[tri];
    let b0 = 1.0 - b1 - b2;
    let m = &scene.materials[at.material as usize];
    // A function rather than a closure, so that it is inlined into the AVX2 loop as well.
    #[inline(always)]
    fn sample(
        scene: &Scene,
        (tri, at): (usize, &crate::scene::TriangleAttributes),
        (b0, b1, b2): (f32, f32, f32),
        t: &Option<crate::texture::TextureRef>,
        lookup: TexelLookup,
    ) -> Vec4 {
        match t {
            Some(t) => {
                let set = (t.tex_coord != 0) as usize;
                let v = if set == 0 { &at.uv0 } else { &at.uv1 };
                let uv = v[0] * b0 + v[1] * b1 + v[2] * b2;
                let img = &scene.images[t.image];
                if lookup.share_m2 > 0.0 && t.mipmaps {
                    let texels = lookup.share_m2
                        * scene.texel_geometry[tri].uv_area_per_m2[set]
                        * t.texels_per_uv_area(img);
                    t.sample_footprint(img, uv, texels, lookup.level_u)
                } else {
                    t.sample(img, uv)
                }
            }
            None => Vec4::ONE,
        }
    }
    let vcol = at.colors[0] * b0 + at.colors[1] * b1 + at.colors[2] * b2;
    let b = (b0, b1, b2);
    let base = m.base_color * vcol * sample(scene, (tri, at), b, &m.base_color_texture, lookup);
    let emitted = if m.emissive == Vec3::ZERO {
        Vec3::ZERO
    } else {
        m.emissive * sample(scene, (tri, at), b, &m.emissive_texture, lookup).truncate()
    };
    (base, emitted)
}

/// Outgoing radiance towards the camera at a surface point (linear RGB).
pub fn shade(scene: &Scene, s: &SurfacePoint) -> Vec3 {
    let albedo = s.base.truncate();
    if s.unlit {
        return albedo + s.emitted;
    }
    let mut l = s.emitted + albedo * scene.ambient_radiance;
    if scene.lights.is_empty() {
        return l;
    }
    let eps = scene.ray_epsilon();
    let origin = s.p + s.ng * eps;
    let mut irradiance = DVec3::ZERO;
    for light in &scene.lights {
        let (wi, dist, mut e) = match light.kind {
            LightKind::Directional { direction } => (-direction, f64::INFINITY, light.intensity),
            LightKind::Point { position } | LightKind::Spot { position, .. } => {
                let v = position - s.p;
                let d2 = v.length_squared();
                let dist = d2.sqrt();
                let mut e = light.intensity / d2;
                if let Some(r) = light.range {
                    // The extension's recommended window: clamp(1 − (d/range)⁴, 0, 1) / d².
                    e *= (1.0 - (dist / r).powi(4)).clamp(0.0, 1.0);
                }
                (v / dist, dist, e)
            }
        };
        if let LightKind::Spot {
            direction,
            cos_inner,
            cos_outer,
            ..
        } = light.kind
        {
            let cd = direction.dot(-wi);
            let span = (cos_inner - cos_outer).max(1e-3);
            let a = ((cd - cos_outer) / span).clamp(0.0, 1.0);
            e *= a * a;
        }
        let cos = s.ns.dot(wi);
        if cos <= 0.0 || s.ng.dot(wi) <= 0.0 || e == DVec3::ZERO {
            continue;
        }
        let tmax = if dist.is_finite() {
            dist - 2.0 * eps
        } else {
            f64::MAX
        };
        if scene.accel.occluded(origin, wi, 0.0, tmax) {
            continue;
        }
        irradiance += e * cos;
    }
    // Lambertian BRDF albedo/π.
    l += albedo * (irradiance / std::f64::consts::PI).as_vec3();
    l
}

/// Radiance along a camera ray (o, d), textures filtered over the footprint `fp` if the
/// settings ask for it.
#[inline]
pub fn radiance(
    scene: &Scene,
    settings: &ShadingSettings,
    o: DVec3,
    d: DVec3,
    fp: Option<&Footprint>,
) -> Vec3 {
    let fp = fp.filter(|_| settings.texture_filter == TextureFilter::Footprint);
    match scene.accel.closest(o, d, 0.0, f64::INFINITY) {
        Some(hit) => shade(scene, &surface_at(scene, o, d, &hit, fp)),
        None => settings.background,
    }
}

/// Radiance along a camera ray (o, d unit) in f32: traversal, intersection and surface
/// attributes in f32 ([`crate::bvh::Accel::closest_f32`]). Without punctual lights the
/// outgoing radiance needs no geometry (emission + albedo × ambient, or the unlit colour);
/// with lights the ray is traced again in f64 and shaded with shadow rays ([`radiance`]),
/// so shadow-ray offsets keep their f64 margins.
#[inline(always)]
pub fn radiance_f32(
    scene: &Scene,
    settings: &ShadingSettings,
    o: Vec3A,
    d: Vec3A,
    fp: Option<&Footprint>,
) -> Vec3 {
    if !scene.lights.is_empty() {
        return radiance(scene, settings, o.as_dvec3(), d.as_dvec3().normalize(), fp);
    }
    shade_hit_f32(scene, settings, scene.accel.closest_f32(o, d), d, fp)
}

/// The radiance [`radiance_f32`] gives a ray with direction `d` whose closest hit is `hit`,
/// in a scene without punctual lights.
#[inline(always)]
pub fn shade_hit_f32(
    scene: &Scene,
    settings: &ShadingSettings,
    hit: Option<crate::bvh::Hit32>,
    d: Vec3A,
    fp: Option<&Footprint>,
) -> Vec3 {
    match hit {
        Some(hit) => {
            let tri = hit.triangle as usize;
            let lookup = match fp {
                Some(f) if settings.texture_filter == TextureFilter::Footprint => {
                    f.lookup(hit.t, d, scene.texel_geometry[tri].normal)
                }
                _ => TexelLookup::POINT,
            };
            let (base, emitted) = material_at(scene, tri, hit.b1, hit.b2, lookup);
            let albedo = base.truncate();
            if scene.materials[scene.attributes[tri].material as usize].unlit {
                albedo + emitted
            } else {
                emitted + albedo * scene.ambient_radiance
            }
        }
        None => settings.background,
    }
}

/// [`shade_hit_f32`] of the [`PACKET_SIZE`] rays of a packet (directions `d[axis][lane]`, closest
/// hits `hits`, footprints `fp`), with the same value per lane. The shading runs in stages
/// over the lanes (one sample per SIMD lane, the texture lookups through
/// [`crate::texture::TextureRef::sample_packet`]), once per material among the hits: once for
/// most packets, which are the samples of one pixel.
#[inline(always)]
pub fn shade_packet(
    scene: &Scene,
    settings: &ShadingSettings,
    hits: &PacketHits,
    d: &[PerRay<f32>; 3],
    fp: &PacketFootprints,
) -> [PerRay<f32>; 3] {
    // Every lane on one triangle (most packets): one material pass, no per-lane reads.
    let first = hits.triangle[0];
    if first != u32::MAX && hits.triangle.iter().all(|&t| t == first) {
        let material = scene.attributes[first as usize].material as usize;
        let tri = [first as usize; PACKET_SIZE];
        let lanes = (&tri, true);
        return shade_material_packet(scene, settings, material, lanes, hits, d, fp, None);
    }
    let bg = settings.background.to_array();
    let mut out = [
        [bg[0]; PACKET_SIZE],
        [bg[1]; PACKET_SIZE],
        [bg[2]; PACKET_SIZE],
    ];
    // Misses keep the background.
    let mut todo = [false; PACKET_SIZE];
    for k in 0..PACKET_SIZE {
        todo[k] = hits.triangle[k] != u32::MAX;
    }
    // (Loops rather than closures or `array::from_fn` here: everything must be inlined
    // into the caller's AVX2 code.)
    while let Some(first) = todo.iter().position(|&t| t) {
        let material = scene.attributes[hits.triangle[first] as usize].material;
        let class = scene.shading_class(material as usize);
        // The lanes of this material's shading class (materials that differ only in the
        // base-colour image, each lane shaded with its own); the others shade the first
        // lane's triangle with their own coordinates (finite values, discarded).
        let mut tri = [hits.triangle[first] as usize; PACKET_SIZE];
        let mut of = [material; PACKET_SIZE];
        let mut mine = [false; PACKET_SIZE];
        for k in 0..PACKET_SIZE {
            let t = hits.triangle[k];
            if todo[k] {
                let m = scene.attributes[t as usize].material;
                if m == material || scene.shading_class(m as usize) == class {
                    (tri[k], of[k], mine[k]) = (t as usize, m, true);
                }
            }
        }
        let uniform = tri.iter().all(|&t| t == tri[0]);
        let lanes = (&tri, uniform);
        let mixed = of.iter().any(|&m| m != material).then_some(&of);
        let l = shade_material_packet(
            scene,
            settings,
            material as usize,
            lanes,
            hits,
            d,
            fp,
            mixed,
        );
        for c in 0..3 {
            for k in 0..PACKET_SIZE {
                out[c][k] = if mine[k] { l[c][k] } else { out[c][k] };
            }
        }
        for k in 0..PACKET_SIZE {
            todo[k] &= !mine[k];
        }
    }
    out
}

/// The triangles a packet's lanes are shaded on, `tri[lane]`, and whether they are all the
/// same (then each triangle's data is read once).
type PacketTriangles<'a> = (&'a PerRay<usize>, bool);

/// The lanes of [`shade_packet`] as if each hit triangle `tri[lane]`, all of material
/// `material` (or, with `lane_materials`, each of its own material of `material`'s shading
/// class, [`Scene::shading_class`]); `uniform`: all `tri` are the same. Per-lane reads
/// first, then arithmetic loops without reads (those vectorise).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn shade_material_packet(
    scene: &Scene,
    settings: &ShadingSettings,
    material: usize,
    lanes: PacketTriangles,
    hits: &PacketHits,
    d: &[PerRay<f32>; 3],
    fp: &PacketFootprints,
    lane_materials: Option<&PerRay<u32>>,
) -> [PerRay<f32>; 3] {
    let m = &scene.materials[material];
    let mut b = [[0.0f32; PACKET_SIZE]; 3];
    for k in 0..PACKET_SIZE {
        let (b1, b2) = (hits.b1[k], hits.b2[k]);
        (b[0][k], b[1][k], b[2][k]) = (1.0 - b1 - b2, b1, b2);
    }
    // The sample's share of surface (m²) where footprints are on; `None`: point lookups.
    let share = if settings.texture_filter == TextureFilter::Footprint {
        Some(surface_share_packet(scene, lanes, hits, d, fp))
    } else {
        None
    };
    let vcol = interpolate_packet(scene, lanes, &b, |at| {
        let c = &at.colors;
        [c[0].to_array(), c[1].to_array(), c[2].to_array()]
    });
    // The lanes' base-colour images where the lanes' materials differ (in that image only).
    let images = match (lane_materials, &m.base_color_texture) {
        (Some(of), Some(t)) => {
            let mut images = [t.image; PACKET_SIZE];
            for k in 0..PACKET_SIZE {
                let lane = scene.materials[of[k] as usize].base_color_texture.as_ref();
                images[k] = lane.map_or(t.image, |t| t.image);
            }
            Some(images)
        }
        _ => None,
    };
    let tex = texture_packet(
        scene,
        lanes,
        &b,
        &share,
        &fp.level_u,
        &m.base_color_texture,
        images.as_ref(),
    );
    let etex = if m.emissive != Vec3::ZERO {
        Some(texture_packet(
            scene,
            lanes,
            &b,
            &share,
            &fp.level_u,
            &m.emissive_texture,
            None,
        ))
    } else {
        None
    };
    material_radiance_packet(m, scene.ambient_radiance, &vcol, &tex, etex.as_ref())
}

/// Each lane's share of surface (m², [`FootprintModel::share_m2`]) on its triangle.
#[inline(always)]
fn surface_share_packet(
    scene: &Scene,
    (tri, uniform): PacketTriangles,
    hits: &PacketHits,
    d: &[PerRay<f32>; 3],
    fp: &PacketFootprints,
) -> PerRay<f32> {
    let mut n = [[0.0f32; PACKET_SIZE]; 3];
    for k in 0..PACKET_SIZE {
        let g = scene.texel_geometry[if uniform { tri[0] } else { tri[k] }].normal;
        (n[0][k], n[1][k], n[2][k]) = (g.x, g.y, g.z);
    }
    let mut s = [0.0f32; PACKET_SIZE];
    for k in 0..PACKET_SIZE {
        let dk = [d[0][k], d[1][k], d[2][k]];
        let nk = [n[0][k], n[1][k], n[2][k]];
        s[k] = fp
            .model
            .share_m2(hits.t[k], dk, nk, fp.p_lc_dpt[k], fp.inv_share);
    }
    s
}

/// A vertex attribute (C channels, `get` of a triangle's attributes) at the lanes'
/// barycentrics `b`: v0·b0 + v1·b1 + v2·b2 per channel.
#[inline(always)]
fn interpolate_packet<const C: usize>(
    scene: &Scene,
    (tri, uniform): PacketTriangles,
    b: &[PerRay<f32>; 3],
    get: impl Fn(&crate::scene::TriangleAttributes) -> [[f32; C]; 3],
) -> [PerRay<f32>; C] {
    let mut out = [[0.0; PACKET_SIZE]; C];
    if uniform {
        // One triangle: the same values from one read.
        let v = get(&scene.attributes[tri[0]]);
        for (c, o) in out.iter_mut().enumerate() {
            for k in 0..PACKET_SIZE {
                o[k] = v[0][c] * b[0][k] + v[1][c] * b[1][k] + v[2][c] * b[2][k];
            }
        }
        return out;
    }
    for k in 0..PACKET_SIZE {
        let v = get(&scene.attributes[tri[k]]);
        for (c, o) in out.iter_mut().enumerate() {
            o[k] = v[0][c] * b[0][k] + v[1][c] * b[1][k] + v[2][c] * b[2][k];
        }
    }
    out
}

/// The lanes' lookups of texture `t` (white without one), as `material_at` makes them: at
/// the barycentrics `b`, filtered over the lanes' shares of surface `share` (m²; `None`:
/// point lookups) with the level choices `level_u`; with `images`, lane `k` looks up
/// image `images[k]` in place of `t`'s.
#[inline(always)]
fn texture_packet(
    scene: &Scene,
    (tri, uniform): PacketTriangles,
    b: &[PerRay<f32>; 3],
    share: &Option<PerRay<f32>>,
    level_u: &PerRay<f32>,
    t: &Option<crate::texture::TextureRef>,
    images: Option<&PerRay<usize>>,
) -> [PerRay<f32>; 4] {
    let Some(t) = t else {
        return [[1.0; PACKET_SIZE]; 4];
    };
    let set = (t.tex_coord != 0) as usize;
    let uv = interpolate_packet(scene, (tri, uniform), b, |at| {
        let v = if set == 0 { &at.uv0 } else { &at.uv1 };
        [v[0].to_array(), v[1].to_array(), v[2].to_array()]
    });
    let img = &scene.images[t.image];
    match share {
        Some(s) => {
            let mut per_uv = [t.texels_per_uv_area(img); PACKET_SIZE];
            if let Some(images) = images {
                for k in 0..PACKET_SIZE {
                    per_uv[k] = t.texels_per_uv_area(&scene.images[images[k]]);
                }
            }
            let mut uv_area = [scene.texel_geometry[tri[0]].uv_area_per_m2[set]; PACKET_SIZE];
            if !uniform {
                for k in 0..PACKET_SIZE {
                    uv_area[k] = scene.texel_geometry[tri[k]].uv_area_per_m2[set];
                }
            }
            let mut texels = [0.0f32; PACKET_SIZE];
            for k in 0..PACKET_SIZE {
                // (share × UV area per m²) × texels per UV area, as `material_at`.
                texels[k] = s[k] * uv_area[k] * per_uv[k];
            }
            match images {
                Some(i) => t.sample_packet_lanes(&scene.images, i, &uv, Some(&texels), level_u),
                None => t.sample_packet(img, &uv, Some(&texels), level_u),
            }
        }
        None => match images {
            Some(i) => t.sample_packet_lanes(&scene.images, i, &uv, None, level_u),
            None => t.sample_packet(img, &uv, None, level_u),
        },
    }
}

/// The radiance of material `m` per lane from its vertex colours `vcol` (RGBA), base-colour texture
/// `tex` and emissive texture `etex` (`None`: no emission), as `material_at` and
/// `shade_hit_f32` combine them: factor × vertex colour × texture, then emission + albedo ×
/// `ambient` (or the unlit colour).
#[inline(always)]
fn material_radiance_packet(
    m: &crate::scene::Material,
    ambient: Vec3,
    vcol: &[PerRay<f32>; 4],
    tex: &[PerRay<f32>; 4],
    etex: Option<&[PerRay<f32>; 4]>,
) -> [PerRay<f32>; 3] {
    let (bc, em, amb) = (
        m.base_color.to_array(),
        m.emissive.to_array(),
        ambient.to_array(),
    );
    let mut out = [[0.0f32; PACKET_SIZE]; 3];
    for (c, o) in out.iter_mut().enumerate() {
        for k in 0..PACKET_SIZE {
            let albedo = bc[c] * vcol[c][k] * tex[c][k];
            let e = match etex {
                Some(etex) => em[c] * etex[c][k],
                None => 0.0,
            };
            o[k] = if m.unlit {
                albedo + e
            } else {
                e + albedo * amb[c]
            };
        }
    }
    out
}
