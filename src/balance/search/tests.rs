//! Tests of the exact discrete search.

use super::super::fixtures::{base, brute_force, example, small_hw};
use super::bounds::{Dual, NR, Pick, Steps, Vr, add, bound, dot};
use super::local::{MAX_EVALUATED, applied, single_changes};
use super::pool::{MAX_BANDED, Pool};
use super::space::{Fixing, Leaf, Limits, Node, Space, positions, ruled_out_positions, too_large};
use super::*;
use std::sync::Arc;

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
/// into its parent, must not be counted again at the parent's next look, or the search
/// stops well short of its limit), and a little more than the limit is searched before
/// every thread has seen it.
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
fn items_objective(p: &Problem, opts: &[Vec<HoleOption>], sp: &Space, c: &[Pick]) -> f64 {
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
    for start in [
        Vec::new(),
        inc,
        [(0, 0), (1, 1), (2, 2), (3, 0)].map(|(q, o)| Pick::new(q, o)).to_vec(),
    ] {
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
                    .filter(|&q| x[q] != c.iter().find(|e| e.position as usize == q).map(|e| e.item))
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
            fixed: vec![Pick::new(0, 0); fixed],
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

/// The K best of the exact search against enumeration of every choice, on random layouts
/// of 3–8 holes: 1–3 parts of random masses and stocks, weight counts, budgets and K
/// (24 cases from a fixed seed, so every run checks the same layouts).
#[test]
fn a_random_small_layout_has_the_brute_force_k_best() {
    use proptest::prelude::*;
    use proptest::test_runner::{Config, TestRng, TestRunner};
    let config = Config {
        cases: 24,
        failure_persistence: None,
        ..Config::default()
    };
    let rng = TestRng::deterministic_rng(config.rng_algorithm);
    let layout = (
        3usize..=8,
        proptest::collection::vec((0.001f64..0.009, 1usize..=3), 1..=3),
        1usize..=6,
        0.004f64..0.06,
        1usize..=5,
    );
    TestRunner::new_with_rng(config, rng)
        .run(&layout, |(n, parts, max_w, budget, k)| {
            let mut hw = small_hw(n, &parts);
            hw.targets.max_weights = max_w;
            hw.targets.max_added_mass_kg = budget;
            let p = plain(&hw, base());
            let cont = p.continuous().unwrap();
            let bf = brute_force(&p, k);
            let Ok((cands, stats)) = p.discrete_within(&cont, k, 1_000_000, 60.0) else {
                prop_assert!(bf.is_empty(), "no candidate, brute force {:?}", bf);
                return Ok(());
            };
            prop_assert!(stats.complete && stats.proven_gap == 0.0, "{stats:?}");
            let got: Vec<f64> = cands.iter().map(|c| c.objective).collect();
            prop_assert_eq!(got.len(), bf.len());
            for (a, b) in got.iter().zip(&bf) {
                prop_assert!((a - b).abs() < 1e-9, "search {:?} vs brute force {:?}", got, bf);
            }
            Ok(())
        })
        .unwrap();
}
