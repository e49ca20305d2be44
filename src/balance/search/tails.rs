//! Tail tables of the exact discrete search (docs/balancing.md, "Exact discrete search").
//!
//! The search is a meet in the middle. A configuration of k weights at search positions
//! q₁ < … < q_k is its head (the first h weights, enumerated depth first with the bound
//! of [`super::bounds`]) plus its tail (the last t = k − h ≤ 3 weights). Every tail —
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

use super::bounds::{Item, NR, Pick, Vr, add, dot};

/// One tail as stored: the flat item index ([`Items`]) of each pick, 6 bytes; its
/// residual step, cost and mass are recomputed from the items when it is visited
/// ([`Items::expand`]). Storing the step too (80 bytes a tail) would multiply the
/// tables' memory and build time (docs/performance.md, "Compact tail tables"), while the
/// items (≈ 35 kB on 80 holes) stay in the L1 cache.
#[derive(Debug, Clone, Copy)]
struct Tail {
    /// Flat item index of each pick, in position order; unused picks are `NONE`.
    i: [u16; 3],
}

const NONE: u16 = u16::MAX;

/// The items of every position in one flat array, in position order, so a tail's first
/// position is ≥ q exactly when its first index is ≥ `offset[q]`.
#[derive(Debug)]
struct Items {
    flat: Vec<Item>,
    /// First flat index of each position, and the count at the end.
    offset: Vec<u16>,
    /// Position of each flat index.
    position: Vec<u16>,
}

impl Items {
    /// `None` when the items do not fit 16-bit indices (more than 65 534 options).
    fn new(items: &[Vec<Item>]) -> Option<Self> {
        let mut offset = Vec::with_capacity(items.len() + 1);
        let mut position = Vec::new();
        let mut flat = Vec::new();
        for (q, it) in items.iter().enumerate() {
            offset.push(u16::try_from(flat.len()).ok()?);
            flat.extend(it.iter().cloned());
            position.extend(std::iter::repeat_n(u16::try_from(q).ok()?, it.len()));
        }
        let n = u16::try_from(flat.len()).ok().filter(|&n| n < NONE)?;
        offset.push(n);
        Some(Self { flat, offset, position })
    }

    /// The first flat index of position `q` (the count past the last position).
    fn first_index(&self, q: usize) -> u16 {
        self.offset[q.min(self.offset.len() - 1)]
    }

    /// A tail's picks, and how many there are.
    fn picks(&self, t: &Tail) -> ([Pick; 3], usize) {
        let n = t.i.iter().take_while(|&&i| i != NONE).count();
        let picks = std::array::from_fn(|j| {
            if j < n {
                let q = self.position[t.i[j] as usize];
                Pick {
                    position: q,
                    item: (t.i[j] - self.offset[q as usize]) as u8,
                }
            } else {
                Pick {
                    position: NONE,
                    item: 0,
                }
            }
        });
        (picks, n)
    }

    /// A tail's summed residual step u, cost and mass change (kg), summed from zero in
    /// pick order (the same bits whenever it is recomputed).
    #[inline]
    fn expand(&self, t: &Tail) -> (Vr, f64, f64) {
        let (mut u, mut cost, mut mass) = ([0.0; NR], 0.0, 0.0);
        for &i in t.i.iter().take_while(|&&i| i != NONE) {
            let it = &self.flat[i as usize];
            u = add(&u, &it.v);
            cost += it.cost;
            mass += it.scale;
        }
        (u, cost, mass)
    }

    /// [`Items::expand`] of a tail of exactly `T` picks (the same bits).
    #[inline]
    fn expand_n<const T: usize>(&self, t: &Tail) -> (Vr, f64, f64) {
        let (mut u, mut cost, mut mass) = ([0.0; NR], 0.0, 0.0);
        for j in 0..T {
            let it = &self.flat[t.i[j] as usize];
            u = add(&u, &it.v);
            cost += it.cost;
            mass += it.scale;
        }
        (u, cost, mass)
    }

