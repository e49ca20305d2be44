//! The `simulate --json` document as typed views (`#[derive(Serialize)]`): the keys of
//! the interface contract (README, "Commands and their JSON") plus extras. The CLI
//! serialises these; nothing reads them back.

use crate::check::verdict::Verdict;
use crate::montecarlo::scenario::Requirements;
use crate::montecarlo::study::StudyStats;
use crate::stats::Summary;
use serde::Serialize;

/// `simulate --json`.
#[derive(Debug, Serialize)]
pub struct SimulationView<'a> {
    pub runs: u64,
    pub seed: u64,
    pub first_run: u64,
    pub scenario: &'a str,
    pub coning_deg: &'a Summary,
    pub b_field_deg: &'a Summary,
    /// The one verdict's (`verdict::study`).
    pub passes: bool,
    pub requirements: RequirementsView,
    pub rejections: u64,
    /// Rejected non-physical draws over all draws (the `rejected_draws` row, as a share).
    pub rejected_draws: f64,
    pub non_major_axis_runs: u64,
    pub max_quat_norm_drift: f64,
    pub non_finite_runs: u64,
    pub verdict: &'a Verdict,
    pub warnings: &'a [String],
}

/// The thresholds judged and the statistic they judge.
#[derive(Debug, Serialize)]
pub struct RequirementsView {
    pub coning_deg: f64,
    pub b_field_deg: f64,
    pub level: &'static str,
}

/// Which study ran: its scenario, run count, seed and first run index.
#[derive(Debug, Clone, Copy)]
pub struct StudyRun<'a> {
    pub scenario: &'a str,
    pub runs: u64,
    pub seed: u64,
    pub first_run: u64,
}

impl<'a> SimulationView<'a> {
    /// The view of a finished study: statistics, requirements, verdict and warnings.
    pub fn new(
        run: StudyRun<'a>,
        req: &Requirements,
        stats: &'a StudyStats,
        verdict: &'a Verdict,
        warnings: &'a [String],
    ) -> Self {
        Self {
            runs: run.runs,
            seed: run.seed,
            first_run: run.first_run,
            scenario: run.scenario,
            coning_deg: &stats.coning_deg,
            b_field_deg: &stats.b_field_deg,
            passes: verdict.passes,
            requirements: RequirementsView {
                coning_deg: req.coning_deg,
                b_field_deg: req.b_field_deg,
                level: req.level.key(),
            },
            rejections: stats.rejections,
            rejected_draws: stats.rejected_share(),
            non_major_axis_runs: stats.non_major_axis_runs,
            max_quat_norm_drift: stats.max_quat_norm_drift,
            non_finite_runs: stats.non_finite_runs,
            verdict,
            warnings,
        }
    }
}
