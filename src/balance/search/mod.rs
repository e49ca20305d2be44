//! The exact discrete search (docs/balancing.md, "Exact discrete search"): the K best
//! weight configurations of the linearised objective, proven by a meet-in-the-middle
//! branch-and-bound split by the number of changed holes k, then re-evaluated with the
//! exact update.
//!
//! The objective of a configuration with k changed holes is
//!
//! ```text
//! f = ½‖r_lin‖² + λ Σ Δm + μ k,     r_lin = r(d*) + G (d − d*)
//! ```
//!
//! linearised at the incumbent d* (so exact there). For a fixed k the per-weight cost μk
//! is a constant, which removes the weak per-weight relaxation of a single search over
//! all k. A configuration at search positions q₁ < … < q_k is split into its head (the
//! first k − t weights) and its tail (the last t ≤ 3). Heads are enumerated depth first,
//! each node bounded by the count-constrained convex-hull relaxation of [`bounds`]
//! (at the parent's z for a first bound, refined by Frank–Wolfe above the last head
//! level); every head that passes is completed by one query of the tail tables of
//! [`tails`], whose bound is exact. The relaxation cannot see that a few discrete
//! weights reach only some residuals — the gap between the relaxation and the optimum —
//! and the tail query is where that gap is closed.
//!
//! The children of each count's root are searched in parallel (rayon), each branch
//! against its own copy of the pool, so the result and the counts do not depend on the
//! number of threads; the first child of each level down to
//! [`enumerate::LEFTMOST_DEPTH`] weights goes first, so that its siblings start from
//! what it found, and the lead ([`Problem::lead`]) searches the incumbent's count's
//! leftmost subtree before all counts (docs/balancing.md, "Exact discrete search").
//! Every configuration whose linearised objective is within a band δ of the K-th best
//! is kept and re-evaluated exactly; the K candidates are the K best by the exact
//! objective. An a-priori bound of the linearisation error over every configuration the
//! search can prune ([`exactness`]) says whether they are proven the K best of the exact
//! objective too.
//!
//! # Layout
//!
//! This module holds the statistics, the entry points ([`Problem::discrete`],
//! [`Problem::discrete_within`]), the linearisation point and the seeds; [`front`] the
//! weights-versus-residual front; [`space`] the search space, its nodes and
//! reduced-cost fixing; [`pool`] the K best and the band; [`enumerate`] the
//! branch-and-bound; [`lead`] the lead; [`local`] the local search on the linear model;
//! [`bounds`] the relaxation; [`tails`] the tail tables; [`exactness`] the a-priori
//! bound of the linearisation error.
//!
//! # Invariants
//!
//! What the search proves is the ranking of the *linearised* objective f (above); the
//! exact objective is evaluated for the configurations the pool keeps, those within the
//! band δ of the K-th best linearised objective (I4), and bounded a priori for all others
//! (I11): the ranking is proven for the exact objective only where that bound closes the
//! gap. Stock, the weight count of a trim and the inertia ratios are left out of every
//! bound and enforced at the leaves.
//!
//! 1. **Bounds are valid.** Every node's bound is at most the linearised objective of
//!    every completion below it within the added-mass budget: φ(z, ν) at any z and ν ≥ 0
//!    (the count-constrained convex-hull relaxation with the budget's multiplier,
//!    [`bounds`]; a child's first bound at its parent's point, raised by Frank–Wolfe,
//!    never below its parent's); a tail-table box bounds every tail in it exactly
//!    ([`tails`]).
//!    Checked by: `bound_is_below_every_choice_and_tight_on_a_hull`,
//!    `budget_bound_is_below_every_choice_within_the_budget`,
//!    `every_box_holds_its_tails_and_is_the_union_of_its_children`,
//!    `query_returns_exactly_the_tails_below_the_threshold`.
//! 2. **Reduced-cost fixing rules out only what cannot enter the pool.** A position
//!    ruled out at a node is used by no completion below the node whose linearised
//!    objective is under the threshold, and the smallest bound of those ruled out is
//!    recorded as cut.
//!    Checked by: `ruled_out_positions_hold_no_choice_below_the_threshold`.
//! 3. **Nothing below the threshold is pruned.** A node, tail or leaf is dropped only at
//!    a bound or objective ≥ the pool's threshold ([`pool`]: ∞ until K leaves, then the
//!    K-th best + δ, or the last leaf of a full pool), and that bound is recorded for its
//!    count; the threshold only falls. Every count of changes that can be valid is
//!    searched (0 up to `max_weights` + the installed weights, the free holes and the
//!    stock). So a complete search has every valid configuration whose linearised
//!    objective is below the final threshold in its pool: the K best of the linearised
//!    objective, each once.
//!    Checked by: `exact_search_matches_brute_force_on_small_layouts`,
//!    `a_random_small_layout_has_the_brute_force_k_best`,
//!    `a_trim_may_change_more_holes_than_max_weights`,
//!    `stock_and_count_limits_are_respected`.
//! 4. **The band stated is covered.** The pool keeps every configuration offered within
//!    δ of the K-th best linearised objective, at most [`pool::MAX_BANDED`] beyond the
//!    K; a full pool prunes at its last leaf and states the band it still covers
//!    ([`SearchStats::band`] ≤ δ). Every configuration kept is re-evaluated exactly and
//!    the K candidates are the K lowest exact objectives among them. The largest
//!    |exact − linearised| over them is `linearisation_error`; when a complete search
//!    finds it above δ/2 with the whole δ covered, it searches once more at δ = 4 ×
//!    that error and keeps the result if that completes. The configurations outside the
//!    band are never evaluated exactly: what holds for them is I11.
//!    Checked by: `a_full_pool_states_the_band_it_covers`,
//!    `a_narrow_band_is_widened_to_the_linearisation_error`,
//!    `val_example_optimum_matches_the_independent_reference` (tests/balance.rs).
//! 5. **A complete search does not depend on the threads.** Each branch of a count's
//!    root searches from its own copy of the pool and the branches are merged in order,
//!    so candidates, node and query counts and bounds are the same on any number of
//!    threads. A search stopped by a limit is not (where it stops depends on timing);
//!    the front's node-limited searches are therefore sequential.
//!    Checked by: `a_complete_search_is_the_same_on_any_number_of_threads`.
//! 6. **A stopped search states a valid bound.** `open_bound` is the smallest bound left
//!    open or the best linearised objective found, whichever is lower: never above the
//!    linearised optimum; `proven_gap` = best − `open_bound` ≥ 0 is the proven gap of the
//!    *best* candidate only (the ranking of the other K − 1 stays open), and
//!    `stopped_by` names the limit.
//!    Checked by: `a_stopped_search_never_states_a_bound_above_the_optimum`,
//!    `val_example_optimum_matches_the_independent_reference` (tests/balance.rs).
//! 7. **The node limit is kept.** A node-limited search stops past its limit only by the
//!    nodes its threads search before they next look at the shared count (64 each).
//!    Checked by: `a_node_limited_search_stops_at_its_limit`.
//! 8. **The lead changes the order, not the result.** A complete search finds the same
//!    pool with or without the lead; a lead its share cuts is undone (pool, records and
//!    counts as before it); a lead the search's own limit stops is kept, its bound
//!    valid (I6).
//!    Checked by: `a_lead_cut_by_its_share_is_undone`, `a_lead_the_node_limit_stops_is_kept`.
//! 9. **The front states what it proved.** A point is `proven` only if no pruned or
//!    open node of its count has a lower bound than its linearised objective, and its
//!    `lower_bound` is never above that objective.
//!    Checked by: `val_example_optimum_matches_the_independent_reference` (tests/balance.rs).
//! 10. **No index wraps.** A layout with more than 256 changes of one hole or 65 534
//!     hole options is refused, never searched with wrapped indices.
//!     Checked by: `a_layout_beyond_the_tables_indices_is_named`.
//! 11. **"Proven for the exact objective" is proven.** Every valid configuration outside
//!     a complete search's pool has a linearised objective ≥ T = the K-th best's + the
//!     band covered (I3, I4); [`exactness::Curvature::lower_bound`] bounds the exact
//!     objective of every valid configuration with a linearised objective ≥ T from below
//!     (the exact second-order terms of the update, bounded over the added-mass budget,
//!     the weight count and the mass-and-change cost; the Jacobian's finite-difference
//!     error included). `exact_proven` is set only if that bound is at least the K-th
//!     best exact objective among the configurations ranked; `linearisation_bound` = T −
//!     the bound and `exact_margin` = T − the K-th best exact objective are stated
//!     either way.
//!     Checked by: `the_bound_holds_on_random_configurations_within_the_budget`,
//!     `one_weight_on_a_centred_payload_has_the_analytic_error`,
//!     `the_lower_bound_is_below_the_threshold_and_rises_with_it`,
//!     `a_light_layout_is_proven_for_the_exact_objective`,
//!     `val_example_optimum_matches_the_independent_reference` (tests/balance.rs).

