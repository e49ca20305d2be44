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
//! The added-mass budget enters by its Lagrange multiplier ν ≥ 0. With m_j the mass
//! change of option j and R the mass the node may still add (the budget less what is
//! installed or fixed), every valid completion has mᵀy ≤ R, so
//!
//! ```text
//! f(y) ≥ f(y) + ν (mᵀy − R) ≥ φ(z, ν) = zᵀa − ½‖z‖² + min_{y∈Y} (Vᵀz + c + ν m)ᵀ y − ν R + base
//! ```
//!
//! i.e. the inner minimum with every option's line x ↦ m·x + c read at x = z·dir + ν, and
//! −νR added. Any (z, ν ≥ 0) gives a valid bound; maximising over ν too gives the hull
//! relaxation *with* the budget, the one that matters when a heavy imbalance needs more
//! mass than the budget allows (without it the bound reaches a small residual with far too
//! much mass). Stock, the weight count of a trim and the inertia ratios are left out of
//! the bound (it stays valid, only weaker) and enforced exactly at the leaves.

use std::sync::Arc;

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

/// One change of a search node: item `item` (an index into the position's options,
/// [`Steps`]) at search position `position`. Four bytes: nodes hold a few of them and
/// the tail tables report them per hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(super) struct Pick {
    pub position: u16,
    pub item: u8,
}

impl Pick {
    /// The pick of item `item` at `position`; the search indexes at most 2¹⁶ positions
    /// and 2⁸ options a hole (`space::too_large` refuses larger layouts).
    pub fn new(position: usize, item: usize) -> Self {
        debug_assert!(position <= u16::MAX as usize && item <= u8::MAX as usize);
        Self {
            position: position as u16,
            item: item as u8,
        }
    }
}

/// The options of every search position. In the linearised model every option of a
/// hole moves the residual along the same direction (the hole's Jacobian column) by its
/// mass change, so z · v costs one dot product per hole, not per option.
#[derive(Debug, Clone)]
pub(super) struct Steps {
    // NOTE: the options, directions and segments are shared (`Arc`): reduced-cost fixing
    // copies a node's `Steps` with positions ruled out ([`Steps::without`]), which then
    // copies only the spans.
    pub items: Arc<Vec<Vec<Item>>>,
    /// Residual step per kg of each position (scaled, per kg).
    pub dir: Arc<Vec<Vr>>,
    /// Lower envelope of each position's lines x ↦ scale·x + cost ([`envelope`]), all
    /// positions' segments in one array: the lookup runs for every position of every
    /// bound evaluation, and one contiguous array with the line in the segment avoids two
    /// pointer chases per position.
    segments: Arc<Vec<Segment>>,
    /// Position q's segments: `segments[span[q].0 .. span[q].1]` (empty once ruled out).
    span: Vec<(u32, u32)>,
}

/// One piece of a position's lower envelope: from x = `from` on (until the next piece)
/// option `o`'s line scale·x + cost is the minimum.
#[derive(Debug, Clone, Copy)]
struct Segment {
    from: f64,
    scale: f64,
    cost: f64,
    o: u8,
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
        let mut segments = Vec::new();
        let mut span = Vec::with_capacity(items.len());
        for opts in &items {
            let start = segments.len() as u32;
            segments.extend(envelope(opts).into_iter().map(|(from, o)| Segment {
                from,
                scale: opts[o as usize].scale,
                cost: opts[o as usize].cost,
                o,
            }));
            span.push((start, segments.len() as u32));
        }
        Self {
            items: Arc::new(items),
            dir: Arc::new(dir),
            segments: Arc::new(segments),
            span,
        }
    }

    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// Position q may still take an option (not ruled out by [`Steps::without`]).
    pub fn live(&self, q: usize) -> bool {
        let (a, b) = self.span[q];
        a < b
    }

    /// The same positions with those not in `keep` ruled out: their options stay (a
    /// configuration found elsewhere may hold them) but the bound and the children skip
    /// them.
    pub fn without(&self, keep: &[bool]) -> Steps {
        let mut out = self.clone();
        for (span, &k) in out.span.iter_mut().zip(keep) {
            if !k {
                span.1 = span.0;
            }
        }
        out
    }

    /// min over the options of position q of z · v + c + ν·m, with its option.
    ///
    /// z · v_o + c_o + ν m_o = scale_o · (z · dir + ν) + c_o is a line in x = z · dir + ν,
    /// so the best option is read off the position's lower envelope: O(1) per position
    /// instead of one evaluation per option (with costs ∝ mass, the envelope has two
    /// lines).
    pub fn best(&self, q: usize, z: &Vr, nu: f64) -> Option<(f64, usize)> {
        self.best_at(q, dot(z, &self.dir[q]) + nu)
    }

    /// min over the options of position q of scale · x + cost, with its option.
    pub fn best_at(&self, q: usize, x: f64) -> Option<(f64, usize)> {
        let (a, b) = self.span[q];
        let env = &self.segments[a as usize..b as usize];
        let s = env.iter().rev().find(|e| x >= e.from).or(env.first())?;
        Some((s.scale * x + s.cost, s.o as usize))
    }
}

