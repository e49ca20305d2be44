use super::*;
use crate::measure::session::LoadOptions;
use std::path::Path;

fn example() -> (Session, Measurement) {
    let s = Session::load(Path::new("data/example/session.toml"), &LoadOptions::default()).unwrap();
    let m = measure(
        &s,
        &MeasureOptions {
            mc_draws: 20_000,
            seed: 1,
        },
    )
    .unwrap();
    (s, m)
}

#[test]
fn example_tensor_is_plausible_and_uncertain() {
    let (_, m) = example();
    for i in 0..3 {
        assert!(m.tensor[i] > 0.009 && m.tensor[i] < 0.016, "{:?}", m.tensor);
    }
    // MOIs known to a fraction of a percent; POIs far less well.
    assert!(m.tensor_u[0] / m.tensor[0] < 0.01);
    let mc = m.mc.as_ref().unwrap();
    for i in 0..6 {
        assert!((mc.u[i] / m.tensor_u[i] - 1.0).abs() < 0.1, "element {i}");
    }
    // Budget shares add to 1 for every element.
    for i in 0..6 {
        let s: f64 = m.budget.iter().map(|b| b.share[i]).sum();
        assert!((s - 1.0).abs() < 1e-6, "{i}: {s}");
    }
}

/// The axis-alignment share of u against an independent propagation: each
/// orientation's axis in the session text turned by ±h about two perpendicular
/// directions, the whole session re-measured, the tensor differenced; the
/// variance added by `axis_u_deg` is Σ (∂e/∂a)² σ² over the 2 × 6 tilts.
#[test]
fn axis_alignment_u_matches_finite_differences_of_the_whole_measurement() {
    let path = Path::new("data/example/session.toml");
    let base = std::fs::read_to_string(path).unwrap().replace("axis_u_deg = 0.1\n", "");
    let run = |text: &str| {
        let s = Session::from_toml(text, path, &LoadOptions::default()).unwrap();
        measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 }).unwrap()
    };
    let sigma = 0.3f64.to_radians();
    let with_u = base
        .replace(
            "tare_set = \"tare-vertical\"",
            "tare_set = \"tare-vertical\"\naxis_u_deg = 0.3",
        )
        .replace(
            "tare_set = \"tare-horizontal\"",
            "tare_set = \"tare-horizontal\"\naxis_u_deg = 0.3",
        )
        .replace(
            "tare_set = \"tare-45deg\"",
            "tare_set = \"tare-45deg\"\naxis_u_deg = 0.3",
        );
    let (m0, m1) = (run(&base), run(&with_u));
    let s0 = Session::from_toml(&base, path, &LoadOptions::default()).unwrap();
    let mut var = [0.0f64; 6];
    let h = 1e-4;
    for o in &s0.orientations {
        let u = o.axis_g;
        let helper = Vector3::new(0.23, -0.61, 0.76);
        let e1 = u.cross(&helper).normalize();
        let e2 = u.cross(&e1);
        let line = base
            .lines()
            .skip_while(|l| *l != format!("name = \"{}\"", o.name))
            .find(|l| l.starts_with("axis = "))
            .unwrap()
            .to_string();
        for e in [e1, e2] {
            let at = |sign: f64| {
                let v = (u + sign * h * e).normalize();
                let text = base.replacen(&line, &format!("axis = [{:e}, {:e}, {:e}]", v.x, v.y, v.z), 1);
                run(&text).tensor
            };
            let (p, m) = (at(1.0), at(-1.0));
            for i in 0..6 {
                var[i] += ((p[i] - m[i]) / (2.0 * h) * sigma).powi(2);
            }
        }
    }
    for i in 0..6 {
        let expected = (m0.tensor_u[i].powi(2) + var[i]).sqrt();
        assert!(
            (m1.tensor_u[i] / expected - 1.0).abs() < 1e-3,
            "{}: {} vs independent {}",
            ELEMENT_NAMES[i],
            m1.tensor_u[i],
            expected
        );
    }
    // The POIs of 45° axes are the ones it moves (×1.4–1.5 at 0.1°, docs/measurement.md).
    assert!(m1.tensor_u[4] > 1.5 * m0.tensor_u[4]);
    assert!(
        m1.budget
            .iter()
            .any(|b| b.input == "axis alignment [Axz]" && b.share[4] > 0.3)
    );
    let shares: f64 = m1.budget.iter().map(|b| b.share[4]).sum();
    assert!((shares - 1.0).abs() < 1e-6, "{shares}");
}

