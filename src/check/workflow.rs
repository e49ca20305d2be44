//! The balance workflow on a measured payload: continuous design → K discrete
//! candidates → uncertainty-aware prediction → Monte Carlo check of the unbalanced
//! payload, the measurement floor and every candidate → ranking and advice.

use super::study::{FloorComparison, RunValues, check_values, required_uncertainty_factor};
use super::wording::{band_excess, node_count, search_nodes};
pub use super::wording::{complete_search_proof, counted, exact_clause, plural, stop_limit, stopped_search_proof};
use crate::balance::design::{Configuration, Continuous, DesignError, FrontPoint, Limit, Problem, SearchStats};
use crate::balance::hardware::{Hardware, Targets};
use crate::balance::predict::predict;
use crate::balance::sheet::{Action, actions};
use crate::check::verdict::{self, Installation, Verdict};
use crate::format::sig;
use crate::mass_properties::{Covariance, Estimate, MassProperties};
use crate::measure::session::Session;
use crate::measure::{Measurement, plan};
use crate::montecarlo::StudyStats;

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
    /// Predicted mass properties with covariance (measurement, weight and hole
    /// tolerances).
    pub prediction: Estimate,
    pub stats: StudyStats,
    /// Per-run (κ_max, β_max), for histograms.
    pub values: RunValues,
    /// The one verdict ([`crate::check::verdict::configuration`]).
    pub verdict: Verdict,
    /// What the technician does to get here from the installed weights (every weight
    /// an addition for a new design).
    pub actions: Vec<Action>,
    /// κ at the requirement level against rank 1's, paired run by run (common random
    /// numbers): `a` rank 1, `b` this candidate, `difference` this − rank 1, each with
    /// its 95 % interval. Set by the ranking.
    pub versus_first: Option<crate::stats::Paired>,
}

impl Candidate {
    /// Whether the candidate meets every requirement row.
    pub fn passes(&self) -> bool {
        self.verdict.passes
    }

    /// What the candidate does, as every summary says it: `7 weights, 34.05 g` for a
    /// new design; for a trim the actions and the signed mass change, `add 1 weight
    /// (+1.45 g): 11 weights, 44.20 g in all`, `remove 2 weights (−11.90 g): …`.
    pub fn change_text(&self) -> String {
        let w = self.config.weights.len();
        let total = format!(
            "{w} weight{}, {:.2} g",
            if w == 1 { "" } else { "s" },
            self.config.weights_mass_kg * 1e3
        );
        let is_new = self
            .actions
            .iter()
            .all(|a| a.kind == crate::balance::sheet::ActionKind::Add)
            && self.actions.len() == self.config.weights.len();
        if is_new {
            return total;
        }
        if self.actions.is_empty() {
            return format!("no change: keep the {total} installed");
        }
        let count = |k: crate::balance::sheet::ActionKind| self.actions.iter().filter(|a| a.kind == k).count();
        let mut what = Vec::new();
        for (k, word) in [
            (crate::balance::sheet::ActionKind::Add, "add"),
            (crate::balance::sheet::ActionKind::Replace, "replace"),
            (crate::balance::sheet::ActionKind::Remove, "remove"),
        ] {
            let n = count(k);
            if n > 0 {
                what.push(format!("{word} {n} weight{}", if n == 1 { "" } else { "s" }));
            }
        }
        let d = self.config.delta_mass_kg * 1e3;
        format!(
            "{} ({}{:.2} g): {total} in all",
            what.join(", "),
            if d < 0.0 { "−" } else { "+" },
            d.abs()
        )
    }

    /// κ at the requirement level with its 95 % interval, in degrees: `1.99 [1.94,
    /// 2.05]` (every candidate table shows this).
    pub fn coning_text(&self, level: crate::stats::Level) -> String {
        use crate::format::{interval, sig};
        match &self.versus_first {
            Some(p) => format!("{} {}", sig(p.b.value, 3), interval(&p.b.ci95)),
            None => sig(self.stats.coning_deg.at(level), 3),
        }
    }

