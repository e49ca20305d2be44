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
//! each node bounded by the count-constrained convex-hull relaxation of [`super::relax`]
//! (at the parent's z for a first bound, refined by Frank–Wolfe above the last head
//! level); every head that passes is completed by one query of the tail tables of
//! [`super::tail`], whose bound is exact. The relaxation cannot see that a few discrete
//! weights reach only some residuals — the gap between the relaxation and the optimum —
//! and the tail query is where that gap is closed.
//!
//! The children of each count's root are searched in parallel (rayon), each branch
//! against its own copy of the pool, so the result and the counts do not depend on the
//! number of threads; the first child of each level down to [`LEFTMOST_DEPTH`] weights
//! goes first, so that its siblings start from what it found, and the lead
//! ([`Problem::lead`]) searches the incumbent's count's leftmost subtree before all
//! counts (docs/balancing.md, "Exact discrete search"). Every configuration whose
//! linearised objective is within a band δ of the K-th best is kept and re-evaluated
//! exactly; the K candidates are the K best by the exact objective.

use super::problem::{Configuration, Continuous, DesignError, HoleOption, Problem};
use super::relax::{Dual, NR, Steps, Vr, add, bound, dot, qp_z};
use super::tail::{Tables, Visit};
use serde::Serialize;
use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::sync::Arc;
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

    /// The largest linearisation error met is within half the re-evaluation band δ. For a
    /// complete search the K candidates are then the K best of the exact objective
    /// (docs/balancing.md, "What is guaranteed"); a stopped search has not proven its
    /// ranking either way ([`SearchStats::best_proven`]).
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

/// Limits of one search.
#[derive(Debug, Clone, Copy)]
struct Limits {
    max_nodes: usize,
    deadline: Instant,
    /// Search each count's root children in parallel. Their branches share the node
    /// limit through one counter, so where a *node-limited* parallel search stops depends
    /// on timing; the front's short, node-limited searches therefore run sequentially.
    parallel: bool,
    /// Share of the node limit and of the time left that the lead ([`Problem::lead`])
    /// may take; 0 for no lead.
    lead_share: f64,
}

/// The search space: free holes in order, their options as residual steps.
struct Space {
    /// Hole of each search position (shared by the masked copies, [`Space::masked`]).
    holes: Arc<Vec<usize>>,
    /// Option index (into `Problem::options`) of each item.
    opt_of: Arc<Vec<Vec<usize>>>,
    items: Steps,
    /// Linearised scaled residual with nothing changed.
    rc: Vr,
    /// Per change cost μ.
    mu: f64,
    /// Residual dimension.
    nr: usize,
    /// Every option adds mass (plain design): a node over the budget is pruned.
    monotone: bool,
    /// Mass the changes may add in all (kg): the budget less the installed weights, with
    /// the leaves' 1e-12 relative slack and 1 µg more.
    room_kg: f64,
    /// Tail tables of 1, 2, 3 weights (as many as fit in memory).
    tails: Vec<Tables>,
}

/// A configuration found by the search: linearised objective and exact evaluation.
#[derive(Debug, Clone)]
struct Leaf {
    lin: f64,
    config: Configuration,
}

/// A node: k changes in total, `fixed` (position, item) so far, the rest among
/// positions ≥ `next`.
#[derive(Debug, Clone)]
struct Node {
    bound: f64,
    strong: bool,
    k: usize,
    next: usize,
    fixed: Vec<(u16, u8)>,
    a: Vr,
    cost: f64,
    /// Mass change of the fixed items (kg).
    mass: f64,
    dual: Dual,
}

impl PartialEq for Node {
    fn eq(&self, o: &Self) -> bool {
        self.bound.total_cmp(&o.bound) == Ordering::Equal
    }
}
impl Eq for Node {}
impl PartialOrd for Node {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Node {
    /// Max-heap on −bound: the lowest bound pops first.
    fn cmp(&self, o: &Self) -> Ordering {
        o.bound.total_cmp(&self.bound)
    }
}

/// The result of one branch-and-bound run.
struct Run {
    pool: Vec<Leaf>,
    /// Best leaf per k.
    best_k: Vec<Option<Leaf>>,
    /// Smallest bound of a node of each k that was pruned or left open.
    cut_k: Vec<f64>,
    lower_bound: f64,
    complete: bool,
    nodes: usize,
    queries: usize,
    qp_solves: usize,
    qp_failures: usize,
    ruled_out: usize,
}

impl Run {
    /// Largest |exact − linearised| objective over the configurations re-evaluated.
    fn linearisation_error(&self) -> f64 {
        self.pool
            .iter()
            .map(|l| (l.config.objective - l.lin).abs())
            .fold(0.0, f64::max)
    }
}

/// The pool of the K best leaves plus every leaf within `band` of the K-th, at most
/// [`MAX_BANDED`] of them beyond the K.
#[derive(Debug, Clone)]
struct Pool {
    keep: usize,
    band: f64,
    leaves: Vec<Leaf>,
}

/// Most leaves the pool keeps beyond the K best.
///
/// A tolerance far below the hardware's puts thousands of configurations within the band
/// (6 752 at `[targets] com_xy_m = 1e-8`): every one was evaluated exactly and compared
/// with the others, and at 1e-10 m (below today's floor) the search ran for minutes. A
/// full pool prunes at its last leaf, so the band it covers shrinks to
/// [`Pool::covered_band`], which the search then states (24.4 s and a band of 41.5
/// instead of 88 at 1e-8 m).
// NOTE: 1000, eight times the most measured on the shipped data (118 on 80 holes).
const MAX_BANDED: usize = 1000;

impl Pool {
    /// Prune threshold: nodes whose bound reaches it cannot enter the pool.
    fn threshold(&self) -> f64 {
        if self.leaves.len() < self.keep {
            f64::INFINITY
        } else if self.leaves.len() >= self.keep + MAX_BANDED {
            self.leaves[self.leaves.len() - 1]
                .lin
                .min(self.leaves[self.keep - 1].lin + self.band)
        } else {
            self.leaves[self.keep - 1].lin + self.band
        }
    }

    /// The band above the K-th best within which every configuration is in the pool:
    /// `band`, or less once the pool is full ([`MAX_BANDED`]). Every leaf evicted from a
    /// full pool, and every node pruned, was at or above its last leaf then, and the last
    /// leaf only falls, so nothing below the last leaf is missing.
    fn covered_band(leaves: &[Leaf], keep: usize, band: f64) -> f64 {
        match (leaves.get(keep.max(1) - 1), leaves.len() >= keep + MAX_BANDED) {
            (Some(kth), true) => band.min(leaves[leaves.len() - 1].lin - kth.lin),
            _ => band,
        }
    }

    fn insert(&mut self, leaf: Leaf) {
        if leaf.lin >= self.threshold() || self.leaves.iter().any(|l| l.config.choice == leaf.config.choice) {
            return;
        }
        let pos = self.leaves.partition_point(|l| l.lin <= leaf.lin);
        self.leaves.insert(pos, leaf);
        let keep = self.keep;
        if self.leaves.len() > keep {
            let t = self.leaves[keep - 1].lin + self.band;
            let mut i = 0;
            self.leaves.retain(|l| {
                i += 1;
                i <= keep || l.lin < t
            });
        }
        self.leaves.truncate(keep + MAX_BANDED);
    }
}

impl Problem<'_> {
    /// Whether the exact search can index this layout's options ([`too_large`]): checked
    /// before the continuous QP and the trim, which would otherwise run (minutes and
    /// gigabytes on ~10⁴ holes) before the search refuses.
    pub fn check_searchable(&self) -> Result<(), DesignError> {
        too_large(&self.options())
    }

    /// The search space linearised at the mass changes `d_star` (kg per hole).
    fn space(&self, opts: &[Vec<HoleOption>], d_star: &[f64], order: &[usize]) -> Space {
        let t = &self.hw.targets;
        let (r0, g, _, _) = self.linearise(d_star);
        let nr = r0.len().min(NR);
        let mut rc = [0.0; NR];
        for (k, rck) in rc.iter_mut().enumerate().take(nr) {
            *rck = r0[k] - (0..d_star.len()).map(|h| g[(k, h)] * d_star[h]).sum::<f64>();
        }
        let mut options = Vec::new();
        let mut dir = Vec::new();
        let mut opt_of = Vec::new();
        for &h in order {
            let idx: Vec<usize> = (1..opts[h].len()).collect();
            dir.push(std::array::from_fn(|k| if k < nr { g[(k, h)] } else { 0.0 }));
            options.push(
                idx.iter()
                    .map(|&o| (opts[h][o].delta_kg, t.mass_cost_per_kg * opts[h][o].delta_kg))
                    .collect::<Vec<_>>(),
            );
            opt_of.push(idx);
        }
        let items = Steps::new(dir, &options);
        Space {
            holes: Arc::new(order.to_vec()),
            opt_of: Arc::new(opt_of),
            items,
            rc,
            mu: t.change_cost,
            nr,
            monotone: opts.iter().flatten().all(|o| o.delta_kg >= 0.0),
            // NOTE: + 1 µg so the search's room is never tighter than the leaves' check
            // (`evaluate`) by rounding of a different summation order.
            room_kg: t.max_added_mass_kg * (1.0 + 1e-12) + 1e-9 - self.installed_mass(),
            tails: Vec::new(),
        }
    }

    /// The tail tables of the exact search: every tail of t = 1, 2, 3 weights that keeps
    /// stock and (plain design) the budget, while the tables fit in memory.
    fn tail_tables(&self, opts: &[Vec<HoleOption>], sp: &Space) -> Vec<Tables> {
        let admissible = |picks: &[(u16, u8)]| !self.node_violates(opts, sp, picks);
        // Each table's memory ([`Tables::bytes`]) within `[check] max_table_mb` (default
        // 512 MB); beyond it the tails stay shorter. The one-weight table (one tail per
        // option, at most 65 534) is always built, so that every count can be searched.
        let limit_bytes = self.hw.check.max_table_mb * 1e6;
        (1..=3)
            .take_while(|&t| t == 1 || table_bytes(sp, t).is_some_and(|b| b <= limit_bytes))
            .map_while(|t| Tables::new(&sp.items.items, t, sp.nr, admissible))
            .collect()
    }

    /// Exact evaluation of a node's fixed items as a complete configuration.
    fn leaf(&self, opts: &[Vec<HoleOption>], sp: &Space, fixed: &[(u16, u8)], lin: f64) -> Option<Leaf> {
        let mut choice = vec![0usize; self.n()];
        for &(q, o) in fixed {
            choice[sp.holes[q as usize]] = sp.opt_of[q as usize][o as usize];
        }
        self.evaluate(opts, &choice).map(|config| Leaf { lin, config })
    }

    /// Whether fixing these items already breaks stock or (plain design) the budget.
    fn node_violates(&self, opts: &[Vec<HoleOption>], sp: &Space, fixed: &[(u16, u8)]) -> bool {
        let opt = |&(q, o): &(u16, u8)| &opts[sp.holes[q as usize]][sp.opt_of[q as usize][o as usize]];
        // Stock: a part used more often than stocked is over it at its last use. Counted
        // over the (≤ 15) picks without a table: this runs for every tail and child.
        let over_stock = fixed.iter().enumerate().any(|(j, x)| {
            opt(x)
                .part
                .is_some_and(|p| fixed[..=j].iter().filter(|y| opt(y).part == Some(p)).count() > self.hw.parts[p].stock)
        });
        let mass: f64 = fixed.iter().map(|x| opt(x).delta_kg).fold(0.0, |m, d| m + d);
        over_stock || (sp.monotone && mass > self.hw.targets.max_added_mass_kg * (1.0 + 1e-12))
    }
}

impl Space {
    /// The tail tables a count of `k` changes is searched with: the longest built, at
    /// most `k` weights (`None` when none was built).
    fn tails_for(&self, k: usize) -> Option<&Tables> {
        self.tails.get(k.min(self.tails.len()).wrapping_sub(1))
    }

    /// The same positions with only `keep` (ascending) live ([`Steps::without`]).
    fn masked(&self, keep: &[usize]) -> Space {
        let mut live = vec![false; self.items.len()];
        for &q in keep {
            live[q] = true;
        }
        Space {
            holes: Arc::clone(&self.holes),
            opt_of: Arc::clone(&self.opt_of),
            items: self.items.without(&live),
            tails: Vec::new(),
            ..*self
        }
    }

    /// The positions that have options, alone (re-indexed), and no tail tables.
    fn compact(&self) -> Space {
        let keep: Vec<usize> = (0..self.items.len()).filter(|&q| self.items.live(q)).collect();
        let options: Vec<Vec<(f64, f64)>> = keep
            .iter()
            .map(|&q| self.items.items[q].iter().map(|it| (it.scale, it.cost)).collect())
            .collect();
        Space {
            holes: Arc::new(keep.iter().map(|&q| self.holes[q]).collect()),
            opt_of: Arc::new(keep.iter().map(|&q| self.opt_of[q].clone()).collect()),
            items: Steps::new(keep.iter().map(|&q| self.items.dir[q]).collect(), &options),
            tails: Vec::new(),
            ..*self
        }
    }
}

/// Reduced-cost fixing at a node: with φ the node's bound at its dual point and m_q each
/// live free position's inner minimum, any configuration below the node that uses q has
/// f ≥ φ + max(0, m_q − m₍ₙ₎), m₍ₙ₎ the n-th smallest (the inner minimum with q forced
/// in). Positions where that reaches `thr` are ruled out.
struct Fixing {
    /// The live free positions kept, ascending.
    keep: Vec<usize>,
    /// How many live free positions were ruled out.
    ruled_out: usize,
    /// The smallest bound of those ruled out (∞ when none).
    cut: f64,
}

