//! The `balance --json` document as typed views (`#[derive(Serialize)]`): the keys of
//! the interface contract (README, "Commands and their JSON") plus extras. The CLI,
//! the report's `report.json` and `demo` serialise these; nothing reads them back.

use super::workflow::{Candidate, Outcome};
use crate::balance::design::SearchStats;
use crate::balance::hardware::{Hardware, Targets};
use crate::balance::residuals::Residuals;
use crate::balance::sheet::ActionKind;
use crate::check::verdict::Verdict;
use crate::inertia::ELEMENT_NAMES;
use crate::mass_properties::{Estimate, Uncertain};
use crate::stats::Summary;
use serde::Serialize;
use std::collections::BTreeMap;

/// `balance --json`.
#[derive(Debug, Serialize)]
pub struct OutcomeView<'a> {
    pub runs: u64,
    pub seed: u64,
    pub continuous: ContinuousView<'a>,
    pub search: &'a SearchStats,
    /// The weights-versus-residual front: the best configuration per weight count.
    pub front: Vec<FrontView<'a>>,
    pub unbalanced: StudyView<'a>,
    pub floor: FloorView<'a>,
    pub candidates: Vec<CandidateView<'a>>,
    pub requirements: RequirementsView,
    pub targets: &'a Targets,
    /// The weights installed when the payload was measured (`--installed`, or holes
    /// marked occupied in holes.csv).
    pub installed: Vec<InstalledView<'a>>,
    /// The overall verdict: the recommended candidate's.
    pub passes: bool,
    /// The measurement's warnings, then the workflow's.
    pub warnings: Vec<String>,
}

#[derive(Debug, Serialize)]
pub struct ContinuousView<'a> {
    pub objective: f64,
    pub added_mass_kg: f64,
    pub mass_kg_by_hole: BTreeMap<&'a str, f64>,
    pub residuals_scaled: BTreeMap<&'static str, f64>,
    pub iterations: usize,
    pub linearisation_error: f64,
}

/// A checked study of a payload state: statistics and the one verdict.
#[derive(Debug, Serialize)]
pub struct StudyView<'a> {
    pub coning_deg: &'a Summary,
    pub b_field_deg: &'a Summary,
    pub passes: bool,
    pub verdict: &'a Verdict,
    pub rejections: u64,
    /// Rejected non-physical draws over all draws (the `rejected_draws` row, as a share).
    pub rejected_draws: f64,
}

#[derive(Debug, Serialize)]
pub struct FloorView<'a> {
    pub coning_deg: &'a Summary,
    pub b_field_deg: &'a Summary,
    pub passes: bool,
    /// Rejected non-physical draws over all draws (the `rejected_draws` row, as a share).
    pub rejected_draws: f64,
    pub required_uncertainty_factor: Option<f64>,
    pub advice: Option<&'a str>,
    /// κ_max at the requirement level, floor against the recommended candidate on
    /// common random numbers, with 95 % CIs (null without a candidate).
    pub versus_recommended: Option<FloorComparisonView>,
}

/// [`crate::check::study::FloorComparison`] for JSON: `floor`, `recommended` and
/// `difference` (recommended − floor) each `{value, ci95: {lo, hi}}` in degrees.
#[derive(Debug, Serialize)]
pub struct FloorComparisonView {
    pub level: &'static str,
    pub paired_runs: usize,
    pub floor_deg: crate::stats::Estimated,
    pub recommended_deg: crate::stats::Estimated,
    pub difference_deg: crate::stats::Estimated,
    /// The paired interval of the difference contains zero.
    pub within_noise: bool,
    pub below_floor: bool,
    /// Why the recommendation is below the floor, when it is.
    pub explanation: Option<String>,
}

#[derive(Debug, Serialize)]
pub struct WeightView<'a> {
    pub hole: &'a str,
    pub part: &'a str,
    pub mass_kg: f64,
    pub material: &'a str,
    pub station: &'a str,
    pub plane: &'a str,
}

/// One point of the weights-versus-residual front.
#[derive(Debug, Serialize)]
pub struct FrontView<'a> {
    pub weights: usize,
    /// Exact objective.
    pub objective: f64,
    /// The linearised objective: what `proven` and `lower_bound` refer to.
    pub linearised_objective: f64,
    pub max_residual_ratio: f64,
    pub added_mass_kg: f64,
    pub proven: bool,
    /// Proven lower bound of the linearised objective at this count.
    pub lower_bound: f64,
    /// The Monte Carlo check of this configuration (same runs as every candidate).
    pub coning_deg: &'a Summary,
    pub b_field_deg: &'a Summary,
    pub passes: bool,
    pub configuration: Vec<InstalledView<'a>>,
}