    /// Component `dim` of a tail's step, the same bits as `expand(t).0[dim]`.
    #[inline]
    fn step(&self, t: &Tail, dim: usize) -> f64 {
        let mut x = 0.0;
        for &i in t.i.iter().take_while(|&&i| i != NONE) {
            x += self.flat[i as usize].v[dim];
        }
        x
    }
}

/// `x` rounded down to an f32.
fn f32_below(x: f64) -> f32 {
    let f = x as f32;
    if f as f64 > x { f.next_down() } else { f }
}

/// `x` rounded up to an f32.
fn f32_above(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) < x { f.next_up() } else { f }
}

/// A kd-tree box: bounds of u (rounded outwards to f32, so the box still holds its
/// tails and its bound stays a lower bound), the smallest cost, the tails it holds and
/// its children. The left child is the next node; `right` is 0 for a leaf.
#[derive(Debug, Clone, Copy)]
struct Node {
    lo: [f32; NR],
    hi: [f32; NR],
    min_cost: f64,
    /// Smallest mass change of the box's tails (kg), rounded down.
    min_mass: f32,
    start: u32,
    end: u32,
    right: u32,
    /// Largest first flat index of the box's tails: a query for tails from position q
    /// on skips the box when it is below q's first index.
    first_max: u16,
}

/// What a query reports to: the threshold it must beat, the tails that beat it, and the
/// smallest bound of what it pruned (the search's proof of optimality per count).
pub(super) trait Visit {
    fn threshold(&self) -> f64;
    /// A tail (its picks) whose objective beats the threshold.
    fn hit(&mut self, picks: &[Pick], objective: f64);
    fn pruned(&mut self, bound: f64);
}

/// Tails as a kd-tree.
#[derive(Debug)]
struct Tree {
    /// Picks per tail.
    t: usize,
    items: Items,
    tails: Vec<Tail>,
    nodes: Vec<Node>,
}

// NOTE: 16 tails per leaf: a leaf costs 16 distance evaluations, about what
// descending one more level costs; leaves of median splits hold 8.5 to 16 tails.
const LEAF: usize = 16;

impl Tree {
    fn new(t: usize, items: Items, mut tails: Vec<Tail>, nr: usize) -> Self {
        let mut sizes = std::collections::HashMap::new();
        let count = node_count(tails.len(), &mut sizes);
        let mut nodes = vec![EMPTY; count];
        if !tails.is_empty() {
            let everywhere = ([f64::NEG_INFINITY; NR], [f64::INFINITY; NR]);
            build(&items, &mut tails, &mut nodes, 0, 0, 0, nr, &sizes, everywhere);
        }
        Self { t, items, tails, nodes }
    }

    /// Reports every tail with b + ½‖a + u‖² + c below the visitor's threshold and mass
    /// within `room_kg`.
    fn query(&self, from: usize, a: &Vr, b: f64, room_kg: f64, v: &mut impl Visit) {
        if self.nodes.is_empty() {
            return;
        }
        let p: Vr = std::array::from_fn(|i| -a[i]);
        let root = box_bound(&self.nodes[0], &p) + b;
        let q = Query {
            from: self.items.first_index(from),
            a,
            b,
            room_kg,
            p: &p,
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
        let (b, p) = (q.b, q.p);
        if n.right == 0 {
            let tails = &self.tails[n.start as usize..n.end as usize];
            match self.t {
                1 => self.scan::<1>(tails, q, v),
                2 => self.scan::<2>(tails, q, v),
                _ => self.scan::<3>(tails, q, v),
            }
            return;
        }
        let (l, r) = (i + 1, n.right as usize);
        let (bl, br) = (box_bound(&self.nodes[l], p) + b, box_bound(&self.nodes[r], p) + b);
        // Nearer box first: its hits lower the threshold for the other.
        if bl <= br {
            self.visit(l, bl, q, v);
            self.visit(r, br, q, v);
        } else {
            self.visit(r, br, q, v);
            self.visit(l, bl, q, v);
        }
    }

    /// A leaf's tails of `T` picks: each that starts at or after the query's first
    /// index and fits its mass room is a hit when it beats the threshold.
    #[inline]
    fn scan<const T: usize>(&self, tails: &[Tail], q: &Query, v: &mut impl Visit) {
        for t in tails.iter().filter(|t| t.i[0] >= q.from) {
            let (u, cost, mass) = self.items.expand_n::<T>(t);
            // The mass rounded down as the box's: a tail is never skipped that fits (the
            // leaves check the budget exactly).
            if mass > q.room_kg && f32_below(mass) as f64 > q.room_kg {
                continue;
            }
            let w = add(q.a, &u);
            let f = q.b + 0.5 * dot(&w, &w) + cost;
            if f < v.threshold() {
                let (picks, len) = self.items.picks(t);
                v.hit(&picks[..len], f);
            } else {
                v.pruned(f);
            }
        }
    }
}

/// One query: tails from the first flat index `from` on, completing a head of scaled
/// residual `a` (p = −a) and cost `b`.
struct Query<'q> {
    from: u16,
    a: &'q Vr,
    b: f64,
    room_kg: f64,
    p: &'q Vr,
}

