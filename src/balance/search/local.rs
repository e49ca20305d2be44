//! The local search on the linearised objective: improvement by changes of one and two
//! positions, the escape from its local optimum, and the best changes of two and three
//! positions that seed the pool and the escape.

use super::super::problem::{HoleOption, Problem};
use super::bounds::{NR, Pick, Vr, add, dot};
use super::space::{Leaf, Space};
use std::time::Instant;

/// The local search's state: the assignment, its linearised residual and cost, the
/// parts it uses and its added mass.
pub(super) struct Local {
    pub(super) x: Assign,
    pub(super) a: Vr,
    pub(super) cost: f64,
    used: Vec<usize>,
    mass: f64,
}

/// A configuration in search positions: the item of each position, if any.
type Assign = Vec<Option<u8>>;

/// Changes of a local-search move: (position, item afterwards).
type Moves = Vec<(usize, Option<u8>)>;

impl Problem<'_> {
    /// The local search's state at the items `start`.
    pub(super) fn local_start(&self, opts: &[Vec<HoleOption>], sp: &Space, start: &[Pick]) -> Local {
        let mut st = Local {
            x: vec![None; sp.items.len()],
            a: sp.rc,
            cost: 0.0,
            used: vec![0; self.hw.parts.len()],
            mass: 0.0,
        };
        for &Pick { position: q, item: o } in start {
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
    /// evaluated moves (and [`MAX_EVALUATED`]). Returns the local optimum as picks, its
    /// linearised objective and how many moves it evaluated.
    pub(super) fn improve(
        &self,
        opts: &[Vec<HoleOption>],
        sp: &Space,
        start: &[Pick],
        deadline: Instant,
        keep_count: bool,
        max_evaluated: usize,
    ) -> (Vec<Pick>, f64, usize) {
        let max_evaluated = max_evaluated.min(MAX_EVALUATED);
        let npos = sp.items.len();
        let nb = Neighbourhood {
            opts,
            sp,
            problem: self,
        };
        let mut st = self.local_start(opts, sp, start);
        let f = |a: &Vr, c: f64| 0.5 * dot(a, a) + c;
        let budget = self.hw.targets.max_added_mass_kg * (1.0 + 1e-12);
        let mut evaluated = 0usize;
        for _ in 0..200 {
            if Instant::now() >= deadline || evaluated >= max_evaluated {
                break;
            }
            let (x, a, cost, used, mass) = (&st.x, &st.a, st.cost, &st.used, st.mass);
            let cur = f(a, cost);
            let mut best: Option<(f64, Moves)> = None;
            // The moves are copied only when they improve on the best so far: most of the
            // ~40 000 pairs per pass are worse, and allocating each cost more than its test.
            let mut consider = |val: f64, dm: f64, moves: &[(usize, Option<u8>)]| {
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
                    && nb.stock_ok(used, moves, x)
                {
                    best = Some((val, moves.to_vec()));
                }
            };
            for q in 0..npos {
                if evaluated >= max_evaluated || Instant::now() >= deadline {
                    break;
                }
                for to in nb.changes(x, q) {
                    let (a2, c2, dm) = nb.step(x, a, cost, q, to);
                    evaluated += 1;
                    consider(f(&a2, c2), dm, &[(q, to)]);
                    // Change a second, later position too (moving a weight, trading one
                    // for two): every pair, O(nr) each (~40 000 pairs for 40 holes).
                    for q2 in q + 1..npos {
                        for to2 in nb.changes(x, q2) {
                            let (a3, c3, dm2) = nb.step(x, &a2, c2, q2, to2);
                            evaluated += 1;
                            consider(f(&a3, c3), dm + dm2, &[(q, to), (q2, to2)]);
                        }
                    }
                }
            }
            let Some((_, moves)) = best else { break };
            for (q, to) in moves {
                nb.make(&mut st, q, to);
            }
        }
        (applied(&st.x, &[]), f(&st.a, st.cost), evaluated)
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
    pub(super) fn escape(&self, opts: &[Vec<HoleOption>], sp: &Space, start: &[Pick], deadline: Instant) -> Vec<Leaf> {
        let mut left = ESCAPE_MOVES;
        let mut met: Vec<Leaf> = Vec::new();
        // A local search from `from` within the moves left, and where it ended when that
        // is valid (exactly evaluated), recorded once in `met`.
        let run = |from: &[Pick], left: &mut usize, met: &mut Vec<Leaf>| {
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
            let mut best: Option<(Vec<Pick>, f64)> = None;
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
            let improves = |b: &(Vec<Pick>, f64)| b.1 < cur.1 - 1e-12;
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
    pub(super) fn three_changes(
        &self,
        opts: &[Vec<HoleOption>],
        sp: &Space,
        cur: &[Pick],
        lin: f64,
    ) -> Option<Vec<Pick>> {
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
    pub(super) fn two_changes(&self, opts: &[Vec<HoleOption>], sp: &Space, cur: &[Pick], keep: usize) -> Vec<Leaf> {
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
pub(super) fn single_changes(sp: &Space, x: &Assign) -> Vec<Change> {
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

/// The moves of the local search over one space: what changing one position does to the
/// linearised residual, the cost, the mass and the parts used.
struct Neighbourhood<'a> {
    opts: &'a [Vec<HoleOption>],
    sp: &'a Space,
    problem: &'a Problem<'a>,
}

impl Neighbourhood<'_> {
    /// The option of item `o` at position `q`.
    fn opt(&self, q: usize, o: u8) -> &HoleOption {
        &self.opts[self.sp.holes[q]][self.sp.opt_of[q][o as usize]]
    }

    /// What position `q` can change to: empty or any of its items, other than `x[q]`.
    fn changes(&self, x: &Assign, q: usize) -> impl Iterator<Item = Option<u8>> + use<> {
        let now = x[q];
        std::iter::once(None)
            .chain((0..self.sp.items.items[q].len()).map(|o| Some(o as u8)))
            .filter(move |t| *t != now)
    }

    /// Position `q` from `x[q]` to `to`: the residual, cost and mass change afterwards.
    #[inline]
    fn step(&self, x: &Assign, a: &Vr, cost: f64, q: usize, to: Option<u8>) -> (Vr, f64, f64) {
        let (mut a2, mut c2, mut dm) = (*a, cost, 0.0);
        if let Some(o) = x[q] {
            let it = &self.sp.items.items[q][o as usize];
            a2 = std::array::from_fn(|i| a2[i] - it.v[i]);
            c2 -= it.cost + self.sp.mu;
            dm -= self.opt(q, o).delta_kg;
        }
        if let Some(o) = to {
            let it = &self.sp.items.items[q][o as usize];
            a2 = add(&a2, &it.v);
            c2 += it.cost + self.sp.mu;
            dm += self.opt(q, o).delta_kg;
        }
        (a2, c2, dm)
    }

    /// Whether the parts used stay within stock after `moves`.
    fn stock_ok(&self, used: &[usize], moves: &[(usize, Option<u8>)], x: &Assign) -> bool {
        let mut u = used.to_vec();
        for &(q, to) in moves {
            if let Some(p) = x[q].and_then(|o| self.opt(q, o).part) {
                u[p] -= 1;
            }
            if let Some(p) = to.and_then(|o| self.opt(q, o).part) {
                u[p] += 1;
            }
        }
        u.iter().zip(&self.problem.hw.parts).all(|(n, p)| *n <= p.stock)
    }

    /// Makes the change of position `q` to `to` in `st`.
    fn make(&self, st: &mut Local, q: usize, to: Option<u8>) {
        let (a2, c2, dm) = self.step(&st.x, &st.a, st.cost, q, to);
        if let Some(p) = st.x[q].and_then(|o| self.opt(q, o).part) {
            st.used[p] -= 1;
        }
        if let Some(p) = to.and_then(|o| self.opt(q, o).part) {
            st.used[p] += 1;
        }
        (st.a, st.cost, st.mass) = (a2, c2, st.mass + dm);
        st.x[q] = to;
    }
}

/// `x` with `changes` made, as picks.
pub(super) fn applied(x: &Assign, changes: &[&Change]) -> Vec<Pick> {
    let mut y = x.clone();
    for c in changes {
        y[c.0] = c.1;
    }
    y.iter()
        .enumerate()
        .filter_map(|(q, o)| {
            o.map(|o| Pick {
                position: q as u16,
                item: o,
            })
        })
        .collect()
}

/// NOTE: at most 200 improving moves per local search (each lowers the objective), and
/// at most 2·10⁶ moves evaluated in all, counted move by move (a pass over the example's
/// 40 holes and 6 parts is about 28 000 moves, so some 70 passes, more than it ever
/// takes; one over 60 parts per hole about 2.8 million, so the budget ends the first
/// pass): a budget in moves, not only in time, so that what a search finds does not
/// depend on the machine's speed, and a large layout does not spend the search's time
/// limit here. The best move met when a limit ends a pass is made.
pub(super) const MAX_EVALUATED: usize = 2_000_000;

/// NOTE: [`Problem::escape`]'s budget, 2·10⁷ evaluated moves in all, and at most 8
/// points: in moves, so that it does not depend on the machine's speed. The shipped
/// cases' escapes end within it, and a layout that spends the whole budget still keeps
/// the escape a small part of the search's time (docs/performance.md, "Cheaper bounds
/// and a better start").
const ESCAPE_MOVES: usize = 20_000_000;
const ESCAPE_ROUNDS: usize = 8;

/// NOTE: at most 3·10⁷ triples, n³/6 for n single changes (the example's 40 holes have
/// 240 changes, 2.3·10⁶ triples; 80
/// holes about 1.8·10⁷; 160 holes about 1.5·10⁸, which skip the three-change step), of
/// which the best 64 are checked exactly in order: a triple that breaks stock, the
/// budget, the weight count or a ratio is passed over.
const MAX_TRIPLES: f64 = 3e7;
const TRIPLES_KEPT: usize = 64;
