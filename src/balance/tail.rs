//! Tail tables of the exact discrete search (docs/balancing.md, "Exact discrete search").
//!
//! The search is a meet in the middle. A configuration of k weights at search positions
//! q₁ < … < q_k is its head (the first h weights, enumerated depth first with the bound
//! of [`super::relax`]) plus its tail (the last t = k − h ≤ 3 weights). Every tail —
//! every combination of t options at t distinct positions — is tabulated once in a
//! kd-tree, split first by the tail's first position (a head takes only tails after its
//! last position) and then by its residual step u (scaled), that keeps the smallest tail
//! cost of every box. For a head with scaled residual a and cost b, every tail in a box
//! satisfies
//!
//! ```text
//! b + ½‖a + u‖² + c_u  ≥  b + ½ dist²(−a, box) + min_box c
//! ```
//!
//! so a query prunes whole boxes on the objective's own bound and visits only tails that
//! can beat the threshold. Each box also keeps its lightest tail's mass, so a query skips
//! the boxes and tails that would break the budget left to the head. Unlike the
//! convex-hull bound, this one is exact: it sees that a sum of a few discrete weights
//! cannot land just anywhere in the residual space, which is the gap between the
//! relaxation and the discrete optimum (docs/balancing.md).

use super::relax::{Item, NR, Vr, add, dot};

/// One tail: its summed residual step, cost and mass change, and its (position, item)
/// picks.
#[derive(Debug, Clone, Copy)]
pub(super) struct Tail {
    pub u: Vr,
    pub cost: f64,
    /// Mass change (kg), rounded down to f32 so a tail is never skipped that fits: the
    /// leaves check the budget exactly. (f32 keeps the tail at 80 bytes.)
    mass_lo: f32,
    /// Unused picks are (`NONE`, 0).
    picks: [(u16, u8); 3],
}

const NONE: u16 = u16::MAX;

impl Tail {
    /// The (position, item) picks of this tail.
    pub fn picks(&self) -> &[(u16, u8)] {
        let n = self.picks.iter().take_while(|p| p.0 != NONE).count();
        &self.picks[..n]
    }
}

/// `x` rounded down to an f32.
fn f32_below(x: f64) -> f32 {
    let f = x as f32;
    if f as f64 > x { f.next_down() } else { f }
}

/// A kd-tree box: bounds of u, the smallest cost, the tails it holds and its children.
#[derive(Debug, Clone)]
struct Node {
    lo: Vr,
    hi: Vr,
    min_cost: f64,
    /// Smallest (rounded-down) mass change of the box's tails (kg).
    min_mass: f32,
    start: u32,
    end: u32,
    kids: Option<(u32, u32)>,
    /// Largest first position of the box's tails: a query for tails from position
    /// `from` on skips the box when it is smaller.
    first_max: u16,
}

/// What a query reports to: the threshold it must beat, the tails that beat it, and the
/// smallest bound of what it pruned (the search's proof of optimality per count).
pub(super) trait Visit {
    fn threshold(&self) -> f64;
    fn hit(&mut self, tail: &Tail, objective: f64);
    fn pruned(&mut self, bound: f64);
}

/// Tails as a kd-tree.
#[derive(Debug)]
struct Tree {
    tails: Vec<Tail>,
    nodes: Vec<Node>,
}

// NOTE: 16 tails per leaf: a leaf costs 16 distance evaluations (~50 ns), about what
// descending one more level costs, and keeps the node array at 1/8 of the tails.
const LEAF: usize = 16;

impl Tree {
    fn new(mut tails: Vec<Tail>, nr: usize) -> Self {
        let nodes = if tails.is_empty() {
            Vec::new()
        } else {
            build(&mut tails, 0, 0, nr)
        };
        Self { tails, nodes }
    }

