//! The lower bound of the exact discrete search (docs/balancing.md, "Exact discrete
//! search"): the count-constrained convex-hull relaxation, solved in the residual space.
//!
//! A node of the search has fixed some weights (scaled residual `a`, cost `base`) and
//! must place exactly `left` more, one per hole, among the free holes. Each option j of a
//! free hole moves the scaled residual by v_j and costs c_j = λ·Δm_j. With y the 0/1
//! choice vector and Y the set of valid choices (exactly `left` holes, one option each),
//!
//! ```text
//! f(y) = ½‖a + V y‖² + cᵀy + base
//!      ≥ φ(z) = zᵀa − ½‖z‖² + min_{y∈Y} (Vᵀz + c)ᵀ y + base        for every z ∈ ℝⁿʳ
//! ```
//!
//! because ½‖w‖² ≥ zᵀw − ½‖z‖². The inner minimum is exact and cheap: the best option
//! of each free hole, then the `left` smallest of those. So *any* z gives a valid bound
//! (the search uses the parent's z for a child's first bound), and max_z φ(z) equals the
//! minimum of f over the convex hull of Y, the relaxation that keeps the per-weight cost.
//! It is maximised by Frank–Wolfe with away steps on the primal in the (nr + 1)-dimensional
//! space of (a + V y, cᵀy): its duality gap is exactly the bound's slack.
//!
//! Stock, the added-mass budget, the weight count of a trim and the inertia ratios are
//! left out of the bound (it stays valid, only weaker) and enforced exactly at the leaves.

/// Largest residual dimension: CoM x, y, z, Pxy, Pxz, Pyz, Ixx − Iyy.
pub(super) const NR: usize = 7;

/// A residual-space vector (scaled, unused trailing entries 0).
pub(super) type Vr = [f64; NR];

pub(super) fn dot(a: &Vr, b: &Vr) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

pub(super) fn add(a: &Vr, b: &Vr) -> Vr {
    std::array::from_fn(|i| a[i] + b[i])
}

/// One option of a free hole: its residual step (scaled) v = scale · dir of its hole,
/// and its cost.
#[derive(Debug, Clone)]
pub(super) struct Item {
    pub v: Vr,
    pub cost: f64,
    /// The mass change (kg): v = scale · the hole's direction.
    pub scale: f64,
}

/// The options of every search position. In the linearised model every option of a
/// hole moves the residual along the same direction (the hole's Jacobian column) by its
/// mass change, so z · v costs one dot product per hole, not per option.
#[derive(Debug, Clone)]
pub(super) struct Steps {
    pub items: Vec<Vec<Item>>,
    /// Residual step per kg of each position (scaled, per kg).
    pub dir: Vec<Vr>,
    /// Lower envelope of each position's lines x ↦ scale·x + cost ([`envelope`]).
    envelope: Vec<Vec<(f64, u8)>>,
}

impl Steps {
    /// Positions with direction `dir[q]` and options (mass change kg, cost).
    pub fn new(dir: Vec<Vr>, options: &[Vec<(f64, f64)>]) -> Self {
        let items = dir
            .iter()
            .zip(options)
            .map(|(d, opts)| {
                opts.iter()
                    .map(|&(scale, cost)| Item {
                        v: std::array::from_fn(|i| scale * d[i]),
                        cost,
                        scale,
                    })
                    .collect()
            })
            .collect::<Vec<Vec<Item>>>();
        let envelope = items.iter().map(|opts| envelope(opts)).collect();
        Self { items, dir, envelope }
    }

    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// min over the options of position q of z · v + c, with its option.
    ///
    /// z · v_o + c_o = scale_o · (z · dir) + c_o is a line in x = z · dir, so the best
    /// option is read off the position's lower envelope: O(1) per position instead of
    /// one evaluation per option (with costs ∝ mass, the envelope has two lines).
    pub fn best(&self, q: usize, z: &Vr) -> Option<(f64, usize)> {
        let zg = dot(z, &self.dir[q]);
        let env = &self.envelope[q];
        let o = env.iter().rev().find(|e| zg >= e.0).or(env.first())?.1 as usize;
        let it = &self.items[q][o];
        Some((it.scale * zg + it.cost, o))
    }
}