fn ruled_out_positions(sp: &Space, node: &Node, thr: f64) -> Fixing {
    let (d, n) = (&node.dual, node.k - node.fixed.len());
    let (live, m): (Vec<usize>, Vec<f64>) = (node.next..sp.items.len())
        .filter_map(|q| Some((q, sp.items.best(q, &d.z, d.nu)?.0)))
        .unzip();
    if n == 0 || live.len() < n {
        return Fixing {
            keep: live,
            ruled_out: 0,
            cut: f64::INFINITY,
        };
    }
    let mut smallest = m.clone();
    smallest.select_nth_unstable_by(n - 1, f64::total_cmp);
    let nth = smallest[n - 1];
    let phi = dot(&d.z, &node.a) - 0.5 * dot(&d.z, &d.z)
        + smallest[..n].iter().sum::<f64>()
        + node.cost
        + d.budget_term(sp.room_kg - node.mass);
    let mut out = Fixing {
        keep: Vec::with_capacity(live.len()),
        ruled_out: 0,
        cut: f64::INFINITY,
    };
    for (q, mq) in live.into_iter().zip(m) {
        let b = phi + (mq - nth).max(0.0);
        // NOTE: a relative 1e-12 margin against the rounding of φ's sum.
        if b >= thr + 1e-12 * thr.abs() {
            out.ruled_out += 1;
            out.cut = out.cut.min(b);
        } else {
            out.keep.push(q);
        }
    }
    out
}

/// What reduced-cost fixing left of a node ([`Problem::narrow`]).
enum Narrowed {
    /// No configuration of the count can beat the threshold.
    Pruned,
    /// Every position stays.
    Same,
    /// The positions kept live, the others ruled out.
    To(Box<Space>),
}

/// The memory of the table of `t`-weight tails of `sp` (bytes, [`Tables::bytes`]);
/// `None` for more than 2³² tails, which its tree cannot index (32-bit offsets), so such
/// a table is never built.
fn table_bytes(sp: &Space, t: usize) -> Option<f64> {
    let tails = Tables::size(&sp.items.items, t);
    (tails <= u32::MAX as f64).then(|| Tables::bytes(tails))
}

/// The tail tables index the options (a hole and a change of its part) in 16 bits
/// ([`super::tail`]): a layout with more cannot be searched, and says so rather than
/// stopping without tables.
fn too_large(opts: &[Vec<HoleOption>]) -> Result<(), DesignError> {
    // A node's picks index a hole's changes in 8 bits.
    if let Some(most) = opts
        .iter()
        .map(|o| o.len().saturating_sub(1))
        .max()
        .filter(|&m| m > 256)
    {
        return Err(DesignError::TooLarge(format!(
            "the exact search indexes at most 256 changes of one hole (the parts that fit it, and a removal); \
             a hole of this layout has {most}"
        )));
    }
    let n: usize = opts.iter().map(|o| o.len().saturating_sub(1)).sum();
    // NOTE: u16::MAX is the tables' "no pick" marker.
    if n >= u16::MAX as usize {
        return Err(DesignError::TooLarge(format!(
            "the exact search indexes at most {} hole options (a hole and a part that fits it); this layout has {n}",
            u16::MAX - 1
        )));
    }
    Ok(())
}

/// For every position q, the inner minimum of φ at z for `n` more weights after q: the
/// sum of the `n` smallest per-position minima min_o (z·v + c) over positions > q.
fn completion_bounds(sp: &Space, d: &Dual, n: usize) -> Vec<Option<f64>> {
    let m: Vec<f64> = (0..sp.items.len())
        .map(|q| sp.items.best(q, &d.z, d.nu).map_or(f64::INFINITY, |b| b.0))
        .collect();
    suffix_smallest(&m, n)
}

/// A configuration's choice (option per hole) as search-position items.
fn positions(sp: &Space, choice: &[usize]) -> Vec<(u16, u8)> {
    sp.holes
        .iter()
        .enumerate()
        .filter_map(|(q, &h)| {
            let o = sp.opt_of[q].iter().position(|&x| x == choice[h])?;
            Some((q as u16, o as u8))
        })
        .collect()
}

/// Sum of the `n` smallest of `m[q + 1..]` for every q (`None` when fewer than n), for
/// the children's first bounds.
fn suffix_smallest(m: &[f64], n: usize) -> Vec<Option<f64>> {
    let mut out = vec![None; m.len()];
    let mut kept: Vec<f64> = Vec::new();
    for q in (0..m.len()).rev() {
        if kept.len() >= n {
            out[q] = Some(kept[..n].iter().sum());
        }
        let pos = kept.partition_point(|x| *x <= m[q]);
        kept.insert(pos, m[q]);
        kept.truncate(n.max(1));
    }
    out
}

/// Mutable state of one branch-and-bound run.
#[derive(Clone)]
struct State {
    pool: Pool,
    heap: BinaryHeap<Node>,
    best_k: Vec<Option<Leaf>>,
    cut_k: Vec<f64>,
    qp_solves: usize,
    qp_failures: usize,
    ruled_out: usize,
    /// The search's wall-time limit: dives and local searches stop at it too.
    deadline: Instant,
}

impl State {
    /// A copy for a parallel branch: the same pool and limits, fresh records.
    fn fork(&self) -> Self {
        Self {
            pool: self.pool.clone(),
            heap: BinaryHeap::new(),
            best_k: self.best_k.clone(),
            cut_k: vec![f64::INFINITY; self.cut_k.len()],
            qp_solves: 0,
            qp_failures: 0,
            ruled_out: 0,
            deadline: self.deadline,
        }
    }

    /// Takes in what a parallel branch found and pruned.
    fn merge(&mut self, other: State) {
        for leaf in other.pool.leaves {
            self.pool.insert(leaf);
        }
        for (k, leaf) in other.best_k.into_iter().enumerate() {
            if let Some(l) = leaf
                && self.best_k[k].as_ref().is_none_or(|b| l.lin < b.lin)
            {
                self.best_k[k] = Some(l);
            }
        }
        for (k, c) in other.cut_k.into_iter().enumerate() {
            self.cut(k, c);
        }
        self.qp_solves += other.qp_solves;
        self.qp_failures += other.qp_failures;
        self.ruled_out += other.ruled_out;
    }

    fn cut(&mut self, k: usize, b: f64) {
        self.cut_k[k] = self.cut_k[k].min(b);
    }

    fn record(&mut self, k: usize, leaf: Leaf) {
        if self.best_k[k].as_ref().is_none_or(|b| leaf.lin < b.lin) {
            self.best_k[k] = Some(leaf.clone());
        }
        self.pool.insert(leaf);
    }
}

/// Limits of an exact search at one count: head nodes and tail queries so far.
#[derive(Clone)]
struct Budget {
    /// Head nodes and tail queries of this thread.
    nodes: usize,
    queries: usize,
    max_nodes: usize,
    deadline: Instant,
    /// Head nodes of every thread, added at each look ([`Budget::tick`]).
    shared: std::sync::Arc<std::sync::atomic::AtomicUsize>,
    /// This thread's nodes already added to `shared`.
    counted: usize,
    /// The node count at which this thread next looks at `shared` and the clock.
    next_look: usize,
    /// The limit was met (sticky, so every level of the search stops).
    stopped: bool,
    /// Search the root's children in parallel ([`Limits::parallel`]).
    parallel: bool,
    /// The next head node expanded is on the leftmost path: its children are searched
    /// like the root's ([`Problem::parallel_heads`]).
    leftmost: bool,
    /// Levels of the leftmost path still to be cut to their first child (the lead).
    lead_levels: usize,
}

impl Budget {
    fn new(max_nodes: usize, deadline: Instant) -> Self {
        Self {
            nodes: 0,
            queries: 0,
            max_nodes,
            deadline,
            shared: Default::default(),
            counted: 0,
            next_look: LOOK_EVERY,
            stopped: false,
            parallel: true,
            leftmost: false,
            lead_levels: 0,
        }
    }

    /// A budget for another thread, counting against the same limits.
    fn fork(&self) -> Self {
        // A branch looks at its first node: a short branch would otherwise never look,
        // and a lead cut by its share ([`Problem::lead`]) would run on.
        Self {
            nodes: 0,
            queries: 0,
            counted: 0,
            next_look: 1,
            stopped: self.stopped,
            shared: self.shared.clone(),
            ..*self
        }
    }

    /// Adds this thread's nodes since its last look to the shared count (at each look,
    /// and when a branch ends, so that the branches started after it see them); returns
    /// the shared count.
    fn flush(&mut self) -> usize {
        let unshared = self.nodes - self.counted;
        self.counted = self.nodes;
        self.shared.fetch_add(unshared, std::sync::atomic::Ordering::Relaxed) + unshared
    }

    /// Takes in a finished branch's counts ([`Budget::flush`]ed): none of its nodes count
    /// again at this thread's next look.
    fn absorb(&mut self, branch: &Budget) {
        debug_assert_eq!(branch.nodes, branch.counted, "absorbed before its flush");
        self.nodes += branch.nodes;
        self.counted += branch.nodes;
        self.queries += branch.queries;
        self.stopped |= branch.stopped;
    }

    /// Counts one head node; `true` once the node or time limit is met.
    fn tick(&mut self) -> bool {
        self.nodes += 1;
        if !self.stopped && self.nodes >= self.next_look {
            let all = self.flush();
            self.next_look = self.nodes + LOOK_EVERY;
            self.stopped = all >= self.max_nodes || Instant::now() >= self.deadline;
        }
        self.stopped
    }
}

/// NOTE: the shared count and the clock are read every 64 nodes of a thread (a node
/// costs ≥ 1 µs, a read ~25 ns).
const LOOK_EVERY: usize = 64;

/// The visitor of one head's tail query: every tail below the threshold completes the
/// head into a configuration offered to the pool.
struct Offer<'s, 'p> {
    problem: &'s Problem<'p>,
    opts: &'s [Vec<HoleOption>],
    sp: &'s Space,
    st: &'s mut State,
    lim: &'s mut Budget,
    k: usize,
    head: &'s [(u16, u8)],
}

impl Visit for Offer<'_, '_> {
    fn threshold(&self) -> f64 {
        // A search stopped by its limits prunes everything left.
        if self.lim.stopped {
            f64::NEG_INFINITY
        } else {
            self.st.pool.threshold()
        }
    }
    fn hit(&mut self, picks: &[(u16, u8)], objective: f64) {
        // Each exact evaluation counts as a node: a loose threshold cannot run away.
        self.lim.tick();
        let mut fixed = self.head.to_vec();
        fixed.extend_from_slice(picks);
        self.problem
            .offer(self.opts, self.sp, self.st, self.k, &fixed, objective);
    }
    fn pruned(&mut self, bound: f64) {
        if !self.lim.stopped {
            self.st.cut(self.k, bound);
        }
    }
}

