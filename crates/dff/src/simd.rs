//! Runtime dispatch of the hot loops to AVX2 code.
//!
//! The build targets baseline x86-64 (SSE2). The hot kernels (box-filter passes, the guided
//! filter's finish, the 8-bit focus measure, the fold) are generic `#[inline(always)]` bodies;
//! [`run`] calls them inside a function compiled with `avx2,fma` enabled when the CPU has those
//! features (checked at run time), so LLVM vectorises the same source with 256-bit registers.
//!
//! The results are bit-identical to the baseline build: Rust never contracts `a * b + c` into a
//! fused multiply-add and never reassociates floating-point reductions, so the wider code
//! performs exactly the same IEEE operations per element. No kernel uses explicit FMA
//! intrinsics or `mul_add`.

use std::sync::atomic::{AtomicBool, Ordering};

/// Whether [`run`] may use the AVX2 path (if the CPU has it).
static ENABLED: AtomicBool = AtomicBool::new(true);

/// Allows (`true`, the default) or forbids the AVX2 path of the hot loops, process-wide. Both
/// paths give identical bytes; forbidding it is for tests and timing comparisons.
pub fn set_enabled(enabled: bool) {
    ENABLED.store(enabled, Ordering::Relaxed);
}

/// True if the hot loops currently run on the AVX2 path.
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

/// Runs `f` on the AVX2 path if [`active`], else as it is. `f` should only call
/// `#[inline(always)]` kernels, so that they are compiled into the AVX2 function.
#[inline(always)]
pub(crate) fn run<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if active() {
        #[allow(unsafe_code)]
        // SAFETY: `active()` checked that this CPU supports AVX2 and FMA.
        return unsafe { with_avx2(f) };
    }
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn with_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}
