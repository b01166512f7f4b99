//! Hot loops compiled twice: as they are, and for AVX2, chosen at run time by the engine's
//! [`Simd`].
//!
//! The same operations in the same order either way — Rust never fuses a multiply and an add
//! nor reorders a sum, and division and square root are correctly rounded at any width — so
//! both give the same bits; the AVX2 instance packs more of them into each instruction. The
//! loops are written as plain loops over a chunk of grains or beams so that the whole chunk
//! is one function compiled for the wider registers.

/// Which instances of the hot loops an engine runs: the baseline ones or, where the CPU has
/// it, those compiled for AVX2. Both give the same bits; this only changes the speed. An
/// engine starts with [`Simd::best`]; [`Simd::baseline`] is for comparing the two, in tests
/// and benchmarks (`crackle bench --no-avx2`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Simd {
    // Private, and true only where the CPU was found to have AVX2: what makes the dispatch
    // of `wide_fn!` sound.
    avx2: bool,
}

impl Simd {
    /// AVX2 where this CPU has it, else the baseline.
    pub fn best() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            Simd {
                avx2: std::is_x86_feature_detected!("avx2"),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            Simd { avx2: false }
        }
    }

    /// The baseline loops, whatever the CPU.
    pub fn baseline() -> Self {
        Simd { avx2: false }
    }

    /// Whether the AVX2 instances run.
    pub fn avx2(self) -> bool {
        self.avx2
    }
}

impl Default for Simd {
    fn default() -> Self {
        Simd::best()
    }
}

/// Defines `fn $name(simd: Simd, args)` that runs its body compiled for AVX2 when `simd` says
/// so (the first argument chooses the instance and is not passed to the body).
macro_rules! wide_fn {
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident($simd:ident: Simd, $($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block
    ) => {
        $(#[$meta])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name($simd: $crate::engine::Simd, $($arg: $ty),*) $(-> $ret)? {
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
            if $simd.avx2() {
                // SAFETY: a `Simd` says AVX2 only where the CPU has it (`Simd::best`).
                return unsafe { avx2($($arg),*) };
            }
            #[cfg(not(target_arch = "x86_64"))]
            let _ = $simd;
            body($($arg),*)
        }
    };
}

pub(crate) use wide_fn;