impl Problem<'_> {
    /// Offers a complete configuration (node items `fixed`, linearised objective `lin`)
    /// to the pool; a new best is first improved by [`Problem::improve`].
    fn offer(&self, opts: &[Vec<HoleOption>], sp: &Space, st: &mut State, k: usize, fixed: &[(u16, u8)], lin: f64) {
        if lin >= st.pool.threshold() {
            st.cut(k, lin);
            return;
        }
        let best = st.pool.leaves.first().map_or(f64::INFINITY, |l| l.lin);
        // An invalid configuration (over the weight count or the budget with the
        // installed weights, or below an inertia ratio) is not improved: with installed
        // weights most heads are, and improving each cost ~1 ms.
        let Some(leaf) = self.leaf(opts, sp, fixed, lin) else {
            return;
        };
        st.record(k, leaf);
        if lin < best {
            let (better, lin2, _) = self.improve(opts, sp, fixed, st.deadline, false, MAX_EVALUATED);
            if lin2 < lin
                && let Some(leaf) = self.leaf(opts, sp, &better, lin2)
            {
                let k2 = leaf.config.changed_holes.len();
                if k2 < st.best_k.len() {
                    st.record(k2, leaf);
                }
            }
        }
    }

    /// Expands a node: every child fixes one more weight at a later position; children
    /// that complete the count are evaluated exactly, the others get the bound φ at the
    /// parent's z (valid, refined when they are popped).
    fn expand(&self, opts: &[Vec<HoleOption>], sp: &Space, node: &Node, st: &mut State, sink: &mut Vec<Node>) {
        let npos = sp.items.len();
        let kids_left = node.k - node.fixed.len() - 1;
        let (d, z) = (node.dual, node.dual.z);
        let zz = 0.5 * dot(&z, &z);
        let suffix = completion_bounds(sp, &d, kids_left);
        #[allow(clippy::needless_range_loop)]
        for q in node.next..npos {
            if npos - (q + 1) < kids_left {
                break;
            }
            if !sp.items.live(q) {
                continue;
            }
            for (o, it) in sp.items.items[q].iter().enumerate() {
                let mut fixed = node.fixed.clone();
                fixed.push((q as u16, o as u8));
                let a = add(&node.a, &it.v);
                let cost = node.cost + it.cost;
                let mass = node.mass + it.scale;
                let thr = st.pool.threshold();
                if kids_left == 0 {
                    self.offer(opts, sp, st, node.k, &fixed, 0.5 * dot(&a, &a) + cost);
                    continue;
                }
                let Some(rest) = suffix[q] else { continue };
                let b = (dot(&z, &a) - zz + rest + cost + d.budget_term(sp.room_kg - mass)).max(node.bound);
                if b >= thr {
                    st.cut(node.k, b);
                } else if !self.node_violates(opts, sp, &fixed) {
                    sink.push(Node {
                        bound: b,
                        strong: false,
                        k: node.k,
                        next: q + 1,
                        fixed,
                        a,
                        cost,
                        mass,
                        dual: d,
                    });
                }
            }
        }
    }

    /// Refines a node's bound by [`bound`] and offers the best vertex met as a
    /// configuration; `false` when the node is pruned or has no valid completion.
    fn refine(&self, opts: &[Vec<HoleOption>], sp: &Space, st: &mut State, node: &mut Node, use_qp: bool) -> bool {
        let thr = st.pool.threshold();
        let left = node.k - node.fixed.len();
        // NOTE: 100 Frank–Wolfe iterations from the parent's z prune most children
        // cheaply; a node that survives them gets the relaxation QP's z (`use_qp`), whose
        // bound is the relaxation's optimum, and 20 more iterations from there.
        let room = sp.room_kg - node.mass;
        let Some(mut b) = bound(
            &sp.items, &node.a, node.cost, node.next, left, room, &node.dual, thr, 100,
        ) else {
            return false;
        };
        if use_qp && b.value < thr {
            st.qp_solves += 1;
            // A failed QP keeps the Frank–Wolfe bound: weaker, still valid.
            match qp_z(&sp.items, &node.a, sp.nr, node.next, left, room) {
                Some(z) => {
                    let start = Dual { z, nu: b.dual.nu };
                    if let Some(bq) = bound(&sp.items, &node.a, node.cost, node.next, left, room, &start, thr, 20)
                        && bq.value > b.value
                    {
                        b = bq;
                    }
                }
                None => st.qp_failures += 1,
            }
        }
        // The best vertex met is a complete configuration: a free incumbent.
        if b.vertex_objective < thr {
            let mut fixed = node.fixed.clone();
            fixed.extend(b.vertex.iter().map(|&(q, o)| (q as u16, o as u8)));
            self.offer(opts, sp, st, node.k, &fixed, b.vertex_objective);
        }
        node.bound = node.bound.max(b.value);
        node.dual = b.dual;
        node.strong = true;
        if node.bound >= st.pool.threshold() {
            st.cut(node.k, node.bound);
            return false;
        }
        true
    }

    /// The exact search at `k` weights (module docs): heads depth first, each child
    /// bounded at its parent's z (and refined by Frank–Wolfe above the last head level),
    /// tails of `tails.t` weights from the tables. Returns `None` when every head was
    /// searched (the count is proven), otherwise the smallest bound left open.
    fn exact_heads(
        &self,
        opts: &[Vec<HoleOption>],
        sp: &Space,
        st: &mut State,
        tails: &Tables,
        node: &Node,
        lim: &mut Budget,
    ) -> Option<f64> {
        let h = node.k - tails.t;
        if node.fixed.len() == h {
            lim.queries += 1;
            let mut v = Offer {
                problem: self,
                opts,
                sp,
                st,
                lim,
                k: node.k,
                head: &node.fixed,
            };
            tails.query(node.next, &node.a, node.cost, sp.room_kg - node.mass, &mut v);
            return lim.stopped.then_some(node.bound);
        }
        if node.fixed.len() + 1 == h {
            return self.last_heads(opts, sp, st, tails, node, lim);
        }
        let narrowed;
        let sp = if node.fixed.is_empty() {
            sp
        } else {
            match self.narrow(sp, st, node) {
                Narrowed::Pruned => return None,
                Narrowed::Same => sp,
                Narrowed::To(s) => {
                    narrowed = s;
                    &narrowed
                }
            }
        };
        let mut kids = Vec::new();
        self.expand(opts, sp, node, st, &mut kids);
        kids.sort_by(|a, b| a.bound.total_cmp(&b.bound));
        if lim.parallel && (node.fixed.is_empty() || std::mem::take(&mut lim.leftmost)) {
            return self.parallel_heads(opts, sp, st, tails, kids, lim);
        }
        for i in 0..kids.len() {
            if let Some(open) = self.head_child(opts, sp, st, tails, kids[i].clone(), lim) {
                let rest = kids.get(i + 1).map_or(f64::INFINITY, |n| n.bound);
                return Some(open.min(rest));
            }
        }
        None
    }

    /// Searches one child of a head node: pruned on its bound, refined, then searched.
    /// Returns the smallest bound left open when a limit stopped it.
    fn head_child(
        &self,
        opts: &[Vec<HoleOption>],
        sp: &Space,
        st: &mut State,
        tails: &Tables,
        mut kid: Node,
        lim: &mut Budget,
    ) -> Option<f64> {
        if lim.tick() {
            return Some(kid.bound);
        }
        let thr = st.pool.threshold();
        if kid.bound >= thr {
            st.cut(kid.k, kid.bound);
            return None;
        }
        // NOTE: Frank–Wolfe refinement (30 iterations from the parent's z) of every node
        // above the heads: it tightens the first bounds of its children; the heads
        // themselves go to the tail query, which prunes on its own exact bound.
        let left = kid.k - kid.fixed.len();
        let room = sp.room_kg - kid.mass;
        match bound(&sp.items, &kid.a, kid.cost, kid.next, left, room, &kid.dual, thr, 30) {
            Some(b) => {
                kid.bound = kid.bound.max(b.value);
                kid.dual = b.dual;
                if kid.bound >= thr {
                    st.cut(kid.k, kid.bound);
                    return None;
                }
            }
            None => return None,
        }
        self.exact_heads(opts, sp, st, tails, &kid, lim)
    }

    /// The children of a count's root, searched in parallel (on any number of threads,
    /// one included, the same way). The first child is searched first, its own children
    /// the same way down to [`LEFTMOST_DEPTH`] weights (the leftmost path), and the other
    /// children then in parallel, each branch from a copy of the pool with what the
    /// first found. A branch prunes against its own threshold only, so what each explores
    /// does not depend on the number of threads or their timing: the same input gives
    /// the same candidates and counts on any machine (unless a limit stops it).
    fn parallel_heads(
        &self,
        opts: &[Vec<HoleOption>],
        sp: &Space,
        st: &mut State,
        tails: &Tables,
        kids: Vec<Node>,
        lim: &mut Budget,
    ) -> Option<f64> {
        use rayon::prelude::*;
        let thr = st.pool.threshold();
        let (mut live, dead): (Vec<Node>, Vec<Node>) = kids.into_iter().partition(|k| k.bound < thr);
        for d in &dead {
            st.cut(d.k, d.bound);
        }
        // The lead ([`Problem::lead`]) keeps only the first child of its levels.
        if lim.lead_levels > 0 {
            lim.lead_levels -= 1;
            live.truncate(1);
        }
        // NOTE: the first child first, down to 3 weights, and only then its siblings
        // from the pool it leaves: the best configurations lie mostly under the lowest
        // bounds, and siblings searched alongside it (each from the pool as it was)
        // could not prune on what it finds. On the heavy case's K = 1 proof, 33.8 M head
        // nodes become 26.1 M. The depth, measured with the incumbent's count searched
        // first: 25.6 M at 1, 22.0 M at 2, 20.7 M at 3 and the same at 5 and 8
        // (docs/performance.md, "The leftmost path first").
        let mut first_open = None;
        if live.first().is_some_and(|k| k.fixed.len() <= LEFTMOST_DEPTH) {
            let first = live.remove(0);
            lim.leftmost = true;
            first_open = self.head_child(opts, sp, st, tails, first, lim);
            lim.leftmost = false;
        }
        let fork = st.fork();
        // NOTE: the threads take the children in order, each the next one left
        // (`par_bridge`), so the largest subtrees (the first positions) start first: on
        // the heavy case's proof the first child holds 29–69 % of a count's nodes, and
        // rayon's halving split had left one thread idle behind it. What each branch
        // explores does not depend on which thread runs it, and the branches are merged
        // in order, so the results and counts are unchanged (docs/performance.md,
        // "The children in order").
        let mut branches: Vec<(usize, State, Budget, Option<f64>)> = live
            .into_iter()
            .enumerate()
            .par_bridge()
            .map(|(i, kid)| {
                let (mut st2, mut lim2) = (fork.fork(), lim.fork());
                let open = self.head_child(opts, sp, &mut st2, tails, kid, &mut lim2);
                lim2.flush();
                (i, st2, lim2, open)
            })
            .collect();
        branches.sort_by_key(|b| b.0);
        let branches = branches.into_iter().map(|(_, a, b, c)| (a, b, c));
        let mut open: Option<f64> = first_open;
        for (st2, lim2, o) in branches {
            st.merge(st2);
            lim.absorb(&lim2);
            if let Some(o) = o {
                open = Some(open.map_or(o, |x: f64| x.min(o)));
            }
        }
        open
    }

    /// The last head level, without building nodes (it is where the search spends its
    /// time): every child (one more weight at a later position) bounded by φ at this
    /// node's z, and the tails of each child that passes queried at once.
    fn last_heads(
        &self,
        opts: &[Vec<HoleOption>],
        sp: &Space,
        st: &mut State,
        tails: &Tables,
        node: &Node,
        lim: &mut Budget,
    ) -> Option<f64> {
        let (d, z) = (node.dual, node.dual.z);
        let zz = 0.5 * dot(&z, &z);
        let suffix = completion_bounds(sp, &d, tails.t);
        let mut head = node.fixed.clone();
        let room = sp.room_kg - node.mass;
        // φ at the node's dual point; a child's fixed mass m adds ν m ([`Dual`]).
        let base = dot(&z, &node.a) - zz + node.cost + d.budget_term(room);
        for (q, rest) in suffix.iter().enumerate().skip(node.next) {
            let Some(rest) = *rest else { break };
            if !sp.items.live(q) {
                continue;
            }
            if lim.tick() {
                return Some(node.bound);
            }
            let zg = dot(&z, &sp.items.dir[q]) + d.nu;
            for (o, it) in sp.items.items[q].iter().enumerate() {
                let b = (base + it.scale * zg + it.cost + rest).max(node.bound);
                if b >= st.pool.threshold() {
                    st.cut(node.k, b);
                    continue;
                }
                lim.queries += 1;
                let a = add(&node.a, &it.v);
                head.push((q as u16, o as u8));
                let mut v = Offer {
                    problem: self,
                    opts,
                    sp,
                    st,
                    lim,
                    k: node.k,
                    head: &head,
                };
                tails.query(q + 1, &a, node.cost + it.cost, room - it.scale, &mut v);
                head.pop();
                if lim.stopped {
                    return Some(node.bound);
                }
            }
        }
        None
    }

    /// The exact meet-in-the-middle search from each count's root (module docs), lowest
    /// root bound first; returns (head nodes, tail queries, complete). A count stopped by a limit
    /// leaves its open bound in `st.heap`.
    fn exact(
        &self,
        opts: &[Vec<HoleOption>],
        sp: &Space,
        st: &mut State,
        mut roots: Vec<Node>,
        lim: Limits,
    ) -> (usize, usize, bool) {
        roots.sort_by(|a, b| a.bound.total_cmp(&b.bound));
        let mut budget = Budget::new(lim.max_nodes, lim.deadline);
        budget.parallel = lim.parallel;
        let mut complete = true;
        if let Some(open) = self.lead(opts, sp, st, &roots, lim, &mut budget) {
            complete = false;
            st.heap.push(open);
        }
        for root in roots {
            if root.bound >= st.pool.threshold() {
                st.cut(root.k, root.bound);
                continue;
            }
            if !complete {
                st.heap.push(root);
                continue;
            }
            let Some(tails) = sp.tails_for(root.k) else {
                complete = false;
                st.heap.push(root);
                continue;
            };
            if let Some(open) = self.search_count(opts, sp, st, tails, &root, &mut budget) {
                complete = false;
                st.heap.push(Node { bound: open, ..root });
            }
        }
        (budget.nodes, budget.queries, complete)
    }

    /// The exact search of one count from its root, narrowed first
    /// ([`Problem::narrow`]); the smallest bound left open when a limit stopped it.
    fn search_count(
        &self,
        opts: &[Vec<HoleOption>],
        sp: &Space,
        st: &mut State,
        tails: &Tables,
        root: &Node,
        budget: &mut Budget,
    ) -> Option<f64> {
        match self.narrow(sp, st, root) {
            Narrowed::Pruned => None,
            Narrowed::Same => self.exact_heads(opts, sp, st, tails, root, budget),
            Narrowed::To(sub) => {
                let c = sub.compact();
                match self.own_tables(opts, sp, &c, tails) {
                    Some(tb) => self.exact_heads(opts, &c, st, &tb, root, budget),
                    None => self.exact_heads(opts, &sub, st, tails, root, budget),
                }
            }
        }
    }

    /// The lead: before the counts are searched in order of their root bounds, the
    /// subtree at the end of the leftmost path ([`LEFTMOST_DEPTH`] weights) of the count
    /// that holds the best configuration known (the incumbent's), so that what it finds
    /// prunes the counts searched before that count. Its subtree is searched again with
    /// its count (at a lower threshold: a fraction of the first search).
    ///
    /// It may take `lim.lead_share` of the node limit and of the time left. A lead that
    /// does not complete within that share is undone (the pool, the records and the node
    /// counts as before it), so the search then searches exactly the nodes it would
    /// without it (a search limited by time has lost the lead's time); its nodes are in
    /// no count. Whether a lead completes within its node share does not depend on the
    /// machine, except for a lead within about 64 nodes per thread of its share; the time
    /// share is the safety net of a search limited by time (160 holes in 10 s). A lead that
    /// the search's own limits stop is kept: it returns the open root.
    fn lead(
        &self,
        opts: &[Vec<HoleOption>],
        sp: &Space,
        st: &mut State,
        roots: &[Node],
        lim: Limits,
        budget: &mut Budget,
    ) -> Option<Node> {
        use std::sync::atomic::Ordering::Relaxed;
        if !lim.parallel || lim.lead_share <= 0.0 {
            return None;
        }
        let k = st.pool.leaves.first()?.config.changed_holes.len();
        let root = roots.iter().find(|r| r.k == k && r.bound < st.pool.threshold())?;
        let tails = sp.tails_for(k)?;
        let share = lim.lead_share.min(1.0);
        let now = Instant::now();
        let saved = (st.clone(), budget.clone(), budget.shared.load(Relaxed));
        // NOTE: the node share rounded up, at least one node.
        let share_nodes = ((lim.max_nodes as f64 * share).ceil() as usize).max(1);
        let cap = saved.2.saturating_add(share_nodes).min(lim.max_nodes);
        budget.max_nodes = cap;
        budget.deadline = now + lim.deadline.saturating_duration_since(now).mul_f64(share);
        budget.next_look = budget.nodes + 1;
        budget.lead_levels = LEFTMOST_DEPTH;
        let open = self.search_count(opts, sp, st, tails, root, budget);
        (budget.max_nodes, budget.deadline, budget.lead_levels) = (lim.max_nodes, lim.deadline, 0);
        let open = open?;
        // The search's own node limit stopped the lead only if it was the lead's cap: the
        // threads may pass a smaller cap by up to 64 nodes each, and past the limit too.
        let by_search = (cap == lim.max_nodes && budget.shared.load(Relaxed) >= cap) || Instant::now() >= lim.deadline;
        if by_search {
            return Some(Node {
                bound: open,
                ..root.clone()
            });
        }
        let (st0, b0, shared) = saved;
        *st = st0;
        *budget = b0;
        budget.shared.store(shared, Relaxed);
        None
    }

    /// Reduced-cost fixing at a node ([`ruled_out_positions`]): the positions it rules
    /// out for the node's subtree, as a masked space ([`Space::masked`]).
    fn narrow(&self, sp: &Space, st: &mut State, node: &Node) -> Narrowed {
        let fix = ruled_out_positions(sp, node, st.pool.threshold());
        if fix.ruled_out == 0 {
            return Narrowed::Same;
        }
        st.cut(node.k, fix.cut);
        st.ruled_out += fix.ruled_out;
        if fix.keep.len() < node.k - node.fixed.len() {
            return Narrowed::Pruned;
        }
        Narrowed::To(Box::new(sp.masked(&fix.keep)))
    }

    /// Tail tables of their own for a count narrowed to the positions of `c` (compact),
    /// when they hold at most half the tails of the full `tails`.
    // NOTE: half: tighter boxes for 0.05–0.14 s of building on 40 holes; above it the
    // full tables serve the count (valid, looser) and the memory stays near one table.
    fn own_tables(&self, opts: &[Vec<HoleOption>], sp: &Space, c: &Space, tails: &Tables) -> Option<Tables> {
        if Tables::size(&c.items.items, tails.t) > 0.5 * Tables::size(&sp.items.items, tails.t) {
            return None;
        }
        let admissible = |picks: &[(u16, u8)]| !self.node_violates(opts, c, picks);
        Tables::new(&c.items.items, tails.t, c.nr, admissible).filter(|tb| tb.t == tails.t)
    }

    /// Best-first branch-and-bound over the counts `ks`, from the leaves in `pool`.
    fn branch_and_bound(
        &self,
        opts: &[Vec<HoleOption>],
        sp: &Space,
        ks: std::ops::RangeInclusive<usize>,
        pool: Pool,
        lim: Limits,
    ) -> Run {
        let kmax = *ks.end();
        let mut st = State {
            pool,
            heap: BinaryHeap::new(),
            best_k: vec![None; kmax + 1],
            cut_k: vec![f64::INFINITY; kmax + 1],
            qp_solves: 0,
            qp_failures: 0,
            ruled_out: 0,
            deadline: lim.deadline,
        };
        for l in st.pool.leaves.clone() {
            let k = l.config.changed_holes.len();
            if ks.contains(&k) && st.best_k[k].as_ref().is_none_or(|b| l.lin < b.lin) {
                st.best_k[k] = Some(l);
            }
        }
        for k in ks {
            let base = sp.mu * k as f64;
            if k == 0 {
                let lin = 0.5 * dot(&sp.rc, &sp.rc);
                if let Some(leaf) = self.leaf(opts, sp, &[], lin) {
                    st.record(0, leaf);
                }
                continue;
            }
            st.heap.push(Node {
                bound: base,
                strong: false,
                k,
                next: 0,
                fixed: Vec::new(),
                a: sp.rc,
                cost: base,
                mass: 0.0,
                dual: Dual::ZERO,
            });
        }
        // NOTE: no beam dive before the exact search: measured on the example, a dive of
        // 64 per count cost ~0.8 s and saved 0.03 % of the head nodes (the seeds and the
        // depth-first order already find the optimum early).
        let mut roots = Vec::new();
        for root in st.heap.clone().into_sorted_vec().into_iter().rev() {
            let mut r = root;
            if Instant::now() >= lim.deadline {
                roots.push(r);
                continue;
            }
            if self.refine(opts, sp, &mut st, &mut r, true) {
                roots.push(r);
            }
        }
        st.heap.clear();
        let (nodes, queries, complete) = self.exact(opts, sp, &mut st, roots, lim);
        let open = st.heap.peek().map_or(f64::INFINITY, |n| n.bound);
        for n in std::mem::take(&mut st.heap) {
            st.cut(n.k, n.bound);
        }
        let best = st.pool.leaves.first().map_or(f64::INFINITY, |l| l.lin);
        Run {
            lower_bound: if complete { best } else { open.min(best) },
            pool: st.pool.leaves,
            best_k: st.best_k,
            cut_k: st.cut_k,
            complete,
            nodes,
            queries,
            qp_solves: st.qp_solves,
            qp_failures: st.qp_failures,
            ruled_out: st.ruled_out,
        }
    }
}

