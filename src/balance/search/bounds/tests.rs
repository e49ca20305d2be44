//! Tests of the bound of the exact discrete search.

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
        let (got, o) = steps.best(0, &z, 0.0).unwrap();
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
        let inf = f64::INFINITY;
        let b = bound(&items, &a, 0.0, 0, left, inf, &Dual::ZERO, inf, 500).unwrap();
        let zq = qp_z(&items, &a, 2, 0, left, inf).unwrap();
        let bq = bound(&items, &a, 0.0, 0, left, inf, &Dual { z: zq, nu: 0.0 }, inf, 0).unwrap();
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
    let inf = f64::INFINITY;
    let b = bound(&items2, &[0.0; NR], 0.0, 0, 1, inf, &Dual::ZERO, inf, 500).unwrap();
    assert!((b.value - 0.2).abs() < 1e-8, "{}", b.value);
    assert!(bound(&items2, &[0.0; NR], 0.0, 0, 3, inf, &Dual::ZERO, inf, 500).is_none());
}

/// Positions along 3-dimensional directions `dirs`, each with options of the masses
/// in `masses` (the first `dirs.len()` lists) and a cost of 0.1 per unit of mass.
fn random_layout(dirs: &[Vec<f64>], masses: &[Vec<f64>]) -> (Steps, Vec<Vec<(f64, f64)>>) {
    let dir: Vec<Vr> = dirs.iter().map(|d| [d[0], d[1], d[2], 0.0, 0.0, 0.0, 0.0]).collect();
    let opts: Vec<Vec<(f64, f64)>> = masses[..dir.len()]
        .iter()
        .map(|ms| ms.iter().map(|&m| (m, 0.1 * m)).collect())
        .collect();
    (Steps::new(dir, &opts), opts)
}

/// Every valid choice of exactly `left` holes of `steps` with mass ≤ `room`: the
/// smallest objective from `a` (∞ when there is none).
fn brute_force(steps: &Steps, a: &Vr, left: usize, room: f64) -> f64 {
    let n = steps.len();
    let mut best = f64::INFINITY;
    let mut stack = vec![(0usize, 0usize, *a, 0.0, 0.0)];
    while let Some((q, used, r, c, m)) = stack.pop() {
        if used == left {
            if m <= room {
                best = best.min(0.5 * dot(&r, &r) + c);
            }
            continue;
        }
        if q == n {
            continue;
        }
        stack.push((q + 1, used, r, c, m));
        for it in &steps.items[q] {
            stack.push((q + 1, used + 1, add(&r, &it.v), c + it.cost, m + it.scale));
        }
    }
    best
}

proptest! {
    /// With a mass budget the bound stays below the best choice within it, on random
    /// layouts and budgets, from any starting multiplier; with the QP's z it is at
    /// least the bound without the budget.
    #[test]
    fn budget_bound_is_below_every_choice_within_the_budget(
        dirs in proptest::collection::vec(proptest::collection::vec(-1.0f64..1.0, 3), 4..7),
        masses in proptest::collection::vec(proptest::collection::vec(0.1f64..1.0, 1..3), 7),
        a3 in proptest::collection::vec(-2.0f64..2.0, 3),
        left in 1usize..4,
        room in 0.2f64..3.0,
        nu0 in 0.0f64..5.0,
    ) {
        let (steps, _) = random_layout(&dirs, &masses);
        let a: Vr = [a3[0], a3[1], a3[2], 0.0, 0.0, 0.0, 0.0];
        let want = brute_force(&steps, &a, left, room);
        let inf = f64::INFINITY;
        let start = Dual { z: [0.0; NR], nu: nu0 };
        match bound(&steps, &a, 0.0, 0, left, room, &start, inf, 200) {
            Some(b) => {
                prop_assert!(b.value <= want + 1e-9, "bound {} > optimum {want}", b.value);
                prop_assert!(b.vertex_objective >= want - 1e-12);
            }
            None => prop_assert!(want.is_infinite(), "no completion reported, optimum {want}"),
        }
        if want.is_finite() && let Some(z) = qp_z(&steps, &a, 3, 0, left, room) {
            let free = bound(&steps, &a, 0.0, 0, left, inf, &Dual::ZERO, inf, 200).unwrap();
            let with = bound(&steps, &a, 0.0, 0, left, room, &Dual { z, nu: 0.0 }, inf, 200).unwrap();
            prop_assert!(with.value <= want + 1e-9);
            prop_assert!(with.value >= free.value - 1e-7, "{} < {}", with.value, free.value);
        }
    }
}