    /// κ − rank 1's κ, paired run by run, with its 95 % interval and whether it is
    /// beyond the Monte Carlo noise: `+0.031 [0.025, 0.037]`, `−0.002 [−0.004, 0.001]
    /// (noise)`, `— (rank 1)`.
    pub fn versus_first_text(&self) -> String {
        use crate::format::{interval, sig};
        match &self.versus_first {
            _ if self.rank == 1 => "— (rank 1)".into(),
            Some(p) => format!(
                "{}{} {}{}",
                if p.difference.value >= 0.0 { "+" } else { "" },
                sig(p.difference.value, 2),
                interval(&p.difference.ci95),
                if p.agree() { " (noise)" } else { "" }
            ),
            None => "—".into(),
        }
    }
}

/// The ranking rule in one sentence, as every candidate table's caption and
/// docs/balancing.md state it ([`rank`]).
pub const RANKING_RULE: &str = "Ranked: candidates that pass before those that fail (a trim: fewest changed holes first); then by κ only where the paired difference (the same Monte Carlo runs, common random numbers) is beyond the noise — within it, fewer weights first, then less added mass. κ with its 95 % interval; κ − rank 1 paired run by run, \"(noise)\" when its interval contains 0.";

/// The payload as measured, through the same check and verdict as a candidate.
#[derive(Debug, Clone)]
pub struct Unbalanced {
    pub stats: StudyStats,
    pub values: RunValues,
    pub verdict: Verdict,
}

/// A perfect correction (POIs and CoM zeroed) with today's measurement uncertainty.
#[derive(Debug, Clone)]
pub struct Floor {
    pub stats: StudyStats,
    /// Per-run (κ_max, β_max): run i saw the same dispersions as run i of every
    /// candidate ([`super::study`], common random numbers).
    pub values: RunValues,
    /// The Monte Carlo rows only: the floor is not a configuration
    /// ([`crate::check::verdict::study`]).
    pub verdict: Verdict,
    /// Factor by which the measurement uncertainty must shrink for the floor to pass.
    pub required_uncertainty_factor: Option<f64>,
    /// Plain-language advice when the measurement, not the weights, limits the result.
    pub advice: Option<String>,
}

/// A point of the weights-versus-residual front with its Monte Carlo check (the same
/// seed as every candidate: common random numbers).
#[derive(Debug, Clone)]
pub struct FrontCheck {
    pub point: FrontPoint,
    pub stats: StudyStats,
    /// The one verdict ([`crate::check::verdict::configuration`]).
    pub verdict: Verdict,
}

/// Everything the balance workflow found.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub continuous: Continuous,
    pub search: SearchStats,
    pub unbalanced: Unbalanced,
    pub floor: Floor,
    /// Ranked: every candidate that passes before any that does not.
    pub candidates: Vec<Candidate>,
    /// The weights-versus-residual front, each point checked (empty for a trim).
    pub front: Vec<FrontCheck>,
    /// The workflow's own warnings (search, checks, advice).
    pub warnings: Vec<String>,
    /// The measurement's warnings, which every view of the outcome repeats beside the
    /// workflow's: a warning of a stage the command ran is never dropped.
    pub measurement_warnings: Vec<String>,
    /// The floor against the recommended candidate, paired run by run (`None` without
    /// a candidate).
    pub floor_comparison: Option<FloorComparison>,
    /// The measured mass properties with their covariance.
    pub measured: Estimate,
    /// Whether this was a trim of installed weights (`--installed`).
    pub trimming: bool,
    /// The candidates are the trim's smallest changes that meet every tolerance, not the
    /// exact search's (a trim that found one).
    pub trimmed: bool,
    /// The part installed in each hole when the payload was measured.
    pub installed: Vec<Option<usize>>,
    /// Monte Carlo runs per study and the seed every study shared.
    pub runs: u64,
    pub seed: u64,
}

impl Outcome {
    /// The recommended candidate (rank 1), if any.
    pub fn recommended(&self) -> Option<&Candidate> {
        self.candidates.first()
    }

