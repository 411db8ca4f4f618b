//! The exact paraxial two-element system: a thin LC lens (the stop) a distance `d` in front of
//! a thin main lens, with the sensor a fixed distance `v` behind the main lens.
//!
//! Coordinates: z along the optical axis, pointing into the scene, in metres. The main lens is
//! at z = 0, the LC lens at z = +d, the sensor at z = −v. **Depth** always means this z of a
//! surface point (not the distance along a ray), in metres.
//!
//! Light from an object a distance `x` in front of the LC lens meets
//! `M = T(v)·L(P_main)·T(d)·L(P_LC)·T(x)`; the object is in focus where `M.b = 0`. Writing
//! `S = T(v)·L(P_main)·T(d)·L(P_LC)` (LC-lens plane → sensor), `M.b = S.a·x + S.b`, and
//! `S.b = d + v(1 − d·P_main)` does not depend on P_LC: a ray through the centre of the stop
//! (h = 0 at the LC lens) lands at `S.b·θ` whatever the LC power. That is why the LC lens
//! refocuses without changing the magnification.

use crate::abcd::Abcd;
use crate::error::{OpticsError, Result};
use crate::units::{Diopters, Meters};
use glam::{DVec2, DVec3, Vec2};
use serde::{Deserialize, Serialize};

/// The physical lens system, in SI units. Build it from a [`crate::LensConfig`] or with
/// [`LensSystem::paper`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LensSystem {
    /// Power of the main lens, P_main (m⁻¹).
    pub main_power: Diopters,
    /// Distance from the main lens to the LC lens (object side), d (m).
    pub lc_to_main: Meters,
    /// Diameter of the LC lens aperture, the system stop, D (m).
    pub aperture: Meters,
    /// Distance from the main lens to the sensor, v (m). Fixed.
    pub image_distance: Meters,
}

/// A ray leaving the camera into the scene, in the camera frame (z into the scene, main lens
/// at the origin), starting on the LC lens plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraRay {
    /// Where the ray leaves the LC lens (m); `origin.z` is `d`.
    pub origin: DVec3,
    /// Unit direction, with a positive z component.
    pub direction: DVec3,
}

/// The exit pupil: the image of the stop formed by the main lens.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ExitPupil {
    /// z of the exit pupil (m); positive means in front of the main lens (a virtual image).
    pub z: Meters,
    /// Its diameter (m).
    pub diameter: Meters,
    /// Distance from the exit pupil to the sensor (m).
    pub distance_to_sensor: Meters,
}

impl ExitPupil {
    /// Image-side working f-number, distance to sensor / diameter.
    pub fn working_f_number(&self) -> f64 {
        self.distance_to_sensor.0 / self.diameter.0
    }
}

/// Near and far limits of acceptable focus, as depths (z) from the main lens.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FocusLimits {
    /// Nearest depth whose blur is at most the accepted diameter (m).
    pub near: Meters,
    /// Farthest such depth; `None` when it is at infinity (the hyperfocal case).
    pub far: Option<Meters>,
}

impl LensSystem {
    /// The camera of the seed paper: 25 mm main lens, LC lens 5.5 mm in front of it with a
    /// 2.0 mm stop, and the sensor where the system focuses 16.4 cm with the LC lens off.
    pub fn paper() -> Self {
        Self::from_focus_at_zero_lc(
            Meters::from_mm(25.0),
            Meters::from_mm(5.5),
            Meters::from_mm(2.0),
            Meters(0.164),
        )
        .expect("the paper's camera is valid")
    }

    /// A system whose sensor distance is set so that depth `u0` is in focus with P_LC = 0.
    /// With the LC lens off, eq. 1 and the exact system agree: `v = 1/(P_main − 1/u0)`.
    pub fn from_focus_at_zero_lc(
        main_focal_length: Meters,
        lc_to_main: Meters,
        aperture: Meters,
        u0: Meters,
    ) -> Result<Self> {
        let p_main = main_focal_length.recip();
        let v = crate::paper::image_distance(p_main, u0)?;
        let sys = Self {
            main_power: p_main,
            lc_to_main,
            aperture,
            image_distance: v,
        };
        sys.validate()?;
        Ok(sys)
    }

