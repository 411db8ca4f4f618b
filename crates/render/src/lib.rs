//! # lcdepth-render
//!
//! glTF 2.0 scenes rendered through the exact two-lens LC camera of [`lcdepth_optics`] into
//! focal stacks with ground-truth depth (z along the optical axis, metres) and all-in-focus
//! images.
#![deny(missing_docs)]

pub mod io;
