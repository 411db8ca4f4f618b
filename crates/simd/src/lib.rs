//! Run-time dispatch of hot loops to code compiled for AVX2.
//!
//! The workspace builds for baseline x86-64 (SSE2). The hot loops of the renderer (sample
//! generation, ray set-up, traversal, texture fetches) and of the DFF solver (box-filter passes,
//! the guided filter's finishes, the 8-bit focus measure, the fold) are `#[inline(always)]`
//! code; [`run`] calls them inside a function compiled with `avx2,fma` enabled when the CPU has
//! those features (checked at run time), so LLVM may use 256-bit registers for the same
//! source. [`run`] and its AVX2 function are generic, so they are compiled into the calling
//! crate together with the closure's body.
//!
//! Results are identical on both paths: Rust never contracts `a * b + c` into a fused
//! multiply-add and never reassociates floating-point operations, so the wider code performs
//! exactly the same IEEE operations on every value. No caller uses FMA intrinsics or `mul_add`
//! in code that runs through [`run`]; the callers' tests check bit identity.
//!
//! The lane vectors [`Vf`], [`Vi`] and [`Vm`] (`N` f32, i32 and mask lanes, see [`vector`])
//! are the form such code takes: loops over the lanes with selects instead of branches.
//!
//! Where auto-vectorisation falls short (table reads, indexed reads, byte shuffles), the crate
//! has explicit AVX2 kernels over plain buffers, behind safe functions that return `None` (or
//! do nothing and say so) without AVX2; they work in registers of [`REGISTER_LANES`] lanes:
//! [`rgba8`] (bilinear blends of packed 8-bit RGBA values read from an array by index,
//! decoded through a table), [`table`] (a 16-entry table read by register permutes) and
//! [`wta`] (one frame's winner-take-all step over pixels with 8-bit RGB samples, each
//! pixel's mask spread to its three samples by a byte shuffle). They perform the scalar
//! code's operations in the same order; their tests and the callers' compare them bit for
//! bit.
#![deny(missing_docs)]

pub mod rgba8;
pub mod table;
pub mod vector;
pub mod wta;

pub use vector::{Vf, Vi, Vm};

use std::sync::atomic::{AtomicBool, Ordering};

/// Whether [`run`] may take the AVX2 path (if the CPU has it).
static ENABLED: AtomicBool = AtomicBool::new(true);

/// Allows (`true`, the default) or forbids the AVX2 path, process-wide. Both paths give
/// identical bytes; forbidding it is for tests and timing comparisons.
pub fn set_enabled(enabled: bool) {
    ENABLED.store(enabled, Ordering::Relaxed);
}

/// True if [`run`] currently takes the AVX2 path.
pub fn active() -> bool {
    ENABLED.load(Ordering::Relaxed) && detected()
}

#[cfg(target_arch = "x86_64")]
fn detected() -> bool {
    std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
}

#[cfg(not(target_arch = "x86_64"))]
fn detected() -> bool {
    false
}

/// Runs `f` on the AVX2 path if [`active`], else as it is. Everything `f` calls in its hot
/// loop should be `#[inline(always)]`, so that it is compiled into the AVX2 function.
#[inline(always)]
pub fn run<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if active() {
        #[allow(unsafe_code)]
        // SAFETY: `active()` checked at run time that this CPU supports AVX2 and FMA.
        return unsafe { with_avx2(f) };
    }
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn with_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// f32 (or i32) lanes of one 256-bit AVX2 register: the unit of the AVX2 kernels, whose calls
/// take multiples of it.
pub const REGISTER_LANES: usize = 8;

/// Whether a kernel call of `n` lanes runs on the AVX2 path: `n` a multiple of
/// [`REGISTER_LANES`] and the path [`active`].
#[inline]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
fn kernel_takes(n: usize) -> bool {
    n.is_multiple_of(REGISTER_LANES) && active()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_paths_compute_the_same_bits() {
        // An element-wise float loop of the kind the callers dispatch.
        let xs: Vec<f32> = (0..1003).map(|i| (i as f32 * 0.37).sin() * 1e3).collect();
        let body = || {
            xs.iter()
                .map(|&x| (x * 1.0001 + 0.5) / (x * x + 3.0))
                .collect::<Vec<f32>>()
        };
        set_enabled(true);
        let a = run(body);
        set_enabled(false);
        assert!(!active());
        let b = run(body);
        set_enabled(true);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<u32>>();
        assert_eq!(bits(&a), bits(&b));
    }
}