    /// Checks that every parameter is physical. Errors name the config key.
    pub fn validate(&self) -> Result<()> {
        let pos = |key: &str, x: f64, what: &str| {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(OpticsError::invalid(
                    key,
                    format!("{what} must be a positive finite length, got {x} m"),
                ))
            }
        };
        if !(self.main_power.0.is_finite() && self.main_power.0 > 0.0) {
            return Err(OpticsError::invalid(
                "lens.main_focal_length_mm",
                format!(
                    "the main lens must be converging, got P_main = {} m⁻¹",
                    self.main_power.0
                ),
            ));
        }
        pos("lens.aperture_mm", self.aperture.0, "the aperture diameter")?;
        pos(
            "lens.image_distance_mm",
            self.image_distance.0,
            "the image distance",
        )?;
        if !(self.lc_to_main.0.is_finite() && self.lc_to_main.0 >= 0.0) {
            return Err(OpticsError::invalid(
                "lens.lc_to_main_mm",
                format!(
                    "the LC-to-main-lens distance must be ≥ 0, got {} m",
                    self.lc_to_main.0
                ),
            ));
        }
        if self.image_distance.0 * self.main_power.0 <= 1.0 {
            return Err(OpticsError::invalid(
                "lens.image_distance_mm",
                format!(
                    "the sensor ({} mm) must lie beyond the main lens' focal length ({} mm) to image real objects",
                    self.image_distance.mm(),
                    self.main_power.recip().mm()
                ),
            ));
        }
        Ok(())
    }

    /// `S = T(v)·L(P_main)·T(d)·L(P_LC)`: from just in front of the LC lens to the sensor.
    pub fn lc_to_sensor(&self, p_lc: Diopters) -> Abcd {
        Abcd::translation(self.image_distance.0)
            .mul(Abcd::thin_lens(self.main_power.0))
            .mul(Abcd::translation(self.lc_to_main.0))
            .mul(Abcd::thin_lens(p_lc.0))
    }

    /// `M = S·T(x)` for an object at depth `z` (x = z − d in front of the LC lens).
    pub fn object_to_sensor(&self, p_lc: Diopters, z: Meters) -> Abcd {
        self.lc_to_sensor(p_lc)
            .mul(Abcd::translation(z.0 - self.lc_to_main.0))
    }

    /// Image scale of the chief ray, `S.b` (m on the sensor per radian of slope at the LC
    /// lens). Independent of P_LC.
    pub fn image_scale_per_radian(&self) -> Meters {
        let (v, d, p) = (self.image_distance.0, self.lc_to_main.0, self.main_power.0);
        Meters(d + v * (1.0 - d * p))
    }

    /// Exact in-focus depth (z, from the main lens) for an LC power. `None` when the system
    /// focuses no real object in front of the LC lens (the object would be virtual, or at
    /// infinity).
    pub fn focus_distance(&self, p_lc: Diopters) -> Option<Meters> {
        let s = self.lc_to_sensor(p_lc);
        // M.b = s.a·x + s.b = 0  →  x = −s.b / s.a.
        let x = -s.b / s.a;
        (x.is_finite() && x > 0.0).then_some(Meters(x + self.lc_to_main.0))
    }

    /// The LC power that puts depth `z` in focus, in closed form (the inverse of
    /// [`Self::focus_distance`]): `P_LC = 1/(z − d) + (1 − v·P_main)/S.b`.
    pub fn p_lc_for_focus(&self, z: Meters) -> Diopters {
        let (v, p) = (self.image_distance.0, self.main_power.0);
        let x = z.0 - self.lc_to_main.0;
        Diopters(1.0 / x + (1.0 - v * p) / self.image_scale_per_radian().0)
    }

    /// Exact geometric blur-circle diameter on the sensor of a point at depth `z` when the LC
    /// lens has power `p_lc`: `c = D·|S.a + S.b/x| = D·S.b·|P_LC(z) − P_LC|`, x = z − d.
    pub fn blur_diameter(&self, p_lc: Diopters, z: Meters) -> Meters {
        Meters(self.blur_per_diopter().0 * (self.p_lc_for_focus(z).0 - p_lc.0).abs())
    }

    /// Blur diameter per diopter of defocus, `D·S.b` (m per m⁻¹). Defocus measured either in LC
    /// power or in object vergence at the LC lens: the blur is linear in both with this slope.
    pub fn blur_per_diopter(&self) -> Meters {
        Meters(self.aperture.0 * self.image_scale_per_radian().0)
    }

    /// Depth limits within which the exact blur stays ≤ `delta` (e.g. one pixel). Since
    /// `P_LC(z) = 1/(z − d) + const`, the blur is `D·S.b·|1/(z − d) − 1/x_f|`, and the limits
    /// are where the object vergence at the LC lens is `1/x_f ± δ/(D·S.b)`.
    pub fn focus_limits(&self, p_lc: Diopters, delta: Meters) -> Option<FocusLimits> {
        let d = self.lc_to_main.0;
        let inv_xf = 1.0 / (self.focus_distance(p_lc)?.0 - d);
        let dv = delta.0 / self.blur_per_diopter().0;
        let near = Meters(1.0 / (inv_xf + dv) + d);
        let far = (inv_xf - dv > 0.0).then(|| Meters(1.0 / (inv_xf - dv) + d));
        Some(FocusLimits { near, far })
    }

    /// Where the chief ray (through the centre of the stop) with slope `theta` (rad, per axis)
    /// at the LC lens lands on the sensor (m). The LC lens bends nothing at h = 0, so the
    /// landing point is the same for every P_LC.
    pub fn chief_ray_landing(&self, theta: DVec2, p_lc: Diopters) -> DVec2 {
        let s = self.lc_to_sensor(p_lc);
        DVec2::new(s.apply(0.0, theta.x).0, s.apply(0.0, theta.y).0)
    }

    /// Full field of view (rad per axis) of a sensor of the given size, measured at the LC lens.
    pub fn field_of_view(&self, sensor_size: DVec2) -> DVec2 {
        let k = self.image_scale_per_radian().0;
        DVec2::new(
            2.0 * (0.5 * sensor_size.x / k).atan(),
            2.0 * (0.5 * sensor_size.y / k).atan(),
        )
    }

    /// Traces a ray from a sensor point to a point on the stop and out into the scene.
    ///
    /// `p_film` is on the sensor plane (z = −v) and `p_stop` on the LC lens (z = d), both in
    /// metres in the camera frame. The ray's slope to the main lens is chosen so that, after
    /// refraction there, it reaches `p_stop`; it is refracted by the LC lens of power `p_lc`
    /// and leaves from `p_stop`. Refraction by an ideal thin lens is exact in slope space:
    /// [`refract_thin_lens`].
    pub fn trace_from_sensor(&self, p_film: DVec2, p_stop: DVec2, p_lc: Diopters) -> CameraRay {
        let (v, d, pm) = (self.image_distance.0, self.lc_to_main.0, self.main_power.0);
        // h_stop = p_film·(1 − d·P_main) + t0·(v + d − d·P_main·v)
        let t0 = (p_stop - p_film * (1.0 - d * pm)) / (v + d - d * pm * v);
        let h_main = p_film + t0 * v;
        let t1 = refract_thin_lens(t0, h_main, Diopters(pm));
        let t2 = refract_thin_lens(t1, p_stop, p_lc);
        CameraRay {
            origin: DVec3::new(p_stop.x, p_stop.y, d),
            direction: DVec3::new(t2.x, t2.y, 1.0).normalize(),
        }
    }

    /// The coefficients of [`Self::trace_from_sensor`] written as one affine map, for fast
    /// evaluation of many rays: refraction by both thin lenses is linear in slope space, so
    /// the slope of the ray leaving the LC lens is
    /// `t = film·p_film + stop·p_stop − P_LC·p_stop` with
    /// `stop = (1 − v·P_main)/b`, `film = −((1 − v·P_main)(1 − d·P_main)/b + P_main)` and
    /// `b = v + d − d·P_main·v` (the same algebra as `trace_from_sensor`, expanded once).
    pub fn sensor_ray_coefficients(&self) -> SensorRayCoefficients {
        let (v, d, pm) = (self.image_distance.0, self.lc_to_main.0, self.main_power.0);
        let b = v + d - d * pm * v;
        let stop = (1.0 - v * pm) / b;
        SensorRayCoefficients {
            film: -(stop * (1.0 - d * pm) + pm),
            stop,
            lc_to_main_m: d,
        }
    }

    /// The exit pupil (the stop imaged by the main lens); `None` if the stop sits in the main
    /// lens' front focal plane (telecentric: exit pupil at infinity).
    pub fn exit_pupil(&self) -> Option<ExitPupil> {
        let (d, p, v) = (self.lc_to_main.0, self.main_power.0, self.image_distance.0);
        if d == 0.0 {
            return Some(ExitPupil {
                z: Meters(0.0),
                diameter: self.aperture,
                distance_to_sensor: self.image_distance,
            });
        }
        // Gaussian lens formula for the stop at distance d: 1/s_i = P_main − 1/d.
        let inv_si = p - 1.0 / d;
        if inv_si.abs() < 1e-12 {
            return None;
        }
        let s_i = 1.0 / inv_si; // < 0: virtual image on the object side
        let mag = (s_i / d).abs();
        let z = -s_i;
        Some(ExitPupil {
            z: Meters(z),
            diameter: Meters(self.aperture.0 * mag),
            distance_to_sensor: Meters(z + v),
        })
    }

    /// Airy first-zero diameter `2.44·λ·N_w` with the exact working f-number of the exit pupil.
    pub fn airy_diameter(&self, wavelength: Meters) -> Option<Meters> {
        let n = self.exit_pupil()?.working_f_number();
        Some(Meters(2.44 * wavelength.0 * n))
    }
}

