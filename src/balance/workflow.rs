//! The balance workflow on a measured payload: continuous design → K discrete
//! candidates → uncertainty-aware prediction → Monte Carlo check of the unbalanced
//! payload, the measurement floor and every candidate → ranking and advice.

use super::check::{RunValues, check, check_values, passes, required_uncertainty_factor};
use super::design::{Configuration, Continuous, DesignError, Problem, SearchStats};
use super::hardware::Hardware;
use super::predict::{Prediction, predict, state_to_props};
use crate::measure::session::Session;
use crate::measure::{Measurement, plan};
use crate::montecarlo::StudyStats;
use nalgebra::{DMatrix, DVector};

/// Options of [`run`].
#[derive(Debug, Clone)]
pub struct Options {
    /// Number of candidates K.
    pub candidates: usize,
    /// Monte Carlo runs per study.
    pub runs: u64,
    /// Seed shared by every study.
    pub seed: u64,
    /// Weights installed at the time of the measurement: (hole, part).
    pub installed: Vec<(usize, usize)>,
}

/// A checked candidate.
#[derive(Debug, Clone)]
pub struct Candidate {
    pub rank: usize,
    pub config: Configuration,
    pub prediction: Prediction,
    pub stats: StudyStats,
    /// Per-run (κ_max, β_max), for histograms.
    pub values: RunValues,
    pub passes: bool,
}

/// Everything the balance workflow found.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub continuous: Continuous,
    pub search: SearchStats,
    /// The measured payload as it is.
    pub unbalanced: StudyStats,
    /// Its per-run (κ_max, β_max).
    pub unbalanced_values: RunValues,
    pub unbalanced_passes: bool,
    /// A perfect correction (POIs and CoM zeroed) with today's measurement uncertainty.
    pub floor: StudyStats,
    pub floor_passes: bool,
    /// Factor by which the measurement uncertainty must shrink for the floor to pass.
    pub required_uncertainty_factor: Option<f64>,
    /// Plain-language advice when the measurement, not the weights, limits the result.
    pub advice: Option<String>,
    pub candidates: Vec<Candidate>,
    pub warnings: Vec<String>,
    pub measured_mean: DVector<f64>,
    pub measured_cov: DMatrix<f64>,
}

