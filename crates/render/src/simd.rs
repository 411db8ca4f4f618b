//! Run-time dispatch of the camera-ray loop to code compiled for AVX2.
//!
//! The build targets baseline x86-64 (SSE2). The per-row body of [`crate::film`]'s frame loop
//! (sample generation, ray set-up, traversal, texture fetches) is `#[inline(always)]` code; [`run`]
//! calls it inside a function compiled with `avx2,fma` enabled when the CPU has those features
//! (checked at run time), so LLVM may use 256-bit registers, gathers and VEX encodings for the
//! same source.
//!
//! The results are bit-identical to the baseline build: Rust never contracts `a * b + c` into a
//! fused multiply-add and never reassociates floating-point operations, so both paths perform
//! the same IEEE operations on every value. No renderer code uses FMA intrinsics or `mul_add`.

use std::sync::atomic::{AtomicBool, Ordering};

/// Whether [`run`] may take the AVX2 path (if the CPU has it).
static ENABLED: AtomicBool = AtomicBool::new(true);

/// Allows (`true`, the default) or forbids the AVX2 path of the render loops, process-wide.
/// Both paths give identical bytes; forbidding it is for tests and timing comparisons.
pub fn set_enabled(enabled: bool) {
    ENABLED.store(enabled, Ordering::Relaxed);
}

/// True if the render loops currently take the AVX2 path.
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
pub(crate) fn run<R>(f: impl FnOnce() -> R) -> R {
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
