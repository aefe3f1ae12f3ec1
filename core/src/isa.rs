//! Which instruction set the hot loops run.
//!
//! The element and node loops of the step are compiled three times, for the baseline
//! x86-64 instruction set, with AVX and with AVX-512 (F and VL), and the widest version the
//! CPU has is picked at run time (`multiversion`). All encode the same IEEE operations in
//! the same order (Rust contracts nothing to FMA), so they give the same bits.
//! [`set_baseline_only`] makes every such loop take the baseline version instead,
//! process-wide: the test of that claim (`tests/determinism.rs`) runs a breaking crush both
//! ways (the widest version the CPU has against the baseline), and `fdem bench
//! --baseline-isa` times what the SIMD versions buy.

use std::sync::atomic::{AtomicBool, Ordering};

static BASELINE_ONLY: AtomicBool = AtomicBool::new(false);

/// Run the baseline versions of the hot loops from now on (`true`), or let each pick the
/// widest version the CPU has, AVX-512 or AVX (`false`, the default). Process-wide; it
/// takes effect at the next call of a loop.
pub fn set_baseline_only(on: bool) {
    BASELINE_ONLY.store(on, Ordering::Relaxed);
}

/// Whether [`set_baseline_only`] is on.
#[inline(always)]
pub fn baseline_only() -> bool {
    BASELINE_ONLY.load(Ordering::Relaxed)
}

/// The instruction set the hot loops run now: `"avx512"`, `"avx"` or `"baseline"` (the
/// targets of their `multiversion` attributes, in that order).
pub fn active() -> &'static str {
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    if !baseline_only() {
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
        {
            return "avx512";
        }
        if std::arch::is_x86_feature_detected!("avx") {
            return "avx";
        }
    }
    "baseline"
}
