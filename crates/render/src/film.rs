//! Rendering one frame: every pixel integrates radiance over its area, the 2 mm stop and its
//! row's exposure window, through the exact two-lens camera. The result is a linear
//! [`RadianceImage`] (the image-formation stage turns it into sensor values, see
//! [`crate::sensor`]).
//!
//! Rows are rendered in parallel with rayon; each pixel's value is a pure function of
//! (seed, frame, pixel), so the image does not depend on the thread count.

use crate::camera::{FastCamera, MovingLanes, RenderCamera};
use crate::packet::PACKET_SIZE;
use crate::sampler::{PixelSampler, concentric_disk_f32};
use crate::scene::Scene;
use crate::shading::{
    Footprint, FootprintModel, PacketFootprints, ShadingSettings, radiance_f32, shade_packet,
};
use glam::{DVec2, DVec3, Vec3};
use lcdepth_io::DepthMap;
use lcdepth_optics::Diopters;
use lcdepth_optics::polarization::ORDINARY_FRACTION;
use lcdepth_optics::transient::PowerTable;
use rayon::prelude::*;

/// A linear RGB image: mean scene radiance over each pixel's area, the aperture and the
/// exposure. Proportional to sensor irradiance (the paraxial system has no vignetting).
#[derive(Debug, Clone, PartialEq)]
pub struct RadianceImage {
    /// Columns.
    pub width: usize,
    /// Rows (row 0 = top of the upright image).
    pub height: usize,
    /// Linear radiance per pixel, row-major.
    pub data: Vec<Vec3>,
}

impl RadianceImage {
    /// Radiance at (col, row).
    pub fn at(&self, col: usize, row: usize) -> Vec3 {
        self.data[row * self.width + col]
    }

    /// Mean of the three channels per pixel.
    pub fn luminance_mean(&self) -> Vec<f64> {
        self.data
            .iter()
            .map(|v| (v.x as f64 + v.y as f64 + v.z as f64) / 3.0)
            .collect()
    }
}

/// Sampling settings of a render.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleSettings {
    /// Samples per pixel (pixel × aperture × time), also used for the all-in-focus image.
    pub spp: u32,
    /// Seed of every random number.
    pub seed: u64,
}

/// Adaptive sampling: stop a pixel when its estimated Monte-Carlo error is below a target.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdaptiveSampling {
    /// First batch (a power of two).
    pub min_spp: u32,
    /// Most samples of one pixel (a power of two).
    pub max_spp: u32,
    /// Target standard error of the pixel value (DN).
    pub target_dn: f64,
    /// DN per unit radiance of the output (from the sensor model).
    pub dn_per_unit: f64,
}

/// Values shared by the pixels of one row.
struct RowContext {
    fast: FastCamera,
    table: PowerTable,
    polarizer: bool,
    footprint: FootprintModel,
    /// A moving sensor or lens group: its optics over the row's exposure window.
    motion: Option<MotionTables>,
}

/// The optics of a motorised focus over one row's exposure window, per window fraction
/// ([`PowerTable::sampled`] of [`lcdepth_optics::focus_drive::FocusDrive::state`]): the ray
/// coefficients of each instant's sensor distance (P_LC = 0), the lens group's offset and the
/// relative irradiance.
struct MotionTables {
    film: PowerTable,
    stop: PowerTable,
    shift: PowerTable,
    gain: PowerTable,
}

impl MotionTables {
    fn new(cam: &RenderCamera, window: lcdepth_optics::TimeWindow) -> Self {
        let (focus, transient) = (&cam.optics.focus, &cam.optics.transient);
        let state = |t| focus.state(transient, t);
        let coef = |t| focus.system(&state(t)).sensor_ray_coefficients();
        Self {
            film: PowerTable::sampled(window, |t| coef(t).film),
            stop: PowerTable::sampled(window, |t| coef(t).stop - state(t).p_lc.0),
            shift: PowerTable::sampled(window, |t| state(t).lens_offset.0),
            gain: PowerTable::sampled(window, |t| focus.irradiance_ratio(&state(t))),
        }
    }