/// [`LensSystem::trace_from_sensor`] as an affine map of the film point, the stop point and
/// the LC power (see [`LensSystem::sensor_ray_coefficients`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorRayCoefficients {
    /// Slope per metre of film position (m⁻¹).
    pub film: f64,
    /// Slope per metre of stop position before the LC lens (m⁻¹).
    pub stop: f64,
    /// Distance LC lens → main lens, d (m): the ray leaves from z = d.
    pub lc_to_main_m: f64,
}

impl SensorRayCoefficients {
    /// Exact slope (dx/dz, dy/dz) of the ray leaving the LC lens at `p_stop` (m) from film
    /// point `p_film` (m) with LC power `p_lc` (m⁻¹).
    #[inline]
    pub fn slope(&self, p_film: DVec2, p_stop: DVec2, p_lc: Diopters) -> DVec2 {
        p_film * self.film + p_stop * (self.stop - p_lc.0)
    }

    /// [`Self::slope`] in f32 for the renderer's camera rays. Film and stop points are at
    /// most millimetres and the coefficients tens of m⁻¹, so the relative error is a few f32
    /// ulps (≈ 1e-7): an angular error of ≈ 1e-8 rad, far below one pixel (≈ 1e-4 rad).
    #[inline]
    pub fn slope_f32(&self, p_film: Vec2, p_stop: Vec2, p_lc_dpt: f32) -> Vec2 {
        p_film * self.film as f32 + p_stop * (self.stop as f32 - p_lc_dpt)
    }

