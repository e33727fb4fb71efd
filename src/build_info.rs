//! What built this skidlab: printed by `--version` and recorded in every manifest, so a sweep's
//! numbers can be traced to the code, compiler and instruction set that produced them.

/// The package version.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
/// `git describe --always --dirty` of the build's checkout, if it was built from one.
pub const GIT_REVISION: Option<&str> = option_env!("SKIDLAB_GIT_REVISION");
/// `rustc --version` of the compiler.
pub const RUSTC_VERSION: Option<&str> = option_env!("SKIDLAB_RUSTC_VERSION");
/// The target triple.
pub const TARGET: Option<&str> = option_env!("SKIDLAB_TARGET");

/// The instruction set batched runs use on this machine (the bits are the same either way).
pub fn simd() -> String {
    format!(
        "{} ({} lanes per batch; the same bits as the baseline)",
        crate::sim::instruction_set(),
        crate::sim::BATCH_LANES
    )
}

/// The multi-line text of `--version`.
pub fn long_version() -> String {
    format!(
        "{VERSION}\nrevision: {}\nrustc: {}\ntarget: {}\nSIMD: {}",
        GIT_REVISION.unwrap_or("unknown (not built from a git checkout)"),
        RUSTC_VERSION.unwrap_or("unknown"),
        TARGET.unwrap_or("unknown"),
        simd()
    )
}