/// Lower envelope of the lines x ↦ scale_o·x + cost_o: (x from which option o is the
/// minimiser, o), ascending in x, the first from −∞. Between two consecutive crossings
/// of any two lines the order of the lines is fixed, so the minimiser at one point of
/// each such interval (the first option on exact ties, as a scan would give) holds on
/// the whole interval.
fn envelope(items: &[Item]) -> Vec<(f64, u8)> {
    let argmin = |x: f64| {
        items
            .iter()
            .enumerate()
            .map(|(o, it)| (it.scale * x + it.cost, o))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|m| m.1 as u8)
    };
    let mut xs: Vec<f64> = Vec::new();
    for (i, p) in items.iter().enumerate() {
        for r in &items[i + 1..] {
            let x = (r.cost - p.cost) / (p.scale - r.scale);
            if x.is_finite() {
                xs.push(x);
            }
        }
    }
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    // NOTE: sample points one unit (or |x|) beyond the outermost crossings and at the
    // midpoints between crossings: any point strictly inside an interval will do.
    let beyond = |x: f64| x.abs().max(1.0);
    let first = xs.first().map_or(0.0, |&x| x - beyond(x));
    let Some(o0) = argmin(first) else { return Vec::new() };
    let mut env = vec![(f64::NEG_INFINITY, o0)];
    for (i, &x) in xs.iter().enumerate() {
        let probe = xs.get(i + 1).map_or(x + beyond(x), |&y| 0.5 * (x + y));
        if let Some(o) = argmin(probe)
            && env.last().is_some_and(|e| e.1 != o)
        {
            env.push((x, o));
        }
    }
    env
}

/// A vertex of the relaxation: Σ v and Σ c of one valid choice.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Vertex {
    u: Vr,
    g: f64,
}

/// Linear minimisation oracle: the choice of exactly `left` holes among positions
/// `next..` (one option each) minimising Σ (v·z + c). Returns (Σ v, Σ c); `None` when
/// fewer than `left` holes are free.
fn lmo(steps: &Steps, next: usize, left: usize, z: &Vr, scratch: &mut Vec<(f64, usize, usize)>) -> Option<Vertex> {
    scratch.clear();
    for q in next..steps.len() {
        if let Some((m, o)) = steps.best(q, z) {
            scratch.push((m, q, o));
        }
    }
    if scratch.len() < left {
        return None;
    }
    if left == 0 {
        return Some(Vertex { u: [0.0; NR], g: 0.0 });
    }
    scratch.select_nth_unstable_by(left - 1, |a, b| a.0.total_cmp(&b.0));
    let mut u = [0.0; NR];
    let mut g = 0.0;
    for &(_, q, o) in &scratch[..left] {
        let it = &steps.items[q][o];
        u = add(&u, &it.v);
        g += it.cost;
    }
    Some(Vertex { u, g })
}

/// The best lower bound found and the z that gives it, and the best vertex met on the
/// way: a complete choice (position, option) with its objective, a free incumbent.
pub(super) struct Bound {
    pub value: f64,
    pub z: Vr,
    pub vertex: Vec<(usize, usize)>,
    pub vertex_objective: f64,
}