mod bounds;
mod enumerate;
mod exactness;
mod front;
mod lead;
mod local;
mod pool;
mod space;
mod tails;
#[cfg(test)]
mod tests;

use super::problem::{Configuration, Continuous, DesignError, HoleOption, Problem};
use local::MAX_EVALUATED;
use pool::Pool;
use serde::Serialize;
use space::{Leaf, Limits, Run, Space, positions, table_bytes, too_large};
use std::time::Instant;

/// How the discrete search went.
#[derive(Debug, Clone, Serialize)]
pub struct SearchStats {
    /// Branch-and-bound nodes expanded.
    pub nodes: usize,
    /// Tail-table queries of the exact search (one per head that passed its bound).
    pub tail_queries: usize,
    /// Relaxation QP solves of the search (one per refined node).
    pub qp_solves: usize,
    /// Relaxation QPs the solver failed on: those nodes kept a weaker, still valid bound.
    pub qp_failures: usize,
    /// Positions ruled out by reduced-cost fixing, summed over the nodes that ruled any
    /// out (docs/balancing.md, "Positions a node rules out").
    pub ruled_out: usize,
    /// The search finished: the best candidate is the proven optimum of the linearised
    /// objective (and the K candidates the K best).
    pub complete: bool,
    pub holes_searched: usize,
    /// Best discrete objective − continuous optimum (≥ 0 up to linearisation).
    pub gap: f64,
    /// Proven lower bound on the linearised discrete optimum (the best objective itself
    /// when the search completed).
    pub open_bound: f64,
    /// Best linearised objective − `open_bound` (0 when the search completed).
    pub proven_gap: f64,
    /// `proven_gap` / |best objective|.
    pub proven_gap_relative: f64,
    /// Largest |exact − linearised| objective over the configurations re-evaluated.
    pub linearisation_error: f64,
    /// Band δ of linearised objective above the K-th best within which every
    /// configuration was re-evaluated exactly.
    pub band: f64,
    /// Which limit stopped an incomplete search; null when complete.
    pub stopped_by: Option<Limit>,
    /// The longest tails of the tail tables (1 to 3 weights; docs/balancing.md).
    pub tail_weights: usize,
    /// Memory of the table of one weight longer (MB, `Tables::bytes`) when
    /// `[check] max_table_mb` kept it from being built; null otherwise.
    pub longer_table_mb: Option<f64>,
    /// The search completed and the a-priori bound of the linearisation error closes the
    /// gap: the K candidates are the K best of the *exact* objective
    /// (docs/balancing.md, "Proven for the exact objective").
    pub exact_proven: bool,
    /// The a-priori bound: how far below the pruning threshold (K-th best linearised
    /// objective + `band`) the exact objective of a configuration the search pruned can
    /// lie ([`exactness`]); 0 when nothing was pruned by a threshold.
    pub linearisation_bound: f64,
    /// The gap the bound must close: the pruning threshold − the K-th best exact
    /// objective; null when nothing was pruned by a threshold (fewer than K found).
    pub exact_margin: Option<f64>,
    /// Wall time of the search (s); not in the JSON, which must not depend on the
    /// machine (the same seed gives the same document).
    #[serde(skip)]
    pub elapsed_s: f64,
    /// Best configuration per number of weights (the weights-versus-residual front).
    #[serde(skip)]
    pub front: Vec<FrontPoint>,
}