    /// The lanes of `N` samples at window fractions `u`.
    #[inline(always)]
    fn lanes<const N: usize>(&self, u: &[f32; N]) -> MovingLanes<N> {
        MovingLanes {
            film: eval_power_table(&self.film, u),
            stop: eval_power_table(&self.stop, u),
            shift: eval_power_table(&self.shift, u),
            gain: eval_power_table(&self.gain, u),
        }
    }
}

/// The mip-level choice of a sample from its light coordinate `light` ∈ [0, 1): the
/// coordinate itself with a polariser (no light choice is made), else the part of it the
/// choice `light < 0.5` leaves free, `2·light mod 1`.
#[inline(always)]
fn level_choice(light: f32, polarizer: bool) -> f32 {
    if polarizer {
        light
    } else {
        let x = 2.0 * light;
        if x >= 1.0 { x - 1.0 } else { x }
    }
}

/// The LC power (m⁻¹) a sample sees: `p_lc_dpt` from the row's table, or 0 for the
/// ordinary polarisation, which the LC lens does not focus (without a polariser, the samples
/// whose light coordinate is below [`ORDINARY_FRACTION`] = ½, the ordinary share of
/// unpolarised light; the polariser's transmittance T is applied by the sensor's radiometry).
#[inline(always)]
fn sample_p_lc(p_lc_dpt: f32, light: f32, polarizer: bool) -> f32 {
    if !polarizer && light < ORDINARY_FRACTION as f32 {
        0.0
    } else {
        p_lc_dpt
    }
}

/// [`PowerTable::eval`] of `N` window fractions `u` at once, with the same value per lane
/// (P_LC, m⁻¹): the table coordinates and the interpolation in lane loops that vectorise
/// (the segment index in i32, the same truncation as `as usize` for `x ∈ [0, SEGMENTS]` and
/// NaN), the reads of the two nodes around each lane by AVX2 register permutes
/// ([`lcdepth_simd::table::lookup16_x8`], eight lanes per register) where they run, else lane
/// by lane.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane loops: the form that vectorises
fn eval_power_table<const N: usize>(table: &PowerTable, u: &[f32; N]) -> [f32; N] {
    const SEGMENTS: usize = PowerTable::SEGMENTS;
    const { assert!(SEGMENTS == 16, "the permute lookup reads 16-entry tables") };
    let mut x = [0f32; N];
    for k in 0..N {
        x[k] = (table.a + table.b * u[k]).clamp(0.0, 1.0) * SEGMENTS as f32;
    }
    // x ∈ [0, SEGMENTS] or NaN: its floor is `as i32` (NaN: 0), without the conversion.
    let mut i = lcdepth_simd::Vf(x).floor_to_i32_small().0;
    for k in 0..N {
        i[k] = i[k].min(SEGMENTS as i32 - 1);
    }
    // The nodes below (entries 0..16) and above (1..17) each segment.
    let lo = table.p_dpt.first_chunk::<16>().expect("17 nodes");
    let hi = table.p_dpt.last_chunk::<16>().expect("17 nodes");
    let (a, b) = match (
        lcdepth_simd::table::lookup16_x8(lo, &i),
        lcdepth_simd::table::lookup16_x8(hi, &i),
    ) {
        (Some(a), Some(b)) => (a, b),
        _ => {
            let (mut a, mut b) = ([0f32; N], [0f32; N]);
            for k in 0..N {
                let j = i[k] as usize;
                (a[k], b[k]) = (table.p_dpt[j], table.p_dpt[j + 1]);
            }
            (a, b)
        }
    };
    let mut p = [0f32; N];
    for k in 0..N {
        let f = x[k] - i[k] as f32;
        p[k] = a[k] + (b[k] - a[k]) * f;
    }
    p
}