/// Maximises φ over z by at most `max_iter` away-step Frank–Wolfe iterations, starting
/// from `z0`; stops early once the bound reaches `stop_at` (the node is pruned anyway).
/// `None`: no valid completion.
#[allow(clippy::too_many_arguments)]
pub(super) fn bound(
    steps: &Steps,
    a: &Vr,
    base: f64,
    next: usize,
    left: usize,
    z0: &Vr,
    stop_at: f64,
    max_iter: usize,
) -> Option<Bound> {
    let mut scratch = Vec::new();
    let s0 = lmo(steps, next, left, z0, &mut scratch)?;
    let objective = |s: &Vertex| {
        let w = add(a, &s.u);
        0.5 * dot(&w, &w) + s.g + base
    };
    let pick = |scratch: &[(f64, usize, usize)]| scratch[..left].iter().map(|x| (x.1, x.2)).collect::<Vec<_>>();
    let mut best = Bound {
        value: dot(z0, a) - 0.5 * dot(z0, z0) + dot(z0, &s0.u) + s0.g + base,
        z: *z0,
        vertex: pick(&scratch),
        vertex_objective: objective(&s0),
    };
    // Active set: vertices with their convex weights; primal point P = Σ α (u, g).
    let mut active: Vec<(Vertex, f64)> = vec![(s0, 1.0)];
    let (mut u, mut g) = (s0.u, s0.g);
    for _ in 0..max_iter {
        if best.value >= stop_at {
            break;
        }
        let w = add(a, &u);
        let s = lmo(steps, next, left, &w, &mut scratch)?;
        let primal = 0.5 * dot(&w, &w) + g + base;
        let phi = dot(&w, a) - 0.5 * dot(&w, &w) + dot(&w, &s.u) + s.g + base;
        if phi > best.value {
            best.value = phi;
            best.z = w;
        }
        let fs = objective(&s);
        if fs < best.vertex_objective {
            best.vertex_objective = fs;
            best.vertex = pick(&scratch);
        }
        // NOTE: 1e-10 absolute + 1e-9 relative duality gap: far below the 1e-6 relative
        // optimality the search proves; tighter only costs iterations.
        if primal - best.value <= 1e-10 + 1e-9 * primal.abs() {
            break;
        }
        // Frank–Wolfe direction towards s, away direction from the worst active vertex.
        let slope = |du: &Vr, dg: f64| dot(&w, du) + dg;
        let dfw: Vr = std::array::from_fn(|i| s.u[i] - u[i]);
        let gfw = -slope(&dfw, s.g - g);
        let (ia, va) = active
            .iter()
            .enumerate()
            .max_by(|x, y| (dot(&w, &x.1.0.u) + x.1.0.g).total_cmp(&(dot(&w, &y.1.0.u) + y.1.0.g)))
            .map(|(i, v)| (i, v.0))
            .unwrap_or((0, s0));
        let daw: Vr = std::array::from_fn(|i| u[i] - va.u[i]);
        let gaw = -slope(&daw, g - va.g);
        let alpha_a = active.get(ia).map_or(0.0, |x| x.1);
        let fw = gfw >= gaw || active.len() == 1 || alpha_a >= 1.0;
        let (du, dg, tmax) = if fw {
            (dfw, s.g - g, 1.0)
        } else {
            (daw, g - va.g, alpha_a / (1.0 - alpha_a))
        };
        let curv = dot(&du, &du);
        let sl = slope(&du, dg);
        let t = if curv > 0.0 {
            (-sl / curv).clamp(0.0, tmax)
        } else if sl < 0.0 {
            tmax
        } else {
            0.0
        };
        if t <= 0.0 {
            break;
        }
        u = std::array::from_fn(|i| u[i] + t * du[i]);
        g += t * dg;
        if fw {
            for x in active.iter_mut() {
                x.1 *= 1.0 - t;
            }
            match active.iter_mut().find(|x| x.0 == s) {
                Some(x) => x.1 += t,
                None => active.push((s, t)),
            }
        } else {
            for x in active.iter_mut() {
                x.1 *= 1.0 + t;
            }
            active[ia].1 -= t;
        }
        // NOTE: weights below 1e-12 are dropped (a vertex left by a full away step).
        active.retain(|x| x.1 > 1e-12);
    }
    Some(best)
}

