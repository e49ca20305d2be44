//! Tests of the a-priori bound of the linearisation error.

use super::super::super::fixtures::{example, small_hw};
use super::super::super::hardware::Hardware;
use super::super::super::problem::{HoleOption, Problem, residuals};
use super::super::super::update::MassProperties;
use super::super::bounds::{NR, Pick, Vr, add, dot};
use super::super::space::{Space, positions};
use super::*;
use crate::inertia::tensor_from_elements;
use std::time::Instant;

fn plain(hw: &Hardware, b: MassProperties) -> Problem<'_> {
    Problem {
        base: b,
        hw,
        installed: vec![None; hw.holes.len()],
    }
}

/// The payload of a session measured with the example's periods (linear propagation).
fn measured(session: &str) -> MassProperties {
    use crate::measure::session::{LoadOptions, Session};
    use crate::measure::{MeasureOptions, measure};
    let s = Session::load(std::path::Path::new(session), &LoadOptions::default()).expect("session");
    measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 })
        .expect("measure")
        .estimate()
        .value
}

/// The options, the space linearised where the search linearises it, and that point.
fn linearised(p: &Problem) -> (Vec<Vec<HoleOption>>, Space, Vec<f64>) {
    let opts = p.options();
    let cont = p.continuous().unwrap();
    let order: Vec<usize> = (0..p.n()).filter(|&h| opts[h].len() > 1).collect();
    let deadline = Instant::now() + std::time::Duration::from_secs(60);
    let (inc, sp, _) = p.linearisation_point(&opts, &cont, &order, deadline);
    let inc = inc.expect("an incumbent");
    let d_star = (0..p.n()).map(|h| opts[h][inc.choice[h]].delta_kg).collect();
    (opts, sp, d_star)
}

/// The linearised residual r_lin and the mass-and-change cost a of a choice.
fn linear(sp: &Space, choice: &[usize]) -> (Vr, f64) {
    positions(sp, choice)
        .iter()
        .fold((sp.rc, 0.0), |(r, a), &Pick { position: q, item: o }| {
            let it = &sp.items.items[q as usize][o as usize];
            (add(&r, &it.v), a + it.cost + sp.mu)
        })
}

/// What the bound is checked against for one choice: ‖r − r_lin‖ / E, and whether
/// ‖r‖ ≥ the residual floor and (with `objective`) the exact objective ≥ the lower bound
/// at its own linearised objective.
fn check(
    p: &Problem,
    opts: &[Vec<HoleOption>],
    sp: &Space,
    curv: &Curvature,
    choice: &[usize],
    objective: bool,
) -> f64 {
    let d: Vec<f64> = choice.iter().enumerate().map(|(h, &o)| opts[h][o].delta_kg).collect();
    let r = residuals(&p.apply(&d), &p.hw.targets);
    let (lin, a) = linear(sp, choice);
    let rho = dot(&lin, &lin).sqrt();
    let err = (0..NR)
        .map(|k| r.get(k).copied().unwrap_or(0.0) - lin[k])
        .map(|x| x * x)
        .sum::<f64>()
        .sqrt();
    let e = curv.residual_error(rho, a);
    assert!(err <= e, "{choice:?}: ‖r − r_lin‖ = {err:e} above the bound {e:e}");
    let norm = r.iter().map(|x| x * x).sum::<f64>().sqrt();
    let floor = curv.residual_floor(rho, a);
    assert!(norm >= floor, "{choice:?}: ‖r‖ = {norm:e} below the floor {floor:e}");
    if !objective {
        return err / e;
    }
    let (f, f_lin) = (a + 0.5 * norm * norm, a + 0.5 * rho * rho);
    let lb = curv.lower_bound(f_lin);
    assert!(
        f >= lb - 1e-12 * f.abs(),
        "{choice:?}: f = {f} below the bound {lb} at f_lin = {f_lin}"
    );
    err / e
}

