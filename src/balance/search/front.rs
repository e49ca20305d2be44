//! The weights-versus-residual front ([`FrontPoint`]): the best configuration per number
//! of weights, from the main search where it settled the count, otherwise from a short
//! search at that count alone.

use super::super::problem::{HoleOption, Problem};
use super::FrontPoint;
use super::bounds::{Pick, add, dot};
use super::local::MAX_EVALUATED;
use super::pool::Pool;
use super::space::{Leaf, Limits, Run, Space, positions};
use std::time::Instant;

impl Problem<'_> {
    /// A configuration with one weight more than `choice`: the best single addition,
    /// then weights moved at that count by [`Problem::improve`]. A seed for the front's
    /// searches at counts the main search ruled out (their depth-first search alone
    /// may stop at its node share before it meets a good configuration).
    fn grow(&self, opts: &[Vec<HoleOption>], sp: &Space, choice: &[usize], deadline: Instant) -> Option<Leaf> {
        let from = positions(sp, choice);
        let (mut a, mut cost) = (sp.rc, 0.0);
        for &Pick { position: q, item: o } in &from {
            let it = &sp.items.items[q as usize][o as usize];
            a = add(&a, &it.v);
            cost += it.cost + sp.mu;
        }
        let mut best: Option<(f64, Vec<Pick>)> = None;
        for (q, items) in sp.items.items.iter().enumerate() {
            if from.iter().any(|p| p.position as usize == q) {
                continue;
            }
            for (o, it) in items.iter().enumerate() {
                let w = add(&a, &it.v);
                let val = 0.5 * dot(&w, &w) + cost + it.cost + sp.mu;
                if best.as_ref().is_some_and(|b| b.0 <= val) {
                    continue;
                }
                let mut fixed = from.clone();
                fixed.push(Pick::new(q, o));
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
    pub(super) fn front(
        &self,
        opts: &[Vec<HoleOption>],
        sp: &Space,
        run: &Run,
        kmax: usize,
        lim: Limits,
    ) -> Vec<FrontPoint> {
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
                // the ones the main search ruled out, kept short and marked unproven
                // when cut off.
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