    /// Monte Carlo studies of `runs` runs the check stage ran: the unbalanced payload, the
    /// floor, every candidate and every front point that is not a candidate (a failing
    /// floor's bisection adds studies of at most 500 runs, not counted).
    pub fn studies(&self) -> usize {
        let own_front = self.front.iter().filter(|f| twin(&f.point, &self.candidates).is_none());
        2 + self.candidates.len() + own_front.count()
    }

    /// The overall verdict: the recommended candidate's (no candidate never passes).
    pub fn passes(&self) -> bool {
        self.recommended().is_some_and(Candidate::passes)
    }

    /// Adds a requirement that holds for the payload as a whole (the verification of
    /// its installation, [`crate::check::verdict::installation_verified`]) to every verdict:
    /// the payload as measured, every candidate and every front point. The ranking is
    /// unchanged: the row is the same for all of them.
    pub fn require(&mut self, row: &crate::check::verdict::Row) {
        self.unbalanced.verdict.require(row.clone());
        for c in &mut self.candidates {
            c.verdict.require(row.clone());
        }
        for f in &mut self.front {
            f.verdict.require(row.clone());
        }
    }
}

/// The design problem for a measured payload and its installed weights.
fn problem<'a>(measured: &Estimate, hw: &'a Hardware, opts: &Options) -> Problem<'a> {
    let mut installed = vec![None; hw.holes.len()];
    for (h, hole) in hw.holes.iter().enumerate() {
        if let Some(p) = &hole.occupied_by {
            installed[h] = hw.parts.iter().position(|x| &x.id == p);
        }
    }
    for &(h, p) in &opts.installed {
        installed[h] = Some(p);
    }
    Problem {
        base: measured.value,
        hw,
        installed,
    }
}

/// Continuous optimum and discrete configurations (a trim when weights are installed).
fn design(
    problem: &Problem,
    opts: &Options,
    warnings: &mut Vec<String>,
) -> Result<(Continuous, Vec<Configuration>, SearchStats, bool), DesignError> {
    // An installed weight stays where the technician put it, even where the design
    // rules would not place it: say so, since a trim may keep it.
    for (h, p) in problem.installed.iter().enumerate() {
        if let Some(p) = *p
            && !problem.hw.fits(h, p)
        {
            let (hole, part) = (&problem.hw.holes[h], &problem.hw.parts[p]);
            warnings.push(format!(
                "installed {} ({:.2} g, {} mm) in {} is outside the hole's limits (max {:.2} g{}): kept as installed, never added by a design",
                part.id,
                part.mass_kg * 1e3,
                part.length_mm,
                hole.id,
                hole.max_mass_kg * 1e3,
                hole.max_length_mm.map_or(String::new(), |l| format!(", {l} mm"))
            ));
        }
    }
    problem.check_searchable()?;
    let continuous = problem.continuous()?;
    if continuous.almost_solved {
        warnings.push("the QP solver reached only reduced accuracy (AlmostSolved) on some iteration".into());
    }
    let k = opts.candidates.max(1);
    // A trim's candidates are its smallest changes that meet every tolerance; the exact
    // search beside them is only the optimum for comparison (and the fallback when no
    // small change meets them).
    let trim = if problem.installed.iter().any(|p| p.is_some()) {
        let t = problem.trim(k);
        if t.is_none() {
            warnings.push(
                "no change of at most max_weights holes meets every tolerance: showing the best configurations instead"
                    .into(),
            );
        }
        t
    } else {
        None
    };
    let max_nodes = search_nodes(problem.hw.check.max_nodes, trim.is_some());
    let (mut configs, search) = problem.discrete(&continuous, k, max_nodes)?;
    // Whether the candidates are the trim's (smallest change), not the search's.
    let trimmed = trim.is_some();
    if let Some(t) = trim {
        configs = t;
    }
    if !search.complete {
        warnings.push(format!(
            "the exact search stopped at its {} after {}: {}",
            stop_limit(&problem.hw.check, &search, trimmed),
            node_count(search.nodes),
            stopped_search_proof(&search, trimmed)
        ));
    }
    // A stopped search whose tails the memory limit shortened: the key that would let
    // it search deeper (160 holes by default: three-weight tails need 3.8 GB).
    if let (false, Some(mb)) = (search.complete, search.longer_table_mb) {
        warnings.push(format!(
            "the exact search's tails stop at {} weights: {}-weight tails would take {} MB, above [check] max_table_mb = {}; \
             on a machine with the memory, raising it lets the search prove more",
            search.tail_weights,
            search.tail_weights + 1,
            crate::format::sig(mb, 2),
            problem.hw.check.max_table_mb
        ));
    }
    if !search.exact_proven && !search.within_half_band() {
        let what = if trimmed {
            "the search's lowest-objective configuration is not guaranteed on the exact objective"
        } else {
            "the exact ranking of the candidates is not guaranteed"
        };
        warnings.push(format!("{}: {what}", band_excess(&search)));
    }
    Ok((continuous, configs, search, trimmed))
}