/// Runs the whole balance workflow.
pub fn run(session: &Session, m: &Measurement, hw: &Hardware, opts: &Options) -> Result<Outcome, DesignError> {
    let mean = m.state_mean();
    let cov = m.state_covariance();
    let mut installed = vec![None; hw.holes.len()];
    for (h, hole) in hw.holes.iter().enumerate() {
        if let Some(p) = &hole.occupied_by {
            installed[h] = hw.parts.iter().position(|x| &x.id == p);
        }
    }
    for &(h, p) in &opts.installed {
        installed[h] = Some(p);
    }
    let problem = Problem {
        base: state_to_props(&mean),
        hw,
        installed,
    };
    let mut warnings = Vec::new();
    let continuous = problem.continuous()?;
    if continuous.almost_solved {
        warnings.push("the QP solver reached only reduced accuracy (AlmostSolved) on some iteration".into());
    }
    let trimming = problem.installed.iter().any(|p| p.is_some());
    let (mut configs, search) = problem.discrete(&continuous, opts.candidates.max(1), hw.check.max_nodes)?;
    if trimming {
        match problem.trim(opts.candidates.max(1)) {
            Some(t) => configs = t,
            None => warnings.push(
                "no change of at most max_weights holes meets every tolerance: showing the best configurations instead"
                    .into(),
            ),
        }
    }
    if !search.complete {
        warnings.push(format!(
            "the exact search stopped at its limit ({} nodes): the best candidate is proven within {:.3e} of the optimum, not proven best",
            search.nodes, search.proven_gap
        ));
    }
    if search.linearisation_error > 0.5 * search.band {
        warnings.push(format!(
            "linearisation error {:.1e} exceeds half the re-evaluation band ({:.1e}): the exact ranking of the candidates is not guaranteed",
            search.linearisation_error, search.band
        ));
    }
    let opts_h = problem.options();
    let err = DesignError::Check;
    let (unbalanced, unbalanced_values) = check_values(hw, &mean, &cov, opts.runs, opts.seed).map_err(err)?;
    // Floor: the continuous optimum's moments with POIs and CoM corrected exactly,
    // carrying today's measurement covariance.
    let cont_props = problem.apply(&continuous.mass_by_hole_kg);
    let e = crate::inertia::elements(&cont_props.tensor_kg_m2);
    let floor_mean = DVector::from_vec(vec![e[0], e[1], e[2], 0.0, 0.0, 0.0, cont_props.mass_kg, 0.0, 0.0, 0.0]);
    let floor = check(hw, &floor_mean, &cov, opts.runs, opts.seed).map_err(err)?;
    let floor_passes = passes(hw, &floor);
    let mut candidates: Vec<Candidate> = Vec::new();
    for c in configs {
        let prediction = predict(&problem, &opts_h, &c.choice, &mean, &cov);
        let (stats, values) =
            check_values(hw, &prediction.mean, &prediction.covariance, opts.runs, opts.seed).map_err(err)?;
        let ok = passes(hw, &stats);
        candidates.push(Candidate {
            rank: 0,
            config: c,
            prediction,
            stats,
            values,
            passes: ok,
        });
    }
    let level = hw.requirements.level;
    candidates.sort_by(|a, b| {
        // A trim ranks the smallest change first; then, as for a new design, coning at
        // the requirement level, added mass, number of weights.
        let changes = if trimming {
            a.config.changed_holes.len().cmp(&b.config.changed_holes.len())
        } else {
            std::cmp::Ordering::Equal
        };
        changes
            .then(a.stats.coning_deg.at(level).total_cmp(&b.stats.coning_deg.at(level)))
            .then(a.config.weights_mass_kg.total_cmp(&b.config.weights_mass_kg))
            .then(a.config.weights.len().cmp(&b.config.weights.len()))
    });
    for (i, c) in candidates.iter_mut().enumerate() {
        c.rank = i + 1;
    }
    let (required, advice) = if floor_passes {
        (Some(1.0), None)
    } else {
        let f = required_uncertainty_factor(hw, &floor_mean, &cov, opts.runs.min(500), opts.seed);
        let k_floor = floor.coning_deg.at(level);
        let advice = match f {
            Some(f) => {
                let u_poi = m.tensor_u[3..].iter().copied().fold(0.0, f64::max);
                let rows = plan(session, m, None, Some(f * u_poi));
                let reps = rows.iter().filter_map(|r| r.repeats_per_set).max();
                Some(format!(
                    "measurement-limited: even a perfect correction gives κ = {k_floor:.2}° at {} (> {}°). \
                     More weights cannot fix this; the tensor uncertainty must shrink by a factor {:.1} \
                     (POI u to {:.1e} kg·m²){}",
                    level.key(),
                    hw.requirements.coning_deg,
                    1.0 / f,
                    f * u_poi,
                    reps.map_or(String::new(), |n| format!(
                        ": about {n} repeats per set, see `spinbal plan`"
                    ))
                ))
            }
            None => Some(format!(
                "measurement-limited: even a perfect correction gives κ = {k_floor:.2}° at {}, and a 64× better measurement would not pass: \
                 the dispersions other than mass properties exceed the requirement",
                level.key()
            )),
        };
        (f, advice)
    };
    Ok(Outcome {
        continuous,
        search,
        unbalanced_passes: passes(hw, &unbalanced),
        unbalanced,
        unbalanced_values,
        floor,
        floor_passes,
        required_uncertainty_factor: required,
        advice,
        candidates,
        warnings,
        measured_mean: mean,
        measured_cov: cov,
    })
}

impl Outcome {
    /// Two sentences on how the design went: the continuous optimum, and the discrete
    /// search with both gaps. Shared by the terminal output and the report.
    pub fn design_summary(&self) -> [String; 2] {
        let c = &self.continuous;
        let s = &self.search;
        let sig = crate::report::sig;
        [
            format!(
                "Continuous optimum (sequential QP, clarabel): {} g over {} holes, objective {} ({} iterations; \
                 linearisation error {:.1e}).",
                sig(c.added_mass_kg * 1e3, 3),
                c.mass_by_hole_kg.iter().filter(|m| m.abs() > 5e-5).count(),
                sig(c.objective, 3),
                c.iterations,
                c.linearisation_error
            ),
            format!(
                "Exact discrete search: {} nodes over {} holes, {}; gap to the continuous lower bound {}; \
                 the best candidate is proven within {} of the optimum of the linearised objective \
                 (linearisation error {:.1e}).",
                s.nodes,
                s.holes_searched,
                if s.complete {
                    "complete"
                } else {
                    "stopped at its limit: best found, not proven best"
                },
                sig(s.gap, 3),
                sig(s.proven_gap, 3),
                s.linearisation_error
            ),
        ]
    }
}