/// A random choice within the budget and the weight count: `near` changes of the
/// incumbent `start`, or anything from nothing.
fn random_choice(
    rng: &mut rand_pcg::Pcg64,
    p: &Problem,
    opts: &[Vec<HoleOption>],
    start: &[usize],
    near: Option<usize>,
) -> Option<Vec<usize>> {
    use rand::RngExt;
    let t = &p.hw.targets;
    let changeable: Vec<usize> = (0..p.n()).filter(|&h| opts[h].len() > 1).collect();
    let mut choice = match near {
        Some(_) => start.to_vec(),
        None => vec![0; p.n()],
    };
    let moves = near.unwrap_or_else(|| rng.random_range(1..=t.max_weights));
    for _ in 0..moves {
        let h = changeable[rng.random_range(0..changeable.len())];
        choice[h] = rng.random_range(0..opts[h].len());
    }
    let parts: Vec<f64> = choice
        .iter()
        .enumerate()
        .filter_map(|(h, &o)| opts[h][o].part.map(|q| p.hw.parts[q].mass_kg))
        .collect();
    (parts.len() <= t.max_weights && parts.iter().sum::<f64>() <= t.max_added_mass_kg).then_some(choice)
}

/// (a) The bound holds: over random configurations within the budget and the weight
/// count, near the linearisation point and anywhere, on the example and on the heavy
/// imbalance (`data/stress/heavy-session.toml`), the exact residual is never further
/// from the linearised one than E, never below the residual floor, and the exact
/// objective never below the lower bound at the configuration's own linearised
/// objective.
#[test]
fn the_bound_holds_on_random_configurations_within_the_budget() {
    use rand::SeedableRng;
    let (hw, example_base) = example();
    let heavy_base = measured("data/stress/heavy-session.toml");
    for (name, b) in [("example", example_base), ("heavy", heavy_base)] {
        let p = plain(&hw, b);
        let (opts, sp, d_star) = linearised(&p);
        let curv = Curvature::new(&p, &opts, &sp, &d_star);
        let start: Vec<usize> = (0..p.n())
            .map(|h| opts[h].iter().position(|o| o.delta_kg == d_star[h]).unwrap())
            .collect();
        let mut rng = rand_pcg::Pcg64::seed_from_u64(36);
        let (mut checked, mut worst) = (0, 0.0f64);
        while checked < 4000 {
            let near = match checked % 4 {
                0 => None,
                n => Some(n),
            };
            if let Some(c) = random_choice(&mut rng, &p, &opts, &start, near) {
                // NOTE: the objective's bound (4096 residual floors a call) on every 13th
                // configuration (13: every kind of `near` in turn); the floor on every one.
                worst = worst.max(check(&p, &opts, &sp, &curv, &c, checked % 13 == 0));
                checked += 1;
            }
        }
        // Every weight at one hole, heaviest part: the hull's corner.
        for h in 0..p.n() {
            let mut c = vec![0; p.n()];
            c[h] = opts[h].len() - 1;
            check(&p, &opts, &sp, &curv, &c, true);
        }
        eprintln!("{name}: largest ‖r − r_lin‖ / E {worst:.3}");
    }
}