/// A redundant partial session (four axes in the x–z plane) with 0.1° alignment:
/// the tilts leave the plane, yet the Monte Carlo u and mean of the determined
/// elements agree with the linear ones (the operator keeps the nominal rank).
#[test]
fn a_redundant_partial_session_with_alignment_agrees_with_its_monte_carlo() {
    use crate::measure::synth::Truth;
    let r = std::f64::consts::FRAC_1_SQRT_2;
    let mut t = Truth::example_like();
    t.axes = vec![
        ([1.0, 0.0, 0.0], 1),
        ([0.0, 0.0, 1.0], 0),
        ([r, 0.0, r], 2),
        ([r, 0.0, -r], 2),
    ];
    t.through_g_m = vec![[0.0; 3]; 4];
    t.axis_u_deg = Some(0.1);
    let dir = tempfile::tempdir().unwrap();
    let p = t.write(dir.path(), &mut crate::random::run_rng(5, 5)).unwrap();
    let s = Session::load(&p, &LoadOptions::default()).unwrap();
    let m = measure(
        &s,
        &MeasureOptions {
            mc_draws: 20_000,
            seed: 3,
        },
    )
    .unwrap();
    assert_eq!(m.determination.determined, [true, false, true, false, true, false]);
    assert_eq!(m.chi2.as_ref().unwrap().dof, 1);
    let mc = m.mc.as_ref().unwrap();
    for i in [0, 2, 4] {
        assert!(
            (mc.u[i] / m.tensor_u[i] - 1.0).abs() < 0.05,
            "{i}: MC u {} vs {}",
            mc.u[i],
            m.tensor_u[i]
        );
        assert!((mc.value[i] - m.tensor[i]).abs() < 0.1 * m.tensor_u[i], "{i}: MC mean");
        assert!((m.tensor[i] - t.tensor[i]).abs() < 4.0 * m.tensor_u[i], "{i}: truth");
    }
}

#[test]
fn six_axis_solution_is_eqs_4_25_to_4_27() {
    let (_, m) = example();
    let moi = |name: &str| m.orientations.iter().find(|o| o.name == name).unwrap().about_com_kg_m2;
    let (ixx, iyy, izz) = (moi("Ixx"), moi("Iyy"), moi("Izz"));
    assert!((m.tensor[3] - ((ixx + iyy) / 2.0 - moi("Axy"))).abs() < 1e-12);
    assert!((m.tensor[4] - ((ixx + izz) / 2.0 - moi("Axz"))).abs() < 1e-12);
    assert!((m.tensor[5] - ((iyy + izz) / 2.0 - moi("Ayz"))).abs() < 1e-12);
    assert!(m.chi2.is_none());
}