impl Problem<'_> {
    /// Linearised objective of a full choice in the search space.
    fn linear_objective(&self, opts: &[Vec<HoleOption>], sp: &Space, choice: &[usize]) -> f64 {
        let mut a = sp.rc;
        let mut cost = 0.0;
        for (q, &h) in sp.holes.iter().enumerate() {
            if let Some(o) = sp.opt_of[q].iter().position(|&x| x == choice[h]) {
                a = add(&a, &sp.items.items[q][o].v);
                cost += sp.items.items[q][o].cost + sp.mu;
            }
        }
        debug_assert!(choice.len() == opts.len());
        0.5 * dot(&a, &a) + cost
    }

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
        // objective; measured largest errors with this band (δ/2 in brackets): example
        // 1.4e-3 (2.75e-3), 80 holes 1.3e-3 (2.7e-3), 160 holes 5.2e-4, the mirror trim
        // 9.2e-4, the heavy imbalance 8.0e-4 (3.1e-3), the CoM 5 mm off axis 0.014 (0.22).
        // With μ + 0.1 % (until 2026-12-17) δ/2 was 6.5 times the example's error and 26
        // times the heavy case's, and the heavy case's K = 1 proof took 2.2 times the head
        // nodes (docs/performance.md).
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
        let mut order: Vec<usize> = (0..self.n()).filter(|&h| opts[h].len() > 1).collect();
        order.sort_by(|&a, &b| {
            cont.mass_by_hole_kg[b]
                .abs()
                .total_cmp(&cont.mass_by_hole_kg[a].abs())
                .then(a.cmp(&b))
        });
        let deadline = t0 + std::time::Duration::from_secs_f64(max_seconds.max(0.0));
        let (inc, mut sp, others) = self.linearisation_point(&opts, cont, &order, deadline);
        sp.tails = self.tail_tables(&opts, &sp);
        let tail_weights = sp.tails.len();
        // The table the memory limit left out, if one was (fewer positions than its
        // weights, or more than 2³² tails, are not the limit's doing).
        let longer_table_mb = (tail_weights < 3 && order.len() > tail_weights)
            .then(|| table_bytes(&sp, tail_weights + 1))
            .flatten()
            .map(|b| b / 1e6);
        let scale = inc.as_ref().map_or(cont.objective, |c| c.objective).abs();
        // A change is a weight added to an empty hole, or an installed weight removed or
        // swapped: a configuration of at most `max_weights` weights with n₀ installed
        // changes at most max_weights + n₀ holes (a trim may remove some to add others).
        let installed = self.installed.iter().filter(|p| p.is_some()).count();
        // Each added or swapped-in weight takes one from stock, so at most the stock plus
        // the removals of installed weights: counts beyond cannot exist, and their
        // relaxation would only hold the open bound down.
        let stock: usize = self.hw.parts.iter().map(|p| p.stock).sum();
        let kmax = (self.hw.targets.max_weights + installed)
            .min(order.len())
            .min(stock.saturating_add(installed));
        let lim = Limits {
            max_nodes,
            deadline,
            parallel: true,
            // NOTE: a fifth of the node limit and of the time left: the heavy case's K = 5
            // lead at the default limits takes 4.1 M of 5 M head nodes (about 5 s of 12 s
            // on two threads, 9.7 s on one); on 160 holes in 10 s the time share cuts it at
            // 2 s (proven gap 3.5–3.6 % instead of 3.4 %, the same best).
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
        let front = if installed == 0 {
            self.front(&opts, &sp, &run, kmax, lim)
        } else {
            Vec::new()
        };
        let mut leaves = run.pool.clone();
        // The front's per-count searches may have found better configurations.
        for f in &front {
            if !leaves.iter().any(|l| l.config.choice == f.config.choice) {
                leaves.push(Leaf {
                    lin: self.linear_objective(&opts, &sp, &f.config.choice),
                    config: f.config.clone(),
                });
            }
        }
        leaves.sort_by(|a, b| a.lin.total_cmp(&b.lin));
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
            elapsed_s: t0.elapsed().as_secs_f64(),
            front,
        };
        Ok((pool, stats))
    }

    /// A configuration with one weight more than `choice`: the best single addition,
    /// then weights moved at that count by [`Problem::improve`]. A seed for the front's
    /// searches at counts the main search ruled out (their depth-first search alone
    /// may stop at its node share before it meets a good configuration).
    fn grow(&self, opts: &[Vec<HoleOption>], sp: &Space, choice: &[usize], deadline: Instant) -> Option<Leaf> {
        let from = positions(sp, choice);
        let (mut a, mut cost) = (sp.rc, 0.0);
        for &(q, o) in &from {
            let it = &sp.items.items[q as usize][o as usize];
            a = add(&a, &it.v);
            cost += it.cost + sp.mu;
        }
        let mut best: Option<(f64, Vec<(u16, u8)>)> = None;
        for (q, items) in sp.items.items.iter().enumerate() {
            if from.iter().any(|&(p, _)| p as usize == q) {
                continue;
            }
            for (o, it) in items.iter().enumerate() {
                let w = add(&a, &it.v);
                let val = 0.5 * dot(&w, &w) + cost + it.cost + sp.mu;
                if best.as_ref().is_some_and(|b| b.0 <= val) {
                    continue;
                }
                let mut fixed = from.clone();
                fixed.push((q as u16, o as u8));
                if !self.node_violates(opts, sp, &fixed) {
                    best = Some((val, fixed));
                }
            }
        }
        let (_, fixed) = best?;
        let (fixed, lin, _) = self.improve(opts, sp, &fixed, deadline, true, MAX_EVALUATED);
        self.leaf(opts, sp, &fixed, lin)
    }

    /// The weights-versus-residual front: the best configuration per number of weights,
    /// from the search's own leaves where they are proven, otherwise from a search at
    /// that count alone (within the remaining limits).
    fn front(&self, opts: &[Vec<HoleOption>], sp: &Space, run: &Run, kmax: usize, lim: Limits) -> Vec<FrontPoint> {
        use rayon::prelude::*;
        // What the main search settled, and a seed for every other count: the main
        // search's best at that count or the previous count's grown by one weight.
        let mut settled: Vec<Option<(Leaf, f64)>> = vec![None; kmax + 1];
        let mut seeds: Vec<Option<Leaf>> = vec![None; kmax + 1];
        let mut prev: Option<Leaf> = None;
        for k in 1..=kmax {
            let known = run.best_k.get(k).cloned().flatten();
            let cut = run.cut_k.get(k).copied().unwrap_or(f64::INFINITY);
            match known {
                Some(l) if l.lin <= cut => {
                    settled[k] = Some((l.clone(), l.lin));
                    prev = Some(l);
                }
                _ => {
                    let grown = prev
                        .as_ref()
                        .and_then(|p| self.grow(opts, sp, &p.config.choice, lim.deadline));
                    seeds[k] = known.into_iter().chain(grown).min_by(|a, b| a.lin.total_cmp(&b.lin));
                    prev = seeds[k].clone();
                }
            }
        }
        // The other counts: one short search each, in parallel. Each is sequential and
        // limited by its own node count, so its result does not depend on the threads.
        let open: Vec<usize> = (1..=kmax).filter(|&k| settled[k].is_none()).collect();
        let searched: Vec<(usize, Option<Settled>)> = open
            .into_par_iter()
            .map(|k| {
                let pool = Pool {
                    keep: 1,
                    band: 0.0,
                    leaves: seeds[k].clone().into_iter().collect(),
                };
                // NOTE: 0.2 % of the node limit per count: the front's extra counts are
                // the ones the main search ruled out, kept short (a fraction of a
                // second each on the example) and marked unproven when cut off.
                let share = Limits {
                    max_nodes: (lim.max_nodes / 500).max(1),
                    deadline: lim.deadline,
                    parallel: false,
                    lead_share: 0.0,
                };
                let r = self.branch_and_bound(opts, sp, k..=k, pool, share);
                // Proven at this count only if no pruned or open node of k could beat
                // it (the pool may hold other counts' leaves).
                let cut = r.cut_k.get(k).copied().unwrap_or(f64::INFINITY);
                let found = r.best_k.get(k).cloned().flatten().map(|l| {
                    let proven = l.lin <= cut;
                    (l, cut, proven)
                });
                (k, found)
            })
            .collect();
        let mut points: Vec<Option<Settled>> = settled
            .into_iter()
            .map(|s| s.map(|(l, lower)| (l, lower, true)))
            .collect();
        for (k, found) in searched {
            points[k] = found;
        }
        let mut out = Vec::new();
        for (l, lower, proven) in points.into_iter().flatten() {
            let c = l.config;
            out.push(FrontPoint {
                weights: c.weights.len(),
                objective: c.objective,
                linearised_objective: l.lin,
                max_residual_ratio: c.residuals.iter().map(|r| r.abs()).fold(0.0, f64::max),
                added_mass_kg: c.weights_mass_kg,
                proven,
                lower_bound: lower.min(l.lin),
                config: c,
            });
        }
        // From the smallest count that meets every tolerance (all counts if none does).
        if let Some(first) = out.iter().position(|p| p.max_residual_ratio <= 1.0) {
            out.drain(..first);
        }
        out
    }
}

