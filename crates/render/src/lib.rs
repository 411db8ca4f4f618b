//! # lcdepth-render
//!
//! glTF 2.0 scenes rendered through the exact two-lens LC camera of [`lcdepth_optics`] into
//! focal stacks with ground-truth depth (z along the optical axis, metres) and all-in-focus
//! images.
//!
//! The pipeline, one module per stage:
//! - [`load_gltf`] ([`gltf_load`]): `.gltf`/`.glb` → [`Scene`] (world-space triangles,
//!   materials, linear textures, lights, ambient dome, camera nodes) with its [`bvh::Accel`]
//!   (obvhs CWBVH, built once);
//! - [`camera`]: pose and pixel → film mapping; rays come from the optics crate's
//!   `trace_from_sensor` (thin main lens + thin LC lens, exact slope-space refraction);
//! - [`sampler`]: Owen-scrambled Sobol' over pixel × aperture × time, a pure function of
//!   (seed, frame, pixel, sample);
//! - [`shading`]: diffuse/unlit/emissive, punctual lights with shadow rays, ambient;
//! - [`film`]: a frame → linear [`film::RadianceImage`]; AIF (pinhole) and depth;
//! - [`psf_conv`]: the in-focus diffraction + aberration PSF per channel, FFT convolution;
//! - [`formation`]: radiometry and the EMVA 1288 sensor (noise, saturation, bit depth, gamma,
//!   mono/RGB/Bayer) → DN (docs/image-formation.md);
//! - [`sensor`]: the ideal 8-bit sensor (no noise);
//! - [`stack`]: the stack folder on disk (docs/stack-format.md), written through
//!   [`lcdepth_io`], the workspace's one crate for files and formats;
//! - [`io`]: the camera configuration file and the data file it names.
//!
//! ```no_run
//! use lcdepth_render::{stack::{render_stack, RenderOptions, StackJob}};
//! use lcdepth_optics::CameraConfig;
//! use std::path::Path;
//! let cfg = CameraConfig::default();
//! let opts = RenderOptions { spp: 16, ..RenderOptions::default() };
//! let job = StackJob { scene_path: Path::new("scene.gltf"), camera_config: &cfg,
//!                      config_dir: Path::new("."), options: &opts, out: Path::new("stack") };
//! render_stack(&job, |_| {}).unwrap();
//! ```
#![deny(missing_docs)]

pub mod bvh;
pub mod camera;
pub mod error;
pub mod film;
pub mod formation;
pub mod gltf_build;
pub mod gltf_load;
pub mod gltf_write;
pub mod io;
pub mod packet;
pub mod psf_conv;
pub mod sampler;
pub mod scene;
pub mod sensor;
pub mod shading;
/// The AVX2 dispatch of the hot loops (switch it off for comparisons: `simd::set_enabled(false)`).
pub use lcdepth_simd as simd;
pub mod stack;
pub mod texture;
pub mod uri;

pub use camera::{CameraPose, RenderCamera};
pub use error::{RenderError, Result};
pub use film::{FrameRenderer, RadianceImage, SampleSettings};
pub use gltf_load::load_gltf;
pub use scene::Scene;
pub use sensor::IdealSensor;
pub use shading::{ShadingSettings, TextureFilter};
pub use stack::{
    QualityOptions, RenderOptions, StackJob, StackManifest, StackPhysics, render_stack,
    render_stack_with,
};