    /// Reports every tail with b + ½‖a + u‖² + c below the visitor's threshold and mass
    /// within `room_kg`.
    fn query(&self, from: usize, a: &Vr, b: f64, room_kg: f64, nr: usize, v: &mut impl Visit) {
        if self.nodes.is_empty() {
            return;
        }
        let p: Vr = std::array::from_fn(|i| -a[i]);
        let root = box_bound(&self.nodes[0], &p, nr) + b;
        let q = Query {
            from: from as u16,
            a,
            b,
            room_kg,
            p: &p,
            nr,
        };
        self.visit(0, root, &q, v);
    }

    fn visit(&self, i: usize, lb: f64, q: &Query, v: &mut impl Visit) {
        let n = &self.nodes[i];
        // No tail of the box fits the budget: nothing to prune, there is nothing there.
        if n.first_max < q.from || n.min_mass as f64 > q.room_kg {
            return;
        }
        if lb >= v.threshold() {
            v.pruned(lb);
            return;
        }
        let (a, b, p, nr) = (q.a, q.b, q.p, q.nr);
        match n.kids {
            None => {
                for t in self.tails[n.start as usize..n.end as usize]
                    .iter()
                    .filter(|t| t.picks[0].0 >= q.from && t.mass_lo as f64 <= q.room_kg)
                {
                    let w = add(a, &t.u);
                    let f = b + 0.5 * dot(&w, &w) + t.cost;
                    if f < v.threshold() {
                        v.hit(t, f);
                    } else {
                        v.pruned(f);
                    }
                }
            }
            Some((l, r)) => {
                let (l, r) = (l as usize, r as usize);
                let (bl, br) = (
                    box_bound(&self.nodes[l], p, nr) + b,
                    box_bound(&self.nodes[r], p, nr) + b,
                );
                // Nearer box first: its hits lower the threshold for the other.
                if bl <= br {
                    self.visit(l, bl, q, v);
                    self.visit(r, br, q, v);
                } else {
                    self.visit(r, br, q, v);
                    self.visit(l, bl, q, v);
                }
            }
        }
    }
}

/// One query: tails from position `from` on, completing a head of scaled residual `a`
/// (p = −a) and cost `b`.
struct Query<'q> {
    from: u16,
    a: &'q Vr,
    b: f64,
    room_kg: f64,
    p: &'q Vr,
    nr: usize,
}

/// ½ dist²(p, box) + the box's smallest cost: a lower bound of ½‖u − p‖² + c over it.
fn box_bound(n: &Node, p: &Vr, nr: usize) -> f64 {
    let d2: f64 = (0..nr)
        .map(|i| {
            let e = (n.lo[i] - p[i]).max(p[i] - n.hi[i]).max(0.0);
            e * e
        })
        .sum();
    0.5 * d2 + n.min_cost
}

// NOTE: the top 3 levels split on the first position (8 blocks of positions), the rest
// on the widest residual dimension: a query for tails from a position on then skips
// whole blocks, and one tree serves every head.
const POSITION_LEVELS: usize = 3;

/// The box of `tails`: bounds of u, smallest cost, largest first position.
fn bounding_node(tails: &[Tail], offset: usize, nr: usize) -> Node {
    // One pass over the tails (they are ~80 bytes each and the top boxes hold millions).
    let mut lo = [0.0; NR];
    let mut hi = [0.0; NR];
    lo[..nr].fill(f64::INFINITY);
    hi[..nr].fill(f64::NEG_INFINITY);
    let (mut min_cost, mut min_mass, mut first_max) = (f64::INFINITY, f32::INFINITY, 0u16);
    for t in tails {
        for i in 0..nr {
            lo[i] = lo[i].min(t.u[i]);
            hi[i] = hi[i].max(t.u[i]);
        }
        min_cost = min_cost.min(t.cost);
        min_mass = min_mass.min(t.mass_lo);
        first_max = first_max.max(t.picks[0].0);
    }
    Node {
        lo,
        hi,
        min_cost,
        min_mass,
        start: offset as u32,
        end: (offset + tails.len()) as u32,
        kids: None,
        first_max,
    }
}