/// A front count's best leaf, its proven lower bound and whether it is proven.
type Settled = (Leaf, f64, bool);

/// The local search's state: the assignment, its linearised residual and cost, the
/// parts it uses and its added mass.
struct Local {
    x: Assign,
    a: Vr,
    cost: f64,
    used: Vec<usize>,
    mass: f64,
}

/// A configuration in search positions: the item of each position, if any.
type Assign = Vec<Option<u8>>;

/// Changes of a local-search move: (position, item afterwards).
type Moves = Vec<(usize, Option<u8>)>;

impl Problem<'_> {
    /// The local search's state at the items `start`.
    fn local_start(&self, opts: &[Vec<HoleOption>], sp: &Space, start: &[(u16, u8)]) -> Local {
        let mut st = Local {
            x: vec![None; sp.items.len()],
            a: sp.rc,
            cost: 0.0,
            used: vec![0; self.hw.parts.len()],
            mass: 0.0,
        };
        for &(q, o) in start {
            st.x[q as usize] = Some(o);
        }
        // In position order, so the sums do not depend on the order of `start`.
        for (q, o) in st.x.iter().enumerate() {
            let Some(o) = *o else { continue };
            let it = &sp.items.items[q][o as usize];
            let opt = &opts[sp.holes[q]][sp.opt_of[q][o as usize]];
            st.a = add(&st.a, &it.v);
            st.cost += it.cost + sp.mu;
            if let Some(p) = opt.part {
                st.used[p] += 1;
            }
            st.mass += opt.delta_kg;
        }
        st
    }

    /// Local search on the linearised objective (cheap: O(nr) per move): best
    /// improvement over changes of one position (add, remove, swap a part) and of any two
    /// positions together, within stock and (plain design) budget; with `keep_count`
    /// only the moves that keep the number of weights; within at most `max_evaluated`
    /// evaluated moves (and [`MAX_EVALUATED`]). Returns the local optimum as (position,
    /// item) pairs, its linearised objective and how many moves it evaluated.
    fn improve(
        &self,
        opts: &[Vec<HoleOption>],
        sp: &Space,
        start: &[(u16, u8)],
        deadline: Instant,
        keep_count: bool,
        max_evaluated: usize,
    ) -> (Vec<(u16, u8)>, f64, usize) {
        let max_evaluated = max_evaluated.min(MAX_EVALUATED);
        let npos = sp.items.len();
        let item = |q: usize, o: Option<u8>| o.map(|o| &sp.items.items[q][o as usize]);
        let opt = |q: usize, o: u8| &opts[sp.holes[q]][sp.opt_of[q][o as usize]];
        let Local {
            mut x,
            mut a,
            mut cost,
            mut used,
            mut mass,
        } = self.local_start(opts, sp, start);
        let f = |a: &Vr, c: f64| 0.5 * dot(a, a) + c;
        let budget = self.hw.targets.max_added_mass_kg * (1.0 + 1e-12);
        // One change: position q from x[q] to `to`; returns (a, cost, Δmass) afterwards.
        let step = |x: &Assign, a: &Vr, cost: f64, q: usize, to: Option<u8>| {
            let mut a2 = *a;
            let mut c2 = cost;
            let mut dm = 0.0;
            if let Some(it) = item(q, x[q]) {
                a2 = std::array::from_fn(|i| a2[i] - it.v[i]);
                c2 -= it.cost + sp.mu;
                dm -= opt(q, x[q].unwrap_or(0)).delta_kg;
            }
            if let Some(it) = item(q, to) {
                a2 = add(&a2, &it.v);
                c2 += it.cost + sp.mu;
                dm += opt(q, to.unwrap_or(0)).delta_kg;
            }
            (a2, c2, dm)
        };
        let stock_ok = |used: &[usize], moves: &[(usize, Option<u8>)], x: &Assign| {
            let mut u = used.to_vec();
            for &(q, to) in moves {
                if let Some(p) = x[q].and_then(|o| opt(q, o).part) {
                    u[p] -= 1;
                }
                if let Some(p) = to.and_then(|o| opt(q, o).part) {
                    u[p] += 1;
                }
            }
            u.iter().zip(&self.hw.parts).all(|(n, p)| *n <= p.stock)
        };
        let mut evaluated = 0usize;
        for _ in 0..200 {
            if Instant::now() >= deadline || evaluated >= max_evaluated {
                break;
            }
            let cur = f(&a, cost);
            let mut best: Option<(f64, Moves)> = None;
            // The moves are copied only when they improve on the best so far: most of the
            // ~40 000 pairs per pass are worse, and allocating each cost more than its test.
            let mut consider = |val: f64, dm: f64, moves: &[(usize, Option<u8>)], x: &Assign, used: &[usize]| {
                let count_kept = || {
                    let added: i32 = moves
                        .iter()
                        .map(|&(q, to)| to.is_some() as i32 - x[q].is_some() as i32)
                        .sum();
                    added == 0
                };
                if val < best.as_ref().map_or(cur - 1e-12, |b| b.0)
                    && (!keep_count || count_kept())
                    && (!sp.monotone || mass + dm <= budget)
                    && stock_ok(used, moves, x)
                {
                    best = Some((val, moves.to_vec()));
                }
            };
            for q in 0..npos {
                if evaluated >= max_evaluated || Instant::now() >= deadline {
                    break;
                }
                let tos = std::iter::once(None).chain((0..sp.items.items[q].len()).map(|o| Some(o as u8)));
                for to in tos.filter(|t| *t != x[q]) {
                    let (a2, c2, dm) = step(&x, &a, cost, q, to);
                    evaluated += 1;
                    consider(f(&a2, c2), dm, &[(q, to)], &x, &used);
                    // Change a second, later position too (moving a weight, trading one
                    // for two): every pair, O(nr) each (~40 000 pairs for 40 holes).
                    for q2 in q + 1..npos {
                        let tos2 = std::iter::once(None).chain((0..sp.items.items[q2].len()).map(|o| Some(o as u8)));
                        for to2 in tos2.filter(|t| *t != x[q2]) {
                            let (a3, c3, dm2) = step(&x, &a2, c2, q2, to2);
                            evaluated += 1;
                            consider(f(&a3, c3), dm + dm2, &[(q, to), (q2, to2)], &x, &used);
                        }
                    }
                }
            }
            let Some((_, moves)) = best else { break };
            for (q, to) in moves {
                let (a2, c2, dm) = step(&x, &a, cost, q, to);
                if let Some(p) = x[q].and_then(|o| opt(q, o).part) {
                    used[p] -= 1;
                }
                if let Some(p) = to.and_then(|o| opt(q, o).part) {
                    used[p] += 1;
                }
                (a, cost, mass) = (a2, c2, mass + dm);
                x[q] = to;
            }
        }
        let out: Vec<(u16, u8)> = x
            .iter()
            .enumerate()
            .filter_map(|(q, o)| o.map(|o| (q as u16, o)))
            .collect();
        (out, f(&a, cost), evaluated)
    }

    /// Leaves the local search's optimum (an iterated local search, docs/balancing.md,
    /// "The incumbent"): from the optimum of [`Problem::improve`] at `start`, every
    /// configuration with one or two of its weights removed is improved again, and the
    /// best valid one met is the next point; when none is better, the best valid change
    /// of three positions ([`Problem::three_changes`]) and the local search from it. Ends
    /// when neither improves, after [`ESCAPE_ROUNDS`] points, or when [`ESCAPE_MOVES`]
    /// moves are spent. Returns the valid configurations the local searches ended at,
    /// best (linearised) first, each once: local optima, except where the move budget
    /// ended a local search part-way.
    ///
    /// On the heavy imbalance of docs/balancing.md the local search alone stops at 1.723
    /// (11 weights); removals reach 1.351 (10), three changes then 1.277 (11).
    fn escape(&self, opts: &[Vec<HoleOption>], sp: &Space, start: &[(u16, u8)], deadline: Instant) -> Vec<Leaf> {
        let mut left = ESCAPE_MOVES;
        let mut met: Vec<Leaf> = Vec::new();
        // A local search from `from` within the moves left, and where it ended when that
        // is valid (exactly evaluated), recorded once in `met`.
        let run = |from: &[(u16, u8)], left: &mut usize, met: &mut Vec<Leaf>| {
            let (out, lin, used) = self.improve(opts, sp, from, deadline, false, *left);
            *left = left.saturating_sub(used);
            let leaf = self.leaf(opts, sp, &out, lin)?;
            if !met.iter().any(|m| m.config.choice == leaf.config.choice) {
                met.push(leaf);
            }
            Some((out, lin))
        };
        let Some(mut cur) = run(start, &mut left, &mut met) else {
            return met;
        };
        for _ in 0..ESCAPE_ROUNDS {
            let mut best: Option<(Vec<(u16, u8)>, f64)> = None;
            'removals: for i in 0..cur.0.len() {
                for j in i..cur.0.len() {
                    if left == 0 || Instant::now() >= deadline {
                        break 'removals;
                    }
                    let mut from = cur.0.clone();
                    from.remove(j);
                    if j != i {
                        from.remove(i);
                    }
                    if let Some(got) = run(&from, &mut left, &mut met)
                        && best.as_ref().is_none_or(|b| got.1 < b.1)
                    {
                        best = Some(got);
                    }
                }
            }
            let improves = |b: &(Vec<(u16, u8)>, f64)| b.1 < cur.1 - 1e-12;
            if !best.as_ref().is_some_and(improves) {
                best = self
                    .three_changes(opts, sp, &cur.0, cur.1)
                    .and_then(|c| run(&c, &mut left, &mut met));
            }
            match best.filter(improves) {
                Some(b) => cur = b,
                None => break,
            }
        }
        met.sort_by(|a, b| a.lin.total_cmp(&b.lin));
        met
    }

    /// A valid configuration that changes three positions of `cur` (linearised objective
    /// `lin`) and is better than it: every triple of single-position changes (add, remove,
    /// swap a part) at distinct positions is evaluated on the linear model, and the best
    /// [`TRIPLES_KEPT`] below `lin` are checked exactly in order; the first valid one is
    /// the best valid triple unless all of those fail. `None` when none of them is valid
    /// or the layout has more than [`MAX_TRIPLES`] triples.
    fn three_changes(
        &self,
        opts: &[Vec<HoleOption>],
        sp: &Space,
        cur: &[(u16, u8)],
        lin: f64,
    ) -> Option<Vec<(u16, u8)>> {
        let Local { x, a, cost, .. } = self.local_start(opts, sp, cur);
        let changes = single_changes(sp, &x);
        let n = changes.len() as f64;
        if n * n * n / 6.0 > MAX_TRIPLES {
            return None;
        }
        // The best triples below `lin`: (objective, (i, j, l)).
        let mut kept = Lowest::new(TRIPLES_KEPT, lin - 1e-12);
        for (i, ci) in changes.iter().enumerate() {
            for (j, cj) in changes.iter().enumerate().skip(i + 1).filter(|(_, c)| c.0 != ci.0) {
                let aij = add(&add(&a, &ci.2), &cj.2);
                let cij = cost + ci.3 + cj.3;
                for (l, cl) in changes.iter().enumerate().skip(j + 1).filter(|(_, c)| c.0 != cj.0) {
                    let w = add(&aij, &cl.2);
                    kept.offer(0.5 * dot(&w, &w) + cij + cl.3, (i, j, l));
                }
            }
        }
        kept.into_sorted().into_iter().find_map(|(_, (i, j, l))| {
            let out = applied(&x, &[&changes[i], &changes[j], &changes[l]]);
            self.leaf(opts, sp, &out, 0.0).map(|_| out)
        })
    }

    /// Up to `keep` (at most [`TRIPLES_KEPT`]) best valid configurations that change one
    /// or two positions of `cur`, each with its linearised objective: the pool's seeds
    /// around the incumbent. Every single and pair change is evaluated on the linear model
    /// (about 29 000 on the example, 4.6·10⁵ on 160 holes; pairs only up to
    /// [`MAX_TRIPLES`]), the best 64 per configuration kept are checked exactly in order.
    fn two_changes(&self, opts: &[Vec<HoleOption>], sp: &Space, cur: &[(u16, u8)], keep: usize) -> Vec<Leaf> {
        let keep = keep.min(TRIPLES_KEPT);
        let Local { x, a, cost, .. } = self.local_start(opts, sp, cur);
        let changes = single_changes(sp, &x);
        let pairs = changes.len() as f64 * changes.len() as f64 / 2.0 <= MAX_TRIPLES;
        let f = |w: &Vr, c: f64| 0.5 * dot(w, w) + c;
        // NOTE: at most 64 tries per configuration kept: where most changes break the
        // weight count or the budget, an exact evaluation of each of 10⁵ would cost more
        // than the search it seeds.
        let mut kept = Lowest::new(64 * keep, f64::INFINITY);
        for (i, ci) in changes.iter().enumerate() {
            let ai = add(&a, &ci.2);
            kept.offer(f(&ai, cost + ci.3), (i, None));
            if !pairs {
                continue;
            }
            for (j, cj) in changes.iter().enumerate().skip(i + 1).filter(|(_, c)| c.0 != ci.0) {
                kept.offer(f(&add(&ai, &cj.2), cost + ci.3 + cj.3), (i, Some(j)));
            }
        }
        kept.into_sorted()
            .into_iter()
            .filter_map(|(lin, (i, j))| {
                let picked: Vec<&Change> = std::iter::once(&changes[i]).chain(j.map(|j| &changes[j])).collect();
                self.leaf(opts, sp, &applied(&x, &picked), lin)
            })
            .take(keep)
            .collect()
    }
}