/// A point of the bound's dual: the residual multiplier z and the budget's ν ≥ 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Dual {
    pub z: Vr,
    pub nu: f64,
}

impl Dual {
    pub const ZERO: Dual = Dual { z: [0.0; NR], nu: 0.0 };

    /// The budget's term −νR of φ (0 for ν = 0, also when no budget is set).
    pub fn budget_term(&self, room_kg: f64) -> f64 {
        if self.nu == 0.0 { 0.0 } else { -self.nu * room_kg }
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

/// A vertex of the relaxation: Σ v, Σ c + ν Σ m (the cost with the budget's
/// multiplier) and Σ m of one valid choice.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Vertex {
    u: Vr,
    g: f64,
    m: f64,
}

/// Linear minimisation oracle: the choice of exactly `left` holes among positions
/// `next..` (one option each) minimising Σ (v·z + c + ν m). `None` when fewer than
/// `left` holes are free.
fn lmo(
    steps: &Steps,
    next: usize,
    left: usize,
    z: &Vr,
    nu: f64,
    scratch: &mut Vec<(f64, usize, usize)>,
) -> Option<Vertex> {
    let x = (next..steps.len()).map(|q| dot(z, &steps.dir[q]) + nu);
    lmo_at(steps, next, left, x, scratch)
}

/// [`lmo`] with each position's line argument x_q = z · dir_q + ν given, from `next` on;
/// leaves each position's (minimum, position, option) in `scratch`.
fn lmo_at(
    steps: &Steps,
    next: usize,
    left: usize,
    x: impl Iterator<Item = f64>,
    scratch: &mut Vec<(f64, usize, usize)>,
) -> Option<Vertex> {
    scratch.clear();
    for (q, x) in (next..).zip(x) {
        if let Some((m, o)) = steps.best_at(q, x) {
            scratch.push((m, q, o));
        }
    }
    vertex(steps, left, scratch)
}

/// The `left` smallest entries of `scratch` (value, position, option) as a vertex.
fn vertex(steps: &Steps, left: usize, scratch: &mut [(f64, usize, usize)]) -> Option<Vertex> {
    if scratch.len() < left {
        return None;
    }
    if left == 0 {
        return Some(Vertex {
            u: [0.0; NR],
            g: 0.0,
            m: 0.0,
        });
    }
    smallest_first(scratch, left);
    let mut u = [0.0; NR];
    let (mut c, mut m) = (0.0, 0.0);
    for &(_, q, o) in &scratch[..left] {
        let it = &steps.items[q][o];
        u = add(&u, &it.v);
        c += it.cost;
        m += it.scale;
    }
    Some(Vertex { u, g: c, m })
}

/// Moves the `left` smallest entries (by value) of `scratch` to its front, in ascending
/// order; the earlier entry wins a tie. `left` ≤ 12 or so and about 40 entries here: an
/// insertion into a sorted front, which rejects most entries with one comparison, is
/// cheaper than `select_nth_unstable_by` at these sizes, and the selection is a large
/// part of the search's time (docs/performance.md, "Cheaper bounds and a better start").
pub(super) fn smallest_first<T: Copy>(scratch: &mut [(f64, T, T)], left: usize) {
    let n = scratch.len();
    if left == 0 || n == 0 {
        return;
    }
    let left = left.min(n);
    let lt = |a: f64, b: f64| a.total_cmp(&b).is_lt();
    for i in 1..left {
        let e = scratch[i];
        let mut j = i;
        while j > 0 && lt(e.0, scratch[j - 1].0) {
            scratch[j] = scratch[j - 1];
            j -= 1;
        }
        scratch[j] = e;
    }
    for i in left..n {
        let e = scratch[i];
        if !lt(e.0, scratch[left - 1].0) {
            continue;
        }
        // The front's largest makes room: it goes to where e was.
        scratch[i] = scratch[left - 1];
        let mut j = left - 1;
        while j > 0 && lt(e.0, scratch[j - 1].0) {
            scratch[j] = scratch[j - 1];
            j -= 1;
        }
        scratch[j] = e;
    }
}

/// The budget's best multiplier at a fixed z: maximises the concave, piecewise linear
/// h(ν) = min_y (Vᵀz + c + ν m)ᵀ y − ν R over ν ≥ 0 by cutting planes on its slope
/// (the mass of the minimiser − R), from a bracket doubled from `nu0` (1 when `nu0` is
/// not a finite positive number). Returns (ν, h(ν)); `None` when every completion
/// outweighs R (the node has no valid completion).
fn best_nu(steps: &Steps, next: usize, left: usize, z: &Vr, room_kg: f64, nu0: f64) -> Option<(f64, f64)> {
    debug_assert!(room_kg.is_finite() && left > 0);
    let zg: Vec<f64> = (next..steps.len()).map(|q| dot(z, &steps.dir[q])).collect();
    let mut scratch = Vec::with_capacity(zg.len());
    let mut at = |nu: f64| -> Option<(f64, f64)> {
        let v = lmo_at(steps, next, left, zg.iter().map(|x| x + nu), &mut scratch)?;
        let value: f64 = scratch[..left].iter().map(|e| e.0).sum::<f64>() - nu * room_kg;
        Some((value, v.m - room_kg))
    };
    let (h0, slope0) = at(0.0)?;
    if slope0 <= 0.0 {
        return Some((0.0, h0));
    }
    // NOTE: bracket by doubling from the caller's ν (or 1 per kg; x = z·dir is
    // O(10²–10⁴) per kg), at most 64 doublings.
    let (mut lo, mut h_lo, mut s_lo) = (0.0, h0, slope0);
    // A non-finite start would make h(∞) = ∞ − ∞ (callers pass a ν this returned).
    let mut hi = if nu0.is_finite() { nu0.max(1.0) } else { 1.0 };
    let (mut h_hi, mut s_hi);
    let mut doublings = 0;
    loop {
        (h_hi, s_hi) = at(hi)?;
        if s_hi <= 0.0 {
            break;
        }
        doublings += 1;
        if doublings == 64 {
            return None;
        }
        (lo, h_lo, s_lo) = (hi, h_hi, s_hi);
        hi *= 2.0;
    }
    // Cutting planes in one dimension: h is concave and piecewise linear, so it lies
    // below the line through each evaluated point with its slope; the two lines of the
    // bracket meet at ν* with the value `upper`, an upper bound on max h. Evaluating at
    // ν* either attains it (ν* is a maximiser) or gives a new line that narrows the
    // bracket; a piecewise-linear h has finitely many pieces, so this ends at a kink,
    // typically within a few evaluations, far fewer than bisection needs.
    // NOTE: stop once the best value is within 1e-12 absolute + 1e-10 relative of the
    // upper bound (below the Frank–Wolfe gap tolerance), or after 40 cuts.
    let tol = |h: f64| 1e-12 + 1e-10 * h.abs();
    for _ in 0..40 {
        if s_hi == 0.0 {
            return Some((hi, h_hi));
        }
        let nu = ((h_hi - h_lo + s_lo * lo - s_hi * hi) / (s_lo - s_hi)).clamp(lo, hi);
        let upper = h_lo + s_lo * (nu - lo);
        if upper - h_lo.max(h_hi) <= tol(upper) || !(nu > lo && nu < hi) {
            break;
        }
        let (h, s) = at(nu)?;
        if h >= upper - tol(upper) {
            return Some((nu, h));
        }
        if s > 0.0 {
            (lo, h_lo, s_lo) = (nu, h, s);
        } else {
            (hi, h_hi, s_hi) = (nu, h, s);
        }
    }
    Some(if h_hi >= h_lo { (hi, h_hi) } else { (lo, h_lo) })
}

/// The best lower bound found and the dual point that gives it, and the best vertex
/// within the budget met on the way: a complete choice (position, option) with its
/// objective, a free incumbent (∞ when none was met).
pub(super) struct Bound {
    pub value: f64,
    pub dual: Dual,
    pub vertex: Vec<(usize, usize)>,
    pub vertex_objective: f64,
}

/// Maximises φ over ν at the starting z ([`best_nu`]), then over z (ν fixed) by at most
/// `max_iter` away-step Frank–Wolfe iterations ([`away_step`]), then over ν again at the
/// best z; stops early once the bound reaches `stop_at` (the node is pruned anyway). `room_kg`: the mass the
/// completion may add (∞: no budget). `None`: no valid completion.
#[allow(clippy::too_many_arguments)]
pub(super) fn bound(
    steps: &Steps,
    a: &Vr,
    base: f64,
    next: usize,
    left: usize,
    room_kg: f64,
    start: &Dual,
    stop_at: f64,
    max_iter: usize,
) -> Option<Bound> {
    let z0 = &start.z;
    let budgeted = room_kg.is_finite() && left > 0;
    // The multiplier first at the starting z: Frank–Wolfe then works on the budgeted
    // Lagrangian (from ν = 0 it would head for the unbudgeted optimum, where no ν helps).
    let nu = if budgeted {
        best_nu(steps, next, left, z0, room_kg, start.nu)?.0
    } else {
        0.0
    };
    let dual0 = Dual { z: *z0, nu };
    let shift = dual0.budget_term(room_kg);
    let mut scratch = Vec::new();
    let mut s0 = lmo(steps, next, left, z0, nu, &mut scratch)?;
    // The vertex's own objective (without the multiplier), ∞ over the budget.
    let objective = |s: &Vertex| {
        if s.m > room_kg {
            return f64::INFINITY;
        }
        let w = add(a, &s.u);
        0.5 * dot(&w, &w) + s.g + base
    };
    let pick = |scratch: &[(f64, usize, usize)]| scratch[..left].iter().map(|x| (x.1, x.2)).collect::<Vec<_>>();
    // With the multiplier, the vertex's cost is c + ν m.
    let cost = |s: &Vertex| s.g + nu * s.m;
    let vertex_objective = objective(&s0);
    // From here on a vertex's g is its cost with the multiplier (ν is fixed below).
    s0.g = cost(&s0);
    let mut best = Bound {
        value: dot(z0, a) - 0.5 * dot(z0, z0) + dot(z0, &s0.u) + s0.g + base + shift,
        dual: dual0,
        vertex: pick(&scratch),
        vertex_objective,
    };
    // Active set: vertices with their convex weights; primal point P = Σ α (u, g).
    let mut active: Vec<(Vertex, f64)> = vec![(s0, 1.0)];
    let (mut u, mut g) = (s0.u, s0.g);
    for _ in 0..max_iter {
        if best.value >= stop_at {
            break;
        }
        let w = add(a, &u);
        let mut s = lmo(steps, next, left, &w, nu, &mut scratch)?;
        let fs = objective(&s);
        s.g = cost(&s);
        let primal = 0.5 * dot(&w, &w) + g + base + shift;
        let phi = dot(&w, a) - 0.5 * dot(&w, &w) + dot(&w, &s.u) + s.g + base + shift;
        if phi > best.value {
            best.value = phi;
            best.dual.z = w;
        }
        if fs < best.vertex_objective {
            best.vertex_objective = fs;
            best.vertex = pick(&scratch);
        }
        // NOTE: 1e-10 absolute + 1e-9 relative duality gap: far below the 1e-6 relative
        // optimality the search proves; tighter only costs iterations.
        if primal - best.value <= 1e-10 + 1e-9 * primal.abs() {
            break;
        }
        if !away_step(&mut active, &mut u, &mut g, &w, s, s0) {
            break;
        }
    }
    // The budget's multiplier at the best z, when the budget can bind.
    if best.value < stop_at && budgeted {
        let z = best.dual.z;
        let Some((nu2, h)) = best_nu(steps, next, left, &z, room_kg, nu) else {
            // Every completion outweighs the budget: no valid completion.
            return None;
        };
        let value = dot(&z, a) - 0.5 * dot(&z, &z) + h + base;
        if value > best.value {
            best.value = value;
            best.dual.nu = nu2;
        }
    }
    Some(best)
}

/// One away-step Frank–Wolfe update of the primal point (u, g) = Σ α (vertex u, g) at the
/// gradient w: towards the LMO vertex `s` or away from the worst active vertex, with the
/// exact line search of the quadratic. `s0` stands in for an empty active set. `false`
/// when no step is taken (the point is optimal along both directions).
fn away_step(active: &mut Vec<(Vertex, f64)>, u: &mut Vr, g: &mut f64, w: &Vr, s: Vertex, s0: Vertex) -> bool {
    // Frank–Wolfe direction towards s, away direction from the worst active vertex.
    let slope = |du: &Vr, dg: f64| dot(w, du) + dg;
    let dfw: Vr = std::array::from_fn(|i| s.u[i] - u[i]);
    let gfw = -slope(&dfw, s.g - *g);
    let (ia, va) = active
        .iter()
        .enumerate()
        .max_by(|x, y| (dot(w, &x.1.0.u) + x.1.0.g).total_cmp(&(dot(w, &y.1.0.u) + y.1.0.g)))
        .map(|(i, v)| (i, v.0))
        .unwrap_or((0, s0));
    let daw: Vr = std::array::from_fn(|i| u[i] - va.u[i]);
    let gaw = -slope(&daw, *g - va.g);
    let alpha_a = active.get(ia).map_or(0.0, |x| x.1);
    let fw = gfw >= gaw || active.len() == 1 || alpha_a >= 1.0;
    let (du, dg, tmax) = if fw {
        (dfw, s.g - *g, 1.0)
    } else {
        (daw, *g - va.g, alpha_a / (1.0 - alpha_a))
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
        return false;
    }
    *u = std::array::from_fn(|i| u[i] + t * du[i]);
    *g += t * dg;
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
    true
}

/// The relaxation's optimal z = a + V y* from clarabel: variables (w, y) with w the scaled
/// residual, so the Hessian is the identity on w and the QP stays sparse and well scaled
/// (residuals O(1–100), y ∈ [0, 1]). `None` when the solver fails: the caller keeps its
/// Frank–Wolfe bound, which is valid for any z.
pub(super) fn qp_z(steps: &Steps, a: &Vr, nr: usize, next: usize, left: usize, room_kg: f64) -> Option<Vr> {
    use super::super::qp::{Qp, solve};
    use nalgebra::{DMatrix, DVector};
    let cols: Vec<(usize, usize)> = (next..steps.len())
        .filter(|&q| steps.live(q))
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
    // Inequality block 3: the budget, Σ m y ≤ R (in grams: rows O(1–100) like the rest).
    if room_kg.is_finite() {
        let row = DVector::from_fn(n, |i, _| {
            if i < nr {
                0.0
            } else {
                1e3 * steps.items[cols[i - nr].0][cols[i - nr].1].scale
            }
        });
        ineq.push((row, 1e3 * room_kg));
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
mod tests;
