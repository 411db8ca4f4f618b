//! Ray–scene intersection: an obvhs compressed-wide BVH (CWBVH) built once per scene, with
//! a brute-force reference for tests. Focus changes only change camera rays, never the BVH.

use crate::packet::PacketBvh;
use crate::scene::Triangle;
use glam::{DVec3, Vec3, Vec3A};
use obvhs::{
    BvhBuildParams,
    cwbvh::{CwBvh, builder::build_cwbvh_from_tris},
    ray::{Ray, RayHit},
    triangle::Triangle as BvhTriangle,
};
use std::time::Duration;

/// The closest hit of a ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Index of the triangle in the scene's order.
    pub triangle: usize,
    /// Ray parameter (distance along the unit direction, m), recomputed in f64.
    pub t: f64,
    /// Barycentric coordinates of the hit (weights of vertices 1 and 2).
    pub b1: f64,
    /// See `b1`.
    pub b2: f64,
}

/// The closest hit of a camera ray, in f32 ([`Accel::closest_f32`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit32 {
    /// Index of the triangle in the scene's order.
    pub triangle: u32,
    /// Ray parameter (distance along the unit direction, m).
    pub t: f32,
    /// Barycentric coordinates of the hit (weights of vertices 1 and 2).
    pub b1: f32,
    /// See `b1`.
    pub b2: f32,
}

/// A triangle prepared for f32 Möller–Trumbore: a vertex and the two edges from it.
#[derive(Debug, Clone, Copy)]
struct Tri32 {
    v0: Vec3A,
    e1: Vec3A,
    e2: Vec3A,
}

/// The acceleration structure.
#[derive(Debug)]
pub struct Accel {
    bvh: Option<CwBvh>,
    /// Scene index of each BVH-order triangle.
    order: Vec<u32>,
    /// Scene-order triangles in f64, for the exact hit recomputation.
    tris64: Vec<[DVec3; 3]>,
    /// BVH-order triangles for the f32 path.
    tris32: Vec<Tri32>,
    /// The 4-wide BVH of the packet path ([`Accel::closest_f32_packet`]).
    packet: PacketBvh,
    /// Axis-aligned bounds of all triangles (min, max; +∞/−∞ without triangles).
    bounds: (Vec3, Vec3),
    /// Length of the bounds' diagonal (m), for [`traversal_rays`].
    extent: f32,
}

/// The rays obvhs's traversal runs for the ray (o, d), as origins and one direction. obvhs
/// replaces a zero direction component by a slope of ±2⁻²³ (`safe_inverse`) but picks the
/// child order from `d < 0`, which disagree for −0: such rays were culled. So the direction is
/// `d + 0` (−0 → +0). A ray with a zero component that lies in a box's face plane can still be
/// culled by that slope, so it is traversed from `o` moved by ±δ along each such axis, every
/// sign combination (2 or 4 origins), with δ = 2⁻²⁰·(|o_k| + `extent`) (`extent`: the size of
/// the scene's bounds): moving along an axis the ray does not travel in leaves its t
/// unchanged, and a box the ray touches contains one of the moved rays as long as the slope's
/// drift 2⁻²³·t stays below δ (t up to 8× the scene's size plus |o_k|) and the box is wider
/// than δ across the ray. Only culling uses the moved rays; every candidate is intersected
/// with the true ray, so the union of their candidates gives the true closest hit.
#[inline(always)]
fn traversal_rays(o: Vec3A, d: Vec3A, extent: f32) -> ([Vec3A; 4], usize, Vec3A) {
    let d = d + Vec3A::ZERO;
    let zero = [d.x == 0.0, d.y == 0.0, d.z == 0.0];
    let n_zero = zero.iter().filter(|&&z| z).count();
    if n_zero == 0 || n_zero == 3 {
        return ([o; 4], 1, d);
    }
    let mut out = [o; 4];
    let mut n = 1;
    for (k, &z) in zero.iter().enumerate() {
        if z {
            let delta = (o[k].abs() + extent) * (1.0 / 1_048_576.0);
            for j in 0..n {
                out[j + n] = out[j];
                out[j][k] += delta;
                out[j + n][k] -= delta;
            }
            n *= 2;
        }
    }
    (out, n, d)
}

/// The scene's triangles as obvhs builds them.
pub(crate) fn bvh_triangles(triangles: &[Triangle]) -> Vec<BvhTriangle> {
    triangles
        .iter()
        .map(|t| BvhTriangle {
            v0: t.p[0].into(),
            v1: t.p[1].into(),
            v2: t.p[2].into(),
        })
        .collect()
}