/// ½ dist²(p, box) + the box's smallest cost: a lower bound of ½‖u − p‖² + c over it.
/// Over all `NR` dimensions: beyond the residual dimension the box, p and u are 0, so
/// those terms add exact zeros (a fixed length the compiler unrolls).
#[inline]
fn box_bound(n: &Node, p: &Vr) -> f64 {
    let mut d2 = 0.0;
    for ((&lo, &hi), &p) in n.lo.iter().zip(&n.hi).zip(p) {
        // NOTE: comparisons, not f64::max: the inputs are finite, and max's NaN rules
        // cost as much as the arithmetic here.
        let (below, above) = (lo as f64 - p, p - hi as f64);
        let e = if below > above { below } else { above };
        let e = if e > 0.0 { e } else { 0.0 };
        d2 += e * e;
    }
    0.5 * d2 + n.min_cost
}

// NOTE: the top 3 levels split on the first position (8 blocks of positions), the rest
// on the widest residual dimension: a query for tails from a position on then skips
// whole blocks, and one tree serves every head.
const POSITION_LEVELS: usize = 3;

/// A node before it is built.
const EMPTY: Node = Node {
    lo: [0.0; NR],
    hi: [0.0; NR],
    min_cost: 0.0,
    min_mass: 0.0,
    start: 0,
    end: 0,
    right: 0,
    first_max: 0,
};

/// Number of nodes of the tree over `n` tails (median splits down to `LEAF`), with the
/// count of every subtree size met on the way in `sizes`.
fn node_count(n: usize, sizes: &mut std::collections::HashMap<usize, usize>) -> usize {
    if let Some(&c) = sizes.get(&n) {
        return c;
    }
    let c = if n == 0 {
        0
    } else if n <= LEAF {
        1
    } else {
        1 + node_count(n / 2, sizes) + node_count(n - n / 2, sizes)
    };
    sizes.insert(n, c);
    c
}

/// The box of `tails` (bounds of u in f64, smallest cost and mass, largest first
/// index), and the node that stores it.
fn bounding_node(items: &Items, tails: &[Tail], offset: usize, nr: usize) -> ([f64; NR], [f64; NR], Node) {
    let mut lo = [0.0; NR];
    let mut hi = [0.0; NR];
    lo[..nr].fill(f64::INFINITY);
    hi[..nr].fill(f64::NEG_INFINITY);
    let (mut min_cost, mut min_mass, mut first_max) = (f64::INFINITY, f64::INFINITY, 0u16);
    for t in tails {
        let (u, cost, mass) = items.expand(t);
        for i in 0..nr {
            lo[i] = lo[i].min(u[i]);
            hi[i] = hi[i].max(u[i]);
        }
        min_cost = min_cost.min(cost);
        min_mass = min_mass.min(mass);
        first_max = first_max.max(t.i[0]);
    }
    let node = Node {
        lo: std::array::from_fn(|i| f32_below(lo[i])),
        hi: std::array::from_fn(|i| f32_above(hi[i])),
        min_cost,
        min_mass: f32_below(min_mass),
        start: offset as u32,
        end: (offset + tails.len()) as u32,
        right: 0,
        first_max,
    };
    (lo, hi, node)
}

/// Bounds of the residual step of a set of tails, in f64 (a box, or a kd-tree cell).
type Cell = ([f64; NR], [f64; NR]);