impl SearchStats {
    /// The lowest-objective configuration is the proven optimum of the linearised
    /// objective: the search completed, or nothing it left open can beat it
    /// (`proven_gap` 0). A stopped search may prove its best and still leave the ranking
    /// of the other K − 1 open.
    pub fn best_proven(&self) -> bool {
        self.complete || self.proven_gap <= 0.0
    }

    /// The largest linearisation error met is within half the re-evaluation band δ: the
    /// band covers the errors met, which is what the statements check when the a-priori
    /// bound does not prove the ranking ([`SearchStats::exact_proven`]); a stopped search
    /// has not proven its ranking either way ([`SearchStats::best_proven`]).
    pub fn within_half_band(&self) -> bool {
        self.linearisation_error <= 0.5 * self.band
    }
}

#[cfg(test)]
impl SearchStats {
    /// Statistics of a search on the example's 40 holes for the tests of the statements
    /// made about it: complete or stopped by `stopped_by`, with its linearisation error
    /// and band.
    pub(crate) fn fixture(complete: bool, stopped_by: Option<Limit>, linearisation_error: f64, band: f64) -> Self {
        SearchStats {
            nodes: 1,
            tail_queries: 0,
            qp_solves: 0,
            qp_failures: 0,
            ruled_out: 0,
            complete,
            holes_searched: 40,
            gap: 0.3,
            open_bound: 0.39,
            proven_gap: if complete { 0.0 } else { 0.01 },
            proven_gap_relative: 0.0,
            linearisation_error,
            band,
            stopped_by,
            tail_weights: 3,
            longer_table_mb: None,
            // Proven for the exact objective where the band covers the error; else a bound
            // twice the band, which does not close it.
            exact_proven: complete && linearisation_error <= 0.5 * band,
            linearisation_bound: if linearisation_error <= 0.5 * band { 0.5 } else { 2.0 } * band,
            exact_margin: Some(band),
            elapsed_s: 0.0,
            front: Vec::new(),
        }
    }
}