/// The floor's mass properties: the continuous optimum's moments with POIs and CoM
/// corrected exactly, carrying today's measurement covariance.
fn floor_estimate(problem: &Problem, continuous: &Continuous, measured: &Estimate) -> Estimate {
    let c = problem.apply(&continuous.mass_by_hole_kg);
    let e = c.elements();
    Estimate {
        value: MassProperties {
            mass_kg: c.mass_kg,
            com_g_m: nalgebra::Vector3::zeros(),
            tensor_kg_m2: crate::inertia::tensor_from_elements(&[e[0], e[1], e[2], 0.0, 0.0, 0.0]),
        },
        covariance: Covariance(measured.covariance.0),
    }
}

/// Checks one configuration: prediction, Monte Carlo, verdict.
fn candidate(
    problem: &Problem,
    hw: &Hardware,
    measured: &Estimate,
    config: Configuration,
    opts: &Options,
) -> Result<Candidate, DesignError> {
    let prediction = predict(problem, &problem.options(), &config.choice, measured);
    let (stats, values) = check_values(hw, &prediction, opts.runs, opts.seed).map_err(DesignError::Check)?;
    let installation = Installation {
        weights: config.weights.len(),
        added_mass_kg: config.weights_mass_kg,
    };
    let mut verdict = verdict::configuration(&hw.requirements, &hw.targets, &prediction, &stats, Some(installation));
    verdict.set_study_intervals(&values, hw.requirements.level, opts.seed);
    let actions = actions(&problem.installed, &config.weights);
    Ok(Candidate {
        actions,
        versus_first: None,
        rank: 0,
        config,
        prediction,
        stats,
        values,
        verdict,
    })
}

/// Checks a front point; a point that is also a candidate reuses the candidate's study
/// (same seed, so the same runs).
fn front_check(
    problem: &Problem,
    hw: &Hardware,
    measured: &Estimate,
    point: &FrontPoint,
    candidates: &[Candidate],
    opts: &Options,
) -> Result<FrontCheck, DesignError> {
    let (stats, verdict) = match twin(point, candidates) {
        Some(c) => (c.stats.clone(), c.verdict.clone()),
        None => {
            let c = candidate(problem, hw, measured, point.config.clone(), opts)?;
            (c.stats, c.verdict)
        }
    };
    Ok(FrontCheck {
        point: point.clone(),
        stats,
        verdict,
    })
}

/// The candidate that is the same configuration as a front point, if any.
fn twin<'c>(point: &FrontPoint, candidates: &'c [Candidate]) -> Option<&'c Candidate> {
    candidates.iter().find(|c| c.config.choice == point.config.choice)
}