/// (b) An analytic case: one weight m at p on a payload of mass M with its CoM at the
/// origin, linearised with nothing changed (c* = 0, w = m p, ΔM = m, M′ = M + m). The
/// exact residual less the linearised one is, row by row, −m² p_xy / (M (M + m) t_c),
/// −m² x y / ((M + m) t_p), −m² x z / …, −m² y z / …, m² (x² − y²) / ((M + m) t_i), and
/// the bound holds it.
#[test]
fn one_weight_on_a_centred_payload_has_the_analytic_error() {
    let hw = small_hw(6, &[(0.008, 10)]);
    let b = MassProperties {
        mass_kg: 3.4,
        com_g_m: nalgebra::Vector3::zeros(),
        tensor_kg_m2: tensor_from_elements(&[0.0106, 0.0105, 0.0133, 0.0, 0.0, 0.0]),
    };
    let p = plain(&hw, b);
    let opts = p.options();
    let order: Vec<usize> = (0..p.n()).collect();
    let zero = vec![0.0; p.n()];
    let sp = p.space(&opts, &zero, &order);
    let curv = Curvature::new(&p, &opts, &sp, &zero);
    let t = &hw.targets;
    let (m, big) = (0.008, 3.4);
    for h in 0..p.n() {
        let mut choice = vec![0; p.n()];
        choice[h] = 1;
        let mut d = zero.clone();
        d[h] = m;
        let r = residuals(&p.apply(&d), t);
        let (lin, _) = linear(&sp, &choice);
        let x = hw.holes[h].position_g_m;
        let s = m * m / (big + m);
        let want = [
            -s * x.x / (big * t.com_xy_m),
            -s * x.y / (big * t.com_xy_m),
            -s * x.x * x.y / t.poi_kg_m2,
            -s * x.x * x.z / t.poi_kg_m2,
            -s * x.y * x.z / t.poi_kg_m2,
            s * (x.x * x.x - x.y * x.y) / t.ixx_minus_iyy_kg_m2,
        ];
        for k in 0..want.len() {
            let got = r[k] - lin[k];
            assert!(
                (got - want[k]).abs() <= 1e-6 * want[k].abs() + 1e-9,
                "hole {h}, row {k}: {got:e} against {:e}",
                want[k]
            );
        }
        let ratio = check(&p, &opts, &sp, &curv, &choice, true);
        assert!(
            ratio > 0.02,
            "hole {h}: the bound is {:.0} times the error",
            1.0 / ratio
        );
    }
}

/// The lower bound never exceeds the threshold, rises with it, and is the threshold
/// itself where the bound has nothing to take (no mass change can reach it).
#[test]
fn the_lower_bound_is_below_the_threshold_and_rises_with_it() {
    let (hw, b) = example();
    let p = plain(&hw, b);
    let (opts, sp, d_star) = linearised(&p);
    let curv = Curvature::new(&p, &opts, &sp, &d_star);
    assert_eq!(curv.a_min(), 0.0);
    let mut last = 0.0;
    for i in 1..=40 {
        let t = 0.02 * i as f64;
        let lb = curv.lower_bound(t);
        assert!(
            lb <= t && lb >= last - 2.0 * t / SLICES as f64,
            "{t}: {lb} after {last}"
        );
        last = lb;
    }
    assert_eq!(curv.lower_bound(f64::INFINITY), f64::INFINITY);
    let none = exactness(&curv, f64::INFINITY, 0.4, true);
    assert!(none.proven && none.margin.is_none());
    let kth = 0.4;
    let e = exactness(&curv, 0.41, kth, true);
    assert_eq!(e.proven, curv.lower_bound(0.41) >= kth);
    assert!(!exactness(&curv, 0.41, kth, false).proven);
}

/// End to end on a payload 30 µm off axis with 1 g weights: for K = 1 the bound closes
/// the gap (the best, nothing changed, is below every change's cost μ) and the search
/// says the exact objective, agreeing with enumeration; for K = 3 the band's margin is
/// below the bound and the search says so rather than claim it.
#[test]
fn a_light_layout_is_proven_for_the_exact_objective() {
    use super::super::super::fixtures::brute_force;
    let mut hw = small_hw(6, &[(0.001, 10)]);
    hw.targets.max_weights = 4;
    let b = MassProperties {
        mass_kg: 3.4,
        com_g_m: nalgebra::Vector3::new(3e-5, -1.5e-5, 0.0),
        tensor_kg_m2: tensor_from_elements(&[0.0106, 0.0106, 0.0133, 0.0, 0.0, 0.0]),
    };
    let p = plain(&hw, b);
    let cont = p.continuous().unwrap();
    let (c, st) = p.discrete_within(&cont, 1, 1_000_000, 60.0).unwrap();
    let margin = st.exact_margin.unwrap();
    assert!(
        st.complete && st.exact_proven && st.linearisation_bound < margin,
        "{st:?}"
    );
    assert!((c[0].objective - brute_force(&p, 1)[0]).abs() < 1e-12);
    let (_, st) = p.discrete_within(&cont, 3, 1_000_000, 60.0).unwrap();
    let margin = st.exact_margin.unwrap();
    assert!(
        st.complete && !st.exact_proven && st.linearisation_bound > margin,
        "{st:?}"
    );
}