/// Splits `tails` at its median: by first position at the top levels, then along the
/// widest residual dimension of the box `n`. Returns the split index.
fn split(tails: &mut [Tail], n: &Node, level: usize, nr: usize) -> usize {
    let mid = tails.len() / 2;
    if level < POSITION_LEVELS {
        tails.select_nth_unstable_by_key(mid, |t| t.picks[0].0);
    } else {
        let dim = (0..nr)
            .max_by(|&x, &y| (n.hi[x] - n.lo[x]).total_cmp(&(n.hi[y] - n.lo[y])))
            .unwrap_or(0);
        tails.select_nth_unstable_by(mid, |x, y| x.u[dim].total_cmp(&y.u[dim]));
    }
    mid
}

// NOTE: subtrees of more than 2¹⁶ tails are built on two threads (rayon::join): the
// example's 2.1 million three-weight tails take ~1 s on one core.
const PARALLEL_BUILD: usize = 1 << 16;

/// Builds the subtree over `tails` (at `offset` in the tree's array) at `level`, as its
/// own node array with the root first.
fn build(tails: &mut [Tail], offset: usize, level: usize, nr: usize) -> Vec<Node> {
    let root = bounding_node(tails, offset, nr);
    if tails.len() <= LEAF {
        return vec![root];
    }
    let mid = split(tails, &root, level, nr);
    let (left, right) = tails.split_at_mut(mid);
    let (l, r) = if left.len() > PARALLEL_BUILD {
        rayon::join(
            || build(left, offset, level + 1, nr),
            || build(right, offset + mid, level + 1, nr),
        )
    } else {
        (
            build(left, offset, level + 1, nr),
            build(right, offset + mid, level + 1, nr),
        )
    };
    let mut nodes = Vec::with_capacity(1 + l.len() + r.len());
    nodes.push(Node {
        kids: Some((1, 1 + l.len() as u32)),
        ..root
    });
    let nl = l.len() as u32;
    append(&mut nodes, l, 1);
    append(&mut nodes, r, 1 + nl);
    nodes
}

/// Appends a subtree's nodes, their child indices shifted to where the subtree lands.
fn append(nodes: &mut Vec<Node>, part: Vec<Node>, shift: u32) {
    nodes.extend(part.into_iter().map(|n| Node {
        kids: n.kids.map(|(a, b)| (a + shift, b + shift)),
        ..n
    }));
}

/// Every admissible tail of exactly `t` weights, as one kd-tree.
#[derive(Debug)]
pub(super) struct Tables {
    pub t: usize,
    nr: usize,
    tree: Tree,
}

impl Tables {
    /// Number of tails of `t` weights over `items` (before the admissibility filter).
    pub fn size(items: &[Vec<Item>], t: usize) -> f64 {
        // Elementary symmetric polynomial of the option counts, e_t(n₁, …, n_P).
        let mut e = [1.0, 0.0, 0.0, 0.0];
        for it in items {
            let n = it.len() as f64;
            for j in (1..=t.min(3)).rev() {
                e[j] += e[j - 1] * n;
            }
        }
        e[t.min(3)]
    }

    /// Tabulates the tails of `t` ≤ 3 weights that pass `admissible` (stock, budget).
    pub fn new(items: &[Vec<Item>], t: usize, nr: usize, admissible: impl Fn(&[(u16, u8)]) -> bool + Sync) -> Self {
        assert!((1..=3).contains(&t), "tails of 1 to 3 weights");
        use rayon::prelude::*;
        let tails: Vec<Tail> = (0..items.len())
            .into_par_iter()
            .flat_map_iter(|first| {
                let (mut out, mut picks) = (Vec::new(), Vec::with_capacity(t));
                collect(items, t, first, &mut picks, &mut out, &admissible);
                out
            })
            .collect();
        Self {
            t,
            nr,
            tree: Tree::new(tails, nr),
        }
    }