/// Ranks candidates (docs/balancing.md, "The check and the ranking"): passing before
/// failing; a trim then the smallest change; then by coning at the requirement level
/// only where the paired difference is beyond the Monte Carlo noise. Rank by rank, the
/// next is chosen among the remaining candidates of the best class whose κ agrees with
/// the lowest one (paired 95 % interval of the difference contains 0): the one with
/// the fewest weights, then the least added mass, then the lowest κ. Every candidate
/// then carries its paired comparison with rank 1.
fn rank(candidates: &mut Vec<Candidate>, hw: &Hardware, trimming: bool, seed: u64) {
    let level = hw.requirements.level;
    let class = |c: &Candidate| (!c.passes(), if trimming { c.config.changed_holes.len() } else { 0 });
    let kappa = |c: &Candidate| c.stats.coning_deg.at(level);
    let mut left: Vec<Candidate> = std::mem::take(candidates);
    left.sort_by(|a, b| class(a).cmp(&class(b)).then(kappa(a).total_cmp(&kappa(b))));
    while !left.is_empty() {
        // `left[0]`: the lowest κ of the best class left (sorted above, order kept).
        let best_class = class(&left[0]);
        let pick = (0..left.len())
            .filter(|&i| class(&left[i]) == best_class)
            .filter(|&i| i == 0 || paired_coning(&left[0], &left[i], level, seed).agree())
            .min_by(|&i, &j| {
                let (a, b) = (&left[i], &left[j]);
                a.config
                    .weights
                    .len()
                    .cmp(&b.config.weights.len())
                    .then(a.config.weights_mass_kg.total_cmp(&b.config.weights_mass_kg))
                    .then(kappa(a).total_cmp(&kappa(b)))
            })
            .unwrap_or(0);
        candidates.push(left.remove(pick));
    }
    let first = candidates.first().cloned();
    for (i, c) in candidates.iter_mut().enumerate() {
        c.rank = i + 1;
        c.versus_first = first.as_ref().map(|f| paired_coning(f, c, level, seed));
    }
}

/// κ of `b` against `a`, paired run by run ([`crate::stats::paired`]).
fn paired_coning(a: &Candidate, b: &Candidate, level: crate::stats::Level, seed: u64) -> crate::stats::Paired {
    let k = |c: &Candidate| c.values.iter().map(|x| x.0).collect::<Vec<f64>>();
    crate::stats::paired(&k(a), &k(b), level, seed)
}

/// The measurement floor, and when it fails, how much better the measurement must be.
fn floor(
    session: &Session,
    m: &Measurement,
    hw: &Hardware,
    est: &Estimate,
    opts: &Options,
) -> Result<Floor, DesignError> {
    let (stats, values) = check_values(hw, est, opts.runs, opts.seed).map_err(DesignError::Check)?;
    let mut verdict = verdict::study(&hw.requirements, &stats);
    verdict.set_study_intervals(&values, hw.requirements.level, opts.seed);
    if verdict.passes {
        return Ok(Floor {
            stats,
            values,
            verdict,
            required_uncertainty_factor: Some(1.0),
            advice: None,
        });
    }
    // NOTE: 500 runs per bisection step: the factor only needs ~10 % accuracy.
    let f = required_uncertainty_factor(hw, est, opts.runs.min(500), opts.seed);
    // What fails, row by row: β, non-finite runs or drift can fail a floor whose κ meets
    // its requirement, and the advice must not then speak of κ.
    let failing = verdict
        .rows
        .iter()
        .filter(|r| !r.passes)
        .map(|r| format!("{} = {} ({})", r.label, r.value_text(), r.limit_text()))
        .collect::<Vec<_>>()
        .join("; ");
    let advice = match f {
        Some(f) => {
            let u_poi = m.tensor_u[3..].iter().copied().fold(0.0, f64::max);
            let rows = plan(session, m, None, Some(f * u_poi));
            let reps = rows.iter().filter_map(|r| r.repeats_per_set).max();
            format!(
                "measurement-limited: even a perfect correction fails: {failing}. \
                 More weights cannot fix this; the tensor uncertainty must shrink by a factor {:.1} \
                 (POI u to {:.1e} kg·m²){}",
                1.0 / f,
                f * u_poi,
                reps.map_or(String::new(), |n| format!(
                    ": about {n} repeats per set, see `spinbal plan`"
                ))
            )
        }
        None => format!(
            "even a perfect correction fails: {failing}, and a 64× better measurement would not pass: \
             the dispersions other than mass properties exceed the requirement"
        ),
    };
    Ok(Floor {
        stats,
        values,
        verdict,
        required_uncertainty_factor: f,
        advice: Some(advice),
    })
}

