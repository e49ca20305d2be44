//! Instruction-set paths of the batched Monte Carlo kernel, chosen at run time
//! (docs/performance.md, "Kernel paths").
//!
//! The batched RK4 hot loop ([`crate::dynamics::run_rotational_batch_on`]) is compiled
//! three times: for baseline x86-64 (SSE2, 2 f64 per instruction), with AVX2 enabled
//! (4 f64) and with AVX-512F + AVX-512VL enabled (8 f64). [`Kernel::preferred`] picks
//! the fastest path the CPU supports; [`select`] forces one for the whole process
//! (`spinbal --kernel`, `SPINBAL_KERNEL`), e.g. for testing and for `spinbal bench`.
//!
//! NOTE: "fastest" is measured, not "widest": on the build machine (Intel Xeon with
//! AVX-512) the AVX2 copy is the faster one, since these cores issue more 256-bit than
//! 512-bit floating-point operations per cycle and the wider copy spills more
//! (docs/performance.md, "Kernel paths"), so `auto` prefers AVX2, then AVX-512, then
//! the baseline.
//!
//! All paths give **bit-identical** results: each lane performs the same IEEE-754
//! operations (add, sub, mul, fused multiply-add, div, sqrt, min, max — all correctly
//! rounded or exact) in the same order as the scalar path; only the number of lanes per
//! instruction differs.
//!
//! NOTE: the RK4 stages, the quaternion rates and the κ/β probes use fused
//! multiply-adds (`f64::mul_add`) on every path, the scalar one included: an FMA rounds
//! once, correctly, wherever it is computed, so the kernel's arithmetic gives the same
//! bits on every path and does not depend on the CPU. (What feeds it need not: the
//! dispersions and the Kepler cases call libm's `sin`, `cos`, `exp` and `log`, which
//! glibc picks per CPU.) The AVX2 and AVX-512 copies enable and require `fma` and run
//! one instruction per fused operation, which takes less CPU time than separate
//! multiplications and additions (docs/performance.md, "Fused multiply-adds on every
//! path"). The baseline copy has no FMA instruction: it calls compiler-builtins' `fma`
//! for each one, which uses the CPU's FMA or FMA4 where there is one and an exact
//! software fallback otherwise, and is therefore much slower (same section): `auto`
//! takes it only on x86-64 CPUs without AVX2 + FMA
//! ([`Kernel::fma_by_call`]). The scalar propagation has its own FMA copy
//! ([`crate::dynamics::integrator::propagate`]). Rust never contracts `a * b + c` on its own, so
//! every other product and sum is rounded separately on every path too.

use std::str::FromStr;
use std::sync::atomic::{AtomicU8, Ordering};
use thiserror::Error;

/// Runs per batch on the baseline (SSE2) path.
///
/// NOTE: 8 lanes = 4 SSE2 registers per state variable, the fastest count measured on
/// this path (docs/performance.md, "Kernel paths", which names the kernel it was
/// measured on); the path's time goes mostly to its `fma` calls (module docs).
pub const BASELINE_LANES: usize = 8;

/// Runs per batch on the AVX2 path.
///
/// NOTE: 8 lanes = 2 ymm registers per state variable, the fastest count measured
/// (docs/performance.md, "Kernel paths" and "What makes it fast").
pub const AVX2_LANES: usize = 8;

/// Runs per batch on the AVX-512 path.
///
/// NOTE: 8 lanes = 1 zmm register per state variable, the fastest count measured
/// (docs/performance.md, "Kernel paths").
pub const AVX512_LANES: usize = 8;

/// One compiled path of the batched kernel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// Baseline x86-64 (SSE2) or whatever the target's default is on other
    /// architectures.
    Baseline,
    /// x86-64 with AVX2 and FMA.
    Avx2,
    /// x86-64 with AVX-512F, AVX-512VL and FMA.
    Avx512,
}

impl Kernel {
    /// Every path, widest first.
    pub const ALL: [Kernel; 3] = [Kernel::Avx512, Kernel::Avx2, Kernel::Baseline];

