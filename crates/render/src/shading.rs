//! Shading: diffuse (Lambertian) and unlit surfaces, emission, direct lighting from
//! KHR_lights_punctual lights with shadow rays, and a uniform ambient dome (unoccluded).
//!
//! Radiometry is linear, in the scene's radiance units: a white diffuse surface under an
//! ambient dome of radiance L_a reflects radiance L_a; an unlit surface emits its base colour.
//! Surfaces are two-sided.

use crate::bvh::Hit;
use crate::scene::{LightKind, Scene};
use glam::{DVec3, Vec3, Vec3A, Vec4};

/// Shading settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShadingSettings {
    /// Radiance of camera rays that hit nothing (linear RGB).
    pub background: Vec3,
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

/// Interpolates the surface at `hit` for a ray with direction `d`.
pub fn surface_at(scene: &Scene, o: DVec3, d: DVec3, hit: &Hit) -> SurfacePoint {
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
    let (base, emitted) = material_at(scene, hit.triangle, b1 as f32, b2 as f32);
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
/// [`crate::texture::TextureRef::sample`]).
#[inline(always)]
pub fn material_at(scene: &Scene, tri: usize, b1: f32, b2: f32) -> (Vec4, Vec3) {
    let at = &scene.attributes[tri];
    let b0 = 1.0 - b1 - b2;
    let m = &scene.materials[at.material as usize];
    // A function rather than a closure, so that it is inlined into the AVX2 loop as well.
    #[inline(always)]
    fn sample(
        scene: &Scene,
        at: &crate::scene::TriangleAttributes,
        (b0, b1, b2): (f32, f32, f32),
        t: &Option<crate::texture::TextureRef>,
    ) -> Vec4 {
        match t {
            Some(t) => {
                let v = if t.tex_coord == 0 { &at.uv0 } else { &at.uv1 };
                let uv = v[0] * b0 + v[1] * b1 + v[2] * b2;
                t.sample(&scene.images[t.image], uv)
            }
            None => Vec4::ONE,
        }
    }
    let vcol = at.colors[0] * b0 + at.colors[1] * b1 + at.colors[2] * b2;
    let base = m.base_color * vcol * sample(scene, at, (b0, b1, b2), &m.base_color_texture);
    let emitted = if m.emissive == Vec3::ZERO {
        Vec3::ZERO
    } else {
        m.emissive * sample(scene, at, (b0, b1, b2), &m.emissive_texture).truncate()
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

/// Radiance along a camera ray (o, d).
#[inline]
pub fn radiance(scene: &Scene, settings: &ShadingSettings, o: DVec3, d: DVec3) -> Vec3 {
    match scene.accel.closest(o, d, 0.0, f64::INFINITY) {
        Some(hit) => shade(scene, &surface_at(scene, o, d, &hit)),
        None => settings.background,
    }
}

/// Radiance along a camera ray (o, d unit) in f32: traversal, intersection and surface
/// attributes in f32 ([`crate::bvh::Accel::closest_f32`]). Without punctual lights the
/// outgoing radiance needs no geometry (emission + albedo × ambient, or the unlit colour);
/// with lights the ray is traced again in f64 and shaded with shadow rays ([`radiance`]),
/// so shadow-ray offsets keep their f64 margins.
#[inline(always)]
pub fn radiance_f32(scene: &Scene, settings: &ShadingSettings, o: Vec3A, d: Vec3A) -> Vec3 {
    if !scene.lights.is_empty() {
        return radiance(scene, settings, o.as_dvec3(), d.as_dvec3().normalize());
    }
    match scene.accel.closest_f32(o, d) {
        Some(hit) => {
            let tri = hit.triangle as usize;
            let (base, emitted) = material_at(scene, tri, hit.b1, hit.b2);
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
