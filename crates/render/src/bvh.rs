//! Ray–scene intersection: an obvhs compressed-wide BVH (CWBVH) built once per scene, with
//! a brute-force reference for tests. Focus changes only change camera rays, never the BVH.

use crate::packet::PacketBvh;
use crate::scene::Triangle;
use glam::{DVec3, Vec3A};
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
    /// The 4-wide BVH of the 8-ray packet path ([`Accel::closest_f32_x8`]).
    packet: PacketBvh,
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
        let tris: Vec<BvhTriangle> = triangles
            .iter()
            .map(|t| BvhTriangle {
                v0: t.p[0].into(),
                v1: t.p[1].into(),
                v2: t.p[2].into(),
            })
            .collect();
        let tris64 = triangles
            .iter()
            .map(|t| t.p.map(|v| v.as_dvec3()))
            .collect();
        if tris.is_empty() {
            return Self {
                bvh: None,
                order: Vec::new(),
                tris64,
                tris32: Vec::new(),
                packet: PacketBvh::default(),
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
        }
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
        let ray = Ray::new(
            Vec3A::from(o.as_vec3()),
            Vec3A::from(d.as_vec3()),
            tmin as f32,
            tmax.min(f32::MAX as f64) as f32,
        );
        let mut hit = RayHit::none();
        let mut best: Option<Hit> = None;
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
                    // Round up so that f32 culling never drops a candidate that is closer in f64.
                    (t as f32).next_up()
                }
                None => f32::INFINITY,
            }
        });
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
        let ray = Ray::new(o, d, 0.0, f32::INFINITY);
        let mut hit = RayHit::none();
        let (mut b1, mut b2) = (0.0, 0.0);
        let tris = &self.tris32;
        if bvh.ray_traverse(ray, &mut hit, |r, id| {
            match intersect_f32(o, d, &tris[id], r.tmax) {
                Some((t, u, v)) => {
                    (b1, b2) = (u, v);
                    t
                }
                None => f32::INFINITY,
            }
        }) {
            Some(Hit32 {
                triangle: self.order[hit.primitive_id as usize],
                t: hit.t,
                b1,
                b2,
            })
        } else {
            None
        }
    }

    /// Whether anything lies on the segment `tmin < t < tmax`.
    pub fn occluded(&self, o: DVec3, d: DVec3, tmin: f64, tmax: f64) -> bool {
        let Some(bvh) = self.bvh.as_ref() else {
            return false;
        };
        let ray = Ray::new(
            Vec3A::from(o.as_vec3()),
            Vec3A::from(d.as_vec3()),
            tmin as f32,
            (tmax as f32).next_up(),
        );
        !bvh.ray_traverse_miss(ray, |_, id| {
            match intersect_triangle(o, d, &self.tris64[self.order[id] as usize], tmin, tmax) {
                Some((t, _, _)) => (t as f32).min(ray.tmax),
                None => f32::INFINITY,
            }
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
    fn empty_scene_hits_nothing() {
        let a = Accel::build(&[]);
        assert!(
            a.closest(DVec3::ZERO, DVec3::Z, 0.0, f64::INFINITY)
                .is_none()
        );
        assert!(!a.occluded(DVec3::ZERO, DVec3::Z, 0.0, 1.0));
    }
}