/// The rays of a batch of samples (window fractions `u_time`, light coordinates `u_light`):
/// with the LC lens, each sample's LC power from the row's table (0 for the ordinary
/// polarisation); with a moving sensor or lens group, each sample's own optics (LC power 0,
/// both polarisations) and relative irradiance. Sets the samples' LC powers in `fps`;
/// returns the rays and each sample's irradiance gain (1 with the LC lens).
#[inline(always)]
#[allow(clippy::type_complexity)]
fn batch_rays(
    ctx: &RowContext,
    film: &[[f32; PACKET_SIZE]; 2],
    disk: &[[f32; PACKET_SIZE]; 2],
    u_time: &[f32; PACKET_SIZE],
    u_light: &[f32; PACKET_SIZE],
    fps: &mut PacketFootprints,
) -> (
    [[f32; PACKET_SIZE]; 3],
    [[f32; PACKET_SIZE]; 3],
    [f32; PACKET_SIZE],
) {
    match &ctx.motion {
        None => {
            let p_lc = eval_power_table(&ctx.table, u_time);
            for (p, (&p_e, &light)) in fps.p_lc_dpt.iter_mut().zip(p_lc.iter().zip(u_light)) {
                *p = sample_p_lc(p_e, light, ctx.polarizer);
            }
            let (o, d) = ctx
                .fast
                .rays(&film[0], &film[1], &disk[0], &disk[1], &fps.p_lc_dpt);
            (o, d, [1.0; PACKET_SIZE])
        }
        Some(m) => {
            fps.p_lc_dpt = [0.0; PACKET_SIZE];
            let lanes = m.lanes(u_time);
            let (o, d) = ctx
                .fast
                .rays_moving(&film[0], &film[1], &disk[0], &disk[1], &lanes);
            (o, d, lanes.gain)
        }
    }
}

/// Sampler key used for the all-in-focus image (distinct from every frame index).
const AIF_FRAME_KEY: u64 = 1 << 40;

/// Renders frames, the all-in-focus image and the depth map of one scene through one camera.
#[derive(Debug, Clone, Copy)]
pub struct FrameRenderer<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// The camera.
    pub camera: &'a RenderCamera,
    /// Sampling.
    pub sampling: SampleSettings,
    /// Shading.
    pub shading: ShadingSettings,
}