/// The design stage's result: what the check stage takes (the Monte Carlo studies of
/// the unbalanced payload, the floor, the candidates and the front).
#[derive(Debug, Clone)]
pub struct Designed {
    /// The part installed in each hole (the design's trim, if any).
    installed: Vec<Option<usize>>,
    measured: Estimate,
    continuous: Continuous,
    configs: Vec<Configuration>,
    search: SearchStats,
    /// The candidates are a trim's smallest changes, not the search's.
    trimmed: bool,
    warnings: Vec<String>,
}

/// Runs the whole balance workflow: [`design_stage`], then [`check_stage`].
pub fn run(session: &Session, m: &Measurement, hw: &Hardware, opts: &Options) -> Result<Outcome, DesignError> {
    let designed = design_stage(m, hw, opts)?;
    check_stage(session, m, hw, opts, designed)
}

/// The tolerances tighter than the measurement resolves: each residual whose measured
/// standard uncertainty exceeds its `[targets]` tolerance. A design meets such a
/// tolerance on the measured values only; a re-measurement cannot confirm it, and a trim
/// aimed at it moves weights on noise.
pub fn unresolved_tolerances(measured: &Estimate, t: &Targets) -> Option<String> {
    use crate::mass_properties::{ENTRY_NAMES, entry};
    let u = measured.covariance.u();
    let over = |names: &[usize], tol: f64, unit: &str, key: &str| {
        let hits: Vec<String> = names
            .iter()
            .filter(|&&i| u[i] > tol)
            .map(|&i| format!("u({}) = {}", ENTRY_NAMES[i], sig(u[i], 2)))
            .collect();
        (!hits.is_empty()).then(|| format!("{} {unit} exceed [targets] {key} = {}", hits.join(", "), sig(tol, 2)))
    };
    let dixx = measured.ixx_minus_iyy_kg_m2().u;
    let parts: Vec<String> = [
        over(&[entry::COM, entry::COM + 1], t.com_xy_m, "m", "com_xy_m"),
        // Pxy, Pxz, Pyz follow the three moments ([`ENTRY_NAMES`]).
        over(
            &[entry::TENSOR + 3, entry::TENSOR + 4, entry::TENSOR + 5],
            t.poi_kg_m2,
            "kg·m²",
            "poi_kg_m2",
        ),
        (dixx > t.ixx_minus_iyy_kg_m2).then(|| {
            format!(
                "u(Ixx − Iyy) = {} kg·m² exceeds [targets] ixx_minus_iyy_kg_m2 = {}",
                sig(dixx, 2),
                sig(t.ixx_minus_iyy_kg_m2, 2)
            )
        }),
    ]
    .into_iter()
    .flatten()
    .collect();
    (!parts.is_empty()).then(|| {
        format!(
            "the measurement does not resolve every tolerance: {}; a residual within such a tolerance is met on the \
             measured values, not confirmed by them, and a trim aimed at it may move weights on the measurement's \
             noise (spinbal plan shows what more readings reach)",
            parts.join("; ")
        )
    })
}

/// The continuous design and the exact discrete search (or the trim).
pub fn design_stage(m: &Measurement, hw: &Hardware, opts: &Options) -> Result<Designed, DesignError> {
    crate::montecarlo::check_runs(opts.runs).map_err(|e| DesignError::Check(format!("--runs: {e}")))?;
    let measured = m.estimate();
    if !measured.is_finite() {
        return Err(DesignError::Check(
            "the measured covariance is not finite (an input uncertainty overflowed): nothing can be checked".into(),
        ));
    }
    let problem = problem(&measured, hw, opts);
    let mut warnings: Vec<String> = unresolved_tolerances(&measured, &hw.targets).into_iter().collect();
    let (continuous, configs, search, trimmed) = design(&problem, opts, &mut warnings)?;
    Ok(Designed {
        installed: problem.installed.clone(),
        measured,
        continuous,
        configs,
        search,
        trimmed,
        warnings,
    })
}