fn summary_json(s: &StudyStats, hw: &Hardware) -> serde_json::Value {
    serde_json::json!({
        "coning_deg": s.coning_deg,
        "b_field_deg": s.b_field_deg,
        "passes": passes(hw, s),
        "rejections": s.rejections,
    })
}

/// The `balance --json` document (interface-contract keys, plus extras).
pub fn outcome_json(hw: &Hardware, o: &Outcome) -> serde_json::Value {
    let names = super::design::residual_names(&hw.targets);
    let res = |r: &[f64]| -> serde_json::Value {
        names
            .iter()
            .zip(r)
            .map(|(n, v)| ((*n).to_string(), serde_json::json!(v)))
            .collect::<serde_json::Map<_, _>>()
            .into()
    };
    let by_hole: serde_json::Map<String, serde_json::Value> = hw
        .holes
        .iter()
        .zip(&o.continuous.mass_by_hole_kg)
        .map(|(h, m)| (h.id.clone(), serde_json::json!(m)))
        .collect();
    let candidates: Vec<serde_json::Value> = o
        .candidates
        .iter()
        .map(|c| {
            let u = c.prediction.u();
            let pm = &c.prediction.mean;
            serde_json::json!({
                "rank": c.rank,
                "weights": c.config.weights.iter().map(|&(h, p)| serde_json::json!({
                    "hole": hw.holes[h].id, "part": hw.parts[p].id, "mass_kg": hw.parts[p].mass_kg,
                    "material": hw.parts[p].material, "station": hw.holes[h].station, "plane": hw.holes[h].plane,
                })).collect::<Vec<_>>(),
                "changes": c.config.changed_holes.iter().map(|&h| hw.holes[h].id.clone()).collect::<Vec<_>>(),
                "added_mass_kg": c.config.weights_mass_kg,
                "delta_mass_kg": c.config.delta_mass_kg,
                "objective": c.config.objective,
                "residuals_scaled": res(&c.config.residuals),
                "predicted": {
                    "mass_kg": pm[6],
                    "mass_u_kg": u[6],
                    "com_m": [pm[7], pm[8], pm[9]],
                    "com_u_m": [u[7], u[8], u[9]],
                    "inertia": {
                        "order": crate::inertia::ELEMENT_NAMES,
                        "value": (0..6).map(|i| pm[i]).collect::<Vec<_>>(),
                        "u": (0..6).map(|i| u[i]).collect::<Vec<_>>(),
                    },
                    "inertia_ratios": [pm[2] / pm[0], pm[2] / pm[1]],
                },
                "coning_deg": c.stats.coning_deg,
                "b_field_deg": c.stats.b_field_deg,
                "passes": c.passes,
            })
        })
        .collect();
    serde_json::json!({
        "continuous": {
            "objective": o.continuous.objective,
            "added_mass_kg": o.continuous.added_mass_kg,
            "mass_kg_by_hole": by_hole,
            "residuals_scaled": res(&o.continuous.residuals),
            "iterations": o.continuous.iterations,
            "linearisation_error": o.continuous.linearisation_error,
        },
        "search": o.search,
        "front": o.search.front.iter().map(|f| serde_json::json!({
            "weights": f.weights,
            "objective": f.objective,
            "max_residual_ratio": f.max_residual_ratio,
            "added_mass_kg": f.added_mass_kg,
            "proven": f.proven,
            "lower_bound": f.lower_bound,
            "configuration": f.config.weights.iter().map(|&(h, p)| serde_json::json!({
                "hole": hw.holes[h].id, "part": hw.parts[p].id,
            })).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "unbalanced": summary_json(&o.unbalanced, hw),
        "floor": {
            "coning_deg": o.floor.coning_deg,
            "b_field_deg": o.floor.b_field_deg,
            "passes": o.floor_passes,
            "required_uncertainty_factor": o.required_uncertainty_factor,
            "advice": o.advice,
        },
        "candidates": candidates,
        "requirements": {
            "coning_deg": hw.requirements.coning_deg,
            "b_field_deg": hw.requirements.b_field_deg,
            "level": hw.requirements.level.key(),
        },
        "targets": hw.targets,
        "warnings": o.warnings,
    })
}