fn cad(use_: &str, edit: &dyn Fn(String) -> String) -> Measurement {
    let path = Path::new("data/example/session-cad.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let text = text.replace("use = [\"moments\", \"com_z\"]", use_);
    let s = Session::from_toml(&edit(text), path, &LoadOptions::default()).unwrap();
    measure(
        &s,
        &MeasureOptions {
            mc_draws: 20_000,
            seed: 1,
        },
    )
    .unwrap()
}

/// The fused value and covariance are what `estimate()` hands to the balance, and
/// the Monte Carlo draws are fused too.
#[test]
fn cad_prior_flows_into_the_estimate_and_the_monte_carlo() {
    let m = cad("use = [\"pois\", \"com_z\"]", &|t| t);
    let p = m.prior.as_ref().unwrap();
    assert_eq!(p.used, ["Pxy", "Pxz", "Pyz", "com_z"]);
    let est = m.estimate();
    for i in 0..6 {
        assert!((est.value.elements()[i] - m.tensor[i]).abs() < 1e-15);
        assert!((est.tensor_u()[i] / m.tensor_u[i] - 1.0).abs() < 1e-9);
        assert!((m.mc.as_ref().unwrap().u[i] / m.tensor_u[i] - 1.0).abs() < 0.03, "{i}");
        assert!((m.tensor[i] - p.rows[i].fused).abs() < 1e-15);
    }
    // Pxy: measured 3.57e-6 and CAD 3e-6 give ≈ (1/3.57² + 1/3²)^-½ = 2.30e-6.
    let r = &p.rows[3];
    let expect = (1.0 / r.measured_u.powi(2) + 1.0 / 3e-6f64.powi(2)).powf(-0.5);
    assert!((r.fused_u / expect - 1.0).abs() < 0.02, "{} vs {expect}", r.fused_u);
    assert!((est.covariance.0[(9, 9)].sqrt() - p.rows[9].fused_u).abs() < 1e-15);
    // The budget still adds to 1 with the prior's row.
    for i in 0..6 {
        let s: f64 = m.budget.iter().map(|b| b.share[i]).sum();
        assert!((s - 1.0).abs() < 1e-3, "{i}: {s}");
    }
    // The default file fuses the moments and CoM z only: POIs move by < 0.1 u.
    let d = cad("use = [\"moments\", \"com_z\"]", &|t| t);
    let (_, plain) = example();
    assert!(plain.prior.is_none());
    for i in 3..6 {
        assert!((d.tensor[i] - plain.tensor[i]).abs() < 0.1 * plain.tensor_u[i]);
    }
}

/// A sign error in a CAD POI is flagged by |E_n| > 3 (the Pyz of Eq 4.20 written
/// with the thesis' tensor-element sign).
#[test]
fn a_poi_sign_error_is_flagged() {
    let m = cad("use = []", &|t| t.replace("0.000055]", "-0.000055]"));
    let p = m.prior.as_ref().unwrap();
    assert!(p.used.is_empty());
    assert_eq!(p.flagged, ["Pyz"]);
    assert!(p.en[5] > 3.0, "{:?}", p.en);
    assert!(m.warnings.iter().any(|w| w.contains("Pyz") && w.contains("E_n")));
    // Compare-only: nothing fused, the tensor is the measurement.
    let (_, plain) = example();
    assert_eq!(m.tensor, plain.tensor);
    assert!(m.fusion.is_none());
}

/// Physical consistency against synthetic truth: a tensor violating I1 + I2 ≥ I3
/// by ≫ 3u is refused naming the inequality; a violation within the scatter is a
/// warning, and one a prior repairs is said to be physical only thanks to it.
#[test]
fn triangle_inequality_is_tested_against_its_uncertainty() {
    use crate::measure::synth::Truth;
    use crate::random::run_rng;
    let dir = tempfile::tempdir().unwrap();
    let mut t = Truth::example_like();
    t.tensor = [0.0066, 0.0066, 0.0134, 0.0, 0.0, 0.0];
    let p = t.write(dir.path(), &mut run_rng(5, 5)).unwrap();
    let s = Session::load(&p, &LoadOptions::default()).unwrap();
    let e = measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 })
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("I1 + I2 ≥ I3") && e.contains("measured") && e.contains("k = 3"),
        "{e}"
    );
    // Violated by ~1 u: accepted with a warning (seeded so the draw is violated).
    t.tensor = [0.0066, 0.0066, 0.01321, 0.0, 0.0, 0.0];
    let mut found = false;
    for seed in 0..20 {
        let p = t.write(dir.path(), &mut run_rng(7, seed)).unwrap();
        let s = Session::load(&p, &LoadOptions::default()).unwrap();
        let m = measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 }).unwrap();
        let mm = &m.physical[0].1;
        assert!(mm.verdict() != Verdict::Violated);
        if mm.verdict() == Verdict::WithinUncertainty {
            assert!(m.warnings.iter().any(|w| w.contains("accepted as measurement scatter")));
            // A tight CAD Izz makes the fused tensor physical.
            let text = std::fs::read_to_string(&p).unwrap()
                + "[prior]\npoi_convention = \"integral\"\ninertia_kg_m2 = [0.0066, 0.0066, 0.0131, 0, 0, 0]\nmoi_u_rel = 1e-5\npoi_u_kg_m2 = 1e-6\nuse = [\"Izz\"]\n";
            let s = Session::from_toml(&text, &p, &LoadOptions::default()).unwrap();
            let m = measure(&s, &MeasureOptions { mc_draws: 0, seed: 1 }).unwrap();
            assert_eq!(m.physical[1].1.verdict(), Verdict::Physical);
            assert!(
                m.warnings
                    .iter()
                    .any(|w| w.contains("physical only thanks to the CAD prior")),
                "{:?}",
                m.warnings
            );
            found = true;
            break;
        }
    }
    assert!(found, "no seed gave a violation within the uncertainty");
}