#[derive(Debug, Serialize)]
pub struct InstalledView<'a> {
    pub hole: &'a str,
    pub part: &'a str,
}

/// One bench action: `part` null for a removal, `from_part` null for an addition.
#[derive(Debug, Serialize)]
pub struct ActionView<'a> {
    pub action: ActionKind,
    pub hole: &'a str,
    pub part: Option<&'a str>,
    pub from_part: Option<&'a str>,
}

#[derive(Debug, Serialize)]
pub struct InertiaView {
    pub order: [&'static str; 6],
    pub value: [f64; 6],
    pub u: [f64; 6],
}

/// Predicted (or measured) mass properties with uncertainties.
#[derive(Debug, Serialize)]
pub struct PredictedView {
    pub mass_kg: f64,
    pub mass_u_kg: f64,
    pub com_m: [f64; 3],
    pub com_u_m: [f64; 3],
    pub inertia: InertiaView,
    /// [Izz/Ixx, Izz/Iyy].
    pub inertia_ratios: [f64; 2],
    /// The same with their propagated u ([`Estimate::ratio_zz_xx`]).
    pub ratio_zz_xx: Uncertain,
    pub ratio_zz_yy: Uncertain,
    pub ixx_minus_iyy_kg_m2: Uncertain,
}

impl PredictedView {
    pub fn new(e: &Estimate) -> Self {
        let com = e.com_g_m();
        let (rx, ry) = (e.ratio_zz_xx(), e.ratio_zz_yy());
        Self {
            mass_kg: e.mass_kg().value,
            mass_u_kg: e.mass_kg().u,
            com_m: com.map(|c| c.value),
            com_u_m: com.map(|c| c.u),
            inertia: InertiaView {
                order: ELEMENT_NAMES,
                value: e.value.elements(),
                u: e.tensor_u(),
            },
            inertia_ratios: [rx.value, ry.value],
            ratio_zz_xx: rx,
            ratio_zz_yy: ry,
            ixx_minus_iyy_kg_m2: e.ixx_minus_iyy_kg_m2(),
        }
    }
}

#[derive(Debug, Serialize)]
pub struct CandidateView<'a> {
    pub rank: usize,
    /// What to do from the installed weights, first; then the resulting `weights`.
    pub actions: Vec<ActionView<'a>>,
    pub weights: Vec<WeightView<'a>>,
    pub changes: Vec<&'a str>,
    pub added_mass_kg: f64,
    pub delta_mass_kg: f64,
    pub objective: f64,
    pub residuals_scaled: BTreeMap<&'static str, f64>,
    pub predicted: PredictedView,
    pub coning_deg: &'a Summary,
    pub b_field_deg: &'a Summary,
    /// The one verdict: every row of `verdict` passes.
    pub passes: bool,
    pub verdict: &'a Verdict,
    pub rejections: u64,
    /// Rejected non-physical draws over all draws (the `rejected_draws` row, as a share).
    pub rejected_draws: f64,
    /// κ against rank 1's on the same runs: `a` rank 1, `b` this one, `difference`
    /// this − rank 1, each with its 95 % interval (the ranking's evidence).
    pub coning_vs_rank1: Option<&'a crate::stats::Paired>,
}

#[derive(Debug, Serialize)]
pub struct RequirementsView {
    pub coning_deg: f64,
    pub b_field_deg: f64,
    pub level: &'static str,
}

fn residual_map(t: &Targets, r: &[f64]) -> BTreeMap<&'static str, f64> {
    Residuals::named(t, r)
        .0
        .into_iter()
        .map(|(r, v)| (r.name(), v))
        .collect()
}