    /// Reports every tail whose first position is ≥ `from`, whose mass change fits in
    /// `room_kg` and whose objective with a head of scaled residual `a` and cost `b` is
    /// below the visitor's threshold.
    pub fn query(&self, from: usize, a: &Vr, b: f64, room_kg: f64, v: &mut impl Visit) {
        self.tree.query(from, a, b, room_kg, self.nr, v);
    }
}

/// Appends every tail of `t` picks starting with position `first` to `out`.
fn collect(
    items: &[Vec<Item>],
    t: usize,
    first: usize,
    picks: &mut Vec<(u16, u8)>,
    out: &mut Vec<Tail>,
    admissible: &(impl Fn(&[(u16, u8)]) -> bool + Sync),
) {
    let positions: Vec<usize> = match picks.last() {
        None => vec![first],
        Some(&(q, _)) => (q as usize + 1..items.len()).collect(),
    };
    for q in positions {
        for o in 0..items[q].len() {
            picks.push((q as u16, o as u8));
            if picks.len() == t {
                if admissible(picks) {
                    let mut tail = Tail {
                        u: [0.0; NR],
                        cost: 0.0,
                        mass_lo: 0.0,
                        picks: [(NONE, 0); 3],
                    };
                    let mut mass = 0.0;
                    for (j, &(q, o)) in picks.iter().enumerate() {
                        let it = &items[q as usize][o as usize];
                        tail.u = add(&tail.u, &it.v);
                        tail.cost += it.cost;
                        mass += it.scale;
                        tail.picks[j] = (q, o);
                    }
                    tail.mass_lo = f32_below(mass);
                    out.push(tail);
                }
            } else {
                collect(items, t, first, picks, out, admissible);
            }
            picks.pop();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct All {
        thr: f64,
        hits: Vec<(Vec<(u16, u8)>, f64)>,
    }
    impl Visit for All {
        fn threshold(&self) -> f64 {
            self.thr
        }
        fn hit(&mut self, t: &Tail, f: f64) {
            self.hits.push((t.picks().to_vec(), f));
        }
        fn pruned(&mut self, _: f64) {}
    }

    /// A query returns exactly the tails below the threshold, found by enumeration.
    #[test]
    fn query_returns_exactly_the_tails_below_the_threshold() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let items: Vec<Vec<Item>> = (0..9)
            .map(|_| {
                (0..rng.random_range(1..4))
                    .map(|_| Item {
                        v: std::array::from_fn(|i| if i < 6 { rng.random_range(-1.0..1.0) } else { 0.0 }),
                        cost: rng.random_range(0.0..0.1),
                        scale: rng.random_range(0.001..0.01),
                    })
                    .collect()
            })
            .collect();
        for t in 1..=3 {
            let tables = Tables::new(&items, t, 6, |_| true);
            assert_eq!(tables.tree.tails.len() as f64, Tables::size(&items, t));
            let a: Vr = [0.3, -0.2, 0.5, 0.0, 0.1, -0.4, 0.0];
            let mass = |p: &[(u16, u8)]| -> f64 { p.iter().map(|&(q, o)| items[q as usize][o as usize].scale).sum() };
            for from in [0, 2, 5] {
                for room in [f64::INFINITY, 0.012, 0.004] {
                    let mut v = All { thr: 1.2, hits: vec![] };
                    tables.query(from, &a, 0.05, room, &mut v);
                    let mut want = 0;
                    for tl in tables.tree.tails.iter().filter(|tl| tl.picks[0].0 as usize >= from) {
                        let w = add(&a, &tl.u);
                        if 0.05 + 0.5 * dot(&w, &w) + tl.cost < 1.2 && mass(tl.picks()) <= room {
                            want += 1;
                        }
                    }
                    assert_eq!(v.hits.len(), want, "t {t} from {from} room {room}");
                    assert!(
                        v.hits
                            .iter()
                            .all(|(p, f)| *f < 1.2 && p[0].0 as usize >= from && mass(p) <= room)
                    );
                }
            }
        }
    }
}