/// The `cap` lowest-valued entries offered below a ceiling: kept by pruning to the `cap`
/// lowest once twice as many have gathered, so an offer costs one comparison in most
/// cases and the memory stays at 2·`cap`.
struct Lowest<T> {
    cap: usize,
    worst: f64,
    items: Vec<(f64, T)>,
}

impl<T> Lowest<T> {
    fn new(cap: usize, ceiling: f64) -> Self {
        Self {
            cap: cap.max(1),
            worst: ceiling,
            items: Vec::new(),
        }
    }

    fn offer(&mut self, value: f64, item: T) {
        if value < self.worst {
            self.items.push((value, item));
            if self.items.len() >= 2 * self.cap {
                self.prune();
                self.worst = self.items[self.cap - 1].0;
            }
        }
    }

    /// Sorted by value (offer order on ties), at most `cap`.
    fn prune(&mut self) {
        self.items.sort_by(|p, q| p.0.total_cmp(&q.0));
        self.items.truncate(self.cap);
    }

    /// The kept entries, lowest first.
    fn into_sorted(mut self) -> Vec<(f64, T)> {
        self.prune();
        self.items
    }
}

/// A change of one position: (position, item afterwards, Δ scaled residual, Δ cost).
type Change = (usize, Option<u8>, Vr, f64);

/// Every change of one position of `x` (add a weight, remove it, swap its part) on the
/// linear model.
fn single_changes(sp: &Space, x: &Assign) -> Vec<Change> {
    let mut out = Vec::new();
    for (q, &now) in x.iter().enumerate() {
        let tos = std::iter::once(None).chain((0..sp.items.items[q].len()).map(|o| Some(o as u8)));
        for to in tos.filter(|&t| t != now) {
            let (mut dv, mut dc) = ([0.0; NR], 0.0);
            if let Some(o) = now {
                let it = &sp.items.items[q][o as usize];
                dv = std::array::from_fn(|i| dv[i] - it.v[i]);
                dc -= it.cost + sp.mu;
            }
            if let Some(o) = to {
                let it = &sp.items.items[q][o as usize];
                dv = add(&dv, &it.v);
                dc += it.cost + sp.mu;
            }
            out.push((q, to, dv, dc));
        }
    }
    out
}

/// `x` with `changes` made, as (position, item) pairs.
fn applied(x: &Assign, changes: &[&Change]) -> Vec<(u16, u8)> {
    let mut y = x.clone();
    for c in changes {
        y[c.0] = c.1;
    }
    y.iter()
        .enumerate()
        .filter_map(|(q, o)| o.map(|o| (q as u16, o)))
        .collect()
}

/// NOTE: at most 200 improving moves per local search (each lowers the objective), and
/// at most 2·10⁶ moves evaluated in all, counted move by move (a pass over the example's
/// 40 holes and 6 parts is about 28 000 moves, so some 70 passes, more than it ever
/// takes; one over 60 parts per hole about 2.8 million, so the budget ends the first
/// pass): a budget in moves, not only in time, so that what a search finds does not
/// depend on the machine's speed, and a large layout does not spend the search's time
/// limit here. The best move met when a limit ends a pass is made.
const MAX_EVALUATED: usize = 2_000_000;

/// NOTE: [`Problem::escape`]'s budget, 2·10⁷ evaluated moves in all, and at most 8
/// points: in moves, so that it does not depend on the machine's speed. Counted and
/// timed by a temporary trace: the example's escape takes 1.3·10⁶ moves in 21 local
/// searches (0.04 s), the heavy imbalance's 1.1·10⁷ in 187 (0.25–0.28 s), 80 holes
/// 1.3·10⁷ in 56 (0.28–0.42 s), and 160 holes spend the whole budget in 21 (0.36 s).
const ESCAPE_MOVES: usize = 20_000_000;
const ESCAPE_ROUNDS: usize = 8;

/// Weights fixed along the leftmost path ([`Problem::parallel_heads`], [`Problem::lead`]).
const LEFTMOST_DEPTH: usize = 3;

/// NOTE: at most 3·10⁷ triples, n³/6 for n single changes (the example's 40 holes have
/// 240 changes, 2.3·10⁶ triples, 7 ms on the heavy imbalance by a temporary trace; 80
/// holes about 1.8·10⁷; 160 holes about 1.5·10⁸, which skip the three-change step), of
/// which the best 64 are checked exactly in order: a triple that breaks stock, the
/// budget, the weight count or a ratio is passed over.
const MAX_TRIPLES: f64 = 3e7;
const TRIPLES_KEPT: usize = 64;

#[cfg(test)]
mod tests {
    use super::super::fixtures::{base, brute_force, example, small_hw};
    use super::*;

    /// More options than the tables' 16-bit indices hold is an error naming the count,
    /// not a search without tables; one fewer is searched.
    #[test]
    fn a_layout_beyond_the_tables_indices_is_named() {
        let hole = |n: usize| {
            (0..=n)
                .map(|i| HoleOption {
                    part: i.checked_sub(1),
                    delta_kg: 0.001 * i as f64,
                    changed: i > 0,
                })
                .collect::<Vec<_>>()
        };
        let mut opts = vec![hole(6); 10_922];
        opts.push(hole(2));
        assert_eq!(opts.iter().map(|o| o.len() - 1).sum::<usize>(), 65_534);
        assert!(too_large(&opts).is_ok());
        opts.push(hole(1));
        let e = too_large(&opts).unwrap_err().to_string();
        assert!(
            e.contains("at most 65534 hole options") && e.contains("this layout has 65535"),
            "{e}"
        );
        // One hole of 257 changes would wrap its 8-bit item index (the search then
        // claimed a complete, wrong optimum): refused; 256 are searched.
        assert!(too_large(&[hole(256), hole(3)]).is_ok());
        let e = too_large(&[hole(3), hole(257)]).unwrap_err().to_string();
        assert!(
            e.contains("at most 256 changes of one hole") && e.contains("has 257"),
            "{e}"
        );
    }

    /// `[check] max_table_mb` sets the longest tails: on the example the default keeps
    /// the three-weight table (42 MB), a 1 MB limit stops at two-weight tails.
    #[test]
    fn the_table_memory_limit_sets_the_tail_length() {
        let (mut hw, b) = example();
        let lengths = |hw: &super::super::hardware::Hardware| {
            let p = plain(hw, b);
            let opts = p.options();
            let cont = p.continuous().unwrap();
            let order: Vec<usize> = (0..p.n()).filter(|&h| opts[h].len() > 1).collect();
            let deadline = Instant::now() + std::time::Duration::from_secs(60);
            let (_, sp, _) = p.linearisation_point(&opts, &cont, &order, deadline);
            p.tail_tables(&opts, &sp).iter().map(|t| t.t).collect::<Vec<_>>()
        };
        assert_eq!(lengths(&hw), [1, 2, 3]);
        hw.check.max_table_mb = 1.0;
        assert_eq!(lengths(&hw), [1, 2]);
    }