#[test]
fn plan_scales_each_set_by_its_own_count() {
    // Excluding five `empty` readings must not change the advice much: the other
    // sets still have 10 readings each (scaling every set by the total count would
    // halve the POI repeats).
    let (s, m) = example();
    let lines: Vec<(String, u64)> = s.readings["empty"][..5]
        .iter()
        .map(|r| ("empty".to_string(), r.line))
        .collect();
    let s5 = Session::load(Path::new("data/example/session.toml"), &LoadOptions { exclude: lines }).unwrap();
    let m5 = measure(&s5, &MeasureOptions { mc_draws: 0, seed: 1 }).unwrap();
    let p = plan(&s, &m, Some(0.001), Some(1e-6));
    let p5 = plan(&s5, &m5, Some(0.001), Some(1e-6));
    for (a, b) in p.iter().zip(&p5) {
        if let (Some(x), Some(y)) = (a.repeats_per_set, b.repeats_per_set) {
            let r = y as f64 / x as f64;
            assert!((0.8..1.5).contains(&r), "{}: {x} → {y}", a.element);
        }
    }
    // With every set at n readings, the plan for the current u asks for about n.
    let now = plan(&s, &m, None, Some(m.tensor_u[3]));
    let n = now[0].repeats_per_set.unwrap();
    assert!((9..=11).contains(&n), "{n}");
}

#[test]
fn planned_cycles_is_the_largest_row_or_refused() {
    let (s, m) = example();
    let rows = plan(&s, &m, Some(0.01), Some(1e-5));
    let n = planned_cycles(&rows).unwrap();
    assert_eq!(Some(n), rows.iter().filter_map(|r| r.cycles_per_set).max());
    assert!(rows.iter().all(|r| r.cycles_per_set.is_some()));
    assert_eq!(planned_cycles(&[]), Err(PlanError::NoTarget));
    // A POI target far below the floor: no count reaches it.
    let rows = plan(&s, &m, None, Some(1e-12));
    assert!(matches!(planned_cycles(&rows), Err(PlanError::Unreachable { .. })));
}

#[test]
fn plan_reports_floor_and_repeats() {
    let (s, m) = example();
    let p = plan(&s, &m, Some(0.001), Some(1e-6));
    assert_eq!(p.len(), 6);
    for r in &p {
        if let Some(n) = r.repeats_per_set {
            assert!(n >= 3);
        } else {
            assert!(r.u_floor >= r.u_target);
        }
    }
}