fn candidate_view<'a>(hw: &'a Hardware, c: &'a Candidate) -> CandidateView<'a> {
    CandidateView {
        rank: c.rank,
        actions: c
            .actions
            .iter()
            .map(|a| ActionView {
                action: a.kind,
                hole: &hw.holes[a.hole].id,
                part: a.part.map(|p| hw.parts[p].id.as_str()),
                from_part: a.from_part.map(|p| hw.parts[p].id.as_str()),
            })
            .collect(),
        weights: c
            .config
            .weights
            .iter()
            .map(|&(h, p)| WeightView {
                hole: &hw.holes[h].id,
                part: &hw.parts[p].id,
                mass_kg: hw.parts[p].mass_kg,
                material: &hw.parts[p].material,
                station: &hw.holes[h].station,
                plane: &hw.holes[h].plane,
            })
            .collect(),
        changes: c
            .config
            .changed_holes
            .iter()
            .map(|&h| hw.holes[h].id.as_str())
            .collect(),
        added_mass_kg: c.config.weights_mass_kg,
        delta_mass_kg: c.config.delta_mass_kg,
        objective: c.config.objective,
        residuals_scaled: residual_map(&hw.targets, &c.config.residuals),
        predicted: PredictedView::new(&c.prediction),
        coning_deg: &c.stats.coning_deg,
        b_field_deg: &c.stats.b_field_deg,
        passes: c.passes(),
        verdict: &c.verdict,
        rejections: c.stats.rejections,
        rejected_draws: c.stats.rejected_share(),
        coning_vs_rank1: c.versus_first.as_ref(),
    }
}

/// The `balance --json` view of an outcome.
pub fn outcome_view<'a>(hw: &'a Hardware, o: &'a Outcome) -> OutcomeView<'a> {
    OutcomeView {
        runs: o.runs,
        seed: o.seed,
        continuous: ContinuousView {
            objective: o.continuous.objective,
            added_mass_kg: o.continuous.added_mass_kg,
            mass_kg_by_hole: hw
                .holes
                .iter()
                .zip(&o.continuous.mass_by_hole_kg)
                .map(|(h, m)| (h.id.as_str(), *m))
                .collect(),
            residuals_scaled: residual_map(&hw.targets, &o.continuous.residuals),
            iterations: o.continuous.iterations,
            linearisation_error: o.continuous.linearisation_error,
        },
        search: &o.search,
        front: o
            .front
            .iter()
            .map(|c| (&c.point, c))
            .map(|(f, c)| FrontView {
                weights: f.weights,
                objective: f.objective,
                linearised_objective: f.linearised_objective,
                max_residual_ratio: f.max_residual_ratio,
                added_mass_kg: f.added_mass_kg,
                proven: f.proven,
                lower_bound: f.lower_bound,
                coning_deg: &c.stats.coning_deg,
                b_field_deg: &c.stats.b_field_deg,
                passes: c.verdict.passes,
                configuration: f
                    .config
                    .weights
                    .iter()
                    .map(|&(h, p)| InstalledView {
                        hole: &hw.holes[h].id,
                        part: &hw.parts[p].id,
                    })
                    .collect(),
            })
            .collect(),
        unbalanced: StudyView {
            coning_deg: &o.unbalanced.stats.coning_deg,
            b_field_deg: &o.unbalanced.stats.b_field_deg,
            passes: o.unbalanced.verdict.passes,
            verdict: &o.unbalanced.verdict,
            rejections: o.unbalanced.stats.rejections,
            rejected_draws: o.unbalanced.stats.rejected_share(),
        },
        floor: FloorView {
            coning_deg: &o.floor.stats.coning_deg,
            b_field_deg: &o.floor.stats.b_field_deg,
            passes: o.floor.verdict.passes,
            rejected_draws: o.floor.stats.rejected_share(),
            required_uncertainty_factor: o.floor.required_uncertainty_factor,
            advice: o.floor.advice.as_deref(),
            versus_recommended: o.floor_comparison.as_ref().map(|f| FloorComparisonView {
                level: f.coning.level.key(),
                paired_runs: f.coning.runs,
                floor_deg: f.coning.a,
                recommended_deg: f.coning.b,
                difference_deg: f.coning.difference,
                within_noise: f.coning.agree(),
                below_floor: f.below_floor(),
                explanation: f.explanation(),
            }),
        },
        candidates: o.candidates.iter().map(|c| candidate_view(hw, c)).collect(),
        requirements: RequirementsView {
            coning_deg: hw.requirements.coning_deg,
            b_field_deg: hw.requirements.b_field_deg,
            level: hw.requirements.level.key(),
        },
        targets: &hw.targets,
        installed: o
            .installed
            .iter()
            .enumerate()
            .filter_map(|(h, p)| {
                p.map(|p| InstalledView {
                    hole: &hw.holes[h].id,
                    part: &hw.parts[p].id,
                })
            })
            .collect(),
        passes: o.passes(),
        warnings: o.measurement_warnings.iter().chain(&o.warnings).cloned().collect(),
    }
}