    /// The order `auto` tries the paths in: fastest measured first (module docs).
    pub const PREFERENCE: [Kernel; 3] = [Kernel::Avx2, Kernel::Avx512, Kernel::Baseline];

    /// The name used by `--kernel` and `SPINBAL_KERNEL`.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Baseline => "baseline",
            Kernel::Avx2 => "avx2",
            Kernel::Avx512 => "avx512",
        }
    }

    /// The CPU features the path needs, as `/proc/cpuinfo` spells them.
    pub fn required_features(self) -> &'static [&'static str] {
        match self {
            Kernel::Baseline => &[],
            Kernel::Avx2 => &["avx2", "fma"],
            // NOTE: avx2 as well: `avx512f` implies it in rustc, and std_detect's
            // "avx512f" does not check it (every AVX-512 CPU has it).
            Kernel::Avx512 => &["avx512f", "avx512vl", "avx2", "fma"],
        }
    }

    /// The features of [`Kernel::required_features`] this CPU lacks.
    pub fn missing_features(self) -> Vec<&'static str> {
        self.required_features()
            .iter()
            .copied()
            .filter(|f| !cpu_has(f))
            .collect()
    }

    /// f64 values per vector instruction on this path.
    pub fn f64_per_vector(self) -> usize {
        match self {
            Kernel::Baseline => 2,
            Kernel::Avx2 => 4,
            Kernel::Avx512 => 8,
        }
    }

    /// Runs integrated side by side (the batch's lane count).
    pub fn lanes(self) -> usize {
        match self {
            Kernel::Baseline => BASELINE_LANES,
            Kernel::Avx2 => AVX2_LANES,
            Kernel::Avx512 => AVX512_LANES,
        }
    }

    /// Whether this CPU can run the path (checked at run time).
    pub fn supported(self) -> bool {
        self.required_features().iter().all(|f| cpu_has(f))
    }

    /// Whether this path computes each fused multiply-add through a call to
    /// compiler-builtins' `fma` (the CPU's FMA or FMA4 where it has one, else software)
    /// instead of one instruction: the baseline path on x86-64. The results are the same
    /// bits; only the speed differs (module docs).
    pub fn fma_by_call(self) -> bool {
        cfg!(target_arch = "x86_64") && !cfg!(target_feature = "fma") && self == Kernel::Baseline
    }

    /// The path `auto` means on this CPU: the first supported one of
    /// [`Kernel::PREFERENCE`].
    pub fn preferred() -> Kernel {
        Kernel::PREFERENCE
            .into_iter()
            .find(|k| k.supported())
            .unwrap_or(Kernel::Baseline)
    }

    /// The paths this CPU supports, widest first.
    pub fn available() -> Vec<Kernel> {
        Kernel::ALL.into_iter().filter(|k| k.supported()).collect()
    }
}

/// Whether the CPU has `feature` (a name of [`Kernel::required_features`]), checked at
/// run time; `false` for any other name and on other architectures.
fn cpu_has(feature: &str) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        match feature {
            "avx2" => std::arch::is_x86_feature_detected!("avx2"),
            "fma" => std::arch::is_x86_feature_detected!("fma"),
            "avx512f" => std::arch::is_x86_feature_detected!("avx512f"),
            "avx512vl" => std::arch::is_x86_feature_detected!("avx512vl"),
            _ => false,
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = feature;
        false
    }
}

impl std::fmt::Display for Kernel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A requested path: `auto` ([`Kernel::preferred`]) or one forced path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum KernelChoice {
    /// The fastest path the CPU supports ([`Kernel::preferred`]).
    #[default]
    Auto,
    /// Exactly this path (an error if the CPU lacks it).
    Force(Kernel),
}