/// The limit that stopped a search (`"nodes"` or `"time"` in the JSON).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Limit {
    /// `[check] max_nodes`.
    Nodes,
    /// `[check] max_search_s`.
    Time,
}

/// The best configuration with a given number of weights.
#[derive(Debug, Clone, Serialize)]
pub struct FrontPoint {
    pub weights: usize,
    /// Exact objective.
    pub objective: f64,
    /// Linearised objective, the one the proof and `lower_bound` refer to.
    pub linearised_objective: f64,
    /// Largest |scaled residual| (1 = at tolerance).
    pub max_residual_ratio: f64,
    pub added_mass_kg: f64,
    /// The configuration is the proven best at this count (linearised objective).
    pub proven: bool,
    /// Proven lower bound at this count (linearised objective).
    pub lower_bound: f64,
    #[serde(skip)]
    pub config: Configuration,
}

impl Problem<'_> {
    /// A first incumbent: the continuous optimum rounded to the nearest option per
    /// hole (or nothing changed), then improved by single-hole moves.
    fn incumbent(&self, opts: &[Vec<HoleOption>], cont: &Continuous) -> Option<Configuration> {
        let rounded: Vec<usize> = (0..self.n())
            .map(|h| {
                (0..opts[h].len())
                    .min_by(|&a, &b| {
                        let d = cont.mass_by_hole_kg[h];
                        (opts[h][a].delta_kg - d)
                            .abs()
                            .total_cmp(&(opts[h][b].delta_kg - d).abs())
                    })
                    .unwrap_or(0)
            })
            .collect();
        // Over the budget, the stock or the weight count: drop the smallest change until
        // the configuration is valid (a heavily unbalanced payload rounds to too much).
        let mut choice = rounded;
        loop {
            if let Some(c) = self.evaluate(opts, &choice) {
                return Some(self.polish(opts, c));
            }
            let smallest = (0..self.n()).filter(|&h| choice[h] != 0).min_by(|&a, &b| {
                opts[a][choice[a]]
                    .delta_kg
                    .abs()
                    .total_cmp(&opts[b][choice[b]].delta_kg.abs())
            });
            match smallest {
                Some(h) => choice[h] = 0,
                None => return None,
            }
        }
    }

    /// Best-improvement local search from `cur` by single-hole moves (add, remove, swap).
    fn polish(&self, opts: &[Vec<HoleOption>], mut cur: Configuration) -> Configuration {
        // NOTE: at most 50 improving steps: each lowers the objective, and on the
        // example polishing converges in a handful.
        for _ in 0..50 {
            let mut best: Option<Configuration> = None;
            for h in 0..self.n() {
                for o in (0..opts[h].len()).filter(|&o| o != cur.choice[h]) {
                    let mut ch = cur.choice.clone();
                    ch[h] = o;
                    if let Some(e) = self.evaluate(opts, &ch)
                        && e.objective < best.as_ref().map_or(cur.objective, |b| b.objective) - 1e-12
                    {
                        best = Some(e);
                    }
                }
            }
            match best {
                Some(b) => cur = b,
                None => break,
            }
        }
        cur
    }

    /// The incumbent and the search space linearised at it. The linearisation error of
    /// a configuration grows with its distance from the linearisation point, so the
    /// point is moved to the best configuration of the linearised model's local search
    /// ([`Problem::improve`]) and the model rebuilt there, until the exact objective stops
    /// improving (at most 4 rounds).
    fn linearisation_point(
        &self,
        opts: &[Vec<HoleOption>],
        cont: &Continuous,
        order: &[usize],
        deadline: Instant,
    ) -> (Option<Configuration>, Space, Vec<Configuration>) {
        let masses = |c: &Configuration| -> Vec<f64> { (0..self.n()).map(|h| opts[h][c.choice[h]].delta_kg).collect() };
        let Some(mut inc) = self.incumbent(opts, cont) else {
            return (None, self.space(opts, &cont.mass_by_hole_kg, order), Vec::new());
        };
        let mut sp = self.space(opts, &masses(&inc), order);
        // The first round leaves the local search's optimum ([`Problem::escape`]); the
        // other local optima it met seed the pool.
        let mut others = Vec::new();
        // NOTE: 4 rounds: on the example the point settles in two.
        for round in 0..4 {
            let fixed = if round == 0 {
                others = self
                    .escape(opts, &sp, &positions(&sp, &inc.choice), deadline)
                    .into_iter()
                    .map(|l| l.config)
                    .collect::<Vec<_>>();
                // The lowest exact objective of what it met: the linear model may rank
                // another first.
                others
                    .iter()
                    .min_by(|a, b| a.objective.total_cmp(&b.objective))
                    .map(|c| positions(&sp, &c.choice))
            } else {
                Some(
                    self.improve(opts, &sp, &positions(&sp, &inc.choice), deadline, false, MAX_EVALUATED)
                        .0,
                )
            };
            match fixed.and_then(|f| self.leaf(opts, &sp, &f, 0.0)) {
                Some(l) if l.config.objective < inc.objective - 1e-12 => {
                    inc = l.config;
                    sp = self.space(opts, &masses(&inc), order);
                }
                _ => break,
            }
        }
        (Some(inc), sp, others)
    }

    /// The leaves that seed a search: the incumbent, every single-hole move from it, the
    /// best 2K valid changes of one or two holes ([`Problem::two_changes`]) and the other
    /// local optima the escape met (`others`). The more of them lie near the optimum,
    /// the lower the threshold the first counts are searched against (on the heavy
    /// imbalance the K = 5 threshold started at 4.96 with the single-hole moves alone;
    /// docs/performance.md).
    fn seeds(
        &self,
        opts: &[Vec<HoleOption>],
        sp: &Space,
        inc: &Configuration,
        others: &[Configuration],
        k: usize,
    ) -> Vec<Leaf> {
        let relin = |c: Configuration| Leaf {
            lin: self.linear_objective(opts, sp, &c.choice),
            config: c,
        };
        let mut out = vec![relin(inc.clone())];
        out.extend(others.iter().cloned().map(relin));
        out.extend(
            self.two_changes(opts, sp, &positions(sp, &inc.choice), 2 * k)
                .into_iter()
                .map(|l| relin(l.config)),
        );
        for h in 0..self.n() {
            for o in (0..opts[h].len()).filter(|&o| o != inc.choice[h]) {
                let mut ch = inc.choice.clone();
                ch[h] = o;
                if let Some(c) = self.evaluate(opts, &ch) {
                    out.push(Leaf {
                        lin: self.linear_objective(opts, sp, &ch),
                        config: c,
                    });
                }
            }
        }
        out
    }

    /// The K best distinct discrete configurations, proven by the exact search
    /// (module docs), and how the search went. `max_nodes` limits the node expansions
    /// and `max_seconds` the wall time; a search stopped by either says so and states
    /// its proven gap.
    pub fn discrete(
        &self,
        cont: &Continuous,
        k: usize,
        max_nodes: usize,
    ) -> Result<(Vec<Configuration>, SearchStats), DesignError> {
        self.discrete_within(cont, k, max_nodes, self.hw.check.max_search_s)
    }

    /// The branch-and-bound over counts 0..=`kmax` for the K = `k` best, seeded with
    /// `seeds` ([`Problem::seeds`]), with the re-evaluation band δ set from the incumbent's
    /// objective `scale` and widened once if the linearisation error needs it. Returns
    /// the run and the band it used.
    #[allow(clippy::too_many_arguments)]
    fn banded_search(
        &self,
        opts: &[Vec<HoleOption>],
        sp: &Space,
        seeds: &[Leaf],
        k: usize,
        kmax: usize,
        scale: f64,
        lim: Limits,
    ) -> (Run, f64) {
        // One search from the seeds and the `known` leaves (all linearised at the same
        // point, so their objectives stay valid) within `lim`.
        let search = |band: f64, known: &[Leaf], lim: Limits| {
            let mut pool = Pool {
                keep: k,
                band,
                leaves: Vec::new(),
            };
            for l in seeds {
                pool.insert(l.clone());
            }
            for l in known {
                pool.insert(l.clone());
            }
            self.branch_and_bound(opts, sp, 0..=kmax, pool, lim)
        };
        // NOTE: band δ = min(5 % of the incumbent's objective, μ/10 + 0.1 % of it), at
        // least 1e-6 (the continuous optimum's objective without an incumbent): every
        // configuration within δ of the K-th best linearised objective is re-evaluated
        // exactly, which covers linearisation errors up to δ/2, and a larger error after a
        // complete search widens it (below). The error is second order in the
        // configuration's distance from the linearisation point, not proportional to the
        // objective, so a band tied to a tenth of a weight's cost μ still covers the
        // largest errors met on the shipped cases, while a wider band, not the optimum,
        // would set the search's work (docs/performance.md, "A band of a tenth of a
        // weight").
        let delta = (5e-2 * scale).min(0.1 * sp.mu + 1e-3 * scale).max(1e-6);
        let run = search(delta, &[], lim);
        // What a full pool covered ([`MAX_BANDED`]), which the statements then use.
        let band = Pool::covered_band(&run.pool, k, delta);
        // A larger error than the band covers: search once more with δ = 4 × that error
        // (the guarantee of docs/balancing.md then holds for errors up to twice it),
        // within what is left of the node limit. Kept only if it completes: otherwise the
        // first, complete search stands and the warning says the band was too narrow.
        let e = run.linearisation_error();
        let left = lim.max_nodes.saturating_sub(run.nodes);
        // A full pool (band < δ) cannot cover a wider band either: no second search.
        if !(run.complete && band == delta && e > 0.5 * band && left > 0 && Instant::now() < lim.deadline) {
            return (run, band);
        }
        let again = search(4.0 * e, &run.pool, Limits { max_nodes: left, ..lim });
        if !again.complete {
            return (run, band);
        }
        let widened = Pool::covered_band(&again.pool, k, 4.0 * e);
        let merged = Run {
            nodes: run.nodes + again.nodes,
            queries: run.queries + again.queries,
            qp_solves: run.qp_solves + again.qp_solves,
            qp_failures: run.qp_failures + again.qp_failures,
            ruled_out: run.ruled_out + again.ruled_out,
            ..again
        };
        (merged, widened)
    }

    /// The holes with a choice, in search order: largest continuous correction first
    /// (ties by hole index, so the order is the same on every machine).
    fn search_order(&self, opts: &[Vec<HoleOption>], cont: &Continuous) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.n()).filter(|&h| opts[h].len() > 1).collect();
        order.sort_by(|&a, &b| {
            cont.mass_by_hole_kg[b]
                .abs()
                .total_cmp(&cont.mass_by_hole_kg[a].abs())
                .then(a.cmp(&b))
        });
        order
    }

    /// The largest number of changes a configuration can make over `positions` search
    /// positions.
    fn largest_count(&self, positions: usize) -> usize {
        // A change is a weight added to an empty hole, or an installed weight removed or
        // swapped: a configuration of at most `max_weights` weights with n₀ installed
        // changes at most max_weights + n₀ holes (a trim may remove some to add others).
        let installed = self.installed.iter().filter(|p| p.is_some()).count();
        // Each added or swapped-in weight takes one from stock, so at most the stock plus
        // the removals of installed weights: counts beyond cannot exist, and their
        // relaxation would only hold the open bound down.
        let stock: usize = self.hw.parts.iter().map(|p| p.stock).sum();
        (self.hw.targets.max_weights + installed)
            .min(positions)
            .min(stock.saturating_add(installed))
    }

    /// The run's pool and the front's configurations (its per-count searches may have
    /// found better ones), once each, best linearised objective first.
    fn found(&self, opts: &[Vec<HoleOption>], sp: &Space, run: &Run, front: &[FrontPoint]) -> Vec<Leaf> {
        let mut leaves = run.pool.clone();
        for f in front {
            if !leaves.iter().any(|l| l.config.choice == f.config.choice) {
                leaves.push(Leaf {
                    lin: self.linear_objective(opts, sp, &f.config.choice),
                    config: f.config.clone(),
                });
            }
        }
        leaves.sort_by(|a, b| a.lin.total_cmp(&b.lin));
        leaves
    }

    /// [`Problem::discrete`] with an explicit time limit (s).
    pub fn discrete_within(
        &self,
        cont: &Continuous,
        k: usize,
        max_nodes: usize,
        max_seconds: f64,
    ) -> Result<(Vec<Configuration>, SearchStats), DesignError> {
        let t0 = Instant::now();
        let k = k.max(1);
        let opts = self.options();
        too_large(&opts)?;
        let order = self.search_order(&opts, cont);
        let deadline = t0 + std::time::Duration::from_secs_f64(max_seconds.max(0.0));
        let (inc, mut sp, others) = self.linearisation_point(&opts, cont, &order, deadline);
        // The point the space is linearised at: the incumbent, else the continuous optimum.
        let d_star: Vec<f64> = match &inc {
            Some(c) => (0..self.n()).map(|h| opts[h][c.choice[h]].delta_kg).collect(),
            None => cont.mass_by_hole_kg.clone(),
        };
        sp.tails = self.tail_tables(&opts, &sp);
        let tail_weights = sp.tails.len();
        // The table the memory limit left out, if one was (fewer positions than its
        // weights, or more than 2³² tails, are not the limit's doing).
        let longer_table_mb = (tail_weights < 3 && order.len() > tail_weights)
            .then(|| table_bytes(&sp, tail_weights + 1))
            .flatten()
            .map(|b| b / 1e6);
        let scale = inc.as_ref().map_or(cont.objective, |c| c.objective).abs();
        let kmax = self.largest_count(order.len());
        let lim = Limits {
            max_nodes,
            deadline,
            parallel: true,
            // NOTE: a fifth of the node limit and of the time left: enough for the heavy
            // case's lead to complete at the default limits, and small enough that a lead
            // cut by a short time limit costs the proof little and not the best
            // (docs/performance.md, "The leftmost path first").
            lead_share: 0.2,
        };
        let seeds = inc
            .as_ref()
            .map(|c| self.seeds(&opts, &sp, c, &others, k))
            .unwrap_or_default();
        let (run, band) = self.banded_search(&opts, &sp, &seeds, k, kmax, scale, lim);
        // When the search ended: a search stopped then at or past the deadline was stopped
        // by the time limit (the front's searches below take time of their own).
        let searched = Instant::now();
        let front = if self.installed.iter().all(Option::is_none) {
            self.front(&opts, &sp, &run, kmax, lim)
        } else {
            Vec::new()
        };
        let mut leaves = self.found(&opts, &sp, &run, &front);
        if leaves.is_empty() {
            return Err(DesignError::NoCandidate(self.no_candidate_message(&opts, cont)));
        }
        let best_lin = leaves[0].lin;
        // Over the K best and every configuration within the band: the ones ranked.
        let lin_err = run.linearisation_error();
        leaves.sort_by(|a, b| a.config.objective.total_cmp(&b.config.objective));
        leaves.truncate(k);
        let pool: Vec<Configuration> = leaves.into_iter().map(|l| l.config).collect();
        let proven_gap = (best_lin - run.lower_bound).max(0.0);
        // Every valid configuration outside the run's pool has a linearised objective at
        // or above the K-th best's + the band covered (I3, I4): the threshold the a-priori
        // bound starts from.
        let threshold = run.pool.get(k - 1).map_or(f64::INFINITY, |l| l.lin + band);
        let exact = exactness::exactness(
            &exactness::Curvature::new(self, &opts, &sp, &d_star),
            threshold,
            pool[pool.len() - 1].objective,
            run.complete,
        );
        let stats = SearchStats {
            nodes: run.nodes,
            tail_queries: run.queries,
            qp_solves: run.qp_solves,
            qp_failures: run.qp_failures,
            ruled_out: run.ruled_out,
            complete: run.complete,
            holes_searched: order.len(),
            gap: pool[0].objective - cont.objective,
            open_bound: run.lower_bound,
            proven_gap,
            proven_gap_relative: proven_gap / best_lin.abs().max(f64::MIN_POSITIVE),
            linearisation_error: lin_err,
            band,
            stopped_by: (!run.complete).then(|| {
                if searched >= lim.deadline {
                    Limit::Time
                } else {
                    Limit::Nodes
                }
            }),
            tail_weights,
            longer_table_mb,
            exact_proven: exact.proven,
            linearisation_bound: exact.bound,
            exact_margin: exact.margin,
            elapsed_s: t0.elapsed().as_secs_f64(),
            front,
        };
        Ok((pool, stats))
    }
}