/// Where the budget binds, the multiplier lifts the bound to the budget's hull: one
/// weight of mass 1 or 2 along +x from a = (−2, 0); unbudgeted the heavy one reaches
/// the origin (bound 0 + its cost), with room 1 only the light one fits. From the
/// unbudgeted optimum z = 0 no ν helps (φ(0, ν) = 0 for all ν): the search starts
/// from the budgeted QP's z, which this test takes too.
#[test]
fn a_binding_budget_tightens_the_bound() {
    let steps = Steps::new(
        vec![[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]],
        &[vec![(1.0, 0.0), (2.0, 0.0)]],
    );
    let a: Vr = [-2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let inf = f64::INFINITY;
    let free = bound(&steps, &a, 0.0, 0, 1, inf, &Dual::ZERO, inf, 200).unwrap();
    assert!(free.value.abs() < 1e-9, "{}", free.value);
    let z = qp_z(&steps, &a, 1, 0, 1, 1.0).unwrap();
    let tight = bound(&steps, &a, 0.0, 0, 1, 1.0, &Dual { z, nu: 0.0 }, inf, 200).unwrap();
    // Only the 1-mass option fits: ½·(−1)² = 0.5, which the hull with m ≤ 1 attains.
    assert!((tight.value - 0.5).abs() < 1e-6, "{}", tight.value);
    assert!(tight.dual.nu > 0.0);
    assert!((tight.vertex_objective - 0.5).abs() < 1e-12);
    // Room below the lightest option: no valid completion.
    assert!(bound(&steps, &a, 0.0, 0, 1, 0.5, &Dual::ZERO, inf, 200).is_none());
}

proptest! {
    /// The `left` smallest come first in ascending order, the earlier entry first on a
    /// tie, and the rest are a permutation of what was left: against a stable sort.
    #[test]
    fn smallest_first_matches_a_stable_sort(
        vals in proptest::collection::vec(0u8..12, 0..45),
        left in 0usize..50,
    ) {
        let mut got: Vec<(f64, usize, usize)> =
            vals.iter().enumerate().map(|(i, &v)| (f64::from(v), i, 0)).collect();
        let mut want = got.clone();
        want.sort_by(|a, b| a.0.total_cmp(&b.0));
        smallest_first(&mut got, left);
        let n = left.min(got.len());
        prop_assert_eq!(&got[..n], &want[..n]);
        let mut rest: Vec<_> = got.iter().map(|e| e.1).collect();
        rest.sort_unstable();
        prop_assert_eq!(rest, (0..vals.len()).collect::<Vec<_>>());
    }

    /// The budget's multiplier maximises h(ν) = min over choices of Σ(x_q + ν)m + c −
    /// νR: no ν of a fine grid over [0, 2ν*] (and beyond the bracket) does better; with
    /// removals (negative masses, as in a trim), no room, and any starting ν, also
    /// infinite or NaN ones.
    #[test]
    fn best_nu_maximises_the_budget_dual(
        dirs in proptest::collection::vec(proptest::collection::vec(-1.0f64..1.0, 3), 4..9),
        masses in proptest::collection::vec(proptest::collection::vec(-0.5f64..1.0, 1..4), 9),
        z3 in proptest::collection::vec(-3.0f64..3.0, 3),
        left in 1usize..4,
        room in 0.0f64..3.0,
        nu0 in prop_oneof![0.0f64..5.0, Just(f64::INFINITY), Just(f64::NAN), Just(1e9)],
    ) {
        let (steps, opts) = random_layout(&dirs, &masses);
        let z: Vr = [z3[0], z3[1], z3[2], 0.0, 0.0, 0.0, 0.0];
        let h = |nu: f64| {
            let mut scratch = Vec::new();
            lmo(&steps, 0, left, &z, nu, &mut scratch).map(|_| {
                scratch[..left].iter().map(|e| e.0).sum::<f64>() - nu * room
            })
        };
        match best_nu(&steps, 0, left, &z, room, nu0) {
            Some((nu, value)) => {
                prop_assert!(nu >= 0.0);
                let at = h(nu).unwrap();
                prop_assert!((at - value).abs() <= 1e-12 * (1.0 + value.abs()), "{at} vs {value}");
                let top = 2.0 * nu.max(1.0) + 50.0;
                for i in 0..=4000 {
                    let g = top * f64::from(i) / 4000.0;
                    let hg = h(g).unwrap();
                    prop_assert!(hg <= value + 1e-9 * (1.0 + value.abs()), "h({g}) = {hg} > h({nu}) = {value}");
                }
            }
            // Every choice outweighs the room.
            None => {
                let lightest: f64 = {
                    let mut m: Vec<f64> = opts.iter().map(|o| o.iter().map(|x| x.0).fold(f64::INFINITY, f64::min)).collect();
                    m.sort_by(f64::total_cmp);
                    m[..left].iter().sum()
                };
                prop_assert!(lightest > room, "no ν reported, lightest {lightest} ≤ room {room}");
            }
        }
    }
}