/// Splits `tails` at its median: by first index at the top levels, then along the
/// widest dimension of `cell`; returns the split index and the two halves' cells.
fn split(items: &Items, tails: &mut [Tail], cell: &Cell, level: usize, nr: usize) -> (usize, Cell, Cell) {
    let mid = tails.len() / 2;
    if level < POSITION_LEVELS {
        tails.select_nth_unstable_by_key(mid, |t| t.i[0]);
        return (mid, *cell, *cell);
    }
    let (lo, hi) = cell;
    let dim = (0..nr)
        .max_by(|&x, &y| (hi[x] - lo[x]).total_cmp(&(hi[y] - lo[y])))
        .unwrap_or(0);
    tails.select_nth_unstable_by(mid, |x, y| items.step(x, dim).total_cmp(&items.step(y, dim)));
    let m = items.step(&tails[mid], dim);
    let (mut left, mut right) = (*cell, *cell);
    left.1[dim] = m;
    right.0[dim] = m;
    (mid, left, right)
}

/// The smallest box holding two nodes' boxes, over the tails of both.
fn union(l: &Node, r: &Node, right: u32) -> Node {
    Node {
        lo: std::array::from_fn(|i| l.lo[i].min(r.lo[i])),
        hi: std::array::from_fn(|i| l.hi[i].max(r.hi[i])),
        min_cost: l.min_cost.min(r.min_cost),
        min_mass: l.min_mass.min(r.min_mass),
        start: l.start,
        end: r.end,
        right,
        first_max: l.first_max.max(r.first_max),
    }
}

// NOTE: subtrees of more than 2¹⁶ tails are built on two threads (rayon::join).
const PARALLEL_BUILD: usize = 1 << 16;

/// Builds the subtree over `tails` (at `offset` in the tree's tail array) at `level`
/// into `nodes`, its root first at index `base` of the tree's node array; `sizes` gives
/// the node count of every subtree size ([`node_count`]). Below the position levels a
/// node splits the widest dimension of its cell — its parent's cell cut at the parent's
/// median, computed exactly once where the position levels end — and its stored box is
/// the union of its children's: the boxes are the tight ones (f32 rounding is monotone)
/// for one pass over the tails per leaf instead of one per level.
#[allow(clippy::too_many_arguments)]
fn build(
    items: &Items,
    tails: &mut [Tail],
    nodes: &mut [Node],
    offset: usize,
    base: usize,
    level: usize,
    nr: usize,
    sizes: &std::collections::HashMap<usize, usize>,
    cell: Cell,
) {
    if tails.len() <= LEAF {
        nodes[0] = bounding_node(items, tails, offset, nr).2;
        return;
    }
    let cell = if level == POSITION_LEVELS {
        let (lo, hi, _) = bounding_node(items, tails, offset, nr);
        (lo, hi)
    } else {
        cell
    };
    let (mid, left_cell, right_cell) = split(items, tails, &cell, level, nr);
    let (left, right) = tails.split_at_mut(mid);
    let n_left = sizes[&left.len()];
    let (head, rest) = nodes.split_at_mut(1);
    let (nl, nr_nodes) = rest.split_at_mut(n_left);
    {
        let mut go_left = || build(items, left, nl, offset, base + 1, level + 1, nr, sizes, left_cell);
        let mut go_right = || {
            build(
                items,
                right,
                nr_nodes,
                offset + mid,
                base + 1 + n_left,
                level + 1,
                nr,
                sizes,
                right_cell,
            )
        };
        if mid > PARALLEL_BUILD {
            rayon::join(go_left, go_right);
        } else {
            go_left();
            go_right();
        }
    }
    head[0] = union(&nl[0], &nr_nodes[0], (base + 1 + n_left) as u32);
}

/// Every admissible tail of exactly `t` weights, as one kd-tree.
#[derive(Debug)]
pub(super) struct Tables {
    pub t: usize,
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

