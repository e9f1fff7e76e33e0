//! The instruction set of the per-particle kernels. The build targets x86-64-v3 (AVX2, FMA,
//! BMI2), so that one binary runs on every x86-64 processor of the last ten years. Where the
//! processor also has AVX-512 (F, DQ, VL, BW, CD), the block kernels of the forces and of
//! the position update (`forces.rs`, `position.rs`) run a second copy of
//! themselves compiled for it, chosen per simulation at run time ([`avx512`]): LLVM then
//! uses 512-bit vectors and AVX-512's masks where it vectorises. The copies do the same
//! operations lane by lane (Rust fuses no multiply-add and reorders no float operation), so
//! the results are the same bits either way (a test runs a simulation both ways).
//! `LAWINE_NO_AVX512=1` in the environment keeps the AVX2 copies (for side-by-side timing).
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