impl FrameRenderer<'_> {
    /// Mean radiance of pixel (col, row) of frame `frame`.
    pub fn pixel(&self, frame: usize, col: usize, row: usize) -> Vec3 {
        let (sum, _) = self.pixel_samples(frame, col, row, 0, self.sampling.spp);
        (sum / self.sampling.spp as f64).as_vec3()
    }

    /// Sum of the radiance of samples `start..end` of pixel (col, row) of frame `frame`, and
    /// the sum of the squares of their channel means (for the adaptive error estimate).
    ///
    /// Each sample has a film position, a stop position and a time inside the row's exposure
    /// window (rolling shutter: each row has its own window, hence its own P_LC). Without a
    /// polariser, half the samples (chosen by a stratified 1D stream) carry the ordinary
    /// polarisation, which the LC lens does not focus: they see P_LC = 0, so the image is the
    /// mean of the focused and the unfocused image, each with half the light. The radiance
    /// image is of the unpolarised scene light; the polariser's transmittance is applied by
    /// the sensor ([`crate::formation::Radiometry`]).
    pub fn pixel_samples(
        &self,
        frame: usize,
        col: usize,
        row: usize,
        start: u32,
        end: u32,
    ) -> (DVec3, f64) {
        self.samples_in(&self.row_context(frame, row), frame, col, row, start, end)
    }

    /// What every pixel of row `row` of frame `frame` shares: the f32 camera and P_LC over
    /// the row's exposure window.
    /// With a moving sensor or lens group the texture footprint uses the optics at the
    /// middle of the row's window (the state changes by ≲ 1e-3 in one exposure).
    fn row_context(&self, frame: usize, row: usize) -> RowContext {
        let cam = self.camera;
        let window = cam.optics.timing.row_window(frame, row);
        let motion = cam
            .optics
            .focus
            .mode
            .is_motorised()
            .then(|| MotionTables::new(cam, window));
        let footprint = match &motion {
            Some(_) => {
                let s = cam.optics.focus.state(&cam.optics.transient, window.mid());
                cam.at_state(&s).footprint_model(false)
            }
            None => cam.footprint_model(false),
        };
        RowContext {
            fast: cam.fast(),
            table: cam.optics.transient.power_table(window),
            polarizer: cam.optics.polarizer,
            footprint,
            motion,
        }
    }

    /// [`Self::pixel_samples`] with the row's shared values.
    #[inline(always)]
    fn samples_in(
        &self,
        ctx: &RowContext,
        frame: usize,
        col: usize,
        row: usize,
        start: u32,
        end: u32,
    ) -> (DVec3, f64) {
        let fast = &ctx.fast;
        let sampler = PixelSampler::new(self.sampling.seed, frame as u64, col as u32, row as u32);
        let (cx, cy) = fast.pixel_origin(col, row);
        let mut sum = DVec3::ZERO;
        let mut sum_sq = 0.0;
        // Batches of samples: first all rays of the batch (independent arithmetic the CPU
        // overlaps), then their radiance. The light coordinate also picks the mip level of
        // footprint lookups: as it is (polariser: no light choice) or its half not used by
        // the choice, both stratified.
        const BATCH: usize = crate::packet::PACKET_SIZE;
        // Samples 0..end of a pixel form a net of `end` points: each stands for 1/end of the
        // pixel × stop domain (the adaptive rounds end at such counts too).
        let inv_share = 1.0 / end as f32;
        let mut i = start;
        let mut add = |l: Vec3| {
            let l = l.as_dvec3();
            sum += l;
            let m = (l.x + l.y + l.z) / 3.0;
            sum_sq += m * m;
        };
        while i < end {
            let n = ((end - i) as usize).min(BATCH);
            if n >= BATCH / 2 {
                // A whole batch, or one at least half full (with fewer or adaptive samples):
                // samples, film and disk points and rays one per SIMD lane (the same values
                // as the loop below); the lanes past the `n` samples wanted are computed and
                // dropped (every lane's value depends on its own sample only).
                let u = sampler.batch::<BATCH>(i);
                let mut film = [[0.0f32; BATCH]; 2];
                let mut disk = [[0.0f32; BATCH]; 2];
                for k in 0..BATCH {
                    let p = fast.film_point(cx, cy, [u[0][k], u[1][k]]);
                    (film[0][k], film[1][k]) = (p.x, p.y);
                    (disk[0][k], disk[1][k]) = concentric_disk_f32(u[2][k], u[3][k]);
                }
                let mut fps = PacketFootprints {
                    model: ctx.footprint,
                    inv_share,
                    p_lc_dpt: [0.0; BATCH],
                    level_u: [0.0; BATCH],
                };
                for (l, &light) in fps.level_u.iter_mut().zip(&u[5]) {
                    *l = level_choice(light, ctx.polarizer);
                }
                let (ro, rd, gain) = batch_rays(ctx, &film, &disk, &u[4], &u[5], &mut fps);
                if self.scene.lights.is_empty() {
                    // Without punctual lights the batch is traced as one packet (the same
                    // hit per ray as one at a time, see `Accel::closest_f32_packet`) and shaded
                    // lane-parallel (the same radiance as `radiance_f32`).
                    let hits = self.scene.accel.closest_f32_packet(&ro, &rd);
                    let [r, g, b] = shade_packet(self.scene, &self.shading, &hits, &rd, &fps);
                    for (((&r, &g), &b), &k) in r.iter().zip(&g).zip(&b).zip(&gain).take(n) {
                        add(Vec3::new(r, g, b) * k);
                    }
                } else {
                    for k in 0..n {
                        let o = glam::Vec3A::new(ro[0][k], ro[1][k], ro[2][k]);
                        let d = glam::Vec3A::new(rd[0][k], rd[1][k], rd[2][k]);
                        let l = radiance_f32(self.scene, &self.shading, o, d, Some(&fps.lane(k)));
                        add(l * gain[k]);
                    }
                }
            } else {
                // The last few samples (only with fewer or adaptive samples).
                for k in 0..n {
                    let sp = sampler.get(i + k as u32);
                    let p_film = fast.film_point(cx, cy, sp.film);
                    let (dx, dy) = concentric_disk_f32(sp.aperture[0], sp.aperture[1]);
                    let mut fp = Footprint {
                        model: ctx.footprint,
                        p_lc_dpt: sample_p_lc(ctx.table.eval(sp.time), sp.light, ctx.polarizer),
                        inv_share,
                        level_u: level_choice(sp.light, ctx.polarizer),
                    };
                    let disk = glam::Vec2::new(dx, dy);
                    let ((o, d), gain) = match &ctx.motion {
                        None => (fast.ray(p_film, disk, fp.p_lc_dpt), 1.0),
                        Some(m) => {
                            fp.p_lc_dpt = 0.0;
                            let lanes = m.lanes(&[sp.time]);
                            let (o, d) = fast.rays_moving(
                                &[p_film.x],
                                &[p_film.y],
                                &[disk.x],
                                &[disk.y],
                                &lanes,
                            );
                            let v = |a: [[f32; 1]; 3]| glam::Vec3A::new(a[0][0], a[1][0], a[2][0]);
                            ((v(o), v(d)), lanes.gain[0])
                        }
                    };
                    add(radiance_f32(self.scene, &self.shading, o, d, Some(&fp)) * gain);
                }
            }
            i += n as u32;
        }
        (sum, sum_sq)
    }

    /// Adaptive sampling of pixel (col, row): doubles the sample count from `a.min_spp` (each
    /// count a power of two, so every prefix is a whole Owen-scrambled Sobol' net) until the
    /// estimated Monte-Carlo standard error of the pixel's channel mean, in DN, is below
    /// `a.target_dn`, or `a.max_spp` is reached. The estimate is the i.i.d. formula
    /// `√(s²/n)`, which overestimates the error of stratified points (conservative). Returns
    /// the mean radiance and the samples used.
    pub fn pixel_adaptive(
        &self,
        frame: usize,
        col: usize,
        row: usize,
        a: &AdaptiveSampling,
    ) -> (Vec3, u32) {
        self.adaptive_in(&self.row_context(frame, row), frame, col, row, a)
    }

    #[inline(always)]
    fn adaptive_in(
        &self,
        ctx: &RowContext,
        frame: usize,
        col: usize,
        row: usize,
        a: &AdaptiveSampling,
    ) -> (Vec3, u32) {
        let mut n = 0u32;
        let mut sum = DVec3::ZERO;
        let mut sum_sq = 0.0;
        let mut batch = a.min_spp.max(2);
        loop {
            let (s, q) = self.samples_in(ctx, frame, col, row, n, n + batch);
            sum += s;
            sum_sq += q;
            n += batch;
            let mean = (sum.x + sum.y + sum.z) / (3.0 * n as f64);
            let var = ((sum_sq - n as f64 * mean * mean) / (n as f64 - 1.0)).max(0.0);
            let se_dn = (var / n as f64).sqrt() * a.dn_per_unit;
            if se_dn <= a.target_dn || n >= a.max_spp {
                return ((sum / n as f64).as_vec3(), n);
            }
            batch = n.min(a.max_spp - n);
        }
    }

    /// Renders frame `frame` adaptively ([`Self::pixel_adaptive`]); also returns the mean
    /// samples per pixel.
    pub fn frame_adaptive(&self, frame: usize, a: &AdaptiveSampling) -> (RadianceImage, f64) {
        let (w, h) = (self.camera.optics.width_px, self.camera.optics.height_px);
        let mut data = vec![Vec3::ZERO; w * h];
        let total: u64 = data
            .par_chunks_mut(w)
            .enumerate()
            .map(|(row, out)| {
                let ctx = self.row_context(frame, row);
                lcdepth_simd::run(
                    #[inline(always)]
                    || {
                        let mut t = 0u64;
                        for (col, px) in out.iter_mut().enumerate() {
                            let (v, n) = self.adaptive_in(&ctx, frame, col, row, a);
                            *px = v;
                            t += n as u64;
                        }
                        t
                    },
                )
            })
            .sum();
        (
            RadianceImage {
                width: w,
                height: h,
                data,
            },
            total as f64 / (w * h) as f64,
        )
    }

    /// Mean radiance of pixel (col, row) through a pinhole at the centre of the stop (chief
    /// rays only: everything in focus).
    pub fn pixel_pinhole(&self, col: usize, row: usize) -> Vec3 {
        self.pinhole_in(&self.pinhole_context(), col, row)
    }

    /// What every pixel of the all-in-focus image shares: the f32 camera and the chief rays'
    /// footprint.
    fn pinhole_context(&self) -> (FastCamera, Footprint) {
        let fp = Footprint {
            model: self.camera.footprint_model(true),
            p_lc_dpt: 0.0,
            inv_share: 1.0 / self.sampling.spp as f32,
            // Chief rays have no spare coordinate: the nearer mip level.
            level_u: 0.5,
        };
        (self.camera.fast(), fp)
    }

    /// [`Self::pixel_pinhole`] with the image's shared values.
    #[inline(always)]
    fn pinhole_in(&self, (fast, fp): &(FastCamera, Footprint), col: usize, row: usize) -> Vec3 {
        let sampler = PixelSampler::new(self.sampling.seed, AIF_FRAME_KEY, col as u32, row as u32);
        let (cx, cy) = fast.pixel_origin(col, row);
        let mut sum = DVec3::ZERO;
        let spp = self.sampling.spp;
        const BATCH: usize = crate::packet::PACKET_SIZE;
        let mut i = 0;
        if self.scene.lights.is_empty() {
            // Whole batches as one packet through the stop's centre (the same rays, hits and
            // radiance as one at a time below, see `samples_in`), summed in the same order.
            let zero = [0.0f32; BATCH];
            let fps = PacketFootprints {
                model: fp.model,
                inv_share: fp.inv_share,
                p_lc_dpt: [fp.p_lc_dpt; BATCH],
                level_u: [fp.level_u; BATCH],
            };
            while spp - i >= BATCH as u32 {
                let u = sampler.batch::<BATCH>(i);
                let mut film = [[0.0f32; BATCH]; 2];
                for k in 0..BATCH {
                    let p = fast.film_point(cx, cy, [u[0][k], u[1][k]]);
                    (film[0][k], film[1][k]) = (p.x, p.y);
                }
                let (ro, rd) = fast.rays(&film[0], &film[1], &zero, &zero, &zero);
                let hits = self.scene.accel.closest_f32_packet(&ro, &rd);
                let [r, g, b] = shade_packet(self.scene, &self.shading, &hits, &rd, &fps);
                for ((&r, &g), &b) in r.iter().zip(&g).zip(&b) {
                    sum += Vec3::new(r, g, b).as_dvec3();
                }
                i += BATCH as u32;
            }
        }
        for i in i..spp {
            let p_film = fast.film_point(cx, cy, sampler.film(i));
            // The LC lens does not bend a ray through its centre: any power gives the same ray.
            let (o, d) = fast.ray(p_film, glam::Vec2::ZERO, 0.0);
            sum += radiance_f32(self.scene, &self.shading, o, d, Some(fp)).as_dvec3();
        }
        (sum / spp as f64).as_vec3()
    }

    fn image(&self, f: impl Fn(usize, usize) -> Vec3 + Sync) -> RadianceImage {
        let (w, h) = (self.camera.optics.width_px, self.camera.optics.height_px);
        let mut data = vec![Vec3::ZERO; w * h];
        data.par_chunks_mut(w).enumerate().for_each(|(row, out)| {
            lcdepth_simd::run(
                #[inline(always)]
                || {
                    for (col, px) in out.iter_mut().enumerate() {
                        *px = f(col, row);
                    }
                },
            );
        });
        RadianceImage {
            width: w,
            height: h,
            data,
        }
    }

    /// Renders frame `frame` (its rows' exposure windows from the capture timing).
    pub fn frame(&self, frame: usize) -> RadianceImage {
        let (w, h) = (self.camera.optics.width_px, self.camera.optics.height_px);
        self.frame_window(frame, [0, 0, w, h])
    }

    /// The window `[x, y, width, height]` (pixels, inside the sensor) of frame `frame`: the
    /// same pixel values as in the whole frame ([`Self::frame`]), rendered the same way.
    pub fn frame_window(&self, frame: usize, [x0, y0, w, h]: [usize; 4]) -> RadianceImage {
        let o = &self.camera.optics;
        assert!(
            x0 + w <= o.width_px && y0 + h <= o.height_px,
            "window outside the sensor"
        );
        let spp = self.sampling.spp;
        let mut data = vec![Vec3::ZERO; w * h];
        data.par_chunks_mut(w.max(1))
            .enumerate()
            .for_each(|(k, out)| {
                let row = y0 + k;
                let ctx = self.row_context(frame, row);
                // The row's pixels on the AVX2 path where the CPU has it (same bytes).
                lcdepth_simd::run(
                    #[inline(always)]
                    || {
                        for (i, px) in out.iter_mut().enumerate() {
                            let (sum, _) = self.samples_in(&ctx, frame, x0 + i, row, 0, spp);
                            *px = (sum / spp as f64).as_vec3();
                        }
                    },
                );
            });
        RadianceImage {
            width: w,
            height: h,
            data,
        }
    }

    /// Renders the all-in-focus image (pinhole through the same sensor).
    pub fn all_in_focus(&self) -> RadianceImage {
        let ctx = self.pinhole_context();
        self.image(|c, r| self.pinhole_in(&ctx, c, r))
    }

    /// Depth of the first surface on the chief ray through each pixel centre: camera-frame z
    /// (m), +∞ where the ray hits nothing.
    pub fn depth(&self) -> DepthMap {
        let cam = self.camera;
        let (w, h) = (cam.optics.width_px, cam.optics.height_px);
        let mut data = vec![f32::INFINITY; w * h];
        data.par_chunks_mut(w).enumerate().for_each(|(row, out)| {
            for (col, z) in out.iter_mut().enumerate() {
                let ray = cam.ray(
                    cam.film_point(col as f64 + 0.5, row as f64 + 0.5),
                    DVec2::ZERO,
                    Diopters(0.0),
                );
                if let Some(hit) =
                    self.scene
                        .accel
                        .closest(ray.origin, ray.direction, 0.0, f64::INFINITY)
                {
                    // In the camera frame the ray starts on the LC plane: z = d + t·dir_z.
                    *z = (ray.camera.origin.z + hit.t * ray.camera.direction.z) as f32;
                }
            }
        });
        DepthMap {
            width: w,
            height: h,
            data,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lcdepth_optics::config::{CameraConfig, TransientModel};
    use lcdepth_optics::{Seconds, TimeWindow};

    #[test]
    fn power_tables_evaluate_lane_parallel_as_one_by_one() {
        // 16, 8 (the permute paths) and 5 (lane by lane) at a time: the bits of
        // `PowerTable::eval`, also just outside [0, 1] and for NaN, for every transient model,
        // over a row's window and windows across the switch's start and end (its kinks).
        for model in TransientModel::ANALYTIC {
            let mut cfg = CameraConfig::default();
            cfg.transient.model = model;
            let cam = cfg.build().expect("camera");
            let tr = &cam.transient;
            let e = cam.timing.exposure.0;
            let mut windows = vec![cam.timing.row_window(1, cam.height_px - 1)];
            for t in [0.0, tr.duration.0] {
                windows.push(TimeWindow {
                    start: Seconds(t - 0.3 * e),
                    end: Seconds(t + 0.7 * e),
                });
            }
            fn check<const N: usize>(table: &PowerTable, model: &TransientModel) {
                for r in 0..40 {
                    let u: [f32; N] =
                        std::array::from_fn(|k| (r * N + k) as f32 / (7.5 * N as f32) - 0.05);
                    let p = eval_power_table(table, &u);
                    for k in 0..N {
                        assert_eq!(
                            p[k].to_bits(),
                            table.eval(u[k]).to_bits(),
                            "{model:?} u {} ({N} lanes)",
                            u[k]
                        );
                    }
                }
            }
            for w in &windows {
                let table = tr.power_table(*w);
                check::<16>(&table, &model);
                check::<8>(&table, &model);
                check::<5>(&table, &model);
                let nan = eval_power_table(&table, &[f32::NAN; 8]);
                assert!(
                    nan.iter()
                        .all(|p| p.is_nan() == table.eval(f32::NAN).is_nan())
                );
            }
        }
    }
}