    /// Memory of a table of `tails` tails (bytes): the tails and the nodes of their tree
    /// (one per 4.25 to 8 tails, by where the count falls between powers of two).
    pub fn bytes(tails: f64) -> f64 {
        let n = tails.min(u32::MAX as f64) as usize;
        let nodes = node_count(n, &mut std::collections::HashMap::new());
        (n * std::mem::size_of::<Tail>() + nodes * std::mem::size_of::<Node>()) as f64
    }

    /// Tabulates the tails of `t` ≤ 3 weights that pass `admissible` (stock, budget);
    /// `None` when the items do not fit the 16-bit indices of [`Tail`].
    pub fn new(items: &[Vec<Item>], t: usize, nr: usize, admissible: impl Fn(&[Pick]) -> bool + Sync) -> Option<Self> {
        assert!((1..=3).contains(&t), "tails of 1 to 3 weights");
        use rayon::prelude::*;
        let flat = Items::new(items)?;
        let blocks: Vec<Vec<Tail>> = (0..items.len())
            .into_par_iter()
            .map(|first| {
                let (mut out, mut picks) = (Vec::new(), Vec::with_capacity(t));
                collect(items, &flat, t, first, &mut picks, &mut out, &admissible);
                out
            })
            .collect();
        // One allocation of the exact size, each block freed once copied: the tails are
        // in memory about once, not twice as a vector grown by doubling would hold them.
        let mut tails = Vec::with_capacity(blocks.iter().map(Vec::len).sum());
        for b in blocks {
            tails.extend_from_slice(&b);
        }
        Some(Self {
            t,
            tree: Tree::new(t, flat, tails, nr),
        })
    }

    /// Reports every tail whose first position is ≥ `from`, whose mass change fits in
    /// `room_kg` and whose objective with a head of scaled residual `a` and cost `b` is
    /// below the visitor's threshold.
    pub fn query(&self, from: usize, a: &Vr, b: f64, room_kg: f64, v: &mut impl Visit) {
        self.tree.query(from, a, b, room_kg, v);
    }
}