    /// Where a camera ray crosses the plane at depth `z` (camera frame, m from the main lens,
    /// z > d): the ray leaves the LC lens at `p_stop` with slope [`Self::slope`], so
    ///
    /// `x(z) = p_stop + (z − d)·t = (z − d)·film·p_film + (1 + (z − d)(stop − P_LC))·p_stop`,
    ///
    /// linear in both points. Returns the two scale factors `((z − d)·film, 1 + (z − d)(stop −
    /// P_LC))`, dimensionless (m on the plane per m on the film, per m on the stop). A pixel of
    /// pitch `p` covers a square of side `|film scale|·p` of the plane, and the stop of
    /// diameter `D` a disk of diameter `|stop scale|·D`, the object-space blur (zero on the
    /// focus plane): the renderer's texture filter sizes each sample's share of it.
    #[inline]
    pub fn plane_crossing_scales(&self, z: Meters, p_lc: Diopters) -> (f64, f64) {
        let dz = z.0 - self.lc_to_main_m;
        (dz * self.film, 1.0 + dz * (self.stop - p_lc.0))
    }

    /// [`Self::plane_crossing_scales`] in f32 (z in m, P_LC in m⁻¹), for per-sample use.
    #[inline(always)]
    pub fn plane_crossing_scales_f32(&self, z_m: f32, p_lc_dpt: f32) -> (f32, f32) {
        let dz = z_m - self.lc_to_main_m as f32;
        (
            dz * self.film as f32,
            1.0 + dz * (self.stop as f32 - p_lc_dpt),
        )
    }

