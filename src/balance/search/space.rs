//! The search space of the exact discrete search: the free holes' options as residual
//! steps linearised at the incumbent, the nodes, leaves and limits of a search, its tail
//! tables, and reduced-cost fixing (docs/balancing.md, "Positions a node rules out").

use super::super::problem::{Configuration, DesignError, HoleOption, Problem};
use super::bounds::{Dual, NR, Pick, Steps, Vr, add, dot};
use super::tails::Tables;
use std::cmp::Ordering;
use std::sync::Arc;
use std::time::Instant;

/// Limits of one search.
#[derive(Debug, Clone, Copy)]
pub(super) struct Limits {
    pub(super) max_nodes: usize,
    pub(super) deadline: Instant,
    /// Search each count's root children in parallel. Their branches share the node
    /// limit through one counter, so where a *node-limited* parallel search stops depends
    /// on timing; the front's short, node-limited searches therefore run sequentially.
    pub(super) parallel: bool,
    /// Share of the node limit and of the time left that the lead ([`Problem::lead`])
    /// may take; 0 for no lead.
    pub(super) lead_share: f64,
}

/// The search space: free holes in order, their options as residual steps.
pub(super) struct Space {
    /// Hole of each search position (shared by the masked copies, [`Space::masked`]).
    pub(super) holes: Arc<Vec<usize>>,
    /// Option index (into `Problem::options`) of each item.
    pub(super) opt_of: Arc<Vec<Vec<usize>>>,
    pub(super) items: Steps,
    /// Linearised scaled residual with nothing changed.
    pub(super) rc: Vr,
    /// Per change cost μ.
    pub(super) mu: f64,
    /// Residual dimension.
    pub(super) nr: usize,
    /// Every option adds mass (plain design): a node over the budget is pruned.
    pub(super) monotone: bool,
    /// Mass the changes may add in all (kg): the budget less the installed weights, with
    /// the leaves' 1e-12 relative slack and 1 µg more.
    pub(super) room_kg: f64,
    /// Tail tables of 1, 2, 3 weights (as many as fit in memory).
    pub(super) tails: Vec<Tables>,
}

/// A configuration found by the search: linearised objective and exact evaluation.
#[derive(Debug, Clone)]
pub(super) struct Leaf {
    pub(super) lin: f64,
    pub(super) config: Configuration,
}

/// A node: k changes in total, the `fixed` picks so far, the rest among
/// positions ≥ `next`.
#[derive(Debug, Clone)]
pub(super) struct Node {
    pub(super) bound: f64,
    pub(super) strong: bool,
    pub(super) k: usize,
    pub(super) next: usize,
    pub(super) fixed: Vec<Pick>,
    pub(super) a: Vr,
    pub(super) cost: f64,
    /// Mass change of the fixed items (kg).
    pub(super) mass: f64,
    pub(super) dual: Dual,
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
pub(super) struct Run {
    pub(super) pool: Vec<Leaf>,
    /// Best leaf per k.
    pub(super) best_k: Vec<Option<Leaf>>,
    /// Smallest bound of a node of each k that was pruned or left open.
    pub(super) cut_k: Vec<f64>,
    pub(super) lower_bound: f64,
    pub(super) complete: bool,
    pub(super) nodes: usize,
    pub(super) queries: usize,
    pub(super) qp_solves: usize,
    pub(super) qp_failures: usize,
    pub(super) ruled_out: usize,
}

impl Run {
    /// Largest |exact − linearised| objective over the configurations re-evaluated.
    pub(super) fn linearisation_error(&self) -> f64 {
        self.pool
            .iter()
            .map(|l| (l.config.objective - l.lin).abs())
            .fold(0.0, f64::max)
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
    pub(super) fn space(&self, opts: &[Vec<HoleOption>], d_star: &[f64], order: &[usize]) -> Space {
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
    pub(super) fn tail_tables(&self, opts: &[Vec<HoleOption>], sp: &Space) -> Vec<Tables> {
        let admissible = |picks: &[Pick]| !self.node_violates(opts, sp, picks);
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
    pub(super) fn leaf(&self, opts: &[Vec<HoleOption>], sp: &Space, fixed: &[Pick], lin: f64) -> Option<Leaf> {
        let mut choice = vec![0usize; self.n()];
        for &Pick { position: q, item: o } in fixed {
            choice[sp.holes[q as usize]] = sp.opt_of[q as usize][o as usize];
        }
        self.evaluate(opts, &choice).map(|config| Leaf { lin, config })
    }

    /// Whether fixing these items already breaks stock or (plain design) the budget.
    pub(super) fn node_violates(&self, opts: &[Vec<HoleOption>], sp: &Space, fixed: &[Pick]) -> bool {
        let opt =
            |&Pick { position: q, item: o }: &Pick| &opts[sp.holes[q as usize]][sp.opt_of[q as usize][o as usize]];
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
    pub(super) fn tails_for(&self, k: usize) -> Option<&Tables> {
        self.tails.get(k.min(self.tails.len()).wrapping_sub(1))
    }

    /// The same positions with only `keep` (ascending) live ([`Steps::without`]).
    pub(super) fn masked(&self, keep: &[usize]) -> Space {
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
    pub(super) fn compact(&self) -> Space {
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
pub(super) struct Fixing {
    /// The live free positions kept, ascending.
    pub(super) keep: Vec<usize>,
    /// How many live free positions were ruled out.
    pub(super) ruled_out: usize,
    /// The smallest bound of those ruled out (∞ when none).
    pub(super) cut: f64,
}

pub(super) fn ruled_out_positions(sp: &Space, node: &Node, thr: f64) -> Fixing {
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
pub(super) enum Narrowed {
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
pub(super) fn table_bytes(sp: &Space, t: usize) -> Option<f64> {
    let tails = Tables::size(&sp.items.items, t);
    (tails <= u32::MAX as f64).then(|| Tables::bytes(tails))
}

/// The tail tables index the options (a hole and a change of its part) in 16 bits
/// ([`super::tails`]): a layout with more cannot be searched, and says so rather than
/// stopping without tables.
pub(super) fn too_large(opts: &[Vec<HoleOption>]) -> Result<(), DesignError> {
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
pub(super) fn completion_bounds(sp: &Space, d: &Dual, n: usize) -> Vec<Option<f64>> {
    let m: Vec<f64> = (0..sp.items.len())
        .map(|q| sp.items.best(q, &d.z, d.nu).map_or(f64::INFINITY, |b| b.0))
        .collect();
    suffix_smallest(&m, n)
}

/// A configuration's choice (option per hole) as search-position items.
pub(super) fn positions(sp: &Space, choice: &[usize]) -> Vec<Pick> {
    sp.holes
        .iter()
        .enumerate()
        .filter_map(|(q, &h)| {
            let o = sp.opt_of[q].iter().position(|&x| x == choice[h])?;
            Some(Pick::new(q, o))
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

impl Problem<'_> {
    /// Linearised objective of a full choice in the search space.
    pub(super) fn linear_objective(&self, opts: &[Vec<HoleOption>], sp: &Space, choice: &[usize]) -> f64 {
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
}
