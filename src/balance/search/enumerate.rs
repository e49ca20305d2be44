//! The branch-and-bound of the exact search (module docs of [`super`]): the counts'
//! roots, the heads depth first (the children of each count's root in parallel), the
//! tail queries that complete them, and what a run found and left open.

use super::super::problem::{HoleOption, Problem};
use super::bounds::{Dual, Pick, add, bound, dot, qp_z};
use super::local::MAX_EVALUATED;
use super::pool::Pool;
use super::space::{Leaf, Limits, Narrowed, Node, Run, Space, completion_bounds, ruled_out_positions};
use super::tails::{Tables, Visit};
use std::collections::BinaryHeap;
use std::time::Instant;

/// Mutable state of one branch-and-bound run.
#[derive(Clone)]
pub(super) struct State {
    pub(super) pool: Pool,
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
pub(super) struct Budget {
    /// Head nodes and tail queries of this thread.
    pub(super) nodes: usize,
    queries: usize,
    pub(super) max_nodes: usize,
    pub(super) deadline: Instant,
    /// Head nodes of every thread, added at each look ([`Budget::tick`]).
    pub(super) shared: std::sync::Arc<std::sync::atomic::AtomicUsize>,
    /// This thread's nodes already added to `shared`.
    counted: usize,
    /// The node count at which this thread next looks at `shared` and the clock.
    pub(super) next_look: usize,
    /// The limit was met (sticky, so every level of the search stops).
    stopped: bool,
    /// Search the root's children in parallel ([`Limits::parallel`]).
    parallel: bool,
    /// The next head node expanded is on the leftmost path: its children are searched
    /// like the root's ([`Problem::parallel_heads`]).
    leftmost: bool,
    /// Levels of the leftmost path still to be cut to their first child (the lead).
    pub(super) lead_levels: usize,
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

/// NOTE: the shared count and the clock are read every 64 nodes of a thread: a read
/// costs a small fraction of a node, so 64 nodes make it negligible, and a thread
/// passes the node limit by at most 64 nodes.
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
    head: &'s [Pick],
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
    fn hit(&mut self, picks: &[Pick], objective: f64) {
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
    fn offer(&self, opts: &[Vec<HoleOption>], sp: &Space, st: &mut State, k: usize, fixed: &[Pick], lin: f64) {
        if lin >= st.pool.threshold() {
            st.cut(k, lin);
            return;
        }
        let best = st.pool.leaves.first().map_or(f64::INFINITY, |l| l.lin);
        // An invalid configuration (over the weight count or the budget with the
        // installed weights, or below an inertia ratio) is not improved: with installed
        // weights most heads are, and improving each would take most of the search's
        // time (docs/performance.md, "The budget in the bound").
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
                fixed.push(Pick::new(q, o));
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
            fixed.extend(b.vertex.iter().map(|&(q, o)| Pick::new(q, o)));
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
        // could not prune on what it finds. Deeper than 3 weights saves no further
        // nodes (docs/performance.md, "The leftmost path first").
        let mut first_open = None;
        if live.first().is_some_and(|k| k.fixed.len() <= LEFTMOST_DEPTH) {
            let first = live.remove(0);
            lim.leftmost = true;
            first_open = self.head_child(opts, sp, st, tails, first, lim);
            lim.leftmost = false;
        }
        let fork = st.fork();
        // NOTE: the threads take the children in order, each the next one left
        // (`par_bridge`), so the largest subtrees (the first positions) start first: the
        // first child holds a large share of a count's nodes, and rayon's halving split
        // would leave one thread idle behind it. What each branch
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
                head.push(Pick::new(q, o));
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
    pub(super) fn search_count(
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
    // NOTE: half: such tables are cheap to build and give the count tighter boxes;
    // above it the full tables serve the count (valid, looser) and the memory stays near
    // one table (docs/performance.md, "Positions a node rules out").
    fn own_tables(&self, opts: &[Vec<HoleOption>], sp: &Space, c: &Space, tails: &Tables) -> Option<Tables> {
        if Tables::size(&c.items.items, tails.t) > 0.5 * Tables::size(&sp.items.items, tails.t) {
            return None;
        }
        let admissible = |picks: &[Pick]| !self.node_violates(opts, c, picks);
        Tables::new(&c.items.items, tails.t, c.nr, admissible).filter(|tb| tb.t == tails.t)
    }

    /// Best-first branch-and-bound over the counts `ks`, from the leaves in `pool`.
    pub(super) fn branch_and_bound(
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
        // NOTE: no beam dive before the exact search: the seeds and the depth-first
        // order already find the optimum early, so a dive costs far more time than the
        // head nodes it saves.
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

/// Weights fixed along the leftmost path ([`Problem::parallel_heads`], [`Problem::lead`]).
pub(super) const LEFTMOST_DEPTH: usize = 3;
