//! Monte Carlo coning studies (thesis §4.3, §5): scenario → dispersion → runs →
//! statistics, each a separate stage.

pub mod dispersion;
pub mod output;
pub mod scenario;
pub mod study;

/// Most runs one study may have.
// NOTE: 1e8 runs keep 1.6 GB of (κ, β) for the percentiles, and the time grows
// linearly with the runs (docs/performance.md, "Scaling: runs, wall time and memory"):
// beyond that, run the study in pieces with `simulate --first-run`.
pub const MAX_RUNS: u64 = 100_000_000;

/// Checks a run count: at least 2 (a standard deviation), at most [`MAX_RUNS`].
pub fn check_runs(runs: u64) -> Result<(), String> {
    if runs < 2 {
        Err(format!(
            "{runs} run(s): a study needs at least 2 runs for a standard deviation"
        ))
    } else if runs > MAX_RUNS {
        Err(format!(
            "{runs} runs: at most {MAX_RUNS} per study (split a larger study with --first-run)"
        ))
    } else {
        Ok(())
    }
}

/// Checks a run range `first..first + runs`: [`check_runs`], and run indices that fit
/// (each run's random stream is derived from its index, so the range must not wrap).
pub fn check_run_range(first: u64, runs: u64) -> Result<(), String> {
    check_runs(runs)?;
    // NOTE: indices up to 2^53 stay exact in JSON numbers (f64).
    const MAX_INDEX: u64 = 1 << 53;
    match first.checked_add(runs) {
        Some(end) if end <= MAX_INDEX => Ok(()),
        _ => Err(format!(
            "--first-run {first} + {runs} runs exceeds the largest run index 2^53"
        )),
    }
}

pub use dispersion::{DispersionModel, MassModel, MeasuredMassProperties, RunInputs, ThesisMassProperties};
pub use scenario::{Scenario, ScenarioError};
pub use study::{RunRecord, Study, StudyRuns, StudyStats};