/// Appends every tail of `t` picks starting with position `first` to `out`.
fn collect(
    items: &[Vec<Item>],
    flat: &Items,
    t: usize,
    first: usize,
    picks: &mut Vec<Pick>,
    out: &mut Vec<Tail>,
    admissible: &(impl Fn(&[Pick]) -> bool + Sync),
) {
    let positions: Vec<usize> = match picks.last() {
        None => vec![first],
        Some(p) => (p.position as usize + 1..items.len()).collect(),
    };
    for q in positions {
        for o in 0..items[q].len() {
            picks.push(Pick::new(q, o));
            if picks.len() == t {
                if admissible(picks) {
                    let mut tail = Tail { i: [NONE; 3] };
                    for (j, &Pick { position: q, item: o }) in picks.iter().enumerate() {
                        tail.i[j] = flat.offset[q as usize] + o as u16;
                    }
                    out.push(tail);
                }
            } else {
                collect(items, flat, t, first, picks, out, admissible);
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
        hits: Vec<(Vec<Pick>, f64)>,
    }
    impl Visit for All {
        fn threshold(&self) -> f64 {
            self.thr
        }
        fn hit(&mut self, picks: &[Pick], f: f64) {
            self.hits.push((picks.to_vec(), f));
        }
        fn pruned(&mut self, _: f64) {}
    }

    /// `positions` positions of 1–3 items with random 6-dimensional steps, costs and masses.
    fn random_items(positions: usize, seed: u64) -> Vec<Vec<Item>> {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        (0..positions)
            .map(|_| {
                (0..rng.random_range(1..4))
                    .map(|_| Item {
                        v: std::array::from_fn(|i| if i < 6 { rng.random_range(-1.0..1.0) } else { 0.0 }),
                        cost: rng.random_range(0.0..0.1),
                        scale: rng.random_range(0.001..0.01),
                    })
                    .collect()
            })
            .collect()
    }

    /// Every box holds its tails (steps, smallest cost and mass, largest first index) and
    /// every inner box is the union of its children's, with the tails split between them:
    /// 20 positions of 1–3 items make 10 296 three-weight tails in 2047 nodes (10 levels,
    /// 7 of them below the position levels).
    #[test]
    fn every_box_holds_its_tails_and_is_the_union_of_its_children() {
        let items = random_items(20, 7);
        let tree = Tables::new(&items, 3, 6, |_| true).expect("16-bit indices").tree;
        assert_eq!((tree.tails.len(), tree.nodes.len()), (10296, 2047));
        for (i, n) in tree.nodes.iter().enumerate() {
            if n.right == 0 {
                for t in &tree.tails[n.start as usize..n.end as usize] {
                    let (u, cost, mass) = tree.items.expand(t);
                    assert!(
                        (0..NR).all(|d| n.lo[d] as f64 <= u[d] && u[d] <= n.hi[d] as f64),
                        "node {i}"
                    );
                    assert!(n.min_cost <= cost && n.min_mass as f64 <= mass && t.i[0] <= n.first_max);
                }
                continue;
            }
            let (l, r) = (&tree.nodes[i + 1], &tree.nodes[n.right as usize]);
            assert_eq!((n.start, l.end, n.end), (l.start, r.start, r.end), "node {i}");
            for d in 0..NR {
                assert_eq!(n.lo[d], l.lo[d].min(r.lo[d]), "node {i}");
                assert_eq!(n.hi[d], l.hi[d].max(r.hi[d]), "node {i}");
            }
            assert_eq!(n.min_cost, l.min_cost.min(r.min_cost));
            assert_eq!(n.first_max, l.first_max.max(r.first_max));
        }
    }

    /// The memory of a table: 6 bytes a tail and 88 a node, the node count of the tree
    /// that is built (80 holes: 17 746 560 tails, 4 035 839 nodes, 462 MB).
    #[test]
    fn table_bytes_count_the_tree_that_is_built() {
        assert_eq!((std::mem::size_of::<Tail>(), std::mem::size_of::<Node>()), (6, 88));
        let items = vec![
            vec![
                Item {
                    v: [0.0; NR],
                    cost: 0.0,
                    scale: 0.0
                };
                3
            ];
            30
        ];
        let tree = Tables::new(&items, 3, 6, |_| true).expect("16-bit indices").tree;
        assert_eq!(
            Tables::bytes(tree.tails.len() as f64),
            (6 * tree.tails.len() + 88 * tree.nodes.len()) as f64
        );
        let n = 17_746_560;
        assert_eq!(node_count(n, &mut Default::default()), 4_035_839);
        assert!((Tables::bytes(n as f64) / 1e6 - 461.63).abs() < 0.01);
    }

    /// A query returns exactly the tails below the threshold, found by enumeration.
    #[test]
    fn query_returns_exactly_the_tails_below_the_threshold() {
        let items = random_items(9, 3);
        for t in 1..=3 {
            let tables = Tables::new(&items, t, 6, |_| true).expect("16-bit indices");
            assert_eq!(tables.tree.tails.len() as f64, Tables::size(&items, t));
            let a: Vr = [0.3, -0.2, 0.5, 0.0, 0.1, -0.4, 0.0];
            let mass = |p: &[Pick]| -> f64 {
                p.iter()
                    .map(|&Pick { position: q, item: o }| items[q as usize][o as usize].scale)
                    .sum()
            };
            for from in [0, 2, 5] {
                for room in [f64::INFINITY, 0.012, 0.004] {
                    let mut v = All { thr: 1.2, hits: vec![] };
                    tables.query(from, &a, 0.05, room, &mut v);
                    let mut want = 0;
                    let items = &tables.tree.items;
                    for tl in tables
                        .tree
                        .tails
                        .iter()
                        .filter(|tl| items.picks(tl).0[0].position as usize >= from)
                    {
                        let (u, cost, _) = items.expand(tl);
                        let (picks, n) = items.picks(tl);
                        let w = add(&a, &u);
                        if 0.05 + 0.5 * dot(&w, &w) + cost < 1.2 && mass(&picks[..n]) <= room {
                            want += 1;
                        }
                    }
                    assert_eq!(v.hits.len(), want, "t {t} from {from} room {room}");
                    assert!(
                        v.hits
                            .iter()
                            .all(|(p, f)| *f < 1.2 && p[0].position as usize >= from && mass(p) <= room)
                    );
                }
            }
        }
    }
}