/// The relaxation's optimal z = a + V y* from clarabel: variables (w, y) with w the scaled
/// residual, so the Hessian is the identity on w and the QP stays sparse and well scaled
/// (residuals O(1–100), y ∈ [0, 1]). `None` when the solver fails: the caller keeps its
/// Frank–Wolfe bound, which is valid for any z.
pub(super) fn qp_z(steps: &Steps, a: &Vr, nr: usize, next: usize, left: usize) -> Option<Vr> {
    use super::qp::{Qp, solve};
    use nalgebra::{DMatrix, DVector};
    let cols: Vec<(usize, usize)> = (next..steps.len())
        .flat_map(|q| (0..steps.items[q].len()).map(move |o| (q, o)))
        .collect();
    let m = cols.len();
    let n = nr + m;
    let mut hessian = DMatrix::zeros(n, n);
    for i in 0..nr {
        hessian[(i, i)] = 1.0;
    }
    let gradient = DVector::from_fn(n, |i, _| {
        if i < nr {
            0.0
        } else {
            steps.items[cols[i - nr].0][cols[i - nr].1].cost
        }
    });
    let mut eq = Vec::new();
    // Equality block 1: w − V y = a (the residual of the relaxed choice).
    for (r, a_r) in a.iter().enumerate().take(nr) {
        let row = DVector::from_fn(n, |i, _| {
            if i < nr {
                if i == r { 1.0 } else { 0.0 }
            } else {
                -steps.items[cols[i - nr].0][cols[i - nr].1].v[r]
            }
        });
        eq.push((row, *a_r));
    }
    // Equality block 2: Σ y = left (exactly `left` more weights).
    eq.push((DVector::from_fn(n, |i, _| if i < nr { 0.0 } else { 1.0 }), left as f64));
    let mut ineq = Vec::new();
    // Inequality block 1: y ≥ 0.
    for j in 0..m {
        let mut row = DVector::zeros(n);
        row[nr + j] = -1.0;
        ineq.push((row, 0.0));
    }
    // Inequality block 2: at most one option per hole, Σ_o y_(q,o) ≤ 1 (so y ≤ 1 too).
    for q in next..steps.len() {
        let row = DVector::from_fn(n, |i, _| if i >= nr && cols[i - nr].0 == q { 1.0 } else { 0.0 });
        ineq.push((row, 1.0));
    }
    let sol = solve(&Qp {
        hessian,
        gradient,
        ineq,
        eq,
    })
    .ok()?;
    Some(std::array::from_fn(|i| if i < nr { sol.x[i] } else { 0.0 }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The envelope lookup gives the minimum of a scan over the options, for any
        /// masses and costs (proportional or not).
        #[test]
        fn best_matches_a_scan(
            opts in proptest::collection::vec((-0.02f64..0.02, -1.0f64..1.0), 1..7),
            x in -100.0f64..100.0,
        ) {
            let steps = Steps::new(vec![[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]], std::slice::from_ref(&opts));
            let z = [x, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
            let (got, o) = steps.best(0, &z).unwrap();
            let scan = opts.iter().map(|(s, c)| s * x + c).fold(f64::INFINITY, f64::min);
            prop_assert!((got - scan).abs() <= 1e-12 * (1.0 + scan.abs()), "{got} vs {scan}");
            prop_assert!((opts[o].0 * x + opts[o].1 - got).abs() <= 1e-15 * (1.0 + got.abs()));
        }
    }

    /// Brute force over every valid choice: the bound never exceeds the true minimum,
    /// and for one weight from two holes on a line it is the convex-hull value.
    #[test]
    fn bound_is_below_every_choice_and_tight_on_a_hull() {
        // Each hole moves the residual along its own direction by its options' masses.
        let d = |x: f64, y: f64| -> Vr { [x, y, 0.0, 0.0, 0.0, 0.0, 0.0] };
        let items = Steps::new(
            vec![d(1.0, 0.0), d(-1.0, 1.0), d(0.0, -2.0), d(-0.5, -0.5)],
            &[
                vec![(1.0, 0.1), (2.0, 0.2)],
                vec![(1.0, 0.1)],
                vec![(1.0, 0.3), (0.5, 0.05)],
                vec![(1.0, 0.0)],
            ],
        );
        let a: Vr = [-1.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0];
        for left in 1..=3 {
            // True minimum by enumeration of exactly `left` holes.
            let mut best = f64::INFINITY;
            for mask in 0u32..16 {
                if mask.count_ones() as usize != left {
                    continue;
                }
                let holes: Vec<usize> = (0..4).filter(|h| mask & (1 << h) != 0).collect();
                let mut stack = vec![(0usize, a, 0.0)];
                while let Some((d, r, c)) = stack.pop() {
                    if d == holes.len() {
                        best = best.min(0.5 * dot(&r, &r) + c);
                        continue;
                    }
                    for o in &items.items[holes[d]] {
                        stack.push((d + 1, add(&r, &o.v), c + o.cost));
                    }
                }
            }
            let b = bound(&items, &a, 0.0, 0, left, &[0.0; NR], f64::INFINITY, 500).unwrap();
            let zq = qp_z(&items, &a, 2, 0, left).unwrap();
            let bq = bound(&items, &a, 0.0, 0, left, &zq, f64::INFINITY, 0).unwrap();
            assert!(
                bq.value <= best + 1e-12 && bq.value >= b.value - 1e-6,
                "left {left}: {} vs {}",
                bq.value,
                b.value
            );
            assert!(
                b.value <= best + 1e-12,
                "left {left}: bound {} > optimum {best}",
                b.value
            );
        }
        // One weight, holes 0 (option 0) and 1: hull of (1,0,c .1) and (−1,1,c .1) from
        // a = (0,0): minimise ½‖(1−2t, t)‖² + 0.1 → t = 0.4, value ½(0.04+0.16)+0.1 = 0.2.
        let items2 = Steps::new(vec![d(1.0, 0.0), d(-1.0, 1.0)], &[vec![(1.0, 0.1)], vec![(1.0, 0.1)]]);
        let b = bound(&items2, &[0.0; NR], 0.0, 0, 1, &[0.0; NR], f64::INFINITY, 500).unwrap();
        assert!((b.value - 0.2).abs() < 1e-8, "{}", b.value);
        assert!(bound(&items2, &[0.0; NR], 0.0, 0, 3, &[0.0; NR], f64::INFINITY, 500).is_none());
    }
}