    fn plain<'a>(hw: &'a super::super::hardware::Hardware, b: super::super::update::MassProperties) -> Problem<'a> {
        Problem {
            base: b,
            hw,
            installed: vec![None; hw.holes.len()],
        }
    }

    /// A pool fed more leaves within its band than it keeps: it holds the K best and
    /// [`MAX_BANDED`] more, prunes at its last leaf, and every leaf offered below that
    /// last leaf is in it, so the band it states ([`Pool::covered_band`]) is covered.
    #[test]
    fn a_full_pool_states_the_band_it_covers() {
        let (hw, b) = example();
        let p = plain(&hw, b);
        let opts = p.options();
        let config = p.incumbent(&opts, &p.continuous().unwrap()).unwrap();
        let (keep, band) = (5, 1.0);
        let mut pool = Pool {
            keep,
            band,
            leaves: Vec::new(),
        };
        // Objectives 0.5 down to 0.5 − 0.2 in a scrambled order, all within the band.
        let n = keep + MAX_BANDED + 500;
        let lin = |i: usize| 0.5 - 0.2 * ((i * 7919) % n) as f64 / n as f64;
        for i in 0..n {
            let mut c = config.clone();
            c.choice[0] = i;
            pool.insert(Leaf { lin: lin(i), config: c });
        }
        assert_eq!(pool.leaves.len(), keep + MAX_BANDED);
        let last = pool.leaves.last().unwrap().lin;
        assert_eq!(pool.threshold(), last);
        let covered = Pool::covered_band(&pool.leaves, keep, band);
        assert!((covered - (last - pool.leaves[keep - 1].lin)).abs() < 1e-15 && covered < band);
        let below = (0..n).filter(|&i| lin(i) < last).count();
        assert_eq!(below, keep + MAX_BANDED - 1, "every leaf below the last one is kept");
        // A pool that is not full covers its whole band.
        pool.leaves.truncate(keep + 3);
        assert_eq!(Pool::covered_band(&pool.leaves, keep, band), band);
    }

    /// The exact search against enumeration of every choice, on layouts of 4–8 holes
    /// with every part, several stocks and counts: the K best objectives agree.
    #[test]
    fn exact_search_matches_brute_force_on_small_layouts() {
        // (holes, parts (mass, stock), max weights, added-mass budget (kg)); the last
        // three budgets bind (the budget's multiplier in the bound, docs/balancing.md).
        type Case<'a> = (usize, &'a [(f64, usize)], usize, f64);
        let cases: [Case; 8] = [
            (4, &[(0.00145, 2), (0.00385, 2), (0.00815, 1)], 12, 0.06),
            (6, &[(0.00145, 2), (0.00385, 2), (0.00815, 1)], 12, 0.06),
            (6, &[(0.00305, 10), (0.0051, 10)], 3, 0.06),
            (8, &[(0.00145, 1), (0.0024, 2), (0.00815, 2)], 4, 0.06),
            (8, &[(0.00385, 10)], 12, 0.06),
            (6, &[(0.00145, 2), (0.00385, 2), (0.00815, 2)], 12, 0.006),
            (8, &[(0.00145, 2), (0.0024, 2), (0.00815, 2)], 12, 0.0105),
            (8, &[(0.00305, 4), (0.0051, 4), (0.00815, 4)], 12, 0.016),
        ];
        let mut ruled_out = 0;
        for (n, parts, max_w, budget) in cases {
            let mut hw = small_hw(n, parts);
            hw.targets.max_weights = max_w;
            hw.targets.max_added_mass_kg = budget;
            let p = plain(&hw, base());
            let cont = p.continuous().unwrap();
            let (cands, stats) = p.discrete_within(&cont, 5, 1_000_000, 60.0).unwrap();
            ruled_out += stats.ruled_out;
            assert!(stats.complete && stats.proven_gap == 0.0, "{n} holes: {stats:?}");
            let bf = brute_force(&p, 5);
            let got: Vec<f64> = cands.iter().map(|c| c.objective).collect();
            assert_eq!(got.len(), bf.len(), "{n} holes");
            for (a, b) in got.iter().zip(&bf) {
                assert!((a - b).abs() < 1e-9, "{n} holes: search {got:?} vs brute force {bf:?}");
            }
            assert!(cont.objective <= got[0] + 1e-6);
        }
        // Reduced-cost fixing took part in the searches compared.
        assert!(ruled_out > 0, "no position was ruled out");
    }

    /// A search stopped anywhere states a lower bound at or below the linearised optimum
    /// (the complete search's best), and its best is not below that optimum: layouts of
    /// 16–24 holes, node limits from 1 to 10⁵ on one thread.
    #[test]
    fn a_stopped_search_never_states_a_bound_above_the_optimum() {
        type Case<'a> = (usize, &'a [(f64, usize)], f64);
        let cases: [Case; 3] = [
            (16, &[(0.00145, 4), (0.00385, 4), (0.00815, 4)], 0.06),
            (20, &[(0.00145, 6), (0.0024, 6), (0.00815, 6)], 0.03),
            (24, &[(0.00305, 8), (0.0051, 8), (0.00815, 8)], 0.016),
        ];
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let mut stopped = 0;
        for (n, parts, budget) in cases {
            let mut hw = small_hw(n, parts);
            hw.targets.max_added_mass_kg = budget;
            let p = plain(&hw, base());
            let cont = p.continuous().unwrap();
            let (_, full) = one.install(|| p.discrete_within(&cont, 5, 10_000_000, 60.0)).unwrap();
            assert!(full.complete, "{n} holes: {full:?}");
            for limit in [1, 100, 1000, 3000, 10_000, 30_000, 100_000] {
                let (cands, st) = one.install(|| p.discrete_within(&cont, 5, limit, 60.0)).unwrap();
                assert!(
                    st.open_bound <= full.open_bound + 1e-12,
                    "{n} holes, {limit} nodes: {st:?} vs {full:?}"
                );
                let best_lin = st.open_bound + st.proven_gap;
                assert!(best_lin >= full.open_bound - 1e-12 && !cands.is_empty());
                stopped += usize::from(!st.complete);
            }
        }
        assert!(stopped > 0, "no search stopped");
    }

    /// A ring of `holes` holes, four brass parts of the example's masses (`stock` each)
    /// and a budget of `budget_kg`.
    fn ring(holes: usize, stock: usize, budget_kg: f64) -> super::super::hardware::Hardware {
        let mut hw = small_hw(
            holes,
            &[(0.00145, stock), (0.0024, stock), (0.00385, stock), (0.00815, stock)],
        );
        hw.targets.max_added_mass_kg = budget_kg;
        hw
    }

    /// 36 holes and 30 g: about 20 000 head nodes over a few dozen root children per
    /// count, complete in under a second on one thread.
    fn ring_36() -> super::super::hardware::Hardware {
        ring(36, 8, 0.03)
    }

    /// A complete search explores the same nodes and finds the same candidates on any
    /// number of threads: the branches of a count's root do not depend on which thread
    /// takes them, or when ([`Problem::parallel_heads`]).
    #[test]
    fn a_complete_search_is_the_same_on_any_number_of_threads() {
        let hw = ring_36();
        let p = plain(&hw, base());
        let cont = p.continuous().unwrap();
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let (cands, st) = pool.install(|| p.discrete_within(&cont, 5, 1_000_000, 60.0)).unwrap();
            assert!(st.complete, "{threads} threads: {} nodes", st.nodes);
            let picks: Vec<(Vec<usize>, u64)> = cands
                .iter()
                .map(|c| (c.choice.clone(), c.objective.to_bits()))
                .collect();
            (picks, st.nodes, st.tail_queries, st.ruled_out, st.open_bound.to_bits())
        };
        let one = on(1);
        assert!(one.1 > 10_000, "too small to split: {} nodes", one.1);
        for threads in [2, 3, 8] {
            assert_eq!(on(threads), one, "{threads} threads against one");
        }
    }

    /// A search stopped by its node limit has searched that many head nodes: each
    /// thread's nodes count once against the limit (a parallel branch's nodes, taken
    /// into its parent, were counted again at the parent's next look, and a search of
    /// the heavy case stopped at 13.8 of its 25 million), and a little more than the limit
    /// is searched before every thread has seen it.
    #[test]
    fn a_node_limited_search_stops_at_its_limit() {
        let hw = ring_36();
        let p = plain(&hw, base());
        let cont = p.continuous().unwrap();
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let (_, st) = pool.install(|| p.discrete_within(&cont, 5, 5_000, 60.0)).unwrap();
            assert_eq!(st.stopped_by, Some(Limit::Nodes), "{threads} threads");
            // NOTE: a thread counts its nodes at its looks (every 64 nodes) and when a
            // branch ends, so the limit is passed by the nodes searched before every
            // thread has seen it (hundreds here, of 5 000).
            assert!(
                (5_000..6_000).contains(&st.nodes),
                "{threads} threads: {} nodes",
                st.nodes
            );
        }
    }

    /// What a search of [`heavy_small`] gave: the pool's (choice, objective bits), head
    /// nodes, tail queries, positions ruled out, complete, and the lower bound's bits.
    type Outcome = (Vec<(Vec<usize>, u64)>, usize, usize, usize, bool, u64);

    /// A 20-hole layout with a heavy imbalance (the CoM of the heavy stress case): the
    /// best needs 11 weights, and the lead searches 156 of the 25 700 head nodes of a
    /// complete K = 1 search with a band of 10⁻³. Returns a search of it on one thread (node limits
    /// then stop at the same node) with a given lead share and node limit.
    fn heavy_small(hw: &super::super::hardware::Hardware) -> impl Fn(f64, usize) -> Outcome + '_ {
        let mut b = base();
        b.com_g_m = nalgebra::Vector3::new(7.5e-4, -9.0e-4, 1.2e-3);
        let p = plain(hw, b);
        let opts = p.options();
        let cont = p.continuous().unwrap();
        let order: Vec<usize> = (0..p.n()).filter(|&h| opts[h].len() > 1).collect();
        // NOTE: a deadline of 10⁶ s, so that only the node share cuts a lead.
        let deadline = Instant::now() + std::time::Duration::from_secs(1_000_000);
        let (inc, mut sp, others) = p.linearisation_point(&opts, &cont, &order, deadline);
        sp.tails = p.tail_tables(&opts, &sp);
        let seeds = p.seeds(&opts, &sp, &inc.unwrap(), &others, 1);
        let kmax = hw.targets.max_weights.min(order.len());
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        move |lead_share: f64, max_nodes: usize| {
            let mut pool = Pool {
                keep: 1,
                band: 1e-3,
                leaves: Vec::new(),
            };
            for l in &seeds {
                pool.insert(l.clone());
            }
            let lim = Limits {
                max_nodes,
                deadline,
                parallel: true,
                lead_share,
            };
            let r = one.install(|| p.branch_and_bound(&opts, &sp, 0..=kmax, pool, lim));
            let mut found: Vec<(Vec<usize>, u64)> = r
                .pool
                .iter()
                .map(|l| (l.config.choice.clone(), l.lin.to_bits()))
                .collect();
            found.sort();
            (
                found,
                r.nodes,
                r.queries,
                r.ruled_out,
                r.complete,
                r.lower_bound.to_bits(),
            )
        }
    }

    /// The lead changes how a complete search goes, not what it finds; and a lead that
    /// its node share cuts after tens of nodes (parallel branches of its subtree merged)
    /// is undone, so the search goes exactly as without one: to the end, and to
    /// the node limit when that stops it.
    #[test]
    fn a_lead_cut_by_its_share_is_undone() {
        let hw = ring(20, 10, 0.06);
        let search = heavy_small(&hw);
        let without = search(0.0, 10_000_000);
        let whole = search(1.0, 10_000_000);
        assert!(without.4 && whole.4, "complete");
        assert_eq!(whole.0, without.0, "what a complete search finds");
        assert_ne!(whole.1, without.1, "the lead was not searched");
        // NOTE: 5e-6 of 10⁷ nodes: a share of 50 head nodes, a third of the lead's 156.
        assert_eq!(search(5e-6, 10_000_000), without, "a cut lead against none");
        // A node limit that stops the search after the lead: the undone lead's nodes do
        // not count against it (a share of 60 of 3 000).
        let limited = search(0.0, 3_000);
        assert!(!limited.4 && limited.1 >= 3_000, "{} nodes", limited.1);
        assert_eq!(search(0.02, 3_000), limited, "a cut lead against none, at the limit");
    }

    /// A lead that the search's own node limit stops is kept, not undone: the search
    /// stops there, and the bound it states is still below the optimum.
    #[test]
    fn a_lead_the_node_limit_stops_is_kept() {
        let hw = ring(20, 10, 0.06);
        let search = heavy_small(&hw);
        let optimum = f64::from_bits(search(0.0, 10_000_000).5);
        let kept = search(1.0, 100);
        assert!(!kept.4, "stopped");
        assert!((100..200).contains(&kept.1), "{} nodes", kept.1);
        assert!(
            f64::from_bits(kept.5) <= optimum,
            "bound {} above the optimum {optimum}",
            f64::from_bits(kept.5)
        );
        assert_ne!(kept, search(0.0, 100), "the stopped lead was undone");
    }

    /// A small layout's problem, its options and the space linearised at its
    /// incumbent.
    fn small_space(hw: &super::super::hardware::Hardware) -> (Problem<'_>, Vec<Vec<HoleOption>>, Space) {
        let p = plain(hw, base());
        let opts = p.options();
        let cont = p.continuous().unwrap();
        let order: Vec<usize> = (0..p.n()).filter(|&h| opts[h].len() > 1).collect();
        let deadline = Instant::now() + std::time::Duration::from_secs(60);
        let (_, sp, _) = p.linearisation_point(&opts, &cont, &order, deadline);
        (p, opts, sp)
    }

    /// The linearised objective of search-position items, as the local search sums it.
    fn items_objective(p: &Problem, opts: &[Vec<HoleOption>], sp: &Space, c: &[(u16, u8)]) -> f64 {
        let l = p.local_start(opts, sp, c);
        0.5 * dot(&l.a, &l.a) + l.cost
    }

    /// The three-change step gives the best valid configuration three changes away when
    /// it beats the start, and nothing otherwise: against every triple of changes at
    /// distinct positions, on a layout whose stock and budget let every triple be valid,
    /// from the empty configuration and from the incumbent.
    #[test]
    fn three_changes_is_the_best_triple_of_changes() {
        let mut hw = small_hw(6, &[(0.00145, 20), (0.00385, 20), (0.00815, 20)]);
        hw.targets.max_added_mass_kg = 1.0;
        hw.targets.max_weights = 6;
        hw.targets.min_inertia_ratio = 1.0;
        // A per-weight cost of the residuals' size, so that a triple's ranking depends on
        // what each change adds or removes.
        hw.targets.change_cost = 40.0;
        hw.targets.mass_cost_per_kg = 4000.0;
        let (p, opts, sp) = small_space(&hw);
        let deadline = Instant::now() + std::time::Duration::from_secs(60);
        let (inc, ..) = p.improve(&opts, &sp, &[], deadline, false, MAX_EVALUATED);
        let mut tried = 0;
        for start in [Vec::new(), inc, vec![(0, 0), (1, 1), (2, 2), (3, 0)]] {
            let lin = items_objective(&p, &opts, &sp, &start);
            let x = p.local_start(&opts, &sp, &start).x;
            let ch = single_changes(&sp, &x);
            let mut best = f64::INFINITY;
            for i in 0..ch.len() {
                for j in i + 1..ch.len() {
                    for l in j + 1..ch.len() {
                        if ch[i].0 == ch[j].0 || ch[j].0 == ch[l].0 || ch[i].0 == ch[l].0 {
                            continue;
                        }
                        let c = applied(&x, &[&ch[i], &ch[j], &ch[l]]);
                        if p.leaf(&opts, &sp, &c, 0.0).is_some() {
                            best = best.min(items_objective(&p, &opts, &sp, &c));
                        }
                    }
                }
            }
            match p.three_changes(&opts, &sp, &start, lin) {
                Some(c) => {
                    let f = items_objective(&p, &opts, &sp, &c);
                    assert!(
                        (f - best).abs() <= 1e-12 * (1.0 + best.abs()),
                        "{f} vs the best triple {best}"
                    );
                    assert!(f < lin && p.leaf(&opts, &sp, &c, 0.0).is_some());
                    let changed = (0..sp.items.len())
                        .filter(|&q| x[q] != c.iter().find(|e| e.0 as usize == q).map(|e| e.1))
                        .count();
                    assert_eq!(changed, 3);
                    tried += 1;
                }
                None => assert!(best >= lin - 1e-12, "missed a triple at {best} below {lin}"),
            }
        }
        assert!(tried > 0, "no start had a better triple: the case does not test it");
    }

    /// The escape returns valid, distinct local optima of the local search, best
    /// first, the best no worse than the local search alone from the same start; and
    /// the pool's seeds hold the incumbent and the best changes of one or two holes.
    #[test]
    fn escape_meets_distinct_valid_local_optima_best_first() {
        let hw = small_hw(8, &[(0.00145, 4), (0.00385, 4), (0.00815, 4)]);
        let (p, opts, sp) = small_space(&hw);
        let deadline = Instant::now() + std::time::Duration::from_secs(60);
        let (_, alone, _) = p.improve(&opts, &sp, &[], deadline, false, MAX_EVALUATED);
        let met = p.escape(&opts, &sp, &[], deadline);
        assert!(!met.is_empty());
        assert!(met[0].lin <= alone + 1e-12, "{} > {alone}", met[0].lin);
        for (i, l) in met.iter().enumerate() {
            let c = positions(&sp, &l.config.choice);
            let exact = p.leaf(&opts, &sp, &c, l.lin).expect("a valid local optimum");
            assert_eq!(exact.config.objective, l.config.objective);
            assert!((items_objective(&p, &opts, &sp, &c) - l.lin).abs() < 1e-12);
            let (_, again, _) = p.improve(&opts, &sp, &c, deadline, false, MAX_EVALUATED);
            assert!(
                again >= l.lin - 1e-12,
                "not a local optimum: {} improves to {again}",
                l.lin
            );
            if let Some(next) = met.get(i + 1) {
                assert!(next.lin >= l.lin && next.config.choice != l.config.choice);
            }
        }
        let inc = met[0].config.clone();
        let others: Vec<Configuration> = met[1..].iter().map(|l| l.config.clone()).collect();
        let seeds = p.seeds(&opts, &sp, &inc, &others, 5);
        assert_eq!(seeds[0].config.choice, inc.choice);
        let pairs = p.two_changes(&opts, &sp, &positions(&sp, &inc.choice), 10);
        assert_eq!(pairs.len(), 10);
        for w in pairs.windows(2) {
            assert!(w[0].lin <= w[1].lin);
        }
        for l in &pairs {
            assert!(seeds.iter().any(|s| s.config.choice == l.config.choice));
            let changed = (0..p.n()).filter(|&h| l.config.choice[h] != inc.choice[h]).count();
            assert!((1..=2).contains(&changed), "{changed} holes changed");
        }
    }

    /// A continuous optimum that rounds to more than the budget still gives an incumbent
    /// (the smallest changes dropped until it is valid), which sets the band.
    #[test]
    fn an_over_budget_rounding_still_gives_an_incumbent() {
        let mut hw = small_hw(6, &[(0.00385, 6), (0.00815, 6)]);
        hw.targets.max_added_mass_kg = 0.02;
        let p = plain(&hw, base());
        let opts = p.options();
        let mut cont = p.continuous().unwrap();
        cont.mass_by_hole_kg = vec![0.00815; 6];
        let inc = p.incumbent(&opts, &cont).expect("an incumbent");
        assert!(inc.weights_mass_kg <= 0.02 + 1e-12, "{}", inc.weights_mass_kg);
    }

    /// A trim may change more holes than `max_weights` (remove some weights, add
    /// others) and stay within it: the search covers every count of changes up to
    /// max_weights + the installed weights, and its K best equal brute force's.
    #[test]
    fn a_trim_may_change_more_holes_than_max_weights() {
        let mut hw = small_hw(6, &[(0.00145, 4), (0.00385, 4), (0.00815, 4)]);
        hw.targets.max_weights = 3;
        let installed = vec![Some(2), Some(2), Some(2), None, None, None];
        let added: Vec<f64> = installed
            .iter()
            .map(|p| p.map_or(0.0, |p| hw.parts[p].mass_kg))
            .collect();
        let p = Problem {
            base: plain(&hw, base()).apply(&added),
            hw: &hw,
            installed,
        };
        let cont = p.continuous().unwrap();
        let (cands, stats) = p.discrete_within(&cont, 5, 1_000_000, 60.0).unwrap();
        assert!(stats.complete && stats.proven_gap == 0.0, "{stats:?}");
        let bf = brute_force(&p, 5);
        let got: Vec<f64> = cands.iter().map(|c| c.objective).collect();
        assert_eq!(got.len(), bf.len());
        for (a, b) in got.iter().zip(&bf) {
            assert!((a - b).abs() < 1e-9, "search {got:?} vs brute force {bf:?}");
        }
        assert!(
            cands.iter().any(|c| c.changed_holes.len() > 3),
            "no candidate changes more than max_weights holes: the case does not test it"
        );
    }

    /// A band narrower than twice the linearisation error is widened by one more search
    /// (δ = 4 × the error), after which the K candidates are the brute-force K best of
    /// the exact objective. Without a per-weight cost (μ = 0) the band starts at 0.1 % of
    /// the objective, below the errors of this layout's heavy weights.
    #[test]
    fn a_narrow_band_is_widened_to_the_linearisation_error() {
        let mut hw = small_hw(8, &[(0.00385, 4), (0.00815, 4)]);
        hw.targets.change_cost = 0.0;
        let p = plain(&hw, base());
        let cont = p.continuous().unwrap();
        let inc = p.incumbent(&p.options(), &cont).unwrap();
        let band0 = 1e-3 * inc.objective.abs();
        let (cands, stats) = p.discrete_within(&cont, 5, 1_000_000, 60.0).unwrap();
        assert!(stats.complete, "{stats:?}");
        assert!(stats.band > band0, "band {} not widened from about {band0}", stats.band);
        assert!(stats.linearisation_error <= 0.5 * stats.band, "{stats:?}");
        let bf = brute_force(&p, 5);
        assert_eq!(cands.len(), bf.len());
        for (c, b) in cands.iter().zip(&bf) {
            assert!((c.objective - b).abs() < 1e-9, "{} vs {b}", c.objective);
        }
    }

    #[test]
    fn stock_and_count_limits_are_respected() {
        let mut hw = small_hw(6, &[(0.00385, 1)]);
        hw.targets.max_weights = 2;
        let p = plain(&hw, base());
        let cont = p.continuous().unwrap();
        let (cands, _) = p.discrete(&cont, 5, 100_000).unwrap();
        for c in &cands {
            assert!(c.weights.len() <= 1, "one part in stock: {:?}", c.weights);
        }
    }

    /// The shipped example against the independent reference optimum (a MIQP/MINLP
    /// solve of the same objective, docs/balancing.md): objective 0.390196 with six
    /// weights, 34.05 g, proven optimal. The node limit (not the generous time limit)
    /// decides, so the test is the same on a loaded machine.
    #[test]
    fn val_example_optimum_matches_the_independent_reference() {
        let (hw, b) = example();
        let p = plain(&hw, b);
        let cont = p.continuous().unwrap();
        let (cands, stats) = p.discrete_within(&cont, 5, 100_000_000, 600.0).unwrap();
        eprintln!(
            "{:.2} s, {} head nodes, {} tail queries",
            stats.elapsed_s, stats.nodes, stats.tail_queries
        );
        let best = &cands[0];
        assert!(stats.complete && stats.proven_gap_relative <= 1e-6, "{stats:?}");
        // Stopped early, the bound it states stays at or below the linearised optimum.
        for limit in [3_000, 30_000, 300_000] {
            let (_, st) = p.discrete_within(&cont, 5, limit, 600.0).unwrap();
            assert!(
                !st.complete && st.open_bound <= stats.open_bound + 1e-12,
                "{limit}: {st:?}"
            );
        }
        assert!(best.objective <= 0.3902, "objective {}", best.objective);
        let mut got: Vec<(String, String)> = best
            .weights
            .iter()
            .map(|&(h, q)| (hw.holes[h].id.clone(), hw.parts[q].id.clone()))
            .collect();
        got.sort();
        let want = [
            ("L02", "W-M6-06"),
            ("L03", "W-M6-10"),
            ("L07", "W-M6-16"),
            ("L09", "W-M6-16"),
            ("L11", "W-M6-16"),
            ("U14", "B-M6-06"),
        ];
        let want: Vec<(String, String)> = want.iter().map(|(a, b)| (a.to_string(), b.to_string())).collect();
        assert_eq!(got, want);
        assert!((best.weights_mass_kg - 0.03405).abs() < 1e-9);
        // K best distinct, ascending, exact.
        assert!(
            cands
                .windows(2)
                .all(|w| w[0].objective <= w[1].objective && w[0].choice != w[1].choice)
        );
        // The band covers the linearisation error of everything re-evaluated.
        assert!(stats.linearisation_error <= 0.5 * stats.band, "{stats:?}");
        // The front: one point per count from the first that meets the tolerances to
        // max_weights, each within tolerance, and a proven point is not above its bound.
        let counts: Vec<usize> = stats.front.iter().map(|f| f.weights).collect();
        assert_eq!(counts, (5..=hw.targets.max_weights).collect::<Vec<_>>());
        for f in &stats.front {
            assert!(
                f.max_residual_ratio <= 1.0,
                "{} weights: {}",
                f.weights,
                f.max_residual_ratio
            );
            assert!(!f.proven || f.linearised_objective <= f.lower_bound + 1e-12);
            assert!(f.lower_bound <= f.linearised_objective + 1e-12);
        }
        let six = stats.front.iter().find(|f| f.weights == 6).unwrap();
        assert!(six.proven && (six.objective - best.objective).abs() < 1e-12);
    }

    /// Every choice of `n` positions from `next` on (one option each) within `room`:
    /// (positions used, linearised objective with the node's residual `a` and cost).
    fn choices(sp: &Space, node: &Node, n: usize, room: f64) -> Vec<(Vec<usize>, f64)> {
        fn go(
            sp: &Space,
            q0: usize,
            n: usize,
            acc: (Vr, f64, f64),
            used: &mut Vec<usize>,
            room: f64,
            out: &mut Vec<(Vec<usize>, f64)>,
        ) {
            if n == 0 {
                if acc.2 <= room {
                    out.push((used.clone(), 0.5 * dot(&acc.0, &acc.0) + acc.1));
                }
                return;
            }
            for q in q0..sp.items.len() {
                for it in &sp.items.items[q] {
                    used.push(q);
                    go(
                        sp,
                        q + 1,
                        n - 1,
                        (add(&acc.0, &it.v), acc.1 + it.cost, acc.2 + it.scale),
                        used,
                        room,
                        out,
                    );
                    used.pop();
                }
            }
        }
        let mut out = Vec::new();
        go(
            sp,
            node.next,
            n,
            (node.a, node.cost, 0.0),
            &mut Vec::new(),
            room,
            &mut out,
        );
        out
    }

    proptest::proptest! {
        /// Reduced-cost fixing rules out only positions that no choice below the
        /// threshold uses: on random layouts (removals too: negative mass changes),
        /// nodes with weights already fixed (so the count left and the mass room are the
        /// node's), spaces with positions already ruled out, duals (any dual is valid)
        /// and thresholds, every choice within the room that uses a ruled-out position
        /// has an objective at or above the threshold and the bound stated for it.
        #[test]
        fn ruled_out_positions_hold_no_choice_below_the_threshold(
            dirs in proptest::collection::vec(proptest::collection::vec(-1.0f64..1.0, 3), 5..8),
            masses in proptest::collection::vec(proptest::collection::vec(-0.5f64..1.0, 1..3), 8),
            a3 in proptest::collection::vec(-2.0f64..2.0, 3),
            z3 in proptest::collection::vec(-2.0f64..2.0, 3),
            nu in 0.0f64..2.0,
            n in 1usize..4,
            fixed in 0usize..3,
            fixed_mass in 0.0f64..1.0,
            next in 0usize..2,
            room in 0.5f64..3.0,
            dead in 0u32..256,
            quantile in 0.0f64..1.0,
        ) {
            let dir: Vec<Vr> = dirs.iter().map(|d| [d[0], d[1], d[2], 0.0, 0.0, 0.0, 0.0]).collect();
            let opts: Vec<Vec<(f64, f64)>> = masses[..dir.len()]
                .iter()
                .map(|ms| ms.iter().map(|&m| (m, 0.1 * m)).collect())
                .collect();
            let npos = dir.len();
            let full = Space {
                holes: Arc::new((0..npos).collect()),
                opt_of: Arc::new(opts.iter().map(|o| (1..=o.len()).collect()).collect()),
                items: Steps::new(dir, &opts),
                rc: [0.0; NR],
                mu: 0.0,
                nr: 3,
                monotone: false,
                room_kg: room,
                tails: Vec::new(),
            };
            // Positions ruled out before (bit q of `dead`, the first two kept).
            let live: Vec<usize> = (0..npos).filter(|&q| q < 2 || dead & (1 << q) == 0).collect();
            let sp = full.masked(&live);
            let node = Node {
                bound: 0.0,
                strong: false,
                k: n + fixed,
                next,
                // Weights fixed earlier: only their count, residual, cost and mass matter.
                fixed: vec![(0, 0); fixed],
                a: [a3[0], a3[1], a3[2], 0.0, 0.0, 0.0, 0.0],
                cost: 0.3,
                mass: fixed_mass,
                dual: Dual { z: [z3[0], z3[1], z3[2], 0.0, 0.0, 0.0, 0.0], nu },
            };
            let left_room = room - fixed_mass;
            // Half the cases at the relaxation's own dual point, where the bound is tight
            // and positions are ruled out; the others at the random one.
            let mut node = node;
            if quantile < 0.5
                && let Some(b) = bound(&sp.items, &node.a, node.cost, next, n, left_room, &node.dual, f64::INFINITY, 200)
            {
                node.dual = b.dual;
            }
            let all: Vec<(Vec<usize>, f64)> = choices(&full, &node, n, left_room)
                .into_iter()
                .filter(|(used, _)| used.iter().all(|q| live.contains(q)))
                .collect();
            proptest::prop_assume!(!all.is_empty());
            let mut fs: Vec<f64> = all.iter().map(|c| c.1).collect();
            fs.sort_by(f64::total_cmp);
            let thr = fs[((fs.len() - 1) as f64 * (2.0 * quantile).fract()) as usize];
            let Fixing { keep, ruled_out, cut } = ruled_out_positions(&sp, &node, thr);
            proptest::prop_assert!(keep.iter().all(|q| live.contains(q) && *q >= next));
            proptest::prop_assert_eq!(keep.len() + ruled_out, live.iter().filter(|&&q| q >= next).count());
            for (used, f) in &all {
                if used.iter().any(|q| !keep.contains(q)) {
                    proptest::prop_assert!(*f >= thr && *f >= cut - 1e-9, "{used:?}: {f} below {thr} / {cut}");
                }
            }
        }
    }
}
