//! Run-time SIMD dispatch for the hot loops: the solvers' kernels (multigrid and DCT) and
//! the detector's crop sampling.

/// Runs `op` compiled for the widest vector extension this CPU has among those `pulp`
/// dispatches to (AVX2 + FMA on x86-64, else the SSE2 baseline), chosen at run time so the
/// binary still runs everywhere. The kernels inside are `#[inline(always)]` plain loops
/// that the compiler vectorises for that extension. No arithmetic changes with the width
/// (Rust never contracts `a * b + c` into an FMA and never reassociates), so every
/// extension gives the same bits (test `simd_dispatch_gives_the_baseline_bits`).
#[inline(always)]
pub(crate) fn wide<R>(op: impl FnOnce() -> R) -> R {
    #[cfg(test)]
    if BASELINE_ONLY.load(std::sync::atomic::Ordering::Relaxed) {
        return pulp::Arch::Scalar.dispatch(op);
    }
    pulp::Arch::new().dispatch(op)
}

/// Tests only: makes [`wide`] run the baseline code, to check that the dispatched
/// extensions give the same bits. Other tests running meanwhile get the same results either way.
#[cfg(test)]
pub(crate) static BASELINE_ONLY: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