    /// Area (m²) of the plane at depth `z_m` that one pixel of pitch `pitch_m` sees through the
    /// whole stop of diameter `stop_diameter_m`, in f32: the pixel's square of side
    /// `s = |a|·pitch` swept by the stop's disk of diameter `b′ = |b|·D` (`(a, b)` from
    /// [`Self::plane_crossing_scales_f32`]), whose area is, by Steiner's formula for a square
    /// plus a disk, `s² + 2·s·b′ + π·b′²/4`. On the focus plane it is the pixel's footprint
    /// alone; for a pinhole (D = 0) too.
    #[inline(always)]
    pub fn pixel_footprint_area_f32(
        &self,
        z_m: f32,
        p_lc_dpt: f32,
        pitch_m: f32,
        stop_diameter_m: f32,
    ) -> f32 {
        let (a, b) = self.plane_crossing_scales_f32(z_m, p_lc_dpt);
        let side = a.abs() * pitch_m;
        let diam = b.abs() * stop_diameter_m;
        side * side + 2.0 * side * diam + std::f32::consts::FRAC_PI_4 * diam * diam
    }
}

/// Refraction of a ray by an ideal thin lens of power `p`, in slope space: `t' = t − P·h`.
///
/// `t` is the slope (dx/ds, dy/ds) along the direction of travel and `h` the height where the
/// ray crosses the lens (m). The same form holds in both directions of travel, so the renderer
/// can trace from the sensor outwards.
#[inline]
pub fn refract_thin_lens(t: DVec2, h: DVec2, p: Diopters) -> DVec2 {
    t - h * p.0
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::test_util::sig4;

    #[test]
    fn affine_ray_coefficients_reproduce_the_trace() {
        // The expanded map against the step-by-step trace (two refractions), f64 and f32.
        let sys = LensSystem::paper();
        let c = sys.sensor_ray_coefficients();
        assert_eq!(c.lc_to_main_m, sys.lc_to_main.0);
        for k in 0..200 {
            let f = |j: u32| ((k * 7919 + j * 104_729) % 1000) as f64 / 1000.0 - 0.5;
            let p_film = DVec2::new(f(1), f(2)) * 4e-3;
            let p_stop = DVec2::new(f(3), f(4)) * 2e-3;
            let p_lc = Diopters(12.0 * f(5));
            let r = sys.trace_from_sensor(p_film, p_stop, p_lc);
            let t = c.slope(p_film, p_stop, p_lc);
            let dir = DVec3::new(t.x, t.y, 1.0).normalize();
            assert!(
                (dir - r.direction).length() < 1e-14,
                "{k}: {dir} vs {}",
                r.direction
            );
            let t32 = c.slope_f32(p_film.as_vec2(), p_stop.as_vec2(), p_lc.0 as f32);
            assert!(
                (t32.as_dvec2() - t).length() < 1e-7 * (1.0 + t.length()),
                "{k}"
            );
        }
    }

    #[test]
    fn plane_crossing_scales_follow_the_traced_rays() {
        // Rays traced step by step, intersected with planes at 5 … 60 cm, against the affine
        // crossing x = a·p_film + b·p_stop; and b = 0 exactly at the focus distance.
        let sys = LensSystem::paper();
        let c = sys.sensor_ray_coefficients();
        for k in 0..100 {
            let f = |j: u32| ((k * 7919 + j * 104_729) % 1000) as f64 / 1000.0 - 0.5;
            let p_film = DVec2::new(f(1), f(2)) * 3e-3;
            let p_stop = DVec2::new(f(3), f(4)) * 2e-3;
            let p_lc = Diopters(10.0 * f(5));
            let z = 0.05 + 0.55 * (f(6) + 0.5);
            let r = sys.trace_from_sensor(p_film, p_stop, p_lc);
            let s = (z - r.origin.z) / r.direction.z;
            let x = r.origin + r.direction * s;
            let (a, b) = c.plane_crossing_scales(Meters(z), p_lc);
            let want = p_film * a + p_stop * b;
            assert!((x.truncate() - want).length() < 1e-15, "{k}: {x} vs {want}");
            let (a32, b32) = c.plane_crossing_scales_f32(z as f32, p_lc.0 as f32);
            assert!((a32 as f64 - a).abs() < 1e-6 * a.abs().max(1.0), "{k}");
            assert!((b32 as f64 - b).abs() < 1e-6 * b.abs().max(1.0), "{k}");
        }
        for p in [5.6, 0.0, -4.3] {
            let u = sys.focus_distance(Diopters(p)).unwrap();
            let (_, b) = c.plane_crossing_scales(u, Diopters(p));
            assert!(
                b.abs() < 1e-12,
                "P_LC {p}: stop scale {b} on the focus plane"
            );
        }
    }

    #[test]
    fn pixel_footprint_area_is_the_square_swept_by_the_disk() {
        // Brute force: the fraction of a fine grid over the bounding square that lies within
        // b′/2 of the pixel's square (the square ⊕ disk), at depths in and out of focus.
        let sys = LensSystem::paper();
        let c = sys.sensor_ray_coefficients();
        let (pitch, d) = (2.2e-6f32, 2.0e-3f32);
        for (z, p_lc) in [(0.12f32, 0.0f32), (0.164, 0.0), (0.30, 0.0), (0.2, 3.0)] {
            let (a, b) = c.plane_crossing_scales_f32(z, p_lc);
            let (s, r) = ((a.abs() * pitch) as f64, 0.5 * (b.abs() * d) as f64);
            let half = 0.5 * s + r;
            let n = 2000;
            let mut inside = 0u64;
            for i in 0..n {
                for j in 0..n {
                    let x = (-half + (i as f64 + 0.5) / n as f64 * 2.0 * half).abs() - 0.5 * s;
                    let y = (-half + (j as f64 + 0.5) / n as f64 * 2.0 * half).abs() - 0.5 * s;
                    if x.max(0.0).hypot(y.max(0.0)) <= r {
                        inside += 1;
                    }
                }
            }
            let brute = inside as f64 / (n * n) as f64 * (2.0 * half).powi(2);
            let area = c.pixel_footprint_area_f32(z, p_lc, pitch, d) as f64;
            assert!(
                (area - brute).abs() < 2e-3 * brute,
                "z {z}, P_LC {p_lc}: {area} vs brute force {brute}"
            );
        }
        // Pinhole: the pixel's square alone.
        let (a, _) = c.plane_crossing_scales_f32(0.3, 0.0);
        let sq = (a.abs() * pitch).powi(2);
        assert_eq!(c.pixel_footprint_area_f32(0.3, 0.0, pitch, 0.0), sq);
    }

    #[test]
    fn exact_focus_distances_match_design() {
        // DESIGN.md §2 ✓: 8.947 / 16.400 / 50.322 cm.
        let sys = LensSystem::paper();
        let cm = |p| sig4(sys.focus_distance(Diopters(p)).unwrap().cm());
        assert_eq!(cm(5.6), 8.947);
        assert_eq!(cm(0.0), 16.40);
        assert_eq!(cm(-4.3), 50.32);
    }

    #[test]
    fn image_scale_and_fov_match_design() {
        let sys = LensSystem::paper();
        assert_eq!(sig4(sys.image_scale_per_radian().mm()), 28.51);
        let fov = sys.field_of_view(DVec2::new(640.0 * 2.2e-6, 480.0 * 2.2e-6));
        // DESIGN.md §2 ✓ 2.83° × 2.12°, given to two decimals.
        assert_eq!((fov.x.to_degrees() * 100.0).round() / 100.0, 2.83);
        assert_eq!((fov.y.to_degrees() * 100.0).round() / 100.0, 2.12);
    }

    #[test]
    fn traced_rays_converge_on_the_focus_plane() {
        let sys = LensSystem::paper();
        for p in [5.6, 1.0, 0.0, -4.3] {
            let p = Diopters(p);
            let z = sys.focus_distance(p).unwrap().0;
            let film = DVec2::new(3.1e-4, -2.0e-4);
            let hits: Vec<DVec3> = [(0.0, 0.0), (1e-3, 0.0), (0.0, -1e-3), (-0.7e-3, 0.7e-3)]
                .iter()
                .map(|&(x, y)| {
                    let r = sys.trace_from_sensor(film, DVec2::new(x, y), p);
                    r.origin + r.direction * ((z - r.origin.z) / r.direction.z)
                })
                .collect();
            for h in &hits[1..] {
                assert!(
                    (*h - hits[0]).length() < 1e-12,
                    "P_LC {p:?}: {h:?} vs {:?}",
                    hits[0]
                );
            }
        }
    }

    #[test]
    fn exit_pupil_of_the_paper_camera() {
        let xp = LensSystem::paper().exit_pupil().unwrap();
        assert!((xp.z.mm() - 7.0513).abs() < 1e-3);
        assert!((xp.diameter.mm() - 2.5641).abs() < 1e-3);
    }
}
