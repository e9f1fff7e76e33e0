//! The instruction set of the per-particle kernels. The build targets x86-64-v3 (AVX2, FMA,
//! BMI2), so that one binary runs on every x86-64 processor of the last ten years. Where the
//! processor also has AVX-512 (F, DQ, VL, BW, CD), the block kernels of the forces and of
//! the position update (`forces.rs`, `position.rs`) run a second copy of
//! themselves compiled for it, chosen per simulation at run time ([`avx512`]): LLVM then
//! uses 512-bit vectors and AVX-512's masks where it vectorises. The copies do the same
//! operations lane by lane (Rust fuses no multiply-add and reorders no float operation), so
//! the results are the same bits either way (a test runs a simulation both ways).
//! `LAWINE_NO_AVX512=1` in the environment keeps the AVX2 copies (for side-by-side timing).
//! The SPH pair sums (`pressure/pairs.rs`), the field scatter's stencils
//! (`fields/scatter_block.rs`) and the finishing of the cells (`fields/finish.rs`) have their
//! own hand-written AVX-512 paths, compiled for the same features and chosen by the
//! same [`avx512_available`].
//! The bottom of the crate's layering: depends on nothing in it.

/// Whether this processor runs the AVX-512 copies (F, DQ, VL, BW and CD; the standard
/// library caches the detection). Always false off x86-64.
pub fn avx512_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512dq")
            && std::arch::is_x86_feature_detected!("avx512vl")
            && std::arch::is_x86_feature_detected!("avx512bw")
            && std::arch::is_x86_feature_detected!("avx512cd")
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// The default of a new simulation ([`crate::Simulation::avx512`]): where the processor has
/// AVX-512 ([`avx512_available`]), unless `LAWINE_NO_AVX512` is set to anything but `0`.
pub fn avx512() -> bool {
    let off = std::env::var_os("LAWINE_NO_AVX512").is_some_and(|v| v != "0");
    !off && avx512_available()
}

/// Defines a block kernel with an AVX-512 copy: `fn name(ctx: &StepCtx, ...) { body }` becomes
/// a function that runs `body` compiled for AVX-512 (F, DQ, VL, BW, CD) where `ctx.avx512`
/// (true only where the processor has them: `step_ctx!` checks [`avx512_available`]), and
/// compiled for the build's target (x86-64-v3) otherwise. The body's helpers should be
/// `#[inline(always)]`: with two copies calling them they lose LLVM's single-caller inlining,
/// and an AVX-512 copy that calls AVX2 helpers out of line runs slower than the AVX2 build.
macro_rules! with_avx512_copy {
    (
        $(#[$m:meta])*
        $vis:vis fn $name:ident $(<$($g:ident: $bound:path),*>)? ($ctx:ident: $cty:ty $(, $arg:ident: $ty:ty)* $(,)?) $body:block
    ) => {
        $(#[$m])*
        #[inline]
        $vis fn $name $(<$($g: $bound),*>)? ($ctx: $cty $(, $arg: $ty)*) {
            #[inline(always)]
            fn body $(<$($g: $bound),*>)? ($ctx: $cty $(, $arg: $ty)*) $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx512bw,avx512cd")]
                fn avx512 $(<$($g: $bound),*>)? ($ctx: $cty $(, $arg: $ty)*) {
                    body($ctx $(, $arg)*)
                }
                if $ctx.avx512 {
                    // SAFETY: `avx512` is true only where the processor has these features
                    return unsafe { avx512($ctx $(, $arg)*) };
                }
            }
            body($ctx $(, $arg)*)
        }
    };
}
pub(crate) use with_avx512_copy;