impl KernelChoice {
    /// The path this choice means on this CPU.
    pub fn resolve(self) -> Result<Kernel, KernelError> {
        match self {
            KernelChoice::Auto => Ok(Kernel::preferred()),
            KernelChoice::Force(k) if k.supported() => Ok(k),
            KernelChoice::Force(k) => Err(KernelError::Unsupported {
                kernel: k.name(),
                feature: k.missing_features().join("+"),
                available: Kernel::available()
                    .iter()
                    .map(|k| k.name())
                    .collect::<Vec<_>>()
                    .join(", "),
            }),
        }
    }
}

impl FromStr for KernelChoice {
    type Err = KernelError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "auto" => Ok(KernelChoice::Auto),
            "avx512" => Ok(KernelChoice::Force(Kernel::Avx512)),
            "avx2" => Ok(KernelChoice::Force(Kernel::Avx2)),
            "baseline" => Ok(KernelChoice::Force(Kernel::Baseline)),
            _ => Err(KernelError::Unknown(s.to_string())),
        }
    }
}

/// Errors of kernel selection.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum KernelError {
    /// Not one of the kernel names.
    #[error("unknown kernel `{0}` (expected auto, avx512, avx2 or baseline)")]
    Unknown(String),
    /// The CPU lacks the feature the path needs.
    #[error("this CPU lacks {feature}, so the `{kernel}` kernel cannot run (available: {available})")]
    Unsupported {
        /// The requested path.
        kernel: &'static str,
        /// The CPU features it lacks, joined by `+`.
        feature: String,
        /// The paths this CPU supports.
        available: String,
    },
}

/// The process-wide forced path: 0 = auto, otherwise 1 + index in [`Kernel::ALL`].
static FORCED: AtomicU8 = AtomicU8::new(0);

/// Sets the process-wide path used by [`crate::montecarlo::Study::run_range`] and
/// everything built on it; returns the path it resolves to.
pub fn select(choice: KernelChoice) -> Result<Kernel, KernelError> {
    let k = choice.resolve()?;
    let code = match choice {
        KernelChoice::Auto => 0,
        KernelChoice::Force(k) => 1 + Kernel::ALL.iter().position(|&a| a == k).unwrap_or(0) as u8,
    };
    FORCED.store(code, Ordering::Relaxed);
    Ok(k)
}

/// The path forced by [`select`], if any.
pub fn forced() -> Option<Kernel> {
    match FORCED.load(Ordering::Relaxed) {
        0 => None,
        c => Some(Kernel::ALL[(c - 1) as usize]),
    }
}

/// The process-wide path: the one forced by [`select`], else [`Kernel::preferred`].
pub fn selected() -> Kernel {
    forced().unwrap_or_else(Kernel::preferred)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_auto_is_supported() {
        for k in Kernel::ALL {
            assert_eq!(k.name().parse::<KernelChoice>(), Ok(KernelChoice::Force(k)));
            assert_eq!(k.lanes() % k.f64_per_vector(), 0, "{k}: lanes fill whole vectors");
        }
        assert_eq!("AUTO".parse::<KernelChoice>(), Ok(KernelChoice::Auto));
        assert!(matches!("sse9".parse::<KernelChoice>(), Err(KernelError::Unknown(_))));
        assert!(KernelChoice::Auto.resolve().unwrap().supported());
        assert!(Kernel::available().contains(&Kernel::Baseline));
        assert_eq!(
            Kernel::Baseline.fma_by_call(),
            cfg!(target_arch = "x86_64") && !cfg!(target_feature = "fma")
        );
        for k in Kernel::ALL {
            assert_eq!(k.supported(), k.missing_features().is_empty());
            if k != Kernel::Baseline {
                assert!(!k.fma_by_call(), "{k} has FMA instructions");
            }
            match KernelChoice::Force(k).resolve() {
                Ok(r) => assert_eq!(r, k),
                Err(e) => {
                    assert!(!k.supported());
                    let KernelError::Unsupported { feature, .. } = &e else {
                        panic!("{e}")
                    };
                    assert_eq!(*feature, k.missing_features().join("+"), "names only what is missing");
                    println!("skipped: {e}");
                }
            }
        }
    }
}