/// Möller–Trumbore in f32, two-sided: (t, b1, b2) with 0 < t < tmax, or `None`.
#[inline(always)]
fn intersect_f32(o: Vec3A, d: Vec3A, tri: &Tri32, tmax: f32) -> Option<(f32, f32, f32)> {
    let pv = d.cross(tri.e2);
    let det = tri.e1.dot(pv);
    if det == 0.0 {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - tri.v0;
    let b1 = s.dot(pv) * inv;
    let q = s.cross(tri.e1);
    let b2 = d.dot(q) * inv;
    let t = tri.e2.dot(q) * inv;
    (b1 >= 0.0 && b2 >= 0.0 && b1 + b2 <= 1.0 && t > 0.0 && t < tmax).then_some((t, b1, b2))
}

/// Möller–Trumbore in f64, two-sided. Returns (t, b1, b2) for t in (tmin, tmax).
#[inline]
pub fn intersect_triangle(
    o: DVec3,
    d: DVec3,
    p: &[DVec3; 3],
    tmin: f64,
    tmax: f64,
) -> Option<(f64, f64, f64)> {
    let e1 = p[1] - p[0];
    let e2 = p[2] - p[0];
    let pv = d.cross(e2);
    let det = e1.dot(pv);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - p[0];
    let b1 = s.dot(pv) * inv;
    if !(0.0..=1.0).contains(&b1) {
        return None;
    }
    let q = s.cross(e1);
    let b2 = d.dot(q) * inv;
    if b2 < 0.0 || b1 + b2 > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv;
    (t > tmin && t < tmax).then_some((t, b1, b2))
}

impl Accel {
    /// Builds the CWBVH (obvhs "medium" preset: no triangle splitting).
    pub fn build(triangles: &[Triangle]) -> Self {
        let tris = bvh_triangles(triangles);
        let tris64 = triangles
            .iter()
            .map(|t| t.p.map(|v| v.as_dvec3()))
            .collect();
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for t in triangles {
            for p in t.p {
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        if tris.is_empty() {
            return Self {
                bvh: None,
                order: Vec::new(),
                tris64,
                tris32: Vec::new(),
                packet: PacketBvh::default(),
                bounds: (lo, hi),
                extent: 0.0,
            };
        }
        let bvh = build_cwbvh_from_tris(
            &tris,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let order = bvh.primitive_indices.clone();
        let tris32 = order
            .iter()
            .map(|&i| {
                let p = triangles[i as usize].p.map(Vec3A::from);
                Tri32 {
                    v0: p[0],
                    e1: p[1] - p[0],
                    e2: p[2] - p[0],
                }
            })
            .collect();
        Self {
            bvh: Some(bvh),
            order,
            tris64,
            tris32,
            packet: PacketBvh::build(triangles),
            bounds: (lo, hi),
            extent: (hi - lo).length(),
        }
    }

    /// Axis-aligned bounds of all triangles (min, max; +∞/−∞ without triangles).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.bounds
    }

    /// The 4-wide BVH of the packet path.
    pub fn packet(&self) -> &PacketBvh {
        &self.packet
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.tris64.len()
    }

    /// Whether there are no triangles.
    pub fn is_empty(&self) -> bool {
        self.tris64.is_empty()
    }

    /// Closest hit with `tmin < t < tmax` along the unit direction `d`. The BVH is
    /// traversed in f32; every candidate triangle is intersected in f64 (exact t and
    /// barycentrics, watertight enough at shared edges for the scenes here).
    pub fn closest(&self, o: DVec3, d: DVec3, tmin: f64, tmax: f64) -> Option<Hit> {
        let bvh = self.bvh.as_ref()?;
        let (origins, n, d32) = traversal_rays(
            Vec3A::from(o.as_vec3()),
            Vec3A::from(d.as_vec3()),
            self.extent,
        );
        let mut best: Option<Hit> = None;
        for &o32 in &origins[..n] {
            let limit = best.map_or(tmax, |b| b.t);
            let ray = Ray::new(
                o32,
                d32,
                tmin as f32,
                (limit.min(f32::MAX as f64) as f32).next_up(),
            );
            let mut hit = RayHit::none();
            bvh.ray_traverse(ray, &mut hit, |_, id| {
                let tri = self.order[id] as usize;
                let limit = best.map_or(tmax, |b| b.t);
                match intersect_triangle(o, d, &self.tris64[tri], tmin, limit) {
                    Some((t, b1, b2)) => {
                        best = Some(Hit {
                            triangle: tri,
                            t,
                            b1,
                            b2,
                        });
                        // Round up so that f32 culling never drops a candidate that is closer
                        // in f64.
                        (t as f32).next_up()
                    }
                    None => f32::INFINITY,
                }
            });
        }
        best
    }

    /// Closest hit with `0 < t` along the unit direction `d`, all in f32 (camera rays).
    ///
    /// Precision: the scene's vertices are f32 already; Möller–Trumbore in f32 gives t and
    /// the barycentrics to a few ulps of the scene's coordinates (≈ 1e-7 m at 1 m), far
    /// below a pixel footprint (≈ 1e-5 m at 10 cm). Where two triangles are within that
    /// distance of each other the choice between them may differ from the f64 path.
    #[inline(always)]
    pub fn closest_f32(&self, o: Vec3A, d: Vec3A) -> Option<Hit32> {
        let bvh = self.bvh.as_ref()?;
        let (origins, n, d_t) = traversal_rays(o, d, self.extent);
        let mut hit = RayHit::none();
        let (mut b1, mut b2) = (0.0, 0.0);
        let mut found = false;
        let tris = &self.tris32;
        for &o_t in &origins[..n] {
            let ray = Ray::new(o_t, d_t, 0.0, hit.t);
            found |= bvh.ray_traverse(ray, &mut hit, |r, id| {
                match intersect_f32(o, d, &tris[id], r.tmax) {
                    Some((t, u, v)) => {
                        (b1, b2) = (u, v);
                        t
                    }
                    None => f32::INFINITY,
                }
            });
        }
        found.then(|| Hit32 {
            triangle: self.order[hit.primitive_id as usize],
            t: hit.t,
            b1,
            b2,
        })
    }

    /// Whether anything lies on the segment `tmin < t < tmax`.
    pub fn occluded(&self, o: DVec3, d: DVec3, tmin: f64, tmax: f64) -> bool {
        let Some(bvh) = self.bvh.as_ref() else {
            return false;
        };
        let (origins, n, d32) = traversal_rays(
            Vec3A::from(o.as_vec3()),
            Vec3A::from(d.as_vec3()),
            self.extent,
        );
        origins[..n].iter().any(|&o32| {
            let ray = Ray::new(o32, d32, tmin as f32, (tmax as f32).next_up());
            !bvh.ray_traverse_miss(ray, |_, id| {
                match intersect_triangle(o, d, &self.tris64[self.order[id] as usize], tmin, tmax) {
                    Some((t, _, _)) => (t as f32).min(ray.tmax),
                    None => f32::INFINITY,
                }
            })
        })
    }

    /// Brute-force closest hit over every triangle (the reference for tests).
    pub fn closest_brute_force(&self, o: DVec3, d: DVec3, tmin: f64, tmax: f64) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        for (i, p) in self.tris64.iter().enumerate() {
            if let Some((t, b1, b2)) =
                intersect_triangle(o, d, p, tmin, best.map_or(tmax, |b| b.t.min(tmax)))
            {
                best = Some(Hit {
                    triangle: i,
                    t,
                    b1,
                    b2,
                });
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampler::hash;
    use glam::Vec3;

    fn unit(i: u64, k: u64) -> f64 {
        hash(&[i, k, 12345]) as f64 / 4_294_967_296.0
    }

    #[test]
    fn bvh_hits_agree_with_brute_force_on_random_rays() {
        // 2000 random triangles in a unit cube (many overlapping), 20000 random rays.
        let tris: Vec<Triangle> = (0..2000u64)
            .map(|i| {
                let c = Vec3::new(unit(i, 0) as f32, unit(i, 1) as f32, unit(i, 2) as f32);
                let v = |k: u64| {
                    c + 0.1
                        * Vec3::new(
                            unit(i, k) as f32 - 0.5,
                            unit(i, k + 1) as f32 - 0.5,
                            unit(i, k + 2) as f32 - 0.5,
                        )
                };
                Triangle {
                    p: [v(3), v(6), v(9)],
                }
            })
            .collect();
        let accel = Accel::build(&tris);
        let (mut hits, mut misses, mut f32_mismatch) = (0, 0, 0);
        for r in 0..20000u64 {
            let o = DVec3::new(
                unit(r, 20) * 2.0 - 0.5,
                unit(r, 21) * 2.0 - 0.5,
                unit(r, 22) * 2.0 - 0.5,
            );
            let d = DVec3::new(unit(r, 23) - 0.5, unit(r, 24) - 0.5, unit(r, 25) - 0.5).normalize();
            let a = accel.closest(o, d, 0.0, f64::INFINITY);
            let b = accel.closest_brute_force(o, d, 0.0, f64::INFINITY);
            match (a, b) {
                (Some(a), Some(b)) => {
                    assert!(
                        (a.t - b.t).abs() <= 1e-12 * b.t.max(1.0),
                        "ray {r}: t {} vs {}",
                        a.t,
                        b.t
                    );
                    assert_eq!(a.triangle, b.triangle, "ray {r}");
                    hits += 1;
                }
                (None, None) => misses += 1,
                _ => panic!("ray {r}: BVH {a:?} vs brute force {b:?}"),
            }
            // The f32 camera-ray path: same triangle and t to f32 precision, except for rays
            // that graze an edge or a near-tie between overlapping triangles.
            let c = accel.closest_f32(o.as_vec3a(), d.as_vec3a());
            match (c, b) {
                (Some(c), Some(b))
                    if c.triangle as usize == b.triangle
                        && (c.t as f64 - b.t).abs() <= 1e-5 * b.t.max(1.0)
                        && (c.b1 as f64 - b.b1).abs() < 1e-4
                        && (c.b2 as f64 - b.b2).abs() < 1e-4 => {}
                (None, None) => {}
                _ => f32_mismatch += 1,
            }
            // Occlusion up to the brute-force hit (exclusive) and just beyond it.
            if let Some(b) = b {
                assert!(!accel.occluded(o, d, 0.0, b.t * (1.0 - 1e-9)), "ray {r}");
                assert!(accel.occluded(o, d, 0.0, b.t * (1.0 + 1e-9)), "ray {r}");
            }
        }
        assert!(
            hits > 1000 && misses > 1000,
            "{hits} hits, {misses} misses: not a useful test set"
        );
        assert!(
            f32_mismatch <= 20,
            "{f32_mismatch} f32 mismatches in 20000 rays"
        );
    }

    #[test]
    fn axis_parallel_rays_from_box_planes_are_traced() {
        // Cubes whose faces lie on the planes x, y, z ∈ {0, 0.25, 0.5, …}; rays along ±axes
        // (+0 or −0 in the other components) starting on those planes and between them. Every
        // path must agree with brute force (traversed from the true origin alone, obvhs culls
        // rays lying in a box's face plane: 0·∞ = NaN in its slab test).
        let mut tris = Vec::new();
        for i in 0..4 {
            for j in 0..4 {
                let lo = Vec3::new(i as f32 * 0.5, j as f32 * 0.5, (i + j) as f32 * 0.25);
                let c = |k: usize| {
                    lo + 0.25 * Vec3::new((k & 1) as f32, ((k >> 1) & 1) as f32, (k >> 2) as f32)
                };
                for f in [
                    [0, 1, 3, 2],
                    [4, 5, 7, 6],
                    [0, 1, 5, 4],
                    [2, 3, 7, 6],
                    [0, 2, 6, 4],
                    [1, 3, 7, 5],
                ] {
                    tris.push(Triangle {
                        p: [c(f[0]), c(f[1]), c(f[2])],
                    });
                    tris.push(Triangle {
                        p: [c(f[0]), c(f[2]), c(f[3])],
                    });
                }
            }
        }
        let accel = Accel::build(&tris);
        let coords = [-0.25, 0.0, 0.1, 0.25, 0.3, 0.5, 0.75, 1.0, 1.25, 1.6];
        let mut hits = 0;
        for (n, &u) in coords.iter().enumerate() {
            for &v in &coords {
                for a in 0..3 {
                    for sgn in [1.0, -1.0] {
                        let mut d = [0.0f64; 3];
                        d[a] = sgn;
                        if n % 2 == 1 {
                            d[(a + 1) % 3] = -0.0;
                            d[(a + 2) % 3] = -0.0;
                        }
                        let mut o = [0.0f64; 3];
                        o[a] = if sgn > 0.0 { -1.0 } else { 3.0 };
                        o[(a + 1) % 3] = u;
                        o[(a + 2) % 3] = v;
                        let (o, d) = (DVec3::from_array(o), DVec3::from_array(d));
                        let b = accel.closest_brute_force(o, d, 0.0, f64::INFINITY);
                        let a = accel.closest(o, d, 0.0, f64::INFINITY);
                        assert_eq!(a.map(|h| h.t), b.map(|h| h.t), "closest {o} {d}");
                        let c = accel.closest_f32(o.as_vec3a(), d.as_vec3a());
                        assert_eq!(c.map(|h| h.t as f64), b.map(|h| h.t), "closest_f32 {o} {d}");
                        if let Some(b) = b {
                            hits += 1;
                            assert!(accel.occluded(o, d, 0.0, b.t * (1.0 + 1e-9)), "{o} {d}");
                            assert!(!accel.occluded(o, d, 0.0, b.t * (1.0 - 1e-9)), "{o} {d}");
                        }
                    }
                }
            }
        }
        assert!(hits > 100, "{hits} hits: not a useful test");
    }

    #[test]
    fn empty_scene_hits_nothing() {
        let a = Accel::build(&[]);
        assert!(
            a.closest(DVec3::ZERO, DVec3::Z, 0.0, f64::INFINITY)
                .is_none()
        );
        assert!(!a.occluded(DVec3::ZERO, DVec3::Z, 0.0, 1.0));
    }
}
