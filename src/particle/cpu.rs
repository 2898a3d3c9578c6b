//! The hot loops of a time step compiled twice: for the baseline x86-64 target (SSE2) and for
//! AVX2, chosen at run time from the CPU's features ([`avx2_twin!`]).
//!
//! Rust never contracts `a * b + c` into a fused multiply-add and IEEE 754 fixes every
//! `+ − × ÷ √` to the correctly rounded result, so the AVX2 copy computes the same bits as the
//! baseline one — it only encodes them in fewer instructions (three-operand VEX forms instead of
//! the register copies of two-operand SSE2, `roundsd` instead of a software `round`). Results
//! therefore do not depend on the machine (tests/particle_cpu.rs compares the two copies).

/// 0: not decided yet, 1: baseline copies, 2: AVX2 copies.
static AVX2: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(0);

/// Whether the CPU has AVX2.
fn cpu_has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether the AVX2 copies run: the CPU has AVX2 and the environment variable
/// `FIBERMECH_NO_AVX2` is unset (decided at the first call), unless [`set_avx2`] said otherwise.
#[inline]
pub fn has_avx2() -> bool {
    use std::sync::atomic::Ordering::Relaxed;
    match AVX2.load(Relaxed) {
        0 => {
            let on = std::env::var_os("FIBERMECH_NO_AVX2").is_none() && cpu_has_avx2();
            AVX2.store(if on { 2 } else { 1 }, Relaxed);
            on
        }
        state => state == 2,
    }
}

/// Runs the AVX2 copies from now on if `enabled` and the CPU has AVX2, else the baseline ones
/// (for tests comparing the two; process-wide). Returns whether the AVX2 copies run.
pub fn set_avx2(enabled: bool) -> bool {
    let on = enabled && cpu_has_avx2();
    AVX2.store(if on { 2 } else { 1 }, std::sync::atomic::Ordering::Relaxed);
    on
}

/// Defines `fn $name(args)` that runs `$body` compiled with AVX2 when [`has_avx2`], else
/// compiled for the baseline target. The body is an `#[inline(always)]` function inlined into
/// both copies, and so is every `#[inline(always)]` kernel it calls: keep a loop's kernels
/// `#[inline(always)]` so that they get the AVX2 encoding too.
macro_rules! avx2_twin {
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident $(<$($lt:lifetime),*>)? ($($arg:ident : $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block
    ) => {
        $(#[$meta])*
        $vis fn $name $(<$($lt),*>)? ($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn portable $(<$($lt),*>)? ($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            fn avx2 $(<$($lt),*>)? ($($arg: $ty),*) $(-> $ret)? {
                portable($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            if $crate::particle::cpu::has_avx2() {
                // SAFETY: the CPU supports AVX2 (checked by `has_avx2`), the only requirement
                // of a `#[target_feature(enable = "avx2")]` function.
                return unsafe { avx2($($arg),*) };
            }
            portable($($arg),*)
        }
    };
}
pub(crate) use avx2_twin;