/// Every Monte Carlo check of a design, the ranking and the warnings of the checks. The
/// design's own installation is used; `opts.installed` is not read again.
pub fn check_stage(
    session: &Session,
    m: &Measurement,
    hw: &Hardware,
    opts: &Options,
    designed: Designed,
) -> Result<Outcome, DesignError> {
    crate::montecarlo::check_runs(opts.runs).map_err(|e| DesignError::Check(format!("--runs: {e}")))?;
    let Designed {
        installed,
        measured,
        continuous,
        configs,
        search,
        trimmed,
        mut warnings,
    } = designed;
    let problem = Problem {
        base: measured.value,
        hw,
        installed,
    };
    let trimming = problem.installed.iter().any(|p| p.is_some());
    let (stats, values) = check_values(hw, &measured, opts.runs, opts.seed).map_err(DesignError::Check)?;
    let mut verdict = verdict::configuration(&hw.requirements, &hw.targets, &measured, &stats, None);
    verdict.set_study_intervals(&values, hw.requirements.level, opts.seed);
    let unbalanced = Unbalanced { verdict, stats, values };
    let floor = floor(session, m, hw, &floor_estimate(&problem, &continuous, &measured), opts)?;
    let mut candidates = configs
        .into_iter()
        .map(|c| candidate(&problem, hw, &measured, c, opts))
        .collect::<Result<Vec<_>, _>>()?;
    rank(&mut candidates, hw, trimming, opts.seed);
    let front = search
        .front
        .iter()
        .map(|p| front_check(&problem, hw, &measured, p, &candidates, opts))
        .collect::<Result<Vec<_>, _>>()?;
    let floor_comparison = candidates
        .first()
        .map(|c| FloorComparison::new(&floor.values, &c.values, hw.requirements.level, opts.seed));
    for w in unbalanced.stats.warnings(opts.runs, hw.requirements.level) {
        warnings.push(format!("unbalanced payload check: {w}"));
    }
    if let Some(best) = candidates.first() {
        for w in best.stats.warnings(opts.runs, hw.requirements.level) {
            warnings.push(format!("recommended candidate check: {w}"));
        }
    }
    let mut outcome = Outcome {
        continuous,
        search,
        unbalanced,
        floor,
        candidates,
        front,
        warnings,
        measurement_warnings: m.warnings.clone(),
        floor_comparison,
        measured,
        trimming,
        trimmed,
        installed: problem.installed.clone(),
        runs: opts.runs,
        seed: opts.seed,
    };
    if let Some(en) = m.prior.as_ref().and_then(|p| p.largest_fused_en()) {
        outcome.require(&verdict::prior_agrees(en));
    }
    Ok(outcome)
}

impl Outcome {
    /// Two sentences on how the design went: the continuous optimum, and the discrete
    /// search with both gaps. Shared by the terminal output and the report.
    pub fn design_summary(&self) -> [String; 2] {
        let c = &self.continuous;
        let s = &self.search;
        let sig = crate::format::sig;
        [
            format!(
                "Continuous optimum (sequential QP, clarabel): {} {:.2} g{} over {}, objective {} ({} iterations; \
                 linearisation error {}).",
                if c.added_mass_kg < 0.0 { "takes out" } else { "adds" },
                c.added_mass_kg.abs() * 1e3,
                if self.trimming { " net" } else { "" },
                plural(c.mass_by_hole_kg.iter().filter(|m| m.abs() > 5e-5).count(), "hole"),
                sig(c.objective, 3),
                c.iterations,
                sig(c.linearisation_error, 2)
            ),
            format!(
                "Exact discrete search: {} over {}, {}; gap to the continuous lower bound {} \
                 (linearisation error {}).",
                node_count(s.nodes),
                plural(s.holes_searched, "hole"),
                match s.stopped_by {
                    None => format!("complete: {}", complete_search_proof(s, self.trimmed)),
                    Some(Limit::Time) =>
                        format!("stopped at its time limit: {}", stopped_search_proof(s, self.trimmed)),
                    Some(Limit::Nodes) =>
                        format!("stopped at its node limit: {}", stopped_search_proof(s, self.trimmed)),
                },
                sig(s.gap, 3),
                sig(s.linearisation_error, 2)
            ),
        ]
    }
}

#[cfg(test)]
mod tests;
