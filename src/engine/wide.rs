//! Hot loops compiled twice: as they are, and for AVX2, chosen at run time.
//!
//! The same operations in the same order either way — Rust never fuses a multiply and an add
//! nor reorders a sum, and division and square root are correctly rounded at any width — so
//! both give the same bits; the AVX2 instance packs more of them into each instruction. The
//! loops are written as plain loops over a chunk of grains or beams so that the whole chunk
//! is one function compiled for the wider registers.

use std::sync::atomic::{AtomicBool, Ordering};

/// Whether the AVX2 instances may be used (they are, where the CPU has AVX2, unless turned
/// off: for comparing the two, in tests and benchmarks).
static ALLOWED: AtomicBool = AtomicBool::new(true);

/// Allows or forbids the AVX2 instances of the hot loops (allowed by default). Both give
/// the same bits; this only changes the speed.
pub fn set_avx2(allowed: bool) {
    ALLOWED.store(allowed, Ordering::Relaxed);
}

/// Whether the hot loops run their AVX2 instances: allowed and the CPU has AVX2.
pub fn avx2_in_use() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        ALLOWED.load(Ordering::Relaxed) && std::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Defines `fn $name(args)` that runs its body compiled for AVX2 when the CPU has it.
macro_rules! wide_fn {
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block
    ) => {
        $(#[$meta])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            #[allow(clippy::too_many_arguments)]
            fn body($($arg: $ty),*) $(-> $ret)? $body

            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            #[allow(clippy::too_many_arguments)]
            fn avx2($($arg: $ty),*) $(-> $ret)? {
                body($($arg),*)
            }

            #[cfg(target_arch = "x86_64")]
            if $crate::engine::avx2_in_use() {
                // SAFETY: the CPU has AVX2 (checked by `avx2_in_use`).
                return unsafe { avx2($($arg),*) };
            }
            body($($arg),*)
        }
    };
}

pub(crate) use wide_fn;
